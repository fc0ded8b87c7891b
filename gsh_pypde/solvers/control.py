r"""The step controller: error control, energy test, blow-up guard, and how runs stop.

Every constant of the controller is a field of :class:`StepController`, named and
explained once here; :class:`~gsh_pypde.solvers.spectral.SpectralETDSolver` uses one
instance for every basis and scheme.

Acceptance (adaptive steps): the embedded error estimate :math:`e` of the scheme is
measured as an RMS over the domain (Parseval) and a step is accepted when
:math:`\|e\|_{rms} \le \text{tolerance}\,(1 + \|u\|_{rms})` (mixed absolute/relative
tolerance, u in units of the film thickness). The GSH is a gradient flow, so an accepted
step must not raise the discrete energy (beyond round-off); the embedded estimate alone
misses instabilities of the explicit nonlinear part at large steps (measured: a
saturated pattern at Sigma_e = 4.6 diverged after ~3000 time units with steps of ~50,
while fixed dt = 0.1 stays bounded), so a rise rejects the step too.

Step size: after an accepted step a PI controller
:math:`h \leftarrow h\, s\, \epsilon_n^{-\alpha/k} \epsilon_{n-1}^{\beta/k}`
(:math:`k` = estimator order + 1) limited to ``[factor_min, factor_max]`` (no growth
right after a rejection; below an error ratio ``elementary_below`` the elementary
:math:`h\,s\,\epsilon_n^{-1/k}`); after an error rejection :math:`h \leftarrow h \max(f_{min},
s\,\epsilon^{-1/k})`; after an energy rise ``reject_energy`` h; after non-finite values or
a guard violation ``reject_nonfinite`` h. Proposals are rounded down to the grid
:math:`2^{j/8}` so that the cached ETD coefficient arrays are reused. Only below
``dt_min`` does the run stop (:class:`SimulationDivergedError`).

Blow-up guard (every step, fixed or adaptive): a state that is not finite, or whose
:math:`\max|u|` exceeds ``guard_factor`` times the amplitude scale
:math:`U_s = \max\big(u_* (1 + |1-A|^{1/2} + |B|),\ \max|u_0|\big)` (normal form
:math:`A, B, u_*` of the parameters, :math:`u_0` the state at the start of the call)
is rejected; with fixed steps the run stops with the last good state attached.

Stopping from outside: the solver's ``stop_check`` callable is polled after every
accepted step; when it returns a reason (a signal arrived, a wall-time limit passed) the
stepper stores the current state in the field and raises
:class:`SimulationInterrupted`, which carries that state and its time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..tools.validation import check_positive, check_range

__all__ = [
    "BlowUpGuard",
    "SimulationDivergedError",
    "SimulationInterrupted",
    "SimulationStopped",
    "StepController",
    "amplitude_scale",
]


class SimulationStopped(RuntimeError):
    """A run stopped before its end time; carries the last good state.

    Attributes:
        t: time of the last good state.
        state: last good state (a :class:`~pde.fields.ScalarField` copy).
        reason: short description of why the run stopped.
    """

    def __init__(self, message: str, *, t: float, state: Any, reason: str):
        super().__init__(message)
        self.t = t
        self.state = state
        self.reason = reason


class SimulationDivergedError(SimulationStopped):
    """A run blew up (non-finite values, runaway amplitude, steps below ``dt_min``)."""


class SimulationInterrupted(SimulationStopped):
    """A run was stopped from outside (signal, wall-time limit) at a good state."""


def amplitude_scale(params: Any) -> float:
    r"""Amplitude scale :math:`u_* (1 + |1-A|^{1/2} + |B|)` of the normal form.

    Stationary stripes have :math:`\max|u| \approx 1.15\,u_*\sqrt{1-A}`, hexagons up to
    about :math:`0.4 B u_* + 1.6\,u_*\sqrt{1-A}`; this scale bounds both up to O(1).
    """
    nf = params.normal_form
    return nf.u_star * (1.0 + math.sqrt(abs(1.0 - nf.A)) + abs(nf.B))


@dataclass(frozen=True)
class StepController:
    """Adaptive step-size control (module docstring); all constants in one place."""

    tolerance: float = 1e-4
    error_order: int = 2
    dt_min: float = 1e-8
    dt_max: float = 1e4
    #: safety factor of every proposal
    safety: float = 0.9
    #: smallest and largest change of the step between two accepted steps
    factor_min: float = 0.2
    factor_max: float = 5.0
    #: PI exponents (divided by estimator order + 1)
    pi_alpha: float = 0.7
    pi_beta: float = 0.4
    #: error ratios below this grow the step by the elementary controller
    #: (:math:`s\,\epsilon^{-1/k}`, no PI damping): far below the tolerance the damping
    #: only slows the growth (0: the PI controller throughout)
    elementary_below: float = 0.0
    #: step factor after non-finite values or a guard violation
    reject_nonfinite: float = 0.25
    #: step factor after an energy rise
    reject_energy: float = 0.5
    #: step sizes are rounded down to 2**(j / steps_per_octave)
    steps_per_octave: int = 8
    #: relative round-off slack of the energy test (energy sums of ~1e5 terms)
    energy_slack: float = 1e-11
    #: smallest error ratio used in the PI formula (avoids infinite growth factors)
    error_floor: float = 1e-10

    def __post_init__(self) -> None:
        check_range("tolerance", self.tolerance, lo=0.0, hi=1.0)
        check_positive("dt_min", self.dt_min)
        check_positive("dt_max", self.dt_max)
        if self.dt_max <= self.dt_min:
            raise ValueError(f"dt_max = {self.dt_max!r} must exceed dt_min = {self.dt_min!r}")

    @property
    def exponent(self) -> float:
        """k = estimator order + 1."""
        return self.error_order + 1.0

    def quantize(self, dt: float) -> float:
        """Clip to [dt_min, dt_max] and round down to the grid 2**(j/8)."""
        x = min(max(dt, self.dt_min), self.dt_max)
        n = self.steps_per_octave
        return 2.0 ** (math.floor(math.log2(x) * n + 1e-9) / n)

    def error_ratio(self, err_norm: float, state_norm: float) -> float:
        """Error in units of the tolerance (accept when <= 1)."""
        return err_norm / (self.tolerance * (1.0 + state_norm))

    def energy_rose(self, e_new: float, e_old: float) -> bool:
        """Whether the energy rose beyond round-off (or became non-finite)."""
        return not e_new <= e_old + self.energy_slack * (abs(e_old) + 1.0)

    def after_accept(self, h: float, err: float, err_prev: float, rejected_last: bool) -> float:
        """Next step after an accepted step of size h with error ratio err."""
        k = self.exponent
        e = max(err, self.error_floor)
        if e < self.elementary_below:
            fac = self.safety * e ** (-1.0 / k)
        else:
            fac = self.safety * e ** (-self.pi_alpha / k) * err_prev ** (self.pi_beta / k)
        fac = min(1.0 if rejected_last else self.factor_max, max(self.factor_min, fac))
        return h * fac

    def after_reject(self, h: float, err: float | None = None, *, kind: str = "error") -> float:
        """Next trial step after a rejection ("error", "energy" or "nonfinite")."""
        if kind == "nonfinite":
            return h * self.reject_nonfinite
        if kind == "energy":
            return h * self.reject_energy
        e = max(err if err is not None else math.inf, self.error_floor)
        return h * max(self.factor_min, self.safety * e ** (-1.0 / self.exponent))


class BlowUpGuard:
    """Non-finite and runaway-amplitude checks (module docstring).

    Args:
        basis: the spectral basis (for the amplitude bound and the synthesis).
        factor: bound in units of the amplitude scale (> 1).
        scale: the amplitude scale :math:`U_s` of the parameters.
    """

    def __init__(self, basis: Any, factor: float, scale: float):
        self.basis = basis
        self.factor = float(factor)
        self.scale = float(scale)

    def bound_for(self, data: np.ndarray) -> float:
        """Bound for a run starting from ``data``."""
        return self.factor * max(self.scale, float(np.max(np.abs(data))))

    def check(self, c_new: np.ndarray, bound: float) -> str | None:
        """Why ``c_new`` is not acceptable, or None."""
        # one pass in the common case: the bound of a non-finite state is NaN or inf
        # (the basis protocol), so only a failed comparison looks further
        if not self.basis.max_abs_bound(c_new) <= bound:
            if not np.all(np.isfinite(c_new)):
                return "the state became non-finite (NaN or inf)"
            umax = float(np.max(np.abs(self.basis.backward(c_new))))
            if not umax <= bound:  # NaN too: finite coefficients whose synthesis overflows
                return (
                    f"max|u| = {umax:.3g} exceeds the guard bound {bound:.3g} "
                    f"(guard_factor {self.factor:g} x amplitude scale)"
                )
        return None
