"""gsh-pypde: generalized Swift-Hohenberg wrinkling of curved bilayers, built on py-pde.

The data flow is parameters -> PDE -> grid -> solver -> trackers -> analysis -> plots:

* :mod:`gsh_pypde.parameters` maps material and geometry to the GSH coefficients;
* :mod:`gsh_pypde.theory` holds the closed-form predictions (phases, amplitudes,
  hysteresis).
"""

from __future__ import annotations

from . import theory
from .parameters import (
    C1_DEFAULT,
    CurvatureExpansionWarning,
    GSHParameters,
    NormalForm,
    StiffnessRatioWarning,
    params_from_scene,
)

__version__ = "0.1.0"

__all__ = [
    "C1_DEFAULT",
    "CurvatureExpansionWarning",
    "GSHParameters",
    "NormalForm",
    "StiffnessRatioWarning",
    "params_from_scene",
    "theory",
    "__version__",
]
