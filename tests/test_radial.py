"""Tests of the sine basis of py-pde's SphericalSymGrid (u(r) in a solid ball).

Exact solutions: sin(k_n r)/r, k_n = n pi / R, are eigenfunctions of the 3D radial
Laplacian with u(R) = 0, and small modes grow at -gamma0 k^2 - gamma2 k^4 - a. The
discrete energy's gradient is the rate; a blow-up on the ball ends like one on a patch.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pde
import pytest

from gsh_pypde import GSHParameters, RadialBasis, basis_for_grid
from gsh_pypde.cli import main
from gsh_pypde.pde import GSHPDE
from gsh_pypde.solvers import SCHEMES, SpectralETDSolver
from gsh_pypde.tools.io import read_field
from gsh_pypde.workflows.simulate import make_grid, random_state

R, N = 30.0, 48
CURVED = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0)
DIAGONAL_SCHEMES = [n for n, c in SCHEMES.items() if getattr(c, "linear_part", "") != "sparse"]


def _ball(radius=R, n=N):
    grid = pde.SphericalSymGrid(radius, n)
    return grid, basis_for_grid(grid), grid.axes_coords[0]


def _smooth_coefficients(rng, n=N, amp=1.5):
    """Coefficients of a smooth random state of max |u| about amp (16 modes of 48 carry
    it), padded with zeros to n modes (the same function on a finer grid)."""
    c = rng.standard_normal(N) * np.exp(-0.5 * (np.arange(N) / 6.0) ** 2)
    c *= amp / np.max(np.abs(_ball()[1].backward(c)))
    return np.concatenate([c, np.zeros(n - N)])


def _smooth_state(grid, rng, amp=1.5):
    """A smooth random state on a ball of N points, zero at the surface."""
    return pde.ScalarField(grid, basis_for_grid(grid).backward(_smooth_coefficients(rng, amp=amp)))


def test_registry_and_refusals():
    grid, basis, r = _ball()
    assert isinstance(basis, RadialBasis) and basis.shape == grid.shape
    np.testing.assert_allclose(basis.r, r, rtol=1e-15)  # py-pde's cell centres
    with pytest.raises(ValueError, match="full ball"):
        basis_for_grid(pde.SphericalSymGrid((2.0, 10.0), 16))
    with pytest.raises(ValueError, match="dealias.*allowed: 'none'"):
        basis.check_dealias("2")
    with pytest.raises(ValueError, match="n"):
        RadialBasis(10.0, 1)
    with pytest.raises(ValueError, match="radius"):
        RadialBasis(-1.0, 8)


@pytest.mark.parametrize("n", [1, 7, 30, N])
def test_laplacian_of_sine_modes_is_exact(n):
    """L sin(k r)/r = -k^2 sin(k r)/r to round-off, for the lowest, middle and highest
    mode; the mode is one coefficient of amplitude 1."""
    _, basis, r = _ball()
    k = n * math.pi / R
    u = np.sin(k * r) / r
    c = basis.forward(u)
    expected = np.zeros(N)
    expected[n - 1] = 1.0
    # the DST's round-off, 1e-16 per coefficient times sqrt(N)
    np.testing.assert_allclose(c, expected, rtol=0, atol=1e-14)
    lap = basis.backward(basis.eigenvalues * c)
    # round-off of the other coefficients (1e-16) is multiplied by up to
    # max|lambda| / k^2 = (N/n)^2 against the mode's own eigenvalue
    tol = 1e-14 * (N / n) ** 2 * k**2 * np.max(np.abs(u))
    np.testing.assert_allclose(lap, -(k**2) * u, rtol=0, atol=tol)
    assert basis.eigenvalues[n - 1] == pytest.approx(-(k**2), rel=1e-15)


def test_round_trip_and_quadrature(rng):
    """forward and backward are inverse; the quadrature is the ball's integral, exact
    for products of two modes below the highest (4 pi int sin sin dr = 2 pi R delta)."""
    _, basis, r = _ball()
    c = rng.standard_normal(N)
    u = basis.backward(c)
    # round-off of two real DSTs of 48 points
    np.testing.assert_allclose(basis.forward(u), c, rtol=0, atol=1e-13)
    v = rng.standard_normal(N)
    np.testing.assert_allclose(basis.backward(basis.forward(v)), v, rtol=0, atol=1e-12)
    phi = np.sin(np.outer(r, np.arange(1, N) * math.pi / R)) / r[:, None]
    gram = np.array([[basis.integrate(a * b) for b in phi.T] for a in phi.T])
    # round-off of a sum of 48 terms of size ~1 against 2 pi R ~ 190
    np.testing.assert_allclose(gram, 2 * math.pi * R * np.eye(N - 1), rtol=0, atol=1e-11)
    # Parseval: norm and inner from coefficients equal the quadrature of u^2
    w = basis.backward(v)
    assert basis.norm(c) ** 2 * basis.volume == pytest.approx(basis.integrate(u * u), rel=1e-13)
    assert basis.inner(c, v) == pytest.approx(basis.integrate(u * w), rel=1e-12)
    assert basis.volume == pytest.approx(pde.SphericalSymGrid(R, N).volume, rel=1e-15)
    # a smooth non-mode function, 4 pi r^2 exp(-r^2/9): even in r and e^-100 small at R,
    # so every Euler-Maclaurin term of the midpoint rule vanishes: round-off only
    exact = math.pi**1.5 * 27 * math.erf(R / 3) - 18 * math.pi * R * math.exp(-(R**2) / 9)
    assert basis.integrate(np.exp(-((r / 3) ** 2))) == pytest.approx(exact, rel=1e-13)


def test_max_abs_bound_contract():
    _, basis, _ = _ball()
    c = np.zeros(N)
    c[3] = 1.0
    assert basis.max_abs_bound(c) >= np.max(np.abs(basis.backward(c)))
    c[5] = np.nan
    assert not basis.max_abs_bound(c) <= 1e300  # NaN: the guard's comparison fails


def test_boundary_condition_is_pypde_dirichlet():
    """The basis' modes are those of py-pde's finite differences with bc u(R) = 0 (and
    bc_lap the same, Lap u(R) = 0), not of its default (Neumann): the growth rate of
    sin(k r)/r (Rayleigh quotient of py-pde's rate) converges at second order to the
    basis' exact one with Dirichlet conditions, and not at all with Neumann ones."""
    p = GSHParameters(gamma0=-0.08, a=0.0151, c=0.0095)
    k = 4 * math.pi / R
    exact = GSHPDE(p).linear_growth_rate(k)
    errors = {}
    for name, bc in (("dirichlet", {"value": 0}), ("neumann", None)):
        eq = GSHPDE(p, bc=bc)
        for n in (N, 2 * N):
            grid, basis, r = _ball(n=n)
            phi = 1e-7 * np.sin(k * r) / r  # nonlinear terms 1e-14 relative
            c = basis.forward(phi)
            spectral = eq.linear_rates(basis) * c + eq.make_nonlinear(basis)(c)
            sigma = basis.inner(c, spectral) / basis.inner(c, c)
            assert sigma == pytest.approx(exact, rel=1e-12)  # exact mode, round-off
            rate = eq.evolution_rate(pde.ScalarField(grid, phi)).data
            vol = grid.cell_volume_data[0]
            errors[name, n] = abs(np.sum(vol * rate * phi) / np.sum(vol * phi**2) - exact)
    coarse, fine = errors["dirichlet", N], errors["dirichlet", 2 * N]
    # second order: halving dr divides the error by about 4 (measured 4.0)
    assert fine < coarse / 3 and fine < 1e-2 * abs(exact)
    # Neumann: measured 50 % off at 48 points and 90 % at 96, growing with n
    assert errors["neumann", 2 * N] > 100 * fine


def test_energy_gradient_is_the_rate(rng):
    """dF_h/dt = -int(rate^2) exactly (central difference along the rate) and the energy's
    derivative along any direction v is -<rate, v>. Tolerance: the central difference with
    a relative step of 1e-4 has a truncation error of a few 1e-9 relative."""
    grid, basis, _ = _ball()
    eq = GSHPDE(CURVED)
    lam = eq.linear_rates(basis)
    nonlinear, energy = eq.make_nonlinear(basis), eq.make_energy(basis)
    c = basis.forward(_smooth_state(grid, rng).data)
    rate = lam * c + nonlinear(c)
    for direction in (rate, rng.standard_normal(N) * np.exp(-np.arange(N) / 10)):
        eps = 1e-4 * basis.norm(c) / basis.norm(direction)
        dfd = (energy(c + eps * direction) - energy(c - eps * direction)) / (2 * eps)
        expected = -basis.inner(rate, direction)
        assert abs(dfd - expected) < 1e-7 * abs(expected)
    assert eq.energy(pde.ScalarField(grid, basis.backward(c))) == pytest.approx(energy(c))


def test_energy_falls_as_the_dissipation_says_along_a_run(rng):
    """Along a short adaptive run the energy falls monotonically and its change between
    snapshots is -int(rate^2) dt (Simpson's rule of the dissipation in time)."""
    grid, basis, _ = _ball()
    eq = GSHPDE(CURVED)
    lam, nonlinear = eq.linear_rates(basis), eq.make_nonlinear(basis)
    storage = pde.MemoryStorage()
    eq.solve(
        _smooth_state(grid, rng, amp=0.5),
        t_range=10.0,
        solver=SpectralETDSolver,
        tolerance=1e-8,
        tracker=[storage.tracker(interrupts=0.25)],
    )
    times = np.array(storage.times)
    coeffs = [basis.forward(f.data) for f in storage.data]
    energy = eq.make_energy(basis)
    f = np.array([energy(c) for c in coeffs])
    diss = np.array([basis.norm(lam * c + nonlinear(c)) ** 2 * basis.volume for c in coeffs])
    assert np.all(np.diff(f) < 0)
    h = np.diff(times)[::2]
    simpson = -h / 3 * (diss[:-2:2] + 4 * diss[1:-1:2] + diss[2::2])
    # Simpson's error (h^4/90 times the 4th time derivative of the dissipation) and the
    # solver's tolerance 1e-8: measured below 1e-4
    np.testing.assert_allclose(f[2::2] - f[:-2:2], simpson, rtol=1e-3)


@pytest.mark.parametrize("scheme", DIAGONAL_SCHEMES)
def test_single_mode_grows_at_the_dispersion_relation(scheme):
    """A small mode sin(k r)/r grows by exp(sigma dt) in one step, to round-off, with
    sigma = -gamma0 k^2 - gamma2 k^4 - a written out here."""
    grid, basis, r = _ball()
    p = GSHParameters(gamma0=-0.08, a=0.0151, c=0.0095)
    eq = GSHPDE(p)
    n = round(math.sqrt(0.08 / (2 * p.gamma2)) * R / math.pi)  # next to k_c: growing
    k = n * math.pi / R
    sigma = -p.gamma0 * k**2 - p.gamma2 * k**4 - p.a
    assert sigma > 0 and sigma == pytest.approx(eq.linear_growth_rate(k), rel=1e-14)
    amp, dt = 1e-9, 5.0  # cubic term c amp^2 dt ~ 1e-19 relative: below round-off
    mode = np.sin(k * r) / r
    res = eq.solve(
        pde.ScalarField(grid, amp * mode),
        t_range=dt,
        dt=dt,
        solver=SpectralETDSolver,
        scheme=scheme,
        tracker=None,
    )
    # round-off of four DSTs relative to the mode's maximum
    np.testing.assert_allclose(
        res.data, math.exp(sigma * dt) * amp * mode, rtol=0, atol=1e-13 * amp * k
    )


def test_blow_up_on_the_ball_honours_the_contract(tmp_path, capsys):
    """Regression: this run on py-pde's Runge-Kutta solver ended in a TypeError traceback
    and left no summary.json. Now: exit 1, status 'diverged' with what to change, and the
    last good state in field.h5 (the first step overflows, exp(-a dt) = e^200: the
    initial state)."""
    argv = ["run", "--geometry", "spherical-sym", "--gamma0", "-0.08", "--a", "-5"]
    argv += ["--c", "0.0095", "--dt", "40", "--out", str(tmp_path), "--quiet"]
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 1 and "Traceback" not in err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "diverged" and "smaller fixed dt" in s["message"]
    assert s["solver"]["basis"].startswith("RadialBasis")
    field, t = read_field(tmp_path / "field.h5")
    assert t == s["t_end"] == 0.0
    params = GSHParameters(gamma0=-0.08, a=-5.0, c=0.0095)
    grid = make_grid(params, "spherical-sym")[0]
    start = random_state(grid, s["noise"], s["seed"]).data
    # the state came back through one DST pair: round-off of the largest value
    np.testing.assert_allclose(field.data, start, rtol=0, atol=1e-14 * np.max(np.abs(start)))


def test_spherical_sym_run_finishes_on_the_spectral_solver(tmp_path, capsys):
    """A normal run: finished, on the spectral solver with its scheme and threads
    options, the boundary condition stated, the energy never rising."""
    argv = ["run", "--geometry", "spherical-sym", "--eta", "0.328", "--sigma-e", "1"]
    argv += ["--t-end", "300", "--scheme", "etdrk2", "--threads", "2"]
    status = main([*argv, "--out", str(tmp_path), "--quiet", "--no-steady"])
    assert status == 0, capsys.readouterr().err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "finished" and s["t_end"] == pytest.approx(300.0)
    assert s["solver"]["name"] == "spectral ETD (etdrk2)" and s["solver"]["dealias"] == "none"
    assert "Dirichlet" in s["resolution"]["boundary"]
    with open(tmp_path / "timeseries.csv", newline="") as fh:
        energy = np.array([float(row["energy"]) for row in csv.DictReader(fh)])
    # adaptive ETD steps change F by the local error ~ tolerance |F|: slack 1e-6 |F|
    assert np.max(np.diff(energy) / np.abs(energy[1:])) < 1e-6
    assert energy[-1] < energy[0]


@pytest.mark.slow
def test_spectral_run_agrees_with_pypde_finite_differences():
    """The same run written twice: the spectral solver in the sine basis and py-pde's
    adaptive Runge-Kutta on its finite differences with bc u(R) = 0 (the basis'
    conditions), with the curvature terms. The difference at t = 100 falls at second
    order in dr (measured 2.2 % and 0.51 % of the L2 norm at 48 and 96 points)."""
    errors = []
    for n in (N, 2 * N):
        grid, basis, _ = _ball(n=n)
        c = _smooth_coefficients(np.random.default_rng(3), n, amp=1.0)
        state = pde.ScalarField(grid, basis.backward(c))
        eq = GSHPDE(CURVED, bc={"value": 0})
        spectral = eq.solve(state, t_range=100, solver=SpectralETDSolver, tolerance=1e-8)
        fd = eq.solve(state, t_range=100, solver=pde.RungeKuttaSolver, tolerance=1e-8)
        diff = spectral.data - fd.data
        errors.append(math.sqrt(basis.integrate(diff**2) / basis.integrate(spectral.data**2)))
    # second order: a factor of about 4 (3 allows the boundary's first-order closure)
    assert errors[1] < errors[0] / 3 and errors[1] < 0.01, errors
