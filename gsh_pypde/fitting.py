r"""The fit constant :math:`c_1` from observed phases, by the boundaries of Eq. 3.

Main-text Eq. 3 puts the phase boundaries of a film on a sphere (curvature
:math:`\kappa = h/R`) at

.. math:: \Sigma_e = \kappa^2/c_1^2 \quad\text{(hexagonal | bistable)}, \qquad
          \Sigma_e = 4\kappa^2/c_1^2 \quad\text{(bistable | labyrinth)} .

To leading order in :math:`\kappa` they do not depend on :math:`\eta` or :math:`\nu`: the
paper's ansatz for the cubic constant, :math:`\tilde c = c_1/((1-\nu)\eta^{1/3})` (SI
Eq. 77), absorbs both, and this is what makes :math:`c_1` one number for all materials.
The fit therefore has one physical unknown, :math:`c_1`. The :math:`\eta` and :math:`\nu`
of every observation are checked and used to flag the rows where the curvature
expansion behind Table 1 is not reliable, :math:`12(1+\nu)\kappa^2\eta^{-4/3}` above
:data:`~gsh_pypde.parameters.VALIDITY_WARN` (SI Eq. 58).

**The model: maximum likelihood of an ordinal logistic classifier.** In the variable
:math:`z = \ln(\Sigma_e c_1^2/\kappa^2)` the two boundaries sit at :math:`z = 0` and
:math:`z = \ln 4` for every observation. Observed labels scatter about the lines
(:math:`\Sigma_e` is estimated from measured amplitudes; near a line the pattern that
forms depends on the sample's history), so each label is taken as drawn from

.. math:: P(\text{past the hexagonal line}) = \sigma(z/w), \qquad
          P(\text{past the labyrinth line}) = \sigma((z - \ln 4)/w),

with :math:`\sigma` the logistic function: hexagonal with probability :math:`1 -
\sigma(z/w)`, labyrinth with :math:`\sigma((z-\ln4)/w)`, bistable with the difference.
The width :math:`w` is fitted with :math:`c_1`. Distances are measured in
:math:`\ln\Sigma_e` because the errors of a stress estimated from an amplitude are
relative, and because the lines span more than two decades of :math:`\Sigma_e` over
:math:`R/h = 20` to 400: a width in :math:`\Sigma_e` itself would let the strongly
curved samples decide alone. Every row counts by how far, in this sense, it lies on the
wrong side of a line, which a count of misclassified rows does not see. Only
:math:`\Sigma_e > 0` is accepted: a pattern formed from a nearly flat film has been
compressed past onset, and the hexagons that Eq. 3 allows down to
:math:`-\kappa^2/(20c_1^2)` survive there only on the way down (Fig. 4b).

**The interval: profile likelihood.** The confidence set at ``level`` is the set of
:math:`c_1` with :math:`2[\ln L_{\max} - \max_w \ln L(c_1, w)] \le
\chi^2_1(\text{level})` (Wilks' theorem). It follows the likelihood where that is not a
parabola (near the step of a line it is asymmetric), and it has a plain meaning: a row
on the wrong side of a line has probability at most 1/2 at any width, so no :math:`c_1`
in the interval misclassifies more than :math:`(\chi^2_1/2 - \ln L_{\max})/\ln 2` rows.
For observations that some range of :math:`c_1` labels without error, :math:`w` goes
to its floor :data:`WIDTH_MIN`, :math:`\ln L_{\max}` to 0, and the interval is that
range widened to the :math:`c_1` that misclassify at most two rows, where a curvature
(Wald) interval would be meaningless. A bootstrap would cost a thousand fits and, on
nearly separable labels, resample the same few boundary rows into a lumpy distribution.

Coverage of the 95 % interval, measured with labels drawn from the model itself (R/h
log-uniform over 20-400, :math:`\Sigma_e` over 0.005-30, c1 = 0.0188; number of data
sets in brackets): 300 rows at w = 0.1: 95 % (60); 200 rows at w = 0.2: 97 % (100);
60 rows at w = 0.3: 94 % (100); 150 rows at w = 0.1: 90 % (100); 60 rows at w = 0.1:
89 % (400). The last two have only some 3-8 rows within 2w of a line: the width is then
underestimated (median 0.06 for w = 0.1) and the interval is too narrow. The 99 %
interval covered 96 % (200) there, so with few rows near the lines ask for
``level=0.99`` to get about 95 %.

The rows that Eq. 3 at the fitted :math:`c_1` assigns to another phase
(:func:`gsh_pypde.theory.phase_eq3`) are reported as misclassified.

Eq. 3 is the only model available: the package has no tabulated phase boundaries of the
full equation yet, so ``model="gsh"`` is refused.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq, minimize_scalar
from scipy.special import log_expit
from scipy.stats import chi2

from . import theory
from .constants import C1_MAX, C1_MIN
from .parameters import DEFAULT_SCENE, SIGMA_E_MAX, VALIDITY_WARN, GSHParameters
from .tools.validation import check_range, check_real

__all__ = [
    "FIT_MODELS",
    "OBSERVED_PHASES",
    "WIDTH_MAX",
    "WIDTH_MIN",
    "FitC1Result",
    "Observation",
    "check_fit_model",
    "fit_c1",
    "read_observations",
]

_logger = logging.getLogger(__name__)

#: The phases an observation may report, in order of increasing excess stress.
OBSERVED_PHASES = ("hexagonal", "bistable", "labyrinth")

#: Columns of an observations file; ``nu`` is optional (default :data:`NU_DEFAULT`).
REQUIRED_COLUMNS = ("R_over_h", "sigma_e", "eta", "phase")
OPTIONAL_COLUMNS = ("nu",)

#: Poisson ratio of a row without one (the package's default scene).
NU_DEFAULT = DEFAULT_SCENE["nu"]

#: Boundary models that can be fitted.
FIT_MODELS = ("eq3",)

#: Floor of the boundary width w in ln Sigma_e: 0.1 % of Sigma_e, far below any stress
#: estimated from an amplitude. Observations that no c1 misclassifies drive w to it.
WIDTH_MIN = 1e-3

#: Ceiling of w: at w = 10 the class probabilities change by less than 4 % over the
#: bistable band (ln 4 wide), so a label carries almost no information on c1.
WIDTH_MAX = 10.0

#: Points of the grid in ln c1 on which the profile likelihood is first located.
_THETA_GRID = 321

#: Points of the coarse grid in ln w that brackets the inner maximisation.
_WIDTH_GRID = 41

#: How far (in ln c1) beyond the data's own lines the grid reaches (a factor e^3 = 20).
_THETA_MARGIN = 3.0

_LN4 = math.log(4.0)
_CLASS = {p: i for i, p in enumerate(OBSERVED_PHASES)}


# ---------------------------------------------------------------------- observations
@dataclass(frozen=True)
class Observation:
    """One observed pattern: where it was seen (R/h, Sigma_e, eta, nu) and its phase.

    ``row`` is the line of the CSV file it came from (header = line 1), or its position
    (from 1) in the list given to :func:`fit_c1`.
    """

    R_over_h: float
    sigma_e: float
    eta: float
    phase: str
    nu: float = NU_DEFAULT
    row: int = 0

    @property
    def kappa(self) -> float:
        """Curvature h/R."""
        return 1.0 / self.R_over_h

    @property
    def validity(self) -> float:
        r"""The curvature correction :math:`12(1+\nu)\kappa^2\eta^{-4/3}` of this row."""
        return _params(self.eta, self.nu, self.R_over_h, self.sigma_e).validity

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _params(eta: float, nu: float, R_over_h: float, sigma_e: float) -> GSHParameters:
    with warnings.catch_warnings():  # the range of the expansion is reported by the fit
        warnings.simplefilter("ignore")
        return GSHParameters.from_dimensionless(eta=eta, nu=nu, R_over_h=R_over_h, sigma_e=sigma_e)


def _number(values: Mapping[str, Any], key: str, where: str) -> float:
    value = values.get(key)
    if value is None or (isinstance(value, str) and not value.strip()):
        raise ValueError(f"{where}: {key} is missing")
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ValueError(f"{where}: {key} = {values[key].strip()!r} is not a number") from None
    return check_real(key, value)


def _observation(values: Mapping[str, Any], row: int, where: str) -> Observation:
    """One checked observation; ValueError with one line that starts with ``where``."""
    try:
        R_over_h = _number(values, "R_over_h", where)
        sigma_e = _number(values, "sigma_e", where)
        eta = _number(values, "eta", where)
        nu = NU_DEFAULT if _blank(values.get("nu")) else _number(values, "nu", where)
        check_range("sigma_e", sigma_e, lo=0.0, hi=SIGMA_E_MAX, hi_open=False)
        _params(eta, nu, R_over_h, sigma_e)  # the ranges of eta, nu and R/h
    except ValueError as err:
        text = str(err)
        raise ValueError(text if text.startswith(where) else f"{where}: {text}") from None
    phase = values.get("phase")
    if _blank(phase):
        raise ValueError(f"{where}: phase is missing")
    name = str(phase).strip().lower()
    if name not in OBSERVED_PHASES:
        raise ValueError(
            f"{where}: phase = {str(phase).strip()!r} is not one of {', '.join(OBSERVED_PHASES)}"
        )
    return Observation(R_over_h, sigma_e, eta, name, nu, row)


def _blank(value: Any) -> bool:
    return value is None or (isinstance(value, str) and not value.strip())


def read_observations(path: str | Path) -> tuple[Observation, ...]:
    """Read observations from a CSV file with the header ``R_over_h,sigma_e,eta,phase``
    and an optional ``nu`` column (in any order; other columns are ignored).

    ``phase`` is hexagonal, bistable or labyrinth; blank lines and lines starting with
    ``#`` are skipped. A bad row raises ValueError with one line naming the file, the
    line and the problem (a missing column or value, a value that is not a number, an
    unknown phase, a value out of range: R_over_h > 1, 0 < sigma_e, 1e-6 <= eta < 3,
    -1 < nu <= 0.5).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as err:
        raise ValueError(f"cannot read the observations {str(path)!r}: {err.strerror}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text (CSV) file") from None
    reader = csv.reader(io.StringIO(text))
    header = _header(reader, path)
    observations = []
    for record in reader:
        if not any(cell.strip() for cell in record) or record[0].lstrip().startswith("#"):
            continue
        where = f"{path} line {reader.line_num}"
        if len(record) > len(header):
            raise ValueError(f"{where}: {len(record)} values for {len(header)} columns")
        values = dict(zip(header, record, strict=False))
        observations.append(_observation(values, reader.line_num, where))
    if not observations:
        raise ValueError(f"{path}: no observations after the header")
    return tuple(observations)


def _header(reader: Any, path: Path) -> list[str]:
    for record in reader:
        if any(cell.strip() for cell in record) and not record[0].lstrip().startswith("#"):
            header = [cell.strip() for cell in record]
            break
    else:
        raise ValueError(f"{path}: empty file (needs the header {','.join(REQUIRED_COLUMNS)})")
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise ValueError(
            f"{path} line {reader.line_num}: the header has no column {', '.join(missing)} "
            f"(needs {','.join(REQUIRED_COLUMNS)}, optional {','.join(OPTIONAL_COLUMNS)})"
        )
    twice = sorted({c for c in header if c and header.count(c) > 1})
    if twice:
        raise ValueError(f"{path} line {reader.line_num}: column {', '.join(twice)} twice")
    return header


def _as_observations(observations: Iterable[Any]) -> tuple[Observation, ...]:
    out = []
    for i, item in enumerate(observations, start=1):
        values = item.to_dict() if isinstance(item, Observation) else item
        if not isinstance(values, Mapping):
            raise ValueError(
                f"observation {i} must be an Observation or a mapping with "
                f"{', '.join(REQUIRED_COLUMNS)} (and nu), got {type(item).__name__}"
            )
        row = int(values.get("row") or i) if isinstance(item, Observation) else i
        out.append(_observation(values, row, f"observation {i}"))
    if not out:
        raise ValueError("no observations to fit")
    return tuple(out)


# ---------------------------------------------------------------------- likelihood
def _log_likelihood(theta: float, width: np.ndarray, y: np.ndarray, k: np.ndarray) -> np.ndarray:
    r"""ln L of the ordinal logistic model at ln c1 = ``theta`` for every width in
    ``width`` (array); ``y = ln(Sigma_e/kappa^2)``, ``k`` the class (0, 1, 2)."""
    w = np.asarray(width, dtype=float)[..., None]
    z = y + 2.0 * theta
    a, b = z / w, (z - _LN4) / w
    # sigma(a) - sigma(b) = sigma(a) sigma(-b) (1 - e^(b-a)), b - a = -ln 4 / w
    bistable = log_expit(a) + log_expit(-b) + np.log(-np.expm1(-_LN4 / w))
    lp = np.where(k == 0, log_expit(-a), np.where(k == 1, bistable, log_expit(b)))
    return lp.sum(axis=-1)


class _Profile:
    """The profile log-likelihood of ln c1, maximised over ln w (a coarse grid, then
    Brent's method between the neighbours of its best point)."""

    def __init__(self, y: np.ndarray, k: np.ndarray) -> None:
        self.y, self.k = y, k
        self.s_grid = np.linspace(math.log(WIDTH_MIN), math.log(WIDTH_MAX), _WIDTH_GRID)

    def __call__(self, theta: float) -> tuple[float, float]:
        """(max ln L over w, the width there) at ln c1 = ``theta``."""
        ll = _log_likelihood(theta, np.exp(self.s_grid), self.y, self.k)
        j = int(np.argmax(ll))
        lo, hi = self.s_grid[max(j - 1, 0)], self.s_grid[min(j + 1, _WIDTH_GRID - 1)]
        res = minimize_scalar(
            lambda s: -float(_log_likelihood(theta, np.exp(s), self.y, self.k)),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-6},
        )
        if -res.fun >= ll[j]:
            return -float(res.fun), math.exp(float(res.x))
        return float(ll[j]), math.exp(float(self.s_grid[j]))

    def value(self, theta: float) -> float:
        return self(theta)[0]


def _theta_grid(y: np.ndarray) -> np.ndarray:
    """ln c1 from below the lowest to above the highest line through an observation
    (z = 0 at ln c1 = -y/2, z = ln 4 at (ln 4 - y)/2), within [C1_MIN, C1_MAX]."""
    lo = max(float(np.min(-y / 2.0)) - _THETA_MARGIN, math.log(C1_MIN))
    hi = min(float(np.max((_LN4 - y) / 2.0)) + _THETA_MARGIN, math.log(C1_MAX))
    if hi <= lo:
        raise ValueError(
            f"the observations put every Eq. 3 line at c1 outside {C1_MIN:g} <= c1 <= "
            f"{C1_MAX:g} (check the units of R_over_h and sigma_e)"
        )
    return np.linspace(lo, hi, _THETA_GRID)


def _maximum(profile: _Profile, grid: np.ndarray, values: np.ndarray) -> float:
    """ln c1 of the maximum: the best grid point refined between its neighbours."""
    j = int(np.argmax(values))
    lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    res = minimize_scalar(
        lambda t: -profile.value(t), bounds=(lo, hi), method="bounded", options={"xatol": 1e-7}
    )
    return float(res.x) if -res.fun >= values[j] else float(grid[j])


def _edge(profile, grid, values, theta: float, cut: float, side: int) -> float | None:
    """The end of the confidence set {profile >= cut} on ``side`` (-1 low, +1 high):
    its outermost grid point (or ``theta``), then the root between it and the grid
    point outside it; None when the set reaches the end of the grid (the data do not
    bound c1 there)."""
    inside = np.flatnonzero(values >= cut)
    if side < 0:
        left = inside[grid[inside] < theta]
        i = int(left[0]) if left.size else int(np.searchsorted(grid, theta))
        t_in = float(grid[i]) if left.size else theta
        if i == 0:
            return None
        t_out = float(grid[i - 1])
    else:
        right = inside[grid[inside] > theta]
        i = int(right[-1]) if right.size else int(np.searchsorted(grid, theta, side="right")) - 1
        t_in = float(grid[i]) if right.size else theta
        if i >= grid.size - 1:
            return None
        t_out = float(grid[i + 1])
    return float(brentq(lambda t: profile.value(t) - cut, t_out, t_in, xtol=1e-10))


# ---------------------------------------------------------------------- the fit
@dataclass(frozen=True)
class FitC1Result:
    """c1 fitted to observations (see the module documentation for the method).

    ``interval`` is the profile-likelihood confidence interval at ``level``; an end is
    None where the observations do not bound c1 (within 1e-6 <= c1 <= 10). ``width`` is
    the fitted boundary width in ln Sigma_e; ``predicted`` the Eq. 3 phase of every
    observation at ``c1``.
    """

    c1: float
    interval: tuple[float | None, float | None]
    level: float
    width: float
    log_likelihood: float
    observations: tuple[Observation, ...]
    predicted: tuple[str, ...]
    model: str = "eq3"

    #: How c1 and its interval are obtained (also in the JSON output).
    method = (
        "maximum likelihood of an ordinal logistic classifier in ln Sigma_e about the "
        "Eq. 3 lines, width fitted; profile-likelihood interval"
    )

    @property
    def misclassified(self) -> tuple[tuple[Observation, str], ...]:
        """(observation, Eq. 3 phase at c1) for every row that Eq. 3 labels otherwise."""
        return tuple(
            (o, p) for o, p in zip(self.observations, self.predicted, strict=True) if o.phase != p
        )

    @property
    def outside_expansion(self) -> tuple[Observation, ...]:
        """Rows whose curvature correction 12 (1+nu) kappa^2 eta^(-4/3) exceeds
        :data:`~gsh_pypde.parameters.VALIDITY_WARN`: Table 1 is not reliable there."""
        return tuple(o for o in self.observations if o.validity > VALIDITY_WARN)

    def to_dict(self) -> dict[str, Any]:
        """The result as plain JSON types."""
        return {
            "model": self.model,
            "c1": self.c1,
            "interval": list(self.interval),
            "level": self.level,
            "method": self.method,
            "width_ln_sigma_e": self.width,
            "log_likelihood": self.log_likelihood,
            "n_observations": len(self.observations),
            "n_misclassified": len(self.misclassified),
            "misclassified": [
                {**_without_phase(o.to_dict()), "observed": o.phase, "predicted": p}
                for o, p in self.misclassified
            ],
            "n_outside_expansion": len(self.outside_expansion),
        }


def _without_phase(row: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in row.items() if k != "phase"}


def check_fit_model(model: str) -> str:
    """``model`` if it can be fitted; ValueError with one line otherwise."""
    if model == "gsh":
        raise ValueError(
            "model 'gsh' is not available yet: the package has no tabulated phase "
            "boundaries of the full equation (use model 'eq3')"
        )
    if model not in FIT_MODELS:
        raise ValueError(f"model = {model!r} is not supported (allowed: {', '.join(FIT_MODELS)})")
    return model


def _check_identifiable(obs: Sequence[Observation]) -> None:
    phases = {o.phase for o in obs}
    for only, bound in (("hexagonal", "above"), ("labyrinth", "below")):
        if phases == {only}:
            raise ValueError(
                f"all {len(obs)} observations are {only}: they bound c1 from {bound} only "
                f"(a fit needs a bistable row, or both hexagonal and labyrinth rows)"
            )


def fit_c1(
    observations: Iterable[Observation | Mapping[str, Any]],
    *,
    level: float = 0.95,
    model: str = "eq3",
) -> FitC1Result:
    r"""Fit c1 to observed phases by the boundaries of Eq. 3.

    Maximum likelihood of an ordinal logistic classifier in :math:`\ln\Sigma_e` about the
    lines :math:`\kappa^2/c_1^2` and :math:`4\kappa^2/c_1^2`, with its width fitted, and a
    profile-likelihood interval (Wilks: the c1 whose profile log-likelihood lies within
    :math:`\chi^2_1(\text{level})/2` of the maximum). Why this method and not a Wald or
    bootstrap interval: see :mod:`gsh_pypde.fitting`.

    Args:
        observations: :class:`Observation` objects or mappings with ``R_over_h``,
            ``sigma_e``, ``eta``, ``phase`` and optionally ``nu`` (for example from
            :func:`read_observations`).
        level: confidence level of the interval, 0 < level < 1.
        model: ``"eq3"``; ``"gsh"`` (the full equation) is not available yet.

    Raises:
        ValueError: a bad observation (naming it), a bad option, or observations of one
            phase that bound c1 on one side only.
    """
    check_fit_model(model)
    level = check_range("level", level, lo=0.0, hi=1.0)
    obs = _as_observations(observations)
    _check_identifiable(obs)
    y = np.array([math.log(o.sigma_e * o.R_over_h**2) for o in obs])  # ln(Sigma_e / kappa^2)
    k = np.array([_CLASS[o.phase] for o in obs])
    profile = _Profile(y, k)
    grid = _theta_grid(y)
    values = np.array([profile.value(t) for t in grid])
    theta = _maximum(profile, grid, values)
    ll_max, width = profile(theta)
    cut = ll_max - 0.5 * float(chi2.ppf(level, df=1))
    ends = [_edge(profile, grid, values, theta, cut, side) for side in (-1, 1)]
    c1 = math.exp(theta)
    result = FitC1Result(
        c1=c1,
        interval=tuple(None if e is None else math.exp(e) for e in ends),
        level=level,
        width=width,
        log_likelihood=ll_max,
        observations=obs,
        predicted=tuple(theory.phase_eq3(o.sigma_e, o.kappa, c1) for o in obs),
        model=model,
    )
    _log_result(result)
    return result


def _log_result(result: FitC1Result) -> None:
    for side, end in zip(("below", "above"), result.interval, strict=True):
        if end is None:
            _logger.warning("the observations do not bound c1 from %s", side)
    n_out = len(result.outside_expansion)
    if n_out:
        _logger.warning(
            "%d of %d observations lie where the curvature expansion is not reliable "
            "(12 (1+nu) kappa^2 eta^(-4/3) > %g)",
            n_out,
            len(result.observations),
            VALIDITY_WARN,
        )
