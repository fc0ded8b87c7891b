"""Steady states, continuation and stability of the full GSH (gsh_pypde.solvers.steady).

Every test checks a measured number against an independent result: Parseval, the
analytic rotation fields of the sphere, the linear growth rates of the basis modes,
the symmetry of the Jacobian of a gradient flow, the plain Swift-Hohenberg stripe law
U = 2 sqrt(Sigma_e), the normal-form fold as kappa -> 0 (a convergence rate fitted as a
slope), and time stepping started on the computed states.
"""

from __future__ import annotations

import io
import json
import math
import signal
import subprocess
import sys
import time
import warnings

import matplotlib.image as plt_image
import numpy as np
import pde
import pytest
import scipy.sparse as sparse

from gsh_pypde import GSHParameters
from gsh_pypde.cli import build_parser, main
from gsh_pypde.grids import SphereSurfaceGrid, SurfaceOfRevolutionGrid, Torus
from gsh_pypde.grids import mesh as gm
from gsh_pypde.grids.bases import basis_for_grid
from gsh_pypde.pde import GSHPDE
from gsh_pypde.plotting import plot_continuation
from gsh_pypde.solvers.steady import (
    ContinuationSettings,
    ParameterFamily,
    RealSpace,
    SteadyProblem,
    continue_branch,
    newton,
    stability,
    symmetry_generators,
)
from gsh_pypde.theory import resonant_amplitudes as theory_amplitudes
from gsh_pypde.tools.io import write_field
from gsh_pypde.workflows.continuation import (
    ContinuationSpec,
    compute_branches,
    default_out,
    hexagon_cell,
    make_cell,
    parse_cell,
    pattern_guess,
    resonant_normal_form,
    run_continuation,
    thresholds_table,
)
from gsh_pypde.workflows.simulate import SolverOptions, evolve, random_state

#: the paper's Fig. 4 scene
ETA, R40 = 0.328, 40.0


def _params(R=R40, sigma_e=1.0, eta=ETA):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # curvature-expansion warnings of small spheres
        if R is None:
            return GSHParameters.from_dimensionless(eta=eta, sigma_e=sigma_e)
        return GSHParameters.from_dimensionless(eta=eta, R_over_h=R, sigma_e=sigma_e)


def _cell_problem(params, cell="1x1", ppw=8.0):
    grid = make_cell(params, cell, ppw=ppw)
    problem = SteadyProblem(basis_for_grid(grid), ParameterFamily.sigma_e(params))
    return grid, problem


def _hexagons(params, ppw=8.0, amplitude_scale=1.0):
    grid, problem = _cell_problem(params, ppw=ppw)
    values = amplitude_scale * pattern_guess("hexagons", grid, params)
    return grid, problem, problem.space.pack(problem.basis.forward(values))


# ---------------------------------------------------------------------- real coordinates
@pytest.mark.parametrize("shape", [(12, 8), (11, 9), (16,)])
def test_real_space_is_parseval_isometry_on_patches(shape, rng):
    lengths = [[0.0, 10.0 + i] for i in range(len(shape))]
    grid = pde.CartesianGrid(lengths, list(shape), periodic=True)
    basis = basis_for_grid(grid)
    space = RealSpace.from_basis(basis)
    # real degrees of freedom: n per odd axis, n - 1 per even axis (Nyquist dropped)
    assert space.dim == math.prod(n - (1 - n % 2) for n in shape)
    c = basis.forward(rng.standard_normal(shape))
    y = space.pack(c)
    # round-off of a sum of ~100 squares
    assert y @ y == pytest.approx(basis.norm(c) ** 2, rel=1e-13)
    assert np.max(np.abs(space.unpack(y) - c)) < 1e-15
    assert np.allclose(space.values(y), basis.backward(c), atol=1e-14)


def test_real_space_on_sphere_and_torus(rng):
    sphere = basis_for_grid(SphereSurfaceGrid(radius=10.0, lmax=12))
    space = RealSpace.from_basis(sphere)
    assert space.dim == 13**2  # (L + 1)^2 real harmonics
    torus_grid = SurfaceOfRevolutionGrid(Torus(8.0, 3.0), 15, 9)
    torus = basis_for_grid(torus_grid)
    t_space = RealSpace.from_basis(torus)
    assert t_space.dim == 15 * 9  # odd sizes: every grid value is a degree of freedom
    for basis, sp in ((sphere, space), (torus, t_space)):
        c = basis.forward(rng.standard_normal(basis.shape))
        y = sp.pack(c)
        # Parseval of the basis' own norm, to round-off
        assert y @ y == pytest.approx(basis.norm(c) ** 2, rel=1e-12)
        assert np.max(np.abs(sp.unpack(y) - c)) < 1e-12


# ---------------------------------------------------------------------- symmetries
def _unit_sphere_xyz(grid):
    theta, phi = np.meshgrid(*grid.axes_coords, indexing="ij")
    return np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)


def test_sphere_rotation_generators_match_the_analytic_fields():
    """For u = x z the rotations about x, y, z give x y, z^2 - x^2, -y z (up to sign)."""
    grid = SphereSurfaceGrid(radius=5.0, lmax=8)
    basis = basis_for_grid(grid)
    x, y, z = _unit_sphere_xyz(grid)
    gens = dict(symmetry_generators(basis, basis.forward(x * z)))
    expect = {"rotation x": x * y, "rotation y": z * z - x * x, "rotation z": -y * z}
    for name, field in expect.items():
        g = basis.backward(gens[name])
        corr = abs(np.sum(g * field)) / np.sqrt(np.sum(g * g) * np.sum(field * field))
        # exact degree-2 fields on a Fejer grid: equal up to a factor, to round-off
        assert corr == pytest.approx(1.0, abs=1e-12), name


def test_torus_axial_rotation_generator():
    grid = SurfaceOfRevolutionGrid(Torus(8.0, 3.0), 15, 9)
    basis = basis_for_grid(grid)
    t1, t2 = np.meshgrid(*grid.axes_coords, indexing="ij")
    u = np.cos(2 * t1) * np.sin(t2)
    ((_, gen),) = symmetry_generators(basis, basis.forward(u))
    # d/dtheta1 of a band-limited field, exact to round-off
    assert np.max(np.abs(basis.backward(gen) + 2 * np.sin(2 * t1) * np.sin(t2))) < 1e-12


# ---------------------------------------------------------------------- eigenvalues
def test_jacobian_at_zero_equals_linear_rates():
    """At u = 0 the nonlinear term has no linear part: J is the diagonal linear part."""
    params = _params()
    _, problem = _cell_problem(params)
    sphere = SteadyProblem(
        basis_for_grid(SphereSurfaceGrid(radius=R40, lmax=16)), ParameterFamily.sigma_e(params)
    )
    for prob, method in ((problem, "dense"), (sphere, "lobpcg")):
        lam = np.sort(prob.model(1.0)["lam"])[::-1]
        st = stability(prob, np.zeros(prob.dim), 1.0, nev=12, method=method)
        assert st.symmetry_modes == []  # the generators vanish at u = 0
        k = st.eigenvalues.size
        # finite differences of a cubic at u = 0 are exact up to round-off; LOBPCG
        # converges to 1e-6 a_c in the residual, i.e. ~1e-12 a_c in the eigenvalue
        err = np.max(np.abs(st.eigenvalues - lam[:k])) / params.a_c
        assert err < 1e-8, (method, err)
    # the sphere's multiplicities 2l + 1 appear: the top 12 are one or two degrees
    assert sphere.space.dim == 17**2


def test_newton_on_hexagons_symmetric_jacobian_and_zero_modes():
    params = _params()
    _, problem, y0 = _hexagons(params)
    res = newton(problem, y0, 1.0)
    assert res.converged and res.residual < 1e-9
    h = res.history
    # superlinear: the last steps square the residual (up to the Krylov tolerance)
    assert h[-1] < 1e-2 * h[-2] and h[-2] < 0.1 * h[-3], h
    dense = stability(problem, res.y, 1.0, method="dense", nev=6)
    lob = stability(problem, res.y, 1.0, method="lobpcg", nev=6)
    # a gradient flow with exact (2x) dealiasing: J symmetric to round-off
    assert dense.asymmetry < 1e-10
    assert sorted(dense.symmetry_modes) == ["translation x1", "translation x2"]
    # J t = 0 for the translations, to the Newton tolerance
    assert max(dense.symmetry_residuals) < 1e-7
    # LOBPCG residual tolerance 1e-6 a_c -> eigenvalues to ~1e-10 a_c
    assert np.max(np.abs(lob.eigenvalues[:4] - dense.eigenvalues[:4])) < 1e-8 * params.a_c
    assert dense.stable and lob.stable  # Sigma_e = 1 is inside every hexagon window
    info = problem.describe(res.y, 1.0)
    assert info["u_min"] < -1.5 * info["u_max"]  # inward dimples (A < 0 in SI Eq. 71)


def test_stripes_have_one_translation_mode():
    params = _params()
    grid, problem = _cell_problem(params)
    y0 = problem.space.pack(problem.basis.forward(pattern_guess("stripes", grid, params)))
    res = newton(problem, y0, 1.0)
    names, T = problem.generators(res.y)
    assert res.converged and names == ["translation x1"] and T.shape[1] == 1


def test_sphere_steady_state_and_its_three_rotation_modes():
    """Newton on a sphere from a time-stepped state; the rotations are zero modes."""
    params = _params(R=15.0, sigma_e=1.0)
    grid = SphereSurfaceGrid(radius=15.0, lmax=20)
    # t = 6000 leaves a rate of 1e-5 a_c |u|: inside Newton's basin (measured)
    evo = evolve(GSHPDE(params), random_state(grid, 0.1, 3), (0, 6000), SolverOptions())
    problem = SteadyProblem(basis_for_grid(grid), ParameterFamily.sigma_e(params))
    y0 = problem.space.pack(problem.basis.forward(evo.state.data))
    res = newton(problem, y0, 1.0)
    assert res.converged and res.residual < 1e-9
    st = stability(problem, res.y, 1.0, method="lobpcg", nev=4)
    assert sorted(st.symmetry_modes) == ["rotation x", "rotation y", "rotation z"]
    # |J t| / a_c at an exact solution: 1.9e-9 measured (the Newton tolerance)
    assert max(st.symmetry_residuals) < 1e-7
    assert st.residual < 1e-5  # LOBPCG residual tolerance 1e-6 a_c, with a margin


@pytest.fixture(scope="module")
def mesh_steady_state():
    """A steady state on a small icosphere mesh (R = 8 h, 492 vertices, 6.6 vertices per
    wavelength), Newton from the end of a time-stepped run, and its problem."""
    params = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5)
    grid = gm.ellipsoid(8.0, 8.0, 8.0, frequency=7)
    start = pde.ScalarField(grid, 0.1 * np.random.default_rng(1).standard_normal(grid.shape))
    # t = 2000 leaves a relative rate of about 2e-5 (measured): in Newton's basin
    evo = evolve(GSHPDE(params), start, (0.0, 2000.0), SolverOptions())
    problem = SteadyProblem(basis_for_grid(grid), ParameterFamily.coefficient(params, "a"))
    y0 = problem.space.pack(problem.basis.forward(evo.state.data))
    return params, grid, problem, y0, newton(problem, y0, params.a)


def test_mesh_newton_reaches_a_steady_state(mesh_steady_state):
    """Newton-Krylov with the sparse linear part as preconditioner: the rate of the
    independent general-form evaluation (GSHPDE.evolution_rate: the Laplace-Beltrami
    operator applied twice, not the assembled linear matrix) vanishes at the result."""
    params, grid, problem, y0, res = mesh_steady_state
    assert res.converged and res.iterations <= 6, res.history
    u = problem.space.values(res.y)
    rate = GSHPDE(params).evolution_rate(pde.ScalarField(grid, u)).data
    basis = problem.basis
    rel = basis.norm(rate) / (params.a_c * basis.norm(u))
    assert rel < 1e-8  # Newton tolerance 1e-9, with round-off of the two evaluations
    assert np.ptp(u) > 1.0  # a pattern, not the flat film
    assert problem.generators(res.y, params.a, exact_only=True)[1].shape[1] == 0  # none
    # the flat film's leading rate by shift-invert Lanczos = the largest eigenvalue
    lam = problem.model(params.a)["lam"].toarray()
    assert problem.max_linear_rate(params.a) == pytest.approx(
        float(np.max(np.linalg.eigvalsh(lam))), rel=1e-8, abs=1e-12
    )  # Lanczos to its default tolerance (machine precision) on an isolated eigenvalue


def test_mesh_stability_against_finite_difference_jacobian(mesh_steady_state):
    """The largest eigenvalues of the Jacobian at the mesh steady state (LOBPCG, matrix-
    free, preconditioned by the sparse factorisation) against the eigenvalues of a dense
    Jacobian assembled by central differences of GSHPDE.evolution_rate in vertex values
    (similar to the symmetric one in real coordinates: the same eigenvalues)."""
    params, grid, problem, _, res = mesh_steady_state
    eq = GSHPDE(params)
    u = problem.space.values(res.y)
    n, h = u.size, 1e-5 * max(1.0, float(np.max(np.abs(u))))
    jac = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        plus = eq.evolution_rate(pde.ScalarField(grid, u + e)).data
        minus = eq.evolution_rate(pde.ScalarField(grid, u - e)).data
        jac[:, j] = (plus - minus) / (2 * h)
    fd = np.sort(np.linalg.eigvals(jac).real)[::-1]
    st = stability(problem, res.y, params.a, method="lobpcg", nev=6)
    assert st.symmetry_modes == [] and st.complete
    # measured 1.5e-8 a_c for both: the h^2 truncation of the two central-difference
    # Jacobians (the assembled one unchanged from h = 1e-4 to 1e-5); LOBPCG's residual
    # tolerance 1e-6 a_c gives eigenvalues to about its square over the gap. Before the
    # difference step followed the largest vertex value, the diagonal was off by 1.5e-6.
    tol = 1e-7 * params.a_c
    assert np.allclose(st.eigenvalues[:6], fd[:6], rtol=0, atol=tol), (st.eigenvalues, fd[:6])
    dense = stability(problem, res.y, params.a, method="dense")
    assert dense.asymmetry < 1e-9  # a gradient flow: J symmetric in real coords (9e-12)
    assert np.allclose(dense.eigenvalues[:6], fd[:6], rtol=0, atol=tol)


# ---------------------------------------------------------------------- physics
def test_plain_swift_hohenberg_limit():
    """kappa = 0: stripes bifurcate at Sigma_e = 0 with U^2 = 4 Sigma_e to leading order,
    stable; hexagons unstable just above onset; the flat film loses stability at 0."""
    params = _params(R=None, sigma_e=0.0)
    grid, problem = _cell_problem(params)
    sig = np.array([0.005, 0.01, 0.02])
    U2 = []
    for s in sig:
        y0 = problem.space.pack(
            problem.basis.forward(pattern_guess("stripes", grid, params.with_sigma_e(s)))
        )
        res = newton(problem, y0, s)
        assert res.converged
        U2.append(problem.describe(res.y, s)["U"] ** 2)
        assert stability(problem, res.y, s).stable
    slope, intercept = np.polyfit(sig, U2, 1)
    # U^2 = 4 Sigma_e + O(Sigma_e^2): the slope within 2 %, the onset within 1e-4
    assert slope == pytest.approx(4.0, rel=0.02)
    assert abs(intercept / slope) < 1e-4
    hex_guess = problem.space.pack(
        problem.basis.forward(pattern_guess("hexagons", grid, params.with_sigma_e(0.02)))
    )
    hexa = newton(problem, hex_guess, 0.02)
    assert hexa.converged and stability(problem, hexa.y, 0.02).n_unstable > 0
    lam_max = [float(np.max(problem.model(s)["lam"])) for s in (-1e-9, 1e-9)]
    assert lam_max[0] < 0 < lam_max[1]  # onset at Sigma_e = 0 (A = 1 exactly)


def _fold(R, ppw=6.0):
    """Continuation of the hexagons down through their fold at R/h = R: (fold, resonant
    normal-form fold, flat onset)."""
    p = _params(R=R, sigma_e=0.0)
    nf = resonant_normal_form(p)
    width = nf["flat"] - nf["hexagon_onset"]
    s0 = nf["flat"] + 0.5 * width
    p0 = p.with_sigma_e(s0)
    grid = hexagon_cell(p0, ppw=ppw)
    problem = SteadyProblem(basis_for_grid(grid), ParameterFamily.sigma_e(p))
    y0 = problem.space.pack(problem.basis.forward(pattern_guess("hexagons", grid, p0)))
    amp = float(np.linalg.norm(y0))
    scale = math.hypot(width, amp)
    settings = ContinuationSettings(
        ds=0.05 * scale, ds_max=0.2 * scale, ds_min=1e-9 * scale, stability=False, max_steps=60
    )
    lo, hi = nf["flat"] - 6 * width, nf["flat"] + 3 * width
    branch = continue_branch(problem, y0, s0, (lo, hi), direction=-1, settings=settings)
    folds = [sp.p for sp in branch.special if sp.kind == "fold"]
    assert folds, branch.message
    return folds[0], nf["hexagon_onset"], nf["flat"]


def test_hexagon_fold_approaches_resonant_normal_form():
    r"""As kappa -> 0 the fold approaches mu = -beta^2/(15 c') with beta = b +
    (3/2) Gamma1 k_c^2, c' = c + (2/3) Gamma2 k_c^2; the deviation falls like kappa^2."""
    R = np.array([100.0, 200.0, 400.0])
    ratios = []
    for r in R:
        fold, res, flat = _fold(r)
        ratios.append((fold - flat) / (res - flat))
    dev = np.array(ratios) - 1.0
    # measured 1.087, 1.021, 1.0053: the slaved harmonics add O(kappa^2)
    slope = np.polyfit(np.log(1.0 / R), np.log(dev), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.25), (ratios, slope)
    assert 0 < dev[-1] < 0.01


def test_time_stepping_confirms_the_computed_stability(rng):
    """A stable hexagon state stays; a state on the unstable lower branch leaves."""
    params = _params()
    grid, problem, y_up = _hexagons(params)
    up = newton(problem, y_up, 1.0)
    # the lower hexagon branch at Sigma_e = -0.2 (between the fold and the flat film)
    p_low = params.with_sigma_e(-0.2)
    _, _, y_low = _hexagons(p_low, amplitude_scale=0.5)
    low = newton(problem, y_low, -0.2)
    assert up.converged and low.converged
    st_up, st_low = stability(problem, up.y, 1.0), stability(problem, low.y, -0.2)
    assert st_up.stable and st_low.n_unstable == 1
    for res, st, s in ((up, st_up, 1.0), (low, st_low, -0.2)):
        kick = st.vectors[:, 0] + 0.3 * rng.standard_normal(problem.dim) / math.sqrt(problem.dim)
        y = res.y + 1e-3 * kick / np.linalg.norm(kick)
        state = pde.ScalarField(grid, problem.space.values(y))
        eq = GSHPDE(params.with_sigma_e(s))
        # e-folding time of the instability ~1 / (1.3e-3): 8000 is six of them
        evo = evolve(eq, state, (0, 8000), SolverOptions(tolerance=1e-6))
        y_end = problem.space.pack(problem.basis.forward(evo.state.data))
        dU = abs(problem.describe(y_end, s)["U"] - problem.describe(res.y, s)["U"])
        if st.stable:
            assert dU < 1e-4  # the kick of 1e-3 h rms decays
        else:
            assert dU > 0.1  # the state left: to the flat film or the upper hexagons


def test_hexagon_branch_at_R40_fold_and_flat_film():
    """The down half of the Fig. 4 hexagon branch: a fold where the tangent's parameter
    component and one eigenvalue change sign, then the flat film at A = 1."""
    spec = ContinuationSpec(
        scene={"eta": ETA, "R_over_h": R40, "sigma_e": 1.0},
        start=("hexagons",),
        p_range=(-0.8, 1.05),
        ppw=6.0,
        nev=4,
    )
    result = compute_branches(spec)
    branch = result.branches["hexagons"]
    arr = branch.arrays()
    assert np.all(arr["residual"] < ContinuationSettings().newton_tol)
    folds = [sp for sp in branch.special if sp.kind == "fold"]
    assert len(folds) == 1 and folds[0].located
    fold = folds[0]
    # at the fold the Jacobian is singular: its top eigenvalue (bisection bracket
    # s / 64 from zero) is tiny against the rate scale
    assert abs(fold.point.stability.eigenvalues[0]) < 2e-3 * result.params.a_c
    assert abs(fold.point.tangent_p) < 0.05
    # stable above the fold (upper branch), one unstable mode below it
    th = result.thresholds
    assert th["hexagon_fold"]["kind"] == "fold"
    assert th["hexagon_fold"]["value"] == pytest.approx(fold.p)
    flat = [sp for sp in branch.special if sp.kind == "flat"]
    # the branch meets u = 0 where the flat film loses stability (A = 1): linear
    # interpolation over one step, 1e-3 of the fold's distance
    assert flat and flat[0].p == pytest.approx(th["flat"]["value"], abs=1e-3 * abs(fold.p))
    # the time-stepping sweeps saw hexagons survive to about -0.3: the fold is below
    assert fold.p < -0.3


# ---------------------------------------------------------------------- command line
def test_parse_cell_rejects_bad_sizes():
    assert parse_cell("2x3") == ("hex", (2, 3))
    assert parse_cell("stripe") == ("stripe", (1, 1))
    for bad in ("0x1", "2", "axb", "9x9"):
        with pytest.raises(ValueError, match="--cell"):
            parse_cell(bad)


def test_cli_continue_writes_branches(tmp_path, capsys):
    out = tmp_path / "c"
    argv = [
        "continue",
        "--R-over-h",
        "40",
        "--eta",
        "0.328",
        "--sigma-e",
        "1",
        "--from",
        "hexagons",
        "--sigma-e-range",
        "0.8",
        "1.5",
        "--ppw",
        "6",
        "--out",
        str(out),
        "--json",
        "--quiet",
    ]
    code = main(argv)
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "finished"
    hexb = s["branches"]["hexagons"]
    assert hexb["max_newton_residual"] < s["newton_tolerance"]
    assert hexb["symmetry_modes"] and "hexagon triad" in hexb["perturbations"]
    data = json.loads((out / "branches.json").read_text())
    sig = np.array(data["hexagons"]["sigma_e"])
    assert sig.min() == pytest.approx(0.8) and sig.max() == pytest.approx(1.5)
    assert all(data["hexagons"]["stable"])
    for name in ("summary.json", "branch_hexagons.csv", "special_points.csv", "bifurcation.png"):
        assert (out / name).is_file()
    assert list((out / "states").glob("*.h5"))  # the ends of the branch
    # regression: a second continuation with other settings overwrote the first one's
    # files in the same directory (the default was runs/continue-R40 for every setting)
    again = [a if a != "1.5" else "1.6" for a in argv]
    assert main(again) == 2
    assert "holds a continuation with other settings" in capsys.readouterr().err
    assert json.loads((out / "branches.json").read_text()) == data  # untouched
    assert main(argv) == 0  # the same settings are computed again (no resume)
    capsys.readouterr()


def test_cli_continue_takes_raw_coefficients(tmp_path, capsys):
    """Regression (issue 25): ``continue --gamma0 .. --a .. --c ..`` failed with
    "ambiguous option: --c could match --c1, --cell". Raw coefficients are continued in
    mu = a_c - a; on a planar cell the flat film loses stability at mu = 0 exactly (the
    cell holds the k_c modes: A = 1 at a = a_c)."""
    out = tmp_path / "raw"
    argv = ["continue", "--gamma0", "-0.08", "--a", "0.0151", "--c", "0.0095", "--b", "0.01"]
    argv += ["--from", "stripes", "--max-steps", "3", "--no-locate", "--out", str(out)]
    assert main([*argv, "--json", "--quiet"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["parameter"] == "mu" and s["status"] == "finished"
    params = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, b=0.01)
    assert s["start"] == pytest.approx(params.a_c - params.a, rel=1e-12)
    assert abs(s["flat"]["p"]) < 1e-12 * params.a_c  # bisection to round-off
    assert s["branches"]["stripes"]["max_newton_residual"] < s["newton_tolerance"]
    # a continuation in Sigma_e needs material constants: one line, exit 2
    assert main([*argv, "--sigma-e-range", "0", "1", "--quiet"]) == 2
    assert "mu = a_c - a" in capsys.readouterr().err


@pytest.mark.slow  # 7 s; continue on every geometry stays in the default run
def test_cli_continue_from_a_mesh_field(tmp_path, capsys, mesh_steady_state):
    """``continue --from FIELD.h5`` on a triangle mesh (refused before): the branch from
    a run's end state, and the flat film's threshold against the largest eigenvalue of
    the assembled gamma0 L - gamma2 L^2 (dense, independent of the shift-invert Lanczos
    the workflow uses)."""
    params, grid, problem, y0, _ = mesh_steady_state
    path = tmp_path / "field.h5"
    write_field(pde.ScalarField(grid, problem.space.values(y0)), path, 2000.0)
    out = tmp_path / "c"
    raw = ["--gamma0", "-0.08", "--a", "0.0151", "--c", "0.0095", "--nu", "0.5"]
    argv = ["continue", "--from", str(path), *raw, "--max-steps", "2", "--nev", "2"]
    assert main([*argv, "--no-locate", "--out", str(out), "--json", "--quiet"]) == 0
    s = json.loads(capsys.readouterr().out)
    b = s["branches"]["field"]
    assert s["status"] == "finished" and b["points"] == 5 and b["symmetry_modes"] == []
    assert b["max_newton_residual"] < s["newton_tolerance"]
    assert "keeps no continuous symmetry" in b["perturbations"]
    lap = grid.laplacian.toarray()
    m = np.sqrt(grid.vertex_weights)
    sym = m[:, None] * (-0.08 * lap - params.gamma2 * lap @ lap) / m[None, :]  # symmetric
    top = float(np.max(np.linalg.eigvalsh(0.5 * (sym + sym.T))))
    # mu_flat = a_c - (largest rate of the a-free part); bisection and Lanczos both
    # to round-off: 1e-9 relative to a_c leaves room for the conditioning of L^2
    assert s["flat"]["p"] == pytest.approx(params.a_c - top, abs=1e-9 * params.a_c)
    assert (out / "bifurcation.png").is_file() and (out / "branch_field.csv").is_file()
    # a radius (constant curvature terms) or a continuation in R/h: one line, exit 2
    mat = ["continue", "--from", str(path), "--eta", "0.328", "--quiet"]
    assert main([*mat, "--R-over-h-range", "20", "60"]) == 2
    assert "whose curvature is its geometry's" in capsys.readouterr().err
    assert main([*mat, "--R-over-h", "40"]) == 2
    assert "give the scene without --R-over-h" in capsys.readouterr().err


def test_continuation_output_directories_follow_the_settings(tmp_path, capsys):
    a = ContinuationSpec(scene={"eta": 0.328, "R_over_h": 40}, p_range=(0.8, 1.5))
    b = ContinuationSpec(scene={"eta": 0.328, "R_over_h": 40}, p_range=(0.8, 1.6))
    assert default_out(a) != default_out(b)
    assert default_out(a) == default_out(ContinuationSpec(**vars(a)))
    assert default_out(a).name.startswith("continue-R40-")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "summary.json").write_text("{}")  # a simulation's directory
    code = main(["continue", "--eta", "0.328", "--R-over-h", "40", "--out", str(run_dir)])
    assert (
        code == 2 and "holds files (summary.json) but no settings.json" in capsys.readouterr().err
    )


def test_continuation_in_R_warns_where_the_expansion_fails(caplog):
    """Regression: --R-over-h-range 10 50 ran without a word on R/h = 10, where the
    expansion's validity measure is 0.79 (> 0.2) for eta 0.328."""
    from gsh_pypde.workflows.continuation import _warn_outside_expansion

    spec = ContinuationSpec(
        scene={"eta": 0.328, "sigma_e": 1}, parameter="R_over_h", p_range=(10, 50)
    )
    with caplog.at_level("WARNING", logger="gsh_pypde"):
        _warn_outside_expansion(spec)
    assert "R/h = 10 the curvature expansion is beyond its validity" in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING", logger="gsh_pypde"):
        _warn_outside_expansion(ContinuationSpec(**{**vars(spec), "p_range": (40, 50)}))
    assert caplog.text == ""


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--cell", "0x2"], "--cell"),
        (["--sigma-e-range", "2", "1"], "--sigma-e-range"),
        (["--ppw", "2"], "--ppw"),
        (["--eta", "0.328", "--sigma-e", "5", "--sigma-e-range", "0", "1"], "--sigma-e"),
        (["--from", "no-such-file.h5"], "--from"),
    ],
)
def test_cli_continue_bad_input_names_the_flag(args, flag, tmp_path, capsys):
    code = main(["continue", "--out", str(tmp_path / "x"), "--quiet", *args])
    assert code == 2
    assert flag in capsys.readouterr().err


def test_cli_continue_sigint_writes_what_was_computed(tmp_path):
    out = tmp_path / "c"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "gsh_pypde",
            "continue",
            "--from",
            "hexagons",
            "--out",
            str(out),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # interrupt inside the first branch: after its progress line (a fixed sleep raced
        # with the whole run once the solver got faster: it finished in under 6 s), plus
        # 0.5 s, a fifth of that branch's 2.4 s on a quiet machine
        head = []
        for line in proc.stderr:
            head.append(line)
            if line.startswith("continuing hexagons down"):
                break
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=60)
        err = "".join(head) + rest
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "the continuation stopped (interrupted)" in err  # said, not reported finished
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted"
    assert s["branches"]["hexagons"]["points"] >= 1


def test_max_wall_stops_with_time_limit(tmp_path):
    spec = ContinuationSpec(scene={"eta": ETA, "R_over_h": R40}, start=("stripes",))
    result = run_continuation(spec, tmp_path / "w", max_wall=1e-3)
    assert result.status == "time limit" and result.exit_code == 3
    assert (tmp_path / "w" / "summary.json").is_file()
    # regression: the upper half that never started was reported as "running"
    assert result.branches["stripes"].status.endswith("up: not run")


def test_cli_continue_repeated_from_and_help_defaults():
    """Regressions: a second --from replaced the first; --help stated ppw 10 (it is 8)."""
    args = build_parser().parse_args(["continue", "--from", "hexagons", "--from", "stripes"])
    assert args.start == ["hexagons", "stripes"]
    sub = build_parser()._subparsers._group_actions[0].choices["continue"]
    helps = {a.dest: a.help for a in sub._actions}
    spec = ContinuationSpec()
    assert f"default {spec.ppw:g})" in helps["ppw"]
    assert f"default {spec.max_steps})" in helps["max_steps"]
    assert f"default {spec.nev})" in helps["nev"]
    assert "resumable" not in helps["max_wall"]  # a continuation does not resume


# ---------------------------------------------------------------------- slow
@pytest.mark.slow
def test_fig4_diagram_at_R40(tmp_path):
    """Both branches at R/h = 40: hexagons stable from their fold far beyond Eq. 3's
    upper line, into the a < 0 regime; stripes stable above their lower branch point."""
    result = run_continuation(ContinuationSpec(scene={"eta": ETA, "R_over_h": R40}), tmp_path)
    th = result.thresholds
    assert th["hexagon_fold"]["kind"] == "fold"
    assert th["stripe_lower"]["kind"] == "branch point"
    upper = th["hexagon_upper"]
    eq3 = result.closed_forms()["eq3"]["hexagon_upper"]
    # measured 33.7 on the 1x1 cell: more than three times Eq. 3's 7.07, where a < 0
    assert upper["kind"] == "branch point" and upper["value"] > 3 * eq3
    assert result.params.with_sigma_e(upper["value"]).a < 0
    for b in result.branches.values():
        assert np.all(b.arrays()["residual"] < 1e-9)
    assert (tmp_path / "bifurcation.png").is_file()


@pytest.mark.slow
def test_larger_cell_admits_more_perturbations_same_hexagons():
    """On 2x2 cells the hexagon state is the same; its sideband perturbations leave the
    Sigma_e = 1 and 15 hexagons of R/h = 40 stable but destabilise them at 25, where the
    1x1 cell still calls them stable (measured thresholds 21.7 on 2x2, 33.7 on 1x1)."""
    params = _params()
    for s, stable_2x2 in ((1.0, True), (15.0, True), (25.0, False)):
        p = params.with_sigma_e(s)
        e = []
        for cell in ("1x1", "2x2"):
            grid, problem = _cell_problem(params, cell=cell)
            y0 = problem.space.pack(problem.basis.forward(pattern_guess("hexagons", grid, p)))
            res = newton(problem, y0, s)
            st = stability(problem, res.y, s, nev=6, method="lobpcg")
            e.append(problem.describe(res.y, s)["energy_density"])
            assert res.converged
            assert st.stable == (cell == "1x1" or stable_2x2), (cell, s, st.eigenvalues)
        assert e[0] == pytest.approx(e[1], rel=1e-9)  # the same periodic state


@pytest.mark.slow
def test_thresholds_table_R20_to_200():
    """The table's measured facts at R/h = 20 to 200 (docs/theory.md): no fold and no
    stable stripes at 20; below that an ordered fold < onset < stripes, a fold that
    approaches the resonant normal form, and no weakly nonlinear upper threshold."""
    r20, *rows = thresholds_table([20.0, 40.0, 100.0, 200.0])
    assert all(r["status"] == "finished" for r in (r20, *rows))
    # R/h = 20: the stable hexagons start at a branch point (11.8), not at a fold
    assert r20["gsh_hexagon_fold"] is None and r20["gsh_hexagon_fold_kind"] == "branch point"
    assert r20["gsh_stripe_lower"] is None  # stripes never stable on the 1x1 cell
    for r in rows:
        assert r["gsh_hexagon_fold_kind"] == "fold"
        assert r["gsh_hexagon_fold"] < r["gsh_flat"] < r["gsh_stripe_lower"]
        # measured 4.8x, 21x and 82x Eq. 3's upper line at R/h = 40, 100, 200: the
        # hexagons stay stable into a < 0 (3x leaves room for the step and cell)
        assert r["gsh_hexagon_upper"] > 3 * r["eq3_hexagon_upper"]
        assert r["gsh_hexagon_restable"] is None  # no second window below R/h = 300
    # the fold approaches the resonant normal form as R/h grows (measured deviations
    # 0.55, 0.087, 0.021; the fast test fits the kappa^2 law)
    dev = [abs(r["gsh_hexagon_fold"] / r["resonant_hexagon_fold"] - 1) for r in rows]
    assert dev[0] > dev[1] > dev[2]


@pytest.mark.slow
def test_torus_newton_from_time_stepped_state():
    torus_scene = {"gamma0": -0.079, "a": 0.017, "c": 0.075, "nu": 0.5}
    params = GSHParameters.from_coefficients(**{k: v for k, v in torus_scene.items()})
    grid = SurfaceOfRevolutionGrid(Torus(30.0, 10.0), 61, 21)
    evo = evolve(GSHPDE(params), random_state(grid, 0.1, 0), (0, 5000), SolverOptions())
    problem = SteadyProblem(basis_for_grid(grid), ParameterFamily.coefficient(params, "a"))
    y0 = problem.space.pack(problem.basis.forward(evo.state.data))
    # products on the torus grid (dealias "none") break the continuous rotation: no
    # phase condition for it (with one, Newton stalled at 1e-7, measured)
    assert problem.symmetry_defects(params.a)["rotation about the axis"] > 1e-3
    res = newton(problem, y0, params.a, max_iter=30)
    assert res.converged and res.residual < 1e-9, res.message
    st = stability(problem, res.y, params.a, nev=4, method="dense")
    assert st.symmetry_modes == [] and "rotation about the axis" in st.broken_symmetries
    # a gradient flow: symmetric J on the torus as well (measured 3e-10)
    assert st.asymmetry < 1e-8


def test_continuation_figure_keeps_its_size():
    """Regression: the Eq. 3 threshold labels of the analytic curves, placed in data
    coordinates outside the zoom panel's limits, stretched the saved figure to 5584 px
    wide (with a 'constrained_layout not applied' warning); they are clipped now."""
    p = np.linspace(-0.4, 30.0, 60)
    u = 2.0 * np.sqrt(np.clip(p + 0.4, 0.0, None))
    branches = {"hexagons": {"p": p, "U": u, "stable": p > -0.3}}
    special = [{"kind": "fold", "p": -0.4, "U": 1.2}]
    fig = plot_continuation(branches, special=special, flat=0.0, kappa=1.0 / R40)
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the layout warning of the defect
        fig.savefig(buf, format="png", dpi=50, bbox_inches="tight")
    height, width = plt_image.imread(io.BytesIO(buf.getvalue())).shape[:2]
    w_in, h_in = fig.get_size_inches()
    # the tight box is the figure's own up to its margins: measured 1.01 x 1.02 of
    # the figure size with the fix, 3.99 x 0.94 without; 10 % allows for font metrics
    assert width < 1.1 * w_in * 50 and height < 1.1 * h_in * 50


def test_spec_takes_one_start_name_and_checks_its_range():
    """Regression: start='hexagons' was split into its characters ('h', 'e', ...) and
    the run failed with "--from 'h': not a pattern"; p_range=3 gave a raw TypeError."""
    assert ContinuationSpec(start="hexagons").start == ("hexagons",)
    with pytest.raises(ValueError, match="p_range"):
        ContinuationSpec(p_range=3)


def test_a_bad_start_claims_no_directory_and_unreadable_files_are_one_line(tmp_path, capsys):
    """Regression: --from triangles wrote settings.json before failing, so the corrected
    command into the same directory was refused ("other settings"); an unreadable file
    gave a traceback (OSError from HDF5)."""
    from gsh_pypde.cli import main

    out = tmp_path / "c"
    assert main(["continue", "--from", "triangles", "--out", str(out), "--quiet"]) == 2
    assert not out.exists()
    junk = tmp_path / "junk.h5"
    junk.write_text("not a field")
    assert main(["continue", "--from", str(junk), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "not a stored field" in err and "Traceback" not in err
    assert not out.exists()


def test_continuation_figure_zoom_legend_and_labels():
    """Regressions (issue 25): the zoom panel sampled the resonant normal form from -0.15
    (400 points over the whole range) and missed its fold at -0.241; "flat film" was in
    the legend three times; the Eq. 3 label next to the left edge was cut off."""
    from gsh_pypde.workflows.continuation_files import _resonant_samples

    params = _params()
    res = resonant_normal_form(params)
    p_range = (-0.7234, 37.49)  # the default range at R/h = 40
    s = _resonant_samples(params, p_range)
    amp = theory_amplitudes(params, s)
    drawn = s[np.isfinite(amp["hexagons"])]
    # the curve starts within 1e-4 of its fold (samples clustered like t^2 there: the
    # first at 1/399^2 of the fold-to-onset width, 1.5e-6) and the two hexagon roots
    # meet there: within 1 % of U_H at the fold
    assert drawn.min() - res["hexagon_onset"] < 1e-4
    first = np.flatnonzero(np.isfinite(amp["hexagons_unstable"]))[0]
    assert amp["hexagons_unstable"][first] == pytest.approx(amp["hexagons"][first], rel=1e-2)
    zoom = (s > res["hexagon_onset"]) & (s < res["flat"])
    assert zoom.sum() >= 100  # densely enough to draw the fold
    p = np.linspace(-0.4, 30.0, 60)
    u = 2.0 * np.sqrt(np.clip(p + 0.4, 0.0, None))
    branches = {"hexagons": {"p": p, "U": u, "stable": p > -0.3}}
    fig = plot_continuation(
        branches,
        special=[{"kind": "fold", "p": -0.4, "U": 1.2}],
        flat=0.0,
        kappa=1.0 / R40,
        curves={"resonant normal form": {"p": s, **amp}},
    )
    main_ax, zoom_ax = fig.axes[:2]
    labels = [t.get_text() for t in main_ax.get_legend().get_texts()]
    assert sum("flat film" in t for t in labels) == 1
    curve = next(ln for ln in zoom_ax.lines if ln.get_label() == "resonant normal form")
    x = np.asarray(curve.get_xdata())[np.isfinite(np.asarray(curve.get_ydata(), dtype=float))]
    assert x.min() - res["hexagon_onset"] < 1e-4
    fig.canvas.draw()
    for ax in (main_ax, zoom_ax):
        box = ax.get_window_extent()
        for text in ax.texts:
            if text.get_visible():  # a label shown lies wholly inside its panel's width
                ext = text.get_window_extent()
                assert box.x0 - 1 <= ext.x0 and ext.x1 <= box.x1 + 1
                assert not text.get_clip_on()


def test_mesh_shift_lies_above_the_rates_of_local_coefficients():
    """Regression: on a mesh with local coefficients (a material scene) the linear part
    carries the equivalent sphere's gamma0 and a, not the scene's; the preconditioner's
    shift took the scene's dispersion maximum, fell below the largest rate on a small
    sphere (R 8 h: 0.0256 against 0.0285), and CHOLMOD refused sigma - Lambda as not
    positive definite (the capsule's continuation failed). The shift must lie above the
    largest eigenvalue of the linear part (dense, 362 vertices), and the factorisation
    work."""
    params = GSHParameters.from_dimensionless(eta=0.328, sigma_e=1.0)  # the mesh's curvature
    grid = gm.ellipsoid(8.0, 8.0, 8.0, frequency=6)
    problem = SteadyProblem(basis_for_grid(grid), ParameterFamily.sigma_e(params))
    m = problem.model(params.sigma_e)
    top = float(np.max(np.linalg.eigvals(m["lam"].toarray()).real))
    shift = problem._shift(params.sigma_e)
    assert shift > top + 0.5 * params.a_c, (shift, top)  # the margin a_c, less round-off
    v = np.random.default_rng(0).standard_normal(m["lam"].shape[0])
    w = problem.preconditioner(params.sigma_e)(v)
    np.testing.assert_allclose((m["lam"] - shift * sparse.identity(len(v))) @ w, v, atol=1e-8)
