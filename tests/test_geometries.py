"""The geometry registry: every registered geometry runs every workflow (or says in one
line why not), its flags come from its options, and what does not apply is refused."""

from __future__ import annotations

import dataclasses
import json

import pytest

from gsh_pypde.cli import main
from gsh_pypde.geometries import (
    GEOMETRIES,
    Geometry,
    GeometryOptions,
    OptionNotApplicable,
    all_options,
    get_geometry,
    make_grid,
)
from gsh_pypde.grids import mesh_io
from gsh_pypde.parameters import GSHParameters
from gsh_pypde.workflows import (
    LocalExecutor,
    RunConfig,
    ScanSpec,
    SweepSpec,
    run_scene,
    scan,
    sweep,
)

#: the smallest settings each geometry runs on in a few seconds (draft accuracy, few
#: wavelengths); "scene" is the curvature a scene geometry needs
TINY: dict[str, dict] = {
    "planar": {"options": {"size": 18.0, "n": 16}, "R_over_h": 40.0},
    "sphere": {"options": {"lmax": 16}, "R_over_h": 10.0},
    "spherical-sym": {"options": {"size": 18.0, "n": 16}, "R_over_h": None},
    "torus": {"options": {"R1": 14.0, "R2": 5.0}},
    "spheroid": {"options": {"axes": (9.0, 13.0)}},
    "ellipsoid": {"options": {"axes": (9.0, 9.0, 12.0)}},
    "capsule": {"options": {"capsule_radius": 7.0, "capsule_length": 8.0}},
    "torus-mesh": {"options": {"R1": 14.0, "R2": 5.0}},
    "mesh": {"options": {"scale": 1.0}},
}


def test_every_geometry_has_tiny_settings():
    """A geometry added to the registry must be added here, so that it is tested."""
    assert set(TINY) == set(GEOMETRIES)


@pytest.fixture(scope="module")
def mesh_file(tmp_path_factory):
    """An icosphere of radius 10 h written to an OBJ file (needs meshio)."""
    if not mesh_io.meshio_available():
        pytest.skip("the mesh file geometry needs meshio (the [mesh] extra)")
    from gsh_pypde.grids import mesh as mesh_grids

    path = tmp_path_factory.mktemp("mesh") / "sphere.obj"
    grid = mesh_grids.icosphere(
        10.0, wavelength=8.98, vertices_per_wavelength=8.0
    )  # above the local floor 7.2
    grid.write(path, {})
    return str(path)


def _options(geometry: str, mesh_file: str | None) -> dict:
    opts = dict(TINY[geometry]["options"])
    if geometry == "mesh":
        opts["mesh"] = mesh_file
    return opts


def _scene(geometry: str) -> dict:
    R = TINY[geometry].get("R_over_h")
    scene = {"eta": 0.328, "sigma_e": 1.0}
    return scene if R is None else {**scene, "R_over_h": R}


@pytest.fixture(params=list(GEOMETRIES))
def geometry(request, tmp_path_factory):
    name = request.param
    path = request.getfixturevalue("mesh_file") if name == "mesh" else None
    return name, path


def test_run_on_every_geometry(geometry, tmp_path):
    name, path = geometry
    config = RunConfig(
        geometry=name,
        **_options(name, path),
        **_scene(name),
        t_end=10.0,
        accuracy="draft",
        steady_rtol=0,
    )
    res = run_scene(config, tmp_path)
    assert res.status == "finished" and res.t == pytest.approx(10.0)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["model"]["geometry"] == name
    assert summary["morphology"]["label"]  # classified (a radial profile in the ball)


def _refused(name: str, workflow: str) -> bool:
    """Whether the registry says the workflow cannot run there; then the command line
    says why in one line, exit 2."""
    if GEOMETRIES[name].morphology == "pattern":
        return False
    status = main([workflow, "--geometry", name, "--out", "unused", "--quiet"])
    return status == 2


def test_sweep_on_every_geometry(geometry, tmp_path, capsys):
    name, path = geometry
    if _refused(name, "sweep"):
        err = capsys.readouterr().err
        assert "no 2D pattern" in err and len(err.strip().splitlines()) == 1
        return
    spec = SweepSpec(
        R_over_h=TINY[name].get("R_over_h"),
        geometry=name,
        geometry_options=_options(name, path),
        sigma_up=[0.5, 1.0],
        sigma_down=[1.0],
        t_relax=10.0,
        t_min=5.0,
    )
    res = sweep(spec, tmp_path, progress=False)
    assert res.status == "finished" and [r.status for r in res.rows] == ["finished"] * 3
    assert (tmp_path / "bifurcation.png").is_file()


def test_scan_on_every_geometry(geometry, tmp_path, capsys):
    name, path = geometry
    if _refused(name, "scan"):
        err = capsys.readouterr().err
        assert "no 2D pattern" in err and len(err.strip().splitlines()) == 1
        return
    R = TINY[name].get("R_over_h")
    spec = ScanSpec(
        R_over_h=None if R is None else (R,),
        sigma_e=(0.5, 1.0),
        geometry=name,
        geometry_options=_options(name, path),
        t_end=10.0,
        steady_rtol=0,
    )
    res = scan(spec, tmp_path, executor=LocalExecutor(workers=0), progress=False)
    assert res.status == "finished" and res.n_failed == 0 and len(res.rows) == 2
    assert all(r.geometry == name for r in res.rows)
    assert (tmp_path / "phase_diagram.png").is_file()


def test_surface_geometries_have_no_eq3_prediction(tmp_path):
    """A curvature that varies over the surface has no Eq. 3 phase: the scan says none
    rather than the flat film's."""
    spec = ScanSpec(
        R_over_h=None, sigma_e=(1.0,), geometry="spheroid",
        geometry_options=TINY["spheroid"]["options"], t_end=5.0,
    )  # fmt: skip
    res = scan(spec, tmp_path, executor=LocalExecutor(workers=0), progress=False)
    assert res.rows[0].phase_eq3 is None and res.rows[0].morphology


# ---------------------------------------------------------------------- the registry
def test_options_are_dataclasses_with_checked_fields():
    for geo in GEOMETRIES.values():
        assert isinstance(geo, Geometry)
        assert issubclass(geo.Options, GeometryOptions)
        for f in dataclasses.fields(geo.Options):
            assert f.metadata["help"], (geo.name, f.name)


@pytest.mark.parametrize(
    ("geometry", "options", "match"),
    [
        ("sphere", {"size": 3.0}, "size does not apply to geometry 'sphere' .*planar"),
        ("planar", {"lmax": 8}, "lmax does not apply to geometry 'planar' .*sphere"),
        ("torus", {"R1": 10.0, "R2": 20.0}, "R2 = 20.0 must be smaller than R1"),
        ("spheroid", {"axes": (1.0, 2.0, 3.0)}, "axes needs 2 values"),
        ("ellipsoid", {"axes": (1.0, 2.0)}, "axes needs 3 values"),
        ("ellipsoid", {"axes": (1.0, -2.0, 3.0)}, "axes = -2.0 is out of range"),
        ("sphere", {"lmax": 1}, "lmax = 1 is out of range"),
        ("capsule", {"vertices_per_wavelength": 3.0}, "vertices_per_wavelength = 3.0"),
    ],
)
def test_options_checked_once_by_the_geometry(geometry, options, match):
    with pytest.raises(ValueError, match=match):
        get_geometry(geometry).options(options)
    with pytest.raises(ValueError, match=match):
        RunConfig(geometry=geometry, **options)


def test_not_applicable_names_the_owners():
    with pytest.raises(OptionNotApplicable) as info:
        RunConfig(geometry="torus", lmax=8)
    assert info.value.owners == ["sphere"] and info.value.geometry == "torus"


@pytest.mark.parametrize("surface", ["torus", "spheroid", "ellipsoid", "mesh"])
def test_surface_geometries_refuse_a_scene_radius(surface):
    with pytest.raises(ValueError, match="R_over_h does not apply .*comes from its surface"):
        RunConfig(geometry=surface, eta=0.328, R_over_h=40)


def test_cli_flags_are_generated_from_the_options(capsys):
    """Every option of every geometry is a flag of run, sweep and scan (the same flag),
    and a flag of another geometry is refused in one line naming the geometries."""
    for command in ("run", "sweep", "scan"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        for name in all_options():
            assert "--" + name.replace("_", "-") in text, (command, name)
    for command in ("run", "sweep", "scan"):
        status = main([command, "--geometry", "sphere", "--R1", "30", "--out", "x"])
        err = capsys.readouterr().err
        assert status == 2 and len(err.strip().splitlines()) == 1
        assert "--R1 does not apply to --geometry sphere (it is for torus, torus-mesh)" in err


def test_spheroid_joins_by_one_module():
    """The spheroid is one module: prolate and oblate grids, analytic curvature, and the
    validity measure of a surface (the largest principal curvature)."""
    p = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5)
    for axes, kind in (((12.0, 20.0), "prolate"), ((20.0, 12.0), "oblate")):
        grid, model, resolution = make_grid(p, "spheroid", axes=axes)
        assert kind in model["description"] and grid.curvature_method == "analytic"
        inv = grid.curvature_invariants()
        A, C = axes
        # Gaussian curvature of a spheroid: C^2 / A^4 at the poles, 1 / C^2 on the
        # equator; the mesh holds vertices at both (analytic values: round-off)
        K = inv["K"]
        assert max(K) == pytest.approx(max(C**2 / A**4, 1 / C**2), rel=1e-9)
        assert min(K) == pytest.approx(min(C**2 / A**4, 1 / C**2), rel=1e-9)
        assert resolution["vertices_per_wavelength"] >= 7.5


#: the continuation from a tiny run's end state: the two tori take 25-45 s each.
#: The run starts from noise 0.1 (not the tori's default 0.01). On the small torus mesh
#: the state at t = 300 is a coarsening hybrid (saddle side hexagonal, outer side
#: labyrinth) from which Newton-Krylov may not converge (relative residual 0.59 after 20
#: steps, also after relaxing to t = 1061, measured from the position-based noise): the
#: command then exits 1, the summary's status 'failed' saying so, which is what the test
#: accepts there.
#: The meshes' cases take 10-16 s each: they run with the slow tests (the default run
#: continues a mesh field in tests/test_continuation.py::test_cli_continue_from_a_mesh_field).
SLOW_CONTINUE = ("torus", "torus-mesh", "spheroid", "ellipsoid", "capsule", "mesh")
CONTINUE_CASES = [
    pytest.param(n, marks=pytest.mark.slow) if n in SLOW_CONTINUE else n for n in GEOMETRIES
]


@pytest.mark.parametrize("name", CONTINUE_CASES)
def test_continue_on_every_geometry(name, tmp_path, capsys, request):
    """A short branch of steady states from a run's end state, on every geometry: the
    continuation takes the grid (and basis) of the field it starts from."""
    path = request.getfixturevalue("mesh_file") if name == "mesh" else None
    config = RunConfig(
        geometry=name, **_options(name, path), **_scene(name), t_end=300.0, noise=0.1,
        accuracy="draft",
    )  # fmt: skip
    run_scene(config, tmp_path / "run")
    R = TINY[name].get("R_over_h")
    argv = ["continue", "--from", str(tmp_path / "run" / "field.h5"), "--eta", "0.328"]
    argv += ["--sigma-e", "1.0"]  # the run's stress: where the branch starts
    argv += [] if R is None else ["--R-over-h", str(R)]
    argv += ["--sigma-e-range", "0.9", "1.1", "--max-steps", "2", "--nev", "2", "--no-locate"]
    status = main([*argv, "--out", str(tmp_path / "cont"), "--quiet", "--json"])
    out, err = capsys.readouterr()
    summary = json.loads((tmp_path / "cont" / "summary.json").read_text())
    if name == "torus-mesh":  # the limitation stated above, reported as such
        assert status in (0, 1), err
        if status == 1:
            assert summary["status"] == "failed" and "did not converge" in summary["message"]
            return
    assert status == 0, err
    branch = json.loads(out)["branches"]["field"]
    assert branch["points"] >= 2 and summary["status"] != "failed"


def test_spheroid_is_drawn_and_classified_as_a_surface():
    """The spheroid geometry's fields are drawn in 3D (not as an image of their data)
    and classified per curvature region, with no code for it outside its module."""
    import numpy as np
    import pde

    from gsh_pypde import analyze, plotting

    p = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5)
    grid, _, _ = make_grid(p, "spheroid", axes=(12.0, 20.0))
    z = grid.vertices[:, 2]
    u = pde.ScalarField(grid, np.cos(p.k_c * z))  # rings of latitude: stripes
    fig = plotting.plot_run(u, title="rings")
    assert any(ax.name == "3d" for ax in fig.axes)
    result = analyze(u, wavelength=p.wavelength)
    # the rings are stripes around the equator (low |H|); near the poles (high |H|) the
    # cosine of z hardly varies over the cap, so that region reads as flat
    assert result.description.startswith("low |H|: labyrinth")


# ---------------------------------------------------------------------- one regime check
@pytest.mark.parametrize("eta", [0.05, 0.328, 1.5])
@pytest.mark.parametrize("R_over_h", [10.0, 40.0, 400.0])
@pytest.mark.parametrize("sigma_e", [-0.5, 1.0, 2.0, 30.0])
def test_the_regime_is_one_check(eta, R_over_h, sigma_e):
    """The explorer, params and run read the regime from GSHParameters.regime_notes:
    the same reasons for every scene (regression: at Sigma_e 2, R/h 40 the run warned
    and the explorer was silent, at eta 1.5 the reverse)."""
    import warnings

    from gsh_pypde.cli import format_params
    from gsh_pypde.explore.readout import Scene, compute_readout
    from gsh_pypde.workflows.run import _build

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = {"eta": eta, "R_over_h": R_over_h, "sigma_e": sigma_e}
        p = GSHParameters.from_dimensionless(eta=eta, kappa=1 / R_over_h, sigma_e=sigma_e)
        readout = compute_readout(Scene(eta=eta, R_over_h=R_over_h, sigma_e=sigma_e))
        config = RunConfig(**scene, geometry="planar", n=16, size=20.0)
        _, _, _, _, _, notes = _build(config)
    keys = [k for k, _ in p.regime_notes]
    assert list(readout.warning_keys) == keys
    assert [w.message for w in readout.warnings] == list(p.regime) == notes
    text = format_params(p)
    assert all(note in text for note in p.regime)


# ---------------------------------------------------------------------- failed points
def test_a_failed_scan_point_keeps_and_logs_its_traceback(tmp_path, monkeypatch, caplog):
    """Regression: a failed scan point kept only the first line of its exception and
    logged no traceback."""
    from gsh_pypde.workflows.scans import point

    def broken(*args, **kwargs):
        raise RuntimeError("grid builder broke\nsecond line")

    monkeypatch.setattr(point, "make_grid", broken)
    spec = ScanSpec(R_over_h=(40.0,), sigma_e=(1.0,), t_end=5.0)
    with caplog.at_level("ERROR", logger="gsh_pypde"):
        res = scan(spec, tmp_path, executor=LocalExecutor(workers=0), progress=False)
    row = res.rows[0]
    assert row.status == "failed" and row.error == "RuntimeError: grid builder broke"
    assert "Traceback" in row.message and "in broken" in row.message
    assert "in broken" in caplog.text
    journal = [json.loads(line) for line in (tmp_path / "points.jsonl").read_text().splitlines()]
    assert "in broken" in journal[-1]["message"]


def test_a_failed_sweep_value_keeps_its_traceback_and_is_retried(tmp_path, monkeypatch):
    """A value whose relaxation raises is recorded with its traceback (journal and log),
    stops the sweep with exit status 1, and the rerun retries it."""
    from gsh_pypde.workflows import sweeps

    spec = SweepSpec(
        geometry_options={"size": 18.0, "n": 16}, sigma_up=[0.5, 1.0], sigma_down=[1.0],
        t_relax=10.0, t_min=5.0,
    )  # fmt: skip
    relax, calls = sweeps._relax, []

    def broken(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("solver broke")
        return relax(*args, **kwargs)

    monkeypatch.setattr(sweeps, "_relax", broken)
    res = sweep(spec, tmp_path, progress=False)
    assert res.status == "failed" and res.exit_code == 1
    last = json.loads((tmp_path / "sweep.jsonl").read_text().splitlines()[-1])
    assert last["status"] == "failed" and "in broken" in last["message"]
    monkeypatch.setattr(sweeps, "_relax", relax)
    again = sweep(spec, tmp_path, progress=False)
    assert again.status == "finished" and [r.status for r in again.rows] == ["finished"] * 3


# ---------------------------------------------------------------------- resources first
@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["run", "--n", "100000"], "far finer than useful"),  # 72 GiB before: MemoryError
        (["run", "--n", "2048"], "171 points per wavelength"),  # 45 s per step before
        (["run", "--geometry", "sphere", "--R-over-h", "40", "--lmax", "4095"], "lmax gives"),
        (["run", "--geometry", "sphere", "--R-over-h", "1e9"], "R_over_h = 1e+09 needs lmax"),
        (["run", "--geometry", "ellipsoid", "--axes", "1e4", "1e4", "1e4"], "more than this"),
        (["sweep", "--geometry", "sphere", "--lmax", "4000"], "lmax gives"),
        (["scan", "--geometry", "sphere", "--R-over-h", "40", "--lmax", "4000"], "lmax gives"),
    ],
)
def test_resources_are_checked_before_they_are_taken(tmp_path, capsys, argv, match):
    """Regression: huge or absurdly fine grids allocated (or spent minutes in set-up)
    before failing, and left files behind. Now: one line, exit 2, nothing written."""
    out = tmp_path / "out"
    status = main([*argv, "--eta", "0.328", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and match in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_force_runs_a_fine_grid(tmp_path):
    """--force (force=True) runs a grid more than 4 times finer than the standard."""
    config = RunConfig(eta=0.328, n=300, size=20.0, t_end=2.0, force=True, steady_rtol=0)
    assert run_scene(config, tmp_path).status == "finished"
    with pytest.raises(ValueError, match="far finer than useful"):
        run_scene(RunConfig(eta=0.328, n=300, size=20.0, t_end=2.0), tmp_path / "b")
