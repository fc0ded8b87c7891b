r"""Fused grid arithmetic of the constant-curvature GSH nonlinearity (numba kernels).

The nonlinear part of the rate and the discrete energy density of
:mod:`gsh_pypde.pde` (Laplacian-only form) are pointwise polynomials of :math:`u`,
:math:`L u` and :math:`L(u^2)` on the product grid,

.. math::
    N = -b u^2 - c u^3 + \Gamma_1 [\tfrac12 L(u^2) + u L u] + \tfrac{\Gamma_2}{2} u L(u^2),

    f = -\tfrac{\gamma_0}{2} u L u + \tfrac{\gamma_2}{2} (L u)^2 + \tfrac{a}{2} u^2
        + \tfrac{b}{3} u^3 + \tfrac{c}{4} u^4 - \tfrac{\Gamma_1}{2} u^2 L u
        - \tfrac{\Gamma_2}{8} u^2 L(u^2) .

Written with numpy each operation is one pass over the grid with a temporary array
(about ten passes); here one compiled loop does all of it, and the quadrature of
:math:`f` is accumulated in the same pass. :math:`L(u^2)` comes in one of two forms
(``mode``):

* ``MODE_NONE``: no :math:`L(u^2)` (:math:`\Gamma_1 = \Gamma_2 = 0`, planar scenes);
* ``MODE_LAPLACE``: ``x1`` holds :math:`L(u^2)` (from transforms of :math:`u^2`);
* ``MODE_GRADIENT``: ``x1``, ``x2`` hold the two components of :math:`\nabla u` (times
  ``1/scale``), and :math:`L(u^2) = 2|\nabla u|^2 + 2 u L u` pointwise: exact for the
  band-limited fields of a grid on which every product is resolved.

The rate is written over ``x1`` (each point read, then written): an output array that
is also an input cannot be proved distinct from the others and runs unvectorised (2.5x
slower at 128 x 256, measured), a separate output array costs one more grid array of
memory traffic (1.2x slower at 512 x 1024). ``x1`` must therefore be its own array,
distinct from ``u`` and ``lu`` (``x2`` may be ``u``).

Kernels are compiled once per machine (``cache=True``; the first call of a fresh
install compiles for about a second). Arrays are 2D (rows, points); ``weights`` are the
quadrature weights per row (the sphere's ring weights, or a constant).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["MODE_GRADIENT", "MODE_LAPLACE", "MODE_NONE", "constant_terms", "coefficient_vector"]

MODE_NONE = 0
MODE_LAPLACE = 1
MODE_GRADIENT = 2

# reassociation lets the energy sum vectorise; no "nnan"/"ninf": non-finite values
# must survive to the solver's checks
_FASTMATH = {"reassoc", "contract", "nsz"}


def coefficient_vector(coefficients: dict[str, float], grad_scale: float = 1.0) -> np.ndarray:
    """The kernel's coefficient array ``[b, c, G1, G2/2, gamma0, gamma2, a, grad_scale]``."""
    k = coefficients
    return np.array(
        [
            k["b"],
            k["c"],
            k["Gamma1"],
            0.5 * k["Gamma2"],
            k["gamma0"],
            k["gamma2"],
            k["a"],
            grad_scale,
        ],
        dtype=float,
    )


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH, inline="always")
def _lap_u2(mode, uu, lu, x1, x2, s):
    if mode == MODE_LAPLACE:
        return x1
    if mode == MODE_GRADIENT:
        return 2.0 * s * (x1 * x1 + x2 * x2) + 2.0 * uu * lu
    return 0.0


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _rate_loop(u, lu, x1, x2, co, mode):  # pragma: no cover - compiled
    b, c, g1, g2h, s = co[0], co[1], co[2], co[3], co[7]
    rows, cols = u.shape
    for i in range(rows):
        for j in range(cols):
            uu = u[i, j]
            if mode == MODE_NONE:
                x1[i, j] = -uu * uu * (b + c * uu)
            else:
                l = lu[i, j]
                l2 = _lap_u2(mode, uu, l, x1[i, j], x2[i, j], s)
                x1[i, j] = uu * (g1 * l + g2h * l2 - uu * (b + c * uu)) + 0.5 * g1 * l2


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _rate_energy_loop(u, lu, x1, x2, weights, co, mode, want_rate):  # pragma: no cover
    b, c, g1, g2h = co[0], co[1], co[2], co[3]
    g0, g2, a, s = co[4], co[5], co[6], co[7]
    b3, c4, g1h, g2e = b / 3.0, 0.25 * c, 0.5 * g1, 0.25 * g2h
    rows, cols = u.shape
    total = 0.0
    for i in range(rows):
        acc = 0.0
        for j in range(cols):
            uu = u[i, j]
            l = lu[i, j]
            l2 = _lap_u2(mode, uu, l, x1[i, j], x2[i, j], s)
            u2 = uu * uu
            if want_rate:
                x1[i, j] = uu * (g1 * l + g2h * l2 - uu * (b + c * uu)) + g1h * l2
            acc += l * (0.5 * g2 * l - 0.5 * g0 * uu) + u2 * (
                0.5 * a + uu * (b3 + c4 * uu) - g1h * l - g2e * l2
            )
        total += weights[i] * acc
    return total


def constant_terms(
    u: np.ndarray,
    lu: np.ndarray,
    x1: np.ndarray,
    x2: np.ndarray,
    weights: np.ndarray,
    co: np.ndarray,
    mode: int,
    *,
    rate: bool = True,
    energy: bool = False,
) -> float:
    """Nonlinear rate written over ``x1`` (if ``rate``) and the quadrature of the energy
    density (if ``energy``, else 0). ``lu`` is read only when ``mode`` is not
    ``MODE_NONE`` or the energy is wanted; ``x1``/``x2`` as ``mode`` says (otherwise
    ``x1`` is only written and ``x2`` may be any array of the right shape). ``x1`` is a
    distinct array (module docstring)."""
    if energy:
        return float(_rate_energy_loop(u, lu, x1, x2, weights, co, mode, rate))
    if rate:
        _rate_loop(u, lu, x1, x2, co, mode)
    return 0.0
