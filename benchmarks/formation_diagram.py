"""Fig. 3 of the full equation: what forms from noise on true spheres over R/h and Sigma_e.

Runs (or reads, when already run: scans resume) two scans with several seeds per scene:
the true sphere and, for comparison, the planar patch with the curved-film
coefficients; classifies the final states; brackets per seed where hexagons stop forming
and where only labyrinths form (:func:`gsh_pypde.formation_boundaries`); prints the label
tables, the boundaries with their seed spread and the cost per point; and draws both
diagrams over Eq. 3's lines, with other thresholds over R/h when a JSON file of them is
given (``{"label": [[R/h, ...], [Sigma_e, ...]], ...}``).

The reduced grid of this machine (2 cores): R/h 20, 40, 80, 160, Sigma_e -0.3 ... 8,
3 seeds. The full diagram of the issue (R/h 20-400, finer Sigma_e) is the same command
with ``--R-over-h 20 28 40 56 80 113 160 226 320 400``; its cost per point is printed
(it grows as about (R/h)^3 on the sphere).

``--relabel`` classifies the saved final fields again with the current classifier
(without running anything), so the diagram follows improvements of the labels.

Run (from the repository root):
    PYTHONPATH=. python benchmarks/formation_diagram.py [--out-dir /path/to/runs]
        [--thresholds FILE.json] [--relabel]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

from gsh_pypde import formation_boundaries  # noqa: E402
from gsh_pypde.morphology import analyze  # noqa: E402
from gsh_pypde.parameters import GSHParameters  # noqa: E402
from gsh_pypde.plotting import new_figure, plot_formation_diagram  # noqa: E402
from gsh_pypde.tools.io import read_field  # noqa: E402
from gsh_pypde.workflows.executors import LocalExecutor  # noqa: E402
from gsh_pypde.workflows.scans import ScanSpec, format_table, scan  # noqa: E402

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"


def specs(radii, sigmas, seeds):
    common = {"R_over_h": radii, "sigma_e": sigmas, "seeds": seeds}
    return {
        "sphere": ScanSpec(geometry="sphere", **common),
        "planar": ScanSpec(geometry="planar", **common),
    }


def relabel(rows, out: Path):
    """The rows with the labels of the current classifier (noise that decayed stays flat)."""
    new = []
    for r in rows:
        r = dict(r)
        if (
            r["status"] == "finished"
            and r.get("field")
            and "noise decayed" not in (r.get("warnings") or "")
        ):
            field, _ = read_field(out / r["field"])
            lam = GSHParameters.from_dimensionless(
                eta=r["eta"], nu=r["nu"], kappa=r["kappa"], sigma_e=r["sigma_e"], c1=r["c1"]
            ).wavelength
            r["morphology"] = analyze(field, wavelength=lam).label
        new.append(r)
    return new


def boundary_table(bounds) -> str:
    lines = [
        f"{'R/h':>6} {'boundary':<16} {'median':>8} {'band (all seeds)':>18} "
        f"{'spread':>7} {'beyond':>6}"
    ]
    for b in bounds:
        band = f"{b['low']:g} .. {b['high']:g}" if np.isfinite(b["low"]) else "-"
        lines.append(
            f"{b['R_over_h']:>6g} {b['boundary']:<16} {b['median']:>8.3g} {band:>18} "
            f"{b['spread']:>7.3g} {b['n_beyond']:>6d}"
        )
    return "\n".join(lines)


def cost_table(rows) -> str:
    lines = [f"{'R/h':>6} {'points':>6} {'median wall s':>14} {'max wall s':>11} {'grid':>22}"]
    for R in sorted({r["R_over_h"] for r in rows}):
        sel = [r for r in rows if r["R_over_h"] == R]
        w = [r["wall_time_s"] or 0.0 for r in sel]
        lines.append(
            f"{R:>6g} {len(sel):>6d} {statistics.median(w):>14.3g} {max(w):>11.3g} "
            f"{sel[0]['grid']:>22}"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", type=Path, default=Path("runs/formation"))
    ap.add_argument("--R-over-h", type=float, nargs="+", default=[20, 40, 80, 160])
    ap.add_argument("--sigma-e", type=float, nargs="+", default=[-0.3, 0.3, 1, 2, 4, 8])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--geometries", nargs="+", default=["sphere", "planar"])
    ap.add_argument("--thresholds", type=Path, help="JSON of other thresholds over R/h")
    ap.add_argument("--relabel", action="store_true", help="classify the saved fields again")
    args = ap.parse_args(argv)
    extra = json.loads(args.thresholds.read_text()) if args.thresholds else None
    report = [
        f"machine: {platform.node()}, {os.cpu_count()} cores, python {sys.version.split()[0]}, "
        f"load at start {os.getloadavg()[0]:.1f}",
    ]
    all_specs = specs(tuple(args.R_over_h), tuple(args.sigma_e), args.seeds)
    fig = new_figure(9.5, 4.6 * len(args.geometries))
    axes = fig.subplots(len(args.geometries), 1, squeeze=False).ravel()
    for ax, geometry in zip(axes, args.geometries, strict=True):
        spec, out = all_specs[geometry], args.out_dir / f"formation_{geometry}"
        t0 = time.perf_counter()
        res = scan(spec, out, executor=LocalExecutor(args.workers), progress=True)
        rows = [r.to_dict() for r in res.rows]
        if args.relabel:
            rows = relabel(rows, out)
        bounds = formation_boundaries(rows)
        report += [
            f"\n== {geometry}: {len(rows)} points ({spec.seeds} seeds), t_end {spec.t_end:g} "
            f"or steady to {spec.steady_rtol:g}, noise {spec.noise:g}; this call "
            f"{time.perf_counter() - t0:.0f} s, status {res.status}",
            format_table(rows),
            "boundaries along Sigma_e (midpoints of each seed's bracket):",
            boundary_table(bounds),
            "cost per point:",
            cost_table(rows),
        ]
        plot_formation_diagram(
            rows,
            c1=spec.c1,
            thresholds=extra,
            ax=ax,
            title=f"what forms from noise: {geometry}, eta {spec.eta[0]:g}, {spec.seeds} seeds",
        )
    text = "\n".join(report)
    print(text)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "formation_diagram.txt").write_text(text + "\n")
    fig.savefig(RESULTS / "formation_diagram.png", dpi=110, bbox_inches="tight")
    print(f"wrote {RESULTS / 'formation_diagram.txt'} and formation_diagram.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
