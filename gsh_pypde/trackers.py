r"""py-pde trackers for GSH runs: energy and amplitude, a steady-state stop, morphology.

All three work with any py-pde solver and on every grid the model runs on (planar
patch, sphere, torus). Trackers fire at their *interrupt* times (py-pde ``interrupts``:
a number = fixed interval of simulated time, or any py-pde interrupt specification),
not at every step.

The energy is :meth:`gsh_pypde.pde.GSHPDE.energy`. With ``method="auto"`` the tracker
reads the solver's info at the start of the run: under
:class:`~gsh_pypde.solvers.spectral.SpectralETDSolver` it uses the spectral energy with
the solver's dealiasing (the Lyapunov function of that discretisation), otherwise the
finite-difference energy (the Lyapunov function of ``GSHPDE``'s own rate on
constant-curvature grids). Evaluating the "wrong" one is fine for resolved fields but
is not guaranteed to be monotone.
"""

from __future__ import annotations

import csv
import math
from collections import deque
from typing import Any

import numpy as np
from pde.trackers.base import FinishedSimulation, InfoDict, TrackerBase
from pde.trackers.interrupts import InterruptsBase

from .morphology import analyze
from .pde import GSHPDE

__all__ = [
    "COLUMNS",
    "AnchoredInterrupts",
    "EnergyTracker",
    "MorphologyTracker",
    "SteadyStateTracker",
    "on_schedule",
]


class AnchoredInterrupts(InterruptsBase):
    """Interrupts at the multiples ``k * dt`` of the time step, whatever the start time.

    A run resumed at time t* fires at the same times as the uninterrupted run (py-pde's
    :class:`~pde.trackers.interrupts.ConstantInterrupts` count from the start time), so
    the solver's segments, and with them its steps, are the same. ``include_start``:
    fire at the start time too when it is a multiple of dt. ``recorded_until``: a resumed
    series whose last row is at this time; the first interrupt is the next time after it
    (at once when the run had passed that time before it stopped).

    py-pde calls a tracker up to half a solver step before its interrupt time when it
    stops for another tracker nearby, and, where steps may pass tracker times
    (``evolve(exact_times=False)``), up to one step after it. The solver still stops at
    the interrupt times themselves (:meth:`next` depends on ``t`` alone, so a resumed run
    stops where the uninterrupted one does). The trackers of this package record once
    per interrupt time, at the first call at or after it (:meth:`due`,
    :func:`on_schedule`), so an early call adds no row and a late one is not lost.
    """

    def __init__(
        self, dt: float, *, include_start: bool = True, recorded_until: float | None = None
    ):
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r} is out of range (allowed: dt > 0)")
        self.dt = float(dt)
        self.include_start = include_start
        # a resumed series: the time of its last row (the times up to it are recorded)
        self.recorded_until = recorded_until
        self._done = -math.inf  # index k of the last interrupt time k dt recorded
        self._t_done = math.nan  # the time of the call that recorded it

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}(dt={self.dt:g})"

    def _index(self, t: float) -> int:
        """The index k of the last interrupt time k dt at or before t (to round-off)."""
        return math.floor(t / self.dt + 1e-9)

    def initialize(self, t: float) -> float:
        if self.recorded_until is not None:
            # resumed: the next time not yet recorded, at once if the run passed it
            # before it stopped (a stop can come between a step and its trackers)
            self._done, self._t_done = self._index(self.recorded_until), math.nan
            return max((self._done + 1) * self.dt, t)
        k = math.ceil(t / self.dt - 1e-9)
        t_next = k * self.dt
        if not (self.include_start or t_next > t):
            k += 1
        self._done, self._t_done = k - 1, math.nan
        return k * self.dt

    def next(self, t: float) -> float:
        return (self._index(t) + 1) * self.dt

    def due(self, t: float) -> bool:
        """Whether a call at ``t`` should record: True at the first call at or after an
        interrupt time not yet recorded (and again for that same ``t``, so that a
        subclass' handler and its parent's agree), False before it and for further calls
        until the next one. :meth:`initialize` resets it."""
        k = self._index(t)
        if k <= self._done:
            return t == self._t_done
        self._done, self._t_done = k, t
        return True


def on_schedule(tracker: TrackerBase, t: float) -> bool:
    """Whether ``tracker`` is called at one of its interrupt times (always True unless
    its interrupts are :class:`AnchoredInterrupts` and py-pde calls it early)."""
    due = getattr(tracker.interrupt, "due", None)
    return True if due is None else bool(due(t))


#: Columns recorded by :class:`EnergyTracker`.
COLUMNS = ("t", "energy", "amplitude", "u_min", "u_max", "rms")


class _EnergyMixin:
    """Choice of the discrete energy (shared by both trackers)."""

    pde: GSHPDE
    method: str
    dealias: Any

    def _choose_method(self, field: Any, info: InfoDict) -> None:
        self._method = self.method
        # the solver's info dict: its dealiasing is known once the stepper is built,
        # which py-pde's Controller does after initialising the trackers
        self._solver_info = (info or {}).get("solver", {}) or {}
        if self.method == "auto":
            # the solver's own discretisation (spectral or finite elements): its energy
            spectral = str(self._solver_info.get("laplacian", "")).startswith(
                ("basis", "spectral", "sparse")
            )
            curved = hasattr(field.grid, "gradient_terms_adjoint")
            self._method = "spectral" if spectral or curved else "fd"

    def _energy(self, field: Any) -> float:
        dealias = self.dealias
        if dealias is None and self._method == "spectral":
            dealias = self._solver_info.get("dealias")
        return self.pde.energy(field, method=self._method, dealias=dealias)


def _check_method(method: str) -> str:
    if method not in ("auto", "fd", "spectral"):
        raise ValueError(
            f"method = {method!r} is not supported (allowed: 'auto', 'fd', 'spectral')"
        )
    return method


class EnergyTracker(_EnergyMixin, TrackerBase):
    """Record t, energy, amplitude (max - min), u_min, u_max and rms of a run.

    The extremes of the series are those of the grid samples, which read U low by
    0.9 % for stripes at 8 points per wavelength (second order in the spacing). The
    band-limited extremes (:func:`~gsh_pypde.grids.field_extrema`), which a run's summary,
    sweeps, scans, the morphology and the continuation report, cost 40-110 ms per
    evaluation on the default sphere grid of R/h = 40 (lmax 71, measured): at every row
    of a series they took 6.4 s of a 7.9 s demo run, five times the time steps.

    Args:
        pde: the equation whose energy is evaluated.
        interrupts: py-pde interrupt specification (default: every 10 time units).
        method: ``"auto"`` (default), ``"fd"`` or ``"spectral"`` (see module docstring).
        dealias: dealiasing of the spectral energy (None = the solver's).

    Attributes:
        data: list of dicts with the keys :data:`COLUMNS`, one per interrupt.
    """

    name = "gsh_energy"

    def __init__(
        self,
        pde: GSHPDE,
        interrupts: Any = 10.0,
        *,
        method: str = "auto",
        dealias: Any = None,
    ):
        if not isinstance(pde, GSHPDE):
            raise ValueError(f"pde must be a GSHPDE, got {type(pde).__name__}")
        super().__init__(interrupts=interrupts)
        self.pde = pde
        self.method = _check_method(method)
        self.dealias = dealias
        self.data: list[dict[str, float]] = []

    def initialize(self, field: Any, info: InfoDict = None) -> float:
        self._choose_method(field, info)
        return super().initialize(field, info)

    def handle(self, field: Any, t: float) -> None:
        if on_schedule(self, t):
            self.record(field, t)

    def record(self, field: Any, t: float) -> None:
        """Append the row of ``field`` at ``t`` (off the schedule too: a run's last state)."""
        u = field.data
        u_min, u_max = float(np.min(u)), float(np.max(u))  # the samples (class docstring)
        rms = math.sqrt(float(field.grid.integrate(u * u)) / field.grid.volume)
        self.data.append(
            {
                "t": float(t),
                "energy": self._energy(field),
                "amplitude": u_max - u_min,
                "u_min": u_min,
                "u_max": u_max,
                "rms": rms,
            }
        )

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The time series as a dict of 1d arrays (keys :data:`COLUMNS`)."""
        return {k: np.array([row[k] for row in self.data], dtype=float) for k in COLUMNS}

    def to_csv(self, path: Any) -> None:
        """Write the time series as CSV with a header line."""
        with open(path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(COLUMNS))
            writer.writeheader()
            writer.writerows(self.data)


class SteadyStateTracker(_EnergyMixin, TrackerBase):
    r"""Stop a run when the energy has stopped changing.

    The paper's criterion is a relative energy change below :math:`10^{-5}` for more
    than 10,000 explicit Euler steps. Step counts depend on the solver, so here the
    window is simulated time: the run stops at time t when, for all recorded times s
    in :math:`[t - \text{window}, t]`,
    :math:`|F(s) - F(t)| \le \text{rtol}\,|F(t)| + \text{atol}`, and the records span
    the whole window.

    Args:
        pde: the equation.
        window: length of simulated time over which the energy must be steady;
            default (None) ten linear relaxation times :math:`10/a_c = 40\gamma_2/\gamma_0^2`
            (:math:`\approx 530` for :math:`\eta = 0.328`), > 0.
        rtol: relative threshold, default :math:`10^{-5}` (the paper's), > 0.
        atol: absolute threshold, default 0, >= 0 (set it when the steady state is the
            flat film, whose energy tends to 0).
        interrupts: how often the energy is evaluated; default every window/10 (at the
            multiples of window/10, so a resumed run checks at the same times).
        method, dealias: energy discretisation, see :class:`EnergyTracker`.

    Attributes:
        steady: whether the criterion was met. ``t_steady``: time when it was.
    """

    name = "gsh_steady_state"

    def __init__(
        self,
        pde: GSHPDE,
        *,
        window: float | None = None,
        rtol: float = 1e-5,
        atol: float = 0.0,
        interrupts: Any = None,
        method: str = "auto",
        dealias: Any = None,
    ):
        if not isinstance(pde, GSHPDE):
            raise ValueError(f"pde must be a GSHPDE, got {type(pde).__name__}")
        if window is None:
            window = 10.0 / pde.params.a_c
        window = float(window)
        if not (math.isfinite(window) and window > 0):
            raise ValueError(f"window = {window!r} is out of range (allowed: window > 0)")
        if not (math.isfinite(rtol) and rtol > 0):
            raise ValueError(f"rtol = {rtol!r} is out of range (allowed: rtol > 0)")
        if not (math.isfinite(atol) and atol >= 0):
            raise ValueError(f"atol = {atol!r} is out of range (allowed: atol >= 0)")
        if interrupts is None:
            interrupts = AnchoredInterrupts(window / 10.0)
        super().__init__(interrupts=interrupts)
        self.pde = pde
        self.window = window
        self.rtol = float(rtol)
        self.atol = float(atol)
        self.method = _check_method(method)
        self.dealias = dealias
        self.history: deque[tuple[float, float]] = deque()
        self.steady = False
        self.t_steady: float | None = None

    def initialize(self, field: Any, info: InfoDict = None) -> float:
        self._choose_method(field, info)
        self.history.clear()
        self.steady = False
        self.t_steady = None
        return super().initialize(field, info)

    def handle(self, field: Any, t: float) -> None:
        if not on_schedule(self, t):
            return
        energy = self._energy(field)
        hist = self.history
        hist.append((float(t), energy))
        t_lo = t - self.window * (1 - 1e-9)
        # keep the newest record at or before the window start, drop older ones
        while len(hist) >= 2 and hist[1][0] <= t_lo:
            hist.popleft()
        if hist[0][0] > t_lo:
            return  # records do not span the window yet
        change = max(abs(e - energy) for _, e in hist)
        if change <= self.rtol * abs(energy) + self.atol:
            self.steady = True
            self.t_steady = float(t)
            rel = change / abs(energy) if energy != 0 else math.inf
            raise FinishedSimulation(
                f"steady state: relative energy change {rel:.2g} <= rtol {self.rtol:g} "
                f"over a window of {self.window:g}"
            )


class MorphologyTracker(TrackerBase):
    """Record the morphology of a run at its interrupts (any grid :func:`analyze` takes).

    ``history`` collects ``{"t": ..., **result.to_dict()}`` without the per-dimple lists;
    ``labels`` is the label sequence. Use it to watch hexagons nucleate or labyrinths
    form during a run, e.g.
    ``Controller(solver, t_range, tracker=[MorphologyTracker(params.wavelength)])``.

    Args:
        wavelength: expected wavelength (e.g. ``params.wavelength``); None: measured
            (required on a torus).
        interrupts: py-pde interrupt specification (default every 100 time units).
        flat_threshold: see :func:`~gsh_pypde.morphology.analyze`.
    """

    name = "gsh_morphology"

    def __init__(self, wavelength=None, interrupts=100.0, *, flat_threshold=None):
        super().__init__(interrupts=interrupts)
        self.wavelength = wavelength
        self.flat_threshold = flat_threshold
        self.history: list[dict] = []

    @property
    def labels(self) -> list[str]:
        """The morphology labels in time order."""
        return [h["label"] for h in self.history]

    def handle(self, field, t: float) -> None:
        if not on_schedule(self, t):
            return
        res = analyze(field, wavelength=self.wavelength, flat_threshold=self.flat_threshold)
        d = res.to_dict()
        for key in ("dimple_positions", "dimple_depths", "coordination"):
            d.pop(key, None)
        self.history.append({"t": float(t), **d})
