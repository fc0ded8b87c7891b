"""The explorer: read-out, slider callbacks, live runs, stress ramp, web app, browser.

The read-out is checked against the closed forms of the theory written out here
(Eq. 3 thresholds kappa^2/c1^2 and 4 kappa^2/c1^2, the SI Eq. 58 validity measure,
the sign of a), through the same slider callbacks a user triggers. The browser test
starts the web app on 127.0.0.1 and drives Debian's headless Chromium; it skips with a
message when Chromium, its driver, Selenium or Voila is missing.
"""

from __future__ import annotations

import html
import http.client
import importlib.util
import io
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.parse
from pathlib import Path

import numpy as np
import pytest

from gsh_pypde.explore import (
    LiveRun,
    RampSettings,
    RunSettings,
    Scene,
    StressRamp,
    compute_readout,
    notebook_path,
    readout_text,
    serve,
    start,
)
from gsh_pypde.explore.frames import FrameRenderer, GlobeProjection
from gsh_pypde.explore.live import build_simulation
from gsh_pypde.grids import SphereSurfaceGrid
from gsh_pypde.morphology import analyze
from gsh_pypde.workflows.simulate import make_grid

C1 = 0.0188  # the paper's fit constant, the default of the explorer


def _thresholds(kappa: float, c1: float = C1) -> tuple[float, float]:
    """Eq. 3: hexagonal | bistable at kappa^2/c1^2, bistable | labyrinth at 4 kappa^2/c1^2."""
    return kappa**2 / c1**2, 4 * kappa**2 / c1**2


# ---------------------------------------------------------------------- read-out
@pytest.mark.parametrize("R_over_h", [25.0, 40.0, 100.0])
def test_readout_phase_switches_at_eq3_thresholds(R_over_h):
    hb, bl = _thresholds(1 / R_over_h)
    below = 1 - 1e-6  # just inside a region: the labels switch at the thresholds
    above = 1 + 1e-6
    expect = [
        (0.5 * hb, "hexagonal"),
        (hb * below, "hexagonal"),
        (hb * above, "bistable"),
        (bl * below, "bistable"),
        (bl * above, "labyrinth"),
        (-0.01, "flat"),
    ]
    for sigma, phase in expect:
        if sigma > 10:
            continue  # beyond the explorer's slider, still fine for the read-out
        r = compute_readout(Scene(R_over_h=R_over_h, sigma_e=sigma))
        assert r.phase == phase, (R_over_h, sigma)
        assert f"{phase} (Eq. 3)" in readout_text(r)


def test_readout_reports_the_scene_coefficients_and_wavelength():
    r = compute_readout(Scene(eta=0.5, nu=0.3, planar=True, sigma_e=0.2))
    # planar limit: lambda = 2 pi eta^(-1/3), onset A = 1 at Sigma_e = 0 (Table 1)
    assert r.values["wavelength"] == pytest.approx(2 * math.pi * 0.5 ** (-1 / 3), rel=1e-12)
    assert r.values["b"] == 0 and r.values["Gamma1"] == 0 and r.values["Gamma2"] == 0
    assert compute_readout(Scene(eta=0.5, planar=True, sigma_e=0.0)).values["A"] == (
        pytest.approx(1.0, rel=1e-12)  # exact at the planar onset, up to round-off
    )
    # planar film: B = 0, Eq. 3 goes straight from flat to labyrinths
    assert r.phase == "labyrinth" and r.values["B"] == 0
    assert "planar film" in r.region
    assert r.U_labyrinth == pytest.approx(2 * math.sqrt(0.2), rel=1e-12)
    assert r.U_hexagon is None  # no hexagon branch without curvature


def test_validity_warning_follows_si_eq58():
    for R_over_h, eta in [(10.0, 0.328), (40.0, 0.328), (15.0, 0.2), (200.0, 0.05)]:
        kappa = 1 / R_over_h
        measure = 12 * 1.5 * kappa**2 * eta ** (-4 / 3)  # 12 (1 + nu) kappa^2 eta^-4/3
        r = compute_readout(Scene(R_over_h=R_over_h, eta=eta))
        assert ("curvature_expansion" in r.warning_keys) == (measure > 0.2), (R_over_h, eta)
        assert r.values["validity"] == pytest.approx(measure, rel=1e-12)
    assert "curvature_expansion" in compute_readout(Scene(R_over_h=10.0)).warning_keys


def test_uniform_mode_warning_where_a_changes_sign():
    # a is linear in Sigma_e; find where it crosses zero from two scenes, then check
    # that the warning flips there and nowhere else
    a0 = compute_readout(Scene(sigma_e=0.0)).params.a
    a1 = compute_readout(Scene(sigma_e=1.0)).params.a
    sigma_star = -a0 / (a1 - a0)
    assert -1 < sigma_star < 10  # the crossing is inside the slider range
    for sigma in np.linspace(-1, 10, 45):
        r = compute_readout(Scene(sigma_e=float(sigma)))
        assert ("uniform_unstable" in r.warning_keys) == (sigma >= sigma_star), sigma
        assert (r.values["epsilon"] >= 1) == (r.values["a"] <= 0)  # 1 - A >= 1 <=> a <= 0


def test_invalid_scenes_name_the_parameter():
    with pytest.raises(ValueError, match="R_over_h"):
        Scene(R_over_h=0.5)
    with pytest.raises(ValueError, match="eta"):
        compute_readout(Scene(eta=5.0))
    with pytest.raises(ValueError, match="sigma_e"):
        compute_readout(Scene(sigma_e=-2.0))
    with pytest.raises(ValueError, match="geometry"):
        RunSettings(geometry="torus")
    with pytest.raises(ValueError, match="sigma_min"):
        RampSettings(sigma_min=1.0, sigma_max=0.5)


# ---------------------------------------------------------------------- run against theory
def _patch_field(fun, lengths, shape):
    """A ScalarField of fun(x, y) on a periodic patch, sampled at the cell centres."""
    from pde import CartesianGrid, ScalarField

    grid = CartesianGrid([[0.0, lengths[0]], [0.0, lengths[1]]], list(shape), periodic=True)
    x, y = grid.cell_coords[..., 0], grid.cell_coords[..., 1]
    x0, y0 = grid.cell_coords[0, 0]  # a crest on the first cell centre: exact extrema
    return ScalarField(grid, fun(x - x0, y - y0))


def test_comparison_measures_a_known_stripe_pattern():
    from gsh_pypde.explore.compare import compare_run, comparison_text

    # stripes of wavelength 7 h and peak-to-peak 3 h on a flat film whose theory
    # wavelength is 2 pi eta^(-1/3) = 9.11 h: the measurement must see the 7
    lam0, U0 = 7.0, 3.0
    state = _patch_field(
        lambda x, y: 0.5 * U0 * np.cos(2 * np.pi * x / lam0), (10 * lam0, 8 * lam0), (140, 112)
    )
    readout = compute_readout(Scene(eta=0.328, planar=True, sigma_e=(U0 / 2) ** 2))
    c = compare_run(readout, state)
    # one Fourier mode exactly on a bin of the patch: the spectrum peak is exact
    assert c.wavelength == pytest.approx(lam0, rel=1e-9)
    assert c.wavelength_planar == pytest.approx(2 * np.pi * 0.328 ** (-1 / 3), rel=1e-12)
    assert c.wavelength_theory == pytest.approx(c.wavelength_planar, rel=1e-12)  # kappa = 0
    assert c.wavelength_ratio == pytest.approx(lam0 / c.wavelength_planar, rel=1e-9)
    assert c.label == "labyrinth" and c.phase == "labyrinth" and c.phase_agrees
    # 14 points per wavelength sample crest and trough exactly: U = 3 to round-off, and
    # U_L = 2 sqrt(Sigma_e) = 3 by the choice of Sigma_e
    assert c.amplitude == pytest.approx(U0, rel=1e-12)
    assert c.amplitude_formula.startswith("$U_L") and c.amplitude_ratio == pytest.approx(1.0)
    text = comparison_text(c)
    law = 2 * np.pi * 0.328 ** (-1 / 3)
    assert "measured 7 ± " in text and f"2πη^(−1/3) = {law:.3g} h" in text, text
    assert "as Eq. 3 predicts" in text


def test_comparison_of_inward_hexagons_against_eq4_and_a_disagreement():
    from gsh_pypde.explore.compare import compare_run

    readout = compute_readout(Scene(R_over_h=40.0, sigma_e=1.0))  # hexagonal by Eq. 3
    lam = readout.params.wavelength  # 2 pi / k_c with the curvature-corrected gamma's
    k = 2 * np.pi / lam
    A = -readout.U_hexagon / 4.5  # U_H = (9/2) |A| (Eq. 4), dimples inward (A < 0)

    def hexagons(x, y):
        return A * (np.cos(k * x) + 2 * np.cos(k * x / 2) * np.cos(np.sqrt(3) * k * y / 2))

    # 4 x 5 cells of the hexagon lattice (periods 2 lam in x, 2 lam / sqrt(3) in y)
    state = _patch_field(hexagons, (8 * lam, 10 * lam / np.sqrt(3)), (128, 92))
    c = compare_run(readout, state)
    assert c.label == "hexagonal" and c.inward and c.phase_agrees
    # three modes of |k| = k_c: the azimuthal average peaks within one bin of k_c
    assert abs(c.wavelength - lam) <= c.wavelength_resolution
    assert c.amplitude_formula == "$U_H$ (Eq. 4)"
    # the dimple is sampled exactly; the bumps of the 16-points-per-lam grid within
    # 1 - cos(pi / 16) = 2 % of their height (a third of U)
    assert c.amplitude_ratio == pytest.approx(1.0, abs=0.01)
    # the same field read against a labyrinth scene: the verdict says they differ
    c = compare_run(compute_readout(Scene(R_over_h=40.0, sigma_e=9.0)), state)
    assert not c.phase_agrees and "where Eq. 3 predicts labyrinth" in c.verdict


# ---------------------------------------------------------------------- the widgets
def _has_module(name: str) -> bool:
    return importlib.util.find_spec(name) is not None


@pytest.fixture
def widgets():
    """The widget layer (skips without the notebook extra)."""
    return pytest.importorskip(
        "gsh_pypde.explore.widgets", reason='needs the notebook extra (pip install ".[notebook]")'
    )


def test_slider_callbacks_update_readout_and_diagram(widgets):
    ex = widgets.Explorer()
    assert ex.readout.phase == "hexagonal"  # the default scene, Sigma_e = 1 at R/h = 40
    html0, png0 = ex.readout_html.value, ex.diagram_image.value
    hb, bl = _thresholds(1 / 40)
    ex.sliders["sigma_e"].value = round(bl + 0.05, 2)  # as if dragged past 4 kappa^2/c1^2
    assert ex.readout.phase == "labyrinth"
    assert "data-phase='labyrinth'" in ex.readout_html.value
    assert ex.readout_html.value != html0
    assert ex.diagram_image.value != png0  # the marker moved
    ex.sliders["sigma_e"].value = round(0.5 * (hb + bl), 2)
    assert ex.readout.phase == "bistable"
    # a smaller sphere moves the thresholds up: the same stress is hexagonal again
    ex.sliders["R_over_h"].value = 20.0
    assert ex.readout.scene.R_over_h == pytest.approx(20.0, rel=1e-9)
    hb20, _ = _thresholds(1 / 20)
    assert ex.readout.scene.sigma_e < hb20 and ex.readout.phase == "hexagonal"
    ex.film.value = "flat"
    assert ex.sliders["R_over_h"].disabled and ex.readout.scene.kappa == 0
    assert ex.readout.phase == "labyrinth"
    ex.set_scene(planar=False, sigma_e=1.0, eta=0.328)
    assert ex.film.value == "sphere"
    assert ex.readout.phase == "hexagonal"
    with pytest.raises(ValueError, match="sigma_e"):
        ex.set_scene(sigma_e=20.0)
    with pytest.raises(ValueError, match="allowed"):
        ex.set_scene(E_film=1.0)


def test_preset_dropdown_fills_the_sliders(widgets):
    from gsh_pypde.presets import get_preset

    ex = widgets.Explorer()
    names = [v for _, v in ex.preset.options if v]
    assert {"flat-film", "sphere-r40", "bistable", "fig1d", "fig1e", "fig1f"} <= set(names)
    assert "fig-s1" not in names and "fig-s2a" not in names  # raw coefficients, torus
    ex.preset.value = "fig1e"  # as if picked in the browser
    s = ex.readout.scene
    # the caption's moduli and radii; the sliders round to 10 digits
    assert s.eta == pytest.approx(3 * 29 / 2100, rel=1e-9)
    assert s.R_over_h == pytest.approx(20 / 0.14, rel=1e-9)
    assert s.sigma_e == get_preset("fig1e").settings["sigma_e"] and not s.planar
    assert ex.readout.phase == "bistable" and ex.film.value == "sphere"
    assert ex.t_end.value == get_preset("fig1e").settings["t_end"]
    assert "fig1e" in ex.status.value and "hybrid" in ex.status.value
    ex.preset.value = "flat-film"
    assert ex.film.value == "flat" and ex._run_settings().geometry == "planar"
    assert ex.readout.scene.kappa == 0 and ex.readout.phase == "labyrinth"
    ex.preset.value = "stress-labyrinth"  # back on the sphere
    assert ex.film.value == "sphere" and ex.readout.scene.R_over_h == 40.0
    assert ex.readout.phase == "labyrinth" and ex.readout.scene.sigma_e == 8.0
    with pytest.raises(ValueError, match="fig-s1.*allowed: flat-film"):
        ex.apply_preset("fig-s1")


def test_film_choice_is_one_control_and_the_readout_names_the_run(widgets):
    ex = widgets.Explorer()

    def simulated() -> str:
        return ex.readout_html.value.split("a run simulates:</b>")[1]

    assert ex.film.value == "sphere" and "whole sphere $R/h$ = 40" in simulated()
    assert ex._run_settings().geometry == "sphere"
    # curved-film coefficients on a flat patch: the theory of R/h = 40 (hexagons at
    # Sigma_e = 1, b != 0), run on a planar patch
    ex.film.value = "patch"
    assert ex.readout.scene.kappa == pytest.approx(1 / 40) and ex.readout.phase == "hexagonal"
    assert ex.readout.params.b != 0 and not ex.sliders["R_over_h"].disabled
    assert ex._run_settings().geometry == "planar" and "flat periodic patch" in simulated()
    # the flat film: kappa = 0 in the theory and in the run, whatever the R/h slider says
    ex.film.value = "flat"
    assert ex.readout.scene.kappa == 0 and ex.readout.params.b == 0
    assert ex.sliders["R_over_h"].disabled and ex._run_settings().geometry == "planar"
    assert r"$\kappa = 0$" in simulated()
    # a sphere too fine to watch is refused, not silently replaced by a patch
    ex.set_scene(R_over_h=500, film="sphere")
    assert "cannot run: R/h = 500 is out of range" in simulated(), simulated()
    assert ex.run() is None and ex.worker is None
    assert "cannot run" in ex.status.value and "patch" in ex.status.value
    with pytest.raises(ValueError, match="film = 'torus'.*allowed: flat, patch, sphere"):
        ex.set_scene(film="torus")
    patch = widgets.explorer(film="patch")  # the notebook entry point says the same
    assert patch.film.value == "patch" and patch.readout.scene.kappa == pytest.approx(1 / 40)
    with pytest.raises(ValueError, match="contradicts film = 'sphere'"):
        widgets.explorer(film="sphere", planar=True)


def test_invalid_input_is_shown_and_blocks_the_buttons(widgets):
    ex = widgets.Explorer()
    ex.t_end.value = -5.0  # as typed in the browser
    assert ex.t_end.value == -5.0  # kept, not silently reverted
    assert "simulated time = -5 is out of range (allowed: 10 to 100000)" in ex.status.value
    assert ex.run_button.disabled and ex.pair_button.disabled and ex.ramp_button.disabled
    assert ex.t_end.layout.border  # the field is framed
    assert ex.run() is None and ex.side_by_side() is None and ex.worker is None
    ex.ramp_step.value = 0.0
    assert "ramp step = 0 is out of range" in ex.status.value and "simulated" in ex.status.value
    ex.t_end.value, ex.ramp_step.value = 200.0, 0.1
    assert not ex.run_button.disabled and ex.status.value == "ready" and not ex.t_end.layout.border


def _png_width(png: bytes) -> int:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(png[16:20], "big")  # the IHDR chunk's width


def test_presentation_mode_draws_larger(widgets):
    ex = widgets.Explorer()
    small = _png_width(ex.diagram_image.value)
    ex.present.value = True  # as if ticked in the browser
    scale = widgets.PRESENTATION_SCALE
    # the figure is redrawn at scale x the resolution: its pixels scale, text included
    assert _png_width(ex.diagram_image.value) == pytest.approx(scale * small, abs=1)
    assert ex.diagram_image.layout.width == f"{432 * scale:.0f}px"
    assert f"font-size:{100 * scale:.0f}%" in ex.readout_html.value
    assert f"font-size:{100 * scale:.0f}%" in ex.glossary.children[0].value
    ex.presentation(False)
    assert _png_width(ex.diagram_image.value) == small and not ex.present.value


def test_every_symbol_shown_has_a_glossary_entry(widgets):
    from gsh_pypde.explore.mathtext import plain
    from gsh_pypde.explore.readout import GLOSSARY

    ex = widgets.Explorer()
    rows = re.findall(r"<th [^>]*title='([^']*)'>([^<]*)</th>", ex.readout_html.value)
    assert len(rows) == 7  # scene, coefficients, wavelength, normal form, phase, amplitude, Fig. 3
    for title, name in rows:
        title, name = html.unescape(title), html.unescape(name)
        # tooltips are plain text: the glossary's TeX in Unicode symbols
        assert title == plain(GLOSSARY[name]) and len(title) > len(name) + 20, name
        assert "$" not in title and "\\" not in title, title
    normal_form = plain(GLOSSARY["normal form"])
    assert "A = a/a_c" in normal_form and "u*" in normal_form and " B " in normal_form
    for key, slider in ex.sliders.items():
        assert slider.tooltip == plain(GLOSSARY[key])  # no title="null" on the labels
        assert "η" in slider.tooltip or key != "eta"
    # the glossary panel lists every entry, typeset (TeX left for MathJax)
    panel = ex.glossary.children[0]
    assert type(panel).__name__ == "HTMLMath"
    assert re.findall(r"<li data-key='([^']*)'>", panel.value) == list(GLOSSARY)
    assert r"$\lambda = 2\pi\eta^{-1/3}$" in panel.value


def _tex_formulas(text: str) -> list[str]:
    """The $...$ formulas of ``text``; fails on an unpaired dollar."""
    assert text.count("$") % 2 == 0, f"unpaired $ in {text!r}"
    return re.findall(r"\$([^$]+)\$", text)


def test_math_is_typeset_and_plain_text_has_no_tex_left(widgets):
    """The read-out, the comparison, the glossary and the labels write their formulas
    in TeX for MathJax (HTMLMath widgets, widget descriptions); their plain-text forms
    (tooltips, text read-outs) carry no TeX."""
    from gsh_pypde.explore.compare import WHY_THRESHOLDS_DIFFER, compare_run, comparison_text
    from gsh_pypde.explore.mathtext import plain
    from gsh_pypde.explore.readout import GLOSSARY

    assert plain(r"$\lambda = 2\pi\eta^{-1/3}$") == "λ = 2πη^(−1/3)"
    assert plain(r"$-\kappa^2/(20c_1^2)$, $\Sigma_e$, $u_*$") == "−κ²/(20c₁²), Σₑ, u*"
    assert plain(r"$U_L = 2\sqrt{\Sigma_e}$ and $b + \tfrac32\Gamma_1 k_c^2$") == (
        "U_L = 2√Σₑ and b + (3/2)Γ₁ k_c²"
    )
    assert plain("no math, 5 $ and") == "no math, 5 $ and"  # a lone dollar stays
    ex = widgets.Explorer()
    for widget in (ex.readout_html, ex.status, ex.ramp_note):
        assert type(widget).__name__ == "HTMLMath"
    value = ex.readout_html.value
    formulas = _tex_formulas(value)
    for tex in (r"\eta", r"\Sigma_e", r"\lambda = 2\pi/k_c", r"u_*", r"\kappa^2/c_1^2"):
        assert any(tex in f for f in formulas), (tex, formulas)
    for name in ("eta", "nu", "R_over_h", "sigma_e"):
        assert _tex_formulas(ex.sliders[name].description), name  # typeset labels
    # the planar law and the Eq. 3/4 thresholds, in every scene the sliders reach
    texts = [WHY_THRESHOLDS_DIFFER, *GLOSSARY.values()]
    for s in (-0.5, -0.01, 0.5, 3.0, 9.0):
        for planar in (False, True):
            r = compute_readout(Scene(sigma_e=s, planar=planar))
            texts.append(readout_text(r))
    state = _patch_field(lambda x, y: np.cos(2 * np.pi * x / 9.0), (90.0, 72.0), (90, 72))
    comparison = compare_run(compute_readout(Scene(planar=True)), state)
    texts.append(comparison_text(comparison))
    for text in texts:
        _tex_formulas(text)
        flat = plain(text)
        assert not re.search(r"[\\{}$]|\^\{|_\{", flat), flat
    assert "λ = 2π/k_c" in readout_text(compute_readout(Scene()))


def _check_exports(ex, n_frames: int) -> None:
    """The page's save links hold the frame and Fig. 3 as shown, and the run as a movie
    of every frame shown."""
    import base64

    links = re.findall(r"<a download='([^']*)' href='data:[^;]*;base64,([^']*)'>", ex.export.value)
    files = {name: base64.b64decode(data) for name, data in links}
    assert files["gsh-frame.png"] == ex.frame_image.value
    assert files["gsh-fig3.png"] == ex.diagram_image.value
    (movie,) = [n for n in files if n.startswith("gsh-run.")]
    path = Path(tempfile.mkdtemp(prefix="gsh-export-")) / movie
    path.write_bytes(files[movie])
    if movie.endswith(".gif"):
        from PIL import Image

        with Image.open(path) as im:
            assert im.n_frames == n_frames
    else:
        import imageio_ffmpeg

        assert sum(1 for _ in imageio_ffmpeg.read_frames(str(path))) - 1 == n_frames  # + meta


def test_explorer_run_shows_frames_compares_and_stops(widgets):
    from gsh_pypde.plotting import PHASE_COLOURS

    ex = widgets.Explorer(settings=RunSettings(frames=8))
    placeholder = ex.frame_image.value
    ex.t_end.value = 200.0
    worker = ex.run()
    assert ex.wait(timeout=60), "the live run did not finish"
    assert worker.status == "finished", worker.message
    assert ex.frame_image.value != placeholder and ex.frame_image.value[:4] == b"\x89PNG"
    assert ex.timings["first_frame"] is not None
    assert ex.status.value.startswith("finished")
    # after the run: the end state against the theory, in the status and on Fig. 3
    c = ex.comparison
    assert c is not None and c.phase == "hexagonal"
    assert c.wavelength_theory == pytest.approx(ex.readout.params.wavelength)
    assert "simulation against theory" in ex.status.value
    assert f"data-label='{c.label}'" in ex.status.value
    marker = ex._diagram.marker
    assert marker.get_markerfacecolor() == PHASE_COLOURS[c.label]
    _check_exports(ex, n_frames=len(ex.timings["frames"]))
    ex.set_scene(sigma_e=2.0)  # another scene: the marker is the scene's again
    assert marker.get_markerfacecolor() == "tab:orange"
    # Stop ends a long run at its next frame
    ex.t_end.value = 1e5
    worker = ex.run()
    deadline = time.monotonic() + 30
    while not worker.frames and time.monotonic() < deadline:
        time.sleep(0.05)
    ex.stop()
    assert ex.wait(timeout=30)
    assert worker.status == "stopped" and worker.frames[-1].t < 1e5


def test_side_by_side_runs_flat_film_and_sphere_on_one_scale(widgets):
    ex = widgets.Explorer(settings=RunSettings(frames=4))
    ex.t_end.value = 200.0
    worker = ex.side_by_side()
    assert ex.wait(timeout=90), "the side-by-side run did not finish"
    assert worker.status == "finished", worker.message
    runs = worker.runs
    # the same material and stress: kappa = 0 on a patch, R/h = 40 on the sphere
    assert (
        runs["flat"].simulation.geometry == "planar" and runs["flat"].simulation.params.kappa == 0
    )
    assert runs["sphere"].simulation.geometry == "sphere"
    for name in ("eta", "nu", "sigma_e"):
        assert getattr(runs["flat"].simulation.params, name) == getattr(ex.readout.params, name)
    assert ex.pair_box.layout.display is None and ex.frame_image.layout.display == "none"
    pngs = [ex.pair_images[n].value for n in ("flat", "sphere")]
    assert all(png[:4] == b"\x89PNG" for png in pngs) and pngs[0] != pngs[1]
    # one colour scale: both panels' colour bars end at the limit of the larger field
    limits = {ex._pair[n]["renderer"].mappable.get_clim() for n in ("flat", "sphere")}
    assert len(limits) == 1
    ((lo, hi),) = limits
    biggest = max(np.abs(r.final_state.data).max() for r in runs.values())
    assert lo == -hi and biggest <= hi <= 1.26 * biggest  # E10 rounding: at most 26 % up
    assert set(ex.comparison) == {"flat", "sphere"}
    assert ex.comparison["flat"].phase == "labyrinth"  # Sigma_e = 1 > 0 on a flat film
    assert ex.comparison["sphere"].phase == "hexagonal"
    assert "flat: simulation against theory" in ex.status.value
    from gsh_pypde.plotting import PHASE_COLOURS

    # the controls show the sphere's scene: its marker on Fig. 3 takes the measured phase
    label = ex.comparison["sphere"].label
    assert ex._diagram.marker.get_markerfacecolor() == PHASE_COLOURS[label]


def test_explorer_ramp_colours_points_by_measured_phase(widgets):
    from gsh_pypde.explore.compare import WHY_THRESHOLDS_DIFFER
    from gsh_pypde.plotting import PHASE_COLOURS

    ramp = RampSettings(sigma_min=-0.2, sigma_max=0.2, step=0.2, t_relax=50, reverse=True)
    ex = widgets.Explorer(ramp=ramp)
    worker = ex.ramp()
    assert ex.wait(timeout=60) and worker.status == "finished", worker.message
    # reverse: from the top down, then back up
    assert [p.direction for p in worker.points] == ["down"] * 3 + ["up"] * 2
    assert [p.sigma_e for p in worker.points] == pytest.approx([0.2, 0.0, -0.2, 0.0, 0.2])
    assert ex.ramp_image.value[:4] == b"\x89PNG" and ex.ramp_image.layout.display is None
    assert all(p.label in ("flat", "hexagonal", "labyrinth", "hybrid") for p in worker.points)
    # each point is filled with its measured phase's colour, whatever its direction
    from matplotlib.colors import to_rgba

    r = ex._ramp_renderer
    for direction in ("up", "down"):
        labels = [p.label for p in worker.points if p.direction == direction]
        faces = r.points[direction].get_facecolors()
        assert [tuple(f) for f in faces] == [to_rgba(PHASE_COLOURS[x]) for x in labels]
    assert r.loops_drawn == 2  # the onset loop's two jumps lie in [-0.2, 0.2]
    assert WHY_THRESHOLDS_DIFFER in ex.ramp_note.value.replace("&#x27;", "'")
    assert "theory" in ex.ramp_note.value


def test_ramp_points_are_coloured_by_phase_not_by_branch():
    from matplotlib.colors import to_rgba

    from gsh_pypde.explore.frames import RampRenderer
    from gsh_pypde.explore.live import RampPoint
    from gsh_pypde.plotting import PHASE_COLOURS

    r = RampRenderer(kappa=1 / 40, c1=C1, sigma_range=(-1.0, 10.0))
    assert r.loops_drawn == 4  # onset (0, -kappa^2/20c1^2) and bistable (hb, bl) jumps
    # hexagons on the way down, where a branch colouring would paint them as labyrinths
    points = [RampPoint("down", s, 3.0, -2.0, 1.0, 0.0, "hexagonal") for s in (2.0, 1.0)]
    points.append(RampPoint("down", 0.5, 2.0, -1.0, 1.0, 0.0, None))  # not measured
    r.render(points)
    faces = [tuple(f) for f in r.points["down"].get_facecolors()]
    assert faces == [to_rgba(PHASE_COLOURS["hexagonal"])] * 2 + [to_rgba("white")]


# ---------------------------------------------------------------------- simulations
def test_default_sphere_forms_inward_hexagons_with_falling_energy():
    params, _ = Scene().params()  # R/h = 40, eta = 0.328, Sigma_e = 1
    run = LiveRun(params, RunSettings(t_end=900.0, frames=18))
    run.run()
    assert run.status == "finished", run.message
    assert run.simulation.geometry == "sphere"
    assert [f.t for f in run.frames] == pytest.approx(np.linspace(0, 900, 19))
    energy = np.array([f.energy for f in run.frames])
    assert np.all(np.diff(energy) < 0)  # gradient flow: dF/dt = -int (du/dt)^2 <= 0
    m = analyze(run.final_state, wavelength=params.wavelength)
    assert m.label == "hexagonal" and m.inward
    assert m.hexagonal_share > 0.9  # a formed pattern, not a few hexagonal patches
    assert m.asymmetry > 1.5  # inward dimples: |min v| about twice max v (SI Eq. 71)


def test_sphere_too_fine_for_live_use_falls_back_to_a_planar_patch():
    params, _ = Scene(R_over_h=500.0).params()
    sim = build_simulation(params, RunSettings())
    assert sim.geometry == "planar" and "lmax" in sim.notes[0]
    sim = build_simulation(params, RunSettings(geometry="planar"))
    assert sim.geometry == "planar" and not sim.notes


def test_stress_ramp_shows_the_onset_hysteresis():
    params, _ = Scene().params()
    ramp = RampSettings(sigma_min=-0.4, sigma_max=1.0, step=0.35, t_relax=500.0)
    worker = StressRamp(params, RunSettings(), ramp)
    worker.run()
    assert worker.status == "finished", worker.message
    up = {round(p.sigma_e, 6): p.amplitude for p in worker.points if p.direction == "up"}
    down = {round(p.sigma_e, 6): p.amplitude for p in worker.points if p.direction == "down"}
    assert up[-0.4] < 0.05  # the flat film (a 0.01 h kick decays below threshold)
    assert up[1.0] > 2.0  # hexagons have formed at the top of the ramp
    # on the way down the hexagons survive where the film was flat on the way up
    for sigma in (-0.05, 0.3):
        assert down[round(sigma, 6)] > 10 * up[round(sigma, 6)], sigma


# ---------------------------------------------------------------------- pictures
def test_globe_projection_is_exact_for_degree_one_fields():
    grid = SphereSurfaceGrid(radius=40.0, lmax=16)
    theta, phi = np.meshgrid(*grid.axes_coords, indexing="ij")
    x_c, y_c, z_c = np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)
    npix = 40
    s = (np.arange(npix) + 0.5) / npix * 2 - 1
    px, py = np.meshgrid(s, s[::-1])  # picture coordinates, y up
    inside = px**2 + py**2 < 1
    height = np.sqrt(np.clip(1 - px**2 - py**2, 0, None))
    tol = 1e-9  # spectral interpolation of a band-limited field (ducc0 epsilon 1e-13)
    # seen from the +x axis at the equator: right is +y, up is +z, the viewer sees +x
    side = GlobeProjection(grid, npix=npix, elev=0.0, azim=0.0)
    np.testing.assert_allclose(side.image(x_c)[inside], height[inside], atol=tol)
    np.testing.assert_allclose(side.image(y_c)[inside], px[inside], atol=tol)
    np.testing.assert_allclose(side.image(z_c)[inside], py[inside], atol=tol)
    # seen from above the north pole, the visible height is z
    top = GlobeProjection(grid, npix=npix, elev=90.0, azim=0.0)
    np.testing.assert_allclose(top.image(z_c)[inside], height[inside], atol=tol)
    assert np.all(np.isnan(side.image(z_c)[~inside]))


def test_frames_use_the_paper_colours():
    params, _ = Scene().params()
    grid, _, _ = make_grid(params, "planar")
    x = grid.cell_coords[..., 0]
    u = np.where(x < x.mean(), -2.0, 1.0)
    fr = FrameRenderer(grid)
    png = fr.render(u, t=0.0, energy=0.0, amplitude=3.0)
    assert png[:4] == b"\x89PNG"
    assert fr.im.get_cmap().name == "RdBu"
    assert fr.im.get_clim() == (-2.0, 2.0)  # symmetric about u = 0: white is flat
    rgba = fr.im.to_rgba(np.array([-2.0, 1.0]))
    assert rgba[0, 0] > rgba[0, 2] and rgba[1, 2] > rgba[1, 0]  # inward red, outward blue


def test_wavelength_rulers_are_true_to_scale():
    from gsh_pypde.explore.frames import draw_rulers

    params, _ = Scene().params()
    grid, _, _ = make_grid(params, "planar")
    fr = FrameRenderer(grid)
    u = np.sin(grid.cell_coords[..., 0])
    plain = fr.render(u, t=0.0, energy=0.0, amplitude=2.0)
    assert draw_rulers(fr, [(7.0, "measured 7 h", "black"), (9.0, "theory", "green")]) == 2
    bars = fr.ax_field.lines[-2:]
    # in the patch's own units (h): the bars are as long as the wavelengths they show
    assert [np.ptp(b.get_xdata()) for b in bars] == pytest.approx([7.0, 9.0], rel=1e-12)
    assert fr.render(u, t=0.0, energy=0.0, amplitude=2.0) != plain  # drawn over the field
    sphere = FrameRenderer(SphereSurfaceGrid(radius=40.0, lmax=16), npix=40)
    assert draw_rulers(sphere, [(8.0, "8 h", "black")]) == 1
    # the view has the radius 1: a length L at the disc's centre is L / R across
    assert np.ptp(sphere.ax_field.lines[-1].get_xdata()) == pytest.approx(8.0 / 40.0)


def test_blitted_frames_equal_fully_drawn_ones(rng):
    from matplotlib.image import imread

    params, _ = Scene().params()
    grid, _, _ = make_grid(params, "planar")
    fast = FrameRenderer(grid, t_span=100.0)
    full = FrameRenderer(grid, t_span=100.0, blit=False)
    history = []
    for i in range(6):
        # max |u| < 1.9 in every frame: the colour limit (rounded up) stays at 2
        u = 1.8 * np.sin(grid.cell_coords[..., 0]) + rng.normal(scale=0.02, size=grid.shape)
        energy = -1.0 - 0.01 * i
        history.append((20.0 * i, float(np.ptp(u)), energy))
        kw = {"t": 20.0 * i, "energy": energy, "amplitude": float(np.ptp(u))}
        a = imread(io.BytesIO(fast.render(u, history=history, **kw)))
        b = imread(io.BytesIO(full.render(u, history=history, **kw)))
        np.testing.assert_array_equal(a, b)  # same artists in the same order: same pixels
    assert fast.full_draws <= 3 and full.full_draws == 6  # the fast one did blit


# ---------------------------------------------------------------------- web app
def test_notebook_is_shipped_and_displays_the_explorer():
    nb = json.loads(notebook_path().read_text())
    code = "".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    assert "from gsh_pypde.explore import explorer" in code and "explorer()" in code
    assert nb["metadata"]["kernelspec"]["name"] == "python3"


def test_server_kernel_imports_this_gsh_pypde():
    import gsh_pypde
    from gsh_pypde.explore import server

    # the kernel must show this package's explorer, also from a source tree that is
    # not the installed one (a regression: the kernel imported the installed copy)
    root = server._environment()["PYTHONPATH"].split(os.pathsep)[0]
    assert (Path(root) / "gsh_pypde" / "__init__.py").resolve() == Path(
        gsh_pypde.__file__
    ).resolve()


def test_server_arguments_are_checked():
    with pytest.raises(ValueError, match="port"):
        start(port=0)
    with pytest.raises(ValueError, match="timeout"):
        start(timeout=0)


needs_voila = pytest.mark.skipif(
    not _has_module("voila"),
    reason='the web app needs the notebook extra (pip install ".[notebook]")',
)


def _answers(url: str) -> bool:
    """Whether an HTTP server answers at ``url`` (any status; no kernel is started)."""
    parts = urllib.parse.urlsplit(url)
    conn = http.client.HTTPConnection(parts.hostname, parts.port, timeout=5)
    try:
        conn.request("GET", "/voila/static/")
        return conn.getresponse().status < 500
    except OSError:
        return False
    finally:
        conn.close()


@needs_voila
def test_serve_reports_the_address_and_stops_on_interrupt():
    seen = []

    def ready(url):
        seen.append(url)
        assert _answers(url)  # the server is up at the reported address
        raise KeyboardInterrupt  # what Ctrl-C does in the terminal

    url = serve(on_ready=ready, timeout=60)
    assert seen == [url] and url.startswith("http://127.0.0.1:")
    assert not _answers(url)  # and gone after the interrupt


def _children(pid: int) -> list[int]:
    """PIDs of the direct children of ``pid`` (from /proc)."""
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended while we looked
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@needs_voila
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
@pytest.mark.parametrize(
    "signum", [signal.SIGTERM, pytest.param(signal.SIGHUP, marks=pytest.mark.slow)]
)
def test_explore_command_stops_its_server_on_sigterm_and_sighup(signum):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "gsh_pypde", "explore"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        cwd=Path(__file__).parents[1],
        start_new_session=True,
    )
    voila = None
    try:
        lines = []
        for line in proc.stdout:  # the command ends (EOF) if the server does not come up
            lines.append(line)
            if "running at http://" in line:
                break
        assert lines and "running at http://" in lines[-1], "".join(lines)
        (voila,) = _children(proc.pid)  # Voila, leader of its own process group
        assert os.getpgid(voila) == voila
        proc.send_signal(signum)  # what `kill` or a closed terminal does
        assert proc.wait(timeout=30) == 0
        deadline = time.monotonic() + 10  # killpg is asynchronous: let the kernel reap
        while _group_alive(voila) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _group_alive(voila), "Voila or its kernels outlived the command"
    finally:  # a failing run must not leave servers behind
        for group in (proc.pid, voila):
            if group is not None and _group_alive(group):
                os.killpg(group, signal.SIGKILL)
        proc.wait()


# ---------------------------------------------------------------------- browser
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")


def _browser_or_skip():
    if CHROMIUM is None or CHROMEDRIVER is None:
        pytest.skip("no headless browser: install Debian's chromium and chromium-driver")
    if not _has_module("selenium"):
        pytest.skip('the browser test needs Selenium (pip install ".[browser-test]")')
    if not _has_module("voila"):
        pytest.skip('the web app needs the notebook extra (pip install ".[notebook]")')
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    profile = tempfile.mkdtemp(prefix="gsh-chromium-")
    for arg in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1300,1150",
        f"--user-data-dir={profile}",
    ):
        options.add_argument(arg)
    return webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)


def _crop(driver, element) -> np.ndarray:
    """RGB pixels of an element in a fresh screenshot."""
    from matplotlib.image import imread

    shot = imread(io.BytesIO(driver.get_screenshot_as_png()), format="png")[..., :3]
    ratio = driver.execute_script("return window.devicePixelRatio") or 1
    r = element.rect
    x0, y0 = int(r["x"] * ratio), int(r["y"] * ratio)
    x1, y1 = int((r["x"] + r["width"]) * ratio), int((r["y"] + r["height"]) * ratio)
    return shot[y0:y1, x0:x1]


def _assert_drawn(pixels: np.ndarray) -> None:
    assert pixels.size > 0, "the element is not on the screenshot"
    ink = np.any(pixels < 0.9, axis=-1).mean()  # share of pixels that are not white
    # a drawn diagram has axes, labels, curves and tinted regions, but is not all ink
    assert 0.05 < ink < 0.98, f"share of non-white pixels {ink:.3f}"
    colours = np.unique((pixels * 15).round().reshape(-1, 3), axis=0)
    assert len(colours) > 20, f"only {len(colours)} colours: a blank or flat image"


def _save(driver, name: str) -> None:
    folder = os.environ.get("GSH_SCREENSHOT_DIR")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(Path(folder) / name))


def _squash(text: str) -> str:
    """Page text without white space (MathJax puts each symbol on its own line)."""
    return re.sub(r"\s+", "", text)


def _assert_typeset(driver) -> None:
    """MathJax has typeset the read-out, the slider labels and the glossary: its
    containers are on the page and no TeX source is left in their text."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    from gsh_pypde.explore.readout import GLOSSARY

    def count(selector: str) -> int:
        return len(driver.find_elements(By.CSS_SELECTOR, f"{selector} mjx-container"))

    # at least one formula per read-out row and slider label, one per glossary entry
    WebDriverWait(driver, 60).until(lambda d: count(".gsh-readout") >= 15)
    assert count(".widget-label") >= 4  # eta, nu, R/h, Sigma_e (and the ramp's range)
    assert count(".gsh-glossary") >= len(GLOSSARY)
    readout = driver.find_element(By.CSS_SELECTOR, ".gsh-readout").text
    assert "$" not in readout and "\\" not in readout, readout


def test_browser_explorer_draws_and_follows_the_slider():
    driver = _browser_or_skip()
    from selenium.common.exceptions import TimeoutException
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    server = start("127.0.0.1", timeout=60)
    try:
        driver.set_page_load_timeout(120)
        driver.get(server.url)
        wait = WebDriverWait(driver, 90)

        def readout_text(d) -> str:  # the table is redrawn on each change: find it anew
            return d.find_element(By.CSS_SELECTOR, ".gsh-readout").text

        wait.until(lambda d: "predicted phase" in readout_text(d))
        diagram = driver.find_element(By.CSS_SELECTOR, ".gsh-diagram")
        wait.until(lambda d: d.execute_script("return arguments[0].naturalWidth > 0", diagram))
        _save(driver, "explore_browser_loaded.png")
        before = _crop(driver, diagram)
        _assert_drawn(before)
        text0 = readout_text(driver)
        assert "hexagonal (Eq. 3)" in text0, text0  # the default scene, as set
        # MathJax typeset the formulas: the TeX is gone, its symbols are on the page
        _assert_typeset(driver)
        assert "η=0.328,ν=0.5,R/h=40,Σe=1" in _squash(text0), text0
        assert "λ=2π/kc=8.9" in _squash(text0), text0  # the wavelength law, typeset

        # a live run of the default sphere draws the film in red (inward) and blue (outward)
        driver.find_element(By.CSS_SELECTOR, ".gsh-run").click()

        def status(d) -> str:
            return d.find_element(By.CSS_SELECTOR, ".gsh-status").text

        wait.until(lambda d: "t = " in status(d))
        frame = driver.find_element(By.CSS_SELECTOR, ".gsh-frame")

        def frames_shown(d) -> int:
            m = re.search(r"\(frame (\d+)\)", status(d))
            return int(m.group(1)) if m else (10**9 if "finished" in status(d) else 0)

        wait.until(lambda d: frames_shown(d) >= 4)
        shares: list[tuple[float, float]] = []

        def red_and_blue(d) -> bool:
            px = _crop(d, frame)
            px = px[:, : int(0.43 * px.shape[1])]  # the field only, not its colour bar
            red = px[..., 0] - px[..., 2] > 0.2  # RdBu: red for u < 0, blue for u > 0
            blue = px[..., 2] - px[..., 0] > 0.2
            shares.append((float(red.mean()), float(blue.mean())))
            return min(shares[-1]) > 0.005

        # the first frames grow from faint noise (one CI run saw 4 % red, 0.2 % blue at
        # frame 4): wait until the growing pattern shows both colours
        try:
            wait.until(red_and_blue)
        except TimeoutException:
            pytest.fail(f"the run's frames never showed red and blue: {shares[-3:]}")
        _save(driver, "explore_browser_run.png")
        driver.find_element(By.CSS_SELECTOR, ".gsh-stop").click()
        wait.until(lambda d: status(d).startswith(("stopped", "finished")))
        assert status(driver).startswith("stopped"), status(driver)  # Stop ended the run

        # side by side: the flat film and the sphere, both drawn, then measured
        driver.find_element(By.CSS_SELECTOR, ".gsh-pair").click()
        wait.until(lambda d: "sphere: simulation against theory" in status(d))
        for name in ("flat", "sphere"):
            panel = driver.find_element(By.CSS_SELECTOR, f".gsh-pair-{name}")
            driver.execute_script("arguments[0].scrollIntoView()", panel)
            px = _crop(driver, panel)
            px = px[:, : int(0.43 * px.shape[1])]  # the field only, not its colour bar
            # on one colour scale the sphere's bumps (+U/3) are pale beside its dimples
            # (-2U/3): count any clear tint, 0.1 of the red-blue difference
            red = (px[..., 0] - px[..., 2] > 0.1).mean()
            blue = (px[..., 2] - px[..., 0] > 0.1).mean()
            assert min(red, blue) > 0.005, (name, red, blue)  # a pattern, not a blank
        assert "flat: simulation against theory" in status(driver)
        # the comparison's formulas (2 pi eta^(-1/3), 2 pi/k_c, U_L or U_H) are typeset too
        wait.until(
            lambda d: len(d.find_elements(By.CSS_SELECTOR, ".gsh-status mjx-container")) >= 6
        )
        assert "$" not in status(driver), status(driver)
        _save(driver, "explore_browser_side_by_side.png")

        # drag the Sigma_e slider to its right end (10 > 4 kappa^2/c1^2 = 7.07)
        handle = driver.find_element(By.CSS_SELECTOR, ".gsh-sigma .noUi-handle")
        ActionChains(driver).click_and_hold(handle).move_by_offset(600, 0).release().perform()
        wait.until(lambda d: "labyrinth (Eq. 3)" in readout_text(d))
        assert "Σe=10" in _squash(readout_text(driver))  # the slider's right end, typeset
        wait.until(lambda d: np.abs(_crop(d, diagram) - before).max() > 0.2)  # marker moved
        _assert_drawn(_crop(driver, diagram))
        _save(driver, "explore_browser_slider.png")
    finally:
        driver.quit()
        server.stop()
