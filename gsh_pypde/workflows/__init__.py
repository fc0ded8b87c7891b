"""Workflows on the one run path: a run, a stress sweep, a phase-diagram scan.

Every workflow evolves states with :func:`~.simulate.evolve` under a
:class:`~.monitor.RunMonitor` and follows one contract for blow-ups, signals and time
limits (:mod:`~.run`).

.. autosummary::
   :nosignatures:

   ~run.RunConfig
   ~run.RunResult
   ~run.run_scene
   ~sweeps.SweepSpec
   ~sweeps.sweep
   ~scans.ScanSpec
   ~scans.scan
   ~simulate.evolve
   ~simulate.make_grid
   ~monitor.RunMonitor
   ~executors.make_executor
"""

from __future__ import annotations

from .executors import DaskExecutor, Executor, LocalExecutor, make_executor
from .monitor import EXIT_CODES, RunMonitor
from .run import RunConfig, RunResult, default_out, load_scene_file, run_scene
from .scans import ScanResult, ScanRow, ScanSpec, default_spec, scan
from .simulate import (
    ACCURACY_PRESETS,
    GEOMETRIES,
    Evolution,
    SolverOptions,
    UnderResolvedWarning,
    evolve,
    make_grid,
    random_state,
)
from .sweeps import SweepResult, SweepRow, SweepSpec, sweep

__all__ = [
    "ACCURACY_PRESETS",
    "EXIT_CODES",
    "GEOMETRIES",
    "DaskExecutor",
    "Evolution",
    "Executor",
    "LocalExecutor",
    "RunConfig",
    "RunMonitor",
    "RunResult",
    "ScanResult",
    "ScanRow",
    "ScanSpec",
    "SolverOptions",
    "SweepResult",
    "SweepRow",
    "SweepSpec",
    "UnderResolvedWarning",
    "default_out",
    "default_spec",
    "evolve",
    "load_scene_file",
    "make_executor",
    "make_grid",
    "random_state",
    "run_scene",
    "scan",
    "sweep",
]
