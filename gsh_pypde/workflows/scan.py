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
    the final field of each point (:func:`gsh_pypde.workflows.run.read_field` or
    ``pde.ScalarField.from_file`` read it back), written by the process that runs the
    scan, so Dask workers need no shared file system.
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

.. autosummary::
   :nosignatures:

   ScanSpec
   default_spec
   scan
   run_point
   format_table
   compare_geometries
   add_scan_arguments
   cmd_scan
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..parameters import C1_DEFAULT, GSHParameters
from .executors import Executor, make_executor

__all__ = [
    "COLUMNS",
    "PATCH_WAVELENGTHS",
    "ScanSpec",
    "add_scan_arguments",
    "cmd_scan",
    "compare_geometries",
    "default_spec",
    "format_table",
    "run_point",
    "scan",
]

#: Default side of a scan's planar patch, in wavelengths (run.py uses 12: the scan
#: trades some statistics of the morphology for a factor ~2 in cost).
PATCH_WAVELENGTHS = 8.0

#: Least time between two drawings of phase_diagram.png during a scan (seconds).
PLOT_INTERVAL_S = 5.0

#: Geometries a scan can use.
SCAN_GEOMETRIES = ("planar", "sphere")

#: Columns of points.csv, in order. ``t_end`` is the time reached (earlier than the
#: spec's t_end when the energy became steady or the run diverged); ``field`` the field
#: file relative to out_dir.
COLUMNS = (
    "key",
    "index",
    "eta",
    "nu",
    "c1",
    "R_over_h",
    "kappa",
    "sigma_e",
    "geometry",
    "phase_eq3",
    "phase_normal_form",
    "morphology",
    "amplitude",
    "u_min",
    "u_max",
    "energy",
    "energy_density",
    "n_dimples",
    "n_bumps",
    "n_5fold",
    "n_7fold",
    "area_fraction_hexagonal",
    "area_fraction_labyrinth",
    "area_fraction_flat",
    "hexagonal_share",
    "asymmetry",
    "wavelength",
    "dominant_wavelength",
    "status",
    "error",
    "message",
    "t_end",
    "steps",
    "wall_time_s",
    "seed",
    "grid",
    "field",
    "warnings",
)

_SPEC_FILE = "spec.json"
_JOURNAL = "points.jsonl"
_CSV = "points.csv"
_PNG = "phase_diagram.png"
_FIELDS = "fields"
_SPEC_VERSION = 1


# ---------------------------------------------------------------------- the spec
def _values(name: str, value: Any) -> tuple[float, ...]:
    """A non-empty tuple of distinct finite numbers (a single number is accepted)."""
    if isinstance(value, str | bytes):
        raise ValueError(f"{name} must be numbers, got {value!r}")
    seq = list(value) if isinstance(value, Iterable) else [value]
    if not seq:
        raise ValueError(f"{name} needs at least one value")
    out = []
    for v in seq:
        if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
            raise ValueError(f"{name} must be numbers, got {v!r}")
        x = float(v)
        if not math.isfinite(x):
            raise ValueError(f"{name} must be finite, got {v!r}")
        out.append(x)
    dup = sorted({x for x in out if out.count(x) > 1})
    if dup:
        raise ValueError(f"{name} has repeated values: {', '.join(f'{x:g}' for x in dup)}")
    return tuple(out)


def _number(name: str, value: Any, *, lo: float, lo_open: bool = True) -> float:
    ok = not isinstance(value, bool) and isinstance(value, int | float | np.integer | np.floating)
    x = float(value) if ok else math.nan
    if not (math.isfinite(x) and (x > lo if lo_open else x >= lo)):
        rel = ">" if lo_open else ">="
        raise ValueError(f"{name} = {value!r} is out of range (allowed: {name} {rel} {lo:g})")
    return x


def _key(eta: float, R: float, s: float) -> str:
    return f"eta{eta:.12g}_Rh{R:.12g}_se{s:.12g}"


@dataclasses.dataclass(frozen=True)
class ScanSpec:
    """What a scan computes: the product ``eta x R_over_h x sigma_e`` and the settings.

    Args:
        R_over_h: radii over film thickness (> 1); kappa = 1 / (R/h).
        sigma_e: excess stresses Sigma_e (-1 <= Sigma_e).
        eta: moduli ratios 3 E_s / E_f (default the paper's 0.328).
        nu: Poisson ratio.
        c1: cubic stretching constant.
        geometry: ``'planar'`` (periodic patch with the curvature-derived coefficients;
            fast, see the module docstring for what it costs) or ``'sphere'``.
        size: planar patch side in units of h, rounded to whole hexagon cells; None:
            :data:`PATCH_WAVELENGTHS` wavelengths of each point. Ignored on the sphere.
        lmax: spherical-harmonic degree on the sphere; None: 2 k_c R. Ignored on the
            plane.
        t_end: simulated time (long enough for patterns to form and coarsen: about
            1000 for the pattern to saturate at Sigma_e ~ 1).
        tol: error tolerance of the adaptive ETDRK2 stepper.
        seed: base seed; point ``i`` (in the order eta, R/h, Sigma_e of the spec)
            starts from noise with seed ``seed + i``.
        noise: standard deviation of the initial noise (units of h).
        steady_rtol: stop a point once its energy changes by less than this (relative)
            over ten linear relaxation times; 0 disables the stop.

    Raises:
        ValueError: naming the parameter that is out of range.
    """

    R_over_h: tuple[float, ...]
    sigma_e: tuple[float, ...]
    eta: tuple[float, ...] = (0.328,)
    nu: float = 0.5
    c1: float = C1_DEFAULT
    geometry: str = "planar"
    size: float | None = None
    lmax: int | None = None
    t_end: float = 3000.0
    tol: float = 1e-4
    seed: int = 0
    noise: float = 0.1
    steady_rtol: float = 1e-5

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("R_over_h", "sigma_e", "eta"):
            set_(self, name, _values(name, getattr(self, name)))
        for R in self.R_over_h:
            if not R > 1:
                raise ValueError(f"R_over_h = {R:g} is out of range (allowed: R_over_h > 1)")
        if self.geometry not in SCAN_GEOMETRIES:
            raise ValueError(
                f"geometry = {self.geometry!r} is not supported (allowed: "
                f"{', '.join(SCAN_GEOMETRIES)})"
            )
        if self.size is not None:
            set_(self, "size", _number("size", self.size, lo=0.0))
        if self.lmax is not None:
            if isinstance(self.lmax, bool) or not isinstance(self.lmax, int | np.integer):
                raise ValueError(f"lmax = {self.lmax!r} must be an integer >= 2")
            if self.lmax < 2:
                raise ValueError(f"lmax = {self.lmax!r} is out of range (allowed: lmax >= 2)")
            set_(self, "lmax", int(self.lmax))
        set_(self, "t_end", _number("t_end", self.t_end, lo=0.0))
        tol = _number("tol", self.tol, lo=0.0)
        if tol >= 1:
            raise ValueError(f"tol = {self.tol!r} is out of range (allowed: 0 < tol < 1)")
        set_(self, "tol", tol)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer):
            raise ValueError(f"seed = {self.seed!r} must be an integer >= 0")
        if self.seed < 0:
            raise ValueError(f"seed = {self.seed!r} is out of range (allowed: seed >= 0)")
        set_(self, "seed", int(self.seed))
        set_(self, "noise", _number("noise", self.noise, lo=0.0, lo_open=False))
        set_(self, "steady_rtol", _number("steady_rtol", self.steady_rtol, lo=0.0, lo_open=False))
        set_(self, "nu", float(self.nu) if _isnum(self.nu) else self.nu)
        set_(self, "c1", float(self.c1) if _isnum(self.c1) else self.c1)
        # every point must make valid parameters (the messages name the parameter)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for eta in self.eta:
                for R in self.R_over_h:
                    for s in self.sigma_e:
                        GSHParameters.from_dimensionless(
                            eta=eta, nu=self.nu, kappa=1.0 / R, sigma_e=s, c1=self.c1
                        )
        keys = [p["key"] for p in self.points()]
        if len(set(keys)) != len(keys):
            raise ValueError("R_over_h, sigma_e or eta values agree to 12 digits")

    @property
    def n_points(self) -> int:
        return len(self.eta) * len(self.R_over_h) * len(self.sigma_e)

    def points(self) -> list[dict[str, Any]]:
        """The tasks of the scan: one plain dict per point (picklable, JSON-ready)."""
        out = []
        i = 0
        for eta in self.eta:
            for R in self.R_over_h:
                for s in self.sigma_e:
                    out.append(
                        {
                            "index": i,
                            "key": _key(eta, R, s),
                            "eta": eta,
                            "R_over_h": R,
                            "kappa": 1.0 / R,
                            "sigma_e": s,
                            "nu": self.nu,
                            "c1": self.c1,
                            "geometry": self.geometry,
                            "size": self.size,
                            "lmax": self.lmax,
                            "t_end": self.t_end,
                            "tol": self.tol,
                            "seed": self.seed + i,
                            "noise": self.noise,
                            "steady_rtol": self.steady_rtol,
                        }
                    )
                    i += 1
        return out

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        for name in ("R_over_h", "sigma_e", "eta"):
            d[name] = list(d[name])
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ScanSpec:
        allowed = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ValueError(f"unknown scan setting(s): {', '.join(unknown)}")
        return cls(**data)


def _isnum(x: Any) -> bool:
    return not isinstance(x, bool) and isinstance(x, int | float | np.integer | np.floating)


def default_spec() -> ScanSpec:
    """A small phase-diagram scan: 5 radii x 6 stresses on planar 8-wavelength patches.

    With c1 = 0.0188 the Eq. 3 boundaries kappa^2/c1^2 | 4 kappa^2/c1^2 are 7.07 | 28.3
    at R/h = 20, 1.77 | 7.07 at 40, 0.44 | 1.77 at 80, 0.11 | 0.44 at 160 and
    0.028 | 0.11 at 320, so Sigma_e in {0.25, 0.5, 1, 2, 4, 8} crosses from hexagons
    through the bistable band to labyrinths along Sigma_e at R/h = 40 and 80, and along
    R/h at every Sigma_e up to 4. Measured: 88 s and 126 s (two runs, bit-identical
    rows) with two worker processes on a 2-core machine shared with other jobs, 1-18 s
    per point (the R/h = 20 row is the slowest:
    its large hexagon amplitudes need about 3500 adaptive steps to t = 3000).
    """
    return ScanSpec(
        R_over_h=(20.0, 40.0, 80.0, 160.0, 320.0),
        sigma_e=(0.25, 0.5, 1.0, 2.0, 4.0, 8.0),
    )


# ---------------------------------------------------------------------- one point
def _params(task: dict[str, Any]) -> GSHParameters:
    return GSHParameters.from_dimensionless(
        eta=task["eta"],
        nu=task["nu"],
        kappa=task["kappa"],
        sigma_e=task["sigma_e"],
        c1=task["c1"],
    )


def _base_row(task: dict[str, Any]) -> dict[str, Any]:
    """The columns known before the point runs (also those of a failed point)."""
    row: dict[str, Any] = {c: None for c in COLUMNS}
    for k in ("key", "index", "eta", "nu", "c1", "R_over_h", "kappa", "sigma_e", "geometry"):
        row[k] = task[k]
    row["seed"] = task["seed"]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p = _params(task)
        row["phase_eq3"] = p.phase
        row["phase_normal_form"] = p.phase_normal_form
        row["wavelength"] = p.wavelength
    except ValueError:
        pass
    return row


def run_point(task: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    """Simulate one point of a scan: ``(row, final_field)``.

    ``task`` is one of :meth:`ScanSpec.points`. The row holds the columns of
    :data:`COLUMNS` except ``field``. A blow-up is not an exception: the row then has
    status ``'diverged'`` and the field is the last good state. Other errors raise
    (the scan records them as status ``'failed'``).
    """
    from ..morphology import analyze
    from ..pde import GSHPDE
    from ..solvers import spectral_energy
    from .simulate import SolverOptions, evolve, make_grid, random_state

    wall0 = time.perf_counter()
    if task["geometry"] == "sphere":
        import gsh_pypde.solvers.sphere_basis  # noqa: F401  (registers the SH basis)
    row = _base_row(task)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        params = _params(task)
        size = task["size"]
        if task["geometry"] == "planar" and size is None:
            size = PATCH_WAVELENGTHS * params.wavelength
        grid, _, resolution = make_grid(params, task["geometry"], size=size, lmax=task["lmax"])
        eq = GSHPDE(params)
        state = random_state(grid, task["noise"], task["seed"])
        options = SolverOptions(tol=task["tol"])
        evo = evolve(
            eq,
            state,
            (0.0, task["t_end"]),
            options,
            steady_rtol=task["steady_rtol"],
        )
        final = evo.state
        morph = analyze(final, wavelength=params.wavelength).to_dict()
        energy = float(spectral_energy(eq, final, dealias=options.dealias))
    for k in (
        "amplitude",
        "u_min",
        "u_max",
        "n_dimples",
        "n_bumps",
        "n_5fold",
        "n_7fold",
        "area_fraction_hexagonal",
        "area_fraction_labyrinth",
        "area_fraction_flat",
        "hexagonal_share",
        "asymmetry",
        "dominant_wavelength",
    ):
        row[k] = morph[k]
    shape = "x".join(str(n) for n in grid.shape)
    row.update(
        morphology=morph["label"],
        energy=energy,
        energy_density=energy / float(grid.volume),
        status=evo.status,
        error="",
        message=evo.message,
        t_end=float(evo.t),
        steps=evo.solver.get("steps"),
        seed=task["seed"],
        grid=(f"lmax {resolution['lmax']} ({shape})" if "lmax" in resolution else shape),
        warnings="; ".join(dict.fromkeys(str(w.message) for w in caught)),
    )
    row["wall_time_s"] = time.perf_counter() - wall0
    return _plain(row), final


def _plain(obj: Any) -> Any:
    """JSON-ready: numpy scalars to Python, nan/inf to None."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


# ---------------------------------------------------------------------- files
def _check_spec(spec: ScanSpec, out: Path) -> None:
    """Write out/spec.json, or check that it holds the same spec."""
    path = out / _SPEC_FILE
    mine = json.loads(json.dumps(spec.to_dict()))
    if path.is_file():
        try:
            old = json.loads(path.read_text()).get("spec", {})
        except (json.JSONDecodeError, AttributeError):
            raise ValueError(f"{str(path)!r} is not a scan spec file") from None
        if old != mine:
            diff = sorted(k for k in set(old) | set(mine) if old.get(k) != mine.get(k))
            raise ValueError(
                f"{str(out)!r} holds a scan with another spec (differs in: "
                f"{', '.join(diff)}); use another output directory, or delete it to start "
                "afresh"
            )
        return
    if (out / _JOURNAL).is_file():
        raise ValueError(
            f"{str(out)!r} has {_JOURNAL} but no {_SPEC_FILE}: its points cannot be "
            "matched to a spec; use another output directory"
        )
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"version": _SPEC_VERSION, "spec": mine}, indent=2))
    os.replace(tmp, path)


def _read_journal(path: Path) -> dict[str, dict[str, Any]]:
    """Rows of the journal by key (last wins); repairs a line cut short by a kill."""
    if not path.is_file():
        return {}
    raw = path.read_bytes()
    if raw and not raw.endswith(b"\n"):
        # the scan died while appending: drop the partial last line so that the next
        # row does not get glued to it
        cut = raw.rfind(b"\n") + 1
        with path.open("r+b") as fh:
            fh.truncate(cut)
        raw = raw[:cut]
    rows: dict[str, dict[str, Any]] = {}
    for line in raw.decode().splitlines():
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and "key" in row:
            rows[row["key"]] = row
    return rows


def _append_journal(fh, row: dict[str, Any]) -> None:
    fh.write(json.dumps(row, allow_nan=False) + "\n")
    fh.flush()
    os.fsync(fh.fileno())


def _sorted(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    return sorted(rows, key=lambda r: (r["eta"], r["R_over_h"], r["sigma_e"]))


def _write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(COLUMNS), extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({c: "" if r.get(c) is None else r.get(c) for c in COLUMNS})
    os.replace(tmp, path)


def _plot_label(row: dict[str, Any]) -> str:
    if row.get("status") in ("failed", "diverged") or row.get("morphology") is None:
        return "failed"
    return row["morphology"]


def _write_png(rows: list[dict[str, Any]], spec: ScanSpec, path: Path) -> None:
    """Fig. 3 style diagram, one panel per eta (no pyplot: no global backend change)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    from ..plotting import plot_phase_diagram

    etas = list(spec.eta)
    fig = Figure(figsize=(8.8 * len(etas), 4.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(etas), squeeze=False)).ravel()
    lo, hi = min(spec.R_over_h) / 1.5, max(spec.R_over_h) * 1.5
    smax = max(spec.sigma_e)
    sigma_max = smax * 1.15 if smax > 0 else 1.0
    for ax, eta in zip(axes, etas, strict=True):
        pts = [
            {"R_over_h": r["R_over_h"], "sigma_e": r["sigma_e"], "morphology": _plot_label(r)}
            for r in rows
            if r["eta"] == eta
        ]
        plot_phase_diagram(
            c1=spec.c1,
            R_over_h=(lo, hi),
            sigma_max=sigma_max,
            points=pts,
            ax=ax,
            title=f"eta = {eta:g}, {spec.geometry}, t_end = {spec.t_end:g} (c1 = {spec.c1:g})",
        )
        # the scan's radii as ticks, and the legend beside the panel, clear of the points
        ax.set_xticks(list(spec.R_over_h), [f"{R:g}" for R in spec.R_over_h])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=100)
    os.replace(tmp, path)


class _Outputs:
    """Rewrites points.csv after every point and phase_diagram.png after every point
    that comes at least :data:`PLOT_INTERVAL_S` after the last drawing (a drawing costs
    about 0.3 s, measured, against 0.5-10 s per point), and always at the end."""

    def __init__(self, rows: dict[str, dict[str, Any]], spec: ScanSpec, out: Path):
        self.rows, self.spec, self.out = rows, spec, out
        self.last_png = -math.inf
        self.stale = True

    def update(self, *, final: bool = False) -> None:
        ordered = _sorted(self.rows.values())
        _write_csv(ordered, self.out / _CSV)
        self.stale = True
        now = time.monotonic()
        if final or now - self.last_png >= PLOT_INTERVAL_S:
            _write_png(ordered, self.spec, self.out / _PNG)
            self.last_png, self.stale = time.monotonic(), False


def _failed_row(task: dict[str, Any], err: BaseException) -> dict[str, Any]:
    row = _base_row(task)
    text = str(err).strip().splitlines()
    error = f"{type(err).__name__}: {text[0] if text else ''}".rstrip(": ")
    if type(err).__name__ in ("BrokenProcessPool", "KilledWorker"):
        error += (
            " (a worker process died: out of memory, a crash, or, with local processes, "
            "a script that starts the scan without an `if __name__ == '__main__':` guard)"
        )
    row.update(status="failed", error=error, message="")
    return _plain(row)


# ---------------------------------------------------------------------- progress
class _Progress:
    """tqdm bar on a terminal, else one line per finished point on stderr."""

    def __init__(self, total: int, initial: int, failed: int, enabled: bool, desc: str):
        self.total, self.done, self.failed = total, initial, failed
        self.enabled = enabled
        self.bar = None
        if enabled:
            print(desc, file=sys.stderr, flush=True)
        if enabled and sys.stderr.isatty():
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, initial=initial, desc="scan", unit="point")
            self.bar.set_postfix(failed=failed)

    def update(self, row: dict[str, Any]) -> None:
        self.done += 1
        self.failed += row["status"] == "failed"
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.failed)
        elif self.enabled:
            what = (
                row["error"]
                if row["status"] == "failed"
                else f"{row['morphology']} ({row['status']}, t = {row['t_end']:.6g})"
            )
            print(
                f"[{self.done}/{self.total}, failed {self.failed}] eta = {row['eta']:g}, "
                f"R/h = {row['R_over_h']:g}, Sigma_e = {row['sigma_e']:g}: {what}, "
                f"Eq. 3: {row['phase_eq3']}, {row['wall_time_s'] or 0:.3g} s",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


# ---------------------------------------------------------------------- the scan
def scan(
    spec: ScanSpec,
    out_dir: str | os.PathLike,
    *,
    executor: Executor | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run (or resume) a scan into ``out_dir``; return one row per point, sorted.

    Args:
        spec: what to compute.
        out_dir: output directory (created); see the module docstring for its files.
        executor: where the points run; None: a
            :class:`~gsh_pypde.workflows.executors.LocalExecutor` with one process per
            CPU (created and closed here; an executor passed in is not closed).
        progress: a tqdm bar on a terminal, otherwise one line per finished point on
            stderr; False: silent.

    Returns:
        rows (dicts with the keys of :data:`COLUMNS`) sorted by eta, R/h, Sigma_e.

    Raises:
        ValueError: ``out_dir`` holds a scan of another spec.
    """
    if not isinstance(spec, ScanSpec):
        raise ValueError(f"spec must be a ScanSpec, got {type(spec).__name__}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / _FIELDS).mkdir(exist_ok=True)
    _check_spec(spec, out)
    journal = out / _JOURNAL
    old = _read_journal(journal)
    tasks = spec.points()
    rows: dict[str, dict[str, Any]] = {}
    for t in tasks:
        r = old.get(t["key"])
        if r is not None and r.get("status") != "failed" and (out / str(r.get("field"))).is_file():
            rows[t["key"]] = r
    todo = [t for t in tasks if t["key"] not in rows]
    own = executor is None
    if own:
        executor = make_executor()
    desc = (
        f"scan: {len(tasks)} points, {len(rows)} already done in {str(out)!r}, running "
        f"{len(todo)} on {executor.description}"
    )
    bar = _Progress(len(tasks), len(rows), 0, progress, desc)
    outputs = _Outputs(rows, spec, out)
    try:
        if todo:
            with journal.open("a") as fh:
                # module attribute looked up here, so tests can patch run_point
                point_func = globals()["run_point"]
                for task, result in executor.map_unordered(point_func, todo):
                    row = _record(task, result, out)
                    _append_journal(fh, row)
                    rows[task["key"]] = row
                    outputs.update()
                    bar.update(row)
    finally:
        bar.close()
        if own:
            executor.close()
        if outputs.stale:  # also after an interruption: the files show what is done
            outputs.update(final=True)
    return _sorted(rows.values())


def _record(task: dict[str, Any], result: Any, out: Path) -> dict[str, Any]:
    """The journal row of a finished point; writes its field file first."""
    from .run import _write_atomic_field

    if isinstance(result, BaseException):
        return _failed_row(task, result)
    try:
        row, state = result
        name = f"{_FIELDS}/{task['key']}.h5"
        _write_atomic_field(state, out / name, row["t_end"])
    except Exception as err:  # noqa: BLE001 - a bad result fails this point only
        return _failed_row(task, err)
    row = dict(row)
    row["field"] = name
    return row


# ---------------------------------------------------------------------- tables
_ABBREV = {
    "flat": "flat",
    "hexagonal": "hex",
    "bistable": "bist",
    "hybrid": "hyb",
    "labyrinth": "lab",
    "failed": "FAIL",
    None: "-",
}


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """Label grid R/h x Sigma_e with the simulated label and the prediction per cell.

    One block per eta, each cell ``simulated / Eq. 3``: hex = hexagonal, hyb = hybrid
    (hexagonal and labyrinth domains), lab = labyrinth, bist = bistable (Eq. 3),
    div = diverged, FAIL = the point raised.
    """
    lines = []
    for eta in sorted({r["eta"] for r in rows}):
        sel = [r for r in rows if r["eta"] == eta]
        Rs = sorted({r["R_over_h"] for r in sel})
        ss = sorted({r["sigma_e"] for r in sel})
        cell = {(r["R_over_h"], r["sigma_e"]): r for r in sel}
        lines.append(f"eta = {eta:g}: simulated / Eq. 3")
        lines.append("R/h \\ Sigma_e".ljust(14) + "".join(f"{s:>12g}" for s in ss))
        for R in Rs:
            parts = []
            for s in ss:
                r = cell.get((R, s))
                if r is None:
                    parts.append(f"{'':>12}")
                    continue
                sim = (
                    "div"
                    if r["status"] == "diverged"
                    else _ABBREV.get("failed" if r["status"] == "failed" else r["morphology"], "?")
                )
                parts.append(f"{sim + ' / ' + _ABBREV.get(r['phase_eq3'], '?'):>12}")
            lines.append(f"{R:<14g}" + "".join(parts))
    return "\n".join(lines)


# ---------------------------------------------------------------------- planar vs sphere
def compare_geometries(
    points: Sequence[tuple[float, float]],
    *,
    eta: float = 0.328,
    t_end: float = 3000.0,
    seed: int = 0,
    size: float | None = None,
    lmax: int | None = None,
) -> list[dict[str, Any]]:
    """Run the same points (``(R_over_h, sigma_e)`` pairs) on a planar patch and on the
    sphere, serially in this process: rows with labels, amplitudes and costs of both.

    This is how the numbers of the module docstring were measured.
    """
    out = []
    for i, (R, s) in enumerate(points):
        res = {}
        for geometry in SCAN_GEOMETRIES:
            spec = ScanSpec(
                R_over_h=(R,),
                sigma_e=(s,),
                eta=(eta,),
                geometry=geometry,
                size=size,
                lmax=lmax,
                t_end=t_end,
                seed=seed + i,
            )
            res[geometry], _ = run_point(spec.points()[0])
        p, q = res["planar"], res["sphere"]
        out.append(
            {
                "R_over_h": R,
                "sigma_e": s,
                "phase_eq3": p["phase_eq3"],
                "planar": p["morphology"],
                "sphere": q["morphology"],
                "amplitude_planar": p["amplitude"],
                "amplitude_sphere": q["amplitude"],
                "energy_density_planar": p["energy_density"],
                "energy_density_sphere": q["energy_density"],
                "n_5fold_sphere": q["n_5fold"],
                "n_7fold_sphere": q["n_7fold"],
                "wall_planar_s": p["wall_time_s"],
                "wall_sphere_s": q["wall_time_s"],
                "grid_planar": p["grid"],
                "grid_sphere": q["grid"],
            }
        )
    return out


# ---------------------------------------------------------------------- CLI hooks
def _float_arg(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return x


def _int_arg(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def add_scan_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of ``gsh-pypde scan`` (defaults: :func:`default_spec`)."""
    d = default_spec()
    g = parser.add_argument_group("points (the product eta x R/h x Sigma_e)")
    g.add_argument(
        "--R-over-h",
        dest="R_over_h",
        type=_float_arg,
        nargs="+",
        metavar="R",
        help=f"radii over thickness, > 1 (default {' '.join(f'{x:g}' for x in d.R_over_h)})",
    )
    g.add_argument(
        "--sigma-e",
        dest="sigma_e",
        type=_float_arg,
        nargs="+",
        metavar="S",
        help=f"excess stresses (default {' '.join(f'{x:g}' for x in d.sigma_e)})",
    )
    g.add_argument(
        "--eta", type=_float_arg, nargs="+", metavar="ETA", help="moduli ratios (default 0.328)"
    )
    g.add_argument("--nu", type=_float_arg, help=f"Poisson ratio (default {d.nu:g})")
    g.add_argument("--c1", type=_float_arg, help=f"cubic stretching constant (default {d.c1:g})")
    g = parser.add_argument_group("simulation")
    g.add_argument(
        "--geometry",
        choices=SCAN_GEOMETRIES,
        help="planar patch with curvature-derived coefficients (default, fast) or sphere",
    )
    g.add_argument(
        "--size",
        type=_float_arg,
        help=f"planar patch side in h (default {PATCH_WAVELENGTHS:g} wavelengths)",
    )
    g.add_argument("--lmax", type=_int_arg, help="sphere degree (default 2 k_c R)")
    g.add_argument("--t-end", dest="t_end", type=_float_arg, help=f"default {d.t_end:g}")
    g.add_argument("--tol", type=_float_arg, help=f"solver tolerance (default {d.tol:g})")
    g.add_argument("--seed", type=_int_arg, help="base seed; point i uses seed + i (default 0)")
    g = parser.add_argument_group("execution and output")
    g.add_argument(
        "--workers",
        type=_int_arg,
        help="local worker processes (default: one per CPU; 0 or 1: serial)",
    )
    g.add_argument("--dask", metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS instead")
    g.add_argument(
        "--out",
        default=os.path.join("runs", "scan"),
        help="output directory; rerun to resume (default runs/scan)",
    )
    g.add_argument("--json", action="store_true", help="print the rows as JSON")
    g.add_argument("--quiet", action="store_true", help="no progress or table")


def spec_from_args(args: argparse.Namespace) -> ScanSpec:
    """:func:`default_spec` with the settings given on the command line."""
    changes = {
        k: getattr(args, k)
        for k in (
            "R_over_h",
            "sigma_e",
            "eta",
            "nu",
            "c1",
            "geometry",
            "size",
            "lmax",
            "t_end",
            "tol",
            "seed",
        )
        if getattr(args, k, None) is not None
    }
    return dataclasses.replace(default_spec(), **changes)


def cmd_scan(args: argparse.Namespace) -> int:
    """``gsh-pypde scan``: 0 if every point ran, 1 if some failed (ValueError: bad input)."""
    spec = spec_from_args(args)
    try:
        executor = make_executor(dask=args.dask, workers=args.workers)
    except ImportError as err:  # --dask without the extra: a usage error, one line
        raise ValueError(f"--dask: {err}") from None
    with executor:
        rows = scan(spec, args.out, executor=executor, progress=not args.quiet)
    if args.json:
        print(json.dumps(rows, indent=2))
    elif not args.quiet:
        print(format_table(rows))
        n_failed = sum(r["status"] == "failed" for r in rows)
        print(
            f"{len(rows)} points, {n_failed} failed; files in {args.out}/: "
            f"{_CSV} {_JOURNAL} {_PNG} {_FIELDS}/"
        )
    return 1 if any(r["status"] == "failed" for r in rows) else 0
