r"""Analytic closed surfaces as triangle meshes, with their exact normals and curvature.

Each shape generates a closed, consistently (outward) oriented triangle mesh of a given
target edge length and evaluates, at any point on the surface, the outward unit normal
and the curvature tensor in embedding coordinates,

.. math::
    \mathsf b = b^{\alpha\beta}\, \partial_\alpha\Theta \otimes \partial_\beta\Theta
    = -\nabla_s n,

a symmetric 3x3 matrix acting on the tangent plane (``b @ n = 0``), with the paper's sign
(outward normal, :math:`\mathsf b = -P/R` on a sphere of radius R, P the tangent
projector). For an implicit surface :math:`\phi(x) = 0` with :math:`\nabla\phi` outward,
:math:`\mathsf b = -P\, \mathrm{Hess}\,\phi\, P / |\nabla\phi|` (:func:`implicit_curvature`).

Shapes (lengths in film thickness h):

* :class:`Icosphere`: sphere of radius R; geodesic (class I) subdivision of the
  icosahedron with frequency n, ``10 n^2 + 2`` vertices, projected radially.
* :class:`Ellipsoid`: :math:`x^2/A^2 + y^2/B^2 + z^2/C^2 = 1` (spheroid if two axes are
  equal): the icosphere of the same frequency scaled by (A, B, C). Its triangles are
  stretched by the axis ratios (2:1 at the equator of a 2:1 spheroid).
* :class:`RingSpheroid`: the spheroid (A, A, C) meshed like the torus: rings at equal arc
  length along the profile, one vertex at each pole, so that edges are about the same
  length everywhere (the scaled icosphere of a 2:1 spheroid needs 2.3 times as many
  vertices for the same longest edges).
* :class:`Torus`: :math:`(\sqrt{x^2+y^2} - R_1)^2 + z^2 = R_2^2`, rings of vertices along
  the tube, each ring with about :math:`2\pi r / \ell` vertices (r its distance from the
  axis, :math:`\ell` the edge length), neighbouring rings zipped by angle.
* :class:`Capsule`: a cylinder of radius r and length L along z, closed by hemispheres;
  meshed like the torus (rings along the profile, one vertex at each pole). Its
  curvature jumps at the two seams :math:`|z| = L/2` (the surface is only C^1); a point
  on a seam gets the mean of the two one-sided tensors.

``state`` holds the class name and the constructor arguments, which is all that is needed
to rebuild the mesh bit for bit (:func:`shape_from_state`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial import ConvexHull

from ..tools.validation import check_int, check_positive

if TYPE_CHECKING:
    from numpy.typing import NDArray

    Mesh = tuple[NDArray[np.float64], NDArray[np.int64]]


def _frequency(value: Any) -> int:
    return check_int("frequency", value, minimum=1)


# -- curvature helpers ----------------------------------------------------------------------


def tangent_projector(normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """:math:`P = I - n n^T` for unit normals of shape ``(n, 3)``: shape ``(n, 3, 3)``."""
    return np.eye(3) - normals[:, :, None] * normals[:, None, :]


def implicit_curvature(
    grad: NDArray[np.float64], hess: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Outward normal and :math:`\mathsf b = -P\,\mathrm{Hess}\,\phi\,P/|\nabla\phi|`.

    Args:
        grad: :math:`\nabla\phi` (pointing outward), shape ``(n, 3)``
        hess: :math:`\mathrm{Hess}\,\phi`, shape ``(n, 3, 3)``
    """
    norm = np.linalg.norm(grad, axis=1)
    normal = grad / norm[:, None]
    proj = tangent_projector(normal)
    curv = -np.einsum("nij,njk,nkl->nil", proj, hess, proj) / norm[:, None, None]
    return normal, 0.5 * (curv + np.swapaxes(curv, 1, 2))


def orient_outward(
    vertices: NDArray[np.float64], faces: NDArray[np.int64], normal_fn
) -> NDArray[np.int64]:
    """Flip every face whose geometric normal points against ``normal_fn(centroid)``."""
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flip = np.einsum("ij,ij->i", cross, normal_fn(tri.mean(axis=1))) < 0
    out = faces.copy()
    out[flip] = out[flip][:, ::-1]
    return out


# -- icosphere ------------------------------------------------------------------------------


def _icosahedron() -> Mesh:
    phi = (1 + math.sqrt(5)) / 2
    pts = []
    for s1 in (-1, 1):
        for s2 in (-phi, phi):
            pts += [(0, s1, s2), (s1, s2, 0), (s2, 0, s1)]
    verts = np.array(pts, dtype=float)
    verts /= np.linalg.norm(verts, axis=1)[:, None]
    faces = orient_outward(verts, ConvexHull(verts).simplices.astype(np.int64), lambda x: x)
    # canonical order (independent of qhull's): each face from its smallest id, rows sorted
    faces = np.array([np.roll(f, -int(np.argmin(f))) for f in faces])
    return verts, faces[np.lexsort(faces.T[::-1])]


def _edge_table(faces: NDArray[np.int64]) -> dict[tuple[int, int], int]:
    edges = sorted(
        {tuple(sorted((int(f[i]), int(f[(i + 1) % 3])))) for f in faces for i in range(3)}
    )
    return {e: k for k, e in enumerate(edges)}


def geodesic_sphere(frequency: int) -> Mesh:
    """Unit sphere: class I geodesic subdivision of the icosahedron, ``10 n^2 + 2`` vertices.

    Every icosahedron edge carries ``n - 1`` new points, computed from its endpoints in a
    fixed order so that the faces sharing it share them exactly (no merging by
    tolerance); points are projected radially onto the sphere.
    """
    n = _frequency(frequency)
    ico_v, ico_f = _icosahedron()
    edges = _edge_table(ico_f)
    t = np.arange(1, n)[:, None] / n
    pts = [ico_v]
    for lo, hi in edges:
        pts.append((1 - t) * ico_v[lo] + t * ico_v[hi])
    n_edge_pts = 12 + len(edges) * (n - 1)
    ii, jj = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    inner = (ii > 0) & (jj > 0) & (ii + jj < n)
    ii_in, jj_in = ii[inner], jj[inner]
    faces = []
    offset = n_edge_pts
    for A, B, C in ico_f:
        index = np.full((n + 1, n + 1), -1, dtype=np.int64)
        kk = n - ii_in - jj_in
        pts.append(
            (kk[:, None] * ico_v[A] + ii_in[:, None] * ico_v[B] + jj_in[:, None] * ico_v[C]) / n
        )
        index[ii_in, jj_in] = offset + np.arange(ii_in.size)
        offset += ii_in.size
        index[0, 0], index[n, 0], index[0, n] = A, B, C
        for (p, q), steps in (
            ((A, B), lambda s: (s, 0)),
            ((A, C), lambda s: (0, s)),
            ((B, C), lambda s: (n - s, s)),
        ):
            k = edges[(min(p, q), max(p, q))]
            for s in range(1, n):
                tt = s if p < q else n - s  # steps from the lower-numbered endpoint
                index[steps(s)] = 12 + k * (n - 1) + tt - 1
        faces.append(_grid_triangles(index, n))
    verts = np.concatenate(pts)
    verts /= np.linalg.norm(verts, axis=1)[:, None]
    return verts, np.concatenate(faces)


def _grid_triangles(index: NDArray[np.int64], n: int) -> NDArray[np.int64]:
    """Triangles of the barycentric grid ``index[i, j]``, i + j <= n, oriented like (A, B, C)."""
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    up = ii + jj < n
    down = ii + jj < n - 1
    tri_up = np.stack([index[ii, jj], index[ii + 1, jj], index[ii, jj + 1]], axis=-1)[up]
    iu, ju = ii[down], jj[down]
    tri_dn = np.stack([index[iu + 1, ju], index[iu + 1, ju + 1], index[iu, ju + 1]], axis=-1)
    return np.concatenate([tri_up, tri_dn])


class Shape:
    """An analytic closed surface (base class): mesh generation, normals, curvature."""

    def mesh(self) -> Mesh:
        """``(vertices, faces)`` with outward orientation."""
        raise NotImplementedError

    def normal(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Outward unit normals at points on the surface, shape ``(n, 3)``."""
        return self.curvature(points)[0]

    def curvature(self, points) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Outward normals ``(n, 3)`` and curvature tensors ``b`` ``(n, 3, 3)`` at `points`."""
        raise NotImplementedError

    @property
    def area(self) -> float:
        """float: exact surface area"""
        raise NotImplementedError

    @property
    def state(self) -> dict[str, Any]:
        """dict: class name and constructor arguments"""
        raise NotImplementedError

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.state.items() if k != "class")
        return f"{self.__class__.__name__}({args})"

    def __eq__(self, other) -> bool:
        return isinstance(other, Shape) and self.state == other.state

    def __hash__(self) -> int:
        return hash(tuple(sorted(self.state.items())))


def frequency_for_edge(edge_length: float, scale: float) -> int:
    """Icosphere frequency whose mean edge on a sphere of radius `scale` is <= `edge_length`.

    The mean edge of the frequency-n geodesic unit sphere is ``c_n / n`` with c_n from
    1.0515 (n = 1) through 1.193 (n = 4) to 1.203 (n >= 16, measured).
    """
    return max(1, math.ceil(1.2031 * scale / check_positive("edge_length", edge_length)))


class Icosphere(Shape):
    """Sphere of `radius` R meshed as a frequency-`frequency` geodesic icosphere.

    ``subdivisions`` (repeated halving, frequency ``2**subdivisions``) and
    ``edge_length`` (mean edge length) are alternatives to ``frequency`` in
    :meth:`build`.
    """

    def __init__(self, radius: float, frequency: int):
        self.radius = check_positive("radius", radius)
        self.frequency = _frequency(frequency)

    @classmethod
    def build(cls, radius, subdivisions=None, *, frequency=None, edge_length=None) -> Icosphere:
        """From exactly one of `subdivisions`, `frequency` or `edge_length`."""
        given = [x is not None for x in (subdivisions, frequency, edge_length)]
        if sum(given) != 1:
            raise ValueError("give exactly one of subdivisions, frequency or edge_length")
        if subdivisions is not None:
            if isinstance(subdivisions, bool) or not isinstance(subdivisions, (int, np.integer)):
                raise ValueError(f"`subdivisions` must be an integer >= 0, got {subdivisions!r}")
            if not 0 <= subdivisions <= 10:
                raise ValueError(f"`subdivisions` must lie in [0, 10], got {subdivisions!r}")
            frequency = 2 ** int(subdivisions)
        elif edge_length is not None:
            frequency = frequency_for_edge(edge_length, check_positive("radius", radius))
        return cls(radius, frequency)

    def mesh(self) -> Mesh:
        verts, faces = geodesic_sphere(self.frequency)
        return self.radius * verts, faces

    def curvature(self, points):
        pts = np.asarray(points, dtype=float)
        normal = pts / np.linalg.norm(pts, axis=1)[:, None]
        return normal, -tangent_projector(normal) / self.radius

    @property
    def area(self) -> float:
        return 4 * math.pi * self.radius**2

    @property
    def state(self) -> dict[str, Any]:
        return {"class": "Icosphere", "radius": self.radius, "frequency": self.frequency}


class Ellipsoid(Shape):
    """Ellipsoid with semi-axes `A`, `B`, `C` along x, y, z: the scaled icosphere."""

    def __init__(self, A: float, B: float, C: float, frequency: int):
        self.A, self.B, self.C = (
            check_positive("A", A),
            check_positive("B", B),
            check_positive("C", C),
        )
        self.frequency = _frequency(frequency)

    @classmethod
    def build(cls, A, B, C, *, frequency=None, edge_length=None) -> Ellipsoid:
        """From `frequency` or a mean `edge_length` (sized on the longest axis)."""
        if (frequency is None) == (edge_length is None):
            raise ValueError("give exactly one of frequency or edge_length")
        if edge_length is not None:
            scale = max(check_positive("A", A), check_positive("B", B), check_positive("C", C))
            frequency = frequency_for_edge(edge_length, scale)
        return cls(A, B, C, frequency)

    @property
    def axes(self) -> NDArray[np.float64]:
        """ndarray: (A, B, C)"""
        return np.array([self.A, self.B, self.C])

    def mesh(self) -> Mesh:
        verts, faces = geodesic_sphere(self.frequency)
        return verts * self.axes, faces

    def curvature(self, points):
        pts = np.asarray(points, dtype=float)
        inv2 = 1.0 / self.axes**2
        grad = 2 * pts * inv2
        hess = np.broadcast_to(np.diag(2 * inv2), (len(pts), 3, 3))
        return implicit_curvature(grad, hess)

    @property
    def area(self) -> float:
        return _ellipsoid_area(self.A, self.B, self.C)

    @property
    def state(self) -> dict[str, Any]:
        return {
            "class": "Ellipsoid",
            "A": self.A,
            "B": self.B,
            "C": self.C,
            "frequency": self.frequency,
        }


class RingSpheroid(Ellipsoid):
    """Spheroid (A, A, C) about z, rings at equal arc length along the profile (about
    `edge_length` apart), one vertex at each pole (module docstring)."""

    def __init__(self, A: float, C: float, edge_length: float):
        self.A = self.B = check_positive("A", A)
        self.C = check_positive("C", C)
        self.frequency = None
        self.edge_length = check_positive("edge_length", edge_length)
        if self.edge_length > 0.5 * min(self.A, self.C):
            raise ValueError(
                f"`edge_length` must be <= {0.5 * min(self.A, self.C):g} (half the smaller "
                f"semi-axis), got {edge_length!r}"
            )

    def mesh(self) -> Mesh:
        t = np.linspace(0.0, math.pi, 20001)
        r, z = self.A * np.sin(t), -self.C * np.cos(t)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r), np.diff(z)))])
        m = max(4, round(s[-1] / self.edge_length))
        tj = np.interp(s[-1] * np.arange(m + 1) / m, s, t)
        rj, zj = self.A * np.sin(tj), -self.C * np.cos(tj)
        rj[0] = rj[-1] = 0.0
        verts, faces = revolution_mesh(rj, zj, self.edge_length, periodic=False)
        return verts, orient_outward(verts, faces, self.normal)

    @property
    def state(self) -> dict[str, Any]:
        return {"class": "RingSpheroid", "A": self.A, "C": self.C, "edge_length": self.edge_length}


def _ellipsoid_area(A: float, B: float, C: float) -> float:
    """Exact area (Legendre's formula with Carlson's symmetric integrals)."""
    from scipy.special import elliprd, elliprf

    a, b, c = sorted((A, B, C), reverse=True)
    if math.isclose(a, c, rel_tol=1e-14):
        return 4 * math.pi * a * a
    # 4 pi abc * R_G(1/a^2, 1/b^2, 1/c^2), R_G from R_F and R_D
    x, y, z = 1 / a**2, 1 / b**2, 1 / c**2
    rg = 0.5 * (
        z * elliprf(x, y, z) - (x - z) * (y - z) * elliprd(x, y, z) / 3 + math.sqrt(x * y / z)
    )
    return 4 * math.pi * a * b * c * float(rg)


# -- surfaces of revolution: rings zipped by angle -----------------------------------------


def _zip_rings(ia: NDArray[np.int64], phia, ib: NDArray[np.int64], phib) -> NDArray[np.int64]:
    """Triangles between two closed rings of vertex ids with increasing angles in [0, 2 pi)."""
    na, nb = ia.size, ib.size
    # the next vertex of either ring, in order of angle: each one closes one triangle
    nxt_a = phia[np.r_[1:na, 0]] + np.r_[np.zeros(na - 1), 2 * np.pi]
    nxt_b = phib[np.r_[1:nb, 0]] + np.r_[np.zeros(nb - 1), 2 * np.pi]
    events = np.concatenate([nxt_a, nxt_b])
    is_a = np.concatenate([np.ones(na, bool), np.zeros(nb, bool)])
    order = np.argsort(events, kind="stable")
    is_a = is_a[order]
    i = np.concatenate([[0], np.cumsum(is_a)])[:-1]
    j = np.concatenate([[0], np.cumsum(~is_a)])[:-1]
    a0, b0 = ia[i % na], ib[j % nb]
    third = np.where(is_a, ia[(i + 1) % na], ib[(j + 1) % nb])
    return np.stack([a0, b0, third], axis=1)


def revolution_mesh(
    r: NDArray[np.float64], z: NDArray[np.float64], edge_length: float, *, periodic: bool
) -> Mesh:
    """Rings at profile points ``(r_j, z_j)`` around the z axis, zipped into triangles.

    Ring j has ``max(3, round(2 pi r_j / edge_length))`` vertices (one if ``r_j == 0``:
    a pole); successive rings are joined, and the last to the first if `periodic`.
    Orientation is left to the caller (:func:`orient_outward`).
    """
    verts, rings = [], []
    start = 0
    for j, (rj, zj) in enumerate(zip(r, z, strict=True)):
        count = 1 if rj == 0 else max(3, round(2 * math.pi * rj / edge_length))
        phi = 2 * math.pi * (np.arange(count) + 0.5 * (j % 2)) / count if count > 1 else np.zeros(1)
        verts.append(np.stack([rj * np.cos(phi), rj * np.sin(phi), np.full(count, zj)], axis=1))
        rings.append((start + np.arange(count), phi))
        start += count
    pairs = list(zip(rings[:-1], rings[1:], strict=True))
    if periodic:
        pairs.append((rings[-1], rings[0]))
    faces = []
    for (ia, pa), (ib, pb) in pairs:
        if ia.size == 1 or ib.size == 1:  # fan around a pole
            pole, (ring, _) = (ia[0], (ib, pb)) if ia.size == 1 else (ib[0], (ia, pa))
            faces.append(np.stack([np.full(ring.size, pole), ring, np.roll(ring, -1)], axis=1))
        else:
            faces.append(_zip_rings(ia, pa, ib, pb))
    return np.concatenate(verts), np.concatenate(faces).astype(np.int64)


class Torus(Shape):
    """Ring torus, major radius `R1`, minor radius `R2` < R1, mean edge about `edge_length`.

    The tube is cut into ``round(2 pi R2 / edge_length)`` rings at equal angles
    :math:`\\theta_2`; ring j (distance :math:`R_1 + R_2\\cos\\theta_2` from the axis) has
    vertices at about `edge_length` spacing, so the saddle region gets fewer.
    """

    def __init__(self, R1: float, R2: float, edge_length: float):
        self.R1, self.R2 = check_positive("R1", R1), check_positive("R2", R2)
        if self.R2 >= self.R1:
            raise ValueError(f"need R2 < R1 for a ring torus, got R1 = {R1!r}, R2 = {R2!r}")
        self.edge_length = check_positive("edge_length", edge_length)
        if self.edge_length > self.R2:
            raise ValueError(f"`edge_length` must be <= R2 = {self.R2}, got {edge_length!r}")

    def mesh(self) -> Mesh:
        m = max(6, round(2 * math.pi * self.R2 / self.edge_length))
        t = 2 * math.pi * np.arange(m) / m
        r, z = self.R1 + self.R2 * np.cos(t), self.R2 * np.sin(t)
        verts, faces = revolution_mesh(r, z, self.edge_length, periodic=True)
        return verts, orient_outward(verts, faces, self.normal)

    def curvature(self, points):
        pts = np.asarray(points, dtype=float)
        rho = np.hypot(pts[:, 0], pts[:, 1])
        xh = np.zeros_like(pts)
        xh[:, 0], xh[:, 1] = pts[:, 0] / rho, pts[:, 1] / rho
        grad = 2 * (rho - self.R1)[:, None] * xh
        grad[:, 2] = 2 * pts[:, 2]
        i2 = np.diag([1.0, 1.0, 0.0])
        xx = xh[:, :, None] * xh[:, None, :]
        hess = 2 * xx + (2 * (rho - self.R1) / rho)[:, None, None] * (i2 - xx)
        hess[:, 2, 2] = 2.0
        return implicit_curvature(grad, hess)

    @property
    def area(self) -> float:
        return 4 * math.pi**2 * self.R1 * self.R2

    @property
    def state(self) -> dict[str, Any]:
        return {"class": "Torus", "R1": self.R1, "R2": self.R2, "edge_length": self.edge_length}

    def angles(self, points) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(theta1, theta2) of points: azimuth and tube angle (0 on the outer equator),
        as in :class:`gsh_pypde.surfaces.Torus`."""
        pts = np.asarray(points, dtype=float)
        rho = np.hypot(pts[:, 0], pts[:, 1])
        theta1 = np.mod(np.arctan2(pts[:, 1], pts[:, 0]), 2 * np.pi)
        theta2 = np.mod(np.arctan2(pts[:, 2], rho - self.R1), 2 * np.pi)
        return theta1, theta2


class Capsule(Shape):
    """Cylinder of `radius` r and `length` L (along z, centred), closed by hemispheres."""

    def __init__(self, radius: float, length: float, edge_length: float):
        self.radius = check_positive("radius", radius)
        self.length = check_positive("length", length)
        self.edge_length = check_positive("edge_length", edge_length)
        if self.edge_length > self.radius:
            raise ValueError(
                f"`edge_length` must be <= radius = {self.radius}, got {edge_length!r}"
            )

    def mesh(self) -> Mesh:
        r0, half = self.radius, self.length / 2
        total = math.pi * r0 + self.length
        m = max(4, round(total / self.edge_length))
        s = total * np.arange(m + 1) / m
        quarter = math.pi * r0 / 2
        r = np.empty_like(s)
        z = np.empty_like(s)
        south, north = s <= quarter, s >= quarter + self.length
        mid = ~(south | north)
        alpha = s[south] / r0
        r[south], z[south] = r0 * np.sin(alpha), -half - r0 * np.cos(alpha)
        r[mid], z[mid] = r0, s[mid] - quarter - half
        beta = (total - s[north]) / r0
        r[north], z[north] = r0 * np.sin(beta), half + r0 * np.cos(beta)
        r[0] = r[-1] = 0.0
        verts, faces = revolution_mesh(r, z, self.edge_length, periodic=False)
        return verts, orient_outward(verts, faces, self.normal)

    def curvature(self, points):
        pts = np.asarray(points, dtype=float)
        half, r0 = self.length / 2, self.radius
        zc = np.clip(pts[:, 2], -half, half)
        sph = pts - np.stack([np.zeros_like(zc), np.zeros_like(zc), zc], axis=1)
        normal = sph / np.linalg.norm(sph, axis=1)[:, None]
        proj = tangent_projector(normal)
        ez = np.array([0.0, 0.0, 1.0])
        axial = np.einsum("nij,j->ni", proj, ez)
        cyl = (
            proj
            - axial[:, :, None]
            * axial[:, None, :]
            / np.maximum(np.einsum("ni,ni->n", axial, axial), 1e-300)[:, None, None]
        )
        dist = np.abs(pts[:, 2]) - half
        seam = np.abs(dist) <= 1e-12 * max(half, r0)
        weight = np.where(seam, 0.5, np.where(dist > 0, 1.0, 0.0))[:, None, None]
        curv = -(weight * proj + (1 - weight) * cyl) / r0
        return normal, curv

    @property
    def area(self) -> float:
        return 4 * math.pi * self.radius**2 + 2 * math.pi * self.radius * self.length

    @property
    def state(self) -> dict[str, Any]:
        return {
            "class": "Capsule",
            "radius": self.radius,
            "length": self.length,
            "edge_length": self.edge_length,
        }


SHAPES: dict[str, type[Shape]] = {
    "Icosphere": Icosphere,
    "Ellipsoid": Ellipsoid,
    "RingSpheroid": RingSpheroid,
    "Torus": Torus,
    "Capsule": Capsule,
}
"""dict: shape class name -> class (rebuilds a shape from its ``state``)"""


def shape_from_state(state: dict[str, Any]) -> Shape:
    """Rebuild a shape from :attr:`Shape.state`."""
    state = dict(state)
    name = state.pop("class", None)
    if name not in SHAPES:
        raise ValueError(f"unknown shape {name!r} (known: {list(SHAPES)})")
    return SHAPES[name](**state)


__all__ = [
    "SHAPES",
    "Capsule",
    "Ellipsoid",
    "Icosphere",
    "RingSpheroid",
    "Shape",
    "Torus",
    "frequency_for_edge",
    "geodesic_sphere",
    "implicit_curvature",
    "orient_outward",
    "revolution_mesh",
    "shape_from_state",
    "tangent_projector",
]
