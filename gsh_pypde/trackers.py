r"""py-pde trackers for GSH runs: energy/amplitude time series and a steady-state stop.

Both trackers work with any py-pde solver. Trackers fire at their *interrupt* times
(py-pde ``interrupts``: a number = fixed interval of simulated time, or any py-pde
interrupt specification), not at every step.

The energy is :meth:`gsh_pypde.pde.GSHPDE.energy`. With ``method="auto"`` the tracker
reads the solver's info at the start of the run: under
:class:`~gsh_pypde.solvers.spectral.SpectralETDSolver` it uses the spectral energy with
the solver's dealiasing (the Lyapunov function of that discretisation), otherwise the
finite-difference energy (the Lyapunov function of ``GSHPDE``'s own rate). Evaluating
the "wrong" one is fine for resolved fields but is not guaranteed to be monotone.
"""

from __future__ import annotations

import csv
import math
from collections import deque
from typing import Any

import numpy as np
from pde.trackers.base import FinishedSimulation, InfoDict, TrackerBase

from .pde import GSHPDE

__all__ = ["EnergyTracker", "SteadyStateTracker", "COLUMNS"]

#: Columns recorded by :class:`EnergyTracker`.
COLUMNS = ("t", "energy", "amplitude", "u_min", "u_max", "rms")


class _EnergyMixin:
    """Choice of the discrete energy (shared by both trackers)."""

    pde: GSHPDE
    method: str
    dealias: Any

    def _choose_method(self, info: InfoDict) -> None:
        self._method, self._dealias = self.method, self.dealias
        if self.method == "auto":
            solver = (info or {}).get("solver", {}) or {}
            if solver.get("laplacian") == "spectral":
                self._method = "spectral"
                if self.dealias is None:
                    self._dealias = solver.get("dealias")
            else:
                self._method = "fd"

    def _energy(self, field: Any) -> float:
        return self.pde.energy(field, method=self._method, dealias=self._dealias)


def _check_method(method: str) -> str:
    if method not in ("auto", "fd", "spectral"):
        raise ValueError(
            f"method = {method!r} is not supported (allowed: 'auto', 'fd', 'spectral')"
        )
    return method


class EnergyTracker(_EnergyMixin, TrackerBase):
    """Record t, energy, amplitude (max - min), u_min, u_max and rms of a run.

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
        self._choose_method(info)
        return super().initialize(field, info)

    def handle(self, field: Any, t: float) -> None:
        u = field.data
        u_min, u_max = float(np.min(u)), float(np.max(u))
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
        interrupts: how often the energy is evaluated; default window/10.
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
        super().__init__(interrupts=window / 10.0 if interrupts is None else interrupts)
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
        self._choose_method(info)
        self.history.clear()
        self.steady = False
        self.t_steady = None
        return super().initialize(field, info)

    def handle(self, field: Any, t: float) -> None:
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
