"""Constants of the theory shared by :mod:`gsh_pypde.theory` and :mod:`gsh_pypde.parameters`."""

from __future__ import annotations

__all__ = ["C1_DEFAULT", "C1_MAX", "C1_MIN"]

#: Best-fit value of the cubic stretching constant (paper: c1 = 0.0188 +- 0.0002).
C1_DEFAULT = 0.0188

#: Range of the fit constant c1 (the paper's fit is 0.0188).
C1_MIN = 1e-6
C1_MAX = 10.0
