"""Figures: the paper's colours, projector resolution, titles and units, and what the
rendered views show (checked against closed forms: areas, surface points, exact fields)."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pde
import pytest
from matplotlib import colors
from matplotlib.image import imread

from gsh_pypde import GSHParameters, plotting
from gsh_pypde.grids import (
    GRID_VIEWS,
    Sphere,
    SphereSurfaceGrid,
    Spheroid,
    Torus,
    grid_view,
    icosphere,
)
from gsh_pypde.grids.revolution import SurfaceOfRevolutionGrid
from gsh_pypde.plotting import surfaces
from gsh_pypde.plotting.frames import FrameRenderer
from gsh_pypde.rendering import (
    AMBIENT,
    GlobeView,
    MollweideMap,
    RevolutionView,
    TorusView,
    mollweide_forward,
)
from gsh_pypde.tools.io import write_figure

CMAP = matplotlib.colormaps[plotting.WRINKLE_CMAP]
SCENE = GSHParameters.from_dimensionless(eta=0.328, kappa=1 / 40, sigma_e=1.0)


def _sphere_field(lmax: int = 16) -> pde.ScalarField:
    grid = SphereSurfaceGrid(radius=40.0, lmax=lmax)
    theta, phi = np.meshgrid(*grid.axes_coords, indexing="ij")
    # a band-limited field with unequal extremes: -2.5 (south pole) and 1.5
    return pde.ScalarField(grid, 2.0 * np.cos(theta) - 0.5)


def _torus_field(n1: int = 63, n2: int = 21) -> pde.ScalarField:
    grid = SurfaceOfRevolutionGrid(Torus(80.0, 16.0), n1, n2)
    _, _, z = grid.cartesian_coordinates()
    return pde.ScalarField(grid, z / 16.0)  # = sin(theta2)


def test_inward_is_red_outward_is_blue():
    r, g, b, _ = CMAP(0.0)  # most negative u
    assert r > b
    r, g, b, _ = CMAP(1.0)  # most positive u
    assert b > r


def test_scene_titles_name_the_scene():
    title = plotting.scene_title(SCENE)
    assert r"$\eta = 3E_s/E_f$ = 0.328" in title
    assert "$R/h$ = 40" in title and r"$\Sigma_e$ = 1" in title
    raw = plotting.scene_title({"gamma0": -0.08, "a": 0.0151, "c": 0.0095, "radius": 80})
    assert raw == r"$\gamma_0$ = -0.08, $a$ = 0.0151, $c$ = 0.0095, $R/h$ = 80"
    planar = plotting.scene_title(GSHParameters.from_dimensionless(eta=0.5, sigma_e=0.2))
    assert "planar film" in planar


def test_sphere_run_figure_is_projector_ready(tmp_path):
    state = _sphere_field()
    fig = plotting.plot_run(state, title="t = 10, U = max u - min u = 4 h", scene=SCENE)
    assert fig.dpi == plotting.FIGURE_DPI == 200
    np.testing.assert_allclose(fig.get_size_inches() * fig.dpi, (2000, 880))  # 10 x 4.4 in
    suptitle = fig.get_suptitle()
    assert suptitle.splitlines() == [plotting.scene_title(SCENE), "t = 10, U = max u - min u = 4 h"]
    globe_ax, map_ax, cbar_ax = fig.axes
    (globe,) = globe_ax.get_images()
    rgba = globe.get_array()
    assert rgba.shape == (plotting.GLOBE_NPIX, plotting.GLOBE_NPIX, 4)
    assert rgba[0, 0, 3] == 0 and rgba[400, 400, 3] == 1  # transparent corner, opaque disk
    assert map_ax.get_xlabel().startswith(r"longitude $\varphi$ [deg]")
    assert map_ax.get_ylabel() == r"latitude $90° - \theta$ [deg]"
    assert [t.get_text() for t in map_ax.get_yticklabels()] == ["-60", "-30", "0", "30", "60"]
    assert cbar_ax.get_ylabel() == plotting.U_LABEL
    # symmetric colour limits: +-max|u| of the grid data (white is the undeformed film)
    vmax = np.abs(state.data).max()
    assert vmax > 2.4  # u = -2.5 at the south pole, the grid's last ring is close to it
    assert cbar_ax.get_ylim() == pytest.approx((-vmax, vmax), rel=1e-12)
    path = tmp_path / "field.png"
    write_figure(fig, path)
    height, width, _ = imread(path).shape
    # saved at the figure's 200 dpi; bbox "tight" trims only the white margins
    assert width >= 1800 and height >= 700


def test_large_sphere_run_figure_adds_a_zoom_at_the_equator():
    """Above 100 wavelengths around the equator (R/h 1000 has 700: its whole-sphere
    views were a uniform grey) the run figure adds a window of 16 wavelengths about the
    equator at longitude 180 deg, drawn from the grid's samples on the shared colour
    scale, north up and east to the right; below it, the figure keeps its two views.
    The field: stripes cos(2 pi x / lambda) along the equator (x = R (phi - pi)) plus a
    bump at 4 wavelengths east and 5 north, which must land in the window's upper
    right, at its place on the axes (within a grid spacing)."""
    grid = SphereSurfaceGrid(radius=40.0, lmax=160)
    theta, phi = np.meshgrid(*grid.axes_coords, indexing="ij")
    lam = 2.0  # 2 pi 40 / 2 = 126 wavelengths around
    x, y = 40.0 * (phi - np.pi), 40.0 * (0.5 * np.pi - theta)
    bump = 5.0 * np.exp(-((x - 4 * lam) ** 2 + (y - 5 * lam) ** 2) / 2.0)
    state = pde.ScalarField(grid, np.cos(2 * np.pi * x / lam) + bump)
    fig = plotting.plot_run(state, title="t = 1", scene={"wavelength": lam})
    globe_ax, map_ax, zoom_ax, cbar_ax = fig.axes
    (image,) = zoom_ax.get_images()
    x0, x1, y0, y1 = image.get_extent()
    dx, dy = 2 * np.pi * 40 / grid.shape[1], np.pi * 40 / grid.shape[0]  # grid spacings
    assert x1 - x0 == pytest.approx(16 * lam, abs=2 * dx)
    assert y1 - y0 == pytest.approx(16 * lam, abs=2 * dy)  # y1 > y0: the top is north
    u = np.asarray(image.get_array())
    row, col = np.unravel_index(np.argmax(u), u.shape)
    rows, cols = u.shape
    origin_upper = image.origin == "upper"
    y_at = y1 - (y1 - y0) * row / (rows - 1) if origin_upper else y0 + (y1 - y0) * row / (rows - 1)
    x_at = x0 + (x1 - x0) * col / (cols - 1)
    assert (x_at, y_at) == (pytest.approx(4 * lam, abs=dx), pytest.approx(5 * lam, abs=dy))
    middle = np.argmin(
        np.abs(np.linspace(y1, y0, rows) if origin_upper else np.linspace(y0, y1, rows))
    )
    xs = np.linspace(x0, x1, cols)
    stripes = np.cos(2 * np.pi * xs / lam)  # the bump is 10 lambda away: exp(-100)
    np.testing.assert_allclose(u[middle], stripes, atol=0.05)  # the row nearest y = 0
    assert image.norm.vmax == pytest.approx(np.abs(state.data).max())
    assert zoom_ax.get_xlabel() == "x / h (along the equator)"
    (outline,) = [ln for ln in map_ax.get_lines() if ln.get_label() == "zoom window"]
    half = 8 * lam / 40.0  # radians
    x_edge, _ = mollweide_forward(np.array([0.0]), np.array([half]))
    assert outline.get_xdata().max() == pytest.approx(x_edge[0], rel=1e-12)
    assert outline.get_ydata().max() == pytest.approx(mollweide_forward(half, 0.0)[1])
    small = plotting.plot_run(state, title="t = 1", scene={"wavelength": 4 * lam})  # 31 around
    assert len(small.axes) == 3


@pytest.mark.parametrize("size", [0.5, 0.0, -5.0, float("nan"), "10", 1e4])
def test_sphere_zoom_refuses_windows_off_the_grid(size):
    """A window under four grid spacings, beyond half the circumference or not a number
    is refused naming ``size`` and its range; a field off the sphere names its grid."""
    grid = SphereSurfaceGrid(radius=40.0, lmax=32)
    field = pde.ScalarField(grid, 1.0)
    with pytest.raises(ValueError, match=r"size\b.*allowed: 14.78\d* <= size <= 125.66\d*"):
        plotting.plot_sphere_zoom(field, size)
    planar = pde.ScalarField(pde.CartesianGrid([[0, 10], [0, 10]], 8, periodic=True), 1.0)
    with pytest.raises(ValueError, match="sphere field is needed, got one on CartesianGrid"):
        plotting.plot_sphere_zoom(planar, 20.0)


def test_globe_view_is_shaded_and_antialiased_without_dark_rim():
    grid = SphereSurfaceGrid(radius=40.0, lmax=8)
    view = GlobeView(grid, npix=64)
    white = view.rgba(np.zeros(grid.shape), colors.Normalize(-1, 1), CMAP)
    drawn = white[..., 3] > 0
    lum = white[..., :3].mean(axis=-1)
    # shading only scales colours down to AMBIENT (no black specks anywhere on the disk)
    assert lum[drawn].min() >= AMBIENT * min(CMAP(0.5)[:3]) - 1e-12
    # the lit upper left is brighter than the lower right limb
    assert lum[16, 16] > lum[48, 48] + 0.1
    partial = (white[..., 3] > 0) & (white[..., 3] < 1)
    assert partial.sum() > 50  # the rim is antialiased by coverage
    assert white[0, 0, 3] == 0 and white[32, 32, 3] == 1


def test_mollweide_map_is_equal_area_and_inverts_the_forward_map():
    view = MollweideMap(SphereSurfaceGrid(radius=1.0, lmax=4), width=720)
    lat = 90 - np.degrees(view._points[:, 0])
    weights = view.alpha[view._drawn]  # coverage of each drawn pixel
    for lo, hi in ((-90, -60), (-30, 0), (0, 30), (60, 90), (10, 50)):
        share = weights[(lat >= lo) & (lat < hi)].sum() / weights.sum()
        exact = (math.sin(math.radians(hi)) - math.sin(math.radians(lo))) / 2
        # pixel quantisation at 720 x 360: about one row of pixels per band edge
        assert share == pytest.approx(exact, abs=4e-3), (lo, hi)
    la = np.radians(np.linspace(-89, 89, 41))
    lo_ = np.radians(np.linspace(-179, 179, 41))
    x, y = mollweide_forward(la, lo_)
    la2, lo2 = MollweideMap.inverse(x, y)
    np.testing.assert_allclose(la2, la, atol=1e-10)  # Newton to 1e-14 in t
    np.testing.assert_allclose(lo2, lo_, atol=1e-9)


def test_sphere_map_from_arrays_and_its_errors():
    th = (np.arange(16) + 0.5) * np.pi / 16
    ph = np.arange(32) * 2 * np.pi / 32
    u = np.cos(3 * th)[:, None] * np.sin(2 * ph)[None, :]
    fig = plotting.plot_sphere_map(theta=th, phi=ph, data=u, projection="latlon", width=64)
    (img,) = fig.axes[0].get_images()
    assert img.norm.vmin == pytest.approx(-np.abs(u).max())  # symmetric about u = 0
    assert fig.axes[0].get_xlabel() == r"longitude $\varphi$ [deg]"
    with pytest.raises(ValueError, match="does not match"):
        plotting.plot_sphere_map(theta=th, phi=ph, data=u.T)
    with pytest.raises(ValueError, match="projection"):
        plotting.plot_sphere_map(theta=th, phi=ph, data=u, projection="mercator")
    fig3 = plotting.new_figure(4, 4)
    with pytest.raises(ValueError, match="2D Axes"):
        plotting.plot_sphere_3d(theta=th, phi=ph, data=u, ax=fig3.add_subplot(projection="3d"))


def test_torus_view_shows_the_surface(monkeypatch):
    monkeypatch.setattr(surfaces, "REVOLUTION_NPIX", 240)  # the default 760 takes ~3 s to trace
    field = _torus_field()
    grid = field.grid
    top = TorusView(grid, npix=200, elev=90.0, supersample=2)
    # seen from above, the torus covers the annulus R1 - R2 < r < R1 + R2
    x0, x1, y0, y1 = top.extent
    pixel_area = (x1 - x0) * (y1 - y0) / (top.npix * top.height)
    covered = top._pool(top.hit.astype(float)).sum() * pixel_area
    assert covered == pytest.approx(4 * np.pi * 80.0 * 16.0, rel=0.01)  # pixel edges
    # the hit points lie on the torus and the field there is sin(theta2) (exact field)
    side = TorusView(grid, npix=120)
    np.testing.assert_allclose(side._values(field.data), np.sin(side.points[:, 1]), atol=1e-6)
    fig = plotting.plot_run(field, title="t = 0", scene={"gamma0": -0.079, "a": 0.017, "c": 0.075})
    assert "torus $R_1$ = 80, $R_2$ = 16" in fig.get_suptitle()
    view_ax, map_ax, cbar_ax = fig.axes
    assert view_ax.get_images()[0].get_array().shape[1] == surfaces.REVOLUTION_NPIX
    assert map_ax.get_xlabel().startswith(r"$\theta_1$ around the axis [deg]")
    assert [t.get_text() for t in map_ax.get_yticklabels()][2] == "180 inner"
    assert map_ax.get_aspect() == pytest.approx(16.0 / 80.0)  # to scale on the tube's centre
    assert cbar_ax.get_ylabel() == plotting.U_LABEL


def test_planar_field():
    grid = pde.CartesianGrid([[0, 10], [0, 20]], [8, 16], periodic=True)
    field = pde.ScalarField.from_expression(grid, "sin(x) * cos(y)")
    fig = plotting.plot_run(field, title="t = 5", scene=SCENE)
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x / h", "y / h")
    assert fig.dpi == 200 and "planar patch" in fig.get_suptitle()
    (img,) = ax.get_images()
    assert img.norm.vmin == -img.norm.vmax == pytest.approx(-np.abs(field.data).max())


def test_bifurcation_diagram_colours_arrows_and_thresholds():
    sweeps = [
        {
            "sigma_e": [0.0, 0.5, 1.0],
            "amplitude": [0.1, 2.0, 2.6],
            "morphology": ["flat", "hexagonal", "hexagonal"],
            "direction": "up",
        },
        {
            "sigma_e": [1.0, 0.5, -0.02],
            "amplitude": [2.6, 2.0, 1.2],
            "morphology": ["labyrinth", "hexagonal", "hexagonal"],
            "direction": "down",
        },
    ]
    fig = plotting.plot_bifurcation(1 / 40, sweeps=sweeps, sigma_range=(-0.2, 2.0))
    ax = fig.axes[0]
    assert fig.dpi == 200
    labels = [line.get_label() for line in ax.get_lines()]
    assert r"hexagons $U_H$ (Eq. 4)" in labels and r"labyrinths $U_L = 2\sqrt{\Sigma_e}$" in labels
    # direction colours differ from each other and from every pattern colour
    dir_colours = {colors.to_hex(s["color"]) for s in plotting.DIRECTION_STYLES.values()}
    pattern_colours = {colors.to_hex(c) for c in plotting.PHASE_COLOURS.values()}
    assert len(dir_colours) == 2 and not dir_colours & pattern_colours
    # one arrow per step of each branch, in the branch's colour
    arrows = [t for t in ax.texts if getattr(t, "arrow_patch", None) is not None]
    assert len(arrows) == 4
    # marker fill = pattern type: the labyrinth point of the down branch is red
    down = [c for c in ax.collections if c.get_label() == r"$\Sigma_e$ decreasing"][0]
    assert colors.to_hex(down.get_facecolors()[0]) == colors.to_hex("tab:red")
    # the Eq. 3 thresholds inside the range are drawn and named
    names = [t.get_text() for t in ax.texts if not getattr(t, "arrow_patch", None)]
    assert any("hexagons vanish" in n for n in names) and any("bistable from" in n for n in names)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert r"simulation, $\Sigma_e$ decreasing" in legend and "pattern: labyrinth" in legend
    assert ax.get_ylabel() == r"amplitude $U = \max u - \min u$  [h]"


# ------------------------------------------------------------------ grid views, spheroid
def _spheroid_field(A: float = 20.0, C: float = 32.0, n1: int = 41, n2: int = 40):
    grid = SurfaceOfRevolutionGrid(Spheroid(A, C), n1, n2)
    _, _, z = grid.cartesian_coordinates()
    return pde.ScalarField(grid, z / C)  # = -cos(theta2): -1 at the south pole


def test_grid_view_names_each_grid_kind():
    cases = {
        "planar": pde.CartesianGrid([[0, 10], [0, 20]], [8, 16], periodic=True),
        "sphere": SphereSurfaceGrid(radius=40.0, lmax=8),
        "ball": pde.SphericalSymGrid(10.0, 16),
        "mesh": icosphere(10.0, 1),
    }
    for view, grid in cases.items():
        assert grid_view(grid) == view
    for surface in (Torus(80.0, 16.0), Spheroid(20.0, 32.0), Spheroid(32.0, 20.0), Sphere(20.0)):
        assert grid_view(SurfaceOfRevolutionGrid(surface, 9, 8)) == "revolution"
    # every view has a figure of a run
    assert set(surfaces.RUN_FIGURES) == set(GRID_VIEWS)


@pytest.mark.parametrize(
    "grid",
    [
        pde.PolarSymGrid(5.0, 8),
        pde.CylindricalSymGrid(5.0, [0, 5], 8),
        pde.CartesianGrid([[0, 1]], 8),
        pde.CartesianGrid([[0, 1]] * 3, 4),
        object(),
    ],
    ids=lambda g: type(g).__name__,
)
def test_grid_view_refuses_other_grids(grid):
    with pytest.raises(ValueError, match="unsupported grid") as err:
        grid_view(grid)
    for allowed in ("CartesianGrid", "SphereSurfaceGrid", "SurfaceOfRevolutionGrid", "MeshGrid"):
        assert allowed in str(err.value)


def test_grid_view_of_a_grid_class_that_declares_it():
    class Declared:
        GRID_VIEW = "sphere"

    class Wrong:
        GRID_VIEW = "globe"

    assert grid_view(Declared()) == "sphere"
    with pytest.raises(ValueError, match="'globe' is not a view"):
        grid_view(Wrong())


def test_spheroid_is_drawn_as_a_3d_surface(monkeypatch):
    """Regression: a spheroid of revolution was drawn as a flat image of its grid data."""
    monkeypatch.setattr(surfaces, "REVOLUTION_NPIX", 200)
    A, C = 20.0, 32.0
    field = _spheroid_field(A, C)
    fig = plotting.plot_run(field, title="t = 0", scene=SCENE)
    assert "prolate spheroid $A$ = 20, $C$ = 32" in fig.get_suptitle()
    view_ax, map_ax, cbar_ax = fig.axes
    rgba = view_ax.get_images()[0].get_array()
    # a rendered picture (not the u data): RGBA, 200 pixels along the longer side
    assert rgba.ndim == 3 and rgba.shape[2] == 4 and max(rgba.shape[:2]) == 200
    mid = tuple(n // 2 for n in rgba.shape[:2])
    assert rgba[0, 0, 3] == 0 and rgba[mid][3] == 1  # transparent corner, opaque body
    assert [t.get_text() for t in map_ax.get_yticklabels()][2] == "90 equator"
    assert cbar_ax.get_ylabel() == plotting.U_LABEL
    grid = field.grid
    # seen from the side the outline is the ellipse of semi-axes A and C; from above
    # the disk of radius A (orthographic projections of the spheroid)
    for elev, exact in ((0.0, math.pi * A * C), (90.0, math.pi * A * A)):
        view = RevolutionView(grid, npix=200, elev=elev)
        x0, x1, y0, y1 = view.extent
        covered = view._pool(view.hit.astype(float)).sum() * (x1 - x0) * (y1 - y0)
        # pixel edges: the outline is resolved to a fraction of a pixel
        assert covered / (view.npix * view.height) == pytest.approx(exact, rel=0.01)
    # the rays meet the spheroid: q = |(rho / A, z / C)| = 1 (closed-form intersection,
    # round-off only), and their (theta1, theta2) name the same points; the field
    # there is -cos(theta2) (exact field; 1e-6: cubic interpolation on the 4x finer grid)
    view = RevolutionView(grid, npix=120)
    p = view.cartesian
    q = np.hypot(np.hypot(p[:, 0], p[:, 1]) / A, p[:, 2] / C)
    np.testing.assert_allclose(q, 1.0, atol=1e-12)
    on_surface = Spheroid(A, C).embedding(view.points[:, 0], view.points[:, 1])
    np.testing.assert_allclose(on_surface, p, atol=1e-10 * C)
    np.testing.assert_allclose(view._values(field.data), -np.cos(view.points[:, 1]), atol=1e-6)


def test_other_surfaces_of_revolution_are_refused_by_the_view():
    grid = SurfaceOfRevolutionGrid(Spheroid(20.0, 32.0), 9, 8)
    grid.surface = object()  # what the tracer sees of an unknown surface
    with pytest.raises(ValueError, match="allowed: Torus, Spheroid"):
        RevolutionView(grid, npix=32)
    with pytest.raises(ValueError, match="planar patch"):
        plotting.plot_field(_spheroid_field())


def test_live_frames_of_a_spheroid_show_the_surface():
    """Regression: the frame renderer called a spheroid of revolution "planar"."""
    renderer = FrameRenderer(_spheroid_field().grid, dpi=40)
    assert renderer.kind == "revolution" and isinstance(renderer.view, RevolutionView)
    rgba = renderer.draw(_spheroid_field().data, t=0.0, energy=0.0, amplitude=2.0)
    assert rgba.shape[-1] == 4 and rgba.dtype == np.uint8
    with pytest.raises(ValueError, match="no live picture"):
        FrameRenderer(pde.SphericalSymGrid(10.0, 16))
