"""c1 fitted to observed phases (gsh_pypde.fitting) and the ``fit-c1`` command.

Observations are generated at a known c1 with :func:`gsh_pypde.theory.phase_eq3` (the
labels) or with the logistic model itself (for the coverage of the interval), so every
check compares the fit with the c1 the data were made from.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from matplotlib.figure import Figure
from scipy.special import expit
from scipy.stats import chi2

import gsh_pypde
from gsh_pypde import fitting, theory
from gsh_pypde.cli import main
from gsh_pypde.fitting import WIDTH_MIN, Observation, fit_c1, read_observations
from gsh_pypde.plotting import plot_fit_c1

PHASES = ("hexagonal", "bistable", "labyrinth")
LINES = ("hexagon_bistable", "bistable_labyrinth")


def _draw(rng, n: int) -> tuple[np.ndarray, np.ndarray]:
    """R/h log-uniform over 20-400, Sigma_e log-uniform over 0.005-30 (both Eq. 3 lines
    for c1 = 0.0188 and 0.03 cross this box at every R/h)."""
    R = np.exp(rng.uniform(math.log(20.0), math.log(400.0), n))
    S = np.exp(rng.uniform(math.log(0.005), math.log(30.0), n))
    return R, S


def eq3_observations(rng, n: int, c1: float, *, flip: float = 0.3, near: float = 0.15):
    """Labels by Eq. 3 at ``c1``; a row within ``near`` (relative, in Sigma_e) of a line
    takes the phase on the other side of it with probability ``flip``."""
    rows = []
    for r, s in zip(*_draw(rng, n), strict=True):
        i = PHASES.index(theory.phase_eq3(s, 1.0 / r, c1))
        b = theory.boundaries_eq3(1.0 / r, c1)
        for j, key in enumerate(LINES):  # line j separates phase j from phase j + 1
            if abs(math.log(s / b[key])) < near and rng.random() < flip:
                i = j + 1 if i == j else j
        rows.append({"R_over_h": r, "sigma_e": s, "eta": 0.328, "phase": PHASES[i]})
    return rows


def logistic_observations(rng, n: int, c1: float, width: float):
    """Labels drawn from the fit's own model (ordinal logistic in ln Sigma_e)."""
    R, S = _draw(rng, n)
    z = np.log(S * R**2 * c1**2)
    u = rng.random(n)
    k = np.where(u < expit(-z / width), 0, np.where(u < expit(-(z - math.log(4)) / width), 1, 2))
    return [
        {"R_over_h": r, "sigma_e": s, "eta": 0.328, "phase": PHASES[i]}
        for r, s, i in zip(R, S, k, strict=True)
    ]


def write_csv(path, rows, columns=("R_over_h", "sigma_e", "eta", "phase")):
    lines = [",".join(columns)] + [",".join(str(r[c]) for c in columns) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


# ---------------------------------------------------------------------- the fit
@pytest.mark.parametrize("c1", [0.0188, 0.03])
def test_fit_recovers_c1_within_its_interval(rng, c1):
    result = fit_c1(eq3_observations(rng, 300, c1))
    lo, hi = result.interval
    assert lo < result.c1 < hi
    assert lo <= c1 <= hi
    # 300 rows put the ends 3-4 % from c1 (measured); 10 % catches an interval that is
    # wide for a reason other than the data
    assert hi / lo < 1.2
    # the flipped rows are the misclassified ones: at most the rows near a line
    assert 0 < len(result.misclassified) < 0.2 * 300


def test_fit_of_stresses_recorded_with_an_error(rng):
    """Labels from the true stress, Sigma_e recorded with a log-normal error of 15 %
    (how an amplitude measurement blurs the lines): not the fit's own logistic model.
    A normal error of standard deviation s acts like a logistic one of width s / 1.702
    (the probit-logit scaling)."""
    R, S = _draw(rng, 600)
    rows = [
        {
            "R_over_h": r,
            "sigma_e": s * math.exp(0.15 * rng.standard_normal()),
            "eta": 0.328,
            "phase": theory.phase_eq3(s, 1.0 / r, 0.03),
        }
        for r, s in zip(R, S, strict=True)
    ]
    result = fit_c1(rows)
    assert result.interval[0] <= 0.03 <= result.interval[1]
    # some 60 rows lie near a line; the fitted width scattered by a factor 0.4-1.4 about
    # 0.15 / 1.702 over six data sets of 300 rows: a factor 2 either way
    assert 0.5 < result.width / (0.15 / 1.702) < 2.0


def test_interval_shrinks_with_more_data(rng):
    small = fit_c1(eq3_observations(rng, 40, 0.0188))
    large = fit_c1(eq3_observations(rng, 400, 0.0188))
    ln_width = [math.log(r.interval[1] / r.interval[0]) for r in (small, large)]
    # asymptotically the width goes as 1 / sqrt(n): a factor 0.32 for 10 times the rows;
    # 0.6 leaves room for the scatter of two random samples
    assert ln_width[1] < 0.6 * ln_width[0]


def _misclassified(rows, c1: float) -> int:
    return sum(theory.phase_eq3(r["sigma_e"], 1.0 / r["R_over_h"], c1) != r["phase"] for r in rows)


def test_no_c1_in_the_interval_misclassifies_more_rows_than_the_likelihood_allows(rng):
    """A misclassified row has probability <= 1/2 at any width, so ln L(c1, w) <= -m ln 2
    with m rows misclassified at c1: inside the interval m <= (chi2/2 - ln L_max) / ln 2.
    Checked with Eq. 3's own labels on a fine grid of c1."""
    rows = eq3_observations(rng, 200, 0.0188)
    result = fit_c1(rows)
    bound = (0.5 * chi2.ppf(result.level, df=1) - result.log_likelihood) / math.log(2.0)
    counts = [_misclassified(rows, c) for c in np.geomspace(*result.interval, 200)]
    assert max(counts) <= bound
    assert _misclassified(rows, result.c1) == len(result.misclassified)


def test_separable_observations(rng):
    """Without flipped labels some range of c1 labels every row correctly; from the rows
    directly: hexagonal needs c1 < kappa/sqrt(S), bistable kappa/sqrt(S) < c1 <
    2 kappa/sqrt(S), labyrinth c1 > 2 kappa/sqrt(S). The width goes to its floor, c1
    lies in that range and the interval contains it; by the bound above (ln L_max = 0
    here) no c1 in the interval misclassifies more than 2 rows."""
    rows = eq3_observations(rng, 150, 0.0188, flip=0.0)
    root = {id(r): 1.0 / (r["R_over_h"] * math.sqrt(r["sigma_e"])) for r in rows}
    lo = max(
        root[id(r)] * (1 if r["phase"] == "bistable" else 2)
        for r in rows
        if r["phase"] != "hexagonal"
    )
    hi = min(
        root[id(r)] * (2 if r["phase"] == "bistable" else 1)
        for r in rows
        if r["phase"] != "labyrinth"
    )
    result = fit_c1(rows)
    assert lo < result.c1 < hi and not result.misclassified
    assert result.width == pytest.approx(WIDTH_MIN, rel=1e-3)
    assert result.interval[0] < lo and hi < result.interval[1]
    edges = [
        _misclassified(rows, c * f) for c, f in zip(result.interval, (1.0001, 0.9999), strict=True)
    ]
    assert max(edges) <= 2


@pytest.mark.slow
def test_interval_covers_the_true_c1_at_its_level(rng):
    """Coverage: 100 data sets of 200 rows drawn from the model itself (w = 0.2: some
    20 rows within 2 w of a line; with far fewer the interval is too narrow, see the
    module documentation). At level 0.95 the expected number of misses is 5; 12 or more
    has a probability below 0.5 %. Measured: 3 misses in 100 (another seed)."""
    misses = 0
    for _ in range(100):
        lo, hi = fit_c1(logistic_observations(rng, 200, 0.0188, 0.2)).interval
        misses += not lo <= 0.0188 <= hi
    assert misses < 12


def test_a_higher_level_gives_a_wider_interval(rng):
    rows = logistic_observations(rng, 80, 0.03, 0.1)
    narrow, wide = fit_c1(rows, level=0.5), fit_c1(rows, level=0.99)
    assert narrow.c1 == pytest.approx(wide.c1, rel=1e-6)  # the same maximum
    assert wide.interval[0] < narrow.interval[0] < narrow.c1 < narrow.interval[1]
    assert narrow.interval[1] < wide.interval[1]


def test_a_far_outlier_is_reported_and_barely_moves_c1(rng):
    rows = eq3_observations(rng, 200, 0.0188)
    base = fit_c1(rows)
    outlier = {"R_over_h": 30.0, "sigma_e": 20.0, "eta": 0.328, "phase": "hexagonal"}
    result = fit_c1([*rows, outlier])
    assert (result.observations[-1], "labyrinth") in result.misclassified
    assert result.observations[-1].row == 201
    # one row of 201, a factor 3 past the labyrinth line: the logistic model charges it
    # about ln(S / line) / w and lets it shift c1 by much less than the interval
    assert abs(math.log(result.c1 / base.c1)) < 0.5 * math.log(base.interval[1] / base.interval[0])


def test_observations_and_mappings_give_the_same_fit(rng):
    rows = eq3_observations(rng, 60, 0.03)
    objects = [Observation(**r) for r in rows]
    assert fit_c1(objects).c1 == fit_c1(rows).c1


def test_to_dict_is_json(rng):
    result = fit_c1(eq3_observations(rng, 100, 0.0188))
    record = json.loads(json.dumps(result.to_dict()))
    assert record["c1"] == result.c1 and record["interval"] == list(result.interval)
    assert record["n_misclassified"] == len(record["misclassified"])
    if record["misclassified"]:
        row = record["misclassified"][0]
        assert {"row", "R_over_h", "sigma_e", "eta", "nu", "observed", "predicted"} <= set(row)


def test_rows_outside_the_curvature_expansion_are_flagged(rng, caplog):
    rows = eq3_observations(rng, 60, 0.0188)
    # R/h 20 with eta 0.019: 12 (1.5) (1/20)^2 0.019^(-4/3) = 4.5, far past 0.2
    rows[0] = {**rows[0], "R_over_h": 20.0, "eta": 0.019}
    with caplog.at_level("WARNING", logger="gsh_pypde.fitting"):
        result = fit_c1(rows)
    assert result.outside_expansion == (result.observations[0],)
    assert "curvature expansion" in caplog.text


def test_public_api():
    for name in ("fit_c1", "read_observations", "FitC1Result", "Observation"):
        assert name in gsh_pypde.__all__
        assert getattr(gsh_pypde, name) is getattr(fitting, name)
    assert gsh_pypde.plot_fit_c1 is gsh_pypde.plotting.plot_fit_c1  # figures live there


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("R_over_h,sigma_e,phase\n40,1,hexagonal\n", "line 1: the header has no column eta"),
        ("R_over_h,sigma_e,eta,phase\n40,,0.3,hexagonal\n", "line 2: sigma_e is missing"),
        ("R_over_h,sigma_e,eta,phase\n40,1,0.3\n", "line 2: phase is missing"),
        (
            "R_over_h,sigma_e,eta,phase\n40,1,0.3,hexagonal\n40,x1,0.3,bistable\n",
            "line 3: sigma_e = 'x1' is not a number",
        ),
        (
            "R_over_h,sigma_e,eta,phase\n40,1,0.3,hexagons\n",
            "line 2: phase = 'hexagons' is not one of hexagonal, bistable, labyrinth",
        ),
        (
            "R_over_h,sigma_e,eta,phase\n1,1,0.3,hexagonal\n",
            r"line 2: R_over_h = 1\.0 is out of range \(allowed: 1 < R_over_h\)",
        ),
        ("R_over_h,sigma_e,eta,phase\n40,1,3,hexagonal\n", r"line 2: eta = 3\.0 is out of range"),
        ("R_over_h,sigma_e,eta,phase\n40,1,0,hexagonal\n", r"line 2: eta = 0\.0 is out of range"),
        (
            "R_over_h,sigma_e,eta,phase\n40,0,0.3,hexagonal\n",
            r"line 2: sigma_e = 0\.0 is out of range \(allowed: 0 < sigma_e",
        ),
        ("R_over_h,sigma_e,eta,phase\n40,nan,0.3,hexagonal\n", "line 2: sigma_e must be finite"),
        (
            "R_over_h,sigma_e,eta,phase,nu\n40,1,0.3,hexagonal,0.6\n",
            r"line 2: nu = 0\.6 is out of range",
        ),
        ("R_over_h,sigma_e,eta,phase\n40,1,0.3,hexagonal,7\n", "line 2: 5 values for 4 columns"),
        ("R_over_h,sigma_e,eta,phase,eta\n40,1,0.3,hexagonal,1\n", "line 1: column eta twice"),
        ("R_over_h,sigma_e,eta,phase\n", "no observations after the header"),
        ("", "empty file"),
    ],
)
def test_bad_rows_name_the_line_and_the_problem(tmp_path, text, message):
    path = tmp_path / "obs.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as err:
        read_observations(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_comments_blank_lines_other_columns_and_nu_are_read(tmp_path):
    path = tmp_path / "obs.csv"
    path.write_text(
        "# my samples\nsample,phase,eta,sigma_e,R_over_h,nu\n\nA,Hexagonal,0.3,1,40,0.3\n"
        "# skipped\nB,labyrinth,0.3,2,200,\n"
    )
    a, b = read_observations(path)
    assert (a.phase, a.R_over_h, a.sigma_e, a.eta, a.nu, a.row) == ("hexagonal", 40, 1, 0.3, 0.3, 4)
    assert (b.phase, b.nu, b.row) == ("labyrinth", fitting.NU_DEFAULT, 6)


def test_a_missing_file_is_one_line(tmp_path):
    with pytest.raises(ValueError, match="cannot read the observations .*No such file"):
        read_observations(tmp_path / "nope.csv")


@pytest.mark.parametrize(
    ("phase", "side"), [("hexagonal", "above only"), ("labyrinth", "below only")]
)
def test_one_sided_observations_are_refused(phase, side):
    rows = [{"R_over_h": r, "sigma_e": 1.0, "eta": 0.3, "phase": phase} for r in (30, 60)]
    with pytest.raises(ValueError, match=f"all 2 observations are {phase}: .* from {side}"):
        fit_c1(rows)


def test_observations_far_outside_the_range_of_c1_are_refused():
    # R/h 2 and Sigma_e 1e-6: the hexagonal line passes at c1 = 1/(2 sqrt(1e-6)) = 500
    rows = [
        {"R_over_h": 2.0, "sigma_e": 1e-6, "eta": 0.3, "phase": p}
        for p in ("bistable", "labyrinth")
    ]
    with pytest.raises(ValueError, match="every Eq. 3 line at c1 outside"):
        fit_c1(rows)


def test_bad_options_and_the_gsh_model_are_refused(rng):
    rows = eq3_observations(rng, 20, 0.0188)
    with pytest.raises(ValueError, match="model 'gsh' is not available yet"):
        fit_c1(rows, model="gsh")
    with pytest.raises(ValueError, match="model = 'x' is not supported"):
        fit_c1(rows, model="x")
    with pytest.raises(ValueError, match=r"level = 1\.5 is out of range"):
        fit_c1(rows, level=1.5)
    with pytest.raises(ValueError, match="observation 2: eta is missing"):
        fit_c1([rows[0], {"R_over_h": 40, "sigma_e": 1, "phase": "bistable"}])


# ---------------------------------------------------------------------- the figure
def test_plot_shows_the_observations_and_the_fitted_lines(rng):
    result = fit_c1(eq3_observations(rng, 120, 0.0188))
    fig = plot_fit_c1(result)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    solid = next(line for line in ax.lines if line.get_linestyle() == "-")
    r, s = (np.asarray(a) for a in solid.get_data())
    expected = theory.boundaries_eq3(1.0 / r, result.c1)["hexagon_bistable"]
    np.testing.assert_allclose(s, expected, rtol=1e-12)  # the same closed form
    points = sum(len(c.get_offsets()) for c in ax.collections[:3])  # one per phase
    assert points == len(result.observations)
    rings = ax.collections[-1].get_offsets()
    assert len(rings) == len(result.misclassified) > 0
    assert ax.get_yscale() == "log"  # Sigma_e spans 0.005-30 here


def test_plot_draws_on_given_axes(rng):
    result = fit_c1(eq3_observations(rng, 30, 0.03))
    fig = Figure()
    ax = fig.add_subplot()
    assert plot_fit_c1(result, ax=ax) is fig and ax.lines


# ---------------------------------------------------------------------- command line
def test_cli_json_and_figure(tmp_path, rng, capsys):
    rows = eq3_observations(rng, 150, 0.0188)
    path = write_csv(tmp_path / "obs.csv", rows)
    png = tmp_path / "fit.png"
    assert main(["fit-c1", str(path), "--json", "--plot", str(png), "--quiet"]) == 0
    record = json.loads(capsys.readouterr().out)
    lo, hi = record["interval"]
    assert lo <= 0.0188 <= hi and lo < record["c1"] < hi
    assert record["figure"] == str(png) and png.stat().st_size > 0
    assert all(m["row"] >= 2 for m in record["misclassified"])  # lines of the file


def test_cli_text_default_figure_and_out(tmp_path, rng, capsys):
    rows = eq3_observations(rng, 80, 0.03)
    path = write_csv(tmp_path / "obs.csv", rows)
    assert main(["fit-c1", str(path)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("c1 = ") and "rows misclassified" in text
    assert (tmp_path / "obs_fit_c1.png").is_file()
    result = fit_c1(read_observations(path))
    for o, predicted in result.misclassified:
        assert f"line {o.row}: " in text and f"Eq. 3 {predicted}" in text
    out = tmp_path / "fit"
    assert main(["fit-c1", str(path), "--out", str(out), "--quiet"]) == 0
    assert json.loads((out / "fit_c1.json").read_text())["c1"] == result.c1
    assert (out / "fit_c1.png").is_file()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--model", "gsh"], "model 'gsh' is not available yet"),
        (["--level", "2"], "level = 2.0 is out of range"),
    ],
)
def test_cli_refusals_are_one_line_exit_2(tmp_path, rng, capsys, argv, message):
    path = write_csv(tmp_path / "obs.csv", eq3_observations(rng, 20, 0.0188))
    assert main(["fit-c1", str(path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_cli_bad_row_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "obs.csv"
    path.write_text("R_over_h,sigma_e,eta,phase\n40,1,0.3,hexagonal\n0.5,1,0.3,bistable\n")
    assert main(["fit-c1", str(path)]) == 2
    err = capsys.readouterr().err
    assert "line 3: R_over_h = 0.5 is out of range" in err and err.count("\n") == 1
