"""Run every tutorial as a notebook (small sizes) and check the one number it reports.

Each tutorial in ``tutorials/`` is a jupytext percent script that ends by printing
``RESULT: name = value`` lines. Here it becomes a notebook (jupytext) and runs cell by
cell in a fresh kernel (nbclient, :func:`gsh_pypde.tools.notebooks.execute_script`)
with ``GSH_TUTORIAL_FAST=1`` (smaller sizes); its figures go to a temporary directory
and inline into the notebook. A cell that raises, the time limit, or a missing RESULT
line fails the test.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

pytest.importorskip("jupytext", reason='the tutorial tests need pip install ".[tutorials]"')
pytest.importorskip("nbclient", reason='the tutorial tests need pip install ".[tutorials]"')

from gsh_pypde.tools.notebooks import NotebookError, execute_script, stream_text  # noqa: E402

TUTORIALS = Path(__file__).resolve().parent.parent / "tutorials"

#: Per-tutorial limit. The FAST notebooks take 4-20 s here (2 shared cores, kernel
#: start included); the margin is for a busy machine, not for slow code.
TIMEOUT_S = 240

_RESULT = re.compile(r"^RESULT: (\w+) = (.+)$", re.MULTILINE)


def run_tutorial(name: str, tmp_path: Path) -> dict[str, str]:
    """Execute ``tutorials/<name>`` as a notebook and return its RESULT values."""
    env = {"GSH_TUTORIAL_FAST": "1", "GSH_TUTORIAL_FIGDIR": str(tmp_path / "figures")}
    try:
        nb, _ = execute_script(TUTORIALS / name, cwd=tmp_path, env=env, timeout=TIMEOUT_S)
    except NotebookError as err:
        pytest.fail(str(err))
    text = stream_text(nb)
    results = dict(_RESULT.findall(text))
    if not results:
        pytest.fail(f"{name} printed no RESULT line\n{text[-4000:]}")
    figures = [
        out
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.get("outputs", [])
        if "image/png" in out.get("data", {})
    ]
    if not figures:
        pytest.fail(f"{name} showed no figure inline")
    return results


def test_tutorials_are_all_tested():
    """A new tutorial must get a test here."""
    tested = {
        "01_planar_wavelength.py",
        "02_material_to_gsh.py",
        "03_patterns_on_a_sphere.py",
        "04_hysteresis.py",
        "05_speed_vs_accuracy.py",
        "06_torus.py",  # executed and checked in tests/test_torus.py
        "07_meshes.py",  # executed and checked in tests/test_mesh_workflow.py
    }
    assert {p.name for p in TUTORIALS.glob("[0-9]*.py")} == tested


@pytest.mark.slow  # the docs build runs every tutorial in FAST mode as well
def test_01_planar_wavelength(tmp_path):
    res = run_tutorial("01_planar_wavelength.py", tmp_path)
    # FAST: 8 wavelengths per side, box resolution lambda/L = 12 %; the parabola
    # refinement of the structure-factor peak measured 1.7 % there (0.7 % at 16)
    assert float(res["max_rel_dev"]) < 0.05
    # three etas over a decade: the exponent -1/3 to within 0.02
    assert abs(float(res["slope"]) + 1 / 3) < 0.02
    assert (tmp_path / "figures" / "01_wavelength.png").is_file()


@pytest.mark.slow  # the docs build runs every tutorial in FAST mode as well
def test_02_material_to_gsh(tmp_path):
    res = run_tutorial("02_material_to_gsh.py", tmp_path)
    # Fig. 1d-f: hexagons, bistable, labyrinths (Eq. 3 at the assumed Sigma_e = 0.4)
    assert res["phases"] == "hexagonal,bistable,labyrinth"
    # the re-derived normal form: A = 1 exactly at the planar onset (printed in 6 digits)
    assert float(res["A_planar_onset"]) == pytest.approx(1.0, abs=1e-6)
    assert (tmp_path / "figures" / "02_phase_diagram.png").is_file()
    # c1 fitted to observations generated at 0.0188: inside its own 95 % interval
    lo, hi = (float(x) for x in res["c1_interval"].split(","))
    assert lo < float(res["c1_fit"]) < hi and lo <= 0.0188 <= hi
    assert (tmp_path / "figures" / "02_fit_c1.png").is_file()


@pytest.mark.slow  # 14 s; the docs build runs every tutorial in FAST mode as well
def test_03_patterns_on_a_sphere(tmp_path):
    res = run_tutorial("03_patterns_on_a_sphere.py", tmp_path)
    labels = res["labels"].split(",")
    # FAST runs the two clear-cut scenes: Fig. S1 hexagons and labyrinths at Sigma_e = 3
    assert labels == ["hexagonal", "labyrinth"]
    assert (tmp_path / "figures" / "03_sphere_patterns.png").is_file()


@pytest.mark.slow  # 20 s; the docs build runs every tutorial in FAST mode as well
def test_04_hysteresis(tmp_path):
    res = run_tutorial("04_hysteresis.py", tmp_path)
    # up branch hexagons, down branch labyrinths at the same stress in the bistable band
    assert res["hysteresis_seen"] == "True"
    assert (tmp_path / "figures" / "04_hysteresis.png").is_file()


@pytest.mark.slow  # the docs build runs every tutorial in FAST mode as well
def test_05_speed_vs_accuracy(tmp_path):
    res = run_tutorial("05_speed_vs_accuracy.py", tmp_path)
    # default settings against the converged reference over a short run: measured
    # 6e-6 (energy) and 5e-5 (amplitude) in FAST mode (1e-7 and 5e-6 at the default
    # sizes); the bounds leave a factor 15-20 for other platforms and FFT libraries
    assert 0 <= float(res["default_energy_error"]) < 1e-4
    assert 0 <= float(res["default_amplitude_error"]) < 1e-3
    assert (tmp_path / "figures" / "05_table.md").is_file()


@pytest.mark.slow  # the docs build runs every tutorial in FAST mode as well
def test_a_failing_cell_or_the_time_limit_fails_the_notebook(tmp_path):
    """The runner above must not count a crash or a hang as a pass."""
    bad = tmp_path / "bad.py"
    bad.write_text('# %%\nprint("RESULT: x = 1")\n\n# %%\nraise RuntimeError("broken cell")\n')
    with pytest.raises(NotebookError, match="broken cell"):
        execute_script(bad, timeout=120)
    slow = tmp_path / "slow.py"
    slow.write_text("# %%\nimport time\n\ntime.sleep(30)\n")
    with pytest.raises(NotebookError, match="not finished within 3 s"):
        execute_script(slow, timeout=3)
