"""Solvers for :class:`~gsh_pypde.pde.GSHPDE`: exponential spectral steppers.

Importing this package registers :class:`~.spectral.SpectralETDSolver` with py-pde under
the name ``"spectral_etd"`` and the Fourier basis for periodic ``CartesianGrid``.

.. autosummary::
   :nosignatures:

   ~spectral.SpectralETDSolver
   ~spectral.SimulationDivergedError
   ~spectral.phi_functions
   ~basis.SpectralBasis
   ~basis.FourierBasis
   ~basis.register_basis
   ~basis.basis_for_grid
"""

from __future__ import annotations

# importing these registers the sphere basis and the "revolution_etd" torus solver
from . import revolution, sphere_basis  # noqa: F401
from .basis import (
    DEALIAS_OPTIONS,
    FourierBasis,
    SpectralBasis,
    basis_for_grid,
    parse_dealias,
    register_basis,
    spectral_energy,
)
from .spectral import SCHEMES, SimulationDivergedError, SpectralETDSolver, phi_functions

__all__ = [
    "DEALIAS_OPTIONS",
    "SCHEMES",
    "FourierBasis",
    "SimulationDivergedError",
    "SpectralBasis",
    "SpectralETDSolver",
    "basis_for_grid",
    "parse_dealias",
    "phi_functions",
    "register_basis",
    "spectral_energy",
]
