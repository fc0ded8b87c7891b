"""The geometry registry: every surface a simulation runs on, one entry each.

Each geometry is one module of this package (one :class:`Geometry` subclass
registered with :func:`register`): its options and their checks, defaults, grid
builder and resolution rule, validity measure, and which steppers apply. Workflows,
the command line (whose flags are generated from the options) and the docs read it
from :data:`GEOMETRIES`; a new surface joins by one module (the spheroid of
revolution, :mod:`.revolution`, is an example).

============== ============================================================
name           what
============== ============================================================
planar         periodic planar patch (:mod:`.patch`)
sphere         the surface of a sphere (:mod:`.sphere`)
spherical-sym  u(r) in a solid ball, py-pde's SphericalSymGrid (:mod:`.ball`)
torus          a torus on its spectral grid (:mod:`.revolution`)
spheroid       a spheroid of revolution, prolate or oblate (:mod:`.spheroid`)
ellipsoid,     closed triangle meshes: built-in shapes and files
capsule,       (:mod:`.meshes`)
torus-mesh,
mesh
============== ============================================================
"""

from __future__ import annotations

import warnings
from typing import Any

from ..parameters import GSHParameters
from ..tools.validation import check_choice

# isort: off
# the geometries register themselves in this order (the order of --geometry's choices)
from . import patch, sphere, ball, revolution, spheroid, meshes  # noqa: F401

# isort: on
from .base import (
    GEOMETRIES,
    MAX_LENGTH,
    Built,
    Geometry,
    GeometryOptions,
    Numerics,
    OptionNotApplicable,
    all_options,
    get_geometry,
    option,
    option_owners,
    register,
    surface_curvature_note,
)
from .cost import check_footprint
from .meshes import DEFAULT_CAPSULE, DEFAULT_ELLIPSOID_AXES, VERTICES_PER_WAVELENGTH
from .patch import PATCH_WAVELENGTHS, POINTS_PER_WAVELENGTH, choose_planar_grid
from .revolution import DEFAULT_MESH_SCENE, DEFAULT_TORUS
from .sphere import LMAX_PER_KR, MIN_LMAX_PER_KR, UnderResolvedWarning
from .spheroid import DEFAULT_SPHEROID_AXES

__all__ = [
    "DEFAULT_CAPSULE",
    "DEFAULT_ELLIPSOID_AXES",
    "DEFAULT_MESH_SCENE",
    "DEFAULT_SPHEROID_AXES",
    "DEFAULT_TORUS",
    "GEOMETRIES",
    "LMAX_PER_KR",
    "MAX_LENGTH",
    "MIN_LMAX_PER_KR",
    "MIN_POINTS_PER_WAVELENGTH",
    "PATCH_WAVELENGTHS",
    "POINTS_PER_WAVELENGTH",
    "VERTICES_PER_WAVELENGTH",
    "Built",
    "Geometry",
    "GeometryOptions",
    "Numerics",
    "OptionNotApplicable",
    "UnderResolvedWarning",
    "all_options",
    "check_footprint",
    "choose_planar_grid",
    "geometry_names",
    "get_geometry",
    "make_grid",
    "option",
    "option_owners",
    "register",
    "surface_curvature_note",
]

#: Below this many points per wavelength (patch, torus, spheroid, ball) the pattern is
#: under-resolved: a warning.
MIN_POINTS_PER_WAVELENGTH = 5.0


def geometry_names(*, curvature: str | None = None) -> tuple[str, ...]:
    """The registered geometries' names (those whose curvature comes from ``curvature``:
    ``"scene"`` or ``"surface"``, if given)."""
    if curvature is not None:
        check_choice("curvature", curvature, ("scene", "surface"))
    return tuple(name for name, g in GEOMETRIES.items() if curvature in (None, g.curvature))


def make_grid(
    params: GSHParameters,
    geometry: str,
    *,
    ppw: float = POINTS_PER_WAVELENGTH,
    lmax_per_kR: float = LMAX_PER_KR,
    vpw: float = VERTICES_PER_WAVELENGTH,
    force: bool = False,
    **options: Any,
) -> tuple[Any, dict[str, Any], dict[str, Any]]:
    """py-pde grid for a geometry, with a description of the model and the resolution.

    Args:
        params: the scene.
        geometry: a name of :data:`GEOMETRIES`.
        ppw: points per wavelength (patch, torus, spheroid, ball) by default.
        lmax_per_kR: sphere degree in units of k_c R by default.
        vpw: vertices per wavelength of the mesh shapes by default.
        force: build a grid more than 4 times finer than the standard resolution
            (refused otherwise, :func:`~.cost.check_footprint`); a grid that needs more
            memory than the machine has is refused regardless, before any allocation.
        options: the geometry's options (its ``Options`` dataclass); None values mean
            "default". An option of another geometry raises
            :class:`OptionNotApplicable`, and so does a mesh too coarse for the wavelength
            a ValueError.

    Returns:
        ``(grid, model, resolution)``: model is ``{"geometry", "description",
        "terms"}``, resolution says what was chosen and why. An
        :class:`UnderResolvedWarning` is issued below :data:`MIN_POINTS_PER_WAVELENGTH`
        or lmax < :data:`MIN_LMAX_PER_KR` k_c R.
    """
    geo = get_geometry(geometry)
    opts = geo.options(options)
    numerics = Numerics(ppw=ppw, lmax_per_kR=lmax_per_kR, vpw=vpw)
    check_footprint(geo, params, opts, numerics, force=force)
    built = geo.build(params, opts, numerics)
    ppw_res = built.resolution.get("points_per_wavelength")
    if ppw_res is not None and ppw_res < MIN_POINTS_PER_WAVELENGTH:
        warnings.warn(
            f"{ppw_res:.3g} points per wavelength is below {MIN_POINTS_PER_WAVELENGTH:g}: "
            "the wrinkles are under-resolved (raise n)",
            UnderResolvedWarning,
            stacklevel=2,
        )
    model = {"geometry": geo.name, "description": built.description, "terms": geo.terms(params)}
    return built.grid, model, built.resolution
