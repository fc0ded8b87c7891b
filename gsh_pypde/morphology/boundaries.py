"""Where what forms changes: phase boundaries along Sigma_e from labelled runs.

:func:`formation_boundaries` reads the rows of a scan (dicts or rows with ``eta``,
``R_over_h``, ``sigma_e``, ``replicate``, ``morphology`` and ``status``) and brackets,
for every replicate (seed) of every radius, the stresses at which the label of what
formed from noise changes; the spread over the replicates says how much of a boundary
is the noise's. The scan's figure (:func:`gsh_pypde.plotting.plot_formation_diagram`)
and table draw on it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

__all__ = ["BOUNDARIES", "formation_boundaries"]

#: The boundaries :func:`formation_boundaries` locates along Sigma_e at fixed R/h, each
#: as (name, what it is).
BOUNDARIES = (
    ("onset", "flat -> any pattern (the lowest Sigma_e with a pattern)"),
    ("hexagons_end", "hexagonal -> not hexagonal (the first point above onset that is not)"),
    ("labyrinths_from", "labyrinth from here on (every higher point is a labyrinth)"),
)


def _bracket(s: Sequence[float], labels: Sequence[str | None], name: str):
    """(below, above): the stresses of the two points that bracket the boundary
    ``name`` along one replicate's sorted ``s``; None ends when it lies outside."""
    n = len(s)
    patterned = [lab not in (None, "flat") for lab in labels]
    if name == "onset":
        i = next((k for k in range(n) if patterned[k]), None)
    elif name == "hexagons_end":
        first = next((k for k in range(n) if patterned[k]), None)
        if first is None:
            return None
        i = next((k for k in range(first, n) if labels[k] != "hexagonal"), n)
    else:
        i = n
        while i > 0 and labels[i - 1] == "labyrinth":
            i -= 1
    if i is None:
        return None
    return (s[i - 1] if i > 0 else None, s[i] if i < n else None)


def formation_boundaries(rows: Sequence[Any]) -> list[dict[str, Any]]:
    """Where what forms changes along Sigma_e, per eta and R/h, with the spread over
    the replicates (the seeds) of each scene.

    For every replicate the boundary is bracketed by its two neighbouring stresses
    (:data:`BOUNDARIES`); a replicate's estimate is the midpoint of its bracket (an
    open end: the boundary lies beyond the scanned range, counted in ``n_beyond``).
    Points that failed or diverged are left out of their replicate. Returns dicts with
    ``eta``, ``R_over_h``, ``boundary``, ``brackets`` (one ``[below, above]`` per
    replicate), ``low`` / ``high`` (the least lower and the greatest upper bracket end:
    the band inside which every replicate's boundary lies), ``median`` (of the
    midpoints), ``spread`` (max - min of the midpoints) and ``n_beyond``.
    """
    groups: dict[tuple[float, Any, int], list[Any]] = {}
    for r in rows:
        if r["status"] in ("failed", "diverged") or r["morphology"] is None:
            continue
        key = (r["eta"], r["R_over_h"], r.get("replicate") or 0)
        groups.setdefault(key, []).append(r)
    scenes: dict[tuple[float, Any], list[list[Any]]] = {}
    order = sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1] or 0, kv[0][2]))
    for (eta, R, _), g in order:
        scenes.setdefault((eta, R), []).append(sorted(g, key=lambda r: r["sigma_e"]))
    out = []
    for (eta, R), reps in scenes.items():
        for name, _ in BOUNDARIES:
            brackets = []
            for g in reps:
                b = _bracket([r["sigma_e"] for r in g], [r["morphology"] for r in g], name)
                if b is not None:
                    brackets.append(b)
            inside = [(lo, hi) for lo, hi in brackets if lo is not None and hi is not None]
            mids = [0.5 * (lo + hi) for lo, hi in inside]
            out.append(
                {
                    "eta": eta,
                    "R_over_h": R,
                    "boundary": name,
                    "brackets": [list(b) for b in brackets],
                    "low": min((lo for lo, _ in inside), default=math.nan),
                    "high": max((hi for _, hi in inside), default=math.nan),
                    "median": float(_median(mids)) if mids else math.nan,
                    "spread": (max(mids) - min(mids)) if mids else math.nan,
                    "n_beyond": len(brackets) - len(inside),
                }
            )
    return out


def _median(x: Sequence[float]) -> float:
    y = sorted(x)
    n = len(y)
    return y[n // 2] if n % 2 else 0.5 * (y[n // 2 - 1] + y[n // 2])
