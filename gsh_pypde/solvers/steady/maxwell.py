r"""Energies of coexisting steady states and their Maxwell points.

A Maxwell point is where two steady states have the same free-energy density
:math:`F/|S|` (:meth:`~.problem.SteadyProblem.energy` over the area): below it one, above
it the other is the global minimum of the energy, whatever their linear stability. The
branches store the energy density of every point (``energy_density``); here they are
compared.

States compared
    every pair of continued branches (hexagons and stripes of the same cell), every
    branch against the flat film (:math:`u = 0`, energy 0) and against the uniform
    state :math:`u_0 \ne 0` (:func:`uniform_state`) where it exists.

Locating
    A branch with folds is multivalued in p: it is cut at its turning points into
    pieces monotone in p, and the energy difference of two pieces is interpolated
    linearly on the union of their parameter values over their common range; every
    sign change brackets a crossing. The crossing is then refined by regula falsi
    (Illinois) on the exact difference: at each trial p both states are solved by
    Newton (:func:`~.newton_krylov.newton`) from the linear interpolation of the
    bracketing states, so the result is the crossing of the discrete steady states to
    the Newton tolerance, not of the interpolant (``method = "newton"``;
    ``p_linear`` is the linear-interpolation estimate, ``error`` the last bracket).
    Where Newton fails or lands on another branch (its amplitude more than 10 % off
    the interpolated one), the linear estimate is kept (``method = "linear"``), with
    the bracket as its error bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .branches import Branch, BranchPoint
from .newton_krylov import newton
from .problem import SteadyProblem

__all__ = [
    "MAX_REFINE",
    "interpolated_state",
    "REFINE_TOL",
    "Crossing",
    "maxwell_points",
    "uniform_branch",
    "uniform_state",
]

#: regula-falsi steps of the refinement (each two Newton solves at most)
MAX_REFINE = 40
#: the refinement stops when the bracket is this narrow relative to ``1 + |p|``
REFINE_TOL = 1e-10


def uniform_state(params: Any) -> dict[str, float] | None:
    r"""The uniform steady state :math:`u_0 \ne 0` of lowest energy, or None.

    On a flat metric (or any constant-curvature surface, where :math:`L u_0 = 0`) a
    constant solves the GSH when :math:`a u_0 + b u_0^2 + c u_0^3 = 0`: the roots
    :math:`u_0 = (-b \pm \sqrt{b^2 - 4ac})/(2c)`, real for :math:`b^2 > 4ac` (for b = 0:
    a < 0, :math:`u_0 = \pm\sqrt{-a/c}`). Its energy density is
    :math:`a u_0^2/2 + b u_0^3/3 + c u_0^4/4` (the gradient and curvature terms of
    :func:`gsh_pypde.pde.energy_density` vanish). Its stability against the mode of
    Laplacian eigenvalue :math:`\lambda` is the rate

    .. math:: \sigma(\lambda) = (\gamma_0 + 2\Gamma_1 u_0 + \Gamma_2 u_0^2)\lambda
              - \gamma_2 \lambda^2 - a - 2 b u_0 - 3 c u_0^2

    (the Jacobian of the rate at :math:`u_0`); :func:`uniform_branch` takes its maximum
    over the eigenvalues of a basis.
    """
    a, b, c = float(params.a), float(params.b), float(params.c)
    disc = b * b - 4.0 * a * c
    if c <= 0.0 or disc <= 0.0:
        return None
    roots = [(-b + s * math.sqrt(disc)) / (2.0 * c) for s in (-1.0, 1.0)]

    def energy(u: float) -> float:
        return 0.5 * a * u * u + b * u**3 / 3.0 + 0.25 * c * u**4

    u0 = min(roots, key=energy)
    return {"u0": u0, "energy_density": energy(u0)}


def _uniform_top_rate(params: Any, u0: float, eigenvalues: np.ndarray) -> float:
    """Largest rate of a perturbation of the uniform state (:func:`uniform_state`)."""
    lam = np.asarray(eigenvalues, dtype=float).ravel()
    g0 = params.gamma0 + 2.0 * params.Gamma1 * u0 + params.Gamma2 * u0 * u0
    rate = (
        g0 * lam - params.gamma2 * lam * lam - params.a - 2 * params.b * u0 - 3 * params.c * u0**2
    )
    return float(np.max(rate))


def uniform_branch(problem: SteadyProblem, p_values: np.ndarray) -> dict[str, np.ndarray] | None:
    """The uniform state along the parameter values: arrays p, u0, energy_density,
    leading_eigenvalue and stable (NaN / False where it does not exist). None when the
    basis is not diagonal with constant coefficients (a torus, a mesh: a constant is
    no steady state there) or the constant is not a steady state of ``problem`` (checked
    by its residual at the first value where it exists)."""
    basis = problem.basis
    if basis.eigenvalues is None or basis.calculus is not None:
        return None
    p_values = np.asarray(p_values, dtype=float)
    out = {
        k: np.full(p_values.size, math.nan) for k in ("u0", "energy_density", "leading_eigenvalue")
    }
    checked = False
    for i, p in enumerate(p_values):
        params = problem.model(p)["params"]
        state = uniform_state(params)
        if state is None:
            continue
        if not checked:
            y = problem.space.pack(basis.forward(np.full(basis.shape, state["u0"])))
            if problem.relative_residual(y, p) > 1e-8:
                return None
            checked = True
        out["u0"][i] = state["u0"]
        out["energy_density"][i] = state["energy_density"]
        out["leading_eigenvalue"][i] = _uniform_top_rate(params, state["u0"], basis.eigenvalues)
    out["p"] = p_values
    out["stable"] = out["leading_eigenvalue"] < 0.0  # NaN compares False
    return out


@dataclass
class Crossing:
    """Two states of equal energy density at ``p`` (a Maxwell point).

    ``first`` and ``second`` name the states (a branch, ``"flat"`` or ``"uniform"``);
    ``lower_above`` names the one of lower energy above ``p``; ``stable`` their linear
    stability there (within the perturbations the domain admits); ``method``
    ``"newton"`` or ``"linear"`` (module docstring); ``error`` the width of the final
    bracket in p.
    """

    first: str
    second: str
    p: float
    p_linear: float
    energy_density: float
    U: dict[str, float]
    stable: dict[str, bool]
    lower_above: str
    method: str
    error: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "states": [self.first, self.second],
            "p": self.p,
            "p_linear": self.p_linear,
            "energy_density": self.energy_density,
            "U": self.U,
            "stable": self.stable,
            "lower_above": self.lower_above,
            "method": self.method,
            "error": self.error,
        }


@dataclass
class _Piece:
    """A state along an increasing range of p: its sampled energy density, amplitude and
    stability, and ``exact(p) -> (energy density, U)`` (None where that fails)."""

    name: str
    p: np.ndarray
    e: np.ndarray
    U: np.ndarray
    stable: np.ndarray
    exact: Callable[[float], tuple[float, float] | None]
    U_scale: float = 0.0  # the branch's largest U (0: a uniform state)


def interpolated_state(
    problem: SteadyProblem, a: BranchPoint, b: BranchPoint, p: float
) -> np.ndarray | None:
    """The steady state at p between two neighbouring points of a branch: Newton from
    the linear interpolation of their states; None if Newton fails or lands on another
    branch (its U more than 10 % off the interpolated one)."""
    w = (p - a.p) / (b.p - a.p) if b.p != a.p else 0.0
    res = newton(problem, (1.0 - w) * a.y + w * b.y, p)
    if not res.converged:
        return None
    U0 = (1.0 - w) * a.info["U"] + w * b.info["U"]
    U = problem.describe(res.y, p)["U"]
    return res.y if abs(U - U0) <= 0.1 * max(abs(U0), 1e-300) else None


def _branch_exact(branch: Branch, idx: np.ndarray, problem: SteadyProblem):
    """Energy density and U of the steady state of a branch piece at p
    (:func:`interpolated_state` between the bracketing points)."""
    pts = [branch.points[i] for i in idx]
    ps = np.array([q.p for q in pts])

    def exact(p: float) -> tuple[float, float] | None:
        j = int(np.clip(np.searchsorted(ps, p) - 1, 0, ps.size - 2))
        y = interpolated_state(problem, pts[j], pts[j + 1], p)
        if y is None:
            return None
        info = problem.describe(y, p)
        return info["energy_density"], info["U"]

    return exact


def _pieces(name: str, branch: Branch, problem: SteadyProblem) -> list[_Piece]:
    """Cut a branch at its turning points in p into increasing pieces."""
    arr = branch.arrays()
    p = arr["p"]
    if p.size < 2:
        return []
    d = np.sign(np.diff(p))
    cuts = [0] + [i for i in range(1, d.size) if d[i] != d[i - 1] and d[i] != 0] + [d.size]
    out = []
    for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
        idx = np.arange(lo, hi + 1)
        if p[idx[-1]] < p[idx[0]]:
            idx = idx[::-1]
        keep = np.concatenate([[True], np.diff(p[idx]) > 0])  # drop repeated values
        idx = idx[keep]
        if idx.size >= 2:
            out.append(
                _Piece(
                    name,
                    p[idx],
                    arr["energy_density"][idx],
                    arr["U"][idx],
                    arr["stable"][idx],
                    _branch_exact(branch, idx, problem),
                    float(np.max(arr["U"])),
                )
            )
    return out


def _flat_piece(lo: float, hi: float) -> _Piece:
    """The flat film u = 0: energy 0 (its stability is the domain's linear rate, which
    the caller knows; here it is left unknown: False)."""
    return _Piece(
        "flat",
        np.array([lo, hi]),
        np.zeros(2),
        np.zeros(2),
        np.zeros(2, bool),
        lambda p: (0.0, 0.0),
    )


def _uniform_pieces(problem: SteadyProblem, p: np.ndarray) -> list[_Piece]:
    """The uniform state (:func:`uniform_branch`) in pieces where it exists."""
    ub = uniform_branch(problem, p)
    if ub is None:
        return []

    def exact(q: float) -> tuple[float, float] | None:
        state = uniform_state(problem.model(q)["params"])
        return None if state is None else (state["energy_density"], 0.0)

    ok = np.isfinite(ub["energy_density"])
    out = []
    for lo, hi in _runs(ok):
        sl = slice(lo, hi + 1)
        if hi > lo:
            out.append(
                _Piece(
                    "uniform",
                    ub["p"][sl],
                    ub["energy_density"][sl],
                    np.zeros(hi + 1 - lo),
                    ub["stable"][sl],
                    exact,
                )
            )
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive index ranges of consecutive True entries."""
    out, start = [], None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        if not m and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out


def _brackets(a: _Piece, b: _Piece) -> list[tuple[float, float, float]]:
    """Sign changes of e_a - e_b on the union of their p values over the common range:
    (p_lo, p_hi, p_linear) each."""
    lo, hi = max(a.p[0], b.p[0]), min(a.p[-1], b.p[-1])
    if not lo < hi:
        return []
    grid = np.unique(np.concatenate([a.p, b.p, [lo, hi]]))
    grid = grid[(grid >= lo) & (grid <= hi)]
    diff = np.interp(grid, a.p, a.e) - np.interp(grid, b.p, b.e)
    out = []
    for i in range(grid.size - 1):
        d0, d1 = diff[i], diff[i + 1]
        if d0 == 0.0 or d0 * d1 < 0.0:
            p_lin = grid[i] if d0 == 0.0 else grid[i] - d0 * (grid[i + 1] - grid[i]) / (d1 - d0)
            out.append((float(grid[i]), float(grid[i + 1]), float(p_lin)))
    return out


def _refine(a: _Piece, b: _Piece, lo: float, hi: float) -> tuple[float, float] | None:
    """Illinois regula falsi on the exact energy difference in [lo, hi]: (p, bracket
    width), or None where an evaluation fails."""

    def g(p: float) -> float | None:
        ea, eb = a.exact(p), b.exact(p)
        return None if ea is None or eb is None else ea[0] - eb[0]

    g_lo, g_hi = g(lo), g(hi)
    if g_lo is None or g_hi is None or g_lo * g_hi > 0.0:
        return None
    side = 0
    for _ in range(MAX_REFINE):
        if g_lo == 0.0:
            return lo, 0.0
        if g_hi == 0.0 or hi - lo <= REFINE_TOL * (1.0 + abs(lo)):
            return (hi if g_hi == 0.0 else lo - g_lo * (hi - lo) / (g_hi - g_lo)), hi - lo
        p = lo - g_lo * (hi - lo) / (g_hi - g_lo)
        g_p = g(p)
        if g_p is None:
            return None
        if g_p * g_lo > 0.0:
            lo, g_lo = p, g_p
            g_hi *= 0.5 if side == -1 else 1.0
            side = -1
        else:
            hi, g_hi = p, g_p
            g_lo *= 0.5 if side == 1 else 1.0
            side = 1
    return 0.5 * (lo + hi), hi - lo


def _crossing(a: _Piece, b: _Piece, lo: float, hi: float, p_lin: float) -> Crossing:
    refined = _refine(a, b, lo, hi)
    if refined is None:
        p, err, method = p_lin, hi - lo, "linear"
    else:
        (p, err), method = refined, "newton"
    ea = a.exact(p) if method == "newton" else None
    e = ea[0] if ea else float(np.interp(p, a.p, a.e))
    U = {}
    for piece in (a, b):
        ex = piece.exact(p) if method == "newton" else None
        U[piece.name] = ex[1] if ex else float(np.interp(p, piece.p, piece.U))
    stable = {piece.name: _stable_at(piece, p) for piece in (a, b)}
    slope = (np.interp(hi, a.p, a.e) - np.interp(hi, b.p, b.e)) - (
        np.interp(lo, a.p, a.e) - np.interp(lo, b.p, b.e)
    )
    return Crossing(
        first=a.name,
        second=b.name,
        p=float(p),
        p_linear=float(p_lin),
        energy_density=float(e),
        U=U,
        stable=stable,
        lower_above=a.name if slope < 0 else b.name,
        method=method,
        error=float(err),
    )


def _stable_at(piece: _Piece, p: float) -> bool:
    """Stable at p: both neighbouring points of the piece stable."""
    j = int(np.clip(np.searchsorted(piece.p, p) - 1, 0, piece.p.size - 2))
    return bool(piece.stable[j] and piece.stable[j + 1])


#: a crossing where a pattern's U is below this fraction of its branch's largest is the
#: branch meeting the flat film (a bifurcation from u = 0), not a Maxwell point
MEETS_FLAT = 1e-3


def _meets_flat(c: Crossing, pieces: tuple[_Piece, _Piece]) -> bool:
    return any(q.U_scale > 0 and c.U[q.name] < MEETS_FLAT * q.U_scale for q in pieces)


def maxwell_points(
    branches: dict[str, Branch],
    problems: dict[str, SteadyProblem],
    *,
    flat_stable: Callable[[float], bool] | None = None,
    uniform: bool = True,
) -> list[Crossing]:
    """Every crossing of the energy densities of two states (module docstring), in
    increasing p: each pair of branches, each branch against the flat film and (if
    ``uniform`` and it exists) against the uniform state of the first branch's problem.

    Args:
        branches, problems: the branches and the problems they were computed with.
        flat_stable: the flat film's stability at p (e.g. its largest linear rate < 0);
            None: reported as False.
    """
    pieces: dict[str, list[_Piece]] = {
        name: _pieces(name, b, problems[name]) for name, b in branches.items() if b.points
    }
    all_p = np.unique(np.concatenate([q.p for ps in pieces.values() for q in ps] or [[0.0]]))
    others: list[_Piece] = [_flat_piece(float(all_p[0]), float(all_p[-1]))]
    if uniform and pieces:
        others += _uniform_pieces(problems[next(iter(pieces))], all_p)
    names = list(pieces)
    out = [
        _crossing(a, b, lo, hi, p_lin)
        for k, a in enumerate(others)
        for b in others[k + 1 :]
        for lo, hi, p_lin in _brackets(a, b)
    ]
    for i, name in enumerate(names):
        partners = [q for other in names[i + 1 :] for q in pieces[other]] + others
        for a in pieces[name]:
            for b in partners:
                for lo, hi, p_lin in _brackets(a, b):
                    c = _crossing(a, b, lo, hi, p_lin)
                    if not _meets_flat(c, (a, b)):
                        out.append(c)
    if flat_stable is not None:
        for c in out:
            if "flat" in c.stable:
                c.stable["flat"] = bool(flat_stable(c.p))
    return sorted(out, key=lambda c: c.p)
