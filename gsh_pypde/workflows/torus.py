r"""GSH wrinkling on a torus (SI Fig. S2): run, regional morphology, 3D view.

:func:`run_torus` solves the full GSH of SI Eq. 34 (:mod:`gsh_pypde.surfaces`) on a
:class:`~gsh_pypde.surfaces.Torus` with the ETD stepper of
:mod:`gsh_pypde.solvers.revolution` and reports the morphology of the inner saddle
region (:math:`\cos\theta_2 < 0`, :math:`\mathcal K < 0`) and the outer region
(:math:`\cos\theta_2 > 0`, :math:`\mathcal K > 0`) with :func:`regional_morphology`.

Regional morphology (a heuristic, stated here so the numbers can be judged): the
inward set :math:`\{u < \ell\}` with :math:`\ell = 0.35\, u_{min}` (:math:`u_{min}` the
0.1 % quantile of u) is split into connected components (periodic in both angles).
A component with area below :math:`0.6\lambda^2` is a *dimple* (isolated inward
dimple of a hexagonal pattern), a larger one a *valley* (elongated, labyrinth-like).
Per region: the number of dimples per :math:`\lambda^2` of surface, the fraction of the
inward area covered by dimples, and the count of inward local minima per
:math:`\lambda^2`. A component belongs to the region holding most of its area. Labels:
``"hexagons"`` for a dimple area fraction >= 0.9, ``"labyrinth"`` for <= 0.3, else
``"mixed"`` (the thresholds are conventions; the fractions are the measurement).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from pde.fields import ScalarField

from ..grids.revolution import SurfaceOfRevolutionGrid, grid_for_wavelength
from ..solvers.revolution import RevolutionETDSolver
from ..surfaces import SurfaceGSH, SurfaceGSHPDE, Torus

#: Fig. S2 of the paper: raw coefficients of the caption, (a)-(c).
FIG_S2 = {
    "R1": 80.0,
    "R2": 16.0,
    "gamma0": -0.079,
    "c": 0.075,
    "nu": 0.5,
    "a_values": (0.017, 0.016, 0.007),
}


def _label_periodic(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Connected components (4-neighbour) of a mask periodic in both axes."""
    from scipy import ndimage

    lab, n = ndimage.label(mask)
    parent = np.arange(n + 1)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a_edge, b_edge in ((lab[0], lab[-1]), (lab[:, 0], lab[:, -1])):
        for la, lb in zip(a_edge, b_edge, strict=True):
            if la and lb:
                ra, rb = find(la), find(lb)
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(i) for i in range(n + 1)])
    uniq, inv = np.unique(roots, return_inverse=True)
    return inv[lab], len(uniq) - 1


def regional_morphology(
    u: np.ndarray,
    grid: SurfaceOfRevolutionGrid,
    wavelength: float,
    *,
    flat_threshold: float | None = None,
) -> dict[str, Any]:
    """Inner/outer morphology of torus field data `u` (module docstring).

    A region whose peak-to-peak amplitude is below ``flat_threshold`` (default 1e-2 of
    the wavelength, i.e. a slope below ~1 %) is labelled ``"flat"``.
    """
    from scipy import ndimage

    u = np.asarray(u, dtype=float)
    area = np.outer(*grid.cell_volume_data)
    cos2 = np.cos(grid.axes_coords[1])
    inner = np.broadcast_to(cos2 < 0, u.shape)
    lam2 = wavelength**2
    umin = float(np.quantile(u, 0.001))
    out: dict[str, Any] = {"level": 0.35 * umin, "u_min": float(u.min()), "u_max": float(u.max())}
    if umin >= -1e-6:
        for name in ("inner", "outer"):
            out[name] = {"dimples_per_lambda2": 0.0, "dimple_area_fraction": float("nan")}
        return out
    lab, n = _label_periodic(u < 0.35 * umin)
    comp_area = ndimage.sum(area, lab, index=np.arange(1, n + 1))
    comp_inner = ndimage.sum(area * inner, lab, index=np.arange(1, n + 1))
    is_inner = comp_inner > 0.5 * comp_area
    is_dimple = comp_area < 0.6 * lam2
    wrapped = np.pad(u, 1, mode="wrap")
    minima = ndimage.minimum_filter(wrapped, size=3, mode="wrap")[1:-1, 1:-1] == u
    minima &= u < 0.35 * umin
    for name, sel, reg in (("inner", is_inner, inner), ("outer", ~is_inner, ~inner)):
        reg_area = float(np.sum(area[reg]))
        inward = float(np.sum(comp_area[sel]))
        dimple = float(np.sum(comp_area[sel & is_dimple]))
        out[name] = {
            "area": reg_area,
            "dimples": int(np.sum(sel & is_dimple)),
            "valleys": int(np.sum(sel & ~is_dimple)),
            "dimples_per_lambda2": float(np.sum(sel & is_dimple)) * lam2 / reg_area,
            "dimple_area_fraction": dimple / inward if inward > 0 else float("nan"),
            "minima_per_lambda2": float(np.sum(minima & reg)) * lam2 / reg_area,
        }
        frac = out[name]["dimple_area_fraction"]
        out[name]["label"] = (
            "hexagons" if frac >= 0.9 else ("labyrinth" if frac <= 0.3 else "mixed")
        )
        amp = float(np.ptp(u[reg])) if np.any(reg) else 0.0
        out[name]["amplitude"] = amp
        if amp < (1e-2 * wavelength if flat_threshold is None else flat_threshold):
            out[name]["label"] = "flat"
    return out


def run_torus(
    *,
    R1: float = 80.0,
    R2: float = 16.0,
    gamma0: float = -0.079,
    a: float = 0.017,
    c: float = 0.075,
    nu: float = 0.5,
    gamma2: float = 1.0 / 12.0,
    b: float | str = 0.0,
    t_end: float = 3000.0,
    points_per_wavelength: float = 6.0,
    n1: int | None = None,
    n2: int | None = None,
    tolerance: float = 1e-4,
    dt: float | None = None,
    amplitude: float = 0.01,
    seed: int = 0,
    initial: ScalarField | None = None,
    tracker: Any = None,
) -> dict[str, Any]:
    """Solve the GSH (SI Eq. 34) on a torus from small random noise.

    Args:
        R1, R2: major and minor radius in units of h.
        gamma0, a, c, nu, gamma2, b: coefficients (raw, as Fig. S2's caption; b is 0
            as in the paper, or ``"local"`` for SI Eq. 33c).
        t_end: simulated time (units of mu h).
        points_per_wavelength: grid density used when n1/n2 are not given (odd sizes).
        n1, n2: explicit grid sizes (odd).
        tolerance: adaptive-step tolerance; ``dt`` forces fixed steps instead.
        amplitude, seed: initial noise (uniform in [-amplitude, amplitude]).
        initial: start field instead of noise (e.g. the previous stress in a sweep).
        tracker: py-pde trackers passed to ``solve``.

    Returns:
        dict with ``field`` (final :class:`~pde.fields.ScalarField`), ``grid``,
        ``model``, ``morphology`` (:func:`regional_morphology`), ``energy``,
        ``wall_time``, ``solver_info``.
    """
    model = SurfaceGSH(gamma0=gamma0, a=a, c=c, gamma2=gamma2, b=b, nu=nu)
    surface = Torus(R1, R2)
    if initial is not None:
        grid = initial.grid
    elif n1 is None or n2 is None:
        grid = grid_for_wavelength(
            surface, model.wavelength, points_per_wavelength=points_per_wavelength
        )
        grid = SurfaceOfRevolutionGrid(surface, n1 or grid.n1, n2 or grid.n2)
    else:
        grid = SurfaceOfRevolutionGrid(surface, n1, n2)
    if initial is None:
        rng = np.random.default_rng(seed)
        state = ScalarField(grid, rng.uniform(-amplitude, amplitude, grid.shape))
    else:
        state = initial.copy()
    eq = SurfaceGSHPDE(model)
    solver = RevolutionETDSolver(eq, tolerance=tolerance)
    from pde import Controller

    ctrl = Controller(solver, t_range=float(t_end), tracker=tracker)
    tic = time.perf_counter()
    final = ctrl.run(state, dt=dt)
    wall = time.perf_counter() - tic
    return {
        "field": final,
        "grid": grid,
        "model": model,
        "morphology": regional_morphology(final.data, grid, model.wavelength),
        "energy": eq.energy(final),
        "wall_time": wall,
        "solver_info": dict(solver.info),
    }


def plot_torus_3d(field: ScalarField, *, ax=None, title: str | None = None, stride: int = 1):
    """3D view of a torus field: inward (u < 0) red, outward blue ('RdBu', symmetric)."""
    import matplotlib.pyplot as plt
    from matplotlib import colors

    grid = field.grid
    x, y, z = grid.cartesian_coordinates()
    u = field.data

    def closed(arr):
        arr = np.concatenate([arr, arr[:1]], axis=0)
        return np.concatenate([arr, arr[:, :1]], axis=1)[::stride, ::stride]

    lim = float(np.max(np.abs(u))) or 1.0
    cmap = plt.get_cmap("RdBu")
    face = cmap(colors.Normalize(-lim, lim)(closed(u)))
    if ax is None:
        fig = plt.figure(figsize=(9, 6))
        ax = fig.add_subplot(projection="3d")
        fig.subplots_adjust(0, 0, 1, 1)
    ax.plot_surface(
        closed(x), closed(y), closed(z), facecolors=face, rstride=1, cstride=1,
        linewidth=0, antialiased=False, shade=False,
    )  # fmt: skip
    r = float(np.max(np.abs(x)))
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_zlim(-r / 2, r / 2)
    ax.set_box_aspect((1, 1, 0.5), zoom=1.4)
    ax.view_init(elev=40, azim=-60)
    ax.set_axis_off()
    if title:
        ax.set_title(title)
    return ax


def fig_s2(
    *, t_end: float = 3000.0, points_per_wavelength: float = 6.0, seed: int = 0, **kwargs
) -> list[dict[str, Any]]:
    """The three Fig. S2 runs (a = 0.017, 0.016, 0.007), each from noise."""
    p = FIG_S2
    return [
        run_torus(
            R1=p["R1"],
            R2=p["R2"],
            gamma0=p["gamma0"],
            c=p["c"],
            nu=p["nu"],
            a=a,
            t_end=t_end,
            points_per_wavelength=points_per_wavelength,
            seed=seed,
            **kwargs,
        )  # fmt: skip
        for a in p["a_values"]
    ]


def summary_line(res: dict[str, Any]) -> str:
    """One line per run: a, regional labels and numbers."""
    mo, mod = res["morphology"], res["model"]
    parts = [f"a = {mod.a:g}"]
    for name in ("inner", "outer"):
        r = mo[name]
        parts.append(
            f"{name}: {r.get('label', 'flat')} (dimples/lambda^2 "
            f"{r['dimples_per_lambda2']:.3f}, dimple area fraction "
            f"{r['dimple_area_fraction']:.2f})"
        )
    return "; ".join(parts) + f"; u in [{mo['u_min']:.3f}, {mo['u_max']:.3f}]"


__all__ = [
    "FIG_S2",
    "fig_s2",
    "plot_torus_3d",
    "regional_morphology",
    "run_torus",
    "run_torus_scene",
    "summary_line",
]


def run_torus_scene(
    out: str | None,
    *,
    R1: float = 80.0,
    R2: float = 16.0,
    gamma0: float = -0.079,
    a: float = 0.017,
    c: float = 0.075,
    nu: float = 0.5,
    t_end: float = 3000.0,
    tolerance: float = 1e-4,
    dt: float | None = None,
    seed: int = 0,
    points_per_wavelength: float = 6.0,
    log=None,
) -> dict[str, Any]:
    """:func:`run_torus` with the files of ``gsh-pypde run`` written to ``out``.

    ``summary.json`` (energy, amplitude, u_min, u_max, t_end, steps, wall_time_s, the
    coefficients, the model, the resolution and the morphology split into the inner
    saddle region and the outer region), ``field.h5``, ``timeseries.csv`` and
    ``field.png`` (3D view, inward red). No resume: a torus run starts afresh.
    """
    import csv
    import json
    import math
    import os
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from pde.trackers import CallbackTracker

    for name, value in (("R1", R1), ("R2", R2), ("t_end", t_end), ("tolerance", tolerance)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} is out of range (allowed: {name} > 0)")
    if R2 >= R1:
        raise ValueError(f"R2 = {R2!r} must be smaller than R1 = {R1!r} (a ring torus)")
    log = log or (lambda msg: None)
    rows: list[dict[str, float]] = []
    eq_holder: dict[str, Any] = {}

    def record(field, t):
        u = field.data
        row = {"t": float(t), "amplitude": float(np.ptp(u))}
        row.update(u_min=float(u.min()), u_max=float(u.max()))
        if "eq" in eq_holder:
            row["energy"] = float(eq_holder["eq"].energy(field))
        rows.append(row)

    tracker = CallbackTracker(record, interrupts=t_end / 100.0)
    from ..surfaces import SurfaceGSH, SurfaceGSHPDE

    eq_holder["eq"] = SurfaceGSHPDE(SurfaceGSH(gamma0=gamma0, a=a, c=c, nu=nu))
    log(f"model: torus R1 = {R1:g} h, R2 = {R2:g} h, general GSH (SI Eq. 34)")
    res = run_torus(
        R1=R1,
        R2=R2,
        gamma0=gamma0,
        a=a,
        c=c,
        nu=nu,
        t_end=t_end,
        tolerance=tolerance,
        dt=dt,
        seed=seed,
        points_per_wavelength=points_per_wavelength,
        tracker=tracker,
    )
    field = res["field"]
    u = field.data
    grid = res["grid"]
    info = res["solver_info"]
    summary = {
        "status": "finished",
        "t_end": float(t_end),
        "steps": info.get("steps"),
        "wall_time_s": float(res["wall_time"]),
        "energy": float(res["energy"]),
        "amplitude": float(np.ptp(u)),
        "u_min": float(u.min()),
        "u_max": float(u.max()),
        "parameters": {"gamma0": gamma0, "a": a, "c": c, "nu": nu, "R1": R1, "R2": R2},
        "model": {"geometry": "torus", "description": summary_line(res)},
        "resolution": {
            "shape": list(grid.shape),
            "points_per_wavelength": points_per_wavelength,
            "reason": f"{points_per_wavelength:g} points per wavelength, odd counts",
        },
        "morphology": res["morphology"],
    }
    if out is not None:
        from .run import _jsonable, _write_atomic_field

        out_dir = Path(out)
        out_dir.mkdir(parents=True, exist_ok=True)
        _write_atomic_field(field, out_dir / "field.h5", float(t_end))
        keys = ["t", "energy", "amplitude", "u_min", "u_max"]
        with (out_dir / "timeseries.csv").open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)
        fig = plot_torus_3d(field, title=summary_line(res).split(";")[0]).figure
        fig.savefig(out_dir / "field.png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        tmp = out_dir / "summary.json.tmp"
        tmp.write_text(json.dumps(_jsonable(summary), indent=2))
        os.replace(tmp, out_dir / "summary.json")
    return summary
