"""The parts of gsh-pypde the explorer builds on, imported in one place.

The explorer uses only public routes of the package: parameters and theory for the
read-out, the plotting conventions and surface views, the movie writer, the grid and run
helpers of the workflows, the equation and the morphology analysis. Should any of them
move, only this module changes.
"""

from __future__ import annotations

from .. import theory
from ..live import MovieFile
from ..morphology import analyze as analyze_morphology
from ..parameters import (
    C1_DEFAULT,
    DEFAULT_SCENE,
    ETA_WARN,
    VALIDITY_WARN,
    CurvatureExpansionWarning,
    GSHParameters,
    StiffnessRatioWarning,
    params_from_scene,
)
from ..pde import GSHPDE
from ..plotting import (
    DIRECTION_STYLES,
    PHASE_COLOURS,
    U_LABEL,
    WRINKLE_CMAP,
    plot_bifurcation,
    plot_phase_diagram,
)
from ..presets import Preset, get_preset, list_presets
from ..workflows.simulate import (
    ACCURACY_PRESETS,
    SolverOptions,
    UnderResolvedWarning,
    evolve,
    make_grid,
    random_state,
)

__all__ = [
    "ACCURACY_PRESETS",
    "C1_DEFAULT",
    "DEFAULT_SCENE",
    "DIRECTION_STYLES",
    "ETA_WARN",
    "GSHPDE",
    "PHASE_COLOURS",
    "Preset",
    "VALIDITY_WARN",
    "WRINKLE_CMAP",
    "CurvatureExpansionWarning",
    "GSHParameters",
    "MovieFile",
    "SolverOptions",
    "StiffnessRatioWarning",
    "U_LABEL",
    "UnderResolvedWarning",
    "analyze_morphology",
    "evolve",
    "get_preset",
    "list_presets",
    "make_grid",
    "params_from_scene",
    "plot_bifurcation",
    "plot_phase_diagram",
    "random_state",
    "theory",
]
