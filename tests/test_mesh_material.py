"""Material scenes (eta, sigma_e, c1) on surfaces: every coefficient that depends on the
curvature follows the surface's own, point by point (gamma0 and a from Table 1 at the
local curvature, b from SI Eq. 33c), and the energy stays a Lyapunov function.

Regression: a material scene on a mesh sphere of radius 40 used the planar gamma0 and a
(-0.0793, 0.01214 where the spectral sphere of R/h 40 has -0.0830, 0.01443) and its
summary predicted 'labyrinth' where the sphere's predicts 'hexagonal'."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from gsh_pypde import GSHParameters
from gsh_pypde.cli import main
from gsh_pypde.grids import Torus, basis_for_grid, grid_for_wavelength
from gsh_pypde.grids import mesh as gm
from gsh_pypde.parameters import CurvatureExpansionWarning, curvature_coefficients
from gsh_pypde.pde import GSHPDE
from gsh_pypde.tools.io import read_csv_rows
from gsh_pypde.trackers import COLUMNS
from gsh_pypde.workflows.run import RunConfig, run_scene

ETA, NU = 0.328, 0.5


def material(sigma_e: float = 1.0, **kw) -> GSHParameters:
    """The scene as a surface geometry receives it: material constants, no radius."""
    return GSHParameters.from_dimensionless(eta=ETA, nu=NU, sigma_e=sigma_e, **kw)


def sphere(R_over_h: float, sigma_e: float = 1.0) -> GSHParameters:
    """The spectral sphere's parameters (Table 1 at kappa = h / R)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CurvatureExpansionWarning)
        return GSHParameters.from_dimensionless(eta=ETA, nu=NU, R_over_h=R_over_h, sigma_e=sigma_e)


def exact_local_onset(H, K, eta=ETA, nu=NU):
    r"""gamma0 and the onset value of a from SI Eq. 33c with the critical strain solved
    exactly from the local onset condition gamma0^2 = 4 gamma2 a (SI Eq. 56) at
    Sigma_e = 0, independently of the code: gamma0 = R/6 - sqrt(eta^(4/3) + 12 P)/6 with
    P = (1-nu) R + 4 nu H^2 (SI Eq. 57 on a sphere, where R = 2/R^2, P = 2(1+nu)/R^2)."""
    R = 4 * H * H - 2 * K
    P = (1 - nu) * R + 4 * nu * H * H
    g0 = R / 6 - np.sqrt(eta ** (4 / 3) + 12 * P) / 6
    return g0, 3 * g0 * g0, R, P  # a_c = gamma0^2 / (4 gamma2), gamma2 = 1/12


@pytest.fixture(scope="module")
def mesh_sphere40():
    p = material()
    return gm.ellipsoid(40.0, 40.0, 40.0, wavelength=p.wavelength, vertices_per_wavelength=8)


def test_a_mesh_sphere_gets_the_spectral_spheres_coefficients(mesh_sphere40):
    eq = GSHPDE(material())
    got, want = eq.surface_parameters(mesh_sphere40), sphere(40.0)
    # analytic curvature at every vertex: equal up to round-off
    for key in ("gamma0", "a", "b", "c", "Gamma1", "Gamma2", "kappa", "A", "B", "wavelength"):
        assert got.to_dict()[key] == pytest.approx(want.to_dict()[key], rel=1e-12), key
    assert got.phase == want.phase == "hexagonal"
    # the equation itself: its linear part is the sphere's and nothing is left to the
    # explicit deviations; b at every vertex is Table 1's 3 (1+nu) kappa^3
    g0, g2, a = eq.linear_coefficients(mesh_sphere40)
    assert (g0, a) == pytest.approx((want.gamma0, want.a), rel=1e-12)
    tens = eq.tensors(mesh_sphere40)
    assert tens["da"] is None and tens["dgamma0"] is None
    assert np.asarray(tens["b"]) == pytest.approx(want.b, rel=1e-9)
    # the old behaviour stays available, and differs by the curvature corrections
    flat = GSHPDE(material(), local_coefficients=False)
    assert flat.linear_coefficients(mesh_sphere40)[0] == pytest.approx(material().gamma0)
    assert abs(material().gamma0 - want.gamma0) > 3e-3


def test_a_sphere_mesh_file_gets_them_from_its_fitted_curvature(tmp_path):
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    p = material()
    ico = gm.icosphere(40.0, wavelength=p.wavelength, vertices_per_wavelength=8)
    path = tmp_path / "sphere40.obj"
    meshio.write(path, meshio.Mesh(ico.vertices, [("triangle", ico.faces)]))
    grid = gm.from_file(path)
    assert grid.curvature_method == "quadric"
    got, want = GSHPDE(p).surface_parameters(grid), sphere(40.0)
    # the quadric fits' curvature is not exact: measured 6e-5 (gamma0) and 2.2e-4 (a)
    # relative here; 5e-4 keeps the digits the spectral sphere prints
    assert got.gamma0 == pytest.approx(want.gamma0, rel=5e-4)
    assert got.a == pytest.approx(want.a, rel=5e-4)
    assert f"{got.gamma0:.3g}" == f"{want.gamma0:.3g}" and f"{got.a:.4g}" == f"{want.a:.4g}"
    assert got.phase == want.phase


def test_a_spheroid_gets_the_local_values():
    """Poles (umbilic: the sphere of the local radius A^2/C), the equator (between the
    spheres of its two principal radii) and every vertex against the exact local onset
    of SI Eq. 33c, to the first order Table 1 omits."""
    A, C = 40.0, 60.0
    p0 = material(sigma_e=0.0)
    grid = gm.ellipsoid(A, A, C, wavelength=p0.wavelength, vertices_per_wavelength=8)
    tens = GSHPDE(p0).tensors(grid)
    g_loc, a_loc = tens["local"]["gamma0"], tens["local"]["a"]
    z = grid.vertices[:, 2]
    pole, equator = int(np.argmax(z)), int(np.argmin(np.abs(z)))
    at_pole = sphere(A * A / C, sigma_e=0.0)
    assert g_loc[pole] == pytest.approx(at_pole.gamma0, rel=1e-9)
    assert a_loc[pole] == pytest.approx(at_pole.a, rel=1e-9)
    k1, k2 = sphere(A, 0.0), sphere(C * C / A, 0.0)  # radii A and C^2/A at the equator
    assert k1.gamma0 < g_loc[equator] < k2.gamma0
    assert k2.a < a_loc[equator] < k1.a
    assert tens["dgamma0"] is not None and tens["da"] is not None  # varies: explicit part
    inv = grid.point_invariants()
    g_exact, a_exact, R, P = exact_local_onset(inv["H"], inv["K"])
    e23 = ETA ** (2 / 3)
    # Table 1 truncates at O(kappa^2): the first omitted terms bound the differences
    # pointwise (sqrt(1 + x) - 1 - x/2 in [-x^2/8, 0]; module docstring of the function)
    assert np.all(np.abs(g_loc - g_exact) <= 3 * P * P / ETA**2 + 1e-15)
    assert np.all(np.abs(a_loc - a_exact) <= R * P / e23 + R * R / 12 + 1e-15)
    assert np.max(np.abs(g_exact - p0.gamma0)) > 10 * np.max(np.abs(g_loc - g_exact))


def test_the_table1_formula_is_the_parameters_own():
    """One formula: GSHParameters of a sphere are curvature_coefficients at kappa^2."""
    k = 1 / 40
    co = curvature_coefficients(ETA, NU, 1.0, 0.0188, k * k)
    want = sphere(40.0)
    for key in ("gamma0", "a", "c", "Gamma2"):
        assert co[key] == pytest.approx(getattr(want, key), rel=1e-14)
    assert co["a2_tilde"] == pytest.approx(want.a2_tilde, rel=1e-14)


@pytest.mark.parametrize("surface", ["mesh spheroid", "torus"])
def test_the_energy_is_an_exact_lyapunov_function_with_local_coefficients(surface):
    """dF/dt = -int (du/dt)^2 for the semi-discrete rate (linear part of the equivalent
    sphere, local deviations explicit), on a prolate spheroid mesh and the spectral
    torus; central differences of F along the rate."""
    p = material()
    if surface == "torus":
        grid = grid_for_wavelength(Torus(80.0, 16.0), p.wavelength, points_per_wavelength=6)
    else:
        grid = gm.ellipsoid(24.0, 24.0, 48.0, wavelength=p.wavelength, vertices_per_wavelength=8)
    basis = basis_for_grid(grid)
    eq = GSHPDE(p)
    lin, nonlinear, energy = eq.linear_rates(basis), eq.make_nonlinear(basis), eq.make_energy(basis)
    tens = eq.tensors(grid)
    assert tens["dgamma0"] is not None and tens["da"] is not None
    rng = np.random.default_rng(3)
    c = basis.forward(rng.normal(size=grid.shape))
    rate = (lin * c if basis.eigenvalues is not None else lin @ c) + nonlinear(c)
    eps = 1e-5
    dF = (energy(c + eps * rate) - energy(c - eps * rate)) / (2 * eps)
    # exact up to the O(eps^2) of the central difference and round-off (measured 1e-11)
    assert dF == pytest.approx(-basis.inner(rate, rate), rel=1e-8)


def test_energy_never_rises_in_a_material_run_on_a_prolate_spheroid(tmp_path):
    """A prolate spheroid whose poles (radius 20 h) and equator (radii 30 h and 67.5 h)
    have different local coefficients, from noise into the nonlinear regime (measured:
    U = 6.2 h at t = 600; the default spheroid 24 x 48 has poles of R/h 12, outside the
    curvature expansion, where the sphere of R/h 12 itself forms dimples 12 h deep)."""
    cfg = RunConfig(
        geometry="spheroid", axes=(30.0, 45.0), eta=ETA, sigma_e=1.0, t_end=300.0,
        steady_rtol=0.0,
    )  # fmt: skip
    res = run_scene(cfg, tmp_path / "run")
    assert res.status == "finished"
    rows = read_csv_rows(tmp_path / "run" / "timeseries.csv", COLUMNS)
    energy = np.array([r["energy"] for r in rows])
    # a row at the first step past each of the 50 scheduled times (steps on a mesh are
    # not cut at them): 20 rows here, enough to see the whole descent
    assert len(energy) >= 15
    # never rises: steps are accepted only if the energy falls (the solver's energy test);
    # round-off of F (about 1e-12 of its size) is all that may show
    assert np.all(np.diff(energy) <= 1e-10 * np.max(np.abs(energy)))
    assert energy[-1] < energy[0]
    local = res.summary["model"]["surface_coefficients"]
    assert local["gamma0"]["min"] < local["gamma0"]["max"]  # poles and equator differ
    assert any("local" in t for t in res.summary["model"]["terms"])


def test_raw_coefficients_keep_their_constants_and_cannot_be_made_local(mesh_sphere40):
    raw = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5)
    eq = GSHPDE(raw)
    assert eq.local_coefficients is False and eq.surface_report(mesh_sphere40) is None
    assert eq.surface_parameters(mesh_sphere40) is raw
    assert eq.linear_coefficients(mesh_sphere40) == (raw.gamma0, raw.gamma2, raw.a)
    with pytest.raises(ValueError, match="material constants"):
        GSHPDE(raw, local_coefficients=True)


def test_cli_run_of_a_material_scene_on_a_mesh_sphere_reports_the_spheres(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["run", "--geometry", "ellipsoid", "--axes", "20", "20", "20", "--eta", "0.328"]
    argv += ["--sigma-e", "1", "--t-end", "3", "--out", str(out)]
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    got, want = summary["parameters"], sphere(20.0).to_dict()
    for key in ("gamma0", "a", "b", "kappa", "A", "B"):
        assert got[key] == pytest.approx(want[key], rel=1e-9), key
    assert got["phase"] == want["phase"] == "hexagonal"
    shares = summary["model"]["surface_coefficients"]["phase_area_shares"]
    assert shares == {"hexagonal": pytest.approx(1.0)}
    cap = capsys.readouterr()
    out = cap.out + cap.err  # the run says which coefficients it took (its log)
    assert "coefficients from the surface's curvature" in out and "R/h = 20: " in out


def test_mesh_resolution_is_held_at_the_local_wavelength():
    """A material scene's wavelength is shorter where the surface is more curved: the
    resolution reports it and warns where the mesh, sized for the planar wavelength, is
    too coarse for it (the default spheroid's poles, R/h 12: 7.4 h against 9.1 h)."""
    from gsh_pypde.geometries import make_grid

    p = material()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, _, res = make_grid(p, "ellipsoid", axes=(40.0, 40.0, 40.0))
    assert res["shortest_local_wavelength"] == pytest.approx(sphere(40.0).wavelength, rel=1e-9)
    assert res["min_vertices_per_local_wavelength"] < res["min_local_vertices_per_wavelength"]
    assert not any("local wavelength" in str(w.message) for w in caught)
    with pytest.warns(UserWarning, match="local wavelength of the surface's curvature"):
        _, _, res = make_grid(p, "spheroid")
    assert res["shortest_local_wavelength"] == pytest.approx(sphere(12.0).wavelength, rel=1e-9)


def test_a_surface_curved_below_the_film_thickness_is_refused_before_any_output(tmp_path):
    cfg = RunConfig(geometry="ellipsoid", axes=(0.8, 0.8, 0.8), eta=ETA, sigma_e=1.0, t_end=1.0)
    with pytest.raises(ValueError, match="radii of curvature below the film thickness"):
        run_scene(cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_the_spectral_torus_gets_the_local_values_in_its_saddles_too():
    """The spectral torus (Fig. S2's radii): every grid point, saddles (K < 0) included,
    against the exact local onset, and the saddle area of the report against the exact
    share 1/2 - R2 / (pi R1) of the torus."""
    R1, R2 = 80.0, 16.0
    p0 = material(sigma_e=0.0)
    grid = grid_for_wavelength(Torus(R1, R2), p0.wavelength, points_per_wavelength=6)
    eq = GSHPDE(p0)
    tens = eq.tensors(grid)
    inv = grid.point_invariants()
    g_exact, a_exact, R, P = exact_local_onset(inv["H"], inv["K"])
    e23 = ETA ** (2 / 3)
    assert np.all(np.abs(tens["local"]["gamma0"] - g_exact) <= 3 * P * P / ETA**2 + 1e-15)
    assert np.all(np.abs(tens["local"]["a"] - a_exact) <= R * P / e23 + R * R / 12 + 1e-15)
    assert np.min(inv["K"]) < 0  # the inner side is a saddle
    report = eq.surface_report(grid)
    # the indicator of K < 0 on the grid's 69 points along the tube: 1/69 of the circle
    assert report["saddle_area_share"] == pytest.approx(0.5 - R2 / (np.pi * R1), abs=0.015)
    assert report["gamma0"]["min"] < report["gamma0"]["mean"] < report["gamma0"]["max"]
