"""Speed traps on meshes: trackers, factorisations, set-up, cost estimate.

Prints one table per question (machine and settings first), CPU and wall time for each
(on a shared machine the wall time includes waiting for a core; the CPU time does not):

1. ``eq.solve`` with py-pde's default trackers (progress bar and consistency check,
   both every second of wall time) against ``tracker=None`` and against landing on
   every tracker time (``exact_times=True``, what the solver did on meshes before;
   stopped after ``--cap`` seconds of wall time): steps, sparse factorisations, time.
2. Set-up against the number of vertices: the grid (mesh, geometry, curvature), the
   solver (basis, sparse matrices, first evaluation of the nonlinear term and the
   energy) and the first step (with its factorisation below 50,000 vertices; from
   there its solves are iterative and no factorisation is needed yet).
3. The run monitor's cost estimate against the real run: the (wall time, t) of every
   step of a run is replayed through :class:`~gsh_pypde.workflows.monitor.RunMonitor`
   on a fake clock; the estimated total at the first estimate after 30 s (and the range
   of all later ones) over the real total.

Run from the repository root (sizes in frequencies of the icosphere, 10 n^2 + 2
vertices)::

    python benchmarks/mesh_speed.py                       # about a minute of CPU
    python benchmarks/mesh_speed.py --setup 32 64 100 173 --cost 48 --t-cost 3000

Scene: the GSH of ``tests/test_mesh.py`` (gamma0 -0.08, a 0.015, c 0.0095, nu 0.5,
b 0; wavelength 9.07) on icospheres of radius 20 n / 32 (mean edge 0.75, 12 vertices
per wavelength), from a random start of standard deviation 0.1, tolerance 1e-4.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import pde  # noqa: E402
import scipy  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gsh_pypde import GSHParameters  # noqa: E402
from gsh_pypde.grids import mesh as gm  # noqa: E402
from gsh_pypde.pde import GSHPDE  # noqa: E402
from gsh_pypde.solvers import SimulationInterrupted, SpectralETDSolver  # noqa: E402
from gsh_pypde.workflows import monitor as mon  # noqa: E402

COEF = {"gamma0": -0.08, "a": 0.015, "c": 0.0095, "nu": 0.5, "b": 0.0}


def scene(freq: int):
    """The icosphere of frequency `freq`, the model and the random start."""
    grid = gm.icosphere(20.0 * freq / 32, frequency=freq)
    eq = GSHPDE(GSHParameters.from_coefficients(**COEF))
    return grid, eq, pde.ScalarField(grid, grid.random_normal(0.1, 1))


class Clock:
    """Wall and CPU time since creation."""

    def __init__(self):
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def lap(self) -> tuple[float, float]:
        wall, cpu = time.perf_counter(), time.process_time()
        out = (wall - self.wall, cpu - self.cpu)
        self.wall, self.cpu = wall, cpu
        return out


def machine() -> list[str]:
    try:
        import sksparse.cholmod  # noqa: F401

        from gsh_pypde.solvers.imex import _reference_blas

        netlib = _reference_blas()
        factor = "CHOLMOD (scikit-sparse) on " + (
            f"the reference BLAS {netlib}" if netlib else _system_blas()
        )
    except ImportError:
        factor = "SuperLU (scipy; no scikit-sparse)"
    return [
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
        f"load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}",
        f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"py-pde {pde.__version__}; factorisation: {factor}; one thread",
        "settings: imex-ars222, tolerance 1e-4, icosphere radius 20 n/32, start noise 0.1",
    ]


def _system_blas() -> str:
    """The BLAS libraries loaded from outside the Python packages (threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return "the system BLAS"
    libs = [
        f"{i['internal_api']} {i.get('version') or ''} ({i['filepath']})"
        for i in threadpool_info()
        if i["user_api"] == "blas" and "-packages" not in i["filepath"]
    ]
    return ", ".join(libs) or "the system BLAS"


def trackers(freq: int, t_end: float, cap: float) -> list[str]:
    grid, eq, u0 = scene(freq)
    lines = [
        f"1. eq.solve to t = {t_end:g} on {grid.num_vertices} vertices",
        f"{'trackers':>34} {'steps':>6} {'fact.':>6} {'wall s':>7} {'CPU s':>7}  t reached",
    ]
    for label, tracker in (("None", None), ("py-pde default ('auto')", "auto")):
        clock = Clock()
        _, info = eq.solve(
            u0.copy(), t_range=t_end, solver="spectral_etd", tracker=tracker, ret_info=True
        )
        wall, cpu = clock.lap()
        s = info["solver"]
        lines.append(
            f"{label:>34} {s['steps']:6d} {s['factorizations']:6d} {wall:7.1f} {cpu:7.1f}"
            f"  {t_end:g}"
        )
    # landing on every tracker time, as before: stopped after `cap` seconds of wall time
    solver = SpectralETDSolver(eq, final_time=t_end, exact_times=True)
    clock = Clock()
    solver.stop_check = lambda t: "cap" if time.perf_counter() - clock.wall > cap else None
    try:
        pde.Controller(solver, t_range=t_end, tracker="auto").run(u0.copy())
        reached = f"{t_end:g}"
    except SimulationInterrupted as err:
        reached = f"{err.t:.3g} (stopped after {cap:g} s)"
    wall, cpu = clock.lap()
    s = solver.info
    label = "'auto', exact_times=True (before)"
    lines.append(
        f"{label:>34} {s['steps']:6d} {s['factorizations']:6d} {wall:7.1f} {cpu:7.1f}  {reached}"
    )
    return lines


def setup(freqs: list[int]) -> list[str]:
    lines = [
        "2. set-up (CPU s; wall s in brackets)",
        f"{'vertices':>9} {'grid':>14} {'solver':>14} {'1st step':>14} {'total':>14}"
        "  1st step's solves",
    ]
    for freq in freqs:
        clock = Clock()
        grid, eq, u0 = scene(freq)
        t_grid = clock.lap()
        solver = SpectralETDSolver(eq)
        s = solver._setup(u0, True)
        c = s.basis.forward(u0.data)
        s.with_energy(c) if s.with_energy is not None else s.energy(c)
        t_solver = clock.lap()
        solver.info["rhs_evaluations"] = 0  # what a run starts with
        s.scheme.step(c, solver.controller.quantize(solver.dt_default))
        t_step = clock.lap()
        total = tuple(map(sum, zip(t_grid, t_solver, t_step, strict=True)))
        cells = " ".join(f"{c:6.1f} ({w:5.1f})" for w, c in (t_grid, t_solver, t_step, total))
        how = "factorised" if s.scheme.factorizations else "iterative"
        lines.append(f"{grid.num_vertices:9d} {cells}  {how}")
        del grid, eq, u0, solver, s
    return lines


def record(freq: int, t_end: float) -> dict:
    """(wall, t) after every step of a run with tracker=None."""
    clock = Clock()
    grid, eq, u0 = scene(freq)
    solver = SpectralETDSolver(eq, final_time=t_end)
    rows = []
    solver.stop_check = lambda t: rows.append((time.perf_counter() - clock.wall, t))
    pde.Controller(solver, t_range=t_end, tracker=None).run(u0)
    wall, cpu = time.perf_counter() - clock.wall, time.process_time() - clock.cpu
    return {
        "vertices": grid.num_vertices,
        "t_end": t_end,
        "wall": wall,
        "cpu": cpu,
        "steps": solver.info["steps"],
        "factorizations": solver.info["factorizations"],
        "rows": rows,
    }


def replay(run: dict) -> tuple[float | None, float, float]:
    """Estimated totals over the real one: first after 30 s, min and max after it."""
    clock = [0.0]
    real = mon.time.monotonic
    mon.time.monotonic = lambda: clock[0]
    try:
        m = mon.RunMonitor(0.0, run["t_end"])
        ratios = []
        with m:
            for wall, t in run["rows"]:
                clock[0] = wall
                before = m.estimate_s
                m.check(t)
                if m.estimate_s is not None and m.estimate_s != before and wall >= 30:
                    ratios.append((wall + m.estimate_s) / run["wall"])
    finally:
        mon.time.monotonic = real
    if not ratios:
        return None, float("nan"), float("nan")
    return ratios[0], min(ratios), max(ratios)


def cost(freq: int, t_end: float) -> list[str]:
    run = record(freq, t_end)
    first, lo, hi = replay(run)
    lines = [
        f"3. cost estimate, {run['vertices']} vertices to t = {t_end:g}: real run "
        f"{run['wall']:.0f} s wall ({run['cpu']:.0f} s CPU), {run['steps']} steps, "
        f"{run['factorizations']} factorisations",
    ]
    if first is None:
        lines.append("   the run took less than 30 s: no estimate after 30 s")
    else:
        lines.append(
            f"   estimated total / real: {first:.2f} at the first estimate after 30 s, "
            f"{lo:.2f} to {hi:.2f} after it"
        )
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trackers", type=int, default=32, help="icosphere frequency (1.)")
    parser.add_argument("--t-trackers", type=float, default=20.0)
    parser.add_argument("--cap", type=float, default=60.0, help="wall s of the 'before' run")
    parser.add_argument("--setup", type=int, nargs="*", default=[16, 32, 64], help="(2.)")
    parser.add_argument("--cost", type=int, default=0, help="frequency of 3. (0: skip)")
    parser.add_argument("--t-cost", type=float, default=3000.0)
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    lines = machine()
    print("\n".join(lines), flush=True)
    parts = [lambda: trackers(args.trackers, args.t_trackers, args.cap), lambda: setup(args.setup)]
    if args.cost:
        parts.append(lambda: cost(args.cost, args.t_cost))
    for part in parts:
        table = ["", *part()]
        print("\n".join(table), flush=True)
        lines += table
    if args.out is not None:
        args.out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
