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
    time-stepped run on a patch, a sphere, a torus or a triangle mesh) on its own grid.
    On a torus or a mesh the geometry gives the curvature terms: the scene has no
    radius, and the continuation is in Sigma_e (material constants) or mu (raw
    coefficients), not R/h. A mesh keeps no continuous symmetry (no phase conditions).

Parameters: ``sigma_e`` and ``R_over_h`` for scenes of material constants; ``mu`` =
:math:`a_c - a` for scenes of raw coefficients (``continue --gamma0 .. --a .. --c ..``):
the coefficient a continued so that, as with :math:`\Sigma_e`, larger values force more
and the thresholds keep their meaning (``mu = 0``: the planar onset).

Thresholds (:func:`thresholds`)
    ``hexagon_fold`` (hexagons -> flat going down: the fold that ends the stable hexagon
    segment), ``hexagon_upper`` (hexagons -> stripes going up: where that segment loses
    stability, None if it is stable to the end of the range), ``stripe_lower``
    (stripes -> hexagons going down: where the stable stripe segment ends) and ``flat``
    (flat -> pattern going up: the largest linear rate of the domain crosses zero).
    Where hexagons that lost stability are stable again further up: ``hexagon_restable``
    and the end of that segment, ``hexagon_upper2``.

Energies (:func:`energies`)
    the uniform state :math:`u_0 \ne 0` along the branches and the Maxwell points (equal
    free-energy density) of every pair of branches, of each branch and the flat film,
    and of each branch and the uniform state
    (:func:`~gsh_pypde.solvers.steady.maxwell_points`); with ``relax_wavenumber`` also
    the hexagon-stripe Maxwell point of patterns at their wavenumbers of least energy
    (:mod:`gsh_pypde.workflows.continuation_relax`).

Stability over the whole plane (``bloch = N``, :func:`bloch_stability`)
    on planar cells, the largest Bloch growth rate over N x N wave vectors of the
    cell's Brillouin zone at every point, instead of only the perturbations the cell
    admits (:mod:`gsh_pypde.solvers.steady.bloch`).

Closed forms for comparison (:func:`gsh_pypde.theory.closed_form_thresholds`): main-text
Eq. 3, SI Eq. 75 with the full coefficients (:func:`gsh_pypde.theory.boundaries_normal_form`),
and SI Eq. 75 with the resonant coupling of the hexagon triad
(:func:`gsh_pypde.theory.resonant_normal_form`).

Files (:mod:`gsh_pypde.workflows.continuation_files`): :func:`run_continuation` computes
and writes; the text for the terminal is the command line's (``gsh-pypde continue``).

Resolution and cost (R/h = 40, default range, measured): at :data:`DEFAULT_PPW` = 8
points per wavelength (a 16 x 10 grid, 135 real unknowns) the fold and the stripes'
branch point agree with 12 and 16 points per wavelength to 1e-6 in Sigma_e (fold
-0.37343449 at 8, -0.37343450 at 12), the hexagon-stripe Maxwell point to 7e-5
(1.90372, 1.90365), but the hexagons' branch point moves from 33.708 to 33.636 and the
stripes' at 32.12 is not there at 12: ``converge`` (``continue --converge TOL``,
:mod:`~gsh_pypde.workflows.continuation_converge`) gives every threshold with its
change. The runs to Sigma_e = 28 took 36-45 s, 76 s and 166 s of wall time on the
shared machine at 8, 10 and 13 points per wavelength (n = 135, 209, 435), each with the
eigenvalues at every point. The cost is dominated by the dense Jacobian (n products,
see :data:`gsh_pypde.solvers.steady.DENSE_MAX`).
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

from .. import theory
from ..grids.bases import basis_for_grid
from ..grids.fourier import fft_size
from ..parameters import VALIDITY_WARN, GSHParameters, params_from_scene
from ..pde import GSHPDE
from ..solvers.steady import (
    Branch,
    ContinuationSettings,
    Crossing,
    ParameterFamily,
    SpecialPoint,
    SteadyProblem,
    bloch_branch,
    bloch_limits,
    continue_branch,
    flat_threshold,
    maxwell_points,
    newton,
    uniform_branch,
)
from ..solvers.steady.bloch import BLOCH_MODES
from ..theory import closed_form_thresholds, resonant_amplitudes, resonant_normal_form
from ..tools.io import DirectoryLock, jsonable, prepare_output_dir, read_field, recover_output_dir
from ..tools.validation import check_choice, check_int, check_positive
from .continuation_converge import converge_thresholds
from .continuation_files import (
    BRANCH_COLUMNS,
    SETTINGS_FILE,
    claim_continuation_dir,
    default_out,
    figure,
    summary,
    write_outputs,
)
from .continuation_relax import relaxed_maxwell
from .monitor import EXIT_CODES, RunMonitor
from .simulate import SolverOptions, evolve

__all__ = [
    "BRANCH_COLUMNS",
    "SETTINGS_FILE",
    "ContinuationResult",
    "ContinuationSpec",
    "PATTERNS",
    "cell_perturbations",
    "closed_form_thresholds",
    "compute_branches",
    "bloch_stability",
    "default_out",
    "energies",
    "extend_hexagons",
    "figure",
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
#: 1x1 cell lose stability at 33.71 at 8 and 33.64 at 12 points per wavelength,
#: measured; Table 1 is far from valid there anyway)
DEFAULT_SIGMA_MAX = 40.0
#: the largest Bloch grid (q points per direction): N^2 / 2 dense eigenproblems a point
MAX_BLOCH = 64
#: parameters a continuation can follow
PARAMETERS = ("sigma_e", "R_over_h", "mu")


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
    if basis_for_grid(grid).eigenvalues is None:
        return (
            f"every perturbation the {type(grid).__name__} resolves (its vertex values); a "
            "mesh keeps no continuous symmetry, so the rotation modes of a closed surface "
            "are not excluded: they appear as eigenvalues of the size of the pinning to "
            "the vertices"
        )
    return f"every perturbation the {type(grid).__name__} resolves (its whole basis)"


def pattern_guess(kind: str, grid: pypde.CartesianGrid, params: GSHParameters) -> np.ndarray:
    r"""Grid values of ideal hexagons (inward dimples, SI Eq. 71 with A < 0) or stripes
    along x at wavenumber k_c, amplitudes from the resonant amplitude equations
    (:func:`~gsh_pypde.theory.resonant_normal_form`; at the
    fold where the hexagons do not exist)."""
    check_choice("pattern", kind, PATTERNS)
    k = params.k_c
    beta, cp = theory.resonant_coupling(params)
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
        scene: the scene (keys of :func:`~gsh_pypde.parameters.params_from_scene`:
            material constants or raw coefficients; empty: the default scene, R/h = 40,
            eta 0.328).
        start: patterns (:data:`PATTERNS`) and/or paths of stored states.
        parameter: ``"sigma_e"``, ``"R_over_h"`` or ``"mu"`` (:math:`a_c - a`, for raw
            coefficients: larger values force more); None: ``"mu"`` for a scene of raw
            coefficients, else ``"sigma_e"``.
        p_range: (lo, hi) of the parameter; None: from the closed forms (Sigma_e: three
            times below the resonant hexagon fold, at least -1, to twice the larger
            upper threshold, at most :data:`DEFAULT_SIGMA_MAX`; R/h: 20 to 1000; mu:
            :func:`_default_mu_range`).
        p_start: where the branches start (None: the scene's value; a scene without
            one starts at Sigma_e = 1, or half the upper end of the range if that is
            smaller).
        cell: ``"MxN"`` hexagon cells or ``"stripe"`` (module docstring).
        ppw: points per wavelength of the cells.
        ds_max: largest arclength step (None: the range over 30).
        max_steps: steps per direction and branch.
        nev: eigenvalues per point (raised where more are unstable).
        locate: locate folds and branch points by bisection.
        bloch: Bloch wave vectors per direction of the Brillouin zone at which every
            point's stability over the whole plane is computed
            (:func:`~gsh_pypde.solvers.steady.bloch_spectrum`; planar cells only);
            0: none.
        bloch_modes: the modes retained at each Bloch wave vector
            (:meth:`~gsh_pypde.solvers.steady.bloch.BlochOperator.modes`): ``"fixed"``
            (the default, the same truncation at every q) or ``"cell"`` (exactly those
            of the M x M cell the q belong to).
        relax_wavenumber: also the Maxwell point of hexagons and stripes each at the
            wavenumber that minimises its energy
            (:func:`~gsh_pypde.workflows.continuation_relax.relaxed_maxwell`).
        converge: every threshold again at ppw x 1.5, 2, ... until two successive
            resolutions agree to this (units of the parameter;
            :mod:`~gsh_pypde.workflows.continuation_converge`); None: off.
        converge_max_ppw: the finest resolution tried (None: 3 ppw).
    """

    scene: dict[str, Any] = field(default_factory=dict)
    start: tuple[str, ...] = PATTERNS
    parameter: str | None = None
    p_range: tuple[float, float] | None = None
    p_start: float | None = None
    cell: str = "1x1"
    ppw: float = DEFAULT_PPW
    ds_max: float | None = None
    max_steps: int = 300
    nev: int = 6
    locate: bool = True
    bloch: int = 0
    bloch_modes: str = "fixed"
    relax_wavenumber: bool = False
    converge: float | None = None
    converge_max_ppw: float | None = None

    def __post_init__(self) -> None:
        if self.parameter is None:  # raw coefficients are continued in mu
            raw = any(k in (self.scene or {}) for k in ("gamma0", "a", "c", "gamma2"))
            self.parameter = "mu" if raw else "sigma_e"
        check_choice("parameter", self.parameter, PARAMETERS)
        parse_cell(self.cell)
        check_positive("ppw", self.ppw)
        if self.ppw < 4:
            raise ValueError(f"ppw = {self.ppw!r} is out of range (allowed: ppw >= 4)")
        check_int("max_steps", self.max_steps, minimum=1)
        check_int("nev", self.nev, minimum=1)
        check_int("bloch", self.bloch, minimum=0)
        check_choice("bloch_modes", self.bloch_modes, BLOCH_MODES)
        if self.bloch > MAX_BLOCH:
            raise ValueError(
                f"bloch = {self.bloch} is out of range (allowed: 0 <= bloch <= {MAX_BLOCH})"
            )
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
                flag = _FLAGS[self.parameter][0]
                raise ValueError(f"p_range ({flag} LO HI) needs finite LO < HI, got {lo:g} {hi:g}")
            self.p_range = (lo, hi)
        if self.ds_max is not None:
            check_positive("ds_max", self.ds_max)
        if self.converge is not None:
            check_positive("converge", self.converge)
        if self.converge_max_ppw is not None:
            check_positive("converge_max_ppw", self.converge_max_ppw)
            if self.converge_max_ppw <= self.ppw:
                raise ValueError(
                    f"converge_max_ppw = {self.converge_max_ppw:g} is out of range (allowed: "
                    f"converge_max_ppw > ppw = {self.ppw:g})"
                )

    def identity(self) -> dict[str, Any]:
        """The settings as JSON (what :func:`default_out` hashes and ``settings.json``
        holds)."""
        return jsonable(dataclasses.asdict(self))

    def params(self) -> GSHParameters:
        """The scene's parameters: material constants for a continuation in Sigma_e or
        R/h, any scene (raw coefficients included) for one in mu."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the caller logs the scene's warnings
            params = params_from_scene(self.scene or None)
        if params.eta is None and self.parameter != "mu":
            raise ValueError(
                f"a continuation in {self.parameter} needs a scene of material constants "
                "(--eta, --nu, --c1, --R-over-h ...); a scene of raw coefficients (--gamma0, "
                "--a, --c ...) is continued in mu = a_c - a (--mu-range)"
            )
        return params

    def family(self, params: GSHParameters) -> ParameterFamily:
        if self.parameter == "sigma_e":
            return ParameterFamily.sigma_e(params)
        if self.parameter == "mu":
            return ParameterFamily.growth_rate(params)
        return ParameterFamily.R_over_h(params)

    def resolved_range(self, params: GSHParameters) -> tuple[float, float]:
        if self.p_range is not None:
            lo, hi = self.p_range
        elif self.parameter == "R_over_h":
            lo, hi = 20.0, 1000.0
        elif self.parameter == "mu":
            lo, hi = _default_mu_range(params)
        else:
            lo, hi = _default_sigma_range(params)
        bounds = _BOUNDS[self.parameter]
        if lo < bounds[0] or hi > bounds[1]:
            raise ValueError(
                f"{_FLAGS[self.parameter][0]} = ({lo:g}, {hi:g}) is out of range (allowed: "
                f"{bounds[0]:g} <= LO < HI <= {bounds[1]:g})"
            )
        return float(lo), float(hi)

    def resolved_start(self, params: GSHParameters, p_range: tuple[float, float]) -> float:
        if self.p_start is not None:
            p0 = float(self.p_start)
        elif self.parameter == "R_over_h":
            p0 = float(params.radius) if params.radius else 40.0
        elif self.parameter == "mu":
            p0 = params.a_c - params.a
        elif self.scene.get("sigma_e") is not None:
            p0 = float(params.sigma_e)
        else:
            p0 = min(1.0, 0.5 * p_range[1]) if p_range[1] > 0 else 0.5 * sum(p_range)
        if not p_range[0] < p0 < p_range[1]:
            flag = _FLAGS[self.parameter][1]
            value = f"{params.a:g} (mu = a_c - a = {p0:g})" if self.parameter == "mu" else f"{p0:g}"
            raise ValueError(
                f"{flag} = {value} (the start) must lie inside the range "
                f"({p_range[0]:g}, {p_range[1]:g})"
            )
        return p0


#: the command-line flags of each parameter: its range, its start
_FLAGS = {
    "sigma_e": ("--sigma-e-range", "--sigma-e"),
    "R_over_h": ("--R-over-h-range", "--R-over-h"),
    "mu": ("--mu-range", "--a"),
}
#: the values each parameter may take
_BOUNDS = {"sigma_e": (-1.0, 1e6), "R_over_h": (1.0, 1e12), "mu": (-1e6, 1e6)}


def _default_sigma_range(params: GSHParameters) -> tuple[float, float]:
    """Three times below the lower closed-form hexagon fold (at least -1) to twice the
    larger upper threshold (at most :data:`DEFAULT_SIGMA_MAX`); -0.5 to 4 when planar."""
    if not params.kappa:
        return -0.5, 4.0
    res = resonant_normal_form(params)
    eq3 = theory.boundaries_eq3(params.kappa, params.c1)
    lo = max(-1.0, 3.0 * min(res["hexagon_onset"], float(eq3["hexagon_onset"])))
    hi = 2.0 * max(res["bistable_labyrinth"], float(eq3["bistable_labyrinth"]))
    return lo, min(hi, DEFAULT_SIGMA_MAX)


def _default_mu_range(params: GSHParameters) -> tuple[float, float]:
    r"""The thresholds of the resonant amplitude equations in :math:`\mu = a_c - a`
    (hexagon fold :math:`-m/15`, upper end :math:`16m/3`, :math:`m = \beta^2/c'`) with the
    margins of :func:`_default_sigma_range`, at least :math:`-a_c/4` to :math:`2a_c`
    (where :math:`\beta = 0`), and wide enough to hold the scene's own mu."""
    beta, cp = theory.resonant_coupling(params)
    m = beta * beta / cp
    a_c = params.a_c
    mu0 = a_c - params.a
    lo = min(-max(0.2 * m, 0.25 * a_c), mu0 - 0.25 * a_c)
    hi = max(32.0 * m / 3.0, 2.0 * a_c, mu0 + a_c)
    return lo, hi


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
    uniform: dict[str, np.ndarray] | None = field(default=None, repr=False)
    maxwell: list[Crossing] = field(default_factory=list)
    bloch: dict[str, dict[str, Any]] = field(default_factory=dict, repr=False)
    maxwell_relaxed: dict[str, Any] | None = None
    converged: dict[str, Any] | None = None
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
    _check_start_scene(name, state.grid, spec, params)
    return state.grid, np.asarray(state.data, dtype=float)


def _read_start(name: str) -> Any:
    """The stored field of a start that is not a pattern, or a one-line ValueError."""
    path = Path(name)
    if not path.is_file():
        raise ValueError(f"--from {name!r}: not a pattern ({', '.join(PATTERNS)}) and no such file")
    what = "a field.h5 of a run on any surface, or a continuation's state"
    try:
        state, _ = read_field(path)
        basis_for_grid(state.grid)
    except (OSError, KeyError, TypeError, ValueError) as err:
        raise ValueError(
            f"--from {name!r}: not a stored field this continuation can start from ({what}): {err}"
        ) from None
    return state


def _check_start_scene(name: str, grid: Any, spec: ContinuationSpec, params: GSHParameters):
    """A surface of varying curvature (a torus, a mesh) takes its curvature terms from
    its geometry: refuse a scene that carries constant ones (a radius) and a
    continuation in R/h, with one line each."""
    if basis_for_grid(grid).calculus is None:
        return
    surface = type(grid).__name__
    if spec.parameter == "R_over_h":
        raise ValueError(
            f"--R-over-h-range: --from {name!r} is on a {surface}, whose curvature is its "
            "geometry's; continue it in Sigma_e (material constants without a radius) or in "
            "mu (raw coefficients)"
        )
    if params.Gamma1 != 0.0 or params.Gamma2 != 0.0:
        raise ValueError(
            f"--from {name!r} is on a {surface}, whose geometry gives the curvature terms: "
            "give the scene without --R-over-h / --kappa / --radius"
        )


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
        result.flat = flat_threshold(first, p_range)
        energies(result)
        bloch_stability(result, monitor, offset)
        converge(result, monitor, offset)
    result.wall_time = time.perf_counter() - t0
    return result


def converge(
    result: ContinuationResult,
    monitor: RunMonitor | None = None,
    progress: float = 0.0,
    *,
    tol: float | None = None,
) -> None:
    """With ``spec.converge = TOL`` (or ``tol``): every threshold at finer resolutions
    until two agree to TOL
    (:func:`~gsh_pypde.workflows.continuation_converge.converge_thresholds`), in place
    (``result.converged``). Only after a finished continuation; a stop request is seen
    between thresholds."""
    spec = result.spec
    tol = spec.converge if tol is None else tol
    if tol is None or result.status != "finished":
        return

    def stop() -> bool:
        return monitor is not None and monitor.check(progress) is not None

    result.converged = converge_thresholds(
        result,
        tol,
        lambda name, ppw: _finer_grid(result, name, ppw),
        max_ppw=spec.converge_max_ppw,
        stop=stop,
    )
    if monitor is not None and monitor.status:
        result.status = monitor.status
        result.message = f"{monitor.reason} (during the refinement of the thresholds)"


def _finer_grid(result: ContinuationResult, name: str, ppw: float) -> Any:
    """The domain of branch ``name`` at ``ppw`` points per wavelength: the cell built as
    a continuation at that ppw builds it, or a stored planar patch with its points
    scaled; None on other surfaces."""
    grid = result.grids[name]
    if not isinstance(grid, pypde.CartesianGrid):
        return None
    if name in PATTERNS:
        with warnings.catch_warnings():  # reported once, by the caller
            warnings.simplefilter("ignore")
            at = result.spec.family(result.params).params(result.p_start)
        return make_cell(at, result.spec.cell, ppw=ppw)
    ratio = ppw / result.spec.ppw
    shape = [fft_size(math.ceil(n * ratio)) for n in grid.shape]
    return pypde.CartesianGrid(grid.axes_bounds, shape, periodic=True)


# ---------------------------------------------------------------------- energies
def energies(result: ContinuationResult) -> None:
    """The uniform state along the branches' parameter values and the Maxwell points
    (:mod:`gsh_pypde.solvers.steady.maxwell`), in place. The flat film's stability at
    a crossing is that of :func:`~gsh_pypde.solvers.steady.flat_threshold` (its largest
    linear rate)."""
    if not result.branches or not any(b.points for b in result.branches.values()):
        return
    first = next(iter(result.problems.values()))
    p_all = np.unique(np.concatenate([b.arrays()["p"] for b in result.branches.values()]))
    result.uniform = uniform_branch(first, p_all)
    flat = result.flat or {}

    def flat_stable(p: float) -> bool:
        if flat.get("p") is None:
            return bool(flat.get("stable_at_lo", False))
        below = p < flat["p"]
        return bool(flat["stable_at_lo"]) == below

    result.maxwell = maxwell_points(result.branches, result.problems, flat_stable=flat_stable)
    if result.spec.relax_wavenumber and set(PATTERNS) <= set(result.branches):
        _logger.info("Maxwell point with the wavenumbers relaxed")
        result.maxwell_relaxed = relaxed_maxwell(result)


def bloch_stability(
    result: ContinuationResult, monitor: RunMonitor | None = None, progress: float = 0.0
) -> None:
    """With ``spec.bloch = N``: the largest Bloch growth rate over an N x N grid of the
    Brillouin zone at every point of every branch, and where the segment of the start
    stable over the whole zone ends (:func:`~gsh_pypde.solvers.steady.bloch_limits`),
    in place (``result.bloch[name] = {"arrays", "limits", "n_q"}``). Only after a
    finished continuation; a stop request (``monitor``) is seen between points and
    ends the analysis with what the continuation computed (the status set)."""
    n_q = result.spec.bloch
    if not n_q or result.status != "finished":
        return

    def stop() -> bool:
        return monitor is not None and monitor.check(progress) is not None

    for name, branch in result.branches.items():
        if not branch.points:
            continue
        problem = result.problems[name]
        _logger.info("Bloch stability of %s on %d x %d wave vectors", name, n_q, n_q)
        modes = result.spec.bloch_modes
        arrays = bloch_branch(problem, branch, n_q, stop, modes=modes)
        if arrays is None:
            result.status = monitor.status or "interrupted"
            result.message = f"{monitor.reason} (during the Bloch analysis of {name})"
            return
        start = next((i for i, q in enumerate(branch.points) if q.p == result.p_start), 0)
        result.bloch[name] = {
            "n_q": n_q,
            "arrays": arrays,
            "limits": bloch_limits(problem, branch, arrays, start, n_q, modes),
            "modes": modes,
        }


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
    converge_tol: float | None = None,
) -> list[dict[str, Any]]:
    """For each R/h: the full-GSH thresholds (minimal hexagon cell, both branches) next
    to Eq. 3, SI Eq. 75 with the full coefficients and with the resonant coupling.

    Each radius runs the default range (fine steps where the closed forms put the
    thresholds); then the hexagon branch is continued on to ``sigma_max``
    (:func:`extend_hexagons`) to find where it loses stability if it has not yet, and
    whether it is stable again further up. With ``converge_tol`` every threshold is
    then computed again at finer resolutions (:func:`converge`): the row's
    ``gsh_<key>_resolution`` holds the value at the finest ppw computed, that ppw, the
    last change and whether it is within the tolerance.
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
        if converge_tol is not None:
            converge(result, monitor, tol=converge_tol)
        th = result.thresholds
        refined = {e["threshold"]: e for e in (result.converged or {}).get("thresholds", [])}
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
            if key in refined:
                e = refined[key]
                row[f"gsh_{key}_resolution"] = {
                    k: e[k] for k in ("value", "ppw", "change", "converged", "values")
                }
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
    energies(result)
    bloch_stability(result)
    converge(result)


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
    params = spec.params()  # a bad scene, range or start fails before the directory is claimed
    spec.resolved_start(params, spec.resolved_range(params))
    for name in spec.start:
        if name not in PATTERNS:
            grid = _read_start(name).grid
            _check_start_scene(name, grid, spec, params)
            if spec.bloch and not isinstance(grid, pypde.CartesianGrid):
                raise ValueError(
                    f"--bloch: --from {name!r} is on a {type(grid).__name__}; the Bloch "
                    "analysis needs a periodic planar cell"
                )
    path = prepare_output_dir(out, create_parents=True) if out is not None else None
    with DirectoryLock(path) if path is not None else contextlib.nullcontext():
        if path is not None:
            claim_continuation_dir(path, spec)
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
