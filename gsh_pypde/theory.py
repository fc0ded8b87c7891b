r"""Analytic predictions of the GSH theory: phases, thresholds, amplitudes, hysteresis.

Everything here is closed-form and cheap. Two levels of approximation are offered:

* **Leading order in the curvature** :math:`\kappa = h/R` (main-text Eq. 3, 4 and SI
  Eq. 81-82): boundaries :math:`\Sigma_e = -\kappa^2/(20c_1^2),\ \kappa^2/c_1^2,\
  4\kappa^2/c_1^2` and :math:`Bu_* \simeq 3\kappa/(4c_1)`.
* **Normal form** (SI Eq. 75): the criteria on the rescaled coefficients (A, B) of
  :class:`gsh_pypde.parameters.NormalForm`, evaluated with the full Table 1 coefficients.
  With :math:`\varepsilon = 1 - A`:

  ========================  ===============================================
  flat (unwrinkled)         :math:`\varepsilon \le 0`
  hexagons only             :math:`-B^2/15 < \varepsilon < 4B^2/3`
  bistable                  :math:`4B^2/3 < \varepsilon < 16B^2/3`
  labyrinths only           :math:`16B^2/3 < \varepsilon`
  ========================  ===============================================

  Hexagons exist (and are stable) from the saddle node :math:`\varepsilon = -B^2/15`
  up to :math:`16B^2/3`; stripes (labyrinths) are stable above :math:`4B^2/3`; the flat
  film is stable for :math:`\varepsilon < 0`. The two overlaps are the hysteresis loops.

Amplitudes (units of h): hexagons :math:`u_H = \mathcal{A}[\cos k_c x +
2\cos(k_c x/2)\cos(\sqrt3 k_c y/2)]` with :math:`\mathcal A<0` (inward dimples, min
:math:`3\mathcal A`, max :math:`-3\mathcal A/2`), so
:math:`U_H = \max u_H - \min u_H = \tfrac{9}{2}|\mathcal A|` and (Eq. 4)

.. math:: U_H = \tfrac35\left[Bu_* + \sqrt{(Bu_*)^2 + 45\Sigma_e/4}\right],

labyrinths (locally stripes) :math:`U_L = 2\sqrt{\Sigma_e}` (SI Eq. 80).

**The full GSH's resonant coupling** (:func:`resonant_normal_form`): SI Eq. 75 with the
coupling the hexagon triad actually sees, :math:`b + \tfrac32\Gamma_1 k_c^2` and
:math:`c + \tfrac23\Gamma_2 k_c^2`, the amplitudes it gives
(:func:`resonant_amplitudes`), and all three closed forms side by side as thresholds in
:math:`\Sigma_e` (:func:`closed_form_thresholds`), the references of the continuation
(:mod:`gsh_pypde.workflows.continuation`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .constants import C1_DEFAULT, C1_MAX, C1_MIN
from .tools.validation import check_array
from .tools.validation import check_range as _check_range
from .tools.validation import check_real as _check_real

if TYPE_CHECKING:
    from .parameters import GSHParameters

__all__ = [
    "closed_form_thresholds",
    "resonant_amplitudes",
    "resonant_coupling",
    "resonant_normal_form",
    "planar_wavelength",
    "boundaries_eq3",
    "phase_eq3",
    "phase_from_normal_form",
    "stable_patterns",
    "boundaries_normal_form",
    "Bu_star_leading",
    "hexagon_existence_threshold",
    "hexagon_amplitude",
    "U_hexagon",
    "U_labyrinth",
    "stripe_amplitude_planar",
    "hexagon_amplitude_planar",
    "hysteresis_width",
    "hysteresis_height",
    "hysteresis_loops",
]

# Normal-form thresholds on epsilon / B^2 (SI Eq. 75)
_HEX_EXIST = -1.0 / 15.0
_STRIPES_STABLE = 4.0 / 3.0
_HEX_UNSTABLE = 16.0 / 3.0


def _out(a: np.ndarray):
    return float(a) if a.ndim == 0 else a


# ---------------------------------------------------------------------- wavelength
def planar_wavelength(eta):
    r"""Planar wrinkle wavelength in units of h, :math:`\lambda = 2\pi\eta^{-1/3}`."""
    e = check_array("eta", eta, lo=0.0, lo_open=True)
    return _out(2.0 * np.pi * e ** (-1.0 / 3.0))


# ---------------------------------------------------------------------- phases, Eq. 3
def boundaries_eq3(kappa, c1: float = C1_DEFAULT) -> dict[str, float | np.ndarray]:
    r"""Leading-order phase boundaries in :math:`\Sigma_e` (main-text Eq. 3).

    Returns a dict with ``hexagon_onset`` :math:`-\kappa^2/(20c_1^2)` (lowest stress at
    which hexagons survive), ``hexagon_bistable`` :math:`\kappa^2/c_1^2` and
    ``bistable_labyrinth`` :math:`4\kappa^2/c_1^2`; ``flat`` is 0.
    """
    k = check_array("kappa", kappa, lo=0.0)
    c1 = _check_range("c1", c1, lo=C1_MIN, hi=C1_MAX, lo_open=False, hi_open=False)
    r = k**2 / c1**2
    return {
        "hexagon_onset": _out(-r / 20.0),
        "flat": _out(np.zeros_like(r)),
        "hexagon_bistable": _out(r),
        "bistable_labyrinth": _out(4.0 * r),
    }


def phase_eq3(sigma_e: float, kappa: float, c1: float = C1_DEFAULT) -> str:
    """Phase label from the leading-order criteria (Eq. 3) for one scene.

    'flat' for Sigma_e <= 0 (hexagons, once formed, survive down to -kappa^2/(20 c1^2):
    see :func:`stable_patterns`), then 'hexagonal', 'bistable', 'labyrinth'.
    """
    s = _check_real("sigma_e", sigma_e, "finite")
    b = boundaries_eq3(kappa, c1)
    if s <= 0.0:
        return "flat"
    if s < b["hexagon_bistable"]:
        return "hexagonal"
    if s < b["bistable_labyrinth"]:
        return "bistable"
    return "labyrinth"


# ---------------------------------------------------------------------- phases, SI Eq. 75
def stable_patterns(A: float, B: float) -> tuple[str, ...]:
    """Patterns that are linearly stable for normal-form coefficients (A, B), SI Eq. 75.

    A subset of ('flat', 'hexagonal', 'labyrinth'); two entries mean hysteresis.
    """
    A = _check_real("A", A, "finite")
    B = _check_real("B", B, "finite")
    eps = 1.0 - A
    b2 = B * B
    out = []
    if eps <= 0.0:
        out.append("flat")
    if _HEX_EXIST * b2 < eps < _HEX_UNSTABLE * b2:
        out.append("hexagonal")
    if eps > _STRIPES_STABLE * b2 and eps > 0.0:
        out.append("labyrinth")
    return tuple(out)


def phase_from_normal_form(A: float, B: float) -> str:
    """Phase label from the normal-form criteria (SI Eq. 75).

    'flat' for 1 - A <= 0, 'hexagonal' for 1 - A < 4B^2/3, 'bistable' up to 16B^2/3,
    'labyrinth' beyond. (For B = 0 the planar film goes straight to labyrinths.)
    """
    A = _check_real("A", A, "finite")
    B = _check_real("B", B, "finite")
    eps = 1.0 - A
    b2 = B * B
    if eps <= 0.0:
        return "flat"
    if eps < _STRIPES_STABLE * b2:
        return "hexagonal"
    if eps < _HEX_UNSTABLE * b2:
        return "bistable"
    return "labyrinth"


def boundaries_normal_form(params: GSHParameters) -> dict[str, float]:
    r"""Phase boundaries in :math:`\Sigma_e` from SI Eq. 75 with the full coefficients.

    A is linear in :math:`\Sigma_e` (:math:`A = A_0 + \tilde a_2\Sigma_e/a_c`) and B does
    not depend on it, so each criterion :math:`1 - A = mB^2` gives one
    :math:`\Sigma_e`. Returns the same keys as :func:`boundaries_eq3`; ``flat`` is where
    A = 1, which differs from 0 by the truncation error of Table 1 (order
    :attr:`~gsh_pypde.parameters.GSHParameters.validity` squared).
    Needs parameters built from material constants.
    """
    if params.a2_tilde is None:
        raise ValueError(
            "boundaries_normal_form needs parameters built from material constants "
            "(from_dimensionless or from_physical)"
        )
    nf = params.normal_form
    slope = params.a2_tilde / nf.a_c  # dA / dSigma_e  (< 0)
    A0 = nf.A - slope * params.sigma_e
    b2 = nf.B**2

    def sigma_at(m: float) -> float:
        return (1.0 - A0 - m * b2) / slope

    return {
        "hexagon_onset": sigma_at(_HEX_EXIST),
        "flat": sigma_at(0.0),
        "hexagon_bistable": sigma_at(_STRIPES_STABLE),
        "bistable_labyrinth": sigma_at(_HEX_UNSTABLE),
    }


# ---------------------------------------------------------------------- amplitudes
def Bu_star_leading(kappa, c1: float = C1_DEFAULT):
    r"""Leading-order symmetry-breaking strength :math:`Bu_* \simeq 3\kappa/(4c_1)` (SI Eq. 81)."""
    k = check_array("kappa", kappa, lo=0.0)
    c1 = _check_range("c1", c1, lo=C1_MIN, hi=C1_MAX, lo_open=False, hi_open=False)
    return _out(0.75 * k / c1)


def hexagon_existence_threshold(Bu_star):
    r"""Lowest :math:`\Sigma_e` with a hexagon solution, :math:`-4(Bu_*)^2/45`."""
    b = check_array("Bu_star", Bu_star)
    return _out(-4.0 * b**2 / 45.0)


def hexagon_amplitude(sigma_e, Bu_star, *, branch: str = "stable"):
    r"""Hexagon mode amplitude :math:`|\mathcal A|` (SI Eq. 78), in units of h.

    :math:`|\mathcal A| = \tfrac{2}{15}[Bu_* \pm \sqrt{(Bu_*)^2 + 45\Sigma_e/4}]`; the
    '+' root is the stable branch, the '-' root (``branch="unstable"``, only for
    :math:`Bu_* > 0` and :math:`\Sigma_e < 0`) the unstable one. Raises ValueError for
    :math:`\Sigma_e` below :func:`hexagon_existence_threshold`.
    """
    s = check_array("sigma_e", sigma_e)
    b = check_array("Bu_star", Bu_star, lo=0.0)
    disc = b**2 + 45.0 * s / 4.0
    # the saddle node itself may come out a few ulp negative
    tol = 1e-12 * (b**2 + 45.0 * np.abs(s) / 4.0)
    if np.any(disc < -tol):
        raise ValueError(
            f"sigma_e = {np.min(s):.6g}: no hexagon solution below the saddle node "
            f"sigma_e = -4 (B u*)^2 / 45 = {np.max(-4.0 * b**2 / 45.0):.6g}"
        )
    root = np.sqrt(np.maximum(disc, 0.0))
    if branch == "stable":
        amp = b + root
    elif branch == "unstable":
        if np.any(s > 0):
            raise ValueError("the unstable hexagon branch exists only for sigma_e <= 0")
        amp = b - root
    else:
        raise ValueError(f"branch must be 'stable' or 'unstable', got {branch!r}")
    return _out(2.0 / 15.0 * amp)


def U_hexagon(sigma_e, Bu_star, *, branch: str = "stable"):
    r"""Peak-to-peak hexagon amplitude :math:`U_H = \tfrac92|\mathcal A|` (main-text Eq. 4)."""
    return _out(4.5 * np.asarray(hexagon_amplitude(sigma_e, Bu_star, branch=branch)))


def U_labyrinth(sigma_e):
    r"""Peak-to-peak labyrinth (stripe) amplitude :math:`U_L = 2\sqrt{\Sigma_e}` (SI Eq. 80)."""
    s = check_array("sigma_e", sigma_e, lo=0.0)
    return _out(2.0 * np.sqrt(s))


def stripe_amplitude_planar(sigma_e):
    r"""Classical planar stripe amplitude :math:`\mathcal A_{el} = \sqrt{\Sigma_e}` (SI Eq. 67)."""
    s = check_array("sigma_e", sigma_e, lo=0.0)
    return _out(np.sqrt(s))


def hexagon_amplitude_planar(sigma_e, nu: float):
    r"""Classical planar hexagon amplitude (SI Eq. 73).

    :math:`\mathcal A_{el} = 2\sqrt{\Sigma_e}/\sqrt{11 + 6\nu - 5\nu^2}`.
    """
    s = check_array("sigma_e", sigma_e, lo=0.0)
    nu = _check_range("nu", nu, lo=-1.0, hi=0.5, hi_open=False)
    return _out(2.0 * np.sqrt(s) / math.sqrt(11.0 + 6.0 * nu - 5.0 * nu**2))


# ---------------------------------------------------------------------- hysteresis
def hysteresis_width(kappa, c1: float = C1_DEFAULT):
    r"""Width of the subcritical hexagon window (SI Eq. 82).

    :math:`\delta\Sigma_e = \kappa^2/(20c_1^2)`.
    """
    return _out(-np.asarray(boundaries_eq3(kappa, c1)["hexagon_onset"]))


def hysteresis_height(kappa, c1: float = C1_DEFAULT):
    r"""Hexagon amplitude at onset :math:`\delta U_H = U_H(0) = 9\kappa/(10c_1)` (SI Eq. 82)."""
    return _out(4.5 * 2.0 / 15.0 * 2.0 * np.asarray(Bu_star_leading(kappa, c1)))


def hysteresis_loops(kappa: float, c1: float = C1_DEFAULT) -> dict[str, dict[str, float]]:
    """The two hysteresis loops (Fig. 4) at leading order in kappa.

    ``onset``: increasing stress, flat -> hexagons at Sigma_e = 0; decreasing, hexagons
    -> flat at -delta Sigma_e (amplitude jumps by delta U_H).
    ``bistable``: increasing, hexagons -> labyrinths at 4 kappa^2/c1^2; decreasing,
    labyrinths -> hexagons at kappa^2/c1^2.
    """
    b = boundaries_eq3(kappa, c1)
    return {
        "onset": {
            "up": 0.0,
            "down": float(b["hexagon_onset"]),
            "width": float(hysteresis_width(kappa, c1)),
            "height": float(hysteresis_height(kappa, c1)),
        },
        "bistable": {
            "up": float(b["bistable_labyrinth"]),
            "down": float(b["hexagon_bistable"]),
        },
    }


# ---------------------------------------------------------------------- full GSH coupling
def resonant_coupling(params: GSHParameters) -> tuple[float, float]:
    r"""The hexagon triad's quadratic and cubic coupling in the full GSH,
    :math:`\beta = b + \tfrac32\Gamma_1 k_c^2` and :math:`c' = c + \tfrac23\Gamma_2 k_c^2`
    (:func:`resonant_normal_form`); any parameters, raw coefficients included."""
    k2 = params.k_c**2
    return params.b + 1.5 * params.Gamma1 * k2, params.c + (2.0 / 3.0) * params.Gamma2 * k2


def resonant_normal_form(params: GSHParameters) -> dict[str, float]:
    r"""SI Eq. 75 with the coupling of the full GSH's three-wave resonance.

    Projecting the rate onto the modes of a hexagon triad :math:`|{\bf k}_j| = k_c`,
    :math:`{\bf k}_1 + {\bf k}_2 + {\bf k}_3 = 0`, gives the amplitude equations
    :math:`\dot A_1 = \mu A_1 - 2\beta \bar A_2 \bar A_3 - 3c'(|A_1|^2 + 2|A_2|^2 +
    2|A_3|^2) A_1` with :math:`\mu = a_c - a`, :math:`\beta = b + \tfrac32\Gamma_1 k_c^2`
    (the :math:`\Gamma_1` term projects with :math:`-3k_c^2` on the resonant product,
    not with the plane-wave average :math:`-2k_c^2`) and :math:`c' = c + \tfrac23\Gamma_2
    k_c^2` (the :math:`\Gamma_2` term resonates like the cubic one). Slaved harmonics
    (the mean, :math:`\sqrt3 k_c`, :math:`2k_c`) are left out, as in SI Eq. 75. With
    :math:`m = \beta^2/c'`: hexagons exist above :math:`\mu = -m/15` (their fold),
    stripes are stable above :math:`4m/3`, hexagons up to :math:`16m/3`. Each
    :math:`\mu` is one :math:`\Sigma_e` since :math:`a` is linear in it.

    Returns ``beta``, ``c_prime`` and the thresholds in :math:`\Sigma_e` under the keys
    of :func:`~gsh_pypde.boundaries_eq3` (``hexagon_onset`` is the fold).
    """
    if params.a2_tilde is None or params.sigma_e is None:
        raise ValueError("resonant_normal_form needs parameters built from material constants")
    beta, cp = resonant_coupling(params)
    a2 = params.a2_tilde
    a0 = params.a - a2 * params.sigma_e
    m = beta * beta / cp

    def sigma_at(mu: float) -> float:
        return (mu - params.a_c + a0) / (-a2)

    return {
        "beta": beta,
        "c_prime": cp,
        "hexagon_onset": sigma_at(-m / 15.0),
        "flat": sigma_at(0.0),
        "hexagon_bistable": sigma_at(4.0 * m / 3.0),
        "bistable_labyrinth": sigma_at(16.0 * m / 3.0),
    }


def resonant_amplitudes(params: GSHParameters, sigma_e: np.ndarray) -> dict[str, np.ndarray]:
    r"""U of hexagons (stable and unstable root) and stripes from the amplitude equations
    of :func:`resonant_normal_form`: :math:`U_H = 9|R|`, :math:`15c'R^2 - 2\beta|R| - \mu
    = 0`; :math:`U_S = 4\sqrt{\mu/(3c')}`; NaN where a branch does not exist."""
    nf = resonant_normal_form(params)
    beta, cp = nf["beta"], nf["c_prime"]
    s = np.asarray(sigma_e, dtype=float)
    mu = params.a_c - (params.a + params.a2_tilde * (s - params.sigma_e))
    disc = beta * beta + 15.0 * cp * mu
    root = np.sqrt(np.where(disc >= 0, disc, np.nan))
    lower = np.where(mu <= 0, 9.0 * (beta - root) / (15.0 * cp), np.nan)
    return {
        "hexagons": 9.0 * (beta + root) / (15.0 * cp),
        "hexagons_unstable": lower,
        "stripes": 4.0 * np.sqrt(np.where(mu >= 0, mu, np.nan) / (3.0 * cp)),
    }


def closed_form_thresholds(params: GSHParameters) -> dict[str, dict[str, float]]:
    """Eq. 3, SI Eq. 75 with the full coefficients, and with the resonant coupling, each
    as {hexagon_fold, flat, stripe_lower, hexagon_upper} in Sigma_e."""
    rename = {
        "hexagon_onset": "hexagon_fold",
        "flat": "flat",
        "hexagon_bistable": "stripe_lower",
        "bistable_labyrinth": "hexagon_upper",
    }
    out = {}
    sources = {
        "eq3": boundaries_eq3(params.kappa or 0.0, params.c1),
        "normal_form": boundaries_normal_form(params),
        "resonant": resonant_normal_form(params),
    }
    for name, b in sources.items():
        out[name] = {new: float(b[old]) for old, new in rename.items()}
    return out
