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
# # Tutorial 4: the two hysteresis loops of Fig. 4
#
# The weakly nonlinear theory predicts memory. Slowly raising the excess stress
# $\Sigma_e$ and lowering it again traces two loops:
#
# * **onset loop** (Fig. 4b): going up, the flat film gives way to hexagons at
#   $\Sigma_e = 0$; going down, the hexagons survive *below* the wrinkling threshold down
#   to $-\delta\Sigma_e = -\kappa^2/(20c_1^2)$, where they collapse from a finite height
#   $\delta U_H = 9\kappa/(10c_1)$;
# * **bistable loop** (Fig. 4a): hexagons, once formed, persist up to
#   $4\kappa^2/c_1^2$ before turning into labyrinths; labyrinths, coming down, persist
#   down to $\kappa^2/c_1^2$.
#
# Amplitudes $U = \max u - \min u$ follow Eq. 4,
# $U_H = \tfrac35[Bu_* + \sqrt{(Bu_*)^2 + 45\Sigma_e/4}]$ with $Bu_* \simeq 3\kappa/(4c_1)$,
# and $U_L = 2\sqrt{\Sigma_e}$.
#
# We measure both loops with `gsh_pypde.workflows.sweeps`: quasi-static steps in
# $\Sigma_e$, each relaxed from the state the previous step left (plus a tiny random
# kick that stands in for imperfections). For speed the sweep runs on a small periodic
# **planar patch with the curvature-derived coefficients** of a sphere of $R/h = 80$
# (the flat metric is a good approximation for a patch much smaller than the sphere).

# %%
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from gsh_pypde import GSHParameters, theory
from gsh_pypde.plotting import plot_sweep, show
from gsh_pypde.workflows.sweeps import SweepSpec, sweep

FAST = os.environ.get("GSH_TUTORIAL_FAST") == "1"
FIGDIR = Path(os.environ.get("GSH_TUTORIAL_FIGDIR", "tutorial_figures"))

ETA, R_OVER_H, C1 = 0.328, 80.0, 0.0188
KAPPA = 1 / R_OVER_H
if not FAST:
    SIGMA_UP = [-0.04, 0.05, 0.2, 0.6, 1.0, 1.5, 2.0, 2.5, 3.0]
    SIGMA_DOWN = [3.0, 2.0, 1.5, 1.0, 0.6, 0.3, 0.1, 0.0, -0.03, -0.06, -0.1]
    WAVELENGTHS = 8
else:  # the bistable loop only, on a smaller patch
    SIGMA_UP = [-0.04, 0.05, 0.5, 1.0, 1.5]
    SIGMA_DOWN = [1.5, 1.0, 0.6]
    WAVELENGTHS = 6
T_RELAX, T_MIN = 6000.0, 1500.0

# %% [markdown]
# ## What the theory says for this curvature

# %%
loops = theory.hysteresis_loops(KAPPA, C1)
print(
    f"R/h = {R_OVER_H:g}: onset loop {loops['onset']['down']:.4f} .. {loops['onset']['up']:g}"
    f" (height {loops['onset']['height']:.3f} h); bistable loop "
    f"{loops['bistable']['down']:.3f} .. {loops['bistable']['up']:.3f}"
)

# %% [markdown]
# ## Run the sweep
#
# `SweepSpec` takes the stress values of the up and the down branch. The down branch
# starts from noise relaxed at its first (largest) stress, as in the paper's simulations
# that start in the labyrinth phase. Each value is relaxed for at least `t_min` and at most
# `t_relax` time units, stopping early when the energy is steady.

# %%
p0 = GSHParameters.from_dimensionless(eta=ETA, kappa=KAPPA, sigma_e=0.0, c1=C1)
spec = SweepSpec(
    eta=ETA,
    R_over_h=R_OVER_H,
    c1=C1,
    geometry_options={"size": WAVELENGTHS * p0.wavelength},
    sigma_up=SIGMA_UP,
    sigma_down=SIGMA_DOWN,
    t_relax=T_RELAX,
    t_min=T_MIN,
    seed=0,
)
t0 = time.perf_counter()
result = sweep(spec, None, progress=False)
wall = time.perf_counter() - t0
rows = [r.to_dict() for r in result.rows]
print(f"{len(rows)} stress values in {wall:.1f} s")
bad = [r for r in rows if r["status"] == "diverged"]
if bad:
    print(f"WARNING: {len(bad)} relaxations diverged: {bad[0]['message']}")

# %% [markdown]
# ## Measured amplitudes against Eq. 4
#
# The column "sim/theory" divides the simulated $U$ by Eq. 4 for hexagons and by
# $U_L = 2\sqrt{\Sigma_e}$ for labyrinths. For hexagons we print two analytic values.
# $U_H$ of Eq. 4 uses $Bu_* \simeq 3\kappa/(4c_1)$, which comes from the plane-wave
# average of the $\Gamma_1$ term, $b + \Gamma_1 k_c^2$. For a hexagonal (three-wave,
# resonant) pattern the same term couples with $b + \tfrac32\Gamma_1 k_c^2$ instead. The
# column "resonant" is Eq. 4 with $Bu_*$ scaled by that ratio. It is *our* estimate, not
# the paper's; the simulation is the full GSH equation and owes neither formula anything.

# %%
nf = p0.normal_form
bu_eq4 = float(theory.Bu_star_leading(KAPPA, C1))
k2 = p0.k_c**2
bu_res = bu_eq4 * (p0.b + 1.5 * p0.Gamma1 * k2) / (p0.b + p0.Gamma1 * k2)
print(
    f"B u*: Eq. 4 leading order {bu_eq4:.4f}, normal form {nf.B * nf.u_star:.4f}, "
    f"resonant estimate {bu_res:.4f}"
)
print(
    f"{'branch':>6} {'Sigma_e':>8} {'pattern':>10} {'U sim':>7} {'U_H Eq4':>8} "
    f"{'resonant':>8} {'U_L':>6} {'sim/theory':>10}"
)
ratios = []
for r in rows:
    s, lab, U = r["sigma_e"], r["morphology"], r["amplitude"]
    uh = theory.U_hexagon(s, bu_eq4) if s >= theory.hexagon_existence_threshold(bu_eq4) else np.nan
    uhr = theory.U_hexagon(s, bu_res) if s >= theory.hexagon_existence_threshold(bu_res) else np.nan
    ul = theory.U_labyrinth(s) if s >= 0 else np.nan
    ref = uh if lab == "hexagonal" else (ul if lab == "labyrinth" else np.nan)
    ratio = U / ref if np.isfinite(ref) and ref > 0 else np.nan
    if lab == "hexagonal" and np.isfinite(ratio) and s > 0:
        ratios.append(ratio)
    print(
        f"{r['direction']:>6} {s:8.3f} {lab:>10} {U:7.3f} {uh:8.3f} {uhr:8.3f} {ul:6.3f} "
        f"{ratio:10.3f}"
    )
if ratios:
    print(f"hexagons: simulated U is {np.min(ratios):.2f} .. {np.max(ratios):.2f} times Eq. 4")
print(
    f"lowest stress with hexagons: Eq. 4 {theory.hexagon_existence_threshold(bu_eq4):.4f}, "
    f"resonant estimate {theory.hexagon_existence_threshold(bu_res):.4f}"
)

# %% [markdown]
# ## Thresholds, measured and analytic
#
# `result.thresholds` brackets each change of morphology between two neighbouring
# stress values of a branch.

# %%
for key, th in result.thresholds.items():
    seen = (
        "not seen in this sweep"
        if th["between"] is None
        else (
            f"between {th['between'][0]:g} and {th['between'][1]:g} "
            f"({th['labels'][0]} -> {th['labels'][1]})"
        )
    )
    print(f"{key:28s} analytic (Eq. 3/4) {th['analytic']:8.4f}   measured {seen}")

# %% [markdown]
# What this shows, honestly:
#
# * Both loops are there: at the same stress the up and the down branch end in different
#   states.
# * The full GSH keeps hexagons **further** than Eq. 3 and Eq. 4: hexagon amplitudes come
#   out 5-20 % above Eq. 4 (most near onset), the hexagon -> labyrinth switch on the way
#   up happens above $4\kappa^2/c_1^2$, and on the way down the hexagons outlive
#   $-\kappa^2/(20c_1^2)$: the subcritical window is wider. The resonant coupling
#   $b + \tfrac32\Gamma_1 k_c^2$ of hexagons accounts for much of it (the window scales
#   with $(Bu_*)^2$, i.e. by about $1.5^2$).
# * The labyrinth -> hexagon switch on the way down happens at a larger stress than
#   $\kappa^2/c_1^2$ here; a small patch holds only a few wavelengths, and labyrinths
#   with defects are not ideal stripes. Larger patches, finer stress steps and longer
#   relaxations move these numbers; treat them as this sweep's measurement, not as a
#   converged threshold. The patch size matters in particular: the patch is commensurate
#   with the ideal hexagon lattice, and a defect-free lattice survives longer. In our runs
#   the up-branch hexagons survived to the largest stress of the sweep (3.0 on this
#   8-wavelength patch, 4.5 on a 6-wavelength one); a sweep with another sequence of
#   stress values saw them give way between 2 and 2.5. Either way: well above
#   $4\kappa^2/c_1^2 = 1.77$.
# * Near-flat states (U of a few hundredths of h) that are still decaying can carry any
#   label; read the amplitude column with the label.
# * The flat -> hexagon switch on the way up lags behind $\Sigma_e = 0$: near onset the
#   growth rate vanishes (critical slowing down), so a finite relaxation time sees a flat
#   film slightly above threshold.


# %%
def plot(path=None):
    """Fig. 4-style bifurcation diagram of the sweep, with Eq. 4 and U_L."""
    fig = plot_sweep(rows, KAPPA, C1)
    fig.axes[0].set_title(f"hysteresis sweep, planar patch with R/h = {R_OVER_H:g} coefficients")
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    show(fig)  # inline in a notebook
    return fig


# %%
if __name__ == "__main__":
    FIGDIR.mkdir(parents=True, exist_ok=True)
    plot(FIGDIR / "04_hysteresis.png")

# %% [markdown]
# ## The same loops without time stepping: continuation (R/h = 40)
#
# A sweep can only suggest where a state stops being stable: a slow relaxation looks
# like a stable state, and a missing transition may be an unstable state that the kick
# has not yet destroyed. `gsh_pypde.workflows.continuation` computes the steady states
# themselves. It follows the branches of ideal hexagons and stripes on one periodic
# hexagon cell by pseudo-arclength continuation in $\Sigma_e$ and reads their stability
# from the largest eigenvalues of the Jacobian (the two translations, exact zero modes,
# are excluded). Folds and branch points are located by bisection. The cell admits the
# hexagon triad, the three stripe orientations at $k_c$, their harmonics and the mean.
# It does not admit modulations longer than the cell; `--cell 2x2` and larger do.
#
# Here at the paper's Fig. 4 scene, $R/h = 40$: the hexagon fold (hexagons -> flat going
# down), where stripes become stable going down, and whether the hexagons lose
# stability going up. The same is `gsh-pypde continue --R-over-h 40 --eta 0.328`.

# %%
from gsh_pypde.cli import format_continuation  # noqa: E402  (a self-contained section)
from gsh_pypde.workflows.continuation import ContinuationSpec, compute_branches  # noqa: E402

t0 = time.perf_counter()
cont = compute_branches(ContinuationSpec(scene={"eta": ETA, "R_over_h": 40.0, "sigma_e": 1.0}))
print(f"continuation at R/h = 40 in {time.perf_counter() - t0:.1f} s")
print(format_continuation(cont))
th = cont.thresholds
fold40 = th["hexagon_fold"]["value"]
upper40 = th["hexagon_upper"]["value"]

# %% [markdown]
# What this says (these numbers are measured with the default settings, 8 points per
# wavelength; `docs/theory.md` has them for R/h from 20 to 1000):
#
# * The hexagons fold at $\Sigma_e \approx -0.373$: four times lower than
#   $-\kappa^2/(20c_1^2) = -0.088$ of Eq. 4, and below the $-0.24$ of the normal form
#   with the resonant coupling $b + \tfrac32\Gamma_1 k_c^2$. The sweeps saw hexagons
#   survive to about $-0.3$: that was a stability fact.
# * The stripes are stable down to $\Sigma_e \approx 0.87$, below Eq. 3's 1.77.
# * Going up, the hexagons stay stable far beyond Eq. 3's 7.07 and Fig. 4's 7.5. On this
#   cell they lose stability only at $\Sigma_e \approx 33.7$ (33.64 at 12 points per
#   wavelength: `continue --converge` gives every threshold with its change). At 8
#   points per wavelength larger cells lose them earlier, at 21.7 on a 2x2 cell and 20.74
#   on a 3x3 one, but those are artifacts of the coarse grid: resolved, the hexagons are
#   stable against perturbations of every wavelength (`continue --bloch`) up to about
#   33.6. From $\Sigma_e = 3.33$ on, $a < 0$: the uniform mode is unstable, so the states
#   carry a growing mean offset (about $+1.6$ h at $\Sigma_e = 20$), and the weakly
#   nonlinear analysis behind Fig. 4 does not apply there. The missing transition in the
#   sweeps was not a slow relaxation: the hexagons are stable there. Stable is not
#   lowest, though: above the Maxwell point $\Sigma_e = 1.904$ the stripes have the
#   lower energy (the theory page).

# %%
print(f"RESULT: hexagon_fold_R40 = {fold40:.4f}")
print(f"RESULT: hexagon_upper_R40 = {upper40}")

# %% [markdown]
# ## The key result
#
# Hysteresis is seen when some stress visited by both branches ends in different
# morphologies.

# %%
up = {r["sigma_e"]: r["morphology"] for r in rows if r["direction"] == "up"}
down = {r["sigma_e"]: r["morphology"] for r in rows if r["direction"] == "down"}
differ = sorted(s for s in set(up) & set(down) if up[s] != down[s])
print(f"up and down branches differ at Sigma_e = {differ}")
print(f"RESULT: hysteresis_seen = {bool(differ)}")
