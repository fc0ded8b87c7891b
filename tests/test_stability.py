"""Stability matrix over the extremes of the parameters (issue: speed against accuracy).

Every case either runs with bounded, finite output or stops with status 'diverged' and a
message saying what to change; no NaN or inf ever reaches an output file. Scenes far
outside the range of the theory (e.g. eta = 1e-3 at R/h = 5: a wavelength of 0.74 h and a
curvature correction of 7e3) can need hours; the cases run under a wall-time limit, and
only a scene that the regime monitor reports as outside the closed forms' range may hit
it (status "time limit", resumable).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import warnings

import h5py
import numpy as np
import pytest

from gsh_pypde.tools.io import read_field
from gsh_pypde.workflows.run import RunConfig, run_scene

ETAS = [1e-3, 0.05, 0.328, 1.0]
#: wall-time limit of a case (s): the in-range cases take 1-8 s on a loaded machine
WALL_LIMIT = 30.0
RADII = [5.0, 40.0, 1e4, None]  # None: planar
SIGMAS = [-0.5, 1.0, 20.0]


def check_outputs(out, summary):
    """No NaN/inf in any output; diverged runs explain themselves."""
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    s = json.loads(text)
    assert s["status"] in ("finished", "diverged", "time limit"), s["status"]  # no steady stop
    if s["status"] == "time limit":
        assert not s["regime"]["in_range"] and s["resume"], s["regime"]
    field, t = read_field(out / "field.h5")
    assert np.all(np.isfinite(field.data)) and math.isfinite(t)
    # a run that diverges before its first checkpoint has none (field.h5 keeps the
    # last good state); every other run has one
    ck = out / "checkpoint.h5"
    assert ck.is_file() or s["status"] == "diverged"
    if ck.is_file():
        with h5py.File(ck) as fh:
            assert np.all(np.isfinite(fh["data"][...]))
    with open(out / "timeseries.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            assert all(math.isfinite(float(v)) for v in row.values())
    if s["status"] == "diverged":
        assert "Try" in s["message"] or "smaller" in s["message"], s["message"]
    else:
        assert math.isfinite(s["energy"])
        # bounded by the scene's own amplitude scale u* (1 + sqrt|1-A| + |B|) of the normal
        # form (stripes reach ~1.15 u* sqrt(1-A), hexagons ~0.4 B u* + 1.6 u* sqrt(1-A);
        # a factor 10 leaves room for the strongly nonlinear corrections)
        p = s["parameters"]
        scale = p["u_star"] * (1 + math.sqrt(abs(1 - p["A"])) + abs(p["B"]))
        assert s["amplitude"] < 10 * scale, (s["amplitude"], scale)
    return s


def scene(eta, R, sigma):
    d = {"eta": eta, "sigma_e": sigma}
    if R is not None:
        d["R_over_h"] = R
    return d


def run_case(tmp_path, name, **kw):
    out = tmp_path / name
    cfg = {"t_end": 400.0, "steady_rtol": 0, "size": None, "n": 24, "max_wall": WALL_LIMIT, **kw}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # validity / under-resolution warnings expected
        res = run_scene(RunConfig(**cfg), out, progress=False)
    return check_outputs(out, res.summary)


# a pairwise-covering subset for the default run; the full product is marked slow
PAIRWISE = [
    # 31 s (the stiffest case: eta 1e-3 on a small sphere): with the slow tests
    pytest.param(1e-3, 5.0, 1.0, marks=pytest.mark.slow),
    (1e-3, 1e4, 20.0),
    (1e-3, None, -0.5),
    (0.05, 5.0, -0.5),
    (0.05, 40.0, 20.0),
    (0.05, None, 1.0),
    (0.328, 5.0, 20.0),
    (0.328, 40.0, 1.0),
    (0.328, 1e4, -0.5),
    (1.0, 40.0, -0.5),
    (1.0, 1e4, 1.0),
    (1.0, None, 20.0),
]


@pytest.mark.parametrize(("eta", "R", "sigma"), PAIRWISE)
def test_extremes_pairwise(tmp_path, eta, R, sigma):
    s = run_case(tmp_path, "run", scene=scene(eta, R, sigma))
    if sigma < 0 and s["status"] != "diverged" and s["parameters"]["validity_ok"] is not False:
        # below onset the noise decays (where the curvature expansion holds; far outside
        # it the truncated coefficients can move the onset, which is what the warning says)
        assert s["amplitude"] < 1.0


@pytest.mark.slow
@pytest.mark.parametrize(("eta", "R", "sigma"), list(itertools.product(ETAS, RADII, SIGMAS)))
def test_extremes_full(tmp_path, eta, R, sigma):
    run_case(tmp_path, "run", scene=scene(eta, R, sigma))


# a resolved patch: 4 wavelengths at 8 points per wavelength (32 x 30)
RESOLVED = {"scene": scene(0.328, 40.0, 1.0), "size": 35.6, "n": 32}


def test_large_fixed_dt_is_stable_and_accurate(tmp_path):
    """Fixed steps of 5, 20 and 50 (explicit Euler's limit on this grid is ~4e-3) run to
    t = 1000 into saturated hexagons, bounded, with an energy error against a tolerance
    1e-7 adaptive run of 9e-4, 5e-3 and 1.7e-2 (measured); the bounds are twice that."""
    ref = run_case(tmp_path, "ref", **RESOLVED, t_end=1000.0, tolerance=1e-7)
    for dt, bound in ((5.0, 2e-3), (20.0, 1e-2), (50.0, 3.5e-2)):
        s = run_case(tmp_path, f"dt{dt:g}", **RESOLVED, t_end=1000.0, dt=dt)
        assert s["status"] == "finished" and s["steps"] == round(1000 / dt)
        assert abs(s["energy"] / ref["energy"] - 1) < bound, (dt, s["energy"], ref["energy"])


def test_huge_initial_amplitude(tmp_path):
    """Noise of std 100 h: adaptive steps reject the unstable trial steps and relax it
    into the bounded pattern (check_outputs bounds the amplitude); fixed dt = 1 cannot
    (dt c u^2 ~ 90 > 2) and stops at once with the initial state as last good state."""
    s = run_case(tmp_path, "adaptive", **RESOLVED, noise=100.0)
    assert s["status"] == "finished" and s["solver"]["rejected_steps"] > 0
    s = run_case(tmp_path, "fixed", **RESOLVED, noise=100.0, dt=1.0)
    assert s["status"] == "diverged" and s["t_end"] == 0.0
    assert "smaller fixed dt" in s["message"]


def test_under_resolved(tmp_path):
    """2 points per wavelength (n = 8 on 4 wavelengths) is reported, the run still
    completes with finite output."""
    s = run_case(tmp_path, "run", **{**RESOLVED, "n": 8})
    assert any("under-resolved" in w for w in s["warnings"])
