"""No speed traps on meshes: trackers do not change the steps (each new step size is a
sparse factorisation), a factorisation serves every step of its size, and the cost
estimate of a run follows its pace. Counts, not timings: no test here measures time."""

from __future__ import annotations

import numpy as np
import pde
import pytest

from gsh_pypde import GSHParameters
from gsh_pypde.grids import mesh as gm
from gsh_pypde.pde import GSHPDE
from gsh_pypde.solvers import SpectralETDSolver
from gsh_pypde.workflows import monitor as mon

COEF = {"gamma0": -0.08, "a": 0.015, "c": 0.0095, "nu": 0.5, "b": 0.0}


@pytest.fixture(scope="module")
def scene():
    """A sphere of radius 6 with 642 vertices (mean edge 0.9, 10 vertices per
    wavelength 9.07) and a small random start."""
    grid = gm.icosphere(6.0, frequency=8)
    eq = GSHPDE(GSHParameters.from_coefficients(**COEF))
    return eq, pde.ScalarField(grid, grid.random_normal(0.1, 3))


def _solve(eq, u0, tracker, **kwargs):
    out, info = eq.solve(
        u0.copy(), t_range=40.0, solver="spectral_etd", tracker=tracker, ret_info=True, **kwargs
    )
    return out.data, info["solver"]


def test_trackers_take_the_steps_of_a_run_without_them(scene):
    """py-pde's default trackers (progress and consistency, every second of wall time)
    and a tracker at 59 irregular times take the steps and factorisations of the run
    with ``tracker=None``, and so give its result (the same arithmetic: round-off,
    1e-12). Landing on every tracker time (``exact_times=True``, what the solver did on
    meshes before) shortens steps and factorises each shortened size: more steps and
    more factorisations, which is what this test guards against."""
    eq, u0 = scene
    ref, info_ref = _solve(eq, u0, None)
    calls = []
    times = 40.0 * (np.arange(1, 60) / 60.0) ** 1.5  # irregular: each cut a new size
    every = pde.trackers.CallbackTracker(lambda s, t: calls.append(t), interrupts=times)
    for tracker in ("auto", every):
        data, info = _solve(eq, u0, tracker)
        assert info["steps"] == info_ref["steps"]
        assert info["factorizations"] == info_ref["factorizations"]
        np.testing.assert_allclose(data, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # the tracker was called once per step at most, each time at or after its time
    assert 0 < len(calls) <= info_ref["steps"] + 1
    _, info_exact = _solve(eq, u0, every, exact_times=True)
    assert info_exact["steps"] > info_ref["steps"]
    assert info_exact["factorizations"] > info_ref["factorizations"]


def test_a_factorisation_serves_every_step_of_its_size(scene):
    """Fixed steps: one factorisation for the whole run. Adaptive steps: a
    factorisation only where the step size changes (sizes from the grid 2**(j/3); the
    last four sizes are kept, so a size used again soon is not factorised again): at
    most one per run of equal sizes, and fewer than the steps."""
    eq, u0 = scene
    _, info = _solve(eq, u0, None, dt=0.5)
    assert info["steps"] == 80 and info["factorizations"] == 1
    solver = SpectralETDSolver(eq)
    stepper = solver.make_stepper(u0.copy())
    scheme = solver.scheme_object
    sizes = []
    step = scheme.step

    def recording(c, h):
        sizes.append(h)
        return step(c, h)

    scheme.step = recording
    stepper(u0.copy(), 0.0, 200.0)
    changes = 1 + sum(a != b for a, b in zip(sizes, sizes[1:], strict=False))
    assert scheme.factorizations <= changes < len(sizes)
    assert solver.info["factorizations"] == scheme.factorizations


def test_cost_estimate_skips_the_growing_steps_and_factorisations(monkeypatch):
    """Regression: a mesh run was estimated at "2 h 22 min" to "1.3 days" and took 4-8
    minutes (the mean pace of its first steps, each a new step size and so a sparse
    factorisation). Here (a fake clock) eight steps of 4 s grow the step 2.5-fold each,
    then steps of 0.4 s at dt 25, one in five of them a factorisation of 4 s, run to
    t = 3000 (161 s): no estimate while the step grows (the pace of the growing steps
    read 300 times the real total), then every estimate within a factor 3 of it, and
    no cost warning."""
    clock = [0.0]
    monkeypatch.setattr(mon.time, "monotonic", lambda: clock[0])
    steps = [(4.0, 0.1 * 2.5**k) for k in range(8)]
    t = sum(dt for _, dt in steps)
    k = 0
    while t < 3000.0:
        steps.append((4.0 if k % 5 == 4 else 0.4, 25.0))
        t, k = t + 25.0, k + 1
    total = sum(c for c, _ in steps)
    m = mon.RunMonitor(0.0, 3000.0)
    estimates, t = [], 0.0
    with m:
        for i, (c, dt) in enumerate(steps):
            clock[0] += c
            t += dt
            m.check(t)
            if i < 8:
                assert m.estimate_s is None  # still growing (or too few steps)
            elif m.estimate_s is not None:
                estimates.append((clock[0] + m.estimate_s) / total)
            m.estimate_s = None  # record each estimate once
    assert estimates and all(1 / 3 <= r <= 3 for r in estimates), estimates
    assert not m._warned


def test_a_linear_run_grows_its_step_to_the_limit(scene):
    """Regression ("a linear run sat at dt = 0.001 for an hour": py-pde's default
    trackers fire every second of wall time, at least 0.001 apart in t, and each of their
    times shortened a step while a step took more than a second). A state of amplitude
    1e-6 evolves linearly: the error estimate vanishes, the step grows fourfold per step
    (factor_max 5, on the grid 2**(j/3)) up to the scheme's limit (406 here, half the
    positive-definiteness bound 1 / (gamma sigma_max)); with the default trackers 11 steps and 8
    factorisations to t = 2000 (measured), as without them."""
    eq, u0 = scene
    x, y, _ = u0.grid.cartesian_coordinates()
    small = pde.ScalarField(u0.grid, 1e-6 * np.cos(x / 3) * np.sin(y / 2.5))
    counts = []
    for tracker in (None, "auto"):
        out, info = eq.solve(
            small, t_range=2000.0, solver="spectral_etd", tracker=tracker, ret_info=True
        )
        s = info["solver"]
        limit = 0.5 / ((1 - 0.5**0.5) * s["max_growth_rate"])  # imex.DT_LIMIT_FRACTION
        assert limit / 2 ** (1 / 3) < s["dt"] <= limit  # the largest size of the grid
        counts.append((s["steps"], s["factorizations"]))
    assert counts[0] == counts[1] and counts[0][0] <= 12 and counts[0][1] <= 9, counts


def test_run_trackers_on_a_mesh_take_the_steps_of_a_run_without_them():
    """A run with trackers of its caller (movie frames, live views) takes the steps of
    the run without them on a mesh, where landing on every frame time would cut and
    refactorise steps. Before, run_scene asked for exact times whenever such trackers
    were given (29 frames here: more steps and factorisations than without)."""
    from gsh_pypde.workflows import RunConfig, run_scene

    config = RunConfig(scene=COEF, geometry="ellipsoid", axes=(9.0, 9.0, 9.0), t_end=40.0)
    times = 40.0 * (np.arange(1, 30) / 30.0) ** 1.5
    seen = []
    frames = pde.trackers.CallbackTracker(lambda s, t: seen.append(t), interrupts=times)
    ref = run_scene(config)
    res = run_scene(config, trackers=[frames])
    assert res.summary["steps"] == ref.summary["steps"]
    assert res.summary["status"] == "finished" and len(seen) > 0


def test_factorisations_run_on_the_solvers_blas_threads(scene, monkeypatch):
    """CHOLMOD's BLAS follows the solver's ``threads`` (default one, like the
    transforms): threadpoolctl reports that many threads for every BLAS library while
    the mesh scheme factorises and solves, whatever the library's own default."""
    pytest.importorskip("sksparse.cholmod")
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from gsh_pypde.solvers import imex

    seen = []
    factorize = imex.factorize

    def spy(*args, **kwargs):
        seen.append(
            {i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"}
        )
        return factorize(*args, **kwargs)

    monkeypatch.setattr(imex, "factorize", spy)
    eq, u0 = scene
    for threads in (1, 2):
        solver = SpectralETDSolver(eq, threads=threads)
        s = solver._setup(u0, True)
        solver.info["rhs_evaluations"] = 0  # what a run starts with
        with imex.blas_threads(3):  # a caller's (or the library's default) setting
            s.scheme.step(u0.data.copy(), 0.5)
        assert seen[-1] == {threads}, seen


def test_the_reference_blas_is_named_once_for_large_matrices(monkeypatch, caplog):
    """A large matrix on Debian's reference BLAS gets one warning naming the library and
    the package to install (its factorisations are 2-7x slower); a small one, or one on
    another BLAS, gets none."""
    from gsh_pypde.solvers import imex

    netlib = "/usr/lib/x86_64-linux-gnu/blas/libblas.so.3"
    monkeypatch.setattr(imex, "_blas", {})
    monkeypatch.setattr(imex, "_reference_blas", lambda: netlib)
    with caplog.at_level("WARNING", logger=imex.__name__):
        imex.blas_check(imex.BLAS_CHECK_SIZE - 1)
        assert not caplog.records  # small: not worth a word (and not checked)
        imex.blas_check(300_000)
        imex.blas_check(300_000)
    (record,) = caplog.records
    assert netlib in record.getMessage() and "libopenblas0-pthread" in record.getMessage()
    monkeypatch.setattr(imex, "_blas", {})
    monkeypatch.setattr(imex, "_reference_blas", lambda: None)
    caplog.clear()
    with caplog.at_level("WARNING", logger=imex.__name__):
        imex.blas_check(300_000)
    assert not caplog.records


def test_reference_blas_is_found_by_its_debian_path(monkeypatch, tmp_path):
    """:func:`_reference_blas` reads the process' mapped libraries: a ``libblas.so.3``
    resolving into a directory ``blas`` (Debian's netlib alternative) is the reference
    BLAS; OpenBLAS' ``openblas-pthread/libblas.so.3`` is not."""
    import builtins

    from gsh_pypde.solvers import imex

    maps = {}
    real_open = builtins.open

    def fake_open(path, *args, **kwargs):
        if path == "/proc/self/maps":
            return real_open(maps["file"], *args, **kwargs)
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", fake_open)
    for folder, expected in (("blas", True), ("openblas-pthread", False)):
        lib = tmp_path / folder / "libblas.so.3"
        lib.parent.mkdir()
        lib.write_text("")
        maps["file"] = tmp_path / f"maps-{folder}"
        maps["file"].write_text(f"7f00-7f01 r-xp 00000000 08:01 42   {lib}\n")
        assert (imex._reference_blas() == str(lib)) is expected


def test_large_meshes_rent_iterative_solves_before_buying_a_factorisation(scene, monkeypatch):
    """From :data:`imex.ITERATIVE_FROM` vertices a step size starts with conjugate-
    gradient solves and is factorised once they have cost the expected factorisation
    time (rent or buy). Here the threshold is lowered to the 642-vertex test sphere.
    The run gives the factorised run's state (CG to a relative residual of 1e-11: the
    states agree to 1e-8 after 40 time units of steps at tolerance 1e-4; the steps are
    the same); with no budget every size is factorised at its first solve; with an
    endless one never; a CG that does not converge falls back to the factorisation."""
    from gsh_pypde.solvers import imex

    eq, u0 = scene
    ref, ref_info = _solve(eq, u0, None)
    monkeypatch.setattr(imex, "ITERATIVE_FROM", 0)
    monkeypatch.setattr(imex, "FACTOR_TIME_PRIOR", 1.0)  # 1.6e4 s: rent forever
    rent, info = _solve(eq, u0, None)
    assert info["factorizations"] == 0 and info["iterative_solves"] > 2 * info["steps"]
    assert info["steps"] == ref_info["steps"]
    np.testing.assert_allclose(rent, ref, atol=1e-8 * np.abs(ref).max())

    monkeypatch.setattr(imex._SizeSolver, "_budget", lambda self: 0.0)  # buy at once
    buy, info = _solve(eq, u0, None)
    assert info["factorizations"] == ref_info["factorizations"]
    assert info["iterative_solves"] == 0
    np.testing.assert_allclose(buy, ref, rtol=0, atol=1e-12)

    monkeypatch.setattr(imex._SizeSolver, "_budget", lambda self: 1e4)
    monkeypatch.setattr(imex, "CG_MAXITER", 1)  # never converges: always falls back
    fallback, info = _solve(eq, u0, None)
    assert info["factorizations"] == ref_info["factorizations"]
    np.testing.assert_allclose(fallback, ref, rtol=0, atol=1e-12)


def test_the_budget_follows_the_last_measured_factorisation(scene, monkeypatch):
    """Once a factorisation has been timed, a size's iterative solves may cost that
    much before it is factorised: one iterative solve at a budget far below a solve's
    cost, then the factorisation."""
    from gsh_pypde.solvers import imex

    monkeypatch.setattr(imex, "ITERATIVE_FROM", 0)
    eq, u0 = scene
    solver = SpectralETDSolver(eq)
    s = solver._setup(u0, True)
    scheme = s.scheme
    scheme.factor_time = 1e-12  # as if the last factorisation took a picosecond
    solve = scheme.coefficients(0.5)
    rhs = u0.data.copy()
    x1 = solve(rhs)
    assert (scheme.iterative_solves, scheme.factorizations) == (1, 0)
    x2 = solve(rhs)
    assert (scheme.iterative_solves, scheme.factorizations) == (1, 1)
    np.testing.assert_allclose(x1, x2, rtol=0, atol=1e-9 * np.abs(x2).max())
    assert scheme.factor_time is not None and scheme.factor_time > 1e-12  # measured


LATE_CHOLMOD = """
import importlib.abc, json, sys

class Late(importlib.abc.MetaPathFinder):  # scikit-sparse cannot be imported until told
    blocked = True

    def find_spec(self, name, path, target=None):
        if name.startswith("sksparse") and Late.blocked:
            raise ImportError("not yet")
        return None

sys.meta_path.insert(0, Late())
from threadpoolctl import threadpool_info
from gsh_pypde.solvers import imex

assert "sksparse.cholmod" not in sys.modules
Late.blocked = False

def system(info):
    return {i["filepath"]: i["num_threads"] for i in info
            if i["user_api"] == "blas" and "-packages" not in i["filepath"]}

with imex.blas_threads(1):  # the first call: a step, before any factorisation
    import sksparse.cholmod  # what analyze() does next
    with imex.blas_threads(1):  # the factorisation's own limit
        inside = system(threadpool_info())
print(json.dumps({"inside": inside, "after": system(threadpool_info())}))
"""


def test_the_blas_limit_reaches_cholmods_blas_loaded_after_the_first_call():
    """In a process where scikit-sparse is first imported by the mesh stepper (after
    the first :func:`blas_threads` call), the limit still holds the system BLAS that
    CHOLMOD loads (the controller was built without it, which left it at its own two
    threads); ``OPENBLAS_NUM_THREADS=2`` is the library's setting outside."""
    import json
    import os
    import subprocess
    import sys

    pytest.importorskip("sksparse.cholmod")
    pytest.importorskip("threadpoolctl")
    env = dict(os.environ, OPENBLAS_NUM_THREADS="2")
    out = subprocess.run(
        [sys.executable, "-c", LATE_CHOLMOD], env=env, capture_output=True, text=True, check=True
    )
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    if not seen["after"]:
        pytest.skip("CHOLMOD's BLAS is not one threadpoolctl knows (e.g. the reference BLAS)")
    assert set(seen["after"].values()) == {2}, seen  # the library's own setting
    assert set(seen["inside"].values()) == {1}, seen


def test_a_matrix_that_is_not_positive_definite_is_named_so():
    """CHOLMOD's refusal of an indefinite matrix reaches the caller as a ValueError that
    names it (the continuation's shift bug surfaced as CHOLMOD's own traceback)."""
    pytest.importorskip("sksparse.cholmod")
    import scipy.sparse as sp

    from gsh_pypde.solvers import imex

    bad = sp.diags([1.0, -1.0, 2.0]).tocsc()
    with pytest.raises(ValueError, match="3 rows to factorise is not positive definite"):
        imex.factorize(bad)
    with pytest.raises(ValueError, match="not positive definite"):
        imex.factorize(bad, analysis=imex.analyze(sp.identity(3, format="csc")))


def test_an_unconverged_iterative_solve_falls_back_and_nan_costs_nothing(scene, monkeypatch):
    """A conjugate-gradient solve that stops unconverged (here: one iteration allowed)
    falls back to the factorisation, whose solution it returns; a right-hand side with
    NaN (a step about to be rejected) costs neither a solve nor a factorisation."""
    from gsh_pypde.solvers import imex

    monkeypatch.setattr(imex, "ITERATIVE_FROM", 0)
    monkeypatch.setattr(imex, "CG_MAXITER", 1)
    eq, u0 = scene
    solver = SpectralETDSolver(eq)
    scheme = solver._setup(u0, True).scheme
    calls = []
    cg = imex.spla.cg

    def spy(*args, **kwargs):
        x, info = cg(*args, **kwargs)
        calls.append(info)
        return x, info

    monkeypatch.setattr(imex.spla, "cg", spy)
    rhs = u0.data.copy()
    x = scheme.coefficients(0.5)(rhs)
    assert calls == [1] and scheme.factorizations == 1 and scheme.iterative_solves == 0
    mat = sp_identity_minus(scheme, 0.5)
    np.testing.assert_allclose(mat @ x, rhs, atol=1e-10 * np.abs(rhs).max())
    nan = rhs.copy()
    nan[3] = np.nan
    before = (scheme.factorizations, len(calls))
    assert np.all(np.isnan(scheme.coefficients(0.125)(nan)))
    assert (scheme.factorizations, len(calls)) == before


def sp_identity_minus(scheme, h):
    """The matrix I - gamma h A of the scheme's solves."""
    import scipy.sparse as sp

    return sp.identity(scheme.lin.shape[0]) - (scheme.GAMMA * h) * scheme.lin
