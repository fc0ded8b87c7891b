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
# # Tutorial 5: what each setting buys, measured
#
# Three knobs trade accuracy for speed:
#
# * `tolerance`, the local error tolerance of the adaptive ETD time stepper (default 1e-4);
# * `dealias`, how finely the nonlinear products are evaluated: `"3/2"` makes quadratic
#   products exact, `"2"` (default) cubic ones. The GSH nonlinearity is cubic
#   ($cu^3$, $\Gamma_2 u^2\Delta u$, ...), so only `"2"` is free of aliasing;
# * points per wavelength of the grid (default 8).
#
# We run the same scene with each setting, compare with a converged reference, and report
# the error in the energy density and in the amplitude against the CPU time.
#
# **A fair comparison needs a deterministic, smooth start.** Starting every run from
# random noise would compare different patterns, not different accuracies (pattern
# formation from noise is chaotic). So every run starts from the same analytic field,
# perturbed hexagons, that every grid represents exactly, and the runs are compared at a
# fixed time.

# %%
from __future__ import annotations

import os
import time
import warnings
from pathlib import Path

import numpy as np
import pde as pypde

from gsh_pypde import GSHParameters
from gsh_pypde.pde import GSHPDE
from gsh_pypde.workflows.simulate import (
    SolverOptions,
    choose_planar_grid,
    evolve,
    random_state,
)

FAST = os.environ.get("GSH_TUTORIAL_FAST") == "1"
FIGDIR = Path(os.environ.get("GSH_TUTORIAL_FIGDIR", "tutorial_figures"))

ETA, R_OVER_H = 0.328, 80.0
SIGMA_E = 1.0  # the accuracy scene
SIGMA_E_ALIAS = 3.0  # a larger stress for the dealiasing comparison
WAVELENGTHS = 6 if not FAST else 4
T_END = 600.0 if not FAST else 300.0
DEFAULT = {"tolerance": 1e-4, "dealias": "2", "ppw": 8}
REFERENCE = {"tolerance": 1e-7, "dealias": "2", "ppw": 16, "scheme": "etdrk4"}

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    params = GSHParameters.from_dimensionless(eta=ETA, kappa=1 / R_OVER_H, sigma_e=SIGMA_E)
SIZE = WAVELENGTHS * params.wavelength


# %% [markdown]
# ## Helpers
#
# `initial_state` samples perturbed inward hexagons on any grid. `fine_amplitude`
# measures $U = \max u - \min u$ of the spectral (trigonometric) interpolant, located on
# a fine zero-padded grid and polished by a local optimisation: the
# grid maximum of a coarse grid misses the tips of the dimples, and that sampling error
# would otherwise be blamed on the solver.


# %%
def make_patch(p, ppw):
    (Lx, Ly), (nx, ny), _ = choose_planar_grid(p, SIZE, None, ppw=ppw)
    return pypde.CartesianGrid([[0, Lx], [0, Ly]], [nx, ny], periodic=True)


def initial_state(grid, p):
    x, y = grid.cell_coords[..., 0], grid.cell_coords[..., 1]
    (_, Lx), (_, Ly) = grid.axes_bounds
    k = p.k_c
    hexagons = np.cos(k * x) + 2 * np.cos(k * x / 2) * np.cos(np.sqrt(3) * k * y / 2)
    perturbation = np.sin(2 * np.pi * x / Lx) * np.cos(4 * np.pi * y / Ly) + 0.5 * np.cos(
        2 * np.pi * (x / Lx + y / Ly)
    )
    return pypde.ScalarField(grid, -0.3 * hexagons + 0.3 * perturbation, label="u")


def fine_amplitude(state, points_per_wavelength=64):
    """max u - min u of the spectral interpolant, polished by a local optimisation."""
    from scipy.optimize import minimize

    data = state.data
    nx, ny = data.shape
    (x0, x1), (y0, y1) = state.grid.axes_bounds
    Lx, Ly = x1 - x0, y1 - y0
    c = np.fft.fft2(data) / data.size
    kx = 2 * np.pi * np.fft.fftfreq(nx, d=Lx / nx)
    ky = 2 * np.pi * np.fft.fftfreq(ny, d=Ly / ny)
    # a fine grid by zero padding (about `points_per_wavelength` points per wavelength)
    factor = int(np.ceil(points_per_wavelength * WAVELENGTHS / nx))
    big = np.zeros((factor * nx, factor * ny), complex)
    hx, hy = nx // 2, ny // 2
    big[:hx, :hy], big[:hx, -hy:] = c[:hx, :hy], c[:hx, -hy:]
    big[-hx:, :hy], big[-hx:, -hy:] = c[-hx:, :hy], c[-hx:, -hy:]
    fine = np.fft.ifft2(big).real * big.size
    dx, dy = Lx / nx, Ly / ny  # cell-centred grid: sample i sits at (i + 1/2) dx

    def u_at(pos, sign):
        phase = np.exp(
            1j * (kx[:, None] * (pos[0] - x0 - dx / 2) + ky[None, :] * (pos[1] - y0 - dy / 2))
        )
        return sign * float(np.sum(c * phase).real)

    from scipy.ndimage import maximum_filter, minimum_filter

    extrema = []
    for sign, filt in ((-1.0, maximum_filter), (1.0, minimum_filter)):
        # the few most extreme local extrema of the fine grid, each polished
        local = np.argwhere(fine == filt(fine, size=factor, mode="wrap"))
        values = sign * fine[local[:, 0], local[:, 1]]
        best = []
        for i, j in local[np.argsort(values)[:6]]:
            start = np.array([x0 + dx / 2 + i * dx / factor, y0 + dy / 2 + j * dy / factor])
            res = minimize(
                u_at,
                start,
                args=(sign,),
                method="Nelder-Mead",
                options={"xatol": 1e-7, "fatol": 1e-13},
            )
            best.append(res.fun)
        extrema.append(sign * min(best))
    return float(extrema[0] - extrema[1])


def run(p, *, tolerance, dealias, ppw, scheme="etdrk2"):
    grid = make_patch(p, ppw)
    eq = GSHPDE(p)
    state = initial_state(grid, p)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    evo = evolve(
        eq, state, (0.0, T_END), SolverOptions(tolerance=tolerance, dealias=dealias, scheme=scheme)
    )
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    ok = evo.status != "diverged"
    return {
        "tolerance": tolerance,
        "dealias": dealias,
        "ppw": ppw,
        "scheme": scheme,
        "grid": grid.shape,
        "status": evo.status,
        "steps": evo.solver.get("steps"),
        "cpu_s": cpu,
        "wall_s": wall,
        "energy": eq.energy(evo.state, method="spectral", dealias="2") / grid.volume
        if ok
        else np.nan,
        "U": fine_amplitude(evo.state) if ok else np.nan,
    }


# %% [markdown]
# ## The reference and the three sweeps

# %%
ref = run(params, **REFERENCE)
print(
    f"reference ({REFERENCE}): energy density {ref['energy']:.8f}, U = {ref['U']:.6f} h, "
    f"grid {ref['grid']}, {ref['steps']} steps, {ref['cpu_s']:.1f} CPU s"
)

settings = []
for tol in (1e-3, 1e-4, 1e-5):
    settings.append(("tolerance", {**DEFAULT, "tolerance": tol}))
for ppw in (6, 8, 12):
    settings.append(("points per wavelength", {**DEFAULT, "ppw": ppw}))
for dealias in ("3/2", "2"):
    settings.append(("dealias", {**DEFAULT, "dealias": dealias}))

rows = []
for knob, s in settings:
    r = run(params, **s)
    r["knob"] = knob
    r["err_energy"] = abs(r["energy"] - ref["energy"]) / abs(ref["energy"])
    r["err_U"] = abs(r["U"] - ref["U"]) / ref["U"]
    rows.append(r)

# %% [markdown]
# ## Dealiasing and long runs at a larger stress
#
# Aliasing errors grow with the amplitude, i.e. with the stress. Here each dealiasing
# option runs at $\Sigma_e = 3$ from random noise for `T_LONG` time units, the way a user
# would run it; no reference is needed, the question is whether the run survives.
# `evolve` never raises on a blow-up: it reports status `"diverged"` and the time.
#
# How to read the outcome: if `"2"` survives where `"3/2"` does not, the culprit is
# aliasing. If all options diverge at about the same time, it is not aliasing but the
# time stepping. (An earlier version of the solver did exactly that here: all three
# diverged near $t \approx 4300$ because its error estimate missed an instability of the
# explicit nonlinear part at large steps; the solver now also rejects any step that
# raises the energy, and all three finish.)

# %%
T_LONG = 5000.0
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    p_hi = params.with_sigma_e(SIGMA_E_ALIAS)
alias_rows = []
for dealias in ("none", "3/2", "2"):
    grid = make_patch(p_hi, DEFAULT["ppw"])
    cpu0 = time.process_time()
    evo = evolve(
        GSHPDE(p_hi),
        random_state(grid, std=0.01, seed=1),
        (0.0, T_LONG),
        SolverOptions(tolerance=DEFAULT["tolerance"], dealias=dealias),
    )
    r = {
        "dealias": dealias,
        "status": evo.status,
        "t": evo.t,
        "steps": evo.solver.get("steps"),
        "cpu_s": time.process_time() - cpu0,
    }
    alias_rows.append(r)
    print(
        f"Sigma_e = {SIGMA_E_ALIAS}, noise start: dealias {dealias:>4}: {r['status']:>8} at "
        f"t = {r['t']:.0f}, {r['steps']} steps, {r['cpu_s']:.2f} CPU s"
    )

# %% [markdown]
# ## The table
#
# Relative errors at $t = $ `T_END` against the reference. Times are CPU seconds of
# this process (wall time on a shared machine depends on the neighbours).

# %%
header = (
    f"{'knob':>22} {'tol':>7} {'dealias':>7} {'ppw':>4} {'grid':>10} {'steps':>6} "
    f"{'CPU s':>7} {'err energy':>11} {'err U':>9}"
)
print(header)
for r in rows:
    print(
        f"{r['knob']:>22} {r['tolerance']:7.0e} {r['dealias']:>7} {r['ppw']:4d} "
        f"{str(r['grid']):>10} {r['steps']:6d} {r['cpu_s']:7.2f} {r['err_energy']:11.2e} "
        f"{r['err_U']:9.2e}"
    )

# %% [markdown]
# How to read it:
#
# * **tolerance** mostly sets the number of steps; the error follows it roughly
#   proportionally until the spatial error takes over.
# * **points per wavelength**: spectral accuracy makes the error fall very fast with
#   resolution; 6 points per wavelength is visibly worse, 8 is the default.
# * **dealiasing**: `"3/2"` is cheaper per step, and in this short, smooth run its error
#   is as small as that of `"2"`. Aliasing bites in long runs at large amplitude: in the
#   project's measurements `"3/2"` blew up at moderate stress on planar patches where
#   `"2"` did not, which is why `"2"` (alias-free for a cubic nonlinearity) is the
#   default. The long-run check above shows the current state of affairs at
#   $\Sigma_e = 3$.


# %%
def plot(path=None):
    """Error against CPU time for each knob."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    markers = {"tolerance": "o-", "points per wavelength": "s-", "dealias": "^-"}
    for knob, style in markers.items():
        sel = [r for r in rows if r["knob"] == knob]
        cpu = [r["cpu_s"] for r in sel]
        for ax, key in zip(axes, ("err_energy", "err_U"), strict=True):
            ax.plot(cpu, [max(r[key], 1e-16) for r in sel], style, label=knob)
            for r in sel:
                txt = {
                    "tolerance": f"{r['tolerance']:.0e}",
                    "points per wavelength": str(r["ppw"]),
                    "dealias": r["dealias"],
                }[knob]
                ax.annotate(
                    txt,
                    (r["cpu_s"], max(r[key], 1e-16)),
                    fontsize=7,
                    textcoords="offset points",
                    xytext=(3, 3),
                )
    for ax, title in zip(axes, ("energy density", "amplitude U"), strict=True):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU time [s]")
        ax.set_ylabel("relative error")
        ax.set_title(f"{title} at t = {T_END:g}")
        ax.legend(fontsize="small")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def write_table(path):
    """The table as Markdown, for the documentation."""
    lines = [
        "| knob | tol | dealias | points/wavelength | grid | steps | CPU s | "
        "error energy | error U |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['knob']} | {r['tolerance']:.0e} | {r['dealias']} | {r['ppw']} | "
            f"{r['grid'][0]} x {r['grid'][1]} | {r['steps']} | {r['cpu_s']:.2f} | "
            f"{r['err_energy']:.1e} | {r['err_U']:.1e} |"
        )
    lines.append("")
    lines.append(
        f"Long runs (t = {T_LONG:g}) from noise at Sigma_e = {SIGMA_E_ALIAS}: "
        + "; ".join(f"'{r['dealias']}' {r['status']} at t = {r['t']:.0f}" for r in alias_rows)
        + "."
    )
    Path(path).write_text("\n".join(lines) + "\n")


# %%
if __name__ == "__main__":
    FIGDIR.mkdir(parents=True, exist_ok=True)
    plot(FIGDIR / "05_speed_accuracy.png")
    write_table(FIGDIR / "05_table.md")

# %% [markdown]
# ## The key result
#
# The relative error of the default settings (tolerance 1e-4, dealias "2", 8 points per
# wavelength) in the energy density.

# %%
default_row = next(
    r for r in rows if r["knob"] == "tolerance" and r["tolerance"] == DEFAULT["tolerance"]
)
print(f"RESULT: default_energy_error = {default_row['err_energy']:.3e}")
print(f"RESULT: default_amplitude_error = {default_row['err_U']:.3e}")
