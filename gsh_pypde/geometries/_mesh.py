"""What the geometries discretised by a triangle mesh share (no geometry is defined here):
surface curvature, the sparse implicit stepper, the resolution option and rule."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from ..grids import mesh as mesh_grids
from ..parameters import GSHParameters, surface_coefficients
from .base import SPARSE_SCHEMES, Footprint, Geometry, Numerics, option
from .cost import BYTES_PER_POINT
from .revolution import DEFAULT_MESH_SCENE

__all__ = [
    "VERTICES_PER_WAVELENGTH",
    "MeshGeometry",
    "mesh_description",
    "mesh_footprint",
    "mesh_resolution",
    "ellipsoid_area",
]

#: Suggested smoothing radius (wavelengths) of the curvature of a noisy file mesh:
#: on a sphere R 30 with a radial jitter of 0.05 h, the fit over 0.75 wavelengths
#: leaves H 2.9 % scattered and 0.95 % biased (the quadric misses the sphere's
#: quartic term over the ball), 0.5 wavelengths 9.4 % scattered
#: (tests/test_mesh.py).
CURVATURE_RADIUS = 0.75

#: Default mesh resolution: vertices per wavelength (wavelength over the mean edge).
#: Measured on icospheres (benchmarks/mesh_ops.py --resolution): the Laplacian
#: eigenvalue at the pattern's wavenumber is 3.8 % low at 8 (6.7 % at 6, 2.4 % at 10;
#: about 2.4 / vpw^2), so the selected wavelength is 1.9 % short (3.4 %, 1.2 %).
VERTICES_PER_WAVELENGTH = 8.0


def vpw_option() -> Any:
    return option(
        help=f"mesh resolution, >= {mesh_grids.MIN_VERTICES_PER_WAVELENGTH:g} vertices per "
        "wavelength (default 8; draft 6, high 12; below 8 a warning: the coarsest "
        "region then has fewer than 7.2, where patterns may differ)",
        kind="float",
        minimum=mesh_grids.MIN_VERTICES_PER_WAVELENGTH,
        metavar="V",
    )


def mesh_description(grid: Any, what: str) -> str:
    curv = {"analytic": "analytic curvature", "quadric": "curvature from quadric fits"}.get(
        grid.curvature_method, f"curvature: {grid.curvature_method}"
    )
    return (
        f"{what} as a triangle mesh ({grid.num_vertices} vertices, P1 finite elements, "
        f"{curv}): the general GSH (SI Eq. 33-34) with the curvature tensor of the surface"
    )


def mesh_resolution(grid: Any, params: GSHParameters, why: str) -> dict[str, Any]:
    """The resolution of a mesh for the summary: mean and coarsest-region vertices per
    wavelength (refused below the floor), face quality and, for curvature not known
    analytically, its quality (:meth:`~gsh_pypde.grids.MeshGrid.curvature_quality`);
    slivers, very obtuse faces and noisy curvature are warned about."""
    try:  # a file mesh was refused before (MeshFile.build); a shape's was chosen
        grid.check_resolution(params.wavelength)
    except ValueError as err:
        warnings.warn(
            f"{err}: below the floor chosen from SI Fig. S1, where an icosphere at 6 "
            "vertices per wavelength formed a hybrid instead of hexagons; use 8 or more "
            "(--vertices-per-wavelength, accuracy 'standard')",
            stacklevel=2,
        )
    vpw = grid.vertices_per_wavelength(params.wavelength)
    local = float(grid.local_vertices_per_wavelength(params.wavelength).min())
    faces = grid.face_quality()
    _warn_faces(faces)
    out = {
        "num_vertices": grid.num_vertices,
        "num_faces": grid.num_faces,
        "mean_edge": grid.mean_edge_length,
        "vertices_per_wavelength": vpw,
        "min_local_vertices_per_wavelength": local,
        "faces": faces,
        "reason": f"{why}: {grid.num_vertices} vertices, mean edge "
        f"{grid.mean_edge_length:.3g} h, {vpw:.3g} vertices per wavelength "
        f"lambda = {params.wavelength:.4g} h ({local:.3g} in the coarsest region)",
    }
    if params.eta is not None:  # a material scene: the wavelength follows the curvature
        out.update(_local_wavelength(grid, params))
    if grid.curvature_method != "analytic":
        out["curvature_quality"] = quality = grid.curvature_quality(params.wavelength)
        _warn_curvature(quality)
    return out


def _local_wavelength(grid: Any, params: GSHParameters) -> dict[str, Any]:
    """The resolution at the local wavelength of a material scene, 2 pi / k_c with k_c
    from the local gamma0 (Table 1 at the local curvature: shorter where the surface is
    more curved), warned about below the floor the scene's wavelength is held to."""
    inv = grid.point_invariants()
    gamma0 = surface_coefficients(params, inv["H"], inv["K"])["gamma0"]
    lam = 2.0 * np.pi / np.sqrt(np.abs(gamma0) / (2.0 * params.gamma2))
    local = lam / grid.local_edge_lengths
    worst = int(np.argmin(local))
    floor = mesh_grids.MIN_LOCAL_VERTICES_PER_WAVELENGTH
    if local[worst] < floor:
        where = ", ".join(f"{x:.4g}" for x in grid.vertices[worst])
        warnings.warn(
            f"at the local wavelength of the surface's curvature (gamma0 of Table 1 there; "
            f"{lam[worst]:.4g} h near vertex {worst} at ({where}), {params.wavelength:.4g} h "
            f"planar) the mesh has {local[worst]:.3g} vertices per wavelength, below "
            f"{floor:g}: the wrinkles are under-resolved there (a finer mesh: "
            "--vertices-per-wavelength, --refine)",
            stacklevel=3,
        )
    return {
        "shortest_local_wavelength": float(lam.min()),
        "min_vertices_per_local_wavelength": float(local[worst]),
    }


def _warn_faces(faces: dict[str, Any]) -> None:
    if faces["slivers"] or faces["obtuse"]:
        warnings.warn(
            f"{faces['slivers']} sliver faces (smallest angle < {mesh_grids.SLIVER_ANGLE:g} "
            f"deg; worst {faces['min_angle']:.3g} deg, face {faces['worst_sliver']}) and "
            f"{faces['obtuse']} very obtuse faces (angle > {mesh_grids.OBTUSE_ANGLE:g} deg; "
            f"worst {faces['max_angle']:.4g} deg, face {faces['worst_obtuse']}): the "
            "Laplacian's cotangent weights are large there; remesh for even triangles",
            stacklevel=3,
        )


def _warn_curvature(q: dict[str, Any]) -> None:
    bounds = (
        ("H_scatter", mesh_grids.MAX_H_SCATTER, "scatter of H"),
        ("K_scatter", mesh_grids.MAX_K_SCATTER, "scatter of K"),
        ("K_sign_flips", mesh_grids.MAX_K_FLIPS, "share of K sign flips"),
    )
    bad = [
        f"{what} {100 * q[key]:.3g} % > {100 * bound:g} %"
        for key, bound, what in bounds
        if q[key] > bound
    ]
    if bad:
        warnings.warn(
            f"noisy curvature ({q['method']}): {', '.join(bad)} about its average over "
            f"{q['radius']:.3g} h; smooth it with --curvature-radius 0.75 (a fit over 0.75 "
            "wavelengths), or supply H and K as point data of the file",
            stacklevel=3,
        )


def vertices_per_wavelength(given: float | None, numerics: Numerics) -> tuple[float, str]:
    if given is None:
        return float(numerics.vpw), f"{numerics.vpw:g} vertices per wavelength (preset)"
    return float(given), f"{given:g} vertices per wavelength (given)"


class MeshGeometry(Geometry):
    """What every mesh geometry shares: surface curvature, the sparse implicit stepper."""

    curvature = "surface"
    default_scene = DEFAULT_MESH_SCENE
    schemes = SPARSE_SCHEMES
    dealias = ("none",)


def mesh_footprint(
    area: float, params: GSHParameters, given_vpw: float | None, numerics: Numerics
) -> Footprint:
    """The cost of meshing a surface of this area: a triangulation of mean edge
    l = wavelength / vpw has about area / (sqrt(3)/2 l^2) vertices (two equilateral
    triangles per vertex)."""
    vpw, _ = vertices_per_wavelength(given_vpw, numerics)
    edge = params.wavelength / vpw
    n = int(area / (0.5 * math.sqrt(3.0) * edge * edge)) + 1
    return Footprint(
        points=n,
        bytes=BYTES_PER_POINT["mesh"] * n,
        resolution=vpw,
        finest=4.0 * VERTICES_PER_WAVELENGTH,
        flag="vertices_per_wavelength",
        measure="vertices per wavelength",
    )


def ellipsoid_area(A: float, B: float, C: float) -> float:
    """Surface area of an ellipsoid, Knud Thomsen's formula (within 1.1 %, enough for
    a cost estimate)."""
    p = 1.6075
    mean = ((A * B) ** p + (A * C) ** p + (B * C) ** p) / 3.0
    return 4.0 * math.pi * mean ** (1.0 / p)
