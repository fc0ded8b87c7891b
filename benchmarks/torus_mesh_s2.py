"""SI Fig. S2 on the torus mesh next to the spectral torus: regional morphology by seed.

Scene: R1 = 80, R2 = 16, gamma0 = -0.079, c = 0.075, nu = 0.5 and the given values of a
(default 0.016, the middle of Fig. S2, whose outcome depends on the seed), from noise of
standard deviation 0.01 to t = 20000, on the spectral torus (the run path's default
resolution and tolerance) and on the torus as a triangle mesh (6 vertices per
wavelength, about 26,600 vertices). For each run the table gives, per region (inner
K < 0, outer K > 0), the two measures of the regional morphology: the share of inward
area in isolated dimples and the stripe coherence (structure tensor of grad u smoothed
over a wavelength), and the wall and CPU time.

Run:  python benchmarks/torus_mesh_s2.py [--a 0.016] [--seeds 0 1 2] [--t-end 20000]
      [--vertices-per-wavelength 6 8] [--mesh-only]
One thread. Takes about 4 min per mesh run and 1-2 min per spectral run on 2 shared
cores.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

for _var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from gsh_pypde.workflows.run import RunConfig, run_scene  # noqa: E402

SCENE = {"gamma0": -0.079, "c": 0.075, "nu": 0.5}
#: the regions of the two geometries, inner then outer
REGIONS = {"torus": ("inner", "outer"), "torus-mesh": ("K < 0", "K > 0")}


def one_run(geometry: str, a: float, seed: int, t_end: float, vpw: float = 6.0) -> dict:
    extra = {"vertices_per_wavelength": vpw} if geometry == "torus-mesh" else {}
    config = RunConfig(
        geometry=geometry, scene={**SCENE, "a": a}, t_end=t_end, seed=seed, steady_rtol=0.0,
        **extra,
    )  # fmt: skip
    wall0, cpu0 = time.perf_counter(), time.process_time()
    res = run_scene(config)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    regions = res.summary["morphology"]["regions"]
    inner, outer = (regions[k] for k in REGIONS[geometry])
    return {"status": res.status, "inner": inner, "outer": outer, "wall": wall, "cpu": cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--a", type=float, nargs="+", default=[0.016])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--t-end", type=float, default=20000.0)
    parser.add_argument(
        "--vertices-per-wavelength",
        dest="vpw",
        type=float,
        nargs="+",
        default=[6.0],
        help="mesh resolutions (each run next to the same spectral run)",
    )
    parser.add_argument("--mesh-only", action="store_true", help="skip the spectral torus")
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.2f}; python {platform.python_version()}; one thread"
    )
    print(f"scene {SCENE}, R1 80, R2 16, noise 0.01, t_end {args.t_end:g}")
    head = (
        f"{'a':>6} {'seed':>4} {'geometry':>10}  {'inner: label, dimples, coherence':>36}  "
        f"{'outer: label, dimples, coherence':>36}  {'wall s':>7} {'cpu s':>7}"
    )
    print(head)
    print("-" * len(head))

    def cell(r: dict) -> str:
        return f"{r['label']}, {r['dimple_area_fraction']:.2f}, {r['stripe_coherence']:.2f}"

    for a in args.a:
        for seed in args.seeds:
            runs = [] if args.mesh_only else [("torus", 0.0)]
            runs += [("torus-mesh", v) for v in args.vpw]
            for geometry, vpw in runs:
                r = one_run(geometry, a, seed, args.t_end, vpw)
                name = geometry if geometry == "torus" else f"mesh {vpw:g}/wl"
                print(
                    f"{a:>6g} {seed:>4d} {name:>10}  {cell(r['inner']):>36}  "
                    f"{cell(r['outer']):>36}  {r['wall']:>7.1f} {r['cpu']:>7.1f}"
                    + ("" if r["status"] == "finished" else f"  ({r['status']})"),
                    flush=True,
                )
    print("(dimples: share of inward area in isolated dimples; coherence: local stripe order)")


if __name__ == "__main__":
    main()
