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
# # Tutorial 7: wrinkles on a spheroid and a capsule, as triangle meshes
#
# Tutorial 6 showed on the torus that hexagons give way to labyrinths first where the
# curvature is weaker (the saddle side). Does that carry over to other shapes? Here the
# same model, `gsh_pypde.GSHPDE`, runs on two closed surfaces that the spectral grids
# cannot treat, each as a triangle mesh (`gsh_pypde.grids.MeshGrid`, P1 finite
# elements):
#
# * a **prolate spheroid** with semi-axes 24, 24, 48 (units of the film thickness h):
#   its mean curvature magnitude $|\mathcal H|$ falls smoothly from the poles to the
#   equator;
# * a **capsule**, a cylinder of radius 20 and length 60 closed by hemispheres:
#   $|\mathcal H| = 1/r$ on the caps and $1/(2r)$ on the cylinder, a jump, with
#   $\mathcal K = 0$ on the cylinder.
#
# Both have positive (or zero) Gaussian curvature everywhere, so only the mean curvature
# tells their regions apart. The mesh stepper treats the stiff linear part implicitly
# (a sparse factorisation reused across steps) inside the same step controller as the
# spectral grids; the runs go through the same `run_scene`.

# %%
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from gsh_pypde import GSHParameters
from gsh_pypde.geometries import DEFAULT_CAPSULE, DEFAULT_ELLIPSOID_AXES
from gsh_pypde.grids import mesh as mesh_grids
from gsh_pypde.morphology.mesh import mesh_morphology
from gsh_pypde.workflows import RunConfig, run_scene

FAST = os.environ.get("GSH_TUTORIAL_FAST") == "1"
FULL = os.environ.get("GSH_TUTORIAL_FULL") == "1" and not FAST
FIGDIR = Path(os.environ.get("GSH_TUTORIAL_FIGDIR", "tutorial_figures"))

# the raw coefficients of SI Fig. S2 (the torus of tutorial 6), a the control parameter
FIG_S2 = {"gamma0": -0.079, "c": 0.075, "nu": 0.5}
# default: per shape one stress inside the band where the regions differ, t = 2000, the
# standard preset (8 vertices per wavelength; 10-20 s per run on an idle core); FAST
# (tests and docs): the same stresses on the draft preset (6 vertices per wavelength);
# GSH_TUTORIAL_FULL=1: a scan of seven stresses to t = 4000 (14 runs, each about twice
# as long as a default one)
if FULL:
    A_VALUES = {
        s: (0.017, 0.015, 0.014, 0.013, 0.011, 0.009, 0.007) for s in ("ellipsoid", "capsule")
    }
else:
    A_VALUES = {"ellipsoid": (0.011,), "capsule": (0.013,)}
T_END = 4000.0 if FULL else 2000.0
ACCURACY = "draft" if FAST else "standard"

# %% [markdown]
# ## The shapes
#
# The runs below mesh both with 8 vertices per wavelength (the "standard" accuracy
# preset of `run_scene`; the minimum the package accepts is 6), with analytic curvature
# at the vertices. The checks: the area against the closed form and Gauss-Bonnet
# ($\int \mathcal K\, dA = 4\pi$ on any closed surface of genus 0), on the same meshes.
# The capsule's $\mathcal K$ jumps from $1/r^2$ to 0 where the caps meet the cylinder, so
# its vertex quadrature converges slowly there (0.977 of $4\pi$ at this resolution,
# measured); the spheroid's smooth $\mathcal K$ gives 0.999.

# %%
params = GSHParameters.from_coefficients(**FIG_S2, a=0.017)
A, B, C = DEFAULT_ELLIPSOID_AXES
r, L = DEFAULT_CAPSULE["radius"], DEFAULT_CAPSULE["length"]
shapes = {
    "ellipsoid": mesh_grids.ellipsoid(
        A, B, C, wavelength=params.wavelength, vertices_per_wavelength=8
    ),
    "capsule": mesh_grids.capsule(r, L, wavelength=params.wavelength, vertices_per_wavelength=8),
}
e = np.sqrt(1 - (A / C) ** 2)
exact_area = {
    "ellipsoid": 2 * np.pi * A**2 * (1 + C / (A * e) * np.arcsin(e)),
    "capsule": 4 * np.pi * r**2 + 2 * np.pi * r * L,
}
for name, grid in shapes.items():
    inv = grid.curvature_invariants()
    absH = np.abs(inv["H"])
    print(
        f"{name}: {grid.num_vertices} vertices, area / exact - 1 = "
        f"{grid.volume / exact_area[name] - 1:.2e}, integral of K / 4 pi = "
        f"{np.dot(grid.vertex_weights, inv['K']) / (4 * np.pi):.4f}, |H| from "
        f"{absH.min():.4f} to {absH.max():.4f}"
    )
print(f"wavelength = {params.wavelength:.2f} h; Fig. S2's torus (tutorial 6): |H| 0.0234")
print("(inner equator, a saddle) to 0.0365 (outer equator)")

# %% [markdown]
# ## The runs
#
# From small noise (std 0.01 h, seed 0) at increasing excess stress (decreasing $a$).
# The morphology on a mesh (`gsh_pypde.morphology.mesh`) splits a surface without
# saddles at the middle of its $|\mathcal H|$ range into `low |H|` (the spheroid's
# equatorial belt, the capsule's cylinder) and `high |H|` (the poles, the caps), and
# reports the measures of the torus for each: the fraction of the inward area in
# isolated dimples (1: hexagons, 0: labyrinth) and the local stripe order (coherence of
# the structure tensor, near 0 for hexagons, near 1 for parallel stripes).


# %%
def run(shape: str, a: float):
    config = RunConfig(
        geometry=shape,
        scene={**FIG_S2, "a": a},
        t_end=T_END,
        noise=0.01,
        steady_rtol=0.0,
        accuracy=ACCURACY,
    )
    return run_scene(config)


def region_line(summary) -> str:
    return "; ".join(
        f"{name}: {reg['label']} (dimple area {reg['dimple_area_fraction']:.2f}, coherence "
        f"{reg['stripe_coherence']:.2f})"
        for name, reg in summary["morphology"]["regions"].items()
    )


results = {}
for shape, a_values in A_VALUES.items():
    for a in a_values:
        tic = time.perf_counter()
        results[shape, a] = run(shape, a)
        summary = results[shape, a].summary
        print(f"{shape}, a = {a:g}: {region_line(summary)}")
        seconds = time.perf_counter() - tic
        print(f"    U = max u - min u = {summary['amplitude']:.2f} h [{seconds:.0f} s]")

# %% [markdown]
# ## Following the local mean curvature
#
# Two regions are coarse. Below, the surface is cut into bands of equal width in
# $|\mathcal H|$ (the capsule has only two values, so two bands), and the dimple area
# fraction is measured in each band: if the curvature decides where hexagons survive,
# the fraction falls from the most curved band to the least curved one.


# %%
def bands(grid, n: int = 4) -> dict[str, np.ndarray]:
    absH = np.abs(grid.curvature_invariants()["H"])
    edges = np.linspace(absH.min(), absH.max() + 1e-12, n + 1)
    out = {}
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        mask = (absH >= lo) & (absH < hi)
        if mask.sum() > 0.02 * grid.num_vertices:  # skip slivers without a wavelength
            out[f"{lo:.3f}-{hi:.3f}"] = mask
    return out


band_fractions = {}
for (shape, a), res in results.items():
    grid = res.state.grid
    p = GSHParameters.from_coefficients(**FIG_S2, a=a)
    morph = mesh_morphology(res.state, wavelength=p.wavelength, regions=bands(grid))
    fr = {k: reg["dimple_area_fraction"] for k, reg in morph.regions.items()}
    band_fractions[shape, a] = fr
    print(f"{shape}, a = {a:g}, dimple area by |H| band:")
    for k, f in fr.items():
        print(f"    |H| {k}: {f:.2f}")


# %%
def plot_runs(path=None):
    """Each final pattern from two opposite sides: inward red, outward blue."""
    from gsh_pypde.plotting import new_figure, plot_mesh_3d, show

    n = len(results)
    fig = new_figure(7.0, 3.4 * n)
    for i, ((shape, a), res) in enumerate(results.items()):
        for j in range(2):
            ax = fig.add_subplot(n, 2, 2 * i + j + 1, projection="3d")
            title = f"{shape}, a = {a}" if j == 0 else None
            plot_mesh_3d(res.state, ax=ax, title=title, colorbar=False, azim=-60 + 180 * j)
    if path is not None:
        fig.savefig(path, dpi=90)
    show(fig)  # inline in a notebook
    return fig


# %%
if __name__ == "__main__":
    FIGDIR.mkdir(parents=True, exist_ok=True)
    plot_runs(FIGDIR / "07_meshes.png")

# %% [markdown]
# ## What was measured
#
# At the default settings (t = 2000, 8 vertices per wavelength: about 11,400 vertices
# per shape, seed 0; 10-20 s per run on an idle core, 40-46 s with the two cores shared
# by a dozen jobs), dimple area fraction, low |H| / high |H| (the stresses outside the
# default list with the same settings):
#
# | shape | a = 0.017 | a = 0.014 | a = 0.013 | a = 0.012 | a = 0.011 |
# |-------|-----------|-----------|-----------|-----------|-----------|
# | spheroid 24 x 24 x 48 | 1.00 / 1.00 | 1.00 / 1.00 | | | 0.37 / 0.91 |
# | capsule r 20, L 60 | 1.00 / 1.00 | 0.94 / 0.96 | 0.68 / 0.91 | 0.51 / 0.84 | |
#
# At a = 0.017 the dimples are still shallow at t = 2000: hexagons everywhere. By band
# of $|\mathcal H|$ on the spheroid at a = 0.011: 0.32 (0.026-0.040), 0.74
# (0.040-0.055), 0.85 and 1.00 (up to the poles' 0.083): the dimple share falls
# monotonically towards the least curved belt. The FAST mode (the draft preset, 6
# vertices per wavelength, about 6,450 vertices) gives at the same stresses 0.27 / 0.79
# (spheroid) and 0.61 / 0.89 (capsule): coarser, the same order.
#
# On both shapes the hexagons break up first in the weakly curved part: the capsule's
# cylinder ($|\mathcal H| = 0.025$) at a = 0.013 while its caps ($|\mathcal H| = 0.05$)
# stay hexagonal; the spheroid's equatorial belt only at a = 0.011, while its poles
# stay hexagonal. This is the order of tutorial 6 on the torus, where the saddle side
# goes first (on Fig. S2's torus, $|\mathcal H| = 0.023$ at the inner equator, at
# a = 0.016-0.015) and the outer side ($|\mathcal H| = 0.036$) later. Here there is no
# saddle (the capsule has $\mathcal K = 0$ on the cylinder, the spheroid
# $\mathcal K > 0$ everywhere), and still the least curved part goes first: the mean
# curvature orders the transition. The onset differs between shapes at similar
# $|\mathcal H|$ (the capsule's cylinder, 0.025, at a = 0.013; Fig. S2's torus's inner
# side, 0.023 to 0.031 over its half, at 0.016-0.015; the spheroid's belt, 0.026-0.040,
# only at 0.011), so $|\mathcal H|$ alone does not fix it: the Gaussian curvature and
# the size and shape of the region enter too. These are single runs from one seed at
# t = 2000; the bistable band seen on the torus (tutorial 6) makes the exact onset
# seed-dependent.

# %% [markdown]
# ## The key result
#
# For each shape, at the lowest excess stress where some region is no longer hexagonal
# (dimple area fraction below 0.9), the region with the smaller fraction: where
# labyrinths appear first.

# %%
first = []
for shape, a_values in A_VALUES.items():
    for a in a_values:  # increasing excess stress
        regions = results[shape, a].summary["morphology"]["regions"]
        if min(reg["dimple_area_fraction"] for reg in regions.values()) < 0.9:
            name = min(regions, key=lambda k: regions[k]["dimple_area_fraction"])
            first.append(f"{shape}:{name}")
            break
    else:
        first.append(f"{shape}:none")
print(f"RESULT: first_labyrinth = {','.join(first)}")
