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
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, model_validator

from ..io.bounded import InputError, load_yaml, read_text, shorten
from ..io.names import NAME_PATTERN
from ..units import km_to_m
from .base_scenarios import (
    _UNUSED,
    FRAMEWORK,
    AirspaceScenario,
    Crowded2DScenario,
    Encounter2DScenario,
    Encounter3DScenario,
    FileScenario,
    ScenarioSpec,
)
from .cell_params import (
    CELL_COLUMNS,
    Axes,
    CellParams,
    Count,
    FigureFamily,
    Positive,
    _Model,
)

__all__ = [
    "CELL_COLUMNS",
    "FRAMEWORK",
    "AdaptiveSpec",
    "AirspaceScenario",
    "Axes",
    "Cell",
    "CellParams",
    "Crowded2DScenario",
    "Encounter2DScenario",
    "Encounter3DScenario",
    "Experiment",
    "ExperimentFileError",
    "ExperimentSpec",
    "FileScenario",
    "PilotSpec",
    "QuickVariant",
    "box_m",
    "load_experiment",
    "resolve_relative",
    "shipped_studies",
    "studies_dir",
    "validate_data",
]


class ExperimentFileError(ValueError):
    """An experiment file that cannot run; the message names the file, key and value."""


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
