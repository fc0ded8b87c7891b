"""The conventions every figure shares: colours, resolution, labels, titles, axes.

Colours follow the paper: inward displacement (u < 0) red, outward (u > 0) blue, on a
colour scale symmetric about u = 0 so that white is the undeformed film. Figures are
made for a projector: :data:`FIGURE_DPI` (200) dots per inch, units on every axis,
titles that name the scene (:func:`scene_title`).

Every figure function of :mod:`gsh_pypde.plotting` draws on the ``ax`` it is given, or
on a new :class:`matplotlib.figure.Figure` (:func:`axes_or_new`; no pyplot, no backend
switching), and returns the figure.
"""

from __future__ import annotations

import io
import math
import sys
from typing import Any

import matplotlib
import numpy as np
from matplotlib import cm, colors
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = [
    "DIRECTION_STYLES",
    "FIGURE_DPI",
    "PHASE_COLOURS",
    "U_LABEL",
    "WRINKLE_CMAP",
    "axes_or_new",
    "new_figure",
    "scene_title",
    "show",
    "symmetric_limit",
    "symmetric_norm",
    "u_colorbar",
    "wrinkle_cmap",
]

#: Red for inward (negative), blue for outward (positive) displacement.
WRINKLE_CMAP = "RdBu"

#: Resolution of every figure (dots per inch): sharp on a projector.
FIGURE_DPI = 200

#: Label of every colour scale of u.
U_LABEL = "u / h   (red: inward, blue: outward)"

#: Colours of the pattern types (phase diagram, bifurcation diagram, scans).
PHASE_COLOURS = {
    "flat": "0.6",
    "hexagonal": "tab:blue",
    "bistable": "gold",
    "hybrid": "gold",
    "labyrinth": "tab:red",
    "failed": "black",
}

#: Line colour, style and marker of each sweep direction (distinct from the pattern
#: colours above, which fill the markers).
DIRECTION_STYLES = {
    "up": {"color": "tab:green", "ls": "-", "marker": "^", "text": r"$\Sigma_e$ increasing"},
    "down": {"color": "tab:purple", "ls": "--", "marker": "v", "text": r"$\Sigma_e$ decreasing"},
}


def show(fig: Figure) -> None:
    """Show ``fig`` inline when running in a notebook (IPython kernel); elsewhere do
    nothing (scripts save their figures to files)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    if shell is None or getattr(shell, "kernel", None) is None:
        return
    from IPython.display import Image, display  # present wherever a kernel runs

    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buf)
    display(Image(buf.getvalue()))


def new_figure(width: float, height: float, **kwargs: Any) -> Figure:
    """A :class:`~matplotlib.figure.Figure` of ``width`` x ``height`` inches at
    :data:`FIGURE_DPI`, constrained layout unless ``layout`` is given."""
    kwargs.setdefault("layout", "constrained")
    return Figure(figsize=(width, height), dpi=FIGURE_DPI, **kwargs)


def symmetric_limit(u: np.ndarray) -> float:
    """``max|u|`` over the finite values, 1 where that is 0 or not finite."""
    u = np.asarray(u, dtype=float)
    vmax = float(np.nanmax(np.abs(u))) if u.size else 0.0
    return vmax if vmax > 0 and math.isfinite(vmax) else 1.0


def symmetric_norm(u: np.ndarray) -> colors.Normalize:
    """Colour scale of ``u`` symmetric about 0: ``[-max|u|, max|u|]`` (white is u = 0)."""
    vmax = symmetric_limit(u)
    return colors.Normalize(-vmax, vmax)


def axes_or_new(ax=None, *, size: tuple[float, float] = (6.4, 4.8), **subplot_kw):
    """``(figure, ax)`` of the given ``ax``, or of a new figure of ``size`` inches with
    one subplot (``subplot_kw``, e.g. ``projection="3d"``)."""
    if ax is None:
        fig = new_figure(*size)
        ax = fig.add_subplot(**subplot_kw)
    return ax.figure, ax


def wrinkle_cmap() -> colors.Colormap:
    """The colour map of u (:data:`WRINKLE_CMAP`)."""
    return matplotlib.colormaps[WRINKLE_CMAP]


def u_colorbar(fig: Figure, norm: colors.Normalize, ax: Any, **kwargs: Any) -> Any:
    """A colour bar of u on the scale ``norm`` beside ``ax``, labelled :data:`U_LABEL`."""
    cbar = fig.colorbar(cm.ScalarMappable(norm=norm, cmap=wrinkle_cmap()), ax=ax, **kwargs)
    cbar.set_label(U_LABEL)
    return cbar


def _g(x: Any) -> str:
    return f"{float(x):.4g}"


def scene_title(scene: Any, *, geometry: str | None = None) -> str:
    """A title naming the scene: eta, R/h and Sigma_e, or the raw coefficients.

    ``scene`` is a :class:`~gsh_pypde.parameters.GSHParameters` or its ``to_dict()``
    (e.g. ``summary["parameters"]`` of a run); ``geometry`` (e.g. ``"torus R1 = 80,
    R2 = 16"``) is appended.
    """
    p = scene.to_dict() if hasattr(scene, "to_dict") else dict(scene)
    parts = []
    if p.get("eta") is not None:
        parts.append(rf"$\eta = 3E_s/E_f$ = {_g(p['eta'])}")
        if p.get("nu") is not None and p["nu"] != 0.5:
            parts.append(rf"$\nu$ = {_g(p['nu'])}")
        kappa = p.get("kappa")
        parts.append(f"$R/h$ = {_g(1 / kappa)}" if kappa else "planar film")
        if p.get("sigma_e") is not None:
            parts.append(rf"$\Sigma_e$ = {_g(p['sigma_e'])}")
    else:
        for key, sym in (("gamma0", r"\gamma_0"), ("a", "a"), ("b", "b"), ("c", "c")):
            if p.get(key) is not None and (key != "b" or p[key] != 0):
                parts.append(f"${sym}$ = {_g(p[key])}")
        for key, sym in (("Gamma1", r"\Gamma_1"), ("Gamma2", r"\Gamma_2")):
            if p.get(key):
                parts.append(f"${sym}$ = {_g(p[key])}")
        if p.get("radius"):
            parts.append(f"$R/h$ = {_g(p['radius'])}")
    if geometry:
        parts.append(geometry)
    return ", ".join(parts)
