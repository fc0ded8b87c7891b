"""Run a tutorial (a jupytext percent script) as a notebook, outputs included.

The tutorials in ``tutorials/`` are kept as jupytext percent scripts (readable diffs);
:func:`execute_script` turns one into a notebook (``jupytext.read``) and executes it
cell by cell in a fresh IPython kernel (``nbclient``), so that what a class sees in
Jupyter is what the tests and the documentation check: the figures inline, the text
and equations as Markdown. A cell that raises, or a notebook that takes longer than
``timeout`` seconds in all, is an error (:class:`NotebookError`).

Needs the ``tutorials`` extra (``pip install "gsh-pypde[tutorials]"``: jupytext,
nbclient, ipykernel).
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["NotebookError", "execute_script", "stream_text", "write_notebook"]

_logger = logging.getLogger(__name__)

#: Environment of the kernel, whatever the caller's: the figures go inline, one thread.
KERNEL_ENV = {
    "MPLBACKEND": "module://matplotlib_inline.backend_inline",
    "OMP_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
}


class NotebookError(RuntimeError):
    """A notebook cell raised, or the notebook ran out of time."""


def _imports() -> tuple[Any, Any]:
    try:
        import jupytext
        import nbclient
    except ModuleNotFoundError as err:
        raise ModuleNotFoundError(
            f"running tutorials as notebooks needs the tutorials extra: pip install "
            f'"gsh-pypde[tutorials]" ({err})'
        ) from err
    return jupytext, nbclient


def execute_script(
    script: str | os.PathLike,
    *,
    cwd: str | os.PathLike | None = None,
    env: Mapping[str, str] | None = None,
    timeout: float = 600.0,
) -> tuple[Any, float]:
    """Execute ``script`` as a notebook; returns ``(notebook, seconds)``.

    Args:
        script: a jupytext percent script (``.py``).
        cwd: working directory of the kernel (default: the script's directory).
        env: variables added to this process's environment for the kernel (e.g.
            ``GSH_TUTORIAL_FAST``); :data:`KERNEL_ENV` is applied on top.
        timeout: seconds for the whole notebook (each cell gets what is left), > 0.
    """
    if not timeout > 0:
        raise ValueError(f"timeout = {timeout!r} is out of range (allowed: timeout > 0)")
    jupytext, nbclient = _imports()
    script = Path(script)
    nb = jupytext.read(script)
    kernel_env = {**os.environ, **(env or {}), **KERNEL_ENV}
    client = nbclient.NotebookClient(
        nb,
        timeout=timeout,
        kernel_name="python3",
        resources={"metadata": {"path": str(cwd or script.parent)}},
    )
    tic = time.perf_counter()
    try:
        with client.setup_kernel(env=kernel_env):
            info = client.wait_for_reply(client.kc.kernel_info())
            nb.metadata["language_info"] = info["content"]["language_info"]
            for index, cell in enumerate(nb.cells):
                left = timeout - (time.perf_counter() - tic)
                if left <= 0:
                    raise NotebookError(f"{script.name}: not finished within {timeout:g} s")
                client.timeout = max(1, math.ceil(left))  # nbclient wants whole seconds
                client.execute_cell(cell, index)
    except nbclient.exceptions.CellTimeoutError as err:
        raise NotebookError(f"{script.name}: not finished within {timeout:g} s") from err
    except nbclient.exceptions.CellExecutionError as err:
        raise NotebookError(f"{script.name}: a cell failed\n{err}") from err
    seconds = time.perf_counter() - tic
    _logger.info("%s ran as a notebook in %.1f s", script.name, seconds)
    return nb, seconds


def stream_text(nb: Any, name: str = "stdout") -> str:
    """Everything the notebook's cells printed on ``name`` (stdout or stderr)."""
    return "".join(
        out.get("text", "")
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.get("outputs", [])
        if out.get("output_type") == "stream" and out.get("name") == name
    )


def write_notebook(nb: Any, path: str | os.PathLike) -> None:
    """Write an (executed) notebook as ``.ipynb``."""
    import nbformat

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, str(path))
