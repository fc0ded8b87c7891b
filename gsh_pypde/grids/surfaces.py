r"""Curved surfaces given by their fundamental forms: the geometry the GSH needs.

A surface ``Theta(theta1, theta2)`` enters the general GSH (SI Eq. 33-34, written in
:mod:`gsh_pypde.pde`) only through

* the metric :math:`a_{\alpha\beta}` (first fundamental form), its inverse
  :math:`a^{\alpha\beta}` and :math:`J = \sqrt{\det a}`,
* the curvature tensor :math:`b_{\alpha\beta}` (second fundamental form, outward
  normal: the paper's sign convention, :math:`\mathcal H = -1/R` on a sphere), from
  which :math:`c_{\alpha\beta} = b_\alpha^{\ \gamma} b_{\gamma\beta}`,
  :math:`\mathcal H = b^\gamma_\gamma / 2`, :math:`\mathcal K = \det b / \det a` and
  :math:`\mathcal R = b^{\alpha\beta} b_{\alpha\beta}` follow (SI Eq. 26; the printed
  Eq. 26b inverts K).

:class:`SurfaceGeometry` holds these tensors at a set of points and derives the rest.
Surfaces: :class:`SurfaceOfRevolution` from a profile :math:`(r(t), z(t))` with
:math:`\Theta = (r \cos\theta_1, r \sin\theta_1, z(\theta_2))`; :class:`Torus`,
:class:`Spheroid` and :class:`Sphere`. Closed profiles that meet the axis (sphere,
spheroid) are parametrised on the doubled interval :math:`\theta_2 \in [0, 2\pi)`
(double Fourier sphere): :math:`r(\theta_2)` changes sign, every point is covered twice
(``cover = 2``) and all geometric coefficients stay smooth and periodic; a field that
is a function of the 3D position is automatically consistent on both copies.

With coordinate derivatives :math:`D_\alpha` the Laplace-Beltrami operator is
:math:`\Delta u = J^{-1} D_\alpha (J a^{\alpha\beta} D_\beta u)`
(:func:`laplace_beltrami`); :func:`laplace_beltrami_christoffel` is an independent
second form (SI Eq. 10) used to test it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..tools.validation import check_positive

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import NDArray

    Derivative = Callable[[NDArray[np.float64], int], NDArray[np.float64]]

__all__ = [
    "SURFACES",
    "Sphere",
    "Spheroid",
    "SurfaceGeometry",
    "SurfaceOfRevolution",
    "Torus",
    "laplace_beltrami",
    "laplace_beltrami_christoffel",
    "surface_from_state",
]


# -- geometry -----------------------------------------------------------------------------


@dataclass(frozen=True)
class SurfaceGeometry:
    r"""Fundamental forms of a parametrised surface at a set of points.

    Attributes:
        metric: :math:`a_{\alpha\beta}`, shape ``(2, 2, *shape)``
        curvature: :math:`b_{\alpha\beta}` (outward normal), shape ``(2, 2, *shape)``
        jacobian: :math:`J = \sqrt{\det a}`, possibly signed (negative on the second
            copy of a doubled profile; :math:`|J|` is the area element), shape ``shape``
        christoffel: :math:`\Gamma^\sigma_{\alpha\beta}` as ``[sigma, alpha, beta]``,
            shape ``(2, 2, 2, *shape)`` (None if not provided)
    """

    metric: NDArray[np.float64]
    curvature: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    christoffel: NDArray[np.float64] | None = None

    @property
    def inverse_metric(self) -> NDArray[np.float64]:
        r""":math:`a^{\alpha\beta}`"""
        a = self.metric
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        return np.array([[a[1, 1], -a[0, 1]], [-a[1, 0], a[0, 0]]]) / det

    def raise_both(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        r""":math:`t^{\alpha\beta} = a^{\alpha\gamma} t_{\gamma\delta} a^{\delta\beta}`"""
        ai = self.inverse_metric
        return np.einsum("ag...,gd...,db...->ab...", ai, t, ai)

    @property
    def mixed_curvature(self) -> NDArray[np.float64]:
        r""":math:`b^\alpha_{\ \beta} = a^{\alpha\gamma} b_{\gamma\beta}`"""
        return np.einsum("ag...,gb...->ab...", self.inverse_metric, self.curvature)

    @property
    def third_form(self) -> NDArray[np.float64]:
        r""":math:`c_{\alpha\beta} = b_{\alpha\gamma} a^{\gamma\delta} b_{\delta\beta}`"""
        return np.einsum("ag...,gb...->ab...", self.curvature, self.mixed_curvature)

    @property
    def mean_curvature(self) -> NDArray[np.float64]:
        r""":math:`\mathcal H = b^\gamma_\gamma / 2` (-1/R on a sphere)"""
        m = self.mixed_curvature
        return 0.5 * (m[0, 0] + m[1, 1])

    @property
    def gaussian_curvature(self) -> NDArray[np.float64]:
        r""":math:`\mathcal K = \det b / \det a`"""
        m = self.mixed_curvature
        return m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]

    @property
    def curvature_squared(self) -> NDArray[np.float64]:
        r""":math:`\mathcal R = b^{\alpha\beta} b_{\alpha\beta} = 4\mathcal H^2 - 2\mathcal K`"""
        m = self.mixed_curvature
        return np.einsum("ab...,ba...->...", m, m)

    @property
    def area_element(self) -> NDArray[np.float64]:
        r""":math:`|J| = \sqrt{\det a}`"""
        return np.abs(self.jacobian)


class SurfaceOfRevolution:
    r"""Surface :math:`\Theta = (r(t)\cos\theta_1, r(t)\sin\theta_1, z(t))`, :math:`t = \theta_2`.

    Subclasses provide :meth:`profile`: r, z and their first and second derivatives
    in :math:`\theta_2`. The profile must run so that :math:`(z', -r')` points outward
    (anticlockwise in the :math:`(r, z)` half-plane for a closed profile), which makes
    the normal :math:`n = (z'\cos\theta_1, z'\sin\theta_1, -r')/|\gamma'|` outward and
    gives the paper's signs (:math:`b_{\alpha\beta} < 0` on convex parts).
    ``theta2`` runs over :math:`[0, 2\pi)` (periodic); surfaces meeting the axis use
    the doubled profile and set ``cover = 2``.

    For :math:`g = r'^2 + z'^2`:
    :math:`a = \mathrm{diag}(r^2, g)`, :math:`b = \mathrm{diag}(-r z', r''z' - z''r')/\sqrt g`,
    :math:`\Gamma^1_{12} = r'/r`, :math:`\Gamma^2_{11} = -r r'/g`,
    :math:`\Gamma^2_{22} = g'/(2g)`.
    """

    cover: int = 1
    """int: how many times the parameter domain covers the surface"""

    def profile(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """``(r, z, dr, dz, d2r, d2z)`` at profile parameters `t`."""
        raise NotImplementedError

    @property
    def state(self) -> dict[str, Any]:
        """dict: class name and constructor arguments (for storage)."""
        raise NotImplementedError

    @property
    def area(self) -> float:
        """float: exact surface area (used by tests)."""
        raise NotImplementedError

    def embedding(self, theta1, theta2) -> NDArray[np.float64]:
        """Cartesian points, shape ``(*broadcast shape, 3)``."""
        theta1, theta2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        r, z = self.profile(theta2)[:2]
        return np.stack((r * np.cos(theta1), r * np.sin(theta1), z), axis=-1)

    def normal(self, theta1, theta2) -> NDArray[np.float64]:
        """Outward unit normal, shape ``(*broadcast shape, 3)``."""
        theta1, theta2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        _, _, dr, dz, _, _ = self.profile(theta2)
        s = np.hypot(dr, dz)
        return np.stack((dz * np.cos(theta1), dz * np.sin(theta1), -dr), axis=-1) / s[..., None]

    def geometry(self, theta2: NDArray[np.float64], shape: tuple[int, ...] | None = None):
        """:class:`SurfaceGeometry` at profile parameters `theta2`.

        All coefficients depend on theta2 only; `shape` broadcasts them, e.g. to the
        ``(n1, n2)`` grid with ``theta2`` of shape ``(n2,)``.
        """
        t = np.asarray(theta2, dtype=float)
        if shape is not None:
            t = t.reshape((1,) * (len(shape) - t.ndim) + t.shape)
        r, _, dr, dz, d2r, d2z = self.profile(t)
        g = dr * dr + dz * dz
        sg = np.sqrt(g)
        zero = np.zeros_like(t)
        metric = np.array([[r * r, zero], [zero, g]])
        curv = np.array([[-r * dz / sg, zero], [zero, (d2r * dz - d2z * dr) / sg]])
        dg = 2 * (dr * d2r + dz * d2z)
        chris = np.zeros((2, 2, 2, *t.shape))
        chris[0, 0, 1] = chris[0, 1, 0] = dr / r
        chris[1, 0, 0] = -r * dr / g
        chris[1, 1, 1] = dg / (2 * g)
        jac = r * sg
        if shape is not None:
            metric = np.broadcast_to(metric, (2, 2, *shape))
            curv = np.broadcast_to(curv, (2, 2, *shape))
            chris = np.broadcast_to(chris, (2, 2, 2, *shape))
            jac = np.broadcast_to(jac, shape)
        return SurfaceGeometry(metric=metric, curvature=curv, jacobian=jac, christoffel=chris)


class Torus(SurfaceOfRevolution):
    r"""Torus with major radius `R1` and minor radius `R2` (units of h), SI Eq. 83-85.

    :math:`r = R_1 + R_2\cos\theta_2`, :math:`z = R_2 \sin\theta_2`; the outer equator
    is :math:`\theta_2 = 0`, the inner (saddle) region :math:`\cos\theta_2 < 0`.
    """

    def __init__(self, R1: float, R2: float):
        self.R1 = check_positive("R1", R1)
        self.R2 = check_positive("R2", R2)
        if self.R2 >= self.R1:
            raise ValueError(f"need R2 < R1 for a ring torus, got R1 = {R1!r}, R2 = {R2!r}")

    def __repr__(self) -> str:
        return f"Torus(R1={self.R1!r}, R2={self.R2!r})"

    def profile(self, t):
        c, s = np.cos(t), np.sin(t)
        R1, R2 = self.R1, self.R2
        return R1 + R2 * c, R2 * s, -R2 * s, R2 * c, -R2 * c, -R2 * s

    @property
    def state(self) -> dict[str, Any]:
        return {"class": "Torus", "R1": self.R1, "R2": self.R2}

    @property
    def area(self) -> float:
        return 4 * math.pi**2 * self.R1 * self.R2


class Spheroid(SurfaceOfRevolution):
    r"""Spheroid with equatorial radius `A` and polar semi-axis `C` (doubled profile).

    :math:`r = A \sin\theta_2`, :math:`z = -C \cos\theta_2` for
    :math:`\theta_2 \in [0, 2\pi)`: the south pole at 0, the north pole at pi, and a
    second copy of the surface (mirrored through the axis) for theta2 in (pi, 2 pi).
    """

    cover = 2

    def __init__(self, A: float, C: float):
        self.A = check_positive("A", A)
        self.C = check_positive("C", C)

    def __repr__(self) -> str:
        return f"Spheroid(A={self.A!r}, C={self.C!r})"

    def profile(self, t):
        c, s = np.cos(t), np.sin(t)
        A, C = self.A, self.C
        return A * s, -C * c, A * c, C * s, -A * s, C * c

    @property
    def state(self) -> dict[str, Any]:
        return {"class": "Spheroid", "A": self.A, "C": self.C}

    @property
    def area(self) -> float:
        A, C = self.A, self.C
        if math.isclose(A, C):
            return 4 * math.pi * A * A
        if C < A:
            e = math.sqrt(1 - C * C / (A * A))
            return 2 * math.pi * A * A * (1 + (1 - e * e) / e * math.atanh(e))
        e = math.sqrt(1 - A * A / (C * C))
        return 2 * math.pi * A * A * (1 + C / (A * e) * math.asin(e))


class Sphere(Spheroid):
    """Sphere of radius `R` as a (doubled) surface of revolution; theta2 = pi - colatitude."""

    def __init__(self, R: float):
        R = check_positive("R", R)
        super().__init__(R, R)
        self.R = self.A

    def __repr__(self) -> str:
        return f"Sphere(R={self.R!r})"

    @property
    def state(self) -> dict[str, Any]:
        return {"class": "Sphere", "R": self.R}


SURFACES: dict[str, type[SurfaceOfRevolution]] = {
    "Torus": Torus,
    "Spheroid": Spheroid,
    "Sphere": Sphere,
}
"""dict: surface class name -> class (rebuilds a surface from its ``state``)"""


def surface_from_state(state: dict[str, Any]) -> SurfaceOfRevolution:
    """Rebuild a surface from :attr:`SurfaceOfRevolution.state`."""
    state = dict(state)
    name = state.pop("class")
    if name not in SURFACES:
        raise ValueError(f"unknown surface {name!r} (known: {list(SURFACES)})")
    return SURFACES[name](**state)


def laplace_beltrami(
    u: NDArray[np.float64], geom: SurfaceGeometry, deriv: Derivative
) -> NDArray[np.float64]:
    r"""Divergence form :math:`J^{-1} D_\alpha (J a^{\alpha\beta} D_\beta u)`."""
    ai, jac = geom.inverse_metric, geom.jacobian
    p = (deriv(u, 0), deriv(u, 1))
    out = np.zeros_like(u)
    for al in range(2):
        flux = ai[al, 0] * p[0] + ai[al, 1] * p[1]
        out += deriv(jac * flux, al)
    return out / jac


def laplace_beltrami_christoffel(
    u: NDArray[np.float64], geom: SurfaceGeometry, deriv: Derivative
) -> NDArray[np.float64]:
    r"""SI Eq. 10, :math:`a^{\gamma\delta}(u_{,\gamma\delta} - \Gamma^\lambda_{\gamma\delta}
    u_{,\lambda})`: an independent second implementation (needs Christoffel symbols)."""
    if geom.christoffel is None:
        raise ValueError("this geometry has no Christoffel symbols")
    ai, gam = geom.inverse_metric, geom.christoffel
    p = (deriv(u, 0), deriv(u, 1))
    out = np.zeros_like(u)
    for g in range(2):
        for d in range(2):
            term = deriv(p[d], g) - gam[0, g, d] * p[0] - gam[1, g, d] * p[1]
            out += ai[g, d] * term
    return out
