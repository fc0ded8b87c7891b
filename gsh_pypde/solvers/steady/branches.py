r"""Pseudo-arclength continuation of a branch of steady states, with its special points.

Keller's method: tangent predictor, corrector on the hyperplane orthogonal to the tangent
(one bordered GMRES system with the parameter derivative :math:`F_p` and the phase
conditions, :mod:`.newton_krylov`), adaptive step length, folds followed. A branch ends at the
end of the parameter range, on the flat film, after ``max_steps`` or when the corrector
fails at the smallest step (status ``"lost"`` with the reason). Folds (sign change of the
tangent's parameter component) and branch points (an eigenvalue crossing zero without a
fold, :mod:`.linear_stability`) are detected between points and located by regula falsi on the
arclength.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...tools.validation import check_choice, check_int, check_positive
from .linear_stability import EIGEN_METHODS, Stability, stability
from .newton_krylov import NewtonResult, _Arc, _newton_core, newton, tangent
from .problem import SteadyProblem

__all__ = [
    "REJECT_ANGLE",
    "Branch",
    "BranchPoint",
    "ContinuationSettings",
    "SpecialPoint",
    "continue_branch",
]

_logger = logging.getLogger(__name__)


@dataclass
class ContinuationSettings:
    """Step control and tests of :func:`continue_branch`.

    Args:
        ds, ds_min, ds_max: initial, smallest and largest arclength step, in the norm
            :math:`\\sqrt{|\\Delta y|^2 + \\Delta p^2}` (rms amplitude in h and the
            parameter's units).
        max_steps: accepted steps before the branch ends with status ``"max steps"``.
        newton_tol, newton_max_iter: corrector (see :func:`newton`).
        target_iterations: the step grows when the corrector needs fewer Newton steps,
            and shrinks when it needs more.
        max_angle: the step shrinks when the tangent turns more than this in one step
            (radians; more points where the branch bends, e.g. at folds).
        stability: compute the eigenvalues at every point (needed for branch points).
        nev, eig_method, zero_tol: see :func:`stability`.
        locate: locate folds and branch points (regula falsi on the arclength).
        locate_steps: regula-falsi steps (Illinois: superlinear for the smooth
            indicators; each one corrector solve, with the eigenvalues for a branch
            point).
        flat_tol: the branch has reached the flat film when the rms amplitude falls
            below this (units of h).
    """

    ds: float = 0.05
    ds_min: float = 1e-5
    ds_max: float = 0.5
    max_steps: int = 400
    newton_tol: float = 1e-9
    newton_max_iter: int = 8
    target_iterations: int = 3
    max_angle: float = 0.15
    stability: bool = True
    nev: int = 8
    eig_method: str = "auto"
    zero_tol: float = 1e-7
    locate: bool = True
    locate_steps: int = 6
    flat_tol: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("ds", "ds_min", "ds_max", "newton_tol", "zero_tol", "flat_tol", "max_angle"):
            check_positive(name, getattr(self, name))
        if not self.ds_min <= self.ds <= self.ds_max:
            raise ValueError(
                f"need ds_min <= ds <= ds_max, got {self.ds_min:g}, {self.ds:g}, {self.ds_max:g}"
            )
        check_int("max_steps", self.max_steps, minimum=1)
        check_int("newton_max_iter", self.newton_max_iter, minimum=1)
        check_int("locate_steps", self.locate_steps, minimum=0)
        check_choice("eig_method", self.eig_method, EIGEN_METHODS)


@dataclass
class BranchPoint:
    """An accepted point of a branch: the state (real coordinates), its description
    (:meth:`SteadyProblem.describe`), the corrector's residual, the tangent's parameter
    component and the stability."""

    p: float
    y: np.ndarray = field(repr=False)
    info: dict[str, float]
    residual: float
    newton_iterations: int
    tangent_p: float
    stability: Stability | None = None
    tangent_y: np.ndarray | None = field(default=None, repr=False)

    @property
    def n_unstable(self) -> int | None:
        return None if self.stability is None else self.stability.n_unstable


@dataclass
class SpecialPoint:
    """A fold, branch point, the flat film or an end of a branch.

    ``kind``: ``"fold"``, ``"branch point"``, ``"flat"`` (the branch meets u = 0) or
    ``"end"``; ``index``: the branch point it follows; ``located``: its location converged
    (``bracket`` is the final arclength bracket).
    """

    kind: str
    p: float
    U: float
    index: int
    point: BranchPoint | None = field(default=None, repr=False)
    located: bool = False
    bracket: float = math.nan
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        out = {
            "kind": self.kind,
            "p": self.p,
            "U": self.U,
            "index": self.index,
            "located": self.located,
            "bracket": self.bracket,
            "note": self.note,
        }
        if self.point is not None:
            out["residual"] = self.point.residual
            out["info"] = self.point.info
            if self.point.stability is not None:
                out["n_unstable"] = self.point.stability.n_unstable
                out["eigenvalues"] = self.point.stability.eigenvalues[:4].tolist()
        return out


@dataclass
class Branch:
    """A computed branch: accepted points in order, special points, why it ended."""

    name: str
    parameter: str
    points: list[BranchPoint] = field(default_factory=list)
    special: list[SpecialPoint] = field(default_factory=list)
    status: str = "running"
    message: str = ""
    wall_time: float = 0.0
    evaluations: int = 0

    def arrays(self) -> dict[str, np.ndarray]:
        """Per-point arrays: p, U, u_min, u_max, mean, energy_density, residual,
        n_unstable (-1 if not computed), stable, leading eigenvalue."""
        pts = self.points
        get = lambda k: np.array([q.info[k] for q in pts])  # noqa: E731
        n_un = np.array([-1 if q.stability is None else q.stability.n_unstable for q in pts])
        lead = np.array(
            [math.nan if q.stability is None else float(q.stability.eigenvalues[0]) for q in pts]
        )
        return {
            "p": np.array([q.p for q in pts]),
            "U": get("U"),
            "u_min": get("u_min"),
            "u_max": get("u_max"),
            "mean": get("mean"),
            "energy_density": get("energy_density"),
            "residual": np.array([q.residual for q in pts]),
            "n_unstable": n_un,
            "stable": n_un == 0,
            "leading_eigenvalue": lead,
        }


def _make_point(problem, y, p, res, tau, stab) -> BranchPoint:
    return BranchPoint(
        p=float(p),
        y=y,
        info=problem.describe(y, p),
        residual=res,
        newton_iterations=0,
        tangent_p=float(tau[1]),
        stability=stab,
        tangent_y=tau[0],
    )


def _stab(problem, y, p, settings, prev: Stability | None = None) -> Stability | None:
    """Stability at a new point, warm-started from the previous point's eigenvectors and
    with at least three more eigenvalues than it had unstable ones."""
    if not settings.stability:
        return None
    nev = settings.nev if prev is None else max(settings.nev, prev.n_unstable + 3)
    return stability(
        problem,
        y,
        p,
        nev=nev,
        method=settings.eig_method,
        guess=None if prev is None else prev.vectors,
        zero_tol=settings.zero_tol,
    )


def _corrector(problem, pt: BranchPoint, s: float, settings, *, p_fixed: float | None = None):
    """Correct the predictor ``pt + s * tangent`` (on the arclength hyperplane, or at the
    fixed parameter ``p_fixed``). Returns the NewtonResult and the predicted point."""
    tau_y, tau_p = pt.tangent_y, pt.tangent_p
    y_pred, p_pred = pt.y + s * tau_y, pt.p + s * tau_p
    _, T = problem.generators(pt.y, pt.p, exact_only=True)
    arc = None if p_fixed is not None else _Arc(tau_y, tau_p, y_pred, p_pred)
    res = _newton_core(
        problem,
        y_pred,
        p_fixed if p_fixed is not None else p_pred,
        T=T,
        y_ref=pt.y,
        arc=arc,
        tol=settings.newton_tol,
        max_iter=settings.newton_max_iter,
    )
    return res, (y_pred, p_pred)


def _accept(
    problem, pt: BranchPoint, res: NewtonResult, settings, *, with_stability: bool = True
) -> BranchPoint:
    _, T = problem.generators(res.y, res.p, exact_only=True)
    tau = tangent(problem, res.y, res.p, T, prev=(pt.tangent_y, pt.tangent_p))
    stab = _stab(problem, res.y, res.p, settings, pt.stability) if with_stability else None
    new = _make_point(problem, res.y, res.p, res.residual, tau, stab)
    new.newton_iterations = res.iterations
    return new


def _indicator(kind: str, pt: BranchPoint, index: int) -> float:
    if kind == "fold":
        return pt.tangent_p
    assert pt.stability is not None
    mu = pt.stability.eigenvalues
    return float(mu[index]) if index < mu.size else -math.inf


def _locate(
    problem, pt: BranchPoint, new: BranchPoint, s: float, kind: str, index: int, settings
) -> tuple[BranchPoint, float, float, bool, float]:
    """Illinois regula falsi on the arclength step in (0, s) for the zero of the
    indicator (the tangent's p component for a fold, eigenvalue ``index`` for a branch
    point; both smooth in the arclength, so the bracket closes superlinearly), each
    trial kept at least :data:`LOCATE_GUARD` of the bracket from its ends; then linear
    interpolation of the indicator between the final bracket's ends.

    Returns the bracket end nearer the zero (with its stability), the interpolated
    parameter, the final bracket (in arclength), whether every trial converged, and the
    arclength of the returned point from ``pt``.
    """
    ends = [(0.0, pt, _indicator(kind, pt, index)), (s, new, _indicator(kind, new, index))]
    weight = [ends[0][2], ends[1][2]]  # Illinois: the stuck end's value halved
    ok, last = True, -1
    for _ in range(settings.locate_steps):
        (s0, _, _), (s1, _, _) = ends
        w0, w1 = weight
        w = w0 / (w0 - w1) if np.isfinite(w0 - w1) and w0 != w1 else 0.5
        w = min(max(w, LOCATE_GUARD), 1.0 - LOCATE_GUARD)
        mid = s0 + w * (s1 - s0)
        res, _ = _corrector(problem, pt, mid, settings)
        if not res.converged:
            ok = False
            break
        trial = _accept(problem, pt, res, settings, with_stability=kind != "fold")
        f = _indicator(kind, trial, index)
        side = 0 if np.sign(f) == np.sign(ends[0][2]) else 1
        ends[side] = (mid, trial, f)
        weight[side] = f
        if side == last:
            weight[1 - side] *= 0.5
        last = side
        if f == 0.0:
            break
    (s0, a, fa), (s1, b, fb) = ends
    w = fa / (fa - fb) if np.isfinite(fa - fb) and fa != fb else 0.5
    p_star = a.p + w * (b.p - a.p)
    best, s_best = (a, s0) if abs(fa) <= abs(fb) else (b, s1)
    if best.stability is None:
        best.stability = _stab(problem, best.y, best.p, settings, pt.stability)
    return best, float(p_star), s1 - s0, ok, s_best


#: the trials of :func:`_locate` keep this fraction of the bracket from its ends
LOCATE_GUARD = 0.02


def _detect(
    problem, prev: BranchPoint, new: BranchPoint, s: float, index: int, settings
) -> list[tuple[SpecialPoint, float]]:
    """Folds and branch points between two accepted points (located if asked), each with
    the arclength of its state from ``prev``."""
    found = []
    fold = np.sign(prev.tangent_p) != np.sign(new.tangent_p)
    n0, n1 = prev.n_unstable, new.n_unstable
    crossing = n0 is not None and n1 is not None and n0 != n1
    if fold:
        found.append(("fold", 0))
    if crossing and not (fold and abs(n1 - n0) == 1):
        found.append(("branch point", min(n0, n1)))  # the eigenvalue changing sign
    out = []
    note = "" if not crossing else f"unstable eigenvalues {n0} -> {n1}"
    for kind, j in found:
        pt, p_star, bracket, located, where = new, new.p, math.nan, False, s
        if settings.locate and settings.locate_steps:
            pt, p_star, bracket, located, where = _locate(problem, prev, new, s, kind, j, settings)
        sp = SpecialPoint(kind, p_star, pt.info["U"], index, pt, located, bracket, note)
        out.append((sp, where))
        _logger.info(
            "%s at %s = %.6g (U = %.4g h)%s",
            kind,
            problem.family.name,
            p_star,
            pt.info["U"],
            f"; {note}" if note else "",
        )
    return out


def _end_at_bound(problem, pt: BranchPoint, bound: float, settings) -> BranchPoint | None:
    """The branch point at the parameter ``bound`` (predictor to the bound, then Newton
    at fixed parameter), or None if that fails."""
    s = (bound - pt.p) / pt.tangent_p
    res, _ = _corrector(problem, pt, s, settings, p_fixed=bound)
    if not res.converged:
        return None
    return _accept(problem, pt, res, settings)


#: a step whose tangent turns more than this many times ``max_angle`` is redone smaller
REJECT_ANGLE = 3.0


def _new_step(ds: float, iterations: int, angle: float, settings: ContinuationSettings) -> float:
    """Next step: grow when the corrector was quick and the tangent turned little,
    shrink when it was slow or the tangent turned more than ``max_angle``."""
    if angle > settings.max_angle:
        ds *= max(0.3, settings.max_angle / angle)
    elif iterations <= settings.target_iterations - 1:
        ds *= 1.6
    elif iterations > settings.target_iterations + 1:
        ds *= 0.6
    return min(max(ds, settings.ds_min), settings.ds_max)


def _angle(a: BranchPoint, b: BranchPoint) -> float:
    """Angle between the tangents of two points (radians)."""
    c = float(a.tangent_y @ b.tangent_y) + a.tangent_p * b.tangent_p
    return math.acos(min(1.0, max(-1.0, c)))


def continue_branch(
    problem: SteadyProblem,
    y0: np.ndarray,
    p0: float,
    p_range: tuple[float, float],
    *,
    direction: int = 1,
    settings: ContinuationSettings | None = None,
    name: str = "branch",
    stop_check: Callable[[int], str | None] | None = None,
    until: str | None = None,
) -> Branch:
    """Follow a branch of steady states from ``(y0, p0)`` by pseudo-arclength continuation.

    Args:
        problem: the rate in a basis and the parameter family.
        y0: a steady state at ``p0`` (real coordinates; polished by Newton first).
        p0: its parameter value.
        p_range: (lo, hi): the branch ends where it leaves this range (at the bound).
        direction: +1 to start towards larger p, -1 towards smaller.
        settings: step control and tests (:class:`ContinuationSettings`).
        name: a label of the branch.
        stop_check: called with the step number after every step; a non-empty string
            stops the branch (status ``"interrupted"``, the reason as message).
        until: stop at the first special point of this kind (``"fold"`` or ``"branch
            point"``; status ``"found"``): a local search, e.g. for a special point
            again on a finer grid.

    Returns:
        Branch: the points, the special points, and ``status`` (``"range"``: reached an
        end of ``p_range``; ``"flat"``: reached u = 0; ``"max steps"``; ``"lost"``: the
        corrector failed at ``ds_min``, with the reason; ``"interrupted"``; ``"failed"``:
        the start did not converge; ``"found"``: the special point ``until``).
    """
    settings = settings or ContinuationSettings()
    lo, hi = (float(p_range[0]), float(p_range[1]))
    if not lo < hi:
        raise ValueError(f"p_range must be (lo, hi) with lo < hi, got {p_range!r}")
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    t0, ev0 = time.perf_counter(), problem.evaluations
    branch = Branch(name, problem.family.name)
    start = newton(problem, y0, p0, tol=settings.newton_tol, max_iter=3 * settings.newton_max_iter)
    if not start.converged:
        branch.status, branch.message = "failed", f"the start did not converge: {start.message}"
        return branch
    _, T = problem.generators(start.y, p0, exact_only=True)
    tau = tangent(problem, start.y, p0, T, prev=(np.zeros(problem.dim), float(direction)))
    pt = _make_point(
        problem, start.y, p0, start.residual, tau, _stab(problem, start.y, p0, settings)
    )
    branch.points.append(pt)
    _run_loop(problem, branch, (lo, hi), settings, stop_check, until)
    branch.wall_time = time.perf_counter() - t0
    branch.evaluations = problem.evaluations - ev0
    _logger.info(
        "branch %s: %d points, %s (%s) in %.3g s",
        name,
        len(branch.points),
        branch.status,
        branch.message,
        branch.wall_time,
    )
    return branch


def _run_loop(problem, branch: Branch, bounds, settings, stop_check, until=None) -> None:
    lo, hi = bounds
    ds = settings.ds
    for step in range(settings.max_steps):
        if until is not None and any(sp.kind == until for sp in branch.special):
            branch.status, branch.message = "found", f"the first {until}"
            return
        pt = branch.points[-1]
        why = stop_check(step) if stop_check is not None else None
        if why:
            branch.status, branch.message = "interrupted", why
            return
        p_pred = pt.p + ds * pt.tangent_p
        if not lo <= p_pred <= hi:
            bound = hi if p_pred > hi else lo
            end = _end_at_bound(problem, pt, bound, settings)
            if end is not None:
                _append(problem, branch, pt, end, (bound - pt.p) / pt.tangent_p, settings)
                branch.status = "range"
                branch.message = f"reached {problem.family.name} = {bound:g}"
                branch.special.append(
                    SpecialPoint("end", end.p, end.info["U"], len(branch.points) - 1, end, True)
                )
                return
            outcome = "retry"
        else:
            outcome, ds = _step(problem, branch, pt, ds, settings)
        if outcome == "done":
            return
        if outcome == "retry":
            ds *= 0.5
            if ds < settings.ds_min:
                branch.status = "lost"
                branch.message = (
                    f"no solution near {problem.family.name} = {pt.p:.6g} (U = "
                    f"{pt.info['U']:.4g} h) with the step at its minimum {settings.ds_min:g}: "
                    f"{branch.message or 'the corrector failed'}"
                )
                return
    if until is not None and any(sp.kind == until for sp in branch.special):
        branch.status, branch.message = "found", f"the first {until}"
        return
    branch.status, branch.message = "max steps", f"{settings.max_steps} steps"


def _step(problem, branch: Branch, pt: BranchPoint, ds: float, settings) -> tuple[str, float]:
    """One predictor-corrector step of size ds: ``"accepted"`` (with the next step),
    ``"retry"`` (corrector failed, jumped, or the tangent turned too far: halve ds) or
    ``"done"`` (the branch reached the flat film)."""
    res, (y_pred, p_pred) = _corrector(problem, pt, ds, settings)
    jump = math.sqrt(float(np.sum((res.y - y_pred) ** 2)) + (res.p - p_pred) ** 2)
    if not res.converged or jump > 0.5 * ds + 1e-12:
        branch.message = res.message if not res.converged else f"the corrector jumped {jump:.3g}"
        return "retry", ds
    flat = _through_flat(pt, res, ds, settings)
    if flat is not None:
        branch.status = "flat"
        branch.message = f"reached the flat film near {problem.family.name} = {flat.p:.6g}"
        flat.index = len(branch.points) - 1
        branch.special.append(flat)
        return "done", ds
    new = _accept(problem, pt, res, settings, with_stability=False)
    angle = _angle(pt, new)
    if angle > REJECT_ANGLE * settings.max_angle and ds > 8 * settings.ds_min:
        branch.message = f"the tangent turned {angle:.2f} rad in one step"
        return "retry", ds
    new.stability = _stab(problem, new.y, new.p, settings, pt.stability)
    _append(problem, branch, pt, new, ds, settings)
    branch.message = ""
    return "accepted", _new_step(ds, res.iterations, angle, settings)


def _append(
    problem, branch: Branch, prev: BranchPoint, new: BranchPoint, s: float, settings
) -> None:
    """Append ``new``; the states of special points found between ``prev`` and ``new``
    are inserted in order of arclength (a special point's index is its state's)."""
    found = sorted(_detect(problem, prev, new, s, len(branch.points), settings), key=lambda f: f[1])
    for sp, _ in found:
        if sp.point is new:
            sp.index = len(branch.points)  # where new goes
        elif sp.point is not branch.points[-1]:  # a bisection state (not prev itself)
            branch.points.append(sp.point)
            sp.index = len(branch.points) - 1
        else:
            sp.index = len(branch.points) - 1
        branch.special.append(sp)
    branch.points.append(new)


def _through_flat(pt: BranchPoint, res: NewtonResult, ds: float, settings) -> SpecialPoint | None:
    """The flat film u = 0 between ``pt`` and the corrected point: the new state is below
    ``flat_tol``, or it points against the previous one while both are within a step of
    zero (the branch passed through u = 0). Located by linear interpolation of the
    component along the previous state."""
    r0 = float(np.linalg.norm(pt.y))
    r1 = float(np.linalg.norm(res.y))
    along = float(res.y @ pt.y) / max(r0, 1e-300)
    if not (r1 < settings.flat_tol or (along < 0.0 and max(r0, r1) < ds)):
        return None
    frac = r0 / (r0 - along) if r0 != along else 1.0
    p = pt.p + frac * (res.p - pt.p)
    return SpecialPoint(
        "flat",
        float(p),
        0.0,
        -1,
        pt,
        False,
        math.nan,
        "the branch meets u = 0 (linear interpolation between the last two states)",
    )
