r"""The torus on its spectral grid (``"torus"``).

The general GSH (SI Eq. 34) with the curvature terms from the metric and curvature
tensors of the surface (:class:`~gsh_pypde.grids.SurfaceOfRevolutionGrid`), raw
coefficients without a radius (by default those of SI Fig. S2), ``b`` constant or SI
Eq. 33c at every point (``local_b``).
A scene of material constants (eta or the moduli, sigma_e, c1) takes every
coefficient that depends on the curvature from the surface, point by point: gamma0 and a
from Table 1 at the local curvature (:func:`~gsh_pypde.parameters.surface_coefficients`),
b from SI Eq. 33c (:func:`~gsh_pypde.pde.material_tensors`); the curvature correction of
the critical strain is the sphere's, applied pointwise, and saddle regions (K < 0), where
no sphere has the local invariants, use the same formulas unmatched to elasticity (the
docs' theory page, "Table 1 on any surface"). A mesh sphere of radius 40 h thus gets the
spectral sphere's coefficients of R/h = 40.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..grids import Torus as TorusSurface
from ..grids import grid_for_wavelength
from ..grids.revolution import grid_shape_for_wavelength
from ..parameters import GSHParameters
from .base import Built, Footprint, Geometry, GeometryOptions, Numerics, option, register
from .cost import BYTES_PER_POINT

__all__ = ["DEFAULT_MESH_SCENE", "DEFAULT_TORUS", "Torus"]

#: The torus of SI Fig. S2(a): radii and raw coefficients (b = 0 as in the paper).
DEFAULT_TORUS: dict[str, Any] = {
    "R1": 80.0,
    "R2": 16.0,
    "scene": {"gamma0": -0.079, "a": 0.017, "c": 0.075, "nu": 0.5},
}

#: Default scene of the closed shapes (spheroid, meshes): the raw coefficients of SI
#: Fig. S1 (a sphere R/h = 80 there: inward hexagons); b = 0 unless given, or SI
#: Eq. 33c with ``local_b``.
DEFAULT_MESH_SCENE: dict[str, Any] = {"gamma0": -0.08, "a": 0.0151, "c": 0.0095, "nu": 0.5}


def _resolution(grid: Any, numerics: Numerics) -> dict[str, Any]:
    return {
        "shape": list(grid.shape),
        "points_per_wavelength": numerics.ppw,
        "reason": f"{numerics.ppw:g} points per wavelength on the longest circles",
    }


@dataclass(frozen=True)
class TorusOptions(GeometryOptions):
    """Options of the torus (and of the torus as a mesh)."""

    R1: float | None = option(help="torus major radius in units of h (default 80)")
    R2: float | None = option(help="torus minor radius in units of h (default 16)")

    def check(self) -> None:
        R1 = DEFAULT_TORUS["R1"] if self.R1 is None else self.R1
        R2 = DEFAULT_TORUS["R2"] if self.R2 is None else self.R2
        if R2 >= R1:
            raise ValueError(f"R2 = {R2!r} must be smaller than R1 = {R1!r} (a ring torus)")

    @property
    def radii(self) -> tuple[float, float]:
        return (
            DEFAULT_TORUS["R1"] if self.R1 is None else self.R1,
            DEFAULT_TORUS["R2"] if self.R2 is None else self.R2,
        )


@register
class Torus(Geometry):
    """The torus of radii R1 > R2 on its spectral grid."""

    name = "torus"
    summary = "a torus of radii R1, R2 (default Fig. S2: its radii and coefficients)"
    Options = TorusOptions
    curvature = "surface"
    t_end = 20000.0  # the patterns of Fig. S2 need t ~ 2e4 (at 6000 not yet formed)
    noise = 0.01
    default_scene = DEFAULT_TORUS["scene"]
    fill_raw = True
    dealias = ("none",)

    def footprint(self, params: GSHParameters, options: TorusOptions, numerics: Numerics):
        n1, n2 = grid_shape_for_wavelength(
            TorusSurface(*options.radii), params.wavelength, points_per_wavelength=numerics.ppw
        )
        # the grid's arrays, and the basis' per-mode eigenvectors (and their transposes)
        eigenvectors = 16.0 * (n1 // 2 + 1) * n2 * n2
        return Footprint(
            points=n1 * n2,
            bytes=BYTES_PER_POINT["patch"] * n1 * n2 + eigenvectors,
            resolution=numerics.ppw,
            finest=4.0 * 8.0,
            flag="R1, R2",
            measure="points per wavelength",
        )

    def build(self, params: GSHParameters, options: TorusOptions, numerics: Numerics) -> Built:
        R1, R2 = options.radii
        grid = grid_for_wavelength(
            TorusSurface(R1, R2), params.wavelength, points_per_wavelength=numerics.ppw
        )
        description = (
            f"torus R1 = {R1:g} h, R2 = {R2:g} h: the general GSH (SI Eq. 34) with the "
            "curvature terms from the metric and curvature tensors"
        )
        return Built(grid, description, _resolution(grid, numerics))
