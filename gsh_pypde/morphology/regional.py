r"""Regional morphology on surfaces of varying curvature (the torus of SI Fig. S2).

On a torus the curvature differs between the inner saddle region
(:math:`\cos\theta_2 < 0`, :math:`\mathcal K < 0`) and the outer region
(:math:`\cos\theta_2 > 0`, :math:`\mathcal K > 0`), and so may the pattern. Two measures
per region, both reported because neither alone reads the whole Fig. S2 sequence:

**Isolated dimples** (a heuristic, stated here so the numbers can be judged): the
inward set :math:`\{u < \ell\}` with :math:`\ell = 0.35\, u_{min}` (:math:`u_{min}` the
0.1 % quantile of u) is split into connected components (periodic in both angles).
A component with area below :math:`0.6\lambda^2` is a *dimple* (isolated inward
dimple of a hexagonal pattern), a larger one a *valley* (elongated, labyrinth-like).
Per region: the number of dimples per :math:`\lambda^2` of surface (a dimple counts
in the region holding most of its area), the fraction of the region's inward area that
belongs to dimples (``dimple_area_fraction``), and the count of inward local minima per
:math:`\lambda^2`.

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

__all__ = ["RegionalMorphology", "regional_morphology", "stripe_coherence"]

#: thresholds of the regional labels and measures (module docstring)
LEVEL_FRACTION = 0.35
DIMPLE_AREA = 0.6  # / lambda^2
HEX_FRACTION = 0.9
LAB_FRACTION = 0.3
FLAT_RATIO = 1e-2  # / wavelength
COHERENCE_SIGMA = 0.5  # / wavelength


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


def _label_periodic(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Connected components (4-neighbour) of a mask periodic in both axes."""
    lab, n = ndimage.label(mask)
    parent = np.arange(n + 1)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a_edge, b_edge in ((lab[0], lab[-1]), (lab[:, 0], lab[:, -1])):
        for la, lb in zip(a_edge, b_edge, strict=True):
            if la and lb:
                ra, rb = find(la), find(lb)
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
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


def _region_label(frac: float, amp: float, flat: float) -> str:
    if amp < flat:
        return "flat"
    if not math.isfinite(frac):
        return "flat"
    return (
        "hexagonal" if frac >= HEX_FRACTION else ("labyrinth" if frac <= LAB_FRACTION else "hybrid")
    )


def regional_morphology(
    u: np.ndarray | Any,
    grid: Any = None,
    wavelength: float | None = None,
    *,
    flat_threshold: float | None = None,
) -> RegionalMorphology:
    """Inner/outer morphology of a field on a torus grid (module docstring).

    Args:
        u: a ScalarField on a :class:`~gsh_pypde.grids.SurfaceOfRevolutionGrid` on a torus,
            or its data with ``grid``.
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
    area = np.outer(*grid.cell_volume_data)
    inner = np.broadcast_to(np.cos(grid.axes_coords[1]) < 0, u.shape)
    lam2 = wavelength**2
    flat = FLAT_RATIO * wavelength if flat_threshold is None else float(flat_threshold)
    umin = float(np.quantile(u, 0.001))
    level = LEVEL_FRACTION * umin
    coherence = stripe_coherence(u, grid, wavelength)
    if umin < -1e-6:
        lab, n = _label_periodic(u < level)
        idx = np.arange(1, n + 1)
        comp_area = ndimage.sum(area, lab, index=idx)
        is_inner = ndimage.sum(area * inner, lab, index=idx) > 0.5 * comp_area
        is_dimple = comp_area < DIMPLE_AREA * lam2
        dimple_px = np.concatenate([[False], is_dimple])[lab]  # label 0: not inward
        minima = ndimage.minimum_filter(u, size=3, mode="wrap") == u
        minima &= u < level
    else:
        is_inner = is_dimple = np.zeros(0, dtype=bool)
        dimple_px = minima = np.zeros(u.shape, dtype=bool)
        lab = np.zeros(u.shape, dtype=int)
    regions: dict[str, dict[str, Any]] = {}
    for name, sel, reg in (("inner", is_inner, inner), ("outer", ~is_inner, ~inner)):
        reg_area = float(np.sum(area[reg]))
        inward = float(np.sum(area[reg & (lab > 0)]))
        dimple = float(np.sum(area[reg & dimple_px]))
        amp = float(np.ptp(u[reg])) if np.any(reg) else 0.0
        frac = dimple / inward if inward > 0 else math.nan
        regions[name] = {
            "area": reg_area,
            "dimples": int(np.sum(sel & is_dimple)),
            "valleys": int(np.sum(sel & ~is_dimple)),
            "dimples_per_lambda2": float(np.sum(sel & is_dimple)) * lam2 / reg_area,
            "dimple_area_fraction": frac,
            "minima_per_lambda2": float(np.sum(minima & reg)) * lam2 / reg_area,
            "stripe_coherence": float(np.sum(coherence[reg] * area[reg]) / reg_area),
            "amplitude": amp,
            "label": _region_label(frac, amp, flat),
        }
    labels = {r["label"] for r in regions.values()}
    return RegionalMorphology(
        label=labels.pop() if len(labels) == 1 else "hybrid",
        description=", ".join(f"{k}: {v['label']}" for k, v in regions.items()),
        geometry=type(getattr(grid, "surface", grid)).__name__.lower(),
        amplitude=float(np.ptp(u)),
        u_min=float(u.min()),
        u_max=float(u.max()),
        wavelength=float(wavelength),
        level=level,
        regions=regions,
    )
