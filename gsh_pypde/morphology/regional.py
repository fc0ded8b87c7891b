r"""Regional morphology on surfaces of revolution (the torus of SI Fig. S2, spheroids).

Where the curvature varies, so may the pattern. The regions follow the curvature, by
the rule the meshes use too (:func:`curvature_regions`): where the Gaussian curvature
changes sign (a torus) the inner saddle region (:math:`\cos\theta_2 < 0`,
:math:`\mathcal K < 0`) and the outer region (:math:`\mathcal K > 0`); else, where the
mean curvature varies by more than 5 % (a spheroid), its halves split at the middle of
the range of :math:`|\mathcal H|`, named ``"poles"`` and ``"equator"`` (the poles are
the more curved half of a prolate spheroid, the flatter half of an oblate one); a
sphere is one region, ``"all"``. On a doubled profile (sphere, spheroid) the measures
are taken on the first copy, :math:`\theta_2 \in (0, \pi)`, which covers the surface
once; its components are joined across each pole (the points of the ring next to a
pole lie within a cell of each other).

Two measures per region, both reported because neither alone reads the whole Fig. S2
sequence:

**Isolated dimples** (a heuristic, stated here so the numbers can be judged): the
inward set :math:`\{u < 0.4\, m(\mathbf x)\}`, with :math:`m(\mathbf x)` the minimum of
u within one wavelength (a box of half-width :math:`\lambda` in arc length along both
angles; ``LEVEL_RADIUS``), and only where :math:`m` reaches 0.1 of the global minimum
:math:`u_{min}` (the 0.1 % quantile of u; shallower wrinkles are treated as flat). The
level is local so that each pattern is cut at a fixed fraction of its own depth: with
one level of :math:`0.35\,u_{min}` for the whole surface (the rule before), stripes less
than 0.35 as deep as the deepest dimple had no inward area at all, and a surface with
weak stripes beside deep dimples read as hexagonal with dimple area fraction 1.00. The
saddles between neighbouring dimples of ideal hexagons lie at 1/3 of the dimple depth
(:math:`-\mathcal A` against :math:`-3\mathcal A`); the fraction 0.4 keeps the dimples
apart with a margin of 0.07 of the local depth (0.35 left 0.017, and read hexagons grown
from noise on an R = 80 h mesh sphere as 0.89 instead of 0.94: neighbours merged through
their saddles). Stripes beside deeper dimples are cut at the dimples' level within a
wavelength of them. The inward set is split into connected components (periodic in both
angles on a torus). A component with area below :math:`0.6\lambda^2` is a *dimple*
(isolated inward dimple of a hexagonal pattern; an ideal one covers about
:math:`0.2\lambda^2`), a larger one a *valley* (elongated, labyrinth-like). Per region:
the number of dimples per :math:`\lambda^2` of surface (a dimple counts in the region
holding most of its area), the fraction of the region's inward area that belongs to
dimples (``dimple_area_fraction``; stripes put 37 % of their area in valleys, ideal
hexagons about 18 % in dimples, so a region half hexagons and half stripes reads about
0.33, more where its weak stripes are cut at the dimples' level), and the count of
inward local minima per :math:`\lambda^2`. ``level`` reports :math:`0.4\,u_{min}`, the
level where the pattern is deepest.

**Local stripe order** (``stripe_coherence``): the coherence
:math:`C = \sqrt{(J_{11}-J_{22})^2 + 4J_{12}^2} / (J_{11}+J_{22})` of the structure
tensor :math:`J = G_\sigma * (\nabla u \otimes \nabla u)` (gradient in the orthonormal
frame :math:`(\partial_{\theta_1}/|r|, \partial_{\theta_2}/\sqrt g)`, Gaussian window
:math:`\sigma = \lambda/2` in arc length, separable), averaged over the region's area.
Stripes give C near 1 (one direction of grad u within a window), hexagons and isotropic
labyrinths small values.

Labels per region (conventions; the two measures are the measurement): ``"flat"`` if
the region's peak-to-peak amplitude is below ``flat_threshold`` (default 1e-2 of the
wavelength, slopes below about 1 %); else ``"hexagonal"`` for a dimple area fraction
>= 0.9, ``"labyrinth"`` for <= 0.3, ``"hybrid"`` in between. The label of the whole
surface is the regions' common label, or ``"hybrid"`` when they differ.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from ..tools.io import jsonable
from .result import FLAT_LOCAL

__all__ = [
    "REGION_SHARE",
    "RegionalMorphology",
    "curvature_regions",
    "inward_mask",
    "regional_morphology",
    "revolution_regions",
    "stripe_coherence",
]

#: thresholds of the regional labels and measures (module docstring)
LEVEL_FRACTION = 0.4
#: the level follows the minimum of u within this distance / wavelength
LEVEL_RADIUS = 1.0
DIMPLE_AREA = 0.6  # / lambda^2
HEX_FRACTION = 0.9
LAB_FRACTION = 0.3
FLAT_RATIO = 1e-2  # / wavelength
COHERENCE_SIGMA = 0.5  # / wavelength
#: regions by curvature: K < 0 on more than this area share, or ``|H|`` varying by more
#: than this fraction of its largest value (:func:`curvature_regions`)
REGION_SHARE = 0.05


@dataclass(frozen=True)
class RegionalMorphology:
    """Result of :func:`regional_morphology` (see the module docstring).

    Attributes:
        label: common label of the regions, or 'hybrid' if they differ.
        description: e.g. ``"inner: labyrinth, outer: hexagonal"``.
        geometry: 'torus' (or the surface's class name).
        amplitude, u_min, u_max: of the whole field.
        wavelength: the wavelength of the criteria.
        level: the inward level :math:`\\ell`.
        regions: per region name a dict of its measures and label.
    """

    label: str
    description: str
    geometry: str
    amplitude: float
    u_min: float
    u_max: float
    wavelength: float
    level: float
    regions: dict[str, dict[str, Any]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for JSON (None instead of nan)."""
        return jsonable(asdict(self))


def _label_chart(mask: np.ndarray, *, poles: bool) -> tuple[np.ndarray, int]:
    """Connected components (4-neighbour) of a mask on a (theta1, theta2) chart.

    Periodic in theta1; in theta2 periodic (``poles=False``, a torus) or bounded by two
    polar rings (``poles=True``, one copy of a doubled profile), where the points of a
    ring, all within a cell of the pole, are joined across it.
    """
    lab, n = ndimage.label(mask)
    parent = np.arange(n + 1)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def union(a: int, b: int) -> None:
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)

    edges = [(lab[0], lab[-1])] if poles else [(lab[0], lab[-1]), (lab[:, 0], lab[:, -1])]
    for a_edge, b_edge in edges:
        for la, lb in zip(a_edge, b_edge, strict=True):
            if la and lb:
                union(la, lb)
    for ring in (lab[:, 0], lab[:, -1]) if poles else ():
        found = ring[ring > 0]
        for other in found[1:]:
            union(int(found[0]), int(other))
    roots = np.array([find(i) for i in range(n + 1)])
    uniq, inv = np.unique(roots, return_inverse=True)
    return inv[lab], len(uniq) - 1


def _smooth(a: np.ndarray, grid: Any, sigma: float) -> np.ndarray:
    """Separable Gaussian of arc-length width sigma on a periodic (theta1, theta2) grid."""
    geo = grid.geometry_1d
    r = np.sqrt(np.abs(np.asarray(geo.metric[0, 0], dtype=float)))
    sg = np.sqrt(np.asarray(geo.metric[1, 1], dtype=float))
    n1 = grid.shape[0]
    m = np.arange(n1 // 2 + 1)
    s1 = sigma / np.maximum(r, 1e-12)  # radians of theta1 on each ring
    g1 = np.exp(-0.5 * np.minimum((s1[None, :] * m[:, None]) ** 2, 700.0))
    b = np.fft.irfft(np.fft.rfft(a, axis=0) * g1, n=n1, axis=0)
    s2 = sigma / float(np.mean(sg)) / grid.discretization[1]  # in grid cells
    return ndimage.gaussian_filter1d(b, s2, axis=1, mode="wrap")


def stripe_coherence(u: np.ndarray, grid: Any, wavelength: float) -> np.ndarray:
    """Pointwise coherence of the smoothed structure tensor of grad u (module doc)."""
    geo = grid.geometry
    d1, d2 = grid.derivative(u, 0), grid.derivative(u, 1)
    g1 = d1 / np.sqrt(np.abs(geo.metric[0, 0]))
    g2 = d2 / np.sqrt(geo.metric[1, 1])
    sigma = COHERENCE_SIGMA * wavelength
    j11, j22, j12 = (_smooth(x, grid, sigma) for x in (g1 * g1, g2 * g2, g1 * g2))
    trace = j11 + j22
    aniso = np.sqrt((j11 - j22) ** 2 + 4 * j12 * j12)
    out = np.zeros_like(trace)
    np.divide(aniso, trace, out=out, where=trace > 1e-300)
    return out


def curvature_regions(K: np.ndarray, H: np.ndarray, weights: np.ndarray) -> dict[str, np.ndarray]:
    """Regions by curvature (the rule of the module docstring): ``"K < 0"`` and
    ``"K > 0"`` where K changes sign on more than :data:`REGION_SHARE` of the area
    (``weights``), else ``"low |H|"`` and ``"high |H|"`` split at the middle of the range
    of ``|H|`` if it varies by more than :data:`REGION_SHARE` of its largest value, else
    one region ``"all"``. Masks of the shape of ``K``."""
    absH = np.abs(H)
    saddle = K < -1e-8 * float(np.abs(K).max())  # round-off of K = 0 is not a saddle
    if np.sum(weights[saddle]) > REGION_SHARE * np.sum(weights):
        return {"K < 0": saddle, "K > 0": ~saddle}
    lo, hi = float(absH.min()), float(absH.max())
    if hi - lo > REGION_SHARE * hi:
        high = absH > 0.5 * (lo + hi)
        return {"low |H|": ~high, "high |H|": high}
    return {"all": np.ones(np.shape(K), dtype=bool)}


def revolution_regions(grid: Any) -> dict[str, np.ndarray]:
    """Regions by curvature of a surface of revolution grid (:func:`curvature_regions`
    along the profile), as masks over the grid, named for the surface: a torus'
    ``"inner"`` (K < 0) and ``"outer"`` side, a spheroid's ``"poles"`` and
    ``"equator"``, one region ``"all"`` on a sphere."""
    geo = grid.geometry_1d
    w = grid.cell_volume_data[1]
    regions = curvature_regions(geo.gaussian_curvature, geo.mean_curvature, w)
    if "K < 0" in regions:
        regions = {"inner": regions["K < 0"], "outer": regions["K > 0"]}
    elif "high |H|" in regions:  # theta2 = 0 is a pole (the profile's first point)
        high, low = regions["high |H|"], regions["low |H|"]
        regions = {"poles": high, "equator": low} if high[0] else {"poles": low, "equator": high}
    return {k: np.broadcast_to(m[None, :], grid.shape) for k, m in regions.items()}


def _region_label(frac: float, amp: float, flat: float) -> str:
    if amp < flat:
        return "flat"
    if not math.isfinite(frac):
        return "flat"
    return (
        "hexagonal" if frac >= HEX_FRACTION else ("labyrinth" if frac <= LAB_FRACTION else "hybrid")
    )


class _Chart:
    """The grid points that cover the surface once, with their true areas.

    On a torus the whole grid; on a doubled profile (sphere, spheroid, ``cover = 2``)
    the first copy, theta2 in (0, pi), whose cell areas are ``cover`` times the grid's
    (which shares each point's area between its two copies).
    """

    def __init__(self, grid: Any):
        cover = int(getattr(grid.surface, "cover", 1))
        self.poles = cover == 2
        self.rows = slice(0, grid.shape[1] // cover)
        self.area = cover * np.outer(*grid.cell_volume_data)[:, self.rows]

    def __call__(self, a: np.ndarray) -> np.ndarray:
        return np.asarray(a)[:, self.rows]


def _chart_min(u: np.ndarray, grid: Any, chart: _Chart, radius: float) -> np.ndarray:
    """Minimum of u over the chart box of half-width `radius` in arc length: on each
    ring of theta1 the points within `radius` along it, over the rings within `radius`
    along theta2 (periodic on a torus; held at the polar rings on a doubled profile)."""
    geo = grid.geometry_1d
    r = np.sqrt(np.abs(np.asarray(geo.metric[0, 0], dtype=float)))[chart.rows]
    n1 = u.shape[0]
    half = np.ceil(radius / (np.maximum(r, 1e-12) * grid.discretization[0]))
    b = np.empty_like(u)
    for j, h in enumerate(half):
        b[:, j] = (
            u[:, j].min()
            if 2 * h + 1 >= n1
            else ndimage.minimum_filter1d(u[:, j], int(2 * h + 1), mode="wrap")
        )
    sg = float(np.mean(np.sqrt(np.asarray(geo.metric[1, 1], dtype=float))))
    p = math.ceil(radius / (sg * grid.discretization[1]))
    size = min(2 * p + 1, 2 * b.shape[1] + 1)
    return ndimage.minimum_filter1d(b, size, axis=1, mode="nearest" if chart.poles else "wrap")


def inward_mask(u: np.ndarray, local_min: np.ndarray) -> tuple[float, np.ndarray]:
    """``(level, mask)`` of the inward set (module docstring): u below LEVEL_FRACTION of
    the local minimum ``local_min`` of u (within LEVEL_RADIUS wavelengths), where
    that minimum reaches FLAT_LOCAL of the global one (the 0.1 % quantile of u, whose
    LEVEL_FRACTION is the reported ``level``)."""
    umin = float(np.quantile(u, 0.001))
    level = LEVEL_FRACTION * umin
    if umin >= -1e-6:
        return level, np.zeros(u.shape, dtype=bool)
    return level, (u < LEVEL_FRACTION * local_min) & (local_min < FLAT_LOCAL * umin)


def _inward_components(u: np.ndarray, chart: _Chart, regions: dict, lam2: float, grid) -> dict:
    """Components of the inward set: labels, per component its region and whether it
    is a dimple, the dimple mask and the inward minima (module docstring)."""
    level, mask = inward_mask(u, _chart_min(u, grid, chart, LEVEL_RADIUS * math.sqrt(lam2)))
    if not np.any(mask):
        none = np.zeros(0, dtype=bool)
        empty = np.zeros(u.shape, dtype=bool)
        return {"level": level, "lab": np.zeros(u.shape, dtype=int), "region": np.zeros(0, int),
                "is_dimple": none, "dimple_px": empty, "minima": empty}  # fmt: skip
    lab, n = _label_chart(mask, poles=chart.poles)
    idx = np.arange(1, n + 1)
    comp_area = ndimage.sum(chart.area, lab, index=idx)
    in_region = [ndimage.sum(chart.area * m, lab, index=idx) for m in regions.values()]
    is_dimple = comp_area < DIMPLE_AREA * lam2
    mode = ("wrap", "nearest") if chart.poles else "wrap"
    minima = (ndimage.minimum_filter(u, size=3, mode=mode) == u) & mask
    return {
        "level": level,
        "lab": lab,
        "region": np.argmax(np.reshape(in_region, (len(regions), n)), axis=0),  # most area
        "is_dimple": is_dimple,
        "dimple_px": np.concatenate([[False], is_dimple])[lab],  # label 0: not inward
        "minima": minima,
    }


def _region_measures(u, area, reg, sel, comps, coherence, lam2, flat) -> dict[str, Any]:
    """The measures and label of one region (mask ``reg``; ``sel``: its components)."""
    reg_area = float(np.sum(area[reg]))
    inward = float(np.sum(area[reg & (comps["lab"] > 0)]))
    dimple = float(np.sum(area[reg & comps["dimple_px"]]))
    amp = float(np.ptp(u[reg])) if np.any(reg) else 0.0
    frac = dimple / inward if inward > 0 else math.nan
    is_dimple = comps["is_dimple"]
    return {
        "area": reg_area,
        "dimples": int(np.sum(sel & is_dimple)),
        "valleys": int(np.sum(sel & ~is_dimple)),
        "dimples_per_lambda2": float(np.sum(sel & is_dimple)) * lam2 / reg_area,
        "dimple_area_fraction": frac,
        "minima_per_lambda2": float(np.sum(comps["minima"] & reg)) * lam2 / reg_area,
        "stripe_coherence": float(np.sum(coherence[reg] * area[reg]) / reg_area),
        "amplitude": amp,
        "label": _region_label(frac, amp, flat),
    }


def regional_morphology(
    u: np.ndarray | Any,
    grid: Any = None,
    wavelength: float | None = None,
    *,
    flat_threshold: float | None = None,
) -> RegionalMorphology:
    """Morphology per region of a field on a surface of revolution (module docstring):
    inner / outer on a torus, poles / equator on a spheroid, one region on a sphere.

    Args:
        u: a ScalarField on a :class:`~gsh_pypde.grids.SurfaceOfRevolutionGrid`, or its
            data with ``grid``.
        grid: the grid of plain data.
        wavelength: the pattern wavelength (e.g. ``params.wavelength``); required.
        flat_threshold: amplitude below which a region is flat (default 1e-2 wavelength).
    """
    if hasattr(u, "grid") and hasattr(u, "data"):
        grid = u.grid if grid is None else grid
        u = u.data
    if grid is None or wavelength is None:
        raise ValueError("regional_morphology needs the grid and the wavelength")
    u = np.asarray(u, dtype=float)
    chart = _Chart(grid)
    regions = {k: chart(m) for k, m in revolution_regions(grid).items()}
    coherence = chart(stripe_coherence(u, grid, wavelength))
    u = chart(u)
    lam2 = wavelength**2
    flat = FLAT_RATIO * wavelength if flat_threshold is None else float(flat_threshold)
    comps = _inward_components(u, chart, regions, lam2, grid)
    measures = {
        name: _region_measures(
            u, chart.area, reg, comps["region"] == i, comps, coherence, lam2, flat
        )
        for i, (name, reg) in enumerate(regions.items())
    }
    labels = {r["label"] for r in measures.values()}
    return RegionalMorphology(
        label=labels.pop() if len(labels) == 1 else "hybrid",
        description=", ".join(f"{k}: {v['label']}" for k, v in measures.items()),
        geometry=type(grid.surface).__name__.lower(),
        amplitude=float(np.ptp(u)),
        u_min=float(u.min()),
        u_max=float(u.max()),
        wavelength=float(wavelength),
        level=comps["level"],
        regions=measures,
    )
