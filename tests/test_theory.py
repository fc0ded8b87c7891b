"""Closed-form predictions checked against independent derivations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gsh_pypde import theory
from gsh_pypde.parameters import GSHParameters

ROUNDOFF = 1e-12


@given(bu=st.floats(0.0, 5.0), sigma=st.floats(0.0, 20.0))
def test_hexagon_amplitude_solves_amplitude_equation(bu, sigma):
    """Hexagons u = 2R sum_j cos(k_j x) of the SH normal form obey the amplitude equation
    dR/dT = eps R + 2|B| R^2 - 15 R^3 (self-interaction 3 + cross-interaction 2 x 6).
    In units of h with r = R u* and eps u*^2 = 3 Sigma_e / 4 (SI Eq. 69) a nonzero steady
    amplitude solves 3 Sigma_e / 4 + 2 (B u*) r - 15 r^2 = 0, r = |A_hex| / 2."""
    r = theory.hexagon_amplitude(sigma, bu) / 2
    residual = 0.75 * sigma + 2 * bu * r - 15 * r**2
    assert residual == pytest.approx(0.0, abs=1e-10 * (1 + sigma + bu**2))
    assert r >= 0


def test_U_hexagon_is_peak_to_peak_of_eq71():
    """U_H = 9/2 |A|: sample u_H = A [cos kx + 2 cos(kx/2) cos(sqrt3 k y/2)], A < 0."""
    A = -0.7
    x, y = np.meshgrid(np.linspace(0, 4 * np.pi, 801), np.linspace(0, 4 * np.pi / np.sqrt(3), 801))
    u = A * (np.cos(x) + 2 * np.cos(x / 2) * np.cos(np.sqrt(3) * y / 2))
    assert u.min() == pytest.approx(3 * A, rel=1e-6)  # dimple at the origin, exactly sampled
    assert u.max() == pytest.approx(-1.5 * A, rel=1e-4)  # peak sampled to grid accuracy
    # the two extremes give U_H = 4.5 |A|; inward dimples are twice as deep as peaks
    assert (u.max() - u.min()) / abs(A) == pytest.approx(4.5, rel=1e-4)
    assert theory.U_hexagon(1.0, 0.3) == pytest.approx(4.5 * theory.hexagon_amplitude(1.0, 0.3))


def test_eq4_special_values():
    # planar: U_H = (3/5) sqrt(45 Sigma / 4) = 9 sqrt(5) / 10 sqrt(Sigma)
    assert theory.U_hexagon(2.0, 0.0) == pytest.approx(0.9 * math.sqrt(5) * math.sqrt(2.0))
    # at onset: 6/5 B u*, and with the leading-order B u* this is 9 kappa / (10 c1)
    k, c1 = 0.025, 0.0188
    bu = theory.Bu_star_leading(k, c1)
    assert theory.U_hexagon(0.0, bu) == pytest.approx(9 * k / (10 * c1), rel=ROUNDOFF)
    assert theory.hysteresis_height(k, c1) == pytest.approx(9 * k / (10 * c1), rel=ROUNDOFF)
    # saddle node: the discriminant vanishes at -4 (B u*)^2 / 45 = -kappa^2 / (20 c1^2)
    s0 = theory.hexagon_existence_threshold(bu)
    assert s0 == pytest.approx(-(k**2) / (20 * c1**2), rel=ROUNDOFF)
    assert theory.hysteresis_width(k, c1) == pytest.approx(-s0, rel=ROUNDOFF)
    # both branches meet there
    up = theory.U_hexagon(s0 * (1 - 1e-12), bu)
    down = theory.U_hexagon(s0 * (1 - 1e-12), bu, branch="unstable")
    assert up == pytest.approx(down, rel=1e-5)  # sqrt of a 1e-12 relative offset
    with pytest.raises(ValueError, match="saddle node"):
        theory.U_hexagon(2 * s0, bu)
    with pytest.raises(ValueError, match="unstable"):
        theory.U_hexagon(1.0, bu, branch="unstable")


def test_labyrinth_and_planar_laws():
    assert theory.U_labyrinth(4.0) == pytest.approx(4.0)
    assert theory.stripe_amplitude_planar(4.0) == pytest.approx(2.0)
    # SI Eq. 73 with nu = 0.5: 2 / sqrt(11 + 3 - 1.25)
    assert theory.hexagon_amplitude_planar(1.0, 0.5) == pytest.approx(2 / math.sqrt(12.75))
    np.testing.assert_allclose(theory.U_labyrinth([0.0, 1.0]), [0.0, 2.0])
    with pytest.raises(ValueError, match="sigma_e"):
        theory.U_labyrinth(-0.1)


def test_boundaries_eq3_and_fig4_thresholds():
    b = theory.boundaries_eq3(1 / 40, 0.0188)
    # Fig. 4 (R/h = 40) quotes thresholds near 1.75 and 7.5
    assert b["hexagon_bistable"] == pytest.approx(1.7683, rel=1e-4)
    assert b["bistable_labyrinth"] == pytest.approx(4 * b["hexagon_bistable"], rel=ROUNDOFF)
    arr = theory.boundaries_eq3(np.array([0.01, 0.02]))
    assert arr["hexagon_bistable"].shape == (2,)
    loops = theory.hysteresis_loops(1 / 40)
    assert loops["bistable"]["down"] < loops["bistable"]["up"]
    assert loops["onset"]["down"] < 0 == loops["onset"]["up"]


@pytest.mark.parametrize(
    ("eps_over_b2", "phase", "stable"),
    [
        (-0.5, "flat", ("flat",)),
        (-0.05, "flat", ("flat", "hexagonal")),  # subcritical hexagons (> -1/15)
        (1.0, "hexagonal", ("hexagonal",)),
        (3.0, "bistable", ("hexagonal", "labyrinth")),
        (6.0, "labyrinth", ("labyrinth",)),
    ],
)
def test_normal_form_criteria(eps_over_b2, phase, stable):
    B = 0.4
    A = 1 - eps_over_b2 * B**2
    assert theory.phase_from_normal_form(A, B) == phase
    assert theory.stable_patterns(A, B) == stable


@given(kappa=st.floats(1e-4, 5e-3), r=st.floats(0.05, 8.0))
def test_eq3_and_normal_form_phases_agree_at_small_kappa(kappa, r):
    """Away from the boundaries (5 % margin, larger than the O(kappa^2) shift) the two
    criteria give the same phase."""
    for edge in (1.0, 4.0):
        if abs(r / edge - 1) < 0.05:
            return
    c1 = 0.0188
    p = GSHParameters.from_dimensionless(
        eta=0.2, nu=0.5, kappa=kappa, sigma_e=r * kappa**2 / c1**2, c1=c1
    )
    assert p.phase == p.phase_normal_form


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: theory.planar_wavelength(0.0), "eta"),
        (lambda: theory.boundaries_eq3(-1.0), "kappa"),
        (lambda: theory.boundaries_eq3(0.1, c1=0.0), "c1"),
        (lambda: theory.hexagon_amplitude(1.0, -0.1), "Bu_star"),
        (lambda: theory.hexagon_amplitude(float("nan"), 0.1), "sigma_e"),
        (lambda: theory.hexagon_amplitude(1.0, 0.1, branch="x"), "branch"),
        (lambda: theory.phase_eq3(float("inf"), 0.01), "sigma_e"),
        (lambda: theory.stable_patterns(float("nan"), 0.1), "A"),
        (lambda: theory.hexagon_amplitude_planar(1.0, nu=0.9), "nu"),
        (
            lambda: theory.boundaries_normal_form(GSHParameters(gamma0=-0.1, a=0.0, c=0.01)),
            "material",
        ),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
