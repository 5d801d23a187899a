"""From a spec to the list of trials: each a validated scenario, its labels and its identity.

A trial is a family's base scenario with the overrides of the campaign, the family, the
setting (and the sweep point) applied, and a seed. Its identity is the SHA-256 of the
canonical JSON of the validated scenario (``model_dump(mode="json")``, keys sorted), which
holds the seed: two trials with the same identity would fly the same flight, so a spec
that makes two of them is refused. The random obstacle field is expanded later, in the
trial, from that same scenario and seed (``generators.resolve``), so identical identities
mean identical obstacle fields.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np

from quadcbf.errors import QuadcbfError
from quadcbf.experiments.spec import CampaignSpec
from quadcbf.experiments.spec import SweepSpec
from quadcbf.experiments.spec import float_like
from quadcbf.scenarios.loader import read_source
from quadcbf.scenarios.loader import set_dotted
from quadcbf.scenarios.loader import validate
from quadcbf.scenarios.schema import Scenario


def canonical_json(data: Any) -> str:
    """JSON with sorted keys and no whitespace: the form that is hashed."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def trial_identity(scenario: dict[str, Any]) -> str:
    """SHA-256 (hex) of the canonical JSON of a validated scenario dump (seed included)."""
    return hashlib.sha256(canonical_json(scenario).encode()).hexdigest()


@dataclass(frozen=True)
class Trial:
    """One trial to fly: the validated scenario (as JSON-ready data) and its labels."""

    trial_id: str
    campaign: str
    family: str
    setting: str
    index: int
    seed: int
    scenario: dict[str, Any]
    overrides: dict[str, Any]
    point: int | None = None
    params: dict[str, Any] = field(default_factory=dict)
    base_setting: str = ""
    #: how to fly it (``auto``, ``python`` or ``compiled``: :mod:`quadcbf.engine`): not part
    #: of the trial's identity, since both engines fly the same flight, bit for bit (tested)
    engine: str = "auto"
    #: where the worker also writes the trial's run folder (``""``: it writes none; not
    #: part of the trial's identity): ``quadcbf campaign --keep-logs``
    log_dir: str = ""


@dataclass(frozen=True)
class SkippedPoint:
    """A sweep point that validation refused (e.g. ``β² < 4α``): not flown, reported."""

    point: int
    label: str
    params: dict[str, Any]
    message: str

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (for the results metadata)."""
        return {
            "point": self.point,
            "label": self.label,
            "params": self.params,
            "message": self.message,
        }


@dataclass
class Plan:
    """The trials of a spec, in plan order, and the sweep points left out."""

    spec: CampaignSpec
    trials: list[Trial]
    skipped: list[SkippedPoint] = field(default_factory=list)
    points: list[dict[str, Any]] = field(default_factory=list)
    #: the folder the spec's relative scenario paths were read from (None: the current one)
    folder: Path | None = None

    @property
    def kind(self) -> str:
        """``campaign`` or ``sweep``."""
        return "sweep" if isinstance(self.spec, SweepSpec) else "campaign"

    def ids(self) -> list[str]:
        """The trial identities in plan order."""
        return [t.trial_id for t in self.trials]


# ---------------------------------------------------------------------------- sweep points


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, dict | list):
        return canonical_json(value)
    return str(value)


def point_label(params: dict[str, Any]) -> str:
    """``alpha=1,beta=2.5``: the last part of each dotted key and its value."""
    return ",".join(f"{k.split('.')[-1]}={_fmt(v)}" for k, v in params.items())


def sweep_points(spec: SweepSpec) -> list[dict[str, Any]]:
    """The points of a sweep, in order: the grid's product (first key slowest) or the
    random samples (drawn from ``random.seed``, independent of the trial seeds)."""
    if spec.grid is not None:
        keys = list(spec.grid)
        values = [[float_like(v) for v in spec.grid[k]] for k in keys]
        return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*values)]
    assert spec.random is not None
    rng = np.random.default_rng(spec.random.seed)
    points: list[dict[str, Any]] = []
    for _ in range(spec.random.samples):
        p: dict[str, Any] = {}
        for key, prm in spec.random.params.items():
            if prm.choices is not None:
                p[key] = copy.deepcopy(prm.choices[int(rng.integers(len(prm.choices)))])
                continue
            assert prm.low is not None and prm.high is not None
            if prm.log:
                x = math.exp(rng.uniform(math.log(prm.low), math.log(prm.high)))
            else:
                x = float(rng.uniform(prm.low, prm.high))
            p[key] = round(x) if prm.integer else float(f"{x:.6g}")
        points.append(p)
    return points


# ---------------------------------------------------------------------------- planning


def _base(family_scenario: str | None, folder: Path | None) -> dict[str, Any]:
    if family_scenario is None:
        return {}
    src = family_scenario
    if folder is not None and not Path(src).is_absolute() and (folder / src).exists():
        src = str(folder / src)
    return read_source(src)


def _scenario(
    base: dict[str, Any], layers: list[dict[str, Any]], name: str, seed: int
) -> tuple[Scenario, dict[str, Any]]:
    data = copy.deepcopy(base)
    merged: dict[str, Any] = {}
    for layer in layers:
        for key, value in layer.items():
            set_dotted(data, key, value)
            merged.pop(key, None)
            merged[key] = value
    data["name"] = name
    data["seed"] = seed
    return validate(data), merged


def plan(spec: CampaignSpec, folder: Path | None = None) -> Plan:
    """Expand a spec into its trials (validated); raises :class:`QuadcbfError` for a bad
    family or setting, or when two trials would be the same flight. Sweep points that
    validation refuses are left out and listed in :attr:`Plan.skipped`."""
    bases: dict[str, dict[str, Any]] = {}
    for fam in spec.families:
        try:
            bases[fam.name] = _base(fam.scenario, folder)
        except QuadcbfError as exc:
            raise QuadcbfError(f"family '{fam.name}': {exc}") from None

    is_sweep = isinstance(spec, SweepSpec)
    points: list[dict[str, Any]] = sweep_points(spec) if isinstance(spec, SweepSpec) else [{}]

    # the families and settings alone (no sweep point) must be valid: their errors are the
    # spec's, not a point's
    cells: list[tuple[Any, Any]] = []
    for setting in spec.settings:
        for fam in spec.families:
            if setting.families is not None and fam.name not in setting.families:
                continue
            cells.append((fam, setting))
            if is_sweep:
                layers = [spec.set, fam.set, setting.set, spec.set_last]
                try:
                    _scenario(bases[fam.name], layers, fam.name, spec.seed)
                except QuadcbfError as exc:
                    raise QuadcbfError(
                        f"family '{fam.name}', setting '{setting.name}': {exc}"
                    ) from None

    trials: list[Trial] = []
    skipped: list[SkippedPoint] = []
    seen: dict[str, str] = {}
    kept_points: list[dict[str, Any]] = []
    first_of: dict[str, int] = {}
    for p_index, point in enumerate(points):
        label = point_label(point) if is_sweep else ""
        if is_sweep:
            # random samples may coincide (integer or choices params): fly the point once
            key = json.dumps(point, sort_keys=True, default=repr)
            if key in first_of:
                skipped.append(SkippedPoint(
                    p_index, label, dict(point),
                    f"the same values as point {first_of[key]} (a repeated sample)",
                ))
                continue
            first_of[key] = p_index
        point_trials: list[Trial] = []
        try:
            for fam, setting in cells:
                if is_sweep:
                    name = (
                        label
                        if setting.name == "default" and len(spec.settings) == 1
                        else f"{setting.name} {label}"
                    )
                else:
                    name = setting.name
                layers = [spec.set, fam.set, setting.set, point, spec.set_last]
                try:
                    sc, merged = _scenario(bases[fam.name], layers, fam.name, spec.seed)
                except QuadcbfError as exc:
                    where = f"family '{fam.name}', setting '{setting.name}'"
                    if is_sweep:
                        raise _PointError(f"{where}: {exc}") from None
                    raise QuadcbfError(f"{where}: {exc}") from None
                first = sc.model_dump(mode="json")
                for i in range(spec.trials):
                    seed = spec.seed + i
                    # validation does not depend on the seed: the cell is validated once
                    dump = dict(first, seed=seed)
                    tid = trial_identity(dump)
                    cell = f"family '{fam.name}', setting '{name}', seed {seed}"
                    if tid in seen:
                        raise QuadcbfError(
                            f"spec: {cell} is the same flight as {seen[tid]} "
                            "(identical configuration and seed): make the settings differ"
                        )
                    seen[tid] = cell
                    point_trials.append(
                        Trial(
                            trial_id=tid,
                            campaign=spec.name,
                            family=fam.name,
                            setting=name,
                            index=i,
                            seed=seed,
                            scenario=dump,
                            overrides=merged,
                            point=p_index if is_sweep else None,
                            params=dict(point),
                            base_setting=setting.name,
                        )
                    )
        except _PointError as exc:
            for t in point_trials:
                seen.pop(t.trial_id, None)
            skipped.append(SkippedPoint(p_index, label, dict(point), str(exc)))
            continue
        trials.extend(point_trials)
        kept_points.append(point)
    if is_sweep and not trials:
        why = skipped[0].message if skipped else "no points"
        raise QuadcbfError(f"sweep: every point was refused by validation (first: {why})")
    return Plan(spec=spec, trials=trials, skipped=skipped, points=kept_points,
                folder=folder)


class _PointError(Exception):
    """A sweep point refused by validation."""


# ---------------------------------------------------------------------------- config columns


def config_columns(scenario: Scenario) -> dict[str, Any]:
    """The configuration of a trial as flat ``cfg.*`` columns (what the report groups and
    plots by), read from the validated scenario whatever override set it."""
    pos = scenario.controller.position
    fld = scenario.random_obstacles
    n_fixed = len(scenario.obstacles)
    n_moving_fixed = sum(
        1 for o in scenario.obstacles if o.motion is not None and o.motion.kind != "static"
    )
    kind = (
        fld.kind
        if fld is not None
        else ("dynamic" if n_moving_fixed else ("static" if n_fixed else "empty"))
    )
    goal_distance = math.dist(scenario.start, scenario.goal)
    return {
        "cfg.field_kind": kind,
        "cfg.n_obstacles": n_fixed + (fld.count if fld is not None else 0),
        "cfg.radius_min": fld.radius[0] if fld is not None else None,
        "cfg.radius_max": fld.radius[1] if fld is not None else None,
        "cfg.speed_min": fld.speed[0] if fld is not None and fld.kind == "dynamic" else None,
        "cfg.speed_max": fld.speed[1] if fld is not None and fld.kind == "dynamic" else None,
        "cfg.alpha": pos.cbf.alpha,
        "cfg.beta": pos.cbf.beta,
        "cfg.gamma": pos.clf.gamma,
        "cfg.clf_slack_weight": pos.clf_slack_weight,
        "cfg.obstacle_barrier": pos.obstacle_barrier,
        "cfg.cbf_slack": pos.cbf_slack,
        "cfg.safety_margin": pos.safety_margin,
        "cfg.solver": scenario.controller.solver,
        "cfg.position_rate": scenario.rates.position,
        "cfg.attitude_rate": scenario.rates.attitude,
        "cfg.duration": scenario.duration,
        "cfg.goal_distance": goal_distance,
    }
