r"""The exponential pseudo-spectral solver for :class:`~gsh_pypde.pde.GSHPDE` on any basis.

One py-pde solver for every surface: it takes the grid's discretisation
(:func:`~gsh_pypde.grids.bases.basis_for_grid`: Fourier modes on a planar patch,
spherical harmonics on the sphere, the per-mode eigenbasis on a surface of revolution),
asks the model for the linear rates and the nonlinear term in that basis, and advances
the coefficients with an ETD scheme (:mod:`gsh_pypde.solvers.etd`) under the step
controller and blow-up guard of :mod:`gsh_pypde.solvers.control`. Structured as py-pde
structures its adaptive solvers: :meth:`SpectralETDSolver._make_single_step_error_estimate`
does one step with its error estimate, :class:`~gsh_pypde.solvers.control.StepController`
adjusts the step, and the inner loops only combine them.

Costs and accuracy knobs, measured (``benchmarks/planar.py``, 128^2 patch, dx = 0.5,
eta 0.328, kappa 0.025, Sigma_e 1, t = 1000, relative L2 error against ETDRK4 at
tolerance 1e-9 with 2x dealiasing; one thread):

* ``scheme``: at tolerance 1e-4 (dealias none) ETDRK4 took 55 steps, 0.18 s, error
  6.7e-4; ETDRK2 229 steps, 0.27 s, error 2.6e-3 (ETDRK2 at 1e-5: 0.93 s, 1.5e-4).
  ETDRK4 is the default (:data:`~gsh_pypde.solvers.etd.DEFAULT_SCHEME`).
* ``tolerance``: the error follows it roughly linearly (ETDRK4, dealias 3/2: 1e-4 ->
  6.4e-4, 1e-6 -> 1.9e-6).
* ``dealias``: ``"auto"`` (default) is the most accurate option the basis has (``"2"``,
  alias-free for the cubic nonlinearity, on planar patches and the sphere; ``"none"``
  on surfaces of revolution). ``"none"`` evaluates products on the simulation grid: its
  aliasing error was 3e-5 to 6e-5 at 18 points per wavelength and 3e-4 at 9 points per
  wavelength on the planar patch, below the time-stepping error at the default
  tolerance, at a third to a quarter of the cost per step. Where the discrete energy
  is an exact Lyapunov function for each choice is stated in :mod:`gsh_pypde.pde`.
* py-pde's explicit solvers on the same scene (finite differences, see the benchmark):
  6-36 s of stepping plus 3-11 s of numba compilation, error 7e-2 (dominated by the
  O(dx^2) stencil error).
* Trackers: py-pde's controller fires trackers up to dt/2 before their interrupt time;
  with large adaptive steps give trackers commensurate intervals.

The solver overrides py-pde's backend selection (which would compile the
finite-difference rate); the only compiled code on this path are the small kernels of
the fused grid arithmetic (:mod:`gsh_pypde._pointwise`), of the stage combinations
(:mod:`gsh_pypde.solvers._combine`) and the mesh's fused face loop
(:mod:`gsh_pypde.grids.mesh_kernels`), cached on disk after their first compilation.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pde.backends import get_backend
from pde.fields import ScalarField
from pde.solvers.base import SolverBase
from pde.tools.math import OnlineStatistics

from ..grids.bases import SpectralBasis, basis_for_grid, parse_dealias
from ..pde import GSHPDE
from ..tools.validation import check_choice, check_int, check_positive, check_range
from . import imex  # noqa: F401  (registers the IMEX schemes)
from .control import (
    BlowUpGuard,
    SimulationDivergedError,
    SimulationInterrupted,
    StepController,
    amplitude_scale,
)
from .etd import DEFAULT_SCHEME, SCHEMES, ETDScheme

#: The default scheme on bases with a sparse linear part (meshes).
SPARSE_DEFAULT_SCHEME = "imex-ars222"

#: Step-size grid of sparse schemes (2**(j/3)): each new step size costs a sparse
#: factorisation. Measured on a capsule (r 20, L 60, 6,600 vertices, t = 2000 from
#: noise, tolerance 1e-4, four factorisations kept): 8 sizes per octave took 910 steps
#: and 251 factorisations (38 s), 4 per octave 892 and 81 (19 s), 3 per octave 858 and
#: 28 (12.5 s), 2 per octave 1567 and 48 (21 s).
SPARSE_STEPS_PER_OCTAVE = 3

#: Step growth of sparse schemes far below the tolerance: the elementary controller
#: for error ratios below 0.1 (:attr:`StepController.elementary_below`). From a random
#: start the error ratio of the IMEX scheme stays near 0.03 while the step grows (the
#: decaying short-wavelength start dominates it); there the PI controller grows the step
#: by one size (2**(1/3)) per step, each a new factorisation, the elementary one by
#: three or four. Near the tolerance the PI controller is kept (the elementary one
#: throughout doubled the error at a given tolerance, measured). Icospheres, tolerance
#: 1e-4, from noise: 10,242 vertices to t = 200, 30 steps and 27 factorisations (7.3 s
#: CPU) against 17 and 13 (3.8 s); 642 vertices to t = 400, 1753 steps and 40
#: factorisations (2.2 s) against 1289 and 47 (1.8 s), energy -739.4 and -739.0.
SPARSE_GROWTH = {"elementary_below": 0.1}

__all__ = ["DEFAULT_DEALIAS", "DEFAULT_TOLERANCE", "SpectralETDSolver"]

_logger = logging.getLogger(__name__)

#: Default local error tolerance of adaptive steps.
DEFAULT_TOLERANCE = 1e-4
#: Default dealiasing: the most accurate option of the grid's basis.
DEFAULT_DEALIAS = "auto"


@dataclass
class _Setup:
    """What a stepper needs, built once per :meth:`SpectralETDSolver.make_stepper`."""

    grid: Any
    basis: SpectralBasis
    scheme: ETDScheme
    guard: BlowUpGuard
    energy: Callable[[np.ndarray], float] | None
    noise_amp: np.ndarray | None
    #: ``c -> (N(c), F_h(c))`` from one set of transforms, when the model provides it
    #: and the scheme takes ``n0`` (the adaptive loop then reuses N at accepted states)
    with_energy: Callable[[np.ndarray], tuple[np.ndarray, float]] | None = None


class SpectralETDSolver(SolverBase):
    r"""Stiff-stable ETD pseudo-spectral solver for :class:`~gsh_pypde.pde.GSHPDE`.

    Registered with py-pde as ``"spectral_etd"``: use
    ``eq.solve(state, t_range=..., solver="spectral_etd", tolerance=1e-5)``, or
    :class:`pde.Controller` with an instance. Works on every grid with a registered
    spectral basis. See the module docstrings of this module and of
    :mod:`~gsh_pypde.solvers.control`.

    Args:
        pde: the equation.
        scheme: a name in :data:`~gsh_pypde.solvers.etd.SCHEMES`; None (default):
            ``"etdrk4"`` on bases with a diagonal linear part, ``"imex-ars222"`` on bases
            with a sparse one (meshes).
        adaptive: error-controlled steps; None (default) = adaptive unless ``solve`` is
            given a ``dt``. With ``adaptive=True`` a given ``dt`` is the initial step.
        tolerance: local error tolerance per step (RMS, mixed abs/rel), 0 < tolerance < 1.
        dealias: ``"auto"`` (default: the basis' most accurate), ``"none"``, ``"3/2"``
            (quadratic products exact) or ``"2"`` (cubic products exact).
        dt_min: smallest adaptive step before giving up (> 0).
        dt_max: largest adaptive step (> dt_min).
        guard_factor: blow-up bound in units of the amplitude scale (> 1).
        energy_check: adaptive steps only: reject a step that raises the discrete free
            energy. With the ETD schemes on constant-curvature bases the energy comes
            from the transforms of the new state's nonlinear term, which is the next
            step's first stage, so the test costs no extra transforms; otherwise one
            energy evaluation per step (about half an evaluation of the nonlinear term).
        backend: accepted for py-pde compatibility; only ``"auto"`` or ``"numpy"``.
        threads: threads of the transforms (FFTs, spherical harmonic transforms), >= 1
            (default 1). Set on the grid's basis, which equal grids share.
        final_time, exact_times: the attributes of these names.

    Attributes:
        stop_check: None, or a callable ``stop_check(t)`` polled after every step; when
            it returns a reason (a string) the stepper stops with
            :class:`~gsh_pypde.solvers.control.SimulationInterrupted`.
        step_hook: None, or a callable ``step_hook(t, state)`` called after every
            accepted step with the time and a function returning the state (a new
            field, built only when called), e.g. to write wall-clock checkpoints.
        final_time: the end of the whole run, or None (unknown); :meth:`GSHPDE.solve
            <gsh_pypde.pde.GSHPDE.solve>` passes it. Adaptive steps land exactly on it.
        exact_times: whether the segments the controller asks for (up to each
            tracker's time) end exactly there: True shortens a step to land on every
            tracker time (py-pde's way); False lets steps pass them by less than one
            step (each tracker sees the state at the time reached, which py-pde's
            controller accepts within half a step, and a tracker whose interval is
            shorter than a step is called once per step); None (default): True on
            bases with a diagonal linear part, where a shortened step costs little,
            False on sparse ones (meshes), where each new step size costs a sparse
            factorisation. Measured on an icosphere of 10,242 vertices to t = 20 with
            py-pde's default trackers (they fire every second of wall time, and their
            times crowd where steps are slow): with exact times 52 steps and 51
            factorisations against 20 and 18 without trackers; with exact times again
            after the faster step growth of sparse schemes, t = 0.1 to 1 after 60 s (31
            to 53 steps, each a factorisation), against the whole run in 11 steps and 8
            factorisations (2.6 s CPU, 2.2 s without trackers) with the default
            ``exact_times`` (``benchmarks/mesh_speed.py``).
            Without a ``final_time`` every segment ends exactly.
    """

    name = "spectral_etd"
    dt_default = 0.1
    #: :meth:`GSHPDE.solve <gsh_pypde.pde.GSHPDE.solve>` passes the run's end
    takes_final_time = True

    def __init__(
        self,
        pde: GSHPDE,
        *,
        scheme: str | None = None,
        adaptive: bool | None = None,
        tolerance: float = DEFAULT_TOLERANCE,
        dealias: Any = DEFAULT_DEALIAS,
        dt_min: float = 1e-8,
        dt_max: float = 1e4,
        guard_factor: float = 20.0,
        energy_check: bool = True,
        backend: str = "auto",
        threads: int = 1,
        final_time: float | None = None,
        exact_times: bool | None = None,
    ):
        if not isinstance(pde, GSHPDE):
            raise ValueError(f"pde must be a GSHPDE, got {type(pde).__name__}")
        if backend not in ("auto", "numpy"):
            raise ValueError(
                f"backend = {backend!r} is not supported (allowed: 'auto', 'numpy'); the "
                "spectral solver runs on numpy/scipy transforms"
            )
        super().__init__(pde, backend="numpy")
        self.scheme = None if scheme is None else check_choice("scheme", scheme, list(SCHEMES))
        self.adaptive = adaptive
        tol = check_range("tolerance", tolerance, lo=0.0, hi=1.0)
        self.controller = StepController(
            tolerance=tol,
            error_order=SCHEMES[self.scheme or DEFAULT_SCHEME].error_order,
            dt_min=check_positive("dt_min", dt_min),
            dt_max=check_positive("dt_max", dt_max),
        )
        self.tolerance = tol
        self.dealias = dealias if dealias == "auto" else parse_dealias(dealias)
        self.guard_factor = check_range("guard_factor", guard_factor, lo=1.0)
        self.energy_check = bool(energy_check)
        self.threads = check_int("threads", threads, minimum=1)
        self.stop_check: Callable[[float], str | None] | None = None
        self.step_hook: Callable[[float, Callable[[], ScalarField]], None] | None = None
        self.final_time: float | None = None if final_time is None else float(final_time)
        self.exact_times: bool | None = None if exact_times is None else bool(exact_times)
        self._err_prev = 1.0
        self._restored: dict[str, float] | None = None
        # "basis": the Laplacian of the grid's discretisation (named once it is built)
        self.info.update(scheme=self.scheme or "auto", laplacian="basis", tolerance=tol)
        if self.dealias != "auto":
            self.info["dealias"] = self.dealias

    # ------------------------------------------------------------------ building
    def _setup(self, state: ScalarField, adaptive: bool) -> _Setup:
        self.pde.check_state(state)
        grid = state.grid
        basis = basis_for_grid(grid)
        dealias = basis.best_dealias() if self.dealias == "auto" else self.dealias
        dealias = basis.check_dealias(dealias)
        self.info["dealias"] = dealias
        basis.set_threads(self.threads)
        nonlinear = self.pde.make_nonlinear(basis, dealias)
        counted = self._counted(nonlinear)
        scheme = self._make_scheme(basis, counted)
        u_scale = amplitude_scale(self.pde.params)
        guard = BlowUpGuard(basis, self.guard_factor, u_scale)
        energy = with_energy = None
        if adaptive and self.energy_check:
            fused = getattr(nonlinear, "with_energy", None)
            if fused is not None and scheme.reuses_first_stage:
                with_energy = self._counted(fused)
            energy = self.pde.make_energy(basis, dealias)
        noise_amp = None
        if self.pde.is_sde:
            noise_amp = np.sqrt(float(self.pde.noise) / grid.cell_volumes)
        fine = basis.dealiased(dealias)
        self.info.update(
            basis=repr(basis),
            laplacian="spectral (diagonal in the basis)"
            if basis.eigenvalues is not None
            else "sparse matrix (P1 finite elements, stiffness over lumped mass)",
            fine_shape=getattr(fine, "shape", None),
            fine_basis=repr(fine),
            amplitude_scale=u_scale,
            threads=self.threads,
            transforms=(
                f"{basis.library} on the state grid {'x'.join(map(str, basis.shape))}, "
                f"{fine.library} on the product grid {'x'.join(map(str, fine.shape))}, "
                f"{self.threads} thread{'s' if self.threads > 1 else ''}"
            ),
        )
        return _Setup(grid, basis, scheme, guard, energy, noise_amp, with_energy)

    def _counted(self, func: Callable) -> Callable:
        """``func`` counting its calls in ``info["rhs_evaluations"]``."""
        info = self.info

        def counted(c: np.ndarray) -> Any:
            info["rhs_evaluations"] += 1
            return func(c)

        return counted

    def _make_scheme(self, basis: SpectralBasis, nonlinear: Callable) -> ETDScheme:
        """The scheme for the basis' kind of linear part, and the controller for it."""
        sparse = basis.eigenvalues is None
        name = self.scheme or (SPARSE_DEFAULT_SCHEME if sparse else DEFAULT_SCHEME)
        cls = SCHEMES[name]
        if (getattr(cls, "linear_part", "diagonal") == "sparse") != sparse:
            kind = "a sparse (mesh)" if sparse else "a diagonal (spectral)"
            raise ValueError(
                f"scheme = {name!r} does not fit {type(basis).__name__}, whose linear part is "
                f"{kind} one (use {SPARSE_DEFAULT_SCHEME if sparse else DEFAULT_SCHEME!r})"
            )
        lin = self.pde.linear_rates(basis)
        if sparse:
            sigma_max = self.pde.max_growth_rate(basis)  # max of the dispersion
            scheme = cls(lin, nonlinear, mass=basis.mass, sigma_max=sigma_max, threads=self.threads)
            self.info["max_growth_rate"] = sigma_max
        else:
            scheme = cls(lin, nonlinear)
            self.info["max_growth_rate"] = float(np.max(lin))
        dt_max = min(self.controller.dt_max, getattr(scheme, "dt_limit", math.inf))
        octave = SPARSE_STEPS_PER_OCTAVE if sparse else StepController.steps_per_octave
        self.controller = dataclasses.replace(
            self.controller,
            error_order=cls.error_order,
            dt_max=dt_max,
            steps_per_octave=octave,
            **(SPARSE_GROWTH if sparse else {}),
        )
        self.info["scheme"] = name
        self.scheme_object = scheme
        return scheme

    def _diverged(
        self, s: _Setup, reason: str, t: float, c_good: np.ndarray, h: float, adaptive: bool
    ):
        good = ScalarField(s.grid, s.basis.backward(c_good), label="last good state")
        ctrl = self.controller
        knob = (
            f"a smaller tolerance (now {ctrl.tolerance:g}) or a smaller dt_min "
            f"(now {ctrl.dt_min:g})"
            if adaptive
            else f"a smaller fixed dt (now {h:g}) or adaptive steps (no dt, tolerance=...)"
        )
        msg = (
            f"GSH simulation diverged after t = {t:g}: {reason}. The last good state "
            f"(t = {t:g}) is attached as `err.state` (time `err.t`). Try {knob}, or more "
            f"resolution (grid {tuple(s.grid.shape)}, wavelength "
            f"{self.pde.params.wavelength:.3g})"
        )
        if self.info["dealias"] != s.basis.best_dealias():
            msg += (
                f"; a higher dealias (now {self.info['dealias']!r}, allowed "
                f"{', '.join(s.basis.supported_dealias)}) helps when aliasing drives the blow-up"
            )
        msg += "."
        return SimulationDivergedError(msg, t=t, state=good, reason=reason)

    @property
    def controller_state(self) -> dict[str, float]:
        """What the adaptive controller carries from step to step (the next step and the
        previous error ratio); :meth:`restore` it to continue a run with the same steps."""
        return {"dt": float(self.info.get("dt", self.dt_default)), "error_ratio": self._err_prev}

    def restore(self, controller_state: dict[str, float]) -> None:
        """Start the next :meth:`make_stepper` from a saved :attr:`controller_state`."""
        self._restored = {k: float(controller_state[k]) for k in ("dt", "error_ratio")}

    def _interrupt(self, s: _Setup, state: ScalarField, c: np.ndarray, t: float) -> None:
        """Raise SimulationInterrupted if the stop check asks for it (state stored)."""
        if self.step_hook is not None:
            self.step_hook(t, lambda: ScalarField(s.grid, s.basis.backward(c), label=state.label))
        if self.stop_check is None:
            return
        why = self.stop_check(t)
        if why:
            state.data[...] = s.basis.backward(c)
            raise SimulationInterrupted(
                f"simulation stopped at t = {t:g}: {why}", t=t, state=state.copy(), reason=why
            )

    def _make_single_step_error_estimate(self, s: _Setup, estimate: bool = True) -> Callable:
        """``step(c, h, bound) -> (c_new, error ratio, reason)``; reason None if good.

        Without ``estimate`` (fixed steps) the error ratio is 0: its norms are skipped."""
        basis, scheme, guard, ctrl = s.basis, s.scheme, s.guard, self.controller

        def step(
            c: np.ndarray, h: float, bound: float, n0: np.ndarray | None = None
        ) -> tuple[np.ndarray, float, str | None]:
            with np.errstate(all="ignore"):
                if n0 is None:
                    c_new, err_vec = scheme.step(c, h)
                else:
                    c_new, err_vec = scheme.step(c, h, n0=n0)
                reason = guard.check(c_new, bound)
                if reason is not None:
                    return c_new, math.inf, reason
                if err_vec is None or not estimate:  # fixed steps: no error control
                    return c_new, 0.0, None
                err = ctrl.error_ratio(basis.norm(err_vec), basis.norm(c_new))
            if not math.isfinite(err):
                return c_new, math.inf, "the error estimate became non-finite"
            return c_new, err, None

        return step

    def make_stepper(self, state: ScalarField, dt: float | None = None) -> Callable:
        """Build ``stepper(state, t_start, t_end) -> t`` (called by py-pde's Controller).

        Overrides py-pde's version, which would select (and numba-compile) a backend
        for the finite-difference rate that this solver does not use.
        """
        if not isinstance(state, ScalarField):
            raise ValueError(f"state must be a ScalarField, got {type(state).__name__}")
        if dt is not None:
            check_positive("dt", dt)
        adaptive = (dt is None) if self.adaptive is None else bool(self.adaptive)
        if adaptive and self.pde.is_sde:
            raise ValueError(
                "adaptive steps do not support noise (noise > 0): give a fixed dt "
                "(solve(..., dt=...)) or adaptive=False"
            )
        self._backend = get_backend("numpy")  # no backend selection (no numba)
        s = self._setup(state, adaptive)
        self.info.update(
            dt=float(self.dt_default if dt is None else dt),
            steps=0,
            rhs_evaluations=0,
            rejected_steps=0,
            energy_rejections=0,
            dt_adaptive=adaptive,
            stochastic=self.pde.is_sde,
            backend={"name": "numpy"},
        )
        if adaptive:
            self._err_prev = 1.0
            if self._restored is not None:
                self.info["dt"], self._err_prev = (
                    self._restored["dt"],
                    self._restored["error_ratio"],
                )
                self._restored = None
            self.info["dt"] = self.controller.quantize(self.info["dt"])
            self.info["dt_statistics"] = OnlineStatistics()
            return self._make_adaptive_stepper(s)
        return self._make_fixed_stepper(s, self.info["dt"])

    # ------------------------------------------------------------------ inner loops
    def _make_fixed_stepper(self, s: _Setup, h: float) -> Callable:
        basis = s.basis
        if hasattr(s.scheme, "error_estimate"):  # fixed steps do not use the estimate
            s.scheme.error_estimate = False
        step = self._make_single_step_error_estimate(s, estimate=False)
        rng = self.pde.rng

        def fixed_stepper(state: ScalarField, t_start: float, t_end: float) -> float:
            if not np.all(np.isfinite(state.data)):
                raise ValueError("the state is not finite at the start of the step")
            bound = s.guard.bound_for(state.data)
            c = basis.forward(state.data)
            steps = max(1, round((t_end - t_start) / h))
            t = t_start
            for _ in range(steps):
                c_new, _, reason = step(c, h, bound)
                if reason is None and s.noise_amp is not None:
                    xi = s.noise_amp * rng.standard_normal(s.grid.shape)
                    c_new = c_new + basis.forward(math.sqrt(h) * xi)
                if reason is not None:
                    raise self._diverged(s, reason, t, c, h, adaptive=False)
                c, t = c_new, t + h
                self.info["steps"] += 1
                self._interrupt(s, state, c, t)
            self._count_factorizations(s)
            state.data[...] = basis.backward(c)
            return t_start + steps * h

        return fixed_stepper

    def _make_adaptive_stepper(self, s: _Setup) -> Callable:
        ctrl, basis = self.controller, s.basis
        step = self._make_single_step_error_estimate(s)

        point: dict[str, Any] = {}  # where the last segment ended (to continue from it)

        def adaptive_stepper(state: ScalarField, t_start: float, t_end: float) -> float:
            if not np.all(np.isfinite(state.data)):
                raise ValueError("the state is not finite at the start of the step")
            bound = s.guard.bound_for(state.data)
            if point and np.array_equal(point["data"], state.data):
                # the state is the one the last segment wrote: continue from its
                # coefficients (no analysis, no re-evaluation of N and the energy)
                c, n_c, e_old = point["c"], point["n"], point["e"]
            else:
                c = basis.forward(state.data)
                n_c = None  # N at c, when the fused evaluation gives it
                if s.with_energy is not None:
                    n_c, e_old = s.with_energy(c)
                else:
                    e_old = s.energy(c) if s.energy is not None else 0.0
            n_new = None
            # segments (tracker times) may be passed by less than a step, the run's end not
            final = self.final_time
            passes = final is not None and final > t_end and not self._exact_times(s)
            limit = final if passes else t_end
            t, dt_opt, rejected_last = t_start, self.info["dt"], False
            stats = self.info["dt_statistics"]
            while t < t_end - 1e-12 * max(1.0, abs(t_end)):
                clipped = limit - t <= dt_opt * 1.0001
                h = limit - t if clipped else dt_opt
                c_new, err, reason = step(c, h, bound, n_c)
                kind = "nonfinite" if reason is not None else ("error" if err > 1.0 else None)
                if kind is None and s.energy is not None:
                    with np.errstate(all="ignore"):
                        if s.with_energy is not None:
                            n_new, e_new = s.with_energy(c_new)
                        else:
                            e_new = s.energy(c_new)
                    if ctrl.energy_rose(e_new, e_old):
                        kind, reason = "energy", "the energy rises"
                        self.info["energy_rejections"] += 1
                if kind is not None:
                    self.info["rejected_steps"] += 1
                    dt_opt, rejected_last = ctrl.after_reject(h, err, kind=kind), True
                    if dt_opt < ctrl.dt_min:
                        why = reason or "the error estimate stays above the tolerance"
                        msg = f"{why} even with dt < dt_min = {ctrl.dt_min:g}"
                        raise self._diverged(s, msg, t, c, h, adaptive=True)
                    dt_opt = ctrl.quantize(dt_opt)
                    continue
                if s.energy is not None:
                    e_old = e_new
                t, c, n_c = (limit if clipped else t + h), c_new, n_new
                self.info["steps"] += 1
                stats.add(h)
                if not clipped:
                    dt_opt = ctrl.quantize(ctrl.after_accept(h, err, self._err_prev, rejected_last))
                self._err_prev, rejected_last = max(err, 1e-4), False
                self.info["dt"] = dt_opt
                self._interrupt(s, state, c, t)
            self.info["dt"] = dt_opt
            self._count_factorizations(s)
            state.data[...] = basis.backward(c)
            point.update(data=state.data.copy(), c=c, n=n_c, e=e_old)
            if s.energy is not None:
                self.pde.remember_energy(basis, self.info["dealias"], point["data"], e_old)
            return t

        return adaptive_stepper

    # ------------------------------------------------------------------ helpers
    def _exact_times(self, s: _Setup) -> bool:
        """Whether segment ends are landed on exactly (:attr:`exact_times`; None: on
        bases with a diagonal linear part only)."""
        if self.exact_times is not None:
            return self.exact_times
        return s.basis.eigenvalues is not None

    def _count_factorizations(self, s: _Setup) -> None:
        """``info["factorizations"]``, ``info["iterative_solves"]``: sparse factorisations
        and iterative solves done so far (sparse schemes)."""
        count = getattr(s.scheme, "factorizations", None)
        if count is not None:
            self.info["factorizations"] = count
            self.info["iterative_solves"] = s.scheme.iterative_solves

    def energy(self, state: ScalarField) -> float:
        """Spectral free energy of ``state`` consistent with this solver's dealiasing."""
        dealias = self.info.get("dealias")
        if dealias is None:
            basis = basis_for_grid(state.grid)
            dealias = basis.best_dealias() if self.dealias == "auto" else self.dealias
        return self.pde.energy(state, method="spectral", dealias=dealias)
