"""Print the scenario file's JSON Schema, or its fields as a Markdown table (``--markdown``).

``python docs/gen_schema.py > scenario.schema.json`` (the same as ``quadcbf schema``); the
docs site's schema page is made by :func:`markdown` at build time (``docs/hooks.py``).
"""

from __future__ import annotations

import json
import sys
from typing import Any

from quadcbf.scenarios import Scenario


def schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (pydantic's, from :class:`Scenario`)."""
    return Scenario.model_json_schema()


def _type(prop: dict[str, Any]) -> str:
    if "$ref" in prop:
        return f"[{prop['$ref'].rsplit('/', 1)[-1]}](#{prop['$ref'].rsplit('/', 1)[-1].lower()})"
    if "anyOf" in prop:
        return " or ".join(_type(p) for p in prop["anyOf"])
    if "oneOf" in prop:
        return " or ".join(_type(p) for p in prop["oneOf"])
    if "enum" in prop:
        return " \\| ".join(f"`{v}`" for v in prop["enum"])
    if "const" in prop:
        return f"`{prop['const']}`"
    kind = prop.get("type", "any")
    if kind == "array":
        items = prop.get("items") or prop.get("prefixItems")
        if isinstance(items, list):
            return "[" + ", ".join(_type(p) for p in items) + "]"
        return f"list of {_type(items)}" if items else "list"
    bounds = [f"{op} {prop[key]}" for key, op in (
        ("exclusiveMinimum", ">"), ("minimum", ">="), ("exclusiveMaximum", "<"), ("maximum", "<="),
    ) if key in prop]
    return str(kind) + (f" ({', '.join(bounds)})" if bounds else "")


def _table(model: dict[str, Any]) -> list[str]:
    lines = ["| field | type | default | description |", "|---|---|---|---|"]
    for name, prop in model.get("properties", {}).items():
        if "default" in prop:
            default = json.dumps(prop["default"])
        elif name in model.get("required", []):
            default = "(required)"
        else:
            default = "(optional)"
        if len(default) > 40:
            default = "(see the model)"
        text = " ".join(str(prop.get("description", "")).split()).replace("|", "\\|")
        lines.append(f"| `{name}` | {_type(prop)} | `{default}` | {text} |")
    return lines


def markdown() -> str:
    """Every model of the schema as a section with a table of its fields."""
    s = schema()
    out = ["## Scenario", "", " ".join(str(s.get("description", "")).split()), "", *_table(s)]
    for name, model in sorted(s.get("$defs", {}).items()):
        out += ["", f"## {name}", "", " ".join(str(model.get("description", "")).split()), ""]
        out += _table(model) if "properties" in model else [f"Type: {_type(model)}"]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    if "--markdown" in sys.argv[1:]:
        print(markdown())
    else:
        print(json.dumps(schema(), indent=2))
