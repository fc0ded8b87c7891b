r"""The steady-state problem: the rate of a parameter family in a basis, in real coordinates.

:math:`F(y; p) = \Lambda(p)\,y + N(y; p)` with the linear part :math:`\Lambda` of
:meth:`~gsh_pypde.pde.GSHPDE.linear_rates` (diagonal in the spectral bases, a sparse
symmetric matrix on a mesh) and the nonlinear term of
:meth:`~gsh_pypde.pde.GSHPDE.make_nonlinear`, both in the real coordinates of
:class:`~.coordinates.RealSpace`. The solvers need only the rate, its Jacobian-vector
product (a central difference of N) and a preconditioner: the inverse of the shifted
linear part :math:`(\Lambda - \sigma)^{-1}`, a division in the spectral bases and a
sparse factorisation on a mesh.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ...grids.bases import SpectralBasis
from ...parameters import CurvatureExpansionWarning, GSHParameters, StiffnessRatioWarning
from ...pde import GSHPDE
from ...tools.validation import check_choice
from ..imex import blas_threads, factorize
from .coordinates import RealSpace
from .symmetries import (
    EXACT_SYMMETRY,
    equivariance_defects,
    orthonormal_generators,
    symmetry_generators,
)

__all__ = ["JVP_STEP", "ParameterFamily", "SteadyProblem"]

#: relative step of the directional finite difference of N (central differences:
#: truncation ~h^2, round-off ~1e-16/h; 1e-5 balances them near 1e-10)
JVP_STEP = 1e-5


@dataclass(frozen=True)
class ParameterFamily:
    """A one-parameter family of scenes: ``params(value) -> GSHParameters``.

    ``bounds`` is the range the factory accepts (continuation stops at its ends).
    """

    name: str
    params: Callable[[float], GSHParameters]
    bounds: tuple[float, float] = (-math.inf, math.inf)

    @classmethod
    def sigma_e(cls, base: GSHParameters) -> ParameterFamily:
        """The scene of ``base`` at other excess stresses (a is linear in Sigma_e)."""
        with warnings.catch_warnings():  # checks the inputs; the caller reports warnings
            warnings.simplefilter("ignore", CurvatureExpansionWarning)
            base.with_sigma_e(0.0 if base.sigma_e is None else base.sigma_e)
        return cls("sigma_e", base.with_sigma_e, (-1.0, 1e6))

    @classmethod
    def R_over_h(cls, base: GSHParameters) -> ParameterFamily:
        """The scene of ``base`` on other radii R/h (all curvature terms change)."""
        if base.eta is None:
            raise ValueError("continuation in R/h needs parameters built from material constants")

        def params(R: float) -> GSHParameters:
            return GSHParameters.from_dimensionless(
                eta=base.eta, nu=base.nu, R_over_h=R, sigma_e=base.sigma_e, c1=base.c1
            )

        return cls("R_over_h", params, (1.0, 1e12))

    @classmethod
    def growth_rate(cls, base: GSHParameters) -> ParameterFamily:
        r"""The scene of ``base`` (raw coefficients) at other values of
        :math:`\mu = a_c - a`, the planar linear growth rate of the fastest mode: the
        coefficient a continued so that larger values force more, as with
        :math:`\Sigma_e` (:math:`a = a_c - \mu`, the other coefficients fixed)."""
        a_c = base.a_c

        def params(mu: float) -> GSHParameters:
            return dataclasses.replace(base, a=a_c - mu)

        return cls("mu", params)

    @classmethod
    def coefficient(cls, base: GSHParameters, name: str = "a") -> ParameterFamily:
        """One raw coefficient of ``base`` varied, the others fixed (scenes given as
        coefficients, e.g. the torus of SI Fig. S2)."""
        check_choice("name", name, ("gamma0", "a", "b", "c", "Gamma1", "Gamma2"))

        def params(value: float) -> GSHParameters:
            return dataclasses.replace(base, **{name: value})

        return cls(name, params)


class SteadyProblem:
    """The rate of one parameter family in one basis, in real coordinates.

    Args:
        basis: any :class:`~gsh_pypde.grids.bases.SpectralBasis`.
        family: the parameter family (:class:`ParameterFamily`).
        dealias: dealiasing of the nonlinear term and energy (default: the basis'
            most accurate, as the time stepper).
        symmetries: False: no phase conditions (and no zero-mode exclusion).
    """

    def __init__(
        self,
        basis: SpectralBasis,
        family: ParameterFamily,
        *,
        dealias: Any = None,
        symmetries: bool = True,
    ):
        self.basis = basis
        self.family = family
        self.dealias = basis.check_dealias(basis.best_dealias() if dealias is None else dealias)
        self.space = RealSpace.from_basis(basis)
        self.symmetries = bool(symmetries)
        self._models: OrderedDict[float, dict[str, Any]] = OrderedDict()
        self.fine = basis.dealiased(self.dealias)
        self.evaluations = 0  # nonlinear-term evaluations (cost counter)
        self._defects: dict[str, float] | None = None

    @property
    def dim(self) -> int:
        return self.space.dim

    def model(self, p: float) -> dict[str, Any]:
        """Model pieces at parameter ``p`` (cached): params, eq, lam (on y: a vector of
        rates, or a sparse matrix on a mesh), N, energy, the rate scale a_c."""
        p = float(p)
        if p in self._models:
            self._models.move_to_end(p)
            return self._models[p]
        with warnings.catch_warnings():  # the scene's warnings are the caller's to report,
            warnings.simplefilter("ignore", CurvatureExpansionWarning)  # once, not per point
            warnings.simplefilter("ignore", StiffnessRatioWarning)
            params = self.family.params(p)
        eq = GSHPDE(params)
        lam = eq.linear_rates(self.basis)
        entry = {
            "params": params,
            "eq": eq,
            "lam": self.space.matrix(lam) if sp.issparse(lam) else self.space.diagonal(lam),
            "N": eq.make_nonlinear(self.basis, self.dealias),
            "energy": None,
            "rate_scale": params.a_c,
            "preconditioner": None,
        }
        self._models[p] = entry
        if len(self._models) > 8:
            self._models.popitem(last=False)
        return entry

    @property
    def sparse(self) -> bool:
        """Whether the linear part is a sparse matrix (a mesh) rather than diagonal."""
        return self.basis.eigenvalues is None

    def linear(self, v: np.ndarray, p: float) -> np.ndarray:
        """The linear part applied to v: :math:`\\Lambda v`."""
        lam = self.model(p)["lam"]
        return lam @ v if sp.issparse(lam) else lam * v

    def nonlinear(self, y: np.ndarray, p: float) -> np.ndarray:
        self.evaluations += 1
        return self.space.pack(self.model(p)["N"](self.space.unpack(y)))

    def residual(self, y: np.ndarray, p: float) -> np.ndarray:
        """The rate F(y; p) in real coordinates."""
        return self.linear(y, p) + self.nonlinear(y, p)

    def jvp(self, y: np.ndarray, p: float, v: np.ndarray) -> np.ndarray:
        """J(y; p) v: exact linear part plus a central difference of N."""
        nv = self._size(v)
        if nv == 0.0:
            return np.zeros_like(v)
        h = JVP_STEP * (1.0 + self._size(y)) / nv
        dn = (self.nonlinear(y + h * v, p) - self.nonlinear(y - h * v, p)) / (2.0 * h)
        return self.linear(v, p) + dn

    def _size(self, y: np.ndarray) -> float:
        """The size that sets the difference step of :meth:`jvp`: the rms (Euclidean norm
        of y) in the spectral bases, whose unit vectors are smooth modes; the largest
        vertex value on a mesh, whose unit vectors are spikes at one vertex (the cubic
        terms' h^2 error grows with the cube of the largest value: with the rms, a spike
        of value sqrt(V/m_j) shifted the dense Jacobian's diagonal by 1e-6 a_c on a
        492-vertex sphere, measured)."""
        if self.sparse:
            return float(np.max(np.abs(self.space.unpack(y)), initial=0.0))
        return float(np.linalg.norm(y))

    def dparam(self, y: np.ndarray, p: float) -> np.ndarray:
        """dF/dp at fixed y (central difference; one-sided at the family's bounds)."""
        lo, hi = self.family.bounds
        d = 1e-4 * max(1.0, abs(p))
        a, b = max(lo, p - d), min(hi, p + d)
        return (self.residual(y, b) - self.residual(y, a)) / (b - a)

    def rate_scale(self, p: float) -> float:
        """Natural rate scale a_c = gamma0^2/(4 gamma2) (for relative residuals)."""
        return float(self.model(p)["rate_scale"])

    def _shift(self, p: float) -> float:
        r""":math:`\sigma = \max(\max\Lambda, 0) + a_c` (above every rate, with the
        scene's :math:`a_c` as margin; on a mesh with the
        maximum of the dispersion :math:`\gamma_0^2/(4\gamma_2) - a` of the linear part's
        own coefficients, an upper bound of its largest rate: with local coefficients
        those of the equivalent sphere, not the scene's)."""
        m = self.model(p)
        if self.sparse:
            top = m["eq"].max_growth_rate(self.basis)
        else:
            top = float(np.max(m["lam"]))
        return max(top, 0.0) + self.rate_scale(p)

    def preconditioner(self, p: float) -> Callable[[np.ndarray], np.ndarray]:
        r"""``v -> (\Lambda - \sigma)^{-1} v`` with :math:`\sigma` of :meth:`_shift`
        (negative definite: the stiff modes are inverted exactly). Diagonal bases: a
        division; a mesh: a sparse Cholesky (or LU) factorisation of the symmetric
        positive definite :math:`\sigma - \Lambda`, built once per parameter value.
        Applies to vectors and to blocks of column vectors."""
        m = self.model(p)
        if m["preconditioner"] is None:
            sigma = self._shift(p)
            if self.sparse:
                eye = sp.identity(self.dim, format="csr")
                solve = factorize(sigma * eye - m["lam"])

                def inverse(v: np.ndarray) -> np.ndarray:
                    with blas_threads(1):  # one thread, like the transforms
                        return -np.asarray(solve(np.asarray(v, dtype=float)))

                m["preconditioner"] = inverse
            else:
                inv = 1.0 / (m["lam"] - sigma)
                m["preconditioner"] = lambda v: (inv if np.ndim(v) == 1 else inv[:, None]) * v
        return m["preconditioner"]

    def max_linear_rate(self, p: float) -> float:
        """The largest eigenvalue of the linear part (the flat film's leading rate): the
        largest entry on diagonal bases, shift-invert Lanczos about :meth:`_shift` on a
        mesh (the eigenvalue nearest the shift, which lies above them all)."""
        lam = self.model(p)["lam"]
        if not self.sparse:
            return float(np.max(lam))
        sigma = self._shift(p)
        pre = self.preconditioner(p)
        inv = spla.LinearOperator((self.dim, self.dim), matvec=pre, dtype=float)
        # eigenvalues 1/(mu - sigma) < 0: the largest in magnitude is the largest mu
        theta = spla.eigsh(inv, k=1, which="LM", return_eigenvectors=False)
        return float(sigma + 1.0 / theta[0])

    def symmetry_defects(self, p: float, seed: int = 3) -> dict[str, float]:
        """Equivariance defect of each symmetry (:func:`.symmetries.equivariance_defects`),
        computed once, at the first ``p``."""
        if self._defects is None:
            self._defects = equivariance_defects(self, p, seed)
        return dict(self._defects)

    def generators(
        self, y: np.ndarray, p: float | None = None, *, exact_only: bool = False
    ) -> tuple[list[str], np.ndarray]:
        """Orthonormal symmetry directions at y (columns; rank-revealing, so that a
        symmetry that leaves y invariant gives no column). ``exact_only``: only those
        the discretisation keeps exactly (defect below
        :data:`~.symmetries.EXACT_SYMMETRY`, at ``p``): the ones for phase conditions."""
        if not self.symmetries:
            return [], np.zeros((self.dim, 0))
        gens = symmetry_generators(self.basis, self.space.unpack(y))
        if exact_only and gens:
            if p is None:
                raise ValueError("exact_only needs the parameter p")
            defects = self.symmetry_defects(p)
            gens = [g for g in gens if defects.get(g[0], 1.0) < EXACT_SYMMETRY]
        return orthonormal_generators(self, y, gens)

    # -- diagnostics ----------------------------------------------------------------
    def energy(self, y: np.ndarray, p: float) -> float:
        m = self.model(p)
        if m["energy"] is None:
            m["energy"] = m["eq"].make_energy(self.basis, self.dealias)
        return float(m["energy"](self.space.unpack(y)))

    def fine_values(self, y: np.ndarray) -> np.ndarray:
        """Field values on the dealiasing grid (a finer sampling)."""
        return self.fine.backward(self.basis.pad(self.space.unpack(y), self.fine))

    def describe(self, y: np.ndarray, p: float) -> dict[str, float]:
        """U = max u - min u (of the band-limited field: :meth:`SpectralBasis.extrema`),
        u_min, u_max, mean, rms, energy density of a state."""
        u = self.fine_values(y)
        umin, umax = self.basis.extrema(self.space.unpack(y))  # of the band-limited field
        return {
            "U": umax - umin,
            "u_min": umin,
            "u_max": umax,
            "mean": float(self.fine.mean(u)),
            "rms": float(np.linalg.norm(y)),
            "energy_density": self.energy(y, p) / self.basis.volume,
        }

    def relative_residual(self, y: np.ndarray, p: float, f: np.ndarray | None = None) -> float:
        r""":math:`|F| / (a_c \max(|u|, 10^{-12}))`: the rate against the linear-rate scale
        times the amplitude (both rms over the surface)."""
        f = self.residual(y, p) if f is None else f
        return float(np.linalg.norm(f)) / (
            self.rate_scale(p) * max(float(np.linalg.norm(y)), 1e-12)
        )
