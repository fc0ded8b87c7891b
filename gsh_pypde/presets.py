r"""Presets: named scenes of the paper that every command and the explorer accept.

A :class:`Preset` is a scene with everything a lesson needs to say about it: what it
shows and with which figure of the paper, the morphology label the run ends in (as
:func:`gsh_pypde.morphology.analyze` returns it) and the settings of a
:class:`~gsh_pypde.workflows.run.RunConfig` that produce it::

    from gsh_pypde import RunConfig, get_preset, run_scene

    p = get_preset("sphere-r40")
    result = run_scene(RunConfig(**p.run_settings()), out=None)
    result.summary["morphology"]["label"]  # 'hexagonal', as p.expect says

The settings are plain keyword arguments of ``RunConfig``, limited to
:data:`SETTING_KEYS` (the geometry, the scene keys, ``t_end``, ``R1``, ``R2``, ``lmax``,
``size``, ``seed``, ``noise``). A preset whose full run is too long for a quick check
also has ``short_settings``: changes of ``t_end``, ``lmax``, ``size`` or ``noise`` only
(:data:`SHORT_KEYS`), so the short run simulates the same equation on the same surface,
shorter or more coarsely. The test suite runs every preset in its short form and checks
that it ends in ``expect`` (``fig-s2b`` among the slow tests only: its pattern needs the
paper's t = 20000, 50 s); each preset's ``checked`` says what was measured, at which time and
resolution, and how long it took (wall times on a 2-core machine shared with other
jobs, so they vary by a factor of about 3).

:func:`apply_preset` merges settings given explicitly (flags of the command line,
sliders) over a preset: what is given wins, and a given key replaces the preset's keys
of the same kind (a given ``R_over_h`` replaces a preset's ``radius`` and
``thickness``; a given ``eta`` its ``E_film`` and ``E_substrate``).

The scenes and their figures (paper: main text Fig. 1, 3, 4; SI Fig. S1, S2):

================  ===============================  ==========  ==========================
name              scene                            expect      figure
================  ===============================  ==========  ==========================
flat-film         planar, eta 0.328, Sigma_e 1     labyrinth   Fig. 1c, f (kappa -> 0)
sphere-r40        sphere R/h 40, Sigma_e 1         hexagonal   Fig. 1a, d; 1g; Fig. 4
bistable          sphere R/h 40, Sigma_e 3.6       hybrid      Fig. 1b, e; 1h; Fig. 3
stress-labyrinth  sphere R/h 40, Sigma_e 8         labyrinth   Fig. 1i; Fig. 4a
fig1d             E_s 230 kPa, h 0.63 mm (R/h 32)  hexagonal   Fig. 1d
fig1e             E_s 29 kPa, h 0.14 mm (R/h 143)  hybrid      Fig. 1e
fig1f             E_s 63 kPa, h 0.10 mm (R/h 200)  labyrinth   Fig. 1f
fig-s1            sphere R/h 80, raw coefficients  hexagonal   SI Fig. S1b
fig-s2a           torus 80/16, a = 0.017           hexagonal   SI Fig. S2a
fig-s2b           torus 80/16, a = 0.016           hybrid      SI Fig. S2b
================  ===============================  ==========  ==========================

The stress-driven transition at fixed curvature (Fig. 1g-i) is the sequence
``sphere-r40`` (Sigma_e 1) -> ``bistable`` (3.6) -> ``stress-labyrinth`` (8): the same
material and sphere, only the excess stress changes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from .morphology.result import LABELS
from .parameters import SCENE_KEYS
from .tools.validation import check_choice

__all__ = [
    "PRESETS",
    "SETTING_KEYS",
    "SHORT_KEYS",
    "Preset",
    "apply_preset",
    "get_preset",
    "list_presets",
]

#: Keys a preset's settings may use: the RunConfig keyword arguments that describe a
#: scene (the scene keys of :func:`~gsh_pypde.parameters.params_from_scene`), its
#: geometry and size, its initial state and its simulated time.
SETTING_KEYS = ("geometry", *SCENE_KEYS, "t_end", "R1", "R2", "lmax", "size", "seed", "noise")

#: Keys a short variant may change: time, resolution, domain size and initial noise;
#: never the scene, the geometry or the torus radii (the physics stays the same).
SHORT_KEYS = ("t_end", "lmax", "size", "noise")

#: Settings that belong to one geometry: dropped by :func:`apply_preset` when another
#: geometry is given.
_GEOMETRY_KEYS = ("lmax", "size", "R1", "R2")

#: Scene keys that replace others of the same kind: a given key drops these keys of the
#: preset (the moduli ratio; the curvature, where radius and thickness go together).
_REPLACES: dict[str, tuple[str, ...]] = {
    "eta": ("E_film", "E_substrate"),
    "E_film": ("eta",),
    "E_substrate": ("eta",),
    "kappa": ("R_over_h", "radius", "thickness"),
    "R_over_h": ("kappa", "radius", "thickness"),
    "radius": ("kappa", "R_over_h"),
    "thickness": ("kappa", "R_over_h"),
}

#: The two ways to give a scene (:func:`~gsh_pypde.parameters.params_from_scene`).
_MATERIAL = ("eta", "E_film", "E_substrate", "sigma_e", "c1")
_RAW = ("gamma0", "gamma2", "a", "b", "c", "Gamma1", "Gamma2")


@dataclass(frozen=True)
class Preset:
    """A named scene (module docstring).

    Attributes:
        name: the name commands and the explorer use (``--preset NAME``).
        description: one line: the scene.
        expect: the morphology label the run ends in, one of
            :data:`~gsh_pypde.morphology.LABELS`.
        settings: RunConfig keyword arguments (keys from :data:`SETTING_KEYS`).
        what: what the preset shows, and with which figure of the paper.
        checked: what was measured, at which time and resolution, in how much time.
        short_settings: changes for the quick check (keys from :data:`SHORT_KEYS`);
            empty when the full run is quick already.
    """

    name: str
    description: str
    expect: str
    settings: Mapping[str, Any]
    what: str
    checked: str
    short_settings: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_choice("expect", self.expect, LABELS)
        if "\n" in self.description:
            raise ValueError(f"preset {self.name!r}: the description must be one line")
        _check_keys(self.name, "settings", self.settings, SETTING_KEYS)
        _check_keys(self.name, "short_settings", self.short_settings, SHORT_KEYS)
        if "geometry" not in self.settings:
            raise ValueError(f"preset {self.name!r}: the settings must name the geometry")
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))
        object.__setattr__(self, "short_settings", MappingProxyType(dict(self.short_settings)))

    @property
    def scene(self) -> dict[str, Any]:
        """The preset's scene keys (for :func:`~gsh_pypde.parameters.params_from_scene`)."""
        return {k: v for k, v in self.settings.items() if k in SCENE_KEYS}

    def run_settings(self, *, short: bool = False) -> dict[str, Any]:
        """RunConfig keyword arguments: the full run, or the short check (``short``)."""
        out = dict(self.settings)
        if short:
            out.update(self.short_settings)
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for JSON."""
        return {
            "name": self.name,
            "description": self.description,
            "expect": self.expect,
            "what": self.what,
            "checked": self.checked,
            "settings": dict(self.settings),
            "short_settings": dict(self.short_settings),
        }


def _check_keys(name: str, what: str, settings: Mapping[str, Any], allowed: tuple) -> None:
    unknown = sorted(set(settings) - set(allowed))
    if unknown:
        raise ValueError(
            f"preset {name!r}: {what} key(s) {', '.join(unknown)} are not allowed "
            f"(allowed: {', '.join(allowed)})"
        )


#: Material of the paper's Fig. 4 sphere and its phase diagram's triangle (Fig. 3).
_FIG4 = {"eta": 0.328, "nu": 0.5}
#: The macroscopic experiments of Fig. 1d-f: film modulus (kPa), substrate radius (mm).
_FIG1 = {"E_film": 2100.0, "radius": 20.0, "nu": 0.5}

_ALL = (
    Preset(
        name="flat-film",
        description="flat film, eta 0.328, Sigma_e 1: labyrinths",
        expect="labyrinth",
        settings={"geometry": "planar", **_FIG4, "sigma_e": 1.0, "t_end": 2000.0},
        what="Without curvature (kappa = 0) the GSH equation is symmetric under u -> -u "
        "(b = Gamma1 = 0) and stripes win: a labyrinth of ridges and valleys with "
        "lambda = 2 pi eta^(-1/3) = 9.11 h, the kappa -> 0 end of Fig. 1 (c, f) and of "
        "the Fig. 3 diagram. Compare with sphere-r40: the same material, curved.",
        checked="labyrinth at t = 2000 on the default patch (12 wavelengths, 96 x 96, "
        "8 points per wavelength): hexagonal share 0.0, 0.5 s; still 'hybrid' at "
        "t = 300 (share 0.23), labyrinth from t = 1000 (share 0.05).",
    ),
    Preset(
        name="sphere-r40",
        description="sphere R/h 40, eta 0.328, Sigma_e 1: inward hexagons",
        expect="hexagonal",
        settings={"geometry": "sphere", **_FIG4, "R_over_h": 40.0, "sigma_e": 1.0, "t_end": 3000.0},
        what="Curvature breaks the u -> -u symmetry (b, Gamma1 > 0): the film buckles into "
        "inward dimples on a hexagonal lattice, with 5-fold defects as a closed sphere "
        "requires. The sphere of Fig. 4 (R/h = 40), in the hexagonal phase of Fig. 3 "
        "(Eq. 3: hexagons for 0 < Sigma_e < 1.77); Fig. 1a, d and the low-stress end of "
        "the Fig. 1g-i sequence (then 'bistable', then 'stress-labyrinth').",
        checked="hexagonal (inward) at t = 3000, lmax 71 (2.5 k_c R): 244 dimples, "
        "hexagonal share 1.0, 1 s (3.5 s under load); already hexagonal at t = 600, 'hybrid' at "
        "t = 300 (share 0.45).",
    ),
    Preset(
        name="bistable",
        description="sphere R/h 40, eta 0.328, Sigma_e 3.6 (bistable band): hexagons and "
        "labyrinths side by side",
        expect="hybrid",
        settings={
            "geometry": "sphere",
            **_FIG4,
            "R_over_h": 40.0,
            "sigma_e": 3.6,
            "t_end": 2000.0,
            "seed": 0,  # which domains form depends on the start (measured: seeds 0-3)
        },
        what="Inside the bistable band of Eq. 3 (1.77 < Sigma_e < 7.07 at R/h = 40) both "
        "hexagons and labyrinths are stable: from noise, domains of each form and stay "
        "side by side, the coexistence of Fig. 1b, e and the middle of the Fig. 1g-i "
        "sequence. Which one a region picks depends on the start (Fig. 4: hysteresis).",
        checked="hybrid at t = 2000, lmax 71: hexagonal share 0.41 (seeds 1-3: 0.45, "
        "0.46, 0.49), 1.4 s; 0.47 at t = 1000, 0.37 at t = 5000. At Sigma_e 3.0 the same "
        "run ends hexagonal (share 0.86), at 4.0 labyrinth (0.19).",
    ),
    Preset(
        name="stress-labyrinth",
        description="sphere R/h 40, eta 0.328, Sigma_e 8: labyrinths from stress alone",
        expect="labyrinth",
        settings={"geometry": "sphere", **_FIG4, "R_over_h": 40.0, "sigma_e": 8.0, "t_end": 2000.0},
        what="The same sphere and material as sphere-r40 at a higher excess stress: beyond "
        "Eq. 3's 4 kappa^2/c1^2 = 7.07 the labyrinths take over at fixed curvature, the "
        "high-stress end of Fig. 1g-i (sphere-r40 -> bistable -> stress-labyrinth). Here "
        "a < 0, so the closed forms are outside their range (the run says so).",
        checked="labyrinth at t = 2000, lmax 71: hexagonal share 0.0, about 10 dimples "
        "left, 2.1 s (Sigma_e 5: share 0.05).",
    ),
    Preset(
        name="fig1d",
        description="experiment of Fig. 1d: E_f 2100 kPa, E_s 230 kPa, R 20 mm, h 0.63 mm "
        "(R/h 32), Sigma_e 1: hexagons",
        expect="hexagonal",
        settings={
            "geometry": "sphere",
            **_FIG1,
            "E_substrate": 230.0,
            "thickness": 0.63,
            "sigma_e": 1.0,
            "t_end": 2000.0,
        },
        what="The thick film of Fig. 1d (eta = 0.329, R/h = 31.7): strongly curved, "
        "hexagonal (Eq. 3: hexagons up to Sigma_e = 2.81). The caption gives no stress; "
        "Sigma_e = 1 lies inside the experiment's phase. With fig1e and fig1f: hexagons "
        "-> coexistence -> labyrinths as R/h grows.",
        checked="hexagonal (inward) at t = 2000, lmax 57: about 160 dimples, hexagonal "
        "share 1.0, 0.8 s.",
    ),
    Preset(
        name="fig1e",
        description="experiment of Fig. 1e: E_f 2100 kPa, E_s 29 kPa, R 20 mm, h 0.14 mm "
        "(R/h 143), Sigma_e 0.45: coexistence",
        expect="hybrid",
        settings={
            "geometry": "sphere",
            **_FIG1,
            "E_substrate": 29.0,
            "thickness": 0.14,
            "sigma_e": 0.45,
            "t_end": 20000.0,
            "seed": 0,  # which domains form depends on the start
        },
        short_settings={"t_end": 10000.0},
        what="The soft substrate of Fig. 1e (eta = 0.041, R/h = 142.9), in the bistable "
        "band of Eq. 3 (0.139 < Sigma_e < 0.555; the caption gives no stress): "
        "hexagonal and labyrinth domains side by side. The labyrinths advance slowly: "
        "the coexistence is what a run of this length shows, not the end state.",
        checked="hybrid at t = 20000, lmax 128: hexagonal share 0.58, 4.9 s (t = 10000: "
        "0.69, 3.2 s; t = 40000: 0.44). Lower in the band it ends hexagonal (Sigma_e "
        "0.25: share 0.95 at t = 20000), higher it becomes labyrinth sooner (0.5: 0.19 at "
        "t = 40000).",
    ),
    Preset(
        name="fig1f",
        description="experiment of Fig. 1f: E_f 2100 kPa, E_s 63 kPa, R 20 mm, h 0.10 mm "
        "(R/h 200), Sigma_e 1: labyrinths",
        expect="labyrinth",
        settings={
            "geometry": "sphere",
            **_FIG1,
            "E_substrate": 63.0,
            "thickness": 0.10,
            "sigma_e": 1.0,
            "t_end": 5000.0,
        },
        short_settings={"t_end": 3000.0, "lmax": 140},
        what="The thin film of Fig. 1f (eta = 0.09, R/h = 200): weakly curved, labyrinths "
        "(Eq. 3: from Sigma_e = 0.283; the caption gives no stress), with ridges "
        "connected and valleys disconnected, the small asymmetry curvature leaves.",
        checked="labyrinth at t = 5000, lmax 226 (2.5 k_c R): hexagonal share 0.004, "
        "22 s; short check t = 3000, lmax 140 (1.55 k_c R): share 0.04, 3.9 s.",
    ),
    Preset(
        name="fig-s1",
        description="SI Fig. S1b: sphere R/h 80, gamma0 -0.08, a 0.0151, c 0.0095: hexagons",
        expect="hexagonal",
        settings={
            "geometry": "sphere",
            "gamma0": -0.08,
            "a": 0.0151,
            "c": 0.0095,
            "nu": 0.5,
            "R_over_h": 80.0,
            "t_end": 3000.0,
        },
        short_settings={"t_end": 2000.0},
        what="The simulation of SI Fig. S1b (raw coefficients, b, Gamma1 and Gamma2 from "
        "Table 1 at R/h = 80): inward hexagons whose shape matches the planar hexagon "
        "solution (SI Eq. 71), compared there with an experiment's surface scan.",
        checked="hexagonal (inward) at t = 3000, lmax 139: about 830 dimples, hexagonal "
        "share 0.97, 4.5 s; short check t = 2000: share 0.95, 4.2 s.",
    ),
    Preset(
        name="fig-s2a",
        description="SI Fig. S2a: torus R1 80, R2 16, gamma0 -0.079, a 0.017, c 0.075: "
        "hexagons everywhere",
        expect="hexagonal",
        settings={
            "geometry": "torus",
            "gamma0": -0.079,
            "a": 0.017,
            "c": 0.075,
            "nu": 0.5,
            "R1": 80.0,
            "R2": 16.0,
            "t_end": 20000.0,
        },
        short_settings={"t_end": 5000.0},
        what="The torus of SI Fig. S2a, the lowest stress of the S2 sequence: hexagons in "
        "the inner saddle region and on the outer side alike. At a = 0.016 (fig-s2b) "
        "labyrinths appear first in the inner region, at a = 0.007 (Fig. S2c) "
        "everywhere: the varying curvature selects the pattern locally.",
        checked="hexagonal in both regions at t = 20000, grid 531 x 91 (8 points per "
        "wavelength): dimple area fraction 1.0 inner and outer, U = 0.60 h, 33 s; "
        "saturated by t = 5000 (U = 0.61 h, 12 s), the short check.",
    ),
    Preset(
        name="fig-s2b",
        description="SI Fig. S2b: torus R1 80, R2 16, a 0.016: labyrinths inside, hexagons "
        "outside (slow: t = 20000)",
        expect="hybrid",
        settings={
            "geometry": "torus",
            "gamma0": -0.079,
            "a": 0.016,
            "c": 0.075,
            "nu": 0.5,
            "R1": 80.0,
            "R2": 16.0,
            "t_end": 20000.0,
            "seed": 0,  # where the inner stripes form depends on the start
        },
        what="The torus of SI Fig. S2b, slightly above fig-s2a's stress: stripes and "
        "labyrinths form first in the inner saddle region (K < 0) while the outer region "
        "(K > 0, larger mean curvature) keeps its hexagons, a transition of the pattern "
        "along the surface. It needs the paper's t = 20000: at t = 6000 the inner "
        "stripes have not formed yet, so there is no short form.",
        checked="hybrid at t = 20000, grid 531 x 91: inner region hybrid (dimple area "
        "fraction 0.60), outer hexagonal (0.98), U = 0.68 h, 28-50 s.",
    ),
)

#: The presets by name (read-only).
PRESETS: Mapping[str, Preset] = MappingProxyType({p.name: p for p in _ALL})


def list_presets() -> list[Preset]:
    """All presets, in the order of the module docstring's table."""
    return list(PRESETS.values())


def get_preset(name: str) -> Preset:
    """The preset called ``name`` (ValueError naming the allowed names)."""
    check_choice("preset", name, list(PRESETS))
    return PRESETS[name]


def apply_preset(name: str, given: Mapping[str, Any], *, short: bool = False) -> dict[str, Any]:
    """RunConfig keyword arguments: the preset's settings with ``given`` merged over them.

    ``given`` holds explicitly given settings (RunConfig keyword arguments; None values
    count as not given; a ``scene`` dict counts as given scene keys). Explicit wins: a
    given key replaces the preset's, a given key of a scene group replaces the whole
    group (``eta`` replaces ``E_film`` and ``E_substrate``; ``kappa``, ``R_over_h``,
    ``radius`` / ``thickness`` replace each other), and a given geometry other than the
    preset's drops the preset's ``lmax``, ``size``, ``R1`` and ``R2``. Material keys
    given for a preset of raw coefficients (or the other way round) are a ValueError:
    the two ways of giving a scene do not mix. ``short`` starts from the short check.
    The result has the scene keys at the top level (no ``scene`` entry).
    """
    preset = get_preset(name)
    base = preset.run_settings(short=short)
    scene = dict(given.get("scene") or {})
    given = {k: v for k, v in given.items() if v is not None and k != "scene"}
    given.update({k: v for k, v in scene.items() if v is not None})
    _check_scene_kind(preset, given)
    for key in given:
        for other in _REPLACES.get(key, ()):
            base.pop(other, None)
    if given.get("geometry", base["geometry"]) != base["geometry"]:
        for key in _GEOMETRY_KEYS:
            base.pop(key, None)
    return {**base, **given}


def _check_scene_kind(preset: Preset, given: Mapping[str, Any]) -> None:
    """Material constants and raw coefficients do not mix (params_from_scene)."""
    raw = any(k in preset.settings for k in _RAW)
    own, other = (_RAW, _MATERIAL) if raw else (_MATERIAL, _RAW)
    clash = [k for k in other if k in given]
    if clash:
        kinds = ("raw coefficients", "material constants")
        kind, other_kind = kinds if raw else kinds[::-1]
        keys = ", ".join(k for k in preset.scene if k in own)
        raise ValueError(
            f"preset {preset.name!r} gives its scene as {kind} ({keys}): the "
            f"{other_kind} {', '.join(clash)} do not apply (change the preset's own keys, "
            "or give the whole scene without a preset)"
        )
