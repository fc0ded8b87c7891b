"""One simulation of a scene, from a configuration to files on disk.

:func:`run_scene` builds the parameters, the grid and the solver for a
:class:`RunConfig`, runs it with py-pde (energy/amplitude tracking, a steady-state stop,
checkpoints) and writes into ``out``:

``summary.json``
    energy, amplitude, u_min, u_max, t_end, steps, wall_time_s, status, the parameters,
    and which model, resolution and tolerance were chosen and why;
``field.h5``
    the final field (``pde.ScalarField.from_file`` reads it back);
``timeseries.csv``
    t, energy, amplitude, u_min, u_max, rms;
``field.png``
    a picture of the final field;
``checkpoint.h5`` and ``config.json``
    the last stored state; running the same configuration into the same directory
    again resumes from it (and a longer ``t_end`` extends a finished run).

A run that blows up keeps its last good state in ``field.h5`` and says why in
``summary.json`` (status ``"diverged"``).
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..parameters import params_from_scene
from .simulate import (
    GEOMETRIES,
    SolverOptions,
    choose_planar_grid,
    evolve,
    make_grid,
    preset,
    random_state,
)

__all__ = [
    "GEOMETRIES",
    "RunConfig",
    "RunResult",
    "choose_planar_grid",
    "load_scene_file",
    "read_field",
    "run_scene",
]

#: Most fixed steps a run may ask for (beyond, a typo in dt would hang the run).
MAX_FIXED_STEPS = 1e8

#: Default initial noise (standard deviation, units of h).
NOISE_DEFAULT = 0.1

_CONFIG_FILE = "config.json"
_CHECKPOINT_FILE = "checkpoint.h5"
_SERIES_FILE = "timeseries.csv"


@dataclass
class RunConfig:
    """Everything that defines a run.

    Args:
        scene: scene dict for :func:`~gsh_pypde.parameters.params_from_scene`
            (empty: the built-in default scene).
        geometry: ``"planar"`` (periodic square patch), ``"spherical-sym"`` (py-pde's
            SphericalSymGrid: u(r) in a solid ball, see :mod:`gsh_pypde.pde`) or
            ``"sphere"`` (the surface of a sphere of radius R/h).
        size: patch side (planar) or ball radius (spherical-sym) in units of h;
            None: chosen from the wavelength.
        n: points per side (planar) or radial points; None: from the wavelength.
        lmax: spherical harmonic degree (sphere); None: from k_c R.
        t_end: simulated time to reach (units of the GSH time).
        tol: local error tolerance of the adaptive solver (ignored when ``dt`` is set).
        dt: fixed time step instead of adaptive steps.
        seed: seed of the random initial state.
        noise: standard deviation of the random initial state (units of h).
        scheme: time stepper of the spectral solver (``"etdrk2"`` or ``"etdrk4"``).
        dealias: dealiasing of the spectral solver (``"none"``, ``"3/2"``, ``"2"``).
        steady_rtol: stop once the energy changed by less than this (relative) over
            the steady-state window; 0 disables the stop.
        accuracy: preset (``"draft"``, ``"standard"``, ``"high"``) for the resolution,
            tolerance, scheme and dealiasing not given explicitly (None: ``"standard"``
            resolution with the fields as given).
    """

    scene: dict[str, Any] = field(default_factory=dict)
    geometry: str = "planar"
    size: float | None = None
    n: int | None = None
    lmax: int | None = None
    t_end: float = 2000.0
    tol: float | None = None
    dt: float | None = None
    seed: int = 0
    noise: float = NOISE_DEFAULT
    scheme: str | None = None
    dealias: str | None = None
    steady_rtol: float = 1e-5
    accuracy: str | None = None

    def __post_init__(self) -> None:
        def choice(name: str, allowed) -> None:
            value = getattr(self, name)
            if value is not None and (not isinstance(value, str) or value not in allowed):
                raise ValueError(
                    f"{name} = {value!r} is not supported (allowed: {', '.join(allowed)})"
                )

        choice("accuracy", ("draft", "standard", "high"))
        choice("scheme", ("etdrk2", "etdrk4"))
        choice("dealias", ("none", "3/2", "2"))
        if self.geometry is None:
            raise ValueError(f"geometry must be given (allowed: {', '.join(GEOMETRIES)})")
        choice("geometry", GEOMETRIES)
        if not isinstance(self.scene, dict):
            raise ValueError(f"scene must be a table of scene keys, got {self.scene!r}")
        _positive("t_end", self.t_end)
        if self.tol is not None:
            _positive("tol", self.tol)
            if not 1e-12 <= self.tol < 1:
                raise ValueError(
                    f"tol = {self.tol!r} is out of range (allowed: 1e-12 <= tol < 1; below "
                    "1e-12 the error control chases round-off)"
                )
        if self.dt is not None:
            _positive("dt", self.dt)
            if self.t_end / self.dt > MAX_FIXED_STEPS:
                raise ValueError(
                    f"dt = {self.dt!r} needs {self.t_end / self.dt:.3g} steps to reach t_end = "
                    f"{self.t_end!r} (allowed: t_end / dt <= {MAX_FIXED_STEPS:.0e}; use a larger "
                    "dt or adaptive steps)"
                )
        if self.size is not None:
            _positive("size", self.size)
        if self.n is not None and (not _is_int(self.n) or self.n < 4):
            raise ValueError(f"n = {self.n!r} is out of range (allowed: integer n >= 4)")
        if self.lmax is not None and (not _is_int(self.lmax) or self.lmax < 2):
            raise ValueError(f"lmax = {self.lmax!r} is out of range (allowed: integer lmax >= 2)")
        if not _is_int(self.seed) or self.seed < 0:
            raise ValueError(f"seed = {self.seed!r} is out of range (allowed: integer >= 0)")
        _non_negative("noise", self.noise)
        _non_negative("steady_rtol", self.steady_rtol)

    def settings(self) -> dict[str, Any]:
        """Effective numerical settings: explicit fields, else the preset (standard)."""
        s = preset(self.accuracy or "standard")
        for key in ("tol", "scheme", "dealias"):
            if getattr(self, key) is not None:
                s[key] = getattr(self, key)
        s["accuracy"] = self.accuracy or "standard"
        return s

    def identity(self) -> dict[str, Any]:
        """The settings a resumed run must share (everything but t_end)."""
        d = asdict(self)
        d.pop("t_end")
        return d


@dataclass
class RunResult:
    """What :func:`run_scene` returns: the summary dict and the final field."""

    summary: dict[str, Any]
    state: Any
    out: Path | None


def _positive(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number (allowed: {name} > 0), got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r} is out of range (allowed: {name} > 0)")


def _non_negative(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number (allowed: {name} >= 0), got {value!r}")
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} = {value!r} is out of range (allowed: {name} >= 0)")


def _is_int(x: Any) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def load_scene_file(path: str | os.PathLike) -> dict[str, Any]:
    """Read a TOML scene file: a ``[scene]`` table plus run settings at the top level.

    Example::

        geometry = "planar"
        t_end = 3000
        [scene]
        eta = 0.328
        R_over_h = 40
        sigma_e = 1.0
    """
    import tomllib

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"scene file {str(p)!r} does not exist")
    try:
        with p.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"scene file {str(p)!r} is not valid TOML: {err}") from None
    allowed = set(RunConfig.__dataclass_fields__)
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ValueError(
            f"scene file {str(p)!r}: unknown key(s) {', '.join(unknown)} "
            f"(allowed: {', '.join(sorted(allowed))})"
        )
    if "scene" in data and not isinstance(data["scene"], dict):
        raise ValueError(f"scene file {str(p)!r}: 'scene' must be a table")
    return data


# ---------------------------------------------------------------------- checkpoints
def _write_atomic_field(state, path: Path, t: float) -> None:
    """Write a py-pde field file with the time as HDF5 attribute ``gsh_t``; atomic."""
    import h5py

    tmp = path.with_name(path.stem + ".tmp.h5")
    state.to_file(str(tmp))
    with h5py.File(tmp, "a") as fh:
        fh.attrs["gsh_t"] = float(t)
    os.replace(tmp, path)


def read_field(path: str | os.PathLike):
    """Read a field written by a run: ``(ScalarField, t)``."""
    import h5py
    import pde as pypde

    state = pypde.ScalarField.from_file(str(path))
    with h5py.File(path, "r") as fh:
        t = float(fh.attrs.get("gsh_t", 0.0))
    return state, t


def _read_series(path: Path) -> list[dict[str, float]]:
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def _write_series(rows: list[dict[str, float]], path: Path) -> None:
    from ..trackers import COLUMNS

    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)


def _checkpoint_tracker(out: Path, energy_tracker, previous_rows, interrupts):
    """A py-pde tracker that stores the state and the series so far."""
    from pde.trackers.base import TrackerBase

    class CheckpointTracker(TrackerBase):
        name = "gsh_checkpoint"

        def handle(self, field, t: float) -> None:
            _write_atomic_field(field, out / _CHECKPOINT_FILE, t)
            _write_series(previous_rows + energy_tracker.data, out / _SERIES_FILE)

    return CheckpointTracker(interrupts=interrupts)


# ---------------------------------------------------------------------- running
def run_scene(
    config: RunConfig | None = None,
    out: str | os.PathLike | None = None,
    *,
    progress: bool = True,
    log=None,
) -> RunResult:
    """Run one scene; write its files to ``out`` (None: keep everything in memory).

    Resumes from ``out/checkpoint.h5`` when ``out/config.json`` holds the same
    settings. Raises ValueError for bad settings; a blow-up does not raise but returns
    status ``"diverged"`` with the last good state.
    """
    import pde as pypde

    from ..pde import GSHPDE
    from ..trackers import EnergyTracker

    config = config or RunConfig()
    log = log or (lambda msg: print(msg, file=sys.stderr))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        params = params_from_scene(config.scene)
    warns = [str(w.message) for w in caught]
    for w in warns:
        log(f"warning: {w}")

    num = config.settings()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        grid, model, resolution = make_grid(
            params,
            config.geometry,
            size=config.size,
            n=config.n,
            lmax=config.lmax,
            ppw=num["ppw"],
            lmax_per_kR=num["lmax_per_kR"],
        )
    for w in caught:
        warns.append(str(w.message))
        log(f"warning: {w.message}")
    eq = GSHPDE(params)
    log(f"model: {model['description']}")
    log(f"resolution: {resolution['reason']}")

    # ---- resume?
    out_dir = Path(out) if out is not None else None
    t_start = 0.0
    previous_rows: list[dict[str, float]] = []
    state = None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        cfg_path = out_dir / _CONFIG_FILE
        if cfg_path.is_file():
            old = json.loads(cfg_path.read_text())
            if old.get("identity") != json.loads(json.dumps(config.identity())):
                raise ValueError(
                    f"{str(out_dir)!r} holds a run with other settings; choose another "
                    "output directory (or delete it) to start afresh"
                )
            ck = out_dir / _CHECKPOINT_FILE
            if ck.is_file():
                state, t_start = read_field(ck)
                previous_rows = [
                    r for r in _read_series(out_dir / _SERIES_FILE) if r["t"] < t_start
                ]
                log(f"resuming from t = {t_start:g} ({ck})")
        cfg_path.write_text(
            json.dumps({"identity": config.identity(), "t_end": config.t_end}, indent=2)
        )
    if state is None:
        state = random_state(grid, config.noise, config.seed)
    if state.grid != grid:
        raise ValueError(f"the checkpoint in {str(out_dir)!r} does not match the grid")

    options = SolverOptions(
        tol=num["tol"], dt=config.dt, scheme=num["scheme"], dealias=num["dealias"]
    )
    interval = config.t_end / 200.0
    energy = EnergyTracker(eq, interrupts=interval)
    trackers: list[Any] = [energy]
    if out_dir is not None:
        trackers.append(
            _checkpoint_tracker(out_dir, energy, previous_rows, max(config.t_end / 50.0, interval))
        )
    if progress:
        trackers.append(
            pypde.trackers.ProgressTracker(interrupts=config.t_end / 100.0, leave=False)
        )

    status, message = "finished", ""
    solver_info: dict[str, Any] = {}
    wall0 = time.perf_counter()
    t_final, final_state = t_start, state
    if t_start < config.t_end:
        evo = evolve(
            eq,
            state,
            (t_start, config.t_end),
            options,
            trackers=trackers,
            steady_rtol=config.steady_rtol,
        )
        status, message, final_state, t_final = evo.status, evo.message, evo.state, evo.t
        solver_info = evo.solver
        if status == "diverged":
            log(f"error: {message}")
    else:
        log(f"already at t = {t_start:g} >= t_end = {config.t_end:g}: nothing to do")
    wall = time.perf_counter() - wall0

    rows = previous_rows + energy.data
    u = final_state.data
    summary: dict[str, Any] = {
        "status": status,
        "message": message,
        "t_start": t_start,
        "t_end": t_final,
        "steps": solver_info.get("steps"),
        "wall_time_s": wall,
        "energy": _energy(eq, final_state, config),
        "amplitude": float(np.max(u) - np.min(u)),
        "u_min": float(np.min(u)),
        "u_max": float(np.max(u)),
        "parameters": params.to_dict(),
        "model": model,
        "resolution": resolution,
        "solver": _jsonable(solver_info),
        "accuracy": {
            "preset": num["accuracy"],
            "tolerance": None if config.dt is not None else num["tol"],
            "dt": config.dt,
            "scheme": num["scheme"],
            "dealias": num["dealias"],
            "why": "explicit settings override the preset; the preset's cost and error are "
            "measured in benchmarks/accuracy_speed.py",
        },
        "seed": config.seed,
        "noise": config.noise,
        "warnings": warns,
    }
    try:  # optional until the morphology module lands
        from ..morphology import analyze

        summary["morphology"] = analyze(final_state, wavelength=params.wavelength).to_dict()
    except ImportError:
        pass
    if out_dir is not None:
        _write_atomic_field(final_state, out_dir / "field.h5", t_final)
        if status != "diverged":
            _write_atomic_field(final_state, out_dir / _CHECKPOINT_FILE, t_final)
        _write_series(rows, out_dir / _SERIES_FILE)
        _plot(final_state, out_dir / "field.png", summary)
        summary["files"] = {
            "summary": "summary.json",
            "field": "field.h5",
            "timeseries": _SERIES_FILE,
            "figure": "field.png",
            "checkpoint": _CHECKPOINT_FILE,
        }
        (out_dir / "summary.json").write_text(json.dumps(_jsonable(summary), indent=2))
    return RunResult(summary=_jsonable(summary), state=final_state, out=out_dir)


def _energy(eq, state, config: RunConfig) -> float:
    """Energy consistent with the solver's discretisation."""
    if config.geometry == "spherical-sym":
        return float(eq.energy(state))
    from ..solvers import spectral_energy

    return float(spectral_energy(eq, state, dealias=config.dealias))


def _plot(state, path: Path, summary: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from .. import plotting

    title = f"t = {summary['t_end']:.4g}, U = {summary['amplitude']:.3g} h" + (
        f", {summary['morphology']['label']}" if "morphology" in summary else ""
    )
    grid = state.grid
    if list(getattr(grid, "axes", [])) == ["theta", "phi"] and hasattr(grid, "radius"):
        fig = plt.figure(figsize=(11, 4.5))
        ax1 = fig.add_subplot(1, 2, 1)
        ax2 = fig.add_subplot(1, 2, 2, projection="3d")
        plotting.plot_sphere_map(state, ax=ax1, title=title)
        plotting.plot_sphere_3d(state, ax=ax2, colorbar=False)
    elif grid.num_axes == 2:
        fig = plotting.plot_field(state, title=title)
    else:
        fig, ax = plt.subplots()
        r = grid.axes_coords[0]
        ax.plot(r, state.data, "k-")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_xlabel("r / h")
        ax.set_ylabel("u / h")
        ax.set_title(title)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if obj is None or isinstance(obj, (str, bool, int)):
        return obj
    if hasattr(obj, "to_dict"):
        return _jsonable(obj.to_dict())
    return str(obj)
