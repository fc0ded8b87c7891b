"""The growing field series (series.h5) of a run, and the pieces large spheres need."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pde
import pytest

from gsh_pypde.grids import SphereSurfaceGrid
from gsh_pypde.grids.sht import colatitudes
from gsh_pypde.grids.sphere_basis import (
    LARGE_DEALIAS_LMAX,
    SphereBasis,
    _local_maxima,
    _sphere_candidates,
)
from gsh_pypde.tools.io import FieldSeries, read_field, read_series_frame, read_series_times


def _field(seed=0, lmax=15):
    grid = SphereSurfaceGrid(radius=10.0, lmax=lmax)
    return pde.ScalarField(grid, np.random.default_rng(seed).normal(size=grid.shape))


def test_series_frames_read_back_and_a_resume_keeps_the_frames_before_it(tmp_path):
    path = tmp_path / "series.h5"
    f = _field()
    with FieldSeries(path, f) as series:
        for i in range(4):
            assert series.append(f * i, float(i))
        assert not series.append(f, 2.5)  # not after the last frame: skipped
        np.testing.assert_array_equal(read_series_times(path), [0, 1, 2, 3])
    frame, t = read_series_frame(path, 2)
    assert t == 2.0 and frame.grid == f.grid
    # stored as float32: 2^-24 relative, of values up to 2 * max|u| < 10
    np.testing.assert_allclose(frame.data, 2 * f.data, rtol=0, atol=10 * 2.0**-23)
    with pytest.raises(ValueError, match="outside the 4 complete frames"):
        read_series_frame(path, 4)
    with FieldSeries(path, f, keep_until=1.5) as series:  # a run resumed at t = 1.5
        assert series.count == 2
        series.append(f, 1.75)
    np.testing.assert_array_equal(read_series_times(path), [0, 1, 1.75])
    with h5py.File(path, "r") as fh:  # closed: an ordinary HDF5 file
        assert fh["u"].shape[0] == 3


def test_a_missing_series_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        read_series_times(tmp_path / "none.h5")
    (tmp_path / "bad.h5").write_text("not hdf5")
    with pytest.raises(ValueError, match="damaged"):
        read_series_frame(tmp_path / "bad.h5")


PLANAR = ["--eta", "0.328", "--R-over-h", "40", "--sigma-e", "1", "--size", "35.6",
          "--n", "32", "--dt", "0.5"]  # fmt: skip


def test_series_is_read_while_the_run_writes_it_and_after_a_kill(tmp_path):
    """A reader opens series.h5 while the run appends to it and reads the frames so
    far; a SIGKILL at an arbitrary instant leaves the complete frames readable, and the
    resumed run keeps those before its checkpoint and ends with a closed file."""
    out = tmp_path / "run"
    path = out / "series.h5"
    argv = [
        sys.executable, "-m", "gsh_pypde", "run", *PLANAR, "--t-end", "40000",
        "--no-steady", "--quiet", "--out", str(out),
    ]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def times() -> np.ndarray:
        try:
            return read_series_times(path)
        except ValueError:  # not created yet
            return np.zeros(0)

    deadline = time.time() + 180
    while len(times()) < 3 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.1)
    assert proc.poll() is None, proc.stderr.read().decode()  # still writing
    live = times()
    frame, t = read_series_frame(path, -1)
    assert len(live) >= 3 and t == live[-1] and np.all(np.isfinite(frame.data))
    time.sleep(0.3)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    after = times()
    assert len(after) >= len(live) and np.all(np.diff(after) > 0)
    np.testing.assert_array_equal(after[: len(live)], live)
    for i in range(len(after)):  # every complete frame reads back
        assert np.all(np.isfinite(read_series_frame(path, i)[0].data))
    t_ck = read_field(out / "checkpoint.h5")[1]
    argv[argv.index("40000")] = str(t_ck + 20)
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    final = times()
    kept = after[after <= t_ck]
    np.testing.assert_array_equal(final[: len(kept)], kept)
    assert np.all(np.diff(final) > 0) and final[-1] == pytest.approx(t_ck + 20)
    with h5py.File(path, "r") as fh:  # the finished run closed it
        assert fh["u"].shape[0] >= len(final)


# ---------------------------------------------------------------------- large spheres
def test_gauss_colatitudes_equal_numpys():
    """Regression: numpy's leggauss (an eigenproblem) took 94 s at 2588 rings; ducc0's
    nodes must be the same points (to round-off: 5e-15 rad measured up to 257 rings)."""
    for n in (1, 2, 7, 64, 257):
        ref = np.arccos(-np.polynomial.legendre.leggauss(n)[0])
        np.testing.assert_allclose(colatitudes("GL", n), ref, rtol=0, atol=1e-13)


def test_candidate_maxima_of_noise_equal_a_brute_force_search():
    """Regression: with a noise field nearly every sample lies within the margin, and
    the numpy search over them took 10 minutes at lmax 1725; the compiled pass must find
    the same local maxima (periodic in phi, none past the poles)."""
    v = np.random.default_rng(3).normal(size=(40, 80))
    v[5, 7] = v[5, 8] = 10.0  # a tie: both count, as before
    for sign in (1.0, -1.0):
        w = sign * v
        pad = np.pad(w, ((1, 1), (0, 0)), constant_values=-np.inf)
        peak = np.ones(w.shape, dtype=bool)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di or dj:
                    nb = np.roll(pad, -dj, axis=1)[1 + di : 41 + di]
                    peak &= w >= nb
        expected = {tuple(i) for i in np.argwhere(peak)}
        found = {tuple(i) for i in _local_maxima(v, sign, -np.inf)}
        assert found == expected
        top = _sphere_candidates(v, 1e9, sign)
        vals = w[top[:, 0], top[:, 1]]
        best = np.sort([w[i] for i in expected])[::-1][: len(top)]
        np.testing.assert_array_equal(vals, best)


def test_large_spheres_default_to_the_three_halves_rule():
    """'auto' dealiasing is '2' below LARGE_DEALIAS_LMAX and '3/2' from it on (the
    accuracy of both is measured in benchmarks/large_sphere.py --accuracy)."""
    for lmax, rule in ((LARGE_DEALIAS_LMAX - 1, "2"), (LARGE_DEALIAS_LMAX, "3/2")):
        grid = SphereSurfaceGrid(radius=400.0, lmax=lmax)
        assert SphereBasis.from_grid(grid).best_dealias() == rule


def test_a_run_without_progress_bar_logs_its_progress_with_an_eta(caplog, monkeypatch):
    """A long run written to a log file (no terminal, no bar) says every LOG_SECONDS how
    far it is and its ETA; here t advances 10 per second of a faked clock, to 2000."""
    import gsh_pypde.workflows.monitor as mon

    clock = [0.0]
    monkeypatch.setattr(mon.time, "monotonic", lambda: clock[0])
    m = mon.RunMonitor(0.0, 2000.0)
    with caplog.at_level("INFO", logger="gsh_pypde"), m:
        for second in range(1, 131):
            clock[0] = float(second)
            assert m.check(10.0 * second) is None
    lines = [r.getMessage() for r in caplog.records if "ETA" in r.getMessage()]
    assert len(lines) == 130 // int(mon.LOG_SECONDS)
    # at t = 600 after 60 s, 1400 to go at 10 per second: 140 s (2 min 20 s)
    assert lines[0].startswith("t = 600 of 2000") and "2 min 20 s" in lines[0]


def test_steps_growing_for_minutes_are_not_reported_as_too_costly(caplog, monkeypatch):
    """Regression: R/h 1000 on a loaded machine was reported at t = 1.9 after 6 min as
    needing 1.7 days (its first steps of 0.1 took 10 s each); the step then grew 450-fold
    and the run took 45 min. Here t = 0.1 * 1.5**k after 10 k seconds."""
    import gsh_pypde.workflows.monitor as mon

    clock = [0.0]
    monkeypatch.setattr(mon.time, "monotonic", lambda: clock[0])
    m = mon.RunMonitor(0.0, 2000.0)
    with caplog.at_level("WARNING", logger="gsh_pypde"), m:
        for k in range(1, 30):
            clock[0] = 10.0 * k
            t = min(0.1 * 1.5**k, 2000.0)
            assert m.check(t) is None
    assert not [r for r in caplog.records if r.levelname == "WARNING"]
