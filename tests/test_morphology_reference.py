"""The morphology labels on the reference fields made for them
(gsh_pypde.morphology.reference): every field gets its label and its hexagonal share
within the stated tolerance, on the plane, the sphere and an icosphere mesh; the
topological charge is 12 on every sphere-like surface."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gsh_pypde.morphology import analyze, reference
from gsh_pypde.morphology.triangulation import _hull, degrees, lawson_flips, star_coordination

LAM = 9.0
R = 40.0
#: the phase boundary of a mixture sits within about one wavelength of the blend's
#: midline (lattice sites cover one wavelength beyond the last dimple row; the blend is
#: lambda/2 wide): on the plane two walls across a patch 16 lambda long shift the share
#: by up to 2 lambda / 16 lambda; on the sphere the equator wall (2 pi R long) by up to
#: 2 pi R lambda / (4 pi R^2) = lambda / (2R)
PLANE_TOL = 2 / 16
SPHERE_TOL = LAM / (2 * R)


def _check(ref, res, tol):
    assert res.label == ref.label, res
    assert res.hexagonal_share == pytest.approx(ref.hexagonal_share, abs=tol)
    assert res.area_fraction_flat == 0.0  # every reference field is wrinkled everywhere


# ---------------------------------------------------------------------------------- plane
@pytest.mark.parametrize(
    "kind, options",
    [
        ("hexagons", {}),
        ("stripes", {}),
        ("labyrinth", {"seed": 0}),
        ("labyrinth", {"seed": 1}),
        ("labyrinth", {"seed": 2}),
        ("mixture", {}),
        ("mixture", {"hexagonal_fraction": 0.25}),
        ("mixture", {"stripe_depth": 0.3}),  # weak stripes beside deep dimples
        ("mixture", {"stripe_depth": 3.0}),  # weak dimples beside deep stripes
    ],
)
def test_planar_reference_fields(kind, options):
    ref = reference.planar_reference(kind, wavelength=LAM, **options)
    res = analyze(ref.field, wavelength=LAM)
    # labyrinths: a few stray round dimples (measured shares 0.05-0.11) must stay clear
    # of the 0.2 threshold of the label; the rest is exact or set by the walls
    _check(ref, res, 0.15 if kind == "labyrinth" else PLANE_TOL)
    if ref.n_sites is not None:
        assert res.n_dimples == ref.n_sites
    if kind == "hexagons":
        assert set(res.coordination) == {6} and res.topological_charge == 0


def test_weak_dimples_beside_deep_stripes_are_found():
    """Regression: the dimple depth test was relative to the global amplitude, so
    hexagons beside stripes three times deeper lost their dimples and the field read as
    labyrinth; relative to the local amplitude they are found."""
    ref = reference.planar_reference("mixture", wavelength=LAM, stripe_depth=3.0)
    res = analyze(ref.field, wavelength=LAM)
    assert res.label == "hybrid"
    # the hexagonal half holds 2 n m / 2 = 112 dimples; the walls take one row or two
    assert res.n_dimples >= 0.75 * 112


# --------------------------------------------------------------------------------- sphere
@pytest.mark.parametrize(
    "kind, options",
    [
        ("hexagons", {}),
        ("stripes", {}),
        ("labyrinth", {"seed": 0}),
        ("labyrinth", {"seed": 1}),
        ("mixture", {}),
        ("mixture", {"stripe_depth": 0.3}),
    ],
)
def test_sphere_reference_fields(kind, options):
    ref = reference.sphere_reference(kind, radius=R, wavelength=LAM, **options)
    res = analyze(ref.field, wavelength=LAM)
    _check(ref, res, 0.15 if kind == "labyrinth" else SPHERE_TOL)
    if res.n_dimples >= 4:
        assert res.topological_charge == 12  # Euler: any triangulation of the sphere
    if kind == "hexagons":
        assert res.n_dimples == ref.n_sites == 252
        assert (res.n_5fold, res.n_6fold, res.n_7fold, res.n_other_fold) == (12, 240, 0, 0)


# ----------------------------------------------------------------------------------- mesh
@pytest.mark.parametrize(
    "kind, options",
    [
        ("hexagons", {}),
        ("stripes", {}),
        ("labyrinth", {"seed": 0}),
        ("mixture", {}),
        ("mixture", {"stripe_depth": 0.3}),
    ],
)
def test_mesh_sphere_reference_fields(kind, options):
    """The same fields on an icosphere mesh: the lattice-site share as on the spectral
    sphere, the regional label (dimple area fraction) the expected one, charge 12."""
    ref = reference.mesh_sphere_reference(kind, radius=R, wavelength=LAM, **options)
    res = analyze(ref.field, wavelength=LAM)
    _check(ref, res, 0.15 if kind == "labyrinth" else SPHERE_TOL)
    assert res.regions["all"]["label"] == ref.label
    if res.n_dimples >= 4:
        assert res.topological_charge == res.expected_charge == 12
    if kind == "hexagons":
        assert res.n_dimples == ref.n_sites == 252
        assert (res.n_5fold, res.n_6fold, res.n_7fold, res.n_other_fold) == (12, 240, 0, 0)


def test_weak_stripes_beside_deep_dimples_on_a_mesh_are_not_hexagonal():
    """Regression: the inward level was 0.35 of the deepest dimple anywhere, so stripes
    0.3 as deep as the dimples never reached it and the surface read as hexagonal with
    dimple area fraction 1.00 (and charge 58 instead of 12)."""
    ref = reference.mesh_sphere_reference("mixture", radius=R, wavelength=LAM, stripe_depth=0.3)
    res = analyze(ref.field, wavelength=LAM)
    region = res.regions["all"]
    assert res.label == region["label"] == "hybrid"
    # stripes put 37 % of their half in valleys, ideal hexagons 18 % of theirs in
    # dimples: a half-and-half field has a dimple share of about 0.18 / (0.18 + 0.37) =
    # 0.33 of its inward area (measured 0.44: near the wall the weak stripes are cut at
    # the dimples' level); clear of 1.00 and of the labyrinth threshold 0.3
    assert 0.3 < region["dimple_area_fraction"] < 0.6
    assert res.topological_charge == 12


def test_rounded_cube_stripes_on_faces_are_not_hexagonal():
    """Regression (the rounded cube read 'hexagonal, dimple fraction 1.00'): weak
    stripes on the flat faces beside deep dimples on the curved edges and corners make
    the flat region (low |H|) not hexagonal, the curved one hexagonal, the whole
    surface hybrid; the dimples' charge is 12 (it was 168)."""
    ref = reference.rounded_cube(30.0, wavelength=LAM)
    res = analyze(ref.field, wavelength=LAM)
    assert res.label == "hybrid"
    assert res.regions["high |H|"]["label"] == "hexagonal"
    assert res.regions["low |H|"]["label"] != "hexagonal"
    assert res.regions["low |H|"]["dimple_area_fraction"] < 0.9
    assert res.topological_charge == res.expected_charge == 12
    # the faces' stripes are labyrinth in the lattice-site measure as well: the low-|H|
    # region is only partly hexagonal (its rim holds dimples), the high one mostly
    assert res.regions["low |H|"]["hexagonal_share"] < 0.8
    assert res.regions["high |H|"]["hexagonal_share"] > 0.8


# -------------------------------------------------------------------------- triangulation
def test_triangulation_of_an_elongated_surface_is_delaunay_with_charge_12(rng):
    """Random points on an ellipsoid 4 : 1 : 1 (star-shaped about its centre): the
    radially projected hull is a triangulation (charge 12) but not Delaunay on the
    surface; after the flips every edge is (opposite angles sum to at most pi), the
    charge is still 12, and the flips changed neighbours."""
    axes = np.array([40.0, 10.0, 10.0])
    q = rng.standard_normal((400, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    x = q / np.sqrt(np.sum((q / axes) ** 2, axis=1))[:, None]  # radial projection
    tri0 = _hull(q)
    tri = lawson_flips(x, tri0)
    assert np.sum(6 - degrees(tri0, len(x))) == np.sum(6 - degrees(tri, len(x))) == 12
    assert not np.array_equal(np.sort(tri0, axis=1), np.sort(tri, axis=1))
    # every edge Delaunay in the chord geometry: angles opposite each interior edge
    worst = 0.0
    edges: dict[tuple[int, int], list[float]] = {}
    for a, b, c in tri:
        for i, j, k in ((a, b, c), (b, c, a), (c, a, b)):
            u, v = x[i] - x[k], x[j] - x[k]
            ang = math.acos(np.clip(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)), -1, 1))
            edges.setdefault((min(i, j), max(i, j)), []).append(ang)
    assert all(len(v) == 2 for v in edges.values())  # a closed triangulation
    worst = max(sum(v) for v in edges.values())
    assert worst <= math.pi + 1e-6  # the flip tolerance, and round-off of acos
    np.testing.assert_array_equal(star_coordination(x, np.zeros(3)), degrees(tri, len(x)))


def test_reference_input_is_checked():
    with pytest.raises(ValueError, match="kind"):
        reference.planar_reference("squares")
    with pytest.raises(ValueError, match="stripe_depth"):
        reference.sphere_reference("mixture", stripe_depth=-1.0)
    with pytest.raises(ValueError, match="wavelength"):
        reference.mesh_sphere_reference("hexagons", wavelength=0.0)


@pytest.mark.slow
def test_simulated_hexagons_on_a_mesh_sphere_have_charge_12():
    """Regression: inward hexagons grown from noise on an icosphere mesh (R = 40 h,
    eta 0.328, Sigma_e 1, to t = 5000; about a minute) had charge 18 (measured), as the
    geodesic Voronoi cells, grown at most one wavelength, left the sites round a gap
    without their neighbours across it; the triangulation of the dimples gives 12."""
    from gsh_pypde.workflows.run import RunConfig, run_scene

    config = RunConfig(geometry="ellipsoid", axes=(40.0, 40.0, 40.0), eta=0.328,
                       sigma_e=1.0, t_end=5000.0)  # fmt: skip
    morph = run_scene(config).summary["morphology"]
    assert morph["label"] == "hexagonal" and morph["n_dimples"] > 200  # about 250 sites
    assert morph["topological_charge"] == morph["expected_charge"] == 12
    # a coarsening lattice, mostly 6-fold (measured 0.75, with 37 five-fold and 25
    # seven-fold dimples at t = 5000)
    assert morph["fraction_6fold"] > 0.6


def test_flat_field_on_a_mesh():
    """Below the flat threshold a mesh field is flat, all of it (the lattice-site
    fractions too): a pattern 1e-4 as deep as the reference hexagons."""
    ref = reference.mesh_sphere_reference("hexagons", radius=20.0, wavelength=LAM)
    res = analyze(ref.field * 1e-4, wavelength=LAM)
    assert res.label == "flat" and res.n_dimples == 0
    assert res.area_fraction_flat == 1.0 and res.hexagonal_share == 0.0
