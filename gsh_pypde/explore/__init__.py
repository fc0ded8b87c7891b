"""Interactive explorer of the GSH wrinkling theory, for notebooks and the browser.

In a notebook (``pip install "gsh-pypde[notebook]"``)::

    from gsh_pypde.explore import explorer
    explorer()

shows sliders for the material (eta, nu), the curvature (R/h or planar) and the excess
stress Sigma_e, a theory read-out that follows them at once (coefficients, wavelength,
normal form, predicted phase, the scene's place on the Fig. 3 diagram, regime warnings),
and buttons that run a small live simulation (sphere or planar patch, in the paper's
colours with simulated time, energy and amplitude) or a stress ramp that draws a
hysteresis loop point by point.

Without Jupyter, :func:`serve` (``gsh-pypde explore``) starts a local web app, Voila
serving the same explorer.

Modules:

* :mod:`~gsh_pypde.explore.readout`: the read-out as pure functions (no widgets);
* :mod:`~gsh_pypde.explore.live`: the simulations in a background thread;
* :mod:`~gsh_pypde.explore.frames`: the pictures (PNG via matplotlib's Agg);
* :mod:`~gsh_pypde.explore.widgets`: the ipywidgets interface (imported on first use of
  :class:`Explorer` / :func:`explorer`, so the rest works without the extra);
* :mod:`~gsh_pypde.explore.server`: the web app.
"""

from __future__ import annotations

from typing import Any

from .live import LiveRun, RampSettings, RunSettings, StressRamp
from .readout import Readout, Scene, compute_readout, readout_html, readout_text
from .server import ExplorerServer, notebook_path, serve, start, stop

__all__ = [
    "Explorer",
    "ExplorerServer",
    "LiveRun",
    "RampSettings",
    "Readout",
    "RunSettings",
    "Scene",
    "StressRamp",
    "compute_readout",
    "explorer",
    "notebook_path",
    "readout_html",
    "readout_text",
    "serve",
    "start",
    "stop",
]

_WIDGETS = ("Explorer", "explorer")


def __getattr__(name: str) -> Any:
    # the widget layer needs ipywidgets (the "notebook" extra): import it on first use
    if name in _WIDGETS:
        try:
            from . import widgets
        except ModuleNotFoundError as err:
            raise ModuleNotFoundError(
                f'{name} needs ipywidgets: pip install "gsh-pypde[notebook]" ({err})'
            ) from err
        return getattr(widgets, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
