r"""The explorer's user interface on ipywidgets (Jupyter, JupyterLab and Voila).

:class:`Explorer` is the controller: its sliders and its one choice of what is
simulated (:data:`~gsh_pypde.explore.live.FILMS`: a flat film, a flat patch with the
coefficients of a curved film, or the sphere) set a
:class:`~gsh_pypde.explore.readout.Scene`, every change calls :meth:`Explorer.update`,
which recomputes the read-out (:func:`~gsh_pypde.explore.readout.compute_readout`, and
a line naming what a run simulates) and moves the marker on the Fig. 3 diagram; the
buttons call :meth:`Explorer.run`, :meth:`Explorer.side_by_side`,
:meth:`Explorer.ramp` and :meth:`Explorer.stop`. After every run the status shows the
end state measured against the theory (:mod:`gsh_pypde.explore.compare`) and the Fig. 3
marker takes the colour of the measured phase. Simulations run in a background thread
(:mod:`gsh_pypde.explore.live`) and their frames arrive as PNG images, so the kernel
stays free for the sliders and the Stop button. All of it can be driven from code, which
is how it is tested::

    from gsh_pypde.explore import explorer
    ex = explorer()          # in a notebook the last line displays it
    ex.set_scene(sigma_e=8)  # the read-out now says 'labyrinth'
    ex.run(); ex.wait()      # a live relaxation on the default sphere
"""

from __future__ import annotations

import html
import logging
import os
import threading
import time
import warnings
from collections.abc import Callable
from typing import Any

import ipywidgets as w

from ._core import Preset, get_preset, list_presets, params_from_scene
from .compare import WHY_THRESHOLDS_DIFFER, compare_run, comparison_html, theory_docs_link
from .frames import (
    DiagramRenderer,
    FrameRenderer,
    RampRenderer,
    colour_limit,
    download_links,
    draw_rulers,
    movie_from_pngs,
    placeholder_png,
)
from .live import (
    FILMS,
    Frame,
    LiveRun,
    RampPoint,
    RampSettings,
    RunSettings,
    SideBySide,
    StressRamp,
    describe_film,
    film_settings,
)
from .mathtext import math_html
from .readout import (
    Readout,
    Scene,
    compute_readout,
    glossary_html,
    glossary_tip,
    readout_html,
)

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


#: How much larger presentation mode draws the pictures and the read-out.
PRESENTATION_SCALE = 1.6

#: The explorer's number inputs: attribute -> (description, smallest, largest value).
NUMBER_INPUTS = {
    "t_end": ("simulated time", 10.0, 1e5),
    "ramp_step": ("ramp step", 0.01, 5.0),
    "ramp_relax": ("relax per step", 10.0, 1e4),
}


def _fits_sliders(preset: Preset) -> bool:
    """A preset of material constants on a sphere or a planar patch (raw coefficients
    and the torus have no sliders here)."""
    material = {"eta", "E_film"} & set(preset.scene)
    return preset.settings["geometry"] in ("sphere", "planar") and bool(material)


def preset_controls(name: str) -> dict[str, Any]:
    """What the explorer's controls show for a preset: ``scene`` (the slider fields
    eta, nu, R_over_h, sigma_e and planar), ``film`` (the key of
    :data:`~gsh_pypde.explore.live.FILMS`), ``geometry`` and ``t_end``. ValueError for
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
    geometry = preset.settings["geometry"]
    film = "flat" if not params.kappa else ("sphere" if geometry == "sphere" else "patch")
    return {
        "scene": scene,
        "film": film,
        "geometry": geometry,
        "t_end": preset.settings.get("t_end"),
    }


def _choices(values: tuple[float, ...], current: float) -> list[tuple[str, float]]:
    """Slider options (label, value), with the current value added if it is not listed."""
    vals = sorted({float(v) for v in values} | {float(current)})
    return [(f"{v:g}", v) for v in vals]


class Explorer:
    """Sliders, read-out, Fig. 3 marker, live simulation, side by side and stress ramp.

    Args:
        scene: initial scene (default: the paper's Fig. 4 sphere, R/h = 40,
            eta = 0.328, nu = 0.5, Sigma_e = 1).
        settings: how live runs simulate (:class:`~gsh_pypde.explore.live.RunSettings`;
            its geometry is set by the choice of what is simulated).
        ramp: stress ramp schedule (:class:`~gsh_pypde.explore.live.RampSettings`).

    Attributes:
        widget: the ipywidgets box to display.
        film: the one choice of what is simulated (keys of
            :data:`~gsh_pypde.explore.live.FILMS`: ``"flat"``, ``"patch"``, ``"sphere"``).
        readout: the :class:`~gsh_pypde.explore.readout.Readout` of the current scene
            (None while the sliders give an invalid scene).
        comparison: the :class:`~gsh_pypde.explore.compare.RunComparison` of the last
            run (by panel name ``"flat"`` / ``"sphere"`` after a side-by-side run).
        worker: the current or last :class:`LiveRun` / :class:`SideBySide` /
            :class:`StressRamp`.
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
        film: str | None = None,
    ):
        scene = scene or Scene()
        self.settings = settings or RunSettings()
        self.ramp_settings = ramp or RampSettings()
        self.readout: Readout | None = None
        self.comparison: Any = None
        self.worker: LiveRun | SideBySide | StressRamp | None = None
        self.frame_hooks: list[Callable[[Frame], None]] = []
        self.timings: dict[str, Any] = {}
        self._measured: tuple[Scene, str] | None = None
        self._scale = 1.0  # presentation mode: PRESENTATION_SCALE
        self._diagram = DiagramRenderer(c1=scene.c1)
        self._c1 = scene.c1
        if film is None:
            film = "flat" if scene.planar else self.settings.geometry
            film = "patch" if film == "planar" else film
        self._build_controls(scene, film)
        self._build_preset_control()
        self._build_run_controls()
        self._build_outputs()
        self.widget = self._layout()
        self.update()

    # ------------------------------------------------------------------ building
    def _build_controls(self, scene: Scene, film: str) -> None:
        common = {"continuous_update": True, "style": _DESC, "layout": _WIDE}
        self.sliders: dict[str, w.ValueWidget] = {
            "eta": w.SelectionSlider(
                options=_choices(ETA_CHOICES, scene.eta),
                value=scene.eta,
                description=r"$\eta = 3E_s/E_f$",
                **common,
            ),
            "nu": w.FloatSlider(
                value=scene.nu,
                min=-0.9,
                max=0.5,
                step=0.01,
                description=r"Poisson ratio $\nu$",
                readout_format=".2f",
                **common,
            ),
            "R_over_h": w.SelectionSlider(
                options=_choices(R_CHOICES, scene.R_over_h),
                value=scene.R_over_h,
                description="curvature $R/h$",
                **common,
            ),
            "sigma_e": w.FloatSlider(
                value=scene.sigma_e,
                min=-1.0,
                max=10.0,
                step=0.01,
                description=r"excess stress $\Sigma_e$",
                readout_format=".2f",
                **common,
            ),
        }
        self.sliders["sigma_e"].add_class("gsh-sigma")
        for key, slider in self.sliders.items():
            slider.tooltip = glossary_tip(key)
        self.film = w.RadioButtons(
            options=[(label, key) for key, (label, _, _) in FILMS.items()],
            value=film,
            description="simulate",
            style=_DESC,
            layout=_WIDE,
        )
        self.film.tooltip = "what a run simulates (the read-out's last line repeats it)"
        self.film.add_class("gsh-film")
        for widget in (*self.sliders.values(), self.film):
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
        """Fill the sliders, the choice of what is simulated and the simulated time from
        a preset (:mod:`gsh_pypde.presets`); the status line says what it shows."""
        controls = preset_controls(name)
        scene = controls["scene"]
        for key in ("eta", "R_over_h"):  # the experiments' values join the slider's
            slider = self.sliders[key]
            values = tuple(v for _, v in slider.options)
            if key in scene and scene[key] not in values:
                slider.options = _choices(values, scene[key])
        scene.pop("planar")  # the film choice says it
        self.set_scene(film=controls["film"], **scene)
        if controls["t_end"] is not None:
            _, lo, hi = NUMBER_INPUTS["t_end"]
            self.t_end.value = min(max(controls["t_end"], lo), hi)
        preset = get_preset(name)
        self.status.value = f"preset {name} (a run ends {preset.expect}): {preset.what}"

    def _build_run_controls(self) -> None:
        self.t_end = self._number_input("t_end", self.settings.t_end, 100)
        self.run_button = w.Button(description="Run", button_style="success", icon="play")
        self.pair_button = w.Button(
            description="Flat film | sphere",
            button_style="primary",
            tooltip="the same material as a flat film and on the sphere, side by side",
        )
        self.stop_button = w.Button(description="Stop", button_style="danger", icon="stop")
        self.ramp_button = w.Button(description="Stress ramp", button_style="info")
        for button, name in (
            (self.run_button, "gsh-run"),
            (self.pair_button, "gsh-pair"),
            (self.stop_button, "gsh-stop"),
            (self.ramp_button, "gsh-ramp-button"),
        ):
            button.add_class(name)
        self.stop_button.disabled = True
        self.run_button.on_click(self.run)
        self.pair_button.on_click(self.side_by_side)
        self.stop_button.on_click(self.stop)
        self.ramp_button.on_click(self.ramp)
        self._build_ramp_controls()

    def _build_ramp_controls(self) -> None:
        r = self.ramp_settings
        self.ramp_range = w.FloatRangeSlider(
            value=(r.sigma_min, r.sigma_max),
            min=-1.0,
            max=10.0,
            step=0.1,
            description=r"ramp $\Sigma_e$ from/to",
            readout_format=".1f",
            style=_DESC,
            layout=_WIDE,
        )
        self.ramp_step = self._number_input("ramp_step", r.step, 0.05)
        self.ramp_relax = self._number_input("ramp_relax", r.t_relax, 50)
        self.ramp_reverse = w.Checkbox(
            value=r.reverse,
            description="reverse ramp (from the top down, then up)",
            indent=False,
            layout=w.Layout(width="auto"),
        )

    def _number_input(self, name: str, value: float, step: float) -> w.FloatText:
        """A number field that keeps what was typed; a value out of range is shown as
        an error and blocks the buttons until it is fixed (:meth:`check_inputs`)."""
        text, lo, hi = NUMBER_INPUTS[name]
        field = w.FloatText(
            value=value,
            step=step,
            description=text,
            tooltip=f"{text}: from {lo:g} to {hi:g}",
            style=_DESC,
            layout=w.Layout(width="400px"),
        )
        field.add_class(f"gsh-{name.replace('_', '-')}")
        field.observe(lambda _change: self.check_inputs(), names="value")
        return field

    def check_inputs(self) -> list[str]:
        """The errors of the number inputs (empty if all are in range); each is shown
        in the status, its field framed in red, and the buttons wait until it is fixed."""
        errors = []
        for name, (text, lo, hi) in NUMBER_INPUTS.items():
            field = getattr(self, name, None)
            if field is None:  # still building
                continue
            ok = lo <= field.value <= hi
            field.layout.border = None if ok else "2px solid #b00000"
            if not ok:
                errors.append(
                    f"{text} = {field.value:g} is out of range (allowed: {lo:g} to {hi:g})"
                )
        for button in (self.run_button, self.pair_button, self.ramp_button):
            button.disabled = bool(errors)
        if errors:
            self.status.value = (
                "<span class='gsh-input-error' style='color:#b00000'>invalid input: "
                + html.escape("; ".join(errors))
                + "</span>"
            )
        elif "gsh-input-error" in self.status.value:
            self.status.value = "ready"
        return errors

    def _build_outputs(self) -> None:
        self.readout_html = w.HTMLMath(layout=w.Layout(width="720px"))
        self.readout_html.add_class("gsh-readout")
        self.diagram_image = w.Image(format="png", layout=w.Layout(width="432px"))
        self.diagram_image.add_class("gsh-diagram")
        self.frame_image = w.Image(
            value=placeholder_png("press Run to simulate the scene"),
            format="png",
            layout=w.Layout(width="672px"),
        )
        self.frame_image.add_class("gsh-frame")
        self.pair_images = {}
        for name in SideBySide.PANELS:
            image = w.Image(format="png", layout=w.Layout(width="560px"))
            image.add_class(f"gsh-pair-{name}")
            self.pair_images[name] = image
        self.pair_box = w.HBox(
            list(self.pair_images.values()), layout=w.Layout(display="none", flex_flow="row wrap")
        )
        self.pair_box.add_class("gsh-pair-panels")
        self.ramp_image = w.Image(format="png", layout=w.Layout(width="480px", display="none"))
        self.ramp_image.add_class("gsh-ramp")
        self.ramp_note = w.HTMLMath(layout=w.Layout(width="480px", display="none"))
        self.ramp_note.add_class("gsh-ramp-note")
        self.status = w.HTMLMath(value="ready")
        self.status.add_class("gsh-status")
        self.glossary = w.Accordion(children=[w.HTMLMath(glossary_html())], selected_index=None)
        self.glossary.set_title(0, "glossary: what each symbol means")
        self.glossary.add_class("gsh-glossary")
        self.export = w.HTML(value="")
        self.export.add_class("gsh-export")
        self.present = w.Checkbox(
            value=False,
            description="presentation mode (large pictures and text)",
            indent=False,
            layout=w.Layout(width="auto"),
        )
        self.present.add_class("gsh-present")
        self.present.observe(lambda change: self.presentation(change.new), names="value")

    #: widths in pixels of the pictures at scale 1 (presentation mode multiplies them)
    _WIDTHS = {"diagram_image": 432, "frame_image": 672, "ramp_image": 480, "ramp_note": 480}

    def presentation(self, on: bool = True) -> None:
        """Presentation mode: pictures and read-out :data:`PRESENTATION_SCALE` times
        larger (text included, for a projector); the pictures are drawn again at the
        larger resolution from the next frame on."""
        self._scale = PRESENTATION_SCALE if on else 1.0
        self.present.value = bool(on)
        for name, width in self._WIDTHS.items():
            getattr(self, name).layout.width = f"{width * self._scale:.0f}px"
        for image in self.pair_images.values():
            image.layout.width = f"{560 * self._scale:.0f}px"
        self.readout_html.layout.width = f"{720 * self._scale:.0f}px"
        self.glossary.children[0].value = glossary_html(self._scale)
        self._diagram = DiagramRenderer(c1=self._c1, dpi=80.0 * self._scale)
        self.update()

    def _layout(self) -> w.Widget:
        controls = w.VBox(
            [
                self.preset,
                *self.sliders.values(),
                self.film,
                self.t_end,
                w.HBox([self.run_button, self.pair_button, self.stop_button]),
                self.ramp_button,
                self.ramp_range,
                self.ramp_step,
                self.ramp_relax,
                self.ramp_reverse,
            ],
            layout=w.Layout(width="420px"),
        )
        title = w.HTMLMath(
            "<h3>Wrinkling of a stiff film on a soft substrate: GSH explorer</h3>"
            "Move the sliders: the theory read-out and the marker on the Fig. 3 diagram "
            "follow at once. <b>Run</b> simulates the scene live and then measures it "
            "against the theory; <b>Flat film | sphere</b> runs the same material on a "
            "flat film and on the sphere side by side; <b>Stress ramp</b> steps $\\Sigma_e$ "
            "up and down and draws the amplitude point by point over the theory."
        )

        def wrap() -> w.Layout:  # presentation mode: the panels wrap
            return w.Layout(flex_flow="row wrap")

        return w.VBox(
            [
                title,
                self.present,
                w.HBox([controls, self.readout_html], layout=wrap()),
                w.HBox([self.diagram_image, self.frame_image], layout=wrap()),
                self.pair_box,
                self.status,
                self.export,
                self.glossary,
                w.HBox([self.ramp_image, self.ramp_note], layout=wrap()),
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
        return Scene(planar=FILMS[self.film.value][1], c1=self._c1, **s)

    def set_scene(self, **values: Any) -> None:
        """Set controls by scene field name (eta, nu, R_over_h, sigma_e), ``film`` (a
        key of :data:`~gsh_pypde.explore.live.FILMS`) or ``planar`` (True: the flat
        film; False: the sphere unless a curved film is already chosen).

        Each change runs the same callback as moving the control by hand. A value
        outside a slider's range raises ValueError naming the field and the range.
        """
        for key, value in values.items():
            if key in ("film", "planar"):
                self._set_film(key, value)
                continue
            if key not in self.sliders:
                allowed = ", ".join([*self.sliders, "film", "planar"])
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

    def _set_film(self, key: str, value: Any) -> None:
        if key == "planar":
            value = "flat" if value else ("sphere" if self.film.value == "flat" else None)
            if value is None:
                return
        if value not in FILMS:
            raise ValueError(f"film = {value!r} is not a choice (allowed: {', '.join(FILMS)})")
        self.film.value = value

    def update(self, change: Any = None) -> Readout | None:
        """Recompute the read-out, the line naming what a run simulates and the Fig. 3
        marker from the controls."""
        self.sliders["R_over_h"].disabled = FILMS[self.film.value][1]
        try:
            scene = self.scene
            readout = compute_readout(scene)
        except ValueError as err:
            self.readout = None
            self.readout_html.value = f"<div style='color:#b00000'>invalid scene: {err}</div>"
            return None
        self.readout = readout
        simulated = describe_film(self.film.value, readout.params, self._run_settings())
        self.readout_html.value = (
            f"<div style='font-size:{100 * self._scale:.0f}%'>{readout_html(readout)}"
            f"<div class='gsh-simulated'><b>a run simulates:</b> {math_html(simulated)}</div>"
            "</div>"
        )
        measured = self._measured[1] if self._measured and self._measured[0] == scene else None
        self.diagram_image.value = self._diagram.render(scene, measured=measured)
        return readout

    # ------------------------------------------------------------------ runs
    def _run_settings(self, film: str | None = None) -> RunSettings:
        s = self.settings
        base = RunSettings(
            t_end=float(self.t_end.value),
            frames=s.frames,
            accuracy=s.accuracy,
            noise=s.noise,
            seed=s.seed,
            lmax_cap=s.lmax_cap,
        )
        return film_settings(film or self.film.value, base)

    def _can_run(self) -> bool:
        """Whether the scene and the number inputs are valid (else the status says why)."""
        if self.check_inputs():
            return False
        if self.readout is None:
            self.status.value = "cannot run: the scene is invalid"
            return False
        return True

    def _prepare(self) -> None:
        """Stop a running simulation and clear the last measurement."""
        self.stop()
        if self.worker is not None and not self.worker.join(timeout=5.0):
            _logger.warning("the previous run did not stop within 5 s")
        self.comparison = None
        self._pngs: list[bytes] = []  # the frames of a single run, for its movie
        self.export.value = ""
        self._t_run = time.perf_counter()
        self.timings = {"first_frame": None, "frames": []}

    def _begin(self, worker: Any, description: str, notes: list[str]) -> None:
        self.worker = worker
        self.stop_button.disabled = False
        note = "; ".join(notes)
        self.status.value = f"running: {html.escape(description)}" + (
            f" ({html.escape(note)})" if note else ""
        )
        worker.start()

    def _refuse(self, what: str, err: Exception) -> None:
        self.status.value = (
            f"<span style='color:#b00000'>cannot {what}: {html.escape(str(err))}</span>"
        )

    def run(self, _button: Any = None) -> LiveRun | None:
        """Start a live relaxation of the current scene (stops a running one)."""
        if not self._can_run():
            return None
        self._prepare()
        self._run_readout = self.readout
        try:
            worker = LiveRun(
                self.readout.params,
                self._run_settings(),
                on_frame=self._current_only(self._show_frame),
                on_done=self._done,
            )
        except ValueError as err:
            self._refuse("run", err)
            return None
        self._show_single()
        self._renderer = FrameRenderer(
            worker.simulation.grid, t_span=worker.settings.t_end, dpi=80 * self._scale
        )
        self._history: list[tuple[float, float, float]] = []
        self._begin(worker, worker.simulation.description, worker.simulation.notes)
        return worker

    def side_by_side(self, _button: Any = None) -> SideBySide | None:
        """Run the current material as a flat film and on the sphere of the R/h
        slider, side by side, on one colour scale (stops a running simulation)."""
        if not self._can_run():
            return None
        self._prepare()
        scenes = {"flat": self.scene.with_(planar=True), "sphere": self.scene.with_(planar=False)}
        self._pair_readouts = {k: compute_readout(v) for k, v in scenes.items()}
        try:
            worker = SideBySide(
                self._pair_readouts["flat"].params,
                self._pair_readouts["sphere"].params,
                self._run_settings("sphere"),
                on_frame=self._current_only(self._show_pair_frame),
                on_done=self._done,
            )
        except ValueError as err:
            self._refuse("run side by side", err)
            return None
        t_end = worker.settings.t_end
        self._pair = {
            name: {
                "renderer": FrameRenderer(run.simulation.grid, t_span=t_end, dpi=66 * self._scale),
                "history": [],
                "frame": None,
            }
            for name, run in worker.runs.items()
        }
        self._pair_lock = threading.Lock()
        self._show_pair()
        self._begin(worker, worker.description, [])
        return worker

    def _ramp_settings(self) -> RampSettings:
        lo, hi = self.ramp_range.value
        return RampSettings(
            sigma_min=float(lo),
            sigma_max=float(hi),
            step=float(self.ramp_step.value),
            t_relax=float(self.ramp_relax.value),
            kick=self.ramp_settings.kick,
            reverse=bool(self.ramp_reverse.value),
        )

    def ramp(self, _button: Any = None) -> StressRamp | None:
        """Start a stress ramp of the current material and curvature."""
        if not self._can_run():
            return None
        try:
            ramp = self._ramp_settings()
            self._prepare()
            worker = StressRamp(
                self.readout.params,
                self._run_settings(),
                ramp,
                on_point=self._current_only(self._show_point),
                on_done=self._done,
            )
        except ValueError as err:
            self._refuse("ramp", err)
            return None
        self._run_readout = self.readout
        self._ramp_renderer = RampRenderer(
            kappa=self.readout.scene.kappa,
            c1=self._c1,
            sigma_range=(ramp.sigma_min, ramp.sigma_max),
            dpi=80 * self._scale,
        )
        self.ramp_image.value = self._ramp_renderer.render([])
        self.ramp_note.value = _ramp_note()
        self.ramp_image.layout.display = self.ramp_note.layout.display = None
        self._show_single()
        t_span = sum(ramp.relax_time(i) for i in range(len(ramp.schedule())))
        self._renderer = FrameRenderer(worker.simulation.grid, t_span=t_span, dpi=80 * self._scale)
        self._history = []
        self._begin(worker, worker.simulation.description, worker.simulation.notes)
        return worker

    def stop(self, _button: Any = None) -> None:
        """Stop the running simulation at its next frame (returns at once)."""
        if self.worker is not None:
            self.worker.stop()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the current run has ended; True if it has."""
        return True if self.worker is None else self.worker.join(timeout)

    def _show_single(self) -> None:
        self.frame_image.layout.display = None
        self.pair_box.layout.display = "none"

    def _show_pair(self) -> None:
        for name, image in self.pair_images.items():
            image.value = placeholder_png(f"{name}: starting", dpi=66)
        self.pair_box.layout.display = None
        self.frame_image.layout.display = "none"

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

    def _timing(self, frame: Frame) -> None:
        wall = time.perf_counter() - self._t_run
        if self.timings.get("first_frame") is None:
            self.timings["first_frame"] = wall
        self.timings["frames"].append((frame.t, wall))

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
        self._pngs.append(self.frame_image.value)
        self._timing(frame)
        if isinstance(self.worker, LiveRun):
            total = self.worker.settings.t_end
            self.status.value = (
                f"running: {html.escape(self.worker.simulation.description)}; t = "
                f"{frame.t:.0f} of {total:.0f} (frame {frame.index + 1})"
            )
        for hook in self.frame_hooks:
            hook(frame)

    def _draw_panel(self, name: str) -> None:
        panel = self._pair[name]
        frame = panel["frame"]
        caption = r"flat film ($\kappa = 0$)" if name == "flat" else "sphere"
        self.pair_images[name].value = panel["renderer"].render(
            frame.data,
            t=frame.t,
            energy=frame.energy,
            amplitude=frame.amplitude,
            history=panel["history"],
            caption=caption,
        )

    def _show_pair_frame(self, name: str, frame: Frame) -> None:
        """One panel's frame; both panels share one colour limit, so when it changes
        the other panel is drawn again on the new scale."""
        with self._pair_lock:
            panel = self._pair[name]
            panel["frame"] = frame
            panel["history"].append((frame.t, frame.amplitude, frame.energy))
            shown = [p["frame"].data for p in self._pair.values() if p["frame"] is not None]
            vmax = colour_limit(shown)
            changed = [n for n, p in self._pair.items() if p["renderer"].vmax != vmax]
            for n in self._pair:
                self._pair[n]["renderer"].vmax = vmax
            for n in {name, *changed}:
                if self._pair[n]["frame"] is not None:
                    self._draw_panel(n)
            self._timing(frame)
            self.status.value = f"running side by side: {name} at t = {frame.t:.0f}"
        for hook in self.frame_hooks:
            hook(frame)

    def _show_point(self, point: RampPoint, frame: Frame) -> None:
        self._show_frame(frame, caption=rf"$\Sigma_e$ = {point.sigma_e:.2f} ({point.direction})")
        self.ramp_image.value = self._ramp_renderer.render(self.worker.points)
        self.status.value = (
            rf"stress ramp ({point.direction}): $\Sigma_e$ = {point.sigma_e:.2f}, "
            f"U = {point.amplitude:.3g} h, measured {point.label or '?'}, step "
            f"{len(self.worker.points)} of {len(self.worker.ramp.schedule())}"
        )

    def _done(self, worker: Any) -> None:
        if worker is not self.worker:
            return
        self.stop_button.disabled = True
        head = f"{worker.status}: {html.escape(worker.message)}"
        try:
            tables = self._measure(worker)
        except Exception as err:  # the run's result stays on screen: say what failed
            _logger.exception("post-run comparison failed")
            tables = f"<div>no comparison: {html.escape(str(err))}</div>"
        self.status.value = head + tables
        try:
            self.export.value = download_links(self._exports(worker))
        except Exception as err:  # e.g. no movie writer: the pictures stay on the page
            _logger.exception("export failed")
            self.export.value = f"no export: {html.escape(str(err))}"

    def _exports(self, worker: Any) -> dict[str, tuple[str, bytes]]:
        """The pictures of the finished run to save: the frame(s), Fig. 3, the ramp and
        the run as a movie (MP4 with the movie extra, else GIF)."""
        files = {"Fig. 3 (PNG)": ("gsh-fig3.png", self.diagram_image.value)}
        if isinstance(worker, SideBySide):
            for name, image in self.pair_images.items():
                files[f"{name} panel (PNG)"] = (f"gsh-{name}.png", image.value)
            return files
        files["frame (PNG)"] = ("gsh-frame.png", self.frame_image.value)
        if isinstance(worker, StressRamp):
            files["ramp (PNG)"] = ("gsh-ramp.png", self.ramp_image.value)
        if len(self._pngs) > 1:
            data, suffix = movie_from_pngs(self._pngs)
            files[f"run ({suffix.upper()})"] = (f"gsh-run.{suffix}", data)
        return files

    def _measure(self, worker: Any) -> str:
        """Measure the end state(s) against the theory; the HTML for the status."""
        if isinstance(worker, SideBySide):
            self.comparison = {
                name: compare_run(self._pair_readouts[name], run.final_state)
                for name, run in worker.runs.items()
                if run.final_state is not None
            }
            for name, c in self.comparison.items():
                self._mark(self._pair_readouts[name].scene, c.label)
            tables = "".join(
                comparison_html(c, f"{name}: simulation against theory")
                for name, c in self.comparison.items()
            )
            return f"<div style='display:flex;gap:2em'>{tables}</div>"
        if isinstance(worker, LiveRun) and worker.final_state is not None:
            self.comparison = compare_run(self._run_readout, worker.final_state)
            self._mark(self._run_readout.scene, self.comparison.label)
            self._show_rulers(worker, self.comparison)
            return comparison_html(self.comparison)
        return ""

    def _mark(self, scene: Scene, label: str) -> None:
        """Colour the Fig. 3 marker by the phase measured on ``scene`` while the
        controls show that scene."""
        if self.readout is not None and self.readout.scene == scene:
            self._measured = (scene, label)
            self.diagram_image.value = self._diagram.render(scene, measured=label)

    def _show_rulers(self, worker: LiveRun, c: Any) -> None:
        """The last frame again, with the measured and the predicted wavelength drawn
        on the pattern as scale bars."""
        if c.wavelength is None or not worker.frames:
            return
        rulers = [
            (c.wavelength, f"measured {c.wavelength:.3g} h", "black"),
            (c.wavelength_theory, rf"$2\pi/k_c$ = {c.wavelength_theory:.3g} h", "darkgreen"),
        ]
        if draw_rulers(self._renderer, rulers):
            last = worker.frames[-1]
            self.frame_image.value = self._renderer.render(
                last.data,
                t=last.t,
                energy=last.energy,
                amplitude=last.amplitude,
                history=self._history,
                caption="wavelength: measured (black) and predicted (green)",
            )


def _ramp_note() -> str:
    """Why the simulated loop is not the Eq. 4 loop, with the link to the docs."""
    return (
        "<div style='font-size:small'>Points are filled with the colour of the measured "
        "phase; the translucent arrows are the jumps of the Eq. 4 loops. "
        f"{math_html(WHY_THRESHOLDS_DIFFER)} See {theory_docs_link()}.</div>"
    )


def explorer(*, preset: str | None = None, film: str | None = None, **scene: Any) -> Explorer:
    """An :class:`Explorer` for a scene given by field names (eta, nu, R_over_h,
    sigma_e, planar, c1) and what is simulated (``film``: a key of
    :data:`~gsh_pypde.explore.live.FILMS`), or for a preset (:mod:`gsh_pypde.presets`;
    without either, the preset named by the environment variable ``GSH_EXPLORER_PRESET``,
    which ``gsh-pypde explore --preset NAME`` sets); the default is the paper's Fig. 4
    sphere."""
    if preset is None and not scene and film is None:
        preset = os.environ.get("GSH_EXPLORER_PRESET") or None
    if film is not None and film not in FILMS:
        raise ValueError(f"film = {film!r} is not a choice (allowed: {', '.join(FILMS)})")
    if film is not None:
        scene.setdefault("planar", FILMS[film][1])
        if scene["planar"] != FILMS[film][1]:
            raise ValueError(f"planar = {scene['planar']!r} contradicts film = {film!r}")
    ex = Explorer(Scene(**scene), film=film)
    if preset is not None:
        ex.apply_preset(preset)
    return ex
