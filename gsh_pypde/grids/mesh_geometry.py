r"""Topology checks and P1 finite-element geometry of closed triangle meshes.

Everything here is a function of the vertex positions ``(N, 3)`` and the faces ``(F, 3)``
(vertex ids, counter-clockwise seen from outside), vectorised over faces.

Checks (:func:`validate_mesh`, each failure a one-line ValueError naming the first
offending face, edge or vertex): finite coordinates, indices in range, no face repeating
a vertex, every vertex used, no zero-area face (area <= ``1e-12`` of the mean), every
edge shared by exactly two faces (one: the mesh is open; more: a non-manifold edge),
neighbouring faces traversing their common edge in opposite directions (consistent
orientation), and the faces around each vertex forming a single fan (else the vertex is
non-manifold, e.g. two spheres touching at a point). A consistently oriented mesh with
negative enclosed volume is flipped (inward to outward) and the flip is logged.

P1 geometry (hat functions :math:`\phi_i`, piecewise linear): on face f with unit normal
:math:`n_f` and area :math:`A_f`, :math:`\nabla\phi_i = n_f \times e_i / (2A_f)` where
:math:`e_i` is the edge opposite vertex i, oriented counter-clockwise. Stiffness
:math:`K_{ij} = \int \nabla\phi_i\cdot\nabla\phi_j` (the cotangent formula), consistent
mass :math:`M_{ij} = \int\phi_i\phi_j`, and lumped vertex weights :math:`m_i`, sums of
corner areas (:func:`corner_areas`): mixed Voronoi areas (default) or the barycentric
:math:`A_f/3` (the row sums of M).

Repair and refinement: :func:`weld_vertices` merges coincident (or close) vertices of
triangle soups, :func:`subdivide` splits every face in four with the new vertices on
PN-triangle cubics. Quality: :func:`face_angles`, :func:`local_edge_length`. Noise that
depends on the position only: :func:`spatial_noise`.

Curvature: the tensor :math:`\mathsf b = -\nabla_s n` in embedding coordinates (see
:mod:`.mesh_shapes`) at the vertices, analytic or estimated, by
:func:`estimate_curvature_quadric` (a quadric height function fitted to each vertex's
2-ring, which also refines the normal) or :func:`estimate_curvature` (Rusinkiewicz 2004:
per-face least-squares fit of the change of the vertex normals along the three edges,
rotated into each vertex's tangent plane and averaged with the face areas). Initial
vertex normals use Max's (1999) weights, exact when the vertices lie on a sphere.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

if TYPE_CHECKING:
    from numpy.typing import NDArray

_logger = logging.getLogger(__name__)

#: faces with area below this fraction of the mean face area count as degenerate
DEGENERATE_AREA = 1e-12


# -- topology -------------------------------------------------------------------------------


def _as_arrays(vertices, faces) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    verts = np.asarray(vertices, dtype=float)
    if verts.ndim != 2 or verts.shape[1] != 3 or len(verts) < 4:
        raise ValueError(f"`vertices` must have shape (N >= 4, 3), got {verts.shape}")
    if not np.all(np.isfinite(verts)):
        bad = int(np.flatnonzero(~np.isfinite(verts).all(axis=1))[0])
        raise ValueError(f"`vertices` must be finite: vertex {bad} is {verts[bad].tolist()}")
    tri = np.asarray(faces)
    if tri.ndim != 2 or tri.shape[1] != 3 or len(tri) < 4:
        raise ValueError(f"`faces` must have shape (F >= 4, 3), got {tri.shape}")
    if not np.issubdtype(tri.dtype, np.integer):
        raise ValueError(f"`faces` must hold integer vertex ids, got dtype {tri.dtype}")
    tri = tri.astype(np.int64)
    if tri.min() < 0 or tri.max() >= len(verts):
        bad = int(np.flatnonzero((tri < 0).any(axis=1) | (tri >= len(verts)).any(axis=1))[0])
        raise ValueError(
            f"face {bad} = {tri[bad].tolist()} has vertex ids outside [0, {len(verts)})"
        )
    return verts, tri


def _check_faces(verts: NDArray[np.float64], tri: NDArray[np.int64]) -> None:
    rep = (tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 2] == tri[:, 0])
    if rep.any():
        bad = int(np.flatnonzero(rep)[0])
        raise ValueError(f"degenerate face {bad} = {tri[bad].tolist()} repeats a vertex")
    unused = np.setdiff1d(np.arange(len(verts)), tri)
    if unused.size:
        raise ValueError(f"vertex {int(unused[0])} belongs to no face ({unused.size} unused)")
    areas = face_areas(verts, tri)
    small = areas <= DEGENERATE_AREA * areas.mean()
    if small.any():
        bad = int(np.flatnonzero(small)[0])
        raise ValueError(
            f"degenerate face {bad} = {tri[bad].tolist()} has zero area ({areas[bad]:.3g})"
        )


def half_edges(tri: NDArray[np.int64], n_vertices: int):
    """Directed edges ``(from, to)`` of every face corner (``3F``, face-major) and the index
    of each one's opposite half-edge (``-1`` where there is none)."""
    src = tri.reshape(-1)
    dst = tri[:, [1, 2, 0]].reshape(-1)
    key = src * n_vertices + dst
    order = np.argsort(key, kind="stable")
    skey = key[order]
    twin_key = dst * n_vertices + src
    pos = np.searchsorted(skey, twin_key)
    pos = np.minimum(pos, len(skey) - 1)
    twin = np.where(skey[pos] == twin_key, order[pos], -1)
    return src, dst, skey, twin


def _check_edges(tri: NDArray[np.int64], n_vertices: int) -> NDArray[np.int64]:
    src, dst, skey, twin = half_edges(tri, n_vertices)
    dup = np.flatnonzero(skey[1:] == skey[:-1])
    und = np.sort(np.stack([src, dst], axis=1), axis=1)
    ukey = und[:, 0] * n_vertices + und[:, 1]
    uniq, counts = np.unique(ukey, return_counts=True)
    if (counts > 2).any():  # first: a fin face's own free edges would read as "open"
        k = int(uniq[np.flatnonzero(counts > 2)[0]])
        raise ValueError(
            f"non-manifold edge ({k // n_vertices}, {k % n_vertices}) is shared by "
            f"{int(counts[counts > 2][0])} faces ({int((counts > 2).sum())} such edges)"
        )
    if (counts == 1).any():
        k = int(uniq[np.flatnonzero(counts == 1)[0]])
        n_open = int((counts == 1).sum())
        soup = n_open > 0.5 * len(uniq)
        hint = (
            ": most edges are free, as in a triangle soup whose triangles store their own "
            "corners: weld vertices closer than a tolerance (weld=TOL)"
            if soup
            else "; a closed surface is required"
        )
        raise ValueError(
            f"the mesh is open: edge ({k // n_vertices}, {k % n_vertices}) belongs to one face "
            f"only ({n_open} boundary edges){hint}"
        )
    if dup.size:
        k = int(skey[dup[0]])
        raise ValueError(
            f"inconsistent orientation: two faces traverse edge ({k // n_vertices}, "
            f"{k % n_vertices}) in the same direction"
        )
    return twin


def _check_vertex_fans(tri: NDArray[np.int64], twin: NDArray[np.int64], n_vertices: int) -> None:
    """Corners at one vertex, linked across shared edges, must form one connected fan."""
    n_faces = len(tri)
    corner = np.arange(3 * n_faces)
    face, pos = corner // 3, corner % 3
    # half-edge (a -> b) at corner (f, k) starts at vertex a; its twin (b -> a) in face f'
    # at position k' ends at a, so the corner of f' at a is (f', k' + 1)
    tw = twin[corner]
    other = 3 * (tw // 3) + (tw % 3 + 1) % 3
    graph = sp.coo_matrix((np.ones(corner.size), (corner, other)), shape=(corner.size,) * 2)
    _, labels = connected_components(graph, directed=False)
    vert = tri[face, pos]
    n_labels = int(labels.max()) + 1
    pairs = np.unique(vert.astype(np.int64) * n_labels + labels)  # (vertex, fan) keys
    fans = np.bincount(pairs // n_labels, minlength=n_vertices)
    if (fans > 1).any():
        bad = int(np.flatnonzero(fans > 1)[0])
        raise ValueError(
            f"non-manifold vertex {bad}: its faces form {int(fans[bad])} separate fans"
        )


def signed_volume(verts: NDArray[np.float64], tri: NDArray[np.int64]) -> float:
    """Enclosed volume (positive for outward orientation)."""
    p = verts[tri]
    return float(np.einsum("ij,ij->", p[:, 0], np.cross(p[:, 1], p[:, 2])) / 6.0)


def validate_mesh(vertices, faces) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Checked ``(vertices, faces)`` of a closed, oriented, manifold triangle mesh.

    Raises:
        ValueError: one line naming the first problem (module docstring)
    """
    verts, tri = _as_arrays(vertices, faces)
    _check_faces(verts, tri)
    twin = _check_edges(tri, len(verts))
    _check_vertex_fans(tri, twin, len(verts))
    if signed_volume(verts, tri) < 0:
        _logger.info("faces were oriented inward: flipped to outward normals")
        tri = tri[:, ::-1].copy()
    return verts, tri


def unique_edges(tri: NDArray[np.int64]) -> NDArray[np.int64]:
    """Undirected edges ``(E, 2)`` with the smaller vertex id first."""
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    lo, hi = np.minimum(e[:, 0], e[:, 1]), np.maximum(e[:, 0], e[:, 1])
    n = int(hi.max()) + 1 if len(hi) else 1
    # one integer key per edge: a 1-D unique (a sort of int64) instead of a row-wise one
    key = np.unique(lo.astype(np.int64) * n + hi)
    return np.stack([key // n, key % n], axis=1)


# -- P1 geometry ----------------------------------------------------------------------------


def face_cross(verts: NDArray[np.float64], tri: NDArray[np.int64]) -> NDArray[np.float64]:
    """:math:`(x_1 - x_0) \\times (x_2 - x_0)` per face (twice the area times the normal)."""
    p = verts[tri]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def face_areas(verts: NDArray[np.float64], tri: NDArray[np.int64]) -> NDArray[np.float64]:
    """Face areas ``(F,)``."""
    return 0.5 * np.linalg.norm(face_cross(verts, tri), axis=1)


def hat_gradients(
    verts: NDArray[np.float64], tri: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    r"""Face areas ``(F,)``, unit normals ``(F, 3)`` and :math:`\nabla\phi_k` ``(F, 3, 3)``
    (face, corner k, embedding component)."""
    p = verts[tri]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    dbl = np.linalg.norm(cross, axis=1)
    normal = cross / dbl[:, None]
    opp = p[:, [2, 0, 1]] - p[:, [1, 2, 0]]  # e_k = x_{k+2} - x_{k+1}
    grads = np.cross(normal[:, None, :], opp) / dbl[:, None, None]
    return 0.5 * dbl, normal, grads


def gradient_matrix(tri: NDArray[np.int64], grads: NDArray[np.float64], n_vertices: int):
    """Sparse ``(3F, N)`` face gradient; row ``c F + f`` is component c on face f."""
    n_faces = len(tri)
    rows = np.arange(3)[:, None, None] * n_faces + np.arange(n_faces)[None, :, None]
    rows = np.broadcast_to(rows, (3, n_faces, 3))
    cols = np.broadcast_to(tri[None], (3, n_faces, 3))
    vals = np.moveaxis(grads, 2, 0)  # (component, face, corner)
    return sp.csr_matrix(
        (vals.reshape(-1), (rows.reshape(-1), cols.reshape(-1))), shape=(3 * n_faces, n_vertices)
    )


def stiffness_matrix(tri, areas, grads, n_vertices: int) -> sp.csr_matrix:
    r""":math:`K_{ij} = \sum_f A_f \nabla\phi_i\cdot\nabla\phi_j` (symmetric, rows sum to 0)."""
    local = areas[:, None, None] * np.einsum("fic,fjc->fij", grads, grads)
    return _assemble(tri, local, n_vertices)


def mass_matrix(tri, areas, n_vertices: int) -> sp.csr_matrix:
    r"""Consistent P1 mass :math:`M_{ij} = \int \phi_i\phi_j` (A/12 times [2 1 1; 1 2 1; 1 1 2])."""
    local = (areas / 12.0)[:, None, None] * (np.ones((3, 3)) + np.eye(3))
    return _assemble(tri, local, n_vertices)


def corner_areas(
    verts: NDArray[np.float64], tri: NDArray[np.int64], lumping: str = "voronoi"
) -> NDArray[np.float64]:
    r"""Share of each face's area given to each of its corners, ``(F, 3)``, rows summing to
    the face area.

    ``"barycentric"``: :math:`A_f/3` (the row sums of the consistent mass).
    ``"voronoi"``: the mixed Voronoi areas of Meyer et al. (2003): the part of the face
    nearer to the corner than to the other two,
    :math:`(|e_{ij}|^2\cot\gamma_k + |e_{ik}|^2\cot\gamma_j)/8`, for a non-obtuse face; for
    an obtuse face :math:`A_f/2` to the obtuse corner and :math:`A_f/4` to the others.
    """
    p = verts[tri]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    if lumping == "barycentric":
        return np.repeat(area[:, None] / 3.0, 3, axis=1)
    if lumping != "voronoi":
        raise ValueError(f"`lumping` must be 'voronoi' or 'barycentric', got {lumping!r}")
    cot = np.empty((len(tri), 3))
    sq = np.empty((len(tri), 3))  # squared length of the edge opposite each corner
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        cot[:, k] = np.einsum("ij,ij->i", a, b) / (2 * area)
        d = p[:, (k + 2) % 3] - p[:, (k + 1) % 3]
        sq[:, k] = np.einsum("ij,ij->i", d, d)
    out = np.empty((len(tri), 3))
    for k in range(3):
        j, m = (k + 1) % 3, (k + 2) % 3
        out[:, k] = (sq[:, m] * cot[:, m] + sq[:, j] * cot[:, j]) / 8.0
    obtuse = cot < 0
    any_obt = obtuse.any(axis=1)
    out[any_obt] = np.where(obtuse[any_obt], 0.5, 0.25) * area[any_obt, None]
    return out


def lumped_mass(tri, corner: NDArray[np.float64], n_vertices: int) -> NDArray[np.float64]:
    """Vertex weights: the sums of the corner areas (:func:`corner_areas`) of each vertex."""
    return np.bincount(tri.reshape(-1), corner.reshape(-1), minlength=n_vertices)


def _assemble(tri, local, n_vertices: int) -> sp.csr_matrix:
    rows = np.repeat(tri[:, :, None], 3, axis=2)
    cols = np.repeat(tri[:, None, :], 3, axis=1)
    mat = sp.csr_matrix(
        (local.reshape(-1), (rows.reshape(-1), cols.reshape(-1))), shape=(n_vertices, n_vertices)
    )
    mat.sum_duplicates()
    return mat


# -- normals and curvature ------------------------------------------------------------------


def vertex_normals_max(verts: NDArray[np.float64], tri: NDArray[np.int64]) -> NDArray[np.float64]:
    r"""Vertex normals with Max's weights, :math:`\sum (e_1\times e_2)/(|e_1|^2|e_2|^2)`
    over the corners of each vertex (exact for vertices on a sphere)."""
    p = verts[tri]
    out = np.zeros_like(verts)
    for k in range(3):
        e1 = p[:, (k + 1) % 3] - p[:, k]
        e2 = p[:, (k + 2) % 3] - p[:, k]
        w = (
            np.cross(e1, e2)
            / (np.einsum("ij,ij->i", e1, e1) * np.einsum("ij,ij->i", e2, e2))[:, None]
        )
        for c in range(3):
            out[:, c] += np.bincount(tri[:, k], w[:, c], minlength=len(verts))
    return out / np.linalg.norm(out, axis=1)[:, None]


def rotation_between(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    r"""Rotations ``(n, 3, 3)`` taking unit vectors `a` to `b` about :math:`a\times b`
    (Rodrigues; `a` and `b` must not be opposite)."""
    v = np.cross(a, b)
    c = np.einsum("ij,ij->i", a, b)
    vx = np.zeros((len(a), 3, 3))
    vx[:, 0, 1], vx[:, 0, 2], vx[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    vx -= np.swapaxes(vx, 1, 2)
    return np.eye(3) + vx + np.einsum("nij,njk->nik", vx, vx) / (1.0 + c)[:, None, None]


def rotate_tensors(rot: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """:math:`R T R^T` for stacks of 3x3 matrices."""
    return rot @ t @ np.swapaxes(rot, 1, 2)


def face_curvature(
    tri: NDArray[np.int64], face_normals, vertex_normals, vertex_curv
) -> NDArray[np.float64]:
    """Per-face tensors: the three vertex tensors rotated into the face plane, averaged."""
    out = np.zeros((len(tri), 3, 3))
    for k in range(3):
        rot = rotation_between(vertex_normals[tri[:, k]], face_normals)
        out += rotate_tensors(rot, vertex_curv[tri[:, k]])
    return _symmetric_tangent(out / 3.0, face_normals)


def _symmetric_tangent(t: NDArray[np.float64], normals: NDArray[np.float64]) -> NDArray[np.float64]:
    proj = np.eye(3) - normals[:, :, None] * normals[:, None, :]
    t = proj @ t @ proj
    return 0.5 * (t + np.swapaxes(t, 1, 2))


def estimate_curvature(
    verts: NDArray[np.float64],
    tri: NDArray[np.int64],
    areas: NDArray[np.float64],
    face_normals: NDArray[np.float64],
    vertex_normals: NDArray[np.float64],
) -> NDArray[np.float64]:
    r"""Curvature tensors :math:`\mathsf b = -\nabla_s n` at the vertices, ``(N, 3, 3)``.

    Rusinkiewicz (2004), "Estimating curvatures and their derivatives on triangle
    meshes": on each face, in the frame :math:`t_1 = e/|e|`, :math:`t_2 = n_f\times t_1`,
    the symmetric 2x2 tensor W with :math:`W (e\cdot t_1, e\cdot t_2) = (\Delta n\cdot t_1,
    \Delta n\cdot t_2)` for the three edges e (:math:`\Delta n` the change of the vertex
    normal along e) is fitted by least squares; each face tensor is rotated into the
    tangent plane of its vertices and averaged with weights :math:`A_f/3`.
    """
    p = verts[tri]
    nrm = vertex_normals[tri]
    t1 = p[:, 1] - p[:, 0]
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    t2 = np.cross(face_normals, t1)
    ata = np.zeros((len(tri), 3, 3))
    atb = np.zeros((len(tri), 3))
    for k in range(3):
        e = p[:, (k + 1) % 3] - p[:, k]
        dn = nrm[:, (k + 1) % 3] - nrm[:, k]
        u, v = np.einsum("ij,ij->i", e, t1), np.einsum("ij,ij->i", e, t2)
        du, dv = np.einsum("ij,ij->i", dn, t1), np.einsum("ij,ij->i", dn, t2)
        # rows (u, v, 0) . (L, M, N) = du and (0, u, v) . (L, M, N) = dv
        r1 = np.stack([u, v, np.zeros_like(u)], axis=1)
        r2 = np.stack([np.zeros_like(u), u, v], axis=1)
        ata += r1[:, :, None] * r1[:, None, :] + r2[:, :, None] * r2[:, None, :]
        atb += r1 * du[:, None] + r2 * dv[:, None]
    lmn = np.linalg.solve(ata, atb[:, :, None])[:, :, 0]
    w_face = (
        lmn[:, 0, None, None] * t1[:, :, None] * t1[:, None, :]
        + lmn[:, 1, None, None]
        * (t1[:, :, None] * t2[:, None, :] + t2[:, :, None] * t1[:, None, :])
        + lmn[:, 2, None, None] * t2[:, :, None] * t2[:, None, :]
    )
    acc = np.zeros((len(verts), 9))
    weight = np.bincount(tri.reshape(-1), np.repeat(areas, 3), minlength=len(verts))
    for k in range(3):
        rot = rotation_between(face_normals, vertex_normals[tri[:, k]])
        wk = rotate_tensors(rot, w_face).reshape(-1, 9) * areas[:, None]
        for c in range(9):
            acc[:, c] += np.bincount(tri[:, k], wk[:, c], minlength=len(verts))
    grad_n = acc.reshape(-1, 3, 3) / weight[:, None, None]
    return -_symmetric_tangent(grad_n, vertex_normals)


def ring_pairs(tri: NDArray[np.int64], n_vertices: int, rings: int = 2):
    """``(i, j)``: every vertex i with each vertex j != i within `rings` edges of it."""
    e = unique_edges(tri)
    adj = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_vertices,) * 2)
    adj = (adj + adj.T).tocsr()
    reach = adj.copy()
    for _ in range(rings - 1):
        reach = reach + reach @ adj
    reach = reach.tocoo()
    keep = reach.row != reach.col
    return reach.row[keep], reach.col[keep]


def _tangent_frames(normals: NDArray[np.float64]):
    ref = np.zeros_like(normals)
    use_x = np.abs(normals[:, 0]) < 0.9
    ref[use_x, 0], ref[~use_x, 1] = 1.0, 1.0
    t1 = np.cross(normals, ref)
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(normals, t1)


def _fit_height(d, i, normals, weights=None):
    """Least-squares ``z = c0 x^2 + c1 x y + c2 y^2 + c3 x + c4 y`` of the points ``d``
    (offsets from their centre ``i``) in each centre's frame ``(t1, t2, n)``; with
    `weights`, weighted and with a constant term ``c5`` (the surface need not pass
    through a noisy centre); returns the frames and the coefficients ``(n, 5)``."""
    n = len(normals)
    t1, t2 = _tangent_frames(normals)
    x = np.einsum("ij,ij->i", d, t1[i])
    y = np.einsum("ij,ij->i", d, t2[i])
    z = np.einsum("ij,ij->i", d, normals[i])
    cols = [x * x, x * y, y * y, x, y]
    if weights is not None:
        cols.append(np.ones_like(x))
    phi = np.stack(cols, axis=1)
    wphi = phi if weights is None else phi * weights[:, None]
    k = len(cols)
    ata = np.empty((n, k, k))
    atb = np.empty((n, k))
    for p in range(k):
        atb[:, p] = np.bincount(i, wphi[:, p] * z, minlength=n)
        for q in range(p, k):
            ata[:, p, q] = ata[:, q, p] = np.bincount(i, wphi[:, p] * phi[:, q], minlength=n)
    sc = np.sqrt(np.einsum("nii->ni", ata))  # column scaling: x^2 and x differ by h
    coef = np.linalg.solve(ata / sc[:, :, None] / sc[:, None, :], (atb / sc)[:, :, None])
    return (t1, t2), coef[:, :5, 0] / sc[:, :5]


#: vertices per chunk of the fits and averages over a ball (bounds their memory)
BALL_CHUNK = 20_000

#: fewest vertices (the centre included) in a ball fit of the 6 coefficients of a
#: quadric with a constant term: twice as many, so the fit is overdetermined and smooths
MIN_FIT_POINTS = 12


def ball_neighbours(verts: NDArray[np.float64], normals: NDArray[np.float64], radius: float):
    """Yield ``(start, stop, i, j)`` by chunks of :data:`BALL_CHUNK` vertices: every vertex
    ``start + i`` with each vertex j within Euclidean distance `radius` whose normal is
    within 90 degrees of its own (so a thin part's other side is left out); j includes
    the vertex itself."""
    tree = cKDTree(verts)
    for start in range(0, len(verts), BALL_CHUNK):
        stop = min(start + BALL_CHUNK, len(verts))
        lists = tree.query_ball_point(verts[start:stop], float(radius))
        counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=stop - start)
        j = np.fromiter((k for x in lists for k in x), dtype=np.int64, count=int(counts.sum()))
        i = np.repeat(np.arange(stop - start), counts)
        keep = np.einsum("ij,ij->i", normals[start + i], normals[j]) > 0
        yield start, stop, i[keep], j[keep]


def ball_average(
    verts: NDArray[np.float64],
    normals: NDArray[np.float64],
    values: NDArray[np.float64],
    weights: NDArray[np.float64],
    radius: float,
) -> NDArray[np.float64]:
    """Weighted mean of ``values`` (``(N,)`` or ``(N, k)``) over each vertex's ball of
    `radius` (:func:`ball_neighbours`), with the vertex weights (areas)."""
    vals = np.asarray(values, dtype=float)
    flat = vals.reshape(len(verts), -1)
    out = np.empty_like(flat)
    for start, stop, i, j in ball_neighbours(verts, normals, radius):
        w = weights[j]
        total = np.bincount(i, w, minlength=stop - start)
        for c in range(flat.shape[1]):
            out[start:stop, c] = np.bincount(i, w * flat[j, c], minlength=stop - start) / total
    return out.reshape(vals.shape)


def _quadric_coefficients(verts, tri, normals, iterations, radius):
    """Fitted frames, coefficients and normals of :func:`estimate_curvature_quadric`."""
    if radius is None:
        i, j = ring_pairs(tri, len(verts))
        chunks = [(0, len(verts), i, j, None)]
    else:
        chunks = []
        for start, stop, i, j in ball_neighbours(verts, normals, radius):
            count = np.bincount(i, minlength=stop - start)
            if count.min() < MIN_FIT_POINTS:
                bad = start + int(np.argmin(count))
                raise ValueError(
                    f"the curvature fit radius {radius:.4g} holds {int(count.min())} vertices "
                    f"around vertex {bad}, need >= {MIN_FIT_POINTS}: use a larger radius "
                    "(at least about two edge lengths)"
                )
            r2 = np.sum((verts[j] - verts[start + i]) ** 2, axis=1) / radius**2
            chunks.append((start, stop, i, j, 1.0 - r2))  # weights falling to 0 at r
    t1, t2 = np.empty_like(verts), np.empty_like(verts)
    coef, frame_normal = np.empty((len(verts), 5)), np.empty_like(verts)
    fitted = np.array(normals, dtype=float)
    for start, stop, i, j, w in chunks:
        d = verts[j] - verts[start + i]
        nrm = fitted[start:stop]
        for _ in range(iterations):
            (a1, a2), c = _fit_height(d, i, nrm, w)
            n0 = np.cross(a1, a2)
            wn = np.sqrt(1 + c[:, 3] ** 2 + c[:, 4] ** 2)
            nrm = (n0 - c[:, 3, None] * a1 - c[:, 4, None] * a2) / wn[:, None]
        t1[start:stop], t2[start:stop], coef[start:stop] = a1, a2, c
        frame_normal[start:stop], fitted[start:stop] = n0, nrm
    return (t1, t2), coef, frame_normal, fitted


def estimate_curvature_quadric(
    verts: NDArray[np.float64],
    tri: NDArray[np.int64],
    normals: NDArray[np.float64],
    *,
    iterations: int = 2,
    radius: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Curvature tensors ``(N, 3, 3)`` and normals ``(N, 3)`` from local quadric fits.

    Around each vertex, the points of its 2-ring (or, given a `radius`, every vertex
    within that distance, weighted by :math:`(1 - d^2/r^2)^2`: a smoothing over the
    ball for noisy meshes) are fitted in the frame
    :math:`(t_1, t_2, n)` of the current normal by the height function
    :math:`f = c_0 x^2 + c_1 xy + c_2 y^2 + c_3 x + c_4 y` (least squares; the linear
    terms correct the normal); the fit is repeated ``iterations`` times in the frame of
    the fitted normal :math:`(-c_3, -c_4, 1)/W`. Of the graph :math:`(x, y, f)`:
    :math:`a = I + \nabla f \nabla f^T`,
    :math:`b_{\alpha\beta} = \partial_\alpha\partial_\beta f/W`
    (:math:`W = \sqrt{1 + |\nabla f|^2}`; the paper's sign: negative where the surface
    bends away from the outward normal) and
    :math:`\mathsf b = b^{\alpha\beta}\,\partial_\alpha X\otimes\partial_\beta X`. The
    method of jet fitting (Cazals and Pouget 2005) and of libigl's
    ``principal_curvature`` (Panozzo et al. 2010), here with one fit per vertex.
    """
    (t1, t2), c, frame_normal, nrm = _quadric_coefficients(verts, tri, normals, iterations, radius)
    dx, dy = c[:, 3], c[:, 4]
    w = np.sqrt(1 + dx * dx + dy * dy)
    metric = np.stack(
        [np.stack([1 + dx * dx, dx * dy], -1), np.stack([dx * dy, 1 + dy * dy], -1)], -2
    )
    second = np.stack(
        [np.stack([2 * c[:, 0], c[:, 1]], -1), np.stack([c[:, 1], 2 * c[:, 2]], -1)], -2
    )
    ainv = np.linalg.inv(metric)
    b_up = ainv @ (second / w[:, None, None]) @ ainv
    tangents = np.stack([t1 + dx[:, None] * frame_normal, t2 + dy[:, None] * frame_normal], axis=2)
    curv = tangents @ b_up @ np.swapaxes(tangents, 1, 2)
    return _symmetric_tangent(curv, nrm), nrm


def with_invariants(
    curv: NDArray[np.float64], normals: NDArray[np.float64], H, K
) -> NDArray[np.float64]:
    r"""Tangent tensors with the principal directions of `curv` and the principal
    curvatures :math:`\mathcal H \pm \sqrt{\mathcal H^2 - \mathcal K}` of the given
    `H`, `K` (:math:`\mathcal H^2 - \mathcal K` clipped at 0, an umbilic point),
    the larger along `curv`'s larger eigenvector."""
    t1, t2 = _tangent_frames(normals)
    frame = np.stack([t1, t2], axis=2)  # (N, 3, 2)
    small = np.swapaxes(frame, 1, 2) @ curv @ frame
    _, vecs = np.linalg.eigh(small)  # ascending eigenvalues
    root = np.sqrt(np.clip(np.asarray(H) ** 2 - np.asarray(K), 0.0, None))
    lam = np.stack([H - root, H + root], axis=1)
    small = (vecs * lam[:, None, :]) @ np.swapaxes(vecs, 1, 2)
    return frame @ small @ np.swapaxes(frame, 1, 2)


def curvature_invariants(curv: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    r"""H, K, R, S of tangent tensors ``(n, 3, 3)``: :math:`\mathcal H = \mathrm{tr}\,\mathsf b/2`,
    :math:`\mathcal R = \mathrm{tr}\,\mathsf b^2`, :math:`\mathcal K = 2\mathcal H^2 - \mathcal R/2`
    (the product of the two tangent eigenvalues), :math:`\mathcal S = \mathrm{tr}\,\mathsf b^3`."""
    H = 0.5 * np.einsum("nii->n", curv)
    b2 = np.einsum("nij,njk->nik", curv, curv)
    R = np.einsum("nii->n", b2)
    S = np.einsum("nij,nji->n", b2, curv)
    return {"H": H, "K": 2 * H * H - 0.5 * R, "R": R, "S": S}


# -- repair, refinement and quality -------------------------------------------------------


def weld_vertices(verts: NDArray[np.float64], tri: NDArray[np.int64], tol: float = 0.0):
    """Merge vertices closer than `tol` (0: only exactly coincident ones; groups linked
    by chains of close pairs merge into their mean position), and drop the faces that
    collapse. Returns ``(vertices, faces, first)``: ``first[k]`` is the lowest old id
    merged into new vertex k (new ids keep the order of first occurrence)."""
    verts = np.asarray(verts, dtype=float)
    if tol > 0:
        pairs = cKDTree(verts).query_pairs(float(tol), output_type="ndarray")
        graph = sp.coo_matrix(
            (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(verts),) * 2
        )
        _, label = connected_components(graph, directed=False)
    else:
        _, label = np.unique(verts, axis=0, return_inverse=True)
        label = label.reshape(-1)
    _, first, inverse = np.unique(label, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    order = np.argsort(first)
    rank[order] = np.arange(len(first))
    new_id = rank[inverse.reshape(-1)]
    count = np.bincount(new_id)
    merged = np.stack([np.bincount(new_id, verts[:, c]) / count for c in range(3)], axis=1)
    faces = new_id[np.asarray(tri)]
    ok = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])
    return merged, faces[ok], first[order]


def subdivide(verts: NDArray[np.float64], tri: NDArray[np.int64], normals: NDArray[np.float64]):
    r"""One 1-to-4 subdivision: a new vertex on every edge, each face split into four.
    The new vertex of edge (i, j) is the midpoint of the cubic of Vlachos et al.'s
    PN triangles (2001) with the vertex normals,
    :math:`(x_i + x_j)/2 - (w_{ij} n_i + w_{ji} n_j)/8`, :math:`w_{ij} = (x_j - x_i)\cdot n_i`
    (on a sphere the chord's sagitta :math:`c^2/8R` to leading order). Returns
    ``(vertices, faces, edges)``, the new vertex ``N + e`` on ``edges[e]``."""
    edges = unique_edges(tri)
    a, b = verts[edges[:, 0]], verts[edges[:, 1]]
    na, nb = normals[edges[:, 0]], normals[edges[:, 1]]
    wab = np.einsum("ij,ij->i", b - a, na)
    wba = np.einsum("ij,ij->i", a - b, nb)
    mid = 0.5 * (a + b) - (wab[:, None] * na + wba[:, None] * nb) / 8.0
    n = len(verts)
    key = edges[:, 0] * n + edges[:, 1]

    def edge_vertex(p, q):
        k = np.minimum(p, q) * n + np.maximum(p, q)
        return n + np.searchsorted(key, k)

    v0, v1, v2 = tri[:, 0], tri[:, 1], tri[:, 2]
    m01, m12, m20 = edge_vertex(v0, v1), edge_vertex(v1, v2), edge_vertex(v2, v0)
    faces = np.concatenate(
        [
            np.stack([v0, m01, m20], 1),
            np.stack([v1, m12, m01], 1),
            np.stack([v2, m20, m12], 1),
            np.stack([m01, m12, m20], 1),
        ]
    )
    return np.concatenate([verts, mid]), faces, edges


def face_angles(verts: NDArray[np.float64], tri: NDArray[np.int64]) -> NDArray[np.float64]:
    """Interior angles ``(F, 3)`` in degrees, at each corner."""
    p = verts[tri]
    out = np.empty((len(tri), 3))
    for k in range(3):
        e1 = p[:, (k + 1) % 3] - p[:, k]
        e2 = p[:, (k + 2) % 3] - p[:, k]
        cos = np.einsum("ij,ij->i", e1, e2) / (
            np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
        )
        out[:, k] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return out


def local_edge_length(verts: NDArray[np.float64], tri: NDArray[np.int64]) -> NDArray[np.float64]:
    """Regional edge length at each vertex: the RMS length of its edges, averaged over
    the vertex and its 2-ring (a region of about 5 edges across, so one long edge does
    not decide, a coarse region does)."""
    e = unique_edges(tri)
    sq = np.sum((verts[e[:, 1]] - verts[e[:, 0]]) ** 2, axis=1)
    n = len(verts)
    deg = np.bincount(e.ravel(), minlength=n)
    rms = np.sqrt((np.bincount(e[:, 0], sq, n) + np.bincount(e[:, 1], sq, n)) / deg)
    i, j = ring_pairs(tri, n)
    return (rms + np.bincount(i, rms[j], n)) / (1 + np.bincount(i, minlength=n))


def _splitmix64(x: NDArray[np.uint64]) -> NDArray[np.uint64]:
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def _lattice_normal(cells: NDArray[np.int64], seed: int) -> NDArray[np.float64]:
    """Standard normal values hashed from integer lattice points ``(n, 3)`` and `seed`."""
    c = cells.astype(np.uint64)  # two's complement: negative cells hash as well
    h = _splitmix64(np.full(len(c), np.uint64(seed)))
    for k in range(3):
        h = _splitmix64(h ^ c[:, k])
    u1 = ((h >> np.uint64(11)).astype(np.float64) + 1.0) / 2.0**53  # (0, 1]
    u2 = (_splitmix64(h) >> np.uint64(11)).astype(np.float64) / 2.0**53
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def spatial_noise(points: NDArray[np.float64], spacing: float, seed: int) -> NDArray[np.float64]:
    r"""Unit-variance Gaussian noise that is a function of the position alone: values
    hashed from a cubic lattice of `spacing` (:func:`_splitmix64` of the lattice point and
    `seed`), interpolated trilinearly and divided by :math:`\sqrt{\sum_c w_c^2}` of the
    eight weights, so every point's value is standard normal. Continuous in the
    position: the same surface stored with other vertex order or precision (OBJ float64,
    STL float32) gets the same noise to within its rounding."""
    q = np.asarray(points, dtype=float) / float(spacing)
    base = np.floor(q)
    frac = q - base
    base = base.astype(np.int64)
    total = np.zeros(len(q))
    norm = np.zeros(len(q))
    for corner in np.ndindex(2, 2, 2):
        off = np.array(corner)
        w = np.prod(np.where(off == 1, frac, 1.0 - frac), axis=1)
        total += w * _lattice_normal(base + off, seed)
        norm += w * w
    return total / np.sqrt(norm)


__all__ = [
    "BALL_CHUNK",
    "MIN_FIT_POINTS",
    "DEGENERATE_AREA",
    "ball_average",
    "ball_neighbours",
    "face_angles",
    "local_edge_length",
    "spatial_noise",
    "subdivide",
    "weld_vertices",
    "with_invariants",
    "curvature_invariants",
    "estimate_curvature",
    "estimate_curvature_quadric",
    "ring_pairs",
    "face_areas",
    "face_curvature",
    "gradient_matrix",
    "hat_gradients",
    "corner_areas",
    "lumped_mass",
    "mass_matrix",
    "rotation_between",
    "signed_volume",
    "stiffness_matrix",
    "unique_edges",
    "validate_mesh",
    "vertex_normals_max",
]
