r"""Morphology of a field on a closed triangle mesh (:class:`~gsh_pypde.grids.MeshGrid`).

The same questions as on the plane, the sphere and the torus, asked with the mesh's own
neighbourhoods: where are the inward dimples, how many neighbours does each have, where
are the 5- and 7-fold defects, and how does the pattern differ between regions of
different curvature. All criteria use :math:`v = u - \langle u\rangle` (area-weighted
mean) and the wavelength :math:`\lambda` (the ``wavelength`` argument, e.g.
``params.wavelength``; otherwise the Rayleigh quotient
:math:`k^2 = v^T K v / v^T m v` of the stiffness K and the vertex weights m, exact for
a single Laplacian eigenmode and the mean of :math:`k^2` over the power spectrum
otherwise, reported as ``dominant_wavelength``).

Dimples (the planar ring test on the surface)
---------------------------------------------
A candidate is a vertex whose value is at most the values of all its edge neighbours (a
local minimum over the 1-ring; ties are merged below) with :math:`v < 0`. Around it,
:math:`v` is sampled on a geodesic circle of radius :math:`\lambda/2`: the vertices at
chord distance :math:`\lambda/2 \pm w/2` (annulus width :math:`w = \max(0.2\lambda, 1.5\,\bar h)`,
:math:`\bar h` the mean edge, so that every sector holds a vertex at the coarsest
accepted mesh) whose normals are within 60 degrees of the candidate's (this keeps out
the far side of a thin part), binned into 16 sectors by their angle in the tangent
plane, one mean per sector. The chord of an arc of :math:`\lambda/2` is shorter than the
arc by :math:`(\lambda/2)^2/(24R^2)` relative, 0.2 % at R = 10 h. With these 16 ring
values the planar thresholds apply unchanged (:mod:`gsh_pypde.morphology`, reasons
there): depth ``mean(ring) - v_p >= 0.25 * local amplitude`` (max v - min v over the
vertices within :math:`\lambda / \bar h` edge hops, about one wavelength), roundness
``min(ring) - v_p >= 0.5 * (mean(ring) - v_p)``; a candidate with fewer than 12 occupied
sectors is refused (an unresolved neighbourhood). Candidates within :math:`\lambda/2`
of a deeper one are merged. Positions are the vertex positions (error at most half an
edge, 0.08 lambda at the coarsest accepted mesh). *Bumps* are the same construction on
:math:`-v`. The phase area fractions of the plane and the sphere (lattice sites, flat,
labyrinth; :mod:`gsh_pypde.morphology`) follow with chord distances and the heat
smoother's Gaussian, for the whole surface and per region.

Neighbours, defects and the charge
----------------------------------
On a closed surface of genus 0 that is star-shaped about its centroid (every face sees
it from the inside: spheres, ellipsoids, capsules, rounded cubes) the neighbours are
those of a triangulation of the dimple centres (:func:`~.triangulation.star_coordination`:
the convex hull of their radial projections onto a sphere, then Lawson flips to the
Delaunay triangulation of the surface points, which undoes the projection's distortion
of elongated shapes). Its charge :math:`\sum_i (6 - n_i)` is 12 by Euler's formula.
Other surfaces (a torus) keep the dual of the discrete geodesic Voronoi diagram on the
mesh: every vertex belongs to its nearest dimple by distance along mesh edges
(multi-source Dijkstra), two dimples are neighbours if an edge joins their cells, and
cells grow at most one wavelength (``VORONOI_REACH``) from their dimple, so that dimples
at the rim of a hexagonal domain do not get neighbours across a labyrinth. That dual is
not a triangulation: around a gap (a vacancy, a grain boundary) cells do not meet and
neighbours are lost. On sphere-like meshes it gave charges of 18-30 instead of 12
(measured: 18 for hexagons grown from noise on an icosphere of R = 40 h, 58-168 on the
reference mixtures of :mod:`~.reference`); on a torus the charge can miss its 0 the same way.
Reported: counts of 5-, 6-, 7-fold and other dimples, the 6-fold fraction and the
topological charge, next to the Euler-Poincare value :math:`6\chi` of the mesh
(:math:`\chi = V - E + F`: 12 on sphere-like surfaces, 0 on a torus).

Regions by curvature
--------------------
Default regions: where the Gaussian curvature K changes sign on more than 5 % of the
area (a torus), ``"K < 0"`` and ``"K > 0"`` (on the torus exactly the inner and outer
regions of :mod:`~.regional`); otherwise, if the mean curvature varies by more than 5 %
of its largest magnitude, ``"low |H|"`` and ``"high |H|"``, split at the middle of the
range of :math:`|H|` (a spheroid's equator and poles, a capsule's cylinder and caps);
a surface of constant curvature is one region, ``"all"``. ``regions=`` gives other
regions: a dict name -> boolean mask over the vertices (or a function of the vertex
positions returning it).

Per region, the two measures of the torus analysis (:mod:`~.regional`, same thresholds
and reasons):

* **isolated dimples**: the inward set :math:`\{u < 0.4\, m\}` with :math:`m` the
  minimum of u within about one wavelength of edge hops (where it reaches 0.1 of the
  0.1 % quantile :math:`u_{min}`; reasons in :mod:`~.regional`), split into connected
  components along mesh edges; components of area below :math:`0.6\lambda^2` are
  dimples. ``dimple_area_fraction`` is the share of the region's inward area that lies
  in dimples (1 hexagons, 0 labyrinth);
* **local stripe order** (``stripe_coherence``): the coherence
  :math:`C = (l_1 - l_2)/(l_1 + l_2) = \sqrt{2\,\mathrm{tr}J^2 - (\mathrm{tr}J)^2}/\mathrm{tr}J`
  of the structure tensor :math:`J = G_\sigma * (\nabla u \otimes \nabla u)` projected
  on the tangent plane (face gradients, averaged to the vertices by area, then smoothed
  by four implicit heat steps of total time :math:`\sigma^2/2`, :math:`\sigma = \lambda/2`:
  a Gaussian of width sigma up to the damping of the ripple at :math:`2k`, 8e-4 of it
  left against 3e-9 for the true Gaussian), area-averaged. Stripes give C near 1,
  hexagons and isotropic labyrinths small values;

and the dimple counts and coordination of the dimples whose centre lies in the region,
and the region's curvature range. Region labels follow the torus convention: ``"flat"``
below an amplitude of 1e-2 wavelength, ``"hexagonal"`` for a dimple area fraction
>= 0.9, ``"labyrinth"`` for <= 0.3, ``"hybrid"`` between; the whole surface gets the
regions' common label, or ``"hybrid"`` when they differ. The inward-set measure reads
inward patterns; up-hexagons (u > 0 bumps) form one connected inward honeycomb and read
as labyrinth, which ``n_bumps`` against ``n_dimples`` tells apart.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy import spatial
from scipy.sparse.csgraph import connected_components, dijkstra

from ..grids.views import grid_view
from ..tools.io import jsonable
from . import regional
from .phases import phase_fractions
from .regional import (
    COHERENCE_SIGMA,
    DIMPLE_AREA,
    FLAT_RATIO,
    HEX_FRACTION,
    LAB_FRACTION,
    curvature_regions,
    inward_mask,
)
from .result import (
    DEPTH_MIN,
    ENVELOPE_RADIUS,
    FLAT_LOCAL,
    MERGE_RADIUS,
    RING_POINTS,
    RING_RADIUS,
    ROUNDNESS_MIN,
    SMOOTH_SIGMA,
)
from .triangulation import is_star_shaped, star_coordination

__all__ = [
    "MeshMorphology",
    "default_regions",
    "heat_smoother",
    "mesh_morphology",
    "mesh_stripe_coherence",
]

#: annulus width of the ring test / wavelength (at least RING_EDGES mean edges)
RING_WIDTH = 0.2
RING_EDGES = 1.5
#: fewest occupied sectors (of RING_POINTS) for a resolved ring
RING_MIN_SECTORS = 12
#: normals within this angle (cosine) of the candidate's belong to its ring
RING_NORMAL_COS = 0.5
#: Voronoi cells grow at most this far from their dimple (/ wavelength)
VORONOI_REACH = 1.0
#: implicit heat steps of the structure-tensor smoothing
SMOOTH_STEPS = 4


@dataclass(frozen=True)
class MeshMorphology:
    """Result of :func:`mesh_morphology` (criteria in the module docstring).

    Attributes:
        label: the regions' common label, or 'hybrid' if they differ ('flat' if the
            whole field is flat).
        description: e.g. ``"low |H|: labyrinth, high |H|: hexagonal"``.
        geometry: 'mesh'.
        inward: True if there are at least as many dimples as bumps (None: neither).
        amplitude, u_min, u_max, u_mean: of the field.
        wavelength: the wavelength of the criteria; dominant_wavelength: measured.
        level: the inward level of the isolated-dimple measure.
        n_dimples, n_bumps: inward dimples and outward bumps.
        dimple_positions: centres (x, y, z); dimple_depths: mean(ring) - v there.
        coordination: Delaunay neighbour count of each dimple.
        n_5fold, n_6fold, n_7fold, n_other_fold, fraction_6fold: their statistics.
        topological_charge: sum of (6 - n); expected_charge: 6 chi of the mesh.
        area_fraction_hexagonal, area_fraction_labyrinth, area_fraction_flat,
            hexagonal_share: the lattice-site phase fractions of the plane and the
            sphere (:mod:`gsh_pypde.morphology`), on the whole surface; per region too.
        regions: per region name a dict of its measures and label.
    """

    label: str
    description: str
    geometry: str
    inward: bool | None
    amplitude: float
    u_min: float
    u_max: float
    u_mean: float
    wavelength: float
    dominant_wavelength: float | None
    level: float
    n_dimples: int
    n_bumps: int
    dimple_positions: tuple[tuple[float, float, float], ...]
    dimple_depths: tuple[float, ...]
    coordination: tuple[int, ...]
    n_5fold: int
    n_6fold: int
    n_7fold: int
    n_other_fold: int
    fraction_6fold: float
    topological_charge: int
    expected_charge: int
    area_fraction_hexagonal: float
    area_fraction_labyrinth: float
    area_fraction_flat: float
    hexagonal_share: float
    regions: dict[str, dict[str, Any]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for JSON (lists instead of tuples, None instead of nan)."""
        return jsonable(asdict(self))

    def __repr__(self) -> str:
        return (
            f"MeshMorphology(label={self.label!r}, description={self.description!r}, "
            f"n_dimples={self.n_dimples}, charge={self.topological_charge} "
            f"(expected {self.expected_charge}), wavelength={self.wavelength:.4g})"
        )


# ---------------------------------------------------------------------- mesh helpers
def _edge_graph(grid: Any) -> sp.csr_matrix:
    """Symmetric vertex adjacency weighted by edge length."""
    e, w, n = grid.edges, grid.edge_lengths, grid.num_vertices
    graph = sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n))
    return sp.csr_matrix(graph + graph.T)


def _ring_minima(grid: Any, graph: sp.csr_matrix, w: np.ndarray) -> np.ndarray:
    """Vertices whose value is at most all their edge neighbours' and below 0 (a tie of
    two vertices keeps both: the merge step makes them one dimple)."""
    indptr, nbr = graph.indptr, graph.indices
    neigh_min = np.minimum.reduceat(w[nbr], indptr[:-1])
    return np.flatnonzero((w <= neigh_min) & (w < 0))


def _ring_values(grid: Any, tree: Any, w: np.ndarray, cand: np.ndarray, lam: float):
    """Sector means of w on the ring of radius lambda/2 around each candidate:
    ``(mean, min, occupied sectors)``."""
    x, normals = grid.vertices, grid.vertex_normals
    radius = RING_RADIUS * lam
    half = 0.5 * max(RING_WIDTH * lam, RING_EDGES * grid.mean_edge_length)
    out = np.full((len(cand), 3), np.nan)
    lists = tree.query_ball_point(x[cand], radius + half)
    n = normals[cand]
    ref = np.zeros_like(n)
    ref[np.abs(n[:, 2]) < 0.9, 2] = 1.0
    ref[np.abs(n[:, 2]) >= 0.9, 0] = 1.0
    e1 = np.cross(n, ref)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(n, e1)
    for k, (i, idx) in enumerate(zip(cand, lists, strict=True)):
        idx = np.asarray(idx)
        d = x[idx] - x[i]
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))
        sel = (np.abs(dist - radius) <= half) & (normals[idx] @ n[k] > RING_NORMAL_COS)
        if not np.any(sel):
            out[k, 2] = 0
            continue
        ang = np.arctan2(d[sel] @ e2[k], d[sel] @ e1[k])
        sector = np.floor((ang + np.pi) / (2 * np.pi) * RING_POINTS).astype(int) % RING_POINTS
        counts = np.bincount(sector, minlength=RING_POINTS)
        sums = np.bincount(sector, weights=w[idx[sel]], minlength=RING_POINTS)
        occ = counts > 0
        vals = sums[occ] / counts[occ]
        out[k] = (vals.mean(), vals.min(), occ.sum())
    return out


def _hop_extremes(graph: sp.csr_matrix, w: np.ndarray, hops: int) -> tuple[np.ndarray, ...]:
    """``(min, max)`` of w over the vertices within `hops` edges of each vertex."""
    indptr, nbr = graph.indptr, graph.indices
    lo, hi = w.copy(), w.copy()
    for _ in range(hops):
        lo = np.minimum(lo, np.minimum.reduceat(lo[nbr], indptr[:-1]))
        hi = np.maximum(hi, np.maximum.reduceat(hi[nbr], indptr[:-1]))
    return lo, hi


def _envelope_hops(grid: Any, lam: float, radius: float = ENVELOPE_RADIUS) -> int:
    """Edge hops that reach `radius` wavelengths (at the mean edge length)."""
    return max(1, math.ceil(radius * lam / grid.mean_edge_length))


def _extrema(grid: Any, graph, tree, w: np.ndarray, lam: float, local: np.ndarray):
    """Vertex ids and depths of the round isolated minima of w (module docstring);
    `local` is the reference amplitude of the depth test at every vertex."""
    cand = _ring_minima(grid, graph, w)
    if len(cand) == 0:
        return cand, np.zeros(0)
    ring = _ring_values(grid, tree, w, cand, lam)
    wp = w[cand]
    depth = ring[:, 0] - wp
    rise = ring[:, 1] - wp
    with np.errstate(invalid="ignore"):
        ok = (ring[:, 2] >= RING_MIN_SECTORS) & (depth >= DEPTH_MIN * local[cand])
        ok &= rise >= ROUNDNESS_MIN * depth
    cand, depth = cand[ok], depth[ok]
    order = np.argsort(w[cand], kind="stable")
    cand, depth = cand[order], depth[order]
    keep = np.ones(len(cand), dtype=bool)
    if len(cand) > 1:
        sub = spatial.cKDTree(grid.vertices[cand])
        for i in range(len(cand)):
            if keep[i]:
                for j in sub.query_ball_point(grid.vertices[cand[i]], MERGE_RADIUS * lam):
                    if j > i:
                        keep[j] = False
    return cand[keep], depth[keep]


def _coordination(graph: sp.csr_matrix, grid: Any, sites: np.ndarray, lam: float) -> np.ndarray:
    """Neighbour counts of the sites (module docstring): their degrees in a triangulation
    on a star-shaped surface of genus 0, else from their geodesic Voronoi cells."""
    if len(sites) < 4:
        return np.zeros(0, dtype=int)
    centre = grid.vertex_weights @ grid.vertices / np.sum(grid.vertex_weights)
    if _euler_characteristic(grid) == 2 and is_star_shaped(grid.vertices, grid.faces, centre):
        return star_coordination(grid.vertices[sites], centre)
    _, _, owner = dijkstra(
        graph,
        directed=False,
        indices=sites,
        min_only=True,
        return_predecessors=True,
        limit=VORONOI_REACH * lam,
    )
    index = np.full(grid.num_vertices, -1)
    index[sites] = np.arange(len(sites))
    cell = np.where(owner >= 0, index[np.maximum(owner, 0)], -1)
    a, b = cell[grid.edges[:, 0]], cell[grid.edges[:, 1]]
    sel = (a >= 0) & (b >= 0) & (a != b)
    pairs = np.unique(np.sort(np.stack([a[sel], b[sel]], axis=1), axis=1), axis=0)
    return np.bincount(pairs.ravel(), minlength=len(sites))


def _euler_characteristic(grid: Any) -> int:
    return int(grid.num_vertices - len(grid.edges) + grid.num_faces)


def heat_smoother(grid: Any, sigma: float) -> Callable[[np.ndarray], np.ndarray]:
    """``smooth(values)``: a Gaussian of width sigma on the mesh, as four implicit heat
    steps of total time sigma^2 / 2 (module docstring); values ``(N,)`` or ``(N, k)``."""
    tau = 0.5 * sigma**2 / SMOOTH_STEPS
    m = grid.vertex_weights
    # symmetric positive definite: SuperLU's symmetric mode (as the IMEX stepper's)
    solve = spla.splu(
        sp.csc_matrix(sp.diags(m) + tau * grid.stiffness),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    ).solve

    def smooth(values: np.ndarray) -> np.ndarray:
        out = np.asarray(values, dtype=float)
        scale = m[:, None] if out.ndim == 2 else m
        for _ in range(SMOOTH_STEPS):
            out = solve(scale * out)
        return out

    return smooth


def mesh_stripe_coherence(
    u: np.ndarray, grid: Any, wavelength: float, smooth: Callable | None = None
) -> np.ndarray:
    """Coherence of the smoothed structure tensor of grad u at the vertices (module doc);
    `smooth` is a :func:`heat_smoother` of width ``wavelength / 2`` (built if None)."""
    sigma = COHERENCE_SIGMA * wavelength
    smooth = heat_smoother(grid, sigma) if smooth is None else smooth
    g = grid.gradient(u)  # (F, 3)
    jf = g[:, :, None] * g[:, None, :]
    nv, nf = grid.num_vertices, grid.num_faces
    rows = grid.faces.ravel()
    cols = np.repeat(np.arange(nf), 3)
    avg = sp.csr_matrix((np.repeat(grid.face_areas, 3), (rows, cols)), shape=(nv, nf))
    avg = sp.diags(1.0 / np.asarray(avg.sum(axis=1)).ravel()) @ avg
    iu = np.triu_indices(3)
    comp = smooth(avg @ jf[:, iu[0], iu[1]])  # (N, 6)
    j = np.empty((nv, 3, 3))
    j[:, iu[0], iu[1]] = comp
    j[:, iu[1], iu[0]] = comp
    n = grid.vertex_normals
    proj = np.eye(3) - n[:, :, None] * n[:, None, :]
    jt = proj @ j @ proj
    # tangent tensors averaged over a curved window lose (kappa sigma)^2 of their part
    # along each principal direction to the normal: restore it (first order)
    c = grid.curvature @ grid.curvature
    jt += (0.5 * sigma * sigma) * (c @ jt + jt @ c)
    tr = np.trace(jt, axis1=1, axis2=2)
    tr2 = np.einsum("nij,nji->n", jt, jt)
    aniso = np.sqrt(np.maximum(2 * tr2 - tr * tr, 0.0))
    out = np.zeros(nv)
    np.divide(aniso, tr, out=out, where=tr > 1e-300)
    return np.minimum(out, 1.0)


# ---------------------------------------------------------------------- regions
def default_regions(grid: Any) -> dict[str, np.ndarray]:
    """Regions by curvature (module docstring): K sign, halves of ``|H|``, or one region."""
    inv = grid.curvature_invariants()
    return curvature_regions(inv["K"], inv["H"], grid.vertex_weights)


def _regions(grid: Any, regions: Any) -> dict[str, np.ndarray]:
    if regions is None:
        return default_regions(grid)
    out = {}
    for name, spec in dict(regions).items():
        mask = spec(grid.vertices) if callable(spec) else spec
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (grid.num_vertices,):
            raise ValueError(
                f"region {name!r}: need one boolean per vertex ({grid.num_vertices},), got "
                f"shape {mask.shape}"
            )
        out[str(name)] = mask
    return out


def _region_label(frac: float, amp: float, flat: float) -> str:
    if amp < flat or not math.isfinite(frac):
        return "flat"
    if frac >= HEX_FRACTION:
        return "hexagonal"
    return "labyrinth" if frac <= LAB_FRACTION else "hybrid"


def _inward_components(grid: Any, graph, u: np.ndarray, lam: float):
    """``(level, component id per vertex (-1 outside), dimple mask)`` of the inward set."""
    hops = _envelope_hops(grid, lam, regional.LEVEL_RADIUS)
    level, mask = inward_mask(u, _hop_extremes(graph, u, hops)[0])
    comp = np.full(grid.num_vertices, -1)
    if not np.any(mask):
        return level, comp, np.zeros(grid.num_vertices, dtype=bool)
    inward = np.flatnonzero(mask)
    sub = graph[inward][:, inward]
    ncomp, lab = connected_components(sub, directed=False)
    comp[inward] = lab
    area = np.bincount(lab, weights=grid.vertex_weights[inward], minlength=ncomp)
    dimple = np.zeros(grid.num_vertices, dtype=bool)
    dimple[inward] = area[lab] < DIMPLE_AREA * lam * lam
    return level, comp, dimple


def _fold_counts(coord: np.ndarray) -> dict[str, Any]:
    n = len(coord)
    return {
        "n_5fold": int(np.sum(coord == 5)),
        "n_6fold": int(np.sum(coord == 6)),
        "n_7fold": int(np.sum(coord == 7)),
        "n_other_fold": int(np.sum((coord < 5) | (coord > 7))),
        "fraction_6fold": float(np.sum(coord == 6)) / n if n else math.nan,
    }


def _region_stats(grid, u, masks, lam, flat, comp, dimple, coherence, dimples, coord):
    inv = grid.curvature_invariants()
    m = grid.vertex_weights
    has_coord = len(coord) == len(dimples)
    out: dict[str, dict[str, Any]] = {}
    for name, reg in masks.items():
        area = float(np.sum(m[reg]))
        inward = float(np.sum(m[reg & (comp >= 0)]))
        in_dimples = float(np.sum(m[reg & dimple]))
        frac = in_dimples / inward if inward > 0 else math.nan
        amp = float(np.ptp(u[reg])) if np.any(reg) else 0.0
        here = reg[dimples] if len(dimples) else np.zeros(0, dtype=bool)
        n_here = int(np.sum(here))
        stats = {
            "area": area,
            "H_min": float(inv["H"][reg].min()) if np.any(reg) else math.nan,
            "H_max": float(inv["H"][reg].max()) if np.any(reg) else math.nan,
            "H_mean": float(np.sum(m[reg] * inv["H"][reg]) / area) if area > 0 else math.nan,
            "K_mean": float(np.sum(m[reg] * inv["K"][reg]) / area) if area > 0 else math.nan,
            "dimples": n_here,
            "dimples_per_lambda2": n_here * lam * lam / area if area > 0 else math.nan,
            "dimple_area_fraction": frac,
            "stripe_coherence": float(np.sum(m[reg] * coherence[reg]) / area)
            if area > 0
            else math.nan,
            "amplitude": amp,
            **_fold_counts(coord[here] if has_coord else np.zeros(0, dtype=int)),
        }
        stats["label"] = _region_label(frac, amp, flat)
        out[name] = stats
    return out


# ---------------------------------------------------------------------- analysis
def _measured_wavelength(grid: Any, v: np.ndarray) -> float | None:
    den = float(np.dot(grid.vertex_weights, v * v))
    num = float(v @ (grid.stiffness @ v))
    if den <= 0 or num <= 0:
        return None
    return 2 * math.pi / math.sqrt(num / den)


class _MeshPoints:
    """The vertices as a geometry of :mod:`.phases` (chord distances: shorter than the
    geodesic ones by (d / 2R)^2 / 6 relative, 0.5 % at d = 1.5 lambda on R = 40 h)."""

    def __init__(self, grid: Any):
        self.grid_points = grid.vertices
        self.shape = (grid.num_vertices,)

    def tree(self, pts: np.ndarray) -> spatial.cKDTree:
        return spatial.cKDTree(pts)

    def distance_bound(self, dist: float) -> float:
        return dist


def _patterns(grid: Any, graph, v: np.ndarray, lam: float, amplitude: float, flat: float):
    """Dimples, bumps, stripe coherence and the lattice-site phases of v = u - <u>."""
    nv = grid.num_vertices
    if amplitude <= flat:
        none = np.zeros(0, dtype=int)
        fractions = dict(area_fraction_hexagonal=0.0, area_fraction_labyrinth=0.0,
                         area_fraction_flat=1.0, hexagonal_share=0.0)  # fmt: skip
        return {
            "dimples": none,
            "bumps": none,
            "depths": np.zeros(0),
            "coherence": np.zeros(nv),
            "fractions": fractions,
            "hexa": np.zeros(nv, dtype=bool),
            "flat": np.ones(nv, dtype=bool),
        }
    tree = spatial.cKDTree(grid.vertices)
    smooth = heat_smoother(grid, SMOOTH_SIGMA * lam)
    lo, hi = _hop_extremes(graph, v, _envelope_hops(grid, lam))
    local = np.maximum(hi - lo, FLAT_LOCAL * amplitude)
    dimples, depths = _extrema(grid, graph, tree, v, lam, local)
    bumps, _ = _extrema(grid, graph, tree, -v, lam, local)
    rms = 2 * math.sqrt(2) * np.sqrt(np.maximum(smooth(v * v), 0.0))
    flat_mask = rms < max(flat, FLAT_LOCAL * amplitude)
    weights = grid.vertex_weights / np.sum(grid.vertex_weights)
    points = grid.vertices
    fractions, hexa = phase_fractions(
        _MeshPoints(grid), flat_mask, weights, points[dimples], points[bumps], lam
    )
    fractions.pop("label")
    return {
        "dimples": dimples,
        "bumps": bumps,
        "depths": depths,
        "coherence": mesh_stripe_coherence(v, grid, lam, smooth),
        "fractions": fractions,
        "hexa": hexa,
        "flat": flat_mask,
    }


def _region_phases(m: np.ndarray, reg: np.ndarray, hexa: np.ndarray, flat: np.ndarray) -> dict:
    """Lattice-site phase fractions of one region (of its area)."""
    area = float(np.sum(m[reg]))
    if area <= 0:
        return {"area_fraction_hexagonal": math.nan, "area_fraction_labyrinth": math.nan,
                "area_fraction_flat": math.nan, "hexagonal_share": math.nan}  # fmt: skip
    f_hex = float(np.sum(m[reg & hexa])) / area
    f_flat = float(np.sum(m[reg & flat])) / area
    f_lab = max(1.0 - f_hex - f_flat, 0.0)
    return {
        "area_fraction_hexagonal": f_hex,
        "area_fraction_labyrinth": f_lab,
        "area_fraction_flat": f_flat,
        "hexagonal_share": f_hex / (f_hex + f_lab) if f_hex + f_lab > 0 else 0.0,
    }


def mesh_morphology(
    u: Any,
    grid: Any = None,
    wavelength: float | None = None,
    *,
    flat_threshold: float | None = None,
    regions: dict[str, np.ndarray | Callable] | None = None,
) -> MeshMorphology:
    """Dimples, defects and regional measures of a field on a mesh (module docstring).

    Args:
        u: a ScalarField on a :class:`~gsh_pypde.grids.MeshGrid`, or its vertex values
            with ``grid``.
        grid: the mesh of plain values.
        wavelength: the pattern wavelength (e.g. ``params.wavelength``); None: measured.
        flat_threshold: amplitude below which the field or a region is flat (default
            1e-2 wavelength, as on the torus).
        regions: name -> vertex mask (or function of the vertex positions); default:
            regions by curvature.
    """
    if hasattr(u, "grid") and hasattr(u, "data"):
        grid = u.grid if grid is None else grid
        u = u.data
    if grid is None or grid_view(grid) != "mesh":
        raise ValueError("mesh_morphology needs a field on a MeshGrid (or values and grid=)")
    u = np.asarray(u, dtype=float)
    if u.shape != (grid.num_vertices,) or not np.all(np.isfinite(u)):
        raise ValueError(
            f"need finite values, one per vertex ({grid.num_vertices},), got shape {u.shape}"
        )
    m = grid.vertex_weights
    u_mean = float(np.dot(m, u) / np.sum(m))
    v = u - u_mean
    lam_meas = _measured_wavelength(grid, v)
    lam = float(wavelength) if wavelength is not None else lam_meas
    if lam is None or not (math.isfinite(lam) and lam > 0):
        raise ValueError(f"wavelength must be a number > 0, got {wavelength!r}")
    flat = FLAT_RATIO * lam if flat_threshold is None else float(flat_threshold)
    amplitude = float(np.ptp(u))
    masks = _regions(grid, regions)
    graph = _edge_graph(grid)
    pat = _patterns(grid, graph, v, lam, amplitude, flat)
    dimples, bumps = pat["dimples"], pat["bumps"]
    coord = _coordination(graph, grid, dimples, lam)
    level, comp, dimple_mask = _inward_components(grid, graph, u, lam)
    reg = _region_stats(
        grid, u, masks, lam, flat, comp, dimple_mask, pat["coherence"], dimples, coord
    )
    for name, mask in masks.items():
        reg[name].update(_region_phases(m, mask, pat["hexa"], pat["flat"]))
    labels = {r["label"] for r in reg.values()}
    label = labels.pop() if len(labels) == 1 else "hybrid"
    return MeshMorphology(
        label="flat" if amplitude <= flat else label,
        description=", ".join(f"{k}: {r['label']}" for k, r in reg.items()),
        geometry="mesh",
        inward=None if len(dimples) + len(bumps) == 0 else bool(len(dimples) >= len(bumps)),
        amplitude=amplitude,
        u_min=float(u.min()),
        u_max=float(u.max()),
        u_mean=u_mean,
        wavelength=lam,
        dominant_wavelength=lam_meas,
        level=level,
        n_dimples=len(dimples),
        n_bumps=len(bumps),
        dimple_positions=tuple(tuple(float(c) for c in grid.vertices[i]) for i in dimples),
        dimple_depths=tuple(float(d) for d in pat["depths"]),
        coordination=tuple(int(c) for c in coord),
        **_fold_counts(coord),
        topological_charge=int(np.sum(6 - coord)),
        expected_charge=6 * _euler_characteristic(grid),
        **pat["fractions"],
        regions=reg,
    )
