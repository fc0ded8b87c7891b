"""Reliability of the output directories: one writer, crash-consistent generations, a
full disk, stops within seconds, damaged files and wrong API types.

Kills are injected at exact write points (:data:`gsh_pypde.tools.io.FAULT_ENV` in a
forked child), not by timing; concurrent starts meet at a barrier."""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from gsh_pypde.cli import main
from gsh_pypde.tools import io
from gsh_pypde.tools.io import (
    FAULT_ENV,
    LOCK_FILE,
    MANIFEST,
    CannotWriteError,
    DirectoryLock,
    read_field,
    read_field_attrs,
    recover_output_dir,
)
from gsh_pypde.workflows.executors import Executor, LocalExecutor
from gsh_pypde.workflows.monitor import EXIT_CODES, RunMonitor
from gsh_pypde.workflows.run import RunConfig, load_scene_file, run_scene
from gsh_pypde.workflows.scans import ScanSpec, scan
from gsh_pypde.workflows.sweeps import SweepSpec, sweep

SCENE = {"eta": 0.328, "R_over_h": 40, "sigma_e": 1.0}
# two wavelengths at 8 points per wavelength (16^2), 14 adaptive steps, 11 checkpoints
TINY = {"scene": SCENE, "size": 17.8, "n": 16, "t_end": 20.0, "steady_rtol": 0}
CLI_TINY = ["--eta", "0.328", "--R-over-h", "40", "--sigma-e", "1", "--size", "17.8",
            "--n", "16", "--no-steady", "--quiet"]  # fmt: skip
# the same steps from the same state, resumed: the transforms of a resumed leg start
# from the stored field instead of its coefficients, which differs by round-off only
ROUND_OFF = 1e-12


def _series(out: Path) -> list[dict[str, float]]:
    return io.read_csv_rows(out / "timeseries.csv", ("t", "energy"))


def _in_child(func) -> int:
    """Run ``func`` in a forked child: its exit status, or minus the signal that ended it."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 0
        try:
            io.reset_write_points()
            code = func() or 0
        except BaseException:  # noqa: BLE001 - reported through the exit status
            code = 99
        os._exit(code)
    _, status = os.waitpid(pid, 0)
    return -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)


def _leftovers(out: Path) -> list[str]:
    return sorted(
        p.name
        for d in (out, *(x for x in out.iterdir() if x.is_dir()))
        for p in d.iterdir()
        if ".tmp" in p.name or p.name.startswith((".staging", ".manifest"))
    )


def _assert_one_generation(out: Path) -> None:
    """Every file the manifest names exists, and the run's files agree on the time."""
    manifest = json.loads((out / MANIFEST).read_text())
    assert all((out / name).is_file() for name in manifest["files"])
    _, t_ck = read_field(out / "checkpoint.h5")
    assert t_ck == manifest["t"]
    assert _series(out)[-1]["t"] <= t_ck
    if (out / "summary.json").is_file():
        assert json.loads((out / "summary.json").read_text())["t_end"] == t_ck
    if (out / "field.h5").is_file():
        assert read_field(out / "field.h5")[1] == t_ck


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """The tiny run without interruption: (out, result, number of write points)."""
    out = tmp_path_factory.mktemp("straight") / "r"
    io.reset_write_points()
    res = run_scene(RunConfig(**TINY), out)
    return out, res, io.write_point("count") - 1


# ---------------------------------------------------------------------- generations
# the claim and the first checkpoint generation, and every point of the last one; the
# default run takes the points of the write-error test below, the rest (3-4 s each) run
# with the slow tests
DEFAULT_POINTS = (1, 2, 4, 7, -12, -7, -6, -1)
POINTS = [
    p if p in DEFAULT_POINTS else pytest.param(p, marks=pytest.mark.slow)
    for p in (*range(1, 9), *range(-12, 0))
]


@pytest.mark.parametrize("point", POINTS)
def test_a_kill_at_a_write_point_then_rerun_gives_the_straight_run(point, straight, tmp_path):
    """Regression: after kill -9, resumed summaries under-counted the steps (63-227 of
    286) and a kill between checkpoint and CSV write dropped rows of the series."""
    ref_out, ref, total = straight
    at = point if point > 0 else total + 1 + point
    out = tmp_path / "r"

    def child():
        os.environ[FAULT_ENV] = f"kill@{at}"
        run_scene(RunConfig(**TINY), out)

    assert _in_child(child) == -signal.SIGKILL
    recover_output_dir(out)
    if (out / MANIFEST).is_file():
        _assert_one_generation(out)
    res = run_scene(RunConfig(**TINY), out)
    assert res.summary["status"] == "finished" and res.summary["t_end"] == ref.summary["t_end"]
    assert res.summary["steps"] == ref.summary["steps"]
    assert res.summary["energy"] == pytest.approx(ref.summary["energy"], rel=ROUND_OFF)
    rows, ref_rows = _series(out), _series(ref_out)
    assert [r["t"] for r in rows] == [r["t"] for r in ref_rows]
    np.testing.assert_allclose([r["energy"] for r in rows], [r["energy"] for r in ref_rows],
                               rtol=ROUND_OFF)  # fmt: skip
    assert _leftovers(out) == []
    _assert_one_generation(out)


def test_rerun_without_summary_reports_the_straight_run(straight, tmp_path):
    """Regression: with summary.json removed, the rerun took the "nothing to do" path and
    reported the finite-difference energy (-4.84905 instead of -4.81319) and steps = 0."""
    ref_out, ref, _ = straight
    out = tmp_path / "r"
    shutil.copytree(ref_out, out)
    (out / "summary.json").unlink()
    res = run_scene(RunConfig(**TINY), out)
    # the same state, the same rule (the finite-difference energy is 2 % off here)
    assert res.summary["energy"] == pytest.approx(ref.summary["energy"], rel=ROUND_OFF)
    assert res.summary["energy_dealias"] == ref.summary["energy_dealias"]
    assert res.summary["steps"] == ref.summary["steps"]
    assert [r["t"] for r in _series(out)] == [r["t"] for r in _series(ref_out)]


def test_stale_temporary_files_are_removed(straight, tmp_path):
    """Regression: hidden .tmp files left by a kill stayed for ever (on a full disk
    they kept it full, so the rerun failed too)."""
    out = tmp_path / "r"
    shutil.copytree(straight[0], out)
    (out / ".field.tmp4242.h5").write_bytes(b"x" * 1000)
    (out / ".summary.tmp4242.json").write_text("{")
    (out / ".staging-4242-0").mkdir()
    (out / ".staging-4242-0" / "checkpoint.h5").write_bytes(b"half")
    run_scene(RunConfig(**TINY), out)
    assert _leftovers(out) == []


def test_wall_clock_checkpoints(tmp_path):
    """Regression: checkpoints came every t_end / 50 of simulated time only, so `run
    --t-end 1e12` killed after 35 s left nothing to resume."""
    out = tmp_path / "r"
    cfg = RunConfig(**{**TINY, "t_end": 1e9}, checkpoint_every=1e-6)

    def child():
        os.environ[FAULT_ENV] = "kill@30"  # a few checkpoints in (7 points each)
        run_scene(cfg, out)

    assert _in_child(child) == -signal.SIGKILL
    recover_output_dir(out)
    _, t = read_field(out / "checkpoint.h5")
    assert 0 < t < 1e9 / 50
    assert read_field_attrs(out / "checkpoint.h5")["steps"] >= 1
    monitor = RunMonitor(t, 1e9)
    monitor.request_stop()  # stops after one step: enough to see where it resumed
    res = run_scene(cfg, out, monitor=monitor)
    assert res.summary["t_start"] == t and res.status == "interrupted"


@pytest.mark.parametrize("point", [12, 40])
def test_a_resume_from_a_wall_clock_checkpoint_gives_the_straight_run(point, straight, tmp_path):
    """A checkpoint after every step (mid-way between the series' times) resumes to the
    same steps, energy and series as the run without interruption."""
    ref_out, ref, _ = straight
    out = tmp_path / "r"
    cfg = RunConfig(**TINY, checkpoint_every=1e-6)

    def child():
        os.environ[FAULT_ENV] = f"kill@{point}"
        run_scene(cfg, out)

    assert _in_child(child) == -signal.SIGKILL
    res = run_scene(cfg, out)
    assert res.summary["t_start"] > 0 and res.summary["steps"] == ref.summary["steps"]
    assert res.summary["energy"] == pytest.approx(ref.summary["energy"], rel=ROUND_OFF)
    assert [r["t"] for r in _series(out)] == [r["t"] for r in _series(ref_out)]


def test_checkpoint_every_on_the_command_line(tmp_path, capsys):
    assert main(["run", *CLI_TINY, "--checkpoint-every", "0", "--out", str(tmp_path / "r")]) == 2
    assert "checkpoint_every" in capsys.readouterr().err


# ---------------------------------------------------------------------- cannot write
@pytest.mark.parametrize("point", [1, 2, 4, 7, -12, -7, -6, -1])
def test_a_write_error_keeps_the_last_generation(point, straight, tmp_path, monkeypatch):
    """Regression: extending a run on a full disk gave a traceback and exit 1, and
    summary.json still said "finished at t = 3000" while field, checkpoint and CSV were
    at 6000. Now: CannotWriteError, the previous generation intact, no temporary files."""
    ref_out = straight[0]
    out = tmp_path / "r"
    shutil.copytree(ref_out, out)
    longer = RunConfig(**{**TINY, "t_end": 40.0})
    shutil.copytree(ref_out, tmp_path / "count")
    io.reset_write_points()
    run_scene(longer, tmp_path / "count")  # the write points of the extension
    at = point if point > 0 else io.write_point("count") + point
    monkeypatch.setenv(FAULT_ENV, f"enospc@{at}")
    io.reset_write_points()
    with pytest.raises(CannotWriteError, match=r"cannot write in .*No space left on device"):
        run_scene(longer, out)
    monkeypatch.delenv(FAULT_ENV)
    recover_output_dir(out)  # completes a commit the error cut short after its commit point
    _assert_one_generation(out)
    assert _leftovers(out) == []
    res = run_scene(longer, out)
    assert res.status == "finished" and res.t == 40.0


@contextlib.contextmanager
def _small_disk(path: Path, size: str):
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    path.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                          capture_output=True, text=True)  # fmt: skip
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def _fill(disk: Path) -> Path:
    filler = disk / "filler"
    with contextlib.suppress(OSError), filler.open("wb") as fh:
        while True:
            fh.write(b"\0" * 65536)
            fh.flush()
    return filler


def test_full_disk_run_and_scan_stop_with_exit_4(tmp_path, capsys):
    """Regression: a full disk gave a traceback and exit 1 (the blow-up code) for a run,
    a segfault (exit 139) for a scan."""
    with _small_disk(tmp_path / "disk", "2m") as disk:
        out = disk / "r"
        assert main(["run", *CLI_TINY, "--t-end", "20", "--out", str(out)]) == 0
        before = {n: (out / n).read_bytes() for n in ("summary.json", "checkpoint.h5", MANIFEST)}
        capsys.readouterr()
        filler = _fill(disk)
        assert main(["run", *CLI_TINY, "--t-end", "40", "--out", str(out)]) == 4
        err = capsys.readouterr().err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1
        assert "cannot write" in err and "No space left on device" in err
        assert {n: (out / n).read_bytes() for n in before} == before
        assert _leftovers(out) == []
        code = main(["scan", "--R-over-h", "40", "--sigma-e", "1", "--size", "20", "--t-end",
                     "20", "--workers", "0", "--quiet", "--out", str(disk / "s")])  # fmt: skip
        err = capsys.readouterr().err
        assert code == 4 and "Traceback" not in err and "cannot write" in err
        filler.unlink()
        assert main(["run", *CLI_TINY, "--t-end", "40", "--out", str(out)]) == 0
        assert json.loads((out / "summary.json").read_text())["t_end"] == 40.0


def test_exit_code_of_cannot_write():
    assert EXIT_CODES["cannot write"] == 4 and issubclass(CannotWriteError, OSError)


# ---------------------------------------------------------------------- one writer
def test_two_api_runs_with_different_seeds_on_one_directory(tmp_path):
    """Regression: two API runs with different seeds both claimed one directory (5 of 20
    tries: config and field of seed 1, summary of seed 2)."""
    for attempt in range(3):
        out = tmp_path / f"r{attempt}"
        barrier, outcomes = threading.Barrier(2), {}

        def start(seed, out=out, barrier=barrier, outcomes=outcomes):
            barrier.wait()
            try:
                outcomes[seed] = run_scene(RunConfig(**TINY, seed=seed), out).summary["seed"]
            except ValueError as err:
                outcomes[seed] = str(err)

        threads = [threading.Thread(target=start, args=(s,)) for s in (1, 2)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        won = [s for s, o in outcomes.items() if o == s]
        assert len(won) == 1, outcomes
        lost = outcomes[3 - won[0]]
        assert f"is in use by another command (PID {os.getpid()})" in lost
        config = json.loads((out / "config.json").read_text())
        assert config["settings"]["seed"] == won[0]
        assert json.loads((out / "summary.json").read_text())["seed"] == won[0]
        assert not (out / LOCK_FILE).exists()


def test_every_workflow_takes_the_one_lock(tmp_path):
    """run (and demo), sweep, scan and continue refuse a directory another command holds."""
    from gsh_pypde.workflows.continuation import ContinuationSpec, run_continuation

    calls = {
        "run": lambda out: run_scene(RunConfig(**TINY), out),
        "sweep": lambda out: sweep(SweepSpec(**SWEEP), out, progress=False),
        "scan": lambda out: scan(
            ScanSpec(R_over_h=(40.0,), sigma_e=(1.0,)),
            out,
            executor=LocalExecutor(0),
            progress=False,
        ),  # fmt: skip
        "continue": lambda out: run_continuation(
            ContinuationSpec(scene={"eta": 0.328, "R_over_h": 40}, p_range=(0.5, 1.5)), out
        ),
    }
    for name, call in calls.items():
        out = tmp_path / name
        out.mkdir()
        with DirectoryLock(out), pytest.raises(ValueError, match="in use by another command"):
            call(out)
        assert sorted(p.name for p in out.iterdir()) == [], name  # nothing written


def _cli_in_child(argv, barrier, log: Path) -> int:
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    os.dup2(fd, 2)
    sys.stderr = os.fdopen(2, "w", buffering=1)
    barrier.wait()
    return main(argv)


def test_two_commands_at_once_one_refused_naming_the_pid(tmp_path):
    """Regression: two `sweep --out sw` started at once both ran into one directory
    (journal indices 0, 0, 1, 3, 4; a value never ran, another twice)."""
    barrier = multiprocessing.get_context("fork").Barrier(2)
    out = tmp_path / "r"
    argv = ["run", *CLI_TINY, "--t-end", "20", "--out", str(out)]
    pids, logs = [], [tmp_path / "a.log", tmp_path / "b.log"]
    for log in logs:
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child
            code = 99
            with contextlib.suppress(BaseException):
                code = _cli_in_child(argv, barrier, log)
            os._exit(code)
        pids.append(pid)
    codes = [os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) for pid in pids]
    assert sorted(codes) == [0, 2], codes
    loser = logs[codes.index(2)].read_text()
    winner = pids[codes.index(0)]
    assert f"is in use by another command (PID {winner})" in loser
    assert len(loser.strip().splitlines()) == 1


def test_the_lock_of_a_killed_command_is_taken_over(tmp_path, caplog):
    out = tmp_path / "r"
    out.mkdir()

    def child():
        DirectoryLock(out).acquire()
        os.kill(os.getpid(), signal.SIGKILL)

    assert _in_child(child) == -signal.SIGKILL
    dead = (out / LOCK_FILE).read_text().strip()
    with caplog.at_level("INFO", logger="gsh_pypde"):
        res = run_scene(RunConfig(**{**TINY, "t_end": 2.0}), out)
    assert res.status == "finished"
    assert f"took over the lock of PID {dead}" in caplog.text
    assert not (out / LOCK_FILE).exists()


# ---------------------------------------------------------------------- stops
def test_sigterm_in_start_up_is_one_line(tmp_path):
    """Regression: a signal before the run's monitor took over (start-up) ended the
    command without a word (SIGTERM) or with a KeyboardInterrupt traceback."""
    script = (
        "import os, signal, sys\n"
        "from gsh_pypde.workflows import run\n"
        "from gsh_pypde.cli import main\n"
        "build = run._build\n"
        "def build_and_signal(config):\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    return build(config)\n"
        "run._build = build_and_signal\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    argv = ["run", *CLI_TINY, "--out", str(tmp_path / "r")]
    proc = subprocess.run([sys.executable, "-c", script, *argv], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert proc.returncode == 143, proc.stderr
    assert "stopped at once by SIGTERM" in proc.stderr and "Traceback" not in proc.stderr


def test_a_parallel_scan_stops_at_max_wall_while_points_run(tmp_path):
    """Regression: scans looked at --max-wall (and Ctrl-C) only when a point finished:
    28-42 s late. Points here take about 100 s each; the limit is 6 s."""
    spec = ScanSpec(
        R_over_h=(40.0,),
        sigma_e=(8.0, 9.0),
        geometry_options={"size": 60.0},
        t_end=2e5,
        steady_rtol=0,
    )
    wall0 = time.monotonic()
    res = scan(spec, tmp_path / "s", executor=LocalExecutor(2), progress=False, max_wall=6.0)
    elapsed = time.monotonic() - wall0
    assert res.status == "time limit" and len(res) == 0
    # 2 s to stop, plus writing the figure and summary (about 1 s on a loaded machine)
    assert elapsed < 6.0 + 3.0, elapsed
    assert not multiprocessing.active_children()


# ---------------------------------------------------------------------- damaged files
def _damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    path.write_bytes({"truncated": data[: len(data) // 2], "garbage": os.urandom(512),
                      "list": b"[1, 2, 3]\n", "row": data + b"1.5,2\n"}[how])  # fmt: skip


@pytest.mark.parametrize(
    ("name", "how", "t_end"),
    [
        ("checkpoint.h5", "truncated", 40.0),
        ("checkpoint.h5", "garbage", 40.0),
        ("summary.json", "list", 20.0),
        ("summary.json", "garbage", 20.0),
        ("config.json", "garbage", 20.0),
        ("config.json", "list", 20.0),
        ("timeseries.csv", "garbage", 40.0),
        ("timeseries.csv", "row", 40.0),
    ],
)
def test_a_damaged_file_is_named_with_what_to_do(name, how, t_end, straight, tmp_path):
    """Regression: a truncated or garbage checkpoint gave an h5py traceback, summary.json
    holding a list or a CSV row missing columns a traceback, a binary CSV "could not
    convert string to float" without the file name."""
    out = tmp_path / "r"
    shutil.copytree(straight[0], out)
    _damage(out / name, how)
    with pytest.raises(ValueError, match=rf"{re.escape(name)}.* is damaged .*: move it away"):
        run_scene(RunConfig(**{**TINY, "t_end": t_end}), out)


SWEEP = {"R_over_h": 80.0, "geometry_options": {"size": 20.0, "n": 16}, "sigma_up": [0.3, 1.0],
         "sigma_down": [0.3], "t_relax": 40.0, "t_min": 20.0}  # fmt: skip


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "sw"
    sweep(SweepSpec(**SWEEP), out, progress=False)
    return out


def test_a_damaged_sweep_journal_or_state_is_named(small_sweep, tmp_path):
    """Regression: two sweeps in one directory left journal indices 0, 0, 1, ... and
    "values_done 9 of 5"; a truncated state file gave an h5py traceback."""
    out = tmp_path / "sw"
    shutil.copytree(small_sweep, out)
    journal = out / "sweep.jsonl"
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join([lines[0], lines[0], lines[1]]) + "\n")
    with pytest.raises(ValueError, match=r"sweep.jsonl.* is damaged .*not the first values"):
        sweep(SweepSpec(**SWEEP), out, progress=False)
    journal.write_text("\n".join(lines[:2]) + "\n")
    _damage(out / "states" / "001_up.h5", "truncated")
    with pytest.raises(ValueError, match=r"001_up.h5.* is damaged .*move it away"):
        sweep(SweepSpec(**SWEEP), out, progress=False)


def test_binary_lines_of_a_journal_are_skipped(small_sweep, tmp_path, caplog):
    out = tmp_path / "sw"
    shutil.copytree(small_sweep, out)
    journal = out / "sweep.jsonl"
    lines = journal.read_bytes().splitlines()
    journal.write_bytes(lines[0] + b"\n" + b"\xff\xfe\x00garbage\n")
    with caplog.at_level("WARNING", logger="gsh_pypde"):
        res = sweep(SweepSpec(**SWEEP), out, progress=False)
    assert len(res.rows) == 3 and "not rows were skipped" in caplog.text


def test_binary_scene_file_names_the_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_bytes(os.urandom(256) + b"\xff")
    with pytest.raises(ValueError, match=r"scene\.toml"):
        load_scene_file(path)


def test_dangling_symlink_output(tmp_path):
    """Regression: a dangling symlink as --out said "File exists"."""
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "gone")
    with pytest.raises(ValueError, match="symbolic link to .*gone.*which does not exist"):
        run_scene(RunConfig(**TINY), link)


def test_divergence_message_does_not_name_err_state(tmp_path):
    res = run_scene(RunConfig(scene={"eta": 0.328}, size=20.0, n=16, t_end=200.0, noise=100.0,
                              dt=1.0, steady_rtol=0), tmp_path / "r")  # fmt: skip
    assert res.status == "diverged"
    assert "err.state" not in res.summary["message"] and "is kept" in res.summary["message"]


def test_api_entry_points_check_their_argument_types(tmp_path):
    with pytest.raises(ValueError, match="config must be a RunConfig, got str"):
        run_scene("planar")
    with pytest.raises(ValueError, match="out must be a directory path"):
        run_scene(RunConfig(**TINY), out=123)
    with pytest.raises(ValueError, match="spec must be a SweepSpec, got dict"):
        sweep({"R_over_h": 40})
    with pytest.raises(ValueError, match="executor must be an Executor"):
        scan(ScanSpec(R_over_h=(40.0,), sigma_e=(1.0,)), tmp_path / "s", executor="dask")
    assert not (tmp_path / "s").exists()


# ---------------------------------------------------------------------- Dask (last:
# its threads must not be running when the tests above fork)
def test_a_dask_scan_without_workers_says_so_and_stops(tmp_path):
    """Regression: a Dask scan whose workers were all gone hung silently."""
    distributed = pytest.importorskip("distributed")
    from gsh_pypde.workflows.executors import NO_WORKERS_S, DaskExecutor

    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cl:
        with distributed.Client(cl) as client, DaskExecutor(client) as ex:
            assert isinstance(ex, Executor)
            spec = ScanSpec(
                R_over_h=(40.0,), sigma_e=(1.0,), geometry_options={"size": 20.0}, t_end=20.0
            )
            box = {}
            th = threading.Thread(target=lambda: box.update(res=scan(spec, tmp_path / "s",
                                  executor=ex, progress=False)), daemon=True)  # fmt: skip
            wall0 = time.monotonic()
            th.start()
            th.join(timeout=NO_WORKERS_S + 30)
            assert not th.is_alive(), "the scan hangs"
            res = box["res"]
            assert res.status == "no workers" and res.exit_code == EXIT_CODES["no workers"]
            assert time.monotonic() - wall0 < NO_WORKERS_S + 20
            summary = json.loads((tmp_path / "s" / "summary.json").read_text())
            assert "no workers" in summary["message"]
            # a stop request (here the time limit, as Ctrl-C) is seen while tasks wait
            wall0 = time.monotonic()
            res = scan(spec, tmp_path / "t", executor=ex, progress=False, max_wall=1.0)
            assert res.status == "time limit" and time.monotonic() - wall0 < 1.0 + 2.0
