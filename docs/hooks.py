"""mkdocs hook: fills the schema page's ``<!-- scenario-schema -->`` marker with the tables
generated from the pydantic models (``docs/gen_schema.py``)."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

_path = Path(__file__).with_name("gen_schema.py")
_spec = importlib.util.spec_from_file_location("gen_schema", _path)
assert _spec is not None and _spec.loader is not None
_gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_gen)

MARKER = "<!-- scenario-schema -->"


def on_page_markdown(markdown: str, **_: Any) -> str:
    """Replace the marker with the generated tables."""
    if MARKER in markdown:
        return markdown.replace(MARKER, _gen.markdown())
    return markdown
