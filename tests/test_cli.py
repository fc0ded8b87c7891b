"""The ``gsh-pypde params`` command: output, JSON keys, bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gsh_pypde.cli import main
from gsh_pypde.parameters import GSHParameters

ATTRIBUTES = (
    "gamma0 gamma2 a b c Gamma1 Gamma2 eta nu kappa sigma_e c1 k_c wavelength A B u_star "
    "phase phase_normal_form critical_stress gamma0_onset_corrected validity"
).split()


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_default_scene(capsys):
    status, out, err = run(capsys, "params")
    assert status == 0
    assert "default scene" in out and "hexagonal" in out and "wavelength" in out
    assert err == ""


def test_json_keys_and_values(capsys):
    status, out, _ = run(
        capsys, "params", "--eta", "0.328", "--R-over-h", "40", "--sigma-e", "1", "--json"
    )
    assert status == 0
    d = json.loads(out)
    assert set(ATTRIBUTES) <= set(d)
    p = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=1 / 40, sigma_e=1.0)
    for key in ("gamma0", "a", "b", "c", "Gamma1", "Gamma2", "wavelength"):
        assert d[key] == pytest.approx(getattr(p, key), rel=1e-15), key
    assert d["A"] == pytest.approx(p.normal_form.A) and d["phase"] == "hexagonal"
    assert d["warnings"] == []


def test_physical_flags(capsys):
    status, out, _ = run(
        capsys,
        "params",
        *("--E-film", "2100", "--E-substrate", "230", "--radius", "20", "--thickness", "0.375"),
        *("--sigma-e", "0.5", "--json"),
    )
    d = json.loads(out)
    assert status == 0
    assert d["eta"] == pytest.approx(3 * 230 / 2100) and d["kappa"] == pytest.approx(0.375 / 20)
    assert d["critical_stress"] < 0


def test_raw_coefficients_and_planar(capsys):
    status, out, _ = run(capsys, "params", "--gamma0", "-0.08", "--a", "0.0151", "--c", "0.0095")
    assert status == 0 and "raw coefficients, planar" in out
    status, out, _ = run(capsys, "params", "--eta", "0.1", "--json")
    assert json.loads(out)["kappa"] == 0.0 and json.loads(out)["phase"] == "flat"


def test_validity_warning_is_reported(capsys):
    status, out, err = run(capsys, "params", "--eta", "0.05", "--kappa", "0.05")
    assert status == 0 and "UNRELIABLE" in out and "warning" in err
    status, out, _ = run(capsys, "params", "--eta", "0.05", "--kappa", "0.05", "--json")
    assert json.loads(out)["warnings"] and json.loads(out)["validity_ok"] is False


BAD = [
    (["--eta", "5"], "eta"),
    (["--eta", "abc"], "--eta"),
    (["--eta", "nan"], "--eta"),
    (["--eta", "0.3", "--nu", "0.7"], "nu"),
    (["--eta", "0.3", "--R-over-h", "0.5"], "R_over_h"),
    (["--eta", "0.3", "--kappa", "0.1", "--R-over-h", "40"], "curvature"),
    (["--E-film", "1", "--E-substrate", "2"], "E_substrate"),
    (["--E-film", "1"], "E_film"),
    (["--eta", "0.3", "--radius", "20"], "thickness"),
    (["--eta", "0.3", "--radius", "1", "--thickness", "2"], "radius"),
    (["--eta", "0.3", "--c1", "-1"], "c1"),
    (["--eta", "0.3", "--sigma-e", "-3"], "sigma_e"),
    (["--gamma0", "0.1", "--a", "0", "--c", "1"], "gamma0"),
    (["--gamma0", "-0.1", "--a", "0"], "c"),
    (["--bogus"], "unrecognized"),
]


@pytest.mark.parametrize(("argv", "match"), BAD)
def test_bad_input_exit_2_one_line(capsys, argv, match):
    status, out, err = run(capsys, "params", *argv)
    assert status == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and match in err
    assert "Traceback" not in err


@settings(max_examples=60, deadline=None)
@given(
    flag=st.sampled_from(["--eta", "--nu", "--kappa", "--R-over-h", "--sigma-e", "--c1"]),
    value=st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=4)),
)
def test_fuzz_cli_never_tracebacks(flag, value):
    """Any single flag value: status 0 or 2, and never a traceback."""
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(
            ["params", "--eta", "0.3", flag, value] if flag != "--eta" else ["params", flag, value]
        )
    assert status in (0, 2)
    assert "Traceback" not in err.getvalue()
    if status == 2:
        assert len(err.getvalue().strip().splitlines()) == 1


def test_console_script_subprocess():
    """The installed entry point: exit status 2 and one stderr line, no traceback."""
    proc = subprocess.run(
        [sys.executable, "-m", "gsh_pypde.cli", "params", "--eta", "-1"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "eta" in proc.stderr


def test_demo_main_job(tmp_path, capsys):
    """The README's main job: a sphere R/h = 40 forms inward hexagons and a figure."""
    status = main(["demo", "--out", str(tmp_path), "--quiet"])
    out, _ = capsys.readouterr()
    assert status == 0 and "morphology hexagonal" in out
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["morphology"]["inward"] and s["u_min"] < -1.5 * s["u_max"]
    assert (tmp_path / "field.png").stat().st_size > 10_000


def test_exit_statuses_of_main_match_the_contract():
    """main's own exit statuses (kept there so that exiting imports no workflow) are
    those of the run contract."""
    from gsh_pypde.cli import _EXIT
    from gsh_pypde.workflows.monitor import EXIT_CODES

    assert all(EXIT_CODES[k] == v for k, v in _EXIT.items())


def test_ctrl_c_while_the_command_starts_is_one_line(tmp_path):
    """Regression: Ctrl-C while py-pde, numba and SciPy were being imported (the first
    seconds of every command) printed a KeyboardInterrupt traceback. The console script
    handles signals before it imports the package. The import takes over a second here,
    so a signal after 0.5 s arrives during it."""
    import signal
    import subprocess
    import sys
    import time

    code = "import sys; from gsh_pypde_console import main; sys.exit(main())"
    argv = [sys.executable, "-c", code, "run", "--out", str(tmp_path / "o"), "--quiet"]
    proc = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and "Ctrl-C" in err
