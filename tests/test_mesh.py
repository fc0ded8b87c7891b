"""Triangle-mesh grid and the discrete GSH on it: geometry and curvature convergence,
Laplacian eigenvalues, exact gradient flow, convergence to the spectral sphere and torus
rates, rejection of bad meshes, storage."""

from __future__ import annotations

import pickle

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
from gsh_pypde.pde import GSHPDE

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
