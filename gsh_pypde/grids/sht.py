r"""One small interface over spherical harmonic transform (SHT) libraries.

Two backends implement the same :class:`SHT` interface:

* ``"ducc0"`` (always installed): :mod:`ducc0.sht`, any of the grids below.
* ``"shtns"`` (optional, imported lazily): SHTns. It is used automatically when it is
  importable *and* it supports the requested grid, otherwise ducc0 is used.

Fields stay real through every transform: a grid function is a real ``float64`` array
of shape ``(nlat, nphi)`` and its coefficients are the complex :math:`a_{lm}` for
:math:`m \ge 0` only (the spherical analogue of :func:`numpy.fft.rfft`),

.. math::
    f(\theta, \phi) = \sum_{l} a_{l0} Y_{l0}
        + 2 \operatorname{Re} \sum_{l} \sum_{m=1}^{l} a_{lm} Y_{lm}(\theta, \phi),

with orthonormal :math:`Y_{lm}` including the Condon-Shortley phase (the convention of
healpy, ducc0 and SHTns). Coefficients are stored by order ``m`` first, the index of
:math:`(l, m)` being ``m (2 lmax + 1 - m) / 2 + l`` (see :meth:`SHT.index`).

Grids (``theta_j`` colatitude, ``phi_k = 2 pi k / nphi``):

* ``"F1"`` (default): uniform cell-centred colatitudes ``theta_j = (j + 1/2) pi / nlat``
  (Fejer's first rule), the grid of :class:`~gsh_pypde.grids.sphere.SphereSurfaceGrid`.
  ``nlat = lmax + 2`` and ``nphi = 2 lmax + 2`` are enough for :meth:`SHT.analysis` to
  invert :meth:`SHT.synthesis` exactly on fields band-limited to ``lmax``.
* ``"GL"``: Gauss-Legendre colatitudes. Not uniform (so not usable as a py-pde grid),
  but the best grid for dealiasing, see :func:`make_dealiasing_sht`.

Dealiasing, measured with ducc0 0.42: :meth:`SHT.analysis` returns the exact
:math:`L^2` projection onto degrees ``<= lmax`` of a grid function of degree ``D`` when
``D <= projection_degree``. On a Gauss-Legendre grid that needs
``2 nlat - 1 >= D + lmax`` and ``nphi >= D + lmax + 1``: the classic 3/2 rule for a
quadratic and the 2x rule for a cubic product. On the uniform F1 grid the quadrature
is exact only for ``nlat >= D + lmax + 1``: a quadratic product needs three times as
many rings as ``lmax`` instead of 3/2 (``analysis_2d`` with a small ``lmax`` on a fine
F1 grid is *not* a projection: error 1e-2 for a random degree-40 map, lmax 20).

.. autosummary::
   :nosignatures:

   SHT
   Ducc0SHT
   ShtnsSHT
   make_sht
   make_dealiasing_sht
   resize_coefficients
   available_backends
"""

from __future__ import annotations

import contextlib
import functools
import io
import logging
import math
import operator
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import NDArray

_logger = logging.getLogger(__name__)

GEOMETRIES = ("F1", "GL")
"""tuple: latitude sets supported by :class:`SHT`"""


def _check_int(value: Any, name: str, minimum: int) -> int:
    """Return `value` as an int, raising ValueError naming `name` if it is invalid."""
    if isinstance(value, (bool, np.bool_)):
        msg = f"`{name}` must be an integer >= {minimum}, got {value!r}"
        raise ValueError(msg)
    try:
        result = operator.index(value)
    except TypeError:
        msg = f"`{name}` must be an integer >= {minimum}, got {value!r}"
        raise ValueError(msg) from None
    if result < minimum:
        msg = f"`{name}` must be an integer >= {minimum}, got {result}"
        raise ValueError(msg)
    return int(result)


def num_coefficients(lmax: int) -> int:
    """Number of coefficients ``(lmax + 1)(lmax + 2) / 2`` of a real field."""
    return (lmax + 1) * (lmax + 2) // 2


@functools.lru_cache(maxsize=64)
def _degree_order(lmax: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Degree `l` and order `m` of every coefficient, in storage order."""
    m = np.repeat(np.arange(lmax + 1), np.arange(lmax + 1, 0, -1))
    start = m * (2 * lmax + 1 - m) // 2  # index of (l=0, m), hypothetical for m > 0
    l = np.arange(m.size) - start
    l.flags.writeable = False
    m.flags.writeable = False
    return l, m


@functools.lru_cache(maxsize=64)
def _resize_index(lmax_from: int, lmax_to: int) -> NDArray[np.int64]:
    """Indices into the larger array of the coefficients of the smaller one."""
    small, large = min(lmax_from, lmax_to), max(lmax_from, lmax_to)
    l, m = _degree_order(small)
    idx = m * (2 * large + 1 - m) // 2 + l
    idx.flags.writeable = False
    return idx


def resize_coefficients(
    alm: NDArray[np.complex128],
    lmax_from: int,
    lmax_to: int,
    out: NDArray[np.complex128] | None = None,
) -> NDArray[np.complex128]:
    """Zero-pad or truncate coefficients from degree `lmax_from` to `lmax_to`.

    Padding followed by truncation is the identity; truncation is the :math:`L^2`
    projection onto degrees ``<= lmax_to``. Leading axes of `alm` are kept.

    Args:
        alm: coefficients, last axis of length ``num_coefficients(lmax_from)``
        lmax_from: degree of the input coefficients
        lmax_to: degree of the output coefficients
        out: optional output array, last axis ``num_coefficients(lmax_to)``

    Returns:
        the resized coefficients (`out` if given)
    """
    lmax_from = _check_int(lmax_from, "lmax_from", 0)
    lmax_to = _check_int(lmax_to, "lmax_to", 0)
    alm = np.asarray(alm)
    if alm.shape[-1] != num_coefficients(lmax_from):
        msg = (
            f"`alm` has {alm.shape[-1]} coefficients, but lmax_from={lmax_from} needs "
            f"{num_coefficients(lmax_from)}"
        )
        raise ValueError(msg)
    shape = (*alm.shape[:-1], num_coefficients(lmax_to))
    if out is None:
        out = np.empty(shape, dtype=np.result_type(alm.dtype, np.complex128))
    elif out.shape != shape:
        msg = f"`out` must have shape {shape}, got {out.shape}"
        raise ValueError(msg)
    if lmax_to == lmax_from:
        out[...] = alm
    elif lmax_to < lmax_from:
        np.take(alm, _resize_index(lmax_from, lmax_to), axis=-1, out=out)
    else:
        out[...] = 0
        out[..., _resize_index(lmax_from, lmax_to)] = alm
    return out


def colatitudes(geometry: str, nlat: int) -> NDArray[np.float64]:
    """Colatitudes of the rings of a grid, increasing from the north pole."""
    if geometry == "F1":
        return (np.arange(nlat) + 0.5) * (np.pi / nlat)
    if geometry == "GL":
        # ducc0's nodes (numpy's leggauss solves an nlat x nlat eigenproblem: 94 s per
        # call at nlat 2588, measured; these agree with it to 5e-15 up to nlat 257)
        import ducc0

        return np.ascontiguousarray(ducc0.misc.GL_thetas(nlat), dtype=float)
    msg = f"`geometry` must be one of {GEOMETRIES}, got {geometry!r}"
    raise ValueError(msg)


@functools.cache
def _import_shtns():
    """Return the shtns module or None when it cannot be imported.

    SHTns prints its build banner to ``sys.stdout`` when imported; it goes to the
    debug log instead, so that output such as ``gsh-pypde run --json`` stays clean.
    """
    banner = io.StringIO()
    try:
        with contextlib.redirect_stdout(banner):
            import shtns
    except ImportError:
        return None
    if banner.getvalue().strip():
        _logger.debug("shtns: %s", banner.getvalue().strip())
    return shtns


def available_backends() -> list[str]:
    """Names of the SHT backends that can be imported here, default first."""
    names = ["ducc0"]
    if _import_shtns() is not None:
        names.insert(0, "shtns")
    return names


class SHT:
    """Real spherical harmonic transform between a grid and coefficients to `lmax`.

    Do not instantiate directly, use :func:`make_sht` (which picks the backend).

    Args:
        lmax (int):
            Largest degree of the coefficients.
        nlat (int, optional):
            Number of rings. Default ``lmax_grid + 2`` (F1) or ``lmax_grid + 1`` (GL);
            at least ``lmax + 2`` (F1) or ``lmax + 1`` (GL).
        nphi (int, optional):
            Points per ring. Default ``2 lmax_grid + 2``, at least ``2 lmax + 1``.
        lmax_grid (int, optional):
            Degree the grid is sized for when `nlat`/`nphi` are not given; defaults to
            `lmax`. A larger value gives a finer grid for the same coefficients.
        geometry (str):
            ``"F1"`` (uniform cell-centred, the py-pde grid) or ``"GL"``.
        nthreads (int):
            Threads used by the library; 1 by default (more never helped here).

    Attributes:
        lmax, nlat, nphi, geometry, nthreads: as given
        theta (ndarray): colatitudes, shape ``(nlat,)``
        phi (ndarray): longitudes ``2 pi k / nphi``, shape ``(nphi,)``
        weights (ndarray): quadrature weight of each grid point on the unit sphere,
            shape ``(nlat,)`` (constant along a ring):
            ``(weights[:, None] * f).sum()`` integrates `f` over the unit sphere
            exactly for band-limited `f` (1 -> 4 pi)
        ell, m (ndarray): degree and order of every coefficient, shape ``(nalm,)``
        projection_degree (int): largest degree D of a grid function whose projection
            onto degrees ``<= lmax`` :meth:`analysis` computes exactly

    Transforms reuse internal buffers, so one object must not be used by several
    threads at once. Objects pickle by rebuilding from their parameters.
    """

    name: ClassVar[str] = "base"
    _registry: ClassVar[dict[str, type[SHT]]] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls._registry[cls.name] = cls

    def __reduce__(self):
        # library handles cannot be pickled: rebuild from the parameters
        return (
            _rebuild,
            (self.name, self.lmax, self.nlat, self.nphi, self.geometry, self.nthreads),
        )

    def __init__(
        self,
        lmax: int,
        *,
        nlat: int | None = None,
        nphi: int | None = None,
        lmax_grid: int | None = None,
        geometry: str = "F1",
        nthreads: int = 1,
    ):
        if geometry not in GEOMETRIES:
            msg = f"`geometry` must be one of {GEOMETRIES}, got {geometry!r}"
            raise ValueError(msg)
        self.lmax = _check_int(lmax, "lmax", 0)
        lmax_grid = self.lmax if lmax_grid is None else lmax_grid
        lmax_grid = _check_int(lmax_grid, "lmax_grid", self.lmax)
        nlat_min = self.lmax + (2 if geometry == "F1" else 1)
        if nlat is None:
            nlat = lmax_grid + (2 if geometry == "F1" else 1)
        if nphi is None:
            nphi = 2 * lmax_grid + 2
        self.nlat = _check_int(nlat, "nlat", nlat_min)
        self.nphi = _check_int(nphi, "nphi", 2 * self.lmax + 1)
        self.geometry = geometry
        self.nthreads = _check_int(nthreads, "nthreads", 0)

        self.theta = colatitudes(geometry, self.nlat)
        self.phi = 2 * np.pi * np.arange(self.nphi) / self.nphi
        import ducc0

        self.weights = ducc0.sht.get_gridweights(geometry, self.nlat) / self.nphi
        self.ell, self.m = _degree_order(self.lmax)
        self.nalm = self.ell.size
        for arr in (self.theta, self.phi, self.weights):
            arr.flags.writeable = False

        # maximal degree D of a grid function whose projection `analysis` gets exactly
        self.projection_degree = self._projection_degree()

    # -- properties ---------------------------------------------------------------------

    @property
    def backend(self) -> str:
        """str: name of the library doing the transforms"""
        return self.name

    @property
    def shape(self) -> tuple[int, int]:
        """tuple: shape ``(nlat, nphi)`` of a grid function"""
        return (self.nlat, self.nphi)

    @property
    def _quadrature_exact_degree(self) -> int:
        """int: largest D with sum w f Y*_lm exact for deg f <= D, all l <= lmax"""
        if self.geometry == "GL":
            d_theta = 2 * self.nlat - 1 - self.lmax
        else:
            d_theta = self.nlat - 1 - self.lmax
        return min(d_theta, self.nphi - 1 - self.lmax)

    def _projection_degree(self) -> int:
        return max(self._quadrature_exact_degree, self.lmax)

    def laplacian_eigenvalues(self, radius: float = 1.0) -> NDArray[np.float64]:
        """Eigenvalues ``-l (l + 1) / radius**2`` of the Laplace-Beltrami operator."""
        return -(self.ell * (self.ell + 1.0)) / radius**2

    def index(self, l: int, m: int) -> int:
        """Position of coefficient ``(l, m)``, ``0 <= m <= l <= lmax``."""
        if not 0 <= m <= l <= self.lmax:
            msg = f"need 0 <= m <= l <= {self.lmax}, got l={l}, m={m}"
            raise ValueError(msg)
        return m * (2 * self.lmax + 1 - m) // 2 + l

    def zeros(self) -> NDArray[np.complex128]:
        """A zero coefficient array of shape ``(nalm,)``."""
        return np.zeros(self.nalm, dtype=np.complex128)

    def __repr__(self) -> str:
        return (
            f"{self.__class__.__name__}(lmax={self.lmax}, nlat={self.nlat}, "
            f"nphi={self.nphi}, geometry={self.geometry!r}, nthreads={self.nthreads})"
        )

    def set_threads(self, nthreads: int) -> None:
        """Use `nthreads` threads for the transforms from now on (>= 1)."""
        self.nthreads = _check_int(nthreads, "nthreads", 1)
        self._threads_changed()

    def _threads_changed(self) -> None:
        """Hook of the backends: apply a new :attr:`nthreads`."""

    def same_grid(self, other: SHT) -> bool:
        """Whether `other` uses the same grid points (its lmax may differ)."""
        return (self.geometry, self.nlat, self.nphi) == (
            other.geometry,
            other.nlat,
            other.nphi,
        )

    def convert_coefficients(
        self, alm: NDArray[np.complex128], source: SHT
    ) -> NDArray[np.complex128]:
        """Coefficients of `source` (its lmax) zero-padded or truncated to this lmax."""
        return resize_coefficients(alm, source.lmax, self.lmax)

    def integrate(self, f: NDArray[np.float64]) -> float:
        """Integral of grid function `f` over the unit sphere (quadrature)."""
        return float(np.einsum("j,jk->", self.weights, f))

    # -- checks -------------------------------------------------------------------------

    def _check_grid(self, f: NDArray) -> NDArray[np.float64]:
        f = np.asarray(f)
        if f.shape != self.shape:
            msg = f"grid data must have shape {self.shape}, got {f.shape}"
            raise ValueError(msg)
        if np.iscomplexobj(f):
            msg = "grid data must be real (the transforms keep fields real)"
            raise TypeError(msg)
        return np.ascontiguousarray(f, dtype=np.float64)

    def _check_alm(self, alm: NDArray) -> NDArray[np.complex128]:
        alm = np.asarray(alm)
        if alm.shape != (self.nalm,):
            msg = f"coefficients must have shape ({self.nalm},), got {alm.shape}"
            raise ValueError(msg)
        return np.ascontiguousarray(alm, dtype=np.complex128)

    def _grid_out(self, out: NDArray | None, n: int = 0) -> NDArray[np.float64]:
        shape = self.shape if n == 0 else (n, *self.shape)
        if out is None:
            return np.empty(shape)
        if out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous:
            msg = f"`out` must be a C-contiguous float64 array of shape {shape}"
            raise ValueError(msg)
        return out

    def _alm_out(self, out: NDArray | None) -> NDArray[np.complex128] | None:
        if out is not None and (
            out.shape != (self.nalm,) or out.dtype != np.complex128 or not out.flags.c_contiguous
        ):
            msg = f"`out` must be a C-contiguous complex128 array of shape ({self.nalm},)"
            raise ValueError(msg)
        return out

    # -- transforms, implemented by the backends ------------------------------------------

    def analysis(
        self, f: NDArray[np.float64], out: NDArray[np.complex128] | None = None
    ) -> NDArray[np.complex128]:
        """Coefficients of the real grid function `f` (shape ``(nlat, nphi)``).

        Exact inverse of :meth:`synthesis` for fields band-limited to `lmax`, and the
        exact projection onto degrees ``<= lmax`` of grid functions of degree up to
        :attr:`projection_degree`. The ``m = 0`` coefficients are exactly real.
        """
        alm = self._analysis(self._check_grid(f), self._alm_out(out))
        alm[: self.lmax + 1].imag = 0.0
        return alm

    def synthesis(
        self, alm: NDArray[np.complex128], out: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        """Real grid function (shape ``(nlat, nphi)``) of the coefficients `alm`."""
        return self._synthesis(self._check_alm(alm), self._grid_out(out))

    def gradient(
        self, alm: NDArray[np.complex128], out: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        r"""Gradient on the unit sphere of the field with coefficients `alm`.

        Returns an array of shape ``(2, nlat, nphi)`` holding
        :math:`\partial_\theta f` and :math:`\sin(\theta)^{-1} \partial_\phi f`, the
        components in the orthonormal frame :math:`(e_\theta, e_\phi)`; divide by the
        radius for a sphere of radius R. Computed by one spin-1 synthesis.
        """
        return self._gradient(self._check_alm(alm), self._grid_out(out, 2))

    def _analysis(self, f, out):
        raise NotImplementedError

    def _synthesis(self, alm, out):
        raise NotImplementedError

    def _gradient(self, alm, out):
        raise NotImplementedError

    @classmethod
    def supports(cls, lmax: int, nlat: int, nphi: int, geometry: str) -> str | None:
        """Return None if this backend can do the transform, else the reason why not."""
        return None


class Ducc0SHT(SHT):
    """SHT done by :mod:`ducc0.sht` (``synthesis_2d`` / ``analysis_2d``)."""

    name = "ducc0"

    def __init__(self, lmax: int, **kwargs):
        super().__init__(lmax, **kwargs)
        import ducc0

        self._sht = ducc0.sht
        # Quadrature (adjoint synthesis of w f) is used whenever it is exact for
        # band-limited fields; it is then also a projection, and 2-2.7x faster than
        # analysis_2d (F1, nlat = nphi = 2 lmax + 2, lmax 63/127, measured). On coarse
        # F1 grids (nlat < 2 lmax + 1) only analysis_2d is exact.
        self._quadrature = self.geometry == "GL" or self._quadrature_exact_degree >= self.lmax
        self._ringweights = np.ascontiguousarray(self.weights[:, None])
        # sqrt(l (l + 1)): spin-1 E-mode coefficients of grad f (ducc0 sign: +)
        self._grad_factor = np.sqrt(self.ell * (self.ell + 1.0))
        self._scratch = np.empty((1, *self.shape))
        self._scratch_alm = np.empty((1, self.nalm), dtype=np.complex128)
        self._kw = {"lmax": self.lmax, "geometry": self.geometry, "nthreads": self.nthreads}

    def _threads_changed(self) -> None:
        self._kw["nthreads"] = self.nthreads

    def _analysis(self, f, out):
        alm = None if out is None else out.reshape(1, self.nalm)
        if self._quadrature:
            np.multiply(f, self._ringweights, out=self._scratch[0])
            res = self._sht.adjoint_synthesis_2d(map=self._scratch, spin=0, alm=alm, **self._kw)
        else:
            res = self._sht.analysis_2d(map=f[None], spin=0, alm=alm, **self._kw)
        return res[0]

    def _synthesis(self, alm, out):
        self._sht.synthesis_2d(
            alm=alm[None],
            spin=0,
            ntheta=self.nlat,
            nphi=self.nphi,
            map=out[None],
            **self._kw,
        )
        return out

    def _gradient(self, alm, out):
        np.multiply(alm, self._grad_factor, out=self._scratch_alm[0])
        self._sht.synthesis_2d(
            alm=self._scratch_alm,
            spin=1,
            ntheta=self.nlat,
            nphi=self.nphi,
            map=out,
            mode="GRAD_ONLY",
            **self._kw,
        )
        return out


class ShtnsSHT(SHT):
    """SHT done by SHTns (optional; ``pip install shtns`` needs FFTW headers).

    SHTns's regular grid (``sht_reg_fast``) is the same Fejer-1 set of colatitudes as
    ``"F1"`` but needs ``nlat > 2 lmax`` (its analysis is a quadrature), so the default
    py-pde grid ``nlat = lmax + 2`` stays with ducc0. Its Gauss grid serves ``"GL"``.
    SHTns aborts the whole process on some bad sizes (e.g. ``nlat < 32`` in SIMD
    builds), so sizes are checked here first: see :meth:`supports`.
    """

    name = "shtns"

    @classmethod
    def supports(cls, lmax: int, nlat: int, nphi: int, geometry: str) -> str | None:
        if _import_shtns() is None:
            return "shtns is not importable"
        if lmax < 2:
            return "shtns needs lmax >= 2"
        if nlat < 32:
            return "shtns needs nlat >= 32 (smaller grids abort in SIMD builds)"
        if geometry == "F1" and nlat <= 2 * lmax:
            return "shtns's regular (Fejer-1) grid needs nlat > 2 lmax"
        if nphi <= 2 * lmax:
            return "shtns needs nphi > 2 lmax"
        return None

    def __init__(self, lmax: int, **kwargs):
        super().__init__(lmax, **kwargs)
        reason = self.supports(self.lmax, self.nlat, self.nphi, self.geometry)
        if reason is not None:
            msg = f"backend 'shtns' cannot do {self!r}: {reason}"
            raise ValueError(msg)
        self._build()

    def _threads_changed(self) -> None:
        self._build()  # SHTns fixes its threads when the grid is set up

    def _build(self) -> None:
        shtns = _import_shtns()
        self._sht = shtns.sht(
            self.lmax, self.lmax, norm=shtns.sht_orthonormal, nthreads=self.nthreads
        )
        grid = shtns.sht_gauss if self.geometry == "GL" else shtns.sht_reg_fast
        # polar_opt=0: no truncation of tiny polar values (the default 1e-10 cost
        # 1e-11 relative accuracy against ducc0, measured)
        self._sht.set_grid(
            nlat=self.nlat,
            nphi=self.nphi,
            flags=grid | shtns.SHT_PHI_CONTIGUOUS,
            polar_opt=0.0,
        )
        theta = np.arccos(self._sht.cos_theta)
        if self._sht.spat_shape != self.shape or not np.allclose(
            theta, self.theta, rtol=0, atol=1e-12
        ):
            msg = "shtns grid does not match the requested colatitudes"
            raise RuntimeError(msg)
        if not (np.array_equal(self._sht.l, self.ell) and np.array_equal(self._sht.m, self.m)):
            msg = "shtns coefficient order differs from the m-major convention"
            raise RuntimeError(msg)

    def _analysis(self, f, out):
        if out is None:
            out = np.empty(self.nalm, dtype=np.complex128)
        self._sht.spat_to_SH(f, out)
        return out

    def _synthesis(self, alm, out):
        self._sht.SH_to_spat(alm, out)
        return out

    def _gradient(self, alm, out):
        self._sht.SHsph_to_spat(alm, out[0], out[1])
        return out


def _rebuild(name: str, lmax: int, nlat: int, nphi: int, geometry: str, nthreads: int) -> SHT:
    """Re-create a pickled :class:`SHT`."""
    return SHT._registry[name](lmax, nlat=nlat, nphi=nphi, geometry=geometry, nthreads=nthreads)


def make_sht(
    lmax: int,
    *,
    nlat: int | None = None,
    nphi: int | None = None,
    lmax_grid: int | None = None,
    geometry: str = "F1",
    backend: str | None = None,
    nthreads: int = 1,
) -> SHT:
    """Create an :class:`SHT`, choosing the backend.

    Args:
        lmax, nlat, nphi, lmax_grid, geometry, nthreads: see :class:`SHT`
        backend (str, optional):
            ``"ducc0"``, ``"shtns"`` or None. None picks shtns when it is importable
            and supports the grid (see :meth:`ShtnsSHT.supports`), else ducc0.

    Returns:
        :class:`SHT`: the transform object
    """
    kwargs = {
        "nlat": nlat,
        "nphi": nphi,
        "lmax_grid": lmax_grid,
        "geometry": geometry,
        "nthreads": nthreads,
    }
    if backend is None:
        probe = Ducc0SHT(lmax, **kwargs)  # validates the sizes
        if ShtnsSHT.supports(probe.lmax, probe.nlat, probe.nphi, geometry) is None:
            return ShtnsSHT(lmax, **kwargs)
        return probe
    if backend not in SHT._registry:
        msg = f"`backend` must be one of {sorted(SHT._registry)} or None, got {backend!r}"
        raise ValueError(msg)
    return SHT._registry[backend](lmax, **kwargs)


def _good_size(n: int) -> int:
    """Smallest even number >= n whose only prime factors are 2, 3 and 5."""
    n = max(2, n + (n % 2))
    while True:
        k = n
        for p in (2, 3, 5):
            while k % p == 0:
                k //= p
        if k == 1:
            return n
        n += 2


def make_dealiasing_sht(
    lmax: int,
    order: int = 3,
    *,
    lmax_coefficients: int | None = None,
    backend: str | None = None,
    nthreads: int = 1,
) -> SHT:
    """SHT on a Gauss-Legendre grid fine enough to dealias products of fields.

    The grid holds products of `order` fields of degree `lmax` (degree
    ``D = order * lmax``) such that :meth:`SHT.analysis` returns their exact projection
    onto degrees ``<= lmax_coefficients``: ``2 nlat - 1 >= D + lmax_coefficients``,
    ``nphi >= D + lmax_coefficients + 1`` (nlat rounded up to an even number: SHTns
    took 5-25% less time per transform on the even grids than on one ring fewer,
    lmax 63 and 127, measured; nphi rounded up to an even 2-3-5 number).
    With ``order=2`` this is the 3/2 rule, with ``order=3`` the 2x rule.

    Typical use in a solver: ``fine = make_dealiasing_sht(L, 3)`` and, on the same grid,
    ``fine2 = make_sht(2 * L, nlat=fine.nlat, nphi=fine.nphi, geometry="GL")``; then
    ``u = fine.synthesis(u_lm)``, ``u2_lm = fine2.analysis(u * u)`` is the exact
    degree-``2L`` expansion of u^2 (no truncation before taking its Laplacian),
    ``fine2.synthesis(lap2 * u2_lm)`` gives Lap(u^2) on the grid, and
    ``fine.analysis(nonlinear_grid_terms)`` projects cubic terms exactly to degree L.
    Coefficients move between the two with :func:`resize_coefficients`.

    Args:
        lmax (int): degree of the fields being multiplied
        order (int): number of factors in the highest product (2 or 3 for GSH: 3)
        lmax_coefficients (int, optional): degree of the coefficients of the returned
            transform (default `lmax`)
        backend (str, optional): see :func:`make_sht`
        nthreads (int): threads of the library
    """
    lmax = _check_int(lmax, "lmax", 0)
    order = _check_int(order, "order", 1)
    lc = lmax if lmax_coefficients is None else lmax_coefficients
    lc = _check_int(lc, "lmax_coefficients", 0)
    degree = order * lmax
    nlat = max(math.ceil((degree + lc + 1) / 2), lc + 1)
    nlat += nlat % 2  # one more ring (still exact) when odd: SHTns is 5-25% faster on even
    nphi = _good_size(max(degree + lc + 1, 2 * lc + 1))
    return make_sht(lc, nlat=nlat, nphi=nphi, geometry="GL", backend=backend, nthreads=nthreads)


__all__ = [
    "GEOMETRIES",
    "SHT",
    "Ducc0SHT",
    "ShtnsSHT",
    "available_backends",
    "colatitudes",
    "make_dealiasing_sht",
    "make_sht",
    "num_coefficients",
    "resize_coefficients",
]
