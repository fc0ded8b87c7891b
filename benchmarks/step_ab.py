"""ms per fixed step of one checkout of the package, for comparing commits (A/B).

Uses only the public API that every version since the one-core refactor has
(``GSHPDE``, ``SpectralETDSolver(adaptive=False, scheme, dealias)``, ``make_stepper``),
so the same script times any checkout: ``PYTHONPATH=<checkout> python
benchmarks/step_ab.py``; run the checkouts alternately, twice, in one session. Cases:
the Fig. S1 sphere scene (R/h = 80, ETDRK2, dt = 1) at lmax 63, 127, 255 with dealias
"3/2" and "2", and the planar benchmark patch (eta 0.328, kappa 0.025, Sigma_e 1,
dx = 0.5; ETDRK4, dt = 1) at 64^2 and 128^2 with dealias "none" and "2". Each value is
the minimum CPU time per step over 25 samples of about 0.04 s (the least disturbed
sample on a shared machine). Prints one JSON line.
"""

from __future__ import annotations

import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pde  # noqa: E402

from gsh_pypde import GSHParameters  # noqa: E402
from gsh_pypde.grids import SphereSurfaceGrid  # noqa: E402
from gsh_pypde.pde import GSHPDE  # noqa: E402
from gsh_pypde.solvers import SpectralETDSolver  # noqa: E402


def ms_per_step(eq, state, **kw) -> float:
    s = state.copy()
    solver = SpectralETDSolver(eq, adaptive=False, **kw)
    stepper = solver.make_stepper(s, dt=1.0)
    t = stepper(s, 0, 3.0)
    c0 = time.process_time()
    t = stepper(s, t, t + 2)
    per = (time.process_time() - c0) / 2
    n = max(2, int(0.04 / max(per, 1e-6)))
    best = 1e9
    for _ in range(25):
        c0 = time.process_time()
        t = stepper(s, t, t + n)
        best = min(best, (time.process_time() - c0) / n)
    return best * 1e3


def main() -> None:
    out = {}
    eq = GSHPDE(GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, radius=80.0))
    for lmax in (63, 127, 255):
        grid = SphereSurfaceGrid(radius=80.0, lmax=lmax)
        state = pde.ScalarField.random_normal(grid, std=0.1, rng=np.random.default_rng(1))
        state.data[...] = grid.sht.synthesis(grid.sht.analysis(state.data))
        for dealias in ("3/2", "2"):
            out[f"sphere {lmax} {dealias}"] = ms_per_step(
                eq, state, scheme="etdrk2", dealias=dealias
            )
    eqp = GSHPDE(GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0))
    for n in (64, 128):
        grid = pde.CartesianGrid([[0, 0.5 * n]] * 2, [n, n], periodic=True)
        state = pde.ScalarField(
            grid, 0.05 * np.random.default_rng(12345).standard_normal(grid.shape)
        )
        for dealias in ("none", "2"):
            out[f"planar {n} {dealias}"] = ms_per_step(eqp, state, scheme="etdrk4", dealias=dealias)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
