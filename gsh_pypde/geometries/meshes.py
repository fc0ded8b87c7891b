r"""Closed triangulated surfaces (:class:`~gsh_pypde.grids.MeshGrid`, P1 finite elements,
one value per vertex): ``"ellipsoid"``, ``"capsule"``, ``"torus-mesh"`` and ``"mesh"``.

An ellipsoid or spheroid with semi-axes ``axes`` (a sphere when they are equal), a capsule
(cylinder of ``capsule_radius`` and ``capsule_length`` closed by hemispheres), the torus
of R1, R2 as a mesh, or any closed mesh from a file (``mesh``, lengths times ``scale`` in
units of h). The general GSH of SI Eq. 33-34 with the curvature tensor of the shape
(analytic for the built-in shapes, estimated by quadric fits for a file), raw
coefficients (default those of SI Fig. S1 for the shapes, of Fig. S2 on the torus mesh)
and ``b`` constant or SI Eq. 33c at every vertex (``local_b``).
A scene of material constants (eta or the moduli, sigma_e, c1) takes every
coefficient that depends on the curvature from the surface, point by point: gamma0 and a
from Table 1 at the local curvature (:func:`~gsh_pypde.parameters.surface_coefficients`),
b from SI Eq. 33c (:func:`~gsh_pypde.pde.material_tensors`); the curvature correction of
the critical strain is the sphere's, applied pointwise, and saddle regions (K < 0), where
no sphere has the local invariants, use the same formulas unmatched to elasticity (the
docs' theory page, "Table 1 on any surface"). A mesh sphere of radius 40 h thus gets the
spectral sphere's coefficients of R/h = 40.

Resolution: the shapes are meshed with ``vertices_per_wavelength`` vertices per
wavelength (wavelength over the mean edge; default from the accuracy preset, 8 for
"standard", at least 8); every mesh must have at least
:data:`~gsh_pypde.grids.mesh.MIN_LOCAL_VERTICES_PER_WAVELENGTH` (7.2) in its coarsest
region (not only on average: chosen from what forms in SI Fig. S1), else it is refused
(a file mesh can be subdivided with ``refine``). Slivers, very obtuse faces and noisy
estimated curvature (scatter of H and K, share of K sign flips, in the summary's
resolution) are warned about; ``curvature_radius`` smooths the estimate, and point data
``H``, ``K`` in the file are used instead of it (this package's sign: H = -1/R on a sphere).
Vertices at the same position are merged (STL soups), closer ones with ``weld``.
Time steps: IMEX ARS(2,2,2) with the sparse linear part implicit
(:mod:`gsh_pypde.solvers.imex`), in the same solver and step controller as every other
surface.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

from ..grids import mesh as mesh_grids
from ..parameters import GSHParameters
from ._mesh import (
    CURVATURE_RADIUS,
    VERTICES_PER_WAVELENGTH,
    MeshGeometry,
    ellipsoid_area,
    mesh_description,
    mesh_footprint,
    mesh_resolution,
    vertices_per_wavelength,
    vpw_option,
)
from .base import Built, GeometryOptions, Numerics, option, register
from .revolution import DEFAULT_TORUS, TorusOptions

__all__ = [
    "DEFAULT_CAPSULE",
    "DEFAULT_ELLIPSOID_AXES",
    "VERTICES_PER_WAVELENGTH",
    "Capsule",
    "Ellipsoid",
    "MeshFile",
    "TorusMesh",
]

#: Default shapes: a prolate spheroid (2:1) and a capsule (units of h). Both have a
#: strongly and a weakly curved region (spheroid: ``|H|`` 0.083 at the poles, 0.026 at
#: the equator; capsule: 1/r on the caps, 1/(2r) on the cylinder), in the range of the
#: torus of Fig. S2 (0.023 inner, 0.036 outer equator).
DEFAULT_ELLIPSOID_AXES = (24.0, 24.0, 48.0)
DEFAULT_CAPSULE = {"radius": 20.0, "length": 60.0}


@dataclass(frozen=True)
class EllipsoidOptions(GeometryOptions):
    """Options of the ellipsoid mesh."""

    axes: tuple[float, ...] | None = option(
        help="semi-axes A B C along x, y, z in units of h (default 24 24 48)",
        count=3,
        metavar=("A", "B", "C"),
    )
    vertices_per_wavelength: float | None = vpw_option()


@register
class Ellipsoid(MeshGeometry):
    """An ellipsoid (a spheroid or a sphere when axes agree) as a triangle mesh."""

    name = "ellipsoid"
    summary = "an ellipsoid as a triangle mesh (--axes A B C; a sphere when equal)"
    Options = EllipsoidOptions

    def footprint(self, params: GSHParameters, options: EllipsoidOptions, numerics: Numerics):
        area = ellipsoid_area(*(options.axes or DEFAULT_ELLIPSOID_AXES))
        return mesh_footprint(area, params, options.vertices_per_wavelength, numerics)

    def build(self, params: GSHParameters, options: EllipsoidOptions, numerics: Numerics) -> Built:
        A, B, C = options.axes or DEFAULT_ELLIPSOID_AXES
        vpw, why = vertices_per_wavelength(options.vertices_per_wavelength, numerics)
        grid = mesh_grids.ellipsoid(
            A, B, C, wavelength=params.wavelength, vertices_per_wavelength=vpw
        )
        what = (
            f"sphere R = {A:g} h" if A == B == C else f"ellipsoid A, B, C = {A:g}, {B:g}, {C:g} h"
        )
        return Built(grid, mesh_description(grid, what), mesh_resolution(grid, params, why))


@dataclass(frozen=True)
class CapsuleOptions(GeometryOptions):
    """Options of the capsule mesh."""

    capsule_radius: float | None = option(help="capsule radius in units of h (default 20)")
    capsule_length: float | None = option(help="capsule cylinder length in units of h (default 60)")
    vertices_per_wavelength: float | None = vpw_option()


@register
class Capsule(MeshGeometry):
    """A cylinder closed by hemispheres, as a triangle mesh."""

    name = "capsule"
    summary = "a capsule as a triangle mesh (--capsule-radius, --capsule-length)"
    Options = CapsuleOptions

    def footprint(self, params: GSHParameters, options: CapsuleOptions, numerics: Numerics):
        r = options.capsule_radius or DEFAULT_CAPSULE["radius"]
        length = options.capsule_length or DEFAULT_CAPSULE["length"]
        area = 4.0 * math.pi * r * r + 2.0 * math.pi * r * length
        return mesh_footprint(area, params, options.vertices_per_wavelength, numerics)

    def build(self, params: GSHParameters, options: CapsuleOptions, numerics: Numerics) -> Built:
        r = options.capsule_radius or DEFAULT_CAPSULE["radius"]
        length = options.capsule_length or DEFAULT_CAPSULE["length"]
        vpw, why = vertices_per_wavelength(options.vertices_per_wavelength, numerics)
        grid = mesh_grids.capsule(
            r, length, wavelength=params.wavelength, vertices_per_wavelength=vpw
        )
        what = f"capsule (cylinder r = {r:g} h, length {length:g} h, hemispherical caps)"
        return Built(grid, mesh_description(grid, what), mesh_resolution(grid, params, why))


@dataclass(frozen=True)
class TorusMeshOptions(TorusOptions):
    """Options of the torus as a mesh."""

    vertices_per_wavelength: float | None = vpw_option()


@register
class TorusMesh(MeshGeometry):
    """The torus of radii R1 > R2 as a triangle mesh (default Fig. S2)."""

    name = "torus-mesh"
    summary = "the torus as a triangle mesh (--R1, --R2; default Fig. S2)"
    Options = TorusMeshOptions
    t_end = 20000.0
    noise = 0.01
    default_scene = DEFAULT_TORUS["scene"]
    fill_raw = True

    def footprint(self, params: GSHParameters, options: TorusMeshOptions, numerics: Numerics):
        R1, R2 = options.radii
        area = 4.0 * math.pi**2 * R1 * R2
        return mesh_footprint(area, params, options.vertices_per_wavelength, numerics)

    def build(self, params: GSHParameters, options: TorusMeshOptions, numerics: Numerics) -> Built:
        R1, R2 = options.radii
        vpw, why = vertices_per_wavelength(options.vertices_per_wavelength, numerics)
        grid = mesh_grids.torus(R1, R2, wavelength=params.wavelength, vertices_per_wavelength=vpw)
        what = f"torus R1 = {R1:g} h, R2 = {R2:g} h"
        return Built(grid, mesh_description(grid, what), mesh_resolution(grid, params, why))


@dataclass(frozen=True)
class MeshFileOptions(GeometryOptions):
    """Options of a mesh read from a file."""

    mesh: str | None = option(
        help="closed triangle mesh file (OBJ, STL, PLY, OFF, VTU, ...)",
        kind="path",
        metavar="FILE",
    )
    scale: float | None = option(help="the file's length unit in units of h (default 1)")
    weld: float | None = option(
        help="merge vertices closer than TOL (units of h, after --scale) to close a "
        "triangle soup (default: only exactly coincident ones, always merged)",
        kind="float",
        minimum=0.0,
        metavar="TOL",
    )
    refine: int | None = option(
        help="subdivide every triangle into 4, N times (edges halved; new vertices on "
        "the surface through the vertex normals), for a mesh too coarse somewhere",
        kind="int",
        minimum=0,
        maximum=4,
        metavar="N",
    )
    curvature_radius: float | None = option(
        help="estimate the curvature by fits over this radius in wavelengths (smoothing a "
        f"noisy mesh; e.g. {CURVATURE_RADIUS:g}) instead of each vertex's 2-ring",
        kind="float",
        minimum=0.25,
        metavar="W",
    )


@register
class MeshFile(MeshGeometry):
    """Any closed triangle mesh from a file (curvature estimated by quadric fits)."""

    name = "mesh"
    summary = "a closed triangle mesh from a file (--mesh FILE [--scale S])"
    Options = MeshFileOptions

    def build(self, params: GSHParameters, options: MeshFileOptions, numerics: Numerics) -> Built:
        path = options.mesh
        if path is None:
            raise ValueError(
                "geometry 'mesh' needs a closed triangle mesh file: --mesh FILE (OBJ, STL, "
                "PLY, OFF, VTU or another format meshio reads)"
            )
        scale = 1.0 if options.scale is None else float(options.scale)
        radius = options.curvature_radius
        try:
            grid = mesh_grids.from_file(
                path,
                scale=scale,
                weld=options.weld or 0.0,
                refine=options.refine or 0,
                fit_radius=None if radius is None else radius * params.wavelength,
            )
        except ImportError as err:
            raise ValueError(f"{err} (the [mesh] extra: pip install 'gsh-pypde[mesh]')") from None
        except ValueError as err:
            raise ValueError(f"{path}: {str(err).replace('(weld=TOL)', '(--weld TOL)')}") from None
        try:
            grid.check_resolution(params.wavelength)
        except ValueError as err:
            raise ValueError(
                f"{path}: {err}; refine it (--refine 1 halves every edge), or give a smaller "
                "--scale if its lengths are not in units of the film thickness"
            ) from None
        _warn_small(grid, params.wavelength, scale)
        what = f"the mesh {str(path)!r} (lengths x {scale:g})"
        why = f"the file's mesh, scaled by {scale:g}" + (
            f", subdivided {options.refine} x (edges halved each time)" if options.refine else ""
        )
        return Built(grid, mesh_description(grid, what), mesh_resolution(grid, params, why))


def _warn_small(grid, wavelength: float, scale: float) -> None:
    """Warn when the surface is too small for a wavelength: its lengths are likely in
    other units than the film thickness (a mesh in mm, say)."""
    radius = math.sqrt(grid.volume / (4.0 * math.pi))
    if radius < wavelength:
        warnings.warn(
            f"the mesh is small: its area is that of a sphere of radius {radius:.3g} h, "
            f"less than one wavelength ({wavelength:.4g} h), so no wrinkles fit; if the "
            f"file's lengths are not in units of the film thickness, give --scale (now "
            f"{scale:g}), the film thicknesses per file unit (e.g. 10 for a file in mm and "
            "h = 0.1 mm)",
            stacklevel=3,
        )
