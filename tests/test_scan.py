"""Phase-diagram scans: executors give identical rows, the journal resumes, failures stay
local, the files are complete."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from gsh_pypde import theory
from gsh_pypde.cli import main
from gsh_pypde.grids import field_extrema
from gsh_pypde.parameters import GSHParameters
from gsh_pypde.tools.io import read_field
from gsh_pypde.workflows import scans as scan_mod
from gsh_pypde.workflows.executors import (
    SINGLE_THREAD_ENV,
    DaskExecutor,
    LocalExecutor,
    make_executor,
)
from gsh_pypde.workflows.scans import COLUMNS, ScanSpec, default_spec, format_table, scan
from gsh_pypde.workflows.simulate import LMAX_PER_KR

# 2 x 2 points on patches of about 3 wavelengths (32 x 30 grid), t_end 400: about 1 s
# for the four points, and the four outcomes differ (hexagons, hybrids, labyrinth).
TINY = {
    "R_over_h": (20.0, 320.0),
    "sigma_e": (0.5, 4.0),
    "geometry_options": {"size": 30.0},
    "t_end": 400.0,
}

# Columns that must agree between executors: everything but the wall time.
NUMERIC = ("amplitude", "u_min", "u_max", "energy", "energy_density", "hexagonal_share")
EXACT = ("key", "seed", "morphology", "status", "steps", "n_dimples", "n_bumps", "grid")


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The tiny scan, run serially in this process: (rows, out_dir)."""
    out = tmp_path_factory.mktemp("scan_serial")
    with np.errstate(all="raise", under="ignore"):  # the module fixture runs outside conftest's
        rows = scan(ScanSpec(**TINY), out, executor=LocalExecutor(0), progress=False)
    return rows, out


def assert_same_rows(rows, ref):
    assert [r["key"] for r in rows] == [r["key"] for r in ref]
    for r, q in zip(rows, ref, strict=True):
        for k in EXACT:
            assert r[k] == q[k], k
        for k in NUMERIC:
            # every executor runs the same single-threaded arithmetic; measured: equal or
            # 1 ulp apart (a default point gave U = 5.403367159123858 in-process and
            # ...857 in a worker: numpy's SIMD reductions depend on array alignment).
            # 1e-12 admits such last-bit noise and nothing near the 1e-4 solver
            # tolerance, where a genuinely different trajectory would show up
            np.testing.assert_allclose(r[k], q[k], rtol=1e-12, atol=0, err_msg=k)


# ---------------------------------------------------------------------- executors
@pytest.mark.parametrize("workers", [0, 1, 2])
def test_local_executor_yields_exceptions(workers):
    """Failures come back as values, per item, and do not stop the other items."""
    got = dict(LocalExecutor(workers).map_unordered(math.sqrt, [4.0, -1.0, 9.0]))
    assert got[4.0] == 2.0 and got[9.0] == 3.0  # sqrt of perfect squares is exact
    assert isinstance(got[-1.0], ValueError)


def test_executor_arguments():
    assert LocalExecutor().workers == (os.cpu_count() or 1)
    assert make_executor(workers=3).workers == 3
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="workers"):
            LocalExecutor(bad)
    with pytest.raises(ValueError, match="workers and dask"):
        make_executor(dask="tcp://127.0.0.1:1", workers=2)


def test_dask_missing_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import now raises ImportError
    with pytest.raises(ImportError, match=r"gsh-pypde\[dask\]"):
        DaskExecutor("tcp://127.0.0.1:1")


def test_dask_bad_address_is_a_value_error():
    pytest.importorskip("distributed")  # first: it adds its defaults to dask's config
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "0.5s"}):  # fail fast
        with pytest.raises(ValueError, match="cannot connect to a Dask scheduler"):
            DaskExecutor("tcp://127.0.0.1:1")


# ---------------------------------------------------------------------- the spec
@pytest.mark.parametrize(
    "change, name",
    [
        ({"R_over_h": (0.5,)}, "R_over_h"),
        ({"R_over_h": ()}, "R_over_h"),
        ({"R_over_h": (20.0, 20.0)}, "R_over_h"),
        ({"sigma_e": (-2.0,)}, "sigma_e"),
        ({"sigma_e": (float("nan"),)}, "sigma_e"),
        ({"eta": (5.0,)}, "eta"),
        ({"nu": 0.7}, "nu"),
        ({"c1": -1.0}, "c1"),
        ({"geometry": "cylinder"}, "geometry"),
        ({"t_end": -1.0}, "t_end"),
        ({"tolerance": 2.0}, "tolerance"),
        ({"seed": -1}, "seed"),
        ({"geometry_options": {"lmax": 1}}, "lmax"),
        ({"geometry_options": {"size": 0.0}}, "size"),
        ({"geometry_options": {"lmax": 16}}, "lmax does not apply to geometry 'planar'"),
        ({"geometry": "spherical-sym"}, "no 2D pattern"),
        ({"geometry": "torus"}, "R_over_h does not apply to geometry 'torus'"),
    ],
)
def test_spec_rejects_bad_values(change, name):
    with pytest.raises(ValueError, match=name):
        ScanSpec(**{**TINY, **change})


def test_spec_points_and_seeds():
    spec = ScanSpec(**{**TINY, "eta": (0.2, 0.328), "seed": 7})
    pts = spec.points()
    assert spec.n_points == len(pts) == 8
    assert [p["seed"] for p in pts] == list(range(7, 15))  # seed + index, order-free
    assert len({p["key"] for p in pts}) == 8
    assert ScanSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec
    assert ScanSpec(R_over_h=40, sigma_e=1).R_over_h == (40.0,)  # scalars accepted


def test_default_spec_straddles_the_boundaries():
    """Eq. 3 predicts every phase, and each changes along R/h and along Sigma_e."""
    spec = default_spec()
    phase = {
        (R, s): theory.phase_eq3(s, 1 / R, spec.c1) for R in spec.R_over_h for s in spec.sigma_e
    }
    assert set(phase.values()) == {"hexagonal", "bistable", "labyrinth"}
    assert len({phase[40.0, s] for s in spec.sigma_e}) == 3  # along Sigma_e
    assert len({phase[R, 1.0] for R in spec.R_over_h}) == 3  # along R/h
    assert spec.geometry == "planar" and spec.n_points <= 30  # a few minutes on 2 cores


# ---------------------------------------------------------------------- outputs
def test_serial_scan_outputs(serial):
    rows, out = serial
    assert len(rows) == 4
    assert [(r["R_over_h"], r["sigma_e"]) for r in rows] == [
        (20.0, 0.5),
        (20.0, 4.0),
        (320.0, 0.5),
        (320.0, 4.0),
    ]
    for r in rows:
        assert set(r.to_dict()) == set(COLUMNS)
        assert r["status"] in ("finished", "steady")
        assert r["error"] == ""
        assert r["morphology"] in ("flat", "hexagonal", "labyrinth", "hybrid")
        assert r["phase_eq3"] == theory.phase_eq3(r["sigma_e"], 1 / r["R_over_h"], r["c1"])
        assert r["kappa"] == 1 / r["R_over_h"]
        assert 0 < r["t_end"] <= TINY["t_end"]
        assert r["steps"] > 0 and r["wall_time_s"] > 0
        state, t = read_field(out / r["field"])
        assert t == r["t_end"]
        # the file holds the very array the row was computed from: the same extremes of
        # its band-limited field (1e-12: summation order may depend on the threads)
        lo, hi = field_extrema(state)
        assert hi - lo == pytest.approx(r["amplitude"], rel=1e-12)
        assert r["amplitude"] >= float(np.ptp(state.data))
        assert r["amplitude"] == r["u_max"] - r["u_min"]
    # strongest compression on the most curved shell: hexagons; weakly curved: stripes
    by = {(r["R_over_h"], r["sigma_e"]): r for r in rows}
    assert by[20.0, 4.0]["morphology"] == "hexagonal"
    assert by[320.0, 4.0]["morphology"] == "labyrinth"

    with (out / "points.csv").open(newline="") as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == COLUMNS
        table = list(reader)
    assert [t["key"] for t in table] == [r["key"] for r in rows]
    assert [float(t["amplitude"]) for t in table] == [r["amplitude"] for r in rows]
    lines = (out / "points.jsonl").read_text().splitlines()
    assert len(lines) == 4 and {json.loads(x)["key"] for x in lines} == {r["key"] for r in rows}
    assert (out / "phase_diagram.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "spec.json").read_text())["settings"] == ScanSpec(**TINY).to_dict()
    text = format_table(rows)
    assert "hex / hex" in text and "lab / lab" in text


def test_local_processes_match_serial(serial, tmp_path):
    rows = scan(ScanSpec(**TINY), tmp_path, executor=LocalExecutor(2), progress=False)
    assert_same_rows(rows, serial[0])


def test_dask_cluster_matches_serial(serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        with DaskExecutor(client) as ex:
            assert ex.workers == 2
            rows = scan(ScanSpec(**TINY), tmp_path, executor=ex, progress=False)
            env = client.run(lambda: {k: os.environ.get(k) for k in SINGLE_THREAD_ENV})
        assert all(e == SINGLE_THREAD_ENV for e in env.values())
        # an address string: the executor opens its own client and closes it
        with DaskExecutor(cluster.scheduler_address) as ex:
            got = dict(ex.map_unordered(math.sqrt, [4.0, -1.0]))
        assert got[4.0] == 2.0 and isinstance(got[-1.0], ValueError)
        assert ex.client.status == "closed"
        assert client.status == "running"  # a client passed in is not closed
    assert_same_rows(rows, serial[0])


# ---------------------------------------------------------------------- failures, resume
def _counting(monkeypatch, fail_key=None):
    """Patch the point function (serial executor: same process); return the call list."""
    real = scan_mod.run_point
    calls = []

    def run_point(task):
        calls.append(task["key"])
        if task["key"] == fail_key:
            raise RuntimeError("injected failure")
        return real(task)

    monkeypatch.setattr(scan_mod, "run_point", run_point)
    return calls


def test_failed_point_is_recorded_and_retried(serial, tmp_path, monkeypatch):
    spec = ScanSpec(**TINY)
    bad = spec.points()[1]["key"]
    calls = _counting(monkeypatch, fail_key=bad)
    rows = scan(spec, tmp_path, executor=LocalExecutor(1), progress=False)
    assert len(calls) == 4
    row = {r["key"]: r for r in rows}
    assert row[bad]["status"] == "failed"
    assert row[bad]["error"] == "RuntimeError: injected failure"
    assert row[bad]["field"] is None and row[bad]["phase_eq3"] == "hexagonal"
    others = [r for r in rows if r["key"] != bad]
    assert all(r["status"] == "finished" and (tmp_path / r["field"]).is_file() for r in others)
    assert_same_rows(others, [r for r in serial[0] if r["key"] != bad])
    assert "FAIL / hex" in format_table(rows)

    # resumed: only the failed point runs again, and now it works
    calls.clear()
    monkeypatch.undo()
    calls = _counting(monkeypatch)
    rows = scan(spec, tmp_path, executor=LocalExecutor(1), progress=False)
    assert calls == [bad]
    assert_same_rows(rows, serial[0])
    assert len((tmp_path / "points.csv").read_text().splitlines()) == 1 + 4  # header + rows


_KILLED_SCAN = textwrap.dedent(
    """
    import json, os, sys
    from gsh_pypde.workflows import scans as m
    from gsh_pypde.workflows.executors import LocalExecutor

    real, calls = m.run_point, []

    def run_point(task):
        if len(calls) == int(sys.argv[3]):
            os._exit(3)  # a hard kill: no cleanup, no finally blocks
        calls.append(task["key"])
        return real(task)

    m.run_point = run_point
    spec = m.ScanSpec(**json.loads(sys.argv[2]))
    m.scan(spec, sys.argv[1], executor=LocalExecutor(1), progress=False)
    """
)


def test_killed_scan_resumes_without_rerunning(serial, tmp_path, monkeypatch):
    spec = ScanSpec(**TINY)
    env = {**os.environ, **SINGLE_THREAD_ENV}
    proc = subprocess.run(
        [sys.executable, "-c", _KILLED_SCAN, str(tmp_path), json.dumps(spec.to_dict()), "2"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 3, proc.stderr
    journal = tmp_path / "points.jsonl"
    before = [json.loads(x) for x in journal.read_text().splitlines()]
    assert len(before) == 2
    with journal.open("a") as fh:  # and a row cut short by a kill while appending
        fh.write('{"key": "eta0.328_Rh320_se4", "status": "fini')

    calls = _counting(monkeypatch)
    rows = scan(spec, tmp_path, executor=LocalExecutor(1), progress=False)
    done = {r["key"] for r in before}
    assert sorted(calls) == sorted(p["key"] for p in spec.points() if p["key"] not in done)
    assert len(rows) == 4
    kept = {r["key"]: r.to_dict() for r in rows if r["key"] in done}
    assert kept == {r["key"]: r for r in before}  # unchanged, wall_time_s included
    lines = [json.loads(x) for x in journal.read_text().splitlines()]  # all valid again
    assert len(lines) == 4
    assert_same_rows(rows, serial[0])

    calls.clear()
    assert scan(spec, tmp_path, executor=LocalExecutor(1), progress=False) == rows
    assert calls == []  # complete: nothing reruns


def test_spec_mismatch_raises(serial, tmp_path):
    _, out = serial
    with pytest.raises(ValueError, match=r"other settings \(differs in: t_end\)"):
        scan(ScanSpec(**{**TINY, "t_end": 500.0}), out, executor=LocalExecutor(0))
    with pytest.raises(ValueError, match="sigma_e"):
        scan(ScanSpec(**{**TINY, "sigma_e": (0.5,)}), out, executor=LocalExecutor(0))
    (tmp_path / "points.jsonl").write_text("")  # a journal of unknown provenance
    with pytest.raises(ValueError, match="no spec.json"):
        scan(ScanSpec(**TINY), tmp_path, executor=LocalExecutor(0))


# ---------------------------------------------------------------------- sphere, CLI
def test_sphere_point(tmp_path):
    """The sphere geometry runs through the same path (R/h = 20: lmax 31, cheap)."""
    spec = ScanSpec(R_over_h=(20.0,), sigma_e=(4.0,), geometry="sphere", t_end=300.0)
    (row,) = scan(spec, tmp_path, executor=LocalExecutor(0), progress=False)
    lmax = math.ceil(LMAX_PER_KR * GSHParameters.from_dimensionless(eta=0.328, kappa=0.05).k_c * 20)
    assert row["status"] in ("finished", "steady") and row["grid"].startswith(f"lmax {lmax} ")
    state, _ = read_field(tmp_path / row["field"])
    assert state.grid.radius == 20.0
    # energy per area: the sphere's area is 4 pi R^2 (exact up to round-off)
    np.testing.assert_allclose(row["energy"] / row["energy_density"], 4 * math.pi * 400, rtol=1e-12)


def test_cli(serial, tmp_path, capsys, monkeypatch):
    tiny = ["--R-over-h", "20", "320", "--sigma-e", "0.5", "4", "--size", "30"]
    argv = ["scan", *tiny, "--t-end", "400", "--workers", "1", "--out", str(tmp_path), "--json"]
    assert main(argv) == 0
    assert_same_rows(json.loads(capsys.readouterr().out), serial[0])

    _counting(monkeypatch, fail_key=ScanSpec(**TINY).points()[0]["key"])
    argv = ["scan", *tiny, "--t-end", "300", "--workers", "0", "--out", str(tmp_path / "b")]
    assert main(argv) == 1  # one point failed
    assert "1 failed" in capsys.readouterr().out

    for bad, name in [
        (["--R-over-h", "0.5"], "R_over_h"),
        (["--eta", "7"], "eta"),
        (["--workers", "-2"], "workers"),
        (["--workers", "2", "--dask", "tcp://127.0.0.1:1"], "dask"),
        (["--tolerance", "3"], "tolerance"),
        (["--geometry", "sphere", "--size", "30"], "--size does not apply"),
        (["--lmax", "30"], "--lmax does not apply"),
    ]:
        assert main(["scan", *bad, "--out", str(tmp_path / "c"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert name in err and len(err.strip().splitlines()) == 1, err


# ---------------------------------------------------------------------- slow
@pytest.mark.slow
def test_default_resolution_matches_eq3_far_from_boundaries(tmp_path):
    """Default patches and t_end: hexagons deep in the hexagonal region, labyrinths deep
    in the labyrinthine one (on two local processes)."""
    spec = dataclass_replace(default_spec(), R_over_h=(20.0, 320.0), sigma_e=(1.0, 4.0))
    rows = scan(spec, tmp_path, executor=LocalExecutor(2), progress=False)
    got = {(r["R_over_h"], r["sigma_e"]): r["morphology"] for r in rows}
    assert got[20.0, 1.0] == got[20.0, 4.0] == "hexagonal"
    assert got[320.0, 1.0] == got[320.0, 4.0] == "labyrinth"


def dataclass_replace(obj, **changes):
    import dataclasses

    return dataclasses.replace(obj, **changes)


@pytest.mark.slow
def test_sigkill_of_a_parallel_scan(tmp_path):
    """A real SIGKILL of a scan on two processes (its whole process group) loses only the
    points that were running."""
    import signal
    import time

    spec = dataclass_replace(default_spec(), R_over_h=(40.0, 80.0, 160.0), sigma_e=(1.0, 4.0))
    code = (
        "import json, sys\n"
        "from gsh_pypde.workflows.scans import ScanSpec, scan\n"
        "from gsh_pypde.workflows.executors import LocalExecutor\n"
        "if __name__ == '__main__':\n"
        "    scan(ScanSpec(**json.loads(sys.argv[2])), sys.argv[1],\n"
        "         executor=LocalExecutor(2), progress=False)\n"
    )
    script = tmp_path / "run_scan.py"
    script.write_text(code)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, str(script), str(out), json.dumps(spec.to_dict())],
        env={**os.environ, **SINGLE_THREAD_ENV},
        start_new_session=True,  # its own process group, killed as a whole below
    )
    journal = out / "points.jsonl"
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if journal.is_file() and journal.read_text().count("\n") >= 1:
                break
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = {json.loads(x)["key"]: x for x in journal.read_text().splitlines()}
    assert 1 <= len(before) < spec.n_points
    rows = scan(spec, out, executor=LocalExecutor(0), progress=False)
    assert len(rows) == spec.n_points
    for r in rows:
        if r["key"] in before:
            assert r.to_dict() == json.loads(before[r["key"]])


def test_predictions_outside_their_range_are_marked(caplog):
    """Regression: a point with a <= 0 (R/h = 40, Sigma_e = 24) printed its Eq. 3 phase
    and the table 'lab / lab' like any prediction; only the CSV's warnings said so."""
    from gsh_pypde.workflows.scans.point import base_row

    spec = ScanSpec(
        R_over_h=(40.0,), sigma_e=(1.0, 24.0), geometry_options={"size": 30.0}, t_end=10.0
    )
    rows = []
    for task in spec.points():
        row = base_row(task)
        row.morphology, row.status = "labyrinth", "finished"
        rows.append(row)
    assert [r.in_range for r in rows] == [True, False]  # a <= 0 from Sigma_e = 3.33 on
    text = format_table(rows)
    assert "lab / lab*" in text and "outside the closed forms' range" in text
    assert text.count("lab*") == 1  # Sigma_e = 1 is a plain prediction


def test_a_scan_stopped_at_once_is_not_recorded_as_finished(tmp_path, monkeypatch):
    """Regression: a second Ctrl-C (KeyboardInterrupt through the scan) left a
    summary.json saying 'finished' with resume false."""

    def stopped_at_once(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(scan_mod, "_collect", stopped_at_once)
    with pytest.raises(KeyboardInterrupt):
        scan(ScanSpec(**TINY), tmp_path, executor=LocalExecutor(0), progress=False)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["resume"] is True


def test_a_point_that_ends_after_a_stop_request_is_kept(tmp_path, monkeypatch):
    """Regression: a point that finished after Ctrl-C arrived was thrown away (the stop
    was checked before the result was recorded), so an interrupted scan said "0 of 4
    points done" although its first points had finished."""
    import os
    import signal

    real = scan_mod.run_point

    def run_point(task):
        result = real(task)
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C while this point was running
        return result

    monkeypatch.setattr(scan_mod, "run_point", run_point)
    res = scan(ScanSpec(**TINY), tmp_path, executor=LocalExecutor(0), progress=False)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert res.status == "interrupted" and summary["status"] == "interrupted"
    assert summary["done"] == 1 and len(res.rows) == 1
    assert res.rows[0].status in ("finished", "steady")
