"""Static figures of one flight, drawn from its step log (paper Figs. 4-9).

The figures sit at the end of the data chain: they read a :class:`~quadcbf.results.log.RunLog`
and a small :class:`Scene` (the arena, start, goal and obstacle sizes, which the log does not
hold) and nothing else. Every figure is built on its own Agg canvas, without ``pyplot``, so
drawing never needs a display and never touches the caller's backend or open figures.

Each ``*_figure`` function has a ``draw_*`` twin that draws into axes the caller provides,
so panels can be composed into other layouts (:func:`paper_figure` is built that way).
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle
from numpy.typing import NDArray

from quadcbf.results.log import RunLog

Array = NDArray[np.float64]

#: Colours of the obstacles, by index (cycled); the same in every figure so that an
#: obstacle's disc and its barrier curve match. Moving obstacles come first in the
#: paper's pink and cyan.
OBSTACLE_COLORS = (
    "tab:pink",
    "tab:cyan",
    "tab:orange",
    "tab:green",
    "tab:purple",
    "tab:brown",
    "tab:olive",
    "tab:red",
    "tab:gray",
    "goldenrod",
    "teal",
    "slateblue",
)
VEHICLE_COLOR = "tab:blue"
Y_COLOR = "tab:blue"
Z_COLOR = "tab:orange"
#: Obstacles whose centre moves less than this over the flight (m) are drawn as static.
MOVING_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Scene:
    """What a figure needs to know about a flight besides its log.

    Attributes:
        arena: ``(y_min, y_max, z_min, z_max)`` in m, or ``None`` for an open world.
        start: Start position ``(y, z)`` in m.
        goal: Goal position ``(y, z)`` in m.
        obstacle_radii: Radius of each obstacle (m), in the log's obstacle order.
        safety_radii: Radius the vehicle *centre* must stay out of, per obstacle:
            obstacle radius + vehicle radius + margin (m). Empty means
            ``obstacle_radii + vehicle_radius``.
        vehicle_radius: Radius of the vehicle (m); the half-length of its bar in animations.
        reference_path: Optional ``K×2`` array of ``(y, z)`` points of the planned path.
        title: Figure title.
        obstacle_names: Optional names of the obstacles for legends (default ``obs j``).
    """

    arena: tuple[float, float, float, float] | None = (0.0, 10.0, 0.0, 10.0)
    start: tuple[float, float] = (0.0, 0.0)
    goal: tuple[float, float] = (0.0, 0.0)
    obstacle_radii: tuple[float, ...] = ()
    safety_radii: tuple[float, ...] = ()
    vehicle_radius: float = 0.1
    reference_path: Array | None = field(default=None, compare=False)
    title: str = ""
    obstacle_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.obstacle_radii)
        if not self.safety_radii:
            object.__setattr__(
                self, "safety_radii", tuple(r + self.vehicle_radius for r in self.obstacle_radii)
            )
        if len(self.safety_radii) != n:
            raise ValueError(f"safety_radii has {len(self.safety_radii)} entries for {n} obstacles")
        if self.obstacle_names and len(self.obstacle_names) != n:
            raise ValueError(
                f"obstacle_names has {len(self.obstacle_names)} entries for {n} obstacles"
            )
        if self.arena is not None:
            y0, y1, z0, z1 = self.arena
            if not (y1 > y0 and z1 > z0):
                raise ValueError(f"arena {self.arena} must satisfy y_min < y_max, z_min < z_max")
        if self.reference_path is not None:
            ref = np.asarray(self.reference_path, dtype=float)
            if ref.ndim != 2 or ref.shape[1] != 2:
                raise ValueError(f"reference_path must be K×2, got shape {ref.shape}")
            object.__setattr__(self, "reference_path", ref)

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles."""
        return len(self.obstacle_radii)

    def obstacle_name(self, j: int) -> str:
        """The legend name of obstacle ``j``."""
        return self.obstacle_names[j] if self.obstacle_names else f"obs {j}"


# --------------------------------------------------------------------------- helpers


def obstacle_color(j: int) -> str:
    """The colour of obstacle ``j`` in every figure."""
    return OBSTACLE_COLORS[j % len(OBSTACLE_COLORS)]


def new_figure(figsize: tuple[float, float], **kwargs: Any) -> Figure:
    """A figure on its own Agg canvas (no ``pyplot``, no display, no global registry)."""
    fig = Figure(figsize=figsize, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def check_log(log: RunLog, scene: Scene) -> None:
    """Raise ``ValueError`` if the log is empty or its obstacles don't match the scene."""
    if len(log) == 0:
        raise ValueError("the log has no rows")
    n_log = log["obs_y"].shape[1]
    if n_log != scene.n_obstacles:
        raise ValueError(
            f"the log has {n_log} obstacles but the scene describes {scene.n_obstacles}"
        )


def obstacle_tracks(log: RunLog) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Obstacle centres over time, ``(T×N, T×N)``, and which obstacles move."""
    oy = np.asarray(log["obs_y"], dtype=float)
    oz = np.asarray(log["obs_z"], dtype=float)
    n = oy.shape[1]
    moving = np.zeros(n, dtype=bool)
    for j in range(n):
        ok = np.isfinite(oy[:, j]) & np.isfinite(oz[:, j])
        if ok.sum() > 1:
            dy = oy[ok, j] - oy[ok, j][0]
            dz = oz[ok, j] - oz[ok, j][0]
            moving[j] = bool(np.max(np.hypot(dy, dz)) > MOVING_TOLERANCE)
    return oy, oz, moving


def _first_finite(a: Array, b: Array) -> tuple[float, float] | None:
    ok = np.flatnonzero(np.isfinite(a) & np.isfinite(b))
    return None if ok.size == 0 else (float(a[ok[0]]), float(b[ok[0]]))


def _last_finite(a: Array, b: Array) -> tuple[float, float] | None:
    ok = np.flatnonzero(np.isfinite(a) & np.isfinite(b))
    return None if ok.size == 0 else (float(a[ok[-1]]), float(b[ok[-1]]))


def _shade(ax: Axes, t: Array, mask: NDArray[np.bool_], color: str, label: str) -> bool:
    """Shade the time intervals where ``mask`` holds; returns whether anything was shaded."""
    if not np.any(mask):
        return False
    ax.fill_between(
        t,
        0.0,
        1.0,
        where=mask,
        transform=ax.get_xaxis_transform(),
        color=color,
        alpha=0.15,
        linewidth=0,
        step="mid",
        label=label,
    )
    return True


def _finish_time_axis(ax: Axes, t: Array) -> None:
    ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    ax.grid(True, alpha=0.3)


# --------------------------------------------------------------------------- trajectory


def draw_arena(ax: Axes, scene: Scene) -> None:
    """The arena as a box outline."""
    if scene.arena is None:
        return
    y0, y1, z0, z1 = scene.arena
    ax.add_patch(
        Rectangle(
            (y0, z0), y1 - y0, z1 - z0, fill=False, edgecolor="black", linewidth=1.5, zorder=1
        )
    )


def draw_obstacles_at(
    ax: Axes, scene: Scene, centres: list[tuple[float, float] | None], *, labels: bool = True
) -> tuple[list[Circle], list[Circle]]:
    """Obstacles as filled discs with their safety radius dashed, at the given centres.

    Returns the disc and safety-circle patches (gids ``obstacle-j`` and ``safety-j``);
    an obstacle whose centre is ``None`` is drawn hidden at the origin.
    """
    discs: list[Circle] = []
    rings: list[Circle] = []
    for j, c in enumerate(centres):
        color = obstacle_color(j)
        xy = c if c is not None else (0.0, 0.0)
        disc = Circle(
            xy,
            scene.obstacle_radii[j],
            facecolor=color,
            edgecolor=color,
            alpha=0.55,
            linewidth=1.0,
            zorder=3,
            gid=f"obstacle-{j}",
        )
        ring = Circle(
            xy,
            scene.safety_radii[j],
            fill=False,
            edgecolor=color,
            linestyle="--",
            linewidth=1.0,
            zorder=3,
            gid=f"safety-{j}",
        )
        for patch in (disc, ring):
            patch.set_visible(c is not None)
            ax.add_patch(patch)
        if labels and c is not None:
            ax.text(
                xy[0],
                xy[1],
                str(j),
                ha="center",
                va="center",
                fontsize=7,
                zorder=4,
                color="black",
            )
        discs.append(disc)
        rings.append(ring)
    return discs, rings


def draw_markers(ax: Axes, scene: Scene) -> None:
    """Start, goal and reference path."""
    if scene.reference_path is not None:
        ref = scene.reference_path
        ax.plot(ref[:, 0], ref[:, 1], "k--", linewidth=1.2, zorder=2, gid="reference-path")
    ax.plot(
        *scene.start,
        marker="o",
        color="tab:green",
        markersize=9,
        markeredgecolor="black",
        linestyle="none",
        zorder=6,
        gid="start",
    )
    ax.plot(
        *scene.goal,
        marker="*",
        color="gold",
        markersize=15,
        markeredgecolor="black",
        linestyle="none",
        zorder=6,
        gid="goal",
    )


def wrap_title(text: str, width: int = 60) -> str:
    """``text`` broken into lines of at most ``width`` characters."""
    return "\n".join(textwrap.wrap(text, width)) or text


def set_plane_limits(ax: Axes, scene: Scene, y: Array, z: Array) -> None:
    """Equal-aspect limits around the arena, the start, the goal and the path."""
    ys = [float(np.nanmin(y)), float(np.nanmax(y)), scene.start[0], scene.goal[0]]
    zs = [float(np.nanmin(z)), float(np.nanmax(z)), scene.start[1], scene.goal[1]]
    if scene.arena is not None:
        ys += [scene.arena[0], scene.arena[1]]
        zs += [scene.arena[2], scene.arena[3]]
    pad = 0.03 * max(max(ys) - min(ys), max(zs) - min(zs), 1.0)
    ax.set_xlim(min(ys) - pad, max(ys) + pad)
    ax.set_ylim(min(zs) - pad, max(zs) + pad)
    ax.set_aspect("equal", adjustable="box")


def draw_trajectory(
    ax: Axes, log: RunLog, scene: Scene, *, color_by_time: bool = True, legend: bool = True
) -> LineCollection | Line2D:
    """The flight in the plane (paper: *Trajectory*), into ``ax``.

    Draws the arena, each static obstacle (filled disc, safety radius dashed), each moving
    obstacle the same way where it came closest to the vehicle (with the vehicle's position
    then marked on its path, gid ``closest-j``), moving obstacles' paths (dotted) and final
    positions (faint disc, gid ``obstacle-final-j``),
    the reference path (dashed black), start and goal, and the vehicle path (gid
    ``vehicle-path``): a line collection coloured by time, or a plain line. Returns the
    vehicle-path artist (a colorbar can be attached to the collection).
    """
    check_log(log, scene)
    y, z, t = log["y"], log["z"], log["t"]
    oy, oz, moving = obstacle_tracks(log)
    draw_arena(ax, scene)
    # static obstacles where they are; moving ones where they came closest to the vehicle
    centres = [_first_finite(oy[:, j], oz[:, j]) for j in range(scene.n_obstacles)]
    for j in np.flatnonzero(moving):
        gap = np.hypot(y - oy[:, j], z - oz[:, j])
        if np.any(np.isfinite(gap)):
            k = int(np.nanargmin(gap))
            centres[j] = (float(oy[k, j]), float(oz[k, j]))
            ax.plot(
                [y[k]],
                [z[k]],
                marker="o",
                markersize=5,
                color=obstacle_color(int(j)),
                markeredgecolor="black",
                linestyle="none",
                zorder=6,
                gid=f"closest-{j}",
            )
    draw_obstacles_at(ax, scene, centres)
    for j in np.flatnonzero(moving):
        color = obstacle_color(int(j))
        ax.plot(
            oy[:, j],
            oz[:, j],
            linestyle=":",
            color=color,
            linewidth=1.5,
            zorder=2,
            gid=f"obstacle-path-{j}",
        )
        end = _last_finite(oy[:, j], oz[:, j])
        if end is not None:
            ax.add_patch(
                Circle(
                    end,
                    scene.obstacle_radii[j],
                    facecolor=color,
                    edgecolor=color,
                    alpha=0.18,
                    linestyle=":",
                    zorder=2,
                    gid=f"obstacle-final-{j}",
                )
            )
    draw_markers(ax, scene)

    artist: LineCollection | Line2D
    if color_by_time and len(y) > 1:
        pts = np.column_stack([y, z])
        segments = list(np.stack([pts[:-1], pts[1:]], axis=1))
        lc = LineCollection(
            segments,
            cmap="viridis",
            norm=Normalize(float(t[0]), float(t[-1])),
            linewidth=2.0,
            zorder=5,
            gid="vehicle-path",
        )
        lc.set_array(0.5 * (t[:-1] + t[1:]))
        ax.add_collection(lc)
        artist = lc
    else:
        (artist,) = ax.plot(y, z, color=VEHICLE_COLOR, linewidth=2.0, zorder=5, gid="vehicle-path")
    set_plane_limits(ax, scene, y, z)
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    ax.set_title("Trajectory")
    ax.grid(True, alpha=0.25)
    if legend:
        _trajectory_legend(ax, scene, moving, color_by_time)
    return artist


def _trajectory_legend(
    ax: Axes, scene: Scene, moving: NDArray[np.bool_], color_by_time: bool
) -> None:
    path_color = "tab:olive" if color_by_time else VEHICLE_COLOR
    handles: list[Any] = [
        Line2D([], [], color=path_color, linewidth=2, label="vehicle path"),
        Line2D(
            [],
            [],
            marker="o",
            color="tab:green",
            markeredgecolor="black",
            linestyle="none",
            label="start",
        ),
        Line2D(
            [],
            [],
            marker="*",
            color="gold",
            markersize=12,
            markeredgecolor="black",
            linestyle="none",
            label="goal",
        ),
    ]
    if scene.reference_path is not None:
        handles.append(Line2D([], [], color="black", linestyle="--", label="reference path"))
    if scene.n_obstacles:
        label = "obstacle (moving: at closest approach)" if np.any(moving) else "obstacle"
        handles.append(Patch(facecolor="0.6", edgecolor="0.4", label=label))
        handles.append(Line2D([], [], color="0.3", linestyle="--", label="safety radius"))
    if np.any(moving):
        handles.append(Line2D([], [], color="0.3", linestyle=":", label="obstacle path"))
        handles.append(Patch(facecolor="0.6", alpha=0.3, label="obstacle (end)"))
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.12),
        ncol=3,
        fontsize=8,
        frameon=False,
    )


def trajectory_figure(log: RunLog, scene: Scene, *, color_by_time: bool = True) -> Figure:
    """The flight in the ``(y, z)`` plane with the obstacles (paper Figs. 4-5, 7-9, left).

    See :func:`draw_trajectory`; with ``color_by_time`` a colorbar gives the time.
    """
    fig = new_figure((7.0, 7.4), layout="constrained")
    ax = fig.add_subplot()
    artist = draw_trajectory(ax, log, scene, color_by_time=color_by_time)
    if isinstance(artist, LineCollection):
        fig.colorbar(artist, ax=ax, label="time [s]", shrink=0.8, pad=0.02)
    if scene.title:
        ax.set_title(wrap_title(scene.title))
    return fig


# --------------------------------------------------------------------------- time series


def draw_positions(ax: Axes, log: RunLog, scene: Scene) -> None:
    """``y(t)`` and ``z(t)`` with the goal coordinates dashed (paper: *Position vs Time*)."""
    t = log["t"]
    ax.plot(t, log["y"], color=Y_COLOR, label="y")
    ax.plot(t, log["z"], color=Z_COLOR, label="z")
    # interleaved dashes: both goal lines stay visible when the goal's y and z are equal
    ax.axhline(scene.goal[0], color=Y_COLOR, linestyle=(0, (4, 4)), linewidth=1.2, label="goal y")
    ax.axhline(scene.goal[1], color=Z_COLOR, linestyle=(4, (4, 4)), linewidth=1.2, label="goal z")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position [m]")
    ax.set_title("Position vs time")
    ax.legend(fontsize=8, ncol=2, loc="best")
    _finish_time_axis(ax, t)


def states_figure(log: RunLog, scene: Scene) -> Figure:
    """Position ``y, z`` vs time with the goal, and the speed components below it."""
    check_log(log, scene)
    fig = new_figure((8.0, 5.6), layout="constrained")
    ax_p, ax_v = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
    draw_positions(ax_p, log, scene)
    ax_p.set_xlabel("")
    t = log["t"]
    ax_v.plot(t, log["vy"], color=Y_COLOR, label="$v_y$")
    ax_v.plot(t, log["vz"], color=Z_COLOR, label="$v_z$")
    ax_v.axhline(0.0, color="black", linewidth=0.6)
    ax_v.set_xlabel("time [s]")
    ax_v.set_ylabel("velocity [m/s]")
    ax_v.legend(fontsize=8, ncol=2, loc="best")
    _finish_time_axis(ax_v, t)
    if scene.title:
        fig.suptitle(wrap_title(scene.title, 110))
    return fig


def draw_controls(axes: tuple[Axes, Axes, Axes], log: RunLog) -> None:
    """Roll ``φ`` with ``φ_d`` (deg), thrust ``u1`` with ``u1d`` (N) and moment ``u2`` (N·m),
    one per axes (paper: *Orientation & Control vs Time*). Rotor saturation is shaded."""
    ax_phi, ax_u1, ax_u2 = axes
    t = log["t"]
    sat = np.asarray(log["saturated"], dtype=bool)
    ax_phi.plot(t, np.degrees(log["phi"]), color="tab:purple", linewidth=1.6, label=r"$\phi$")
    ax_phi.plot(
        t,
        np.degrees(log["phi_d"]),
        color="black",
        linestyle="--",
        linewidth=1.0,
        label=r"$\phi_d$ (desired)",
    )
    ax_phi.set_ylabel("roll [deg]")
    ax_phi.set_title("Orientation & control vs time")
    ax_u1.plot(t, log["u1"], color="tab:green", linewidth=1.6, label=r"$u_1$")
    ax_u1.plot(
        t, log["u1d"], color="black", linestyle="--", linewidth=1.0, label=r"$u_{1d}$ (desired)"
    )
    ax_u1.set_ylabel("thrust [N]")
    ax_u2.plot(t, log["u2"], color="tab:brown", linewidth=1.2, label=r"$u_2$")
    ax_u2.set_ylabel("moment [N·m]")
    ax_u2.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    ax_u2.set_xlabel("time [s]")
    for k, ax in enumerate(axes):
        _shade(ax, t, sat, "tab:red", "rotor saturated" if k == 0 else "_nolegend_")
        ax.legend(fontsize=8, loc="best", ncol=3)
        _finish_time_axis(ax, t)


def controls_figure(log: RunLog, scene: Scene) -> Figure:
    """Orientation and controls vs time: ``φ`` and ``φ_d``, ``u1`` with ``u1d``, ``u2``."""
    check_log(log, scene)
    fig = new_figure((8.0, 7.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    draw_controls((axes[0], axes[1], axes[2]), log)
    for ax in axes[:2]:
        ax.set_xlabel("")
    if scene.title:
        fig.suptitle(wrap_title(scene.title, 110))
    return fig


def draw_certificates(axes: tuple[Axes, Axes, Axes, Axes], log: RunLog, scene: Scene) -> None:
    """Certificates vs time, into four axes: the CLFs ``V_p`` and ``V_o`` (log scale), each
    obstacle's CBF ``h_j = |p - o_j|² - R_j²`` (symmetric-log scale: linear within 1 m² of
    the boundary ``h = 0``, logarithmic beyond), and the smallest wall barrier (m) with the
    tilt barrier ``φ_max² - φ²`` (rad², right axis). Times when a CBF slack was non-zero (a
    relaxed safety constraint) are shaded red."""
    ax_vp, ax_vo, ax_h, ax_w = axes
    t = log["t"]
    for ax, key, name, color in (
        (ax_vp, "V_p", "position CLF", "tab:blue"),
        (ax_vo, "V_o", "attitude CLF", "tab:purple"),
    ):
        v = np.asarray(log[key], dtype=float)
        v = np.where(v > 0, v, np.nan)  # log scale: an exact zero is not plottable
        sym = f"$V_{key[-1]}$"
        ax.plot(t, v, color=color, linewidth=1.2, label=f"{sym} ({name})")
        if np.any(np.isfinite(v)):
            ax.set_yscale("log")
        ax.set_ylabel(sym)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        _finish_time_axis(ax, t)
    ax_vp.set_title("Control Lyapunov functions")

    relaxed = np.zeros(len(t), dtype=bool)
    for key in ("delta_p_cbf", "delta_o_cbf"):
        relaxed |= np.nan_to_num(np.asarray(log[key], dtype=float)) > 1e-9

    h = np.asarray(log["h_obstacle"], dtype=float)
    for j in range(h.shape[1]):
        hj = h[:, j]
        if np.any(np.isfinite(hj)):
            ax_h.plot(
                t,
                hj,
                color=obstacle_color(j),
                linewidth=1.3,
                label=f"{scene.obstacle_name(j)} (min {np.nanmin(hj):.3g} m²)",
            )
    ax_h.axhline(0.0, color="black", linewidth=1.0, linestyle="--")
    ax_h.set_yscale("symlog", linthresh=1.0)
    ax_h.set_ylabel(r"$h_j = \|p-o_j\|^2 - R_j^2$ [m²]")
    ax_h.set_title("Control barrier functions")
    _shade(ax_h, t, relaxed, "tab:red", "CBF relaxed (slack > 0)")
    _finish_time_axis(ax_h, t)
    if ax_h.get_legend_handles_labels()[0]:
        ax_h.legend(
            fontsize=7,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            ncol=max(1, 1 + (h.shape[1] - 1) // 8),
        )

    walls = np.asarray(log["h_wall"], dtype=float)
    finite_rows = np.any(np.isfinite(walls), axis=1)
    if np.any(finite_rows):
        w_min = np.full(len(t), np.nan)
        w_min[finite_rows] = np.nanmin(walls[finite_rows], axis=1)
        ax_w.plot(
            t,
            w_min,
            color="black",
            linewidth=1.3,
            label=f"nearest wall (min {np.nanmin(w_min):.3g} m)",
        )
    ax_w.axhline(0.0, color="black", linewidth=1.0, linestyle="--")
    ax_w.set_ylabel(r"$h_{wall}$ [m]")
    ax_w.set_xlabel("time [s]")
    _shade(ax_w, t, relaxed, "tab:red", "CBF relaxed (slack > 0)")
    _finish_time_axis(ax_w, t)
    handles, labels = ax_w.get_legend_handles_labels()
    tilt = np.asarray(log["h_tilt"], dtype=float)
    anchor = (1.01, 1.0)
    if np.any(np.isfinite(tilt) & (tilt != 0)):
        ax_t = ax_w.twinx()
        (line,) = ax_t.plot(
            t,
            tilt,
            color="tab:red",
            linewidth=1.0,
            alpha=0.8,
            label=r"tilt $\phi_{max}^2-\phi^2$ (right)",
        )
        lo, hi = float(np.nanmin(tilt)), float(np.nanmax(tilt))
        ax_t.set_ylim(min(0.0, lo) * 1.05, max(hi, 0.0) * 1.15 + 1e-12)
        ax_t.set_ylabel(r"$h_{tilt}$ [rad²]", color="tab:red")
        ax_t.tick_params(axis="y", colors="tab:red")
        handles.append(line)
        labels.append(str(line.get_label()))
        anchor = (1.09, 1.0)  # clear the right axis' labels
    if handles:
        ax_w.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=anchor)


def certificates_figure(log: RunLog, scene: Scene) -> Figure:
    """CLF values ``V_p``, ``V_o`` and CBF values vs time (paper Fig. 6)."""
    check_log(log, scene)
    fig = new_figure((11.0, 9.0), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True, height_ratios=[2, 2, 3, 2])
    draw_certificates((axes[0], axes[1], axes[2], axes[3]), log, scene)
    if scene.title:
        fig.suptitle(wrap_title(scene.title, 110))
    return fig


# --------------------------------------------------------------------------- composites


def paper_figure(log: RunLog, scene: Scene, *, color_by_time: bool = False) -> Figure:
    """The paper's three-panel layout (Figs. 4-5, 7-9): trajectory, position vs time,
    orientation & controls vs time."""
    check_log(log, scene)
    fig = new_figure((17.0, 6.4), layout="constrained")
    grid = fig.add_gridspec(1, 3, width_ratios=[1.15, 1.0, 1.0])
    ax_traj = fig.add_subplot(grid[0, 0])
    artist = draw_trajectory(ax_traj, log, scene, color_by_time=color_by_time)
    if isinstance(artist, LineCollection):
        fig.colorbar(artist, ax=ax_traj, label="time [s]", shrink=0.7, pad=0.01)
    ax_pos = fig.add_subplot(grid[0, 1])
    draw_positions(ax_pos, log, scene)
    sub = grid[0, 2].subgridspec(3, 1)
    ax_phi = fig.add_subplot(sub[0])
    ax_u1 = fig.add_subplot(sub[1], sharex=ax_phi)
    ax_u2 = fig.add_subplot(sub[2], sharex=ax_phi)
    draw_controls((ax_phi, ax_u1, ax_u2), log)
    for ax in (ax_phi, ax_u1):
        ax.tick_params(labelbottom=False)
    if scene.title:
        fig.suptitle(wrap_title(scene.title, 140), fontsize=14)
    return fig


FIGURES = {
    "trajectory.png": trajectory_figure,
    "states.png": states_figure,
    "controls.png": controls_figure,
    "certificates.png": certificates_figure,
    "summary.png": paper_figure,
}


def save_all(log: RunLog, scene: Scene, out_dir: Path | str, *, dpi: int = 130) -> list[Path]:
    """Write ``trajectory.png``, ``states.png``, ``controls.png``, ``certificates.png`` and
    ``summary.png`` (:func:`paper_figure`) into ``out_dir`` (created if missing).

    Rendering uses the Agg canvas only; each figure is released after it is written.
    Returns the paths written, in that order.
    """
    from quadcbf.results.atomic import atomic_target, clean_temporaries

    check_log(log, scene)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    clean_temporaries(out)  # what a killed earlier call left
    written: list[Path] = []
    for name, make in FIGURES.items():
        fig = make(log, scene)
        path = out / name
        with atomic_target(path, keep_suffix=True) as tmp:  # never a half-written figure
            fig.savefig(tmp, dpi=dpi)
        fig.clear()
        written.append(path)
    return written
