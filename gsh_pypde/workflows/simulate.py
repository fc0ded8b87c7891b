"""Building blocks of every run: the accuracy presets, the solver, and one call that
evolves a state under the guard, the steady-state stop, the monitor and trackers.

The geometries (what each models, its options, grid and resolution rule) are the
registry :mod:`gsh_pypde.geometries`; :func:`make_grid` is its grid builder.
"""

from __future__ import annotations

import logging
import signal
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pde as pypde

from ..geometries import (
    GEOMETRIES,
    LMAX_PER_KR,
    MIN_POINTS_PER_WAVELENGTH,
    PATCH_WAVELENGTHS,
    POINTS_PER_WAVELENGTH,
    VERTICES_PER_WAVELENGTH,
    UnderResolvedWarning,
    choose_planar_grid,
    make_grid,
)
from ..grids import mesh as mesh_grids
from ..grids.bases import basis_for_grid
from ..pde import GSHPDE
from ..solvers import (
    DEFAULT_SCHEME,
    DEFAULT_TOLERANCE,
    SimulationDivergedError,
    SimulationInterrupted,
    SpectralETDSolver,
)
from ..solvers.spectral import SPARSE_DEFAULT_SCHEME
from ..tools.validation import check_choice, check_int, check_range, check_time_range
from ..trackers import SteadyStateTracker
from .monitor import RunMonitor, SetupInterrupted

__all__ = [
    "ACCURACY_PRESETS",
    "Evolution",
    "GEOMETRIES",
    "LMAX_PER_KR",
    "MIN_POINTS_PER_WAVELENGTH",
    "PATCH_WAVELENGTHS",
    "POINTS_PER_WAVELENGTH",
    "VERTICES_PER_WAVELENGTH",
    "SolverOptions",
    "UnderResolvedWarning",
    "choose_planar_grid",
    "evolve",
    "make_grid",
    "make_solver",
    "preset",
    "random_state",
]

_logger = logging.getLogger(__name__)

#: Accuracy presets: resolution, solver tolerance and time stepper. What each costs and
#: buys is measured by benchmarks/accuracy_speed.py (table in the docs). The dealiasing
#: is the most accurate the grid's basis has ("2" on patches and spheres, "none" on the
#: torus, whose basis evaluates products on its grid).
ACCURACY_PRESETS: dict[str, dict[str, Any]] = {
    "draft": {
        "ppw": 6.0,
        "lmax_per_kR": 2.0,
        "vpw": mesh_grids.MIN_VERTICES_PER_WAVELENGTH,
        "tolerance": 1e-3,
        "scheme": DEFAULT_SCHEME,
    },
    "standard": {
        "ppw": 8.0,
        "lmax_per_kR": LMAX_PER_KR,
        "vpw": VERTICES_PER_WAVELENGTH,
        "tolerance": DEFAULT_TOLERANCE,
        "scheme": DEFAULT_SCHEME,
    },
    "high": {
        "ppw": 12.0,
        "lmax_per_kR": 3.5,
        "vpw": 12.0,
        "tolerance": 1e-5,
        "scheme": DEFAULT_SCHEME,
    },
}


def preset(name: str) -> dict[str, Any]:
    """Settings of an accuracy preset (ValueError naming the allowed ones)."""
    check_choice("accuracy", name, list(ACCURACY_PRESETS))
    return dict(ACCURACY_PRESETS[name])


# ---------------------------------------------------------------------- solving
@dataclass(frozen=True)
class SolverOptions:
    """Time stepping: adaptive under ``tolerance`` unless ``dt`` is given.

    ``scheme`` None is the basis' default (``"etdrk4"`` on spectral bases,
    ``"imex-ars222"`` on meshes); ``dealias`` "auto" is the most accurate option of the
    grid's basis.
    """

    tolerance: float = DEFAULT_TOLERANCE
    dt: float | None = None
    scheme: str | None = None
    dealias: str = "auto"
    #: threads of the spectral solver's transforms (FFTs, spherical harmonic transforms)
    threads: int = 1


def make_solver(
    eq: GSHPDE, grid: Any, options: SolverOptions
) -> tuple[SpectralETDSolver, dict[str, Any]]:
    """The spectral solver on the grid's basis (ValueError for a grid without one)."""
    basis = basis_for_grid(grid)
    dealias = basis.best_dealias() if options.dealias == "auto" else options.dealias
    sparse = basis.eigenvalues is None
    scheme = options.scheme or (SPARSE_DEFAULT_SCHEME if sparse else DEFAULT_SCHEME)
    solver = SpectralETDSolver(
        eq,
        scheme=scheme,
        adaptive=options.dt is None,
        tolerance=options.tolerance,
        dealias=dealias,
        threads=options.threads,
    )
    if sparse:
        name = f"implicit-explicit ({scheme}) on the mesh's sparse linear part"
        why = (
            "linear part implicit (at most one sparse factorisation per step size, reused; "
            "on large meshes conjugate gradients first): steps are not limited by the "
            "biharmonic term"
        )
    else:
        name = f"spectral ETD ({scheme})"
        why = "linear part integrated exactly: steps are not limited by the biharmonic term"
    info = {
        "name": name,
        "why": why,
        "tolerance": None if options.dt is not None else options.tolerance,
        "dt": options.dt,
        "dealias": dealias,
    }
    return solver, info


@dataclass
class Evolution:
    """Outcome of :func:`evolve`.

    ``status`` is 'finished', 'steady', 'diverged', 'interrupted', 'terminated' or
    'time limit'; ``state`` is the last good state at time ``t``.
    """

    state: Any
    t: float
    status: str
    message: str
    solver: dict[str, Any] = field(default_factory=dict)


def evolve(
    eq: GSHPDE,
    state: Any,
    t_range: tuple[float, float],
    options: SolverOptions = SolverOptions(),  # noqa: B008  (frozen, immutable)
    *,
    trackers: list | None = None,
    steady_rtol: float = 0.0,
    steady_window: float | None = None,
    monitor: RunMonitor | None = None,
    resume: dict[str, float] | None = None,
    exact_times: bool | None = True,
    on_solver: Callable[[Any], None] | None = None,
) -> Evolution:
    """Evolve ``state`` over ``t_range``; never raises on a blow-up or a stop request.

    Stops early when the energy is steady (relative change below ``steady_rtol`` over
    ``steady_window``, default ten linear relaxation times), reports a blow-up as status
    ``'diverged'`` and a stop asked by the ``monitor`` (signal, time limit) with the
    monitor's status, each with the last good state. ``resume`` restores the step
    controller of an interrupted run (:attr:`SpectralETDSolver.controller_state`).
    ``exact_times=False`` lets adaptive steps pass the trackers' times (each tracker
    sees the state at the time reached, within one step after its time) instead of
    shortening a step to land on each of them; the run still ends at ``t_range[1]``
    (:attr:`SpectralETDSolver.final_time`). Fewer steps where trackers fire often.
    ``exact_times=None`` leaves it to the solver: exact on the spectral grids, where a
    shorter step costs nothing extra, passing on meshes, where every new step size is a
    new sparse factorisation. ``on_solver`` is called with the solver before the first
    step (a checkpoint tracker reads its :attr:`~SpectralETDSolver.controller_state`).
    """
    t_range = check_time_range(t_range)
    solver, info = make_solver(eq, state.grid, options)
    if on_solver is not None:
        on_solver(solver)
    trackers = list(trackers or [])
    steady = None
    if steady_rtol > 0:
        steady = SteadyStateTracker(eq, rtol=steady_rtol, atol=1e-12, window=steady_window)
        trackers.append(steady)
    dt = options.dt
    solver.final_time = float(t_range[1])  # the run ends there whatever the trackers
    if exact_times is not None:  # else the solver's choice by its basis
        solver.exact_times = bool(exact_times)
    if monitor is not None:
        solver.stop_check = monitor.check
    if resume and dt is None:  # adaptive steps continue where they stopped
        solver.restore(resume)
    controller = pypde.Controller(solver, t_range=t_range, tracker=trackers)
    status, message = "finished", ""
    try:
        if monitor is not None:
            monitor.begin_setup()  # a signal before the first step stops at once
        final = controller.run(state, dt=dt)
        t = float(controller.info.get("t_final", t_range[1]))
        if monitor is not None and monitor.status is not None:
            status, message = monitor.status, f"stopped at t = {t:g}: {monitor.reason}"
        elif steady is not None and steady.steady:
            status = "steady"
            message = f"energy steady (rtol {steady_rtol:g}) at t = {t:g}"
    except SimulationDivergedError as err:
        # the run keeps the last good state itself: no `err.state` for its users
        message = str(err).replace(" is attached as `err.state` (time `err.t`)", " is kept")
        status, final, t = "diverged", err.state, float(err.t)
    except SimulationInterrupted as err:
        status = monitor.status if monitor is not None and monitor.status else "interrupted"
        message, final, t = str(err), err.state, float(err.t)
    except SetupInterrupted as err:  # stopped before the first step: the initial state
        status = {signal.SIGINT: "interrupted", signal.SIGALRM: "time limit"}.get(
            err.signum, "terminated"
        )
        message, final, t = f"stopped at t = {t_range[0]:g}: {err}", state, t_range[0]
    finally:
        if monitor is not None:
            monitor.end_setup()
    return Evolution(state=final, t=t, status=status, message=message, solver=_info(solver, info))


def _info(solver: SpectralETDSolver, info: dict[str, Any]) -> dict[str, Any]:
    sinfo = solver.info
    info["steps"] = sinfo.get("steps")
    info["rejected_steps"] = sinfo.get("rejected_steps")
    info["energy_rejections"] = sinfo.get("energy_rejections")
    stats = sinfo.get("dt_statistics")  # py-pde's Controller turns it into a dict
    if hasattr(stats, "to_dict"):
        stats = stats.to_dict()
    if isinstance(stats, dict) and stats.get("count"):
        info.update(dt_mean=stats["mean"], dt_min=stats["min"], dt_max=stats["max"])
    info["controller_state"] = solver.controller_state
    info["basis"] = sinfo.get("basis")
    info["transforms"] = sinfo.get("transforms")
    info["rhs_evaluations"] = sinfo.get("rhs_evaluations")
    scheme = getattr(solver, "scheme_object", None)
    factorizations = getattr(scheme, "factorizations", None)
    if factorizations is not None:  # sparse schemes: at most one per step size used
        info["factorizations"] = factorizations
        info["iterative_solves"] = scheme.iterative_solves
    return info


def random_state(grid: Any, std: float, seed: int) -> pypde.ScalarField:
    """Seeded Gaussian noise of standard deviation ``std`` (units of h); on a mesh a
    function of the vertex positions (:meth:`~gsh_pypde.grids.MeshGrid.random_normal`),
    so the same surface stored with its vertices in another order starts the same."""
    check_range("std", std, lo=0.0, lo_open=False)
    check_int("seed", seed, minimum=0)
    if isinstance(grid, mesh_grids.MeshGrid):
        state = pypde.ScalarField(grid, grid.random_normal(std, seed))
    else:
        state = pypde.ScalarField.random_normal(grid, std=std, rng=np.random.default_rng(seed))
    state.label = "u"
    return state
