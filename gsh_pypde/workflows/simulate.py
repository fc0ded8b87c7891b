r"""Building blocks of every run: grids from the physics, the solver, and one call that
evolves a state under the guard, the steady-state stop, the monitor and trackers.

Geometries (:data:`GEOMETRIES`) and what they model:

``"planar"``
    a periodic planar patch with a flat metric and the scene's constant coefficients.
    For a flat film that is the film. With a curvature (R/h given), the coefficients are
    those of a sphere of that radius (Table 1: :math:`b, \Gamma_1, \Gamma_2` and the
    :math:`\kappa^2` parts of :math:`\gamma_0` and :math:`a`), but the metric stays
    flat and the patch periodic: it is a model of the curvature's effect on the local
    pattern selection, not a piece of the sphere. It drops the curvature of the
    Laplacian (the sphere's spectrum :math:`l(l+1)/R^2` against :math:`k^2`) and the
    topology (a closed sphere forces twelve five-fold defects), and the default patch
    of about :data:`PATCH_WAVELENGTHS` wavelengths is not small against R (at R/h = 40,
    eta 0.328 it is 2.7 R wide). Measured against the sphere: labels and amplitudes
    agree to 1-4 % for R/h >= 40, while at R/h = 20 the patch overestimates the
    hexagon amplitude by 25 % (see :mod:`gsh_pypde.workflows.scans`).
``"sphere"``
    the surface of a sphere of radius R/h (spherical harmonics).
``"torus"``
    a torus with radii R1, R2 (the general GSH of SI Eq. 34; curvature terms from the
    geometry; raw coefficients, by default those of SI Fig. S2).
``"ellipsoid"``, ``"capsule"``, ``"torus-mesh"``, ``"mesh"``
    closed triangulated surfaces (:class:`~gsh_pypde.grids.MeshGrid`, P1 finite elements,
    one value per vertex): an ellipsoid or spheroid with semi-axes ``axes`` (a sphere when
    they are equal), a capsule (cylinder of ``capsule_radius`` and ``capsule_length``
    closed by hemispheres), the torus of R1, R2 as a mesh, or any closed mesh from a file
    (``mesh``, lengths times ``scale`` in units of h). The general GSH of SI Eq. 33-34 with
    the curvature tensor of the shape (analytic for the built-in shapes, estimated by
    quadric fits for a file), raw coefficients (default those of SI Fig. S1 for the
    shapes, of Fig. S2 on the torus mesh) and ``b`` constant or SI Eq. 33c at every
    vertex (``local_b``). Resolution: the shapes are meshed with
    ``vertices_per_wavelength`` vertices per wavelength (wavelength over the mean edge;
    default from the accuracy preset, 8 for "standard"); a file mesh must have at least
    :data:`~gsh_pypde.grids.mesh.MIN_VERTICES_PER_WAVELENGTH` (6: the Laplacian
    eigenvalue at the wavenumber is then 6.7 % low and the selected wavelength 3.4 %
    short, measured), else it is refused. Time steps: IMEX ARS(2,2,2) with the sparse
    linear part implicit (:mod:`gsh_pypde.solvers.imex`), in the same solver and step
    controller as every other surface.
``"spherical-sym"``
    py-pde's SphericalSymGrid: a radially symmetric :math:`u(r)` in a *solid ball* of
    radius ``size``, with the three-dimensional radial Laplacian. It is not the curved
    film (py-pde has no grid for a sphere surface): it is the GSH equation in three
    space dimensions for radially symmetric states, run with py-pde's explicit solver.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pde as pypde

from ..grids import SphereSurfaceGrid, Torus, fft_size, grid_for_wavelength
from ..grids import mesh as mesh_grids
from ..grids.bases import basis_for_grid
from ..parameters import GSHParameters
from ..pde import GSHPDE
from ..solvers import (
    DEFAULT_SCHEME,
    DEFAULT_TOLERANCE,
    SimulationDivergedError,
    SimulationInterrupted,
    SpectralETDSolver,
)
from ..solvers.spectral import SPARSE_DEFAULT_SCHEME
from ..tools.validation import check_choice, check_int, check_range, check_time_range
from ..trackers import SteadyStateTracker
from .monitor import RunMonitor

__all__ = [
    "ACCURACY_PRESETS",
    "DEFAULT_CAPSULE",
    "DEFAULT_ELLIPSOID_AXES",
    "DEFAULT_MESH_SCENE",
    "DEFAULT_T_END",
    "DEFAULT_TORUS",
    "Evolution",
    "GEOMETRIES",
    "GEOMETRY_OPTIONS",
    "LMAX_PER_KR",
    "MESH_GEOMETRIES",
    "MIN_POINTS_PER_WAVELENGTH",
    "PATCH_WAVELENGTHS",
    "POINTS_PER_WAVELENGTH",
    "SURFACE_GEOMETRIES",
    "VERTICES_PER_WAVELENGTH",
    "SolverOptions",
    "UnderResolvedWarning",
    "choose_planar_grid",
    "evolve",
    "make_grid",
    "make_solver",
    "preset",
    "random_state",
]

_logger = logging.getLogger(__name__)

#: Geometries a simulation can use (module docstring).
GEOMETRIES = (
    "planar",
    "sphere",
    "torus",
    "spherical-sym",
    "ellipsoid",
    "capsule",
    "torus-mesh",
    "mesh",
)

#: Geometries discretised by a triangle mesh (:class:`~gsh_pypde.grids.MeshGrid`).
MESH_GEOMETRIES = ("ellipsoid", "capsule", "torus-mesh", "mesh")

#: Geometries whose curvature comes from the surface (the general form of SI Eq. 34):
#: raw coefficients without a radius, ``b`` constant or local (SI Eq. 33c).
SURFACE_GEOMETRIES = ("torus", *MESH_GEOMETRIES)

#: Resolution settings that apply to each geometry (any other is an error).
GEOMETRY_OPTIONS: dict[str, tuple[str, ...]] = {
    "planar": ("size", "n"),
    "sphere": ("lmax",),
    "torus": ("R1", "R2"),
    "spherical-sym": ("size", "n"),
    "ellipsoid": ("axes", "vertices_per_wavelength"),
    "capsule": ("capsule_radius", "capsule_length", "vertices_per_wavelength"),
    "torus-mesh": ("R1", "R2", "vertices_per_wavelength"),
    "mesh": ("mesh", "scale"),
}

#: Default shapes: a prolate spheroid (2:1) and a capsule (units of h). Both have a
#: strongly and a weakly curved region (spheroid: ``|H|`` 0.083 at the poles, 0.026 at the
#: equator; capsule: 1/r on the caps, 1/(2r) on the cylinder), in the range of the
#: torus of Fig. S2 (0.023 inner, 0.036 outer equator).
DEFAULT_ELLIPSOID_AXES = (24.0, 24.0, 48.0)
DEFAULT_CAPSULE = {"radius": 20.0, "length": 60.0}

#: Default scene of the mesh shapes: the raw coefficients of SI Fig. S1 (a sphere R/h =
#: 80 there: inward hexagons); b = 0 unless given, or SI Eq. 33c with ``local_b``.
DEFAULT_MESH_SCENE: dict[str, Any] = {"gamma0": -0.08, "a": 0.0151, "c": 0.0095, "nu": 0.5}

#: The torus of SI Fig. S2(a): radii and raw coefficients (b = 0 as in the paper).
DEFAULT_TORUS: dict[str, Any] = {
    "R1": 80.0,
    "R2": 16.0,
    "scene": {"gamma0": -0.079, "a": 0.017, "c": 0.075, "nu": 0.5},
}

#: Default simulated time per geometry: the torus patterns of Fig. S2 need t ~ 2e4
#: (at t = 6000 the inner stripes have not formed yet, measured).
DEFAULT_T_END: dict[str, float] = {
    "planar": 2000.0,
    "sphere": 2000.0,
    "torus": 20000.0,
    "spherical-sym": 2000.0,
    "ellipsoid": 2000.0,
    "capsule": 2000.0,
    "torus-mesh": 20000.0,
    "mesh": 2000.0,
}

#: Default resolution: points per planar wavelength (spectral accuracy makes 8 enough
#: for energies and amplitudes to about 1e-3; see benchmarks/accuracy_speed.py).
POINTS_PER_WAVELENGTH = 8
#: Largest length (size, R1, R2) a grid accepts, in units of h: far beyond any film a
#: continuum theory describes, and small enough that integrals stay finite.
MAX_LENGTH = 1e8

#: Default planar patch size in wavelengths.
PATCH_WAVELENGTHS = 12
#: Default ball radius of the spherical-sym geometry, in wavelengths.
BALL_WAVELENGTHS = 6
#: Default sphere resolution: lmax in units of k_c R (the degree of the most unstable
#: harmonic). Measured (benchmarks/accuracy_speed.py, R/h = 40, t = 300): 2.0 leaves a
#: 2 % error in the energy density, 2.5 about 2e-4.
LMAX_PER_KR = 2.5

#: Default mesh resolution: vertices per wavelength (wavelength over the mean edge).
#: Measured on icospheres (benchmarks/mesh_ops.py --resolution): the Laplacian
#: eigenvalue at the pattern's wavenumber is 3.8 % low at 8 (6.7 % at 6, 2.4 % at 10;
#: about 2.4 / vpw^2), so the selected wavelength is 1.9 % short (3.4 %, 1.2 %).
VERTICES_PER_WAVELENGTH = 8.0

#: Below this many points per wavelength (planar, torus) or lmax / (k_c R) (sphere)
#: the pattern is under-resolved: a warning.
MIN_POINTS_PER_WAVELENGTH = 5.0
MIN_LMAX_PER_KR = 1.25

#: Accuracy presets: resolution, solver tolerance and time stepper. What each costs and
#: buys is measured by benchmarks/accuracy_speed.py (table in the docs). The dealiasing
#: is the most accurate the grid's basis has ("2" on patches and spheres, "none" on the
#: torus, whose basis evaluates products on its grid).
ACCURACY_PRESETS: dict[str, dict[str, Any]] = {
    "draft": {
        "ppw": 6.0,
        "lmax_per_kR": 2.0,
        "vpw": mesh_grids.MIN_VERTICES_PER_WAVELENGTH,
        "tolerance": 1e-3,
        "scheme": DEFAULT_SCHEME,
    },
    "standard": {
        "ppw": 8.0,
        "lmax_per_kR": LMAX_PER_KR,
        "vpw": VERTICES_PER_WAVELENGTH,
        "tolerance": DEFAULT_TOLERANCE,
        "scheme": DEFAULT_SCHEME,
    },
    "high": {
        "ppw": 12.0,
        "lmax_per_kR": 3.5,
        "vpw": 12.0,
        "tolerance": 1e-5,
        "scheme": DEFAULT_SCHEME,
    },
}


class UnderResolvedWarning(UserWarning):
    """The grid resolves the wrinkle wavelength too coarsely for trustworthy results."""


def preset(name: str) -> dict[str, Any]:
    """Settings of an accuracy preset (ValueError naming the allowed ones)."""
    check_choice("accuracy", name, list(ACCURACY_PRESETS))
    return dict(ACCURACY_PRESETS[name])


# ---------------------------------------------------------------------- grids
def choose_planar_grid(
    params: GSHParameters,
    size: float | None,
    n: int | None,
    *,
    ppw: float = POINTS_PER_WAVELENGTH,
) -> tuple[tuple[float, float], tuple[int, int], str]:
    r"""Patch lengths and points from the wavelength, and a sentence saying why.

    The patch is commensurate with the ideal hexagonal lattice of wavenumber
    :math:`k_c` (SI Eq. 71, periods :math:`4\pi/k_c` along x and
    :math:`4\pi/(\sqrt3 k_c)` along y), so that hexagons and stripes along x both fit
    without strain: ``size`` is the approximate side, rounded to whole lattice cells.
    ``n`` (points along x) defaults to ``ppw`` points per wavelength; y gets the same
    spacing as closely as an FFT-friendly count allows.
    """
    k = params.k_c
    lam = params.wavelength
    cell_x, cell_y = 4 * math.pi / k, 4 * math.pi / (math.sqrt(3) * k)
    if size is None:
        size = PATCH_WAVELENGTHS * lam
        why_size = f"about {PATCH_WAVELENGTHS} wavelengths"
    else:
        why_size = f"about the given {size:.4g} h"
    mx = max(1, round(size / cell_x))
    my = max(1, round(size / cell_y))
    Lx, Ly = mx * cell_x, my * cell_y
    if n is None:
        nx = fft_size(math.ceil(ppw * Lx / lam))
        why_n = f"{ppw:g} points per wavelength, FFT-friendly"
    else:
        nx = int(n)
        why_n = "given"
    ny = fft_size(math.ceil(nx * Ly / Lx))
    reason = (
        f"patch {Lx:.4g} x {Ly:.4g} h ({why_size}, {mx} x {my} hexagon cells), grid "
        f"{nx} x {ny} ({why_n}): dx = {Lx / nx:.3g} h, {nx * lam / Lx:.3g} points per "
        f"wavelength lambda = {lam:.4g} h"
    )
    return (Lx, Ly), (nx, ny), reason


def _planar_grid(params: GSHParameters, opts: dict[str, Any], num: dict[str, Any]):
    (Lx, Ly), (nx, ny), reason = choose_planar_grid(
        params, opts.get("size"), opts.get("n"), ppw=num["ppw"]
    )
    grid = pypde.CartesianGrid([[0, Lx], [0, Ly]], [nx, ny], periodic=True)
    if params.radius is not None:
        description = (
            f"periodic planar patch {Lx:.4g} x {Ly:.4g} h with the constant coefficients "
            f"of a sphere R/h = {params.radius:.4g} on a flat metric: a model of the "
            "curvature's effect on the local pattern, not a piece of the sphere (the "
            f"patch is {Lx / params.radius:.2g} R wide; no metric curvature, no "
            "topological defects; use geometry 'sphere' for the shell)"
        )
    else:
        description = f"periodic planar patch {Lx:.4g} x {Ly:.4g} h of a flat film"
    resolution = {
        "lengths": [Lx, Ly],
        "shape": [nx, ny],
        "dx": Lx / nx,
        "points_per_wavelength": nx * params.wavelength / Lx,
        "reason": reason,
    }
    return grid, description, resolution


def _ball_grid(params: GSHParameters, opts: dict[str, Any], num: dict[str, Any]):
    lam = params.wavelength
    size = opts.get("size")
    radius = BALL_WAVELENGTHS * lam if size is None else float(size)
    n = opts.get("n")
    n = max(8, math.ceil(num["ppw"] * radius / lam)) if n is None else int(n)
    grid = pypde.SphericalSymGrid(radius=radius, shape=n)
    description = (
        "py-pde SphericalSymGrid: u(r) radially symmetric in a solid ball of radius "
        f"{radius:.4g} h, with the 3D radial Laplacian -- not the curved film"
    )
    why = "given" if size is not None else f"{BALL_WAVELENGTHS} wavelengths"
    resolution = {
        "radius": radius,
        "shape": [n],
        "dr": radius / n,
        "points_per_wavelength": n * lam / radius,
        "reason": f"ball radius {radius:.4g} h ({why}), {n} radial points",
    }
    return grid, description, resolution


def _sphere_grid(params: GSHParameters, opts: dict[str, Any], num: dict[str, Any]):
    if params.radius is None:
        raise ValueError(
            "geometry 'sphere' needs a radius: give R/h (--R-over-h, or --kappa, or "
            "--radius with --thickness)"
        )
    R = params.radius
    kR = params.k_c * R
    lmax = opts.get("lmax")
    if lmax is None:
        lmax = max(8, math.ceil(num["lmax_per_kR"] * kR))
        reason = (
            f"lmax = {lmax} = {num['lmax_per_kR']:g} k_c R (k_c R = {kR:.4g} is the degree "
            "of the most unstable harmonic)"
        )
    else:
        lmax = int(lmax)
        reason = f"lmax = {lmax} given ({lmax / kR:.3g} k_c R)"
    grid = SphereSurfaceGrid(radius=R, lmax=lmax)
    if lmax < MIN_LMAX_PER_KR * kR:
        warnings.warn(
            f"lmax = {lmax} is below {MIN_LMAX_PER_KR:g} k_c R = "
            f"{MIN_LMAX_PER_KR * kR:.3g}: the wrinkles are under-resolved (raise lmax)",
            UnderResolvedWarning,
            stacklevel=3,
        )
    resolution = {"lmax": lmax, "k_c_R": kR, "shape": list(grid.shape), "reason": reason}
    return grid, f"surface of a sphere of radius R/h = {R:.4g}", resolution


def _torus_grid(params: GSHParameters, opts: dict[str, Any], num: dict[str, Any]):
    if params.radius is not None:
        raise ValueError(
            "the torus takes its curvature from --R1 and --R2: give no --kappa, --R-over-h "
            "or --radius"
        )
    R1 = opts.get("R1") or DEFAULT_TORUS["R1"]
    R2 = opts.get("R2") or DEFAULT_TORUS["R2"]
    surface = Torus(R1, R2)
    grid = grid_for_wavelength(surface, params.wavelength, points_per_wavelength=num["ppw"])
    description = (
        f"torus R1 = {R1:g} h, R2 = {R2:g} h: the general GSH (SI Eq. 34) with the "
        "curvature terms from the metric and curvature tensors"
    )
    resolution = {
        "shape": list(grid.shape),
        "points_per_wavelength": num["ppw"],
        "reason": f"{num['ppw']:g} points per wavelength on the longest circles, odd counts",
    }
    return grid, description, resolution


def _no_radius(params: GSHParameters, geometry: str) -> None:
    if params.radius is not None:
        raise ValueError(
            f"geometry {geometry!r} takes its curvature from the shape: give no --kappa, "
            "--R-over-h or --radius"
        )


def _mesh_description(grid: Any, what: str) -> str:
    curv = {"analytic": "analytic curvature", "quadric": "curvature from quadric fits"}.get(
        grid.curvature_method, f"curvature: {grid.curvature_method}"
    )
    return (
        f"{what} as a triangle mesh ({grid.num_vertices} vertices, P1 finite elements, "
        f"{curv}): the general GSH (SI Eq. 33-34) with the curvature tensor of the surface"
    )


def _mesh_resolution(grid: Any, params: GSHParameters, why: str) -> dict[str, Any]:
    grid.check_resolution(params.wavelength)
    vpw = grid.vertices_per_wavelength(params.wavelength)
    return {
        "num_vertices": grid.num_vertices,
        "num_faces": grid.num_faces,
        "mean_edge": grid.mean_edge_length,
        "vertices_per_wavelength": vpw,
        "reason": f"{why}: {grid.num_vertices} vertices, mean edge "
        f"{grid.mean_edge_length:.3g} h, {vpw:.3g} vertices per wavelength "
        f"lambda = {params.wavelength:.4g} h",
    }


def _vpw(opts: dict[str, Any], num: dict[str, Any]) -> tuple[float, str]:
    vpw = opts.get("vertices_per_wavelength")
    if vpw is None:
        return float(num["vpw"]), f"{num['vpw']:g} vertices per wavelength (preset)"
    return float(vpw), f"{vpw:g} vertices per wavelength (given)"


def _ellipsoid_grid(params: GSHParameters, opts: dict[str, Any], num: dict[str, Any]):
    _no_radius(params, "ellipsoid")
    A, B, C = opts.get("axes") or DEFAULT_ELLIPSOID_AXES
    vpw, why = _vpw(opts, num)
    grid = mesh_grids.ellipsoid(A, B, C, wavelength=params.wavelength, vertices_per_wavelength=vpw)
    what = f"sphere R = {A:g} h" if A == B == C else f"ellipsoid A, B, C = {A:g}, {B:g}, {C:g} h"
    return grid, _mesh_description(grid, what), _mesh_resolution(grid, params, why)


def _capsule_grid(params: GSHParameters, opts: dict[str, Any], num: dict[str, Any]):
    _no_radius(params, "capsule")
    r = opts.get("capsule_radius") or DEFAULT_CAPSULE["radius"]
    length = opts.get("capsule_length") or DEFAULT_CAPSULE["length"]
    vpw, why = _vpw(opts, num)
    grid = mesh_grids.capsule(r, length, wavelength=params.wavelength, vertices_per_wavelength=vpw)
    what = f"capsule (cylinder r = {r:g} h, length {length:g} h, hemispherical caps)"
    return grid, _mesh_description(grid, what), _mesh_resolution(grid, params, why)


def _torus_mesh_grid(params: GSHParameters, opts: dict[str, Any], num: dict[str, Any]):
    _no_radius(params, "torus-mesh")
    R1 = opts.get("R1") or DEFAULT_TORUS["R1"]
    R2 = opts.get("R2") or DEFAULT_TORUS["R2"]
    vpw, why = _vpw(opts, num)
    grid = mesh_grids.torus(R1, R2, wavelength=params.wavelength, vertices_per_wavelength=vpw)
    what = f"torus R1 = {R1:g} h, R2 = {R2:g} h"
    return grid, _mesh_description(grid, what), _mesh_resolution(grid, params, why)


def _file_mesh_grid(params: GSHParameters, opts: dict[str, Any], num: dict[str, Any]):
    _no_radius(params, "mesh")
    path = opts.get("mesh")
    if path is None:
        raise ValueError(
            "geometry 'mesh' needs a closed triangle mesh file: --mesh FILE (OBJ, STL, PLY, "
            "OFF, VTU or another format meshio reads)"
        )
    scale = 1.0 if opts.get("scale") is None else float(opts["scale"])
    try:
        grid = mesh_grids.from_file(path, scale=scale)
    except ImportError as err:
        raise ValueError(f"{err} (the [mesh] extra: pip install 'gsh-pypde[mesh]')") from None
    try:
        grid.check_resolution(params.wavelength)
    except ValueError as err:
        raise ValueError(
            f"{path}: {err}; refine the mesh, or give a smaller --scale if its lengths are "
            "not in units of the film thickness"
        ) from None
    what = f"the mesh {str(path)!r} (lengths x {scale:g})"
    why = f"the file's mesh, scaled by {scale:g}"
    return grid, _mesh_description(grid, what), _mesh_resolution(grid, params, why)


#: Settings given in units of h (``scale`` multiplies a mesh file's lengths into h).
LENGTH_OPTIONS = ("size", "R1", "R2", "capsule_radius", "capsule_length", "scale")


def check_lengths(options: dict[str, Any]) -> None:
    """ValueError unless every length setting (and each of ``axes``) is in (0, MAX_LENGTH]."""
    for name in LENGTH_OPTIONS:
        if options.get(name) is not None:
            check_range(name, options[name], lo=0.0, hi=MAX_LENGTH, hi_open=False)
    axes = options.get("axes")
    if axes is not None:
        for x in axes if isinstance(axes, (list, tuple)) else (axes,):
            check_range("axes", x, lo=0.0, hi=MAX_LENGTH, hi_open=False)


_GRID_BUILDERS: dict[str, Callable] = {
    "planar": _planar_grid,
    "sphere": _sphere_grid,
    "torus": _torus_grid,
    "spherical-sym": _ball_grid,
    "ellipsoid": _ellipsoid_grid,
    "capsule": _capsule_grid,
    "torus-mesh": _torus_mesh_grid,
    "mesh": _file_mesh_grid,
}


def make_grid(
    params: GSHParameters,
    geometry: str,
    *,
    ppw: float = POINTS_PER_WAVELENGTH,
    lmax_per_kR: float = LMAX_PER_KR,
    vpw: float = VERTICES_PER_WAVELENGTH,
    **options: Any,
) -> tuple[Any, dict[str, Any], dict[str, Any]]:
    """py-pde grid for a geometry, with a description of the model and the resolution.

    Args:
        params: the scene.
        geometry: one of :data:`GEOMETRIES`.
        ppw: points per wavelength (planar, torus, spherical-sym) by default.
        lmax_per_kR: sphere degree in units of k_c R by default.
        vpw: vertices per wavelength of the mesh shapes by default.
        options: the resolution settings of :data:`GEOMETRY_OPTIONS` for this geometry
            (``size``, ``n``, ``lmax``, ``R1``, ``R2``, ``axes``, ``capsule_radius``,
            ``capsule_length``, ``vertices_per_wavelength``, ``mesh``, ``scale``); None
            values mean "default". Settings of another geometry raise ValueError, and
            so does a mesh too coarse for the wavelength.

    Returns:
        ``(grid, model, resolution)``: model is ``{"geometry", "description",
        "terms"}``, resolution says what was chosen and why. An
        :class:`UnderResolvedWarning` is issued below :data:`MIN_POINTS_PER_WAVELENGTH`
        or lmax < :data:`MIN_LMAX_PER_KR` k_c R.
    """
    check_choice("geometry", geometry, GEOMETRIES)
    given = {k: v for k, v in options.items() if v is not None}
    wrong = sorted(set(given) - set(GEOMETRY_OPTIONS[geometry]))
    if wrong:
        raise ValueError(
            f"{', '.join(wrong)} do(es) not apply to geometry {geometry!r} (allowed: "
            f"{', '.join(GEOMETRY_OPTIONS[geometry]) or 'none'})"
        )
    check_lengths(given)
    num = {"ppw": ppw, "lmax_per_kR": lmax_per_kR, "vpw": vpw}
    grid, description, resolution = _GRID_BUILDERS[geometry](params, given, num)
    ppw_res = resolution.get("points_per_wavelength")
    if ppw_res is not None and ppw_res < MIN_POINTS_PER_WAVELENGTH:
        warnings.warn(
            f"{ppw_res:.3g} points per wavelength is below {MIN_POINTS_PER_WAVELENGTH:g}: "
            "the wrinkles are under-resolved (raise n)",
            UnderResolvedWarning,
            stacklevel=2,
        )
    names = ("gamma0", "gamma2", "a", "b", "c", "Gamma1", "Gamma2")
    terms = [k for k in names if getattr(params, k)]
    if geometry in SURFACE_GEOMETRIES:
        terms = [t for t in terms if not t.startswith("Gamma")] + ["curvature tensors"]
    model = {"geometry": geometry, "description": description, "terms": terms}
    return grid, model, resolution


# ---------------------------------------------------------------------- solving
@dataclass(frozen=True)
class SolverOptions:
    """Time stepping: adaptive under ``tolerance`` unless ``dt`` is given.

    ``scheme`` None is the basis' default (``"etdrk4"`` on spectral bases,
    ``"imex-ars222"`` on meshes); ``dealias`` "auto" is the most accurate option of the
    grid's basis.
    """

    tolerance: float = DEFAULT_TOLERANCE
    dt: float | None = None
    scheme: str | None = None
    dealias: str = "auto"
    #: threads of the spectral solver's transforms (FFTs, spherical harmonic transforms)
    threads: int = 1


def make_solver(eq: GSHPDE, grid: Any, options: SolverOptions) -> tuple[Any, dict[str, Any]]:
    """The spectral ETD solver where the grid has a spectral basis, else py-pde's RK."""
    try:
        basis = basis_for_grid(grid)
    except ValueError:
        basis = None
    if basis is None:
        solver = pypde.RungeKuttaSolver(
            eq, adaptive=options.dt is None, tolerance=options.tolerance
        )
        info = {
            "name": "py-pde explicit Runge-Kutta" + (" (adaptive)" if options.dt is None else ""),
            "why": f"{type(grid).__name__} has no spectral basis",
            "tolerance": None if options.dt is not None else options.tolerance,
            "dt": options.dt,
        }
        return solver, info
    dealias = basis.best_dealias() if options.dealias == "auto" else options.dealias
    sparse = basis.eigenvalues is None
    scheme = options.scheme or (SPARSE_DEFAULT_SCHEME if sparse else DEFAULT_SCHEME)
    solver = SpectralETDSolver(
        eq,
        scheme=scheme,
        adaptive=options.dt is None,
        tolerance=options.tolerance,
        dealias=dealias,
        threads=options.threads,
    )
    if sparse:
        name = f"implicit-explicit ({scheme}) on the mesh's sparse linear part"
        why = (
            "linear part implicit (one sparse factorisation per step size, reused): steps "
            "are not limited by the biharmonic term"
        )
    else:
        name = f"spectral ETD ({scheme})"
        why = "linear part integrated exactly: steps are not limited by the biharmonic term"
    info = {
        "name": name,
        "why": why,
        "tolerance": None if options.dt is not None else options.tolerance,
        "dt": options.dt,
        "dealias": dealias,
    }
    return solver, info


@dataclass
class Evolution:
    """Outcome of :func:`evolve`.

    ``status`` is 'finished', 'steady', 'diverged', 'interrupted', 'terminated' or
    'time limit'; ``state`` is the last good state at time ``t``.
    """

    state: Any
    t: float
    status: str
    message: str
    solver: dict[str, Any] = field(default_factory=dict)


def evolve(
    eq: GSHPDE,
    state: Any,
    t_range: tuple[float, float],
    options: SolverOptions = SolverOptions(),  # noqa: B008  (frozen, immutable)
    *,
    trackers: list | None = None,
    steady_rtol: float = 0.0,
    steady_window: float | None = None,
    monitor: RunMonitor | None = None,
    resume: dict[str, float] | None = None,
    exact_times: bool = True,
    on_solver: Callable[[Any], None] | None = None,
) -> Evolution:
    """Evolve ``state`` over ``t_range``; never raises on a blow-up or a stop request.

    Stops early when the energy is steady (relative change below ``steady_rtol`` over
    ``steady_window``, default ten linear relaxation times), reports a blow-up as status
    ``'diverged'`` and a stop asked by the ``monitor`` (signal, time limit) with the
    monitor's status, each with the last good state. ``resume`` restores the step
    controller of an interrupted run (:attr:`SpectralETDSolver.controller_state`).
    ``exact_times=False`` lets adaptive steps pass the trackers' times (each tracker
    sees the state at the time reached, within one step after its time) instead of
    shortening a step to land on each of them; the run still ends at ``t_range[1]``
    (:attr:`SpectralETDSolver.final_time`). Fewer steps where trackers fire often.
    ``on_solver`` is called with the solver before the first step (a checkpoint tracker
    reads its :attr:`~SpectralETDSolver.controller_state`).
    """
    t_range = check_time_range(t_range)
    solver, info = make_solver(eq, state.grid, options)
    if on_solver is not None:
        on_solver(solver)
    trackers = list(trackers or [])
    steady = None
    if steady_rtol > 0:
        steady = SteadyStateTracker(eq, rtol=steady_rtol, atol=1e-12, window=steady_window)
        trackers.append(steady)
    dt = options.dt
    if isinstance(solver, SpectralETDSolver):
        if not exact_times:  # tracker times need not shorten steps
            solver.final_time = float(t_range[1])
        if monitor is not None:
            solver.stop_check = monitor.check
        if resume and dt is None:  # adaptive steps continue where they stopped
            solver.restore(resume)
    elif monitor is not None:
        trackers.append(monitor.tracker())
    controller = pypde.Controller(solver, t_range=t_range, tracker=trackers)
    status, message = "finished", ""
    try:
        final = controller.run(state, dt=dt)
        t = float(controller.info.get("t_final", t_range[1]))
        if monitor is not None and monitor.status is not None:
            status, message = monitor.status, f"stopped at t = {t:g}: {monitor.reason}"
        elif steady is not None and steady.steady:
            status = "steady"
            message = f"energy steady (rtol {steady_rtol:g}) at t = {t:g}"
    except SimulationDivergedError as err:
        # the run keeps the last good state itself: no `err.state` for its users
        message = str(err).replace(" is attached as `err.state` (time `err.t`)", " is kept")
        status, final, t = "diverged", err.state, float(err.t)
    except SimulationInterrupted as err:
        status = monitor.status if monitor is not None and monitor.status else "interrupted"
        message, final, t = str(err), err.state, float(err.t)
    return Evolution(state=final, t=t, status=status, message=message, solver=_info(solver, info))


def _info(solver: Any, info: dict[str, Any]) -> dict[str, Any]:
    sinfo = getattr(solver, "info", {})
    info["steps"] = sinfo.get("steps")
    info["rejected_steps"] = sinfo.get("rejected_steps")
    info["energy_rejections"] = sinfo.get("energy_rejections")
    stats = sinfo.get("dt_statistics")  # py-pde's Controller turns it into a dict
    if hasattr(stats, "to_dict"):
        stats = stats.to_dict()
    if isinstance(stats, dict) and stats.get("count"):
        info.update(dt_mean=stats["mean"], dt_min=stats["min"], dt_max=stats["max"])
    if isinstance(solver, SpectralETDSolver):
        info["controller_state"] = solver.controller_state
        info["basis"] = sinfo.get("basis")
        info["transforms"] = sinfo.get("transforms")
        info["rhs_evaluations"] = sinfo.get("rhs_evaluations")
        factorizations = getattr(getattr(solver, "scheme_object", None), "factorizations", None)
        if factorizations is not None:  # sparse schemes: one per step size used
            info["factorizations"] = factorizations
    return info


def random_state(grid: Any, std: float, seed: int) -> pypde.ScalarField:
    """Seeded Gaussian noise of standard deviation ``std`` (units of h)."""
    check_range("std", std, lo=0.0, lo_open=False)
    check_int("seed", seed, minimum=0)
    state = pypde.ScalarField.random_normal(grid, std=std, rng=np.random.default_rng(seed))
    state.label = "u"
    return state
