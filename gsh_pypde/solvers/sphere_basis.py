r"""Spherical-harmonic :class:`~.basis.SpectralBasis` for the sphere-surface grid.

Adapter between :class:`gsh_pypde.grids.sht.SHT` (real fields, complex coefficients
:math:`a_{lm}` for :math:`0 \le m \le l \le l_{max}`, orthonormal :math:`Y_{lm}`) and the
stepper's basis interface, registered for
:class:`~gsh_pypde.grids.sphere.SphereSurfaceGrid`. With it the ETD solver runs the
curved film unchanged: Laplacian eigenvalues :math:`-l(l+1)/R^2`, quadrature
:math:`R^2 \sum_j w_j f_j`, Parseval
:math:`\langle u^2 \rangle = \sum_{lm} \mu_m |a_{lm}|^2 / 4\pi` with :math:`\mu_0 = 1`,
:math:`\mu_{m>0} = 2`.

Dealiasing: ``"3/2"`` and ``"2"`` both use a Gauss-Legendre grid on which every
product of the GSH right-hand side is exact (degree :math:`4 l_{max}`), with
coefficients to :math:`2 l_{max}` so that :math:`u^2` is expanded completely before its
Laplacian is taken (no truncation, see DESIGN notes); ``"none"`` evaluates products on
the simulation grid.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .basis import DEALIAS_OPTIONS, SpectralBasis, parse_dealias, register_basis

__all__ = ["SphereBasis", "SHTBasis"]


class SphereBasis(SpectralBasis):
    """Real spherical-harmonic basis of a sphere of radius ``radius``.

    Args:
        sht: the transform (:class:`gsh_pypde.grids.sht.SHT`).
        radius: sphere radius R (film thicknesses).
    """

    @classmethod
    def from_grid(cls, grid: Any) -> SphereBasis:
        """Basis of a :class:`~gsh_pypde.grids.sphere.SphereSurfaceGrid`."""
        return cls(grid.sht, grid.radius)

    def __init__(self, sht: Any, radius: float):
        self.sht = sht
        self.radius = float(radius)
        self.lmax = int(sht.lmax)
        self.shape = tuple(sht.shape)
        self.eigenvalues = np.asarray(sht.laplacian_eigenvalues(self.radius), dtype=float)
        self._mult = np.where(np.asarray(sht.m) == 0, 1.0, 2.0)
        # |Y_lm| <= sqrt((2l + 1) / 4 pi): bound of max|u| without a synthesis
        self._ymax = np.sqrt((2.0 * np.asarray(sht.ell) + 1.0) / (4.0 * np.pi))

    def __repr__(self) -> str:
        return f"SphereBasis({self.sht!r}, radius={self.radius:g})"

    def forward(self, values: np.ndarray) -> np.ndarray:
        # copies: SHT objects may reuse their output buffers
        return np.array(self.sht.analysis(np.ascontiguousarray(values, dtype=float)))

    def backward(self, coeffs: np.ndarray) -> np.ndarray:
        return np.array(self.sht.synthesis(np.ascontiguousarray(coeffs)))

    def integrate(self, values: np.ndarray) -> float:
        return self.radius**2 * self.sht.integrate(values)

    @property
    def volume(self) -> float:
        return 4.0 * math.pi * self.radius**2

    def norm(self, coeffs: np.ndarray) -> float:
        a = np.abs(coeffs)
        return float(np.sqrt(np.sum(self._mult * a * a) / (4.0 * np.pi)))

    def max_abs_bound(self, coeffs: np.ndarray) -> float:
        return float(np.sum(self._mult * self._ymax * np.abs(coeffs)))

    def dealiased(self, dealias: str) -> SpectralBasis:
        if DEALIAS_OPTIONS[parse_dealias(dealias)] == 1:
            return self
        from ..grids.sht import make_dealiasing_sht

        # products of up to 3 fields of degree L projected onto degree 2L: exact for
        # 2 nlat - 1 >= 4L (u^2 complete to 2L; cubic terms exact on degrees <= L)
        lmax = self.lmax
        fine = make_dealiasing_sht(
            lmax, 2, lmax_coefficients=2 * lmax, backend=self.sht.backend, nthreads=1
        )
        return SphereBasis(fine, self.radius)

    def pad(self, coeffs: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        if fine is self:
            return coeffs
        from ..grids.sht import resize_coefficients

        return resize_coefficients(coeffs, self.lmax, fine.lmax)  # type: ignore[attr-defined]

    def truncate(self, coeffs_fine: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        if fine is self:
            return coeffs_fine
        from ..grids.sht import resize_coefficients

        return resize_coefficients(coeffs_fine, fine.lmax, self.lmax)  # type: ignore[attr-defined]


#: alias
SHTBasis = SphereBasis


def _register() -> None:
    try:
        from ..grids.sphere import SphereSurfaceGrid
    except ImportError:  # sphere support not installed (ducc0 missing)
        return

    @register_basis(SphereSurfaceGrid)
    def _sphere_factory(grid: Any) -> SpectralBasis:
        return SphereBasis.from_grid(grid)


_register()
