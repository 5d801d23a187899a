"""``quadcbf view``: one self-contained HTML page of a run, written atomically, holding the
run's data as JSON that round-trips, with a script that parses (and runs on a stub DOM)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from quadcbf import viewer
from quadcbf.cli import main

SCENARIO = """
name: view-test
description: "a disc and two ellipses, one moving"
start: [1.0, 1.0]
goal: [9.0, 9.0]
duration: 2.0
obstacles:
  - radius: 0.5
    position: [3.0, 3.4]
    name: disc
  - shape: {kind: ellipse, semi_axes: [1.2, 0.3], angle: -0.785}
    position: [5.0, 5.6]
    name: bar
  - shape: {kind: ellipse, semi_axes: [0.5, 0.25], angle: 0.3}
    motion: {kind: constant_velocity, position: [4.0, 2.0], velocity: [-0.5, 0.2]}
    name: "</script><b>mover</b>"
"""

NODE = shutil.which("node")

DOM_STUB = r"""
const fs = require("fs");
const html = fs.readFileSync(process.argv[2], "utf8");
const head = '<script type="application/json" id="quadcbf-run-data">';
const data = html.split(head)[1].split("</script>")[0];
const script = html.match(/<script>([\s\S]*?)<\/script>/)[1];
const calls = {};
const ctx = new Proxy({}, {
  get(target, name) {
    if (name in target) { return target[name]; }
    return function () { calls[name] = (calls[name] || 0) + 1; };
  },
  set(target, name, value) { target[name] = value; return true; },
});
const listeners = {};
function element(id) {
  return {
    id, value: "0", max: "0", textContent: id === "quadcbf-run-data" ? data : "",
    clientWidth: 500, clientHeight: 300, width: 0, height: 0,
    getContext() { return ctx; },
    addEventListener(kind, f) { listeners[id + ":" + kind] = f; },
  };
}
const elements = {};
global.document = { getElementById(id) { return elements[id] || (elements[id] = element(id)); } };
global.window = { devicePixelRatio: 1, addEventListener() {} };
global.setInterval = () => 1; global.clearInterval = () => {};
eval(script);
const slider = elements["slider"];
const last = parseInt(slider.max, 10);
slider.value = String(Math.floor(last / 2));
listeners["slider:input"]();
slider.value = slider.max;
listeners["slider:input"]();
process.stdout.write(JSON.stringify({max: last, label: elements["time"].textContent,
  arcs: calls.arc || 0, ellipses: calls.ellipse || 0, lines: calls.lineTo || 0}));
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("view")
    (base / "s.yaml").write_text(SCENARIO)
    out = base / "run"
    assert main(["run", str(base / "s.yaml"), "--out", str(out)]) == 0
    return out


def test_page_written_atomically_with_the_data(run_dir: Path, tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    from quadcbf.results import atomic
    from quadcbf.results.log import RunLog

    calls: list[Path] = []

    def spy(path: Path, text: str) -> None:
        calls.append(Path(path))
        atomic.atomic_write_text(path, text)

    monkeypatch.setattr(viewer, "atomic_write_text", spy)
    out = tmp_path / "v.html"
    assert viewer.write_view(run_dir, out) == out
    assert calls == [out]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.html"]  # no temporaries left
    html = out.read_text()
    data = viewer.read_embedded(html)
    # the embedded JSON round-trips to what view_data gives
    assert data == json.loads(json.dumps(viewer.view_data(run_dir)))
    log = RunLog.load(run_dir / "log.npz")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert data["stride"] == 1 and len(data["t"]) == len(log)
    np.testing.assert_allclose(data["t"], log["t"], atol=1e-6)
    np.testing.assert_allclose(data["u1"], log["u1"], atol=1e-6)
    np.testing.assert_allclose(data["u2"], log["u2"], atol=1e-6)
    np.testing.assert_allclose(np.array(data["obs_y"]), log["obs_y"], atol=1e-6)
    # the clearance shown is the one the metrics measured
    assert min(data["clearance"]) == pytest.approx(metrics["min_clearance_m"], abs=1e-5)
    scenario = yaml.safe_load((run_dir / "scenario.yaml").read_text())
    kinds = [o["kind"] for o in data["obstacles"]]
    assert kinds == ["disc", "ellipse", "ellipse"] and len(scenario["obstacles"]) == 3
    assert data["obstacles"][0]["radius"] == 0.5
    assert data["obstacles"][1]["semi_axes"] == [1.2, 0.3]
    assert data["obstacles"][1]["angle"] == pytest.approx(-0.785)
    # self-contained: no external resources; a name with markup does not end the script
    assert "http://" not in html and "https://" not in html and "src=" not in html
    assert html.count("</script>") == 2
    assert data["obstacles"][2]["name"] == "</script><b>mover</b>"


def test_thinned_log_keeps_first_and_last_rows(run_dir: Path) -> None:
    full = viewer.view_data(run_dir)
    thin = viewer.view_data(run_dir, max_frames=50)
    assert thin["stride"] > 1 and len(thin["t"]) <= 51
    assert thin["t"][0] == full["t"][0] and thin["t"][-1] == full["t"][-1]
    assert thin["y"][1] == full["y"][thin["stride"]]


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_script_parses_and_runs_on_a_stub_dom(run_dir: Path, tmp_path: Path) -> None:
    assert main(["view", str(run_dir), "--out", str(tmp_path / "v.html"),
                 "--max-frames", "300"]) == 0
    html = (tmp_path / "v.html").read_text()
    script = html.split("<script>")[1].split("</script>")[0]
    (tmp_path / "v.js").write_text(script)
    subprocess.run([str(NODE), "--check", str(tmp_path / "v.js")], check=True, timeout=60)
    (tmp_path / "stub.js").write_text(DOM_STUB)
    done = subprocess.run([str(NODE), str(tmp_path / "stub.js"), str(tmp_path / "v.html")],
                          check=True, timeout=60, capture_output=True, text=True)
    result: dict[str, Any] = json.loads(done.stdout)
    data = viewer.read_embedded(html)
    assert result["max"] == len(data["t"]) - 1
    assert result["label"].startswith(f"t = {data['t'][-1]:.3f} s")
    assert result["ellipses"] >= 2 * 2  # two ellipses drawn at each of two times
    assert result["arcs"] >= 2 and result["lines"] > len(data["t"])


def test_broken_script_fails_node_check(tmp_path: Path) -> None:
    if NODE is None:
        pytest.skip("node is not installed")
    (tmp_path / "bad.js").write_text(viewer.SCRIPT.replace("function draw()", "function draw("))
    done = subprocess.run([str(NODE), "--check", str(tmp_path / "bad.js")], timeout=60,
                          capture_output=True)
    assert done.returncode != 0


def test_view_of_a_folder_that_is_not_a_run(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["view", str(tmp_path)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
