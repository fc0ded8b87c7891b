r"""Thresholds of a traced branch again on a finer grid, found locally.

A branch is traced once, on the coarse grid; its special points, Maxwell points and
Bloch limits are then computed again on a finer grid of the same domain without
retracing the branch: the coarse states near each one are carried over by spectral
interpolation (:func:`transfer`: the coefficients padded with zeros, the same field),
polished by Newton on the fine grid, and the threshold is located again from there:

* a fold or branch point (:func:`relocate`): a short pseudo-arclength continuation on
  the fine grid from a coarse point a few steps before it, until the first special
  point of its kind (:func:`~.branches.continue_branch` with ``until``), located by
  regula falsi (:data:`LOCATE_STEPS` steps);
* a Maxwell point (:func:`refine_crossing`): secant iteration on the fine energy
  difference of the two states, each solved by Newton at every trial value from the
  interpolated coarse state, to :data:`CROSSING_TOL`;
* a Bloch limit (:func:`refine_bloch_limit`): the coarse points about it solved on the
  fine grid, their Bloch spectra, and bisection where the fine run of stable points
  ends (:func:`~.bloch.bloch_limit_along`).

A threshold the fine grid does not find in its window is reported with ``value`` None
and the reason: it moved by more than the window or is an artifact of the coarse grid
(e.g. a finite-cell instability that a resolved grid does not have).
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from .bloch import bloch_branch, bloch_limit_along
from .branches import Branch, BranchPoint, ContinuationSettings, SpecialPoint, continue_branch
from .maxwell import uniform_state
from .newton_krylov import newton
from .problem import SteadyProblem

__all__ = [
    "BACK_STEPS",
    "CROSSING_TOL",
    "LOCATE_STEPS",
    "SEARCH_STEPS",
    "fine_point",
    "refine_bloch_limit",
    "refine_crossing",
    "relocate",
    "transfer",
]

_logger = logging.getLogger(__name__)

#: the local search of a fold or branch point starts this many coarse points before it
BACK_STEPS = 2
#: and ends after this many arclength steps without finding it
SEARCH_STEPS = 16
#: regula-falsi steps of a relocated special point (more than a continuation's default
#: 6, so that the location error is far below the changes between resolutions)
LOCATE_STEPS = 8
#: a refined Maxwell point stops when the secant step is below this times ``1 + |p|``
CROSSING_TOL = 1e-10
#: secant steps of a refined Maxwell point
CROSSING_STEPS = 30


def transfer(coarse: SteadyProblem, fine: SteadyProblem, y: np.ndarray) -> np.ndarray:
    """Real coordinates of ``coarse`` -> those of ``fine`` (the same field: the spectral
    coefficients padded with zeros; both bases of the same domain)."""
    if fine is coarse:
        return np.array(y, dtype=float)
    coeffs = coarse.basis.pad(coarse.space.unpack(y), fine.basis)
    return fine.space.pack(coeffs)


def fine_point(
    coarse: SteadyProblem, fine: SteadyProblem, y: np.ndarray, p: float
) -> BranchPoint | None:
    """The steady state at p on the fine grid from the coarse state y (Newton), or None."""
    res = newton(fine, transfer(coarse, fine, y), p)
    if not res.converged:
        return None
    return BranchPoint(p, res.y, fine.describe(res.y, p), res.residual, res.iterations, 0.0)


def _arclength(a: BranchPoint, b: BranchPoint) -> float:
    return math.sqrt(float(np.sum((a.y - b.y) ** 2)) + (a.p - b.p) ** 2)


def relocate(
    coarse: SteadyProblem,
    fine: SteadyProblem,
    branch: Branch,
    sp: SpecialPoint,
    start: int,
    p_range: tuple[float, float],
    *,
    nev: int = 6,
) -> dict[str, Any]:
    """A fold or branch point ``sp`` of the coarse ``branch`` located again on ``fine``
    (module docstring). ``start``: the index of the branch's starting point (the
    search runs away from it, as the continuation did, from :data:`BACK_STEPS` points
    before ``sp``, or twice as many where the fine state there is already past it).
    Returns ``value`` (None: not found in the window, with ``note``), ``U``,
    ``located`` and ``note``."""
    d = -1 if sp.index < start else 1
    out: dict[str, Any] = {}
    for back in (BACK_STEPS, 2 * BACK_STEPS + 1):
        i0 = _search_start(branch, sp, start, d, back)
        local = _local_search(coarse, fine, branch, sp, i0, d, p_range, nev)
        first = local.points[0] if local.points else None
        coarse_count = branch.points[i0].n_unstable
        past = first is None or (sp.kind == "branch point" and first.n_unstable != coarse_count)
        found = next((q for q in local.special if q.kind == sp.kind), None)
        if found is not None and not past:
            return {"value": found.p, "U": found.U, "located": found.located, "note": found.note}
        reach = local.points[-1].p if local.points else branch.points[i0].p
        why = (
            "the finer grid's state there differs (already past it, or no state)"
            if past
            else f"{local.status}: {local.message}"
        )
        out = {
            "value": None,
            "U": None,
            "located": False,
            "note": f"no {sp.kind} on the finer grid from {branch.parameter} = "
            f"{branch.points[i0].p:.6g} to {reach:.6g} ({why})",
        }
        if not past:
            break
    return out


def _search_start(branch: Branch, sp: SpecialPoint, start: int, d: int, back: int) -> int:
    """The point ``back`` points before ``sp`` in the direction ``d`` of the search, not
    behind the previous special point of the same kind (the search would find that)."""
    last = len(branch.points) - 1
    i0 = min(max(sp.index - d * back, 0), last)
    before = [
        q.index
        for q in branch.special
        if q.kind == sp.kind and q is not sp and 0 < (sp.index - q.index) * d
    ]
    before = [i for i in before if (i - i0) * d >= 0]  # between i0 and sp
    if before:
        nearest = min(before, key=lambda i: abs(i - sp.index))
        i0 = nearest + d if (sp.index - nearest) * d > 1 else sp.index
    return i0


def _local_search(coarse, fine, branch, sp, i0, d, p_range, nev) -> Branch:
    """Continuation on the fine grid from point i0 of the coarse branch, in the search
    direction, until the first special point of ``sp``'s kind."""
    pts = branch.points
    last = len(pts) - 1
    stop = min(max(sp.index + 3 * d, 0), last)
    window = [pts[i] for i in range(i0, stop + d, d)]
    steps = [_arclength(a, b) for a, b in zip(window[:-1], window[1:], strict=True)]
    ds_max = max(steps + [1e-6])
    settings = ContinuationSettings(
        ds=0.5 * ds_max,
        ds_min=1e-7 * ds_max,
        ds_max=ds_max,
        max_steps=SEARCH_STEPS,
        nev=nev,
        stability=sp.kind == "branch point",
        locate_steps=LOCATE_STEPS,
    )
    nxt = min(max(i0 + d, 0), last)
    direction = 1 if pts[nxt].p >= pts[i0].p else -1
    y0 = transfer(coarse, fine, pts[i0].y)
    return continue_branch(
        fine, y0, pts[i0].p, p_range, direction=direction, settings=settings, until=sp.kind
    )


def _state_near(branch: Branch, p: float, U: float) -> tuple[np.ndarray, float] | None:
    """The linear interpolation of the branch's states at p (the pair of neighbouring
    points bracketing p whose interpolated U is nearest U) and its U."""
    best = None
    for a, b in zip(branch.points[:-1], branch.points[1:], strict=True):
        if not min(a.p, b.p) <= p <= max(a.p, b.p) or a.p == b.p:
            continue
        w = (p - a.p) / (b.p - a.p)
        u = (1.0 - w) * a.info["U"] + w * b.info["U"]
        if best is None or abs(u - U) < abs(best[1] - U):
            best = ((1.0 - w) * a.y + w * b.y, u)
    return best


class _EnergyOf:
    """Energy density of one state of a crossing at p on the fine grid: a branch
    (Newton from the previous solution), the flat film (0) or the uniform state."""

    def __init__(self, name, coarse, fine, branch, p, U):
        self.name, self.fine, self.U = name, fine, U
        self.y = None
        if branch is not None:
            near = _state_near(branch, p, U)
            if near is None:
                raise LookupError(f"no state of {name} at {p:.6g}")
            self.y = transfer(coarse, fine, near[0])

    def __call__(self, p: float) -> float | None:
        if self.name == "flat":
            return 0.0
        if self.name == "uniform":
            state = uniform_state(self.fine.model(p)["params"])
            return None if state is None else state["energy_density"]
        res = newton(self.fine, self.y, p)
        if not res.converged:
            return None
        self.y = res.y
        return self.fine.energy(res.y, p) / self.fine.basis.volume


def refine_crossing(
    crossing: Any,
    branches: dict[str, Branch],
    coarse: dict[str, SteadyProblem],
    fine: dict[str, SteadyProblem],
    p_range: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """The Maxwell point ``crossing`` (:class:`~.maxwell.Crossing`) of the coarse
    branches again on the fine problems (module docstring), within ``p_range`` (the
    continuation's). Returns ``value`` (None: a state could not be solved, the secant
    left the range or did not converge, with ``note``), ``U`` (of each pattern there)
    and ``note``."""
    first = next(iter(fine.values()))
    for n in (crossing.first, crossing.second):
        if n in branches and n not in fine:
            return {"value": None, "U": None, "note": f"{n} has no finer grid"}
    try:
        states = [
            _EnergyOf(
                n,
                coarse.get(n),
                fine.get(n, first),
                branches.get(n),
                crossing.p,
                crossing.U.get(n, 0.0),
            )
            for n in (crossing.first, crossing.second)
        ]
    except LookupError as err:
        return {"value": None, "U": None, "note": str(err)}

    def g(p: float) -> float | None:
        ea, eb = states[0](p), states[1](p)
        return None if ea is None or eb is None else ea - eb

    lo, hi = (-math.inf, math.inf) if p_range is None else p_range
    p1, note = _secant(g, crossing.p, (lo, hi))
    if p1 is None:
        return {"value": None, "U": None, "note": note}
    U = {}
    for s in states:
        if s.y is not None:
            U[s.name] = s.fine.describe(s.y, p1)["U"]
            if abs(U[s.name] - s.U) > 0.1 * max(abs(s.U), 1e-300):
                return {"value": None, "U": U, "note": f"{s.name} left its branch"}
    return {"value": float(p1), "U": U, "note": ""}


def _secant(g, p0: float, bounds: tuple[float, float]) -> tuple[float | None, str]:
    """Secant iteration for g(p) = 0 from p0 within ``bounds``: (p, "") or (None, why)."""
    lo, hi = bounds
    step = 1e-4 * (1.0 + abs(p0))
    pa, pb = p0, p0 + step if p0 + step <= hi else p0 - step
    if not lo <= pb <= hi:
        return None, "the range is too narrow about it"
    ga, gb = g(pa), g(pb)
    for _ in range(CROSSING_STEPS):
        if ga is None or gb is None:
            return None, "a state did not converge on the finer grid"
        if gb == 0.0 or abs(pb - pa) <= CROSSING_TOL * (1.0 + abs(pb)):
            return pb, ""
        if gb == ga:
            return None, "the energies do not cross"
        pa, ga, pb = pb, gb, pb - gb * (pb - pa) / (gb - ga)
        if not lo <= pb <= hi:
            return None, f"the secant iteration left the range (to {pb:.6g})"
        gb = g(pb)
    return None, "the secant iteration did not converge"


#: coarse points on either side of a Bloch limit solved on the finer grid
BLOCH_WINDOW = 3


def refine_bloch_limit(
    coarse: SteadyProblem,
    fine: SteadyProblem,
    branch: Branch,
    limit: dict[str, Any],
    n_q: int,
    modes: str = "fixed",
) -> dict[str, Any]:
    """A Bloch limit of the coarse branch (an entry of
    :func:`~.bloch.bloch_limits` with ``index``) again on the fine grid: the coarse
    points from :data:`BLOCH_WINDOW` before its last stable point to as many after
    its first unstable one, solved on ``fine``, and the end of their stable run
    (module docstring). Returns the entry of :func:`~.bloch.bloch_limit_along`
    (``value`` None with ``note`` if the fine window is stable or unstable throughout)."""
    i, j = limit["index"]
    step = j - i
    last = len(branch.points) - 1
    first = min(max(i - step * BLOCH_WINDOW, 0), last)
    idx = range(first, min(max(j + step * BLOCH_WINDOW, 0), last) + step, step)
    sub = Branch(branch.name, branch.parameter)
    for k in idx:
        pt = fine_point(coarse, fine, branch.points[k].y, branch.points[k].p)
        if pt is None:
            if k == i or (k - i) * step > 0:
                break
            continue
        sub.points.append(pt)
    if len(sub.points) < 2:
        return {"value": None, "note": "the states near it did not converge on the finer grid"}
    arrays = bloch_branch(fine, sub, n_q, modes=modes)
    lim = bloch_limit_along(fine, sub, arrays, 0, 1, n_q, modes)
    if lim.get("value") is None:
        span = f"{sub.points[0].p:.6g} .. {sub.points[-1].p:.6g}"
        lim["note"] = f"{lim.get('note', '')} (finer grid, {branch.parameter} {span})"
    lim.pop("index", None)
    return lim
