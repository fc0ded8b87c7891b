r"""Pictures of the explorer as PNG bytes: live frames, the Fig. 3 diagram, the ramp.

The live frames are :class:`gsh_pypde.plotting.frames.FrameRenderer` (shared with the
live view and movies of :mod:`gsh_pypde.live`); here are the explorer's own pictures:
the Fig. 3 phase diagram with the scene marked (:class:`DiagramRenderer`) and a stress
ramp drawn point by point (:class:`RampRenderer`). Every picture is drawn on its own
matplotlib :class:`~matplotlib.figure.Figure` with an Agg canvas (no pyplot, no backend
switching) and kept between updates.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..plotting.frames import (
    FrameRenderer,
    GlobeProjection,
    agg_figure,
    figure_png,
    placeholder_png,
    rgba_png,
)
from ._core import PHASE_COLOURS, plot_bifurcation, plot_phase_diagram, theory
from .readout import DIAGRAM_R_RANGE, Scene

__all__ = [
    "DiagramRenderer",
    "FrameRenderer",
    "GlobeProjection",
    "RampRenderer",
    "figure_png",
    "placeholder_png",
    "rgba_png",
]


class DiagramRenderer:
    """The Fig. 3 phase diagram (Eq. 3 boundaries) with a marker at the scene."""

    def __init__(self, *, c1: float, dpi: float = 80.0):
        self.fig = agg_figure(5.4, 3.9, dpi)
        self._draw(c1)

    def _draw(self, c1: float) -> None:
        self.c1 = c1
        self.fig.clear()
        self.ax = self.fig.add_axes((0.13, 0.13, 0.84, 0.78))
        plot_phase_diagram(c1=c1, R_over_h=DIAGRAM_R_RANGE, ax=self.ax, title="Fig. 3 (Eq. 3)")
        self._shade_regions(c1)
        self.ax.legend(fontsize="x-small", loc="upper right")
        self.y0 = self.ax.get_ylim()[0]
        (self.marker,) = self.ax.plot(
            [], [], "o", ms=11, mfc="tab:orange", mec="k", mew=1.5, zorder=5, clip_on=False
        )
        self.note = self.ax.text(0.98, 0.03, "", transform=self.ax.transAxes, ha="right")

    def _shade_regions(self, c1: float) -> None:
        """Tint the Eq. 3 regions in the phase colours and name them."""
        r = np.geomspace(*DIAGRAM_R_RANGE, 200)
        b = theory.boundaries_eq3(1.0 / r, c1)
        top = 1e3  # above any excess stress the explorer offers
        bands = (
            ("flat", np.full_like(r, -top), np.zeros_like(r)),
            ("hexagonal", np.zeros_like(r), b["hexagon_bistable"]),
            ("bistable", b["hexagon_bistable"], b["bistable_labyrinth"]),
            ("labyrinth", b["bistable_labyrinth"], np.full_like(r, top)),
        )
        for name, lo, hi in bands:
            self.ax.fill_between(r, lo, hi, color=PHASE_COLOURS[name], alpha=0.12, lw=0)
        labels = (
            ("flat", 150, -0.6),
            ("hexagonal", 16, 1.2),
            ("bistable", 55, 2.2),
            ("labyrinth", 300, 1.8),
        )
        for name, x, y in labels:
            self.ax.text(x, y, name, fontsize="small", color="0.25", ha="center")

    def render(self, scene: Scene) -> bytes:
        """PNG of the diagram with the marker at (R/h, Sigma_e) of ``scene``."""
        if scene.c1 != self.c1:
            self._draw(scene.c1)
        r0, r1 = DIAGRAM_R_RANGE
        if scene.planar:
            x, style, note = r1, ">", "planar film: R/h -> infinity"
        else:
            x, style, note = min(max(scene.R_over_h, r0), r1), "o", ""
        self.marker.set_data([x], [scene.sigma_e])
        self.marker.set_marker(style)
        self.note.set_text(note)
        self.ax.set_ylim(min(self.y0, scene.sigma_e - 0.2), max(3.0, 1.15 * scene.sigma_e))
        return figure_png(self.fig)


class RampRenderer:
    """U against Sigma_e of a stress ramp, point by point, over the theory curves.

    The theory (Eq. 4 hexagons, U_L = 2 sqrt(Sigma_e), the flat film; Fig. 4 style via
    :func:`gsh_pypde.plotting.plot_bifurcation`) is drawn once; each new point only
    extends the two simulation lines (stress up: blue circles, down: red squares).
    """

    def __init__(self, *, kappa: float, c1: float, sigma_range: tuple[float, float], dpi=80.0):
        self.kappa, self.c1 = kappa, c1
        lo, hi = sigma_range
        self.fig = agg_figure(6.0, 3.9, dpi)
        ax = self.ax = self.fig.add_axes((0.12, 0.13, 0.85, 0.78))
        theory_hi = max(hi, 0.1)  # the theory curves need some Sigma_e > 0
        if kappa > 0:
            plot_bifurcation(
                kappa,
                c1=c1,
                sigma_range=(lo, theory_hi),
                ax=ax,
                title=f"stress ramp, R/h = {1 / kappa:.4g}",
            )
        else:
            self._planar(ax, lo, theory_hi)
        self.lines = {
            "up": ax.plot([], [], "o-", color="tab:blue", ms=4, label="simulation, stress up")[0],
            "down": ax.plot([], [], "s-", color="tab:red", ms=4, label="simulation, stress down")[
                0
            ],
        }
        ax.set_xlim(lo, hi)
        self.y_top = ax.get_ylim()[1]
        ax.legend(fontsize="small", loc="upper left")

    def render(self, points: Sequence[Any]) -> bytes:
        """PNG of the ramp so far; ``points`` have sigma_e, amplitude, direction."""
        top = self.y_top
        for direction, line in self.lines.items():
            sel = [p for p in points if p.direction == direction]
            line.set_data([p.sigma_e for p in sel], [p.amplitude for p in sel])
            top = max([top, *(1.1 * p.amplitude for p in sel)])
        self.ax.set_ylim(top=top)
        return figure_png(self.fig)

    @staticmethod
    def _planar(ax, lo: float, hi: float) -> None:
        s = np.linspace(max(lo, 0.0), hi, 200)
        ax.plot(s, theory.U_labyrinth(s), "r-", label=r"$U_L = 2\sqrt{\Sigma_e}$")
        ax.plot([lo, 0.0], [0.0, 0.0], "k-", lw=1)
        ax.plot([0.0, hi], [0.0, 0.0], "k--", lw=1)
        ax.set_xlabel(r"excess stress $\Sigma_e$")
        ax.set_ylabel(r"amplitude $U = \max u - \min u$  [h]")
        ax.set_title("stress ramp, planar film")
