"""Figures of the workflows' results: stress sweeps, parameter scans, continuation.

A sweep is drawn as a Fig. 4-style bifurcation diagram (:func:`plot_sweep`), a scan as
Fig. 3 panels (:func:`plot_scan`), continued branches of steady states with their
stability and special points (:func:`plot_continuation`), and the thresholds of a
continuation over R/h as a Fig. 3 of the full GSH (:func:`plot_threshold_diagram`); all
over the paper's analytic curves (:mod:`~.diagrams`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullFormatter

from ..constants import C1_DEFAULT
from .diagrams import plot_bifurcation, plot_phase_diagram
from .formation import plot_formation_diagram
from .style import PHASE_COLOURS, new_figure

__all__ = ["plot_continuation", "plot_scan", "plot_sweep", "plot_threshold_diagram"]


def plot_sweep(rows: Sequence[Any], kappa: float | None, c1: float = C1_DEFAULT, *, ax=None):
    """Fig. 4-style diagram of a stress sweep (rows with direction, sigma_e, amplitude
    and morphology) with Eq. 4 and U_L overlaid (not without a curvature, ``kappa``
    None or 0: a flat film or a surface whose curvature varies)."""
    get = (lambda r, k: r.get(k)) if rows and isinstance(rows[0], dict) else getattr
    sweeps = []
    for direction in ("up", "down"):
        branch = [r for r in rows if get(r, "direction") == direction]
        if branch:
            sweeps.append(
                {
                    "sigma_e": [get(r, "sigma_e") for r in branch],
                    "amplitude": [get(r, "amplitude") for r in branch],
                    "morphology": [get(r, "morphology") for r in branch],
                    "direction": direction,
                }
            )
    sig = [get(r, "sigma_e") for r in rows] or [0.0, 1.0]
    span = max(max(sig) - min(sig), 1.0)
    return plot_bifurcation(
        kappa,
        c1=c1,
        sigma_range=(min(sig) - 0.05 * span, max(sig) + 0.05 * span),
        sweeps=sweeps,
        ax=ax,
    )


def _scan_label(row: dict[str, Any]) -> str:
    if row.get("status") in ("failed", "diverged") or row.get("morphology") is None:
        return "failed"
    return row["morphology"]


def plot_scan(rows: Sequence[Any], spec: Any) -> Figure:
    """Fig. 3 style diagram of a scan (rows and its ScanSpec), one panel per eta
    (:func:`~gsh_pypde.plotting.formation.plot_formation_diagram`: the labels of every
    seed and the boundaries with their spread); on a surface whose curvature varies (no
    R/h), the labels over Sigma_e and eta."""
    if spec.R_over_h is None:
        return _plot_surface_scan(rows, spec)
    etas = list(spec.eta)
    fig = new_figure(8.8 * len(etas), 4.8)
    axes = np.atleast_1d(fig.subplots(1, len(etas), squeeze=False)).ravel()
    lo, hi = min(spec.R_over_h) / 1.5, max(spec.R_over_h) * 1.5
    smax = max(spec.sigma_e)
    sigma_max = smax * 1.15 if smax > 0 else 1.0
    for ax, eta in zip(axes, etas, strict=True):
        title = f"eta = {eta:g}, {spec.geometry}, t_end = {spec.t_end:g} (c1 = {spec.c1:g})"
        sel = [r for r in rows if r["eta"] == eta]
        if sel:  # labels of every seed and the boundaries with their spread
            plot_formation_diagram(sel, c1=spec.c1, sigma_max=sigma_max, ax=ax, title=title)
        else:  # no point of this eta finished yet
            plot_phase_diagram(
                c1=spec.c1, R_over_h=(lo, hi), sigma_max=sigma_max, ax=ax, title=title
            )
        ax.set_xlim(lo, hi)
        # the scan's radii as ticks, and the legend beside the panel, clear of the points
        ax.set_xticks(list(spec.R_over_h), [f"{R:g}" for R in spec.R_over_h])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


# ---------------------------------------------------------------------- continuation
_BRANCH_COLOURS = {"hexagons": "tab:blue", "stripes": "tab:red"}


_SPECIAL_MARKERS = {"fold": "o", "branch point": "s", "flat": "X"}
_SPECIAL_LABELS = {"flat": "a branch meets u = 0"}


def _stability_runs(stable: np.ndarray) -> list[tuple[int, int, bool]]:
    """Runs (start, stop inclusive, stable) of equal stability; neighbours share ends."""
    runs, start = [], 0
    for i in range(1, len(stable) + 1):
        if i == len(stable) or stable[i] != stable[start]:
            runs.append((start, min(i, len(stable) - 1), bool(stable[start])))
            start = i
    return runs


def _draw_branches(ax, branches, special, flat, curves, p_range) -> None:
    for k, (name, arr) in enumerate(branches.items()):
        colour = _BRANCH_COLOURS.get(name, f"C{k + 2}")
        p, U, stable = np.asarray(arr["p"]), np.asarray(arr["U"]), np.asarray(arr["stable"])
        runs = _stability_runs(stable)
        named = next((i for i, r in enumerate(runs) if r[2]), 0)  # a solid legend line
        for i, (a, b, st) in enumerate(runs):
            ax.plot(
                p[a : b + 1],
                U[a : b + 1],
                "-" if st else "--",
                color=colour,
                lw=2.2,
                label=name if i == named else None,
            )
    lo, hi = p_range
    if flat is not None:
        ax.plot([lo, flat], [0, 0], "k-", lw=2.2, label="flat film")
        ax.plot([flat, hi], [0, 0], "k--", lw=2.2)
    seen = set()
    for sp in special:
        marker = _SPECIAL_MARKERS.get(sp["kind"], "D")
        label = _SPECIAL_LABELS.get(sp["kind"], sp["kind"]) if sp["kind"] not in seen else None
        seen.add(sp["kind"])
        ax.plot(
            sp["p"], sp["U"], marker, ms=8, mfc="white", mec="k", mew=1.5, zorder=5, label=label
        )
    for name, curve in (curves or {}).items():
        ax.plot(curve["p"], curve["hexagons"], ":", color="tab:blue", lw=1.2, label=name)
        ax.plot(curve["p"], curve["hexagons_unstable"], ":", color="tab:blue", lw=1.2)
        ax.plot(curve["p"], curve["stripes"], ":", color="tab:red", lw=1.2)


def plot_continuation(
    branches: dict[str, dict[str, Any]],
    *,
    special: Sequence[dict[str, Any]] = (),
    flat: float | None = None,
    kappa: float | None = None,
    c1: float = C1_DEFAULT,
    curves: dict[str, dict[str, Any]] | None = None,
    parameter: str = "sigma_e",
    zoom: bool = True,
    title: str | None = None,
) -> Figure:
    """Fig. 4-style diagram of continued branches of the full GSH.

    Args:
        branches: name -> arrays ``p``, ``U`` (max u - min u) and ``stable`` per point
            (:meth:`gsh_pypde.solvers.steady.Branch.arrays`); stable parts solid,
            unstable dashed.
        special: dicts with ``kind`` ('fold', 'branch point', 'flat'), ``p``, ``U``:
            marked.
        flat: where the flat film loses stability (solid below, dashed above).
        kappa, c1: draw the paper's analytic curves (:func:`plot_bifurcation`: Eq. 4,
            U_L and the Eq. 3 thresholds, thin and pale) for comparison; None: none.
        curves: further analytic curves, name -> arrays ``p``, ``hexagons``,
            ``hexagons_unstable``, ``stripes`` (dotted).
        parameter: name of the parameter (axis label).
        zoom: add a second panel around the onset loop (Fig. 4b).
    """
    fig = Figure(figsize=(13.0 if zoom else 7.0, 5.0), layout="constrained")
    axes = fig.subplots(1, 2) if zoom else [fig.add_subplot()]
    ps = np.concatenate([np.asarray(a["p"]) for a in branches.values()] or [np.zeros(1)])
    p_range = (float(np.min(ps)), float(np.max(ps)))
    if p_range[1] - p_range[0] <= 1e-12 * max(1.0, abs(p_range[0])):  # a single point
        p_range = (p_range[0] - 0.5, p_range[1] + 0.5)
    for ax in axes:
        if kappa:
            plot_bifurcation(kappa, c1=c1, sigma_range=p_range, ax=ax)
            for line in ax.lines:
                line.set_alpha(0.35)
                line.set_linewidth(1.0)
                if line.get_label() == "flat film":  # drawn again below, with its onset
                    line.set_label("_nolegend_")
        _draw_branches(ax, branches, special, flat, curves, p_range)
        ax.set_xlim(*p_range)
        ax.set_xlabel(r"excess stress $\Sigma_e$" if parameter == "sigma_e" else parameter)
        ax.set_ylabel(r"amplitude $U = \max u - \min u$  [h]")
    # the branches rise from the lower left: the legend lower right, above u = 0
    handles, _ = axes[0].get_legend_handles_labels()
    handles += [
        Line2D([], [], color="0.3", ls="-", lw=2.2, label="stable (solid)"),
        Line2D([], [], color="0.3", ls="--", lw=2.2, label="unstable (dashed)"),
    ]
    axes[0].legend(
        handles=handles, fontsize="x-small", loc="lower right", bbox_to_anchor=(1.0, 0.06), ncol=2
    )
    axes[0].set_title(title or "branches of steady states")
    if zoom:
        _zoom_onset(axes[1], branches, special, flat)
        if axes[1].get_legend() is not None:
            axes[1].get_legend().remove()
    for ax in axes:
        _fit_threshold_labels(ax)
    return fig


#: a threshold label this close to the left edge of its panel (fraction of the width)
#: is drawn right of its line, where it is not cut off
EDGE_FRACTION = 0.04


def _fit_threshold_labels(ax) -> None:
    """The threshold labels of :func:`plot_bifurcation` within the panel's final limits:
    hidden where their line is outside (a label drawn there would be cut off, or stretch
    a tight bounding box), right of the line where it is close to the left edge, hidden
    where it would overlap a label further right (the zoom panel shows those near the
    onset), never clipped."""
    lo, hi = ax.get_xlim()
    shown = []
    for text in sorted(ax.texts, key=lambda t: -t.get_position()[0]):
        x = text.get_position()[0]
        if not lo < x < hi:
            text.set_visible(False)
            continue
        text.set_clip_on(False)
        if (x - lo) / (hi - lo) < EDGE_FRACTION:
            text.set_horizontalalignment("left")
        box = text.get_window_extent()
        if any(box.overlaps(other) for other in shown):
            text.set_visible(False)
            continue
        shown.append(box)


def _zoom_onset(ax, branches, special, flat) -> None:
    """Limits of the zoom panel: the lowest fold to a little above the flat onset."""
    folds = [sp for sp in special if sp["kind"] == "fold"]
    if not folds:
        ax.set_visible(False)
        return
    lo = min(sp["p"] for sp in folds)
    ref = flat if flat is not None else 0.0
    width = ref - lo
    ax.set_xlim(lo - 0.3 * width, ref + 0.6 * width)
    u_max = max(sp["U"] for sp in folds)
    ax.set_ylim(-0.05 * u_max, 2.2 * u_max)
    ax.set_title("the onset loop (zoom)")


#: Keys of the full-GSH thresholds of :func:`plot_threshold_diagram` (after ``gsh_``).
_THRESHOLD_KEYS = (
    "hexagon_fold",
    "flat",
    "stripe_lower",
    "hexagon_upper",
    "hexagon_restable",
    "hexagon_upper2",
)


def _threshold_columns(rows: Sequence[dict[str, Any]]) -> tuple[np.ndarray, dict]:
    """R/h and the thresholds (NaN where not reached) of the radii with a hexagon fold."""
    R = np.array([r["R_over_h"] for r in rows], dtype=float)
    cols = {
        k: np.array([np.nan if r.get(f"gsh_{k}") is None else r[f"gsh_{k}"] for r in rows])
        for k in _THRESHOLD_KEYS
    }
    ok = np.isfinite(cols["hexagon_fold"].astype(float))
    return R[ok], {k: v.astype(float)[ok] for k, v in cols.items()}


def _threshold_bands(ax: Any, R: np.ndarray, c: dict, sigma_max: float) -> None:
    """The full-GSH regions between the thresholds, tinted in the pattern colours."""

    def capped(y: np.ndarray) -> np.ndarray:
        return np.minimum(np.where(np.isfinite(y), y, sigma_max), sigma_max)

    top, labyr_top = capped(c["hexagon_upper"]), capped(c["hexagon_restable"])
    second_top = capped(c["hexagon_upper2"])
    again = c["hexagon_restable"]
    has_again = np.isfinite(again) & (again < sigma_max)
    bands = (
        (c["hexagon_fold"], c["flat"], "hexagonal", 0.12, "//", "hexagons or flat (subcritical)"),
        (c["flat"], c["stripe_lower"], "hexagonal", 0.25, None, "hexagons"),
        (c["stripe_lower"], top, "bistable", 0.3, None, "bistable"),
        (top, labyr_top, "labyrinth", 0.2, None, "stripes"),
        (
            np.where(has_again, labyr_top, np.nan),
            np.where(has_again, second_top, np.nan),
            "bistable",
            0.3,
            "..",
            "bistable again (hexagons restabilised)",
        ),
    )
    for y0, y1, phase, alpha, hatch, label in bands:
        ax.fill_between(
            R,
            y0,
            y1,
            color=PHASE_COLOURS[phase],
            alpha=alpha,
            hatch=hatch,
            label=f"full GSH: {label}",
        )


def _threshold_curves(ax: Any, R: np.ndarray, c: dict, sigma_max: float) -> None:
    """The thresholds as lines, and a marker at the top where hexagons stay stable."""
    for key, style, name in (
        ("hexagon_fold", "o-", "hexagon fold"),
        ("stripe_lower", "s-", "stripes stable from"),
        ("hexagon_upper", "^-", "hexagons unstable from"),
        ("hexagon_restable", "v--", "hexagons stable again from"),
    ):
        if np.any(np.isfinite(c[key])):
            ax.plot(R, c[key], style, color="k", ms=4, lw=1, label=f"full GSH: {name}")
    h_up = c["hexagon_upper"]
    off = np.isfinite(h_up) & (h_up > sigma_max) | ~np.isfinite(h_up)
    if np.any(off):
        ax.plot(
            R[off],
            np.full(off.sum(), sigma_max),
            "^",
            mfc="white",
            mec="k",
            clip_on=False,
            label=f"hexagons stable beyond {sigma_max:g}",
        )


def plot_threshold_diagram(
    rows: Sequence[dict[str, Any]],
    *,
    c1: float = C1_DEFAULT,
    sigma_max: float = 3.0,
    ax=None,
    title: str | None = None,
):
    """Fig. 3 from continuation thresholds over R/h, with the Eq. 3 lines below.

    ``rows`` are dicts with ``R_over_h`` and the full-GSH thresholds ``gsh_hexagon_fold``
    (hexagons -> flat going down), ``gsh_flat`` (the flat onset), ``gsh_stripe_lower``
    (stripes -> hexagons going down), ``gsh_hexagon_upper`` (hexagons -> stripes going
    up) and optionally ``gsh_hexagon_restable`` / ``gsh_hexagon_upper2`` (a second window
    of stable hexagons further up); None where not reached. Radii whose hexagons have no
    fold are left blank.
    """
    R_all = np.array([r["R_over_h"] for r in rows], dtype=float)
    lo, hi = float(np.min(R_all)) / 1.3, float(np.max(R_all)) * 1.3
    fig = plot_phase_diagram(c1=c1, R_over_h=(lo, hi), sigma_max=sigma_max, ax=ax, title=title)
    ax = fig.axes[0] if ax is None else ax
    R, cols = _threshold_columns(rows)
    _threshold_bands(ax, R, cols, sigma_max)
    _threshold_curves(ax, R, cols, sigma_max)
    fold = cols["hexagon_fold"]
    if np.any(np.isfinite(fold)):  # the deepest fold in view (Eq. 3's limit sits higher)
        y0, y1 = ax.get_ylim()
        ax.set_ylim(min(y0, 1.1 * float(np.nanmin(fold))), y1)
    ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def _plot_surface_scan(rows: Sequence[Any], spec: Any) -> Figure:
    """Labels of a scan on a surface (no single curvature, so no Eq. 3 lines): Sigma_e
    along x, eta along y, the marker in the colour of the simulated phase and the
    per-region labels (where the surface has regions) beside it."""
    fig = new_figure(8.8, 1.6 + 0.9 * len(spec.eta))
    ax = fig.add_subplot()
    for label in dict.fromkeys(_scan_label(r) for r in rows):
        sel = [r for r in rows if _scan_label(r) == label]
        ax.scatter(
            [r["sigma_e"] for r in sel],
            [r["eta"] for r in sel],
            s=140,
            c=PHASE_COLOURS.get(label, "grey"),
            edgecolors="k",
            label=label,
            zorder=3,
        )
        for r in sel:
            if r.get("regions"):
                ax.annotate(
                    r["regions"],
                    (r["sigma_e"], r["eta"]),
                    xytext=(0, 11),
                    textcoords="offset points",
                    ha="center",
                    fontsize="x-small",
                )
    ax.set_xlabel(r"excess stress $\Sigma_e$")
    ax.set_ylabel(r"$\eta = 3E_s/E_f$")
    ax.set_yticks(list(spec.eta))
    pad = 0.1 * max(max(spec.sigma_e) - min(spec.sigma_e), 1.0)
    ax.set_xlim(min(spec.sigma_e) - pad, max(spec.sigma_e) + pad)
    ax.set_title(
        f"scan on {spec.geometry} (curvature from the surface; no Eq. 3 lines), "
        f"t_end = {spec.t_end:g}"
    )
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig
