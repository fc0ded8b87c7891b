"""Full GSH on surfaces of revolution: geometry, Laplace-Beltrami, sphere cross-check,
energy decay, linear growth and the torus stepper."""

from __future__ import annotations

import math
import re

import numpy as np
import pde
import pytest

from gsh_pypde import GSHParameters
from gsh_pypde.grids import (
    RevolutionBasis,
    Sphere,
    Spheroid,
    SurfaceOfRevolutionGrid,
    Torus,
    grid_for_wavelength,
    laplace_beltrami_christoffel,
)
from gsh_pypde.morphology import regional_morphology
from gsh_pypde.pde import GSHPDE
from gsh_pypde.solvers import SimulationDivergedError
from gsh_pypde.workflows.run import RunConfig, run_scene

R1, R2 = 80.0, 16.0
FIG_S2 = {"gamma0": -0.079, "c": 0.075, "nu": 0.5}


def _eq(a, *, b=0.0, **kwargs):
    """The GSH with Fig. S2's raw coefficients (no radius: the geometry supplies the
    curvature terms) and a given a."""
    return GSHPDE(GSHParameters.from_coefficients(**FIG_S2, a=a, b=b), **kwargs)


def _rate(eq, grid, u):
    return eq.evolution_rate(pde.ScalarField(grid, u)).data


def _grid_coords(grid):
    return np.meshgrid(*grid.axes_coords, indexing="ij")


def _torus_laplacian_sympy(expr_f):
    """Analytic Laplace-Beltrami on the torus: 1/J d_i (J a^ij d_j f), J = rho R2."""
    sp = pytest.importorskip("sympy")
    t1, t2 = sp.symbols("t1 t2")
    f = expr_f(sp, t1, t2)
    rho = R1 + R2 * sp.cos(t2)
    jac = rho * R2
    lap = sp.diff(jac / rho**2 * sp.diff(f, t1), t1) + sp.diff(jac / R2**2 * sp.diff(f, t2), t2)
    return sp.lambdify((t1, t2), f, "numpy"), sp.lambdify((t1, t2), lap / jac, "numpy")


# -- geometry -------------------------------------------------------------------------------


def test_torus_fundamental_forms_match_si_eq_83_85():
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 9, 16)
    _, t2 = _grid_coords(grid)
    geo = grid.geometry
    rho = R1 + R2 * np.cos(t2)
    np.testing.assert_allclose(geo.metric[0, 0], rho**2, rtol=1e-14)
    np.testing.assert_allclose(geo.metric[1, 1], R2**2, rtol=1e-14)
    np.testing.assert_allclose(geo.curvature[0, 0], -np.cos(t2) * rho, atol=1e-12)
    np.testing.assert_allclose(geo.curvature[1, 1], -R2, rtol=1e-14)
    H = -0.5 * (np.cos(t2) / rho + 1 / R2)
    K = np.cos(t2) / (R1 * R2 + R2**2 * np.cos(t2))
    np.testing.assert_allclose(geo.mean_curvature, H, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(geo.gaussian_curvature, K, rtol=1e-13, atol=1e-17)
    # SI Eq. 26c: R = 4 H^2 - 2 K
    np.testing.assert_allclose(geo.curvature_squared, 4 * H**2 - 2 * K, rtol=1e-12)
    # the normal is outward: it points away from the tube centre circle
    pts = grid.surface.embedding(*_grid_coords(grid))
    centre = np.stack((R1 * np.cos(_grid_coords(grid)[0]), R1 * np.sin(_grid_coords(grid)[0])), -1)
    radial = pts.copy()
    radial[..., :2] -= centre
    normal = grid.surface.normal(*_grid_coords(grid))
    np.testing.assert_allclose(np.sum(normal * radial, axis=-1), R2, rtol=1e-12)


def test_torus_area_and_gauss_bonnet():
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 8, 24)
    area = 4 * math.pi**2 * R1 * R2
    # periodic trapezoidal rule: spectrally exact for the trigonometric integrand
    assert grid.integrate_data(np.ones(grid.shape)) == pytest.approx(area, rel=1e-13)
    assert grid.volume == pytest.approx(area, rel=1e-13)
    # Gauss-Bonnet: Euler characteristic 0, integral of K / (mean |K|) at round-off
    K = grid.geometry.gaussian_curvature
    assert abs(grid.integrate_data(K)) < 1e-12 * grid.integrate_data(np.abs(K))


def test_sphere_and_spheroid_as_doubled_revolution():
    # the area element |sin t2| of the doubled profile has a kink at the poles: the
    # midpoint rule converges as n2^-2 only (measured 1.6e-3 at n2 = 32, 4.0e-4 at 64)
    errs = []
    for n2 in (32, 64):
        grid = SurfaceOfRevolutionGrid(Sphere(10.0), 16, n2)
        errs.append(abs(grid.volume / (400 * math.pi) - 1))
        # Gauss-Bonnet on the sphere: chi = 2
        K = grid.geometry.gaussian_curvature
        assert grid.integrate_data(K) == pytest.approx(4 * math.pi, rel=3e-3)
    assert errs[1] < 2e-3 and errs[0] / errs[1] > 3.5
    np.testing.assert_allclose(grid.geometry.mean_curvature, -0.1, rtol=1e-13)
    spheroid = Spheroid(10.0, 6.0)
    g2 = SurfaceOfRevolutionGrid(spheroid, 8, 64)
    assert g2.volume == pytest.approx(spheroid.area, rel=1e-3)
    assert g2.integrate_data(g2.geometry.gaussian_curvature) == pytest.approx(4 * math.pi, rel=1e-3)


# -- Laplace-Beltrami -------------------------------------------------------------------------


def test_laplace_beltrami_manufactured_brief_function():
    """f = cos(2 t1) sin(t2) + cos(t2)^2 is a trigonometric polynomial whose fluxes
    are resolved exactly: the error is round-off for every n2 >= 8."""
    f, lap = _torus_laplacian_sympy(lambda sp, a, b: sp.cos(2 * a) * sp.sin(b) + sp.cos(b) ** 2)
    for n2 in (8, 16, 32):
        grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 9, n2)
        t1, t2 = _grid_coords(grid)
        err = np.max(np.abs(grid.laplace_beltrami(f(t1, t2)) - lap(t1, t2)))
        assert err < 1e-14 * n2  # round-off of spectral differentiation grows ~ n2


def test_laplace_beltrami_spectral_convergence_in_n2():
    """A non-polynomial field, f = cos(2 t1) exp(sin t2): the error must fall
    exponentially in n2 (at least a factor 1e3 per +8 points) down to < 1e-12."""
    f, lap = _torus_laplacian_sympy(lambda sp, a, b: sp.cos(2 * a) * sp.exp(sp.sin(b)))
    errs = []
    ns = (9, 17, 25, 33)
    for n2 in ns:
        grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 9, n2)
        t1, t2 = _grid_coords(grid)
        ex = lap(t1, t2)
        errs.append(np.max(np.abs(grid.laplace_beltrami(f(t1, t2)) - ex)) / np.max(np.abs(ex)))
    rates = -np.diff(np.log10(errs))
    assert np.all(rates[:2] > 3), errs
    assert errs[-1] < 1e-12, errs


def test_laplace_two_forms_and_pypde_operator_agree(rng):
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 15, 21)
    # band-limited random field (highest modes zero: no aliasing in the products)
    coef = np.zeros((15, 21), dtype=complex)
    coef[:4, :5] = rng.normal(size=(4, 5)) + 1j * rng.normal(size=(4, 5))
    u = np.fft.ifft2(coef).real * 100
    lap = grid.laplace_beltrami(u)
    lap_chr = laplace_beltrami_christoffel(u, grid.geometry, grid.derivative)
    np.testing.assert_allclose(lap_chr, lap, atol=1e-13 * np.max(np.abs(lap)))
    field = pde.ScalarField(grid, u)
    np.testing.assert_allclose(field.laplace(bc=None, backend="numpy").data, lap, rtol=1e-14)


def test_grid_state_roundtrip_and_storage(tmp_path):
    pytest.importorskip("h5py")
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 9, 11)
    assert SurfaceOfRevolutionGrid.from_state(grid.state) == grid
    field = pde.ScalarField(grid, np.arange(99.0).reshape(9, 11))
    path = tmp_path / "torus.hdf5"
    storage = pde.FileStorage(path)
    storage.start_writing(field)
    storage.append(field, 0.0)
    storage.end_writing()
    back = pde.FileStorage(path, write_mode="read_only")
    assert back.grid == grid
    np.testing.assert_array_equal(back[0].data, field.data)
    img = grid.get_image_data(field.data)
    assert img["data"].shape == (9, 11) and img["label_x"] == "theta1"


# -- the general equation ----------------------------------------------------------------------


def _sphere_polynomial(R, deg, rng):
    """A random polynomial in x/R, y/R, z/R of degree `deg`: band-limited on the sphere."""
    terms = [
        (i, j, k)
        for i in range(deg + 1)
        for j in range(deg + 1)
        for k in range(deg + 1)
        if i + j + k <= deg
    ]
    cf = rng.normal(size=len(terms)) * 0.8 / math.sqrt(len(terms))

    def poly(x, y, z):
        x, y, z = x / R, y / R, z / R
        return sum(c * x**i * y**j * z**k for c, (i, j, k) in zip(cf, terms, strict=True))

    return poly


def test_general_gsh_reduces_to_constant_curvature_gsh_on_sphere(rng):
    """SI Eq. 34 with the sphere's b_ab = -a_ab/R equals the package's GSHPDE (SI Eq. 43,
    Table 1 b, Gamma1, Gamma2) pointwise. The field is a degree-5 polynomial (degree-5
    spherical harmonics); the sphere grid (lmax 19) computes the rate of degree <= 15
    exactly and interpolates it spectrally; the revolution grid (64^2) resolves every
    product. Tolerance: round-off amplified by the 1/sin^2 metric factors (measured
    4e-13 for theta2 in [0.3, pi - 0.3])."""
    from gsh_pypde.grids.sphere import SphereSurfaceGrid

    R = 20.0
    poly = _sphere_polynomial(R, 5, rng)
    sg = SphereSurfaceGrid(R, 19)
    us = pde.ScalarField(sg, poly(*sg.cartesian_coordinates()))
    params = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, radius=R, nu=0.5)
    rate_sphere = GSHPDE(params).evolution_rate(us).data

    grid = SurfaceOfRevolutionGrid(Sphere(R), 64, 64)
    x, y, z = grid.cartesian_coordinates()
    u = poly(x, y, z)
    ref = sg.interpolate_spectral(rate_sphere, sg.point_from_cartesian(np.stack((x, y, z), -1)))
    band = (grid.axes_coords[1] > 0.3) & (grid.axes_coords[1] < np.pi - 0.3)
    scale = np.max(np.abs(ref))

    # the same model object, built without a radius: the geometry supplies the curvature
    general = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5)
    rate = _rate(GSHPDE(general, local_b=True), grid, u)
    assert np.max(np.abs(rate - ref)[:, band]) < 1e-11 * scale
    # the check is sensitive to the curvature-tensor terms: without them it fails
    plain = _rate(GSHPDE(general, local_b=True, curvature_terms=False), grid, u)
    assert np.max(np.abs(plain - ref)[:, band]) > 1e-2 * scale
    # SI Eq. 33c on a sphere is the constant b = 3 (1 + nu) / R^3 of Table 1
    const_b = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5, b=params.b)
    np.testing.assert_allclose(_rate(GSHPDE(const_b), grid, u), rate, atol=1e-17)
    # the sphere's constant-curvature parameters are refused on a grid of varying
    # curvature (their Gamma1, Gamma2 would be silently ignored there)
    with pytest.raises(ValueError, match="Gamma1"):
        GSHPDE(params).evolution_rate(pde.ScalarField(grid, u))


def test_rate_is_gradient_of_discrete_energy(rng):
    """The discrete rate is minus the gradient of the discrete energy divided by the
    cell area (checked by a directional finite difference; relative 1e-6 is the
    central-difference truncation at step 1e-4)."""
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 31, 15)
    eq = _eq(0.016, b=0.01)
    u = 0.3 * rng.normal(size=grid.shape)
    v = rng.normal(size=grid.shape)
    energy = lambda w: eq.energy(pde.ScalarField(grid, w))  # noqa: E731
    eps = 1e-4
    dfd = (energy(u + eps * v) - energy(u - eps * v)) / (2 * eps)
    rate = _rate(eq, grid, u)
    assert dfd == pytest.approx(-grid.integrate_data(rate * v), rel=1e-6)


# -- the stepper -----------------------------------------------------------------------------


def test_basis_diagonalises_the_discrete_laplacian(rng):
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 21, 15)
    basis = RevolutionBasis(grid)
    u = rng.normal(size=grid.shape)
    c = basis.forward(u)
    np.testing.assert_allclose(basis.backward(c), u, atol=1e-13)
    np.testing.assert_allclose(
        basis.backward(basis.eigenvalues * c), grid.laplace_beltrami(u), atol=1e-13
    )
    assert basis.norm(c) == pytest.approx(math.sqrt(grid.integrate_data(u**2) / grid.volume))
    assert np.all(basis.eigenvalues <= 1e-14)
    with pytest.raises(ValueError, match="odd n1 and n2"):
        RevolutionBasis(SurfaceOfRevolutionGrid(Torus(R1, R2), 20, 15))


def test_linear_growth_of_a_theta1_mode_matches_per_mode_eigenvalue():
    """A small mode e^{i m t1} phi_k(t2) (phi_k the most unstable eigenvector of the
    m = 12 operator) grows at Lambda_mk: checked against the rate of SurfaceGSH (which
    does not use the eigenbasis) and by a run of the stepper with large fixed steps
    (t = 400 in 4 steps: exact for the linear part; the nonlinear part at amplitude 1e-8
    contributes < 1e-7 relative)."""
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 63, 95)
    eq = _eq(0.007)
    basis = RevolutionBasis(grid)
    m = 12
    lam = basis.eigenvalues[m]
    growth = eq.linear_growth_rate(eigenvalue=lam)
    k = int(np.argmax(growth))
    # the most unstable mode of m = 12 is near the planar k_c
    assert abs(math.sqrt(-lam[k]) - eq.params.k_c) < 0.05
    coef = np.zeros_like(basis.forward(np.zeros(grid.shape)))
    coef[m, k] = 1.0
    u = basis.backward(coef)
    u *= 1e-8 / np.max(np.abs(u))
    rate = _rate(eq, grid, u)
    np.testing.assert_allclose(rate, growth[k] * u, atol=1e-6 * np.max(np.abs(growth[k] * u)))
    state = pde.ScalarField(grid, u)
    res = eq.solve(state, t_range=400, dt=100, solver="spectral_etd", tracker=None)
    ratio = res.data[np.abs(u) > 0.5e-8] / u[np.abs(u) > 0.5e-8]
    np.testing.assert_allclose(ratio, math.exp(400 * growth[k]), rtol=1e-6)


def test_energy_never_rises_along_a_run():
    """Adaptive run from noise into the nonlinear regime; the energy tracked every 100
    time units must not rise (slack: 1e-12 relative, round-off of the sum)."""
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 127, 31)
    eq = _eq(0.007)
    rng = np.random.default_rng(3)
    state = pde.ScalarField(grid, rng.uniform(-0.01, 0.01, grid.shape))
    energies = []
    tracker = pde.CallbackTracker(lambda f, t: energies.append(eq.energy(f)), interrupts=100)
    res = eq.solve(state, t_range=1500, solver="spectral_etd", tracker=[tracker])
    assert np.max(np.abs(res.data)) > 0.1  # saturated pattern, not the linear regime
    e = np.array(energies)
    assert np.all(np.diff(e) <= 1e-12 * np.abs(e[1:])), e
    assert e[-1] < e[0]


def test_fixed_steps_converge_in_dt_and_blow_up_guard(rng):
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 63, 15)
    eq = _eq(0.007)
    u0 = pde.ScalarField(grid, 0.3 * rng.normal(size=grid.shape))
    kw = {"solver": "spectral_etd", "scheme": "etdrk2", "tracker": None}
    ref = eq.solve(u0, t_range=40, dt=0.125, **kw)
    errs = []
    for dt in (2.0, 1.0, 0.5):
        res = eq.solve(u0, t_range=40, dt=dt, **kw)
        errs.append(np.max(np.abs(res.data - ref.data)))
    slopes = np.diff(np.log2(errs))
    assert np.all(slopes < -1.7), errs  # ETDRK2: second order
    big = pde.ScalarField(grid, 50 * rng.normal(size=grid.shape))
    with pytest.raises(SimulationDivergedError, match="diverged"):
        eq.solve(big, t_range=100, dt=20, **kw)


def test_convergence_in_resolution():
    """Same initial field, t = 100 of nonlinear growth from amplitude 0.3 on a small
    torus (R1 = 10, R2 = 5, so that n = 81 resolves the damped harmonics, k up to 3):
    the differences to n = 81 fall monotonically, by more than 100x from n = 21 to 51
    (measured 0.27, 0.071, 0.0049, 0.0018 at max|u| = 0.56)."""
    eq = _eq(0.007)

    def init(t1, t2):
        return 0.3 * np.cos(2 * t1 + t2) + 0.2 * np.cos(3 * t1) * np.sin(2 * t2)

    results = []
    for n in (21, 31, 41, 51, 81):
        grid = SurfaceOfRevolutionGrid(Torus(10.0, 5.0), n, n)
        state = pde.ScalarField(grid, init(*_grid_coords(grid)))
        res = eq.solve(
            state, t_range=100, dt=1.0, solver="spectral_etd", scheme="etdrk2", tracker=None
        )
        results.append((grid, res))
    gref, ref = results[-1]
    probe = np.stack(np.meshgrid(np.linspace(0, 6, 7), np.linspace(0.1, 6.1, 7)), -1)
    probe = probe.reshape(-1, 2)
    vref = gref.interpolate_spectral(ref.data, probe)
    errs = [np.max(np.abs(g.interpolate_spectral(r.data, probe) - vref)) for g, r in results[:-1]]
    assert np.all(np.diff(errs) < 0), errs
    assert errs[0] / errs[-1] > 100, errs
    assert errs[-1] < 5e-3 * np.max(np.abs(vref)), errs


def test_grid_for_wavelength_and_regional_morphology():
    grid = grid_for_wavelength(Torus(R1, R2), 9.1, points_per_wavelength=8)
    assert grid.n1 % 2 == 1 and grid.n2 % 2 == 1
    assert grid.n1 >= 8 * 2 * math.pi * (R1 + R2) / 9.1
    # synthetic: hexagonal dimples (inward) everywhere -> both regions "hexagons"
    t1, t2 = _grid_coords(grid)
    x = t1 * R1
    y = t2 * R2
    k = 2 * math.pi / 9.1
    hexa = -sum(
        np.cos(k * (np.cos(a) * x + np.sin(a) * y)) for a in (0, 2 * math.pi / 3, 4 * math.pi / 3)
    )
    mo = regional_morphology(hexa, grid, 9.1)
    assert mo.regions["inner"]["label"] == mo.regions["outer"]["label"] == "hexagonal"
    assert mo.label == "hexagonal"
    stripes = np.cos(k * y)
    mo = regional_morphology(stripes, grid, 9.1)
    assert mo.regions["inner"]["label"] == mo.regions["outer"]["label"] == "labyrinth"
    # stripes along the tube (valleys that cross both regions) are labyrinths in both
    around = regional_morphology(np.cos(56 * t1), grid, 9.1)
    assert around.regions["inner"]["label"] == around.regions["outer"]["label"] == "labyrinth"
    # the second measure: stripes are locally ordered (coherence 1), hexagons are not (an
    # ideal lattice has an isotropic structure tensor). A lattice commensurate with the
    # angles (wave numbers (56, 0), (-28, +-10): wavelength 9.0 and 8.8 h) is stretched
    # by the metric r / R1 in [0.8, 1.2], which leaves a coherence of 0.10 / 0.14
    # (measured); 0.3 bounds it well below the stripes
    lattice = -(np.cos(56 * t1) + np.cos(-28 * t1 + 10 * t2) + np.cos(-28 * t1 - 10 * t2))
    mo_hex = regional_morphology(lattice, grid, 9.1)
    assert mo_hex.label == "hexagonal"
    for region in ("inner", "outer"):
        assert mo.regions[region]["stripe_coherence"] > 0.99
        assert around.regions[region]["stripe_coherence"] > 0.99
        assert mo_hex.regions[region]["stripe_coherence"] < 0.3


def _rate_si_eq34_as_printed(model, u, grid):
    """SI Eq. 34 transcribed term by term (non-conservative products, b = 0)."""
    geo, d = grid.geometry, grid.derivative
    jac, ai = geo.jacobian, geo.inverse_metric
    bup, cup = geo.raise_both(geo.curvature), geo.raise_both(geo.third_form)
    H, R = geo.mean_curvature, geo.curvature_squared
    nu, h = model.nu, 1.0
    p = (d(u, 0), d(u, 1))

    def up(t, q):  # t^{ab} q_b
        return [t[al, 0] * q[0] + t[al, 1] * q[1] for al in range(2)]

    def div(v):
        return (d(jac * v[0], 0) + d(jac * v[1], 1)) / jac

    grad = up(ai, p)
    g2 = p[0] * grad[0] + p[1] * grad[1]
    lap = div(grad)
    bp = up(bup, p)
    cp = up(cup, p)
    rate = model.gamma0 * lap - model.gamma2 * div(up(ai, (d(lap, 0), d(lap, 1))))
    rate += -model.a * u - model.c * u**3
    cubic = (nu - 1) * (p[0] * bp[0] + p[1] * bp[1] + 2 * u * div(bp)) + 2 * nu * (
        H * g2 - 2 * div([H * u * grad[0], H * u * grad[1]])
    )
    quartic = (
        (1 - nu) * u * div([u * cp[0], u * cp[1]])
        - nu * R * u * g2
        + nu * div([R * u**2 * grad[0], R * u**2 * grad[1]])
    )
    rate += 0.5 * h * (cubic + quartic)
    return rate


def test_rate_matches_si_eq34_as_printed_on_the_torus(rng):
    """The gradient-flow form of the rate equals SI Eq. 34 as printed (the anisotropic
    b^ab of the torus, which the sphere check cannot see). Low modes on a fine grid: the
    discrete product rule then holds to spectral accuracy (measured 3e-16 relative;
    tolerance 1e-12). The curvature-tensor terms are 3e-3 of the rate here."""
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 63, 63)
    t1, t2 = _grid_coords(grid)
    u = sum(
        0.3 * rng.normal() * np.cos(m * t1 + n * t2 + rng.uniform(0, 6))
        for m in range(4)
        for n in range(4)
    )
    eq = _eq(0.016)
    rate = _rate(eq, grid, u)
    ref = _rate_si_eq34_as_printed(eq.params, u, grid)
    assert np.max(np.abs(rate - ref)) < 1e-12 * np.max(np.abs(ref))
    # the curvature-tensor terms are a visible part of the rate (not a vacuous check)
    diff = np.max(np.abs(_rate(_eq(0.016, curvature_terms=False), grid, u) - ref))
    assert diff > 1e-3 * np.max(np.abs(ref))


@pytest.mark.slow
def test_fig_s2_end_members_regional_labels():
    """Fig. S2 (a) and (c) at the draft preset (6 points per wavelength, 399 x 69),
    t = 6000 from noise: hexagons in both regions at a = 0.017, labyrinths in both at
    a = 0.007 (dimple area fractions measured 1.00/1.00 and 0.03/0.03)."""
    out = {}
    for a in (0.017, 0.007):
        config = RunConfig(
            geometry="torus",
            scene={**FIG_S2, "a": a},
            t_end=6000,
            accuracy="draft",
            steady_rtol=0.0,
        )
        out[a] = run_scene(config).summary["morphology"]
    hexa, laby = out[0.017], out[0.007]
    assert hexa["regions"]["inner"]["label"] == hexa["regions"]["outer"]["label"] == "hexagonal"
    assert laby["regions"]["inner"]["label"] == laby["regions"]["outer"]["label"] == "labyrinth"
    # hexagons buckle inward: |min u| clearly above max u (SI Eq. 71)
    assert -hexa["u_min"] > 1.5 * hexa["u_max"]


@pytest.mark.slow
def test_tutorial_06_torus(tmp_path):
    """Tutorial 6 in FAST mode: the split stress only (a = 0.0145 on the torus R1 = 40,
    R2 = 16, draft grid, t = 6000; one run of 6-9 s on an idle core). The saddle half
    goes first: measured dimple area fraction inner / outer 0.42 / 0.99 (seed 0; 0.34 /
    0.97 and 0.46 / 0.97 for seeds 1 and 2), stripe order 0.58 / 0.17.

    Needs ``06_torus.py`` in ``test_tutorials.test_tutorials_are_all_tested``."""
    from test_tutorials import run_tutorial

    res = run_tutorial("06_torus.py", tmp_path)
    # not hexagonal in the saddle (below 0.9), hexagonal outside: the split of Fig. S2b
    inner_label, outer_label = res["labels"].split("/")
    assert inner_label in ("hybrid", "labyrinth") and outer_label == "hexagonal", res
    assert res["saddle_first"] == "True"
    shares = re.search(r"dimple area ([\d.]+) / ([\d.]+)", res["split"])
    inner, outer = float(shares[1]), float(shares[2])
    # the measured shares sit 0.5 apart; 0.3 leaves room for another platform's noise
    assert outer - inner > 0.3, res["split"]
    assert (tmp_path / "figures" / "06_torus.png").is_file()


def test_etd_stepper_agrees_with_pypde_euler(rng):
    """py-pde's own Euler solver on GSHPDE's numpy rate (the grid's calculus, no basis)
    against the spectral ETD stepper (the per-mode eigenbasis) over t = 0.5 from
    amplitude 0.1 (Euler at dt = 1e-3: O(dt) error, measured 8e-8 absolute against a
    change of 4e-3)."""
    grid = SurfaceOfRevolutionGrid(Torus(R1, R2), 31, 15)
    eq = _eq(0.016)
    state = pde.ScalarField(grid, 0.1 * rng.normal(size=grid.shape))
    euler = eq.solve(state, t_range=0.5, dt=1e-3, solver="euler", backend="numpy", tracker=None)
    etd = eq.solve(state, t_range=0.5, dt=0.05, solver="spectral_etd", tracker=None)
    change = np.max(np.abs(etd.data - state.data))
    assert np.max(np.abs(euler.data - etd.data)) < 1e-4 * change


def test_cli_run_torus(tmp_path, capsys):
    """`gsh-pypde run --geometry torus` writes the usual files; bad input exits 2."""
    import json

    from gsh_pypde.cli import main

    status = main(
        ["run", "--geometry", "torus", "--t-end", "50", "--out", str(tmp_path), "--quiet"]
    )
    assert status == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["model"]["geometry"] == "torus"
    assert set(s["morphology"]["regions"]) == {"inner", "outer"}
    for name in ("field.h5", "timeseries.csv", "field.png"):
        assert (tmp_path / name).is_file()
    assert main(["run", "--geometry", "torus", "--R1", "10", "--R2", "20", "--quiet"]) == 2
    assert main(["run", "--geometry", "torus", "--kappa", "0.1", "--quiet"]) == 2
    assert main(["run", "--R1", "80", "--quiet", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "R2" in err and "--kappa" in err and "--R1" in err


def test_grid_for_wavelength_refuses_bad_input_and_keeps_n2_odd():
    """Regression: a non-positive or NaN wavelength gave a raw ZeroDivisionError or a
    grid the stepper refused; a long wavelength gave even n2 (5 x 4), which the torus
    basis rejects; a tiny one built a 4.8e6 x 8e5 grid without a word."""
    torus = Torus(80.0, 16.0)
    for bad in (-9.0, 0.0, float("nan")):
        with pytest.raises(ValueError, match="wavelength"):
            grid_for_wavelength(torus, bad)
    with pytest.raises(ValueError, match="points_per_wavelength"):
        grid_for_wavelength(torus, 9.0, points_per_wavelength=0)
    with pytest.raises(ValueError, match="grid .*allowed: at most"):
        grid_for_wavelength(torus, 1e-3)
    n1, n2 = grid_for_wavelength(torus, 500.0).shape
    assert n1 % 2 == 1 and n2 % 2 == 1
    with pytest.raises(ValueError, match="R = -40"):
        Sphere(-40.0)
