"""Property-based fuzzing of the workflow APIs and CLIs with bad input: a ValueError (exit
status 2 on the CLI) naming the problem, never a traceback."""

from __future__ import annotations

import contextlib
import io

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gsh_pypde.cli import main
from gsh_pypde.workflows.run import RunConfig
from gsh_pypde.workflows.scans import ScanSpec
from gsh_pypde.workflows.sweeps import SweepSpec

junk = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**6), 10**6),
    st.text(max_size=4),
    st.none(),
    st.booleans(),
)


@settings(max_examples=150, deadline=None)
@given(
    key=st.sampled_from(["t_end", "tolerance", "dt", "size", "n", "seed", "noise", "geometry",
                         "scheme", "dealias", "steady_rtol", "accuracy", "max_wall"]),
    value=junk,
)  # fmt: skip
def test_run_config_fuzz(key, value):
    """Junk is refused with a message naming the setting; what is accepted is stored."""
    try:
        config = RunConfig(**{key: value})
    except ValueError as err:
        assert key in str(err), err
    except TypeError as err:  # pragma: no cover - a type slipped through validation
        pytest.fail(f"TypeError instead of ValueError for {key}={value!r}: {err}")
    else:
        # the geometry's options are kept in geometry_options (the registry's dataclass)
        where = config.geometry_options if key in ("size", "n") else config
        assert getattr(where, key) == value


@settings(max_examples=150, deadline=None)
@given(
    key=st.sampled_from(["eta", "nu", "c1", "R_over_h", "t_relax", "t_min", "kick", "noise",
                         "tolerance", "steady_rtol", "geometry", "down_start"]),
    value=junk,
)  # fmt: skip
def test_sweep_spec_fuzz(key, value):
    """Junk is refused with a message naming the setting (or, for the material and the
    curvature, the parameter it feeds); what is accepted is stored."""
    try:
        spec = SweepSpec(**{key: value})
    except ValueError as err:
        names = {key, "kappa"} if key == "R_over_h" else {key}
        assert any(n in str(err) for n in names), err
    except TypeError as err:  # pragma: no cover
        pytest.fail(f"TypeError instead of ValueError for {key}={value!r}: {err}")
    else:
        if key == "t_min" and value is None:  # None: the default, which follows t_relax
            assert spec.t_min == min(3000.0, spec.t_relax)
        else:
            assert getattr(spec, key) == value


@settings(max_examples=100, deadline=None)
@given(
    key=st.sampled_from(["R_over_h", "sigma_e", "eta", "nu", "c1", "t_end", "tolerance", "seed",
                         "geometry", "size", "lmax", "noise"]),
    value=st.one_of(junk, st.lists(junk, max_size=3)),
)  # fmt: skip
def test_scan_spec_fuzz(key, value):
    """Junk is refused with a message naming the setting (or the geometry it does not
    apply to); what is accepted is stored (sequences as tuples of floats)."""
    option = key in ("size", "lmax")  # the geometry's options, kept in geometry_options
    given = {"geometry_options": {key: value}} if option else {key: value}
    try:
        spec = ScanSpec(**{"R_over_h": [40.0], "sigma_e": [1.0], **given})
    except ValueError as err:
        assert key in str(err) or "geometry" in str(err), err
    except TypeError as err:  # pragma: no cover
        pytest.fail(f"TypeError instead of ValueError for {key}={value!r}: {err}")
    else:
        stored = spec.geometry_options.get(key) if option else getattr(spec, key)
        if isinstance(stored, tuple):
            assert stored == tuple(
                float(v) for v in (value if isinstance(value, list) else [value])
            )
        else:
            assert stored == value


def _cli(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(argv)
    return status, err.getvalue()


@settings(max_examples=25, deadline=None)
@given(
    flag=st.sampled_from(["--tolerance", "--dt", "--size", "--n", "--seed",
                          "--noise", "--geometry", "--accuracy", "--dealias", "--sigma-e"]),
    value=st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.text(alphabet="-0123456789.eanix", max_size=5)),
)  # fmt: skip
@pytest.mark.slow  # 4 s; the other fuzz tests stay
def test_run_cli_fuzz(tmp_path_factory, flag, value):
    """Bad values exit 2 with one line; values that happen to be valid run a tiny scene
    (t_end 1 on an 8-point grid) and exit 0 or 1. (--t-end itself is not fuzzed: a huge
    valid t_end is a legitimately long run.)"""
    out = tmp_path_factory.mktemp("fuzz")
    argv = ["run", "--eta", "0.328", "--t-end", "1", "--n", "8", "--quiet", "--out", str(out)]
    if flag == "--n":
        argv[argv.index("--n") + 1] = value
    else:
        argv += [flag, value]
    status, err = _cli(argv)
    assert "Traceback" not in err
    if status == 2:
        assert len(err.strip().splitlines()) == 1, err
    else:
        assert status in (0, 1)


@settings(max_examples=40, deadline=None)
@given(
    cmd=st.sampled_from(["sweep", "scan"]),
    flag=st.sampled_from(["--R-over-h", "--eta", "--nu", "--c1", "--tolerance", "--seed"]),
    value=st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=4)),
)  # fmt: skip
def test_sweep_scan_cli_bad_values(tmp_path_factory, cmd, flag, value):
    """Only the parsing and validation are fuzzed: a deliberately invalid --t-end/--t-relax
    makes every otherwise valid command stop at validation with exit status 2."""
    out = tmp_path_factory.mktemp("fuzz")
    stop = ["--t-relax", "-1"] if cmd == "sweep" else ["--t-end", "-1"]
    status, err = _cli([cmd, flag, value, *stop, "--quiet", "--out", str(out)])
    assert status == 2 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
