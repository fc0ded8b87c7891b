r"""Branches of steady hexagons and stripes of the full GSH, their stability and thresholds.

The true counterpart of Fig. 4 (and, over R/h, of Fig. 3): instead of relaxing states in
time at a list of stresses (:mod:`gsh_pypde.workflows.sweeps`), the steady states are
followed by pseudo-arclength continuation (:mod:`gsh_pypde.solvers.steady`) and their
stability is read from the eigenvalues of the Jacobian. What a branch says is exact for
the discretised equation on the chosen domain, not a matter of how long one relaxed.

Domains (``cell``)
    ``"MxN"`` (default ``"1x1"``): a periodic rectangle of M x N cells of the ideal
    hexagon lattice of wavenumber :math:`k_c` (SI Eq. 71), :math:`L_x = 4\pi M/k_c`,
    :math:`L_y = 4\pi N/(\sqrt3 k_c)`, with the scene's constant coefficients on a flat
    metric (the planar model of :mod:`gsh_pypde.workflows.simulate`). It holds hexagons
    and stripes of wavenumber :math:`k_c` along the three lattice directions, so both
    branches live on the same domain and each is tested against the other's
    perturbations. The perturbations it admits are the wave vectors
    :math:`k_c(m/(2M), \sqrt3 n/(2N))`, :func:`cell_perturbations`: the hexagon triad,
    the three stripe orientations, their harmonics and the uniform mode; *not*
    modulations longer than the cell (Eckhaus, zigzag), other wavelengths or
    orientations. A larger cell admits sidebands at multiples of :math:`k_c/(2M)`.
    ``"stripe"``: one stripe wavelength on a periodic line (stripes only; only
    perturbations that keep the stripe's direction and period).
    ``--from FILE``: any state written by :func:`~gsh_pypde.tools.io.write_field` (a
    time-stepped run on a patch, a sphere or a torus) on its own grid.

Thresholds (:func:`thresholds`)
    ``hexagon_fold`` (hexagons -> flat going down: the fold that ends the stable hexagon
    segment), ``hexagon_upper`` (hexagons -> stripes going up: where that segment loses
    stability, None if it is stable to the end of the range), ``stripe_lower``
    (stripes -> hexagons going down: where the stable stripe segment ends) and ``flat``
    (flat -> pattern going up: the largest linear rate of the domain crosses zero).
    Where hexagons that lost stability are stable again further up: ``hexagon_restable``
    and the end of that segment, ``hexagon_upper2``.

Closed forms for comparison (:func:`closed_form_thresholds`): main-text Eq. 3, SI
Eq. 75 with the full coefficients (:func:`gsh_pypde.theory.boundaries_normal_form`), and
SI Eq. 75 with the resonant coupling of the hexagon triad (:func:`resonant_normal_form`).

Resolution and cost (R/h = 40, default range, measured): at :data:`DEFAULT_PPW` = 8
points per wavelength (a 16 x 10 grid, 135 real unknowns) the fold and the stripes'
branch point agree with 10 and 13 points per wavelength to 1e-6 in Sigma_e (fold
-0.3734345 at all three), and U to 0.6 % at Sigma_e = 28 (4e-4 at 10). The runs to
Sigma_e = 28 took 36-45 s, 76 s and 166 s of wall time on the shared machine at 8, 10
and 13 points per wavelength (n = 135, 209, 435), each with the eigenvalues at every
point. The cost is dominated by the dense Jacobian (n products, see
:data:`gsh_pypde.solvers.steady.DENSE_MAX`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import os
import re
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pde as pypde

from .. import plotting, theory
from ..grids.bases import basis_for_grid
from ..grids.fourier import fft_size
from ..parameters import VALIDITY_WARN, GSHParameters, params_from_scene
from ..pde import GSHPDE
from ..solvers.steady import (
    Branch,
    ContinuationSettings,
    ParameterFamily,
    SpecialPoint,
    SteadyProblem,
    continue_branch,
    newton,
)
from ..tools.io import (
    DirectoryLock,
    claim_output_dir,
    jsonable,
    prepare_output_dir,
    read_field,
    recover_output_dir,
    settings_digest,
    write_csv_atomic,
    write_field,
    write_figure,
    write_json_atomic,
)
from ..tools.validation import check_choice, check_int, check_positive
from .monitor import EXIT_CODES, RunMonitor
from .simulate import SolverOptions, evolve

__all__ = [
    "ContinuationResult",
    "ContinuationSpec",
    "PATTERNS",
    "cell_perturbations",
    "closed_form_thresholds",
    "compute_branches",
    "extend_hexagons",
    "figure",
    "format_result",
    "format_thresholds_table",
    "hexagon_cell",
    "make_cell",
    "parse_cell",
    "pattern_guess",
    "resonant_amplitudes",
    "resonant_normal_form",
    "run_continuation",
    "stripe_cell",
    "summary",
    "thresholds",
    "thresholds_table",
    "write_outputs",
]

_logger = logging.getLogger(__name__)

#: starting patterns built from the theory (anything else given as a start is a file)
PATTERNS = ("hexagons", "stripes")
#: default resolution: points per wavelength (spectral: 10 gives the energy density of
#: a hexagon at Sigma_e = 24, R/h = 40 to 1e-7 relative and U to 1e-3, measured)
DEFAULT_PPW = 8.0
#: the default range of Sigma_e ends here at the latest (at R/h = 40 the hexagons of the
#: 1x1 cell lose stability at 33.7, measured; Table 1 is far from valid there anyway)
DEFAULT_SIGMA_MAX = 40.0
#: parameters a continuation can follow
PARAMETERS = ("sigma_e", "R_over_h")


# ---------------------------------------------------------------------- closed forms
def resonant_normal_form(params: GSHParameters) -> dict[str, float]:
    r"""SI Eq. 75 with the coupling of the full GSH's three-wave resonance.

    Projecting the rate onto the modes of a hexagon triad :math:`|{\bf k}_j| = k_c`,
    :math:`{\bf k}_1 + {\bf k}_2 + {\bf k}_3 = 0`, gives the amplitude equations
    :math:`\dot A_1 = \mu A_1 - 2\beta \bar A_2 \bar A_3 - 3c'(|A_1|^2 + 2|A_2|^2 +
    2|A_3|^2) A_1` with :math:`\mu = a_c - a`, :math:`\beta = b + \tfrac32\Gamma_1 k_c^2`
    (the :math:`\Gamma_1` term projects with :math:`-3k_c^2` on the resonant product,
    not with the plane-wave average :math:`-2k_c^2`) and :math:`c' = c + \tfrac23\Gamma_2
    k_c^2` (the :math:`\Gamma_2` term resonates like the cubic one). Slaved harmonics
    (the mean, :math:`\sqrt3 k_c`, :math:`2k_c`) are left out, as in SI Eq. 75. With
    :math:`m = \beta^2/c'`: hexagons exist above :math:`\mu = -m/15` (their fold),
    stripes are stable above :math:`4m/3`, hexagons up to :math:`16m/3`. Each
    :math:`\mu` is one :math:`\Sigma_e` since :math:`a` is linear in it.

    Returns ``beta``, ``c_prime`` and the thresholds in :math:`\Sigma_e` under the keys
    of :func:`~gsh_pypde.theory.boundaries_eq3` (``hexagon_onset`` is the fold).
    """
    if params.a2_tilde is None or params.sigma_e is None:
        raise ValueError("resonant_normal_form needs parameters built from material constants")
    k2 = params.k_c**2
    beta = params.b + 1.5 * params.Gamma1 * k2
    cp = params.c + (2.0 / 3.0) * params.Gamma2 * k2
    a2 = params.a2_tilde
    a0 = params.a - a2 * params.sigma_e
    m = beta * beta / cp

    def sigma_at(mu: float) -> float:
        return (mu - params.a_c + a0) / (-a2)

    return {
        "beta": beta,
        "c_prime": cp,
        "hexagon_onset": sigma_at(-m / 15.0),
        "flat": sigma_at(0.0),
        "hexagon_bistable": sigma_at(4.0 * m / 3.0),
        "bistable_labyrinth": sigma_at(16.0 * m / 3.0),
    }


def resonant_amplitudes(params: GSHParameters, sigma_e: np.ndarray) -> dict[str, np.ndarray]:
    r"""U of hexagons (stable and unstable root) and stripes from the amplitude equations
    of :func:`resonant_normal_form`: :math:`U_H = 9|R|`, :math:`15c'R^2 - 2\beta|R| - \mu
    = 0`; :math:`U_S = 4\sqrt{\mu/(3c')}`; NaN where a branch does not exist."""
    nf = resonant_normal_form(params)
    beta, cp = nf["beta"], nf["c_prime"]
    s = np.asarray(sigma_e, dtype=float)
    mu = params.a_c - (params.a + params.a2_tilde * (s - params.sigma_e))
    disc = beta * beta + 15.0 * cp * mu
    root = np.sqrt(np.where(disc >= 0, disc, np.nan))
    lower = np.where(mu <= 0, 9.0 * (beta - root) / (15.0 * cp), np.nan)
    return {
        "hexagons": 9.0 * (beta + root) / (15.0 * cp),
        "hexagons_unstable": lower,
        "stripes": 4.0 * np.sqrt(np.where(mu >= 0, mu, np.nan) / (3.0 * cp)),
    }


def closed_form_thresholds(params: GSHParameters) -> dict[str, dict[str, float]]:
    """Eq. 3, SI Eq. 75 with the full coefficients, and with the resonant coupling, each
    as {hexagon_fold, flat, stripe_lower, hexagon_upper} in Sigma_e."""
    rename = {
        "hexagon_onset": "hexagon_fold",
        "flat": "flat",
        "hexagon_bistable": "stripe_lower",
        "bistable_labyrinth": "hexagon_upper",
    }
    out = {}
    sources = {
        "eq3": theory.boundaries_eq3(params.kappa or 0.0, params.c1),
        "normal_form": theory.boundaries_normal_form(params),
        "resonant": resonant_normal_form(params),
    }
    for name, b in sources.items():
        out[name] = {new: float(b[old]) for old, new in rename.items()}
    return out


# ---------------------------------------------------------------------- cells
def parse_cell(text: str) -> tuple[str, tuple[int, int]]:
    """``"MxN"`` -> ("hex", (M, N)); ``"stripe"`` -> ("stripe", (1, 1)); else ValueError
    naming --cell."""
    t = str(text).strip().lower()
    if t == "stripe":
        return "stripe", (1, 1)
    match = re.fullmatch(r"(\d+)x(\d+)", t)
    if not match or int(match[1]) < 1 or int(match[2]) < 1:
        raise ValueError(
            f"--cell = {text!r} is not supported (allowed: MxN with integers M, N >= 1, "
            "multiples of the hexagon cell, e.g. 1x1 or 2x2; or 'stripe')"
        )
    m, n = int(match[1]), int(match[2])
    if m * n > 64:
        raise ValueError(f"--cell = {text!r} is too large (allowed: M * N <= 64)")
    return "hex", (m, n)


def hexagon_cell(
    params: GSHParameters, cells: tuple[int, int] = (1, 1), *, ppw: float = DEFAULT_PPW
) -> pypde.CartesianGrid:
    r"""Periodic rectangle of M x N cells of the hexagon lattice of wavenumber k_c."""
    k, lam = params.k_c, params.wavelength
    Lx = cells[0] * 4.0 * math.pi / k
    Ly = cells[1] * 4.0 * math.pi / (math.sqrt(3.0) * k)
    nx = fft_size(math.ceil(ppw * Lx / lam))
    ny = fft_size(math.ceil(ppw * Ly / lam))
    return pypde.CartesianGrid([[0.0, Lx], [0.0, Ly]], [nx, ny], periodic=True)


def stripe_cell(params: GSHParameters, *, ppw: float = DEFAULT_PPW) -> pypde.CartesianGrid:
    """One wavelength 2 pi / k_c on a periodic line."""
    return pypde.CartesianGrid(
        [[0.0, params.wavelength]], [fft_size(math.ceil(ppw))], periodic=True
    )


def make_cell(params: GSHParameters, cell: str, *, ppw: float = DEFAULT_PPW):
    kind, cells = parse_cell(cell)
    if kind == "stripe":
        return stripe_cell(params, ppw=ppw)
    return hexagon_cell(params, cells, ppw=ppw)


def cell_perturbations(grid: Any, params: GSHParameters) -> str:
    """One sentence: which perturbations a domain admits (module docstring)."""
    k = params.k_c
    if isinstance(grid, pypde.CartesianGrid) and grid.dim == 1:
        return (
            "one stripe wavelength on a line: only perturbations with the stripe's "
            "direction and period (no hexagons, no modulations); use --cell MxN for more"
        )
    if isinstance(grid, pypde.CartesianGrid):
        Lx, Ly = (hi - lo for lo, hi in grid.axes_bounds)
        mx, my = Lx * k / (4 * math.pi), Ly * k * math.sqrt(3) / (4 * math.pi)
        return (
            f"periodic {mx:.3g} x {my:.3g} hexagon cells: wave vectors k_c (m/{2 * mx:.3g}, "
            f"sqrt(3) n/{2 * my:.3g}) for integers m, n, i.e. the hexagon triad, the three "
            "stripe orientations at k_c, their harmonics and the uniform mode; no "
            "modulations longer than the domain (Eckhaus, zigzag) and no other "
            "wavelengths or orientations; a larger --cell admits more"
        )
    return f"every perturbation the {type(grid).__name__} resolves (its whole basis)"


def pattern_guess(kind: str, grid: pypde.CartesianGrid, params: GSHParameters) -> np.ndarray:
    r"""Grid values of ideal hexagons (inward dimples, SI Eq. 71 with A < 0) or stripes
    along x at wavenumber k_c, amplitudes from :func:`resonant_normal_form` (at the
    fold where the hexagons do not exist)."""
    check_choice("pattern", kind, PATTERNS)
    k = params.k_c
    nf = resonant_normal_form(params)
    beta, cp = nf["beta"], nf["c_prime"]
    mu = params.a_c - params.a
    x = grid.cell_coords[..., 0]
    if kind == "stripes":
        return 2.0 * math.sqrt(max(mu, 0.01 * params.a_c) / (3.0 * cp)) * np.cos(k * x)
    if grid.dim != 2:
        raise ValueError("hexagons need a two-dimensional cell (--cell MxN, not 'stripe')")
    y = grid.cell_coords[..., 1]
    R = (beta + math.sqrt(max(beta * beta + 15.0 * cp * mu, 0.0))) / (15.0 * cp)
    R = max(R, 0.05)
    return (
        -2.0 * R * (np.cos(k * x) + 2.0 * np.cos(0.5 * k * x) * np.cos(0.5 * math.sqrt(3) * k * y))
    )


# ---------------------------------------------------------------------- the computation
@dataclass
class ContinuationSpec:
    """What to continue, where, and how finely.

    Args:
        scene: the scene (keys of :func:`~gsh_pypde.parameters.params_from_scene`,
            material constants; empty: the default scene, R/h = 40, eta 0.328).
        start: patterns (:data:`PATTERNS`) and/or paths of stored states.
        parameter: ``"sigma_e"`` or ``"R_over_h"``.
        p_range: (lo, hi) of the parameter; None: from the closed forms (Sigma_e: three
            times below the resonant hexagon fold, at least -1, to twice the larger
            upper threshold, at most :data:`DEFAULT_SIGMA_MAX`; R/h: 20 to 1000).
        p_start: where the branches start (None: the scene's value; a scene without
            one starts at Sigma_e = 1, or half the upper end of the range if that is
            smaller).
        cell: ``"MxN"`` hexagon cells or ``"stripe"`` (module docstring).
        ppw: points per wavelength of the cells.
        ds_max: largest arclength step (None: the range over 30).
        max_steps: steps per direction and branch.
        nev: eigenvalues per point (raised where more are unstable).
        locate: locate folds and branch points by bisection.
    """

    scene: dict[str, Any] = field(default_factory=dict)
    start: tuple[str, ...] = PATTERNS
    parameter: str = "sigma_e"
    p_range: tuple[float, float] | None = None
    p_start: float | None = None
    cell: str = "1x1"
    ppw: float = DEFAULT_PPW
    ds_max: float | None = None
    max_steps: int = 300
    nev: int = 6
    locate: bool = True

    def __post_init__(self) -> None:
        check_choice("parameter", self.parameter, PARAMETERS)
        parse_cell(self.cell)
        check_positive("ppw", self.ppw)
        if self.ppw < 4:
            raise ValueError(f"ppw = {self.ppw!r} is out of range (allowed: ppw >= 4)")
        check_int("max_steps", self.max_steps, minimum=1)
        check_int("nev", self.nev, minimum=1)
        if isinstance(self.start, (str, os.PathLike)):  # one name, not its characters
            self.start = (self.start,)
        if not self.start:
            raise ValueError("start must name at least one pattern or file")
        self.start = tuple(str(s) for s in self.start)
        if self.p_range is not None:
            try:
                lo, hi = (float(v) for v in self.p_range)
            except (TypeError, ValueError):
                raise ValueError(
                    f"p_range must be a pair (lo, hi) with lo < hi, got {self.p_range!r}"
                ) from None
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"the range must be LO HI with LO < HI, got {self.p_range!r}")
            self.p_range = (lo, hi)
        if self.ds_max is not None:
            check_positive("ds_max", self.ds_max)

    def identity(self) -> dict[str, Any]:
        """The settings as JSON (what :func:`default_out` hashes and ``settings.json``
        holds)."""
        return jsonable(dataclasses.asdict(self))

    def params(self) -> GSHParameters:
        """The scene's parameters (material constants required)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the caller logs the scene's warnings
            params = params_from_scene(self.scene or None)
        if params.eta is None:
            raise ValueError(
                "continuation needs a scene of material constants (--eta, --nu, --c1, "
                "--R-over-h ...), not raw coefficients"
            )
        return params

    def family(self, params: GSHParameters) -> ParameterFamily:
        if self.parameter == "sigma_e":
            return ParameterFamily.sigma_e(params)
        return ParameterFamily.R_over_h(params)

    def resolved_range(self, params: GSHParameters) -> tuple[float, float]:
        if self.p_range is not None:
            lo, hi = self.p_range
        elif self.parameter == "R_over_h":
            lo, hi = 20.0, 1000.0
        else:
            if not params.kappa:
                lo, hi = -0.5, 4.0
            else:
                res = resonant_normal_form(params)
                eq3 = theory.boundaries_eq3(params.kappa, params.c1)
                lo = max(-1.0, 3.0 * min(res["hexagon_onset"], float(eq3["hexagon_onset"])))
                hi = 2.0 * max(res["bistable_labyrinth"], float(eq3["bistable_labyrinth"]))
                hi = min(hi, DEFAULT_SIGMA_MAX)
        bounds = (-1.0, 1e6) if self.parameter == "sigma_e" else (1.0, 1e12)
        if lo < bounds[0] or hi > bounds[1]:
            flag = "--sigma-e-range" if self.parameter == "sigma_e" else "--R-over-h-range"
            raise ValueError(
                f"{flag} = ({lo:g}, {hi:g}) is out of range (allowed: {bounds[0]:g} <= LO < "
                f"HI <= {bounds[1]:g})"
            )
        return float(lo), float(hi)

    def resolved_start(self, params: GSHParameters, p_range: tuple[float, float]) -> float:
        if self.p_start is not None:
            p0 = float(self.p_start)
        elif self.parameter == "R_over_h":
            p0 = float(params.radius) if params.radius else 40.0
        elif self.scene.get("sigma_e") is not None:
            p0 = float(params.sigma_e)
        else:
            p0 = min(1.0, 0.5 * p_range[1]) if p_range[1] > 0 else 0.5 * sum(p_range)
        if not p_range[0] < p0 < p_range[1]:
            flag = "--sigma-e" if self.parameter == "sigma_e" else "--R-over-h"
            raise ValueError(
                f"{flag} = {p0:g} (the start) must lie inside the range "
                f"({p_range[0]:g}, {p_range[1]:g})"
            )
        return p0


@dataclass
class ContinuationResult:
    """Branches (merged down + up from the start), the flat film's threshold, the
    thresholds and the closed forms, and how the computation ended."""

    spec: ContinuationSpec
    params: GSHParameters
    p_range: tuple[float, float]
    p_start: float
    branches: dict[str, Branch] = field(default_factory=dict)
    halves: dict[str, dict[str, str]] = field(default_factory=dict)
    problems: dict[str, SteadyProblem] = field(default_factory=dict, repr=False)
    grids: dict[str, Any] = field(default_factory=dict, repr=False)
    perturbations: dict[str, str] = field(default_factory=dict)
    flat: dict[str, Any] = field(default_factory=dict)
    status: str = "finished"
    message: str = ""
    wall_time: float = 0.0

    @property
    def exit_code(self) -> int:
        return EXIT_CODES.get(self.status, 1)

    @property
    def thresholds(self) -> dict[str, Any]:
        return thresholds(self)

    def closed_forms(self) -> dict[str, dict[str, float]]:
        if self.spec.parameter != "sigma_e" or not self.params.kappa:
            return {}
        return closed_form_thresholds(self.params)


def _start_state(name: str, spec: ContinuationSpec, params: GSHParameters, p0: float):
    """(grid, grid values) of a start: a pattern on the cell, or a stored state. The cell
    is built for the scene at the start value (in a continuation in R/h it keeps that
    wavenumber along the branch)."""
    if name in PATTERNS:
        with warnings.catch_warnings():  # the scene's warnings are reported by the caller
            warnings.simplefilter("ignore")
            at = spec.family(params).params(p0)
        grid = make_cell(at, spec.cell, ppw=spec.ppw)
        return grid, pattern_guess(name, grid, at)
    state = _read_start(name)
    return state.grid, np.asarray(state.data, dtype=float)


def _read_start(name: str) -> Any:
    """The stored field of a start that is not a pattern, or a one-line ValueError."""
    path = Path(name)
    if not path.is_file():
        raise ValueError(f"--from {name!r}: not a pattern ({', '.join(PATTERNS)}) and no such file")
    what = "a field.h5 of a planar, sphere or torus run, or a continuation's state"
    try:
        state, _ = read_field(path)
        basis = basis_for_grid(state.grid)
    except (OSError, KeyError, TypeError, ValueError) as err:
        raise ValueError(
            f"--from {name!r}: not a stored field this continuation can start from ({what}): {err}"
        ) from None
    if basis.eigenvalues is None:  # the steady solver needs a diagonal linear part
        raise ValueError(
            f"--from {name!r}: a field on a triangle mesh; continuation starts from {what}"
        )
    return state


#: relaxation of a start that Newton alone does not bring to a pattern, in units of the
#: linear time scale 1 / a_c (about 1000 time units at R/h = 40)
RELAX_TIMES = 20.0


def _polished_start(problem: SteadyProblem, grid: Any, values: np.ndarray, p0: float):
    """Real coordinates of the start: Newton from the given state, or, when that fails
    or falls onto the flat film (strongly nonlinear scenes, e.g. R/h = 20, where the
    normal-form amplitude is far off), from the state relaxed by time stepping for
    :data:`RELAX_TIMES` / a_c first. The relaxation keeps the symmetry of the start
    (ideal hexagons stay hexagons even where they are unstable), so it selects the
    branch, not its stability."""
    y0 = problem.space.pack(problem.basis.forward(values))
    res = newton(problem, y0, p0)
    rms0 = float(np.linalg.norm(y0))
    if res.converged and float(np.linalg.norm(res.y)) > 0.1 * rms0:
        return res.y
    eq = GSHPDE(problem.model(p0)["params"])
    t_relax = RELAX_TIMES / problem.rate_scale(p0)
    _logger.info(
        "Newton from the start failed (%s): relaxing it for t = %.4g first",
        res.message or "it fell onto the flat film",
        t_relax,
    )
    evo = evolve(eq, pypde.ScalarField(grid, values), (0.0, t_relax), SolverOptions())
    return problem.space.pack(problem.basis.forward(evo.state.data))


def _settings(spec: ContinuationSpec, span: float) -> ContinuationSettings:
    ds_max = spec.ds_max if spec.ds_max is not None else span / 20.0
    return ContinuationSettings(
        ds=ds_max / 10.0,
        ds_min=ds_max * 1e-7,
        ds_max=ds_max,
        max_steps=spec.max_steps,
        nev=spec.nev,
        locate=spec.locate,
    )


def _merge(name: str, down: Branch, up: Branch) -> Branch:
    """One branch in order of the parameter at the start: reversed down half, then up."""
    merged = Branch(name, up.parameter)
    n_down = len(down.points)
    merged.points = down.points[::-1] + up.points[1:]
    for sp in down.special:  # a special point's index is that of its state
        merged.special.append(_reindexed(sp, n_down - 1 - sp.index))
    for sp in up.special:
        merged.special.append(_reindexed(sp, n_down - 1 + sp.index))
    merged.special.sort(key=lambda s: s.index)
    merged.status = f"down: {down.status}; up: {up.status}"
    merged.message = f"down: {down.message}; up: {up.message}"
    merged.wall_time = down.wall_time + up.wall_time
    merged.evaluations = down.evaluations + up.evaluations
    return merged


def _reindexed(sp: SpecialPoint, index: int) -> SpecialPoint:
    return SpecialPoint(sp.kind, sp.p, sp.U, index, sp.point, sp.located, sp.bracket, sp.note)


def _flat_threshold(problem: SteadyProblem, p_range: tuple[float, float]) -> dict[str, Any]:
    """Where the flat film loses stability: the largest linear rate of the domain
    crosses zero (bisection; the Jacobian at u = 0 is the linear part)."""
    lo, hi = p_range

    def top(p: float) -> float:
        return float(np.max(problem.model(p)["lam"]))

    f_lo, f_hi = top(lo), top(hi)
    out: dict[str, Any] = {"stable_at_lo": f_lo < 0, "stable_at_hi": f_hi < 0, "p": None}
    if (f_lo < 0) == (f_hi < 0):
        return out
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (top(mid) < 0) == (f_lo < 0):
            lo = mid
        else:
            hi = mid
    out["p"] = 0.5 * (lo + hi)
    return out


def compute_branches(
    spec: ContinuationSpec, *, monitor: RunMonitor | None = None
) -> ContinuationResult:
    """Continue every start of ``spec`` down and up from the start value (in memory)."""
    t0 = time.perf_counter()
    params = spec.params()
    p_range = spec.resolved_range(params)
    p0 = spec.resolved_start(params, p_range)
    result = ContinuationResult(spec, params, p_range, p0)
    settings = _settings(spec, p_range[1] - p_range[0])
    offset = 0
    for name in spec.start:
        grid, values = _start_state(name, spec, params, p0)
        problem = SteadyProblem(basis_for_grid(grid), spec.family(params))
        key = Path(name).stem if name not in PATTERNS else name
        result.problems[key], result.grids[key] = problem, grid
        result.perturbations[key] = cell_perturbations(grid, params)
        y0 = _polished_start(problem, grid, values, p0)
        halves = {}
        for direction, label in ((-1, "down"), (1, "up")):

            def check(step: int, base: int = offset) -> str | None:
                return monitor.check(base + step) if monitor is not None else None

            _logger.info("continuing %s %s from %s = %g", key, label, spec.parameter, p0)
            halves[label] = continue_branch(
                problem,
                y0,
                p0,
                p_range,
                direction=direction,
                settings=settings,
                name=f"{key} {label}",
                stop_check=check,
            )
            offset += spec.max_steps
            if halves[label].status == "interrupted":
                break
        down = halves.get("down")
        up = halves.get("up")
        if up is None:  # stopped going down: the upper half never ran
            up = Branch(key, spec.parameter, points=down.points[:1], status="not run")
        result.branches[key] = _merge(key, down, up)
        result.halves[key] = {k: f"{b.status}: {b.message}" for k, b in halves.items()}
        if any(b.status == "interrupted" for b in halves.values()):
            result.status = monitor.status if monitor and monitor.status else "interrupted"
            result.message = monitor.reason if monitor and monitor.reason else "stopped"
            break
    failed = [k for k, b in result.branches.items() if not b.points or "failed" in b.status]
    if failed and result.status == "finished":
        result.status = "failed"
        result.message = f"the start of {', '.join(failed)} did not converge"
    first = next(iter(result.problems.values()), None)
    if first is not None:
        result.flat = _flat_threshold(first, p_range)
    result.wall_time = time.perf_counter() - t0
    return result


# ---------------------------------------------------------------------- thresholds
def _segments(stable: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive index ranges of consecutive stable points."""
    out, start = [], None
    for i, s in enumerate(stable):
        if s and start is None:
            start = i
        if not s and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(stable) - 1))
    return out


def _transition(branch: Branch, index: int) -> SpecialPoint | None:
    """The fold or branch point at point index - 1 or index (a located special point's
    state is inserted into the branch, on either side of the change)."""
    for sp in branch.special:
        if sp.index in (index - 1, index) and sp.kind in ("fold", "branch point"):
            return sp
    return None


def _segment_ends(branch: Branch, seg: tuple[int, int]) -> dict[str, dict[str, Any]]:
    """The stability changes at the two ends of a stable segment, in increasing p."""
    pts = branch.points
    ends = {}
    for side, inner, outer in (("start", seg[0], seg[0] - 1), ("stop", seg[1], seg[1] + 1)):
        if outer < 0 or outer >= len(pts):
            where = "end of the branch"
            ends[side] = {
                "value": None,
                "kind": "none",
                "note": f"stable to the {where} ({branch.parameter} = {pts[inner].p:.6g})",
            }
            continue
        sp = _transition(branch, max(inner, outer))
        if sp is None:  # not located: midway between the two points
            p = 0.5 * (pts[inner].p + pts[outer].p)
            ends[side] = {"value": p, "kind": "bracketed", "note": "between two points"}
        else:
            ends[side] = {"value": sp.p, "kind": sp.kind, "U": sp.U, "note": sp.note}
    first, second = ends["start"], ends["stop"]
    lo_first = pts[seg[0]].p <= pts[seg[1]].p
    return {"lower": first if lo_first else second, "upper": second if lo_first else first}


def _main_segment(branch: Branch, start_index: int) -> tuple[int, int] | None:
    arr = branch.arrays()
    segs = _segments(arr["stable"])
    if not segs:
        return None
    for seg in segs:
        if seg[0] <= start_index <= seg[1]:
            return seg
    return max(segs, key=lambda s: float(np.max(arr["U"][s[0] : s[1] + 1])))


#: keys of a second stable hexagon segment above the first (:func:`thresholds`)
_AGAIN = ("hexagon_restable", "hexagon_upper2")


def _stable_again(branch: Branch, seg: tuple[int, int]) -> dict[str, Any]:
    """Where hexagons that lost stability going up are stable again, and where that
    second stable segment ends (keys :data:`_AGAIN`), if the branch has one."""
    later = [s for s in _segments(branch.arrays()["stable"]) if s[0] > seg[1]]
    if not later or branch.points[later[0][0]].p < branch.points[seg[1]].p:
        return {}
    ends = _segment_ends(branch, later[0])
    return {_AGAIN[0]: ends["lower"], _AGAIN[1]: ends["upper"]}


def thresholds(result: ContinuationResult) -> dict[str, Any]:
    """Full-GSH thresholds from the branches (module docstring): each a dict with
    ``value`` (None: not reached in the range), ``kind`` and ``note``."""
    out: dict[str, Any] = {}
    flat = result.flat.get("p") if result.flat else None
    out["flat"] = {"value": flat, "kind": "linear", "note": "largest linear rate crosses 0"}
    for name, lower_key, upper_key in (
        ("hexagons", "hexagon_fold", "hexagon_upper"),
        ("stripes", "stripe_lower", None),
    ):
        branch = result.branches.get(name)
        if branch is None or not branch.points:
            continue
        start = next(i for i, q in enumerate(branch.points) if q.p == result.p_start)
        seg = _main_segment(branch, start)
        if seg is None:
            out[lower_key] = {"value": None, "kind": "none", "note": "no stable point"}
            continue
        ends = _segment_ends(branch, seg)
        if name == "hexagons":
            out.update(_stable_again(branch, seg))
        out[lower_key] = ends["lower"]
        if name == "hexagons" and ends["lower"]["kind"] not in ("fold", "none"):
            low = ends["lower"]
            out[lower_key] = {
                "value": None,
                "kind": low["kind"],
                "at": low["value"],
                "note": f"the stable hexagons end going down at a {low['kind']} at "
                f"{branch.parameter} = {low['value']:.6g}, not at a fold",
            }
        if upper_key:
            out[upper_key] = ends["upper"]
    return out


def thresholds_table(
    R_over_h: list[float],
    *,
    eta: float = 0.328,
    nu: float = 0.5,
    c1: float | None = None,
    ppw: float = DEFAULT_PPW,
    sigma_max: float = DEFAULT_SIGMA_MAX,
    monitor: RunMonitor | None = None,
) -> list[dict[str, Any]]:
    """For each R/h: the full-GSH thresholds (minimal hexagon cell, both branches) next
    to Eq. 3, SI Eq. 75 with the full coefficients and with the resonant coupling.

    Each radius runs the default range (fine steps where the closed forms put the
    thresholds); then the hexagon branch is continued on to ``sigma_max``
    (:func:`extend_hexagons`) to find where it loses stability if it has not yet, and
    whether it is stable again further up.
    """
    rows = []
    for R in R_over_h:
        scene = {"eta": eta, "nu": nu, "R_over_h": float(R)}
        if c1 is not None:
            scene["c1"] = c1
        spec = ContinuationSpec(scene=scene, ppw=ppw)
        params = spec.params()
        t0 = time.perf_counter()
        result = compute_branches(spec, monitor=monitor)
        if "hexagons" in result.branches and result.p_range[1] < sigma_max:
            extend_hexagons(result, sigma_max)
        th = result.thresholds
        hi = result.p_range[1]
        row = {
            "R_over_h": float(R),
            "kappa": 1.0 / float(R),
            "wall_s": time.perf_counter() - t0,
            "status": result.status,
            "sigma_range": [result.p_range[0], hi],
        }
        for key in ("flat", "hexagon_fold", "stripe_lower", "hexagon_upper", *_AGAIN):
            row[f"gsh_{key}"] = th.get(key, {}).get("value")
            row[f"gsh_{key}_kind"] = th.get(key, {}).get("kind")
            row[f"gsh_{key}_at"] = th.get(key, {}).get("at")
        for source, values in closed_form_thresholds(params).items():
            for key, v in values.items():
                row[f"{source}_{key}"] = v
        rows.append(row)
        _logger.info(
            "R/h = %g: %s",
            R,
            {k: row[f"gsh_{k}"] for k in ("hexagon_fold", "stripe_lower", "hexagon_upper")},
        )
        if result.status in ("interrupted", "terminated", "time limit"):
            break
    return rows


def extend_hexagons(result: ContinuationResult, p_max: float) -> None:
    """Continue the hexagon branch of ``result`` from its upper end on to ``p_max``, in
    place (the points and special points are appended; the range grows to ``p_max``)."""
    branch = result.branches["hexagons"]
    problem = result.problems["hexagons"]
    end = branch.points[-1]
    if end.p >= p_max or "up: range" not in branch.status:  # only a branch that ran on
        return
    span = p_max - end.p
    ext = continue_branch(
        problem,
        end.y,
        end.p,
        (end.p - 0.01 * span, p_max),
        direction=1,
        settings=_settings(result.spec, span),
        name="hexagons (extended)",
    )
    offset = len(branch.points) - 1
    branch.points.extend(ext.points[1:])
    for sp in ext.special:
        branch.special.append(_reindexed(sp, offset + sp.index))
    branch.status += f"; extended: {ext.status}"
    branch.wall_time += ext.wall_time
    branch.evaluations += ext.evaluations
    result.p_range = (result.p_range[0], float(p_max))


def _gsh_cell(row: dict[str, Any], key: str) -> str:
    """The full-GSH entry of a table cell: the value, '>HI' (stable to the end of the
    range), 'bp X' (the stable segment ends at a branch point, not a fold), 'never'."""
    v = row.get(f"gsh_{key}")
    if v is not None:
        return f"{v:.4g}"
    kind, at = row.get(f"gsh_{key}_kind"), row.get(f"gsh_{key}_at")
    if at is not None:
        return f"bp {at:.3g}"
    if kind == "none" and key == "hexagon_upper":
        return f">{row['sigma_range'][1]:.3g}"
    if kind == "none" and key == "hexagon_fold":
        return f"<{row['sigma_range'][0]:.3g}"
    return "never"


def format_thresholds_table(rows: list[dict[str, Any]]) -> str:
    """Plain-text table: each threshold as full GSH | Eq. 3 | normal form (SI Eq. 75, full
    coefficients) | normal form with the resonant coupling."""
    cols = ("full GSH", "Eq. 3", "NF", "resonant")
    titles = ("hexagons -> flat (fold)", "stripes -> hexagons", "hexagons -> stripes")
    width = 11 * len(cols)
    lines = [f"{'R/h':>6} | " + " | ".join(f"{t:^{width}}" for t in titles)]
    lines.append(f"{'':>6} | " + " | ".join("".join(f"{c:>11}" for c in cols) for _ in titles))
    for r in rows:
        cells = []
        for key in ("hexagon_fold", "stripe_lower", "hexagon_upper"):
            vals = [_gsh_cell(r, key)] + [
                f"{r[f'{s}_{key}']:.4g}" for s in ("eq3", "normal_form", "resonant")
            ]
            cells.append("".join(f"{v:>11}" for v in vals))
        lines.append(f"{r['R_over_h']:6g} | " + " | ".join(cells))
    again = [
        f"R/h = {r['R_over_h']:g}: {r['gsh_hexagon_restable']:.4g} to "
        + (f"{r['gsh_hexagon_upper2']:.4g}" if r.get("gsh_hexagon_upper2") else "the end")
        for r in rows
        if r.get("gsh_hexagon_restable") is not None
    ]
    if again:
        lines.append("full GSH hexagons stable again (second window): " + "; ".join(again))
    return "\n".join(lines)


# ---------------------------------------------------------------------- files
#: columns of the per-branch CSV files
BRANCH_COLUMNS = (
    "index",
    "p",
    "U",
    "u_min",
    "u_max",
    "mean",
    "energy_density",
    "stable",
    "n_unstable",
    "leading_eigenvalue",
    "residual",
)


def _figure_data(result: ContinuationResult) -> dict[str, Any]:
    """Plain arrays and special points for :func:`gsh_pypde.plotting.plot_continuation`."""
    branches = {name: _with_flat_ends(b) for name, b in result.branches.items()}
    special = [
        {"branch": name, **sp.to_dict()}
        for name, b in result.branches.items()
        for sp in b.special
        if sp.kind != "end"
    ]
    flat = result.flat.get("p")
    curves = {}
    if result.spec.parameter == "sigma_e" and result.params.kappa:
        s = np.linspace(*result.p_range, 400)
        amp = resonant_amplitudes(result.params, s)
        curves = {"resonant normal form": {"p": s, **amp}}
    return {"branches": branches, "special": special, "flat": flat, "curves": curves}


def _with_flat_ends(branch: Branch) -> dict[str, np.ndarray]:
    """Arrays p, U, stable with the points where the branch meets u = 0 added at its ends
    (for drawing: the branch is followed until a step away from the flat film)."""
    arr = branch.arrays()
    p, U, st = list(arr["p"]), list(arr["U"]), list(arr["stable"])
    last = len(branch.points) - 1
    for sp in branch.special:
        if sp.kind != "flat" or not p:
            continue
        if sp.index == 0:
            p, U, st = [sp.p, *p], [0.0, *U], [st[0], *st]
        elif sp.index == last:
            p, U, st = [*p, sp.p], [*U, 0.0], [*st, st[-1]]
    return {"p": np.array(p), "U": np.array(U), "stable": np.array(st, dtype=bool)}


def figure(result: ContinuationResult):
    """The Fig. 4-style diagram of a result (a matplotlib Figure)."""
    data = _figure_data(result)
    params = result.params
    title = (
        f"continuation, R/h = {params.radius:g}, eta = {params.eta:g} ({result.spec.cell} cell)"
        if params.radius
        else f"continuation, planar, eta = {params.eta:g}"
    )
    return plotting.plot_continuation(
        data["branches"],
        special=data["special"],
        flat=data["flat"],
        kappa=params.kappa if result.spec.parameter == "sigma_e" else None,
        c1=params.c1,
        curves=data["curves"],
        parameter=result.spec.parameter,
        title=title,
    )


def summary(result: ContinuationResult) -> dict[str, Any]:
    """Everything but the arrays, JSON-ready."""
    branches = {}
    for name, b in result.branches.items():
        arr = b.arrays()
        stabs = [q.stability for q in b.points if q.stability is not None]
        branches[name] = {
            "status": result.halves.get(name, {}),
            "points": len(b.points),
            "wall_time_s": b.wall_time,
            "rate_evaluations": b.evaluations,
            "max_newton_residual": float(np.max(arr["residual"])) if b.points else None,
            "max_symmetry_residual": max(
                (max(s.symmetry_residuals, default=0.0) for s in stabs), default=None
            ),
            "max_eigen_residual": max((s.residual for s in stabs), default=None),
            "symmetry_modes": stabs[0].symmetry_modes if stabs else [],
            "perturbations": result.perturbations.get(name),
            "special_points": [sp.to_dict() for sp in b.special],
        }
    return {
        "status": result.status,
        "message": result.message,
        "parameter": result.spec.parameter,
        "range": list(result.p_range),
        "start": result.p_start,
        "cell": result.spec.cell,
        "ppw": result.spec.ppw,
        "wall_time_s": result.wall_time,
        "parameters": result.params.to_dict(),
        "branches": branches,
        "flat": result.flat,
        "thresholds": result.thresholds,
        "closed_forms": result.closed_forms(),
        "newton_tolerance": ContinuationSettings().newton_tol,
    }


def write_outputs(result: ContinuationResult, out: Path) -> list[str]:
    """``branches.json``, ``branch_<name>.csv``, ``special_points.csv``, ``states/*.h5``,
    ``summary.json`` and ``bifurcation.png`` into ``out``; returns the file names."""
    files = []
    arrays = {name: b.arrays() for name, b in result.branches.items()}
    write_json_atomic(
        out / "branches.json",
        {
            name: {
                ("sigma_e" if k == "p" and result.spec.parameter == "sigma_e" else k): v
                for k, v in arr.items()
            }
            for name, arr in arrays.items()
        },
    )
    files.append("branches.json")
    for name, arr in arrays.items():
        rows = [
            {"index": i, **{k: arr[k][i] for k in BRANCH_COLUMNS[1:]}} for i in range(arr["p"].size)
        ]
        write_csv_atomic(out / f"branch_{name}.csv", rows, BRANCH_COLUMNS)
        files.append(f"branch_{name}.csv")
    files += _write_special(result, out)
    write_json_atomic(out / "summary.json", summary(result))
    files.append("summary.json")
    if any(b.points for b in result.branches.values()):
        write_figure(figure(result), out / "bifurcation.png")
        files.append("bifurcation.png")
    return files


def _write_special(result: ContinuationResult, out: Path) -> list[str]:
    states = out / "states"
    rows = []
    for name, b in result.branches.items():
        grid, problem = result.grids[name], result.problems[name]
        for k, sp in enumerate(b.special):
            row = {
                "branch": name,
                "kind": sp.kind,
                "p": sp.p,
                "U": sp.U,
                "located": sp.located,
                "note": sp.note,
                "file": "",
            }
            if sp.point is not None and sp.kind != "flat":
                states.mkdir(exist_ok=True)
                fname = f"{name}_{k:02d}_{sp.kind.replace(' ', '_')}.h5"
                state = pypde.ScalarField(grid, problem.space.values(sp.point.y), label="u")
                write_field(
                    state,
                    states / fname,
                    0.0,
                    {result.spec.parameter: sp.point.p, "U": sp.point.info["U"]},
                )
                row["file"] = f"states/{fname}"
            rows.append(row)
    write_csv_atomic(
        out / "special_points.csv", rows, ("branch", "kind", "p", "U", "located", "note", "file")
    )
    return ["special_points.csv"] + (["states/"] if states.is_dir() else [])


#: the settings of the continuation whose files a directory holds
SETTINGS_FILE = "settings.json"


def default_out(spec: ContinuationSpec, root: str | Path = "runs") -> Path:
    """``runs/continue-R<R/h>-<hash of the settings>`` (``continue-planar-...`` without a
    radius): one directory per distinct continuation."""
    params = spec.params()
    where = f"R{params.radius:g}" if params.radius else "planar"
    return Path(root) / f"continue-{where}-{settings_digest(spec.identity())}"


def _claim_output_dir(path: Path, spec: ContinuationSpec) -> None:
    """Refuse a directory that holds other results; record these settings in it. A
    continuation does not resume: the same settings are computed again and their files
    replaced."""
    claim_output_dir(path, SETTINGS_FILE, "continuation", spec.identity())


def _warn_outside_expansion(spec: ContinuationSpec) -> None:
    """Log when a continuation in R/h reaches radii where Table 1's expansion is beyond
    its validity (the scene's own warnings are the caller's)."""
    if spec.parameter != "R_over_h":
        return
    params = spec.params()
    lo = spec.resolved_range(params)[0]
    with warnings.catch_warnings():  # reported below, once, with what it means here
        warnings.simplefilter("ignore")
        v = spec.family(params).params(lo).validity
    if v is not None and v > VALIDITY_WARN:
        _logger.warning(
            "at R/h = %g the curvature expansion is beyond its validity (12(1+nu) kappa^2 "
            "eta^(-4/3) = %.3g > %g): the branches there follow the truncated Table 1 "
            "coefficients, not the physics",
            lo,
            v,
            VALIDITY_WARN,
        )


def run_continuation(
    spec: ContinuationSpec,
    out: str | Path | None,
    *,
    progress: bool = False,
    max_wall: float | None = None,
) -> ContinuationResult:
    """Compute the branches under a :class:`~gsh_pypde.workflows.monitor.RunMonitor`
    (SIGINT / SIGTERM / ``max_wall`` stop at the next step, with what was computed
    written) and write the files (module :func:`write_outputs`) if ``out`` is given."""
    for name in spec.start:  # a bad start fails before the directory is claimed
        if name not in PATTERNS:
            _read_start(name)
    path = prepare_output_dir(out, create_parents=True) if out is not None else None
    with DirectoryLock(path) if path is not None else contextlib.nullcontext():
        if path is not None:
            _claim_output_dir(path, spec)
            recover_output_dir(path)  # after the claim: only in a directory of its own
        return _run_continuation(spec, path, progress, max_wall)


def _run_continuation(spec, path: Path | None, progress: bool, max_wall) -> ContinuationResult:
    """:func:`run_continuation` holding its output directory (if any)."""
    _warn_outside_expansion(spec)
    total = len(spec.start) * 2 * spec.max_steps
    monitor = RunMonitor(
        0.0, float(total), max_wall=max_wall, progress=progress, cost_warning=False
    )
    with monitor:  # the files too: a signal while they are written waits for them
        result = compute_branches(spec, monitor=monitor)
        if path is not None:
            files = write_outputs(result, path)
            _logger.info("files in %s: %s", path, " ".join(files))
    return result


def format_result(result: ContinuationResult) -> str:
    """Human-readable report: branches, special points, thresholds against the closed
    forms, and what the domain admits."""
    name = "Sigma_e" if result.spec.parameter == "sigma_e" else "R/h"
    lines = [
        f"continuation in {name} over {result.p_range[0]:.4g} .. {result.p_range[1]:.4g} "
        f"from {result.p_start:g} ({result.status}, {result.wall_time:.3g} s)"
    ]
    for key, b in result.branches.items():
        arr = b.arrays()
        worst = f"{np.max(arr['residual']):.2g}" if b.points else "-"
        lines.append(f"{key}: {len(b.points)} points, max Newton residual {worst}; {b.status}")
        for sp in b.special:
            if sp.kind != "end":
                lines.append(f"  {sp.kind:<13} {name} = {sp.p:<10.6g} U = {sp.U:.4g} h  {sp.note}")
        lines.append(f"  domain: {result.perturbations.get(key, '')}")
    th = result.thresholds
    closed = result.closed_forms()
    labels = {
        "hexagon_fold": "hexagons -> flat (down)",
        "flat": "flat -> pattern (up)",
        "stripe_lower": "stripes -> hexagons (down)",
        "hexagon_upper": "hexagons -> stripes (up)",
    }
    lines.append(f"{'threshold':<28} {'full GSH':>10} {'Eq. 3':>9} {'NF':>9} {'resonant':>9}")
    for key, label in labels.items():
        t = th.get(key)
        if t is None:
            continue
        v = "none" if t["value"] is None else f"{t['value']:.4g}"
        ref = [closed.get(s, {}).get(key) for s in ("eq3", "normal_form", "resonant")]
        refs = " ".join(f"{r:9.4g}" if r is not None else f"{'-':>9}" for r in ref)
        lines.append(
            f"{label:<28} {v:>10} {refs}" + ("" if t["value"] is not None else f"  ({t['note']})")
        )
    return "\n".join(lines)
