r"""Linear stability of a steady state: the largest eigenvalues of the symmetric Jacobian.

LOBPCG on a LinearOperator with the same preconditioner as Newton
(:meth:`~.problem.SteadyProblem.preconditioner`), warm-started from the previous point of
a branch, with the symmetry zero modes excluded as constraints (their residuals
:math:`|J t_i|` are reported as a check), or all eigenvalues of the assembled matrix
(``method="dense"``, small problems and tests).

What a finite domain admits: the stability of a state is that against the perturbations
the domain holds. On a periodic cell these are the wave vectors of its reciprocal
lattice; a larger cell admits more (long-wave modulations, other orientations): see
:mod:`gsh_pypde.workflows.continuation`; on a planar cell :mod:`.bloch` admits all of
them (the Jacobian at every Bloch wave vector). On a mesh, which breaks the continuous
symmetries, the would-be zero modes of a closed surface's rotations are eigenvalues of
the size of the pinning to the vertices, not excluded (they count as unstable if they
exceed ``zero_tol``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from ...tools.validation import check_choice, check_int
from .problem import SteadyProblem
from .symmetries import symmetry_generators

__all__ = [
    "DENSE_MAX",
    "EIGEN_METHODS",
    "LOBPCG_GUARD",
    "Stability",
    "flat_threshold",
    "stability",
]

#: eigenvalue methods of :func:`stability`
EIGEN_METHODS = ("auto", "lobpcg", "dense")
#: "auto" assembles the matrix up to this many real unknowns: on a minimal cell (about 200)
#: that costs n Jacobian products, fewer than LOBPCG needs where the top of the spectrum
#: is clustered (measured: 10 to 200 iterations of a block of 6 along the hexagon branch)
DENSE_MAX = 400


@dataclass
class Stability:
    """The largest eigenvalues of the Jacobian at a steady state (largest first).

    ``eigenvalues`` exclude the symmetry zero modes ``symmetry_modes`` (the symmetries the
    discretisation keeps exactly, :meth:`SteadyProblem.symmetry_defects`), whose
    residuals :math:`|J t_i| / a_c` (zero at an exact solution) are
    ``symmetry_residuals``. Symmetries broken by aliased products (the torus basis) are
    not excluded; ``broken_symmetries`` gives the Rayleigh quotient and residual of their
    direction, to recognise a near-zero eigenvalue that belongs to one.
    ``n_unstable`` counts eigenvalues above ``zero_tol`` (units of the rate);
    ``complete`` is False when the computed eigenvalues may not include all the positive
    ones. ``residual`` is the largest :math:`|J v - \\mu v| / a_c` of the pairs;
    ``asymmetry`` is :math:`|J - J^T| / |J|` of the assembled matrix (dense method only:
    a check of the self-adjointness).
    """

    eigenvalues: np.ndarray
    n_unstable: int
    symmetry_modes: list[str]
    symmetry_residuals: list[float]
    zero_tol: float
    method: str
    residual: float
    complete: bool = True
    vectors: np.ndarray | None = field(default=None, repr=False)
    asymmetry: float = math.nan
    broken_symmetries: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        """No eigenvalue above ``zero_tol`` (within the perturbations the domain admits)."""
        return self.n_unstable == 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "eigenvalues": self.eigenvalues.tolist(),
            "n_unstable": self.n_unstable,
            "stable": self.stable,
            "symmetry_modes": self.symmetry_modes,
            "symmetry_residuals": self.symmetry_residuals,
            "broken_symmetries": self.broken_symmetries,
            "method": self.method,
            "residual": self.residual,
            "complete": self.complete,
            "asymmetry": self.asymmetry,
        }


def _dense_jacobian(problem: SteadyProblem, y: np.ndarray, p: float) -> tuple[np.ndarray, float]:
    """Assembled J (symmetrised) and its relative asymmetry before symmetrising."""
    n = problem.dim
    jac = np.empty((n, n))
    e = np.zeros(n)
    for j in range(n):
        e[j] = 1.0
        jac[:, j] = problem.jvp(y, p, e)
        e[j] = 0.0
    asym = float(np.linalg.norm(jac - jac.T) / max(np.linalg.norm(jac), 1e-300))
    return 0.5 * (jac + jac.T), asym


def _eig_dense(problem, y, p, T, nev):
    jac, asym = _dense_jacobian(problem, y, p)
    Z = sla.null_space(T.T) if T.shape[1] else np.eye(problem.dim)
    mu, v = np.linalg.eigh(Z.T @ jac @ Z)
    order = np.argsort(mu)[::-1]
    return mu[order], Z @ v[:, order], asym


#: extra LOBPCG block vectors beyond the wanted eigenvalues (a gap at the block's edge)
LOBPCG_GUARD = 4


def _eig_lobpcg(problem, y, p, T, nev, guess, rng):
    """Top ``nev`` eigenpairs of J by LOBPCG on -J (a block with guard vectors)."""
    n = problem.dim
    k = min(nev + LOBPCG_GUARD, max(nev, (n - T.shape[1]) // 5))
    minv = problem.preconditioner(p)  # negative definite
    op = spla.LinearOperator((n, n), matvec=lambda v: -problem.jvp(y, p, np.ravel(v)), dtype=float)
    prec = spla.LinearOperator((n, n), matvec=lambda v: -minv(np.ravel(v)), dtype=float)
    X = rng.standard_normal((n, k))
    if guess is not None and guess.shape[0] == n:
        j = min(k, guess.shape[1])
        X[:, :j] = guess[:, :j] + 1e-3 * X[:, :j]
    tol = 1e-6 * problem.rate_scale(p)
    Y = T if T.shape[1] else None
    with warnings.catch_warnings():  # convergence is judged from the residuals (Stability)
        warnings.simplefilter("ignore", UserWarning)
        w, v = spla.lobpcg(op, X, M=prec, Y=Y, tol=tol, maxiter=200, largest=False)
    mu = -np.asarray(w)
    order = np.argsort(mu)[::-1]
    return mu[order], v[:, order]


def stability(
    problem: SteadyProblem,
    y: np.ndarray,
    p: float,
    *,
    nev: int = 8,
    method: str = "auto",
    guess: np.ndarray | None = None,
    zero_tol: float = 1e-7,
    seed: int = 0,
) -> Stability:
    r"""Largest eigenvalues of the Jacobian at a steady state, symmetry modes excluded.

    Args:
        problem, y, p: the state.
        nev: number of eigenvalues wanted; raised (doubling, up to n/5) while all
            computed ones are positive, so that ``n_unstable`` is a full count.
        method: ``"lobpcg"`` (matrix-free, preconditioned, warm-started from
            ``guess``), ``"dense"`` (all eigenvalues of the assembled matrix) or
            ``"auto"`` (dense below :data:`DENSE_MAX` unknowns).
        guess: eigenvectors of a nearby state (columns) to start LOBPCG from.
        zero_tol: eigenvalues below ``zero_tol * a_c`` count as stable (and those within
            it of zero as marginal).
    """
    method = check_choice("method", method, EIGEN_METHODS)
    check_int("nev", nev, minimum=1)
    n = problem.dim
    names, T = problem.generators(y, p, exact_only=True)
    if method == "auto":
        method = "dense" if n <= DENSE_MAX else "lobpcg"
    scale = problem.rate_scale(p)
    tol = zero_tol * scale
    free = n - T.shape[1]
    nev = min(nev, free)
    if method == "dense":
        mu, vec, asym = _eig_dense(problem, y, p, T, nev)
        n_unstable, complete = int(np.sum(mu > tol)), True
        keep = max(nev, n_unstable + 2)
        mu, vec = mu[:keep], vec[:, :keep]
    else:
        rng, asym = np.random.default_rng(seed), math.nan
        while True:
            mu, vec = _eig_lobpcg(problem, y, p, T, nev, guess, rng)
            mu, vec = mu[:nev], vec[:, :nev]
            complete = bool(mu[-1] <= tol) or nev >= free
            if complete or 2 * nev > free // 5:
                break
            nev, guess = 2 * nev, vec
        n_unstable = int(np.sum(mu > tol))
    res = max(
        float(np.linalg.norm(problem.jvp(y, p, vec[:, i]) - mu[i] * vec[:, i]))
        for i in range(vec.shape[1])
    )
    sym = [float(np.linalg.norm(problem.jvp(y, p, T[:, i]))) / scale for i in range(T.shape[1])]
    broken = _broken_symmetries(problem, y, p, names)
    return Stability(
        eigenvalues=mu,
        n_unstable=n_unstable,
        symmetry_modes=names,
        symmetry_residuals=sym,
        zero_tol=tol,
        method=method,
        residual=res / scale,
        complete=complete,
        vectors=vec,
        asymmetry=asym,
        broken_symmetries=broken,
    )


def _broken_symmetries(problem, y, p, exact: list[str]) -> dict[str, dict[str, float]]:
    r"""Symmetries of the surface that the discretisation does not keep exactly, at y:
    the Rayleigh quotient :math:`t \cdot J t / a_c` and :math:`|J t| / a_c` of their
    normalised direction (not excluded from the eigenvalues: it is no eigenvector)."""
    out = {}
    scale = problem.rate_scale(p)
    for name, g in symmetry_generators(problem.basis, problem.space.unpack(y)):
        t = problem.space.pack(g)
        nt = float(np.linalg.norm(t))
        if name in exact or nt <= 1e-8 * max(float(np.linalg.norm(y)), 1e-300):
            continue
        t /= nt
        jt = problem.jvp(y, p, t)
        out[name] = {
            "rayleigh": float(t @ jt) / scale,
            "residual": float(np.linalg.norm(jt)) / scale,
        }
    return out


def flat_threshold(problem: SteadyProblem, p_range: tuple[float, float]) -> dict[str, Any]:
    """Where the flat film loses stability: the largest linear rate of the domain
    crosses zero (bisection to round-off; the Jacobian at u = 0 is the linear part).
    Returns ``p`` (None: no crossing in the range) and ``stable_at_lo``,
    ``stable_at_hi``."""
    lo, hi = p_range
    f_lo, f_hi = problem.max_linear_rate(lo), problem.max_linear_rate(hi)
    out: dict[str, Any] = {"stable_at_lo": f_lo < 0, "stable_at_hi": f_hi < 0, "p": None}
    if (f_lo < 0) == (f_hi < 0):
        return out
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (problem.max_linear_rate(mid) < 0) == (f_lo < 0):
            lo = mid
        else:
            hi = mid
    out["p"] = 0.5 * (lo + hi)
    return out
