"""A scan of a few hundred tiny points on a Dask cluster that loses a worker.

Starts ``dask scheduler`` and two ``dask worker`` processes (``--nworkers 1 --nthreads 1``,
a nanny each, on 127.0.0.1), runs the scan once without trouble and once more into a
fresh directory while one worker is killed (SIGKILL of its process group: worker and
nanny) after a third of the points and a new worker is started in its place. Prints a
table: points, journal rows (and distinct keys), finished, failed, points the scheduler
rescheduled after the lost worker (its ``suspicious`` count), wall time, and the time
spent in the recorded points (their ``wall_time_s``, summed over both workers); and
whether the rows of the second run equal those of the first.

Run (from the repository root, so that this source tree is imported):
    PYTHONPATH=. python benchmarks/dask_lost_worker.py [--points 200] [--t-end 500]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import distributed  # noqa: E402
import numpy as np  # noqa: E402

import gsh_pypde  # noqa: E402
from gsh_pypde.workflows.executors import SINGLE_THREAD_ENV, DaskExecutor  # noqa: E402
from gsh_pypde.workflows.scans import ScanSpec, scan  # noqa: E402

ROOT = Path(gsh_pypde.__file__).resolve().parents[1]
NUMERIC = ("amplitude", "u_min", "u_max", "energy", "energy_density", "hexagonal_share")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """``dask scheduler`` and ``dask worker`` processes, each its own process group."""

    def __init__(self, tmp: Path):
        self.tmp, self.procs, self.workers = tmp, [], {}
        paths = [str(ROOT), os.environ.get("PYTHONPATH", "")]
        self.env = {**os.environ, **SINGLE_THREAD_ENV, "PYTHONPATH": os.pathsep.join(paths)}
        self.address = f"tcp://127.0.0.1:{free_port()}"

    def start(self, args: list[str], log: str) -> subprocess.Popen:
        with open(self.tmp / log, "w") as fh:
            proc = subprocess.Popen(
                args, env=self.env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True
            )
        self.procs.append(proc)
        return proc

    def add_worker(self, name: str) -> None:
        self.workers[name] = self.start(
            ["dask", "worker", self.address, "--name", name, "--nworkers", "1",
             "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
            f"{name}.log",
        )  # fmt: skip

    def kill(self, name: str) -> None:
        proc = self.workers.pop(name)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()

    def close(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def rescheduled(client) -> int:
    """Lost-worker reschedulings of the scan's points so far (the scheduler's count)."""
    return client.run_on_scheduler(
        lambda dask_scheduler: sum(
            p.suspicious for n, p in dask_scheduler.task_prefixes.items() if n == "run_point"
        )
    )


def journal(out: Path) -> list[dict]:
    path = out / "points.jsonl"
    return [json.loads(x) for x in path.read_text().splitlines()] if path.is_file() else []


def worker_address(client, name: str) -> str:
    workers = client.scheduler_info(n_workers=-1)["workers"]
    return next(a for a, w in workers.items() if w["name"] == name)


def run(spec, out, cl, client, kill_after=None) -> dict:
    """One scan; with ``kill_after``, w2 is killed after that many points and w3 started."""
    before, events = rescheduled(client), ""
    with DaskExecutor(cl.address) as ex:
        box: dict = {}
        wall0 = time.perf_counter()
        th = threading.Thread(
            target=lambda: box.update(res=scan(spec, out, executor=ex, progress=False))
        )
        th.start()
        if kill_after is not None:
            while len(journal(out)) < kill_after:
                time.sleep(0.02)
            w2 = worker_address(client, "w2")
            while not client.processing(workers=[w2])[w2]:  # it runs a point
                time.sleep(0.01)
            done = len(journal(out))
            cl.kill("w2")
            t_kill = time.perf_counter()
            while w2 in client.scheduler_info(n_workers=-1)["workers"]:
                time.sleep(0.01)
            t_gone = time.perf_counter()
            cl.add_worker("w3")
            client.wait_for_workers(2, timeout=120)
            events = (
                f"w2 killed after {done} points, removed by the scheduler "
                f"{t_gone - t_kill:.2f} s later, w3 started then and running "
                f"{time.perf_counter() - t_gone:.1f} s later"
            )
        th.join()
        wall = time.perf_counter() - wall0
    rows, lines = box["res"].rows, journal(out)
    return {
        "rows": rows,
        "status": box["res"].status,
        "lines": len(lines),
        "keys": len({r["key"] for r in lines}),
        "finished": sum(r.status in ("finished", "steady") for r in rows),
        "failed": sum(r.status == "failed" for r in rows),
        "rescheduled": rescheduled(client) - before,
        "wall": wall,
        "busy": sum(r.wall_time_s or 0 for r in rows),
        "events": events,
    }


def compare(rows, ref) -> tuple[int, float]:
    """Rows whose numbers are bit-identical, and the largest relative difference."""
    assert [r["key"] for r in rows] == [r["key"] for r in ref]
    same, worst = 0, 0.0
    for r, q in zip(rows, ref, strict=True):
        a = np.array([r[k] for k in NUMERIC], float)
        b = np.array([q[k] for k in NUMERIC], float)
        same += bool(np.array_equal(a, b))
        worst = max(worst, float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300))))
    return same, worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=200, help="points (a multiple of 4)")
    ap.add_argument("--t-end", type=float, default=500.0)
    args = ap.parse_args()
    spec = ScanSpec(
        R_over_h=(80.0, 160.0, 320.0, 640.0),
        sigma_e=tuple(float(s) for s in np.round(np.linspace(0.5, 5.0, args.points // 4), 4)),
        geometry_options={"size": 20.0},
        t_end=args.t_end,
    )
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cl = Cluster(tmp)
        try:
            cl.start(["dask", "scheduler", "--host", "127.0.0.1", "--port",
                      cl.address.rsplit(":", 1)[1], "--no-dashboard"], "scheduler.log")  # fmt: skip
            cl.add_worker("w1")
            cl.add_worker("w2")
            with distributed.Client(cl.address, timeout="60s") as client:
                client.wait_for_workers(2, timeout=120)
                client.run(lambda: __import__("gsh_pypde.workflows.scans"))  # warm imports
                ref = run(spec, tmp / "straight", cl, client)
                lost = run(spec, tmp / "lost", cl, client, kill_after=spec.n_points // 3)
        finally:
            cl.close()
    same, worst = compare(lost["rows"], ref["rows"])
    print(f"{spec.n_points} points (planar patches 20 h, t_end {args.t_end:g}), 2 workers "
          f"of 1 thread, allowed-failures 3 (default)\n")  # fmt: skip
    head = ("run", "status", "rows (keys)", "finished", "failed", "rescheduled", "wall [s]",
            "in points [s]")  # fmt: skip
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for name, r in (("uninterrupted", ref), ("a worker lost", lost)):
        cells = (name, r["status"], f"{r['lines']} ({r['keys']})", r["finished"], r["failed"],
                 r["rescheduled"], f"{r['wall']:.1f}", f"{r['busy']:.1f}")  # fmt: skip
        print("| " + " | ".join(map(str, cells)) + " |")
    print(f"\n{lost['events']}")
    print(f"rows against the uninterrupted run: {same} of {len(ref['rows'])} bit-identical, "
          f"largest relative difference {worst:.1e}")  # fmt: skip


if __name__ == "__main__":
    main()
