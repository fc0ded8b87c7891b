"""Grids and their discretisations.

py-pde grids for curved surfaces (:class:`SphereSurfaceGrid`,
:class:`SurfaceOfRevolutionGrid` on a :class:`Torus`, :class:`MeshGrid` on any closed
triangulated surface), the surfaces' geometry (:mod:`~gsh_pypde.grids.surfaces`), and
one discretisation (:class:`~bases.SpectralBasis`) per grid (:class:`FourierBasis` for
periodic planar patches, :class:`SphereBasis`, :class:`RevolutionBasis`,
:class:`MeshBasis`, :class:`RadialBasis` for py-pde's SphericalSymGrid, u(r) in a
solid ball), found with :func:`basis_for_grid`. Importing this package
registers every basis and the grids' spectral operators with py-pde.

.. autosummary::
   :nosignatures:

   ~sphere.SphereSurfaceGrid
   ~revolution.SurfaceOfRevolutionGrid
   ~surfaces.Torus
   ~surfaces.SurfaceGeometry
   ~bases.SpectralBasis
   ~bases.basis_for_grid
   ~bases.field_extrema
   ~fourier.FourierBasis
   ~sphere_basis.SphereBasis
   ~revolution.RevolutionBasis
   ~radial.RadialBasis
   ~sht.make_sht
   ~sht.make_dealiasing_sht
   ~views.grid_view
"""

from __future__ import annotations

from .bases import (
    DEALIAS_OPTIONS,
    SpectralBasis,
    basis_for_grid,
    field_extrema,
    parse_dealias,
    register_basis,
    registered_bases,
)
from .fourier import FourierBasis, fft_size
from .mesh import MeshBasis, MeshGrid, capsule, ellipsoid, icosphere
from .mesh import from_file as mesh_from_file
from .mesh import torus as torus_mesh
from .radial import RadialBasis
from .revolution import RevolutionBasis, SurfaceOfRevolutionGrid, grid_for_wavelength
from .sht import (
    SHT,
    Ducc0SHT,
    ShtnsSHT,
    available_backends,
    make_dealiasing_sht,
    make_sht,
    num_coefficients,
    resize_coefficients,
)
from .sphere import SphereSurfaceCoordinates, SphereSurfaceGrid
from .sphere_basis import SphereBasis
from .surfaces import (
    SURFACES,
    Sphere,
    Spheroid,
    SurfaceGeometry,
    SurfaceOfRevolution,
    Torus,
    laplace_beltrami,
    laplace_beltrami_christoffel,
    surface_from_state,
)
from .views import GRID_VIEWS, grid_view

__all__ = [
    "DEALIAS_OPTIONS",
    "GRID_VIEWS",
    "SHT",
    "SURFACES",
    "Ducc0SHT",
    "FourierBasis",
    "MeshBasis",
    "MeshGrid",
    "RadialBasis",
    "RevolutionBasis",
    "ShtnsSHT",
    "SpectralBasis",
    "Sphere",
    "SphereBasis",
    "SphereSurfaceCoordinates",
    "SphereSurfaceGrid",
    "Spheroid",
    "SurfaceGeometry",
    "SurfaceOfRevolution",
    "SurfaceOfRevolutionGrid",
    "Torus",
    "available_backends",
    "basis_for_grid",
    "capsule",
    "ellipsoid",
    "fft_size",
    "field_extrema",
    "grid_for_wavelength",
    "grid_view",
    "icosphere",
    "laplace_beltrami",
    "laplace_beltrami_christoffel",
    "make_dealiasing_sht",
    "make_sht",
    "mesh_from_file",
    "num_coefficients",
    "parse_dealias",
    "register_basis",
    "registered_bases",
    "resize_coefficients",
    "surface_from_state",
    "torus_mesh",
]
