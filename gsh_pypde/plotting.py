"""Figures: wrinkle maps, 3D sphere and torus views, phase and bifurcation diagrams.

Colours follow the paper: inward displacement (u < 0) red, outward (u > 0) blue, on a
colour scale symmetric about u = 0 so that white is the undeformed film.

Every function draws on the ``ax`` it is given, or on a new
:class:`matplotlib.figure.Figure` (no pyplot, no backend switching), and returns the
figure; save it with ``fig.savefig(...)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib import cm, colors
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from . import theory
from .constants import C1_DEFAULT

__all__ = [
    "WRINKLE_CMAP",
    "plot_field",
    "plot_sphere_map",
    "plot_sphere_3d",
    "plot_phase_diagram",
    "plot_bifurcation",
    "plot_run",
    "plot_scan",
    "plot_sweep",
    "plot_torus_3d",
]

#: Red for inward (negative), blue for outward (positive) displacement.
WRINKLE_CMAP = "RdBu"

PHASE_COLOURS = {
    "flat": "0.6",
    "hexagonal": "tab:blue",
    "bistable": "gold",
    "hybrid": "gold",
    "labyrinth": "tab:red",
    "failed": "black",
}


def _symmetric_limit(u: np.ndarray) -> float:
    vmax = float(np.max(np.abs(u))) if u.size else 0.0
    return vmax if vmax > 0 else 1.0


def _axes(ax=None, **subplot_kw):
    if ax is None:
        fig = Figure()
        ax = fig.add_subplot(**subplot_kw)
    return ax.figure, ax


def _cmap():
    return matplotlib.colormaps[WRINKLE_CMAP]


def plot_field(field: Any, *, ax=None, title: str | None = None, colorbar: bool = True):
    """Image of a planar field (py-pde ScalarField on a 2D CartesianGrid) in h units.

    Returns the matplotlib figure.
    """
    data = np.asarray(field.data)
    if data.ndim != 2:
        raise ValueError(f"plot_field needs a 2D field, got data of shape {data.shape}")
    (x0, x1), (y0, y1) = field.grid.axes_bounds
    fig, ax = _axes(ax)
    vmax = _symmetric_limit(data)
    im = ax.imshow(
        data.T,
        origin="lower",
        extent=(x0, x1, y0, y1),
        cmap=WRINKLE_CMAP,
        vmin=-vmax,
        vmax=vmax,
        interpolation="bilinear",
    )
    ax.set_xlabel("x / h")
    ax.set_ylabel("y / h")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)
    if colorbar:
        fig.colorbar(im, ax=ax, label="u / h  (red inward, blue outward)")
    return fig


#: Sphere fields are drawn on a grid of at least this many rings (spectral resampling).
SPHERE_PLOT_NLAT = 180


def _sphere_arrays(field: Any = None, theta=None, phi=None, data=None, radius=None):
    if field is not None:
        grid = field.grid
        theta, phi = grid.axes_coords
        data = field.data
        radius = getattr(grid, "radius", radius)
        if hasattr(grid, "resample") and theta.size < SPHERE_PLOT_NLAT:
            # band-limited field: evaluate it exactly on a finer grid for a smooth image
            fine = type(grid)(
                radius=grid.radius,
                lmax=grid.lmax,
                nlat=SPHERE_PLOT_NLAT,
                nphi=2 * SPHERE_PLOT_NLAT,
            )
            data = grid.resample(np.ascontiguousarray(data), fine)
            theta, phi = fine.axes_coords
    if theta is None or phi is None or data is None:
        raise ValueError("give a sphere field, or theta, phi and data arrays")
    data = np.asarray(data, dtype=float)
    theta = np.asarray(theta, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if data.shape != (theta.size, phi.size):
        raise ValueError(
            f"data of shape {data.shape} does not match theta ({theta.size}) x phi ({phi.size})"
        )
    return theta, phi, data, radius


def plot_sphere_map(
    field: Any = None,
    *,
    theta=None,
    phi=None,
    data=None,
    ax=None,
    title: str | None = None,
    colorbar: bool = True,
):
    """Latitude-longitude map of a field on a sphere (theta = colatitude, phi = longitude)."""
    theta, phi, data, _ = _sphere_arrays(field, theta, phi, data)
    fig, ax = _axes(ax)
    vmax = _symmetric_limit(data)
    lat = 90.0 - np.degrees(theta)
    lon = np.degrees(phi)
    im = ax.pcolormesh(lon, lat, data, cmap=WRINKLE_CMAP, vmin=-vmax, vmax=vmax, shading="nearest")
    ax.set_xlabel("longitude phi [deg]")
    ax.set_ylabel("latitude 90 - theta [deg]")
    ax.set_xlim(0, 360)
    ax.set_ylim(-90, 90)
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)
    if colorbar:
        fig.colorbar(im, ax=ax, shrink=0.7, label="u / h  (red inward, blue outward)")
    return fig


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
    exaggerate: float = 0.0,
):
    """3D view of the sphere coloured by u; ``exaggerate`` > 0 also displaces the surface
    radially by ``exaggerate * u`` in units of the radius (0: colour only)."""
    theta, phi, data, radius = _sphere_arrays(field, theta, phi, data)
    # close the surface in phi and at the poles for a seamless picture
    th = np.concatenate(([0.0], theta, [np.pi]))
    ph = np.concatenate((phi, [phi[0] + 2 * np.pi]))
    u = np.concatenate((data, data[:, :1]), axis=1)
    u = np.concatenate(
        (np.full((1, u.shape[1]), data[0].mean()), u, np.full((1, u.shape[1]), data[-1].mean()))
    )
    r = 1.0 + exaggerate * u / (radius or 1.0)
    T, P = np.meshgrid(th, ph, indexing="ij")
    x, y, z = r * np.sin(T) * np.cos(P), r * np.sin(T) * np.sin(P), r * np.cos(T)
    fig, ax = _axes(ax, projection="3d")
    vmax = _symmetric_limit(data)
    norm = colors.Normalize(-vmax, vmax)
    cmap = _cmap()
    ax.plot_surface(
        x,
        y,
        z,
        facecolors=cmap(norm(u)),
        rstride=1,
        cstride=1,
        linewidth=0,
        antialiased=False,
        shade=False,
    )
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    if title:
        ax.set_title(title)
    if colorbar:
        fig.colorbar(
            cm.ScalarMappable(norm=norm, cmap=cmap),
            ax=ax,
            shrink=0.6,
            label="u / h  (red inward, blue outward)",
        )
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
    fig, ax = _axes(ax)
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

    Analytic curves: U_H (Eq. 4, stable and unstable branches), U_L = 2 sqrt(Sigma_e)
    and the flat film; dotted verticals at the Eq. 3 thresholds. ``sweeps`` are dicts
    with ``sigma_e`` and ``amplitude`` lists and an optional ``direction`` ('up' or
    'down') and ``label``.
    """
    fig, ax = _axes(ax)
    b = theory.boundaries_eq3(kappa, c1)
    bu = theory.Bu_star_leading(kappa, c1)
    lo, hi = sigma_range or (2.0 * b["hexagon_onset"], 1.25 * b["bistable_labyrinth"])
    s0 = theory.hexagon_existence_threshold(bu)
    # solid: stable (SI Eq. 75), dashed: unstable
    s_lab = b["bistable_labyrinth"]
    s_h = np.linspace(max(lo, s0), min(hi, s_lab), 400)
    ax.plot(s_h, theory.U_hexagon(s_h, bu), "b-", label=r"$U_H$ (Eq. 4)")
    if hi > s_lab:
        s_h = np.linspace(s_lab, hi, 100)
        ax.plot(s_h, theory.U_hexagon(s_h, bu), "b--", lw=1)
    s_u = np.linspace(max(lo, s0), 0.0, 100)
    if s_u.size and s_u[0] < 0:
        ax.plot(s_u, theory.U_hexagon(s_u, bu, branch="unstable"), "b--", lw=1)
    s_hex = min(b["hexagon_bistable"], hi)
    s_l = np.linspace(0.0, s_hex, 200)
    ax.plot(s_l, theory.U_labyrinth(s_l), "r--", lw=1)
    s_l = np.linspace(s_hex, hi, 400)
    ax.plot(s_l, theory.U_labyrinth(s_l), "r-", label=r"$U_L = 2\sqrt{\Sigma_e}$")
    ax.plot([lo, 0.0], [0.0, 0.0], "k-", lw=1)
    ax.plot([0.0, hi], [0.0, 0.0], "k--", lw=1)
    for key in ("hexagon_onset", "hexagon_bistable", "bistable_labyrinth"):
        ax.axvline(b[key], color="0.6", ls=":", lw=1)
    for sweep in sweeps or ():
        direction = sweep.get("direction", "up")
        ax.plot(
            sweep["sigma_e"],
            sweep["amplitude"],
            "o-" if direction == "up" else "s-",
            color="tab:blue" if direction == "up" else "tab:red",
            ms=4,
            label=sweep.get("label", f"simulation ({direction})"),
        )
    ax.set_xlim(lo, hi)
    ax.set_xlabel(r"excess stress $\Sigma_e$")
    ax.set_ylabel(r"amplitude $U = \max u - \min u$  [h]")
    ax.legend(fontsize="small", loc="upper left")
    ax.set_title(title or f"bifurcation diagram, R/h = {1 / kappa:g}")
    return fig


def plot_torus_3d(
    field: Any, *, ax=None, title: str | None = None, stride: int = 1, colorbar: bool = True
):
    """3D view of a torus field: inward (u < 0) red, outward blue (symmetric scale)."""
    grid = field.grid
    x, y, z = grid.cartesian_coordinates()
    u = field.data

    def closed(arr):
        arr = np.concatenate([arr, arr[:1]], axis=0)
        return np.concatenate([arr, arr[:, :1]], axis=1)[::stride, ::stride]

    lim = _symmetric_limit(u)
    norm = colors.Normalize(-lim, lim)
    face = _cmap()(norm(closed(u)))
    fig, ax = _axes(ax, projection="3d")
    ax.plot_surface(
        closed(x),
        closed(y),
        closed(z),
        facecolors=face,
        rstride=1,
        cstride=1,
        linewidth=0,
        antialiased=False,
        shade=False,
    )
    r = float(np.max(np.abs(x)))
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_zlim(-r / 2, r / 2)
    ax.set_box_aspect((1, 1, 0.5), zoom=1.4)
    ax.view_init(elev=40, azim=-60)
    ax.set_axis_off()
    if title:
        ax.set_title(title)
    if colorbar:
        fig.colorbar(
            cm.ScalarMappable(norm=norm, cmap=_cmap()),
            ax=ax,
            shrink=0.6,
            label="u / h  (red inward, blue outward)",
        )
    return fig


def plot_run(state: Any, *, title: str | None = None):
    """The picture of a run's final field, for any geometry: a map and a 3D view on the
    sphere, a 3D view on a torus, an image of a planar patch, a profile of a 1D field."""
    grid = state.grid
    if list(getattr(grid, "axes", [])) == ["theta", "phi"] and hasattr(grid, "radius"):
        fig = Figure(figsize=(11, 4.5))
        ax1 = fig.add_subplot(1, 2, 1)
        ax2 = fig.add_subplot(1, 2, 2, projection="3d")
        plot_sphere_map(state, ax=ax1, title=title)
        plot_sphere_3d(state, ax=ax2, colorbar=False)
        return fig
    if hasattr(grid, "surface"):
        return plot_torus_3d(state, title=title)
    if grid.num_axes == 2:
        return plot_field(state, title=title)
    fig, ax = _axes()
    ax.plot(grid.axes_coords[0], state.data, "k-")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("r / h")
    ax.set_ylabel("u / h")
    if title:
        ax.set_title(title)
    return fig


def plot_sweep(rows: Sequence[Any], kappa: float, c1: float = C1_DEFAULT, *, ax=None):
    """Fig. 4-style diagram of a stress sweep (rows with direction, sigma_e, amplitude)
    with Eq. 4 and U_L overlaid."""
    get = (lambda r, k: r[k]) if rows and isinstance(rows[0], dict) else getattr
    sweeps = []
    for direction in ("up", "down"):
        branch = [r for r in rows if get(r, "direction") == direction]
        if branch:
            sweeps.append(
                {
                    "sigma_e": [get(r, "sigma_e") for r in branch],
                    "amplitude": [get(r, "amplitude") for r in branch],
                    "direction": direction,
                    "label": "simulation, Sigma_e "
                    + ("increasing" if direction == "up" else "decreasing"),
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
    """Fig. 3 style diagram of a scan (rows and its ScanSpec), one panel per eta."""
    etas = list(spec.eta)
    fig = Figure(figsize=(8.8 * len(etas), 4.8), layout="constrained")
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
        _draw_branches(ax, branches, special, flat, curves, p_range)
        ax.set_xlim(*p_range)
        ax.set_xlabel(r"excess stress $\Sigma_e$" if parameter == "sigma_e" else parameter)
        ax.set_ylabel(r"amplitude $U = \max u - \min u$  [h]")
    axes[0].legend(fontsize="x-small", loc="upper left", ncol=2)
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
