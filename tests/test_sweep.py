"""Quasi-static sweeps: both branches, thresholds, resume."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gsh_pypde.cli import main
from gsh_pypde.workflows.sweeps import SweepSpec, default_sweep_values, sweep, thresholds

# R/h = 80: Eq. 3 thresholds kappa^2/c1^2 = 0.44 and 4 kappa^2/c1^2 = 1.77; a 3 x 4 cell
# patch (about 27 x 31 h) keeps each value well under a second
SMALL = {
    "R_over_h": 80.0,
    "geometry_options": {"size": 30.0},
    "sigma_up": [-0.05, 0.0, 0.3, 1.0, 3.0],
    "sigma_down": [3.0, 1.0, 0.3, 0.0, -0.05],
    "t_relax": 10000.0,
    "t_min": 500.0,
}


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    return out, sweep(SweepSpec(**SMALL), out, progress=False)


def test_branches_and_files(small_sweep):
    out, result = small_sweep
    rows = result.rows
    assert [r["direction"] for r in rows] == ["up"] * 5 + ["down"] * 5
    assert result.status == "finished"
    # each value relaxed to a steady energy or to t_relax, none diverged or stopped
    assert {r.status for r in rows} <= {"steady", "finished"}
    up = {r["sigma_e"]: r for r in rows if r["direction"] == "up"}
    # below onset the kicked flat film relaxes back (the kick of std 0.01 has a peak to
    # peak of about 0.08; the decay rate there is only ~3e-4); above it wrinkles
    assert up[-0.05]["morphology"] == "flat" and up[-0.05]["amplitude"] < 0.01
    assert up[0.3]["morphology"] == "hexagonal"
    # hexagons buckle inward: dimples about twice as deep as the peaks are high
    assert up[0.3]["u_min"] < -1.5 * up[0.3]["u_max"]
    # hysteresis: at Sigma_e = 1 the up branch (from hexagons) and the down branch (from
    # labyrinths) hold different patterns -- the bistable loop of Fig. 4a
    down = {r["sigma_e"]: r for r in rows if r["direction"] == "down"}
    assert up[1.0]["morphology"] == "hexagonal" and down[1.0]["morphology"] == "labyrinth"
    assert up[1.0]["amplitude"] > down[1.0]["amplitude"]  # U_H > U_L as in Eq. 4 vs Eq. 80
    # labyrinths are nearly symmetric
    assert down[3.0]["morphology"] == "labyrinth"
    assert abs(down[3.0]["u_min"] + down[3.0]["u_max"]) < 0.3 * down[3.0]["amplitude"]
    for name in ("sweep.csv", "sweep.jsonl", "thresholds.json", "bifurcation.png", "spec.json"):
        assert (out / name).is_file(), name
    assert len((out / "sweep.jsonl").read_text().splitlines()) == 10
    th = json.loads((out / "thresholds.json").read_text())
    assert th["up_flat_to_hexagonal"]["analytic"] == 0.0


def test_resume_equals_straight_run(small_sweep, tmp_path):
    """A sweep cut after 4 values (journal and states as a kill would leave them) and
    resumed gives the same rows: states are stored exactly and the kicks are replayed."""
    out, result = small_sweep
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "states").mkdir()
    (cut / "spec.json").write_text((out / "spec.json").read_text())
    lines = (out / "sweep.jsonl").read_text().splitlines()[:4]
    (cut / "sweep.jsonl").write_text("\n".join(lines) + "\n" + '{"truncated": ')
    for line in lines:
        name = json.loads(line)["state"]
        (cut / "states" / name).write_bytes((out / "states" / name).read_bytes())
    resumed = sweep(SweepSpec(**SMALL), cut, progress=False)
    assert len(resumed.rows) == 10
    for a, b in zip(resumed.rows, result.rows, strict=True):
        assert a["morphology"] == b["morphology"]
        # same arithmetic in the same order: equal to round-off
        assert a["amplitude"] == pytest.approx(b["amplitude"], rel=1e-9, abs=1e-12)


def test_spec_mismatch(small_sweep):
    out, _ = small_sweep
    with pytest.raises(ValueError, match="a sweep with other settings"):
        sweep(SweepSpec(**{**SMALL, "seed": 9}), out, progress=False)


def test_thresholds_logic():
    rows = [
        {"direction": "up", "sigma_e": s, "morphology": m}
        for s, m in [(-0.1, "flat"), (0.1, "hexagonal"), (1.0, "hexagonal"), (2.0, "labyrinth")]
    ] + [
        {"direction": "down", "sigma_e": s, "morphology": m}
        for s, m in [(2.0, "labyrinth"), (1.0, "hybrid"), (0.1, "hexagonal"), (-0.1, "flat")]
    ]
    th = thresholds(rows, kappa=1 / 80, c1=0.0188)
    assert th["up_flat_to_hexagonal"]["between"] == [-0.1, 0.1]
    assert th["up_hexagonal_to_labyrinth"]["between"] == [1.0, 2.0]
    assert th["down_labyrinth_to_hexagonal"]["between"] == [2.0, 1.0]
    assert th["down_hexagonal_to_flat"]["between"] == [0.1, -0.1]
    assert th["down_hexagonal_to_flat"]["analytic"] == pytest.approx(
        -((1 / 80) ** 2) / (20 * 0.0188**2)
    )


def test_default_values_straddle_the_loops():
    up, down = default_sweep_values(1 / 40)
    assert min(up) < -((1 / 40) ** 2) / (20 * 0.0188**2) < 0 < max(up)
    assert max(up) > 4 * (1 / 40) ** 2 / 0.0188**2
    assert down == up[::-1]


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--R-over-h", "0.5"], "R_over_h"),
        (["--t-relax", "-1"], "t_relax"),
        (["--geometry", "cube"], "invalid choice"),
        (["--geometry", "sphere", "--size", "30"], "--size does not apply to --geometry sphere"),
        (["--geometry", "torus", "--R-over-h", "40"], "--R-over-h does not apply"),
        (["--sigma-e", "1"], "--sigma-e does not apply"),
        (["--eta", "4"], "eta"),
        (["--up", "-3"], "sigma_up"),
        (["--kick", "nan"], "kick"),
    ],
)
def test_cli_bad_input(tmp_path, capsys, argv, match):
    status = main(["sweep", *argv, "--out", str(tmp_path), "--quiet"])
    _, err = capsys.readouterr()
    assert status == 2 and match in err and len(err.strip().splitlines()) == 1


def test_cli_runs(tmp_path, capsys):
    status = main(
        ["sweep", "--R-over-h", "80", "--size", "30", "--up", "0.3", "--down", "0.3",
         "--t-relax", "600", "--t-min", "300", "--out", str(tmp_path)]
    )  # fmt: skip
    out, err = capsys.readouterr()
    assert status == 0 and "analytic" in out and "[2/2]" in err
    assert np.isfinite(
        json.loads((tmp_path / "thresholds.json").read_text())["up_flat_to_hexagonal"]["analytic"]
    )


@pytest.mark.parametrize("field", ["t_relax", "t_min", "tolerance", "kick"])
def test_spec_refuses_numbers_given_as_strings(field):
    # regression (found by hypothesis): SweepSpec(t_relax='1') passed the range check as
    # float('1') and then raised TypeError comparing t_min with the string
    from gsh_pypde.workflows.sweeps import SweepSpec

    with pytest.raises(ValueError, match=field):
        SweepSpec(**{field: "1"})


def test_a_short_t_relax_alone_is_accepted():
    """Regression: sweep --t-relax 50 failed with "t_min = 3000.0 must not exceed
    t_relax = 50.0" although t_min was never given (its default now follows t_relax)."""
    assert SweepSpec(t_relax=50.0).t_min == 50.0
    assert SweepSpec().t_min == 3000.0
    with pytest.raises(ValueError, match="t_min"):
        SweepSpec(t_relax=50.0, t_min=100.0)
