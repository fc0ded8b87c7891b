"""Wall-clock time of every tutorial at its defaults, as a script.

Runs each ``tutorials/0*.py`` (or the ones named) as a plain Python script at its
DEFAULT sizes (no ``GSH_TUTORIAL_FAST``, no ``GSH_TUTORIAL_FULL``), one thread, the Agg
backend, figures into a temporary directory, and records

* the wall-clock time of the whole script (interpreter start and imports included)
  and its CPU time (user + system, of the script and its children: what the wall
  time would be on an idle core);
* the 1-minute load average when it started (this machine has 2 cores; a load above
  about 1 means another job shared them);
* the headline: the ``RESULT: name = value`` lines the tutorial prints.

The table goes to stdout and to ``benchmarks/results/tutorial_timing.txt``. The
tutorials aim at under 60 s each on 2 cores with one other job running; this is a
measurement, not a test (times depend on the load).

Run:  python benchmarks/tutorial_timing.py [01 04 ...]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TUTORIALS = ROOT / "tutorials"
RESULTS = ROOT / "benchmarks" / "results"
_RESULT = re.compile(r"^RESULT: (\w+) = (.+)$", re.MULTILINE)
#: a tutorial still running after this is stopped and reported as such
LIMIT_S = 900


def _env(figdir: Path) -> dict[str, str]:
    env = {
        k: v for k, v in os.environ.items() if k not in ("GSH_TUTORIAL_FAST", "GSH_TUTORIAL_FULL")
    }
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env[var] = "1"
    env["MPLBACKEND"] = "Agg"
    env["GSH_TUTORIAL_FIGDIR"] = str(figdir)
    # the package of this source tree, also where another one is installed
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


def time_tutorial(path: Path) -> dict:
    """Run one tutorial script at its defaults; return wall time, load and headline."""
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(
                [sys.executable, str(path)],
                cwd=tmp,
                env=_env(Path(tmp) / "figures"),
                capture_output=True,
                text=True,
                timeout=LIMIT_S,
            )
            status = "ok" if proc.returncode == 0 else f"exit {proc.returncode}"
            out = proc.stdout
        except subprocess.TimeoutExpired as err:
            status, out = f"stopped after {LIMIT_S} s", (err.stdout or b"").decode()
        wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    headline = "; ".join(f"{k} = {v}" for k, v in _RESULT.findall(out))
    if status != "ok":
        headline = f"[{status}] {headline}"
    return {"name": path.name, "wall": wall, "cpu": cpu, "load": load, "headline": headline}


def format_table(rows: list[dict]) -> str:
    """The rows as a fixed-width text table."""
    width = max(len(r["name"]) for r in rows)
    lines = [f"{'tutorial':<{width}}  {'wall s':>7}  {'cpu s':>6}  {'load':>5}  headline"]
    for r in rows:
        lines.append(
            f"{r['name']:<{width}}  {r['wall']:7.1f}  {r['cpu']:6.1f}  {r['load']:5.2f}  "
            f"{r['headline']}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("only", nargs="*", help="tutorial number prefixes, e.g. 04 06")
    args = parser.parse_args(argv)
    paths = sorted(TUTORIALS.glob("0*.py"))
    if args.only:
        paths = [p for p in paths if any(p.name.startswith(o) for o in args.only)]
    rows = []
    for path in paths:
        rows.append(time_tutorial(path))
        print(format_table(rows[-1:]).splitlines()[-1], flush=True)
    table = format_table(rows)
    header = (
        f"# tutorials at their defaults, as scripts, one thread; {time.strftime('%Y-%m-%d %H:%M')}"
        f"\n# {platform.node()}: {os.cpu_count()} cores, Python {platform.python_version()};"
        " load = 1-minute load average at the start of each tutorial;\n# cpu = user + system"
        " time of the script (the wall time on an idle core)\n"
    )
    print("\n" + table)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "tutorial_timing.txt").write_text(header + table + "\n")


if __name__ == "__main__":
    main()
