r"""Implicit-explicit (IMEX) schemes for bases with a sparse linear part (meshes).

On a triangulated surface the GSH's linear part :math:`A = \gamma_0 L - \gamma_2 L^2 - a`
is a sparse matrix, not a diagonal one, so exponential schemes do not apply; the stiff
:math:`\gamma_2 L^2` (eigenvalues up to :math:`\gamma_2 (\pi/h_{edge})^4`) is treated
implicitly and the nonlinear part explicitly.

``"imex-ars222"`` (Ascher, Ruuth & Spiteri 1997, the (2,2,2) L-stable scheme), with
:math:`\gamma = 1 - 1/\sqrt2`, :math:`\delta = 1 - 1/(2\gamma)`:

.. math::
    (I - \gamma h A) Y = u_n + \gamma h N(u_n), \qquad
    (I - \gamma h A) u_{n+1} = u_n + h[(1-\gamma) A Y + \delta N(u_n) + (1-\delta) N(Y)],

second order, one matrix :math:`I - \gamma h A` for both solves, and L-stable (the
stiffest modes are damped, not reflected, which keeps the energy test meaningful).

Error estimate (order 2, like ETDRK4's): the explicit quadrature
:math:`h[\delta N(u_n) + (1-\delta) N(Y)]` against the trapezoidal
:math:`\tfrac h2 [N(u_n) + N(u_{n+1})]`, both second order; their difference, passed
through the same solve, is :math:`e = (I - \gamma h A)^{-1} h[\delta N(u_n) + (1-\delta)
N(Y) - \tfrac12 N(u_n) - \tfrac12 N(u_{n+1})]`. For a smooth :math:`N(t)` it is
:math:`(\gamma - 1) h^3 \ddot N / 4 = -0.18\, h^3 \ddot N`, 1.9 times the scheme's own
quadrature error :math:`(\gamma/4 - 1/6) h^3 \ddot N`. :math:`N(u_{n+1})` is the first
stage of the next step (first same as last), so an accepted step still costs two
evaluations of N; the estimate costs one more solve. (A first-order embedded value,
:math:`N(u_n)` in place of the combination, gave an error estimate of order 1 and
steps 5-6 times shorter than ETDRK4's on the same scene at the same tolerance,
measured on a sphere R = 20: 2057 against 462 steps to t = 2000.) Fixed steps skip the
estimate (:attr:`IMEXARS222.error_estimate`).

The matrix :math:`M(I - \gamma h A)` (M the lumped mass, in which the Laplacian is
symmetric) is symmetric, and positive definite while :math:`\gamma h \sigma_{max} < 1`
(:math:`\sigma_{max}` the largest linear growth rate): steps are limited to half of that
bound (:attr:`IMEXARS222.dt_limit`), far above what the explicit nonlinear part allows.
Factorisations (SuperLU with a symmetric ordering, or CHOLMOD when scikit-sparse is
installed, its ordering computed once for all step sizes) are cached per step size
(the last :attr:`IMEXARS222.cache_size`); the step controller's grid of 3 sizes per
octave keeps their number small.

On large meshes (from :data:`ITERATIVE_FROM` vertices) a step size is not factorised
at once: its solves start as conjugate gradients with the diagonal as preconditioner
(the matrix is symmetric positive definite and, at the small steps of a run's start,
well conditioned: 13 iterations at dt 0.1 on 100,002 vertices, 378 at dt 128), and the
size is factorised once its iterative solves have cost what a factorisation is
expected to (the last one measured, or :data:`FACTOR_TIME_PRIOR` n^1.5 s before any;
a rent-or-buy rule: a size's iterative solves cost at most that budget plus one solve,
and one solve at the largest steps can cost more than a factorisation, 1.9 s against
0.7-1.7 s on 100,002 vertices; capping each solve by what is left of the budget was
measured and not taken: a 296k-vertex run took 249 s with the cap, 215 s without).
Sizes used for a step or two while the step grows from noise, each a factorisation
before, then cost a few cheap solves. Fixed steps (one size for the whole run) and
small meshes factorise at once.

CHOLMOD's supernodal factorisation spends its time in the BLAS it was linked to (the
system's ``libblas.so.3``). With Debian's reference BLAS it is 2-7 times slower than
with OpenBLAS (``apt install libopenblas0-pthread``); measured on icospheres, one
thread, three runs each on an idle machine (``benchmarks/mesh_speed.py``): the first
factorisation on 299,292 vertices 43-60 s against 21.5-24.2 s (15.2 s wall on two
threads), on 100,002 vertices 5.6-12.4 s against 1.6-2.0 s.
:func:`blas_check` logs a warning naming the library when a large matrix meets the
reference BLAS. The BLAS threads follow the solver's ``threads`` (default one, like
the transforms) through threadpoolctl (:func:`blas_threads`).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..tools.validation import check_int
from .etd import ETDScheme, register_scheme

__all__ = ["IMEXARS222", "analyze", "blas_check", "blas_threads", "factorize"]

_logger = logging.getLogger(__name__)

#: fraction of the positive-definiteness bound gamma h sigma_max < 1 that steps may use
DT_LIMIT_FRACTION = 0.5

#: matrices from this size on are worth a warning about the reference BLAS (idle
#: machine, one thread: the first factorisation on 40,962 vertices takes 1.1 s with it
#: against 0.6 s, on 100,002 5.6-12.4 s against 1.6-2.0 s)
BLAS_CHECK_SIZE = 50_000

_blas: dict[str, Any] = {}  # the threadpoolctl controller, and whether the check ran

#: vertices from which a step size starts with iterative solves (module docstring);
#: below it a factorisation takes under a second (0.6 s at 40,962 vertices)
ITERATIVE_FROM = 50_000
#: expected seconds of the first numeric factorisation, times n^1.5 (measured on
#: icospheres, one thread, OpenBLAS: 21.5 s at 299,292 vertices = 1.3e-7, 1.6 s at
#: 100,002 = 5e-8); later ones use the last measured time
FACTOR_TIME_PRIOR = 1e-7
#: relative residual of the iterative solves: the error of a solution stays near
#: round-off next to the step's error estimate (tolerances 1e-6 and above)
CG_RTOL = 1e-11
#: iterations after which an iterative solve gives up for the factorisation
CG_MAXITER = 1000


def blas_threads(threads: int = 1) -> contextlib.AbstractContextManager:
    """A context in which the BLAS libraries (CHOLMOD's among them) use ``threads``
    threads; does nothing without threadpoolctl (part of the ``mesh-fast`` extra).

    The libraries are looked up once, at the first call, after importing scikit-sparse
    (so that the system BLAS CHOLMOD loads is among them). Use it in a ``with``
    statement: the limits apply when it is called and end with the block."""
    if "controller" not in _blas:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:
            _logger.debug("threadpoolctl is not installed: the BLAS threads are its own")
            _blas["controller"] = None
        else:
            with contextlib.suppress(ImportError):
                import sksparse.cholmod  # noqa: F401  (loads the system BLAS)
            _blas["controller"] = ThreadpoolController()
    controller = _blas["controller"]
    if controller is None:
        return contextlib.nullcontext()
    return controller.limit(limits=int(threads), user_api="blas")


def _reference_blas() -> str | None:
    """Path of the reference (netlib) BLAS if this process has it mapped (Linux: the
    Debian and Ubuntu layout ``.../blas/libblas.so.3``), else None."""
    try:
        with open("/proc/self/maps") as maps:
            fields = (line.split(maxsplit=5) for line in maps if "libblas.so" in line)
            paths = {f[5].strip().removesuffix(" (deleted)") for f in fields if len(f) == 6}
    except OSError:
        return None
    for path in sorted(paths):
        real = os.path.realpath(path)
        if os.path.basename(os.path.dirname(real)) == "blas":
            return real
    return None


def blas_check(size: int) -> None:
    """Warn (once, through logging) when a matrix of ``size`` rows is factorised by
    CHOLMOD on the reference BLAS (module docstring: 2-7 times slower)."""
    if size < BLAS_CHECK_SIZE or _blas.get("checked"):
        return
    _blas["checked"] = True
    path = _reference_blas()
    if path is not None:
        _logger.warning(
            "CHOLMOD uses the reference BLAS (%s): the factorisations of this %d-vertex "
            "mesh take 2-7 times longer than with OpenBLAS (Debian/Ubuntu: apt install "
            "libopenblas0-pthread)",
            path,
            size,
        )


def analyze(matrix: sp.spmatrix, *, many_solves: bool = False) -> Any:
    """The symbolic analysis (fill-reducing ordering) of a sparse symmetric positive
    definite matrix, for :func:`factorize` of any matrix with its pattern; None without
    scikit-sparse (SuperLU orders each factorisation itself).

    CHOLMOD's own choice of ordering (AMD, or nested dissection with METIS where that
    fills less), done once for all step sizes, whose matrices share one pattern.
    Measured on a sphere of 100,002 vertices (CPU time, supernodal, a loaded machine):
    the analysis 0.9-1.3 s (it chose METIS: 16.8 million entries in L, against 20.5
    million with AMD), each numeric factorisation 7-12 s (AMD: 18 s).
    """
    try:
        from sksparse.cholmod import analyze as cholmod_analyze
    except ImportError:
        return None
    return cholmod_analyze(
        sp.csc_matrix(matrix), mode="simplicial" if many_solves else "supernodal"
    )


def factorize(
    matrix: sp.spmatrix, *, many_solves: bool = False, analysis: Any = None, threads: int = 1
) -> Callable[[np.ndarray], np.ndarray]:
    """A solver ``solve(rhs)`` for a sparse symmetric positive definite matrix.

    CHOLMOD (scikit-sparse, the ``mesh-fast`` extra) when installed, else SuperLU with
    the symmetric minimum-degree ordering and no pivoting (measured on a 50,000-vertex
    sphere: factor 2.7-3.8 s, solve 37-50 ms; COLAMD with pivoting 6-9 s and 72-78 ms).
    CHOLMOD's supernodal factor is quicker to build, its simplicial one quicker to
    solve with (same sphere, CPU time: 2.0 s and 25 ms against 3.2 s and 17 ms): with
    ``many_solves`` (one factor for a whole run of fixed steps) the simplicial one.
    ``analysis``: an :func:`analyze` of a matrix with this one's pattern (CHOLMOD then
    only factorises numerically, with that analysis' ordering and mode). ``threads``:
    the BLAS threads of the factorisation (:func:`blas_threads`; the solves run with
    those of their caller).
    """
    csc = sp.csc_matrix(matrix)
    if analysis is not None:
        if not many_solves:  # the simplicial factor hardly uses the BLAS
            blas_check(csc.shape[0])
        with blas_threads(threads), _definite(csc):
            return analysis.cholesky(csc)
    try:
        from sksparse.cholmod import cholesky
    except ImportError:
        lu = spla.splu(
            csc,
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        return lu.solve
    if not many_solves:
        blas_check(csc.shape[0])
    with blas_threads(threads), _definite(csc):
        return cholesky(csc, mode="simplicial" if many_solves else "supernodal")


@contextlib.contextmanager
def _definite(matrix: sp.spmatrix):
    """CHOLMOD's refusal of a matrix that is not positive definite as a ValueError that
    says so (every caller builds one that should be: a bound was wrong). The supernodal
    factorisation (LL') refuses them; the simplicial one of fixed steps (LDL') does not
    check, and there the step limit :attr:`IMEXARS222.dt_limit` is the guard."""
    from sksparse.cholmod import CholmodNotPositiveDefiniteError

    try:
        yield
    except CholmodNotPositiveDefiniteError as err:
        raise ValueError(
            f"the sparse matrix of {matrix.shape[0]} rows to factorise is not positive "
            f"definite ({err}): a bound on the linear part's rates was too low; "
            "please report it with the command"
        ) from err


@register_scheme
class IMEXARS222(ETDScheme):
    """IMEX ARS(2,2,2) for a sparse linear part A (module docstring).

    Args:
        lin: the sparse matrix A (``A @ u`` is the linear rate of vertex values u).
        nonlinear: ``N(u) -> u``.
        mass: the lumped mass m (A is symmetric in the m-weighted product).
        sigma_max: the largest linear growth rate (bounds the step, module docstring).
        threads: BLAS threads of the factorisations and solves (:func:`blas_threads`).
    """

    name = "imex-ars222"
    order = 2
    error_order = 2
    stages = 2
    #: factorisations kept (one per step size; they are large)
    cache_size = 4
    linear_part = "sparse"

    GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
    DELTA = 1.0 - 1.0 / (2.0 * GAMMA)

    def __init__(
        self,
        lin: Any,
        nonlinear: Callable[[np.ndarray], np.ndarray],
        *,
        mass: np.ndarray | None = None,
        sigma_max: float = 0.0,
        threads: int = 1,
    ):
        if not sp.issparse(lin):
            raise ValueError("imex-ars222 needs a sparse linear part (a mesh basis)")
        if mass is None:
            raise ValueError("imex-ars222 needs the basis' mass")
        self.lin = sp.csr_matrix(lin)
        self.nonlinear = nonlinear
        self.mass = np.asarray(mass, dtype=float)
        self.sigma_max = max(float(sigma_max), 0.0)
        self.threads = check_int("threads", threads, minimum=1)
        self._cache: OrderedDict[float, Callable] = OrderedDict()
        #: compute the error estimate (False for fixed steps: it is not used)
        self.error_estimate = True
        #: number of factorisations done (at most one per step size)
        self.factorizations = 0
        #: number of iterative solves (large meshes, module docstring)
        self.iterative_solves = 0
        #: seconds of the last factorisation (None before the first)
        self.factor_time: float | None = None
        #: conjugate-gradient iterations of the iterative solves
        self.cg_iterations = 0
        self._analyses: dict[bool, Any] = {}  # symbolic analyses by many_solves
        self._fsal: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def dt_limit(self) -> float:
        """Largest step: half of the bound gamma h sigma_max < 1 (inf without growth)."""
        if self.sigma_max <= 0:
            return math.inf
        return DT_LIMIT_FRACTION / (self.GAMMA * self.sigma_max)

    def _make_coefficients(self, h: float) -> Callable[[np.ndarray], np.ndarray]:
        if h > self.dt_limit:
            raise ValueError(
                f"dt = {h:g} is out of range for imex-ars222 (allowed: dt <= {self.dt_limit:.4g}, "
                "half of the bound where the implicit matrix stops being positive definite)"
            )
        n = self.lin.shape[0]
        m = sp.diags(self.mass)
        mat = m @ (sp.identity(n, format="csr") - (self.GAMMA * h) * self.lin)
        mat = sp.csr_matrix(0.5 * (mat + mat.T))  # symmetric up to round-off: exactly so
        solver = _SizeSolver(self, h, mat)
        if n < ITERATIVE_FROM or not self.error_estimate:
            solver.factorize()
        return solver

    def _factorize(self, mat: sp.csr_matrix) -> Callable[[np.ndarray], np.ndarray]:
        """A factorisation of ``mat`` (counted and timed)."""
        many = not self.error_estimate
        if many not in self._analyses:  # one ordering for every step size
            self._analyses[many] = analyze(mat, many_solves=many)
        start = time.perf_counter()
        solve = factorize(
            mat, many_solves=many, analysis=self._analyses[many], threads=self.threads
        )
        self.factor_time = time.perf_counter() - start
        self.factorizations += 1
        return solve

    def coefficients(self, h: float) -> Callable[[np.ndarray], np.ndarray]:
        """The solver of ``(I - gamma h A) x = rhs`` for step h (the last few kept)."""
        solve = self._cache.get(h)
        if solve is None:
            solve = self._make_coefficients(h)
            self._cache[h] = solve
            if len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(h)
        return solve

    def _first_stage(self, c: np.ndarray) -> np.ndarray:
        """N(c), reused when c is the last step's result (the arrays are not modified)."""
        if self._fsal is not None and self._fsal[0] is c:
            return self._fsal[1]
        return self.nonlinear(c)

    def step(self, c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray | None]:
        with blas_threads(self.threads):
            return self._step(c, h)

    def _step(self, c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray | None]:
        solve = self.coefficients(h)
        g, d = self.GAMMA, self.DELTA
        f1 = self._first_stage(c)
        y = solve(c + (g * h) * f1)
        f2 = self.nonlinear(y)
        quad = d * f1 + (1.0 - d) * f2
        new = solve(c + ((1.0 - g) * h) * (self.lin @ y) + h * quad)
        if not self.error_estimate:
            return new, None
        f3 = self.nonlinear(new)
        self._fsal = (new, f3)
        return new, solve(h * (quad - 0.5 * (f1 + f3)))


class _SizeSolver:
    """``solve(rhs)`` of ``(I - gamma h A) x = rhs`` for one step size: iterative
    solves (conjugate gradients, diagonal preconditioner) until they have cost what a
    factorisation is expected to, then the factorisation (module docstring)."""

    def __init__(self, scheme: IMEXARS222, h: float, mat: sp.csr_matrix):
        self.scheme, self.h, self.n = scheme, h, mat.shape[0]
        self.mat: sp.csr_matrix | None = mat  # dropped once factorised
        self.factor: Callable[[np.ndarray], np.ndarray] | None = None
        self.spent = 0.0  # seconds of iterative solves so far
        self._diag = mat.diagonal()

    def factorize(self) -> None:
        self.factor = self.scheme._factorize(self.mat)
        self.mat = self._diag = None

    def _budget(self) -> float:
        """Seconds of iterative solves a factorisation is expected to cost."""
        if self.scheme.factor_time is not None:
            return self.scheme.factor_time
        return FACTOR_TIME_PRIOR * self.n**1.5

    def _iterative(self, rhs: np.ndarray) -> np.ndarray | None:
        """The conjugate-gradient solution, None if it did not converge."""
        start = time.perf_counter()
        n = self.n
        pre = spla.LinearOperator((n, n), matvec=lambda v: v / self._diag, dtype=float)
        count = [0]

        def counted(_: np.ndarray) -> None:
            count[0] += 1

        x, info = spla.cg(
            self.mat, rhs, rtol=CG_RTOL, atol=0.0, maxiter=CG_MAXITER, M=pre,
            callback=counted,
        )  # fmt: skip
        self.spent += time.perf_counter() - start
        self.scheme.cg_iterations += count[0]
        if info != 0:
            _logger.debug("dt = %g: conjugate gradients stopped unconverged (%d)", self.h, info)
            return None
        self.scheme.iterative_solves += 1
        return x

    def __call__(self, rhs: np.ndarray) -> np.ndarray:
        mass = self.scheme.mass
        scaled = rhs * (mass[:, None] if rhs.ndim == 2 else mass)
        if self.factor is None and not np.all(np.isfinite(scaled)):
            return np.full_like(scaled, np.nan)  # a step about to be rejected: no work
        if self.factor is None and rhs.ndim == 1 and self.spent < self._budget():
            x = self._iterative(scaled)
            if x is not None:
                return x
        if self.factor is None:
            _logger.debug(
                "dt = %g: factorised after %.3g s of iterative solves", self.h, self.spent
            )
            self.factorize()
        return np.asarray(self.factor(scaled))
