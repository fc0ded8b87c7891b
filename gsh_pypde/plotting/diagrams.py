"""Diagrams of the paper's theory: the Fig. 3 phase diagram and the Fig. 4 bifurcation
(hysteresis) diagram, with simulation results drawn on top.

The analytic curves come from :mod:`gsh_pypde.theory` (Eq. 3 boundaries, Eq. 4 hexagon
amplitude, U_L = 2 sqrt(Sigma_e)); pattern types in :data:`~.style.PHASE_COLOURS`,
sweep directions in :data:`~.style.DIRECTION_STYLES`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.collections import PathCollection
from matplotlib.lines import Line2D
from matplotlib.ticker import NullFormatter

from .. import theory
from ..constants import C1_DEFAULT
from .style import DIRECTION_STYLES, PHASE_COLOURS, axes_or_new

if TYPE_CHECKING:
    from ..fitting import FitC1Result

#: Above this ratio of the largest to the smallest observed Sigma_e the figure's
#: stress axis is logarithmic (the Eq. 3 lines then appear as straight lines).
LOG_SIGMA_RATIO = 30.0

__all__ = ["THRESHOLDS", "plot_bifurcation", "plot_fit_c1", "plot_phase_diagram"]


def plot_phase_diagram(
    *,
    c1: float = C1_DEFAULT,
    R_over_h: Sequence[float] = (10.0, 1000.0),
    sigma_max: float = 3.0,
    points: Sequence[dict[str, Any]] | None = None,
    ax=None,
    title: str | None = None,
):
    """Phase diagram in the style of Fig. 3: Sigma_e against R/h (log axis).

    Draws the Eq. 3 boundaries kappa^2/c1^2 and 4 kappa^2/c1^2 and the lower hexagon
    limit -kappa^2/(20 c1^2); ``points`` (dicts with ``R_over_h``, ``sigma_e`` and
    ``morphology``) are simulation results drawn on top.
    """
    fig, ax = axes_or_new(ax, size=(7.2, 4.8))
    r = np.geomspace(R_over_h[0], R_over_h[1], 400)
    b = theory.boundaries_eq3(1.0 / r, c1)
    ax.plot(r, b["hexagon_bistable"], "k-", label=r"$\kappa^2/c_1^2$ (hexagonal | bistable)")
    ax.plot(r, b["bistable_labyrinth"], "k--", label=r"$4\kappa^2/c_1^2$ (bistable | labyrinth)")
    ax.plot(r, b["hexagon_onset"], "k:", label=r"$-\kappa^2/(20c_1^2)$ (hysteresis)")
    ax.axhline(0.0, color="0.5", lw=0.8)
    if points:
        for label, colour in PHASE_COLOURS.items():
            sel = [p for p in points if p.get("morphology") == label]
            if sel:
                ax.scatter(
                    [p["R_over_h"] for p in sel],
                    [p["sigma_e"] for p in sel],
                    c=colour,
                    edgecolors="k",
                    label=label,
                    zorder=3,
                )
    ax.set_xscale("log")
    ax.set_xlim(*R_over_h)
    ax.set_ylim(min(-0.2, float(np.min(b["hexagon_onset"]))), sigma_max)
    ax.set_xlabel("effective radius R / h")
    ax.set_ylabel(r"excess stress $\Sigma_e$")
    ax.legend(fontsize="small", loc="upper left")
    ax.set_title(title or f"phase diagram (Eq. 3, c1 = {c1:g})")
    return fig


def _theory_curves(ax: Any, b: dict, bu: float, lo: float, hi: float) -> None:
    """Eq. 4 hexagons (stable solid, unstable dashed), U_L and the flat film."""
    hex_c, lab_c, flat_c = PHASE_COLOURS["hexagonal"], PHASE_COLOURS["labyrinth"], "0.35"
    s0 = theory.hexagon_existence_threshold(bu)
    s_lab = b["bistable_labyrinth"]
    s_h = np.linspace(max(lo, s0), min(hi, s_lab), 400)
    ax.plot(s_h, theory.U_hexagon(s_h, bu), "-", color=hex_c, lw=2, label=r"hexagons $U_H$ (Eq. 4)")
    if hi > s_lab:
        s_h = np.linspace(s_lab, hi, 100)
        ax.plot(s_h, theory.U_hexagon(s_h, bu), "--", color=hex_c, lw=1)
    s_u = np.linspace(max(lo, s0), 0.0, 100)
    if s_u.size and s_u[0] < 0:
        ax.plot(s_u, theory.U_hexagon(s_u, bu, branch="unstable"), ":", color=hex_c, lw=1.2)
    s_hex = min(b["hexagon_bistable"], hi)
    s_l = np.linspace(0.0, s_hex, 200)
    ax.plot(s_l, theory.U_labyrinth(s_l), "--", color=lab_c, lw=1)
    s_l = np.linspace(s_hex, hi, 400)
    ax.plot(
        s_l,
        theory.U_labyrinth(s_l),
        "-",
        color=lab_c,
        lw=2,
        label=r"labyrinths $U_L = 2\sqrt{\Sigma_e}$",
    )
    ax.plot([lo, 0.0], [0.0, 0.0], "-", color=flat_c, lw=2, label="flat film")
    ax.plot([0.0, hi], [0.0, 0.0], "--", color=flat_c, lw=1)


#: Threshold lines of the bifurcation diagram: key of boundaries_eq3, label.
THRESHOLDS = (
    ("hexagon_onset", r"$-\kappa^2/20c_1^2$" "\nhexagons vanish"),
    ("hexagon_bistable", r"$\kappa^2/c_1^2$" "\nbistable from"),
    ("bistable_labyrinth", r"$4\kappa^2/c_1^2$" "\nlabyrinths only"),
)


def _threshold_lines(ax: Any, b: dict, lo: float, hi: float) -> None:
    for key, label in THRESHOLDS:
        s = float(b[key])
        if lo < s < hi:
            ax.axvline(s, color="0.45", ls=":", lw=1.2)
            ax.text(
                s,
                0.99,
                label,
                transform=ax.get_xaxis_transform(),
                rotation=90,
                ha="right",
                va="top",
                fontsize="x-small",
                color="0.25",
            )


def _sweep_branch(ax: Any, sweep: Mapping[str, Any]) -> None:
    """Points of one branch filled with their pattern colour, joined by arrows in the
    direction colour."""
    direction = sweep.get("direction", "up")
    style = DIRECTION_STYLES.get(direction, DIRECTION_STYLES["up"])
    s = np.asarray(sweep["sigma_e"], dtype=float)
    amp = np.asarray(sweep["amplitude"], dtype=float)
    morph = list(sweep.get("morphology") or [None] * len(s))
    faces = [PHASE_COLOURS.get(m, "white") if m else "white" for m in morph]
    ax.plot(s, amp, ls=style["ls"], color=style["color"], lw=1.2, alpha=0.85, zorder=3)
    ax.scatter(
        s,
        amp,
        marker=style["marker"],
        c=faces,
        edgecolors=style["color"],
        linewidths=1.2,
        s=46,
        zorder=4,
        label=sweep.get("label", style["text"]),
    )
    for i in range(len(s) - 1):  # an arrow head half-way along each step of the sweep
        p0, p1 = np.array([s[i], amp[i]]), np.array([s[i + 1], amp[i + 1]])
        ax.annotate(
            "",
            xy=tuple(p0 + 0.62 * (p1 - p0)),
            xytext=tuple(p0 + 0.38 * (p1 - p0)),
            arrowprops={"arrowstyle": "-|>", "color": style["color"], "lw": 1.2},
            zorder=5,
        )


def _bifurcation_legend(ax: Any, sweeps: Sequence[Mapping[str, Any]]) -> None:
    handles, _ = ax.get_legend_handles_labels()
    handles = [h for h in handles if not isinstance(h, PathCollection)]
    directions = [sw.get("direction", "up") for sw in sweeps]
    for d in dict.fromkeys(directions):
        st = DIRECTION_STYLES.get(d, DIRECTION_STYLES["up"])
        handles.append(
            Line2D(
                [],
                [],
                color=st["color"],
                ls=st["ls"],
                marker=st["marker"],
                mfc="white",
                label=f"simulation, {st['text']}",
            )
        )
    seen = {m for sw in sweeps for m in (sw.get("morphology") or []) if m}
    for m in (k for k in PHASE_COLOURS if k in seen):
        handles.append(
            Line2D(
                [], [], ls="", marker="o", mfc=PHASE_COLOURS[m], mec="0.3", label=f"pattern: {m}"
            )
        )
    ax.legend(handles=handles, fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))


def plot_bifurcation(
    kappa: float | None,
    *,
    c1: float = C1_DEFAULT,
    sigma_range: tuple[float, float] | None = None,
    sweeps: Sequence[dict[str, Any]] | None = None,
    ax=None,
    title: str | None = None,
):
    """Bifurcation diagram in the style of Fig. 4: amplitude U = max u - min u.

    Analytic curves in the pattern colours (:data:`PHASE_COLOURS`): U_H (Eq. 4, stable
    solid, beyond its range dashed, unstable dotted), U_L = 2 sqrt(Sigma_e) and the flat
    film; dotted verticals, labelled, at the Eq. 3 thresholds. ``sweeps`` are dicts with
    ``sigma_e`` and ``amplitude`` lists, an optional ``direction`` ('up' or 'down': line
    colour, marker and arrows along the sweep, :data:`DIRECTION_STYLES`), an optional
    ``morphology`` list (marker fill: pattern colour) and ``label``. Without a curvature
    (``kappa`` None or 0: a flat film, or a surface whose curvature varies) only the
    sweeps are drawn.
    """
    fig, ax = axes_or_new(ax, size=(8.4, 4.6))
    if kappa:  # the closed forms need one curvature h / R > 0
        b = theory.boundaries_eq3(kappa, c1)
        bu = theory.Bu_star_leading(kappa, c1)
        lo, hi = sigma_range or (2.0 * b["hexagon_onset"], 1.25 * b["bistable_labyrinth"])
        _theory_curves(ax, b, bu, lo, hi)
        _threshold_lines(ax, b, lo, hi)
    else:
        lo, hi = sigma_range or (-0.5, 8.0)
    for sweep in sweeps or ():
        _sweep_branch(ax, sweep)
    ax.set_xlim(lo, hi)
    ax.set_ylim(bottom=-0.05 * max(ax.get_ylim()[1], 1.0))
    ax.set_xlabel(r"excess stress $\Sigma_e = \sigma/\sigma_c - 1$  (dimensionless)")
    ax.set_ylabel(r"amplitude $U = \max u - \min u$  [h]")
    _bifurcation_legend(ax, list(sweeps or ()))
    where = f"$R/h$ = {1 / kappa:.4g}" if kappa else "no single curvature: no closed forms"
    ax.set_title(title or f"bifurcation diagram, {where} ($c_1$ = {c1:g})")
    return fig


def plot_fit_c1(result: FitC1Result, ax=None):
    """The observations on the Fig. 3 phase diagram (Sigma_e against R/h) with the
    Eq. 3 lines at the fitted c1 (:func:`gsh_pypde.plotting.plot_phase_diagram`), the
    band the lines sweep over the confidence interval, and the misclassified rows
    ringed. Draws on ``ax`` or a new Figure, which it returns."""
    obs = result.observations
    r = np.array([o.R_over_h for o in obs])
    s = np.array([o.sigma_e for o in obs])
    lo, hi = result.interval
    fig = plot_phase_diagram(
        c1=result.c1,
        R_over_h=(float(r.min()) / 1.5, float(r.max()) * 1.5),
        sigma_max=float(s.max()) * 1.3,
        points=[{"R_over_h": o.R_over_h, "sigma_e": o.sigma_e, "morphology": o.phase} for o in obs],
        ax=ax,
        title=_fit_title(result),
    )
    ax = ax if ax is not None else fig.axes[0]
    if lo is not None and hi is not None:
        rr = np.geomspace(float(r.min()) / 1.5, float(r.max()) * 1.5, 200)
        b_lo, b_hi = theory.boundaries_eq3(1 / rr, hi), theory.boundaries_eq3(1 / rr, lo)
        for i, key in enumerate(("hexagon_bistable", "bistable_labyrinth")):
            label = f"lines for c1 in the {result.level:.0%} interval" if i == 0 else None
            ax.fill_between(rr, b_lo[key], b_hi[key], color="0.5", alpha=0.3, lw=0, label=label)
    wrong = result.misclassified
    if wrong:
        ax.scatter(
            [o.R_over_h for o, _ in wrong],
            [o.sigma_e for o, _ in wrong],
            s=160,
            facecolors="none",
            edgecolors="k",
            linewidths=1.5,
            label=f"misclassified by Eq. 3 ({len(wrong)})",
            zorder=4,
        )
    if float(s.max()) > LOG_SIGMA_RATIO * float(s.min()):
        ax.set_yscale("log")
        ax.set_ylim(float(s.min()) / 2.0, float(s.max()) * 2.0)
        for line in ax.lines:  # the hysteresis limit is negative: not on a log axis
            if np.all(np.asarray(line.get_ydata(), dtype=float) <= 0):
                line.set_label("_nolegend_")
    _radius_ticks(ax)
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def _radius_ticks(ax) -> None:
    """Ticks at 1, 2, 5 times powers of ten of R/h, no minor labels (the range of the
    observations is often less than a decade)."""
    lo, hi = ax.get_xlim()
    decades = range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
    ticks = [m * 10.0**d for d in decades for m in (1, 2, 5) if lo <= m * 10.0**d <= hi]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_formatter(NullFormatter())


def _fit_title(result: FitC1Result) -> str:
    lo, hi = (f"{e:.4g}" if e is not None else "unbounded" for e in result.interval)
    return (
        f"c1 = {result.c1:.4g} ({result.level:.0%} interval {lo} .. {hi}), "
        f"{len(result.observations)} observations, {len(result.misclassified)} misclassified"
    )
