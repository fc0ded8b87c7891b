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
# # Tutorial 2: from material constants to a predicted pattern
#
# The paper's macroscopic experiments coat elastomer hemispheres of radius $R = 20$ mm
# with a stiff PDMS film ($E_f = 2100$ kPa, $\nu = 0.5$) and depressurise them until the
# film wrinkles (Fig. 1d-f). Three samples:
#
# | sample | $E_s$ [kPa] | $h$ [mm] | observed |
# | --- | --- | --- | --- |
# | d | 230 | 0.63 | hexagons |
# | e | 29 | 0.14 | bistable (hexagons and labyrinths side by side) |
# | f | 63 | 0.10 | labyrinths |
#
# This tutorial follows the chain the theory offers, with no simulation at all:
# material and geometry $\to$ dimensionless numbers $(\eta, \kappa)$ $\to$ the GSH
# coefficients of Table 1 $\to$ the normal form $(A, B, u_*)$ $\to$ the phase. It runs in
# a second.

# %%
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from gsh_pypde import GSHParameters, fit_c1, theory
from gsh_pypde.parameters import VALIDITY_WARN

FAST = os.environ.get("GSH_TUTORIAL_FAST") == "1"  # nothing here is slow; kept for symmetry
FIGDIR = Path(os.environ.get("GSH_TUTORIAL_FIGDIR", "tutorial_figures"))

E_FILM = 2100.0  # kPa
RADIUS = 20.0  # mm
NU = 0.5
SAMPLES = {  # name: (E_s in kPa, h in mm, phase observed in Fig. 1)
    "d": (230.0, 0.63, "hexagonal"),
    "e": (29.0, 0.14, "bistable"),
    "f": (63.0, 0.10, "labyrinth"),
}

# %% [markdown]
# ## The excess stress
#
# The phase depends on the excess film stress $\Sigma_e = \sigma/\sigma_c - 1$ as well.
# Fig. 1 does not quote it for these three samples (the paper estimates $\Sigma_e$ of each
# sample from its measured amplitude, Methods). We therefore ask two questions: which
# phase does the theory predict at one representative stress, and over which range of
# $\Sigma_e$ would each sample show the phase that was observed?

# %%
SIGMA_E = 0.4

params = {
    name: GSHParameters.from_physical(
        E_film=E_FILM, E_substrate=E_s, nu=NU, thickness=h, radius=RADIUS, sigma_e=SIGMA_E
    )
    for name, (E_s, h, _) in SAMPLES.items()
}

# %% [markdown]
# ## Dimensionless numbers and Table 1
#
# $\eta = 3E_s/E_f$ and $\kappa = h/R$. Units do not matter as long as they agree
# (kPa with kPa, mm with mm). Lengths in the GSH equation are in units of $h$.

# %%
print(
    f"{'':3} {'eta':>7} {'R/h':>7} {'gamma0':>9} {'a':>9} {'b':>9} {'c':>9} "
    f"{'Gamma1':>8} {'Gamma2':>9} {'lambda/h':>8}"
)
for name, p in params.items():
    print(
        f"{name:3} {p.eta:7.4f} {1 / p.kappa:7.1f} {p.gamma0:9.5f} {p.a:9.2e} {p.b:9.2e} "
        f"{p.c:9.2e} {p.Gamma1:8.5f} {p.Gamma2:9.2e} {p.wavelength:8.2f}"
    )

# %% [markdown]
# ## The normal form, and a typo in the paper
#
# Replacing the gradient nonlinearities by their plane-wave averages and rescaling
# $x \to k_c x$, $t \to a_c t$, $u \to u/u_*$ turns the GSH equation into the standard
# Swift-Hohenberg normal form
# $\partial_T\phi = -2\Delta\phi - \Delta^2\phi - A\phi - B\phi^2 - \phi^3$ (Eq. 2).
#
# The paper prints $A = 3a/\gamma_0^2$. Re-deriving it gives
# $A = a/a_c = 4a\gamma_2/\gamma_0^2 = a/(3\gamma_0^2)$ for $\gamma_2 = 1/12$: the printed
# value is 9 times too large. A clean check: at the planar wrinkling onset
# ($\kappa = 0$, $\Sigma_e = 0$) the flat film must be marginally stable, $A = 1$.

# %%
onset = GSHParameters.from_dimensionless(eta=0.33, kappa=0.0, sigma_e=0.0)
A_printed = 3 * onset.a / onset.gamma0**2
print(
    f"planar onset: package A = {onset.normal_form.A:.12f}, printed formula gives {A_printed:.6f}"
)

for name, p in params.items():
    nf = p.normal_form
    print(
        f"{name}: A = {nf.A:.4f}  B = {nf.B:.4f}  u* = {nf.u_star:.4f}  "
        f"1 - A = {nf.epsilon:.4f}  B u* = {nf.B * nf.u_star:.4f} "
        f"(leading order 3 kappa/(4 c1) = {theory.Bu_star_leading(p.kappa):.4f})"
    )

# %% [markdown]
# ## Phases
#
# Two levels of approximation:
#
# * **Eq. 3** (leading order in $\kappa$): hexagons for
#   $-\kappa^2/(20c_1^2) < \Sigma_e < \kappa^2/c_1^2$, bistable up to $4\kappa^2/c_1^2$,
#   labyrinths beyond, with $c_1 = 0.0188$;
# * **SI Eq. 75** with the full coefficients: with $\varepsilon = 1 - A$, hexagons for
#   $\varepsilon < 4B^2/3$, bistable up to $16B^2/3$, labyrinths beyond.
#
# Both should agree for small $\kappa$; they differ by terms of higher order in $\kappa$.

# %%
print(f"at Sigma_e = {SIGMA_E}:")
for name, p in params.items():
    b3 = theory.boundaries_eq3(p.kappa)
    bn = theory.boundaries_normal_form(p)
    print(
        f"  {name}: Eq. 3 -> {p.phase:10s} SI Eq. 75 -> {p.phase_normal_form:10s} "
        f"observed {SAMPLES[name][2]:10s} | Eq. 3 bistable window "
        f"{b3['hexagon_bistable']:.3f} .. {b3['bistable_labyrinth']:.3f}, "
        f"normal form {bn['hexagon_bistable']:.3f} .. {bn['bistable_labyrinth']:.3f}"
    )

# %% [markdown]
# Sample d (strongly curved, $R/h \approx 32$) is hexagonal for every
# $\Sigma_e < 2.8$; sample e ($R/h \approx 143$) is bistable for
# $0.14 < \Sigma_e < 0.55$; sample f ($R/h = 200$) is labyrinthine above
# $\Sigma_e \approx 0.28$. All three observations are consistent with one stress range,
# $0.28 < \Sigma_e < 0.55$, which includes our representative value 0.4.
#
# ## Is the curvature expansion valid here?
#
# Table 1 is the first term of an expansion in the curvature. Its correction to the
# critical strain, relative to the planar term, is
# $12(1+\nu)\kappa^2\eta^{-4/3}$ (SI Eq. 57-58), which `params.validity` reports; the
# package warns above 0.2. It grows fast for soft substrates (small $\eta$) on strongly
# curved shells.

# %%
for name, p in params.items():
    print(
        f"{name}: validity = {p.validity:.4f} ({'ok' if p.validity_ok else 'NOT small'}),"
        f" critical stress sigma_c = {p.critical_stress:.1f} kPa"
    )


# %% [markdown]
# ## Fitting c1 to your own observations
#
# The paper fixed its one free constant, $c_1 = 0.0188 \pm 0.0002$, by matching Eq. 3 to
# the phases observed on many samples (Fig. 3). With new materials you may want to do the
# same. `gsh_pypde.fit_c1` (and `gsh-pypde fit-c1 OBSERVATIONS.csv` on the command line)
# takes rows of $(R/h, \Sigma_e, \eta, \text{phase})$ and returns $c_1$ with a
# confidence interval (maximum likelihood of a logistic classifier about the two lines,
# with a profile-likelihood interval) and the rows that Eq. 3 labels otherwise.
#
# Here we make such a data set: 80 samples with $R/h$ between 20 and 400, each labelled
# by Eq. 3 at $c_1 = 0.0188$ from its true stress, but recorded with the stress
# estimated to 15 % (a log-normal error), as an amplitude measurement would give it.
# Rows recorded close to a line may then sit on its wrong side.

# %%
C1_TRUE = 0.0188
rng = np.random.default_rng(3)
R_obs = np.exp(rng.uniform(np.log(20.0), np.log(400.0), 80))
sigma_true = np.exp(rng.uniform(np.log(0.01), np.log(20.0), 80))
observations = [
    {
        "R_over_h": r,
        "sigma_e": s * np.exp(0.15 * rng.standard_normal()),  # the recorded stress
        "eta": 0.328,
        "phase": theory.phase_eq3(s, 1.0 / r, C1_TRUE),  # the phase of the true stress
    }
    for r, s in zip(R_obs, sigma_true, strict=True)
]
fit = fit_c1(observations)
lo, hi = fit.interval
# a normal error of standard deviation 0.15 in ln Sigma_e acts like a logistic one of
# width about 0.15 / 1.7 = 0.09
print(
    f"c1 = {fit.c1:.4f}, 95 % interval {lo:.4f} .. {hi:.4f} (true {C1_TRUE}); "
    f"boundary width {fit.width:.2f} in ln Sigma_e"
)
for obs, predicted in fit.misclassified:
    print(
        f"  row {obs.row}: R/h = {obs.R_over_h:.0f}, Sigma_e = {obs.sigma_e:.3g}: "
        f"observed {obs.phase}, Eq. 3 at the fitted c1 says {predicted}"
    )

# %% [markdown]
# The same from a file: write the rows as CSV with the header
# `R_over_h,sigma_e,eta,phase` (a `nu` column is optional) and run
# `gsh-pypde fit-c1 observations.csv` (add `--json` for a machine-readable result); it
# draws the figure below next to the file.


# %%
def plot_phase_diagram_with_samples(path=None):
    """Fig. 3-style phase diagram with the three samples at the assumed stress."""
    from gsh_pypde.plotting import plot_phase_diagram, show

    points = [
        {"R_over_h": 1 / p.kappa, "sigma_e": SIGMA_E, "morphology": SAMPLES[n][2]}
        for n, p in params.items()
    ]
    fig = plot_phase_diagram(
        points=points,
        R_over_h=(10, 1000),
        sigma_max=3.0,
        title=f"Eq. 3 with the samples of Fig. 1d-f (observed phase, assumed Sigma_e = {SIGMA_E})",
    )
    ax = fig.axes[0]
    for n, p in params.items():
        ax.annotate(n, (1 / p.kappa, SIGMA_E), textcoords="offset points", xytext=(6, 6))
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    show(fig)  # inline in a notebook
    return fig


def plot_fit(path=None):
    """The generated observations on the phase diagram with the fitted lines."""
    from gsh_pypde import plot_fit_c1
    from gsh_pypde.plotting import show

    fig = plot_fit_c1(fit)
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    show(fig)
    return fig


def plot_validity(path=None):
    """Map of 12 (1+nu) kappa^2 eta^(-4/3) over (R/h, eta) with the samples."""
    import matplotlib.pyplot as plt

    r = np.geomspace(5, 1000, 200)
    eta = np.geomspace(0.01, 1.0, 200)
    R, E = np.meshgrid(r, eta)
    V = 12 * (1 + NU) * (1 / R) ** 2 * E ** (-4 / 3)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    cs = ax.contourf(R, E, np.log10(V), levels=np.arange(-5, 2.5, 0.5), cmap="viridis")
    ax.contour(R, E, V, levels=[VALIDITY_WARN], colors="w", linewidths=2)
    fig.colorbar(cs, ax=ax, label=r"$\log_{10}\,12(1+\nu)\kappa^2\eta^{-4/3}$")
    for n, p in params.items():
        ax.plot(1 / p.kappa, p.eta, "o", color="tab:red", mec="k")
        ax.annotate(n, (1 / p.kappa, p.eta), color="w", textcoords="offset points", xytext=(5, 5))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("R / h")
    ax.set_ylabel(r"$\eta = 3E_s/E_f$")
    ax.set_title(f"curvature expansion: white line = {VALIDITY_WARN} (warning)")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


# %%
if __name__ == "__main__":
    FIGDIR.mkdir(parents=True, exist_ok=True)
    plot_phase_diagram_with_samples(FIGDIR / "02_phase_diagram.png")
    plot_validity(FIGDIR / "02_validity.png")
    plot_fit(FIGDIR / "02_fit_c1.png")

# %% [markdown]
# ## The key result
#
# The phases predicted (Eq. 3) for samples d, e, f at $\Sigma_e = 0.4$; they match the
# observations of Fig. 1d-f. And $c_1$ fitted to the generated observations, with its
# interval, which should contain the $c_1 = 0.0188$ the data were made with.

# %%
phases = ",".join(params[n].phase for n in SAMPLES)
print(f"RESULT: phases = {phases}")
print(f"RESULT: A_planar_onset = {onset.normal_form.A:.6f}")
print(f"RESULT: c1_fit = {fit.c1:.6f}")
print(f"RESULT: c1_interval = {lo:.6f},{hi:.6f}")
