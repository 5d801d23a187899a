"""The docs' generated parts: the scenario template flies, the schema command prints the
models' JSON Schema, and the schema tables name every field of the model."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from quadcbf.cli import main
from quadcbf.scenarios import Scenario, load_scenario

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_template_validates() -> None:
    s = load_scenario(str(DOCS / "scenario-template.yaml"))
    assert s.name == "my_scenario"
    assert len(s.obstacles) == 4


def test_schema_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == Scenario.model_json_schema()
    assert {"obstacles", "controller", "random_obstacles"} <= set(printed["properties"])


def test_schema_tables_cover_every_field() -> None:
    spec = importlib.util.spec_from_file_location("gen_schema", DOCS / "gen_schema.py")
    assert spec is not None and spec.loader is not None
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    text = gen.markdown()
    schema = Scenario.model_json_schema()
    for name, model in [("Scenario", schema), *schema["$defs"].items()]:
        assert f"## {name}" in text
        for field in model.get("properties", {}):
            assert f"| `{field}` |" in text
