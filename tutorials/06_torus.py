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
FIG_S2 = {"gamma0": -0.079, "c": 0.075, "nu": 0.5}

# default: a torus of half the paper's major radius (R1 = 40, R2 = 16, why below), the
# draft preset (6 points per wavelength, a 233 x 69 grid), t = 6000, three stresses:
# hexagons everywhere, the split, labyrinths everywhere (6-9 s per run on an idle core);
# FAST (tests and docs): the split only; GSH_TUTORIAL_FULL=1: Fig. S2 itself (R1 = 80,
# the standard preset, 8 points per wavelength, a 531 x 91 grid, t = 20000, its three
# stresses, about 5 minutes on one core)
if FULL:
    R1, R2 = DEFAULT_TORUS["R1"], DEFAULT_TORUS["R2"]
    ACCURACY, T_END = "standard", 20000.0
    A_VALUES, A_SPLIT = (0.017, 0.016, 0.007), 0.016
else:
    R1, R2 = 40.0, DEFAULT_TORUS["R2"]
    ACCURACY, T_END = "draft", 6000.0
    A_SPLIT = 0.0145
    A_VALUES = (A_SPLIT,) if FAST else (0.017, A_SPLIT, 0.007)

# %% [markdown]
# ## The geometry
#
# A torus of radii $R_1$ (the ring) and $R_2$ (the tube), in units of the film
# thickness. The mean curvature is
# $\mathcal H = -\tfrac12(\cos\theta_2/(R_1 + R_2\cos\theta_2) + 1/R_2)$ and the
# Gaussian curvature integrates to zero (Gauss-Bonnet, Euler characteristic 0).
#
# **Which torus, and why not the paper's.** Fig. S2 uses $R_1 = 80$, $R_2 = 16$. There
# the two halves differ little: $|\mathcal H|$ is 0.0234 at the inner equator and
# 0.0365 at the outer one (ratio 1.6), the split forms only in a narrow band of stress
# around $a = 0.016$, and slowly (not yet at $t = 6000$; seed-dependent at $t = 20000$):
# about five minutes of computing (`GSH_TUTORIAL_FULL=1`). By default this tutorial
# halves the ring, $R_1 = 40$, and keeps the tube, $R_2 = 16$ (so the largest
# curvature, $1/R_2$, and with it the curvature-expansion warning below, are those of
# Fig. S2). The saddle then is almost flat in the mean: $|\mathcal H| = \tfrac12(1/R_2 -
# 1/(R_1 - R_2)) = 0.0104$ at the inner equator, against 0.0402 at the outer one (ratio
# 3.9), so the halves part over a wider band of stress and faster, on half the area.
# The price: a different surface from Fig. S2, so its stresses are not Fig. S2's ($a =
# 0.0145$ here plays the part of $a \approx 0.016$ there), and the coarser draft grid.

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
# three values of $a$ (increasing excess stress): by default 0.017 (hexagons
# everywhere), 0.0145 (the split) and 0.007 (labyrinths everywhere); with
# `GSH_TUTORIAL_FULL=1` Fig. S2's 0.017, 0.016 and 0.007. Each run starts from small
# noise (seed 0). The morphology of a torus field (`gsh_pypde.morphology.regional_morphology`)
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
        geometry_options={"R1": R1, "R2": R2},
        scene={**FIG_S2, "a": a},
        t_end=T_END,
        accuracy=ACCURACY,
        steady_rtol=0.0,
    )
    results[a] = run_scene(config)
    print(f"{summary_line(a, results[a].summary)}  [{time.perf_counter() - tic:.0f} s]")

# %% [markdown]
# Measured at the defaults ($R_1 = 40$, draft grid 233 x 69, $t = 6000$; 6-9 s per run
# on an idle core, 16-45 s with the machine's two cores shared by a dozen jobs), three
# seeds, dimple area fraction inner / outer (the label of a half: hexagonal from 0.9 up,
# labyrinth up to 0.3, hybrid between):
#
# | a      | seed 0      | seed 1      | seed 2      |
# |--------|-------------|-------------|-------------|
# | 0.017  | 1.00 / 1.00 |             |             |
# | 0.015  | 0.65 / 1.00 | 0.42 / 1.00 | 0.65 / 0.98 |
# | 0.0145 | 0.42 / 0.99 | 0.34 / 0.97 | 0.46 / 0.97 |
# | 0.014  | 0.24 / 0.96 | 0.27 / 0.92 | 0.36 / 0.87 |
# | 0.013  | 0.10 / 0.71 |             |             |
# | 0.007  | 0.02 / 0.04 |             |             |
#
# and the stripe order inner / outer at $a = 0.0145$: 0.58 / 0.17, 0.62 / 0.18 and
# 0.53 / 0.18.
#
# At $a = 0.0145$ all three seeds split: most of the saddle's inward area is in
# stripes (dimple share 0.34-0.46, stripe order three times the outer half's), while
# the outer half stays hexagonal. At $a = 0.014$ two of three seeds label the saddle
# labyrinth outright, the third has started to lose its outer hexagons too. So on this
# torus too the hexagons give way to stripes first in the saddle region.
#
# Measured on Fig. S2's own torus ($R_1 = 80$, `GSH_TUTORIAL_FULL=1`: 531 x 91 grid,
# $t = 20000$, about 25-90 s per run), dimple area fraction inner / outer:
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
# half turns back into hexagons, the saddle keeps its stripes. At the draft settings
# and $t = 6000$ this torus gives hexagonal / hexagonal at 0.017 and labyrinth /
# labyrinth at 0.007, but its split has not formed yet at 0.016.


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
# Inner and outer labels for each stress, lowest stress first, and whether the saddle
# went first at the split stress: its half is no longer hexagonal (dimple area
# fraction below 0.9), the outer half is, and the saddle's stripe order is the higher.

# %%
labels = []
for r in results.values():
    regions = r.summary["morphology"]["regions"]
    labels.append(f"{regions['inner']['label']}/{regions['outer']['label']}")
split = results[A_SPLIT].summary["morphology"]["regions"]
inner, outer = split["inner"], split["outer"]
saddle_first = (
    inner["label"] != "hexagonal"
    and outer["label"] == "hexagonal"
    and inner["stripe_coherence"] > outer["stripe_coherence"]
)
print(f"RESULT: labels = {','.join(labels)}")
print(
    f"RESULT: split = a {A_SPLIT:g}: dimple area {inner['dimple_area_fraction']:.2f} / "
    f"{outer['dimple_area_fraction']:.2f}, stripe order {inner['stripe_coherence']:.2f} / "
    f"{outer['stripe_coherence']:.2f}"
)
print(f"RESULT: saddle_first = {saddle_first}")
