"""Benchmark of the GSH on triangle meshes against its targets.

Tables (each prints the machine, the load and the settings):

1. ``--accuracy``: accuracy against cost for the SI Fig. S1 scene (sphere R = 80,
   gamma0 = -0.08, a = 0.0151, c = 0.0095, nu = 0.5; Table 1 b, Gamma1, Gamma2 on the
   spectral sphere, their curvature-tensor form and b of SI Eq. 33c on the mesh). The
   same band-limited start (std 0.1, degrees l <= 70, the pattern's degree is
   k_c R = 55) evolves to ``--t-end`` (default 1000: growth and saturation) on
   icospheres of 6, 8 and 12 vertices per wavelength and on the spectral sphere (lmax
   2.5 k_c R = 139, the standard preset), all at tolerance 1e-4. Errors against the
   spectral sphere at tolerance 1e-6: relative L2 error of u at the mesh's vertices
   (spectral interpolation), relative error of the energy density; cost: wall and CPU
   seconds per unit of simulated time, steps, factorisations, peak memory (each case in
   a child process).
2. ``--step``: one IMEX ARS(2,2,2) step at fixed dt on the 50,412-vertex icosphere
   (the default scheme and the solver's fixed-step path, no error estimate), with its
   parts: the nonlinear rate (compiled face loop, numpy path), the sparse linear
   operator, one solve (CHOLMOD supernodal and simplicial, SuperLU), factorisation
   times. Target: under 50 ms per step.
3. ``--torus``: a formed pattern on the paper's torus mesh size (R1 80, R2 16, 6
   vertices per wavelength: 26,546 vertices; SI Fig. S2 coefficients, a = ``--a``,
   default 0.007, noise std 0.01) with the package's run path: one run to
   ``--torus-t-end`` (default 20000), wall and CPU time and the regional morphology at
   t = 2000, 6000 (a tracker) and at the end. Target: a formed pattern in under 5
   minutes.
4. ``--memory``: bytes per vertex of the grid's arrays, the model's face tensors, the
   linear operator and one Cholesky factor, and the tracemalloc peak of building the
   mesh and the model and taking 20 fixed steps, at 10,242 / 50,412 / 163,842 vertices
   (child processes).
5. ``--resolution``: the Laplacian eigenvalue error against vertices per wavelength,
   behind ``gsh_pypde.grids.mesh.MIN_VERTICES_PER_WAVELENGTH``.

One thread. Wall clock and CPU time (``time.process_time``) are both given: the machine
may be shared, and on a loaded machine the CPU time is the better measure of the code.

Run (measured: --step and --memory about 1.5 minutes, --accuracy 12 minutes, --torus
3 minutes; results in benchmarks/results/mesh_ops.txt)::

    python benchmarks/mesh_ops.py --step --memory --accuracy --torus
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable

for _var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import pde  # noqa: E402
import scipy  # noqa: E402
import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402

import gsh_pypde.solvers  # noqa: E402,F401  (registers "spectral_etd")
from gsh_pypde import GSHParameters  # noqa: E402
from gsh_pypde.grids import MeshBasis, SphereSurfaceGrid  # noqa: E402
from gsh_pypde.grids import mesh as gm  # noqa: E402
from gsh_pypde.pde import GSHPDE  # noqa: E402
from gsh_pypde.solvers import SpectralETDSolver  # noqa: E402
from gsh_pypde.solvers.imex import IMEXARS222  # noqa: E402

FIG_S1 = {"gamma0": -0.08, "a": 0.0151, "c": 0.0095, "nu": 0.5}
R_S1 = 80.0
START_LMAX = 70


def machine() -> str:
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as fp:
            cpu = next(line.split(":", 1)[1].strip() for line in fp if "model name" in line)
    except (OSError, StopIteration):
        pass
    try:
        import sksparse

        chol = f"scikit-sparse {sksparse.__version__}"
    except ImportError:
        chol = "no scikit-sparse (SuperLU)"
    return (
        f"machine: {cpu}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; Python "
        f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"{chol}; OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}"
    )


def timed(fn: Callable[[], object], repeat: int = 10) -> tuple[float, float]:
    """Median (CPU ms, wall ms) of `repeat` calls after one warm-up call."""
    fn()
    cpu, wall = [], []
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return 1e3 * float(np.median(cpu)), 1e3 * float(np.median(wall))


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def child(args: list[str]) -> dict:
    """Run this script with `args` in a child process; its last stdout line is JSON."""
    proc = subprocess.run(
        [sys.executable, __file__, *args], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-3000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------- 1. accuracy
def start_field() -> tuple[SphereSurfaceGrid, np.ndarray]:
    """The band-limited start: seeded noise projected on degrees l <= START_LMAX."""
    low = SphereSurfaceGrid(radius=R_S1, lmax=START_LMAX)
    noise = np.random.default_rng(7).normal(size=low.shape)
    data = low.resample(noise, low)
    data *= 0.1 / np.sqrt(np.mean(data**2))
    return low, data


def run_case(kind: str, resolution: float, tol: float, t_end: float) -> dict:
    """One case of table 1 (in a child process): final state saved to a .npy file."""
    low, data = start_field()
    if kind == "sphere":
        params = GSHParameters.from_coefficients(**FIG_S1, radius=R_S1)
        grid = SphereSurfaceGrid(radius=R_S1, lmax=int(resolution))
        th, ph = np.meshgrid(*grid.axes_coords, indexing="ij")
        eq = GSHPDE(params)
        u0 = low.interpolate_spectral(data, np.stack([th, ph], -1))
        size = int(np.prod(grid.shape))
    else:
        params = GSHParameters.from_coefficients(**FIG_S1)
        grid = gm.icosphere(R_S1, wavelength=params.wavelength, vertices_per_wavelength=resolution)
        v = grid.vertices
        theta = np.arccos(np.clip(v[:, 2] / R_S1, -1, 1))
        phi = np.mod(np.arctan2(v[:, 1], v[:, 0]), 2 * np.pi)
        eq = GSHPDE(params, local_b=True)
        u0 = low.interpolate_spectral(data, np.stack([theta, phi], -1))
        size = grid.num_vertices
    solver = SpectralETDSolver(eq, tolerance=tol)
    c0, w0 = time.process_time(), time.perf_counter()
    res = pde.Controller(solver, t_range=t_end, tracker=None).run(pde.ScalarField(grid, u0))
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    path = f"/tmp/gsh_mesh_bench_{kind}_{resolution:g}_{tol:g}.npy"
    np.save(path, res.data)
    scheme = getattr(solver, "scheme_object", None)
    return {
        "kind": kind,
        "resolution": resolution,
        "size": size,
        "steps": solver.info["steps"],
        "factorizations": getattr(scheme, "factorizations", None),
        "cpu_s": cpu,
        "wall_s": wall,
        "energy_density": eq.energy(res) / grid.volume,
        "path": path,
        "peak_mb": peak_rss_mb(),
    }


def table_accuracy(t_end: float) -> None:
    params = GSHParameters.from_coefficients(**FIG_S1)
    lmax = int(np.ceil(2.5 * params.k_c * R_S1))
    ref = child(["--case", "sphere", str(lmax), "1e-6", str(t_end)])
    sgrid = SphereSurfaceGrid(radius=R_S1, lmax=lmax)
    u_ref = np.load(ref["path"])
    print(f"\n1. Fig. S1 scene, t = 0 .. {t_end:g} from the same band-limited start; errors")
    print("   against the spectral sphere at tolerance 1e-6 (lmax = 2.5 k_c R); tolerance 1e-4")
    print(
        f"{'grid':>22} {'N':>8} {'steps':>6} {'fact':>5} {'CPU s':>7} {'wall s':>7} "
        f"{'CPU s/t':>8} {'peak MB':>8} {'L2 err u':>9} {'err F/A':>9}"
    )
    cases = [("sphere", float(lmax))] + [("mesh", v) for v in (6.0, 8.0, 12.0)]
    for kind, res in cases:
        r = child(["--case", kind, str(res), "1e-4", str(t_end)])
        u = np.load(r["path"])
        if kind == "sphere":
            err = np.sqrt(sgrid.integrate((u - u_ref) ** 2) / sgrid.integrate(u_ref**2))
            name = f"spectral lmax {lmax}"
        else:
            grid = gm.icosphere(R_S1, wavelength=params.wavelength, vertices_per_wavelength=res)
            v = grid.vertices
            pts = np.stack(
                [np.arccos(np.clip(v[:, 2] / R_S1, -1, 1)), np.arctan2(v[:, 1], v[:, 0])], -1
            )
            ref_v = sgrid.interpolate_spectral(u_ref, pts)
            m = grid.vertex_weights
            err = np.sqrt(np.dot(m, (u - ref_v) ** 2) / np.dot(m, ref_v**2))
            name = f"mesh {res:g} vert./wavelength"
        e_err = abs(r["energy_density"] - ref["energy_density"]) / abs(ref["energy_density"])
        print(
            f"{name:>22} {r['size']:8d} {r['steps']:6d} {str(r['factorizations'] or '-'):>5} "
            f"{r['cpu_s']:7.1f} {r['wall_s']:7.1f} {r['cpu_s'] / t_end:8.4f} "
            f"{r['peak_mb']:8.0f} {err:9.2e} {e_err:9.2e}"
        )


# ---------------------------------------------------------------------- 2. one step
def table_step() -> None:
    grid = gm.icosphere(R_S1, frequency=71)
    params = GSHParameters.from_coefficients(**FIG_S1)
    eq = GSHPDE(params, local_b=True)
    basis = MeshBasis(grid)
    nonlinear = eq.make_nonlinear(basis)
    lin = eq.linear_rates(basis)
    sigma = params.gamma0**2 / (4 * params.gamma2) - params.a
    scheme = IMEXARS222(lin, nonlinear, mass=basis.mass, sigma_max=sigma)
    scheme.error_estimate = False  # as the solver's fixed-step path
    u = np.random.default_rng(0).normal(scale=0.5, size=grid.num_vertices)
    c0 = time.process_time()
    scheme.coefficients(1.0)
    t_factor = time.process_time() - c0
    print(f"\n2. one step at fixed dt = 1 on {grid.num_vertices} vertices (ms: CPU, wall)")
    rows = [("IMEX ARS(2,2,2) step (default)", timed(lambda: scheme.step(u, 1.0)))]
    rows.append(("nonlinear rate, compiled loop", timed(lambda: nonlinear(u))))
    grid.compiled_kernels = False
    rows.append(("nonlinear rate, numpy path", timed(lambda: nonlinear(u))))
    grid.compiled_kernels = True
    rows.append(("linear operator A u", timed(lambda: lin @ u)))
    mat = sp.csc_matrix(sp.diags(basis.mass) @ (sp.identity(len(u)) - scheme.GAMMA * lin))
    mat = sp.csc_matrix(0.5 * (mat + mat.T))
    factors = {}
    try:
        from sksparse.cholmod import cholesky

        for mode in ("supernodal", "simplicial"):
            c0 = time.process_time()
            factors[f"CHOLMOD {mode}"] = (cholesky(mat, mode=mode), time.process_time() - c0)
    except ImportError:
        pass
    c0 = time.process_time()
    lu = spla.splu(
        mat, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
    )
    factors["SuperLU (MMD, symmetric)"] = (lu.solve, time.process_time() - c0)
    for name, (solve, t_fac) in factors.items():
        rows.append((f"solve, {name} (factor {t_fac:.2f} s CPU)", timed(lambda s=solve: s(u))))
    for name, (cpu, wall) in rows:
        print(f"   {name:<48} {cpu:8.2f} {wall:8.2f}")
    print(f"   (the scheme's own factorisation: {t_factor:.2f} s CPU)")


# ---------------------------------------------------------------------- 3. torus
TORUS_CHECKPOINTS = (2000.0, 6000.0)


def _morphology_text(regions: dict) -> str:
    return "; ".join(
        f"{k}: {r['label']} (dimples {r['dimple_area_fraction']:.2f}, coherence "
        f"{r['stripe_coherence']:.2f})"
        for k, r in regions.items()
    )


def table_torus(a: float, t_end: float) -> None:
    """One run of the package's run path to `t_end`; wall/CPU time and the morphology at
    the checkpoints (a tracker there) and at the end."""
    from gsh_pypde.morphology import analyze
    from gsh_pypde.workflows import RunConfig, run_scene

    scene = {"gamma0": -0.079, "c": 0.075, "nu": 0.5, "a": a}
    params = GSHParameters.from_coefficients(**scene)
    print(f"\n3. SI Fig. S2 torus as a mesh (R1 80, R2 16, 6 vertices per wavelength), a = {a:g},")
    print("   noise 0.01, one run with `run_scene` (tolerance 1e-4), times since its start")
    print(f"{'t':>7} {'CPU s':>7} {'wall s':>7}  morphology")
    c0, w0 = time.process_time(), time.perf_counter()
    rows = []

    def checkpoint(state, t):
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        regions = analyze(state, wavelength=params.wavelength).regions
        rows.append((t, cpu, wall, _morphology_text(regions)))

    config = RunConfig(
        geometry="torus-mesh",
        scene=scene,
        t_end=t_end,
        steady_rtol=0.0,
        vertices_per_wavelength=6.0,
    )
    tracker = pde.CallbackTracker(checkpoint, interrupts=list(TORUS_CHECKPOINTS))
    res = run_scene(config, trackers=[tracker])
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    s = res.summary
    for t, c, w, text in rows:
        if t < t_end:
            print(f"{t:7.0f} {c:7.1f} {w:7.1f}  {text}")
    print(f"{t_end:7.0f} {cpu:7.1f} {wall:7.1f}  {_morphology_text(s['morphology']['regions'])}")
    print(
        f"   {s['resolution']['num_vertices']} vertices, {s['steps']} steps, "
        f"{s['solver'].get('factorizations', '?')} factorisations; status {s['status']}"
    )


# ---------------------------------------------------------------------- 4. memory
def nbytes(obj) -> int:
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if sp.issparse(obj):
        obj = obj.tocsr()
        return obj.data.nbytes + obj.indices.nbytes + obj.indptr.nbytes
    if isinstance(obj, (tuple, list)):
        return sum(nbytes(x) for x in obj)
    if isinstance(obj, dict):
        return sum(nbytes(x) for x in obj.values())
    return 0


def memory_case(freq: int) -> dict:
    """Peak memory of 20 fixed steps (in a child process) and the arrays' bytes."""
    params = GSHParameters.from_coefficients(**FIG_S1)
    tracemalloc.start()
    grid = gm.icosphere(R_S1, frequency=freq)
    eq = GSHPDE(params, local_b=True)
    u0 = pde.ScalarField(grid, np.random.default_rng(0).normal(scale=0.1, size=grid.num_vertices))
    eq.solve(u0, t_range=20, dt=1.0, solver="spectral_etd", tracker=None)
    traced_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    keys = (
        "vertices faces face_areas face_normals face_gradients corner_areas vertex_weights "
        "stiffness laplacian curvature face_curvature"
    ).split()
    grid_b = sum(nbytes(getattr(grid, k)) for k in keys) + nbytes(grid._kernel_arrays)
    model_b = nbytes([list(grid._face_operators), eq.tensors(grid)])
    basis = MeshBasis(grid)
    lin = eq.linear_rates(basis)
    lin_b = nbytes(lin)
    mat = sp.diags(basis.mass) @ (sp.identity(grid.num_vertices) - IMEXARS222.GAMMA * lin)
    mat = sp.csc_matrix(0.5 * (mat + mat.T))
    try:
        from sksparse.cholmod import cholesky

        # CHOLMOD's simplicial L: 8-byte values and 4-byte row indices per non-zero
        factor_b = 12 * cholesky(mat, mode="simplicial").L().nnz
    except ImportError:
        lu = spla.splu(mat, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0)
        factor_b = 12 * (lu.L.nnz + lu.U.nnz)
    return {
        "n": grid.num_vertices,
        "grid": grid_b,
        "model": model_b,
        "linear": lin_b,
        "factor": factor_b,
        "peak_mb": peak_rss_mb(),
        "traced_peak": traced_peak,
    }


def table_memory() -> None:
    print("\n4. memory, icosphere (bytes per vertex): the arrays of the grid, of the model's")
    print("   face tensors, of the sparse linear operator A and of one Cholesky factor of the")
    print("   implicit matrix (CHOLMOD simplicial, 12 bytes per non-zero of L); 'traced': the")
    print("   peak of Python/numpy allocations (tracemalloc) while building the mesh and model")
    print("   and taking 20 fixed steps (temporaries included, CHOLMOD's own C memory not), plus")
    print("   the factor; peak RSS of the child process (imports and numba compilation included)")
    print(
        f"{'N':>7} {'grid':>6} {'model':>6} {'A':>5} {'factor':>7} {'sum':>6} "
        f"{'traced+factor':>13} {'peak RSS MB':>11}"
    )
    for freq in (32, 71, 128):
        r = child(["--memory-case", str(freq)])
        n = r["n"]
        total = r["grid"] + r["model"] + r["linear"] + r["factor"]
        print(
            f"{n:7d} {r['grid'] / n:6.0f} {r['model'] / n:6.0f} {r['linear'] / n:5.0f} "
            f"{r['factor'] / n:7.0f} {total / n:6.0f} {(r['traced_peak'] + r['factor']) / n:13.0f} "
            f"{r['peak_mb']:11.0f}"
        )


# ---------------------------------------------------------------------- 5. resolution
def table_resolution() -> None:
    import scipy.linalg as sl

    print("\n5. Laplacian eigenvalues on icospheres (Voronoi weights): mean relative error of")
    print("   each degree l against vertices per wavelength vpw = 2 pi / (k h), k^2 = l(l+1)/R^2")
    print(f"{'N':>6} {'l':>3} {'vpw':>6} {'k h':>6} {'rel. error':>11} {'/ (k h)^2':>10}")
    for freq in (12, 16):
        grid = gm.icosphere(1.0, frequency=freq)
        w = np.sort(
            sl.eigh(grid.stiffness.toarray(), np.diag(grid.vertex_weights), eigvals_only=True)
        )
        h = grid.mean_edge_length
        for l in range(4, 41, 4):
            if (l + 1) ** 2 > w.size:
                break
            exact = l * (l + 1)
            rel = (w[l * l : (l + 1) ** 2].mean() - exact) / exact
            kh = np.sqrt(exact) * h
            print(
                f"{grid.num_vertices:6d} {l:3d} {2 * np.pi / kh:6.2f} {kh:6.3f} {rel:11.4f} "
                f"{rel / kh**2:10.3f}"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--accuracy", action="store_true", help="table 1")
    parser.add_argument("--t-end", type=float, default=1000.0, help="table 1's end time")
    parser.add_argument("--step", action="store_true", help="table 2")
    parser.add_argument("--torus", action="store_true", help="table 3")
    parser.add_argument("--a", type=float, default=0.007, help="table 3's a")
    parser.add_argument("--torus-t-end", type=float, default=20000.0, help="table 3's end")
    parser.add_argument("--memory", action="store_true", help="table 4")
    parser.add_argument("--resolution", action="store_true", help="table 5")
    parser.add_argument("--case", nargs=4, help=argparse.SUPPRESS)
    parser.add_argument("--memory-case", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.case:
        kind, res, tol, t_end = args.case
        print(json.dumps(run_case(kind, float(res), float(tol), float(t_end))))
        return
    if args.memory_case:
        print(json.dumps(memory_case(args.memory_case)))
        return
    print(machine())
    print(f"Fig. S1 coefficients {FIG_S1}, R = {R_S1:g}")
    if args.accuracy:
        table_accuracy(args.t_end)
    if args.step:
        table_step()
    if args.torus:
        table_torus(args.a, args.torus_t_end)
    if args.memory:
        table_memory()
    if args.resolution:
        table_resolution()


if __name__ == "__main__":
    main()
