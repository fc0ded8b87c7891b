"""Figures: wrinkle maps, 3D views of curved surfaces, phase and bifurcation diagrams.

Colours follow the paper: inward displacement (u < 0) red, outward (u > 0) blue, on a
colour scale symmetric about u = 0 so that white is the undeformed film. Made for a
projector: figures at :data:`FIGURE_DPI` (200) dots per inch, units on every axis,
titles that name the scene (:func:`scene_title`).

Every function draws on the ``ax`` it is given, or on a new
:class:`matplotlib.figure.Figure` (no pyplot, no backend switching), and returns the
figure; save it with ``fig.savefig(...)`` (at the figure's dpi).

Modules, by concern (everything is re-exported here):

* :mod:`~gsh_pypde.plotting.style`: colours, resolution, labels, titles;
* :mod:`~gsh_pypde.plotting.surfaces`: a field on a planar patch, a sphere, a surface
  of revolution (torus, spheroid), a mesh or in a ball, and :func:`plot_run` for any of
  them (chosen by :func:`gsh_pypde.grids.grid_view`);
* :mod:`~gsh_pypde.plotting.diagrams`: the paper's Fig. 3 phase diagram and Fig. 4
  bifurcation (hysteresis) diagram;
* :mod:`~gsh_pypde.plotting.formation`: what forms from noise over R/h and Sigma_e
  (scan labels of every seed, boundaries with their spread, other thresholds);
* :mod:`~gsh_pypde.plotting.workflow_figures`: sweeps, scans and continuation;
* :mod:`~gsh_pypde.plotting.thresholds`: the thresholds over R/h with the Maxwell points
  and the depinning band of fronts (:func:`plot_thresholds`);
* :mod:`~gsh_pypde.plotting.frames`: live frames (the live view, movies, the explorer).
"""

from __future__ import annotations

from .diagrams import THRESHOLDS, plot_bifurcation, plot_fit_c1, plot_phase_diagram
from .formation import plot_formation_diagram
from .style import (
    DIRECTION_STYLES,
    FIGURE_DPI,
    PHASE_COLOURS,
    U_LABEL,
    WRINKLE_CMAP,
    new_figure,
    scene_title,
    show,
    symmetric_norm,
)
from .surfaces import (
    GLOBE_NPIX,
    MAP_WIDTH,
    REVOLUTION_NPIX,
    TORUS_NPIX,
    plot_field,
    plot_mesh_3d,
    plot_revolution_3d,
    plot_revolution_map,
    plot_run,
    plot_sphere_3d,
    plot_sphere_map,
    plot_sphere_zoom,
    plot_torus_3d,
    plot_torus_map,
    surface_label,
)
from .thresholds import plot_thresholds
from .workflow_figures import plot_continuation, plot_scan, plot_sweep, plot_threshold_diagram

__all__ = [
    "plot_fit_c1",
    "DIRECTION_STYLES",
    "FIGURE_DPI",
    "GLOBE_NPIX",
    "MAP_WIDTH",
    "PHASE_COLOURS",
    "REVOLUTION_NPIX",
    "THRESHOLDS",
    "TORUS_NPIX",
    "U_LABEL",
    "WRINKLE_CMAP",
    "new_figure",
    "plot_bifurcation",
    "plot_continuation",
    "plot_field",
    "plot_formation_diagram",
    "plot_mesh_3d",
    "plot_phase_diagram",
    "plot_revolution_3d",
    "plot_revolution_map",
    "plot_run",
    "plot_scan",
    "plot_sphere_3d",
    "plot_sphere_map",
    "plot_sphere_zoom",
    "plot_sweep",
    "plot_threshold_diagram",
    "plot_thresholds",
    "plot_torus_3d",
    "plot_torus_map",
    "scene_title",
    "show",
    "surface_label",
    "symmetric_norm",
]
