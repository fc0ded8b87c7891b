"""gsh-pypde: generalized Swift-Hohenberg wrinkling of curved bilayers, built on py-pde.

The public API is importable from here, as py-pde's is from ``pde``::

    from gsh_pypde import GSHParameters, GSHPDE, SphereSurfaceGrid, run_scene

Layers, each knowing only those below it:

* :mod:`~gsh_pypde.tools` (validation, safe file output), :mod:`~gsh_pypde.theory`,
  :mod:`~gsh_pypde.parameters` (material and geometry to coefficients, closed forms,
  regimes);
* :mod:`~gsh_pypde.grids`: py-pde grids (sphere surface, surface of revolution, triangle
  mesh) and the discretisation (basis) of every supported grid;
* :mod:`~gsh_pypde.pde`: the one GSH model, :class:`GSHPDE`, for every grid;
* :mod:`~gsh_pypde.solvers`: one stepper and step controller (``"spectral_etd"``:
  exponential schemes, IMEX on meshes) for every basis, and steady states with their
  continuation and stability (:mod:`~gsh_pypde.solvers.steady`);
* :mod:`~gsh_pypde.trackers`, :mod:`~gsh_pypde.morphology`, :mod:`~gsh_pypde.plotting`;
* :mod:`~gsh_pypde.workflows` (run, sweep, scan, continuation), the named scenes of
  :mod:`~gsh_pypde.presets`, and :mod:`~gsh_pypde.cli`.

The workflows, the morphology analysis and the plots are loaded on first use, so that
``import gsh_pypde`` stays fast.
"""

from __future__ import annotations

import importlib
from typing import Any

from . import grids, solvers, theory, tools
from .constants import C1_DEFAULT
from .grids import (
    FourierBasis,
    MeshBasis,
    MeshGrid,
    RadialBasis,
    RevolutionBasis,
    Sphere,
    SphereBasis,
    SphereSurfaceGrid,
    Spheroid,
    SurfaceOfRevolutionGrid,
    Torus,
    basis_for_grid,
    capsule,
    ellipsoid,
    field_extrema,
    icosphere,
)
from .parameters import (
    CurvatureExpansionWarning,
    GSHParameters,
    NormalForm,
    StiffnessRatioWarning,
    curvature_coefficients,
    params_from_scene,
    surface_coefficients,
)
from .pde import GSHPDE
from .solvers import (
    SimulationDivergedError,
    SimulationInterrupted,
    SpectralETDSolver,
    StepController,
)
from .trackers import EnergyTracker, MorphologyTracker, SteadyStateTracker

__version__ = "0.2.0"

#: names loaded on first use: name -> module
_LAZY = {
    "analyze": "gsh_pypde.morphology",
    "classify": "gsh_pypde.morphology",
    "regional_morphology": "gsh_pypde.morphology",
    "MorphologyResult": "gsh_pypde.morphology",
    "RegionalMorphology": "gsh_pypde.morphology",
    "geometries": "gsh_pypde.geometries",
    "morphology": "gsh_pypde.morphology",
    "plotting": "gsh_pypde.plotting",
    "workflows": "gsh_pypde.workflows",
    "RunConfig": "gsh_pypde.workflows",
    "RunResult": "gsh_pypde.workflows",
    "run_scene": "gsh_pypde.workflows",
    "SweepSpec": "gsh_pypde.workflows",
    "sweep": "gsh_pypde.workflows",
    "ScanSpec": "gsh_pypde.workflows",
    "scan": "gsh_pypde.workflows",
    "RunMonitor": "gsh_pypde.workflows",
    "ContinuationSpec": "gsh_pypde.workflows.continuation",
    "run_continuation": "gsh_pypde.workflows.continuation",
    "FrontRun": "gsh_pypde.workflows.fronts",
    "depinning_stresses": "gsh_pypde.workflows.fronts",
    "front_velocity": "gsh_pypde.workflows.fronts",
    "plot_thresholds": "gsh_pypde.plotting",
    "SteadyProblem": "gsh_pypde.solvers.steady",
    "newton": "gsh_pypde.solvers.steady",
    "continue_branch": "gsh_pypde.solvers.steady",
    "stability": "gsh_pypde.solvers.steady",
    "Preset": "gsh_pypde.presets",
    "apply_preset": "gsh_pypde.presets",
    "get_preset": "gsh_pypde.presets",
    "list_presets": "gsh_pypde.presets",
    "presets": "gsh_pypde.presets",
    "FitC1Result": "gsh_pypde.fitting",
    "Observation": "gsh_pypde.fitting",
    "fit_c1": "gsh_pypde.fitting",
    "plot_fit_c1": "gsh_pypde.plotting",
    "plot_formation_diagram": "gsh_pypde.plotting",
    "formation_boundaries": "gsh_pypde.morphology.boundaries",
    "read_observations": "gsh_pypde.fitting",
}

__all__ = [
    "C1_DEFAULT",
    "ContinuationSpec",
    "GSHPDE",
    "CurvatureExpansionWarning",
    "EnergyTracker",
    "FitC1Result",
    "FrontRun",
    "FourierBasis",
    "GSHParameters",
    "MeshBasis",
    "MeshGrid",
    "MorphologyResult",
    "MorphologyTracker",
    "NormalForm",
    "RadialBasis",
    "Preset",
    "Observation",
    "RegionalMorphology",
    "RevolutionBasis",
    "RunConfig",
    "RunMonitor",
    "RunResult",
    "ScanSpec",
    "SimulationDivergedError",
    "SimulationInterrupted",
    "SpectralETDSolver",
    "SteadyProblem",
    "Sphere",
    "SphereBasis",
    "SphereSurfaceGrid",
    "Spheroid",
    "SteadyStateTracker",
    "StepController",
    "StiffnessRatioWarning",
    "SurfaceOfRevolutionGrid",
    "SweepSpec",
    "Torus",
    "__version__",
    "analyze",
    "apply_preset",
    "basis_for_grid",
    "capsule",
    "classify",
    "continue_branch",
    "depinning_stresses",
    "ellipsoid",
    "field_extrema",
    "get_preset",
    "fit_c1",
    "formation_boundaries",
    "front_velocity",
    "geometries",
    "grids",
    "icosphere",
    "list_presets",
    "morphology",
    "newton",
    "params_from_scene",
    "curvature_coefficients",
    "surface_coefficients",
    "plot_fit_c1",
    "plot_formation_diagram",
    "plot_thresholds",
    "plotting",
    "presets",
    "read_observations",
    "regional_morphology",
    "run_continuation",
    "run_scene",
    "scan",
    "solvers",
    "stability",
    "sweep",
    "theory",
    "tools",
    "workflows",
]


def __getattr__(name: str) -> Any:
    """Load the workflows, the morphology analysis and the plots on first use."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'gsh_pypde' has no attribute {name!r}")
    mod = importlib.import_module(module)
    value = mod if module.endswith("." + name) else getattr(mod, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
