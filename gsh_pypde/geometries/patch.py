r"""The periodic planar patch (``"planar"``).

A periodic planar patch with a flat metric and the scene's constant coefficients. For a
flat film that is the film. With a curvature (R/h given), the coefficients are those of
a sphere of that radius (Table 1: :math:`b, \Gamma_1, \Gamma_2` and the
:math:`\kappa^2` parts of :math:`\gamma_0` and :math:`a`), but the metric stays flat
and the patch periodic: it is a model of the curvature's effect on the local pattern
selection, not a piece of the sphere. It drops the curvature of the Laplacian (the
sphere's spectrum :math:`l(l+1)/R^2` against :math:`k^2`) and the topology (a closed
sphere forces twelve five-fold defects), and the default patch of about
:data:`PATCH_WAVELENGTHS` wavelengths is not small against R (at R/h = 40, eta 0.328 it
is 2.7 R wide). Measured against the sphere: labels and amplitudes agree to 1-4 % for
R/h >= 40, while at R/h = 20 the patch overestimates the hexagon amplitude by 25 % (see
:mod:`gsh_pypde.workflows.scans`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pde as pypde

from ..grids import fft_size
from ..parameters import GSHParameters
from .base import Built, Footprint, Geometry, GeometryOptions, Numerics, option, register
from .cost import BYTES_PER_POINT

__all__ = ["PATCH_WAVELENGTHS", "POINTS_PER_WAVELENGTH", "Planar", "choose_planar_grid"]

#: Default resolution: points per planar wavelength (spectral accuracy makes 8 enough
#: for energies and amplitudes to about 1e-3; see benchmarks/accuracy_speed.py).
POINTS_PER_WAVELENGTH = 8

#: Default planar patch size in wavelengths.
PATCH_WAVELENGTHS = 12


def choose_planar_grid(
    params: GSHParameters,
    size: float | None,
    n: int | None,
    *,
    ppw: float = POINTS_PER_WAVELENGTH,
) -> tuple[tuple[float, float], tuple[int, int], str]:
    r"""Patch lengths and points from the wavelength, and a sentence saying why.

    The patch is commensurate with the ideal hexagonal lattice of wavenumber
    :math:`k_c` (SI Eq. 71, periods :math:`4\pi/k_c` along x and
    :math:`4\pi/(\sqrt3 k_c)` along y), so that hexagons and stripes along x both fit
    without strain: ``size`` is the approximate side, rounded to whole lattice cells.
    ``n`` (points along x) defaults to ``ppw`` points per wavelength; y gets the same
    spacing as closely as an FFT-friendly count allows.
    """
    k = params.k_c
    lam = params.wavelength
    cell_x, cell_y = 4 * math.pi / k, 4 * math.pi / (math.sqrt(3) * k)
    if size is None:
        size = PATCH_WAVELENGTHS * lam
        why_size = f"about {PATCH_WAVELENGTHS} wavelengths"
    else:
        why_size = f"about the given {size:.4g} h"
    mx = max(1, round(size / cell_x))
    my = max(1, round(size / cell_y))
    if size < 0.5 * min(cell_x, cell_y):
        why_size = f"the given {size:.4g} h rounded up to one hexagon cell of the wavelength"
    Lx, Ly = mx * cell_x, my * cell_y
    if n is None:
        nx = fft_size(math.ceil(ppw * Lx / lam))
        why_n = f"{ppw:g} points per wavelength, FFT-friendly"
    else:
        nx = int(n)
        why_n = "given"
    ny = fft_size(math.ceil(nx * Ly / Lx))
    reason = (
        f"patch {Lx:.4g} x {Ly:.4g} h ({why_size}, {mx} x {my} hexagon cells), grid "
        f"{nx} x {ny} ({why_n}): dx = {Lx / nx:.3g} h, {nx * lam / Lx:.3g} points per "
        f"wavelength lambda = {lam:.4g} h"
    )
    return (Lx, Ly), (nx, ny), reason


@dataclass(frozen=True)
class PatchOptions(GeometryOptions):
    """Options of the planar patch."""

    size: float | None = option(
        help=f"patch side in units of h, rounded to whole hexagon cells (default "
        f"{PATCH_WAVELENGTHS} wavelengths)"
    )
    n: int | None = option(
        help=f"grid points along x (default {POINTS_PER_WAVELENGTH} per wavelength)",
        kind="int",
        minimum=4,
    )


@register
class Planar(Geometry):
    """Periodic planar patch (module docstring)."""

    name = "planar"
    summary = "periodic planar patch (flat metric; with R/h, a sphere's coefficients)"
    Options = PatchOptions

    def footprint(
        self, params: GSHParameters, options: PatchOptions, numerics: Numerics
    ) -> Footprint:
        (Lx, _), (nx, ny), _ = choose_planar_grid(params, options.size, options.n, ppw=numerics.ppw)
        return Footprint(
            points=nx * ny,
            bytes=BYTES_PER_POINT["patch"] * nx * ny,
            resolution=nx * params.wavelength / Lx,
            finest=4.0 * POINTS_PER_WAVELENGTH,
            flag="n" if options.n is not None else "size",
            measure="points per wavelength",
        )

    def build(self, params: GSHParameters, options: PatchOptions, numerics: Numerics) -> Built:
        (Lx, Ly), (nx, ny), reason = choose_planar_grid(
            params, options.size, options.n, ppw=numerics.ppw
        )
        grid = pypde.CartesianGrid([[0, Lx], [0, Ly]], [nx, ny], periodic=True)
        if params.radius is not None:
            description = (
                f"periodic planar patch {Lx:.4g} x {Ly:.4g} h with the constant coefficients "
                f"of a sphere R/h = {params.radius:.4g} on a flat metric: a model of the "
                "curvature's effect on the local pattern, not a piece of the sphere (the "
                f"patch is {Lx / params.radius:.2g} R wide; no metric curvature, no "
                "topological defects; use geometry 'sphere' for the shell)"
            )
        else:
            description = f"periodic planar patch {Lx:.4g} x {Ly:.4g} h of a flat film"
        resolution = {
            "lengths": [Lx, Ly],
            "shape": [nx, ny],
            "dx": Lx / nx,
            "points_per_wavelength": nx * params.wavelength / Lx,
            "reason": reason,
        }
        return Built(grid, description, resolution)
