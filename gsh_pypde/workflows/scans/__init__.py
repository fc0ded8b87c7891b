r"""Phase-diagram scans: simulate a grid of scenes and classify what forms (Fig. 3).

A :class:`ScanSpec` is the product of radii :math:`R/h`, excess stresses
:math:`\Sigma_e` and moduli ratios :math:`\eta` (with one :math:`\nu` and :math:`c_1`).
:func:`scan` runs every point from its own seeded random state to ``t_end`` (stopping
early once the energy is steady), classifies the final pattern with
:func:`gsh_pypde.morphology.analyze` and compares it with the leading-order prediction
of Eq. 3 (:math:`\kappa^2/c_1^2` and :math:`4\kappa^2/c_1^2`) and with the normal-form
criteria (SI Eq. 75). The points run on any :mod:`~gsh_pypde.workflows.executors`
executor (serial, local processes, Dask); a point's seed is ``seed + index`` with the
index of the point in the spec, so the results do not depend on the executor or on
the order in which the points finish (up to last-bit round-off: measured equal or 1 ulp
apart between a worker process and the calling process).

Files in ``out_dir``
--------------------
``spec.json``
    the spec; running another spec into the same directory raises ValueError.
``points.jsonl``
    the journal: one JSON row per finished point, appended (flushed and fsynced) as
    soon as the point finishes. A scan that was killed and is run again with the same
    spec and directory keeps every point of the journal whose field file exists and
    runs only the others; points recorded as ``'failed'`` are retried. The last row of
    a key wins; a line cut short by the kill is dropped.
``points.csv``
    the same rows, one per point, sorted by eta, R/h and Sigma_e (rewritten after
    every point; columns :data:`COLUMNS`).
``fields/<key>.h5``
    the final field of each point (:func:`gsh_pypde.tools.io.read_field` or
    ``pde.ScalarField.from_file`` read it back), written by the process that runs the
    scan, so Dask workers need no shared file system.
``summary.json``
    the status ('finished', 'interrupted', 'terminated', 'time limit', 'no workers': a
    Dask cluster without workers), the number of points, of those done and of those
    failed, and whether to run again (``resume``).
``phase_diagram.png``
    Fig. 3 style: the Eq. 3 boundaries and the simulated labels, one panel per eta;
    redrawn as points finish (at most every :data:`PLOT_INTERVAL_S` seconds, a drawing
    costs about 0.3 s) and at the end, also after an interruption.
    The morphology labels are 'flat', 'hexagonal', 'labyrinth' and 'hybrid' (a
    bistable point shows up as hexagonal and labyrinthine domains side by side);
    points that diverged or failed are drawn as 'failed'.

Planar patches versus the sphere
--------------------------------
``geometry='planar'`` (the default, for speed) runs a periodic patch of about
:data:`PATCH_WAVELENGTHS` wavelengths with the curvature-derived coefficients of the
sphere (:math:`b`, :math:`\Gamma_1`, :math:`\Gamma_2` and the :math:`\kappa^2` parts of
:math:`\gamma_0` and :math:`a`). The patch has a flat metric, so it keeps the
symmetry-breaking terms that select hexagons but drops

* the metric corrections of the Laplacian: its spectrum is :math:`k^2` on the patch and
  :math:`l(l+1)/R^2` on the sphere, so the band of unstable modes is discrete and
  shifted by :math:`O(\kappa^2)` (the most unstable degree :math:`l \approx k_c R`), and
  the patch itself quantises :math:`k` on its own lattice;
* topology: a hexagonal lattice on a closed sphere must carry a topological charge of
  12 (at least twelve five-fold dimples), the periodic patch none; on the patch a
  perfect lattice is possible and the domain walls of a hybrid are set by the period.

Measured with :func:`compare_geometries` and :func:`run_point` (eta 0.328, nu 0.5,
c1 0.0188, t_end 3000; planar patch of 8 wavelengths at 8 points per wavelength, 64 x
72; sphere with lmax = 2 k_c R; planar seeds 0-4, sphere seeds 0-2; U = max u - min u,
ranges over the seeds; energy density = energy per area; wall times of seed 0 on a loaded 2-core
machine):

    ====  ====  =====  =======================  ==================  =============
    R/h   S_e   Eq. 3  planar: labels, U [h]    sphere: labels, U   wall pl / sph
    ====  ====  =====  =======================  ==================  =============
    20    1     hex    hex 5/5, 9.00-9.07       hex 3/3, 7.22-7.24  9 s / 3 s
    40    1     hex    hex 5/5, 3.45-3.52       hex 3/3, 3.42-3.44  2 s / 4 s
    40    4     bist   hyb 2/5 lab 3/5,         hyb 3/3, 5.41-5.48  2 s / 5 s
                       5.41-5.61
    80    1     bist   hex 5/5, 2.69-2.80       hex 3/3, 2.76-2.79  0.7 s / 13 s
    80    4     lab    lab 5/5, 4.70-5.00       lab 3/3, 5.07-5.18  2 s / 26 s
    160   2     lab    lab 5/5, 3.39-3.66       lab 1/1, 3.71       2 s / 135 s
    ====  ====  =====  =======================  ==================  =============

* R/h >= 40: the labels agree wherever Eq. 3 is not bistable; the amplitudes agree to
  1-4 % (inside the patch's seed-to-seed spread at (40, 4) and (80, 1), 1 % below it at
  (40, 1), 1 % and 4 % above it at (160, 2) and (80, 4)), the energy densities to 1-5 %
  (e.g. -0.00199 to -0.00210 on the patch against -0.00199 to -0.00200 on the sphere
  at (40, 1)).
* R/h = 20 (k_c R = 15, validity parameter 0.2): the patch overestimates the hexagon
  amplitude by 25 % (9.0 against 7.2 h) and the energy density by 70 % (-0.052 to
  -0.055 against -0.031 to -0.032): the dropped metric terms are no longer small.
* In the bistable band the outcome depends on the noise on the patch (hybrid or
  labyrinth at (40, 4)) while the sphere gave hybrids for all three seeds (perhaps its
  obligatory five-fold defects pin hexagonal domains; not tested). A bistable label
  from a patch is one sample, not a verdict.
* Cost: the patch has a fixed number of wavelengths, the sphere an area 4 pi R^2 and
  lmax ~ R, so a sphere point costs about R^3: cheaper than the patch at R/h = 20
  (lmax 31), 2-3 times at 40, 10-20 times at 80, 60 times at 160.

Stopping: SIGINT or SIGTERM (or ``max_wall``) stops the scan: no new point starts, the
points that were running are not recorded (local worker processes are stopped; a point
run in-process stops at its next step), and :func:`scan` returns with status
``"interrupted"``, ``"terminated"`` or ``"time limit"``. Running it again resumes.

The package is split along its seams: :mod:`~.spec` (what is computed),
:mod:`~.point` (one point), :mod:`~.persistence` (the files), :mod:`~.report` (tables
and comparisons).

.. autosummary::
   :nosignatures:

   ScanSpec
   ScanRow
   ScanResult
   default_spec
   scan
   run_point
   format_table
   formation_boundaries
   compare_geometries
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...morphology.boundaries import BOUNDARIES, formation_boundaries
from ...tools.io import (
    DirectoryLock,
    Journal,
    is_write_error,
    prepare_output_dir,
    recover_output_dir,
    write_field,
    write_json_atomic,
    writes_to,
)
from ..executors import Executor, NoWorkersError, make_executor
from ..monitor import EXIT_CODES, RunMonitor
from .persistence import CSV, FIELDS, JOURNAL, PNG, Outputs, check_spec, read_journal, sorted_rows
from .point import STOPPED, ScanRow, check_resources, failed_row, run_point
from .report import compare_geometries, format_table
from .spec import COLUMNS, PATCH_WAVELENGTHS, SCAN_GEOMETRIES, ScanSpec, default_spec

#: the scan's status, points done and failed (as a run's summary.json says its status)
SUMMARY = "summary.json"

__all__ = [
    "BOUNDARIES",
    "COLUMNS",
    "CSV",
    "FIELDS",
    "JOURNAL",
    "PATCH_WAVELENGTHS",
    "PNG",
    "SCAN_GEOMETRIES",
    "ScanResult",
    "ScanRow",
    "ScanSpec",
    "compare_geometries",
    "default_spec",
    "format_table",
    "formation_boundaries",
    "run_point",
    "scan",
]

_logger = logging.getLogger(__name__)


@dataclass
class ScanResult:
    """What :func:`scan` returns: the rows done (sorted) and how the scan ended."""

    rows: list[ScanRow]
    status: str
    out: Path
    total: int

    @property
    def n_failed(self) -> int:
        return sum(r.status == "failed" for r in self.rows)

    @property
    def exit_code(self) -> int:
        """130/143/3 when stopped, 1 if a point failed, else 0."""
        if self.status != "finished":
            return EXIT_CODES[self.status]
        return 1 if self.n_failed else 0

    def __iter__(self):
        return iter(self.rows)

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: int) -> ScanRow:
        return self.rows[i]


class _Progress:
    """Points done, running and failed, and the ETA: a tqdm bar on a terminal (refreshed
    while points run), else one log line per finished point.

    The ETA weighs the points left by their cost: a point's wall time is modelled as
    ``size ** p`` with ``size`` the values of its grid and ``p`` fitted to the points
    recorded in this run (1 to 2; 1 until two sizes are recorded), and the wall time
    spent so far per unit of that cost is carried forward. A scan over R/h on the
    sphere (cost about ``size ** 1.5``) thus does not report the big points' time from
    the small ones'."""

    def __init__(self, total: int, initial: int, enabled: bool, sizes: dict[str, Any]):
        self.total, self.done, self.failed, self.running = total, initial, 0, 0
        self.initial, self.start, self.shown = initial, time.monotonic(), -math.inf
        self.todo = {k: (v if v else 1) for k, v in sizes.items()}  # key -> grid size
        self.recorded: list[tuple[float, float]] = []  # (size, wall time) of this run
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, initial=initial, desc="scan", unit="point")
        self.enabled = enabled

    def exponent(self) -> float:
        """The fitted ``p`` of wall ~ size ** p (1 with fewer than two sizes)."""
        pts = [(math.log(n), math.log(w)) for n, w in self.recorded if n > 0 and w > 0]
        xs = [x for x, _ in pts]
        if len(set(xs)) < 2:
            return 1.0
        mx, my = sum(xs) / len(xs), sum(y for _, y in pts) / len(pts)
        sxx = sum((x - mx) ** 2 for x in xs)
        slope = sum((x - mx) * (y - my) for x, y in pts) / sxx
        return min(max(slope, 1.0), 2.0)

    def eta(self) -> float | None:
        """Seconds until the last point is recorded; None before the first of this run."""
        if not self.recorded:
            return None
        p = self.exponent()
        done_cost = sum(n**p for n, _ in self.recorded)
        left_cost = sum(n**p for n in self.todo.values())
        return left_cost * (time.monotonic() - self.start) / done_cost

    def tick(self, running: int) -> None:
        """Show a new number of running points (at most once a second)."""
        if self.bar is not None and running != self.running:
            if time.monotonic() - self.shown >= 1.0:
                self.running, self.shown = running, time.monotonic()
                self.bar.set_postfix(running=running, failed=self.failed)

    def update(self, row: ScanRow, running: int) -> None:
        size = self.todo.pop(row.key, None)
        if size is not None:
            self.recorded.append((size, float(row.wall_time_s or 0.0)))
        self.done += 1
        self.failed += row.status == "failed"
        self.running = running
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(running=running, failed=self.failed)
        elif self.enabled:
            self._log(row)

    def _log(self, row: ScanRow) -> None:
        what = (
            row.error
            if row.status == "failed"
            else f"{row.morphology} ({row.status}, t = {row.t_end:.6g})"
        )
        eta = self.eta()
        _logger.info(
            "[%d/%d, running %d, failed %d, ETA %s] eta = %g, R/h = %s, Sigma_e = %g, "
            "seed %d: %s, Eq. 3: %s, %.3g s",
            self.done,
            self.total,
            self.running,
            self.failed,
            "-" if eta is None else _duration(eta),
            row.eta,
            "surface" if row.R_over_h is None else f"{row.R_over_h:g}",
            row.sigma_e,
            row.seed,
            what,
            row.phase_eq3 if row.in_range is not False else f"{row.phase_eq3} (outside its range)",
            row.wall_time_s or 0,
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _duration(seconds: float) -> str:
    """``'42 s'``, ``'3 min 20 s'``, ``'2 h 05 min'``."""
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def _record(task: dict[str, Any], result: Any, out: Path) -> ScanRow:
    """The journal row of a finished point; writes its field file first."""
    if isinstance(result, BaseException):
        return failed_row(task, result)
    try:
        row, state = result
        name = f"{FIELDS}/{task['key']}.h5"
        write_field(state, out / name, row.t_end)
    except Exception as err:  # noqa: BLE001 - a bad result fails this point only
        if is_write_error(err):  # ... but a full disk stops the scan
            raise
        return failed_row(task, err)
    row.field = name
    return row


def _stop_workers() -> None:
    """Stop the local worker processes of an interrupted scan (their points are lost)."""
    for child in multiprocessing.active_children():
        child.terminate()


def scan(
    spec: ScanSpec,
    out_dir: str | os.PathLike,
    *,
    executor: Executor | None = None,
    progress: bool = True,
    max_wall: float | None = None,
    create_parents: bool = True,
) -> ScanResult:
    """Run (or resume) a scan into ``out_dir``; see the module docstring.

    Args:
        spec: what to compute.
        out_dir: output directory (created); see the module docstring for its files.
        executor: where the points run; None: a
            :class:`~gsh_pypde.workflows.executors.LocalExecutor` with one process per
            CPU (created and closed here; an executor passed in is not closed).
        progress: a tqdm bar on a terminal, otherwise one log line per finished point.
        max_wall: stop starting and collecting points after this many seconds (the
            running points are stopped too).

    Raises:
        ValueError: ``out_dir`` holds a scan of another spec, cannot be used, or another
            command is writing it.
        CannotWriteError: the files cannot be written (a full disk); the points done so
            far are kept.
    """
    if not isinstance(spec, ScanSpec):
        raise ValueError(f"spec must be a ScanSpec, got {type(spec).__name__}")
    if executor is not None and not isinstance(executor, Executor):
        raise ValueError(
            "executor must be an Executor (LocalExecutor(workers), DaskExecutor(address) or "
            f"make_executor(...)), got {type(executor).__name__} {executor!r}"
        )
    # every grid checked before the directory is claimed; its size feeds the ETA
    sizes = {task["key"]: check_resources(task) for task in spec.points()}
    out = prepare_output_dir(out_dir, create_parents=create_parents)
    with DirectoryLock(out), writes_to(out, "the scan"):
        return _scan(spec, out, executor, progress, max_wall, sizes)


def _scan(spec, out, executor, progress, max_wall, sizes) -> ScanResult:
    """:func:`scan` holding its directory."""
    check_spec(spec, out)
    recover_output_dir(out)  # after the claim: only in a directory of this scan
    (out / FIELDS).mkdir(exist_ok=True)
    old = read_journal(out / JOURNAL)
    tasks = spec.points()
    rows: dict[str, ScanRow] = {}
    for t in tasks:
        r = old.get(t["key"])
        if r is not None and r.status != "failed" and (out / str(r.field)).is_file():
            rows[t["key"]] = r
    todo = [t for t in tasks if t["key"] not in rows]
    own = executor is None
    executor = make_executor() if own else executor
    _logger.info(
        "scan: %d points, %d already done in %r, running %d on %s",
        len(tasks),
        len(rows),
        str(out),
        len(todo),
        executor.description,
    )
    monitor = RunMonitor(0.0, 1.0, max_wall=max_wall, cost_warning=False)
    status = "interrupted"  # until _collect returns (a second Ctrl-C raises through)
    bar = _Progress(len(tasks), len(rows), progress, {t["key"]: sizes.get(t["key"]) for t in todo})
    outputs = Outputs(rows, spec, out)
    writable = True
    with monitor:  # the files too: a signal while they are written waits for them
        try:
            status = _collect(executor, todo, out, rows, outputs, bar, monitor)
        except NoWorkersError as err:
            status, monitor.reason = "no workers", str(err)
        except BaseException as err:
            writable = not is_write_error(err)
            if not writable:
                _stop_workers()
            raise
        finally:
            bar.close()
            if own:
                executor.close()
            if writable:  # also after an interruption: the files show what is done
                _finish(out, outputs, rows, status, monitor.reason or "", len(tasks))
    if status != "finished":
        _logger.error(
            "scan stopped (%s): %d of %d points done; run the same command again to resume",
            monitor.reason,
            len(rows),
            len(tasks),
        )
    return ScanResult(sorted_rows(rows.values()), status, out, len(tasks))


def _finish(out: Path, outputs: Outputs, rows, status: str, reason: str, total: int) -> None:
    """The scan's CSV, figure and summary.json after its last point."""
    if outputs.stale:
        outputs.update(final=True)
    failed = sum(r.status == "failed" for r in rows.values())
    write_json_atomic(
        out / SUMMARY,
        {
            "status": status,
            "message": reason,
            "points": total,
            "done": len(rows),
            "failed": failed,
            "resume": status != "finished" or failed > 0,
        },
    )


def _collect(executor, todo, out, rows, outputs, bar, monitor) -> str:
    """Run the points and record them until done or the monitor asks to stop."""
    if not todo:
        return "finished"
    journal = Journal(out / JOURNAL)
    # module attribute looked up here, so tests can patch run_point
    point_func = globals()["run_point"]

    def should_stop() -> bool:  # polled by the executor while points run
        bar.tick(executor.running)
        return monitor.check(0.0) is not None

    results = executor.map_unordered(point_func, todo, should_stop=should_stop)
    stopped = False
    try:
        for task, result in results:
            cut = not isinstance(result, BaseException) and result[0].status in STOPPED
            if not cut and task["key"] not in rows:  # ended: kept, also after a stop
                row = _record(task, result, out)
                journal.append(row.to_dict())
                rows[task["key"]] = row
                outputs.update()
                bar.update(row, executor.running)
            if monitor.check(0.0) or cut:
                stopped = True
                break
    finally:
        results.close()
    if not stopped and monitor.status is None:  # the executor ends early on a stop too
        return "finished"
    _stop_workers()
    return monitor.status or "interrupted"
