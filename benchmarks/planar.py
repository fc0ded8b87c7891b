"""Benchmark: planar GSH patch, spectral ETD solver vs py-pde's built-in solvers.

Scene: eta = 0.328, nu = 0.5, Sigma_e = 1, kappa = 0.025 (so that the symmetry-breaking
terms b, Gamma1, Gamma2 are present), a periodic 128^2 patch with dx = 0.5 (about 18
points per wavelength), started from seeded noise of amplitude 0.05 and run to
t = 1000 (pattern formation and early coarsening).

For each run the table gives the wall time of the stepping (py-pde: the controller's
solver profile, numba compilation listed separately), the number of steps and the
relative L2 error at t_end against a converged reference: the spectral solver with
ETDRK4, tolerance 1e-9 and 2x (alias-free) dealiasing. The py-pde solvers integrate the
finite-difference discretisation (GSHPDE's compiled rate), so their error contains the
O(dx^2) spatial error of the stencil; the difference between two py-pde runs shows their
time-stepping part. "ratio" = (fastest py-pde run) / (this run) for spectral runs whose
error is not larger than the most accurate py-pde run (matched accuracy).

Run:  python benchmarks/planar.py [--t-end 1000] [--budget 300]
Uses one thread. py-pde runs estimated to take longer than --budget seconds are timed to
a shorter t and extrapolated linearly (marked in the output, no error then).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import pde  # noqa: E402

import gsh_pypde.solvers  # noqa: E402, F401  (registers "spectral_etd")
from gsh_pypde.parameters import GSHParameters  # noqa: E402
from gsh_pypde.pde import GSHPDE  # noqa: E402

IMPORT_CODE = """
import time
t0 = time.perf_counter()
import numpy as np, pde, gsh_pypde, gsh_pypde.solvers
from gsh_pypde.pde import GSHPDE
p = gsh_pypde.GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0)
g = pde.CartesianGrid([[0, 64]] * 2, [128, 128], periodic=True)
s = pde.ScalarField(g, 0.01)
GSHPDE(p).solve(s, t_range=1, dt=1, solver="spectral_etd", tracker=None)
print(time.perf_counter() - t0)
"""


def machine_info() -> str:
    import scipy

    return (
        f"platform {platform.platform()}, python {platform.python_version()}, "
        f"CPUs {os.cpu_count()} (affinity {len(os.sched_getaffinity(0))}), "
        f"numpy {np.__version__}, scipy {scipy.__version__}, py-pde {pde.__version__}, "
        f"threads OMP={os.environ['OMP_NUM_THREADS']} NUMBA={os.environ['NUMBA_NUM_THREADS']}"
    )


def rel_error(u: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(u - ref) / np.linalg.norm(ref))


def run_spectral(eq, state, t_end, **kwargs):
    t0 = time.perf_counter()
    res, info = eq.solve(
        state, t_range=t_end, solver="spectral_etd", tracker=None, ret_info=True, **kwargs
    )
    wall = time.perf_counter() - t0
    return res, wall, info["solver"]["steps"], info["solver"].get("rejected_steps", 0)


def run_pypde(eq, state, t_end, solver, dt, budget, **kwargs):
    """Run a py-pde solver; probe first and extrapolate if it would exceed the budget."""
    probe_t = min(10.0, t_end)
    _, info = eq.solve(
        state,
        t_range=probe_t,
        dt=dt,
        solver=solver,
        backend="numba",
        tracker=None,
        ret_info=True,
        **kwargs,
    )
    prof = info["controller"]["profiler"]
    estimate = prof["solver"] * t_end / probe_t
    t_run = t_end if estimate <= budget else max(probe_t, budget / estimate * t_end)
    t0 = time.perf_counter()
    res, info = eq.solve(
        state,
        t_range=t_run,
        dt=dt,
        solver=solver,
        backend="numba",
        tracker=None,
        ret_info=True,
        **kwargs,
    )
    wall = time.perf_counter() - t0
    prof = info["controller"]["profiler"]
    step_time = prof["solver"] * t_end / t_run
    return {
        "res": res if t_run == t_end else None,
        "time": step_time,
        "compile": prof["compilation"],
        "wall": wall,
        "steps": int(info["solver"]["steps"] * t_end / t_run),
        "extrapolated": t_run < t_end,
        "t_run": t_run,
    }


# --------------------------------------------------------------------------- overhead
class _FFTCounter:
    """Stands in for ``scipy.fft`` in :mod:`gsh_pypde.grids.fourier`: counts (and can
    time) every FFT call by kind and shape."""

    def __init__(self, timed: bool = False):
        import scipy.fft

        self._fft, self.timed = scipy.fft, timed
        self.calls: dict[tuple[str, tuple], int] = {}
        self.cpu = 0.0

    def _call(self, kind, x, **kw):
        key = (kind, tuple(np.shape(x)), tuple(kw.get("s") or ()))
        self.calls[key] = self.calls.get(key, 0) + 1
        c0 = time.process_time()
        out = getattr(self._fft, kind)(x, **kw)
        self.cpu += time.process_time() - c0
        return out

    def rfftn(self, x, **kw):
        return self._call("rfftn", x, **kw)

    def irfftn(self, x, **kw):
        return self._call("irfftn", x, **kw)


def _fft_alone_ms(kind: str, shape: tuple, s: tuple) -> float:
    """Median CPU ms of one FFT as the basis calls it (one worker)."""
    import scipy.fft

    rng = np.random.default_rng(0)
    x = rng.standard_normal(shape)
    if kind == "irfftn":
        x = x + 1j * rng.standard_normal(shape)
    func = getattr(scipy.fft, kind)
    kw = {"norm": "forward", "workers": 1}
    if s:
        kw["s"] = s
    func(x, **kw)
    n = 200
    samples = []
    for _ in range(5):
        c0 = time.process_time()
        for _ in range(n):
            func(x, **kw)
        samples.append((time.process_time() - c0) / n)
    return float(np.median(samples)) * 1e3


def overhead_table(sizes=(64, 128), t_end: float = 200.0) -> None:
    """Per-step cost of the spectral solver against the FFTs it performs."""
    import gsh_pypde.grids.fourier as fourier
    from gsh_pypde.solvers import SpectralETDSolver

    params = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0)
    eq = GSHPDE(params)
    rows = []
    for n in sizes:
        for mode in ("fixed dt 1", "adaptive 1e-4"):
            grid = pde.CartesianGrid([[0, n * 0.5]] * 2, [n, n], periodic=True)
            rng = np.random.default_rng(12345)
            state = pde.ScalarField(grid, 0.05 * rng.standard_normal(grid.shape))
            adaptive = mode.startswith("adaptive")
            solver = SpectralETDSolver(eq, adaptive=adaptive, tolerance=1e-4)
            stepper = solver.make_stepper(state, dt=None if adaptive else 1.0)
            stepper(state, 0.0, 10.0)  # warm-up: plans, coefficients, kernels
            counter = _FFTCounter()
            real = fourier.sfft
            fourier.sfft = counter
            try:
                steps0 = solver.info["steps"]
                c0 = time.process_time()
                stepper(state, 10.0, 10.0 + t_end)
                cpu = time.process_time() - c0
            finally:
                fourier.sfft = real
            steps = solver.info["steps"] - steps0
            fft_ms = sum(
                k * _fft_alone_ms(kind, shape, s) for (kind, shape, s), k in counter.calls.items()
            )
            n_fft = sum(counter.calls.values())
            rows.append(
                [
                    f"{n}^2",
                    solver.info["dealias"],
                    mode,
                    str(steps),
                    f"{cpu / steps * 1e3:.3f}",
                    f"{n_fft / steps:.1f}",
                    f"{fft_ms / steps:.3f}",
                    f"{counter.cpu / steps * 1e3:.3f}",
                    f"{cpu * 1e3 / fft_ms:.2f}",
                ]
            )
    header = [
        "patch",
        "dealias",
        "step size",
        "steps",
        "cpu ms/step",
        "FFTs/step",
        "FFT alone ms/step",
        "FFT in situ ms/step",
        "step / FFT",
    ]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    fmt = "  ".join(f"{{:>{w}}}" for w in widths)
    print(f"\nper-step overhead over the FFTs (ETDRK4, defaults, t = 10 -> {10 + t_end:g}):")
    print(fmt.format(*header))
    print(fmt.format(*("-" * w for w in widths)))
    for r in rows:
        print(fmt.format(*r))
    print(
        "(cpu ms/step: process time of the stepper over the run; FFT alone: each call "
        "timed alone with the same shape, times its count; in situ: time inside the FFT "
        "calls during the run; step / FFT = cpu / FFT alone, target <= 2)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=1000.0)
    parser.add_argument("--n", type=int, default=128)
    parser.add_argument("--dx", type=float, default=0.5)
    parser.add_argument("--budget", type=float, default=300.0, help="seconds per py-pde run")
    parser.add_argument(
        "--overhead-only", action="store_true", help="only the per-step overhead table"
    )
    args = parser.parse_args()
    if args.overhead_only:
        print("machine:", machine_info())
        overhead_table()
        return

    print("machine:", machine_info())
    times = []
    for _ in range(2):
        out = subprocess.run(
            [sys.executable, "-c", IMPORT_CODE], capture_output=True, text=True, check=True
        )
        times.append(float(out.stdout.strip().splitlines()[-1]))
    print(
        f"import gsh_pypde -> first spectral step (128^2, subprocess): "
        f"{min(times):.2f} s (best of 2: {', '.join(f'{t:.2f}' for t in times)})"
    )

    params = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0)
    eq = GSHPDE(params)
    n, length = args.n, args.n * args.dx
    grid = pde.CartesianGrid([[0, length]] * 2, [n, n], periodic=True)
    rng = np.random.default_rng(12345)
    state = pde.ScalarField(grid, 0.05 * rng.standard_normal(grid.shape))
    t_end = args.t_end
    print(
        f"scene: eta 0.328, nu 0.5, kappa 0.025, Sigma_e 1; {n}^2 periodic, dx {args.dx}, "
        f"wavelength {params.wavelength:.3f}, t_end {t_end:g}"
    )

    ref, ref_wall, ref_steps, _ = run_spectral(
        eq, state, t_end, scheme="etdrk4", tolerance=1e-9, dealias="2"
    )
    print(
        f"reference: spectral ETDRK4, tol 1e-9, dealias 2: {ref_wall:.1f} s, "
        f"{ref_steps} steps, max|u| {np.max(np.abs(ref.data)):.3f}"
    )

    rows = []
    for scheme, tol, dealias in [
        ("etdrk4", 1e-3, "none"),
        ("etdrk4", 1e-4, "none"),  # the solver's defaults
        ("etdrk4", 1e-4, "3/2"),
        ("etdrk4", 1e-4, "2"),
        ("etdrk4", 1e-6, "none"),
        ("etdrk2", 1e-4, "none"),
        ("etdrk2", 1e-5, "none"),
    ]:
        res, wall, steps, rej = run_spectral(
            eq, state, t_end, scheme=scheme, tolerance=tol, dealias=dealias
        )
        rows.append(
            {
                "name": f"spectral {scheme} tol {tol:g} dealias {dealias}",
                "time": wall,
                "compile": 0.0,
                "steps": steps,
                "error": rel_error(res.data, ref.data),
                "kind": "spectral",
                "note": f"{rej} rej",
            }
        )

    pypde_runs = [
        ("py-pde euler dt 0.02 (fixed)", "euler", 0.02, {"adaptive": False}),
        ("py-pde euler adaptive tol 1e-4", "euler", 1e-3, {"adaptive": True, "tolerance": 1e-4}),
        (
            "py-pde runge-kutta adaptive tol 1e-4",
            "runge-kutta",
            1e-3,
            {"adaptive": True, "tolerance": 1e-4},
        ),
    ]
    pypde_results = []
    for name, solver, dt, kw in pypde_runs:
        try:
            r = run_pypde(eq, state, t_end, solver, dt, args.budget, **kw)
        except Exception as err:  # report, do not hide: a failed solver is a result
            rows.append(
                {
                    "name": name,
                    "time": float("nan"),
                    "compile": float("nan"),
                    "steps": 0,
                    "error": float("nan"),
                    "kind": "pypde",
                    "note": f"failed: {type(err).__name__}: {err}"[:60],
                }
            )
            continue
        err = rel_error(r["res"].data, ref.data) if r["res"] is not None else float("nan")
        note = f"extrapolated from t={r['t_run']:.0f}" if r["extrapolated"] else ""
        rows.append(
            {
                "name": name,
                "time": r["time"],
                "compile": r["compile"],
                "steps": r["steps"],
                "error": err,
                "kind": "pypde",
                "note": note,
            }
        )
        pypde_results.append(r)

    finished = [r for r in rows if r["kind"] == "pypde" and np.isfinite(r["error"])]
    fastest = min(
        (r["time"] for r in rows if r["kind"] == "pypde" and np.isfinite(r["time"])),
        default=float("nan"),
    )
    best_err = min((r["error"] for r in finished), default=float("nan"))

    print()
    header = (
        f"{'run':44s} {'time [s]':>9s} {'compile':>8s} {'steps':>7s} {'rel L2 err':>11s} "
        f"{'ratio':>6s}  note"
    )
    print(header)
    print("-" * len(header))
    for r in rows:
        ratio = ""
        if r["kind"] == "spectral" and np.isfinite(best_err) and r["error"] <= best_err:
            ratio = f"{fastest / r['time']:.0f}x"
        comp = "" if r["kind"] == "spectral" else f"{r['compile']:.1f}"
        print(
            f"{r['name']:44s} {r['time']:9.2f} {comp:>8s} {r['steps']:7d} "
            f"{r['error']:11.2e} {ratio:>6s}  {r['note']}"
        )
    if len(pypde_results) >= 2 and all(p["res"] is not None for p in pypde_results[:2]):
        diff = rel_error(pypde_results[0]["res"].data, pypde_results[1]["res"].data)
        print(
            f"\npy-pde euler fixed vs adaptive (time-stepping part of their error): "
            f"{diff:.2e}; the rest is the finite-difference spatial error"
        )
    print(
        "time = stepping time to t_end (py-pde: controller profile, compile excluded); "
        "ratio = fastest py-pde time / spectral time, shown where the spectral error is "
        "<= the most accurate py-pde error"
    )
    overhead_table()


if __name__ == "__main__":
    main()
