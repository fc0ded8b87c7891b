"""The files of a scan: spec check, journal, CSV and the phase-diagram figure."""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from pathlib import Path

from ...plotting import plot_scan
from ...tools.io import Journal, claim_output_dir, write_csv_atomic, write_figure
from .point import ScanRow
from .spec import COLUMNS, ScanSpec

__all__ = ["CSV", "FIELDS", "JOURNAL", "PNG", "SPEC_FILE", "Outputs", "check_spec", "read_journal"]

SPEC_FILE = "spec.json"
JOURNAL = "points.jsonl"
CSV = "points.csv"
PNG = "phase_diagram.png"
FIELDS = "fields"
_SPEC_VERSION = 1
_SPEC_FILE, _JOURNAL = SPEC_FILE, JOURNAL

#: Least time between two drawings of phase_diagram.png during a scan (seconds).
PLOT_INTERVAL_S = 5.0


def check_spec(spec: ScanSpec, out: Path) -> None:
    """Record the spec in out/spec.json, or check that it holds the same spec
    (:func:`~gsh_pypde.tools.io.claim_output_dir`)."""
    claim_output_dir(out, _SPEC_FILE, "scan", spec.to_dict(), {"version": _SPEC_VERSION})


def read_journal(path: Path) -> dict[str, ScanRow]:
    """Rows of the journal by key (last wins); a line cut short by a kill is repaired."""
    return {r["key"]: ScanRow.from_dict(r) for r in Journal(path).rows() if "key" in r}


def sorted_rows(rows: Iterable[ScanRow]) -> list[ScanRow]:
    """Rows in the order eta, R/h, Sigma_e, replicate."""
    return sorted(rows, key=lambda r: (r.eta, r.R_over_h, r.sigma_e, r.replicate or 0))


class Outputs:
    """Rewrites points.csv after every point and phase_diagram.png after every point
    that comes at least :data:`PLOT_INTERVAL_S` after the last drawing (a drawing costs
    about 0.3 s, measured, against 0.5-10 s per point), and always at the end."""

    def __init__(self, rows: dict[str, ScanRow], spec: ScanSpec, out: Path):
        self.rows, self.spec, self.out = rows, spec, out
        self.last_png = -math.inf
        self.stale = True

    def update(self, *, final: bool = False) -> None:
        ordered = sorted_rows(self.rows.values())
        write_csv_atomic(self.out / CSV, [r.to_dict() for r in ordered], COLUMNS)
        self.stale = True
        now = time.monotonic()
        if final or now - self.last_png >= PLOT_INTERVAL_S:
            fig = plot_scan(ordered, self.spec)
            write_figure(fig, self.out / PNG, dpi=100)
            self.last_png, self.stale = time.monotonic(), False
