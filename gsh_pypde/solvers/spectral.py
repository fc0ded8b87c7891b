r"""Exponential time differencing (ETD) pseudo-spectral solver for :class:`GSHPDE`.

In a spectral basis (:mod:`gsh_pypde.solvers.basis`) the GSH equation splits into a
diagonal linear part and a nonlinear rest,

.. math::
    \partial_t \hat u = \Lambda \hat u + \hat N(\hat u), \qquad
    \Lambda = \gamma_0 \lambda - \gamma_2 \lambda^2 - a , \qquad
    N = -b u^2 - c u^3 + \Gamma_1[\tfrac12 L(u^2) + u L u] + \tfrac{\Gamma_2}{2} u L(u^2),

with :math:`\lambda` the Laplacian eigenvalues (:math:`-|{\bf k}|^2` for Fourier modes).
The stiff :math:`\Lambda` is integrated exactly, with :math:`z = \Lambda h` and the
functions :math:`\varphi_1 = (e^z-1)/z`, :math:`\varphi_2 = (e^z-1-z)/z^2`,
:math:`\varphi_3 = (e^z-1-z-z^2/2)/z^3` (see :func:`phi_functions`):

* ``"etdrk2"`` (Cox & Matthews 2002):
  :math:`a = e^z \hat u + h\varphi_1 N(\hat u)`,
  :math:`\hat u_{n+1} = a + h\varphi_2 [N(a) - N(\hat u)]`; 2 evaluations of N per step.
  The embedded error estimate is the difference to the ETD1 (exponential Euler) value
  :math:`a`, i.e. :math:`h\varphi_2[N(a)-N(\hat u)]` (order 1 estimator, local
  extrapolation: the ETDRK2 value is kept).
* ``"etdrk4"`` (Cox & Matthews 2002, coefficients as in Kassam & Trefethen 2005);
  4 evaluations of N per step. Embedded estimate: the difference to the second-order
  value :math:`e^z\hat u + h\varphi_1 N_u + h\varphi_2 (N_c - N_u)` built from the same
  stages (order 2 estimator).

Adaptive steps (``adaptive=True``, the default when ``solve`` gets no ``dt``): the local
error estimate :math:`e` is measured as an RMS over the domain (Parseval) and a step is
accepted when :math:`\|e\|_{rms} \le \text{tolerance}\,(1 + \|u\|_{rms})` (mixed
absolute/relative tolerance, u in units of the film thickness). The next step follows a
PI controller (:math:`h \leftarrow h\, s\, \epsilon_n^{-0.7/k} \epsilon_{n-1}^{0.4/k}`,
:math:`k` = estimator order + 1, safety :math:`s = 0.9`, growth limited to
[0.2, 5]); proposals are rounded down to the grid :math:`2^{j/8}` so that the cached
:math:`\varphi` coefficients are reused. A step producing non-finite values is rejected
and retried with a quarter of the step; only below ``dt_min`` the run stops.

Blow-up guard (every step, fixed or adaptive): the solver stops with
:class:`SimulationDivergedError` when the state is not finite or when
:math:`\max|u|` exceeds ``guard_factor`` times the amplitude scale
:math:`U_s = \max\big(u_* (1 + |1-A|^{1/2} + |B|),\ \max|u_0|\big)` (normal form
:math:`A, B, u_*` of the parameters, :math:`u_0` the state at the start of the call).
The exception carries the last good state and its time.

Costs and accuracy knobs, measured (``benchmarks/planar.py``, 128^2 patch, dx = 0.5,
eta 0.328, kappa 0.025, Sigma_e 1, t = 1000, relative L2 error against ETDRK4 at
tolerance 1e-9 with 2x dealiasing; one thread):

* ``scheme``: at tolerance 1e-4 (dealias none) ETDRK4 took 55 steps, 0.18 s, error
  6.7e-4; ETDRK2 229 steps, 0.27 s, error 2.6e-3 (ETDRK2 at 1e-5: 0.93 s, 1.5e-4).
  ETDRK2 stays the default (cheapest per step; the sphere tests pin its order 2);
  pass ``scheme="etdrk4"`` when accuracy matters.
* ``tolerance``: the error follows it roughly linearly (ETDRK4, dealias 3/2: 1e-4 ->
  6.4e-4, 1e-6 -> 1.9e-6).
* ``dealias``: ``"none"`` (default) evaluates products on the simulation grid. Its
  aliasing error was 3e-5 to 6e-5 at 18 points per wavelength (the error floor of the
  ETDRK4 run at tolerance 1e-6: 6.0e-5 vs 1.9e-6 with ``"3/2"``) and 3e-4 at 9 points
  per wavelength, i.e. below the time-stepping error at the default tolerance.
  ``"3/2"`` (192^2 products, quadratic terms exact; 0.53 s) and ``"2"`` (256^2,
  alias-free for the cubic GSH nonlinearity; 0.69 s) cost 3-4x per step on this patch.
  Whatever the choice, the discrete energy with the same dealiasing is a Lyapunov
  function of the semi-discrete system (no product is truncated before a Laplacian),
  so aliasing cannot drive an instability; it only costs accuracy.
* py-pde's explicit solvers on the same scene (finite differences, see the benchmark):
  6-36 s of stepping plus 3-11 s of numba compilation, error 7e-2 (dominated by the
  O(dx^2) stencil error).
* Multiple trackers: py-pde's controller fires trackers up to dt/2 before their
  interrupt time; with large adaptive steps give trackers commensurate intervals.

No numba compilation happens on this path: the solver overrides py-pde's backend
selection (which would compile the finite-difference rate) and uses numpy/scipy only.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np
from pde.backends import get_backend
from pde.fields import ScalarField
from pde.solvers.base import SolverBase
from pde.tools.math import OnlineStatistics

from ..pde import GSHPDE
from .basis import SpectralBasis, basis_for_grid, make_energy_function, parse_dealias

__all__ = [
    "SCHEMES",
    "SimulationDivergedError",
    "SpectralETDSolver",
    "phi_functions",
]

#: Implemented schemes: name -> (order, order of the embedded error estimate).
SCHEMES: dict[str, tuple[int, int]] = {"etdrk2": (2, 1), "etdrk4": (4, 2)}


class SimulationDivergedError(RuntimeError):
    """A run blew up (non-finite values or runaway amplitude).

    Attributes:
        t: time of the last good state.
        state: last good state (a :class:`~pde.fields.ScalarField` copy).
        reason: short description of what was detected.
    """

    def __init__(self, message: str, *, t: float, state: ScalarField, reason: str):
        super().__init__(message)
        self.t = t
        self.state = state
        self.reason = reason


def phi_functions(z: np.ndarray, kmax: int = 3) -> list[np.ndarray]:
    r"""The functions :math:`\varphi_0 = e^z, \varphi_1, \dots, \varphi_{k_{max}}` of ETD.

    :math:`\varphi_{k+1}(z) = (\varphi_k(z) - 1/k!)/z`, :math:`\varphi_k(0) = 1/k!`.
    For :math:`|z| < 1` the Taylor series :math:`\sum_j z^j/(j+k)!` (24 terms, truncation
    below :math:`10^{-24}`) avoids the cancellation of the recurrence; for
    :math:`|z| \ge 1` the recurrence starting from ``expm1`` loses at most a factor of
    about 10 in relative accuracy. Underflow of :math:`e^z` for very negative z is
    harmless (treated as 0).

    Args:
        z: real array :math:`\Lambda h`; must be <= 700 (no overflow).
        kmax: highest index.

    Returns:
        list of arrays ``[phi_0, ..., phi_kmax]`` shaped like ``z``.
    """
    z = np.asarray(z, dtype=float)
    if z.size and np.max(z) > 700.0:
        raise ValueError(
            f"time step too large: max(Lambda*dt) = {np.max(z):.3g} > 700 overflows exp "
            "(allowed: dt * max growth rate <= 700)"
        )
    small = np.abs(z) < 1.0
    zs = np.where(small, 1.0, z)  # safe divisor
    with np.errstate(under="ignore"):
        phis = [np.exp(z)]
        big = np.expm1(zs) / zs
    zsm = np.where(small, z, 0.0)
    fact = 1.0
    for k in range(1, kmax + 1):
        if k > 1:
            big = (big - 1.0 / fact) / zs
        fact *= k
        # Horner evaluation of sum_{j=0}^{23} z^j / (j+k)!
        series = np.zeros_like(z)
        for j in range(23, -1, -1):
            series = series * zsm + 1.0 / math.factorial(j + k)
        phis.append(np.where(small, series, big))
        # keep the recurrence on its own (accurate) values for |z| >= 1
    return phis


class _Coefficients:
    """ETD coefficient arrays for one step size (cached per dt)."""

    def __init__(self, scheme: str, lin: np.ndarray, h: float):
        z = lin * h
        if scheme == "etdrk2":
            e, p1, p2 = phi_functions(z, 2)
            self.E = e
            self.hp1 = h * p1
            self.hp2 = h * p2
        else:
            e, p1, p2, p3 = phi_functions(z, 3)
            e2, q1 = phi_functions(0.5 * z, 1)
            self.E = e
            self.E2 = e2
            self.Q = 0.5 * h * q1
            self.f1 = h * (p1 - 3.0 * p2 + 4.0 * p3)
            self.f2 = h * (p2 - 2.0 * p3)
            self.f3 = h * (4.0 * p3 - p2)
            self.hp1 = h * p1
            self.hp2 = h * p2


def amplitude_scale(params: Any) -> float:
    r"""Amplitude scale :math:`u_* (1 + |1-A|^{1/2} + |B|)` of the normal form.

    Stationary stripes have :math:`\max|u| \approx 1.15\,u_*\sqrt{1-A}`, hexagons up to
    about :math:`0.4 B u_* + 1.6\,u_*\sqrt{1-A}`; this scale bounds both up to O(1).
    """
    nf = params.normal_form
    return nf.u_star * (1.0 + math.sqrt(abs(1.0 - nf.A)) + abs(nf.B))


def _check_positive(name: str, value: Any, *, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number (allowed: 0 < {name} < inf)") from None
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{name} = {value!r} is out of range (allowed: 0 < {name} < inf)")
    return x


class SpectralETDSolver(SolverBase):
    r"""Stiff-stable ETD pseudo-spectral solver for :class:`~gsh_pypde.pde.GSHPDE`.

    Registered with py-pde as ``"spectral_etd"``: use
    ``eq.solve(state, t_range=..., solver="spectral_etd", tolerance=1e-5)`` or
    ``solver=SpectralETDSolver`` (py-pde 0.59's ``solve`` takes a class or a name, not
    an instance; use :class:`pde.Controller` for an instance). Works on grids with a
    registered :class:`~gsh_pypde.solvers.basis.SpectralBasis` (periodic CartesianGrid:
    Fourier). See the module docstring for the schemes, error control and the guard.

    Args:
        pde: the equation.
        scheme: ``"etdrk2"`` (default) or ``"etdrk4"`` (recommended for accuracy: 2-4x
            cheaper than ``"etdrk2"`` at equal error in the planar benchmark).
        adaptive: error-controlled steps; None (default) = adaptive unless ``solve`` is
            given a ``dt``. With ``adaptive=True`` a given ``dt`` is the initial step.
        tolerance: local error tolerance per step (RMS, mixed abs/rel, see module doc),
            0 < tolerance < 1.
        dealias: ``"none"`` (default), ``"3/2"`` (quadratic products exact) or ``"2"``
            (cubic products exact); costs and measured errors in the module docstring.
        dt_min: smallest adaptive step before giving up (> 0).
        dt_max: largest adaptive step (> dt_min).
        guard_factor: blow-up bound in units of the amplitude scale (> 1).
        energy_check: adaptive steps only: reject a step that raises the discrete free
            energy (the GSH is a gradient flow). Costs one energy evaluation per step
            (about half an evaluation of the nonlinear term); without it, large steps
            can go unstable unnoticed by the error estimate (see the module doc).
        backend: accepted for py-pde compatibility; only ``"auto"`` or ``"numpy"``.
    """

    name = "spectral_etd"
    dt_default = 0.1

    def __init__(
        self,
        pde: GSHPDE,
        *,
        scheme: str = "etdrk2",
        adaptive: bool | None = None,
        tolerance: float = 1e-4,
        dealias: Any = "none",
        dt_min: float = 1e-8,
        dt_max: float = 1e4,
        guard_factor: float = 20.0,
        energy_check: bool = True,
        backend: str = "auto",
    ):
        if not isinstance(pde, GSHPDE):
            raise ValueError(f"pde must be a GSHPDE, got {type(pde).__name__}")
        if backend not in ("auto", "numpy"):
            raise ValueError(
                f"backend = {backend!r} is not supported (allowed: 'auto', 'numpy'); the "
                "spectral solver runs on numpy/scipy FFTs"
            )
        super().__init__(pde, backend="numpy")
        if scheme not in SCHEMES:
            raise ValueError(f"scheme = {scheme!r} is not supported (allowed: {list(SCHEMES)})")
        tol = _check_positive("tolerance", tolerance)
        if tol >= 1:
            raise ValueError(
                f"tolerance = {tolerance!r} is out of range (allowed: 0 < tolerance < 1)"
            )
        self.scheme = scheme
        self.adaptive = adaptive
        self.tolerance = tol
        self.dealias = parse_dealias(dealias)
        self.dt_min = _check_positive("dt_min", dt_min)
        self.dt_max = _check_positive("dt_max", dt_max)
        if self.dt_max <= self.dt_min:
            raise ValueError(f"dt_max = {dt_max!r} must exceed dt_min = {dt_min!r}")
        gf = _check_positive("guard_factor", guard_factor)
        if gf <= 1:
            raise ValueError(f"guard_factor = {guard_factor!r} is out of range (allowed: > 1)")
        self.guard_factor = gf
        self.energy_check = bool(energy_check)
        self.info.update(scheme=scheme, dealias=self.dealias, laplacian="spectral", tolerance=tol)
        self._cache: OrderedDict[float, _Coefficients] = OrderedDict()
        self._cache_size = 16

    # ------------------------------------------------------------------ building
    def _coefficients(self, h: float) -> _Coefficients:
        co = self._cache.get(h)
        if co is None:
            co = _Coefficients(self.scheme, self._lin, h)
            self._cache[h] = co
            if len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(h)
        return co

    def _make_nonlinear(
        self, basis: SpectralBasis, fine: SpectralBasis
    ) -> Callable[[np.ndarray], np.ndarray]:
        """N(c) with all products on the fine grid; zero-coefficient terms skipped."""
        k = self.pde.coefficients
        b, c, G1, G2h = k["b"], k["c"], k["Gamma1"], 0.5 * k["Gamma2"]
        has_b, has_G1, has_G2 = (self.pde.terms[n] for n in ("b", "Gamma1", "Gamma2"))
        lam = fine.eigenvalues

        def nonlinear(coeffs: np.ndarray) -> np.ndarray:
            cf = basis.pad(coeffs, fine)
            u = fine.backward(cf)
            u2 = u * u
            out = (-c) * u2 * u
            if has_b:
                out -= b * u2
            if has_G1 or has_G2:
                # L(u^2) from the full fine-grid u^2 (no truncation before L)
                lap_u2 = fine.backward(lam * fine.forward(u2))
                if has_G1:
                    out += G1 * (0.5 * lap_u2 + u * fine.backward(lam * cf))
                if has_G2:
                    out += G2h * u * lap_u2
            return basis.project(out, fine)

        return nonlinear

    def _make_steps(self, nonlinear: Callable) -> tuple[Callable, Callable]:
        """Return ``step(c, h)`` and ``step_err(c, h) -> (c_new, err)``."""
        coeffs_for = self._coefficients
        if self.scheme == "etdrk2":

            def step_err(c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
                co = coeffs_for(h)
                nu = nonlinear(c)
                a = co.E * c + co.hp1 * nu
                corr = co.hp2 * (nonlinear(a) - nu)
                return a + corr, corr

        else:

            def step_err(c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
                co = coeffs_for(h)
                nu = nonlinear(c)
                ec = co.E2 * c
                a = ec + co.Q * nu
                na = nonlinear(a)
                b = ec + co.Q * na
                nb = nonlinear(b)
                cc = co.E2 * a + co.Q * (2.0 * nb - nu)
                nc = nonlinear(cc)
                new = co.E * c + co.f1 * nu + 2.0 * co.f2 * (na + nb) + co.f3 * nc
                low = co.E * c + co.hp1 * nu + co.hp2 * (nc - nu)
                return new, new - low

        def step(c: np.ndarray, h: float) -> np.ndarray:
            return step_err(c, h)[0]

        return step, step_err

    def make_stepper(self, state: ScalarField, dt: float | None = None) -> Callable:
        """Build ``stepper(state, t_start, t_end) -> t`` (called by py-pde's Controller).

        Overrides py-pde's version, which would select (and numba-compile) a backend
        for the finite-difference rate that this solver does not use.
        """
        if not isinstance(state, ScalarField):
            raise ValueError(f"state must be a ScalarField, got {type(state).__name__}")
        if dt is not None:
            _check_positive("dt", dt)
        adaptive = (dt is None) if self.adaptive is None else bool(self.adaptive)
        if adaptive and self.pde.is_sde:
            raise ValueError(
                "adaptive steps do not support noise (noise > 0): give a fixed dt "
                "(solve(..., dt=...)) or adaptive=False"
            )
        if dt is None:
            dt = self.dt_default
        basis = basis_for_grid(state.grid)
        fine = basis.dealiased(self.dealias)
        self._backend = get_backend("numpy")  # no backend selection (no numba)
        self._basis = basis
        self._lin = np.asarray(self.pde.linear_growth_rate(eigenvalue=basis.eigenvalues))
        self._cache.clear()
        nonlinear = self._make_nonlinear(basis, fine)
        step, step_err = self._make_steps(nonlinear)
        u_scale = amplitude_scale(self.pde.params)
        est_order = SCHEMES[self.scheme][1]

        self.info.update(
            dt=float(dt),
            steps=0,
            rejected_steps=0,
            dt_adaptive=adaptive,
            stochastic=self.pde.is_sde,
            backend={"name": "numpy"},
            basis=repr(basis),
            fine_shape=getattr(fine, "shape", None),
            amplitude_scale=u_scale,
        )
        if adaptive:
            self.info["dt_statistics"] = OnlineStatistics()
        grid = state.grid
        noise_amp = None
        if self.pde.is_sde:
            noise_amp = np.sqrt(float(self.pde.noise) / grid.cell_volumes)

        def diverged(
            reason: str, t: float, c_good: np.ndarray, h: float
        ) -> SimulationDivergedError:
            good = ScalarField(grid, basis.backward(c_good), label="last good state")
            ctrl = (
                f"a smaller tolerance (now {self.tolerance:g}) or a smaller dt_min "
                f"(now {self.dt_min:g})"
                if adaptive
                else f"a smaller fixed dt (now {h:g}) or adaptive steps (no dt, tolerance=...)"
            )
            msg = (
                f"GSH simulation diverged after t = {t:g}: {reason}. The last good state "
                f"(t = {t:g}) is attached as `err.state` (time `err.t`). Try {ctrl}, or "
                f"more resolution (grid spacing now {np.min(grid.discretization):g}, "
                f"wavelength {self.pde.params.wavelength:.3g}); a higher dealias "
                f"(now {self.dealias!r}) helps when aliasing drives the blow-up."
            )
            return SimulationDivergedError(msg, t=t, state=good, reason=reason)

        def check(c_new: np.ndarray, bound: float) -> str | None:
            """Reason for rejecting a state, or None if it is good."""
            if not np.all(np.isfinite(c_new)):
                return "the state became non-finite (NaN or inf)"
            if basis.max_abs_bound(c_new) > bound:
                umax = float(np.max(np.abs(basis.backward(c_new))))
                if umax > bound:
                    return (
                        f"max|u| = {umax:.3g} exceeds the guard bound {bound:.3g} "
                        f"(guard_factor {self.guard_factor:g} x amplitude scale)"
                    )
            return None

        def bound_for(data: np.ndarray) -> float:
            return self.guard_factor * max(u_scale, float(np.max(np.abs(data))))

        if not adaptive:
            h = float(dt)
            rng = self.pde.rng

            def fixed_stepper(state: ScalarField, t_start: float, t_end: float) -> float:
                if not np.all(np.isfinite(state.data)):
                    raise ValueError("the state is not finite at the start of the step")
                bound = bound_for(state.data)
                c = basis.forward(state.data)
                steps = max(1, round((t_end - t_start) / h))
                t = t_start
                for i in range(steps):
                    with np.errstate(all="ignore"):
                        c_new = step(c, h)
                        if noise_amp is not None:
                            xi = noise_amp * rng.standard_normal(grid.shape)
                            c_new = c_new + basis.forward(np.sqrt(h) * xi)
                    reason = check(c_new, bound)
                    if reason is not None:
                        self.info["steps"] += i
                        raise diverged(reason, t, c, h)
                    c = c_new
                    t += h
                self.info["steps"] += steps
                state.data[...] = basis.backward(c)
                return t_start + steps * h

            return fixed_stepper

        # adaptive stepping
        safety, fac_min, fac_max = 0.9, 0.2, 5.0
        k_exp = est_order + 1.0
        alpha, beta = 0.7 / k_exp, 0.4 / k_exp
        dt_min, dt_max, tol = self.dt_min, self.dt_max, self.tolerance

        def quantize(x: float) -> float:
            x = min(max(x, dt_min), dt_max)
            return 2.0 ** (math.floor(math.log2(x) * 8.0 + 1e-9) / 8.0)

        self.info["dt"] = quantize(float(dt))
        err_prev = [1.0]
        # Energy acceptance test: the GSH is a gradient flow, so a step that raises the
        # discrete energy is a numerical instability of the explicit nonlinear part. The
        # embedded error estimate misses it at large steps (measured: a saturated
        # pattern at Sigma_e = 4.6 diverged after ~3000 time units with steps of ~50;
        # fixed dt = 0.1 stays bounded). Slack: round-off of the energy sum.
        energy_fn = make_energy_function(self.pde, basis, self.dealias)
        energy_slack = 1e-11

        def adaptive_stepper(state: ScalarField, t_start: float, t_end: float) -> float:
            if not np.all(np.isfinite(state.data)):
                raise ValueError("the state is not finite at the start of the step")
            bound = bound_for(state.data)
            c = basis.forward(state.data)
            e_old = energy_fn(c) if self.energy_check else 0.0
            t = t_start
            dt_opt = self.info["dt"]
            rejected_last = False
            stats = self.info["dt_statistics"]
            while t < t_end - 1e-12 * max(1.0, abs(t_end)):
                remaining = t_end - t
                clipped = remaining <= dt_opt * 1.0001
                h = remaining if clipped else dt_opt
                with np.errstate(all="ignore"):
                    c_new, err_vec = step_err(c, h)
                    reason = check(c_new, bound)
                    if reason is None:
                        err = basis.norm(err_vec) / (tol * (1.0 + basis.norm(c_new)))
                        if not math.isfinite(err):
                            reason = "the error estimate became non-finite"
                if reason is not None:
                    # reject and retry with a much smaller step before giving up
                    self.info["rejected_steps"] += 1
                    dt_opt = 0.25 * h
                    rejected_last = True
                    if dt_opt < dt_min:
                        raise diverged(reason + f" even with dt < dt_min = {dt_min:g}", t, c, h)
                    dt_opt = quantize(dt_opt)
                    continue
                err_c = max(err, 1e-10)
                if err <= 1.0 and self.energy_check:
                    with np.errstate(all="ignore"):
                        e_new = energy_fn(c_new)
                    if not e_new <= e_old + energy_slack * (abs(e_old) + 1.0):
                        # energy rose: reject like an error twice the tolerance
                        self.info["rejected_steps"] += 1
                        self.info["energy_rejections"] = self.info.get("energy_rejections", 0) + 1
                        dt_opt = 0.5 * h
                        rejected_last = True
                        if dt_opt < dt_min:
                            raise diverged(
                                f"the energy rises even with dt < dt_min = {dt_min:g}", t, c, h
                            )
                        dt_opt = quantize(dt_opt)
                        continue
                    e_old = e_new
                if err <= 1.0:
                    t = t_end if clipped else t + h
                    c = c_new
                    self.info["steps"] += 1
                    stats.add(h)
                    fac = safety * err_c**-alpha * err_prev[0] ** beta
                    fac = min(fac_max if not rejected_last else 1.0, max(fac_min, fac))
                    err_prev[0] = max(err_c, 1e-4)
                    rejected_last = False
                    if not clipped:
                        dt_opt = quantize(h * fac)
                else:
                    self.info["rejected_steps"] += 1
                    fac = max(fac_min, safety * err_c ** (-1.0 / k_exp))
                    dt_opt = h * fac
                    rejected_last = True
                    if dt_opt < dt_min:
                        raise diverged(
                            f"the error estimate stays above the tolerance even with dt < "
                            f"dt_min = {dt_min:g}",
                            t,
                            c,
                            h,
                        )
                    dt_opt = quantize(dt_opt)
            self.info["dt"] = dt_opt
            state.data[...] = basis.backward(c)
            return t

        return adaptive_stepper

    # ------------------------------------------------------------------ helpers
    def energy(self, state: ScalarField) -> float:
        """Spectral free energy of ``state`` consistent with this solver's dealiasing."""
        return self.pde.energy(state, method="spectral", dealias=self.dealias)
