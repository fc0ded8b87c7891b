r"""Steady states of the GSH on any surface: Newton-Krylov, continuation, stability.

The steady states are the zeros of the model's rate in a basis (the same rate the time
stepper integrates, :mod:`gsh_pypde.pde`):

.. math:: F(\hat u; p) = \Lambda(p)\,\hat u + N(\hat u; p) = 0 ,

with :math:`\Lambda` = :meth:`GSHPDE.linear_rates` and :math:`N` =
:meth:`GSHPDE.make_nonlinear` of any :class:`~gsh_pypde.grids.bases.SpectralBasis`
(planar Fourier patch, sphere, torus), and :math:`p` a parameter of the scene (the
excess stress :math:`\Sigma_e`, or :math:`R/h`). Everything here is generic over the
basis; nothing is specific to one surface except the list of its symmetries.

Real coordinates (:class:`RealSpace`)
    Coefficients are complex and partly redundant (the Hermitian plane of a real FFT,
    the imaginary part of the :math:`m = 0` harmonics). The retained real degrees of
    freedom are found from the basis' own projection ``forward(backward(.))`` and scaled
    by the Parseval weights of ``basis.norm``, so that the Euclidean inner product of the
    real vector :math:`y` is the mean of :math:`u v` over the surface. In these
    coordinates the Jacobian :math:`J = \Lambda + N'(\hat u)` of this gradient flow is a
    symmetric matrix (exactly so where the discrete rate is the gradient of the
    discrete energy, see :mod:`gsh_pypde.pde`).

Newton-Krylov (:func:`newton`)
    GMRES on :math:`J` applied matrix-free (a central difference of :math:`N`, exact up
    to :math:`O(h^2)` for this cubic nonlinearity), right-preconditioned by the inverse
    of the shifted linear part :math:`(\Lambda - \sigma)^{-1}`, which is diagonal in
    every basis and removes the stiffness of :math:`\gamma_2\Delta^2`. The continuous
    symmetries (translations of a periodic patch, rotations of a sphere, the rotation of
    a torus about its axis; :func:`symmetry_generators`) make :math:`J` singular on
    their orbit: they are fixed by phase conditions :math:`\langle t_i, y - y_{ref}
    \rangle = 0` with Lagrange multipliers (a bordered system), :math:`t_i` the
    generators at the reference state.

Pseudo-arclength continuation (:func:`continue_branch`)
    Keller's method: tangent predictor, corrector on the hyperplane orthogonal to the
    tangent (one bordered GMRES system with the parameter derivative :math:`F_p` and the
    phase conditions), adaptive step length, folds followed. A branch ends at the end of
    the parameter range, on the flat film, after ``max_steps`` or when the corrector
    fails at the smallest step (status ``"lost"`` with the reason).

Stability (:func:`stability`)
    The largest eigenvalues of the symmetric :math:`J` by LOBPCG on a LinearOperator
    with the same diagonal preconditioner, warm-started from the previous point of a
    branch, with the symmetry zero modes excluded as constraints (their residuals
    :math:`|J t_i|` are reported as a check), or all of them from the assembled matrix
    (``method="dense"``, small problems and tests). Folds (sign change of the tangent's
    parameter component) and branch points (an eigenvalue crossing zero without a fold)
    are detected between points and located by bisection on the arclength.

What a finite domain admits: the stability of a state is that against the
perturbations the domain holds. On a periodic cell these are the wave vectors of its
reciprocal lattice; a larger cell admits more (long-wave modulations, other
orientations): see :mod:`gsh_pypde.workflows.continuation`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
import warnings
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from ..grids.bases import SpectralBasis
from ..grids.fourier import FourierBasis
from ..grids.revolution import RevolutionBasis
from ..grids.sphere_basis import SphereBasis
from ..parameters import CurvatureExpansionWarning, GSHParameters, StiffnessRatioWarning
from ..pde import GSHPDE
from ..tools.validation import check_choice, check_int, check_positive

__all__ = [
    "Branch",
    "BranchPoint",
    "ContinuationSettings",
    "NewtonResult",
    "ParameterFamily",
    "RealSpace",
    "SpecialPoint",
    "Stability",
    "SteadyProblem",
    "continue_branch",
    "newton",
    "register_symmetries",
    "stability",
    "symmetry_generators",
    "tangent",
]

_logger = logging.getLogger(__name__)

#: relative step of the directional finite difference of N (central differences:
#: truncation ~h^2, round-off ~1e-16/h; 1e-5 balances them near 1e-10)
JVP_STEP = 1e-5
#: a symmetry whose equivariance defect (SteadyProblem.symmetry_defects) is below this
#: is exact for the discretisation and fixed by a phase condition
EXACT_SYMMETRY = 1e-8
#: largest Newton step relative to the state's rms amplitude (or 1 h)
MAX_STEP = 0.5
#: relative round-off level below which a projection component counts as zero
_PROBE_TOL = 1e-9


# ---------------------------------------------------------------------- real coordinates
def _to_components(c: np.ndarray) -> np.ndarray:
    if np.iscomplexobj(c):
        return np.concatenate([c.real.ravel(), c.imag.ravel()])
    return np.asarray(c, dtype=float).ravel()


class RealSpace:
    r"""The real degrees of freedom of a basis, in Parseval-scaled coordinates.

    ``pack(coeffs) -> y`` and ``unpack(y) -> coeffs`` are linear, ``unpack(pack(c)) ==
    c`` for every ``c`` in the range of the basis' projection, and
    ``y @ y == basis.norm(coeffs)**2`` (the mean square of the field). Built by probing
    the basis (:meth:`from_basis`): the Parseval weight of every coefficient from
    ``basis.norm``, and the structure of the projection ``forward(backward(.))`` from
    two random vectors: every real component is kept (identity), dropped (mapped to
    zero) or paired with one other as :math:`(c_j \pm c_{j'})/2` (the Hermitian
    redundancy of real transforms). A basis whose projection is not of that form is
    refused with a ValueError.
    """

    def __init__(
        self,
        basis: SpectralBasis,
        template: np.ndarray,
        weights: np.ndarray,
        keep: np.ndarray,
        partner: np.ndarray,
        sign: np.ndarray,
    ):
        self.basis = basis
        self.coeff_shape = template.shape
        self.is_complex = bool(np.iscomplexobj(template))
        self.dtype = template.dtype
        self._ncoef = template.size
        self.keep = keep  # indices of the represented components
        self.partner = partner  # partner component of each kept one, or -1
        self.sign = sign
        self._has_partner = partner >= 0
        w = weights[keep] + np.where(self._has_partner, weights[np.maximum(partner, 0)], 0.0)
        self.scale = np.sqrt(w)
        self.dim = int(keep.size)
        self._ncomp = weights.size

    @classmethod
    def from_basis(cls, basis: SpectralBasis, *, seed: int = 12345) -> RealSpace:
        """Probe ``basis`` (module docstring); cached on the basis object."""
        cached = getattr(basis, "_gsh_real_space", None)
        if isinstance(cached, RealSpace):
            return cached
        template = basis.forward(np.zeros(basis.shape))
        weights = _component_weights(basis, template)
        keep, partner, sign = _projection_structure(basis, template, weights, seed)
        space = cls(basis, template, weights, keep, partner, sign)
        try:
            basis._gsh_real_space = space  # type: ignore[attr-defined]
        except AttributeError:  # pragma: no cover - slotted bases
            pass
        return space

    def components_to_coeffs(self, comps: np.ndarray) -> np.ndarray:
        if self.is_complex:
            n = self._ncoef
            return (comps[:n] + 1j * comps[n:]).reshape(self.coeff_shape)
        return comps.reshape(self.coeff_shape).astype(self.dtype, copy=False)

    def pack(self, coeffs: np.ndarray) -> np.ndarray:
        """Coefficients -> real vector y (the representative of each pair)."""
        return _to_components(coeffs)[self.keep] * self.scale

    def unpack(self, y: np.ndarray) -> np.ndarray:
        """Real vector y -> coefficients (partners filled in)."""
        comps = np.zeros(self._ncomp)
        x = np.asarray(y, dtype=float) / self.scale
        comps[self.keep] = x
        hp = self._has_partner
        comps[self.partner[hp]] = self.sign[hp] * x[hp]
        return self.components_to_coeffs(comps)

    def values(self, y: np.ndarray) -> np.ndarray:
        """Grid values of the field with real coordinates y."""
        return self.basis.backward(self.unpack(y))

    def diagonal(self, per_coefficient: np.ndarray) -> np.ndarray:
        """A real per-coefficient factor (e.g. the linear rates) as a vector on y."""
        d = np.asarray(per_coefficient, dtype=float).ravel()
        if self.is_complex:
            d = np.concatenate([d, d])
        return d[self.keep]


def _component_weights(basis: SpectralBasis, template: np.ndarray) -> np.ndarray:
    """Parseval weight of every real component: ``norm(e_j)**2`` (real and imaginary
    parts of a coefficient share it; checked on a random vector)."""
    e = np.zeros_like(template)
    flat = e.reshape(-1)
    w = np.empty(template.size)
    for j in range(template.size):
        flat[j] = 1.0
        w[j] = basis.norm(e) ** 2
        flat[j] = 0.0
    rng = np.random.default_rng(7)
    trial = rng.standard_normal(template.shape)
    if np.iscomplexobj(template):
        trial = trial + 1j * rng.standard_normal(template.shape)
    if not math.isclose(
        float(np.sum(w * np.abs(trial.ravel()) ** 2)), basis.norm(trial) ** 2, rel_tol=1e-10
    ):
        raise ValueError(f"{type(basis).__name__}.norm is not a weighted sum of |c|^2")
    return np.concatenate([w, w]) if np.iscomplexobj(template) else w


def _project(basis: SpectralBasis, comps: np.ndarray, template: np.ndarray) -> np.ndarray:
    if np.iscomplexobj(template):
        n = template.size
        c = (comps[:n] + 1j * comps[n:]).reshape(template.shape)
    else:
        c = comps.reshape(template.shape)
    return _to_components(basis.forward(basis.backward(c)))


def _projection_structure(basis, template, weights, seed):
    """Kept components, their partners (or -1) and signs, from two probes of P."""
    rng = np.random.default_rng(seed)
    live = weights > 0
    r = rng.standard_normal(weights.size) * live
    pr = _project(basis, r, template)
    tol = _PROBE_TOL * float(np.max(np.abs(r)))
    free = live & (np.abs(pr - r) <= tol)
    dead = ~free & (np.abs(pr) <= tol)
    paired = np.flatnonzero(~free & ~dead)
    order = paired[np.argsort(np.abs(pr[paired]), kind="stable")]
    partner = np.full(weights.size, -1)
    sign = np.zeros(weights.size)
    for i in range(0, order.size - 1, 2):
        j, k = order[i], order[i + 1]
        s = float(np.sign(pr[j] * pr[k]))
        if abs(0.5 * (r[j] + s * r[k]) - pr[j]) > tol:
            raise ValueError(f"{type(basis).__name__}: projection not of the supported form")
        lo, hi = min(j, k), max(j, k)
        partner[lo], sign[lo] = hi, s
    if order.size % 2:
        raise ValueError(f"{type(basis).__name__}: unpaired redundant component")
    keep = np.flatnonzero(free | (partner >= 0))
    # verify on a second probe that P is exactly this structure
    r2 = rng.standard_normal(weights.size) * live
    expect = np.zeros_like(r2)
    expect[free] = r2[free]
    lo = np.flatnonzero(partner >= 0)
    hi, s = partner[lo], sign[lo]
    expect[lo] = 0.5 * (r2[lo] + s * r2[hi])
    expect[hi] = s * expect[lo]
    if np.max(np.abs(_project(basis, r2, template) - expect)) > tol * 10:
        raise ValueError(f"{type(basis).__name__}: projection not of the supported form")
    return keep, partner[keep], sign[keep]


# ---------------------------------------------------------------------- symmetries
SymmetryFunction = Callable[[Any, np.ndarray], list[tuple[str, np.ndarray]]]
_SYMMETRIES: dict[type, SymmetryFunction] = {}


def register_symmetries(basis_class: type) -> Callable[[SymmetryFunction], SymmetryFunction]:
    """Decorator registering ``f(basis, coeffs) -> [(name, coeffs of the generator)]``,
    the infinitesimal continuous symmetries of the surface acting on a state."""

    def decorator(func: SymmetryFunction) -> SymmetryFunction:
        _SYMMETRIES[basis_class] = func
        return func

    return decorator


def symmetry_generators(basis: SpectralBasis, coeffs: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Generators of the surface's continuous symmetries at a state (searched along the
    basis' class MRO); an empty list, with a warning, for a basis with none registered."""
    for cls in type(basis).__mro__:
        if cls in _SYMMETRIES:
            return _SYMMETRIES[cls](basis, coeffs)
    _logger.warning("no symmetries registered for %s: no phase conditions", type(basis).__name__)
    return []


@register_symmetries(FourierBasis)
def _translations(basis: FourierBasis, coeffs: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """d/dx_i of a periodic field: i k_i c (one per axis)."""
    out = []
    ndim = len(basis.shape)
    for i, (n, length) in enumerate(zip(basis.shape, basis.lengths, strict=True)):
        m = np.arange(n // 2 + 1, dtype=float) if i == ndim - 1 else np.fft.fftfreq(n, 1.0 / n)
        if n % 2 == 0:
            m[n // 2] = 0.0  # the (dropped) Nyquist mode
        shape = [1] * ndim
        shape[i] = m.size
        k = (2 * np.pi / length) * m.reshape(shape)
        out.append((f"translation x{i + 1}", 1j * k * coeffs))
    return out


@register_symmetries(SphereBasis)
def _rotations(basis: SphereBasis, coeffs: np.ndarray) -> list[tuple[str, np.ndarray]]:
    r"""Rotations of the sphere: :math:`\partial_\phi u = i m a_{lm}` about z and
    :math:`\tfrac{i}{2}(L_+ + L_-)u`, :math:`\tfrac12(L_+ - L_-)u` about x and y, with
    :math:`L_\pm Y_{lm} = \sqrt{(l \mp m)(l \pm m + 1)}\,Y_{l,m\pm1}` (Condon-Shortley;
    :math:`a_{l,-1} = -\bar a_{l1}` for a real field)."""
    ell = np.asarray(basis.sht.ell)
    m = np.asarray(basis.sht.m)
    a = np.asarray(coeffs)
    L = basis.lmax

    def idx(l_: np.ndarray, m_: np.ndarray) -> np.ndarray:
        return m_ * (2 * L + 1 - m_) // 2 + l_

    up = np.zeros_like(a)  # L_+ u
    down = np.zeros_like(a)  # L_- u
    s1 = m >= 1
    up[s1] = np.sqrt((ell[s1] - m[s1] + 1.0) * (ell[s1] + m[s1])) * a[idx(ell[s1], m[s1] - 1)]
    s0 = (m == 0) & (ell >= 1)  # a_{l,-1} = -conj(a_{l,1})
    up[s0] = -np.sqrt(ell[s0] * (ell[s0] + 1.0)) * np.conj(a[idx(ell[s0], np.ones_like(m[s0]))])
    sd = m + 1 <= ell
    down[sd] = np.sqrt((ell[sd] + m[sd] + 1.0) * (ell[sd] - m[sd])) * a[idx(ell[sd], m[sd] + 1)]
    return [
        ("rotation x", 0.5j * (up + down)),
        ("rotation y", 0.5 * (up - down)),
        ("rotation z", 1j * m * a),
    ]


@register_symmetries(RevolutionBasis)
def _axial_rotation(basis: RevolutionBasis, coeffs: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Rotation about the axis of a surface of revolution: d/dtheta1 = i m c."""
    m = np.asarray(basis.grid.wavenumbers1, dtype=float)[:, None]
    return [("rotation about the axis", 1j * m * coeffs)]


# ---------------------------------------------------------------------- the problem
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
        """Model pieces at parameter ``p`` (cached): params, eq, lam (on y), N, energy."""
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
            "lam": self.space.diagonal(lam),
            "N": eq.make_nonlinear(self.basis, self.dealias),
            "energy": None,
            "rate_scale": params.a_c,
        }
        self._models[p] = entry
        if len(self._models) > 8:
            self._models.popitem(last=False)
        return entry

    def nonlinear(self, y: np.ndarray, p: float) -> np.ndarray:
        self.evaluations += 1
        return self.space.pack(self.model(p)["N"](self.space.unpack(y)))

    def residual(self, y: np.ndarray, p: float) -> np.ndarray:
        """The rate F(y; p) in real coordinates."""
        return self.model(p)["lam"] * y + self.nonlinear(y, p)

    def jvp(self, y: np.ndarray, p: float, v: np.ndarray) -> np.ndarray:
        """J(y; p) v: exact linear part plus a central difference of N."""
        nv = float(np.linalg.norm(v))
        if nv == 0.0:
            return np.zeros_like(v)
        h = JVP_STEP * (1.0 + float(np.linalg.norm(y))) / nv
        dn = (self.nonlinear(y + h * v, p) - self.nonlinear(y - h * v, p)) / (2.0 * h)
        return self.model(p)["lam"] * v + dn

    def dparam(self, y: np.ndarray, p: float) -> np.ndarray:
        """dF/dp at fixed y (central difference; one-sided at the family's bounds)."""
        lo, hi = self.family.bounds
        d = 1e-4 * max(1.0, abs(p))
        a, b = max(lo, p - d), min(hi, p + d)
        return (self.residual(y, b) - self.residual(y, a)) / (b - a)

    def rate_scale(self, p: float) -> float:
        """Natural rate scale a_c = gamma0^2/(4 gamma2) (for relative residuals)."""
        return float(self.model(p)["rate_scale"])

    def preconditioner(self, p: float) -> np.ndarray:
        r"""Diagonal :math:`(\Lambda - \sigma)^{-1}` with :math:`\sigma = \max\Lambda + a_c`
        (negative definite: the stiff modes are inverted exactly)."""
        lam = self.model(p)["lam"]
        sigma = max(float(np.max(lam)), 0.0) + self.rate_scale(p)
        return 1.0 / (lam - sigma)

    def symmetry_defects(self, p: float, seed: int = 3) -> dict[str, float]:
        r"""How exactly the discretisation keeps each continuous symmetry: the relative
        defect :math:`|N'(u)\,Lu - L N(u)| / |L N(u)|` of the equivariance of the
        nonlinear term on a smooth random state of rms 1 (:math:`L` the generator; the
        linear part commutes with it in every basis). Computed once, at the first ``p``.

        Products evaluated without full dealiasing break the continuous symmetries (the
        torus basis evaluates them on its grid). Measured: 1e-10 on a patch and a sphere
        with dealias "2" (the finite-difference Jacobian's error); patch "3/2" 1e-6 to
        2e-5, "none" 3e-2 to 0.1; sphere "3/2" and "none" 0.3 to 0.9; torus 1.1.
        """
        if self._defects is None:
            rng = np.random.default_rng(seed)
            lam = self.model(p)["lam"]
            y = rng.standard_normal(self.dim) / (1.0 + np.abs(lam) / self.rate_scale(p))
            y /= np.linalg.norm(y)
            gens = symmetry_generators(self.basis, self.space.unpack(y))
            n_coef = self.space.unpack(self.nonlinear(y, p))
            out = {}
            for name, g in gens:
                lu = self.space.pack(g)
                lhs = self.jvp(y, p, lu) - self.model(p)["lam"] * lu
                rhs = self.space.pack(dict(symmetry_generators(self.basis, n_coef))[name])
                out[name] = float(np.linalg.norm(lhs - rhs) / max(np.linalg.norm(rhs), 1e-300))
            self._defects = out
        return dict(self._defects)

    def generators(
        self, y: np.ndarray, p: float | None = None, *, exact_only: bool = False
    ) -> tuple[list[str], np.ndarray]:
        """Orthonormal symmetry directions at y (columns; rank-revealing, so that a
        symmetry that leaves y invariant gives no column). ``exact_only``: only those
        the discretisation keeps exactly (defect below :data:`EXACT_SYMMETRY`, at ``p``):
        the ones for phase conditions."""
        if not self.symmetries:
            return [], np.zeros((self.dim, 0))
        gens = symmetry_generators(self.basis, self.space.unpack(y))
        if exact_only:
            if p is None:
                raise ValueError("exact_only needs the parameter p")
            defects = self.symmetry_defects(p)
            gens = [g for g in gens if defects.get(g[0], 1.0) < EXACT_SYMMETRY]
        if not gens:
            return [], np.zeros((self.dim, 0))
        names = [g[0] for g in gens]
        mat = np.column_stack([self.space.pack(g[1]) for g in gens])
        norms = np.linalg.norm(mat, axis=0)
        scale = max(float(np.linalg.norm(y)), 1e-300)
        ok = norms > 1e-8 * scale
        if not np.any(ok):
            return [], np.zeros((self.dim, 0))
        mat, names = mat[:, ok], [n for n, k in zip(names, ok, strict=True) if k]
        q, r, perm = sla.qr(mat, mode="economic", pivoting=True)
        d = np.abs(np.diag(r))
        rank = int(np.sum(d > 1e-8 * d[0]))
        return [names[i] for i in perm[:rank]], q[:, :rank]

    # -- diagnostics ----------------------------------------------------------------
    def energy(self, y: np.ndarray, p: float) -> float:
        m = self.model(p)
        if m["energy"] is None:
            m["energy"] = m["eq"].make_energy(self.basis, self.dealias)
        return float(m["energy"](self.space.unpack(y)))

    def fine_values(self, y: np.ndarray) -> np.ndarray:
        """Field values on the dealiasing grid (a finer sampling for max and min)."""
        return self.fine.backward(self.basis.pad(self.space.unpack(y), self.fine))

    def describe(self, y: np.ndarray, p: float) -> dict[str, float]:
        """U = max u - min u, u_min, u_max, mean, rms, energy density of a state."""
        u = self.fine_values(y)
        umin, umax = float(np.min(u)), float(np.max(u))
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


# ---------------------------------------------------------------------- bordered systems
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
    pre = np.ones(n + q + m)
    pre[:n] = -problem.preconditioner(p)  # positive: a scaling, not a sign flip
    if q:
        pre[n] = 1.0 / max(float(np.linalg.norm(border.fp)), 1e-300)

    def matvec(x: np.ndarray) -> np.ndarray:
        x = pre * np.asarray(x).ravel()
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
    return pre * z, count[0]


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


# ---------------------------------------------------------------------- stability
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
    minv = problem.preconditioner(p)  # negative diagonal
    op = spla.LinearOperator((n, n), matvec=lambda v: -problem.jvp(y, p, np.ravel(v)), dtype=float)
    prec = spla.LinearOperator((n, n), matvec=lambda v: -minv * np.ravel(v), dtype=float)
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


# ---------------------------------------------------------------------- continuation
@dataclass
class ContinuationSettings:
    """Step control and tests of :func:`continue_branch`.

    Args:
        ds, ds_min, ds_max: initial, smallest and largest arclength step, in the norm
            :math:`\\sqrt{|\\Delta y|^2 + \\Delta p^2}` (rms amplitude in h and the
            parameter's units).
        max_steps: accepted steps before the branch ends with status ``"max steps"``.
        newton_tol, newton_max_iter: corrector (see :func:`newton`).
        target_iterations: the step grows when the corrector needs fewer Newton steps,
            and shrinks when it needs more.
        max_angle: the step shrinks when the tangent turns more than this in one step
            (radians; more points where the branch bends, e.g. at folds).
        stability: compute the eigenvalues at every point (needed for branch points).
        nev, eig_method, zero_tol: see :func:`stability`.
        locate: locate folds and branch points by bisection.
        locate_steps: bisection steps (the bracket shrinks by 2 per step).
        flat_tol: the branch has reached the flat film when the rms amplitude falls
            below this (units of h).
    """

    ds: float = 0.05
    ds_min: float = 1e-5
    ds_max: float = 0.5
    max_steps: int = 400
    newton_tol: float = 1e-9
    newton_max_iter: int = 8
    target_iterations: int = 3
    max_angle: float = 0.15
    stability: bool = True
    nev: int = 8
    eig_method: str = "auto"
    zero_tol: float = 1e-7
    locate: bool = True
    locate_steps: int = 6
    flat_tol: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("ds", "ds_min", "ds_max", "newton_tol", "zero_tol", "flat_tol", "max_angle"):
            check_positive(name, getattr(self, name))
        if not self.ds_min <= self.ds <= self.ds_max:
            raise ValueError(
                f"need ds_min <= ds <= ds_max, got {self.ds_min:g}, {self.ds:g}, {self.ds_max:g}"
            )
        check_int("max_steps", self.max_steps, minimum=1)
        check_int("newton_max_iter", self.newton_max_iter, minimum=1)
        check_int("locate_steps", self.locate_steps, minimum=0)
        check_choice("eig_method", self.eig_method, EIGEN_METHODS)


@dataclass
class BranchPoint:
    """An accepted point of a branch: the state (real coordinates), its description
    (:meth:`SteadyProblem.describe`), the corrector's residual, the tangent's parameter
    component and the stability."""

    p: float
    y: np.ndarray = field(repr=False)
    info: dict[str, float]
    residual: float
    newton_iterations: int
    tangent_p: float
    stability: Stability | None = None
    tangent_y: np.ndarray | None = field(default=None, repr=False)

    @property
    def n_unstable(self) -> int | None:
        return None if self.stability is None else self.stability.n_unstable


@dataclass
class SpecialPoint:
    """A fold, branch point, the flat film or an end of a branch.

    ``kind``: ``"fold"``, ``"branch point"``, ``"flat"`` (the branch meets u = 0) or
    ``"end"``; ``index``: the branch point it follows; ``located``: bisection converged
    (``bracket`` is the final arclength bracket).
    """

    kind: str
    p: float
    U: float
    index: int
    point: BranchPoint | None = field(default=None, repr=False)
    located: bool = False
    bracket: float = math.nan
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        out = {
            "kind": self.kind,
            "p": self.p,
            "U": self.U,
            "index": self.index,
            "located": self.located,
            "bracket": self.bracket,
            "note": self.note,
        }
        if self.point is not None:
            out["residual"] = self.point.residual
            out["info"] = self.point.info
            if self.point.stability is not None:
                out["n_unstable"] = self.point.stability.n_unstable
                out["eigenvalues"] = self.point.stability.eigenvalues[:4].tolist()
        return out


@dataclass
class Branch:
    """A computed branch: accepted points in order, special points, why it ended."""

    name: str
    parameter: str
    points: list[BranchPoint] = field(default_factory=list)
    special: list[SpecialPoint] = field(default_factory=list)
    status: str = "running"
    message: str = ""
    wall_time: float = 0.0
    evaluations: int = 0

    def arrays(self) -> dict[str, np.ndarray]:
        """Per-point arrays: p, U, u_min, u_max, mean, energy_density, residual,
        n_unstable (-1 if not computed), stable, leading eigenvalue."""
        pts = self.points
        get = lambda k: np.array([q.info[k] for q in pts])  # noqa: E731
        n_un = np.array([-1 if q.stability is None else q.stability.n_unstable for q in pts])
        lead = np.array(
            [math.nan if q.stability is None else float(q.stability.eigenvalues[0]) for q in pts]
        )
        return {
            "p": np.array([q.p for q in pts]),
            "U": get("U"),
            "u_min": get("u_min"),
            "u_max": get("u_max"),
            "mean": get("mean"),
            "energy_density": get("energy_density"),
            "residual": np.array([q.residual for q in pts]),
            "n_unstable": n_un,
            "stable": n_un == 0,
            "leading_eigenvalue": lead,
        }


def _make_point(problem, y, p, res, tau, stab) -> BranchPoint:
    return BranchPoint(
        p=float(p),
        y=y,
        info=problem.describe(y, p),
        residual=res,
        newton_iterations=0,
        tangent_p=float(tau[1]),
        stability=stab,
        tangent_y=tau[0],
    )


def _stab(problem, y, p, settings, prev: Stability | None = None) -> Stability | None:
    """Stability at a new point, warm-started from the previous point's eigenvectors and
    with at least three more eigenvalues than it had unstable ones."""
    if not settings.stability:
        return None
    nev = settings.nev if prev is None else max(settings.nev, prev.n_unstable + 3)
    return stability(
        problem,
        y,
        p,
        nev=nev,
        method=settings.eig_method,
        guess=None if prev is None else prev.vectors,
        zero_tol=settings.zero_tol,
    )


def _corrector(problem, pt: BranchPoint, s: float, settings, *, p_fixed: float | None = None):
    """Correct the predictor ``pt + s * tangent`` (on the arclength hyperplane, or at the
    fixed parameter ``p_fixed``). Returns the NewtonResult and the predicted point."""
    tau_y, tau_p = pt.tangent_y, pt.tangent_p
    y_pred, p_pred = pt.y + s * tau_y, pt.p + s * tau_p
    _, T = problem.generators(pt.y, pt.p, exact_only=True)
    arc = None if p_fixed is not None else _Arc(tau_y, tau_p, y_pred, p_pred)
    res = _newton_core(
        problem,
        y_pred,
        p_fixed if p_fixed is not None else p_pred,
        T=T,
        y_ref=pt.y,
        arc=arc,
        tol=settings.newton_tol,
        max_iter=settings.newton_max_iter,
    )
    return res, (y_pred, p_pred)


def _accept(
    problem, pt: BranchPoint, res: NewtonResult, settings, *, with_stability: bool = True
) -> BranchPoint:
    _, T = problem.generators(res.y, res.p, exact_only=True)
    tau = tangent(problem, res.y, res.p, T, prev=(pt.tangent_y, pt.tangent_p))
    stab = _stab(problem, res.y, res.p, settings, pt.stability) if with_stability else None
    new = _make_point(problem, res.y, res.p, res.residual, tau, stab)
    new.newton_iterations = res.iterations
    return new


def _indicator(kind: str, pt: BranchPoint, index: int) -> float:
    if kind == "fold":
        return pt.tangent_p
    assert pt.stability is not None
    mu = pt.stability.eigenvalues
    return float(mu[index]) if index < mu.size else -math.inf


def _locate(
    problem, pt: BranchPoint, new: BranchPoint, s: float, kind: str, index: int, settings
) -> tuple[BranchPoint, float, float, bool, float]:
    """Bisection on the arclength step in (0, s) for a sign change of the indicator
    (the tangent's p component for a fold, eigenvalue ``index`` for a branch point),
    then linear interpolation of the indicator between the final bracket's ends.

    Returns the bracket end nearer the zero (with its stability), the interpolated
    parameter, the final bracket (in arclength), whether every bisection step converged,
    and the arclength of the returned point from ``pt``.
    """
    ends = [(0.0, pt, _indicator(kind, pt, index)), (s, new, _indicator(kind, new, index))]
    ok = True
    for _ in range(settings.locate_steps):
        mid = 0.5 * (ends[0][0] + ends[1][0])
        res, _ = _corrector(problem, pt, mid, settings)
        if not res.converged:
            ok = False
            break
        trial = _accept(problem, pt, res, settings, with_stability=kind != "fold")
        f = _indicator(kind, trial, index)
        side = 0 if np.sign(f) == np.sign(ends[0][2]) else 1
        ends[side] = (mid, trial, f)
    (s0, a, fa), (s1, b, fb) = ends
    w = fa / (fa - fb) if np.isfinite(fa - fb) and fa != fb else 0.5
    p_star = a.p + w * (b.p - a.p)
    best, s_best = (a, s0) if abs(fa) <= abs(fb) else (b, s1)
    if best.stability is None:
        best.stability = _stab(problem, best.y, best.p, settings, pt.stability)
    return best, float(p_star), s1 - s0, ok, s_best


def _detect(
    problem, prev: BranchPoint, new: BranchPoint, s: float, index: int, settings
) -> list[tuple[SpecialPoint, float]]:
    """Folds and branch points between two accepted points (located if asked), each with
    the arclength of its state from ``prev``."""
    found = []
    fold = np.sign(prev.tangent_p) != np.sign(new.tangent_p)
    n0, n1 = prev.n_unstable, new.n_unstable
    crossing = n0 is not None and n1 is not None and n0 != n1
    if fold:
        found.append(("fold", 0))
    if crossing and not (fold and abs(n1 - n0) == 1):
        found.append(("branch point", min(n0, n1)))  # the eigenvalue changing sign
    out = []
    note = "" if not crossing else f"unstable eigenvalues {n0} -> {n1}"
    for kind, j in found:
        pt, p_star, bracket, located, where = new, new.p, math.nan, False, s
        if settings.locate and settings.locate_steps:
            pt, p_star, bracket, located, where = _locate(problem, prev, new, s, kind, j, settings)
        sp = SpecialPoint(kind, p_star, pt.info["U"], index, pt, located, bracket, note)
        out.append((sp, where))
        _logger.info(
            "%s at %s = %.6g (U = %.4g h)%s",
            kind,
            problem.family.name,
            p_star,
            pt.info["U"],
            f"; {note}" if note else "",
        )
    return out


def _end_at_bound(problem, pt: BranchPoint, bound: float, settings) -> BranchPoint | None:
    """The branch point at the parameter ``bound`` (predictor to the bound, then Newton
    at fixed parameter), or None if that fails."""
    s = (bound - pt.p) / pt.tangent_p
    res, _ = _corrector(problem, pt, s, settings, p_fixed=bound)
    if not res.converged:
        return None
    return _accept(problem, pt, res, settings)


#: a step whose tangent turns more than this many times ``max_angle`` is redone smaller
REJECT_ANGLE = 3.0


def _new_step(ds: float, iterations: int, angle: float, settings: ContinuationSettings) -> float:
    """Next step: grow when the corrector was quick and the tangent turned little,
    shrink when it was slow or the tangent turned more than ``max_angle``."""
    if angle > settings.max_angle:
        ds *= max(0.3, settings.max_angle / angle)
    elif iterations <= settings.target_iterations - 1:
        ds *= 1.6
    elif iterations > settings.target_iterations + 1:
        ds *= 0.6
    return min(max(ds, settings.ds_min), settings.ds_max)


def _angle(a: BranchPoint, b: BranchPoint) -> float:
    """Angle between the tangents of two points (radians)."""
    c = float(a.tangent_y @ b.tangent_y) + a.tangent_p * b.tangent_p
    return math.acos(min(1.0, max(-1.0, c)))


def continue_branch(
    problem: SteadyProblem,
    y0: np.ndarray,
    p0: float,
    p_range: tuple[float, float],
    *,
    direction: int = 1,
    settings: ContinuationSettings | None = None,
    name: str = "branch",
    stop_check: Callable[[int], str | None] | None = None,
) -> Branch:
    """Follow a branch of steady states from ``(y0, p0)`` by pseudo-arclength continuation.

    Args:
        problem: the rate in a basis and the parameter family.
        y0: a steady state at ``p0`` (real coordinates; polished by Newton first).
        p0: its parameter value.
        p_range: (lo, hi): the branch ends where it leaves this range (at the bound).
        direction: +1 to start towards larger p, -1 towards smaller.
        settings: step control and tests (:class:`ContinuationSettings`).
        name: a label of the branch.
        stop_check: called with the step number after every step; a non-empty string
            stops the branch (status ``"interrupted"``, the reason as message).

    Returns:
        Branch: the points, the special points, and ``status`` (``"range"``: reached an
        end of ``p_range``; ``"flat"``: reached u = 0; ``"max steps"``; ``"lost"``: the
        corrector failed at ``ds_min``, with the reason; ``"interrupted"``; ``"failed"``:
        the start did not converge).
    """
    settings = settings or ContinuationSettings()
    lo, hi = (float(p_range[0]), float(p_range[1]))
    if not lo < hi:
        raise ValueError(f"p_range must be (lo, hi) with lo < hi, got {p_range!r}")
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    t0, ev0 = time.perf_counter(), problem.evaluations
    branch = Branch(name, problem.family.name)
    start = newton(problem, y0, p0, tol=settings.newton_tol, max_iter=3 * settings.newton_max_iter)
    if not start.converged:
        branch.status, branch.message = "failed", f"the start did not converge: {start.message}"
        return branch
    _, T = problem.generators(start.y, p0, exact_only=True)
    tau = tangent(problem, start.y, p0, T, prev=(np.zeros(problem.dim), float(direction)))
    pt = _make_point(
        problem, start.y, p0, start.residual, tau, _stab(problem, start.y, p0, settings)
    )
    branch.points.append(pt)
    _run_loop(problem, branch, (lo, hi), settings, stop_check)
    branch.wall_time = time.perf_counter() - t0
    branch.evaluations = problem.evaluations - ev0
    _logger.info(
        "branch %s: %d points, %s (%s) in %.3g s",
        name,
        len(branch.points),
        branch.status,
        branch.message,
        branch.wall_time,
    )
    return branch


def _run_loop(problem, branch: Branch, bounds, settings, stop_check) -> None:
    lo, hi = bounds
    ds = settings.ds
    for step in range(settings.max_steps):
        pt = branch.points[-1]
        why = stop_check(step) if stop_check is not None else None
        if why:
            branch.status, branch.message = "interrupted", why
            return
        p_pred = pt.p + ds * pt.tangent_p
        if not lo <= p_pred <= hi:
            bound = hi if p_pred > hi else lo
            end = _end_at_bound(problem, pt, bound, settings)
            if end is not None:
                _append(problem, branch, pt, end, (bound - pt.p) / pt.tangent_p, settings)
                branch.status = "range"
                branch.message = f"reached {problem.family.name} = {bound:g}"
                branch.special.append(
                    SpecialPoint("end", end.p, end.info["U"], len(branch.points) - 1, end, True)
                )
                return
            outcome = "retry"
        else:
            outcome, ds = _step(problem, branch, pt, ds, settings)
        if outcome == "done":
            return
        if outcome == "retry":
            ds *= 0.5
            if ds < settings.ds_min:
                branch.status = "lost"
                branch.message = (
                    f"no solution near {problem.family.name} = {pt.p:.6g} (U = "
                    f"{pt.info['U']:.4g} h) with the step at its minimum {settings.ds_min:g}: "
                    f"{branch.message or 'the corrector failed'}"
                )
                return
    branch.status, branch.message = "max steps", f"{settings.max_steps} steps"


def _step(problem, branch: Branch, pt: BranchPoint, ds: float, settings) -> tuple[str, float]:
    """One predictor-corrector step of size ds: ``"accepted"`` (with the next step),
    ``"retry"`` (corrector failed, jumped, or the tangent turned too far: halve ds) or
    ``"done"`` (the branch reached the flat film)."""
    res, (y_pred, p_pred) = _corrector(problem, pt, ds, settings)
    jump = math.sqrt(float(np.sum((res.y - y_pred) ** 2)) + (res.p - p_pred) ** 2)
    if not res.converged or jump > 0.5 * ds + 1e-12:
        branch.message = res.message if not res.converged else f"the corrector jumped {jump:.3g}"
        return "retry", ds
    flat = _through_flat(pt, res, ds, settings)
    if flat is not None:
        branch.status = "flat"
        branch.message = f"reached the flat film near {problem.family.name} = {flat.p:.6g}"
        flat.index = len(branch.points) - 1
        branch.special.append(flat)
        return "done", ds
    new = _accept(problem, pt, res, settings, with_stability=False)
    angle = _angle(pt, new)
    if angle > REJECT_ANGLE * settings.max_angle and ds > 8 * settings.ds_min:
        branch.message = f"the tangent turned {angle:.2f} rad in one step"
        return "retry", ds
    new.stability = _stab(problem, new.y, new.p, settings, pt.stability)
    _append(problem, branch, pt, new, ds, settings)
    branch.message = ""
    return "accepted", _new_step(ds, res.iterations, angle, settings)


def _append(
    problem, branch: Branch, prev: BranchPoint, new: BranchPoint, s: float, settings
) -> None:
    """Append ``new``; the states of special points found between ``prev`` and ``new``
    are inserted in order of arclength (a special point's index is its state's)."""
    found = sorted(_detect(problem, prev, new, s, len(branch.points), settings), key=lambda f: f[1])
    for sp, _ in found:
        if sp.point is new:
            sp.index = len(branch.points)  # where new goes
        elif sp.point is not branch.points[-1]:  # a bisection state (not prev itself)
            branch.points.append(sp.point)
            sp.index = len(branch.points) - 1
        else:
            sp.index = len(branch.points) - 1
        branch.special.append(sp)
    branch.points.append(new)


def _through_flat(pt: BranchPoint, res: NewtonResult, ds: float, settings) -> SpecialPoint | None:
    """The flat film u = 0 between ``pt`` and the corrected point: the new state is below
    ``flat_tol``, or it points against the previous one while both are within a step of
    zero (the branch passed through u = 0). Located by linear interpolation of the
    component along the previous state."""
    r0 = float(np.linalg.norm(pt.y))
    r1 = float(np.linalg.norm(res.y))
    along = float(res.y @ pt.y) / max(r0, 1e-300)
    if not (r1 < settings.flat_tol or (along < 0.0 and max(r0, r1) < ds)):
        return None
    frac = r0 / (r0 - along) if r0 != along else 1.0
    p = pt.p + frac * (res.p - pt.p)
    return SpecialPoint(
        "flat",
        float(p),
        0.0,
        -1,
        pt,
        False,
        math.nan,
        "the branch meets u = 0 (linear interpolation between the last two states)",
    )
