r"""Newton-Krylov for steady states, on bordered systems.

GMRES on the Jacobian :math:`J = \Lambda + N'(y)` applied matrix-free (a central
difference of N, exact up to :math:`O(h^2)` for this cubic nonlinearity),
right-preconditioned by the inverse of the shifted linear part
:math:`(\Lambda - \sigma)^{-1}` (:meth:`~.problem.SteadyProblem.preconditioner`: a
division in the spectral bases, a sparse factorisation on a mesh), which removes the
stiffness of :math:`\gamma_2\Delta^2`. The continuous symmetries the discretisation
keeps (:mod:`.symmetries`) make :math:`J` singular on their orbit: they are fixed by
phase conditions :math:`\langle t_i, y - y_{ref}\rangle = 0` with Lagrange multipliers
(a bordered system), :math:`t_i` the generators at the reference state. The same
bordered solve gives the tangent of a branch (with the parameter derivative
:math:`F_p` and an arclength row) for :mod:`.branches`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse.linalg as spla

from ...tools.validation import check_int, check_positive
from .problem import SteadyProblem

__all__ = ["MAX_STEP", "NewtonResult", "newton", "tangent"]

_logger = logging.getLogger(__name__)

#: largest Newton step relative to the state's rms amplitude (or 1 h)
MAX_STEP = 0.5


@dataclass
class _Border:
    """Borders of the linear systems: the parameter column ``fp`` with the arclength row
    ``(row_y, row_p)`` (or none), and the phase-condition columns/rows ``T``."""

    T: np.ndarray
    fp: np.ndarray | None = None
    row_y: np.ndarray | None = None
    row_p: float = 0.0

    @property
    def q(self) -> int:
        return 0 if self.fp is None else 1


def _solve_bordered(
    problem: SteadyProblem,
    y: np.ndarray,
    p: float,
    border: _Border,
    rhs: np.ndarray,
    *,
    rtol: float,
    maxiter: int = 6,
) -> tuple[np.ndarray, int]:
    """Solve the bordered Jacobian system by right-preconditioned GMRES.

    Unknowns ``[dy, dp (if fp), sigma (one per phase condition)]``; rows ``[J dy + fp dp
    + T sigma, row_y.dy + row_p dp, T^T dy]``. Returns the solution and the number of
    inner iterations.
    """
    n, q, T = problem.dim, border.q, border.T
    m = T.shape[1]
    inv = problem.preconditioner(p)
    border_scale = np.ones(q + m)
    if q:
        border_scale[0] = 1.0 / max(float(np.linalg.norm(border.fp)), 1e-300)

    def pre(x: np.ndarray) -> np.ndarray:
        """The right preconditioner: -(Lambda - sigma)^-1 (positive definite) on dy,
        a scaling of the border unknowns."""
        x = np.asarray(x).ravel()
        return np.concatenate([-inv(x[:n]), border_scale * x[n:]])

    def matvec(x: np.ndarray) -> np.ndarray:
        x = pre(x)
        dy, sg = x[:n], x[n + q :]
        top = problem.jvp(y, p, dy) + T @ sg
        parts = [top]
        if q:
            top += border.fp * x[n]
            parts.append(np.array([border.row_y @ dy + border.row_p * x[n]]))
        parts.append(T.T @ dy)
        return np.concatenate(parts)

    op = spla.LinearOperator((n + q + m, n + q + m), matvec=matvec, dtype=float)
    count = [0]

    def cb(_: Any) -> None:
        count[0] += 1

    restart = min(n + q + m, 60)
    z, _ = spla.gmres(
        op,
        rhs,
        rtol=rtol,
        atol=0.0,
        restart=restart,
        maxiter=maxiter,
        callback=cb,
        callback_type="pr_norm",
    )
    return pre(z), count[0]


# ---------------------------------------------------------------------- Newton
@dataclass
class NewtonResult:
    """Outcome of :func:`newton`: the state, its relative residual
    (:meth:`SteadyProblem.relative_residual`) and the iteration history."""

    y: np.ndarray
    p: float
    converged: bool
    iterations: int
    residual: float
    history: list[float] = field(default_factory=list)
    linear_iterations: int = 0
    message: str = ""


@dataclass
class _Arc:
    """Pseudo-arclength hyperplane through the predicted point, normal to the tangent."""

    tau_y: np.ndarray
    tau_p: float
    y_pred: np.ndarray
    p_pred: float

    def value(self, y: np.ndarray, p: float) -> float:
        return float(self.tau_y @ (y - self.y_pred) + self.tau_p * (p - self.p_pred))


def _merit(problem: SteadyProblem, y, p, f, T, y_ref, arc) -> tuple[float, np.ndarray]:
    """Residual norm (in units of amplitude) and the full bordered residual vector."""
    g_phase = T.T @ (y - y_ref)
    parts = [f]
    if arc is not None:
        parts.append(np.array([arc.value(y, p)]))
    parts.append(g_phase)
    vec = np.concatenate(parts)
    scale = problem.rate_scale(p)
    merit = math.sqrt(float(f @ f) / scale**2 + float(vec[f.size :] @ vec[f.size :]))
    return merit, vec


def _newton_core(
    problem: SteadyProblem,
    y: np.ndarray,
    p: float,
    *,
    T: np.ndarray,
    y_ref: np.ndarray,
    arc: _Arc | None,
    tol: float,
    max_iter: int,
) -> NewtonResult:
    """Damped Newton-Krylov on F = 0 with phase conditions (and an arclength equation)."""
    y = np.array(y, dtype=float)
    hist: list[float] = []
    lin = 0
    f = problem.residual(y, p)
    merit, vec = _merit(problem, y, p, f, T, y_ref, arc)
    amp = max(float(np.linalg.norm(y)), 1e-12)
    for it in range(max_iter + 1):
        rel = problem.relative_residual(y, p, f)
        hist.append(rel)
        constraints = float(np.linalg.norm(vec[f.size :]))
        if rel <= tol and constraints <= tol * amp:
            return NewtonResult(y, p, True, it, rel, hist, lin)
        if it == max_iter or not np.isfinite(merit):
            break
        border = _Border(T)
        if arc is not None:
            border = _Border(T, problem.dparam(y, p), arc.tau_y, arc.tau_p)
        eta = min(1e-3, max(1e-11, 0.1 * tol / max(rel, 1e-300)))
        step, k = _solve_bordered(problem, y, p, border, -vec, rtol=eta)
        lin += k
        dy = step[: problem.dim]
        dp = float(step[problem.dim]) if arc is not None else 0.0
        # a nearly singular J (a slow mode) can ask for a huge step: cap its size
        alpha = min(1.0, MAX_STEP * max(amp, 1.0) / max(float(np.linalg.norm(dy)), 1e-300))
        for _ in range(12):  # backtracking on the residual norm
            y_t, p_t = y + alpha * dy, p + alpha * dp
            f_t = problem.residual(y_t, p_t)
            m_t, v_t = _merit(problem, y_t, p_t, f_t, T, y_ref, arc)
            if np.isfinite(m_t) and m_t <= (1.0 - 1e-4 * alpha) * merit:
                break
            alpha *= 0.5
        else:
            return NewtonResult(y, p, False, it, rel, hist, lin, "no descent along the step")
        y, p, f, merit, vec = y_t, p_t, f_t, m_t, v_t
        amp = max(float(np.linalg.norm(y)), 1e-12)
    return NewtonResult(
        y,
        p,
        False,
        len(hist) - 1,
        hist[-1],
        hist,
        lin,
        f"relative residual {hist[-1]:.3g} > tol {tol:g} after {max_iter} steps",
    )


def newton(
    problem: SteadyProblem,
    y0: np.ndarray,
    p: float,
    *,
    tol: float = 1e-9,
    max_iter: int = 20,
    phase: bool = True,
) -> NewtonResult:
    """A steady state near ``y0`` at parameter ``p`` (Newton-Krylov, module docstring).

    Args:
        problem: the rate in a basis.
        y0: starting guess in real coordinates (``problem.space.pack(coeffs)``).
        p: parameter value.
        tol: convergence: :meth:`SteadyProblem.relative_residual` <= tol (and the
            phase conditions to tol times the amplitude).
        max_iter: Newton steps.
        phase: fix the continuous symmetries by phase conditions about ``y0``.
    """
    check_positive("tol", tol)
    check_int("max_iter", max_iter, minimum=1)
    _, T = problem.generators(y0, p, exact_only=True) if phase else ([], np.zeros((problem.dim, 0)))
    res = _newton_core(
        problem, y0, p, T=T, y_ref=np.asarray(y0, dtype=float), arc=None, tol=tol, max_iter=max_iter
    )
    _logger.debug("newton at p = %g: %s, residuals %s", p, res.converged, res.history)
    return res


def tangent(
    problem: SteadyProblem,
    y: np.ndarray,
    p: float,
    T: np.ndarray,
    prev: tuple[np.ndarray, float] | None = None,
) -> tuple[np.ndarray, float]:
    """Unit tangent (tau_y, tau_p) of the branch at a solution, oriented along ``prev``
    (default: increasing p), orthogonal to the symmetry directions."""
    prev_y, prev_p = prev if prev is not None else (np.zeros(problem.dim), 1.0)
    fp = problem.dparam(y, p)
    border = _Border(T, fp, prev_y, prev_p)
    rhs = np.zeros(problem.dim + 1 + T.shape[1])
    rhs[problem.dim] = 1.0
    sol, _ = _solve_bordered(problem, y, p, border, rhs, rtol=1e-6)
    ty, tp = sol[: problem.dim], float(sol[problem.dim])
    norm = math.sqrt(float(ty @ ty) + tp * tp)
    return ty / norm, tp / norm
