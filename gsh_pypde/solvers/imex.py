r"""Implicit-explicit (IMEX) schemes for bases with a sparse linear part (meshes).

On a triangulated surface the GSH's linear part :math:`A = \gamma_0 L - \gamma_2 L^2 - a`
is a sparse matrix, not a diagonal one, so exponential schemes do not apply; the stiff
:math:`\gamma_2 L^2` (eigenvalues up to :math:`\gamma_2 (\pi/h_{edge})^4`) is treated
implicitly and the nonlinear part explicitly.

``"imex-ars222"`` (Ascher, Ruuth & Spiteri 1997, the (2,2,2) L-stable scheme), with
:math:`\gamma = 1 - 1/\sqrt2`, :math:`\delta = 1 - 1/(2\gamma)`:

.. math::
    (I - \gamma h A) Y = u_n + \gamma h N(u_n), \qquad
    (I - \gamma h A) u_{n+1} = u_n + h[(1-\gamma) A Y + \delta N(u_n) + (1-\delta) N(Y)],

second order, one matrix :math:`I - \gamma h A` for both solves, and L-stable (the
stiffest modes are damped, not reflected, which keeps the energy test meaningful). The
embedded first-order value replaces :math:`\delta N(u_n) + (1-\delta) N(Y)` by
:math:`N(u_n)`; its difference to :math:`u_{n+1}` is the error estimate, solved together
with :math:`u_{n+1}` (one factorisation, two right-hand sides).

The matrix :math:`M(I - \gamma h A)` (M the lumped mass, in which the Laplacian is
symmetric) is symmetric, and positive definite while :math:`\gamma h \sigma_{max} < 1`
(:math:`\sigma_{max}` the largest linear growth rate): steps are limited to half of that
bound (:attr:`IMEXARS222.dt_limit`), far above what the explicit nonlinear part allows.
Factorisations (SuperLU with a symmetric ordering, or CHOLMOD when scikit-sparse is
installed) are cached per step size; the step controller's grid of 8 sizes per octave
keeps their number small.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .etd import ETDScheme, register_scheme

__all__ = ["IMEXARS222", "factorize"]

_logger = logging.getLogger(__name__)

#: fraction of the positive-definiteness bound gamma h sigma_max < 1 that steps may use
DT_LIMIT_FRACTION = 0.5


def factorize(matrix: sp.spmatrix) -> Callable[[np.ndarray], np.ndarray]:
    """A solver ``solve(rhs)`` for a sparse symmetric positive definite matrix.

    CHOLMOD (scikit-sparse) when installed, else SuperLU with the symmetric
    minimum-degree ordering and no pivoting (measured on a 50,000-vertex sphere: factor
    2.7-3.8 s, solve 37-50 ms; COLAMD with pivoting 6-9 s and 72-78 ms).
    """
    csc = sp.csc_matrix(matrix)
    try:
        from sksparse.cholmod import cholesky
    except ImportError:
        lu = spla.splu(
            csc,
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        return lu.solve
    return cholesky(csc)


@register_scheme
class IMEXARS222(ETDScheme):
    """IMEX ARS(2,2,2) for a sparse linear part A (module docstring).

    Args:
        lin: the sparse matrix A (``A @ u`` is the linear rate of vertex values u).
        nonlinear: ``N(u) -> u``.
        mass: the lumped mass m (A is symmetric in the m-weighted product).
        sigma_max: the largest linear growth rate (bounds the step, module docstring).
    """

    name = "imex-ars222"
    order = 2
    error_order = 1
    stages = 2
    linear_part = "sparse"

    GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
    DELTA = 1.0 - 1.0 / (2.0 * GAMMA)

    def __init__(
        self,
        lin: Any,
        nonlinear: Callable[[np.ndarray], np.ndarray],
        *,
        mass: np.ndarray | None = None,
        sigma_max: float = 0.0,
    ):
        if not sp.issparse(lin):
            raise ValueError("imex-ars222 needs a sparse linear part (a mesh basis)")
        if mass is None:
            raise ValueError("imex-ars222 needs the basis' mass")
        self.lin = sp.csr_matrix(lin)
        self.nonlinear = nonlinear
        self.mass = np.asarray(mass, dtype=float)
        self.sigma_max = max(float(sigma_max), 0.0)
        self._cache: dict[float, Callable] = {}
        self._order: list[float] = []

    @property
    def dt_limit(self) -> float:
        """Largest step: half of the bound gamma h sigma_max < 1 (inf without growth)."""
        if self.sigma_max <= 0:
            return math.inf
        return DT_LIMIT_FRACTION / (self.GAMMA * self.sigma_max)

    def _make_coefficients(self, h: float) -> Callable[[np.ndarray], np.ndarray]:
        if h > self.dt_limit:
            raise ValueError(
                f"dt = {h:g} is out of range for imex-ars222 (allowed: dt <= {self.dt_limit:.4g}, "
                "half of the bound where the implicit matrix stops being positive definite)"
            )
        n = self.lin.shape[0]
        m = sp.diags(self.mass)
        mat = m @ (sp.identity(n, format="csr") - (self.GAMMA * h) * self.lin)
        mat = 0.5 * (mat + mat.T)  # symmetric up to round-off: make it exactly so
        solve = factorize(mat)
        mass = self.mass

        def apply(rhs: np.ndarray) -> np.ndarray:
            scaled = rhs * (mass[:, None] if rhs.ndim == 2 else mass)
            return np.asarray(solve(scaled))

        return apply

    def coefficients(self, h: float) -> Callable[[np.ndarray], np.ndarray]:
        """The solver of ``(I - gamma h A) x = rhs`` for step h (a few kept)."""
        solve = self._cache.get(h)
        if solve is None:
            solve = self._make_coefficients(h)
            self._cache[h] = solve
            self._order.append(h)
            if len(self._order) > 4:  # factors are large: keep four step sizes
                self._cache.pop(self._order.pop(0), None)
        return solve

    def step(self, c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        solve = self.coefficients(h)
        g, d = self.GAMMA, self.DELTA
        f1 = self.nonlinear(c)
        y = solve(c + (g * h) * f1)
        f2 = self.nonlinear(y)
        base = c + ((1.0 - g) * h) * (self.lin @ y)
        rhs = np.stack([base + h * (d * f1 + (1.0 - d) * f2), base + h * f1], axis=1)
        both = solve(rhs)
        new = both[:, 0]
        return new, new - both[:, 1]
