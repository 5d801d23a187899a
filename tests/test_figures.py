"""The figures package draws a hand-made log: files are valid images, artists hold the data."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from PIL import Image

import quadcbf.figures as figures_pkg
from quadcbf.figures import (
    Scene,
    animate,
    certificates_figure,
    controls_figure,
    frame_indices,
    paper_figure,
    save_all,
    states_figure,
    trajectory_figure,
)
from quadcbf.results.log import RunLog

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


@pytest.fixture(scope="module")
def log() -> RunLog:
    return synthetic_log()


@pytest.fixture(scope="module")
def scene() -> Scene:
    return synthetic_scene()


def test_save_all_writes_valid_pngs(log: RunLog, scene: Scene, tmp_path: Path) -> None:
    paths = save_all(log, scene, tmp_path / "figs")
    names = ["trajectory.png", "states.png", "controls.png", "certificates.png", "summary.png"]
    assert [p.name for p in paths] == names
    for p in paths:
        assert p.is_file() and p.stat().st_size > 0
        with Image.open(p) as im:
            im.verify()
        with Image.open(p) as im:
            assert im.format == "PNG"
            assert im.size[0] > 200 and im.size[1] > 200


def _circles(fig_axes: list[Axes]) -> list[Circle]:
    return [p for ax in fig_axes for p in ax.patches if isinstance(p, Circle)]


def test_trajectory_figure_draws_obstacles_and_the_logged_path(log: RunLog, scene: Scene) -> None:
    fig = trajectory_figure(log, scene, color_by_time=False)
    ax = fig.axes[0]
    circles = _circles([ax])
    at_start = [
        c
        for c in circles
        if str(c.get_gid()).startswith(("obstacle-", "safety-"))
        and not str(c.get_gid()).startswith("obstacle-final")
    ]
    assert len(at_start) == 2 * scene.n_obstacles
    final = [c for c in circles if str(c.get_gid()).startswith("obstacle-final")]
    assert len(final) == 1  # only obstacle 1 moves
    assert len(circles) == 2 * scene.n_obstacles + 1
    # discs with the obstacle radius, rings with the safety radius: static obstacles where
    # they are, moving ones where they came closest to the vehicle
    for j in range(scene.n_obstacles):
        disc = next(c for c in circles if c.get_gid() == f"obstacle-{j}")
        ring = next(c for c in circles if c.get_gid() == f"safety-{j}")
        k = int(np.argmin(np.hypot(log["y"] - log["obs_y"][:, j], log["z"] - log["obs_z"][:, j])))
        k = 0 if np.ptp(log["obs_y"][:, j]) == 0 and np.ptp(log["obs_z"][:, j]) == 0 else k
        expected = (log["obs_y"][k, j], log["obs_z"][k, j])
        np.testing.assert_allclose(disc.center, expected)
        np.testing.assert_allclose(ring.center, expected)
        assert disc.radius == pytest.approx(RADII[j])
        assert ring.radius == pytest.approx(SAFETY[j])
        assert ring.get_linestyle() == "--"
    np.testing.assert_allclose(final[0].center, (log["obs_y"][-1, 1], log["obs_z"][-1, 1]))

    (path,) = [ln for ln in ax.lines if ln.get_gid() == "vehicle-path"]
    assert isinstance(path, Line2D)
    np.testing.assert_array_equal(path.get_xdata(), log["y"])
    np.testing.assert_array_equal(path.get_ydata(), log["z"])
    assert ax.get_aspect() == 1.0
    assert ax.get_xlabel() == "y [m]" and ax.get_ylabel() == "z [m]"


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


def test_animate_writes_a_small_multiframe_gif(log: RunLog, scene: Scene, tmp_path: Path) -> None:
    out = animate(log, scene, tmp_path / "anim" / "flight.gif", fps=10, max_frames=15)
    assert out.is_file() and out.stat().st_size > 0
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert 1 < getattr(im, "n_frames", 1) <= 15
    assert out.stat().st_size < 3_000_000


def test_frame_indices_subsample_evenly() -> None:
    t = np.arange(2001) * 0.01  # 20 s at 100 Hz
    idx = frame_indices(t, fps=20, max_frames=200)
    assert idx[0] == 0 and idx[-1] == len(t) - 1
    assert len(idx) == 200 and np.all(np.diff(idx) > 0)
    short = frame_indices(t[:11], fps=20, max_frames=200)  # 0.1 s: 3 frames at 20 fps
    assert list(short) == [0, 5, 10]
    assert list(frame_indices(t[:1], fps=20, max_frames=200)) == [0]


def test_scene_and_log_are_checked(log: RunLog) -> None:
    assert Scene(obstacle_radii=(0.5,), vehicle_radius=0.2).safety_radii == (0.7,)
    with pytest.raises(ValueError, match="safety_radii"):
        Scene(obstacle_radii=(0.5, 0.4), safety_radii=(0.7,))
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
