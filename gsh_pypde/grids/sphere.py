r"""A spectral py-pde grid for scalar fields on the surface of a sphere.

py-pde 0.59 has no grid for a curved surface: its :class:`~pde.grids.SphericalSymGrid`
discretises only the radius of a solid ball. :class:`SphereSurfaceGrid` discretises
the colatitude :math:`\theta` and the longitude :math:`\phi` of a sphere of radius
:math:`R` (in units of the film thickness) on the uniform cell-centred grid

.. math::
    \theta_j = (j + \tfrac12) \frac{\pi}{n_\theta}, \qquad
    \phi_k = \frac{2 \pi k}{n_\phi},

which is at the same time py-pde's uniform cell-centred axis layout and Fejer's first
quadrature rule. Differential operators are spectral and exact for fields band-limited
to degree ``lmax``; they are registered with py-pde for the ``numpy`` backend and, via
a numba ``objmode`` wrapper, for the default ``numba`` backend:

* ``laplace``: Laplace-Beltrami, :math:`\Delta Y_{lm} = -l(l+1) R^{-2} Y_{lm}`
* ``biharmonic``: :math:`\Delta^2`
* ``gradient``: surface gradient, components
  :math:`(R^{-1} \partial_\theta u, (R \sin\theta)^{-1} \partial_\phi u)` in the
  orthonormal frame :math:`(e_\theta, e_\phi)` (rank 0 -> 1)
* ``gradient_squared``: :math:`|\nabla u|^2` at the grid points

The sphere has no boundary: boundary conditions are not used. ``bc=None`` skips
them, the py-pde defaults (``"auto"``, ``"auto_periodic_neumann"``, ...) are accepted
and only fill the ghost cells (Neumann in theta, periodic in phi, which matters only for
py-pde's linear interpolation next to the poles); anything else raises ValueError.

Limitations, stated honestly: py-pde's :class:`~pde.grids.coordinates.CoordinatesBase`
assumes the coordinate dimension equals the embedding dimension. Here ``grid.dim == 2``
(two coordinates, vector fields have two components) while points live in 3D, so
Cartesian coordinates are handled by this module's own methods
(:meth:`SphereSurfaceGrid.cartesian_coordinates`,
:meth:`SphereSurfaceGrid.point_to_cartesian`,
:meth:`SphereSurfaceGrid.point_from_cartesian`, :meth:`SphereSurfaceGrid.transform`),
which take and return three components. ``distance`` is the chord length (use
:meth:`SphereSurfaceGrid.geodesic_distance` for arc length). Images and vector plots use
the (phi, theta) plane without map projection.

The operators and :class:`~gsh_pypde.grids.sht.SHT` objects reuse internal buffers:
do not call the same grid's operators from several threads at once.
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pde.grids.base import DimensionError, GridBase
from pde.grids.coordinates import CoordinatesBase

from ..tools.validation import check_int
from ._identity import KeyedIdentity
from ._operators import register_operators
from .sht import SHT, make_sht, resize_coefficients

#: Largest degree of a :class:`SphereSurfaceGrid` (see its constructor).
MAX_LMAX = 4095

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import NDArray
    from pde.grids.boundaries.axes import BoundariesBase

    Operator = Callable[[NDArray[np.float64], NDArray[np.float64]], None]

_ACCEPTED_BCS = (
    "auto",
    "auto_periodic_neumann",
    "auto_periodic_dirichlet",
    "natural",
    "periodic",
)


class SphereSurfaceCoordinates(KeyedIdentity, CoordinatesBase):
    """Colatitude and longitude on the surface of a sphere of radius `radius`.

    ``dim`` is 2 (two coordinates). Unlike py-pde's coordinate classes, Cartesian
    points have three components: :meth:`pos_to_cart` returns ``(..., 3)`` arrays and
    :meth:`pos_from_cart` takes them (projecting radially onto the sphere).
    """

    dim = 2
    axes = ["theta", "phi"]
    _axes_alt = {"theta": ["θ"], "phi": ["φ"]}
    coordinate_limits = [(0.0, np.pi), (0.0, 2 * np.pi)]

    def __init__(self, radius: float = 1.0):
        self.radius = float(radius)

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}(radius={self.radius})"

    def _key(self) -> tuple:
        return (self.radius,)

    def _pos_to_cart(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        theta, phi = points[..., 0], points[..., 1]
        rsin = self.radius * np.sin(theta)
        return np.stack(
            (rsin * np.cos(phi), rsin * np.sin(phi), self.radius * np.cos(theta)), axis=-1
        )

    def pos_from_cart(self, points, *, axis: int = -1) -> NDArray[np.float64]:
        """(theta, phi) of 3D Cartesian points (projected radially on the sphere)."""
        points = np.moveaxis(np.atleast_1d(np.asarray(points, dtype=float)), axis, -1)
        if points.shape[-1] != 3:
            msg = f"Cartesian points on the sphere need 3 components, got {points.shape}"
            raise DimensionError(msg)
        return self._pos_from_cart(points)

    def _pos_from_cart(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        x, y, z = points[..., 0], points[..., 1], points[..., 2]
        theta = np.arctan2(np.hypot(x, y), z)
        phi = np.mod(np.arctan2(y, x), 2 * np.pi)
        return np.stack((theta, phi), axis=-1)

    def _scale_factors(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        theta = points[..., 0]
        return np.array([np.full_like(theta, self.radius), self.radius * np.sin(theta)])

    def _volume_factor(self, points: NDArray[np.float64]):
        return self.radius**2 * np.sin(points[..., 0])

    def _cell_volume(self, c_low, c_high):
        t1, p1 = c_low[..., 0], c_low[..., 1]
        t2, p2 = c_high[..., 0], c_high[..., 1]
        return self.radius**2 * (p2 - p1) * (np.cos(t1) - np.cos(t2))

    def _basis_rotation(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Cartesian components of (e_theta, e_phi): shape ``(2, 3, ...)``."""
        theta, phi = points[..., 0], points[..., 1]
        st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
        return np.array([[ct * cp, ct * sp, -st], [-sp, cp, np.zeros_like(theta)]])

    def vec_to_cart(self, points, components) -> NDArray[np.float64]:
        """Cartesian (3D) vectors of tangent vectors given in (e_theta, e_phi)."""
        points = np.atleast_1d(points)
        basis = self._basis_rotation(points)
        return np.einsum("j...,ji...->i...", np.asarray(components), basis)


def _check_radius(radius: Any) -> float:
    if isinstance(radius, (bool, np.bool_)) or not isinstance(radius, numbers.Real):
        msg = f"`radius` must be a finite real number > 0, got {radius!r}"
        raise ValueError(msg)
    radius = float(radius)
    if not (math.isfinite(radius) and radius > 0):
        msg = f"`radius` must be a finite real number > 0, got {radius!r}"
        raise ValueError(msg)
    return radius


class SphereSurfaceGrid(KeyedIdentity, GridBase):
    r"""Spectral grid on the surface of a sphere of radius `radius`.

    Args:
        radius (float):
            Radius :math:`R` of the sphere (in units of the film thickness), > 0.
        lmax (int):
            Largest spherical-harmonic degree represented, >= 0.
        nlat (int, optional):
            Number of colatitude cells, >= ``lmax + 2`` (the default).
        nphi (int, optional):
            Number of longitude cells, >= ``2 lmax + 1`` (default ``2 lmax + 2``).
        backend (str, optional):
            SHT library, ``"ducc0"``, ``"shtns"`` or None (automatic, see
            :func:`~gsh_pypde.grids.sht.make_sht`; SHTns only serves grids with
            ``nlat > 2 lmax``, so the default grid uses ducc0).

    Attributes:
        radius (float): sphere radius R
        lmax (int): largest degree
        sht (:class:`~gsh_pypde.grids.sht.SHT`): transform between this grid and
            coefficients up to `lmax`
        laplacian_eigenvalues (ndarray): ``-l (l + 1) / R**2`` for every coefficient

    Grid data ``data[j, k]`` is the value at ``(theta_j, phi_k)``. The cell volumes are
    ``R**2`` times the Fejer-1 quadrature weights (which sum to ``4 pi R**2``), so
    :meth:`integrate` is exact for band-limited integrands of degree < ``nlat``.
    """

    axes_symmetric: list[str] = []
    boundary_names: dict[str, tuple[int, bool]] = {}

    def __init__(
        self,
        radius: float,
        lmax: int,
        *,
        nlat: int | None = None,
        nphi: int | None = None,
        backend: str | None = None,
    ):
        self.radius = _check_radius(radius)
        # a GSH pattern needs degrees >= 2; above MAX_LMAX the product grids of one field
        # outgrow a workstation's memory (lmax 4095 with dealias "2": 1 GB per array)
        check_int("lmax", lmax, minimum=2, maximum=MAX_LMAX)
        # the SHT validates lmax, nlat and nphi and raises ValueError naming them
        self.sht: SHT = make_sht(lmax, nlat=nlat, nphi=nphi, geometry="F1", backend=backend)
        self.lmax = self.sht.lmax
        self._backend_requested = backend

        self.c = SphereSurfaceCoordinates(self.radius)
        self._shape = self.sht.shape
        self._periodic = [False, True]
        self._axes_coords = (np.asarray(self.sht.theta), np.asarray(self.sht.phi))
        dphi = 2 * np.pi / self.sht.nphi
        # py-pde puts cell centres at bound + (k + 1/2) * spacing; the SHT's phi_k =
        # 2 pi k / nphi are the centres of cells [phi_k - dphi/2, phi_k + dphi/2]
        self._axes_bounds = ((0.0, float(np.pi)), (-dphi / 2, 2 * np.pi - dphi / 2))
        self._discretization = np.array([np.pi / self.sht.nlat, dphi])
        # cell volume R^2 w_j with w_j the per-point quadrature weight (sum 4 pi)
        self.cell_volume_data = (self.radius**2 * self.sht.weights / dphi, dphi)
        super().__init__()

        eig = self.sht.laplacian_eigenvalues(self.radius)
        eig.flags.writeable = False
        self.laplacian_eigenvalues = eig

    # -- identity -----------------------------------------------------------------------

    @property
    def state(self) -> dict[str, Any]:
        """dict: all information required for reconstructing the grid"""
        return {
            "radius": self.radius,
            "lmax": self.lmax,
            "nlat": self.sht.nlat,
            "nphi": self.sht.nphi,
            "backend": self._backend_requested,
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> SphereSurfaceGrid:  # type: ignore[override]
        """Create a grid from a stored `state` (see :attr:`state`)."""
        state = dict(state)
        state.pop("class", None)
        obj = cls(
            radius=state.pop("radius"),
            lmax=state.pop("lmax"),
            nlat=state.pop("nlat", None),
            nphi=state.pop("nphi", None),
            backend=state.pop("backend", None),
        )
        if state:
            msg = f"State items {list(state)} were not used"
            raise ValueError(msg)
        return obj

    def __reduce__(self):
        # the SHT holds library handles that cannot be pickled: rebuild from the state
        return (self.__class__.from_state, (self.state,))

    def _key(self) -> tuple:
        return (self.radius, self.lmax, self.shape)

    # -- geometry -----------------------------------------------------------------------

    @property
    def volume(self) -> float:
        """float: area ``4 pi R**2`` of the sphere"""
        return 4 * np.pi * self.radius**2

    def cartesian_coordinates(self) -> tuple[NDArray, NDArray, NDArray]:
        """Cartesian x, y, z of all grid points, each of shape ``(nlat, nphi)``."""
        xyz = self.c.pos_to_cart(self.cell_coords)
        return xyz[..., 0], xyz[..., 1], xyz[..., 2]

    def point_to_cartesian(self, points) -> NDArray[np.float64]:
        """3D Cartesian coordinates of points given as (theta, phi), shape (..., 3)."""
        return self.c.pos_to_cart(np.asarray(points, dtype=float))

    def point_from_cartesian(self, points) -> NDArray[np.float64]:
        """(theta, phi) of 3D Cartesian points, projected radially onto the sphere."""
        return self.c.pos_from_cart(points)

    def transform(self, coordinates, source: str, target: str) -> NDArray[np.float64]:
        """Convert points between ``"cartesian"`` (3 values), ``"grid"`` and ``"cell"``.

        Unlike py-pde's grids, Cartesian points have three components (the sphere
        is embedded in 3D) while grid and cell coordinates have two.
        """
        for name, value in (("source", source), ("target", target)):
            if value not in ("cartesian", "grid", "cell"):
                msg = f"`{name}` must be 'cartesian', 'grid' or 'cell', got {value!r}"
                raise ValueError(msg)
        coords = np.atleast_1d(np.asarray(coordinates, dtype=float))
        if source == "cartesian":
            if target == "cartesian":
                return coords
            grid_coords = self.point_from_cartesian(coords)
        elif source == "cell":
            if coords.shape[-1] != 2:
                msg = "Require 2 cell coordinates"
                raise DimensionError(msg)
            grid_coords = coords * self._discretization + self._coords_min
        else:
            if coords.shape[-1] != 2:
                msg = "Require 2 grid coordinates"
                raise DimensionError(msg)
            grid_coords = coords
        if target == "grid":
            return grid_coords
        if target == "cell":
            return (grid_coords - self._coords_min) / self._discretization
        return self.point_to_cartesian(grid_coords)

    @property
    def _coords_min(self) -> NDArray[np.float64]:
        return np.array([self._axes_bounds[0][0], self._axes_bounds[1][0]])

    def contains_point(self, points, *, coords: str = "cartesian") -> NDArray[np.bool_]:
        """Whether points lie on the sphere.

        Grid/cell points need ``0 <= theta <= pi`` (phi is periodic); Cartesian points
        need a distance from the centre equal to R within a relative 1e-8.
        """
        pts = np.atleast_1d(np.asarray(points, dtype=float))
        if coords == "cartesian":
            if pts.shape[-1] != 3:
                msg = "Cartesian points on the sphere need 3 components"
                raise DimensionError(msg)
            return np.isclose(np.linalg.norm(pts, axis=-1), self.radius, rtol=1e-8, atol=0)
        grid_coords = self.transform(pts, coords, "grid")
        theta = grid_coords[..., 0]
        return (theta >= 0) & (theta <= np.pi)

    def difference_vector(self, p1, p2, *, coords: str = "grid") -> NDArray[np.float64]:
        """3D Cartesian chord vector from `p1` to `p2`."""
        x1 = self.transform(p1, coords, "cartesian")
        x2 = self.transform(p2, coords, "cartesian")
        return x2 - x1

    def distance(self, p1, p2, *, coords: str = "grid"):
        """Euclidean (chord) distance between points; see :meth:`geodesic_distance`."""
        return np.linalg.norm(self.difference_vector(p1, p2, coords=coords), axis=-1)

    def geodesic_distance(self, p1, p2, *, coords: str = "grid"):
        """Great-circle distance on the sphere between points."""
        chord = self.distance(p1, p2, coords=coords)
        return 2 * self.radius * np.arcsin(np.clip(chord / (2 * self.radius), 0.0, 1.0))

    def get_random_point(
        self,
        *,
        boundary_distance: float = 0,
        coords: Literal["cartesian", "grid", "cell"] = "cartesian",
        rng: np.random.Generator | None = None,
    ) -> NDArray[np.float64]:
        """A point uniformly distributed on the sphere (`boundary_distance` is unused:
        the sphere has no boundary)."""
        if rng is None:
            rng = np.random.default_rng()
        cos_theta = rng.uniform(-1.0, 1.0)
        point = np.array([np.arccos(cos_theta), rng.uniform(0.0, 2 * np.pi)])
        return self.transform(point, "grid", coords)

    def slice(self, indices):
        msg = "SphereSurfaceGrid cannot be sliced: theta and phi only make sense together"
        raise NotImplementedError(msg)

    # -- boundary conditions ------------------------------------------------------------

    def get_boundary_conditions(self, bc="auto_periodic_neumann", rank: int = 0) -> BoundariesBase:
        """Ghost-cell filler; the sphere has no boundary, see the module docstring.

        Raises:
            ValueError: for any explicit boundary condition
        """
        from pde.grids.boundaries.axes import BoundariesBase

        if isinstance(bc, BoundariesBase) and bc.grid == self:
            return bc  # already built (by this method)
        if bc is None or (isinstance(bc, str) and bc in _ACCEPTED_BCS):
            return super().get_boundary_conditions("auto_periodic_neumann", rank=rank)
        msg = (
            f"The surface of a sphere has no boundary, so boundary condition {bc!r} "
            f"cannot be imposed; pass bc=None or one of {_ACCEPTED_BCS}"
        )
        raise ValueError(msg)

    # -- plotting -----------------------------------------------------------------------

    def _check_data(self, data: NDArray) -> None:
        if data.shape[-2:] != self.shape:
            msg = f"Shape {data.shape} of the data is not compatible with grid {self.shape}"
            raise ValueError(msg)

    def get_image_data(self, data: NDArray, **kwargs) -> dict[str, Any]:
        """Image of scalar data: longitude phi horizontal, colatitude theta vertical
        (north pole at the bottom, as py-pde plots images with ``origin="lower"``)."""
        self._check_data(data)
        return {
            "data": np.asarray(data).T,  # data[i, j] <-> (x[i], y[j])
            "x": self.axes_coords[1],
            "y": self.axes_coords[0],
            "extent": [*self.axes_bounds[1], *self.axes_bounds[0]],
            "label_x": "phi",
            "label_y": "theta",
        }

    def get_vector_data(self, data: NDArray, **kwargs) -> dict[str, Any]:
        """Vector data on the (phi, theta) image plane of :meth:`get_image_data`.

        ``data_x`` is the phi component and ``data_y`` the theta component of the
        tangent vector in the orthonormal frame, drawn without map-projection scaling.
        """
        if data.shape != (2, *self.shape):
            msg = f"Vector data must have shape {(2, *self.shape)}, got {data.shape}"
            raise ValueError(msg)
        img = self.get_image_data(data[0])
        img.pop("data")
        img["data_x"] = np.asarray(data[1]).T
        img["data_y"] = np.asarray(data[0]).T
        return img

    def get_line_data(self, data: NDArray, extract: str = "auto") -> dict[str, Any]:
        """Line data: ``"project_theta"`` (default, zonal mean over phi, weighted
        equally because all phi cells have the same area), ``"project_phi"``
        (area-weighted mean over theta), ``"cut_theta"`` (at the phi cell with index
        ``nphi // 2``) or ``"cut_phi"`` (at the equator ring closest to pi/2)."""
        self._check_data(data)
        if extract == "auto":
            extract = "project_theta"
        kind, _, axis_name = extract.partition("_")
        alias = {"0": "theta", "1": "phi", "θ": "theta", "φ": "phi"}
        axis_name = alias.get(axis_name, axis_name)
        if axis_name not in ("theta", "phi") or kind not in ("cut", "project"):
            msg = (
                f"Unknown extraction `{extract}`; use cut_theta, cut_phi, project_theta "
                "or project_phi"
            )
            raise ValueError(msg)
        axis = 0 if axis_name == "theta" else 1
        if kind == "cut":
            if axis == 0:
                data_y = np.take(data, self.shape[1] // 2, axis=-1)
            else:
                data_y = np.take(data, self.shape[0] // 2, axis=-2)
            label_y = f"Cut along {axis_name}"
        elif axis == 0:
            data_y = np.mean(data, axis=-1)
            label_y = "Projection onto theta"
        else:
            w = self.sht.weights / self.sht.weights.sum()
            data_y = np.einsum("...jk,j->...k", data, w)
            label_y = "Projection onto phi"
        return {
            "data_x": self.axes_coords[axis],
            "data_y": data_y,
            "extent_x": self.axes_bounds[axis],
            "label_x": axis_name,
            "label_y": label_y,
        }

    # -- spectral helpers ---------------------------------------------------------------

    def resample(self, data: NDArray, grid: SphereSurfaceGrid) -> NDArray[np.float64]:
        """Scalar `data` of this grid evaluated on the points of `grid` (spectrally).

        The expansion is zero-padded or truncated to ``grid.lmax``; exact when
        ``grid.lmax >= self.lmax`` (py-pde's ``interpolate_to_grid`` is linear).
        """
        if not isinstance(grid, SphereSurfaceGrid):
            msg = f"`grid` must be a SphereSurfaceGrid, got {type(grid).__name__}"
            raise TypeError(msg)
        alm = self.sht.analysis(data)
        return grid.sht.synthesis(resize_coefficients(alm, self.lmax, grid.lmax))

    def interpolate_spectral(
        self, data: NDArray, points, *, epsilon: float = 1e-13
    ) -> NDArray[np.float64]:
        """Spectral interpolation of band-limited scalar data at (theta, phi) points,
        shape ``(..., 2)``: the expansion is evaluated there by ducc0's
        ``synthesis_general`` (non-uniform FFT with relative accuracy `epsilon`).
        py-pde's :meth:`~pde.fields.ScalarField.interpolate` is linear instead."""
        import ducc0

        pts = np.asarray(points, dtype=float)
        loc = np.ascontiguousarray(pts.reshape(-1, 2))
        loc[:, 1] = np.mod(loc[:, 1], 2 * np.pi)
        alm = self.sht.analysis(data)
        res = ducc0.sht.synthesis_general(
            alm=alm[None],
            spin=0,
            lmax=self.lmax,
            loc=loc,
            epsilon=epsilon,
            nthreads=self.sht.nthreads,
        )
        return res[0].reshape(pts.shape[:-1])


# -- operators ----------------------------------------------------------------------------


def _spectral_operator(grid: SphereSurfaceGrid, factors: NDArray[np.float64]) -> Operator:
    """Operator ``out = synthesis(factors * analysis(arr_valid))`` on full data."""
    sht = grid.sht
    factors = np.ascontiguousarray(factors, dtype=np.float64)
    alm = sht.zeros()
    scratch = np.empty(sht.shape)

    def apply(arr: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        sht.analysis(arr[1:-1, 1:-1], out=alm)
        np.multiply(alm, factors, out=alm)
        if out.flags.c_contiguous:
            sht.synthesis(alm, out=out)
        else:
            out[...] = sht.synthesis(alm, out=scratch)

    return apply


def make_laplace(grid: SphereSurfaceGrid, **kwargs) -> Operator:
    """Spectral Laplace-Beltrami operator of `grid` (exact for band-limited data)."""
    return _spectral_operator(grid, grid.laplacian_eigenvalues)


def make_biharmonic(grid: SphereSurfaceGrid, **kwargs) -> Operator:
    """Spectral bi-Laplacian of `grid`: eigenvalues ``(l (l + 1))**2 / R**4``."""
    return _spectral_operator(grid, grid.laplacian_eigenvalues**2)


def make_gradient(grid: SphereSurfaceGrid, **kwargs) -> Operator:
    """Surface gradient (theta, phi components in the orthonormal frame)."""
    sht = grid.sht
    alm = sht.zeros()
    grad = np.empty((2, *sht.shape))
    inv_r = 1.0 / grid.radius

    def apply(arr: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        sht.analysis(arr[1:-1, 1:-1], out=alm)
        sht.gradient(alm, out=grad)
        np.multiply(grad, inv_r, out=out)

    return apply


def make_gradient_squared(grid: SphereSurfaceGrid, **kwargs) -> Operator:
    """``|grad u|**2`` evaluated at the grid points from the spectral gradient."""
    sht = grid.sht
    alm = sht.zeros()
    grad = np.empty((2, *sht.shape))
    inv_r2 = 1.0 / grid.radius**2

    def apply(arr: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        sht.analysis(arr[1:-1, 1:-1], out=alm)
        sht.gradient(alm, out=grad)
        np.einsum("ijk,ijk->jk", grad, grad, out=out)
        out *= inv_r2

    return apply


OPERATORS: dict[str, tuple[Callable[..., Operator], int, int]] = {
    "laplace": (make_laplace, 0, 0),
    "biharmonic": (make_biharmonic, 0, 0),
    "gradient": (make_gradient, 0, 1),
    "gradient_squared": (make_gradient_squared, 0, 0),
}
"""dict: operator name -> (factory, rank_in, rank_out), registered with py-pde"""


register_operators(SphereSurfaceGrid, OPERATORS)

__all__ = ["OPERATORS", "SphereSurfaceCoordinates", "SphereSurfaceGrid"]
