"""Material -> coefficient mapping: invariants of the theory and bad input."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gsh_pypde import theory
from gsh_pypde.parameters import (
    C1_DEFAULT,
    VALIDITY_WARN,
    CurvatureExpansionWarning,
    GSHParameters,
    StiffnessRatioWarning,
    params_from_scene,
)

# round-off of a handful of float operations on O(1) numbers
ROUNDOFF = 1e-12

etas = st.floats(1e-3, 0.9)
nus = st.floats(-0.9, 0.5)
c1s = st.floats(1e-3, 0.2)
sigmas = st.floats(-1.0, 20.0)
small_kappas = st.floats(1e-5, 0.02)


def quiet(**kw) -> GSHParameters:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return GSHParameters.from_dimensionless(**kw)


# ---------------------------------------------------------------------- planar limit
@given(eta=etas, nu=nus, c1=c1s)
def test_onset_A_is_one_in_planar_limit(eta, nu, c1):
    """At Sigma_e = 0 and kappa = 0, a equals a_c exactly (SI Eq. 54-55): A = 1."""
    nf = quiet(eta=eta, nu=nu, kappa=0.0, sigma_e=0.0, c1=c1).normal_form
    assert nf.A == pytest.approx(1.0, abs=ROUNDOFF)
    assert nf.B == 0.0


@given(eta=etas, nu=nus, c1=c1s, sigma=sigmas)
def test_planar_amplitude_matching(eta, nu, c1, sigma):
    """Planar: 1 - A = 3 Sigma_e / (4 u*^2) (SI Eq. 69), so the stripe amplitude of the
    normal form (2/sqrt 3) u* sqrt(1 - A) (SI Eq. 68) is the classical sqrt(Sigma_e)."""
    nf = quiet(eta=eta, nu=nu, kappa=0.0, sigma_e=sigma, c1=c1).normal_form
    assert 1.0 - nf.A == pytest.approx(0.75 * sigma / nf.u_star**2, rel=1e-9, abs=ROUNDOFF)
    if sigma > 1e-6:  # below, the round-off of 1 - A dominates sqrt(1 - A)
        amp = 2.0 / math.sqrt(3.0) * nf.u_star * math.sqrt(1.0 - nf.A)
        # 1 - A is a difference of O(1) numbers: its absolute round-off (up to ROUNDOFF)
        # becomes a relative error ROUNDOFF / (2 (1 - A)) of the square root (1.7e-9 at
        # Sigma_e 1e-5, eta 0.83, nu 0, c1 0.001: 1 - A = 2e-6)
        rel = 1e-9 + 0.5 * ROUNDOFF / (1.0 - nf.A)
        assert amp == pytest.approx(theory.stripe_amplitude_planar(sigma), rel=rel)


@given(eta=etas, nu=nus)
def test_wavelength_law(eta, nu):
    """lambda = 2 pi eta^(-1/3) in the planar limit (SI Eq. 47-49)."""
    p = quiet(eta=eta, nu=nu)
    assert p.wavelength == pytest.approx(2 * math.pi * eta ** (-1 / 3), rel=ROUNDOFF)
    assert p.wavelength == pytest.approx(theory.planar_wavelength(eta), rel=ROUNDOFF)
    # k_c is the maximum of the linear growth rate -gamma0 k^2 - gamma2 k^4 - a
    k = np.linspace(0.5, 1.5, 2001) * p.k_c
    rate = -p.gamma0 * k**2 - p.gamma2 * k**4 - p.a
    assert k[np.argmax(rate)] == pytest.approx(p.k_c, rel=1e-3)  # grid spacing 5e-4


# ---------------------------------------------------------------------- curvature
@given(eta=etas, nu=nus, kappa=small_kappas)
def test_table1_onset_residual_is_exact_fourth_order(eta, nu, kappa):
    """Table 1 truncates gamma0 and a at kappa^2: with X = 2(1+nu)/eta^(2/3) - 1/3 one
    has a(Sigma=0) = 3 gamma0^2 - 3 X^2 kappa^4 exactly, i.e.
    1 - A(Sigma=0) = X^2 kappa^4 / gamma0^2 -- re-derived independently of the code."""
    p = quiet(eta=eta, nu=nu, kappa=kappa, sigma_e=0.0)
    X = 2 * (1 + nu) / eta ** (2 / 3) - 1 / 3
    expected = X**2 * kappa**4 / p.gamma0**2
    assert 1.0 - p.normal_form.A == pytest.approx(expected, rel=1e-6, abs=1e-15)
    if nu >= 0:  # then 0 <= X <= 2(1+nu) eta^(-2/3): the residual is below validity^2
        assert 1.0 - p.normal_form.A <= p.validity**2 * (1 + 1e-9) + ROUNDOFF


def test_eq3_recovered_from_normal_form_as_kappa_to_zero():
    """Normal-form boundaries (SI Eq. 75, full Table 1) -> Eq. 3 as kappa -> 0.

    B u* = (1+nu) kappa (|gamma0| + kappa^2) / (c/3 + Gamma2 |gamma0|) and gamma0 carry
    relative corrections of order kappa^2, so the deviation must fall like kappa^2."""
    kappas = np.array([1e-2, 3e-3, 1e-3, 3e-4, 1e-4])
    devs = {key: [] for key in ("hexagon_onset", "hexagon_bistable", "bistable_labyrinth")}
    flat = []
    for kappa in kappas:
        p = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=kappa, sigma_e=1.0)
        nb = theory.boundaries_normal_form(p)
        eb = theory.boundaries_eq3(kappa, C1_DEFAULT)
        for key in devs:
            devs[key].append(abs(nb[key] / eb[key] - 1.0))
        flat.append(abs(nb["flat"]))
    # A = 1 at Sigma_e = 0 up to the O(kappa^4) truncation of Table 1
    assert np.polyfit(np.log(kappas), np.log(flat), 1)[0] == pytest.approx(4.0, abs=0.05)
    for key, dev in devs.items():
        slope = np.polyfit(np.log(kappas), np.log(dev), 1)[0]
        assert slope == pytest.approx(2.0, abs=0.1), key  # first correction O(kappa^2)
        assert dev[-1] < 1e-5, key  # at kappa = 1e-4 the criteria agree to 1e-5


def test_Bu_star_leading_order():
    """B u* -> 3 kappa / (4 c1) (SI Eq. 81) with a relative error O(kappa^2)."""
    kappas = np.array([1e-2, 1e-3, 1e-4])
    dev = []
    for kappa in kappas:
        nf = GSHParameters.from_dimensionless(eta=0.1, nu=0.3, kappa=kappa).normal_form
        dev.append(abs(nf.B * nf.u_star / theory.Bu_star_leading(kappa) - 1))
    assert np.polyfit(np.log(kappas), np.log(dev), 1)[0] == pytest.approx(2.0, abs=0.1)


def test_table1_values_by_hand():
    """One scene computed by hand from Table 1 (eta = 0.328, nu = 0.5, kappa = 0.025)."""
    eta, nu, k, c1 = 0.328, 0.5, 0.025, 0.0188
    e23 = eta ** (2 / 3)
    g0 = -e23 / 6 - (3.0 / e23 - 1 / 3) * k**2
    c = e23 * c1  # 2 (1 + nu) / 3 = 1
    G2 = 0.75 * k**2
    a2 = -(eta ** (4 / 3)) * (c + 3 * abs(g0) * G2) / (48 * g0**2)
    p = GSHParameters.from_dimensionless(eta=eta, nu=nu, kappa=k, sigma_e=2.0, c1=c1)
    assert p.gamma0 == pytest.approx(g0, rel=ROUNDOFF)
    assert p.c == pytest.approx(c, rel=ROUNDOFF)
    assert p.b == pytest.approx(4.5 * k**3, rel=ROUNDOFF)
    assert p.Gamma1 == pytest.approx(0.75 * k, rel=ROUNDOFF)
    assert p.Gamma2 == pytest.approx(G2, rel=ROUNDOFF)
    assert p.a == pytest.approx(eta ** (4 / 3) / 12 + (9 - e23) / 3 * k**2 + 2.0 * a2, rel=ROUNDOFF)
    assert p.radius == pytest.approx(40.0)


def test_gamma0_onset_corrected_is_eq57():
    """SI Eq. 57 solves the onset condition gamma0^2 / (4 gamma2 a_c(kappa)) = 1 (Eq. 56)
    with the untruncated a of SI Eq. 44; Table 1 agrees with it to O(kappa^4)."""
    eta, nu, k = 0.2, 0.4, 0.01
    p = GSHParameters.from_dimensionless(eta=eta, nu=nu, kappa=k)
    g0 = p.gamma0_onset_corrected
    gbar_1pnu = g0 - k**2 / 3  # gamma0 = gbar (1 + nu) + kappa^2 / 3, SI Eq. 44
    a_full = 2 * (1 + nu) * k**2 + 2 * gbar_1pnu * k**2 + k**4 / 3 + eta ** (4 / 3) / 12
    assert g0**2 / (4 * p.gamma2 * a_full) == pytest.approx(1.0, rel=1e-12)
    # Table 1 drops the x^2/8 term of sqrt(1 + x), x = 24 (1+nu) kappa^2 / eta^(4/3):
    # gamma0 - gamma0_57 = -12 (1+nu)^2 kappa^4 / eta^2 (1 + O(x)), x = 3 % here
    assert p.gamma0 - g0 == pytest.approx(-12 * (1 + nu) ** 2 * k**4 / eta**2, rel=0.1)


def test_validity_warning():
    with pytest.warns(CurvatureExpansionWarning, match="0.2"):
        p = GSHParameters.from_dimensionless(eta=0.05, nu=0.5, kappa=0.05)
    assert p.validity > VALIDITY_WARN and p.validity_ok is False
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p = GSHParameters.from_dimensionless(eta=0.328, nu=0.5, kappa=0.025)
    assert p.validity == pytest.approx(12 * 1.5 * 0.025**2 * 0.328 ** (-4 / 3))
    assert p.validity_ok is True


def test_stiffness_warning():
    with pytest.warns(StiffnessRatioWarning, match="eta"):
        GSHParameters.from_dimensionless(eta=2.0)


# ---------------------------------------------------------------------- three ways in
@settings(max_examples=50)
@given(
    E_f=st.floats(1.0, 1e9),
    ratio=st.floats(1e-3, 0.3),
    nu=nus,
    h=st.floats(1e-6, 1e3),
    R_over_h=st.floats(2.0, 1e4),
    sigma=sigmas,
)
def test_from_physical_agrees_with_dimensionless(E_f, ratio, nu, h, R_over_h, sigma):
    """Any consistent units: only 3 E_s/E_f and h/R matter."""
    E_s = ratio * E_f
    R = R_over_h * h
    assume(R > h)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        phys = GSHParameters.from_physical(
            E_film=E_f, E_substrate=E_s, nu=nu, thickness=h, radius=R, sigma_e=sigma
        )
        dim = GSHParameters.from_dimensionless(eta=3 * E_s / E_f, nu=nu, kappa=h / R, sigma_e=sigma)
    for key, value in dim.coefficients().items():
        assert getattr(phys, key) == pytest.approx(value, rel=1e-12, abs=1e-300), key
    assert phys.critical_stress == pytest.approx(
        -E_f * (3 * E_s / E_f) ** (2 / 3) / (4 * (1 - nu**2)), rel=1e-12
    )
    assert phys.critical_stress < 0  # compressive


def test_from_physical_planar_and_example():
    # Fig. S1c experiment: E_f = 2100 kPa, E_s = 230 kPa, h = 0.375 mm, R = 20 mm
    p = GSHParameters.from_physical(
        E_film=2100e3, E_substrate=230e3, nu=0.5, thickness=0.375e-3, radius=20e-3
    )
    assert p.eta == pytest.approx(3 * 230 / 2100)
    assert p.radius == pytest.approx(20 / 0.375)
    planar = GSHParameters.from_physical(E_film=2.0, E_substrate=0.1, thickness=1.0)
    assert planar.radius is None and planar.kappa == 0.0 and planar.b == 0.0


def test_direct_coefficients_and_caption_scenes():
    """The captions quote (gamma0, a, c); direct construction keeps exactly those."""
    p = GSHParameters(gamma0=-0.08, a=0.0151, c=0.0095)
    assert (p.b, p.Gamma1, p.Gamma2, p.gamma2, p.radius) == (0.0, 0.0, 0.0, 1 / 12, None)
    # Eq. 3 needs kappa, Sigma_e and c1: raw coefficients get the normal-form phase
    assert p.phase_method == "normal form (SI Eq. 75)"
    assert p.phase == p.phase_normal_form == "labyrinth"  # B = 0: no symmetry breaking
    s1 = GSHParameters.from_coefficients(gamma0=-0.08, a=0.0151, c=0.0095, radius=80.0)
    assert s1.Gamma1 == pytest.approx(0.75 / 80) and s1.b == pytest.approx(4.5 / 80**3)
    assert "hexagonal" in theory.stable_patterns(s1.normal_form.A, s1.normal_form.B)


def test_frozen_and_with_sigma_e():
    p = GSHParameters.from_dimensionless(eta=0.3, kappa=0.01, sigma_e=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.a = 1.0
    q = p.with_sigma_e(2.0)
    assert q.sigma_e == 2.0 and q.a < p.a and q.gamma0 == p.gamma0
    with pytest.raises(ValueError, match="material constants"):
        GSHParameters(gamma0=-0.1, a=0.0, c=0.01).with_sigma_e(1.0)


def test_phases_of_default_scene():
    """R/h = 40: hexagons below kappa^2/c1^2 = 1.77, labyrinths above 7.07 (Fig. 4)."""
    phases = [
        GSHParameters.from_dimensionless(eta=0.328, kappa=1 / 40, sigma_e=s).phase
        for s in (-0.5, 1.0, 3.0, 10.0)
    ]
    assert phases == ["flat", "hexagonal", "bistable", "labyrinth"]


# ---------------------------------------------------------------------- bad input
BAD_DIMENSIONLESS = [
    ("eta", 0.0),
    ("eta", -0.1),
    ("eta", 3.0),
    ("eta", float("nan")),
    ("eta", "soft"),
    ("nu", -1.0),
    ("nu", 0.51),
    ("nu", float("inf")),
    ("kappa", -0.01),
    ("kappa", 1.0),
    ("sigma_e", -1.5),
    ("sigma_e", float("nan")),
    ("c1", 0.0),
    ("c1", -1.0),
    ("c1", None),
]


@pytest.mark.parametrize(("name", "value"), BAD_DIMENSIONLESS)
def test_bad_dimensionless_input(name, value):
    kw = {"eta": 0.3, "nu": 0.5, "kappa": 0.01, "sigma_e": 1.0, "c1": 0.0188}
    kw[name] = value
    with pytest.raises(ValueError, match=name) as err:
        GSHParameters.from_dimensionless(**kw)
    assert "allowed" in str(err.value)


BAD_PHYSICAL = [
    ("E_film", 0.0, "E_film"),
    ("E_film", -5.0, "E_film"),
    ("E_substrate", 0.0, "E_substrate"),
    ("E_substrate", 3000.0, "E_substrate"),  # softer than the film required
    ("thickness", 0.0, "thickness"),
    ("thickness", float("nan"), "thickness"),
    ("radius", 0.5, "radius"),  # must exceed the thickness (1.0)
    ("radius", -20.0, "radius"),
    ("radius", float("inf"), "radius"),
]


@pytest.mark.parametrize(("name", "value", "match"), BAD_PHYSICAL)
def test_bad_physical_input(name, value, match):
    kw = {"E_film": 2100.0, "E_substrate": 230.0, "thickness": 1.0, "radius": 40.0}
    kw[name] = value
    with pytest.raises(ValueError, match=match):
        GSHParameters.from_physical(**kw)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"gamma0": 0.01}, "gamma0"),
        ({"gamma0": float("nan")}, "gamma0"),
        ({"c": 0.0}, "c "),
        ({"c": -1.0}, "c "),
        ({"a": float("inf")}, "a "),
        ({"gamma2": 0.0}, "gamma2"),
        ({"Gamma2": -0.1}, "Gamma2"),
        ({"b": "x"}, "b "),
        ({"radius": 0.5}, "radius"),
    ],
)
def test_bad_direct_coefficients(kw, match):
    base = {"gamma0": -0.08, "a": 0.01, "c": 0.01}
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        GSHParameters(**base)


@pytest.mark.parametrize(
    ("scene", "match"),
    [
        ({"eta": 0.3, "kappa": 0.01, "R_over_h": 40}, "curvature once"),
        ({"eta": 0.3, "radius": 20.0}, "thickness"),
        ({"eta": 0.3, "E_film": 1.0, "E_substrate": 0.1}, "not both"),
        ({"E_film": 1.0}, "together"),
        ({"gamma0": -0.08, "a": 0.01}, "c"),
        ({"gamma0": -0.08, "a": 0.01, "c": 0.01, "eta": 0.3}, "not both"),
        ({"eta": 0.3, "R_over_h": 1.0}, "R_over_h"),
        ({"eta": 0.3, "colour": "red"}, "unknown"),
        ({"nu": 0.3}, "needs eta"),
    ],
)
def test_bad_scene(scene, match):
    with pytest.raises(ValueError, match=match):
        params_from_scene(scene)


@settings(max_examples=200)
@given(
    st.dictionaries(
        st.sampled_from(["eta", "nu", "kappa", "sigma_e", "c1"]),
        st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=3)),
        min_size=1,
    )
)
def test_fuzz_dimensionless_never_nan(kw):
    """Any input either builds finite coefficients or raises a ValueError naming a key."""
    kw.setdefault("eta", 0.3)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p = GSHParameters.from_dimensionless(**kw)
    except ValueError as err:
        assert any(key in str(err) for key in kw)
    else:
        d = p.to_dict()
        for key in ("gamma0", "a", "b", "c", "Gamma1", "Gamma2", "A", "B", "u_star"):
            assert math.isfinite(d[key]), key


def test_from_dimensionless_takes_R_over_h():
    """The CLI's --R-over-h is available in the API too, and equals kappa = 1/R."""
    a = GSHParameters.from_dimensionless(eta=0.328, R_over_h=40.0, sigma_e=1.0)
    b = GSHParameters.from_dimensionless(eta=0.328, kappa=1 / 40, sigma_e=1.0)
    assert a == b
    with pytest.raises(ValueError, match="curvature once"):
        GSHParameters.from_dimensionless(eta=0.328, kappa=0.1, R_over_h=40.0)
    with pytest.raises(ValueError, match="R_over_h"):
        GSHParameters.from_dimensionless(eta=0.328, R_over_h=0.5)


def test_regime_monitor():
    """The closed forms are reported as outside their range where they are: a <= 0
    (uniform mode unstable), 1 - A above EPSILON_WARN, validity above VALIDITY_WARN."""
    from gsh_pypde.parameters import EPSILON_WARN

    inside = GSHParameters.from_dimensionless(eta=0.328, R_over_h=40.0, sigma_e=1.0)
    assert inside.regime == ()
    # the hexagon branch of the sweep at Sigma_e = 24 (R/h = 40) has a < 0
    deep = GSHParameters.from_dimensionless(eta=0.328, R_over_h=40.0, sigma_e=24.0)
    assert deep.a < 0 and any("a = " in n and "<= 0" in n for n in deep.regime)
    mid = GSHParameters(gamma0=-0.08, a=0.0192 * 0.4, c=0.0095)  # A = 0.4: 1 - A = 0.6
    assert 1 - mid.normal_form.A > EPSILON_WARN
    assert any("far from onset" in n for n in mid.regime)
    with pytest.warns(CurvatureExpansionWarning):
        curved = GSHParameters.from_dimensionless(eta=0.3, R_over_h=1.1, sigma_e=1.0)
    assert any("Table 1" in n for n in curved.regime)
    assert curved.to_dict()["regime"] == list(curved.regime)
