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
# Here the general equation is written from the surface's metric $a_{\alpha\beta}$ and
# curvature tensor $b_{\alpha\beta}$ (`gsh_pypde.surfaces.SurfaceGSH`), discretised
# with Fourier series in both angles (`gsh_pypde.grids.revolution`) and stepped with
# an exponential integrator that treats the stiff $\Delta^2$ exactly
# (`gsh_pypde.solvers.revolution`).

# %%
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from gsh_pypde.grids.revolution import SurfaceOfRevolutionGrid
from gsh_pypde.surfaces import Torus
from gsh_pypde.workflows.torus import FIG_S2, run_torus, summary_line

FAST = os.environ.get("GSH_TUTORIAL_FAST") == "1"
FIGDIR = Path(os.environ.get("GSH_TUTORIAL_FIGDIR", "tutorial_figures"))

# FAST: 6 points per wavelength, t = 6000 and only the two clear-cut stresses;
# full: 8 points per wavelength (531 x 91 grid), t = 20000, all three of Fig. S2
PPW = 6.0 if FAST else 8.0
T_END = 6000.0 if FAST else 20000.0
A_VALUES = (0.017, 0.007) if FAST else FIG_S2["a_values"]

# %% [markdown]
# ## The geometry
#
# The torus $R_1 = 80$, $R_2 = 16$ (units of the film thickness). The mean curvature
# is $\mathcal H = -\tfrac12(\cos\theta_2/(R_1 + R_2\cos\theta_2) + 1/R_2)$ and the
# Gaussian curvature integrates to zero (Gauss-Bonnet, Euler characteristic 0).

# %%
torus = Torus(FIG_S2["R1"], FIG_S2["R2"])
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
# noise. `regional_morphology` splits the inward set into isolated dimples and
# elongated valleys and reports, for the inner and the outer half, the fraction of
# the inward area in dimples (1: hexagons, 0: labyrinth).

# %%
results = {}
for a in A_VALUES:
    tic = time.perf_counter()
    results[a] = run_torus(a=a, t_end=T_END, points_per_wavelength=PPW, seed=0)
    print(f"{summary_line(results[a])}  [{time.perf_counter() - tic:.0f} s]")

# %% [markdown]
# Measured at the full settings (531 x 91 grid, t = 20000, about 25-90 s per run),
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
    """3D views of the final patterns: inward red, outward blue."""
    import matplotlib.pyplot as plt

    from gsh_pypde.workflows.torus import plot_torus_3d

    n = len(results)
    fig = plt.figure(figsize=(6 * n, 5))
    for i, (a, r) in enumerate(results.items()):
        ax = fig.add_subplot(1, n, i + 1, projection="3d")
        mo = r["morphology"]
        title = f"a = {a}: inner {mo['inner']['label']}, outer {mo['outer']['label']}"
        plot_torus_3d(r["field"], ax=ax, title=title)
    if path is not None:
        fig.savefig(path, dpi=90)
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
labels = [f"{r['morphology']['inner']['label']}/{r['morphology']['outer']['label']}"
          for r in results.values()]  # fmt: skip
print(f"RESULT: labels = {','.join(labels)}")
