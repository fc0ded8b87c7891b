"""Building blocks shared by runs, sweeps and scans: grids from the physics, solvers,
and one call that evolves a state with the guard, the steady-state stop and trackers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..parameters import GSHParameters

__all__ = [
    "ACCURACY_PRESETS",
    "MIN_POINTS_PER_WAVELENGTH",
    "UnderResolvedWarning",
    "GEOMETRIES",
    "POINTS_PER_WAVELENGTH",
    "PATCH_WAVELENGTHS",
    "SolverOptions",
    "Evolution",
    "choose_planar_grid",
    "make_grid",
    "make_solver",
    "evolve",
]

#: Geometries a simulation can use.
GEOMETRIES = ("planar", "spherical-sym", "sphere")

#: Default resolution: points per planar wavelength (spectral accuracy makes 8 enough
#: for energies and amplitudes to about 1e-3; see benchmarks/accuracy_speed.py).
POINTS_PER_WAVELENGTH = 8
#: Default planar patch size in wavelengths.
PATCH_WAVELENGTHS = 12
#: Default sphere resolution: lmax in units of k_c R (the degree of the most unstable
#: harmonic). Measured (benchmarks/accuracy_speed.py, R/h = 40, t = 300): 2.0 leaves a
#: 2 % error in the energy density, 2.5 about 2e-4.
LMAX_PER_KR = 2.5


#: Below this many points per wavelength (planar) or lmax / (k_c R) (sphere, in units
#: of 4: lmax >= k_c R is the bare minimum) the pattern is under-resolved: a warning.
MIN_POINTS_PER_WAVELENGTH = 5.0
MIN_LMAX_PER_KR = 1.25

#: Accuracy presets: resolution, solver tolerance and time stepper. What each costs and
#: buys is measured by benchmarks/accuracy_speed.py (table in the docs).
ACCURACY_PRESETS: dict[str, dict[str, Any]] = {
    "draft": {"ppw": 6.0, "lmax_per_kR": 2.0, "tol": 1e-3, "scheme": "etdrk4", "dealias": "2"},
    "standard": {
        "ppw": 8.0,
        "lmax_per_kR": 2.5,
        "tol": 1e-4,
        "scheme": "etdrk4",
        "dealias": "2",
    },
    "high": {"ppw": 12.0, "lmax_per_kR": 3.5, "tol": 1e-5, "scheme": "etdrk4", "dealias": "2"},
}


class UnderResolvedWarning(UserWarning):
    """The grid resolves the wrinkle wavelength too coarsely for trustworthy results."""


def preset(name: str) -> dict[str, Any]:
    """Settings of an accuracy preset (ValueError naming the allowed ones)."""
    if name not in ACCURACY_PRESETS:
        raise ValueError(
            f"accuracy = {name!r} is not supported (allowed: {', '.join(ACCURACY_PRESETS)})"
        )
    return dict(ACCURACY_PRESETS[name])


def fft_size(n: int) -> int:
    """Smallest even n' >= n whose prime factors are 2, 3 and 5."""
    m = max(4, n + (n % 2))
    while True:
        k = m
        for p in (2, 3, 5):
            while k % p == 0:
                k //= p
        if k == 1:
            return m
        m += 2


def choose_planar_grid(
    params: GSHParameters,
    size: float | None,
    n: int | None,
    *,
    ppw: float = POINTS_PER_WAVELENGTH,
) -> tuple[tuple[float, float], tuple[int, int], str]:
    r"""Patch lengths and points from the wavelength, and a sentence saying why.

    The patch is commensurate with the ideal hexagonal lattice of wavenumber
    :math:`k_c` (SI Eq. 71, periods :math:`4\pi/k_c` along x and
    :math:`4\pi/(\sqrt3 k_c)` along y), so that hexagons and stripes along x both fit
    without strain: ``size`` is the approximate side, rounded to whole lattice cells.
    ``n`` (points along x) defaults to ``ppw`` points per wavelength; y gets the same
    spacing as closely as an FFT-friendly count allows.
    """
    k = params.k_c
    lam = params.wavelength
    cell_x, cell_y = 4 * math.pi / k, 4 * math.pi / (math.sqrt(3) * k)
    if size is None:
        size = PATCH_WAVELENGTHS * lam
        why_size = f"about {PATCH_WAVELENGTHS} wavelengths"
    else:
        why_size = f"about the given {size:.4g} h"
    mx = max(1, round(size / cell_x))
    my = max(1, round(size / cell_y))
    Lx, Ly = mx * cell_x, my * cell_y
    if n is None:
        nx = fft_size(math.ceil(ppw * Lx / lam))
        why_n = f"{ppw:g} points per wavelength, FFT-friendly"
    else:
        nx = int(n)
        why_n = "given"
    ny = fft_size(math.ceil(nx * Ly / Lx))
    reason = (
        f"patch {Lx:.4g} x {Ly:.4g} h ({why_size}, {mx} x {my} hexagon cells), grid "
        f"{nx} x {ny} ({why_n}): dx = {Lx / nx:.3g} h, {nx * lam / Lx:.3g} points per "
        f"wavelength lambda = {lam:.4g} h"
    )
    return (Lx, Ly), (nx, ny), reason


def make_grid(
    params: GSHParameters,
    geometry: str,
    *,
    size: float | None = None,
    n: int | None = None,
    lmax: int | None = None,
    ppw: float = POINTS_PER_WAVELENGTH,
    lmax_per_kR: float = LMAX_PER_KR,
):
    """py-pde grid for a geometry, with a description of the model and resolution.

    ``ppw`` (points per wavelength) and ``lmax_per_kR`` set the default resolution; an
    :class:`UnderResolvedWarning` is issued below :data:`MIN_POINTS_PER_WAVELENGTH` or
    lmax < :data:`MIN_LMAX_PER_KR` k_c R.
    """
    import warnings

    import pde as pypde

    if geometry not in GEOMETRIES:
        raise ValueError(
            f"geometry = {geometry!r} is not supported (allowed: {', '.join(GEOMETRIES)})"
        )
    model: dict[str, Any] = {"geometry": geometry}
    if geometry == "planar":
        (Lx, Ly), (nx, ny), reason = choose_planar_grid(params, size, n, ppw=ppw)
        grid = pypde.CartesianGrid([[0, Lx], [0, Ly]], [nx, ny], periodic=True)
        curved = params.radius is not None
        model["description"] = "periodic planar patch" + (
            f" with the curvature-derived coefficients of a sphere R/h = {params.radius:.4g}"
            " (flat metric: the curvature enters through b, Gamma1, Gamma2, gamma0 and a "
            "only; a fine approximation when the patch is small against R)"
            if curved
            else ""
        )
        model["terms"] = _active_terms(params)
        resolution = {
            "lengths": [Lx, Ly],
            "shape": [nx, ny],
            "dx": Lx / nx,
            "points_per_wavelength": nx * params.wavelength / Lx,
            "reason": reason,
        }
    elif geometry == "spherical-sym":
        (Lx, _), (nx, _), reason = choose_planar_grid(params, size, n, ppw=ppw)
        radius = Lx / 2
        grid = pypde.SphericalSymGrid(radius=radius, shape=nx)
        model["description"] = (
            "py-pde SphericalSymGrid: u(r) radially symmetric in a solid ball of radius "
            f"{radius:.4g} h -- not the curved film; the Laplacian is the 3D radial one"
        )
        model["terms"] = _active_terms(params)
        resolution = {
            "radius": radius,
            "shape": [nx],
            "dr": radius / nx,
            "points_per_wavelength": nx * params.wavelength / (2 * radius),
            "reason": reason,
        }
    else:
        from ..grids import SphereSurfaceGrid

        if params.radius is None:
            raise ValueError(
                "geometry 'sphere' needs a radius: give R/h (--R-over-h, or --kappa, or "
                "--radius with --thickness)"
            )
        R = params.radius
        kR = params.k_c * R
        if lmax is None:
            lmax = max(8, math.ceil(lmax_per_kR * kR))
            reason = (
                f"lmax = {lmax} = {lmax_per_kR:g} k_c R (k_c R = {kR:.4g} is the degree "
                "of the most unstable harmonic)"
            )
        else:
            lmax = int(lmax)
            reason = f"lmax = {lmax} given ({lmax / kR:.3g} k_c R)"
        grid = SphereSurfaceGrid(radius=R, lmax=lmax)
        model["description"] = f"surface of a sphere of radius R/h = {R:.4g}"
        model["terms"] = _active_terms(params)
        resolution = {"lmax": lmax, "k_c_R": kR, "shape": list(grid.shape), "reason": reason}
        if lmax < MIN_LMAX_PER_KR * kR:
            warnings.warn(
                f"lmax = {lmax} is below {MIN_LMAX_PER_KR:g} k_c R = "
                f"{MIN_LMAX_PER_KR * kR:.3g}: the wrinkles are under-resolved (raise lmax)",
                UnderResolvedWarning,
                stacklevel=2,
            )
    if geometry != "sphere" and resolution["points_per_wavelength"] < MIN_POINTS_PER_WAVELENGTH:
        warnings.warn(
            f"{resolution['points_per_wavelength']:.3g} points per wavelength is below "
            f"{MIN_POINTS_PER_WAVELENGTH:g}: the wrinkles are under-resolved (raise n)",
            UnderResolvedWarning,
            stacklevel=2,
        )
    return grid, model, resolution


def _active_terms(params: GSHParameters) -> list[str]:
    names = ["gamma0", "gamma2", "a", "b", "c", "Gamma1", "Gamma2"]
    return [k for k in names if getattr(params, k) != 0.0]


@dataclass(frozen=True)
class SolverOptions:
    """Time stepping: adaptive under ``tol`` unless ``dt`` is given."""

    tol: float = 1e-4
    dt: float | None = None
    scheme: str = "etdrk4"
    dealias: str = "2"


def make_solver(eq, grid, options: SolverOptions):
    """The spectral ETD solver where a spectral basis exists, else py-pde's RK."""
    import pde as pypde

    if isinstance(grid, pypde.SphericalSymGrid):
        solver = pypde.ExplicitSolver(
            eq, scheme="runge-kutta", adaptive=options.dt is None, tolerance=options.tol
        )
        info = {
            "name": "py-pde explicit Runge-Kutta" + (" (adaptive)" if options.dt is None else ""),
            "why": "the spectral solver needs a periodic or spherical-harmonic basis",
            "tolerance": None if options.dt is not None else options.tol,
            "dt": options.dt,
        }
        return solver, info
    from ..solvers import SpectralETDSolver

    solver = SpectralETDSolver(
        eq,
        scheme=options.scheme,
        adaptive=options.dt is None,
        tolerance=options.tol,
        dealias=options.dealias,
    )
    info = {
        "name": f"spectral ETD ({options.scheme})",
        "why": "linear part integrated exactly: steps are not limited by the biharmonic term",
        "tolerance": None if options.dt is not None else options.tol,
        "dt": options.dt,
        "dealias": options.dealias,
    }
    return solver, info


@dataclass
class Evolution:
    """Outcome of :func:`evolve`."""

    state: Any
    t: float
    status: str  # 'finished' | 'steady' | 'diverged'
    message: str
    solver: dict[str, Any] = field(default_factory=dict)


def evolve(
    eq,
    state,
    t_range: tuple[float, float],
    options: SolverOptions = SolverOptions(),  # noqa: B008  (frozen, immutable)
    *,
    trackers: list | None = None,
    steady_rtol: float = 0.0,
    steady_window: float | None = None,
) -> Evolution:
    """Evolve ``state`` over ``t_range``; never raises on a blow-up.

    Stops early when the energy is steady (relative change below ``steady_rtol`` over
    ``steady_window``, default ten linear relaxation times) and reports a blow-up as
    status ``'diverged'`` with the last good state.
    """
    import pde as pypde

    from ..solvers import SimulationDivergedError
    from ..trackers import SteadyStateTracker

    solver, info = make_solver(eq, state.grid, options)
    trackers = list(trackers or [])
    steady = None
    if steady_rtol > 0:
        steady = SteadyStateTracker(eq, rtol=steady_rtol, atol=1e-12, window=steady_window)
        trackers.append(steady)
    controller = pypde.Controller(solver, t_range=t_range, tracker=trackers)
    status, message = "finished", ""
    try:
        final = controller.run(state, dt=options.dt)
        t = float(controller.info.get("t_final", t_range[1]))
        if steady is not None and steady.steady:
            status = "steady"
            message = f"energy steady (rtol {steady_rtol:g}) at t = {t:g}"
    except SimulationDivergedError as err:
        status, message, final, t = "diverged", str(err), err.state, float(err.t)
    sinfo = getattr(solver, "info", {})
    info["steps"] = sinfo.get("steps")
    info["rejected_steps"] = sinfo.get("rejected_steps")
    stats = sinfo.get("dt_statistics")  # py-pde's Controller turns it into a dict
    if hasattr(stats, "to_dict"):
        stats = stats.to_dict()
    if isinstance(stats, dict) and stats.get("count"):
        info.update(dt_mean=stats["mean"], dt_min=stats["min"], dt_max=stats["max"])
    info["stop_reason"] = controller.info.get("stop_reason")
    return Evolution(state=final, t=t, status=status, message=message, solver=info)


def random_state(grid, std: float, seed: int):
    """Seeded Gaussian noise of standard deviation ``std`` (units of h)."""
    import pde as pypde

    state = pypde.ScalarField.random_normal(grid, std=std, rng=np.random.default_rng(seed))
    state.label = "u"
    return state
