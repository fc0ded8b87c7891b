"""Phase area fractions from lattice sites, shared by every surface (criteria and
thresholds in :mod:`gsh_pypde.morphology`, section "Phase area fractions").

A geometry passed here offers ``tree(points)`` (a scipy cKDTree over its distance),
``distance_bound(d)`` (the tree distance of a surface distance d), ``grid_points`` (the
points of the field, one per sample) and ``shape`` (the field's shape).
"""

from __future__ import annotations

import numpy as np

from .result import HEX_RADIUS, HEX_SHARE, LAB_SHARE, LATTICE_NEIGHBOURS, LATTICE_RADIUS

__all__ = ["lattice_sites", "phase_fractions", "share_label"]


def lattice_sites(geom, own, other, lam):
    """The centres in own with a hexagonal-like neighbourhood: at least
    LATTICE_NEIGHBOURS others of own within LATTICE_RADIUS wavelengths and none of
    other within HEX_RADIUS wavelengths."""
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
    """Mask of the field's points within distance dist of any of the centres."""
    if len(centres) == 0:
        return np.zeros(geom.shape, dtype=bool)
    bound = geom.distance_bound(dist)
    d, _ = geom.tree(centres).query(geom.grid_points, k=1, distance_upper_bound=bound)
    return np.isfinite(d).reshape(geom.shape)


def share_label(share: float, wrinkled: float) -> str:
    """Label of a hexagonal share of the wrinkled area (the decision rule)."""
    if wrinkled <= 0:
        return "flat"
    if share >= HEX_SHARE:
        return "hexagonal"
    return "labyrinth" if share <= LAB_SHARE else "hybrid"


def phase_fractions(geom, flat, weights, dimples, bumps, lam) -> tuple[dict, np.ndarray]:
    """Area fractions of the phases and the hexagonal mask.

    Args:
        geom: the geometry (module docstring).
        flat: mask of the flat points.
        weights: area weights of the points, summing to 1.
        dimples, bumps: centres of the inward dimples and outward bumps.
        lam: the wavelength.

    Returns:
        ``({area_fraction_hexagonal, area_fraction_labyrinth, area_fraction_flat,
        hexagonal_share, label}, hexagonal mask)``.
    """
    near_dimple = _near(geom, lattice_sites(geom, dimples, bumps, lam), HEX_RADIUS * lam)
    near_bump = _near(geom, lattice_sites(geom, bumps, dimples, lam), HEX_RADIUS * lam)
    hexa = (near_dimple ^ near_bump) & ~flat
    f_flat = float(np.sum(weights[flat]))
    f_hex = float(np.sum(weights[hexa]))
    f_lab = max(1.0 - f_flat - f_hex, 0.0)
    wrinkled = f_hex + f_lab
    share = f_hex / wrinkled if wrinkled > 0 else 0.0
    fractions = {
        "label": share_label(share, wrinkled),
        "area_fraction_hexagonal": f_hex,
        "area_fraction_labyrinth": f_lab,
        "area_fraction_flat": f_flat,
        "hexagonal_share": share,
    }
    return fractions, hexa
