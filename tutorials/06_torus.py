# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tutorial 6: wrinkles on a torus, where the curvature varies
#
# On a sphere the curvature is the same everywhere, so the symmetry-breaking terms of
# the GSH equation are constants. On a torus they are not: the outer half
# ($\cos\theta_2 > 0$) is curved like a sphere (Gaussian curvature $\mathcal K > 0$),
# the inner half is a saddle ($\mathcal K < 0$). The paper's SI (Eq. 34, Fig. S2)
# predicts that when the excess stress grows, hexagons give way to labyrinths **first
# in the saddle region**.
#
# Here the same model as on the sphere, `gsh_pypde.GSHPDE`, takes its curvature terms
# from the surface's metric $a_{\alpha\beta}$ and curvature tensor $b_{\alpha\beta}$
# (`gsh_pypde.grids.surfaces`); the grid is Fourier in both angles
# (`gsh_pypde.grids.SurfaceOfRevolutionGrid`) and the same exponential stepper as on
# the sphere treats the stiff $\Delta^2$ exactly. The runs go through the same
# `run_scene` as every other geometry.

# %%
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from gsh_pypde.geometries import DEFAULT_TORUS
from gsh_pypde.grids import SurfaceOfRevolutionGrid, Torus
from gsh_pypde.workflows import RunConfig, run_scene

FAST = os.environ.get("GSH_TUTORIAL_FAST") == "1"
FULL = os.environ.get("GSH_TUTORIAL_FULL") == "1" and not FAST
FIGDIR = Path(os.environ.get("GSH_TUTORIAL_FIGDIR", "tutorial_figures"))

# default (and FAST): the draft preset (6 points per wavelength), t = 6000 and the two
# clear-cut stresses, under a minute; GSH_TUTORIAL_FULL=1: the standard preset (8 points
# per wavelength, 531 x 91 grid), t = 20000 and all three stresses of Fig. S2, with the
# bistable a = 0.016 where the saddle goes first (about 5 minutes on one core)
ACCURACY = "standard" if FULL else "draft"
T_END = 20000.0 if FULL else 6000.0
A_VALUES = (0.017, 0.016, 0.007) if FULL else (0.017, 0.007)
R1, R2 = DEFAULT_TORUS["R1"], DEFAULT_TORUS["R2"]
FIG_S2 = {"gamma0": -0.079, "c": 0.075, "nu": 0.5}

# %% [markdown]
# ## The geometry
#
# The torus $R_1 = 80$, $R_2 = 16$ (units of the film thickness). The mean curvature
# is $\mathcal H = -\tfrac12(\cos\theta_2/(R_1 + R_2\cos\theta_2) + 1/R_2)$ and the
# Gaussian curvature integrates to zero (Gauss-Bonnet, Euler characteristic 0).

# %%
torus = Torus(R1, R2)
grid = SurfaceOfRevolutionGrid(torus, 33, 65)
geo = grid.geometry
print(f"area / (4 pi^2 R1 R2) = {grid.volume / (4 * np.pi**2 * torus.R1 * torus.R2):.15f}")
print(f"integral of K = {grid.integrate_data(geo.gaussian_curvature):.2e}")
print(f"H outer equator = {geo.mean_curvature[0, 0]:.4f}, inner = {geo.mean_curvature[0, 32]:.4f}")

# %% [markdown]
# ## The runs
#
# The raw coefficients of Fig. S2: $\gamma_0 = -0.079$, $c = 0.075$, $\nu = 0.5$ and
# $a = 0.017, 0.016, 0.007$ (increasing excess stress). Each run starts from small
# noise. The morphology of a torus field (`gsh_pypde.morphology.regional_morphology`)
# reports two measures for the inner and the outer half: the fraction of the inward
# area in isolated dimples (1: hexagons, 0: labyrinth) and the local stripe order
# (coherence of the structure tensor of grad u over a wavelength: near 0 for hexagons,
# near 1 for parallel stripes).


# %%
def summary_line(a, summary):
    regions = summary["morphology"]["regions"]
    parts = [
        f"{name}: {r['label']} (dimple area {r['dimple_area_fraction']:.2f}, "
        f"coherence {r['stripe_coherence']:.2f})"
        for name, r in regions.items()
    ]
    return f"a = {a:g}; " + "; ".join(parts)


results = {}
for a in A_VALUES:
    tic = time.perf_counter()
    config = RunConfig(
        geometry="torus",
        scene={**FIG_S2, "a": a},
        t_end=T_END,
        accuracy=ACCURACY,
        steady_rtol=0.0,
    )
    results[a] = run_scene(config)
    print(f"{summary_line(a, results[a].summary)}  [{time.perf_counter() - tic:.0f} s]")

# %% [markdown]
# Measured at the full settings (`GSH_TUTORIAL_FULL=1`: 531 x 91 grid, t = 20000, about
# 25-90 s per run),
# dimple area fraction inner / outer:
#
# | a     | seed 0      | seed 1      | seed 2      |
# |-------|-------------|-------------|-------------|
# | 0.017 | 1.00 / 1.00 | 1.00 / 1.00 |             |
# | 0.016 | 0.79 / 1.00 | 1.00 / 1.00 | 0.71 / 1.00 |
# | 0.015 | 0.33 / 0.88 | 0.43 / 0.90 | 0.17 / 0.86 |
# | 0.014 | 0.15 / 0.59 |             |             |
# | 0.012 | 0.00 / 0.01 |             |             |
# | 0.007 | 0.01 / 0.01 |             |             |
#
# Hexagons first give way to stripes in the saddle region, as in Fig. S2b; at
# a = 0.016 the outcome from noise depends on the seed (a bistable band). Started
# from the a = 0.007 labyrinth instead, a = 0.016 ends with 0.44 / 0.95: the outer
# half turns back into hexagons, the saddle keeps its stripes.


# %%
def plot_runs(path=None):
    """Shaded 3D views of the final patterns (inward red, outward blue); from 45 deg
    above the ring the saddle side of its far half is in view."""
    from gsh_pypde.plotting import new_figure, plot_torus_3d, show

    n = len(results)
    fig = new_figure(6 * n, 4.2)
    for i, (a, r) in enumerate(results.items()):
        ax = fig.add_subplot(1, n, i + 1)
        title = f"a = {a}: {r.summary['morphology']['description']}"
        plot_torus_3d(r.state, ax=ax, title=title, colorbar=False, npix=600)
    if path is not None:
        fig.savefig(path, dpi=110)
    show(fig)  # inline in a notebook
    return fig


# %%
if __name__ == "__main__":
    FIGDIR.mkdir(parents=True, exist_ok=True)
    plot_runs(FIGDIR / "06_torus.png")

# %% [markdown]
# ## The key result
#
# Inner and outer labels for each stress, lowest stress first.

# %%
labels = []
for r in results.values():
    regions = r.summary["morphology"]["regions"]
    labels.append(f"{regions['inner']['label']}/{regions['outer']['label']}")
print(f"RESULT: labels = {','.join(labels)}")
