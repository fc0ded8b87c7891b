r"""Pictures of the explorer as PNG bytes: live frames, the Fig. 3 diagram, the ramp.

Every picture is drawn on its own matplotlib :class:`~matplotlib.figure.Figure` with an
Agg canvas (no pyplot, no backend switching) and kept between updates: a new frame only
replaces image data, line data and texts, which keeps a frame at a few tens of ms.

Colours follow the paper: inward displacement (:math:`u < 0`) red, outward blue, on a
scale symmetric about :math:`u = 0` (``'RdBu'``).

A sphere is shown as a shaded orthographic view (:class:`GlobeProjection`, that is
:class:`gsh_pypde.rendering.GlobeView`): every pixel of the visible hemisphere is the
band-limited field evaluated exactly at that point of the sphere (spectral
interpolation), so the picture has no resampling artefacts; a torus as a shaded view of
:class:`gsh_pypde.rendering.TorusView`.
"""

from __future__ import annotations

import io
import logging
import math
from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib import cm, colors
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.image import imsave

from ._core import (
    PHASE_COLOURS,
    U_LABEL,
    WRINKLE_CMAP,
    GlobeView,
    TorusView,
    plot_bifurcation,
    plot_phase_diagram,
    theory,
)
from .readout import DIAGRAM_R_RANGE, Scene

__all__ = [
    "DiagramRenderer",
    "FrameRenderer",
    "GlobeProjection",
    "RampRenderer",
    "figure_png",
    "grid_kind",
    "placeholder_png",
    "rgba_png",
]

_logger = logging.getLogger(__name__)

_U_LABEL = U_LABEL

#: The orthographic sphere view (kept under its first name).
GlobeProjection = GlobeView


def figure_png(fig: Figure) -> bytes:
    """The figure as PNG bytes (Agg)."""
    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buf)
    return buf.getvalue()


def _new_figure(width: float, height: float, dpi: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def placeholder_png(text: str, *, dpi: float = 80.0) -> bytes:
    """A frame-sized PNG with a grey message (before the first run)."""
    fig = _new_figure(8.4, 3.6, dpi)
    fig.text(0.5, 0.5, text, ha="center", va="center", color="0.35", fontsize="large")
    return figure_png(fig)


def _symmetric(values: np.ndarray) -> float:
    v = float(np.nanmax(np.abs(values))) if values.size else 0.0
    return v if v > 0 and math.isfinite(v) else 1.0


#: Mantissas of the colour and axis limits: limits change only when the data outgrow
#: them, so that most frames redraw only the field, the curves and the title. Steps of
#: at most 26 % (the E10 series), so that the colours lose little saturation.
_NICE = (1.0, 1.25, 1.6, 2.0, 2.5, 3.2, 4.0, 5.0, 6.3, 8.0, 10.0)


def _nice_ceiling(x: float) -> float:
    """Smallest number m 10^k >= x with m in :data:`_NICE` (1 for x <= 0)."""
    if not (x > 0 and math.isfinite(x)):
        return 1.0
    e = 10.0 ** math.floor(math.log10(x))
    return next(n * e for n in _NICE if x <= n * e * (1 + 1e-12))


def _nice_range(lo: float, hi: float) -> tuple[float, float]:
    """Limits enclosing [lo, hi] with 10 % room, each end a 'nice' number or 0."""
    span = max(hi - lo, abs(hi), abs(lo), 1e-12)
    lo, hi = lo - 0.1 * span, hi + 0.1 * span
    return (-_nice_ceiling(-lo) if lo < 0 else 0.0), (_nice_ceiling(hi) if hi > 0 else 0.0)


class FrameRenderer:
    r"""Live frame: the field in the paper's colours, and U(t), F(t) beside it.

    Args:
        grid: the simulation grid (sphere surface grid, torus grid or 2D CartesianGrid).
        t_span: simulated time of the run (x range of the time series); None: grow.
        dpi: resolution of the PNG (the figure is 8.4 x 3.6 inches).
        npix: pixels across the globe view on a sphere (default: the panel's height in
            pixels, 2.9 dpi); the torus view is 1.25 times wider.
        blit: redraw only what changed when the limits stay (False: whole figure).

    The colour scale is symmetric about u = 0 with the limit :math:`\max|u|` rounded up
    to the E10 series 1, 1.25, 1.6, 2, 2.5, ... (at most 26 % above :math:`\max|u|`), so
    that it changes only now and then while a pattern grows. While no limit changes, a
    frame restores the saved background (axes, ticks, colour bar) and draws only the
    field, the two curves and the title (blitting), several times faster than drawing
    the whole figure.
    """

    def __init__(
        self,
        grid: Any,
        *,
        t_span: float | None = None,
        dpi: float = 80.0,
        npix: int | None = None,
        blit: bool = True,
    ):
        self.grid = grid
        self.blit = blit
        self.t_span = t_span
        self.kind = grid_kind(grid)
        # the field panel is 2.9 inches tall: one picture pixel per figure pixel
        npix = npix or max(16, round(2.9 * dpi))
        self.view: Any = None
        if self.kind == "sphere":
            self.view = GlobeProjection(grid, npix=npix)
        elif self.kind == "torus":
            self.view = TorusView(grid, npix=round(1.25 * npix))
        self.sphere = self.kind == "sphere"
        self.globe = self.view if self.sphere else None
        self.cmap = matplotlib.colormaps[WRINKLE_CMAP]
        fig = _new_figure(8.4, 3.6, dpi)
        self.fig = fig
        self.ax_field = fig.add_axes((0.01, 0.06, 0.42, 0.8))
        self.ax_cbar = fig.add_axes((0.44, 0.12, 0.015, 0.68))
        self.ax_hist = fig.add_axes((0.58, 0.16, 0.33, 0.66))
        self._field_axes()
        fig.colorbar(self.mappable, cax=self.ax_cbar).set_label(_U_LABEL, fontsize="x-small")
        self.ax_cbar.tick_params(labelsize="x-small")
        (self.line_u,) = self.ax_hist.plot([], [], "k-", lw=1.5, label="U = max u - min u")
        self.ax_hist.set_xlabel("simulated time t  (dimensionless)", fontsize="small")
        self.ax_hist.set_ylabel("U = max u - min u  [h]", fontsize="small")
        self.ax_e = self.ax_hist.twinx()
        (self.line_e,) = self.ax_e.plot([], [], color="tab:green", lw=1.2, label="energy F")
        self.ax_e.set_ylabel("energy F  (dimensionless)", color="tab:green", fontsize="small")
        for ax in (self.ax_hist, self.ax_e):
            ax.tick_params(labelsize="x-small")
        self.title = fig.text(0.01, 0.94, "", fontsize="medium", va="center")
        self._dynamic = (
            (self.ax_field, self.im),
            (self.ax_hist, self.line_u),
            (self.ax_e, self.line_e),
            (fig, self.title),
        )
        for _, artist in self._dynamic:
            artist.set_animated(True)
        self._limits: tuple | None = None
        self._background: Any = None
        self.full_draws = 0  #: how many frames drew the whole figure

    def _field_axes(self) -> None:
        if self.view is not None:
            x0, x1, y0, y1 = self.view.extent
            blank = np.zeros((*self._picture_shape(), 4))
            self.im = self.ax_field.imshow(
                blank, origin="upper", extent=(x0, x1, y0, y1), interpolation="antialiased"
            )
            self.mappable = cm.ScalarMappable(norm=colors.Normalize(-1, 1), cmap=self.cmap)
            self.ax_field.set_axis_off()
        else:
            (x0, x1), (y0, y1) = self.grid.axes_bounds
            self.im = self.ax_field.imshow(
                np.zeros(self.grid.shape).T,
                origin="lower",
                extent=(x0, x1, y0, y1),
                cmap=WRINKLE_CMAP,
                vmin=-1,
                vmax=1,
                interpolation="bilinear",
            )
            self.mappable = self.im
            self.ax_field.set_xlabel("x / h", fontsize="small")
            self.ax_field.set_ylabel("y / h", fontsize="small")
            self.ax_field.tick_params(labelsize="x-small")
        self.ax_field.set_aspect("equal")

    def _picture_shape(self) -> tuple[int, int]:
        if self.sphere:
            return self.view.alpha.shape
        return (self.view.height, self.view.npix)

    def _wanted_limits(self, data: np.ndarray, h: np.ndarray | None) -> tuple:
        vmax = _nice_ceiling(_symmetric(data))
        if h is None or not len(h):
            return (vmax, None, None, None)
        t_hi = float(h[:, 0].max())
        t_span = self.t_span if self.t_span and t_hi <= self.t_span else _nice_ceiling(t_hi)
        u_top = _nice_ceiling(1.1 * float(h[:, 1].max()))
        e_lim = _nice_range(float(h[:, 2].min()), float(h[:, 2].max()))
        old = self._limits
        if old is not None and old[1] is not None:
            # keep limits that still hold the data: fewer full redraws
            u_top = old[2] if old[2] >= float(h[:, 1].max()) else u_top
            lo, hi = old[3]
            if lo <= h[:, 2].min() and h[:, 2].max() <= hi:
                e_lim = old[3]
        return (vmax, (0.0, t_span), u_top, e_lim)

    def _apply(self, limits: tuple) -> None:
        vmax, xlim, u_top, e_lim = limits
        self.mappable.set_clim(-vmax, vmax)
        if xlim is not None:
            self.ax_hist.set_xlim(*xlim)
            self.ax_hist.set_ylim(0.0, u_top)
            self.ax_e.set_ylim(*e_lim)
        self.fig.canvas.draw()  # everything but the animated artists
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
        self._limits = limits
        self.full_draws += 1

    def draw(
        self,
        data: np.ndarray,
        *,
        t: float,
        energy: float,
        amplitude: float,
        history: Sequence[tuple[float, float, float]] = (),
        caption: str = "",
    ) -> np.ndarray:
        """One frame as an RGBA array (height, width, 4) of uint8, a view of the canvas
        (copy it to keep it). ``history`` holds (t, U, F) of the frames so far."""
        data = np.asarray(data, dtype=float)
        h = np.asarray(history, dtype=float).reshape(-1, 3) if len(history) else None
        limits = self._wanted_limits(data, h)
        if self.view is not None:
            norm = colors.Normalize(-limits[0], limits[0])
            self.im.set_data(self.view.rgba(data, norm, self.cmap))
        else:
            self.im.set_data(data.T)
        if h is not None:
            self.line_u.set_data(h[:, 0], h[:, 1])
            self.line_e.set_data(h[:, 0], h[:, 2])
        self.title.set_text(
            f"t = {t:.0f}   F = {energy:.4g}   U = max u - min u = {amplitude:.3g} h"
            + (f"   {caption}" if caption else "")
        )
        if limits != self._limits or not self.blit:
            self._apply(limits)
        else:
            self.fig.canvas.restore_region(self._background)
        for owner, artist in self._dynamic:
            owner.draw_artist(artist)
        return np.asarray(self.fig.canvas.buffer_rgba())

    def render(self, data: np.ndarray, **kwargs: Any) -> bytes:
        """PNG of one frame (arguments as for :meth:`draw`)."""
        return rgba_png(self.draw(data, **kwargs))


def rgba_png(rgba: np.ndarray) -> bytes:
    """PNG bytes of an RGBA image array."""
    buf = io.BytesIO()
    # zlib level 3: 3x faster than the default 6, about 8 % larger files
    imsave(buf, rgba, format="png", pil_kwargs={"compress_level": 3})
    return buf.getvalue()


def grid_kind(grid: Any) -> str:
    """``"sphere"``, ``"torus"`` or ``"planar"`` (a 2D Cartesian grid); ValueError else."""
    if hasattr(grid, "radius") and list(getattr(grid, "axes", [])) == ["theta", "phi"]:
        return "sphere"
    if hasattr(getattr(grid, "surface", None), "R2"):
        return "torus"
    if getattr(grid, "num_axes", None) == 2 and hasattr(grid, "axes_bounds"):
        return "planar"
    raise ValueError(
        f"no live picture for a {type(grid).__name__} (allowed: sphere, torus, 2D planar grid)"
    )


class DiagramRenderer:
    """The Fig. 3 phase diagram (Eq. 3 boundaries) with a marker at the scene."""

    def __init__(self, *, c1: float, dpi: float = 80.0):
        self.fig = _new_figure(5.4, 3.9, dpi)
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
        self.fig = _new_figure(6.0, 3.9, dpi)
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
