"""Equality and hashing from one key, for the grids and coordinate systems of this package.

py-pde compares grids with ``__eq__`` and caches by ``_cache_hash``; every grid here
derives both from a tuple ``_key()`` that fixes its state (radius, resolution, surface
parameters or the digest of the mesh arrays), so the two can never disagree.
"""

from __future__ import annotations


class KeyedIdentity:
    """``__eq__``, ``__hash__`` and ``_cache_hash`` from ``_key()`` (same class and same key)."""

    def _key(self) -> tuple:  # pragma: no cover - every subclass defines it
        raise NotImplementedError

    def __eq__(self, other) -> bool:
        if not isinstance(other, self.__class__):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return self._cache_hash()

    def _cache_hash(self) -> int:
        return hash((self.__class__.__name__, *self._key()))

    def compatible_with(self, other) -> bool:
        """Whether `other` is the same kind of grid with the same state."""
        return isinstance(other, self.__class__) and self._key() == other._key()
