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
