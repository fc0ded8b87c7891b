"""Tests of GSHPDE: rates against each other, gradient structure, exact eigenmodes."""

from __future__ import annotations

import numpy as np
import pde
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import special

from gsh_pypde.grids import SphereSurfaceGrid, SurfaceOfRevolutionGrid, Torus, basis_for_grid
from gsh_pypde.parameters import GSHParameters
from gsh_pypde.pde import GSHPDE, make_laplace

PLANAR = GSHParameters(gamma0=-0.08, a=0.0151, c=0.0095)
# curvature scene: every term (b, Gamma1, Gamma2) is non-zero
CURVED = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0)


def _grids():
    return {
        "cart_periodic": (pde.CartesianGrid([[0, 12], [0, 10]], [24, 20], periodic=True), None),
        "cart_neumann": (pde.CartesianGrid([[0, 12], [0, 10]], [24, 20], periodic=False), None),
        "cart_dirichlet": (
            pde.CartesianGrid([[0, 12]], [32], periodic=False),
            {"value": 0},
        ),
        "polar": (pde.PolarSymGrid(10, 40), None),
        "spherical": (pde.SphericalSymGrid(10, 40), None),
    }


def _state(grid, rng, amp=0.8):
    data = amp * rng.standard_normal(grid.shape)
    return pde.ScalarField(grid, data).smooth(0.7)


@pytest.mark.parametrize(
    "name",
    [
        "spherical",
        # each numba compilation costs a few seconds (17 s for the periodic patch's
        # operators): the other grids run with -m slow
        pytest.param("cart_periodic", marks=pytest.mark.slow),
        pytest.param("cart_neumann", marks=pytest.mark.slow),
        pytest.param("polar", marks=pytest.mark.slow),
    ],
)
def test_numpy_and_compiled_rates_agree(name, rng):
    grid, bc = _grids()[name]
    eq = GSHPDE(CURVED, bc=bc)
    state = _state(grid, rng)
    res_np = eq.evolution_rate(state).data
    res_nb = eq.make_pde_rhs(state, backend="numba")(state.data, 0.0)
    # identical stencils and expression; only the order of floating point operations
    # differs, so agreement is at the level of round-off of the largest term
    scale = np.max(np.abs(res_np))
    np.testing.assert_allclose(res_nb, res_np, rtol=0, atol=1e-12 * scale)


def test_planar_scene_skips_vanishing_terms():
    eq = GSHPDE(PLANAR)
    assert eq.terms == {"b": False, "Gamma1": False, "Gamma2": False, "u2": False}
    assert "∇²(u²)" not in eq.expression
    assert all(GSHPDE(CURVED).terms.values())


@pytest.mark.parametrize("name", list(_grids()))
def test_rate_is_discrete_gradient_of_energy(name, rng):
    """-dF_h/du = V * rate exactly (checked by a central difference in a direction)."""
    grid, bc = _grids()[name]
    eq = GSHPDE(CURVED, bc=bc)
    state = _state(grid, rng)
    direction = _state(grid, rng, amp=1.0)
    eps = 1e-4
    e_plus = eq.energy(state + eps * direction, method="fd")
    e_minus = eq.energy(state - eps * direction, method="fd")
    d_num = (e_plus - e_minus) / (2 * eps)
    d_rate = -float(grid.integrate(eq.evolution_rate(state).data * direction.data))
    # central difference: truncation O(eps^2 F''') ~ 1e-8 relative, round-off of F/eps
    # ~ 1e-12; an inconsistent discretisation (e.g. gradient_squared) is off by O(dx^2)
    assert d_num == pytest.approx(d_rate, rel=1e-6)


@pytest.mark.parametrize("name", ["cart_neumann", "polar"])
def test_energy_falls_along_a_finite_difference_run(name, rng):
    """Explicit Euler steps of the numpy rate: the FD energy never rises."""
    grid, bc = _grids()[name]
    eq = GSHPDE(CURVED, bc=bc)
    state = _state(grid, rng, amp=1.5)
    energies = [eq.energy(state, method="fd")]
    # dx = 0.5 (cartesian) / 0.25 (polar): explicit Euler is stable for
    # dt < dx^4/(8 gamma2 dim) ~ 2e-3; dt = 1e-3 is inside, 20 steps between records
    for _ in range(30):
        for _ in range(20):
            state += 1e-3 * eq.evolution_rate(state)
        energies.append(eq.energy(state, method="fd"))
    de = np.diff(energies)
    # explicit Euler decreases F_h for dt below the stability limit; slack only for
    # round-off of F_h (size ~1e-14 |F|)
    assert np.all(de <= 1e-12 * np.abs(energies[1:]))
    assert energies[-1] < energies[0]


def test_linear_growth_rate_signs_and_forms():
    eq = GSHPDE(PLANAR)
    k = np.linspace(0, 2, 41)
    sigma = eq.linear_growth_rate(k)
    expected = 0.08 * k**2 - (1 / 12) * k**4 - 0.0151
    np.testing.assert_allclose(sigma, expected, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(eq.linear_growth_rate(eigenvalue=-(k**2)), sigma, rtol=1e-14)
    # maximum at k_c with sigma(k_c) = a_c - a
    assert eq.linear_growth_rate(PLANAR.k_c) == pytest.approx(PLANAR.a_c - PLANAR.a, rel=1e-12)
    with pytest.raises(ValueError, match="exactly one"):
        eq.linear_growth_rate()


@settings(max_examples=30, deadline=None)
@given(
    g0=st.floats(-1.0, -1e-3),
    a=st.floats(-0.1, 0.1),
    k=st.floats(0.0, 5.0),
)
def test_growth_rate_maximal_at_kc(g0, a, k):
    p = GSHParameters(gamma0=g0, a=a, c=0.01)
    eq = GSHPDE(p)
    # sigma(k) <= sigma(k_c) up to round-off of the polynomial
    assert eq.linear_growth_rate(k) <= eq.linear_growth_rate(p.k_c) + 1e-12


def _radial_operator_matrix(grid, bc):
    # field.laplace, not grid.make_operator: the latter's cache ignores bc in py-pde 0.59
    n = grid.shape[0]
    cols = [pde.ScalarField(grid, np.eye(n)[i]).laplace(bc).data for i in range(n)]
    return np.column_stack(cols)


def test_make_laplace_respects_boundary_conditions():
    """Regression for py-pde 0.59's make_operator cache, which ignores bc: the package's
    operator is built from public routes (make_operator_no_bc and the ghost-cell setter)
    and must give the Neumann Laplacian after a Dirichlet one on an equal grid."""
    grid = pde.CartesianGrid([[0, 1]], [8])
    v = np.cos(grid.axes_coords[0])
    dirichlet = make_laplace(grid, {"value": 0})(v)
    neumann = make_laplace(pde.CartesianGrid([[0, 1]], [8]), {"derivative": 0})(v)
    expected = pde.ScalarField(grid, v).laplace({"derivative": 0}).data
    np.testing.assert_allclose(neumann, expected, rtol=1e-14)
    assert not np.allclose(dirichlet, neumann)


RADIAL_CASES = [
    # grid class, boundary condition, eigenfunction, wavenumber for radius R
    ("spherical", {"value": 0}, lambda k, r: np.sin(k * r) / (k * r), lambda R: 4 * np.pi / R),
    (
        "spherical",
        {"derivative": 0},
        lambda k, r: np.sin(k * r) / (k * r),
        # tan(kR) = kR: fourth positive root
        lambda R: 14.066193912831473 / R,
    ),
    (
        "polar",
        {"value": 0},
        lambda k, r: special.j0(k * r),
        lambda R: special.jn_zeros(0, 4)[-1] / R,
    ),
    (
        "polar",
        {"derivative": 0},
        lambda k, r: special.j0(k * r),
        lambda R: special.jn_zeros(1, 4)[-1] / R,
    ),
]


@pytest.mark.parametrize(("kind", "bc", "mode", "kfun"), RADIAL_CASES)
def test_radial_eigenmode_growth(kind, bc, mode, kfun):
    """Small radial eigenmodes grow at sigma(k) = -g0 k^2 - g2 k^4 - a.

    On SphericalSymGrid u(r) lives in a solid ball (3D radial Laplacian), on PolarSymGrid
    in a disk: sin(kr)/r and J0(kr) are exact Laplacian eigenfunctions there.
    """
    R, n = 18.0, 160
    grid = pde.SphericalSymGrid(R, n) if kind == "spherical" else pde.PolarSymGrid(R, n)
    eq = GSHPDE(PLANAR, bc=bc)
    k = kfun(R)
    r = grid.axes_coords[0]
    amp = 1e-7  # nonlinear terms ~ c amp^2 ~ 1e-16 relative: negligible
    phi = amp * mode(k, r)
    rate = eq.evolution_rate(pde.ScalarField(grid, phi)).data
    vol = grid.cell_volume_data[0]
    sigma_num = np.sum(vol * rate * phi) / np.sum(vol * phi * phi)
    sigma = eq.linear_growth_rate(k)
    # second-order stencil: eigenvalue error ~ k^4 dr^2 / 12 (|lambda| (k dr)^2 / 12);
    # sigma changes by |d sigma/d lambda| dlambda + g2 dlambda^2; factor 3 for the
    # boundary closure
    dr = R / n
    dlam = 3 * k**4 * dr**2 / 12
    tol = abs(PLANAR.gamma0 + 2 * PLANAR.gamma2 * k**2) * dlam + PLANAR.gamma2 * dlam**2
    assert abs(sigma_num - sigma) <= tol + 1e-15

    # exact discrete statement: an eigenvector of py-pde's Laplacian matrix grows at
    # sigma(lambda_h) to round-off
    mat = _radial_operator_matrix(grid, bc)
    lam, vec = np.linalg.eig(mat)
    i = np.argmin(np.abs(lam.real + k**2))
    v = amp * vec[:, i].real / np.max(np.abs(vec[:, i].real))
    rate_v = eq.evolution_rate(pde.ScalarField(grid, v)).data
    sig_h = eq.linear_growth_rate(eigenvalue=lam[i].real)
    # round-off: |lambda|^2 g2 ~ 1e-2 times eps, with the eigen-solver's accuracy 1e-12
    np.testing.assert_allclose(rate_v, sig_h * v, rtol=0, atol=1e-9 * amp)


def test_bad_input():
    with pytest.raises(ValueError, match="noise"):
        GSHPDE(PLANAR, noise=-1.0)
    with pytest.raises(ValueError, match="GSHParameters"):
        GSHPDE({"gamma0": -0.08})
    eq = GSHPDE(PLANAR)
    grid = pde.CartesianGrid([[0, 4]], [8], periodic=True)
    with pytest.raises(ValueError, match="method"):
        eq.energy(pde.ScalarField(grid, 0.1), method="bogus")
    with pytest.raises(ValueError, match="ScalarField"):
        eq.evolution_rate(pde.VectorField(grid))


# -- where the discrete energy is an exact Lyapunov function -----------------------------
def _lyapunov_defect(eq, grid, dealias, rng):
    """Relative difference between dF/dt (central difference along the rate) and
    -integral(rate^2) for the spectral discretisation with ``dealias``."""
    basis = basis_for_grid(grid)
    d = basis.best_dealias() if dealias == "auto" else dealias
    lam = eq.linear_rates(basis)
    nonlinear = eq.make_nonlinear(basis, d)
    energy = eq.make_energy(basis, d)
    u = pde.ScalarField.random_normal(grid, std=1.0, rng=rng).smooth(2.0)
    u.data *= 1.5 / np.max(np.abs(u.data))  # amplitudes ~ h: the nonlinear terms matter
    c = basis.forward(u.data)
    rate = lam * c + nonlinear(c)
    eps = 1e-4 / max(basis.norm(rate), 1e-300)
    dfdt = (energy(c + eps * rate) - energy(c - eps * rate)) / (2 * eps)
    # Parseval (the coarse quadrature of the sphere's Fejer grid is not exact for rate^2)
    dissipation = basis.norm(rate) ** 2 * basis.volume
    return abs(dfdt + dissipation) / dissipation


SPHERE_R = 20.0


@pytest.mark.parametrize(
    ("geometry", "dealias"),
    [
        ("planar", "none"),
        ("planar", "3/2"),
        ("planar", "2"),
        ("planar", "auto"),
        ("sphere", "3/2"),
        ("sphere", "2"),
        ("sphere", "auto"),
        ("torus", "none"),
        ("torus", "auto"),
    ],
)
def test_energy_is_exact_lyapunov_function(geometry, dealias, rng):
    """dF_h/dt = -integral(rate^2) where the pde module docstring says so, including each
    basis' default dealiasing ("auto"). Tolerance: the central difference along the rate
    with a step of 1e-4 (relative) has a truncation error of a few 1e-9 relative
    (measured 2e-9 to 3e-9 on the sphere); 1e-7 leaves room for round-off."""
    if geometry == "torus":
        params = GSHParameters.from_coefficients(gamma0=-0.079, a=0.016, c=0.075, nu=0.5, b=0.01)
        grid = SurfaceOfRevolutionGrid(Torus(30.0, 10.0), 41, 21)
    elif geometry == "sphere":
        params = GSHParameters.from_dimensionless(eta=0.328, kappa=1 / SPHERE_R, sigma_e=1.0)
        grid = SphereSurfaceGrid(SPHERE_R, 24)
    else:
        params = CURVED
        grid = pde.CartesianGrid([[0, 20], [0, 18]], [20, 18], periodic=True)
    assert _lyapunov_defect(GSHPDE(params), grid, dealias, rng) < 1e-7


def test_energy_is_not_exact_on_the_sphere_fejer_grid(rng):
    """The documented exceptions: on the Fejer grid of the sphere products are not
    projected exactly, so with dealias "none" (and with py-pde's operators, method "fd")
    dF/dt differs from -integral(rate^2) well beyond the finite-difference error of the
    exact cases (measured 9e-7 to 1.4e-5, and 6e-6 to 7e-5 for "fd", over three fields)."""
    params = GSHParameters.from_dimensionless(eta=0.328, kappa=1 / SPHERE_R, sigma_e=1.0)
    eq, grid = GSHPDE(params), SphereSurfaceGrid(SPHERE_R, 24)
    assert _lyapunov_defect(eq, grid, "none", rng) > 1e-7
    u = pde.ScalarField.random_normal(grid, std=1.0, rng=rng).smooth(2.0)
    u.data *= 1.5 / np.max(np.abs(u.data))
    v = pde.ScalarField.random_normal(grid, std=1.0, rng=rng).smooth(2.0)
    eps = 1e-4
    d_num = (eq.energy(u + eps * v, method="fd") - eq.energy(u - eps * v, method="fd")) / (2 * eps)
    d_rate = -float(grid.integrate(eq.evolution_rate(u).data * v.data))
    assert abs(d_num - d_rate) > 1e-7 * abs(d_rate)
