"""The one answer to "what kind of grid is this?": :func:`grid_view`.

Figures, live frames and the morphology analysis each need to know how a grid is laid
out: a planar patch is an image, a sphere surface a globe, a surface of revolution
(torus, spheroid, sphere as a doubled profile) a 3D body parametrised by
``(theta1, theta2)``, a triangle mesh a set of vertices, py-pde's ``SphericalSymGrid``
a radial profile u(r) in a solid ball. They all ask :func:`grid_view`, which decides by
class (``isinstance``), so that a grid is never mistaken for another one that happens
to share an attribute.

A grid class defined outside the package declares its view with a class attribute
``GRID_VIEW`` (one of :data:`GRID_VIEWS`); the data layout it promises is that of the
package's grid of the same view.
"""

from __future__ import annotations

from typing import Any

from pde import CartesianGrid, SphericalSymGrid

from .mesh import MeshGrid
from .revolution import SurfaceOfRevolutionGrid
from .sphere import SphereSurfaceGrid

__all__ = ["GRID_VIEWS", "grid_view"]

#: The views, each with the grid class it stands for (the error message lists them).
GRID_VIEWS: dict[str, str] = {
    "planar": "2D CartesianGrid (periodic planar patch)",
    "sphere": "SphereSurfaceGrid",
    "revolution": "SurfaceOfRevolutionGrid (torus, spheroid, ...)",
    "mesh": "MeshGrid (triangle mesh)",
    "ball": "SphericalSymGrid (u(r) in a solid ball)",
}

_CLASSES: tuple[tuple[type, str], ...] = (
    (SphereSurfaceGrid, "sphere"),
    (SurfaceOfRevolutionGrid, "revolution"),
    (MeshGrid, "mesh"),
    (SphericalSymGrid, "ball"),
)


def grid_view(grid: Any) -> str:
    """The view of ``grid``: one of :data:`GRID_VIEWS` (``"planar"``, ``"sphere"``,
    ``"revolution"``, ``"mesh"``, ``"ball"``).

    Raises:
        ValueError: for any other grid, naming the grids that are allowed.
    """
    declared = getattr(type(grid), "GRID_VIEW", None)
    if declared is not None:
        if declared not in GRID_VIEWS:
            raise ValueError(
                f"{type(grid).__name__}.GRID_VIEW = {declared!r} is not a view "
                f"(allowed: {', '.join(GRID_VIEWS)})"
            )
        return str(declared)
    for cls, view in _CLASSES:
        if isinstance(grid, cls):
            return view
    if isinstance(grid, CartesianGrid) and grid.num_axes == 2:
        return "planar"
    allowed = "; ".join(f"{v}: {c}" for v, c in GRID_VIEWS.items())
    raise ValueError(f"unsupported grid {type(grid).__name__} (allowed: {allowed})")
