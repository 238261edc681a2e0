"""Experiment files: a base scenario, the axes to sweep, repetitions and a root seed.

An experiment is a YAML (``.yaml``/``.yml``) or TOML (``.toml``) file, validated in full
before anything runs. Aviation units at the edge -- seconds, nautical miles, knots, km for
boxes -- converted to SI with :mod:`hasim.units` when a cell is built. Example (thesis Fig. 2.13)::

    name: fig2_13_saa1_horizons
    figure: saa_horizons
    thesis_figure: "2.13"
    scenario: {base: crowded_2d, n_manned: 180}
    fixed: {saa: saa1, responsibility: shared, level_shares: [0.1, 0.6, 0.3]}
    axes:
      time_horizon_s: [20, 40, 60, 90, 120]
      scan_radius_nm: [5, 7.5, 10, 15, 20]
    extremes: {scan_radius_nm: [5]}  # swept and drawn, left out of the findings
    repetitions: 20            # independent repetitions per cell (the confidence intervals)
    episodes_per_repetition: 1 # episodes averaged into one repetition value
    episodes_per_chunk: 1      # episodes simulated in one batched engine call
    root_seed: 2013
    quick: {repetitions: 3, axes: {time_horizon_s: [20, 60, 120]}}

The cells of the sweep are the Cartesian product of the given ``axes`` (in the order of
:class:`Axes`' fields), every other parameter taken from ``fixed``. ``quick`` overrides a
few keys for a small, fast variant (``hasim sweep --quick``); it is validated too.

Every error -- unknown key, wrong type, impossible value (negative horizon, level shares not
summing to 1), an axis the base scenario has no use for -- raises :class:`ExperimentFileError`
naming the file, the key and the value. Models are strict: ``"60"`` is not a number and
``1.0`` is not a count.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

from ..io.bounded import InputError, load_yaml, read_text, shorten
from ..io.names import NAME_PATTERN
from ..params import SAAParams
from ..units import fpm_to_ms, km_to_m, nm_to_m


class ExperimentFileError(ValueError):
    """An experiment file that cannot run; the message names the file, key and value."""


# ---------------------------------------------------------------------------------------------
# value types
# ---------------------------------------------------------------------------------------------


def _check_shares(v: list[float]) -> list[float]:
    if abs(math.fsum(v) - 1.0) > 1e-6:
        raise ValueError(f"level shares must sum to 1 (got sum {math.fsum(v):g})")
    return v


def _check_range(v: list[float]) -> list[float]:
    if v[0] > v[1]:
        raise ValueError(f"range [min, max] must have min <= max (got {v})")
    return v


Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Count = Annotated[int, Field(ge=1)]
Shares = Annotated[
    list[Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]],
    Field(min_length=1, max_length=3),
    AfterValidator(_check_shares),
]
Range = Annotated[list[Positive], Field(min_length=2, max_length=2), AfterValidator(_check_range)]
Box = Annotated[list[Positive], Field(min_length=2, max_length=2)]
SAAMethod = Literal["none", "saa1", "saa2"]
Responsibility = Literal["manned", "uas", "shared"]
FigureFamily = Literal[
    "reward_ratio", "reward_ratio_single", "saa_horizons", "n_uas", "responsibility"
]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


# ---------------------------------------------------------------------------------------------
# the parameters of one cell, and the axes that vary them
# ---------------------------------------------------------------------------------------------


class CellParams(_Model):
    """One point of a sweep (aviation units). ``None`` = the scenario's or policy's default."""

    saa: SAAMethod = "saa1"
    saa2_mode: Literal["geometric", "literal"] = "geometric"
    time_horizon_s: Positive = 60.0
    """SAA time horizon: look-ahead of the UAS conflict detection [s]."""
    scan_radius_nm: Positive = 10.0
    """SAA distance horizon: intruders farther than this are ignored [nm]."""
    responsibility: Responsibility = "shared"
    n_manned: Count | None = None
    """Manned aircraft in the airspace (the traffic density); None = the scenario's."""
    n_uas: Count | None = None
    """UAS in the airspace; None = the scenario's."""
    level_shares: Shares = Field(default_factory=lambda: [0.1, 0.6, 0.3])
    """Share of level-0, level-1, level-2 pilots among the manned aircraft (sums to 1)."""
    reward_ratio: Positive | None = None
    """r = (w1+w2+w3)/(w4+w5+w6) of the pilots' reward: selects policies trained at that r."""
    pilot_horizon_nm: Positive | None = None
    """Pilots' distance horizon (2D: outer observation ring; 3D: observation radius) [nm]."""
    vertical_rate_limit_fpm: Positive | None = None
    """3D vertical authority: cap on every manned aircraft's climb and descent rate [ft/min];
    None = each aircraft's own performance envelope."""

    # -- SI ------------------------------------------------------------------------------------
    def saa_params(self, base: SAAParams | None = None) -> SAAParams:
        """The UAS sense-and-avoid settings of this cell, SI."""
        base = base or SAAParams()
        return SAAParams(
            method=self.saa,
            saa2_mode=self.saa2_mode,
            time_horizon=float(self.time_horizon_s),
            scan_radius=float(nm_to_m(self.scan_radius_nm)),
            R=base.R,
            vertical_scale=base.vertical_scale,
        )

    @property
    def vertical_rate_limit(self) -> float | None:
        """The vertical-rate cap [m/s], or None."""
        v = self.vertical_rate_limit_fpm
        return None if v is None else float(fpm_to_ms(v))

    @property
    def pilot_horizon(self) -> float | None:
        """Pilot distance horizon [m], or None."""
        return None if self.pilot_horizon_nm is None else float(nm_to_m(self.pilot_horizon_nm))

    def columns_si(self) -> dict[str, Any]:
        """The cell's parameters as result-table columns: SI values, SI names."""
        return {
            "saa": self.saa,
            "saa2_mode": self.saa2_mode,
            "time_horizon": float(self.time_horizon_s),
            "scan_radius": float(nm_to_m(self.scan_radius_nm)),
            "responsibility": self.responsibility,
            "n_manned": self.n_manned,
            "n_uas": self.n_uas,
            "level_shares": "/".join(f"{s:g}" for s in self.level_shares),
            "reward_ratio": self.reward_ratio,
            "pilot_horizon": self.pilot_horizon,
            "vertical_rate_limit": self.vertical_rate_limit,
        }


# SI result column of each cell parameter, with its unit and the display conversion
CELL_COLUMNS = {
    "saa": ("saa", ""),
    "saa2_mode": ("saa2_mode", ""),
    "time_horizon_s": ("time_horizon", "s"),
    "scan_radius_nm": ("scan_radius", "m"),
    "responsibility": ("responsibility", ""),
    "n_manned": ("n_manned", ""),
    "n_uas": ("n_uas", ""),
    "level_shares": ("level_shares", ""),
    "reward_ratio": ("reward_ratio", ""),
    "pilot_horizon_nm": ("pilot_horizon", "m"),
    "vertical_rate_limit_fpm": ("vertical_rate_limit", "m/s"),
}


def _distinct(v: list | None) -> list | None:
    if v is not None:
        seen = [json.dumps(x) for x in v]
        dup = sorted({s for s in seen if seen.count(s) > 1})
        if dup:
            raise ValueError(f"axis values must be distinct; repeated: {', '.join(dup)}")
    return v


def _axis(t):
    return Annotated[list[t] | None, Field(min_length=1), AfterValidator(_distinct)]


class Axes(_Model):
    """Values to sweep, one list per parameter of :class:`CellParams` (same units)."""

    reward_ratio: _axis(Positive) = None
    n_manned: _axis(Count) = None
    saa: _axis(SAAMethod) = None
    saa2_mode: _axis(Literal["geometric", "literal"]) = None
    time_horizon_s: _axis(Positive) = None
    scan_radius_nm: _axis(Positive) = None
    responsibility: _axis(Responsibility) = None
    n_uas: _axis(Count) = None
    level_shares: _axis(Shares) = None
    pilot_horizon_nm: _axis(Positive) = None
    vertical_rate_limit_fpm: _axis(Positive) = None

    def given(self) -> dict[str, list]:
        """The swept parameters in grid order (this class's field order)."""
        return {
            k: getattr(self, k) for k in type(self).model_fields if getattr(self, k) is not None
        }


# ---------------------------------------------------------------------------------------------
# base scenarios (the factories live in hasim.experiments.batches, imported lazily)
# ---------------------------------------------------------------------------------------------


class Encounter2DScenario(_Model):
    """Random 2D UAS-manned single encounters on the thesis 2.4.1 geometry.

    Each episode draws an approach angle (relative heading, 180 = head-on), a manned speed
    and a closest-approach offset uniformly from the given ranges; both aircraft start
    ``t_detect_s`` before the predicted loss of 5 nm separation, in a ``box_km`` box.
    """

    base: Literal["encounter_2d"]
    approach_angle_deg: Range = Field(default_factory=lambda: [45.0, 180.0])
    manned_speed_kt: Range = Field(default_factory=lambda: [150.0, 550.0])
    uas_speed_kt: Positive = 340.0
    miss_max_nm: Annotated[float, Field(ge=0, lt=5, allow_inf_nan=False)] = 2.5
    """Closest-approach offsets are uniform in [-miss_max, miss_max] [nm] (< 5 nm)."""
    t_detect_s: Positive = 20.0
    box_km: Box = Field(default_factory=lambda: [100.0, 50.0])
    duration_s: Positive | None = None
    """Episode length t_max [s]; None = 1.5 x the longest straight crossing."""

    @model_validator(mode="after")
    def _angles(self):
        lo, hi = self.approach_angle_deg
        if hi > 180.0:
            raise ValueError(f"approach_angle_deg must lie in (0, 180]; got {[lo, hi]}")
        return self


class Crowded2DScenario(_Model):
    """The synthetic crowded 2D airspace of thesis 2.2 (:mod:`hasim.scenarios.crowded2d`)."""

    base: Literal["crowded_2d"]
    n_manned: Count = 180
    n_uas: Count = 1
    n_waypoints: Annotated[int, Field(ge=1, le=20)] = 5
    box_km: Box = Field(default_factory=lambda: [600.0, 300.0])
    manned_speed_kt: Range = Field(default_factory=lambda: [150.0, 550.0])
    uas_speed_kt: Positive = 340.0
    inflow: bool = True
    """Manned aircraft enter at the walls at the rate that keeps the density steady
    (:mod:`hasim.scenarios.crowded2d`); false: the initial aircraft only (the box empties)."""
    duration_s: Positive | None = None
    """Episode length t_max [s]; None = the builder's (1.3 x the UAS plan at cruise speed)."""


class AirspaceScenario(_Model):
    """Crowded airspaces from real ADS-B traffic (:mod:`hasim.scenarios.airspace`): 2D 180
    manned + 1 UAS, 3D 188 manned + 3 UAS in 600 km x 300 km (x 45,000 ft) by default."""

    base: Literal["airspace_2d", "airspace_3d"]
    source: str = "switzerland"
    """Traffic sample shipped with hasim ('switzerland', 'quickstart') or an ADS-B file path."""
    pool: Literal["perflight", "snapshot"] = "perflight"
    n_manned: Count | None = None
    n_uas: Count | None = None
    uas_waypoints: Count = 3
    duration_s: Positive = 3600.0
    """Episode length t_max [s]."""


class Encounter3DScenario(_Model):
    """Random 3D manned-manned encounters on a collision path (:mod:`hasim.scenarios.random3d`),
    started 20 s before the pilots' distance horizon (default 10 nm) is entered."""

    base: Literal["encounter_3d"]
    duration_s: Positive | None = None
    """Episode length t_max [s]; None = until every pair is past CPA (+ 120 s)."""


class FileScenario(_Model):
    """A scenario file (:mod:`hasim.scenarios.config`); ``path`` relative to the experiment.

    Each episode rebuilds the file with the cell's SAA, responsibility and level mix and a
    fresh seed (so real-traffic geometry and pilot levels vary between repetitions)."""

    base: Literal["file"]
    path: str
    framework: Literal["2d", "3d"]
    duration_s: Positive | None = None
    """Episode length t_max [s]; None = the file's t_max_s."""


ScenarioSpec = Annotated[
    Encounter2DScenario | Crowded2DScenario | AirspaceScenario | Encounter3DScenario | FileScenario,
    Field(discriminator="base"),
]

FRAMEWORK = {
    "encounter_2d": "2d",
    "crowded_2d": "2d",
    "airspace_2d": "2d",
    "airspace_3d": "3d",
    "encounter_3d": "3d",
}

# cell parameters a base scenario cannot vary (an axis over them would be silently ignored)
_NO_VERTICAL = "it is 2D (no vertical motion)"
_UNUSED = {
    "encounter_2d": {
        "n_manned": "it has exactly one manned aircraft",
        "n_uas": "it has exactly one UAS",
        "vertical_rate_limit_fpm": _NO_VERTICAL,
    },
    "crowded_2d": {"vertical_rate_limit_fpm": _NO_VERTICAL},
    "airspace_2d": {"vertical_rate_limit_fpm": _NO_VERTICAL},
    "encounter_3d": {
        "n_manned": "it has exactly two manned aircraft",
        "n_uas": "it has no UAS",
        "saa": "it has no UAS",
        "time_horizon_s": "it has no UAS",
        "scan_radius_nm": "it has no UAS",
        "saa2_mode": "it has no UAS",
    },
}


class PilotSpec(_Model):
    """Where learned pilots come from, and what to do when one is missing."""

    policy_dir: str | None = None
    """Extra directory of trained policies, searched before the shipped ones (relative to the
    experiment file): ``{framework}_level{k}_r{r:g}`` for a reward ratio r, else
    ``{framework}_level{k}``."""
    missing_policy: Literal["level0", "error"] = "level0"
    """``level0``: fly a level-0 pilot in place of a missing learned one (labelled in every
    result row and in the report); ``error``: refuse to run."""
    corrupt_policy: Literal["error", "level0"] = "error"
    """A policy file that exists but does not load (damaged, non-finite numbers): ``error``
    refuses to run, naming the file; ``level0`` flies a level-0 pilot in its place, labelled
    like a missing one."""
    dynamic_level_k: bool = True
    """3D: level-1/2 pilots use dynamic level-k (thesis 3.2.1) when it is available."""


class AdaptiveSpec(_Model):
    """Repetitions added in looks until the study's findings are decided or the cap
    (``repetitions``) is reached (:mod:`hasim.experiments.evaluation`)."""

    first: Count
    """Repetitions of the first look."""
    step: Count
    """Repetitions added by each further look."""
    alpha: Annotated[float, Field(gt=0, lt=1, allow_inf_nan=False)] = 0.05
    """Chance, over all looks together, of declaring an effect that is not there."""
    spending: Literal["pocock", "obrien_fleming"] = "pocock"
    """How alpha is spread over the looks (Lan-DeMets spending function)."""


class QuickVariant(_Model):
    """Overrides for the small variant (``--quick``); unspecified keys keep the full values."""

    repetitions: Count | None = None
    episodes_per_repetition: Count | None = None
    episodes_per_chunk: Count | None = None
    adaptive: dict[str, Any] | None = None
    scenario: dict[str, Any] | None = None
    fixed: dict[str, Any] | None = None
    axes: dict[str, Any] | None = None


class ExperimentSpec(_Model):
    """A validated experiment (see the module docstring)."""

    name: Annotated[str, Field(pattern=NAME_PATTERN)]
    """Names the default store (``results/NAME``) and the figure file: one path component."""
    title: str = ""
    description: str = ""
    figure: FigureFamily | None = None
    thesis_figure: str | None = None
    scenario: ScenarioSpec
    pilots: PilotSpec = Field(default_factory=PilotSpec)
    fixed: CellParams = Field(default_factory=CellParams)
    axes: Axes = Field(default_factory=Axes)
    extremes: Axes = Field(default_factory=Axes)
    """Axis values that are swept (and drawn) but marked as extremes: the findings judge the
    thesis's statements without them (e.g. a 5 nm scan radius, equal to the separation R:
    the SAA cannot see an intruder before separation is lost)."""
    repetitions: Count
    episodes_per_repetition: Count = 1
    episodes_per_chunk: Count = 1
    engagement_radius_nm: Positive | None = None
    """Also split the manned deviation between aircraft that had another aircraft within
    this range at a decision tick and those that never did [nm]
    (:mod:`hasim.experiments.engagement`); None: not measured."""
    adaptive: AdaptiveSpec | None = None
    """Sequential repetitions (see :class:`AdaptiveSpec`); None: all ``repetitions`` at once."""
    root_seed: Annotated[int, Field(ge=0)]
    common_random_numbers: bool = True
    """Every cell flies the same random traffic, chunk by chunk (seeds keyed by the chunk
    alone), so cells differ only by the swept parameters and are compared pairwise. False:
    seeds keyed by (cell, chunk)."""
    quick: QuickVariant | None = None

    @model_validator(mode="after")
    def _consistent(self):
        both = sorted(set(self.fixed.model_fields_set) & set(self.axes.given()))
        if both:
            raise ValueError(f"{', '.join(both)}: set in both 'fixed' and 'axes'")
        base = self.scenario.base
        for k, why in _UNUSED.get(base, {}).items():
            if k in self.axes.given():
                raise ValueError(f"axes.{k}: base scenario {base!r} cannot vary it ({why})")
        for k in self.extremes.given():
            if k not in self.axes.given():
                raise ValueError(f"extremes.{k}: not a swept axis")
        ad = self.adaptive
        if ad is not None:
            if ad.first > self.repetitions:
                raise ValueError(
                    f"adaptive.first = {ad.first}: more than the cap repetitions = "
                    f"{self.repetitions}"
                )
            if self.episodes_per_repetition % self.episodes_per_chunk:
                raise ValueError(
                    f"adaptive: episodes_per_repetition = {self.episodes_per_repetition} must "
                    f"be a multiple of episodes_per_chunk = {self.episodes_per_chunk} "
                    "(a look stops at a repetition boundary)"
                )
        from .sizes import size_problems

        problems = size_problems(self)
        if problems:
            raise ValueError("; ".join(problems))
        return self

    def is_extreme(self, cell: Cell) -> bool:
        """The cell has a value marked in ``extremes``."""
        return any(cell.swept.get(k) in v for k, v in self.extremes.given().items())

    # -- derived -------------------------------------------------------------------------------
    @property
    def framework(self) -> str:
        sc = self.scenario
        return sc.framework if isinstance(sc, FileScenario) else FRAMEWORK[sc.base]

    @property
    def episodes_per_cell(self) -> int:
        return self.repetitions * self.episodes_per_repetition

    @property
    def chunks_per_cell(self) -> int:
        return -(-self.episodes_per_cell // self.episodes_per_chunk)

    def looks(self) -> list[int]:
        """Repetitions at each look: all of them, or the adaptive schedule up to the cap."""
        ad, cap = self.adaptive, self.repetitions
        if ad is None:
            return [cap]
        return [*range(ad.first, cap, ad.step), cap]

    def cells(self) -> list[Cell]:
        """The sweep grid: the product of the axes, in :class:`Axes` field order."""
        axes = self.axes.given()
        base = self.fixed.model_dump()
        out = []
        for i, combo in enumerate(itertools.product(*axes.values())):
            swept = dict(zip(axes, combo, strict=True))
            out.append(Cell(i, CellParams.model_validate({**base, **swept}), swept))
        return out

    def to_json(self) -> str:
        """Compact JSON that validates back to an equal spec (only the keys that were set)."""
        return self.model_dump_json(exclude_unset=True)

    @classmethod
    def from_json(cls, text: str) -> ExperimentSpec:
        return cls.model_validate_json(text)


@dataclass(frozen=True)
class Cell:
    """One point of the grid: its index (stable for a given file), parameters, swept values."""

    index: int
    params: CellParams
    swept: dict[str, Any]

    def label(self) -> str:
        if not self.swept:
            return "all"
        return ", ".join(f"{k}={_fmt(v)}" for k, v in self.swept.items())


def _fmt(v) -> str:
    if isinstance(v, list):
        return "/".join(f"{x:g}" for x in v)
    return f"{v:g}" if isinstance(v, float) else str(v)


# ---------------------------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------------------------


def _loc(loc: tuple) -> str:
    s = ""
    for part in loc:
        if isinstance(part, int):
            s += f"[{part}]"
        else:
            s += ("." if s else "") + str(part)
    return s or "(top level)"


_MAX_LISTED = 12  # problems listed in one message


def _format_errors(e: ValidationError, where: str, prefix: str = "") -> str:
    lines = []
    for err in e.errors():
        # discriminated unions add the tag to the location ("scenario.crowded_2d.n_manned");
        # keep it, it tells which scenario's keys were checked
        loc = _loc(tuple(err["loc"]))
        if prefix:
            loc = f"{prefix}.{loc}" if loc != "(top level)" else prefix
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        if err["type"] == "missing" or not err["loc"] or isinstance(err.get("input"), dict):
            shown = ""  # a whole section is no help; the message names the key
        else:
            shown = f" = {shorten(json.dumps(err.get('input'), default=str))}"
        lines.append(f"{where}: {loc}{shown}: {shorten(msg)}")
    if len(lines) > _MAX_LISTED:
        lines[_MAX_LISTED:] = [f"{where}: ... and {len(lines) - _MAX_LISTED} more problem(s)"]
    return "\n".join(lines)


def parse_text(text: str, fmt: str, where: str) -> dict:
    """YAML or TOML text -> mapping, with parse errors naming the file and line."""
    try:
        data = tomllib.loads(text) if fmt == "toml" else load_yaml(text, where)[0]
    except InputError as e:
        raise ExperimentFileError(str(e)) from None
    except tomllib.TOMLDecodeError as e:
        raise ExperimentFileError(f"{where}: not valid TOML: {shorten(str(e))}") from None
    if not isinstance(data, dict):
        raise ExperimentFileError(
            f"{where}: the top level must be a mapping of keys; got {type(data).__name__}"
        )
    return data


def _format_of(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return "yaml"
    if suffix == ".toml":
        return "toml"
    raise ExperimentFileError(f"{path}: experiment files end in .yaml, .yml or .toml")


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _quick_data(data: dict) -> dict:
    q = data.get("quick") or {}
    out = {k: v for k, v in data.items() if k != "quick"}
    for k in ("repetitions", "episodes_per_repetition", "episodes_per_chunk"):
        if q.get(k) is not None:
            out[k] = q[k]
    for k in ("scenario", "fixed", "axes", "adaptive"):
        if q.get(k):
            out[k] = _merge(out.get(k) or {}, q[k])
    return out


@dataclass(frozen=True)
class Experiment:
    """An experiment file as loaded: its text, hash and validated spec (full or quick)."""

    path: Path
    text: str
    sha256: str
    spec: ExperimentSpec
    quick: bool

    @property
    def mode(self) -> str:
        return "quick" if self.quick else "full"


def validate_data(data: dict, where: str, quick: bool = False) -> ExperimentSpec:
    """Validate a parsed experiment (both variants); return the requested one."""
    try:
        full = ExperimentSpec.model_validate(data)
    except ValidationError as e:
        raise ExperimentFileError(_format_errors(e, where)) from None
    for k, vals in full.extremes.given().items():
        unknown = [v for v in vals if v not in getattr(full.axes, k)]
        if unknown:  # (the quick variant may drop them from its axis)
            raise ExperimentFileError(
                f"{where}: extremes.{k} = {json.dumps(unknown)}: not among the axis values"
            )
    qdata = _quick_data(data)
    try:
        q = ExperimentSpec.model_validate(qdata)
    except ValidationError as e:
        raise ExperimentFileError(_format_errors(e, where, prefix="quick (merged)")) from None
    return q if quick else full


def load_experiment(path: str | Path, quick: bool = False) -> Experiment:
    """Read, parse and validate an experiment file (``quick``: its small variant)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"experiment file not found: {path}")
    fmt = _format_of(path)
    try:
        text = read_text(path, "experiment file")
    except InputError as e:
        raise ExperimentFileError(str(e)) from None
    spec = validate_data(parse_text(text, fmt, str(path)), str(path), quick)
    return Experiment(path, text, hashlib.sha256(text.encode("utf-8")).hexdigest(), spec, quick)


def resolve_relative(exp_path: Path, p: str | None) -> Path | None:
    """A path from an experiment file, relative to the file's directory."""
    if p is None:
        return None
    q = Path(p).expanduser()
    return q if q.is_absolute() else (exp_path.parent / q)


def box_m(box_km: list[float]) -> tuple[float, float]:
    """(W, H) of a box in m."""
    return float(km_to_m(box_km[0])), float(km_to_m(box_km[1]))


def studies_dir() -> Path:
    """Directory of the thesis's studies shipped with hasim."""
    return Path(__file__).with_name("studies")


def shipped_studies() -> list[Path]:
    return sorted(studies_dir().glob("*.yaml"))
