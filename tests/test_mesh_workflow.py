"""Meshes in the run path: `gsh-pypde run --geometry ellipsoid|capsule|torus-mesh|mesh`,
outputs, reload in a fresh process, resume after SIGKILL, trackers, monotone energy, bad
input on the command line, the mesh morphology and the mesh figure."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time

import matplotlib
import numpy as np
import pde
import pytest

import gsh_pypde.solvers  # noqa: F401  (registers the "spectral_etd" solver)
from gsh_pypde import GSHParameters, plotting
from gsh_pypde.cli import main
from gsh_pypde.grids import Torus as RevolutionTorus
from gsh_pypde.grids import grid_for_wavelength, mesh_io
from gsh_pypde.grids import mesh as gm
from gsh_pypde.grids.mesh_shapes import geodesic_sphere
from gsh_pypde.morphology import LABELS, analyze, mesh_morphology, regional_morphology
from gsh_pypde.pde import GSHPDE
from gsh_pypde.tools.io import read_field
from gsh_pypde.trackers import EnergyTracker, MorphologyTracker, SteadyStateTracker
from gsh_pypde.workflows.run import RunConfig, run_scene

#: a small capsule (1,400 vertices at the minimum 6 vertices per wavelength)
CAPSULE = {
    "geometry": "capsule",
    "capsule_radius": 10.0,
    "capsule_length": 20.0,
    "vertices_per_wavelength": 6.0,
}
CAPSULE_FLAGS = [
    "--geometry", "capsule", "--capsule-radius", "10", "--capsule-length", "20",
    "--vertices-per-wavelength", "6",
]  # fmt: skip
LAM = 2 * math.pi / math.sqrt(0.48)  # wavelength of gamma0 = -0.08 (Fig. S1), 9.07 h


def read_csv(path):
    with open(path, newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


# -- the run path ---------------------------------------------------------------------------


def test_cli_run_capsule_outputs_and_fresh_process_reload(tmp_path, capsys):
    """The usual files plus field.vtu (u, H, K as vertex data); the field reloads in a
    fresh process (the grid is rebuilt from its state: the shape's parameters); the
    energy series never rises (adaptive steps with the energy test)."""
    meshio = pytest.importorskip("meshio", reason="field.vtu needs the [mesh] extra")
    out = tmp_path / "run"
    status = main(["run", *CAPSULE_FLAGS, "--t-end", "60", "--out", str(out), "--json"])
    s = json.loads(capsys.readouterr().out)
    assert status == 0 and s["status"] == "finished"
    assert s["model"]["geometry"] == "capsule" and "curvature tensors" in s["model"]["terms"]
    assert s["resolution"]["vertices_per_wavelength"] >= 6.0
    assert s["accuracy"]["scheme"] == "imex-ars222" and "implicit" in s["solver"]["name"]
    assert set(s["morphology"]["regions"]) == {"low |H|", "high |H|"}  # cylinder and caps
    for name in ("field.h5", "timeseries.csv", "field.png", "field.vtu", "summary.json"):
        assert (out / name).is_file(), name
    code = (
        "import sys, pde, gsh_pypde, numpy as np; "
        f"f = pde.ScalarField.from_file({str(out / 'field.h5')!r}); "
        "print(type(f.grid).__name__, f.grid.num_vertices, repr(float(f.data.sum())))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    field, _ = read_field(out / "field.h5")
    name, num, total = proc.stdout.split()
    assert name == "MeshGrid" and int(num) == field.grid.num_vertices
    assert float(total) == float(field.data.sum())  # the same values, bit for bit
    vtu = meshio.read(out / "field.vtu")
    np.testing.assert_array_equal(vtu.point_data["u"], field.data)
    np.testing.assert_allclose(vtu.point_data["H"], field.grid.curvature_invariants()["H"])
    energy = [r["energy"] for r in read_csv(out / "timeseries.csv")]
    # the solver rejects every step that raises the discrete energy (an exact gradient
    # flow: tests/test_mesh.py); slack for the round-off of the sum only
    assert np.all(np.diff(energy) <= 1e-12 * np.abs(energy[1:])), energy


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--geometry", "capsule", "--axes", "1", "2", "3"], "--axes does not apply"),
        (["--geometry", "ellipsoid", "--R-over-h", "40"], "--R-over-h"),
        (["--geometry", "ellipsoid", "--vertices-per-wavelength", "4"], "vertices_per_wave"),
        (["--geometry", "mesh"], "--mesh FILE"),
        (["--geometry", "mesh", "--mesh", "nowhere.obj"], "does not exist"),
        (["--geometry", "torus-mesh", "--R1", "10", "--R2", "20"], "R2"),
        (["--geometry", "capsule", "--scheme", "etdrk4"], "imex-ars222"),
        (["--geometry", "capsule", "--dealias", "2"], "dealias"),
        (["--local-b"], "--local-b does not apply"),
        (["--geometry", "ellipsoid", "--axes", "20", "20", "0"], "axes"),
        # lengths above MAX_LENGTH = 1e8 h (regression: checked for the spectral grids only)
        (["--geometry", "ellipsoid", "--axes", "20", "20", "1e9"], "axes = 1000000000.0 is out"),
        (["--geometry", "capsule", "--capsule-radius", "1e9"], "capsule_radius"),
        (["--geometry", "capsule", "--capsule-length", "1e9"], "capsule_length"),
        (["--geometry", "mesh", "--mesh", "x.obj", "--scale", "1e9"], "scale"),
    ],
)
def test_bad_mesh_flags_exit_2_with_one_line(tmp_path, capsys, argv, match):
    status = main(["run", *argv, "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and match in err and len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err


def test_bad_mesh_files_exit_2_with_one_line(tmp_path, capsys):
    """Open, too coarse and unreadable mesh files on the command line: one line naming
    the problem (and the fix for a coarse mesh), exit 2, never a traceback."""
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    sphere = gm.icosphere(20.0, frequency=8)  # mean edge 3.0: 3 vertices per wavelength
    cases = {
        "open.obj": (sphere.faces[1:], "open"),
        "coarse.ply": (sphere.faces, "smaller --scale"),
    }
    for name, (faces, _) in cases.items():
        meshio.write(tmp_path / name, meshio.Mesh(sphere.vertices, [("triangle", faces)]))
    (tmp_path / "junk.stl").write_text("solid nothing\nnot a facet\n")
    cases["junk.stl"] = (None, "cannot read")
    capsys.readouterr()  # meshio's own notes while writing the files
    for name, (_, match) in cases.items():
        argv = ["run", "--geometry", "mesh", "--mesh", str(tmp_path / name), "--quiet"]
        status = main([*argv, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err
        assert status == 2 and match in err and len(err.strip().splitlines()) == 1, err
        assert "Traceback" not in err


def test_mesh_file_run_with_scale(tmp_path):
    """A closed mesh in other units (a unit-radius sphere file) with --scale: the grid
    is rebuilt from the file (path, scale, SHA-256) and the run reaches t_end."""
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    sphere = gm.icosphere(1.0, frequency=16)
    meshio.write(tmp_path / "unit.obj", meshio.Mesh(sphere.vertices, [("triangle", sphere.faces)]))
    config = RunConfig(geometry="mesh", mesh=str(tmp_path / "unit.obj"), scale=12.0, t_end=10.0)
    res = run_scene(config, tmp_path / "run")
    assert res.status == "finished"
    assert res.state.grid.volume == pytest.approx(4 * math.pi * 144, rel=2e-3)  # chordal
    assert "curvature from quadric fits" in res.summary["model"]["description"]
    back, _ = read_field(tmp_path / "run" / "field.h5")
    assert back.grid == res.state.grid


@pytest.mark.slow  # 5 s; the default run keeps the mesh's Ctrl-C and resume tests
def test_killed_mesh_run_resumes(tmp_path):
    """A mesh run killed with SIGKILL resumes from its checkpoint: the resumed run starts
    at the checkpoint time, and its series continues the killed one's."""
    out = tmp_path / "run"
    argv = [
        sys.executable, "-m", "gsh_pypde", "run", *CAPSULE_FLAGS, "--t-end", "40000",
        "--dt", "0.5", "--no-steady", "--quiet", "--out", str(out),
    ]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    ck = out / "checkpoint.h5"

    def checkpoint_time() -> float:
        try:
            return read_field(ck)[1]
        except (OSError, KeyError, ValueError):  # not written yet
            return 0.0

    deadline = time.time() + 180
    while checkpoint_time() <= 0 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert proc.poll() is None, proc.stderr.read().decode()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    t_ck = read_field(ck)[1]
    assert t_ck > 0
    argv[argv.index("40000")] = str(t_ck + 10)
    done = subprocess.run(argv + ["--json"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    s = json.loads(done.stdout)
    assert s["t_start"] == pytest.approx(t_ck) and s["t_end"] == pytest.approx(t_ck + 10)
    t = [r["t"] for r in read_csv(out / "timeseries.csv")]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)


def test_resumed_mesh_run_matches_a_straight_run(tmp_path):
    """Fixed dt on an ellipsoid: stopped at t = 20 and resumed to 40 equals one run to
    40 (same steps from the same state; round-off only)."""
    cfg = {
        "geometry": "ellipsoid",
        "axes": (12.0, 12.0, 18.0),
        "vertices_per_wavelength": 6.0,
        "dt": 0.5,
        "steady_rtol": 0.0,
    }
    straight = run_scene(RunConfig(**cfg, t_end=40.0), tmp_path / "a")
    run_scene(RunConfig(**cfg, t_end=20.0), tmp_path / "b")
    resumed = run_scene(RunConfig(**cfg, t_end=40.0), tmp_path / "b")
    assert resumed.summary["t_start"] == pytest.approx(20.0)
    np.testing.assert_allclose(resumed.state.data, straight.state.data, rtol=0, atol=1e-10)
    if mesh_io.meshio_available():  # the ParaView series goes on over both legs
        import meshio

        times = [t for t, _ in mesh_io.read_pvd(tmp_path / "b" / "field.pvd")]
        assert times[0] == 0.0 and times[-1] == pytest.approx(40.0)
        assert np.all(np.diff(times) > 0) and any(t < 20.0 for t in times[1:])
        name = mesh_io.read_pvd(tmp_path / "b" / "field.pvd")[-1][1]
        last = meshio.read(tmp_path / "b" / name).point_data["u"]
        np.testing.assert_allclose(last, straight.state.data, rtol=0, atol=1e-10)
    with pytest.raises(ValueError, match="other settings"):
        run_scene(RunConfig(**{**cfg, "axes": (12.0, 12.0, 19.0)}, t_end=40.0), tmp_path / "b")


def test_energy_never_rises_on_the_torus_mesh_and_the_spheroid(tmp_path):
    """Adaptive runs from noise into the nonlinear regime: the energy recorded by the run
    never rises, on a torus mesh (K of both signs) and a prolate spheroid with b from SI
    Eq. 33c; the pattern has grown to order one."""
    for i, config in enumerate((
        RunConfig(
            geometry="torus-mesh", R1=20.0, R2=8.0, vertices_per_wavelength=6.0,
            scene={"gamma0": -0.079, "a": 0.007, "c": 0.075, "nu": 0.5},
            noise=0.1, t_end=400.0, steady_rtol=0.0,
        ),
        RunConfig(
            geometry="ellipsoid", axes=(10.0, 10.0, 16.0), vertices_per_wavelength=6.0,
            local_b=True, t_end=800.0, steady_rtol=0.0,
        ),
    )):  # fmt: skip
        res = run_scene(config, tmp_path / str(i))
        e = np.array([r["energy"] for r in read_csv(tmp_path / str(i) / "timeseries.csv")])
        # slack for the round-off of the energy sum only: at saturation it cancels terms
        # larger than the total (measured: a 6e-12 relative rise on the spheroid, at
        # machine precision times the vertex count)
        assert np.all(np.diff(e) <= 1e-10 * np.abs(e[1:])), (config.geometry, e)
        assert e[-1] < e[0] and res.summary["amplitude"] > 0.5, res.summary["amplitude"]


def test_trackers_on_a_mesh(rng):
    """EnergyTracker, MorphologyTracker and SteadyStateTracker run on a mesh under the
    package's solver; the steady-state stop fires once the relative energy change over
    its window is below rtol (a loose 1e-2 here, reached at t ~ 1000 measured)."""
    grid = gm.capsule(10.0, 20.0, wavelength=LAM, vertices_per_wavelength=6.0)
    params = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5)
    eq = GSHPDE(params)
    state = pde.ScalarField(grid, rng.normal(scale=0.1, size=grid.num_vertices))
    energy = EnergyTracker(eq, interrupts=50)
    morph = MorphologyTracker(params.wavelength, interrupts=500)
    steady = SteadyStateTracker(eq, window=200.0, rtol=1e-2)
    eq.solve(state, t_range=5000, solver="spectral_etd", tracker=[energy, morph, steady])
    assert steady.steady and steady.t_steady < 5000
    assert energy._method == "spectral"  # the mesh basis' energy, the solver's Lyapunov one
    e = energy.to_arrays()["energy"]
    assert np.all(np.diff(e) <= 1e-12 * np.abs(e[1:]))
    # once per interrupt time, up to the stop: on meshes steps pass tracker times, so
    # each row is at the end of the step that passed its time (steps of at most ~50 here)
    times = np.array([h["t"] for h in morph.history])
    k = np.arange(len(times))
    assert times[0] == 0.0 and np.all((times >= 500.0 * k) & (times < 500.0 * k + 100.0))
    assert times[-1] <= steady.t_steady
    assert morph.history[0]["amplitude"] == pytest.approx(np.ptp(state.data))
    # saturated by then: inward valleys of several h on this small, strongly curved capsule
    assert morph.history[-1]["u_min"] < -2.0 and morph.history[-1]["label"] in LABELS


# -- morphology -----------------------------------------------------------------------------


def lattice_on_torus(t1, t2):
    """Inward hexagons commensurate with the torus angles (56 dimples round the tube axis,
    10 round the tube): wave numbers (56, 0), (-28, +-10)."""
    return -(np.cos(56 * t1) + np.cos(-28 * t1 + 10 * t2) + np.cos(-28 * t1 - 10 * t2))


def test_mesh_morphology_of_synthetic_torus_patterns():
    """On a torus mesh (R1 80, R2 16, 6 vertices per wavelength, 26,600 vertices): the
    commensurate lattice has 560 dimples, all 6-fold, charge 0 = 6 chi; stripes have
    none. Both torus measures agree with the spectral torus (regional_morphology) region
    by region: the dimple area fractions exactly (1 and 0), the lattice's stripe
    coherence to 0.015 (measured 0.108 / 0.134 inner / outer on this mesh, 0.105 / 0.143
    at 10 vertices per wavelength, against 0.103 / 0.143 spectral and 0.106 / 0.150 for
    the exact structure tensor of the lattice: the P1 gradients' error), the stripes' to
    0.005 (both above 0.99)."""
    lam = 9.1
    grid = gm.torus(80.0, 16.0, wavelength=lam, vertices_per_wavelength=6.0)
    t1, t2 = grid.surface.angles(grid.vertices)
    spectral = grid_for_wavelength(RevolutionTorus(80.0, 16.0), lam, points_per_wavelength=8)
    s1, s2 = np.meshgrid(*spectral.axes_coords, indexing="ij")
    names = {"K < 0": "inner", "K > 0": "outer"}
    k = 2 * np.pi / lam

    def stripes(a1, a2):  # rings round the tube, 16 a2 is the arc length along it
        return np.cos(k * 16.0 * a2)

    for make, label in ((lattice_on_torus, "hexagonal"), (stripes, "labyrinth")):
        mo = mesh_morphology(make(t1, t2), grid, lam)
        ref = regional_morphology(make(s1, s2), spectral, lam)
        assert mo.label == ref.label == label
        for name, other in names.items():
            r, q = mo.regions[name], ref.regions[other]
            assert r["dimple_area_fraction"] == q["dimple_area_fraction"]
            tol = 0.015 if label == "hexagonal" else 0.005
            assert abs(r["stripe_coherence"] - q["stripe_coherence"]) < tol, (name, r, q)
        if label == "hexagonal":
            assert mo.n_dimples == 560 and mo.n_6fold == 560 and mo.n_bumps == 0
            assert mo.topological_charge == mo.expected_charge == 0
        else:
            assert mo.n_dimples == 0


def icosahedral_dimples(radius, frequency, width):
    """Gaussian dimples at the vertices of a geodesic icosphere: a triangular lattice on
    the sphere with exactly twelve 5-fold sites."""
    sites = radius * geodesic_sphere(frequency)[0]

    def field(x):
        d2 = ((x[:, None, :] - sites[None]) ** 2).sum(-1)
        return -np.exp(-d2 / (2 * width**2)).sum(axis=1)

    return sites, field


def test_sphere_lattice_has_twelve_five_fold_dimples():
    """A lattice of Gaussian dimples at the sites of a frequency-8 icosphere (642 sites,
    spacing about 1.15 wavelengths) on an icosphere mesh: every site is found (within
    half an edge), the 12 valence-5 sites are the 5-fold dimples, all others 6-fold,
    charge 12 = 6 chi; one region (constant curvature)."""
    radius = 8 * 1.155 * LAM / 1.2  # frequency 8: mean site spacing 1.2 R / 8
    # dimples of width 0.2 lambda: their inward components (area about 0.25 lambda^2 plus
    # the vertex cells on their rim) stay below the 0.6 lambda^2 of an isolated dimple
    sites, field = icosahedral_dimples(radius, 8, 0.2 * LAM)
    grid = gm.icosphere(radius, wavelength=LAM, vertices_per_wavelength=6.0)
    mo = analyze(field(grid.vertices), grid=grid, wavelength=LAM)
    assert mo.n_dimples == len(sites) == 642
    found = np.array(mo.dimple_positions)
    d = np.sqrt(((found[:, None] - sites[None]) ** 2).sum(-1)).min(axis=1)
    assert d.max() <= 0.5 * grid.edge_lengths.max()
    assert (mo.n_5fold, mo.n_6fold, mo.n_7fold, mo.n_other_fold) == (12, 630, 0, 0)
    assert mo.topological_charge == mo.expected_charge == 12
    assert list(mo.regions) == ["all"] and mo.label == "hexagonal"


def test_capsule_regions_split_caps_and_cylinder():
    """Regions by |H| on a capsule: the caps (|H| = 1/r) and the cylinder (1/(2r));
    stripes round the axis read as labyrinth with coherence above 0.95 on the cylinder
    (1 for ideal stripes; the caps bend them); user regions by mask or function."""
    grid = gm.capsule(10.0, 30.0, wavelength=LAM, vertices_per_wavelength=8.0)
    z = grid.vertices[:, 2]
    mo = mesh_morphology(np.cos(2 * np.pi * z / LAM), grid, LAM)
    caps = mo.regions["high |H|"]
    cyl = mo.regions["low |H|"]
    assert caps["H_max"] == pytest.approx(-0.1, rel=1e-9)  # -1/r, exact (analytic)
    assert cyl["H_min"] == pytest.approx(-0.05, rel=1e-9)  # -1/(2r)
    assert cyl["label"] == "labyrinth" and cyl["stripe_coherence"] > 0.95
    with pytest.raises(ValueError, match="one boolean per vertex"):
        mesh_morphology(z, grid, LAM, regions={"bad": z[:10] > 0})
    custom = mesh_morphology(z, grid, LAM, regions={"top": lambda x: x[:, 2] > 0})
    assert list(custom.regions) == ["top"]


# -- figure ---------------------------------------------------------------------------------


def test_mesh_figure_colours_and_run_dispatch():
    """Faces in the paper's colours (the most inward face red, the most outward blue,
    limits symmetric about 0); plot_run draws two opposite views of a mesh field."""
    grid = gm.icosphere(10.0, 2)
    field = pde.ScalarField(grid, grid.vertices[:, 2] / 10.0)
    fig = plotting.plot_mesh_3d(field)
    (poly,) = fig.axes[0].collections
    lim = np.abs(field.data).max()
    face_u = field.data[grid.faces].mean(axis=1)
    expect = matplotlib.colormaps[plotting.WRINKLE_CMAP]((face_u + lim) / (2 * lim))
    # the collection may hold its faces in drawing order: compare the sorted colours
    got = poly.get_facecolors()
    order = np.lexsort(got.T[::-1])
    np.testing.assert_allclose(got[order], expect[np.lexsort(expect.T[::-1])], atol=1e-12)
    r, _, b, _ = expect[np.argmin(face_u)]
    assert r > b  # inward red
    r, _, b, _ = expect[np.argmax(face_u)]
    assert b > r  # outward blue
    scene = {"gamma0": -0.08, "a": 0.0151, "c": 0.0095}
    run_fig = plotting.plot_run(field, title="t", scene=scene)
    assert sum(ax.name == "3d" for ax in run_fig.axes) == 2
    # the scene and the mesh in the title's first line, the caller's title the second
    head, tail = run_fig._suptitle.get_text().split("\n")
    assert head.endswith(f"triangle mesh, {grid.num_vertices} vertices") and tail == "t"
    with pytest.raises(ValueError, match="views"):
        plotting.plot_mesh_3d(field, views=3)


def test_mesh_lengths_above_max_length_refused():
    """RunConfig and make_grid refuse mesh lengths above MAX_LENGTH with the parameter's
    name (regression: only size, R1 and R2 were checked), before any file is read."""
    from gsh_pypde.geometries import MAX_LENGTH, make_grid

    params = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095)
    huge = 10 * MAX_LENGTH
    for geometry, options in (
        ("ellipsoid", {"axes": (20.0, huge, 20.0)}),
        ("capsule", {"capsule_radius": huge}),
        ("capsule", {"capsule_length": huge}),
        ("mesh", {"mesh": "nowhere.obj", "scale": huge}),
    ):
        name = next(iter(options)) if geometry != "mesh" else "scale"
        with pytest.raises(ValueError, match=f"{name} = .* is out of range"):
            RunConfig(geometry=geometry, **options)
        with pytest.raises(ValueError, match=f"{name} = .* is out of range"):
            make_grid(params, geometry, **options)


def test_ctrl_c_during_a_mesh_run(tmp_path):
    """SIGINT (Ctrl-C) during a mesh run: exit 130, the summary says interrupted at the
    state it kept (field.h5 at the summary's t), and the same command resumes from it."""
    out = tmp_path / "run"
    argv = [
        sys.executable, "-m", "gsh_pypde", "run", *CAPSULE_FLAGS, "--t-end", "40000",
        "--dt", "0.5", "--no-steady", "--quiet", "--out", str(out),
    ]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 180
    while not (out / "checkpoint.h5").is_file() and time.time() < deadline:
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=120) == 130
    assert "Traceback" not in proc.stderr.read().decode()
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and 0 < s["t_end"] < 40000
    assert read_field(out / "field.h5")[1] == pytest.approx(s["t_end"])
    argv[argv.index("40000")] = str(s["t_end"] + 5)
    done = subprocess.run(argv + ["--json"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    resumed = json.loads(done.stdout)
    assert resumed["t_start"] == pytest.approx(s["t_end"]) and resumed["status"] == "finished"


@pytest.mark.slow
def test_tutorial_07_meshes(tmp_path):
    """Tutorial 7 in FAST mode (the draft preset, 6 vertices per wavelength): one stress
    per shape inside the band where the regions differ; labyrinths first in the weakly
    curved region of both (measured dimple area fractions low |H| / high |H|: spheroid
    0.27 / 0.79 at a = 0.011, capsule 0.61 / 0.89 at a = 0.013; 0.37 / 0.91 and
    0.68 / 0.91 at the default 8 vertices per wavelength).

    Needs ``07_meshes.py`` in ``test_tutorials.test_tutorials_are_all_tested``."""
    from test_tutorials import run_tutorial

    res = run_tutorial("07_meshes.py", tmp_path)
    assert res["first_labyrinth"] == "ellipsoid:low |H|,capsule:low |H|"
    assert (tmp_path / "figures" / "07_meshes.png").is_file()


@pytest.mark.slow
def test_fig_s1_on_an_icosphere_mesh_against_the_spectral_sphere():
    """SI Fig. S1 (R/h = 80, gamma0 = -0.08, a = 0.0151, c = 0.0095) to t = 3000 from
    the same band-limited noise on the spectral sphere (lmax 111, Table 1 b, Gamma1,
    Gamma2) and on an icosphere at 8 vertices per wavelength (72,252 vertices; the
    curvature-tensor form, b of SI Eq. 33c): inward hexagons on both, and dimple
    counts within 7 %. Measured: 790 on the mesh against 835 on the sphere (5.4 %).
    The gap is the mesh's discretisation error at 8 vertices per wavelength:
    benchmarks/mesh_ops.py measures the energy density of this scene 4.9 % off there,
    2.2 % at 12 vertices per wavelength (second order); 7 % leaves room for a pattern
    from noise that differs by a few dimples in 800."""
    from gsh_pypde.grids import SphereSurfaceGrid

    radius = 80.0
    low = SphereSurfaceGrid(radius=radius, lmax=60)
    noise = low.resample(np.random.default_rng(1).normal(size=low.shape), low)
    noise *= 0.1 / np.sqrt(np.mean(noise**2))
    sphere = SphereSurfaceGrid(radius=radius, lmax=111)
    th, ph = np.meshgrid(*sphere.axes_coords, indexing="ij")
    u_s = pde.ScalarField(sphere, low.interpolate_spectral(noise, np.stack([th, ph], -1)))
    p_sphere = GSHParameters.from_coefficients(
        gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5, radius=radius
    )
    p_mesh = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, nu=0.5)
    mesh = gm.icosphere(radius, wavelength=p_mesh.wavelength, vertices_per_wavelength=8.0)
    v = mesh.vertices
    pts = np.stack([np.arccos(np.clip(v[:, 2] / radius, -1, 1)), np.arctan2(v[:, 1], v[:, 0])], -1)
    u_m = pde.ScalarField(mesh, low.interpolate_spectral(noise, pts))
    out = {}
    for name, eq, u0 in (
        ("sphere", GSHPDE(p_sphere), u_s),
        ("mesh", GSHPDE(p_mesh, local_b=True), u_m),
    ):
        final = eq.solve(u0, t_range=3000.0, solver="spectral_etd", tolerance=1e-4, tracker=None)
        out[name] = analyze(final, wavelength=p_mesh.wavelength)
    s, m = out["sphere"], out["mesh"]
    assert s.label == m.label == "hexagonal", (s.description, m.description)
    assert s.inward and m.inward
    assert m.n_dimples == pytest.approx(s.n_dimples, rel=0.07), (m.n_dimples, s.n_dimples)


@pytest.mark.slow
def test_fig_s2_on_a_torus_mesh_against_the_spectral_torus():
    """SI Fig. S2's end members (R1 80, R2 16, gamma0 -0.079, c 0.075; a = 0.017 and
    0.007) to t = 6000 from noise, on the torus mesh (6 vertices per wavelength, about
    26,600 vertices) and on the spectral torus (draft preset): the same labels in both
    regions, hexagons at 0.017 and labyrinths at 0.007, and both measures per region
    within 0.15 of the spectral torus (the draft spectral test measured 1.00 / 1.00 and
    0.03 / 0.03 dimple area; a different discretisation from the same seed grows a
    different pattern, so only the regional measures can agree)."""
    scene = {"gamma0": -0.079, "c": 0.075, "nu": 0.5}
    for a in (0.017, 0.007):
        regions = {}
        for geometry, extra in (
            ("torus", {"accuracy": "draft"}),
            ("torus-mesh", {"vertices_per_wavelength": 6.0}),
        ):
            config = RunConfig(
                geometry=geometry,
                scene={**scene, "a": a},
                t_end=6000.0,
                steady_rtol=0.0,
                **extra,
            )
            regions[geometry] = run_scene(config).summary["morphology"]["regions"]
        spectral = regions["torus"]
        mesh = dict(
            zip(
                ("inner", "outer"),
                (regions["torus-mesh"][k] for k in ("K < 0", "K > 0")),
                strict=True,
            )
        )
        for side in ("inner", "outer"):
            assert mesh[side]["label"] == spectral[side]["label"], (a, side, regions)
            for key in ("dimple_area_fraction", "stripe_coherence"):
                assert mesh[side][key] == pytest.approx(spectral[side][key], abs=0.15), (
                    a,
                    side,
                    key,
                    regions,
                )


def test_a_missing_mesh_file_says_so_without_meshio(tmp_path, monkeypatch):
    """Regression: without meshio (the README's test install) a mistyped --mesh path said
    'needs meshio' instead of that the file does not exist."""
    from gsh_pypde.grids import mesh_io

    def no_meshio():
        raise ImportError("reading and writing mesh files needs meshio")

    monkeypatch.setattr(mesh_io, "_meshio", no_meshio)
    with pytest.raises(ValueError, match="does not exist"):
        mesh_io.read_mesh(tmp_path / "nope.obj")


def test_surface_runs_flag_curvature_beyond_the_expansion(tmp_path):
    """Regression: a capsule of radius 2 h (wavelength 9 h) ran with validity 0 and
    in_range true. The surface criterion equals the sphere's own validity measure on a
    sphere (k1 = k2 = 1/R), and stays silent on a large one."""
    from gsh_pypde import Sphere, SurfaceOfRevolutionGrid
    from gsh_pypde.geometries import surface_curvature_note

    planar = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, sigma_e=1.0)
    sphere16 = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=1 / 16, sigma_e=1.0)
    note = surface_curvature_note(planar, SurfaceOfRevolutionGrid(Sphere(16.0), 33, 64))
    assert note is not None and f"= {sphere16.validity:.3g} >" in note
    assert surface_curvature_note(planar, SurfaceOfRevolutionGrid(Sphere(80.0), 33, 64)) is None
    cfg = RunConfig(
        geometry="capsule", capsule_radius=2.0, capsule_length=4.0, t_end=5.0, steady_rtol=0,
        scene={"eta": 0.328, "sigma_e": 1.0},
    )  # fmt: skip
    res = run_scene(cfg, tmp_path / "c", progress=False)
    assert res.summary["regime"]["in_range"] is False
    assert any("principal curvature" in n for n in res.summary["regime"]["notes"])


def test_stl_and_obj_of_one_surface_run_alike_and_write_a_paraview_series(tmp_path):
    """The same sphere as OBJ (float64, one vertex order) and as STL (float32 corners
    of every triangle, welded on reading, another order): the same start and the same
    run; each run writes field.pvd, a time series of VTU files meshio reads back."""
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    sphere = gm.icosphere(1.0, frequency=16)
    meshio.write(tmp_path / "s.obj", meshio.Mesh(sphere.vertices, [("triangle", sphere.faces)]))
    rev = sphere.faces[::-1]  # another face order: STL corners come in it
    corners = sphere.vertices[rev].reshape(-1, 3)
    soup = np.arange(len(corners)).reshape(-1, 3)
    meshio.write(tmp_path / "s.stl", meshio.Mesh(corners, [("triangle", soup)]), binary=True)
    res = {}
    for suffix in ("obj", "stl"):
        cfg = RunConfig(geometry="mesh", mesh=str(tmp_path / f"s.{suffix}"), scale=12.0, t_end=10.0)
        res[suffix] = run_scene(cfg, tmp_path / suffix)
    obj, stl = res["obj"], res["stl"]
    assert obj.state.grid.num_vertices == stl.state.grid.num_vertices
    # the STL's float32 coordinates (6e-8 relative) are all that differs: energies
    # agree to far better than the runs' own tolerance (1e-4)
    assert stl.summary["energy"] == pytest.approx(obj.summary["energy"], rel=1e-4)
    out = tmp_path / "obj"
    entries = mesh_io.read_pvd(out / "field.pvd")
    times = [t for t, _ in entries]
    assert len(entries) >= 2 and times == sorted(times) and times[0] == 0.0
    last = meshio.read(out / entries[-1][1])
    assert set(last.point_data) >= {"u", "H", "K", "vertices_per_wavelength"}
    assert float(np.ravel(last.field_data["H_sign"])[0]) == -1.0
    first = meshio.read(out / entries[0][1])
    assert not np.allclose(first.point_data["u"], last.point_data["u"])


def test_a_mesh_smaller_than_a_wavelength_hints_at_scale_and_refining_is_capped(tmp_path):
    """A unit sphere read without --scale (a file in other units): warned with the hint
    to give --scale; a refinement past MAX_REFINED_VERTICES is refused in one line."""
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    from gsh_pypde.geometries import make_grid

    sphere = gm.icosphere(1.0, frequency=30)  # 9002 vertices
    path = tmp_path / "unit.obj"
    meshio.write(path, meshio.Mesh(sphere.vertices, [("triangle", sphere.faces)]))
    params = GSHParameters.from_coefficients(gamma0=-0.08, a=0.015, c=0.0095, nu=0.5)
    with pytest.warns(UserWarning, match=r"radius 1(\.0+)? h, less than one wavelength .*--scale"):
        make_grid(params, "mesh", mesh=str(path))
    with pytest.raises(ValueError, match="refine = 4 would make about 2,304,512 vertices") as info:
        make_grid(params, "mesh", mesh=str(path), scale=12.0, refine=4)
    assert "\n" not in str(info.value)


def test_a_noisy_file_mesh_run_reports_its_curvature_quality(tmp_path):
    """The run summary of a noisy sphere file carries the curvature quality and the
    warning naming the measure; with --curvature-radius the warning is gone."""
    meshio = pytest.importorskip("meshio", reason="mesh files need the [mesh] extra")
    clean = gm.icosphere(20.0, wavelength=LAM, vertices_per_wavelength=8.0)
    rng = np.random.default_rng(0)
    dr = 0.05 * clean.mean_edge_length * rng.normal(size=(clean.num_vertices, 1))
    path = tmp_path / "noisy.ply"
    meshio.write(path, meshio.Mesh(clean.vertices * (1 + dr / 20.0), [("triangle", clean.faces)]))
    runs = {}
    for name, extra in (("raw", {}), ("smooth", {"curvature_radius": 0.75})):
        cfg = RunConfig(geometry="mesh", mesh=str(path), t_end=1.0, **extra)
        runs[name] = run_scene(cfg, tmp_path / name).summary
    raw, smooth = runs["raw"], runs["smooth"]
    assert any("noisy curvature" in w and "scatter of H" in w for w in raw["warnings"])
    assert not any("noisy curvature" in w for w in smooth["warnings"])
    # 0.05 mean edges of jitter on R 20 (edges 1.13 h): the 2-ring fits scatter H far
    # beyond the 5 % bound; over 0.75 wavelengths well within it
    assert raw["resolution"]["curvature_quality"]["H_scatter"] > 0.5
    assert smooth["resolution"]["curvature_quality"]["H_scatter"] < gm.MAX_H_SCATTER
