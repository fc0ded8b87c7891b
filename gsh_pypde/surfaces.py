r"""The generalized Swift-Hohenberg (GSH) equation on a curved surface (SI Eq. 33-34).

The equation is written once, from the surface's fundamental forms, and not re-derived
per shape. A surface ``Theta(theta1, theta2)`` enters only through

* the metric :math:`a_{\alpha\beta}` (first fundamental form), its inverse
  :math:`a^{\alpha\beta}` and :math:`J = \sqrt{\det a}`,
* the curvature tensor :math:`b_{\alpha\beta}` (second fundamental form, outward
  normal: the paper's sign convention, :math:`\mathcal H = -1/R` on a sphere), from
  which :math:`c_{\alpha\beta} = b_\alpha^{\ \gamma} b_{\gamma\beta}`,
  :math:`\mathcal H = b^\gamma_\gamma / 2`, :math:`\mathcal K = \det b / \det a` and
  :math:`\mathcal R = b^{\alpha\beta} b_{\alpha\beta}` follow (SI Eq. 26).

With the two symmetric tensors

.. math::
    B^{\alpha\beta} = (1-\nu)\, b^{\alpha\beta} + 2\nu \mathcal H a^{\alpha\beta}, \qquad
    Q^{\alpha\beta} = (1-\nu)\, c^{\alpha\beta} + \nu \mathcal R a^{\alpha\beta}

the free energy (SI Eq. 33b, lengths in units of h, ``h`` kept as a parameter) is

.. math::
    F = \int \Big[\tfrac{\gamma_0}{2} |\nabla u|^2 + \tfrac{\gamma_2}{2} (\Delta u)^2
        + \tfrac{a}{2} u^2 + \tfrac{b}{3} u^3 + \tfrac{c}{4} u^4
        - \tfrac{h}{2} u\, B(\nabla u, \nabla u) + \tfrac{h}{4} u^2 Q(\nabla u, \nabla u)
        \Big]\, d\omega

and its gradient flow :math:`\partial_t u = -\delta F/\delta u` (SI Eq. 34) is

.. math::
    \partial_t u = \gamma_0 \Delta u - \gamma_2 \Delta^2 u - a u - b u^2 - c u^3
        + \tfrac{h}{2}\big[B(\nabla u,\nabla u) - 2 \nabla_\beta(u B^{\alpha\beta}
          \nabla_\alpha u)\big]
        + \tfrac{h}{2}\big[\nabla_\beta(u^2 Q^{\alpha\beta}\nabla_\alpha u)
          - u\, Q(\nabla u,\nabla u)\big],

which is SI Eq. 34 term by term after expanding the divergences. On a sphere of
radius R, :math:`b_{\alpha\beta} = -a_{\alpha\beta}/R`, so
:math:`B = -(1+\nu) a / R` and :math:`Q = (1+\nu) a / R^2`, and the equation reduces to
the constant-curvature GSH of :mod:`gsh_pypde.pde` with
:math:`\Gamma_1 = h(1+\nu)/(2R)`, :math:`\Gamma_2 = h(1+\nu)/(2R^2)` (SI Eq. 38).

Discretisation (how :class:`SurfaceGSH` evaluates it): with coordinate derivatives
:math:`D_\alpha` (spectral on the grids of :mod:`gsh_pypde.grids.revolution`), the
divergence is :math:`\nabla_\alpha V^\alpha = J^{-1} D_\alpha (J V^\alpha)` and
:math:`\Delta u = J^{-1} D_\alpha (J a^{\alpha\beta} D_\beta u)`. Written with the flux
:math:`F^\alpha = \partial f / \partial(D_\alpha u)` of the energy density f,

.. math::
    \partial_t u = -\gamma_2 \Delta^2 u - \partial_u f + J^{-1} D_\alpha(J F^\alpha),

which is the exact gradient of the discrete energy :math:`\sum_i J_i f_i` whenever
:math:`D_\alpha` is antisymmetric (Fourier differentiation with the Nyquist mode
dropped): the discrete flow decreases the discrete energy, without dealiasing.

Surfaces: :class:`SurfaceOfRevolution` from a profile :math:`(r(t), z(t))` with
:math:`\Theta = (r \cos\theta_1, r \sin\theta_1, z(\theta_2))`; :class:`Torus`,
:class:`Spheroid` and :class:`Sphere`. Closed profiles that meet the axis (sphere,
spheroid) are parametrised on the doubled interval :math:`\theta_2 \in [0, 2\pi)`
(double Fourier sphere): :math:`r(\theta_2)` changes sign, every point is covered twice
(``cover = 2``) and all geometric coefficients stay smooth and periodic; a field that
is a function of the 3D position is automatically consistent on both copies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from pde.fields import ScalarField
from pde.pdes.base import PDEBase

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import NDArray

    Derivative = Callable[[NDArray[np.float64], int], NDArray[np.float64]]


def _positive(name: str, value: Any) -> float:
    try:
        val = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a finite real number > 0, got {value!r}") from None
    if not (math.isfinite(val) and val > 0):
        raise ValueError(f"`{name}` must be a finite real number > 0, got {value!r}")
    return val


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
        self.R1 = _positive("R1", R1)
        self.R2 = _positive("R2", R2)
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
        self.A = _positive("A", A)
        self.C = _positive("C", C)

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


# -- the equation -------------------------------------------------------------------------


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


class SurfaceGSH:
    r"""GSH right-hand side and free energy on a curved surface (module docstring).

    Args:
        gamma0: :math:`\gamma_0` (< 0 for compressed films).
        a: :math:`a`.
        c: :math:`c` (> 0).
        gamma2: :math:`\gamma_2` (1/12 in units of h).
        b: :math:`b`; a number, or ``"local"`` for SI Eq. 33c evaluated pointwise,
            :math:`b = -\tfrac{3h}{2}[(1-\nu)\mathcal S + 2\nu\mathcal H\mathcal R]`
            (3(1+nu)/R^3 on a sphere). The paper neglects it on the torus (default 0).
        nu: Poisson ratio :math:`\nu` of the curvature-tensor terms.
        h: film thickness (1 in the package's units); scales the curvature terms.
        curvature_terms: False drops the symmetry-breaking terms (plain SH on the surface).

    Coefficients are the raw ones of the paper's figure captions; the curvature
    corrections of SI Eq. 33c to gamma0, a, c are not added (negligible on the Fig. S2
    torus: :math:`\max|\mathcal R/6| \approx 7\cdot 10^{-4}` against
    :math:`|\gamma_0| = 0.079`).
    """

    def __init__(
        self,
        *,
        gamma0: float,
        a: float,
        c: float,
        gamma2: float = 1.0 / 12.0,
        b: float | str = 0.0,
        nu: float = 0.5,
        h: float = 1.0,
        curvature_terms: bool = True,
    ):
        vals = {"gamma0": gamma0, "a": a, "c": c, "gamma2": gamma2, "nu": nu, "h": h}
        for name, val in vals.items():
            if not (isinstance(val, (int, float, np.floating)) and math.isfinite(val)):
                raise ValueError(f"`{name}` must be a finite real number, got {val!r}")
        if gamma2 <= 0:
            raise ValueError(f"`gamma2` must be > 0, got {gamma2!r}")
        if not -1 < nu <= 0.5:
            raise ValueError(f"`nu` must lie in (-1, 0.5], got {nu!r}")
        if not (b == "local" or (isinstance(b, (int, float)) and math.isfinite(b))):
            raise ValueError(f"`b` must be a finite number or 'local', got {b!r}")
        self.gamma0, self.a, self.c = float(gamma0), float(a), float(c)
        self.gamma2, self.nu, self.h = float(gamma2), float(nu), float(h)
        self.b = b if b == "local" else float(b)
        self.curvature_terms = bool(curvature_terms)

    def __repr__(self) -> str:
        return (
            f"SurfaceGSH(gamma0={self.gamma0}, a={self.a}, c={self.c}, gamma2={self.gamma2}, "
            f"b={self.b!r}, nu={self.nu}, h={self.h}, curvature_terms={self.curvature_terms})"
        )

    @property
    def state(self) -> dict[str, Any]:
        """dict: constructor arguments."""
        return {
            "gamma0": self.gamma0,
            "a": self.a,
            "c": self.c,
            "gamma2": self.gamma2,
            "b": self.b,
            "nu": self.nu,
            "h": self.h,
            "curvature_terms": self.curvature_terms,
        }

    @property
    def k_c(self) -> float:
        r"""float: planar critical wavenumber :math:`\sqrt{|\gamma_0| / (2\gamma_2)}`."""
        return math.sqrt(abs(self.gamma0) / (2 * self.gamma2))

    @property
    def wavelength(self) -> float:
        """float: planar wrinkle wavelength 2 pi / k_c."""
        return 2 * math.pi / self.k_c

    def tensors(self, geom: SurfaceGeometry) -> dict[str, Any]:
        r"""Pointwise coefficients: ``B`` and ``Q`` (contravariant), ``ainv``, ``b``."""
        nu = self.nu
        ai = geom.inverse_metric
        H, R = geom.mean_curvature, geom.curvature_squared
        out: dict[str, Any] = {"ainv": ai}
        if self.curvature_terms:
            out["B"] = (1 - nu) * geom.raise_both(geom.curvature) + 2 * nu * H * ai
            out["Q"] = (1 - nu) * geom.raise_both(geom.third_form) + nu * R * ai
        if self.b == "local":
            K = geom.gaussian_curvature
            S = 2 * H * (4 * H * H - 3 * K)
            out["b"] = -1.5 * self.h * ((1 - nu) * S + 2 * nu * H * R)
        else:
            out["b"] = self.b
        return out

    def _density_and_flux(self, u, p, tens, *, linear: bool):
        """Energy density f (without gamma2) and its derivatives: f, df/du, F^alpha."""
        ai, h = tens["ainv"], self.h
        b = tens["b"]
        u2 = u * u
        f = (b / 3.0) * u2 * u + (self.c / 4.0) * u2 * u2
        dfdu = b * u2 + self.c * u2 * u
        flux = [np.zeros_like(u), np.zeros_like(u)]
        if linear:
            f = f + 0.5 * self.a * u2
            dfdu = dfdu + self.a * u
        if linear and self.gamma0 != 0:
            for al in range(2):
                flux[al] = flux[al] + self.gamma0 * (ai[al, 0] * p[0] + ai[al, 1] * p[1])
            f = f + 0.5 * self.gamma0 * _quad(ai, p)
        if self.curvature_terms:
            B, Q = tens["B"], tens["Q"]
            Bp = [B[al, 0] * p[0] + B[al, 1] * p[1] for al in range(2)]
            Qp = [Q[al, 0] * p[0] + Q[al, 1] * p[1] for al in range(2)]
            Bpp = Bp[0] * p[0] + Bp[1] * p[1]
            Qpp = Qp[0] * p[0] + Qp[1] * p[1]
            f = f - 0.5 * h * u * Bpp + 0.25 * h * u2 * Qpp
            dfdu = dfdu - 0.5 * h * Bpp + 0.5 * h * u * Qpp
            for al in range(2):
                flux[al] = flux[al] - h * u * Bp[al] + 0.5 * h * u2 * Qp[al]
        return f, dfdu, flux

    def nonlinear_rate(
        self, u: NDArray[np.float64], geom: SurfaceGeometry, deriv: Derivative, tens=None
    ) -> NDArray[np.float64]:
        r"""All terms of the rate except :math:`\gamma_0\Delta u - \gamma_2\Delta^2 u - a u`."""
        if tens is None:
            tens = self.tensors(geom)
        p = (deriv(u, 0), deriv(u, 1))
        _, dfdu, flux = self._density_and_flux(u, p, tens, linear=False)
        jac = geom.jacobian
        div = deriv(jac * flux[0], 0) + deriv(jac * flux[1], 1)
        return div / jac - dfdu

    def rate(
        self, u: NDArray[np.float64], geom: SurfaceGeometry, deriv: Derivative, tens=None
    ) -> NDArray[np.float64]:
        """Full right-hand side of SI Eq. 34 (gradient-flow form, module docstring)."""
        if tens is None:
            tens = self.tensors(geom)
        p = (deriv(u, 0), deriv(u, 1))
        _, dfdu, flux = self._density_and_flux(u, p, tens, linear=True)
        jac = geom.jacobian
        div = deriv(jac * flux[0], 0) + deriv(jac * flux[1], 1)
        lap = laplace_beltrami(u, geom, deriv)
        bilap = laplace_beltrami(lap, geom, deriv)
        return div / jac - dfdu - self.gamma2 * bilap

    def energy_density(
        self, u: NDArray[np.float64], geom: SurfaceGeometry, deriv: Derivative, tens=None
    ) -> NDArray[np.float64]:
        """Integrand of SI Eq. 33b, discretised consistently with :meth:`rate`."""
        if tens is None:
            tens = self.tensors(geom)
        p = (deriv(u, 0), deriv(u, 1))
        f, _, _ = self._density_and_flux(u, p, tens, linear=True)
        lap = laplace_beltrami(u, geom, deriv)
        return f + 0.5 * self.gamma2 * lap * lap

    def linear_growth_rate(self, eigenvalue):
        r""":math:`\gamma_0\lambda - \gamma_2\lambda^2 - a` for :math:`\Delta\phi = \lambda\phi`."""
        lam = np.asarray(eigenvalue, dtype=float)
        return self.gamma0 * lam - self.gamma2 * lam * lam - self.a


class SurfaceGSHPDE(PDEBase):
    """py-pde PDE for :class:`SurfaceGSH` on a grid that provides ``geometry`` and
    ``derivative(data, axis)`` (e.g. :class:`~gsh_pypde.grids.revolution.SurfaceOfRevolutionGrid`).

    Use :class:`~gsh_pypde.solvers.revolution.RevolutionETDSolver` (``solver=
    "revolution_etd"``); py-pde's explicit solvers work too (numpy backend) but are
    limited by the stiffness of the bi-Laplacian.
    """

    check_implementation = False

    def __init__(self, model: SurfaceGSH):
        if not isinstance(model, SurfaceGSH):
            raise ValueError(f"model must be a SurfaceGSH, got {type(model).__name__}")
        super().__init__()
        self.model = model
        self._tens_cache: dict[int, Any] = {}

    def _tensors(self, grid):
        key = id(grid)
        if key not in self._tens_cache:
            self._tens_cache = {key: (grid, self.model.tensors(grid.geometry))}
        return self._tens_cache[key][1]

    def evolution_rate(self, state: ScalarField, t: float = 0) -> ScalarField:  # type: ignore[override]
        """Right-hand side of SI Eq. 34 on the state's grid."""
        grid = state.grid
        rate = self.model.rate(state.data, grid.geometry, grid.derivative, self._tensors(grid))
        return ScalarField(grid, rate, label="evolution rate")

    def make_evolution_rate(self, state, backend):
        """Rate function for py-pde's numpy backend."""
        grid = state.grid
        tens = self._tensors(grid)
        model = self.model

        def rhs(data, t=0):
            return model.rate(data, grid.geometry, grid.derivative, tens)

        return rhs

    def energy(self, state: ScalarField) -> float:
        """Discrete free energy (SI Eq. 33b), consistent with the rate."""
        grid = state.grid
        dens = self.model.energy_density(
            state.data, grid.geometry, grid.derivative, self._tensors(grid)
        )
        return grid.integrate_data(dens)


def _quad(t, p):
    return t[0, 0] * p[0] * p[0] + (t[0, 1] + t[1, 0]) * p[0] * p[1] + t[1, 1] * p[1] * p[1]


__all__ = [
    "SURFACES",
    "Sphere",
    "Spheroid",
    "SurfaceGSH",
    "SurfaceGSHPDE",
    "SurfaceGeometry",
    "SurfaceOfRevolution",
    "Torus",
    "laplace_beltrami",
    "laplace_beltrami_christoffel",
    "surface_from_state",
]
