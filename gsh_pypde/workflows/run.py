"""One simulation of a scene on any geometry, from a configuration to files on disk.

:func:`run_scene` builds the parameters, the grid and the solver for a
:class:`RunConfig` on any geometry of the registry :mod:`gsh_pypde.geometries` (planar
patch, sphere, py-pde's SphericalSymGrid, torus, spheroid, triangle meshes), runs it
(energy and amplitude tracking, a steady-state stop, checkpoints, the
:class:`~gsh_pypde.workflows.monitor.RunMonitor`) and writes into ``out``:

``summary.json``
    status, energy, amplitude, u_min, u_max, the time reached, steps, wall time, the
    parameters and their regime, the morphology, and which model, resolution and
    tolerance were chosen and why;
``field.h5``
    the final (or last good) field (``pde.ScalarField.from_file`` reads it back);
``timeseries.csv``
    t, energy, amplitude, u_min, u_max, rms;
``field.png``
    a picture of the final field;
``field.vtu``
    on a mesh, when meshio is installed: the mesh with u and the mean and Gaussian
    curvature H, K as vertex data, for ParaView;
``field.pvd`` and ``series/``
    on a mesh, when meshio is installed: a ParaView time series of VTU files;
``series.h5``
    the field at 26 times over the run (every other checkpoint time), appended as the
    run goes: h5py opens it with ``swmr=True`` while the run writes it, and after a
    kill (:class:`~gsh_pypde.tools.io.FieldSeries`; read it with
    :func:`~gsh_pypde.tools.io.read_series_frame`);
``checkpoint.h5`` and ``config.json``
    the last stored state (with the step controller's state and the run's totals of
    steps, wall time and legs), written every ``t_end / 50`` of simulated time and every
    ``checkpoint_every`` seconds of wall time; running the same configuration into the
    same directory resumes from it (a longer ``t_end`` extends a finished run); a
    directory holding a run with other settings is refused;
``manifest.json``
    the generation the files belong to: a checkpoint writes ``checkpoint.h5`` and
    ``timeseries.csv`` (and removes the outputs of an earlier leg), the end of a run all
    of the files above, each time as one
    :class:`~gsh_pypde.tools.io.Generation`, so that a kill at any instant leaves the
    previous generation or the new one.

One command at a time writes a directory (:class:`~gsh_pypde.tools.io.DirectoryLock`);
a second one is refused at once.

The run contract, the same for every geometry and for sweeps and scans:

* finished or steady: status ``"finished"`` / ``"steady"``;
* a blow-up: status ``"diverged"``, the last good state in ``field.h5`` and the message
  in the summary saying what to change;
* SIGINT / SIGTERM: the run stops at the next step, writes its current state as the
  checkpoint and the summary with status ``"interrupted"`` / ``"terminated"`` and the
  time reached; running it again resumes it and reaches the result of an uninterrupted
  run (the step controller's state is restored);
* ``max_wall`` seconds passed: status ``"time limit"``, resumable in the same way.

:data:`~gsh_pypde.workflows.monitor.EXIT_CODES` maps the status to the exit status of
the command line.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import time
import tomllib
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pde.trackers import CallbackTracker
from pde.trackers.base import TrackerBase

from .. import plotting
from ..geometries import Geometry, GeometryOptions, all_options, get_geometry, make_grid
from ..grids import MeshGrid, field_extrema, mesh_io
from ..morphology import analyze
from ..parameters import (
    SCENE_KEYS,
    CurvatureExpansionWarning,
    GSHParameters,
    params_from_scene,
)
from ..pde import GSHPDE, equivalent_sphere
from ..solvers.spectral import SPARSE_DEFAULT_SCHEME
from ..tools.io import (
    DirectoryLock,
    FieldSeries,
    Generation,
    claim_output_dir,
    damaged,
    jsonable,
    prepare_output_dir,
    read_csv_rows,
    read_field,
    read_field_attrs,
    read_json_record,
    recover_output_dir,
    settings_digest,
    write_csv_atomic,
    write_field,
    write_figure,
    write_json_atomic,
    writes_to,
)
from ..tools.validation import (
    check_choice,
    check_int,
    check_nonnegative,
    check_positive,
    check_range,
)
from ..trackers import COLUMNS, AnchoredInterrupts, EnergyTracker, on_schedule
from .monitor import EXIT_CODES, RunMonitor
from .simulate import Evolution, SolverOptions, evolve, make_solver, preset, random_state

__all__ = [
    "RunConfig",
    "RunResult",
    "default_out",
    "load_scene_file",
    "read_field",
    "run_scene",
]

_logger = logging.getLogger(__name__)

#: Most fixed steps a run may ask for (beyond, a typo in dt would hang the run).
MAX_FIXED_STEPS = 1e8

#: Largest initial noise a run accepts, in units of h (wrinkles are a few h high; the
#: bound keeps squares and integrals of the initial field finite).
MAX_NOISE = 1e3

#: Settings of a run besides the scene and the geometry, with their defaults.
_RUN_DEFAULTS: dict[str, Any] = {
    "local_b": False,
    "t_end": None,
    "tolerance": None,
    "dt": None,
    "seed": 0,
    "noise": None,
    "scheme": None,
    "dealias": None,
    "steady_rtol": 1e-5,
    "accuracy": None,
    "max_wall": None,
    "threads": 1,
    "force": False,
    "checkpoint_every": None,
}

#: settings a resumed run need not share
_NOT_IDENTITY = ("t_end", "max_wall", "threads", "force", "checkpoint_every")

_CONFIG_FILE = "config.json"
_CHECKPOINT_FILE = "checkpoint.h5"
_SERIES_FILE = "timeseries.csv"
_SUMMARY_FILE = "summary.json"
_FIELD_SERIES_FILE = "series.h5"
#: frames of the field series: every t_end / FIELD_SERIES_FRAMES (and the start)
FIELD_SERIES_FRAMES = 25
#: outputs of a finished (or stopped) leg that a newer checkpoint makes stale
_LEG_OUTPUTS = (_SUMMARY_FILE, "field.h5", "field.png", "field.vtu")
#: the run's totals over its legs, kept in the checkpoint's attributes
_TOTALS = ("steps", "wall_time_s", "legs")
#: Default wall-clock interval of checkpoints (:attr:`RunConfig.checkpoint_every`), s.
CHECKPOINT_EVERY = 180.0
_FILES = {
    "summary": _SUMMARY_FILE,
    "field": "field.h5",
    "timeseries": _SERIES_FILE,
    "figure": "field.png",
    "checkpoint": _CHECKPOINT_FILE,
    "series": _FIELD_SERIES_FILE,
}


@dataclass(init=False)
class RunConfig:
    """Everything that defines a run.

    ``RunConfig(geometry="sphere", lmax=63, eta=0.328, R_over_h=40, sigma_e=1)``: the
    geometry's options (:mod:`gsh_pypde.geometries`, e.g. ``size`` and ``n`` of the patch,
    ``lmax`` of the sphere, ``R1``/``R2`` of the torus, ``axes`` of the spheroid and the
    ellipsoid, ``mesh`` and ``scale`` of a mesh file) and the scene keys
    (:data:`~gsh_pypde.parameters.SCENE_KEYS`) may be given as keywords; they are stored
    in :attr:`geometry_options` (checked by the geometry: an option of another geometry
    is a ValueError naming the geometries that have it) and :attr:`scene`.

    Args:
        scene: scene dict for :func:`~gsh_pypde.parameters.params_from_scene` (empty:
            the built-in default scene of the geometry).
        geometry: a name of :data:`~gsh_pypde.geometries.GEOMETRIES`.
        geometry_options: the geometry's options (its ``Options`` dataclass or a dict).
        local_b: b from SI Eq. 33c at every point (the surface's curvature) instead of
            the scene's constant b (geometries whose curvature comes from the surface;
            default False, b = 0 for raw coefficients as in SI Fig. S2).
        t_end: simulated time to reach (default: the geometry's).
        tolerance: local error tolerance of adaptive steps.
        dt: fixed time step instead of adaptive steps (not with ``tolerance``).
        seed: seed of the random initial state.
        noise: standard deviation of the random initial state (units of h; default: the
            geometry's).
        scheme: time stepper (``"etdrk2"`` or ``"etdrk4"``; ``"imex-ars222"`` on meshes,
            the only one there).
        dealias: dealiasing (``"none"``, ``"3/2"``, ``"2"``; default: the grid's best;
            the torus, the spheroid, the ball and meshes have ``"none"`` only).
        steady_rtol: stop once the energy changed by less than this (relative) over the
            steady-state window; 0 disables the stop.
        accuracy: preset (``"draft"``, ``"standard"``, ``"high"``) for the resolution,
            tolerance and scheme not given explicitly (None: ``"standard"``).
        max_wall: wall-time limit in seconds (status "time limit", resumable); not part
            of the settings a resumed run must share.
        threads: threads of the transforms (FFTs, spherical harmonic transforms), >= 1
            (default 1); not part of the settings a resumed run must share.
        force: run a grid more than 4 times finer than the standard resolution (refused
            otherwise: :func:`gsh_pypde.geometries.check_footprint`); not part of the
            settings a resumed run must share.
        checkpoint_every: wall-clock seconds between checkpoints, besides the one every
            t_end / 50 of simulated time (default :data:`CHECKPOINT_EVERY`); not part of
            the settings a resumed run must share.
    """

    scene: dict[str, Any]
    geometry: str
    geometry_options: GeometryOptions
    local_b: bool
    t_end: float | None
    tolerance: float | None
    dt: float | None
    seed: int
    noise: float | None
    scheme: str | None
    dealias: str | None
    steady_rtol: float
    accuracy: str | None
    max_wall: float | None
    threads: int
    force: bool
    checkpoint_every: float | None

    def __init__(
        self,
        scene: dict[str, Any] | None = None,
        geometry: str = "planar",
        geometry_options: GeometryOptions | dict[str, Any] | None = None,
        **settings: Any,
    ) -> None:
        if scene is None:
            scene = {}
        if not isinstance(scene, dict):
            raise ValueError(f"scene must be a table of scene keys, got {scene!r}")
        self.geometry = get_geometry(geometry).name
        geo = get_geometry(geometry)
        direct = {k: settings.pop(k) for k in list(settings) if k in SCENE_KEYS}
        direct = {k: v for k, v in direct.items() if v is not None}
        both = sorted(set(direct) & set(scene))
        if both:
            raise ValueError(f"scene key(s) {', '.join(both)} given twice (scene= and directly)")
        self.scene = {**scene, **direct}
        options = {k: settings.pop(k) for k in list(settings) if k in all_options()}
        unknown = sorted(set(settings) - set(_RUN_DEFAULTS))
        if unknown:
            raise ValueError(
                f"unknown run setting(s) {', '.join(unknown)} (allowed: "
                f"{', '.join(sorted({*_RUN_DEFAULTS, *all_options()}))} and the scene keys)"
            )
        self.geometry_options = _merge_options(geo, geometry_options, options)
        for key, default in _RUN_DEFAULTS.items():
            setattr(self, key, settings.get(key, default))
        self._check()

    def _check(self) -> None:
        geo = get_geometry(self.geometry)
        for name, allowed in (
            ("accuracy", ("draft", "standard", "high")),
            ("scheme", ("etdrk2", "etdrk4", SPARSE_DEFAULT_SCHEME)),
            ("dealias", ("none", "3/2", "2")),
        ):
            if getattr(self, name) is not None:
                check_choice(name, getattr(self, name), allowed)
        for name in ("local_b", "force"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        check_int("threads", self.threads, minimum=1)
        self._check_numbers()
        geo.check_scene(self.scene)
        geo.check_run(scheme=self.scheme, dealias=self.dealias, local_b=self.local_b)

    def _check_numbers(self) -> None:
        for name in ("t_end", "dt", "max_wall", "checkpoint_every"):
            if getattr(self, name) is not None:
                check_positive(name, getattr(self, name))
        if self.tolerance is not None and self.dt is not None:
            raise ValueError(
                f"tolerance = {self.tolerance!r} and dt = {self.dt!r} exclude each other "
                "(tolerance: adaptive steps; dt: fixed steps); give one"
            )
        if self.tolerance is not None:
            check_positive("tolerance", self.tolerance)
            if not 1e-12 <= self.tolerance < 1:
                raise ValueError(
                    f"tolerance = {self.tolerance!r} is out of range (allowed: 1e-12 <= "
                    "tolerance < 1; below 1e-12 the error control chases round-off)"
                )
        if self.dt is not None and self.end_time / self.dt > MAX_FIXED_STEPS:
            raise ValueError(
                f"dt = {self.dt!r} needs {self.end_time / self.dt:.3g} steps to reach t_end = "
                f"{self.end_time!r} (allowed: t_end / dt <= {MAX_FIXED_STEPS:.0e}; use a "
                "larger dt or adaptive steps)"
            )
        check_int("seed", self.seed, minimum=0)
        if self.noise is not None:
            check_range("noise", self.noise, lo=0.0, lo_open=False, hi=MAX_NOISE, hi_open=False)
        check_nonnegative("steady_rtol", self.steady_rtol)

    @property
    def geometry_entry(self) -> Geometry:
        """The registry's entry of :attr:`geometry`."""
        return get_geometry(self.geometry)

    @property
    def end_time(self) -> float:
        """The simulated time to reach (``t_end`` or the geometry's default)."""
        return float(self.t_end if self.t_end is not None else self.geometry_entry.t_end)

    @property
    def initial_noise(self) -> float:
        """The standard deviation of the initial noise (``noise`` or the default)."""
        return self.geometry_entry.noise if self.noise is None else self.noise

    def effective_scene(self) -> dict[str, Any]:
        """The scene the run simulates (:meth:`Geometry.effective_scene`: the geometry's
        default scene when none is given, raw coefficients completed on the torus)."""
        return self.geometry_entry.effective_scene(self.scene)

    def settings(self) -> dict[str, Any]:
        """Effective numerical settings: explicit fields, else the preset (standard)."""
        s = preset(self.accuracy or "standard")
        schemes = self.geometry_entry.schemes
        if s["scheme"] not in schemes:
            s["scheme"] = schemes[0]
        for key in ("tolerance", "scheme"):
            if getattr(self, key) is not None:
                s[key] = getattr(self, key)
        s["dealias"] = self.dealias or "auto"
        s["accuracy"] = self.accuracy or "standard"
        return s

    def identity(self) -> dict[str, Any]:
        """The settings a resumed run must share (all but t_end, max_wall, threads);
        the geometry's options and local_b only where given."""
        d = {"scene": dict(self.scene), "geometry": self.geometry}
        d.update(self.geometry_options.given())
        for key in _RUN_DEFAULTS:
            if key in _NOT_IDENTITY or (key == "local_b" and not self.local_b):
                continue
            d[key] = getattr(self, key)
        return jsonable(d)


def _merge_options(
    geo: Geometry, given: GeometryOptions | dict[str, Any] | None, direct: dict[str, Any]
) -> GeometryOptions:
    """The geometry's options from ``geometry_options=`` and options given as keywords."""
    if isinstance(given, GeometryOptions):
        opts = geo.options(given)
        if not direct:
            return opts
        given = opts.to_dict()
    given = {k: v for k, v in (given or {}).items() if v is not None}
    direct = {k: v for k, v in direct.items() if v is not None}
    both = sorted(set(given) & set(direct))
    if both:
        raise ValueError(
            f"option(s) {', '.join(both)} given twice (geometry_options= and directly)"
        )
    return geo.options({**given, **direct})


@dataclass
class RunResult:
    """What :func:`run_scene` returns.

    Attributes:
        status: 'finished', 'steady', 'diverged', 'interrupted', 'terminated' or
            'time limit'.
        t: the time reached.
        state: the final (or last good) field.
        summary: the content of ``summary.json``.
        out: the output directory (None for an in-memory run).
    """

    status: str
    t: float
    state: Any
    summary: dict[str, Any]
    out: Path | None

    @property
    def exit_code(self) -> int:
        """Exit status of the command line for this run's status."""
        return EXIT_CODES[self.status]

    def __repr__(self) -> str:
        return f"RunResult(status={self.status!r}, t={self.t:g}, out={self.out!r})"


def default_out(config: RunConfig, root: str | os.PathLike = "runs") -> Path:
    """``runs/<geometry>-<hash of the settings>``: one directory per distinct run."""
    return Path(root) / f"{config.geometry}-{settings_digest(config.identity())}"


def load_scene_file(path: str | os.PathLike) -> dict[str, Any]:
    """Read a TOML scene file: a ``[scene]`` table plus run settings at the top level.

    Example::

        geometry = "sphere"
        t_end = 3000
        [scene]
        eta = 0.328
        R_over_h = 40
        sigma_e = 1.0
    """
    p = Path(path)
    if not p.is_file():
        what = "is a directory, not a file" if p.is_dir() else "does not exist"
        raise ValueError(f"scene file {str(p)!r} {what}")
    try:
        with p.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"scene file {str(p)!r} is not valid TOML: {err}") from None
    except UnicodeDecodeError:
        raise ValueError(f"scene file {str(p)!r} is not a text file (TOML is UTF-8 text)") from None
    allowed = {"scene", "geometry", *_RUN_DEFAULTS, *all_options()}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ValueError(
            f"scene file {str(p)!r}: unknown key(s) {', '.join(unknown)} "
            f"(allowed: {', '.join(sorted(allowed))}; scene keys go into [scene])"
        )
    if "scene" in data and not isinstance(data["scene"], dict):
        raise ValueError(f"scene file {str(p)!r}: 'scene' must be a table")
    return data


# ---------------------------------------------------------------------- pieces
class _CheckpointTracker(TrackerBase):
    """Stores the state, the step controller, the run's totals and the series so far,
    as one generation, at its interrupts and (:meth:`on_step`, called after every step
    by the spectral solver) once ``every`` wall-clock seconds have passed."""

    name = "gsh_checkpoint"

    def __init__(self, out: Path, series: Any, attrs: Any, interrupts: Any, every: float):
        super().__init__(interrupts=interrupts)
        self.out, self.series, self.attrs, self.every = out, series, attrs, every
        self._last = time.monotonic()

    def handle(self, field: Any, t: float) -> None:
        if on_schedule(self, t):
            self.write(field, t)

    def on_step(self, t: float, state: Any) -> None:
        if time.monotonic() - self._last >= self.every:
            self.write(state(), t)

    def write(self, field: Any, t: float) -> None:
        # the outputs of an earlier leg (its summary, field, figure) are stale now
        with Generation(self.out, remove=_LEG_OUTPUTS) as gen:
            write_field(field, gen.path(_CHECKPOINT_FILE), t, self.attrs())
            write_csv_atomic(gen.path(_SERIES_FILE), self.series(), COLUMNS)
            gen.commit({"t": t, "status": "running"})
        self._last = time.monotonic()


class _FieldSeriesTracker(TrackerBase):
    """Appends the field to ``series.h5`` (:class:`~gsh_pypde.tools.io.FieldSeries`) at
    its interrupts; a resumed run keeps the frames up to its start. The file is opened
    at the first frame and closed by :meth:`close`."""

    name = "gsh_field_series"

    def __init__(self, out: Path, t_start: float, t_end: float, resumed: bool):
        super().__init__(interrupts=AnchoredInterrupts(t_end / FIELD_SERIES_FRAMES))
        self.path = out / _FIELD_SERIES_FILE
        self.keep_until = t_start if resumed else None
        self.series: FieldSeries | None = None

    def handle(self, field: Any, t: float) -> None:
        if not on_schedule(self, t):
            return
        if self.series is None:
            self.series = FieldSeries(self.path, field, keep_until=self.keep_until)
        self.series.append(field, t)

    def close(self) -> None:
        if self.series is not None:
            self.series.close()

    def __enter__(self) -> _FieldSeriesTracker:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _build(config: RunConfig) -> tuple[GSHParameters, Any, dict, dict, list[str], list[str]]:
    """Parameters, grid, model and resolution; every warning logged once and returned."""
    num = config.settings()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        params = params_from_scene(config.effective_scene())
        grid, model, resolution = make_grid(
            params,
            config.geometry,
            ppw=num["ppw"],
            lmax_per_kR=num["lmax_per_kR"],
            vpw=num["vpw"],
            force=config.force,
            **config.geometry_options.given(),
        )
        if config.geometry_entry.curvature == "surface" and params.eta is not None:
            equivalent_sphere(grid, params)  # a surface too small for h: refused here
    # the curvature-expansion warning is the regime's validity note: reported once, there
    warns = list(
        dict.fromkeys(
            str(w.message) for w in caught if not issubclass(w.category, CurvatureExpansionWarning)
        )
    )
    for w in warns:
        _logger.warning("warning: %s", w)
    notes = [*params.regime, *config.geometry_entry.validity_notes(params, grid)]
    for note in notes:
        _logger.warning("outside the closed forms' range: %s", note)
    _logger.info("model: %s", model["description"])
    _logger.info("resolution: %s", resolution["reason"])
    return params, grid, model, resolution, warns, notes


def _resume(config: RunConfig, out: Path | None, grid: Any):
    """``(state, t_start, previous rows, controller state, totals)`` from a checkpoint,
    if any (totals: steps, wall time and legs of the run so far)."""
    if out is None:
        return None, 0.0, [], None, {}
    state, t_start, rows, ctrl, totals = None, 0.0, [], None, {}
    extra = {"t_end": config.end_time}  # a later t_end continues the same run
    if claim_output_dir(out, _CONFIG_FILE, "run", config.identity(), extra) is not None:
        recover_output_dir(out)  # only in a directory of this run: nobody else's files
        ck = out / _CHECKPOINT_FILE
        if ck.is_file():
            state, t_start = read_field(ck)
            ctrl = read_field_attrs(ck)
            totals = {k: ctrl.pop(k) for k in _TOTALS if k in ctrl}
            ctrl = ctrl or None
            # the row at t_start itself is kept: the resumed series goes on after it
            rows = [r for r in _read_series(out / _SERIES_FILE) if r["t"] <= t_start]
            _logger.info("resuming from t = %g (%s)", t_start, ck)
            if state.grid != grid:
                raise damaged(ck, "its grid is not the grid of these settings")
    return state, t_start, rows, ctrl, totals


def _read_series(path: Path) -> list[dict[str, float]]:
    if not path.is_file():
        return []
    return read_csv_rows(path, COLUMNS)


def _morphology(state: Any, params: GSHParameters, geometry: Geometry) -> dict[str, Any]:
    """The geometry's morphology measure: the 2D pattern's, or a radial summary."""
    if geometry.morphology == "radial":
        u = state.data
        return {
            "label": "radial profile",
            "note": "u(r) in a solid ball: no 2D pattern to classify",
            "u_center": float(u[0]),
            "sign_changes": int(np.sum(np.diff(np.sign(u)) != 0)),
        }
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        return analyze(state, wavelength=params.wavelength).to_dict()


def _title(summary: dict[str, Any]) -> str:
    morph = summary.get("morphology", {})
    label = morph.get("description") or morph.get("label")
    return f"t = {summary['t_end']:.4g}, U = max u - min u = {summary['amplitude']:.3g} h" + (
        f", {label}" if label else ""
    )


# ---------------------------------------------------------------------- running
def run_scene(
    config: RunConfig | None = None,
    out: str | os.PathLike | None = None,
    *,
    progress: bool = False,
    monitor: RunMonitor | None = None,
    create_parents: bool = True,
    trackers: Sequence[Any] = (),
) -> RunResult:
    """Run one scene; write its files to ``out`` (None: keep everything in memory).

    Resumes from ``out/checkpoint.h5`` when ``out/config.json`` holds the same settings.
    Raises ValueError for bad settings or an unusable ``out`` (also one that another
    command is writing), :class:`~gsh_pypde.tools.io.CannotWriteError` when the files
    cannot be written (a full disk: the directory keeps its last complete state); a
    blow-up, a signal or the time limit do not raise but end with their status (module
    docstring).
    ``monitor`` may be given to control the run from outside (e.g. a test asking it to
    stop); otherwise one is made with ``config.max_wall`` and ``progress``.
    ``create_parents=False`` refuses an ``out`` whose parent directory does not exist (the
    command line does so for a directory given with --out).
    ``trackers`` are extra py-pde trackers, each a tracker or a function of the run's
    :class:`~gsh_pypde.pde.GSHPDE` returning one, e.g. a live view or a movie,
    ``functools.partial(gsh_pypde.live.LiveView, interrupts=50)``. Without them, adaptive
    steps pass the times of the run's own series and checkpoints (fewer steps); with
    them, steps end on every tracker time on the spectral grids, so that a movie's frames
    are at their times, and pass them on meshes (each shortened step would be a new sparse
    factorisation: a frame there shows the state at the end of the step that passed its
    time).
    """
    if config is None:
        config = RunConfig()
    if not isinstance(config, RunConfig):
        raise ValueError(f"config must be a RunConfig, got {type(config).__name__} {config!r}")
    if monitor is not None and not isinstance(monitor, RunMonitor):
        raise ValueError(f"monitor must be a RunMonitor, got {type(monitor).__name__}")
    # the scene and the grid first: bad input leaves no (empty) output directory behind
    built = _build(config)
    if out is None:
        return _run(config, None, built, progress, monitor, trackers)
    out_dir = prepare_output_dir(out, create_parents=create_parents)
    with DirectoryLock(out_dir), writes_to(out_dir, "the run"):
        return _run(config, out_dir, built, progress, monitor, trackers)


def _solver_options(config: RunConfig) -> SolverOptions:
    """The time stepping of a run: its explicit settings, else the accuracy preset's."""
    num = config.settings()
    return SolverOptions(
        tolerance=num["tolerance"],
        dt=config.dt,
        scheme=num["scheme"],
        dealias=num["dealias"],
        threads=config.threads,
    )


def _run(config, out_dir, built, progress, monitor, trackers) -> RunResult:
    """:func:`run_scene` after the checks, holding the output directory."""
    params, grid, model, resolution, warns, notes = built
    eq = GSHPDE(params, local_b=config.local_b)
    params, notes = _surface_scene(eq, grid, params, model, notes, config.local_b)
    state, t_start, previous, ctrl, totals = _resume(config, out_dir, grid)
    resumed = state is not None
    if state is None:
        state = random_state(grid, config.initial_noise, config.seed)
    done = _finished_summary(out_dir, t_start, config.end_time)
    if done is not None:  # run again after it finished: its files stay as they are
        _logger.info("already finished at t = %g: nothing to do (files kept)", t_start)
        return RunResult(status=done["status"], t=t_start, state=state, summary=done, out=out_dir)
    options = _solver_options(config)
    t_end = config.end_time
    last_row = previous[-1]["t"] if previous else None
    energy = EnergyTracker(eq, interrupts=AnchoredInterrupts(t_end / 200, recorded_until=last_row))
    extra = _extra_trackers(trackers, eq)
    trackers = [energy, *extra]
    solver: list[Any] = []  # filled by evolve: checkpoints save its step controller
    if out_dir is not None and isinstance(grid, MeshGrid) and mesh_io.meshio_available():
        trackers.append(_vtu_series(out_dir, grid, params.wavelength, t_start, t_end))
    wall0 = time.perf_counter()
    checkpoints = None
    if out_dir is not None:
        checkpoints = _CheckpointTracker(
            out_dir,
            lambda: previous + energy.data,
            lambda: _checkpoint_attrs(solver, totals, wall0),
            AnchoredInterrupts(t_end / 50, include_start=False),
            every=CHECKPOINT_EVERY if config.checkpoint_every is None else config.checkpoint_every,
        )
        trackers.append(checkpoints)
        trackers.append(series := _FieldSeriesTracker(out_dir, t_start, t_end, resumed))
    monitor = monitor or _default_monitor(config, t_start, progress)

    def on_solver(new: Any) -> None:
        solver.append(new)
        if checkpoints is not None and hasattr(new, "step_hook"):
            new.step_hook = checkpoints.on_step  # the wall-clock checkpoints

    # the files are written under the monitor too: a signal while they are written
    # waits until they are complete instead of cutting summary.json away
    with monitor, series if out_dir is not None else contextlib.nullcontext():
        if t_start < t_end:
            evo = evolve(
                eq,
                state,
                (t_start, t_end),
                options,
                trackers=trackers,
                steady_rtol=config.steady_rtol,
                monitor=monitor,
                resume=ctrl,
                # the series and checkpoints take the times reached; extra trackers
                # (movie frames, live views, the caller's) get their exact times
                # where that is free (spectral grids), the step's end on meshes
                exact_times=None if extra else False,
                on_solver=on_solver,
            )
            # a run that stopped between two rows of its series ends it with its last
            # state (the one field.h5 and the checkpoint hold)
            last = energy.data[-1]["t"] if energy.data else last_row
            if last is None or evo.t > last:
                energy.record(evo.state, evo.t)
        else:
            _logger.info("already at t = %g >= t_end = %g: nothing to do", t_start, t_end)
            evo = _nothing_to_do(eq, state, t_start, options, ctrl)
        summary = _summary(
            config, params, eq, evo, model, resolution, warns, t_start, wall0, config.settings()
        )
        _add_earlier_legs(summary, totals, ran=t_start < t_end)
        summary["regime"] = {"in_range": not notes, "notes": notes}
        rows = previous + energy.data
        if out_dir is not None:
            _write_outputs(out_dir, evo, summary, rows)
    _log_end(monitor, evo)
    return RunResult(status=evo.status, t=evo.t, state=evo.state, summary=summary, out=out_dir)


def _surface_scene(eq: GSHPDE, grid: Any, params, model: dict, notes: list, local_b: bool):
    """``(params, notes)`` of the run: on a surface with local coefficients (a material
    scene) its equivalent sphere and regime, with the model's terms and the local ranges
    added to ``model``; otherwise as given."""
    local = eq.surface_report(grid)
    if local_b or local is not None:
        model["terms"] = [t for t in model["terms"] if t != "b"] + ["b local (SI Eq. 33c)"]
    if local is None:
        return params, notes
    # a material scene on a surface: its own curvature everywhere
    model["terms"] = [t for t in model["terms"] if t not in ("gamma0", "a")]
    model["terms"] += ["gamma0, a local (Table 1 at the local curvature)"]
    scene_regime = set(params.regime)
    params = eq.surface_parameters(grid)
    notes = [*params.regime, *(n for n in notes if n not in scene_regime)]
    model["surface_coefficients"] = local
    _logger.info(
        "coefficients from the surface's curvature: gamma0 %.4g to %.4g, a %.4g to %.4g "
        "(the sphere of its RMS mean curvature, R/h = %.4g: gamma0 %.4g, a %.4g, %s)",
        local["gamma0"]["min"], local["gamma0"]["max"], local["a"]["min"],
        local["a"]["max"], params.radius, params.gamma0, params.a, params.phase,
    )  # fmt: skip
    return params, notes


def _log_end(monitor: RunMonitor, evo: Evolution) -> None:
    """A signal that came after the last step, and why a run did not finish."""
    if monitor.signal is not None and evo.status in ("finished", "steady"):
        _logger.warning(
            "%s arrived after the run had %s: its files are complete",
            signal.Signals(monitor.signal).name,
            evo.status,
        )
    if evo.status not in ("finished", "steady"):
        _logger.error("%s: %s", evo.status, evo.message)


def _default_monitor(config: RunConfig, t_start: float, progress: bool) -> RunMonitor:
    return RunMonitor(
        t_start,
        config.end_time,
        max_wall=config.max_wall,
        progress=progress,
        what_to_change="max_wall (--max-wall SECONDS, resumable), a smaller t_end, "
        "accuracy 'draft', or a larger R/h",
    )


def _checkpoint_attrs(solver: list, totals: dict[str, float], wall0: float) -> dict[str, float]:
    """The checkpoint's attributes: the step controller and the run's totals so far."""
    current = solver[0] if solver else None
    ctrl = dict(getattr(current, "controller_state", None) or {})
    steps = (getattr(current, "info", {}) or {}).get("steps") or 0
    return {
        **ctrl,
        "steps": totals.get("steps", 0) + steps,
        "wall_time_s": totals.get("wall_time_s", 0.0) + time.perf_counter() - wall0,
        "legs": totals.get("legs", 0) + 1,
    }


def _add_earlier_legs(summary: dict[str, Any], totals: dict[str, float], *, ran: bool) -> None:
    """Steps and wall time of a resumed run over all its legs: the earlier legs' totals
    come from the checkpoint it resumed from (written with the state, so a kill cannot
    lose them); ``this_leg`` keeps this call's own. ``ran``: this call took steps."""
    leg = {
        "t_start": summary["t_start"],
        "steps": summary["steps"],
        "wall_time_s": summary["wall_time_s"],
    }
    summary["this_leg"] = leg
    if not totals:
        return
    legs = int(totals.get("legs", 1)) + (1 if ran else 0)
    if legs > 1:
        summary["legs"] = legs
    summary["steps"] = int(totals.get("steps", 0)) + int(summary["steps"] or 0)
    summary["wall_time_s"] += float(totals.get("wall_time_s", 0.0))


def _extra_trackers(trackers: Sequence[Any], eq: GSHPDE) -> list[TrackerBase]:
    """The extra trackers of a run: trackers as given, factories called with ``eq``."""
    out = []
    for item in trackers:
        tracker = item(eq) if callable(item) and not isinstance(item, TrackerBase) else item
        if not isinstance(tracker, TrackerBase):
            raise ValueError(
                f"trackers: {item!r} is neither a py-pde tracker nor a function returning one"
            )
        out.append(tracker)
    return out


def _finished_summary(out: Path | None, t_start: float, t_end: float) -> dict | None:
    """The summary of a run in ``out`` that already reached ``t_end`` (None otherwise)."""
    path = None if out is None else out / _SUMMARY_FILE
    if path is None or t_start < t_end or not path.is_file():
        return None
    old = read_json_record(path, "move it away (the run then writes it again)")
    ok = old.get("status") in ("finished", "steady") and old.get("t_end") == t_start
    return old if ok else None


def _nothing_to_do(eq: GSHPDE, state: Any, t: float, options: SolverOptions, ctrl) -> Evolution:
    """The evolution of a run already at its end: no steps, the solver's description
    (its dealiasing decides how the energy is evaluated, as for the run itself) and the
    step controller of the checkpoint (kept for an extension to a later t_end)."""
    _, info = make_solver(eq, state.grid, options)
    info["steps"] = 0
    info["controller_state"] = ctrl
    return Evolution(state=state, t=t, status="finished", message="already at t_end", solver=info)


def _summary(config, params, eq, evo, model, resolution, warns, t_start, wall0, num) -> dict:
    u_min, u_max = field_extrema(evo.state)  # of the band-limited field, not the samples
    solver = dict(evo.solver)
    ctrl = solver.pop("controller_state", None)
    dealias = solver.get("dealias")  # None: py-pde's own solver on finite differences
    energy = eq.energy(evo.state, method="spectral" if dealias else "fd", dealias=dealias)
    summary: dict[str, Any] = {
        "status": evo.status,
        "message": evo.message,
        "t_start": t_start,
        "t_end": evo.t,
        "t_target": config.end_time,
        "steps": solver.get("steps"),
        "wall_time_s": time.perf_counter() - wall0,
        "energy": float(energy),
        "energy_dealias": dealias,
        "amplitude": u_max - u_min,
        "u_min": u_min,
        "u_max": u_max,
        "parameters": params.to_dict(),
        "regime": {"in_range": not params.regime, "notes": list(params.regime)},
        "model": model,
        "resolution": resolution,
        "solver": solver,
        "accuracy": {
            "preset": num["accuracy"],
            "tolerance": None if config.dt is not None else num["tolerance"],
            "dt": config.dt,
            "scheme": num["scheme"],
            "dealias": dealias,
            "why": "explicit settings override the preset; the preset's cost and error are "
            "measured in benchmarks/accuracy_speed.py",
        },
        "seed": config.seed,
        "noise": config.initial_noise,
        "warnings": warns,
        "morphology": _morphology(evo.state, params, config.geometry_entry),
        "resume": None,
    }
    if evo.status in ("interrupted", "terminated", "time limit"):
        summary["resume"] = "run the same command again to continue from the checkpoint"
        summary["controller_state"] = ctrl
    return jsonable(summary)


def _vtu_series(out: Path, grid: Any, wavelength: float, t_start: float, t_end: float):
    """A tracker writing ``series/field_NNNN.vtu`` (u, H, K, the local resolution) at 26
    times over the run (every other checkpoint time: no extra stops of the solver) and
    ``field.pvd``, the ParaView time series of them (a resumed run keeps the entries
    before its start)."""
    folder = out / "series"
    folder.mkdir(exist_ok=True)
    entries = [e for e in mesh_io.read_pvd(out / "field.pvd") if e[0] < t_start]
    inv = grid.curvature_invariants()

    def write(field: Any, t: float) -> None:
        if entries and t <= entries[-1][0]:
            return
        name = f"series/field_{len(entries):04d}.vtu"
        data = {"u": field.data, "H": inv["H"], "K": inv["K"]}
        grid.write(out / name, data, wavelength=wavelength)
        entries.append((t, name))
        mesh_io.write_pvd(out / "field.pvd", entries)

    return CallbackTracker(write, interrupts=AnchoredInterrupts(t_end / 25))


def _write_vtu(state: Any, path: Path) -> bool:
    """The field on a mesh as VTU for ParaView (with H and K), if meshio is installed."""
    if not mesh_io.meshio_available():
        _logger.info("%s not written: it needs meshio (pip install 'gsh-pypde[mesh]')", path.name)
        return False
    inv = state.grid.curvature_invariants()
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    state.grid.write(tmp, {"u": state.data, "H": inv["H"], "K": inv["K"]})
    os.replace(tmp, path)
    return True


def _write_outputs(out: Path, evo: Any, summary: dict[str, Any], rows: list) -> None:
    """All files of the run's end as one generation (:class:`~gsh_pypde.tools.io.Generation`):
    after a kill the directory holds them all or the previous checkpoint's files."""
    with Generation(out) as gen:
        write_field(evo.state, gen.path("field.h5"), evo.t)
        if evo.status != "diverged":  # a blow-up keeps the checkpoint before it
            totals = {
                "steps": summary["steps"] or 0,
                "wall_time_s": summary["wall_time_s"],
                "legs": summary.get("legs", 1),
            }
            ctrl = evo.solver.get("controller_state") or {}
            write_field(evo.state, gen.path(_CHECKPOINT_FILE), evo.t, {**ctrl, **totals})
        write_csv_atomic(gen.path(_SERIES_FILE), rows, COLUMNS)
        fig = plotting.plot_run(evo.state, title=_title(summary), scene=summary["parameters"])
        write_figure(fig, gen.path("field.png"))
        summary["files"] = dict(_FILES)
        if isinstance(evo.state.grid, MeshGrid) and _write_vtu(evo.state, gen.path("field.vtu")):
            summary["files"]["vtu"] = "field.vtu"
        write_json_atomic(gen.path(_SUMMARY_FILE), summary)
        gen.commit({"t": evo.t, "status": evo.status})
