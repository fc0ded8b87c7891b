"""The fast paths: fused nonlinearity, product grids, reuse of evaluations, threads.

Each fast path is checked against the plain expression it replaces (module-level
functions of :mod:`gsh_pypde.pde` on explicitly padded transforms) or against the same
computation without the shortcut.
"""

from __future__ import annotations

import numpy as np
import pde
import pytest

from gsh_pypde.grids import SphereSurfaceGrid, basis_for_grid
from gsh_pypde.grids.sht import available_backends, make_dealiasing_sht, make_sht
from gsh_pypde.parameters import GSHParameters
from gsh_pypde.pde import GSHPDE, energy_density, nonlinear_rate
from gsh_pypde.solvers import SpectralETDSolver
from gsh_pypde.solvers.etd import SCHEMES, phi_functions
from gsh_pypde.workflows.run import RunConfig

CURVED = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0)
SPHERE = GSHParameters.from_dimensionless(eta=0.328, kappa=1 / 20.0, sigma_e=1.0)


def _field(grid, rng, amp=1.2):
    u = pde.ScalarField.random_normal(grid, std=1.0, rng=rng).smooth(1.5)
    u.data *= amp / np.max(np.abs(u.data))
    return u


def _grid(kind):
    if kind == "planar":
        return pde.CartesianGrid([[0, 20], [0, 18]], [20, 18], periodic=True), CURVED
    return SphereSurfaceGrid(20.0, 40), SPHERE


def _plain(eq, basis, dealias, c):
    """N(c) and F_h(c) written out with padded transforms (the pre-fusion expressions)."""
    fine = basis.dealiased(dealias)
    cf = basis.pad(c, fine)
    u = fine.backward(cf)
    lap_u = fine.backward(fine.eigenvalues * cf)
    lap_u2 = fine.backward(fine.eigenvalues * fine.forward(u * u))
    k = eq.coefficients
    n = basis.project(nonlinear_rate(u, lap_u, lap_u2, k), fine)
    return n, fine.integrate(energy_density(u, lap_u, lap_u2, k))


@pytest.mark.parametrize("kind", ["planar", "sphere"])
@pytest.mark.parametrize("dealias", ["none", "3/2", "2"])
def test_fused_terms_equal_the_plain_expressions(kind, dealias, rng):
    """Tolerance: the same sums in another order (fused loop, other transforms of the
    same band-limited fields): round-off, 1e-12 of the largest value."""
    grid, params = _grid(kind)
    eq, basis = GSHPDE(params), basis_for_grid(grid)
    c = basis.forward(_field(grid, rng).data)
    terms = eq.make_nonlinear(basis, dealias)
    n_ref, e_ref = _plain(eq, basis, dealias, c)
    n, e = terms.with_energy(c)
    scale = np.max(np.abs(n_ref))
    np.testing.assert_allclose(terms(c), n_ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(n, n_ref, rtol=0, atol=1e-12 * scale)
    assert e == pytest.approx(e_ref, rel=1e-12)
    assert eq.make_energy(basis, dealias)(c) == pytest.approx(e_ref, rel=1e-12)


def test_sphere_uses_the_gradient_form_only_where_it_is_exact():
    """The gradient form needs cubic products projected exactly: the 2x grid only."""
    eq, basis = GSHPDE(SPHERE), basis_for_grid(SphereSurfaceGrid(20.0, 40))
    forms = {d: eq.make_nonlinear(basis, d).gradient_form for d in ("none", "3/2", "2")}
    assert forms == {"none": False, "3/2": False, "2": True}


def test_planar_scene_without_curvature_terms_needs_no_laplacians(rng):
    """b = Gamma1 = Gamma2 = 0: N = -c u^3 from u alone (checked against the plain
    expression; tolerance as above)."""
    params = GSHParameters(gamma0=-0.08, a=0.0151, c=0.0095)
    grid = pde.CartesianGrid([[0, 20], [0, 18]], [20, 18], periodic=True)
    eq, basis = GSHPDE(params), basis_for_grid(grid)
    terms = eq.make_nonlinear(basis, "2")
    assert not terms.need_u2
    c = basis.forward(_field(grid, rng).data)
    n_ref, e_ref = _plain(eq, basis, "2", c)
    np.testing.assert_allclose(terms(c), n_ref, rtol=0, atol=1e-12 * np.max(np.abs(n_ref)))
    assert terms.energy(c) == pytest.approx(e_ref, rel=1e-12)


def test_fourier_product_grid_pads_and_projects_like_the_basis(rng):
    """Slice copies = the basis' fancy-index pad/truncate (exactly: the same numbers
    are moved), also for odd sizes and 1D."""
    for shape, lengths in (((20, 18), (20.0, 18.0)), ((15, 9), (7.0, 5.0)), ((21,), (9.0,))):
        grid = pde.CartesianGrid([[0, x] for x in lengths], list(shape), periodic=True)
        basis = basis_for_grid(grid)
        fine = basis.dealiased("2")
        pg = basis.product_grid(fine)
        c = basis.forward(rng.standard_normal(shape))
        ref = fine.backward(basis.pad(c, fine)).reshape(pg.shape2d)
        np.testing.assert_array_equal(pg.values(c, pg.empty()), ref)
        v = rng.standard_normal(fine.shape)
        np.testing.assert_allclose(pg.project(v), basis.project(v, fine), rtol=0, atol=1e-15)


def test_etd_coefficients_on_distinct_rates_equal_the_direct_ones():
    """Coefficients computed once per distinct rate and expanded = computed per mode
    (identical arithmetic on identical numbers: exact)."""
    eq = GSHPDE(SPHERE)
    lin = eq.linear_rates(basis_for_grid(SphereSurfaceGrid(20.0, 40)))
    scheme = SCHEMES["etdrk4"](lin, lambda c: 0 * c)
    co = scheme.coefficients(3.7)
    e, p1, p2, p3 = phi_functions(lin * 3.7, 3)
    np.testing.assert_array_equal(co["E"], e)
    np.testing.assert_array_equal(co["f2"], 3.7 * (p2 - 2.0 * p3))


@pytest.mark.parametrize("name", ["etdrk2", "etdrk4"])
def test_schemes_accept_the_first_stage(name, rng):
    """step(c, h, n0=N(c)) is the same step as step(c, h) (same operations: exact)."""
    grid, params = _grid("planar")
    eq, basis = GSHPDE(params), basis_for_grid(grid)
    nl = eq.make_nonlinear(basis, "3/2")
    scheme = SCHEMES[name](eq.linear_rates(basis), nl)
    c = basis.forward(_field(grid, rng, 0.5).data)
    a, ea = scheme.step(c, 2.0)
    b, eb = scheme.step(c, 2.0, n0=nl(c))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ea, eb)


def test_adaptive_loop_reuses_evaluations(rng):
    """ETDRK4 with the energy test: one fused N + energy evaluation at the start, then
    per attempted step 3 stages, plus the fused evaluation at the new state unless the
    error estimate rejected it (that evaluation is the next step's first stage); a
    second segment continues from the first without evaluating anything anew."""
    grid, params = _grid("planar")
    state = _field(grid, rng, 0.3)
    solver = SpectralETDSolver(GSHPDE(params), tolerance=1e-4)
    stepper = solver.make_stepper(state)
    info = solver.info

    def expected():
        attempts = info["steps"] + info["rejected_steps"]
        return 3 * attempts + info["steps"] + info["energy_rejections"]

    t = stepper(state, 0.0, 50.0)
    assert info["steps"] > 5
    assert info["rhs_evaluations"] == 1 + expected()
    stepper(state, t, t + 50.0)
    assert info["rhs_evaluations"] == 1 + expected()


def test_tracker_times_do_not_shorten_steps(rng):
    """With final_time, steps pass tracker times (fewer steps) and the run still ends
    exactly at final_time; the result agrees with the exact-landing run to the
    tolerance's accuracy (2e-3 relative: both runs are within ~1e-3 of the exact
    solution at tolerance 1e-5, measured 1e-4)."""
    grid, params = _grid("planar")
    state = _field(grid, rng, 0.3)
    results = {}
    for final in (None, 200.0):
        solver = SpectralETDSolver(GSHPDE(params), tolerance=1e-5)
        solver.final_time, solver.exact_times = final, final is None
        tracker = pde.trackers.DataTracker(lambda s: float(s.data.max()), interrupts=7.0)
        ctrl = pde.Controller(solver, t_range=200.0, tracker=tracker)
        out = ctrl.run(state.copy())
        results[final] = (out.data, solver.info["steps"], ctrl.info["t_final"])
    (a, n_exact, t_a), (b, n_over, t_b) = results[None], results[200.0]
    assert t_a == pytest.approx(200.0, abs=1e-9) and t_b == pytest.approx(200.0, abs=1e-9)
    assert n_over < n_exact
    assert np.linalg.norm(a - b) <= 2e-3 * np.linalg.norm(a)


def test_energy_memo_serves_only_the_noted_state(rng):
    """GSHPDE.energy of the state a solver handed over is its noted energy (equal to a
    fresh evaluation to round-off, 1e-12); another state is evaluated afresh."""
    grid, params = _grid("sphere")
    eq = GSHPDE(params)
    state = _field(grid, rng, 0.3)
    solver = SpectralETDSolver(eq, tolerance=1e-4)
    solver.make_stepper(state)(state, 0.0, 20.0)
    noted = eq.energy(state)
    fresh = GSHPDE(params).energy(state)
    assert noted == pytest.approx(fresh, rel=1e-12)
    other = state.copy()
    other.data *= 1.1
    assert eq.energy(other) == pytest.approx(GSHPDE(params).energy(other), rel=1e-14)
    assert eq.energy(other) != pytest.approx(noted, rel=1e-6)


@pytest.mark.skipif("shtns" not in available_backends(), reason="shtns not installed")
def test_sht_threads_give_the_same_transforms(rng):
    """SHTns rebuilt with 2 threads: the same transforms (round-off 1e-13)."""
    sht = make_dealiasing_sht(63, 3)
    alm = sht.analysis(rng.standard_normal(sht.shape))
    f1 = sht.synthesis(alm)
    sht.set_threads(2)
    assert sht.nthreads == 2
    np.testing.assert_allclose(sht.synthesis(alm), f1, rtol=0, atol=1e-13 * np.max(np.abs(f1)))
    with pytest.raises(ValueError, match="nthreads"):
        sht.set_threads(0)


def test_dealiasing_grids_have_even_rings():
    """One ring more where the rule gives an odd count (still exact: more rings)."""
    for L, order in ((24, 2), (24, 3), (63, 2), (127, 3)):
        sht = make_dealiasing_sht(L, order, backend="ducc0")
        assert sht.nlat % 2 == 0 and 2 * sht.nlat - 1 >= (order + 1) * L


@pytest.mark.parametrize("kind", ["planar", "sphere"])
def test_threads_give_the_same_run(kind, rng):
    """A run with 2 transform threads equals the 1-thread run (tolerance 1e-10: only
    the order of the FFT sums differs, amplified by the adaptive steps' feedback)."""
    grid, params = _grid(kind)
    state = _field(grid, rng, 0.3)
    out = []
    for n in (1, 2):
        solver = SpectralETDSolver(GSHPDE(params), tolerance=1e-4, threads=n)
        s = state.copy()
        solver.make_stepper(s)(s, 0.0, 30.0)
        out.append(s.data)
        assert solver.info["threads"] == n
    basis_for_grid(grid).set_threads(1)
    np.testing.assert_allclose(out[1], out[0], rtol=0, atol=1e-10)


def test_threads_are_validated():
    with pytest.raises(ValueError, match="threads"):
        SpectralETDSolver(GSHPDE(CURVED), threads=0)
    with pytest.raises(ValueError, match="threads"):
        RunConfig(threads=0)
    assert "threads" not in RunConfig(threads=2).identity()  # resumable with other threads


def test_make_sht_threads_argument_still_works():
    sht = make_sht(20, backend="ducc0", nthreads=2)
    assert sht.nthreads == 2


def test_sphere_amplitude_bound_is_a_bound_and_tighter(rng):
    """sqrt of the per-degree power (Unsoeld) bounds max|u|, sampled on a grid 4x finer
    than needed, and is below the sum of |a_lm| max|Y_lm| it replaces."""
    grid = SphereSurfaceGrid(20.0, 40)
    basis = basis_for_grid(grid)
    fine = make_sht(40, nlat=170, nphi=340, geometry="GL", backend="ducc0")
    for amp in (0.1, 3.0):
        c = basis.forward(amp * rng.standard_normal(grid.shape))
        bound = basis.max_abs_bound(c)
        assert bound >= np.max(np.abs(fine.synthesis(c)))
        ell = np.asarray(basis.sht.ell)
        old = np.sum(basis._mult * np.sqrt((2 * ell + 1) / (4 * np.pi)) * np.abs(c))
        assert bound < 0.5 * old


@pytest.mark.parametrize("name", ["etdrk2", "etdrk4"])
def test_fused_stage_combinations_equal_the_formulas(name, rng):
    """The compiled combinations = the Cox-Matthews formulas written with numpy, and the
    error estimate = new minus the embedded lower-order value (round-off: 1e-13 of the
    largest coefficient)."""
    grid, params = _grid("sphere")
    eq, basis = GSHPDE(params), basis_for_grid(grid)
    nl = eq.make_nonlinear(basis, "3/2")
    lin = eq.linear_rates(basis)
    c = basis.forward(_field(grid, rng, 0.5).data)
    h = 3.0
    new, err = SCHEMES[name](lin, nl).step(c, h)
    if name == "etdrk2":
        e, p1, p2 = phi_functions(lin * h, 2)
        nu = nl(c)
        a = e * c + h * p1 * nu
        ref, low = a + h * p2 * (nl(a) - nu), a
    else:
        e, p1, p2, p3 = phi_functions(lin * h, 3)
        e2, q1 = phi_functions(0.5 * lin * h, 1)
        q = 0.5 * h * q1
        nu = nl(c)
        a = e2 * c + q * nu
        na = nl(a)
        b = e2 * c + q * na
        nb = nl(b)
        nc = nl(e2 * a + q * (2 * nb - nu))
        ref = e * c + h * (p1 - 3 * p2 + 4 * p3) * nu + 2 * h * (p2 - 2 * p3) * (na + nb)
        ref += h * (4 * p3 - p2) * nc
        low = e * c + h * p1 * nu + h * p2 * (nc - nu)
    scale = np.max(np.abs(ref))
    np.testing.assert_allclose(new, ref, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(err, ref - low, rtol=0, atol=1e-13 * scale)


def test_cli_threads_flag(tmp_path, capsys):
    """--threads reaches the solver (the summary names the libraries and the thread
    count); 0 is bad input: exit 2 with one line naming it."""
    from gsh_pypde.cli import main

    argv = ["run", "--geometry", "planar", "--eta", "0.328", "--size", "30"]
    argv += ["--t-end", "5", "--no-steady", "--quiet", "--json"]
    assert main([*argv, "--threads", "2", "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "scipy.fft on the state grid" in out and "2 threads" in out
    assert main([*argv, "--threads", "0", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "threads" in err


def _bases_of_every_kind():
    from gsh_pypde.grids import SurfaceOfRevolutionGrid, Torus, icosphere

    grids = [
        pde.CartesianGrid([[0, 20], [0, 18]], [20, 18], periodic=True),
        SphereSurfaceGrid(20.0, 24),
        SurfaceOfRevolutionGrid(Torus(20.0, 8.0), 13, 25),
        icosphere(10.0, frequency=3),
    ]
    return [basis_for_grid(g) for g in grids]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1j * np.nan, 1j * np.inf])
@pytest.mark.parametrize("where", ["first", "middle", "last"])
def test_amplitude_bound_of_a_non_finite_state_fails_every_comparison(bad, where, rng):
    """The blow-up guard tests only ``bound <= limit`` in the common case, so every
    basis' bound must be NaN or inf for a state with one non-finite coefficient (real
    or imaginary part; the first slot is the mean, a real-only m = 0 / k = 0 mode); the
    guard then names it non-finite (and a finite runaway state by its max|u|)."""
    from gsh_pypde.solvers.control import BlowUpGuard

    for basis in _bases_of_every_kind():
        name = type(basis).__name__
        c = basis.forward(rng.standard_normal(basis.shape))
        guard = BlowUpGuard(basis, factor=10.0, scale=1.0)
        assert guard.check(c, 1e300) is None
        big = guard.check(100.0 * c, 1.0)
        assert big is not None and "max|u|" in big, name
        index = {"first": 0, "middle": c.size // 2, "last": c.size - 1}[where]
        if np.iscomplexobj(c):
            c.flat[index] += bad
        else:  # real coefficients (meshes): the real part of the bad value
            c.flat[index] = np.real(bad) if np.real(bad) != 0 else np.nan
        with np.errstate(all="ignore"):  # as in the stepper
            assert not basis.max_abs_bound(c) <= 1e300, name
            assert "non-finite" in guard.check(c, 1e300), name


def test_guard_rejects_finite_coefficients_whose_synthesis_overflows(rng):
    """Regression: a coefficient of 1e308 on the sphere synthesises to inf - inf = NaN
    on part of the grid; ``NaN > bound`` is False, so the guard accepted the state."""
    from gsh_pypde.solvers.control import BlowUpGuard

    basis = basis_for_grid(SphereSurfaceGrid(20.0, 24))
    c = np.zeros(basis.sht.nalm, dtype=complex)
    c[26] = 1e308
    c[27] = -1e308
    with np.errstate(all="ignore"):
        assert np.all(np.isfinite(c))
        assert not np.all(np.isfinite(basis.backward(c)))  # the premise of the test
        reason = BlowUpGuard(basis, factor=10.0, scale=1.0).check(c, 1e3)
    assert reason is not None and "max|u|" in reason


def test_sphere_kernels_refuse_coefficients_of_another_size(rng):
    """The compiled norm and bound index by position: a longer array wrote past the
    per-degree buffer (a crash), a shorter one gave a wrong value."""
    basis = basis_for_grid(SphereSurfaceGrid(20.0, 24))
    c = basis.forward(rng.standard_normal(basis.shape))
    for bad in (np.concatenate([c, c[:5]]), c[:-5], c[None]):
        for method in (basis.norm, basis.max_abs_bound):
            with pytest.raises(ValueError, match="coefficients must have shape"):
                method(bad)


def test_sphere_norm_and_bound_equal_their_formulas(rng):
    """The compiled one-pass norm and degree bound = Parseval and the Unsoeld bound
    written with numpy (round-off: 1e-13 relative, sums of 861 positive terms in
    another order: at most 861 eps ~ 2e-13 in the worst case, ~1e-15 in practice)."""
    basis = basis_for_grid(SphereSurfaceGrid(20.0, 40))
    c = basis.forward(rng.standard_normal(basis.shape))
    ell, mult = np.asarray(basis.sht.ell), np.where(np.asarray(basis.sht.m) == 0, 1.0, 2.0)
    a2 = np.abs(c) ** 2
    assert basis.norm(c) == pytest.approx(np.sqrt(np.sum(mult * a2) / (4 * np.pi)), rel=1e-13)
    power = np.bincount(ell, weights=mult * a2, minlength=41)
    ymax = np.sqrt((2 * np.arange(41) + 1) / (4 * np.pi))
    assert basis.max_abs_bound(c) == pytest.approx(np.dot(ymax, np.sqrt(power)), rel=1e-13)
