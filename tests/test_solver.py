"""Tests of the spectral basis and the ETD spectral solver."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pde
import pytest

from gsh_pypde.grids import FourierBasis, SphereBasis, SphereSurfaceGrid, basis_for_grid
from gsh_pypde.parameters import GSHParameters
from gsh_pypde.pde import GSHPDE
from gsh_pypde.solvers import (
    SCHEMES,
    SimulationDivergedError,
    SimulationInterrupted,
    SpectralETDSolver,
    StepController,
    phi_functions,
)
from gsh_pypde.trackers import EnergyTracker, SteadyStateTracker
from gsh_pypde.workflows.simulate import SolverOptions, evolve, make_grid, random_state

PLANAR = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.0, sigma_e=1.0)
CURVED = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0)


def _box(params, n_wave, n_points, ndim=2):
    length = n_wave * params.wavelength
    return pde.CartesianGrid([[0, length]] * ndim, [n_points] * ndim, periodic=True)


def _noise(grid, rng, amp=0.05):
    return pde.ScalarField(grid, amp * rng.standard_normal(grid.shape))


# ----------------------------------------------------------------------- phi functions
@pytest.mark.parametrize(
    "z", [0.0, 1e-12, -1e-7, 0.3, -0.5, 0.999, -0.999, 1.0, -1.0, 1.001, -3.0, 7.5, -60.0, -1e6]
)
def test_phi_functions_against_mpmath(z):
    phis = phi_functions(np.array([z]), 3)
    mpmath.mp.dps = 120  # the cancellation at z = 1e-12 costs ~36 digits
    zz = mpmath.mpf(z)
    for k, val in enumerate(phis):
        if zz == 0:
            exact = mpmath.mpf(1) / mpmath.factorial(k)
        else:
            taylor = sum(zz**j / mpmath.factorial(j) for j in range(k))
            exact = (mpmath.exp(zz) - taylor) / zz**k
        # series below |z| = 1 and the expm1 recurrence above are accurate to a few
        # ulps; the recurrence loses at most ~10x near |z| = 1 (see phi_functions)
        assert float(val[0]) == pytest.approx(float(exact), rel=2e-14, abs=1e-300)


def test_phi_functions_no_fp_errors_and_overflow_check():
    z = np.array([-1e12, -745.0, -800.0, 0.0, 699.0])
    phis = phi_functions(z, 3)  # conftest makes fp errors raise: must not raise
    assert all(np.all(np.isfinite(p)) for p in phis)
    with pytest.raises(ValueError, match="time step too large"):
        phi_functions(np.array([800.0]))


# ----------------------------------------------------------------------- Fourier basis
@pytest.mark.parametrize("shape", [(16,), (12, 10), (9, 7), (6, 8, 10)])
def test_fourier_basis_transforms(shape, rng):
    lengths = tuple(2.0 + i for i in range(len(shape)))
    basis = FourierBasis(shape, lengths)
    grid = pde.CartesianGrid([[0, length] for length in lengths], list(shape), periodic=True)
    x = grid.cell_coords
    # a mode well inside the band: Laplacian eigenvalue exact
    k = np.array([2 * np.pi * (1 + i) / length for i, length in enumerate(lengths)])
    u = np.cos(x @ k + 0.3)
    c = basis.forward(u)
    lap = basis.backward(basis.eigenvalues * c)
    # exact eigenfunction of the Fourier Laplacian: error is FFT round-off
    np.testing.assert_allclose(lap, -np.sum(k * k) * u, atol=1e-12 * np.sum(k * k))
    # round trip, Parseval norm and quadrature
    v = rng.standard_normal(shape)
    cv = basis.forward(v)
    np.testing.assert_allclose(basis.forward(basis.backward(cv)), cv, atol=1e-14)
    v_proj = basis.backward(cv)  # Nyquist-free part of v
    assert basis.norm(cv) == pytest.approx(np.sqrt(np.mean(v_proj**2)), rel=1e-12)
    assert basis.integrate(v) == pytest.approx(np.mean(v) * math.prod(lengths), rel=1e-12)
    # padding is exact interpolation; truncation inverts it
    for dealias in ("3/2", "2"):
        fine = basis.dealiased(dealias)
        cf = basis.pad(cv, fine)
        np.testing.assert_allclose(basis.truncate(cf, fine), cv, atol=1e-15)
        assert fine.norm(cf) == pytest.approx(basis.norm(cv), rel=1e-12)


def test_dealiasing_makes_products_exact():
    """u^2 (3/2 rule) and u^3 (2 rule) of a near-cutoff mode: no alias on kept modes."""
    n, length = 16, 2 * np.pi
    basis = FourierBasis((n,), (length,))
    x = (np.arange(n) + 0.5) * length / n
    u = np.cos(7 * x)  # highest retained mode, |m| = 7 < 8
    c = basis.forward(u)
    for dealias, power in (("3/2", 2), ("2", 3)):
        fine = basis.dealiased(dealias)
        prod = fine.backward(basis.pad(c, fine)) ** power
        got = basis.truncate(fine.forward(prod), fine)
        # exact: cos^2 = (1 + cos 14x)/2 -> only the mean survives truncation;
        # cos^3 = (3 cos 7x + cos 21x)/4 -> 3/4 cos 7x
        want = basis.forward(np.full(n, 0.5) if power == 2 else 0.75 * u)
        np.testing.assert_allclose(got, want, atol=1e-15)
    # without padding the cubic aliases (21 = -11 mod 16 -> kept mode 5): detectably wrong
    got = basis.forward(u**3)
    assert np.max(np.abs(got - basis.forward(0.75 * u))) > 0.1


def test_basis_registry_rejects_unsupported_grids():
    with pytest.raises(ValueError, match="periodic"):
        basis_for_grid(pde.CartesianGrid([[0, 1]], [8], periodic=False))
    with pytest.raises(ValueError, match="no spectral discretisation"):
        basis_for_grid(pde.PolarSymGrid(5, 8))


# ----------------------------------------------------------------------- solver: linear
DIAGONAL_SCHEMES = [n for n, c in SCHEMES.items() if getattr(c, "linear_part", "") != "sparse"]


@pytest.mark.parametrize("scheme", DIAGONAL_SCHEMES)
def test_fourier_mode_growth_is_exact(scheme):
    """A small-amplitude Fourier mode grows by exp(sigma dt) in one step, to round-off."""
    eq = GSHPDE(PLANAR)
    grid = _box(PLANAR, 2, 16)
    x, y = grid.cell_coords[..., 0], grid.cell_coords[..., 1]
    kx = 2 * np.pi * 2 / grid.axes_bounds[0][1]
    amp = 1e-9  # cubic term relative size c amp^2 dt ~ 1e-19: below round-off
    for mode, k in ((np.cos(kx * x), kx), (np.sin(kx * x + kx * y), np.sqrt(2) * kx)):
        dt = 5.0
        state = pde.ScalarField(grid, amp * mode)
        res = eq.solve(
            state, t_range=dt, dt=dt, solver=SpectralETDSolver, scheme=scheme, tracker=None
        )
        growth = math.exp(eq.linear_growth_rate(k) * dt)
        np.testing.assert_allclose(res.data, growth * amp * mode, rtol=0, atol=1e-13 * amp)


def test_stable_far_beyond_explicit_limit(rng):
    """Fixed dt = 2 for 300 steps stays bounded; explicit Euler needs dt < 4e-3 here."""
    eq = GSHPDE(CURVED)
    grid = pde.CartesianGrid([[0, 32]] * 2, [64, 64], periodic=True)  # dx = 0.5
    basis = basis_for_grid(grid)
    lin = eq.linear_growth_rate(eigenvalue=basis.eigenvalues)
    # explicit Euler stability limit of the stiffest (spectral) mode: 3.9e-3 here
    dt_euler = 2 / np.max(np.abs(lin))
    assert dt_euler < 5e-3
    dt = 2.0
    res, info = eq.solve(
        _noise(grid, rng),
        t_range=300 * dt,
        dt=dt,
        solver="spectral_etd",
        tracker=None,
        ret_info=True,
    )
    assert info["solver"]["steps"] == 300
    assert np.all(np.isfinite(res.data))
    # bounded by the amplitude scale of the saturated pattern (u_* ~ 1.4)
    assert 0.1 < np.max(np.abs(res.data)) < 5.0
    assert dt / dt_euler > 500


# ----------------------------------------------------------------------- convergence
@pytest.fixture(scope="module")
def nonlinear_start():
    rng = np.random.default_rng(7)
    eq = GSHPDE(CURVED)
    grid = _box(CURVED, 3, 32)
    st = pde.ScalarField(grid, 0.5 * rng.standard_normal(grid.shape)).smooth(1.0)
    # develop a smooth nonlinear state (amplitude ~0.5) to start the convergence runs
    return eq, eq.solve(st, t_range=50, solver="spectral_etd", tracker=None, tolerance=1e-8)


@pytest.mark.parametrize(
    ("scheme", "dts", "slope_range", "ceiling"),
    [
        # measured slopes: 1.97 (etdrk2); 3.7-3.9 (etdrk4, approaching 4 from below as
        # the pre-asymptotic term dies out); ceilings ~3x the measured finest errors
        ("etdrk2", [2.0, 1.0, 0.5, 0.25], (1.85, 2.15), 2e-8),
        ("etdrk4", [2.0, 1.0, 0.5], (3.5, 4.3), 1e-10),
    ],
)
def test_temporal_convergence_order(nonlinear_start, scheme, dts, slope_range, ceiling):
    eq, st0 = nonlinear_start
    t_end = 20.0
    # reference: etdrk4 with dt = 1/64, error ~ (1/32)^4 smaller than at dt = 0.5
    ref = eq.solve(
        st0, t_range=t_end, dt=t_end / 1280, solver="spectral_etd", scheme="etdrk4", tracker=None
    )
    errs = []
    for dt in dts:
        res = eq.solve(
            st0, t_range=t_end, dt=dt, solver="spectral_etd", scheme=scheme, tracker=None
        )
        errs.append(np.sqrt(np.mean((res.data - ref.data) ** 2)))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert slope_range[0] < slope < slope_range[1], (slope, errs)
    assert errs[-1] < ceiling


# ----------------------------------------------------------------------- physics checks
def test_energy_never_rises_along_adaptive_run(rng):
    eq = GSHPDE(CURVED)
    grid = _box(CURVED, 4, 48)
    tracker = EnergyTracker(eq, interrupts=5.0)
    eq.solve(
        _noise(grid, rng), t_range=1000, solver="spectral_etd", tolerance=1e-4, tracker=tracker
    )
    energy = tracker.to_arrays()["energy"]
    assert tracker._method == "spectral"  # auto-detected Lyapunov function of the solver
    # the semi-discrete spectral system decreases F_h exactly; ETD steps under error
    # control change it by the local error ~ tolerance * F per step. Measured: strictly
    # decreasing; slack 1e-6 |F| per interval covers a rise at the tolerance level
    rises = np.diff(energy) / np.abs(energy[1:])
    assert np.max(rises) < 1e-6
    assert energy[-1] < energy[0]


@pytest.mark.parametrize("kappa", [0.0, 0.025])
def test_wavelength_from_structure_factor(kappa, rng):
    """Peak of the radially averaged power spectrum at k_c (planar: 2 pi eta^(-1/3))."""
    params = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=kappa, sigma_e=1.0)
    eq = GSHPDE(params)
    grid = _box(params, 8, 96)
    res = eq.solve(_noise(grid, rng), t_range=1000, solver="spectral_etd", tracker=None)
    length = grid.axes_bounds[0][1]
    n = grid.shape[0]
    power = np.abs(np.fft.rfft2(res.data)) ** 2
    kx = 2 * np.pi * np.fft.fftfreq(n, length / n)
    ky = 2 * np.pi * np.fft.rfftfreq(n, length / n)
    kk = np.hypot(kx[:, None], ky[None, :])
    dk = 2 * np.pi / length
    shells = np.rint(kk / dk).astype(int)
    weight = np.ones_like(power)
    weight[:, 1:] = 2.0  # rfft half plane
    spectrum = np.bincount(shells.ravel(), (weight * power).ravel())
    spectrum /= np.maximum(np.bincount(shells.ravel(), weight.ravel()), 1.0)
    spectrum[0] = 0.0
    k_peak = np.argmax(spectrum) * dk
    # the spectrum is resolved in shells of width dk = 2 pi / L: one shell of tolerance
    assert abs(k_peak - params.k_c) <= dk
    if kappa == 0:
        wavelength = 2 * np.pi * 0.328 ** (-1 / 3)
        assert abs(2 * np.pi / k_peak - wavelength) <= wavelength**2 * dk / (2 * np.pi)


@pytest.mark.parametrize("sigma_e", [0.05, 0.1])
def test_stripe_amplitude_law(sigma_e):
    """U = max u - min u = 2 sqrt(Sigma_e) for planar stripes near onset."""
    params = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.0, sigma_e=sigma_e)
    eq = GSHPDE(params)
    lam = params.wavelength
    grid = pde.CartesianGrid([[0, 4 * lam], [0, lam]], [48, 12], periodic=True)
    x = grid.cell_coords[..., 0]
    # crest on a cell centre (and trough 6 cells further): max - min of the grid values
    # is then the continuous amplitude; otherwise sampling costs 1 - cos(k dx/2) = 3.4 %
    x0 = x[0, 0]
    state = pde.ScalarField(grid, 0.5 * np.sqrt(sigma_e) * np.cos(params.k_c * (x - x0)))
    # rtol far below the paper's 1e-5: the energy must resolve amplitude changes << eps
    steady = SteadyStateTracker(eq, window=500, rtol=1e-9)
    res = eq.solve(state, t_range=1e5, solver="spectral_etd", tolerance=1e-6, tracker=steady)
    assert steady.steady
    amplitude = np.ptp(res.data)
    eps = 1 - params.normal_form.A  # = 3 Sigma_e / (4 u_*^2), the expansion parameter
    # weakly nonlinear theory: U = 2 sqrt(Sigma_e) (1 + O(eps)); the third harmonic gives
    # a correction ~ -eps/200 (measured -eps/290); eps/50 bounds it
    assert amplitude / (2 * np.sqrt(sigma_e)) == pytest.approx(1.0, abs=eps / 50)


# ----------------------------------------------------------------------- guard
def _huge_state(params, rng):
    grid = _box(params, 2, 24)
    x = grid.cell_coords[..., 0]
    return pde.ScalarField(grid, 30.0 * np.cos(params.k_c * x) + rng.standard_normal(grid.shape))


def test_guard_fires_with_message_and_last_good_state(rng):
    eq = GSHPDE(PLANAR)
    state = _huge_state(PLANAR, rng)
    # cubic stiffness 3 c u^2 ~ 24 per unit time: explicit treatment at dt = 5 explodes
    with pytest.raises(SimulationDivergedError) as excinfo:
        eq.solve(state, t_range=100, dt=5.0, solver="spectral_etd", tracker=None)
    err = excinfo.value
    msg = str(err)
    assert "dt" in msg and "resolution" in msg and "err.state" in msg
    assert isinstance(err.state, pde.ScalarField)
    assert np.all(np.isfinite(err.state.data))
    assert 0 <= err.t < 100
    assert err.reason


def test_adaptive_recovers_from_huge_amplitude(rng):
    """Too-large steps (NaN or runaway) are rejected and retried, the run finishes."""
    eq = GSHPDE(PLANAR)
    state = _huge_state(PLANAR, rng)
    res, info = eq.solve(
        state,
        t_range=50,
        solver="spectral_etd",
        tracker=None,
        adaptive=True,
        dt=50.0,
        ret_info=True,
    )
    assert info["solver"]["rejected_steps"] > 0
    assert np.all(np.isfinite(res.data))
    assert np.max(np.abs(res.data)) < 30


class _NaNSolver(SpectralETDSolver):
    """Test double: the nonlinear term returns NaN for its first `n_bad` calls."""

    name = "test_nan_spectral"
    n_bad = 2

    def _setup(self, state, adaptive):
        setup = super()._setup(state, adaptive)
        func = setup.scheme.nonlinear
        calls = [0]

        def nonlinear(c):
            calls[0] += 1
            out = func(c)
            return out * np.nan if calls[0] <= self.n_bad else out

        setup.scheme.nonlinear = nonlinear
        return setup


def test_forced_nan_adaptive_retries_fixed_raises(rng):
    eq = GSHPDE(PLANAR)
    state = _noise(_box(PLANAR, 2, 16), rng)
    solver = _NaNSolver(eq, adaptive=True)
    res = pde.Controller(solver, t_range=10, tracker=None).run(state, dt=1.0)
    assert solver.info["rejected_steps"] >= 1
    assert np.all(np.isfinite(res.data))

    solver = _NaNSolver(eq, adaptive=False)
    with pytest.raises(SimulationDivergedError, match="non-finite") as excinfo:
        pde.Controller(solver, t_range=10, tracker=None).run(state, dt=1.0)
    assert excinfo.value.t == 0
    np.testing.assert_allclose(
        excinfo.value.state.data,
        basis_for_grid(state.grid).backward(basis_for_grid(state.grid).forward(state.data)),
        atol=1e-15,
    )


# ----------------------------------------------------------------------- API
def test_solve_by_name_class_with_storage(rng):
    eq = GSHPDE(CURVED)
    state = _noise(_box(CURVED, 2, 16), rng)
    storage = pde.MemoryStorage()
    res = eq.solve(
        state,
        t_range=20,
        solver=SpectralETDSolver,
        scheme="etdrk4",
        dealias="2",
        tracker=storage.tracker(interrupts=5),
    )
    assert len(storage) == 5  # t = 0, 5, 10, 15, 20
    np.testing.assert_allclose(storage[-1].data, res.data)
    with pytest.raises(TypeError, match="class not an instance"):  # py-pde 0.59 rule
        eq.solve(state, t_range=1, solver=SpectralETDSolver(eq))


def test_spectral_path_never_builds_the_compiled_rate(monkeypatch, rng):
    def boom(*args, **kwargs):
        raise AssertionError("make_evolution_rate must not be called on the spectral path")

    monkeypatch.setattr(GSHPDE, "make_evolution_rate", boom)
    eq = GSHPDE(PLANAR)
    eq.solve(_noise(_box(PLANAR, 2, 16), rng), t_range=10, solver="spectral_etd", tracker=None)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tolerance": -1.0}, "tolerance"),
        ({"tolerance": 0.0}, "tolerance"),
        ({"tolerance": 2.0}, "tolerance"),
        ({"scheme": "rk4"}, "scheme"),
        ({"dealias": "4x"}, "dealias"),
        ({"dt_min": 0.0}, "dt_min"),
        ({"guard_factor": 0.5}, "guard_factor"),
        ({"backend": "numba"}, "backend"),
    ],
)
def test_bad_solver_options(kwargs, match):
    """Bad options name themselves (an IMEX scheme on a Fourier basis: at the first step)."""
    with pytest.raises(ValueError, match=match):
        SpectralETDSolver(GSHPDE(PLANAR), **kwargs)


def test_bad_grid_and_dt(rng):
    eq = GSHPDE(PLANAR)
    state = _noise(_box(PLANAR, 2, 16), rng)
    with pytest.raises(ValueError, match="dt"):
        eq.solve(state, t_range=1, dt=-0.1, solver="spectral_etd", tracker=None)
    with pytest.raises(ValueError, match="dt"):
        eq.solve(state, t_range=1, dt=0.0, solver="spectral_etd", tracker=None)
    for grid in (
        pde.CartesianGrid([[0, 8]] * 2, [8, 8], periodic=[True, False]),
        pde.SphericalSymGrid((1, 5), 8),  # a shell: the radial basis needs a full ball
    ):
        with pytest.raises(ValueError, match="periodic|full ball"):
            eq.solve(pde.ScalarField(grid, 0.1), t_range=1, solver="spectral_etd", tracker=None)
    noisy = GSHPDE(PLANAR, noise=1e-6)
    with pytest.raises(ValueError, match="noise"):
        noisy.solve(state, t_range=1, solver="spectral_etd", tracker=None)
    # fixed steps with noise work (Euler-Maruyama for the noise)
    res = noisy.solve(state, t_range=5, dt=1.0, solver="spectral_etd", tracker=None)
    assert np.all(np.isfinite(res.data))


def test_sphere_basis_satisfies_the_interface(rng):
    """The spherical-harmonic basis meets the same contract as the Fourier basis."""
    grid = SphereSurfaceGrid(radius=10.0, lmax=16)
    basis = basis_for_grid(grid)
    assert isinstance(basis, SphereBasis)
    c = basis.forward(rng.standard_normal(grid.shape))
    u = basis.backward(c)
    np.testing.assert_allclose(basis.forward(u), c, atol=1e-13)  # projection is idempotent
    assert basis.max_abs_bound(c) >= np.max(np.abs(u))
    for dealias in ("3/2", "2"):
        fine = basis.dealiased(dealias)
        cf = basis.pad(c, fine)
        np.testing.assert_allclose(basis.truncate(cf, fine), c, atol=1e-15)
        # Parseval: the fine Gauss grid integrates u^2 (degree 2 lmax) exactly (the F1
        # simulation grid does not: exact only below degree nlat = lmax + 2)
        uf = fine.backward(cf)
        rms = np.sqrt(fine.integrate(uf * uf) / fine.volume)
        assert basis.norm(c) == pytest.approx(rms, rel=1e-12)
        assert fine.norm(cf) == pytest.approx(rms, rel=1e-12)


def test_fourier_forward_keeps_fields_real(rng):
    """The k_last = 0 plane of an rfft is stored twice (c_-k = conj c_k); forward() makes
    it exactly Hermitian, so no anti-Hermitian round-off can grow unseen."""
    b = FourierBasis((24, 30), (10.0, 12.0))
    c = b.forward(rng.normal(size=(24, 30)))
    plane = c[:, 0]
    np.testing.assert_array_equal(plane, np.conj(plane[(-np.arange(24)) % 24]))


def test_long_run_at_high_stress_stays_bounded():
    """Regression: at Sigma_e = 4.6 (R/h = 40, 8 points per wavelength) the anti-Hermitian
    round-off once grew at the rate of the unstable modes to 1e14 by t ~ 2700 and stalled
    the run. Now the saturated amplitude stays near its plateau (U ~ 5.7 h)."""
    p = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=1 / 40, sigma_e=4.6)
    grid, _, _ = make_grid(p, "planar", size=60)
    evo = evolve(
        GSHPDE(p),
        random_state(grid, 0.1, 0),
        (0, 5000),
        SolverOptions(scheme="etdrk4", dealias="none"),
    )
    assert evo.status == "finished"
    assert 4.0 < np.ptp(evo.state.data) < 8.0


# ----------------------------------------------------------------------- controller
def test_controller_constants_and_rules():
    """The step controller's rules, with its named constants: PI growth limited to
    factor_max (none right after a rejection), rejections by kind, the 2^(j/8) grid."""
    c = StepController(tolerance=1e-4, error_order=2)
    k = c.error_order + 1
    # a tiny error: growth capped at factor_max; after a rejection no growth at all
    assert c.after_accept(1.0, 1e-12, 1.0, False) == pytest.approx(c.factor_max)
    assert c.after_accept(1.0, 1e-12, 1.0, True) == pytest.approx(1.0)
    # the PI formula in between
    fac = c.safety * 0.5 ** (-c.pi_alpha / k) * 0.8 ** (c.pi_beta / k)
    assert c.after_accept(2.0, 0.5, 0.8, False) == pytest.approx(2.0 * fac)
    assert c.after_reject(1.0, kind="nonfinite") == c.reject_nonfinite
    assert c.after_reject(1.0, kind="energy") == c.reject_energy
    assert c.after_reject(1.0, 4.0) == pytest.approx(max(c.factor_min, c.safety * 4.0 ** (-1 / k)))
    q = c.quantize(0.3)
    assert q <= 0.3 and math.log2(q) * c.steps_per_octave == pytest.approx(
        round(math.log2(q) * c.steps_per_octave)
    )
    assert c.energy_rose(1.0 + 1e-6, 1.0) and not c.energy_rose(1.0 + 1e-13, 1.0)
    assert c.energy_rose(math.nan, 1.0)
    with pytest.raises(ValueError, match="tolerance"):
        StepController(tolerance=1.5)
    with pytest.raises(ValueError, match="dt_max"):
        StepController(dt_min=1.0, dt_max=0.5)


def test_stop_check_interrupts_at_the_current_state(rng):
    """A stop request ends the run at the next step with the state of that step (not the
    initial one), and the controller state lets a second solver continue the same steps:
    interrupted + resumed equals one straight run to round-off."""
    eq = GSHPDE(CURVED)
    grid = _box(CURVED, 2, 24)
    start = _noise(grid, rng, amp=0.2)

    straight = SpectralETDSolver(eq)
    ref = pde.Controller(straight, t_range=200, tracker=None).run(start.copy())

    first = SpectralETDSolver(eq)
    first.stop_check = lambda t: "asked to stop" if t >= 80 else None
    with pytest.raises(SimulationInterrupted) as excinfo:
        pde.Controller(first, t_range=200, tracker=None).run(start.copy())
    err = excinfo.value
    assert 80 <= err.t < 200 and err.reason == "asked to stop"
    assert not np.allclose(err.state.data, start.data)  # the state reached, not the start
    second = SpectralETDSolver(eq)
    second.restore(first.controller_state)
    res = pde.Controller(second, t_range=(err.t, 200), tracker=None).run(err.state)
    # the same step sequence from the same state: differences are round-off of the
    # forward/backward transform pair at the restart, amplified over ~100 steps
    np.testing.assert_allclose(res.data, ref.data, rtol=0, atol=1e-9 * np.max(np.abs(ref.data)))


@pytest.mark.parametrize("t_range", [-10.0, float("nan"), (10.0, 5.0), (0.0, float("inf")), "x"])
def test_time_ranges_that_run_nothing_are_refused(t_range, rng):
    """Regression: a reversed or NaN t_range ran no step and returned the initial state
    (``evolve``: status 'finished') as if the run had been made."""
    eq = GSHPDE(PLANAR)
    state = pde.ScalarField.random_normal(_box(PLANAR, 2, 16), 0.1, rng=rng)
    with pytest.raises(ValueError, match="t_range|t_end"):
        eq.solve(state, t_range=t_range, solver="spectral_etd", tracker=None)
    with pytest.raises(ValueError, match="t_range|t_end"):
        evolve(eq, state, t_range)


def test_a_numpy_scalar_time_range_is_a_number(rng):
    """py-pde reads t_range with float() first: a 0-d array or numpy scalar is T."""
    eq = GSHPDE(PLANAR)
    state = pde.ScalarField.random_normal(_box(PLANAR, 2, 16), 0.1, rng=rng)
    for t_range in (np.array(2.0), np.float64(2.0)):
        res = eq.solve(state, t_range, 1.0, None, solver="spectral_etd")
        assert np.all(np.isfinite(res.data))


def test_random_state_refuses_nan_and_negative_noise():
    """Regression: std = NaN returned a NaN field, std < 0 was accepted."""
    grid = _box(PLANAR, 2, 8)
    for std, seed, word in ((float("nan"), 0, "std"), (-1.0, 0, "std"), (0.1, -1, "seed")):
        with pytest.raises(ValueError, match=word):
            random_state(grid, std, seed)
    assert np.all(random_state(grid, 0.0, 0).data == 0)
