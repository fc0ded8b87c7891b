"""Watching a run from outside: signals, a wall-time limit, progress and a cost estimate.

:class:`RunMonitor` is polled after every step of the spectral solver (its
``stop_check``). It never changes how the solver steps (no extra tracker interrupts),
so a monitored run takes the same steps as an unmonitored one.

* **Signals**: inside ``with monitor:`` SIGINT and SIGTERM do not raise; they ask the run
  to stop at the next step, which then ends with status ``"interrupted"`` and its
  current state (the run path writes it as a checkpoint). A second SIGINT stops at once
  (KeyboardInterrupt), for a run that does not reach its next step.
* **Wall-time limit** (``max_wall`` seconds): the run stops with status
  ``"time limit"``, resumable like an interrupted one.
* **Progress**: a tqdm bar of simulated time with an ETA in readable units (on a
  terminal); without the bar, a log line (INFO) every :data:`LOG_SECONDS` of wall time
  with the time reached and the ETA (a long run written to a log file).
* **Cost estimate**: once the run has taken half of :data:`PROBE_SECONDS` of wall time,
  the steps left to ``t_end`` at the latest step size times the lower quartile of the
  wall times of the latest :data:`PACE_STEPS` steps give the time to ``t_end`` (the
  ETA); when it stays above :data:`ABSURD_SECONDS` after :data:`WARN_SECONDS`, a
  warning says so and what to change. No estimate while the step size still grows
  fast (the first steps from a random start). Measured on a sphere mesh of 23,042
  vertices to t = 3000 (6 minutes): 0.43 to 1.3 times the real cost from the first
  estimate on (``benchmarks/mesh_speed.py``); a run whose steps keep growing is
  overestimated, one whose steps shrink later (a pattern forming) underestimated. An
  estimate that fell by a fifth or more since the previous one is no ground for the
  warning (steps still growing: R/h 1000 read "1.7 days" after 6 minutes and took 47).
"""

from __future__ import annotations

import itertools
import logging
import math
import signal
import statistics
import threading
import time
from collections import deque
from typing import Any

from ..tools.validation import check_positive

__all__ = [
    "ABSURD_SECONDS",
    "EXIT_CODES",
    "PACE_STEPS",
    "PROBE_SECONDS",
    "WARN_SECONDS",
    "RunMonitor",
    "SetupInterrupted",
    "format_duration",
]

_logger = logging.getLogger(__name__)

#: wall time after which the pace of a run is used to estimate its cost
PROBE_SECONDS = 5.0
#: steps whose lower quartile of wall time is the cost of a step in the estimate
PACE_STEPS = 25
#: steps over which a fast-growing step size defers the cost estimate
GROWTH_STEPS = 5
#: an estimated cost above this is reported up front (one hour)
ABSURD_SECONDS = 3600.0
#: ... but not before this much wall time: adaptive steps (and on meshes the
#: factorisations of each new step size) make the first seconds the slowest; a torus
#: mesh run that took 70 s had reached t = 4.7 of 20000 after 11 s
WARN_SECONDS = 30.0

#: wall time between the progress lines of a run without a progress bar
LOG_SECONDS = 60.0

#: exit status of the commands by run status (2 is bad input, see the CLI); "cannot
#: write": a full disk or a permission error stopped the command (the directory keeps
#: its last complete state); "no workers": a Dask cluster lost all its workers
EXIT_CODES = {
    "finished": 0,
    "steady": 0,
    "diverged": 1,
    "time limit": 3,
    "cannot write": 4,
    "no workers": 5,
    "interrupted": 130,
    "terminated": 143,
}


def format_duration(seconds: float) -> str:
    """A duration in readable units: '45 s', '3 min 20 s', '2 h 12 min', '3.1 days'."""
    if not math.isfinite(seconds):
        return "unknown"
    s = max(0.0, seconds)
    if s < 10:  # a limit of 0.5 s read "0 s"
        return f"{s:.2g} s"
    if s < 60:
        return f"{s:.0f} s"
    if s < 3600:
        return f"{int(s // 60)} min {int(s % 60)} s"
    if s < 86400:
        return f"{int(s // 3600)} h {int(s % 3600 // 60)} min"
    return f"{s / 86400:.1f} days"


class SetupInterrupted(Exception):
    """A signal (or the wall-time limit, SIGALRM) arrived while a solver was being set
    up, before its first step."""

    def __init__(self, signum: int):
        what = "the wall-time limit" if signum == signal.SIGALRM else signal.Signals(signum).name
        super().__init__(
            f"{what} {'was reached' if signum == signal.SIGALRM else 'received'} during the set-up"
        )
        self.signum = signum


class RunMonitor:
    """Signals, wall-time limit, progress bar and cost warning of one run (module doc).

    Args:
        t_start, t_end: the simulated time span of the run.
        max_wall: wall-time limit in seconds (None: no limit).
        progress: show a tqdm progress bar.
        what_to_change: the advice of the cost warning (which settings shorten the run).
    """

    #: monitors entered in this process, innermost last (see :meth:`active`)
    _stack: list[RunMonitor] = []

    def __init__(
        self,
        t_start: float,
        t_end: float,
        *,
        max_wall: float | None = None,
        progress: bool = False,
        cost_warning: bool = True,
        what_to_change: str = "a smaller t_end, the draft accuracy preset, or a time limit",
    ):
        self.t_start, self.t_end = float(t_start), float(t_end)
        self.max_wall = None if max_wall is None else check_positive("max_wall", max_wall)
        self.progress = bool(progress)
        self.cost_warning = bool(cost_warning)
        self.what_to_change = what_to_change
        self.signal: int | None = None
        self.reason: str | None = None
        self.status: str | None = None
        self.estimate_s: float | None = None
        self._wall0 = time.monotonic()
        self._probe: tuple[float, float] | None = None  # (wall, t) of the last estimate
        self._last_step: tuple[float, float] | None = None  # (wall, t) of the last check
        self._steps: deque[tuple[float, float]] = deque(maxlen=PACE_STEPS)  # (wall, dt)
        self._warned = False
        self._absurd = 0  # consecutive estimates above ABSURD_SECONDS
        self._bar: Any = None
        self._last_draw = -math.inf
        self._last_log = 0.0
        self._previous: dict[int, Any] = {}
        self._in_setup = False

    @classmethod
    def active(cls) -> RunMonitor | None:
        """The innermost monitor entered in this process (None outside any): code that
        runs inside a monitored workflow, such as a scan point run in-process, polls it."""
        return cls._stack[-1] if cls._stack else None

    # -- signals ----------------------------------------------------------------------
    def __enter__(self) -> RunMonitor:
        self._wall0 = time.monotonic()
        RunMonitor._stack.append(self)
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handle)
        if self.progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(
                total=self.t_end,
                initial=self.t_start,
                leave=False,
                # the read-out is the description, placed after the bar (a postfix gets ", ")
                bar_format="{percentage:3.0f}%|{bar}| {desc}",
            )
        return self

    def __exit__(self, *exc: Any) -> None:
        if self in RunMonitor._stack:
            RunMonitor._stack.remove(self)
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signal == signal.SIGINT and signum == signal.SIGINT:
            raise KeyboardInterrupt  # the second Ctrl-C stops at once
        self.signal = signum
        if self._in_setup:  # no step to wait for: stop the set-up itself
            self._in_setup = False
            raise SetupInterrupted(signum)

    def begin_setup(self) -> None:
        """The solver's set-up starts (transforms, plans, compiled kernels: seconds to
        minutes on large grids): a signal until the first step stops it at once, with
        :class:`SetupInterrupted` (a run catches it and stops at its initial state), and
        so does ``max_wall`` (a timer: no step polls it during the set-up)."""
        self._in_setup = self.signal is None
        if self._in_setup and self.max_wall is not None and self._previous:
            left = max(self.max_wall - self.elapsed, 1e-3)
            self._previous.setdefault(signal.SIGALRM, signal.signal(signal.SIGALRM, self._alarm))
            signal.setitimer(signal.ITIMER_REAL, left)

    def end_setup(self) -> None:
        """The set-up is over (the first step asks :meth:`check`, or it was stopped)."""
        self._in_setup = False
        if signal.SIGALRM in self._previous:
            signal.setitimer(signal.ITIMER_REAL, 0.0)

    def _alarm(self, signum: int, frame: Any) -> None:
        if self._in_setup:
            self._in_setup = False
            self.status = "time limit"
            self.reason = f"the wall-time limit of {format_duration(self.max_wall)} was reached"
            raise SetupInterrupted(signum)

    def request_stop(self, signum: int = signal.SIGINT) -> None:
        """Ask the run to stop at its next step, as a signal would."""
        self.signal = signum

    # -- polling ------------------------------------------------------------------------
    @property
    def elapsed(self) -> float:
        """Wall time since the monitor started, in seconds."""
        return time.monotonic() - self._wall0

    def check(self, t: float) -> str | None:
        """Why the run must stop now (and set :attr:`status`), or None; updates progress."""
        if self._in_setup:
            self.end_setup()
        if self.signal is not None:
            name = signal.Signals(self.signal).name
            self.status = "interrupted" if self.signal == signal.SIGINT else "terminated"
            self.reason = f"{name} received"
            return self.reason
        elapsed = self.elapsed
        if self.max_wall is not None and elapsed >= self.max_wall:
            self.status = "time limit"
            self.reason = f"the wall-time limit of {format_duration(self.max_wall)} was reached"
            return self.reason
        self._estimate(t, elapsed)
        self._draw(t, elapsed)
        if self._bar is None and elapsed - self._last_log >= LOG_SECONDS:
            self._last_log = elapsed
            eta = self._eta_text(elapsed)
            _logger.info("t = %.5g of %g after %s, ETA %s", t, self.t_end,
                         format_duration(elapsed), eta)  # fmt: skip
        return None

    def _estimate(self, t: float, elapsed: float) -> None:
        """The steps still needed at the latest step size, times the typical cost of a
        step (module docstring).

        Each call is one step (the solver polls after every step): its wall time and its
        size are kept for the latest :data:`PACE_STEPS` steps. The typical cost is their
        lower quartile, not their mean: on meshes each new step size costs a sparse
        factorisation, many times a step (a step size used again reuses its own), and
        the first steps are the slowest; the mean pace of a window holding them said
        "2 h 22 min" to "1.3 days" for runs of 4 to 8 minutes. While a pattern forms
        the step size falls a size every other step, each a factorisation: their median
        then read 5 times the cost of a 6-minute mesh run, their lower quartile 0.6 to
        1.3 times (``benchmarks/mesh_speed.py``). The size is the latest
        step's, so the estimate follows the step size as it grows; while the step size
        grows fast (more than twofold over :data:`GROWTH_STEPS` steps, as in the first
        steps from a random start, each a new factorisation on a mesh) there is no
        estimate: the steps to come are larger by an unknown factor (a mesh run of 6
        minutes read 140 times its cost there). Estimates start after half the probe
        time (set-up left out) and are renewed every half probe time. A run is reported
        as too costly only when two consecutive estimates say so and not before
        :data:`WARN_SECONDS`.
        """
        last = self._last_step
        self._last_step = (elapsed, t)
        if last is None or t <= last[1]:
            return
        self._steps.append((elapsed - last[0], t - last[1]))
        window = 0.5 * PROBE_SECONDS
        if elapsed < window or (self._probe is not None and elapsed - self._probe[0] < window):
            return
        if self._growing():  # the steps to come are larger: no estimate yet
            return
        previous = self.estimate_s
        cost = statistics.quantiles((c for c, _ in self._steps), n=4)[0]  # lower quartile
        # the largest of the latest sizes: a step shortened to land on a tracker time
        # says nothing about the steps to come
        size = max(dt for _, dt in itertools.islice(reversed(self._steps), 3))
        self.estimate_s = cost * (self.t_end - t) / size
        self._probe = (elapsed, t)
        # an estimate that fell by a fifth or more since the previous window is the pace
        # of steps still growing, not a cost (R/h 1000 at a load of 12: "1.7 days" at
        # t = 1.9 after 6 min; the run took 45 min); at a steady pace an estimate above
        # an hour falls by one window, seconds to minutes
        falling = previous is not None and self.estimate_s < 0.8 * previous
        absurd = self.estimate_s > ABSURD_SECONDS and not falling
        self._absurd = self._absurd + 1 if absurd else 0
        late = elapsed >= WARN_SECONDS
        if self.cost_warning and not self._warned and self._absurd >= 2 and late:
            self._warned = True
            _logger.warning(
                "at its current pace this run needs about %s more to reach t = %g (now at "
                "t = %.4g after %s): to bound it, use %s",
                format_duration(self.estimate_s),
                self.t_end,
                t,
                format_duration(elapsed),
                self.what_to_change,
            )

    def _eta_text(self, elapsed: float) -> str:
        """The latest estimate less the wall time since it was made, readable."""
        if self.estimate_s is None or self._probe is None:
            return "..."
        return format_duration(max(self.estimate_s - (elapsed - self._probe[0]), 0.0))

    def _growing(self) -> bool:
        """Whether the step size more than doubled over the latest :data:`GROWTH_STEPS`
        steps (as from a random start; slow growth, as while a pattern coarsens, is
        not counted), or too few steps have been taken to tell."""
        if len(self._steps) <= GROWTH_STEPS:
            return True
        return self._steps[-1][1] > 2.0 * self._steps[-1 - GROWTH_STEPS][1]

    def _draw(self, t: float, elapsed: float) -> None:
        if self._bar is None or elapsed - self._last_draw < 0.2:
            return
        self._last_draw = elapsed
        self._bar.n = min(t, self.t_end)
        eta = self._eta_text(elapsed)
        self._bar.set_description_str(f"t = {t:.5g} of {self.t_end:g}, ETA {eta}", refresh=False)
        self._bar.refresh()
