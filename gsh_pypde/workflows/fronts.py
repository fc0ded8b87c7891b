r"""Hexagon-stripe fronts on a long periodic strip: their velocity and depinning stresses.

Linear stability says which states persist, the Maxwell point which has the lower
energy; what an experiment that nucleates one pattern inside the other sees is whether
the front between them moves. This module measures that front's velocity with the
package's own planar model and solver (:func:`~.simulate.evolve`).

Domain
    A periodic strip of ``cells`` minimal hexagon cells of wavenumber :math:`k_c` along
    x (:func:`~.continuation.hexagon_cell`: :math:`L_c = 4\pi/k_c` = two wavelengths
    per cell) and one cell across, :math:`L_y = 4\pi/(\sqrt3 k_c)`, with the scene's
    constant coefficients on a flat metric (the planar model of the continuation).
    The fronts run along y. The hexagons have one wave vector :math:`(k_c, 0)` along
    the strip, normal to the fronts. Stripes fit the same :math:`L_y` only along a
    lattice direction (with their wave vector along y they would not:
    :math:`k_c L_y/2\pi = 2/\sqrt3`), which leaves two orientations
    (``orientation``):

    ``"parallel"`` (default)
        stripes :math:`\cos k_c x`, crests along y, *parallel to the fronts*; they
        share the hexagons' mode :math:`(k_c, 0)`, and across the front only the two
        oblique hexagon modes switch off (the hexagon-roll front of the amplitude
        equations).
    ``"oblique"``
        stripes along the lattice direction :math:`k_c(-1/2, \sqrt3/2)`, crests at 30
        degrees to the fronts; across the front the mode :math:`(k_c, 0)` and the other
        oblique one switch off. At R/h = 40 this front does not stay a front: at
        Sigma_e = 2 the hexagon modes spread over the whole strip with a slowly
        decaying amplitude (a mixed state, the energy falling), and the "velocity"
        changes sign at 2.14, above the Maxwell point, where hexagons should already
        retreat (measured). Its W follows that spreading, not a translation: use it
        to study the mixed state, not for depinning stresses.

States
    Hexagons and stripes are the Newton-solved steady states on the minimal cell
    (:func:`front_states`, the starts of ``continue``), tiled along x. The stripes are
    shifted along x so that their mode has the phase of the hexagons' one. Smooth
    masks (:math:`\tanh`, width one wavelength) put hexagons on the middle
    ``hexagon_fraction`` of the strip and stripes on the rest: two fronts, images of
    each other under the mirror x -> -x about the middle of the strip (parallel) or the
    rotation by 180 degrees about it (oblique), which the dynamics keeps.

Order parameter (:func:`hexagon_profile`)
    A signal only the hexagons carry: parallel stripes do not depend on y, so the rms
    of :math:`u - \bar u` over y (:math:`\bar u`: the mean over y); oblique stripes have no
    :math:`(k_c, 0)` mode, so the demodulated amplitude of that mode of
    :math:`\bar u`. Averaged over one cell length along x (which removes
    the lattice's modulation exactly in the bulk) and divided by the same quantity of
    the hexagon cell, it is 1 in the hexagons and 0 in the stripes. A front is where it
    crosses one half (:func:`front_positions`, linear interpolation between grid
    points).

Velocity (:func:`front_velocity`)
    The length of the hexagon domain :math:`W(t)` (the sum of the intervals between an
    up- and the next down-crossing) is recorded; the front velocity
    :math:`v = \dot W / 2` (two fronts) is the least-squares slope after a transient;
    :math:`v > 0`: the hexagons invade. A front that moves less than
    :data:`PIN_FRACTION` of a wavelength over the fit window is *pinned* (its velocity
    is then below lambda * PIN_FRACTION / window, the resolution of the run).
    Fronts in a periodic pattern advance by hops of a lattice row; near depinning the
    time between hops diverges, so a finite run sees the band slightly too wide.

Depinning (:func:`depinning_stresses`)
    :math:`\Sigma_{d-}`: below it the hexagons invade; :math:`\Sigma_{d+}`: above it the
    stripes invade; in between the fronts are pinned. Each is bracketed from a scan and
    refined by bisection on the sign of the motion. Near a depinning stress the time
    between hops diverges, so a run of length T calls a slow front pinned: the bracket
    is biased into the band by an amount that shrinks as T grows (at R/h = 40 doubling
    T moved :math:`\Sigma_{d-}` up by 0.008, measured: benchmarks/fronts.py).
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pde as pypde
from pde.trackers.base import FinishedSimulation, TrackerBase

from ..grids.bases import basis_for_grid
from ..parameters import GSHParameters
from ..pde import GSHPDE
from ..solvers.steady import ParameterFamily, SteadyProblem
from ..tools.validation import check_choice, check_int, check_positive, check_range
from .continuation import DEFAULT_PPW, _polished_start, hexagon_cell, pattern_guess
from .simulate import SolverOptions, evolve

__all__ = [
    "DEFAULT_CELLS",
    "ORIENTATIONS",
    "PIN_FRACTION",
    "FrontRun",
    "FrontStates",
    "depinning_stresses",
    "front_positions",
    "front_states",
    "front_strip",
    "front_velocity",
    "hexagon_length",
    "hexagon_profile",
    "run_front",
]

_logger = logging.getLogger(__name__)

#: hexagon cells along the strip (each two wavelengths long): 32 wavelengths
DEFAULT_CELLS = 16
#: a front that moves less than this fraction of a wavelength over the fit window is
#: pinned (a quarter row: less than the smallest hop of a moving front)
PIN_FRACTION = 0.25
#: the order parameter's level that defines a front
LEVEL = 0.5
#: stripe orientations (module docstring): crests along y, parallel to the fronts, or
#: along the lattice direction at 60 degrees to them
ORIENTATIONS = ("parallel", "oblique")
#: the stripes' mode (m_x, m_y) on the minimal cell for each orientation
_STRIPE_MODE = {"parallel": (2, 0), "oblique": (-1, 1)}


# ---------------------------------------------------------------------- states
@dataclass
class FrontStates:
    """The two halves of a front: steady hexagons and stripes on the minimal cell.

    ``hexagons`` and ``stripes`` are grid values on ``cell``; the stripes (of
    ``orientation``, :data:`ORIENTATIONS`) are shifted so that their mode has the phase
    of the hexagons' one. ``energy`` holds each state's free-energy density (the lower
    one is the Maxwell-favoured one).
    """

    params: GSHParameters
    cell: pypde.CartesianGrid
    hexagons: np.ndarray
    stripes: np.ndarray
    energy: dict[str, float]
    orientation: str = "parallel"

    @property
    def reference(self) -> float:
        """The hexagon cell's order parameter before normalisation."""
        raw = _cell_average(
            _signal(self.hexagons, self.cell.shape[0], self.orientation), self.cell.shape[0]
        )
        return float(np.mean(np.abs(raw)))


def front_states(
    params: GSHParameters, *, ppw: float = DEFAULT_PPW, orientation: str = "parallel"
) -> FrontStates:
    """Newton-solved hexagons and stripes on the minimal k_c cell at the scene's stress
    (the starts of ``continue``, the stripes turned to ``orientation``; a start that
    Newton does not reach is relaxed in time first). ValueError if a state falls onto
    the flat film (below its existence)."""
    check_range("ppw", ppw, lo=4.0, lo_open=False)
    check_choice("orientation", orientation, ORIENTATIONS)
    sigma = 0.0 if params.sigma_e is None else float(params.sigma_e)
    cell = hexagon_cell(params, ppw=ppw)
    problem = SteadyProblem(basis_for_grid(cell), ParameterFamily.sigma_e(params))
    values, energy = {}, {}
    for kind in ("hexagons", "stripes"):
        guess = pattern_guess(kind, cell, params)
        if kind == "stripes" and orientation == "oblique":  # the lattice direction at 60 deg
            x, y = cell.cell_coords[..., 0], cell.cell_coords[..., 1]
            phase = params.k_c * (-0.5 * x + 0.5 * math.sqrt(3.0) * y)
            guess = float(np.max(guess)) * np.cos(phase)
        y = _polished_start(problem, cell, guess, sigma)
        info = problem.describe(y, sigma)
        if info["U"] < 1e-3 * params.wavelength:
            raise ValueError(
                f"sigma_e = {sigma:g}: the {kind} do not exist at this stress on the k_c cell "
                f"(Newton fell onto the flat film, U = {info['U']:.3g} h)"
            )
        values[kind] = problem.basis.backward(problem.space.unpack(y))
        energy[kind] = info["energy_density"]
    mode = _STRIPE_MODE[orientation]
    stripes = _aligned(cell, values["stripes"], values["hexagons"], mode)
    return FrontStates(params, cell, values["hexagons"], stripes, energy, orientation)


def _aligned(cell, stripes: np.ndarray, hexagons: np.ndarray, mode: tuple[int, int]):
    """``stripes`` shifted along x (spectrally) so that their mode ``(m_x, m_y)`` of the
    cell has the phase of that mode of ``hexagons``."""
    Lx = cell.axes_bounds[0][1] - cell.axes_bounds[0][0]
    k = 2.0 * math.pi * mode[0] / Lx
    cs, ch = np.fft.rfft2(stripes), np.fft.rfft2(hexagons)
    shift = (np.angle(cs[mode]) - np.angle(ch[mode])) / k  # c e^{-ik d}: shift by d
    kx = 2.0 * math.pi * np.fft.fftfreq(stripes.shape[0], Lx / stripes.shape[0])
    return np.fft.irfft2(cs * np.exp(-1j * kx * shift)[:, None], s=stripes.shape)


def front_strip(
    states: FrontStates,
    cells: int = DEFAULT_CELLS,
    *,
    hexagon_fraction: float = 0.5,
    width: float | None = None,
) -> pypde.ScalarField:
    """The initial state: hexagons on the middle ``hexagon_fraction`` of a strip of
    ``cells`` hexagon cells, stripes on the rest, joined by tanh masks of ``width``
    (default one wavelength). Both fronts sit at lattice-cell boundaries."""
    check_int("cells", cells, minimum=4)
    check_range("hexagon_fraction", hexagon_fraction, lo=0.0, hi=1.0)
    width = states.params.wavelength if width is None else check_positive("width", width)
    (x0, x1), (y0, y1) = states.cell.axes_bounds
    nx, ny = states.cell.shape
    Lc = x1 - x0
    grid = pypde.CartesianGrid([[0.0, cells * Lc], [0.0, y1 - y0]], [cells * nx, ny], periodic=True)
    n_hex = max(1, min(cells - 1, int(round(hexagon_fraction * cells))))
    left = 0.5 * (cells - n_hex) * Lc
    right = left + n_hex * Lc
    x = grid.axes_coords[0][:, None]
    mask = 0.5 * (np.tanh((x - left) / width) - np.tanh((x - right) / width))
    hexagons = np.tile(states.hexagons, (cells, 1))
    stripes = np.tile(states.stripes, (cells, 1))
    field = pypde.ScalarField(grid, mask * hexagons + (1.0 - mask) * stripes)
    field.label = "u"
    return field


# ---------------------------------------------------------------------- order parameter
def _signal(values: np.ndarray, cell_points: int, orientation: str) -> np.ndarray:
    """What only the hexagons carry, at every x sample: for stripes parallel to the
    fronts the rms over y of u - <u>_y; for oblique stripes the (k_c, 0) mode of
    <u>_y, demodulated (times e^{-i k_c x}, two wavelengths per cell)."""
    values = np.asarray(values, dtype=float)
    if orientation == "parallel":
        dev = values - values.mean(axis=1, keepdims=True)
        return np.sqrt(np.mean(dev * dev, axis=1))
    x = (np.arange(values.shape[0]) + 0.5) / cell_points  # in cells
    return 2.0 * values.mean(axis=1) * np.exp(-4j * math.pi * x)


def hexagon_profile(
    values: np.ndarray, cell_points: int, reference: float, orientation: str = "parallel"
) -> np.ndarray:
    """The local hexagon amplitude along x (module docstring): the hexagons' own signal
    (:func:`_signal`) averaged over ``cell_points`` samples along x (one cell, with
    half weights at the two ends: centred on each sample), its modulus over
    ``reference``.

    The average is linear in the field's envelope: a front whose envelope is
    antisymmetric about a symmetry point of the lattice crosses one half exactly
    there (averaging the variance instead would put a sharp front's crossing up to a
    quarter cell off)."""
    check_int("cell_points", cell_points, minimum=2)
    check_positive("reference", reference)
    check_choice("orientation", orientation, ORIENTATIONS)
    signal = _signal(values, cell_points, orientation)
    return np.abs(_cell_average(signal, cell_points)) / reference


def _cell_average(signal: np.ndarray, cell_points: int) -> np.ndarray:
    """Periodic moving average over one cell, centred on each sample."""
    n = signal.size
    weights = np.zeros(n)
    half = cell_points // 2
    idx = np.arange(-half, half + 1) % n
    w = np.ones(2 * half + 1)
    if cell_points % 2 == 0:
        w[0] = w[-1] = 0.5
    np.add.at(weights, idx, w / w.sum())
    return np.fft.ifft(np.fft.fft(signal) * np.fft.fft(weights))


def front_positions(
    profile: np.ndarray, length: float, level: float = LEVEL
) -> list[tuple[float, int]]:
    """Where the periodic ``profile`` (samples at cell centres ``(i + 1/2) length/n``)
    crosses ``level``: ``(x, +1)`` going up (stripes -> hexagons with x), ``(x, -1)``
    going down, in increasing x (linear interpolation between samples)."""
    p = np.asarray(profile, dtype=float) - level
    n = p.size
    dx = length / n
    nxt = np.roll(p, -1)
    out = []
    for i in np.nonzero((p < 0) != (nxt < 0))[0]:
        frac = p[i] / (p[i] - nxt[i])
        x = ((i + 0.5 + frac) * dx) % length
        out.append((float(x), 1 if nxt[i] > p[i] else -1))
    return sorted(out)


def hexagon_length(profile: np.ndarray, length: float, level: float = LEVEL) -> float:
    """Total length of the strip where the profile is above ``level`` (the sum of the
    intervals from each up-crossing to the next down-crossing)."""
    fronts = front_positions(profile, length, level)
    if not fronts:
        return length if float(np.mean(profile)) > level else 0.0
    total = 0.0
    for j, (x, s) in enumerate(fronts):
        if s > 0:
            x_next = fronts[(j + 1) % len(fronts)][0]
            total += (x_next - x) % length
    return total


# ---------------------------------------------------------------------- runs
class _FrontTracker(TrackerBase):
    """Records the hexagon length W(t) and the number of fronts at its interrupts; stops
    the run when a domain has shrunk below one cell (the fronts about to meet)."""

    name = "gsh_fronts"

    def __init__(self, states: FrontStates, interrupts):
        super().__init__(interrupts=interrupts)
        self.cell_points, self.reference = states.cell.shape[0], states.reference
        self.orientation = states.orientation
        self.cell_length = states.cell.axes_bounds[0][1] - states.cell.axes_bounds[0][0]
        self.t: list[float] = []
        self.W: list[float] = []
        self.n_fronts: list[int] = []

    def handle(self, field: Any, t: float) -> None:
        length = field.grid.axes_bounds[0][1] - field.grid.axes_bounds[0][0]
        profile = hexagon_profile(field.data, self.cell_points, self.reference, self.orientation)
        W = hexagon_length(profile, length)
        self.t.append(float(t))
        self.W.append(W)
        self.n_fronts.append(len(front_positions(profile, length)))
        if min(W, length - W) < self.cell_length:
            raise FinishedSimulation(f"a domain shrank below one cell at t = {t:g}")


@dataclass
class FrontRun:
    """One front run at one stress.

    ``velocity`` (h per unit time; > 0: hexagons invade) is the slope of W/2 after
    ``transient``; ``motion`` is +1 (hexagons invade), 0 (pinned: moved less than
    :data:`PIN_FRACTION` wavelengths over the window) or -1 (stripes invade);
    ``resolution`` the smallest speed the window resolves. ``t``, ``W`` and
    ``n_fronts`` are the record; ``energy`` the two states' energy densities.
    """

    sigma_e: float
    velocity: float
    motion: int
    resolution: float
    status: str
    energy: dict[str, float]
    t: np.ndarray = field(repr=False)
    W: np.ndarray = field(repr=False)
    n_fronts: np.ndarray = field(repr=False)
    wall_time: float = 0.0
    steps: int | None = None
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def energy_difference(self) -> float:
        """Stripes minus hexagons (> 0: the hexagons have the lower energy)."""
        return self.energy["stripes"] - self.energy["hexagons"]

    def to_dict(self) -> dict[str, Any]:
        return {
            "sigma_e": self.sigma_e,
            "velocity": self.velocity,
            "motion": self.motion,
            "resolution": self.resolution,
            "status": self.status,
            "energy_hexagons": self.energy["hexagons"],
            "energy_stripes": self.energy["stripes"],
            "wall_time": self.wall_time,
            "steps": self.steps,
            **self.settings,
        }


def _fit(t: np.ndarray, W: np.ndarray, t_fit: float, wavelength: float) -> tuple[float, int, float]:
    """(velocity, motion, resolution) from the record after ``t_fit`` (module docstring)."""
    keep = t >= t_fit
    if keep.sum() < 3:  # ended early (a domain vanished): the whole record after the start
        keep = t > t[0]
    if keep.sum() < 2:
        return math.nan, 0, math.inf
    tt, ww = t[keep], 0.5 * W[keep]
    window = float(tt[-1] - tt[0])
    v = float(np.polyfit(tt, ww, 1)[0])
    moved = v * window
    resolution = PIN_FRACTION * wavelength / window
    motion = 0 if abs(moved) < PIN_FRACTION * wavelength else int(np.sign(v))
    return v, motion, resolution


#: default run length, transient and record interval in linear times 1 / a_c (about
#: 48 time units at R/h = 40; a front made by the masks first relaxes to its nearest
#: pinned position, within about 30 / a_c there, measured)
T_MAX, TRANSIENT, INTERVAL = 200.0, 50.0, 1.0


def run_front(
    params: GSHParameters,
    sigma_e: float,
    *,
    cells: int = DEFAULT_CELLS,
    ppw: float = DEFAULT_PPW,
    t_max: float | None = None,
    transient: float | None = None,
    interval: float | None = None,
    orientation: str = "parallel",
    options: SolverOptions = SolverOptions(),  # noqa: B008  (frozen, immutable)
) -> FrontRun:
    """Evolve the two-front strip (:func:`front_strip`) at ``sigma_e`` and fit the front
    velocity (module docstring). Times default to :data:`T_MAX`, :data:`TRANSIENT` and
    :data:`INTERVAL` linear times 1 / a_c; the run ends early when a domain shrinks
    below one cell (the fronts are about to meet)."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # the scene's warnings are the caller's to report
        warnings.simplefilter("ignore")
        at = params.with_sigma_e(float(sigma_e))
    scale = 1.0 / at.a_c
    t_max = T_MAX * scale if t_max is None else check_positive("t_max", t_max)
    transient = (
        TRANSIENT * scale
        if transient is None
        else check_range("transient", transient, lo=0.0, hi=t_max, lo_open=False)
    )
    interval = INTERVAL * scale if interval is None else check_positive("interval", interval)
    states = front_states(at, ppw=ppw, orientation=orientation)
    state = front_strip(states, cells)
    tracker = _FrontTracker(states, interval)
    evo = evolve(GSHPDE(at), state, (0.0, t_max), options, trackers=[tracker])
    t, W = np.array(tracker.t), np.array(tracker.W)
    v, motion, res = _fit(t, W, transient, at.wavelength)
    run = FrontRun(
        sigma_e=float(sigma_e),
        velocity=v,
        motion=motion,
        resolution=res,
        status=evo.status,
        energy=states.energy,
        t=t,
        W=W,
        n_fronts=np.array(tracker.n_fronts),
        wall_time=time.perf_counter() - t0,
        steps=evo.solver.get("steps"),
        settings={
            "cells": cells,
            "ppw": ppw,
            "t_max": t_max,
            "transient": transient,
            "orientation": orientation,
        },
    )
    _logger.info(
        "Sigma_e = %g: v = %.4g h/t (%s), %d records to t = %.4g, %.3g s",
        sigma_e,
        v,
        {1: "hexagons invade", 0: "pinned", -1: "stripes invade"}[motion],
        t.size,
        t[-1] if t.size else 0.0,
        run.wall_time,
    )
    return run


def front_velocity(
    params: GSHParameters, sigma_values: Sequence[float], **kwargs: Any
) -> list[FrontRun]:
    """:func:`run_front` at each of ``sigma_values`` (keywords passed on)."""
    values = [check_range("sigma_e", s, lo=-1.0, lo_open=False) for s in sigma_values]
    if not values:
        raise ValueError("sigma_values must hold at least one stress")
    return [run_front(params, s, **kwargs) for s in values]


def _edge(runs: list[FrontRun], side: str) -> tuple[FrontRun, FrontRun] | None:
    """The neighbouring runs (in stress) across which the motion leaves +1 (``lower``)
    or reaches -1 (``upper``)."""
    for a, b in zip(runs, runs[1:], strict=False):
        if side == "lower" and a.motion > 0 >= b.motion:
            return a, b
        if side == "upper" and a.motion >= 0 > b.motion:
            return a, b
    return None


def depinning_stresses(
    params: GSHParameters,
    sigma_values: Sequence[float],
    *,
    tol: float = 1e-2,
    max_bisections: int = 10,
    **kwargs: Any,
) -> dict[str, Any]:
    r"""The depinning stresses :math:`\Sigma_{d-}` (hexagons invade below it) and
    :math:`\Sigma_{d+}` (stripes invade above it) from front runs (:func:`run_front`,
    keywords passed on) at ``sigma_values``, each bracket refined by bisection on the
    motion to a width below ``tol``.

    Returns ``{"lower": ..., "upper": ..., "changes": [...], "runs": [...]}``; each
    threshold is a dict with ``value`` (the bracket's midpoint, None if the scan holds
    no change of the motion on that side), ``bracket`` and a ``note``. ``runs`` are all
    runs in order of the stress; ``changes`` every change of the motion between
    neighbouring runs (``bracket``, ``motion`` before and after). Each threshold is
    the first such change from below; the motion need not be monotone further up
    (fronts can pin again at large stresses: ``changes`` shows it)."""
    check_positive("tol", tol)
    check_int("max_bisections", max_bisections, minimum=0)
    runs = sorted(front_velocity(params, sigma_values, **kwargs), key=lambda r: r.sigma_e)
    done = {r.sigma_e: r for r in runs}  # both edges may share a bracket: run each once
    out: dict[str, Any] = {}
    for side in ("lower", "upper"):
        edge = _edge(runs, side)
        if edge is None:
            out[side] = {"value": None, "bracket": None, "note": _no_edge(runs, side)}
            continue
        a, b = edge
        for _ in range(max_bisections):
            if b.sigma_e - a.sigma_e < tol:
                break
            sigma = 0.5 * (a.sigma_e + b.sigma_e)
            if sigma not in done:
                done[sigma] = run_front(params, sigma, **kwargs)
                runs.append(done[sigma])
            mid = done[sigma]
            below = mid.motion > 0 if side == "lower" else mid.motion >= 0
            a, b = (mid, b) if below else (a, mid)
        out[side] = {
            "value": 0.5 * (a.sigma_e + b.sigma_e),
            "bracket": (a.sigma_e, b.sigma_e),
            "note": f"motion {a.motion:+d} at {a.sigma_e:.6g}, {b.motion:+d} at {b.sigma_e:.6g}",
        }
    runs.sort(key=lambda r: r.sigma_e)
    out["changes"] = [
        {"bracket": (a.sigma_e, b.sigma_e), "motion": (a.motion, b.motion)}
        for a, b in zip(runs, runs[1:], strict=False)
        if a.motion != b.motion
    ]
    out["runs"] = runs
    return out


def _no_edge(runs, side: str) -> str:
    """Why a scan holds no change of the motion on ``side`` (any objects with
    ``sigma_e`` and ``motion``)."""
    ordered = sorted(runs, key=lambda r: r.sigma_e)
    lo, hi = ordered[0].sigma_e, ordered[-1].sigma_e
    if side == "lower":
        if ordered[-1].motion > 0:
            return f"hexagons invade up to the largest stress scanned ({hi:g})"
        return f"no hexagon invasion in the scan (from {lo:g})"
    if ordered[0].motion < 0:
        return f"stripes invade already at the smallest stress scanned ({lo:g})"
    return f"no stripe invasion in the scan (up to {hi:g})"
