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
# # Tutorial 3: hexagons, hybrids and labyrinths on a sphere
#
# On a curved substrate the GSH equation gains the symmetry-breaking terms $b u^2$ and
# $\Gamma_1[|\nabla u|^2 + 2u\Delta u]$, both proportional to powers of the curvature
# $\kappa = h/R$. They favour **inward dimples arranged in hexagons**. The excess stress
# $\Sigma_e$ works the other way: the larger it is, the more the film behaves like a flat
# one and forms **labyrinths**. In between lies a bistable band where both coexist
# (hybrid patterns).
#
# Here we solve the GSH equation on the surface of a sphere
# (`gsh_pypde.grids.SphereSurfaceGrid`, a spectral grid on spherical harmonics; the
# Laplace-Beltrami operator is exact) and let the morphology analysis name the result.
#
# For a classroom: set `GSH_TUTORIAL_LIVE=1` (or `LIVE = True` below) to watch the
# pattern form: `gsh_pypde.live.LiveView` redraws the sphere (inward red, outward blue)
# with the time, the energy and $U = \max u - \min u$ every `LIVE_EVERY` time units,
# in the notebook (or in a window when run as a script).

# %%
from __future__ import annotations

import os
import time
import warnings
from pathlib import Path

from gsh_pypde import GSHParameters
from gsh_pypde.live import LiveView
from gsh_pypde.morphology import analyze
from gsh_pypde.pde import GSHPDE
from gsh_pypde.workflows.simulate import SolverOptions, evolve, make_grid, random_state

FAST = os.environ.get("GSH_TUTORIAL_FAST") == "1"
LIVE = os.environ.get("GSH_TUTORIAL_LIVE") == "1" and not FAST
LIVE_EVERY = 100.0  # time units between live frames
FIGDIR = Path(os.environ.get("GSH_TUTORIAL_FIGDIR", "tutorial_figures"))

R_OVER_H = 80.0
T_END = 3000.0
LMAX_PER_KR = 2.0  # lmax in units of k_c R (2 resolves the second harmonics)

# %% [markdown]
# ## The scenes
#
# * **Fig. S1** of the paper quotes raw coefficients for a hexagonal sphere:
#   $\gamma_0 = -0.08$, $a = 0.0151$, $c = 0.0095$ at $R/h = 80$.
#   `GSHParameters.from_coefficients` fills in $b$, $\Gamma_1$, $\Gamma_2$ from Table 1.
# * Then one material ($\eta = 0.328$, $\nu = 0.5$) on the same sphere at three
#   stresses. Eq. 3 puts the hexagon/bistable line at $\kappa^2/c_1^2 = 0.44$ and the
#   bistable/labyrinth line at $1.77$ for $R/h = 80$.
#
# The stresses below were chosen by running the scenes: the full GSH keeps hexagons
# further than Eq. 3 says (see Tutorial 4), so a hybrid appears at $\Sigma_e \approx 1.45$,
# inside the Eq. 3 bistable band, and labyrinths well above it.

# %%
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    SCENES = {
        "Fig. S1 coefficients": GSHParameters.from_coefficients(
            gamma0=-0.08, a=0.0151, c=0.0095, radius=R_OVER_H
        ),
        "Sigma_e = 0.3": GSHParameters.from_dimensionless(
            eta=0.328, kappa=1 / R_OVER_H, sigma_e=0.3
        ),
        "Sigma_e = 1.45": GSHParameters.from_dimensionless(
            eta=0.328, kappa=1 / R_OVER_H, sigma_e=1.45
        ),
        "Sigma_e = 3": GSHParameters.from_dimensionless(eta=0.328, kappa=1 / R_OVER_H, sigma_e=3.0),
    }
if FAST:  # the two clear-cut ends only (same resolution: coarser grids mislabel)
    SCENES = {k: SCENES[k] for k in ("Fig. S1 coefficients", "Sigma_e = 3")}

for name, p in SCENES.items():
    nf = p.normal_form
    print(
        f"{name:22s} A = {nf.A:.3f} B = {nf.B:.3f}  normal form predicts "
        f"{p.phase_normal_form:10s} lambda = {p.wavelength:.2f} h, k_c R = "
        f"{p.k_c * R_OVER_H:.1f}"
    )

# %% [markdown]
# ## Run
#
# Each scene starts from the same small random noise and runs to $t = 3000$ (in units of
# the time scale of the GSH equation) with the adaptive spectral ETDRK2 solver. `lmax`
# is twice the degree $k_c R$ of the most unstable spherical harmonic.

# %%
results = {}
for name, p in SCENES.items():
    t0 = time.perf_counter()
    grid, model, resolution = make_grid(p, "sphere", lmax=round(LMAX_PER_KR * p.k_c * R_OVER_H))
    eq = GSHPDE(p)
    state = random_state(grid, std=0.01, seed=1)
    trackers = []
    if LIVE:
        trackers.append(LiveView(eq, interrupts=LIVE_EVERY, t_span=T_END, caption=name))
    evo = evolve(eq, state, (0.0, T_END), SolverOptions(tolerance=1e-3), trackers=trackers)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # coarse FAST grids warn about the ring test
        m = analyze(evo.state, wavelength=p.wavelength)
    results[name] = {
        "state": evo.state,
        "morph": m,
        "status": evo.status,
        "wall_s": time.perf_counter() - t0,
        "lmax": resolution["lmax"],
    }
    print(
        f"{name:22s} -> {m.label:10s} dimples {m.n_dimples:4d} (5-fold {m.n_5fold}, "
        f"7-fold {m.n_7fold}), hexagonal share {m.hexagonal_share:.2f}, "
        f"U = {m.amplitude:.2f} h, min u = {m.u_min:.2f}, max u = {m.u_max:.2f}, "
        f"lmax {resolution['lmax']}, {results[name]['wall_s']:.1f} s"
    )

# %% [markdown]
# Things to notice:
#
# * Hexagons buckle **inward**: $|\min u| > \max u$ (ideal hexagons have
#   $|\min u| = 2\max u$), labyrinths are nearly symmetric.
# * A hexagonal lattice cannot tile a sphere: Euler's formula demands a net topological
#   charge of 12, carried by 5-fold (and 5-7 pairs of) defects.
# * In the bistable band the outcome from noise depends on the seed: run it with other
#   seeds and the hybrid tilts to one side or the other.


# %%
def plot_scenes(path=None):
    """Shaded 3D views and equal-area (Mollweide) maps of every scene."""
    import matplotlib.pyplot as plt

    from gsh_pypde.plotting import plot_sphere_3d, plot_sphere_map

    n = len(results)
    fig = plt.figure(figsize=(4 * n, 5.6), layout="constrained")
    for i, (name, r) in enumerate(results.items()):
        ax3 = fig.add_subplot(2, n, i + 1)
        title = f"{name}\n{r['morph'].label}"
        # panels 4 inches wide at 110 dpi: 440 pixels are enough
        plot_sphere_3d(r["state"], ax=ax3, colorbar=False, title=title, npix=440)
        ax2 = fig.add_subplot(2, n, n + i + 1)
        plot_sphere_map(r["state"], ax=ax2, colorbar=False, width=880)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


# %%
if __name__ == "__main__":
    FIGDIR.mkdir(parents=True, exist_ok=True)
    plot_scenes(FIGDIR / "03_sphere_patterns.png")

# %% [markdown]
# ## The key result
#
# The morphology labels, one per scene.

# %%
labels = [r["morph"].label for r in results.values()]
print(f"RESULT: labels = {','.join(labels)}")
