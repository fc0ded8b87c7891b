"""The GSH equation on the surface of a sphere: exact linear rates, energy, convergence,
and the hexagons of Fig. S1."""

from __future__ import annotations

import numpy as np
import pde
import pytest
from scipy.special import sph_harm_y

from gsh_pypde import GSHParameters
from gsh_pypde.grids import SphereSurfaceGrid, basis_for_grid
from gsh_pypde.pde import GSHPDE
from gsh_pypde.solvers import SpectralETDSolver

# Fig. S1: gamma0 = -0.08, a = 0.0151, c = 0.0095 on R/h = 80, Table 1 b, Gamma1, Gamma2
FIG_S1 = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, radius=80.0)


def run(eq, state, t_end, *, tracker=None, dt=None, **solver_kw):
    """Fixed steps when dt is given, else adaptive."""
    solver = SpectralETDSolver(eq, adaptive=dt is None, **solver_kw)
    ctrl = pde.Controller(solver, t_range=t_end, tracker=tracker)
    return ctrl.run(state.copy(), dt=dt), solver


def ylm_field(grid, l, m):
    th, ph = grid.axes_coords
    T, P = np.meshgrid(th, ph, indexing="ij")
    return pde.ScalarField(grid, np.real(sph_harm_y(l, m, T, P)))


@pytest.mark.parametrize("dealias", ["none", "3/2", "2"])
def test_linear_growth_rate_of_each_degree(dealias):
    """A tiny Y_lm grows as exp(sigma_l t), sigma_l = gamma0 lam - gamma2 lam^2 - a with
    lam = -l(l+1)/R^2: the linear part is integrated exactly (ETD). Amplitude 1e-9, so
    the quadratic terms change the rate by ~1e-9 relative."""
    grid = SphereSurfaceGrid(radius=80.0, lmax=40)
    eq = GSHPDE(FIG_S1)
    t_end = 50.0
    for l, m in [(0, 0), (20, 5), (40, 40)]:
        state = ylm_field(grid, l, m) * 1e-9
        out, _ = run(eq, state, t_end, dt=5.0, dealias=dealias)
        lam = -l * (l + 1) / 80.0**2
        sigma = FIG_S1.gamma0 * lam - FIG_S1.gamma2 * lam**2 - FIG_S1.a
        ratio = out.data / state.data
        mask = np.abs(state.data) > 1e-3 * np.abs(state.data).max()
        np.testing.assert_allclose(ratio[mask], np.exp(sigma * t_end), rtol=1e-6)


def test_energy_never_rises_on_the_sphere(rng):
    """Gradient flow: F(t) is non-increasing along an adaptive run (slack: 1e-9 of |F|
    for the per-step local error at tolerance 1e-5)."""
    grid = SphereSurfaceGrid(radius=40.0, lmax=48)
    eq = GSHPDE(GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=1 / 40, sigma_e=1.0))
    state = pde.ScalarField.random_normal(grid, std=0.2, rng=rng)
    energies = []
    tracker = pde.trackers.CallbackTracker(
        lambda f, t: energies.append(eq.energy(f, method="spectral", dealias="2")), interrupts=5.0
    )
    run(eq, state, 400.0, tracker=tracker, tolerance=1e-5, dealias="2")
    e = np.array(energies)
    assert e[-1] < e[0]
    assert np.all(np.diff(e) <= 1e-9 * np.abs(e[:-1]) + 1e-12)


def test_convergence_in_lmax(rng):
    """Spectral convergence: a field started from low-degree noise, evolved to t = 150
    (pattern forming, U ~ 2 h), converges geometrically in lmax. Compared on degrees
    <= 24 against lmax 96; k_c R = 28 sets where the spectrum starts to decay."""
    from gsh_pypde.grids.sht import resize_coefficients

    R, L_ref = 40.0, 96
    params = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=1 / R, sigma_e=1.0)
    eq = GSHPDE(params)
    ref_sht = SphereSurfaceGrid(radius=R, lmax=L_ref).sht
    c0 = np.zeros(ref_sht.nalm, dtype=complex)
    low = ref_sht.ell <= 12
    c0[low] = 0.3 * (rng.normal(size=low.sum()) + 1j * rng.normal(size=low.sum()))
    c0[ref_sht.m == 0] = c0[ref_sht.m == 0].real
    lmaxes = (32, 40, 48, 64)
    results = {}
    for L in (*lmaxes, L_ref):
        grid = SphereSurfaceGrid(radius=R, lmax=L)
        b = basis_for_grid(grid)
        state = pde.ScalarField(grid, b.backward(resize_coefficients(c0, L_ref, L)))
        out, _ = run(eq, state, 150.0, dt=0.5, dealias="2")
        results[L] = resize_coefficients(b.forward(out.data), L, 24)
    ref = results[L_ref]
    errors = [np.abs(results[L] - ref).max() / np.abs(ref).max() for L in lmaxes]
    assert np.all(np.diff(errors) < 0), errors
    # geometric: log(error) falls at least 0.1 per degree (measured 0.17)
    assert np.polyfit(lmaxes, np.log(errors), 1)[0] < -0.1, errors
    assert errors[-1] < 1e-3, errors  # lmax 64 = 2.3 k_c R


def test_convergence_in_dt():
    """ETDRK2 is second order in time on the sphere: slope of log(error) vs log(dt)."""
    grid = SphereSurfaceGrid(radius=40.0, lmax=32)
    params = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=1 / 40, sigma_e=1.0)
    eq = GSHPDE(params)
    state = ylm_field(grid, 20, 3) * 0.5 + ylm_field(grid, 21, 0) * 0.5
    ref, _ = run(eq, state, 40.0, dt=0.05, scheme="etdrk4", dealias="2")
    dts = np.array([2.0, 1.0, 0.5])
    err = [
        np.abs(run(eq, state, 40.0, dt=dt, scheme="etdrk2", dealias="2")[0].data - ref.data).max()
        for dt in dts
    ]
    slope = np.polyfit(np.log(dts), np.log(err), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.3)  # asymptotic range reached by dt = 0.5
    assert err[-1] < 1e-3


def test_fig_s1_forms_inward_hexagons():
    """The coefficients of Fig. S1 (R/h = 80) form hexagons of inward dimples: about
    830 dimples, 12 = the Euler characteristic x 6 of net five-fold charge."""
    from gsh_pypde.morphology import analyze

    grid = SphereSurfaceGrid(radius=80.0, lmax=111)
    eq = GSHPDE(FIG_S1)
    state = pde.ScalarField.random_normal(grid, std=0.1, rng=np.random.default_rng(1))
    out, _ = run(eq, state, 3000.0, tolerance=1e-4)
    res = analyze(out, wavelength=FIG_S1.wavelength)
    assert res.label == "hexagonal", res
    assert res.inward and out.data.min() < -1.5 * out.data.max()  # dimples ~2x peaks
    assert res.topological_charge == 12  # sum of (6 - neighbours) on a sphere
