r"""Math in the explorer's texts: written once in TeX, shown typeset or as plain text.

The read-out, the comparison after a run, the glossary and the controls' labels write
their formulas as inline TeX between dollar signs, e.g. ``"$\lambda = 2\pi\eta^{-1/3}$"``.
The explorer shows them in ipywidgets' ``HTMLMath`` widgets and in widget descriptions,
which MathJax typesets (Jupyter, JupyterLab and Voila ship it). :func:`plain` turns the
same text into Unicode plain text (``λ = 2πη^(−1/3)``) wherever no typesetting happens:
tooltips (browsers show ``title`` attributes as plain text), option labels, logs and the
text read-outs (:func:`~gsh_pypde.explore.readout.readout_text`).

:func:`plain` knows the small TeX vocabulary the explorer uses (Greek letters, sub- and
superscripts, ``\sqrt``, ``\tfrac``, a few operators); a test checks that no TeX is
left over in any text the explorer shows.
"""

from __future__ import annotations

import html
import re

__all__ = ["math_html", "plain"]

_SYMBOLS = {
    r"\eta": "η",
    r"\nu": "ν",
    r"\kappa": "κ",
    r"\Sigma": "Σ",
    r"\sigma": "σ",
    r"\lambda": "λ",
    r"\pi": "π",
    r"\gamma": "γ",
    r"\Gamma": "Γ",
    r"\varphi": "φ",
    r"\phi": "φ",
    r"\theta": "θ",
    r"\ell": "ℓ",
    r"\epsilon": "ε",
    r"\beta": "β",
    r"\Delta": "Δ",
    r"\nabla": "∇",
    r"\partial": "∂",
    r"\infty": "∞",
    r"\to": "→",
    r"\le": "≤",
    r"\ge": "≥",
    r"\approx": "≈",
    r"\pm": "±",
    r"\cdot": "·",
    r"\times": "×",
    r"\max": "max",
    r"\min": "min",
    r"\cos": "cos",
    r"\lvert": "|",
    r"\rvert": "|",
    r"\left": "",
    r"\right": "",
    r"\quad": " ",
    r"\,": " ",
    r"\;": " ",
    r"\!": "",
}
_SUPERSCRIPTS = str.maketrans("0123456789-+()", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺⁽⁾")
_SUBSCRIPTS = str.maketrans("0123456789aehklmnopstx", "₀₁₂₃₄₅₆₇₈₉ₐₑₕₖₗₘₙₒₚₛₜₓ")
_SUB_CHARS = set("0123456789aehklmnopstx")
_MATH = re.compile(r"\$([^$]+)\$")
_WRAPPERS = re.compile(r"\\(?:mathrm|text|operatorname|mathcal)\{([^{}]*)\}")
_FRAC = re.compile(r"\\t?frac(?:\{([^{}]*)\}\{([^{}]*)\}|(\d)(\d))")
_SQRT = re.compile(r"\\sqrt\{([^{}]*)\}")
_SCRIPT = re.compile(r"([_^])(?:\{([^{}]*)\}|(\\[A-Za-z]+|[^\s{}\\]))")
_COMMAND = re.compile(r"\\[A-Za-z]+|\\[,;!]")


def _script(match: re.Match) -> str:
    kind, braced, single = match.group(1), match.group(2), match.group(3)
    body = braced if braced is not None else single
    if kind == "^":
        if body == "*":
            return "*"
        if re.fullmatch(r"[0-9]", body):  # squares and cubes read best raised
            return body.translate(_SUPERSCRIPTS)
        return f"^({body})" if len(body) > 1 else f"^{body}"
    if body == "*":
        return "*"
    if set(body) <= _SUB_CHARS:
        return body.translate(_SUBSCRIPTS)
    return f"_{body}" if len(body) == 1 else f"_({body})"


def _root(match: re.Match) -> str:
    body = match.group(1)
    return "√" + (body if len(body) <= 2 else f"({body})")


def _plain_math(tex: str) -> str:
    text = _WRAPPERS.sub(r"\1", tex)
    text = _FRAC.sub(lambda m: f"({m.group(1) or m.group(3)}/{m.group(2) or m.group(4)})", text)
    text = _COMMAND.sub(lambda m: _SYMBOLS.get(m.group(0), m.group(0)), text)
    text = _SCRIPT.sub(_script, text)
    text = _SQRT.sub(_root, text)
    text = text.replace("-", "−")
    return text.replace("{", "").replace("}", "")


def plain(text: str) -> str:
    r"""``text`` with each ``$...$`` TeX formula written in Unicode plain text
    (``"$\Sigma_e = 1$"`` -> ``"Σₑ = 1"``); text outside the dollars is unchanged."""
    return _MATH.sub(lambda m: _plain_math(m.group(1)), text)


def math_html(text: str) -> str:
    """``text`` escaped for HTML with its ``$...$`` formulas kept for MathJax (the
    browser decodes the entities before MathJax reads the TeX)."""
    return html.escape(text, quote=False)
