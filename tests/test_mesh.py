"""Triangle-mesh grid and the discrete GSH on it: geometry and curvature convergence,
Laplacian eigenvalues, exact gradient flow, convergence to the spectral sphere and torus
rates, rejection of bad meshes, storage."""

from __future__ import annotations

import pickle
import warnings
from contextlib import nullcontext

import numpy as np
import pde
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh
from scipy.special import sph_harm_y

from gsh_pypde import GSHParameters
from gsh_pypde.density import gradient_density
from gsh_pypde.grids import MeshBasis, SphereSurfaceGrid, SurfaceOfRevolutionGrid
from gsh_pypde.grids import Torus as RevolutionTorus
from gsh_pypde.grids import mesh as gm
from gsh_pypde.grids.mesh_shapes import Ellipsoid, RingSpheroid
from gsh_pypde.pde import GSHPDE
from gsh_pypde.solvers import SpectralETDSolver

COEF = {"gamma0": -0.08, "a": 0.015, "c": 0.0095}


def mesh_eq(*, b=0.0, nu=0.5, **kwargs):
    """The one model with raw coefficients and no radius (the mesh supplies the
    curvature); ``b="local"`` means SI Eq. 33c at every vertex."""
    local = b == "local"
    params = GSHParameters.from_coefficients(**COEF, nu=nu, b=0.0 if local else b)
    return GSHPDE(params, local_b=local, **kwargs)


def rate_of(eq, grid, u):
    return eq.evolution_rate(pde.ScalarField(grid, u)).data


def energy_of(eq, grid, u):
    return eq.energy(pde.ScalarField(grid, u))


def slope(h, err) -> float:
    """Fitted order: slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def real_ylm(l, m, theta, phi):
    """Real orthonormal spherical harmonic (m < 0: sine part)."""
    y = sph_harm_y(l, abs(m), theta, phi)
    return (y.real if m >= 0 else y.imag) * (np.sqrt(2) if m != 0 else 1.0)


def sphere_angles(grid):
    v = grid.vertices
    r = np.linalg.norm(v, axis=1)
    return np.arccos(np.clip(v[:, 2] / r, -1, 1)), np.mod(np.arctan2(v[:, 1], v[:, 0]), 2 * np.pi)


# -- geometry -------------------------------------------------------------------------------


def test_area_and_gauss_bonnet_converge_on_a_spheroid_and_a_torus():
    """Mesh area and sum_i K_i m_i (analytic K, and the quadric estimate) converge to
    the exact area and to 4 pi (spheroid) / 0 (torus) at second order: the mesh is an
    O(h^2) chordal approximation and the nodal quadrature is second order. Measured
    slopes 2.00 (area), 2.00 (analytic), 2.02 and 2.07 (estimated: errors 3.2e-2 and
    3.7e-2 at the finest level, against 3.0e-3 and 5.6e-3 with the exact K); margin 0.15."""
    for build, levels, total in (
        (lambda n: gm.ellipsoid(5, 5, 3, frequency=n), (8, 16, 32), 4 * np.pi),
        (lambda e: gm.torus(10, 4, edge_length=e), (1.0, 0.5, 0.25), 0.0),
    ):
        h, area_err, gb_err, gb_est_err = [], [], [], []
        for lev in levels:
            grid = build(lev)
            est = gm.MeshGrid(grid.vertices, grid.faces)
            h.append(grid.mean_edge_length)
            area_err.append(abs(grid.volume - grid.surface.area) / grid.surface.area)
            gb_err.append(abs(grid.curvature_invariants()["K"] @ grid.vertex_weights - total))
            gb_est_err.append(abs(est.curvature_invariants()["K"] @ est.vertex_weights - total))
        for err in (area_err, gb_err, gb_est_err):
            assert slope(h, err) == pytest.approx(2.0, abs=0.15)
        assert gb_err[-1] < 6e-3  # measured 3.0e-3 (spheroid), 5.6e-3 (torus)


def test_capsule_curvature_and_area():
    """Capsule: H = -1/r on the caps, -1/(2r) on the cylinder (exact, analytic tensors);
    area within the second-order chordal error (measured 1.5e-3 at edge r/10)."""
    grid = gm.capsule(3.0, 5.0, edge_length=0.3)
    inv = grid.curvature_invariants()
    z = np.abs(grid.vertices[:, 2])
    caps, cyl = z > 2.5 + 1e-9, z < 2.5 - 1e-9
    np.testing.assert_allclose(inv["H"][caps], -1 / 3.0, rtol=1e-12)  # round-off
    np.testing.assert_allclose(inv["H"][cyl], -1 / 6.0, rtol=1e-12)
    np.testing.assert_allclose(inv["K"][cyl], 0.0, atol=1e-14)
    assert abs(grid.volume / grid.surface.area - 1) < 3e-3


def test_estimated_curvature_exact_on_a_sphere_and_converging_on_an_ellipsoid():
    """Rusinkiewicz on vertices on a sphere: Max's normals are exact and the normal changes
    are exactly edge / R, so the estimate equals -P/R to round-off. On the ellipsoid
    (6, 4, 3) the quadric estimate (the default) converges at every vertex: max error of
    H 3.0, 0.82, 0.21 % of max|H| at n = 8, 16, 32 (0.070 % at 64), of K 4.8, 1.2, 0.31 %
    (0.079 % at 64), measured. (Rusinkiewicz's max error stays at 2.2 % there, next to the
    12 valence-5 vertices, with RMS 0.09 % at n = 64.)"""
    sph = gm.icosphere(7.0, frequency=6)
    est = gm.MeshGrid(sph.vertices, sph.faces, curvature="rusinkiewicz")
    np.testing.assert_allclose(est.curvature, sph.curvature, atol=1e-13)  # round-off
    h, err_h, err_k = [], [], []
    for n in (8, 16, 32):
        grid = gm.ellipsoid(6, 4, 3, frequency=n)
        exact = grid.curvature_invariants()
        fitted = gm.MeshGrid(grid.vertices, grid.faces)
        fit = fitted.curvature_invariants()
        h.append(grid.mean_edge_length)
        err_h.append(np.abs(fit["H"] - exact["H"]).max() / np.abs(exact["H"]).max())
        err_k.append(np.abs(fit["K"] - exact["K"]).max() / np.abs(exact["K"]).max())
    assert slope(h, err_h) > 1.7  # measured 1.92
    assert slope(h, err_k) > 1.8  # measured 1.97
    assert err_h[-1] < 3e-3 and err_k[-1] < 4e-3  # measured 2.1e-3, 3.1e-3
    # the fitted normals: measured max deviation 2.1e-3 at n = 32 (5.2e-4 at 64)
    assert np.abs(fitted.vertex_normals - grid.vertex_normals).max() < 3e-3


def test_face_tensors_on_a_sphere_are_the_constant_gamma_coefficients():
    """Analytic curvature on an icosphere: b = -P/R at the vertices, rotated into each
    face plane exactly; so B = -2 Gamma1 and Q = 2 Gamma2 times the identity and the local
    b of SI Eq. 33c is Table 1's 3 (1 + nu) / R^3 (gsh_pypde.parameters), to round-off."""
    R, nu = 12.0, 0.3
    grid = gm.icosphere(R, 3)
    params = GSHParameters.from_coefficients(**COEF, radius=R, nu=nu)
    tens = mesh_eq(b="local", nu=nu).tensors(grid)
    eye = np.broadcast_to(np.eye(2)[:, :, None], tens["B"].shape)
    np.testing.assert_allclose(tens["B"], -2 * params.Gamma1 * eye, atol=1e-15)
    np.testing.assert_allclose(tens["Q"], 2 * params.Gamma2 * eye, atol=1e-16)
    np.testing.assert_allclose(tens["b"], params.b, rtol=1e-12)
    inv = grid.curvature_invariants("faces")
    np.testing.assert_allclose(inv["H"], -1 / R, rtol=1e-12)


def test_operators_are_consistent():
    """K is symmetric with zero row sums (constants have no gradient); the consistent
    mass sums to the area, as do the mixed Voronoi weights; sum_f A_f |g_f|^2
    from the gradient operator equals u^T K u; L = -m^-1 K. All to round-off."""
    grid = gm.ellipsoid(4, 3, 2, frequency=6)
    K = grid.stiffness
    assert abs(K - K.T).max() < 1e-14
    assert np.abs(K @ np.ones(grid.num_vertices)).max() < 1e-13
    assert grid.mass.sum() == pytest.approx(grid.volume, rel=1e-13)
    assert grid.vertex_weights.sum() == pytest.approx(grid.volume, rel=1e-13)
    u = np.sin(grid.vertices[:, 0]) * grid.vertices[:, 2]
    g = grid.gradient(u)
    np.testing.assert_allclose(
        np.einsum("f,fc,fc->", grid.face_areas, g, g), u @ (K @ u), rtol=1e-12
    )
    np.testing.assert_allclose(np.einsum("fc,fc->f", g, grid.face_normals), 0, atol=1e-14)
    lap = -(K @ u) / grid.vertex_weights
    np.testing.assert_allclose(grid.laplace(u), lap, rtol=1e-13, atol=1e-13 * np.abs(lap).max())


@pytest.mark.parametrize("mass", ["voronoi", "consistent"])
def test_laplacian_eigenvalues_converge_on_icospheres(mass):
    """Eigenvalues of K v = lambda M v for l = 1..4 converge to l(l+1)/R^2 at second
    order (measured slopes 1.84-1.96 with Voronoi weights, from below; 2.03-2.09 with the
    consistent mass, from above), n = 4, 8, 16."""
    R, lmax = 3.0, 4
    exact = np.concatenate([[l * (l + 1) / R**2] * (2 * l + 1) for l in range(lmax + 1)])
    h, err = [], []
    for n in (4, 8, 16):
        grid = gm.icosphere(R, frequency=n)
        M = grid.mass if mass == "consistent" else diag_matrix(grid.vertex_weights)
        w = np.sort(eigsh(grid.stiffness, k=exact.size, M=M, sigma=-0.1, return_eigenvectors=False))
        h.append(grid.mean_edge_length)
        err.append(np.max(np.abs(w[1:] - exact[1:]) / exact[1:]))
        sign = np.sign(w[1:] - exact[1:])
        assert np.all(sign == (1 if mass == "consistent" else -1))
    assert slope(h, err) == pytest.approx(2.0, abs=0.2)
    assert err[-1] < 0.01  # measured 7.3e-3 (Voronoi), 7.9e-3 (consistent)


def diag_matrix(values):
    return sp.diags(values).tocsc()


def test_voronoi_weights_make_the_laplacian_pointwise_consistent():
    """L Y_43 at the vertices of icospheres, max error relative to l(l+1) max|Y|: with
    Voronoi weights it falls (measured 0.76 %, 0.27 %, 0.14 % at n = 16, 32, 64); with
    barycentric weights it stays at 14 % (the row-sum lumping is only consistent in the
    weak sense). n = 16, 32 here."""
    errs = {}
    for lump in ("voronoi", "barycentric"):
        errs[lump] = []
        for n in (16, 32):
            grid = gm.icosphere(1.0, frequency=n, lumping=lump)
            th, ph = sphere_angles(grid)
            y = real_ylm(4, 3, th, ph)
            errs[lump].append(np.abs(grid.laplace(y) + 20 * y).max() / (20 * np.abs(y).max()))
    assert errs["voronoi"][1] < 0.5 * errs["voronoi"][0]  # measured ratio 0.36
    assert errs["voronoi"][1] < 4e-3 and min(errs["barycentric"]) > 0.1


# -- the GSH on the mesh --------------------------------------------------------------------


def model_cases():
    ell = gm.ellipsoid(12, 10, 8, edge_length=1.0)
    tor = gm.torus(20, 8, edge_length=1.0, curvature="quadric")
    ell_r = gm.MeshGrid(ell.vertices, ell.faces, curvature="rusinkiewicz")
    return [(ell, "local"), (tor, 0.01), (ell_r, "local")]


@pytest.mark.parametrize("case", range(3))
def test_rate_is_the_exact_gradient_of_the_energy(case, rng):
    """F_h is a quartic polynomial along any line, so the Richardson combination of two
    central differences is its exact directional derivative: it equals -(rate, m v) to
    round-off (measured relative differences 2e-13 .. 3e-12; bound 1e-10 for eps = 1e-2).
    With v = rate this is dF/dt = -rate^T m rate."""
    grid, b = model_cases()[case]
    eq = mesh_eq(b=b)
    x, y, z = grid.cartesian_coordinates()
    u = np.sin(x / 3) + np.cos(y / 2) * z / 5
    rate = rate_of(eq, grid, u)
    for v in (rng.normal(size=grid.num_vertices), rate):
        eps = 1e-2
        d1 = (energy_of(eq, grid, u + eps * v) - energy_of(eq, grid, u - eps * v)) / (2 * eps)
        d2 = (energy_of(eq, grid, u + 2 * eps * v) - energy_of(eq, grid, u - 2 * eps * v)) / (
            4 * eps
        )
        deriv = (4 * d1 - d2) / 3
        expect = -np.dot(grid.vertex_weights * rate, v)
        assert deriv == pytest.approx(expect, rel=1e-10)


def test_the_linear_part_and_the_split_are_exact():
    """The model's sparse linear part reproduces gamma0 L u - gamma2 L L u - a u; the
    stepper's split (linear part + nonlinear part in the basis) gives the py-pde rate;
    the basis' energy is the grid energy. All to round-off."""
    grid = gm.torus(20, 8, edge_length=1.5)
    u = np.cos(grid.vertices[:, 0] / 4) + grid.vertices[:, 2] / 8
    eq = mesh_eq(b="local")
    basis = MeshBasis(grid)
    A = eq.linear_rates(basis)
    lap = grid.laplace(u)
    linear = COEF["gamma0"] * lap - (1 / 12) * grid.laplace(lap) - COEF["a"] * u
    scale = np.abs(linear).max()
    assert np.abs(A @ u - linear).max() < 1e-13 * scale
    split = A @ u + eq.make_nonlinear(basis)(u)
    assert np.abs(split - rate_of(eq, grid, u)).max() < 1e-13 * scale
    assert eq.make_energy(basis)(u) == pytest.approx(energy_of(eq, grid, u), rel=1e-14)


def test_shared_density_in_embedding_components_matches_the_face_frame():
    """The density with three embedding components (ainv = tangent projector P_f, B and
    Q pushed forward to 3x3) gives the face-frame (two-component) values and the flux's
    frame components on every face, to round-off."""
    grid = gm.torus(20, 8, edge_length=2.0)
    tens = mesh_eq(nu=0.4).tensors(grid)
    u = np.cos(grid.vertices[:, 0] / 4) + grid.vertices[:, 2] / 8
    ubar = u[grid.faces].mean(axis=1)
    frames = grid.face_frames
    p3 = grid.gradient(u).T
    p2 = np.einsum("fca,cf->af", frames, p3)
    bf = grid.face_curvature
    proj = np.eye(3) - np.einsum("fi,fj->fij", grid.face_normals, grid.face_normals)
    inv = grid.curvature_invariants("faces")
    nu = 0.4
    b3 = (1 - nu) * bf + 2 * nu * inv["H"][:, None, None] * proj
    q3 = (1 - nu) * bf @ bf + nu * inv["R"][:, None, None] * proj
    tens3 = {k: np.moveaxis(t, 0, 2) for k, t in (("ainv", proj), ("B", b3), ("Q", q3))}
    out3 = gradient_density(ubar, ubar**2, p3, tens3, gamma0=-0.08)
    tens2 = dict(tens, ainv=np.broadcast_to(np.eye(2)[:, :, None], tens["B"].shape))
    out2 = gradient_density(ubar, ubar**2, p2, tens2, gamma0=-0.08)
    for x3, x2 in zip(out3[:3], out2[:3], strict=True):
        np.testing.assert_allclose(x3, x2, rtol=1e-11, atol=1e-14 * np.abs(x2).max())
    flux_frame = np.einsum("fca,cf->af", frames, out3[3])
    np.testing.assert_allclose(flux_frame, out2[3], rtol=1e-11, atol=1e-14 * np.abs(out2[3]).max())
    np.testing.assert_allclose(np.einsum("fc,cf->f", grid.face_normals, out3[3]), 0, atol=1e-14)


def weak_error(grid, err, ref, tests):
    """Relative size of the projection of err on smooth test functions (mesh quadrature)."""
    w = grid.vertex_weights
    return np.linalg.norm(tests @ (w * err)) / np.linalg.norm(tests @ (w * ref))


def test_sphere_rate_converges_to_the_spectral_rate():
    """Full GSH rate of u = sum of four Y_lm (|u| <= 1.8) on icospheres R = 10 against the
    spectral sphere (GSHPDE on SphereSurfaceGrid, exact for this band-limited u; b local =
    Table 1 b). Projected on the Y_lm with l <= 8 the error converges at second order
    (measured 2.5e-2, 6.4e-3, 1.6e-3 at n = 8, 16, 32: slopes 1.96, 1.99). The pointwise
    error does not converge (1.7 % of max |rate| from n = 16 on, measured): the bi-Laplacian
    L L of an interpolant is consistent only weakly."""
    R = 10.0
    modes = [(2, 1, 0.6), (3, -2, 0.5), (4, 3, 0.4), (1, 0, 0.3)]

    def field(th, ph):
        return sum(a * real_ylm(l, m, th, ph) * np.sqrt(4 * np.pi) for l, m, a in modes)

    params = GSHParameters.from_coefficients(**COEF, radius=R)
    sgrid = SphereSurfaceGrid(radius=R, lmax=32)
    th, ph = np.meshgrid(*sgrid.axes_coords, indexing="ij")
    rate_s = GSHPDE(params).evolution_rate(pde.ScalarField(sgrid, field(th, ph))).data
    h, weak, point = [], [], []
    for n in (8, 16, 32):
        grid = gm.icosphere(R, frequency=n)
        thv, phv = sphere_angles(grid)
        rate = rate_of(mesh_eq(b="local"), grid, field(thv, phv))
        ref = sgrid.interpolate_spectral(rate_s, np.stack([thv, phv], -1))
        tests = np.array([real_ylm(l, m, thv, phv) for l in range(9) for m in range(-l, l + 1)])
        h.append(grid.mean_edge_length)
        weak.append(weak_error(grid, rate - ref, ref, tests))
        point.append(np.abs(rate - ref).max() / np.abs(ref).max())
    assert slope(h, weak) == pytest.approx(2.0, abs=0.1)
    assert weak[-1] < 2e-3
    assert max(point) < 0.03  # bounded, see docstring


def test_growth_rates_and_energy_converge_to_the_spectral_sphere():
    """Icospheres R = 20 (n = 8, 16, 32) against the spectral sphere (GSHPDE on
    SphereSurfaceGrid, Table 1 b, Gamma1, Gamma2 of R; the mesh: b local, B and Q from the
    curvature tensor). The linear growth rate of the Y_lm (mean of the 2l + 1 discrete
    eigenvalues of K v = lambda m v nearest l(l+1)/R^2) and the energy of a fixed
    band-limited field (|u| <= 2.6) converge at second order, the order of P1 elements
    with the lumped Voronoi mass: measured errors of the rate 6.7e-6, 1.7e-6, 4.2e-7
    (l = 2), 3.7e-4, 9.4e-5, 2.4e-5 (l = 6), relative energy error 5.6e-3, 1.5e-3,
    3.7e-4: slopes 1.98-2.00 (margin 0.1)."""
    R = 20.0
    modes = [(2, 1, 0.6), (3, -2, 0.5), (4, 3, 0.4), (1, 0, 0.3), (8, 5, 0.3)]

    def field(th, ph):
        return sum(a * real_ylm(l, m, th, ph) * np.sqrt(4 * np.pi) for l, m, a in modes)

    sphere_eq = GSHPDE(GSHParameters.from_coefficients(**COEF, radius=R, nu=0.5))
    sgrid = SphereSurfaceGrid(radius=R, lmax=40)
    th, ph = np.meshgrid(*sgrid.axes_coords, indexing="ij")
    energy_s = sphere_eq.energy(pde.ScalarField(sgrid, field(th, ph)))
    eq = mesh_eq(b="local")
    degrees = (2, 4, 6)
    h, energy_err, rate_err = [], [], []
    for n in (8, 16, 32):
        grid = gm.icosphere(R, frequency=n)
        thv, phv = sphere_angles(grid)
        with pytest.warns(UserWarning, match="too coarse") if n == 8 else nullcontext():
            energy = energy_of(eq, grid, field(thv, phv))
        energy_err.append(abs(energy - energy_s) / abs(energy_s))
        mass = diag_matrix(grid.vertex_weights)
        errs = []
        for l in degrees:
            lam = l * (l + 1) / R**2
            w = eigsh(
                grid.stiffness, k=2 * l + 1, M=mass, sigma=0.97 * lam, return_eigenvectors=False
            )
            exact = sphere_eq.linear_growth_rate(eigenvalue=-lam)
            errs.append(abs(eq.linear_growth_rate(eigenvalue=-np.mean(w)) - exact))
        rate_err.append(errs)
        h.append(grid.mean_edge_length)
    assert slope(h, energy_err) == pytest.approx(2.0, abs=0.1)
    for errs in np.array(rate_err).T:
        assert slope(h, errs) == pytest.approx(2.0, abs=0.1)
    assert energy_err[-1] < 5e-4  # measured 3.7e-4


def test_compiled_face_loop_matches_the_numpy_path():
    """The fused numba face loop (mesh_kernels) and the sparse-matrix numpy path give the
    same nonlinear rate and energy to round-off (measured 1.5e-16 to 5.5e-16 relative)
    on an ellipsoid (local b, analytic curvature) and a torus (quadric estimate)."""
    for grid, b in model_cases()[:2]:
        eq = mesh_eq(b=b)
        basis = MeshBasis(grid)
        x, y, z = grid.cartesian_coordinates()
        u = np.sin(x / 3) + np.cos(y / 2) * z / 5
        out = {}
        for compiled in (True, False):
            grid.compiled_kernels = compiled
            out[compiled] = (eq.make_nonlinear(basis)(u), eq.make_energy(basis)(u))
        grid.compiled_kernels = True
        (r1, e1), (r0, e0) = out[True], out[False]
        assert np.abs(r1 - r0).max() < 1e-14 * np.abs(r0).max()
        assert e1 == pytest.approx(e0, rel=1e-13)
        assert grid.fused_gradient_terms(u, {"B": None}) is None  # no tensors: numpy path


@pytest.mark.slow  # 11 s
def test_adaptive_imex_error_follows_the_tolerance():
    """Adaptive IMEX steps (order-2 estimate) on an icosphere R = 20 from a smooth field
    of amplitude 0.5 growing into a saturated pattern (t = 600): the relative L2 error
    against a tolerance-1e-6 run falls with the tolerance (measured against a fixed
    dt = 0.02 run: 1.8e-2, 3.7e-3, 7.4e-4, 1.6e-4 at 1e-3 ... 1e-6, 0.69 decades per
    decade; ETDRK4 on the spectral sphere: 4.6e-3, 3.7e-4, 2.5e-5 at 1e-3 ... 1e-5), and
    the step count as tol^(-1/3) (measured 97, 225 and 1130 steps)."""
    grid = gm.icosphere(20.0, wavelength=9.07, vertices_per_wavelength=6.0)
    eq = mesh_eq(b="local")
    x, y, z = grid.cartesian_coordinates()
    u = 0.3 * np.cos(x / 3) * np.sin(y / 2.5) + 0.2 * np.cos(z / 2.8) + 0.1 * np.sin((x + y) / 3.1)
    u0 = pde.ScalarField(grid, u)

    def run(tol):
        solver = SpectralETDSolver(eq, tolerance=tol)
        return pde.Controller(solver, t_range=600, tracker=None).run(u0.copy()), solver

    ref, ref_solver = run(1e-6)
    tols = np.array([1e-3, 1e-4])
    errs, steps = [], []
    for tol in tols:
        res, solver = run(tol)
        diff = grid.integrate_data((res.data - ref.data) ** 2)
        errs.append(np.sqrt(diff / grid.integrate_data(ref.data**2)))
        steps.append(solver.info["steps"])
    steps.append(ref_solver.info["steps"])
    # the error 1.6e-4 of the reference itself biases the slope by less than 0.05
    assert slope(tols, errs) == pytest.approx(0.7, abs=0.15), errs
    assert errs[1] < 6e-3, errs  # measured 3.6e-3
    assert slope([1e-3, 1e-4, 1e-6], steps) == pytest.approx(-1 / 3, abs=0.1), steps


def test_ring_spheroid_area_gauss_bonnet_and_resolution():
    """A spheroid (A, A, C) meshed by rings: area and sum K m converge to the exact area
    and 4 pi at second order (measured slopes 2.0 and 2.0), and sized by a wavelength its
    mean edge meets the requested vertices per wavelength (the scaled icosphere sized on
    the longest axis has 2.2 times the vertices)."""
    h, area_err, gb_err = [], [], []
    for edge in (2.0, 1.0, 0.5):
        grid = gm.ellipsoid(12.0, 12.0, 24.0, edge_length=edge)
        assert isinstance(grid.surface, RingSpheroid)
        h.append(grid.mean_edge_length)
        area_err.append(abs(grid.volume - grid.surface.area) / grid.surface.area)
        gb_err.append(abs(grid.curvature_invariants()["K"] @ grid.vertex_weights - 4 * np.pi))
    assert slope(h, area_err) == pytest.approx(2.0, abs=0.2)
    assert slope(h, gb_err) == pytest.approx(2.0, abs=0.3)
    grid = gm.ellipsoid(24.0, 24.0, 48.0, wavelength=9.07, vertices_per_wavelength=8.0)
    assert 8.0 <= grid.vertices_per_wavelength(9.07) < 8.2  # measured 8.04
    scaled = Ellipsoid.build(24.0, 24.0, 48.0, edge_length=9.07 / 8.0)
    assert scaled.mesh()[0].shape[0] > 2 * grid.num_vertices  # measured 26,012 / 11,654


def test_torus_rate_converges_to_the_surface_of_revolution_rate():
    """Full GSH rate (b local, nu 0.5) of a smooth u on torus meshes (R1 20, R2 8) against
    the same model on the spectral SurfaceOfRevolutionGrid (65 x 65, spectrally converged),
    interpolated to the vertices. Projected on Fourier modes |m|, |n| <= 4 the error
    converges at second order (measured 3.9e-3, 1.0e-3, 2.5e-4 at edge 2, 1, 0.5:
    slopes 1.94, 2.00); the pointwise error stays at 2.5-2.7 %."""
    R1, R2 = 20.0, 8.0

    def field(t1, t2):
        return (
            0.8 * np.cos(2 * t1) * np.sin(t2)
            + 0.5 * np.cos(t2)
            + 0.4 * np.sin(3 * t1 + 2 * t2)
            + 0.3 * np.cos(t1 - t2)
        )

    eq = mesh_eq(b="local", nu=0.5)
    rgrid = SurfaceOfRevolutionGrid(RevolutionTorus(R1, R2), 65, 65)
    t1, t2 = np.meshgrid(*rgrid.axes_coords, indexing="ij")
    rate_r = rate_of(eq, rgrid, field(t1, t2))
    h, weak = [], []
    for edge in (2.0, 1.0, 0.5):
        grid = gm.torus(R1, R2, edge_length=edge)
        a1, a2 = grid.surface.angles(grid.vertices)
        rate = rate_of(eq, grid, field(a1, a2))
        ref = rgrid.interpolate_spectral(rate_r, np.stack([a1, a2], -1))
        tests = np.array(
            [
                f(p * a1) * g(q * a2)
                for p in range(5)
                for q in range(5)
                for f in (np.cos, np.sin)
                for g in (np.cos, np.sin)
            ]
        )
        h.append(grid.mean_edge_length)
        weak.append(weak_error(grid, rate - ref, ref, tests))
    assert slope(h, weak) == pytest.approx(2.0, abs=0.12)
    assert weak[-1] < 4e-4


def test_imex_stepper_is_second_order_and_etd_is_refused(rng):
    """The default scheme on a mesh is IMEX ARS(2,2,2): fixed steps of 0.5, 0.25, 0.125
    over t = 20 from a nonlinear state (amplitude 0.5 growing to ~3 on this small, strongly
    curved sphere) converge to a dt = 1/64 reference at second order (measured successive
    error ratios 3.3, 3.6, 3.8 against an independent RK4 run: slope 1.8-1.9; margin 0.3
    for the pre-asymptotic range). An exponential scheme needs a diagonal linear part and
    is refused with a message naming the fix."""
    grid = gm.icosphere(10.0, wavelength=9.07, vertices_per_wavelength=8.0)
    eq = mesh_eq(b="local")
    x, y, z = grid.cartesian_coordinates()
    u0 = pde.ScalarField(grid, 0.5 * np.cos(x / 2) * np.sin(y / 3) + 0.2 * z / 10)
    kw = {"solver": "spectral_etd", "tracker": None}
    ref = eq.solve(u0, t_range=20, dt=1 / 64, **kw)
    dts = np.array([0.5, 0.25, 0.125])
    errs = [np.abs(eq.solve(u0, t_range=20, dt=dt, **kw).data - ref.data).max() for dt in dts]
    assert slope(dts, errs) == pytest.approx(2.0, abs=0.3), errs
    with pytest.raises(ValueError, match="imex-ars222"):
        eq.solve(u0, t_range=1, dt=0.5, solver="spectral_etd", scheme="etdrk4", tracker=None)


# -- bad input ------------------------------------------------------------------------------


def tetrahedron():
    v = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
    f = np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])
    return v, f


def test_bad_meshes_are_rejected_with_one_line_messages():
    """Open, non-manifold edge and vertex, degenerate, inconsistently oriented and unused
    vertices each give a one-line ValueError naming the problem; an inward mesh is flipped."""
    v, f = tetrahedron()
    ico_v, ico_f = gm.icosphere(1.0, 1).surface.mesh()
    two = np.concatenate([v, v[1:] * 0.5 + np.array([0, 0, 3.0]) + v[0]])
    faces2 = np.concatenate([f, np.where(f == 0, 0, f + 3)])
    fan = np.concatenate([v, [[0.0, 0, 0]]])
    cases = {
        "open": (ico_v, ico_f[1:]),
        "non-manifold edge": (
            np.concatenate([v, [[3.0, 3, 0]]]),
            np.concatenate([f, [[0, 1, 4], [4, 1, 0]]]),
        ),
        "non-manifold vertex": (two, faces2),
        "degenerate face": (v, np.concatenate([f, [[0, 0, 1]]])),
        "zero area": (
            np.concatenate([v, [[1.0, 0, 0]]]),
            np.concatenate([f, [[0, 1, 4], [0, 4, 1]]]),
        ),
        "inconsistent orientation": (ico_v, np.concatenate([ico_f[:-1], ico_f[-1:, ::-1]])),
        "belongs to no face": (fan, f),
    }
    for words, (verts, faces) in cases.items():
        with pytest.raises(ValueError) as info:
            gm.MeshGrid(verts, faces)
        msg = str(info.value)
        assert "\n" not in msg and words in msg, msg
    flipped = gm.MeshGrid(v, f[:, ::-1])
    assert np.all(
        np.einsum("ij,ij->i", flipped.face_normals, flipped.vertices[flipped.faces].mean(1)) > 0
    )
    with pytest.raises(ValueError, match="faces"):
        gm.MeshGrid(v, f.astype(float))


def test_too_coarse_mesh_is_rejected():
    """A mesh with fewer than MIN_VERTICES_PER_WAVELENGTH vertices per planar wavelength
    (2 pi / k_c = 9.07 for gamma0 = -0.08) is rejected by check_resolution, and the model
    warns when it is used on one; a fine one passes."""
    coarse = gm.icosphere(20.0, 3)  # mean edge 3.0: 3 vertices per wavelength
    with pytest.raises(ValueError, match="mesh too coarse"):
        coarse.check_resolution(2 * np.pi / np.sqrt(0.48))
    with pytest.warns(UserWarning, match="mesh too coarse"):
        mesh_eq().evolution_rate(pde.ScalarField(coarse, 0.1))
    fine = gm.icosphere(20.0, wavelength=2 * np.pi / np.sqrt(0.48), vertices_per_wavelength=6.0)
    assert fine.vertices_per_wavelength(2 * np.pi / np.sqrt(0.48)) >= 6.0
    mesh_eq().evolution_rate(pde.ScalarField(fine, 0.1))
    with pytest.raises(ValueError, match="vertices_per_wavelength"):
        gm.icosphere(20.0, wavelength=9.0, vertices_per_wavelength=3.0)
    for bad in (dict(R1=5.0, R2=6.0, edge_length=1.0), dict(R1=5.0, R2=2.0, edge_length=-1)):
        with pytest.raises(ValueError):
            gm.torus(**bad)


# -- storage and py-pde ---------------------------------------------------------------------


def test_fields_on_50k_vertex_meshes_save_and_reload(tmp_path):
    """ScalarField.to_file / from_file for a 50,412-vertex icosphere (state: parameters)
    and the same mesh read from a PLY file (state: path, scale, SHA-256); the state stays
    a few hundred bytes. A changed file is detected on reload."""
    pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    grid = gm.icosphere(80.0, frequency=71)
    assert grid.num_vertices == 50412
    file_grid = grid.write_mesh(tmp_path / "sphere.ply")
    for g in (grid, file_grid):
        assert len(g.state_serialized) < 500
        field = pde.ScalarField(g, np.sin(g.vertices[:, 0] / 7), label="u")
        field.to_file(tmp_path / "u.h5")
        back = pde.ScalarField.from_file(tmp_path / "u.h5")
        assert back.grid == g
        np.testing.assert_array_equal(back.data, field.data)
    with open(tmp_path / "sphere.ply", "ab") as fp:
        fp.write(b"\n")
    with pytest.raises(ValueError, match="has changed"):
        pde.ScalarField.from_file(tmp_path / "u.h5")


def test_array_meshes_in_the_state(tmp_path):
    """Small array meshes travel inside the state (compressed); large ones by checksum
    within the process, and otherwise a clear error."""
    small = gm.MeshGrid(*gm.icosphere(5.0, 2).surface.mesh())
    assert "vertices" in small.state["arrays"]
    assert gm.MeshGrid.from_state(small.state) == small
    big_v, big_f = gm.icosphere(5.0, frequency=30).surface.mesh()
    big = gm.MeshGrid(big_v, big_f)
    state = big.state
    assert "sha256" in state["arrays"] and len(big.state_serialized) < 500
    assert gm.MeshGrid.from_state(state) == big
    del big
    with pytest.raises(ValueError, match="write_mesh"):
        gm.MeshGrid.from_state(state)
    copy = pickle.loads(pickle.dumps(small))
    assert copy == small and copy.lumping == small.lumping


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".off"])
def test_read_mesh_files(tmp_path, suffix):
    """OBJ, STL (corners stored per triangle, merged by meshio), PLY and OFF give the same
    closed mesh: same vertex count and area (STL stores float32: 1e-6)."""
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    grid = gm.ellipsoid(3, 2, 1.5, frequency=5)
    path = tmp_path / f"e{suffix}"
    meshio.write(path, meshio.Mesh(grid.vertices, [("triangle", grid.faces)]))
    back = gm.from_file(path, scale=2.0)
    assert back.num_vertices == grid.num_vertices
    assert back.volume == pytest.approx(4 * grid.volume, rel=1e-6)


def test_export_vtu_for_paraview(tmp_path):
    """A field written as VTU reads back (meshio) with the same vertex data."""
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    grid = gm.torus(6, 2, edge_length=0.8)
    u = pde.ScalarField(grid, grid.vertices[:, 2], label="u")
    grid.write(tmp_path / "u.vtu", u)
    back = meshio.read(tmp_path / "u.vtu")
    np.testing.assert_allclose(back.point_data["u"], u.data)
    np.testing.assert_allclose(back.points, grid.vertices)
    with pytest.raises(ValueError, match="one value per vertex"):
        grid.write(tmp_path / "bad.vtu", {"x": np.zeros(3)})


def test_pypde_field_operations():
    """py-pde fields on the mesh: integrate (nodal quadrature: area of the constant 1),
    laplace (numpy and numba backends give L u), copy keeps the grid."""
    grid = gm.icosphere(4.0, 3)
    field = pde.ScalarField(grid, grid.vertices[:, 2])
    assert field.integral == pytest.approx(0.0, abs=1e-12)
    assert pde.ScalarField(grid, 1.0).integral == pytest.approx(grid.volume, rel=1e-14)
    for backend in ("numpy", "numba"):
        lap = field.laplace(bc=None, backend=backend)
        np.testing.assert_allclose(lap.data, grid.laplace(field.data), rtol=1e-14, atol=1e-15)
    assert field.copy().grid == grid


@pytest.mark.slow
def test_mesh_run_forms_inward_hexagons_with_falling_energy():
    """Fig. S1 coefficients on a sphere R = 40 (SI Eq. 33c b, nu 0.5; 10,242 vertices, 6
    per wavelength) from noise of 0.1 (seed 3) to t = 3000 with the package's solver (the
    IMEX scheme on the mesh's sparse linear part, adaptive steps): the energy, sampled
    every 50 time units, never rises; the pattern buckles inward (min u < -1.5 max u)."""
    R = 40.0
    params = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5)
    grid = gm.icosphere(R, wavelength=params.wavelength, vertices_per_wavelength=6.0)
    eq = GSHPDE(params, local_b=True)
    u0 = pde.ScalarField(grid, np.random.default_rng(3).normal(scale=0.1, size=grid.num_vertices))
    energies = []
    tracker = pde.CallbackTracker(lambda f, t: energies.append(eq.energy(f)), interrupts=50)
    u = eq.solve(u0, t_range=3000, solver="spectral_etd", tracker=tracker).data
    assert np.all(np.diff(energies) <= 1e-12 * np.abs(energies[1:]))
    assert u.min() < -1.5 * u.max() and u.max() > 0.5  # inward dimples of order 1


# -- files a researcher brings: noise, resolution, repair --------------------------------

#: wavelength of gamma0 = -0.08, g2 = 1 (SI Fig. S1), 9.07 h
FIG_S1_LAMBDA = 2 * np.pi / np.sqrt(0.48)


def jittered_sphere(radius=30.0, jitter=0.05, seed=0):
    """An icosphere of `radius` at 8 vertices per wavelength with a radial jitter of
    `jitter` mean edges (the clean grid and the noisy vertices)."""
    clean = gm.icosphere(radius, wavelength=FIG_S1_LAMBDA, vertices_per_wavelength=8.0)
    rng = np.random.default_rng(seed)
    dr = jitter * clean.mean_edge_length * rng.normal(size=(clean.num_vertices, 1))
    return clean, clean.vertices * (1 + dr / radius)


def mesh_resolution_of(grid):
    from gsh_pypde.geometries._mesh import mesh_resolution

    params = GSHParameters.from_coefficients(gamma0=-0.08, a=0.015, c=0.0095, nu=0.5)
    return mesh_resolution(grid, params, "test")


def test_noisy_sphere_curvature_is_warned_and_smoothing_recovers_the_sphere():
    """A sphere R 30 with a radial jitter of 0.05 mean edges: the 2-ring quadric fits
    scatter H by 87 % (18 % of the vertices with K < 0); the quality report says so and
    warns naming the measure. Fitted over 0.75 wavelengths, H and K are near the clean
    sphere's -1/R and 1/R^2 and nothing is warned."""
    clean, noisy = jittered_sphere()
    raw = gm.MeshGrid(noisy, clean.faces)
    with pytest.warns(UserWarning, match="scatter of H .* > 5 %") as caught:
        res = mesh_resolution_of(raw)
    assert any("K sign flips" in str(w.message) for w in caught)
    q = res["curvature_quality"]
    # measured 0.85 and 0.17: far above the bounds (5 %, 1 %), below what pure noise of
    # that size could exceed (H's own scatter about -1/R is 0.87)
    assert q["H_scatter"] > 0.5 and q["K_sign_flips"] > 0.1, q
    clean_est = gm.MeshGrid(clean.vertices, clean.faces).curvature_quality(FIG_S1_LAMBDA)
    assert clean_est["H_scatter"] < 1e-3  # the clean mesh: 2e-4 (fit error at 8 vpw)
    smooth = gm.MeshGrid(noisy, clean.faces, fit_radius=0.75 * FIG_S1_LAMBDA)
    inv = smooth.curvature_invariants()
    R = 30.0
    # mean H: measured 0.95 % high; bias of a quadric fitted over a ball of radius
    # rho = 6.8 on a sphere (its quartic term, ~ (rho/R)^2 / 5): 2 % bound
    assert np.mean(inv["H"]) * R == pytest.approx(-1.0, rel=0.02)
    # scatter: measured 2.9 % (H) and 6 % (K, quadratic in the curvature): the fit's
    # noise over about 130 points; bounds 5 % and 10 %, the warning's bounds
    assert np.std(inv["H"]) * R < 0.05
    assert np.mean(inv["K"]) * R**2 == pytest.approx(1.0, rel=0.04)  # measured 1.9 %
    assert np.std(inv["K"]) * R**2 < 0.10
    assert np.all(inv["K"] > 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = mesh_resolution_of(smooth)
    assert res["curvature_quality"]["H_scatter"] < gm.MAX_H_SCATTER


def test_curvature_given_in_the_file_is_used(tmp_path):
    """Point data H and K in a file replace the estimate (this package's sign); the
    tensor's invariants are the given ones exactly."""
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    clean, noisy = jittered_sphere()
    R = 30.0
    n = clean.num_vertices
    data = {"H": np.full(n, -1 / R), "K": np.full(n, 1 / R**2)}
    path = tmp_path / "given.vtu"
    meshio.write(path, meshio.Mesh(noisy, [("triangle", clean.faces)], point_data=data))
    grid = gm.from_file(path)
    assert grid.curvature_method == "supplied"
    inv = grid.curvature_invariants()
    np.testing.assert_allclose(inv["H"], -1 / R, rtol=1e-12)  # round-off of the rotations
    np.testing.assert_allclose(inv["K"], 1 / R**2, rtol=1e-10)
    assert grid.curvature_quality(FIG_S1_LAMBDA)["H_scatter"] < 1e-10
    assert gm.MeshGrid.from_state(grid.state) == grid


def graded_sphere(radius=30.0):
    """An icosphere whose polar angle is remapped, theta' = pi (s + s^2)/2 with
    s = theta / pi: edges along the meridians 0.5 times as long in the north as in the
    icosphere, 1.5 times in the south."""
    base = gm.icosphere(radius, wavelength=FIG_S1_LAMBDA, vertices_per_wavelength=8.0)
    v = base.vertices / radius
    theta, phi = np.arccos(np.clip(v[:, 2], -1, 1)), np.arctan2(v[:, 1], v[:, 0])
    s = theta / np.pi
    t = np.pi * 0.5 * (s + s * s)
    pts = radius * np.stack([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.cos(t)], 1)
    return pts, base.faces


def test_graded_sphere_is_refused_by_its_coarsest_region_or_refined(tmp_path):
    """A graded sphere whose mean resolution passes the floor but whose south does not
    is refused naming its coarsest region; refined once, it passes everywhere."""
    pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    from gsh_pypde.geometries import make_grid

    verts, faces = graded_sphere()
    grid = gm.MeshGrid(verts, faces)
    local = grid.local_vertices_per_wavelength(FIG_S1_LAMBDA)
    assert grid.vertices_per_wavelength(FIG_S1_LAMBDA) > gm.MIN_LOCAL_VERTICES_PER_WAVELENGTH
    assert local.min() < gm.MIN_LOCAL_VERTICES_PER_WAVELENGTH < local.max()
    south = grid.vertices[np.argmin(local), 2]
    assert south < 0
    path = tmp_path / "graded.ply"
    grid.write(path, {})
    params = GSHParameters.from_coefficients(gamma0=-0.08, a=0.015, c=0.0095, nu=0.5)
    with pytest.raises(ValueError, match="coarsest region .*--refine") as info:
        make_grid(params, "mesh", mesh=str(path))
    assert "\n" not in str(info.value)
    refined, _, res = make_grid(params, "mesh", mesh=str(path), refine=1)
    assert refined.num_vertices == 4 * grid.num_vertices - 6  # V + E, E = 3V - 6
    assert res["min_local_vertices_per_wavelength"] >= gm.MIN_LOCAL_VERTICES_PER_WAVELENGTH
    # the new vertices lie on the sphere to the PN cubic's error (sagitta error
    # O(c^4 / R^3) for edges c of about 1.7 h: measured 2e-4)
    r = np.linalg.norm(refined.vertices, axis=1)
    assert np.max(np.abs(r - 30.0)) < 5e-3
    assert gm.MeshGrid.from_state(refined.state) == refined


def test_soups_are_welded_and_fins_named_non_manifold(tmp_path):
    """A triangle soup (every triangle its own corners) is welded exactly with a log
    line; one whose corners differ by round-off is refused with the hint to weld, and
    welds with a tolerance. A fin face on a closed mesh is a non-manifold edge, not an
    open mesh."""
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    grid = gm.icosphere(10.0, frequency=6)
    corners = grid.vertices[grid.faces].reshape(-1, 3)
    soup = np.arange(len(corners)).reshape(-1, 3)
    meshio.write(tmp_path / "soup.obj", meshio.Mesh(corners, [("triangle", soup)]))
    back = gm.from_file(tmp_path / "soup.obj")
    assert back.num_vertices == grid.num_vertices
    assert back.volume == pytest.approx(grid.volume, rel=1e-12)
    shaken = corners + 1e-7 * np.random.default_rng(0).normal(size=corners.shape)
    meshio.write(tmp_path / "shaken.obj", meshio.Mesh(shaken, [("triangle", soup)]))
    with pytest.raises(ValueError, match="triangle soup .*weld"):
        gm.from_file(tmp_path / "shaken.obj")
    welded = gm.from_file(tmp_path / "shaken.obj", weld=1e-4)
    assert welded.num_vertices == grid.num_vertices
    v, f = grid.vertices, grid.faces
    fin_v = np.concatenate([v, [[0.0, 0.0, 20.0]]])
    fin_f = np.concatenate([f, [[f[0, 0], f[0, 1], len(v)]]])
    with pytest.raises(ValueError, match="non-manifold edge") as info:
        gm.MeshGrid(fin_v, fin_f)
    assert "open" not in str(info.value)


def test_random_start_is_independent_of_vertex_order():
    """The same surface with its vertices permuted (and rounded to float32, as STL
    stores them) starts from the same noise at each point; other grids are unchanged."""
    from gsh_pypde.workflows.simulate import random_state

    grid = gm.icosphere(12.0, frequency=10)
    perm = np.random.default_rng(3).permutation(grid.num_vertices)
    inv_perm = np.argsort(perm)
    verts = grid.vertices[perm].astype(np.float32).astype(float)
    other = gm.MeshGrid(verts, inv_perm[grid.faces])
    u, w = random_state(grid, 0.1, 7), random_state(other, 0.1, 7)
    # continuous in the position: float32 rounding (1e-6 h at 12 h) moves a value by
    # about its gradient times that, 1e-5 of the std on a lattice of 0.6 h
    np.testing.assert_allclose(w.data, u.data[perm], atol=1e-5 * 0.1)
    assert np.std(u.data) == pytest.approx(0.1, rel=0.05)  # 1002 values: 2.2 % sampling
    assert not np.allclose(random_state(grid, 0.1, 8).data, u.data)


def test_vtu_states_the_sign_of_H_and_maps_the_local_resolution(tmp_path):
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    grid = gm.icosphere(10.0, frequency=6)
    grid.write(tmp_path / "u.vtu", {"u": np.zeros(grid.num_vertices)}, wavelength=9.0)
    back = meshio.read(tmp_path / "u.vtu")
    assert float(np.ravel(back.field_data["H_sign"])[0]) == -1.0
    np.testing.assert_allclose(
        back.point_data["vertices_per_wavelength"], 9.0 / grid.local_edge_lengths
    )


def test_slivers_and_obtuse_faces_are_reported():
    """A face split by a vertex just inside one of its edges leaves a sliver of about
    1e-5 of the mean area with an angle near 180 degrees: counted and warned."""
    grid = gm.icosphere(30.0, wavelength=FIG_S1_LAMBDA, vertices_per_wavelength=8.0)
    v, f = grid.vertices, grid.faces
    a, b, c = v[f[0]]
    p = 0.5 * (a + b) + 2e-5 * (c - 0.5 * (a + b))
    verts = np.concatenate([v, [p]])
    k = len(v)
    faces = np.concatenate(
        [f[1:], [[f[0, 0], f[0, 1], k], [f[0, 1], f[0, 2], k], [f[0, 2], f[0, 0], k]]]
    )
    bad = gm.MeshGrid(verts, faces)
    q = bad.face_quality()
    assert q["slivers"] == 1 and q["obtuse"] == 1 and q["max_angle"] > 179.0, q
    assert q["min_area_ratio"] < 1e-4
    assert gm.MeshGrid(v, f).face_quality()["slivers"] == 0  # icosphere angles 54-72 deg
    with pytest.warns(UserWarning, match="1 sliver faces .* 1 very obtuse"):
        mesh_resolution_of(bad)


def test_supplied_curvature_of_the_other_sign_and_tiny_fit_radii_are_refused():
    """H with ParaView's sign (+1/R on a sphere) is refused naming the convention; a fit
    radius holding too few vertices is refused instead of a singular fit."""
    clean, noisy = jittered_sphere()
    n, R = clean.num_vertices, 30.0
    flipped = gm.MeshGrid(
        noisy, clean.faces, supplied={"H": np.full(n, 1 / R), "K": np.full(n, 1 / R**2)}
    )
    with pytest.raises(ValueError, match="opposite sign .*negate"):
        flipped.curvature_invariants()
    tiny = gm.MeshGrid(noisy, clean.faces, fit_radius=0.5 * clean.mean_edge_length)
    with pytest.raises(ValueError, match="fit radius .* need >= 12"):
        tiny.curvature_invariants()
