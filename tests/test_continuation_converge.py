"""Resolution-converged thresholds of a continuation (``continue --converge TOL``).

The refinement finds every threshold again on a finer grid from the states of the
branch traced at the coarse one, without retracing it. The independent check: the same
thresholds from branches traced from scratch at the finer resolution.
"""

from __future__ import annotations

import csv
import dataclasses
import json

import pytest

from gsh_pypde.cli import main
from gsh_pypde.solvers.steady import SpecialPoint, refine_crossing, relocate
from gsh_pypde.workflows.continuation import ContinuationSpec, compute_branches

#: the default scene, R/h = 40
SCENE = {"eta": 0.328, "R_over_h": 40.0, "sigma_e": 1.0}
#: about the hexagon-stripe Maxwell point (1.904): a few points per branch
NEAR_MAXWELL = {"scene": {**SCENE, "sigma_e": 1.9}, "p_range": (1.5, 2.3), "nev": 4}
#: the onset loop and the Maxwell point: the hexagon fold (-0.373), the stripes'
#: branch points (-0.003, 0.70, 0.87), hexagons = flat (-0.326), hexagons = stripes
SHORT = {"scene": SCENE, "p_range": (-0.6, 2.5), "ds_max": 0.15, "nev": 4}


def _converge_cli(tmp_path_factory, spec: dict) -> object:
    """``continue --converge 1e-4`` at the default 8 points per wavelength, up to 12."""
    out = tmp_path_factory.mktemp("converge") / "c"
    scene = spec["scene"]
    argv = ["continue", "--eta", str(scene["eta"]), "--R-over-h", str(scene["R_over_h"])]
    argv += ["--sigma-e", str(scene["sigma_e"]), "--nev", str(spec["nev"])]
    argv += ["--sigma-e-range", *(str(v) for v in spec["p_range"])]
    if "ds_max" in spec:
        argv += ["--ds-max", str(spec["ds_max"])]
    argv += ["--converge", "1e-4", "--converge-max-ppw", "12", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    return out


@pytest.fixture(scope="module")
def maxwell_run(tmp_path_factory):
    return _converge_cli(tmp_path_factory, NEAR_MAXWELL)


@pytest.fixture(scope="module")
def maxwell_traced_at_12():
    """The same branches traced from scratch at 12 points per wavelength."""
    return compute_branches(ContinuationSpec(ppw=12.0, **NEAR_MAXWELL))


@pytest.fixture(scope="module")
def converge_run(tmp_path_factory):
    return _converge_cli(tmp_path_factory, SHORT)


@pytest.fixture(scope="module")
def traced_at_12():
    return compute_branches(ContinuationSpec(ppw=12.0, **SHORT))


def _entries(out):
    summary = json.loads((out / "summary.json").read_text())
    return summary, {e["name"]: e for e in summary["resolution"]["thresholds"]}


def test_maxwell_point_refined_equals_the_branches_traced_at_the_finer_ppw(
    maxwell_run, maxwell_traced_at_12
):
    """The hexagons = stripes Maxwell point at R/h = 40 moves from 1.90372 (8 points per
    wavelength) to 1.90365 (12): the refinement from the coarse branch gives the
    crossing of the branches traced at 12 from scratch."""
    summary, entries = _entries(maxwell_run)
    e = entries["hexagons = stripes"]
    traced = next(
        c for c in maxwell_traced_at_12.maxwell if {c.first, c.second} == {"hexagons", "stripes"}
    )
    (ppw8, v8), (ppw12, v12) = e["values"]
    assert (ppw8, ppw12) == (8.0, 12.0) and e["ppw"] == 12.0
    # both are crossings of Newton-converged states (|F| <= 1e-9 a_c |u|) on the same
    # 12-ppw grid, refined to brackets of 1e-10: 1e-8 leaves a factor 100 for the
    # energies' sensitivity to the residual
    assert v12 == pytest.approx(traced.p, abs=1e-8)
    at8 = next(c for c in summary["maxwell_points"] if set(c["states"]) == {"hexagons", "stripes"})
    assert v8 == at8["p"]  # the continuation's own value at 8
    # the resolution moves it by more than the solver's accuracy and less than TOL
    assert 1e-6 < abs(e["change"]) <= 1e-4 and e["converged"]
    assert e["change"] == pytest.approx(v12 - v8, abs=1e-15)


@pytest.mark.slow
def test_special_points_refined_equal_those_traced_at_the_finer_ppw(converge_run, traced_at_12):
    """The hexagon fold and the stripes' branch points at 12 points per wavelength, found
    locally from the 8-ppw branch, equal those of the branches traced at 12."""
    summary, entries = _entries(converge_run)
    fold = next(e for name, e in entries.items() if name.startswith("hexagons fold"))
    assert fold["threshold"] == "hexagon_fold"
    assert summary["thresholds"]["hexagon_fold"]["resolution"]["ppw"] == 12.0
    traced = {
        (name, sp.kind): sp.p
        for name, b in traced_at_12.branches.items()
        for sp in b.special
        if sp.kind == "fold"
    }
    # both located by Illinois regula falsi on smooth indicators (6 and 8 steps from
    # brackets of about 0.05 in arclength): measured agreement below 1e-9; 1e-7 is still
    # a hundred times below the change of the branch points between 8 and 12 ppw
    assert fold["value"] == pytest.approx(traced[("hexagons", "fold")], abs=1e-7)
    refined = [e for name, e in entries.items() if name.startswith("stripes branch point")]
    assert len(refined) == 3 and all(e["value"] is not None for e in refined)
    compared = 0
    for sp in traced_at_12.branches["stripes"].special:
        # where the traced run's own location converged (its final bracket below 1e-3 in
        # arclength; the pair of eigenvalues crossing near -0.003 at once closes slowly)
        if sp.kind == "branch point" and sp.bracket < 1e-3:
            nearest = min(refined, key=lambda e: abs(e["value"] - sp.p))
            assert nearest["value"] == pytest.approx(sp.p, abs=1e-7)
            compared += 1
    assert compared >= 2  # the stripes' branch points 0.70 and 0.87
    rows = list(csv.DictReader((converge_run / "thresholds_converged.csv").open()))
    assert {r["name"] for r in rows} == set(entries)
    assert all(r["ppw_levels"].split()[0] == "8" for r in rows)


def test_a_special_point_the_finer_grid_does_not_have_is_reported_not_found(
    maxwell_traced_at_12,
):
    """A branch point where the branch has none (here: the stable stripes above their
    branch points) is not found by the local search: value None and the window searched."""
    result = maxwell_traced_at_12
    branch, problem = result.branches["stripes"], result.problems["stripes"]
    start = next(i for i, q in enumerate(branch.points) if q.p == result.p_start)
    index = min(start + 2, len(branch.points) - 1)
    fake = SpecialPoint("branch point", branch.points[index].p, 0.0, index)
    got = relocate(problem, problem, branch, fake, start, result.p_range, nev=4)
    assert got["value"] is None and "no branch point on the finer grid" in got["note"]


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--ppw", "2"], "--ppw"),
        (["--max-steps", "0"], "--max-steps"),
        (["--nev", "0"], "--nev"),
        (["--ds-max", "-1"], "--ds-max"),
        (["--bloch", "99"], "--bloch"),
        (["--converge", "0"], "--converge"),
        (["--converge", "1e-4", "--converge-max-ppw", "6"], "--converge-max-ppw"),
        (["--sigma-e-range", "2", "1"], "--sigma-e-range"),
    ],
)
def test_continue_flags_are_checked_by_the_spec_and_named(args, flag, tmp_path, capsys):
    """ContinuationSpec is the one validator; the command line names its flags."""
    code = main(["continue", "--out", str(tmp_path / "x"), "--quiet", *args])
    err = capsys.readouterr().err
    assert code == 2 and flag in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_a_refined_maxwell_point_stays_in_the_range(maxwell_traced_at_12):
    """Regression: the secant iteration of a refined Maxwell point stepped outside the
    continuation's range and beyond the scene's (Sigma_e = -1.57 < -1 at R/h = 1000: a
    ValueError traceback). Started 0.3 above the crossing with the range ending 0.1 above
    it, it now stops with the reason; inside the range it finds the crossing."""
    result = maxwell_traced_at_12
    c = next(c for c in result.maxwell if {c.first, c.second} == {"hexagons", "stripes"})
    shifted = dataclasses.replace(c, p=c.p + 0.3)
    args = (result.branches, result.problems, result.problems)
    got = refine_crossing(shifted, *args, (c.p + 0.1, c.p + 0.5))
    assert got["value"] is None and "left the range" in got["note"]
    # the same start with the crossing inside the range: found again (both the crossing
    # of Newton-converged states refined to 1e-10; 1e-8 as in the test above)
    got = refine_crossing(shifted, *args, result.p_range)
    assert got["value"] == pytest.approx(c.p, abs=1e-8)
