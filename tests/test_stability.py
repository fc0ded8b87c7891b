"""Stability matrix over the extremes of the parameters (issue: speed against accuracy).

Every case either runs with bounded, finite output or stops with status 'diverged' and a
message saying what to change; no NaN or inf ever reaches an output file.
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

from gsh_pypde.workflows.run import RunConfig, read_field, run_scene

ETAS = [1e-3, 0.05, 0.328, 1.0]
RADII = [5.0, 40.0, 1e4, None]  # None: planar
SIGMAS = [-0.5, 1.0, 20.0]


def check_outputs(out, summary):
    """No NaN/inf in any output; diverged runs explain themselves."""
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    s = json.loads(text)
    field, t = read_field(out / "field.h5")
    assert np.all(np.isfinite(field.data)) and math.isfinite(t)
    with h5py.File(out / "checkpoint.h5") as fh:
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
    cfg = {"t_end": 400.0, "steady_rtol": 0, "size": None, "n": 24, **kw}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # validity / under-resolution warnings expected
        res = run_scene(RunConfig(**cfg), out, progress=False, log=lambda m: None)
    return check_outputs(out, res.summary)


# a pairwise-covering subset for the default run; the full product is marked slow
PAIRWISE = [
    (1e-3, 5.0, 1.0),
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


@pytest.mark.parametrize("dt", [5.0, 50.0])
def test_large_fixed_dt(tmp_path, dt):
    """Large steps: either bounded or a clear stop (explicit Euler's limit is ~1e-3)."""
    run_case(tmp_path, "run", scene=scene(0.328, 40.0, 1.0), dt=dt)


def test_huge_initial_amplitude(tmp_path):
    s = run_case(tmp_path, "run", scene=scene(0.328, 40.0, 1.0), noise=100.0)
    assert s["status"] in ("finished", "steady", "diverged")


def test_under_resolved(tmp_path):
    s = run_case(tmp_path, "run", scene=scene(0.328, 40.0, 1.0), n=8)
    assert any("under-resolved" in w for w in s["warnings"])
