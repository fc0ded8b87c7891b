r"""Exponential (ETD) stepper for the GSH equation on a surface of revolution.

On a :class:`~gsh_pypde.grids.revolution.SurfaceOfRevolutionGrid` all coefficients
depend on :math:`\theta_2` only, so a Fourier mode :math:`e^{i m \theta_1}` decouples:
the discrete Laplace-Beltrami operator becomes, per mode m, the real
:math:`n_2 \times n_2` matrix

.. math::
    L_m = -m^2\,\mathrm{diag}(a^{11}) + J^{-1} D_2\, \mathrm{diag}(J a^{22})\, D_2,

with :math:`D_2` the Fourier differentiation matrix (exactly the operator the rate in
:mod:`gsh_pypde.surfaces` applies). It is self-adjoint in the area-weighted inner
product, so :math:`S_m = J^{1/2} L_m J^{-1/2}` is symmetric and
:math:`S_m = V_m \mathrm{diag}(\lambda_{mk}) V_m^T` (one ``eigh`` per mode at setup;
0.7 s for n1 = 531, n2 = 91, measured). In the coordinates
:math:`c_m = V_m^T J^{1/2} \hat u_m` (:math:`\hat u_m` the real FFT along theta1) the
linear part :math:`\gamma_0\Delta - \gamma_2\Delta^2 - a` is diagonal,
:math:`\Lambda_{mk} = \gamma_0\lambda_{mk} - \gamma_2\lambda_{mk}^2 - a`, and is
integrated exactly; the nonlinear terms are evaluated on the grid
(:meth:`~gsh_pypde.surfaces.SurfaceGSH.nonlinear_rate`). Schemes: ETDRK2
(Cox-Matthews) with the ETD1 value as embedded error estimate. Step sizes are not
limited by the biharmonic term, only by the explicit nonlinear part.

Adaptive steps (default without ``dt``): accepted when the RMS error estimate is
below ``tolerance * (1 + rms(u))``; PI control as in
:mod:`gsh_pypde.solvers.spectral`; a step that raises the discrete energy is rejected
(``energy_check``), since the exact flow is a gradient flow.

Blow-up guard: non-finite values or :math:`\max|u|` above ``guard_factor`` times
:math:`\max(U_s, \max|u_0|)` stop the run with
:class:`~gsh_pypde.solvers.spectral.SimulationDivergedError` (last good state
attached), :math:`U_s = \sqrt{\max(\epsilon, |a|)/c}` with
:math:`\epsilon = \gamma_0^2/(4\gamma_2) - a`.

Cost (measured, one thread, 531 x 91): one nonlinear evaluation with its transforms
takes 47 ms, a step two of them; Fig. S2 runs to t = 20000 took 480-1600 adaptive steps
(22-90 s) at tolerance 1e-4, without energy rejections.

Requirements: odd n1 and n2 (no Nyquist modes, see the grid), :math:`J > 0`
(not a doubled profile). Fields stay real: real FFTs and real eigenvectors.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft as sfft
from pde.backends import get_backend
from pde.fields import ScalarField
from pde.solvers.base import SolverBase

from ..grids.revolution import SurfaceOfRevolutionGrid
from ..surfaces import SurfaceGSHPDE
from .spectral import SimulationDivergedError, phi_functions


class RevolutionBasis:
    """Per-theta1-mode eigenbasis of the discrete Laplace-Beltrami operator of a grid."""

    def __init__(self, grid: SurfaceOfRevolutionGrid):
        if not isinstance(grid, SurfaceOfRevolutionGrid):
            raise ValueError(f"need a SurfaceOfRevolutionGrid, got {type(grid).__name__}")
        if grid.n1 % 2 == 0 or grid.n2 % 2 == 0:
            raise ValueError(
                f"the revolution stepper needs odd n1 and n2 (got {grid.n1}, {grid.n2}): "
                "with even n the Nyquist mode has a zero discrete derivative and would "
                "be a spurious unstable mode"
            )
        geo = grid.geometry_1d
        jac = np.asarray(geo.jacobian, dtype=float)
        if np.any(jac <= 0):
            raise ValueError("the revolution stepper needs sqrt(det a) > 0 (no doubled profile)")
        self.grid = grid
        n1, n2 = grid.n1, grid.n2
        ai = geo.inverse_metric
        a11, a22 = np.asarray(ai[0, 0]), np.asarray(ai[1, 1])
        d2 = grid.derivative(np.eye(n2)[None], 1)[0].T  # d2[i, j] = d(e_j)/dtheta2 at i
        d2 = 0.5 * (d2 - d2.T)  # exactly antisymmetric (round-off)
        sj = np.sqrt(jac)
        dm = d2 / sj[None, :]
        core = dm.T @ ((jac * a22)[:, None] * dm)
        # core = J^-1/2 D2^T diag(J a22) D2 J^-1/2 = -(J^-1/2 D2 diag(J a22) D2 J^-1/2)
        m = grid.wavenumbers1
        self.m = m
        mats = -(m[:, None, None] ** 2) * np.diag(a11)[None] - core[None]
        mats = 0.5 * (mats + np.swapaxes(mats, 1, 2))
        lam, vec = np.linalg.eigh(mats)
        self.eigenvalues = lam  # shape (n_m, n2), all <= 0
        self.vectors = vec  # (n_m, n2, n2): columns are eigenvectors
        self.sqrt_jac = sj
        self.n1 = n1
        w = np.full(m.size, 2.0)
        w[0] = 1.0
        d1, d2s = grid.discretization
        self._norm_w = w[:, None] * (d1 * d2s / n1) / grid.volume / grid.surface.cover

    def forward(self, data: np.ndarray) -> np.ndarray:
        """Grid data -> coefficients ``c[m, k]`` (complex)."""
        uh = sfft.rfft(data, axis=0, workers=1) * self.sqrt_jac[None, :]
        return np.einsum("mjk,mj->mk", self.vectors, uh)

    def backward(self, coef: np.ndarray) -> np.ndarray:
        """Coefficients -> real grid data."""
        uh = np.einsum("mjk,mk->mj", self.vectors, coef) / self.sqrt_jac[None, :]
        return sfft.irfft(uh, n=self.n1, axis=0, workers=1)

    def norm(self, coef: np.ndarray) -> float:
        """Area-weighted RMS of the field with coefficients `coef`."""
        return math.sqrt(float(np.sum(self._norm_w * (coef.real**2 + coef.imag**2))))


class RevolutionETDSolver(SolverBase):
    """ETDRK2 solver for :class:`~gsh_pypde.surfaces.SurfaceGSHPDE` on a surface of revolution.

    Registered as ``"revolution_etd"``. See the module docstring.

    Args:
        pde: the equation.
        adaptive: error-controlled steps; None = adaptive unless ``solve`` gets a ``dt``.
        tolerance: local error tolerance (RMS, mixed absolute/relative), in (0, 1).
        dt_min, dt_max: bounds of the adaptive step.
        guard_factor: blow-up bound in units of the amplitude scale (> 1).
        energy_check: reject adaptive steps that raise the discrete energy.
        backend: only ``"auto"`` or ``"numpy"`` (no numba is used).
    """

    name = "revolution_etd"
    dt_default = 0.5

    def __init__(
        self,
        pde: SurfaceGSHPDE,
        *,
        adaptive: bool | None = None,
        tolerance: float = 1e-4,
        dt_min: float = 1e-6,
        dt_max: float = 50.0,
        guard_factor: float = 20.0,
        energy_check: bool = True,
        backend: str = "auto",
    ):
        if not isinstance(pde, SurfaceGSHPDE):
            raise ValueError(f"pde must be a SurfaceGSHPDE, got {type(pde).__name__}")
        if backend not in ("auto", "numpy"):
            raise ValueError(f"backend = {backend!r} is not supported (allowed: auto, numpy)")
        super().__init__(pde, backend="numpy")
        if not 0 < float(tolerance) < 1:
            raise ValueError(f"tolerance = {tolerance!r} is out of range (0 < tolerance < 1)")
        if not 0 < float(dt_min) < float(dt_max):
            raise ValueError(f"need 0 < dt_min < dt_max, got {dt_min!r}, {dt_max!r}")
        if not float(guard_factor) > 1:
            raise ValueError(f"guard_factor = {guard_factor!r} must be > 1")
        self.adaptive = adaptive
        self.tolerance = float(tolerance)
        self.dt_min, self.dt_max = float(dt_min), float(dt_max)
        self.guard_factor = float(guard_factor)
        self.energy_check = bool(energy_check)
        self._cache: dict[float, tuple[np.ndarray, ...]] = {}

    def amplitude_scale(self) -> float:
        """Amplitude scale U_s of the guard (module docstring)."""
        mo = self.pde.model
        eps = mo.gamma0**2 / (4 * mo.gamma2) - mo.a
        return math.sqrt(max(eps, abs(mo.a), 1e-12) / max(mo.c, 1e-12))

    def _coefficients(self, h: float) -> tuple[np.ndarray, ...]:
        co = self._cache.get(h)
        if co is None:
            e, p1, p2 = phi_functions(self._lin * h, 2)
            co = (e, h * p1, h * p2)
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[h] = co
        return co

    def make_stepper(self, state: ScalarField, dt: float | None = None):
        """Build ``stepper(state, t_start, t_end) -> t`` (overrides backend selection)."""
        if not isinstance(state, ScalarField):
            raise ValueError(f"state must be a ScalarField, got {type(state).__name__}")
        grid = state.grid
        basis = RevolutionBasis(grid)
        self._backend = get_backend("numpy")
        model = self.pde.model
        tens = model.tensors(grid.geometry)
        self._lin = model.linear_growth_rate(basis.eigenvalues)
        self._cache = {}
        self.basis = basis
        adaptive = (dt is None) if self.adaptive is None else bool(self.adaptive)
        dt = self.dt_default if dt is None else float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r} must be > 0")
        u_s = self.amplitude_scale()
        self.info.update(
            dt=dt, steps=0, rejected_steps=0, dt_adaptive=adaptive, amplitude_scale=u_s,
            backend={"name": "numpy"}, scheme="etdrk2", max_growth_rate=float(self._lin.max()),
        )  # fmt: skip

        def nonlinear(c: np.ndarray) -> np.ndarray:
            u = basis.backward(c)
            return basis.forward(model.nonlinear_rate(u, grid.geometry, grid.derivative, tens))

        def step_err(c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
            e, hp1, hp2 = self._coefficients(h)
            nu = nonlinear(c)
            a = e * c + hp1 * nu
            err = hp2 * (nonlinear(a) - nu)
            return a + err, err

        def energy(c: np.ndarray) -> float:
            return self.pde.energy(ScalarField(grid, basis.backward(c)))

        def diverged(reason: str, t: float, c: np.ndarray, h: float):
            good = ScalarField(grid, basis.backward(c), label="last good state")
            msg = (
                f"GSH simulation on {grid.surface!r} diverged after t = {t:g}: {reason}. "
                f"The last good state is attached as `err.state`. Try a smaller "
                f"{'tolerance' if adaptive else 'dt'} (dt was {h:g}) or more resolution "
                f"(grid {grid.shape}, wavelength {model.wavelength:.3g})."
            )
            return SimulationDivergedError(msg, t=t, state=good, reason=reason)

        def check(c_new: np.ndarray, bound: float) -> str | None:
            if not np.all(np.isfinite(c_new)):
                return "the state became non-finite (NaN or inf)"
            umax = float(np.max(np.abs(basis.backward(c_new))))
            if umax > bound:
                return f"max|u| = {umax:.3g} exceeds the guard bound {bound:.3g}"
            return None

        def start(state: ScalarField) -> tuple[np.ndarray, float]:
            if not np.all(np.isfinite(state.data)):
                raise ValueError("the state is not finite at the start of the step")
            bound = self.guard_factor * max(u_s, float(np.max(np.abs(state.data))))
            return basis.forward(state.data), bound

        if not adaptive:
            h = dt

            def fixed_stepper(state: ScalarField, t_start: float, t_end: float) -> float:
                c, bound = start(state)
                steps = max(1, round((t_end - t_start) / h))
                t = t_start
                for _ in range(steps):
                    with np.errstate(all="ignore"):
                        c_new, _ = step_err(c, h)
                    reason = check(c_new, bound)
                    if reason is not None:
                        raise diverged(reason, t, c, h)
                    c, t = c_new, t + h
                    self.info["steps"] += 1
                state.data[...] = basis.backward(c)
                return t_start + steps * h

            return fixed_stepper

        tol, dt_min, dt_max = self.tolerance, self.dt_min, self.dt_max

        def quantize(x: float) -> float:
            x = min(max(x, dt_min), dt_max)
            return 2.0 ** (math.floor(math.log2(x) * 8.0 + 1e-9) / 8.0)

        self.info["dt"] = quantize(dt)
        err_prev = [1.0]

        def adaptive_stepper(state: ScalarField, t_start: float, t_end: float) -> float:
            c, bound = start(state)
            e_old = energy(c) if self.energy_check else 0.0
            t, h_opt = t_start, self.info["dt"]
            while t < t_end - 1e-12 * max(1.0, abs(t_end)):
                clipped = t_end - t <= h_opt * 1.0001
                h = t_end - t if clipped else h_opt
                with np.errstate(all="ignore"):
                    c_new, err_vec = step_err(c, h)
                reason = check(c_new, bound)
                err = math.inf
                if reason is None:
                    err = basis.norm(err_vec) / (tol * (1.0 + basis.norm(c_new)))
                    if not math.isfinite(err):
                        reason = "the error estimate became non-finite"
                if reason is None and err <= 1.0 and self.energy_check:
                    e_new = energy(c_new)
                    if not e_new <= e_old + 1e-11 * (abs(e_old) + 1.0):
                        self.info["energy_rejections"] = self.info.get("energy_rejections", 0) + 1
                        err = 2.0  # treat like a failed error test
                if reason is not None or err > 1.0:
                    self.info["rejected_steps"] += 1
                    fac = 0.25 if reason is not None else max(0.2, 0.9 * err ** (-0.5))
                    h_opt = h * fac
                    if h_opt < dt_min:
                        why = reason or "the error or energy test fails"
                        raise diverged(f"{why} even with dt < dt_min = {dt_min:g}", t, c, h)
                    h_opt = quantize(h_opt)
                    continue
                if self.energy_check:
                    e_old = e_new
                c, t = c_new, (t_end if clipped else t + h)
                self.info["steps"] += 1
                err_c = max(err, 1e-10)
                fac = min(5.0, max(0.2, 0.9 * err_c**-0.35 * err_prev[0] ** 0.2))
                err_prev[0] = max(err_c, 1e-4)
                if not clipped:
                    h_opt = quantize(h * fac)
            self.info["dt"] = h_opt
            state.data[...] = basis.backward(c)
            return t

        return adaptive_stepper


__all__ = ["RevolutionBasis", "RevolutionETDSolver"]
