"""Loading scenarios: built-in names or YAML files, ``key=value`` overrides, and one-line
error messages that name the field."""

from __future__ import annotations

import copy
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from quadcbf.errors import QuadcbfError
from quadcbf.scenarios.schema import Scenario

BUILTIN_PACKAGE = "quadcbf.scenarios.builtin"


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (the YAML files shipped with the package)."""
    folder = resources.files(BUILTIN_PACKAGE)
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def builtin_text(name: str) -> str:
    """The YAML text of a built-in scenario."""
    return (resources.files(BUILTIN_PACKAGE) / f"{name}.yaml").read_text()


def format_validation_error(exc: ValidationError, prefix: str = "") -> str:
    """The first error of ``exc`` as ``field.path: problem`` on one line."""
    err = exc.errors()[0]
    loc = ".".join(
        str(p) for p in err["loc"] if not isinstance(p, str) or not p.startswith("function-")
    )
    # discriminated unions put the tag in the path: drop it so the path is the user's key
    parts = [
        p
        for p in loc.split(".")
        if p not in {"static", "constant_velocity", "sinusoid", "waypoints"}
    ]
    loc = ".".join(parts)
    msg = str(err["msg"])
    for head in ("Value error, ", "Assertion failed, "):
        if msg.startswith(head):
            msg = msg[len(head) :]
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    if err["type"] == "finite_number":
        msg = "must be a finite number"
    where = ".".join(x for x in (prefix, loc) if x)
    return f"{where}: {msg}" if where else msg


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    """Set ``a.b.c = value`` in a nested dict (list elements by index,
    ``obstacles.0.radius``); missing sections are created, ``value`` is copied."""
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        where = ".".join(parts[: i + 1])
        if isinstance(node, list):
            try:
                node = node[int(part)]
            except (ValueError, IndexError) as exc:
                raise QuadcbfError(f"{where}: no such list element") from exc
            continue
        if part not in node or node[part] is None:
            node[part] = {}
        node = node[part]
        if not isinstance(node, dict | list):
            raise QuadcbfError(f"{where}: is not a section, cannot set {key}")
    last = parts[-1]
    if isinstance(node, list):
        try:
            node[int(last)] = copy.deepcopy(value)
        except (ValueError, IndexError) as exc:
            raise QuadcbfError(f"{key}: no such list element") from exc
    else:
        node[last] = copy.deepcopy(value)


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Apply ``key.path=value`` overrides (values parsed as YAML) to a scenario dict."""
    for item in overrides:
        if "=" not in item:
            raise QuadcbfError(f"--set {item}: expected key=value")
        key, raw = item.split("=", 1)
        key = key.strip()
        if not key:
            raise QuadcbfError(f"--set {item}: empty key")
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise QuadcbfError(f"--set {key}: value is not valid YAML") from exc
        set_dotted(data, key, value)
    return data


def read_yaml_file(src: str, label: str, what: str) -> dict[str, Any]:
    """The mapping in the YAML file ``src``; one-line errors start with ``label:`` and say
    ``what`` the mapping should hold."""
    path = Path(src)
    if path.is_dir():
        raise QuadcbfError(f"{label}: '{src}' is a folder, not a {label} file")
    try:
        text = path.read_text()
    except OSError as exc:
        raise QuadcbfError(f"{label}: cannot read '{src}': {exc.strerror}") from exc
    return parse_yaml_mapping(text, src, label, what)


def parse_yaml_mapping(text: str, src: str, label: str, what: str) -> dict[str, Any]:
    """``text`` parsed as YAML, which must be a mapping (empty text: an empty one)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise QuadcbfError(f"{label}: '{src}' is not valid YAML{where}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise QuadcbfError(f"{label}: '{src}' must hold a mapping of {what}")
    return data


def read_source(source: str | Path) -> dict[str, Any]:
    """The raw dict of a built-in name or a YAML file."""
    src = str(source)
    if src in builtin_names():
        return parse_yaml_mapping(builtin_text(src), src, "scenario", "settings")
    if not Path(src).exists():
        raise QuadcbfError(
            f"scenario: '{src}' is neither a file nor a built-in scenario "
            f"(built-ins: {', '.join(builtin_names())})"
        )
    return read_yaml_file(src, "scenario", "settings")


def validate(data: dict[str, Any]) -> Scenario:
    """Validate a scenario dict; raises :class:`QuadcbfError` naming the first bad field."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise QuadcbfError(format_validation_error(exc)) from None


def load_scenario(source: str | Path, overrides: list[str] | None = None) -> Scenario:
    """A validated scenario from a built-in name or a YAML file, with overrides applied."""
    data = read_source(source)
    if overrides:
        data = apply_overrides(data, overrides)
    return validate(data)
