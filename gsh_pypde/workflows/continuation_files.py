"""The files of a continuation: branch tables, special points and their states, the summary
the energies and Maxwell points, and the bifurcation diagram.

What :func:`~gsh_pypde.workflows.continuation.run_continuation` writes into its output
directory (:func:`write_outputs`), the JSON summary (:func:`summary`, also what
``continue --json`` prints) and the Fig. 4-style figure (:func:`figure`). Nothing here
computes a branch: everything is read from a
:class:`~gsh_pypde.workflows.continuation.ContinuationResult`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pde as pypde
from matplotlib.figure import Figure

from .. import plotting, theory
from ..solvers.steady import Branch, ContinuationSettings
from ..tools.io import (
    claim_output_dir,
    settings_digest,
    write_csv_atomic,
    write_field,
    write_figure,
    write_json_atomic,
)
from .continuation_converge import CONVERGE_COLUMNS

if TYPE_CHECKING:
    from .continuation import ContinuationResult, ContinuationSpec

__all__ = [
    "BRANCH_COLUMNS",
    "SETTINGS_FILE",
    "claim_continuation_dir",
    "BLOCH_COLUMNS",
    "MAXWELL_COLUMNS",
    "UNIFORM_COLUMNS",
    "default_out",
    "energy_figure",
    "figure",
    "summary",
    "write_outputs",
]

#: columns of the per-branch CSV files
BRANCH_COLUMNS = (
    "index",
    "p",
    "U",
    "u_min",
    "u_max",
    "mean",
    "energy_density",
    "stable",
    "n_unstable",
    "leading_eigenvalue",
    "residual",
)


def _figure_data(result: ContinuationResult) -> dict[str, Any]:
    """Plain arrays and special points for :func:`gsh_pypde.plotting.plot_continuation`."""
    branches = {name: _with_flat_ends(b) for name, b in result.branches.items()}
    special = [
        {"branch": name, **sp.to_dict()}
        for name, b in result.branches.items()
        for sp in b.special
        if sp.kind != "end"
    ]
    flat = result.flat.get("p")
    curves = {}
    if result.spec.parameter == "sigma_e" and result.params.kappa:
        s = _resonant_samples(result.params, result.p_range)
        amp = theory.resonant_amplitudes(result.params, s)
        curves = {"resonant normal form": {"p": s, **amp}}
    return {"branches": branches, "special": special, "flat": flat, "curves": curves}


#: samples of the resonant normal form's curves: over the range, and as many between its
#: hexagon fold and the flat onset, clustered at the fold (U rises like a square root)
RESONANT_SAMPLES = 400


def _resonant_samples(params: Any, p_range: tuple[float, float]) -> np.ndarray:
    """Stresses at which the resonant normal form is drawn: the range, and densely from
    its hexagon fold (where its two hexagon roots meet) to the flat onset."""
    lo, hi = p_range
    res = theory.resonant_normal_form(params)
    fold, onset = float(res["hexagon_onset"]), float(res["flat"])
    s = np.linspace(lo, hi, RESONANT_SAMPLES)
    if lo < fold < hi and fold < onset:
        t = np.linspace(0.0, 1.0, RESONANT_SAMPLES)[1:]
        s = np.union1d(s[s > fold], fold + (min(onset, hi) - fold) * t**2)
    return s


def _with_flat_ends(branch: Branch) -> dict[str, np.ndarray]:
    """Arrays p, U, stable with the points where the branch meets u = 0 added at its ends
    (for drawing: the branch is followed until a step away from the flat film)."""
    arr = branch.arrays()
    p, U, st = list(arr["p"]), list(arr["U"]), list(arr["stable"])
    last = len(branch.points) - 1
    for sp in branch.special:
        if sp.kind != "flat" or not p:
            continue
        if sp.index == 0:
            p, U, st = [sp.p, *p], [0.0, *U], [st[0], *st]
        elif sp.index == last:
            p, U, st = [*p, sp.p], [*U, 0.0], [*st, st[-1]]
    return {"p": np.array(p), "U": np.array(U), "stable": np.array(st, dtype=bool)}


def figure(result: ContinuationResult):
    """The Fig. 4-style diagram of a result (a matplotlib Figure)."""
    data = _figure_data(result)
    params = result.params
    parameter = result.spec.parameter
    return plotting.plot_continuation(
        data["branches"],
        special=data["special"],
        flat=data["flat"],
        kappa=params.kappa if parameter == "sigma_e" else None,
        c1=params.c1,
        curves=data["curves"],
        parameter="mu = a_c - a" if parameter == "mu" else parameter,
        title=_title(result),
    )


def _title(result: ContinuationResult) -> str:
    """``continuation, <surface>, <scene>``: the cell (planar or R/h) or the stored
    surface, the material constant or the raw coefficients."""
    params = result.params
    grid = next(iter(result.grids.values()), None)
    if grid is not None and not isinstance(grid, pypde.CartesianGrid):
        where = f"on a {type(grid).__name__}"
    elif params.radius:
        where = f"R/h = {params.radius:g} ({result.spec.cell} cell)"
    else:
        where = f"planar ({result.spec.cell} cell)"
    if params.eta is not None:
        scene = f"eta = {params.eta:g}"
    else:
        scene = f"gamma0 = {params.gamma0:g}, c = {params.c:g}, b = {params.b:g}"
    return f"continuation, {where}, {scene}"


def summary(result: ContinuationResult) -> dict[str, Any]:
    """Everything but the arrays, JSON-ready."""
    branches = {}
    for name, b in result.branches.items():
        arr = b.arrays()
        stabs = [q.stability for q in b.points if q.stability is not None]
        branches[name] = {
            "status": result.halves.get(name, {}),
            "points": len(b.points),
            "wall_time_s": b.wall_time,
            "rate_evaluations": b.evaluations,
            "max_newton_residual": float(np.max(arr["residual"])) if b.points else None,
            "max_symmetry_residual": max(
                (max(s.symmetry_residuals, default=0.0) for s in stabs), default=None
            ),
            "max_eigen_residual": max((s.residual for s in stabs), default=None),
            "symmetry_modes": stabs[0].symmetry_modes if stabs else [],
            "perturbations": result.perturbations.get(name),
            "special_points": [sp.to_dict() for sp in b.special],
        }
    return {
        "status": result.status,
        "message": result.message,
        "parameter": result.spec.parameter,
        "range": list(result.p_range),
        "start": result.p_start,
        "cell": result.spec.cell,
        "ppw": result.spec.ppw,
        "wall_time_s": result.wall_time,
        "parameters": result.params.to_dict(),
        "branches": branches,
        "flat": result.flat,
        "thresholds": _thresholds_with_resolution(result),
        "maxwell_points": [c.to_dict() for c in result.maxwell],
        "maxwell_relaxed": result.maxwell_relaxed,
        "uniform_state": _uniform_summary(result),
        "bloch": {
            name: {"n_q": b["n_q"], "modes": b["modes"], "limits": b["limits"]}
            for name, b in result.bloch.items()
        },
        "resolution": result.converged,
        "closed_forms": result.closed_forms(),
        "newton_tolerance": ContinuationSettings().newton_tol,
    }


def _thresholds_with_resolution(result: ContinuationResult) -> dict[str, Any]:
    """The thresholds; with ``--converge`` each with ``resolution``: the value at the
    finest resolution computed, its ppw, the last change and whether it converged."""
    out = {k: dict(v) for k, v in result.thresholds.items()}
    for e in (result.converged or {}).get("thresholds", []):
        if e.get("threshold") in out:
            out[e["threshold"]]["resolution"] = {
                k: e[k] for k in ("value", "ppw", "change", "converged", "values", "note")
            }
    return out


def _converged_rows(result: ContinuationResult) -> list[dict[str, Any]]:
    """Rows of ``thresholds_converged.csv`` (:data:`CONVERGE_COLUMNS`)."""
    rows = []
    for e in (result.converged or {}).get("thresholds", []):
        row = {k: e.get(k) for k in CONVERGE_COLUMNS}
        row["ppw_levels"] = " ".join(f"{p:g}" for p, _ in e["values"])
        row["values"] = " ".join("none" if v is None else repr(v) for _, v in e["values"])
        rows.append(row)
    return rows


#: columns of ``maxwell_points.csv``
MAXWELL_COLUMNS = (
    "first",
    "second",
    "p",
    "p_linear",
    "error",
    "method",
    "energy_density",
    "U_first",
    "U_second",
    "stable_first",
    "stable_second",
    "lower_above",
)
#: columns of ``branch_uniform.csv``
UNIFORM_COLUMNS = ("index", "p", "u0", "energy_density", "leading_eigenvalue", "stable")


def _uniform_summary(result: ContinuationResult) -> dict[str, Any] | None:
    """Where the uniform state exists and where it is linearly stable (None: no uniform
    state on this domain)."""
    ub = result.uniform
    if ub is None:
        return None
    exists, stable = np.isfinite(ub["u0"]), ub["stable"]

    def span(mask: np.ndarray) -> list[float] | None:
        return [float(ub["p"][mask].min()), float(ub["p"][mask].max())] if mask.any() else None

    return {"exists": span(exists), "stable": span(stable), "points": int(ub["p"].size)}


def _maxwell_rows(result: ContinuationResult) -> list[dict[str, Any]]:
    rows = []
    for c in result.maxwell:
        a, b = c.first, c.second
        rows.append(
            {
                "first": a,
                "second": b,
                "p": c.p,
                "p_linear": c.p_linear,
                "error": c.error,
                "method": c.method,
                "energy_density": c.energy_density,
                "U_first": c.U[a],
                "U_second": c.U[b],
                "stable_first": c.stable[a],
                "stable_second": c.stable[b],
                "lower_above": c.lower_above,
            }
        )
    return rows


def _write_energies(result: ContinuationResult, out: Path) -> list[str]:
    """``maxwell_points.csv``, ``branch_uniform.csv`` (if the domain has a uniform
    state) and ``energies.png``."""
    write_csv_atomic(out / "maxwell_points.csv", _maxwell_rows(result), MAXWELL_COLUMNS)
    files = ["maxwell_points.csv"]
    ub = result.uniform
    if ub is not None:
        rows = [
            {"index": i, **{k: ub[k][i] for k in UNIFORM_COLUMNS[1:]}} for i in range(ub["p"].size)
        ]
        write_csv_atomic(out / "branch_uniform.csv", rows, UNIFORM_COLUMNS)
        files.append("branch_uniform.csv")
    if any(b.points for b in result.branches.values()):
        write_figure(energy_figure(result), out / "energies.png")
        files.append("energies.png")
    return files


#: columns of ``bloch_<name>.csv``
BLOCH_COLUMNS = ("index", "p", "max_rate", "q_x_over_k_c", "q_y_over_k_c", "stable")


def _write_bloch(result: ContinuationResult, out: Path) -> list[str]:
    """``bloch_<name>.csv``: the largest Bloch growth rate of every point and its q."""
    files = []
    for name, b in result.bloch.items():
        arr = b["arrays"]
        q = arr["q_over_k"]
        rows = [
            {
                "index": i,
                "p": arr["p"][i],
                "max_rate": arr["max_rate"][i],
                "q_x_over_k_c": q[i, 0],
                "q_y_over_k_c": q[i, 1] if q.shape[1] > 1 else 0.0,
                "stable": bool(arr["stable"][i]),
            }
            for i in range(arr["p"].size)
        ]
        write_csv_atomic(out / f"bloch_{name}.csv", rows, BLOCH_COLUMNS)
        files.append(f"bloch_{name}.csv")
    return files


def energy_figure(result: ContinuationResult) -> Figure:
    """Energy density of every branch, the flat film and the uniform state against the
    parameter (stable solid, unstable dashed), the Maxwell points marked (and the
    relaxed-wavenumber one, if computed)."""
    fig = Figure(figsize=(7.0, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    for name, b in result.branches.items():
        arr = b.arrays()
        _draw_stability(ax, arr["p"], arr["energy_density"], arr["stable"], name)
    ub = result.uniform
    if ub is not None and np.isfinite(ub["energy_density"]).any():
        _draw_stability(ax, ub["p"], ub["energy_density"], ub["stable"], "uniform u0")
    ax.axhline(0.0, color="0.5", lw=0.8, label="flat film (u = 0)")
    for k, c in enumerate(result.maxwell):  # labels staggered: crossings may be close
        ax.axvline(c.p, color="0.3", lw=0.6, ls=":")
        ax.annotate(
            f"{c.first}/{c.second}\n{c.p:.4g}",
            (c.p, 1.0 - 0.09 * (k % 3)),
            xycoords=("data", "axes fraction"),
            xytext=(2, -2),
            textcoords="offset points",
            va="top",
            fontsize=7,
            clip_on=True,
        )
    relaxed = result.maxwell_relaxed
    if relaxed:
        ax.axvline(relaxed["p"], color="C3", lw=0.8, ls="--")
        ax.annotate(
            f"relaxed k\n{relaxed['p']:.4g}",
            (relaxed["p"], 0.02),
            xycoords=("data", "axes fraction"),
            xytext=(2, 2),
            textcoords="offset points",
            fontsize=7,
            color="C3",
        )
    parameter = result.spec.parameter
    ax.set_xlabel("mu = a_c - a" if parameter == "mu" else parameter)
    ax.set_ylabel("free-energy density F / |S|")
    ax.set_title(f"energies and Maxwell points, {_title(result)}", fontsize=9)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return fig


def _draw_stability(ax, p, e, stable, label: str) -> None:
    """One curve, solid where stable and dashed where not, one legend entry."""
    (line,) = ax.plot(p, np.where(stable, e, np.nan), "-", lw=1.4, label=label)
    ax.plot(p, np.where(stable, np.nan, e), "--", lw=1.0, color=line.get_color())


def write_outputs(result: ContinuationResult, out: Path) -> list[str]:
    """``branches.json``, ``branch_<name>.csv``, ``special_points.csv``, ``states/*.h5``,
    ``maxwell_points.csv``, ``branch_uniform.csv``, ``energies.png``,
    ``bloch_<name>.csv`` (with ``spec.bloch``), ``thresholds_converged.csv`` (with
    ``spec.converge``), ``summary.json``
    and ``bifurcation.png`` into ``out``; returns the file names."""
    files = []
    arrays = {name: b.arrays() for name, b in result.branches.items()}
    write_json_atomic(
        out / "branches.json",
        {
            name: {
                ("sigma_e" if k == "p" and result.spec.parameter == "sigma_e" else k): v
                for k, v in arr.items()
            }
            for name, arr in arrays.items()
        },
    )
    files.append("branches.json")
    for name, arr in arrays.items():
        rows = [
            {"index": i, **{k: arr[k][i] for k in BRANCH_COLUMNS[1:]}} for i in range(arr["p"].size)
        ]
        write_csv_atomic(out / f"branch_{name}.csv", rows, BRANCH_COLUMNS)
        files.append(f"branch_{name}.csv")
    files += _write_special(result, out)
    files += _write_energies(result, out)
    files += _write_bloch(result, out)
    if result.converged is not None:
        write_csv_atomic(
            out / "thresholds_converged.csv", _converged_rows(result), CONVERGE_COLUMNS
        )
        files.append("thresholds_converged.csv")
    write_json_atomic(out / "summary.json", summary(result))
    files.append("summary.json")
    if any(b.points for b in result.branches.values()):
        write_figure(figure(result), out / "bifurcation.png")
        files.append("bifurcation.png")
    return files


def _write_special(result: ContinuationResult, out: Path) -> list[str]:
    states = out / "states"
    rows = []
    for name, b in result.branches.items():
        grid, problem = result.grids[name], result.problems[name]
        for k, sp in enumerate(b.special):
            row = {
                "branch": name,
                "kind": sp.kind,
                "p": sp.p,
                "U": sp.U,
                "located": sp.located,
                "note": sp.note,
                "file": "",
            }
            if sp.point is not None and sp.kind != "flat":
                states.mkdir(exist_ok=True)
                fname = f"{name}_{k:02d}_{sp.kind.replace(' ', '_')}.h5"
                state = pypde.ScalarField(grid, problem.space.values(sp.point.y), label="u")
                write_field(
                    state,
                    states / fname,
                    0.0,
                    {result.spec.parameter: sp.point.p, "U": sp.point.info["U"]},
                )
                row["file"] = f"states/{fname}"
            rows.append(row)
    write_csv_atomic(
        out / "special_points.csv", rows, ("branch", "kind", "p", "U", "located", "note", "file")
    )
    return ["special_points.csv"] + (["states/"] if states.is_dir() else [])


#: the settings of the continuation whose files a directory holds
SETTINGS_FILE = "settings.json"


def default_out(spec: ContinuationSpec, root: str | Path = "runs") -> Path:
    """``runs/continue-R<R/h>-<hash of the settings>`` (``continue-planar-...`` without a
    radius): one directory per distinct continuation."""
    params = spec.params()
    where = f"R{params.radius:g}" if params.radius else "planar"
    return Path(root) / f"continue-{where}-{settings_digest(spec.identity())}"


def claim_continuation_dir(path: Path, spec: ContinuationSpec) -> None:
    """Refuse a directory that holds other results; record these settings in it. A
    continuation does not resume: the same settings are computed again and their files
    replaced."""
    claim_output_dir(path, SETTINGS_FILE, "continuation", spec.identity())
