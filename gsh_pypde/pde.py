r"""The generalized Swift-Hohenberg (GSH) equation: one model for every surface.

The normal displacement :math:`u` of the film (lengths in film thickness :math:`h`,
positive outward) follows the gradient flow :math:`\partial_t u = -\delta F/\delta u` of
the free energy of SI Eq. 33b,

.. math::

    F = \int \Big[ \tfrac{\gamma_0}{2} |\nabla u|^2 + \tfrac{\gamma_2}{2} (\Delta u)^2
        + \tfrac{a}{2} u^2 + \tfrac{b}{3} u^3 + \tfrac{c}{4} u^4
        - \tfrac{1}{2} u\, B(\nabla u, \nabla u) + \tfrac{1}{4} u^2 Q(\nabla u, \nabla u)
        \Big]\, dA ,

with the symmetric tensors built from the curvature tensor :math:`b_{\alpha\beta}`
(outward normal), :math:`c_{\alpha\beta} = b_\alpha^{\ \gamma} b_{\gamma\beta}`,
:math:`\mathcal H = b^\gamma_\gamma/2` and :math:`\mathcal R = b^{\alpha\beta}
b_{\alpha\beta}`,

.. math::
    B^{\alpha\beta} = (1-\nu)\, b^{\alpha\beta} + 2\nu \mathcal H a^{\alpha\beta}, \qquad
    Q^{\alpha\beta} = (1-\nu)\, c^{\alpha\beta} + \nu \mathcal R a^{\alpha\beta}.

:class:`GSHPDE` is this one equation, built from
:class:`~gsh_pypde.parameters.GSHParameters`. How the curvature enters depends only on
the grid, through its discretisation (:mod:`gsh_pypde.grids.bases`):

**Constant curvature** (periodic planar patch, sphere surface, the solid ball of
SphericalSymGrid, py-pde's other 1D grids): on a
sphere of radius R, :math:`b_{\alpha\beta} = -a_{\alpha\beta}/R`, so
:math:`B = -(1+\nu)a/R`, :math:`Q = (1+\nu)a/R^2`, and the curvature terms become the
constants :math:`\Gamma_1 = (1+\nu)/(2R)`, :math:`\Gamma_2 = (1+\nu)/(2R^2)` of Table 1
(SI Eq. 38):

.. math::

    \partial_t u = \gamma_0 \Delta u - \gamma_2 \Delta^2 u - a u - b u^2 - c u^3
        + \Gamma_1 \left[ |\nabla u|^2 + 2 u \Delta u \right]
        + \Gamma_2 \left[ u |\nabla u|^2 + u^2 \Delta u \right] .

The fast path uses the coefficients of the parameters as they are (a planar patch with
curvature-derived coefficients keeps its :math:`b, \Gamma_1, \Gamma_2`: see
:mod:`gsh_pypde.workflows.simulate` for what that models) and the exact identities
:math:`|\nabla u|^2 = \tfrac12 \Delta(u^2) - u \Delta u` and
:math:`u |\nabla u|^2 + u^2 \Delta u = \tfrac12 u \Delta(u^2)`, so that it needs only
the Laplacian :math:`L` of the grid:

.. math::

    \partial_t u = \gamma_0 L u - \gamma_2 L(L u) - a u - b u^2 - c u^3
        + \Gamma_1 \left[ \tfrac12 L(u^2) + u L u \right]
        + \tfrac{\Gamma_2}{2} u L(u^2) ,

evaluated by :class:`ConstantCurvatureTerms` (one compiled pass for the grid
arithmetic, transforms into reused buffers; on the sphere's ``"2"`` grid
:math:`L(u^2) = 2|\nabla u|^2 + 2uLu` pointwise, which is exact there and saves the
transforms of :math:`u^2`), with the discrete energy, after integration by parts,

.. math::

    F_h = \sum_i V_i \Big[ -\tfrac{\gamma_0}{2} u L u + \tfrac{\gamma_2}{2} (L u)^2
        + \tfrac{a}{2} u^2 + \tfrac{b}{3} u^3 + \tfrac{c}{4} u^4
        - \tfrac{\Gamma_1}{2} u^2 L u - \tfrac{\Gamma_2}{8} u^2 L(u^2) \Big]_i .

**Varying curvature** (torus and other surfaces of revolution, triangle meshes of any
closed surface): the general form of SI
Eq. 34 from the metric and curvature tensors of the grid, with :math:`\nu` of the
parameters and :math:`b` constant or, with ``local_b=True``, SI Eq. 33c evaluated
pointwise, :math:`b = -\tfrac32[(1-\nu)\mathcal S + 2\nu\mathcal H\mathcal R]`,
:math:`\mathcal S = 2\mathcal H(4\mathcal H^2 - 3\mathcal K)`. Written with the energy
density :math:`f(u, \nabla u)` (everything but the :math:`\gamma_2` term) and its flux
:math:`F^\alpha = \partial f / \partial(D_\alpha u)`,

.. math::
    \partial_t u = -\gamma_2 \Delta^2 u - \partial_u f + \nabla_\alpha F^\alpha ,

which is SI Eq. 34 term by term after expanding the divergences; the grid supplies the
gradient and its adjoint, the divergence, in its discrete calculus (``gradient_terms``
and ``gradient_terms_adjoint``). The parameters' constant
:math:`\Gamma_1, \Gamma_2` are not used there: the geometry supplies the curvature terms
(a parameter set with non-zero :math:`\Gamma_1` or :math:`\Gamma_2` is refused on such a
grid, since it would be silently ignored). For a scene of material constants every
coefficient that depends on the curvature follows the surface's (``local_coefficients``,
:func:`material_tensors`): :math:`b` from SI Eq. 33c, :math:`\gamma_0` and :math:`a` from
Table 1 at the local curvature; the linear part takes those of the equivalent sphere (the
sphere of the surface's RMS mean curvature), and the deviations :math:`\delta a\, u` and
:math:`\nabla\cdot(\delta\gamma_0 \nabla u)` enter with the gradient terms, so the
discrete energy stays exact (the energy density gains :math:`\tfrac12\delta a\, u^2 +
\tfrac12\delta\gamma_0 |\nabla u|^2`).

Where the discrete energy is an exact Lyapunov function
-------------------------------------------------------
The semi-discrete rate is exactly :math:`-V^{-1}\partial F_h/\partial u` (so
:math:`dF_h/dt = -\sum_i V_i(\partial_t u_i)^2 \le 0`) when the discrete Laplacian is
symmetric in the quadrature inner product and every product that a Laplacian or a
projection acts on is represented exactly. That holds, measured by
``tests/test_pde.py::test_energy_is_exact_lyapunov_function``, for

* the spectral discretisations with the dealiasing they are run with: periodic planar
  patches with every option (``"none"``, ``"3/2"``, ``"2"``: the uniform grid's
  trigonometric interpolation is an exact projection), the sphere with ``"3/2"`` and
  ``"2"`` (Gauss-Legendre product grids), the surface of revolution with ``"none"``
  (antisymmetric Fourier derivatives, trapezoidal rule), the solid ball of
  SphericalSymGrid with ``"none"`` (sine transforms of :math:`r u`, midpoint rule in
  :math:`4\pi r^2 dr`: :mod:`gsh_pypde.grids.radial`; measured in
  ``tests/test_radial.py``);
* :meth:`GSHPDE.evolution_rate` (py-pde's finite differences) on CartesianGrid,
  PolarSymGrid and SphericalSymGrid with periodic, homogeneous Neumann or homogeneous
  Dirichlet conditions and ``bc_lap`` equal to ``bc`` (:meth:`energy` with
  ``method="fd"``).

It does **not** hold exactly for the sphere with dealias ``"none"`` (products on the
Fejer grid, whose analysis is not an exact projection of a product: ``dF/dt`` and
:math:`-\int(\partial_t u)^2` differed by 1e-6 to 1e-5 relative on smooth random
fields of amplitude 1.5 h, against 3e-9 with ``"3/2"`` or ``"2"``, and by up to 3e-4
along a run, measured) nor for py-pde's operators on the sphere grid (``method="fd"``,
same reason: 6e-6 to 7e-5). There the energy
still decreases in practice, but the solver's energy test (which rejects a step that
raises the energy) is only approximate; use dealias ``"3/2"`` or ``"2"`` (the default)
on the sphere when the monotone energy matters.

Grids and boundary conditions (py-pde's finite-difference grids)
----------------------------------------------------------------
* :class:`~pde.grids.CartesianGrid`: a planar film patch. Periodic axes are periodic;
  on non-periodic axes the default is homogeneous Neumann for :math:`u` *and* for
  :math:`L u` (``bc="auto_periodic_neumann"``, ``bc_lap=None`` meaning "same as bc"),
  i.e. :math:`\partial_n u = \partial_n \Delta u = 0`: zero slope and zero shear force at
  the edge, which keeps the gradient structure above.
* :class:`~pde.grids.PolarSymGrid`: :math:`u(r)` on a planar disk, radially symmetric.
* :class:`~pde.grids.SphericalSymGrid`: :math:`u(r)` radially symmetric in a *solid
  ball*, with the three-dimensional radial Laplacian :math:`u'' + 2u'/r`. This is
  **not** the curved film (py-pde has no grid for the surface of a sphere: use
  :class:`~gsh_pypde.grids.SphereSurfaceGrid`): it is the GSH equation in three space
  dimensions, useful for radially symmetric localized states and, exactly, for the
  linear growth of the eigenmodes :math:`\sin(kr)/r` (tested). Its spectral
  discretisation (:class:`~gsh_pypde.grids.RadialBasis`, what the spectral solver uses)
  has :math:`u = \Delta u = 0` at the surface: ``bc={"value": 0}`` gives py-pde's
  finite differences the same conditions (the default here is Neumann).

The stiff :math:`\Delta^2` term limits explicit py-pde solvers to
:math:`dt \lesssim dx^4/(8\gamma_2)` on 2D grids; :mod:`gsh_pypde.solvers` integrates the
linear part exactly instead.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from pde.backends import get_backend
from pde.fields import ScalarField
from pde.grids.boundaries import set_default_bc
from pde.pdes.base import SDEBase, expr_prod
from pde.solvers.base import SolverBase

from . import _pointwise, density, theory
from .grids.bases import SpectralBasis, basis_for_grid, parse_dealias
from .grids.views import grid_view
from .parameters import PHASES, CurvatureExpansionWarning, GSHParameters, surface_coefficients
from .tools.validation import check_choice, check_nonnegative, check_time_range

if TYPE_CHECKING:
    from pde.backends import BackendBase
    from pde.grids.base import GridBase
    from pde.grids.boundaries.axes import BoundariesData

__all__ = [
    "ConstantCurvatureTerms",
    "GSHPDE",
    "active_terms",
    "energy_density",
    "equivalent_sphere",
    "material_tensors",
    "make_laplace",
    "nonlinear_rate",
    "surface_tensors",
]

_logger = logging.getLogger(__name__)

#: What the local coefficients of a material scene on a surface are, and where the
#: theory does not define them (the summaries' ``surface_coefficients.note``).
SURFACE_NOTE = (
    "gamma0 and a follow Table 1 at the local curvature (kappa^2 from the invariants of SI "
    "Eq. 33c: ((1-nu) R + 4 nu H^2)/(2(1+nu)) and R/2), b SI Eq. 33c; the curvature "
    "correction of the critical strain (SI Eq. 56-58) is derived for a sphere and taken "
    "point by point (each point at its own onset at Sigma_e = 0); where K < 0 (saddles) no "
    "sphere has those invariants and the same formulas are used without a matching to "
    "elasticity; the phase shares use Eq. 3 with kappa = |H|; the parameters reported are "
    "those of the sphere of the surface's RMS mean curvature"
)

Coefficients = dict[str, float]


# ------------------------------------------------------------------ constant curvature
def active_terms(coefficients: Coefficients) -> dict[str, bool]:
    """Which optional terms are present (coefficient exactly non-zero).

    Terms whose coefficient vanishes (planar scenes: ``b = Gamma1 = Gamma2 = 0``) are
    skipped entirely, so they cost nothing. Returns flags ``b``, ``Gamma1``, ``Gamma2``
    and ``u2`` (whether :math:`L(u^2)` is needed).
    """
    flags = {k: coefficients[k] != 0.0 for k in ("b", "Gamma1", "Gamma2")}
    flags["u2"] = flags["Gamma1"] or flags["Gamma2"]
    return flags


def nonlinear_rate(
    u: np.ndarray,
    lap_u: np.ndarray | None,
    lap_u2: np.ndarray | None,
    coefficients: Coefficients,
) -> np.ndarray:
    r"""Nonlinear part :math:`N(u)` of the constant-curvature rate.

    .. math::
        N = -b u^2 - c u^3 + \Gamma_1 [\tfrac12 L(u^2) + u L u] + \tfrac{\Gamma_2}{2} u L(u^2)

    Args:
        u: field values.
        lap_u: :math:`L u` (only read if ``Gamma1 != 0``).
        lap_u2: :math:`L(u^2)` (only read if ``Gamma1`` or ``Gamma2`` is non-zero).
        coefficients: the dict of :meth:`GSHParameters.coefficients`.
    """
    b, c = coefficients["b"], coefficients["c"]
    G1, G2 = coefficients["Gamma1"], coefficients["Gamma2"]
    u2 = u * u
    out = -c * u2 * u
    if b != 0.0:
        out -= b * u2
    if G1 != 0.0:
        out += G1 * (0.5 * lap_u2 + u * lap_u)
    if G2 != 0.0:
        out += (0.5 * G2) * u * lap_u2
    return out


def energy_density(
    u: np.ndarray,
    lap_u: np.ndarray,
    lap_u2: np.ndarray | None,
    coefficients: Coefficients,
) -> np.ndarray:
    r"""Laplacian-only free-energy density whose discrete gradient is the rate.

    .. math::
        f = -\tfrac{\gamma_0}{2} u L u + \tfrac{\gamma_2}{2} (L u)^2 + \tfrac{a}{2} u^2
            + \tfrac{b}{3} u^3 + \tfrac{c}{4} u^4 - \tfrac{\Gamma_1}{2} u^2 L u
            - \tfrac{\Gamma_2}{8} u^2 L(u^2)

    Integrated with the quadrature in which :math:`L` is symmetric it gives the
    discrete energy :math:`F_h` of the module docstring.
    """
    g0, g2, a = coefficients["gamma0"], coefficients["gamma2"], coefficients["a"]
    b, c = coefficients["b"], coefficients["c"]
    G1, G2 = coefficients["Gamma1"], coefficients["Gamma2"]
    u2 = u * u
    dens = (-0.5 * g0) * u * lap_u + (0.5 * g2) * lap_u * lap_u + (0.5 * a) * u2
    dens += (0.25 * c) * u2 * u2
    if b != 0.0:
        dens += (b / 3.0) * u2 * u
    if G1 != 0.0:
        dens -= (0.5 * G1) * u2 * lap_u
    if G2 != 0.0:
        dens -= (0.125 * G2) * u2 * lap_u2
    return dens


class ConstantCurvatureTerms:
    r"""The constant-curvature nonlinearity and energy in a basis, fused and allocation-lean.

    ``terms(c)`` is :math:`\hat N(\hat u)` (the rate minus its linear part),
    :meth:`energy` the discrete energy :math:`F_h` and :meth:`with_energy` both from one
    set of transforms (the adaptive solver's energy test then costs no extra
    transforms). The grid arithmetic is one compiled pass
    (:mod:`gsh_pypde._pointwise`); the transforms are those of the basis'
    :class:`~gsh_pypde.grids.bases.ProductGrid`, into buffers kept between calls (so
    one instance must not be called from several threads at once). Where the grid
    resolves cubic products exactly and the basis has a gradient (the sphere with
    dealias ``"2"``), :math:`L(u^2) = 2|\nabla u|^2 + 2 u L u` replaces the transforms
    of :math:`u^2`: the same discrete rate and energy (the module docstring's identity
    holds pointwise for band-limited fields), fewer transforms.

    Args:
        coefficients: the coefficient dict (curvature terms zeroed where unused).
        grid: the product grid.
        need_u2: whether :math:`L(u^2)` terms are present.
    """

    def __init__(self, coefficients: Coefficients, grid: Any, need_u2: bool):
        self.grid = grid
        self.need_u2 = bool(need_u2)
        self.gradient_form = self.need_u2 and bool(grid.gradient_exact)
        if not self.need_u2:
            self.mode = _pointwise.MODE_NONE
        elif self.gradient_form:
            self.mode = _pointwise.MODE_GRADIENT
        else:
            self.mode = _pointwise.MODE_LAPLACE
        self.co = _pointwise.coefficient_vector(coefficients, grid.gradient_scale)
        self._u, self._lu = grid.empty(), grid.empty()
        # L(u^2) (Laplacian form) or the rate's output (no L(u^2) terms)
        self._x1 = None if self.gradient_form else grid.empty()
        self._g = np.empty((2, *grid.shape2d)) if self.gradient_form else None

    def _evaluate(self, c: np.ndarray, rate: bool, energy: bool) -> tuple[Any, float]:
        g = self.grid
        u = g.values(c, self._u)
        lu = g.laplacian_values(c, self._lu) if (self.need_u2 or energy) else u
        x1, x2 = self._x1, u
        if self.mode == _pointwise.MODE_LAPLACE:
            np.multiply(u, u, out=x1)
            x1 = g.laplacian_of(x1, x1)
        elif self.mode == _pointwise.MODE_GRADIENT:
            x1, x2 = g.gradient(c, self._g)
        # the rate is written over x1, its own array (see _pointwise: the fastest form)
        e = _pointwise.constant_terms(
            u, lu, x1, x2, g.row_weights, self.co, self.mode, rate=rate, energy=energy
        )
        return (g.project(x1) if rate else None), e

    def __call__(self, c: np.ndarray) -> np.ndarray:
        return self._evaluate(c, True, False)[0]

    def with_energy(self, c: np.ndarray) -> tuple[np.ndarray, float]:
        """``(N(c), F_h(c))`` from one set of transforms."""
        return self._evaluate(c, True, True)

    def energy(self, c: np.ndarray) -> float:
        """The discrete energy :math:`F_h` of the coefficients."""
        return self._evaluate(c, False, True)[1]


# ------------------------------------------------------------------ varying curvature
def surface_tensors(
    calculus: Any,
    *,
    nu: float,
    b: float,
    curvature_terms: bool = True,
    local_b: bool = False,
    material: GSHParameters | None = None,
) -> dict[str, Any]:
    r"""Pointwise coefficients of the general form on a grid's calculus.

    ``B`` and ``Q`` (SI Eq. 33b) at the calculus' gradient-term quadrature points, from
    its :meth:`curvature_fields` (``b_up``, ``c_up``, ``H``, ``R``, ``ainv``), and ``b``:
    the constant, or SI Eq. 33c at the grid points (:meth:`point_invariants`) when
    ``local_b``. ``curvature_terms=False`` drops B and Q (plain SH on the surface).

    ``material`` (the parameters of a scene of material constants): every coefficient
    that depends on the curvature follows the surface's, point by point (see
    :func:`material_tensors`).
    """
    out: dict[str, Any] = {"b": b}
    if curvature_terms:
        cf = calculus.curvature_fields()
        out["B"], out["Q"] = density.curvature_tensors(
            cf["b_up"], cf["c_up"], cf["H"], cf["R"], cf["ainv"], nu
        )
    if local_b or material is not None:
        inv = calculus.point_invariants()
        out["b"] = density.local_b(inv["H"], inv["K"], inv["R"], nu)
    if material is not None:
        out.update(material_tensors(calculus, material))
    return out


def equivalent_sphere(calculus: Any, material: GSHParameters) -> GSHParameters:
    r"""The material on the sphere of the surface's root-mean-square mean curvature,
    :math:`\kappa = (\int \mathcal H^2 dA / \int dA)^{1/2}` (the sphere itself on a
    sphere): the scene the summary reports and whose :math:`\gamma_0, a` the linear part
    takes."""
    H = np.asarray(calculus.point_invariants()["H"], dtype=float)
    ones = np.ones_like(H)
    kappa = float(np.sqrt(calculus.integrate_data(H * H) / calculus.integrate_data(ones)))
    if kappa >= 1.0:
        raise ValueError(
            f"the surface's mean curvature is h / r = {kappa:.3g} on average: radii of "
            "curvature below the film thickness (allowed: h / r < 1; lengths are in units "
            "of h: scale the surface up)"
        )
    with warnings.catch_warnings():  # the surface's own validity note reports it
        warnings.simplefilter("ignore", CurvatureExpansionWarning)
        return material.with_kappa(kappa)


def material_tensors(calculus: Any, material: GSHParameters) -> dict[str, Any]:
    r"""Local :math:`\gamma_0` and a of a material scene on a surface.

    Table 1 at the local curvature (:func:`~gsh_pypde.parameters.surface_coefficients`)
    at the grid points (``local``: ``gamma0``, ``a``). The linear part keeps the
    :func:`equivalent_sphere`'s (``linear``: ``gamma0``, ``a``; ``reference``: its
    parameters); the rest is explicit: ``da`` (grid points) and ``dgamma0`` (the
    gradient-term quadrature points, with ``ainv``), each None where the surface is a
    sphere (no deviation beyond round-off). The energy term
    :math:`\tfrac12\gamma_0|\nabla u|^2` with a varying :math:`\gamma_0` gives the rate
    :math:`\nabla\cdot(\gamma_0\nabla u)`, which SI Eq. 34 writes
    :math:`\gamma_0\Delta u` (they differ by :math:`\nabla\gamma_0\cdot\nabla u`): the
    variation keeps the energy a Lyapunov function.
    """
    ref = equivalent_sphere(calculus, material)
    inv = calculus.point_invariants()
    loc = surface_coefficients(material, inv["H"], inv["K"])
    cf = calculus.curvature_fields()
    K_q = 0.5 * (4.0 * cf["H"] * cf["H"] - cf["R"])  # R = 4 H^2 - 2 K
    g_q = surface_coefficients(material, cf["H"], K_q)["gamma0"]

    def deviation(values: Any, value: float) -> Any:
        d = np.asarray(values, dtype=float) - value
        return d if np.max(np.abs(d)) > 1e-12 * abs(value) else None

    return {
        "local": {"gamma0": np.asarray(loc["gamma0"]), "a": np.asarray(loc["a"])},
        "linear": {"gamma0": ref.gamma0, "a": ref.a},
        "reference": ref,
        "da": deviation(loc["a"], ref.a),
        "dgamma0": deviation(g_q, ref.gamma0),
        "ainv": cf["ainv"],
    }


def _gradient_terms(u: np.ndarray, calculus: Any, tens: dict[str, Any]) -> tuple:
    """Energy density of the gradient terms (curvature tensors and a varying gamma0) at
    the quadrature points and the grid values of its L2 gradient (``(f, grad)``; zeros
    without such terms)."""
    f, grad = _curvature_terms(u, calculus, tens)
    if tens.get("dgamma0") is not None:
        U, U2, p = calculus.gradient_terms(u)
        fg, d1, d2, flux = density.gradient_density(
            U, U2, p, {"ainv": tens["ainv"]}, gamma0=tens["dgamma0"]
        )
        f = f + fg
        grad = grad + calculus.gradient_terms_adjoint(u, d1, d2, flux)
    return f, grad


def _has_gradient_terms(tens: dict[str, Any]) -> bool:
    return "B" in tens or tens.get("dgamma0") is not None


def _curvature_terms(u: np.ndarray, calculus: Any, tens: dict[str, Any]) -> tuple:
    """The curvature-tensor part of :func:`_gradient_terms`."""
    if "B" not in tens:
        return 0.0, 0.0
    fused = getattr(calculus, "fused_gradient_terms", None)
    out = fused(u, tens) if fused is not None else None
    if out is not None:  # the same terms in one compiled pass (meshes)
        return out
    U, U2, p = calculus.gradient_terms(u)
    f, dfdu, dfdu2, flux = density.gradient_density(U, U2, p, tens)
    return f, calculus.gradient_terms_adjoint(u, dfdu, dfdu2, flux)


# ------------------------------------------------------------------ py-pde operators
def make_laplace(grid: GridBase, bc: Any, *, backend: Any = "numba", dtype: Any = None) -> Callable:
    """py-pde's ``laplace`` with boundary conditions ``bc``, from public py-pde routes.

    Built from ``grid.make_operator_no_bc`` and the conditions' ghost-cell setter, and
    not from ``grid.make_operator``: in py-pde 0.59 the latter is cached with a key that
    does not distinguish boundary conditions (after ``bc={"value": 0}`` a request for
    ``bc={"derivative": 0}`` on an equal grid returns the Dirichlet operator; tested in
    ``tests/test_pde.py``).
    """
    be = get_backend(backend)
    bcs = grid.get_boundary_conditions(bc, rank=0)
    raw = grid.make_operator_no_bc("laplace", backend=be, dtype=dtype)
    set_ghost = be.make_ghost_cell_setter(bcs)
    shape_full = tuple(n + 2 for n in grid.shape)
    num_axes = grid.num_axes
    if num_axes == 1:

        def fill(full: np.ndarray, arr: np.ndarray) -> None:
            full[1:-1] = arr

    elif num_axes == 2:

        def fill(full: np.ndarray, arr: np.ndarray) -> None:
            full[1:-1, 1:-1] = arr

    else:

        def fill(full: np.ndarray, arr: np.ndarray) -> None:
            full[1:-1, 1:-1, 1:-1] = arr

    fill_c = be.compile_function(fill)

    def laplace(arr: np.ndarray) -> np.ndarray:
        full = np.empty(shape_full, dtype=arr.dtype)
        fill_c(full, arr)
        set_ghost(full)
        out = np.empty_like(arr)
        raw(full, out)
        return out

    return be.compile_function(laplace)


# ------------------------------------------------------------------ the model
class GSHPDE(SDEBase):
    r"""The generalized Swift-Hohenberg equation on any grid (see the module docstring).

    Args:
        params: the coefficients (:class:`~gsh_pypde.parameters.GSHParameters`, raw
            coefficients included).
        bc: boundary conditions of :math:`u` on py-pde's finite-difference grids, in
            py-pde's format. Default ``"auto_periodic_neumann"``: periodic on periodic
            axes, :math:`\partial_n u = 0` otherwise. The same conditions are used for
            :math:`u^2` in :math:`L(u^2)`. Closed surfaces have no boundary.
        bc_lap: boundary conditions of :math:`L u` for the second Laplacian; None (default)
            uses ``bc``, which keeps the discrete gradient structure.
        noise: variance of additive Gaussian white noise (py-pde convention), >= 0.
        rng: random generator for the noise.
        curvature_terms: grids of varying curvature only: False drops the
            curvature-tensor terms (plain Swift-Hohenberg with ``b`` on the surface).
        local_b: grids of varying curvature only: ``b`` from SI Eq. 33c pointwise
            instead of ``params.b``.
        local_coefficients: grids of varying curvature only: every coefficient that
            depends on the curvature from the surface's own, point by point
            (:func:`material_tensors`: gamma0 and a from Table 1 at the local curvature,
            b from SI Eq. 33c). None (default): for scenes of material constants (the
            parameters carry eta), not for raw coefficients; needs the curvature terms.
    """

    explicit_time_dependence = False
    default_bc = "auto_periodic_neumann"

    def __init__(
        self,
        params: GSHParameters,
        *,
        bc: BoundariesData | None = None,
        bc_lap: BoundariesData | None = None,
        noise: float = 0.0,
        rng: np.random.Generator | None = None,
        curvature_terms: bool = True,
        local_b: bool = False,
        local_coefficients: bool | None = None,
    ):
        if not isinstance(params, GSHParameters):
            raise ValueError(
                f"params must be a GSHParameters instance, got {type(params).__name__}"
            )
        noise_f = check_nonnegative("noise", noise)
        super().__init__(noise=noise_f, rng=rng)
        self.params = params
        self.coefficients = params.coefficients()
        self.terms = active_terms(self.coefficients)
        self.bc = set_default_bc(bc, self.default_bc)
        self.bc_lap = self.bc if bc_lap is None else bc_lap
        self.curvature_terms = bool(check_choice("curvature_terms", curvature_terms, (True, False)))
        self.local_b = bool(check_choice("local_b", local_b, (True, False)))
        local = check_choice("local_coefficients", local_coefficients, (None, True, False))
        if local and params.eta is None:
            raise ValueError(
                "local_coefficients=True needs parameters of material constants (eta or "
                "the moduli, sigma_e, c1): raw coefficients do not say how they depend on "
                "the curvature"
            )
        self.local_coefficients = (params.eta is not None) if local is None else bool(local)
        self._discrete_cache: dict[tuple, Any] = {}
        self._energy_memo: tuple | None = None

    def __repr__(self) -> str:
        c = ", ".join(f"{k}={v:.6g}" for k, v in self.coefficients.items())
        return f"GSHPDE({c})"

    # ------------------------------------------------------------------ description
    @property
    def expression(self) -> str:
        """str: the constant-curvature right-hand side, Laplacian-only form (display)."""
        k = self.coefficients
        parts = [
            expr_prod(k["gamma0"], "∇²u"),
            expr_prod(-k["gamma2"], "∇²∇²u"),
            expr_prod(-k["a"], "u"),
            expr_prod(-k["c"], "u³"),
        ]
        if self.terms["b"]:
            parts.append(expr_prod(-k["b"], "u²"))
        if self.terms["Gamma1"]:
            parts.append(expr_prod(k["Gamma1"], "(∇²(u²)/2 + u ∇²u)"))
        if self.terms["Gamma2"]:
            parts.append(expr_prod(0.5 * k["Gamma2"], "u ∇²(u²)"))
        return " + ".join(parts).replace("+ -", "- ")

    def solve(self, state: Any, t_range: Any, dt: float | None = None, *args, **kwargs):
        """py-pde's :meth:`~pde.pdes.base.PDEBase.solve`, with ``t_range`` checked first
        (finite, ending after it starts: a reversed or NaN range ran no step and returned
        the initial state as if solved). A solver that takes the run's end
        (``final_time``, the spectral solver) is told it: on meshes tracker times then
        do not shorten steps (:attr:`SpectralETDSolver.exact_times
        <gsh_pypde.solvers.SpectralETDSolver.exact_times>`)."""
        t_end = check_time_range(t_range)[1]
        solver = kwargs.get("solver")
        cls = SolverBase._subclasses.get(solver) if isinstance(solver, str) else solver
        if getattr(cls, "takes_final_time", False):
            kwargs.setdefault("final_time", t_end)
        return super().solve(state, t_range, dt, *args, **kwargs)

    def linear_growth_rate(
        self, k: float | np.ndarray | None = None, *, eigenvalue: float | np.ndarray | None = None
    ) -> np.ndarray:
        r"""Linear growth rate of a Laplacian eigenmode.

        For :math:`\Delta \phi = \lambda \phi` (:math:`\lambda = -k^2` for a Fourier mode,
        :math:`-l(l+1)/R^2` for a spherical harmonic) a small-amplitude mode grows as
        :math:`e^{\sigma t}` with

        .. math:: \sigma = \gamma_0 \lambda - \gamma_2 \lambda^2 - a
                  = -\gamma_0 k^2 - \gamma_2 k^4 - a .

        Args:
            k: wavenumber(s); give either ``k`` or ``eigenvalue``.
            eigenvalue: Laplacian eigenvalue(s) :math:`\lambda \le 0`.
        """
        if (k is None) == (eigenvalue is None):
            raise ValueError("give exactly one of k (wavenumber) or eigenvalue (lambda <= 0)")
        lam = -(np.asarray(k, dtype=float) ** 2) if eigenvalue is None else np.asarray(eigenvalue)
        c = self.coefficients
        return c["gamma0"] * lam - c["gamma2"] * lam * lam - c["a"]

    # ------------------------------------------------------------------ the general form
    def tensors(self, calculus: Any) -> dict[str, Any]:
        """Pointwise tensors of the general form on a grid's calculus (checked parameters)."""
        p = self.params
        if p.Gamma1 != 0.0 or p.Gamma2 != 0.0:
            raise ValueError(
                f"these parameters carry the constant curvature terms Gamma1 = {p.Gamma1:g}, "
                f"Gamma2 = {p.Gamma2:g} (of a sphere R/h = {p.radius}), but the grid has "
                "varying curvature, whose geometry supplies these terms: build the "
                "parameters without a radius, e.g. GSHParameters.from_coefficients(gamma0=..., "
                "a=..., c=..., nu=...)"
            )
        if self.curvature_terms and p.nu is None:
            raise ValueError("the curvature-tensor terms need nu: give the parameters a nu")
        if hasattr(calculus, "check_resolution"):  # meshes: enough vertices per wavelength
            try:
                calculus.check_resolution(p.wavelength)
            except ValueError as err:
                warnings.warn(f"{err}: the wrinkles are under-resolved", stacklevel=3)
        return surface_tensors(
            calculus,
            nu=0.5 if p.nu is None else p.nu,
            b=p.b,
            curvature_terms=self.curvature_terms,
            local_b=self.local_b,
            material=p if self.local_coefficients and self.curvature_terms else None,
        )

    def surface_parameters(self, grid: Any) -> GSHParameters:
        """The parameters a run on this grid simulates, for a summary: on a surface with
        local coefficients its :func:`equivalent_sphere` (the sphere's own on a sphere),
        else the parameters as given."""
        calc = self._general_calculus(grid)
        if calc is None:
            return self.params
        return self._calculus_tensors(calc).get("reference", self.params)

    def surface_report(self, grid: Any) -> dict[str, Any] | None:
        """How the coefficients follow a surface's curvature, for a summary (None without
        local coefficients): the equivalent sphere's curvature, the range and area mean
        of gamma0, a, b, the share of the area in each phase of Eq. 3 at the local
        curvature kappa = ``|H|`` and the share where K < 0, with a note on where the theory
        does not define the local coefficients."""
        calc = self._general_calculus(grid)
        if calc is None or not (self.local_coefficients and self.curvature_terms):
            return None
        tens = self._calculus_tensors(calc)
        inv = calc.point_invariants()
        ones = np.ones_like(np.asarray(inv["H"], dtype=float))
        area = calc.integrate_data(ones)

        def stats(values: Any) -> dict[str, float]:
            v = np.broadcast_to(np.asarray(values, dtype=float), ones.shape)
            mean = calc.integrate_data(v) / area
            return {"min": float(v.min()), "mean": float(mean), "max": float(v.max())}

        p = self.params
        bounds = theory.boundaries_eq3(np.abs(np.asarray(inv["H"], dtype=float)), p.c1)
        s_e = p.sigma_e
        label = np.where(
            s_e <= 0.0,
            "flat",
            np.where(
                s_e < bounds["hexagon_bistable"],
                "hexagonal",
                np.where(s_e < bounds["bistable_labyrinth"], "bistable", "labyrinth"),
            ),
        )
        shares = {
            ph: calc.integrate_data((label == ph).astype(float)) / area
            for ph in PHASES
            if np.any(label == ph)
        }
        saddle = calc.integrate_data((np.asarray(inv["K"]) < 0).astype(float)) / area
        return {
            "kappa_equivalent": tens["reference"].kappa,
            "gamma0": stats(tens["local"]["gamma0"]),
            "a": stats(tens["local"]["a"]),
            "b": stats(tens["b"]),
            "phase_area_shares": {k: float(v) for k, v in shares.items()},
            "saddle_area_share": float(saddle),
            "note": SURFACE_NOTE,
        }

    def linear_coefficients(self, calculus: Any) -> tuple[float, float, float]:
        """``(gamma0, gamma2, a)`` of the linear part on a grid's calculus (None: constant
        curvature): the parameters', or the equivalent sphere's on a surface with local
        coefficients (:func:`material_tensors`)."""
        k = self.coefficients
        if calculus is None or not (self.local_coefficients and self.curvature_terms):
            return k["gamma0"], k["gamma2"], k["a"]
        lin = self._calculus_tensors(calculus)["linear"]
        return lin["gamma0"], k["gamma2"], lin["a"]

    def max_growth_rate(self, basis: SpectralBasis) -> float:
        r"""The largest linear growth rate of the planar dispersion of the basis' linear
        part, :math:`\gamma_0^2/(4\gamma_2) - a`."""
        g0, g2, a = self.linear_coefficients(basis.calculus)
        return g0 * g0 / (4.0 * g2) - a

    def _calculus_tensors(self, calculus: Any) -> dict[str, Any]:
        key = ("calculus tensors", id(calculus))
        if key not in self._discrete_cache:  # the calculus is kept: its id stays its own
            self._discrete_cache[key] = (calculus, self.tensors(calculus))
        return self._discrete_cache[key][1]

    def general_nonlinear(self, u: np.ndarray, calculus: Any, tens: dict[str, Any]) -> np.ndarray:
        r"""Grid values of the general form's nonlinear part,
        :math:`-b u^2 - c u^3 - m^{-1}\partial F_{B,Q}/\partial u`."""
        u2 = u * u
        _, grad = _gradient_terms(u, calculus, tens)
        out = -(tens["b"] * u2 + self.coefficients["c"] * u2 * u) - grad
        if tens.get("da") is not None:
            out -= tens["da"] * u
        return out

    def general_rate(self, u: np.ndarray, calculus: Any, tens: dict[str, Any]) -> np.ndarray:
        """Full rate of the general form on grid values, with a grid's calculus
        (``laplace_beltrami``, ``gradient_terms``, ``gradient_terms_adjoint``)."""
        g0, g2, a = self._linear_of(tens)
        lap = calculus.laplace_beltrami(u)
        linear = g0 * lap - g2 * calculus.laplace_beltrami(lap) - a * u
        return linear + self.general_nonlinear(u, calculus, tens)

    def _linear_of(self, tens: dict[str, Any]) -> tuple[float, float, float]:
        k = self.coefficients
        lin = tens.get("linear", k)
        return lin["gamma0"], k["gamma2"], lin["a"]

    def general_energy(self, u: np.ndarray, calculus: Any, tens: dict[str, Any]) -> float:
        r"""Discrete energy of the general form on grid values:
        :math:`-\tfrac12\langle u, A u\rangle` for the linear part A plus the local and
        the curvature terms."""
        g0, g2, a = self._linear_of(tens)
        lap = calculus.laplace_beltrami(u)
        u2 = u * u
        local = (0.5 * a) * u2 - (0.5 * g0) * u * lap + (0.5 * g2) * lap**2
        local += (tens["b"] / 3.0) * u2 * u + (0.25 * self.coefficients["c"]) * u2 * u2
        if tens.get("da") is not None:
            local += (0.5 * tens["da"]) * u2
        f, _ = _gradient_terms(u, calculus, tens)
        grad_part = calculus.integrate_gradient_terms(f) if _has_gradient_terms(tens) else 0.0
        return float(calculus.integrate_data(local)) + float(grad_part)

    # ------------------------------------------------------------------ discretisation
    def linear_rates(self, basis: SpectralBasis) -> Any:
        r"""The linear part :math:`\gamma_0\Delta - \gamma_2\Delta^2 - a` in a basis.

        A diagonal basis: the growth rate :math:`\Lambda` of every coefficient (an array).
        A basis with a sparse Laplacian L (a mesh): the sparse matrix
        :math:`\gamma_0 L - \gamma_2 L L - a I`.
        """
        g0, g2, a = self.linear_coefficients(basis.calculus)
        if basis.eigenvalues is not None:
            lam = np.asarray(basis.eigenvalues, dtype=float)
            return np.asarray(g0 * lam - g2 * lam * lam - a, dtype=float)
        lap = basis.laplacian
        eye = sp.identity(lap.shape[0], format="csr")
        return sp.csr_matrix(g0 * lap - g2 * (lap @ lap) - a * eye)

    def make_nonlinear(
        self, basis: SpectralBasis, dealias: Any = "none"
    ) -> Callable[[np.ndarray], np.ndarray]:
        """``N(coeffs) -> coeffs``: the rate minus its linear part, in a basis.

        Products are evaluated on the basis' ``dealias`` grid; zero-coefficient terms are
        skipped. Constant-curvature bases use the Laplacian-only form, bases with a
        geometry the general form.
        """
        fine = basis.dealiased(basis.check_dealias(dealias))
        if basis.calculus is None:
            return self._nonlinear_constant(basis, fine)
        return self._nonlinear_general(basis, fine)

    def _nonlinear_constant(self, basis: SpectralBasis, fine: SpectralBasis) -> Callable:
        k = self._active_coefficients()
        need_u2 = k["Gamma1"] != 0.0 or k["Gamma2"] != 0.0
        return ConstantCurvatureTerms(k, basis.product_grid(fine), need_u2)

    def _nonlinear_general(self, basis: SpectralBasis, fine: SpectralBasis) -> Callable:
        calc = fine.calculus
        tens = self._calculus_tensors(calc)

        def nonlinear(c: np.ndarray) -> np.ndarray:
            u = fine.backward(basis.pad(c, fine))
            return basis.project(self.general_nonlinear(u, calc, tens), fine)

        return nonlinear

    def make_energy(
        self, basis: SpectralBasis, dealias: Any = "none"
    ) -> Callable[[np.ndarray], float]:
        """``F(coeffs) -> float``: the discrete energy consistent with :meth:`make_nonlinear`.

        Every product and Laplacian is evaluated on the same dealiased grid as the
        nonlinear term, so that the semi-discrete rate is :math:`-\\partial F_h/\\partial
        \\hat u` where the module docstring says so.
        """
        fine = basis.dealiased(basis.check_dealias(dealias))
        if basis.calculus is not None:
            return self._energy_general(basis, fine)
        terms = self._nonlinear_constant(basis, fine)
        return terms.energy

    def _energy_general(self, basis: SpectralBasis, fine: SpectralBasis) -> Callable:
        r"""General-form energy in a basis: :math:`-\tfrac12\langle u, A u\rangle` with the
        basis' own linear part A (no derivatives needed), plus the local and the
        curvature terms on the grid."""
        calc = fine.calculus
        tens = self._calculus_tensors(calc)
        lin = self.linear_rates(basis)
        diagonal = basis.eigenvalues is not None
        c3 = self.coefficients["c"] / 4.0

        def energy_general(c: np.ndarray) -> float:
            u = fine.backward(basis.pad(c, fine))
            u2 = u * u
            e = -0.5 * basis.inner(c, lin * c if diagonal else lin @ c)
            e += fine.integrate((tens["b"] / 3.0) * u2 * u + c3 * u2 * u2)
            if tens.get("da") is not None:
                e += fine.integrate((0.5 * tens["da"]) * u2)
            if _has_gradient_terms(tens):
                e += calc.integrate_gradient_terms(_gradient_terms(u, calc, tens)[0])
            return float(e)

        return energy_general

    # ------------------------------------------------------------------ py-pde rates
    def check_state(self, state: Any) -> None:
        """ValueError unless ``state`` is a real ScalarField on a grid these parameters
        describe (on a sphere surface: of the parameters' radius R/h)."""
        if not isinstance(state, ScalarField):
            raise ValueError(f"state must be a ScalarField, got {type(state).__name__}")
        if np.iscomplexobj(state.data):
            raise ValueError(
                "state holds complex values: the displacement u is real (give state.real)"
            )
        R = self.params.radius
        try:
            view = grid_view(state.grid)
        except ValueError:
            return
        if view == "sphere" and R is not None and not np.isclose(state.grid.radius, R, rtol=1e-9):
            raise ValueError(
                f"the parameters are those of a sphere of R/h = {R:.6g}, but the grid is a "
                f"sphere of radius {state.grid.radius:.6g} h: build the grid with radius="
                f"{R:.6g}, or the parameters with that radius"
            )

    def _general_calculus(self, grid: GridBase) -> Any:
        """The grid itself if it has a varying curvature (it provides the general form's
        calculus), else None."""
        return grid if hasattr(grid, "gradient_terms_adjoint") else None

    def evolution_rate(self, state: ScalarField, t: float = 0) -> ScalarField:  # type: ignore[override]
        """Numpy evaluation of the rate.

        Constant curvature: the Laplacian-only form with py-pde's ``laplace`` (numba in
        py-pde 0.59, which has no numpy Laplacian) and this PDE's boundary conditions.
        Varying curvature: the general form with the grid's spectral calculus.
        """
        self.check_state(state)
        grid = state.grid
        calc = self._general_calculus(grid)
        if calc is not None:
            rate = self.general_rate(state.data, calc, self._grid_tensors(grid))
            return ScalarField(grid, rate, label="evolution rate")
        k = self.coefficients
        lap_u = state.laplace(bc=self.bc)
        lap2_u = lap_u.laplace(bc=self.bc_lap)
        lap_u2 = (state * state).laplace(bc=self.bc).data if self.terms["u2"] else None
        rate = k["gamma0"] * lap_u.data - k["gamma2"] * lap2_u.data - k["a"] * state.data
        rate += nonlinear_rate(state.data, lap_u.data, lap_u2, self._active_coefficients())
        return ScalarField(state.grid, rate, label="evolution rate")

    def _active_coefficients(self) -> Coefficients:
        if self.curvature_terms:
            return self.coefficients
        return dict(self.coefficients, Gamma1=0.0, Gamma2=0.0)

    def _grid_tensors(self, grid: GridBase) -> dict[str, Any]:
        key = ("tensors", type(grid).__qualname__, repr(grid.state))
        if key not in self._discrete_cache:
            self._discrete_cache[key] = self.tensors(grid)
        return self._discrete_cache[key]

    def make_evolution_rate(
        self, state: ScalarField, backend: BackendBase
    ) -> Callable[[np.ndarray, float], np.ndarray]:
        """Rate function for py-pde backends (numba-compiled with the numba backend).

        The same expression as :meth:`evolution_rate`; terms with zero coefficients are
        removed at build time (closure constants for numba). Grids of varying curvature
        run on py-pde's ``numpy`` backend only.
        """
        self.check_state(state)
        grid = state.grid
        calc = self._general_calculus(grid)
        if calc is not None:
            if getattr(backend, "name", backend) != "numpy":
                raise ValueError(
                    f"{type(grid).__name__} has varying curvature: py-pde solvers need "
                    "backend='numpy' for it (or use the spectral solver 'spectral_etd')"
                )
            tens = self._grid_tensors(grid)

            def general_rhs(data: np.ndarray, t: float = 0) -> np.ndarray:
                return self.general_rate(data, calc, tens)

            return general_rhs
        return self._make_constant_rhs(state, backend)

    def _make_constant_rhs(self, state: ScalarField, backend: BackendBase) -> Callable:
        k = self._active_coefficients()
        g0, g2, a = k["gamma0"], k["gamma2"], k["a"]
        b, c, G1, G2h = k["b"], k["c"], k["Gamma1"], 0.5 * k["Gamma2"]
        has_b, has_G1, has_G2 = b != 0.0, G1 != 0.0, G2h != 0.0
        args: dict[str, Any] = {"backend": backend, "dtype": state.dtype}
        laplace = make_laplace(state.grid, self.bc, **args)
        same = self.bc_lap is self.bc
        laplace2 = laplace if same else make_laplace(state.grid, self.bc_lap, **args)

        if has_G1 or has_G2:

            def pde_rhs(state_data: np.ndarray, t: float = 0) -> np.ndarray:
                """Rate with the curvature terms Gamma1, Gamma2 (and b)."""
                lap_u = laplace(state_data)
                u2 = state_data * state_data
                lap_u2 = laplace(u2)
                rate = g0 * lap_u - g2 * laplace2(lap_u) - a * state_data - c * u2 * state_data
                if has_b:
                    rate -= b * u2
                if has_G1:
                    rate += G1 * (0.5 * lap_u2 + state_data * lap_u)
                if has_G2:
                    rate += G2h * state_data * lap_u2
                return rate

        else:

            def pde_rhs(state_data: np.ndarray, t: float = 0) -> np.ndarray:
                """Rate without gradient nonlinearities (planar scenes)."""
                lap_u = laplace(state_data)
                u2 = state_data * state_data
                rate = g0 * lap_u - g2 * laplace2(lap_u) - a * state_data - c * u2 * state_data
                if has_b:
                    rate -= b * u2
                return rate

        return pde_rhs

    # ------------------------------------------------------------------ energy
    def energy(self, state: ScalarField, *, method: str = "auto", dealias: Any = None) -> float:
        r"""Discrete free energy :math:`F_h` of a state (module docstring).

        Args:
            state: the field.
            method: ``"spectral"``: the energy of the grid's spectral discretisation with
                dealiasing ``dealias`` (default: the most accurate the basis has, the
                solver's default), the Lyapunov function of the spectral solver run with
                the same dealiasing; ``"fd"``: py-pde's ``laplace`` with this PDE's ``bc``
                and the grid's cell volumes, the Lyapunov function of
                :meth:`evolution_rate` and of py-pde's solvers on constant-curvature
                grids; ``"auto"`` (default): ``"spectral"`` where the grid has a spectral
                discretisation, else ``"fd"``.
            dealias: dealiasing of the spectral energy (``"none"``, ``"3/2"``, ``"2"``).

        Returns:
            float: :math:`F_h` (units of :math:`h^2` times the coefficient units).
        """
        self.check_state(state)
        method = check_choice("method", method, ("auto", "fd", "spectral"))
        basis = self._basis_or_none(state.grid) if method != "fd" else None
        if method == "spectral" and basis is None:
            basis_for_grid(state.grid)  # raises the error naming the supported grids
        if basis is not None:
            dealias = basis.best_dealias() if dealias is None else dealias
            memo = self._energy_memo
            if (
                memo is not None
                and memo[0] is basis
                and memo[1] == basis.check_dealias(dealias)
                and np.array_equal(memo[2], state.data)
            ):
                return memo[3]
            key = ("energy", id(basis), basis.check_dealias(dealias))
            if key not in self._discrete_cache:
                self._discrete_cache[key] = (basis, self.make_energy(basis, dealias))
            _, func = self._discrete_cache[key]
            return float(func(basis.forward(state.data)))
        calc = self._general_calculus(state.grid)
        if calc is not None:  # varying curvature without a basis (a doubled profile)
            return self.general_energy(state.data, calc, self._grid_tensors(state.grid))
        lap = lambda data: ScalarField(state.grid, data).laplace(bc=self.bc).data  # noqa: E731
        k = self._active_coefficients()
        u = state.data
        lap_u = lap(u)
        lap_u2 = lap(u * u) if k["Gamma2"] != 0.0 else None
        return float(state.grid.integrate(energy_density(u, lap_u, lap_u2, k)))

    def remember_energy(self, basis: Any, dealias: str, data: np.ndarray, value: float) -> None:
        """Note that the field ``data`` (kept, not copied) has spectral energy ``value``
        in ``basis`` with ``dealias``: :meth:`energy` of an equal field returns it
        without transforms (the solver notes the states it hands to the trackers)."""
        self._energy_memo = (basis, parse_dealias(dealias), data, float(value))

    @staticmethod
    def _basis_or_none(grid: GridBase) -> SpectralBasis | None:
        try:
            return basis_for_grid(grid)
        except ValueError:
            return None
