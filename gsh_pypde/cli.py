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
