"""How fast the explorer answers: read-out, first frame, formed pattern, stress ramp.

Drives :class:`gsh_pypde.explore.Explorer` from code, through the same callbacks as its
buttons, on the default sphere (R/h = 40, eta = 0.328, nu = 0.5, Sigma_e = 1; draft
accuracy: lmax = 2 k_c R = 57, ETDRK4 under tolerance 1e-3, 2x dealiasing), and measures
wall-clock time from the button press:

* the read-out: one slider change (theory numbers and the Fig. 3 picture);
* the first frame on the widget (PNG set on the image);
* the formed pattern: the first frame whose morphology
  (:func:`gsh_pypde.morphology.analyze`) is 'hexagonal' with inward dimples covering
  at least 90 % of the wrinkled area (the analysis runs after the run, on copies of
  the frames, so it does not slow the run down);
* the default stress ramp (49 steps of t = 300).

Frames are rendered exactly as in the browser (matplotlib Agg PNG, about 0.1 s each),
so the times include drawing. Results go to stdout and
``benchmarks/results/explore_timing.json``.

Run:  python benchmarks/explore_timing.py [--repeat N] [--no-ramp]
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

import numpy as np  # noqa: E402

from gsh_pypde.explore import explorer  # noqa: E402
from gsh_pypde.morphology import analyze  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def time_readout(ex, n: int = 10) -> float:
    """Mean seconds per Sigma_e slider change (read-out and diagram)."""
    t0 = time.perf_counter()
    for i in range(n):
        ex.sliders["sigma_e"].value = 1.0 + 0.1 * (i % 2 + 1)
    ex.sliders["sigma_e"].value = 1.0
    return (time.perf_counter() - t0) / (n + 1)


def time_run(ex) -> dict:
    """First frame and formed pattern of one live run, from the Run button."""
    kept = []
    ex.frame_hooks[:] = [lambda f: kept.append((f.t, f.data.copy()))]
    worker = ex.run()
    ex.wait()
    walls = dict(ex.timings["frames"])
    grid = worker.simulation.grid
    lam = worker.simulation.params.wavelength
    formed = None
    for t, data in kept:
        m = analyze(data, grid=grid, wavelength=lam)
        if m.label == "hexagonal" and m.inward and m.hexagonal_share >= 0.9:
            formed = {"t": t, "wall": walls[t], "n_dimples": m.n_dimples}
            break
    return {
        "simulation": worker.simulation.description,
        "status": worker.status,
        "frames": len(kept),
        "first_frame_s": ex.timings["first_frame"],
        "formed_pattern": formed,
        "total_s": ex.timings["frames"][-1][1],
    }


def time_ramp(ex) -> dict:
    worker = ex.ramp()
    t0 = time.perf_counter()
    ex.wait()
    return {
        "steps": len(worker.points),
        "status": worker.status,
        "total_s": time.perf_counter() - t0,
        "first_point_s": ex.timings["frames"][0][1] if ex.timings["frames"] else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="live runs to time (default 3)")
    parser.add_argument("--no-ramp", action="store_true", help="skip the stress ramp")
    args = parser.parse_args()

    t0 = time.perf_counter()
    ex = explorer()
    build = time.perf_counter() - t0
    out = {
        "machine": platform.processor() or platform.machine(),
        "explorer_build_s": build,
        "readout_update_s": time_readout(ex),
        "runs": [time_run(ex) for _ in range(args.repeat)],
    }
    if not args.no_ramp:
        out["ramp"] = time_ramp(ex)
    first = np.array([r["first_frame_s"] for r in out["runs"]])
    formed = np.array([r["formed_pattern"]["wall"] for r in out["runs"] if r["formed_pattern"]])
    print(
        f"explorer built in {build:.2f} s; read-out per slider change "
        f"{out['readout_update_s'] * 1e3:.0f} ms"
    )
    print(f"live run: {out['runs'][0]['simulation']}")
    print(f"first frame: {first.min():.2f}-{first.max():.2f} s after Run")
    for r in out["runs"]:
        f = r["formed_pattern"]
        print(
            "  formed hexagons: "
            + (
                f"t = {f['t']:.0f} at {f['wall']:.2f} s ({f['n_dimples']} dimples)"
                if f
                else "not formed"
            )
            + f"; run of {r['frames']} frames took {r['total_s']:.2f} s"
        )
    if formed.size:
        print(f"formed pattern: {formed.min():.2f}-{formed.max():.2f} s after Run")
    if "ramp" in out:
        print(f"stress ramp: {out['ramp']['steps']} steps in {out['ramp']['total_s']:.1f} s")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "explore_timing.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
