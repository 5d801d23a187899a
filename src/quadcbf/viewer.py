"""An interactive viewer of a run folder: one self-contained HTML file with a time slider.

``quadcbf view RUN_DIR`` writes ``RUN_DIR/view.html``: plain HTML, inline JavaScript and the
run's data as JSON (no server, no CDN, nothing downloaded; it opens from disk in any
browser). At the slider's time it draws the arena, the obstacles (discs and ellipses from
the run's ``scenario.yaml``, numbered, at their logged positions), the path flown so far
and the vehicle (its collision disc and its body, tilted by φ), and three time series with
a cursor: the clearance (the smallest true-geometry gap to any obstacle, m), the thrust u1
(N) and the moment u2 (N·m). Long logs are thinned to at most ``max_frames`` rows (every
k-th row, the last row kept); the file says so.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from quadcbf.results.atomic import atomic_write_text

VIEW_FILE = "view.html"
MAX_FRAMES = 4000
#: marks the embedded data in the page (``<script type="application/json" id=...>``)
DATA_ID = "quadcbf-run-data"


def _round(x: Any, digits: int = 6) -> list[Any]:
    """A JSON-ready list: floats rounded, non-finite values as ``null``."""
    arr = np.asarray(x, dtype=float)
    out = np.round(arr, digits).tolist()
    if np.all(np.isfinite(arr)):
        return list(out)

    def clean(v: Any) -> Any:
        if isinstance(v, list):
            return [clean(w) for w in v]
        return v if math.isfinite(v) else None

    return list(clean(out))


def _shape(geometry: Any) -> dict[str, Any]:
    from quadcbf.world.obstacles import Disc

    if isinstance(geometry, Disc):
        return {"kind": "disc", "radius": float(geometry.radius)}
    a, b = geometry.semi_axes
    return {"kind": "ellipse", "semi_axes": [float(a), float(b)], "angle": float(geometry.angle)}


def view_data(run_dir: Path, max_frames: int = MAX_FRAMES) -> dict[str, Any]:
    """The data the page shows, read from a run folder (JSON-ready)."""
    from quadcbf.results.run_dir import read_run
    from quadcbf.scenarios.loader import validate
    from quadcbf.world.geometry import gaps

    log, metrics, raw = read_run(run_dir)
    scenario = validate(raw)
    n = len(log)
    if n == 0:
        from quadcbf.errors import QuadcbfError

        raise QuadcbfError(f"view: '{run_dir}' has an empty step log")
    stride = max(1, math.ceil(n / max(2, max_frames)))
    rows = np.arange(0, n, stride)
    if rows[-1] != n - 1:
        rows = np.append(rows, n - 1)
    geometries = [o.geometry() for o in scenario.obstacles]
    radius = float(scenario.vehicle.collision_radius)
    oy = np.asarray(log["obs_y"], dtype=float)[rows]
    oz = np.asarray(log["obs_z"], dtype=float)[rows]
    y, z = np.asarray(log["y"], dtype=float)[rows], np.asarray(log["z"], dtype=float)[rows]
    if geometries:
        seen = np.isfinite(oy) & np.isfinite(oz)
        g = gaps(geometries, np.nan_to_num(oy, nan=1e9), np.nan_to_num(oz, nan=1e9), y, z, radius)
        g[~seen] = np.nan
        with np.errstate(all="ignore"):
            clearance = np.where(np.all(np.isnan(g), axis=1), np.nan, np.nanmin(
                np.where(np.isnan(g), np.inf, g), axis=1))
    else:
        clearance = np.full(len(rows), np.nan)
    a = scenario.arena
    return {
        "name": scenario.name,
        "description": scenario.description or "",
        "run": str(run_dir),
        "outcome": str(metrics.get("outcome") or ""),
        "collided_with": str(metrics.get("collided_with") or ""),
        "arena": [a.y_min, a.y_max, a.z_min, a.z_max],
        "start": list(scenario.start),
        "goal": list(scenario.goal),
        "vehicle_radius": radius,
        "obstacles": [{"name": o.name or f"obs {j}", **_shape(geo)}
                      for j, (o, geo) in enumerate(zip(scenario.obstacles, geometries,
                                                       strict=True))],
        "rows_in_log": n,
        "stride": int(stride),
        "t": _round(np.asarray(log["t"], dtype=float)[rows]),
        "y": _round(y),
        "z": _round(z),
        "phi": _round(np.asarray(log["phi"], dtype=float)[rows]),
        "u1": _round(np.asarray(log["u1"], dtype=float)[rows]),
        "u2": _round(np.asarray(log["u2"], dtype=float)[rows]),
        "clearance": _round(clearance),
        "obs_y": _round(oy),
        "obs_z": _round(oz),
    }


def embed_json(data: dict[str, Any]) -> str:
    """``data`` as JSON that is safe inside a ``<script>`` element (no ``</``, no ``<!--``,
    no U+2028/9); ``json.loads`` of it gives ``data`` back."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return (text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
            .replace("\u2028", "\\u2028").replace("\u2029", "\\u2029"))


def _escape(text: str) -> str:
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace('"', "&quot;"))


SCRIPT = r"""
"use strict";
(function () {
  const D = JSON.parse(document.getElementById("quadcbf-run-data").textContent);
  const N = D.t.length;
  const slider = document.getElementById("slider");
  const label = document.getElementById("time");
  const play = document.getElementById("play");
  slider.max = String(N - 1);
  const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
    "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#393b79", "#637939", "#8c6d31",
    "#843c39", "#7b4173", "#3182bd", "#e6550d", "#31a354", "#756bb1", "#636363"];

  function finite(v) { return v !== null && Number.isFinite(v); }

  function fit(canvas) {
    const ratio = window.devicePixelRatio || 1;
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.round(w * ratio) || canvas.height !== Math.round(h * ratio)) {
      canvas.width = Math.round(w * ratio);
      canvas.height = Math.round(h * ratio);
    }
    const ctx = canvas.getContext("2d");
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    return [ctx, w, h];
  }

  function drawWorld(k) {
    const canvas = document.getElementById("world");
    const [ctx, w, h] = fit(canvas);
    ctx.clearRect(0, 0, w, h);
    const [y0, y1, z0, z1] = D.arena;
    const pad = 20;
    const s = Math.min((w - 2 * pad) / (y1 - y0), (h - 2 * pad) / (z1 - z0));
    const ox = pad + ((w - 2 * pad) - s * (y1 - y0)) / 2;
    const oy = pad + ((h - 2 * pad) - s * (z1 - z0)) / 2;
    const X = (y) => ox + (y - y0) * s;
    const Y = (z) => oy + (z1 - z) * s;
    function path(last) {
      ctx.beginPath();
      ctx.moveTo(X(D.y[0]), Y(D.z[0]));
      for (let i = 1; i <= last; i++) { ctx.lineTo(X(D.y[i]), Y(D.z[i])); }
      ctx.stroke();
    }
    ctx.strokeStyle = "#333"; ctx.lineWidth = 1.5;
    ctx.strokeRect(X(y0), Y(z1), s * (y1 - y0), s * (z1 - z0));
    // the path: all of it faint, flown so far solid
    ctx.lineWidth = 1; ctx.strokeStyle = "#bbb";
    path(N - 1);
    ctx.lineWidth = 2; ctx.strokeStyle = "#1f4e9c";
    path(k);
    // start and goal
    ctx.fillStyle = "#2a2"; ctx.beginPath();
    ctx.arc(X(D.start[0]), Y(D.start[1]), 4, 0, 2 * Math.PI); ctx.fill();
    ctx.strokeStyle = "#d22"; ctx.lineWidth = 2;
    const gx = X(D.goal[0]), gy = Y(D.goal[1]);
    ctx.beginPath(); ctx.moveTo(gx - 6, gy - 6); ctx.lineTo(gx + 6, gy + 6);
    ctx.moveTo(gx - 6, gy + 6); ctx.lineTo(gx + 6, gy - 6); ctx.stroke();
    // obstacles at time k
    D.obstacles.forEach(function (o, j) {
      const cy = D.obs_y[k][j], cz = D.obs_z[k][j];
      if (!finite(cy) || !finite(cz)) { return; }
      const c = COLORS[j % COLORS.length];
      ctx.beginPath();
      if (o.kind === "disc") {
        ctx.arc(X(cy), Y(cz), o.radius * s, 0, 2 * Math.PI);
      } else {
        // canvas y grows downwards: the counter-clockwise world angle turns clockwise here
        ctx.ellipse(X(cy), Y(cz), o.semi_axes[0] * s, o.semi_axes[1] * s, -o.angle, 0, 2 * Math.PI);
      }
      ctx.fillStyle = c + "55"; ctx.fill(); ctx.strokeStyle = c; ctx.lineWidth = 1.5; ctx.stroke();
      ctx.fillStyle = "#000"; ctx.font = "11px sans-serif";
      ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(String(j), X(cy), Y(cz));
    });
    // the vehicle: collision disc and body (perpendicular to the thrust (-sin φ, cos φ))
    const vy = D.y[k], vz = D.z[k], phi = D.phi[k];
    const r = D.vehicle_radius;
    ctx.beginPath(); ctx.arc(X(vy), Y(vz), r * s, 0, 2 * Math.PI);
    ctx.strokeStyle = "#1f4e9c"; ctx.lineWidth = 1; ctx.setLineDash([3, 3]);
    ctx.stroke(); ctx.setLineDash([]);
    const by = Math.cos(phi) * r, bz = Math.sin(phi) * r;
    ctx.beginPath(); ctx.moveTo(X(vy - by), Y(vz - bz)); ctx.lineTo(X(vy + by), Y(vz + bz));
    ctx.strokeStyle = "#111"; ctx.lineWidth = 3; ctx.stroke();
    const ty = -Math.sin(phi) * r * 0.8, tz = Math.cos(phi) * r * 0.8;
    ctx.beginPath(); ctx.moveTo(X(vy), Y(vz)); ctx.lineTo(X(vy + ty), Y(vz + tz));
    ctx.strokeStyle = "#d62728"; ctx.lineWidth = 2; ctx.stroke();
  }

  function drawSeries(id, key, title, k, zero) {
    const canvas = document.getElementById(id);
    const [ctx, w, h] = fit(canvas);
    ctx.clearRect(0, 0, w, h);
    const v = D[key];
    let lo = Infinity, hi = -Infinity;
    for (let i = 0; i < N; i++) {
      if (finite(v[i])) { lo = Math.min(lo, v[i]); hi = Math.max(hi, v[i]); }
    }
    const left = 56, right = 10, top = 18, bottom = 20;
    ctx.fillStyle = "#000"; ctx.font = "12px sans-serif";
    ctx.textAlign = "left"; ctx.textBaseline = "top";
    const now = finite(v[k]) ? v[k].toPrecision(4) : "-";
    ctx.fillText(title + " = " + now, left, 2);
    if (!(lo <= hi)) { return; }
    if (zero) { lo = Math.min(lo, 0); hi = Math.max(hi, 0); }
    if (hi - lo < 1e-12) { hi = lo + 1; }
    const t0 = D.t[0], t1 = Math.max(D.t[N - 1], t0 + 1e-9);
    const X = (t) => left + (t - t0) / (t1 - t0) * (w - left - right);
    const Y = (x) => top + (hi - x) / (hi - lo) * (h - top - bottom);
    ctx.strokeStyle = "#999"; ctx.lineWidth = 1;
    ctx.strokeRect(left, top, w - left - right, h - top - bottom);
    ctx.fillStyle = "#444"; ctx.font = "10px sans-serif";
    ctx.textAlign = "right"; ctx.textBaseline = "middle";
    ctx.fillText(hi.toPrecision(3), left - 4, top);
    ctx.fillText(lo.toPrecision(3), left - 4, h - bottom);
    ctx.textAlign = "center"; ctx.textBaseline = "top";
    ctx.fillText(t0.toFixed(1) + " s", left, h - bottom + 3);
    ctx.fillText(t1.toFixed(1) + " s", w - right, h - bottom + 3);
    if (zero && lo < 0 && hi > 0) {
      ctx.strokeStyle = "#d62728"; ctx.setLineDash([4, 3]); ctx.beginPath();
      ctx.moveTo(left, Y(0)); ctx.lineTo(w - right, Y(0)); ctx.stroke(); ctx.setLineDash([]);
    }
    ctx.strokeStyle = "#1f4e9c"; ctx.lineWidth = 1.2; ctx.beginPath();
    let pen = false;
    for (let i = 0; i < N; i++) {
      if (!finite(v[i])) { pen = false; continue; }
      pen ? ctx.lineTo(X(D.t[i]), Y(v[i])) : ctx.moveTo(X(D.t[i]), Y(v[i]));
      pen = true;
    }
    ctx.stroke();
    ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.beginPath();
    ctx.moveTo(X(D.t[k]), top); ctx.lineTo(X(D.t[k]), h - bottom); ctx.stroke();
  }

  function draw() {
    const k = Math.max(0, Math.min(N - 1, parseInt(slider.value, 10) || 0));
    label.textContent = "t = " + D.t[k].toFixed(3) + " s (row " + Math.min(k * D.stride,
      D.rows_in_log - 1) + " of " + D.rows_in_log + ")";
    drawWorld(k);
    drawSeries("clearance", "clearance", "clearance [m]", k, true);
    drawSeries("u1", "u1", "u1 [N]", k, false);
    drawSeries("u2", "u2", "u2 [N m]", k, false);
  }

  let timer = null;
  play.addEventListener("click", function () {
    if (timer !== null) { clearInterval(timer); timer = null; play.textContent = "play"; return; }
    if (parseInt(slider.value, 10) >= N - 1) { slider.value = "0"; }
    const dt = N > 1 ? (D.t[N - 1] - D.t[0]) / (N - 1) : 0.05;
    const frame = 40, step = Math.max(1, Math.round(frame / 1000 / Math.max(dt, 1e-6)));
    play.textContent = "pause";
    timer = setInterval(function () {
      const k = Math.min(N - 1, parseInt(slider.value, 10) + step);
      slider.value = String(k); draw();
      if (k >= N - 1) { clearInterval(timer); timer = null; play.textContent = "play"; }
    }, frame);
  });
  slider.addEventListener("input", draw);
  window.addEventListener("resize", draw);
  draw();
})();
"""


def page(data: dict[str, Any]) -> str:
    """The HTML page of ``data`` (:func:`view_data`)."""
    title = _escape(f"quadcbf: {data['name']}")
    note = (f"every {data['stride']}-th of {data['rows_in_log']} log rows shown"
            if data["stride"] > 1 else f"all {data['rows_in_log']} log rows")
    outcome = data["outcome"] + (f" ({data['collided_with']})" if data["collided_with"] else "")
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 12px; }}
#layout {{ display: flex; flex-wrap: wrap; gap: 12px; }}
#world {{ width: 560px; height: 560px; border: 1px solid #ccc; }}
#series canvas {{ display: block; width: 520px; height: 170px; margin-bottom: 8px; }}
#controls {{ margin: 8px 0; display: flex; align-items: center; gap: 10px; }}
#slider {{ width: 720px; }}
.meta {{ color: #555; font-size: 13px; }}
</style>
</head>
<body>
<h2>{title}</h2>
<div class="meta">{_escape(data['description'])}</div>
<div class="meta">run <code>{_escape(data['run'])}</code>; outcome <b>{_escape(outcome)}</b>;
{_escape(note)}; {len(data['obstacles'])} obstacles (numbered as in the scenario)</div>
<div id="controls">
<button id="play" type="button">play</button>
<input id="slider" type="range" min="0" max="0" step="1" value="0">
<span id="time"></span>
</div>
<div id="layout">
<canvas id="world"></canvas>
<div id="series">
<canvas id="clearance"></canvas>
<canvas id="u1"></canvas>
<canvas id="u2"></canvas>
</div>
</div>
<script type="application/json" id="{DATA_ID}">{embed_json(data)}</script>
<script>{SCRIPT}</script>
</body>
</html>
"""


def write_view(run_dir: str | Path, out: str | Path | None = None,
               max_frames: int = MAX_FRAMES) -> Path:
    """Write the viewer page of a run folder (atomically: a reader never sees half a
    page); returns its path (default ``RUN_DIR/view.html``)."""
    folder = Path(run_dir)
    path = Path(out) if out is not None else folder / VIEW_FILE
    atomic_write_text(path, page(view_data(folder, max_frames)))
    return path


def read_embedded(html: str) -> dict[str, Any]:
    """The data embedded in a page written by :func:`page`."""
    head = f'<script type="application/json" id="{DATA_ID}">'
    start = html.index(head) + len(head)
    data: dict[str, Any] = json.loads(html[start: html.index("</script>", start)])
    return data
