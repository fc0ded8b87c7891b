"""Command line interface: ``gsh-pypde params | run | sweep | scan | demo | explore``.

All argparse code of the package is here. The contract of every command:

* bad input (a value out of range, a flag that does not apply to the geometry or
  command, an unusable output path): one line on stderr naming the problem, exit 2;
* a run that blows up: exit 1, its last good state kept and the summary saying what
  to change;
* SIGINT / SIGTERM: the run stops at its next step and writes its current state; one
  line says how to resume; exit 130 / 143;
* ``--max-wall SECONDS`` passed: the same, with status "time limit", exit 3;
* otherwise exit 0.

Messages go through :mod:`logging` (the package logs to ``gsh_pypde.*`` loggers); this
module configures the handler: INFO and above on stderr, WARNING and above with
``--quiet``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from . import theory
from .parameters import DEFAULT_SCENE, SCENE_KEYS, GSHParameters, params_from_scene
from .tools.io import CannotWriteError, is_write_error, jsonable

__all__ = ["add_scene_arguments", "build_parser", "main", "scene_from_args"]

EXIT_USAGE = 2

_logger = logging.getLogger("gsh_pypde.cli")


class UsageError(Exception):
    """Bad command line input (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: error: {message}")


def _float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return x


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def _configure_logging(quiet: bool) -> None:
    """Messages of the package on stderr, one line each."""
    log = logging.getLogger("gsh_pypde")
    for h in list(log.handlers):
        if getattr(h, "_gsh_cli", False):
            log.removeHandler(h)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    handler._gsh_cli = True  # type: ignore[attr-defined]
    log.addHandler(handler)
    log.setLevel(logging.WARNING if quiet else logging.INFO)
    log.propagate = False


# ---------------------------------------------------------------------- scene flags
_MATERIAL_FLAGS = {
    "eta": "--eta",
    "E_film": "--E-film",
    "E_substrate": "--E-substrate",
    "sigma_e": "--sigma-e",
    "c1": "--c1",
}
_CURVATURE_FLAGS = {
    "kappa": "--kappa",
    "R_over_h": "--R-over-h",
    "radius": "--radius",
    "thickness": "--thickness",
}


def add_scene_arguments(parser: argparse.ArgumentParser, *, raw: bool = False) -> None:
    """Flags that describe a scene; ``raw`` adds the raw coefficients."""
    g = parser.add_argument_group("material (give --eta or --E-film and --E-substrate)")
    g.add_argument("--eta", type=_float, help="moduli ratio 3 E_s / E_f, 0 < eta < 3")
    g.add_argument("--E-film", dest="E_film", type=_float, help="film Young modulus (> 0)")
    g.add_argument(
        "--E-substrate", dest="E_substrate", type=_float, help="substrate modulus (< E_film)"
    )
    g.add_argument("--nu", type=_float, help="Poisson ratio, -1 < nu <= 0.5 (default 0.5)")
    g.add_argument("--sigma-e", dest="sigma_e", type=_float, help="excess stress, >= -1")
    g.add_argument("--c1", type=_float, help="cubic stretching constant (default 0.0188)")
    g = parser.add_argument_group(
        "geometry (one of --kappa, --R-over-h, --radius with --thickness; none: planar)"
    )
    g.add_argument("--kappa", type=_float, help="curvature h / R, 0 <= kappa < 1")
    g.add_argument("--R-over-h", dest="R_over_h", type=_float, help="radius over thickness")
    g.add_argument("--radius", type=_float, help="substrate radius (units of --thickness)")
    g.add_argument("--thickness", type=_float, help="film thickness h (> 0)")
    if raw:
        g = parser.add_argument_group("raw coefficients (instead of material constants)")
        for name in ("gamma0", "a", "b", "c", "Gamma1", "Gamma2", "gamma2"):
            g.add_argument(f"--{name}", type=_float, help=f"GSH coefficient {name}")


def scene_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The scene dict given on the command line (empty: the built-in default)."""
    return {k: getattr(args, k) for k in SCENE_KEYS if getattr(args, k, None) is not None}


def _params(scene: dict[str, Any]) -> tuple[GSHParameters, list[str]]:
    """Parameters and the warnings raised while building them."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        params = params_from_scene(scene)
    return params, [str(w.message) for w in caught]


# ---------------------------------------------------------------------- params
def _fmt(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.6g}"
    return str(x)


def format_params(params: GSHParameters) -> str:
    """Human-readable table of a scene's coefficients and predictions.

    Predictions of a scene outside the closed forms' range (:attr:`GSHParameters.regime`)
    are marked as such, with the reasons.
    """
    d = params.to_dict()
    out_of_range = bool(params.regime)
    mark = "  [OUTSIDE ITS RANGE, see regime]" if out_of_range else ""
    if params.eta is not None:
        geom = "planar" if not params.kappa else f"sphere R/h = {1 / params.kappa:.6g}"
        lines = [
            f"scene      eta = {_fmt(params.eta)}  nu = {_fmt(params.nu)}  {geom}  "
            f"Sigma_e = {_fmt(params.sigma_e)}  c1 = {_fmt(params.c1)}"
        ]
    else:
        geom = "planar" if params.radius is None else f"sphere R/h = {params.radius:.6g}"
        lines = [f"scene      raw coefficients, {geom}"]
    lines.append(
        "GSH        "
        + "  ".join(f"{k} = {_fmt(d[k])}" for k in ("gamma0", "gamma2", "a", "b", "c"))
    )
    lines.append("           " + "  ".join(f"{k} = {_fmt(d[k])}" for k in ("Gamma1", "Gamma2")))
    lines.append(
        f"normal     A = {_fmt(d['A'])}  B = {_fmt(d['B'])}  u* = {_fmt(d['u_star'])}"
        f"  (1 - A = {_fmt(1 - d['A'])})"
    )
    lines.append(f"wavelength lambda = {_fmt(d['wavelength'])} h  (k_c = {_fmt(d['k_c'])})")
    phase = f"phase      {d['phase']} ({d['phase_method']})"
    if "normal form" not in str(d["phase_method"]):  # else it is the same criterion
        phase += f"   {d['phase_normal_form']} (normal form, SI Eq. 75)"
    lines.append(phase + mark)
    nf = params.normal_form
    stable = theory.stable_patterns(nf.A, nf.B)
    lines.append(f"stable     {', '.join(stable) or '-'}{mark}")
    if params.kappa and params.c1:
        b = theory.boundaries_eq3(params.kappa, params.c1)
        lines.append(
            f"boundaries Sigma_e: hexagons from {_fmt(b['hexagon_onset'])}, "
            f"bistable from {_fmt(b['hexagon_bistable'])}, labyrinths from "
            f"{_fmt(b['bistable_labyrinth'])} (Eq. 3)"
        )
    if d["critical_stress"] is not None:
        lines.append(
            f"stress     sigma_c = {_fmt(d['critical_stress'])} (units of the moduli, "
            "compressive < 0)"
        )
    if d["validity"] is not None:
        ok = "ok" if d["validity_ok"] else "UNRELIABLE"
        lines.append(
            f"validity   12(1+nu) kappa^2 eta^(-4/3) = {_fmt(d['validity'])} ({ok}; "
            f"onset gamma0 corrected = {_fmt(d['gamma0_onset_corrected'])})"
        )
    for note in params.regime:
        lines.append(f"regime     outside the closed forms' range: {note}")
    return "\n".join(lines)


def cmd_params(args: argparse.Namespace) -> int:
    params, warns = _params(scene_from_args(args))
    if args.json:
        out = params.to_dict()
        out["warnings"] = warns
        print(json.dumps(jsonable(out), indent=2))
        return 0
    if not scene_from_args(args):
        print("default scene: " + ", ".join(f"{k} = {v:g}" for k, v in DEFAULT_SCENE.items()))
    print(format_params(params))
    for w in warns:
        print(f"warning: {w}", file=sys.stderr)
    return 0


def _add_params_arguments(p: argparse.ArgumentParser) -> None:
    add_scene_arguments(p, raw=True)
    p.add_argument("--json", action="store_true", help="print one JSON object")


# ---------------------------------------------------------------------- run
#: flags of ``run`` that set resolution, and the geometries they apply to
_RESOLUTION_FLAGS = {
    "size": ("--size", ("planar", "spherical-sym")),
    "n": ("--n", ("planar", "spherical-sym")),
    "lmax": ("--lmax", ("sphere",)),
    "R1": ("--R1", ("torus", "torus-mesh")),
    "R2": ("--R2", ("torus", "torus-mesh")),
    "axes": ("--axes", ("ellipsoid",)),
    "capsule_radius": ("--capsule-radius", ("capsule",)),
    "capsule_length": ("--capsule-length", ("capsule",)),
    "vertices_per_wavelength": (
        "--vertices-per-wavelength",
        ("ellipsoid", "capsule", "torus-mesh"),
    ),
    "mesh": ("--mesh", ("mesh",)),
    "scale": ("--scale", ("mesh",)),
}

#: geometries whose curvature comes from the surface (no --kappa, --R-over-h, --radius)
_SURFACE_GEOMETRIES = ("torus", "ellipsoid", "capsule", "torus-mesh", "mesh")


def _add_output_arguments(
    g: argparse._ArgumentGroup, default: str, *, resumable: bool = True
) -> None:
    g.add_argument("--out", help=f"output directory (default: {default})")
    g.add_argument(
        "--max-wall",
        dest="max_wall",
        type=_float,
        metavar="SECONDS",
        help="stop cleanly after this much wall time ("
        + ("resumable; " if resumable else "keeps what was computed; ")
        + "exit 3)",
    )
    g.add_argument("--json", action="store_true", help="print the result as JSON")
    g.add_argument("--quiet", action="store_true", help="only warnings and errors")


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scene_file", nargs="?", help="TOML scene file (flags given as well override it)"
    )
    add_scene_arguments(p, raw=True)
    g = p.add_argument_group("simulation")
    g.add_argument(
        "--geometry",
        choices=("planar", "sphere", "torus", "spherical-sym", *_SURFACE_GEOMETRIES[1:]),
        help="planar periodic patch (default), the surface of a sphere, a torus (--R1, "
        "--R2; default Fig. S2 coefficients), py-pde's SphericalSymGrid (u(r) in a ball), "
        "or a triangle mesh: an ellipsoid (--axes), a capsule (--capsule-radius, "
        "--capsule-length), the torus as a mesh, or a closed mesh from a file (--mesh)",
    )
    g.add_argument("--R1", type=_float, help="torus major radius in units of h (default 80)")
    g.add_argument("--R2", type=_float, help="torus minor radius in units of h (default 16)")
    g.add_argument(
        "--axes",
        type=_float,
        nargs=3,
        metavar=("A", "B", "C"),
        help="ellipsoid semi-axes along x, y, z in units of h (default 24 24 48)",
    )
    g.add_argument(
        "--capsule-radius", dest="capsule_radius", type=_float, help="capsule radius (20 h)"
    )
    g.add_argument(
        "--capsule-length",
        dest="capsule_length",
        type=_float,
        help="capsule cylinder length (60 h)",
    )
    g.add_argument(
        "--vertices-per-wavelength",
        dest="vertices_per_wavelength",
        type=_float,
        metavar="V",
        help="mesh resolution of the shapes, >= 6 (default 8; draft 6, high 12)",
    )
    g.add_argument("--mesh", metavar="FILE", help="closed triangle mesh (OBJ, STL, PLY, ...)")
    g.add_argument("--scale", type=_float, help="mesh length unit in units of h (default 1)")
    g.add_argument(
        "--local-b",
        dest="local_b",
        action="store_true",
        help="torus and meshes: b from SI Eq. 33c at every point (default: the scene's b)",
    )
    g.add_argument("--size", type=_float, help="patch side (planar) / ball radius (spherical-sym)")
    g.add_argument(
        "--n", type=_int, help="points per side / radial points (default 8 per wavelength)"
    )
    g.add_argument("--lmax", type=_int, help="spherical harmonic degree (sphere)")
    g.add_argument(
        "--t-end", dest="t_end", type=_float, help="simulated time (default 2000; torus 20000)"
    )
    step = g.add_mutually_exclusive_group()
    step.add_argument("--tolerance", type=_float, help="adaptive error tolerance (default 1e-4)")
    step.add_argument("--dt", type=_float, help="fixed time step instead of --tolerance")
    g.add_argument("--seed", type=_int, help="seed of the random initial state (default 0)")
    g.add_argument("--noise", type=_float, help="initial noise std in units of h (default 0.1)")
    g.add_argument(
        "--accuracy",
        choices=("draft", "standard", "high"),
        help="preset for resolution, tolerance and stepper (default standard); explicit "
        "flags override it",
    )
    g.add_argument(
        "--scheme",
        choices=("etdrk2", "etdrk4", "imex-ars222"),
        help="time stepper (default etdrk4; imex-ars222 on meshes)",
    )
    g.add_argument("--dealias", choices=("none", "3/2", "2"), help="dealiasing rule")
    g.add_argument("--threads", type=_int, help="threads of the FFTs / SHTs (default 1)")
    g.add_argument(
        "--no-steady", action="store_true", help="run to --t-end even once the energy is steady"
    )
    g.add_argument(
        "--checkpoint-every",
        dest="checkpoint_every",
        type=_float,
        metavar="SECONDS",
        help="also checkpoint after this much wall time (default 180)",
    )
    _add_output_arguments(g, "runs/<geometry>-<hash of the settings>")
    v = p.add_argument_group("pictures while it runs")
    v.add_argument(
        "--live",
        action="store_true",
        help="show the field, U and the energy in a window as the pattern forms (needs a "
        "graphical display; without one the run goes on and says so)",
    )
    v.add_argument(
        "--movie",
        nargs="?",
        const="",
        metavar="PATH",
        help="write a movie of the pattern forming: .mp4 (needs the movie extra) or .gif "
        "(default OUT/movie.mp4)",
    )
    v.add_argument(
        "--movie-frames",
        dest="movie_frames",
        type=_int,
        metavar="N",
        help="movie frames at the simulated times k t_end / N, k = 0..N (default 60; with --movie)",
    )
    v.add_argument("--fps", type=_float, help="movie frames per second (default 10; with --movie)")


#: Frames of the live view over a whole run.
LIVE_FRAMES = 80


def _picture_trackers(args: argparse.Namespace, config: Any, out: str) -> tuple[list, Any]:
    """Tracker factories of --live and --movie, and the live window (or None)."""
    from functools import partial
    from pathlib import Path

    from .live import LiveView, MovieFile, WindowDisplay, movie_view
    from .trackers import AnchoredInterrupts

    t_end = config.end_time
    factories: list[Any] = []
    window = None
    if args.movie is None:
        flags = (("--movie-frames", args.movie_frames), ("--fps", args.fps))
        given = [f for f, v in flags if v is not None]
        if given:
            raise UsageError(
                f"gsh-pypde run: error: {given[0]} applies only with --movie (a movie file)"
            )
    else:
        args.movie_frames = 60 if args.movie_frames is None else args.movie_frames
        args.fps = 10.0 if args.fps is None else args.fps
        if args.movie_frames < 1:
            raise UsageError(
                f"gsh-pypde run: error: --movie-frames {args.movie_frames} is out of range "
                "(allowed: >= 1)"
            )
        # check the file name and the writer before the run
        movie = MovieFile(args.movie or Path(out) / "movie.mp4", fps=args.fps)
        factories.append(partial(movie_view, movie=movie, t_end=t_end, frames=args.movie_frames))
    if args.live:
        window = WindowDisplay()  # says why when no window can open
    if window is not None and window.available:
        interval = AnchoredInterrupts(t_end / LIVE_FRAMES)
        factories.append(partial(LiveView, interrupts=interval, display=window, t_span=t_end))
    return factories, window


def _check_resolution_flags(command: str, given: dict[str, Any]) -> None:
    """--size and --lmax of sweep and scan: each applies to one geometry only."""
    geometry = given.get("geometry", "planar")
    for dest, flag, allowed in (("size", "--size", "planar"), ("lmax", "--lmax", "sphere")):
        if dest in given and geometry != allowed:
            raise UsageError(
                f"gsh-pypde {command}: error: {flag} does not apply to --geometry {geometry} "
                f"(it is for {allowed})"
            )


def _check_run_flags(args: argparse.Namespace, geometry: str) -> None:
    """Flags that do not apply to the geometry are errors (exit 2, one line)."""
    for dest, (flag, geometries) in _RESOLUTION_FLAGS.items():
        if getattr(args, dest, None) is not None and geometry not in geometries:
            raise UsageError(
                f"gsh-pypde run: error: {flag} does not apply to --geometry {geometry} "
                f"(it is for {', '.join(geometries)})"
            )
    if geometry in _SURFACE_GEOMETRIES:
        given = [f for d, f in _CURVATURE_FLAGS.items() if getattr(args, d, None) is not None]
        if given:
            where = "--R1 and --R2" if geometry in ("torus", "torus-mesh") else "the shape"
            verb = "does" if len(given) == 1 else "do"
            raise UsageError(
                f"gsh-pypde run: error: {', '.join(given)} {verb} not apply to --geometry "
                f"{geometry} (its curvature comes from {where})"
            )
    elif getattr(args, "local_b", False):
        raise UsageError(
            f"gsh-pypde run: error: --local-b does not apply to --geometry {geometry} (it is "
            f"for {', '.join(_SURFACE_GEOMETRIES)})"
        )


def _config_from_args(args: argparse.Namespace):
    from .workflows.run import RunConfig, load_scene_file

    settings: dict[str, Any] = load_scene_file(args.scene_file) if args.scene_file else {}
    scene = dict(settings.pop("scene", {}))
    scene.update(scene_from_args(args))
    settings["scene"] = scene
    keys = (
        "geometry",
        "size",
        "n",
        "lmax",
        "R1",
        "R2",
        *("axes", "capsule_radius", "capsule_length", "vertices_per_wavelength"),
        *("mesh", "scale"),
        "t_end",
        "tolerance",
        "dt",
        "seed",
        "noise",
        "scheme",
        "dealias",
        "accuracy",
        "max_wall",
        "threads",
        "checkpoint_every",
    )
    for key in keys:
        if getattr(args, key, None) is not None:
            settings[key] = getattr(args, key)
    if args.dt is not None:
        settings.pop("tolerance", None)
    if args.no_steady:
        settings["steady_rtol"] = 0.0
    if args.local_b:
        settings["local_b"] = True
    _check_run_flags(args, settings.get("geometry", "planar"))
    try:
        return RunConfig(**settings)
    except TypeError as err:  # wrong types from a scene file
        raise ValueError(str(err)) from None


def _report_stop(result: Any, what: str) -> None:
    """One line saying how a stopped run or workflow resumes."""
    if result.status in ("interrupted", "terminated", "time limit"):
        print(
            f"{what} stopped ({result.status}); run the same command again to resume",
            file=sys.stderr,
        )


def cmd_run(args: argparse.Namespace) -> int:
    from .workflows.run import default_out, run_scene

    config = _config_from_args(args)
    out = args.out if args.out is not None else str(default_out(config))
    if args.out is None:
        _logger.info("output directory: %s", out)
    factories, window = _picture_trackers(args, config, out)
    result = run_scene(
        config,
        out,
        progress=not args.quiet and not args.json and sys.stderr.isatty(),
        create_parents=args.out is None,
        trackers=factories,
    )
    s = result.summary
    if args.json:
        print(json.dumps(s, indent=2))
    elif not args.quiet:
        morph = s.get("morphology", {})
        label = morph.get("description") or morph.get("label")
        print(
            f"{s['status']}: t = {s['t_end']:.6g} of {s['t_target']:.6g}, "
            f"steps = {s['steps'] or 0}, "
            f"wall {s['wall_time_s']:.3g} s, energy = {s['energy']:.6g}, "
            f"amplitude U = {s['amplitude']:.4g} h (u_min {s['u_min']:.4g}, "
            f"u_max {s['u_max']:.4g})" + (f", morphology {label}" if label else "")
        )
        if s["solver"].get("transforms"):
            print(f"transforms: {s['solver']['transforms']}")
        files = s.get("files") or {}
        print(f"files in {out}/: " + " ".join(v for k, v in files.items() if k != "checkpoint"))
        for tracker in factories:
            movie = getattr(tracker, "keywords", {}).get("movie")
            if movie is not None:
                print(f"movie: {movie.path} ({movie.frames} frames)")
    _report_stop(result, "the run")
    if window is not None:
        window.wait()
    return result.exit_code


# ---------------------------------------------------------------------- sweep
def _add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scene")
    g.add_argument("--eta", type=_float, help="moduli ratio 3 E_s / E_f (default 0.328)")
    g.add_argument("--nu", type=_float, help="Poisson ratio (default 0.5)")
    g.add_argument("--c1", type=_float, help="cubic stretching constant (default 0.0188)")
    g.add_argument("--R-over-h", dest="R_over_h", type=_float, help="radius / thickness (40)")
    g = p.add_argument_group("sweep")
    g.add_argument(
        "--up",
        type=_float,
        nargs="+",
        metavar="S",
        help="Sigma_e values going up (default: across both Eq. 3 lines of the scene)",
    )
    g.add_argument(
        "--down",
        type=_float,
        nargs="+",
        metavar="S",
        help="Sigma_e values going down (default: the same lines, downwards); a branch "
        "not given keeps its default",
    )
    g.add_argument("--geometry", choices=("planar", "sphere"), help="default planar")
    g.add_argument("--size", type=_float, help="planar patch side in units of h (planar)")
    g.add_argument("--lmax", type=_int, help="spherical harmonic degree (sphere)")
    g.add_argument("--t-relax", dest="t_relax", type=_float, help="max relaxation per value")
    g.add_argument("--t-min", dest="t_min", type=_float, help="min relaxation per value")
    g.add_argument("--kick", type=_float, help="noise added before each value (h)")
    g.add_argument(
        "--down-start",
        dest="down_start",
        choices=("labyrinth", "continue"),
        help="start the down branch from labyrinths (default) or from the up branch",
    )
    g.add_argument("--tolerance", type=_float, help="solver tolerance (default 1e-4)")
    g.add_argument("--seed", type=_int, help="random seed")
    _add_output_arguments(g, "runs/sweep-R<R/h>")


def cmd_sweep(args: argparse.Namespace) -> int:
    from .workflows.sweeps import SweepSpec, sweep

    keys = (
        "eta",
        "nu",
        "c1",
        "R_over_h",
        "geometry",
        "size",
        "lmax",
        "t_relax",
        "t_min",
        "kick",
        "down_start",
        "tolerance",
        "seed",
    )
    kw: dict[str, Any] = {k: getattr(args, k) for k in keys if getattr(args, k) is not None}
    if args.up is not None:
        kw["sigma_up"] = args.up
    if args.down is not None:
        kw["sigma_down"] = args.down
    _check_resolution_flags("sweep", kw)
    spec = SweepSpec(**kw)
    out = args.out or f"runs/sweep-R{spec.R_over_h:g}"
    result = sweep(
        spec, out, progress=not args.quiet, max_wall=args.max_wall, create_parents=not args.out
    )
    if args.json:
        print(
            json.dumps(
                jsonable(
                    {"status": result.status, "rows": result.rows, "thresholds": result.thresholds}
                ),
                indent=2,
            )
        )
    elif not args.quiet:
        print(
            f"sweep at R/h = {spec.R_over_h:g} ({result.status}): files in {out}/ "
            "(sweep.csv, bifurcation.png, summary.json)"
        )
        for key, th in result.thresholds.items():
            between = th["between"]
            where = (
                "not seen"
                if between is None
                else (
                    f"between Sigma_e = {between[0]:.4g} and {between[1]:.4g} "
                    f"({th['labels'][0]} -> {th['labels'][1]})"
                )
            )
            print(f"  {key:<28} {where:<58} analytic (Eq. 3) {th['analytic']:.4g}")
    _report_stop(result, "the sweep")
    return result.exit_code


# ---------------------------------------------------------------------- scan
def _list(values: Sequence[float]) -> str:
    return " ".join(f"{x:g}" for x in values)


def _add_scan_arguments(p: argparse.ArgumentParser) -> None:
    from .workflows.scans import PATCH_WAVELENGTHS, SCAN_GEOMETRIES, default_spec

    d = default_spec()
    g = p.add_argument_group("points (the product eta x R/h x Sigma_e)")
    g.add_argument(
        "--R-over-h",
        dest="R_over_h",
        type=_float,
        nargs="+",
        metavar="R",
        help=f"radii over thickness, > 1 (default {_list(d.R_over_h)})",
    )
    g.add_argument(
        "--sigma-e",
        dest="sigma_e",
        type=_float,
        nargs="+",
        metavar="S",
        help=f"excess stresses (default {_list(d.sigma_e)})",
    )
    g.add_argument(
        "--eta", type=_float, nargs="+", metavar="ETA", help="moduli ratios (default 0.328)"
    )
    g.add_argument("--nu", type=_float, help=f"Poisson ratio (default {d.nu:g})")
    g.add_argument("--c1", type=_float, help=f"cubic stretching constant (default {d.c1:g})")
    g = p.add_argument_group("simulation")
    g.add_argument(
        "--geometry",
        choices=SCAN_GEOMETRIES,
        help="planar patch with curvature-derived coefficients (default) or sphere",
    )
    g.add_argument(
        "--size",
        type=_float,
        help=f"planar patch side in h (default {PATCH_WAVELENGTHS:g} wavelengths)",
    )
    g.add_argument("--lmax", type=_int, help="sphere degree (default from k_c R)")
    g.add_argument("--t-end", dest="t_end", type=_float, help=f"default {d.t_end:g}")
    g.add_argument("--tolerance", type=_float, help=f"solver tolerance (default {d.tolerance:g})")
    g.add_argument("--seed", type=_int, help="base seed; point i uses seed + i (default 0)")
    g = p.add_argument_group("execution and output")
    g.add_argument(
        "--workers", type=_int, help="local worker processes (default: one per CPU; 0, 1: serial)"
    )
    g.add_argument("--dask", metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS instead")
    _add_output_arguments(g, "runs/scan")


def cmd_scan(args: argparse.Namespace) -> int:
    """``gsh-pypde scan``: 0 if every point ran, 1 if some failed (ValueError: bad input)."""
    from .workflows.executors import make_executor
    from .workflows.scans import CSV, FIELDS, JOURNAL, PNG, default_spec, format_table, scan

    keys = (
        "R_over_h",
        "sigma_e",
        "eta",
        "nu",
        "c1",
        "geometry",
        "size",
        "lmax",
        "t_end",
        "tolerance",
        "seed",
    )
    changes = {k: getattr(args, k) for k in keys if getattr(args, k, None) is not None}
    _check_resolution_flags("scan", changes)
    spec = dataclasses.replace(default_spec(), **changes)
    out = args.out or "runs/scan"
    try:
        executor = make_executor(dask=args.dask, workers=args.workers)
    except ImportError as err:  # --dask without the extra: a usage error, one line
        raise ValueError(f"--dask: {err}") from None
    with executor:
        result = scan(
            spec,
            out,
            executor=executor,
            progress=not args.quiet,
            max_wall=args.max_wall,
            create_parents=not args.out,
        )
    if args.json:
        print(json.dumps(jsonable([r.to_dict() for r in result.rows]), indent=2))
    elif not args.quiet:
        print(format_table(result.rows))
        print(
            f"{len(result.rows)} of {result.total} points done, {result.n_failed} failed "
            f"({result.status}); files in {out}/: {CSV} {JOURNAL} {PNG} {FIELDS}/"
        )
    _report_stop(result, "the scan")
    return result.exit_code


# ---------------------------------------------------------------------- demo
def _add_demo_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="gsh-demo", help="output directory (default gsh-demo)")
    p.add_argument(
        "--max-wall",
        dest="max_wall",
        type=_float,
        metavar="SECONDS",
        help="stop cleanly after this much wall time (resumable; exit 3)",
    )
    p.add_argument("--quiet", action="store_true", help="only warnings and errors")


def cmd_demo(args: argparse.Namespace) -> int:
    """A sphere R/h = 40 (eta 0.328, Sigma_e 1) from noise to hexagons, with a figure."""
    from .workflows.run import RunConfig, run_scene

    _logger.info("demo: a stiff film on a sphere R/h = 40, eta = 3 E_s/E_f = 0.328, Sigma_e = 1")
    config = RunConfig(geometry="sphere", t_end=3000.0, max_wall=args.max_wall)
    result = run_scene(
        config, args.out, progress=sys.stderr.isatty() and not args.quiet, create_parents=False
    )
    s = result.summary
    morph = s.get("morphology", {})
    print(
        f"{s['status']}: t = {s['t_end']:.6g} in {s['wall_time_s']:.3g} s; "
        f"morphology {morph.get('label')} with {morph.get('n_dimples')} inward dimples "
        f"(predicted: {s['parameters']['phase']}); U = {s['amplitude']:.3g} h, "
        f"u_min = {s['u_min']:.3g}, u_max = {s['u_max']:.3g}"
    )
    print(f"figure: {args.out}/field.png (red inward, blue outward); data in {args.out}/")
    _report_stop(result, "the demo")
    return result.exit_code


# ---------------------------------------------------------------------- explore
def _add_explore_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=_int, help="port (default: a free one)")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    p.add_argument("--quiet", action="store_true", help="only warnings and errors")


def cmd_explore(args: argparse.Namespace) -> int:
    """The explorer as a local web app (Voila), until Ctrl-C."""
    import importlib.util

    missing = [m for m in ("ipywidgets", "voila") if importlib.util.find_spec(m) is None]
    if missing:
        raise ValueError(
            f"the explorer needs {', '.join(missing)}: install the notebook extra "
            '(pip install ".[notebook]")'
        )
    from .explore.server import serve

    serve(args.host, args.port, open_browser=args.open)  # logs the address
    return 0


# ---------------------------------------------------------------------- continue
def _add_continue_arguments(p: argparse.ArgumentParser) -> None:
    add_scene_arguments(p)
    g = p.add_argument_group("continuation")
    g.add_argument(
        "--from",
        dest="start",
        nargs="+",
        action="extend",
        metavar="hexagons|stripes|FILE",
        help="starting states: ideal hexagons and/or stripes on the cell, or stored fields "
        "(field.h5 of a run, a state of a previous continuation); default both patterns",
    )
    rng = g.add_mutually_exclusive_group()
    rng.add_argument(
        "--sigma-e-range",
        dest="sigma_range",
        type=_float,
        nargs=2,
        metavar=("LO", "HI"),
        help="continue in Sigma_e over LO..HI (default: from the closed forms)",
    )
    rng.add_argument(
        "--R-over-h-range",
        dest="R_range",
        type=_float,
        nargs=2,
        metavar=("LO", "HI"),
        help="continue in R/h over LO..HI instead (Sigma_e fixed by --sigma-e)",
    )
    g.add_argument(
        "--cell",
        help="domain: MxN hexagon cells (default 1x1; larger cells admit more "
        "perturbations) or 'stripe' (one wavelength on a line)",
    )
    g.add_argument("--ppw", type=_float, help="points per wavelength, >= 4 (default 8)")
    g.add_argument(
        "--ds-max", dest="ds_max", type=_float, help="largest arclength step (default: range/30)"
    )
    g.add_argument(
        "--max-steps",
        dest="max_steps",
        type=_int,
        help="steps per direction and branch (default 300)",
    )
    g.add_argument("--nev", type=_int, help="eigenvalues per point (default 6)")
    g.add_argument(
        "--no-locate", action="store_true", help="do not locate special points by bisection"
    )
    _add_output_arguments(g, "runs/continue-R<R/h>-<hash of the settings>", resumable=False)


def _continue_spec(args: argparse.Namespace):
    from .workflows.continuation import ContinuationSpec

    for flag, dest in (("--ppw", "ppw"), ("--ds-max", "ds_max")):
        value = getattr(args, dest)
        if value is not None and value <= 0:
            raise ValueError(f"{flag} = {value:g} is out of range (allowed: {flag} > 0)")
    for flag, dest in (("--max-steps", "max_steps"), ("--nev", "nev")):
        value = getattr(args, dest)
        if value is not None and value < 1:
            raise ValueError(f"{flag} = {value} is out of range (allowed: integer >= 1)")
    if args.ppw is not None and args.ppw < 4:
        raise ValueError(f"--ppw = {args.ppw:g} is out of range (allowed: --ppw >= 4)")
    kw: dict[str, Any] = {"scene": scene_from_args(args)}
    for flag, dest in (("--sigma-e-range", "sigma_range"), ("--R-over-h-range", "R_range")):
        value = getattr(args, dest)
        if value is not None:
            if not value[0] < value[1]:
                raise ValueError(f"{flag} LO HI needs LO < HI, got {value[0]:g} {value[1]:g}")
            kw["p_range"] = tuple(value)
            kw["parameter"] = "sigma_e" if dest == "sigma_range" else "R_over_h"
    if args.start:
        kw["start"] = tuple(args.start)
    for key in ("cell", "ppw", "ds_max", "max_steps", "nev"):
        if getattr(args, key) is not None:
            kw[key] = getattr(args, key)
    kw["locate"] = not args.no_locate
    return ContinuationSpec(**kw)


def cmd_continue(args: argparse.Namespace) -> int:
    """``gsh-pypde continue``: branches, stability, special points, a Fig. 4 diagram."""
    from .workflows.continuation import default_out, format_result, run_continuation, summary

    spec = _continue_spec(args)
    params, warns = _params(spec.scene)
    for w in warns:
        _logger.warning("warning: %s", w)
    out = args.out or default_out(spec)
    if args.out is None:
        _logger.info("output directory: %s", out)
    result = run_continuation(
        spec,
        out,
        progress=not args.quiet and not args.json and sys.stderr.isatty(),
        max_wall=args.max_wall,
    )
    if args.json:
        print(json.dumps(jsonable(summary(result)), indent=2))
    elif not args.quiet:
        print(format_result(result))  # the files written are logged
    if result.status in ("interrupted", "terminated", "time limit"):
        print(
            f"the continuation stopped ({result.status}); the branches computed so far are "
            "written (a continuation does not resume: run it again to recompute)",
            file=sys.stderr,
        )
    return result.exit_code


# ---------------------------------------------------------------------- parser
#: Sub-commands: name -> (help, function adding arguments, function running it).
COMMANDS: dict[
    str,
    tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]],
] = {
    "params": (
        "coefficients, normal form, predicted phase and wavelength of a scene",
        _add_params_arguments,
        cmd_params,
    ),
    "run": (
        "simulate a scene (planar patch, sphere, torus, mesh or SphericalSymGrid) and write files",
        _add_run_arguments,
        cmd_run,
    ),
    "sweep": (
        "quasi-static stress sweep up and down: the hysteresis loops of Fig. 4",
        _add_sweep_arguments,
        cmd_sweep,
    ),
    "scan": (
        "phase-diagram scan (Fig. 3) over R/h and Sigma_e, local processes or Dask, resumable",
        _add_scan_arguments,
        cmd_scan,
    ),
    "demo": (
        "simulate wrinkling on a sphere from noise to hexagons and write a figure",
        _add_demo_arguments,
        cmd_demo,
    ),
    "explore": (
        "the interactive explorer (sliders, live runs, stress ramps) as a local web app",
        _add_explore_arguments,
        cmd_explore,
    ),
    "continue": (
        "steady branches of hexagons and stripes by continuation, their stability and "
        "thresholds: the Fig. 4 diagram of the full GSH",
        _add_continue_arguments,
        cmd_continue,
    ),
}


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(
        prog="gsh-pypde",
        description="Generalized Swift-Hohenberg wrinkling of stiff films on curved "
        "soft substrates.",
    )
    parser.add_argument("--version", action="version", version=f"gsh-pypde {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (help_, add_args, run) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        add_args(p)
        p.set_defaults(_run=run)
    return parser


class _Terminated(Exception):
    """SIGTERM before a run's monitor took over the signals."""


def _stop_at_once(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt if signum == signal.SIGINT else _Terminated


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gsh-pypde`` console script; returns the exit status."""
    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    # from here on a signal ends the command with one line; a run's monitor takes the
    # signals over while it runs (it stops at the next step and checkpoints)
    previous = {sig: signal.signal(sig, _stop_at_once) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _main(argv)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _main(argv: Sequence[str] | None) -> int:
    from .workflows.monitor import EXIT_CODES

    parser = build_parser()
    args = None
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_USAGE
        _configure_logging(getattr(args, "quiet", False))
        return int(args._run(args) or 0)
    except UsageError as err:
        print(str(err), file=sys.stderr)
        return EXIT_USAGE
    except ValueError as err:
        print(f"gsh-pypde {getattr(args, 'command', '')}: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except (KeyboardInterrupt, _Terminated) as err:
        name = "Ctrl-C" if isinstance(err, KeyboardInterrupt) else "SIGTERM"
        when = "before the run started" + (", or a second Ctrl-C" if name == "Ctrl-C" else "")
        print(
            f"gsh-pypde: stopped at once by {name} ({when}): nothing saved since the last "
            "checkpoint; run the same command again to resume",
            file=sys.stderr,
        )
        return EXIT_CODES["interrupted" if name == "Ctrl-C" else "terminated"]
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0
    except OSError as err:  # a full disk, permissions: one line, exit 4
        if not is_write_error(err):
            raise
        what = str(err) if isinstance(err, CannotWriteError) else f"cannot write: {err}"
        print(f"gsh-pypde {getattr(args, 'command', '')}: error: {what}", file=sys.stderr)
        return EXIT_CODES["cannot write"]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
