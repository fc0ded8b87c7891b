r"""Material and geometry of a film-substrate bilayer mapped to the GSH coefficients.

The generalized Swift-Hohenberg (GSH) equation for the normal displacement :math:`u`
of a stiff film (thickness :math:`h`) on a soft substrate reads, with lengths in units
of :math:`h`,

.. math::

    \partial_t u = \gamma_0 \Delta u - \gamma_2 \Delta^2 u - a u - b u^2 - c u^3
        + \Gamma_1 \left[ |\nabla u|^2 + 2 u \Delta u \right]
        + \Gamma_2 \left[ u |\nabla u|^2 + u^2 \Delta u \right] .

For a sphere of radius :math:`R` the coefficients follow from the moduli ratio
:math:`\eta = 3 E_s / E_f`, the Poisson ratio :math:`\nu`, the curvature
:math:`\kappa = h / R`, the excess stress :math:`\Sigma_e = \sigma/\sigma_c - 1` and the
fit constant :math:`c_1` (Table 1 of the reference paper):

.. math::

    \gamma_0 &= -\frac{\eta^{2/3}}{6}
                - \left[\frac{2(1+\nu)}{\eta^{2/3}} - \frac{1}{3}\right]\kappa^2, \qquad
    \gamma_2 = \frac{1}{12}, \\
    a &= \frac{\eta^{4/3}}{12} + \frac{6(1+\nu) - \eta^{2/3}}{3}\kappa^2
         + \tilde a_2 \Sigma_e, \qquad
    \tilde a_2 = -\frac{\eta^{4/3} (c + 3|\gamma_0|\Gamma_2)}{48 \gamma_0^2}, \\
    b &= 3(1+\nu)\kappa^3, \qquad c = \frac{2(1+\nu)\eta^{2/3}}{3} c_1, \qquad
    \Gamma_1 = \frac{1+\nu}{2}\kappa, \qquad \Gamma_2 = \frac{1+\nu}{2}\kappa^2 .

Replacing the :math:`\Gamma` terms by their plane-wave averages
(:math:`\Gamma_1 \to -\Gamma_1 k_c^2 u^2`, :math:`\Gamma_2 \to -\Gamma_2 k_c^2 u^3/2`) and
rescaling :math:`x \to k_c x`, :math:`t \to a_c t`, :math:`u \to u/u_*` gives the normal
form :math:`\partial_T\phi = -2\Delta\phi - \Delta^2\phi - A\phi - B\phi^2 - \phi^3` with
(re-derived here; the printed SI Eq. 66 writes :math:`A = 3a/\gamma_0^2` and
:math:`T = t/(3\gamma_0^2)`, which contradict :math:`A = 4 a \gamma_2/\gamma_0^2` with
:math:`\gamma_2 = 1/12`)

.. math::

    k_c^2 = \frac{|\gamma_0|}{2\gamma_2}, \quad
    a_c = \frac{\gamma_0^2}{4\gamma_2}, \quad
    A = \frac{a}{a_c}, \quad
    u_* = \frac{|\gamma_0|}{2\sqrt{\gamma_2 (c + \Gamma_2 k_c^2/2)}}, \quad
    B = \frac{(b + \Gamma_1 k_c^2)\, u_*}{a_c}, \quad T = a_c t .

The first-order curvature expansion behind Table 1 is reliable only while the curvature
correction of the critical strain (SI Eq. 58), :math:`12(1+\nu)\kappa^2\eta^{-4/3}`, is
small; :attr:`GSHParameters.validity` reports it and a :class:`CurvatureExpansionWarning`
is issued past :data:`VALIDITY_WARN`.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import theory
from .constants import C1_DEFAULT, C1_MAX, C1_MIN
from .tools.validation import check_range as _check_range
from .tools.validation import check_real as _check_real

__all__ = [
    "C1_DEFAULT",
    "C1_MAX",
    "C1_MIN",
    "DEFAULT_SCENE",
    "ETA_MIN",
    "KAPPA_MIN",
    "SIGMA_E_MAX",
    "params_from_scene",
    "curvature_coefficients",
    "surface_coefficients",
    "VALIDITY_WARN",
    "EPSILON_WARN",
    "ETA_WARN",
    "PHASES",
    "CurvatureExpansionWarning",
    "StiffnessRatioWarning",
    "NormalForm",
    "GSHParameters",
]

#: Above this value of 12 (1 + nu) kappa^2 eta^(-4/3) the curvature correction is no
#: longer small against the planar term (20 %) and a warning is issued.
VALIDITY_WARN = 0.2

#: Above this distance from onset, 1 - A, the weakly nonlinear theory (SI Eq. 75, Eq. 3,
#: Eq. 4) is reported as outside its range (it is an expansion in small 1 - A).
EPSILON_WARN = 0.5

#: Smallest accepted eta (gamma0 -> 0 and the wavelength diverges as eta -> 0).
ETA_MIN = 1e-6

#: Smallest nonzero curvature accepted (R/h up to 1e12; use kappa = 0 for planar).
KAPPA_MIN = 1e-12

#: Largest accepted excess stress (the weakly nonlinear theory is long past its range).
SIGMA_E_MAX = 1e6

#: The theory is an expansion for E_s << E_f. Above eta = 3 E_s/E_f = 1 (E_f < 3 E_s)
#: the ratio is not small and a warning is issued.
ETA_WARN = 1.0

#: The morphological phases, in order of increasing excess stress.
PHASES = ("flat", "hexagonal", "bistable", "labyrinth")


class CurvatureExpansionWarning(UserWarning):
    """The curvature expansion behind the coefficients is not reliable here."""


class StiffnessRatioWarning(UserWarning):
    """The substrate is not much softer than the film (eta is not small)."""


def curvature_coefficients(
    eta: float, nu: float, sigma_e: float, c1: float, kappa_sq: Any, kappa_sq_R: Any = None
) -> dict[str, Any]:
    r""":math:`\gamma_0, a, c, \Gamma_2` of Table 1 with the curvature given as
    :math:`\kappa^2` (numbers or arrays: one value per point of a surface).

    Table 1's :math:`\kappa^2` terms come from two invariants of SI Eq. 33c that are
    equal on a sphere (:func:`surface_coefficients` gives them on any surface):

    * ``kappa_sq``, the stretching invariant :math:`[(1-\nu)\mathcal R + 4\nu\mathcal
      H^2] / (2(1+\nu))`: the :math:`2(1+\nu)\kappa^2` of a and, through the onset
      condition (SI Eq. 56-58), the curvature correction
      :math:`-2(1+\nu)\kappa^2/\eta^{2/3}` of the critical strain in :math:`\gamma_0`;
    * ``kappa_sq_R`` (default: ``kappa_sq``, a sphere), :math:`\mathcal R/2`: the bending
      term :math:`\mathcal R/6` of :math:`\gamma_0`, the strain term
      :math:`\bar\gamma(1+\nu)\mathcal R` of a and :math:`\Gamma_2 = (1+\nu)\mathcal
      R/4` (the direction average of Q) in :math:`\tilde a_2`.

    On a sphere both are :math:`\kappa^2` and this is Table 1 itself:
    :math:`\gamma_0 = -\eta^{2/3}/6 - [2(1+\nu)/\eta^{2/3} - 1/3]\kappa^2`,
    :math:`a = \eta^{4/3}/12 + [6(1+\nu) - \eta^{2/3}]\kappa^2/3 + \tilde a_2\Sigma_e`.
    """
    e23 = eta ** (2.0 / 3.0)
    e43 = eta ** (4.0 / 3.0)
    k_r = kappa_sq if kappa_sq_R is None else kappa_sq_R
    gamma0 = -e23 / 6.0 - 2.0 * (1.0 + nu) / e23 * kappa_sq + k_r / 3.0
    c = 2.0 * (1.0 + nu) * e23 / 3.0 * c1
    Gamma2 = 0.5 * (1.0 + nu) * k_r
    a2 = -e43 * (c + 3.0 * abs(gamma0) * Gamma2) / (48.0 * gamma0**2)
    a = e43 / 12.0 + 2.0 * (1.0 + nu) * kappa_sq - e23 / 3.0 * k_r + a2 * sigma_e
    return {"gamma0": gamma0, "a": a, "c": c, "Gamma2": Gamma2, "a2_tilde": a2}


def surface_coefficients(params: GSHParameters, H: Any, K: Any) -> dict[str, Any]:
    r"""Local :math:`\gamma_0` and a of a material scene at points of mean curvature H and
    Gaussian curvature K (arrays, units of 1/h): :func:`curvature_coefficients` with
    :math:`\mathcal R = 4\mathcal H^2 - 2\mathcal K` and the stretching invariant
    :math:`(\mathcal R + 2\nu\mathcal K)/(2(1+\nu))`, both >= 0 for real principal
    curvatures (clipped at 0 for inconsistent supplied H, K).

    Where the theory stops: SI Eq. 33c defines both coefficients on any surface through
    the critical strain, whose curvature correction (SI Eq. 56-58) is derived for a
    sphere only. Here it is taken pointwise from the local invariants (each point at
    its own onset at Sigma_e = 0, a local-sphere approximation for wavelengths short
    against the radii of curvature). The same expressions are used where K < 0 (saddles:
    no sphere has those invariants, nothing was matched to elasticity there; they stay
    finite since :math:`k_1^2 + k_2^2 + 2\nu k_1 k_2 > 0` for -1 < nu <= 0.5). The
    :math:`\Delta\mathcal R` and other :math:`O(\kappa^4)` terms of SI Eq. 33c are
    dropped, as Table 1 drops them.
    """
    if params.eta is None or params.nu is None or params.sigma_e is None or params.c1 is None:
        raise ValueError(
            "local coefficients need a scene of material constants (eta or the moduli, nu, "
            "sigma_e, c1); these parameters were given as raw coefficients"
        )
    H = np.asarray(H, dtype=float)
    K = np.asarray(K, dtype=float)
    nu = params.nu
    R = np.maximum(4.0 * H * H - 2.0 * K, 0.0)
    stretch = np.maximum((R + 2.0 * nu * K) / (2.0 * (1.0 + nu)), 0.0)
    return curvature_coefficients(params.eta, nu, params.sigma_e, params.c1, stretch, 0.5 * R)


@dataclass(frozen=True)
class NormalForm:
    r"""Coefficients of the rescaled Swift-Hohenberg normal form.

    :math:`\partial_T\phi = -2\Delta_X\phi - \Delta_X^2\phi - A\phi - B\phi^2 - \phi^3`
    with :math:`\phi = u/u_*`, :math:`X = k_c x` and :math:`T = a_c t`.
    """

    A: float  #: linear coefficient, A = a / a_c; wrinkling for A < 1
    B: float  #: quadratic (symmetry-breaking) coefficient
    u_star: float  #: displacement scale u_*
    a_c: float  #: time scale a_c = gamma0^2 / (4 gamma2), also the onset value of a

    @property
    def epsilon(self) -> float:
        """Distance from onset, 1 - A."""
        return 1.0 - self.A


@dataclass(frozen=True)
class GSHParameters:
    r"""Immutable set of GSH coefficients (units: film thickness h = 1).

    Three ways to build one:

    * directly from the coefficients, ``GSHParameters(gamma0=..., a=..., c=...)``, as the
      paper's figure captions quote them;
    * :meth:`from_dimensionless` from :math:`\eta, \nu, \kappa, \Sigma_e, c_1`;
    * :meth:`from_physical` from moduli, Poisson ratio, thickness and radius.

    Args:
        gamma0: :math:`\gamma_0`, coefficient of :math:`\Delta u`; must be < 0
            (compressive film stress selects a finite wavelength).
        a: :math:`a`, linear substrate and stress term.
        c: :math:`c`, cubic stretching term; must be > 0 so that amplitudes saturate.
        b: :math:`b`, quadratic symmetry-breaking term (curvature).
        Gamma1: :math:`\Gamma_1`, quadratic gradient nonlinearity (curvature).
        Gamma2: :math:`\Gamma_2`, cubic gradient nonlinearity (curvature); must be >= 0.
        gamma2: :math:`\gamma_2`, bending stiffness (1/12 for a Kirchhoff plate).
        radius: sphere radius R/h, or None for a planar film.

    The fields ``eta, nu, kappa, sigma_e, c1`` (and the moduli, when given) are set by
    the two factory methods and are None for directly given coefficients.
    """

    gamma0: float
    a: float
    c: float
    b: float = 0.0
    Gamma1: float = 0.0
    Gamma2: float = 0.0
    gamma2: float = 1.0 / 12.0
    radius: float | None = None
    eta: float | None = None
    nu: float | None = None
    kappa: float | None = None
    sigma_e: float | None = None
    c1: float | None = None
    E_film: float | None = field(default=None, repr=False)
    E_substrate: float | None = field(default=None, repr=False)
    thickness: float | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "gamma0", _check_range("gamma0", self.gamma0, hi=0.0))
        set_(self, "gamma2", _check_range("gamma2", self.gamma2, lo=0.0))
        set_(self, "a", _check_real("a", self.a, "finite"))
        set_(self, "b", _check_real("b", self.b, "finite"))
        set_(self, "c", _check_range("c", self.c, lo=0.0))
        set_(self, "Gamma1", _check_real("Gamma1", self.Gamma1, "finite"))
        set_(self, "Gamma2", _check_range("Gamma2", self.Gamma2, lo=0.0, lo_open=False))
        if self.radius is not None:
            set_(self, "radius", _check_range("radius", self.radius, lo=1.0))
            if self.kappa is None:
                set_(self, "kappa", 1.0 / self.radius)

    # ------------------------------------------------------------------ factories
    @classmethod
    def from_dimensionless(
        cls,
        *,
        eta: float,
        nu: float = 0.5,
        kappa: float | None = None,
        sigma_e: float = 0.0,
        c1: float = C1_DEFAULT,
        R_over_h: float | None = None,
    ) -> GSHParameters:
        r"""Coefficients of Table 1 from dimensionless material and geometry.

        Args:
            eta: :math:`\eta = 3E_s/E_f`, 1e-6 <= eta < 3 (E_s < E_f); a warning above
                :data:`ETA_WARN`.
            nu: Poisson ratio of film and substrate, -1 < nu <= 0.5.
            kappa: curvature :math:`h/R`, 0 (planar, the default) or 1e-12 <= kappa < 1.
            R_over_h: the curvature as radius over thickness (> 1), instead of kappa.
            sigma_e: excess stress :math:`\Sigma_e = \sigma/\sigma_c - 1`,
                -1 <= sigma_e <= 1e6.
            c1: cubic stretching fit constant, 1e-6 <= c1 <= 10.
        """
        eta = _check_range("eta", eta, lo=ETA_MIN, hi=3.0, lo_open=False)
        nu = _check_range("nu", nu, lo=-1.0, hi=0.5, hi_open=False)
        if R_over_h is not None:
            if kappa is not None:
                raise ValueError("give the curvature once: kappa or R_over_h, not both")
            kappa = 1.0 / _check_range("R_over_h", R_over_h, lo=1.0)
        kappa = _check_range(
            "kappa", 0.0 if kappa is None else kappa, lo=0.0, hi=1.0, lo_open=False
        )
        if 0.0 < kappa < KAPPA_MIN:
            raise ValueError(
                f"kappa = {kappa!r} is out of range (allowed: kappa = 0 for a planar film "
                f"or {KAPPA_MIN:g} <= kappa < 1)"
            )
        sigma_e = _check_range(
            "sigma_e", sigma_e, lo=-1.0, hi=SIGMA_E_MAX, lo_open=False, hi_open=False
        )
        c1 = _check_range("c1", c1, lo=C1_MIN, hi=C1_MAX, lo_open=False, hi_open=False)
        if eta > ETA_WARN:
            warnings.warn(
                f"eta = 3 E_s/E_f = {eta:.3g} > {ETA_WARN:g}: the substrate is not much "
                "softer than the film, the stiff-film expansion is unreliable",
                StiffnessRatioWarning,
                stacklevel=2,
            )
        co = curvature_coefficients(eta, nu, sigma_e, c1, kappa * kappa)
        params = cls(
            gamma0=float(co["gamma0"]),
            a=float(co["a"]),
            c=float(co["c"]),
            b=3.0 * (1.0 + nu) * kappa**3,
            Gamma1=0.5 * (1.0 + nu) * kappa,
            Gamma2=float(co["Gamma2"]),
            gamma2=1.0 / 12.0,
            radius=None if kappa == 0 else 1.0 / kappa,
            eta=eta,
            nu=nu,
            kappa=kappa,
            sigma_e=sigma_e,
            c1=c1,
        )
        params._warn_validity(stacklevel=3)
        return params

    @classmethod
    def from_physical(
        cls,
        *,
        E_film: float,
        E_substrate: float,
        nu: float = 0.5,
        thickness: float,
        radius: float | None = None,
        sigma_e: float = 0.0,
        c1: float = C1_DEFAULT,
    ) -> GSHParameters:
        """Coefficients from moduli and lengths in any consistent units.

        Args:
            E_film: Young modulus of the film, > 0.
            E_substrate: Young modulus of the substrate, 0 < E_substrate < E_film.
            nu: Poisson ratio, -1 < nu <= 0.5.
            thickness: film thickness h, > 0.
            radius: substrate radius R > thickness, or None for a planar film.
            sigma_e: excess stress, >= -1.
            c1: cubic stretching fit constant, > 0.
        """
        E_f = _check_range("E_film", E_film, lo=0.0)
        E_s = _check_range("E_substrate", E_substrate, lo=0.0)
        if E_s >= E_f:
            raise ValueError(
                f"E_substrate = {E_substrate!r} must be smaller than E_film = {E_film!r} "
                "(allowed: 0 < E_substrate < E_film; the theory is for a stiff film)"
            )
        h = _check_range("thickness", thickness, lo=0.0)
        kappa = 0.0 if radius is None else _curvature_ratio(radius, h, planar_hint=True)
        params = cls.from_dimensionless(
            eta=3.0 * E_s / E_f, nu=nu, kappa=kappa, sigma_e=sigma_e, c1=c1
        )
        return dataclasses.replace(params, E_film=E_f, E_substrate=E_s, thickness=h)

    @classmethod
    def from_coefficients(
        cls,
        *,
        gamma0: float,
        a: float,
        c: float,
        radius: float | None = None,
        nu: float = 0.5,
        b: float | None = None,
        Gamma1: float | None = None,
        Gamma2: float | None = None,
        gamma2: float = 1.0 / 12.0,
    ) -> GSHParameters:
        """Raw (gamma0, a, c) as the paper's captions give them, curvature terms filled in.

        The figure captions (Fig. 1a-c, S1) quote gamma0, a and c only; on a sphere of
        radius R/h the symmetry-breaking terms then take their Table 1 values
        b = 3(1+nu) kappa^3, Gamma1 = (1+nu) kappa/2, Gamma2 = (1+nu) kappa^2/2 with
        kappa = 1/radius. Any of b, Gamma1, Gamma2 given explicitly wins; a planar
        scene (radius None) has them 0 unless given.
        """
        nu = _check_range("nu", nu, lo=-1.0, hi=0.5, hi_open=False)
        if radius is None:
            kappa = 0.0
        else:
            kappa = 1.0 / _check_range("radius", radius, lo=1.0)
        return cls(
            gamma0=gamma0,
            a=a,
            c=c,
            b=3.0 * (1.0 + nu) * kappa**3 if b is None else b,
            Gamma1=0.5 * (1.0 + nu) * kappa if Gamma1 is None else Gamma1,
            Gamma2=0.5 * (1.0 + nu) * kappa**2 if Gamma2 is None else Gamma2,
            gamma2=gamma2,
            radius=radius,
            nu=nu,
        )

    def with_sigma_e(self, sigma_e: float) -> GSHParameters:
        """The same scene at another excess stress (needs the dimensionless inputs)."""
        if self.eta is None:
            raise ValueError(
                "with_sigma_e needs parameters built from material constants "
                "(from_dimensionless or from_physical); these were given as coefficients"
            )
        new = GSHParameters.from_dimensionless(
            eta=self.eta, nu=self.nu, kappa=self.kappa, sigma_e=sigma_e, c1=self.c1
        )
        return dataclasses.replace(
            new, E_film=self.E_film, E_substrate=self.E_substrate, thickness=self.thickness
        )

    def with_kappa(self, kappa: float) -> GSHParameters:
        """The same material on a sphere of curvature kappa = h/R (0: planar); needs the
        dimensionless inputs."""
        if self.eta is None:
            raise ValueError(
                "with_kappa needs parameters built from material constants "
                "(from_dimensionless or from_physical); these were given as coefficients"
            )
        new = GSHParameters.from_dimensionless(
            eta=self.eta, nu=self.nu, kappa=kappa, sigma_e=self.sigma_e, c1=self.c1
        )
        return dataclasses.replace(
            new, E_film=self.E_film, E_substrate=self.E_substrate, thickness=self.thickness
        )

    # ------------------------------------------------------------------ derived
    @property
    def k_c(self) -> float:
        r"""Most unstable planar wavenumber :math:`k_c = \sqrt{|\gamma_0| / (2\gamma_2)}`."""
        return math.sqrt(abs(self.gamma0) / (2.0 * self.gamma2))

    @property
    def wavelength(self) -> float:
        r"""Planar wrinkle wavelength :math:`2\pi/k_c` (= :math:`2\pi\eta^{-1/3}` at
        kappa = 0)."""
        return 2.0 * math.pi / self.k_c

    @property
    def a_c(self) -> float:
        r"""Value of :math:`a` at the planar onset, :math:`\gamma_0^2/(4\gamma_2)`."""
        return self.gamma0**2 / (4.0 * self.gamma2)

    @property
    def normal_form(self) -> NormalForm:
        """Rescaled Swift-Hohenberg normal form (A, B, u_star); see the module doc."""
        k2 = self.k_c**2
        a_c = self.a_c
        c_eff = self.c + 0.5 * self.Gamma2 * k2
        u_star = abs(self.gamma0) / (2.0 * math.sqrt(self.gamma2 * c_eff))
        B = (self.b + self.Gamma1 * k2) * u_star / a_c
        return NormalForm(A=self.a / a_c, B=B, u_star=u_star, a_c=a_c)

    @property
    def a2_tilde(self) -> float | None:
        r"""Stress coupling :math:`\tilde a_2 = \partial a / \partial \Sigma_e`."""
        if self.eta is None:
            return None
        e43 = self.eta ** (4.0 / 3.0)
        return -e43 * (self.c + 3.0 * abs(self.gamma0) * self.Gamma2) / (48.0 * self.gamma0**2)

    @property
    def validity(self) -> float | None:
        r"""Size of the curvature correction, :math:`12(1+\nu)\kappa^2\eta^{-4/3}`.

        Relative curvature correction of the critical strain (SI Eq. 58). The truncated
        coefficients are reliable while it is small; None without eta and nu.
        """
        if self.eta is None or self.nu is None or self.kappa is None:
            return None
        return 12.0 * (1.0 + self.nu) * self.kappa**2 * self.eta ** (-4.0 / 3.0)

    @property
    def validity_ok(self) -> bool | None:
        """Whether :attr:`validity` is below :data:`VALIDITY_WARN` (None if unknown)."""
        v = self.validity
        return None if v is None else v <= VALIDITY_WARN

    @property
    def gamma0_onset_corrected(self) -> float | None:
        r"""Curvature-corrected onset value of :math:`\gamma_0` (SI Eq. 57).

        :math:`\kappa^2/3 - \sqrt{\eta^{4/3} + 24(1+\nu)\kappa^2}/6`, which Table 1
        truncates at order :math:`\kappa^2`.
        """
        if self.eta is None or self.nu is None or self.kappa is None:
            return None
        k2 = self.kappa**2
        return k2 / 3.0 - math.sqrt(self.eta ** (4.0 / 3.0) + 24.0 * (1.0 + self.nu) * k2) / 6.0

    @property
    def critical_stress(self) -> float | None:
        r"""Critical film stress :math:`\sigma_c = -E_f\eta^{2/3}/(4(1-\nu^2))` (SI Eq. 53).

        In the units of the moduli, negative for compression; None without moduli.
        """
        if self.E_film is None or self.eta is None or self.nu is None:
            return None
        return -self.E_film * self.eta ** (2.0 / 3.0) / (4.0 * (1.0 - self.nu**2))

    @property
    def film_stress(self) -> float | None:
        """Film stress sigma = sigma_c (1 + Sigma_e) in the units of the moduli."""
        sc = self.critical_stress
        return None if sc is None or self.sigma_e is None else sc * (1.0 + self.sigma_e)

    @property
    def phase(self) -> str:
        """Predicted phase: 'flat', 'hexagonal', 'bistable' or 'labyrinth'.

        From the leading-order criteria of main-text Eq. 3 when the scene was built from
        material constants; for raw coefficients, which carry no Sigma_e or c1 for Eq. 3,
        from the normal-form criteria (SI Eq. 75) on A and B instead
        (:attr:`phase_method` says which). In the subcritical window
        -kappa^2/(20 c1^2) < Sigma_e <= 0 the flat film and hexagons are both stable;
        the label is then 'flat', the state reached from a flat start
        (see :func:`gsh_pypde.theory.stable_patterns`). Outside the range of the
        weakly nonlinear theory (:attr:`regime`) the prediction is not reliable.
        """
        if self.sigma_e is None or self.kappa is None or self.c1 is None:
            return self.phase_normal_form
        return theory.phase_eq3(self.sigma_e, self.kappa, self.c1)

    @property
    def phase_method(self) -> str:
        """Which criteria :attr:`phase` uses: 'Eq. 3' or 'normal form (SI Eq. 75)'."""
        if self.sigma_e is None or self.kappa is None or self.c1 is None:
            return "normal form (SI Eq. 75)"
        return "Eq. 3"

    @property
    def regime(self) -> tuple[str, ...]:
        """Why the closed-form predictions do not hold for this scene (empty: they do):
        the sentences of :attr:`regime_notes`."""
        return tuple(message for _, message in self.regime_notes)

    @property
    def regime_notes(self) -> tuple[tuple[str, str], ...]:
        r"""The regime check, one ``(key, sentence)`` per reason (empty: in range).

        The one check every command and the explorer use: :math:`a \le 0`
        (``"uniform_unstable"``: the uniform mode is unstable too, :math:`1 - A \ge 1`:
        SI Eq. 75, Eq. 3 and Eq. 4 no longer apply); :math:`1 - A >`
        :data:`EPSILON_WARN` (``"far_from_onset"``: the weakly nonlinear expansion is
        qualitative at best); :attr:`validity` > :data:`VALIDITY_WARN`
        (``"curvature_expansion"``: the truncated curvature expansion of Table 1 is
        unreliable); :math:`\eta >` :data:`ETA_WARN` (``"stiffness_ratio"``: the
        substrate is not much softer than the film).
        """
        notes = []
        eps = 1.0 - self.normal_form.A
        if self.a <= 0:
            notes.append((
                "uniform_unstable",
                f"a = {self.a:.3g} <= 0: the uniform mode is unstable too (1 - A = "
                f"{eps:.3g} >= 1), so SI Eq. 75, Eq. 3 and Eq. 4 do not apply",
            ))  # fmt: skip
        elif eps > EPSILON_WARN:
            notes.append((
                "far_from_onset",
                f"1 - A = {eps:.3g} > {EPSILON_WARN:g}: far from onset, the weakly "
                "nonlinear predictions are qualitative at best",
            ))  # fmt: skip
        v = self.validity
        if v is not None and v > VALIDITY_WARN:
            notes.append((
                "curvature_expansion",
                f"12(1+nu) kappa^2 eta^(-4/3) = {v:.3g} > {VALIDITY_WARN:g}: the truncated "
                "curvature expansion of Table 1 is unreliable",
            ))  # fmt: skip
        if self.eta is not None and self.eta > ETA_WARN:
            notes.append((
                "stiffness_ratio",
                f"eta = 3 E_s/E_f = {self.eta:.3g} > {ETA_WARN:g}: the substrate is not much "
                "softer than the film; the stiff-film expansion is unreliable",
            ))  # fmt: skip
        return tuple(notes)

    @property
    def phase_normal_form(self) -> str:
        """Predicted phase from the normal-form criteria (SI Eq. 75) on A and B."""
        nf = self.normal_form
        return theory.phase_from_normal_form(nf.A, nf.B)

    # ------------------------------------------------------------------ output
    def _warn_validity(self, stacklevel: int = 2) -> None:
        v = self.validity
        if v is not None and v > VALIDITY_WARN:
            warnings.warn(
                f"curvature correction 12(1+nu) kappa^2 eta^(-4/3) = {v:.3g} exceeds "
                f"{VALIDITY_WARN:g}: the truncated Table 1 coefficients are unreliable "
                "(use a larger R/h or a stiffer substrate)",
                CurvatureExpansionWarning,
                stacklevel=stacklevel,
            )

    def to_dict(self) -> dict[str, Any]:
        """All inputs and derived quantities as a flat, JSON-ready dictionary."""
        nf = self.normal_form
        out: dict[str, Any] = {
            "gamma0": self.gamma0,
            "gamma2": self.gamma2,
            "a": self.a,
            "b": self.b,
            "c": self.c,
            "Gamma1": self.Gamma1,
            "Gamma2": self.Gamma2,
            "radius": self.radius,
            "eta": self.eta,
            "nu": self.nu,
            "kappa": self.kappa,
            "sigma_e": self.sigma_e,
            "c1": self.c1,
            "E_film": self.E_film,
            "E_substrate": self.E_substrate,
            "thickness": self.thickness,
            "k_c": self.k_c,
            "wavelength": self.wavelength,
            "A": nf.A,
            "B": nf.B,
            "u_star": nf.u_star,
            "a2_tilde": self.a2_tilde,
            "phase": self.phase,
            "phase_method": self.phase_method,
            "phase_normal_form": self.phase_normal_form,
            "regime": list(self.regime),
            "critical_stress": self.critical_stress,
            "gamma0_onset_corrected": self.gamma0_onset_corrected,
            "validity": self.validity,
            "validity_ok": self.validity_ok,
        }
        return out

    def coefficients(self) -> dict[str, float]:
        """The seven coefficients of the GSH equation (enough to rebuild the model)."""
        return {
            k: getattr(self, k) for k in ("gamma0", "gamma2", "a", "b", "c", "Gamma1", "Gamma2")
        }


#: The built-in default scene: the paper's Fig. 4 sphere (R/h = 40, eta = 0.328,
#: nu = 0.5) at an excess stress inside the hexagonal phase.
DEFAULT_SCENE: dict[str, float] = {
    "eta": 0.328,
    "nu": 0.5,
    "R_over_h": 40.0,
    "sigma_e": 1.0,
    "c1": C1_DEFAULT,
}

#: Keys understood by :func:`params_from_scene`.
SCENE_KEYS = (
    "eta",
    "E_film",
    "E_substrate",
    "nu",
    "kappa",
    "R_over_h",
    "radius",
    "thickness",
    "sigma_e",
    "c1",
    "gamma0",
    "gamma2",
    "a",
    "b",
    "c",
    "Gamma1",
    "Gamma2",
)

_COEFF_KEYS = ("gamma0", "gamma2", "a", "b", "c", "Gamma1", "Gamma2")


def _curvature_ratio(radius: float, thickness: float, *, planar_hint: bool = False) -> float:
    """kappa = thickness / radius for a checked radius > thickness (same units)."""
    extra = ", or None for a planar film" if planar_hint else ""
    R = _check_real("radius", radius, f"allowed: radius > thickness{extra}")
    if R <= thickness:
        raise ValueError(
            f"radius = {radius!r} is out of range "
            f"(allowed: radius > thickness = {thickness!r}{extra})"
        )
    return thickness / R


def _scene_kappa(scene: dict[str, Any]) -> float | None:
    """h / R of a scene (None: planar), from kappa, R_over_h or radius and thickness."""
    curv = [k for k in ("kappa", "R_over_h", "radius") if k in scene]
    if len(curv) > 1:
        raise ValueError(
            f"give the curvature once: kappa, R_over_h or radius+thickness (got {curv})"
        )
    radius_phys = scene.get("radius")
    thickness = scene.get("thickness")
    if radius_phys is not None and thickness is None:
        raise ValueError("radius needs thickness (same units) to give R/h")
    kappa: float | None = None
    if "kappa" in scene:
        kappa = _check_range("kappa", scene["kappa"], lo=0.0, hi=1.0, lo_open=False)
    elif "R_over_h" in scene:
        kappa = 1.0 / _check_range("R_over_h", scene["R_over_h"], lo=1.0)
    elif radius_phys is not None:
        kappa = _curvature_ratio(radius_phys, _check_range("thickness", thickness, lo=0.0))

    return kappa


def _from_moduli(
    scene: dict[str, Any], kappa: float | None, *, nu: float, sigma_e: float, c1: float
) -> GSHParameters:
    """The parameters of a scene given by the two moduli (and, optionally, h)."""
    thickness = scene.get("thickness")
    if "E_film" not in scene or "E_substrate" not in scene:
        raise ValueError("E_film and E_substrate must be given together")
    E_f = _check_range("E_film", scene["E_film"], lo=0.0)
    E_s = _check_range("E_substrate", scene["E_substrate"], lo=0.0)
    if E_s >= E_f:
        raise ValueError(
            f"E_substrate = {scene['E_substrate']!r} must be smaller than E_film = "
            f"{scene['E_film']!r} (allowed: 0 < E_substrate < E_film)"
        )
    params = GSHParameters.from_dimensionless(
        eta=3.0 * E_s / E_f, nu=nu, kappa=kappa or 0.0, sigma_e=sigma_e, c1=c1
    )
    h = None if thickness is None else _check_range("thickness", thickness, lo=0.0)
    return dataclasses.replace(params, E_film=E_f, E_substrate=E_s, thickness=h)


def params_from_scene(scene: dict[str, Any] | None = None) -> GSHParameters:
    """Build :class:`GSHParameters` from a flat scene description.

    The scene gives either material constants or raw coefficients:

    * material: ``eta`` or (``E_film`` and ``E_substrate``); ``nu``; the curvature as
      one of ``kappa``, ``R_over_h`` or (``radius`` and ``thickness``, same units),
      none of them for a planar film; ``sigma_e``; ``c1``;
    * coefficients: ``gamma0``, ``a``, ``c`` and optionally ``b``, ``Gamma1``,
      ``Gamma2``, ``gamma2``, with ``R_over_h`` (or ``kappa``) for a sphere; missing
      curvature terms take their Table 1 values from kappa and ``nu``
      (see :meth:`GSHParameters.from_coefficients`).

    Missing material keys take their value from :data:`DEFAULT_SCENE` only when the
    scene is empty (or None). Conflicting or unknown keys raise ValueError.
    """
    scene = dict(DEFAULT_SCENE if not scene else scene)
    scene = {k: v for k, v in scene.items() if v is not None}
    unknown = sorted(set(scene) - set(SCENE_KEYS))
    if unknown:
        raise ValueError(
            f"unknown scene key(s) {', '.join(unknown)} (allowed: {', '.join(SCENE_KEYS)})"
        )

    kappa = _scene_kappa(scene)
    coeffs = {k: scene[k] for k in _COEFF_KEYS if k in scene}
    material = [k for k in ("eta", "E_film", "E_substrate", "sigma_e", "c1") if k in scene]
    if coeffs:
        if material:
            raise ValueError(
                f"give either raw coefficients ({', '.join(coeffs)}) or material "
                f"constants ({', '.join(material)}), not both"
            )
        missing = [k for k in ("gamma0", "a", "c") if k not in coeffs]
        if missing:
            raise ValueError(f"raw coefficients need {', '.join(missing)} as well")
        radius = None if not kappa else 1.0 / kappa
        return GSHParameters.from_coefficients(**coeffs, radius=radius, nu=scene.get("nu", 0.5))

    if "eta" in scene and ("E_film" in scene or "E_substrate" in scene):
        raise ValueError("give eta or E_film+E_substrate, not both")
    nu = scene.get("nu", 0.5)
    sigma_e = scene.get("sigma_e", 0.0)
    c1 = scene.get("c1", C1_DEFAULT)
    if "E_film" in scene or "E_substrate" in scene:
        return _from_moduli(scene, kappa, nu=nu, sigma_e=sigma_e, c1=c1)
    if "eta" not in scene:
        raise ValueError("the scene needs eta (or E_film and E_substrate) or raw coefficients")
    return GSHParameters.from_dimensionless(
        eta=scene["eta"], nu=nu, kappa=kappa or 0.0, sigma_e=sigma_e, c1=c1
    )
