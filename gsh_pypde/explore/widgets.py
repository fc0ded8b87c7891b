r"""The explorer's user interface on ipywidgets (Jupyter, JupyterLab and Voila).

:class:`Explorer` is the controller: its sliders set a
:class:`~gsh_pypde.explore.readout.Scene`, every change calls :meth:`Explorer.update`,
which recomputes the read-out (:func:`~gsh_pypde.explore.readout.compute_readout`) and
moves the marker on the Fig. 3 diagram; the buttons call :meth:`Explorer.run`,
:meth:`Explorer.ramp` and :meth:`Explorer.stop`. Simulations run in a background thread
(:mod:`gsh_pypde.explore.live`) and their frames arrive as PNG images, so the kernel
stays free for the sliders and the Stop button. All of it can be driven from code, which
is how it is tested::

    from gsh_pypde.explore import explorer
    ex = explorer()          # in a notebook the last line displays it
    ex.set_scene(sigma_e=8)  # the read-out now says 'labyrinth'
    ex.run(); ex.wait()      # a live relaxation on the default sphere
"""

from __future__ import annotations

import logging
import os
import time
import warnings
from collections.abc import Callable
from typing import Any

import ipywidgets as w

from ._core import Preset, get_preset, list_presets, params_from_scene
from .frames import DiagramRenderer, FrameRenderer, RampRenderer, placeholder_png
from .live import Frame, LiveRun, RampPoint, RampSettings, RunSettings, StressRamp
from .readout import Readout, Scene, compute_readout, readout_html

__all__ = ["Explorer", "explorer", "preset_controls"]

_logger = logging.getLogger(__name__)

_DESC = {"description_width": "150px"}
_WIDE = w.Layout(width="400px")


#: Values of the eta slider (the paper's 0.328 included).
ETA_CHOICES = (
    0.01,
    0.015,
    0.02,
    0.03,
    0.05,
    0.075,
    0.1,
    0.15,
    0.2,
    0.25,
    0.3,
    0.328,
    0.4,
    0.5,
    0.6,
    0.75,
    1.0,
    1.5,
    2.0,
)
#: Values of the R/h slider (the range of the Fig. 3 diagram).
R_CHOICES = (
    10,
    12,
    15,
    20,
    25,
    30,
    35,
    40,
    50,
    60,
    70,
    80,
    100,
    120,
    150,
    200,
    250,
    300,
    400,
    500,
    700,
    1000,
)


def _fits_sliders(preset: Preset) -> bool:
    """A preset of material constants on a sphere or a planar patch (raw coefficients
    and the torus have no sliders here)."""
    material = {"eta", "E_film"} & set(preset.scene)
    return preset.settings["geometry"] in ("sphere", "planar") and bool(material)


def preset_controls(name: str) -> dict[str, Any]:
    """What the explorer's controls show for a preset: ``scene`` (the slider fields
    eta, nu, R_over_h, sigma_e and planar), ``geometry`` and ``t_end``. ValueError for
    an unknown preset or one the sliders cannot set (raw coefficients, the torus)."""
    preset = get_preset(name)
    if not _fits_sliders(preset):
        fits = ", ".join(p.name for p in list_presets() if _fits_sliders(p))
        raise ValueError(
            f"preset {name!r} ({preset.settings['geometry']}, raw coefficients or a "
            f"surface) cannot be set with the explorer's sliders (allowed: {fits})"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the read-out reports the scene's regime
        params = params_from_scene(preset.scene)
    scene: dict[str, Any] = {
        "eta": params.eta,
        "nu": params.nu,
        "sigma_e": params.sigma_e,
        "planar": not params.kappa,
    }
    if params.kappa:
        scene["R_over_h"] = 1.0 / params.kappa
    return {
        "scene": scene,
        "geometry": preset.settings["geometry"],
        "t_end": preset.settings.get("t_end"),
    }


def _choices(values: tuple[float, ...], current: float) -> list[tuple[str, float]]:
    """Slider options (label, value), with the current value added if it is not listed."""
    vals = sorted({float(v) for v in values} | {float(current)})
    return [(f"{v:g}", v) for v in vals]


class Explorer:
    """Sliders, read-out, Fig. 3 marker, live simulation and stress ramp.

    Args:
        scene: initial scene (default: the paper's Fig. 4 sphere, R/h = 40,
            eta = 0.328, nu = 0.5, Sigma_e = 1).
        settings: how live runs simulate (:class:`~gsh_pypde.explore.live.RunSettings`).
        ramp: stress ramp schedule (:class:`~gsh_pypde.explore.live.RampSettings`).

    Attributes:
        widget: the ipywidgets box to display.
        readout: the :class:`~gsh_pypde.explore.readout.Readout` of the current scene
            (None while the sliders give an invalid scene).
        worker: the current or last :class:`LiveRun` / :class:`StressRamp`.
        frame_hooks: callables receiving each :class:`Frame` after it is shown.
        timings: ``first_frame`` (s from :meth:`run` to the first frame on screen) and
            ``frames`` ((simulated t, wall s) of each frame shown).
    """

    def __init__(
        self,
        scene: Scene | None = None,
        *,
        settings: RunSettings | None = None,
        ramp: RampSettings | None = None,
    ):
        scene = scene or Scene()
        self.settings = settings or RunSettings()
        self.ramp_settings = ramp or RampSettings()
        self.readout: Readout | None = None
        self.worker: LiveRun | StressRamp | None = None
        self.frame_hooks: list[Callable[[Frame], None]] = []
        self.timings: dict[str, Any] = {}
        self._diagram = DiagramRenderer(c1=scene.c1)
        self._c1 = scene.c1
        self._build_controls(scene)
        self._build_preset_control()
        self._build_run_controls()
        self._build_outputs()
        self.widget = self._layout()
        self.update()

    # ------------------------------------------------------------------ building
    def _build_controls(self, scene: Scene) -> None:
        common = {"continuous_update": True, "style": _DESC, "layout": _WIDE}
        self.sliders: dict[str, w.ValueWidget] = {
            "eta": w.SelectionSlider(
                options=_choices(ETA_CHOICES, scene.eta),
                value=scene.eta,
                description="eta = 3 E_s / E_f",
                **common,
            ),
            "nu": w.FloatSlider(
                value=scene.nu,
                min=-0.9,
                max=0.5,
                step=0.01,
                description="Poisson ratio nu",
                readout_format=".2f",
                **common,
            ),
            "R_over_h": w.SelectionSlider(
                options=_choices(R_CHOICES, scene.R_over_h),
                value=scene.R_over_h,
                description="curvature R / h",
                **common,
            ),
            "sigma_e": w.FloatSlider(
                value=scene.sigma_e,
                min=-1.0,
                max=10.0,
                step=0.01,
                description="excess stress Sigma_e",
                readout_format=".2f",
                **common,
            ),
        }
        self.sliders["sigma_e"].add_class("gsh-sigma")
        self.planar = w.Checkbox(value=scene.planar, description="planar film (kappa = 0)")
        for widget in (*self.sliders.values(), self.planar):
            widget.observe(self.update, names="value")

    def _build_preset_control(self) -> None:
        options = [("choose a preset (scenes of the paper)", "")]
        options += [
            (f"{p.name}: {p.description}", p.name) for p in list_presets() if _fits_sliders(p)
        ]
        self.preset = w.Dropdown(
            options=options, value="", description="preset", style=_DESC, layout=_WIDE
        )
        self.preset.add_class("gsh-preset")
        self.preset.observe(
            lambda change: change.new and self.apply_preset(change.new), names="value"
        )

    def apply_preset(self, name: str) -> None:
        """Fill the sliders, the geometry and the simulated time from a preset
        (:mod:`gsh_pypde.presets`); the status line says what it shows."""
        controls = preset_controls(name)
        scene = controls["scene"]
        for key in ("eta", "R_over_h"):  # the experiments' values join the slider's
            slider = self.sliders[key]
            values = tuple(v for _, v in slider.options)
            if key in scene and scene[key] not in values:
                slider.options = _choices(values, scene[key])
        self.set_scene(**scene)
        self.geometry.value = controls["geometry"]
        if controls["t_end"] is not None:
            self.t_end.value = min(max(controls["t_end"], self.t_end.min), self.t_end.max)
        preset = get_preset(name)
        self.status.value = f"preset {name} (a run ends {preset.expect}): {preset.what}"

    def _build_run_controls(self) -> None:
        self.geometry = w.ToggleButtons(
            options=[("sphere", "sphere"), ("planar patch", "planar")],
            value=self.settings.geometry,
            description="simulate on",
            style=_DESC,
        )
        self.t_end = w.BoundedFloatText(
            value=self.settings.t_end,
            min=10,
            max=1e5,
            step=100,
            description="simulated time",
            style=_DESC,
            layout=_WIDE,
        )
        self.run_button = w.Button(description="Run", button_style="success", icon="play")
        self.stop_button = w.Button(description="Stop", button_style="danger", icon="stop")
        self.ramp_button = w.Button(description="Stress ramp", button_style="info")
        self.run_button.add_class("gsh-run")
        self.stop_button.add_class("gsh-stop")
        self.stop_button.disabled = True
        self.run_button.on_click(self.run)
        self.stop_button.on_click(self.stop)
        self.ramp_button.on_click(self.ramp)
        r = self.ramp_settings
        self.ramp_range = w.FloatRangeSlider(
            value=(r.sigma_min, r.sigma_max),
            min=-1.0,
            max=10.0,
            step=0.1,
            description="ramp Sigma_e from/to",
            readout_format=".1f",
            style=_DESC,
            layout=_WIDE,
        )
        self.ramp_step = w.BoundedFloatText(
            value=r.step,
            min=0.01,
            max=5.0,
            step=0.05,
            description="ramp step",
            style=_DESC,
            layout=_WIDE,
        )
        self.ramp_relax = w.BoundedFloatText(
            value=r.t_relax,
            min=10,
            max=1e4,
            step=50,
            description="relax per step",
            style=_DESC,
            layout=_WIDE,
        )

    def _build_outputs(self) -> None:
        self.readout_html = w.HTML(layout=w.Layout(width="720px"))
        self.readout_html.add_class("gsh-readout")
        self.diagram_image = w.Image(format="png", layout=w.Layout(width="432px"))
        self.diagram_image.add_class("gsh-diagram")
        self.frame_image = w.Image(
            value=placeholder_png("press Run to simulate the scene"),
            format="png",
            layout=w.Layout(width="672px"),
        )
        self.frame_image.add_class("gsh-frame")
        self.ramp_image = w.Image(format="png", layout=w.Layout(width="480px", display="none"))
        self.ramp_image.add_class("gsh-ramp")
        self.status = w.HTML(value="ready")
        self.status.add_class("gsh-status")

    def _layout(self) -> w.Widget:
        controls = w.VBox(
            [
                self.preset,
                *self.sliders.values(),
                self.planar,
                self.geometry,
                self.t_end,
                w.HBox([self.run_button, self.stop_button, self.ramp_button]),
                self.ramp_range,
                self.ramp_step,
                self.ramp_relax,
            ],
            layout=w.Layout(width="420px"),
        )
        title = w.HTML(
            "<h3>Wrinkling of a stiff film on a soft substrate: GSH explorer</h3>"
            "Move the sliders: the theory read-out and the marker on the Fig. 3 diagram "
            "follow at once. <b>Run</b> simulates the scene live; <b>Stress ramp</b> steps "
            "Sigma_e up and down and draws the amplitude point by point over the theory."
        )
        return w.VBox(
            [
                title,
                w.HBox([controls, self.readout_html]),
                w.HBox([self.diagram_image, self.frame_image]),
                self.status,
                self.ramp_image,
            ]
        )

    def _ipython_display_(self) -> None:
        from IPython.display import display  # IPython comes with ipywidgets

        display(self.widget)

    # ------------------------------------------------------------------ scene
    @property
    def scene(self) -> Scene:
        """The scene the sliders describe (ValueError if they give an invalid one)."""
        # the browser sends slider positions as binary floating point: round off the noise
        s = {k: round(float(v.value), 10) for k, v in self.sliders.items()}
        return Scene(planar=bool(self.planar.value), c1=self._c1, **s)

    def set_scene(self, **values: Any) -> None:
        """Set sliders by scene field name (eta, nu, R_over_h, sigma_e, planar).

        Each change runs the same callback as moving the slider by hand. A value
        outside a slider's range raises ValueError naming the field and the range.
        """
        for key, value in values.items():
            if key == "planar":
                self.planar.value = bool(value)
                continue
            if key not in self.sliders:
                allowed = ", ".join([*self.sliders, "planar"])
                raise ValueError(f"unknown scene field {key!r} (allowed: {allowed})")
            slider = self.sliders[key]
            if isinstance(slider, w.SelectionSlider):
                values = [v for _, v in slider.options]
                if value not in values:
                    listed = ", ".join(f"{v:g}" for v in values)
                    raise ValueError(f"{key} = {value!r} is not a slider value (allowed: {listed})")
            elif not slider.min <= value <= slider.max:
                raise ValueError(
                    f"{key} = {value!r} is out of the slider range [{slider.min:g}, {slider.max:g}]"
                )
            slider.value = value

    def update(self, change: Any = None) -> Readout | None:
        """Recompute the read-out and the Fig. 3 marker from the sliders."""
        self.sliders["R_over_h"].disabled = bool(self.planar.value)
        try:
            scene = self.scene
            readout = compute_readout(scene)
        except ValueError as err:
            self.readout = None
            self.readout_html.value = f"<div style='color:#b00000'>invalid scene: {err}</div>"
            return None
        self.readout = readout
        self.readout_html.value = readout_html(readout)
        self.diagram_image.value = self._diagram.render(scene)
        return readout

    # ------------------------------------------------------------------ runs
    def _run_settings(self) -> RunSettings:
        s = self.settings
        return RunSettings(
            geometry=self.geometry.value,
            t_end=float(self.t_end.value),
            frames=s.frames,
            accuracy=s.accuracy,
            noise=s.noise,
            seed=s.seed,
            lmax_cap=s.lmax_cap,
        )

    def _begin(self, worker: LiveRun | StressRamp, t_span: float) -> None:
        self.stop()
        if self.worker is not None and not self.worker.join(timeout=5.0):
            _logger.warning("the previous run did not stop within 5 s")
        self.worker = worker
        self._renderer = FrameRenderer(worker.simulation.grid, t_span=t_span)
        self._history: list[tuple[float, float, float]] = []
        self.stop_button.disabled = False
        notes = "; ".join(worker.simulation.notes)
        self.status.value = f"running: {worker.simulation.description}" + (
            f" ({notes})" if notes else ""
        )
        worker.start()

    def run(self, _button: Any = None) -> LiveRun | None:
        """Start a live relaxation of the current scene (stops a running one)."""
        if self.readout is None:
            self.status.value = "cannot run: the scene is invalid"
            return None
        self._t_run = time.perf_counter()
        self.timings = {"first_frame": None, "frames": []}
        worker = LiveRun(
            self.readout.params,
            self._run_settings(),
            on_frame=self._current_only(self._show_frame),
            on_done=self._done,
        )
        self._begin(worker, worker.settings.t_end)
        return worker

    def ramp(self, _button: Any = None) -> StressRamp | None:
        """Start a stress ramp of the current material and curvature."""
        if self.readout is None:
            self.status.value = "cannot run: the scene is invalid"
            return None
        lo, hi = self.ramp_range.value
        try:
            ramp = RampSettings(
                sigma_min=float(lo),
                sigma_max=float(hi),
                step=float(self.ramp_step.value),
                t_relax=float(self.ramp_relax.value),
                kick=self.ramp_settings.kick,
            )
        except ValueError as err:
            self.status.value = f"cannot ramp: {err}"
            return None
        self._t_run = time.perf_counter()
        self.timings = {"first_frame": None, "frames": []}
        worker = StressRamp(
            self.readout.params,
            self._run_settings(),
            ramp,
            on_point=self._current_only(self._show_point),
            on_done=self._done,
        )
        self._ramp_renderer = RampRenderer(
            kappa=self.readout.scene.kappa,
            c1=self._c1,
            sigma_range=(ramp.sigma_min, ramp.sigma_max),
        )
        self.ramp_image.value = self._ramp_renderer.render([])
        self.ramp_image.layout.display = None
        self._begin(worker, len(ramp.schedule()) * ramp.t_relax)
        return worker

    def stop(self, _button: Any = None) -> None:
        """Stop the running simulation at its next frame (returns at once)."""
        if self.worker is not None:
            self.worker.stop()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the current run has ended; True if it has."""
        return True if self.worker is None else self.worker.join(timeout)

    # ------------------------------------------------------------------ callbacks
    def _current_only(self, show: Callable[..., None]) -> Callable[..., None]:
        """``show`` for the worker about to start; its late frames after a newer run
        started (if it did not stop in time) are dropped."""
        token = object()
        self._token = token

        def guarded(*args: Any) -> None:
            if self._token is token:
                show(*args)

        return guarded

    def _show_frame(self, frame: Frame, caption: str = "") -> None:
        self._history.append((frame.t, frame.amplitude, frame.energy))
        self.frame_image.value = self._renderer.render(
            frame.data,
            t=frame.t,
            energy=frame.energy,
            amplitude=frame.amplitude,
            history=self._history,
            caption=caption,
        )
        wall = time.perf_counter() - self._t_run
        if self.timings.get("first_frame") is None:
            self.timings["first_frame"] = wall
        self.timings["frames"].append((frame.t, wall))
        if isinstance(self.worker, LiveRun):
            total = self.worker.settings.t_end
            self.status.value = (
                f"running: {self.worker.simulation.description}; t = {frame.t:.0f} of "
                f"{total:.0f} (frame {frame.index + 1})"
            )
        for hook in self.frame_hooks:
            hook(frame)

    def _show_point(self, point: RampPoint, frame: Frame) -> None:
        self._show_frame(frame, caption=f"Sigma_e = {point.sigma_e:.2f} ({point.direction})")
        self.ramp_image.value = self._ramp_renderer.render(self.worker.points)
        self.status.value = (
            f"stress ramp ({point.direction}): Sigma_e = {point.sigma_e:.2f}, "
            f"U = {point.amplitude:.3g} h, step {len(self.worker.points)} of "
            f"{len(self.worker.ramp.schedule())}"
        )

    def _done(self, worker: LiveRun | StressRamp) -> None:
        if worker is self.worker:
            self.stop_button.disabled = True
            self.status.value = f"{worker.status}: {worker.message}"


def explorer(*, preset: str | None = None, **scene: Any) -> Explorer:
    """An :class:`Explorer` for a scene given by field names (eta, nu, R_over_h,
    sigma_e, planar, c1), or for a preset (:mod:`gsh_pypde.presets`; without either,
    the preset named by the environment variable ``GSH_EXPLORER_PRESET``, which
    ``gsh-pypde explore --preset NAME`` sets); the default is the paper's Fig. 4 sphere."""
    if preset is None and not scene:
        preset = os.environ.get("GSH_EXPLORER_PRESET") or None
    ex = Explorer(Scene(**scene))
    if preset is not None:
        ex.apply_preset(preset)
    return ex
