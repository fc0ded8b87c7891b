r"""Small simulations for the explorer: a live relaxation and a stress ramp.

Both run the public route of the package (grid from
:func:`~gsh_pypde.workflows.simulate.make_grid`, :class:`~gsh_pypde.pde.GSHPDE`, the
spectral ETD solver through :func:`~gsh_pypde.workflows.simulate.evolve`, which stops
on a blow-up instead of raising) in a background thread, hand each frame to a callback
and stop at the next frame when :meth:`LiveRun.stop` is called.

Speed against accuracy (the explorer is for watching, not for measuring): the default
is the ``"draft"`` accuracy preset, ETDRK4 under tolerance 1e-3 with 2x dealiasing and,
on the sphere, ``lmax = 2 k_c R`` (57 for the default sphere R/h = 40, eta = 0.328);
the presets' costs in accuracy are measured in ``benchmarks/accuracy_speed.py`` (draft:
about 2 % in the energy density). A sphere whose resolution would need
``lmax > lmax_cap`` (default 128, about R/h = 90 at eta = 0.328) is simulated on a
planar patch with the sphere's coefficients instead, and the run says so.

Stress ramp: :math:`\Sigma_e` goes up from ``sigma_min`` to ``sigma_max`` in steps and
back down (or, reversed, down first); at each step the state of the previous one relaxes
for ``t_relax`` and the peak-to-peak amplitude :math:`U = \max u - \min u` and the
measured morphology are recorded. Before each step a small
Gaussian perturbation of standard deviation ``kick`` (film imperfections) is added, so
that a flat film that has become unstable can leave the flat state within a step. With
a finite ``t_relax`` the jump on the way up comes later than the linear threshold
(critical slowing down near onset): the loop is wider than the static one.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pde.trackers.base import FinishedSimulation, TrackerBase

from ..tools.validation import check_choice, check_int, check_range, check_real
from ._core import (
    ACCURACY_PRESETS,
    GSHPDE,
    GSHParameters,
    SolverOptions,
    analyze_morphology,
    evolve,
    make_grid,
    random_state,
)

__all__ = [
    "FILMS",
    "GEOMETRIES",
    "LMAX_CAP",
    "Frame",
    "LiveRun",
    "RampPoint",
    "RampSettings",
    "RunSettings",
    "Simulation",
    "StressRamp",
    "SideBySide",
    "build_simulation",
    "describe_film",
    "film_settings",
    "plan_simulation",
]

_logger = logging.getLogger(__name__)

#: Geometries of the explorer's simulations.
GEOMETRIES = ("sphere", "planar")

#: Largest sphere resolution the explorer runs live.
LMAX_CAP = 128


def _positive(name: str, value: Any, *, integer: bool = False, zero: bool = False) -> float:
    """A number > 0 (>= 0 with ``zero``; an integer with ``integer``)."""
    if integer:
        return check_int(name, value, minimum=0 if zero else 1)
    return check_range(name, value, lo=0.0, lo_open=not zero)


@dataclass(frozen=True)
class RunSettings:
    """How the explorer simulates.

    Args:
        geometry: ``"sphere"`` or ``"planar"`` (periodic patch of 12 wavelengths).
        t_end: simulated time of a live run, > 0.
        frames: number of frames of a live run, >= 1.
        accuracy: accuracy preset of :mod:`gsh_pypde.workflows.simulate` (resolution,
            tolerance, scheme, dealiasing).
        noise: standard deviation of the random initial state (units of h), >= 0.
        seed: seed of the initial state.
        lmax_cap: largest sphere lmax run live, >= 8.
        fallback: above ``lmax_cap``, simulate a planar patch with the sphere's
            coefficients and say so (True), or refuse with a ValueError (False: what
            the explorer does, so that the run is what its controls say).
    """

    geometry: str = "sphere"
    t_end: float = 1200.0
    frames: int = 48
    accuracy: str = "draft"
    noise: float = 0.1
    seed: int = 0
    lmax_cap: int = LMAX_CAP
    fallback: bool = True

    def __post_init__(self) -> None:
        if self.geometry not in GEOMETRIES:
            raise ValueError(
                f"geometry = {self.geometry!r} is not supported (allowed: {', '.join(GEOMETRIES)})"
            )
        if self.accuracy not in ACCURACY_PRESETS:
            raise ValueError(
                f"accuracy = {self.accuracy!r} is not supported "
                f"(allowed: {', '.join(ACCURACY_PRESETS)})"
            )
        _positive("t_end", self.t_end)
        _positive("frames", self.frames, integer=True)
        _positive("noise", self.noise, zero=True)
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise ValueError(f"seed = {self.seed!r} must be an integer")
        if not isinstance(self.lmax_cap, int) or self.lmax_cap < 8:
            raise ValueError(f"lmax_cap = {self.lmax_cap!r} is out of range (allowed: >= 8)")
        check_choice("fallback", self.fallback, (True, False))


@dataclass
class Simulation:
    """A built simulation: grid, equation, solver options, and what was chosen and why."""

    params: GSHParameters
    grid: Any
    eq: GSHPDE
    options: SolverOptions
    geometry: str
    description: str
    notes: list[str] = field(default_factory=list)


#: The explorer's one choice of what is simulated: name -> (button label, whether the
#: theory is that of a flat film (kappa = 0), geometry of the run).
FILMS = {
    "flat": ("flat film (κ = 0)", True, "planar"),
    "patch": ("curved-film coefficients on a flat patch", False, "planar"),
    "sphere": ("sphere", False, "sphere"),
}


def film_settings(film: str, settings: RunSettings) -> RunSettings:
    """``settings`` for the explorer's choice ``film`` (a key of :data:`FILMS`): its
    geometry, and no fallback (what the choice says is what runs)."""
    check_choice("film", film, tuple(FILMS))
    return dataclasses.replace(settings, geometry=FILMS[film][2], fallback=False)


def describe_film(film: str, params: GSHParameters, settings: RunSettings) -> str:
    """What a run of ``params`` for the explorer's choice ``film`` simulates, a
    sentence (or why it cannot run), formulas in TeX (:mod:`.mathtext`)."""
    try:
        geometry, lmax, _ = plan_simulation(params, film_settings(film, settings))
    except ValueError as err:
        return f"cannot run: {err}"
    if film == "flat":
        return (
            r"a flat film ($\kappa = 0$) on a periodic planar patch: the planar theory "
            r"($b = \Gamma_1 = \Gamma_2 = 0$, no curvature anywhere)"
        )
    if film == "patch":
        return (
            f"a flat periodic patch with the coefficients of a film curved to $R/h$ = "
            f"{params.radius:.4g}: the curvature enters only through the coefficients "
            r"($b$, $\Gamma_1$, $\Gamma_2$ and the shifts of $\gamma_0$ and $a$); the film "
            "itself is flat"
        )
    return (
        f"the whole sphere $R/h$ = {params.radius:.4g} (spherical harmonics up to "
        rf"$\ell_{{\max}}$ = {lmax})"
    )


def _sphere_lmax(params: GSHParameters, lmax_per_kR: float) -> int:
    return max(8, math.ceil(lmax_per_kR * params.k_c * params.radius))


def plan_simulation(
    params: GSHParameters, settings: RunSettings
) -> tuple[str, int | None, list[str]]:
    """What :func:`build_simulation` will simulate, without building it: the geometry
    (``"sphere"`` or ``"planar"``), the sphere's lmax (None on a patch) and the notes
    saying why it differs from ``settings.geometry``. ValueError where the sphere is too
    fine to watch and ``settings.fallback`` is False."""
    pre = ACCURACY_PRESETS[settings.accuracy]
    notes: list[str] = []
    geometry = settings.geometry
    if geometry == "sphere" and params.radius is None:
        if not settings.fallback:
            raise ValueError("a flat film (kappa = 0) has no sphere to simulate")
        geometry = "planar"
        notes.append("a planar film has no sphere: simulating a planar patch")
    if geometry != "sphere":
        return geometry, None, notes
    lmax = _sphere_lmax(params, pre["lmax_per_kR"])
    if lmax <= settings.lmax_cap:
        return geometry, lmax, notes
    largest = math.floor(settings.lmax_cap / (pre["lmax_per_kR"] * params.k_c))
    if not settings.fallback:
        raise ValueError(
            f"R/h = {params.radius:.4g} is out of range for a live sphere (it needs "
            f"lmax = {lmax} > {settings.lmax_cap}; allowed: R/h up to about {largest} for this "
            "material): choose the curved-film coefficients on a patch instead"
        )
    notes.append(
        f"the sphere R/h = {params.radius:.4g} needs lmax = {lmax} > {settings.lmax_cap} "
        "(too slow to watch): simulating a planar patch with the sphere's coefficients"
    )
    return "planar", None, notes


def build_simulation(params: GSHParameters, settings: RunSettings) -> Simulation:
    """Grid, equation and solver options for ``params`` under ``settings``
    (:func:`plan_simulation` says which geometry)."""
    pre = ACCURACY_PRESETS[settings.accuracy]
    geometry, lmax, notes = plan_simulation(params, settings)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if geometry == "sphere":
            grid, model, res = make_grid(params, "sphere", lmax=lmax)
            where = f"sphere R/h = {params.radius:.4g}, lmax = {grid.lmax}"
        else:
            grid, model, res = make_grid(params, "planar", ppw=pre["ppw"])
            Lx, Ly = res["lengths"]
            where = f"planar patch {Lx:.0f} x {Ly:.0f} h, {res['shape'][0]} x {res['shape'][1]}"
    notes += [str(w.message) for w in caught]
    options = SolverOptions(tolerance=pre["tolerance"], scheme=pre["scheme"], dealias="2")
    desc = (
        f"{where}, {settings.accuracy} accuracy ({options.scheme}, tolerance {options.tolerance:g})"
    )
    _logger.info("explorer simulation: %s", desc)
    return Simulation(params, grid, GSHPDE(params), options, geometry, desc, notes)


@dataclass(frozen=True)
class Frame:
    """One picture of a run: simulated time, energy, U = max u - min u and the field."""

    index: int
    t: float
    energy: float
    amplitude: float
    u_min: float
    u_max: float
    data: np.ndarray
    wall: float  #: seconds since the run was started


class _WatchTracker(TrackerBase):
    """Hands the state to a callback at each interrupt; stops when the event is set."""

    name = "explorer_watch"

    def __init__(self, callback: Callable[[Any, float], None], stop: threading.Event, **kw):
        super().__init__(**kw)
        self._callback = callback
        self._stop = stop

    def handle(self, field: Any, t: float) -> None:
        if self._callback is not None:
            self._callback(field, t)
        if self._stop.is_set():
            raise FinishedSimulation("stopped by the user")


class _OwnTrackerTimeFilter(logging.Filter):
    """Drops py-pde's 'more time on trackers than on the simulation' note of one thread.

    Rendering frames is the explorer's purpose, so that note is expected there.
    """

    def __init__(self, thread_id: int):
        super().__init__()
        self.thread_id = thread_id

    def filter(self, record: logging.LogRecord) -> bool:
        own = record.thread == self.thread_id
        return not (own and str(record.msg).startswith("Spent more time on handling trackers"))


#: py-pde's logger that reports the time spent in trackers.
_PDE_CONTROLLER_LOGGER = logging.getLogger("pde.solvers.controller")


class _Worker:
    """Shared thread handling of :class:`LiveRun` and :class:`StressRamp`."""

    def __init__(self, on_done: Callable[[Any], None] | None):
        self.on_done = on_done
        self.status = "ready"  # ready | running | finished | stopped | diverged | error
        self.message = ""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = time.perf_counter()

    def start(self) -> threading.Thread:
        """Run in a background (daemon) thread; returns the thread."""
        if self._thread is not None:
            raise RuntimeError("a run can be started only once")
        self.status = "running"
        self._thread = threading.Thread(target=self.run, name=type(self).__name__, daemon=True)
        self._thread.start()
        return self._thread

    def stop(self) -> None:
        """Ask the run to stop at its next frame (returns at once)."""
        self._stop.set()

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the thread; True if it has finished."""
        if self._thread is not None:
            self._thread.join(timeout)
            return not self._thread.is_alive()
        return self.status not in ("running",)

    @property
    def running(self) -> bool:
        """Whether the run is going on."""
        return self.status == "running"

    def run(self) -> None:
        """The whole run in the calling thread (what the thread executes)."""
        self.status = "running"
        quiet = _OwnTrackerTimeFilter(threading.get_ident())
        _PDE_CONTROLLER_LOGGER.addFilter(quiet)
        try:
            self._run()
        except Exception as err:  # the thread must report, not die silently
            _logger.exception("explorer run failed")
            self.status, self.message = "error", f"{type(err).__name__}: {err}"
        finally:
            _PDE_CONTROLLER_LOGGER.removeFilter(quiet)
        if self.on_done is not None:
            try:
                self.on_done(self)
            except Exception:  # a failing callback must not kill the thread silently
                _logger.exception("explorer on_done callback failed")

    def _run(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _frame(self, index: int, state: Any, t: float, eq: GSHPDE, dealias: str) -> Frame:
        u = np.array(state.data, copy=True)
        # the samples' extremes, as in a run's series: the band-limited ones cost 40-110 ms
        # per frame on the default sphere (trackers.EnergyTracker)
        u_min, u_max = float(u.min()), float(u.max())
        return Frame(
            index=index,
            t=float(t),
            energy=float(eq.energy(state, method="spectral", dealias=dealias)),
            amplitude=float(u_max - u_min),
            u_min=float(u_min),
            u_max=float(u_max),
            data=u,
            wall=time.perf_counter() - self._t0,
        )


class LiveRun(_Worker):
    """A relaxation from a random state, frame by frame.

    Args:
        params: the GSH parameters.
        settings: geometry, simulated time, frames, accuracy, initial state.
        on_frame: called with each :class:`Frame` (in the run's thread).
        on_done: called with this object when the run ends (any status).

    Attributes:
        simulation: the built :class:`Simulation` (grid, equation, notes).
        frames: the frames so far (the field data of the newest one only, to save memory).
        status, message: how the run ended.
    """

    def __init__(
        self,
        params: GSHParameters,
        settings: RunSettings = RunSettings(),  # noqa: B008 - frozen dataclass
        *,
        on_frame: Callable[[Frame], None] | None = None,
        on_done: Callable[[Any], None] | None = None,
    ):
        super().__init__(on_done)
        self.settings = settings
        self.on_frame = on_frame
        self.simulation = build_simulation(params, settings)
        self.frames: list[Frame] = []
        self.final_state: Any = None

    def _run(self) -> None:
        sim, st = self.simulation, self.settings
        state = random_state(sim.grid, st.noise, st.seed)

        def grab(field: Any, t: float) -> None:
            frame = self._frame(len(self.frames), field, t, sim.eq, sim.options.dealias)
            if self.frames:  # keep the time series, drop the older fields
                old = self.frames[-1]
                self.frames[-1] = dataclasses.replace(old, data=np.empty(0))
            self.frames.append(frame)
            if self.on_frame is not None:
                self.on_frame(frame)

        tracker = _WatchTracker(grab, self._stop, interrupts=st.t_end / st.frames)
        result = evolve(sim.eq, state, (0.0, st.t_end), sim.options, trackers=[tracker])
        self.final_state = result.state
        if not self.frames or self.frames[-1].t < result.t - 1e-9 * st.t_end:
            grab(result.state, result.t)  # the end state is always shown
        if result.status == "diverged":
            self.status, self.message = "diverged", result.message
        elif self._stop.is_set():
            self.status, self.message = "stopped", f"at t = {result.t:.0f}"
        else:
            self.status, self.message = "finished", f"reached t = {result.t:.0f}"
        _logger.info("explorer run %s: %s", self.status, self.message)


@dataclass(frozen=True)
class RampSettings:
    r"""Stress ramp: :math:`\Sigma_e` up from ``sigma_min`` to ``sigma_max`` and back.

    Args:
        sigma_min, sigma_max: ends of the ramp, -1 <= sigma_min < sigma_max.
        step: stress step, > 0.
        t_relax: simulated time of relaxation at each step, > 0.
        kick: standard deviation (units of h) of the perturbation added before each
            step, >= 0 (see the module docstring).
        reverse: start at ``sigma_max`` and go down, then back up (the first step
            then relaxes for ``FIRST_RELAX`` times ``t_relax``, so that the pattern
            that the ramp starts from has formed).
    """

    sigma_min: float = -1.0
    sigma_max: float = 1.4
    step: float = 0.1
    t_relax: float = 300.0
    kick: float = 0.01
    reverse: bool = False

    #: relaxation of a reverse ramp's first step, in units of t_relax
    FIRST_RELAX = 4

    def __post_init__(self) -> None:
        for name in ("sigma_min", "sigma_max"):
            check_real(name, getattr(self, name))
        if not -1.0 <= self.sigma_min < self.sigma_max:
            raise ValueError(
                f"sigma_min = {self.sigma_min!r}, sigma_max = {self.sigma_max!r} are out of "
                "range (allowed: -1 <= sigma_min < sigma_max)"
            )
        _positive("step", self.step)
        _positive("t_relax", self.t_relax)
        _positive("kick", self.kick, zero=True)
        check_choice("reverse", self.reverse, (True, False))

    def schedule(self) -> list[tuple[str, float]]:
        """The (direction, Sigma_e) steps: up including both ends, then down (reverse:
        down including both ends, then up)."""
        n = max(1, round((self.sigma_max - self.sigma_min) / self.step))
        up = [self.sigma_min + (self.sigma_max - self.sigma_min) * i / n for i in range(n + 1)]
        if self.reverse:
            return [("down", s) for s in reversed(up)] + [("up", s) for s in up[1:]]
        return [("up", s) for s in up] + [("down", s) for s in reversed(up[:-1])]

    def relax_time(self, index: int) -> float:
        """Simulated time of relaxation at step ``index`` of the schedule."""
        return self.t_relax * (self.FIRST_RELAX if self.reverse and index == 0 else 1)


@dataclass(frozen=True)
class RampPoint:
    """One relaxed step of a stress ramp; ``label`` is its measured morphology
    (:func:`gsh_pypde.morphology.analyze`; None if it could not be measured)."""

    direction: str
    sigma_e: float
    amplitude: float
    u_min: float
    u_max: float
    t: float
    label: str | None = None


def _measured_label(state: Any, params: GSHParameters) -> str | None:
    """The morphology label of ``state`` (None if the analysis cannot tell)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a coarse live grid: the label is indicative
            return analyze_morphology(state, wavelength=params.wavelength).label
    except ValueError as err:
        _logger.info("ramp point not classified: %s", err)
        return None


class StressRamp(_Worker):
    """Step Sigma_e up then down, relaxing at each step; U against Sigma_e point by point.

    Args:
        params: GSH parameters of the scene (its Sigma_e is not used; built from
            material constants, so that :meth:`GSHParameters.with_sigma_e` works).
        settings: geometry and accuracy (t_end and frames are not used).
        ramp: the stress schedule.
        on_point: called with each :class:`RampPoint` and the :class:`Frame` of its
            relaxed state (in the run's thread).
        on_done: called with this object when the ramp ends.

    Attributes:
        points: the points so far. simulation, status, message as for :class:`LiveRun`.
    """

    def __init__(
        self,
        params: GSHParameters,
        settings: RunSettings = RunSettings(),  # noqa: B008 - frozen dataclass
        ramp: RampSettings = RampSettings(),  # noqa: B008 - frozen dataclass
        *,
        on_point: Callable[[RampPoint, Frame], None] | None = None,
        on_done: Callable[[Any], None] | None = None,
    ):
        super().__init__(on_done)
        if params.eta is None:
            raise ValueError("a stress ramp needs parameters built from material constants")
        self.ramp = ramp
        self.settings = settings
        self.on_point = on_point
        self.simulation = build_simulation(params, settings)
        self.points: list[RampPoint] = []

    def _params_at(self, sigma_e: float) -> GSHParameters:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return self.simulation.params.with_sigma_e(sigma_e)

    def _run(self) -> None:
        sim, ramp = self.simulation, self.ramp
        rng = np.random.default_rng(self.settings.seed)
        state = random_state(sim.grid, ramp.kick, self.settings.seed)
        t = 0.0
        stopper = _WatchTracker(None, self._stop, interrupts=ramp.t_relax / 10)
        for index, (direction, sigma) in enumerate(ramp.schedule()):
            params = self._params_at(sigma)
            eq = GSHPDE(params)
            if ramp.kick > 0:
                state.data += rng.normal(0.0, ramp.kick, state.data.shape)
            t_next = t + ramp.relax_time(index)
            result = evolve(eq, state, (t, t_next), sim.options, trackers=[stopper])
            state, t = result.state, result.t
            if result.status == "diverged":
                self.status, self.message = "diverged", result.message
                return
            if self._stop.is_set():
                self.status, self.message = "stopped", f"at Sigma_e = {sigma:.3g}"
                return
            frame = self._frame(len(self.points), state, t, eq, sim.options.dealias)
            label = _measured_label(state, params)
            point = RampPoint(direction, sigma, frame.amplitude, frame.u_min, frame.u_max, t, label)
            self.points.append(point)
            if self.on_point is not None:
                self.on_point(point, frame)
        self.status, self.message = "finished", f"stress ramp of {len(self.points)} steps"


class SideBySide:
    """The same material as a flat film (a planar patch, kappa = 0) and on a sphere,
    relaxed at the same time from random states of the same noise, frame by frame.

    Args:
        flat, sphere: the GSH parameters of the two panels (same material and stress;
            ``flat`` with kappa = 0, ``sphere`` with the sphere's curvature).
        settings: simulated time, frames, accuracy and initial state of both (its
            geometry is set per panel).
        on_frame: called with the panel name (``"flat"`` or ``"sphere"``) and each
            :class:`Frame` (in that panel's thread).
        on_done: called with this object when both runs have ended.

    Attributes:
        runs: the two :class:`LiveRun` by panel name. status, message: as for
            :class:`LiveRun` (``"finished"`` only if both finished).
    """

    PANELS = ("flat", "sphere")

    def __init__(
        self,
        flat: GSHParameters,
        sphere: GSHParameters,
        settings: RunSettings = RunSettings(),  # noqa: B008 - frozen dataclass
        *,
        on_frame: Callable[[str, Frame], None] | None = None,
        on_done: Callable[[Any], None] | None = None,
    ):
        if flat.kappa or not sphere.kappa:
            raise ValueError("side by side needs a flat film (kappa = 0) and a sphere (kappa > 0)")
        self.settings = settings
        self.on_frame = on_frame
        self.on_done = on_done
        self._lock = threading.Lock()
        self._ended = 0
        geometry = {"flat": "planar", "sphere": "sphere"}
        self.runs = {
            name: LiveRun(
                params,
                dataclasses.replace(settings, geometry=geometry[name]),
                on_frame=self._forward(name),
                on_done=self._one_done,
            )
            for name, params in zip(self.PANELS, (flat, sphere), strict=True)
        }

    def _forward(self, name: str) -> Callable[[Frame], None]:
        def forward(frame: Frame) -> None:
            if self.on_frame is not None:
                self.on_frame(name, frame)

        return forward

    def _one_done(self, _run: LiveRun) -> None:
        with self._lock:
            self._ended += 1
            last = self._ended == len(self.runs)
        if last and self.on_done is not None:
            self.on_done(self)

    @property
    def description(self) -> str:
        """What the two panels simulate."""
        return "; ".join(f"{n}: {r.simulation.description}" for n, r in self.runs.items())

    @property
    def status(self) -> str:
        """``"finished"`` if both finished, else the first other status."""
        states = [r.status for r in self.runs.values()]
        return next((s for s in states if s != "finished"), "finished")

    @property
    def message(self) -> str:
        """How each run ended."""
        return "; ".join(f"{n} {r.status} {r.message}".strip() for n, r in self.runs.items())

    @property
    def running(self) -> bool:
        """Whether either run is going on."""
        return any(r.running for r in self.runs.values())

    def start(self) -> None:
        """Start both runs, each in a background thread."""
        for run in self.runs.values():
            run.start()

    def run(self) -> None:
        """Both runs one after the other in the calling thread (for scripts and tests)."""
        for run in self.runs.values():
            run.run()

    def stop(self) -> None:
        """Ask both runs to stop at their next frame."""
        for run in self.runs.values():
            run.stop()

    def join(self, timeout: float | None = None) -> bool:
        """Wait for both runs (``timeout`` for each); True if both have finished."""
        return all([r.join(timeout) for r in self.runs.values()])
