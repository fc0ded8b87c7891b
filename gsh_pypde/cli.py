"""Command line interface: ``gsh-pypde params | run | sweep | scan | continue | demo |
presets | explore`` (``gsh-pypde --help`` lists every command).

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
import re
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from . import theory
from .parameters import DEFAULT_SCENE, SCENE_KEYS, GSHParameters, params_from_scene
from .tools.io import CannotWriteError, is_write_error, jsonable
from .tools.validation import OptionNotApplicable

__all__ = [
    "add_preset_argument",
    "add_scene_arguments",
    "build_parser",
    "main",
    "scene_from_args",
]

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


# ---------------------------------------------------------------------- presets
def add_preset_argument(parser: argparse.ArgumentParser, *, help: str | None = None) -> None:
    """``--preset NAME``: a named scene of :mod:`gsh_pypde.presets`."""
    parser.add_argument(
        "--preset",
        metavar="NAME",
        help=help
        or "start from a named scene (gsh-pypde presets lists them); flags given as "
        "well override its settings",
    )


def _preset_scene(args: argparse.Namespace) -> dict[str, Any]:
    """The scene of ``--preset`` with the scene flags given merged over it."""
    from .presets import apply_preset

    merged = apply_preset(args.preset, scene_from_args(args))
    return {k: v for k, v in merged.items() if k in SCENE_KEYS}


def _preset_line(name: str) -> str:
    from .presets import get_preset

    p = get_preset(name)
    return f"preset {p.name} ({p.settings['geometry']}; a run ends {p.expect}): {p.description}"


def _add_presets_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--json",
        action="store_true",
        help="print a JSON list of the presets (name, description, expect, what, checked, "
        "settings, short_settings)",
    )


def cmd_presets(args: argparse.Namespace) -> int:
    """``gsh-pypde presets``: one line per preset, or the JSON list."""
    from .presets import list_presets

    presets = list_presets()
    if args.json:
        print(json.dumps(jsonable([p.to_dict() for p in presets]), indent=2))
        return 0
    width = max(len(p.name) for p in presets)
    for p in presets:
        print(f"{p.name:<{width}}  {p.expect:<9}  {p.description}")
    return 0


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
    scene = _preset_scene(args) if args.preset else scene_from_args(args)
    params, warns = _params(scene)
    if args.json:
        out = params.to_dict()
        out["warnings"] = warns
        out["preset"] = args.preset
        print(json.dumps(jsonable(out), indent=2))
        return 0
    if args.preset:
        print(_preset_line(args.preset))
    elif not scene:
        print("default scene: " + ", ".join(f"{k} = {v:g}" for k, v in DEFAULT_SCENE.items()))
    print(format_params(params))
    for w in warns:
        print(f"warning: {w}", file=sys.stderr)
    return 0


def _add_params_arguments(p: argparse.ArgumentParser) -> None:
    add_scene_arguments(p, raw=True)
    add_preset_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


# ---------------------------------------------------------------------- geometry flags
def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


_OPTION_TYPES = {"length": "_float", "float": "_float", "int": "_int", "path": "str"}


def add_geometry_arguments(g: argparse._ArgumentGroup, geometries: Sequence[str]) -> None:
    """``--geometry`` and one flag per option of the registered geometries (generated
    from their options' dataclasses, :mod:`gsh_pypde.geometries`): every command that
    runs a geometry gets the same flags; which applies is decided by the geometry."""
    from .geometries import GEOMETRIES, all_options

    g.add_argument(
        "--geometry",
        choices=tuple(geometries),
        help="default planar; " + "; ".join(f"{n}: {GEOMETRIES[n].summary}" for n in geometries),
    )
    types = {"_float": _float, "_int": _int, "str": str}
    for name, (f, owners) in all_options().items():
        owners = [o for o in owners if o in geometries]
        if not owners:
            continue
        specs = [next(x for x in _fields(o) if x.name == name) for o in owners]
        counts = {s.metadata["count"] for s in specs}
        helps: dict[str, list[str]] = {}
        for o, s in zip(owners, specs, strict=True):
            helps.setdefault(s.metadata["help"], []).append(o)
        text = "; ".join(f"{', '.join(os_)}: {h}" for h, os_ in helps.items())
        kw: dict[str, Any] = {"dest": name, "help": text}
        kw["type"] = types[_OPTION_TYPES[f.metadata["kind"]]]
        if counts != {None}:
            kw["nargs"] = counts.pop() if len(counts) == 1 else "+"
        metavars = {s.metadata["metavar"] for s in specs}
        if kw.get("nargs") == "+":
            kw["metavar"] = "L"
        elif len(metavars) == 1 and None not in metavars:
            kw["metavar"] = metavars.pop()
        g.add_argument(_flag(name), **kw)


def _fields(geometry: str) -> tuple[dataclasses.Field, ...]:
    from .geometries import GEOMETRIES

    return dataclasses.fields(GEOMETRIES[geometry].Options)


def geometry_options_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The geometry options given on the command line (flag dest = option name)."""
    from .geometries import all_options

    return {k: getattr(args, k) for k in all_options() if getattr(args, k, None) is not None}


def _not_applicable(err: Any, command: str) -> str:
    """The one line for an option given to a geometry that does not have it."""
    return (
        f"gsh-pypde {command}: error: {_flag(err.name)} does not apply to --geometry "
        f"{err.geometry} ({err.where})"
    )


# ---------------------------------------------------------------------- run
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
    add_preset_argument(p)
    from .geometries import GEOMETRIES

    g = p.add_argument_group("surface and resolution (each flag applies to the geometries named)")
    add_geometry_arguments(g, list(GEOMETRIES))
    g.add_argument(
        "--local-b",
        dest="local_b",
        action="store_true",
        help="surfaces (torus, spheroid, meshes): b from SI Eq. 33c at every point "
        "(default: the scene's b for raw coefficients; a scene of material constants "
        "takes b, gamma0 and a from the local curvature anyway)",
    )
    g = p.add_argument_group("simulation")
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
        "--force",
        action="store_true",
        help="run a grid more than 4 times finer than the standard resolution (refused "
        "otherwise: it costs time and memory without changing the result)",
    )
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


def _config_from_args(args: argparse.Namespace):
    from .workflows.run import RunConfig, load_scene_file

    settings: dict[str, Any] = load_scene_file(args.scene_file) if args.scene_file else {}
    scene = dict(settings.pop("scene", {}))
    scene.update(scene_from_args(args))
    settings["scene"] = scene
    settings.update(geometry_options_from_args(args))
    keys = ("geometry", "t_end", "tolerance", "dt", "seed", "noise", "scheme", "dealias")
    for key in (*keys, "accuracy", "max_wall", "threads", "checkpoint_every"):
        if getattr(args, key, None) is not None:
            settings[key] = getattr(args, key)
    if args.dt is not None:
        settings.pop("tolerance", None)
    if args.no_steady:
        settings["steady_rtol"] = 0.0
    if args.local_b:
        settings["local_b"] = True
    if args.force:
        settings["force"] = True
    if args.preset is not None:
        from .presets import apply_preset

        settings = apply_preset(args.preset, settings)  # what is given wins
    return RunConfig(**settings)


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
    from .geometries import GEOMETRIES

    add_scene_arguments(p)
    add_preset_argument(
        p, help="sweep the material and surface of a named scene (its Sigma_e is what varies)"
    )
    g = p.add_argument_group("surface and resolution (each flag applies to the geometries named)")
    add_geometry_arguments(g, list(GEOMETRIES))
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
    _add_output_arguments(g, "runs/sweep-R<R/h> (runs/sweep-<geometry> without R/h)")


#: eta of a sweep whose scene gives no material (the paper's PDMS bilayer)
DEFAULT_ETA = DEFAULT_SCENE["eta"]


def _sweep_scene(args: argparse.Namespace, command: str) -> tuple[str, dict, dict]:
    """``(geometry, scene, geometry options)`` of a sweep from its flags and --preset
    (flags win); Sigma_e is what a sweep varies, so a preset's is dropped."""
    from .geometries import all_options

    scene = scene_from_args(args)
    if "sigma_e" in scene:
        raise UsageError(
            f"gsh-pypde {command}: error: --sigma-e does not apply: the {command} varies "
            "Sigma_e (give its values with --up / --down)"
        )
    geometry, options = args.geometry or "planar", geometry_options_from_args(args)
    if getattr(args, "preset", None):
        from .presets import apply_preset

        merged = apply_preset(args.preset, {**scene, **options, "geometry": args.geometry})
        geometry = merged.pop("geometry")
        scene = {k: merged[k] for k in SCENE_KEYS if k in merged and k != "sigma_e"}
        options = {k: merged[k] for k in all_options() if k in merged}
        raw = sorted({"gamma0", "a", "b", "c", "Gamma1", "Gamma2", "gamma2"} & set(scene))
        if raw:
            raise UsageError(
                f"gsh-pypde {command}: error: preset {args.preset} gives raw coefficients "
                f"({', '.join(raw)}): a {command} varies Sigma_e of a scene of material "
                "constants"
            )
    return geometry, scene, options


def _material_from_args(scene: dict[str, Any], geometry: str) -> dict:
    """eta, nu, c1 and R_over_h of a sweep from the run's scene keys (the moduli or
    eta; kappa, R/h or radius and thickness)."""
    from .geometries import get_geometry

    get_geometry(geometry).check_scene(scene)
    if not scene:
        return {}
    material = {} if {"eta", "E_film", "E_substrate"} & set(scene) else {"eta": DEFAULT_ETA}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # reported when the values run
        p = params_from_scene({**material, **scene, "sigma_e": 0.0})
    out = {"eta": p.eta, "nu": p.nu, "c1": p.c1}
    out = {k: v for k, v in out.items() if k in scene or k == "eta"}
    if any(k in scene for k in ("kappa", "R_over_h", "radius")):
        out["R_over_h"] = p.radius  # None: kappa 0, a flat film
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    from .geometries import get_geometry
    from .workflows.sweeps import SweepSpec, sweep

    geometry, scene, options = _sweep_scene(args, "sweep")
    kw: dict[str, Any] = _material_from_args(scene, geometry)
    if get_geometry(geometry).curvature == "surface":
        kw["R_over_h"] = None  # the curvature comes from the surface
    keys = ("t_relax", "t_min", "kick", "down_start", "tolerance", "seed")
    kw.update({k: getattr(args, k) for k in keys if getattr(args, k) is not None})
    kw["geometry"] = geometry
    kw["geometry_options"] = options
    if args.up is not None:
        kw["sigma_up"] = args.up
    if args.down is not None:
        kw["sigma_down"] = args.down
    spec = SweepSpec(**kw)
    name = f"R{spec.R_over_h:g}" if spec.R_over_h is not None else spec.geometry
    out = args.out or f"runs/sweep-{name}"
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
        where = f"R/h = {spec.R_over_h:g}" if spec.R_over_h is not None else "no R/h"
        print(
            f"sweep on {spec.geometry} at {where} ({result.status}): files in {out}/ "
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
            eq3 = "none" if th["analytic"] is None else f"{th['analytic']:.4g}"
            print(f"  {key:<28} {where:<58} analytic (Eq. 3) {eq3}")
    _report_stop(result, "the sweep")
    return result.exit_code


# ---------------------------------------------------------------------- scan
def _list(values: Sequence[float]) -> str:
    return " ".join(f"{x:g}" for x in values)


def _add_scan_arguments(p: argparse.ArgumentParser) -> None:
    from .geometries import GEOMETRIES
    from .workflows.scans import default_spec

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
    g = p.add_argument_group("surface and resolution (each flag applies to the geometries named)")
    add_geometry_arguments(g, list(GEOMETRIES))
    g = p.add_argument_group("simulation")
    g.add_argument("--t-end", dest="t_end", type=_float, help=f"default {d.t_end:g}")
    g.add_argument("--tolerance", type=_float, help=f"solver tolerance (default {d.tolerance:g})")
    g.add_argument("--seed", type=_int, help="base seed; point i uses seed + i (default 0)")
    g.add_argument(
        "--seeds",
        type=_int,
        metavar="N",
        help="replicates of every scene from different noise, 1-100: the figure draws each "
        "boundary with its seed-to-seed spread (default 1)",
    )
    g.add_argument(
        "--steady-rtol",
        dest="steady_rtol",
        type=_float,
        help=f"stop a point once its energy is steady to this relative change, 0: never "
        f"(default {d.steady_rtol:g})",
    )
    g = p.add_argument_group("execution and output")
    g.add_argument(
        "--workers", type=_int, help="local worker processes (default: one per CPU; 0, 1: serial)"
    )
    g.add_argument("--dask", metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS instead")
    _add_output_arguments(g, "runs/scan")


def cmd_scan(args: argparse.Namespace) -> int:
    """``gsh-pypde scan``: 0 if every point ran, 1 if some failed (ValueError: bad input)."""
    from .geometries import get_geometry
    from .workflows.executors import make_executor
    from .workflows.scans import CSV, FIELDS, JOURNAL, PNG, default_spec, format_table, scan

    keys = (
        "R_over_h",
        "sigma_e",
        "eta",
        "nu",
        "c1",
        "geometry",
        "t_end",
        "tolerance",
        "seed",
        "seeds",
        "steady_rtol",
    )
    changes = {k: getattr(args, k) for k in keys if getattr(args, k, None) is not None}
    geometry = changes.get("geometry", "planar")
    if get_geometry(geometry).curvature == "surface":
        if "R_over_h" in changes:
            get_geometry(geometry).check_scene({"R_over_h": changes["R_over_h"][0]})
        changes["R_over_h"] = None  # each point has the surface's own curvature
    changes["geometry_options"] = geometry_options_from_args(args)
    spec = dataclasses.replace(default_spec(), **changes)
    out = args.out or "runs/scan"
    try:
        executor = make_executor(dask=args.dask, workers=args.workers)
    except ImportError as err:  # --dask without the extra: a usage error, one line
        raise ValueError(f"--dask: {err}") from None
    if args.dask and not args.quiet:  # where to watch the cluster
        print(f"Dask dashboard: {executor.dashboard or 'none'}", file=sys.stderr)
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
    p.add_argument("--out", help="output directory (default gsh-demo; with --preset gsh-demo-NAME)")
    add_preset_argument(
        p, help="run a named scene instead (gsh-pypde presets lists them, with what each shows)"
    )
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

    if args.preset:
        return _demo_preset(args)
    args.out = args.out or "gsh-demo"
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


def _demo_preset(args: argparse.Namespace) -> int:
    """``demo --preset NAME``: the preset's run, its figure and what it should show."""
    from .presets import apply_preset, get_preset
    from .workflows.run import RunConfig, run_scene

    preset = get_preset(args.preset)
    out = args.out or f"gsh-demo-{preset.name}"
    _logger.info("demo: %s", _preset_line(preset.name))
    _logger.info("what it shows: %s", preset.what)
    config = RunConfig(**apply_preset(preset.name, {"max_wall": args.max_wall}))
    result = run_scene(
        config, out, progress=sys.stderr.isatty() and not args.quiet, create_parents=False
    )
    s = result.summary
    morph = s.get("morphology", {})
    label = morph.get("label")
    seen = morph.get("description") or label
    verdict = "as expected" if label == preset.expect else f"expected {preset.expect}"
    print(
        f"{s['status']}: t = {s['t_end']:.6g} in {s['wall_time_s']:.3g} s; morphology "
        f"{seen} ({verdict}; Eq. 3 predicts {s['parameters']['phase']}); "
        f"U = {s['amplitude']:.3g} h, u_min = {s['u_min']:.3g}, u_max = {s['u_max']:.3g}"
    )
    print(f"figure: {out}/field.png (red inward, blue outward); data in {out}/")
    _report_stop(result, "the demo")
    return result.exit_code


# ---------------------------------------------------------------------- explore
def _add_explore_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=_int, help="port (default: a free one)")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    add_preset_argument(p, help="open with a named scene (a sphere or patch of material constants)")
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

    if args.preset is not None:
        from .explore.widgets import preset_controls

        preset_controls(args.preset)  # one line if the sliders cannot show it
    serve(args.host, args.port, open_browser=args.open, preset=args.preset)  # logs the address
    return 0


# ---------------------------------------------------------------------- continue
def _add_continue_arguments(p: argparse.ArgumentParser) -> None:
    add_scene_arguments(p, raw=True)  # exact --a, --c: no prefix match with --c1, --cell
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
    rng.add_argument(
        "--mu-range",
        dest="mu_range",
        type=_float,
        nargs=2,
        metavar=("LO", "HI"),
        help="continue in mu = a_c - a over LO..HI (the default for raw coefficients "
        "--gamma0 --a --c ...; larger mu forces more)",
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
        "--bloch",
        type=_int,
        metavar="N",
        help="stability over the whole Brillouin zone (Bloch analysis on N x N wave "
        "vectors of the cell's zone) at every point, instead of only the perturbations "
        "the cell admits; planar cells only (default 0: off)",
    )
    g.add_argument(
        "--bloch-modes",
        dest="bloch_modes",
        choices=("fixed", "cell"),
        help="modes kept at each Bloch wave vector: 'fixed' (default; the cell's own at "
        "every q) or 'cell' (exactly those of the M x M cell the q belong to)",
    )
    g.add_argument(
        "--relax-wavenumber",
        dest="relax_wavenumber",
        action="store_true",
        help="also the hexagon-stripe Maxwell point with each pattern at the wavenumber "
        "that minimises its energy (the cell scaled)",
    )
    g.add_argument(
        "--converge",
        type=_float,
        metavar="TOL",
        help="every threshold again at 1.5, 2, ... times the points per wavelength (each "
        "found locally from the traced branch, none retraced) until two resolutions agree "
        "to TOL (units of the continued parameter); reported with the ppw used and the "
        "last change (default: off)",
    )
    g.add_argument(
        "--converge-max-ppw",
        dest="converge_max_ppw",
        type=_float,
        metavar="PPW",
        help="the finest resolution --converge tries (default: 3 times --ppw)",
    )
    g.add_argument(
        "--no-locate", action="store_true", help="do not locate special points by bisection"
    )
    _add_output_arguments(g, "runs/continue-R<R/h>-<hash of the settings>", resumable=False)


#: the range flags of ``continue``: flag, destination, continuation parameter
_CONTINUE_RANGES = (
    ("--sigma-e-range", "sigma_range", "sigma_e"),
    ("--R-over-h-range", "R_range", "R_over_h"),
    ("--mu-range", "mu_range", "mu"),
)


#: the fields of ContinuationSpec set by ``continue``'s flags (its errors name the flags)
_CONTINUE_FLAGS = {
    "ppw": "--ppw",
    "ds_max": "--ds-max",
    "max_steps": "--max-steps",
    "nev": "--nev",
    "bloch": "--bloch",
    "bloch_modes": "--bloch-modes",
    "converge": "--converge",
    "converge_max_ppw": "--converge-max-ppw",
}


def _continue_spec(args: argparse.Namespace):
    """The ContinuationSpec of the flags; it is the one validator (its errors are
    reworded to name the flags)."""
    from .workflows.continuation import ContinuationSpec

    kw: dict[str, Any] = {"scene": scene_from_args(args)}
    for _flag, dest, parameter in _CONTINUE_RANGES:
        value = getattr(args, dest)
        if value is not None:
            kw["p_range"] = tuple(value)
            kw["parameter"] = parameter
    if args.start:
        kw["start"] = tuple(args.start)
    for key in ("cell", *_CONTINUE_FLAGS):
        if getattr(args, key) is not None:
            kw[key] = getattr(args, key)
    kw["locate"] = not args.no_locate
    kw["relax_wavenumber"] = bool(args.relax_wavenumber)
    try:
        return ContinuationSpec(**kw)
    except ValueError as err:
        message = str(err)
        for key, flag in _CONTINUE_FLAGS.items():
            message = re.sub(rf"(?<![-\w]){key}\b", flag, message)
        raise ValueError(message) from None


def cmd_continue(args: argparse.Namespace) -> int:
    """``gsh-pypde continue``: branches, stability, special points, a Fig. 4 diagram."""
    from .workflows.continuation import default_out, run_continuation, summary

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
        print(format_continuation(result))  # the files written are logged
    if result.status in ("interrupted", "terminated", "time limit"):
        print(
            f"the continuation stopped ({result.status}); the branches computed so far are "
            "written (a continuation does not resume: run it again to recompute)",
            file=sys.stderr,
        )
    return result.exit_code


def _gsh_cell(row: dict[str, Any], key: str) -> str:
    """The full-GSH entry of a table cell: the value, '>HI' (stable to the end of the
    range), 'bp X' (the stable segment ends at a branch point, not a fold), 'never'."""
    v = row.get(f"gsh_{key}")
    if v is not None:
        return f"{v:.4g}"
    kind, at = row.get(f"gsh_{key}_kind"), row.get(f"gsh_{key}_at")
    if at is not None:
        return f"bp {at:.3g}"
    if kind == "none" and key == "hexagon_upper":
        return f">{row['sigma_range'][1]:.3g}"
    if kind == "none" and key == "hexagon_fold":
        return f"<{row['sigma_range'][0]:.3g}"
    return "never"


def format_thresholds_table(rows: list[dict[str, Any]]) -> str:
    """Plain-text table: each threshold as full GSH | Eq. 3 | normal form (SI Eq. 75, full
    coefficients) | normal form with the resonant coupling."""
    cols = ("full GSH", "Eq. 3", "NF", "resonant")
    titles = ("hexagons -> flat (fold)", "stripes -> hexagons", "hexagons -> stripes")
    width = 11 * len(cols)
    lines = [f"{'R/h':>6} | " + " | ".join(f"{t:^{width}}" for t in titles)]
    lines.append(f"{'':>6} | " + " | ".join("".join(f"{c:>11}" for c in cols) for _ in titles))
    for r in rows:
        cells = []
        for key in ("hexagon_fold", "stripe_lower", "hexagon_upper"):
            vals = [_gsh_cell(r, key)] + [
                f"{r[f'{s}_{key}']:.4g}" for s in ("eq3", "normal_form", "resonant")
            ]
            cells.append("".join(f"{v:>11}" for v in vals))
        lines.append(f"{r['R_over_h']:6g} | " + " | ".join(cells))
    again = [
        f"R/h = {r['R_over_h']:g}: {r['gsh_hexagon_restable']:.4g} to "
        + (f"{r['gsh_hexagon_upper2']:.4g}" if r.get("gsh_hexagon_upper2") else "the end")
        for r in rows
        if r.get("gsh_hexagon_restable") is not None
    ]
    if again:
        lines.append("full GSH hexagons stable again (second window): " + "; ".join(again))
    return "\n".join(lines)


def format_continuation(result: Any) -> str:
    """Human-readable report: branches, special points, thresholds against the closed
    forms, and what the domain admits."""
    name = {"sigma_e": "Sigma_e", "R_over_h": "R/h", "mu": "mu"}[result.spec.parameter]
    lines = [
        f"continuation in {name} over {result.p_range[0]:.4g} .. {result.p_range[1]:.4g} "
        f"from {result.p_start:g} ({result.status}, {result.wall_time:.3g} s)"
    ]
    for key, b in result.branches.items():
        arr = b.arrays()
        worst = f"{max(arr['residual']):.2g}" if b.points else "-"
        lines.append(f"{key}: {len(b.points)} points, max Newton residual {worst}; {b.status}")
        for sp in b.special:
            if sp.kind != "end":
                lines.append(f"  {sp.kind:<13} {name} = {sp.p:<10.6g} U = {sp.U:.4g} h  {sp.note}")
        lines.append(f"  domain: {result.perturbations.get(key, '')}")
    th = result.thresholds
    closed = result.closed_forms()
    labels = {
        "hexagon_fold": "hexagons -> flat (down)",
        "flat": "flat -> pattern (up)",
        "stripe_lower": "stripes -> hexagons (down)",
        "hexagon_upper": "hexagons -> stripes (up)",
    }
    lines.append(f"{'threshold':<28} {'full GSH':>10} {'Eq. 3':>9} {'NF':>9} {'resonant':>9}")
    for key, label in labels.items():
        t = th.get(key)
        if t is None:
            continue
        v = "none" if t["value"] is None else f"{t['value']:.4g}"
        ref = [closed.get(s, {}).get(key) for s in ("eq3", "normal_form", "resonant")]
        refs = " ".join(f"{r:9.4g}" if r is not None else f"{'-':>9}" for r in ref)
        lines.append(
            f"{label:<28} {v:>10} {refs}" + ("" if t["value"] is not None else f"  ({t['note']})")
        )
    lines += _format_maxwell(result, name)
    lines += _format_bloch(result, name)
    lines += _format_resolution(result, name)
    return "\n".join(lines)


def _format_resolution(result: Any, name: str) -> list[str]:
    """With ``--converge``: every threshold at the resolutions computed, the last value,
    its points per wavelength and the change from the previous resolution."""
    conv = getattr(result, "converged", None)
    if not conv:
        return []
    levels = ", ".join(f"{p:g}" for p in conv["ppw_levels"])
    lines = [f"thresholds by resolution (--converge {conv['tolerance']:g}; ppw {levels}):"]
    for e in conv["thresholds"]:
        values = " -> ".join("none" if v is None else f"{v:.7g}" for _, v in e["values"])
        label = f"{e['name']} ({e['threshold']})" if e.get("threshold") else e["name"]
        if e["value"] is None:
            lines.append(f"  {label:<36} {values}: {e['note']}")
            continue
        change = "" if e["change"] is None else f", change {e['change']:+.2g}"
        verdict = "converged" if e["converged"] else f"NOT converged: {e['note']}"
        lines.append(
            f"  {label:<36} {name} = {e['value']:.7g} at ppw {e['ppw']:g}{change}; {verdict}"
            f" ({values})"
        )
    return lines


def _format_bloch(result: Any, name: str) -> list[str]:
    """Where each branch's segment stable over the whole Brillouin zone ends, and the
    most unstable Bloch wave vector beyond (units of k_c)."""
    lines = []
    for key, b in result.bloch.items():
        n = b["n_q"]
        ends = []
        for side in ("lower", "upper"):
            lim = b["limits"][side]
            if lim.get("value") is None:
                ends.append(f"{side}: {lim.get('note', 'none')}")
                continue
            q = ", ".join(f"{v:.3g}" for v in lim["q_over_k"])
            ends.append(
                f"{side} {name} = {lim['value']:.6g} +- {lim['error']:.1g} "
                f"({lim['method']}; q = ({q}) k_c)"
            )
        lines.append(
            f"Bloch stability of {key} ({n} x {n} q, modes {b.get('modes', 'fixed')}): "
            + "; ".join(ends)
        )
    return lines


def _format_maxwell(result: Any, name: str) -> list[str]:
    """The Maxwell points (equal energy density), the lower state above each, and the
    stability of both there."""
    if not result.maxwell:
        return ["Maxwell points (equal energy density): none in the range"]
    lines = ["Maxwell points (equal energy density; the lower state above each; stable?):"]
    for c in result.maxwell:
        st = ", ".join(f"{k} {'stable' if v else 'unstable'}" for k, v in c.stable.items())
        lines.append(
            f"  {c.first + ' = ' + c.second:<22} {name} = {c.p:<10.6g} +- {c.error:.1g} "
            f"({c.method}); {c.lower_above} lower above; {st}"
        )
    relaxed = getattr(result, "maxwell_relaxed", None)
    if relaxed:
        ks = ", ".join(f"{k} {v:.4g} k_c" for k, v in relaxed["s"].items())
        lines.append(
            f"  {' = '.join(relaxed['states']) + ' (relaxed)':<22} {name} = "
            f"{relaxed['p']:<10.6g} at the wavenumbers of least energy: {ks}"
        )
    elif getattr(result.spec, "relax_wavenumber", False):
        lines.append("  relaxed wavenumbers: no crossing found")
    return lines


# ---------------------------------------------------------------------- fit-c1
def _add_fit_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "observations",
        metavar="OBSERVATIONS.csv",
        help="header R_over_h,sigma_e,eta,phase (optional nu); phase hexagonal, bistable "
        "or labyrinth",
    )
    p.add_argument(
        "--model", default="eq3", help="boundaries to fit: eq3 (main-text Eq. 3, the default)"
    )
    p.add_argument(
        "--level", type=_float, default=0.95, help="confidence level of the interval (0.95)"
    )
    p.add_argument(
        "--plot",
        metavar="PATH",
        help="figure of the fit (default: <OBSERVATIONS>_fit_c1.png beside the CSV, or "
        "fit_c1.png in --out)",
    )
    p.add_argument("--no-plot", dest="no_plot", action="store_true", help="draw no figure")
    p.add_argument("--out", metavar="DIR", help="write the figure and fit_c1.json into DIR")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--quiet", action="store_true", help="only warnings and errors")


def cmd_fit_c1(args: argparse.Namespace) -> int:
    """``gsh-pypde fit-c1``: c1 with its interval and the misclassified rows."""
    from pathlib import Path

    from . import fitting
    from .plotting import plot_fit_c1
    from .tools.io import prepare_output_dir, write_figure, write_json_atomic

    fitting.check_fit_model(args.model)  # before the file: refused whatever it holds
    result = fitting.fit_c1(
        fitting.read_observations(args.observations), level=args.level, model=args.model
    )
    out = prepare_output_dir(args.out) if args.out else None
    csv_path = Path(args.observations)
    figure = None
    if not args.no_plot:
        default = out / "fit_c1.png" if out else csv_path.with_name(f"{csv_path.stem}_fit_c1.png")
        figure = Path(args.plot) if args.plot else default
        try:
            write_figure(plot_fit_c1(result), figure)
        except OSError as err:
            raise ValueError(f"cannot write the figure {str(figure)!r}: {err.strerror}") from None
    record = {**result.to_dict(), "figure": None if figure is None else str(figure)}
    if out is not None:
        write_json_atomic(out / "fit_c1.json", record)
    if args.json:
        print(json.dumps(jsonable(record), indent=2))
    elif not args.quiet:
        lo, hi = (f"{e:.4g}" if e is not None else "unbounded" for e in result.interval)
        print(
            f"c1 = {result.c1:.4g}, {result.level:.0%} interval {lo} .. {hi}; boundary "
            f"width {result.width:.3g} in ln Sigma_e\nmethod: {result.method}"
        )
        wrong = result.misclassified
        print(f"{len(wrong)} of {len(result.observations)} rows misclassified by Eq. 3 at c1:")
        for o, predicted in wrong:
            print(
                f"  line {o.row}: R/h = {o.R_over_h:g}, Sigma_e = {o.sigma_e:g}, "
                f"eta = {o.eta:g}: observed {o.phase}, Eq. 3 {predicted}"
            )
        if figure is not None:
            print(f"figure: {figure}")
    return 0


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
    "presets": (
        "the named scenes of the paper's figures, with what each shows",
        _add_presets_arguments,
        cmd_presets,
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
    "fit-c1": ("fit c1 of Eq. 3 to observed phases (CSV)", _add_fit_arguments, cmd_fit_c1),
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


#: exit statuses of the command line (:data:`gsh_pypde.workflows.monitor.EXIT_CODES`,
#: checked equal by the tests; here so that no workflow need be imported to exit)
_EXIT = {"interrupted": 130, "terminated": 143, "cannot write": 4}


def _main(argv: Sequence[str] | None) -> int:
    args = None
    try:
        parser = build_parser()  # imports the geometries: a signal here is handled too
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_USAGE
        _configure_logging(getattr(args, "quiet", False))
        return int(args._run(args) or 0)
    except UsageError as err:
        print(str(err), file=sys.stderr)
        return EXIT_USAGE
    except OptionNotApplicable as err:
        print(_not_applicable(err, getattr(args, "command", "")), file=sys.stderr)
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
        return _EXIT["interrupted" if name == "Ctrl-C" else "terminated"]
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0
    except OSError as err:  # a full disk, permissions: one line, exit 4
        if not is_write_error(err):
            raise
        what = str(err) if isinstance(err, CannotWriteError) else f"cannot write: {err}"
        print(f"gsh-pypde {getattr(args, 'command', '')}: error: {what}", file=sys.stderr)
        return _EXIT["cannot write"]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
