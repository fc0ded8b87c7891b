r"""What forms from noise, over R/h and Sigma_e: :func:`plot_formation_diagram`.

The paper's Fig. 3 compares Eq. 3 with patterns formed in experiments. This figure
sets the labels of simulations run from small noise (every replicate, i.e. seed, of a
scene side by side) over Eq. 3's lines, with the boundaries of
:func:`gsh_pypde.morphology.boundaries.formation_boundaries` drawn as the band inside
which every replicate's boundary lies (bar) and the median of the replicates' estimates
(line), and, optionally, other thresholds over R/h (continuation limits, Maxwell
points, front depinning) as labelled lines.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.ticker import NullFormatter

from ..constants import C1_DEFAULT
from ..morphology.boundaries import formation_boundaries
from .diagrams import plot_phase_diagram
from .style import PHASE_COLOURS

__all__ = ["BOUNDARY_STYLES", "plot_formation_diagram"]

#: Colour, line style and label of each boundary drawn (keys of ``BOUNDARIES``).
BOUNDARY_STYLES = {
    "onset": ("0.35", "-", "pattern from noise (onset)"),
    "labyrinths_from": (PHASE_COLOURS["labyrinth"], "-", "labyrinths only from"),
    "hexagons_end": (PHASE_COLOURS["hexagonal"], "--", "hexagons from noise end"),
}

#: Spacing factor along R/h between the replicates of one scene (log axis).
_REPLICATE_STEP = 1.07


def _get(row: Any, key: str) -> Any:
    return row.get(key) if isinstance(row, Mapping) else getattr(row, key, None)


def _label(row: Any) -> str:
    if _get(row, "status") in ("failed", "diverged") or _get(row, "morphology") is None:
        return "failed"
    return _get(row, "morphology")


def _draw_points(ax: Any, rows: Sequence[Any]) -> None:
    """Each replicate's label as a marker; replicates of a scene side by side."""
    n_rep = 1 + max((_get(r, "replicate") or 0) for r in rows)
    seen = set()
    for r in rows:
        j = _get(r, "replicate") or 0
        x = _get(r, "R_over_h") * _REPLICATE_STEP ** (j - 0.5 * (n_rep - 1))
        lab = _label(r)
        ax.scatter(
            [x],
            [_get(r, "sigma_e")],
            s=34,
            marker="x" if lab == "failed" else "o",
            c=PHASE_COLOURS.get(lab, "grey"),
            edgecolors="k" if lab != "failed" else None,
            linewidths=0.6,
            zorder=4,
            label=f"formed: {lab}" if lab not in seen else None,
        )
        seen.add(lab)


def _draw_boundaries(ax: Any, rows: Sequence[Any], n_rep: int) -> None:
    """Per boundary: the band of every seed's bracket (bar), the median of the seeds'
    midpoints (line), and an arrow at the top where every seed's boundary lies above
    the scanned stresses."""
    bounds = formation_boundaries(rows)
    top = max(float(_get(r, "sigma_e")) for r in rows)
    for name, (colour, ls, text) in BOUNDARY_STYLES.items():
        sel = [b for b in bounds if b["boundary"] == name and np.isfinite(b["median"])]
        spread = f", band over {n_rep} seeds" if n_rep > 1 else ", bracketing points"
        if sel:
            R = np.array([b["R_over_h"] for b in sel], dtype=float)
            lows, highs = [b["low"] for b in sel], [b["high"] for b in sel]
            ax.vlines(R, lows, highs, colors=colour, lw=7, alpha=0.3)
            ax.plot(
                R,
                [b["median"] for b in sel],
                ls,
                marker="D",
                ms=5,
                color=colour,
                lw=2,
                label=text + spread,
            )
        above = [
            b["R_over_h"]
            for b in bounds
            if b["boundary"] == name
            and not np.isfinite(b["median"])
            and any(hi is None for _, hi in b["brackets"])
        ]
        if above and name != "onset":
            ax.plot(
                above,
                [1.05 * top] * len(above),
                "^",
                ms=9,
                mfc="white",
                mec=colour,
                mew=2,
                label=f"{text}: above {top:g}",
            )


def plot_formation_diagram(
    rows: Sequence[Any],
    *,
    c1: float = C1_DEFAULT,
    thresholds: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
    sigma_max: float | None = None,
    ax=None,
    title: str | None = None,
):
    """Fig. 3 of what forms from noise: labels, boundaries with their seed spread, Eq. 3.

    Args:
        rows: scan rows of one eta (dicts or :class:`~gsh_pypde.workflows.scans.ScanRow`
            with ``R_over_h``, ``sigma_e``, ``replicate``, ``morphology``, ``status``).
        c1: the cubic constant of Eq. 3's lines.
        thresholds: other thresholds over R/h, ``{label: (R_over_h, sigma_e)}`` (e.g.
            the continuation's hexagon limits, Maxwell points, front depinning), drawn
            as dashed lines with markers.
        sigma_max: top of the Sigma_e axis (default: 15 % above the highest point).

    Returns:
        The figure (:func:`~gsh_pypde.plotting.plot_phase_diagram` underneath).
    """
    if not rows:
        raise ValueError("plot_formation_diagram needs at least one row")
    R = np.array([_get(r, "R_over_h") for r in rows], dtype=float)
    if not np.all(np.isfinite(R)):
        raise ValueError("plot_formation_diagram needs rows with an R_over_h (a radius)")
    s = np.array([_get(r, "sigma_e") for r in rows], dtype=float)
    top = sigma_max if sigma_max is not None else max(1.15 * float(s.max()), 1.0)
    fig = plot_phase_diagram(
        c1=c1, R_over_h=(R.min() / 1.4, R.max() * 1.4), sigma_max=top, ax=ax, title=title
    )
    ax = fig.axes[0] if ax is None else ax
    n_rep = 1 + max((_get(r, "replicate") or 0) for r in rows)
    _draw_boundaries(ax, rows, n_rep)
    _draw_points(ax, rows)
    radii = sorted(set(R.tolist()))  # the scanned radii as the ticks
    ax.set_xticks(radii, [f"{x:g}" for x in radii])
    ax.xaxis.set_minor_formatter(NullFormatter())
    for k, (name, (Rt, st)) in enumerate((thresholds or {}).items()):
        ax.plot(Rt, st, "--", marker="s", ms=4, color=f"C{(k + 4) % 10}", lw=1.4, label=name)
    ax.set_ylim(min(ax.get_ylim()[0], float(s.min()) - 0.05 * top), top)
    ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig
