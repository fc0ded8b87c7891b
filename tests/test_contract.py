"""The run contract of every command: signals, time limits, flags that do not apply,
output paths, regimes, and the geometries' end-to-end CLI paths.

Signals are sent from the test to a real ``gsh-pypde`` process. Interrupted runs must
stop with their current state (not the initial one), say how to resume, exit 130 (SIGINT)
or 143 (SIGTERM), and resume to the result of an uninterrupted run.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pde
import pytest

from gsh_pypde import GSHParameters, analyze
from gsh_pypde.cli import main
from gsh_pypde.tools.io import Journal, read_field
from gsh_pypde.workflows.monitor import RunMonitor, format_duration
from gsh_pypde.workflows.run import RunConfig, default_out, run_scene
from gsh_pypde.workflows.simulate import random_state

# a small planar patch: 4 wavelengths, 32 x 30 points
PLANAR = ["--eta", "0.328", "--R-over-h", "40", "--sigma-e", "1", "--size", "35.6", "--n", "32"]
# a small torus (R1 = 16, R2 = 6) with the Fig. S2 coefficients at a = 0.007
TORUS_BASE = ["--geometry", "torus", "--R1", "16", "--R2", "6", "--accuracy", "draft"]
TORUS = [*TORUS_BASE, "--a", "0.007"]


def _cli(*argv: str) -> list[str]:
    return [sys.executable, "-m", "gsh_pypde", *argv]


def _interrupt_after_checkpoint(argv, out: Path, sig: int, timeout: float = 240.0):
    """Start ``argv``, wait for its first checkpoint, send ``sig``; (returncode, stderr)."""
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ck = out / "checkpoint.h5"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if ck.is_file():
            try:
                if read_field(ck)[1] > 0:
                    break
            except (OSError, KeyError, ValueError):  # being written
                pass
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


@pytest.mark.parametrize(
    ("geometry", "sig", "code"),
    [
        ("planar", signal.SIGINT, 130),
        # 39 s (the torus's set-up and steps): with the slow tests
        pytest.param("torus", signal.SIGTERM, 143, marks=pytest.mark.slow),
    ],
)
def test_signal_stops_at_the_current_state_and_resumes(tmp_path, geometry, sig, code):
    """SIGINT (planar) / SIGTERM (torus): exit 130 / 143, summary 'interrupted' /
    'terminated' with the time reached, the checkpoint holds that state (not the initial
    noise), one stderr line says how to resume; the same command again resumes and ends
    where an uninterrupted run ends (same steps: the controller state is restored;
    differences are round-off of the restart, amplified over the remaining steps)."""
    args = (PLANAR if geometry == "planar" else TORUS) + ["--no-steady", "--quiet"]
    t_end = "3000" if geometry == "planar" else "1000"
    out, ref = tmp_path / "run", tmp_path / "ref"
    argv = _cli("run", *args, "--t-end", t_end, "--out", str(out))
    status, err = _interrupt_after_checkpoint(argv, out, sig)
    assert status == code, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == ("interrupted" if sig == signal.SIGINT else "terminated")
    assert 0 < s["t_end"] < float(t_end) and s["resume"]
    state, t = read_field(out / "checkpoint.h5")
    assert t == pytest.approx(s["t_end"])
    # the state reached, not the initial noise (the bug: the torus saved its start)
    start = random_state(state.grid, s["noise"], 0).data
    assert np.max(np.abs(state.data - start)) > 0.1 * np.max(np.abs(start))
    assert "run the same command again to resume" in err
    assert "Traceback" not in err
    done = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    straight = subprocess.run(
        _cli("run", *args, "--t-end", t_end, "--out", str(ref)), capture_output=True, text=True
    )
    assert straight.returncode == 0, straight.stderr
    a, b = read_field(out / "field.h5")[0].data, read_field(ref / "field.h5")[0].data
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * np.max(np.abs(b)))


def test_time_limit_stops_cleanly_and_resumes(tmp_path, capsys):
    """--max-wall: status 'time limit', exit 3, checkpoint written, resumable."""
    out = tmp_path / "run"
    argv = [
        "run",
        *PLANAR,
        "--t-end",
        "1e7",
        "--no-steady",
        "--max-wall",
        "1.5",
    ]  # 1.5 s reach t ~ 6e4 here
    # compile the kernels first: a cold numba cache (a fresh checkout) beside another
    # test process took longer than the limit in the set-up (stopped at t = 0)
    assert main(["run", *PLANAR, "--t-end", "5", "--no-steady", "--out", str(tmp_path / "w"),
                 "--quiet"]) == 0  # fmt: skip
    status = main([*argv, "--out", str(out), "--quiet"])
    assert status == 3
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "time limit" and 0 < s["t_end"] < 1e7 and s["resume"]
    assert read_field(out / "checkpoint.h5")[1] == pytest.approx(s["t_end"])
    assert "to resume" in capsys.readouterr().err
    # regression: the series ended at its last scheduled row, before the stop
    rows = (out / "timeseries.csv").read_text().strip().splitlines()
    assert float(rows[-1].split(",")[0]) == pytest.approx(s["t_end"])
    # resumed with another limit: it continues from where it stopped
    assert main([*argv, "--out", str(out), "--quiet"]) == 3
    s2 = json.loads((out / "summary.json").read_text())
    assert s2["t_start"] == pytest.approx(s["t_end"])
    # regression: the summary counted only the last leg (steps, wall time)
    assert s2["legs"] == 2 and s2["this_leg"]["t_start"] == pytest.approx(s["t_end"])
    assert s2["steps"] == s["steps"] + s2["this_leg"]["steps"]
    assert s2["wall_time_s"] == pytest.approx(s["wall_time_s"] + s2["this_leg"]["wall_time_s"])
    ts = [float(r.split(",")[0]) for r in (out / "timeseries.csv").read_text().splitlines()[1:]]
    assert all(a < b for a, b in zip(ts, ts[1:], strict=False))  # one series, no repeats


def test_sweep_stops_on_a_signal_and_records_only_finished_values(tmp_path):
    """A sweep interrupted during a value: exit 130, that value is not in the journal,
    summary status 'interrupted'; rerun completes all values."""
    out = tmp_path / "sweep"
    argv = _cli(
        "sweep", "--R-over-h", "80", "--size", "30", "--up", "0.3", "1", "3", "--down", "1",
        "--t-relax", "100000", "--t-min", "20000", "--out", str(out), "--quiet",
    )  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    journal = out / "sweep.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_file() and journal.read_text().count("\n") >= 1:
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    rows = Journal(journal).rows()
    assert 1 <= len(rows) < 4 and all(r["status"] in ("finished", "steady") for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["values_done"] == len(rows)
    assert "to resume" in err


@pytest.mark.parametrize(
    "workers",
    # worker processes (8 s) with the slow tests; the parallel scan's stop stays in the
    # default run through test_reliability's max-wall test
    ["0", pytest.param("2", marks=pytest.mark.slow)],
)
def test_scan_stops_on_a_signal(tmp_path, workers):
    """A scan (in-process, or on two worker processes, which ignore Ctrl-C and are
    stopped by the scan) interrupted after its first point: exit 130, only finished points
    in the journal; rerun completes the rest without rerunning those."""
    out = tmp_path / "scan"
    argv = _cli(
        "scan", "--R-over-h", "40", "80", "160", "--sigma-e", "1", "4", "--size", "30",
        "--t-end", "20000", "--workers", workers, "--out", str(out), "--quiet",
    )  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    journal = out / "points.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_file() and journal.read_text().count("\n") >= 1:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    rows = Journal(journal).rows()
    assert 1 <= len(rows) < 6 and all(r["status"] in ("finished", "steady") for r in rows)
    assert "to resume" in err and "Traceback" not in err
    # regression: a scan wrote no summary.json; its status was on the console only
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["resume"] is True
    assert summary["points"] == 6 and summary["done"] == len(rows)


def test_killed_twice_sweep_journal_resumes(tmp_path):
    """Regression: a journal whose last line was cut by a kill gets the next row glued to
    it unless the torn line is removed first; then every later resume restarted there."""
    path = tmp_path / "sweep.jsonl"
    path.write_text('{"index": 0, "status": "finished"}\n{"index": 1, "sta')
    journal = Journal(path)  # a resume opens the journal: the torn line goes
    journal.append({"index": 1, "status": "finished"})
    assert [r["index"] for r in Journal(path).rows()] == [0, 1]
    with path.open("a") as fh:  # killed again while appending
        fh.write('{"index": 2, "st')
    Journal(path).append({"index": 2, "status": "finished"})
    assert [r["index"] for r in Journal(path).rows()] == [0, 1, 2]


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["run", "--geometry", "sphere", "--R-over-h", "40", "--size", "100"], "--size"),
        (["run", "--lmax", "50"], "--lmax"),
        (["run", "--geometry", "torus", "--size", "100"], "--size"),
        (["run", "--geometry", "torus", "--R-over-h", "40"], "--R-over-h"),
        (["run", "--R1", "80"], "--R1"),
        (["sweep", "--geometry", "sphere", "--size", "30"], "--size"),
        # regression: accepted and ignored (the summary named a setting never used); the
        # radial basis has products on its grid only
        (["run", "--geometry", "spherical-sym", "--dealias", "2"], "dealias"),
        (["run", "--geometry", "spherical-sym", "--scheme", "imex-ars222"], "scheme"),
    ],
)
def test_flags_that_do_not_apply_are_errors(tmp_path, capsys, argv, words):
    status = main([*argv, "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and words in err and "does not apply" in err
    assert len(err.strip().splitlines()) == 1


def test_every_geometry_gets_its_own_settings_directory(tmp_path, monkeypatch, capsys):
    """Default output directories come from the settings for every geometry (the torus
    used to write into runs/torus whatever its settings); an explicit directory with other
    settings is refused."""
    a = RunConfig(
        geometry="torus", R1=24.0, R2=8.0, scene={"gamma0": -0.079, "a": 0.007, "c": 0.075}
    )
    b = RunConfig(
        geometry="torus", R1=24.0, R2=8.0, scene={"gamma0": -0.079, "a": 0.016, "c": 0.075}
    )
    assert default_out(a) != default_out(b) and default_out(a).name.startswith("torus-")
    assert default_out(a) == default_out(RunConfig(**{**a.__dict__}))
    out = tmp_path / "t"
    run_scene(RunConfig(**{**a.__dict__, "t_end": 5.0, "accuracy": "draft"}), out)
    with pytest.raises(ValueError, match="other settings"):
        run_scene(RunConfig(**{**b.__dict__, "t_end": 5.0, "accuracy": "draft"}), out)


@pytest.mark.parametrize("command", ["run", "demo"])
def test_unusable_output_paths_are_one_line_errors(tmp_path, capsys, command):
    """An output path that is a file, a directory that cannot be created, a missing
    parent: exit 2 with one line, before anything runs."""
    a_file = tmp_path / "file"
    a_file.write_text("x")
    cases = [
        (str(a_file), "is a file"),
        ("/proc/nope", "cannot create"),
        (str(tmp_path / "missing" / "deeper"), "parent directory"),
        # regression: a path under a file said its parent "does not exist"
        (str(a_file / "sub"), f"{str(a_file)!r} is a file, not a directory"),
    ]
    for path, words in cases:
        extra = ["--t-end", "10"] if command == "run" else []
        status = main([command, *extra, "--out", path, "--quiet"])
        err = capsys.readouterr().err
        assert status == 2 and words in err and len(err.strip().splitlines()) == 1, err


def test_regime_monitor_in_params_and_run(tmp_path, capsys):
    """Outside the closed forms' range (a <= 0 at Sigma_e = 24, R/h = 40) the predictions
    are marked as such in `params` and the run's summary records the regime."""
    status = main(["params", "--eta", "0.328", "--R-over-h", "40", "--sigma-e", "24"])
    out = capsys.readouterr().out
    assert status == 0 and "OUTSIDE ITS RANGE" in out and "a = " in out and "<= 0" in out
    status = main(["params", "--eta", "0.328", "--R-over-h", "40", "--sigma-e", "1"])
    assert "OUTSIDE" not in capsys.readouterr().out
    res = run_scene(
        RunConfig(eta=0.328, R_over_h=40, sigma_e=24, size=35.6, n=32, t_end=5.0), tmp_path
    )
    reg = res.summary["regime"]
    assert reg["in_range"] is False and any("<= 0" in n for n in reg["notes"])


def test_sweep_reports_curvature_warnings_once_and_records_them(tmp_path, caplog):
    """Regression: sweeps silenced every warning. eta 0.09 at R/h 40 has a curvature
    correction of 0.28 (> 0.2): the warning is logged once for the sweep and recorded."""
    from gsh_pypde.workflows.sweeps import SweepSpec, sweep

    spec = SweepSpec(
        eta=0.09, R_over_h=40, geometry_options={"size": 40}, sigma_up=[0.5, 1.0], sigma_down=[1.0],
        t_relax=50, t_min=10,
    )  # fmt: skip
    with caplog.at_level("WARNING", logger="gsh_pypde"):
        result = sweep(spec, tmp_path, progress=False)
    logged = [r.getMessage() for r in caplog.records if "curvature" in r.getMessage()]
    assert len(logged) == 1, logged
    assert all(any("Table 1" in w or "curvature" in w for w in r.warnings) for r in result.rows)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert any("curvature" in w for w in summary["warnings"])


def test_summary_energy_uses_the_runs_dealiasing(tmp_path):
    """Regression: summary.json's energy was computed with dealias 'none' when the run used
    the preset's '2' (on a coarse patch the two differ by far more than round-off)."""
    res = run_scene(RunConfig(**{"scene": {"eta": 0.328, "R_over_h": 40, "sigma_e": 1.0}},
                              size=35.6, n=16, t_end=300.0, steady_rtol=0), tmp_path)  # fmt: skip
    from gsh_pypde import GSHPDE

    eq = GSHPDE(GSHParameters.from_dimensionless(eta=0.328, R_over_h=40, sigma_e=1.0))
    s = res.summary
    assert s["energy_dealias"] == "2"
    e2 = eq.energy(res.state, method="spectral", dealias="2")
    e0 = eq.energy(res.state, method="spectral", dealias="none")
    assert s["energy"] == pytest.approx(e2, rel=1e-12) and abs(e2 - e0) > 1e-6 * abs(e2)


def test_torus_blow_up_honours_the_contract(tmp_path, capsys):
    """Regression: a torus run that blew up ended in a traceback (exit 1, no files). Now:
    exit 1, the last good state in field.h5, the summary says what to change."""
    argv = ["run", *TORUS_BASE, "--a", "-5", "--dt", "40", "--t-end", "400"]
    status = main([*argv, "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err
    assert status == 1 and "Traceback" not in err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "diverged" and "smaller fixed dt" in s["message"]
    field, t = read_field(tmp_path / "field.h5")
    assert np.all(np.isfinite(field.data)) and t == s["t_end"] < 400


def test_spherical_sym_cli_path(tmp_path, capsys):
    """Regression: `run --geometry spherical-sym` crashed in the morphology step on the
    1D field, and --size was not the ball radius (50 and 60 both gave 26.7). Now it runs
    end to end, writes every file, and the radius is --size."""
    from gsh_pypde.workflows.simulate import make_grid

    params = GSHParameters.from_dimensionless(eta=0.328, sigma_e=1.0)
    for size in (50.0, 60.0):
        assert make_grid(params, "spherical-sym", size=size)[0].radius == size
    for size in (50.0,):
        out = tmp_path / f"ball{size:g}"
        argv = ["run", "--geometry", "spherical-sym", "--eta", "0.328", "--sigma-e", "1"]
        status = main([*argv, "--size", str(size), "--t-end", "50", "--out", str(out), "--quiet"])
        assert status == 0, capsys.readouterr().err
        s = json.loads((out / "summary.json").read_text())
        assert s["resolution"]["radius"] == size
        assert s["morphology"]["label"] == "radial profile"
        assert "not the curved film" in s["model"]["description"]
        field, t = read_field(out / "field.h5")
        assert field.grid.radius == size and t == pytest.approx(50.0)
        for name in ("timeseries.csv", "field.png", "checkpoint.h5"):
            assert (out / name).is_file()


def test_api_conveniences():
    """RunConfig takes scene keys directly; analyze results print short."""
    cfg = RunConfig(eta=0.328, R_over_h=40, sigma_e=1.0, geometry="sphere")
    assert cfg.scene == {"eta": 0.328, "R_over_h": 40, "sigma_e": 1.0}
    with pytest.raises(ValueError, match="given twice"):
        RunConfig(scene={"eta": 0.3}, eta=0.328)
    grid = pde.CartesianGrid([[0, 40], [0, 40]], [32, 32], periodic=True)
    x = grid.cell_coords[..., 0]
    res = analyze(pde.ScalarField(grid, np.cos(2 * np.pi * x / 8.9)), wavelength=8.9)
    assert len(repr(res)) < 300 and "labyrinth" in repr(res)


def test_progress_speaks_readable_units():
    assert format_duration(42) == "42 s"
    assert format_duration(200) == "3 min 20 s"
    assert format_duration(7900) == "2 h 11 min"
    assert format_duration(3 * 86400) == "3.0 days"
    assert format_duration(float("inf")) == "unknown"
    assert format_duration(0.5) == "0.5 s"  # regression: a 0.5 s limit read "0 s"


def test_progress_bar_reads_t_of_t_end(monkeypatch, capsys):
    """Regression: the bar read '| , t = 2713.9 of 3000, ETA 1 s' (tqdm puts ', ' before
    a postfix)."""
    import gsh_pypde.workflows.monitor as mon

    clock = [0.0]
    monkeypatch.setattr(mon.time, "monotonic", lambda: clock[0])
    with RunMonitor(0.0, 3000.0, progress=True, cost_warning=False) as m:
        for t in range(1, 4):
            clock[0] = float(t)
            m.check(1000.0 * t - 286.1)
    err = capsys.readouterr().err
    assert "| t = 2713.9 of 3000, ETA" in err and ", t =" not in err


def test_movie_flags_without_a_movie_are_refused(capsys):
    """Regression: --movie-frames and --fps without --movie were ignored (exit 0)."""
    for flag in (["--movie-frames", "5"], ["--fps", "5"], ["--movie-frames", "0"]):
        assert main(["run", *PLANAR, "--t-end", "1", "--quiet", *flag]) == 2
        assert f"{flag[0]} applies only with --movie" in capsys.readouterr().err


def test_absurd_cost_is_reported_up_front(caplog, monkeypatch):
    """Once the probe time has passed, an estimated cost above an hour is a warning that
    says what to change (the monitor's clock is faked here: t advances 1 per second)."""
    import gsh_pypde.workflows.monitor as mon

    clock = [0.0]
    monkeypatch.setattr(mon.time, "monotonic", lambda: clock[0])
    m = RunMonitor(0.0, 1e6, what_to_change="a smaller t_end")
    with caplog.at_level("WARNING", logger="gsh_pypde"):
        with m:
            for t in range(1, 34):
                clock[0] = float(t)
                assert m.check(float(t)) is None
    msgs = [r.getMessage() for r in caplog.records]
    assert len(msgs) == 1 and "days" in msgs[0] and "a smaller t_end" in msgs[0]
    assert m.estimate_s > 86400


def test_a_run_whose_steps_grow_is_not_reported_as_too_costly(caplog, monkeypatch):
    """Regression: a torus-mesh run to t = 20000 was reported after 5 s as needing
    4 h 20 min (the pace of its first, small steps: t = 3.7 after 5 s) and finished in
    41 s; another, at 8 vertices per wavelength, reached t = 4.7 after 11 s and took
    70 s. Here t grows by 0.4 per second for 20 s, then tenfold per 4 s, as adaptive
    steps do once the step size has grown."""
    import gsh_pypde.workflows.monitor as mon

    clock = [0.0]
    monkeypatch.setattr(mon.time, "monotonic", lambda: clock[0])
    m = RunMonitor(0.0, 2e4)
    with caplog.at_level("WARNING", logger="gsh_pypde"):
        with m:
            for k in range(1, 400):
                clock[0] = elapsed = 0.25 * k
                t = 0.4 * min(elapsed, 20.0) * 10.0 ** (max(elapsed - 20.0, 0.0) / 4)
                if t >= 2e4:
                    break
                assert m.check(t) is None
    assert not caplog.records


@pytest.mark.parametrize(
    ("argv", "word"),
    [
        (["--noise", "1e200"], "noise"),
        (["--size", "1e155"], "size"),
        (["--geometry", "torus", "--R1", "1e300", "--R2", "16"], "R1"),
    ],
)
def test_huge_values_are_refused_not_overflowed(argv, word, tmp_path, capsys):
    # regression (found by hypothesis under np.seterr(all='raise')): --noise 1e200 and
    # --size 1e155 overflowed in the energy tracker instead of being refused
    status = main(
        ["run", "--eta", "0.328", "--t-end", "1", "--quiet", "--out", str(tmp_path / "o"), *argv]
    )
    _, err = capsys.readouterr()
    assert status == 2 and word in err and "out of range" in err, err
    assert len(err.strip().splitlines()) == 1


def test_make_grid_refuses_huge_lengths():
    from gsh_pypde import GSHParameters
    from gsh_pypde.geometries import MAX_LENGTH, make_grid

    p = GSHParameters.from_dimensionless(eta=0.328, sigma_e=1.0)
    with pytest.raises(ValueError, match="size"):
        make_grid(p, "planar", size=10 * MAX_LENGTH)


def test_no_command_writes_into_another_ones_directory(tmp_path, capsys):
    """Regression: each command checked only its own settings file, so `run --out` a
    sweep's directory replaced the sweep's summary.json (and `sweep --out` a run's
    replaced the run's), and `run --out` wrote into any directory of the user's."""
    from gsh_pypde.tools.io import claim_output_dir

    run_dir = tmp_path / "run"
    assert main(["run", *PLANAR, "--t-end", "5", "--quiet", "--out", str(run_dir)]) == 0
    summary = (run_dir / "summary.json").read_text()
    code = main(["sweep", "--eta", "0.328", "--R-over-h", "40", "--up", "1", "--down", "0.5",
                 "--quiet", "--out", str(run_dir)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "holds files (" in err and "but no spec.json of a sweep" in err
    assert (run_dir / "summary.json").read_text() == summary  # untouched
    scan_dir = tmp_path / "scan"
    scan_dir.mkdir()
    claim_output_dir(scan_dir, "spec.json", "scan", {"R_over_h": [40]})  # a scan's record
    code = main(["sweep", "--eta", "0.328", "--R-over-h", "40", "--up", "1", "--down", "0.5",
                 "--quiet", "--out", str(scan_dir)])  # fmt: skip
    assert code == 2 and "holds a scan, not a sweep" in capsys.readouterr().err
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "mydata.txt").write_text("keep me")
    assert main(["run", *PLANAR, "--t-end", "5", "--quiet", "--out", str(mine)]) == 2
    assert "holds files (mydata.txt)" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["mydata.txt"]


def test_a_signal_while_the_files_are_written_waits_for_them(tmp_path, monkeypatch, caplog):
    """Regression: a Ctrl-C that arrived after the last step, while field.png and
    summary.json were written, raised KeyboardInterrupt there (the monitor's handler was
    already removed): no summary.json, and the CLI spoke of a second Ctrl-C."""
    import os

    from gsh_pypde.workflows import run as run_module

    original = run_module._write_outputs

    def write_with_a_signal(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)  # handled synchronously by the main thread
        return original(*args, **kwargs)

    monkeypatch.setattr(run_module, "_write_outputs", write_with_a_signal)
    out = tmp_path / "r"
    cfg = RunConfig(scene={"eta": 0.328, "R_over_h": 40, "sigma_e": 1}, size=35.6, n=32,
                    t_end=5.0, steady_rtol=0)  # fmt: skip
    with caplog.at_level("WARNING", logger="gsh_pypde"):
        res = run_scene(cfg, out)
    assert res.status == "finished" and res.exit_code == 0
    assert json.loads((out / "summary.json").read_text())["status"] == "finished"
    assert "SIGINT arrived after the run had finished: its files are complete" in caplog.text


def test_params_of_raw_coefficients_state_the_phase_once(capsys):
    """Regression: 'phase  bistable (normal form (SI Eq. 75))  bistable (normal form, SI
    Eq. 75)': the same criterion twice for raw coefficients."""
    main(["params", "--gamma0", "-0.08", "--a", "0.0151", "--c", "0.0095", "--R-over-h", "80"])
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("phase"))
    assert line.count("normal form") == 1


def test_a_finished_run_run_again_keeps_its_files(tmp_path, capsys):
    """Regression: running a finished run's command again printed 'steps = None',
    rewrote summary.json without its solver information (and with the finite-difference
    energy) and dropped the last row of timeseries.csv."""
    out = tmp_path / "r"
    argv = ["run", *PLANAR, "--t-end", "5", "--out", str(out)]
    assert main(argv) == 0
    files = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    first = capsys.readouterr().out.splitlines()[0]
    assert main(argv) == 0
    assert files == {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    again = capsys.readouterr().out.splitlines()[0]
    assert again == first and "steps = None" not in again  # the finished run's own line


def test_a_signal_during_the_solver_set_up_stops_at_once(tmp_path, monkeypatch):
    """Regression: a signal during a long set-up (transform plans, compiled kernels: a
    minute on large spheres) waited for the first step. It now stops the set-up, the run
    ends 'interrupted' at its initial time, and a rerun completes it. The set-up is made
    long here by a hook that sends the signal and then sleeps 30 s."""
    import os
    import signal
    import time

    from gsh_pypde.solvers import SpectralETDSolver

    setup = SpectralETDSolver._setup

    def slow_setup(self, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(30.0)  # the handler interrupts the sleep
        return setup(self, *args, **kwargs)

    monkeypatch.setattr(SpectralETDSolver, "_setup", slow_setup)
    config = RunConfig(eta=0.328, R_over_h=40, sigma_e=1.0, size=20.0, n=16, t_end=20.0)
    wall0 = time.perf_counter()
    res = run_scene(config, tmp_path)
    assert time.perf_counter() - wall0 < 10.0  # not the 30 s of the set-up
    assert res.status == "interrupted" and res.t == 0.0 and res.exit_code == 130
    monkeypatch.setattr(SpectralETDSolver, "_setup", setup)
    again = run_scene(config, tmp_path)
    assert again.status in ("finished", "steady") and again.t > 0


def test_max_wall_during_the_solver_set_up_stops_it(tmp_path, monkeypatch):
    """Regression: --max-wall 30 at lmax 1000 stopped after 105 s: the limit was polled
    at steps only. A timer now ends a set-up that outlasts it (status 'time limit',
    resumable). The set-up is made long here by a hook that sleeps 30 s."""
    import time

    from gsh_pypde.solvers import SpectralETDSolver

    setup = SpectralETDSolver._setup

    def slow_setup(self, *args, **kwargs):
        time.sleep(30.0)  # the timer interrupts the sleep
        return setup(self, *args, **kwargs)

    monkeypatch.setattr(SpectralETDSolver, "_setup", slow_setup)
    config = RunConfig(
        eta=0.328, R_over_h=40, sigma_e=1.0, size=20.0, n=16, t_end=20.0, max_wall=1.0
    )
    wall0 = time.perf_counter()
    res = run_scene(config, tmp_path)
    assert time.perf_counter() - wall0 < 10.0
    assert res.status == "time limit" and res.t == 0.0 and res.exit_code == 3
