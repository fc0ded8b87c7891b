r"""Sine basis of py-pde's :class:`~pde.grids.SphericalSymGrid` (u(r) in a solid ball).

A field on a SphericalSymGrid is a radially symmetric :math:`u(r)` inside a *solid
ball* of radius R, with the three-dimensional radial Laplacian: it is not the curved
film (see :class:`~gsh_pypde.grids.SphereSurfaceGrid` for that). With :math:`v = r u`
that Laplacian is

.. math:: \Delta u = u'' + \tfrac{2}{r} u' = \frac{1}{r} \frac{d^2 (r u)}{dr^2} ,

so the modes :math:`\phi_n(r) = \sin(k_n r)/r`, :math:`k_n = n\pi/R`, :math:`n = 1..N`,
are its eigenfunctions, :math:`\Delta\phi_n = -k_n^2 \phi_n`, regular at :math:`r = 0`
(:math:`\phi_n(0) = k_n`) and zero at the surface.

**Boundary conditions.** Every mode has :math:`u(R) = 0` and
:math:`\Delta u(R) = 0` (Dirichlet for :math:`u` and for :math:`\Delta u`, a hinged
edge), and the biharmonic term is :math:`k_n^4` with these conditions. py-pde's default
on this grid, and :class:`~gsh_pypde.pde.GSHPDE`'s (``"auto_periodic_neumann"``), is
Neumann :math:`u'(R) = 0` instead: for the finite-difference rate of the same problem
give ``GSHPDE(params, bc={"value": 0})`` (``bc_lap`` then defaults to the same).
With a curvature term (:math:`\Gamma_1 \ne 0`) the solution is less smooth at the
surface than the modes: there :math:`\Delta(u^2) = 2u'(R)^2 \ne 0`, which keeping
:math:`u(R) = 0` must balance by :math:`\gamma_2\Delta^2 u(R) \ne 0`, while every mode
has all even derivatives of :math:`r u` zero at R. The basis takes :math:`\Delta(u^2)`
in the Galerkin sense (by Green's identity the mode coefficients of :math:`L(u^2)` are
those of :math:`\Delta(u^2)`), so expansions converge in the mean, algebraically rather
than spectrally near the surface.

**Transforms.** py-pde's grid is cell-centred, :math:`r_j = (j + \tfrac12)\,\Delta r`,
:math:`\Delta r = R/N`, and :math:`\sin(k_n r_j) = \sin(\pi n (2j+1)/2N)`: analysis
and synthesis of :math:`v_j = r_j u_j` are a DST-II / DST-III pair (``scipy.fft.dst``,
real transforms: the analysis with ``norm="forward"``, the synthesis unnormalised). The
coefficients are the amplitudes :math:`c_n` of :math:`u = \sum_n c_n \sin(k_n r)/r`;
all N modes are kept (the highest, :math:`v_j \propto (-1)^j`, is represented uniquely
by the DST), so ``forward`` is the inverse of ``backward``.

**Quadrature.** The ball's integral :math:`4\pi\int_0^R r^2 f\,dr` by the midpoint rule,
weights :math:`V_j = 4\pi r_j^2 \Delta r`. In it the discrete Laplacian is symmetric
(:math:`\sum_j V_j\, u_j (L w)_j = 4\pi\Delta r \sum_j v_j (D_2 \tilde v)_j` with the
DST's second derivative :math:`D_2`, a symmetric matrix) and the modes are orthogonal,
:math:`\sum_j V_j \phi_n \phi_m = 2\pi R\,\delta_{nm}` (:math:`4\pi R` for
:math:`n = m = N`), so with products on the grid the GSH rate is the exact gradient of
the discrete energy, as for a periodic patch. The domain's measure (``volume``) is the
ball's :math:`\tfrac43\pi R^3`, as py-pde's ``grid.volume``; the rule integrates a
constant to :math:`1 - 1/(4N^2)` of it.

**Dealiasing.** ``"none"`` only: the product of two modes is not a finite sum of modes
(:math:`r\,\phi_n\phi_m = \sin(k_n r)\sin(k_m r)/r`), so no padded grid makes the
quadratic or cubic terms exact.

Importing this module registers the basis for SphericalSymGrids without a hole.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.fft as sfft
from pde.grids import SphericalSymGrid

from ..tools.validation import check_int, check_positive
from .bases import ProductGrid, SpectralBasis, register_basis

__all__ = ["RadialBasis"]


class RadialBasis(SpectralBasis):
    r"""Sine basis :math:`\sin(k_n r)/r` of a solid ball (module docstring).

    Args:
        radius: ball radius R (film thicknesses), > 0.
        n: number of radial cells N (cell-centred points :math:`(j + 1/2) R/N`), >= 2.

    :meth:`extrema` is the default one, the extremes of the grid values (not refined
    between the points).
    """

    supported_dealias = ("none",)

    def __init__(self, radius: float, n: int):
        self.radius = check_positive("radius", radius)
        self.n = check_int("n", n, minimum=2)
        self.shape = (self.n,)
        dr = self.radius / self.n
        self.r = (np.arange(self.n) + 0.5) * dr
        self.wavenumbers = np.arange(1, self.n + 1) * (math.pi / self.radius)
        self.eigenvalues = -(self.wavenumbers**2)
        # DST-II with norm="forward" gives c_n / 2 for n < N and c_N (module docstring)
        self._scale = np.full(self.n, 2.0)
        self._scale[-1] = 1.0
        self.weights = 4.0 * math.pi * self.r**2 * dr
        # sum_j V_j u_j^2 = 2 pi R (sum_{n<N} c_n^2 + 2 c_N^2)
        self._norm_w = 2.0 * math.pi * self.radius * (3.0 - self._scale)

    def __repr__(self) -> str:
        return f"RadialBasis(radius={self.radius:g}, n={self.n})"

    @classmethod
    def from_grid(cls, grid: Any) -> RadialBasis:
        """Basis of a :class:`~pde.grids.SphericalSymGrid` of a full ball (no hole)."""
        ((lo, hi),) = grid.axes_bounds
        if lo != 0:
            raise ValueError(
                f"the radial basis needs a full ball (inner radius 0), got a shell "
                f"r in [{lo:g}, {hi:g}]: use a py-pde solver on GSHPDE for shells"
            )
        return cls(hi, grid.shape[0])

    @property
    def library(self) -> str:
        return "scipy.fft"

    # -- transforms ---------------------------------------------------------------
    def forward(self, values: np.ndarray) -> np.ndarray:
        v = self.r * np.asarray(values, dtype=float)
        return sfft.dst(v, type=2, norm="forward", workers=self.threads) * self._scale

    def backward(self, coeffs: np.ndarray) -> np.ndarray:
        v = sfft.dst(coeffs / self._scale, type=3, norm="backward", workers=self.threads)
        return v / self.r

    def integrate(self, values: np.ndarray) -> float:
        return float(np.dot(self.weights, values))

    @property
    def volume(self) -> float:
        return 4.0 / 3.0 * math.pi * self.radius**3

    def norm(self, coeffs: np.ndarray) -> float:
        return math.sqrt(float(np.dot(self._norm_w, coeffs * coeffs)) / self.volume)

    def inner(self, c1: np.ndarray, c2: np.ndarray) -> float:
        return float(np.dot(self._norm_w, c1 * c2))

    # max_abs_bound: the default (max |u| on the grid from one synthesis, NaN for
    # non-finite coefficients); a DST of N points costs microseconds, and the analytic
    # bound sum_n k_n |c_n| (|sin x| <= x) is loose by a factor of about N for noise

    def product_grid(self, fine: SpectralBasis) -> ProductGrid:
        return RadialProducts(self, fine)


class RadialProducts(ProductGrid):
    """Products of a :class:`RadialBasis` on its own grid: the values as N rows of one
    point, each row with its quadrature weight :math:`4\\pi r_j^2\\Delta r`."""

    def __init__(self, basis: RadialBasis, fine: SpectralBasis):
        if fine is not basis:  # pragma: no cover - RadialBasis.dealiased returns self
            raise ValueError("the radial basis evaluates products on its own grid only")
        super().__init__(basis, fine)
        self.shape2d = (basis.n, 1)
        self.row_weights = np.ascontiguousarray(basis.weights)


@register_basis(SphericalSymGrid)
def _radial_factory(grid: Any) -> SpectralBasis:
    return RadialBasis.from_grid(grid)
