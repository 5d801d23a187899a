"""Campaign and sweep specifications: validated data, loaded from YAML (a file or a built-in).

A **campaign** flies ``trials`` seeded trials of each scenario *family* under each controller
*setting*::

    name: demo
    trials: 50            # seeds per family: trial i flies seed + i
    seed: 0
    set: {duration: 30}   # overrides applied to every trial (dotted keys)
    families:
      - name: sparse
        scenario: tuned   # optional base: a built-in scenario or a YAML file (default: none)
        set: {random_obstacles: {kind: sparse, count: 6}}
    settings:
      - name: tuned
        set: {controller.position.cbf.alpha: 3, controller.position.cbf.beta: 4}
      - name: time_invariant
        set: {controller.position.obstacle_barrier: time_invariant}
        families: [dynamic]   # optional: only these families

A **sweep** is a campaign whose settings are generated: a ``grid`` (the Cartesian product
of value lists) or ``random`` samples, each point crossed with the ``settings`` (default:
one unnamed setting) and flown on the same families and seeds as every other point.

Overrides are applied in this order: the base scenario, ``set``, the family's ``set``, the
setting's ``set``, the sweep point, and last ``set_last`` (where the command line's
``--set`` goes).
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path
from typing import Annotated
from typing import Any
from typing import Literal

from pydantic import Field
from pydantic import ValidationError
from pydantic import model_validator

from quadcbf.errors import QuadcbfError
from quadcbf.scenarios.loader import format_validation_error
from quadcbf.scenarios.loader import parse_override
from quadcbf.scenarios.loader import parse_yaml_mapping
from quadcbf.scenarios.loader import read_yaml_file
from quadcbf.scenarios.loader import require_file
from quadcbf.settings import FiniteFloat
from quadcbf.settings import Strict

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.+=,-]*$"
#: seeds are stored as 64-bit signed integers (the table's ``seed`` column)
MAX_SEED = 2**63 - 1
Seed = Annotated[int, Field(ge=0, le=MAX_SEED)]
#: keys a sweep cannot vary: the campaign sets them on every trial (``seed + i``, the
#: family's name), so a point's value would be overwritten
NOT_SWEPT = ("seed", "name")
Name = Annotated[str, Field(pattern=NAME_PATTERN, max_length=80)]
Overrides = dict[str, Any]


def _check_keys(overrides: Overrides) -> Overrides:
    for key in overrides:
        if not key or any(not part for part in key.split(".")):
            raise ValueError(f"'{key}' is not a dotted setting name")
    return overrides


def _not_swept(where: str, keys: dict[str, Any]) -> None:
    for key in NOT_SWEPT:
        if key in keys:
            what = ("the trial seeds are the spec's seed, seed + 1, ... (use 'seed' and "
                    "'trials')" if key == "seed" else "each trial is named by its family")
            raise ValueError(f"{where}.{key}: cannot be swept: {what}")


class FamilySpec(Strict):
    """A scenario family: a base scenario and the overrides that make it (e.g. a random
    obstacle field); its trials differ only by their seed."""

    name: Name
    description: str = ""
    scenario: str | None = None
    set: Overrides = Field(default_factory=dict)

    @model_validator(mode="after")
    def _keys(self) -> FamilySpec:
        _check_keys(self.set)
        return self


class SettingSpec(Strict):
    """A controller setting: overrides applied on top of each family (``families``: only
    these families; default all)."""

    name: Name
    description: str = ""
    set: Overrides = Field(default_factory=dict)
    families: list[str] | None = None

    @model_validator(mode="after")
    def _keys(self) -> SettingSpec:
        _check_keys(self.set)
        return self


class CampaignSpec(Strict):
    """N seeded trials of each family under each setting (see the module docstring)."""

    name: Name
    description: str = ""
    trials: Annotated[int, Field(ge=1, le=1_000_000)]
    seed: Seed = 0
    set: Overrides = Field(default_factory=dict)
    set_last: Overrides = Field(default_factory=dict)
    families: Annotated[list[FamilySpec], Field(min_length=1)]
    settings: Annotated[list[SettingSpec], Field(min_length=1)] = Field(
        default_factory=lambda: [SettingSpec(name="default")]
    )
    paper_comparison: bool = False

    @model_validator(mode="after")
    def _names(self) -> CampaignSpec:
        if self.seed + self.trials - 1 > MAX_SEED:
            raise ValueError(
                f"seed: the last trial's seed {self.seed} + {self.trials - 1} is above "
                f"2^63 - 1 (seeds are 64-bit integers)"
            )
        _check_keys(self.set)
        _check_keys(self.set_last)
        for label, items in (("families", self.families), ("settings", self.settings)):
            seen: set[str] = set()
            for item in items:
                if item.name in seen:
                    raise ValueError(f"{label}: the name '{item.name}' is used twice")
                seen.add(item.name)
        known = {f.name for f in self.families}
        for s in self.settings:
            for f in s.families or []:
                if f not in known:
                    raise ValueError(
                        f"settings: '{s.name}' names the family '{f}', which is not defined "
                        f"(families: {', '.join(sorted(known))})"
                    )
            if s.families is not None and not s.families:
                raise ValueError(f"settings: '{s.name}' has an empty families list")
        return self


class RandomParam(Strict):
    """One randomly sampled setting: uniform in ``[low, high]`` (log-uniform if ``log``,
    rounded if ``integer``), or drawn from ``choices``."""

    low: FiniteFloat | None = None
    high: FiniteFloat | None = None
    log: bool = False
    integer: bool = False
    choices: list[Any] | None = None

    @model_validator(mode="after")
    def _shape(self) -> RandomParam:
        if self.choices is not None:
            if self.low is not None or self.high is not None:
                raise ValueError("give either 'choices' or 'low'/'high', not both")
            if not self.choices:
                raise ValueError("choices: must not be empty")
            return self
        if self.low is None or self.high is None:
            raise ValueError("give 'low' and 'high' (or 'choices')")
        if self.high < self.low:
            raise ValueError(f"high {self.high:g} is below low {self.low:g}")
        if self.log and self.low <= 0:
            raise ValueError("log: needs low > 0")
        return self


class RandomSampling(Strict):
    """``samples`` points drawn with their own ``seed`` (independent of the trial seeds)."""

    samples: Annotated[int, Field(ge=1, le=100_000)]
    seed: Seed = 0
    params: dict[str, RandomParam]

    @model_validator(mode="after")
    def _nonempty(self) -> RandomSampling:
        if not self.params:
            raise ValueError("params: give at least one setting to sample")
        _check_keys(dict.fromkeys(self.params))
        _not_swept("random.params", self.params)
        return self


class SweepSpec(CampaignSpec):
    """A campaign whose points are a ``grid`` or ``random`` samples of settings."""

    kind: Literal["sweep"] = "sweep"
    grid: dict[str, list[Any]] | None = None
    random: RandomSampling | None = None

    @model_validator(mode="after")
    def _points(self) -> SweepSpec:
        if (self.grid is None) == (self.random is None):
            raise ValueError("a sweep needs exactly one of 'grid' or 'random'")
        if self.grid is not None:
            if not self.grid:
                raise ValueError("grid: give at least one setting to sweep")
            _check_keys(self.grid)
            _not_swept("grid", self.grid)
            for key, values in self.grid.items():
                if not isinstance(values, list) or not values:
                    raise ValueError(f"grid.{key}: give a non-empty list of values")
        return self


# ---------------------------------------------------------------------------- loading

BUILTIN_FOLDER = "builtin"


def builtin_specs() -> list[str]:
    """Names of the built-in campaign and sweep specs."""
    folder = resources.files("quadcbf.experiments") / BUILTIN_FOLDER
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def _builtin_text(name: str) -> str:
    return (resources.files("quadcbf.experiments") / BUILTIN_FOLDER / f"{name}.yaml").read_text()


def read_spec_source(source: str) -> tuple[dict[str, Any], Path | None]:
    """The raw mapping of a built-in spec name or a YAML file, and the file's folder
    (relative scenario paths in a spec file are read from there)."""
    what = "settings (name, trials, families, ...)"
    if source in builtin_specs() and not Path(source).is_file():
        data = parse_yaml_mapping(_builtin_text(source), source, "spec", what)
        folder = None
    else:
        require_file(source, "spec", builtin_specs())
        data = read_yaml_file(source, "spec", what)
        folder = Path(source).resolve().parent
    return data, folder


def parse_set(items: list[str]) -> Overrides:
    """``key=value`` strings (values read as YAML, like ``quadcbf run --set``) as a mapping."""
    return dict(parse_override(item) for item in items)


def float_like(value: Any) -> Any:
    # PyYAML reads 1e4 (no dot) as a string: accept it as the number it means
    if isinstance(value, str) and re.fullmatch(r"[-+]?\d+(\.\d*)?[eE][-+]?\d+", value):
        return float(value)
    return value


def load_spec(
    source: str,
    kind: Literal["campaign", "sweep"],
    trials: int | None = None,
    overrides: list[str] | None = None,
) -> tuple[CampaignSpec, Path | None]:
    """A validated campaign or sweep spec, with ``--trials`` and ``--set`` folded in."""
    data, folder = read_spec_source(source)
    if kind == "campaign" and ("grid" in data or "random" in data or data.get("kind") == "sweep"):
        raise QuadcbfError(f"spec: '{source}' is a sweep spec: run it with 'quadcbf sweep'")
    if kind == "sweep" and "grid" not in data and "random" not in data:
        raise QuadcbfError(
            f"spec: '{source}' has no 'grid' or 'random' section: a campaign spec is run with "
            "'quadcbf campaign'"
        )
    if trials is not None:
        if trials < 1:
            raise QuadcbfError("--trials: must be at least 1")
        data["trials"] = trials
    if overrides:
        last = dict(data.get("set_last") or {})
        last.update({k: float_like(v) for k, v in parse_set(overrides).items()})
        data["set_last"] = last
    model = SweepSpec if kind == "sweep" else CampaignSpec
    try:
        spec = model.model_validate(data)
    except ValidationError as exc:
        raise QuadcbfError(format_validation_error(exc, prefix="spec")) from None
    return spec, folder
