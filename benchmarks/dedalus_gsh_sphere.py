"""The GSH equation on a sphere written in Dedalus v3, for ``benchmarks/sphere.py``.

Dedalus is *not* a dependency of gsh-pypde: this module is imported only when
``import dedalus`` works (install it in a separate venv, see ``benchmarks/sphere.py``).

The problem is the one the package solves,

    du/dt = g0 Lap u - g2 Lap^2 u - a u - b u^2 - c u^3
            + G1 [ |grad u|^2 + 2 u Lap u ] + G2 [ u |grad u|^2 + u^2 Lap u ],

with the linear part implicit (LHS ``dt(u) - g0*lap(u) + g2*lap(lap(u)) + a*u``) and
the nonlinear terms explicit (RHS). Two RHS forms are offered:

* ``form="grad"`` (default): ``-b u u - c u u u + G1 |grad u|^2 + 2 G1 u lap(u)
  + G2 u |grad u|^2 + G2 u u lap(u)`` with ``|grad u|^2 = dot(grad(u), grad(u))``;
  every term is a product of band-limited fields, so with ``dealias=2`` the RHS is the
  exact Galerkin projection, the same discrete N(u) as the package (measured: 5e-13
  relative difference from random noise at lmax 127); with the default dealias 3/2 only
  the cubic terms are aliased (0.9% of N(u) for white noise to lmax 127, less for
  smooth fields);
* ``form="laplacian"``: the Laplacian-only form via the identities
  ``|grad u|^2 = 1/2 Lap(u^2) - u Lap u`` and ``u |grad u|^2 + u^2 Lap u = 1/2 u Lap(u^2)``;
  Dedalus truncates ``u^2`` to Lmax before ``lap``, which changes the G2 term.

Each subexpression object (``lap(u)``, ``grad(u)``) is built once: Dedalus evaluates a
repeated object once per RHS evaluation. Do not factor the RHS (``u*(... - c*u*u)``):
Dedalus projects a sum onto the basis before a product uses it, which truncated ``u^2``
and changed N(u) by 3.6% (measured).

Grid: ``d3.SphereBasis`` with ``Nphi = 2 (Lmax + 1)`` and ``Ntheta = Lmax + 2``: for real
fields Dedalus 3.0.5 keeps degrees ``<= Ntheta - 2`` (``Ntheta = Lmax + 1`` would drop
degree Lmax, measured: Y_127,m did not survive a grid round trip with Ntheta = 128).
Dealias 3/2 (products on the 3/2 grid, then truncated to Lmax).

Run on its own (``python benchmarks/dedalus_gsh_sphere.py``) it times a few steps from
small random noise.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable

for _var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402  (after the thread settings above)

__all__ = ["dedalus_grid", "dedalus_version", "run_dedalus_gsh"]


def _quiet_dedalus() -> None:
    """Keep Dedalus' INFO logging (one line per step group) out of the tables."""
    for name in ("", "dedalus", "solvers", "subsystems", "problems", "pencil", "evaluator"):
        logger = logging.getLogger(name)
        logger.setLevel(logging.WARNING)
        for handler in logger.handlers:
            handler.setLevel(logging.WARNING)


def dedalus_version() -> str:
    """Version string of the importable Dedalus."""
    import dedalus

    return str(getattr(dedalus, "__version__", "unknown"))


def _build_basis(lmax: int, radius: float, dealias: float = 1.5):
    import dedalus.public as d3

    coords = d3.S2Coordinates("phi", "theta")
    dist = d3.Distributor(coords, dtype=np.float64)
    # real dtype: Dedalus 3.0.5 keeps degrees <= Ntheta - 2 (Lmax = shape[1] - 2)
    basis = d3.SphereBasis(
        coords, (2 * (lmax + 1), lmax + 2), radius=radius, dealias=dealias, dtype=np.float64
    )
    if basis.Lmax != lmax:
        raise RuntimeError(f"Dedalus SphereBasis has Lmax {basis.Lmax}, expected {lmax}")
    return coords, dist, basis


def dedalus_grid(lmax: int, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Colatitudes (as ordered by Dedalus) and longitudes of the Dedalus grid."""
    _quiet_dedalus()
    _, dist, basis = _build_basis(lmax, radius)
    phi, theta = dist.local_grids(basis)
    return np.asarray(theta).ravel(), np.asarray(phi).ravel()


def run_dedalus_gsh(
    coefficients: dict[str, float],
    radius: float,
    lmax: int,
    initial: Callable[[np.ndarray, np.ndarray], np.ndarray],
    t_end: float,
    dt: float,
    *,
    timestepper: str = "RK222",
    form: str = "grad",
    dealias: float = 1.5,
    warmup_steps: int = 3,
) -> dict:
    """Integrate GSH with Dedalus from ``initial`` to ``t_end`` with a fixed step ``dt``.

    Args:
        coefficients: gamma0, gamma2, a, b, c, Gamma1, Gamma2 (``GSHPDE.coefficients``).
        radius: sphere radius R.
        lmax: largest degree (Ntheta = lmax + 2, Nphi = 2 (lmax + 1), checked).
        initial: ``initial(theta, phi) -> u0`` with 1D colatitudes/longitudes of the
            Dedalus grid, returning an array of shape ``(theta.size, phi.size)``
            (band-limited to lmax, so that both codes start from the same field).
        t_end: final time; ``round(t_end / dt)`` steps are taken.
        dt: fixed time step.
        timestepper: name of a Dedalus IMEX scheme (``"RK222"``, ``"SBDF2"``, ...).
        form: ``"grad"`` or ``"laplacian"`` (see the module docstring).
        dealias: Dedalus dealias scale (1.5: quadratic products exact; 2: cubic ones).
        warmup_steps: steps excluded from the steady per-step timing (the first step
            builds and factorises the implicit matrices).

    Returns:
        dict with ``u`` (final field, shape ``(ntheta, nphi)``, rows in the order of
        ``theta``), ``theta``, ``phi``, ``t``, ``steps``, ``setup_s`` (problem and solver
        construction), ``first_step_s``, ``steps_wall_s`` and ``steps_cpu_s`` (all
        steps), ``ms_per_step`` (median of the steps after the warm-up) and
        ``ms_per_step_mean`` (same steps).
    """
    import dedalus.public as d3

    _quiet_dedalus()
    t_setup = time.perf_counter()
    coords, dist, basis = _build_basis(lmax, radius, dealias)
    phi, theta = dist.local_grids(basis)
    theta = np.asarray(theta).ravel()
    phi = np.asarray(phi).ravel()

    u = dist.Field(name="u", bases=basis)
    k = coefficients
    g0, g2, a, b, c = k["gamma0"], k["gamma2"], k["a"], k["b"], k["c"]
    G1, G2 = k["Gamma1"], k["Gamma2"]
    lap = d3.lap
    lap_u = lap(u)  # each subexpression is built once: Dedalus evaluates it once
    # Every RHS term is a product of fields (u, lap(u), grad(u)) added at the top level:
    # Dedalus projects a sum onto the basis before a product uses it, so a factored
    # form like u*(G1*lap(u) - c*u*u) truncates u^2 to Lmax before the last product
    # (measured: 3.6% difference in N(u) from random noise, at dealias 2 as well).
    if form == "grad":
        grad_u = d3.grad(u)
        grad2 = d3.dot(grad_u, grad_u)
        rhs = (
            -b * u * u
            - c * u * u * u
            + G1 * grad2
            + 2 * G1 * u * lap_u
            + G2 * u * grad2
            + G2 * u * u * lap_u
        )
    elif form == "laplacian":
        lap_u2 = lap(u * u)  # u^2 is truncated to Lmax before lap: not exact for G2
        rhs = -b * u * u - c * u * u * u + 0.5 * G1 * lap_u2 + G1 * u * lap_u
        rhs = rhs + 0.5 * G2 * u * lap_u2
    else:
        raise ValueError(f"form = {form!r} is not supported (allowed: 'grad', 'laplacian')")
    problem = d3.IVP([u])
    problem.add_equation((d3.dt(u) - g0 * lap(u) + g2 * lap(lap(u)) + a * u, rhs))
    solver = problem.build_solver(getattr(d3, timestepper))
    steps = max(1, round(t_end / dt))
    solver.stop_iteration = steps

    u.change_scales(1)
    u0 = np.asarray(initial(theta, phi), dtype=float)
    if u0.shape != (theta.size, phi.size):
        raise ValueError(f"initial must return shape {(theta.size, phi.size)}, got {u0.shape}")
    u["g"] = u0.T  # Dedalus layout: (phi, theta)
    setup_s = time.perf_counter() - t_setup

    times = np.empty(steps)
    cpu_all = time.process_time()
    t_all = time.perf_counter()
    for i in range(steps):
        t0 = time.perf_counter()
        solver.step(dt)
        times[i] = time.perf_counter() - t0
    steps_wall_s = time.perf_counter() - t_all
    steps_cpu_s = time.process_time() - cpu_all

    u.change_scales(1)
    data = np.array(u["g"]).T.copy()
    steady = times[min(warmup_steps, steps - 1) :]
    return {
        "u": data,
        "theta": theta,
        "phi": phi,
        "t": float(solver.sim_time),
        "steps": steps,
        "setup_s": setup_s,
        "first_step_s": float(times[0]),
        "steps_wall_s": steps_wall_s,
        "steps_cpu_s": steps_cpu_s,
        "ms_per_step": float(np.median(steady) * 1e3),
        "ms_per_step_mean": float(np.mean(steady) * 1e3),
        "timestepper": timestepper,
        "dt": float(dt),
    }


def _demo() -> None:
    coefficients = {
        "gamma0": -0.08,
        "gamma2": 1 / 12,
        "a": 0.0151,
        "b": 8.79e-6,
        "c": 0.0095,
        "Gamma1": 0.009375,
        "Gamma2": 1.17e-4,
    }
    rng = np.random.default_rng(0)

    def initial(theta, phi):
        tt, pp = np.meshgrid(theta, phi, indexing="ij")
        return 0.1 * np.sin(3 * tt) * np.cos(2 * pp) + 0.01 * rng.standard_normal(tt.shape)

    for lmax in (63, 127):
        res = run_dedalus_gsh(coefficients, 80.0, lmax, initial, t_end=20.0, dt=1.0)
        print(
            f"Dedalus {dedalus_version()} lmax {lmax}: {res['ms_per_step']:.2f} ms/step "
            f"(RK222, setup {res['setup_s']:.2f} s, first step {res['first_step_s']:.2f} s)"
        )


if __name__ == "__main__":
    _demo()
