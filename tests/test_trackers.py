"""Tests of the energy/amplitude and steady-state trackers."""

from __future__ import annotations

import csv

import numpy as np
import pde
import pytest

import gsh_pypde.solvers  # noqa: F401  (registers the "spectral_etd" solver)
from gsh_pypde.grids import field_extrema
from gsh_pypde.parameters import GSHParameters
from gsh_pypde.pde import GSHPDE
from gsh_pypde.trackers import COLUMNS, EnergyTracker, SteadyStateTracker

PARAMS = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025, sigma_e=1.0)


def _state(rng, n=16, n_wave=2):
    length = n_wave * PARAMS.wavelength
    grid = pde.CartesianGrid([[0, length]] * 2, [n, n], periodic=True)
    return pde.ScalarField(grid, 0.05 * rng.standard_normal(grid.shape))


def test_energy_tracker_records_and_writes_csv(rng, tmp_path):
    eq = GSHPDE(PARAMS)
    tracker = EnergyTracker(eq, interrupts=10.0)
    res = eq.solve(_state(rng), t_range=100, solver="spectral_etd", tracker=tracker)
    arr = tracker.to_arrays()
    np.testing.assert_allclose(arr["t"], np.arange(0, 101, 10.0))
    last = tracker.data[-1]
    # the series has the samples' extremes (the band-limited ones cost more than the
    # steps: EnergyTracker's docstring); those of the band-limited field are never inside
    lo, hi = field_extrema(res)
    assert last["u_max"] == res.data.max() and hi >= res.data.max()
    assert last["amplitude"] == pytest.approx(np.ptp(res.data)) and hi - lo >= np.ptp(res.data)
    assert last["rms"] == pytest.approx(np.sqrt(np.mean(res.data**2)))
    # the solver ran with its default dealias "2" (the basis' best): the same energy
    assert last["energy"] == pytest.approx(
        eq.energy(res, method="spectral", dealias="2"), rel=1e-12
    )
    path = tmp_path / "series.csv"
    tracker.to_csv(path)
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == COLUMNS and len(rows) == len(arr["t"])
    assert float(rows[-1]["energy"]) == pytest.approx(last["energy"], rel=1e-12)


def test_energy_tracker_with_pypde_solver_uses_fd_energy(rng):
    """Works with any solver; under py-pde's solvers the FD energy is the Lyapunov one."""
    eq = GSHPDE(PARAMS)
    grid = pde.CartesianGrid([[0, 8]], [16], periodic=True)  # 1d: dx = 0.5
    state = pde.ScalarField(grid, 0.5 * rng.standard_normal(grid.shape))
    tracker = EnergyTracker(eq, interrupts=0.5)
    # 1d explicit Euler needs dt < dx^4/(4 gamma2) ~ 0.19; dt = 0.01
    eq.solve(state, t_range=5, dt=0.01, solver="euler", backend="numpy", tracker=tracker)
    assert tracker._method == "fd"
    energy = tracker.to_arrays()["energy"]
    # exact Lyapunov function of the semi-discrete system; Euler below its limit keeps it
    # decreasing; slack for round-off only
    assert np.all(np.diff(energy) <= 1e-12 * np.abs(energy[1:]))


def test_steady_state_tracker_stops_converged_run(rng):
    eq = GSHPDE(PARAMS)
    state = _state(rng)
    steady = SteadyStateTracker(eq, window=200.0, interrupts=20.0)
    _, info = eq.solve(state, t_range=1e6, solver="spectral_etd", tracker=steady, ret_info=True)
    assert steady.steady
    t_final = info["controller"]["t_final"]
    assert t_final < 1e6 and steady.t_steady == pytest.approx(t_final)
    assert "steady state" in info["controller"]["stop_reason"]


def test_steady_state_tracker_does_not_stop_early(rng):
    eq = GSHPDE(PARAMS)
    steady = SteadyStateTracker(eq, window=50.0, interrupts=5.0)
    # the pattern is still growing out of noise at t < 300: energy changes by O(1)
    _, info = eq.solve(
        _state(rng), t_range=300, solver="spectral_etd", tracker=steady, ret_info=True
    )
    assert not steady.steady
    assert info["controller"]["stop_reason"] == "Reached final time"


def test_steady_state_defaults_and_validation():
    eq = GSHPDE(PARAMS)
    tr = SteadyStateTracker(eq)
    assert tr.window == pytest.approx(10 / PARAMS.a_c)
    assert tr.rtol == 1e-5
    for kwargs, match in (
        ({"window": -1.0}, "window"),
        ({"rtol": 0.0}, "rtol"),
        ({"atol": -1.0}, "atol"),
        ({"method": "x"}, "method"),
    ):
        with pytest.raises(ValueError, match=match):
            SteadyStateTracker(eq, **kwargs)
    with pytest.raises(ValueError, match="GSHPDE"):
        EnergyTracker(object())


def test_anchored_interrupts_depend_on_t_alone():
    from gsh_pypde.trackers import AnchoredInterrupts

    ai = AnchoredInterrupts(10.0)
    assert ai.initialize(3.0) == 10.0
    # called early (9.9 for 10) the solver still stops at 10: the stop times are a
    # function of t alone, which a resumed run needs to take the same steps
    assert ai.next(9.9) == 10.0 and ai.next(10.0) == 20.0
    assert ai.next(47.0) == 50.0  # a late call skips to the next multiple after t
    # due: once per interrupt time, at the first call at or after it
    assert ai.initialize(0.0) == 0.0 and ai.due(0.0) and not ai.due(9.9)
    assert ai.due(3 * 0.1 / 0.1 * 10.0 / 3) and not ai.due(10.0) and not ai.due(19.0)
    assert ai.due(20.4) and ai.due(20.4) and ai.due(47.0) and not ai.due(49.0)
    resumed = AnchoredInterrupts(10.0, include_start=False)
    assert resumed.initialize(30.0) == 40.0  # a run resumed at 30 fires at 40, 50, ...


def test_early_calls_add_no_rows(rng):
    """Regression: another tracker every 3.7 makes py-pde call the energy tracker up to
    half a step before its multiples of 10; it recorded t = 9.x and again t = 10."""
    from gsh_pypde.trackers import AnchoredInterrupts

    eq = GSHPDE(PARAMS)
    tracker = EnergyTracker(eq, interrupts=AnchoredInterrupts(10.0))
    other = pde.CallbackTracker(lambda state, t: None, interrupts=3.7)
    eq.solve(_state(rng), t_range=100, solver="spectral_etd", tracker=[tracker, other])
    np.testing.assert_allclose(tracker.to_arrays()["t"], np.arange(0, 101, 10.0))


def test_steps_passing_tracker_times_still_record(rng):
    """Regression: with evolve(exact_times=False) the trackers are called up to one step
    after their times; the energy series and the checkpoints recorded nothing at all
    (due accepted only the exact multiples)."""
    from gsh_pypde.trackers import AnchoredInterrupts
    from gsh_pypde.workflows.simulate import SolverOptions, evolve

    eq = GSHPDE(PARAMS)
    tracker = EnergyTracker(eq, interrupts=AnchoredInterrupts(10.0))
    evo = evolve(
        eq, _state(rng), (0.0, 100.0), SolverOptions(tolerance=1e-4), trackers=[tracker],
        exact_times=False,
    )  # fmt: skip
    assert evo.status == "finished"
    t = tracker.to_arrays()["t"]
    # a row at the first call at or after each multiple of 10 reached (steps grow past
    # 10 here, so some multiples share a call): never two rows between two multiples
    k = np.floor(t / 10.0 + 1e-9)
    assert k[0] == 0 and t[-1] == 100.0 and np.all(np.diff(k) >= 1)
    assert len(t) >= 6  # measured 8 (t = 0, 14.2, 20.9, 31.3, ...); before the fix 2 (0, 100)
