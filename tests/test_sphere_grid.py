"""Tests of the spherical-harmonic transforms and the py-pde sphere-surface grid.

Exact solutions: spherical harmonics are eigenfunctions of the Laplace-Beltrami
operator, Lap Y_lm = -l (l + 1) / R^2 Y_lm, and their gradients are known analytically
(scipy.special.sph_harm_y with diff_n=1).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pde
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import sph_harm_y

import gsh_pypde
from gsh_pypde.grids import (
    SphereSurfaceGrid,
    available_backends,
    make_dealiasing_sht,
    make_sht,
    num_coefficients,
    resize_coefficients,
)
from gsh_pypde.grids.sht import ShtnsSHT

HAS_SHTNS = "shtns" in available_backends()
needs_shtns = pytest.mark.skipif(
    not HAS_SHTNS, reason="shtns is not installed (optional; building it needs libfftw3-dev)"
)

# (l, m) pairs including m = 0 and m = l
LM_PAIRS = [(0, 0), (1, 0), (1, 1), (3, 0), (4, 2), (5, 5), (8, 3), (10, 10)]

# Round-off of one analysis + synthesis pair at these small sizes is about 1e-14 of
# the largest value (measured); 1e-12 leaves two decades of headroom.
RTOL_SPECTRAL = 1e-12


def real_ylm(l, m, theta, phi, part="real"):
    """A real combination of Y_lm: its real or imaginary part."""
    y = sph_harm_y(l, m, theta, phi)
    return y.real if part == "real" else y.imag


def random_alm(sht, rng, lmax=None):
    """Random coefficients of a real field band-limited to `lmax` (default sht.lmax)."""
    alm = rng.standard_normal(sht.nalm) + 1j * rng.standard_normal(sht.nalm)
    alm[sht.m == 0] = alm[sht.m == 0].real  # m = 0 coefficients of a real field
    if lmax is not None:
        alm[sht.ell > lmax] = 0
    return alm


@pytest.fixture(scope="module")
def grid():
    return SphereSurfaceGrid(3.7, 12)


# -- transforms ---------------------------------------------------------------------------


@pytest.mark.parametrize("geometry", ["F1", "GL"])
@pytest.mark.parametrize("lmax_grid", [None, 30])
def test_analysis_synthesis_round_trip(geometry, lmax_grid, rng):
    sht = make_sht(20, lmax_grid=lmax_grid, geometry=geometry, backend="ducc0")
    alm = random_alm(sht, rng)
    f = sht.synthesis(alm)
    assert f.dtype == np.float64 and f.shape == (sht.nlat, sht.nphi)
    back = sht.analysis(f)
    assert np.all(back[sht.m == 0].imag == 0)  # m = 0 kept exactly real
    np.testing.assert_allclose(back, alm, rtol=0, atol=RTOL_SPECTRAL * np.abs(alm).max())


def test_sht_grid_and_weights():
    sht = make_sht(10, backend="ducc0")
    assert (sht.nlat, sht.nphi) == (12, 22)
    np.testing.assert_allclose(sht.theta, (np.arange(12) + 0.5) * np.pi / 12)
    np.testing.assert_allclose(sht.phi, 2 * np.pi * np.arange(22) / 22)
    # quadrature: 1 -> 4 pi, cos^2 -> 4 pi / 3; Fejer-1 is exact for degree < nlat
    one = np.ones(sht.shape)
    assert sht.integrate(one) == pytest.approx(4 * np.pi, rel=1e-14)
    cos2 = np.cos(sht.theta)[:, None] ** 2 * one
    assert sht.integrate(cos2) == pytest.approx(4 * np.pi / 3, rel=1e-14)
    assert sht.ell.shape == (num_coefficients(10),)
    assert sht.ell[sht.index(7, 3)] == 7 and sht.m[sht.index(7, 3)] == 3
    np.testing.assert_array_equal(sht.laplacian_eigenvalues(2.0), -sht.ell * (sht.ell + 1) / 4)


@pytest.mark.parametrize("l, m", LM_PAIRS)
def test_sht_gradient_of_ylm(l, m):
    sht = make_sht(12, backend="ducc0")
    theta, phi = np.meshgrid(sht.theta, sht.phi, indexing="ij")
    y, dy = sph_harm_y(l, m, theta, phi, diff_n=1)
    f = y.real
    g = sht.gradient(sht.analysis(f))
    expected_t = dy[..., 0].real
    expected_p = dy[..., 1].real / np.sin(theta)
    scale = max(np.abs(expected_t).max(), np.abs(expected_p).max(), 1.0)
    np.testing.assert_allclose(g[0], expected_t, rtol=0, atol=RTOL_SPECTRAL * scale)
    np.testing.assert_allclose(g[1], expected_p, rtol=0, atol=RTOL_SPECTRAL * scale)


def test_resize_coefficients_round_trip(rng):
    coarse = make_sht(10, lmax_grid=25, backend="ducc0")
    fine = make_sht(25, backend="ducc0")
    assert coarse.same_grid(fine)
    alm = random_alm(coarse, rng)
    padded = resize_coefficients(alm, 10, 25)
    assert padded.shape == (fine.nalm,)
    np.testing.assert_array_equal(resize_coefficients(padded, 25, 10), alm)
    np.testing.assert_array_equal(padded[fine.ell > 10], 0)
    # the padded expansion is the same function on the shared grid
    np.testing.assert_allclose(
        fine.synthesis(padded), coarse.synthesis(alm), rtol=0, atol=1e-12 * np.abs(alm).sum()
    )
    np.testing.assert_array_equal(fine.convert_coefficients(alm, coarse), padded)
    # leading axes are kept
    stack = np.stack([alm, 2 * alm])
    np.testing.assert_array_equal(resize_coefficients(stack, 10, 25)[1], 2 * padded)
    with pytest.raises(ValueError, match="lmax_from"):
        resize_coefficients(alm, 11, 25)


@pytest.mark.parametrize("order", [2, 3])
def test_dealiasing_projection_is_exact(order, rng):
    """Products of `order` degree-L fields are projected exactly onto degree L."""
    L = 12
    fine = make_dealiasing_sht(L, order, backend="ducc0")
    assert fine.geometry == "GL" and fine.projection_degree >= order * L
    base = make_sht(L, backend="ducc0")
    alm = random_alm(base, rng)
    u = fine.synthesis(alm)
    # reference: the product expanded exactly to degree order*L on a large grid
    big = make_sht(order * L, nlat=2 * order * L + 2, nphi=4 * order * L + 2, backend="ducc0")
    assert big.projection_degree >= order * L
    ub = big.synthesis(resize_coefficients(alm, L, order * L))
    ref = resize_coefficients(big.analysis(ub**order), order * L, L)
    # the sums of ~L^2 terms of size |alm|^order lose a few digits: 1e-11 relative
    np.testing.assert_allclose(fine.analysis(u**order), ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    # a grid without dealiasing does not project exactly (guards the reference itself)
    u0 = base.synthesis(alm)
    assert np.abs(base.analysis(u0**order) - ref).max() > 1e-6 * np.abs(ref).max()


def test_dealiasing_recipe_for_u_lap_u2(rng):
    """The recipe of make_dealiasing_sht's docstring: P_L[u Lap(u^2)] without truncating
    u^2 before the Laplacian, checked against a large grid."""
    L = 10
    fine = make_dealiasing_sht(L, 3, backend="ducc0")
    fine2 = make_sht(2 * L, nlat=fine.nlat, nphi=fine.nphi, geometry="GL", backend="ducc0")
    assert fine2.projection_degree >= 2 * L  # u^2 (degree 2L) is expanded exactly
    alm = random_alm(make_sht(L), rng)
    u = fine.synthesis(alm)
    u2_lm = fine2.analysis(u * u)
    lap_u2 = fine2.synthesis(fine2.laplacian_eigenvalues() * u2_lm)
    result = fine.analysis(u * lap_u2)

    big = make_sht(3 * L, nlat=6 * L + 2, nphi=12 * L + 2, backend="ducc0")
    ub = big.synthesis(resize_coefficients(alm, L, 3 * L))
    lap_big = big.synthesis(big.laplacian_eigenvalues() * big.analysis(ub * ub))
    ref = resize_coefficients(big.analysis(ub * lap_big), 3 * L, L)
    # sums of ~L^2 terms of size l(l+1)|alm|^3: 1e-11 relative
    np.testing.assert_allclose(result, ref, rtol=0, atol=1e-11 * np.abs(ref).max())


def test_sht_bad_input():
    with pytest.raises(ValueError, match="lmax"):
        make_sht(-1)
    with pytest.raises(ValueError, match="nlat"):
        make_sht(10, nlat=11)
    with pytest.raises(ValueError, match="nphi"):
        make_sht(10, nphi=20)
    with pytest.raises(ValueError, match="geometry"):
        make_sht(10, geometry="healpix")
    with pytest.raises(ValueError, match="backend"):
        make_sht(10, backend="fftw")
    sht = make_sht(4)
    with pytest.raises(TypeError, match="real"):
        sht.analysis(np.zeros(sht.shape, dtype=complex))
    with pytest.raises(ValueError, match="shape"):
        sht.synthesis(np.zeros(3, dtype=complex))
    with pytest.raises(ValueError, match="contiguous"):
        sht.synthesis(sht.zeros(), out=np.zeros((sht.nlat, 2 * sht.nphi))[:, ::2])
    with pytest.raises(ValueError, match="complex128"):
        sht.analysis(np.zeros(sht.shape), out=np.zeros(sht.nalm))


def test_shtns_supports_rules():
    # these checks run without shtns: they protect against SHTns aborting the process
    if HAS_SHTNS:
        assert ShtnsSHT.supports(20, 22, 42, "F1") is not None  # regular grid: nlat > 2 lmax
        assert ShtnsSHT.supports(20, 41, 42, "F1") is None
        assert ShtnsSHT.supports(20, 31, 42, "GL") is not None  # nlat >= 32
    else:
        assert "not importable" in ShtnsSHT.supports(20, 41, 42, "F1")
    assert make_sht(20).backend == "ducc0"  # default F1 grid has nlat = lmax + 2


@needs_shtns
@pytest.mark.parametrize("geometry, nlat, nphi", [("GL", 40, 80), ("F1", 64, 80)])
def test_backends_agree(geometry, nlat, nphi, rng):
    kw = {"nlat": nlat, "nphi": nphi, "geometry": geometry}
    a = make_sht(30, backend="ducc0", **kw)
    b = make_sht(30, backend="shtns", **kw)
    assert make_sht(30, **kw).backend == "shtns"  # automatic choice
    np.testing.assert_array_equal(a.theta, b.theta)
    alm = random_alm(a, rng)
    fa, fb = a.synthesis(alm), b.synthesis(alm)
    scale = np.abs(fa).max()
    # the libraries sum in different orders: agreement to round-off, 1e-12 relative
    np.testing.assert_allclose(fb, fa, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(b.analysis(fa), alm, rtol=0, atol=1e-12 * np.abs(alm).max())
    ga, gb = a.gradient(alm), b.gradient(alm)
    np.testing.assert_allclose(gb, ga, rtol=0, atol=1e-12 * np.abs(ga).max())


@needs_shtns
def test_grid_on_shtns():
    # SHTns needs nlat > 2 lmax (and >= 32) on its regular grid
    grid_s = SphereSurfaceGrid(2.0, 15, nlat=32, backend="shtns")
    grid_d = SphereSurfaceGrid(2.0, 15, nlat=32, backend="ducc0")
    assert grid_s.sht.backend == "shtns" and grid_s == grid_d
    theta, phi = grid_s.coordinate_arrays
    field = pde.ScalarField(grid_s, real_ylm(7, 3, theta, phi))
    lap = field.laplace(bc=None, backend="numpy")
    scale = 56 / 4 * np.abs(field.data).max()
    np.testing.assert_allclose(lap.data, -56 / 4 * field.data, rtol=0, atol=RTOL_SPECTRAL * scale)
    with pytest.raises(ValueError, match="nlat > 2 lmax"):
        SphereSurfaceGrid(2.0, 20, nlat=32, backend="shtns")


@needs_shtns
@pytest.mark.parametrize("order", [2, 3])
def test_shtns_on_the_dealiasing_grids(order, rng):
    # the solver's fine grids: auto choice is shtns, deterministic with one thread, and
    # equal to ducc0 to round-off for the degree-L and the degree-2L transforms
    L = 24
    fine = make_dealiasing_sht(L, order)
    assert fine.backend == "shtns"
    kw = {"nlat": fine.nlat, "nphi": fine.nphi, "geometry": "GL"}
    for lmax in (L,) if order == 2 else (L, 2 * L):  # the 2x grid also serves degree 2L
        a, b = make_sht(lmax, backend="ducc0", **kw), make_sht(lmax, **kw)
        assert b.backend == "shtns" and b.nthreads == 1
        alm = random_alm(a, rng)
        fb = b.synthesis(alm)
        np.testing.assert_array_equal(b.synthesis(alm), fb)  # bitwise repeatable
        np.testing.assert_array_equal(b.analysis(fb), b.analysis(fb))
        # different summation orders: round-off is ~1e-14 of the largest value here
        # (measured); 1e-12 leaves two decades
        fa = a.synthesis(alm)
        np.testing.assert_allclose(fb, fa, rtol=0, atol=1e-12 * np.abs(fa).max())
        np.testing.assert_allclose(b.analysis(fa), alm, rtol=0, atol=1e-12 * np.abs(alm).max())


@needs_shtns
def test_shtns_import_keeps_stdout_clean():
    # SHTns prints a build banner on import; it must not reach stdout, where it would
    # corrupt machine-readable output such as `gsh-pypde run --json`
    code = (
        "import sys; from gsh_pypde.grids import make_sht; "
        "sys.stderr.write(make_sht(30, nlat=64, nphi=80).backend)"
    )
    env = dict(os.environ)
    root = str(Path(gsh_pypde.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [root, env.get("PYTHONPATH")]))
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert res.stderr.strip().endswith("shtns")  # shtns really was imported and used
    assert res.stdout == ""


# -- the py-pde grid ------------------------------------------------------------------------


def test_grid_basic_properties(grid):
    R = grid.radius
    assert grid.dim == 2 and grid.num_axes == 2
    assert grid.axes == ["theta", "phi"]
    assert grid.periodic == [False, True]
    assert grid.shape == (14, 26)
    assert grid.volume == pytest.approx(4 * np.pi * R**2)
    assert grid.cell_volumes.sum() == pytest.approx(4 * np.pi * R**2, rel=1e-14)
    assert {"laplace", "gradient", "gradient_squared", "biharmonic"} <= grid.operators
    np.testing.assert_array_equal(grid.laplacian_eigenvalues, grid.sht.laplacian_eigenvalues(R))
    x, y, z = grid.cartesian_coordinates()
    np.testing.assert_allclose(np.sqrt(x**2 + y**2 + z**2), R, rtol=1e-14)


def test_grid_coordinates(grid, rng):
    R = grid.radius
    for coords in ("cartesian", "grid", "cell"):
        p = grid.get_random_point(coords=coords, rng=rng)
        assert grid.contains_point(p, coords=coords)
    p = grid.get_random_point(coords="grid", rng=rng)
    xyz = grid.transform(p, "grid", "cartesian")
    assert xyz.shape == (3,) and np.linalg.norm(xyz) == pytest.approx(R)
    np.testing.assert_allclose(grid.transform(xyz, "cartesian", "grid"), p, atol=1e-12)
    # cell coordinates count cells from the lower bounds (phi cells are centred on phi_k)
    cell = grid.transform(p, "grid", "cell")
    np.testing.assert_allclose(cell, (p - [0, -np.pi / 26]) / grid.discretization)
    np.testing.assert_allclose(grid.transform([0.5, 0.5], "cell", "grid"), grid.cell_coords[0, 0])
    north, south = np.array([0.0, 0.0]), np.array([np.pi, 0.0])
    assert grid.distance(north, south) == pytest.approx(2 * R)
    assert grid.geodesic_distance(north, south) == pytest.approx(np.pi * R)
    assert not grid.contains_point(np.array([0.0, 0.0, 2 * R]))


@pytest.mark.parametrize(
    "l, m, part",
    [(l, m, "real") for l, m in LM_PAIRS] + [(l, m, "imag") for l, m in LM_PAIRS if m > 0],
)
def test_laplace_beltrami_of_ylm(grid, l, m, part):
    theta, phi = grid.coordinate_arrays
    field = pde.ScalarField(grid, real_ylm(l, m, theta, phi, part))
    lap = field.laplace(bc=None, backend="numpy")
    expected = -l * (l + 1) / grid.radius**2 * field.data
    scale = max(l * (l + 1) / grid.radius**2, 1.0) * np.abs(field.data).max()
    np.testing.assert_allclose(lap.data, expected, rtol=0, atol=RTOL_SPECTRAL * scale)
    bih = field.apply_operator("biharmonic", bc=None, backend="numpy")
    np.testing.assert_allclose(
        bih.data,
        -l * (l + 1) / grid.radius**2 * expected,
        rtol=0,
        atol=RTOL_SPECTRAL * scale * max(l * (l + 1) / grid.radius**2, 1.0),
    )


def test_laplace_backends_and_bcs(grid):
    theta, phi = grid.coordinate_arrays
    field = pde.ScalarField(grid, real_ylm(4, 2, theta, phi))
    expected = field.laplace(bc=None, backend="numpy").data
    # py-pde's default backend is numba: the operators are wrapped in numba objmode
    for kwargs in ({"bc": "auto"}, {"bc": "auto_periodic_neumann", "backend": "numpy"}):
        np.testing.assert_allclose(field.laplace(**kwargs).data, expected, rtol=0, atol=1e-14)
    op = grid.make_operator("laplace", bc="auto", backend="numpy")
    np.testing.assert_allclose(op(field.data), expected, rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match="no boundary"):
        field.laplace(bc={"value": 1.0}, backend="numpy")


@pytest.mark.parametrize("l, m", [(1, 0), (2, 1), (6, 6), (9, 4)])
def test_surface_gradient_of_ylm(grid, l, m):
    R = grid.radius
    theta, phi = grid.coordinate_arrays
    y, dy = sph_harm_y(l, m, theta, phi, diff_n=1)
    field = pde.ScalarField(grid, y.real)
    grad = field.gradient(bc=None, backend="numpy")
    assert isinstance(grad, pde.VectorField) and grad.data.shape == (2, *grid.shape)
    expected = np.stack([dy[..., 0].real / R, dy[..., 1].real / (R * np.sin(theta))])
    scale = np.abs(expected).max()
    np.testing.assert_allclose(grad.data, expected, rtol=0, atol=RTOL_SPECTRAL * scale)
    gsq = field.gradient_squared(bc=None, backend="numpy")
    np.testing.assert_allclose(
        gsq.data, (expected**2).sum(axis=0), rtol=0, atol=RTOL_SPECTRAL * scale**2
    )


def test_gradient_squared_identity(grid, rng):
    """|grad u|^2 = 1/2 Lap(u^2) - u Lap u, exact when u^2 is still band-limited."""
    sht = grid.sht
    alm = random_alm(sht, rng, lmax=grid.lmax // 2)  # u^2 has degree <= lmax
    u = pde.ScalarField(grid, sht.synthesis(alm))
    lhs = u.gradient_squared(bc=None, backend="numpy")
    rhs = 0.5 * (u * u).laplace(bc=None, backend="numpy") - u * u.laplace(bc=None, backend="numpy")
    np.testing.assert_allclose(
        lhs.data, rhs.data, rtol=0, atol=RTOL_SPECTRAL * np.abs(lhs.data).max()
    )


def test_integrals(grid):
    R = grid.radius
    theta, phi = grid.coordinate_arrays
    one = pde.ScalarField(grid, 1.0)
    # Fejer-1 quadrature is exact for polynomials in cos(theta) of degree < nlat
    assert one.integral == pytest.approx(4 * np.pi * R**2, rel=1e-14)
    assert pde.ScalarField(grid, np.cos(theta) ** 2).integral == pytest.approx(
        4 * np.pi * R**2 / 3, rel=1e-14
    )
    for l, m in LM_PAIRS[1:]:
        integral = pde.ScalarField(grid, real_ylm(l, m, theta, phi)).integral
        assert abs(integral) < 1e-13 * 4 * np.pi * R**2  # round-off of a sum of ~400


def test_scalar_field_workflow(grid, tmp_path):
    theta, phi = grid.coordinate_arrays
    f = pde.ScalarField(grid, 1 + np.cos(theta) ** 2, label="u")
    assert f.average == pytest.approx(4 / 3, rel=1e-14)  # mean of 1 + cos^2 over sphere
    g = f.copy()
    assert g.grid == grid and g.grid is not None
    np.testing.assert_array_equal(g.data, f.data)
    h = 2 * f - g + 1.5
    np.testing.assert_allclose(h.data, f.data + 1.5)
    assert (f * f).integral == pytest.approx(
        4 * np.pi * grid.radius**2 * (1 + 2 / 3 + 1 / 5), rel=1e-13
    )
    ref = f.plot(kind="image", action="none")
    assert ref is not None
    f.plot(kind="line", action="none")
    line = grid.get_line_data(f.data, extract="project_phi")
    assert line["data_y"].shape == (grid.shape[1],)
    np.testing.assert_allclose(line["data_y"], 4 / 3, rtol=1e-13)  # phi-independent
    img = grid.get_image_data(f.data)
    assert img["data"].shape == (grid.shape[1], grid.shape[0])
    matplotlib.pyplot.close("all")


def test_pickle_expression_and_resample(grid, rng):
    import pickle

    f = pde.ScalarField.from_expression(grid, "cos(theta)**2 + sin(theta) * cos(phi)")
    theta, phi = grid.coordinate_arrays
    np.testing.assert_allclose(f.data, np.cos(theta) ** 2 + np.sin(theta) * np.cos(phi))
    g = pickle.loads(pickle.dumps(f))
    assert g.grid == grid
    np.testing.assert_array_equal(g.data, f.data)
    sht = pickle.loads(pickle.dumps(grid.sht))
    assert sht.same_grid(grid.sht) and sht.lmax == grid.lmax
    # spectral resampling to a finer grid is exact for band-limited data
    fine = SphereSurfaceGrid(grid.radius, 20)
    ft, fp = fine.coordinate_arrays
    np.testing.assert_allclose(
        grid.resample(f.data, fine), np.cos(ft) ** 2 + np.sin(ft) * np.cos(fp), atol=1e-13
    )


def test_grid_state_and_storage(grid, tmp_path):
    assert pde.grids.base.GridBase.from_state(grid.state_serialized) == grid
    assert grid.copy() == grid
    assert grid != SphereSurfaceGrid(2 * grid.radius, grid.lmax)
    assert grid != SphereSurfaceGrid(grid.radius, grid.lmax - 1, nlat=14, nphi=26)
    theta, phi = grid.coordinate_arrays
    f = pde.ScalarField(grid, real_ylm(3, 1, theta, phi))

    mem = pde.MemoryStorage()
    mem.start_writing(f)
    mem.append(f, 0.0)
    mem.append(2 * f, 1.0)
    mem.end_writing()
    np.testing.assert_array_equal(mem[1].data, 2 * f.data)
    assert mem[1].grid == grid

    pytest.importorskip("h5py")
    path = tmp_path / "sphere.hdf5"
    storage = pde.FileStorage(path)
    storage.start_writing(f)
    storage.append(f, 0.0)
    storage.append(3 * f, 0.5)
    storage.end_writing()
    storage.close()
    back = pde.FileStorage(path, write_mode="read_only")
    assert len(back) == 2
    assert back.grid == grid and isinstance(back.grid, SphereSurfaceGrid)
    np.testing.assert_array_equal(back[1].data, 3 * f.data)
    assert back.times[1] == 0.5
    back.close()


class _HeatPDE(pde.PDEBase):
    """du/dt = Lap u on the sphere, with the spectral Laplace-Beltrami operator."""

    def evolution_rate(self, state, t=0):
        return state.laplace(bc=None, backend="numpy")


def test_heat_equation_decay_with_tracker(grid):
    l, m = 2, 1
    theta, phi = grid.coordinate_arrays
    y = real_ylm(l, m, theta, phi)
    state = pde.ScalarField(grid, y)
    rate = l * (l + 1) / grid.radius**2
    dt, t_end = 1e-3, 0.5
    amplitudes = []

    def record(field, t):
        amplitudes.append((t, (field.data * y).sum() / (y * y).sum()))

    tracker = pde.CallbackTracker(record, interrupts=0.1)
    data = pde.DataTracker(lambda f: f.integral, interrupts=0.1)
    _HeatPDE().solve(
        state,
        t_range=t_end,
        dt=dt,
        solver="euler",
        adaptive=False,
        backend="numpy",
        tracker=[tracker, data],
    )
    times, amps = np.array(amplitudes).T
    assert times[-1] == pytest.approx(t_end)
    steps = np.rint(times / dt)
    # the spectral operator is exact, so explicit Euler multiplies the mode by exactly
    # (1 - rate dt) per step: only round-off (1e-12) separates the two
    np.testing.assert_allclose(amps, (1 - rate * dt) ** steps, rtol=1e-12)
    # against the exact exp(-rate t): Euler's global error rate^2 t dt / 2 <= 1e-4 here,
    # so 2e-4 relative bounds it
    np.testing.assert_allclose(amps, np.exp(-rate * times), rtol=2e-4)
    # the integral of a Y_lm with l > 0 stays zero
    assert np.abs(data.data).max() < 1e-12 * grid.volume


def test_pypde_diffusion_pde_agrees(grid):
    """py-pde's own DiffusionPDE on this grid equals the hand-written heat equation."""
    theta, phi = grid.coordinate_arrays
    state = pde.ScalarField(grid, real_ylm(3, 2, theta, phi) + 0.5 * np.cos(theta))
    kwargs = {"t_range": 0.2, "dt": 1e-3, "solver": "euler", "adaptive": False}
    ours = _HeatPDE().solve(state.copy(), backend="numpy", tracker=None, **kwargs)
    theirs = pde.DiffusionPDE(diffusivity=1.0).solve(
        state.copy(), backend="numpy", tracker=None, **kwargs
    )
    # same operator, same steps: identical up to round-off
    np.testing.assert_allclose(theirs.data, ours.data, rtol=0, atol=1e-13)


def test_vector_plot(grid):
    theta, phi = grid.coordinate_arrays
    u = pde.ScalarField(grid, real_ylm(3, 2, theta, phi))
    grad = u.gradient(bc=None, backend="numpy")
    data = grid.get_vector_data(grad.data)
    assert data["data_x"].shape == (grid.shape[1], grid.shape[0])
    grad.plot(kind="quiver", action="none")
    matplotlib.pyplot.close("all")


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 20), st.integers(0, 20), st.integers(0, 2**32 - 1))
def test_resize_property(l1, l2, seed):
    """Padding then truncating is the identity; truncation keeps the low degrees."""
    small, large = min(l1, l2), max(l1, l2)
    rng = np.random.default_rng(seed)
    alm = rng.standard_normal(num_coefficients(small)) + 0j
    back = resize_coefficients(resize_coefficients(alm, small, large), large, small)
    np.testing.assert_array_equal(back, alm)


def test_interpolation():
    grid = SphereSurfaceGrid(2.0, 40)
    theta, phi = grid.coordinate_arrays
    f = pde.ScalarField(grid, real_ylm(2, 1, theta, phi))
    points = np.array([[0.7, 1.1], [1.6, 4.0], [2.4, 0.3]])
    exact = real_ylm(2, 1, points[:, 0], points[:, 1])
    # py-pde's linear interpolation: error <= h^2/8 max|f''| with h = pi/42 and
    # |f''| < 3 for this Y_21, i.e. about 2e-3; allow 3e-3
    np.testing.assert_allclose(f.interpolate(points), exact, rtol=0, atol=3e-3)
    # spectral interpolation evaluates the expansion: NUFFT accuracy 1e-13, allow 1e-11
    np.testing.assert_allclose(grid.interpolate_spectral(f.data, points), exact, rtol=0, atol=1e-11)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"radius": 0.0, "lmax": 8}, "radius"),
        ({"radius": -1.0, "lmax": 8}, "radius"),
        ({"radius": float("nan"), "lmax": 8}, "radius"),
        ({"radius": "big", "lmax": 8}, "radius"),
        ({"radius": 1.0, "lmax": -1}, "lmax"),
        ({"radius": 1.0, "lmax": 2.5}, "lmax"),
        ({"radius": 1.0, "lmax": True}, "lmax"),
        # regression: lmax 0 built a grid whose solve failed with "low must be a
        # lower-degree transform"; 10**6 raised numpy's MemoryError (3.6 TiB)
        ({"radius": 1.0, "lmax": 0}, "lmax"),
        ({"radius": 1.0, "lmax": 10**6}, "lmax"),
        ({"radius": 1.0, "lmax": 8, "nlat": 9}, "nlat"),
        ({"radius": 1.0, "lmax": 8, "nphi": 16}, "nphi"),
    ],
)
def test_grid_bad_input(kwargs, name):
    # two wordings: the grid's checks (`name = value is out of range (allowed: ...)`,
    # `name must be ... (allowed: ...)`) and the transforms' (`\`name\` must be > ...`)
    pattern = rf"(`{name}` must be .*(>|finite))|({name}( = .*)? (is out of range|must be))"
    with pytest.raises(ValueError, match=pattern):
        SphereSurfaceGrid(**kwargs)
