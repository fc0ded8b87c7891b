"""Steps and right-hand-side evaluations to a formed pattern and to a steady state.

The Fig. S1 scene (``gamma0=-0.08, a=0.0151, c=0.0095``, R/h = 80: b, Gamma1, Gamma2
from Table 1) run as ``gsh-pypde run`` runs it (``run_scene``: the standard accuracy
preset, its energy and checkpoint trackers), from seeded noise:

* to t = 3000, where inward hexagons have formed (morphology label and dimples shown);
* to the paper's steady-state criterion (relative energy change below 1e-5 over ten
  linear relaxation times, :class:`~gsh_pypde.trackers.SteadyStateTracker`), at most
  t = 40000.

Counted: accepted and rejected steps, evaluations of the nonlinear term N (the
solver's, through a counting wrapper of ``GSHPDE.make_nonlinear``; a fused N + energy
evaluation counts as one), separate evaluations of the discrete energy (``make_energy``:
the adaptive energy test and the trackers), and the wall and CPU time of the
simulation. The wrapper works on older versions of the package too, so that the same
script measures a commit before and after a change (``PYTHONPATH=<checkout>``).

Run:  python benchmarks/steps.py [--t-steady 40000] [--skip-steady]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

SCENE = {"gamma0": -0.08, "a": 0.0151, "c": 0.0095, "R_over_h": 80.0}
COUNTS = {"N": 0, "E": 0}


class _Counted:
    """Counting proxy of the model's nonlinear term (keeps its optional methods)."""

    def __init__(self, func):
        self._func = func
        if hasattr(func, "with_energy"):
            self.with_energy = self._with_energy

    def __call__(self, c):
        COUNTS["N"] += 1
        return self._func(c)

    def _with_energy(self, c):
        COUNTS["N"] += 1
        return self._func.with_energy(c)

    def energy(self, c):
        COUNTS["E"] += 1
        return self._func.energy(c)


def _install_counters() -> None:
    from gsh_pypde.pde import GSHPDE

    make_nonlinear, make_energy = GSHPDE.make_nonlinear, GSHPDE.make_energy

    def counted_nonlinear(self, basis, dealias="none"):
        return _Counted(make_nonlinear(self, basis, dealias))

    def counted_energy(self, basis, dealias="none"):
        func = make_energy(self, basis, dealias)

        def energy(c):
            COUNTS["E"] += 1
            return func(c)

        return energy

    GSHPDE.make_nonlinear = counted_nonlinear
    GSHPDE.make_energy = counted_energy


def run(t_end: float, steady: bool) -> dict:
    from gsh_pypde.workflows.run import RunConfig, run_scene

    COUNTS.update(N=0, E=0)
    config = RunConfig(geometry="sphere", t_end=t_end, steady_rtol=1e-5 if steady else 0.0, **SCENE)
    with tempfile.TemporaryDirectory() as tmp:
        w0, c0 = time.perf_counter(), time.process_time()
        result = run_scene(config, tmp, progress=False)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    s = result.summary
    solver = s["solver"]
    morph = s.get("morphology", {})
    return {
        "status": s["status"],
        "t": s["t_end"],
        "steps": s["steps"],
        "rejected": solver.get("rejected_steps"),
        "N": COUNTS["N"],
        "E": COUNTS["E"],
        "sim_wall": s["wall_time_s"],
        "wall": wall,
        "cpu": cpu,
        "label": f"{morph.get('label')} ({morph.get('n_dimples')} inward dimples)",
        "U": s["amplitude"],
        "lmax": solver.get("basis"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-steady", type=float, default=40000.0)
    ap.add_argument("--skip-steady", action="store_true")
    args = ap.parse_args()
    import gsh_pypde

    _install_counters()
    print(f"package: {os.path.dirname(gsh_pypde.__file__)}; load avg {os.getloadavg()}")
    print("Fig. S1 scene: " + ", ".join(f"{k}={v}" for k, v in SCENE.items()))
    rows = [("formed pattern, t = 3000", run(3000.0, steady=False))]
    if not args.skip_steady:
        rows.append(("steady state (rtol 1e-5)", run(args.t_steady, steady=True)))
    print(f"basis: {rows[0][1]['lmax']}")
    head = (
        f"{'target':<26} {'status':<9} {'t':>8} {'steps':>6} {'rej':>4} {'N evals':>8} "
        f"{'E evals':>8} {'sim wall s':>10} {'cpu s':>7} {'U':>6}  morphology"
    )
    print(head)
    print("-" * len(head))
    for name, r in rows:
        print(
            f"{name:<26} {r['status']:<9} {r['t']:>8.0f} {r['steps']:>6} {r['rejected']:>4} "
            f"{r['N']:>8} {r['E']:>8} {r['sim_wall']:>10.2f} {r['cpu']:>7.2f} {r['U']:>6.3f}"
            f"  {r['label']}"
        )
    print(
        "(N evals: nonlinear-term evaluations, a fused N + energy counted once; E evals: "
        "separate energy evaluations; sim wall = the run summary's wall_time_s, cpu = "
        "process time of run_scene including its output files)"
    )


if __name__ == "__main__":
    main()
