"""The amplitude U = max u - min u of the band-limited field, not of its samples.

Exact references: a Fourier mode (U = twice its amplitude wherever the samples fall),
spherical harmonics (their extremes from scipy's ``sph_harm_y`` and Legendre
polynomials, maximised independently), and a GSH stripe solution whose samples miss
its crests by a known offset.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pde
import pytest
from scipy import optimize, special

from gsh_pypde import GSHParameters, field_extrema
from gsh_pypde.grids import (
    FourierBasis,
    SphereSurfaceGrid,
    SurfaceOfRevolutionGrid,
    Torus,
    basis_for_grid,
    icosphere,
)
from gsh_pypde.solvers.steady import ParameterFamily, SteadyProblem, newton
from gsh_pypde.workflows.continuation import make_cell, pattern_guess


# ---------------------------------------------------------------------- Fourier
@pytest.mark.parametrize(
    ("shape", "modes"),
    [((16,), (3,)), ((32, 24), (4, 3)), ((12, 12, 8), (3, 3, 2))],
)
def test_fourier_mode_off_its_samples_has_twice_its_amplitude(shape, modes):
    lengths = tuple(7.0 + 3.0 * i for i in range(len(shape)))
    basis = FourierBasis(shape, lengths)
    x = np.meshgrid(
        *[np.arange(n) * L / n for n, L in zip(shape, lengths, strict=True)], indexing="ij"
    )
    phase = sum(2 * np.pi * m * xi / L for m, xi, L in zip(modes, x, lengths, strict=True))
    amp, mean = 1.7, 0.3
    # the sample phases are multiples of 2 pi/16 or coarser: offset by 0.123 rad, none
    # is closer than 0.07 rad to a crest or a trough
    u = mean + amp * np.cos(phase + 0.123)
    assert np.ptp(u) < 2 * amp * (1 - 1e-3)  # the samples do miss the extremes
    u_min, u_max = basis.extrema(basis.forward(u))
    # round-off of sums over the modes and of the FFT: 1e-10 is the bound
    assert u_max - u_min == pytest.approx(2 * amp, abs=1e-10)
    assert u_max == pytest.approx(mean + amp, abs=1e-10)
    assert u_min == pytest.approx(mean - amp, abs=1e-10)


def test_fourier_extrema_of_a_mixture_match_an_independent_maximisation():
    """Two incommensurate-looking modes of a line: the maximum from a dense scan
    polished by scipy's bounded scalar optimiser on the same trigonometric series."""
    n, L = 16, 10.0
    basis = FourierBasis((n,), (L,))

    def f(x):
        return np.sin(2 * np.pi * 3 * x / L + 0.1) + 0.5 * np.cos(2 * np.pi * x / L)

    u_min, u_max = basis.extrema(basis.forward(f(np.arange(n) * L / n)))
    xs = np.linspace(0, L, 4001)
    ref = []
    for sign in (1.0, -1.0):
        x0 = xs[np.argmax(sign * f(xs))]
        r = optimize.minimize_scalar(
            lambda x, s=sign: -s * f(x),
            bounds=(x0 - 0.01, x0 + 0.01),
            method="bounded",
            options={"xatol": 1e-12},
        )
        ref.append(sign * -r.fun)
    # the optimiser's x to 1e-12 gives the value to ~1e-20: 1e-12 covers round-off
    assert u_max == pytest.approx(ref[0], abs=1e-12)
    assert u_min == pytest.approx(ref[1], abs=1e-12)


def test_field_extrema_of_fields():
    """On a periodic patch the band-limited extremes; on a grid without a spectral
    basis (non-periodic) and for non-finite data the sample extremes."""
    grid = pde.CartesianGrid([[0, 8.0], [0, 6.0]], [16, 12], periodic=True)
    x, y = grid.cell_coords[..., 0], grid.cell_coords[..., 1]
    field = pde.ScalarField(grid, 2.0 * np.cos(2 * np.pi * (x / 8.0 + y / 6.0)))
    # cell-centred coordinates: the crests fall between samples
    assert np.ptp(field.data) < 4.0 * (1 - 1e-3)
    lo, hi = field_extrema(field)
    assert (lo, hi) == pytest.approx((-2.0, 2.0), abs=1e-10)  # round-off
    open_grid = pde.CartesianGrid([[0, 8.0], [0, 6.0]], [16, 12], periodic=False)
    data = field.data.copy()
    assert field_extrema(pde.ScalarField(open_grid, data)) == (data.min(), data.max())
    data[0, 0] = np.nan
    with np.errstate(invalid="ignore"):
        lo, hi = field_extrema(pde.ScalarField(grid, data))
    assert math.isnan(lo) and math.isnan(hi)


# ---------------------------------------------------------------------- sphere
#: accuracy stated in SphereBasis.extrema (ducc0's point evaluation is asked for 1e-13
#: relative to the coefficients; the Newton iterations on its differences reach 1e-12)
SPHERE_RTOL = 1e-11


@pytest.mark.parametrize("ell", [5, 12, 20])
def test_sphere_zonal_harmonic_extrema(ell):
    """Y_l0: maximum sqrt((2l + 1)/4 pi) at the pole (not a grid point of the
    cell-centred state grid); minimum at the south pole for odd l, else at the lowest
    interior minimum of P_l, found by scipy's scalar optimiser."""
    grid = SphereSurfaceGrid(radius=10.0, lmax=31)
    basis = basis_for_grid(grid)
    c = basis.sht.zeros()
    c[basis.sht.index(ell, 0)] = 1.0
    norm = math.sqrt((2 * ell + 1) / (4 * math.pi))
    xs = np.linspace(-1, 1, 20001)
    x0 = xs[np.argmin(special.eval_legendre(ell, xs))]
    r = optimize.minimize_scalar(
        lambda t: special.eval_legendre(ell, t),
        bounds=(max(x0 - 1e-3, -1.0), min(x0 + 1e-3, 1.0)),
        method="bounded",
        options={"xatol": 1e-13},
    )
    ref_min = norm * min(float(r.fun), float(special.eval_legendre(ell, -1.0)))
    u_min, u_max = basis.extrema(c)
    u = basis.backward(c)
    assert u.max() < norm * (1 - 1e-3)  # the samples miss the pole
    assert u_max == pytest.approx(norm, rel=SPHERE_RTOL)
    assert u_min == pytest.approx(ref_min, rel=SPHERE_RTOL)


def test_sphere_sectoral_harmonic_between_rings_and_meridians():
    """2 Re(a Y_ll): extremes 2|a| |Y_ll(pi/2, 0)| on the equator (no ring of the even
    state grid), at longitudes the phase of a puts between the grid's meridians."""
    ell = 9
    grid = SphereSurfaceGrid(radius=3.0, lmax=24)
    basis = basis_for_grid(grid)
    c = basis.sht.zeros()
    a = 0.4 * np.exp(0.37j)
    c[basis.sht.index(ell, ell)] = a
    ref = 2 * abs(a) * abs(complex(special.sph_harm_y(ell, ell, np.pi / 2, 0.0)))
    assert np.ptp(basis.backward(c)) < 2 * ref * (1 - 1e-3)
    u_min, u_max = basis.extrema(c)
    assert u_max == pytest.approx(ref, rel=SPHERE_RTOL)
    assert u_min == pytest.approx(-ref, rel=SPHERE_RTOL)


# ---------------------------------------------------------------------- GSH stripes
def _stripes(ppw, sigma_e=10.0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        params = GSHParameters.from_dimensionless(eta=0.328, R_over_h=400, sigma_e=sigma_e)
    grid = make_cell(params, "stripe", ppw=ppw)
    basis = basis_for_grid(grid)
    problem = SteadyProblem(basis, ParameterFamily.sigma_e(params))
    y0 = problem.space.pack(basis.forward(pattern_guess("stripes", grid, params)))
    res = newton(problem, y0, sigma_e)
    assert res.converged
    return params, basis, problem.space.unpack(res.y)


def _shifted(basis, c, s):
    """Coefficients of u(x - s) on a line."""
    k = 2 * np.pi * np.arange(c.size) / basis.lengths[0]
    return c * np.exp(-1j * k * s)


def test_stripes_sampled_off_their_crests():
    """GSH stripes (R/h 400, Sigma_e 10) at 8 points per wavelength with their crests
    lambda/48 from a sample: the samples give 0.9914 of U (cos(2 pi/48) for the
    fundamental, the harmonics change it by about 1e-3); the refined U is the same at
    every phase and converges with resolution, the sample U only like ppw^-2."""
    params, basis, c = _stripes(8)
    lam = params.wavelength
    h = lam / 8
    # the even guess cos(k x) on cell-centred x keeps its crest at cell coordinate 0,
    # which is -h/2 in the basis' sample coordinates
    c48 = _shifted(basis, c, h / 2 + lam / 48)
    lo, hi = basis.extrema(c48)
    refined = hi - lo
    assert refined == pytest.approx(np.subtract(*basis.extrema(c)[::-1]), rel=1e-12)
    ratio = np.ptp(basis.backward(c48)) / refined
    # the harmonics (|c3|/|c1| = 0.018 here) move the ratio off cos(2 pi/48) by 1.2e-3
    assert ratio == pytest.approx(math.cos(2 * math.pi / 48), abs=2.5e-3)
    assert 1 / ratio - 1 == pytest.approx(0.009, abs=0.003)  # "about 0.9 % low"
    deficits, Us = [], []
    for ppw in (8, 16, 32):
        _, b, cc = _stripes(ppw)
        lo, hi = b.extrema(cc)
        Us.append(hi - lo)
        deficits.append(1 - np.ptp(b.backward(cc)) / (hi - lo))  # crest h/2 off samples
    # refined U: the discretisation error of the 8-point solution (1.1e-4 measured)
    assert Us[0] == pytest.approx(Us[2], rel=3e-4)
    assert Us[1] == pytest.approx(Us[2], rel=1e-8)  # 16 points: converged (3e-9)
    # the sample deficit 1 - cos(pi/ppw) (6.6, 1.7, 0.41 %): second order
    assert deficits[0] / deficits[1] == pytest.approx(4.0, rel=0.05)
    assert deficits[1] / deficits[2] == pytest.approx(4.0, rel=0.05)


def test_bases_without_an_interpolant_report_their_samples(rng):
    """Meshes (P1: linear on each face, the vertex values are the extremes) and surfaces
    of revolution keep the extremes of the grid values, exactly."""
    mesh = icosphere(5.0, 2)
    torus = SurfaceOfRevolutionGrid(Torus(10.0, 3.0), 9, 15)
    for grid in (mesh, torus):
        data = rng.standard_normal(grid.shape)
        assert field_extrema(pde.ScalarField(grid, data)) == (data.min(), data.max())
