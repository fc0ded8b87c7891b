"""Benchmark of the triangle-mesh operators and of sparse solvers for the implicit step.

Meshes: icospheres of radius 80 (frequency 32, 64, 71: 10,242, 40,962 and 50,412
vertices) and ellipsoids (80, 70, 60) of the same frequencies. Coefficients
gamma0 = -0.08, gamma2 = 1/12, a = 0.015, c = 0.0095, b from SI Eq. 33c (local), nu = 0.5.

Tables:

1. assembly: mesh generation and checks (``MeshGrid``), stiffness + Laplacian, curvature
   (analytic; Rusinkiewicz estimate), the GSH set-up (the model on a ``MeshBasis``), the
   sparse linear operator;
2. one evaluation of the nonlinear rate (the model's numpy path on the mesh), the
   full rate and the energy;
3. the implicit-step matrix ``S = m + dt (g2 K m^-1 K + g0 K + a m)`` (dt = 1, lumped m):
   factorisation and one solve with scipy's ``splu`` for several ``permc_spec`` (SuperLU
   with symmetric mode and no pivoting where marked ``sym``) and with CHOLMOD
   (scikit-sparse 0.4.16, if importable), and the factor's non-zeros; and conjugate
   gradients preconditioned by the lumped mass (no factorisation; relative residual
   1e-10 from a zero start);
4. memory per vertex: bytes of the arrays the grid and the GSH model keep, and of the
   factors;
5. (``--resolution``) the Laplacian eigenvalue error against vertices per wavelength,
   behind ``gsh_pypde.grids.mesh.MIN_VERTICES_PER_WAVELENGTH``;
6. (``--steps N``) N semi-implicit Euler steps on the 50,412-vertex icosphere (CHOLMOD,
   else SuperLU): ms per step and whether the energy ever rose.

One thread. Medians of repeats after a warm-up, wall clock; the machine may be shared,
so compare within one run.

Run (about 3-6 min)::

    python benchmarks/mesh_ops.py                  # tables 1-4
    python benchmarks/mesh_ops.py --resolution     # table 5 only
    python benchmarks/mesh_ops.py --slow-orderings # adds MMD orderings to table 3
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable

for _var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.sparse as sp  # noqa: E402
from scipy.sparse.linalg import LinearOperator, cg, splu  # noqa: E402

from gsh_pypde import GSHParameters  # noqa: E402
from gsh_pypde.grids import MeshBasis  # noqa: E402
from gsh_pypde.grids import mesh as gm  # noqa: E402
from gsh_pypde.pde import GSHPDE  # noqa: E402


class MeshModel:
    """The package's one model on a mesh, with the pieces this benchmark times."""

    def __init__(self, grid, **coef):
        self.grid = grid
        params = GSHParameters.from_coefficients(**coef, nu=0.5)
        self.eq = GSHPDE(params, local_b=True)
        self.basis = MeshBasis(grid)
        self.wavelength = params.wavelength
        self.nonlinear_rate = self.eq.make_nonlinear(self.basis)
        self.energy = self.eq.make_energy(self.basis)
        self._lin = None

    def linear_operator(self):
        self._lin = self.eq.linear_rates(self.basis)
        return self._lin

    def linear_rate(self, u):
        return (self._lin if self._lin is not None else self.linear_operator()) @ u

    def rate(self, u):
        return self.linear_rate(u) + self.nonlinear_rate(u)

    def implicit_matrix(self, dt):
        """M (I - dt A): the matrix of an implicit Euler step (symmetric)."""
        m = sp.diags(self.grid.vertex_weights)
        A = self.linear_operator()
        S = m @ (sp.identity(A.shape[0]) - dt * A)
        return sp.csc_matrix(0.5 * (S + S.T))


COEF = {"gamma0": -0.08, "a": 0.015, "c": 0.0095, "gamma2": 1.0 / 12.0}
FREQS = (32, 64, 71)
DT = 1.0


def median_time(fn: Callable[[], object], repeat: int = 5) -> float:
    """Median wall time in s after one warm-up call."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def once(fn: Callable[[], object]) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def machine() -> str:
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as fp:
            cpu = next(line.split(":", 1)[1].strip() for line in fp if "model name" in line)
    except (OSError, StopIteration):
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",)
    return (
        f"machine: {cpu}, {os.cpu_count()} cores, load {load[0]:.2f}; Python "
        f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}; "
        f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}"
    )


def build(kind: str, freq: int, curvature: str = "analytic") -> gm.MeshGrid:
    if kind == "icosphere":
        return gm.icosphere(80.0, frequency=freq, curvature=curvature)
    return gm.ellipsoid(80.0, 70.0, 60.0, frequency=freq, curvature=curvature)


def table_assembly(kind: str) -> list[dict]:
    rows = []
    for freq in FREQS:
        t_mesh, grid = once(lambda f=freq: build(kind, f))
        t_ops, _ = once(lambda g=grid: (g.stiffness, g.laplacian))
        t_curv, _ = once(lambda g=grid: g.face_curvature)
        est = gm.MeshGrid(grid.vertices, grid.faces)
        t_est, _ = once(lambda g=est: g.curvature)
        t_gsh, model = once(lambda g=grid: MeshModel(g, **COEF))
        t_lin, _ = once(model.linear_operator)
        rows.append(
            {
                "grid": grid,
                "model": model,
                "mesh": t_mesh,
                "K,L": t_ops,
                "curv": t_curv,
                "estimate": t_est,
                "gsh": t_gsh,
                "A": t_lin,
            }
        )
    print(f"\n1. assembly, {kind} (s, one call each)")
    print(
        f"{'N':>7} {'vpw':>5} {'mesh+checks':>12} {'K, L':>7} {'curv':>7} {'estimate':>9} "
        f"{'model':>8} {'A=lin.op':>9}"
    )
    for r in rows:
        vpw = r["grid"].vertices_per_wavelength(r["model"].wavelength)
        print(
            f"{r['grid'].num_vertices:7d} {vpw:5.2f} {r['mesh']:12.3f} {r['K,L']:7.3f} "
            f"{r['curv']:7.3f} {r['estimate']:9.3f} {r['gsh']:8.3f} {r['A']:9.3f}"
        )
    return rows


def table_rates(rows: list[dict], kind: str) -> None:
    print(f"\n2. one evaluation, {kind} (ms, median of 20)")
    print(f"{'N':>7} {'nonlinear':>10} {'rate':>7} {'linear':>7} {'energy':>7}")
    rng = np.random.default_rng(1)
    for r in rows:
        grid, model = r["grid"], r["model"]
        u = rng.normal(scale=0.5, size=grid.num_vertices)
        ms = [
            1e3 * median_time(lambda f=f, u=u: f(u), repeat=20)
            for f in (model.nonlinear_rate, model.rate, model.linear_rate, model.energy)
        ]
        print(f"{grid.num_vertices:7d} {ms[0]:10.2f} {ms[1]:7.2f} {ms[2]:7.2f} {ms[3]:7.2f}")


def splu_variants(slow: bool) -> list[tuple[str, dict]]:
    sym = {"diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}}
    out = [
        ("splu COLAMD", {"permc_spec": "COLAMD"}),
        ("splu MMD_AT_PLUS_A sym", {"permc_spec": "MMD_AT_PLUS_A", **sym}),
        ("splu COLAMD sym", {"permc_spec": "COLAMD", **sym}),
    ]
    if slow:
        out += [
            ("splu MMD_AT_PLUS_A", {"permc_spec": "MMD_AT_PLUS_A"}),
            ("splu MMD_ATA", {"permc_spec": "MMD_ATA"}),
        ]
    return out


def cholmod():
    try:
        from sksparse.cholmod import cholesky
    except ImportError:
        return None
    return cholesky


def cg_solve(S, weights, rhs, rtol: float = 1e-10) -> tuple[float, int, float]:
    """Conjugate gradients with the lumped mass as preconditioner: (s, iterations, residual)."""
    count = [0]

    def callback(_):
        count[0] += 1

    prec = LinearOperator(S.shape, matvec=lambda x: x / weights)
    t0 = time.perf_counter()
    x, _ = cg(S, rhs, rtol=rtol, M=prec, callback=callback)
    elapsed = time.perf_counter() - t0
    return elapsed, count[0], float(np.linalg.norm(S @ x - rhs) / np.linalg.norm(rhs))


def table_solvers(rows: list[dict], kind: str, slow: bool) -> dict:
    print(f"\n3. S = m + dt (g2 K m^-1 K + g0 K + a m), dt = {DT}, {kind}")
    print(
        f"{'N':>7} {'nnz(S)':>9} {'solver':>24} {'factor s':>9} {'solve ms':>9} "
        f"{'nnz(factor)':>12} {'residual':>9}"
    )
    chol = cholmod()
    factor_bytes = {}
    for r in rows:
        grid, model = r["grid"], r["model"]
        S = model.implicit_matrix(DT)
        rhs = np.random.default_rng(2).normal(size=grid.num_vertices)
        variants = list(splu_variants(slow))
        for name, kw in variants:
            t_fac, lu = once(lambda kw=kw, S=S: splu(S, **kw))
            t_sol = median_time(lambda lu=lu, rhs=rhs: lu.solve(rhs))
            nnz = lu.L.nnz + lu.U.nnz
            res = np.linalg.norm(S @ lu.solve(rhs) - rhs) / np.linalg.norm(rhs)
            factor_bytes[(grid.num_vertices, name)] = 12 * nnz
            print(
                f"{grid.num_vertices:7d} {S.nnz:9d} {name:>24} {t_fac:9.2f} {1e3 * t_sol:9.1f} "
                f"{nnz:12d} {res:9.1e}"
            )
        t_cg, its, res = cg_solve(S, grid.vertex_weights, rhs)
        print(
            f"{grid.num_vertices:7d} {S.nnz:9d} {'CG, m-preconditioned':>24} {'-':>9} "
            f"{1e3 * t_cg:9.1f} {its:>8d} its {res:9.1e}"
        )
        if chol is None:
            print(
                f"{grid.num_vertices:7d} {'':9} {'CHOLMOD':>24}   not installed "
                "(scikit-sparse 0.4.16 with Debian's libsuitesparse-dev)"
            )
            continue
        for mode in ("supernodal", "simplicial"):
            t_fac, fac = once(lambda mode=mode, S=S: chol(S, mode=mode))
            t_sol = median_time(lambda fac=fac, rhs=rhs: fac(rhs))
            nnz = fac.L().nnz
            res = np.linalg.norm(S @ fac(rhs) - rhs) / np.linalg.norm(rhs)
            factor_bytes[(grid.num_vertices, f"CHOLMOD {mode}")] = 12 * nnz
            print(
                f"{grid.num_vertices:7d} {S.nnz:9d} {'CHOLMOD ' + mode:>24} {t_fac:9.2f} "
                f"{1e3 * t_sol:9.1f} {nnz:12d} {res:9.1e}"
            )
    return factor_bytes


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


def table_memory(rows: list[dict], factor_bytes: dict, kind: str) -> None:
    print(f"\n4. memory, {kind} (bytes per vertex)")
    print(f"{'N':>7} {'grid':>8} {'model':>8} {'A (lin.op)':>11}  factors (12 bytes per non-zero)")
    for r in rows:
        grid, model = r["grid"], r["model"]
        n = grid.num_vertices
        g_bytes = sum(
            nbytes(getattr(grid, k))
            for k in (
                "vertices",
                "faces",
                "face_areas",
                "face_normals",
                "face_gradients",
                "corner_areas",
                "vertex_weights",
                "stiffness",
                "laplacian",
                "curvature",
                "face_curvature",
            )
        )
        m_bytes = nbytes([list(grid._face_operators), model.eq.tensors(grid)])
        a_bytes = nbytes(model.linear_operator())
        facs = ", ".join(
            f"{name}: {b / n:.0f}" for (nv, name), b in factor_bytes.items() if nv == n
        )
        print(f"{n:7d} {g_bytes / n:8.0f} {m_bytes / n:8.0f} {a_bytes / n:11.0f}  {facs}")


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


def table_steps(n_steps: int) -> None:
    """Semi-implicit Euler, S u' = m (u + dt N(u)), on the 50,412-vertex icosphere."""
    grid = build("icosphere", 71)
    model = MeshModel(grid, **COEF)
    S = model.implicit_matrix(DT)
    chol = cholmod()
    if chol is not None:
        solve, name = chol(S, mode="simplicial"), "CHOLMOD simplicial"
    else:
        lu = splu(
            S, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
        )
        solve, name = lu.solve, "splu MMD_AT_PLUS_A sym"
    m = grid.vertex_weights
    u = np.random.default_rng(3).normal(scale=0.1, size=grid.num_vertices)
    energies = [model.energy(u)]
    t0 = time.perf_counter()
    for _ in range(n_steps):
        u = solve(m * (u + DT * model.nonlinear_rate(u)))
        energies.append(model.energy(u))
    per_step = (time.perf_counter() - t0) / n_steps
    rises = int(np.sum(np.diff(energies) > 0))
    print(f"\n6. semi-implicit Euler on {grid.num_vertices} vertices, dt = {DT}, {name}:")
    print(
        f"   {1e3 * per_step:.1f} ms per step (rate + solve + energy), {n_steps} steps; "
        f"energy {energies[0]:.4g} -> {energies[-1]:.4g}, rose in {rises} steps; "
        f"max |u| {np.abs(u).max():.3g}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--resolution", action="store_true", help="only table 5")
    parser.add_argument("--slow-orderings", action="store_true", help="add MMD orderings")
    parser.add_argument("--kinds", nargs="+", default=["icosphere", "ellipsoid"])
    parser.add_argument("--steps", type=int, default=0, help="only table 6 with this many steps")
    args = parser.parse_args()
    print(machine())
    print(f"coefficients {COEF}, b local (SI Eq. 33c), nu 0.5; R = 80 / axes (80, 70, 60)")
    if args.resolution:
        table_resolution()
        return
    if args.steps:
        table_steps(args.steps)
        return
    for kind in args.kinds:
        rows = table_assembly(kind)
        table_rates(rows, kind)
        factor_bytes = table_solvers(rows, kind, args.slow_orderings)
        table_memory(rows, factor_bytes, kind)


if __name__ == "__main__":
    main()
