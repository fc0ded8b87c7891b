r"""Exponential time differencing (ETD) schemes, registered by name.

In a spectral basis the GSH splits into a diagonal linear part and a nonlinear rest,
:math:`\partial_t \hat u = \Lambda \hat u + \hat N(\hat u)`. The stiff :math:`\Lambda`
is integrated exactly with :math:`z = \Lambda h` and the functions
:math:`\varphi_1 = (e^z-1)/z`, :math:`\varphi_2 = (e^z-1-z)/z^2`,
:math:`\varphi_3 = (e^z-1-z-z^2/2)/z^3` (:func:`phi_functions`). A scheme does one step
and returns an embedded error estimate with it; the step controller
(:mod:`gsh_pypde.solvers.control`) decides what to do with it.

* ``"etdrk2"`` (Cox & Matthews 2002):
  :math:`a = e^z \hat u + h\varphi_1 N(\hat u)`,
  :math:`\hat u_{n+1} = a + h\varphi_2 [N(a) - N(\hat u)]`; 2 evaluations of N per step.
  Error estimate: the difference to the ETD1 (exponential Euler) value :math:`a`
  (order 1 estimator, local extrapolation: the ETDRK2 value is kept).
* ``"etdrk4"`` (Cox & Matthews 2002, coefficients as in Kassam & Trefethen 2005);
  4 evaluations of N per step. Error estimate: the difference to the second-order value
  :math:`e^z\hat u + h\varphi_1 N_u + h\varphi_2 (N_c - N_u)` built from the same stages
  (order 2 estimator).

A new scheme subclasses :class:`ETDScheme`, sets ``name``, ``order``, ``error_order``
and implements :meth:`ETDScheme.step`; :func:`register_scheme` makes it available to the
solver by name (and the tests sweep :data:`SCHEMES`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import OrderedDict
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from . import _combine

__all__ = ["DEFAULT_SCHEME", "ETDRK2", "ETDRK4", "ETDScheme", "SCHEMES", "phi_functions"]

#: name -> scheme class; filled by :func:`register_scheme`
SCHEMES: dict[str, type[ETDScheme]] = {}

#: The default scheme of the solver and of every preset: at equal error ETDRK4 was
#: 2-4x cheaper than ETDRK2 on the planar benchmark (benchmarks/planar.py).
DEFAULT_SCHEME = "etdrk4"

#: How many step sizes' coefficient arrays a scheme keeps (the controller rounds steps
#: to a grid of 8 per octave, so a run reuses a handful).
COEFFICIENT_CACHE_SIZE = 16


def phi_functions(z: np.ndarray, kmax: int = 3) -> list[np.ndarray]:
    r"""The functions :math:`\varphi_0 = e^z, \varphi_1, \dots, \varphi_{k_{max}}` of ETD.

    :math:`\varphi_{k+1}(z) = (\varphi_k(z) - 1/k!)/z`, :math:`\varphi_k(0) = 1/k!`.
    For :math:`|z| < 1` the Taylor series :math:`\sum_j z^j/(j+k)!` (24 terms, truncation
    below :math:`10^{-24}`) avoids the cancellation of the recurrence; for
    :math:`|z| \ge 1` the recurrence starting from ``expm1`` loses at most a factor of
    about 10 in relative accuracy. Underflow of :math:`e^z` for very negative z is
    harmless (treated as 0).

    Args:
        z: real array :math:`\Lambda h`; must be <= 700 (no overflow).
        kmax: highest index.

    Returns:
        list of arrays ``[phi_0, ..., phi_kmax]`` shaped like ``z``.
    """
    z = np.asarray(z, dtype=float)
    if z.size and np.max(z) > 700.0:
        raise ValueError(
            f"time step too large: max(Lambda*dt) = {np.max(z):.3g} > 700 overflows exp "
            "(allowed: dt * max growth rate <= 700)"
        )
    small = np.abs(z) < 1.0
    zs = np.where(small, 1.0, z)  # safe divisor
    with np.errstate(under="ignore"):
        phis = [np.exp(z)]
        big = np.expm1(zs) / zs
    zsm = np.where(small, z, 0.0)
    fact = 1.0
    for k in range(1, kmax + 1):
        if k > 1:
            big = (big - 1.0 / fact) / zs
        fact *= k
        # Horner evaluation of sum_{j=0}^{23} z^j / (j+k)!
        series = np.zeros_like(z)
        for j in range(23, -1, -1):
            series = series * zsm + 1.0 / math.factorial(j + k)
        phis.append(np.where(small, series, big))
    return phis


def register_scheme(cls: type[ETDScheme]) -> type[ETDScheme]:
    """Class decorator adding a scheme to :data:`SCHEMES` under its ``name``."""
    SCHEMES[cls.name] = cls
    return cls


class ETDScheme(ABC):
    """One exponential step with an embedded error estimate.

    Args:
        lin: the diagonal linear part :math:`\\Lambda` (coefficient-shaped).
        nonlinear: ``N(coeffs) -> coeffs``.
    """

    name: ClassVar[str]
    order: ClassVar[int]
    error_order: ClassVar[int]
    #: evaluations of the nonlinear term per step
    stages: ClassVar[int]
    #: whether :meth:`step` accepts ``n0 = N(c)`` computed by the caller (the solver
    #: then reuses the evaluation at an accepted state for the next step and for the
    #: retries after a rejection)
    reuses_first_stage: ClassVar[bool] = False

    def __init__(self, lin: np.ndarray, nonlinear: Callable[[np.ndarray], np.ndarray]):
        self.lin = np.asarray(lin, dtype=float)
        self.nonlinear = nonlinear
        self._cache: OrderedDict[float, Any] = OrderedDict()
        # the rates take few distinct values (one per degree l on the sphere, per |k|^2
        # on a patch): coefficients are computed on those and expanded
        if self.lin.ndim and self.lin.size:
            self._lin_values, inverse = np.unique(self.lin, return_inverse=True)
            self._lin_inverse = inverse.reshape(self.lin.shape)
        else:
            self._lin_values, self._lin_inverse = self.lin, None

    def _expand(self, arrays: Any) -> Any:
        """Arrays on the distinct rates -> arrays shaped like the rates (dict or list)."""
        if self._lin_inverse is None:
            return arrays
        inv = self._lin_inverse
        if isinstance(arrays, dict):
            return {k: v[inv] for k, v in arrays.items()}
        return tuple(v[inv] for v in arrays)

    def coefficients(self, h: float) -> Any:
        """Coefficient arrays of a step of size h (cached)."""
        co = self._cache.get(h)
        if co is None:
            co = self._make_coefficients(h)
            self._cache[h] = co
            if len(self._cache) > COEFFICIENT_CACHE_SIZE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(h)
        return co

    @abstractmethod
    def _make_coefficients(self, h: float) -> Any:
        """Coefficient arrays of a step of size h."""

    @abstractmethod
    def step(self, c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance coefficients ``c`` by ``h``: ``(new, error estimate)``.

        Schemes with ``reuses_first_stage`` take a keyword ``n0``: ``N(c)`` if known."""


@register_scheme
class ETDRK2(ETDScheme):
    """Cox-Matthews ETDRK2 with the ETD1 value as embedded estimate (module docstring)."""

    name = "etdrk2"
    order = 2
    error_order = 1
    stages = 2
    reuses_first_stage = True

    def _make_coefficients(self, h: float) -> tuple[np.ndarray, ...]:
        e, p1, p2 = phi_functions(self._lin_values * h, 2)
        return self._expand((e, h * p1, h * p2))

    def step(
        self, c: np.ndarray, h: float, n0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        e, hp1, hp2 = self.coefficients(h)
        nu = self.nonlinear(c) if n0 is None else n0
        a = _combine.axpby(e, c, hp1, nu)
        return _combine.etdrk2_final(a, self.nonlinear(a), nu, hp2)


@register_scheme
class ETDRK4(ETDScheme):
    """Cox-Matthews ETDRK4 with an embedded second-order estimate (module docstring)."""

    name = "etdrk4"
    order = 4
    error_order = 2
    stages = 4
    reuses_first_stage = True

    def _make_coefficients(self, h: float) -> dict[str, np.ndarray]:
        z = self._lin_values * h
        e, p1, p2, p3 = phi_functions(z, 3)
        e2, q1 = phi_functions(0.5 * z, 1)
        return self._expand(
            {
                "E": e,
                "E2": e2,
                "Q": 0.5 * h * q1,
                "f1": h * (p1 - 3.0 * p2 + 4.0 * p3),
                "f2": h * (p2 - 2.0 * p3),
                "f3": h * (4.0 * p3 - p2),
                "hp1": h * p1,
                "hp2": h * p2,
            }
        )

    def step(
        self, c: np.ndarray, h: float, n0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        co = self.coefficients(h)
        N = self.nonlinear
        nu = N(c) if n0 is None else n0
        a = _combine.axpby(co["E2"], c, co["Q"], nu)
        na = N(a)
        b = _combine.axpby(co["E2"], c, co["Q"], na)
        nb = N(b)
        nc = N(_combine.etdrk4_stage_c(co["E2"], a, co["Q"], nb, nu))
        # the error estimate new - low, with low = E c + h phi1 N_u + h phi2 (N_c - N_u)
        # the embedded second-order value, is formed directly: 2 f2 (N_a + N_b - N_u - N_c)
        return _combine.etdrk4_final(c, nu, na, nb, nc, co)
