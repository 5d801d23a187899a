"""The docs' generated parts: the scenario template flies, the schema command prints the
models' JSON Schema, the schema tables name every field of the model, and the site builds
with ``mkdocs build --strict`` (which fails on a broken link)."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from quadcbf.cli import main
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import load_scenario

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


# ---------------------------------------------------------------------------- the site

ROOT = DOCS.parent
needs_mkdocs = pytest.mark.skipif(
    importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("material") is None,
    reason="needs the docs packages (pip install -e '.[dev]' or '.[docs]')",
)


def _mkdocs_build(root: Path, site: Path) -> subprocess.CompletedProcess[str]:
    """``mkdocs build --strict`` of the site at ``root`` into ``site``."""
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1",
           "PYTHONPATH": os.pathsep.join([str(root / "src"), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict",  # not --quiet: it hides
         # the warnings --strict counts, so a broken link would pass
         "-f", str(root / "mkdocs.yml"), "-d", str(site)],
        cwd=root, env=env, capture_output=True, text=True, timeout=600, check=False,
    )


@needs_mkdocs
def test_the_docs_site_builds_strict(tmp_path: Path) -> None:
    done = _mkdocs_build(ROOT, tmp_path / "site")
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "site" / "index.html").is_file()
    assert (tmp_path / "site" / "filter-and-gym" / "index.html").is_file()


@needs_mkdocs
def test_a_broken_link_fails_the_strict_build(tmp_path: Path) -> None:
    """The check can fail: the same site with one link to a page that does not exist."""
    root = tmp_path / "copy"
    root.mkdir()
    shutil.copy(ROOT / "mkdocs.yml", root / "mkdocs.yml")
    shutil.copytree(DOCS, root / "docs")
    (root / "src").symlink_to(ROOT / "src", target_is_directory=True)
    index = root / "docs" / "index.md"
    index.write_text(index.read_text() + "\nSee [the missing page](no-such-page.md).\n")
    done = _mkdocs_build(root, tmp_path / "site")
    assert done.returncode != 0
    assert "no-such-page.md" in done.stdout + done.stderr
