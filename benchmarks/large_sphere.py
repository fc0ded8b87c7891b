"""Large spheres on one machine: wall time, steps, peak memory and dimples up to R/h 1000.

Three parts (each can be run alone):

``--accuracy``
    what the speed settings of large spheres cost in accuracy, on the accuracy
    benchmark's sphere (``benchmarks/accuracy_speed.py``: R/h 40, eta 0.328, Sigma_e 1,
    t = 1000, the same band-limited start, errors against its converged reference):
    the standard preset with dealias 2 and with 3/2, and at tolerance 1e-3;
``--table R [R ...]``
    ``python -m gsh_pypde run --geometry sphere --R-over-h R --eta 0.328 --sigma-e 1``
    (the defaults: t_end 2000, the steady stop) in a child process per R/h: wall time,
    steps, peak resident memory of the child, the amplitude, the morphology and the
    number of dimples, and the load average before and after (the machine is shared);
``--transforms L [L ...]``
    set-up and CPU time of one synthesis and one analysis on the product grid of the
    3/2 rule at these degrees, fitted by a power of lmax: what R/h 3000 (lmax 5173)
    needs, extrapolated with the steps and memory of the table.

Run:  python benchmarks/large_sphere.py --accuracy --table 100 200 400 1000
      --transforms 345 690 1035 [--threads 2] [--extra "--dealias 2"]
Results: stdout (``benchmarks/results/large_sphere.txt`` keeps a copy), the runs in
``benchmarks/results/large_sphere/`` (``field.png`` the whole sphere, ``zoom.png`` a
window of 120 h about the equator, where the wavelength of 9 h is visible).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
RUNS = RESULTS / "large_sphere"
SCENE = ["--geometry", "sphere", "--eta", "0.328", "--sigma-e", "1"]
#: k_c of eta 0.328 (k_c = eta^(1/3)) and the default degree per k_c R
K_C = 0.328 ** (1.0 / 3.0)
LMAX_PER_KR = 2.5


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"{one:.2f} {five:.2f} {fifteen:.2f}"


# ------------------------------------------------------------------ accuracy
def accuracy() -> None:
    """The standard preset on the accuracy benchmark's sphere with other settings."""
    spec = importlib.util.spec_from_file_location("accuracy_speed", HERE / "accuracy_speed.py")
    acc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(acc)
    from gsh_pypde.workflows.simulate import ACCURACY_PRESETS

    t_end = 1000.0
    tmp = RESULTS / "tmp"
    tmp.mkdir(parents=True, exist_ok=True)
    ref = acc.run_in_child("sphere", acc.REFERENCE, t_end, tmp)
    ref_amp = float(np.ptp(ref["data"]))
    std = ACCURACY_PRESETS["standard"]
    cases = {
        "standard, dealias 2": {**std, "dealias": "2"},
        "standard, dealias 3/2": {**std, "dealias": "3/2"},
        "standard, tolerance 1e-3, dealias 3/2": {**std, "dealias": "3/2", "tolerance": 1e-3},
        "standard, dealias none": {**std, "dealias": "none"},
    }
    print(f"== accuracy: R/h 40 sphere of benchmarks/accuracy_speed.py, t_end {t_end:g} ==")
    print(f"reference: {acc.REFERENCE} ({ref['steps']} steps, label {ref['label']})")
    print(f"{'case':<40} {'steps':>5} {'wall s':>6} {'err F':>9} {'err U':>9} {'err lam':>9} label")
    for name, settings in cases.items():
        case = acc.run_in_child("sphere", settings, t_end, tmp)
        amp = acc.amplitude_on(case, ref, "sphere")
        err_f = abs(case["energy_density"] / ref["energy_density"] - 1)
        err_u = abs(amp / ref_amp - 1)
        err_l = abs(case["dominant_wavelength"] / ref["dominant_wavelength"] - 1)
        print(
            f"{name:<40} {case['steps']:>5} {case['wall_s']:>6.2f} {err_f:>9.2e} {err_u:>9.2e} "
            f"{err_l:>9.2e} {case['label']}"
        )
    print(f"(load average {load()} after)\n", flush=True)


# ------------------------------------------------------------------ the table
def run_one(r_over_h: float, threads: int, extra: list[str]) -> dict:
    """One default run in a child process: its summary, wall time and peak memory."""
    out = RUNS / f"R{r_over_h:g}"
    if out.exists():
        for f in sorted(out.iterdir(), reverse=True):  # a fresh run every time
            if f.is_dir():
                for g in f.iterdir():
                    g.unlink()
                f.rmdir()
            else:
                f.unlink()
        out.rmdir()
    cmd = [sys.executable, "-m", "gsh_pypde", "run", *SCENE, "--R-over-h", f"{r_over_h:g}"]
    cmd += ["--threads", str(threads), "--out", str(out), "--quiet", *extra]
    before = load()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=HERE.parent)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    summary = json.loads((out / "summary.json").read_text())
    morph = summary.get("morphology") or {}
    return {
        "R_over_h": r_over_h,
        "lmax": summary["resolution"]["lmax"],
        "status": summary["status"],
        "t": summary["t_end"],
        "steps": summary["steps"],
        "wall_s": wall,
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "run_wall_s": summary["wall_time_s"],
        "peak_rss_gb": usage.ru_maxrss / 1024**2,
        "U": summary["amplitude"],
        "label": morph.get("label"),
        "dimples": morph.get("n_dimples"),
        "dealias": summary["accuracy"]["dealias"],
        "transforms": summary["solver"].get("transforms"),
        "load": f"{before} -> {load()}",
        "exit": os.waitstatus_to_exitcode(status),
    }


def zoom(out: Path, size: float = 120.0) -> None:
    """``out/zoom.png``: the final field on a window of ``size`` x ``size`` h about the
    equator (the whole-sphere figure cannot show the wavelength of 9 h at R/h >= 200)."""
    from matplotlib.figure import Figure

    from gsh_pypde.tools.io import read_field

    state, t = read_field(out / "field.h5")
    grid = state.grid
    theta, phi = grid.axes_coords
    half = 0.5 * size / grid.radius
    rows = np.abs(theta - 0.5 * np.pi) <= half
    cols = np.abs(phi - np.pi) <= half
    u = state.data[np.ix_(rows, cols)]
    fig = Figure(figsize=(5, 4.4), layout="constrained")
    ax = fig.add_subplot()
    ext = np.array([-1, 1, -1, 1]) * 0.5 * size
    lim = float(np.max(np.abs(u)))
    im = ax.imshow(u, extent=ext, origin="lower", cmap="RdBu", vmin=-lim, vmax=lim)
    ax.set(xlabel="x / h (along the equator)", ylabel="y / h",
           title=f"R/h {grid.radius:g}, t = {t:g}: {size:g} h about the equator")  # fmt: skip
    fig.colorbar(im, ax=ax, label="u / h (red: inward)")
    fig.savefig(out / "zoom.png", dpi=110)


def table(radii: list[float], threads: int, extra: list[str]) -> list[dict]:
    print(f"== default runs: python -m gsh_pypde run {' '.join(SCENE)} --R-over-h R "
          f"--threads {threads} {' '.join(extra)} ==")  # fmt: skip
    head = (
        f"{'R/h':>5} {'lmax':>5} {'status':>8} {'t':>6} {'steps':>5} {'wall':>8} {'cpu s':>7} "
        f"{'RSS GB':>6} {'U':>5} {'dimples':>7} {'label':<12} load (1/5/15 min) before -> after"
    )
    print(head)
    rows = []
    for r in radii:
        row = run_one(r, threads, extra)
        (RUNS / f"R{r:g}" / "benchmark_row.json").write_text(json.dumps(row))
        zoom(RUNS / f"R{r:g}")
        rows.append(row)
        wall = f"{int(row['wall_s'] // 60)}:{row['wall_s'] % 60:04.1f}"
        print(
            f"{r:>5g} {row['lmax']:>5} {row['status']:>8} {row['t']:>6.0f} {row['steps']:>5} "
            f"{wall:>8} {row['cpu_s']:>7.0f} {row['peak_rss_gb']:>6.2f} {row['U']:>5.2f} "
            f"{row['dimples']!s:>7} {row['label']!s:<12} {row['load']}",
            flush=True,
        )
    if rows:
        print(f"(dealias {rows[-1]['dealias']}; {rows[-1]['transforms']}; wall = the child "
              "process from start to exit, set-up and files included)\n")  # fmt: skip
    return rows


# ------------------------------------------------------------------ R/h 3000
def transforms(degrees: list[int], threads: int) -> list[dict]:
    from gsh_pypde.grids.sht import make_dealiasing_sht

    print(f"== one transform on the 3/2 product grid (shtns when installed), {threads} "
          "thread(s) ==")  # fmt: skip
    print(f"{'lmax':>5} {'grid':>12} {'setup s':>8} {'syn cpu s':>9} {'ana cpu s':>9}")
    rows = []
    for L in degrees:
        t0 = time.perf_counter()
        sht = make_dealiasing_sht(L, 2, nthreads=threads)
        setup = time.perf_counter() - t0
        rng = np.random.default_rng(0)
        alm = rng.standard_normal(sht.nalm) + 0j
        f = np.empty(sht.shape)
        c0 = time.process_time()
        sht._synthesis(alm, f)
        syn = time.process_time() - c0
        c0 = time.process_time()
        sht._analysis(f, alm)
        ana = time.process_time() - c0
        rows.append({"lmax": L, "setup": setup, "syn": syn, "ana": ana, "backend": sht.backend})
        print(f"{L:>5} {sht.nlat:>5}x{sht.nphi:<6} {setup:>8.1f} {syn:>9.3f} {ana:>9.3f}",
              flush=True)  # fmt: skip
        del sht, f
    return rows


#: resident memory of a process that has imported the package (docs/benchmarks.md)
BASE_RSS_GB = 0.205


def extrapolate(rows: list[dict], runs: list[dict], target: float = 3000.0) -> None:
    """What R/h ``target`` needs: transforms fitted as c lmax^p, steps and memory from
    the largest run of the table (this one's or an earlier one's row), the memory above
    the imports' scaled as lmax^2."""
    if not runs:
        runs = [json.loads(p.read_text()) for p in RUNS.glob("R*/benchmark_row.json")]
    L = math.ceil(LMAX_PER_KR * K_C * target)
    lm = np.log([r["lmax"] for r in rows])
    cost = np.log([r["syn"] + r["ana"] for r in rows])
    p, c = np.polyfit(lm, cost, 1)
    pair = math.exp(c) * L**p
    print(f"\n== R/h {target:g}: lmax {L} (2.5 k_c R) ==")
    print(f"synthesis + analysis on its 3/2 grid: {pair:.1f} s CPU (fit lmax^{p:.2f} over "
          f"lmax {rows[0]['lmax']}-{rows[-1]['lmax']})")  # fmt: skip
    if runs:
        big = max(runs, key=lambda r: r["lmax"])
        scale = (L / big["lmax"]) ** p
        area = (L / big["lmax"]) ** 2
        mem = BASE_RSS_GB + (big["peak_rss_gb"] - BASE_RSS_GB) * area
        print(
            f"from R/h {big['R_over_h']:g} (lmax {big['lmax']}, {big['steps']} steps, "
            f"{big['cpu_s']:.0f} s CPU, {big['peak_rss_gb']:.2f} GB): about "
            f"{big['cpu_s'] * scale / 3600:.1f} h CPU for as many steps (x{scale:.0f}) and "
            f"{mem:.0f} GB ({BASE_RSS_GB} GB of imports + the rest x (lmax ratio)^2 = "
            f"x{area:.1f})"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--accuracy", action="store_true", help="the accuracy of the settings")
    ap.add_argument("--table", type=float, nargs="*", default=[], metavar="R", help="R/h runs")
    ap.add_argument("--transforms", type=int, nargs="*", default=[], metavar="L")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--extra", default="", help="more options of the runs, e.g. '--dealias 2'")
    ap.add_argument("--zoom", type=Path, nargs="*", default=[], help="zoom.png of run dirs")
    args = ap.parse_args()
    for out in args.zoom:
        zoom(out)
    RUNS.mkdir(parents=True, exist_ok=True)
    print(f"machine: {os.cpu_count()} CPUs, load average {load()} at start, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}\n")  # fmt: skip
    if args.accuracy:
        accuracy()
    runs = table(args.table, args.threads, shlex.split(args.extra)) if args.table else []
    if args.transforms:
        extrapolate(transforms(args.transforms, args.threads), runs)


if __name__ == "__main__":
    main()
