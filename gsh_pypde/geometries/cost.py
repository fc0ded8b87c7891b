"""Resources checked before they are taken: memory and resolution of a grid, from the
geometry's :meth:`~.base.Geometry.footprint`, before any large array is allocated.

Memory per value of the state, measured as the peak resident memory of short runs
minus the interpreter with the package imported (about 275 MB; this machine, one
thread, the default dealiasing "2"):

* planar patch: 256 x 250 -> 1024 x 1000 points added 314 MB: 350 bytes per point (the
  state, the 2x product grid, the stages of ETDRK4 and the FFT plans);
* sphere: lmax 127 -> 383 added 272 MB over 263,000 points (1,040 bytes per point), and
  lmax 690 needed 1.6 GB in all (1,700 bytes per point, the Legendre tables growing
  faster than the grid): 1,700 bytes per point is used.

Other geometries use the patch's figure per value plus what their bases store (the
surface of revolution's per-mode eigenvectors, the mesh's sparse factorisation, taken
as 20 times the patch's). These are estimates to within a factor of about two: a scene
is refused only when the estimate exceeds the machine's memory, and a warning is
logged when it exceeds what is free now.
"""

from __future__ import annotations

import logging
import os

from ..parameters import GSHParameters
from .base import Footprint, Geometry, GeometryOptions, Numerics

__all__ = ["BYTES_PER_POINT", "check_footprint", "machine_memory"]

_logger = logging.getLogger(__name__)

#: measured bytes per value of the state (module docstring)
BYTES_PER_POINT = {"patch": 350.0, "sphere": 1700.0, "mesh": 7000.0}

#: the interpreter with the package and its libraries loaded (measured: 275 MB)
BASE_BYTES = 275e6


def machine_memory() -> tuple[float, float | None]:
    """(total, available) memory of this machine in bytes (available None if unknown)."""
    total = float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    available = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    available = float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return total, available


def _gb(x: float) -> str:
    return f"{x / 1e9:.3g} GB"


def check_footprint(
    geometry: Geometry,
    params: GSHParameters,
    options: GeometryOptions,
    numerics: Numerics,
    *,
    force: bool = False,
) -> Footprint | None:
    """ValueError (naming the flag and the need) for a grid that cannot fit in this
    machine's memory, or that is more than 4 times finer than the standard preset
    (unless ``force``); a warning when it needs more than is free now."""
    fp = geometry.footprint(params, options, numerics)
    if fp is None:
        return None
    if fp.resolution > fp.finest and not force:
        raise ValueError(
            f"{fp.flag} gives {fp.resolution:.3g} {fp.measure}, far finer than useful "
            f"(allowed: <= {fp.finest:g}, 4 times the standard resolution; more costs "
            "time and memory without changing the result): give a coarser "
            f"{fp.flag}, or force it (run --force, RunConfig(force=True))"
        )
    need = BASE_BYTES + fp.bytes
    total, available = machine_memory()
    if need > total:
        raise ValueError(
            f"{fp.flag}: the grid of {fp.points:.3g} values needs about {_gb(need)} of "
            f"memory, more than this machine has ({_gb(total)}): give a coarser "
            f"{fp.flag} or a smaller surface"
        )
    if available is not None and need > available:
        _logger.warning(
            "the grid of %.3g values needs about %s of memory, more than is free now (%s)",
            fp.points,
            _gb(need),
            _gb(available),
        )
    return fp
