r"""Stability over the whole Brillouin zone: Bloch (Floquet) analysis of a periodic state.

A steady state :math:`u` periodic on a cell (a planar Fourier patch with constant
coefficients) is stable on the infinite plane when no perturbation grows, of any
wave vector. Every bounded perturbation is a superposition of Bloch waves
:math:`e^{i{\bf q}\cdot{\bf x}} w({\bf x})` with :math:`w` periodic on the cell and
:math:`\bf q` in the cell's Brillouin zone; the Jacobian maps Bloch waves of one
:math:`\bf q` onto themselves, so the spectrum is the union over :math:`\bf q` of the
spectra of the Bloch Jacobians :math:`J_{\bf q} = e^{-i{\bf q}\cdot{\bf x}} J
e^{i{\bf q}\cdot{\bf x}}` on the periodic functions. Instead of choosing a larger
cell (which admits only the q of its own reciprocal lattice) one samples
:math:`\bf q` on a grid over the zone.

On the Fourier modes :math:`\bf k` of the cell every Laplacian becomes the shifted
symbol :math:`-|{\bf k} + {\bf q}|^2`; multiplications by functions of :math:`u` are
convolutions with their Fourier coefficients. With :math:`V = -2bu - 3cu^2 + \Gamma_1
Lu + \tfrac{\Gamma_2}{2} L(u^2)` the linearisation of the rate of
:func:`gsh_pypde.pde.nonlinear_rate` is

.. math:: J_{\bf q} = \Lambda_{\bf q} + V + \Gamma_1 (L_{\bf q} u + u L_{\bf q})
          + \Gamma_2\, u L_{\bf q} u ,

a Hermitian matrix (the GSH is a gradient flow) assembled from the coefficients of
:math:`u` on the dealiasing grid. The products are exact (alias-free convolutions): at
:math:`{\bf q} = 0` this is the package's Jacobian under dealias ``"2"`` (the default,
which resolves the cubic products exactly), checked to round-off in the tests. At
:math:`{\bf q} = 0` the translation modes (zero eigenvalues) are excluded, as in
:func:`~.linear_stability.stability`; near :math:`{\bf q} = 0` they continue into the
phase (Goldstone) modes whose rates :math:`\approx -D q^2` decide long-wave
(Eckhaus, zigzag) stability.

The q grid: :math:`{\bf q} = (i/N)\,{\bf b}_1 + (j/N)\,{\bf b}_2`, :math:`0 \le i, j < N`,
with the reciprocal vectors :math:`{\bf b}_i = 2\pi/L_i` of the rectangular cell (a
multiple of the hexagon cell: the spectrum of the hexagons' own zone is folded into
it). An even N contains the q of the 2 x 2 cell, a multiple of 3 those of the 3 x 3.
Only half the grid is computed: :math:`J_{-{\bf q}} = \bar J_{\bf q}` (a real
equation) has the same spectrum.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from ...tools.validation import check_choice, check_int
from .branches import Branch
from .maxwell import interpolated_state
from .problem import SteadyProblem

__all__ = [
    "BLOCH_BISECTIONS",
    "BLOCH_MODES",
    "BlochOperator",
    "BlochSpectrum",
    "bloch_branch",
    "bloch_limit_along",
    "bloch_limits",
    "bloch_spectrum",
]


#: rules for the retained modes at each q (:meth:`BlochOperator.modes`)
BLOCH_MODES = ("fixed", "cell")


class BlochOperator:
    """The Bloch Jacobians :math:`J_{\\bf q}` of one steady state (module docstring).

    Args:
        modes: the retained modes at each q (:data:`BLOCH_MODES`, :meth:`modes`).
        problem, y, p: the state (a planar Fourier basis with constant coefficients,
            else ValueError).
    """

    def __init__(self, problem: SteadyProblem, y: np.ndarray, p: float, modes: str = "fixed"):
        self.mode_rule = check_choice("modes", modes, BLOCH_MODES)
        basis = problem.basis
        lengths = getattr(basis, "lengths", None)
        if lengths is None or basis.eigenvalues is None or basis.calculus is not None:
            raise ValueError(
                f"--bloch needs a periodic planar cell (a Fourier basis), got "
                f"{type(basis).__name__}"
            )
        self.lengths = np.asarray(lengths, dtype=float)
        self.k0 = 2.0 * math.pi / self.lengths  # reciprocal vectors of the cell
        self.coefficients = problem.model(p)["eq"].coefficients
        fine = problem.fine
        self.fine_shape = tuple(fine.shape)
        self.shape = tuple(basis.shape)
        self.kmax = np.array([(n - 1) // 2 for n in self.shape])
        if any(4 * k >= n for k, n in zip(self.kmax, self.fine_shape, strict=True)):
            raise ValueError(
                "--bloch needs the dealiasing grid of dealias '2' (it resolves the products "
                "of u, u and w exactly)"
            )
        u = problem.fine_values(y).reshape(self.fine_shape)
        self.uhat = np.fft.fftn(u) / u.size
        lap = -sum(
            (self.k0[i] * _fft_index(n))[_axis(i, u.ndim)] ** 2 for i, n in enumerate(u.shape)
        )
        co = self.coefficients
        lu = np.real(np.fft.ifftn(lap * self.uhat) * u.size)
        lu2 = np.real(np.fft.ifftn(lap * np.fft.fftn(u * u)))
        v = -2.0 * co["b"] * u - 3.0 * co["c"] * u * u + co["Gamma1"] * lu
        v = v + 0.5 * co["Gamma2"] * lu2
        self.vhat = np.fft.fftn(v) / v.size
        self._precompute()
        self.translations = self._translations()
        self.rate_scale = problem.rate_scale(p)

    def modes(self, q: np.ndarray) -> np.ndarray:
        r"""The retained modes at q. ``"fixed"``: the cell's own modes
        :math:`|m_i| \le (n_i - 1)/2` at every q (the same truncation for every q, so
        the spectrum is continuous in q). ``"cell"``: the integer m with
        :math:`|m_i + q_i/b_i| < n_i/2`, the wavenumbers :math:`k + q` below the grid's
        Nyquist wavenumber: for the q of an M x M cell exactly the modes of that cell
        (its spectrum is the union of theirs), but with modes just below the Nyquist
        wavenumber that q = 0 drops, which at coarse resolution shift the small-q rates
        (measured at R/h = 40, Sigma_e = 33: 2e-5 a_c at 12 points per wavelength,
        7e-7 at 16; with ``"fixed"`` 12 and 16 points per wavelength agree to 3e-7 to
        1e-6)."""
        if self.mode_rule == "fixed":
            return _mode_grid(self.kmax)
        f = np.asarray(q, dtype=float) / self.k0
        axes = []
        for fi, n in zip(f, self.shape, strict=True):
            m = np.arange(math.floor(-n / 2 - fi) - 1, math.ceil(n / 2 - fi) + 2)
            axes.append(m[np.abs(m + fi) < n / 2 - 1e-12])
        return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)

    def laplacian(self, q: np.ndarray, modes: np.ndarray) -> np.ndarray:
        r"""The shifted Laplacian symbol :math:`-|{\bf k} + {\bf q}|^2` of the modes."""
        k = modes * self.k0 + np.asarray(q, dtype=float)
        return -np.sum(k * k, axis=1)

    def _precompute(self) -> None:
        """The q-independent pieces on the superset of every q's modes: the products
        with V and u, and the G2 term as a polynomial in q
        (:math:`-|{\bf k}+{\bf q}|^2 = -|{\bf k}|^2 - 2{\bf k}\\cdot{\bf q} - |{\bf q}|^2`)."""
        co = self.coefficients
        half = np.array([n // 2 + 1 for n in self.shape])
        self._sup = _mode_grid(half)  # |m_i| <= n_i/2 + 1 covers q in [0, b)
        self._half = half
        sup = self._sup
        self._V = _convolution(self.vhat, sup, sup, 2 * self.kmax)
        self._U = _convolution(self.uhat, sup, sup, self.kmax) if co["Gamma1"] else None
        self._G2 = None
        if co["Gamma2"]:
            modes2 = _mode_grid(half + self.kmax)  # the modes of u * w
            U2 = _convolution(self.uhat, modes2, sup, self.kmax)
            k2 = modes2 * self.k0
            H = U2.conj().T
            self._G2 = (
                (H * -np.sum(k2 * k2, axis=1)) @ U2,
                [(H * (-2.0 * k2[:, i])) @ U2 for i in range(k2.shape[1])],
                -(H @ U2),
            )

    def _positions(self, modes: np.ndarray) -> np.ndarray:
        """Rows of the superset (:meth:`_precompute`) holding the given modes."""
        width = 2 * self._half + 1
        idx = np.zeros(modes.shape[0], dtype=int)
        for i in range(modes.shape[1]):
            idx = idx * width[i] + (modes[:, i] + self._half[i])
        return idx

    def matrix(self, q: np.ndarray) -> np.ndarray:
        r"""The Hermitian Bloch Jacobian at wave vector q (physical units, :math:`0 \le
        q_i < b_i`), on :meth:`modes`."""
        co = self.coefficients
        q = np.asarray(q, dtype=float)
        modes = self.modes(q)
        sel = np.ix_(*(2 * [self._positions(modes)]))
        lam = self.laplacian(q, modes)
        jac = self._V[sel].copy()
        jac[np.diag_indices_from(jac)] += co["gamma0"] * lam - co["gamma2"] * lam * lam - co["a"]
        if self._U is not None:
            U = self._U[sel]
            jac += co["Gamma1"] * (lam[:, None] * U + U * lam[None, :])
        if self._G2 is not None:
            a0, a1, b = self._G2
            g2 = a0[sel] + float(q @ q) * b[sel]
            for i, ai in enumerate(a1):
                g2 += q[i] * ai[sel]
            jac += co["Gamma2"] * g2
        return 0.5 * (jac + jac.conj().T)

    def _translations(self) -> np.ndarray:
        """Orthonormal translation generators on the modes at q = 0 (rank-revealing)."""
        modes = self.modes(np.zeros(self.k0.size))
        c = _convolution(self.uhat, modes, np.zeros((1, self.k0.size), dtype=int), self.kmax)
        T = np.stack([1j * self.k0[i] * modes[:, i] * c[:, 0] for i in range(self.k0.size)], 1)
        if not np.any(T):
            return np.zeros((modes.shape[0], 0), dtype=complex)
        u_, s, _ = np.linalg.svd(T, full_matrices=False)
        return u_[:, s > 1e-8 * s[0]]

    def eigenvalues(self, q: np.ndarray, nev: int = 4) -> np.ndarray:
        """The largest ``nev`` eigenvalues of :math:`J_{\\bf q}` (largest first); at
        q = 0 without the translation modes."""
        jac = self.matrix(q)
        if not np.any(q) and self.translations.shape[1]:
            Z = sla.null_space(self.translations.conj().T)
            jac = Z.conj().T @ jac @ Z
        n = jac.shape[0]
        k = min(nev, n)
        mu = sla.eigh(jac, eigvals_only=True, subset_by_index=[n - k, n - 1])
        return mu[::-1]


@dataclass
class BlochSpectrum:
    """The largest growth rate over a grid of Bloch wave vectors.

    ``rates[i, j]`` is the largest eigenvalue at :math:`{\\bf q} = (i/N) {\\bf b}_1 +
    (j/N) {\\bf b}_2` (1D cells: ``rates[i]``), ``max_rate`` their maximum,
    ``q_max`` its wave vector (folded into the zone centred on 0, physical units) and
    ``q_max_index`` its grid index; ``stable`` whether ``max_rate <= zero_tol``.
    """

    n_q: int
    rates: np.ndarray
    max_rate: float
    q_max: np.ndarray
    q_max_index: tuple[int, ...]
    zero_tol: float
    reciprocal: np.ndarray

    @property
    def stable(self) -> bool:
        return self.max_rate <= self.zero_tol

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_q": self.n_q,
            "max_rate": self.max_rate,
            "q_max": self.q_max.tolist(),
            "stable": self.stable,
        }


def bloch_spectrum(
    problem: SteadyProblem,
    y: np.ndarray,
    p: float,
    n_q: int = 8,
    *,
    zero_tol: float = 1e-7,
    modes: str = "fixed",
) -> BlochSpectrum:
    """The largest Bloch growth rate on an ``n_q`` per direction grid (module
    docstring); ``zero_tol`` in units of a_c, as :func:`~.linear_stability.stability`."""
    check_int("n_q", n_q, minimum=1)
    op = BlochOperator(problem, y, p, modes)
    dim = op.k0.size
    rates = np.full((n_q,) * dim, -np.inf)
    for index in np.ndindex(*rates.shape):
        mirror = tuple((-i) % n_q for i in index)
        if np.isfinite(rates[mirror]):  # J_{-q} = conj(J_q): the same spectrum
            rates[index] = rates[mirror]
            continue
        q = np.array(index, dtype=float) / n_q * op.k0
        rates[index] = op.eigenvalues(q, nev=1)[0]
    best = np.unravel_index(int(np.argmax(rates)), rates.shape)
    folded = np.array([(i + n_q // 2) % n_q - n_q // 2 for i in best], dtype=float)
    return BlochSpectrum(
        n_q=n_q,
        rates=rates,
        max_rate=float(rates[best]),
        q_max=folded / n_q * op.k0,
        q_max_index=tuple(int(i) for i in best),
        zero_tol=zero_tol * op.rate_scale,
        reciprocal=op.k0,
    )


# ---------------------------------------------------------------------- along a branch
def bloch_branch(
    problem: SteadyProblem,
    branch: Branch,
    n_q: int,
    stop: Callable[[], bool] | None = None,
    modes: str = "fixed",
) -> dict[str, np.ndarray] | None:
    """:func:`bloch_spectrum` at every point of a branch: arrays p, max_rate (units of
    the rate), q_over_k (the most unstable wave vector in units of the scene's k_c),
    stable and zero_tol. None if ``stop()`` says so before a point."""
    rows = []
    for q in branch.points:
        if stop is not None and stop():
            return None
        rows.append(bloch_spectrum(problem, q.y, q.p, n_q, modes=modes))
    k_c = np.array([problem.model(q.p)["params"].k_c for q in branch.points])
    return {
        "p": np.array([q.p for q in branch.points]),
        "max_rate": np.array([r.max_rate for r in rows]),
        "q_over_k": np.array([r.q_max for r in rows]) / k_c[:, None] if rows else np.zeros((0, 1)),
        "stable": np.array([r.stable for r in rows], dtype=bool),
        "zero_tol": np.array([r.zero_tol for r in rows]),
    }


#: bisection steps of a Bloch threshold (each one Newton solve and one q grid)
BLOCH_BISECTIONS = 30


def bloch_limits(
    problem: SteadyProblem,
    branch: Branch,
    arrays: dict[str, np.ndarray],
    start: int,
    n_q: int,
    modes: str = "fixed",
) -> dict[str, dict[str, Any]]:
    """Where the Bloch-stable segment of a branch that holds point ``start`` ends, going
    down and up in the branch's order: ``{"lower": ..., "upper": ...}``, each with
    ``value`` (None: stable to the end of the branch), ``q_over_k`` (the most unstable
    q just beyond), ``method`` (``"bisection"`` on Newton-solved states to 1e-6
    relative, or ``"linear"`` interpolation of the largest rate between the two
    points when a state between them cannot be solved) and ``error`` (the final
    bracket in p)."""
    if not arrays["stable"][start]:
        return {k: {"value": None, "note": "unstable at the start"} for k in ("lower", "upper")}
    out = {
        key: bloch_limit_along(problem, branch, arrays, start, step, n_q, modes)
        for key, step in (("down", -1), ("up", 1))
    }
    lo_first = branch.points[0].p <= branch.points[-1].p
    return (
        {"lower": out["down"], "upper": out["up"]}
        if lo_first
        else {
            "lower": out["up"],
            "upper": out["down"],
        }
    )


def bloch_limit_along(
    problem: SteadyProblem,
    branch: Branch,
    arrays: dict[str, np.ndarray],
    start: int,
    step: int,
    n_q: int,
    modes: str = "fixed",
) -> dict[str, Any]:
    """Where the Bloch-stable run of points from ``start`` ends in the direction ``step``
    (-1 or +1 in the branch's order): the entry of :func:`bloch_limits`, with ``index``
    the last stable and the first unstable point (None: stable to the end, or unstable
    at the start)."""
    stable = arrays["stable"]
    if not stable[start]:
        return {"value": None, "note": "unstable at the start"}
    i = start
    while 0 <= i + step < stable.size and stable[i + step]:
        i += step
    j = i + step
    if not 0 <= j < stable.size:
        return {"value": None, "note": "stable to the end of the branch"}
    ends = (branch.points[i], branch.points[j])
    return {**_bisect_limit(problem, ends, arrays, (i, j), n_q, modes), "index": [i, j]}


def _bisect_limit(problem, ends, arrays, index, n_q, modes) -> dict[str, Any]:
    """The Bloch stability change between a stable point a and an unstable b."""
    a, b = ends
    i, j = index
    ra, rb = arrays["max_rate"][i] - arrays["zero_tol"][i], arrays["max_rate"][j]
    rb -= arrays["zero_tol"][j]
    p_lin = a.p - ra * (b.p - a.p) / (rb - ra) if rb != ra else 0.5 * (a.p + b.p)
    lo, hi, q_hi = a.p, b.p, arrays["q_over_k"][j]
    k_c = problem.model(a.p)["params"].k_c
    for _ in range(BLOCH_BISECTIONS):
        if abs(hi - lo) <= 1e-6 * (1.0 + abs(lo)):
            break
        mid = 0.5 * (lo + hi)
        y = interpolated_state(problem, a, b, mid)
        if y is None:
            return {
                "value": p_lin,
                "q_over_k": q_hi.tolist(),
                "method": "linear",
                "error": abs(b.p - a.p),
            }
        spec = bloch_spectrum(problem, y, mid, n_q, modes=modes)
        if spec.stable:
            lo = mid
        else:
            hi, q_hi = mid, spec.q_max / k_c
    return {
        "value": 0.5 * (lo + hi),
        "q_over_k": np.asarray(q_hi).tolist(),
        "method": "bisection",
        "error": abs(hi - lo),
        "p_linear": p_lin,
    }


# ---------------------------------------------------------------------- helpers
def _mode_grid(kmax: list[int]) -> np.ndarray:
    """Integer mode vectors with |m_i| <= kmax_i, one per row."""
    axes = [np.arange(-k, k + 1) for k in kmax]
    return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)


def _fft_index(n: int) -> np.ndarray:
    return np.fft.fftfreq(n, 1.0 / n)


def _axis(i: int, ndim: int) -> tuple[Any, ...]:
    return tuple(slice(None) if j == i else None for j in range(ndim))


def _convolution(
    fhat: np.ndarray, rows: np.ndarray, cols: np.ndarray, support: np.ndarray
) -> np.ndarray:
    r"""The matrix of multiplication by f on the modes, :math:`\hat f(m_r - m_c)`, from
    the full FFT (norm 'forward') of f, whose coefficients vanish beyond ``support``
    per axis (zero there: no lookup of an aliased index)."""
    diff = rows[:, None, :] - cols[None, :, :]
    idx = tuple(diff[..., i] % fhat.shape[i] for i in range(rows.shape[1]))
    inside = np.all(np.abs(diff) <= np.asarray(support), axis=-1)
    return np.where(inside, fhat[idx], 0.0)
