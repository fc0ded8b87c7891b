"""Benchmark: hexagon-stripe front velocity and depinning stresses over Sigma_e and R/h.

For each R/h (eta 0.328; ``0`` means the flat film, kappa = 0):

1. the front velocity (``gsh_pypde.workflows.fronts.front_velocity``) on the default
   strip (16 hexagon cells, 32 wavelengths, fronts parallel to the stripes) at a scan
   of Sigma_e, and the depinning stresses refined by bisection
   (``depinning_stresses``, bracket below 0.01);
2. the k_c Maxwell point of the same two states (their energy densities on the
   minimal cell, Brent on the difference);
3. at the radii of ``--convergence`` (default 40 and 200): each depinning stress again
   at a finer resolution (12 points per wavelength), on a strip twice as long
   (32 cells) and with runs twice as long, each bisected from around the default's
   bracket.

Writes ``results/fronts.txt`` (the table), ``results/fronts.json`` (everything,
including v(Sigma_e)) and ``results/fronts.png`` (``gsh_pypde.plotting.plot_thresholds``
with the stability limits of ``results/continuation.json``; ``--figure`` redraws it).

Run (R/h = 40 alone, with its convergence runs, about 8 minutes on the shared machine)::

    python benchmarks/fronts.py --radii 40 200 100   # as stored (about 25 minutes)
    python benchmarks/fronts.py --radii 20 0 --append --sigma-max 10 --convergence
    python benchmarks/fronts.py --radii 40         # one radius with the convergence runs
    python benchmarks/fronts.py --radii 20 --append --sigma-max 6  # add a radius
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import time
import warnings
from pathlib import Path
from types import SimpleNamespace

for _var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from scipy.optimize import brentq  # noqa: E402

from gsh_pypde import GSHParameters  # noqa: E402
from gsh_pypde.plotting import plot_thresholds  # noqa: E402
from gsh_pypde.tools.io import write_figure  # noqa: E402
from gsh_pypde.workflows.fronts import (  # noqa: E402
    DEFAULT_CELLS,
    ORIENTATIONS,
    T_MAX,
    _no_edge,
    depinning_stresses,
    front_states,
)

RESULTS = Path(__file__).resolve().parent / "results"
RADII = (40.0, 200.0, 100.0, 20.0, 0.0)
#: the scan of Sigma_e (the bisection refines the brackets it finds)
SCAN = (0.05, 0.1, 0.15, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0, 10.0, 16.0, 24.0)


def scene(R: float, sigma: float = 1.0) -> GSHParameters:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # R/h = 20 is beyond Table 1's validity: noted
        if R == 0.0:
            return GSHParameters.from_dimensionless(eta=0.328, sigma_e=sigma)
        return GSHParameters.from_dimensionless(eta=0.328, R_over_h=R, sigma_e=sigma)


def energy_gap(R: float, sigma: float) -> float:
    states = front_states(scene(R, sigma))
    return states.energy["stripes"] - states.energy["hexagons"]


def maxwell(R: float, runs) -> float | None:
    """Where the energy difference of the runs' states changes sign, refined by Brent."""
    for a, b in zip(runs, runs[1:], strict=False):
        if a.energy_difference > 0 >= b.energy_difference:
            return brentq(lambda s: energy_gap(R, s), a.sigma_e, b.sigma_e, xtol=1e-5)
    return None


def exists(R: float, sigma: float) -> bool:
    """Whether both states exist on the k_c cell at this stress."""
    try:
        front_states(scene(R, sigma))
    except ValueError as err:
        logging.info("R/h = %g, Sigma_e = %g left out: %s", R, sigma, err)
        return False
    return True


def thresholds(R: float, scan, orientation: str = "parallel") -> dict:
    t0 = time.perf_counter()
    scan = [s for s in scan if exists(R, s)]
    out = depinning_stresses(scene(R), scan, orientation=orientation)
    runs = out.pop("runs")
    out["maxwell_kc"] = maxwell(R, runs)
    out["runs"] = [r.to_dict() for r in runs]
    out["sigma_scan"] = (min(scan), max(scan))
    out["orientation"] = orientation
    out["wall_s"] = time.perf_counter() - t0
    return out


def convergence(R: float, res: dict, orientation: str = "parallel") -> dict:
    """Each depinning stress of ``res`` again at finer settings (12 points per
    wavelength, a strip of 32 cells, runs twice as long), bisected from around its
    bracket (two stresses on the moving side, one on the other)."""
    out = {}
    for side in ("lower", "upper"):
        if not res[side]["bracket"]:
            continue
        lo, hi = res[side]["bracket"]
        pad = max(0.05 * max(1.0, lo), hi - lo)
        if side == "lower":
            near = (lo - 2 * pad, lo - pad, hi + pad)
        else:
            near = (lo - pad, hi + pad, hi + 2 * pad)
        for name, kw in (
            ("ppw 12", {"ppw": 12.0}),
            ("cells 32", {"cells": 2 * DEFAULT_CELLS}),
            ("t_max x2", {"t_max": 2 * T_MAX / scene(R).a_c}),
        ):
            found = depinning_stresses(scene(R), near, orientation=orientation, **kw)
            wall = sum(r.wall_time for r in found["runs"])
            out[f"{side}, {name}"] = {"threshold": found[side], "wall_s": wall}
            logging.info("R/h = %g, %s, %s: %s", R, side, name, found[side])
    return out


def table(results: dict) -> str:
    lines = [
        "Hexagon-stripe fronts, eta 0.328, strip of "
        f"{DEFAULT_CELLS} hexagon cells (32 wavelengths) x 1 cell, 8 points per wavelength,",
        f"runs of {T_MAX:g} / a_c; motion +1: hexagons invade, 0: pinned, -1: stripes invade.",
        "",
    ]
    for key, res in results.items():
        lo, up, mx = res["lower"], res["upper"], res["maxwell_kc"]
        mx = "none in the scan" if mx is None else f"{mx:.4f}"
        lines.append(
            f"R/h = {key} ({res.get('orientation', 'parallel')} stripes): "
            f"Sigma_d- = {_fmt(lo)}   Sigma_d+ = {_fmt(up)}   "
            f"Maxwell (k_c) = {mx}   ({res['wall_s']:.0f} s)"
        )
        for ch in res["changes"]:
            (a, b), (ma, mb) = ch["bracket"], ch["motion"]
            lines.append(f"  motion {ma:+d} -> {mb:+d} between Sigma_e {a:.4f} and {b:.4f}")
        lines.append("  Sigma_e    v [h / time]   motion  E_S - E_H        wall s")
        seen = set()
        for r in res["runs"]:
            if r["sigma_e"] in seen:  # the same stress run twice (deterministic): once
                continue
            seen.add(r["sigma_e"])
            gap = r["energy_stripes"] - r["energy_hexagons"]
            lines.append(
                f"  {r['sigma_e']:8.4f}  {r['velocity']:+.4e}   {r['motion']:+d}     "
                f"{gap:+.3e}   {r['wall_time']:6.1f}"
            )
        lines.append("")
        for name, conv in res.get("convergence", {}).items():
            lines.append(f"  {name}: {_fmt(conv['threshold'])}   ({conv['wall_s']:.0f} s)")
        lines.append("")
    return "\n".join(lines) + "\n"


def _fmt(th: dict) -> str:
    if th["value"] is None:
        return f"none ({th['note']})"
    a, b = th["bracket"]
    return f"{th['value']:.4f} (bracket {a:.4f}-{b:.4f})"


#: from docs/theory.md (``continue``, R/h = 40): the Maxwell point with the wavenumbers
#: relaxed and the hexagons' Bloch limit over the whole Brillouin zone (converged)
MAXWELL_RELAXED = {40.0: 2.5432}
BLOCH = {40.0: 33.6}


def _whole_scan(res: dict) -> int | None:
    """The motion if it is the same at every stress run."""
    motions = {r["motion"] for r in res["runs"]}
    return motions.pop() if len(motions) == 1 else None


def figure(results: dict) -> None:
    """results/fronts.png: the thresholds over R/h (gsh_pypde.plotting.plot_thresholds)
    with the continuation's stability limits of results/continuation.json."""
    stability = json.loads((RESULTS / "continuation.json").read_text())["table"]
    rows = []
    for key, res in results.items():
        name = key.split()[0]
        R = 0.0 if name == "flat" else float(name)
        rows.append(
            {
                "R_over_h": R,
                "orientation": res.get("orientation", "parallel"),
                "sigma_d_lower": res["lower"]["value"],
                "sigma_d_upper": res["upper"]["value"],
                "sigma_scan": res["sigma_scan"],
                "maxwell_kc": res["maxwell_kc"],
                "maxwell_relaxed": MAXWELL_RELAXED.get(R),
                "whole_scan": _whole_scan(res),
                "motions": [(r["sigma_e"], r["motion"]) for r in res["runs"]],
            }
        )
    fig = plot_thresholds(rows, stability=stability, bloch=BLOCH)
    write_figure(fig, RESULTS / "fronts.png")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radii", type=float, nargs="+", default=list(RADII))
    ap.add_argument(
        "--convergence",
        type=float,
        nargs="*",
        default=[40.0, 200.0],
        help="radii whose depinning stresses are recomputed at finer settings",
    )
    ap.add_argument("--sigma-max", type=float, default=max(SCAN), help="end of the scan")
    ap.add_argument("--orientation", default="parallel", choices=ORIENTATIONS)
    ap.add_argument("--append", action="store_true", help="add to results/fronts.json")
    ap.add_argument("--figure", action="store_true", help="only rewrite fronts.txt and fronts.png")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    for name in ("gsh_pypde.workflows.continuation", "gsh_pypde.solvers", "pde"):
        logging.getLogger(name).setLevel(logging.WARNING)
    RESULTS.mkdir(exist_ok=True)
    stored = RESULTS / "fronts.json"
    keep = (args.append or args.figure) and stored.exists()
    results: dict = json.loads(stored.read_text()) if keep else {}
    if args.figure:
        for res in results.values():  # the notes of missing thresholds, as the module words them
            runs = [SimpleNamespace(**r) for r in res["runs"]]
            for side in ("lower", "upper"):
                if res[side]["value"] is None:
                    res[side]["note"] = _no_edge(runs, side)
        stored.write_text(json.dumps(results, indent=1, default=float))
        (RESULTS / "fronts.txt").write_text(table(results))
        figure(results)
        return
    for R in args.radii:
        key = ("flat" if R == 0 else f"{R:g}") + (
            "" if args.orientation == "parallel" else f" {args.orientation}"
        )
        scan = [s for s in SCAN if s <= args.sigma_max]
        results[key] = thresholds(R, scan, orientation=args.orientation)
        if R in args.convergence:
            results[key]["convergence"] = convergence(R, results[key], args.orientation)
        stored.write_text(json.dumps(results, indent=1, default=float))
        (RESULTS / "fronts.txt").write_text(table(results))
        print(table(results), flush=True)
    figure(results)


if __name__ == "__main__":
    main()
