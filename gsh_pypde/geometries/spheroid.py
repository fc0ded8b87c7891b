r"""The spheroid of revolution (``"spheroid"``): prolate (C > A) or oblate (C < A).

A closed surface with an equatorial radius A and a polar semi-axis C, discretised as a
triangle mesh with the spheroid's analytic curvature tensor (the mesh machinery of
:mod:`.meshes`, :mod:`._mesh`; the spectral surface-of-revolution basis does not take a doubled
profile). The general GSH of SI Eq. 33-34, raw coefficients without a radius (default
those of SI Fig. S1), ``b`` constant or SI Eq. 33c at every vertex (``local_b``).
A scene of material constants (eta or the moduli, sigma_e, c1) takes every
coefficient that depends on the curvature from the surface, point by point: gamma0 and a
from Table 1 at the local curvature (:func:`~gsh_pypde.parameters.surface_coefficients`),
b from SI Eq. 33c (:func:`~gsh_pypde.pde.material_tensors`); the curvature correction of
the critical strain is the sphere's, applied pointwise, and saddle regions (K < 0), where
no sphere has the local invariants, use the same formulas unmatched to elasticity (the
docs' theory page, "Table 1 on any surface"). A mesh sphere of radius 40 h thus gets the
spectral sphere's coefficients of R/h = 40.

This module is the whole of the geometry: its options, defaults and grid. It shows
what a new surface needs to join every workflow (run, sweep, scan, the command line's
flags and the figures).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..grids import mesh as mesh_grids
from ..parameters import GSHParameters
from ._mesh import (
    MeshGeometry,
    ellipsoid_area,
    mesh_description,
    mesh_footprint,
    mesh_resolution,
    vertices_per_wavelength,
    vpw_option,
)
from .base import Built, GeometryOptions, Numerics, option, register

__all__ = ["DEFAULT_SPHEROID_AXES", "Spheroid"]

#: Default spheroid: prolate 2:1, equatorial radius 24 h and polar semi-axis 48 h
#: (``|H|`` 0.083 at the poles, 0.026 at the equator, in the range of the torus of
#: Fig. S2: 0.023 inner, 0.036 outer equator).
DEFAULT_SPHEROID_AXES = (24.0, 48.0)


@dataclass(frozen=True)
class SpheroidOptions(GeometryOptions):
    """Options of the spheroid of revolution."""

    axes: tuple[float, ...] | None = option(
        help="equatorial radius A and polar semi-axis C in units of h (default 24 48)",
        count=2,
        metavar=("A", "C"),
    )
    vertices_per_wavelength: float | None = vpw_option()


@register
class Spheroid(MeshGeometry):
    """A spheroid of revolution (module docstring)."""

    name = "spheroid"
    summary = "a spheroid of revolution (--axes A C: prolate C > A, oblate C < A)"
    Options = SpheroidOptions

    def footprint(self, params: GSHParameters, options: SpheroidOptions, numerics: Numerics):
        A, C = options.axes or DEFAULT_SPHEROID_AXES
        return mesh_footprint(
            ellipsoid_area(A, A, C), params, options.vertices_per_wavelength, numerics
        )

    def build(self, params: GSHParameters, options: SpheroidOptions, numerics: Numerics) -> Built:
        A, C = options.axes or DEFAULT_SPHEROID_AXES
        vpw, why = vertices_per_wavelength(options.vertices_per_wavelength, numerics)
        grid = mesh_grids.ellipsoid(
            A, A, C, wavelength=params.wavelength, vertices_per_wavelength=vpw
        )
        shape = "sphere" if A == C else ("prolate" if C > A else "oblate")
        what = f"{shape} spheroid of revolution A = {A:g} h, C = {C:g} h"
        return Built(grid, mesh_description(grid, what), mesh_resolution(grid, params, why))
