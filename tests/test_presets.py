"""Presets: every named scene ends in the morphology it promises, in its short form."""

from __future__ import annotations

import json
import math
import warnings

import pytest

import gsh_pypde
from gsh_pypde import theory
from gsh_pypde.cli import main
from gsh_pypde.morphology import LABELS
from gsh_pypde.parameters import SCENE_KEYS, params_from_scene
from gsh_pypde.presets import (
    PRESETS,
    SETTING_KEYS,
    SHORT_KEYS,
    Preset,
    apply_preset,
    get_preset,
    list_presets,
)
from gsh_pypde.workflows.run import RunConfig, run_scene

#: Presets whose pattern needs the paper's full time (no short form is possible): the
#: inner stripes of SI Fig. S2b form between t = 6000 and 20000 (50 s here); and those
#: whose short check takes 4-13 s on a quiet machine, run with the slow tests to keep
#: the default run under its time budget (the default run keeps one of each kind:
#: flat film, sphere, torus, the experiment fig1d).
SLOW = {"fig-s2b", "fig1e", "fig1f", "bistable", "stress-labyrinth", "fig-s1"}


def _params(preset: Preset):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # regime notes of scenes far from onset
        return params_from_scene(preset.scene)


def _run(preset: Preset):
    config = RunConfig(**preset.run_settings(short=True))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scene(config, out=None)


def _cases():
    for p in list_presets():
        marks = [pytest.mark.slow] if p.name in SLOW else []
        yield pytest.param(p.name, marks=marks, id=p.name)


# ---------------------------------------------------------------------- the runs
@pytest.mark.parametrize("name", list(_cases()))
def test_preset_ends_in_its_expected_morphology(name):
    preset = get_preset(name)
    result = _run(preset)
    assert result.status in ("finished", "steady"), result.summary["message"]
    morph = result.summary["morphology"]
    assert morph["label"] == preset.expect, (name, morph.get("hexagonal_share"), morph)
    if preset.expect == "hexagonal" and "inward" in morph:
        # the paper: hexagons on a curved film always buckle inward
        assert morph["inward"] is True
    if preset.settings["geometry"] == "torus":
        _check_torus_regions(preset, morph["regions"])


def _check_torus_regions(preset: Preset, regions: dict) -> None:
    """SI Fig. S2: hexagons in both regions (S2a); labyrinths first in the inner saddle
    region while the outer region keeps its hexagons (S2b)."""
    if preset.expect == "hexagonal":
        assert {r["label"] for r in regions.values()} == {"hexagonal"}
    else:
        assert regions["outer"]["label"] == "hexagonal"
        assert regions["inner"]["label"] in ("hybrid", "labyrinth")
        inner, outer = (regions[k]["dimple_area_fraction"] for k in ("inner", "outer"))
        assert inner < outer


# ---------------------------------------------------------------------- the scenes
def test_fig1d_to_f_are_the_caption_experiments_in_their_phases():
    """Fig. 1 caption: E_f = 2100 kPa, R = 20 mm, nu = 0.5; (d) E_s 230 kPa, h 0.630 mm,
    (e) 29 kPa, 0.14 mm, (f) 63 kPa, 0.10 mm: hexagons, bistable, labyrinths."""
    caption = {"fig1d": (230.0, 0.630), "fig1e": (29.0, 0.14), "fig1f": (63.0, 0.10)}
    phases = {"fig1d": "hexagonal", "fig1e": "bistable", "fig1f": "labyrinth"}
    for name, (E_s, h) in caption.items():
        params = _params(get_preset(name))
        # exact arithmetic of the caption's numbers, up to round-off
        assert params.eta == pytest.approx(3 * E_s / 2100.0, rel=1e-12)
        assert params.radius == pytest.approx(20.0 / h, rel=1e-12)
        assert params.nu == 0.5
        kappa, sigma = 1 / params.radius, params.sigma_e
        assert theory.phase_eq3(sigma, kappa, params.c1) == phases[name], name


def test_stress_sequence_at_fixed_curvature_crosses_both_eq3_lines():
    """Fig. 1g-i: the same material and sphere, only Sigma_e grows."""
    names = ("sphere-r40", "bistable", "stress-labyrinth")
    params = [_params(get_preset(n)) for n in names]
    assert len({(p.eta, p.nu, p.radius, p.c1) for p in params}) == 1
    sigmas = [p.sigma_e for p in params]
    assert sigmas == sorted(sigmas)
    kappa = 1 / params[0].radius
    phases = [theory.phase_eq3(s, kappa, params[0].c1) for s in sigmas]
    assert phases == ["hexagonal", "bistable", "labyrinth"]


def test_flat_film_has_no_curvature_and_the_planar_wavelength():
    params = _params(get_preset("flat-film"))
    assert params.kappa == 0 and params.b == 0 and params.Gamma1 == 0
    # lambda = 2 pi eta^(-1/3) (planar onset), to round-off
    assert params.wavelength == pytest.approx(2 * math.pi * params.eta ** (-1 / 3), rel=1e-12)


def test_figure_s_presets_use_the_papers_coefficients():
    s1 = get_preset("fig-s1").settings  # SI Fig. S1 caption
    assert (s1["gamma0"], s1["a"], s1["c"], s1["R_over_h"]) == (-0.08, 0.0151, 0.0095, 80.0)
    for name, a in (("fig-s2a", 0.017), ("fig-s2b", 0.016)):  # SI Fig. S2 caption
        s = get_preset(name).settings
        assert (s["gamma0"], s["a"], s["c"], s["R1"], s["R2"]) == (-0.079, a, 0.075, 80, 16)


# ---------------------------------------------------------------------- the registry
def test_every_preset_is_complete_and_runs_as_a_config():
    assert len(PRESETS) >= 9
    for p in list_presets():
        assert p.expect in LABELS
        assert "\n" not in p.description and p.description
        assert "Fig." in p.what and p.checked
        assert set(p.settings) <= set(SETTING_KEYS)
        assert set(p.short_settings) <= set(SHORT_KEYS)
        for short in (False, True):
            RunConfig(**p.run_settings(short=short))  # raises on a bad setting
        assert p.run_settings(short=False) == dict(p.settings)
    assert [p.name for p in list_presets()] == list(PRESETS)


def test_presets_are_read_only():
    p = get_preset("sphere-r40")
    with pytest.raises(TypeError):
        p.settings["sigma_e"] = 5.0  # type: ignore[index]
    settings = p.run_settings()
    settings["sigma_e"] = 5.0
    assert p.settings["sigma_e"] == 1.0


def test_unknown_preset_names_the_allowed_ones():
    with pytest.raises(ValueError, match="preset") as err:
        get_preset("sphere-40")
    for name in PRESETS:
        assert name in str(err.value)


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"expect": "stripes"}, "expect"),
        ({"short_settings": {"eta": 0.1}}, "short_settings"),
        ({"settings": {"geometry": "planar", "tolerance": 1e-3}}, "tolerance"),
        ({"settings": {"eta": 0.3}}, "geometry"),
        ({"description": "two\nlines"}, "one line"),
    ],
)
def test_bad_presets_are_refused(changes, match):
    kw = {
        "name": "x",
        "description": "d",
        "expect": "hexagonal",
        "settings": {"geometry": "planar", "eta": 0.3},
        "what": "w",
        "checked": "c",
        **changes,
    }
    with pytest.raises(ValueError, match=match):
        Preset(**kw)


def test_public_api():
    assert gsh_pypde.get_preset is get_preset and gsh_pypde.list_presets is list_presets
    assert gsh_pypde.apply_preset is apply_preset and gsh_pypde.Preset is Preset


# ---------------------------------------------------------------------- apply_preset
def test_apply_preset_explicit_settings_win():
    merged = apply_preset("sphere-r40", {"sigma_e": 8.0, "seed": 3, "t_end": None})
    assert merged["sigma_e"] == 8.0 and merged["seed"] == 3
    assert merged["t_end"] == get_preset("sphere-r40").settings["t_end"]  # None: not given
    assert merged["R_over_h"] == 40.0
    RunConfig(**merged)


def test_apply_preset_replaces_keys_of_the_same_kind():
    fig1d = get_preset("fig1d").settings
    merged = apply_preset("fig1d", {"R_over_h": 60.0})
    assert merged["R_over_h"] == 60.0 and "radius" not in merged and "thickness" not in merged
    assert _params_of(merged).radius == pytest.approx(60.0, rel=1e-12)
    merged = apply_preset("fig1d", {"thickness": 0.3})  # the radius stays
    assert merged["radius"] == fig1d["radius"]
    assert _params_of(merged).radius == pytest.approx(fig1d["radius"] / 0.3, rel=1e-12)
    merged = apply_preset("fig1d", {"scene": {"eta": 0.1}})  # a scene dict counts too
    assert merged["eta"] == 0.1 and "E_film" not in merged and "E_substrate" not in merged
    assert "scene" not in merged


def _params_of(settings):
    return params_from_scene({k: v for k, v in settings.items() if k in SCENE_KEYS})


def test_apply_preset_other_geometry_drops_the_presets_resolution():
    merged = apply_preset("fig1f", {"geometry": "planar"}, short=True)
    assert "lmax" not in merged and merged["geometry"] == "planar"
    RunConfig(**merged)  # lmax would not apply to a planar patch
    assert (
        apply_preset("fig1f", {}, short=True)["lmax"] == get_preset("fig1f").short_settings["lmax"]
    )


def test_apply_preset_refuses_to_mix_material_and_raw_coefficients():
    with pytest.raises(ValueError, match="raw coefficients.*sigma_e"):
        apply_preset("fig-s1", {"sigma_e": 2.0})
    with pytest.raises(ValueError, match="material constants.*gamma0"):
        apply_preset("sphere-r40", {"gamma0": -0.05})
    assert apply_preset("fig-s2a", {"a": 0.016})["a"] == 0.016


# ---------------------------------------------------------------------- command line
def _cli(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_cli_presets_lists_one_line_each(capsys):
    status, out, err = _cli(capsys, "presets")
    assert status == 0 and err == ""
    lines = out.strip().splitlines()
    assert [line.split()[0] for line in lines] == list(PRESETS)
    for line, p in zip(lines, list_presets(), strict=True):
        assert p.expect in line and p.description in line


def test_cli_presets_json(capsys):
    status, out, _ = _cli(capsys, "presets", "--json")
    assert status == 0
    data = json.loads(out)
    assert [d["name"] for d in data] == list(PRESETS)
    for d in data:
        p = get_preset(d["name"])
        assert (d["description"], d["expect"], d["what"]) == (p.description, p.expect, p.what)
        assert d["settings"] == dict(p.settings)


def test_cli_params_preset_and_overrides(capsys):
    status, out, _ = _cli(capsys, "params", "--preset", "fig1e", "--json")
    assert status == 0
    d = json.loads(out)
    assert d["preset"] == "fig1e" and d["phase"] == "bistable"
    assert d["eta"] == pytest.approx(3 * 29 / 2100, rel=1e-12)
    status, out, _ = _cli(capsys, "params", "--preset", "sphere-r40", "--sigma-e", "8", "--json")
    assert status == 0 and json.loads(out)["phase"] == "labyrinth"  # the flag wins
    status, out, _ = _cli(capsys, "params", "--preset", "fig-s1")
    assert status == 0 and out.startswith("preset fig-s1") and "R/h = 80" in out


@pytest.mark.parametrize(
    "argv, match",
    [
        (("params", "--preset", "nope"), "flat-film"),
        (("params", "--preset", "fig-s1", "--eta", "0.3"), "eta"),
        (("demo", "--preset", "nope"), "fig-s2a"),
    ],
)
def test_cli_bad_preset_exit_2_one_line(capsys, argv, match):
    status, out, err = _cli(capsys, *argv)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and match in err


def test_cli_demo_runs_the_preset(tmp_path, capsys):
    out_dir = tmp_path / "demo"
    status, out, _ = _cli(capsys, "demo", "--preset", "flat-film", "--out", str(out_dir))
    assert status == 0 and "morphology labyrinth (as expected" in out
    s = json.loads((out_dir / "summary.json").read_text())
    assert s["morphology"]["label"] == "labyrinth" and s["parameters"]["kappa"] == 0
    assert s["t_end"] == get_preset("flat-film").settings["t_end"]


def test_module_table_lists_every_preset_with_its_label():
    """The table in the presets module's docstring follows the registry."""
    import gsh_pypde.presets as module

    rows = {
        line.split()[0]: line.split()
        for line in module.__doc__.splitlines()
        if line.split() and line.split()[0] in PRESETS
    }
    assert set(rows) == set(PRESETS)
    for name, words in rows.items():
        assert get_preset(name).expect in words, name
