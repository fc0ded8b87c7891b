"""Hexagon-stripe fronts: tracking on synthetic fields, the sign of the front motion,
and the Maxwell point inside the pinning band (gsh_pypde.workflows.fronts)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pde
import pytest

from gsh_pypde import GSHParameters
from gsh_pypde.workflows import fronts as fronts_module
from gsh_pypde.workflows.fronts import (
    FrontRun,
    depinning_stresses,
    front_positions,
    front_states,
    front_strip,
    hexagon_length,
    hexagon_profile,
    run_front,
)

K = 0.7
LAM = 2 * math.pi / K
LC = 2 * LAM  # one hexagon cell along x
NXC, NY, CELLS = 16, 10, 8


def _synthetic(left: float, right: float, width: float):
    """Ideal hexagons (the y-dependent pair of modes on) between tanh masks centred at
    ``left`` and ``right``, stripes cos(kx) elsewhere, on a strip of CELLS cells."""
    ly = 4 * math.pi / (math.sqrt(3) * K)
    grid = pde.CartesianGrid([[0, CELLS * LC], [0, ly]], [CELLS * NXC, NY], periodic=True)
    x, y = grid.cell_coords[..., 0], grid.cell_coords[..., 1]
    hexagons = -(np.cos(K * x) + 2 * np.cos(0.5 * K * x) * np.cos(0.5 * math.sqrt(3) * K * y))
    stripes = -np.cos(K * x)
    mask = 0.5 * (np.tanh((x - left) / width) - np.tanh((x - right) / width))
    cell = hexagons[:NXC]
    ref = float(np.mean(np.sqrt(np.mean((cell - cell.mean(1, keepdims=True)) ** 2, axis=1))))
    return mask * hexagons + (1 - mask) * stripes, ref


def test_front_tracking_at_lattice_symmetry_points_is_exact():
    # fronts at cell boundaries (mirror planes of the lattice) with a symmetric envelope:
    # the cell average of the rms is exactly one half there; 1e-6 wavelengths allows
    # the tanh tails that reach across the periodic strip (e^-8 at 4 cells) and round-off
    left, right = 2 * LC, 6 * LC
    u, ref = _synthetic(left, right, LAM)
    profile = hexagon_profile(u, NXC, ref)
    fronts = front_positions(profile, CELLS * LC)
    assert [s for _, s in fronts] == [1, -1]
    assert abs(fronts[0][0] - left) < 1e-6 * LAM
    assert abs(fronts[1][0] - right) < 1e-6 * LAM
    assert abs(hexagon_length(profile, CELLS * LC) - (right - left)) < 1e-6 * LAM
    # deep inside each domain: 1 and 0 (the tanh tails at 2 cells: 1e-3)
    assert abs(profile[int(4 * NXC)] - 1) < 2e-3 and profile[0] < 2e-3


@pytest.mark.parametrize(("shift_l", "shift_r", "width"), [(0.3, 0.7, 0.5), (0.5, 0.25, 2.0)])
def test_front_tracking_off_symmetry_points(shift_l, shift_r, width):
    # off the mirror planes the lattice's modulation inside the averaging window biases
    # the crossing: measured up to 0.08 wavelengths for a front half a wavelength wide;
    # 0.1 wavelengths is that bound with a margin (a hop of a front is one wavelength)
    left, right = 2 * LC + shift_l * LAM, 5 * LC + shift_r * LAM
    u, ref = _synthetic(left, right, width * LAM)
    fronts = front_positions(hexagon_profile(u, NXC, ref), CELLS * LC)
    assert [s for _, s in fronts] == [1, -1]
    assert abs(fronts[0][0] - left) < 0.1 * LAM
    assert abs(fronts[1][0] - right) < 0.1 * LAM


def test_profile_of_pure_states():
    u, ref = _synthetic(-1e9, 1e9, LAM)  # hexagons everywhere (the mask is 1)
    profile = hexagon_profile(u, NXC, ref)
    # the cell average of a periodic function over its period: exact to round-off
    assert np.allclose(profile, 1.0, atol=1e-12)
    assert front_positions(profile, CELLS * LC) == []
    assert hexagon_length(profile, CELLS * LC) == CELLS * LC
    stripes = np.tile(-np.cos(K * (np.arange(CELLS * NXC) + 0.5) * LC / NXC)[:, None], (1, NY))
    assert hexagon_length(hexagon_profile(stripes, NXC, ref), CELLS * LC) == 0.0


def test_profile_refuses_bad_input():
    with pytest.raises(ValueError, match="cell_points"):
        hexagon_profile(np.zeros((8, 4)), 1, 1.0)
    with pytest.raises(ValueError, match="reference"):
        hexagon_profile(np.zeros((8, 4)), 4, 0.0)
    with pytest.raises(ValueError, match="orientation"):
        hexagon_profile(np.zeros((8, 4)), 4, 1.0, "diagonal")


def test_runs_refuse_bad_input_before_computing():
    params = _scene(1.0)
    with pytest.raises(ValueError, match="t_max"):
        run_front(params, 1.0, t_max=-1.0)
    with pytest.raises(ValueError, match="transient"):
        run_front(params, 1.0, t_max=100.0, transient=200.0)
    with pytest.raises(ValueError, match="sigma_values"):
        fronts_module.front_velocity(params, [])
    with pytest.raises(ValueError, match="sigma_e"):
        fronts_module.front_velocity(params, [-2.0])
    with pytest.raises(ValueError, match="orientation"):
        front_states(params, orientation="diagonal")
    with pytest.raises(ValueError, match="ppw"):
        front_states(params, ppw=2.0)


def _scene(sigma: float, R: float = 40.0) -> GSHParameters:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return GSHParameters.from_dimensionless(eta=0.328, R_over_h=R, sigma_e=sigma)


@pytest.mark.parametrize(("orientation", "mode"), [("parallel", (2, 0)), ("oblique", (-1, 1))])
def test_initial_strip_tiles_the_cell_states(orientation, mode):
    states = front_states(_scene(1.0), orientation=orientation)
    strip = front_strip(states, 8)
    nx = states.cell.shape[0]
    # the middle cells are the hexagon cell, the end cells the stripes (the tanh masks
    # of one wavelength are below e^-4 two wavelengths from a front: 2 % of U)
    U = float(np.ptp(states.hexagons))
    assert np.max(np.abs(strip.data[3 * nx : 4 * nx] - states.hexagons)) < 0.02 * U
    assert np.max(np.abs(strip.data[:nx] - states.stripes)) < 0.02 * U
    # the stripes are the mode of their orientation (k_c: two wavelengths per cell)
    # and it carries the phase of that mode of the hexagons
    coeffs = np.abs(np.fft.rfft2(states.stripes))
    coeffs[0, 0] = 0.0  # the mean
    assert np.unravel_index(np.argmax(coeffs), coeffs.shape) == (mode[0] % nx, mode[1])
    cs = np.fft.rfft2(states.stripes)[mode]
    ch = np.fft.rfft2(states.hexagons)[mode]
    assert abs(np.angle(cs / ch)) < 1e-9
    # the tracker finds the two fronts at the masks' centres, two and six cells along
    # (cell boundaries, mirror or rotation centres of both states): to 0.01 wavelengths,
    # the jump of the mean across a front is all that breaks the symmetry
    length = strip.grid.axes_bounds[0][1]
    profile = hexagon_profile(strip.data, nx, states.reference, orientation)
    found = front_positions(profile, length)
    assert [sign for _, sign in found] == [1, -1]
    lam = states.params.wavelength
    assert abs(found[0][0] - 2 * length / 8) < 0.01 * lam
    assert abs(found[1][0] - 6 * length / 8) < 0.01 * lam
    with pytest.raises(ValueError, match="cells"):
        front_strip(states, 2)


#: a small strip (4 cells, 8 wavelengths) and short runs: far from the band the fronts
#: cross a cell in 600-3000 time units; a front made by the masks relaxes to its pinned
#: position within about 1500 (R/h = 40, measured), so the fit starts there
SMALL = {"cells": 4, "t_max": 4000.0, "transient": 1500.0}


def test_hexagons_invade_far_below_and_stripes_far_above_the_band():
    # R/h = 200: the pinning band and the Maxwell point lie between 0.15 and 0.3
    # (benchmarks/fronts.py); 0.05 and 1.5 are far outside it
    below = run_front(_scene(0.05, 200.0), 0.05, **SMALL)
    above = run_front(_scene(1.5, 200.0), 1.5, **SMALL)
    assert below.motion == 1 and below.velocity > 0
    assert above.motion == -1 and above.velocity < 0
    # the record ends when a domain shrinks below one cell: the invaded one
    assert below.W[-1] > below.W[0] and above.W[-1] < above.W[0]
    # the pattern of lower energy invades
    assert below.energy_difference > 0 > above.energy_difference


@pytest.mark.parametrize(
    ("R", "lo", "hi", "inside"),
    [
        # narrow band: the sign changes on both sides of the Maxwell point
        (200.0, 0.15, 0.3, False),
        # wide band (Sigma_d- = 1.2, no stripe invasion up to 24): pinned on both sides
        (40.0, 1.8, 2.0, True),
    ],
)
def test_maxwell_point_lies_in_the_pinning_band(R, lo, hi, inside):
    runs = [run_front(_scene(s, R), s, **SMALL) for s in (lo, hi)]
    # the Maxwell point (equal energy densities of the two k_c states) is between lo, hi
    assert runs[0].energy_difference > 0 > runs[1].energy_difference
    # a front never moves towards the state of higher energy
    assert all(r.motion * r.energy_difference >= 0 for r in runs)
    if inside:
        assert [r.motion for r in runs] == [0, 0]
    else:
        assert [r.motion for r in runs] == [1, -1]


def _fake_run(sigma: float, lo: float = 1.3, hi: float = 2.7) -> FrontRun:
    """A run with the velocity of a saddle-node depinning at lo and hi."""
    v = math.sqrt(max(lo - sigma, 0.0)) - math.sqrt(max(sigma - hi, 0.0))
    motion = int(np.sign(v))
    empty = np.zeros(0)
    energy = {"hexagons": 0.0, "stripes": 0.0}
    return FrontRun(sigma, v, motion, 0.0, "finished", energy, empty, empty, empty)


def test_depinning_stresses_bisect(monkeypatch):
    calls = []

    def fake(params, sigma, **kwargs):
        calls.append(sigma)
        return _fake_run(sigma)

    monkeypatch.setattr(fronts_module, "run_front", fake)
    out = depinning_stresses(_scene(1.0), [0.5, 1.0, 2.0, 3.0, 4.0], tol=1e-3)
    lo, up = out["lower"], out["upper"]
    assert lo["bracket"][0] < 1.3 <= lo["bracket"][1] and up["bracket"][0] <= 2.7 < up["bracket"][1]
    assert lo["bracket"][1] - lo["bracket"][0] < 1e-3 and up["bracket"][1] - up["bracket"][0] < 1e-3
    assert [c["motion"] for c in out["changes"]] == [(1, 0), (0, -1)]
    # each bracket of width 1 halves to below 1e-3 in 10 steps
    assert len(calls) == 5 + 2 * 10
    none = depinning_stresses(_scene(1.0), [0.5, 2.0], tol=1e-3)
    assert none["upper"]["value"] is None
    # the note names the largest stress run, not the last one bisected (near 1.3)
    assert none["upper"]["note"] == "no stripe invasion in the scan (up to 2)"
    # stripes invading from the first stress on, pinned further up (no edge either side)
    monkeypatch.setattr(
        fronts_module,
        "run_front",
        lambda p, s, **kw: _fake_run(s, -1.0, 0.0) if s < 3 else _fake_run(s, -1.0, 1e9),
    )
    late = depinning_stresses(_scene(1.0), [0.5, 1.0, 4.0], tol=1e-3)
    assert late["upper"]["value"] is None and late["lower"]["value"] is None
    assert late["upper"]["note"] == "stripes invade already at the smallest stress scanned (0.5)"
    assert late["lower"]["note"] == "no hexagon invasion in the scan (from 0.5)"
    # a jump from +1 to -1: both edges share one bracket, bisected once
    calls.clear()
    monkeypatch.setattr(
        fronts_module, "run_front", lambda p, s, **kw: calls.append(s) or _fake_run(s, 1.3, 1.3)
    )
    jump = depinning_stresses(_scene(1.0), [0.5, 1.0, 2.0], tol=1e-3)
    assert jump["lower"]["bracket"] == jump["upper"]["bracket"]
    assert len(calls) == len(set(calls)) == 3 + 10


def test_public_names():
    import gsh_pypde

    for name in ("front_velocity", "depinning_stresses", "FrontRun", "plot_thresholds"):
        assert name in gsh_pypde.__all__ and getattr(gsh_pypde, name) is not None


def test_plot_thresholds_draws_every_kind_of_threshold():
    from gsh_pypde.plotting import plot_thresholds

    fronts = [
        # a band open at the top (no stripe invasion in the scan), both Maxwell points
        {
            "R_over_h": 40.0,
            "sigma_d_lower": 1.2,
            "sigma_d_upper": None,
            "sigma_scan": (0.05, 24.0),
            "maxwell_kc": 1.9,
            "maxwell_relaxed": 2.5,
        },
        {
            "R_over_h": 200.0,
            "sigma_d_lower": 0.2,
            "sigma_d_upper": 0.26,
            "sigma_scan": (0.05, 24.0),
            "maxwell_kc": 0.23,
        },
        {
            "R_over_h": 0.0,
            "sigma_d_lower": None,
            "sigma_d_upper": None,
            "sigma_scan": (1.0, 6.0),
            "maxwell_kc": None,
        },
    ]
    stability = [
        {
            "R_over_h": 40.0,
            "gsh_hexagon_fold": -0.37,
            "gsh_stripe_lower": 0.87,
            "gsh_hexagon_upper": None,
        }
    ]
    fig = plot_thresholds(fronts, stability=stability, bloch={40.0: 33.6})
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for part in (
        "Eq. 3",
        "hexagon fold",
        "Bloch",
        "pinned",
        "Maxwell point (k_c)",
        "relaxed",
        "invade below",
        "invade above",
    ):
        assert any(part in label for label in labels), part
    assert ax.get_xscale() == "log" and "flat" in [t.get_text() for t in ax.get_xticklabels()]
