"""Registering spectral operators of a grid with py-pde's numpy and numba backends."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pde.backends.numpy import NumpyBackend

Operator = Callable[..., Any]


def numba_wrapper(factory: Callable[..., Operator]) -> Callable[..., Operator]:
    """A numba-compilable operator factory calling the numpy operator in object mode.

    The transforms run in their libraries either way; the wrapper only lets py-pde's
    numba backend (its default) compile code that calls them (about 0.5 s).
    """

    def numba_factory(grid, **kwargs) -> Operator:
        import numba

        op_numpy = factory(grid, **kwargs)

        @numba.njit
        def op(arr, out):
            with numba.objmode():
                op_numpy(arr, out)

        return op

    numba_factory.__doc__ = factory.__doc__
    return numba_factory


def register_operators(grid_class: type, operators: dict[str, tuple]) -> None:
    """Register ``name -> (factory, rank_in, rank_out)`` for both py-pde backends."""
    for name, (factory, rank_in, rank_out) in operators.items():
        NumpyBackend.register_operator(
            grid_class, name, factory, rank_in=rank_in, rank_out=rank_out
        )
    try:
        from pde.backends.numba.backend import NumbaBackend
    except ImportError:  # pragma: no cover - numba is a py-pde dependency
        return
    for name, (factory, rank_in, rank_out) in operators.items():
        NumbaBackend.register_operator(
            grid_class, name, numba_wrapper(factory), rank_in=rank_in, rank_out=rank_out
        )
