"""Input validation: one place for the checks and the wording of their error messages.

Every check raises :class:`ValueError` with one line that names the parameter, the value
and the allowed range, e.g. ``"tolerance = 2.0 is out of range (allowed: 0 < tolerance <
1)"``. The command line prints that line and exits with status 2.
"""

from __future__ import annotations

import math
import numbers
import operator
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = [
    "OptionNotApplicable",
    "check_array",
    "check_choice",
    "check_int",
    "check_nonnegative",
    "check_positive",
    "check_range",
    "check_real",
    "check_time_range",
    "is_number",
]


def is_number(value: Any) -> bool:
    """Whether ``value`` is a finite real number (bools are not numbers here)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    return math.isfinite(float(value))


def check_real(name: str, value: Any, allowed: str = "finite") -> float:
    """``value`` as a finite float; ``allowed`` describes the range in the message."""
    if isinstance(value, (bool, str, bytes)):
        # a string such as '1' would pass float() but stay a string in the caller's object
        raise ValueError(f"{name} must be a real number ({allowed}), got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number ({allowed}), got {value!r}") from None
    if not math.isfinite(x):
        detail = "" if allowed == "finite" else f" ({allowed})"
        raise ValueError(f"{name} must be finite{detail}, got {value!r}")
    return x


def check_range(
    name: str,
    value: Any,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = True,
    hi_open: bool = True,
) -> float:
    """Check ``lo < value < hi`` (``<=`` for closed ends) and return the float."""
    lo_s = "" if lo is None else f"{lo:g} {'<' if lo_open else '<='} "
    hi_s = "" if hi is None else f" {'<' if hi_open else '<='} {hi:g}"
    allowed = f"allowed: {lo_s}{name}{hi_s}" if (lo is not None or hi is not None) else "finite"
    x = check_real(name, value, allowed)
    bad = False
    if lo is not None:
        bad |= x <= lo if lo_open else x < lo
    if hi is not None:
        bad |= x >= hi if hi_open else x > hi
    if bad:
        raise ValueError(f"{name} = {value!r} is out of range ({allowed})")
    return x


def check_positive(name: str, value: Any) -> float:
    """A finite number > 0."""
    return check_range(name, value, lo=0.0)


def check_nonnegative(name: str, value: Any) -> float:
    """A finite number >= 0."""
    return check_range(name, value, lo=0.0, lo_open=False)


def check_int(
    name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None
) -> int:
    """An integer (not a bool, not a float) within ``[minimum, maximum]``."""
    lo = "" if minimum is None else f"{minimum} <= "
    hi = "" if maximum is None else f" <= {maximum}"
    allowed = f"allowed: integer {lo}{name}{hi}".replace("integer  ", "integer ")
    if isinstance(value, bool):
        raise ValueError(f"{name} must be an integer ({allowed}), got {value!r}")
    try:
        n = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be an integer ({allowed}), got {value!r}") from None
    if (minimum is not None and n < minimum) or (maximum is not None and n > maximum):
        raise ValueError(f"{name} = {value!r} is out of range ({allowed})")
    return int(n)


def check_choice(name: str, value: Any, allowed: Iterable[Any]) -> Any:
    """``value`` if it is one of ``allowed`` (compared with ==, strings only as strings)."""
    options = list(allowed)
    for option in options:
        if type(value) is type(option) and value == option:
            return value
    shown = ", ".join(repr(o) if not isinstance(o, str) else o for o in options)
    raise ValueError(f"{name} = {value!r} is not supported (allowed: {shown})")


def check_time_range(t_range: Any, name: str = "t_range") -> tuple[float, float]:
    """py-pde's time range: ``T`` (from 0) or ``(t_start, t_end)``, finite, with
    ``t_end >= t_start``; returned as a pair of floats."""
    if isinstance(t_range, (str, bytes, bool)):
        single = True  # refused below, naming t_end
    else:
        try:  # as py-pde reads it: a number (also a numpy scalar or 0-d array) is T
            float(t_range)
            single = True
        except (TypeError, ValueError):
            single = False
    pair = (0.0, t_range) if single else t_range
    try:
        t0, t1 = pair
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a number T or a pair (t_start, t_end), got {t_range!r}"
        ) from None
    allowed = f"{name} = {t_range!r}; allowed: t_start <= t_end"
    t0 = check_real("t_start", t0, allowed)
    t1 = check_real("t_end", t1, allowed)
    if t1 < t0:
        raise ValueError(f"{name} = {t_range!r} ends before it starts (allowed: t_start <= t_end)")
    return t0, t1


def check_array(name: str, x: Any, *, lo: float | None = None, lo_open: bool = False) -> np.ndarray:
    """A real number or array, finite, and ``>= lo`` (``> lo`` if ``lo_open``)."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number or array, got {x!r}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {_show_values(a)}")
    if lo is not None and np.any(a <= lo if lo_open else a < lo):
        op = "<" if lo_open else "<="
        raise ValueError(
            f"{name} = {_show_values(a)} is out of range (allowed: {lo:g} {op} {name})"
        )
    return a


def _show_values(a: np.ndarray) -> str:
    """A short text for a scalar or array in an error message."""
    if a.ndim == 0:
        return f"{float(a):g}"
    return f"array of {a.size} values in [{np.nanmin(a):g}, {np.nanmax(a):g}]"


class OptionNotApplicable(ValueError):
    """A setting given to a geometry that does not have it.

    Attributes:
        name: the setting (attribute name, e.g. ``"lmax"``).
        geometry: the geometry it was given to.
        owners: the geometries that have it.
    """

    def __init__(self, name: str, geometry: str, owners: list[str], why: str = ""):
        self.name, self.geometry, self.owners, self.why = name, geometry, owners, why
        super().__init__(f"{name} does not apply to geometry {geometry!r} ({self.where})")

    @property
    def where(self) -> str:
        """Which geometries have it, and why not this one."""
        where = f"it is for {', '.join(self.owners)}" if self.owners else "no geometry has it"
        return f"{where}{': ' if self.why else ''}{self.why}"
