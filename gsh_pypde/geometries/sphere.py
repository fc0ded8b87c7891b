"""The surface of a sphere (``"sphere"``): spherical harmonics on its radius R/h."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

from ..grids import SphereSurfaceGrid
from ..parameters import GSHParameters
from .base import Built, Footprint, Geometry, GeometryOptions, Numerics, option, register
from .cost import BYTES_PER_POINT

__all__ = ["LMAX_PER_KR", "MIN_LMAX_PER_KR", "Sphere", "UnderResolvedWarning"]

#: Default sphere resolution: lmax in units of k_c R (the degree of the most unstable
#: harmonic). Measured (benchmarks/accuracy_speed.py, R/h = 40, t = 300): 2.0 leaves a
#: 2 % error in the energy density, 2.5 about 2e-4.
LMAX_PER_KR = 2.5

#: Below lmax / (k_c R) = this the pattern is under-resolved: a warning.
MIN_LMAX_PER_KR = 1.25

#: Largest degree the sphere grid takes (:class:`~gsh_pypde.grids.SphereSurfaceGrid`).
LMAX_MAX = 4095


class UnderResolvedWarning(UserWarning):
    """The grid resolves the wrinkle wavelength too coarsely for trustworthy results."""


@dataclass(frozen=True)
class SphereOptions(GeometryOptions):
    """Options of the sphere."""

    lmax: int | None = option(
        help=f"spherical harmonic degree (default {LMAX_PER_KR:g} k_c R)",
        kind="int",
        minimum=2,
        maximum=LMAX_MAX,
    )


@register
class Sphere(Geometry):
    """The surface of a sphere of the scene's radius R/h."""

    name = "sphere"
    summary = "the surface of a sphere of radius R/h (spherical harmonics)"
    Options = SphereOptions
    needs_radius = True

    @staticmethod
    def _degree(params: GSHParameters, options: SphereOptions, numerics: Numerics):
        """``(lmax, k_c R, reason)`` for the scene and the options."""
        if params.radius is None:
            raise ValueError(
                "geometry 'sphere' needs a radius: give R/h (--R-over-h, or --kappa, or "
                "--radius with --thickness)"
            )
        kR = params.k_c * params.radius
        lmax = options.lmax
        if lmax is not None:
            return lmax, kR, f"lmax = {lmax} given ({lmax / kR:.3g} k_c R)"
        lmax = max(8, math.ceil(numerics.lmax_per_kR * kR))
        if lmax > LMAX_MAX:
            raise ValueError(
                f"R_over_h = {params.radius:.4g} needs lmax = {lmax} = "
                f"{numerics.lmax_per_kR:g} k_c R (allowed: lmax <= {LMAX_MAX}): give a "
                "smaller R/h, or the accuracy preset 'draft' or an explicit lmax"
            )
        reason = (
            f"lmax = {lmax} = {numerics.lmax_per_kR:g} k_c R (k_c R = {kR:.4g} is the "
            "degree of the most unstable harmonic)"
        )
        return lmax, kR, reason

    def footprint(
        self, params: GSHParameters, options: SphereOptions, numerics: Numerics
    ) -> Footprint:
        lmax, kR, _ = self._degree(params, options, numerics)
        points = (lmax + 2) * (2 * lmax + 2)
        return Footprint(
            points=points,
            bytes=BYTES_PER_POINT["sphere"] * points,
            resolution=lmax / kR,
            finest=4.0 * LMAX_PER_KR,
            flag="lmax" if options.lmax is not None else "R_over_h",
            measure="k_c R (lmax / k_c R)",
        )

    def build(self, params: GSHParameters, options: SphereOptions, numerics: Numerics) -> Built:
        lmax, kR, reason = self._degree(params, options, numerics)
        R = params.radius
        grid = SphereSurfaceGrid(radius=R, lmax=lmax)
        if lmax < MIN_LMAX_PER_KR * kR:
            warnings.warn(
                f"lmax = {lmax} is below {MIN_LMAX_PER_KR:g} k_c R = "
                f"{MIN_LMAX_PER_KR * kR:.3g}: the wrinkles are under-resolved (raise lmax)",
                UnderResolvedWarning,
                stacklevel=3,
            )
        resolution = {"lmax": lmax, "k_c_R": kR, "shape": list(grid.shape), "reason": reason}
        return Built(grid, f"surface of a sphere of radius R/h = {R:.4g}", resolution)
