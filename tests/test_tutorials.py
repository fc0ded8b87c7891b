"""Run every tutorial as a script (small sizes) and check the one number it reports.

Each tutorial in ``tutorials/`` ends by printing ``RESULT: name = value`` lines. Here it
runs in a subprocess with ``GSH_TUTORIAL_FAST=1`` (smaller sizes) and its figures go to
a temporary directory. A timeout, a crash or a non-zero exit code fails the test; so
does a missing RESULT line.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

TUTORIALS = Path(__file__).resolve().parent.parent / "tutorials"

#: Per-tutorial limit. The FAST runs take 3-40 s here (2 shared cores); the margin is
#: for a busy machine, not for slow code.
TIMEOUT_S = 240

_RESULT = re.compile(r"^RESULT: (\w+) = (.+)$", re.MULTILINE)


def run_tutorial(name: str, tmp_path: Path) -> dict[str, str]:
    """Execute ``tutorials/<name>`` and return its RESULT values (as strings)."""
    env = dict(os.environ)
    env.update(
        GSH_TUTORIAL_FAST="1",
        GSH_TUTORIAL_FIGDIR=str(tmp_path / "figures"),
        MPLBACKEND="Agg",
        OMP_NUM_THREADS="1",
        NUMBA_NUM_THREADS="1",
        OPENBLAS_NUM_THREADS="1",
    )
    env.pop("GSH_TUTORIAL_LIVE", None)
    try:
        proc = subprocess.run(
            [sys.executable, str(TUTORIALS / name)],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
    except subprocess.TimeoutExpired as err:
        pytest.fail(f"{name} did not finish within {TIMEOUT_S} s:\n{err.stdout}\n{err.stderr}")
    # returncode < 0 means killed by a signal: that is a failure as well
    if proc.returncode != 0:
        pytest.fail(
            f"{name} exited with {proc.returncode}\n--- stdout\n{proc.stdout[-4000:]}\n"
            f"--- stderr\n{proc.stderr[-4000:]}"
        )
    results = dict(_RESULT.findall(proc.stdout))
    if not results:
        pytest.fail(f"{name} printed no RESULT line\n{proc.stdout[-4000:]}")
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
    }
    assert {p.name for p in TUTORIALS.glob("[0-9]*.py")} == tested


def test_01_planar_wavelength(tmp_path):
    res = run_tutorial("01_planar_wavelength.py", tmp_path)
    # FAST: 8 wavelengths per side, box resolution lambda/L = 12 %; the parabola
    # refinement of the structure-factor peak measured 1.7 % there (0.7 % at 16)
    assert float(res["max_rel_dev"]) < 0.05
    # three etas over a decade: the exponent -1/3 to within 0.02
    assert abs(float(res["slope"]) + 1 / 3) < 0.02
    assert (tmp_path / "figures" / "01_wavelength.png").is_file()


def test_02_material_to_gsh(tmp_path):
    res = run_tutorial("02_material_to_gsh.py", tmp_path)
    # Fig. 1d-f: hexagons, bistable, labyrinths (Eq. 3 at the assumed Sigma_e = 0.4)
    assert res["phases"] == "hexagonal,bistable,labyrinth"
    # the re-derived normal form: A = 1 exactly at the planar onset (printed in 6 digits)
    assert float(res["A_planar_onset"]) == pytest.approx(1.0, abs=1e-6)
    assert (tmp_path / "figures" / "02_phase_diagram.png").is_file()


def test_03_patterns_on_a_sphere(tmp_path):
    res = run_tutorial("03_patterns_on_a_sphere.py", tmp_path)
    labels = res["labels"].split(",")
    # FAST runs the two clear-cut scenes: Fig. S1 hexagons and labyrinths at Sigma_e = 3
    assert labels == ["hexagonal", "labyrinth"]
    assert (tmp_path / "figures" / "03_sphere_patterns.png").is_file()


def test_04_hysteresis(tmp_path):
    res = run_tutorial("04_hysteresis.py", tmp_path)
    # up branch hexagons, down branch labyrinths at the same stress in the bistable band
    assert res["hysteresis_seen"] == "True"
    assert (tmp_path / "figures" / "04_hysteresis.png").is_file()


def test_05_speed_vs_accuracy(tmp_path):
    res = run_tutorial("05_speed_vs_accuracy.py", tmp_path)
    # default settings against the converged reference over a short run: measured
    # 6e-6 (energy) and 5e-5 (amplitude) in FAST mode (1e-7 and 5e-6 at the default
    # sizes); the bounds leave a factor 15-20 for other platforms and FFT libraries
    assert 0 <= float(res["default_energy_error"]) < 1e-4
    assert 0 <= float(res["default_amplitude_error"]) < 1e-3
    assert (tmp_path / "figures" / "05_table.md").is_file()
