"""Figures build without error and use the paper's colour convention."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from gsh_pypde import plotting  # noqa: E402


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_inward_is_red_outward_is_blue():
    cmap = plt.get_cmap(plotting.WRINKLE_CMAP)
    r, g, b, _ = cmap(0.0)  # most negative u
    assert r > b
    r, g, b, _ = cmap(1.0)  # most positive u
    assert b > r


def test_sphere_views():
    th = (np.arange(16) + 0.5) * np.pi / 16
    ph = np.arange(32) * 2 * np.pi / 32
    u = np.cos(3 * th)[:, None] * np.sin(2 * ph)[None, :]
    fig = plotting.plot_sphere_map(theta=th, phi=ph, data=u)
    (mesh,) = fig.axes[0].collections
    assert mesh.norm.vmin == pytest.approx(-np.abs(u).max())  # symmetric about u = 0
    fig3 = plotting.plot_sphere_3d(theta=th, phi=ph, data=u, exaggerate=0.1)
    (surface,) = fig3.axes[0].collections
    # closed surface: (16 + 2 pole rings - 1) x 32 facets, each coloured by u
    assert len(surface.get_facecolors()) == 17 * 32
    with pytest.raises(ValueError, match="does not match"):
        plotting.plot_sphere_map(theta=th, phi=ph, data=u.T)


def test_planar_field():
    import pde

    grid = pde.CartesianGrid([[0, 10], [0, 20]], [8, 16], periodic=True)
    field = pde.ScalarField.from_expression(grid, "sin(x) * cos(y)")
    fig = plotting.plot_field(field, title="t")
    assert fig.axes[0].get_xlabel() == "x / h"


def test_theory_diagrams():
    points = [{"R_over_h": 40.0, "sigma_e": 1.0, "morphology": "hexagonal"}]
    fig = plotting.plot_phase_diagram(points=points)
    assert fig.axes[0].get_xscale() == "log"
    sweeps = [{"sigma_e": [0.0, 1.0], "amplitude": [1.2, 2.6], "direction": "down"}]
    fig = plotting.plot_bifurcation(1 / 40, sweeps=sweeps)
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert r"$U_H$ (Eq. 4)" in labels and r"$U_L = 2\sqrt{\Sigma_e}$" in labels
    (sim,) = [line for line in ax.get_lines() if "simulation" in line.get_label()]
    np.testing.assert_array_equal(sim.get_ydata(), [1.2, 2.6])
