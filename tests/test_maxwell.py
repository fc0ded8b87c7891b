r"""Energies and Maxwell points (gsh_pypde.solvers.steady.maxwell, ``continue``).

The reference is the plain Swift-Hohenberg equation with a quadratic term,
:math:`\partial_t u = \epsilon u - (1 + \Delta)^2 u - b u^2 - c u^3` (GSH with
gamma0 = -2, gamma2 = 1, a = 1 - eps, G1 = G2 = 0 on a planar cell; mu = a_c - a = eps).
Its amplitude equations :math:`\dot A_1 = \epsilon A_1 - 2 b \bar A_2 \bar A_3 - 3c(|A_1|^2
+ 2|A_2|^2 + 2|A_3|^2) A_1` are the gradient flow of the mean of the energy density
:math:`-\epsilon u^2/2 + ((1+\Delta)u)^2/2 + b u^3/3 + c u^4/4` on
:math:`u = \sum_j A_j e^{i k_j x} + c.c.` With the means of hexagons of amplitude R
(:math:`\langle u^2\rangle = 6R^2`, :math:`\langle u^3\rangle = 12R^3`,
:math:`\langle u^4\rangle = 90R^4`, checked numerically below) and the sign of R that
lowers the cubic term:

.. math:: F_H = -3\epsilon R^2 - 4|b| R^3 + \tfrac{45}{2} c R^4,\qquad
          F_S = -\epsilon R^2 + \tfrac32 c R^4 \to -\epsilon^2/(6c),

with :math:`R = (|b| + \sqrt{b^2 + 15c\epsilon})/(15c)`. Hexagons = flat: :math:`F_H = 0`
and :math:`F_H' = 0`: :math:`R = 4|b|/(45c)`, :math:`\epsilon = -8b^2/(135c)`.
Hexagons = stripes: :math:`\epsilon = 1.91313\,b^2/c` (root of :math:`F_H = F_S`).
The amplitude equations are the leading order in :math:`m = b^2/c`; the slaved
harmonics and the next order of the expansion shift both points by a relative O(m),
measured as 0.62 m (hexagons-flat) and 4.8 m (hexagons-stripes) from its scaling
between m = 0.01 and 0.0025 (the slow test).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pde
import pytest
from scipy.optimize import brentq

from gsh_pypde import GSHParameters
from gsh_pypde.grids.bases import basis_for_grid
from gsh_pypde.solvers.steady import ParameterFamily, SteadyProblem, stability, uniform_state
from gsh_pypde.workflows.continuation import ContinuationSpec, compute_branches


def _hexagon_energy(eps: float, b: float, c: float) -> float:
    R = (abs(b) + math.sqrt(b * b + 15.0 * c * eps)) / (15.0 * c)
    return -3.0 * eps * R**2 - 4.0 * abs(b) * R**3 + 22.5 * c * R**4


def _amplitude_maxwell(b: float, c: float) -> dict[str, float]:
    """The amplitude equations' Maxwell points in eps (module docstring)."""
    m = b * b / c
    stripes = brentq(
        lambda e: _hexagon_energy(e, b, c) + e * e / (6.0 * c), 0.1 * m, 10.0 * m, xtol=1e-14
    )
    return {"flat": -8.0 * m / 135.0, "stripes": stripes}


def test_hexagon_means_and_amplitude_energy():
    """The means behind F_H, computed on a grid (exact for trigonometric polynomials),
    and the Maxwell points of F_H: independently by root finding on F_H itself."""
    R = 0.37
    Lx, Ly = 4 * math.pi, 4 * math.pi / math.sqrt(3)
    x, y = np.meshgrid(
        np.arange(32) * Lx / 32, np.arange(24) * Ly / 24, indexing="ij"
    )  # 32 x 24 points resolve u^4 (wavenumbers up to 4 k_c) exactly
    u = 2 * R * (np.cos(x) + 2 * np.cos(0.5 * x) * np.cos(0.5 * math.sqrt(3) * y))
    # round-off of a mean of 768 values of size ~1
    assert np.mean(u**2) == pytest.approx(6 * R**2, rel=1e-12)
    assert np.mean(u**3) == pytest.approx(12 * R**3, rel=1e-12)
    assert np.mean(u**4) == pytest.approx(90 * R**4, rel=1e-12)
    b, c = 0.3, 1.7
    ref = _amplitude_maxwell(b, c)
    # hexagons = flat: the zero of F_H on its own (brentq to 1e-14 relative)
    lo = -b * b / (15 * c) * (1 - 1e-12)  # the fold, where the hexagons begin
    assert brentq(lambda e: _hexagon_energy(e, b, c), lo, 0.0, xtol=1e-16) == pytest.approx(
        ref["flat"], rel=1e-9
    )
    assert ref["stripes"] / (b * b / c) == pytest.approx(1.913129, rel=1e-6)


def _sh_maxwell(b: float) -> dict[str, float]:
    """Maxwell points of the package in eps = mu, on the minimal hexagon cell."""
    m = b * b
    spec = ContinuationSpec(
        scene={"gamma0": -2.0, "gamma2": 1.0, "a": 1.0 - 0.5 * m, "b": b, "c": 1.0},
        p_range=(-0.08 * m, 2.5 * m),
        p_start=0.5 * m,
        ds_max=0.32 * m,
        locate=False,
        ppw=6,
        nev=3,
    )
    result = compute_branches(spec)
    assert result.status == "finished"
    out = {}
    for c in result.maxwell:
        if c.first == "hexagons" and c.second in ("flat", "stripes"):
            assert c.method == "newton"
            assert c.stable["hexagons"]  # the stable upper hexagons
            out[c.second] = c.p
    return out


def test_maxwell_points_of_swift_hohenberg_near_onset():
    """At m = b^2/c = 0.01 the package's Maxwell points agree with the amplitude
    equations to within 1.5 times their O(m) correction (module docstring)."""
    b = 0.1
    got, ref = _sh_maxwell(b), _amplitude_maxwell(b, 1.0)
    assert got["flat"] == pytest.approx(ref["flat"], rel=1.5 * 0.62 * b * b)
    assert got["stripes"] == pytest.approx(ref["stripes"], rel=1.5 * 4.8 * b * b)


@pytest.mark.slow
def test_maxwell_points_converge_linearly_in_m():
    """The deviation from the amplitude equations is O(m): a quarter at m/4 (to 10 %),
    and the linear extrapolation to m = 0 matches them to 0.2 % (the O(m^2) rest)."""
    b1, b2 = 0.1, 0.05
    g1, g2 = _sh_maxwell(b1), _sh_maxwell(b2)
    for key in ("flat", "stripes"):
        r1 = g1[key] / _amplitude_maxwell(b1, 1.0)[key] - 1.0
        r2 = g2[key] / _amplitude_maxwell(b2, 1.0)[key] - 1.0
        assert r1 / r2 == pytest.approx(4.0, rel=0.1)
        assert (4.0 * r2 - r1) / 3.0 == pytest.approx(0.0, abs=2e-3)


def test_uniform_state_energy_and_stability():
    """u0 = -sqrt(-a/c) for b = 0, a < 0: its energy density that of the package's
    energy of the constant field, its leading rate the dense Jacobian's largest
    eigenvalue (both to round-off: the same discrete equations)."""
    base = GSHParameters.from_dimensionless(eta=0.328, R_over_h=40.0, sigma_e=12.0)
    state = uniform_state(base)
    assert state is not None
    a, b, c = base.a, base.b, base.c
    assert a * state["u0"] + b * state["u0"] ** 2 + c * state["u0"] ** 3 == pytest.approx(
        0.0, abs=1e-12 * abs(a * state["u0"])
    )
    grid = pde.CartesianGrid([[0, 4 * math.pi / base.k_c]] * 2, [16, 16], periodic=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        problem = SteadyProblem(basis_for_grid(grid), ParameterFamily.sigma_e(base))
    y = problem.space.pack(problem.basis.forward(np.full(grid.shape, state["u0"])))
    assert problem.relative_residual(y, 12.0) < 1e-12  # a steady state (round-off)
    info = problem.describe(y, 12.0)
    assert info["energy_density"] == pytest.approx(state["energy_density"], rel=1e-10)
    from gsh_pypde.solvers.steady.maxwell import uniform_branch

    ub = uniform_branch(problem, np.array([12.0]))
    stab = stability(problem, y, 12.0, method="dense", nev=3)
    # the JVP's central difference: ~1e-10 of a_c (JVP_STEP)
    assert ub["leading_eigenvalue"][0] == pytest.approx(stab.eigenvalues[0], abs=1e-7 * base.a_c)


def test_relaxed_wavenumber_of_swift_hohenberg_stripes():
    """Stripes of the plain SH equation minimise their energy at k = 1: the amplitude
    equations' :math:`-(\\epsilon - (1-k^2)^2)^2/(6c)` is least there (to 1e-3: the
    higher orders of the expansion, measured 1e-5, and the search tolerance 1e-4)."""
    from gsh_pypde.solvers.steady import newton
    from gsh_pypde.workflows.continuation_relax import RelaxedPattern

    eps = 0.05
    base = GSHParameters(gamma0=-2.0, gamma2=1.0, a=1.0 - eps, c=1.0)
    grid = pde.CartesianGrid([[0.0, 2 * math.pi / 1.05]], [24], periodic=True)  # k = 1.05
    problem = SteadyProblem(basis_for_grid(grid), ParameterFamily.growth_rate(base))
    x = grid.cell_coords[..., 0]
    amp = 2 * math.sqrt((eps - (1 - 1.05**2) ** 2) / 3)
    y = newton(problem, problem.space.pack(problem.basis.forward(amp * np.cos(1.05 * x))), eps).y
    best = RelaxedPattern(grid, problem).minimum(y, eps)
    assert best is not None
    assert 1.05 * best["s"] == pytest.approx(1.0, abs=1e-3)
    # the energy at k = 1: -eps^2/(6c) to O(eps^3) (the next order, 7e-3 relative here)
    assert best["energy_density"] == pytest.approx(-(eps**2) / 6, rel=0.02)
    assert best["energy_density"] < problem.describe(y, eps)["energy_density"]
