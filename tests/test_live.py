"""Live view and movies: frames drawn at the tracker's times, in the paper's colours,
shown in a notebook, a window or a movie file that decodes with the expected frames."""

from __future__ import annotations

import importlib.util
import io
import sys
from functools import partial

import numpy as np
import pytest
from PIL import Image

from gsh_pypde import GSHParameters, live
from gsh_pypde.cli import main
from gsh_pypde.live import LiveView, MovieFile, WindowDisplay, movie_view
from gsh_pypde.pde import GSHPDE
from gsh_pypde.workflows.run import RunConfig, run_scene
from gsh_pypde.workflows.simulate import SolverOptions, evolve, make_grid, random_state

# a small planar patch: 4 wavelengths at 8 points per wavelength = 32^2
SMALL = {"scene": {"eta": 0.328, "R_over_h": 40, "sigma_e": 1.0}, "size": 35.6, "n": 32}
PARAMS = GSHParameters.from_dimensionless(eta=0.328, kappa=1 / 40, sigma_e=1.0)


def _run(grid, tracker, t_end=100.0):
    eq = tracker.pde
    state = random_state(grid, 0.1, 0)
    return evolve(eq, state, (0.0, t_end), SolverOptions(tolerance=1e-3), trackers=[tracker])


def test_live_view_draws_a_frame_at_each_interrupt():
    grid, _, _ = make_grid(PARAMS, "planar", size=35.6, n=32)
    view = LiveView(GSHPDE(PARAMS), interrupts=25.0, display="none", dpi=60, t_span=100.0)
    evo = _run(grid, view)
    assert evo.status == "finished"
    # interrupts at t = 0, 25, 50, 75, 100: one frame each, with its row of the series
    assert view.frames == 5 and [r["t"] for r in view.data] == [0.0, 25.0, 50.0, 75.0, 100.0]
    assert view.last.shape == (round(3.6 * 60), round(8.4 * 60), 4)
    r = view.renderer
    last = view.data[-1]
    assert r.title.get_text() == (
        f"t = 100   F = {last['energy']:.4g}   U = max u - min u = {last['amplitude']:.3g} h"
    )
    np.testing.assert_array_equal(r.line_u.get_xdata(), [0.0, 25.0, 50.0, 75.0, 100.0])
    assert last["amplitude"] == pytest.approx(np.ptp(evo.state.data))  # the series' U
    assert r.ax_hist.get_ylabel() == "U = max u - min u  [h]"
    lo, hi = r.mappable.get_clim()
    assert lo == -hi and hi >= np.abs(evo.state.data).max()  # symmetric, holds the field


@pytest.mark.filterwarnings("ignore:lmax = 24 is below")  # coarse on purpose: speed
def test_live_view_on_a_sphere_is_a_shaded_globe():
    grid = make_grid(PARAMS, "sphere", lmax=24)[0]
    view = LiveView(GSHPDE(PARAMS), interrupts=50.0, display="none", dpi=50)
    _run(grid, view, t_end=50.0)
    assert view.frames == 2 and view.renderer.kind == "sphere"
    picture = view.renderer.im.get_array()
    assert picture.shape[-1] == 4 and picture[0, 0, 3] == 0  # RGBA, transparent corners
    centre = picture[picture.shape[0] // 2, picture.shape[1] // 2]
    assert centre[3] == 1 and centre[:3].max() < 1  # opaque and shaded


def test_window_without_a_display_says_so_and_the_run_goes_on(monkeypatch, caplog):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    window = WindowDisplay()
    assert not window.available and "no graphical display" in window.reason
    assert "no window" in caplog.text
    window.show(np.zeros((4, 4, 4)))  # nothing to show it in: no error
    window.wait()  # returns at once
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    assert "not a GUI backend" in WindowDisplay().reason


def test_display_choices_are_checked(monkeypatch):
    eq = GSHPDE(PARAMS)
    with pytest.raises(ValueError, match="display"):
        LiveView(eq, display="projector")
    with pytest.raises(ValueError, match="IPython kernel"):
        LiveView(eq, display="notebook")
    with pytest.raises(ValueError, match="dpi"):
        LiveView(eq, display="none", dpi=1000)
    with pytest.raises(ValueError, match=".mp4 or .gif"):
        MovieFile("movie.avi")
    with pytest.raises(ValueError, match="frames"):
        movie_view(eq, "m.gif", t_end=10.0, frames=0)


@pytest.mark.skipif(importlib.util.find_spec("ipywidgets") is None, reason="needs ipywidgets")
def test_notebook_display_updates_an_image_widget(monkeypatch, capsys):
    monkeypatch.setattr(live, "in_kernel", lambda: True)
    grid, _, _ = make_grid(PARAMS, "planar", size=35.6, n=32)
    view = LiveView(GSHPDE(PARAMS), interrupts=50.0, display="notebook", dpi=40)
    _run(grid, view)
    widget = view.display.widget
    assert view.display.frames == 3 and widget.value[:4] == b"\x89PNG"
    width, height = Image.open(io.BytesIO(widget.value)).size
    assert (width, height) == (round(8.4 * 40), round(3.6 * 40))


@pytest.mark.skipif(
    importlib.util.find_spec("IPython") is None,
    reason="a notebook display needs IPython (any Jupyter kernel has it; the notebook extra)",
)
def test_notebook_display_without_ipywidgets_updates_one_output(monkeypatch):
    monkeypatch.setitem(sys.modules, "ipywidgets", None)  # import ipywidgets fails
    display = live.NotebookDisplay()
    assert display.widget is None
    calls = []

    class Handle:  # what IPython's display(..., display_id=True) returns in a kernel
        def update(self, obj):
            calls.append(("update", obj))

    def fake_display(obj, display_id=False):
        calls.append(("display", obj, display_id))
        return Handle()

    display._display = fake_display
    frame = np.zeros((8, 8, 4), dtype=np.uint8)
    for _ in range(3):
        display.show(frame)
    # one output shown once and then updated in place, not one output per frame
    assert [c[0] for c in calls] == ["display", "update", "update"] and calls[0][2] is True
    assert calls[1][1].data[:4] == b"\x89PNG" and display.frames == 3


def _gif_frames(path):
    with Image.open(path) as im:
        n = im.n_frames
        for k in range(n):  # decode every frame
            im.seek(k)
            im.convert("RGB").load()
        return n, im.size


def test_gif_movie_of_a_run_has_one_frame_per_fixed_time(tmp_path):
    path = tmp_path / "movie.gif"
    cfg = RunConfig(**SMALL, t_end=100.0, steady_rtol=0)
    factory = partial(movie_view, movie=path, t_end=100.0, frames=4, dpi=40)
    run_scene(cfg, None, trackers=[factory])
    n, size = _gif_frames(path)
    assert n == 5 and size == (round(8.4 * 40), round(3.6 * 40))  # t = 0, 25, 50, 75, 100
    with pytest.raises(ValueError, match="neither a py-pde tracker"):
        run_scene(cfg, None, trackers=["live"])


@pytest.mark.skipif(
    importlib.util.find_spec("imageio_ffmpeg") is None,
    reason='MP4 movies need the movie extra (pip install ".[movie]")',
)
def test_mp4_movie_from_the_command_line_decodes(tmp_path):
    import imageio_ffmpeg

    out = tmp_path / "run"
    args = ["run", "--eta", "0.328", "--R-over-h", "40", "--sigma-e", "1", "--size", "35.6"]
    args += ["--n", "32", "--t-end", "60", "--no-steady", "--quiet", "--out", str(out)]
    assert main([*args, "--movie", "--movie-frames", "6", "--fps", "5"]) == 0
    frames = imageio_ffmpeg.read_frames(str(out / "movie.mp4"))
    meta = next(frames)
    decoded = [np.frombuffer(f, dtype=np.uint8) for f in frames]
    assert len(decoded) == 7 and meta["fps"] == 5  # t = 0, 10, ..., 60
    assert meta["size"] == (1008, 432)  # 8.4 x 3.6 in at 120 dpi
    assert all(f.size == 1008 * 432 * 3 for f in decoded)
    assert main([*args, "--movie", str(tmp_path / "m.avi")]) == 2  # refused before running


def test_movie_frames_share_one_colour_scale_and_name_the_scene():
    grid, _, _ = make_grid(PARAMS, "planar", size=35.6, n=32)
    eq = GSHPDE(PARAMS)
    shown = []

    class Collect:  # a display that keeps the colour limit of each frame it is given
        def show(self, rgba):
            shown.append((view.renderer.mappable.get_clim(), view.renderer.title.get_text()))

        def close(self):
            pass

    view = movie_view(eq, Collect(), t_end=600.0, frames=4, dpi=30)
    evo = _run(grid, view, t_end=600.0)
    # the noise decays, then the pattern grows: U changes by more than a factor 2
    # between frames, so a scale following the field would change (steps of <= 26 %)
    amplitudes = [r["amplitude"] for r in view.data]
    assert max(amplitudes) > 2 * min(amplitudes)
    assert len(shown) == 5 and view.frames == 5
    limits = {clim for clim, _ in shown}
    assert len(limits) == 1, limits  # one scale for the whole movie
    ((lo, hi),) = limits
    big = np.abs(evo.state.data).max()
    # the limit holds the largest field and is its max|u| rounded up by at most 26 %
    # (the E10 series of FrameRenderer), so the colours stay saturated
    assert lo == -hi and big <= hi <= 1.26 * big
    for k, (_, title) in enumerate(shown):
        assert title.startswith(f"t = {150 * k:.0f} ")  # the frames in time order
        assert "planar patch: eta = 0.328, nu = 0.5, R/h = 40, Sigma_e = 1" in title
    # a live view (not a movie) still follows the field
    follow = LiveView(eq, interrupts=150.0, display="none", dpi=30)
    _run(grid, follow, t_end=600.0)
    assert follow.renderer.mappable.get_clim()[1] == hi  # the same end state, same limit
    with pytest.raises(ValueError, match="vmax"):
        LiveView(eq, display="none", vmax=-1.0)
