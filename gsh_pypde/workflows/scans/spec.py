"""What a phase-diagram scan computes: :class:`ScanSpec` and the columns of its rows."""

from __future__ import annotations

import dataclasses
import itertools
import warnings
from collections.abc import Iterable
from typing import Any

import numpy as np

from ...constants import C1_DEFAULT
from ...geometries import GEOMETRIES, get_geometry
from ...parameters import KAPPA_MIN, GSHParameters
from ...tools.validation import check_int, check_range, check_real, is_number

__all__ = ["COLUMNS", "PATCH_WAVELENGTHS", "SCAN_GEOMETRIES", "ScanSpec", "default_spec"]

#: Default side of a scan's planar patch, in wavelengths (run.py uses 12: the scan
#: trades some statistics of the morphology for a factor ~2 in cost).
PATCH_WAVELENGTHS = 8.0

#: Geometries a scan can use: every registered one with a 2D pattern.
SCAN_GEOMETRIES = tuple(n for n, g in GEOMETRIES.items() if g.morphology == "pattern")

#: Columns of points.csv taken from the final state's morphology (its attributes).
MORPHOLOGY_COLUMNS = (
    "amplitude",
    "u_min",
    "u_max",
    "n_dimples",
    "n_bumps",
    "n_5fold",
    "n_7fold",
    "area_fraction_hexagonal",
    "area_fraction_labyrinth",
    "area_fraction_flat",
    "hexagonal_share",
    "asymmetry",
    "dominant_wavelength",
)

#: Columns of points.csv, in order. ``t_end`` is the time reached (earlier than the
#: spec's t_end when the energy became steady or the run diverged); ``replicate`` the
#: number (0 to seeds - 1) of the point's noise among the replicates of its scene;
#: ``field`` the field file relative to out_dir.
COLUMNS = (
    "key",
    "index",
    "eta",
    "nu",
    "c1",
    "R_over_h",
    "kappa",
    "sigma_e",
    "geometry",
    "phase_eq3",
    "phase_normal_form",
    "in_range",
    "morphology",
    "regions",
    *MORPHOLOGY_COLUMNS,
    "energy",
    "energy_density",
    "wavelength",
    "status",
    "error",
    "message",
    "t_end",
    "steps",
    "wall_time_s",
    "seed",
    "replicate",
    "grid",
    "field",
    "warnings",
)


def _values(name: str, value: Any) -> tuple[float, ...]:
    """A non-empty tuple of distinct finite numbers (a single number is accepted)."""
    if isinstance(value, str | bytes):
        raise ValueError(f"{name} must be numbers, got {value!r}")
    seq = list(value) if isinstance(value, Iterable) else [value]
    if not seq:
        raise ValueError(f"{name} needs at least one value")
    out = [check_real(name, v) for v in seq]
    dup = sorted({x for x in out if out.count(x) > 1})
    if dup:
        raise ValueError(f"{name} has repeated values: {', '.join(f'{x:g}' for x in dup)}")
    return tuple(out)


def _key(eta: float, R: float | None, s: float, replicate: int | None = None) -> str:
    key = f"eta{eta:.12g}_Rh{'surface' if R is None else f'{R:.12g}'}_se{s:.12g}"
    return key if replicate is None else f"{key}_rep{replicate}"


@dataclasses.dataclass(frozen=True)
class ScanSpec:
    """What a scan computes: the product ``eta x R_over_h x sigma_e`` (x ``seeds``
    replicates) and the settings.

    Args:
        R_over_h: radii over film thickness (> 1); kappa = 1 / (R/h). None: no radius,
            for the geometries whose curvature comes from their surface (torus, spheroid,
            meshes: each point then has the surface of ``geometry_options``).
        sigma_e: excess stresses Sigma_e (-1 <= Sigma_e).
        eta: moduli ratios 3 E_s / E_f (default the paper's 0.328).
        nu: Poisson ratio.
        c1: cubic stretching constant.
        geometry: a name of :data:`~gsh_pypde.geometries.GEOMETRIES` (default
            ``'planar'``: the periodic patch with the curvature-derived coefficients; fast,
            see the module docstring for what it costs).
        geometry_options: the geometry's options, the same for every point (the patch's
            ``size``: default :data:`PATCH_WAVELENGTHS` wavelengths of each point; the
            sphere's ``lmax``: default the preset's k_c R multiple; ...).
        t_end: simulated time (long enough for patterns to form and coarsen: about
            1000 for the pattern to saturate at Sigma_e ~ 1).
        tolerance: error tolerance of the adaptive stepper.
        seed: base seed; point ``i`` (in the order eta, R/h, Sigma_e, replicate of the
            spec) starts from noise with seed ``seed + i``.
        seeds: replicates of every scene, each from its own noise (1 to 100; default
            1). With more than one the keys end in ``_rep<j>`` and the diagram draws
            each boundary with its seed-to-seed spread
            (:func:`~gsh_pypde.workflows.scans.formation_boundaries`).
        noise: standard deviation of the initial noise (units of h).
        steady_rtol: stop a point once its energy changes by less than this (relative)
            over ten linear relaxation times; 0 disables the stop.

    Raises:
        ValueError: naming the parameter that is out of range.
    """

    R_over_h: tuple[float, ...] | None
    sigma_e: tuple[float, ...]
    eta: tuple[float, ...] = (0.328,)
    nu: float = 0.5
    c1: float = C1_DEFAULT
    geometry: str = "planar"
    geometry_options: dict[str, Any] = dataclasses.field(default_factory=dict)
    t_end: float = 3000.0
    tolerance: float = 1e-4
    seed: int = 0
    noise: float = 0.1
    steady_rtol: float = 1e-5
    seeds: int = 1

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        geo = get_geometry(self.geometry)
        geo.check_workflow("scan")
        self._check_radii(geo)
        for name in ("sigma_e", "eta"):
            set_(self, name, _values(name, getattr(self, name)))
        if not isinstance(self.geometry_options, dict):
            raise ValueError(
                f"geometry_options must be a dict of the geometry's options, got "
                f"{self.geometry_options!r}"
            )
        set_(self, "geometry_options", geo.options(self.geometry_options).given())
        set_(self, "t_end", check_range("t_end", self.t_end, lo=0.0))
        set_(self, "tolerance", check_range("tolerance", self.tolerance, lo=0.0, hi=1.0))
        set_(self, "seed", check_int("seed", self.seed, minimum=0))
        set_(self, "seeds", check_int("seeds", self.seeds, minimum=1, maximum=100))
        set_(self, "noise", check_range("noise", self.noise, lo=0.0, lo_open=False))
        rtol = check_range("steady_rtol", self.steady_rtol, lo=0.0, lo_open=False)
        set_(self, "steady_rtol", rtol)
        set_(self, "nu", float(self.nu) if _isnum(self.nu) else self.nu)
        set_(self, "c1", float(self.c1) if _isnum(self.c1) else self.c1)
        # every point must make valid parameters (the messages name the parameter);
        # warnings are reported when the points run
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for eta in self.eta:
                for R in self.radii:
                    for s in self.sigma_e:
                        GSHParameters.from_dimensionless(
                            eta=eta, nu=self.nu, kappa=_kappa(R), sigma_e=s, c1=self.c1
                        )
        keys = [p["key"] for p in self.points()]
        if len(set(keys)) != len(keys):
            raise ValueError("R_over_h, sigma_e or eta values agree to 12 digits")

    def _check_radii(self, geo: Any) -> None:
        if self.R_over_h is None:
            if geo.needs_radius:
                raise ValueError(f"geometry {geo.name!r} needs R_over_h (its radii)")
            return
        radii = _values("R_over_h", self.R_over_h)
        for R in radii:
            check_range("R_over_h", R, lo=1.0, hi=1.0 / KAPPA_MIN, hi_open=False)
        geo.check_scene({"R_over_h": radii[0]})  # a surface takes no radius
        object.__setattr__(self, "R_over_h", radii)

    @property
    def radii(self) -> tuple[float | None, ...]:
        """The R/h values of the points (``(None,)``: the surface's own curvature)."""
        return (None,) if self.R_over_h is None else self.R_over_h

    @property
    def n_points(self) -> int:
        return len(self.eta) * len(self.radii) * len(self.sigma_e) * self.seeds

    def points(self) -> list[dict[str, Any]]:
        """The tasks of the scan: one plain dict per point (picklable, JSON-ready)."""
        out = []
        i = 0
        for eta in self.eta:
            for R in self.radii:
                for s, rep in itertools.product(self.sigma_e, range(self.seeds)):
                    out.append(
                        {
                            "index": i,
                            "key": _key(eta, R, s, rep if self.seeds > 1 else None),
                            "eta": eta,
                            "R_over_h": R,
                            "kappa": _kappa(R),
                            "sigma_e": s,
                            "nu": self.nu,
                            "c1": self.c1,
                            "geometry": self.geometry,
                            "geometry_options": dict(self.geometry_options),
                            "t_end": self.t_end,
                            "tolerance": self.tolerance,
                            "seed": self.seed + i,
                            "replicate": rep,
                            "noise": self.noise,
                            "steady_rtol": self.steady_rtol,
                        }
                    )
                    i += 1
        return out

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        for name in ("R_over_h", "sigma_e", "eta"):
            d[name] = None if d[name] is None else list(d[name])
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ScanSpec:
        allowed = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ValueError(f"unknown scan setting(s): {', '.join(unknown)}")
        return cls(**data)


def _kappa(R: float | None) -> float | None:
    return None if R is None else 1.0 / R


def _isnum(x: Any) -> bool:
    return is_number(x) or (isinstance(x, np.floating) and np.isfinite(x))


def default_spec() -> ScanSpec:
    """A small phase-diagram scan: 5 radii x 6 stresses on planar 8-wavelength patches.

    With c1 = 0.0188 the Eq. 3 boundaries kappa^2/c1^2 | 4 kappa^2/c1^2 are 7.07 | 28.3
    at R/h = 20, 1.77 | 7.07 at 40, 0.44 | 1.77 at 80, 0.11 | 0.44 at 160 and
    0.028 | 0.11 at 320, so Sigma_e in {0.25, 0.5, 1, 2, 4, 8} crosses from hexagons
    through the bistable band to labyrinths along Sigma_e at R/h = 40 and 80, and along
    R/h at every Sigma_e up to 4. Measured: 88 s and 126 s (two runs, bit-identical
    rows) with two worker processes on a 2-core machine shared with other jobs, 1-18 s
    per point (the R/h = 20 row is the slowest:
    its large hexagon amplitudes need about 3500 adaptive steps to t = 3000).
    """
    return ScanSpec(
        R_over_h=(20.0, 40.0, 80.0, 160.0, 320.0),
        sigma_e=(0.25, 0.5, 1.0, 2.0, 4.0, 8.0),
    )
