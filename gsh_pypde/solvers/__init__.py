"""The time stepper of :class:`~gsh_pypde.pde.GSHPDE`: one solver for every surface.

:class:`~.spectral.SpectralETDSolver` (registered with py-pde as ``"spectral_etd"``)
runs on the spectral discretisation of any supported grid, with the ETD schemes of
:mod:`~.etd` (registered by name) and the step controller and blow-up guard of
:mod:`~.control`.

.. autosummary::
   :nosignatures:

   ~spectral.SpectralETDSolver
   ~control.StepController
   ~control.SimulationDivergedError
   ~control.SimulationInterrupted
   ~etd.SCHEMES
   ~etd.phi_functions
"""

from __future__ import annotations

from .control import (
    BlowUpGuard,
    SimulationDivergedError,
    SimulationInterrupted,
    SimulationStopped,
    StepController,
    amplitude_scale,
)
from .etd import DEFAULT_SCHEME, ETDRK2, ETDRK4, SCHEMES, ETDScheme, phi_functions, register_scheme
from .spectral import DEFAULT_DEALIAS, DEFAULT_TOLERANCE, SpectralETDSolver

__all__ = [
    "DEFAULT_DEALIAS",
    "DEFAULT_SCHEME",
    "DEFAULT_TOLERANCE",
    "ETDRK2",
    "ETDRK4",
    "SCHEMES",
    "BlowUpGuard",
    "ETDScheme",
    "SimulationDivergedError",
    "SimulationInterrupted",
    "SimulationStopped",
    "SpectralETDSolver",
    "StepController",
    "amplitude_scale",
    "phi_functions",
    "register_scheme",
]
