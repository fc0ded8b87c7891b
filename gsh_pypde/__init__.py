"""gsh-pypde: generalized Swift-Hohenberg wrinkling of curved bilayers, built on py-pde.

The data flow is parameters -> PDE -> grid -> solver -> trackers -> analysis -> plots:

* :mod:`gsh_pypde.parameters` maps material and geometry to the GSH coefficients;
* :mod:`gsh_pypde.theory` holds the closed-form predictions (phases, amplitudes,
  hysteresis);
* :mod:`gsh_pypde.pde` is the equation for py-pde, :mod:`gsh_pypde.grids` the sphere
  surface grid, :mod:`gsh_pypde.solvers` the stiff-stable spectral solver (importing
  the package registers it with py-pde as ``"spectral_etd"``);
* :mod:`gsh_pypde.trackers`, :mod:`gsh_pypde.morphology`, :mod:`gsh_pypde.plotting`
  and :mod:`gsh_pypde.workflows` (runs, sweeps, scans) build on them.
"""

from __future__ import annotations

from . import solvers, theory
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
    "solvers",
    "theory",
    "__version__",
]
