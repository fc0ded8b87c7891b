"""Benchmark: the Fig. 4 diagram at R/h = 40 by continuation against the default sweep.

1. ``gsh_pypde.workflows.continuation.compute_branches`` with the default spec at
   R/h = 40, eta 0.328 (hexagons and stripes on one 1x1 hexagon cell, the eigenvalues at
   every point, folds and branch points located): wall and CPU time, points, rate
   evaluations, the thresholds;
2. the default ``gsh-pypde sweep`` (``SweepSpec()``: planar patch, 12 wavelengths,
   Sigma_e up and down the default values, relaxed to steady energy) on the same scene:
   wall and CPU time, in the same run (the machine is shared: ratios are quoted from
   one run, CPU time is the steadier measure);
3. the thresholds table over R/h (full GSH next to Eq. 3, SI Eq. 75 with the full
   coefficients and with the resonant coupling), with the time per radius.

Writes ``results/continuation.json``, ``results/continuation_fig4.png`` (the diagram)
and ``results/continuation_fig3.png`` (the phase diagram from the thresholds).

Run (about 10 minutes with the sweep, 4 without)::

    python benchmarks/continuation.py                 # all three
    python benchmarks/continuation.py --no-sweep      # 1 and 3
    python benchmarks/continuation.py --radii 40 1000 # a shorter table
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import scipy  # noqa: E402

from gsh_pypde.cli import format_continuation, format_thresholds_table  # noqa: E402
from gsh_pypde.plotting import plot_threshold_diagram  # noqa: E402
from gsh_pypde.tools.io import write_figure  # noqa: E402
from gsh_pypde.workflows.continuation import (  # noqa: E402
    ContinuationSpec,
    compute_branches,
    figure,
    thresholds_table,
)
from gsh_pypde.workflows.sweeps import SweepSpec, sweep  # noqa: E402

RADII = (20.0, 30.0, 40.0, 60.0, 100.0, 200.0, 250.0, 300.0, 500.0, 1000.0)
RESULTS = Path(__file__).resolve().parent / "results"


def timed(func, *args, **kwargs):
    w0, c0 = time.perf_counter(), time.process_time()
    out = func(*args, **kwargs)
    return out, time.perf_counter() - w0, time.process_time() - c0


def machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"platform {platform.platform()}, python {platform.python_version()}, CPUs "
        f"{os.cpu_count()}, numpy {np.__version__}, scipy {scipy.__version__}, load {load:.2f}"
    )


def fig4() -> dict:
    spec = ContinuationSpec(scene={"eta": 0.328, "R_over_h": 40.0})
    result, wall, cpu = timed(compute_branches, spec)
    print(format_continuation(result))
    RESULTS.mkdir(exist_ok=True)
    write_figure(figure(result), RESULTS / "continuation_fig4.png")
    n = sum(len(b.points) for b in result.branches.values())
    ev = sum(b.evaluations for b in result.branches.values())
    print(
        f"Fig. 4 diagram by continuation: {wall:.1f} s wall, {cpu:.1f} s CPU, {n} points, "
        f"{ev} rate evaluations"
    )
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "points": n,
        "evaluations": ev,
        "thresholds": result.thresholds,
    }


def default_sweep() -> dict:
    spec = SweepSpec()
    result, wall, cpu = timed(sweep, spec, None, progress=False)
    print(
        f"default sweep (R/h = {spec.R_over_h:g}, {len(result.rows)} values): {wall:.1f} s "
        f"wall, {cpu:.1f} s CPU, status {result.status}"
    )
    for key, th in result.thresholds.items():
        print(f"  {key:<28} {th['between']}")
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "values": len(result.rows),
        "thresholds": result.thresholds,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-sweep", action="store_true", help="skip the default sweep")
    ap.add_argument("--radii", type=float, nargs="+", default=list(RADII))
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # curvature-expansion warnings of the small radii
    print(machine())
    out = {"machine": machine(), "fig4": fig4()}
    if not args.no_sweep:
        out["sweep"] = default_sweep()
        r_wall = out["sweep"]["wall_s"] / out["fig4"]["wall_s"]
        r_cpu = out["sweep"]["cpu_s"] / out["fig4"]["cpu_s"]
        print(f"continuation is {r_wall:.1f}x faster (wall), {r_cpu:.1f}x (CPU) than the sweep")
    rows, wall, cpu = timed(thresholds_table, args.radii)
    print(f"\nthresholds in Sigma_e over R/h ({wall:.0f} s wall, {cpu:.0f} s CPU):")
    print(format_thresholds_table(rows))
    out["table"] = rows
    RESULTS.mkdir(exist_ok=True)
    fig = plot_threshold_diagram(rows, sigma_max=3.0, title="full GSH thresholds (1x1 cell)")
    write_figure(fig, RESULTS / "continuation_fig3.png")
    (RESULTS / "continuation.json").write_text(json.dumps(out, indent=1, default=str) + "\n")


if __name__ == "__main__":
    main()
