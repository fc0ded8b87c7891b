"""Sphinx configuration for the gsh-pypde documentation.

Build (warnings are errors)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

At build time this file writes:

* ``docs/_generated/cli.md``: the ``--help`` text of every ``gsh-pypde`` command, from
  :func:`gsh_pypde.cli.build_parser`;
* ``docs/_generated/presets.md``: every preset of :mod:`gsh_pypde.presets`, with what it
  shows and what was measured;
* ``docs/tutorials/NN_*.ipynb``: every tutorial (a jupytext percent script in
  ``tutorials/``) executed as a notebook in its small ``GSH_TUTORIAL_FAST=1`` mode
  (:func:`gsh_pypde.tools.notebooks.execute_script`, about two minutes in all on two
  shared cores), rendered by myst-nb with its text and equations as Markdown and its
  outputs and figures inline. A tutorial is rerun only when its source is newer than its
  notebook. ``GSH_DOCS_TUTORIALS=full`` runs them at their default sizes;
  ``GSH_DOCS_TUTORIALS=skip`` writes them unexecuted (for a quick look at the text);
* ``docs/_generated/static/mathjax/``: MathJax 2.7, copied from the
  ``jupyter-server-mathjax`` package, so that the pages show their equations without a
  network connection.

Nothing is fetched from the network (no intersphinx, no CDN).
"""

from __future__ import annotations

import os
import shutil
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
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
exclude_patterns = ["_build", "_generated"]  # generated files are included, not pages
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
# the notebooks are executed by this file (run_tutorials), not by myst-nb
nb_execution_mode = "off"
nb_merge_streams = True
# MathJax 2.7 from the jupyter-server-mathjax package, served with the pages (offline
# classrooms); its TeX-AMS-MML_HTMLorMML-full configuration with the STIX web fonts, as
# in the Jupyter notebook
mathjax_path = "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe"
mathjax2_config = {
    "tex2jax": {
        "inlineMath": [["\\(", "\\)"]],
        "displayMath": [["\\[", "\\]"]],
        "processEscapes": True,
        "processEnvironments": True,
    },
    "HTML-CSS": {"availableFonts": [], "webFont": "STIX-Web", "imageFont": None},
}
myst_update_mathjax = False  # myst-parser would write a MathJax 3/4 configuration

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
html_static_path = ["_generated/static"]
html_title = f"gsh-pypde {release}"
html_theme_options = {
    "description": "Curvature-controlled wrinkling with the generalized Swift-Hohenberg "
    "equation, on py-pde",
    "fixed_sidebar": True,
}

# -- generated pages -----------------------------------------------------------------
TUTORIALS = sorted((ROOT / "tutorials").glob("[0-9][0-9]_*.py"))
NOTEBOOKS = DOCS / "tutorials"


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


def write_presets_reference() -> None:
    """``_generated/presets.md``: one section per preset, from the registry."""
    from gsh_pypde.presets import list_presets

    parts = []
    for p in list_presets():
        settings = ", ".join(f"{k} = {v!r}" for k, v in p.settings.items())
        short = ", ".join(f"{k} = {v!r}" for k, v in p.short_settings.items())
        parts += [
            f"### `{p.name}`: ends {p.expect}",
            "",
            f"*{p.description}*",
            "",
            p.what,
            "",
            f"* settings: `{settings}`",
            f"* checked: {p.checked}",
        ]
        if short:
            parts.append(f"* short check (the tests): `{short}`")
        parts += [f"* try it: `gsh-pypde demo --preset {p.name}`", ""]
    _write_if_changed(GENERATED / "presets.md", "\n".join(parts))


def copy_mathjax() -> None:
    """MathJax into ``_generated/static/mathjax`` (once), from jupyter-server-mathjax."""
    target = GENERATED / "static" / "mathjax"
    if (target / "MathJax.js").is_file():
        return
    try:
        import jupyter_server_mathjax
    except ModuleNotFoundError as err:
        raise RuntimeError(
            'the docs serve MathJax themselves: pip install ".[docs]" (jupyter-server-mathjax)'
        ) from err
    source = Path(jupyter_server_mathjax.__file__).parent / "static"
    shutil.copytree(source, target, dirs_exist_ok=True)


def _has_figure(nb) -> bool:
    return any(
        "image/png" in out.get("data", {})
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.get("outputs", [])
    )


def run_tutorials() -> None:
    """Each tutorial as an executed notebook ``tutorials/NN_name.ipynb`` (FAST unless
    asked otherwise)."""
    import jupytext

    from gsh_pypde.tools.notebooks import execute_script, write_notebook

    mode = os.environ.get("GSH_DOCS_TUTORIALS", "fast")
    if mode not in ("fast", "full", "skip"):
        raise ValueError(f"GSH_DOCS_TUTORIALS = {mode!r} (allowed: fast, full, skip)")
    fig_dir = GENERATED / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    env = {"GSH_TUTORIAL_FIGDIR": str(fig_dir), "GSH_TUTORIAL_LIVE": "0"}
    env["GSH_TUTORIAL_FAST"] = "1" if mode == "fast" else "0"
    for script in TUTORIALS:
        target = NOTEBOOKS / f"{script.stem}.ipynb"
        if target.is_file() and target.stat().st_mtime > script.stat().st_mtime:
            old = jupytext.read(target)
            if old.metadata.get("gsh_docs_mode") == mode:
                continue
        if mode == "skip":
            nb = jupytext.read(script)
        else:
            print(f"gsh-pypde docs: running {script.name} as a notebook ({mode})", flush=True)
            nb, seconds = execute_script(script, cwd=fig_dir, env=env, timeout=900)
            if not _has_figure(nb):
                raise RuntimeError(f"tutorial {script.name} showed no figure")
            print(f"gsh-pypde docs: {script.name} took {seconds:.0f} s", flush=True)
        nb.metadata["gsh_docs_mode"] = mode
        write_notebook(nb, target)
    for name in ACCURACY_FILES:  # what accuracy.md includes from Tutorial 5
        path = fig_dir / name
        if mode == "skip" and not path.is_file():
            _placeholder(path)
        elif not path.is_file():
            raise RuntimeError(f"tutorial 05 did not write {name}")


#: Files of Tutorial 5 that the accuracy page includes.
ACCURACY_FILES = ("05_table.md", "05_speed_accuracy.png")


def _placeholder(path: Path) -> None:
    """A stand-in for a tutorial's file when the tutorials are skipped."""
    if path.suffix != ".png":
        path.write_text("(not generated: GSH_DOCS_TUTORIALS=skip)\n")
        return
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4, 1))
    fig.text(0.5, 0.5, "figure not generated", ha="center", va="center")
    fig.savefig(path, dpi=60)


write_cli_reference()
write_presets_reference()
copy_mathjax()
run_tutorials()
