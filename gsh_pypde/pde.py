r"""The generalized Swift-Hohenberg (GSH) equation as a py-pde PDE.

The equation for the normal displacement :math:`u` (lengths in film thickness
:math:`h`) is

.. math::

    \partial_t u = \gamma_0 \Delta u - \gamma_2 \Delta^2 u - a u - b u^2 - c u^3
        + \Gamma_1 \left[ |\nabla u|^2 + 2 u \Delta u \right]
        + \Gamma_2 \left[ u |\nabla u|^2 + u^2 \Delta u \right] ,

the gradient flow :math:`\partial_t u = -\delta F / \delta u` of

.. math::

    F = \int \Big[ \tfrac{\gamma_0}{2} |\nabla u|^2 + \tfrac{\gamma_2}{2} (\Delta u)^2
        + \tfrac{a}{2} u^2 + \tfrac{b}{3} u^3 + \tfrac{c}{4} u^4
        + \Gamma_1 u |\nabla u|^2 + \tfrac{\Gamma_2}{2} u^2 |\nabla u|^2 \Big]\, dA .

With the exact identities :math:`|\nabla u|^2 = \tfrac12 \Delta(u^2) - u \Delta u` and
:math:`u |\nabla u|^2 + u^2 \Delta u = \tfrac12 u \Delta(u^2)` the right-hand side needs
only the Laplacian :math:`L` of the grid,

.. math::

    \partial_t u = \gamma_0 L u - \gamma_2 L(L u) - a u - b u^2 - c u^3
        + \Gamma_1 \left[ \tfrac12 L(u^2) + u L u \right]
        + \tfrac{\Gamma_2}{2} u L(u^2) ,

and so does the energy, after integration by parts
(:math:`\int |\nabla u|^2 = -\int u L u`, :math:`\int u|\nabla u|^2 = -\tfrac12\int u^2 L u`,
:math:`\int u^2 |\nabla u|^2 = -\tfrac14 \int u^2 L(u^2)`):

.. math::

    F_h = \sum_i V_i \Big[ -\tfrac{\gamma_0}{2} u L u + \tfrac{\gamma_2}{2} (L u)^2
        + \tfrac{a}{2} u^2 + \tfrac{b}{3} u^3 + \tfrac{c}{4} u^4
        - \tfrac{\Gamma_1}{2} u^2 L u - \tfrac{\Gamma_2}{8} u^2 L(u^2) \Big]_i .

If the discrete Laplacian is symmetric in the cell-volume inner product
(:math:`V L = L^T V`, true for py-pde's stencils on CartesianGrid, PolarSymGrid and the
conservative SphericalSymGrid stencil with periodic, homogeneous Neumann or homogeneous
Dirichlet conditions) and the same matrix is used for :math:`u`, :math:`L u` and
:math:`u^2`, then the discrete rate is *exactly* :math:`-V^{-1} \partial F_h/\partial u`,
so :math:`dF_h/dt = -\sum_i V_i (\partial_t u_i)^2 \le 0` for the semi-discrete system.
This is why :meth:`GSHPDE.energy` uses the Laplacian-only form and not py-pde's
``gradient_squared`` (which is a different discrete operator and lets :math:`F` rise).

Grids and boundary conditions
-----------------------------
* :class:`~pde.grids.CartesianGrid`: a planar film patch. Periodic axes are periodic;
  on non-periodic axes the default is homogeneous Neumann for :math:`u` *and* for
  :math:`L u` (``bc="auto_periodic_neumann"``, ``bc_lap=None`` meaning "same as bc"),
  i.e. :math:`\partial_n u = \partial_n \Delta u = 0`: zero slope and zero shear force at
  the edge, which keeps the gradient structure above.
* :class:`~pde.grids.PolarSymGrid`: :math:`u(r)` on a planar disk, radially symmetric
  (axisymmetric target patterns of a flat film).
* :class:`~pde.grids.SphericalSymGrid`: :math:`u(r)` radially symmetric in a *solid
  ball*, with the three-dimensional radial Laplacian
  :math:`u'' + 2u'/r`. This is **not** the curved film (py-pde has no grid for the
  surface of a sphere): it is the GSH equation in three space dimensions, useful for
  radially symmetric localized states and, exactly, for the linear growth of the
  eigenmodes :math:`\sin(kr)/r` (tested).

Options buying speed: none here; this module only defines the equation. The stiff
:math:`\Delta^2` term limits explicit py-pde solvers to :math:`dt \lesssim dx^4/(8\gamma_2)`
on 2D grids; see :mod:`gsh_pypde.solvers` for the exponential spectral solver.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from pde.fields import ScalarField
from pde.grids.boundaries import set_default_bc
from pde.pdes.base import SDEBase, expr_prod

from .parameters import GSHParameters

if TYPE_CHECKING:
    from pde.backends import BackendBase
    from pde.grids.boundaries.axes import BoundariesData

__all__ = ["GSHPDE", "energy_density", "nonlinear_rate", "active_terms", "make_laplace"]


#: operators of :func:`make_laplace`, keyed by backend, grid, repr(bc) and dtype
_LAPLACE_CACHE: dict[tuple, Callable] = {}


def make_laplace(grid: Any, bc: Any, *, backend: Any = "default", dtype: Any = None) -> Callable:
    """py-pde's ``laplace`` operator with boundary conditions ``bc`` (correctly cached).

    Works around a py-pde 0.59 cache bug: ``grid.make_operator("laplace", bc=...)`` is
    cached with a key that does not distinguish boundary conditions, so after
    ``bc={"value": 0}`` a request for ``bc={"derivative": 0}`` on an equal grid returns
    the Dirichlet operator. (``field.laplace(bc)`` is not affected.) Here the cache key
    is ``repr(bc)`` of the user's specification.
    """
    from pde.backends import get_backend

    be = get_backend(backend)
    # plain-data specifications have a faithful repr; objects are rebuilt every time
    plain = isinstance(bc, (str, dict, list, tuple))
    key = (be.name, grid._cache_hash(), repr(bc), str(dtype)) if plain else None
    op = _LAPLACE_CACHE.get(key) if plain else None
    if op is not None:
        return op
    make = getattr(type(be).make_operator, "__wrapped__", None)
    if make is None:  # not cached in this py-pde version
        return grid.make_operator("laplace", bc=bc, backend=be, dtype=dtype)
    info = be.get_operator_info(grid, "laplace")
    bcs = grid.get_boundary_conditions(bc, rank=info.rank_in)
    op = make(be, grid, info, bcs=bcs, dtype=dtype)
    if plain:
        _LAPLACE_CACHE[key] = op
    return op


def active_terms(coefficients: dict[str, float]) -> dict[str, bool]:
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
    coefficients: dict[str, float],
) -> np.ndarray:
    r"""Nonlinear part :math:`N(u)` of the rate (everything but :math:`\gamma_0, \gamma_2, a`).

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
    coefficients: dict[str, float],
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


class GSHPDE(SDEBase):
    r"""Generalized Swift-Hohenberg equation for film wrinkling (see module docstring).

    .. math::
        \partial_t u = \gamma_0 \Delta u - \gamma_2 \Delta^2 u - a u - b u^2 - c u^3
            + \Gamma_1 [ |\nabla u|^2 + 2 u \Delta u ]
            + \Gamma_2 [ u |\nabla u|^2 + u^2 \Delta u ] + \sqrt{\text{noise}}\;\xi

    evaluated in the Laplacian-only form
    :math:`\gamma_0 L u - \gamma_2 L(Lu) - a u - b u^2 - c u^3
    + \Gamma_1[\tfrac12 L(u^2) + u L u] + \tfrac{\Gamma_2}{2} u L(u^2)`.

    Args:
        params: the coefficients (:class:`~gsh_pypde.parameters.GSHParameters`).
        bc: boundary conditions of :math:`u`, in py-pde's format. Default
            ``"auto_periodic_neumann"``: periodic on periodic axes, :math:`\partial_n u = 0`
            otherwise. The same conditions are used for :math:`u^2` in :math:`L(u^2)`
            (homogeneous Neumann and Dirichlet conditions carry over to :math:`u^2`).
        bc_lap: boundary conditions of :math:`L u` for the second Laplacian; None (default)
            uses ``bc``, which keeps the discrete gradient structure (Neumann on
            :math:`u` and on :math:`\Delta u` for non-periodic axes). Other choices are
            allowed, but :meth:`energy` is then no longer an exact Lyapunov function.
        noise: variance of additive Gaussian white noise (py-pde convention), >= 0.
        rng: random generator for the noise.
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
    ):
        if not isinstance(params, GSHParameters):
            raise ValueError(
                f"params must be a GSHParameters instance, got {type(params).__name__}"
            )
        noise_f = float(noise)
        if not (math.isfinite(noise_f) and noise_f >= 0):
            raise ValueError(f"noise = {noise!r} is out of range (allowed: noise >= 0)")
        super().__init__(noise=noise_f, rng=rng)
        self.params = params
        self.coefficients = params.coefficients()
        self.terms = active_terms(self.coefficients)
        self.bc = set_default_bc(bc, self.default_bc)
        self.bc_lap = self.bc if bc_lap is None else bc_lap

    # ------------------------------------------------------------------ description
    @property
    def expression(self) -> str:
        """str: the right-hand side in the Laplacian-only form (for display)."""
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

    # ------------------------------------------------------------------ rates
    def _check_state(self, state: Any) -> None:
        if not isinstance(state, ScalarField):
            raise ValueError(f"state must be a ScalarField, got {type(state).__name__}")

    def evolution_rate(self, state: ScalarField, t: float = 0) -> ScalarField:  # type: ignore[override]
        """Numpy evaluation of the rate with py-pde's ``laplace`` operator.

        Uses py-pde's default operator backend for the Laplacian (numba in py-pde 0.59,
        which has no numpy Laplacian); the assembly is plain numpy.
        """
        self._check_state(state)
        k = self.coefficients
        lap_u = state.laplace(bc=self.bc)
        lap2_u = lap_u.laplace(bc=self.bc_lap)
        lap_u2 = (state * state).laplace(bc=self.bc).data if self.terms["u2"] else None
        rate = k["gamma0"] * lap_u.data - k["gamma2"] * lap2_u.data - k["a"] * state.data
        rate += nonlinear_rate(state.data, lap_u.data, lap_u2, k)
        return ScalarField(state.grid, rate, label="evolution rate")

    def make_evolution_rate(
        self, state: ScalarField, backend: BackendBase
    ) -> Callable[[np.ndarray, float], np.ndarray]:
        """Rate function for py-pde backends (numba-compiled with the numba backend).

        The same Laplacian-only expression as :meth:`evolution_rate`; terms with zero
        coefficients are removed at build time (closure constants for numba).
        """
        self._check_state(state)
        k = self.coefficients
        g0, g2, a = k["gamma0"], k["gamma2"], k["a"]
        b, c, G1, G2h = k["b"], k["c"], k["Gamma1"], 0.5 * k["Gamma2"]
        has_b, has_G1, has_G2 = self.terms["b"], self.terms["Gamma1"], self.terms["Gamma2"]
        args: dict[str, Any] = {"backend": backend, "dtype": state.dtype}
        laplace = make_laplace(state.grid, self.bc, **args)
        laplace2 = (
            laplace if self.bc_lap is self.bc else make_laplace(state.grid, self.bc_lap, **args)
        )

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
    def _fd_laplace(self, grid: Any) -> Callable[[np.ndarray], np.ndarray]:
        """py-pde's laplace with ``self.bc`` (via fields: cached correctly, no recompile)."""
        bc = self.bc

        def laplace(data: np.ndarray) -> np.ndarray:
            return ScalarField(grid, data).laplace(bc=bc).data

        return laplace

    def energy(self, state: ScalarField, *, method: str = "fd", dealias: Any = None) -> float:
        r"""Free energy :math:`F_h` in the Laplacian-only form (module docstring).

        Args:
            state: the field.
            method: ``"fd"`` (default) uses py-pde's ``laplace`` with this PDE's ``bc`` and
                the grid's cell volumes: the exact Lyapunov function of
                :meth:`evolution_rate` and of py-pde's solvers on it. ``"spectral"`` uses
                the Fourier Laplacian and quadrature of
                :mod:`gsh_pypde.solvers.basis` (periodic grids only): the Lyapunov
                function of the spectral solver run with the same ``dealias``.
            dealias: dealiasing of the spectral energy (``"none"``, ``"3/2"``, ``"2"``);
                must match the solver's; ignored for ``"fd"``.

        Returns:
            float: :math:`F_h` (units of :math:`h^2` times the coefficient units).
        """
        self._check_state(state)
        if method == "spectral":
            from .solvers.basis import spectral_energy  # lazy: solvers are downstream

            return spectral_energy(self, state, dealias=dealias)
        if method != "fd":
            raise ValueError(f"method = {method!r} is not supported (allowed: 'fd', 'spectral')")
        op = self._fd_laplace(state.grid)
        u = state.data
        lap_u = op(u)
        lap_u2 = op(u * u) if self.terms["Gamma2"] else None
        dens = energy_density(u, lap_u, lap_u2, self.coefficients)
        return float(state.grid.integrate(dens))
