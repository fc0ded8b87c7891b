"""SI Fig. S2 on the spectral torus and on a torus mesh: the regional morphology by both
measures (share of isolated dimples, local stripe order), per stress and seed.

Scene: R1 = 80, R2 = 16, gamma0 = -0.079, c = 0.075, nu = 0.5, b = 0 (as in the paper),
a in ``--a`` (default 0.017, 0.016, 0.007), t = 20000, the package's default start
(Gaussian noise of std 0.01, ``RunConfig(geometry="torus")``) and settings (standard
preset: 8 points per wavelength on the spectral torus; on the mesh ``--vpw`` vertices
per wavelength, default 6: about 26,000 vertices, the paper's mesh size).

Each run appends one JSON line to ``--out`` (default
``benchmarks/results/fig_s2_torus.jsonl``) with the two measures per region (inner:
K < 0, outer: K > 0), the labels, the wall time and the steps; ``--table`` prints the
table of a results file.

Run::

    python benchmarks/fig_s2_torus.py --grid spectral --seeds 0 1 2
    python benchmarks/fig_s2_torus.py --grid mesh --seeds 0 1 2
    python benchmarks/fig_s2_torus.py --table
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

from gsh_pypde.workflows import RunConfig, run_scene  # noqa: E402

HERE = Path(__file__).resolve().parent
FIG_S2 = {"gamma0": -0.079, "c": 0.075, "nu": 0.5}
#: region names of the mesh analysis that correspond to the spectral torus's
MESH_REGIONS = {"inner": "K < 0", "outer": "K > 0"}


def run_one(grid: str, a: float, seed: int, t_end: float, vpw: float) -> dict:
    if grid == "spectral":
        config = RunConfig(
            geometry="torus", scene={**FIG_S2, "a": a}, t_end=t_end, seed=seed, steady_rtol=0.0
        )
    else:
        config = RunConfig(
            geometry="torus-mesh",
            scene={**FIG_S2, "a": a},
            t_end=t_end,
            seed=seed,
            steady_rtol=0.0,
            vertices_per_wavelength=vpw,
        )
    tic = time.perf_counter()
    res = run_scene(config)
    wall = time.perf_counter() - tic
    s = res.summary
    regions = s["morphology"]["regions"]
    names = {"inner": "inner", "outer": "outer"} if grid == "spectral" else MESH_REGIONS
    out = {
        "grid": grid,
        "a": a,
        "seed": seed,
        "t_end": s["t_end"],
        "status": s["status"],
        "steps": s["steps"],
        "wall_s": wall,
        "shape": s["resolution"].get("shape") or s["resolution"].get("num_vertices"),
        "u_min": s["u_min"],
        "u_max": s["u_max"],
    }
    for key, name in names.items():
        r = regions[name]
        out[key] = {
            "label": r["label"],
            "dimple_area_fraction": r["dimple_area_fraction"],
            "stripe_coherence": r["stripe_coherence"],
        }
    return out


def table(path: Path) -> None:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    print(f"{'grid':>9} {'a':>6} {'seed':>4} {'dimple share in/out':>20} "
          f"{'coherence in/out':>17} {'labels':>22} {'wall s':>7} {'steps':>6}")  # fmt: skip
    for r in sorted(rows, key=lambda r: (r["grid"], -r["a"], r["seed"])):
        i, o = r["inner"], r["outer"]
        print(
            f"{r['grid']:>9} {r['a']:6.3f} {r['seed']:4d} "
            f"{i['dimple_area_fraction']:9.2f} / {o['dimple_area_fraction']:4.2f}   "
            f"{i['stripe_coherence']:8.2f} / {o['stripe_coherence']:4.2f} "
            f"{i['label'] + '/' + o['label']:>22} {r['wall_s']:7.0f} {r['steps']:6d}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--grid", choices=("spectral", "mesh"), default="spectral")
    parser.add_argument("--a", type=float, nargs="+", default=[0.017, 0.016, 0.007])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--t-end", type=float, default=20000.0)
    parser.add_argument("--vpw", type=float, default=6.0, help="mesh vertices per wavelength")
    parser.add_argument("--out", type=Path, default=HERE / "results" / "fig_s2_torus.jsonl")
    parser.add_argument("--table", action="store_true", help="print the table of --out")
    args = parser.parse_args()
    if args.table:
        table(args.out)
        return
    print(f"# {platform.node()}, {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}")
    for a in args.a:
        for seed in args.seeds:
            row = run_one(args.grid, a, seed, args.t_end, args.vpw)
            print(json.dumps(row), flush=True)
            with args.out.open("a") as fh:
                fh.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
