r"""The thresholds an experiment sees, over R/h: Eq. 3, linear stability, Maxwell points
and the depinning band of hexagon-stripe fronts in one figure.

:func:`plot_thresholds` puts :math:`R/h` on a logarithmic x axis (the flat film, if
given, at a separate tick on the right) and :math:`\Sigma_e` on a symmetric-log y axis
(linear within :data:`LINTHRESH` of zero, so that the hexagon folds near zero and the
stability limits near 30 are both readable):

* the three lines of main-text Eq. 3 (:func:`gsh_pypde.theory.boundaries_eq3`);
* the linear-stability limits of the full GSH on the minimal cell (rows of
  :func:`gsh_pypde.workflows.continuation.thresholds_table`: the hexagon fold, the
  stripes' lower limit, the hexagons' upper limit) and, where given, the Bloch limit
  over the whole Brillouin zone;
* the hexagon-stripe Maxwell points (k_c, and with relaxed wavenumbers where given);
* the depinning band of the fronts (:func:`gsh_pypde.workflows.fronts.depinning_stresses`):
  a bar from :math:`\Sigma_{d-}` to :math:`\Sigma_{d+}`, open (an arrow) where the
  stripes never invaded up to the largest stress scanned, one per front orientation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..constants import C1_DEFAULT
from ..theory import boundaries_eq3
from .style import axes_or_new

__all__ = ["plot_thresholds"]

#: the y axis is linear within +-LINTHRESH, logarithmic outside
LINTHRESH = 0.1
#: line styles of the three Eq. 3 lines
_EQ3 = (
    ("hexagon_onset", "Eq. 3: hexagons end (going down)", ":"),
    ("hexagon_bistable", "Eq. 3: hexagons | bistable", "--"),
    ("bistable_labyrinth", "Eq. 3: bistable | labyrinths", "-."),
)
#: linear-stability limits of the continuation rows: key, label, marker
_STABILITY = (
    ("gsh_hexagon_fold", "hexagon fold (full GSH)", "v"),
    ("gsh_stripe_lower", "stripes unstable below (full GSH)", "<"),
    ("gsh_hexagon_upper", "hexagons unstable above (k_c cell)", "^"),
)


def _x(R: float, flat_x: float) -> float:
    return flat_x if not R else float(R)


def plot_thresholds(
    fronts: Sequence[Mapping[str, Any]],
    *,
    stability: Sequence[Mapping[str, Any]] = (),
    bloch: Mapping[float, float] | None = None,
    c1: float = C1_DEFAULT,
    ax=None,
    title: str | None = None,
):
    r"""Eq. 3, the stability limits, the Maxwell points and the depinning band over R/h.

    Args:
        fronts: one dict per radius and front orientation: ``R_over_h`` (0: the flat
            film), ``sigma_d_lower`` and ``sigma_d_upper`` (None: not found in the scan),
            ``sigma_scan`` (the (lo, hi) of the stresses scanned), ``maxwell_kc`` and
            optionally ``maxwell_relaxed``, ``orientation`` (``"parallel"``, the
            default, or ``"oblique"``: drawn beside it in another colour) and
            ``whole_scan`` (the motion, +1, 0 or -1, where it did not change over the
            scan) and ``motions`` (pairs of stress and motion, one per run: small
            markers beside the band).
        stability: rows of :func:`~gsh_pypde.workflows.continuation.thresholds_table`
            (``R_over_h`` and the ``gsh_*`` thresholds; None where not reached).
        bloch: R/h -> the hexagons' Bloch stability limit over the whole zone.
        c1: the constant of Eq. 3's lines.
    """
    fig, ax = axes_or_new(ax, size=(8.6, 5.0))
    radii = [float(r["R_over_h"]) for r in fronts] + [float(r["R_over_h"]) for r in stability]
    curved = [R for R in radii if R > 0] or [40.0]
    lo, hi = min(curved) / 1.4, max(curved) * 1.4
    flat_x = hi * 1.6
    R = np.geomspace(lo, hi, 200)
    eq3 = boundaries_eq3(1.0 / R, c1)
    for key, label, ls in _EQ3:
        ax.plot(R, eq3[key], "k", ls=ls, lw=1.0, label=label)
    _stability(ax, stability, bloch or {}, flat_x)
    _fronts(ax, fronts, flat_x)
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=LINTHRESH, linscale=0.6)
    ticks = [t for t in (-1.0, -0.1, 0.0, 0.1, 1.0, 10.0) if t >= ax.get_ylim()[0]]
    ax.set_yticks(ticks, [f"{t:g}" for t in ticks])
    xmax = flat_x * 1.3 if any(not r["R_over_h"] for r in fronts) else hi
    ax.set_xlim(lo, xmax)
    if xmax > hi:
        ax.axvline(hi * 1.25, color="0.7", lw=0.8)
        ticks = [t for t in (20, 40, 100, 200, 500, 1000) if lo <= t <= hi]
        ax.set_xticks([*ticks, flat_x], [*map(str, ticks), "flat"])
    ax.set_xlabel("R / h (log)")
    ax.set_ylabel(rf"excess stress $\Sigma_e$ (symmetric log, linear within $\pm${LINTHRESH:g})")
    ax.set_title(title or "thresholds over R/h: Eq. 3, linear stability, Maxwell, fronts")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def _stability(ax, rows, bloch: Mapping[float, float], flat_x: float) -> None:
    for key, label, marker in _STABILITY:
        pts = [(_x(r["R_over_h"], flat_x), r.get(key)) for r in rows]
        pts = [(x, y) for x, y in pts if y is not None and math.isfinite(y)]
        if pts:
            xs, ys = zip(*sorted(pts), strict=True)
            ax.plot(xs, ys, color="tab:green", marker=marker, ms=5, lw=0.8, label=label)
    if bloch:
        xs = [_x(R, flat_x) for R in bloch]
        ax.plot(
            xs,
            list(bloch.values()),
            "*",
            color="darkgreen",
            ms=10,
            ls="none",
            label="hexagons Bloch-unstable above",
        )


#: colour of the depinning band and x offset (factor) of each front orientation
_ORIENTATION_STYLE = {"parallel": ("tab:purple", 1.0), "oblique": ("tab:cyan", 1.13)}
#: motion over a whole scan without a threshold: colour, label
_WHOLE_SCAN = {
    1: ("tab:blue", "hexagons invade (whole scan)"),
    0: ("tab:purple", "fronts pinned (whole scan)"),
    -1: ("tab:red", "stripes invade (whole scan)"),
}


def _fronts(ax, rows, flat_x: float) -> None:
    labelled = set()

    def once(name: str) -> str | None:
        if name in labelled:
            return None
        labelled.add(name)
        return name

    for r in rows:
        orientation = r.get("orientation", "parallel")
        colour, offset = _ORIENTATION_STYLE.get(orientation, ("tab:grey", 1.0))
        x = _x(r["R_over_h"], flat_x) * offset
        lo_d, up_d = r.get("sigma_d_lower"), r.get("sigma_d_upper")
        scan_lo, scan_hi = (float(v) for v in r["sigma_scan"])
        if lo_d is None and up_d is None and r.get("whole_scan") is not None:
            c, name = _WHOLE_SCAN[int(r["whole_scan"])]
            ax.plot([x, x], [scan_lo, scan_hi], color=c, lw=2, label=once(name))
        if lo_d is not None or up_d is not None:
            bottom = lo_d if lo_d is not None else scan_lo
            top = up_d if up_d is not None else scan_hi
            band = f"fronts pinned ({orientation} stripes)"
            ax.plot(
                [x, x],
                [bottom, top],
                color=colour,
                lw=7,
                alpha=0.45,
                solid_capstyle="butt",
                label=once(band),
            )
            if lo_d is not None:
                ax.plot(
                    x,
                    lo_d,
                    "_",
                    color=colour,
                    ms=14,
                    mew=2,
                    label=once(r"$\Sigma_{d-}$: hexagons invade below"),
                )
            if up_d is None:
                ax.annotate(
                    "", (x, top * 1.3), (x, top), arrowprops={"arrowstyle": "->", "color": colour}
                )
            else:
                ax.plot(
                    x,
                    up_d,
                    "_",
                    color="tab:red",
                    ms=14,
                    mew=2,
                    label=once(r"$\Sigma_{d+}$: stripes invade above"),
                )
        _runs(ax, r.get("motions", ()), x / 1.09, once)
        for key, marker, name in (
            ("maxwell_kc", "o", "Maxwell point (k_c)"),
            ("maxwell_relaxed", "s", "Maxwell point (relaxed wavenumbers)"),
        ):
            if r.get(key) is not None and offset == 1.0:
                ax.plot(
                    x,
                    r[key],
                    marker,
                    color="tab:orange",
                    mec="k",
                    ms=6,
                    ls="none",
                    label=once(name),
                )


def _runs(ax, motions, x: float, once) -> None:
    """Small markers at the stresses run, coloured by the motion seen there."""
    for motion in (1, 0, -1):
        ys = [float(s) for s, m in motions if int(m) == motion]
        if ys:
            colour, name = _WHOLE_SCAN[motion]
            name = "run: " + name.replace(" (whole scan)", "")
            ax.plot([x] * len(ys), ys, ".", color=colour, ms=3, ls="none", label=once(name))
