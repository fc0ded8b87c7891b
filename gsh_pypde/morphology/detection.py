"""Detection of dimples, lattice sites and phases; :func:`analyze` and :func:`classify`.

The criteria and their thresholds are explained in :mod:`gsh_pypde.morphology`.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..grids.bases import field_extrema
from ..grids.views import grid_view
from ..tools.validation import check_positive
from .geometry import prepare
from .mesh import MeshMorphology, mesh_morphology
from .phases import phase_fractions
from .regional import RegionalMorphology, regional_morphology
from .result import (
    DEPTH_MIN,
    ENVELOPE_RADIUS,
    FLAT_LOCAL,
    FLAT_RATIO,
    MERGE_RADIUS,
    RING_RADIUS,
    ROUNDNESS_MIN,
    SMOOTH_SIGMA,
    MorphologyResult,
)

__all__ = ["analyze", "classify"]


def local_amplitude(geom, v, lam, amplitude):
    """The local peak-to-peak amplitude ``max v - min v`` within ENVELOPE_RADIUS
    wavelengths of each point, at least FLAT_LOCAL of the global amplitude."""
    lo, hi = geom.envelope(v, ENVELOPE_RADIUS * lam)
    return np.maximum(hi - lo, FLAT_LOCAL * amplitude)


def _extrema(geom, w, lam, local):
    """Centres (geometry points) and depths of the round isolated minima of w < 0; the
    depth test is relative to the local amplitude ``local`` at the candidate."""
    idx = geom.candidates(w)
    if len(idx) == 0:
        return np.zeros((0, geom.grid_points.shape[1])), np.zeros(0)
    fidx = geom.refine(w, idx)
    ring = geom.ring(w, fidx, RING_RADIUS * lam)
    wp = w[tuple(idx.T)]
    depth = ring.mean(axis=1) - wp
    rise = ring.min(axis=1) - wp
    ok = (depth >= DEPTH_MIN * local[tuple(idx.T)]) & (rise >= ROUNDNESS_MIN * depth)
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


def _statistics(data: np.ndarray, geom) -> dict:
    """Amplitude, extremes, area-weighted mean, asymmetry and skewness of u."""
    weights = geom.weights()
    u_mean = float(np.sum(weights * data))
    v = data - u_mean
    u_min, u_max = float(data.min()), float(data.max())
    v_min, v_max = float(v.min()), float(v.max())
    std = math.sqrt(float(np.sum(weights * v * v)))
    return {
        "v": v,
        "weights": weights,
        "amplitude": u_max - u_min,
        "u_min": u_min,
        "u_max": u_max,
        "u_mean": u_mean,
        "asymmetry": -v_min / v_max if v_max > 0 else math.inf,
        "skewness": float(np.sum(weights * (v / std) ** 3)) if std > 0 else 0.0,
    }


def _wavelengths(geom, v, amplitude, wavelength, flat_threshold) -> tuple:
    """(lambda used, measured, its resolution, flat threshold)."""
    lam_meas, lam_res = geom.dominant_wavelength(v) if amplitude > 0 else (None, None)
    if wavelength is not None:
        lam = check_positive("wavelength", wavelength)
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
    return lam, lam_meas, lam_res, flat_tol


_FLAT = dict(
    label="flat", inward=None, n_dimples=0, dimple_positions=(), dimple_depths=(), n_bumps=0,
    coordination=(), n_5fold=0, n_6fold=0, n_7fold=0, n_other_fold=0,
    fraction_6fold=math.nan, topological_charge=0, area_fraction_hexagonal=0.0,
    area_fraction_labyrinth=0.0, area_fraction_flat=1.0, hexagonal_share=0.0,
)  # fmt: skip


def _phases(geom, v, weights, dimples, bumps, lam, amplitude, flat_tol) -> dict:
    """Phase area fractions and the label (module docstring, decision rule)."""
    local = 2 * math.sqrt(2) * np.sqrt(np.maximum(geom.smooth(v * v, SMOOTH_SIGMA * lam), 0))
    flat = local < max(flat_tol, FLAT_LOCAL * amplitude)
    return phase_fractions(geom, flat, weights, dimples, bumps, lam)[0]


def _lattice(geom, dimples, depths, bumps) -> dict:
    """Counts, positions and Delaunay coordination of the dimples."""
    coord = geom.coordination(dimples)
    n_d, n_b, n_coord = len(dimples), len(bumps), len(coord)
    return {
        "inward": None if n_d + n_b == 0 else bool(n_d >= n_b),
        "n_dimples": n_d,
        "dimple_positions": tuple(
            (float(a), float(b)) for a, b in geom.output_positions(dimples).reshape(-1, 2)
        ),
        "dimple_depths": tuple(float(d) for d in depths),
        "n_bumps": n_b,
        "coordination": tuple(int(c) for c in coord),
        "n_5fold": int(np.sum(coord == 5)),
        "n_6fold": int(np.sum(coord == 6)),
        "n_7fold": int(np.sum(coord == 7)),
        "n_other_fold": int(np.sum((coord < 5) | (coord > 7))),
        "fraction_6fold": float(np.sum(coord == 6)) / n_coord if n_coord else math.nan,
        "topological_charge": int(np.sum(6 - coord)),
    }


def analyze(
    field_or_array,
    *,
    grid=None,
    spacing=None,
    radius=None,
    wavelength: float | None = None,
    flat_threshold: float | None = None,
) -> MorphologyResult | RegionalMorphology | MeshMorphology:
    """Analyse the morphology of a wrinkling field u (positive outward).

    Args:
        field_or_array: a py-pde ScalarField (periodic 2D CartesianGrid, sphere surface
            grid, surface of revolution such as the torus or a spheroid, or triangle
            mesh: the kind is :func:`gsh_pypde.grids.grid_view`) or a 2D array.
        grid: grid of a plain array (instead of spacing/radius).
        spacing: dx or (dx, dy) of a periodic planar patch given as an array.
        radius: sphere radius R of an array on the (theta, phi) grid.
        wavelength: pattern wavelength lambda used by the local criteria; measured from
            the spectrum if None (required on a surface of revolution).
        flat_threshold: amplitude below which the field is flat (default
            ``1e-3 * wavelength``).

    Returns:
        MorphologyResult (a :class:`~.regional.RegionalMorphology` on a surface of
        revolution, a :class:`~.mesh.MeshMorphology` on a mesh); see the module
        docstrings for the criteria and thresholds.

    Raises:
        ValueError: unsupported or invalid input (not 2D, non-finite, non-periodic
            Cartesian grid, neither spacing nor radius for an array, ...).
    """
    g = getattr(field_or_array, "grid", grid)
    view = None if g is None else grid_view(g)
    if view == "mesh":
        return mesh_morphology(field_or_array, grid, wavelength, flat_threshold=flat_threshold)
    if view == "revolution":  # regions of different curvature
        if wavelength is None:
            raise ValueError("a field on a surface of revolution needs wavelength= to analyse")
        return regional_morphology(field_or_array, grid, wavelength, flat_threshold=flat_threshold)
    data, geom = prepare(field_or_array, grid, spacing, radius)
    stats = _statistics(data, geom)
    if g is not None:  # extremes of the band-limited field
        u_min, u_max = field_extrema(field_or_array, g)
        stats.update(amplitude=u_max - u_min, u_min=u_min, u_max=u_max)
    v, weights, amplitude = stats.pop("v"), stats.pop("weights"), stats["amplitude"]
    lam, lam_meas, lam_res, flat_tol = _wavelengths(geom, v, amplitude, wavelength, flat_threshold)
    common = dict(
        geometry=geom.name,
        wavelength=lam,
        dominant_wavelength=lam_meas,
        wavelength_resolution=lam_res,
        flat_threshold=flat_tol,
        **stats,
    )
    if amplitude <= flat_tol or not math.isfinite(lam):
        return MorphologyResult(**_FLAT, **common)
    if lam < 4 * geom.max_spacing:
        warnings.warn(
            f"the wavelength {lam:g} is resolved by fewer than 4 grid points "
            f"(spacing {geom.max_spacing:g}): the dimple ring test is unreliable",
            stacklevel=2,
        )
    local = local_amplitude(geom, v, lam, amplitude)
    dimples, depths = _extrema(geom, v, lam, local)
    bumps, _ = _extrema(geom, -v, lam, local)
    phases = _phases(geom, v, weights, dimples, bumps, lam, amplitude, flat_tol)
    return MorphologyResult(**phases, **_lattice(geom, dimples, depths, bumps), **common)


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
