r"""The GSH equation on a triangle mesh as an exact discrete gradient flow (P1 elements).

On a :class:`~.mesh.MeshGrid` with vertex values :math:`u_i`, lumped weights
:math:`m_i`, stiffness K and Laplacian :math:`L = -m^{-1}K`, the discrete energy is

.. math::
    F_h(u) = \tfrac{\gamma_0}{2} u^T K u + \tfrac{\gamma_2}{2} (Lu)^T m (Lu)
        + \sum_i m_i \big[\tfrac a2 u_i^2 + \tfrac{b_i}{3} u_i^3 + \tfrac c4 u_i^4\big]
        + \sum_f A_f \big[-\tfrac h2 \bar u_f B_f(g_f, g_f)
                          + \tfrac h4 \overline{u^2}_f Q_f(g_f, g_f)\big],

where :math:`g_f` is the (constant) gradient of the P1 field on face f and the face
integrals of :math:`u` and :math:`u^2` use the corner quadrature of the vertex weights,
:math:`A_f \bar u_f = \sum_k w_{fk} u_k`, :math:`A_f\overline{u^2}_f = \sum_k w_{fk} u_k^2`
(k over the three corners, :math:`w_{fk}` the corner areas with :math:`\sum_f w_{fk} = m_k`,
:attr:`~.mesh.MeshGrid.corner_areas`). This keeps every term's vertex derivative a
weighted mean over the vertex's own cell, so that dividing by :math:`m` is consistent
(with the exact P1 integrals, :math:`\sum_f A_f/3` would be divided by the Voronoi
weight).
:math:`B_f, Q_f` are the tensors of SI Eq. 33b (:func:`gsh_pypde.density.curvature_tensors`)
from the face curvature tensor :attr:`~.mesh.MeshGrid.face_curvature`, expressed in an
orthonormal frame of the face plane (two components, so nothing leaves the plane). The
:math:`\gamma_0` term equals :math:`\sum_f A_f \tfrac{\gamma_0}{2}|g_f|^2`. The cubic
coefficient b is a constant or SI Eq. 33c at each vertex (``b="local"``).

The rate is the exact gradient flow in the lumped inner product,
:math:`\dot u = -m^{-1}\,\partial F_h/\partial u`, so along the semi-discrete flow
:math:`dF_h/dt = -\sum_i m_i \dot u_i^2 \le 0`. Its linear part is
:math:`\gamma_0 L u - \gamma_2 L L u - a u` (:meth:`MeshGSH.linear_operator`); the rest
(:meth:`MeshGSH.nonlinear_rate`) is local (:math:`-b u^2 - c u^3`) plus the curvature
terms. Implicit Euler for the linear part solves
:math:`S u^{n+1} = m(u^n + \Delta t\, N(u^n))` with the symmetric matrix
:math:`S = m + \Delta t(\gamma_2 K m^{-1} K + \gamma_0 K + a\, m)`
(:meth:`MeshGSH.implicit_matrix`), positive definite while
:math:`\Delta t\,\max_k\sigma(k) < 1` for the linear growth rate
:math:`\sigma = -\gamma_0 k^2 - \gamma_2 k^4 - a`.

On a sphere of radius R (analytic curvature), :math:`B_f = -(1+\nu)/R` and
:math:`Q_f = (1+\nu)/R^2` times the identity, so the curvature terms are
:math:`\Gamma_1 u|\nabla u|^2 + \tfrac{\Gamma_2}{2} u^2 |\nabla u|^2` with the constants of
:mod:`gsh_pypde.parameters`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
import scipy.sparse as sp

from ..density import curvature_tensors, gradient_density, local_b, local_density
from .mesh import MIN_VERTICES_PER_WAVELENGTH, MeshGrid

if TYPE_CHECKING:
    from numpy.typing import NDArray

    Array = NDArray[np.float64]


def face_frames(grid: MeshGrid) -> Array:
    """Orthonormal tangent frames ``(F, 3, 2)``: first edge direction and normal x it."""
    p = grid.vertices[grid.faces]
    t1 = p[:, 1] - p[:, 0]
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    t2 = np.cross(grid.face_normals, t1)
    return np.stack([t1, t2], axis=2)


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise ValueError(f"`{name}` must be a finite real number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"`{name}` must be a finite real number, got {value!r}")
    return float(value)


class MeshGSH:
    r"""Discrete GSH energy and rate on a :class:`~.mesh.MeshGrid` (module docstring).

    Args:
        grid: the mesh
        gamma0: :math:`\gamma_0`
        a: :math:`a`
        c: :math:`c`
        gamma2: :math:`\gamma_2` (> 0; 1/12 in units of h)
        b: a number, or ``"local"`` for SI Eq. 33c at every vertex
        nu: Poisson ratio in (-1, 0.5]
        h: film thickness (1 in the package's units)
        curvature_terms: False drops the B and Q terms (plain SH on the mesh)
        backend: ``"numba"`` (default: one compiled loop over the faces for the
            curvature terms, about 10x faster) or ``"numpy"`` (sparse matrices and
            :func:`gsh_pypde.density.gradient_density`, the reference the compiled loop is
            tested against)
        min_vertices_per_wavelength: the mesh must resolve the planar wavelength
            :math:`2\pi/k_c` with at least this many vertices
            (:meth:`~.mesh.MeshGrid.check_resolution`); 0 skips the check

    All u-independent pieces (frame gradients, face tensors, matrices) are built here.
    """

    def __init__(
        self,
        grid: MeshGrid,
        *,
        gamma0: float,
        a: float,
        c: float,
        gamma2: float = 1.0 / 12.0,
        b: float | str = 0.0,
        nu: float = 0.5,
        h: float = 1.0,
        curvature_terms: bool = True,
        backend: str = "numba",
        min_vertices_per_wavelength: float = MIN_VERTICES_PER_WAVELENGTH,
    ):
        if not isinstance(grid, MeshGrid):
            raise ValueError(f"`grid` must be a MeshGrid, got {type(grid).__name__}")
        self.grid = grid
        self.gamma0, self.a, self.c = _finite("gamma0", gamma0), _finite("a", a), _finite("c", c)
        self.gamma2, self.nu, self.h = _finite("gamma2", gamma2), _finite("nu", nu), _finite("h", h)
        if self.gamma2 <= 0:
            raise ValueError(f"`gamma2` must be > 0, got {gamma2!r}")
        if not -1 < self.nu <= 0.5:
            raise ValueError(f"`nu` must lie in (-1, 0.5], got {nu!r}")
        if b != "local":
            b = _finite("b", b)
        self.b_spec = b
        self.curvature_terms = bool(curvature_terms)
        if backend not in ("numba", "numpy"):
            raise ValueError(f"`backend` must be 'numba' or 'numpy', got {backend!r}")
        self.backend = backend
        if min_vertices_per_wavelength and self.gamma0 != 0:
            grid.check_resolution(self.wavelength, min_vertices_per_wavelength)
        self._setup()

    @classmethod
    def from_parameters(cls, grid: MeshGrid, params, *, b: float | str = "local", **kwargs):
        """From :class:`~gsh_pypde.parameters.GSHParameters`: its gamma0, gamma2, a, c and nu
        (0.5 for a planar scene); the curvature terms come from the mesh, and b is SI
        Eq. 33c at every vertex unless given (``params.b`` is its sphere value)."""
        nu = 0.5 if params.nu is None else params.nu
        return cls(
            grid,
            gamma0=params.gamma0,
            gamma2=params.gamma2,
            a=params.a,
            c=params.c,
            b=b,
            nu=nu,
            **kwargs,
        )

    def _setup(self) -> None:
        grid = self.grid
        nv, nf = grid.num_vertices, grid.num_faces
        self.weights = grid.vertex_weights
        self.stiffness, self.laplacian = grid.stiffness, grid.laplacian
        inv = grid.curvature_invariants("vertices")
        if self.b_spec == "local":
            self.b = local_b(inv["H"], inv["K"], inv["R"], self.nu, self.h)
        else:
            self.b = self.b_spec
        frames = face_frames(grid)
        g2 = np.einsum("fkc,fca->afk", grid.face_gradients, frames)  # (2, F, corner)
        rows = np.arange(2 * nf).reshape(2, nf, 1).repeat(3, axis=2)
        cols = np.broadcast_to(grid.faces[None], (2, nf, 3))
        # one matrix: frame gradient (rows 0 .. 2F-1), corner-weighted sums (2F .. 3F-1)
        self._face_op = sp.csr_matrix(
            (
                np.concatenate([g2.reshape(-1), grid.corner_areas.reshape(-1)]),
                (
                    np.concatenate([rows.reshape(-1), np.arange(nf).repeat(3) + 2 * nf]),
                    np.concatenate([cols.reshape(-1), grid.faces.reshape(-1)]),
                ),
            ),
            shape=(3 * nf, nv),
        )
        self._face_op_t = sp.csr_matrix(self._face_op.T)
        self._corner = sp.csr_matrix(self._face_op[2 * nf :])
        self._corner_t = sp.csr_matrix(self._face_op_t[:, 2 * nf :])
        self.tensors: dict[str, Array] = {}
        if self.curvature_terms:
            bf = np.einsum("fca,fcd,fdb->abf", frames, grid.face_curvature, frames)
            H = 0.5 * (bf[0, 0] + bf[1, 1])
            cf = np.einsum("agf,gbf->abf", bf, bf)
            R = cf[0, 0] + cf[1, 1]
            B, Q = curvature_tensors(bf, cf, H, R, np.eye(2)[:, :, None], self.nu)
            self.tensors = {"B": B, "Q": Q}
            self._kernel_args = (
                grid.faces,
                np.ascontiguousarray(np.moveaxis(g2, 0, 2)),  # (F, corner, 2)
                np.ascontiguousarray(grid.corner_areas),
                np.ascontiguousarray(np.stack([B[0, 0], B[0, 1], B[1, 1]], axis=1)),
                np.ascontiguousarray(np.stack([Q[0, 0], Q[0, 1], Q[1, 1]], axis=1)),
            )

    # -- pieces -------------------------------------------------------------------------

    def _curvature_energy_and_gradient(self, u: Array, *, gradient: bool):
        """Face terms with corner quadrature: ``sum_f sum_k w_fk f(u_k, g_f)``."""
        if self.backend == "numba":
            out = np.empty_like(u) if gradient else np.empty(0)
            energy = _face_kernel(u, *self._kernel_args, self.h, out, gradient)
            return energy, (out if gradient else None)
        nf = self.grid.num_faces
        out = self._face_op @ u
        p, wu = out[: 2 * nf].reshape(2, nf), out[2 * nf :]
        wu2 = self._corner @ (u * u)
        f, dfdu, dfdu2, flux = gradient_density(wu, wu2, p, self.tensors, h=self.h)
        energy = float(np.sum(f))
        if not gradient:
            return energy, None
        grad = self._face_op_t @ np.concatenate([flux.reshape(-1), dfdu])
        grad += (2.0 * u) * (self._corner_t @ dfdu2)
        return energy, grad

    # -- energy and rate ----------------------------------------------------------------

    def energy(self, u: Array) -> float:
        """Discrete free energy :math:`F_h(u)` (module docstring)."""
        u = np.asarray(u, dtype=float)
        ku = self.stiffness @ u
        lu = -ku / self.weights
        f_loc, _ = local_density(u, a=self.a, b=self.b, c=self.c)
        energy = 0.5 * self.gamma0 * float(u @ ku)
        energy += 0.5 * self.gamma2 * float(np.dot(self.weights * lu, lu))
        energy += float(np.dot(self.weights, f_loc))
        if self.tensors:
            energy += self._curvature_energy_and_gradient(u, gradient=False)[0]
        return energy

    def energy_gradient(self, u: Array) -> Array:
        r""":math:`\partial F_h/\partial u` (so that the rate is ``-gradient / weights``)."""
        u = np.asarray(u, dtype=float)
        return -self.weights * self.rate(u)

    def linear_rate(self, u: Array) -> Array:
        """:math:`\\gamma_0 L u - \\gamma_2 L L u - a u`."""
        lu = self.laplacian @ u
        return self.gamma0 * lu - self.gamma2 * (self.laplacian @ lu) - self.a * u

    def nonlinear_rate(self, u: Array) -> Array:
        """Rate minus :meth:`linear_rate`: :math:`-b u^2 - c u^3` and the curvature terms."""
        u = np.asarray(u, dtype=float)
        u2 = u * u
        out = -(self.b * u2 + self.c * u2 * u)
        if self.tensors:
            out -= self._curvature_energy_and_gradient(u, gradient=True)[1] / self.weights
        return out

    def rate(self, u: Array) -> Array:
        r"""Full rate :math:`-m^{-1}\partial F_h/\partial u`."""
        u = np.asarray(u, dtype=float)
        return self.linear_rate(u) + self.nonlinear_rate(u)

    # -- linear part as matrices --------------------------------------------------------

    def linear_operator(self) -> sp.csr_matrix:
        """Sparse ``A`` with ``A @ u == linear_rate(u)``: gamma0 L - gamma2 L L - a I."""
        lap = self.laplacian
        eye = sp.identity(self.grid.num_vertices, format="csr")
        return sp.csr_matrix(self.gamma0 * lap - self.gamma2 * (lap @ lap) - self.a * eye)

    def implicit_matrix(self, dt: float) -> sp.csc_matrix:
        r"""Symmetric :math:`S = m + \Delta t(\gamma_2 K m^{-1} K + \gamma_0 K + a\,m)`, which
        equals ``diag(m) @ (I - dt A)`` for :meth:`linear_operator` A."""
        dt = _finite("dt", dt)
        if dt <= 0:
            raise ValueError(f"`dt` must be > 0, got {dt!r}")
        K, m = self.stiffness, self.weights
        bih = K @ sp.diags(1.0 / m) @ K
        mat = sp.diags(m * (1 + dt * self.a)) + dt * (self.gamma2 * bih + self.gamma0 * K)
        return sp.csc_matrix(mat)

    def linear_growth_rate(self, eigenvalue):
        r""":math:`\gamma_0\lambda - \gamma_2\lambda^2 - a` of a Laplacian eigenvalue."""
        lam = np.asarray(eigenvalue, dtype=float)
        return self.gamma0 * lam - self.gamma2 * lam * lam - self.a

    @property
    def wavelength(self) -> float:
        r"""float: planar wavelength :math:`2\pi/k_c`,
        :math:`k_c = \sqrt{|\gamma_0|/(2\gamma_2)}`."""
        if self.gamma0 == 0:
            return math.inf
        return 2 * math.pi / math.sqrt(abs(self.gamma0) / (2 * self.gamma2))


@numba.njit(cache=False, fastmath=False)
def _face_kernel(u, faces, grads, w, B, Q, h, out, gradient):  # pragma: no cover - compiled
    """Compiled :func:`gsh_pypde.density.gradient_density` for d = 2 (symmetric B, Q as
    (00, 01, 11)), summed over faces with the corner quadrature, scattered to vertices."""
    if gradient:
        out[:] = 0.0
    energy = 0.0
    for f in range(faces.shape[0]):
        p0 = p1 = wu = wu2 = 0.0
        for k in range(3):
            uk = u[faces[f, k]]
            p0 += grads[f, k, 0] * uk
            p1 += grads[f, k, 1] * uk
            wu += w[f, k] * uk
            wu2 += w[f, k] * uk * uk
        bp0 = B[f, 0] * p0 + B[f, 1] * p1
        bp1 = B[f, 1] * p0 + B[f, 2] * p1
        qp0 = Q[f, 0] * p0 + Q[f, 1] * p1
        qp1 = Q[f, 1] * p0 + Q[f, 2] * p1
        bpp = bp0 * p0 + bp1 * p1
        qpp = qp0 * p0 + qp1 * p1
        energy += -0.5 * h * wu * bpp + 0.25 * h * wu2 * qpp
        if gradient:
            dfdu = -0.5 * h * bpp
            dfdu2 = 0.25 * h * qpp
            fl0 = -h * wu * bp0 + 0.5 * h * wu2 * qp0
            fl1 = -h * wu * bp1 + 0.5 * h * wu2 * qp1
            for k in range(3):
                i = faces[f, k]
                out[i] += (
                    grads[f, k, 0] * fl0
                    + grads[f, k, 1] * fl1
                    + w[f, k] * (dfdu + 2.0 * u[i] * dfdu2)
                )
    return energy


__all__ = ["MeshGSH", "face_frames"]
