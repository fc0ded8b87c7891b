"""Resolution-converged thresholds of a continuation (``continue --converge TOL``).

The refinement finds every threshold again on a finer grid from the states of the
branch traced at the coarse one, without retracing it. The independent check: the same
thresholds from branches traced from scratch at the finer resolution.
"""

from __future__ import annotations

import csv
import json

import pytest

from gsh_pypde.cli import main
from gsh_pypde.solvers.steady import SpecialPoint, relocate
from gsh_pypde.workflows.continuation import ContinuationSpec, compute_branches

#: a short range about the onset loop and the hexagon-stripe Maxwell point at R/h = 40
#: (the default scene): the hexagon fold (-0.373), the stripes' branch points (0.70,
#: 0.87), hexagons = flat (-0.326) and hexagons = stripes (1.904) all lie inside
SHORT = {"p_range": (-0.6, 2.5), "p_start": 1.0, "ds_max": 0.15, "nev": 4}


@pytest.fixture(scope="module")
def converge_run(tmp_path_factory):
    """``continue --converge`` at the default 8 points per wavelength, up to 12."""
    out = tmp_path_factory.mktemp("converge") / "c"
    argv = ["continue", "--sigma-e-range", "-0.6", "2.5", "--sigma-e", "1"]
    argv += ["--ds-max", "0.15", "--nev", "4", "--converge", "1e-4", "--converge-max-ppw", "12"]
    argv += ["--out", str(out), "--json", "--quiet"]
    assert main(argv) == 0
    return out


@pytest.fixture(scope="module")
def traced_at_12():
    """The same branches traced from scratch at 12 points per wavelength."""
    return compute_branches(ContinuationSpec(ppw=12.0, **SHORT))


def _entries(out):
    summary = json.loads((out / "summary.json").read_text())
    return summary, {e["name"]: e for e in summary["resolution"]["thresholds"]}


def test_maxwell_point_refined_equals_the_branches_traced_at_the_finer_ppw(
    converge_run, traced_at_12
):
    """The hexagons = stripes Maxwell point at R/h = 40 moves from 1.90372 (8 points per
    wavelength) to 1.90365 (12): the refinement from the coarse branch gives the
    crossing of the branches traced at 12 from scratch."""
    summary, entries = _entries(converge_run)
    e = entries["hexagons = stripes"]
    traced = next(c for c in traced_at_12.maxwell if {c.first, c.second} == {"hexagons", "stripes"})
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


def test_special_points_refined_equal_those_traced_at_the_finer_ppw(converge_run, traced_at_12):
    """The hexagon fold and the stripes' branch points at 12 points per wavelength, found
    locally from the 8-ppw branch, equal those of the branches traced at 12."""
    summary, entries = _entries(converge_run)
    fold = entries["hexagons fold"]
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
    bps = sorted(
        sp.p for sp in traced_at_12.branches["stripes"].special if sp.kind == "branch point"
    )
    refined = sorted(
        e["value"] for e in entries.values() if e["name"] == "stripes branch point" and e["value"]
    )
    assert refined == pytest.approx(bps, abs=1e-7)
    rows = list(csv.DictReader((converge_run / "thresholds_converged.csv").open()))
    assert {r["name"] for r in rows} == set(entries)
    assert all(r["ppw_levels"].split()[0] == "8" for r in rows)


def test_a_special_point_the_finer_grid_does_not_have_is_reported_not_found(traced_at_12):
    """A branch point where the branch has none (here: a stable stretch of the stripes)
    is not found by the local search: value None and the window it searched."""
    branch = traced_at_12.branches["stripes"]
    problem = traced_at_12.problems["stripes"]
    start = next(i for i, q in enumerate(branch.points) if q.p == traced_at_12.p_start)
    index = next(i for i in range(start + 2, len(branch.points)) if branch.points[i].p > 1.5)
    fake = SpecialPoint("branch point", branch.points[index].p, 0.0, index)
    got = relocate(problem, problem, branch, fake, start, traced_at_12.p_range, nev=4)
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
