r"""Live view and movies of GSH runs: a py-pde tracker that draws the field as it forms.

:class:`LiveView` is an :class:`~gsh_pypde.trackers.EnergyTracker` that, at each of
its interrupts, also draws a frame: the field in the paper's colours (inward red,
outward blue, colour scale symmetric about u = 0; a sphere or a torus as a shaded 3D
view, a planar patch as an image) beside the curves of the amplitude
:math:`U = \max u - \min u` and the energy F against the simulated time, under a title
with t, F and U (:class:`gsh_pypde.plotting.frames.FrameRenderer`, the explorer's
frames). Use it instead of py-pde's ``PlotTracker`` / ``"plot"`` for GSH runs::

    from gsh_pypde.live import LiveView
    view = LiveView(eq, interrupts=100)          # shown in the notebook, or in a window
    eq.solve(state, t_range=3000, solver="spectral_etd", tracker=[view])

or ``run_scene(config, trackers=[functools.partial(LiveView, interrupts=100)])``, or
``gsh-pypde run --live`` on the command line. Where the frames go (``display``):

``"notebook"``
    an ``ipywidgets.Image`` updated in place when ipywidgets is installed, otherwise an
    IPython display updated in place (both need a running IPython kernel);
``"window"``
    a matplotlib window of the first GUI backend that works here (``MPLBACKEND`` if it
    names one; else macOS, Qt, GTK, Tk, wx); without a display it logs why and the run
    goes on without pictures;
``"auto"`` (default)
    the notebook inside an IPython kernel, else a window;
``"none"``
    frames are drawn and counted only (e.g. to test, or to read :attr:`LiveView.last`);
a :class:`MovieFile` or any object with ``show(rgba)`` and ``close()``
    e.g. :class:`MovieFile`, which writes an MP4 or GIF (:func:`movie_view`).

Colour scale: a live frame's scale follows the field as it grows (see
:class:`~gsh_pypde.plotting.frames.FrameRenderer`); ``vmax=`` fixes it, and
``fixed_scale=True`` (the default of :func:`movie_view`) keeps every frame's field until
the run ends and then draws them all on one scale, that of the largest field of the
run, so that a colour means the same displacement in every frame of a movie. The
caption of a movie names the surface and the scene (:func:`scene_caption`).

The library never calls ``pyplot`` or ``matplotlib.use``: the window is made from the
backend's ``FigureCanvas.new_manager``.
"""

from __future__ import annotations

import importlib
import logging
import math
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from PIL import Image

from .pde import GSHPDE
from .plotting.frames import FrameRenderer, colour_limit, rgba_png
from .trackers import AnchoredInterrupts, EnergyTracker, on_schedule

__all__ = [
    "DISPLAYS",
    "GUI_BACKENDS",
    "LiveView",
    "MovieFile",
    "NotebookDisplay",
    "WindowDisplay",
    "movie_view",
    "scene_caption",
]

_logger = logging.getLogger(__name__)

#: Names accepted by ``LiveView(display=...)``.
DISPLAYS = ("auto", "notebook", "window", "none")

#: GUI backends tried for a window, in this order (matplotlib's own order).
GUI_BACKENDS = ("macosx", "qtagg", "gtk4agg", "gtk3agg", "tkagg", "wxagg")


def in_kernel() -> bool:
    """Whether this code runs in an IPython kernel (a notebook, Voila, JupyterLab)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    return shell is not None and getattr(shell, "kernel", None) is not None


class NotebookDisplay:
    """Frames in a notebook: an ``ipywidgets.Image`` (or an IPython display handle)
    shown once and updated in place."""

    def __init__(self) -> None:
        from IPython.display import display  # IPython comes with every kernel

        self._handle: Any = None
        try:
            import ipywidgets
        except ModuleNotFoundError:
            ipywidgets = None
        if ipywidgets is not None:
            self.widget = ipywidgets.Image(format="png")
            display(self.widget)
        else:
            self.widget = None
        self._display = display
        self.frames = 0

    def show(self, rgba: np.ndarray) -> None:
        """Show one frame."""
        png = rgba_png(rgba)
        if self.widget is not None:
            self.widget.value = png
        else:
            from IPython.display import Image as PNGImage

            if self._handle is None:
                self._handle = self._display(PNGImage(png), display_id=True)
            else:
                self._handle.update(PNGImage(png))
        self.frames += 1

    def close(self) -> None:
        """Nothing to release (the last frame stays in the notebook)."""


def _no_display_reason() -> str | None:
    """Why no window can open here (None: a display seems available)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "no graphical display (DISPLAY and WAYLAND_DISPLAY are not set)"
    return None


def _backend_candidates() -> list[str]:
    chosen = os.environ.get("MPLBACKEND", "")
    if chosen:
        name = chosen.lower()
        if name not in GUI_BACKENDS:
            return []
        return [name]
    return list(GUI_BACKENDS)


class WindowDisplay:
    """Frames in a matplotlib window (a GUI backend without pyplot).

    Attributes:
        available: whether a window is open; when not, :attr:`reason` says why and
            :meth:`show` does nothing (the run goes on).
    """

    def __init__(self, title: str = "gsh-pypde live view", *, size: tuple[int, int] = (1008, 432)):
        self.available, self.reason = False, _no_display_reason()
        self.frames = 0
        self._fig: Any = None
        self._manager: Any = None
        self._im: Any = None
        if self.reason is None:
            self._open(title, size)
        if not self.available:
            _logger.warning(
                "live view: no window (%s); the run goes on without it. Use a desktop "
                "session, or record a movie instead (gsh-pypde run --movie)",
                self.reason,
            )

    def _open(self, title: str, size: tuple[int, int]) -> None:
        candidates = _backend_candidates()
        if not candidates:
            self.reason = f"MPLBACKEND={os.environ.get('MPLBACKEND')} is not a GUI backend"
            return
        errors = []
        for name in candidates:
            try:
                module = importlib.import_module(f"matplotlib.backends.backend_{name}")
                dpi = 100.0
                fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
                manager = module.FigureCanvas.new_manager(fig, 1)
                manager.set_window_title(title)
                ax = fig.add_axes((0, 0, 1, 1))
                ax.set_axis_off()
                self._im = ax.imshow(np.ones((size[1], size[0], 3)), interpolation="antialiased")
                manager.show()
                fig.canvas.flush_events()
            except Exception as err:  # an unusable backend: ImportError, TclError, ...
                errors.append(f"{name}: {type(err).__name__}: {err}")
                continue
            self._fig, self._manager, self.backend = fig, manager, name
            self.available = True
            _logger.info("live view in a %s window", name)
            return
        self.reason = "no GUI backend works here (" + "; ".join(errors) + ")"

    def show(self, rgba: np.ndarray) -> None:
        """Show one frame (and let the window handle its events)."""
        if not self.available:
            return
        try:
            self._im.set_data(rgba)
            self._fig.canvas.draw_idle()
            self._fig.canvas.flush_events()
        except Exception as err:  # the window was closed: carry on without it
            _logger.warning("live view window gone (%s); the run goes on", err)
            self.available = False
            return
        self.frames += 1

    def wait(self) -> None:
        """Keep the window open until the user closes it (returns at once if none)."""
        if self.available:
            _logger.info("close the live view window to finish")
            type(self._manager).start_main_loop()

    def close(self) -> None:
        """Leave the window as it is (the last frame stays)."""


class MovieFile:
    """Frames into a movie file: MP4 (H.264, imageio-ffmpeg) or GIF (Pillow).

    Args:
        path: file name ending in ``.mp4`` or ``.gif``.
        fps: frames per second, > 0.

    MP4 for slides (small, full colour; PowerPoint, Impress, browsers); GIF where a
    video cannot play (256 colours). MP4 needs the ``movie`` extra
    (``pip install "gsh-pypde[movie]"``, which brings its own ffmpeg); the check
    happens here, before the run.
    """

    def __init__(self, path: str | os.PathLike, *, fps: float = 10.0):
        self.path = Path(path)
        self.format = self.path.suffix.lower().lstrip(".")
        if self.format not in ("mp4", "gif"):
            raise ValueError(f"movie {str(self.path)!r}: the file must end in .mp4 or .gif")
        if not (isinstance(fps, int | float) and math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps = {fps!r} is out of range (allowed: fps > 0)")
        self.fps = float(fps)
        if self.format == "mp4":
            try:
                import imageio_ffmpeg
            except ModuleNotFoundError:
                raise ValueError(
                    'an MP4 movie needs imageio-ffmpeg: pip install "gsh-pypde[movie]" '
                    "(or ask for a .gif, written with Pillow)"
                ) from None
            self._ffmpeg = imageio_ffmpeg
        self.frames = 0
        self._writer: Any = None
        self._gif: list[Any] = []

    def show(self, rgba: np.ndarray) -> None:
        """Append one frame."""
        rgb = np.ascontiguousarray(np.asarray(rgba)[..., :3])
        if self.format == "mp4":
            rgb = rgb[: rgb.shape[0] // 2 * 2, : rgb.shape[1] // 2 * 2]  # H.264: even sizes
            if self._writer is None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._writer = self._ffmpeg.write_frames(
                    str(self.path),
                    (rgb.shape[1], rgb.shape[0]),
                    fps=self.fps,
                    codec="libx264",
                    quality=8,
                    macro_block_size=2,
                    ffmpeg_log_level="error",
                )
                self._writer.send(None)
            self._writer.send(np.ascontiguousarray(rgb))
        else:
            self._gif.append(Image.fromarray(rgb).quantize(colors=255, dither=0))
        self.frames += 1

    def close(self) -> None:
        """Finish the file (MP4: flush ffmpeg; GIF: write all frames)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._gif:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            first, *rest = self._gif
            first.save(
                self.path,
                save_all=True,
                append_images=rest,
                duration=round(1000 / self.fps),
                loop=0,
            )
            self._gif = []
        if self.frames:
            _logger.info("movie: %d frames in %s", self.frames, self.path)


def _make_display(display: Any, size: tuple[int, int]) -> Any:
    if not isinstance(display, str):
        if not (hasattr(display, "show") and hasattr(display, "close")):
            raise ValueError(
                f"display = {display!r} (allowed: {', '.join(DISPLAYS)}, or an object with "
                "show(rgba) and close())"
            )
        return display
    if display not in DISPLAYS:
        raise ValueError(f"display = {display!r} (allowed: {', '.join(DISPLAYS)})")
    if display == "auto":
        display = "notebook" if in_kernel() else "window"
    if display == "notebook":
        if not in_kernel():
            raise ValueError("display = 'notebook' needs a running IPython kernel")
        return NotebookDisplay()
    if display == "window":
        return WindowDisplay(size=size)
    return None


class _TrackerTimeFilter(logging.Filter):
    """Drops py-pde's note that trackers took more time than the simulation (drawing
    frames is what a live view is for), for the thread of one run: while it runs and
    for a few seconds after the trackers' finalize (py-pde logs the note after it)."""

    GRACE_S = 5.0

    def __init__(self, thread_id: int):
        super().__init__()
        self.thread_id = thread_id
        self.until = math.inf

    def filter(self, record: logging.LogRecord) -> bool:
        if time.monotonic() > self.until:
            _PDE_CONTROLLER_LOGGER.removeFilter(self)
            return True
        own = record.thread == self.thread_id
        return not (own and str(record.msg).startswith("Spent more time on handling trackers"))


#: py-pde's logger that reports the time spent in trackers.
_PDE_CONTROLLER_LOGGER = logging.getLogger("pde.solvers.controller")


def _g(x: float) -> str:
    return f"{x:.4g}"


def scene_caption(params: Any, kind: str | None = None) -> str:
    """The scene in a few words: the surface (``kind``, a
    :func:`gsh_pypde.grids.grid_view` name) and the material, curvature and stress, or
    the raw coefficients of parameters not built from a material."""
    if getattr(params, "eta", None) is not None:
        curv = "kappa = 0" if not params.kappa else f"R/h = {_g(1 / params.kappa)}"
        what = f"eta = {_g(params.eta)}, nu = {_g(params.nu)}, {curv}, "
        what += f"Sigma_e = {_g(params.sigma_e)}"
    else:
        what = f"gamma0 = {_g(params.gamma0)}, a = {_g(params.a)}, b = {_g(params.b)}"
    surface = {"planar": "planar patch", "revolution": "surface of revolution"}.get(kind, kind)
    return f"{surface}: {what}" if surface else what


class LiveView(EnergyTracker):
    """Energy tracker that also draws each interrupt's state (see the module docstring).

    Args:
        pde: the equation (its energy is recorded and shown).
        interrupts: py-pde interrupt specification (simulated time between frames).
        display: where frames go: ``"auto"``, ``"notebook"``, ``"window"``, ``"none"``,
            or an object with ``show(rgba)`` and ``close()`` (e.g. :class:`MovieFile`).
        t_span: simulated time of the whole run (x range of the curves; None: grows).
        dpi: resolution of the frames (8.4 x 3.6 inches: 1008 x 432 pixels at 120).
        caption: text after t, F and U in each frame's title (e.g. the scene;
            ``"scene"``: :func:`scene_caption` of the equation on the run's surface).
        vmax: fixed colour limit in units of h, > 0 (None: see ``fixed_scale``).
        fixed_scale: keep the frames until the run ends and draw them all on the scale
            of the largest field of the run (the display gets them only then; memory:
            one copy of the field per frame). False: each frame is shown at once, its
            scale following the field.
        method, dealias: energy discretisation, see :class:`EnergyTracker`.

    Attributes:
        frames: number of frames drawn. last: RGBA array of the newest frame.
        data: the time series (as :class:`EnergyTracker`).
        renderer: the :class:`~gsh_pypde.plotting.frames.FrameRenderer`.
    """

    name = "gsh_live"

    def __init__(
        self,
        pde: GSHPDE,
        interrupts: Any = 100.0,
        *,
        display: Any = "auto",
        t_span: float | None = None,
        dpi: float = 120.0,
        caption: str = "",
        vmax: float | None = None,
        fixed_scale: bool = False,
        method: str = "auto",
        dealias: Any = None,
    ):
        super().__init__(pde, interrupts, method=method, dealias=dealias)
        if not (isinstance(dpi, int | float) and 20 <= dpi <= 400):
            raise ValueError(f"dpi = {dpi!r} is out of range (allowed: 20 <= dpi <= 400)")
        if vmax is not None and not (isinstance(vmax, int | float) and 0 < vmax < math.inf):
            raise ValueError(f"vmax = {vmax!r} is out of range (allowed: vmax > 0, or None)")
        self.dpi = float(dpi)
        self.t_span = t_span
        self.caption = caption
        self.vmax = vmax
        self.fixed_scale = bool(fixed_scale) and vmax is None
        self._kept: list[tuple[np.ndarray, float, int]] = []
        self.display = _make_display(display, (round(8.4 * dpi), round(3.6 * dpi)))
        self.renderer: FrameRenderer | None = None
        self.frames = 0
        self.last: np.ndarray | None = None

    def initialize(self, field: Any, info: Any = None) -> float:
        self._quiet = _TrackerTimeFilter(threading.get_ident())
        _PDE_CONTROLLER_LOGGER.addFilter(self._quiet)
        return super().initialize(field, info)

    def handle(self, field: Any, t: float) -> None:
        if not on_schedule(self, t):
            return
        super().handle(field, t)
        if self.renderer is None or self.renderer.grid != field.grid:
            self.renderer = FrameRenderer(
                field.grid, t_span=self.t_span, dpi=self.dpi, vmax=self.vmax
            )
        if self.fixed_scale:  # drawn in finalize, on the scale of the whole run
            self._kept.append((np.array(field.data, copy=True), t, len(self.data)))
        else:
            self._draw(field.data, t, len(self.data))

    def _draw(self, data: np.ndarray, t: float, rows: int) -> None:
        """Draw the frame of ``data`` at ``t``, the ``rows``-th row of the series."""
        row = self.data[rows - 1]
        history = [(r["t"], r["amplitude"], r["energy"]) for r in self.data[:rows]]
        caption = self.caption
        if caption == "scene":
            caption = scene_caption(self.pde.params, self.renderer.kind)
        rgba = self.renderer.draw(
            data,
            t=t,
            energy=row["energy"],
            amplitude=row["amplitude"],
            history=history,
            caption=caption,
        )
        self.last = np.array(rgba, copy=True)
        self.frames += 1
        if self.display is not None:
            self.display.show(self.last)

    def finalize(self, info: Any = None) -> None:
        super().finalize(info)
        if self._kept:
            self.renderer.vmax = colour_limit([data for data, _, _ in self._kept])
            for data, t, rows in self._kept:
                self._draw(data, t, rows)
            self._kept = []
        if self.display is not None:
            self.display.close()
        quiet = getattr(self, "_quiet", None)
        if quiet is not None:  # py-pde logs its note just after finalize
            quiet.until = time.monotonic() + quiet.GRACE_S


def movie_view(
    pde: GSHPDE,
    movie: Any,
    *,
    t_end: float,
    frames: int = 60,
    fps: float = 10.0,
    **kwargs: Any,
) -> LiveView:
    """A :class:`LiveView` writing a movie (a :class:`MovieFile` or another display
    with ``show(rgba)`` and ``close()``, or a file name made into a MovieFile at
    ``fps``): frames at the fixed simulated times ``k t_end / frames``, k = 0 .. frames
    (anchored: a resumed run keeps the same times; py-pde handles a
    tracker up to half a time step before its time), so a run from 0 to ``t_end`` gives
    ``frames + 1`` frames, fewer when it stops early (e.g. steady). The frames share
    one colour scale (``fixed_scale``, unless ``vmax`` is given) and their caption
    names the surface and the scene (``caption="scene"``). Other keywords go to
    :class:`LiveView`."""
    if isinstance(frames, bool) or int(frames) != frames or frames < 1:
        raise ValueError(f"frames = {frames!r} is out of range (allowed: integer frames >= 1)")
    if not (isinstance(t_end, int | float) and math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r} is out of range (allowed: t_end > 0)")
    if isinstance(movie, str | os.PathLike):
        movie = MovieFile(movie, fps=fps)
    kwargs.setdefault("t_span", t_end)
    kwargs.setdefault("fixed_scale", True)
    kwargs.setdefault("caption", "scene")
    return LiveView(pde, AnchoredInterrupts(t_end / int(frames)), display=movie, **kwargs)
