r"""Spherical-harmonic :class:`~gsh_pypde.grids.bases.SpectralBasis` of the sphere-surface grid.

Adapter between :class:`gsh_pypde.grids.sht.SHT` (real fields, complex coefficients
:math:`a_{lm}` for :math:`0 \le m \le l \le L`, orthonormal :math:`Y_{lm}`) and the
stepper's basis interface, registered for
:class:`~gsh_pypde.grids.sphere.SphereSurfaceGrid`: Laplacian eigenvalues
:math:`-l(l+1)/R^2`, quadrature :math:`R^2 \sum_j w_j f_j`, Parseval
:math:`\langle u^2 \rangle = \sum_{lm} \mu_m |a_{lm}|^2 / 4\pi` with :math:`\mu_0 = 1`,
:math:`\mu_{m>0} = 2`.

The state lives on the py-pde grid (uniform cell-centred colatitudes, Fejer's first
rule, :math:`n_\theta = L + 2`). Products are evaluated on Gauss-Legendre grids, where
the classic dealiasing rules hold (on the uniform grid a quadratic product would need
three times as many rings as :math:`L`):

``"none"``
    products on the state grid itself: aliased, cheapest;
``"3/2"``
    :math:`2n_\theta - 1 \ge 3L`, :math:`n_\phi \ge 3L + 1`, coefficients to L: every
    quadratic term (:math:`b u^2`, the :math:`\Gamma_1` terms) is projected exactly onto
    :math:`l \le L`; :math:`u^2` is projected onto :math:`l \le L` before its Laplacian
    is taken (the energy uses the same projection, so the scheme stays a gradient flow);
``"2"``
    :math:`n_\theta = 2L + 2` (even: one ring more than the rule needs, faster with
    SHTns), :math:`n_\phi \ge 4L + 1`, coefficients to 2L: :math:`u^2`
    is expanded completely before :math:`\Delta(u^2)` and every cubic term is projected
    exactly onto :math:`l \le L`. Syntheses of padded coefficients (zero above L) and
    the final projection onto :math:`l \le L` use degree-L transforms on the same grid
    (same values, about half the cost).

The fine grids pick the fastest installed library (shtns when importable, else
ducc0): they are Gauss-Legendre grids, which shtns supports, unlike the state grid.

Products (:class:`SphereProducts`, the basis' :meth:`~SphereBasis.product_grid`) use
degree-L transforms on the fine grid wherever the coefficients vanish above L (no
padding copies) and, on the ``"2"`` grid, the gradient form
:math:`L(u^2) = 2|\nabla u|^2 + 2 u L u` with one spin-1 synthesis instead of the
degree-2L analysis and synthesis of :math:`u^2`: the same values (every factor is a
band-limited polynomial evaluated exactly and the quadrature of the cubic terms is
exact there), at about two thirds of the cost.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from .bases import DEALIAS_OPTIONS, ProductGrid, SpectralBasis, parse_dealias, register_basis
from .sht import _resize_index, make_dealiasing_sht, make_sht, resize_coefficients
from .sphere import SphereSurfaceGrid

__all__ = ["SphereBasis"]

#: refinement of the search grid of :meth:`SphereBasis.extrema` (rings and points per
#: ring, against the state grid)
UPSAMPLE = 4
#: ... and above this degree (the search grid would hold 16 times the state grid's
#: points: 95 million at lmax 1725, 0.76 GB per array; the margin of the candidates grows
#: as the grid coarsens, so the refinement still starts at every maximum that may be
#: the global one)
UPSAMPLE_LARGE = 2
#: the degree from which :data:`UPSAMPLE_LARGE` is used
LARGE_LMAX = 512
#: From this degree on, ``"auto"`` dealiasing (:meth:`SphereBasis.best_dealias`) is
#: ``"3/2"``: measured (``benchmarks/large_sphere.py --accuracy``, the R/h 40 sphere of
#: the accuracy benchmark to t = 1000 against its converged reference) it leaves the
#: energy error at 4.7e-4 (6.1e-4 with ``"2"``) and the amplitude error at 1.1e-3
#: (3.1e-4), in as many steps, on a product grid of (3/2)^2 fewer points whose one
#: transform of degree L replaces two (the degree-2L one of ``"2"`` costs 30 s to set up
#: and 1.7 GB at lmax 1725): a step of R/h 1000 costs 2.4x less
LARGE_DEALIAS_LMAX = 512
#: candidate extrema refined at most
MAX_CANDIDATES = 16
#: accuracy asked of ducc0's evaluation at arbitrary points (its floor is 2e-13)
POINT_EPSILON = 1e-13


# One pass over the coefficients each (the numpy forms made four temporaries and a
# bincount: 10-20 us per call at lmax 63, a tenth of a step's non-transform time there).
@numba.njit(cache=True, nogil=True)
def _power_sum(c, mult):  # pragma: no cover - compiled
    total = 0.0
    for i in range(c.size):
        total += mult[i] * (c[i].real * c[i].real + c[i].imag * c[i].imag)
    return total


@numba.njit(cache=True, nogil=True)
def _degree_bound(c, ell, mult, ymax):  # pragma: no cover - compiled
    power = np.zeros(ymax.size)
    for i in range(c.size):
        power[ell[i]] += mult[i] * (c[i].real * c[i].real + c[i].imag * c[i].imag)
    total = 0.0
    for l in range(power.size):
        total += ymax[l] * math.sqrt(power[l])
    return total


class SphereBasis(SpectralBasis):
    """Real spherical-harmonic basis of a sphere of radius ``radius``.

    Args:
        sht: the transform (:class:`gsh_pypde.grids.sht.SHT`).
        radius: sphere radius R (film thicknesses).
        low: optional transform of lower degree on the same grid, used to synthesise
            coefficients that vanish above ``low.lmax`` and to project onto
            ``l <= low.lmax`` (see the module docstring).
    """

    @classmethod
    def from_grid(cls, grid: Any) -> SphereBasis:
        """Basis of a :class:`~gsh_pypde.grids.sphere.SphereSurfaceGrid`."""
        return cls(grid.sht, grid.radius)

    def __init__(self, sht: Any, radius: float, *, low: Any = None):
        self.sht = sht
        self.radius = float(radius)
        self.lmax = int(sht.lmax)
        self.shape = tuple(sht.shape)
        self.eigenvalues = np.asarray(sht.laplacian_eigenvalues(self.radius), dtype=float)
        self._mult = np.where(np.asarray(sht.m) == 0, 1.0, 2.0)
        # bound of max|u| without a synthesis: by Cauchy-Schwarz and Unsoeld's theorem
        # (sum_m |Y_lm|^2 = (2l + 1) / 4 pi) |sum_m a_lm Y_lm| <= sqrt(E_l (2l + 1) / 4 pi)
        # with the degree's power E_l = sum_m mu_m |a_lm|^2 (tighter than sum |a_lm| |Y_lm|)
        self._ell = np.ascontiguousarray(sht.ell, dtype=np.int64)
        self._ymax = np.sqrt((2.0 * np.arange(self.lmax + 1) + 1.0) / (4.0 * np.pi))
        self._w = np.asarray(sht.weights)[:, None] * self.radius**2
        self._fine: dict[str, SphereBasis] = {}
        self._extrema_cache: tuple[np.ndarray, tuple[float, float]] | None = None
        self._low = low
        if low is not None:
            if not sht.same_grid(low) or low.lmax >= sht.lmax:
                raise ValueError("low must be a lower-degree transform on the same grid")
            self._high = np.flatnonzero(np.asarray(sht.ell) > low.lmax)
            self._to_low = _resize_index(sht.lmax, low.lmax)

    def __repr__(self) -> str:
        s = self.sht
        return (
            f"SphereBasis(lmax={s.lmax}, grid={s.geometry} {s.nlat}x{s.nphi}, "
            f"backend={s.backend}, radius={self.radius:g})"
        )

    @property
    def library(self) -> str:
        return str(self.sht.backend)

    # -- transforms ---------------------------------------------------------------
    def forward(self, values: np.ndarray) -> np.ndarray:
        return self.sht.analysis(np.ascontiguousarray(values, dtype=float))

    def backward(self, coeffs: np.ndarray) -> np.ndarray:
        low = self._low
        if low is not None and not np.any(coeffs[self._high]):
            return low.synthesis(np.ascontiguousarray(coeffs[self._to_low]))
        return self.sht.synthesis(np.ascontiguousarray(coeffs))

    def integrate(self, values: np.ndarray) -> float:
        return float(np.sum(self._w * values))

    @property
    def volume(self) -> float:
        return 4.0 * math.pi * self.radius**2

    def _coefficients(self, coeffs: np.ndarray) -> np.ndarray:
        """``coeffs`` as the kernels read them (they index by position: checked size)."""
        c = np.ascontiguousarray(coeffs, dtype=np.complex128)
        if c.shape != self._mult.shape:
            raise ValueError(
                f"coefficients must have shape {self._mult.shape} (lmax {self.lmax}), "
                f"got {np.shape(coeffs)}"
            )
        return c

    def norm(self, coeffs: np.ndarray) -> float:
        return math.sqrt(_power_sum(self._coefficients(coeffs), self._mult) / (4.0 * math.pi))

    def max_abs_bound(self, coeffs: np.ndarray) -> float:
        c = self._coefficients(coeffs)
        return float(_degree_bound(c, self._ell, self._mult, self._ymax))

    def extrema(self, coeffs: np.ndarray) -> tuple[float, float]:
        r"""``(min u, max u)`` of the band-limited field, to about 1e-13 of its range.

        The field is synthesised on a Gauss-Legendre grid :data:`UPSAMPLE` times finer
        in both angles; the local maxima of those samples that may hide the global one
        (within :math:`\tfrac12\delta^2\sum_l l(l+1)\max|u_l|` of the highest,
        :math:`\delta` half a cell's diagonal, :math:`u_l` the degree-l part) are
        refined by Newton iterations in gnomonic coordinates about each, with the
        gradient and Hessian from central differences of the field evaluated at
        arbitrary points (``ducc0.sht.synthesis_general``, accuracy
        :data:`POINT_EPSILON`), the differencing step shrinking with the Newton
        step. Measured: the extremes of :math:`Y_{l0}` (poles) and :math:`Y_{ll}`
        (equator) to 5e-14 relative up to lmax 127; 5-20 ms at lmax 31-127.
        """
        c = self._coefficients(coeffs)
        cached = self._extrema_cache
        if cached is not None and np.array_equal(cached[0], c):
            return cached[1]  # the run's end asks for the same field's extremes 2-3 times
        fine = self._search_basis()
        v = fine.backward(c)
        st = fine.sht
        ell = np.arange(self.lmax + 1.0)
        bound = self._degree_norms(c) @ (ell * (ell + 1.0))
        dtheta = float(np.max(np.diff(st.theta))) if st.nlat > 1 else np.pi
        delta = 0.5 * math.hypot(dtheta, 2 * np.pi / st.nphi)
        margin = 0.5 * delta**2 * float(bound)
        # the maxima of u and of -u refined together (one point evaluation per step)
        idx = [_sphere_candidates(v, margin, sign) for sign in (1.0, -1.0)]
        signs = np.repeat([1.0, -1.0], [len(i) for i in idx])
        idx = np.concatenate(idx)
        n = _unit_vectors(st.theta[idx[:, 0]], st.phi[idx[:, 1]])
        best = _refine_on_sphere(c, self.lmax, n, signs, delta, self.max_abs_bound(c))
        u_max = max(float(np.max(v)), float(np.max(best[signs > 0])))
        u_min = min(float(np.min(v)), -float(np.max(best[signs < 0])))
        self._extrema_cache = (c.copy(), (u_min, u_max))
        return u_min, u_max

    def _search_basis(self) -> SphereBasis:
        if "extrema" not in self._fine:
            up = UPSAMPLE if self.lmax < LARGE_LMAX else UPSAMPLE_LARGE
            nlat, nphi = up * self.shape[0], up * self.shape[1]
            sht = make_sht(self.lmax, nlat=nlat, nphi=nphi, geometry="GL", nthreads=1)
            self._fine["extrema"] = SphereBasis(sht, self.radius)
        return self._fine["extrema"]

    def _degree_norms(self, c: np.ndarray) -> np.ndarray:
        """Bounds of max|u_l| per degree (Unsoeld, as in :meth:`max_abs_bound`)."""
        power = np.bincount(self._ell, weights=self._mult * np.abs(c) ** 2, minlength=self.lmax + 1)
        return self._ymax * np.sqrt(power)

    def symmetry_generators(self, coeffs: np.ndarray) -> list[tuple[str, np.ndarray]]:
        r"""Rotations of the sphere: :math:`\partial_\phi u = i m a_{lm}` about z and
        :math:`\tfrac{i}{2}(L_+ + L_-)u`, :math:`\tfrac12(L_+ - L_-)u` about x and y, with
        :math:`L_\pm Y_{lm} = \sqrt{(l \mp m)(l \pm m + 1)}\,Y_{l,m\pm1}` (Condon-Shortley;
        :math:`a_{l,-1} = -\bar a_{l1}` for a real field)."""
        ell = np.asarray(self.sht.ell)
        m = np.asarray(self.sht.m)
        a = np.asarray(coeffs)
        L = self.lmax

        def idx(l_: np.ndarray, m_: np.ndarray) -> np.ndarray:
            return m_ * (2 * L + 1 - m_) // 2 + l_

        up = np.zeros_like(a)  # L_+ u
        down = np.zeros_like(a)  # L_- u
        s1 = m >= 1
        up[s1] = np.sqrt((ell[s1] - m[s1] + 1.0) * (ell[s1] + m[s1])) * a[idx(ell[s1], m[s1] - 1)]
        s0 = (m == 0) & (ell >= 1)  # a_{l,-1} = -conj(a_{l,1})
        up[s0] = -np.sqrt(ell[s0] * (ell[s0] + 1.0)) * np.conj(a[idx(ell[s0], np.ones_like(m[s0]))])
        sd = m + 1 <= ell
        down[sd] = np.sqrt((ell[sd] + m[sd] + 1.0) * (ell[sd] - m[sd])) * a[idx(ell[sd], m[sd] + 1)]
        return [
            ("rotation x", 0.5j * (up + down)),
            ("rotation y", 0.5 * (up - down)),
            ("rotation z", 1j * m * a),
        ]

    # -- dealiasing ---------------------------------------------------------------
    def best_dealias(self) -> str:
        """``"2"`` (alias-free), or ``"3/2"`` from degree :data:`LARGE_DEALIAS_LMAX` on."""
        return "3/2" if self.lmax >= LARGE_DEALIAS_LMAX else super().best_dealias()

    def dealiased(self, dealias: str) -> SpectralBasis:
        name = parse_dealias(dealias)
        order = DEALIAS_OPTIONS[name]
        if order == 1:
            return self
        if name not in self._fine:
            L = self.lmax
            if order == 2:
                fine = SphereBasis(make_dealiasing_sht(L, 2, nthreads=1), self.radius)
            else:
                grid = make_dealiasing_sht(L, 3, nthreads=1)
                kw = {"nlat": grid.nlat, "nphi": grid.nphi, "geometry": "GL", "nthreads": 1}
                fine = SphereBasis(make_sht(2 * L, **kw), self.radius, low=make_sht(L, **kw))
            self._fine[name] = fine
            if self.threads != 1:
                self.set_threads(self.threads)
        return self._fine[name]

    def set_threads(self, threads: int) -> None:
        self.threads = int(threads)
        for sht in (self.sht, self._low, *(f.sht for f in self._fine.values())):
            if sht is not None:
                sht.set_threads(self.threads)
        for f in self._fine.values():
            if f._low is not None:
                f._low.set_threads(self.threads)
            f.threads = self.threads

    def product_grid(self, fine: SpectralBasis) -> ProductGrid:
        return SphereProducts(self, fine)

    def pad(self, coeffs: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        if fine is self or fine.lmax == self.lmax:  # type: ignore[attr-defined]
            return coeffs
        return resize_coefficients(coeffs, self.lmax, fine.lmax)  # type: ignore[attr-defined]

    def truncate(self, coeffs_fine: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        if fine is self or fine.lmax == self.lmax:  # type: ignore[attr-defined]
            return coeffs_fine
        return resize_coefficients(coeffs_fine, fine.lmax, self.lmax)  # type: ignore[attr-defined]

    def project(self, values: np.ndarray, fine: SpectralBasis) -> np.ndarray:
        low = getattr(fine, "_low", None)
        if low is not None and low.lmax == self.lmax:
            # the degree-L analysis on the fine grid is the same projection, cheaper
            return low.analysis(np.ascontiguousarray(values, dtype=float))
        return self.truncate(fine.forward(values), fine)


@numba.njit(cache=True, nogil=True)
def _local_maxima(v, sign, threshold):  # pragma: no cover - compiled
    """Indices (ring, point) of the samples of ``sign * v`` at or above ``threshold`` that
    are >= their 8 neighbours (periodic in phi, none beyond the first and last ring)."""
    nlat, nphi = v.shape
    out = np.empty((64, 2), dtype=np.int64)
    n = 0
    for i in range(nlat):
        for j in range(nphi):
            x = sign * v[i, j]
            if x < threshold:
                continue
            peak = True
            for di in range(-1, 2):
                ii = i + di
                if ii < 0 or ii >= nlat:
                    continue
                for dj in range(-1, 2):
                    if (di != 0 or dj != 0) and sign * v[ii, (j + dj) % nphi] > x:
                        peak = False
                        break
                if not peak:
                    break
            if peak:
                if n == out.shape[0]:
                    grown = np.empty((2 * n, 2), dtype=np.int64)
                    grown[:n] = out
                    out = grown
                out[n, 0], out[n, 1] = i, j
                n += 1
    return out[:n]


def _sphere_candidates(v: np.ndarray, margin: float, sign: float = 1.0) -> np.ndarray:
    """Indices (ring, point) of the local maxima of ``sign * v``, samples on a
    (theta, phi) grid, within ``margin`` of the highest, highest first (periodic in phi;
    at most :data:`MAX_CANDIDATES`). One compiled pass over the samples: the threshold
    may admit most of them (a field of noise; 95 million samples at lmax 1725)."""
    top = float(np.max(v)) if sign > 0 else -float(np.min(v))
    idx = _local_maxima(v, float(sign), top - margin)
    vals = sign * v[idx[:, 0], idx[:, 1]]
    return idx[np.argsort(-vals, kind="stable")[:MAX_CANDIDATES]]


def _unit_vectors(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)


def _tangent_frames(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal tangent vectors at the unit vectors n (m, 3), smooth at the poles."""
    axis = np.where(np.abs(n[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(n, axis)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(n, e1)


#: offsets of the difference stencil (centre first)
_STENCIL = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]])


def _stencil_values(c, lmax, n, e1, e2, h):
    """Field values (m, 9) at the gnomonic offsets ``h * _STENCIL`` about n."""
    off = h[:, None, None] * _STENCIL[None].astype(float)
    p = n[:, None] + off[..., :1] * e1[:, None] + off[..., 1:] * e2[:, None]
    return _point_values(c, lmax, p.reshape(-1, 3)).reshape(len(n), len(_STENCIL))


def _point_values(c, lmax: int, p: np.ndarray) -> np.ndarray:
    """Field values at the points p (k, 3) (normalised onto the unit sphere)."""
    import ducc0

    p = p / np.linalg.norm(p, axis=1, keepdims=True)
    theta = np.arccos(np.clip(p[:, 2], -1.0, 1.0))
    phi = np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * np.pi)
    loc = np.ascontiguousarray(np.stack([theta, phi], axis=1))
    alm = np.ascontiguousarray(c[None])
    return ducc0.sht.synthesis_general(alm=alm, spin=0, lmax=lmax, loc=loc, epsilon=POINT_EPSILON)[
        0
    ]


def _stencil_derivatives(f: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gradient (m, 2) and Hessian (m, 2, 2) from the stencil values (m, 9), step h."""
    g = np.stack([f[:, 1] - f[:, 2], f[:, 3] - f[:, 4]], axis=1) / (2 * h[:, None])
    hxx = (f[:, 1] - 2 * f[:, 0] + f[:, 2]) / h**2
    hyy = (f[:, 3] - 2 * f[:, 0] + f[:, 4]) / h**2
    hxy = (f[:, 5] - f[:, 6] - f[:, 7] + f[:, 8]) / (4 * h**2)
    return g, np.stack([np.stack([hxx, hxy], 1), np.stack([hxy, hyy], 1)], 1)


def _refine_on_sphere(c, lmax, n, sign, delta: float, scale: float) -> np.ndarray:
    """Highest values of ``sign * u`` reached by damped Newton iterations from the unit
    vectors n (m, 3); ``scale`` bounds |u| (for the round-off of the values)."""
    h = np.full(len(n), 0.25 * delta)  # differencing step
    e1, e2 = _tangent_frames(n)
    f = sign[:, None] * _stencil_values(c, lmax, n, e1, e2, h)
    damp = np.ones(len(n))
    for _ in range(16):
        g, hess = _stencil_derivatives(f, h)
        step = _max_step(g, hess)
        length = np.linalg.norm(step, axis=1)
        factor = damp * np.minimum(1.0, delta / np.maximum(length, 1e-300))
        step *= factor[:, None]
        # done when no step can gain more than the round-off of a value
        if float(np.max(np.abs(np.sum(g * step, axis=1)))) <= 1e-15 * scale:
            break
        trial = n + step[:, :1] * e1 + step[:, 1:] * e2
        trial /= np.linalg.norm(trial, axis=1, keepdims=True)
        h_trial = np.clip(2 * length * factor, 1e-3 * delta, 0.25 * delta)
        t1, t2 = _tangent_frames(trial)
        f_trial = sign[:, None] * _stencil_values(c, lmax, trial, t1, t2, h_trial)
        up = f_trial[:, 0] >= f[:, 0]
        n, e1, e2 = (np.where(up[:, None], a, b) for a, b in ((trial, n), (t1, e1), (t2, e2)))
        f = np.where(up[:, None], f_trial, f)
        h = np.where(up, h_trial, h)
        damp = np.where(up, 1.0, 0.5 * damp)
    return f[:, 0]


def _max_step(grad: np.ndarray, hess: np.ndarray) -> np.ndarray:
    """Newton steps towards maxima along the directions of negative curvature only."""
    lam, vec = np.linalg.eigh(hess)
    g = np.einsum("mji,mj->mi", vec, grad)
    scale = np.max(np.abs(lam), axis=1, keepdims=True)
    ok = lam < -1e-8 * np.maximum(scale, 1e-300)
    coef = np.where(ok, g / np.where(ok, -lam, 1.0), 0.0)
    return np.einsum("mij,mj->mi", vec, coef)


class SphereProducts(ProductGrid):
    """Product-grid transforms of a :class:`SphereBasis` (module docstring).

    ``syn`` is the degree-L transform on the fine grid (the fine basis' own when its
    degree is L, its ``low`` one otherwise); ``full`` the fine basis' transform, used
    for the expansion of :math:`u^2` in the Laplacian form.
    """

    def __init__(self, basis: SphereBasis, fine: SphereBasis):
        super().__init__(basis, fine)
        low = fine._low if fine._low is not None else None
        if fine is basis or fine.lmax == basis.lmax:
            self.syn = fine.sht
        elif low is not None and low.lmax == basis.lmax:
            self.syn = low
        else:  # pragma: no cover - the fine bases built by SphereBasis.dealiased
            raise ValueError("the fine basis has no degree-L transform on its grid")
        self.full = fine.sht
        self.row_weights = np.ascontiguousarray(fine._w[:, 0])
        # the gradient form is exact where cubic products are projected exactly
        self.gradient_exact = self.syn.projection_degree >= 3 * basis.lmax
        self.gradient_scale = 1.0 / basis.radius**2
        self._lam_c = np.empty(basis.sht.nalm, dtype=np.complex128)
        self._full_c = np.empty(self.full.nalm, dtype=np.complex128)
        self._lam_full = fine.eigenvalues

    # The buffers are made here with the right shapes and types, so the transforms'
    # argument checks are skipped (the library calls of SHT.synthesis etc. directly);
    # coefficients from the stepper are C-contiguous complex arrays of this basis.
    def values(self, coeffs: np.ndarray, out: np.ndarray) -> np.ndarray:
        return self.syn._synthesis(np.ascontiguousarray(coeffs), out)

    def laplacian_values(self, coeffs: np.ndarray, out: np.ndarray) -> np.ndarray:
        np.multiply(coeffs, self.lam, out=self._lam_c)
        return self.syn._synthesis(self._lam_c, out)

    def laplacian_of(self, values: np.ndarray, out: np.ndarray) -> np.ndarray:
        c = self.full._analysis(values, self._full_c)
        c *= self._lam_full
        return self.full._synthesis(c, out)

    def gradient(self, coeffs: np.ndarray, out: np.ndarray) -> np.ndarray:
        return self.syn._gradient(np.ascontiguousarray(coeffs), out)

    def project(self, values: np.ndarray) -> np.ndarray:
        return self.syn.analysis(values)


@register_basis(SphereSurfaceGrid)
def _sphere_factory(grid: Any) -> SpectralBasis:
    return SphereBasis.from_grid(grid)
