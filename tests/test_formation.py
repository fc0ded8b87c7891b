"""What forms from noise over R/h and Sigma_e: replicates of a scan, the boundaries
with their seed spread, the table and the figure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gsh_pypde.morphology.boundaries import formation_boundaries
from gsh_pypde.plotting import plot_formation_diagram
from gsh_pypde.workflows.executors import LocalExecutor
from gsh_pypde.workflows.scans import ScanSpec, format_table, scan


def _rows(labels_by_rep, R=40.0, sigmas=(0.0, 1.0, 2.0, 3.0, 4.0), eta=0.328):
    """Synthetic rows: ``labels_by_rep[j][i]`` is what replicate j formed at sigmas[i]."""
    rows = []
    for j, labels in enumerate(labels_by_rep):
        for s, lab in zip(sigmas, labels, strict=True):
            rows.append(
                {
                    "eta": eta,
                    "R_over_h": R,
                    "sigma_e": s,
                    "replicate": j,
                    "morphology": lab,
                    "status": "finished",
                    "phase_eq3": "hexagonal",
                    "in_range": True,
                }
            )
    return rows


def _bound(out, name):
    (b,) = [b for b in out if b["boundary"] == name]
    return b


def test_spec_replicates_have_their_own_keys_and_seeds():
    spec = ScanSpec(R_over_h=(40.0,), sigma_e=(0.5, 2.0), seeds=3, seed=5)
    pts = spec.points()
    assert spec.n_points == len(pts) == 6
    assert [p["seed"] for p in pts] == list(range(5, 11))
    assert [p["replicate"] for p in pts] == [0, 1, 2, 0, 1, 2]
    assert len({p["key"] for p in pts}) == 6 and pts[1]["key"].endswith("_rep1")
    # one replicate keeps the keys of earlier scans (their journals still resume)
    assert "_rep" not in ScanSpec(R_over_h=(40.0,), sigma_e=(0.5,)).points()[0]["key"]
    for bad in (0, 101, 1.5, True):
        with pytest.raises(ValueError, match="seeds"):
            ScanSpec(R_over_h=(40.0,), sigma_e=(0.5,), seeds=bad)


def test_boundaries_bracket_each_replicate_and_give_the_spread():
    rows = _rows(
        [
            ["flat", "hexagonal", "hexagonal", "hybrid", "labyrinth"],
            ["flat", "hexagonal", "hybrid", "labyrinth", "labyrinth"],
        ]
    )
    out = formation_boundaries(rows)
    onset = _bound(out, "onset")
    assert onset["brackets"] == [[0.0, 1.0], [0.0, 1.0]] and onset["spread"] == 0.0
    hex_end = _bound(out, "hexagons_end")
    assert hex_end["brackets"] == [[2.0, 3.0], [1.0, 2.0]]
    assert (hex_end["low"], hex_end["high"]) == (1.0, 3.0)  # every seed's boundary inside
    assert hex_end["median"] == 2.0 and hex_end["spread"] == 1.0  # midpoints 2.5 and 1.5
    lab = _bound(out, "labyrinths_from")
    assert lab["brackets"] == [[3.0, 4.0], [2.0, 3.0]] and lab["median"] == 3.0


def test_boundaries_outside_the_range_are_counted_not_guessed():
    rows = _rows([["hexagonal"] * 5])
    out = formation_boundaries(rows)
    onset, hex_end = _bound(out, "onset"), _bound(out, "hexagons_end")
    assert onset["n_beyond"] == 1 and math.isnan(onset["median"])  # a pattern at the lowest
    assert hex_end["n_beyond"] == 1 and hex_end["brackets"] == [[4.0, None]]


def test_failed_points_are_left_out_of_their_replicate():
    rows = _rows([["flat", "hexagonal", "hexagonal", "labyrinth", "labyrinth"]])
    rows[2] = {**rows[2], "status": "failed", "morphology": None}
    hex_end = _bound(formation_boundaries(rows), "hexagons_end")
    assert hex_end["brackets"] == [[1.0, 3.0]]  # the failed 2.0 neither hexagonal nor not


def test_table_shows_the_replicates_counts():
    rows = _rows([["hexagonal"] * 5, ["hexagonal"] * 4 + ["labyrinth"]])
    table = format_table(rows)
    assert "1hex 1lab / hex" in table and table.count("hex / hex") == 4


def test_figure_draws_every_replicate_and_the_bands(tmp_path):
    rows = _rows(
        [
            ["flat", "hexagonal", "hexagonal", "hybrid", "labyrinth"],
            ["flat", "hexagonal", "hybrid", "labyrinth", "labyrinth"],
        ]
    ) + _rows([["hexagonal"] * 3 + ["labyrinth"] * 2] * 2, R=80.0)
    fig = plot_formation_diagram(rows, thresholds={"Maxwell": ([40, 80], [1.9, 0.5])})
    ax = fig.axes[0]
    n_markers = sum(len(c.get_offsets()) for c in ax.collections if c.get_offsets().ndim == 2)
    assert n_markers >= len(rows)  # one marker per replicate and point (+ the bars)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("hexagons from noise end, band over 2 seeds" in t for t in labels)
    assert "Maxwell" in labels and "formed: hybrid" in labels
    with pytest.raises(ValueError, match="R_over_h"):
        plot_formation_diagram(_rows([["hexagonal"] * 5], R=None))
    fig.savefig(tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000


def test_scan_with_replicates_on_the_sphere(tmp_path):
    """Two seeds of two scenes on a true sphere (R/h 20, lmax 31: about 1 s a point):
    the rows, the boundaries and the figure of a real scan."""
    spec = ScanSpec(R_over_h=(20.0,), sigma_e=(-0.5, 1.0), seeds=2, geometry="sphere", t_end=600.0)
    res = scan(spec, tmp_path, executor=LocalExecutor(0), progress=False)
    rows = [r.to_dict() for r in res.rows]
    assert len(rows) == 4 and {r["replicate"] for r in rows} == {0, 1}
    assert len({r["seed"] for r in rows}) == 4
    by = {(r["sigma_e"], r["replicate"]): r["morphology"] for r in rows}
    # below the hexagons' existence (Eq. 4: -kappa^2/(20 c1^2) = -0.35) the film stays
    # flat; at Sigma_e 1 (Eq. 3: hexagonal at R/h 20) hexagons form from either noise
    assert by[(-0.5, 0)] == by[(-0.5, 1)] == "flat"
    assert by[(1.0, 0)] == by[(1.0, 1)] == "hexagonal"
    onset = _bound(formation_boundaries(rows), "onset")
    assert onset["brackets"] == [[-0.5, 1.0], [-0.5, 1.0]]
    assert (tmp_path / "phase_diagram.png").stat().st_size > 10_000
    assert np.isfinite(onset["median"])


def test_scan_eta_weighs_the_points_left_by_their_grid():
    """Two recorded sizes fix the cost exponent (wall ~ size^1.5 here, as on the sphere
    where size ~ lmax^2 and the cost ~ lmax^3); the ETA then carries the wall time per
    unit cost forward to the bigger point left, instead of the mean per point."""
    from types import SimpleNamespace

    from gsh_pypde.workflows.scans import _Progress

    bar = _Progress(3, 0, False, {"a": 100, "b": 400, "c": 1600})
    for key, wall in (("a", 1.0), ("b", 8.0)):
        bar.update(SimpleNamespace(key=key, wall_time_s=wall, status="finished"), 0)
    assert bar.exponent() == pytest.approx(1.5, rel=1e-12)
    bar.start -= 9.0  # 9 s spent on cost 100^1.5 + 400^1.5 = 9000
    # the point left costs 1600^1.5 = 64000, i.e. 64 s at 1 s per 1000 (not 4.5 s)
    assert bar.eta() == pytest.approx(64.0, rel=1e-3)
