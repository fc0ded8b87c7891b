r"""The GSH free-energy density of a curved surface (SI Eq. 33b), written once.

Every discretisation of the general surface form evaluates the same integrand

.. math::
    f = \tfrac{\gamma_0}{2}\, a^{\alpha\beta} p_\alpha p_\beta
        + \tfrac{a}{2} u^2 + \tfrac{b}{3} u^3 + \tfrac{c}{4} u^4
        - \tfrac{h}{2}\, u\, B^{\alpha\beta} p_\alpha p_\beta
        + \tfrac{h}{4}\, u^2\, Q^{\alpha\beta} p_\alpha p_\beta,

with :math:`p_\alpha` the components of :math:`\nabla u` and
:math:`B^{\alpha\beta} = (1-\nu) b^{\alpha\beta} + 2\nu\mathcal H a^{\alpha\beta}`,
:math:`Q^{\alpha\beta} = (1-\nu) c^{\alpha\beta} + \nu\mathcal R a^{\alpha\beta}`
(:func:`curvature_tensors`); the bending term :math:`\tfrac{\gamma_2}{2}(\Delta u)^2` is
left to the discretisation, which owns its Laplacian.

Components: arrays carry the tensor indices first, ``p`` of shape ``(d, *shape)`` and
tensors ``(d, d, *shape)``, with d = 2 (coordinate components and the contravariant
tensors :math:`a^{\alpha\beta}, B^{\alpha\beta}, Q^{\alpha\beta}`, as on a surface of
revolution) or d = 2 or 3 in an orthonormal or embedding frame (then ``ainv`` is the
identity or the tangent projector, and B, Q are the tensors pushed forward,
:math:`B^{\alpha\beta}\partial_\alpha\Theta\otimes\partial_\beta\Theta`).

Because a discretisation may evaluate :math:`u` and :math:`u^2` by different
quadratures (the P1 mesh integrates :math:`u` and :math:`u^2` exactly on each face),
the gradient part takes them separately and returns the partial derivatives with
respect to each; for collocated values (``u2 = u*u``) the derivative in u is
``df_du + 2 u df_du2``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import NDArray

    Array = NDArray[np.float64]


def contract(t: Array, p: Array) -> Array:
    r""":math:`t^{\alpha\beta} p_\beta` for ``t`` of shape ``(d, d, ...)``, ``p`` ``(d, ...)``."""
    d = p.shape[0]
    shape = np.broadcast_shapes(t.shape[2:], p.shape[1:])
    out = np.empty((d, *shape))
    tmp = np.empty(shape)
    for i in range(d):
        np.multiply(t[i, 0], p[0], out=out[i])
        for j in range(1, d):
            out[i] += np.multiply(t[i, j], p[j], out=tmp)
    return out


def dot(x: Array, p: Array) -> Array:
    r""":math:`x_\alpha p_\alpha` summed over the first axis."""
    out = x[0] * p[0]
    for i in range(1, p.shape[0]):
        out += x[i] * p[i]
    return out


def quadratic(t: Array, p: Array) -> Array:
    r""":math:`t^{\alpha\beta} p_\alpha p_\beta`."""
    return dot(contract(t, p), p)


def curvature_tensors(
    b_up: Array, c_up: Array, H: Array, R: Array, ainv: Array, nu: float
) -> tuple[Array, Array]:
    r"""B and Q of SI Eq. 33b from :math:`b^{\alpha\beta}`, :math:`c^{\alpha\beta}`,
    :math:`\mathcal H`, :math:`\mathcal R` and :math:`a^{\alpha\beta}` (all ``(d, d, ...)``
    or ``(...)``)."""
    B = (1 - nu) * b_up + 2 * nu * H * ainv
    Q = (1 - nu) * c_up + nu * R * ainv
    return B, Q


def local_b(H: Array, K: Array, R: Array, nu: float, h: float = 1.0) -> Array:
    r"""SI Eq. 33c, :math:`b = -\tfrac{3h}{2}[(1-\nu)\mathcal S + 2\nu\mathcal H\mathcal R]`
    with :math:`\mathcal S = 2\mathcal H(4\mathcal H^2 - 3\mathcal K)` (3(1+nu)/R^3 on a
    sphere)."""
    S = 2 * H * (4 * H * H - 3 * K)
    return -1.5 * h * ((1 - nu) * S + 2 * nu * H * R)


def local_density(u: Array, *, a: float, b: Any, c: float) -> tuple[Array, Array]:
    r"""``(f, df/du)`` of :math:`\tfrac a2 u^2 + \tfrac b3 u^3 + \tfrac c4 u^4` (b may vary)."""
    u2 = u * u
    f = (0.5 * a) * u2 + (b / 3.0) * u2 * u + (0.25 * c) * u2 * u2
    dfdu = a * u + b * u2 + c * u2 * u
    return f, dfdu


def gradient_density(
    u: Array, u2: Array, p: Array, tens: dict[str, Any], *, gamma0: float = 0.0, h: float = 1.0
) -> tuple[Array, Array, Array, Array]:
    r"""``(f, df/du, df/du2, flux)`` of the gradient terms of the density.

    :math:`f = \tfrac{\gamma_0}{2} a(p,p) - \tfrac h2 u B(p,p) + \tfrac h4 u_2 Q(p,p)`,
    :math:`\mathrm{flux}^\alpha = \partial f/\partial p_\alpha
    = \gamma_0 a^{\alpha\beta}p_\beta - h u B^{\alpha\beta}p_\beta
    + \tfrac h2 u_2 Q^{\alpha\beta}p_\beta`.

    Args:
        u, u2: :math:`u` and :math:`u^2` at the quadrature points, ``(...)``
        p: gradient components ``(d, ...)``
        tens: ``"ainv"`` (read if gamma0 != 0), ``"B"``, ``"Q"`` (each optional:
            a missing tensor switches its term off), shape ``(d, d, ...)``
        gamma0: :math:`\gamma_0`, a number or one value per quadrature point (0 when
            the discretisation handles it as a matrix)
        h: film thickness
    """
    f, dfdu, dfdu2 = np.zeros_like(u), np.zeros_like(u), np.zeros_like(u)
    flux = np.zeros_like(p)
    if np.any(gamma0):
        ap = contract(tens["ainv"], p)
        f += (0.5 * gamma0) * dot(ap, p)
        flux += gamma0 * ap
    if tens.get("B") is not None:
        bp = contract(tens["B"], p)
        bpp = dot(bp, p)
        f -= (0.5 * h) * u * bpp
        dfdu -= (0.5 * h) * bpp
        bp *= -h * u
        flux += bp
    if tens.get("Q") is not None:
        qp = contract(tens["Q"], p)
        qpp = dot(qp, p)
        f += (0.25 * h) * u2 * qpp
        dfdu2 += (0.25 * h) * qpp
        qp *= (0.5 * h) * u2
        flux += qp
    return f, dfdu, dfdu2, flux


__all__ = [
    "contract",
    "curvature_tensors",
    "dot",
    "gradient_density",
    "local_b",
    "local_density",
    "quadratic",
]
