"""The public API: importable from ``gsh_pypde`` like py-pde's from ``pde``, cheap to import."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import gsh_pypde

PUBLIC = (
    "GSHPDE GSHParameters SphereSurfaceGrid SurfaceOfRevolutionGrid Torus SpectralETDSolver "
    "EnergyTracker SteadyStateTracker MorphologyTracker analyze classify regional_morphology "
    "run_scene RunConfig sweep SweepSpec scan ScanSpec RunMonitor SimulationDivergedError "
    "SimulationInterrupted StepController basis_for_grid MeshGrid MeshBasis icosphere "
    "ellipsoid capsule ContinuationSpec run_continuation SteadyProblem "
    "newton continue_branch stability"
).split()

SUBPACKAGES = ("grids", "solvers", "morphology", "workflows", "tools", "workflows.scans")


@pytest.mark.parametrize("name", PUBLIC)
def test_public_names(name):
    obj = getattr(gsh_pypde, name)
    assert name in gsh_pypde.__all__ and obj is not None
    # the top-level name is the object of the defining module, not a copy
    assert getattr(importlib.import_module(obj.__module__), name) is obj


@pytest.mark.parametrize("sub", SUBPACKAGES)
def test_every_subpackage_lists_its_names(sub):
    mod = importlib.import_module(f"gsh_pypde.{sub}")
    assert mod.__all__ and all(hasattr(mod, n) for n in mod.__all__)


def test_import_is_light():
    """``import gsh_pypde`` loads the core (py-pde, grids, model, solver, trackers) but
    not the workflows, the plots or matplotlib's pyplot: they load on first use."""
    code = (
        "import sys, gsh_pypde\n"
        "heavy = ['gsh_pypde.workflows', 'gsh_pypde.plotting', 'matplotlib.pyplot', "
        "'gsh_pypde.explore']\n"
        "print([m for m in heavy if m in sys.modules])\n"
        "gsh_pypde.run_scene\n"
        "print('gsh_pypde.workflows' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    lines = out.stdout.strip().splitlines()
    assert lines[-2] == "[]" and lines[-1] == "True", out.stdout


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute"):
        gsh_pypde.nonexistent  # noqa: B018


def test_solve_refuses_a_complex_field_and_a_sphere_of_another_radius():
    """Regression: parameters of R/h = 40 ran on a sphere grid of radius 80 without a
    word, and a complex field failed with a TypeError deep in the transforms."""
    import numpy as np
    import pde
    import pytest

    from gsh_pypde import GSHPDE, GSHParameters, SphereSurfaceGrid

    p = GSHParameters.from_dimensionless(eta=0.328, kappa=1 / 40, sigma_e=1.0)
    far = pde.ScalarField(SphereSurfaceGrid(radius=80, lmax=16), 0.0)
    with pytest.raises(ValueError, match="R/h = 40, but the grid is a sphere of radius 80"):
        GSHPDE(p).solve(far, t_range=1.0, solver="spectral_etd", tracker=None)
    grid = SphereSurfaceGrid(radius=40, lmax=16)
    with pytest.raises(ValueError, match="complex values"):
        GSHPDE(p).solve(
            pde.ScalarField(grid, np.zeros(grid.shape, complex)),
            t_range=1.0,
            solver="spectral_etd",
            tracker=None,
        )
