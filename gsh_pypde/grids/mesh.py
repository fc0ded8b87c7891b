r"""A py-pde grid on a closed triangulated surface: P1 finite elements, one value per vertex.

:class:`MeshGrid` holds a closed, oriented, manifold triangle mesh (checked by
:func:`~.mesh_geometry.validate_mesh`) and everything the GSH energy needs that does not
depend on the field: face areas and outward normals, the face gradient of the hat
functions (sparse, embedding components), the stiffness matrix K, the consistent mass M,
lumped vertex weights m (mixed Voronoi areas by default, see ``lumping``), the Laplacian
:math:`L = -\mathrm{diag}(m)^{-1} K`,
and the curvature tensor :math:`\mathsf b = -\nabla_s n` (outward normal, so
:math:`\mathsf b = -P/R` on a sphere) with :math:`\mathcal H, \mathcal K, \mathcal R`.

Field data are the values at the vertices (``data.shape == (N,)``); the cell volumes are
the vertex weights m, so ``field.integrate()`` is the lumped (nodal) quadrature.

Curvature lives at the vertices (``curvature``, ``(N, 3, 3)``): that is where an analytic
surface gives it exactly and where the estimator for a mesh from a file returns it
(:func:`~.mesh_geometry.estimate_curvature_quadric`, quadric fits to 2-rings, or
Rusinkiewicz 2004). The energy's gradient
terms are constant on each face, so :attr:`MeshGrid.face_curvature` rotates the three vertex
tensors into the face plane and averages them (exactly :math:`-P_f/R` on a sphere).

Shapes: :func:`icosphere`, :func:`ellipsoid` (spheroid when two axes agree),
:func:`torus`, :func:`capsule` with analytic curvature, and :func:`from_file` for OBJ,
STL, PLY and the other formats meshio reads, with estimated curvature (or the file's
point data H, K), coincident vertices welded and optional subdivision. Resolution:
:meth:`MeshGrid.vertices_per_wavelength` is the wavelength over the mean edge length,
:meth:`MeshGrid.local_vertices_per_wavelength` the same at each vertex over its
2-ring; :meth:`MeshGrid.check_resolution` rejects meshes whose coarsest region has fewer
than :data:`MIN_LOCAL_VERTICES_PER_WAVELENGTH` (chosen from SI Fig. S1: see the
constant). Quality: :meth:`MeshGrid.face_quality` (slivers, obtuse faces) and
:meth:`MeshGrid.curvature_quality` (scatter of H and K, K sign flips).

Sign of H: :math:`\mathcal H = \mathrm{tr}\,\mathsf b/2` is -1/R on a sphere (outward
normals, the paper's convention), the opposite of ParaView's and pyvista's curvature
filters; VTU files written here carry the field data ``H_sign = -1``.

Storage: py-pde writes ``grid.state`` as one JSON attribute of every stored field, and
also prints it in ``repr`` and compares it when it caches compiled right-hand sides, so
the state never holds the vertex arrays of a large mesh. (HDF5 1.x keeps attributes in
the object header and refuses those above 64 KiB, "object header message is too large";
h5py 3.16 with HDF5 2.0, as installed here, wrote a 5 MB attribute.) The state holds

* analytic shapes: the shape's parameters (the mesh is regenerated bit for bit);
* file meshes: absolute path, scale and the file's SHA-256 (checked on reload);
* meshes from arrays: the arrays themselves, zlib-compressed and base64-encoded, if that
  takes at most :data:`INLINE_STATE_BYTES` (1,000 to 2,500 vertices, measured, as the
  coordinates compress); larger ones only by checksum, found again within the same
  process (write them with :meth:`MeshGrid.write_mesh` to store them for good).

Each state also carries the number of vertices and a checksum of the faces, compared on
reload. Field files thus depend on the mesh file staying where it is.
"""

from __future__ import annotations

import base64
import hashlib
import logging
import math
import weakref
import zlib
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from pde.grids.base import GridBase
from pde.grids.coordinates import CoordinatesBase

from ..tools.validation import check_int, check_nonnegative, check_range
from . import mesh_geometry as geo
from . import mesh_io, mesh_kernels
from ._identity import KeyedIdentity
from ._operators import register_operators
from .bases import SpectralBasis, register_basis
from .mesh_shapes import (
    Capsule,
    Ellipsoid,
    Icosphere,
    RingSpheroid,
    Shape,
    Torus,
    shape_from_state,
)

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import NDArray

_logger = logging.getLogger(__name__)

#: Fewest vertices per wavelength in the coarsest region of a mesh (wavelength over
#: :func:`~.mesh_geometry.local_edge_length`, the RMS edge length over a vertex's
#: 2-ring) accepted by :meth:`MeshGrid.check_resolution`. Chosen from what forms in SI
#: Fig. S1 (R/h = 80, t = 3000) from noise: an icosphere at 8 vertices per wavelength
#: (mean edge) forms inward hexagons as the spectral sphere does (790 dimples against
#: 835, tests/test_mesh_workflow.py), one at 6 a hybrid (696 dimples, 40 % six-fold).
#: The coarsest region of the 8 icosphere has 7.29 vertices per wavelength (the 6
#: one: 5.49; icosphere edges vary by 7 %), so the floor is 7.2; 7 was not measured at
#: R/h = 80 (a run of minutes here). At R/h = 40 the same scene does not discriminate:
#: hexagons at 6, 7 and 8 alike (237, 234, 232 dimples against 234 on the spectral
#: sphere, seed 1, t = 3000).
#: The eigenvalue error of the Laplacian at the wavenumber is 2.4 / vpw^2 relative
#: (``benchmarks/mesh_ops.py --resolution``): 3.8 % at 8, 6.7 % at 6.
MIN_LOCAL_VERTICES_PER_WAVELENGTH = 7.2

#: Fewest vertices per wavelength (wavelength / mean edge length) a generated shape may
#: be meshed with (the "draft" preset). Measured on icospheres with Voronoi weights
#: (``python benchmarks/mesh_ops.py --resolution``): the Laplacian eigenvalue at
#: wavenumber k is too small by 0.06 (k h)^2 = 2.4 / vpw^2 relative (h the mean edge,
#: vpw = 2 pi / (k h)): 9.4 % at 5, 6.7 % at 6, 3.8 % at 8, 2.4 % at 10 vertices per
#: wavelength; the wavelength is e/2 short for an eigenvalue error e. Below
#: :data:`MIN_LOCAL_VERTICES_PER_WAVELENGTH` the pattern itself may differ (SI Fig. S1 at
#: 6: hybrid instead of hexagonal), which a run on such a shape warns about; every
#: built-in shape at 8 is above that floor everywhere (coarsest regions: icosphere 7.29,
#: capsule 7.60, torus 7.66, spheroid 7.64).
MIN_VERTICES_PER_WAVELENGTH = 6.0

#: Most vertices a refinement (``MeshGrid.from_file(refine=...)``) may make: a run's
#: set-up took 8 minutes at 300,000 vertices, so several million would not be usable.
MAX_REFINED_VERTICES = 2_000_000

#: Smallest angle (degrees) below which a face counts as a sliver, and largest above
#: which it counts as very obtuse (both reported; the cotangent weights of the
#: stiffness grow as 1/angle there: a sliver of area 1e-5 of the mean raised the
#: initial energy of a run from 55.7 to 2.2e7).
SLIVER_ANGLE, OBTUSE_ANGLE = 5.0, 160.0

#: Bounds of the curvature quality (:meth:`MeshGrid.curvature_quality`) above which a
#: warning names the measure: the scatter of H about its average over a ball of
#: :data:`QUALITY_RADIUS` wavelengths, relative to the RMS curvature (5 %: the local b
#: of SI Eq. 33c is cubic in the curvature, so 5 % in H is about 15 % in b; a sphere with
#: a radial jitter of 0.05 h had 87 % and a local b 3.6 times too large on average),
#: the same of K relative to the mean square curvature (10 %, twice H's: K is
#: quadratic), and the share of the area where K has the opposite sign of its
#: average (1 %: a smooth surface flips only on its parabolic lines).
MAX_H_SCATTER, MAX_K_SCATTER, MAX_K_FLIPS = 0.05, 0.10, 0.01

#: Radius, in wavelengths, of the ball over which the curvature quality averages H, K
#: (at most 4 mean edges, so a finely meshed or small surface costs no more than one
#: at 8 vertices per wavelength)
QUALITY_RADIUS = 0.5

#: Largest compressed size of vertex arrays kept inside ``MeshGrid.state`` (bytes).
INLINE_STATE_BYTES = 48_000

#: Ways to obtain the curvature tensor (``MeshGrid(curvature=...)``).
CURVATURE_METHODS = ("analytic", "quadric", "rusinkiewicz", "supplied")

_ARRAY_MESHES: weakref.WeakValueDictionary[str, MeshGrid] = weakref.WeakValueDictionary()


class MeshCoordinates(KeyedIdentity, CoordinatesBase):
    """The vertex index of a mesh (one axis). Cartesian positions are ``grid.vertices``."""

    dim = 1
    axes = ["vertex"]

    def __init__(self, num_vertices: int):
        self.num_vertices = int(num_vertices)
        self.coordinate_limits = [(0.0, float(num_vertices))]

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.num_vertices})"

    def _key(self) -> tuple:
        return (self.num_vertices,)

    def _pos_to_cart(self, points):
        raise NotImplementedError("vertex positions are MeshGrid.vertices")

    def _pos_from_cart(self, points):
        raise NotImplementedError("a point in space has no vertex index")

    def _scale_factors(self, points):
        return np.ones((1, *np.shape(points)[:-1]))

    def _volume_factor(self, points):
        return np.ones(np.shape(points)[:-1])


def _encode(arr: NDArray) -> str:
    return base64.b64encode(zlib.compress(np.ascontiguousarray(arr).tobytes(), 6)).decode()


def _decode(text: str, dtype, shape) -> NDArray:
    return np.frombuffer(zlib.decompress(base64.b64decode(text)), dtype=dtype).reshape(shape)


def _sha(*arrays: NDArray) -> str:
    digest = hashlib.sha256()
    for arr in arrays:
        digest.update(np.ascontiguousarray(arr).tobytes())
    return digest.hexdigest()


class MeshGrid(KeyedIdentity, GridBase):
    r"""P1 finite elements on a closed triangle mesh (module docstring).

    Build it with :func:`icosphere`, :func:`ellipsoid`, :func:`torus`, :func:`capsule`,
    :func:`from_file` or :meth:`from_arrays`.

    Args:
        vertices: positions ``(N, 3)`` (units of the film thickness h)
        faces: vertex ids ``(F, 3)``, counter-clockwise seen from outside (a mesh oriented
            inward throughout is flipped)
        surface: the analytic shape the vertices lie on (gives exact normals and curvature)
        source: how to rebuild the mesh (set by the constructors; None for arrays)
        curvature: ``"analytic"`` (needs `surface`), ``"quadric"`` (alias ``"estimated"``,
            the default without a surface: quadric fits to 2-rings,
            :func:`~.mesh_geometry.estimate_curvature_quadric`) or ``"rusinkiewicz"``
            (:func:`~.mesh_geometry.estimate_curvature`). Measured on the ellipsoid
            (6, 4, 3), frequency 8 ... 64: the quadric estimate's max error of H falls from
            3.0 % to 0.07 % of max|H|, Rusinkiewicz's stays at 2.2 % (RMS 0.09 %).
        lumping: vertex weights (lumped mass, cell volumes): ``"voronoi"`` (mixed Voronoi
            areas, default) or ``"barycentric"`` (A_f/3 per corner, the row sums of the
            consistent mass). Measured on icospheres (Y_43): with Voronoi weights
            :math:`L Y_{lm}` converges at every vertex (max error 2.8, 0.76, 0.27,
            0.14 % of l(l+1)/R^2 at 642 ... 40,962 vertices), with barycentric ones it
            does not (max 13-15 % near the icosahedron's edges at any resolution, RMS
            falling at first order only); eigenvalues converge at second order either way.
        fit_radius: estimated curvature only: fit each vertex's quadric to every vertex
            within this distance (units of h) instead of its 2-ring, a smoothing for
            noisy meshes (:func:`~.mesh_geometry.estimate_curvature_quadric`)
        supplied: per-vertex ``{"H": ..., "K": ...}`` given with the mesh (e.g. point
            data of its file; this package's sign, H = -1/R on a sphere): used instead
            of the estimate (``curvature="supplied"``), with the principal directions of
            the quadric fits

    Raises:
        ValueError: for an open, non-manifold, inconsistently oriented or degenerate mesh
    """

    axes_symmetric: list[str] = []
    boundary_names: dict[str, tuple[int, bool]] = {}

    def __init__(
        self,
        vertices,
        faces,
        *,
        surface: Shape | None = None,
        source: dict[str, Any] | None = None,
        curvature: str | None = None,
        lumping: str = "voronoi",
        fit_radius: float | None = None,
        supplied: dict[str, Any] | None = None,
    ):
        verts, tri = geo.validate_mesh(vertices, faces)
        if surface is not None and not isinstance(surface, Shape):
            raise ValueError(f"`surface` must be a mesh_shapes.Shape, got {surface!r}")
        if fit_radius is not None:
            fit_radius = check_range("fit_radius", fit_radius, lo=0.0, hi=1e8, hi_open=False)
        self.fit_radius = fit_radius
        self.supplied = _checked_supplied(supplied, len(verts))
        if curvature is None:
            curvature = (
                "analytic"
                if surface is not None
                else ("supplied" if self.supplied is not None else "quadric")
            )
        if curvature == "supplied" and self.supplied is None:
            raise ValueError("curvature='supplied' needs `supplied` = {'H': ..., 'K': ...}")
        curvature = "quadric" if curvature == "estimated" else curvature
        if curvature not in CURVATURE_METHODS:
            raise ValueError(
                f"`curvature` must be one of {CURVATURE_METHODS} or 'estimated', got {curvature!r}"
            )
        if curvature == "analytic" and surface is None:
            raise ValueError("curvature='analytic' needs the analytic `surface`")
        verts.flags.writeable = tri.flags.writeable = False
        self.vertices, self.faces = verts, tri
        self.surface, self.curvature_method = surface, curvature
        self.source = dict(source) if source is not None else {"kind": "arrays"}
        self.face_areas, self.face_normals, self.face_gradients = geo.hat_gradients(verts, tri)
        self.lumping = lumping
        self.corner_areas = geo.corner_areas(verts, tri, lumping)
        self.vertex_weights = geo.lumped_mass(tri, self.corner_areas, len(verts))
        n = len(verts)
        self.c = MeshCoordinates(n)
        self._shape = (n,)
        self._periodic = [True]
        self._axes_coords = (np.arange(n, dtype=float),)
        self._axes_bounds = ((-0.5, n - 0.5),)
        self._discretization = np.array([1.0])
        self.cell_volume_data = (self.vertex_weights,)
        super().__init__()
        if self.source["kind"] == "arrays":
            _ARRAY_MESHES[self._arrays_sha] = self

    # -- constructors -------------------------------------------------------------------

    @classmethod
    def from_shape(
        cls, surface: Shape, *, curvature: str = "analytic", lumping: str = "voronoi"
    ) -> MeshGrid:
        """Mesh of an analytic :class:`~.mesh_shapes.Shape`."""
        verts, faces = surface.mesh()
        return cls(
            verts,
            faces,
            surface=surface,
            source={"kind": "shape"},
            curvature=curvature,
            lumping=lumping,
        )

    @classmethod
    def from_arrays(cls, vertices, faces, *, lumping: str = "voronoi") -> MeshGrid:
        """Mesh from arrays, curvature estimated by quadric fits."""
        return cls(vertices, faces, lumping=lumping)

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        scale: float = 1.0,
        *,
        lumping: str = "voronoi",
        weld: float = 0.0,
        refine: int = 0,
        fit_radius: float | None = None,
    ) -> MeshGrid:
        """Mesh from a file meshio reads (OBJ, STL, PLY, OFF, VTU, ...), times `scale`.

        Lengths in the file times `scale` must be in units of the film thickness.
        Vertices at the same position are merged (triangle soups such as STL files),
        and with ``weld > 0`` also those closer than `weld` (units of h); each merge is
        logged. ``refine`` 1-to-4 subdivisions (:func:`~.mesh_geometry.subdivide`)
        halve every edge that many times. Curvature: the file's point data ``H`` and
        ``K`` if it has both (this package's sign: H = -1/R on a sphere with outward
        normals; ``curvature="supplied"``), else estimated by quadric fits (over
        `fit_radius` if given).
        """
        scale_f = float(scale)
        if not (math.isfinite(scale_f) and scale_f > 0):
            raise ValueError(f"`scale` must be a finite number > 0, got {scale!r}")
        weld = check_nonnegative("weld", weld)
        refine = check_int("refine", refine, minimum=0, maximum=4)
        path = Path(path).resolve()
        verts, faces, data = mesh_io.read_mesh_data(path)
        verts, faces, supplied = _welded(verts * scale_f, faces, data, weld, path.name)
        if refine and len(verts) * 4**refine > MAX_REFINED_VERTICES:
            raise ValueError(
                f"refine = {refine} would make about {len(verts) * 4**refine:,} vertices from "
                f"{len(verts):,}; at most {MAX_REFINED_VERTICES:,} are allowed: refine less"
            )
        for _ in range(refine):
            verts, faces, supplied = _refined(verts, faces, supplied, fit_radius)
        source = {
            "kind": "file",
            "path": str(path),
            "scale": scale_f,
            "sha256": mesh_io.file_checksum(path),
            "weld": weld,
            "refine": refine,
        }
        grid = cls(
            verts, faces, source=source, lumping=lumping, fit_radius=fit_radius, supplied=supplied
        )
        if supplied is not None:
            _ = grid.curvature  # checks the sign of the file's H now, not in a run
        return grid

    # -- identity and storage -----------------------------------------------------------

    @cached_property
    def _arrays_sha(self) -> str:
        return _sha(self.vertices, self.faces)

    @cached_property
    def _faces_sha(self) -> str:
        return _sha(self.faces)[:16]

    @property
    def state(self) -> dict[str, Any]:
        """dict: how to rebuild the grid (module docstring), without large arrays"""
        state: dict[str, Any] = {"curvature": self.curvature_method, "lumping": self.lumping}
        if self.fit_radius is not None:
            state["fit_radius"] = self.fit_radius
        kind = self.source["kind"]
        if kind == "shape":
            state["shape"] = self.surface.state
        elif kind == "file":
            state["file"] = {k: self.source[k] for k in ("path", "scale", "sha256")}
            state["file"].update(
                {k: self.source[k] for k in ("weld", "refine") if self.source.get(k)}
            )
        else:
            state["arrays"] = self._inline_arrays()
        state["num_vertices"] = self.num_vertices
        state["faces_sha256"] = self._faces_sha
        return state

    def _inline_arrays(self) -> dict[str, Any]:
        verts, faces = _encode(self.vertices), _encode(self.faces.astype(np.int32))
        if len(verts) + len(faces) <= INLINE_STATE_BYTES:
            return {"vertices": verts, "faces": faces, "num_faces": self.num_faces}
        return {"sha256": self._arrays_sha}

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> MeshGrid:  # type: ignore[override]
        """Rebuild a grid from :attr:`state`; checks vertex count and face checksum."""
        state = dict(state)
        state.pop("class", None)
        curv, lump = state.pop("curvature", None), state.pop("lumping", "voronoi")
        num, faces_sha = state.pop("num_vertices", None), state.pop("faces_sha256", None)
        fit = state.pop("fit_radius", None)
        if "shape" in state:
            shape = shape_from_state(state.pop("shape"))
            grid = cls.from_shape(shape, curvature=curv, lumping=lump)
        elif "file" in state:
            grid = _grid_from_file_state(state.pop("file"), lump, fit)
        elif "arrays" in state:
            grid = _grid_from_arrays_state(state.pop("arrays"), lump, fit)
        else:
            raise ValueError(
                f"a MeshGrid state needs 'shape', 'file' or 'arrays', got {list(state)}"
            )
        if state:
            raise ValueError(f"State items {list(state)} were not used")
        if grid.num_vertices != num or grid._faces_sha != faces_sha:
            raise ValueError(
                f"the rebuilt mesh differs from the stored one ({grid.num_vertices} vertices, "
                f"faces {grid._faces_sha}; stored: {num}, {faces_sha})"
            )
        return grid

    def __reduce__(self):
        args = (np.array(self.vertices), np.array(self.faces))
        kw = {
            "surface": self.surface,
            "source": self.source,
            "curvature": self.curvature_method,
            "lumping": self.lumping,
            "fit_radius": self.fit_radius,
            "supplied": self.supplied,
        }
        return (_rebuild, (args, kw))

    def __repr__(self) -> str:
        what = repr(self.surface) if self.surface is not None else self.source["kind"]
        return (
            f"{self.__class__.__name__}({what}, vertices={self.num_vertices}, "
            f"faces={self.num_faces}, curvature={self.curvature_method!r})"
        )

    def _key(self) -> tuple:
        supplied = None if self.supplied is None else _sha(self.supplied["H"], self.supplied["K"])
        return (self._arrays_sha, self.curvature_method, self.lumping, self.fit_radius, supplied)

    def compatible_with(self, other: GridBase) -> bool:
        """Whether `other` is a mesh grid with the same vertices and faces."""
        return isinstance(other, self.__class__) and self._arrays_sha == other._arrays_sha

    def write_mesh(self, path: str | Path) -> MeshGrid:
        """Write the mesh (meshio format from the suffix; PLY keeps float64 exactly) and
        return the equal grid read back from it, whose state names the file."""
        mesh_io.write_mesh(path, self.vertices, self.faces)
        grid = MeshGrid.from_file(path, lumping=self.lumping)
        if grid._arrays_sha != self._arrays_sha:
            raise ValueError(
                f"format of {str(path)!r} does not keep the vertices exactly: use .ply"
            )
        return grid

    def write(self, path: str | Path, fields, *, wavelength: float | None = None) -> None:
        """Write fields (ScalarField, list, or dict name -> vertex values) for ParaView:
        ``.vtu`` (or any meshio format with point data, e.g. ``.ply``). Added: the
        regional edge length ``edge_length`` (units of h) and, given the `wavelength`,
        the map ``vertices_per_wavelength``; VTU files also get the field data
        ``H_sign`` = -1: H here is -1/R on a sphere (outward normals), the opposite of
        ParaView's and pyvista's curvature filters."""
        extra = {"edge_length": self.local_edge_lengths}
        if wavelength is not None:
            extra["vertices_per_wavelength"] = self.local_vertices_per_wavelength(wavelength)
        mesh_io.write_fields(path, self, fields, extra=extra)

    # -- sizes and geometry -------------------------------------------------------------

    @property
    def num_vertices(self) -> int:
        """int: number of vertices N"""
        return len(self.vertices)

    @property
    def num_faces(self) -> int:
        """int: number of faces F"""
        return len(self.faces)

    @property
    def volume(self) -> float:
        """float: area of the mesh (sum of the face areas = sum of the vertex weights)"""
        return float(self.face_areas.sum())

    @cached_property
    def edges(self) -> NDArray[np.int64]:
        """ndarray: undirected edges ``(E, 2)``"""
        return geo.unique_edges(self.faces)

    @cached_property
    def edge_lengths(self) -> NDArray[np.float64]:
        """ndarray: length of every edge"""
        e = self.edges
        return np.linalg.norm(self.vertices[e[:, 1]] - self.vertices[e[:, 0]], axis=1)

    @property
    def mean_edge_length(self) -> float:
        """float: mean edge length h"""
        return float(self.edge_lengths.mean())

    @property
    def typical_discretization(self) -> float:
        """float: mean edge length"""
        return self.mean_edge_length

    @cached_property
    def vertex_normals(self) -> NDArray[np.float64]:
        """ndarray: outward unit normals at the vertices (analytic; the quadric fits';
        Max's weights for ``curvature="rusinkiewicz"``)"""
        if self.curvature_method == "analytic":
            return self.surface.normal(self.vertices)
        if self.curvature_method in ("quadric", "supplied"):
            return self._quadric[1]
        return geo.vertex_normals_max(self.vertices, self.faces)

    @cached_property
    def _quadric(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        start = geo.vertex_normals_max(self.vertices, self.faces)
        return geo.estimate_curvature_quadric(
            self.vertices, self.faces, start, radius=self.fit_radius
        )

    def cartesian_coordinates(self) -> tuple[NDArray, NDArray, NDArray]:
        """x, y, z of the vertices."""
        return self.vertices[:, 0], self.vertices[:, 1], self.vertices[:, 2]

    def vertices_per_wavelength(self, wavelength: float) -> float:
        """`wavelength` over the mean edge length."""
        return float(wavelength) / self.mean_edge_length

    @cached_property
    def local_edge_lengths(self) -> NDArray[np.float64]:
        """ndarray: regional edge length at each vertex
        (:func:`~.mesh_geometry.local_edge_length`)"""
        return geo.local_edge_length(self.vertices, self.faces)

    def local_vertices_per_wavelength(self, wavelength: float) -> NDArray[np.float64]:
        """`wavelength` over the regional edge length, at every vertex (the map written
        to VTU files as ``vertices_per_wavelength``)."""
        return float(wavelength) / self.local_edge_lengths

    def check_resolution(
        self, wavelength: float, minimum: float = MIN_LOCAL_VERTICES_PER_WAVELENGTH
    ) -> None:
        """Raise ValueError if the coarsest region has fewer than `minimum` vertices per
        `wavelength` (:meth:`local_vertices_per_wavelength`, not the mean)."""
        local = self.local_vertices_per_wavelength(wavelength)
        worst = int(np.argmin(local))
        if not local[worst] >= minimum:
            where = ", ".join(f"{x:.4g}" for x in self.vertices[worst])
            share = float(self.vertex_weights[local < minimum].sum() / self.volume)
            raise ValueError(
                f"mesh too coarse: {local[worst]:.2f} vertices per wavelength "
                f"{float(wavelength):.4g} in its coarsest region (near vertex {worst} at "
                f"({where}); mean {self.vertices_per_wavelength(wavelength):.2f}, "
                f"{100 * share:.0f} % of the area below), need >= {minimum:g} everywhere "
                f"(edges <= {float(wavelength) / minimum:.4g})"
            )

    def face_quality(self) -> dict[str, Any]:
        """Slivers (smallest angle below :data:`SLIVER_ANGLE`) and very obtuse faces
        (largest angle above :data:`OBTUSE_ANGLE`): counts, the extreme angles and the
        worst face of each, and the smallest face area over the mean."""
        ang = geo.face_angles(self.vertices, self.faces)
        lo, hi = ang.min(axis=1), ang.max(axis=1)
        return {
            "min_angle": float(lo.min()),
            "max_angle": float(hi.max()),
            "slivers": int((lo < SLIVER_ANGLE).sum()),
            "worst_sliver": int(np.argmin(lo)),
            "obtuse": int((hi > OBTUSE_ANGLE).sum()),
            "worst_obtuse": int(np.argmax(hi)),
            "min_area_ratio": float(self.face_areas.min() / self.face_areas.mean()),
        }

    def curvature_quality(self, wavelength: float) -> dict[str, Any]:
        r"""How noisy the vertex curvature is: the scatter of H and K about their
        area-weighted average over a ball of :data:`QUALITY_RADIUS` wavelengths, at most
        4 mean edges (about 60 vertices; the smoothed surface), relative to the RMS
        curvature of the average,
        :math:`s^2 = \langle(k_1^2 + k_2^2)/2\rangle = \langle 2\bar H^2 - \bar K\rangle`
        (at least :math:`\langle\bar H^2\rangle`: noise inflates the averaged K), and to
        :math:`s^2`, and the share of the area where K has the opposite sign of its
        average (only where that average exceeds 10 % of :math:`s^2`)."""
        inv = self.curvature_invariants()
        values = np.stack([inv["H"], inv["K"]], axis=1)
        radius = min(QUALITY_RADIUS * float(wavelength), 4.0 * self.mean_edge_length)
        avg = geo.ball_average(
            self.vertices, self.vertex_normals, values, self.vertex_weights, radius
        )
        m = self.vertex_weights / self.volume
        h2 = float(np.dot(m, avg[:, 0] ** 2))
        scale2 = max(2.0 * h2 - float(np.dot(m, avg[:, 1])), h2)
        dH, dK = inv["H"] - avg[:, 0], inv["K"] - avg[:, 1]
        firm = np.abs(avg[:, 1]) > 0.1 * scale2
        flips = firm & (inv["K"] * avg[:, 1] < 0)
        return {
            "method": self.curvature_method,
            "fit_radius": self.fit_radius,
            "radius": radius,
            "H_scatter": math.sqrt(float(np.dot(m, dH * dH)) / scale2),
            "K_scatter": math.sqrt(float(np.dot(m, dK * dK))) / scale2,
            "K_sign_flips": float(m[flips].sum()),
        }

    def random_normal(self, std: float, seed: int) -> NDArray[np.float64]:
        """Gaussian noise of `std` at the vertices, a function of their positions only
        (:func:`~.mesh_geometry.spatial_noise` on a lattice of half the mean edge): the
        same surface with its vertices in another order gets the same values."""
        spacing = 0.5 * self.mean_edge_length
        return float(std) * geo.spatial_noise(self.vertices, spacing, int(seed))

    # -- operators ----------------------------------------------------------------------

    @cached_property
    def gradient_operator(self) -> sp.csr_matrix:
        """sparse ``(3F, N)``: row ``c F + f`` gives component c of the gradient on face f"""
        return geo.gradient_matrix(self.faces, self.face_gradients, self.num_vertices)

    @cached_property
    def stiffness(self) -> sp.csr_matrix:
        r"""sparse ``(N, N)``: :math:`K_{ij} = \int\nabla\phi_i\cdot\nabla\phi_j`"""
        return geo.stiffness_matrix(
            self.faces, self.face_areas, self.face_gradients, self.num_vertices
        )

    @cached_property
    def mass(self) -> sp.csr_matrix:
        r"""sparse ``(N, N)``: consistent mass :math:`\int\phi_i\phi_j`"""
        return geo.mass_matrix(self.faces, self.face_areas, self.num_vertices)

    @property
    def mass_lumped(self) -> NDArray[np.float64]:
        """ndarray: lumped mass (the vertex weights; with ``lumping="barycentric"`` the row
        sums of :attr:`mass`)"""
        return self.vertex_weights

    @cached_property
    def laplacian(self) -> sp.csr_matrix:
        """sparse ``(N, N)``: :math:`L = -m^{-1} K` (lumped mass)"""
        return sp.csr_matrix(sp.diags(-1.0 / self.vertex_weights) @ self.stiffness)

    def gradient(self, data: NDArray[np.float64]) -> NDArray[np.float64]:
        """Gradient of the P1 field with vertex values `data` on every face, ``(F, 3)``."""
        return (self.gradient_operator @ np.asarray(data)).reshape(3, -1).T

    def laplace(self, data: NDArray[np.float64]) -> NDArray[np.float64]:
        """:math:`L u` at the vertices."""
        return self.laplacian @ np.asarray(data)

    # -- curvature ----------------------------------------------------------------------

    @cached_property
    def curvature(self) -> NDArray[np.float64]:
        r"""ndarray ``(N, 3, 3)``: :math:`\mathsf b = -\nabla_s n` at the vertices"""
        if self.curvature_method == "analytic":
            curv = self.surface.curvature(self.vertices)[1]
        elif self.curvature_method == "quadric":
            curv = self._quadric[0]
        elif self.curvature_method == "supplied":
            fit, normals = self._quadric
            _check_supplied_sign(self.supplied["H"], fit, self.vertex_weights)
            curv = geo.with_invariants(fit, normals, self.supplied["H"], self.supplied["K"])
        else:
            curv = geo.estimate_curvature(
                self.vertices, self.faces, self.face_areas, self.face_normals, self.vertex_normals
            )
        curv.flags.writeable = False
        return curv

    @cached_property
    def face_curvature(self) -> NDArray[np.float64]:
        """ndarray ``(F, 3, 3)``: vertex tensors rotated into the face plane, averaged"""
        return geo.face_curvature(
            self.faces, self.face_normals, self.vertex_normals, self.curvature
        )

    def curvature_invariants(self, where: str = "vertices") -> dict[str, NDArray[np.float64]]:
        """Mean H, Gaussian K, R = tr b^2, S = tr b^3 at ``"vertices"`` or ``"faces"``."""
        if where not in ("vertices", "faces"):
            raise ValueError(f"`where` must be 'vertices' or 'faces', got {where!r}")
        return geo.curvature_invariants(
            self.curvature if where == "vertices" else self.face_curvature
        )

    # -- the calculus of the general GSH (SI Eq. 33-34; see gsh_pypde.pde) ------------

    @cached_property
    def face_frames(self) -> NDArray[np.float64]:
        """ndarray ``(F, 3, 2)``: orthonormal tangent frame of each face (first edge, n x it)"""
        p = self.vertices[self.faces]
        t1 = p[:, 1] - p[:, 0]
        t1 /= np.linalg.norm(t1, axis=1)[:, None]
        return np.stack([t1, np.cross(self.face_normals, t1)], axis=2)

    @cached_property
    def _face_operators(self) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
        """Frame gradient ``(2F, N)``, corner means ``(F, N)`` and their transposes."""
        nf, nv = self.num_faces, self.num_vertices
        g2 = np.einsum("fkc,fca->afk", self.face_gradients, self.face_frames)  # (2, F, 3)
        rows = np.arange(2 * nf).reshape(2, nf, 1).repeat(3, axis=2)
        cols = np.broadcast_to(self.faces[None], (2, nf, 3))
        grad = sp.csr_matrix((g2.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * nf, nv))
        # corner quadrature: U_f = sum_k w_fk u_k / A_f (w_fk the corner areas)
        mean = sp.csr_matrix(
            (
                (self.corner_areas / self.face_areas[:, None]).ravel(),
                (np.arange(nf).repeat(3), self.faces.ravel()),
            ),
            shape=(nf, nv),
        )
        return grad, mean, sp.csr_matrix(sp.vstack([grad, mean]).T)

    def curvature_fields(self) -> dict[str, NDArray[np.float64]]:
        r"""Face curvature tensors in the face frames: :math:`b^{\alpha\beta}`,
        :math:`c^{\alpha\beta}` ``(2, 2, F)``, :math:`\mathcal H, \mathcal R` ``(F,)`` and
        the frame metric (the identity)."""
        fr = self.face_frames
        bf = np.einsum("fca,fcd,fdb->abf", fr, self.face_curvature, fr)
        cf = np.einsum("agf,gbf->abf", bf, bf)
        return {
            "ainv": np.eye(2)[:, :, None],
            "b_up": bf,
            "c_up": cf,
            "H": 0.5 * (bf[0, 0] + bf[1, 1]),
            "R": cf[0, 0] + cf[1, 1],
        }

    def point_invariants(self) -> dict[str, NDArray[np.float64]]:
        r""":math:`\mathcal H, \mathcal K, \mathcal R` at the vertices."""
        return self.curvature_invariants("vertices")

    def gradient_terms(self, data: NDArray[np.float64]):
        """``(U, U2, p)`` per face: corner means of u and u^2 (the corner quadrature of the
        vertex weights) and the gradient in the face frame ``(2, F)``."""
        grad, mean, _ = self._face_operators
        return mean @ data, mean @ (data * data), (grad @ data).reshape(2, -1)

    def gradient_terms_adjoint(self, u, dfdu, dfdu2, flux) -> NDArray[np.float64]:
        r"""Vertex values of the lumped :math:`L^2` gradient of
        :math:`\sum_f A_f f(U_f, U_{2,f}, p_f)`: exact (the chain rule through the linear
        maps of :meth:`gradient_terms`, divided by the vertex weights)."""
        a = self.face_areas
        grad, mean, both_t = self._face_operators
        du2 = mean.T @ (a * dfdu2)
        out = both_t @ np.concatenate([(a * flux).ravel(), a * dfdu])
        out += 2.0 * u * du2
        return out / self.vertex_weights

    #: evaluate the gradient terms with the compiled face loop
    #: (:mod:`~.mesh_kernels`); False: the sparse-matrix numpy path
    compiled_kernels: bool = True

    @cached_property
    def _kernel_arrays(self) -> tuple[NDArray, NDArray, NDArray]:
        """Corner weights ``(F, 3)``, frame gradients ``(F, 3, 2)``, face areas."""
        grads = np.ascontiguousarray(
            np.einsum("fkc,fca->fka", self.face_gradients, self.face_frames)
        )
        weights = np.ascontiguousarray(self.corner_areas / self.face_areas[:, None])
        return weights, grads, np.ascontiguousarray(self.face_areas)

    def fused_gradient_terms(self, u: NDArray[np.float64], tens: dict[str, Any]):
        """``(f, gradient)`` of the curvature-tensor terms in one compiled face loop: the
        face density and the vertex values of :meth:`gradient_terms_adjoint` applied to
        the density's derivatives (:mod:`~.mesh_kernels`); None when
        :attr:`compiled_kernels` is False or a tensor is missing."""
        if not self.compiled_kernels or tens.get("B") is None or tens.get("Q") is None:
            return None
        key = (id(tens["B"]), id(tens["Q"]))
        cached = getattr(self, "_kernel_tensors", None)
        if cached is None or cached[0] != key:
            nf = self.num_faces
            shape = (2, 2, nf)
            B = mesh_kernels.face_tensor(np.broadcast_to(tens["B"], shape))
            Q = mesh_kernels.face_tensor(np.broadcast_to(tens["Q"], shape))
            cached = (key, B, Q, tens["B"], tens["Q"])  # the tensors keep their ids alive
            self._kernel_tensors = cached
        weights, grads, areas = self._kernel_arrays
        out = np.empty(self.num_vertices)
        dens = np.empty(self.num_faces)
        data = np.ascontiguousarray(u, dtype=float)
        mesh_kernels.gradient_terms_kernel(
            data, self.faces, weights, grads, areas, cached[1], cached[2], out, dens
        )
        return dens, out / self.vertex_weights

    def integrate_gradient_terms(self, f: NDArray[np.float64]) -> float:
        """Integral of a face density: ``sum(A_f f_f)``."""
        return float(np.dot(self.face_areas, f))

    def laplace_beltrami(self, data: NDArray[np.float64]) -> NDArray[np.float64]:
        """:math:`L u` at the vertices (the calculus' name for :meth:`laplace`)."""
        return self.laplace(data)

    # -- py-pde interface ---------------------------------------------------------------

    def integrate_data(self, data: NDArray[np.float64]) -> float:
        """Lumped quadrature of vertex values: ``sum(m * data)``."""
        return float(np.dot(self.vertex_weights, data))

    def get_boundary_conditions(self, bc="auto_periodic_neumann", rank: int = 0):
        """A closed surface has no boundary: only py-pde's defaults are accepted."""
        from pde.grids.boundaries.axes import BoundariesBase

        if isinstance(bc, BoundariesBase) and bc.grid == self:
            return bc
        if bc is None or bc in (
            "auto",
            "auto_periodic_neumann",
            "auto_periodic_dirichlet",
            "periodic",
            "natural",
        ):
            return super().get_boundary_conditions("periodic", rank=rank)
        raise ValueError(f"A closed surface has no boundary: bc={bc!r} is not accepted")

    def slice(self, indices):
        raise NotImplementedError("MeshGrid cannot be sliced")

    def get_random_point(self, *, boundary_distance: float = 0, coords="cartesian", rng=None):
        """A point uniformly distributed (by area) on the mesh, Cartesian (3 components)."""
        if coords != "cartesian":
            raise NotImplementedError("only coords='cartesian' is supported")
        rng = np.random.default_rng() if rng is None else rng
        f = rng.choice(self.num_faces, p=self.face_areas / self.face_areas.sum())
        s, t = rng.uniform(size=2)
        if s + t > 1:
            s, t = 1 - s, 1 - t
        p = self.vertices[self.faces[f]]
        return p[0] + s * (p[1] - p[0]) + t * (p[2] - p[0])

    def get_line_data(self, data: NDArray, extract: str = "auto") -> dict[str, Any]:
        """Vertex values against their z coordinate (``"auto"`` or ``"z"``), sorted by z."""
        if extract not in ("auto", "z"):
            raise ValueError(f"Unknown extraction {extract!r}; use 'z'")
        order = np.argsort(self.vertices[:, 2], kind="stable")
        z = self.vertices[order, 2]
        return {
            "data_x": z,
            "data_y": np.asarray(data)[..., order],
            "extent_x": (float(z[0]), float(z[-1])),
            "label_x": "z",
            "label_y": "value",
        }

    def get_image_data(self, data: NDArray, **kwargs) -> dict[str, Any]:
        raise NotImplementedError("a mesh has no image: write a VTU file (MeshGrid.write)")


def _rebuild(args, kwargs) -> MeshGrid:
    return MeshGrid(*args, **kwargs)


def _grid_from_file_state(spec: dict[str, Any], lumping: str, fit_radius) -> MeshGrid:
    path = Path(spec["path"])
    if not path.is_file():
        raise ValueError(f"the mesh file {str(path)!r} of this grid no longer exists")
    if mesh_io.file_checksum(path) != spec["sha256"]:
        raise ValueError(f"the mesh file {str(path)!r} has changed since the field was stored")
    return MeshGrid.from_file(
        path,
        scale=spec["scale"],
        lumping=lumping,
        weld=spec.get("weld", 0.0),
        refine=spec.get("refine", 0),
        fit_radius=fit_radius,
    )


def _checked_supplied(supplied: dict[str, Any] | None, n: int) -> dict[str, Any] | None:
    """Per-vertex H and K (finite, one value per vertex), read-only copies."""
    if supplied is None:
        return None
    if set(supplied) != {"H", "K"}:
        raise ValueError(f"`supplied` must hold 'H' and 'K', got {sorted(supplied)}")
    out = {}
    for name, values in supplied.items():
        arr = np.array(values, dtype=float).reshape(-1)
        if arr.shape != (n,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"supplied {name} must be {n} finite values, one per vertex")
        arr.flags.writeable = False
        out[name] = arr
    return out


def _check_supplied_sign(H, fit: NDArray[np.float64], weights: NDArray[np.float64]) -> None:
    """Refuse supplied H whose sign is opposite to the fitted surface's on average."""
    fitted = 0.5 * np.einsum("nii->n", fit)
    if float(np.dot(weights, H * fitted)) < 0:
        raise ValueError(
            "the supplied H has the opposite sign of the surface's mean curvature: here "
            "H = -1/R on a sphere (outward normals), ParaView's and pyvista's curvature "
            "filters give +1/R; negate the point data H"
        )


def _welded(verts, faces, data: dict[str, Any], tol: float, name: str):
    """Vertices merged (:func:`~.mesh_geometry.weld_vertices`) and the file's H, K."""
    n0 = len(verts)
    verts, faces, first = geo.weld_vertices(verts, faces, 0.0)
    if tol > 0:
        verts, faces, again = geo.weld_vertices(verts, faces, tol)
        first = first[again]
    if len(verts) < n0:
        _logger.info(
            "%s: welded %d vertices into %d (%s)",
            name,
            n0,
            len(verts),
            f"closer than {tol:g} h" if tol > 0 else "exactly coincident",
        )
    if "H" in data and "K" in data:
        return verts, faces, {"H": data["H"][first], "K": data["K"][first]}
    return verts, faces, None


def _refined(verts, faces, supplied, fit_radius):
    """One subdivision; new vertices on the PN cubic of the fitted normals, supplied
    H, K interpolated linearly along the edges."""
    verts, faces = geo.validate_mesh(verts, faces)
    start = geo.vertex_normals_max(verts, faces)
    normals = geo.estimate_curvature_quadric(verts, faces, start, radius=fit_radius)[1]
    verts, faces, edges = geo.subdivide(verts, faces, normals)
    if supplied is not None:
        supplied = {k: np.concatenate([v, v[edges].mean(axis=1)]) for k, v in supplied.items()}
    return verts, faces, supplied


def _grid_from_arrays_state(spec: dict[str, Any], lumping: str, fit_radius) -> MeshGrid:
    if "sha256" in spec:
        grid = _ARRAY_MESHES.get(spec["sha256"])
        if grid is None:
            raise ValueError(
                "this mesh was built from arrays too large for the stored state and is not "
                "in memory: store meshes with MeshGrid.write_mesh(path) and from_file(path)"
            )
        return MeshGrid(grid.vertices, grid.faces, lumping=lumping, fit_radius=fit_radius)
    nf = spec["num_faces"]
    faces = _decode(spec["faces"], np.int32, (nf, 3)).astype(np.int64)
    verts = _decode(spec["vertices"], np.float64, (-1, 3))
    return MeshGrid(verts, faces, lumping=lumping, fit_radius=fit_radius)


# -- shapes ---------------------------------------------------------------------------------


def _edge_from(edge_length, wavelength, vertices_per_wavelength) -> float | None:
    if wavelength is None:
        if vertices_per_wavelength is not None:
            raise ValueError("`vertices_per_wavelength` needs `wavelength`")
        return edge_length
    if edge_length is not None:
        raise ValueError("give either `edge_length` or `wavelength`, not both")
    vpw = (
        MIN_VERTICES_PER_WAVELENGTH if vertices_per_wavelength is None else vertices_per_wavelength
    )
    if not (isinstance(vpw, (int, float)) and vpw >= MIN_VERTICES_PER_WAVELENGTH):
        raise ValueError(
            f"`vertices_per_wavelength` must be >= {MIN_VERTICES_PER_WAVELENGTH}, got {vpw!r}"
        )
    return float(wavelength) / vpw


def icosphere(
    radius: float,
    subdivisions: int | None = None,
    *,
    frequency: int | None = None,
    edge_length: float | None = None,
    wavelength: float | None = None,
    vertices_per_wavelength: float | None = None,
    curvature: str = "analytic",
    lumping: str = "voronoi",
) -> MeshGrid:
    """Geodesic icosphere of `radius`: give `subdivisions` (frequency 2**s, ``10 4^s + 2``
    vertices), `frequency` n (``10 n^2 + 2`` vertices), a mean `edge_length`, or a
    `wavelength` with `vertices_per_wavelength` (default the minimum)."""
    edge = _edge_from(edge_length, wavelength, vertices_per_wavelength)
    shape = Icosphere.build(radius, subdivisions, frequency=frequency, edge_length=edge)
    return MeshGrid.from_shape(shape, curvature=curvature, lumping=lumping)


def ellipsoid(
    A: float,
    B: float,
    C: float,
    *,
    frequency: int | None = None,
    edge_length: float | None = None,
    wavelength: float | None = None,
    vertices_per_wavelength: float | None = None,
    curvature: str = "analytic",
    lumping: str = "voronoi",
) -> MeshGrid:
    """Ellipsoid with semi-axes A, B, C: the scaled icosphere, its mean edge sized on the
    longest axis (`frequency` or `edge_length`/`wavelength`). A spheroid about z
    (A == B != C) sized by an edge length or a wavelength is meshed by rings instead
    (:class:`~.mesh_shapes.RingSpheroid`: edges of about the same length everywhere,
    the mean edge at most the requested one)."""
    edge = _edge_from(edge_length, wavelength, vertices_per_wavelength)
    if frequency is None and edge is not None and A == B and A != C:
        shape = _fit_rings(lambda e: RingSpheroid(A, C, e), edge)
    else:
        shape = Ellipsoid.build(A, B, C, frequency=frequency, edge_length=edge)
    return MeshGrid.from_shape(shape, curvature=curvature, lumping=lumping)


def _fit_rings(make: Callable[[float], Shape], edge: float) -> Shape:
    """The ring-meshed shape ``make(spacing)`` whose mean edge is at most `edge`: rings
    zipped by angle have diagonals, so the mean edge is about 9 % above the spacing
    (measured on tori and capsules); the spacing is reduced until it fits. (On a closed
    mesh every edge belongs to two faces: the mean over the faces' sides is the mean
    edge.)"""
    shape = make(edge)
    for _ in range(6):
        verts, faces = shape.mesh()
        p = verts[faces]
        mean = float(np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2).mean())
        if mean <= edge:
            return shape
        shape = make(shape.edge_length * 0.999 * edge / mean)
    return shape


def torus(
    R1: float,
    R2: float,
    *,
    edge_length: float | None = None,
    wavelength: float | None = None,
    vertices_per_wavelength: float | None = None,
    curvature: str = "analytic",
    lumping: str = "voronoi",
) -> MeshGrid:
    """Ring torus with major radius R1 and tube radius R2: rings about `edge_length`
    apart, or, given a `wavelength`, a mean edge of at most ``wavelength /
    vertices_per_wavelength``."""
    edge = _edge_from(edge_length, wavelength, vertices_per_wavelength)
    if edge is None:
        raise ValueError("give `edge_length` or `wavelength`")
    shape = (
        Torus(R1, R2, edge) if wavelength is None else _fit_rings(lambda e: Torus(R1, R2, e), edge)
    )
    return MeshGrid.from_shape(shape, curvature=curvature, lumping=lumping)


def capsule(
    radius: float,
    length: float,
    *,
    edge_length: float | None = None,
    wavelength: float | None = None,
    vertices_per_wavelength: float | None = None,
    curvature: str = "analytic",
    lumping: str = "voronoi",
) -> MeshGrid:
    """Cylinder of `radius` and `length` along z closed by hemispherical caps: rings about
    `edge_length` apart, or, given a `wavelength`, a mean edge of at most ``wavelength /
    vertices_per_wavelength``."""
    edge = _edge_from(edge_length, wavelength, vertices_per_wavelength)
    if edge is None:
        raise ValueError("give `edge_length` or `wavelength`")
    if wavelength is None:
        shape = Capsule(radius, length, edge)
    else:
        shape = _fit_rings(lambda e: Capsule(radius, length, e), edge)
    return MeshGrid.from_shape(shape, curvature=curvature, lumping=lumping)


def from_file(path: str | Path, scale: float = 1.0, **kwargs) -> MeshGrid:
    """:meth:`MeshGrid.from_file` (keywords ``lumping``, ``weld``, ``refine``,
    ``fit_radius``)."""
    return MeshGrid.from_file(path, scale=scale, **kwargs)


# -- py-pde operators -----------------------------------------------------------------------


def make_laplace(grid: MeshGrid, **kwargs) -> Callable:
    """:math:`L u` (lumped-mass P1 Laplacian) for py-pde; data carry one ghost cell each side."""
    lap = grid.laplacian

    def apply(arr: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        out[...] = lap @ arr[1:-1]

    return apply


OPERATORS: dict[str, tuple[Callable[..., Callable], int, int]] = {"laplace": (make_laplace, 0, 0)}
"""dict: operator name -> (factory, rank_in, rank_out), registered with py-pde"""

register_operators(MeshGrid, OPERATORS)


__all__ = [
    "MeshBasis",
    "CURVATURE_METHODS",
    "INLINE_STATE_BYTES",
    "MAX_H_SCATTER",
    "MAX_K_FLIPS",
    "MAX_K_SCATTER",
    "MAX_REFINED_VERTICES",
    "MIN_LOCAL_VERTICES_PER_WAVELENGTH",
    "MIN_VERTICES_PER_WAVELENGTH",
    "OBTUSE_ANGLE",
    "QUALITY_RADIUS",
    "SLIVER_ANGLE",
    "MeshCoordinates",
    "MeshGrid",
    "OPERATORS",
    "capsule",
    "ellipsoid",
    "from_file",
    "icosphere",
    "torus",
]


class MeshBasis(SpectralBasis):
    """The discretisation of a :class:`MeshGrid`: nodal values, a sparse Laplacian.

    Coefficients are the vertex values (``forward`` and ``backward`` are copies); the
    Laplacian is the sparse :math:`L = -m^{-1}K` with the lumped weights m, symmetric in
    the m-weighted product, so the stepper treats the linear part implicitly
    (``eigenvalues`` is None); the general form's calculus is the grid's. Products are
    evaluated at the vertices and the faces' corner quadrature (dealias ``"none"``): the
    rate is the exact gradient of the discrete energy. :meth:`extrema` is the default
    one, the vertex extremes: P1 elements are linear on each face, so these are exact.
    """

    supported_dealias = ("none",)

    def __init__(self, grid: MeshGrid):
        if not isinstance(grid, MeshGrid):
            raise ValueError(f"need a MeshGrid, got {type(grid).__name__}")
        self.grid = grid
        self.shape = grid.shape
        self.laplacian = grid.laplacian
        self.mass = grid.vertex_weights
        self.calculus = grid
        self._volume = float(np.sum(self.mass))

    @property
    def library(self) -> str:
        """No transforms on a mesh (the identity on vertex values): scipy's sparse
        matrices do the operators (for run summaries)."""
        return "scipy.sparse (no transforms: vertex values)"

    def __repr__(self) -> str:
        return f"MeshBasis({self.grid.num_vertices} vertices, {self.grid.num_faces} faces)"

    def forward(self, values: np.ndarray) -> np.ndarray:
        return np.array(values, dtype=float)

    def backward(self, coeffs: np.ndarray) -> np.ndarray:
        return np.array(coeffs, dtype=float)

    def integrate(self, values: np.ndarray) -> float:
        return float(np.dot(self.mass, values))

    @property
    def volume(self) -> float:
        return self._volume

    def norm(self, coeffs: np.ndarray) -> float:
        return math.sqrt(float(np.dot(self.mass, coeffs * coeffs)) / self._volume)

    def inner(self, c1: np.ndarray, c2: np.ndarray) -> float:
        return float(np.dot(self.mass, c1 * c2))

    def max_abs_bound(self, coeffs: np.ndarray) -> float:
        return float(np.max(np.abs(coeffs)))


@register_basis(MeshGrid)
def _mesh_factory(grid: Any) -> SpectralBasis:
    return MeshBasis(grid)
