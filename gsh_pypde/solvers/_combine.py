r"""Fused linear combinations of the ETD stages (numba kernels).

An ETD step combines coefficient arrays with real coefficient functions of the rates
(:math:`e^{z}`, :math:`h\varphi_k(z)`, ...). Written with numpy, ETDRK4's combinations
are about 25 passes over the coefficients with temporaries; each kernel here is one
pass. Arrays are flattened views (C-contiguous); the coefficient functions are real,
the stages complex. Compiled once per machine (``cache=True``).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["axpby", "etdrk2_final", "etdrk4_final", "etdrk4_stage_c"]

_FASTMATH = {"contract", "nsz"}  # no "nnan"/"ninf": non-finite values must survive


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _axpby(out, a, x, b, y):  # pragma: no cover - compiled
    for i in range(out.size):
        out[i] = a[i] * x[i] + b[i] * y[i]


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _stage_c(out, e2, a, q, nb, nu):  # pragma: no cover - compiled
    for i in range(out.size):
        out[i] = e2[i] * a[i] + q[i] * (2.0 * nb[i] - nu[i])


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _etdrk4_final(new, err, c, nu, na, nb, nc, e, f1, f2, f3):  # pragma: no cover
    for i in range(new.size):
        f = 2.0 * f2[i]
        new[i] = e[i] * c[i] + f1[i] * nu[i] + f * (na[i] + nb[i]) + f3[i] * nc[i]
        # new - (E c + h phi1 N_u + h phi2 (N_c - N_u)): the coefficients of N_u and N_c
        # reduce to -2 f2 (f1 - h phi1 + h phi2 = f3 - h phi2 = h (4 phi3 - 2 phi2))
        err[i] = f * ((na[i] + nb[i]) - (nu[i] + nc[i]))


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _etdrk2_final(new, err, a, na, nu, hp2):  # pragma: no cover - compiled
    for i in range(new.size):
        d = hp2[i] * (na[i] - nu[i])
        err[i] = d
        new[i] = a[i] + d


def _flat(x: np.ndarray) -> np.ndarray:
    return x.reshape(-1)


def axpby(a: np.ndarray, x: np.ndarray, b: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``a x + b y`` (a new array shaped like x)."""
    out = np.empty_like(x)
    _axpby(_flat(out), _flat(a), _flat(x), _flat(b), _flat(y))
    return out


def etdrk4_stage_c(
    e2: np.ndarray, a: np.ndarray, q: np.ndarray, nb: np.ndarray, nu: np.ndarray
) -> np.ndarray:
    """ETDRK4's third stage value ``E2 a + Q (2 N_b - N_u)``."""
    out = np.empty_like(a)
    _stage_c(_flat(out), _flat(e2), _flat(a), _flat(q), _flat(nb), _flat(nu))
    return out


def etdrk4_final(c, nu, na, nb, nc, co) -> tuple[np.ndarray, np.ndarray]:
    """ETDRK4's new value and its difference to the embedded second-order value."""
    new, err = np.empty_like(c), np.empty_like(c)
    args = [c, nu, na, nb, nc, co["E"], co["f1"], co["f2"], co["f3"]]
    _etdrk4_final(_flat(new), _flat(err), *(_flat(x) for x in args))
    return new, err


def etdrk2_final(a, na, nu, hp2) -> tuple[np.ndarray, np.ndarray]:
    """ETDRK2's new value ``a + h phi_2 (N_a - N_u)`` and its correction (the estimate)."""
    new, err = np.empty_like(a), np.empty_like(a)
    _etdrk2_final(_flat(new), _flat(err), _flat(a), _flat(na), _flat(nu), _flat(hp2))
    return new, err
