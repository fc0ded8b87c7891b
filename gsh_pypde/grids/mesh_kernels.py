r"""Compiled (numba) face loop of the mesh calculus: the curvature-tensor terms of the
GSH energy and their exact gradient in one pass over the faces.

The numpy path of :class:`~gsh_pypde.grids.mesh.MeshGrid` evaluates the gradient terms
with sparse matrices: corner means :math:`U_f, U_{2,f}` and face gradients :math:`p_f`
(:meth:`~gsh_pypde.grids.mesh.MeshGrid.gradient_terms`), the density and its partial
derivatives (:func:`gsh_pypde.density.gradient_density`), and the chain rule back to the
vertices (:meth:`~gsh_pypde.grids.mesh.MeshGrid.gradient_terms_adjoint`): about 20
passes over arrays of the mesh's size. :func:`gradient_terms_kernel` does the same
arithmetic per face in one loop (the same formulas, the same order of the three
corners), so it agrees with the numpy path to round-off (tested); measured 5-8 times
faster on a 50,000-vertex mesh (``benchmarks/mesh_ops.py``).

Per face f with corner weights :math:`w_k` (corner area over face area), frame gradients
:math:`G_k` of the hat functions and area :math:`A_f`:

.. math::
    U = \sum_k w_k u_k,\quad U_2 = \sum_k w_k u_k^2,\quad p = \sum_k G_k u_k,\quad
    f = -\tfrac12 U\,p^T B p + \tfrac14 U_2\, p^T Q p,

and each corner receives :math:`A_f [G_k\cdot(-U B p + \tfrac12 U_2 Q p)
- \tfrac12 w_k\, p^T B p + \tfrac12 u_k w_k\, p^T Q p]`; the sum over faces divided by
the vertex weights is the lumped :math:`L^2` gradient of :math:`\sum_f A_f f_f`. The
loop is serial (scattered additions to shared vertices), compiled once per process and
cached on disk by numba.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["gradient_terms_kernel"]


@njit(cache=True, fastmath=False)
def gradient_terms_kernel(u, faces, weights, grads, areas, B, Q, out, dens):  # pragma: no cover
    """Fill ``out`` (vertex sums, before division by the weights) and ``dens`` (face
    density f) for vertex values ``u``; ``grads`` is ``(F, 3, 2)``, ``B``, ``Q`` are
    ``(F, 2, 2)`` in the face frames (compiled by numba: see the module docstring)."""
    out[:] = 0.0
    for f in range(faces.shape[0]):
        i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
        u0, u1, u2 = u[i0], u[i1], u[i2]
        w0, w1, w2 = weights[f, 0], weights[f, 1], weights[f, 2]
        U = w0 * u0 + w1 * u1 + w2 * u2
        U2 = w0 * u0 * u0 + w1 * u1 * u1 + w2 * u2 * u2
        p0 = grads[f, 0, 0] * u0 + grads[f, 1, 0] * u1 + grads[f, 2, 0] * u2
        p1 = grads[f, 0, 1] * u0 + grads[f, 1, 1] * u1 + grads[f, 2, 1] * u2
        bp0 = B[f, 0, 0] * p0 + B[f, 0, 1] * p1
        bp1 = B[f, 1, 0] * p0 + B[f, 1, 1] * p1
        qp0 = Q[f, 0, 0] * p0 + Q[f, 0, 1] * p1
        qp1 = Q[f, 1, 0] * p0 + Q[f, 1, 1] * p1
        bpp = bp0 * p0 + bp1 * p1
        qpp = qp0 * p0 + qp1 * p1
        dens[f] = -0.5 * U * bpp + 0.25 * U2 * qpp
        a = areas[f]
        fl0 = a * (-U * bp0 + 0.5 * U2 * qp0)
        fl1 = a * (-U * bp1 + 0.5 * U2 * qp1)
        d1 = a * (-0.5 * bpp)
        d2 = a * (0.25 * qpp)
        out[i0] += fl0 * grads[f, 0, 0] + fl1 * grads[f, 0, 1] + w0 * d1 + 2.0 * u0 * w0 * d2
        out[i1] += fl0 * grads[f, 1, 0] + fl1 * grads[f, 1, 1] + w1 * d1 + 2.0 * u1 * w1 * d2
        out[i2] += fl0 * grads[f, 2, 0] + fl1 * grads[f, 2, 1] + w2 * d1 + 2.0 * u2 * w2 * d2


def face_tensor(t: np.ndarray) -> np.ndarray:
    """A face-frame tensor ``(2, 2, F)`` (or broadcastable) as a contiguous ``(F, 2, 2)``."""
    return np.ascontiguousarray(np.moveaxis(np.asarray(t, dtype=float), 2, 0))
