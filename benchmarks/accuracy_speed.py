"""What each accuracy preset costs and buys, measured.

For a planar patch and a sphere, each preset ('draft', 'standard', 'high') runs the same
scene from the same band-limited initial state to t_end; errors are measured against a
converged reference (finer grid, tolerance 1e-7, ETDRK4, dealias 2):

* energy density F / area (relative error),
* amplitude U = max u - min u (relative; fields resampled spectrally on the reference
  grid, so the grid sampling of the maximum does not count as an error),
* dominant wavelength (relative) and morphology label (same or not),

with wall time and peak memory (resident set of a child process running only that
case). A second table gives the peak memory of 20 steps at lmax 255 and 511 and on a
512^2 patch. Results go to stdout, ``benchmarks/results/accuracy_speed.json`` and
``accuracy_speed.png``.

Run:  python benchmarks/accuracy_speed.py [--quick]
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
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

PLANAR = {"eta": 0.328, "nu": 0.5, "R_over_h": 40.0, "sigma_e": 1.0}
SPHERE = {"eta": 0.328, "nu": 0.5, "R_over_h": 40.0, "sigma_e": 1.0}
REFERENCE = {"ppw": 16.0, "lmax_per_kR": 4.0, "tolerance": 1e-7, "scheme": "etdrk4", "dealias": "2"}


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import ducc0
    import pde

    return (
        f"{platform.platform()}, {cpu}, {os.cpu_count()} logical CPUs, one thread; "
        f"python {platform.python_version()}, numpy {np.__version__}, py-pde {pde.__version__}, "
        f"ducc0 {ducc0.__version__}"
    )


# ------------------------------------------------------------------ one case
def initial_coefficients(geometry: str, params, seed: int = 7):
    """Band-limited random initial state, identical for every resolution."""
    rng = np.random.default_rng(seed)
    if geometry == "planar":
        from gsh_pypde.workflows.simulate import make_grid

        grid, _, _ = make_grid(params, "planar", size=8 * params.wavelength, ppw=6.0)
        return grid, 0.1 * rng.normal(size=grid.shape)
    from gsh_pypde.grids import SphereSurfaceGrid

    L0 = int(1.5 * params.k_c * params.radius)
    grid = SphereSurfaceGrid(radius=params.radius, lmax=L0)
    return grid, 0.1 * rng.normal(size=grid.shape)


def transfer(data0, grid0, grid):
    """Spectral interpolation of grid0 data onto grid (zero padding)."""
    from gsh_pypde.grids import basis_for_grid

    if hasattr(grid0, "resample"):
        return grid0.resample(np.ascontiguousarray(data0), grid)
    b0, b = basis_for_grid(grid0), basis_for_grid(grid)
    return b.backward(b0.pad(b0.forward(data0), b)) if b.shape != b0.shape else data0


def run_case(geometry: str, settings: dict, t_end: float) -> dict:
    import pde

    from gsh_pypde.morphology import analyze
    from gsh_pypde.parameters import params_from_scene
    from gsh_pypde.pde import GSHPDE
    from gsh_pypde.workflows.simulate import SolverOptions, evolve, make_grid

    params = params_from_scene(PLANAR if geometry == "planar" else SPHERE)
    grid0, data0 = initial_coefficients(geometry, params)
    size = grid0.axes_bounds[0][1] - grid0.axes_bounds[0][0] if geometry == "planar" else None
    grid, _, res = make_grid(
        params,
        geometry,
        size=size,
        ppw=settings["ppw"],
        lmax_per_kR=settings["lmax_per_kR"],
    )
    state = pde.ScalarField(grid, transfer(data0, grid0, grid))
    eq = GSHPDE(params)
    opts = SolverOptions(
        tolerance=settings["tolerance"],
        scheme=settings["scheme"],
        dealias=settings.get("dealias", "auto"),
    )
    t0 = time.perf_counter()
    evo = evolve(eq, state, (0.0, t_end), opts)
    wall = time.perf_counter() - t0
    u = evo.state
    return {
        "geometry": geometry,
        "settings": settings,
        "shape": list(grid.shape),
        "status": evo.status,
        "steps": evo.solver.get("steps"),
        "wall_s": wall,
        "energy_density": eq.energy(u, method="spectral", dealias="2") / grid.volume,
        "label": analyze(u, wavelength=params.wavelength).label,
        "dominant_wavelength": analyze(u).dominant_wavelength,
        "data": u.data.tolist(),
        "grid": {"shape": list(grid.shape), "lmax": getattr(grid, "lmax", None)},
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def child(args) -> None:
    settings = json.loads(args.settings)
    out = run_case(args.geometry, settings, args.t_end)
    Path(args.output).write_text(json.dumps(out))


def run_in_child(geometry: str, settings: dict, t_end: float, tmp: Path) -> dict:
    out = tmp / f"case_{geometry}_{abs(hash(json.dumps(settings, sort_keys=True)))}.json"
    cmd = [
        sys.executable,
        __file__,
        "--child",
        "--geometry",
        geometry,
        "--settings",
        json.dumps(settings),
        "--t-end",
        str(t_end),
        "--output",
        str(out),
    ]
    subprocess.run(cmd, check=True)
    return json.loads(out.read_text())


def amplitude_on(case: dict, ref: dict, geometry: str) -> float:
    """Amplitude of a case resampled spectrally on the reference grid."""
    import pde  # noqa: F401

    from gsh_pypde.parameters import params_from_scene
    from gsh_pypde.workflows.simulate import make_grid

    params = params_from_scene(PLANAR if geometry == "planar" else SPHERE)
    grid0, _ = initial_coefficients(geometry, params)
    size = grid0.axes_bounds[0][1] - grid0.axes_bounds[0][0] if geometry == "planar" else None

    def grid_of(c):
        s = c["settings"]
        g, _, _ = make_grid(params, geometry, size=size, ppw=s["ppw"], lmax_per_kR=s["lmax_per_kR"])
        return g

    g, gref = grid_of(case), grid_of(ref)
    data = transfer(np.asarray(case["data"]), g, gref)
    return float(np.max(data) - np.min(data))


def memory_case(kind: str, size: int) -> float:
    code = f"""
import os, resource
for v in ("OMP_NUM_THREADS","OPENBLAS_NUM_THREADS","MKL_NUM_THREADS","NUMBA_NUM_THREADS"):
    os.environ.setdefault(v, "1")
import numpy as np, pde
from gsh_pypde import GSHParameters
from gsh_pypde.pde import GSHPDE
from gsh_pypde.solvers import SpectralETDSolver
p = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, radius=80.0)
if "{kind}" == "sphere":
    from gsh_pypde.grids import SphereSurfaceGrid
    grid = SphereSurfaceGrid(radius=80.0, lmax={size})
else:
    grid = pde.CartesianGrid([[0, {size} * 0.5]] * 2, [{size}] * 2, periodic=True)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
state = pde.ScalarField.random_normal(grid, std=0.1, rng=np.random.default_rng(0))
solver = SpectralETDSolver(GSHPDE(p), adaptive=False, dealias="2")
pde.Controller(solver, t_range=20.0, tracker=None).run(state, dt=1.0)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, base / 1024)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    peak, base = (float(x) for x in out.stdout.split())
    return peak, base


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (t_end 300)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--geometry", help=argparse.SUPPRESS)
    ap.add_argument("--settings", help=argparse.SUPPRESS)
    ap.add_argument("--t-end", dest="t_end", type=float, default=1000.0)
    ap.add_argument("--output", help=argparse.SUPPRESS)
    ap.add_argument("--no-memory", action="store_true", help="skip the memory table")
    args = ap.parse_args()
    if args.child:
        child(args)
        return
    from gsh_pypde.workflows.simulate import ACCURACY_PRESETS

    t_end = 300.0 if args.quick else args.t_end
    RESULTS.mkdir(exist_ok=True)
    tmp = RESULTS / "tmp"
    tmp.mkdir(exist_ok=True)
    print(f"machine: {machine()}")
    print(f"scene: eta 0.328, nu 0.5, R/h 40, Sigma_e 1 (hexagonal); t_end = {t_end:g}")
    print(f"reference: {REFERENCE}")
    rows = []
    for geometry in ("planar", "sphere"):
        ref = run_in_child(geometry, REFERENCE, t_end, tmp)
        ref_amp = float(np.ptp(ref["data"]))
        for name, s in ACCURACY_PRESETS.items():
            case = run_in_child(geometry, s, t_end, tmp)
            amp = amplitude_on(case, ref, geometry)
            rows.append(
                {
                    "geometry": geometry,
                    "preset": name,
                    "grid": "x".join(map(str, case["shape"])),
                    "tolerance": s["tolerance"],
                    "scheme": s["scheme"],
                    "steps": case["steps"],
                    "wall_s": case["wall_s"],
                    "err_energy": abs(case["energy_density"] / ref["energy_density"] - 1),
                    "err_amplitude": abs(amp / ref_amp - 1),
                    "err_wavelength": abs(
                        case["dominant_wavelength"] / ref["dominant_wavelength"] - 1
                    ),
                    "label": case["label"],
                    "label_ref": ref["label"],
                    "peak_rss_mb": case["peak_rss_mb"],
                    "ref_wall_s": ref["wall_s"],
                }
            )
    head = (
        f"{'geometry':<8} {'preset':<9} {'grid':>9} {'tolerance':>9} {'scheme':>7} {'steps':>6} "
        f"{'wall s':>7} {'err F':>9} {'err U':>9} {'err lam':>9} {'label (ref)':<24} "
        f"{'RSS MB':>7}"
    )
    print(head)
    for r in rows:
        print(
            f"{r['geometry']:<8} {r['preset']:<9} {r['grid']:>9} {r['tolerance']:>9.0e} "
            f"{r['scheme']:>7} {r['steps']:>6} {r['wall_s']:>7.2f} {r['err_energy']:>9.2e} "
            f"{r['err_amplitude']:>9.2e} {r['err_wavelength']:>9.2e} "
            f"{r['label'] + ' (' + r['label_ref'] + ')':<24} {r['peak_rss_mb']:>7.0f}"
        )
    memory = []
    if not args.no_memory:
        print("\npeak memory of 20 fixed steps (dt = 1, ETDRK2, dealias 2), child process")
        print(f"{'case':<22} {'peak RSS MB':>12} {'after imports MB':>17}")
        for kind, size in (("sphere", 255), ("sphere", 511), ("planar", 512)):
            peak, base = memory_case(kind, size)
            label = f"sphere lmax {size}" if kind == "sphere" else f"planar {size}^2"
            memory.append({"case": label, "peak_rss_mb": peak, "base_rss_mb": base})
            print(f"{label:<22} {peak:>12.0f} {base:>17.0f}")
    (RESULTS / "accuracy_speed.json").write_text(
        json.dumps({"machine": machine(), "t_end": t_end, "rows": rows, "memory": memory}, indent=1)
    )
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        for geometry, marker in (("planar", "o"), ("sphere", "s")):
            sel = [r for r in rows if r["geometry"] == geometry]
            ax.loglog(
                [r["wall_s"] for r in sel],
                [max(r["err_energy"], 1e-12) for r in sel],
                marker + "-",
                label=f"{geometry}: energy error",
            )
            for r in sel:
                ax.annotate(r["preset"], (r["wall_s"], max(r["err_energy"], 1e-12)), fontsize=8)
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("relative error of the energy density")
        ax.legend()
        ax.set_title("accuracy presets: error against cost")
        fig.savefig(RESULTS / "accuracy_speed.png", dpi=110, bbox_inches="tight")
    except Exception as err:  # plotting is optional for the table
        print(f"(no plot: {err})")
    print(f"\nwritten: {RESULTS / 'accuracy_speed.json'}, {RESULTS / 'accuracy_speed.png'}")


if __name__ == "__main__":
    main()
