r"""A finished run checked against the theory: pure functions behind the explorer's
post-run read-out.

:func:`compare_run` measures the end state of a run with the morphology analysis
(:func:`gsh_pypde.morphology.analyze`) and sets each measurement next to its
prediction:

* the wavelength: the dominant wavelength of the structure factor (the peak of the
  azimuthally averaged power spectrum on a patch, of the degree spectrum on the sphere)
  against the planar law :math:`\lambda = 2\pi\eta^{-1/3}` and against
  :math:`2\pi/k_c` with the curvature-corrected coefficients
  (:attr:`~gsh_pypde.parameters.GSHParameters.wavelength`);
* the morphology label against the predicted phase (main-text Eq. 3, and SI Eq. 75
  with the full coefficients);
* the amplitude :math:`U = \max u - \min u` against Eq. 4 (hexagons,
  :func:`~gsh_pypde.theory.U_hexagon`) or :math:`U_L = 2\sqrt{\Sigma_e}` (labyrinths,
  :func:`~gsh_pypde.theory.U_labyrinth`), whichever pattern formed.

Which phases agree: Eq. 3's 'bistable' admits hexagons, labyrinths and their mixture
('hybrid'); 'hexagonal' and 'labyrinth' admit only themselves; 'flat' admits a flat film.
A run that ends 'flat' where a pattern is predicted has usually not formed it yet (the
growth from small noise takes a time of order 1/(a_c - a)): the verdict says so.

The full equation owes Eq. 3 and Eq. 4 nothing (:data:`WHY_THRESHOLDS_DIFFER`): its
hexagons couple with :math:`b + \tfrac32\Gamma_1 k_c^2`, not with the plane-wave
average behind the closed forms, so they come out higher and survive further.
"""

from __future__ import annotations

import html
import math
import os
import warnings
from dataclasses import dataclass
from typing import Any

from ._core import analyze_morphology, theory
from .mathtext import math_html, plain
from .readout import Readout

__all__ = [
    "DOCS_URL_ENV",
    "PHASES_ADMITTED",
    "WHY_THRESHOLDS_DIFFER",
    "RunComparison",
    "compare_run",
    "comparison_html",
    "comparison_text",
    "theory_docs_link",
]

#: The measured labels each predicted phase admits.
PHASES_ADMITTED = {
    "flat": ("flat",),
    "hexagonal": ("hexagonal",),
    "bistable": ("hexagonal", "labyrinth", "hybrid"),
    "labyrinth": ("labyrinth",),
}

#: Why a simulation of the full equation does not follow Eq. 3 / Eq. 4 (one sentence).
#: Formulas in TeX (:mod:`~gsh_pypde.explore.mathtext`).
WHY_THRESHOLDS_DIFFER = (
    "The simulated thresholds and amplitudes differ from Eq. 3/4 because these closed "
    r"forms keep only the plane-wave average $b + \Gamma_1 k_c^2$ of the quadratic terms, "
    r"while a hexagon's three resonant modes couple through $b + \tfrac32\Gamma_1 k_c^2$, so "
    "simulated hexagons are higher and survive to lower and higher stresses (and a "
    "finite relaxation time per ramp step widens the loops further)."
)

#: Environment variable with the address of the built documentation (its directory or
#: site, e.g. ``file:///path/to/docs/_build/html/``) for the read-out's links.
DOCS_URL_ENV = "GSH_DOCS_URL"

#: Page and section of the documentation explaining :data:`WHY_THRESHOLDS_DIFFER`.
_THEORY_PAGE = ("theory", "what-the-full-equation-does-differently")


def theory_docs_link(text: str = "the theory page of the documentation") -> str:
    """HTML link to the docs' section on what the full equation does differently: to
    ``$GSH_DOCS_URL/theory.html#...`` when that variable is set, otherwise the page's
    source (``docs/theory.md``) named in plain text."""
    page, anchor = _THEORY_PAGE
    base = os.environ.get(DOCS_URL_ENV, "").strip()
    if base:
        href = f"{base.rstrip('/')}/{page}.html#{anchor}"
        return f"<a href='{html.escape(href)}' target='_blank'>{html.escape(text)}</a>"
    return (
        f"{html.escape(text)} (docs/{page}.md, section 'What the full equation does differently')"
    )


@dataclass(frozen=True)
class RunComparison:
    """A run's end state measured and set against the theory (see the module docstring).

    Attributes:
        label: measured morphology label ('flat', 'hexagonal', 'labyrinth', 'hybrid').
        inward: True for inward dimples (None without round extrema).
        phase, phase_normal_form: predicted phase by Eq. 3 and by SI Eq. 75.
        phase_agrees: whether ``label`` is one :data:`PHASES_ADMITTED` by ``phase``.
        wavelength: measured dominant wavelength in h (None: not measurable, e.g. flat).
        wavelength_resolution: spectral resolution of ``wavelength`` (h).
        wavelength_planar: :math:`2\\pi\\eta^{-1/3}` (None for raw coefficients).
        wavelength_theory: :math:`2\\pi/k_c` with the scene's coefficients.
        amplitude: measured U = max u - min u (h).
        amplitude_theory: the closed form of the pattern that formed (None where it
            has none, e.g. hexagons below their Eq. 4 existence threshold, or flat).
        amplitude_formula: the name of that closed form (TeX between dollars,
            :func:`~gsh_pypde.explore.mathtext.plain` gives plain text).
    """

    label: str
    inward: bool | None
    phase: str
    phase_normal_form: str
    phase_agrees: bool
    wavelength: float | None
    wavelength_resolution: float | None
    wavelength_planar: float | None
    wavelength_theory: float
    amplitude: float
    amplitude_theory: float | None
    amplitude_formula: str

    @property
    def wavelength_ratio(self) -> float | None:
        """Measured over curvature-corrected wavelength."""
        return None if self.wavelength is None else self.wavelength / self.wavelength_theory

    @property
    def amplitude_ratio(self) -> float | None:
        """Measured U over its closed form."""
        if self.amplitude_theory is None or self.amplitude_theory <= 0:
            return None
        return self.amplitude / self.amplitude_theory

    @property
    def verdict(self) -> str:
        """One sentence: does the pattern agree with the predicted phase?"""
        if self.phase_agrees:
            return f"measured {self.label}, as Eq. 3 predicts ({self.phase})"
        if self.label == "flat":
            return (
                f"still flat where Eq. 3 predicts {self.phase}: the pattern has not formed "
                "yet (run longer) or the stress is below the simulated onset"
            )
        return f"measured {self.label} where Eq. 3 predicts {self.phase}"


def _closed_form(readout: Readout, label: str) -> tuple[float | None, str]:
    """The amplitude closed form of the pattern ``label`` at the scene of ``readout``."""
    s = readout.scene.sigma_e
    if label == "hexagonal" or (label == "hybrid" and readout.U_hexagon is not None):
        bu = theory.Bu_star_leading(readout.scene.kappa, readout.scene.c1)
        if s < float(theory.hexagon_existence_threshold(bu)):
            return None, "no Eq. 4 hexagons at this stress"
        return float(theory.U_hexagon(s, bu)), "$U_H$ (Eq. 4)"
    if label in ("labyrinth", "hybrid"):
        if s < 0:
            return None, r"no stripes below $\Sigma_e = 0$"
        return float(theory.U_labyrinth(s)), r"$U_L = 2\sqrt{\Sigma_e}$"
    return 0.0, "flat film"


def compare_run(readout: Readout, state: Any) -> RunComparison:
    """The end state ``state`` (a py-pde ScalarField on a patch or a sphere) of a run of
    the scene of ``readout``, measured and compared (see the module docstring)."""
    params = readout.params
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a coarse live grid: the label is indicative
        # the theory wavelength sets the criteria's length scale; the spectrum's own
        # peak is measured independently (dominant_wavelength)
        m = analyze_morphology(state, wavelength=params.wavelength)
    u_theory, formula = _closed_form(readout, m.label)
    eta = params.eta
    return RunComparison(
        label=m.label,
        inward=m.inward,
        phase=readout.phase,
        phase_normal_form=readout.phase_normal_form,
        phase_agrees=m.label in PHASES_ADMITTED.get(readout.phase, ()),
        wavelength=m.dominant_wavelength,
        wavelength_resolution=m.wavelength_resolution,
        wavelength_planar=None if eta is None else float(theory.planar_wavelength(eta)),
        wavelength_theory=params.wavelength,
        amplitude=m.amplitude,
        amplitude_theory=u_theory,
        amplitude_formula=formula,
    )


def _fmt(x: float | None, digits: int = 3) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _rows(c: RunComparison) -> list[tuple[str, str]]:
    """The comparison's rows (name, value), formulas in TeX."""
    if c.wavelength is None:
        measured = "not measurable (no pattern)"
    else:
        measured = rf"{_fmt(c.wavelength)} $\pm$ {_fmt(c.wavelength_resolution, 2)} h"
    lam = (
        rf"measured {measured}; $2\pi\eta^{{-1/3}}$ = {_fmt(c.wavelength_planar)} h (planar "
        rf"law), $2\pi/k_c$ = {_fmt(c.wavelength_theory)} h (with curvature)"
    )
    if c.wavelength_ratio is not None:
        lam += f"; ratio {c.wavelength_ratio:.3f}"
    direction = ""
    if c.label in ("hexagonal", "hybrid"):  # dimples or bumps mean something there
        direction = {True: ", inward dimples", False: ", outward bumps"}.get(c.inward, "")
    phase = (
        f"{c.label}{direction} against {c.phase} (Eq. 3) / {c.phase_normal_form} "
        f"(SI Eq. 75): {'agrees' if c.phase_agrees else 'differs'}"
    )
    amp = f"$U$ = {_fmt(c.amplitude)} h against {c.amplitude_formula}"
    if c.amplitude_theory is not None and c.label != "flat":
        amp += f" = {_fmt(c.amplitude_theory)} h"
        if c.amplitude_ratio is not None:
            amp += f" (ratio {c.amplitude_ratio:.2f})"
    return [("wavelength", lam), ("morphology", phase), ("amplitude", amp)]


def comparison_text(c: RunComparison) -> str:
    """The comparison as plain text (Unicode symbols), one ``name: value`` line each,
    then the verdict."""
    return "\n".join([*(f"{k}: {plain(v)}" for k, v in _rows(c)), c.verdict])


def comparison_html(c: RunComparison, title: str = "simulation against theory") -> str:
    """The comparison as a small HTML table (for the explorer's status), its formulas
    as TeX for MathJax."""
    cells = "".join(
        f"<tr><th style='text-align:left;padding-right:1em'>{html.escape(k)}</th>"
        f"<td>{math_html(v)}</td></tr>"
        for k, v in _rows(c)
    )
    colour = "#006000" if c.phase_agrees else "#b06000"
    return (
        f"<div class='gsh-compare' data-label='{c.label}' data-agrees='{c.phase_agrees}'>"
        f"<b>{html.escape(title)}</b><table>{cells}</table>"
        f"<div style='color:{colour}'>{html.escape(c.verdict)}</div></div>"
    )
