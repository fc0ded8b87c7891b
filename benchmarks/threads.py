"""Scaling of a step with the transforms' threads (``SpectralETDSolver(threads=N)``).

Fixed-step ETDRK4 steps (dt = 1, default dealiasing "2") of the Fig. S1 sphere scene
(R/h = 80) at several lmax and of the planar benchmark patch (eta 0.328, kappa 0.025,
Sigma_e 1, dx = 0.5) at several sizes, with 1..N threads for the FFTs / spherical
harmonic transforms (the grid arithmetic and the ETD updates stay on one thread).
Wall-clock ms per step (median of samples); the speed-up is relative to one thread.

Run:  python benchmarks/threads.py [--threads 1 2] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import time

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402
import pde  # noqa: E402

from gsh_pypde import GSHParameters  # noqa: E402
from gsh_pypde.grids import SphereSurfaceGrid  # noqa: E402
from gsh_pypde.pde import GSHPDE  # noqa: E402
from gsh_pypde.solvers import SpectralETDSolver  # noqa: E402

SPHERE = {"gamma0": -0.08, "a": 0.0151, "c": 0.0095, "radius": 80.0}


def cases() -> list[tuple[str, GSHPDE, pde.ScalarField]]:
    rng = np.random.default_rng(1)
    out = []
    eq_s = GSHPDE(GSHParameters.from_coefficients(**SPHERE))
    for lmax in (127, 255):
        grid = SphereSurfaceGrid(radius=SPHERE["radius"], lmax=lmax)
        out.append((f"sphere lmax {lmax}", eq_s, pde.ScalarField.random_normal(grid, 0.1, rng=rng)))
    eq_p = GSHPDE(GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0))
    for n in (128, 256, 512):
        grid = pde.CartesianGrid([[0, 0.5 * n]] * 2, [n, n], periodic=True)
        out.append((f"planar {n}^2", eq_p, pde.ScalarField.random_normal(grid, 0.05, rng=rng)))
    return out


def ms_per_step(eq: GSHPDE, state: pde.ScalarField, threads: int, repeat: int) -> float:
    state = state.copy()
    solver = SpectralETDSolver(eq, adaptive=False, threads=threads)
    stepper = solver.make_stepper(state, dt=1.0)
    t = stepper(state, 0.0, 2.0)  # warm-up
    w0 = time.perf_counter()
    t = stepper(state, t, t + 1.0)
    n = max(2, int(0.3 / max(time.perf_counter() - w0, 1e-6)))
    samples = []
    for _ in range(repeat):
        w0 = time.perf_counter()
        t = stepper(state, t, t + n)
        samples.append((time.perf_counter() - w0) / n)
    return float(np.median(samples)) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"{os.cpu_count()} cores; load average at start {os.getloadavg()}")
    head = f"{'case':<18}" + "".join(f" {f'{n} thr ms':>10}" for n in args.threads)
    head += "".join(f" {f'x{n}':>6}" for n in args.threads[1:])
    print(head)
    print("-" * len(head))
    for name, eq, state in cases():
        times = [ms_per_step(eq, state, n, args.repeat) for n in args.threads]
        line = f"{name:<18}" + "".join(f" {t:>10.2f}" for t in times)
        line += "".join(f" {times[0] / t:>6.2f}" for t in times[1:])
        print(line, flush=True)
    print("(wall ms per fixed ETDRK4 step, dt = 1, dealias 2; xN = speed-up over 1 thread)")


if __name__ == "__main__":
    main()
