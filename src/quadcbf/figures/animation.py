"""A GIF of one flight: moving obstacles, the tilted vehicle and its trail, from the log."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from quadcbf.figures.plots import (
    VEHICLE_COLOR,
    Scene,
    check_log,
    draw_arena,
    draw_markers,
    draw_obstacles_at,
    obstacle_tracks,
    set_plane_limits,
    wrap_title,
)
from quadcbf.results.log import RunLog


class _FrameCanvas(FigureCanvasAgg):
    """An Agg canvas for writing frames: ``draw_idle`` is a no-op, since every frame is
    rendered once by the writer's ``savefig`` and the idle redraw that
    :class:`~matplotlib.animation.FuncAnimation` asks for after each update would double
    the cost."""

    def draw_idle(self, *args: object, **kwargs: object) -> None:
        """Do nothing (see the class docstring)."""


def frame_indices(t: ArrayLike, fps: float, max_frames: int) -> NDArray[np.intp]:
    """Rows of the log to draw: evenly spaced in time (``t`` increasing), at most
    ``max_frames`` and at most one per ``1/fps`` of flight, always including the first and
    last rows."""
    t = np.asarray(t, dtype=float)
    n = len(t)
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    duration = float(t[-1] - t[0])
    wanted = min(max_frames, math.ceil(duration * fps) + 1, n)
    wanted = max(wanted, min(2, n))
    times = np.linspace(float(t[0]), float(t[-1]), wanted)
    idx = np.searchsorted(t, times, side="left").clip(0, n - 1)
    return np.unique(np.asarray(idx, dtype=np.intp))


def animate(
    log: RunLog,
    scene: Scene,
    path: Path | str,
    fps: int = 20,
    max_frames: int = 200,
    *,
    dpi: int = 80,
    trail: float | None = None,
) -> Path:
    """Write a GIF of the flight to ``path`` and return it.

    Each frame shows the arena, the reference path, start and goal, every obstacle at its
    logged position (disc and dashed safety circle), the vehicle as a bar of half-length
    ``scene.vehicle_radius`` tilted by the roll ``φ`` (with a tick along its thrust axis),
    its trail and the time. Frames are log rows subsampled evenly in time, at most
    ``max_frames`` of them, played at ``fps``: a flight longer than ``max_frames / fps``
    seconds plays faster than real time (the label shows the flight's own time).

    Args:
        trail: Seconds of trail behind the vehicle; ``None`` draws the whole path so far.
    """
    if fps <= 0 or max_frames < 1:
        raise ValueError("fps and max_frames must be positive")
    check_log(log, scene)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    t = np.asarray(log["t"], dtype=float)
    y = np.asarray(log["y"], dtype=float)
    z = np.asarray(log["z"], dtype=float)
    phi = np.asarray(log["phi"], dtype=float)
    oy, oz, _ = obstacle_tracks(log)
    frames = frame_indices(t, fps, max_frames)

    fig = Figure(figsize=(5.6, 5.8), layout="constrained")
    _FrameCanvas(fig)
    ax = fig.add_subplot()
    draw_arena(ax, scene)
    draw_markers(ax, scene)
    discs, rings = draw_obstacles_at(ax, scene, [None] * scene.n_obstacles, labels=False)
    (trail_line,) = ax.plot([], [], color=VEHICLE_COLOR, linewidth=1.5, alpha=0.8, zorder=5)
    (body,) = ax.plot([], [], color="black", linewidth=4.0, solid_capstyle="round", zorder=7)
    (rotors,) = ax.plot([], [], "o", color="tab:red", markersize=4.5, zorder=8)
    (thrust,) = ax.plot([], [], color="tab:red", linewidth=1.5, zorder=7)
    label = ax.text(
        0.02,
        0.98,
        "",
        transform=ax.transAxes,
        ha="left",
        va="top",
        fontsize=10,
        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"},
        zorder=9,
    )

    set_plane_limits(ax, scene, y, z)
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    ax.grid(True, alpha=0.25)
    if scene.title:
        ax.set_title(wrap_title(scene.title), fontsize=9)
    # Lay the figure out once: the frames only move artists inside the axes, and a layout
    # engine would redo the layout (an extra draw) for every frame.
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
    fig.set_layout_engine(None)
    r = scene.vehicle_radius

    def update(k: int) -> list[Artist]:
        i = int(frames[k])
        for j in range(scene.n_obstacles):
            ok = bool(np.isfinite(oy[i, j]) and np.isfinite(oz[i, j]))
            for patch in (discs[j], rings[j]):
                patch.set_visible(ok)
                if ok:
                    patch.set_center((float(oy[i, j]), float(oz[i, j])))
        first = 0 if trail is None else int(np.searchsorted(t, t[i] - trail))
        trail_line.set_data(y[first : i + 1], z[first : i + 1])
        c, s = math.cos(phi[i]), math.sin(phi[i])
        ends_y = [y[i] - r * c, y[i] + r * c]
        ends_z = [z[i] - r * s, z[i] + r * s]
        body.set_data(ends_y, ends_z)
        rotors.set_data(ends_y, ends_z)
        thrust.set_data([y[i], y[i] - 0.8 * r * s], [z[i], z[i] + 0.8 * r * c])
        label.set_text(f"t = {t[i]:5.2f} s")
        return [*discs, *rings, trail_line, body, rotors, thrust, label]

    anim = FuncAnimation(
        fig, update, frames=len(frames), interval=1000.0 / fps, blit=False, repeat=False
    )
    from quadcbf.results.atomic import atomic_target, clean_temporaries

    clean_temporaries(out.parent)
    with atomic_target(out, keep_suffix=True) as tmp:  # never a half-written GIF
        anim.save(str(tmp), writer=PillowWriter(fps=fps), dpi=dpi)
    fig.clear()
    return out
