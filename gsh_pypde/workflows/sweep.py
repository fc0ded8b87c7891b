r"""Quasi-static stress sweeps: the hysteresis loops of Fig. 4.

The excess stress :math:`\Sigma_e` is stepped up through a list of values and then down
through another; at each value the state left by the previous one is relaxed until its
energy is steady (or ``t_relax`` has passed). Before each relaxation a small random
``kick`` (standard deviation in units of h) is added: it stands in for the imperfections
of a real film, without which an unstable state that is an exact equilibrium (the flat
film past onset, a perfect hexagon lattice past its stability limit) could sit there
for ever.

Recorded per value: amplitude :math:`U = \max u - \min u`, u_min, u_max, energy per area,
morphology (:func:`gsh_pypde.morphology.analyze`), relaxation time and status. The
thresholds where the morphology changes are compared with the leading-order analytic
ones (:func:`gsh_pypde.theory.hysteresis_loops`): going up, flat -> hexagons at 0 and
hexagons -> labyrinths at :math:`4\kappa^2/c_1^2`; going down, labyrinths -> hexagons
at :math:`\kappa^2/c_1^2` and hexagons -> flat at :math:`-\kappa^2/(20c_1^2)`.

Nothing is lost: every finished value is appended to ``sweep.jsonl`` with its state in
``states/``; the same sweep resumed in the same directory continues after the last
finished value.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..parameters import C1_DEFAULT, GSHParameters
from .simulate import SolverOptions, evolve, make_grid, random_state

__all__ = ["SweepSpec", "default_sweep_values", "sweep", "thresholds", "plot_sweep"]


def default_sweep_values(kappa: float, c1: float = C1_DEFAULT) -> tuple[list[float], list[float]]:
    """Stress values that straddle both loops for a curvature: (up, down).

    Up from three times below the subcritical window to 2.5 times the Eq. 3
    hexagon -> labyrinth line (the full GSH keeps hexagons longer than the normal form
    predicts, see :mod:`gsh_pypde.theory`); down the same values in reverse. Steps are
    finer near the lower loop.
    """
    from ..theory import boundaries_eq3

    b = boundaries_eq3(kappa, c1)
    lo, s_hb, s_bl = (
        float(b["hexagon_onset"]),
        float(b["hexagon_bistable"]),
        float(b["bistable_labyrinth"]),
    )
    low = list(np.linspace(3 * lo, -lo, 5))  # around the subcritical window
    mid = list(np.geomspace(0.25 * s_hb, 2.5 * s_bl, 12))
    up = sorted({round(float(x), 6) for x in low + mid})
    return up, up[::-1]


@dataclass
class SweepSpec:
    """A quasi-static sweep.

    Args:
        eta, nu, c1: material (see :meth:`GSHParameters.from_dimensionless`).
        R_over_h: sphere radius over thickness (the curvature).
        sigma_up, sigma_down: stress values of the two branches; None: from
            :func:`default_sweep_values`.
        geometry: ``"planar"`` (patch with the curvature-derived coefficients; fast) or
            ``"sphere"``.
        size, n, lmax: resolution (None: from the physics).
        t_relax: largest relaxation time per value.
        t_min: relaxation time before the steady-state stop may end a value (an
            unstable state can look steady while its instability grows from the kick).
        down_start: ``"labyrinth"`` (default) starts the down branch from noise relaxed
            at its first value, as the paper's simulations that start in the labyrinth
            phase; ``"continue"`` from the end of the up branch.
        steady_rtol: relative energy change that counts as steady.
        kick: noise added before each relaxation (units of h).
        noise: initial noise of the first value.
        tol: solver tolerance. seed: random seed.
    """

    eta: float = 0.328
    nu: float = 0.5
    c1: float = C1_DEFAULT
    R_over_h: float = 40.0
    sigma_up: list[float] | None = None
    sigma_down: list[float] | None = None
    geometry: str = "planar"
    size: float | None = None
    n: int | None = None
    lmax: int | None = None
    t_relax: float = 20000.0
    t_min: float = 3000.0
    down_start: str = "labyrinth"
    steady_rtol: float = 1e-5
    kick: float = 1e-2
    noise: float = 1e-2
    tol: float = 1e-4
    seed: int = 0

    def __post_init__(self) -> None:
        if self.geometry not in ("planar", "sphere"):
            raise ValueError(
                f"geometry = {self.geometry!r} is not supported (allowed: planar, sphere)"
            )
        if not isinstance(self.down_start, str) or self.down_start not in (
            "labyrinth",
            "continue",
        ):
            raise ValueError(
                f"down_start = {self.down_start!r} is not supported (allowed: labyrinth, continue)"
            )

        def number(v) -> bool:
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

        for name in ("t_relax", "tol", "R_over_h"):
            v = getattr(self, name)
            if not (number(v) and v > 0):
                raise ValueError(f"{name} = {v!r} is out of range (allowed: {name} > 0)")
        for name in ("kick", "noise", "steady_rtol"):
            v = getattr(self, name)
            if not (number(v) and v >= 0):
                raise ValueError(f"{name} = {v!r} is out of range (allowed: {name} >= 0)")
        if not (number(self.t_min) and 0 <= self.t_min <= self.t_relax):
            raise ValueError(f"t_min = {self.t_min!r} is out of range (allowed: 0..t_relax)")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ValueError(f"seed = {self.seed!r} is out of range (allowed: integer >= 0)")
        for name in ("eta", "nu", "c1"):
            if not number(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)!r} must be a finite number")
        if self.R_over_h <= 1:
            raise ValueError(f"R_over_h = {self.R_over_h!r} is out of range (allowed: > 1)")
        up, down = default_sweep_values(1.0 / self.R_over_h, self.c1)
        if self.sigma_up is None:
            self.sigma_up = up
        if self.sigma_down is None:
            self.sigma_down = down
        for name in ("sigma_up", "sigma_down"):
            raw = getattr(self, name)
            try:
                vals = [float(v) for v in raw]
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be a list of numbers >= -1, got {raw!r}") from None
            if not vals or not all(math.isfinite(v) and v >= -1 for v in vals):
                raise ValueError(f"{name} must be a non-empty list of values >= -1")
            setattr(self, name, vals)
        # validates eta, nu, c1 with clear messages
        self.params(self.sigma_up[0])

    def params(self, sigma_e: float) -> GSHParameters:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return GSHParameters.from_dimensionless(
                eta=self.eta, nu=self.nu, kappa=1.0 / self.R_over_h, sigma_e=sigma_e, c1=self.c1
            )

    @property
    def kappa(self) -> float:
        return 1.0 / self.R_over_h


def _journal_rows(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line:
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:  # a line cut by a kill: that value reruns
                break
    return rows


def _append(path: Path, row: dict[str, Any]) -> None:
    with path.open("a") as fh:
        fh.write(json.dumps(row) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def sweep(
    spec: SweepSpec | None = None,
    out: str | os.PathLike | None = None,
    *,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) a sweep; return ``{"rows": [...], "thresholds": {...}}``.

    With ``out`` the journal, states, ``sweep.csv`` and ``bifurcation.png`` are written
    there and an interrupted sweep resumes.
    """
    from ..morphology import analyze
    from ..pde import GSHPDE
    from ..solvers import spectral_energy
    from .run import _write_atomic_field, read_field

    spec = spec or SweepSpec()
    log = log or (lambda msg: print(msg, file=sys.stderr))
    if spec.geometry == "sphere":
        from ..solvers import sphere_basis  # noqa: F401  (registers the sphere basis)
    out_dir = Path(out) if out is not None else None
    done: list[dict[str, Any]] = []
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "states").mkdir(exist_ok=True)
        spec_path = out_dir / "spec.json"
        spec_dict = json.loads(json.dumps(asdict(spec)))
        if spec_path.is_file() and json.loads(spec_path.read_text()) != spec_dict:
            raise ValueError(
                f"{str(out_dir)!r} holds a sweep with another spec; choose another "
                "output directory (or delete it) to start afresh"
            )
        spec_path.write_text(json.dumps(spec_dict, indent=2))
        done = _journal_rows(out_dir / "sweep.jsonl")

    base = spec.params(spec.sigma_up[0])
    grid, model, resolution = make_grid(
        base, spec.geometry, size=spec.size, n=spec.n, lmax=spec.lmax
    )
    log(f"sweep at R/h = {spec.R_over_h:g}: {model['description']}")
    log(f"resolution: {resolution['reason']}")
    plan = [("up", s) for s in spec.sigma_up] + [("down", s) for s in spec.sigma_down]
    rng = np.random.default_rng(spec.seed + 1)
    if done:
        state, _ = read_field(out_dir / "states" / done[-1]["state"])
        log(f"resuming after {len(done)} finished values")
        # replay the kicks already drawn, so that a resumed sweep equals a straight one
        for _ in done:
            rng.normal(size=grid.shape)
    else:
        state = random_state(grid, spec.noise, spec.seed)
    rows = list(done)
    options = SolverOptions(tol=spec.tol)
    bar = _progress(len(plan), len(done), progress)
    for i in range(len(done), len(plan)):
        direction, sigma = plan[i]
        params = spec.params(sigma)
        eq = GSHPDE(params)
        kick = rng.normal(size=grid.shape)
        if direction == "down" and spec.down_start == "labyrinth" and plan[i - 1][0] == "up":
            state = random_state(grid, max(spec.noise, 0.1), spec.seed + 2)
        state = state.copy()
        state.data += spec.kick * kick
        wall0 = time.perf_counter()
        evo = evolve(eq, state, (0.0, spec.t_min), options)
        if evo.status != "diverged" and spec.t_min < spec.t_relax:
            t_min = evo.t
            evo = evolve(
                eq, evo.state, (t_min, spec.t_relax), options, steady_rtol=spec.steady_rtol
            )
        state = evo.state
        # flat: below 5 % of the normal-form amplitude scale u* (a decaying remnant of
        # the kick is not a pattern)
        res = analyze(
            state, wavelength=params.wavelength, flat_threshold=0.05 * params.normal_form.u_star
        )
        u = state.data
        energy = float(spectral_energy(eq, state, dealias=options.dealias))
        row = {
            "index": i,
            "direction": direction,
            "sigma_e": sigma,
            "amplitude": float(np.max(u) - np.min(u)),
            "u_min": float(np.min(u)),
            "u_max": float(np.max(u)),
            "energy_density": energy / float(state.grid.volume),
            "morphology": res.label,
            "hexagonal_share": res.hexagonal_share,
            "n_dimples": res.n_dimples,
            "t_relaxed": evo.t,
            "status": evo.status,
            "message": evo.message,
            "steps": evo.solver.get("steps"),
            "wall_time_s": time.perf_counter() - wall0,
            "state": f"{i:03d}_{direction}.h5",
        }
        rows.append(row)
        if out_dir is not None:
            _write_atomic_field(state, out_dir / "states" / row["state"], evo.t)
            _append(out_dir / "sweep.jsonl", _clean(row))
        bar(f"{direction} Sigma_e = {sigma:.4g}: {res.label}, U = {row['amplitude']:.3g} h")
        if evo.status == "diverged":
            log(f"error at Sigma_e = {sigma:g}: {evo.message}")
            break
    result = {"rows": rows, "thresholds": thresholds(rows, spec.kappa, spec.c1)}
    if out_dir is not None:
        _write_csv(rows, out_dir / "sweep.csv")
        (out_dir / "thresholds.json").write_text(json.dumps(_clean(result["thresholds"]), indent=2))
        plot_sweep(rows, spec.kappa, spec.c1, out_dir / "bifurcation.png")
    return result


def _clean(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return _clean(obj.item())
    return obj


def _progress(total: int, start: int, enabled: bool) -> Callable[[str], None]:
    count = [start]

    def report(msg: str) -> None:
        count[0] += 1
        if enabled:
            print(f"[{count[0]}/{total}] {msg}", file=sys.stderr, flush=True)

    return report


def _write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    import csv

    if not rows:
        return
    keys = [k for k in rows[0] if k != "message"] + ["message"]
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.get(k) for k in keys})
    os.replace(tmp, path)


def thresholds(rows: Sequence[dict[str, Any]], kappa: float, c1: float) -> dict[str, Any]:
    """Where the morphology changed on each branch, against the analytic thresholds.

    Each measured transition is the interval ``[before, after]`` of the two stress
    values between which the label changed ('hybrid' counts as the start of a change).
    """
    from ..theory import hysteresis_loops

    loops = hysteresis_loops(kappa, c1)
    analytic = {
        "up_flat_to_hexagonal": loops["onset"]["up"],
        "up_hexagonal_to_labyrinth": loops["bistable"]["up"],
        "down_labyrinth_to_hexagonal": loops["bistable"]["down"],
        "down_hexagonal_to_flat": loops["onset"]["down"],
    }
    out: dict[str, Any] = {}
    for direction in ("up", "down"):
        branch = [r for r in rows if r["direction"] == direction]
        for prev, cur in zip(branch, branch[1:], strict=False):
            a, b = prev["morphology"], cur["morphology"]
            if a == b:
                continue
            if direction == "up" and a == "flat" and b != "flat":
                key = "up_flat_to_hexagonal"
            elif (
                direction == "up"
                and a in ("hexagonal", "hybrid")
                and b
                in (
                    "labyrinth",
                    "hybrid",
                )
            ):
                key = "up_hexagonal_to_labyrinth"
            elif (
                direction == "down"
                and a in ("labyrinth", "hybrid")
                and b
                in (
                    "hexagonal",
                    "hybrid",
                )
            ):
                key = "down_labyrinth_to_hexagonal"
            elif direction == "down" and a != "flat" and b == "flat":
                key = "down_hexagonal_to_flat"
            else:
                continue
            if key not in out:
                out[key] = {
                    "between": [prev["sigma_e"], cur["sigma_e"]],
                    "labels": [a, b],
                    "analytic": analytic[key],
                }
    for key, value in analytic.items():
        out.setdefault(key, {"between": None, "labels": None, "analytic": value})
    return out


def plot_sweep(rows, kappa: float, c1: float, path=None):
    """Fig. 4-style diagram of a sweep with Eq. 4 and U_L overlaid."""
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from ..plotting import plot_bifurcation

    sweeps = []
    for direction in ("up", "down"):
        branch = [r for r in rows if r["direction"] == direction]
        if branch:
            sweeps.append(
                {
                    "sigma_e": [r["sigma_e"] for r in branch],
                    "amplitude": [r["amplitude"] for r in branch],
                    "direction": direction,
                    "label": "simulation, Sigma_e "
                    + ("increasing" if direction == "up" else "decreasing"),
                }
            )
    sig = [r["sigma_e"] for r in rows] or [0.0, 1.0]
    span = max(max(sig) - min(sig), 1.0)
    fig = plot_bifurcation(
        kappa, c1=c1, sigma_range=(min(sig) - 0.05 * span, max(sig) + 0.05 * span), sweeps=sweeps
    )
    if path is not None:
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
    return fig
