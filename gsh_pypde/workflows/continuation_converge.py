r"""Resolution-converged thresholds of a continuation (``continue --converge TOL``).

The branches are traced once, at the continuation's points per wavelength (ppw). Every
threshold it reports is then computed again at ppw :math:`\times` 1.5, 2, 2.5, ...
(8, 12, 16, 20, ... at the default 8) until two successive resolutions agree to TOL
(in the units of the continuation parameter) or the finest allowed one is reached.
No branch is retraced: each threshold is found again locally, from the coarse states
near it carried over to the finer grid by spectral interpolation
(:mod:`gsh_pypde.solvers.steady.refine`):

* folds and branch points: a short continuation on the finer grid from a few coarse
  points before each, located by bisection; the value at the base resolution is found
  by the same local search (so that every level has the same location error);
* Maxwell points: secant iteration on the finer grid's energy difference;
* Bloch limits: the Bloch spectra of the finer states about the limit, and bisection;
* the flat film's threshold: its largest linear rate on the finer grid.

Each entry reports the value at every resolution computed, the last value, the ppw it
was computed at, the change from the previous resolution and whether that change is
within TOL. A threshold the finer grid does not find near the coarse one (value None at
that level, with the reason) is not converged: it moved further than the local search
reaches, or it is an artifact of the coarse grid.

Cost: one local search per threshold and level, no retraced branch. At R/h = 40 on the
minimal cell (default range: 7 special points, 4 Maxwell points) ``continue --converge
1e-4 --converge-max-ppw 16`` took 95 s against 17 s without (measured at a load
average of 3 on the shared 2 cores); a branch point costs most (the eigenvalues at
every step of its search).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..grids.bases import basis_for_grid
from ..solvers.steady import (
    SteadyProblem,
    flat_threshold,
    refine_bloch_limit,
    refine_crossing,
    relocate,
)

if TYPE_CHECKING:
    from .continuation import ContinuationResult

__all__ = [
    "BASE_MISMATCH",
    "CONVERGE_COLUMNS",
    "MAX_PPW_FACTOR",
    "PPW_STEP",
    "converge_thresholds",
]

_logger = logging.getLogger(__name__)

#: the resolutions tried: ppw * (1 + k * PPW_STEP), k = 1, 2, ...
PPW_STEP = 0.5
#: a fold or branch point found by the local search at the base resolution this far
#: (relative to ``1 + |p|``) from the continuation's is another one: not refined
BASE_MISMATCH = 1e-3
#: the finest resolution tried by default: this times the continuation's ppw
MAX_PPW_FACTOR = 3.0
#: columns of ``thresholds_converged.csv``
CONVERGE_COLUMNS = (
    "name",
    "kind",
    "branch",
    "coarse",
    "ppw_levels",
    "values",
    "value",
    "ppw",
    "change",
    "converged",
    "threshold",
    "note",
)


def _targets(result: ContinuationResult) -> list[dict[str, Any]]:
    """Every threshold the continuation reports: folds and branch points of each branch,
    the flat film's threshold, the Maxwell points and the Bloch limits."""
    out = []
    if result.flat and result.flat.get("p") is not None:
        out.append(_entry("flat -> pattern", "flat", None, result.flat["p"], None))
    for name, branch in result.branches.items():
        for sp in branch.special:
            if sp.kind in ("fold", "branch point"):
                label = f"{name} {sp.kind} near {sp.p:.4g}"  # a branch may have several
                out.append(_entry(label, sp.kind, name, sp.p, sp))
    for c in result.maxwell:
        out.append(_entry(f"{c.first} = {c.second}", "maxwell", None, c.p, c))
    for name, b in result.bloch.items():
        for side, lim in b["limits"].items():
            if lim.get("value") is not None and "index" in lim:
                out.append(_entry(f"{name} Bloch {side}", "bloch", name, lim["value"], lim))
    return out


def _entry(name, kind, branch, coarse, ref) -> dict[str, Any]:
    return {
        "name": name,
        "kind": kind,
        "branch": branch,
        "coarse": float(coarse),
        "values": [],
        "ref": ref,
        "done": False,
        "converged": False,
        "note": "",
    }


def _start_index(result: ContinuationResult, name: str) -> int:
    pts = result.branches[name].points
    return next((i for i, q in enumerate(pts) if q.p == result.p_start), 0)


def _refine(
    entry: dict[str, Any],
    result: ContinuationResult,
    fine: dict[str, SteadyProblem],
    base: bool,
) -> dict[str, Any]:
    """One threshold on the problems ``fine``: ``{"value", "note"}``."""
    kind, name = entry["kind"], entry["branch"]
    if kind == "flat":
        return {"value": flat_threshold(next(iter(fine.values())), result.p_range)["p"]}
    if kind == "maxwell":
        if base:
            return {"value": entry["coarse"]}
        return refine_crossing(entry["ref"], result.branches, result.problems, fine, result.p_range)
    if name not in fine:
        return {"value": None, "note": "the finer grid needs a periodic planar cell"}
    coarse, branch = result.problems[name], result.branches[name]
    if kind == "bloch":
        if base:
            return {"value": entry["coarse"]}
        b = result.bloch[name]
        return refine_bloch_limit(coarse, fine[name], branch, entry["ref"], b["n_q"], b["modes"])
    start = _start_index(result, name)
    return relocate(
        coarse, fine[name], branch, entry["ref"], start, result.p_range, nev=result.spec.nev
    )


def converge_thresholds(
    result: ContinuationResult,
    tol: float,
    finer_grid: Callable[[str, float], Any],
    *,
    max_ppw: float | None = None,
    stop: Callable[[], bool] | None = None,
) -> dict[str, Any]:
    """Every threshold of ``result`` at increasing resolution until two successive
    resolutions agree to ``tol`` (module docstring).

    Args:
        result: a finished continuation (its branches, problems and thresholds).
        tol: the agreement sought, in the units of the continuation parameter.
        finer_grid: ``(branch name, ppw) -> grid`` of the same domain at that resolution
            (None where the branch's domain cannot be refined).
        max_ppw: the finest resolution tried (default :data:`MAX_PPW_FACTOR` times the
            continuation's).
        stop: polled between thresholds; True ends the refinement (the entries not
            done are marked).

    Returns:
        ``{"tolerance", "ppw_levels", "thresholds": [entry, ...]}``; each entry has
        ``name``, ``kind``, ``branch``, ``coarse`` (the continuation's value),
        ``values`` (``[ppw, value]`` per level), ``value`` and ``ppw`` (the last value
        found and its resolution), ``change`` (from the previous resolution),
        ``converged`` (``|change| <= tol``) and ``note``.
    """
    ppw0 = float(result.spec.ppw)
    max_ppw = MAX_PPW_FACTOR * ppw0 if max_ppw is None else float(max_ppw)
    entries = _targets(result)
    levels = [ppw0]
    _level(entries, result, dict(result.problems), ppw0, tol, stop, base=True)
    k = 1
    while any(not e["done"] for e in entries):
        ppw = ppw0 * (1.0 + k * PPW_STEP)
        if ppw > max_ppw * (1.0 + 1e-12):
            break
        _logger.info("thresholds at %g points per wavelength", ppw)
        fine = _problems(result, finer_grid, ppw)
        if not _level(entries, result, fine, ppw, tol, stop, base=False):
            break
        levels.append(ppw)
        k += 1
    thresholds = result.thresholds
    for e in entries:
        _finish(e, thresholds, tol)
    return {"tolerance": tol, "ppw_levels": levels, "thresholds": entries}


def _problems(result, finer_grid, ppw: float) -> dict[str, SteadyProblem]:
    """The branches' problems on the finer grids (those that have one)."""
    out = {}
    for name, problem in result.problems.items():
        grid = finer_grid(name, ppw)
        if grid is not None:
            out[name] = SteadyProblem(basis_for_grid(grid), problem.family)
    return out


def _level(entries, result, fine, ppw: float, tol: float, stop, *, base: bool) -> bool:
    """Every entry not done at one resolution, in place; False if stopped."""
    if not fine:
        for e in entries:
            e["done"], e["note"] = True, e["note"] or "no finer grid for this domain"
        return False
    for e in entries:
        if e["done"]:
            continue
        if stop is not None and stop():
            for f in entries:
                f["done"] = True
                f["note"] = f["note"] or "the refinement was stopped"
            return False
        got = _refine(e, result, fine, base)
        value = got.get("value")
        special = e["kind"] in ("fold", "branch point")
        if base and special and value is None:
            value = e["coarse"]  # the local search missed it: the continuation's value
        if base and special and abs(value - e["coarse"]) > BASE_MISMATCH * (1 + abs(value)):
            e["values"].append([ppw, e["coarse"]])
            e["done"] = True
            e["note"] = (
                f"not refined: the local search at the base resolution finds another "
                f"{e['kind']} first (at {value:.6g})"
            )
            continue
        e["values"].append([ppw, value])
        if value is None:
            e["done"], e["note"] = True, got.get("note", "not found")
            continue
        found = [v for _, v in e["values"] if v is not None]
        if len(found) >= 2 and abs(found[-1] - found[-2]) <= tol:
            e["done"], e["converged"] = True, True
    return True


def _finish(e: dict[str, Any], thresholds: dict[str, Any], tol: float) -> None:
    """The summary fields of an entry; the key of :func:`~.continuation.thresholds` it
    is (if any); the reference object dropped."""
    found = [(p, v) for p, v in e["values"] if v is not None]
    e["value"] = found[-1][1] if found else None
    e["ppw"] = found[-1][0] if found else None
    e["change"] = found[-1][1] - found[-2][1] if len(found) >= 2 else None
    if e["values"] and e["values"][-1][1] is None:
        e["converged"] = False
    elif not e["converged"] and e["change"] is not None:
        e["note"] = e["note"] or f"not within {tol:g} at the finest resolution tried"
    e["threshold"] = next(
        (
            key
            for key, t in thresholds.items()
            if t.get("kind") == e["kind"]
            and any(  # "at": a segment that ends at a branch point instead of a fold
                t.get(k) is not None and math.isclose(t[k], e["coarse"], abs_tol=1e-12)
                for k in ("value", "at")
            )
        ),
        None,
    )
    if e["kind"] == "flat":
        e["threshold"] = "flat"
    e.pop("ref", None)
    e.pop("done", None)
