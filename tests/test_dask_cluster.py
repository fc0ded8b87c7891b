"""A scan on a Dask cluster of separate processes, started as a user starts them
(``dask scheduler``, ``dask worker``), that loses workers while it runs.

* a worker killed (SIGKILL) mid-scan loses no point: its point runs again on the other
  worker, every point is in the journal exactly once, and the rows equal those of a
  serial scan in this process;
* a point that kills every worker it runs on ends, after the scheduler's bounded
  number of attempts (``distributed.scheduler.allowed-failures``, 1 on this cluster),
  as 'failed' with the reason (KilledWorker) while the other points finish;
* Ctrl-C of ``gsh-pypde scan --dask`` (which prints the dashboard address) and a rerun
  resume the scan without recomputing a finished point.

The scheduler and the workers run from this source tree (``PYTHONPATH``), so they
import the same code as the tests.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import gsh_pypde
from gsh_pypde.workflows import scans as scan_mod
from gsh_pypde.workflows.executors import SINGLE_THREAD_ENV, DaskExecutor, LocalExecutor
from gsh_pypde.workflows.scans import ScanSpec, scan

distributed = pytest.importorskip(
    "distributed", reason="dask.distributed is not installed (pip install 'gsh-pypde[dask]')"
)

ROOT = Path(gsh_pypde.__file__).resolve().parents[1]
#: 8 hexagon points on patches of about 3 wavelengths, about 0.5-1.5 s each
SPEC = {
    "R_over_h": (20.0,),
    "sigma_e": (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5),
    "geometry_options": {"size": 30.0},
    "t_end": 1000.0,
}
#: the Sigma_e at which the test hook ends the worker process (as a segfault would)
POISON = 1.0
#: points rescheduled after a lost worker before KilledWorker (default 3: kept small
#: here, each attempt costs a worker restart of a few seconds)
ALLOWED_FAILURES = 1
# Columns that must agree with the serial scan: all but the wall time.
#: the ``dask`` command of this interpreter's environment (also when it is not on PATH,
#: e.g. a virtual environment used without activating it)
DASK = [sys.executable, "-c", "import sys; from dask.__main__ import main; sys.exit(main())"]

NUMERIC = ("amplitude", "u_min", "u_max", "energy", "energy_density", "hexagonal_share")
EXACT = ("key", "seed", "morphology", "status", "steps", "n_dimples", "n_bumps", "grid")

_HOOKS = textwrap.dedent(
    f"""
    import os

    from gsh_pypde.workflows.scans import run_point


    def run_point_or_die(task):
        '''run_point; the process ends at once (no cleanup) at Sigma_e = {POISON}.'''
        if task["sigma_e"] == {POISON}:
            os._exit(13)
        return run_point(task)
    """
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """A ``dask scheduler`` and ``dask worker`` processes, each in its own process group
    (a SIGKILL of the group ends a worker and its nanny at once)."""

    def __init__(self, tmp: Path):
        self.tmp, self.procs, self.workers = tmp, [], {}
        paths = [str(ROOT), str(tmp), os.environ.get("PYTHONPATH", "")]
        self.env = {**os.environ, **SINGLE_THREAD_ENV, "PYTHONPATH": os.pathsep.join(paths)}
        self.env["DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES"] = str(ALLOWED_FAILURES)
        self.address = f"tcp://127.0.0.1:{_free_port()}"
        self.dashboard_port = _free_port()

    def _start(self, args: list[str], log: str) -> subprocess.Popen:
        fh = open(self.tmp / log, "w")  # noqa: SIM115 - closed with the process
        proc = subprocess.Popen(
            args, env=self.env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True
        )
        fh.close()
        self.procs.append(proc)
        return proc

    def start_scheduler(self) -> None:
        port = self.address.rsplit(":", 1)[1]
        self._start(
            [*DASK, "scheduler", "--host", "127.0.0.1", "--port", port,
             "--dashboard-address", f"127.0.0.1:{self.dashboard_port}"],
            "scheduler.log",
        )  # fmt: skip

    def add_worker(self, name: str) -> None:
        self.workers[name] = self._start(
            [*DASK, "worker", self.address, "--name", name, "--nworkers", "1",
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


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """The cluster (scheduler, workers w1 and w2) and a client connected to it."""
    tmp = tmp_path_factory.mktemp("dask_cluster")
    (tmp / "scan_hooks.py").write_text(_HOOKS)
    cl = Cluster(tmp)
    try:
        cl.start_scheduler()
        cl.add_worker("w1")
        cl.add_worker("w2")
        with distributed.Client(cl.address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
            yield cl, client
    finally:
        cl.close()


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The same scan, serially in this process."""
    out = tmp_path_factory.mktemp("serial")
    return scan(ScanSpec(**SPEC), out, executor=LocalExecutor(0), progress=False)


def _journal(out: Path) -> list[dict]:
    return [json.loads(x) for x in (out / "points.jsonl").read_text().splitlines()]


def _wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _worker_address(client, name: str) -> str:
    workers = client.scheduler_info(n_workers=-1)["workers"]
    return next(a for a, w in workers.items() if w["name"] == name)


def _rescheduled(client) -> int:
    """Times the scheduler rescheduled a scan point because its worker died."""
    return client.run_on_scheduler(
        lambda dask_scheduler: sum(
            p.suspicious
            for name, p in dask_scheduler.task_prefixes.items()
            if name == "run_point"  # the executor names its tasks after the function
        )
    )


def _assert_same_rows(rows, ref) -> int:
    """The rows equal the reference rows; returns how many are bit-identical."""
    assert [r["key"] for r in rows] == [r["key"] for r in ref]
    identical = 0
    for r, q in zip(rows, ref, strict=True):
        for k in EXACT:
            assert r[k] == q[k], k
        for k in NUMERIC:
            # the same single-threaded arithmetic in a worker process and here: equal or
            # 1 ulp apart (numpy's SIMD reductions depend on the arrays' alignment);
            # 1e-12 admits that and nothing near the 1e-4 solver tolerance, where a
            # different trajectory (a restarted point that did not start afresh) shows
            np.testing.assert_allclose(r[k], q[k], rtol=1e-12, atol=0, err_msg=k)
        identical += all(r[k] == q[k] for k in NUMERIC)
    return identical


def _run_in_thread(spec: ScanSpec, out: Path, executor) -> tuple[threading.Thread, dict]:
    box: dict = {}

    def target():  # progress: one log line per point (no terminal here)
        box["result"] = scan(spec, out, executor=executor, progress=True)

    th = threading.Thread(target=target, daemon=True)
    th.start()
    return th, box


@pytest.mark.slow  # 9 s with its cluster
def test_the_cluster_holds_only_the_results_not_yet_yielded(cluster):
    """Regression: every future was kept until the map ended, so the workers held every
    result (a whole field per point) and a worker that died later recomputed its
    share of points that were already recorded."""
    cl, client = cluster
    held = []
    with DaskExecutor(client) as ex:
        for _, root in ex.map_unordered(math.sqrt, [float(i) for i in range(16)]):
            assert isinstance(root, float) and 0 <= ex.running <= 2
            held.append(sum(map(len, client.has_what().values())))
    # at most one result per worker thread, and one being released (a scheduler
    # round trip) each: 4; before, it grew to 16
    assert max(held) <= 2 * ex.workers
    assert client.status == "running"  # a client passed in is not closed


def test_a_killed_worker_loses_no_point(cluster, serial, tmp_path, caplog):
    cl, client = cluster
    spec, out = ScanSpec(**SPEC), tmp_path / "scan"
    rescheduled = _rescheduled(client)
    caplog.set_level(logging.INFO, logger="gsh_pypde")
    with DaskExecutor(cl.address) as ex:
        assert ex.allowed_failures == ALLOWED_FAILURES and ex.workers == 2
        th, box = _run_in_thread(spec, out, ex)
        # kill w2 while it runs a point, after the first points are recorded
        w2 = _worker_address(client, "w2")
        _wait_for(
            lambda: (out / "points.jsonl").is_file() and len(_journal(out)) >= 2,
            120,
            "two recorded points",
        )
        _wait_for(lambda: client.processing(workers=[w2])[w2], 60, "a point on w2")
        cl.kill("w2")
        th.join(timeout=240)
        assert not th.is_alive(), "the scan hangs"
    res = box["result"]
    assert res.status == "finished" and res.exit_code == 0
    assert _rescheduled(client) - rescheduled >= 1  # the point w2 ran, run again on w1
    lines = _journal(out)
    assert sorted(r["key"] for r in lines) == sorted(t["key"] for t in spec.points())
    assert all(r["status"] in ("finished", "steady") for r in lines)
    assert all((out / r["field"]).is_file() for r in lines)
    _assert_same_rows(res.rows, serial.rows)
    # the progress: points done, running, failed and the ETA; the lost worker
    text = caplog.text
    progress = re.findall(
        r"\[(\d+)/8, running ([012]), failed 0, ETA (\d+ s|\d+ min \d+ s)\]", text
    )
    assert [int(p[0]) for p in progress] == list(range(1, 9))
    assert progress[-1][1:] == ("0", "0 s") and progress[0][1] in ("1", "2")
    assert "the Dask cluster has 1 worker(s) with 1 thread(s) now (had 2 with 2)" in text
    cl.add_worker("w3")  # two workers again for the next tests
    client.wait_for_workers(2, timeout=120)


def test_a_point_that_kills_its_workers_is_recorded_as_failed(cluster, serial, tmp_path):
    """Regression: with every point submitted at once, the points queued on a worker
    that the poisoned point killed were charged with its death too, and one of them
    ended as KilledWorker beside it (2 runs of 2 before the executor kept no more
    points on the cluster than worker threads)."""
    cl, client = cluster
    sys.path.insert(0, str(cl.tmp))
    try:
        import scan_hooks
    finally:
        sys.path.remove(str(cl.tmp))
    # the first four points of SPEC (same indices, so the same seeds), the first poisoned
    spec = ScanSpec(**{**SPEC, "sigma_e": SPEC["sigma_e"][:4]})
    assert spec.sigma_e[0] == POISON
    out = tmp_path / "scan"
    mp = pytest.MonkeyPatch()
    mp.setattr(scan_mod, "run_point", scan_hooks.run_point_or_die)  # pickled by name
    try:
        with DaskExecutor(cl.address) as ex:
            res = scan(spec, out, executor=ex, progress=False)
    finally:
        mp.undo()
    assert res.status == "finished" and res.exit_code == 1  # 1: a point failed
    by = {r["sigma_e"]: r for r in res.rows}
    bad = by.pop(POISON)
    assert bad["status"] == "failed" and bad["field"] is None
    assert bad["error"].startswith("KilledWorker: Attempted to run task")
    assert f"on {ALLOWED_FAILURES + 1} different workers" in bad["error"]
    assert "a worker process died" in bad["error"]
    assert all(r["status"] == "finished" for r in by.values())
    ref = {r["sigma_e"]: r for r in serial.rows}
    _assert_same_rows(list(by.values()), [ref[s] for s in by])
    assert sorted(r["key"] for r in _journal(out)) == sorted(t["key"] for t in spec.points())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"] == 1 and summary["resume"] is True
    # the nannies restarted the workers the point killed
    client.wait_for_workers(2, timeout=120)


@pytest.mark.slow
def test_ctrl_c_of_the_command_then_a_rerun_resumes(cluster, serial, tmp_path):
    cl, client = cluster
    out = tmp_path / "scan"
    args = ["--R-over-h", "20", "--sigma-e", *(f"{s:g}" for s in SPEC["sigma_e"])]
    args += ["--size", "30", "--t-end", "1000", "--out", str(out), "--dask", cl.address]
    proc = subprocess.Popen(
        [sys.executable, "-m", "gsh_pypde", "scan", *args],
        env=cl.env,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for(
            lambda: (out / "points.jsonl").is_file() and len(_journal(out)) >= 2,
            180,
            "two recorded points",
        )
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    dashboard = f"http://127.0.0.1:{cl.dashboard_port}/status"
    assert f"Dask dashboard: {dashboard}" in err
    with urllib.request.urlopen(dashboard, timeout=30) as page:  # without bokeh: a page
        assert page.status == 200  # that says to install it
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    before = {r["key"]: r for r in _journal(out)}
    assert 2 <= len(before) < len(SPEC["sigma_e"])

    spec = ScanSpec(**json.loads((out / "spec.json").read_text())["settings"])
    assert spec == ScanSpec(**SPEC)  # the command's flags gave the spec of the serial scan
    with DaskExecutor(cl.address) as ex:
        res = scan(spec, out, executor=ex, progress=False)
    assert res.status == "finished"
    lines = _journal(out)
    # every point once: the points done before the Ctrl-C were not run again
    assert sorted(r["key"] for r in lines) == sorted(t["key"] for t in spec.points())
    assert {k: r for k, r in ((r["key"], r) for r in lines) if k in before} == before
    _assert_same_rows(res.rows, serial.rows)
