r"""Triangulations of dimple centres on closed surfaces of genus 0, and their degrees.

The coordination number of a dimple is its degree in a triangulation of the dimple
centres. For any triangulation of a closed surface of Euler characteristic
:math:`\chi`, :math:`V - E + F = \chi` and :math:`3F = 2E` give
:math:`\sum_i (6 - n_i) = 6\chi`: 12 on a sphere-like surface, whatever the pattern.
The charge is therefore a check of the triangulation, not a measurement; the
information is in where the 5- and 7-fold dimples sit.

:func:`star_coordination` triangulates points on a surface that is star-shaped about a
centre (every face sees the centre from its inner side, as on any convex surface): the
points are projected radially onto the unit sphere, where their convex hull is the
spherical Delaunay triangulation; mapped back to the surface (a bijection for a
star-shaped surface) it is a triangulation of the surface. On a non-spherical surface
the projection distorts distances (a capsule's cylinder is shortened towards its ends),
so the hull's edges are then flipped, by Lawson's rule, until every edge is Delaunay in
the chord geometry of the surface points (the two angles opposite an edge sum to at
most pi). Flips keep a triangulation a triangulation, so the charge stays 12.
"""

from __future__ import annotations

import numpy as np
from scipy import spatial

__all__ = ["degrees", "lawson_flips", "star_coordination", "is_star_shaped"]

#: an edge is flipped when its opposite angles exceed pi by more than this (radians)
FLIP_TOLERANCE = 1e-9
#: at most this many rounds of simultaneous flips (each round flips edges of distinct faces)
MAX_FLIP_ROUNDS = 200


def degrees(tri: np.ndarray, n: int) -> np.ndarray:
    """Vertex degrees (number of distinct edges) of a triangulation of n points."""
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    return np.bincount(e.ravel(), minlength=n)


def is_star_shaped(vertices: np.ndarray, faces: np.ndarray, centre: np.ndarray) -> bool:
    """True if every face of the closed mesh sees `centre` from its inner side (outward
    normals: ``(x_f - centre) . n_f > 0`` for the face centroids x_f)."""
    p = vertices[faces]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return bool(np.all(np.einsum("ij,ij->i", p.mean(axis=1) - centre, normal) > 0))


def _hull(q: np.ndarray) -> np.ndarray:
    """Convex hull of points on the unit sphere, faces oriented outward."""
    hull = spatial.ConvexHull(q)
    tri = hull.simplices.copy()
    p = q[tri]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    flip = np.einsum("ij,ij->i", normal, hull.equations[:, :3]) < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    return tri


def _opposite_angle(x: np.ndarray, a, b, c) -> np.ndarray:
    """Angle at c of the triangles (a, b, c) with positions x."""
    u, v = x[a] - x[c], x[b] - x[c]
    cos = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return np.arccos(np.clip(cos, -1.0, 1.0))


def _half_edges(tri: np.ndarray):
    """The two half-edges of every edge: ``(face, a, b, opposite)`` arrays, paired."""
    nf = len(tri)
    a = tri.ravel()
    b = tri[:, [1, 2, 0]].ravel()
    c = tri[:, [2, 0, 1]].ravel()
    face = np.repeat(np.arange(nf), 3)
    key = np.minimum(a, b).astype(np.int64) * (tri.max() + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    first, second = order[0::2], order[1::2]
    return face, a, b, c, first, second, set(key.tolist())


def _flip_round(x: np.ndarray, tri: np.ndarray) -> int:
    """One round of Lawson flips on edges of distinct faces; returns the flip count."""
    face, a, b, c, h1, h2, keys = _half_edges(tri)
    excess = _opposite_angle(x, a[h1], b[h1], c[h1]) + _opposite_angle(x, a[h2], b[h2], c[h2])
    excess -= np.pi
    cand = np.flatnonzero(excess > FLIP_TOLERANCE)
    used = np.zeros(len(tri), dtype=bool)
    m = tri.max() + 1
    done = 0
    for k in cand[np.argsort(-excess[cand])]:
        i, j = h1[k], h2[k]
        f1, f2 = face[i], face[j]
        if used[f1] or used[f2]:
            continue
        ea, eb, ec, ed = a[i], b[i], c[i], c[j]  # f1 = (a, b, c), f2 = (b, a, d)
        if min(ec, ed) * m + max(ec, ed) in keys:
            continue  # the other diagonal is an edge already
        new = np.array([[ec, ea, ed], [ed, eb, ec]])
        pn = x[new]
        n_new = np.cross(pn[:, 1] - pn[:, 0], pn[:, 2] - pn[:, 0])
        po = x[tri[[f1, f2]]]
        n_old = np.cross(po[:, 1] - po[:, 0], po[:, 2] - po[:, 0]).sum(axis=0)
        if np.any(n_new @ n_old <= 0):
            continue  # the flip would fold the triangulation over on the surface
        tri[f1], tri[f2] = new
        used[f1] = used[f2] = True
        done += 1
    return done


def lawson_flips(x: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Flip edges of the triangulation `tri` until each is Delaunay for the positions x
    (module docstring). A flip that would fold the two triangles over each other on the
    surface, or whose other diagonal is an edge already, is not made. Flips change only
    which points are joined, so the result is a triangulation of the same surface."""
    tri = tri.copy()
    for _ in range(MAX_FLIP_ROUNDS):
        if _flip_round(x, tri) == 0:
            break
    return tri


def star_coordination(points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Degrees of the dimple centres `points` (on a surface star-shaped about `centre`)
    in their triangulation (module docstring); empty for fewer than 4 points or points
    in one plane through the centre."""
    n = len(points)
    if n < 4:
        return np.zeros(0, dtype=int)
    d = points - centre
    q = d / np.linalg.norm(d, axis=1)[:, None]
    try:
        tri = _hull(q)
    except spatial.QhullError:
        return np.zeros(0, dtype=int)
    return degrees(lawson_flips(points, tri), n)
