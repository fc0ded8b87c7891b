r"""Pictures of fields on curved surfaces as images: globe, equal-area map, surfaces of
revolution (torus, spheroid).

Each *view* precomputes, once, which point of the surface every pixel shows; a picture
of grid data is then the field evaluated at those points, coloured, shaded and
antialiased:

* :class:`GlobeView`: orthographic view of a sphere. Every pixel shows the
  band-limited field evaluated exactly at its point of the sphere (spectral
  interpolation, ``grid.interpolate_spectral``), so there are no facets; the rim is
  antialiased by the pixel's coverage of the disk.
* :class:`MollweideMap`: the equal-area (Mollweide) map of a sphere field, the same
  way. Unlike a latitude-longitude map it keeps areas, so polar dimples stay round
  enough to read as dimples and not as stripes.
* :class:`RevolutionView`: orthographic view of a surface of revolution (torus,
  spheroid), by tracing rays to the surface (per surface, :class:`Meridian`: sphere
  tracing on the torus, a closed form on a spheroid) on a supersampled pixel grid; the
  field is resampled spectrally (zero-padded FFT) on a fine grid and interpolated there
  (cubic).

Shading (:func:`shade`) is Lambertian with a soft highlight, from one light at the
upper left in front of the viewer; it darkens colours by at most ``1 - AMBIENT``.

Colours are the caller's: every view takes a matplotlib ``norm`` and ``cmap``
(:mod:`gsh_pypde.plotting` passes the paper's red-inward / blue-outward scale). Nothing
here draws a figure.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import fft as sfft
from scipy import ndimage

from .grids.surfaces import Spheroid, Torus
from .grids.views import grid_view

__all__ = [
    "AMBIENT",
    "GlobeView",
    "MERIDIANS",
    "LatLonSampler",
    "Meridian",
    "MollweideMap",
    "RevolutionView",
    "TorusView",
    "fourier_upsample",
    "meridian",
    "mollweide_forward",
    "shade",
    "sphere_trace",
    "view_basis",
]

#: Light direction in view coordinates (screen right, screen up, towards the viewer).
LIGHT = np.array([-0.45, 0.55, 0.70]) / math.sqrt(0.45**2 + 0.55**2 + 0.70**2)
#: Share of the colour kept where the light does not reach.
AMBIENT = 0.5
#: Strength and sharpness of the highlight.
SPECULAR, SHININESS = 0.12, 30.0


def view_basis(elev: float, azim: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors ``(right, up, towards viewer)`` of a view from elevation ``elev``
    above the x-y plane and azimuth ``azim`` from the x axis (degrees, as matplotlib)."""
    el, az = math.radians(elev), math.radians(azim)
    d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    e_r = np.array([-math.sin(az), math.cos(az), 0.0])
    e_u = np.cross(d, e_r)
    return e_r, e_u, d


def shade(rgb: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Lambert shading of colours ``rgb`` (..., 3) with unit normals in view coordinates."""
    ndotl = np.clip(normals @ LIGHT, 0.0, None)
    half = LIGHT + np.array([0.0, 0.0, 1.0])
    half /= np.linalg.norm(half)
    spec = SPECULAR * np.clip(normals @ half, 0.0, None) ** SHININESS
    factor = AMBIENT + (1.0 - AMBIENT) * ndotl
    return np.clip(rgb * factor[..., None] + spec[..., None], 0.0, 1.0)


def _check_npix(npix: Any, minimum: int = 16) -> int:
    if isinstance(npix, bool) or int(npix) != npix or npix < minimum:
        raise ValueError(f"npix = {npix!r} is out of range (allowed: integer npix >= {minimum})")
    return int(npix)


def _coverage(dist: np.ndarray, pixel: float) -> np.ndarray:
    """Share of a pixel inside a smooth edge, from the signed distance of its centre
    to the edge (positive inside) in picture units."""
    return np.clip(0.5 + dist / pixel, 0.0, 1.0)


def _colour(values: np.ndarray, norm: Any, cmap: Any) -> np.ndarray:
    return np.asarray(cmap(norm(values)))[..., :3]


class LatLonSampler:
    """Interpolation of data on a colatitude x longitude grid at (theta, phi) points.

    For sphere data that come without a spectral grid (arrays): cubic splines, periodic
    in phi, clamped at the first and last ring in theta. ``theta`` and ``phi`` must be
    increasing and evenly spaced (phi over the whole circle).
    """

    def __init__(self, theta: np.ndarray, phi: np.ndarray):
        self.theta = np.asarray(theta, dtype=float)
        self.phi = np.asarray(phi, dtype=float)
        if self.theta.size < 2 or self.phi.size < 4:
            raise ValueError("theta needs >= 2 and phi >= 4 points")

    def interpolate_spectral(self, data: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Values of ``data[j, k]`` (at theta_j, phi_k) at the (theta, phi) ``points``."""
        pts = np.asarray(points, dtype=float)
        dth = (self.theta[-1] - self.theta[0]) / (self.theta.size - 1)
        dph = 2 * np.pi / self.phi.size
        i = np.clip((pts[..., 0] - self.theta[0]) / dth, 0, self.theta.size - 1)
        j = np.mod(pts[..., 1] - self.phi[0], 2 * np.pi) / dph
        # wrap in phi by padding 3 columns each side, clamp in theta
        padded = np.concatenate([data[:, -3:], data, data[:, :3]], axis=1)
        return ndimage.map_coordinates(padded, [i, j + 3], order=3, mode="nearest")


class GlobeView:
    r"""Orthographic view of a field on a sphere.

    Args:
        grid: anything with ``interpolate_spectral(data, points)`` at (theta, phi)
            points, e.g. :class:`gsh_pypde.grids.SphereSurfaceGrid` (exact) or a
            :class:`LatLonSampler`.
        npix: pixels along each side of the square picture, >= 16.
        elev, azim: viewing direction in degrees (see :func:`view_basis`).

    The pixel at picture coordinates :math:`(x, y) \in [-1, 1]^2` (x to the right, y up)
    with :math:`x^2 + y^2 < 1` shows the sphere point
    :math:`p = x\,e_r + y\,e_u + \sqrt{1 - x^2 - y^2}\, d`, with :math:`d` the unit
    vector towards the viewer and :math:`e_r, e_u` the screen's right and up. The
    pixels that the rim cuts show the rim point in their direction, with the share of
    the pixel inside the disk as opacity.
    """

    def __init__(self, grid: Any, *, npix: int = 220, elev: float = 25.0, azim: float = 40.0):
        self.grid = grid
        self.npix = _check_npix(npix)
        self.extent = (-1.0, 1.0, -1.0, 1.0)
        e_r, e_u, d = view_basis(elev, azim)
        s = (np.arange(self.npix) + 0.5) / self.npix * 2.0 - 1.0
        x, y = np.meshgrid(s, s[::-1])  # row 0 is the top of the picture
        r = np.hypot(x, y)
        pixel = 2.0 / self.npix
        self.mask = r < 1.0  #: pixels whose centre lies on the sphere
        self.alpha = _coverage(1.0 - r, pixel)  #: opacity (coverage of the disk)
        self._drawn = self.alpha > 0
        scale = np.minimum(1.0, 1.0 / np.maximum(r[self._drawn], 1e-300))
        xs, ys = x[self._drawn] * scale, y[self._drawn] * scale
        zs = np.sqrt(np.clip(1.0 - xs * xs - ys * ys, 0.0, None))
        p = xs[:, None] * e_r + ys[:, None] * e_u + zs[:, None] * d
        theta = np.arccos(np.clip(p[:, 2], -1.0, 1.0))
        phi = np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * np.pi)
        self._points = np.stack([theta, phi], axis=-1)
        self._normals = np.stack([xs, ys, zs], axis=-1)  # unit sphere: normal = position
        inside = self.mask[self._drawn]
        self.points = self._points[inside]  #: (theta, phi) of the pixels in :attr:`mask`
        self.cartesian = p[inside]

    def _values(self, data: np.ndarray) -> np.ndarray:
        return self.grid.interpolate_spectral(np.asarray(data, float), self._points)

    def image(self, data: np.ndarray) -> np.ndarray:
        """Field values at the pixel centres inside the disk, NaN outside."""
        out = np.full(self.mask.shape, np.nan)
        vals = np.full(self._drawn.shape, np.nan)
        vals[self._drawn] = self._values(data)
        out[self.mask] = vals[self.mask]
        return out

    def rgba(self, data: np.ndarray, norm: Any, cmap: Any, *, shaded: bool = True) -> np.ndarray:
        """The picture: float RGBA of shape (npix, npix, 4), transparent outside."""
        out = np.zeros((*self.mask.shape, 4))
        rgb = _colour(self._values(data), norm, cmap)
        if shaded:
            rgb = shade(rgb, self._normals)
        out[self._drawn, :3] = rgb
        out[..., 3] = self.alpha
        return out


def mollweide_forward(lat: np.ndarray, lon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Mollweide coordinates of latitudes and longitudes (radians; ``lon`` in
    :math:`[-\pi, \pi]`): :math:`x = \frac{2\sqrt2}{\pi}\lambda\cos t`,
    :math:`y = \sqrt2 \sin t` with :math:`2t + \sin 2t = \pi\sin\varphi` (Newton)."""
    lat = np.asarray(lat, dtype=float)
    t = lat.copy()
    target = np.pi * np.sin(lat)
    for _ in range(60):
        f = 2 * t + np.sin(2 * t) - target
        df = 2 + 2 * np.cos(2 * t)
        step = np.where(df > 1e-12, f / np.where(df > 1e-12, df, 1.0), 0.0)
        t = t - step
        if np.all(np.abs(step) < 1e-14):
            break
    t = np.where(np.abs(lat) >= np.pi / 2, np.sign(lat) * np.pi / 2, t)
    return 2 * math.sqrt(2) / np.pi * np.asarray(lon, float) * np.cos(t), math.sqrt(2) * np.sin(t)


class MollweideMap:
    r"""Equal-area (Mollweide) map of a field on a sphere.

    Args:
        grid: as for :class:`GlobeView`.
        width: pixels across the map (the height is half of it), >= 32.
        central_longitude: longitude :math:`\varphi` at the centre of the map (degrees).

    Picture coordinates are the Mollweide :math:`x \in [-2\sqrt2, 2\sqrt2]`,
    :math:`y \in [-\sqrt2, \sqrt2]`; the pixel at (x, y) shows latitude
    :math:`\arcsin[(2t + \sin 2t)/\pi]` with :math:`t = \arcsin(y/\sqrt2)` and longitude
    :math:`\varphi_0 + \pi x/(2\sqrt2\cos t)` (the inverse of
    :func:`mollweide_forward`). Equal areas on the sphere cover equal areas of the map.
    """

    A, B = 2 * math.sqrt(2), math.sqrt(2)  #: half axes of the map's ellipse

    def __init__(self, grid: Any, *, width: int = 720, central_longitude: float = 180.0):
        self.grid = grid
        self.width = _check_npix(width, 32)
        self.height = self.width // 2
        self.central_longitude = float(central_longitude)
        self.extent = (-self.A, self.A, -self.B, self.B)
        x = (np.arange(self.width) + 0.5) / self.width * 2 * self.A - self.A
        y = self.B - (np.arange(self.height) + 0.5) / self.height * 2 * self.B
        X, Y = np.meshgrid(x, y)
        rho = np.hypot(X / self.A, Y / self.B)
        grad = np.hypot(X / self.A**2, Y / self.B**2) / np.maximum(rho, 1e-300)
        self.alpha = _coverage((1.0 - rho) / np.maximum(grad, 1e-300), 2 * self.A / self.width)
        self.mask = rho < 1.0
        self._drawn = self.alpha > 0
        scale = np.minimum(1.0, (1.0 - 1e-12) / np.maximum(rho[self._drawn], 1e-300))
        lat, lon = self.inverse(X[self._drawn] * scale, Y[self._drawn] * scale)
        theta = np.pi / 2 - lat
        phi = np.mod(lon + math.radians(self.central_longitude), 2 * np.pi)
        self._points = np.stack([theta, phi], axis=-1)

    @classmethod
    def inverse(cls, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latitude and longitude (radians, longitude from the centre) of map points."""
        t = np.arcsin(np.clip(y / cls.B, -1.0, 1.0))
        lat = np.arcsin(np.clip((2 * t + np.sin(2 * t)) / np.pi, -1.0, 1.0))
        cos_t = np.maximum(np.cos(t), 1e-300)
        lon = np.clip(np.pi * x / (cls.A * cos_t), -np.pi, np.pi)
        return lat, lon

    def forward(self, lat_deg: np.ndarray, lon_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map coordinates of latitudes and longitudes in degrees (longitude of the
        sphere, the map's centre at :attr:`central_longitude`)."""
        lon = np.mod(np.asarray(lon_deg, float) - self.central_longitude + 180.0, 360.0) - 180.0
        return mollweide_forward(np.radians(lat_deg), np.radians(lon))

    def image(self, data: np.ndarray) -> np.ndarray:
        """Field values at the pixel centres inside the ellipse, NaN outside."""
        out = np.full(self.mask.shape, np.nan)
        vals = np.full(self._drawn.shape, np.nan)
        vals[self._drawn] = self.grid.interpolate_spectral(np.asarray(data, float), self._points)
        out[self.mask] = vals[self.mask]
        return out

    def rgba(self, data: np.ndarray, norm: Any, cmap: Any) -> np.ndarray:
        """The map: float RGBA of shape (height, width, 4), transparent outside."""
        out = np.zeros((*self.mask.shape, 4))
        vals = self.grid.interpolate_spectral(np.asarray(data, float), self._points)
        out[self._drawn, :3] = _colour(vals, norm, cmap)
        out[..., 3] = self.alpha
        return out


def fourier_upsample(data: np.ndarray, factor: int) -> np.ndarray:
    """Periodic 2D data on a ``factor`` times finer grid by zero-padded FFT (exact
    trigonometric interpolation; the first fine point is the first coarse point)."""
    out = np.asarray(data, dtype=float)
    for axis in (0, 1):
        n = out.shape[axis]
        coef = sfft.rfft(out, axis=axis)
        if n % 2 == 0:  # split the Nyquist mode evenly between +k and -k
            idx = [slice(None)] * out.ndim
            idx[axis] = slice(-1, None)
            coef[tuple(idx)] *= 0.5
        pad = [(0, 0)] * out.ndim
        pad[axis] = (0, (factor * n) // 2 + 1 - coef.shape[axis])
        out = sfft.irfft(np.pad(coef, pad), n=factor * n, axis=axis) * factor
    return out


def sphere_trace(
    origin: np.ndarray,
    direction: np.ndarray,
    distance: Callable[[np.ndarray, np.ndarray], np.ndarray],
    radius: float,
    eps: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Sphere tracing of parallel rays ``origin + s direction``: (hit mask, hit points).

    ``distance(rho, z)`` is a signed distance bound to the surface (1-Lipschitz, so a ray
    may always advance by it); the rays start where they enter the sphere of ``radius``
    about the centre (``origin`` lies at distance ``3 radius`` from it, on the screen
    plane) and stop where they leave it; a ray hits when its bound is below ``eps``.
    """
    n = origin.shape[0]
    dist0 = 3 * radius
    # squared distance of each ray from the centre line (orthographic: all parallel)
    off2 = np.sum(origin * origin, axis=1) - dist0**2
    half = np.sqrt(np.clip(radius**2 - off2, 0.0, None))
    s, s_exit = dist0 - half, dist0 + half
    hit = np.zeros(n, dtype=bool)
    active = np.flatnonzero(off2 < radius**2)
    ox, oy, oz = (np.ascontiguousarray(origin[active, k]) for k in range(3))
    sa, se = s[active], s_exit[active]
    dx, dy, dz = direction
    for _ in range(200):
        if active.size == 0:
            break
        px, py, pz = ox + sa * dx, oy + sa * dy, oz + sa * dz
        dist = distance(np.sqrt(px * px + py * py), pz)
        done = dist < eps
        hit[active[done]] = True
        s[active[done]] = sa[done]
        keep = ~done & (sa + dist < se)
        active, sa, se = active[keep], (sa + dist)[keep], se[keep]
        ox, oy, oz = ox[keep], oy[keep], oz[keep]
    return hit, origin[hit] + s[hit, None] * direction


@dataclass(frozen=True)
class Meridian:
    r"""What the ray tracer needs of a surface of revolution about the z axis.

    Attributes:
        trace: ``trace(origin, direction)`` of parallel rays: (hit mask, first hit
            points) (e.g. :func:`sphere_trace`, or a closed form).
        angle: profile parameter :math:`\theta_2` of a surface point from
            :math:`(\rho, z)`, :math:`\rho = \sqrt{x^2 + y^2}` (on a doubled profile:
            the copy with :math:`r(\theta_2) \ge 0`).
        radius: radius of a sphere about the origin that holds the surface.
    """

    trace: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
    angle: Callable[[np.ndarray, np.ndarray], np.ndarray]
    radius: float


def _torus_meridian(s: Torus) -> Meridian:
    R1, R2 = float(s.R1), float(s.R2)

    def distance(rho: np.ndarray, z: np.ndarray) -> np.ndarray:
        return np.sqrt((rho - R1) ** 2 + z * z) - R2  # exact signed distance

    def trace(origin: np.ndarray, direction: np.ndarray):
        # a hit within 1e-4 R2 of the surface: far below a pixel
        return sphere_trace(origin, direction, distance, R1 + R2, 1e-4 * R2)

    return Meridian(
        trace=trace,
        angle=lambda rho, z: np.mod(np.arctan2(z, rho - R1), 2 * np.pi),
        radius=R1 + R2,
    )


def _spheroid_meridian(s: Spheroid) -> Meridian:
    A, C = float(s.A), float(s.C)
    scale = np.array([A, A, C])

    def trace(origin: np.ndarray, direction: np.ndarray):
        # |o' + t d'| = 1 in coordinates scaled by the axes: the nearer root
        o, d = origin / scale, np.asarray(direction) / scale
        a, b, c = d @ d, o @ d, np.sum(o * o, axis=1) - 1.0
        disc = b * b - a * c
        hit = disc >= 0
        t = (-b[hit] - np.sqrt(disc[hit])) / a
        return hit, origin[hit] + t[:, None] * direction

    return Meridian(
        trace=trace,
        angle=lambda rho, z: np.arctan2(rho / A, -z / C),  # r = A sin t, z = -C cos t
        radius=max(A, C),
    )


#: Surface classes the ray tracer knows (a subclass, e.g. Sphere, uses its parent's).
MERIDIANS: dict[type, Callable[[Any], Meridian]] = {
    Torus: _torus_meridian,
    Spheroid: _spheroid_meridian,
}


def meridian(surface: Any) -> Meridian:
    """The :class:`Meridian` of ``surface``; ValueError naming the known surfaces."""
    for cls, make in MERIDIANS.items():
        if isinstance(surface, cls):
            return make(surface)
    names = ", ".join(c.__name__ for c in MERIDIANS)
    raise ValueError(f"no 3D view of a {type(surface).__name__} surface (allowed: {names})")


class RevolutionView:
    """Orthographic view of a field on a surface of revolution, shaded and antialiased.

    Args:
        grid: a :class:`~gsh_pypde.grids.SurfaceOfRevolutionGrid` (axis z) on a surface
            in :data:`MERIDIANS`: a :class:`~gsh_pypde.grids.Torus` (theta2 = 0 the outer
            equator), a :class:`~gsh_pypde.grids.Spheroid` or a sphere.
        npix: pixels along the longer side of the picture, >= 16 (the other side
            follows the outline; :attr:`npix` is then the width, :attr:`height` the
            height).
        elev, azim: viewing direction in degrees; the default looks down at 45 deg, so
            that on a torus the inner (saddle) side of the far half of the ring is in view.
        supersample: rays per pixel along each side (antialiasing), >= 1.
        upsample: factor of the fine grid the field is resampled on, >= 1.

    Rays are traced to the surface as its :class:`Meridian` says (the torus by sphere
    tracing with its exact distance, a spheroid in closed form); a hit gives
    ``(theta1, theta2)``, and the outward normal of the profile there
    (:meth:`~gsh_pypde.grids.SurfaceOfRevolution.normal`) shades it.
    """

    def __init__(
        self,
        grid: Any,
        *,
        npix: int = 400,
        elev: float = 45.0,
        azim: float = -60.0,
        supersample: int = 2,
        upsample: int = 4,
    ):
        if grid_view(grid) != "revolution":
            raise ValueError(
                f"RevolutionView needs a SurfaceOfRevolutionGrid, got {type(grid).__name__}"
            )
        surface = grid.surface
        self.meridian = meridian(surface)
        self.grid, self.npix = grid, _check_npix(npix)
        self.ss, self.upsample = int(supersample), int(upsample)
        if self.ss < 1 or self.upsample < 1:
            raise ValueError("supersample and upsample must be integers >= 1")
        e_r, e_u, d = view_basis(elev, azim)
        X, Y = self._screen(surface, e_r, e_u)
        r_b = self.meridian.radius
        origin = X[..., None] * e_r + Y[..., None] * e_u + 3 * r_b * d
        hit, p = self.meridian.trace(origin.reshape(-1, 3), -d)
        self.hit = hit.reshape(X.shape)  #: which sub-pixel rays meet the surface
        self.cartesian = p  #: where they meet it (x, y, z)
        theta1 = np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * np.pi)
        theta2 = self.meridian.angle(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
        self.points = np.stack([theta1, theta2], axis=-1)  #: (theta1, theta2) of the hits
        n = surface.normal(theta1, theta2)
        self._normals = np.stack([n @ e_r, n @ e_u, n @ d], axis=-1)
        (d1, d2) = grid.discretization
        o1, o2 = grid.axes_coords[0][0], grid.axes_coords[1][0]
        self._index = [(theta1 - o1) / d1 * self.upsample, (theta2 - o2) / d2 * self.upsample]

    def _screen(self, surface: Any, e_r: np.ndarray, e_u: np.ndarray):
        """Sub-pixel centres (X, Y) on the screen; sets extent and height."""
        # the outline of the surface on the screen, with 3 % room
        t1, t2 = np.meshgrid(np.linspace(0, 2 * np.pi, 181), np.linspace(0, 2 * np.pi, 121))
        pts = surface.embedding(t1, t2).reshape(-1, 3)
        half_w = 1.03 * np.max(np.abs(pts @ e_r))
        half_h = 1.03 * np.max(np.abs(pts @ e_u))
        if half_h > half_w:  # a tall body: npix rows, fewer columns
            self.npix, self.height = max(8, round(self.npix * half_w / half_h)), self.npix
        else:
            self.height = max(8, round(self.npix * half_h / half_w))
        self.extent = (-half_w, half_w, -half_h, half_h)
        nx, ny = self.npix * self.ss, self.height * self.ss
        x = ((np.arange(nx) + 0.5) / nx * 2 - 1) * half_w
        y = (1 - (np.arange(ny) + 0.5) / ny * 2) * half_h
        return np.meshgrid(x, y)

    def _values(self, data: np.ndarray) -> np.ndarray:
        fine = fourier_upsample(data, self.upsample)
        return ndimage.map_coordinates(fine, self._index, order=3, mode="grid-wrap")

    def _pool(self, arr: np.ndarray) -> np.ndarray:
        """Mean over each pixel's ss x ss sub-pixels."""
        ss = self.ss
        return arr.reshape(self.height, ss, self.npix, ss, *arr.shape[2:]).mean(axis=(1, 3))

    def image(self, data: np.ndarray) -> np.ndarray:
        """Field values per pixel (mean over its rays that meet the surface), NaN where none."""
        vals = np.zeros(self.hit.shape)
        vals[self.hit] = self._values(data)
        cover = self._pool(self.hit.astype(float))
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(cover > 0, self._pool(vals) / cover, np.nan)

    def rgba(self, data: np.ndarray, norm: Any, cmap: Any, *, shaded: bool = True) -> np.ndarray:
        """The picture: float RGBA of shape (height, npix, 4), transparent outside."""
        rgb = _colour(self._values(data), norm, cmap)
        if shaded:
            rgb = shade(rgb, self._normals)
        sub = np.zeros((*self.hit.shape, 3))
        sub[self.hit] = rgb
        cover = self._pool(self.hit.astype(float))
        out = np.zeros((self.height, self.npix, 4))
        with np.errstate(invalid="ignore", divide="ignore"):
            out[..., :3] = np.where(cover[..., None] > 0, self._pool(sub) / cover[..., None], 0)
        out[..., 3] = cover
        return out


#: The view of a torus (kept under its first name).
TorusView = RevolutionView
