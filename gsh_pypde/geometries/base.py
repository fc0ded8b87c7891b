r"""The geometry protocol and its registry: what a surface a simulation runs on *is*.

Every geometry is one :class:`Geometry` subclass, registered by name with
:func:`register`. It says, in one place:

* its **options** (:attr:`Geometry.Options`, a frozen dataclass of :class:`option`
  fields: each field carries its help text, unit and allowed range, from which the
  command line's flags are generated and by which the values are checked);
* its **defaults**: the scene used when none is given, the simulated time, the noise;
* where its **curvature** comes from: ``"scene"`` (the coefficients of the scene, with
  R/h given or not: planar patch, sphere, ball) or ``"surface"`` (the metric and
  curvature tensors of the grid, SI Eq. 34: torus, spheroid, meshes);
* its **grid builder and resolution rule** (:meth:`Geometry.build`);
* its **validity measure** (:meth:`Geometry.validity_notes`);
* which **time steppers** and **dealiasing rules** apply.

How a field is drawn and classified follows from its grid
(:func:`gsh_pypde.grids.grid_view`), so a geometry whose grid is a known kind needs
nothing else to be drawn and classified.
"""

from __future__ import annotations

import dataclasses
import math
import os
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..parameters import VALIDITY_WARN, GSHParameters
from ..tools.validation import OptionNotApplicable, check_choice, check_int, check_range

__all__ = [
    "GEOMETRIES",
    "MAX_LENGTH",
    "Built",
    "Geometry",
    "GeometryOptions",
    "Numerics",
    "OptionNotApplicable",
    "get_geometry",
    "option",
    "register",
]

#: Largest length (sizes, radii, semi-axes) a grid accepts, in units of h: far beyond any
#: film a continuum theory describes, and small enough that integrals stay finite.
MAX_LENGTH = 1e8

#: Scene keys that give the scene a curvature (a surface geometry takes its own).
CURVATURE_KEYS = ("kappa", "R_over_h", "radius")

#: Time steppers of the spectral bases and of the meshes' sparse linear part.
SPECTRAL_SCHEMES = ("etdrk2", "etdrk4")
SPARSE_SCHEMES = ("imex-ars222",)


def option(
    default: Any = None,
    *,
    help: str,  # noqa: A002  (argparse's word)
    kind: str = "length",
    minimum: float | None = None,
    maximum: float | None = None,
    count: int | None = None,
    metavar: str | tuple[str, ...] | None = None,
) -> Any:
    """A geometry option: a dataclass field that knows its check and its flag.

    ``kind`` is ``"length"`` (a number in (0, :data:`MAX_LENGTH`], units of h),
    ``"float"`` (a number >= ``minimum``), ``"int"`` (an integer in [minimum, maximum])
    or ``"path"`` (a file); ``count`` makes it a tuple of that many values.
    """
    meta = {
        "help": help,
        "kind": check_choice("kind", kind, ("length", "float", "int", "path")),
        "minimum": minimum,
        "maximum": maximum,
        "count": count,
        "metavar": metavar,
    }
    return dataclasses.field(default=default, metadata=meta)


def _check_value(name: str, value: Any, meta: dict[str, Any]) -> Any:
    kind, lo, hi = meta["kind"], meta["minimum"], meta["maximum"]
    if kind == "length":
        return check_range(name, value, lo=0.0, hi=MAX_LENGTH, hi_open=False)
    if kind == "float":
        return check_range(name, value, lo=lo, lo_open=False, hi=hi, hi_open=False)
    if kind == "int":
        return check_int(name, value, minimum=lo, maximum=hi)
    if not isinstance(value, (str, os.PathLike)):
        raise ValueError(f"{name} must be the path of a file, got {value!r}")
    return os.fspath(value)


@dataclass(frozen=True)
class GeometryOptions:
    """Base of every geometry's options: fields made with :func:`option`, each None
    (the default from the physics) or a value its metadata allows."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None or value == f.default:
                continue
            meta = dict(f.metadata)
            count = meta.get("count")
            if count:
                seq = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value]
                if len(seq) != count:
                    raise ValueError(f"{f.name} needs {count} values, got {value!r}")
                value = tuple(_check_value(f.name, x, meta) for x in seq)
            else:
                value = _check_value(f.name, value, meta)
            object.__setattr__(self, f.name, value)
        self.check()

    def check(self) -> None:
        """Checks across options (ValueError); none by default."""

    def given(self) -> dict[str, Any]:
        """The options set to other than their defaults (the run's identity holds these)."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != f.default
        }

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class Numerics:
    """Resolution defaults of an accuracy preset, for the geometries' resolution rules.

    ``ppw``: points per planar wavelength (patch, torus, spheroid, ball);
    ``lmax_per_kR``: the sphere's degree in units of k_c R; ``vpw``: vertices per
    wavelength of the mesh shapes.
    """

    ppw: float
    lmax_per_kR: float
    vpw: float


@dataclass(frozen=True)
class Footprint:
    """What a grid will cost, known before it is built (:meth:`Geometry.footprint`).

    Attributes:
        points: values of the state (grid points or mesh vertices).
        bytes: memory of a run on it, estimated (module :mod:`.cost` says how).
        resolution: its resolution in the geometry's own measure (points or vertices
            per wavelength, lmax in units of k_c R).
        finest: the finest resolution that is useful in that measure (4 times the
            standard preset's); finer is refused unless forced.
        flag: the option that sets the resolution, for the messages.
        measure: the resolution measure's name, for the messages.
    """

    points: int
    bytes: float
    resolution: float
    finest: float
    flag: str
    measure: str


@dataclass
class Built:
    """What :meth:`Geometry.build` returns: the grid, a sentence on what it models and
    the resolution chosen (with a ``reason``)."""

    grid: Any
    description: str
    resolution: dict[str, Any]


class Geometry(ABC):
    """One surface a simulation runs on (module docstring)."""

    #: the name the command line and :class:`~gsh_pypde.workflows.RunConfig` use
    name: ClassVar[str]
    #: one line for ``--help`` and the docs
    summary: ClassVar[str]
    #: the options' dataclass (a :class:`GeometryOptions` subclass)
    Options: ClassVar[type[GeometryOptions]] = GeometryOptions
    #: ``"scene"`` or ``"surface"`` (module docstring)
    curvature: ClassVar[str] = "scene"
    #: whether the scene must give a radius (R/h): the sphere
    needs_radius: ClassVar[bool] = False
    #: default simulated time
    t_end: ClassVar[float] = 2000.0
    #: default standard deviation of the initial noise (units of h)
    noise: ClassVar[float] = 0.1
    #: the scene when none is given (empty: the package's default scene)
    default_scene: ClassVar[dict[str, Any]] = {}
    #: raw coefficients filled in when a scene of raw coefficients misses them
    fill_raw: ClassVar[bool] = False
    #: how a final state is classified: ``"pattern"`` (the 2D morphology of
    #: :func:`gsh_pypde.morphology.analyze`) or ``"radial"`` (a radial profile: no 2D
    #: pattern, so no sweep or scan, whose rows are the patterns' labels)
    morphology: ClassVar[str] = "pattern"
    #: time steppers and dealiasing rules the geometry's basis has
    schemes: ClassVar[tuple[str, ...]] = SPECTRAL_SCHEMES
    dealias: ClassVar[tuple[str, ...]] = ("none", "3/2", "2")

    def options(self, values: dict[str, Any] | GeometryOptions | None = None) -> GeometryOptions:
        """The validated options from a dict (None values mean "default"); a setting the
        geometry does not have raises :class:`OptionNotApplicable`."""
        if isinstance(values, GeometryOptions):
            if not isinstance(values, self.Options):
                raise ValueError(
                    f"{type(values).__name__} are not the options of geometry {self.name!r} "
                    f"({self.Options.__name__})"
                )
            return values
        given = {k: v for k, v in (values or {}).items() if v is not None}
        own = {f.name for f in dataclasses.fields(self.Options)}
        for name in sorted(set(given) - own):
            raise OptionNotApplicable(name, self.name, option_owners(name))
        return self.Options(**given)

    def effective_scene(self, scene: dict[str, Any]) -> dict[str, Any]:
        """The scene the run simulates: the default scene when none is given; raw
        coefficients completed from it where :attr:`fill_raw` says so."""
        if not scene:
            return dict(self.default_scene)
        material = {"eta", "E_film", "E_substrate", "sigma_e", "c1"}
        if self.fill_raw and not set(scene) & material:
            return {**self.default_scene, **scene}
        return dict(scene)

    def check_scene(self, scene: dict[str, Any]) -> None:
        """ValueError when the scene's curvature contradicts the geometry's."""
        given = [k for k in CURVATURE_KEYS if scene.get(k) is not None]
        if self.curvature == "surface" and given:
            owners = [g.name for g in GEOMETRIES.values() if g.curvature == "scene"]
            why = f"the curvature of {self.name!r} comes from its surface"
            raise OptionNotApplicable(given[0], self.name, owners, why)

    def check_run(self, *, scheme: str | None, dealias: str | None, local_b: bool) -> None:
        """ValueError when a run setting does not fit the geometry's basis."""
        if scheme is not None and scheme not in self.schemes:
            raise ValueError(
                f"scheme {scheme!r} does not apply to geometry {self.name!r} (allowed: "
                f"{', '.join(self.schemes)})"
            )
        if dealias is not None and dealias not in self.dealias:
            raise ValueError(
                f"dealias {dealias!r} does not apply to geometry {self.name!r} (allowed: "
                f"{', '.join(self.dealias)})"
            )
        if local_b and self.curvature != "surface":
            owners = [g.name for g in GEOMETRIES.values() if g.curvature == "surface"]
            why = f"the b of {self.name!r} comes from the scene"
            raise OptionNotApplicable("local_b", self.name, owners, why)

    def check_workflow(self, workflow: str) -> None:
        """ValueError (one line, why) when a workflow cannot run on this geometry."""
        if workflow in ("sweep", "scan") and self.morphology != "pattern":
            raise ValueError(
                f"a {workflow} records the pattern's label at every point, and geometry "
                f"{self.name!r} has no 2D pattern ({self.summary}); use run"
            )

    def footprint(
        self, params: GSHParameters, options: GeometryOptions, numerics: Numerics
    ) -> Footprint | None:
        """The cost of the grid before it is built (None: known only once built, e.g. a
        mesh read from a file, whose size the file bounds)."""
        return None

    @abstractmethod
    def build(self, params: GSHParameters, options: GeometryOptions, numerics: Numerics) -> Built:
        """The grid for the scene ``params`` with these options and resolution defaults."""

    def validity_notes(self, params: GSHParameters, grid: Any) -> list[str]:
        """Why the curvature expansion fails on this grid (empty: it holds). Scene
        geometries: the scene's own measure (:attr:`GSHParameters.regime`) says it."""
        if self.curvature != "surface":
            return []
        note = surface_curvature_note(params, grid)
        return [] if note is None else [note]

    def terms(self, params: GSHParameters) -> list[str]:
        """The terms of the equation this geometry simulates, for the summary."""
        names = ("gamma0", "gamma2", "a", "b", "c", "Gamma1", "Gamma2")
        terms = [k for k in names if getattr(params, k)]
        if self.curvature == "surface":
            terms = [t for t in terms if not t.startswith("Gamma")] + ["curvature tensors"]
        return terms


def surface_curvature_note(params: GSHParameters, grid: Any) -> str | None:
    r"""Why the curvature expansion fails on a surface, or None: the validity measure
    :math:`12(1+\nu)\kappa^2\eta^{-4/3}` of the sphere (:attr:`GSHParameters.validity`)
    with :math:`\kappa` the surface's largest principal curvature (times h) and
    :math:`\eta^{-4/3} = k_c^{-4}`."""
    inv = grid.point_invariants()
    r2, k = np.asarray(inv["R"], dtype=float), np.asarray(inv["K"], dtype=float)
    # k1^2 + k2^2 = R and k1 k2 = K: the larger principal curvature squared
    kmax2 = float(np.max(0.5 * (r2 + np.sqrt(np.maximum(r2 * r2 - 4.0 * k * k, 0.0)))))
    nu = params.nu if params.nu is not None else 0.5
    v = 12.0 * (1.0 + nu) * kmax2 / params.k_c**4
    if v <= VALIDITY_WARN:
        return None
    return (
        f"the surface's largest principal curvature h / r = {math.sqrt(kmax2):.3g} gives "
        f"12(1+nu) kappa^2 eta^(-4/3) = {v:.3g} > {VALIDITY_WARN:g}: the curvature "
        "expansion behind the GSH is unreliable there (a larger surface, or a smaller "
        "wavelength)"
    )


#: name -> the geometry (one instance each), in the order they were registered
GEOMETRIES: dict[str, Geometry] = {}


def register(cls: type[Geometry]) -> type[Geometry]:
    """Class decorator: add a geometry to :data:`GEOMETRIES` under ``cls.name``."""
    if cls.name in GEOMETRIES:
        raise ValueError(f"geometry {cls.name!r} is registered twice")
    GEOMETRIES[cls.name] = cls()
    return cls


def get_geometry(name: Any) -> Geometry:
    """The registered geometry of this name (ValueError naming the allowed ones)."""
    if isinstance(name, Geometry):
        return name
    check_choice("geometry", name, list(GEOMETRIES))
    return GEOMETRIES[name]


def option_owners(name: str) -> list[str]:
    """The geometries that have an option of this name."""
    return [
        g.name
        for g in GEOMETRIES.values()
        if name in {f.name for f in dataclasses.fields(g.Options)}
    ]


def all_options() -> dict[str, tuple[dataclasses.Field, list[str]]]:
    """Every option of every geometry, once: name -> (its field, the geometries having it).
    The command line makes one flag of each."""
    out: dict[str, tuple[dataclasses.Field, list[str]]] = {}
    for g in GEOMETRIES.values():
        for f in dataclasses.fields(g.Options):
            if f.name in out:
                out[f.name][1].append(g.name)
            else:
                out[f.name] = (f, [g.name])
    return out
