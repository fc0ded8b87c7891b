r"""Steady states of the GSH on any surface: Newton-Krylov, continuation, stability.

The steady states are the zeros of the model's rate in a basis (the same rate the time
stepper integrates, :mod:`gsh_pypde.pde`):

.. math:: F(\hat u; p) = \Lambda(p)\,\hat u + N(\hat u; p) = 0 ,

with :math:`\Lambda` = :meth:`GSHPDE.linear_rates` and :math:`N` =
:meth:`GSHPDE.make_nonlinear` of any :class:`~gsh_pypde.grids.bases.SpectralBasis`
(planar Fourier patch, sphere, torus and other surfaces of revolution, triangle meshes),
and :math:`p` a parameter of the scene (the excess stress :math:`\Sigma_e`, :math:`R/h`
or a raw coefficient). Everything here is generic over the basis: the symmetries come
from the basis itself (:meth:`~gsh_pypde.grids.bases.SpectralBasis.symmetry_generators`),
and no concrete basis is imported.

The linear part is diagonal in the spectral bases (Fourier modes, spherical harmonics,
the eigenvectors of a surface of revolution) and a sparse symmetric matrix on a mesh;
the solvers need only the rate and a preconditioner, the inverse of the shifted linear
part (a division, or a sparse factorisation on a mesh).

Modules, one concern each:

:mod:`.coordinates`
    :class:`RealSpace`: the real degrees of freedom of a basis in Parseval-scaled
    coordinates, in which the Jacobian of this gradient flow is symmetric.
:mod:`.symmetries`
    the generators of the continuous symmetries, which directions get phase
    conditions, and how exactly the discretisation keeps each symmetry.
:mod:`.problem`
    :class:`ParameterFamily` and :class:`SteadyProblem`: the rate, its Jacobian-vector
    product, the parameter derivative and the preconditioner.
:mod:`.newton_krylov`
    :func:`newton` and :func:`tangent`: bordered, preconditioned GMRES with phase
    conditions.
:mod:`.linear_stability`
    :func:`stability`: the largest eigenvalues of the symmetric Jacobian (LOBPCG or
    dense), symmetry zero modes excluded.
:mod:`.branches`
    :func:`continue_branch`: pseudo-arclength continuation, folds and branch points.
:mod:`.bloch`
    :func:`bloch_spectrum`: stability of a periodic state over the whole Brillouin
    zone (the Jacobian at each Bloch wave vector on the cell).
:mod:`.maxwell`
    :func:`maxwell_points`: where two states (branches, the flat film, the uniform
    state :func:`uniform_state`) have equal energy density.
:mod:`.refine`
    the special points, Maxwell points and Bloch limits of a traced branch again on a
    finer grid, each found locally from the interpolated coarse states.

Meshes: a triangulated surface keeps no continuous symmetry exactly (the pattern is
weakly pinned to the vertices), so there are no phase conditions and no excluded zero
modes; the would-be rotation modes of a closed surface appear as eigenvalues of the
size of the pinning.
"""

from __future__ import annotations

from .bloch import BlochSpectrum, bloch_branch, bloch_limits, bloch_spectrum
from .branches import (
    REJECT_ANGLE,
    Branch,
    BranchPoint,
    ContinuationSettings,
    SpecialPoint,
    continue_branch,
)
from .coordinates import RealSpace
from .linear_stability import (
    DENSE_MAX,
    EIGEN_METHODS,
    LOBPCG_GUARD,
    Stability,
    flat_threshold,
    stability,
)
from .maxwell import Crossing, maxwell_points, uniform_branch, uniform_state
from .newton_krylov import MAX_STEP, NewtonResult, newton, tangent
from .problem import JVP_STEP, ParameterFamily, SteadyProblem
from .refine import fine_point, refine_bloch_limit, refine_crossing, relocate, transfer
from .symmetries import EXACT_SYMMETRY, symmetry_generators

__all__ = [
    "DENSE_MAX",
    "EIGEN_METHODS",
    "EXACT_SYMMETRY",
    "JVP_STEP",
    "LOBPCG_GUARD",
    "MAX_STEP",
    "REJECT_ANGLE",
    "BlochSpectrum",
    "Branch",
    "BranchPoint",
    "ContinuationSettings",
    "Crossing",
    "NewtonResult",
    "ParameterFamily",
    "RealSpace",
    "SpecialPoint",
    "Stability",
    "SteadyProblem",
    "bloch_branch",
    "bloch_limits",
    "bloch_spectrum",
    "continue_branch",
    "fine_point",
    "flat_threshold",
    "maxwell_points",
    "newton",
    "refine_bloch_limit",
    "refine_crossing",
    "relocate",
    "stability",
    "symmetry_generators",
    "tangent",
    "transfer",
    "uniform_branch",
    "uniform_state",
]
