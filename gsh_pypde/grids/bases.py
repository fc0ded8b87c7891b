r"""Discretisations of grids: the one interface between a grid and the GSH model and stepper.

A :class:`SpectralBasis` is a discretisation of a py-pde grid. The model
(:mod:`gsh_pypde.pde`) builds its rate and energy from a basis' primitives and the time
stepper (:mod:`gsh_pypde.solvers`) integrates in its coefficients; neither touches a
grid or a transform directly, so a new surface adds a grid and a basis, nothing else.

Every basis provides

* ``forward(values) -> coeffs`` and ``backward(coeffs) -> values``: real field values on
  the grid (``basis.shape``) to coefficients and back. ``forward`` also *projects* onto
  the retained modes, so ``forward(backward(c)) == c``, and ``forward`` applied to a
  product is the Galerkin projection in the basis' inner product.
* the Laplacian, in one of two forms:

  - ``eigenvalues``: the Laplace-Beltrami eigenvalue :math:`\lambda \le 0` of every
    coefficient, shaped like the coefficients. The GSH's linear part
    :math:`\gamma_0\Delta - \gamma_2\Delta^2 - a` is then diagonal,
    :math:`\Lambda = \gamma_0\lambda - \gamma_2\lambda^2 - a`, and exponential schemes
    integrate it exactly. (Fourier modes: :math:`-|k|^2`; spherical harmonics:
    :math:`-l(l+1)/R^2`; a surface of revolution: the eigenvalues of the discrete operator
    per azimuthal mode.)
  - ``eigenvalues is None`` and ``laplacian``: a sparse matrix acting on the values
    (a triangulated surface: :math:`-m^{-1}K` with the lumped mass m and stiffness K),
    with ``mass`` (the quadrature weights); implicit-explicit schemes solve with it.
* ``integrate(values)``, ``volume``, ``norm(coeffs)`` (root mean square over the domain,
  from the coefficients) and ``inner(c1, c2)`` (the :math:`L^2` product) for energies and
  error control;
* ``dealiased(dealias) -> SpectralBasis``: a basis on a finer quadrature grid on which
  products of two (``"3/2"``) or three (``"2"``) retained fields are exact, or ``self``
  for ``"none"``; with ``pad(coeffs, fine)``, ``truncate(coeffs_fine, fine)`` and
  ``project(values_fine, fine)``. ``supported_dealias`` lists the options a basis has.
* ``extrema(coeffs) -> (u_min, u_max)``: the extremes of the *band-limited field* the
  coefficients define, not of its samples (sampled stripes at 8 points per wavelength
  read 0.9914 of their amplitude :math:`U = \max u - \min u`). The default returns the
  extremes of the values on the grid, exact where the field is linear between the
  points (P1 elements of a triangulated surface); the Fourier and spherical-harmonic
  bases search a finer synthesis and refine by Newton iterations on the interpolant.
  Reported amplitudes go through :func:`field_extrema`.
* ``symmetry_generators(coeffs) -> [(name, coeffs of the generator)]``: the continuous
  symmetries of the surface that the basis represents exactly, as infinitesimal
  generators acting on a state (translations of a periodic patch :math:`\partial_{x_i}`,
  rotations of a sphere, the rotation about the axis of a surface of revolution). The
  steady-state solver fixes them by phase conditions. The default is none: a
  triangulated surface breaks every continuous symmetry (a mesh of a sphere pins a
  pattern weakly to its vertices), so its zero modes are only nearly zero.

The curvature enters in one of two ways, and ``calculus`` says which:

* ``calculus is None`` (planar patch, sphere): constant curvature. The model uses the
  Laplacian-only form of the GSH with the constant coefficients
  :math:`b, \Gamma_1, \Gamma_2` (the fast path; needs only the Laplacian and products).
* ``calculus`` an object (the grid) that provides the discrete calculus of the general
  form of SI Eq. 33-34 (torus, meshes): ``curvature_fields()`` (the contravariant
  curvature tensors at its quadrature points), ``point_invariants()`` (H, K, R at the
  grid points), ``gradient_terms(u) -> (U, U2, p)`` (u, u^2 and the gradient components
  at the quadrature points), ``gradient_terms_adjoint(u, dfdU, dfdU2, flux)`` (the grid
  values of the :math:`L^2` gradient of :math:`\int f(U, U_2, p)`),
  ``integrate_gradient_terms(f)``, ``laplace_beltrami(u)`` and ``integrate_data(u)``.
  With it the discrete rate is the exact gradient of the discrete energy.

Products of the constant-curvature fast path go through
``product_grid(fine) -> ProductGrid`` (:class:`ProductGrid`): the transforms between this
basis' coefficients and the values on the product grid of ``fine``, into buffers that are
reused from call to call. The default is built from the primitives above; a basis may
supply a faster one (no padding copies, degree-L transforms on the fine grid, the
gradient form of :math:`L(u^2)`). ``set_threads(n)`` sets the threads of its transforms.

A basis is found from a grid through :func:`register_basis` / :func:`basis_for_grid`;
grid modules register their bases when they are imported.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from collections import OrderedDict
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

if TYPE_CHECKING:
    from pde.grids.base import GridBase

__all__ = [
    "DEALIAS_OPTIONS",
    "ProductGrid",
    "SpectralBasis",
    "basis_for_grid",
    "field_extrema",
    "parse_dealias",
    "register_basis",
    "registered_bases",
]

#: Dealiasing options: name -> highest product order computed exactly.
#: "none": products on the simulation grid (aliasing errors of the nonlinear terms;
#: cheapest); "3/2": quadratic products exact (u^2, u Lap u, Lap(u^2)); "2": cubic
#: products exact (u^3, u Lap(u^2)) - the GSH nonlinearity is cubic, so only "2" is
#: alias-free.
DEALIAS_OPTIONS: dict[str, int] = {"none": 1, "3/2": 2, "2": 3}

_DEALIAS_ALIASES: dict[Any, str] = {
    None: "none",
    "none": "none",
    1: "none",
    "1": "none",
    "3/2": "3/2",
    1.5: "3/2",
    "1.5": "3/2",
    2: "2",
    "2": "2",
    "2x": "2",
}


def parse_dealias(dealias: Any) -> str:
    """Normalise a dealiasing option to ``"none"``, ``"3/2"`` or ``"2"``.

    Accepts None/"none"/1 (no padding), "3/2"/1.5 and "2"/"2x"/2.
    """
    try:
        return _DEALIAS_ALIASES[dealias]
    except (KeyError, TypeError):
        raise ValueError(
            f"dealias = {dealias!r} is not supported (allowed: 'none', '3/2', '2')"
        ) from None


class SpectralBasis(ABC):
    """Interface a discretisation of a grid implements (see the module docstring)."""

    #: shape of the real field values on the grid
    shape: tuple[int, ...]
    #: Laplacian eigenvalue of each coefficient (real, <= 0, coefficient-shaped), or None
    #: for a basis whose Laplacian is the sparse matrix ``laplacian``
    eigenvalues: np.ndarray | None = None
    #: sparse Laplacian acting on the values (bases without eigenvalues) and the
    #: quadrature weights it is symmetric in
    laplacian: Any = None
    mass: np.ndarray | None = None
    #: the calculus of the general (varying-curvature) form, or None for the
    #: constant-curvature fast path (module docstring)
    calculus: Any = None
    #: dealiasing options this basis implements
    supported_dealias: ClassVar[tuple[str, ...]] = ("none", "3/2", "2")

    @abstractmethod
    def forward(self, values: np.ndarray) -> np.ndarray:
        """Grid values -> retained coefficients (analysis + projection)."""

    @abstractmethod
    def backward(self, coeffs: np.ndarray) -> np.ndarray:
        """Coefficients -> real grid values (synthesis)."""

    @abstractmethod
    def integrate(self, values: np.ndarray) -> float:
        """Quadrature of grid values over the domain."""

    @property
    @abstractmethod
    def volume(self) -> float:
        """Measure (area) of the domain."""

    @abstractmethod
    def norm(self, coeffs: np.ndarray) -> float:
        """Root-mean-square over the domain of the field with these coefficients."""

    def dealiased(self, dealias: str) -> SpectralBasis:
        """Basis on a finer quadrature grid for the dealiasing option (or self).

        The default supports ``"none"`` only and names the supported options otherwise.
        """
        name = self.check_dealias(dealias)
        if name != "none":  # pragma: no cover - bases listing more options override this
            raise NotImplementedError(f"{type(self).__name__} has no {name!r} grid")
        return self

    def check_dealias(self, dealias: Any) -> str:
        """The normalised option, or ValueError if this basis does not implement it."""
        name = parse_dealias(dealias)
        if name not in self.supported_dealias:
            raise ValueError(
                f"dealias = {dealias!r} is not supported on {type(self).__name__} "
                f"(allowed: {', '.join(repr(d) for d in self.supported_dealias)})"
            )
        return name

    def best_dealias(self) -> str:
        """The most accurate dealiasing option this basis implements."""
        return max(self.supported_dealias, key=DEALIAS_OPTIONS.__getitem__)

    def pad(self, coeffs: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        """Embed coefficients of this basis into ``fine`` (zero extra modes)."""
        if fine is not self:  # pragma: no cover - bases with finer grids override this
            raise NotImplementedError
        return coeffs

    def truncate(self, coeffs_fine: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        """Project coefficients of ``fine`` onto the modes of this basis."""
        if fine is not self:  # pragma: no cover - bases with finer grids override this
            raise NotImplementedError
        return coeffs_fine

    def project(self, values: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        """Values on the grid of ``fine`` -> coefficients of this basis (projection).

        Default ``truncate(fine.forward(values), fine)``; a basis may do it cheaper.
        """
        return self.truncate(fine.forward(values), fine)

    def inner(self, c1: np.ndarray, c2: np.ndarray) -> float:
        """:math:`L^2` product of the fields with these coefficients (polarisation of
        :meth:`norm`; a basis may do it directly)."""
        return 0.25 * self.volume * (self.norm(c1 + c2) ** 2 - self.norm(c1 - c2) ** 2)

    def symmetry_generators(self, coeffs: np.ndarray) -> list[tuple[str, np.ndarray]]:
        """Generators of the surface's continuous symmetries at the state ``coeffs``,
        each ``(name, coefficients of L u)`` (module docstring); none by default."""
        return []

    def mean(self, values: np.ndarray) -> float:
        """Domain average of grid values."""
        return self.integrate(values) / self.volume

    def extrema(self, coeffs: np.ndarray) -> tuple[float, float]:
        """``(min u, max u)`` of the field with these coefficients (module docstring).

        Default: of its values on the grid (``backward``), the exact extremes of a field
        that is linear between the grid points; bases with a smooth interpolant refine.
        """
        u = self.backward(coeffs)
        return float(np.min(u)), float(np.max(u))

    def max_abs_bound(self, coeffs: np.ndarray) -> float:
        """Cheap upper bound of ``max |u|`` from the coefficients (default: exact).

        NaN or inf when a coefficient is not finite (the blow-up guard relies on it)."""
        return float(np.max(np.abs(self.backward(coeffs))))

    #: threads of the transforms (:meth:`set_threads`)
    threads: int = 1

    @property
    def library(self) -> str:
        """Name of the library doing this basis' transforms (for run summaries)."""
        return "numpy"

    def set_threads(self, threads: int) -> None:
        """Threads used by this basis' transforms (and those of its fine grids)."""
        self.threads = int(threads)

    def product_grid(self, fine: SpectralBasis) -> ProductGrid:
        """Transforms between these coefficients and the product grid of ``fine``."""
        return ProductGrid(self, fine)


class ProductGrid:
    r"""Transforms between a basis' coefficients and the values on a product grid.

    The operations the constant-curvature nonlinearity needs, writing into the
    buffers they are given (or returning a new array where a library cannot write into
    one: use the returned array). Values are handled as 2D arrays (``shape2d``: rows and
    points per row) with quadrature weights per row (``row_weights``), the layout of
    the kernels of :mod:`gsh_pypde._pointwise`. This default goes through
    ``pad``/``backward``/``forward``/``project`` of the bases.

    Attributes:
        gradient_exact: whether :meth:`gradient` is available and
            :math:`L(u^2) = 2|\nabla u|^2 + 2uLu` holds exactly on this grid for every
            retained u (then the gradient form costs fewer transforms).
        gradient_scale: factor of :math:`|g|^2` for the components :meth:`gradient`
            returns (1/R^2 on a sphere of radius R).
    """

    gradient_exact = False
    gradient_scale = 1.0

    def __init__(self, basis: SpectralBasis, fine: SpectralBasis):
        self.basis, self.fine = basis, fine
        shape = tuple(fine.shape)
        self.shape = shape
        self.shape2d = (shape[0], int(np.prod(shape[1:]))) if len(shape) > 1 else (1, shape[0])
        # weight of each point of a row: the uniform rule (bases with other quadratures
        # override this)
        self.row_weights = np.full(self.shape2d[0], fine.volume / float(np.prod(shape)))
        self.lam = basis.eigenvalues

    def empty(self) -> np.ndarray:
        """A 2D value buffer of the product grid."""
        return np.empty(self.shape2d)

    def _into(self, values: np.ndarray, out: np.ndarray) -> np.ndarray:
        out[...] = np.reshape(values, self.shape2d)
        return out

    def values(self, coeffs: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Values of the field with these (coarse) coefficients."""
        return self._into(self.fine.backward(self.basis.pad(coeffs, self.fine)), out)

    def laplacian_values(self, coeffs: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Values of its Laplacian."""
        return self.values(self.lam * coeffs, out)

    def laplacian_of(self, values: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Values of :math:`L` applied to the fine-basis expansion of grid values."""
        fine = self.fine
        c = fine.forward(np.reshape(values, self.shape))
        return self._into(fine.backward(fine.eigenvalues * c), out)

    def gradient(self, coeffs: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Components of the gradient, ``out`` of shape ``(2, *shape2d)``."""
        raise NotImplementedError(f"{type(self).__name__} has no gradient")

    def project(self, values: np.ndarray) -> np.ndarray:
        """Coarse coefficients of the projection of grid values (a new array)."""
        return self.basis.project(np.reshape(values, self.shape), self.fine)


_REGISTRY: dict[type, Callable[[Any], SpectralBasis]] = {}


def register_basis(grid_class: type) -> Callable:
    """Decorator registering ``factory(grid) -> SpectralBasis`` for a grid class.

    The factory raises ValueError for grids of that class it cannot handle (e.g. a
    non-periodic CartesianGrid).
    """

    def decorator(factory: Callable[[Any], SpectralBasis]) -> Callable:
        _REGISTRY[grid_class] = factory
        return factory

    return decorator


def registered_bases() -> dict[type, Callable[[Any], SpectralBasis]]:
    """Grid classes with a registered basis, and their factories."""
    return dict(_REGISTRY)


#: bases built recently, keyed by grid class and state (building one can take a second:
#: the surface-of-revolution basis diagonalises one matrix per azimuthal mode)
_CACHE: OrderedDict[tuple[str, str], SpectralBasis] = OrderedDict()
_CACHE_SIZE = 8


def basis_for_grid(grid: GridBase) -> SpectralBasis:
    """The registered spectral basis for ``grid`` (searched along the class MRO).

    Bases are cached by the grid's class and :attr:`~pde.grids.base.GridBase.state`, so
    equal grids share one basis (and its transforms and fine grids).
    """
    key = (type(grid).__qualname__, json.dumps(grid.state, sort_keys=True, default=str))
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    for cls in type(grid).__mro__:
        if cls in _REGISTRY:
            basis = _REGISTRY[cls](grid)
            _CACHE[key] = basis
            if len(_CACHE) > _CACHE_SIZE:
                _CACHE.popitem(last=False)
            return basis
    names = ", ".join(sorted(c.__name__ for c in _REGISTRY))
    raise ValueError(
        f"grid {type(grid).__name__} has no spectral discretisation (allowed: {names}; "
        "use a py-pde solver on GSHPDE for other grids)"
    )


def field_extrema(field: Any, grid: GridBase | None = None) -> tuple[float, float]:
    """``(u_min, u_max)`` of a py-pde ScalarField (or of values on ``grid``) as the
    grid's basis interpolates it.

    The extremes of the band-limited field of the grid's spectral basis
    (:meth:`SpectralBasis.extrema` of ``basis.forward(field.data)``), so the amplitude
    :math:`U = u_{max} - u_{min}` does not depend on where the samples fall; the sample
    extremes for grids without a registered basis and for non-finite values. Every
    reported U, u_min and u_max of the package goes through this function.
    """
    data = np.asarray(getattr(field, "data", field), dtype=float)
    grid = field.grid if grid is None else grid
    registered = any(isinstance(grid, cls) for cls in _REGISTRY)
    if not registered or not np.all(np.isfinite(data)):
        return float(np.min(data)), float(np.max(data))
    try:
        basis = basis_for_grid(grid)
    except ValueError:  # e.g. a CartesianGrid that is not periodic
        basis = None
    if basis is None or type(basis).extrema is SpectralBasis.extrema:
        # the sample extremes, of the values themselves (no round trip)
        return float(np.min(data)), float(np.max(data))
    return basis.extrema(basis.forward(data))
