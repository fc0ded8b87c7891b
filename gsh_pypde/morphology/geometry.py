"""Geometry adapters of the morphology analysis: periodic planar patch and sphere surface.

Each adapter offers the same operations on its grid (weights, dominant wavelength,
local minima, sub-grid refinement, ring sampling, neighbour search, smoothing, the local
extremes of the amplitude envelope, Delaunay coordination), so that the detection code
is written once.
"""

from __future__ import annotations

import functools
import math

import ducc0
import numpy as np
from scipy import ndimage, spatial

from ..grids.views import grid_view
from ..tools.validation import check_positive
from .result import RING_POINTS

__all__ = ["prepare"]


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

    def envelope(self, a, radius):
        """Local (min, max) of a over the periodic square of half-width radius."""
        size = [
            min(2 * math.ceil(radius / d) + 1, n) for d, n in zip(self.d, self.shape, strict=True)
        ]
        lo = ndimage.minimum_filter(a, size=size, mode="wrap")
        return lo, ndimage.maximum_filter(a, size=size, mode="wrap")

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

    def envelope(self, a, radius):
        """Local (min, max) of a over the geodesic box of half-width radius: on each
        ring the azimuths within arc length radius, over the rings within radius (padded
        across the poles)."""
        nlat, nphi = self.shape
        half = np.ceil(radius / (self.R * np.maximum(np.sin(self.theta), 1e-12) * self.dph))
        p = min(nlat, math.ceil(radius / (self.R * self.dth)))
        out = []
        for filt, full in ((ndimage.minimum_filter1d, np.min), (ndimage.maximum_filter1d, np.max)):
            b = np.empty_like(a)
            for j, h in enumerate(half):
                if 2 * h + 1 >= nphi:
                    b[j] = full(a[j])
                else:
                    b[j] = filt(a[j], int(2 * h + 1), mode="wrap")
            b = self.pad(b, p)[:, 1:-1] if p > 0 else b
            out.append(filt(b, 2 * p + 1, axis=0, mode="nearest")[p : p + nlat])
        return out[0], out[1]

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
def prepare(obj, grid, spacing, radius):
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
        view = grid_view(grid)
        if view == "sphere":
            theta = np.asarray(grid.axes_coords[0], dtype=float)
            phi = np.asarray(grid.axes_coords[1], dtype=float)
            expected = (np.arange(len(theta)) + 0.5) * np.pi / len(theta)
            if not np.allclose(theta, expected, rtol=0, atol=1e-9):
                raise ValueError("the sphere grid must have cell-centred colatitudes in (0, pi)")
            radius = check_positive("radius", grid.radius)
            return data, _Sphere(data.shape, radius, phi0=phi[0])
        if view == "planar":
            if not all(grid.periodic):
                raise ValueError(
                    "only periodic Cartesian grids are supported (the spectrum, the "
                    "dimple neighbourhoods and the Delaunay images assume periodicity)"
                )
            origin = [b[0] for b in grid.axes_bounds]
            return data, _Plane(data.shape, grid.discretization, origin)
        raise ValueError(
            f"unsupported grid {type(grid).__name__} (a {view!r} grid) for this analysis: "
            "expected a periodic 2D CartesianGrid or a SphereSurfaceGrid"
        )

    if spacing is not None and radius is not None:
        raise ValueError("give spacing (planar patch) or radius (sphere), not both")
    if spacing is not None:
        sp = np.broadcast_to(np.asarray(spacing, dtype=float), (2,))
        return data, _Plane(data.shape, [check_positive("spacing", s) for s in sp])
    if radius is not None:
        return data, _Sphere(data.shape, check_positive("radius", radius))
    raise ValueError(
        "a plain array needs spacing=dx (periodic planar patch) or radius=R "
        "((theta, phi) grid on a sphere)"
    )
