r"""A spectral py-pde grid on a surface of revolution (torus, doubled sphere, spheroid).

:class:`SurfaceOfRevolutionGrid` discretises the angle :math:`\theta_1` around the axis
and the profile parameter :math:`\theta_2` of a
:class:`~gsh_pypde.surfaces.SurfaceOfRevolution` on py-pde's uniform cell-centred layout

.. math::
    \theta_{1,i} = (i + \tfrac12) \frac{2\pi}{n_1}, \qquad
    \theta_{2,j} = (j + \tfrac12) \frac{2\pi}{n_2},

both periodic. Grid data ``data[i, j]`` is the value at :math:`(\theta_{1,i},
\theta_{2,j})`. Derivatives are Fourier (real FFTs along each axis; for even n the Nyquist mode is
dropped so that the discrete derivative is antisymmetric, see
:mod:`gsh_pypde.surfaces`). The cell volumes are
:math:`|J(\theta_2)|\,\Delta\theta_1\Delta\theta_2 / \mathrm{cover}` (the trapezoidal =
spectral rule for periodic integrands): for the torus they sum to
:math:`4\pi^2 R_1 R_2` to round-off.

Registered py-pde operators (numpy backend, and the numba backend through an
``objmode`` wrapper): ``laplace`` (Laplace-Beltrami, divergence form) and
``gradient_squared`` (:math:`a^{\alpha\beta} u_{,\alpha} u_{,\beta}`).

Limitations: py-pde's coordinate classes assume as many coordinates as embedding
dimensions, so Cartesian points (three components) come from
:meth:`SurfaceOfRevolutionGrid.cartesian_coordinates`; py-pde's ``interpolate`` is
linear in the parameter plane.

Discretisation: :class:`RevolutionBasis` (registered for this grid). All coefficients
depend on :math:`\theta_2` only, so a Fourier mode :math:`e^{i m \theta_1}` decouples
and the discrete Laplace-Beltrami operator becomes, per mode m, the real
:math:`n_2 \times n_2` matrix

.. math::
    L_m = -m^2\,\mathrm{diag}(a^{11}) + J^{-1} D_2\, \mathrm{diag}(J a^{22})\, D_2,

with :math:`D_2` the Fourier differentiation matrix (exactly the operator of
:func:`~gsh_pypde.grids.surfaces.laplace_beltrami`). It is self-adjoint in the
area-weighted inner product, so :math:`S_m = J^{1/2} L_m J^{-1/2}` is symmetric and
:math:`S_m = V_m \mathrm{diag}(\lambda_{mk}) V_m^T` (one ``eigh`` per mode when the basis
is built; 0.7 s for n1 = 531, n2 = 91, measured). The coefficients are
:math:`c_m = V_m^T J^{1/2} \hat u_m` (:math:`\hat u_m` the real FFT along theta1), in
which the GSH's linear part is diagonal with eigenvalues :math:`\lambda_{mk}`. The
curvature varies, so the model uses the general form (``calculus`` is the grid); products
are evaluated on the grid itself (dealias ``"none"``): with the antisymmetric Fourier
derivatives the discrete rate is still the exact gradient of the discrete energy, so
aliasing costs accuracy, not stability. The basis needs odd n1 and n2 (no Nyquist
modes) and :math:`J > 0` (not a doubled profile: spheres and spheroids have no basis
here yet). Images show the :math:`(\theta_1, \theta_2)` plane
without a map projection. On a doubled profile (sphere, spheroid) every surface point
appears twice; fields should be functions of the 3D position (see
:mod:`gsh_pypde.surfaces`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.fft as sfft
from pde.grids.base import GridBase
from pde.grids.coordinates import CoordinatesBase

from ..tools.validation import check_positive
from ._identity import KeyedIdentity
from ._operators import register_operators
from .bases import SpectralBasis, register_basis
from .surfaces import SurfaceOfRevolution, laplace_beltrami, surface_from_state

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import NDArray

    Operator = Callable[[NDArray[np.float64], NDArray[np.float64]], None]


class RevolutionCoordinates(KeyedIdentity, CoordinatesBase):
    """(theta1, theta2) on a surface of revolution; Cartesian points have 3 components."""

    dim = 2
    axes = ["theta1", "theta2"]
    _axes_alt = {"theta1": ["θ1"], "theta2": ["θ2"]}
    coordinate_limits = [(0.0, 2 * np.pi), (0.0, 2 * np.pi)]

    def __init__(self, surface: SurfaceOfRevolution):
        self.surface = surface

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.surface!r})"

    def _key(self) -> tuple:
        return tuple(sorted(self.surface.state.items()))

    def _pos_to_cart(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.surface.embedding(points[..., 0], points[..., 1])

    def _pos_from_cart(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        raise NotImplementedError("Cartesian -> (theta1, theta2) is not implemented")

    def _scale_factors(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        r, _, dr, dz, _, _ = self.surface.profile(points[..., 1])
        return np.array([np.abs(r), np.hypot(dr, dz)])

    def _volume_factor(self, points: NDArray[np.float64]):
        sf = self._scale_factors(points)
        return sf[0] * sf[1]


def _check_n(name: str, n: Any) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 4:
        raise ValueError(f"`{name}` must be an integer >= 4, got {n!r}")
    return int(n)


class SurfaceOfRevolutionGrid(KeyedIdentity, GridBase):
    r"""Fourier x Fourier grid on a :class:`~gsh_pypde.surfaces.SurfaceOfRevolution`.

    Args:
        surface: the surface (e.g. :class:`~gsh_pypde.surfaces.Torus`).
        n1: points around the axis (theta1), >= 4. The time stepper
            (:mod:`gsh_pypde.solvers.revolution`) needs odd n1 and n2: with even n the
            Nyquist mode has a zero derivative and would be a spurious unstable mode.
        n2: points along the profile (theta2), >= 4; even on a doubled profile
            (sphere, spheroid), where odd n2 would put a point on the pole.

    Attributes:
        surface: the surface
        geometry (:class:`~gsh_pypde.surfaces.SurfaceGeometry`): fundamental forms at
            the grid points, coefficient arrays of shape ``(n1, n2)`` (broadcast views)
        geometry_1d: the same with arrays of shape ``(n2,)`` (they depend on theta2 only)
        wavenumbers1, wavenumbers2: rfft wavenumbers with the Nyquist mode set to 0
    """

    axes_symmetric: list[str] = []
    boundary_names: dict[str, tuple[int, bool]] = {}

    def __init__(self, surface: SurfaceOfRevolution, n1: int, n2: int):
        if not isinstance(surface, SurfaceOfRevolution):
            raise ValueError(f"`surface` must be a SurfaceOfRevolution, got {surface!r}")
        self.surface = surface
        self.n1, self.n2 = _check_n("n1", n1), _check_n("n2", n2)
        d1, d2 = 2 * np.pi / self.n1, 2 * np.pi / self.n2
        self.c = RevolutionCoordinates(surface)
        self._shape = (self.n1, self.n2)
        self._periodic = [True, True]
        theta1 = (np.arange(self.n1) + 0.5) * d1
        theta2 = (np.arange(self.n2) + 0.5) * d2
        self._axes_coords = (theta1, theta2)
        self._axes_bounds = ((0.0, 2 * np.pi), (0.0, 2 * np.pi))
        self._discretization = np.array([d1, d2])
        self.geometry_1d = surface.geometry(theta2)
        if np.any(self.geometry_1d.jacobian == 0):
            raise ValueError("a grid point lies on the axis (sqrt(det a) = 0): use even n2")
        # every point is a cell centre, so the rule is the periodic trapezoidal rule
        self.geometry = surface.geometry(theta2, shape=self._shape)
        area2 = self.geometry_1d.area_element * d2 / surface.cover
        self.cell_volume_data = (np.full(self.n1, d1), area2)
        super().__init__()
        k1 = np.arange(self.n1 // 2 + 1, dtype=float)
        k2 = np.arange(self.n2 // 2 + 1, dtype=float)
        if self.n1 % 2 == 0:
            k1[-1] = 0.0  # drop the Nyquist mode: antisymmetric derivative
        if self.n2 % 2 == 0:
            k2[-1] = 0.0
        self.wavenumbers1, self.wavenumbers2 = k1, k2

    # -- identity -----------------------------------------------------------------------

    @property
    def state(self) -> dict[str, Any]:
        """dict: all information required for reconstructing the grid"""
        return {"surface": self.surface.state, "n1": self.n1, "n2": self.n2}

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> SurfaceOfRevolutionGrid:  # type: ignore[override]
        """Create a grid from a stored `state` (see :attr:`state`)."""
        state = dict(state)
        state.pop("class", None)
        obj = cls(surface_from_state(state.pop("surface")), state.pop("n1"), state.pop("n2"))
        if state:
            raise ValueError(f"State items {list(state)} were not used")
        return obj

    def __reduce__(self):
        return (self.__class__.from_state, (self.state,))

    def _key(self) -> tuple:
        return (tuple(sorted(self.surface.state.items())), self.n1, self.n2)

    # -- geometry -----------------------------------------------------------------------

    @property
    def volume(self) -> float:
        """float: area of the surface (sum of the cell volumes)"""
        return float(np.sum(self.cell_volume_data[1]) * 2 * np.pi)

    def cartesian_coordinates(self) -> tuple[NDArray, NDArray, NDArray]:
        """Cartesian x, y, z of all grid points, each of shape ``(n1, n2)``."""
        t1, t2 = np.meshgrid(*self._axes_coords, indexing="ij")
        xyz = self.surface.embedding(t1, t2)
        return xyz[..., 0], xyz[..., 1], xyz[..., 2]

    def point_to_cartesian(self, points) -> NDArray[np.float64]:
        """3D Cartesian coordinates of (theta1, theta2) points, shape (..., 3)."""
        pts = np.asarray(points, dtype=float)
        return self.surface.embedding(pts[..., 0], pts[..., 1])

    def slice(self, indices):
        raise NotImplementedError("SurfaceOfRevolutionGrid cannot be sliced")

    def get_random_point(self, *, boundary_distance: float = 0, coords="grid", rng=None):
        """A random (theta1, theta2), uniform in the parameter plane (not in area)."""
        if coords != "grid":
            raise NotImplementedError("only coords='grid' is supported")
        rng = np.random.default_rng() if rng is None else rng
        return rng.uniform(0.0, 2 * np.pi, size=2)

    def get_boundary_conditions(self, bc="auto_periodic_neumann", rank: int = 0):
        """Both axes are periodic: only periodic conditions (the defaults) are accepted."""
        from pde.grids.boundaries.axes import BoundariesBase

        if isinstance(bc, BoundariesBase) and bc.grid == self:
            return bc
        if bc is None or bc in ("auto", "auto_periodic_neumann", "auto_periodic_dirichlet"):
            bc = "periodic"
        if bc not in ("periodic", "natural"):
            raise ValueError(f"A closed surface has no boundary: bc={bc!r} is not accepted")
        return super().get_boundary_conditions("periodic", rank=rank)

    # -- spectral calculus --------------------------------------------------------------

    def derivative(self, data: NDArray[np.float64], axis: int) -> NDArray[np.float64]:
        """Spectral derivative of real `data` along axis 0 (theta1) or 1 (theta2).

        The last two axes of `data` are the grid axes; the Nyquist mode is dropped.
        """
        n = self.n1 if axis == 0 else self.n2
        k = self.wavenumbers1 if axis == 0 else self.wavenumbers2
        ax = data.ndim - 2 + axis
        shape = [1] * data.ndim
        shape[ax] = k.size
        coef = sfft.rfft(data, axis=ax, workers=1)
        coef *= 1j * k.reshape(shape)
        return sfft.irfft(coef, n=n, axis=ax, workers=1)

    def laplace_beltrami(self, data: NDArray[np.float64]) -> NDArray[np.float64]:
        """Laplace-Beltrami operator (divergence form) of scalar grid `data`."""
        return laplace_beltrami(data, self.geometry, self.derivative)

    # -- the calculus of the general GSH (SI Eq. 33-34; see gsh_pypde.pde) ------------

    def curvature_fields(self) -> dict[str, NDArray[np.float64]]:
        r"""Contravariant :math:`b^{\alpha\beta}`, :math:`c^{\alpha\beta}`,
        :math:`a^{\alpha\beta}` and :math:`\mathcal H, \mathcal R` at the grid points."""
        geo = self.geometry
        return {
            "ainv": geo.inverse_metric,
            "b_up": geo.raise_both(geo.curvature),
            "c_up": geo.raise_both(geo.third_form),
            "H": geo.mean_curvature,
            "R": geo.curvature_squared,
        }

    def point_invariants(self) -> dict[str, NDArray[np.float64]]:
        r""":math:`\mathcal H, \mathcal K, \mathcal R` at the grid points."""
        geo = self.geometry
        return {
            "H": geo.mean_curvature,
            "K": geo.gaussian_curvature,
            "R": geo.curvature_squared,
        }

    def gradient_terms(self, data: NDArray[np.float64]):
        """``(u, u^2, [D1 u, D2 u])`` at the grid points (collocated quadrature)."""
        return data, data * data, np.stack([self.derivative(data, 0), self.derivative(data, 1)])

    def gradient_terms_adjoint(self, u, dfdu, dfdu2, flux) -> NDArray[np.float64]:
        r"""Grid values of the :math:`L^2` gradient of
        :math:`\int [\partial_u f\, v + \partial_{u^2} f\, 2uv + F^\alpha D_\alpha v]\,dA`
        of the field u, i.e.
        :math:`\partial_u f + 2u\,\partial_{u^2} f - J^{-1} D_\alpha(J F^\alpha)`.

        Exact for the discrete energy: the Fourier derivatives are antisymmetric
        (Nyquist modes dropped), so :math:`\sum_i J_i F^\alpha_i (D_\alpha v)_i =
        -\sum_i D_\alpha(J F^\alpha)_i v_i`. The signed J of a doubled profile keeps the
        integrand smooth; it cancels in the quotient.
        """
        jac = self.geometry.jacobian
        div = self.derivative(jac * flux[0], 0) + self.derivative(jac * flux[1], 1)
        return dfdu + 2.0 * u * dfdu2 - div / jac

    def integrate_gradient_terms(self, f: NDArray[np.float64]) -> float:
        """Integral of a density given at the gradient-term points (the grid points)."""
        return self.integrate_data(f)

    def integrate_data(self, data: NDArray[np.float64]) -> float:
        """Surface integral of grid `data` (spectrally accurate)."""
        return float(np.einsum("ij,i,j->", data, *self.cell_volume_data))

    def interpolate_spectral(self, data: NDArray[np.float64], points) -> NDArray[np.float64]:
        """Trigonometric interpolation of grid `data` at (theta1, theta2) `points`."""
        pts = np.asarray(points, dtype=float)
        coef = np.fft.fft2(data) / data.size
        m1 = np.fft.fftfreq(self.n1, 1.0 / self.n1)
        m2 = np.fft.fftfreq(self.n2, 1.0 / self.n2)
        off1, off2 = self._axes_coords[0][0], self._axes_coords[1][0]
        e1 = np.exp(1j * np.multiply.outer(pts[..., 0] - off1, m1))
        e2 = np.exp(1j * np.multiply.outer(pts[..., 1] - off2, m2))
        return np.einsum("...i,ij,...j->...", e1, coef, e2).real

    # -- plotting -----------------------------------------------------------------------

    def _check_data(self, data: NDArray) -> None:
        if data.shape[-2:] != self.shape:
            raise ValueError(f"Shape {data.shape} of the data is not compatible with {self.shape}")

    def get_image_data(self, data: NDArray, **kwargs) -> dict[str, Any]:
        """Image in the (theta1, theta2) plane: theta1 horizontal, theta2 vertical."""
        self._check_data(data)
        return {
            "data": np.asarray(data),
            "x": self.axes_coords[0],
            "y": self.axes_coords[1],
            "extent": [*self.axes_bounds[0], *self.axes_bounds[1]],
            "label_x": "theta1",
            "label_y": "theta2",
        }

    def get_line_data(self, data: NDArray, extract: str = "auto") -> dict[str, Any]:
        """Mean over theta1 as a function of theta2 (``"auto"``/``"project_theta1"``)."""
        self._check_data(data)
        if extract not in ("auto", "project_theta1"):
            raise ValueError(f"Unknown extraction {extract!r}; use 'project_theta1'")
        return {
            "data_x": self.axes_coords[1],
            "data_y": np.mean(data, axis=-2),
            "extent_x": self.axes_bounds[1],
            "label_x": "theta2",
            "label_y": "Mean over theta1",
        }

    def get_vector_data(self, data: NDArray, **kwargs) -> dict[str, Any]:
        """Coordinate components of a vector field on the (theta1, theta2) plane."""
        img = self.get_image_data(data[0])
        img.pop("data")
        img["data_x"], img["data_y"] = np.asarray(data[0]), np.asarray(data[1])
        return img


# -- operators ----------------------------------------------------------------------------


def make_laplace(grid: SurfaceOfRevolutionGrid, **kwargs) -> Operator:
    """Spectral Laplace-Beltrami operator of `grid` (divergence form)."""

    def apply(arr: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        out[...] = grid.laplace_beltrami(arr[1:-1, 1:-1])

    return apply


def make_gradient_squared(grid: SurfaceOfRevolutionGrid, **kwargs) -> Operator:
    """:math:`a^{\\alpha\\beta} u_{,\\alpha} u_{,\\beta}` at the grid points."""
    ai = grid.geometry.inverse_metric

    def apply(arr: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        u = arr[1:-1, 1:-1]
        p0, p1 = grid.derivative(u, 0), grid.derivative(u, 1)
        out[...] = ai[0, 0] * p0 * p0 + 2 * ai[0, 1] * p0 * p1 + ai[1, 1] * p1 * p1

    return apply


OPERATORS: dict[str, tuple[Callable[..., Operator], int, int]] = {
    "laplace": (make_laplace, 0, 0),
    "gradient_squared": (make_gradient_squared, 0, 0),
}
"""dict: operator name -> (factory, rank_in, rank_out), registered with py-pde"""


register_operators(SurfaceOfRevolutionGrid, OPERATORS)


class RevolutionBasis(SpectralBasis):
    """Per-theta1-mode eigenbasis of the discrete Laplace-Beltrami operator (module doc).

    :meth:`extrema` is the default one, the extremes of the grid values: the meridional
    modes are eigenvectors of a difference operator, with no interpolant between the
    points to refine on.
    """

    supported_dealias = ("none",)

    def __init__(self, grid: SurfaceOfRevolutionGrid):
        if not isinstance(grid, SurfaceOfRevolutionGrid):
            raise ValueError(f"need a SurfaceOfRevolutionGrid, got {type(grid).__name__}")
        if grid.n1 % 2 == 0 or grid.n2 % 2 == 0:
            raise ValueError(
                f"the surface-of-revolution basis needs odd n1 and n2 (got {grid.n1}, "
                f"{grid.n2}): with even n the Nyquist mode has a zero discrete derivative "
                "and would be a spurious unstable mode"
            )
        geo = grid.geometry_1d
        jac = np.asarray(geo.jacobian, dtype=float)
        if np.any(jac <= 0):
            raise ValueError(
                "the surface-of-revolution basis needs sqrt(det a) > 0: a doubled profile "
                "(sphere, spheroid) is not supported; use SphereSurfaceGrid for a sphere"
            )
        self.grid = grid
        self.shape = grid.shape
        self.calculus = grid
        n1, n2 = grid.n1, grid.n2
        ai = geo.inverse_metric
        a11, a22 = np.asarray(ai[0, 0]), np.asarray(ai[1, 1])
        d2 = grid.derivative(np.eye(n2)[None], 1)[0].T  # d2[i, j] = d(e_j)/dtheta2 at i
        d2 = 0.5 * (d2 - d2.T)  # exactly antisymmetric (round-off)
        sj = np.sqrt(jac)
        dm = d2 / sj[None, :]
        core = dm.T @ ((jac * a22)[:, None] * dm)
        # core = J^-1/2 D2^T diag(J a22) D2 J^-1/2 = -(J^-1/2 D2 diag(J a22) D2 J^-1/2)
        m = grid.wavenumbers1
        mats = -(m[:, None, None] ** 2) * np.diag(a11)[None] - core[None]
        mats = 0.5 * (mats + np.swapaxes(mats, 1, 2))
        lam, vec = np.linalg.eigh(mats)
        self.eigenvalues = lam  # shape (n_m, n2), all <= 0
        self.vectors = np.ascontiguousarray(vec)  # (n_m, n2, n2): columns are eigenvectors
        self._vectors_t = np.ascontiguousarray(np.swapaxes(vec, 1, 2))
        self._sqrt_jac = sj
        self.n1 = n1
        w = np.full(m.size, 2.0)
        w[0] = 1.0
        d1, d2s = grid.discretization
        self._norm_w = w[:, None] * (d1 * d2s / n1) / grid.volume / grid.surface.cover

    def __repr__(self) -> str:
        return f"RevolutionBasis({self.grid.surface!r}, n1={self.grid.n1}, n2={self.grid.n2})"

    @staticmethod
    def _apply(mats: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Per-mode real matrices applied to complex vectors: one batched real matmul
        on the (real, imaginary) pair (measured 10x faster than einsum at 531 x 91)."""
        pair = np.stack([z.real, z.imag], axis=-1)
        out = mats @ pair
        return out[..., 0] + 1j * out[..., 1]

    def forward(self, values: np.ndarray) -> np.ndarray:
        uh = sfft.rfft(values, axis=0, workers=1) * self._sqrt_jac[None, :]
        return self._apply(self._vectors_t, uh)

    def backward(self, coeffs: np.ndarray) -> np.ndarray:
        uh = self._apply(self.vectors, coeffs) / self._sqrt_jac[None, :]
        return sfft.irfft(uh, n=self.n1, axis=0, workers=1)

    def integrate(self, values: np.ndarray) -> float:
        return self.grid.integrate_data(values)

    @property
    def volume(self) -> float:
        return self.grid.volume

    def norm(self, coeffs: np.ndarray) -> float:
        return math.sqrt(float(np.sum(self._norm_w * (coeffs.real**2 + coeffs.imag**2))))

    def inner(self, c1: np.ndarray, c2: np.ndarray) -> float:
        re = c1.real * c2.real + c1.imag * c2.imag
        return float(np.sum(self._norm_w * re)) * self.volume

    def symmetry_generators(self, coeffs: np.ndarray) -> list[tuple[str, np.ndarray]]:
        """Rotation about the axis: :math:`\\partial_{\\theta_1} u = i m c` (the basis
        is a Fourier series in the azimuth theta1 times eigenvectors along the profile)."""
        m = np.asarray(self.grid.wavenumbers1, dtype=float)[:, None]
        return [("rotation about the axis", 1j * m * coeffs)]


@register_basis(SurfaceOfRevolutionGrid)
def _revolution_factory(grid: Any) -> SpectralBasis:
    return RevolutionBasis(grid)


def grid_for_wavelength(
    surface: SurfaceOfRevolution, wavelength: float, *, points_per_wavelength: float = 8.0
) -> SurfaceOfRevolutionGrid:
    """Grid with at least `points_per_wavelength` points per `wavelength` on the
    longest circles (outer equator along theta1, the profile along theta2); odd sizes
    (what the time stepper needs) except even n2 on doubled profiles."""
    n1, n2 = grid_shape_for_wavelength(
        surface, wavelength, points_per_wavelength=points_per_wavelength
    )
    return SurfaceOfRevolutionGrid(surface, n1, n2)


def grid_shape_for_wavelength(
    surface: SurfaceOfRevolution, wavelength: float, *, points_per_wavelength: float = 8.0
) -> tuple[int, int]:
    """``(n1, n2)`` of :func:`grid_for_wavelength`, without building the grid."""
    check_positive("wavelength", wavelength)
    check_positive("points_per_wavelength", points_per_wavelength)
    t = np.linspace(0, 2 * np.pi, 721)
    r, _, dr, dz, _, _ = surface.profile(t)
    len1 = 2 * np.pi * float(np.max(np.abs(r)))
    len2 = float(np.trapezoid(np.hypot(dr, dz), t))
    n1 = 2 * math.ceil(points_per_wavelength * len1 / wavelength / 2) + 1
    n2 = 2 * math.ceil(points_per_wavelength * len2 / wavelength / 2)
    n2 = max(n2, 4) + (0 if surface.cover == 2 else 1)  # odd unless doubled
    n1 = max(n1, 5)
    if n1 * n2 > MAX_GRID_POINTS:
        raise ValueError(
            f"wavelength = {wavelength!r} with points_per_wavelength = "
            f"{points_per_wavelength!r} needs a {n1} x {n2} grid (allowed: at most "
            f"{MAX_GRID_POINTS:.3g} points; give a larger wavelength or fewer points)"
        )
    return n1, n2


#: Largest grid :func:`grid_for_wavelength` builds (about 0.5 GB per field array).
MAX_GRID_POINTS = 2**26


__all__ = [
    "OPERATORS",
    "RevolutionBasis",
    "RevolutionCoordinates",
    "SurfaceOfRevolutionGrid",
    "grid_for_wavelength",
    "grid_shape_for_wavelength",
]
