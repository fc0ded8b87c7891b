"""Benchmark of the spectral ETD solver on the sphere for the Fig. S1 scene (R/h = 80).

Scene: ``GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, radius=80)``
(b, Gamma1, Gamma2 from Table 1, nu = 0.5) on ``SphereSurfaceGrid(80, lmax)``, random
initial noise of standard deviation 0.1 (seed 1). Tables:

1. ms per step (fixed dt = 1, ETDRK2) vs lmax for dealias "3/2" and "2";
2. the transforms one step performs (counted by wrapping the ``analysis``/``synthesis``/
   ``gradient`` methods of the SHT classes, so the solver's internal transform objects
   are caught), each timed alone on the same grid, plus the time spent inside them
   during the steps, and the overhead ratio step time / transform time (project target
   <= 1.3);
3. time to a formed pattern: adaptive tolerance 1e-4 to t = 3000 (hexagons at R/h = 80)
   at lmax 127 and 111 (= 2 k_c R);
4. Dedalus v3 comparison (only when ``import dedalus`` works; Dedalus is not a dependency):
   ms per step of the same GSH problem (``benchmarks/dedalus_gsh_sphere.py``, RK222,
   dealias 3/2, and 2 = the package's alias-free discretisation) and the wall time at
   matched accuracy (relative L2 error <= 1e-3 at t_end against a converged ETDRK4
   reference of this package, same band-limited initial coefficients for both codes).

One thread everywhere. Timings are the minimum (default; ``--stat median`` for the
median) over short repeated samples after a warm-up: on a shared machine the fastest
sample is the one least disturbed by other jobs. Both wall-clock and CPU (process)
time are shown; ratios are quoted from the same run.

Run (about 5-8 min; Dedalus needs its own venv, see the skip message)::

    python benchmarks/sphere.py                 # all tables
    python benchmarks/sphere.py --big           # adds lmax 511 to table 1
    python benchmarks/sphere.py --tables 1 2    # a subset
    python benchmarks/sphere.py --t-match 200 600
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

# one thread everywhere; must be set before numpy / OpenMP libraries are loaded
for _var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402  (after the thread settings above)

SCENE = {"gamma0": -0.08, "a": 0.0151, "c": 0.0095, "radius": 80.0}
SEED = 1
NOISE_STD = 0.1
ERROR_TARGET = 1e-3
#: statistic of the timing samples (set by --stat) and the length of a step sample
STAT = np.min
SAMPLE_S = 0.05
# step sizes dividing 200 and 600 exactly (fixed-step runs end exactly at t_end)
DT_SCAN = (50.0, 25.0, 10.0, 5.0, 2.5, 1.0, 0.5, 0.25, 0.125)
TOL_SCAN = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6)

DEDALUS_SKIP = (
    "skipped: Dedalus is not installed (it is not a dependency); install it in a separate "
    "venv to compare, e.g. apt-get install -y libopenmpi-dev openmpi-bin libfftw3-dev "
    "libfftw3-mpi-dev; python3 -m venv /work/dedalus-venv; "
    ". /work/dedalus-venv/bin/activate; pip install -e /work/main; "
    "FFTW_PATH=/usr MPI_PATH=/usr/lib/x86_64-linux-gnu/openmpi pip install dedalus"
)


# --------------------------------------------------------------------------- helpers
def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _package_state() -> str:
    """Git commit of the package and whether its files have uncommitted changes."""
    import subprocess

    import gsh_pypde

    root = Path(gsh_pypde.__file__).resolve().parent.parent
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "gsh_pypde"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return str(root)
    return f"{root} (git {head}{', uncommitted changes in gsh_pypde/' if dirty else ''})"


def _dedalus_module():
    """The Dedalus problem module, or None when Dedalus is not importable."""
    try:
        import dedalus  # noqa: F401
    except Exception:  # ImportError, or a broken MPI/FFTW build raising at import
        return None
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import dedalus_gsh_sphere

    dedalus_gsh_sphere._quiet_dedalus()  # Dedalus sets the root logger to INFO
    return dedalus_gsh_sphere


def machine_info(dedalus) -> list[str]:
    import ducc0
    import pde

    from gsh_pypde.grids.sht import available_backends

    try:
        load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "n/a"
    lines = [
        f"package  : gsh_pypde at {_package_state()}",
        f"platform : {platform.platform()} (python {platform.python_version()})",
        f"cpu      : {_cpu_name()}, {os.cpu_count()} cores",
        f"versions : numpy {np.__version__}, ducc0 {ducc0.__version__}, "
        f"py-pde {pde.__version__}, SHT backends {available_backends()}",
        f"dedalus  : {dedalus.dedalus_version() if dedalus else 'not importable'}",
        f"threads  : 1 (OMP/NUMBA/OPENBLAS/MKL_NUM_THREADS = {os.environ['OMP_NUM_THREADS']}, "
        "ducc0 nthreads = 1)",
        f"load avg : {load} at start (1/5/15 min; > 1 means the cores are shared)",
    ]
    return lines


def _measure(func: Callable[[], object], repeats: int, target_s: float = 0.25):
    """Median (wall, cpu) seconds per call of `func` after one warm-up call."""
    t0 = time.perf_counter()
    func()  # warm-up (caches, lazy set-up)
    est = max(time.perf_counter() - t0, 1e-7)
    number = max(1, math.ceil(target_s / est))
    walls, cpus = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        for _ in range(number):
            func()
        walls.append((time.perf_counter() - w0) / number)
        cpus.append((time.process_time() - c0) / number)
    return float(STAT(walls)), float(STAT(cpus))


def _table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    fmt = "  ".join(f"{{:>{w}}}" for w in widths)
    out = [fmt.format(*header), fmt.format(*("-" * w for w in widths))]
    out += [fmt.format(*r) for r in rows]
    return "\n".join(out)


# --------------------------------------------------------------------------- scene
def make_scene(lmax: int):
    """(equation, grid, band-limited initial state) of the Fig. S1 scene."""
    import pde

    from gsh_pypde import GSHParameters
    from gsh_pypde.grids import SphereSurfaceGrid
    from gsh_pypde.pde import GSHPDE

    params = GSHParameters.from_coefficients(**SCENE)
    grid = SphereSurfaceGrid(radius=SCENE["radius"], lmax=lmax)
    eq = GSHPDE(params)
    state = pde.ScalarField.random_normal(grid, std=NOISE_STD, rng=np.random.default_rng(SEED))
    # project onto degrees <= lmax, so that every code starts from the same coefficients
    state.data[...] = grid.sht.synthesis(grid.sht.analysis(state.data))
    return eq, grid, state


def _solver(eq, **kwargs):
    from gsh_pypde.solvers import SpectralETDSolver

    return SpectralETDSolver(eq, **kwargs)


def make_fixed_stepper(eq, state, *, dealias: str, scheme: str = "etdrk2", dt: float = 1.0):
    """A solver and its fixed-step stepper ``stepper(state, t0, t1)`` for `state`."""
    solver = _solver(eq, adaptive=False, dealias=dealias, scheme=scheme)
    return solver, solver.make_stepper(state, dt=dt)


# --------------------------------------------------------------------------- table 1
def time_steps(lmax: int, dealias: str, repeats: int, dt: float = 1.0) -> dict:
    """Median wall/cpu ms per fixed ETDRK2 step (chunks of steps per stepper call)."""
    eq, grid, state = make_scene(lmax)
    solver, stepper = make_fixed_stepper(eq, state, dealias=dealias, dt=dt)
    clock = [0.0]
    stepper(state, 0.0, 2 * dt)  # warm-up: phi coefficients, fine-grid plans
    clock[0] = 2 * dt
    t0 = time.perf_counter()
    stepper(state, clock[0], clock[0] + dt)
    clock[0] += dt
    per_step = time.perf_counter() - t0
    n = max(2, math.ceil(SAMPLE_S / per_step))  # ~SAMPLE_S per sample

    def chunk():
        clock[0] = stepper(state, clock[0], clock[0] + n * dt)

    wall, cpu = _measure(chunk, repeats, target_s=0.0)
    return {
        "lmax": lmax,
        "dealias": dealias,
        "grid": grid.shape,
        "fine": solver.info["fine_shape"],
        "wall_ms": wall / n * 1e3,
        "cpu_ms": cpu / n * 1e3,
        "steps_per_sample": n,
        "solver": solver,
        "stepper": stepper,
        "state": state,
        "clock": clock,
        "dt": dt,
    }


def table_steps(lmaxs: list[int], repeats: int) -> dict:
    print("\n== 1. ms per step: ETDRK2, fixed dt = 1, Fig. S1 scene (R = 80) ==")
    results = {}
    rows = []
    for lmax in lmaxs:
        for dealias in ("3/2", "2"):
            r = time_steps(lmax, dealias, repeats)
            results[(lmax, dealias)] = r
            rows.append(
                [
                    str(lmax),
                    dealias,
                    "x".join(map(str, r["grid"])),
                    "x".join(map(str, r["fine"])),
                    f"{r['wall_ms']:.2f}",
                    f"{r['cpu_ms']:.2f}",
                    str(r["steps_per_sample"]),
                ]
            )
            print(f"   ... lmax {lmax} dealias {dealias}: {r['cpu_ms']:.2f} ms (cpu)", flush=True)
    header = ["lmax", "dealias", "state grid", "product grid", "wall ms", "cpu ms", "steps/sample"]
    print(_table(header, rows))
    print(
        f"({STAT.__name__} of {repeats} samples of about {SAMPLE_S:g} s after warm-up; GL = "
        "Gauss-Legendre product grid)"
    )
    return results


# --------------------------------------------------------------------------- table 2
def _label(sht) -> str:
    return f"{sht.geometry} {sht.nlat}x{sht.nphi} lmax {sht.lmax}"


_KINDS = ("analysis", "synthesis", "gradient")


@contextlib.contextmanager
def _instrumented(hook: Callable):
    """Route every SHT transform call through ``hook(sht, kind, method, args, kwargs)``.

    Patches the backends' library calls (``_analysis``, ``_synthesis``, ``_gradient``
    on the SHT classes, not on instances), which every transform goes through, also
    the solver's internal ones that skip the public methods' argument checks;
    restored on exit.
    """
    from gsh_pypde.grids.sht import SHT

    patched = []
    for cls in {SHT, *SHT._registry.values()}:
        for kind in _KINDS:
            name = f"_{kind}"
            if name not in cls.__dict__:
                continue
            method = cls.__dict__[name]

            def wrapped(self, *args, _kind=kind, _method=method, **kwargs):
                return hook(self, _kind, _method, (self, *args), kwargs)

            patched.append((cls, name, method))
            setattr(cls, name, wrapped)
    try:
        yield
    finally:
        for cls, kind, method in patched:
            setattr(cls, kind, method)


def count_transforms(run: dict) -> dict:
    """Transforms per step, by (SHT label, method), from two chunk lengths."""
    stepper, state, clock, dt = (run[k] for k in ("stepper", "state", "clock", "dt"))
    counts: dict[tuple[str, str], int] = {}
    objects: dict[str, object] = {}

    def count(sht, kind, method, args, kwargs):
        key = (_label(sht), kind)
        counts[key] = counts.get(key, 0) + 1
        objects[key[0]] = sht
        return method(*args, **kwargs)

    totals = []
    with _instrumented(count):
        for n in (2, 6):
            counts.clear()
            clock[0] = stepper(state, clock[0], clock[0] + n * dt)
            totals.append(dict(counts))
    keys = set(totals[0]) | set(totals[1])
    per_step = {k: (totals[1].get(k, 0) - totals[0].get(k, 0)) / 4 for k in keys}
    return {"objects": objects, "per_step": per_step}


def time_in_situ(run: dict, repeats: int) -> dict:
    """Step time and the time spent inside its transform calls, same chunks of steps.

    Returns the statistic (``STAT``) over `repeats` chunks (ms per step) of the step's
    wall and cpu time and of the time inside the SHT calls, and the median of the
    per-chunk ratio step / transforms.
    """
    stepper, state, clock, dt = (run[k] for k in ("stepper", "state", "clock", "dt"))
    n = run["steps_per_sample"]
    acc = [0.0, 0.0]

    def timed(sht, kind, method, args, kwargs):
        w0, c0 = time.perf_counter(), time.process_time()
        result = method(*args, **kwargs)
        acc[1] += time.process_time() - c0
        acc[0] += time.perf_counter() - w0
        return result

    samples = []
    with _instrumented(timed):
        clock[0] = stepper(state, clock[0], clock[0] + dt)  # warm-up
        for _ in range(repeats):
            acc[:] = [0.0, 0.0]
            w0, c0 = time.perf_counter(), time.process_time()
            clock[0] = stepper(state, clock[0], clock[0] + n * dt)
            w, c = time.perf_counter() - w0, time.process_time() - c0
            samples.append((w / n, c / n, acc[0] / n, acc[1] / n, w / acc[0], c / acc[1]))
    arr = np.array(samples)
    med = STAT(arr, axis=0)
    med[4:] = np.median(arr[:, 4:], axis=0)  # ratios: the median of the per-chunk ratios
    keys = ("step_wall", "step_cpu", "sht_wall", "sht_cpu", "ratio_wall", "ratio_cpu")
    return {
        k: float(v) * (1e3 if "ratio" not in k else 1.0) for k, v in zip(keys, med, strict=True)
    }


def time_transform(sht, kind: str, repeats: int, cycle: int = 1) -> tuple[float, float]:
    """(wall, cpu) seconds of the bare library call (preallocated output, no checks).

    ``cycle`` > 1 cycles the calls through that many distinct input and output arrays,
    as a step does (each transform reads what another operation wrote last): from the
    cache level the step's working set lives in, not from the one the repeated call of
    a single array keeps warm (the two differ by 30 % at lmax 255, 3 % at lmax 63).
    """
    rng = np.random.default_rng(0)
    alm = rng.standard_normal(sht.nalm) + 1j * rng.standard_normal(sht.nalm)
    alm[sht.m == 0] = alm[sht.m == 0].real
    alms = [alm.copy() for _ in range(cycle)]
    fs = [sht.synthesis(alm) for _ in range(cycle)]
    if kind == "analysis":
        outs = [np.empty(sht.nalm, dtype=np.complex128) for _ in range(cycle)]
        pairs = list(zip(fs, outs, strict=True))
        method = sht._analysis
    else:
        shape = sht.shape if kind == "synthesis" else (2, *sht.shape)
        pairs = [(a, np.empty(shape)) for a in alms]
        method = sht._synthesis if kind == "synthesis" else sht._gradient

    def calls():
        for x, out in pairs:
            method(x, out)

    wall, cpu = _measure(calls, repeats, target_s=0.1)
    return wall / cycle, cpu / cycle


#: distinct arrays the "cold" transform timing cycles through (about the field-sized
#: buffers a step touches between two calls of one transform)
COLD_CYCLE = 8


def table_transforms(results: dict, repeats: int) -> None:
    print("\n== 2. transforms per step and overhead ratio (target: step <= 1.3 x transforms) ==")
    rows, detail = [], []
    for (lmax, dealias), run in results.items():
        info = count_transforms(run)
        t_wall = t_cpu = t_cold = 0.0
        for (label, kind), n in sorted(info["per_step"].items()):
            if n <= 0:
                continue
            w, c = time_transform(info["objects"][label], kind, repeats)
            c_cold = time_transform(info["objects"][label], kind, repeats, COLD_CYCLE)[1]
            t_wall += n * w
            t_cpu += n * c
            t_cold += n * c_cold
            detail.append(
                [
                    str(lmax),
                    dealias,
                    label,
                    kind,
                    f"{n:g}",
                    f"{w * 1e3:.3f}",
                    f"{c * 1e3:.3f}",
                    f"{c_cold * 1e3:.3f}",
                    f"{100 * n * c / (run['cpu_ms'] * 1e-3):.0f}%",
                ]
            )
        situ = time_in_situ(run, repeats)
        n_tr = sum(n for n in info["per_step"].values() if n > 0)
        rows.append(
            [
                str(lmax),
                dealias,
                f"{n_tr:g}",
                f"{run['cpu_ms']:.2f}",
                f"{t_cpu * 1e3:.2f}",
                f"{run['cpu_ms'] / (t_cpu * 1e3):.2f}",
                f"{run['wall_ms'] / (t_wall * 1e3):.2f}",
                f"{t_cold * 1e3:.2f}",
                f"{run['cpu_ms'] / (t_cold * 1e3):.2f}",
                f"{situ['step_cpu']:.2f}",
                f"{situ['sht_cpu']:.2f}",
                f"{situ['ratio_cpu']:.2f}",
                f"{situ['ratio_wall']:.2f}",
            ]
        )
    header = [
        "transform",
        "kind",
        "calls/step",
        "wall ms",
        "cpu ms",
        "cpu ms cold",
        "share of step (cpu)",
    ]
    print(_table(["lmax", "dealias", *header], detail))
    print(
        "(calls per step from chunks of 2 and 6 steps; each transform timed alone on the "
        "same SHT object as the bare library call, repeated on one array, and cold: "
        f"cycled through {COLD_CYCLE} arrays; share = calls x cpu ms / step cpu ms)"
    )
    print()
    header = [
        "lmax",
        "dealias",
        "SHTs/step",
        "step cpu",
        "SHT alone cpu",
        "ratio cpu",
        "ratio wall",
        "SHT cold cpu",
        "ratio cold",
        "step cpu*",
        "SHT in situ cpu*",
        "ratio cpu*",
        "ratio wall*",
    ]
    print(_table(header, rows))
    print(
        "(ms per step; ratio = step / transforms, target <= 1.3. Left: step of table 1 over "
        "the sum of calls x time alone (one array: warm caches); cold: the same with the "
        "arrays cycled. *: same chunks of steps, time spent inside the transform calls "
        "measured during the steps, median of per-chunk ratios)"
    )


# --------------------------------------------------------------------------- table 3
def table_pattern(lmaxs: list[int], t_end: float = 3000.0) -> None:
    import pde

    print(
        f"\n== 3. time to a formed pattern: adaptive ETDRK2, tolerance 1e-4, dealias 3/2, "
        f"noise std {NOISE_STD} -> t = {t_end:g} =="
    )
    rows = []
    for lmax in lmaxs:
        eq, grid, state = make_scene(lmax)
        solver = _solver(eq, scheme="etdrk2", tolerance=1e-4, dealias="3/2")
        ctrl = pde.Controller(solver, t_range=t_end, tracker=None)
        w0, c0 = time.perf_counter(), time.process_time()
        out = ctrl.run(state)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        d = out.data
        steps = solver.info["steps"]
        rows.append(
            [
                str(lmax),
                str(steps),
                str(solver.info["rejected_steps"]),
                f"{t_end / steps:.2f}",
                f"{wall:.1f}",
                f"{cpu:.1f}",
                f"{cpu / steps * 1e3:.1f}",
                f"{d.max() - d.min():.3f}",
                f"{d.min():.3f}",
                f"{d.max():.3f}",
                f"{d.min() / d.max():.2f}",
            ]
        )
    header = [
        "lmax",
        "steps",
        "rejected",
        "mean dt",
        "wall s",
        "cpu s",
        "cpu ms/step",
        "max-min",
        "u_min",
        "u_max",
        "u_min/u_max",
    ]
    print(_table(header, rows))
    print(
        "(lmax 111 = 2 k_c R; inward hexagons have u_min/u_max near -2, a symmetric "
        "labyrinth near -1)"
    )


# --------------------------------------------------------------------------- table 4
class _Accuracy:
    """Reference solution and error measure for the matched-accuracy comparison."""

    def __init__(self, lmax: int, t_end: float):
        from gsh_pypde.grids.sht import make_sht
        from gsh_pypde.grids.sphere_basis import SphereBasis

        self.lmax, self.t_end = lmax, t_end
        self.eq, self.grid, self.state0 = make_scene(lmax)
        self.basis = SphereBasis.from_grid(self.grid)
        self.c0 = self.basis.forward(self.state0.data)
        # Dedalus' colatitudes are the Gauss-Legendre nodes (ordered from south to north)
        self.gl = make_sht(lmax, nlat=lmax + 2, nphi=2 * (lmax + 1), geometry="GL", backend="ducc0")
        w0, c0 = time.perf_counter(), time.process_time()
        self.ref = self._run_ours(scheme="etdrk4", tolerance=1e-7, dealias="2")[0]
        self.ref_wall, self.ref_cpu = time.perf_counter() - w0, time.process_time() - c0
        self.ref_steps = self._last_steps
        check = self._run_ours(scheme="etdrk4", tolerance=1e-8, dealias="2")[0]
        self.ref_error = self.error(check)

    def _run_ours(
        self,
        *,
        scheme: str = "etdrk2",
        dt: float | None = None,
        tolerance: float = 1e-4,
        dealias: str = "3/2",
    ):
        state = self.state0.copy()
        kw = {"scheme": scheme, "dealias": dealias}  # explicit: package defaults may change
        if dt is None:
            solver = _solver(self.eq, adaptive=True, tolerance=tolerance, **kw)
            stepper = solver.make_stepper(state)
        else:
            solver = _solver(self.eq, adaptive=False, **kw)
            stepper = solver.make_stepper(state, dt=dt)
        w0, c0 = time.perf_counter(), time.process_time()
        stepper(state, 0.0, self.t_end)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        self._last_steps = solver.info["steps"]
        return self.basis.forward(state.data), wall, cpu, solver.info["steps"]

    def error(self, coeffs) -> float:
        return self.basis.norm(coeffs - self.ref) / self.basis.norm(self.ref)

    # -- Dedalus grid <-> coefficients
    def _check_dedalus_grid(self, theta, phi) -> None:
        ok = (
            theta.size == self.gl.nlat
            and phi.size == self.gl.nphi
            and np.allclose(theta[::-1], self.gl.theta, atol=1e-12)
            and np.allclose(phi, self.gl.phi, atol=1e-12)
        )
        if not ok:
            raise RuntimeError("Dedalus' sphere grid is not the expected Gauss-Legendre grid")

    def dedalus_initial(self, theta, phi):
        self._check_dedalus_grid(theta, phi)
        return self.gl.synthesis(self.c0)[::-1]

    def dedalus_coeffs(self, res: dict):
        self._check_dedalus_grid(res["theta"], res["phi"])
        return self.gl.analysis(np.ascontiguousarray(res["u"][::-1]))


def _scan(run_one: Callable[[object], dict], values, target: float) -> tuple[list, dict | None]:
    """Run from the cheapest setting down; stop one setting after the first success.

    Also stops when the error stagnates (less than a 1.5x gain twice in a row): a floor
    set by the spatial discretisation, which a smaller step cannot lower.
    """
    rows, best, stalls = [], None, 0
    for v in values:
        try:
            r = run_one(v)
        except Exception as exc:  # divergence of a too-large step counts as a failure
            r = {"setting": v, "error": math.inf, "note": type(exc).__name__}
        if rows and math.isfinite(r["error"]) and r["error"] > rows[-1]["error"] / 1.5:
            stalls += 1
        else:
            stalls = 0
        rows.append(r)
        if best is not None or stalls >= 2:
            break
        if r["error"] <= target:
            best = r
    return rows, best


def table_dedalus(
    dedalus, lmax: int, t_ends: list[float], repeats: int, big: bool, results: dict
) -> None:
    from gsh_pypde.grids.sht import make_sht

    print("\n== 4. Dedalus v3 comparison: same GSH, RK222, dealias 3/2 ==")
    if dedalus is None:
        print(DEDALUS_SKIP)
        return
    print(f"Dedalus {dedalus.dedalus_version()}, problem in benchmarks/dedalus_gsh_sphere.py")
    # 4a: ms per step
    rows = []
    for L in (63, 127, 255) if big else (63, 127):
        eq, grid, state = make_scene(L)
        c_init = grid.sht.analysis(state.data)
        gl = make_sht(L, nlat=L + 2, nphi=2 * (L + 1), geometry="GL", backend="ducc0")

        def initial(theta, phi, gl=gl, c=c_init):
            return gl.synthesis(c)[::-1]

        res = dedalus.run_dedalus_gsh(
            eq.coefficients, SCENE["radius"], L, initial, t_end=25.0, dt=1.0, warmup_steps=5
        )
        ours = results.get((L, "3/2")) or time_steps(L, "3/2", repeats)
        rows.append(
            [
                str(L),
                f"{res['ms_per_step']:.2f}",
                f"{res['setup_s'] + res['first_step_s']:.2f}",
                f"{ours['wall_ms']:.2f}",
                f"{ours['cpu_ms']:.2f}",
                f"{res['ms_per_step'] / ours['wall_ms']:.1f}",
            ]
        )
    header = [
        "lmax",
        "Dedalus RK222 ms/step",
        "Dedalus setup+1st step s",
        "ours ETDRK2 wall ms",
        "cpu ms",
        "ratio (wall)",
    ]
    print(_table(header, rows))
    print(
        "(Dedalus: median wall ms of 20 steps after 5 warm-up steps, dt = 1; ours: table 1 "
        "method, dealias 3/2. Both: 2 nonlinear evaluations per step.)"
    )
    # 4b: matched accuracy
    for t_end in t_ends:
        _matched_accuracy(dedalus, lmax, t_end)


def _matched_accuracy(dedalus, lmax: int, t_end: float) -> None:
    print(
        f"\n-- 4b. matched accuracy at lmax {lmax}, t_end = {t_end:g}: largest step (or "
        f"loosest tolerance) with relative L2 error <= {ERROR_TARGET:g} --"
    )
    acc = _Accuracy(lmax, t_end)
    print(
        f"reference: this package, ETDRK4 adaptive tolerance 1e-7, dealias 2 (alias-free): "
        f"{acc.ref_steps} steps, {acc.ref_wall:.1f} s; its own error (vs tolerance 1e-8) "
        f"{acc.ref_error:.1e}; |u|_rms(t_end) = "
        f"{acc.basis.norm(acc.ref) / math.sqrt(4 * math.pi):.4f}"
    )

    def ours_fixed(dt):
        c, wall, cpu, steps = acc._run_ours(dt=dt)
        return {"setting": dt, "error": acc.error(c), "wall": wall, "cpu": cpu, "steps": steps}

    def ours_adaptive(tol):
        c, wall, cpu, steps = acc._run_ours(tolerance=tol)
        return {"setting": tol, "error": acc.error(c), "wall": wall, "cpu": cpu, "steps": steps}

    def ours_adaptive4(tol):
        c, wall, cpu, steps = acc._run_ours(scheme="etdrk4", tolerance=tol)
        return {"setting": tol, "error": acc.error(c), "wall": wall, "cpu": cpu, "steps": steps}

    def ded(dt, dealias=1.5):
        res = dedalus.run_dedalus_gsh(
            acc.eq.coefficients,
            SCENE["radius"],
            lmax,
            acc.dedalus_initial,
            t_end=t_end,
            dt=dt,
            dealias=dealias,
        )
        return {
            "setting": dt,
            "error": acc.error(acc.dedalus_coeffs(res)),
            "wall": res["steps_wall_s"],
            "cpu": res["steps_cpu_s"],
            "steps": res["steps"],
            "setup": res["setup_s"],
            "first": res["first_step_s"],
            "ms": res["ms_per_step"],
        }

    dts = [dt for dt in DT_SCAN if dt <= t_end / 4]
    scans = [
        ("ours ETDRK2 fixed dt", *_scan(ours_fixed, dts, ERROR_TARGET)),
        ("ours ETDRK2 adaptive tol", *_scan(ours_adaptive, TOL_SCAN, ERROR_TARGET)),
        ("ours ETDRK4 adaptive tol", *_scan(ours_adaptive4, TOL_SCAN, ERROR_TARGET)),
        ("Dedalus RK222 dealias 3/2", *_scan(ded, dts, ERROR_TARGET)),
        ("Dedalus RK222 dealias 2", *_scan(lambda dt: ded(dt, 2.0), dts, ERROR_TARGET)),
    ]
    rows = []
    for name, runs, best in scans:
        for r in runs:
            if not math.isfinite(r["error"]):
                rows.append([name, f"{r['setting']:g}", "-", "diverged", "-", "-", "-", ""])
                continue
            extra = ""
            if "setup" in r:
                extra = f"setup {r['setup']:.1f} s, 1st step {r['first']:.2f} s"
            rows.append(
                [
                    name,
                    f"{r['setting']:g}",
                    str(r["steps"]),
                    f"{r['error']:.1e}",
                    f"{r['wall']:.2f}",
                    f"{r['cpu']:.2f}",
                    f"{r['cpu'] / t_end * 1e3:.2f}",
                    ("<- best " if r is best else "") + extra,
                ]
            )
    header = ["run", "dt / tol", "steps", "rel L2 err", "wall s", "cpu s", "cpu ms/time", "note"]
    print(_table(header, rows))
    bests = {name: best for name, _, best in scans}
    for ded_name in ("Dedalus RK222 dealias 3/2", "Dedalus RK222 dealias 2"):
        ded_best = bests[ded_name]
        for name in (
            "ours ETDRK2 fixed dt",
            "ours ETDRK2 adaptive tol",
            "ours ETDRK4 adaptive tol",
        ):
            ours = bests[name]
            if ours is None or ded_best is None:
                print(f"{ded_name} vs {name}: no ratio (a scan did not reach {ERROR_TARGET:g})")
                continue
            print(
                f"matched accuracy (err <= {ERROR_TARGET:g}, t_end {t_end:g}): {ded_name} "
                f"{ded_best['wall']:.2f} s wall / {ded_best['cpu']:.2f} s cpu (dt "
                f"{ded_best['setting']:g}, {ded_best['steps']} steps incl. the 1st; + "
                f"{ded_best['setup']:.1f} s setup) vs {name} {ours['wall']:.2f} s / "
                f"{ours['cpu']:.2f} s ({ours['steps']} steps): ratio "
                f"{ded_best['wall'] / ours['wall']:.1f}x wall, "
                f"{ded_best['cpu'] / ours['cpu']:.1f}x cpu; without Dedalus' 1st step "
                f"(matrix factorisation) {ded_best['wall'] - ded_best['first']:.2f} s: "
                f"{(ded_best['wall'] - ded_best['first']) / ours['wall']:.1f}x wall"
            )
    print(
        "(errors against the reference in spectral coefficients, Parseval norm; Dedalus "
        "output analysed on its own Gauss-Legendre grid; wall/cpu of the time stepping "
        "only, excluding problem set-up)"
    )


# --------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--big", action="store_true", help="add lmax 511 to table 1")
    parser.add_argument("--repeat", type=int, default=15, help="timing samples")
    parser.add_argument(
        "--stat", choices=("min", "median"), default="min", help="statistic of the samples"
    )
    parser.add_argument(
        "--tables", type=int, nargs="+", default=[1, 2, 3, 4], help="tables to run (1-4)"
    )
    parser.add_argument(
        "--t-match",
        type=float,
        nargs="+",
        default=[200.0],
        help="t_end of the matched-accuracy comparison (growth phase; default 200)",
    )
    parser.add_argument("--lmax-match", type=int, default=127, help="lmax of table 4b")
    parser.add_argument(
        "--lmax", type=int, nargs="+", default=[63, 127, 255], help="lmax of tables 1-2"
    )
    args = parser.parse_args(argv)
    global STAT
    STAT = np.min if args.stat == "min" else np.median

    dedalus = _dedalus_module() if 4 in args.tables else None
    print("GSH on a sphere, Fig. S1 scene: " + ", ".join(f"{k}={v}" for k, v in SCENE.items()))
    print("\n".join(machine_info(dedalus)))
    t_start = time.perf_counter()

    results = {}
    if 1 in args.tables or 2 in args.tables:
        lmaxs = list(args.lmax) + ([511] if args.big else [])
        results = table_steps(lmaxs, args.repeat)
    if 2 in args.tables:
        table_transforms(results, args.repeat)
    if 3 in args.tables:
        table_pattern([127, 111])
    if 4 in args.tables:
        table_dedalus(dedalus, args.lmax_match, args.t_match, args.repeat, args.big, results)
    print(f"\ntotal benchmark time {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
