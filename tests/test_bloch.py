r"""Stability over the whole Brillouin zone (gsh_pypde.solvers.steady.bloch).

Checks: at q = 0 the Bloch Jacobian is the package's Jacobian of the cell; the Bloch
spectra at the wave vectors an M x M cell admits are together that cell's spectrum
(assembled by the package from its own rate); the Eckhaus instability of plain
Swift-Hohenberg stripes, on both sides of its amplitude-equation boundary
:math:`\epsilon_E = 3(1 - k^2)^2` (three times the neutral curve); and ``continue
--bloch`` writing what it reports.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pde
import pytest

from gsh_pypde import GSHParameters
from gsh_pypde.cli import main
from gsh_pypde.grids.bases import basis_for_grid
from gsh_pypde.solvers.steady import (
    ParameterFamily,
    SteadyProblem,
    bloch_spectrum,
    newton,
    stability,
)
from gsh_pypde.solvers.steady.bloch import BlochOperator
from gsh_pypde.workflows.continuation import hexagon_cell, pattern_guess

#: the dense Jacobian of the package is a central difference of N (JVP_STEP): its
#: entries carry ~1e-10 of the rate scale (measured: 7e-10 a_c on the eigenvalues)
JVP_TOL = 1e-8


@pytest.fixture(scope="module")
def hexagons():
    """A steady hexagon state of the full GSH (R/h = 40, all curvature terms) on the
    minimal cell, 16 x 10 points."""
    params = GSHParameters.from_dimensionless(eta=0.328, R_over_h=40.0, sigma_e=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        family = ParameterFamily.sigma_e(params)
        grid = hexagon_cell(params)
        problem = SteadyProblem(basis_for_grid(grid), family)
    y0 = problem.space.pack(problem.basis.forward(pattern_guess("hexagons", grid, params)))
    res = newton(problem, y0, 10.0)
    assert res.converged
    assert grid.shape == (16, 10)
    return problem, grid, res.y, 10.0


def test_bloch_at_q0_is_the_cell_jacobian(hexagons):
    problem, _, y, p = hexagons
    dense = stability(problem, y, p, method="dense", nev=8)
    op = BlochOperator(problem, y, p)
    mine = op.eigenvalues(np.zeros(2), nev=8)
    assert op.translations.shape[1] == 2  # both translations excluded
    np.testing.assert_allclose(mine, dense.eigenvalues[:8], atol=JVP_TOL * problem.rate_scale(p))


def test_bloch_agrees_with_a_2x2_cell(hexagons):
    """The 2 x 2 cell's spectrum (the tiled state, the package's dense Jacobian) is the
    union of the Bloch spectra at q = 0, b1/2, b2/2, (b1 + b2)/2 (modes "cell"); with
    the q-independent truncation ("fixed") it differs only by the modes just below the
    Nyquist wavenumber (measured 4e-3 a_c here, at 8 points per wavelength)."""
    problem, grid, y, p = hexagons
    (x0, x1), (y0, y1) = grid.axes_bounds
    big = pde.CartesianGrid([[0, 2 * (x1 - x0)], [0, 2 * (y1 - y0)]], [32, 20], periodic=True)
    big_problem = SteadyProblem(basis_for_grid(big), problem.family)
    yb = big_problem.space.pack(big_problem.basis.forward(np.tile(problem.space.values(y), (2, 2))))
    assert big_problem.relative_residual(yb, p) < 1e-8  # the tiled state is steady there
    cell = stability(big_problem, yb, p, method="dense", nev=12)
    op = BlochOperator(problem, y, p, modes="cell")  # exactly the 2 x 2 cell's modes
    union = np.concatenate(
        [op.eigenvalues(np.array([i, j]) / 2 * op.k0, nev=12) for i in (0, 1) for j in (0, 1)]
    )
    top = np.sort(union)[::-1][:12]
    np.testing.assert_allclose(top, cell.eigenvalues[:12], atol=JVP_TOL * problem.rate_scale(p))
    fixed = BlochOperator(problem, y, p)
    top_fixed = np.sort(
        np.concatenate(
            [fixed.eigenvalues(np.array([i, j]) / 2 * op.k0, 12) for i in (0, 1) for j in (0, 1)]
        )
    )[::-1][:12]
    # the near-Nyquist modes of the coarse cell: 4e-3 a_c measured, bounded by 6e-3
    np.testing.assert_allclose(top_fixed, top, atol=6e-3 * problem.rate_scale(p))
    assert np.max(np.abs(top_fixed - top)) > 1e-4 * problem.rate_scale(p)  # not the same
    # the 2 x 2 cell's leading mode is not at q = 0 (the minimal cell misses it)
    assert cell.eigenvalues[0] > op.eigenvalues(np.zeros(2), nev=1)[0] + 1e-6


def _sh_stripes(eps: float, k: float):
    """Plain SH stripes of wavenumber k on one wavelength (gamma0 = -2, gamma2 = 1,
    a = 1 - eps, c = 1)."""
    base = GSHParameters(gamma0=-2.0, gamma2=1.0, a=1.0 - eps, c=1.0)
    n = 24
    grid = pde.CartesianGrid([[0.0, 2 * math.pi / k]], [n], periodic=True)
    problem = SteadyProblem(basis_for_grid(grid), ParameterFamily.growth_rate(base))
    x = grid.cell_coords[..., 0]
    amp = 2 * math.sqrt((eps - (1 - k * k) ** 2) / 3.0)
    y0 = problem.space.pack(problem.basis.forward(amp * np.cos(k * x)))
    res = newton(problem, y0, eps)
    assert res.converged and np.linalg.norm(res.y) > 0.5 * np.linalg.norm(y0)
    return problem, res.y


@pytest.mark.parametrize(("eps", "unstable"), [(0.015, True), (0.06, False)])
def test_eckhaus_instability_of_swift_hohenberg_stripes(eps, unstable):
    """k = 1.05: neutral at (1 - k^2)^2 = 0.0105, Eckhaus at 3 (1 - k^2)^2 = 0.0315 to
    leading order (corrections O(k - 1), 5 %): eps = 0.015 and 0.06 lie a factor two
    inside either side. The unstable q is long-wave, along the stripes' wave vector."""
    k = 1.05
    problem, y = _sh_stripes(eps, k)
    spec = bloch_spectrum(problem, y, eps, 32)
    assert spec.stable is not unstable
    if unstable:
        assert spec.max_rate > 1e-5
        assert 0 < abs(spec.q_max[0]) < 0.2 * k
    else:  # the phase mode's rate -D q^2 at the smallest q, below zero
        assert spec.max_rate < -1e-7


def test_continue_bloch_option(tmp_path, capsys):
    """``continue --bloch N`` on a planar Swift-Hohenberg scene (hexagons only, to
    keep it short) writes the Bloch table and limits, and the energies with the Maxwell
    point hexagons = flat; a negative --bloch is refused."""
    out = tmp_path / "run"
    argv = [
        "continue",
        "--gamma0=-2",
        "--gamma2=1",
        "--a=0.995",
        "--b=0.1",
        "--c=1",
        "--from",
        "hexagons",
        "--mu-range",
        "-0.0008",
        "0.01",
        "--ds-max",
        "0.003",
        "--ppw",
        "6",
        "--nev",
        "3",
        "--no-locate",
        "--bloch",
        "4",
        "--out",
        str(out),
        "--json",
    ]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert set(summary["bloch"]) == {"hexagons"}
    assert summary["bloch"]["hexagons"]["n_q"] == 4
    pairs = {tuple(c["states"]) for c in summary["maxwell_points"]}
    assert ("hexagons", "flat") in pairs
    for name in ("bloch_hexagons.csv", "maxwell_points.csv", "energies.png"):
        assert (out / name).is_file()
    rows = (out / "bloch_hexagons.csv").read_text().splitlines()
    assert rows[0].startswith("index,p,max_rate") and len(rows) > 5
    # ContinuationSpec checks the flag (0: off, the spec's default; negative: refused)
    assert main([*argv[:-5], "--bloch", "-1", "--out", str(tmp_path / "neg")]) == 2
    assert "--bloch = -1 is out of range" in capsys.readouterr().err
    assert not (tmp_path / "neg").exists()


def test_bloch_analysis_stops_on_request():
    """A stop request (Ctrl-C, SIGTERM, --max-wall) seen between the points of the
    Bloch analysis ends it with the status set and no partial table."""
    from types import SimpleNamespace

    from gsh_pypde.workflows.continuation import (
        ContinuationSpec,
        bloch_stability,
        compute_branches,
    )

    spec = ContinuationSpec(
        scene={"gamma0": -2.0, "gamma2": 1.0, "a": 0.995, "b": 0.1, "c": 1.0},
        start=("hexagons",),
        p_range=(-0.0008, 0.01),
        ds_max=0.003,
        ppw=6,
        nev=3,
        locate=False,
    )
    result = compute_branches(spec)
    assert result.status == "finished" and not result.bloch
    calls = []

    def check(t):
        calls.append(t)
        return "SIGINT received" if len(calls) > 2 else None

    monitor = SimpleNamespace(check=check, status="interrupted", reason="SIGINT received")
    result.spec.bloch = 2
    bloch_stability(result, monitor)
    assert len(calls) == 3  # two points analysed, stopped before the third
    assert result.status == "interrupted" and "Bloch" in result.message
    assert not result.bloch
