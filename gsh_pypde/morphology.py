r"""Pattern (morphology) analysis of wrinkling fields: hexagons, labyrinths, hybrids.

The input is the normal displacement :math:`u` (positive outward) on

* a periodic planar patch: a py-pde :class:`~pde.fields.ScalarField` on a periodic 2D
  :class:`~pde.grids.CartesianGrid`, or a 2D array plus ``spacing`` (``dx`` or
  ``(dx, dy)``; axis 0 is x, axis 1 is y, cell-centred, periodic in both);
* the surface of a sphere: a 2D array on the ``(theta, phi)`` grid plus ``radius``
  (colatitudes cell-centred, :math:`\theta_j = (j + 1/2)\pi/n_\theta`; azimuths uniform
  and periodic), or a ScalarField whose grid has axes ``['theta', 'phi']`` and an
  attribute ``radius`` (such as ``gsh_pypde.grids.sphere.SphereSurfaceGrid``; detected by
  duck typing, nothing is imported).

All shape criteria use the fluctuation :math:`v = u - \langle u\rangle` (area-weighted
mean), so a uniform contraction of the film does not change the morphology.

Dominant wavelength
-------------------
*Plane*: the peak of the radially averaged power spectrum :math:`|\hat v(\mathbf k)|^2`
(rings of width :math:`\Delta k = 2\pi/\min(L_x, L_y)`); the reported :math:`k` is the
power-weighted mean :math:`|\mathbf k|` of the peak ring and its two neighbours, so a
pattern commensurate with the patch is measured exactly. *Sphere*: the degree :math:`l`
of maximum angular power :math:`C_l = \sum_m |a_{lm}|^2/(2l+1)` (ducc0 SHT on the
Fejer-1 grid, exact for band-limited fields), :math:`\lambda = 2\pi R/\sqrt{l(l+1)}`
with :math:`\sqrt{l(l+1)}` averaged over :math:`l^*\pm1` with weights :math:`C_l`. The
wavelength :math:`\lambda` used by the criteria below is the ``wavelength`` argument if
given, otherwise the measured one.

Dimples
-------
An *inward dimple* is a grid point that is a local minimum of :math:`v` over its 8
neighbours (periodic; across the poles on the sphere), with :math:`v<0`, that passes a
*ring test*: sample :math:`v` on a circle of radius :math:`\lambda/2` around it (16
points, bilinear interpolation; geodesic circle on the sphere) and require

* depth: ``mean(ring) - v_p >= 0.25 * amplitude``. Ideal hexagons give 0.87
  (ring near the saddles at :math:`-\mathcal A`, centre at :math:`3\mathcal A`); the
  threshold removes noise and weak ripples but keeps dimples in a hybrid whose
  stripes are up to ~3 times stronger than the hexagons;
* roundness: ``min(ring) - v_p >= 0.5 * (mean(ring) - v_p)``. Ideal hexagons give
  0.96; a point on a valley (stripe, labyrinth, valley tip) has the valley itself
  crossing the ring, so ``min(ring)`` is close to ``v_p`` and the ratio is near 0.

Candidates closer than :math:`\lambda/2` to a deeper one are merged (dimples are
:math:`2\lambda/\sqrt3` apart in a hexagonal lattice; ties between two grid points
would otherwise count a dimple twice). Positions are refined to sub-grid accuracy
by a parabola through the three values along each axis. *Outward bumps* are the same
construction applied to :math:`-v`; they are reported (``n_bumps``) but are not
dimples: up-hexagons (:math:`\mathcal A > 0`) have no inward dimples (their minima form
a honeycomb joined by shallow saddles and fail the ring test), they get the label
``'hexagonal'`` with ``inward=False``.

Neighbours and defects
----------------------
Coordination numbers of the dimples come from the Delaunay triangulation of their
centres: on the plane of the 3x3 periodic images (degree of the central copies); on
the sphere of the convex hull of the unit vectors (spherical Delaunay). Reported:
numbers of 5-, 6-, 7-fold and other dimples, the 6-fold fraction and the topological
charge :math:`\sum_i (6 - n_i)` (0 on a torus, 12 on a sphere by Euler's theorem). The
statistics are over all dimples and are meaningful in the hexagonal phase; dimples at
the rim of a hexagonal domain in a hybrid get spurious counts from long edges across
the labyrinth.

Phase area fractions (local criterion)
--------------------------------------
The local peak-to-peak amplitude is :math:`a(\mathbf x) = 2\sqrt2\,[G_\sigma *
v^2]^{1/2}` with a Gaussian window :math:`\sigma = \lambda/2` (exact peak-to-peak for a
sinusoid; on the sphere a separable approximation of the geodesic Gaussian). A point is

* **flat** if :math:`a < \max(\text{flat\_threshold},\ 0.1\,\text{amplitude})`: its
  wrinkles are ten times weaker than the strongest ones (tails of a localized patch);
* **hexagonal** otherwise, if it lies within one wavelength :math:`\lambda` of a
  *lattice site*, of dimples or of bumps but not of both. A lattice site is an accepted
  dimple with at least 3 other dimples within :math:`1.5\lambda` and no bump within
  :math:`\lambda` (in a hexagonal lattice each dimple has 6 neighbours at
  :math:`2\lambda/\sqrt3 = 1.15\lambda` and the next shell is at :math:`2\lambda`;
  a dimple next to a vacancy keeps 5, one on the straight rim of a domain 4); the same
  with the roles swapped for bumps. Every point of a
  hexagonal lattice is within :math:`2\lambda/3` of a site, so a perfect lattice is
  covered completely and a vacancy leaves only a hole of radius :math:`0.18\lambda`;
  at a domain boundary the phase reaches about one wavelength beyond the last dimple
  row. Hexagons have round extrema of one sign only (the other sign forms a
  honeycomb of shallow saddles), whereas an isotropic random field (a Gaussian random
  wave) has sparse round minima next to round maxima: the neighbour conditions keep
  such disordered fields out of the hexagonal phase;
* **labyrinth** otherwise: wrinkled, but without round isolated dimples nearby, i.e.
  made of extended ridges and valleys (stripe-like). This is the complement of the two
  above, which makes the three fractions add up to one and needs no second threshold.

Decision rule
-------------
With ``amplitude = max u - min u`` and the hexagonal share of the wrinkled area
:math:`h = f_\mathrm{hex} / (f_\mathrm{hex} + f_\mathrm{lab})`:

1. ``'flat'`` if ``amplitude <= flat_threshold`` (default ``1e-3 * wavelength``: slopes
   of order :math:`\pi\cdot10^{-3}`, far below any wrinkle that is visible or
   mechanically relevant; initial noise of a simulation lands here), or if no point
   is wrinkled;
2. ``'hexagonal'`` if :math:`h \ge 0.8`, ``'labyrinth'`` if :math:`h \le 0.2`,
   ``'hybrid'`` otherwise. The 20 % margins absorb the domain-boundary layers (about
   one wavelength wide), vacancies, and a few stray round dimples in a labyrinth
   (each covers :math:`\pi\lambda^2`, about 1 % of a :math:`16\lambda \times 16\lambda`
   patch) without flipping the label.

``inward`` is True if there are at least as many dimples as bumps, False otherwise,
None if there are neither.

Limitations: the labyrinth phase is "wrinkled and not hexagonal"; there is no separate
test of stripe order (such as the coherence of the structure tensor), so a disordered
wrinkled field counts as labyrinth. An unsaturated Gaussian random wave, which has as
many round minima as maxima, lands near the 0.2 threshold (hexagonal share 0.2-0.35
measured) and may come out as 'hybrid'; saturated ones (soft sign) and relaxed
Swift-Hohenberg labyrinths are well inside (share < 0.15). A warning is issued when
the wavelength is resolved by fewer than 4 grid points.

.. autosummary::
   :nosignatures:

   classify
   analyze
   MorphologyResult
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from pde.trackers.base import TrackerBase
from scipy import ndimage, spatial

__all__ = ["LABELS", "MorphologyResult", "MorphologyTracker", "analyze", "classify"]

LABELS = ("flat", "hexagonal", "labyrinth", "hybrid")

# Thresholds of the criteria; the reason for each is given in the module docstring.
FLAT_RATIO = 1e-3  # default flat_threshold / wavelength
FLAT_LOCAL = 0.1  # local amplitude below this fraction of the global one: flat
HEX_SHARE = 0.8  # h >= HEX_SHARE: 'hexagonal'
LAB_SHARE = 0.2  # h <= LAB_SHARE: 'labyrinth'
RING_RADIUS = 0.5  # ring-test radius / wavelength
RING_POINTS = 16  # samples on the ring
DEPTH_MIN = 0.25  # dimple depth / amplitude
ROUNDNESS_MIN = 0.5  # (min(ring) - v_p) / (mean(ring) - v_p)
MERGE_RADIUS = 0.5  # candidates closer than this (/ wavelength) are one dimple
HEX_RADIUS = 1.0  # hexagonal phase: within this distance (/ wavelength) of a dimple
LATTICE_RADIUS = 1.5  # lattice site: at least LATTICE_NEIGHBOURS dimples within this
LATTICE_NEIGHBOURS = 3  # ... (/ wavelength) and no bump within HEX_RADIUS
SMOOTH_SIGMA = 0.5  # Gaussian window of the local amplitude / wavelength


@dataclass(frozen=True)
class MorphologyResult:
    """Result of :func:`analyze`. Lengths in the units of the grid, angles in radians.

    Attributes:
        label: 'flat', 'hexagonal', 'labyrinth' or 'hybrid'.
        geometry: 'plane' or 'sphere'.
        inward: True if the round extrema are inward dimples (at least as many dimples
            as bumps), False for outward bumps (up-hexagons), None if there are none.
        amplitude: max u - min u.
        u_min, u_max, u_mean: extremes and area-weighted mean of u.
        asymmetry: -min v / max v with v = u - u_mean (2 for ideal inward hexagons,
            1 for stripes, 0.5 for up-hexagons); inf if max v <= 0.
        skewness: area-weighted skewness of v (negative for inward dimples).
        wavelength: the wavelength used by the criteria (argument or measured).
        dominant_wavelength: measured wavelength (None if it could not be measured).
        wavelength_resolution: spectral resolution of dominant_wavelength.
        flat_threshold: amplitude below which the field is flat.
        n_dimples: number of inward dimples.
        dimple_positions: their centres, (x, y) on the plane, (theta, phi) on the sphere.
        dimple_depths: mean(ring) - v at each dimple.
        n_bumps: number of outward bumps (round isolated maxima).
        coordination: Delaunay neighbour count of each dimple (empty if fewer than 3
            dimples on the plane, 4 on the sphere, or degenerate).
        n_5fold, n_6fold, n_7fold, n_other_fold: counts of coordination numbers.
        fraction_6fold: n_6fold / len(coordination) (nan if empty).
        topological_charge: sum of (6 - n) over the dimples.
        area_fraction_hexagonal, area_fraction_labyrinth, area_fraction_flat: phase
            area fractions (they add up to 1).
        hexagonal_share: hexagonal fraction of the wrinkled area, the quantity of the
            decision rule.
    """

    label: str
    geometry: str
    inward: bool | None
    amplitude: float
    u_min: float
    u_max: float
    u_mean: float
    asymmetry: float
    skewness: float
    wavelength: float
    dominant_wavelength: float | None
    wavelength_resolution: float | None
    flat_threshold: float
    n_dimples: int
    dimple_positions: tuple[tuple[float, float], ...]
    dimple_depths: tuple[float, ...]
    n_bumps: int
    coordination: tuple[int, ...]
    n_5fold: int
    n_6fold: int
    n_7fold: int
    n_other_fold: int
    fraction_6fold: float
    topological_charge: int
    area_fraction_hexagonal: float
    area_fraction_labyrinth: float
    area_fraction_flat: float
    hexagonal_share: float

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for JSON: lists instead of tuples, None instead of nan/inf."""
        return {key: _plain(value) for key, value in asdict(self).items()}


def _plain(value):
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        value = float(value)
        return value if math.isfinite(value) else None
    return value


# --------------------------------------------------------------------------- geometry
class _Plane:
    """Periodic planar patch, cell-centred, axis 0 = x, axis 1 = y."""

    name = "plane"

    def __init__(self, shape, spacing, origin=(0.0, 0.0)):
        self.shape = shape
        self.d = np.array(spacing, dtype=float)
        self.origin = np.array(origin, dtype=float)
        self.L = self.d * np.array(shape)
        self.max_spacing = float(self.d.max())

    def weights(self):
        return np.full(self.shape, 1.0 / (self.shape[0] * self.shape[1]))

    def dominant_wavelength(self, v):
        nx, ny = self.shape
        P = np.abs(np.fft.rfft2(v)) ** 2
        wt = np.full(P.shape[1], 2.0)
        wt[0] = 1.0
        if ny % 2 == 0:
            wt[-1] = 1.0
        P = P * wt
        kx = 2 * np.pi * np.fft.fftfreq(nx, self.d[0])
        ky = 2 * np.pi * np.fft.rfftfreq(ny, self.d[1])
        K = np.hypot(kx[:, None], ky[None, :])
        dk = 2 * np.pi / float(self.L.min())
        bins = np.rint(K / dk).astype(int).ravel()
        counts = np.bincount(bins, weights=np.broadcast_to(wt, P.shape).ravel())
        sums = np.bincount(bins, weights=P.ravel())
        avg = np.zeros_like(sums)
        np.divide(sums, counts, out=avg, where=counts > 0)
        avg[0] = 0.0
        i = int(np.argmax(avg))
        if avg[i] <= 0:
            return None, None
        sel = (np.abs(bins - i) <= 1) & (bins > 0)
        k = float(np.sum(P.ravel()[sel] * K.ravel()[sel]) / np.sum(P.ravel()[sel]))
        lam = 2 * np.pi / k
        return lam, lam * dk / k

    def candidates(self, w):
        """Integer indices of local minima of w with w < 0 (8 neighbours, periodic)."""
        mask = (w == ndimage.minimum_filter(w, size=3, mode="wrap")) & (w < 0)
        return np.argwhere(mask)

    def refine(self, w, idx):
        out = idx.astype(float)
        for ax in (0, 1):
            step = np.zeros(2, dtype=int)
            step[ax] = 1
            n = self.shape[ax]
            lo = idx.copy()
            hi = idx.copy()
            lo[:, ax] = (idx[:, ax] - 1) % n
            hi[:, ax] = (idx[:, ax] + 1) % n
            out[:, ax] += _parabola(w[tuple(lo.T)], w[tuple(idx.T)], w[tuple(hi.T)])
        return out

    def ring(self, w, fidx, radius):
        beta = 2 * np.pi * np.arange(RING_POINTS) / RING_POINTS
        ci = fidx[:, 0:1] + radius * np.cos(beta)[None, :] / self.d[0]
        cj = fidx[:, 1:2] + radius * np.sin(beta)[None, :] / self.d[1]
        vals = ndimage.map_coordinates(w, [ci.ravel(), cj.ravel()], order=1, mode="grid-wrap")
        return vals.reshape(ci.shape)

    def points(self, fidx):
        p = np.mod((fidx + 0.5) * self.d, self.L)
        return np.where(p >= self.L, p - self.L, p)

    def tree(self, pts):
        return spatial.cKDTree(pts, boxsize=self.L)

    def distance_bound(self, dist):
        return dist

    @functools.cached_property
    def grid_points(self):
        x = (np.arange(self.shape[0]) + 0.5) * self.d[0]
        y = (np.arange(self.shape[1]) + 0.5) * self.d[1]
        X, Y = np.meshgrid(x, y, indexing="ij")
        return np.column_stack([X.ravel(), Y.ravel()])

    def smooth(self, a, sigma):
        kx = 2 * np.pi * np.fft.fftfreq(self.shape[0], self.d[0])
        ky = 2 * np.pi * np.fft.rfftfreq(self.shape[1], self.d[1])
        g = np.exp(-0.5 * sigma**2 * (kx[:, None] ** 2 + ky[None, :] ** 2))
        return np.fft.irfft2(np.fft.rfft2(a) * g, s=self.shape)

    def coordination(self, pts):
        n = len(pts)
        if n < 3:
            return np.zeros(0, dtype=int)
        shifts = [(0, 0)] + [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
        tiled = np.concatenate([pts + np.array(s) * self.L for s in shifts])
        try:
            tri = spatial.Delaunay(tiled)
        except spatial.QhullError:
            return np.zeros(0, dtype=int)
        indptr, _ = tri.vertex_neighbor_vertices
        return np.diff(indptr)[:n]

    def output_positions(self, pts):
        return pts + self.origin

    def charge_expected(self):
        return 0


class _Sphere:
    """Surface of a sphere, theta cell-centred in (0, pi), phi uniform and periodic."""

    name = "sphere"

    def __init__(self, shape, radius, phi0=0.0):
        self.shape = shape
        self.R = float(radius)
        nlat, nphi = shape
        self.dth = np.pi / nlat
        self.dph = 2 * np.pi / nphi
        self.phi0 = float(phi0)
        self.theta = (np.arange(nlat) + 0.5) * self.dth
        self.phi = self.phi0 + np.arange(nphi) * self.dph
        self.max_spacing = self.R * max(self.dth, self.dph)  # at the equator

    def weights(self):
        w = np.broadcast_to(np.sin(self.theta)[:, None], self.shape)
        return w / w.sum()

    def dominant_wavelength(self, v):
        try:
            import ducc0
        except ImportError:  # pragma: no cover - ducc0 is a core dependency
            return None, None
        nlat, nphi = self.shape
        lmax = min(nlat - 2, (nphi - 2) // 2)
        if lmax < 2:
            return None, None
        alm = ducc0.sht.analysis_2d(
            map=np.ascontiguousarray(v, dtype=np.float64)[None],
            spin=0,
            lmax=lmax,
            geometry="F1",
            phi0=self.phi0,
            nthreads=1,
        )[0]
        ls, ms = _lm_indices(lmax)
        power = np.abs(alm) ** 2 * np.where(ms > 0, 2.0, 1.0)
        l_all = np.arange(lmax + 1)
        cl = np.bincount(ls, weights=power, minlength=lmax + 1) / (2 * l_all + 1)
        cl[0] = 0.0
        lp = int(np.argmax(cl))
        if cl[lp] <= 0:
            return None, None
        sel = l_all[max(lp - 1, 1) : lp + 2]
        kr = float(np.sum(cl[sel] * np.sqrt(sel * (sel + 1.0))) / np.sum(cl[sel]))
        lam = 2 * np.pi * self.R / kr
        return lam, lam / kr

    def pad(self, a, p):
        """Pad p rows across each pole (reflection with phi + pi) and 1 column of wrap."""
        nphi = self.shape[1]
        top = np.roll(a[p - 1 :: -1], nphi // 2, axis=1)
        bottom = np.roll(a[::-1][:p], nphi // 2, axis=1)
        b = np.concatenate([top, a, bottom], axis=0)
        return np.concatenate([b[:, -1:], b, b[:, :1]], axis=1)

    def candidates(self, w):
        b = self.pad(w, 1)
        mask = (b == ndimage.minimum_filter(b, size=3, mode="nearest"))[1:-1, 1:-1] & (w < 0)
        return np.argwhere(mask)

    def refine(self, w, idx):
        b = self.pad(w, 1)
        i, j = idx[:, 0] + 1, idx[:, 1] + 1
        out = idx.astype(float)
        out[:, 0] += _parabola(b[i - 1, j], b[i, j], b[i + 1, j])
        out[:, 1] += _parabola(b[i, j - 1], b[i, j], b[i, j + 1])
        return out

    def _angles(self, fidx):
        th = np.clip((fidx[:, 0] + 0.5) * self.dth, 0.0, np.pi)
        return th, self.phi0 + fidx[:, 1] * self.dph

    def _unit(self, th, ph):
        st = np.sin(th)
        return np.stack([st * np.cos(ph), st * np.sin(ph), np.cos(th)], axis=-1)

    def ring(self, w, fidx, radius):
        th, ph = self._angles(fidx)
        n = self._unit(th, ph)
        e_th = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)], -1)
        e_ph = np.stack([-np.sin(ph), np.cos(ph), np.zeros_like(ph)], -1)
        alpha = min(radius / self.R, np.pi / 2)
        beta = 2 * np.pi * np.arange(RING_POINTS) / RING_POINTS
        cb, sb = np.cos(beta)[None, :, None], np.sin(beta)[None, :, None]
        t = cb * e_th[:, None] + sb * e_ph[:, None]
        q = math.cos(alpha) * n[:, None] + math.sin(alpha) * t
        qth = np.arccos(np.clip(q[..., 2], -1.0, 1.0))
        qph = np.mod(np.arctan2(q[..., 1], q[..., 0]) - self.phi0, 2 * np.pi)
        ci = qth / self.dth - 0.5 + 1  # +1: padded row
        cj = qph / self.dph + 1  # +1: padded column
        vals = ndimage.map_coordinates(
            self.pad(w, 1), [ci.ravel(), cj.ravel()], order=1, mode="nearest"
        )
        return vals.reshape(ci.shape)

    def points(self, fidx):
        return self._unit(*self._angles(fidx))

    def tree(self, pts):
        return spatial.cKDTree(pts)

    def distance_bound(self, dist):
        """Chord length of the geodesic distance dist."""
        return 2 * math.sin(min(dist / (2 * self.R), np.pi / 2))

    @functools.cached_property
    def grid_points(self):
        TH, PH = np.meshgrid(self.theta, self.phi, indexing="ij")
        return self._unit(TH.ravel(), PH.ravel())

    def smooth(self, a, sigma):
        """Separable approximation of a geodesic Gaussian of width sigma."""
        nlat, nphi = self.shape
        m = np.arange(nphi // 2 + 1)
        sphi = sigma / (self.R * np.maximum(np.sin(self.theta), 1e-12))
        g = np.exp(-0.5 * np.minimum((sphi[:, None] * m[None, :]) ** 2, 700.0))
        b = np.fft.irfft(np.fft.rfft(a, axis=1) * g, n=nphi, axis=1)
        s = sigma / (self.R * self.dth)
        p = min(nlat, int(math.ceil(4 * s)) + 1)
        padded = self.pad(b, p)[:, 1:-1]
        return ndimage.gaussian_filter1d(padded, s, axis=0, mode="nearest")[p:-p]

    def coordination(self, pts):
        n = len(pts)
        if n < 4:
            return np.zeros(0, dtype=int)
        try:
            hull = spatial.ConvexHull(pts)
        except spatial.QhullError:
            return np.zeros(0, dtype=int)
        s = hull.simplices
        edges = np.sort(np.concatenate([s[:, [0, 1]], s[:, [1, 2]], s[:, [0, 2]]]), axis=1)
        edges = np.unique(edges, axis=0)
        return np.bincount(edges.ravel(), minlength=n)

    def output_positions(self, pts):
        th = np.arccos(np.clip(pts[:, 2], -1.0, 1.0))
        ph = np.mod(np.arctan2(pts[:, 1], pts[:, 0]), 2 * np.pi)
        return np.column_stack([th, ph])


@functools.lru_cache(maxsize=8)
def _lm_indices(lmax: int):
    ls = np.concatenate([np.arange(m, lmax + 1) for m in range(lmax + 1)])
    ms = np.concatenate([np.full(lmax + 1 - m, m) for m in range(lmax + 1)])
    return ls, ms


def _parabola(lo, mid, hi):
    """Vertex offset of the parabola through (-1, lo), (0, mid), (1, hi), in [-0.5, 0.5]."""
    curv = lo - 2 * mid + hi
    off = np.zeros_like(mid, dtype=float)
    # curv > |lo - hi| / 1000 keeps the quotient finite; larger offsets are clipped anyway
    np.divide(0.5 * (lo - hi), curv, out=off, where=curv > 1e-3 * np.abs(lo - hi))
    return np.clip(off, -0.5, 0.5)


# ----------------------------------------------------------------------------- input
def _positive(name, value):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return x


def _prepare(obj, grid, spacing, radius):
    """Return (data, geometry) after checking the input."""
    if hasattr(obj, "grid") and hasattr(obj, "data"):  # a py-pde field
        if grid is None:
            grid = obj.grid
        obj = obj.data
    data = np.asarray(obj)
    if np.iscomplexobj(data):
        raise ValueError("the field must be real")
    if data.ndim != 2:
        raise ValueError(
            f"expected a 2D scalar field (planar patch or (theta, phi) sphere grid), "
            f"got an array of shape {data.shape}"
        )
    try:
        data = data.astype(float)
    except (TypeError, ValueError):
        raise ValueError("the field must be numeric") from None
    if min(data.shape) < 4:
        raise ValueError(f"the grid {data.shape} is too small (at least 4 x 4)")
    if not np.all(np.isfinite(data)):
        raise ValueError("the field contains non-finite values (nan or inf)")

    if grid is not None:
        if spacing is not None or radius is not None:
            raise ValueError("give either a grid or spacing/radius, not both")
        if tuple(grid.shape) != data.shape:
            raise ValueError(f"data shape {data.shape} does not match grid {grid.shape}")
        axes = list(getattr(grid, "axes", []))
        g_radius = getattr(grid, "radius", None)
        if axes == ["theta", "phi"] and g_radius is not None:
            theta = np.asarray(grid.axes_coords[0], dtype=float)
            phi = np.asarray(grid.axes_coords[1], dtype=float)
            expected = (np.arange(len(theta)) + 0.5) * np.pi / len(theta)
            if not np.allclose(theta, expected, rtol=0, atol=1e-9):
                raise ValueError("the sphere grid must have cell-centred colatitudes in (0, pi)")
            return data, _Sphere(data.shape, _positive("radius", g_radius), phi0=phi[0])
        if axes == ["x", "y"]:
            if not all(grid.periodic):
                raise ValueError(
                    "only periodic Cartesian grids are supported (the spectrum, the "
                    "dimple neighbourhoods and the Delaunay images assume periodicity)"
                )
            origin = [b[0] for b in grid.axes_bounds]
            return data, _Plane(data.shape, grid.discretization, origin)
        raise ValueError(
            f"unsupported grid {type(grid).__name__} with axes {axes}: expected a periodic "
            "2D CartesianGrid or a sphere surface grid (axes ['theta', 'phi'], radius)"
        )

    if spacing is not None and radius is not None:
        raise ValueError("give spacing (planar patch) or radius (sphere), not both")
    if spacing is not None:
        sp = np.broadcast_to(np.asarray(spacing, dtype=float), (2,))
        return data, _Plane(data.shape, [_positive("spacing", s) for s in sp])
    if radius is not None:
        return data, _Sphere(data.shape, _positive("radius", radius))
    raise ValueError(
        "a plain array needs spacing=dx (periodic planar patch) or radius=R "
        "((theta, phi) grid on a sphere)"
    )


# -------------------------------------------------------------------------- analysis
def _extrema(geom, w, lam, amplitude):
    """Centres (geometry points), depths and count of round isolated minima of w < 0."""
    idx = geom.candidates(w)
    if len(idx) == 0:
        return np.zeros((0, geom.grid_points.shape[1])), np.zeros(0)
    fidx = geom.refine(w, idx)
    ring = geom.ring(w, fidx, RING_RADIUS * lam)
    wp = w[tuple(idx.T)]
    depth = ring.mean(axis=1) - wp
    rise = ring.min(axis=1) - wp
    ok = (depth >= DEPTH_MIN * amplitude) & (rise >= ROUNDNESS_MIN * depth)
    pts, wp, depth = geom.points(fidx[ok]), wp[ok], depth[ok]
    if len(pts) == 0:
        return pts, depth
    order = np.argsort(wp, kind="stable")
    pts, depth = pts[order], depth[order]
    tree = geom.tree(pts)
    keep = np.ones(len(pts), dtype=bool)
    r = geom.distance_bound(MERGE_RADIUS * lam)
    for i in range(len(pts)):
        if keep[i]:
            for j in tree.query_ball_point(pts[i], r):
                if j > i:
                    keep[j] = False
    return pts[keep], depth[keep]


def _lattice_sites(geom, own, other, lam):
    """The centres in own with a hexagonal-like neighbourhood (see module docstring)."""
    if len(own) <= LATTICE_NEIGHBOURS:
        return own[:0]
    tree = geom.tree(own)
    r = geom.distance_bound(LATTICE_RADIUS * lam)
    n_same = np.array([len(x) - 1 for x in tree.query_ball_point(own, r)])
    ok = n_same >= LATTICE_NEIGHBOURS
    if len(other):
        d, _ = geom.tree(other).query(own, k=1)
        ok &= d > geom.distance_bound(HEX_RADIUS * lam)
    return own[ok]


def _near(geom, centres, dist):
    """Mask of the grid points within distance dist of any of the centres."""
    if len(centres) == 0:
        return np.zeros(geom.shape, dtype=bool)
    bound = geom.distance_bound(dist)
    d, _ = geom.tree(centres).query(geom.grid_points, k=1, distance_upper_bound=bound)
    return np.isfinite(d).reshape(geom.shape)


def analyze(
    field_or_array,
    *,
    grid=None,
    spacing=None,
    radius=None,
    wavelength: float | None = None,
    flat_threshold: float | None = None,
) -> MorphologyResult:
    """Analyse the morphology of a wrinkling field u (positive outward).

    Args:
        field_or_array: a py-pde ScalarField (periodic 2D CartesianGrid or sphere
            surface grid) or a 2D array.
        grid: grid of a plain array (instead of spacing/radius).
        spacing: dx or (dx, dy) of a periodic planar patch given as an array.
        radius: sphere radius R of an array on the (theta, phi) grid.
        wavelength: pattern wavelength lambda used by the local criteria; measured from
            the spectrum if None.
        flat_threshold: amplitude below which the field is flat (default
            ``1e-3 * wavelength``).

    Returns:
        MorphologyResult; see the module docstring for the criteria and thresholds.

    Raises:
        ValueError: unsupported or invalid input (not 2D, non-finite, non-periodic
            Cartesian grid, neither spacing nor radius for an array, ...).
    """
    data, geom = _prepare(field_or_array, grid, spacing, radius)
    weights = geom.weights()
    u_mean = float(np.sum(weights * data))
    v = data - u_mean
    u_min, u_max = float(data.min()), float(data.max())
    amplitude = u_max - u_min
    v_min, v_max = float(v.min()), float(v.max())
    asymmetry = -v_min / v_max if v_max > 0 else math.inf
    std = math.sqrt(float(np.sum(weights * v * v)))
    skewness = float(np.sum(weights * (v / std) ** 3)) if std > 0 else 0.0

    if amplitude > 0:
        lam_meas, lam_res = geom.dominant_wavelength(v)
    else:
        lam_meas, lam_res = None, None
    if wavelength is not None:
        lam = _positive("wavelength", wavelength)
    elif lam_meas is not None:
        lam = lam_meas
    elif amplitude > 0:
        raise ValueError("the wavelength could not be measured: pass wavelength=")
    else:
        lam = math.nan
    if flat_threshold is not None:
        flat_tol = float(flat_threshold)
        if not (math.isfinite(flat_tol) and flat_tol >= 0):
            raise ValueError(f"flat_threshold must be >= 0, got {flat_threshold!r}")
    else:
        flat_tol = FLAT_RATIO * lam if math.isfinite(lam) else 0.0

    common = dict(
        geometry=geom.name,
        amplitude=amplitude,
        u_min=u_min,
        u_max=u_max,
        u_mean=u_mean,
        asymmetry=asymmetry,
        skewness=skewness,
        wavelength=lam,
        dominant_wavelength=lam_meas,
        wavelength_resolution=lam_res,
        flat_threshold=flat_tol,
    )
    if amplitude <= flat_tol or not math.isfinite(lam):
        return MorphologyResult(
            label="flat",
            inward=None,
            n_dimples=0,
            dimple_positions=(),
            dimple_depths=(),
            n_bumps=0,
            coordination=(),
            n_5fold=0,
            n_6fold=0,
            n_7fold=0,
            n_other_fold=0,
            fraction_6fold=math.nan,
            topological_charge=0,
            area_fraction_hexagonal=0.0,
            area_fraction_labyrinth=0.0,
            area_fraction_flat=1.0,
            hexagonal_share=0.0,
            **common,
        )

    if lam < 4 * geom.max_spacing:
        warnings.warn(
            f"the wavelength {lam:g} is resolved by fewer than 4 grid points "
            f"(spacing {geom.max_spacing:g}): the dimple ring test is unreliable",
            stacklevel=2,
        )
    dimples, depths = _extrema(geom, v, lam, amplitude)
    bumps, _ = _extrema(geom, -v, lam, amplitude)
    coord = geom.coordination(dimples)

    local = 2 * math.sqrt(2) * np.sqrt(np.maximum(geom.smooth(v * v, SMOOTH_SIGMA * lam), 0))
    flat = local < max(flat_tol, FLAT_LOCAL * amplitude)
    near_dimple = _near(geom, _lattice_sites(geom, dimples, bumps, lam), HEX_RADIUS * lam)
    near_bump = _near(geom, _lattice_sites(geom, bumps, dimples, lam), HEX_RADIUS * lam)
    hexa = (near_dimple ^ near_bump) & ~flat
    f_flat = float(np.sum(weights[flat]))
    f_hex = float(np.sum(weights[hexa]))
    f_lab = max(1.0 - f_flat - f_hex, 0.0)
    wrinkled = f_hex + f_lab
    share = f_hex / wrinkled if wrinkled > 0 else 0.0
    if wrinkled <= 0:
        label = "flat"
    elif share >= HEX_SHARE:
        label = "hexagonal"
    elif share <= LAB_SHARE:
        label = "labyrinth"
    else:
        label = "hybrid"
    n_d, n_b = len(dimples), len(bumps)
    inward = None if n_d + n_b == 0 else bool(n_d >= n_b)
    n_coord = len(coord)
    return MorphologyResult(
        label=label,
        inward=inward,
        n_dimples=n_d,
        dimple_positions=tuple(
            (float(a), float(b)) for a, b in geom.output_positions(dimples).reshape(-1, 2)
        ),
        dimple_depths=tuple(float(d) for d in depths),
        n_bumps=n_b,
        coordination=tuple(int(c) for c in coord),
        n_5fold=int(np.sum(coord == 5)),
        n_6fold=int(np.sum(coord == 6)),
        n_7fold=int(np.sum(coord == 7)),
        n_other_fold=int(np.sum((coord < 5) | (coord > 7))),
        fraction_6fold=float(np.sum(coord == 6)) / n_coord if n_coord else math.nan,
        topological_charge=int(np.sum(6 - coord)),
        area_fraction_hexagonal=f_hex,
        area_fraction_labyrinth=f_lab,
        area_fraction_flat=f_flat,
        hexagonal_share=share,
        **common,
    )


def classify(
    field_or_array,
    *,
    grid=None,
    spacing=None,
    radius=None,
    wavelength: float | None = None,
    flat_threshold: float | None = None,
) -> str:
    """Label of a wrinkling field: 'flat', 'hexagonal', 'labyrinth' or 'hybrid'.

    Same arguments as :func:`analyze` (see there and the module docstring for the
    decision rule).
    """
    return analyze(
        field_or_array,
        grid=grid,
        spacing=spacing,
        radius=radius,
        wavelength=wavelength,
        flat_threshold=flat_threshold,
    ).label


class MorphologyTracker(TrackerBase):
    """py-pde tracker recording the morphology of a run at its interrupts.

    ``history`` collects ``{"t": ..., **MorphologyResult.to_dict()}`` without the
    per-dimple lists; ``labels`` is the label sequence. Use it to watch hexagons
    nucleate or labyrinths form during a run, e.g.
    ``Controller(solver, t_range, tracker=[MorphologyTracker(params.wavelength)])``.

    Args:
        wavelength: expected wavelength (e.g. ``params.wavelength``); None: measured.
        interrupts: py-pde interrupt specification (default every 100 time units).
        flat_threshold: see :func:`analyze`.
    """

    name = "gsh_morphology"

    def __init__(self, wavelength=None, interrupts=100.0, *, flat_threshold=None):
        super().__init__(interrupts=interrupts)
        self.wavelength = wavelength
        self.flat_threshold = flat_threshold
        self.history: list[dict] = []

    @property
    def labels(self) -> list[str]:
        """The morphology labels in time order."""
        return [h["label"] for h in self.history]

    def handle(self, field, t: float) -> None:
        res = analyze(field, wavelength=self.wavelength, flat_threshold=self.flat_threshold)
        d = res.to_dict()
        for key in ("dimple_positions", "dimple_depths", "coordination"):
            d.pop(key, None)
        self.history.append({"t": float(t), **d})
