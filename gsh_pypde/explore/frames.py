r"""Pictures of the explorer as PNG bytes: live frames, the Fig. 3 diagram, the ramp.

The live frames are :class:`gsh_pypde.plotting.frames.FrameRenderer` (shared with the
live view and movies of :mod:`gsh_pypde.live`); here are the explorer's own pictures:
the Fig. 3 phase diagram with the scene marked (:class:`DiagramRenderer`; after a run
the marker takes the colour of the measured phase) and a stress ramp drawn point by
point, each point in the colour of its measured phase, over the theory's hysteresis
loops (:class:`RampRenderer`). Every picture is drawn on its own
matplotlib :class:`~matplotlib.figure.Figure` with an Agg canvas (no pyplot, no backend
switching) and kept between updates.
"""

from __future__ import annotations

import base64
import html
import importlib.util
import io
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.lines import Line2D
from PIL import Image

from ..plotting.frames import (
    FrameRenderer,
    GlobeProjection,
    agg_figure,
    colour_limit,
    figure_png,
    placeholder_png,
    rgba_png,
)
from ._core import (
    DIRECTION_STYLES,
    PHASE_COLOURS,
    MovieFile,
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
    "colour_limit",
    "download_links",
    "draw_rulers",
    "figure_png",
    "movie_from_pngs",
    "theory_loops",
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

    def render(self, scene: Scene, measured: str | None = None) -> bytes:
        """PNG of the diagram with the marker at (R/h, Sigma_e) of ``scene``: orange,
        or filled with the colour of the ``measured`` phase of a run of that scene."""
        if scene.c1 != self.c1:
            self._draw(scene.c1)
        r0, r1 = DIAGRAM_R_RANGE
        if scene.planar:
            x, style, note = r1, ">", "planar film: R/h -> infinity"
        else:
            x, style, note = min(max(scene.R_over_h, r0), r1), "o", ""
        self.marker.set_data([x], [scene.sigma_e])
        self.marker.set_marker(style)
        self.marker.set_markerfacecolor(PHASE_COLOURS.get(measured, "tab:orange"))
        if measured is not None:
            note = f"{note}; " * bool(note) + f"marker: measured {measured}"
        self.note.set_text(note)
        self.ax.set_ylim(min(self.y0, scene.sigma_e - 0.2), max(3.0, 1.15 * scene.sigma_e))
        return figure_png(self.fig)


def draw_rulers(renderer: FrameRenderer, rulers: Sequence[tuple[float, str, str]]) -> int:
    """Draw scale bars on the field panel of a live frame: ``(length in h, label,
    colour)`` each, one below the other, from the lower left corner of a planar patch
    or through the centre of the sphere's view (where the orthographic view is true to
    scale). The next :meth:`FrameRenderer.render` draws them over the field. Returns how many
    were drawn (a surface of revolution gets none: its scale varies)."""
    ax = renderer.ax_field
    if renderer.kind == "planar":
        (x0, x1), (y0, y1) = renderer.grid.axes_bounds
        scale, start, y = 1.0, x0 + 0.05 * (x1 - x0), y0 + 0.12 * (y1 - y0)
        dy = 0.07 * (y1 - y0)
    elif renderer.kind == "sphere":
        scale, start, y, dy = 1.0 / renderer.grid.radius, 0.0, -0.05, -0.12
    else:
        return 0
    for k, (length, label, colour) in enumerate(rulers):
        yk = y - k * dy if renderer.kind == "planar" else y + k * dy
        xs = (start, start + length * scale)
        if renderer.kind == "sphere":  # centred on the middle of the disc
            xs = (-0.5 * length * scale, 0.5 * length * scale)
        (line,) = ax.plot(xs, (yk, yk), "-", color=colour, lw=3, solid_capstyle="butt")
        text = ax.text(
            xs[1],
            yk,
            f" {label}",
            color=colour,
            va="center",
            fontsize="x-small",
            bbox={"facecolor": "white", "alpha": 0.8, "lw": 0, "pad": 1},
        )
        renderer.add_overlay(line)
        renderer.add_overlay(text)
    return len(rulers)


def movie_from_pngs(pngs: Sequence[bytes], *, fps: float = 8.0) -> tuple[bytes, str]:
    """The frames (PNG bytes of one size) as a movie: MP4 when imageio-ffmpeg (the
    ``movie`` extra) is installed, else GIF; returns (bytes, file suffix)."""
    suffix = "mp4" if importlib.util.find_spec("imageio_ffmpeg") else "gif"
    with tempfile.TemporaryDirectory(prefix="gsh-movie-") as folder:
        path = Path(folder) / f"run.{suffix}"
        movie = MovieFile(path, fps=fps)
        for png in pngs:
            with Image.open(io.BytesIO(png)) as im:
                movie.show(np.asarray(im.convert("RGB")))
        movie.close()
        return path.read_bytes(), suffix


def download_links(files: dict[str, tuple[str, bytes]]) -> str:
    """HTML download links: ``{text: (file name, bytes)}`` as data URLs (the page
    saves them without a server round trip)."""
    kinds = {"png": "image/png", "mp4": "video/mp4", "gif": "image/gif"}
    links = []
    for text, (name, data) in files.items():
        kind = kinds.get(name.rsplit(".", 1)[-1], "application/octet-stream")
        url = f"data:{kind};base64,{base64.b64encode(data).decode('ascii')}"
        links.append(f"<a download='{html.escape(name)}' href='{url}'>{html.escape(text)}</a>")
    return "save: " + " | ".join(links) if links else ""


def theory_loops(ax: Any, kappa: float, c1: float, lo: float, hi: float) -> int:
    """Draw the two hysteresis loops of Eq. 4 (:func:`gsh_pypde.theory.hysteresis_loops`)
    as arrows of the jumps: at onset, flat -> hexagons at 0 going up and hexagons ->
    flat at -kappa^2/(20 c1^2) going down; across the bistable band, hexagons ->
    labyrinths at 4 kappa^2/c1^2 going up and back at kappa^2/c1^2 going down. Only the
    jumps inside [lo, hi] are drawn; returns their number."""
    loops = theory.hysteresis_loops(kappa, c1)
    bu = theory.Bu_star_leading(kappa, c1)

    def u_h(s: float) -> float:
        return float(theory.U_hexagon(s, bu))

    on, bi = loops["onset"], loops["bistable"]
    jumps = [  # (Sigma_e, U from, U to, direction)
        (on["up"], 0.0, on["height"], "up"),
        (on["down"], u_h(on["down"]), 0.0, "down"),
        (bi["up"], u_h(bi["up"]), float(theory.U_labyrinth(bi["up"])), "up"),
        (bi["down"], float(theory.U_labyrinth(bi["down"])), u_h(bi["down"]), "down"),
    ]
    drawn = 0
    for s, u0, u1, direction in jumps:
        if not lo <= s <= hi:
            continue
        colour = DIRECTION_STYLES[direction]["color"]
        arrow = {"arrowstyle": "-|>", "color": colour, "lw": 2.5, "alpha": 0.45}
        ax.annotate("", xy=(s, u1), xytext=(s, u0), arrowprops=arrow, zorder=2)
        drawn += 1
    return drawn


class RampRenderer:
    """U against Sigma_e of a stress ramp, point by point, over the theory curves.

    The theory (Eq. 4 hexagons, U_L = 2 sqrt(Sigma_e), the flat film, Fig. 4 style via
    :func:`gsh_pypde.plotting.plot_bifurcation`, and the jumps of its two hysteresis
    loops, :func:`theory_loops`) is drawn once; each new point only extends the two
    simulation branches: stress up and down in the direction colours and markers of
    :data:`~gsh_pypde.plotting.DIRECTION_STYLES`, each point filled with the colour of
    its measured phase (:data:`~gsh_pypde.plotting.PHASE_COLOURS`; white: not measured).
    """

    def __init__(self, *, kappa: float, c1: float, sigma_range: tuple[float, float], dpi=80.0):
        self.kappa, self.c1 = kappa, c1
        lo, hi = sigma_range
        self.fig = agg_figure(6.0, 3.9, dpi)
        ax = self.ax = self.fig.add_axes((0.12, 0.13, 0.85, 0.78))
        theory_hi = max(hi, 0.1)  # the theory curves need some Sigma_e > 0
        self.loops_drawn = 0
        if kappa > 0:
            plot_bifurcation(
                kappa,
                c1=c1,
                sigma_range=(lo, theory_hi),
                ax=ax,
                title=f"stress ramp, R/h = {1 / kappa:.4g}",
            )
            self.loops_drawn = theory_loops(ax, kappa, c1, lo, hi)
        else:
            self._planar(ax, lo, theory_hi)
        self.lines, self.points = {}, {}
        for direction, style in DIRECTION_STYLES.items():
            (self.lines[direction],) = ax.plot([], [], ls=style["ls"], color=style["color"], lw=1)
            self.points[direction] = ax.scatter(
                [], [], marker=style["marker"], edgecolors=style["color"], s=40, zorder=4
            )
        ax.set_xlim(lo, hi)
        self.y_top = ax.get_ylim()[1]
        theory_handles = ax.get_legend_handles_labels()[0]
        if self.loops_drawn:
            theory_handles.append(
                Line2D([], [], color="0.4", lw=2.5, alpha=0.45, label="Eq. 4 loops (jumps)")
            )
        ax.legend(
            handles=[*theory_handles, *self._legend_handles()],
            fontsize="xx-small",
            loc="upper left",
            ncol=2,
        )

    @staticmethod
    def _legend_handles() -> list[Line2D]:
        handles = [
            Line2D([], [], ls=st["ls"], marker=st["marker"], color=st["color"], mfc="white",
                   label=f"simulation, {st['text']}")
            for st in DIRECTION_STYLES.values()
        ]  # fmt: skip
        handles += [
            Line2D([], [], ls="", marker="o", mfc=PHASE_COLOURS[name], mec="0.3",
                   label=f"measured {name}")
            for name in ("flat", "hexagonal", "hybrid", "labyrinth")
        ]  # fmt: skip
        return handles

    def render(self, points: Sequence[Any]) -> bytes:
        """PNG of the ramp so far; ``points`` have sigma_e, amplitude, direction and
        label (the measured phase, or None)."""
        top = self.y_top
        for direction, line in self.lines.items():
            sel = [p for p in points if p.direction == direction]
            xy = np.array([[p.sigma_e, p.amplitude] for p in sel]).reshape(-1, 2)
            line.set_data(xy[:, 0], xy[:, 1])
            self.points[direction].set_offsets(xy)
            faces = [PHASE_COLOURS.get(getattr(p, "label", None), "white") for p in sel]
            self.points[direction].set_facecolors(faces)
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
