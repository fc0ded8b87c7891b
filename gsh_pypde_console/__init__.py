"""The ``gsh-pypde`` console script: signals handled before :mod:`gsh_pypde` and its
numerical libraries are imported (which takes a few seconds), so that Ctrl-C or SIGTERM
while the command starts ends it with one line, never a traceback.

A package of its own because importing any module of :mod:`gsh_pypde` first imports the
package, and with it py-pde, numba and SciPy.
"""

from __future__ import annotations

import signal
import sys
from typing import Any, NoReturn

#: exit status of a command stopped by a signal before it started its work
_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}


def _stopped_while_starting(signum: int, frame: Any) -> NoReturn:
    name = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM"
    print(f"gsh-pypde: stopped by {name} while starting: nothing was run", file=sys.stderr)
    raise SystemExit(_STATUS[signum])


def main() -> int:
    """Install the start-up handlers, then import and run the command line."""
    for sig in _STATUS:
        signal.signal(sig, _stopped_while_starting)
    from gsh_pypde.cli import main as cli_main  # the numerical libraries load here

    return cli_main()
