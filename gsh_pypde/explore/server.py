"""The explorer as a local web app: Voila serving the explorer notebook.

:func:`serve` is what ``gsh-pypde explore`` runs: it starts Voila on the explorer
notebook shipped with the package (``explorer.ipynb``, one cell that displays
:func:`gsh_pypde.explore.explorer`), reports the address, optionally opens a browser,
and blocks until interrupted. :func:`start` and :meth:`ExplorerServer.stop` are the
non-blocking pieces (used by the tests). :func:`serve` stops the server the same way
on Ctrl-C (SIGINT), on SIGTERM (``kill``, a service manager) and on SIGHUP (the terminal
was closed). Voila runs as a child process in its own
process group, with the same Python interpreter, so the notebook's kernel imports the
same gsh-pypde; stopping the server ends that group (Voila and its kernels).

Voila shows only the outputs of the notebook (no code) and binds to ``127.0.0.1``
unless told otherwise. Every visitor gets a kernel of their own.
"""

from __future__ import annotations

import http.client
import importlib.util
import logging
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import webbrowser
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

__all__ = ["ExplorerServer", "notebook_path", "serve", "start", "stop"]

_logger = logging.getLogger(__name__)

#: File name of the explorer notebook inside the package.
NOTEBOOK = "explorer.ipynb"

#: The directory holding this gsh_pypde package (on the kernel's PYTHONPATH).
_PACKAGE_ROOT = str(Path(__file__).resolve().parents[2])

#: A path that Voila serves without starting a kernel: polled until the server is up.
_PROBE = "/voila/static/"


def notebook_path() -> Path:
    """Path of the explorer notebook shipped with the package."""
    path = Path(str(resources.files(__package__) / NOTEBOOK))
    if not path.is_file():
        raise FileNotFoundError(f"the explorer notebook is missing from the package: {path}")
    return path


def _check_port(port: int | None) -> int | None:
    if port is None:
        return None
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise ValueError(f"port = {port!r} is out of range (allowed: integer 1 <= port <= 65535)")
    return port


def _free_port(host: str) -> int:
    """A port on ``host`` that is free now (the OS picks it)."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _responds(host: str, port: int, timeout: float = 2.0) -> bool:
    conn = http.client.HTTPConnection(host, port, timeout=timeout)
    try:
        conn.request("GET", _PROBE)
        return conn.getresponse().status < 500
    except OSError:
        return False
    finally:
        conn.close()


@dataclass
class ExplorerServer:
    """A running Voila server of the explorer.

    Attributes:
        url: address of the explorer page.
        host, port: where it listens.
        process: the Voila child process.
        log_path: file with Voila's output.
    """

    url: str
    host: str
    port: int
    process: subprocess.Popen
    log_path: Path
    _log: object = field(default=None, repr=False)

    @property
    def running(self) -> bool:
        """Whether the Voila process is alive."""
        return self.process.poll() is None

    def log_tail(self, lines: int = 30) -> str:
        """The last lines of Voila's output."""
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])

    def stop(self, timeout: float = 10.0) -> None:
        """End Voila and its kernels (SIGTERM to its process group, SIGKILL after
        ``timeout`` seconds)."""
        proc = self.process
        if proc.poll() is None:
            _logger.info("stopping the explorer server at %s", self.url)
            try:
                os.killpg(proc.pid, signal.SIGTERM)
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout)
            except ProcessLookupError:
                pass
        # kernels started by Voila are in the same group; end any that outlived it
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        if self._log is not None:
            self._log.close()
            self._log = None

    def __enter__(self) -> ExplorerServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _voila_command(notebook: Path, host: str, port: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "voila",
        str(notebook),
        f"--port={port}",
        f"--Voila.ip={host}",
        "--no-browser",
        "--show_tracebacks=True",
    ]


#: environment variable through which ``gsh-pypde explore --preset NAME`` tells the
#: explorer notebook's kernel which preset to show first
PRESET_ENV = "GSH_EXPLORER_PRESET"


def _environment(preset: str | None = None) -> dict[str, str]:
    env = dict(os.environ)
    if preset is not None:
        env[PRESET_ENV] = preset
    # the kernel spec runs "python": make it this interpreter
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    # and let it import this gsh_pypde (also from a source tree that is not installed)
    env["PYTHONPATH"] = os.pathsep.join([_PACKAGE_ROOT, *filter(None, [env.get("PYTHONPATH")])])
    env.setdefault("MPLBACKEND", "Agg")
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def start(
    host: str = "127.0.0.1",
    port: int | None = None,
    *,
    notebook: str | Path | None = None,
    timeout: float = 60.0,
    preset: str | None = None,
) -> ExplorerServer:
    """Start Voila on the explorer notebook and wait until it answers.

    Args:
        host: interface to listen on (default loopback only).
        port: TCP port, 1-65535; None picks a free one.
        notebook: notebook to serve (default: the package's explorer notebook).
        timeout: seconds to wait for the server, > 0.
        preset: a preset the page opens with (:mod:`gsh_pypde.presets`).

    Raises:
        ValueError: bad port or timeout. ModuleNotFoundError: Voila is not installed
        (``pip install "gsh-pypde[notebook]"``). RuntimeError: the server did not come up
        (the message has the end of its log).
    """
    port = _check_port(port)
    if not timeout > 0:
        raise ValueError(f"timeout = {timeout!r} is out of range (allowed: timeout > 0)")
    if importlib.util.find_spec("voila") is None:
        raise ModuleNotFoundError(
            'the explorer web app needs Voila: pip install "gsh-pypde[notebook]"'
        )
    nb = notebook_path() if notebook is None else Path(notebook)
    if not nb.is_file():
        raise ValueError(f"notebook = {str(nb)!r} is not a file")
    port = _free_port(host) if port is None else port
    url_host = f"[{host}]" if ":" in host else host
    url = f"http://{url_host}:{port}/"
    log_path = Path(tempfile.mkdtemp(prefix="gsh-explore-")) / "voila.log"
    log = open(log_path, "w")  # closed by ExplorerServer.stop
    proc = subprocess.Popen(
        _voila_command(nb, host, port),
        stdout=log,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        env=_environment(preset),
        start_new_session=True,
    )
    server = ExplorerServer(url, host, port, proc, log_path, log)
    try:
        _wait_until_up(server, timeout)
    except BaseException:  # also an interrupt while waiting: no Voila left behind
        server.stop()
        raise
    _logger.debug("explorer server up at %s (log: %s)", url, log_path)
    return server


def _wait_until_up(server: ExplorerServer, timeout: float) -> None:
    """Poll the server until it answers; RuntimeError with its log if it exits or
    does not answer within ``timeout`` seconds."""
    proc = server.process
    deadline = time.monotonic() + timeout
    while not _responds(server.host, server.port):
        if proc.poll() is not None or time.monotonic() > deadline:
            why = "exited" if proc.poll() is not None else f"did not answer within {timeout:g} s"
            server.stop()
            tail = server.log_tail()
            raise RuntimeError(f"the explorer server {why}; its log ends with:\n{tail}")
        time.sleep(0.2)


def stop(server: ExplorerServer) -> None:
    """Stop a server returned by :func:`start`."""
    server.stop()


#: Signals that end :func:`serve` like Ctrl-C does (SIGINT is Python's KeyboardInterrupt).
STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name)
)


def _interrupt(signum: int, _frame: object) -> None:
    _logger.info("received %s", signal.Signals(signum).name)
    raise KeyboardInterrupt


class _StopSignals:
    """While active, SIGTERM and SIGHUP raise KeyboardInterrupt in the main thread (so
    that :func:`serve` stops its Voila child); the previous handlers come back after.
    Outside the main thread (where Python cannot set handlers) it does nothing."""

    def __enter__(self) -> _StopSignals:
        self._old: dict[int, object] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in STOP_SIGNALS:
                self._old[sig] = signal.signal(sig, _interrupt)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)


def serve(
    host: str = "127.0.0.1",
    port: int | None = None,
    open_browser: bool = False,
    *,
    notebook: str | Path | None = None,
    on_ready: Callable[[str], None] | None = None,
    timeout: float = 60.0,
    preset: str | None = None,
) -> str:
    """Run the explorer web app until interrupted (Ctrl-C); returns its address.

    Starts the server (:func:`start`), logs the address at INFO level and passes it to
    ``on_ready`` (the command line prints it there), opens it in the default browser if
    ``open_browser``, then blocks until KeyboardInterrupt (Ctrl-C, and in the main
    thread also SIGTERM and SIGHUP) or until Voila exits, and stops the server.
    """
    with _StopSignals():
        return _serve(host, port, open_browser, notebook, on_ready, timeout, preset)


def _serve(host, port, open_browser, notebook, on_ready, timeout, preset) -> str:
    server = start(host, port, notebook=notebook, timeout=timeout, preset=preset)
    try:
        _logger.info("the GSH explorer is running at %s (Ctrl-C to stop)", server.url)
        if on_ready is not None:
            on_ready(server.url)
        if open_browser:
            webbrowser.open(server.url)
        while server.running:
            time.sleep(0.5)
        _logger.warning("the explorer server exited; its log ends with:\n%s", server.log_tail())
    except KeyboardInterrupt:
        _logger.info("interrupted")
    finally:
        server.stop()
    return server.url
