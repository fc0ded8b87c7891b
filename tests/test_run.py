"""`gsh-pypde run` / run_scene: outputs, resume after interruption, blow-up handling."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pde
import pytest

from gsh_pypde.cli import main
from gsh_pypde.grids import field_extrema
from gsh_pypde.tools.io import read_field
from gsh_pypde.workflows.run import RunConfig, load_scene_file, run_scene
from gsh_pypde.workflows.simulate import choose_planar_grid

# a small, quick planar scene: 4 wavelengths at 8 points per wavelength = 32^2
SMALL = {"scene": {"eta": 0.328, "R_over_h": 40, "sigma_e": 1.0}, "size": 35.6, "n": 32}


def read_csv(path):
    with open(path, newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def test_outputs(tmp_path):
    res = run_scene(RunConfig(**SMALL, t_end=100.0, steady_rtol=0), tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("energy", "amplitude", "u_min", "u_max", "t_end", "steps", "wall_time_s"):
        assert s[key] is not None, key
    assert s["status"] == "finished" and s["t_end"] == pytest.approx(100.0)
    assert s["parameters"]["gamma0"] == pytest.approx(-0.083002, rel=1e-5)
    # what the patch models, said plainly: the sphere's coefficients on a flat patch
    assert "not a piece of the sphere" in s["model"]["description"]
    assert (
        s["resolution"]["shape"][0] == 32 and "points per wavelength" in s["resolution"]["reason"]
    )
    field = pde.ScalarField.from_file(str(tmp_path / "field.h5"))
    np.testing.assert_array_equal(field.data, res.state.data)
    # U of the band-limited field (grids.field_extrema), at least that of the samples
    lo, hi = field_extrema(field)
    assert s["amplitude"] == pytest.approx(hi - lo) and s["amplitude"] >= np.ptp(field.data)
    assert (s["u_min"], s["u_max"]) == pytest.approx((lo, hi))
    rows = read_csv(tmp_path / "timeseries.csv")
    assert rows[0]["t"] == 0.0 and rows[-1]["t"] == pytest.approx(100.0)
    assert set(rows[0]) == {"t", "energy", "amplitude", "u_min", "u_max", "rms"}
    assert (tmp_path / "field.png").stat().st_size > 1000


def test_grid_from_physics():
    from gsh_pypde import GSHParameters

    p = GSHParameters.from_dimensionless(eta=0.328)
    (Lx, Ly), (nx, ny), reason = choose_planar_grid(p, None, None)
    # whole cells of the hexagonal lattice of SI Eq. 71 in both directions
    cell_x, cell_y = 4 * np.pi / p.k_c, 4 * np.pi / (np.sqrt(3) * p.k_c)
    assert Lx / cell_x == pytest.approx(round(Lx / cell_x)) and Lx > 0.5 * 12 * p.wavelength
    assert Ly / cell_y == pytest.approx(round(Ly / cell_y))
    assert nx * p.wavelength / Lx >= 8 and nx % 2 == 0  # >= 8 points per wavelength, even
    assert abs(Lx / nx - Ly / ny) < 0.2 * Lx / nx  # nearly square cells
    assert "8 points per wavelength" in reason


def test_resume_matches_straight_run(tmp_path):
    """Fixed dt: a run stopped at t = 40 and resumed to 80 equals one run to 80."""
    cfg = {**SMALL, "dt": 0.5, "steady_rtol": 0}
    straight = run_scene(RunConfig(**cfg, t_end=80.0), tmp_path / "a", progress=False)
    run_scene(RunConfig(**cfg, t_end=40.0), tmp_path / "b", progress=False)
    resumed = run_scene(RunConfig(**cfg, t_end=80.0), tmp_path / "b", progress=False)
    assert resumed.summary["t_start"] == pytest.approx(40.0)
    # same steps from the same state; only the order of floating point work differs
    np.testing.assert_allclose(resumed.state.data, straight.state.data, rtol=0, atol=1e-10)
    t = [r["t"] for r in read_csv(tmp_path / "b" / "timeseries.csv")]
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(80.0)
    # a finished run asked again does nothing, and leaves its files as they were
    files = {p.name: p.read_bytes() for p in (tmp_path / "b").iterdir() if p.is_file()}
    again = run_scene(RunConfig(**cfg, t_end=80.0), tmp_path / "b", progress=False)
    assert again.status == "finished" and again.t == pytest.approx(80.0)
    assert again.summary == resumed.summary | {"wall_time_s": again.summary["wall_time_s"]}
    assert files == {p.name: p.read_bytes() for p in (tmp_path / "b").iterdir() if p.is_file()}


def test_other_settings_refused(tmp_path):
    run_scene(RunConfig(**SMALL, t_end=10.0), tmp_path, progress=False)
    with pytest.raises(ValueError, match="other settings"):
        run_scene(RunConfig(**{**SMALL, "seed": 5}, t_end=10.0), tmp_path, progress=False)


KILLED = {
    "planar": ["--eta", "0.328", "--R-over-h", "40", "--sigma-e", "1", "--size", "35.6",
               "--n", "32", "--dt", "0.5"],
    "torus": ["--geometry", "torus", "--R1", "16", "--R2", "6", "--a", "0.007",
              "--accuracy", "draft"],
}  # fmt: skip


@pytest.mark.parametrize(
    "geometry",
    # the torus (9 s) with the slow tests; the planar patch keeps the kill in the default run
    ["planar", pytest.param("torus", marks=pytest.mark.slow)],
)
def test_killed_run_resumes(tmp_path, geometry):
    """A run killed with SIGKILL resumes from its checkpoint and loses nothing (the torus
    too: it used to have no resume at all)."""
    out = tmp_path / "run"
    argv = [
        sys.executable, "-m", "gsh_pypde", "run", *KILLED[geometry], "--t-end", "20000",
        "--no-steady", "--quiet", "--out", str(out),
    ]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    ck = out / "checkpoint.h5"

    def checkpoint_time() -> float:
        try:
            return read_field(ck)[1]
        except (OSError, KeyError, ValueError):  # not written yet
            return 0.0

    deadline = time.time() + 120
    while checkpoint_time() <= 0 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert proc.poll() is None, proc.stderr.read().decode()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    t_ck = read_field(ck)[1]
    assert t_ck > 0
    argv[argv.index("20000")] = str(t_ck + 20)
    done = subprocess.run(argv + ["--json"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    s = json.loads(done.stdout)
    assert s["t_start"] == pytest.approx(t_ck) and s["t_end"] == pytest.approx(t_ck + 20)
    t = [r["t"] for r in read_csv(out / "timeseries.csv")]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)


def test_blow_up_keeps_last_good_state(tmp_path, capsys):
    """A huge initial amplitude (std 100 h) with a fixed dt = 1 makes the explicit cubic
    term unstable (dt c u^2 ~ 90 > 2): the run stops with status 'diverged', exit
    status 1, a message that says what to change, and a finite last good state."""
    status = main(
        ["run", "--eta", "0.328", "--size", "20", "--n", "16", "--t-end", "200",
         "--noise", "100", "--dt", "1", "--quiet", "--no-steady", "--out", str(tmp_path)]
    )  # fmt: skip
    assert status == 1
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "diverged" and "smaller fixed dt" in s["message"]
    field, t = read_field(tmp_path / "field.h5")
    assert np.all(np.isfinite(field.data)) and t == s["t_end"] < 200
    # adaptive steps cope with the same start
    status = main(
        ["run", "--eta", "0.328", "--size", "20", "--n", "16", "--t-end", "50",
         "--noise", "100", "--quiet", "--no-steady", "--out", str(tmp_path / "adaptive")]
    )  # fmt: skip
    assert status == 0


def test_scene_file_and_flags(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(
        "t_end = 20\nsize = 35.6\nn = 32\n[scene]\neta = 0.328\nR_over_h = 40\nsigma_e = 1.0\n"
    )
    data = load_scene_file(scene)
    assert data["scene"]["R_over_h"] == 40
    status = main(["run", str(scene), "--sigma-e", "2", "--json", "--out", str(tmp_path / "o")])
    out, _ = capsys.readouterr()
    assert status == 0
    s = json.loads(out)
    assert s["parameters"]["sigma_e"] == 2.0 and s["t_end"] == pytest.approx(20.0)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("t_end = 10\ncolour = 1\n", "unknown key"),
        ("t_end = \n", "not valid TOML"),
        ("geometry = 'cube'\n", "geometry"),
        ("t_end = -1\n", "t_end"),
        ("n = 2\n", "n = 2"),
        ("[scene]\neta = 7\n", "eta"),
    ],
)
def test_bad_scene_files(tmp_path, capsys, text, match):
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    status = main(["run", str(scene), "--out", str(tmp_path / "o"), "--quiet"])
    _, err = capsys.readouterr()
    assert status == 2 and match in err and len(err.strip().splitlines()) == 1


def test_a_directory_given_as_scene_file_is_named_as_one(tmp_path, capsys):
    """Regression: `gsh-pypde run /etc` said the scene file '/etc' did not exist."""
    assert main(["run", str(tmp_path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "is a directory, not a file" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--tol", "0"], "tol"),
        (["--dt", "-1"], "dt"),
        (["--tol", "1e-3", "--dt", "1"], "not allowed"),
        (["--n", "3"], "n = 3"),
        (["--geometry", "sphere"], "radius"),
        (["--size", "0"], "size"),
    ],
)
def test_bad_run_flags(tmp_path, capsys, argv, match):
    extra = ["--eta", "0.3"] if "sphere" in argv else []
    status = main(["run", *argv, *extra, "--out", str(tmp_path), "--quiet"])
    _, err = capsys.readouterr()
    assert status == 2 and match in err and "Traceback" not in err


def test_accuracy_presets(tmp_path):
    cfg = {"scene": SMALL["scene"], "size": 35.6, "t_end": 20.0, "steady_rtol": 0}
    draft = run_scene(RunConfig(**cfg, accuracy="draft"), tmp_path / "d", progress=False)
    high = run_scene(RunConfig(**cfg, accuracy="high"), tmp_path / "h", progress=False)
    assert draft.summary["accuracy"]["tolerance"] == 1e-3
    assert high.summary["accuracy"]["scheme"] == "etdrk4"
    ppw = [r.summary["resolution"]["points_per_wavelength"] for r in (draft, high)]
    assert ppw[0] == pytest.approx(6, rel=0.15) and ppw[1] == pytest.approx(12, rel=0.15)
    # an explicit setting wins over the preset
    mixed = RunConfig(**cfg, accuracy="high", tolerance=1e-3).settings()
    assert mixed["tolerance"] == 1e-3 and mixed["scheme"] == "etdrk4"
    with pytest.raises(ValueError, match="accuracy"):
        RunConfig(accuracy="sloppy")


def test_tolerance_and_fixed_dt_exclude_each_other():
    """Regression: both were accepted, the run took fixed steps and its summary recorded
    tolerance None (the command line already refused the pair)."""
    with pytest.raises(ValueError, match="tolerance .* dt .* exclude each other"):
        RunConfig(tolerance=1e-3, dt=1.0)
    assert RunConfig(dt=1.0).dt == 1.0 and RunConfig(tolerance=1e-3).tolerance == 1e-3


def test_under_resolution_warns(tmp_path):
    res = run_scene(
        RunConfig(**{**SMALL, "n": 12}, t_end=5.0, steady_rtol=0), tmp_path, progress=False
    )
    assert any("under-resolved" in w for w in res.summary["warnings"])


def _adaptive_reference(tmp_path):
    cfg = RunConfig(**SMALL, t_end=400.0, steady_rtol=0)  # adaptive (tolerance 1e-4)
    ref = run_scene(cfg, tmp_path / "ref")
    return cfg, ref, read_csv(tmp_path / "ref" / "timeseries.csv")


def test_adaptive_run_killed_after_a_checkpoint_resumes_exactly(tmp_path, monkeypatch):
    """Regression: checkpoints written during a run saved no step-controller state (the
    solver was never handed to the checkpoint tracker), so an adaptive run killed after
    one resumed with the initial step size and took other steps (5.5e-5 apart at the
    end); and the series lost the row at the checkpoint's time on resuming."""
    from gsh_pypde.workflows import run as run_module

    cfg, ref, ref_rows = _adaptive_reference(tmp_path)
    original = run_module._CheckpointTracker.handle

    def handle_then_die(self, field, t):
        original(self, field, t)
        if t > 200:
            raise RuntimeError("killed")  # the process dies after this checkpoint

    monkeypatch.setattr(run_module._CheckpointTracker, "handle", handle_then_die)
    with pytest.raises(RuntimeError, match="killed"):
        run_scene(cfg, tmp_path / "b")
    monkeypatch.setattr(run_module._CheckpointTracker, "handle", original)
    t_ck = read_field(tmp_path / "b" / "checkpoint.h5")[1]
    assert 200 < t_ck < 400
    resumed = run_scene(cfg, tmp_path / "b")
    assert resumed.summary["t_start"] == t_ck
    # the same steps from the same state and controller: equal to round-off
    np.testing.assert_allclose(resumed.state.data, ref.state.data, rtol=0, atol=1e-12)
    rows = read_csv(tmp_path / "b" / "timeseries.csv")
    assert [r["t"] for r in rows] == pytest.approx([r["t"] for r in ref_rows], abs=1e-9)


def test_adaptive_run_stopped_between_a_step_and_its_trackers_keeps_every_row(tmp_path):
    """Regression: a stop request checked right after a step that passed a tracker time,
    before the trackers ran, lost that row for good (the resumed tracker counted it as
    recorded)."""
    from gsh_pypde.workflows.monitor import RunMonitor

    cfg, ref, ref_rows = _adaptive_reference(tmp_path)

    class StopAfter200(RunMonitor):
        def check(self, t):
            if t > 200 and self.signal is None:
                self.request_stop()
            return super().check(t)

    stopped = run_scene(cfg, tmp_path / "b", monitor=StopAfter200(0.0, 400.0))
    assert stopped.status == "interrupted"
    run_scene(cfg, tmp_path / "b")
    rows = read_csv(tmp_path / "b" / "timeseries.csv")
    assert [r["t"] for r in rows] == pytest.approx([r["t"] for r in ref_rows], abs=1e-9)


def test_bad_scene_leaves_no_output_directory(tmp_path, monkeypatch, capsys):
    """Regression: the output directory was created before the scene was checked, so
    every refused command left an empty directory (15 of them after a few typos)."""
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--eta", "5", "--t-end", "10", "--quiet"]) == 2
    assert main(["run", "--geometry", "sphere", "--eta", "0.3", "--out", "o", "--quiet"]) == 2
    assert "eta" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_finished_run_extended_counts_both_legs(tmp_path):
    """The summary of a run extended to a later t_end counts the steps and wall time of
    the finished leg too (a review found them dropped: only the new leg was counted)."""
    cfg = {**SMALL, "steady_rtol": 0}
    first = run_scene(RunConfig(**cfg, t_end=20.0), tmp_path, progress=False).summary
    second = run_scene(RunConfig(**cfg, t_end=40.0), tmp_path, progress=False).summary
    assert second["t_start"] == pytest.approx(20.0) and second["legs"] == 2
    assert second["steps"] == first["steps"] + second["this_leg"]["steps"]


def test_a_patch_smaller_than_one_cell_says_it_was_rounded_up():
    """Regression: --size 0.001 said 'about the given 0.001 h' for an 18 h patch."""
    from gsh_pypde import GSHParameters

    p = GSHParameters.from_dimensionless(eta=0.328, sigma_e=1.0)
    (Lx, _), _, reason = choose_planar_grid(p, 0.001, None)
    assert Lx > 10 and "rounded up to one hexagon cell" in reason
