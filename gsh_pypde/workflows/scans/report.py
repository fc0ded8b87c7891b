"""Reading a scan: the label table, and planar patches against the sphere."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

from .point import ScanRow, run_point
from .spec import ScanSpec

__all__ = ["compare_geometries", "format_table"]

_ABBREV = {
    "flat": "flat",
    "hexagonal": "hex",
    "bistable": "bist",
    "hybrid": "hyb",
    "labyrinth": "lab",
    "failed": "FAIL",
    None: "-",
}


def _cell_label(rows: Sequence[Any]) -> str:
    """The simulated label of one scene: its label, or the replicates' counts
    (``2hex 1lab``) when they differ."""
    labels = [
        "div"
        if r["status"] == "diverged"
        else _ABBREV.get("failed" if r["status"] == "failed" else r["morphology"], "?")
        for r in rows
    ]
    counts = Counter(labels)
    if len(counts) == 1:
        return labels[0]
    return " ".join(f"{n}{lab}" for lab, n in counts.most_common())


def format_table(rows: Sequence[ScanRow]) -> str:
    """Label grid R/h x Sigma_e with the simulated label and the prediction per cell.

    One block per eta, each cell ``simulated / Eq. 3``: hex = hexagonal, hyb = hybrid
    (hexagonal and labyrinth domains), lab = labyrinth, bist = bistable (Eq. 3),
    div = diverged, FAIL = the point raised; a prediction marked ``*`` is outside the
    closed forms' range (the row's ``in_range`` is False). A scene run from several
    seeds whose labels differ shows the counts (``2hex 1hyb``).
    """
    lines = []
    for eta in sorted({r["eta"] for r in rows}):
        sel = [r for r in rows if r["eta"] == eta]
        Rs = sorted({r["R_over_h"] for r in sel}, key=lambda R: -1.0 if R is None else R)
        ss = sorted({r["sigma_e"] for r in sel})
        cell: dict[tuple[Any, float], list[Any]] = {}
        for r in sel:
            cell.setdefault((r["R_over_h"], r["sigma_e"]), []).append(r)
        width = max([12] + [len(_cell_label(c)) + 9 for c in cell.values()])
        lines.append(f"eta = {eta:g}: simulated / Eq. 3")
        lines.append("R/h \\ Sigma_e".ljust(14) + "".join(f"{s:>{width}g}" for s in ss))
        for R in Rs:
            parts = []
            for s in ss:
                c = cell.get((R, s))
                if c is None:
                    parts.append(" " * width)
                    continue
                pred = _ABBREV.get(c[0]["phase_eq3"], "?") + (
                    "*" if c[0]["in_range"] is False else ""
                )
                parts.append(f"{_cell_label(c) + ' / ' + pred:>{width}}")
            lines.append(("surface" if R is None else f"{R:g}").ljust(14) + "".join(parts))
    if any(r["in_range"] is False for r in rows):
        lines.append("* outside the closed forms' range (a <= 0, far from onset, or Table 1 ")
        lines.append("  beyond its validity): the prediction shown is not to be trusted; the")
        lines.append("  warnings column says why")
    return "\n".join(lines)


# ---------------------------------------------------------------------- planar vs sphere
def compare_geometries(
    points: Sequence[tuple[float, float]],
    *,
    eta: float = 0.328,
    t_end: float = 3000.0,
    seed: int = 0,
    size: float | None = None,
    lmax: int | None = None,
) -> list[dict[str, Any]]:
    """Run the same points (``(R_over_h, sigma_e)`` pairs) on a planar patch and on the
    sphere, serially in this process: rows with labels, amplitudes and costs of both.

    This is how the numbers of the module docstring were measured.
    """
    out = []
    for i, (R, s) in enumerate(points):
        res = {}
        for geometry, options in (("planar", {"size": size}), ("sphere", {"lmax": lmax})):
            spec = ScanSpec(
                R_over_h=(R,),
                sigma_e=(s,),
                eta=(eta,),
                geometry=geometry,
                geometry_options=options,
                t_end=t_end,
                seed=seed + i,
            )
            row, _ = run_point(spec.points()[0])
            res[geometry] = row.to_dict()
        p, q = res["planar"], res["sphere"]
        out.append(
            {
                "R_over_h": R,
                "sigma_e": s,
                "phase_eq3": p["phase_eq3"],
                "planar": p["morphology"],
                "sphere": q["morphology"],
                "amplitude_planar": p["amplitude"],
                "amplitude_sphere": q["amplitude"],
                "energy_density_planar": p["energy_density"],
                "energy_density_sphere": q["energy_density"],
                "n_5fold_sphere": q["n_5fold"],
                "n_7fold_sphere": q["n_7fold"],
                "wall_planar_s": p["wall_time_s"],
                "wall_sphere_s": q["wall_time_s"],
                "grid_planar": p["grid"],
                "grid_sphere": q["grid"],
            }
        )
    return out
