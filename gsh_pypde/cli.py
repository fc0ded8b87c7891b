"""Command line interface: ``gsh-pypde params`` and the simulation commands.

Bad input exits with status 2 and one line naming the problem, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from .parameters import DEFAULT_SCENE, GSHParameters, params_from_scene

__all__ = ["main", "build_parser", "add_scene_arguments", "scene_from_args"]

EXIT_USAGE = 2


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


# ---------------------------------------------------------------------- scene flags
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
    from .parameters import SCENE_KEYS

    return {k: getattr(args, k) for k in SCENE_KEYS if getattr(args, k, None) is not None}


def _params(args: argparse.Namespace) -> tuple[GSHParameters, list[str]]:
    """Parameters and the warnings raised while building them."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        params = params_from_scene(scene_from_args(args))
    return params, [str(w.message) for w in caught]


# ---------------------------------------------------------------------- params
def _fmt(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.6g}"
    return str(x)


def format_params(params: GSHParameters) -> str:
    """Human-readable table of a scene's coefficients and predictions."""
    from . import theory

    d = params.to_dict()
    lines = []
    if params.eta is not None:
        geom = "planar" if not params.kappa else f"sphere R/h = {1 / params.kappa:.6g}"
        lines.append(
            f"scene      eta = {_fmt(params.eta)}  nu = {_fmt(params.nu)}  {geom}  "
            f"Sigma_e = {_fmt(params.sigma_e)}  c1 = {_fmt(params.c1)}"
        )
    else:
        geom = "planar" if params.radius is None else f"sphere R/h = {params.radius:.6g}"
        lines.append(f"scene      raw coefficients, {geom}")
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
    phase = d["phase"]
    lines.append(
        f"phase      {phase or '-'} (Eq. 3, leading order)   "
        f"{d['phase_normal_form']} (normal form, SI Eq. 75)"
    )
    nf = params.normal_form
    stable = theory.stable_patterns(nf.A, nf.B)
    lines.append(f"stable     {', '.join(stable) or '-'}")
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
    return "\n".join(lines)


def cmd_params(args: argparse.Namespace) -> int:
    params, warns = _params(args)
    if args.json:
        out = params.to_dict()
        out["warnings"] = warns
        print(json.dumps(out, indent=2))
    else:
        if not scene_from_args(args):
            print("default scene: " + ", ".join(f"{k} = {v:g}" for k, v in DEFAULT_SCENE.items()))
        print(format_params(params))
        for w in warns:
            print(f"warning: {w}", file=sys.stderr)
    return 0


# ---------------------------------------------------------------------- parser
#: Sub-commands: name -> (help, function adding arguments, function running it).
COMMANDS: dict[
    str,
    tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]],
] = {}


def register_command(
    name: str,
    help: str,
    add_arguments: Callable[[argparse.ArgumentParser], None],
    run: Callable[[argparse.Namespace], int],
) -> None:
    """Add a sub-command to ``gsh-pypde``."""
    COMMANDS[name] = (help, add_arguments, run)


def _add_params_arguments(p: argparse.ArgumentParser) -> None:
    add_scene_arguments(p, raw=True)
    p.add_argument("--json", action="store_true", help="print one JSON object")


register_command(
    "params",
    "coefficients, normal form, predicted phase and wavelength of a scene",
    _add_params_arguments,
    cmd_params,
)


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scene_file", nargs="?", help="TOML scene file (flags given as well override it)"
    )
    add_scene_arguments(p, raw=True)
    g = p.add_argument_group("simulation")
    g.add_argument(
        "--geometry",
        choices=("planar", "spherical-sym", "sphere", "torus"),
        help="planar periodic patch (default), py-pde SphericalSymGrid (u(r) in a ball), "
        "the surface of a sphere, or a torus (--R1, --R2; raw coefficients, Fig. S2)",
    )
    g.add_argument("--R1", type=_float, help="torus major radius in units of h (default 80)")
    g.add_argument("--R2", type=_float, help="torus minor radius in units of h (default 16)")
    g.add_argument("--size", type=_float, help="patch side / ball radius in units of h")
    g.add_argument("--n", type=int, help="points per side (default: 8 per wavelength)")
    g.add_argument("--lmax", type=int, help="spherical harmonic degree (sphere)")
    g.add_argument("--t-end", dest="t_end", type=_float, help="simulated time (default 2000)")
    step = g.add_mutually_exclusive_group()
    step.add_argument("--tol", type=_float, help="adaptive error tolerance (default 1e-4)")
    step.add_argument("--dt", type=_float, help="fixed time step instead of --tol")
    g.add_argument("--seed", type=int, help="seed of the random initial state (default 0)")
    g.add_argument("--noise", type=_float, help="initial noise std in units of h (default 0.1)")
    g.add_argument(
        "--accuracy",
        choices=("draft", "standard", "high"),
        help="preset for resolution, tolerance and stepper (default standard); explicit "
        "flags override it",
    )
    g.add_argument("--scheme", choices=("etdrk2", "etdrk4"), help="time stepper")
    g.add_argument("--dealias", choices=("none", "3/2", "2"), help="dealiasing rule")
    g.add_argument(
        "--no-steady", action="store_true", help="run to --t-end even once the energy is steady"
    )
    g.add_argument("--out", help="output directory (default: runs/run-<hash of the settings>)")
    g.add_argument("--json", action="store_true", help="print the summary as JSON")
    g.add_argument("--quiet", action="store_true", help="no progress bar or messages")


def cmd_run(args: argparse.Namespace) -> int:
    import hashlib
    from pathlib import Path

    from .workflows.run import RunConfig, load_scene_file, run_scene

    if args.geometry == "torus":
        return _run_torus(args)
    if args.R1 is not None or args.R2 is not None:
        raise ValueError("--R1 and --R2 are for --geometry torus")
    settings: dict[str, Any] = {}
    if args.scene_file:
        settings = load_scene_file(args.scene_file)
    scene = dict(settings.pop("scene", {}))
    scene.update(scene_from_args(args))
    settings["scene"] = scene
    for key in ("geometry", "size", "n", "lmax", "t_end", "tol", "dt", "seed", "noise"):
        if getattr(args, key) is not None:
            settings[key] = getattr(args, key)
    for key in ("scheme", "dealias", "accuracy"):
        if getattr(args, key) is not None:
            settings[key] = getattr(args, key)
    if args.dt is not None:
        settings.pop("tol", None)
    if args.no_steady:
        settings["steady_rtol"] = 0.0
    try:
        config = RunConfig(**settings)
    except TypeError as err:  # wrong types from a scene file
        raise ValueError(str(err)) from None
    out = args.out
    if out is None:
        digest = hashlib.sha1(json.dumps(config.identity(), sort_keys=True).encode()).hexdigest()[
            :8
        ]
        out = str(Path("runs") / f"run-{digest}")
    log = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    show_bar = not args.quiet and not args.json and sys.stderr.isatty()
    result = run_scene(config, out, progress=show_bar, log=log)
    s = result.summary
    if args.json:
        print(json.dumps(s, indent=2))
    elif not args.quiet:
        morph = s.get("morphology", {}).get("label")
        print(
            f"{s['status']}: t = {s['t_end']:.6g}, steps = {s['steps']}, "
            f"wall {s['wall_time_s']:.3g} s, energy = {s['energy']:.6g}, "
            f"amplitude U = {s['amplitude']:.4g} h (u_min {s['u_min']:.4g}, "
            f"u_max {s['u_max']:.4g})" + (f", morphology {morph}" if morph else "")
        )
        print(f"files in {out}/: summary.json field.h5 timeseries.csv field.png")
    return 1 if s["status"] == "diverged" else 0


def _run_torus(args: argparse.Namespace) -> int:
    """``gsh-pypde run --geometry torus``: the general GSH on a torus (Fig. S2)."""
    from .workflows.torus import run_torus_scene

    material = [k for k in ("eta", "E_film", "E_substrate", "sigma_e", "kappa", "R_over_h")]
    given = [k for k in material if getattr(args, k, None) is not None]
    if given or args.scene_file:
        raise ValueError(
            "the torus takes raw coefficients (--gamma0 --a --c, default Fig. S2: -0.079, "
            f"0.017, 0.075) and --R1 --R2, not {', '.join(given) or 'a scene file'}"
        )
    kw: dict[str, Any] = {}
    for key in ("R1", "R2", "gamma0", "a", "c", "nu", "t_end", "dt", "seed"):
        if getattr(args, key, None) is not None:
            kw[key] = getattr(args, key)
    if args.tol is not None:
        kw["tolerance"] = args.tol
    out = args.out or "runs/torus"
    log = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    s = run_torus_scene(out, log=log, **kw)
    if args.json:
        print(json.dumps(s, indent=2, default=str))
    elif not args.quiet:
        print(
            f"{s['status']}: t = {s['t_end']:.6g}, wall {s['wall_time_s']:.3g} s; "
            f"{s['model']['description']}"
        )
        print(f"files in {out}/: summary.json field.h5 timeseries.csv field.png")
    return 0


register_command(
    "run",
    "simulate a scene (planar patch, SphericalSymGrid or sphere surface) and write files",
    _add_run_arguments,
    cmd_run,
)


def _add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scene")
    g.add_argument("--eta", type=_float, help="moduli ratio 3 E_s / E_f (default 0.328)")
    g.add_argument("--nu", type=_float, help="Poisson ratio (default 0.5)")
    g.add_argument("--c1", type=_float, help="cubic stretching constant (default 0.0188)")
    g.add_argument("--R-over-h", dest="R_over_h", type=_float, help="radius / thickness (40)")
    g = p.add_argument_group("sweep")
    g.add_argument("--up", type=_float, nargs="+", metavar="S", help="Sigma_e values going up")
    g.add_argument("--down", type=_float, nargs="+", metavar="S", help="Sigma_e values going down")
    g.add_argument("--geometry", choices=("planar", "sphere"), help="default planar")
    g.add_argument("--size", type=_float, help="planar patch side in units of h")
    g.add_argument("--lmax", type=int, help="spherical harmonic degree (sphere)")
    g.add_argument("--t-relax", dest="t_relax", type=_float, help="max relaxation per value")
    g.add_argument("--t-min", dest="t_min", type=_float, help="min relaxation per value")
    g.add_argument("--kick", type=_float, help="noise added before each value (h)")
    g.add_argument(
        "--down-start",
        dest="down_start",
        choices=("labyrinth", "continue"),
        help="start the down branch from labyrinths (default) or from the up branch",
    )
    g.add_argument("--tol", type=_float, help="solver tolerance (default 1e-4)")
    g.add_argument("--seed", type=int, help="random seed")
    g.add_argument("--out", help="output directory (default runs/sweep-R<R/h>)")
    g.add_argument("--json", action="store_true", help="print rows and thresholds as JSON")
    g.add_argument("--quiet", action="store_true", help="no progress lines")


def cmd_sweep(args: argparse.Namespace) -> int:
    from .workflows.sweep import SweepSpec, sweep

    kw: dict[str, Any] = {}
    for key in ("eta", "nu", "c1", "R_over_h", "geometry", "size", "lmax", "t_relax"):
        if getattr(args, key) is not None:
            kw[key] = getattr(args, key)
    for key in ("t_min", "kick", "down_start", "tol", "seed"):
        if getattr(args, key) is not None:
            kw[key] = getattr(args, key)
    if args.up is not None:
        kw["sigma_up"] = args.up
    if args.down is not None:
        kw["sigma_down"] = args.down
    spec = SweepSpec(**kw)
    out = args.out or f"runs/sweep-R{spec.R_over_h:g}"
    log = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    result = sweep(spec, out, progress=not args.quiet, log=log)
    if args.json:
        print(json.dumps(result, indent=2, default=float))
    else:
        print(f"sweep at R/h = {spec.R_over_h:g}: files in {out}/ (sweep.csv, bifurcation.png)")
        for key, th in result["thresholds"].items():
            where = (
                "not seen"
                if th["between"] is None
                else (f"between Sigma_e = {th['between'][0]:.4g} and {th['between'][1]:.4g}")
            )
            print(f"  {key:<28} {where:<40} analytic (Eq. 3) {th['analytic']:.4g}")
    diverged = any(r["status"] == "diverged" for r in result["rows"])
    return 1 if diverged else 0


register_command(
    "sweep",
    "quasi-static stress sweep up and down: the hysteresis loops of Fig. 4",
    _add_sweep_arguments,
    cmd_sweep,
)


def _add_scan_arguments(p: argparse.ArgumentParser) -> None:
    from .workflows.scan import add_scan_arguments

    add_scan_arguments(p)


def _cmd_scan(args: argparse.Namespace) -> int:
    from .workflows.scan import cmd_scan

    return cmd_scan(args)


register_command(
    "scan",
    "phase-diagram scan (Fig. 3) over R/h and Sigma_e, local processes or Dask, resumable",
    _add_scan_arguments,
    _cmd_scan,
)


def _add_demo_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="gsh-demo", help="output directory (default gsh-demo)")
    p.add_argument("--quiet", action="store_true", help="no messages")


def cmd_demo(args: argparse.Namespace) -> int:
    """A sphere R/h = 40 (eta 0.328, Sigma_e 1) from noise to hexagons, with a figure."""
    from .workflows.run import RunConfig, run_scene

    log = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    log("demo: a stiff film on a sphere R/h = 40, eta = 3 E_s/E_f = 0.328, Sigma_e = 1")
    config = RunConfig(geometry="sphere", t_end=3000.0)
    result = run_scene(config, args.out, progress=sys.stderr.isatty() and not args.quiet, log=log)
    s = result.summary
    morph = s.get("morphology", {})
    print(
        f"{s['status']}: t = {s['t_end']:.6g} in {s['wall_time_s']:.3g} s; "
        f"morphology {morph.get('label')} with {morph.get('n_dimples')} inward dimples "
        f"(predicted: {s['parameters']['phase']}); U = {s['amplitude']:.3g} h, "
        f"u_min = {s['u_min']:.3g}, u_max = {s['u_max']:.3g}"
    )
    print(f"figure: {args.out}/field.png (red inward, blue outward); data in {args.out}/")
    return 1 if s["status"] == "diverged" else 0


register_command(
    "demo",
    "simulate wrinkling on a sphere from noise to hexagons and write a figure",
    _add_demo_arguments,
    cmd_demo,
)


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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gsh-pypde`` console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_USAGE
        return int(args._run(args) or 0)
    except UsageError as err:
        print(str(err), file=sys.stderr)
        return EXIT_USAGE
    except ValueError as err:
        print(f"gsh-pypde {getattr(args, 'command', '')}: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("gsh-pypde: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
