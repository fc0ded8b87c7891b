"""Surface views: a field on a planar patch, a sphere, a surface of revolution (torus,
spheroid), a triangle mesh or in a ball, and :func:`plot_run`, the figure of a run's
final field on any of them.

Curved surfaces are rendered by :mod:`gsh_pypde.rendering`: every pixel shows the field
evaluated spectrally at its point of the surface, shaded and antialiased (no facets, no
rim artefacts); the sphere also as an equal-area (Mollweide) map, a surface of
revolution also unrolled (the torus with its inner, saddle side marked). A mesh is
drawn face by face in 3D axes. Which view a field gets is decided once, by
:func:`gsh_pypde.grids.grid_view`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from matplotlib import colors
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from ..grids.surfaces import Spheroid, Torus
from ..grids.views import grid_view
from ..rendering import (
    GlobeView,
    LatLonSampler,
    MollweideMap,
    RevolutionView,
    fourier_upsample,
    mollweide_forward,
)
from ..tools.validation import check_range
from .style import (
    WRINKLE_CMAP,
    axes_or_new,
    new_figure,
    scene_title,
    symmetric_limit,
    symmetric_norm,
    u_colorbar,
    wrinkle_cmap,
)

__all__ = [
    "GLOBE_NPIX",
    "MAP_WIDTH",
    "REVOLUTION_NPIX",
    "TORUS_NPIX",
    "plot_field",
    "plot_mesh_3d",
    "plot_revolution_3d",
    "plot_revolution_map",
    "plot_run",
    "plot_sphere_3d",
    "plot_sphere_map",
    "plot_sphere_zoom",
    "plot_torus_3d",
    "plot_torus_map",
    "surface_label",
]


def plot_field(field: Any, *, ax=None, title: str | None = None, colorbar: bool = True):
    """Image of a planar field (py-pde ScalarField on a 2D CartesianGrid) in h units.

    Returns the matplotlib figure.
    """
    data = np.asarray(field.data)
    if data.ndim != 2:
        raise ValueError(f"plot_field needs a 2D field, got data of shape {data.shape}")
    if grid_view(field.grid) != "planar":
        raise ValueError(
            f"plot_field draws a planar patch, got a field on {type(field.grid).__name__} "
            "(plot_run draws any grid)"
        )
    (x0, x1), (y0, y1) = field.grid.axes_bounds
    fig, ax = axes_or_new(ax, size=(5.6, 4.6))
    norm = symmetric_norm(data)
    ax.imshow(
        data.T,
        origin="lower",
        extent=(x0, x1, y0, y1),
        cmap=WRINKLE_CMAP,
        norm=norm,
        interpolation="bicubic",
    )
    ax.set_xlabel("x / h")
    ax.set_ylabel("y / h")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)
    if colorbar:
        u_colorbar(fig, norm, ax)
    return fig


#: Pixels across the rendered globe and the Mollweide map of a figure.
GLOBE_NPIX, MAP_WIDTH = 800, 1400


def _sphere_source(field: Any = None, theta=None, phi=None, data=None):
    """(sampler with ``interpolate_spectral``, grid data) of a sphere field or arrays."""
    if field is not None:
        grid = field.grid
        if grid_view(grid) != "sphere":
            raise ValueError(f"a sphere field is needed, got one on {type(grid).__name__}")
        return grid, np.asarray(field.data, dtype=float)
    if theta is None or phi is None or data is None:
        raise ValueError("give a sphere field, or theta, phi and data arrays")
    data = np.asarray(data, dtype=float)
    theta = np.asarray(theta, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if data.shape != (theta.size, phi.size):
        raise ValueError(
            f"data of shape {data.shape} does not match theta ({theta.size}) x phi ({phi.size})"
        )
    return LatLonSampler(theta, phi), data


def _flat_axes(ax: Any, what: str) -> None:
    if getattr(ax, "name", "") != "rectilinear":
        raise ValueError(
            f"{what} draws a rendered image: give a 2D Axes (not projection={ax.name!r})"
        )


def plot_sphere_3d(
    field: Any = None,
    *,
    theta=None,
    phi=None,
    data=None,
    ax=None,
    title: str | None = None,
    colorbar: bool = True,
    elev: float = 25.0,
    azim: float = 40.0,
    npix: int = GLOBE_NPIX,
    shaded: bool = True,
):
    """Shaded 3D (orthographic) view of a field on a sphere, from elevation ``elev`` and
    azimuth ``azim`` (degrees), rendered by :class:`~gsh_pypde.rendering.GlobeView` on a
    2D ``ax`` (exact spectral values per pixel for a sphere field, cubic interpolation
    for ``theta``, ``phi``, ``data`` arrays)."""
    sampler, u = _sphere_source(field, theta, phi, data)
    fig, ax = axes_or_new(ax, size=(4.6, 4.2))
    _flat_axes(ax, "plot_sphere_3d")
    norm = symmetric_norm(u)
    view = GlobeView(sampler, npix=npix, elev=elev, azim=azim)
    ax.imshow(view.rgba(u, norm, wrinkle_cmap(), shaded=shaded), extent=view.extent, origin="upper")
    ax.set_xlim(-1.02, 1.02)
    ax.set_ylim(-1.02, 1.02)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.text(
        0.5,
        -0.01,
        f"view from {elev:g} deg above the equator, longitude {azim:g} deg",
        transform=ax.transAxes,
        ha="center",
        va="top",
        fontsize="small",
        color="0.3",
    )
    if title:
        ax.set_title(title)
    if colorbar:
        u_colorbar(fig, norm, ax, shrink=0.8)
    return fig


def _mollweide_graticule(ax: Any, view: MollweideMap) -> None:
    """Meridians and parallels every 30 deg, ticks labelled in degrees."""
    lat = np.linspace(-90, 90, 181)
    style = {"color": "0.45", "lw": 0.5, "alpha": 0.6}
    for lon0 in range(-180, 181, 60):
        x, y = view.forward(lat, np.full_like(lat, view.central_longitude + lon0))
        x = np.sign(lon0) * np.abs(x) if abs(lon0) == 180 else x
        ax.plot(x, y, **style)
    lon = np.linspace(-180, 180, 361) + view.central_longitude
    for lat0 in (-60, -30, 0, 30, 60):
        x, y = view.forward(np.full_like(lon, lat0), lon)
        order = np.argsort(x)
        ax.plot(x[order], y[order], **style)
    lats = np.array([-60, -30, 0, 30, 60])
    _, y = view.forward(lats, np.full(lats.shape, view.central_longitude))
    ax.set_yticks(y, [f"{v}" for v in lats])
    lons = np.array([-120, -60, 0, 60, 120]) + view.central_longitude
    x, _ = view.forward(np.zeros(lons.shape), lons)
    ax.set_xticks(x, [f"{v % 360:g}" for v in lons])
    for side in ("top", "right", "left", "bottom"):
        ax.spines[side].set_visible(False)


def plot_sphere_map(
    field: Any = None,
    *,
    theta=None,
    phi=None,
    data=None,
    ax=None,
    title: str | None = None,
    colorbar: bool = True,
    projection: str = "mollweide",
    width: int = MAP_WIDTH,
):
    """Map of a field on a sphere (theta = colatitude, phi = longitude).

    ``projection="mollweide"`` (default): the equal-area map
    (:class:`~gsh_pypde.rendering.MollweideMap`), graticule every 30 deg;
    ``"latlon"``: the plain latitude-longitude map (areas stretched towards the poles).
    """
    if projection not in ("mollweide", "latlon"):
        raise ValueError(f"projection = {projection!r} (allowed: 'mollweide', 'latlon')")
    sampler, u = _sphere_source(field, theta, phi, data)
    fig, ax = axes_or_new(ax, size=(7.6, 4.2))
    norm = symmetric_norm(u)
    if projection == "mollweide":
        _flat_axes(ax, "plot_sphere_map")
        view = MollweideMap(sampler, width=width)
        ax.imshow(view.rgba(u, norm, wrinkle_cmap()), extent=view.extent, origin="upper")
        _mollweide_graticule(ax, view)
        ax.set_xlim(view.extent[0] * 1.01, view.extent[1] * 1.01)
        ax.set_ylim(view.extent[2] * 1.02, view.extent[3] * 1.02)
        ax.set_xlabel(r"longitude $\varphi$ [deg] (equal-area Mollweide map)")
    else:
        lat = np.linspace(90, -90, width // 2)
        lon = np.linspace(0, 360, width, endpoint=False)
        LA, LO = np.meshgrid(np.radians(90 - lat), np.radians(lon), indexing="ij")
        img = sampler.interpolate_spectral(u, np.stack([LA, LO], axis=-1))
        ax.imshow(img, extent=(0, 360, -90, 90), cmap=WRINKLE_CMAP, norm=norm, aspect="auto")
        ax.set_xlabel(r"longitude $\varphi$ [deg]")
        ax.set_xticks(range(0, 361, 60))
        ax.set_yticks(range(-90, 91, 30))
    ax.set_ylabel(r"latitude $90° - \theta$ [deg]")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)
    if colorbar:
        u_colorbar(fig, norm, ax, shrink=0.8)
    return fig


def plot_mesh_3d(
    field: Any,
    *,
    ax=None,
    title: str | None = None,
    colorbar: bool = True,
    elev: float = 20.0,
    azim: float = -60.0,
    views: int = 1,
):
    """3D view of a field on a triangle mesh (:class:`~gsh_pypde.grids.MeshGrid`) in the
    paper's colours: inward (u < 0) red, outward blue, on a scale symmetric about 0.

    Each face is coloured by the mean of its three vertex values. ``views=2`` draws the
    surface from two opposite sides (``azim`` and ``azim + 180``) on a new figure, so
    that all of a closed surface is seen; with an ``ax`` only one view is drawn.
    """
    if views not in (1, 2):
        raise ValueError(f"views must be 1 or 2, got {views!r}")
    if ax is not None and views != 1:
        raise ValueError("views=2 draws its own figure: give no ax")
    grid = field.grid
    u = np.asarray(field.data, dtype=float)
    tris = grid.vertices[grid.faces]
    lim = symmetric_limit(u)
    norm = colors.Normalize(-lim, lim)
    face = wrinkle_cmap()(norm(u[grid.faces].mean(axis=1)))
    lo, hi = grid.vertices.min(axis=0), grid.vertices.max(axis=0)
    if ax is None:
        fig = new_figure(5.5 * views, 5.0)
        axes = [fig.add_subplot(1, views, i + 1, projection="3d") for i in range(views)]
    else:
        fig, axes = ax.figure, [ax]
    for i, a in enumerate(axes):
        a.add_collection3d(Poly3DCollection(tris, facecolors=face, linewidths=0))
        for setter, lo_c, hi_c in zip((a.set_xlim, a.set_ylim, a.set_zlim), lo, hi, strict=True):
            setter(lo_c, hi_c)
        a.set_box_aspect(tuple(np.maximum(hi - lo, 1e-3 * np.max(hi - lo))))
        a.view_init(elev=elev, azim=azim + 180.0 * i)
        a.set_axis_off()
    if title:
        axes[0].set_title(title)
    if colorbar:
        u_colorbar(fig, norm, axes, shrink=0.6)
    return fig


# ---------------------------------------------------------------- surfaces of revolution
#: Pixels across the rendered surface of revolution of a figure.
REVOLUTION_NPIX = 760
#: The same, under its first name (the torus was the first surface of revolution).
TORUS_NPIX = REVOLUTION_NPIX


def _revolution_grid(field: Any) -> Any:
    grid = field.grid
    if grid_view(grid) != "revolution":
        raise ValueError(
            f"a field on a SurfaceOfRevolutionGrid is needed, got one on {type(grid).__name__}"
        )
    return grid


def surface_label(surface: Any, *, units: str = "") -> str:
    """The surface and its size, e.g. ``"torus R1 = 80, R2 = 16"`` (``units`` after each
    length, e.g. ``" h"``); math text for the radii."""
    if isinstance(surface, Torus):
        return f"torus $R_1$ = {surface.R1:g}{units}, $R_2$ = {surface.R2:g}{units}"
    if isinstance(surface, Spheroid):
        if surface.A == surface.C:
            return f"sphere $R$ = {surface.A:g}{units}"
        shape = "oblate" if surface.C < surface.A else "prolate"
        return f"{shape} spheroid $A$ = {surface.A:g}{units}, $C$ = {surface.C:g}{units}"
    return type(surface).__name__


def plot_revolution_3d(
    field: Any,
    *,
    ax=None,
    title: str | None = None,
    colorbar: bool = True,
    elev: float | None = None,
    azim: float = -60.0,
    npix: int | None = None,
):
    """Shaded 3D (orthographic) view of a field on a surface of revolution (torus,
    spheroid), rendered by :class:`~gsh_pypde.rendering.RevolutionView` on a 2D ``ax``.

    ``elev``: degrees above the equatorial plane (default 45 on a torus, so that the
    inner, saddle side of the far half is in view; 20 otherwise). ``npix``: pixels
    across (default :data:`REVOLUTION_NPIX`).
    """
    grid = _revolution_grid(field)
    torus = isinstance(grid.surface, Torus)
    elev = (45.0 if torus else 20.0) if elev is None else float(elev)
    fig, ax = axes_or_new(ax, size=(6.0, 4.2))
    _flat_axes(ax, "plot_revolution_3d")
    u = np.asarray(field.data, dtype=float)
    norm = symmetric_norm(u)
    view = RevolutionView(grid, npix=npix or REVOLUTION_NPIX, elev=elev, azim=azim)
    ax.imshow(view.rgba(u, norm, wrinkle_cmap()), extent=view.extent, origin="upper")
    ax.set_aspect("equal")
    ax.set_axis_off()
    plane = "its plane" if torus else "its equator"
    sep = " " if torus else "\n"  # a compact body's panel is narrow: two lines
    ax.text(
        0.5,
        0.0,
        f"{surface_label(grid.surface, units=' h')},{sep}seen from {elev:g} deg above {plane}",
        transform=ax.transAxes,
        ha="center",
        va="top",
        fontsize="small",
        color="0.3",
    )
    if title:
        ax.set_title(title)
    if colorbar:
        u_colorbar(fig, norm, ax, shrink=0.8)
    return fig


def _map_layout(surface: Any) -> dict[str, Any]:
    """Range, ticks and scale of the theta2 axis of the unrolled surface."""
    if isinstance(surface, Torus):
        return {
            "top": 360,
            "ticks": (
                range(0, 361, 90),
                ["0 outer", "90 top", "180 inner", "270 bottom", "360 outer"],
            ),
            "aspect": surface.R2 / surface.R1,  # to scale on the tube's centre circle
            "radius": rf"$R_1$ = {surface.R1:g} h",
            "ylabel": rf"$\theta_2$ [deg]" "\n" rf"($R_2$ = {surface.R2:g} h)",
        }
    t = np.linspace(0.0, np.pi, 721)
    _, _, dr, dz, _, _ = surface.profile(t)
    r_eq = float(np.max(np.abs(surface.profile(t)[0])))
    ticks = (range(0, 181, 45), ["0 south pole", "45", "90 equator", "135", "180 north pole"])
    return {
        "top": 180,  # one copy of the doubled profile: theta2 in [0, pi]
        "ticks": ticks,
        "aspect": float(np.mean(np.hypot(dr, dz))) / r_eq,  # to scale, on average
        "radius": f"equator radius {r_eq:g} h",
        "ylabel": r"$\theta_2$ along the profile [deg]",
    }


def _torus_saddle_band(ax: Any) -> None:
    for t2 in (90, 270):
        ax.axhline(t2, color="0.15", ls="--", lw=1)
    ax.text(
        1.01,
        0.5,
        "saddle side\n(K < 0)",
        transform=ax.transAxes,
        va="center",
        fontsize="small",
        color="0.15",
    )


def plot_revolution_map(
    field: Any, *, ax=None, title: str | None = None, colorbar: bool = True, upsample: int = 4
):
    """A surface of revolution unrolled: theta1 (around the axis) against theta2 (along
    the profile).

    Torus: drawn to scale along the tube's centre circle (1 deg of theta1 is R1 / R2
    times as long as 1 deg of theta2); the band between the dashed lines theta2 = 90 and
    270 deg is the inner, saddle-shaped side (Gaussian curvature K < 0), centred on the
    inner equator theta2 = 180 deg; outside it the outer side (K > 0). Spheroid: one copy
    of its doubled profile, theta2 from the south pole (0) to the north pole (180 deg),
    to scale on average along the profile.
    """
    grid = _revolution_grid(field)
    layout = _map_layout(grid.surface)
    fig, ax = axes_or_new(ax, size=(9.0, 2.9))
    u = np.asarray(field.data, dtype=float)
    norm = symmetric_norm(u)
    fine = fourier_upsample(u, upsample)  # fine[i, j] at theta_0 + (i, j) * d / upsample
    (d1, d2), (o1, o2) = grid.discretization, (grid.axes_coords[0][0], grid.axes_coords[1][0])
    e1 = np.degrees([o1 - d1 / (2 * upsample), o1 + 2 * np.pi - d1 / (2 * upsample)])
    e2 = np.degrees([o2 - d2 / (2 * upsample), o2 + 2 * np.pi - d2 / (2 * upsample)])
    ax.imshow(fine.T, origin="lower", extent=(*e1, *e2), cmap=WRINKLE_CMAP, norm=norm)
    if isinstance(grid.surface, Torus):
        _torus_saddle_band(ax)
    ax.set_xlim(0, 360)
    ax.set_ylim(0, layout["top"])
    ax.set_aspect(layout["aspect"])
    ax.set_xticks(range(0, 361, 30))
    ax.set_yticks(*layout["ticks"])
    ax.set_xlabel(
        rf"$\theta_1$ around the axis [deg]  (arc length $R_1\theta_1$, {layout['radius']})"
        if isinstance(grid.surface, Torus)
        else rf"$\theta_1$ around the axis [deg]  ({layout['radius']})"
    )
    ax.set_ylabel(layout["ylabel"])
    if title:
        ax.set_title(title)
    if colorbar:
        u_colorbar(fig, norm, ax, shrink=0.9)
    return fig


#: The views of a torus field (kept under their first names).
plot_torus_3d = plot_revolution_3d
plot_torus_map = plot_revolution_map


# ------------------------------------------------------------------------ run figures
def _run_title(title: str | None, scene: Any, geometry: str | None) -> str | None:
    head = scene_title(scene, geometry=geometry) if scene is not None else None
    return "\n".join(t for t in (head, title) if t) or None


#: wavelengths around the equator above which a sphere's run figure adds a zoom: the
#: whole-sphere views then give a wavelength under 9 pixels (R/h 1000: about 1, a
#: uniform grey)
ZOOM_ABOVE_WAVELENGTHS = 100
#: side of the zoom window in wavelengths
ZOOM_WAVELENGTHS = 16


def _scene_wavelength(scene: Any) -> float | None:
    """The scene's wavelength (parameters or their dict), None if it has none."""
    lam = scene.get("wavelength") if isinstance(scene, dict) else getattr(scene, "wavelength", None)
    try:
        lam = float(lam)
    except (TypeError, ValueError):
        return None
    return lam if np.isfinite(lam) and lam > 0 else None


def plot_sphere_zoom(field: Any, size: float, *, ax=None, norm=None, colorbar: bool = True):
    """The field of a sphere on a window ``size`` x ``size`` (in units of h) about the
    equator at longitude 180 deg (the centre of the map), drawn from the grid's samples:
    what the whole-sphere views cannot show on a large sphere. ``size`` lies between
    four grid spacings along a meridian and half the circumference (pi R); x runs
    along the equator, y to the north (arc lengths)."""
    grid, _ = _sphere_source(field)
    theta, phi = grid.axes_coords
    spacing = np.pi * grid.radius / len(theta)
    size = check_range(
        "size", size, lo=4 * spacing, hi=np.pi * grid.radius, lo_open=False, hi_open=False
    )
    half = 0.5 * size / grid.radius
    rows = np.abs(theta - 0.5 * np.pi) <= half
    cols = np.abs(phi - np.pi) <= half
    u = np.asarray(field.data)[np.ix_(rows, cols)]
    fig, ax = axes_or_new(ax, size=(4.6, 4.2))
    norm = symmetric_norm(u) if norm is None else norm
    x = grid.radius * (phi[cols] - np.pi)
    y = grid.radius * (0.5 * np.pi - theta[rows])
    ax.imshow(
        u,
        extent=(x[0], x[-1], min(y[0], y[-1]), max(y[0], y[-1])),
        origin="upper" if y[0] > y[-1] else "lower",  # north up
        cmap=wrinkle_cmap(),
        norm=norm,
        interpolation="bicubic",
    )
    ax.set_xlabel("x / h (along the equator)")
    ax.set_ylabel("y / h")
    ax.set_title(f"{size:.0f} h about the equator at longitude 180°", fontsize="medium")
    if colorbar:
        u_colorbar(fig, norm, ax)
    return fig


def _outline_window(ax: Any, half: float) -> None:
    """The outline of the zoom window (half-width ``half`` radians about the equator at
    the map's central longitude) on a Mollweide map."""
    s = np.linspace(-half, half, 33)
    ends = np.full_like(s, half)
    lat = np.concatenate([s, ends, s[::-1], -ends])
    lon = np.concatenate([-ends, s, ends, s[::-1]])
    x, y = mollweide_forward(lat, lon)
    ax.plot(x, y, color="k", lw=0.9, label="zoom window")


def _run_sphere(state: Any, scene: Any) -> tuple[Figure, str | None]:
    lam = _scene_wavelength(scene)
    zoom = lam is not None and 2 * np.pi * state.grid.radius / lam > ZOOM_ABOVE_WAVELENGTHS
    norm = symmetric_norm(state.data)
    if zoom:
        fig = new_figure(13.5, 4.4)
        gs = fig.add_gridspec(1, 3, width_ratios=(1.0, 1.9, 1.05))
    else:
        fig = new_figure(10.0, 4.4)
        gs = fig.add_gridspec(1, 2, width_ratios=(1.0, 1.9))
    ax1, ax2 = fig.add_subplot(gs[0]), fig.add_subplot(gs[1])
    plot_sphere_3d(state, ax=ax1, colorbar=False)
    plot_sphere_map(state, ax=ax2, colorbar=False)
    axes = [ax2]
    if zoom:
        ax3 = fig.add_subplot(gs[2])
        size = ZOOM_WAVELENGTHS * lam
        plot_sphere_zoom(state, size, ax=ax3, norm=norm, colorbar=False)
        axes.append(ax3)
        _outline_window(ax2, 0.5 * size / state.grid.radius)
    u_colorbar(fig, norm, axes, shrink=0.75)
    return fig, f"sphere $R/h$ = {state.grid.radius:g}" if scene is None else None


def _run_revolution(state: Any, scene: Any) -> tuple[Figure, str | None]:
    if isinstance(state.grid.surface, Torus):  # a wide ring: the view above the map
        fig = new_figure(10.0, 6.6)
        gs = fig.add_gridspec(2, 1, height_ratios=(2.3, 1.0))
        axes = [fig.add_subplot(gs[0]), fig.add_subplot(gs[1])]
        shrink = 0.6
    else:  # a compact body: the view beside the map
        fig = new_figure(11.0, 4.4)
        gs = fig.add_gridspec(1, 2, width_ratios=(1.0, 1.9))
        axes = [fig.add_subplot(gs[0]), fig.add_subplot(gs[1])]
        shrink = 0.75
    plot_revolution_3d(state, ax=axes[0], colorbar=False)
    plot_revolution_map(state, ax=axes[1], colorbar=False)
    u_colorbar(fig, symmetric_norm(state.data), axes, shrink=shrink)
    return fig, surface_label(state.grid.surface)


def _run_mesh(state: Any, scene: Any) -> tuple[Figure, str | None]:
    return plot_mesh_3d(state, views=2), f"triangle mesh, {state.grid.num_vertices} vertices"


def _run_planar(state: Any, scene: Any) -> tuple[Figure, str | None]:
    return plot_field(state), "planar patch"


def _run_ball(state: Any, scene: Any) -> tuple[Figure, str | None]:
    fig, ax = axes_or_new(size=(6.4, 4.0))
    ax.plot(state.grid.axes_coords[0], state.data, "k-")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("r / h")
    ax.set_ylabel("u / h")
    return fig, "ball, u(r)"


#: The run figure of each grid view (every one of :data:`gsh_pypde.grids.GRID_VIEWS`).
RUN_FIGURES: dict[str, Callable[[Any, Any], tuple[Figure, str | None]]] = {
    "planar": _run_planar,
    "sphere": _run_sphere,
    "revolution": _run_revolution,
    "mesh": _run_mesh,
    "ball": _run_ball,
}


def plot_run(state: Any, *, title: str | None = None, scene: Any = None):
    """The projector figure of a run's final field, for any geometry.

    Sphere: shaded 3D view and equal-area map, and beside them, when the scene's
    wavelength fits over 100 times around the equator (the views then give it under 9
    pixels), :func:`plot_sphere_zoom` of 16 wavelengths; surface of revolution: shaded 3D view and
    the unrolled surface (the torus with its saddle side marked); mesh: two opposite 3D
    views; planar patch: the image; ball: the profile u(r). ``scene`` (parameters or
    their dict) names the scene in the title's first line, ``title`` (e.g. time, U and
    morphology) is the second.
    """
    fig, geometry = RUN_FIGURES[grid_view(state.grid)](state, scene)
    full = _run_title(title, scene, geometry)
    if full:
        fig.suptitle(full)
    return fig
