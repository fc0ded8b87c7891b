r"""Live frames as RGBA arrays and PNG bytes: the field in the paper's colours beside
its U(t) and F(t), for the live view and movies (:mod:`gsh_pypde.live`) and the
explorer (:mod:`gsh_pypde.explore`).

Every picture is drawn on its own matplotlib :class:`~matplotlib.figure.Figure` with an
Agg canvas (no pyplot, no backend switching) and kept between updates: a new frame only
replaces image data, line data and texts, which keeps a frame at a few tens of ms.

A sphere is shown as a shaded orthographic view (:class:`GlobeProjection`, that is
:class:`gsh_pypde.rendering.GlobeView`): every pixel of the visible hemisphere is the
band-limited field evaluated exactly at that point of the sphere (spectral
interpolation), so the picture has no resampling artefacts; a surface of revolution
(torus, spheroid) as a shaded view of :class:`gsh_pypde.rendering.RevolutionView`; a
planar patch as an image.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import cm, colors
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.image import imsave

from ..grids.views import grid_view
from ..rendering import GlobeView, RevolutionView
from .style import U_LABEL, WRINKLE_CMAP, symmetric_limit, wrinkle_cmap

__all__ = [
    "FRAME_VIEWS",
    "FrameRenderer",
    "GlobeProjection",
    "agg_figure",
    "colour_limit",
    "figure_png",
    "placeholder_png",
    "rgba_png",
]

#: The orthographic sphere view (kept under its first name).
GlobeProjection = GlobeView

#: The grid views (:func:`gsh_pypde.grids.grid_view`) a live frame can show.
FRAME_VIEWS = ("planar", "sphere", "revolution")


def figure_png(fig: Figure) -> bytes:
    """The figure as PNG bytes (Agg)."""
    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buf)
    return buf.getvalue()


def agg_figure(width: float, height: float, dpi: float) -> Figure:
    """A figure of ``width`` x ``height`` inches at ``dpi`` with an Agg canvas."""
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def placeholder_png(text: str, *, dpi: float = 80.0) -> bytes:
    """A frame-sized PNG with a grey message (before the first run)."""
    fig = agg_figure(8.4, 3.6, dpi)
    fig.text(0.5, 0.5, text, ha="center", va="center", color="0.35", fontsize="large")
    return figure_png(fig)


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


def colour_limit(fields: Sequence[np.ndarray]) -> float:
    """One colour limit for several fields (a movie, panels side by side): the largest
    :math:`\\max|u|` rounded up as a frame's own limit is (see :class:`FrameRenderer`)."""
    return _nice_ceiling(max((symmetric_limit(u) for u in fields), default=1.0))


class FrameRenderer:
    r"""Live frame: the field in the paper's colours, and U(t), F(t) beside it.

    Args:
        grid: the simulation grid: a view in :data:`FRAME_VIEWS` (sphere surface grid,
            surface of revolution such as the torus, or a 2D CartesianGrid).
        t_span: simulated time of the run (x range of the time series); None: grow.
        dpi: resolution of the PNG (the figure is 8.4 x 3.6 inches).
        npix: pixels across the globe view on a sphere (default: the panel's height in
            pixels, 2.9 dpi); the view of a surface of revolution is 1.25 times wider.
        blit: redraw only what changed when the limits stay (False: whole figure).
        vmax: fixed colour limit, > 0 (None: follows each frame's data, as below); an
            attribute that may be changed between frames (:func:`colour_limit` gives
            one for a whole movie or for panels side by side).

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
        vmax: float | None = None,
    ):
        if vmax is not None and not (math.isfinite(vmax) and vmax > 0):
            raise ValueError(f"vmax = {vmax!r} is out of range (allowed: vmax > 0, or None)")
        self.grid = grid
        self.vmax = vmax
        self.blit = blit
        self.t_span = t_span
        self.kind = grid_view(grid)
        if self.kind not in FRAME_VIEWS:
            raise ValueError(
                f"no live picture for a field on {type(grid).__name__} (a {self.kind!r} "
                f"grid; allowed: {', '.join(FRAME_VIEWS)})"
            )
        # the field panel is 2.9 inches tall: one picture pixel per figure pixel
        npix = npix or max(16, round(2.9 * dpi))
        self.view: Any = None
        if self.kind == "sphere":
            self.view = GlobeProjection(grid, npix=npix)
        elif self.kind == "revolution":
            self.view = RevolutionView(grid, npix=round(1.25 * npix))
        self.sphere = self.kind == "sphere"
        self.globe = self.view if self.sphere else None
        self.cmap = wrinkle_cmap()
        fig = agg_figure(8.4, 3.6, dpi)
        self.fig = fig
        self.ax_field = fig.add_axes((0.01, 0.06, 0.42, 0.8))
        self.ax_cbar = fig.add_axes((0.44, 0.12, 0.015, 0.68))
        self.ax_hist = fig.add_axes((0.58, 0.16, 0.33, 0.66))
        self._field_axes()
        fig.colorbar(self.mappable, cax=self.ax_cbar).set_label(U_LABEL, fontsize="x-small")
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

    def add_overlay(self, artist: Any) -> None:
        """Draw ``artist`` (of the field panel, e.g. a scale bar) over the field in
        every frame from the next one on."""
        artist.set_animated(True)
        self._dynamic = (*self._dynamic, (self.ax_field, artist))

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
        vmax = _nice_ceiling(symmetric_limit(data)) if self.vmax is None else float(self.vmax)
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
