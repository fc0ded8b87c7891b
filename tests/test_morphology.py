"""Tests of gsh_pypde.morphology on synthetic fields with known morphology."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gsh_pypde.morphology import LABELS, MorphologyResult, analyze, classify

LAM = 9.0  # wavelength of the paper's scenes, about 9 h
K = 2 * np.pi / LAM
A_NN = 2 * LAM / math.sqrt(3)  # nearest-neighbour distance of the hexagonal lattice
R_SPHERE = 40.0


# ----------------------------------------------------------------------- synthetic fields
def hexagons(n=8, m=14, shape=(128, 128), A=-1.0):
    """Eq. 71 on a commensurate periodic patch Lx = n 4pi/k, Ly = m 4pi/(sqrt3 k).

    Returns u, (dx, dy), X, Y, (Lx, Ly). The patch holds 2 n m dimples.
    """
    Lx, Ly = n * 4 * np.pi / K, m * 4 * np.pi / (math.sqrt(3) * K)
    dx, dy = Lx / shape[0], Ly / shape[1]
    x = (np.arange(shape[0]) + 0.5) * dx
    y = (np.arange(shape[1]) + 0.5) * dy
    X, Y = np.meshgrid(x, y, indexing="ij")
    u = A * (np.cos(K * X) + 2 * np.cos(K * X / 2) * np.cos(math.sqrt(3) * K * Y / 2))
    return u, (dx, dy), X, Y, (Lx, Ly)


def lattice_sites(n, m):
    """Dimple centres of :func:`hexagons` (two per rectangular cell 2 lam x 2 lam/sqrt3)."""
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    a = np.column_stack([(2 * LAM * i).ravel(), (A_NN * j).ravel()])
    return np.concatenate([a, a + [LAM, A_NN / 2]])


def periodic_distance(p, q, L):
    d = np.abs(p[:, None, :] - q[None, :, :])
    d = np.minimum(d, np.asarray(L) - d)
    return np.sqrt(np.sum(d**2, axis=-1))


def swift_hohenberg(n, L, r, g, steps, rng, dt=0.25):
    """Relax du/dt = r u - (1 + Lap/k^2)^2 u - g u^2 - u^3 on a periodic n x n patch.

    First-order exponential time differencing; the state is kept in real space each
    step so that no non-Hermitian round-off can grow in the spectrum.
    """
    u = 0.1 * rng.standard_normal((n, n))
    k = 2 * np.pi * np.fft.fftfreq(n, L / n)
    kr = 2 * np.pi * np.fft.rfftfreq(n, L / n)
    lin = r - (1 - (k[:, None] ** 2 + kr[None, :] ** 2) / K**2) ** 2
    e = np.exp(lin * dt)
    phi = np.full_like(lin, dt)
    np.divide(np.expm1(lin * dt), lin, out=phi, where=np.abs(lin) > 1e-12)
    for _ in range(steps):
        nonlin = np.fft.rfft2(-g * u * u - u**3)
        u = np.fft.irfft2(e * np.fft.rfft2(u) + phi * nonlin, s=(n, n))
    return u


def random_waves(n, L, rng, sharp=3.0):
    """Labyrinth: soft sign of a random superposition of plane waves with |k| = k_c.

    The waves fill the ring of periodic modes within half a mode spacing of k_c; the
    tanh saturates them into ridges and valleys, a Gaussian of width lam/8 smooths the
    fronts.
    """
    k = 2 * np.pi * np.fft.fftfreq(n, L / n)
    kr = 2 * np.pi * np.fft.rfftfreq(n, L / n)
    kk = np.hypot(k[:, None], kr[None, :])
    ring = np.abs(kk - K) < np.pi / L
    noise = rng.standard_normal(kk.shape) + 1j * rng.standard_normal(kk.shape)
    psi = np.fft.irfft2(np.where(ring, noise, 0), s=(n, n))
    u = np.tanh(sharp * psi / psi.std())
    return np.fft.irfft2(np.fft.rfft2(u) * np.exp(-0.5 * (LAM / 8 * kk) ** 2), s=(n, n))


def sphere_grid(nlat, nphi=None, phi_offset=0.0):
    nphi = 2 * nlat if nphi is None else nphi
    theta = (np.arange(nlat) + 0.5) * np.pi / nlat
    phi = (np.arange(nphi) + phi_offset) * 2 * np.pi / nphi
    TH, PH = np.meshgrid(theta, phi, indexing="ij")
    xyz = np.stack([np.sin(TH) * np.cos(PH), np.sin(TH) * np.sin(PH), np.cos(TH)], axis=-1)
    return theta, phi, TH, PH, xyz


def icosadeltahedron(nu):
    """Unit vectors of the class-I geodesic sphere with 10 nu^2 + 2 vertices.

    Exactly 12 vertices (those of the icosahedron) have 5 neighbours, all others 6.
    """
    p = (1 + 5**0.5) / 2
    v = np.array(
        [(-1, p, 0), (1, p, 0), (-1, -p, 0), (1, -p, 0), (0, -1, p), (0, 1, p)]
        + [(0, -1, -p), (0, 1, -p), (p, 0, -1), (p, 0, 1), (-p, 0, -1), (-p, 0, 1)],
        dtype=float,
    )
    v /= np.linalg.norm(v, axis=1)[:, None]
    d = np.linalg.norm(v[:, None] - v[None], axis=-1)
    edge = d[d > 0].min()
    faces = [
        f
        for f in itertools.combinations(range(12), 3)
        if all(abs(d[a, b] - edge) < 1e-9 for a, b in itertools.combinations(f, 2))
    ]
    pts = []
    for a, b, c in faces:
        for i in range(nu + 1):
            for j in range(nu + 1 - i):
                q = (i * v[a] + j * v[b] + (nu - i - j) * v[c]) / nu
                pts.append(q / np.linalg.norm(q))
    pts = np.array(pts)
    _, idx = np.unique(np.round(pts, 9), axis=0, return_index=True)
    return pts[np.sort(idx)]


def sphere_dimples(points, xyz, width=LAM / 4):
    """u = -sum of Gaussian dimples (chord distance) of the given width."""
    u = np.zeros(xyz.shape[:2])
    for p in points:
        u -= np.exp(-np.sum((xyz - p) ** 2, axis=-1) * R_SPHERE**2 / (2 * width**2))
    return u


def sphere_random_waves(nlat, rng, sharp=3.0):
    """Labyrinth on the sphere: soft sign of random modes with l within 1 of k_c R."""
    ducc0 = pytest.importorskip("ducc0")
    nphi, lmax = 2 * nlat, nlat - 2
    ls = np.concatenate([np.arange(m, lmax + 1) for m in range(lmax + 1)])
    ms = np.concatenate([np.full(lmax + 1 - m, m) for m in range(lmax + 1)])
    lc = round(math.sqrt((K * R_SPHERE) ** 2 + 0.25) - 0.5)
    noise = rng.standard_normal(ls.size) + 1j * np.where(ms > 0, rng.standard_normal(ls.size), 0)
    alm = np.where(np.abs(ls - lc) <= 1, noise, 0)
    kw = dict(spin=0, lmax=lmax, geometry="F1")
    psi = ducc0.sht.synthesis_2d(alm=alm[None], ntheta=nlat, nphi=nphi, **kw)[0]
    u = np.tanh(sharp * psi / psi.std())
    alm = ducc0.sht.analysis_2d(map=u[None], **kw)[0]
    alm = alm * np.exp(-0.5 * ls * (ls + 1) * (LAM / 8 / R_SPHERE) ** 2)
    return ducc0.sht.synthesis_2d(alm=alm[None], ntheta=nlat, nphi=nphi, **kw)[0]


class DuckSphereGrid:
    """Stand-in for gsh_pypde.grids.sphere.SphereSurfaceGrid with a phi offset; declares
    its view as a grid class outside the package does (gsh_pypde.grids.grid_view)."""

    GRID_VIEW = "sphere"
    axes = ["theta", "phi"]

    def __init__(self, nlat, nphi, radius, phi_offset=0.0):
        theta, phi, *_ = sphere_grid(nlat, nphi, phi_offset)
        self.shape = (nlat, nphi)
        self.radius = radius
        self.axes_coords = (theta, phi)


class DuckField:
    def __init__(self, data, grid):
        self.data = data
        self.grid = grid


# ----------------------------------------------------------------------------- planar
def test_ideal_hexagons_eq71():
    n, m = 8, 14
    u, sp, _, _, L = hexagons(n, m)
    res = analyze(u, spacing=sp)
    assert res.label == "hexagonal"
    assert res.inward is True
    assert res.n_dimples == 2 * n * m  # exact lattice count
    assert res.n_bumps == 0
    assert set(res.coordination) == {6}
    assert res.n_6fold == res.n_dimples and res.fraction_6fold == 1.0
    assert res.n_5fold == res.n_7fold == res.n_other_fold == res.topological_charge == 0
    assert res.area_fraction_hexagonal == 1.0
    # commensurate modes lie exactly on |k| = k_c: exact up to round-off, far inside the
    # spectral resolution lam dk / k
    assert res.wavelength_resolution == pytest.approx(LAM * LAM / min(L))
    assert abs(res.dominant_wavelength - LAM) < 1e-9 * LAM
    # min 3A, max -3A/2 (Eq. 71). Near both kinds of extremum u = u_ext (1 - (k r)^2/4)
    # to second order, and the nearest grid point is at most r = half a cell diagonal
    # away: each extreme value, hence the amplitude, is low by at most (k r)^2/4
    # (8 % here, 8 points per wavelength), their ratio off by at most twice that
    loss = (K * math.hypot(*sp) / 2) ** 2 / 4
    assert res.asymmetry == pytest.approx(2.0, rel=2 * loss)
    assert 4.5 * (1 - loss) <= res.amplitude <= 4.5
    assert res.skewness < 0
    # every lattice site has a dimple; the 3-point parabola through a cosine dimple
    # sampled at 8 points per wavelength is off by less than a quarter cell
    d = periodic_distance(lattice_sites(n, m), np.array(res.dimple_positions), L)
    assert np.all(d.min(axis=1) < 0.25 * min(sp))


def test_scalar_field_on_periodic_cartesian_grid():
    pde = pytest.importorskip("pde")
    n, m = 6, 10
    u, sp, _, _, L = hexagons(n, m, shape=(96, 96))
    grid = pde.CartesianGrid([[-5.0, L[0] - 5.0], [2.0, L[1] + 2.0]], u.shape, periodic=True)
    field = pde.ScalarField(grid, u)
    res = analyze(field)
    assert classify(field) == res.label == "hexagonal"
    assert res.n_dimples == 2 * n * m
    # positions are reported in grid coordinates: the origin (-5, 2) is added
    p = np.array(res.dimple_positions) - [-5.0, 2.0]
    d = periodic_distance(lattice_sites(n, m), p, L)
    assert np.all(d.min(axis=1) < 0.25 * min(sp))  # parabola bias, as above
    assert analyze(u, grid=grid) == res  # array plus grid is the same input


def test_up_hexagons_are_not_inward_dimples():
    u, sp, *_ = hexagons(A=+1.0)
    res = analyze(u, spacing=sp)
    assert res.n_dimples == 0  # the honeycomb minima fail the ring test
    assert res.n_bumps == 2 * 8 * 14
    assert res.label == "hexagonal" and res.inward is False
    loss = (K * math.hypot(*sp) / 2) ** 2 / 4  # grid sampling, as for A < 0
    assert res.asymmetry == pytest.approx(0.5, rel=2 * loss)


def test_vacancies():
    n, m = 8, 14
    u, sp, X, Y, L = hexagons(n, m)
    removed = np.array([[4 * 2 * LAM, 7 * A_NN], [2 * 2 * LAM + LAM, 3 * A_NN + A_NN / 2]])
    mask = np.ones_like(u)
    for x0, y0 in removed:  # flatten the dimple smoothly within about half a spacing
        mask *= 1 - np.exp(-((np.hypot(X - x0, Y - y0) / (0.45 * A_NN)) ** 4))
    res = analyze(u * mask, spacing=sp)
    assert res.label == "hexagonal"
    assert res.n_dimples == 2 * n * m - len(removed)
    assert res.topological_charge == 0  # Euler on the torus
    coord = np.array(res.coordination)
    defects = np.array(res.dimple_positions)[coord != 6]
    # the triangulated hole of a vacancy leaves at least two of its six neighbours with
    # 5 or 7 (which ones depends on how the cocircular hole is split), and nothing else
    # in the lattice changes: every defect is a neighbour (at A_NN) of a vacancy
    d = periodic_distance(defects, removed, L)
    assert np.all(d.min(axis=1) < 1.1 * A_NN)  # 10 %: sub-grid position error
    assert np.all(np.sum(d < 1.1 * A_NN, axis=0) >= 2)
    # a vacancy covers only a hole of radius ~0.18 lam (see the docstring)
    assert res.area_fraction_hexagonal > 0.99


def test_dislocation_pair():
    """Two edge dislocations from a phase winding +-theta in two of the three modes.

    The phase sum of the three resonant modes stays zero, so the dimples survive; the
    winding is faded out near the patch boundary to keep the field periodic.
    """
    u0, sp, X, Y, (Lx, Ly) = hexagons()
    x1, x2, y0 = Lx / 2 - 2 * A_NN, Lx / 2 + 2 * A_NN, Ly / 2

    def window(s, length):
        return 0.5 * (np.tanh((s / length - 0.15) / 0.05) - np.tanh((s / length - 0.85) / 0.05))

    theta = (np.arctan2(Y - y0, X - x1) - np.arctan2(Y - y0, X - x2)) * window(X, Lx)
    theta *= window(Y, Ly)
    k1, k2 = (K, 0.0), (-K / 2, math.sqrt(3) * K / 2)
    k3 = (-k1[0] - k2[0], -k1[1] - k2[1])
    u = -(
        np.cos(k1[0] * X + k1[1] * Y + theta)
        + np.cos(k2[0] * X + k2[1] * Y - theta)
        + np.cos(k3[0] * X + k3[1] * Y)
    )
    res = analyze(u, spacing=sp)
    assert res.label == "hexagonal"
    assert (res.n_5fold, res.n_7fold, res.n_other_fold) == (2, 2, 0)
    assert res.topological_charge == 0
    coord = np.array(res.coordination)
    p = np.array(res.dimple_positions)
    for core in ([x1, y0], [x2, y0]):  # one 5-7 pair at each core
        near = np.hypot(*(p - core).T) < 1.5 * A_NN  # the pair straddles the core
        assert sorted(coord[near & (coord != 6)]) == [5, 7]


def test_straight_stripes_are_labyrinth():
    u, sp, X, Y, _ = hexagons()
    for stripes in (np.cos(K * X), np.cos(K * X / 2 + math.sqrt(3) * K * Y / 2)):
        res = analyze(stripes, spacing=sp)
        assert res.label == "labyrinth"
        assert res.n_dimples == res.n_bumps == 0
        assert res.area_fraction_labyrinth == 1.0
        assert res.asymmetry == pytest.approx(1.0, abs=0.05)  # grid sampling of the extrema
        assert abs(res.dominant_wavelength - LAM) <= res.wavelength_resolution


def test_random_wave_labyrinths(rng):
    for _ in range(3):
        u = random_waves(128, 16 * LAM, rng)
        res = analyze(u, spacing=16 * LAM / 128)
        assert res.label == "labyrinth"
        # the band of modes is one mode spacing wide around k_c
        assert abs(res.dominant_wavelength - LAM) <= res.wavelength_resolution
        assert res.asymmetry == pytest.approx(1.0, abs=0.15)  # sign-symmetric statistics


def test_swift_hohenberg_patterns(rng):
    """Relaxed Swift-Hohenberg patterns: symmetric -> labyrinth, quadratic -> hexagons."""
    L = 16 * LAM
    lab = swift_hohenberg(128, L, r=0.3, g=0.0, steps=800, rng=rng)
    res = analyze(lab, spacing=L / 128)
    assert res.label == "labyrinth"
    assert res.hexagonal_share < 0.1  # far from the 0.2 threshold
    hexa = swift_hohenberg(128, L, r=0.1, g=1.0, steps=1200, rng=rng)
    res = analyze(hexa, spacing=L / 128)
    assert res.label == "hexagonal" and res.inward is True  # g > 0 deepens u < 0
    assert res.asymmetry > 1.5  # dimples about twice as deep as the ridges are high
    # a polycrystal: mostly 6-fold, with 5-7 defects of zero total charge
    assert res.fraction_6fold > 0.7
    assert res.n_5fold > 0 and res.topological_charge == 0
    # the patch holds about (area / unit-cell area) dimples; defects and grain
    # boundaries change that by a few per cent
    assert res.n_dimples == pytest.approx(L * L / (A_NN**2 * math.sqrt(3) / 2), rel=0.1)


def test_tiny_white_noise_is_flat(rng):
    u = 1e-6 * rng.standard_normal((128, 128))
    res = analyze(u, spacing=1.0)
    assert res.label == "flat" and classify(u, spacing=1.0) == "flat"
    assert res.area_fraction_flat == 1.0 and res.n_dimples == 0
    assert classify(u, spacing=1.0, wavelength=LAM) == "flat"
    assert classify(np.zeros((32, 32)), spacing=1.0) == "flat"
    # the threshold is a knob: a tiny pattern counts once it is above it
    hexa, sp, *_ = hexagons()
    assert classify(1e-4 * hexa, spacing=sp) == "flat"  # amplitude 4.5e-4 < 1e-3 lam
    assert classify(1e-4 * hexa, spacing=sp, flat_threshold=1e-4) == "hexagonal"


@pytest.mark.parametrize("orientation", ["normal", "parallel"])
def test_hybrid_half_hexagons_half_stripes(orientation):
    u_h, sp, X, Y, (Lx, _) = hexagons(8, 14)
    delta = LAM / 2  # width of the blend between the domains
    w = 0.5 * (np.tanh((X - Lx / 4) / delta) - np.tanh((X - 3 * Lx / 4) / delta))
    stripes = np.cos(K * X) if orientation == "normal" else np.cos(K * Y)
    u = w * u_h + (1 - w) * 2.25 * stripes  # same peak-to-peak amplitude 4.5
    res = analyze(u, spacing=sp)
    assert res.label == "hybrid"
    # each of the two domain walls can shift the phase boundary by about one
    # wavelength, i.e. the fractions by lam / Lx each
    tol = 2 * LAM / Lx
    assert res.area_fraction_hexagonal == pytest.approx(0.5, abs=tol)
    assert res.area_fraction_labyrinth == pytest.approx(0.5, abs=tol)
    assert res.area_fraction_flat == 0.0


def test_localized_hexagons_in_flat_film():
    u_h, sp, X, _, (Lx, _) = hexagons(8, 14)
    w = 0.5 * (np.tanh((X - Lx / 4) / 2.0) - np.tanh((X - 3 * Lx / 4) / 2.0))
    res = analyze(w * u_h, spacing=sp)
    assert res.label == "hexagonal"  # the rule looks at the wrinkled area only
    # the local amplitude is smoothed by a Gaussian of width lam / 2, which spreads the
    # wrinkled region by up to about 2 sigma = lam beyond each of the two steps (2 h
    # wide): the flat fraction is off by at most 1.5 lam / Lx per step
    assert res.area_fraction_flat == pytest.approx(0.5, abs=3 * LAM / Lx)
    # along the envelope, dimples shallower than the depth threshold leave a wrinkled
    # fringe without lattice sites, narrower than lam / 2 per step: at most lam / Lx of
    # the area, a tenth of the wrinkled half
    assert res.area_fraction_labyrinth < LAM / Lx
    assert res.hexagonal_share > 0.9


@settings(max_examples=10, deadline=None)
@given(
    shift=st.tuples(st.integers(0, 127), st.integers(0, 127)),
    scale=st.floats(0.1, 10.0),
    offset=st.floats(-5.0, 5.0),
)
def test_invariance(shift, scale, offset):
    """Label, dimple count and defect statistics ignore translation, scale and offset."""
    u, sp, *_ = hexagons()
    ref = analyze(u, spacing=sp)
    res = analyze(scale * np.roll(u, shift, axis=(0, 1)) + offset, spacing=sp)
    assert res.label == ref.label
    assert res.n_dimples == ref.n_dimples
    assert sorted(res.coordination) == sorted(ref.coordination)
    assert res.asymmetry == pytest.approx(ref.asymmetry, rel=1e-9)  # mean is removed
    assert res.area_fraction_hexagonal == ref.area_fraction_hexagonal


# ----------------------------------------------------------------------------- sphere
def test_icosahedral_dimples_on_sphere():
    points = icosadeltahedron(5)  # 252 sites, spacing about 9.6 at R = 40
    *_, xyz = sphere_grid(128)
    u = sphere_dimples(points, xyz)
    res = analyze(u, radius=R_SPHERE)
    assert res.geometry == "sphere" and res.label == "hexagonal" and res.inward is True
    assert res.n_dimples == len(points) == 252
    assert (res.n_5fold, res.n_6fold, res.n_7fold, res.n_other_fold) == (12, 240, 0, 0)
    assert res.topological_charge == 12  # Euler: sum of (6 - n) over a sphere
    assert res.area_fraction_hexagonal == 1.0
    # lattice wavelength sqrt3/2 a with a^2 sqrt3/2 = 4 pi R^2 / N; the geodesic
    # spacing varies by about 10 % over the sphere, and l is resolved to dlam/lam ~ 1/30
    lam_lattice = math.sqrt(3) / 2 * math.sqrt(8 * np.pi * R_SPHERE**2 / (math.sqrt(3) * 252))
    assert res.dominant_wavelength == pytest.approx(lam_lattice, rel=0.05)
    # positions (theta, phi) are within a grid cell (pi/128 rad) of the sites
    th, ph = np.array(res.dimple_positions).T
    found = np.column_stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
    chord = np.linalg.norm(points[:, None] - found[None], axis=-1).min(axis=1)
    assert np.all(chord < np.pi / 128)


def test_sphere_duck_typed_grid_with_phi_offset():
    """A ScalarField-like object whose grid declares the sphere view and has a radius."""
    points = icosadeltahedron(4)
    grid = DuckSphereGrid(96, 192, R_SPHERE * 0.8, phi_offset=0.5)  # cell-centred phi
    *_, xyz = sphere_grid(96, 192, phi_offset=0.5)
    u = sphere_dimples(points, xyz, width=LAM * 0.8 / 4)  # everything scaled by 0.8
    res = analyze(DuckField(u, grid))
    assert res.label == "hexagonal" and res.n_dimples == len(points) == 162
    assert res.n_5fold == 12 and res.n_6fold == 150
    th, ph = np.array(res.dimple_positions).T
    found = np.column_stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
    chord = np.linalg.norm(points[:, None] - found[None], axis=-1).min(axis=1)
    assert np.all(chord < np.pi / 96)  # within a grid cell: the phi offset is honoured
    assert analyze(u, grid=grid) == res


def test_sphere_surface_grid_field():
    """The package's own sphere grid is recognised by its class."""
    sphere = pytest.importorskip("gsh_pypde.grids.sphere")
    pde = pytest.importorskip("pde")
    grid = sphere.SphereSurfaceGrid(R_SPHERE, 126)  # 128 x 254 points
    theta, phi = grid.axes_coords
    TH, PH = np.meshgrid(theta, phi, indexing="ij")
    xyz = np.stack([np.sin(TH) * np.cos(PH), np.sin(TH) * np.sin(PH), np.cos(TH)], axis=-1)
    field = pde.ScalarField(grid, sphere_dimples(icosadeltahedron(5), xyz))
    res = analyze(field)
    assert res.geometry == "sphere" and res.label == "hexagonal"
    assert res.n_dimples == 252 and res.n_5fold == 12 and res.n_6fold == 240


def test_sphere_labyrinths(rng):
    for _ in range(2):
        res = analyze(sphere_random_waves(128, rng), radius=R_SPHERE)
        assert res.label == "labyrinth"
        # modes l = l_c +- 1 with l_c ~ k_c R = 28: +-1 in l is about 4 % in lambda
        assert res.dominant_wavelength == pytest.approx(LAM, rel=0.06)
        if res.n_dimples >= 4:
            assert res.topological_charge == 12  # any triangulation of the sphere
    # latitude bands with a wavy phase: stripe-like everywhere but at the poles
    _, _, TH, PH, _ = sphere_grid(128)
    u = np.cos(K * R_SPHERE * (TH + 0.15 * np.sin(3 * PH) * np.sin(TH) ** 2))
    res = analyze(u, radius=R_SPHERE)
    assert res.label == "labyrinth" and res.n_dimples == 0


# ----------------------------------------------------------------------------- output
def test_to_dict_is_json():
    u, sp, *_ = hexagons()
    res = analyze(u, spacing=sp)
    d = res.to_dict()
    text = json.dumps(d, allow_nan=False)  # strict JSON: no NaN / Infinity
    back = json.loads(text)
    assert back["label"] == "hexagonal" and back["n_dimples"] == 224
    assert isinstance(back["dimple_positions"][0], list)
    assert set(d) == {f.name for f in MorphologyResult.__dataclass_fields__.values()}
    flat = analyze(np.zeros((16, 16)), spacing=1.0).to_dict()
    json.dumps(flat, allow_nan=False)
    assert flat["fraction_6fold"] is None and flat["wavelength"] is None
    with pytest.raises(AttributeError):
        res.label = "flat"  # frozen
    assert res.label in LABELS


def test_underresolved_wavelength_warns():
    u, sp, X, *_ = hexagons()
    with pytest.warns(UserWarning, match="fewer than 4 grid points"):
        analyze(np.cos(K * X), spacing=sp, wavelength=2 * sp[0])


def test_invalid_input():
    with pytest.raises(ValueError, match="2D"):
        classify(np.zeros((8, 8, 8)), spacing=1.0)
    with pytest.raises(ValueError, match="non-finite"):
        classify(np.full((8, 8), np.nan), spacing=1.0)
    with pytest.raises(ValueError, match="spacing"):
        classify(np.zeros((8, 8)))
    with pytest.raises(ValueError, match="not both"):
        classify(np.zeros((8, 8)), spacing=1.0, radius=2.0)
    with pytest.raises(ValueError, match="spacing"):
        classify(np.zeros((8, 8)), spacing=-1.0)
    with pytest.raises(ValueError, match="radius"):
        classify(np.zeros((8, 8)), radius=0.0)
    with pytest.raises(ValueError, match="wavelength"):
        classify(np.ones((8, 8)), spacing=1.0, wavelength=math.inf)
    with pytest.raises(ValueError, match="real"):
        classify(np.zeros((8, 8), dtype=complex), spacing=1.0)
    with pytest.raises(ValueError, match="small"):
        classify(np.zeros((2, 8)), spacing=1.0)
    pde = pytest.importorskip("pde")
    grid = pde.CartesianGrid([[0, 10], [0, 10]], 16, periodic=[True, False])
    with pytest.raises(ValueError, match="periodic"):
        classify(pde.ScalarField(grid))
    with pytest.raises(ValueError, match="unsupported grid"):
        classify(pde.ScalarField(pde.CylindricalSymGrid(5, [0, 5], 16)))
    with pytest.raises(ValueError, match="2D"):
        classify(pde.ScalarField(pde.PolarSymGrid(5, 16)))
    with pytest.raises(ValueError, match="2D"):
        classify(pde.ScalarField(pde.CartesianGrid([[0, 1]] * 3, 8, periodic=True)))


def test_morphology_tracker_follows_a_run():
    """Inward hexagons nucleate from noise at R/h = 80, Sigma_e = 1: the tracker's label
    sequence starts 'flat' (noise below the flat threshold) and ends 'hexagonal'."""
    import pde

    from gsh_pypde import GSHParameters
    from gsh_pypde.pde import GSHPDE
    from gsh_pypde.solvers import SpectralETDSolver
    from gsh_pypde.trackers import MorphologyTracker
    from gsh_pypde.workflows.simulate import make_grid, random_state

    p = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=1 / 80, sigma_e=0.5)
    grid, _, _ = make_grid(p, "planar", size=40)
    tracker = MorphologyTracker(
        wavelength=p.wavelength, interrupts=500.0, flat_threshold=0.05 * p.normal_form.u_star
    )
    state = random_state(grid, 1e-3, 0)
    pde.Controller(SpectralETDSolver(GSHPDE(p)), t_range=6000, tracker=[tracker]).run(state)
    assert tracker.labels[0] == "flat" and tracker.labels[-1] == "hexagonal"
    assert tracker.history[-1]["t"] == pytest.approx(6000)


# ----------------------------------------------------------------- spheroid of revolution
def _spheroid_H(A, C, t):
    """|H| of the spheroid r = A sin t, z = -C cos t (closed form of its two principal
    curvatures: C / (A sqrt(D)) along the parallels, A C / D^(3/2) along the meridians,
    D = A^2 cos^2 t + C^2 sin^2 t)."""
    D = A * A * np.cos(t) ** 2 + C * C * np.sin(t) ** 2
    return 0.5 * (C / (A * np.sqrt(D)) + A * C / D**1.5)


@pytest.mark.parametrize("A, C", [(40.0, 56.0), (56.0, 40.0)], ids=["prolate", "oblate"])
def test_spheroid_regions_are_poles_and_equator_by_curvature(A, C):
    from gsh_pypde.grids import Spheroid, SurfaceOfRevolutionGrid
    from gsh_pypde.morphology.regional import revolution_regions

    grid = SurfaceOfRevolutionGrid(Spheroid(A, C), 9, 64)
    regions = revolution_regions(grid)
    assert list(regions) == ["poles", "equator"]
    t2 = grid.axes_coords[1]
    H = _spheroid_H(A, C, t2)
    mid = 0.5 * (H.min() + H.max())
    # poles: the more curved half of a prolate spheroid, the flatter half of an oblate
    expect = H > mid if C > A else H < mid
    np.testing.assert_array_equal(regions["poles"][0], expect)
    assert np.all(regions["poles"] == ~regions["equator"])
    # a sphere of revolution is one region
    sphere = SurfaceOfRevolutionGrid(Spheroid(A, A), 9, 16)
    assert list(revolution_regions(sphere)) == ["all"]


def test_spheroid_field_is_classified_as_a_surface():
    """Regression: a spheroid of revolution got the torus' inner / outer regions
    (cos theta2 < 0) and counted every dimple twice (once on each copy of its doubled
    profile)."""
    pde = pytest.importorskip("pde")
    from gsh_pypde.grids import Spheroid, grid_for_wavelength

    A, C = 40.0, 56.0
    surface = Spheroid(A, C)
    grid = grid_for_wavelength(surface, LAM, points_per_wavelength=8)
    xyz = np.stack(grid.cartesian_coordinates(), axis=-1)
    sites = icosadeltahedron(4) * np.array([A, A, C])  # 162 sites, about 1.3 LAM apart
    u = np.zeros(grid.shape)
    for p in sites:
        u -= np.exp(-np.sum((xyz - p) ** 2, axis=-1) / (2 * (LAM / 4) ** 2))
    res = analyze(pde.ScalarField(grid, u), wavelength=LAM)
    assert res.geometry == "spheroid" and set(res.regions) == {"poles", "equator"}
    assert res.label == "hexagonal" and res.description == "poles: hexagonal, equator: hexagonal"
    assert sum(r["dimples"] for r in res.regions.values()) == len(sites)
    assert all(r["valleys"] == 0 for r in res.regions.values())
    # the regions tile the surface: their areas add up to the grid's (round-off) and to
    # the exact area up to the midpoint rule's second-order error at the poles, where the
    # area element |r| has a kink (measured 1.8e-5 at n2 = 270; bound d2^2 / 12 = 4.5e-5)
    total = sum(r["area"] for r in res.regions.values())
    assert total == pytest.approx(grid.volume, rel=1e-12)
    assert total == pytest.approx(surface.area, rel=grid.discretization[1] ** 2 / 12)
    # rings of latitude are stripes: labyrinth with stripe order in both regions
    stripes = analyze(pde.ScalarField(grid, np.cos(K * xyz[..., 2])), wavelength=LAM)
    assert stripes.label == "labyrinth"
    for region in stripes.regions.values():
        assert region["label"] == "labyrinth" and region["stripe_coherence"] > 0.99
