"""Interactive explorer of the GSH wrinkling theory, for notebooks and the browser.

In a notebook (``pip install "gsh-pypde[notebook]"``)::

    from gsh_pypde.explore import explorer
    explorer()

shows sliders for the material (eta, nu), the curvature (R/h) and the excess stress
Sigma_e, one choice of what is simulated (a flat film, the coefficients of a curved film
on a flat patch, or the sphere), a theory read-out that follows them at once
(coefficients, wavelength, normal form, predicted phase, the scene's place on the Fig. 3
diagram, regime warnings, what a run simulates), and buttons that run a small live
simulation (in the paper's colours with simulated time, energy and amplitude), the
same material as a flat film and on the sphere side by side, or a stress ramp that draws
a hysteresis loop point by point. After every run the end state is measured against the
theory (wavelength, morphology, amplitude).

Without Jupyter, :func:`serve` (``gsh-pypde explore``) starts a local web app, Voila
serving the same explorer.

Modules:

* :mod:`~gsh_pypde.explore.readout`: the read-out as pure functions (no widgets);
* :mod:`~gsh_pypde.explore.compare`: a run's end state against the theory (pure);
* :mod:`~gsh_pypde.explore.live`: the simulations in a background thread;
* :mod:`~gsh_pypde.explore.frames`: the pictures (PNG via matplotlib's Agg);
* :mod:`~gsh_pypde.explore.widgets`: the ipywidgets interface (imported on first use of
  :class:`Explorer` / :func:`explorer`, so the rest works without the extra);
* :mod:`~gsh_pypde.explore.server`: the web app.
"""

from __future__ import annotations

from typing import Any

from .compare import RunComparison, compare_run, comparison_text
from .live import LiveRun, RampSettings, RunSettings, SideBySide, StressRamp
from .readout import Readout, Scene, compute_readout, readout_html, readout_text
from .server import ExplorerServer, notebook_path, serve, start, stop

__all__ = [
    "Explorer",
    "ExplorerServer",
    "LiveRun",
    "RampSettings",
    "Readout",
    "RunComparison",
    "RunSettings",
    "Scene",
    "SideBySide",
    "StressRamp",
    "compare_run",
    "comparison_text",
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
