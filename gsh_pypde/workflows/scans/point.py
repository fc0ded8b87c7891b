"""One point of a scan: :func:`run_point` and its row, :class:`ScanRow`."""

from __future__ import annotations

import dataclasses
import logging
import time
import traceback
import warnings
from typing import Any

import numpy as np

from ...geometries import (
    LMAX_PER_KR,
    POINTS_PER_WAVELENGTH,
    VERTICES_PER_WAVELENGTH,
    Numerics,
    check_footprint,
    get_geometry,
)
from ...morphology import analyze
from ...parameters import GSHParameters
from ...pde import GSHPDE
from ...tools.io import jsonable
from ..monitor import RunMonitor
from ..simulate import SolverOptions, evolve, make_grid, random_state
from .spec import COLUMNS, MORPHOLOGY_COLUMNS, PATCH_WAVELENGTHS

__all__ = ["ScanRow", "check_resources", "run_point"]

_logger = logging.getLogger(__name__)

#: statuses of a point that stopped because the scan was asked to stop: not done
STOPPED = ("interrupted", "terminated", "time limit")

ScanRow = dataclasses.make_dataclass(
    "ScanRow",
    [(name, Any, dataclasses.field(default=None)) for name in COLUMNS],
    namespace={
        "__doc__": "One point of a scan: the columns of :data:`COLUMNS` (``points.csv``).",
        "__module__": __name__,
        "to_dict": lambda self: jsonable(dataclasses.asdict(self)),
        "from_dict": classmethod(
            lambda cls, d: cls(**{k: v for k, v in d.items() if k in COLUMNS})
        ),
        "__getitem__": lambda self, key: getattr(self, key),
        "get": lambda self, key, default=None: getattr(self, key, default),
    },
)


def _params(task: dict[str, Any]) -> GSHParameters:
    """The point's scene (kappa None: the geometry's surface gives the curvature)."""
    return GSHParameters.from_dimensionless(
        eta=task["eta"],
        nu=task["nu"],
        kappa=task["kappa"],
        sigma_e=task["sigma_e"],
        c1=task["c1"],
    )


def decayed(energy: float, amplitude: float | None, u0: float) -> bool:
    """Whether a state run from noise of amplitude ``u0`` is the noise dying away rather
    than a pattern: its energy is still above the flat film's (0: a gradient flow from
    small noise that formed a pattern has passed below it) and its amplitude below the
    noise's. Such remains carry a weak trace of the most slowly decaying wavelength,
    which the classifier would label (hybrid at Sigma_e -0.5, R/h 20, t 600: U 0.05 h
    from 0.8 h of noise)."""
    return energy >= 0.0 and amplitude is not None and amplitude < u0


def base_row(task: dict[str, Any]) -> ScanRow:
    """The columns known before the point runs (also those of a failed point)."""
    row = ScanRow(**{k: task[k] for k in ("key", "index", "eta", "nu", "c1", "R_over_h")})
    row.kappa, row.sigma_e, row.geometry, row.seed = (
        task["kappa"],
        task["sigma_e"],
        task["geometry"],
        task["seed"],
    )
    row.replicate = task.get("replicate", 0)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # recorded when the point runs
            p = _params(task)
        if task["kappa"] is not None or get_geometry(task["geometry"]).curvature == "scene":
            row.phase_eq3 = p.phase  # a curvature varying over the surface has none
            row.phase_normal_form = p.phase_normal_form
        row.in_range = not p.regime  # False: the closed forms do not apply (warnings say why)
        row.wavelength = p.wavelength
    except ValueError:
        pass
    return row


def failed_row(task: dict[str, Any], err: BaseException) -> ScanRow:
    """The row of a point that raised: status 'failed', the error's first line in
    ``error`` and its whole traceback in ``message`` (also logged)."""
    row = base_row(task)
    text = str(err).strip().splitlines()
    error = f"{type(err).__name__}: {text[0] if text else ''}".rstrip(": ")
    trace = "".join(traceback.format_exception(type(err), err, err.__traceback__)).strip()
    _logger.error("scan point %s failed:\n%s", task.get("key"), trace)
    if type(err).__name__ in ("BrokenProcessPool", "KilledWorker"):
        error += (
            " (a worker process died: out of memory, a crash, or, with local processes, "
            "a script that starts the scan without an `if __name__ == '__main__':` guard)"
        )
    row.status, row.error, row.message = "failed", error, trace
    return row


def _options(task: dict[str, Any], params: GSHParameters) -> dict[str, Any]:
    """The geometry's options of a point (the patch: :data:`PATCH_WAVELENGTHS` wide)."""
    opts = dict(task["geometry_options"])
    if task["geometry"] == "planar" and opts.get("size") is None:
        opts["size"] = PATCH_WAVELENGTHS * params.wavelength
    return opts


def check_resources(task: dict[str, Any]) -> int | None:
    """ValueError (naming the option and the need) for a point whose grid cannot fit in
    this machine's memory or is far finer than useful, before anything runs or is
    written (:func:`gsh_pypde.geometries.check_footprint`); else the number of values
    of its grid (None where the geometry cannot tell before building it)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # reported when the point runs
        params = _params(task)
    geo = get_geometry(task["geometry"])
    numerics = Numerics(
        ppw=POINTS_PER_WAVELENGTH, lmax_per_kR=LMAX_PER_KR, vpw=VERTICES_PER_WAVELENGTH
    )
    fp = check_footprint(geo, params, geo.options(_options(task, params)), numerics)
    return None if fp is None else int(fp.points)


def run_point(task: dict[str, Any]) -> tuple[ScanRow, Any]:
    """Simulate one point of a scan: ``(row, final_field)``.

    ``task`` is one of :meth:`ScanSpec.points`. A blow-up is not an exception: the row
    then has status ``'diverged'`` and the field is the last good state. A stop asked by
    the process's active :class:`~gsh_pypde.workflows.monitor.RunMonitor` (a signal in
    a serial scan) gives the row status ``'interrupted'`` (not done). Other errors
    raise (the scan records them as status ``'failed'``). Warnings of the scene are
    recorded in the row's ``warnings``.
    """
    wall0 = time.perf_counter()
    row = base_row(task)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        params = _params(task)
        grid, _, resolution = make_grid(params, task["geometry"], **_options(task, params))
        eq = GSHPDE(params)
        state = random_state(grid, task["noise"], task["seed"])
        u0 = float(np.ptp(state.data))  # the noise's amplitude (sample extremes)
        evo = evolve(
            eq,
            state,
            (0.0, task["t_end"]),
            SolverOptions(tolerance=task["tolerance"]),
            steady_rtol=task["steady_rtol"],
            monitor=RunMonitor.active(),
            exact_times=False,  # the steady-state checks need not shorten steps
        )
        morph = analyze(evo.state, wavelength=params.wavelength).to_dict()
        energy = eq.energy(evo.state, method="spectral", dealias=evo.solver.get("dealias"))
    for k in MORPHOLOGY_COLUMNS:
        setattr(row, k, morph.get(k))
    shape = "x".join(str(n) for n in grid.shape)
    notes = [str(w.message) for w in caught] + list(params.regime)
    row.morphology, row.energy = morph["label"], float(energy)
    if decayed(float(energy), morph.get("amplitude"), u0) and row.morphology != "flat":
        notes.append(
            f"flat: the noise decayed (U {morph['amplitude']:.3g} h from {u0:.3g} h, energy "
            f"{float(energy):.3g} above the flat film's 0); the classifier saw "
            f"{row.morphology!r} in its remains"
        )
        row.morphology = "flat"
    row.regions = morph.get("description") or ""
    row.energy_density = float(energy) / float(grid.volume)
    row.status, row.error, row.message = evo.status, "", evo.message
    row.t_end, row.steps = float(evo.t), evo.solver.get("steps")
    row.grid = f"lmax {resolution['lmax']} ({shape})" if "lmax" in resolution else shape
    row.warnings = "; ".join(dict.fromkeys(notes))
    row.wall_time_s = time.perf_counter() - wall0
    return row, evo.state
