r"""Maxwell points with the wavenumber of each pattern relaxed.

The branches of :mod:`gsh_pypde.workflows.continuation` live on a cell of the ideal
lattice of wavenumber :math:`k_c`; a pattern on a large patch picks the wavenumber
that lowers its energy. Here the cell is scaled by :math:`1/s` (all lengths, the
grid's points kept), so that the pattern has wavenumber :math:`s k_c` and the same
coefficients in the same real coordinates (the Fourier coefficients of a scaled cell
are those of the unscaled one: a state carries over unchanged). At each parameter
value the energy density of each pattern is minimised over s (bounded Brent, to
:data:`S_TOL`), each evaluation a Newton solve from the last converged state. The
Maxwell point of two relaxed patterns is found by regula falsi on the difference of
their minimal energy densities, bracketed by stepping along the branch points from
the unrelaxed crossing.

Accuracy: the crossing to :data:`P_TOL` relative in p, each minimum to
:data:`S_TOL` in s (the energy is quadratic about it, so the energies carry
:math:`O(S_{tol}^2)` errors); the points per wavelength fall to ppw / s.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import pde as pypde
from scipy.optimize import minimize_scalar

from ..grids.bases import basis_for_grid
from ..solvers.steady import Branch, SteadyProblem, newton
from ..solvers.steady.maxwell import interpolated_state

__all__ = ["P_TOL", "S_BOUNDS", "S_TOL", "RelaxedPattern", "relaxed_maxwell"]

_logger = logging.getLogger(__name__)

#: the wavenumber factors searched (s k_c)
S_BOUNDS = (0.8, 1.4)
#: tolerance of the minimising s
S_TOL = 1e-4
#: relative tolerance in p of a relaxed Maxwell point
P_TOL = 1e-6
#: the energy returned where a wavenumber has no state (finite, so that Brent's
#: arithmetic stays defined)
_NO_STATE = 1e30


class RelaxedPattern:
    """One pattern's energy density minimised over the wavenumber factor s.

    Args:
        grid: the branch's cell (a periodic CartesianGrid).
        problem: the branch's problem (its parameter family is kept).
    """

    def __init__(self, grid: pypde.CartesianGrid, problem: SteadyProblem):
        self.grid = grid
        self.family = problem.family
        self._problems: dict[float, SteadyProblem] = {1.0: problem}

    def problem(self, s: float) -> SteadyProblem:
        """The problem on the cell scaled to wavenumber s k_c (cached)."""
        s = round(float(s), 12)
        if s not in self._problems:
            bounds = [[lo / s, hi / s] for lo, hi in self.grid.axes_bounds]
            cell = pypde.CartesianGrid(bounds, self.grid.shape, periodic=True)
            if len(self._problems) > 64:
                self._problems = {1.0: self._problems[1.0]}
            self._problems[s] = SteadyProblem(basis_for_grid(cell), self.family)
        return self._problems[s]

    def minimum(self, y: np.ndarray, p: float) -> dict[str, Any] | None:
        """``{"s", "energy_density", "y", "U"}`` at the minimising s, from the state y
        (of any s: the coordinates are shared); None if a Newton solve fails."""
        state = {"y": y}

        def energy(s: float) -> float:
            problem = self.problem(s)
            res = newton(problem, state["y"], p)
            if not res.converged:  # no such state at this wavenumber: above every energy
                return _NO_STATE
            state["y"] = res.y
            return problem.describe(res.y, p)["energy_density"]

        opt = minimize_scalar(energy, bounds=S_BOUNDS, method="bounded", options={"xatol": S_TOL})
        if opt.fun >= _NO_STATE:
            return None
        s = float(opt.x)
        problem = self.problem(s)
        res = newton(problem, state["y"], p)
        if not res.converged:
            return None
        info = problem.describe(res.y, p)
        return {"s": s, "energy_density": info["energy_density"], "y": res.y, "U": info["U"]}


def _branch_state(branch: Branch, problem: SteadyProblem, p: float) -> np.ndarray | None:
    """The state of the stable piece of a branch nearest p (between two stable points)."""
    pts = branch.points
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        if min(a.p, b.p) <= p <= max(a.p, b.p) and a.stability and b.stability:
            if a.stability.stable and b.stability.stable:
                return interpolated_state(problem, a, b, p)
    return None


def relaxed_maxwell(
    result: Any, first: str = "hexagons", second: str = "stripes"
) -> dict[str, Any] | None:
    """The Maxwell point of two patterns each at its energy-minimising wavenumber,
    starting from their unrelaxed crossing in ``result.maxwell`` (None if there is
    none, or a state cannot be solved). Returns p, the wavenumber factors s (units of
    k_c) and energy densities of both there, the bracket and the unrelaxed p."""
    crossing = next((c for c in result.maxwell if {c.first, c.second} == {first, second}), None)
    if crossing is None:
        return None
    patterns = {n: RelaxedPattern(result.grids[n], result.problems[n]) for n in (first, second)}
    cache: dict[float, dict[str, Any]] = {}

    def g(p: float) -> float | None:
        if p not in cache:
            mins = {}
            for n, pat in patterns.items():
                y = _branch_state(result.branches[n], result.problems[n], p)
                m = pat.minimum(y, p) if y is not None else None
                if m is None:
                    return None
                mins[n] = m
            cache[p] = mins
        return cache[p][first]["energy_density"] - cache[p][second]["energy_density"]

    bracket = _bracket(g, result, crossing.p, first)
    if bracket is None:
        return None
    lo, hi = bracket
    p = _regula_falsi(g, lo, hi)
    if p is None:
        return None
    g(p)
    mins = cache[p]
    return {
        "states": [first, second],
        "p": p,
        "p_unrelaxed": crossing.p,
        "s": {n: mins[n]["s"] for n in mins},
        "energy_density": {n: mins[n]["energy_density"] for n in mins},
        "U": {n: mins[n]["U"] for n in mins},
        "tolerance_p": P_TOL * (1.0 + abs(p)),
        "tolerance_s": S_TOL,
    }


def _bracket(g, result, p0: float, first: str) -> tuple[float, float] | None:
    """Step along the first branch's parameter values from p0 (both directions) until
    g changes sign."""
    g0 = g(p0)
    if g0 is None:
        return None
    p_all = np.unique(result.branches[first].arrays()["p"])
    up = p_all[p_all > p0]
    down = p_all[p_all < p0][::-1]
    for side in (up, down):  # the relaxed crossing moves one way; try both
        prev, g_prev = p0, g0
        for p in side[:40]:
            gp = g(float(p))
            if gp is None:
                break
            if gp * g_prev <= 0.0:
                return (min(prev, float(p)), max(prev, float(p)))
            prev, g_prev = float(p), gp
    return None


def _regula_falsi(g, lo: float, hi: float) -> float | None:
    """Illinois regula falsi to :data:`P_TOL` (None if an evaluation fails)."""
    g_lo, g_hi = g(lo), g(hi)
    if g_lo is None or g_hi is None:
        return None
    side = 0
    for _ in range(60):
        if g_lo == 0.0:
            return lo
        if g_hi == 0.0:
            return hi
        p = lo - g_lo * (hi - lo) / (g_hi - g_lo)
        if hi - lo <= P_TOL * (1.0 + abs(p)):
            return p
        gp = g(p)
        if gp is None:
            return None
        if gp * g_lo > 0.0:
            lo, g_lo = p, gp
            g_hi *= 0.5 if side == -1 else 1.0
            side = -1
        else:
            hi, g_hi = p, gp
            g_lo *= 0.5 if side == 1 else 1.0
            side = 1
        if abs(gp) < 1e-14 * (1.0 + abs(g_lo) + abs(g_hi)):
            return p
    return 0.5 * (lo + hi)
