"""Results and thresholds of the morphology analysis (criteria in :mod:`gsh_pypde.morphology`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from ..tools.io import jsonable

__all__ = ["LABELS", "MorphologyResult"]

LABELS = ("flat", "hexagonal", "labyrinth", "hybrid")

# Thresholds of the criteria; the reason for each is given in the module docstring.
FLAT_RATIO = 1e-3  # default flat_threshold / wavelength
FLAT_LOCAL = 0.1  # local amplitude below this fraction of the global one: flat
HEX_SHARE = 0.8  # h >= HEX_SHARE: 'hexagonal'
LAB_SHARE = 0.2  # h <= LAB_SHARE: 'labyrinth'
RING_RADIUS = 0.5  # ring-test radius / wavelength
RING_POINTS = 16  # samples on the ring
DEPTH_MIN = 0.25  # dimple depth / local amplitude (the envelope below)
ENVELOPE_RADIUS = 1.0  # local amplitude: max - min within this distance / wavelength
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
        amplitude: max u - min u (of the band-limited field of a grid with a spectral
            basis, :func:`~gsh_pypde.grids.field_extrema`; of the samples of an array
            given with a spacing or radius only).
        u_min, u_max, u_mean: extremes (as the amplitude) and area-weighted mean of u.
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
        return jsonable(asdict(self))

    def __repr__(self) -> str:
        return (
            f"MorphologyResult(label={self.label!r}, geometry={self.geometry!r}, "
            f"inward={self.inward}, amplitude={self.amplitude:.4g}, n_dimples={self.n_dimples}, "
            f"hexagonal_share={self.hexagonal_share:.3g}, wavelength={self.wavelength:.4g})"
        )
