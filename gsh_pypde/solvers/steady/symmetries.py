r"""Continuous symmetries of a steady state: generators, phase-condition directions, checks.

Each basis supplies the generators of the continuous symmetries of its surface
(:meth:`~gsh_pypde.grids.bases.SpectralBasis.symmetry_generators`: translations of a
periodic patch, rotations of a sphere, the rotation of a surface of revolution about its
axis; none on a mesh, which breaks them all). They make the Jacobian singular on their
orbit; the solver fixes the ones the discretisation keeps exactly by phase conditions
(:mod:`.newton_krylov`) and excludes them from the eigenvalues (:mod:`.linear_stability`).

Whether a symmetry is exact for the discretisation is measured, not assumed
(:func:`equivariance_defects`): products evaluated without full dealiasing break it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla

from ...grids.bases import SpectralBasis

if TYPE_CHECKING:
    from .problem import SteadyProblem

__all__ = [
    "EXACT_SYMMETRY",
    "equivariance_defects",
    "orthonormal_generators",
    "symmetry_generators",
]

#: a symmetry whose equivariance defect (:func:`equivariance_defects`) is below this is
#: exact for the discretisation and fixed by a phase condition
EXACT_SYMMETRY = 1e-8


def symmetry_generators(basis: SpectralBasis, coeffs: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Generators ``(name, coefficients)`` of the surface's continuous symmetries at a
    state, as the basis supplies them (an empty list where it has none)."""
    return basis.symmetry_generators(coeffs)


def equivariance_defects(problem: SteadyProblem, p: float, seed: int = 3) -> dict[str, float]:
    r"""How exactly the discretisation keeps each continuous symmetry: the relative
    defect :math:`|N'(u)\,Lu - L N(u)| / |L N(u)|` of the equivariance of the nonlinear
    term on a smooth random state of rms 1 (:math:`L` the generator; the linear part
    commutes with it in every basis that has generators).

    Products evaluated without full dealiasing break the continuous symmetries (the
    torus basis evaluates them on its grid). Measured: 1e-10 on a patch and a sphere
    with dealias "2" (the finite-difference Jacobian's error); patch "3/2" 1e-6 to
    2e-5, "none" 3e-2 to 0.1; sphere "3/2" and "none" 0.3 to 0.9; torus 1.1.
    """
    space, basis = problem.space, problem.basis
    if not symmetry_generators(basis, space.unpack(np.zeros(problem.dim))):
        return {}  # no generators (a mesh): nothing to measure
    rng = np.random.default_rng(seed)
    y = rng.standard_normal(problem.dim)
    lam = problem.model(p)["lam"]
    if isinstance(lam, np.ndarray):  # smooth: damp the stiff modes
        y /= 1.0 + np.abs(lam) / problem.rate_scale(p)
    y /= np.linalg.norm(y)
    gens = symmetry_generators(basis, space.unpack(y))
    n_coef = space.unpack(problem.nonlinear(y, p))
    out = {}
    for name, g in gens:
        lu = space.pack(g)
        lhs = problem.jvp(y, p, lu) - problem.linear(lu, p)
        rhs = space.pack(dict(symmetry_generators(basis, n_coef))[name])
        out[name] = float(np.linalg.norm(lhs - rhs) / max(np.linalg.norm(rhs), 1e-300))
    return out


def orthonormal_generators(
    problem: SteadyProblem, y: np.ndarray, gens: list[tuple[str, np.ndarray]]
) -> tuple[list[str], np.ndarray]:
    """Orthonormal columns spanning the generators' directions at y (rank-revealing QR,
    so that a symmetry that leaves y invariant gives no column), with their names."""
    empty: tuple[list[str], np.ndarray] = ([], np.zeros((problem.dim, 0)))
    if not gens:
        return empty
    names = [g[0] for g in gens]
    mat = np.column_stack([problem.space.pack(g[1]) for g in gens])
    norms = np.linalg.norm(mat, axis=0)
    scale = max(float(np.linalg.norm(y)), 1e-300)
    ok = norms > 1e-8 * scale
    if not np.any(ok):
        return empty
    mat, names = mat[:, ok], [n for n, k in zip(names, ok, strict=True) if k]
    q, r, perm = sla.qr(mat, mode="economic", pivoting=True)
    d = np.abs(np.diag(r))
    rank = int(np.sum(d > 1e-8 * d[0]))
    return [names[i] for i in perm[:rank]], q[:, :rank]
