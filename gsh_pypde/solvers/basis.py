r"""Spectral bases: the small interface between a grid and the exponential stepper.

The stepper in :mod:`gsh_pypde.solvers.spectral` never touches a grid or a transform
directly. It needs, from a :class:`SpectralBasis`:

* ``forward(values) -> coeffs`` and ``backward(coeffs) -> values``: real field values on
  the grid (``basis.shape``) to coefficients and back. ``forward`` also *projects* onto
  the retained modes, so ``forward(backward(c)) == c`` and ``forward`` applied to a
  product is the Galerkin (orthogonal, in the quadrature inner product) projection.
* ``eigenvalues``: the Laplacian eigenvalue of every coefficient (real, <= 0, shaped like
  the coefficients), so that :math:`L \hat u = \lambda \hat u`.
* ``dealiased(dealias) -> SpectralBasis``: a basis of the same family on a finer
  quadrature grid on which products of two (``"3/2"``) or three (``"2"``) retained
  fields are exact, or ``self`` for ``"none"``; with ``pad(coeffs, fine)`` (zero-fill
  the extra modes) and ``truncate(coeffs_fine, fine)`` (drop them).
* ``integrate(values) -> float`` (quadrature on that basis' grid), ``volume`` and
  ``norm(coeffs) -> float``, the root-mean-square of the field computed from the
  coefficients (Parseval), used for error control.

Coefficient arrays only meet elementwise arithmetic (``+``, ``*`` by real arrays) in the
stepper, so complex (Fourier) and real (real spherical harmonics) coefficients both
work. A basis is found from a grid through :func:`register_basis` /
:func:`basis_for_grid`; a sphere-surface basis (real SHT, eigenvalues
:math:`-l(l+1)/R^2`) registers itself for its grid class and the stepper runs unchanged.

:class:`FourierBasis` implements this with real FFTs (``scipy.fft.rfftn``/``irfftn``,
``norm="forward"`` so coefficients are grid-independent amplitudes, one worker thread;
scipy caches the FFT plans). The Nyquist modes of even-sized axes are not retained:
they are not real sinusoid pairs and would make padding ambiguous.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.fft as sfft

if TYPE_CHECKING:
    from pde.fields import ScalarField
    from pde.grids.base import GridBase

__all__ = [
    "DEALIAS_OPTIONS",
    "SpectralBasis",
    "FourierBasis",
    "register_basis",
    "basis_for_grid",
    "parse_dealias",
    "spectral_energy",
]

#: Dealiasing options: name -> highest product order computed exactly.
#: "none": products on the simulation grid (aliasing errors of the nonlinear terms;
#: cheapest); "3/2": quadratic products exact (u^2, u Lap u, Lap(u^2)); "2": cubic
#: products exact (u^3, u Lap(u^2)) - the GSH nonlinearity is cubic, so only "2" is
#: alias-free.
DEALIAS_OPTIONS: dict[str, int] = {"none": 1, "3/2": 2, "2": 3}


def parse_dealias(dealias: Any) -> str:
    """Normalise a dealiasing option to ``"none"``, ``"3/2"`` or ``"2"``.

    Accepts None/"none"/1 (no padding), "3/2"/1.5 and "2"/"2x"/2.
    """
    aliases = {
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
    try:
        return aliases[dealias]
    except (KeyError, TypeError):
        raise ValueError(
            f"dealias = {dealias!r} is not supported (allowed: 'none', '3/2', '2')"
        ) from None


class SpectralBasis(ABC):
    """Interface a spectral basis must implement (see the module docstring)."""

    #: shape of the real field values on the grid
    shape: tuple[int, ...]
    #: Laplacian eigenvalue of each coefficient (real, <= 0, coefficient-shaped)
    eigenvalues: np.ndarray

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

    @abstractmethod
    def dealiased(self, dealias: str) -> SpectralBasis:
        """Basis on a finer quadrature grid for the dealiasing option (or self)."""

    @abstractmethod
    def pad(self, coeffs: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        """Embed coefficients of this basis into ``fine`` (zero extra modes)."""

    @abstractmethod
    def truncate(self, coeffs_fine: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        """Project coefficients of ``fine`` onto the modes of this basis."""

    def project(self, values: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        """Values on the grid of ``fine`` -> coefficients of this basis (projection).

        Default ``truncate(fine.forward(values), fine)``; a basis may do it cheaper.
        """
        return self.truncate(fine.forward(values), fine)

    def mean(self, values: np.ndarray) -> float:
        """Domain average of grid values."""
        return self.integrate(values) / self.volume

    def max_abs_bound(self, coeffs: np.ndarray) -> float:
        """Cheap upper bound of ``max |u|`` from the coefficients (default: exact)."""
        return float(np.max(np.abs(self.backward(coeffs))))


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


def basis_for_grid(grid: GridBase) -> SpectralBasis:
    """The registered spectral basis for ``grid`` (searched along the class MRO)."""
    for cls in type(grid).__mro__:
        if cls in _REGISTRY:
            return _REGISTRY[cls](grid)
    names = ", ".join(sorted(c.__name__ for c in _REGISTRY))
    raise ValueError(
        f"grid {type(grid).__name__} is not supported by the spectral solver "
        f"(allowed: {names}; use a py-pde solver on GSHPDE for other grids)"
    )


def _retained(n: int) -> tuple[int, int]:
    """Numbers of retained non-negative (p) and negative (q) wavenumbers, |m| < n/2."""
    q = (n - 1) // 2
    return q + 1, q


class FourierBasis(SpectralBasis):
    r"""Real Fourier basis of a periodic box :math:`[0, L_1) \times \dots`.

    Coefficients are those of ``scipy.fft.rfftn(u, norm="forward")`` (complex, last axis
    halved), with the Nyquist modes of even axes set to zero. Laplacian eigenvalues
    :math:`\lambda = -|{\bf k}|^2`, :math:`k_i = 2\pi m_i/L_i`.

    Args:
        shape: number of grid points per axis.
        lengths: box lengths per axis.
    """

    def __init__(self, shape: tuple[int, ...], lengths: tuple[float, ...]):
        self.shape = tuple(int(n) for n in shape)
        self.lengths = tuple(float(x) for x in lengths)
        if len(self.shape) != len(self.lengths) or min(self.shape) < 2:
            raise ValueError(f"shape = {shape!r} must have >= 2 points per axis")
        ks = []
        for i, (n, length) in enumerate(zip(self.shape, self.lengths, strict=True)):
            if i == len(self.shape) - 1:
                m = np.arange(n // 2 + 1, dtype=float)
            else:
                m = np.fft.fftfreq(n, 1.0 / n)
            ks.append(2 * np.pi * m / length)
        grids = np.meshgrid(*ks, indexing="ij")
        self.eigenvalues = -sum(k * k for k in grids)
        self.coeff_shape = self.eigenvalues.shape
        # retained-mode mask (zero for Nyquist modes of even axes)
        mask = np.ones(self.coeff_shape, dtype=bool)
        for i, n in enumerate(self.shape):
            if n % 2 == 0:
                idx = [slice(None)] * len(self.shape)
                idx[i] = n // 2
                mask[tuple(idx)] = False
        self._mask = mask
        self._has_nyquist = not mask.all()
        # Parseval multiplicity: rfft half-axis modes 1.. count twice
        mult = np.full(self.coeff_shape, 2.0)
        mult[..., 0] = 1.0
        if self.shape[-1] % 2 == 0:
            mult[..., -1] = 1.0
        self._mult = np.where(mask, mult, 0.0)
        self._pad_index: dict[tuple[int, ...], tuple[Any, Any]] = {}
        # index of -k along every axis but the last (the Hermitian-redundant plane)
        self._neg_index = np.ix_(*[(-np.arange(n)) % n for n in self.shape[:-1]])

    def __repr__(self) -> str:
        return f"FourierBasis(shape={self.shape}, lengths={self.lengths})"

    @classmethod
    def from_grid(cls, grid: Any) -> FourierBasis:
        """Basis of a py-pde CartesianGrid that is periodic along every axis."""
        periodic = list(getattr(grid, "periodic", []))
        if not periodic or not all(periodic):
            raise ValueError(
                f"the spectral solver needs a CartesianGrid periodic along every axis "
                f"(periodic=True), got periodic={periodic}; for non-periodic patches use "
                "a py-pde solver on GSHPDE with its documented boundary conditions"
            )
        lengths = tuple(hi - lo for lo, hi in grid.axes_bounds)
        return cls(grid.shape, lengths)

    # -- transforms ---------------------------------------------------------------
    def forward(self, values: np.ndarray) -> np.ndarray:
        coeffs = sfft.rfftn(values, s=self.shape, norm="forward", workers=1)
        if self._has_nyquist:
            coeffs *= self._mask
        self._hermitize(coeffs)
        return coeffs

    def _hermitize(self, coeffs: np.ndarray) -> None:
        r"""Make the plane :math:`k_{last} = 0` exactly Hermitian, in place.

        Those coefficients are stored twice over (:math:`c_{-k} = \bar c_k`); the FFT's
        round-off breaks the symmetry by ~1e-17, and the anti-Hermitian part, which
        the inverse transform ignores, then grows at the linear rate of unstable modes
        until it swamps the coefficients (measured: 1e14 after t = 2700 at
        Sigma_e = 4.6). Real fields must stay real through every transform.
        """
        if len(self.shape) == 1:
            coeffs[..., 0] = coeffs[..., 0].real
            return
        plane = coeffs[..., 0]
        mirrored = np.conj(plane[self._neg_index])
        plane += mirrored
        plane *= 0.5

    def backward(self, coeffs: np.ndarray) -> np.ndarray:
        return sfft.irfftn(coeffs, s=self.shape, norm="forward", workers=1)

    def integrate(self, values: np.ndarray) -> float:
        # the uniform (cell-centred) rule is exact for trigonometric polynomials
        return float(np.mean(values)) * self.volume

    @property
    def volume(self) -> float:
        return float(math.prod(self.lengths))

    def norm(self, coeffs: np.ndarray) -> float:
        a = np.abs(coeffs)
        return float(np.sqrt(np.sum(self._mult * a * a)))

    def max_abs_bound(self, coeffs: np.ndarray) -> float:
        # |u(x)| <= sum_k |c_k| (with the rfft multiplicity): no transform needed
        return float(np.sum(self._mult * np.abs(coeffs)))

    # -- dealiasing ---------------------------------------------------------------
    def dealiased(self, dealias: str) -> FourierBasis:
        order = DEALIAS_OPTIONS[parse_dealias(dealias)]
        if order == 1:
            return self
        shape = []
        for n in self.shape:
            kmax = (n - 1) // 2
            # products of `order` fields reach order*kmax; no alias may land on a
            # retained mode |m| <= kmax:  M - order*kmax > kmax
            shape.append(sfft.next_fast_len(max(n, (order + 1) * kmax + 1), real=True))
        return FourierBasis(tuple(shape), self.lengths)

    def _index(self, fine: FourierBasis) -> tuple[Any, Any]:
        key = fine.shape
        if key not in self._pad_index:
            if fine.lengths != self.lengths or len(fine.shape) != len(self.shape):
                raise ValueError("fine basis must describe the same box")
            src, dst = [], []
            last = len(self.shape) - 1
            for i, (n, m) in enumerate(zip(self.shape, fine.shape, strict=True)):
                p, q = _retained(n)
                if m < n:
                    raise ValueError("fine basis must not be coarser")
                if i == last:
                    src.append(np.arange(p))
                    dst.append(np.arange(p))
                else:
                    src.append(np.concatenate([np.arange(p), np.arange(n - q, n)]))
                    dst.append(np.concatenate([np.arange(p), np.arange(m - q, m)]))
            self._pad_index[key] = (np.ix_(*src), np.ix_(*dst))
        return self._pad_index[key]

    def pad(self, coeffs: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        if fine is self:
            return coeffs
        assert isinstance(fine, FourierBasis)
        src, dst = self._index(fine)
        out = np.zeros(fine.coeff_shape, dtype=coeffs.dtype)
        out[dst] = coeffs[src]
        return out

    def truncate(self, coeffs_fine: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        if fine is self:
            return coeffs_fine
        assert isinstance(fine, FourierBasis)
        src, dst = self._index(fine)
        out = np.zeros(self.coeff_shape, dtype=coeffs_fine.dtype)
        out[src] = coeffs_fine[dst]
        return out


def _cartesian_factory(grid: Any) -> SpectralBasis:
    return FourierBasis.from_grid(grid)


def _register_defaults() -> None:
    from pde.grids import CartesianGrid

    register_basis(CartesianGrid)(_cartesian_factory)


_register_defaults()


# --------------------------------------------------------------------------- energy
def make_energy_function(
    pde: Any, basis: SpectralBasis, dealias: Any = None
) -> Callable[[np.ndarray], float]:
    """Spectral free energy :math:`F_h(\\hat u)` consistent with the spectral rate.

    Every product and Laplacian is evaluated on the dealiased quadrature grid, exactly
    as in the solver's nonlinear term, so the solver's semi-discrete rate is
    :math:`-\\partial F_h/\\partial \\hat u` (the fine-grid variational derivative
    projected onto the retained modes).
    """
    from ..pde import energy_density

    fine = basis.dealiased(parse_dealias(dealias))
    coeffs = pde.coefficients
    need_u2 = coeffs["Gamma2"] != 0.0
    lam = fine.eigenvalues

    def energy(c: np.ndarray) -> float:
        cf = basis.pad(c, fine)
        u = fine.backward(cf)
        lap_u = fine.backward(lam * cf)
        lap_u2 = fine.backward(lam * fine.forward(u * u)) if need_u2 else None
        return fine.integrate(energy_density(u, lap_u, lap_u2, coeffs))

    return energy


def spectral_energy(pde: Any, state: ScalarField, *, dealias: Any = None) -> float:
    """Spectral free energy of a state (see :func:`make_energy_function`)."""
    dealias = parse_dealias(dealias)
    key = ("spectral_energy", state.grid._cache_hash(), dealias)
    cache = pde._cache
    if key not in cache:
        basis = basis_for_grid(state.grid)
        cache[key] = (basis, make_energy_function(pde, basis, dealias))
    basis, func = cache[key]
    return func(basis.forward(state.data))
