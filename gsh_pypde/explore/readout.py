r"""Theory read-out of a scene: pure functions behind the explorer's sliders.

A :class:`Scene` is what the sliders set: the material (:math:`\eta = 3E_s/E_f`,
:math:`\nu`), the curvature (:math:`R/h`, or a planar film), the excess stress
:math:`\Sigma_e` and the fit constant :math:`c_1`. :func:`compute_readout` turns it into
a :class:`Readout`: the GSH coefficients (Table 1), the wavelength, the normal form
:math:`(A, B, u_*)`, the predicted phase by main-text Eq. 3 and by the normal-form
criteria (SI Eq. 75), the Eq. 4 amplitudes, where the scene sits on the Fig. 3 diagram
and the regime warnings:

the regime check of :attr:`~gsh_pypde.parameters.GSHParameters.regime_notes`, the same
every command uses (``uniform_unstable``, ``far_from_onset``, ``curvature_expansion``,
``stiffness_ratio``).

Nothing here imports a widget library: the explorer's callbacks call these functions,
and tests call them directly.
"""

from __future__ import annotations

import html
import logging
import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

from ._core import (
    C1_DEFAULT,
    DEFAULT_SCENE,
    GSHParameters,
    theory,
)
from .mathtext import math_html, plain

__all__ = [
    "DIAGRAM_R_RANGE",
    "GLOSSARY",
    "Readout",
    "RegimeWarning",
    "Scene",
    "compute_readout",
    "diagram_region",
    "glossary_html",
    "glossary_tip",
    "readout_html",
    "readout_text",
]

_logger = logging.getLogger(__name__)

#: R/h range of the Fig. 3 diagram drawn by the explorer.
DIAGRAM_R_RANGE = (10.0, 1000.0)

#: What each symbol of the explorer means, in TeX (:mod:`~gsh_pypde.explore.mathtext`):
#: the tooltips of the controls (by scene field) and of the read-out's rows (by row
#: name), in plain text through :func:`glossary_tip`, and the explorer's glossary
#: panel, typeset. Lengths in film thickness h.
GLOSSARY = {
    "eta": r"$\eta = 3E_s/E_f$: stiffness of the substrate over that of the film "
    r"($E_s$, $E_f$: Young's moduli); a stiffer substrate gives shorter wrinkles",
    "nu": r"$\nu$: Poisson ratio of the film (0.5: incompressible)",
    "R_over_h": r"$R/h$: radius of the sphere over the film thickness; the curvature is "
    r"$\kappa = h/R$ (0 for a flat film)",
    "sigma_e": r"$\Sigma_e = \sigma/\sigma_c - 1$: excess compressive stress, how far the "
    r"film's stress is above the flat film's wrinkling threshold $\sigma_c$",
    "scene": r"the material ($\eta$, $\nu$), the curvature ($R/h$) and the stress ($\Sigma_e$)",
    "coefficients": r"the GSH equation $\partial_t u = \gamma_0\Delta u - \gamma_2\Delta^2 u "
    r"- a u - b u^2 - c u^3 + \Gamma_1[|\nabla u|^2 + 2u\Delta u] + \Gamma_2[u|\nabla u|^2 "
    r"+ u^2\Delta u]$ (Table 1; $\gamma_2 = 1/12$, the film's bending stiffness): $b$, "
    r"$\Gamma_1$ and $\Gamma_2$ come from the curvature and are 0 on a flat film",
    "wavelength": r"$\lambda = 2\pi/k_c$ with $k_c = \sqrt{|\gamma_0|/(2\gamma_2)}$: the "
    r"wrinkle spacing that grows fastest; $\lambda = 2\pi\eta^{-1/3}$ (in h) on a flat film; "
    r"$k_c R = 2\pi R/\lambda$: the number of wrinkles around a great circle",
    "normal form": r"the equation rescaled to $\partial_T\varphi = -2\Delta\varphi - "
    r"\Delta^2\varphi - A\varphi - B\varphi^2 - \varphi^3$ with $u = u_*\varphi$: "
    r"$A = a/a_c$ (wrinkles for $A < 1$; $1 - A$ is the distance from onset), $B$ the "
    r"quadratic term that curvature adds and that favours hexagons, $u_*$ the unit of "
    r"displacement",
    "predicted phase": "the pattern the theory predicts: main-text Eq. 3 (leading order "
    "in the curvature) and the normal-form criteria of SI Eq. 75 with the full "
    "coefficients",
    "amplitude": r"$U = \max u - \min u$ (peak to peak): Eq. 4 for hexagons ($U_H$), "
    r"$U_L = 2\sqrt{\Sigma_e}$ for labyrinths",
    "Fig. 3": r"where the scene lies on the paper's phase diagram ($\Sigma_e$ against $R/h$)",
    "Eq. 3": r"the phase boundaries at leading order in $\kappa$: hexagons for "
    r"$0 < \Sigma_e < \kappa^2/c_1^2$, both patterns up to $4\kappa^2/c_1^2$, labyrinths "
    r"above; hexagons that formed survive down to $-\kappa^2/(20c_1^2)$",
}


def glossary_tip(key: str) -> str:
    """The :data:`GLOSSARY` entry ``key`` as a plain-text tooltip (Unicode symbols)."""
    return plain(GLOSSARY[key])


#: How the glossary panel names the entries of the controls (by their symbol).
_GLOSSARY_NAMES = {"eta": r"$\eta$", "nu": r"$\nu$", "R_over_h": "$R/h$", "sigma_e": r"$\Sigma_e$"}


def glossary_html(scale: float = 1.0) -> str:
    """The whole :data:`GLOSSARY` as an HTML list, its formulas as TeX for MathJax, in
    ``scale`` times the page's font size."""
    items = "".join(
        f"<li data-key='{html.escape(k)}'><b>{math_html(_GLOSSARY_NAMES.get(k, k))}</b>: "
        f"{math_html(v)}</li>"
        for k, v in GLOSSARY.items()
    )
    return f"<ul class='gsh-glossary-list' style='font-size:{100 * scale:.0f}%'>{items}</ul>"


@dataclass(frozen=True)
class Scene:
    r"""What the explorer's sliders set.

    Args:
        eta: :math:`\eta = 3E_s/E_f`, 1e-6 <= eta < 3.
        nu: Poisson ratio, -1 < nu <= 0.5.
        R_over_h: sphere radius over film thickness, > 1 (ignored when ``planar``).
        planar: a planar film (:math:`\kappa = 0`).
        sigma_e: excess stress :math:`\Sigma_e`, >= -1.
        c1: cubic stretching fit constant (paper: 0.0188).
    """

    eta: float = DEFAULT_SCENE["eta"]
    nu: float = DEFAULT_SCENE["nu"]
    R_over_h: float = DEFAULT_SCENE["R_over_h"]
    planar: bool = False
    sigma_e: float = DEFAULT_SCENE["sigma_e"]
    c1: float = C1_DEFAULT

    def __post_init__(self) -> None:
        r = self.R_over_h
        if isinstance(r, bool) or not isinstance(r, int | float) or not math.isfinite(r) or r <= 1:
            raise ValueError(f"R_over_h = {r!r} is out of range (allowed: 1 < R_over_h)")

    @property
    def kappa(self) -> float:
        """Curvature h/R (0 for a planar film)."""
        return 0.0 if self.planar else 1.0 / float(self.R_over_h)

    def with_(self, **changes: Any) -> Scene:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def params(self) -> tuple[GSHParameters, list[str]]:
        """GSH parameters of the scene and the texts of the warnings raised building them.

        Raises ValueError (naming the parameter and its range) for inputs outside the
        theory's domain.
        """
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            params = GSHParameters.from_dimensionless(
                eta=self.eta, nu=self.nu, kappa=self.kappa, sigma_e=self.sigma_e, c1=self.c1
            )
        return params, [str(w.message) for w in caught]


@dataclass(frozen=True)
class RegimeWarning:
    """One regime warning of the read-out: a stable key and a sentence."""

    key: str
    message: str


@dataclass(frozen=True)
class Readout:
    """Everything the explorer shows about a scene (see the module docstring).

    Attributes:
        scene, params: the input and its GSH parameters.
        phase: Eq. 3 label ('flat', 'hexagonal', 'bistable', 'labyrinth').
        phase_normal_form: SI Eq. 75 label with the full coefficients.
        stable_patterns: the patterns that are linearly stable by SI Eq. 75.
        boundaries: Eq. 3 thresholds in Sigma_e at this curvature.
        U_hexagon: Eq. 4 peak-to-peak hexagon amplitude (None where no hexagon exists).
        U_labyrinth: SI Eq. 80 stripe amplitude 2 sqrt(Sigma_e) (None for Sigma_e < 0).
        region: where the scene sits on the Fig. 3 diagram, a sentence.
        warnings: the regime warnings (empty when the theory applies).
    """

    scene: Scene
    params: GSHParameters
    phase: str
    phase_normal_form: str
    stable_patterns: tuple[str, ...]
    boundaries: dict[str, float]
    U_hexagon: float | None
    U_labyrinth: float | None
    region: str
    warnings: tuple[RegimeWarning, ...] = field(default_factory=tuple)

    @property
    def warning_keys(self) -> tuple[str, ...]:
        """The keys of :attr:`warnings`."""
        return tuple(w.key for w in self.warnings)

    @property
    def values(self) -> dict[str, float | None]:
        """Coefficients and derived numbers (units of h), by name."""
        p = self.params
        nf = p.normal_form
        return {
            "gamma0": p.gamma0,
            "gamma2": p.gamma2,
            "a": p.a,
            "b": p.b,
            "c": p.c,
            "Gamma1": p.Gamma1,
            "Gamma2": p.Gamma2,
            "k_c": p.k_c,
            "wavelength": p.wavelength,
            "k_c_R": None if p.radius is None else p.k_c * p.radius,
            "A": nf.A,
            "B": nf.B,
            "u_star": nf.u_star,
            "epsilon": nf.epsilon,
            "validity": p.validity,
            "U_hexagon": self.U_hexagon,
            "U_labyrinth": self.U_labyrinth,
        }


def diagram_region(scene: Scene) -> str:
    """Where the scene sits on the Fig. 3 diagram (Sigma_e against R/h), a sentence
    (formulas in TeX, :mod:`~gsh_pypde.explore.mathtext`)."""
    s = scene.sigma_e
    if scene.planar:
        pattern = (
            r"labyrinths (stripes) for $\Sigma_e > 0$" if s > 0 else r"flat for $\Sigma_e \le 0$"
        )
        return (
            r"planar film ($R/h \to \infty$, beyond the diagram's right edge): all "
            r"boundaries close on $\Sigma_e = 0$; " + pattern
        )
    b = theory.boundaries_eq3(scene.kappa, scene.c1)
    lo, hb, bl = b["hexagon_onset"], b["hexagon_bistable"], b["bistable_labyrinth"]
    low, hex_bi, bi_lab = r"$-\kappa^2/(20c_1^2)$", r"$\kappa^2/c_1^2$", r"$4\kappa^2/c_1^2$"
    if s < lo:
        where = f"below the hysteresis line {low} = {lo:.3g}: flat only"
    elif s <= 0:
        where = (
            f"between {low} = {lo:.3g} and 0: flat, or hexagons if they "
            "formed at higher stress (hysteresis)"
        )
    elif s < hb:
        where = f"between 0 and {hex_bi} = {hb:.3g}: hexagonal region"
    elif s < bl:
        where = f"between {hex_bi} = {hb:.3g} and {bi_lab} = {bl:.3g}: bistable region"
    else:
        where = f"above {bi_lab} = {bl:.3g}: labyrinth region"
    r0, r1 = DIAGRAM_R_RANGE
    inside = r0 <= scene.R_over_h <= r1
    at = rf"$R/h$ = {scene.R_over_h:.4g}, $\Sigma_e$ = {s:.3g}"
    return f"{at}{'' if inside else ' (outside the plotted R/h range)'}: {where}"


def _regime_warnings(params: GSHParameters) -> list[RegimeWarning]:
    """The regime check of :attr:`GSHParameters.regime_notes` (the one every command
    uses), as the read-out's warnings."""
    return [RegimeWarning(key, message) for key, message in params.regime_notes]


def compute_readout(scene: Scene) -> Readout:
    """The theory read-out of a scene (see the module docstring)."""
    params, _ = scene.params()
    kappa, c1, s = scene.kappa, scene.c1, scene.sigma_e
    b = {k: float(v) for k, v in theory.boundaries_eq3(kappa, c1).items()}
    bu = float(theory.Bu_star_leading(kappa, c1))
    u_h = (
        float(theory.U_hexagon(s, bu))
        if kappa > 0 and s >= float(theory.hexagon_existence_threshold(bu))
        else None
    )
    u_l = float(theory.U_labyrinth(s)) if s >= 0 else None
    nf = params.normal_form
    readout = Readout(
        scene=scene,
        params=params,
        phase=params.phase,
        phase_normal_form=params.phase_normal_form,
        stable_patterns=theory.stable_patterns(nf.A, nf.B),
        boundaries=b,
        U_hexagon=u_h,
        U_labyrinth=u_l,
        region=diagram_region(scene),
        warnings=tuple(_regime_warnings(params)),
    )
    _logger.debug("read-out: %s, phase %s", scene, readout.phase)
    return readout


def _fmt(x: float | None, digits: int = 4) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}g}"


def _rows(r: Readout) -> list[tuple[str, str]]:
    """The read-out's rows (name, value), formulas in TeX."""
    v = r.values
    p = r.params
    curv = r"planar ($\kappa = 0$)" if r.scene.planar else f"$R/h$ = {r.scene.R_over_h:.4g}"
    kr = "" if v["k_c_R"] is None else f", $k_c R$ = {_fmt(v['k_c_R'])}"
    rows = [
        (
            "scene",
            rf"$\eta$ = {r.scene.eta:.3g}, $\nu$ = {r.scene.nu:.3g}, {curv}, "
            rf"$\Sigma_e$ = {r.scene.sigma_e:.3g}",
        ),
        (
            "coefficients",
            rf"$\gamma_0$ = {_fmt(p.gamma0)}, $a$ = {_fmt(p.a)}, $b$ = {_fmt(p.b)}, "
            rf"$c$ = {_fmt(p.c)}, $\Gamma_1$ = {_fmt(p.Gamma1)}, "
            rf"$\Gamma_2$ = {_fmt(p.Gamma2)}",
        ),
        (
            "wavelength",
            rf"$\lambda = 2\pi/k_c$ = {_fmt(v['wavelength'])} h ($k_c$ = {_fmt(v['k_c'])}{kr})",
        ),
        (
            "normal form",
            f"$A$ = {_fmt(v['A'])}, $B$ = {_fmt(v['B'])}, $u_*$ = {_fmt(v['u_star'])} h, "
            f"$1 - A$ = {_fmt(v['epsilon'])}",
        ),
        (
            "predicted phase",
            f"{r.phase} (Eq. 3); {r.phase_normal_form} (SI Eq. 75, full "
            f"coefficients; stable: {', '.join(r.stable_patterns) or 'none'})",
        ),
        (
            "amplitude",
            f"$U_H$ = {_fmt(r.U_hexagon, 3)} h (Eq. 4), "
            rf"$U_L = 2\sqrt{{\Sigma_e}}$ = {_fmt(r.U_labyrinth, 3)} h",
        ),
        ("Fig. 3", r.region),
    ]
    return rows


def readout_text(r: Readout) -> str:
    """The read-out as plain text (Unicode symbols), one ``name: value`` line each,
    then the warnings."""
    lines = [f"{k}: {plain(val)}" for k, val in _rows(r)]
    lines += [f"WARNING ({w.key}): {w.message}" for w in r.warnings]
    return "\n".join(lines)


def readout_html(r: Readout) -> str:
    """The read-out as an HTML table with the warnings below it, its formulas as TeX
    for MathJax (an ``HTMLMath`` widget typesets them); each row's name carries its
    :data:`GLOSSARY` entry as a plain-text tooltip."""
    cells = "".join(
        f"<tr><th style='text-align:left;padding-right:1em' "
        f"title='{html.escape(glossary_tip(k) if k in GLOSSARY else k)}'>{html.escape(k)}</th>"
        f"<td>{math_html(val)}</td></tr>"
        for k, val in _rows(r)
    )
    warn = "".join(
        f"<div class='gsh-warning' data-key='{w.key}' style='color:#b00000'>"
        f"&#9888; {html.escape(w.message)}</div>"
        for w in r.warnings
    )
    ok = "" if r.warnings else "<div style='color:#006000'>theory applies (no regime warning)</div>"
    return f"<div class='gsh-phase' data-phase='{r.phase}'><table>{cells}</table>{warn}{ok}</div>"
