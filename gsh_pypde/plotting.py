"""Figures: wrinkle maps, 3D sphere and torus views, phase and bifurcation diagrams.

Colours follow the paper: inward displacement (u < 0) red, outward (u > 0) blue, on a
colour scale symmetric about u = 0 so that white is the undeformed film.

Made for a projector: figures at :data:`FIGURE_DPI` (200) dots per inch, units on every
axis, titles that name the scene (:func:`scene_title`). Curved surfaces are rendered by
:mod:`gsh_pypde.rendering`: every pixel shows the field evaluated spectrally at its
point of the surface, shaded and antialiased (no facets, no rim artefacts); the sphere
also as an equal-area (Mollweide) map, the torus also unrolled, with its inner (saddle)
side marked.

Every function draws on the ``ax`` it is given, or on a new
:class:`matplotlib.figure.Figure` (no pyplot, no backend switching), and returns the
figure; save it with ``fig.savefig(...)`` (at the figure's dpi).
"""

from __future__ import annotations

import io
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib import cm, colors
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullFormatter
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from . import theory
from .constants import C1_DEFAULT
from .rendering import GlobeView, LatLonSampler, MollweideMap, TorusView, fourier_upsample

__all__ = [
    "FIGURE_DPI",
    "U_LABEL",
    "WRINKLE_CMAP",
    "new_figure",
    "plot_bifurcation",
    "plot_field",
    "plot_mesh_3d",
    "plot_phase_diagram",
    "plot_run",
    "plot_scan",
    "plot_sphere_3d",
    "plot_sphere_map",
    "plot_sweep",
    "plot_torus_3d",
    "plot_torus_map",
    "scene_title",
    "show",
    "symmetric_norm",
]

#: Red for inward (negative), blue for outward (positive) displacement.
WRINKLE_CMAP = "RdBu"

#: Resolution of every figure (dots per inch): sharp on a projector.
FIGURE_DPI = 200

#: Label of every colour scale of u.
U_LABEL = "u / h   (red: inward, blue: outward)"

#: Colours of the pattern types (phase diagram, bifurcation diagram, scans).
PHASE_COLOURS = {
    "flat": "0.6",
    "hexagonal": "tab:blue",
    "bistable": "gold",
    "hybrid": "gold",
    "labyrinth": "tab:red",
    "failed": "black",
}

#: Line colour, style and marker of each sweep direction (distinct from the pattern
#: colours above, which fill the markers).
DIRECTION_STYLES = {
    "up": {"color": "tab:green", "ls": "-", "marker": "^", "text": r"$\Sigma_e$ increasing"},
    "down": {"color": "tab:purple", "ls": "--", "marker": "v", "text": r"$\Sigma_e$ decreasing"},
}


def show(fig: Figure) -> None:
    """Show ``fig`` inline when running in a notebook (IPython kernel); elsewhere do
    nothing (scripts save their figures to files)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    if shell is None or getattr(shell, "kernel", None) is None:
        return
    from IPython.display import Image, display  # present wherever a kernel runs

    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buf)
    display(Image(buf.getvalue()))


def new_figure(width: float, height: float, **kwargs: Any) -> Figure:
    """A :class:`~matplotlib.figure.Figure` of ``width`` x ``height`` inches at
    :data:`FIGURE_DPI`, constrained layout unless ``layout`` is given."""
    kwargs.setdefault("layout", "constrained")
    return Figure(figsize=(width, height), dpi=FIGURE_DPI, **kwargs)


def _symmetric_limit(u: np.ndarray) -> float:
    u = np.asarray(u, dtype=float)
    vmax = float(np.nanmax(np.abs(u))) if u.size else 0.0
    return vmax if vmax > 0 and math.isfinite(vmax) else 1.0


def symmetric_norm(u: np.ndarray) -> colors.Normalize:
    """Colour scale of ``u`` symmetric about 0: ``[-max|u|, max|u|]`` (white is u = 0)."""
    vmax = _symmetric_limit(u)
    return colors.Normalize(-vmax, vmax)


def _axes(ax=None, *, size: tuple[float, float] = (6.4, 4.8), **subplot_kw):
    if ax is None:
        fig = new_figure(*size)
        ax = fig.add_subplot(**subplot_kw)
    return ax.figure, ax


def _cmap():
    return matplotlib.colormaps[WRINKLE_CMAP]


def _u_colorbar(fig: Figure, norm: colors.Normalize, ax: Any, **kwargs: Any) -> Any:
    cbar = fig.colorbar(cm.ScalarMappable(norm=norm, cmap=_cmap()), ax=ax, **kwargs)
    cbar.set_label(U_LABEL)
    return cbar


def _g(x: Any) -> str:
    return f"{float(x):.4g}"


def scene_title(scene: Any, *, geometry: str | None = None) -> str:
    """A title naming the scene: eta, R/h and Sigma_e, or the raw coefficients.

    ``scene`` is a :class:`~gsh_pypde.parameters.GSHParameters` or its ``to_dict()``
    (e.g. ``summary["parameters"]`` of a run); ``geometry`` (e.g. ``"torus R1 = 80,
    R2 = 16"``) is appended.
    """
    p = scene.to_dict() if hasattr(scene, "to_dict") else dict(scene)
    parts = []
    if p.get("eta") is not None:
        parts.append(rf"$\eta = 3E_s/E_f$ = {_g(p['eta'])}")
        if p.get("nu") is not None and p["nu"] != 0.5:
            parts.append(rf"$\nu$ = {_g(p['nu'])}")
        kappa = p.get("kappa")
        parts.append(f"$R/h$ = {_g(1 / kappa)}" if kappa else "planar film")
        if p.get("sigma_e") is not None:
            parts.append(rf"$\Sigma_e$ = {_g(p['sigma_e'])}")
    else:
        for key, sym in (("gamma0", r"\gamma_0"), ("a", "a"), ("b", "b"), ("c", "c")):
            if p.get(key) is not None and (key != "b" or p[key] != 0):
                parts.append(f"${sym}$ = {_g(p[key])}")
        for key, sym in (("Gamma1", r"\Gamma_1"), ("Gamma2", r"\Gamma_2")):
            if p.get(key):
                parts.append(f"${sym}$ = {_g(p[key])}")
        if p.get("radius"):
            parts.append(f"$R/h$ = {_g(p['radius'])}")
    if geometry:
        parts.append(geometry)
    return ", ".join(parts)


def plot_field(field: Any, *, ax=None, title: str | None = None, colorbar: bool = True):
    """Image of a planar field (py-pde ScalarField on a 2D CartesianGrid) in h units.

    Returns the matplotlib figure.
    """
    data = np.asarray(field.data)
    if data.ndim != 2:
        raise ValueError(f"plot_field needs a 2D field, got data of shape {data.shape}")
    (x0, x1), (y0, y1) = field.grid.axes_bounds
    fig, ax = _axes(ax, size=(5.6, 4.6))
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
        _u_colorbar(fig, norm, ax)
    return fig


#: Pixels across the rendered globe and the Mollweide map of a figure.
GLOBE_NPIX, MAP_WIDTH = 800, 1400


def _sphere_source(field: Any = None, theta=None, phi=None, data=None):
    """(sampler with ``interpolate_spectral``, grid data) of a sphere field or arrays."""
    if field is not None:
        grid = field.grid
        if not hasattr(grid, "interpolate_spectral") or not hasattr(grid, "radius"):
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
    fig, ax = _axes(ax, size=(4.6, 4.2))
    _flat_axes(ax, "plot_sphere_3d")
    norm = symmetric_norm(u)
    view = GlobeView(sampler, npix=npix, elev=elev, azim=azim)
    ax.imshow(view.rgba(u, norm, _cmap(), shaded=shaded), extent=view.extent, origin="upper")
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
        _u_colorbar(fig, norm, ax, shrink=0.8)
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
    fig, ax = _axes(ax, size=(7.6, 4.2))
    norm = symmetric_norm(u)
    if projection == "mollweide":
        _flat_axes(ax, "plot_sphere_map")
        view = MollweideMap(sampler, width=width)
        ax.imshow(view.rgba(u, norm, _cmap()), extent=view.extent, origin="upper")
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
        _u_colorbar(fig, norm, ax, shrink=0.8)
    return fig


#: Pixels across the rendered torus of a figure.
TORUS_NPIX = 760


def _torus_grid(field: Any) -> Any:
    grid = field.grid
    if not hasattr(getattr(grid, "surface", None), "R2"):
        raise ValueError(f"a torus field is needed, got one on {type(grid).__name__}")
    return grid


def plot_torus_3d(
    field: Any,
    *,
    ax=None,
    title: str | None = None,
    colorbar: bool = True,
    elev: float = 45.0,
    azim: float = -60.0,
    npix: int | None = None,
):
    """Shaded 3D (orthographic) view of a torus field, rendered by
    :class:`~gsh_pypde.rendering.TorusView` on a 2D ``ax``: from ``elev`` = 45 deg above
    the plane of the ring the inner (saddle) side of the far half is in view.
    ``npix``: pixels across (default :data:`TORUS_NPIX`)."""
    grid = _torus_grid(field)
    fig, ax = _axes(ax, size=(6.0, 4.2))
    _flat_axes(ax, "plot_torus_3d")
    u = np.asarray(field.data, dtype=float)
    norm = symmetric_norm(u)
    view = TorusView(grid, npix=npix or TORUS_NPIX, elev=elev, azim=azim)
    ax.imshow(view.rgba(u, norm, _cmap()), extent=view.extent, origin="upper")
    ax.set_aspect("equal")
    ax.set_axis_off()
    s = grid.surface
    ax.text(
        0.5,
        0.0,
        f"torus R1 = {s.R1:g} h, R2 = {s.R2:g} h, seen from {elev:g} deg above its plane",
        transform=ax.transAxes,
        ha="center",
        va="top",
        fontsize="small",
        color="0.3",
    )
    if title:
        ax.set_title(title)
    if colorbar:
        _u_colorbar(fig, norm, ax, shrink=0.8)
    return fig


def plot_torus_map(
    field: Any, *, ax=None, title: str | None = None, colorbar: bool = True, upsample: int = 4
):
    """The torus unrolled: theta1 (around the axis) against theta2 (around the tube).

    Drawn to scale along the tube's centre circle (1 deg of theta1 is R1 / R2 times as
    long as 1 deg of theta2); the band between the dashed lines theta2 = 90 and 270 deg
    is the inner, saddle-shaped side (Gaussian curvature K < 0), centred on the inner
    equator theta2 = 180 deg; outside it the outer side (K > 0).
    """
    grid = _torus_grid(field)
    R1, R2 = grid.surface.R1, grid.surface.R2
    fig, ax = _axes(ax, size=(9.0, 2.9))
    u = np.asarray(field.data, dtype=float)
    norm = symmetric_norm(u)
    fine = fourier_upsample(u, upsample)  # fine[i, j] at theta_0 + (i, j) * d / upsample
    (d1, d2), (o1, o2) = grid.discretization, (grid.axes_coords[0][0], grid.axes_coords[1][0])
    e1 = np.degrees([o1 - d1 / (2 * upsample), o1 + 2 * np.pi - d1 / (2 * upsample)])
    e2 = np.degrees([o2 - d2 / (2 * upsample), o2 + 2 * np.pi - d2 / (2 * upsample)])
    ax.imshow(fine.T, origin="lower", extent=(*e1, *e2), cmap=WRINKLE_CMAP, norm=norm)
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
    ax.set_xlim(0, 360)
    ax.set_ylim(0, 360)
    ax.set_aspect(R2 / R1)
    ax.set_xticks(range(0, 361, 30))
    ax.set_yticks(range(0, 361, 90), ["0 outer", "90 top", "180 inner", "270 bottom", "360 outer"])
    ax.set_xlabel(
        rf"$\theta_1$ around the axis [deg]  (arc length $R_1\theta_1$, $R_1$ = {R1:g} h)"
    )
    ax.set_ylabel(rf"$\theta_2$ [deg]" "\n" rf"($R_2$ = {R2:g} h)")
    if title:
        ax.set_title(title)
    if colorbar:
        _u_colorbar(fig, norm, ax, shrink=0.9)
    return fig


def plot_phase_diagram(
    *,
    c1: float = C1_DEFAULT,
    R_over_h: Sequence[float] = (10.0, 1000.0),
    sigma_max: float = 3.0,
    points: Sequence[dict[str, Any]] | None = None,
    ax=None,
    title: str | None = None,
):
    """Phase diagram in the style of Fig. 3: Sigma_e against R/h (log axis).

    Draws the Eq. 3 boundaries kappa^2/c1^2 and 4 kappa^2/c1^2 and the lower hexagon
    limit -kappa^2/(20 c1^2); ``points`` (dicts with ``R_over_h``, ``sigma_e`` and
    ``morphology``) are simulation results drawn on top.
    """
    fig, ax = _axes(ax, size=(7.2, 4.8))
    r = np.geomspace(R_over_h[0], R_over_h[1], 400)
    b = theory.boundaries_eq3(1.0 / r, c1)
    ax.plot(r, b["hexagon_bistable"], "k-", label=r"$\kappa^2/c_1^2$ (hexagonal | bistable)")
    ax.plot(r, b["bistable_labyrinth"], "k--", label=r"$4\kappa^2/c_1^2$ (bistable | labyrinth)")
    ax.plot(r, b["hexagon_onset"], "k:", label=r"$-\kappa^2/(20c_1^2)$ (hysteresis)")
    ax.axhline(0.0, color="0.5", lw=0.8)
    if points:
        for label, colour in PHASE_COLOURS.items():
            sel = [p for p in points if p.get("morphology") == label]
            if sel:
                ax.scatter(
                    [p["R_over_h"] for p in sel],
                    [p["sigma_e"] for p in sel],
                    c=colour,
                    edgecolors="k",
                    label=label,
                    zorder=3,
                )
    ax.set_xscale("log")
    ax.set_xlim(*R_over_h)
    ax.set_ylim(min(-0.2, float(np.min(b["hexagon_onset"]))), sigma_max)
    ax.set_xlabel("effective radius R / h")
    ax.set_ylabel(r"excess stress $\Sigma_e$")
    ax.legend(fontsize="small", loc="upper left")
    ax.set_title(title or f"phase diagram (Eq. 3, c1 = {c1:g})")
    return fig


def _theory_curves(ax: Any, b: dict, bu: float, lo: float, hi: float) -> None:
    """Eq. 4 hexagons (stable solid, unstable dashed), U_L and the flat film."""
    hex_c, lab_c, flat_c = PHASE_COLOURS["hexagonal"], PHASE_COLOURS["labyrinth"], "0.35"
    s0 = theory.hexagon_existence_threshold(bu)
    s_lab = b["bistable_labyrinth"]
    s_h = np.linspace(max(lo, s0), min(hi, s_lab), 400)
    ax.plot(s_h, theory.U_hexagon(s_h, bu), "-", color=hex_c, lw=2, label=r"hexagons $U_H$ (Eq. 4)")
    if hi > s_lab:
        s_h = np.linspace(s_lab, hi, 100)
        ax.plot(s_h, theory.U_hexagon(s_h, bu), "--", color=hex_c, lw=1)
    s_u = np.linspace(max(lo, s0), 0.0, 100)
    if s_u.size and s_u[0] < 0:
        ax.plot(s_u, theory.U_hexagon(s_u, bu, branch="unstable"), ":", color=hex_c, lw=1.2)
    s_hex = min(b["hexagon_bistable"], hi)
    s_l = np.linspace(0.0, s_hex, 200)
    ax.plot(s_l, theory.U_labyrinth(s_l), "--", color=lab_c, lw=1)
    s_l = np.linspace(s_hex, hi, 400)
    ax.plot(
        s_l,
        theory.U_labyrinth(s_l),
        "-",
        color=lab_c,
        lw=2,
        label=r"labyrinths $U_L = 2\sqrt{\Sigma_e}$",
    )
    ax.plot([lo, 0.0], [0.0, 0.0], "-", color=flat_c, lw=2, label="flat film")
    ax.plot([0.0, hi], [0.0, 0.0], "--", color=flat_c, lw=1)


#: Threshold lines of the bifurcation diagram: key of boundaries_eq3, label.
THRESHOLDS = (
    ("hexagon_onset", r"$-\kappa^2/20c_1^2$" "\nhexagons vanish"),
    ("hexagon_bistable", r"$\kappa^2/c_1^2$" "\nbistable from"),
    ("bistable_labyrinth", r"$4\kappa^2/c_1^2$" "\nlabyrinths only"),
)


def _threshold_lines(ax: Any, b: dict, lo: float, hi: float) -> None:
    for key, label in THRESHOLDS:
        s = float(b[key])
        if lo < s < hi:
            ax.axvline(s, color="0.45", ls=":", lw=1.2)
            ax.text(
                s,
                0.99,
                label,
                transform=ax.get_xaxis_transform(),
                rotation=90,
                ha="right",
                va="top",
                fontsize="x-small",
                color="0.25",
            )


def _sweep_branch(ax: Any, sweep: Mapping[str, Any]) -> None:
    """Points of one branch filled with their pattern colour, joined by arrows in the
    direction colour."""
    direction = sweep.get("direction", "up")
    style = DIRECTION_STYLES.get(direction, DIRECTION_STYLES["up"])
    s = np.asarray(sweep["sigma_e"], dtype=float)
    amp = np.asarray(sweep["amplitude"], dtype=float)
    morph = list(sweep.get("morphology") or [None] * len(s))
    faces = [PHASE_COLOURS.get(m, "white") if m else "white" for m in morph]
    ax.plot(s, amp, ls=style["ls"], color=style["color"], lw=1.2, alpha=0.85, zorder=3)
    ax.scatter(
        s,
        amp,
        marker=style["marker"],
        c=faces,
        edgecolors=style["color"],
        linewidths=1.2,
        s=46,
        zorder=4,
        label=sweep.get("label", style["text"]),
    )
    for i in range(len(s) - 1):  # an arrow head half-way along each step of the sweep
        p0, p1 = np.array([s[i], amp[i]]), np.array([s[i + 1], amp[i + 1]])
        ax.annotate(
            "",
            xy=tuple(p0 + 0.62 * (p1 - p0)),
            xytext=tuple(p0 + 0.38 * (p1 - p0)),
            arrowprops={"arrowstyle": "-|>", "color": style["color"], "lw": 1.2},
            zorder=5,
        )


def _bifurcation_legend(ax: Any, sweeps: Sequence[Mapping[str, Any]]) -> None:
    handles, _ = ax.get_legend_handles_labels()
    handles = [h for h in handles if not isinstance(h, matplotlib.collections.PathCollection)]
    directions = [sw.get("direction", "up") for sw in sweeps]
    for d in dict.fromkeys(directions):
        st = DIRECTION_STYLES.get(d, DIRECTION_STYLES["up"])
        handles.append(
            Line2D(
                [],
                [],
                color=st["color"],
                ls=st["ls"],
                marker=st["marker"],
                mfc="white",
                label=f"simulation, {st['text']}",
            )
        )
    seen = {m for sw in sweeps for m in (sw.get("morphology") or []) if m}
    for m in (k for k in PHASE_COLOURS if k in seen):
        handles.append(
            Line2D(
                [], [], ls="", marker="o", mfc=PHASE_COLOURS[m], mec="0.3", label=f"pattern: {m}"
            )
        )
    ax.legend(handles=handles, fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))


def plot_bifurcation(
    kappa: float,
    *,
    c1: float = C1_DEFAULT,
    sigma_range: tuple[float, float] | None = None,
    sweeps: Sequence[dict[str, Any]] | None = None,
    ax=None,
    title: str | None = None,
):
    """Bifurcation diagram in the style of Fig. 4: amplitude U = max u - min u.

    Analytic curves in the pattern colours (:data:`PHASE_COLOURS`): U_H (Eq. 4, stable
    solid, beyond its range dashed, unstable dotted), U_L = 2 sqrt(Sigma_e) and the flat
    film; dotted verticals, labelled, at the Eq. 3 thresholds. ``sweeps`` are dicts with
    ``sigma_e`` and ``amplitude`` lists, an optional ``direction`` ('up' or 'down': line
    colour, marker and arrows along the sweep, :data:`DIRECTION_STYLES`), an optional
    ``morphology`` list (marker fill: pattern colour) and ``label``.
    """
    fig, ax = _axes(ax, size=(8.4, 4.6))
    if kappa:  # the closed forms need one curvature h / R > 0
        b = theory.boundaries_eq3(kappa, c1)
        bu = theory.Bu_star_leading(kappa, c1)
        lo, hi = sigma_range or (2.0 * b["hexagon_onset"], 1.25 * b["bistable_labyrinth"])
        _theory_curves(ax, b, bu, lo, hi)
        _threshold_lines(ax, b, lo, hi)
    else:
        lo, hi = sigma_range or (-0.5, 8.0)
    for sweep in sweeps or ():
        _sweep_branch(ax, sweep)
    ax.set_xlim(lo, hi)
    ax.set_ylim(bottom=-0.05 * max(ax.get_ylim()[1], 1.0))
    ax.set_xlabel(r"excess stress $\Sigma_e = \sigma/\sigma_c - 1$  (dimensionless)")
    ax.set_ylabel(r"amplitude $U = \max u - \min u$  [h]")
    _bifurcation_legend(ax, list(sweeps or ()))
    where = f"$R/h$ = {1 / kappa:.4g}" if kappa else "no single curvature: no closed forms"
    ax.set_title(title or f"bifurcation diagram, {where} ($c_1$ = {c1:g})")
    return fig


def _run_title(title: str | None, scene: Any, geometry: str | None) -> str | None:
    head = scene_title(scene, geometry=geometry) if scene is not None else None
    return "\n".join(t for t in (head, title) if t) or None


def plot_run(state: Any, *, title: str | None = None, scene: Any = None):
    """The projector figure of a run's final field, for any geometry.

    Sphere: shaded 3D view and equal-area map; torus: shaded 3D view and the unrolled
    torus with its saddle side marked; planar patch: the image; 1D field: the profile.
    ``scene`` (parameters or their dict) names the scene in the title's first line,
    ``title`` (e.g. time, U and morphology) is the second.
    """
    grid = state.grid
    if hasattr(grid, "faces"):  # a triangle mesh: two opposite 3D views
        fig = plot_mesh_3d(state, views=2)
        geometry = f"triangle mesh, {grid.num_vertices} vertices"
    elif list(getattr(grid, "axes", [])) == ["theta", "phi"] and hasattr(grid, "radius"):
        fig = new_figure(10.0, 4.4)
        gs = fig.add_gridspec(1, 2, width_ratios=(1.0, 1.9))
        ax1, ax2 = fig.add_subplot(gs[0]), fig.add_subplot(gs[1])
        plot_sphere_3d(state, ax=ax1, colorbar=False)
        plot_sphere_map(state, ax=ax2, colorbar=False)
        _u_colorbar(fig, symmetric_norm(state.data), ax2, shrink=0.75)
        geometry = f"sphere $R/h$ = {grid.radius:g}" if scene is None else None
    elif hasattr(getattr(grid, "surface", None), "R2"):
        fig = new_figure(10.0, 6.6)
        gs = fig.add_gridspec(2, 1, height_ratios=(2.3, 1.0))
        ax1, ax2 = fig.add_subplot(gs[0]), fig.add_subplot(gs[1])
        plot_torus_3d(state, ax=ax1, colorbar=False)
        plot_torus_map(state, ax=ax2, colorbar=False)
        _u_colorbar(fig, symmetric_norm(state.data), [ax1, ax2], shrink=0.6)
        geometry = f"torus $R_1$ = {grid.surface.R1:g}, $R_2$ = {grid.surface.R2:g}"
    elif grid.num_axes == 2:
        fig = plot_field(state)
        geometry = "planar patch"
    else:
        fig, ax = _axes(size=(6.4, 4.0))
        ax.plot(grid.axes_coords[0], state.data, "k-")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_xlabel("r / h")
        ax.set_ylabel("u / h")
        geometry = "ball, u(r)"
    full = _run_title(title, scene, geometry)
    if full:
        fig.suptitle(full)
    return fig


def plot_sweep(rows: Sequence[Any], kappa: float | None, c1: float = C1_DEFAULT, *, ax=None):
    """Fig. 4-style diagram of a stress sweep (rows with direction, sigma_e, amplitude
    and morphology) with Eq. 4 and U_L overlaid (not without a curvature, ``kappa``
    None or 0: a flat film or a surface whose curvature varies)."""
    get = (lambda r, k: r.get(k)) if rows and isinstance(rows[0], dict) else getattr
    sweeps = []
    for direction in ("up", "down"):
        branch = [r for r in rows if get(r, "direction") == direction]
        if branch:
            sweeps.append(
                {
                    "sigma_e": [get(r, "sigma_e") for r in branch],
                    "amplitude": [get(r, "amplitude") for r in branch],
                    "morphology": [get(r, "morphology") for r in branch],
                    "direction": direction,
                }
            )
    sig = [get(r, "sigma_e") for r in rows] or [0.0, 1.0]
    span = max(max(sig) - min(sig), 1.0)
    return plot_bifurcation(
        kappa,
        c1=c1,
        sigma_range=(min(sig) - 0.05 * span, max(sig) + 0.05 * span),
        sweeps=sweeps,
        ax=ax,
    )


def _scan_label(row: dict[str, Any]) -> str:
    if row.get("status") in ("failed", "diverged") or row.get("morphology") is None:
        return "failed"
    return row["morphology"]


def plot_scan(rows: Sequence[Any], spec: Any) -> Figure:
    """Fig. 3 style diagram of a scan (rows and its ScanSpec), one panel per eta; on a
    surface whose curvature varies (no R/h), the labels over Sigma_e and eta."""
    if spec.R_over_h is None:
        return _plot_surface_scan(rows, spec)
    etas = list(spec.eta)
    fig = new_figure(8.8 * len(etas), 4.8)
    axes = np.atleast_1d(fig.subplots(1, len(etas), squeeze=False)).ravel()
    lo, hi = min(spec.R_over_h) / 1.5, max(spec.R_over_h) * 1.5
    smax = max(spec.sigma_e)
    sigma_max = smax * 1.15 if smax > 0 else 1.0
    for ax, eta in zip(axes, etas, strict=True):
        pts = [
            {"R_over_h": r["R_over_h"], "sigma_e": r["sigma_e"], "morphology": _scan_label(r)}
            for r in rows
            if r["eta"] == eta
        ]
        plot_phase_diagram(
            c1=spec.c1,
            R_over_h=(lo, hi),
            sigma_max=sigma_max,
            points=pts,
            ax=ax,
            title=f"eta = {eta:g}, {spec.geometry}, t_end = {spec.t_end:g} (c1 = {spec.c1:g})",
        )
        # the scan's radii as ticks, and the legend beside the panel, clear of the points
        ax.set_xticks(list(spec.R_over_h), [f"{R:g}" for R in spec.R_over_h])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def _plot_surface_scan(rows: Sequence[Any], spec: Any) -> Figure:
    """Labels of a scan on a surface (no single curvature, so no Eq. 3 lines): Sigma_e
    along x, eta along y, the marker in the colour of the simulated phase and the
    per-region labels (where the surface has regions) beside it."""
    fig = new_figure(8.8, 1.6 + 0.9 * len(spec.eta))
    ax = fig.add_subplot()
    for label in dict.fromkeys(_scan_label(r) for r in rows):
        sel = [r for r in rows if _scan_label(r) == label]
        ax.scatter(
            [r["sigma_e"] for r in sel],
            [r["eta"] for r in sel],
            s=140,
            c=PHASE_COLOURS.get(label, "grey"),
            edgecolors="k",
            label=label,
            zorder=3,
        )
        for r in sel:
            if r.get("regions"):
                ax.annotate(
                    r["regions"],
                    (r["sigma_e"], r["eta"]),
                    xytext=(0, 11),
                    textcoords="offset points",
                    ha="center",
                    fontsize="x-small",
                )
    ax.set_xlabel(r"excess stress $\Sigma_e$")
    ax.set_ylabel(r"$\eta = 3E_s/E_f$")
    ax.set_yticks(list(spec.eta))
    pad = 0.1 * max(max(spec.sigma_e) - min(spec.sigma_e), 1.0)
    ax.set_xlim(min(spec.sigma_e) - pad, max(spec.sigma_e) + pad)
    ax.set_title(
        f"scan on {spec.geometry} (curvature from the surface; no Eq. 3 lines), "
        f"t_end = {spec.t_end:g}"
    )
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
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
    lim = _symmetric_limit(u)
    norm = colors.Normalize(-lim, lim)
    face = _cmap()(norm(u[grid.faces].mean(axis=1)))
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
        _u_colorbar(fig, norm, axes, shrink=0.6)
    return fig


# ---------------------------------------------------------------------- continuation
_BRANCH_COLOURS = {"hexagons": "tab:blue", "stripes": "tab:red"}
_SPECIAL_MARKERS = {"fold": "o", "branch point": "s", "flat": "X"}


def _stability_runs(stable: np.ndarray) -> list[tuple[int, int, bool]]:
    """Runs (start, stop inclusive, stable) of equal stability; neighbours share ends."""
    runs, start = [], 0
    for i in range(1, len(stable) + 1):
        if i == len(stable) or stable[i] != stable[start]:
            runs.append((start, min(i, len(stable) - 1), bool(stable[start])))
            start = i
    return runs


def _draw_branches(ax, branches, special, flat, curves, p_range) -> None:
    for k, (name, arr) in enumerate(branches.items()):
        colour = _BRANCH_COLOURS.get(name, f"C{k + 2}")
        p, U, stable = np.asarray(arr["p"]), np.asarray(arr["U"]), np.asarray(arr["stable"])
        for i, (a, b, st) in enumerate(_stability_runs(stable)):
            label = f"{name}, {'stable' if st else 'unstable'}" if i < 2 else None
            ax.plot(
                p[a : b + 1], U[a : b + 1], "-" if st else "--", color=colour, lw=2.2, label=label
            )
    lo, hi = p_range
    if flat is not None:
        ax.plot([lo, flat], [0, 0], "k-", lw=2.2, label="flat film, stable")
        ax.plot([flat, hi], [0, 0], "k--", lw=2.2, label="flat film, unstable")
    seen = set()
    for sp in special:
        marker = _SPECIAL_MARKERS.get(sp["kind"], "D")
        label = sp["kind"] if sp["kind"] not in seen else None
        seen.add(sp["kind"])
        ax.plot(
            sp["p"], sp["U"], marker, ms=8, mfc="white", mec="k", mew=1.5, zorder=5, label=label
        )
    for name, curve in (curves or {}).items():
        ax.plot(curve["p"], curve["hexagons"], ":", color="tab:blue", lw=1.2, label=name)
        ax.plot(curve["p"], curve["hexagons_unstable"], ":", color="tab:blue", lw=1.2)
        ax.plot(curve["p"], curve["stripes"], ":", color="tab:red", lw=1.2)


def plot_continuation(
    branches: dict[str, dict[str, Any]],
    *,
    special: Sequence[dict[str, Any]] = (),
    flat: float | None = None,
    kappa: float | None = None,
    c1: float = C1_DEFAULT,
    curves: dict[str, dict[str, Any]] | None = None,
    parameter: str = "sigma_e",
    zoom: bool = True,
    title: str | None = None,
) -> Figure:
    """Fig. 4-style diagram of continued branches of the full GSH.

    Args:
        branches: name -> arrays ``p``, ``U`` (max u - min u) and ``stable`` per point
            (:meth:`gsh_pypde.solvers.steady.Branch.arrays`); stable parts solid,
            unstable dashed.
        special: dicts with ``kind`` ('fold', 'branch point', 'flat'), ``p``, ``U``:
            marked.
        flat: where the flat film loses stability (solid below, dashed above).
        kappa, c1: draw the paper's analytic curves (:func:`plot_bifurcation`: Eq. 4,
            U_L and the Eq. 3 thresholds, thin and pale) for comparison; None: none.
        curves: further analytic curves, name -> arrays ``p``, ``hexagons``,
            ``hexagons_unstable``, ``stripes`` (dotted).
        parameter: name of the parameter (axis label).
        zoom: add a second panel around the onset loop (Fig. 4b).
    """
    fig = Figure(figsize=(13.0 if zoom else 7.0, 5.0), layout="constrained")
    axes = fig.subplots(1, 2) if zoom else [fig.add_subplot()]
    ps = np.concatenate([np.asarray(a["p"]) for a in branches.values()] or [np.zeros(1)])
    p_range = (float(np.min(ps)), float(np.max(ps)))
    if p_range[1] - p_range[0] <= 1e-12 * max(1.0, abs(p_range[0])):  # a single point
        p_range = (p_range[0] - 0.5, p_range[1] + 0.5)
    for ax in axes:
        if kappa:
            plot_bifurcation(kappa, c1=c1, sigma_range=p_range, ax=ax)
            for line in ax.lines:
                line.set_alpha(0.35)
                line.set_linewidth(1.0)
            for text in ax.texts:  # threshold labels outside the zoom's limits: hidden
                text.set_clip_on(True)
        _draw_branches(ax, branches, special, flat, curves, p_range)
        ax.set_xlim(*p_range)
        ax.set_xlabel(r"excess stress $\Sigma_e$" if parameter == "sigma_e" else parameter)
        ax.set_ylabel(r"amplitude $U = \max u - \min u$  [h]")
    # the branches rise from the lower left: the legend lower right, above u = 0
    axes[0].legend(fontsize="x-small", loc="lower right", bbox_to_anchor=(1.0, 0.06), ncol=2)
    axes[0].set_title(title or "branches of steady states")
    if zoom:
        _zoom_onset(axes[1], branches, special, flat)
        if axes[1].get_legend() is not None:
            axes[1].get_legend().remove()
    return fig


def _zoom_onset(ax, branches, special, flat) -> None:
    """Limits of the zoom panel: the lowest fold to a little above the flat onset."""
    folds = [sp for sp in special if sp["kind"] == "fold"]
    if not folds:
        ax.set_visible(False)
        return
    lo = min(sp["p"] for sp in folds)
    ref = flat if flat is not None else 0.0
    width = ref - lo
    ax.set_xlim(lo - 0.3 * width, ref + 0.6 * width)
    u_max = max(sp["U"] for sp in folds)
    ax.set_ylim(-0.05 * u_max, 2.2 * u_max)
    ax.set_title("the onset loop (zoom)")


def plot_threshold_diagram(
    rows: Sequence[dict[str, Any]],
    *,
    c1: float = C1_DEFAULT,
    sigma_max: float = 3.0,
    ax=None,
    title: str | None = None,
):
    """Fig. 3 from continuation thresholds over R/h, with the Eq. 3 lines below.

    ``rows`` are dicts with ``R_over_h`` and the full-GSH thresholds ``gsh_hexagon_fold``
    (hexagons -> flat going down), ``gsh_flat`` (the flat onset), ``gsh_stripe_lower``
    (stripes -> hexagons going down), ``gsh_hexagon_upper`` (hexagons -> stripes going
    up) and optionally ``gsh_hexagon_restable`` / ``gsh_hexagon_upper2`` (a second window
    of stable hexagons further up); None where not reached. Radii whose hexagons have no
    fold are left blank.
    """
    R = np.array([r["R_over_h"] for r in rows], dtype=float)
    lo, hi = float(np.min(R)) / 1.3, float(np.max(R)) * 1.3
    fig = plot_phase_diagram(c1=c1, R_over_h=(lo, hi), sigma_max=sigma_max, ax=ax, title=title)
    ax = fig.axes[0] if ax is None else ax

    def col(key: str) -> np.ndarray:
        return np.array([np.nan if r.get(key) is None else r[key] for r in rows], dtype=float)

    fold, flat, s_low, h_up, again, h_up2 = (
        col(f"gsh_{k}")
        for k in (
            "hexagon_fold",
            "flat",
            "stripe_lower",
            "hexagon_upper",
            "hexagon_restable",
            "hexagon_upper2",
        )
    )
    ok = np.isfinite(fold)
    R, fold, flat, s_low, h_up, again, h_up2 = (
        a[ok] for a in (R, fold, flat, s_low, h_up, again, h_up2)
    )
    top = np.minimum(np.where(np.isfinite(h_up), h_up, sigma_max), sigma_max)
    labyr_top = np.minimum(np.where(np.isfinite(again), again, sigma_max), sigma_max)
    second_top = np.minimum(np.where(np.isfinite(h_up2), h_up2, sigma_max), sigma_max)
    has_again = np.isfinite(again) & (again < sigma_max)
    bands = (
        (fold, flat, "hexagonal", 0.12, "//", "hexagons or flat (subcritical)"),
        (flat, s_low, "hexagonal", 0.25, None, "hexagons"),
        (s_low, top, "bistable", 0.3, None, "bistable"),
        (top, labyr_top, "labyrinth", 0.2, None, "stripes"),
        (
            np.where(has_again, labyr_top, np.nan),
            np.where(has_again, second_top, np.nan),
            "bistable",
            0.3,
            "..",
            "bistable again (hexagons restabilised)",
        ),
    )
    for y0, y1, phase, alpha, hatch, label in bands:
        ax.fill_between(
            R,
            y0,
            y1,
            color=PHASE_COLOURS[phase],
            alpha=alpha,
            hatch=hatch,
            label=f"full GSH: {label}",
        )
    for y, style, name in (
        (fold, "o-", "hexagon fold"),
        (s_low, "s-", "stripes stable from"),
        (h_up, "^-", "hexagons unstable from"),
        (again, "v--", "hexagons stable again from"),
    ):
        if np.any(np.isfinite(y)):
            ax.plot(R, y, style, color="k", ms=4, lw=1, label=f"full GSH: {name}")
    off = np.isfinite(h_up) & (h_up > sigma_max) | ~np.isfinite(h_up)
    if np.any(off):
        ax.plot(
            R[off],
            np.full(off.sum(), sigma_max),
            "^",
            mfc="white",
            mec="k",
            clip_on=False,
            label=f"hexagons stable beyond {sigma_max:g}",
        )
    if np.any(np.isfinite(fold)):  # the deepest fold in view (Eq. 3's limit sits higher)
        y0, y1 = ax.get_ylim()
        ax.set_ylim(min(y0, 1.1 * float(np.nanmin(fold))), y1)
    ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig
