"""Sphinx configuration for the gsh-pypde documentation.

Build (warnings are errors)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

At build time this file writes ``docs/_generated/``:

* ``cli.md``: the ``--help`` text of every ``gsh-pypde`` command, from
  :func:`gsh_pypde.cli.build_parser`;
* ``tutorials/NN_*.txt`` and ``figures/*.png``: the printed output and the figures of
  every tutorial, run as a script in its small ``GSH_TUTORIAL_FAST=1`` mode (about two
  minutes in all on two shared cores). A tutorial is rerun only when its source is newer
  than its output. ``GSH_DOCS_TUTORIALS=full`` runs them at their default sizes;
  ``GSH_DOCS_TUTORIALS=skip`` writes placeholders instead (for a quick look at the text).

Nothing is fetched from the network (no intersphinx); MathJax is loaded by the reader's
browser.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"
sys.path.insert(0, str(ROOT))

import gsh_pypde  # noqa: E402

# -- project -------------------------------------------------------------------------
project = "gsh-pypde"
author = "gsh-pypde developers"
copyright = "gsh-pypde developers"  # noqa: A001  (Sphinx's name)
release = gsh_pypde.__version__
version = release

# -- general -------------------------------------------------------------------------
extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_generated"]  # generated files are included, not pages
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3

# -- autodoc -------------------------------------------------------------------------
autodoc_default_options = {
    "members": True,
    "undoc-members": False,
    "show-inheritance": True,
    "member-order": "bysource",
}
autodoc_typehints = "description"
autodoc_member_order = "bysource"
autosummary_generate = False  # the package docstrings use autosummary tables only
napoleon_google_docstring = True
napoleon_numpy_docstring = True
napoleon_use_ivar = True
nitpicky = False
# "Attributes:" sections become :ivar: fields (napoleon_use_ivar), whose names Sphinx
# turns into cross-references; a name such as ``lmax`` or ``geometry`` that several
# classes share is then ambiguous ("more than one target found", category ref.python).
# Those links would point at an arbitrary class, so they are left as plain text.
suppress_warnings = ["ref.python"]

# -- html ----------------------------------------------------------------------------
html_theme = "alabaster"
html_static_path: list[str] = []
html_title = f"gsh-pypde {release}"
html_theme_options = {
    "description": "Curvature-controlled wrinkling with the generalized Swift-Hohenberg "
    "equation, on py-pde",
    "fixed_sidebar": True,
}

# -- generated pages -----------------------------------------------------------------
TUTORIALS = sorted((ROOT / "tutorials").glob("[0-9][0-9]_*.py"))
FIGURES = {
    "01_planar_wavelength": ["01_wavelength.png", "01_pattern.png"],
    "02_material_to_gsh": ["02_phase_diagram.png", "02_validity.png"],
    "03_patterns_on_a_sphere": ["03_sphere_patterns.png"],
    "04_hysteresis": ["04_hysteresis.png"],
    "05_speed_vs_accuracy": ["05_speed_accuracy.png"],
}
TABLES = {"05_speed_vs_accuracy": ["05_table.md"]}


def _write_if_changed(path: Path, text: str) -> None:
    """Write only on change, so that Sphinx does not rebuild pages for nothing."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.is_file() or path.read_text() != text:
        path.write_text(text)


def write_cli_reference() -> None:
    """``_generated/cli.md``: the help text of the parser and of each subcommand."""
    import argparse

    from gsh_pypde.cli import build_parser

    parser = build_parser()
    parser.prog = "gsh-pypde"
    parts = ["```text", parser.format_help().rstrip(), "```", ""]
    for action in parser._actions:  # argparse has no public accessor for subparsers
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                sub.prog = f"gsh-pypde {name}"
                parts += [
                    f"## `gsh-pypde {name}`",
                    "",
                    "```text",
                    sub.format_help().rstrip(),
                    "```",
                    "",
                ]
    _write_if_changed(GENERATED / "cli.md", "\n".join(parts))


def _placeholder_png(path: Path, text: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4, 1))
    ax.text(0.5, 0.5, text, ha="center", va="center")
    ax.set_axis_off()
    fig.savefig(path, dpi=60)
    plt.close(fig)


def run_tutorials() -> None:
    """Run each tutorial (FAST unless asked otherwise) into ``_generated/``."""
    mode = os.environ.get("GSH_DOCS_TUTORIALS", "fast")
    if mode not in ("fast", "full", "skip"):
        raise ValueError(f"GSH_DOCS_TUTORIALS = {mode!r} (allowed: fast, full, skip)")
    out_dir = GENERATED / "tutorials"
    fig_dir = GENERATED / "figures"
    out_dir.mkdir(parents=True, exist_ok=True)
    fig_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.update(
        MPLBACKEND="Agg",
        GSH_TUTORIAL_FIGDIR=str(fig_dir),
        OMP_NUM_THREADS="1",
        NUMBA_NUM_THREADS="1",
        OPENBLAS_NUM_THREADS="1",
    )
    env.pop("GSH_TUTORIAL_LIVE", None)
    if mode == "fast":
        env["GSH_TUTORIAL_FAST"] = "1"
    else:
        env.pop("GSH_TUTORIAL_FAST", None)
    stamp = f"mode: {mode}\n"
    for script in TUTORIALS:
        stem = script.stem
        out = out_dir / f"{stem}.txt"
        expected = [fig_dir / f for f in FIGURES.get(stem, []) + TABLES.get(stem, [])]
        if mode == "skip":
            if not out.is_file():
                out.write_text("(tutorial output not generated: GSH_DOCS_TUTORIALS=skip)\n")
            for f in expected:
                if not f.is_file():
                    if f.suffix == ".png":
                        _placeholder_png(f, "figure not generated")
                    else:
                        f.write_text("(table not generated: GSH_DOCS_TUTORIALS=skip)\n")
            continue
        fresh = (
            out.is_file()
            and out.read_text().startswith(stamp)
            and out.stat().st_mtime > script.stat().st_mtime
            and all(f.is_file() for f in expected)
        )
        if fresh:
            continue
        print(f"gsh-pypde docs: running {script.name} ({mode})", flush=True)
        proc = subprocess.run(
            [sys.executable, str(script)],
            cwd=str(fig_dir),
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        if proc.returncode != 0:
            raise RuntimeError(
                f"tutorial {script.name} failed ({proc.returncode}):\n"
                f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
            )
        missing = [f.name for f in expected if not f.is_file()]
        if missing:
            raise RuntimeError(f"tutorial {script.name} did not write {missing}")
        out.write_text(stamp + proc.stdout)


write_cli_reference()
run_tutorials()
