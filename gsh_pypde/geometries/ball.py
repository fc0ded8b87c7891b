r"""py-pde's :class:`~pde.grids.SphericalSymGrid` (``"spherical-sym"``).

A radially symmetric :math:`u(r)` in a *solid ball* of radius ``size``, with the
three-dimensional radial Laplacian. It is not the curved film (py-pde has no grid for a
sphere surface): it is the GSH equation in three space dimensions for radially symmetric
states, run by the same solver and under the same run contract as every other geometry,
in the sine basis :math:`\sin(k_n r)/r`, :math:`k_n = n\pi/R`
(:class:`~gsh_pypde.grids.RadialBasis`), with products on the grid (dealias ``"none"``
only). Its boundary conditions are those of the basis: :math:`u = 0` and
:math:`\Delta u = 0` at the ball's surface (Dirichlet, where py-pde's default is
Neumann), regular at the centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pde as pypde

from ..parameters import GSHParameters
from .base import Built, Footprint, Geometry, GeometryOptions, Numerics, option, register
from .cost import BYTES_PER_POINT

__all__ = ["BALL_WAVELENGTHS", "Ball"]

#: Default ball radius of the spherical-sym geometry, in wavelengths.
BALL_WAVELENGTHS = 6


@dataclass(frozen=True)
class BallOptions(GeometryOptions):
    """Options of the ball."""

    size: float | None = option(
        help=f"ball radius in units of h (default {BALL_WAVELENGTHS} wavelengths)"
    )
    n: int | None = option(
        help="radial grid points (default 8 per wavelength)", kind="int", minimum=4
    )


@register
class Ball(Geometry):
    """u(r) in a solid ball (module docstring)."""

    name = "spherical-sym"
    summary = "py-pde's SphericalSymGrid: u(r) in a solid ball, not the curved film"
    Options = BallOptions
    dealias = ("none",)
    morphology = "radial"

    @staticmethod
    def _size(params: GSHParameters, options: BallOptions, numerics: Numerics):
        lam = params.wavelength
        radius = BALL_WAVELENGTHS * lam if options.size is None else float(options.size)
        n = options.n
        return radius, (max(8, math.ceil(numerics.ppw * radius / lam)) if n is None else n)

    def footprint(self, params: GSHParameters, options: BallOptions, numerics: Numerics):
        radius, n = self._size(params, options, numerics)
        return Footprint(
            points=n,
            bytes=BYTES_PER_POINT["patch"] * n,
            resolution=n * params.wavelength / radius,
            finest=4.0 * 8.0,
            flag="n" if options.n is not None else "size",
            measure="points per wavelength",
        )

    def build(self, params: GSHParameters, options: BallOptions, numerics: Numerics) -> Built:
        lam = params.wavelength
        radius, n = self._size(params, options, numerics)
        grid = pypde.SphericalSymGrid(radius=radius, shape=n)
        description = (
            "py-pde SphericalSymGrid: u(r) radially symmetric in a solid ball of radius "
            f"{radius:.4g} h, with the 3D radial Laplacian -- not the curved film"
        )
        why = "given" if options.size is not None else f"{BALL_WAVELENGTHS} wavelengths"
        resolution = {
            "radius": radius,
            "shape": [n],
            "dr": radius / n,
            "points_per_wavelength": n * lam / radius,
            "reason": f"ball radius {radius:.4g} h ({why}), {n} radial points",
            "boundary": "u = 0 and Lap u = 0 at r = R (Dirichlet), regular at r = 0",
        }
        return Built(grid, description, resolution)
