r"""Quasi-static stress sweeps: the hysteresis loops of Fig. 4.

The excess stress :math:`\Sigma_e` is stepped up through a list of values and then down
through another; at each value the state left by the previous one is relaxed until its
energy is steady (or ``t_relax`` has passed). Before each relaxation a small random
``kick`` (standard deviation in units of h) is added: it stands in for the imperfections
of a real film, without which an unstable state that is an exact equilibrium (the flat
film past onset, a perfect hexagon lattice past its stability limit) could sit there
for ever.

Recorded per value: amplitude :math:`U = \max u - \min u` (of the band-limited field:
:func:`~gsh_pypde.grids.field_extrema`), u_min, u_max, energy per area,
morphology (:func:`gsh_pypde.morphology.analyze`), relaxation time and status. The
thresholds where the morphology changes are compared with the leading-order analytic
ones (:func:`gsh_pypde.theory.hysteresis_loops`): going up, flat -> hexagons at 0 and
hexagons -> labyrinths at :math:`4\kappa^2/c_1^2`; going down, labyrinths -> hexagons
at :math:`\kappa^2/c_1^2` and hexagons -> flat at :math:`-\kappa^2/(20c_1^2)`.

Nothing is lost: every finished value is appended to ``sweep.jsonl`` with its state in
``states/``; the same sweep resumed in the same directory continues after the last
finished value (a journal line cut short by a kill is repaired). A signal (SIGINT,
SIGTERM) or ``max_wall`` stops the sweep at the next step; the value that was running
is recorded as not done (it reruns from the previous state on resume) and the sweep
reports status ``"interrupted"``, ``"terminated"`` or ``"time limit"``.

Warnings about a scene (the curvature expansion, the weakly nonlinear range) are logged
once per distinct message and recorded per value in ``warnings``.
"""

from __future__ import annotations

import logging
import math
import os
import time
import traceback
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .. import plotting, theory
from ..constants import C1_DEFAULT
from ..geometries import get_geometry
from ..grids import field_extrema
from ..morphology import analyze
from ..parameters import KAPPA_MIN, CurvatureExpansionWarning, GSHParameters
from ..pde import GSHPDE
from ..tools.io import (
    DirectoryLock,
    Generation,
    Journal,
    claim_output_dir,
    damaged,
    jsonable,
    prepare_output_dir,
    read_field,
    recover_output_dir,
    write_csv_atomic,
    write_field,
    write_figure,
    write_json_atomic,
    writes_to,
)
from ..tools.validation import check_choice, check_int, check_range, is_number
from .monitor import EXIT_CODES, RunMonitor
from .simulate import SolverOptions, evolve, make_grid, random_state

__all__ = [
    "SweepResult",
    "SweepRow",
    "SweepSpec",
    "default_sweep_values",
    "sweep",
    "thresholds",
]

_logger = logging.getLogger(__name__)


#: Default stress values of a sweep whose scene has no curvature (a flat film, or a
#: surface whose curvature varies): across the range where the Eq. 3 lines of R/h from
#: 20 to 320 lie (:func:`~gsh_pypde.workflows.scans.default_spec`).
FLAT_SWEEP_VALUES = (-0.1, 0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


def default_sweep_values(kappa: float, c1: float = C1_DEFAULT) -> tuple[list[float], list[float]]:
    """Stress values that straddle both loops for a curvature: (up, down).

    Up from three times below the subcritical window to 2.5 times the Eq. 3
    hexagon -> labyrinth line (the full GSH keeps hexagons longer than the normal form
    predicts, see :mod:`gsh_pypde.theory`); down the same values in reverse. Steps are
    finer near the lower loop.
    """
    b = theory.boundaries_eq3(kappa, c1)
    lo, s_hb, s_bl = (
        float(b["hexagon_onset"]),
        float(b["hexagon_bistable"]),
        float(b["bistable_labyrinth"]),
    )
    # around the subcritical window (Sigma_e >= -1: no tension beyond the critical one)
    low = list(np.linspace(max(3 * lo, -1.0), -lo, 5))
    mid = list(np.geomspace(0.25 * s_hb, 2.5 * s_bl, 12))
    up = sorted({round(float(x), 6) for x in low + mid})
    return up, up[::-1]


#: Default shortest relaxation per value of a sweep (:attr:`SweepSpec.t_min`).
T_MIN_DEFAULT = 3000.0


@dataclass
class SweepSpec:
    """A quasi-static sweep.

    Args:
        eta, nu, c1: material (see :meth:`GSHParameters.from_dimensionless`).
        R_over_h: sphere radius over thickness (the curvature of the scene); None: a flat
            film on the patch, and what a geometry whose curvature comes from its
            surface (torus, spheroid, meshes) needs.
        sigma_up, sigma_down: stress values of the two branches; None: from
            :func:`default_sweep_values` (without R/h: :data:`FLAT_SWEEP_VALUES`).
        geometry: a name of :data:`~gsh_pypde.geometries.GEOMETRIES` (default
            ``"planar"``: the patch with the curvature-derived coefficients; fast).
        geometry_options: the geometry's options (``size``, ``n`` of the patch, ``lmax``
            of the sphere, ``R1``, ``R2`` of the torus, ...; None values: from the
            physics), checked by the geometry.
        t_relax: largest relaxation time per value.
        t_min: relaxation time before the steady-state stop may end a value (an
            unstable state can look steady while its instability grows from the kick;
            None: 3000, or t_relax if that is shorter).
        down_start: ``"labyrinth"`` (default) starts the down branch from noise relaxed
            at its first value, as the paper's simulations that start in the labyrinth
            phase; ``"continue"`` from the end of the up branch.
        steady_rtol: relative energy change that counts as steady.
        kick: noise added before each relaxation (units of h).
        noise: initial noise of the first value.
        tolerance: solver tolerance. seed: random seed.
    """

    eta: float = 0.328
    nu: float = 0.5
    c1: float = C1_DEFAULT
    R_over_h: float | None = 40.0
    sigma_up: list[float] | None = None
    sigma_down: list[float] | None = None
    geometry: str = "planar"
    geometry_options: dict[str, Any] = field(default_factory=dict)
    t_relax: float = 20000.0
    t_min: float | None = None
    down_start: str = "labyrinth"
    steady_rtol: float = 1e-5
    kick: float = 1e-2
    noise: float = 1e-2
    tolerance: float = 1e-4
    seed: int = 0

    def __post_init__(self) -> None:
        geo = get_geometry(self.geometry)
        geo.check_workflow("sweep")
        if not isinstance(self.geometry_options, dict):
            raise ValueError(
                f"geometry_options must be a dict of the geometry's options, got "
                f"{self.geometry_options!r}"
            )
        self.geometry_options = geo.options(self.geometry_options).given()
        check_choice("down_start", self.down_start, ("labyrinth", "continue"))
        for name in ("t_relax", "tolerance"):
            check_range(name, getattr(self, name), lo=0.0)
        if self.R_over_h is not None:
            check_range("R_over_h", self.R_over_h, lo=1.0, hi=1.0 / KAPPA_MIN, hi_open=False)
            geo.check_scene({"R_over_h": self.R_over_h})
        for name in ("kick", "noise", "steady_rtol"):
            check_range(name, getattr(self, name), lo=0.0, lo_open=False)
        if self.t_min is None:
            self.t_min = min(T_MIN_DEFAULT, float(self.t_relax))
        check_range("t_min", self.t_min, lo=0.0, lo_open=False)
        if self.t_min > self.t_relax:
            raise ValueError(
                f"t_min = {self.t_min!r} must not exceed t_relax = {self.t_relax!r} (the "
                "shortest relaxation cannot be longer than the longest)"
            )
        check_int("seed", self.seed, minimum=0)
        for name in ("eta", "nu", "c1"):
            if not is_number(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)!r} must be a finite number")
        if geo.needs_radius and self.R_over_h is None:
            raise ValueError(f"geometry {geo.name!r} needs R_over_h (its radius)")
        if self.kappa is None:
            up, down = list(FLAT_SWEEP_VALUES), list(FLAT_SWEEP_VALUES[::-1])
        else:
            up, down = default_sweep_values(self.kappa, self.c1)
        self.sigma_up = up if self.sigma_up is None else self.sigma_up
        self.sigma_down = down if self.sigma_down is None else self.sigma_down
        for name in ("sigma_up", "sigma_down"):
            raw = getattr(self, name)
            try:
                vals = [float(v) for v in raw]
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be a list of numbers >= -1, got {raw!r}") from None
            if not vals or not all(math.isfinite(v) and v >= -1 for v in vals):
                raise ValueError(f"{name} must be a non-empty list of values >= -1")
            setattr(self, name, vals)
        self.params(self.sigma_up[0])  # validates eta, nu, c1 with clear messages

    def params(self, sigma_e: float) -> GSHParameters:
        """The scene at one stress value (warnings propagate to the caller)."""
        return GSHParameters.from_dimensionless(
            eta=self.eta, nu=self.nu, kappa=self.kappa, sigma_e=sigma_e, c1=self.c1
        )

    @property
    def kappa(self) -> float | None:
        """h / R of the scene (None: no curvature in the scene)."""
        return None if self.R_over_h is None else 1.0 / self.R_over_h

    def plan(self) -> list[tuple[str, float]]:
        """The (direction, Sigma_e) of every value, in order."""
        return [("up", s) for s in self.sigma_up] + [("down", s) for s in self.sigma_down]


@dataclass
class SweepRow:
    """One relaxed value of a sweep (a line of ``sweep.jsonl``)."""

    index: int
    direction: str
    sigma_e: float
    amplitude: float
    u_min: float
    u_max: float
    energy_density: float
    morphology: str
    hexagonal_share: float
    n_dimples: int
    t_relaxed: float
    status: str
    message: str
    steps: int | None
    wall_time_s: float
    state: str
    warnings: list[str] = field(default_factory=list)
    #: per-region morphology where the surface has regions (torus: inner / outer)
    regions: str = ""

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SweepRow:
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})

    def to_dict(self) -> dict[str, Any]:
        return jsonable(asdict(self))

    def __getitem__(self, key: str) -> Any:  # rows read like the journal's dicts
        return getattr(self, key)


@dataclass
class SweepResult:
    """What :func:`sweep` returns: the rows, the thresholds and how the sweep ended."""

    rows: list[SweepRow]
    thresholds: dict[str, Any]
    status: str = "finished"
    out: Path | None = None

    @property
    def exit_code(self) -> int:
        if self.status == "failed":
            return 1
        if self.status == "finished" and any(r.status == "diverged" for r in self.rows):
            return EXIT_CODES["diverged"]
        return EXIT_CODES.get(self.status, 0)


def _check_spec(spec: SweepSpec, out: Path) -> None:
    claim_output_dir(out, "spec.json", "sweep", asdict(spec))


def _relax(spec: SweepSpec, eq: GSHPDE, state: Any, options: SolverOptions, monitor):
    """Relax one value: at least t_min, then up to t_relax or until steady."""
    evo = evolve(eq, state, (0.0, spec.t_min), options, monitor=monitor)
    if evo.status == "finished" and spec.t_min < spec.t_relax:
        evo = evolve(
            eq,
            evo.state,
            (evo.t, spec.t_relax),
            options,
            steady_rtol=spec.steady_rtol,
            monitor=monitor,
            exact_times=False,  # the steady-state checks need not shorten steps
        )
    return evo


def _failed_row(i, direction, sigma, err: BaseException, warns, wall0) -> SweepRow:
    """The row of a value whose relaxation raised: status 'failed', the traceback in
    ``message`` (and in the log); the sweep stops there and a rerun retries it."""
    trace = "".join(traceback.format_exception(type(err), err, err.__traceback__)).strip()
    _logger.error("%s Sigma_e = %g failed:\n%s", direction, sigma, trace)
    nan = math.nan
    return SweepRow(
        index=i,
        direction=direction,
        sigma_e=sigma,
        amplitude=nan,
        u_min=nan,
        u_max=nan,
        energy_density=nan,
        morphology="failed",
        hexagonal_share=nan,
        n_dimples=0,
        t_relaxed=nan,
        status="failed",
        message=trace,
        steps=None,
        wall_time_s=time.perf_counter() - wall0,
        state="",
        warnings=warns,
    )


def _row(i: int, direction: str, sigma: float, params, eq, evo, warns, wall0) -> SweepRow:
    # flat: below 5 % of the normal-form amplitude scale u* (a decaying remnant of the
    # kick is not a pattern)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # resolution warnings of analyze: in the log
        res = analyze(
            evo.state,
            wavelength=params.wavelength,
            flat_threshold=0.05 * params.normal_form.u_star,
        )
    u_min, u_max = field_extrema(evo.state)  # of the band-limited field, not the samples
    dealias = evo.solver.get("dealias")
    energy = eq.energy(evo.state, method="spectral", dealias=dealias)
    return SweepRow(
        index=i,
        direction=direction,
        sigma_e=sigma,
        amplitude=u_max - u_min,
        u_min=u_min,
        u_max=u_max,
        energy_density=energy / float(evo.state.grid.volume),
        morphology=res.label,
        hexagonal_share=getattr(res, "hexagonal_share", math.nan),  # regional: per region
        n_dimples=getattr(res, "n_dimples", 0),
        t_relaxed=evo.t,
        status=evo.status,
        message=evo.message,
        steps=evo.solver.get("steps"),
        wall_time_s=time.perf_counter() - wall0,
        state=f"{i:03d}_{direction}.h5",
        warnings=warns,
        regions=getattr(res, "description", "") or "",
    )


def _scene(spec: SweepSpec, sigma: float, seen: set[str]) -> tuple[GSHParameters, list[str]]:
    """Parameters at one value; new warnings and regime notes are logged once."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        params = spec.params(sigma)
    # the curvature-expansion warning is the regime's validity note: reported once, there
    kept = [str(w.message) for w in caught if not issubclass(w.category, CurvatureExpansionWarning)]
    warns = list(dict.fromkeys(kept + list(params.regime)))
    for w in warns:
        if w not in seen:
            seen.add(w)
            _logger.warning("Sigma_e = %g: %s", sigma, w)
    return params, warns


def sweep(
    spec: SweepSpec | None = None,
    out: str | os.PathLike | None = None,
    *,
    progress: bool = True,
    max_wall: float | None = None,
    monitor: RunMonitor | None = None,
    create_parents: bool = True,
) -> SweepResult:
    """Run (or resume) a sweep; see the module docstring.

    With ``out`` the journal, states, ``sweep.csv`` and ``bifurcation.png`` are written
    there and an interrupted sweep resumes. ``progress`` logs one line per value.
    Raises ValueError for a bad spec or an unusable ``out`` (also one that another
    command is writing), :class:`~gsh_pypde.tools.io.CannotWriteError` when the files
    cannot be written (the values done so far are kept).
    """
    spec = SweepSpec() if spec is None else spec
    if not isinstance(spec, SweepSpec):
        raise ValueError(f"spec must be a SweepSpec, got {type(spec).__name__} {spec!r}")
    if monitor is not None and not isinstance(monitor, RunMonitor):
        raise ValueError(f"monitor must be a RunMonitor, got {type(monitor).__name__}")
    # the grid first: a grid refused (too fine, too large) leaves no directory behind
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # reported per value below
        built = make_grid(spec.params(spec.sigma_up[0]), spec.geometry, **spec.geometry_options)
    if out is None:
        return _sweep(spec, None, progress, max_wall, monitor, built)
    out_dir = prepare_output_dir(out, create_parents=create_parents)
    with DirectoryLock(out_dir), writes_to(out_dir, "the sweep"):
        return _sweep(spec, out_dir, progress, max_wall, monitor, built)


def _done_rows(journal: Journal, plan: list[tuple[str, float]]) -> list[SweepRow]:
    """The values a journal holds; ValueError naming it when its rows are not the first
    values of the ``plan``, in order. A value that failed stopped the sweep: it is not
    done, and the rerun retries it."""
    try:
        done = [SweepRow.from_dict(r) for r in journal.rows() if r.get("status") != "failed"]
    except TypeError:
        raise damaged(journal.path, "a row lacks fields of a sweep value") from None
    expected = [(i, *step) for i, step in enumerate(plan)][: len(done)]
    if len(done) > len(plan) or [(r.index, r.direction, r.sigma_e) for r in done] != expected:
        raise damaged(journal.path, "its rows are not the first values of this sweep, in order")
    return done


def _sweep(spec: SweepSpec, out_dir: Path | None, progress, max_wall, monitor, built):
    """:func:`sweep` holding its output directory (if any), on the grid ``built``."""
    grid, model, resolution = built
    journal = None
    done: list[SweepRow] = []
    if out_dir is not None:
        _check_spec(spec, out_dir)
        recover_output_dir(out_dir)  # after the claim: only in a directory of this sweep
        (out_dir / "states").mkdir(exist_ok=True)
        journal = Journal(out_dir / "sweep.jsonl")
        done = _done_rows(journal, spec.plan())
    where = "a flat film" if spec.R_over_h is None else f"R/h = {spec.R_over_h:g}"
    _logger.info("sweep of %s: %s", where, model["description"])
    _logger.info("resolution: %s", resolution["reason"])
    monitor = monitor or RunMonitor(0.0, 1.0, max_wall=max_wall, cost_warning=False)
    with monitor:  # the files too: a signal while they are written waits for them
        rows, status = _run_plan(spec, grid, done, out_dir, journal, monitor, progress)
        ok = [r for r in rows if r.status != "failed"]
        result = SweepResult(rows, thresholds(ok, spec.kappa, spec.c1), status, out_dir)
        if out_dir is not None:
            _write_outputs(result, spec, out_dir)
    return result


def _run_plan(spec, grid, done, out_dir, journal, monitor, progress):
    plan = spec.plan()
    rng = np.random.default_rng(spec.seed + 1)
    if done:
        state, _ = read_field(out_dir / "states" / done[-1].state)
        _logger.info("resuming after %d finished values", len(done))
        # replay the kicks already drawn, so that a resumed sweep equals a straight one
        for _ in done:
            rng.normal(size=grid.shape)
    else:
        state = random_state(grid, spec.noise, spec.seed)
    rows, seen = list(done), set()
    options = SolverOptions(tolerance=spec.tolerance)
    for i in range(len(done), len(plan)):
        direction, sigma = plan[i]
        params, warns = _scene(spec, sigma, seen)
        eq = GSHPDE(params)
        kick = rng.normal(size=grid.shape)
        if direction == "down" and spec.down_start == "labyrinth" and plan[i - 1][0] == "up":
            state = random_state(grid, max(spec.noise, 0.1), spec.seed + 2)
        state = state.copy()
        state.data += spec.kick * kick
        wall0 = time.perf_counter()
        try:
            evo = _relax(spec, eq, state, options, monitor)
            row = _row(i, direction, sigma, params, eq, evo, warns, wall0)
        except Exception as err:  # noqa: BLE001  (recorded with its traceback, then stop)
            row = _failed_row(i, direction, sigma, err, warns, wall0)
            rows.append(row)
            if journal is not None:
                journal.append(row.to_dict())
            return rows, "failed"
        if evo.status in ("interrupted", "terminated", "time limit"):
            _logger.error(
                "sweep stopped during %s Sigma_e = %g (%s): that value is not done; run "
                "the same command again to resume",
                direction,
                sigma,
                monitor.reason,
            )
            return rows, evo.status
        state = evo.state
        rows.append(row)
        if out_dir is not None:
            write_field(state, out_dir / "states" / row.state, evo.t)
            journal.append(row.to_dict())
        if progress:
            _logger.info(
                "[%d/%d] %s Sigma_e = %.4g: %s, U = %.3g h",
                i + 1,
                len(plan),
                direction,
                sigma,
                row.morphology,
                row.amplitude,
            )
        if evo.status == "diverged":
            _logger.error("diverged at Sigma_e = %g: %s", sigma, evo.message)
            break
    return rows, "finished"


_CSV_COLUMNS = [f.name for f in fields(SweepRow) if f.name not in ("message", "warnings")] + [
    "message"
]


def _write_outputs(result: SweepResult, spec: SweepSpec, out: Path) -> None:
    """The sweep's CSV, thresholds, summary and figure as one generation."""
    summary = {
        "status": result.status,
        "values_done": len(result.rows),
        "values_planned": len(spec.plan()),
        "warnings": sorted({w for r in result.rows for w in r.warnings}),
        "thresholds": result.thresholds,
    }
    with Generation(out) as gen:
        rows = [r.to_dict() for r in result.rows]
        write_csv_atomic(gen.path("sweep.csv"), rows, _CSV_COLUMNS)
        write_json_atomic(gen.path("thresholds.json"), result.thresholds)
        write_json_atomic(gen.path("summary.json"), summary)
        if result.rows:
            ok = [r for r in result.rows if r.status != "failed"]
            fig = plotting.plot_sweep(ok, spec.kappa, spec.c1)
            write_figure(fig, gen.path("bifurcation.png"))
        gen.commit({"status": result.status, "values_done": len(result.rows)})


_THRESHOLD_KEYS = (
    "up_flat_to_hexagonal",
    "up_hexagonal_to_labyrinth",
    "down_labyrinth_to_hexagonal",
    "down_hexagonal_to_flat",
)


def thresholds(rows: Sequence[dict[str, Any]], kappa: float | None, c1: float) -> dict[str, Any]:
    """Where the morphology changed on each branch, against the analytic thresholds.

    Each measured transition is the interval ``[before, after]`` of the two stress
    values between which the label changed ('hybrid' counts as the start of a change).
    """
    if kappa:
        loops = theory.hysteresis_loops(kappa, c1)
        analytic = {
            "up_flat_to_hexagonal": loops["onset"]["up"],
            "up_hexagonal_to_labyrinth": loops["bistable"]["up"],
            "down_labyrinth_to_hexagonal": loops["bistable"]["down"],
            "down_hexagonal_to_flat": loops["onset"]["down"],
        }
    else:  # no single curvature (flat film, torus, meshes): the closed forms say nothing
        analytic = dict.fromkeys(_THRESHOLD_KEYS)
    out: dict[str, Any] = {}
    for direction in ("up", "down"):
        branch = [r for r in rows if r["direction"] == direction]
        for prev, cur in zip(branch, branch[1:], strict=False):
            a, b = prev["morphology"], cur["morphology"]
            if a == b:
                continue
            if direction == "up" and a == "flat" and b != "flat":
                key = "up_flat_to_hexagonal"
            elif (
                direction == "up"
                and a in ("hexagonal", "hybrid")
                and b
                in (
                    "labyrinth",
                    "hybrid",
                )
            ):
                key = "up_hexagonal_to_labyrinth"
            elif (
                direction == "down"
                and a in ("labyrinth", "hybrid")
                and b
                in (
                    "hexagonal",
                    "hybrid",
                )
            ):
                key = "down_labyrinth_to_hexagonal"
            elif direction == "down" and a != "flat" and b == "flat":
                key = "down_hexagonal_to_flat"
            else:
                continue
            if key not in out:
                out[key] = {
                    "between": [prev["sigma_e"], cur["sigma_e"]],
                    "labels": [a, b],
                    "analytic": analytic[key],
                }
    for key, value in analytic.items():
        out.setdefault(key, {"between": None, "labels": None, "analytic": value})
    return out
