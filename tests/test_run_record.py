"""``run.json``: the command line, its overrides, the git commit of the source tree and the
versions of the package's dependencies (issue 11)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

import quadcbf
from quadcbf.cli import main
from quadcbf.results.run_dir import dependency_versions
from quadcbf.results.run_dir import source_commit

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def record(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, object], list[str]]:
    out = tmp_path_factory.mktemp("rec") / "run"
    argv = ["run", "tuned", "--set", "duration=0.3", "--set",
            "controller.position.cbf.alpha=2.5", "--out", str(out)]
    assert main(argv) == 0
    return json.loads((out / "run.json").read_text()), argv


def test_argv_and_overrides(record: tuple[dict[str, object], list[str]]) -> None:
    rec, argv = record
    assert rec["argv"] == ["quadcbf", *argv]
    assert rec["overrides"] == ["duration=0.3", "controller.position.cbf.alpha=2.5"]


def _git(where: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(where), "-c", "user.name=t", "-c",
                           "user.email=t@t", *args], capture_output=True, text=True,
                          check=True).stdout.strip()


def test_git_commit_of_the_source_tree(record: tuple[dict[str, object], list[str]]) -> None:
    rec, _ = record
    package = Path(quadcbf.__file__).resolve().parent
    try:
        tracked = _git(package, "ls-files", "--", ".")
        head = _git(package, "rev-parse", "HEAD") if tracked else None
    except (OSError, subprocess.CalledProcessError):
        head = None
    assert rec["git_commit"] == head
    assert (rec["git_dirty"] is None) == (head is None)


@pytest.mark.skipif(shutil.which("git") is None, reason="needs the git program")
def test_source_commit_constructed_checkouts(tmp_path: Path) -> None:
    repo = tmp_path / "repo"
    (repo / "pkg").mkdir(parents=True)
    (repo / "pkg" / "a.py").write_text("x = 1\n")
    _git(repo, "init", "-q")
    assert source_commit(repo / "pkg") == {"git_commit": None, "git_dirty": None}  # untracked
    _git(repo, "add", "pkg/a.py")
    _git(repo, "commit", "-qm", "one")
    head = _git(repo, "rev-parse", "HEAD")
    assert re.fullmatch(r"[0-9a-f]{40}", head)
    assert source_commit(repo / "pkg") == {"git_commit": head, "git_dirty": False}
    (repo / "pkg" / "a.py").write_text("x = 2\n")
    assert source_commit(repo / "pkg") == {"git_commit": head, "git_dirty": True}
    # a package folder that is not a git checkout, and one that does not exist: fail soft
    (tmp_path / "plain").mkdir()
    assert source_commit(tmp_path / "plain") == {"git_commit": None, "git_dirty": None}
    assert source_commit(tmp_path / "gone") == {"git_commit": None, "git_dirty": None}


def test_dependency_versions(record: tuple[dict[str, object], list[str]]) -> None:
    rec, _ = record
    deps = rec["dependencies"]
    assert isinstance(deps, dict)
    core = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    names = [re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", d).group(0) for d in core]  # type: ignore[union-attr]
    for name in names:  # every requirement of the package, with its installed version
        assert deps[name] == metadata.version(name), name
    for name, version in deps.items():
        assert version == metadata.version(name)
    assert deps == dependency_versions()
    assert dependency_versions("no-such-distribution-xyz") == {}
