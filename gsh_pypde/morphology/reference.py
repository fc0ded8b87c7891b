r"""Reference fields of known morphology, to validate the labels of :func:`~.analyze`.

Each generator returns a :class:`ReferenceField`: a py-pde ScalarField (on a periodic
CartesianGrid, a :class:`~gsh_pypde.grids.SphereSurfaceGrid` or an icosphere
:class:`~gsh_pypde.grids.MeshGrid`) with the label it must get and the hexagonal share
of its wrinkled area. The fields:

* **hexagons**: on the plane the ideal lattice of SI Eq. 71,
  :math:`u = -[\cos kx + 2\cos(kx/2)\cos(\sqrt3 ky/2)]` (dimples of depth 3, ridges of
  height 3/2) on a commensurate patch :math:`2n\lambda \times 2m\lambda/\sqrt3`; on the
  sphere and the mesh Gaussian dimples (width :math:`\lambda/4` on the spectral sphere,
  :math:`0.2\lambda` on the mesh) at the sites of a geodesic icosphere whose spacing is
  closest to the lattice's :math:`2\lambda/\sqrt3`: exactly twelve 5-fold sites;
* **stripes**: :math:`\cos kx` on the plane; rings of latitude :math:`\cos(kR\theta)`
  on the sphere and the mesh (a target at each pole);
* **labyrinth**: the soft sign :math:`\tanh(3\psi/\sigma_\psi)` of a random
  superposition :math:`\psi` of the modes with :math:`|k| = k_c` (plane: the periodic
  modes within half a mode spacing; sphere and mesh: degrees :math:`l_c \pm 1`),
  smoothed by a Gaussian of width :math:`\lambda/8`: ridges and valleys of uniform
  height, like a relaxed Swift-Hohenberg labyrinth;
* **mixtures**: hexagons on a known share of the area and stripes on the rest, joined
  by a :math:`\tanh` blend of width :math:`\lambda/2`: on the plane a band of hexagons
  across the patch (stripes normal to the walls), on the sphere and the mesh the
  northern hemisphere (the rings of latitude run along the wall).
  ``stripe_depth`` is the stripes' depth as a fraction of the dimples' (1: equal
  depths; 0.3: weak stripes beside deep dimples, the case where a threshold taken from
  the deepest dimple anywhere reads the whole surface as hexagonal);
* :func:`rounded_cube`: a superellipsoid :math:`x^4 + y^4 + z^4 = a^4` as a mesh
  (quadric-fit curvature), with deep dimples along its curved edges and corners and
  weak stripes (0.3 of the dimple depth) on its flat faces.

The expected hexagonal share of a mixture is the share of the area on the hexagonal
side of the blend's midline; the measured one differs by the width of the wall region
(about one wavelength per wall, see :mod:`gsh_pypde.morphology`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import ducc0
import numpy as np
import pde

from ..grids.mesh import MeshGrid, icosphere
from ..grids.mesh_shapes import geodesic_sphere
from ..grids.sphere import SphereSurfaceGrid
from ..tools.validation import check_positive, check_range
from .mesh import heat_smoother

__all__ = [
    "ReferenceField",
    "mesh_sphere_reference",
    "planar_reference",
    "rounded_cube",
    "sphere_reference",
]

KINDS = ("hexagons", "stripes", "labyrinth", "mixture")
#: soft-sign sharpness and smoothing width / wavelength of the labyrinths
SHARPNESS = 3.0
LABYRINTH_SMOOTH = 1 / 8
#: blend width / wavelength of the mixtures
BLEND = 0.5
#: rounded cube: the faces are where max|x_i| / a exceeds this
FACE_RATIO = 0.97
#: dimple depth of the Eq. 71 lattice (amplitude 1)
EQ71_DEPTH = 3.0


@dataclass(frozen=True)
class ReferenceField:
    """A field of known morphology.

    Attributes:
        field: the ScalarField.
        label: the label it must get.
        hexagonal_share: expected hexagonal share of the wrinkled area.
        wavelength: its wavelength.
        n_sites: number of dimples (None where not fixed, e.g. mixtures).
    """

    field: pde.ScalarField
    label: str
    hexagonal_share: float
    wavelength: float
    n_sites: int | None = None


def _share_label(share: float) -> str:
    return "hexagonal" if share >= 0.8 else ("labyrinth" if share <= 0.2 else "hybrid")


def _check(kind: str, wavelength: float, stripe_depth: float, hexagonal_fraction: float):
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    check_positive("wavelength", wavelength)
    check_range("stripe_depth", stripe_depth, lo=0.0, hi=10.0, lo_open=True, hi_open=False)
    check_range("hexagonal_fraction", hexagonal_fraction, lo=0.0, hi=1.0)


def _blend(s: np.ndarray, width: float) -> np.ndarray:
    """0 -> 1 across s = 0 (tanh of width `width`)."""
    return 0.5 * (1 + np.tanh(s / width))


# ------------------------------------------------------------------------------- plane
def planar_reference(
    kind: str,
    *,
    wavelength: float = 9.0,
    cells: tuple[int, int] = (8, 14),
    points_per_wavelength: int = 8,
    hexagonal_fraction: float = 0.5,
    stripe_depth: float = 0.75,
    seed: int = 0,
) -> ReferenceField:
    """A planar reference field (module docstring) on the commensurate periodic patch of
    ``cells = (n, m)`` rectangular hexagon cells, ``2 n m`` dimples.

    ``hexagonal_fraction`` and ``stripe_depth`` apply to ``kind="mixture"`` (the default
    depth 0.75 gives the stripes the lattice's peak-to-peak amplitude 4.5).
    """
    _check(kind, wavelength, stripe_depth, hexagonal_fraction)
    n, m = cells
    k = 2 * math.pi / wavelength
    L = (2 * n * wavelength, 2 * m * wavelength / math.sqrt(3))
    shape = tuple(max(8, round(points_per_wavelength * s / wavelength)) for s in L)
    grid = pde.CartesianGrid([[0, L[0]], [0, L[1]]], shape, periodic=True)
    X, Y = np.meshgrid(*grid.axes_coords, indexing="ij")
    hexa = -(np.cos(k * X) + 2 * np.cos(k * X / 2) * np.cos(math.sqrt(3) * k * Y / 2))
    stripes = np.cos(k * X)
    if kind == "hexagons":
        return ReferenceField(pde.ScalarField(grid, hexa), "hexagonal", 1.0, wavelength, 2 * n * m)
    if kind == "stripes":
        return ReferenceField(pde.ScalarField(grid, stripes), "labyrinth", 0.0, wavelength, 0)
    if kind == "labyrinth":
        kk = np.hypot(*np.meshgrid(*(2 * np.pi * np.fft.fftfreq(s, d) for s, d in
                                     zip(shape, grid.discretization, strict=True)),
                                   indexing="ij"))  # fmt: skip
        ring = np.abs(kk - k) < np.pi / max(L)
        rng = np.random.default_rng(seed)
        noise = rng.standard_normal(kk.shape) + 1j * rng.standard_normal(kk.shape)
        psi = np.fft.ifft2(np.where(ring, noise, 0)).real
        u = np.tanh(SHARPNESS * psi / psi.std())
        u = np.fft.ifft2(np.fft.fft2(u) * np.exp(-0.5 * (LABYRINTH_SMOOTH * wavelength * kk) ** 2))
        return ReferenceField(pde.ScalarField(grid, u.real), "labyrinth", 0.0, wavelength)
    lo, hi = 0.5 * L[0] * (1 - hexagonal_fraction), 0.5 * L[0] * (1 + hexagonal_fraction)
    width = BLEND * wavelength
    w = _blend(X - lo, width) - _blend(X - hi, width)
    u = w * hexa + (1 - w) * stripe_depth * EQ71_DEPTH * stripes
    share = hexagonal_fraction
    return ReferenceField(pde.ScalarField(grid, u), _share_label(share), share, wavelength)


# ------------------------------------------------------------------------------ sphere
def lattice_frequency(radius: float, wavelength: float) -> int:
    """Frequency n of the icosphere (``10 n^2 + 2`` sites) whose site density is closest
    to a hexagonal lattice of spacing ``2 wavelength / sqrt3`` on the sphere."""
    sites = 4 * math.pi * radius**2 / (2 * wavelength**2 / math.sqrt(3))
    return max(1, round(math.sqrt(max(sites - 2, 10) / 10)))


def _gaussian_dimples(xyz: np.ndarray, sites: np.ndarray, width: float) -> np.ndarray:
    """-sum of Gaussians of the chord distance to the sites; xyz (..., 3)."""
    flat = xyz.reshape(-1, 3)
    u = np.zeros(len(flat))
    for start in range(0, len(sites), 64):  # bounded memory
        d2 = ((flat[:, None, :] - sites[None, start : start + 64]) ** 2).sum(-1)
        u -= np.exp(-d2 / (2 * width**2)).sum(axis=1)
    return u.reshape(xyz.shape[:-1])


def _random_band(radius, wavelength, theta, phi, seed) -> np.ndarray:
    """Random superposition of the spherical harmonics of degree l_c +- 1 at points."""
    lc = max(2, round(math.sqrt((2 * math.pi * radius / wavelength) ** 2 + 0.25) - 0.5))
    lmax = lc + 1
    ls = np.concatenate([np.arange(m, lmax + 1) for m in range(lmax + 1)])
    ms = np.concatenate([np.full(lmax + 1 - m, m) for m in range(lmax + 1)])
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal(ls.size) + 1j * np.where(ms > 0, rng.standard_normal(ls.size), 0)
    alm = np.where(np.abs(ls - lc) <= 1, noise, 0).astype(np.complex128)
    loc = np.ascontiguousarray(np.column_stack([theta.ravel(), phi.ravel()]), dtype=np.float64)
    kw = dict(spin=0, lmax=lmax, epsilon=1e-10, nthreads=1)
    out = ducc0.sht.synthesis_general(alm=alm[None], loc=loc, **kw)[0]
    return out.reshape(theta.shape)


def _surface_fields(kind, radius, wavelength, theta, xyz, width, stripe_depth, seed, phi):
    """(u before any smoothing, label, share, sites) of a sphere-like reference field."""
    k = 2 * math.pi / wavelength
    stripes = np.cos(k * radius * theta)
    if kind == "stripes":
        return stripes, "labyrinth", 0.0, 0
    if kind == "labyrinth":
        psi = _random_band(radius, wavelength, theta, phi, seed)
        return np.tanh(SHARPNESS * psi / psi.std()), "labyrinth", 0.0, None
    sites = geodesic_sphere(lattice_frequency(radius, wavelength))[0] * radius
    hexa = _gaussian_dimples(xyz, sites, width)
    if kind == "hexagons":
        return hexa, "hexagonal", 1.0, len(sites)
    w = _blend(radius * (0.5 * np.pi - theta), BLEND * wavelength)  # north: hexagons
    depth = float(-hexa.min())
    return w * hexa + (1 - w) * stripe_depth * depth * stripes, "hybrid", 0.5, None


def sphere_reference(
    kind: str,
    *,
    radius: float = 40.0,
    wavelength: float = 9.0,
    points_per_wavelength: float = 8.0,
    stripe_depth: float = 1.0,
    seed: int = 0,
) -> ReferenceField:
    """A reference field on a :class:`~gsh_pypde.grids.SphereSurfaceGrid` (module
    docstring); ``lmax`` gives ``points_per_wavelength`` along the equator."""
    _check(kind, wavelength, stripe_depth, 0.5)
    check_positive("radius", radius)
    lmax = max(8, math.ceil(points_per_wavelength * math.pi * radius / wavelength) - 1)
    grid = SphereSurfaceGrid(radius, lmax)
    TH, PH = np.meshgrid(*grid.axes_coords, indexing="ij")
    xyz = radius * np.stack([np.sin(TH) * np.cos(PH), np.sin(TH) * np.sin(PH), np.cos(TH)], -1)
    u, label, share, n = _surface_fields(
        kind, radius, wavelength, TH, xyz, wavelength / 4, stripe_depth, seed, PH
    )
    if kind == "labyrinth":  # Gaussian smoothing in the spectrum
        ell = grid.sht.ell
        damp = np.exp(-0.5 * ell * (ell + 1) * (LABYRINTH_SMOOTH * wavelength / radius) ** 2)
        u = grid.sht.synthesis(grid.sht.analysis(u) * damp)
    return ReferenceField(pde.ScalarField(grid, u), label, share, wavelength, n)


def mesh_sphere_reference(
    kind: str,
    *,
    radius: float = 40.0,
    wavelength: float = 9.0,
    vertices_per_wavelength: float = 6.0,
    stripe_depth: float = 1.0,
    seed: int = 0,
) -> ReferenceField:
    """A reference field on an icosphere :class:`~gsh_pypde.grids.MeshGrid` (module
    docstring)."""
    _check(kind, wavelength, stripe_depth, 0.5)
    check_positive("radius", radius)
    grid = icosphere(radius, wavelength=wavelength, vertices_per_wavelength=vertices_per_wavelength)
    x = grid.vertices
    theta = np.arccos(np.clip(x[:, 2] / np.linalg.norm(x, axis=1), -1.0, 1.0))
    phi = np.mod(np.arctan2(x[:, 1], x[:, 0]), 2 * np.pi)
    xyz = radius * x / np.linalg.norm(x, axis=1)[:, None]
    u, label, share, n = _surface_fields(
        kind, radius, wavelength, theta, xyz, 0.2 * wavelength, stripe_depth, seed, phi
    )
    if kind == "labyrinth":
        u = heat_smoother(grid, LABYRINTH_SMOOTH * wavelength)(u)
    return ReferenceField(pde.ScalarField(grid, u), label, share, wavelength, n)


def rounded_cube(
    half_width: float = 30.0,
    *,
    wavelength: float = 9.0,
    vertices_per_wavelength: float = 6.0,
    stripe_depth: float = 0.3,
) -> ReferenceField:
    r"""Deep dimples on the curved edges and corners of the superellipsoid
    :math:`x^4 + y^4 + z^4 = a^4`, weak stripes on its flat faces (module docstring).

    The mesh is an icosphere projected radially onto the surface (its edges are at most
    ``wavelength / vertices_per_wavelength`` long at the corners, where the projection
    stretches most). A point belongs to the faces where ``max|x_i| / a > 0.97``
    (the flat middle of each face), blended over 0.02 of that ratio; the dimples reach
    into the flatter half of the surface by ``|H|`` (the low-``|H|`` region of the mesh
    analysis), so that region holds deep dimples and weak stripes side by side.
    The expected share is that of the blend's midline, measured on the mesh.
    """
    a = check_positive("half_width", half_width)
    check_positive("wavelength", wavelength)
    corner = a * 3**0.25  # radius of the corners, where the projection stretches most
    freq = math.ceil(1.1 * 1.2 * corner / (wavelength / vertices_per_wavelength))
    verts, faces = geodesic_sphere(freq)
    scale = a / np.sum(np.abs(verts) ** 4, axis=1) ** 0.25
    x = verts * scale[:, None]
    grid = MeshGrid.from_arrays(x, faces)
    k = 2 * math.pi / wavelength
    axis = np.argmax(np.abs(x), axis=1)
    along = x[np.arange(len(x)), (axis + 1) % 3]  # stripes across each face
    stripes = np.cos(k * along)
    sites = geodesic_sphere(lattice_frequency(a * 1.1, wavelength))[0]
    sites = sites * (a / np.sum(np.abs(sites) ** 4, axis=1) ** 0.25)[:, None]
    hexa = _gaussian_dimples(x, sites, 0.2 * wavelength)
    ratio = np.max(np.abs(x), axis=1) / a
    w = _blend(ratio - FACE_RATIO, 0.02)  # 1 on the faces
    u = (1 - w) * hexa + w * stripe_depth * float(-hexa.min()) * stripes
    m = grid.vertex_weights
    share = float(np.sum(m[ratio < FACE_RATIO]) / np.sum(m))
    return ReferenceField(pde.ScalarField(grid, u), _share_label(share), share, wavelength)
