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
# # Tutorial 1: the planar wrinkle wavelength
#
# A stiff film (Young modulus $E_f$, thickness $h$) on a soft substrate ($E_s$) wrinkles
# with a wavelength that depends on one number only, the moduli ratio
# $\eta = 3E_s/E_f$:
#
# $$ \lambda = 2\pi\,\eta^{-1/3}\,h . $$
#
# In the GSH equation this comes from the linear part
# $\gamma_0\Delta u - \gamma_2\Delta^2 u$ with $\gamma_0 = -\eta^{2/3}/6$ and
# $\gamma_2 = 1/12$: the fastest-growing (and, at onset, the only unstable) wavenumber is
# $k_c = \sqrt{|\gamma_0|/(2\gamma_2)} = \eta^{1/3}$.
#
# Here we do not take that on trust: we **simulate** a flat film ($\kappa = 0$) slightly
# above the wrinkling threshold, measure the wavelength of the pattern that forms, and
# compare with the law over more than a decade of $\eta$.
#
# Run it as a script (`python tutorials/01_planar_wavelength.py`) or open it as a notebook
# with jupytext. Set `GSH_TUTORIAL_FAST=1` for a smaller, quicker version.

# %%
from __future__ import annotations

import os
import time
import warnings
from pathlib import Path

import numpy as np

from gsh_pypde import GSHParameters, theory
from gsh_pypde.morphology import analyze
from gsh_pypde.pde import GSHPDE
from gsh_pypde.workflows.simulate import SolverOptions, evolve, make_grid, random_state

FAST = os.environ.get("GSH_TUTORIAL_FAST") == "1"
FIGDIR = Path(os.environ.get("GSH_TUTORIAL_FIGDIR", "tutorial_figures"))

ETAS = [0.05, 0.1, 0.2, 0.33, 0.6] if not FAST else [0.05, 0.33, 0.6]
SIGMA_E = 0.8  # excess stress sigma/sigma_c - 1: above onset, labyrinths form
WAVELENGTHS_PER_SIDE = 16 if not FAST else 8  # patch side in units of lambda
RELAX = 80.0  # run time in units of the linear time scale 1/a_c

# %% [markdown]
# ## One scene
#
# `GSHParameters.from_dimensionless` evaluates Table 1 of the paper. With $\kappa = 0$ the
# symmetry-breaking terms $b$, $\Gamma_1$, $\Gamma_2$ vanish and the GSH equation is the
# classical Swift-Hohenberg equation.

# %%
p = GSHParameters.from_dimensionless(eta=0.33, nu=0.5, kappa=0.0, sigma_e=SIGMA_E)
print(f"gamma0 = {p.gamma0:.4f}, a = {p.a:.4f}, c = {p.c:.4f}, b = {p.b}, Gamma1 = {p.Gamma1}")
print(f"k_c = {p.k_c:.4f} = eta^(1/3) = {0.33 ** (1 / 3):.4f};  lambda = {p.wavelength:.3f} h")
print(
    f"normal form: A = {p.normal_form.A:.3f} (wrinkling needs A < 1), 1/a_c = "
    f"{1 / p.normal_form.a_c:.1f} time units"
)

# %% [markdown]
# ## Simulate and measure
#
# `make_grid` builds a periodic patch sized in wavelengths, with 8 points per wavelength
# (spectral accuracy makes that enough). We start from small noise and let the pattern
# grow and saturate with the adaptive exponential (ETD) spectral solver. The wavelength is
# then measured by `gsh_pypde.morphology.analyze`: the peak of the radially averaged
# structure factor $S(k) = |\hat u(k)|^2$, refined by a parabola through the three
# largest bins.
#
# **A caveat worth teaching.** On a periodic patch of side $L$ only wavenumbers
# $2\pi n/L$ exist, so a pattern cannot take an arbitrary wavelength: the measurement has
# a resolution of about $\lambda^2/L$ (`wavelength_resolution`). A small patch therefore
# always "agrees" with the theory to within that resolution; the test of the law is the
# trend over $\eta$, and the deviation must shrink as the patch grows.

# %%
rows = []
for eta in ETAS:
    t0 = time.perf_counter()
    params = GSHParameters.from_dimensionless(eta=eta, kappa=0.0, sigma_e=SIGMA_E)
    grid, model, resolution = make_grid(
        params, "planar", size=WAVELENGTHS_PER_SIDE * params.wavelength
    )
    eq = GSHPDE(params)
    state = random_state(grid, std=0.01, seed=1)
    t_end = RELAX / params.normal_form.a_c
    evo = evolve(eq, state, (0.0, t_end), SolverOptions(tolerance=1e-4))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # coarse patches warn about the defect statistics
        m = analyze(evo.state, wavelength=params.wavelength)
    lam_theory = theory.planar_wavelength(eta)
    rows.append(
        {
            "eta": eta,
            "lambda_theory": lam_theory,
            "lambda_measured": m.dominant_wavelength,
            "resolution": m.wavelength_resolution,
            "rel_dev": abs(m.dominant_wavelength - lam_theory) / lam_theory,
            "label": m.label,
            "amplitude": m.amplitude,
            "grid": grid.shape,
            "status": evo.status,
            "wall_s": time.perf_counter() - t0,
        }
    )

print(
    f"{'eta':>6} {'lambda theory':>14} {'measured':>10} {'+-':>6} {'rel.dev':>8} "
    f"{'pattern':>10} {'U/h':>6} {'grid':>10} {'wall s':>7}"
)
for r in rows:
    print(
        f"{r['eta']:6.3g} {r['lambda_theory']:14.3f} {r['lambda_measured']:10.3f} "
        f"{r['resolution']:6.2f} {r['rel_dev']:8.2%} {r['label']:>10} {r['amplitude']:6.2f} "
        f"{str(r['grid']):>10} {r['wall_s']:7.2f}"
    )

# %% [markdown]
# ## Fit the exponent
#
# On a log-log plot the law is a straight line of slope $-1/3$. A least-squares fit of
# $\log\lambda$ against $\log\eta$ gives the measured exponent.

# %%
eta_arr = np.array([r["eta"] for r in rows])
lam_arr = np.array([r["lambda_measured"] for r in rows])
slope, intercept = np.polyfit(np.log(eta_arr), np.log(lam_arr), 1)
print(
    f"fitted exponent {slope:.4f} (theory -1/3 = {-1 / 3:.4f}), "
    f"prefactor {np.exp(intercept):.3f} (theory 2 pi = {2 * np.pi:.3f})"
)


# %%
def plot_wavelengths(rows, slope, path=None):
    """Log-log plot of the measured wavelengths against lambda = 2 pi eta^(-1/3)."""
    import matplotlib.pyplot as plt

    eta = np.array([r["eta"] for r in rows])
    lam = np.array([r["lambda_measured"] for r in rows])
    err = np.array([r["resolution"] for r in rows])
    grid_eta = np.geomspace(eta.min() / 1.5, eta.max() * 1.5, 100)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.plot(
        grid_eta,
        theory.planar_wavelength(grid_eta),
        "k-",
        label=r"$2\pi\eta^{-1/3}$ (slope $-1/3$)",
    )
    ax.errorbar(
        eta,
        lam,
        yerr=err,
        fmt="o",
        color="tab:red",
        capsize=3,
        label=f"simulation (fit slope {slope:.3f})",
    )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\eta = 3E_s/E_f$")
    ax.set_ylabel(r"wavelength $\lambda / h$")
    ax.set_title("planar wrinkle wavelength")
    ax.legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def plot_example(path=None):
    """The last simulated pattern (largest eta)."""
    from gsh_pypde.plotting import plot_field, show

    fig = plot_field(evo.state, title=f"eta = {ETAS[-1]}, Sigma_e = {SIGMA_E}")
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    show(fig)  # inline in a notebook
    return fig


# %%
if __name__ == "__main__":
    FIGDIR.mkdir(parents=True, exist_ok=True)
    plot_wavelengths(rows, slope, FIGDIR / "01_wavelength.png")
    plot_example(FIGDIR / "01_pattern.png")

# %% [markdown]
# ## The key number
#
# The largest relative deviation between measured and predicted wavelength. With the
# default 16 wavelengths per side we measured 0.7 % (fitted exponent -0.33), well inside
# the box resolution $\lambda/L \approx 6\,\%$ thanks to the parabola refinement of the
# peak; the FAST mode (8 wavelengths per side, three values of $\eta$) gives about 2 %.

# %%
max_rel_dev = max(r["rel_dev"] for r in rows)
print(f"RESULT: max_rel_dev = {max_rel_dev:.4f}")
print(f"RESULT: slope = {slope:.4f}")
