"""Grids for gsh-pypde: a spectral py-pde grid on the sphere surface and its SHT layer.

.. autosummary::
   :nosignatures:

   ~sphere.SphereSurfaceGrid
   ~revolution.SurfaceOfRevolutionGrid
   ~sht.make_sht
   ~sht.make_dealiasing_sht
   ~sht.resize_coefficients
"""

from __future__ import annotations

from .revolution import SurfaceOfRevolutionGrid
from .sht import (
    SHT,
    Ducc0SHT,
    ShtnsSHT,
    available_backends,
    make_dealiasing_sht,
    make_sht,
    num_coefficients,
    resize_coefficients,
)
from .sphere import SphereSurfaceCoordinates, SphereSurfaceGrid

__all__ = [
    "SHT",
    "Ducc0SHT",
    "ShtnsSHT",
    "SphereSurfaceCoordinates",
    "SphereSurfaceGrid",
    "SurfaceOfRevolutionGrid",
    "available_backends",
    "make_dealiasing_sht",
    "make_sht",
    "num_coefficients",
    "resize_coefficients",
]
