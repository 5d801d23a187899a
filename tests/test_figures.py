"""The figures package draws a hand-made log: files are valid images, artists hold the data."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from matplotlib.patches import Ellipse
from matplotlib.patches import FancyArrowPatch
from matplotlib.patches import Patch
from matplotlib.patches import Polygon
from PIL import Image

import quadcbf.figures as figures_pkg
import quadcbf.figures.animation as animation_mod
from quadcbf.cli import _scene
from quadcbf.cli import main
from quadcbf.errors import QuadcbfError
from quadcbf.figures import OBSTACLE_COLORS
from quadcbf.figures import Scene
from quadcbf.figures import animate
from quadcbf.figures import certificates_figure
from quadcbf.figures import clearances
from quadcbf.figures import compare_figure
from quadcbf.figures import controls_figure
from quadcbf.figures import frame_indices
from quadcbf.figures import hocbf_condition
from quadcbf.figures import overlay_figure
from quadcbf.figures import paper_figure
from quadcbf.figures import playback
from quadcbf.figures import safety_figure
from quadcbf.figures import safety_outline
from quadcbf.figures import save_all
from quadcbf.figures import states_figure
from quadcbf.figures import trajectory_figure
from quadcbf.results.log import RunLog
from quadcbf.runner import RunResult
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import validate
from quadcbf.world.geometry import shape_gap
from quadcbf.world.obstacles import Ellipse as EllipseShape

RADII = (0.7, 0.5)
SAFETY = (0.9, 0.7)
VEHICLE_R = 0.1


def synthetic_log(rows: int = 300, dt: float = 0.02) -> RunLog:
    """A flight from (1, 1) to (9, 9) past a static obstacle and a moving one."""
    log = RunLog(rows + 10, n_obstacles=2)  # spare capacity: only `length` rows count
    c = log.columns
    t = np.arange(rows) * dt
    s = t / t[-1]
    y = 1.0 + 8.0 * s
    z = 1.0 + 8.0 * s + 1.5 * np.sin(np.pi * s)
    c["t"][:rows] = t
    c["y"][:rows], c["z"][:rows] = y, z
    c["vy"][:rows], c["vz"][:rows] = np.gradient(y, t), np.gradient(z, t)
    c["phi"][:rows] = 0.2 * np.sin(2 * np.pi * s)
    c["phi_d"][:rows] = 0.22 * np.sin(2 * np.pi * s + 0.05)
    c["omega"][:rows] = np.gradient(c["phi"][:rows], t)
    c["u1"][:rows] = 2.94 + 0.3 * np.cos(3 * np.pi * s)
    c["u1d"][:rows] = c["u1"][:rows] + 0.02
    c["u2"][:rows] = 1e-4 * np.sin(6 * np.pi * s)
    c["u2"][:5] = [-2e-3, -1.5e-3, -1e-3, -5e-4, -2e-4]  # a start-up transient
    c["saturated"][:rows] = (s > 0.4) & (s < 0.45)
    c["V_p"][:rows] = 10.0 * np.exp(-3 * s) + 1e-6
    c["V_o"][:rows] = 1e-3 * (1 + np.sin(5 * np.pi * s) ** 2)
    c["V_o"][0] = 0.0  # a converged value: must not break the log scale
    c["h_tilt"][:rows] = np.radians(45) ** 2 - c["phi"][:rows] ** 2
    c["delta_p_cbf"][:rows] = np.where((s > 0.6) & (s < 0.62), 0.1, 0.0)
    obs_y = np.column_stack([np.full(rows, 5.0), 8.0 - 0.5 * t])
    obs_z = np.column_stack([np.full(rows, 5.0), 2.0 + 0.3 * t])
    c["obs_y"][:rows], c["obs_z"][:rows] = obs_y, obs_z
    d2 = (y[:, None] - obs_y) ** 2 + (z[:, None] - obs_z) ** 2
    c["h_obstacle"][:rows] = d2 - np.asarray(SAFETY) ** 2
    c["h_wall"][:rows] = np.column_stack([y, 10 - y, z, 10 - z]) - VEHICLE_R - 0.05
    log.length = rows
    return log


def synthetic_scene() -> Scene:
    return Scene(
        arena=(0.0, 10.0, 0.0, 10.0),
        start=(1.0, 1.0),
        goal=(9.0, 9.0),
        obstacle_radii=RADII,
        safety_radii=SAFETY,
        vehicle_radius=VEHICLE_R,
        reference_path=np.array([[1.0, 1.0], [9.0, 9.0]]),
        title="synthetic flight",
    )


LONG_TITLE = (
    "a deliberately long scenario title: " + "obstacles crossing the planned path " * 6
).strip()

ELLIPSE_SCENARIO = {
    "name": "ellipses",
    "description": "static and moving rotated ellipses beside a disc",
    "start": [1.0, 1.0],
    "goal": [9.0, 9.0],
    "duration": 20.0,
    "obstacles": [
        {"shape": {"kind": "ellipse", "semi_axes": [1.2, 0.4], "angle": 0.6},
         "position": [3.5, 3.0], "name": "wing"},
        {"shape": {"kind": "ellipse", "semi_axes": [0.8, 0.3], "angle": -0.4},
         "motion": {"kind": "constant_velocity", "position": [6.5, 6.0],
                    "velocity": [-0.3, 0.2], "t0": 4.0}},
        {"radius": 0.5, "position": [6.5, 3.5]},
    ],
}


def fly(scenario: str | dict, overrides: list[str] | None = None) -> tuple[RunResult, Scene]:
    """A flight of the reactive controller on the compiled engine and the scene the CLI
    would draw it with."""
    reactive = {"planner": {"kind": "none"}}
    s = (validate({**scenario, **reactive}) if isinstance(scenario, dict)
         else load_scenario(scenario, ["planner.kind=none", *(overrides or [])]))
    result = run(s, engine="compiled")
    return result, _scene(result.scenario.model_dump(mode="json"), result.metrics)


@pytest.fixture(scope="module")
def log() -> RunLog:
    return synthetic_log()


@pytest.fixture(scope="module")
def scene() -> Scene:
    return synthetic_scene()


@pytest.fixture(scope="module")
def disc_run() -> tuple[RunResult, Scene]:
    return fly("crossing")


@pytest.fixture(scope="module")
def ti_run() -> tuple[RunResult, Scene]:
    return fly("crossing", ["controller.position.obstacle_barrier=time_invariant"])


@pytest.fixture(scope="module")
def ellipse_run() -> tuple[RunResult, Scene]:
    return fly(ELLIPSE_SCENARIO)


@pytest.fixture(scope="module")
def collision_run() -> tuple[RunResult, Scene]:
    return fly("lenient", ["controller.position.obstacle_barrier=none"])


@pytest.fixture(scope="module")
def crowd_run() -> tuple[RunResult, Scene]:
    return fly("dynamic15")


ALL_FIGURES = (trajectory_figure, states_figure, controls_figure, certificates_figure,
               safety_figure, paper_figure)


def _render(fig: Figure) -> None:
    fig.canvas.draw()


def _gid(fig: Figure, gid: str) -> list:
    return [a for a in fig.findobj() if a.get_gid() == gid]


# --------------------------------------------------------------------------- files


def test_save_all_writes_valid_pngs(log: RunLog, scene: Scene, tmp_path: Path) -> None:
    paths = save_all(log, scene, tmp_path / "figs")
    names = ["trajectory.png", "states.png", "controls.png", "certificates.png", "safety.png",
             "summary.png"]
    assert [p.name for p in paths] == names
    for p in paths:
        assert p.is_file() and p.stat().st_size > 0
        with Image.open(p) as im:
            im.verify()
        with Image.open(p) as im:
            assert im.format == "PNG"
            assert im.size[0] > 200 and im.size[1] > 200
    assert not [p for p in (tmp_path / "figs").iterdir() if ".tmp-" in p.name]


@pytest.mark.parametrize("which", ["disc_run", "ellipse_run", "collision_run", "crowd_run"])
def test_every_figure_renders_for_real_flights(
    which: str, request: pytest.FixtureRequest, tmp_path: Path
) -> None:
    result, sc = request.getfixturevalue(which)
    paths = save_all(result.log, sc, tmp_path / which)
    assert len(paths) == 6 and all(p.stat().st_size > 10_000 for p in paths)


# --------------------------------------------------------------------------- trajectory


def test_trajectory_figure_draws_obstacles_and_the_logged_path(log: RunLog, scene: Scene) -> None:
    fig = trajectory_figure(log, scene, color_by_time=False)
    ax = fig.axes[0]
    circles = [p for p in ax.patches if isinstance(p, Circle)]
    final = [c for c in circles if str(c.get_gid()).startswith("obstacle-final")]
    assert len(final) == 1  # only obstacle 1 moves
    gaps = clearances(log, scene)
    for j in range(scene.n_obstacles):
        disc = next(c for c in circles if c.get_gid() == f"obstacle-{j}")
        ring = next(c for c in circles if c.get_gid() == f"safety-{j}")
        k = int(np.argmin(gaps[:, j])) if j == 1 else 0  # static: where it is
        expected = (log["obs_y"][k, j], log["obs_z"][k, j])
        np.testing.assert_allclose(disc.center, expected)
        np.testing.assert_allclose(ring.center, expected)
        assert disc.radius == pytest.approx(RADII[j])
        assert ring.radius == pytest.approx(SAFETY[j])
        assert ring.get_linestyle() == "--"
        (label,) = _gid(fig, f"label-{j}")
        assert label.get_text() == str(j)
        np.testing.assert_allclose(label.get_position(), expected)
    np.testing.assert_allclose(final[0].center, (log["obs_y"][-1, 1], log["obs_z"][-1, 1]))
    (path,) = [ln for ln in ax.lines if ln.get_gid() == "vehicle-path"]
    np.testing.assert_array_equal(path.get_xdata(), log["y"])
    np.testing.assert_array_equal(path.get_ydata(), log["z"])
    assert ax.get_aspect() == 1.0
    assert ax.get_xlabel() == "y [m]" and ax.get_ylabel() == "z [m]"


def test_moving_obstacles_get_arrows_and_time_ticks(log: RunLog, scene: Scene) -> None:
    fig = trajectory_figure(log, scene)
    arrows = [a for a in _gid(fig, "obstacle-arrow-1") if isinstance(a, FancyArrowPatch)]
    assert len(arrows) == 2
    # the arrows point the way obstacle 1 moves (-y, +z)
    for a in arrows:
        (y0, z0), (y1, z1) = a._posA_posB  # type: ignore[attr-defined]
        assert y1 < y0 and z1 > z0
    (ticks,) = _gid(fig, "obstacle-ticks-1")
    (vticks,) = _gid(fig, "vehicle-ticks")
    assert len(ticks.get_xdata()) == len(vticks.get_xdata()) >= 3
    assert not _gid(fig, "obstacle-arrow-0") and not _gid(fig, "obstacle-ticks-0")


def test_trajectory_coloured_by_time_holds_the_logged_path(log: RunLog, scene: Scene) -> None:
    fig = trajectory_figure(log, scene, color_by_time=True)
    ax = fig.axes[0]
    (lc,) = [c for c in ax.collections if c.get_gid() == "vehicle-path"]
    assert isinstance(lc, LineCollection)
    segs = lc.get_segments()
    pts = np.vstack([segs[0][:1], *[s[1:] for s in segs]])
    np.testing.assert_allclose(pts[:, 0], log["y"])
    np.testing.assert_allclose(pts[:, 1], log["z"])
    assert len(fig.axes) == 2  # the trajectory and its time colorbar
    _render(fig)
    legend = ax.get_legend()
    # the path's key is drawn in the path's own colormap, not in a stand-in colour
    keys = [c for c in legend.findobj(LineCollection)]
    assert keys and all(k.get_cmap().name == lc.get_cmap().name for k in keys)


def test_legend_swatches_match_the_drawn_artists(log: RunLog, scene: Scene) -> None:
    fig = trajectory_figure(log, scene, color_by_time=False)
    ax = fig.axes[0]
    legend = ax.get_legend()
    by_label = dict(zip([t.get_text() for t in legend.get_texts()], legend.legend_handles,
                        strict=True))
    (path,) = [ln for ln in ax.lines if ln.get_gid() == "vehicle-path"]
    assert to_rgba(by_label["vehicle path"].get_color()) == to_rgba(path.get_color())
    for j in range(scene.n_obstacles):
        (body,) = _gid(fig, f"obstacle-{j}")
        key = next(h for lab, h in by_label.items() if lab.startswith(f"obs {j}"))
        assert isinstance(key, Patch)
        np.testing.assert_allclose(key.get_facecolor(), body.get_facecolor())
        assert key.get_alpha() == body.get_alpha()
    (final,) = _gid(fig, "obstacle-final-1")
    np.testing.assert_allclose(by_label["obstacle (end)"].get_facecolor(), final.get_facecolor())


def test_obstacle_end_is_listed_only_when_on_the_plot(
    disc_run: tuple[RunResult, Scene],
) -> None:
    result, sc = disc_run  # crossing: the obstacle ends far below the arena
    fig = trajectory_figure(result.log, sc)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "obstacle (end)" not in labels
    assert any(lab.startswith("obs 0") for lab in labels)


def test_ellipses_are_drawn_with_their_axes_angle_and_offset_outline(
    ellipse_run: tuple[RunResult, Scene],
) -> None:
    result, sc = ellipse_run
    assert result.metrics["outcome"] == "goal_reached"
    fig = trajectory_figure(result.log, sc)
    for j, shape in enumerate(sc.obstacle_shapes):
        (body,) = _gid(fig, f"obstacle-{j}")
        (ring,) = _gid(fig, f"safety-{j}")
        if isinstance(shape, EllipseShape):
            a, b = shape.semi_axes
            assert isinstance(body, Ellipse)
            assert (body.width, body.height) == pytest.approx((2 * a, 2 * b))
            assert body.angle == pytest.approx(np.degrees(shape.angle))
            assert isinstance(ring, Polygon)
            # every outline point lies the inflation away from the true ellipse
            pts = ring.get_xy()
            centre = tuple(body.center)
            dist = [shape_gap(shape, centre, (float(p[0]), float(p[1]))) for p in pts]
            np.testing.assert_allclose(dist, sc.inflation(j), atol=1e-6)
        else:
            assert isinstance(body, Circle) and isinstance(ring, Circle)
    # the moving ellipse is drawn where it came closest (true geometry) and has a path
    gaps = clearances(result.log, sc)
    k = int(np.nanargmin(gaps[:, 1]))
    (moving,) = _gid(fig, "obstacle-1")
    np.testing.assert_allclose(moving.center, (result.log["obs_y"][k, 1],
                                               result.log["obs_z"][k, 1]))
    assert _gid(fig, "obstacle-path-1") and _gid(fig, "obstacle-arrow-1")
    assert not _gid(fig, "obstacle-path-0")


def test_safety_outline_of_a_disc_is_its_inflated_circle() -> None:
    from quadcbf.world.obstacles import Disc

    pts = safety_outline(Disc(0.5), (1.0, 2.0), 0.2)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 1.0, pts[:, 1] - 2.0), 0.7)


def test_clearance_panel_reads_true_geometry(ellipse_run: tuple[RunResult, Scene]) -> None:
    result, sc = ellipse_run
    fig = safety_figure(result.log, sc)
    gaps = clearances(result.log, sc)
    assert float(np.nanmin(gaps)) == pytest.approx(result.metrics["min_clearance_m"])
    lines = [ln for ln in fig.axes[0].lines if str(ln.get_label()).startswith(("obs", "0:"))]
    assert len(lines) == sc.n_obstacles
    for j, ln in enumerate(lines):
        np.testing.assert_allclose(np.asarray(ln.get_ydata()), gaps[:, j])


def test_collision_is_marked_at_the_logged_position(
    collision_run: tuple[RunResult, Scene],
) -> None:
    result, sc = collision_run
    assert result.metrics["outcome"] == "collision"
    log = result.log
    fig = trajectory_figure(log, sc)
    (marker,) = _gid(fig, "collision")
    np.testing.assert_allclose([marker.get_xdata()[0], marker.get_ydata()[0]],
                               [log["y"][-1], log["z"][-1]])
    (disc,) = _gid(fig, "collision-disc")
    assert disc.radius == pytest.approx(sc.vehicle_radius)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("collision with obstacle 0" in lab and f"{log['t'][-1]:.2f}" in lab
               for lab in labels)
    for make in (states_figure, controls_figure, certificates_figure, safety_figure):
        lines = _gid(make(log, sc), "collision-time")
        assert lines and all(ln.get_xdata()[0] == pytest.approx(log["t"][-1]) for ln in lines)
    # a flight that reached its goal has no marker
    assert not _gid(trajectory_figure(log, replace_outcome(sc, "goal_reached")), "collision")


def replace_outcome(sc: Scene, outcome: str) -> Scene:
    import dataclasses

    return dataclasses.replace(sc, outcome=outcome, collided_with="")


def test_fifteen_obstacles_have_distinct_colours(crowd_run: tuple[RunResult, Scene]) -> None:
    result, sc = crowd_run
    assert sc.n_obstacles >= 15
    fig = trajectory_figure(result.log, sc)
    faces = [to_rgba(_gid(fig, f"obstacle-{j}")[0].get_facecolor(), None)[:3]
             for j in range(sc.n_obstacles)]
    rgb = np.array(faces[:20])
    dist = np.sqrt(((rgb[:, None, :] - rgb[None, :, :]) ** 2).sum(axis=2))
    np.fill_diagonal(dist, np.inf)
    assert dist.min() > 0.15  # no two of the first 15-20 obstacles look alike
    labels = [t.get_text() for t in _gid(fig, "label-14")]
    assert labels == ["14"]  # and every obstacle carries its number
    assert len(set(OBSTACLE_COLORS)) == len(OBSTACLE_COLORS) == 20


# --------------------------------------------------------------------------- time series


def test_titles_fit_inside_the_figure(log: RunLog) -> None:
    import dataclasses

    sc = dataclasses.replace(synthetic_scene(), title=LONG_TITLE)
    for make in ALL_FIGURES:
        fig = make(log, sc)
        _render(fig)
        renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
        texts = [t for t in fig.findobj(lambda a: hasattr(a, "get_text"))
                 if getattr(t, "get_text", lambda: "")() and t.get_visible()]
        titles = [t for t in texts if "deliberately long" in t.get_text()]
        assert titles, make.__name__
        for t in titles:
            box = t.get_window_extent(renderer)
            assert box.x0 >= 0 and box.x1 <= fig.bbox.width, make.__name__
            assert box.y0 >= 0 and box.y1 <= fig.bbox.height, make.__name__


def test_u2_limits_leave_out_the_start_up_transient(
    log: RunLog, scene: Scene, ellipse_run: tuple[RunResult, Scene]
) -> None:
    for lg, sc in ((log, scene), (ellipse_run[0].log, ellipse_run[1])):
        fig = controls_figure(lg, sc)
        ax_u2 = fig.axes[2]
        lo, hi = ax_u2.get_ylim()
        u2, t = lg["u2"], lg["t"]
        rest = u2[t >= t[0] + 0.3]
        assert lo <= rest.min() and rest.max() <= hi  # the signal is all in view
        assert hi - lo < 0.5 * (u2.max() - u2.min())  # and not flattened by the transient
        assert _gid(fig, "u2-clipped")


def test_time_series_figures_have_the_panels(log: RunLog, scene: Scene) -> None:
    assert len(states_figure(log, scene).axes) == 2
    controls = controls_figure(log, scene)
    assert [ax.get_ylabel() for ax in controls.axes] == ["roll [deg]", "thrust [N]", "moment [N·m]"]
    phi_line = np.asarray(controls.axes[0].lines[0].get_ydata())
    np.testing.assert_allclose(phi_line, np.degrees(log["phi"]))
    cert = certificates_figure(log, scene)
    assert cert.axes[0].get_yscale() == "log"  # V_p
    h_lines = [ln for ln in cert.axes[2].lines if str(ln.get_label()).startswith("obs")]
    assert len(h_lines) == scene.n_obstacles
    np.testing.assert_allclose(np.asarray(h_lines[1].get_ydata()), log["h_obstacle"][:, 1])
    assert len(paper_figure(log, scene).axes) == 5
    safety = safety_figure(log, scene)
    titles = [ax.get_title() for ax in safety.axes]
    assert titles[0].startswith("True-geometry clearance")
    assert titles[2] == "Slacks" and titles[3] == "QP status and fallbacks"
    (slack,) = _gid(safety, "delta_p_cbf")
    np.testing.assert_allclose(np.asarray(slack.get_ydata()), log["delta_p_cbf"])


def test_reference_and_limits_are_drawn(disc_run: tuple[RunResult, Scene]) -> None:
    result, sc = disc_run
    assert sc.reference_times is not None and sc.max_thrust is not None
    states = states_figure(result.log, sc)
    (ref_y,) = _gid(states, "reference-y")
    np.testing.assert_allclose(np.asarray(ref_y.get_ydata()), sc.reference_path[:, 0])
    controls = controls_figure(result.log, sc)
    limits = sorted(float(ln.get_ydata()[0]) for ln in _gid(controls, "limit"))
    assert sc.max_thrust in [pytest.approx(v) for v in limits]
    assert pytest.approx(45.0, rel=1e-3) in limits  # the tilt bound read back from h_tilt
    assert pytest.approx(-35.0, rel=1e-6) in limits  # the position layer's tilt bound


def test_hocbf_condition_from_finite_differences(log: RunLog, scene: Scene) -> None:
    import dataclasses

    sc = dataclasses.replace(scene, cbf_alpha=3.0, cbf_beta=4.0)
    t = log["t"]
    lg = synthetic_log()
    lg.columns["h_obstacle"][: len(t)] = np.column_stack([t**2, np.sin(t)])
    psi = hocbf_condition(lg, sc)
    assert psi is not None
    inner = slice(2, -2)  # numpy.gradient is second order inside
    np.testing.assert_allclose(psi[inner, 0], (2 + 4 * 2 * t + 3 * t**2)[inner], atol=1e-9)
    np.testing.assert_allclose(psi[inner, 1], (-np.sin(t) + 4 * np.cos(t) + 3 * np.sin(t))[inner],
                               atol=2e-3)
    fig = safety_figure(lg, sc)
    (line,) = _gid(fig, "psi-0")
    np.testing.assert_allclose(np.asarray(line.get_ydata()), psi[:, 0])
    assert hocbf_condition(lg, scene) is None  # no (α, β): not drawn


def test_qp_timeline_shows_fallbacks(log: RunLog, scene: Scene) -> None:
    lg = synthetic_log()
    n = len(lg)
    lg.columns["position_updated"][:n] = True
    lg.columns["fallback_p"][100:120] = 1
    lg.columns["status_o"][200:205] = 2
    fig = safety_figure(lg, scene)
    (relaxed,) = _gid(fig, "timeline-1-1")
    (failed,) = _gid(fig, "timeline-2-2")
    t = lg["t"]
    (span,) = relaxed.get_paths()
    x = span.vertices[:, 0]
    assert x.min() == pytest.approx(t[100]) and x.max() == pytest.approx(t[120], abs=0.03)
    (span,) = failed.get_paths()
    assert span.vertices[:, 0].min() == pytest.approx(t[200])


# --------------------------------------------------------------------------- overlay


def test_overlay_of_tv_and_ti_on_crossing(
    disc_run: tuple[RunResult, Scene], ti_run: tuple[RunResult, Scene], tmp_path: Path
) -> None:
    (a, sa), (b, sb) = disc_run, ti_run
    assert a.metrics["outcome"] == "goal_reached" and b.metrics["outcome"] == "collision"
    fig = overlay_figure(a.log, b.log, sa, ("TV", "TI"), sb)
    for r, lg in enumerate((a.log, b.log)):
        (path,) = _gid(fig, f"vehicle-path-{r}")
        np.testing.assert_array_equal(path.get_xdata(), lg["y"])
        (clear,) = _gid(fig, f"clearance-{r}")
        walls = np.column_stack([lg["y"], 10 - lg["y"], lg["z"], 10 - lg["z"]]) - sa.vehicle_radius
        expected = np.minimum(np.nanmin(clearances(lg, sa), axis=1), walls.min(axis=1))
        np.testing.assert_allclose(np.asarray(clear.get_ydata()), expected)
    (marker,) = _gid(fig, "collision-1")
    np.testing.assert_allclose([marker.get_xdata()[0], marker.get_ydata()[0]],
                               [b.log["y"][-1], b.log["z"][-1]])
    assert not _gid(fig, "collision-0")
    _render(fig)
    # the CLI's overlay
    a.write(tmp_path / "tv")
    b.write(tmp_path / "ti")
    assert main(["plot", str(tmp_path / "tv"), str(tmp_path / "ti"), "--out",
                 str(tmp_path / "cmp")]) == 0
    out = tmp_path / "cmp" / "overlay-ti.png"
    with Image.open(out) as im:
        assert im.format == "PNG"


def test_compare_three_runs_one_path_each_with_its_label(
    disc_run: tuple[RunResult, Scene], ti_run: tuple[RunResult, Scene], tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    (a, sa), (b, sb) = disc_run, ti_run
    c, sc = fly("crossing", ["controller.position.obstacle_barrier=none"])
    labels = ["TV CBF", "TI CBF", "no CBF"]
    fig = compare_figure([(a.log, sa, labels[0]), (b.log, sb, labels[1]), (c.log, sc, labels[2])])
    paths = [a_ for a_ in fig.findobj(Line2D) if str(a_.get_gid()).startswith("vehicle-path-")]
    assert len(paths) == 3  # one path artist a run, no more
    for r, lg in enumerate((a.log, b.log, c.log)):
        (path,) = _gid(fig, f"vehicle-path-{r}")
        np.testing.assert_array_equal(path.get_xdata(), lg["y"])
        np.testing.assert_array_equal(path.get_ydata(), lg["z"])
        assert path.get_label() == labels[r]
    plane = paths[0].axes
    legend = plane.get_legend()
    by_label = dict(zip([t.get_text() for t in legend.get_texts()], legend.legend_handles,
                        strict=True))
    for r, name in enumerate(labels):  # the legend names each path with its run's colour
        assert to_rgba(by_label[name].get_color()) == to_rgba(paths[r].get_color())
    assert len({to_rgba(p.get_color()) for p in paths}) == 3
    _render(fig)
    # the CLI: three run folders, labels given, one figure; a wrong label count: exit 2
    for name, flight in (("tv", a), ("ti", b), ("none", c)):
        flight.write(tmp_path / name)
    dirs = [str(tmp_path / n) for n in ("tv", "ti", "none")]
    out = tmp_path / "cmp" / "three.png"
    assert main(["compare", *dirs, "--labels", *labels, "--out", str(out)]) == 0
    with Image.open(out) as im:
        assert im.format == "PNG"
    assert main(["compare", *dirs, "--labels", "x", "y"]) == 2
    assert main(["compare", dirs[0]]) == 2
    assert main(["plot", *dirs]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 3 and "--labels" in err


# --------------------------------------------------------------------------- animation


def test_animate_writes_a_large_multiframe_gif(log: RunLog, scene: Scene, tmp_path: Path) -> None:
    out = animate(log, scene, tmp_path / "anim" / "flight.gif", fps=10, max_frames=15)
    assert out.is_file() and out.stat().st_size > 0
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert 1 < getattr(im, "n_frames", 1) <= 15
        assert min(im.size) >= 800
    assert out.stat().st_size < 5_000_000


def test_animation_frames_draw_the_vehicle_to_scale(log: RunLog, scene: Scene) -> None:
    from quadcbf.figures.animation import _FlightFrames

    play = playback(log["t"], 10, 1.0, 20)
    with _FlightFrames(log, scene, play, (8.0, 10.0), 100, None) as frames:
        rgba = frames.render(5)
        assert rgba.shape == (1000, 800, 4)
        i = int(play.frames[5])
        body = frames.body.get_xy()
        length = np.ptp(body[:, 0] * np.cos(log["phi"][i]) + body[:, 1] * np.sin(log["phi"][i]))
        assert length == pytest.approx(2 * scene.vehicle_radius, rel=1e-6)
        np.testing.assert_allclose(body[:4].mean(axis=0), (log["y"][i], log["z"][i]))
        assert len(frames.rotors) == 2
        assert frames.labels[1].get_text() == "1"
        np.testing.assert_allclose(frames.labels[1].get_position(),
                                   (log["obs_y"][i, 1], log["obs_z"][i, 1]))
        assert frames.bar.get_width() == pytest.approx(log["t"][i] - log["t"][0])
        # the time label sits above the plane, clear of the arena
        renderer = frames.canvas.get_renderer()
        label_box = frames.clock.get_window_extent(renderer)
        assert label_box.y0 > frames.ax.get_window_extent(renderer).y1
        (speed,) = [t for t in frames.fig.texts if t.get_gid() == "speed-label"]
        assert "real time" in speed.get_text()
        frames.render(len(play.frames) - 1)
        assert frames.clock.get_window_extent(renderer).x1 < speed.get_window_extent(renderer).x0


def test_playback_speed_is_stated() -> None:
    t = np.arange(0, 14.5 + 1e-9, 0.01)
    real = playback(t, 20, 1.0, 900)
    assert real.speed == pytest.approx(1.0, rel=0.01)
    capped = playback(t, 20, 1.0, 201)  # 10 s of video for a 14.5 s flight
    assert capped.speed == pytest.approx(1.45, rel=0.01)
    assert capped.describe() == "10.0 s of video for a 14.5 s flight: 1.45× real time"
    assert playback(t, 20, 2.0, 900).speed == pytest.approx(2.0, rel=0.01)


def test_mp4_needs_ffmpeg(
    log: RunLog, scene: Scene, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(animation_mod, "ffmpeg_executable", lambda: None)
    with pytest.raises(QuadcbfError, match="ffmpeg"):
        animate(log, scene, tmp_path / "f.mp4", max_frames=4)
    # with an ffmpeg (here a stand-in that stores what it is sent) the frames are piped to it
    fake = tmp_path / "ffmpeg"
    fake.write_text('#!/bin/sh\nfor last; do :; done\ncat > "$last"\n')
    fake.chmod(0o755)
    monkeypatch.setattr(animation_mod, "ffmpeg_executable", lambda: str(fake))
    out = animate(log, scene, tmp_path / "f.mp4", max_frames=4, dpi=50)
    assert out.stat().st_size == 4 * 400 * 500 * 4  # four raw RGBA frames of 400 × 500


def test_animate_cli_options(collision_run: tuple[RunResult, Scene], tmp_path: Path) -> None:
    result, _ = collision_run
    result.write(tmp_path / "run")
    assert main(["animate", str(tmp_path / "run"), "--fps", "10", "--speed", "2", "--dpi", "50",
                 "--max-frames", "8"]) == 0
    with Image.open(tmp_path / "run" / "animation.gif") as im:
        assert im.size == (400, 500) and im.n_frames <= 8
    assert main(["animate", str(tmp_path / "run"), "--speed", "0"]) == 2


def test_frame_indices_subsample_evenly() -> None:
    t = np.arange(2001) * 0.01  # 20 s at 100 Hz
    idx = frame_indices(t, fps=20, max_frames=200)
    assert idx[0] == 0 and idx[-1] == len(t) - 1
    assert len(idx) == 200 and np.all(np.diff(idx) > 0)
    short = frame_indices(t[:11], fps=20, max_frames=200)  # 0.1 s: 3 frames at 20 fps
    assert list(short) == [0, 5, 10]
    assert list(frame_indices(t[:1], fps=20, max_frames=200)) == [0]
    assert len(frame_indices(t, fps=20, max_frames=900, speed=2.0)) == 201


# --------------------------------------------------------------------------- contracts


def test_scene_and_log_are_checked(log: RunLog) -> None:
    assert Scene(obstacle_radii=(0.5,), vehicle_radius=0.2).safety_radii == (0.7,)
    ell = EllipseShape((0.6, 0.2), 0.3)
    assert Scene(obstacle_shapes=(ell,)).obstacle_radii == (0.6,)
    with pytest.raises(ValueError, match="safety_radii"):
        Scene(obstacle_radii=(0.5, 0.4), safety_radii=(0.7,))
    with pytest.raises(ValueError, match="obstacle_shapes"):
        Scene(obstacle_radii=(0.5, 0.4), obstacle_shapes=(ell,))
    with pytest.raises(ValueError, match="arena"):
        Scene(arena=(1.0, 0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="obstacles"):
        trajectory_figure(log, Scene(obstacle_radii=(0.5,)))
    with pytest.raises(ValueError, match="no rows"):
        save_all(RunLog(5, 2), synthetic_scene(), Path("unused"))


def test_figures_only_read_logs() -> None:
    """Figures sit at the end of the data chain (DESIGN §2): no scenario or simulator."""
    package = Path(figures_pkg.__file__).parent
    for source in package.glob("*.py"):
        for node in ast.walk(ast.parse(source.read_text())):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                assert not name.startswith(("quadcbf.scenarios", "quadcbf.simulator")), source


def test_replans_are_drawn_and_the_animation_shows_the_current_plan(tmp_path: Path) -> None:
    """The ``gate`` built-in replans under the time law (a mover opens and closes its gap):
    the run folder keeps every plan, the trajectory figure draws the superseded ones, and
    each animation frame shows the plan made last before its time."""
    from quadcbf.figures.animation import _FlightFrames
    from quadcbf.results.run_dir import read_run

    law = ["--set", "planner.tracking=time_law", "--set", "planner.horizon=4",
           "--set", "planner.conflict_rule=latest"]
    assert main(["run", "gate", *law, "--out", str(tmp_path / "run")]) == 0
    log, metrics, scenario = read_run(tmp_path / "run")
    plans = metrics["planner_plans"]
    assert len(plans) >= 2 and [p["t"] for p in plans] == sorted(p["t"] for p in plans)
    assert plans[-1]["path"] == metrics["planner_path"]
    sc = _scene(scenario, metrics)
    assert len(sc.replans) == len(plans)
    fig = trajectory_figure(log, sc)
    for k, plan in enumerate(plans[:-1]):
        (line,) = _gid(fig, f"replan-{k}")
        np.testing.assert_allclose(np.column_stack(line.get_data()), plan["path"])
    assert not _gid(fig, f"replan-{len(plans) - 1}")  # the last one is the reference path
    play = playback(log["t"], 10, 1.0, 40)
    with _FlightFrames(log, sc, play, (6.0, 7.5), 50, None) as frames:
        for k in range(len(play.frames)):
            frames.update(k)
            t = float(log["t"][int(play.frames[k])])
            made = [p for p in plans if p["t"] <= t + 1e-9]
            drawn = np.column_stack(frames.plan_line.get_data())
            if made:
                np.testing.assert_allclose(drawn, made[-1]["path"])
            else:
                assert drawn.size == 0
