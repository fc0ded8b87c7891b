r"""Real Fourier basis of a periodic :class:`~pde.grids.CartesianGrid` (planar patches).

:class:`FourierBasis` implements :class:`~gsh_pypde.grids.bases.SpectralBasis` with real
FFTs (``scipy.fft.rfftn``/``irfftn``, ``norm="forward"`` so coefficients are
grid-independent amplitudes, one worker thread unless :meth:`FourierBasis.set_threads`
says otherwise; scipy caches the FFT plans). The Nyquist
modes of even-sized axes are not retained: they are not real sinusoid pairs and would
make padding ambiguous. Importing this module registers the basis for periodic
CartesianGrids.

:func:`fft_size` is the package's one rule for FFT-friendly sizes (used for the
dealiasing grids here and for the planar grids of the workflows).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.fft as sfft
from pde.grids import CartesianGrid

from .bases import DEALIAS_OPTIONS, ProductGrid, SpectralBasis, parse_dealias, register_basis

__all__ = ["FourierBasis", "fft_size"]


def fft_size(n: int) -> int:
    """Smallest even n' >= max(n, 4) whose prime factors are 2, 3 and 5."""
    m = max(4, int(n) + (int(n) % 2))
    while True:
        k = m
        for p in (2, 3, 5):
            while k % p == 0:
                k //= p
        if k == 1:
            return m
        m += 2


#: refinement of the search grid of :meth:`FourierBasis.extrema` per axis (4: 32 points
#: per wavelength at the default 8, so the sampled extremes are within 0.5 % and every
#: Newton iteration starts in the basin of its extremum)
UPSAMPLE = 4
#: candidate extrema refined by Newton iterations at most (the highest local maxima of
#: the search grid that may hide the global one)
MAX_CANDIDATES = 16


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
        self._fine: dict[int, FourierBasis] = {}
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

    @property
    def library(self) -> str:
        return "scipy.fft"

    # -- transforms ---------------------------------------------------------------
    def forward(self, values: np.ndarray) -> np.ndarray:
        coeffs = sfft.rfftn(values, s=self.shape, norm="forward", workers=self.threads)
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
        return sfft.irfftn(coeffs, s=self.shape, norm="forward", workers=self.threads)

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

    def extrema(self, coeffs: np.ndarray) -> tuple[float, float]:
        r"""``(min u, max u)`` of the trigonometric interpolant, to round-off.

        The field is synthesised on a grid :data:`UPSAMPLE` times finer per axis (zero
        padding; 2 in 3D); the local maxima of those samples that may hide the global
        one (within the bound :math:`	frac12|\delta|^2\sum_k|k|^2|c_k|` of the highest,
        :math:`\delta` half the diagonal of a cell) are refined by Newton iterations on
        the interpolant, its value, gradient and Hessian summed directly over the
        retained modes at the candidate (directions of zero curvature, such as along
        a stripe, are left alone). Likewise for the minima.
        """
        factor = UPSAMPLE if len(self.shape) < 3 else 2
        fine = self._upsampled(factor)
        v = fine.backward(self.pad(coeffs, fine))
        modes = _Modes(self, coeffs)
        h = np.array(fine.lengths) / np.array(fine.shape)
        u_max = _refined_max(v, modes, h, 1.0)
        u_min = -_refined_max(-v, modes, h, -1.0)
        return u_min, u_max

    def _upsampled(self, factor: int) -> FourierBasis:
        key = -int(factor)  # negative keys: the search grids (positive: dealiasing)
        if key not in self._fine:
            shape = tuple(factor * n for n in self.shape)
            self._fine[key] = FourierBasis(shape, self.lengths)
        return self._fine[key]

    def symmetry_generators(self, coeffs: np.ndarray) -> list[tuple[str, np.ndarray]]:
        """Translations of the periodic patch: :math:`\\partial_{x_i} u = i k_i c`, one per
        axis (the Nyquist mode, which the basis drops, gets k = 0)."""
        out = []
        ndim = len(self.shape)
        for i, (n, length) in enumerate(zip(self.shape, self.lengths, strict=True)):
            last = i == ndim - 1
            m = np.arange(n // 2 + 1, dtype=float) if last else np.fft.fftfreq(n, 1.0 / n)
            if n % 2 == 0:
                m[n // 2] = 0.0
            shape = [1] * ndim
            shape[i] = m.size
            k = (2 * np.pi / length) * m.reshape(shape)
            out.append((f"translation x{i + 1}", 1j * k * coeffs))
        return out

    # -- dealiasing ---------------------------------------------------------------
    def dealiased(self, dealias: str) -> FourierBasis:
        order = DEALIAS_OPTIONS[parse_dealias(dealias)]
        if order == 1:
            return self
        if order not in self._fine:
            shape = []
            for n in self.shape:
                kmax = (n - 1) // 2
                # products of `order` fields reach order*kmax; no alias may land on a
                # retained mode |m| <= kmax:  M - order*kmax > kmax
                shape.append(fft_size(max(n, (order + 1) * kmax + 1)))
            self._fine[order] = FourierBasis(tuple(shape), self.lengths)
        fine = self._fine[order]
        fine.threads = self.threads
        return fine

    def set_threads(self, threads: int) -> None:
        self.threads = int(threads)
        for fine in self._fine.values():
            fine.threads = self.threads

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

    def product_grid(self, fine: SpectralBasis) -> ProductGrid:
        return FourierProducts(self, fine)

    def blocks(self, fine: FourierBasis) -> list[tuple[tuple[slice, ...], tuple[slice, ...]]]:
        """The retained modes as rectangular blocks: ``(coarse slices, fine slices)``.

        Along every axis but the last the retained wavenumbers are ``0..p-1`` and
        ``-q..-1``, two contiguous ranges; so padding and truncation are at most
        ``2**(ndim - 1)`` slice copies (no fancy indexing).
        """
        ranges = []
        last = len(self.shape) - 1
        for i, (n, m) in enumerate(zip(self.shape, fine.shape, strict=True)):
            p, q = _retained(n)
            if i == last:
                ranges.append([(slice(0, p), slice(0, p))])
            else:
                pairs = [(slice(0, p), slice(0, p))]
                if q:
                    pairs.append((slice(n - q, n), slice(m - q, m)))
                ranges.append(pairs)
        out = [((), ())]
        for pairs in ranges:
            out = [(a + (s,), b + (t,)) for a, b in out for s, t in pairs]
        return out


class _Modes:
    """A field's coefficients (with the rfft multiplicity) for sums at arbitrary points.

    The phase factor of a mode is a product over axes, so a sum over all modes is one
    contraction per axis with the factors :math:`e^{ik_ix_i}` (a matrix product, then
    batched products): no exponential per mode and point.
    """

    def __init__(self, basis: FourierBasis, coeffs: np.ndarray):
        self.k = []
        for i, (n, length) in enumerate(zip(basis.shape, basis.lengths, strict=True)):
            last = i == len(basis.shape) - 1
            m = np.arange(n // 2 + 1, dtype=float) if last else np.fft.fftfreq(n, 1.0 / n)
            self.k.append(2 * np.pi * m / length)
        self.c = basis._mult * np.asarray(coeffs)
        a = np.abs(self.c)
        k2 = sum(np.meshgrid(*[k * k for k in self.k], indexing="ij"))
        #: sum |c_k|: the scale of the round-off of every value
        self.scale = float(np.sum(a))
        # |u''| <= curvature_bound along any unit direction
        self.curvature_bound = float(np.sum(a * k2))

    def _sum(self, factors: list[np.ndarray]) -> np.ndarray:
        """``sum_k c_k prod_i factors[i][:, k_i]`` for every point (m,)."""
        m = factors[0].shape[0]
        t = (factors[0] @ self.c.reshape(self.c.shape[0], -1)).reshape(m, *self.c.shape[1:])
        for f in factors[1:]:
            t = np.einsum("mj,mj...->m...", f, t)
        return t

    def derivatives(self, x: np.ndarray, sign: float) -> tuple:
        """``sign`` times value (m,), gradient (m, d) and Hessian (m, d, d) at points x."""
        e = [np.exp(1j * x[:, i : i + 1] * k[None]) for i, k in enumerate(self.k)]
        d = len(e)

        def times_k(*axes: int) -> list[np.ndarray]:
            out = list(e)
            for i in axes:
                out[i] = out[i] * self.k[i][None]
            return out

        value = sign * self._sum(e).real
        grad = np.stack([-sign * self._sum(times_k(i)).imag for i in range(d)], axis=1)
        hess = np.empty((len(x), d, d))
        for i in range(d):
            for j in range(i, d):
                hess[:, i, j] = hess[:, j, i] = -sign * self._sum(times_k(i, j)).real
        return value, grad, hess


def _candidates(v: np.ndarray, margin: float) -> np.ndarray:
    """Indices (m, d) of the local maxima of periodic samples within ``margin`` of the
    highest, highest first, at most :data:`MAX_CANDIDATES`."""
    idx = np.argwhere(v >= v.max() - margin)
    vals = v[tuple(idx.T)]
    keep = np.ones(len(idx), dtype=bool)
    for off in np.ndindex(*(3,) * v.ndim):
        shift = np.array(off) - 1
        if shift.any():
            nb = (idx + shift) % np.array(v.shape)
            keep &= vals >= v[tuple(nb.T)]
    idx, vals = idx[keep], vals[keep]
    order = np.argsort(-vals, kind="stable")[:MAX_CANDIDATES]
    return idx[order]


def _newton_step(grad: np.ndarray, hess: np.ndarray) -> np.ndarray:
    """Newton steps towards maxima, along the directions of negative curvature only."""
    lam, vec = np.linalg.eigh(hess)
    g = np.einsum("mji,mj->mi", vec, grad)  # gradient in the eigenbasis
    scale = np.max(np.abs(lam), axis=1, keepdims=True)
    ok = lam < -1e-10 * np.maximum(scale, 1e-300)
    coef = np.where(ok, g / np.where(ok, -lam, 1.0), 0.0)
    return np.einsum("mij,mj->mi", vec, coef)


def _refined_max(v: np.ndarray, modes: _Modes, h: np.ndarray, sign: float) -> float:
    """The maximum of ``sign * u`` from its samples ``v`` on the grid of spacing h."""
    best = float(v.max())
    if modes.c.size == 0:
        return best
    margin = 0.5 * float(np.sum((h / 2) ** 2)) * modes.curvature_bound
    x = _candidates(v, margin) * h
    value, grad, hess = modes.derivatives(x, sign)
    damp = np.ones(len(x))  # halved at every step that does not increase the value
    cell = float(np.linalg.norm(h))
    for _ in range(40):
        step = _newton_step(grad, hess)
        length = np.linalg.norm(step, axis=1)
        # trust region of one cell: the start is within half a cell of its extremum
        scale = damp * np.minimum(1.0, cell / np.maximum(length, 1e-300))
        step *= scale[:, None]
        # done when no step can gain more than the round-off of a value
        if float(np.max(np.abs(np.sum(grad * step, axis=1)))) <= 1e-15 * modes.scale:
            break
        new_value, new_grad, new_hess = modes.derivatives(x + step, sign)
        up = new_value >= value
        x = np.where(up[:, None], x + step, x)
        value = np.where(up, new_value, value)
        grad = np.where(up[:, None], new_grad, grad)
        hess = np.where(up[:, None, None], new_hess, hess)
        damp = np.where(up, 1.0, 0.5 * damp)
    return max(best, float(np.max(value)))


class FourierProducts(ProductGrid):
    """Product-grid transforms of a :class:`FourierBasis`: padding by slice copies into
    a zero buffer kept between calls, FFTs with the basis' threads, the projection
    truncating before the Hermitian symmetrisation (on the coarse plane only)."""

    def __init__(self, basis: FourierBasis, fine: FourierBasis):
        super().__init__(basis, fine)
        self._same = fine is basis
        self._blocks = basis.blocks(fine) if not self._same else []
        self._buf = np.zeros(fine.coeff_shape, dtype=np.complex128)
        # L on the fine coefficients, zero on the Nyquist modes (the fine forward's mask)
        self._lam_fine = fine.eigenvalues * fine._mask

    def _padded(self, coeffs: np.ndarray, factor: np.ndarray | None = None) -> np.ndarray:
        if self._same:
            return coeffs if factor is None else coeffs * factor
        buf = self._buf
        for src, dst in self._blocks:
            if factor is None:
                buf[dst] = coeffs[src]
            else:
                np.multiply(coeffs[src], factor[src], out=buf[dst])
        return buf

    def _irfft(self, coeffs: np.ndarray, out: np.ndarray) -> np.ndarray:
        fine = self.fine
        # scipy.fft has no output argument: the new array is returned instead of `out`
        v = sfft.irfftn(coeffs, s=fine.shape, norm="forward", workers=fine.threads)
        return v.reshape(self.shape2d)

    def values(self, coeffs: np.ndarray, out: np.ndarray) -> np.ndarray:
        return self._irfft(self._padded(coeffs), out)

    def laplacian_values(self, coeffs: np.ndarray, out: np.ndarray) -> np.ndarray:
        return self._irfft(self._padded(coeffs, self.lam), out)

    def laplacian_of(self, values: np.ndarray, out: np.ndarray) -> np.ndarray:
        fine = self.fine
        c = sfft.rfftn(values.reshape(fine.shape), norm="forward", workers=fine.threads)
        c *= self._lam_fine
        return self._irfft(c, out)

    def project(self, values: np.ndarray) -> np.ndarray:
        basis, fine = self.basis, self.fine
        c = sfft.rfftn(values.reshape(fine.shape), norm="forward", workers=fine.threads)
        if self._same:
            if basis._has_nyquist:
                c *= basis._mask
        else:
            out = np.zeros(basis.coeff_shape, dtype=np.complex128)
            for src, dst in self._blocks:
                out[src] = c[dst]
            c = out
        basis._hermitize(c)
        return c


def _cartesian_factory(grid: Any) -> SpectralBasis:
    return FourierBasis.from_grid(grid)


register_basis(CartesianGrid)(_cartesian_factory)
