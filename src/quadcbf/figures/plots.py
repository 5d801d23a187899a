"""Static figures of one flight, drawn from its step log (paper Figs. 4-9), and of two.

The figures sit at the end of the data chain: they read a :class:`~quadcbf.results.log.RunLog`
and a small :class:`Scene` (the arena, start, goal, obstacle shapes, gains, limits and the
outcome, which the log does not hold) and nothing else. Every figure is built on its own Agg
canvas, without ``pyplot``, so drawing never needs a display and never touches the caller's
backend or open figures.

Each ``*_figure`` function has a ``draw_*`` twin that draws into axes the caller provides,
so panels can be composed into other layouts (:func:`paper_figure` is built that way).

Obstacles are discs (:class:`~quadcbf.world.obstacles.Disc`) or rotated ellipses
(:class:`~quadcbf.world.obstacles.Ellipse`); each is drawn with its safety outline, the set
within ``vehicle radius + margin`` of the shape, which the vehicle's centre must stay out of.
Clearances are the true-geometry gaps the metrics measure
(:func:`quadcbf.world.geometry.gaps`).
"""

from __future__ import annotations

import contextlib
import math
import os
import textwrap
from collections.abc import Callable
from collections.abc import Iterator
from collections.abc import Sequence
from dataclasses import dataclass
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.legend_handler import HandlerBase
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from matplotlib.patches import Ellipse
from matplotlib.patches import FancyArrowPatch
from matplotlib.patches import Patch
from matplotlib.patches import Polygon
from matplotlib.patches import Rectangle
from matplotlib.text import Text
from matplotlib.transforms import Transform
from numpy.typing import NDArray

from quadcbf.errors import QuadcbfError
from quadcbf.results.log import RunLog
from quadcbf.world.geometry import gaps
from quadcbf.world.obstacles import Disc
from quadcbf.world.obstacles import Ellipse as EllipseShape

Array = NDArray[np.float64]
Shape = Disc | EllipseShape

#: Colours of the obstacles, by index: 20 distinct qualitative colours (strong ones first,
#: pale ones last), cycled beyond 20; obstacles are also numbered in every figure, so a
#: colour shared past 20 is never ambiguous. The first two are close to the paper's pink
#: and cyan (its moving obstacles).
OBSTACLE_COLORS = (
    "#f032e6",  # magenta
    "#42d4f4",  # cyan
    "#f58231",  # orange
    "#3cb44b",  # green
    "#911eb4",  # purple
    "#e6194b",  # red
    "#4363d8",  # blue
    "#9a6324",  # brown
    "#469990",  # teal
    "#808000",  # olive
    "#000075",  # navy
    "#800000",  # maroon
    "#bfef45",  # lime
    "#d4a800",  # gold
    "#a9a9a9",  # grey
    "#fabed4",  # pink
    "#dcbeff",  # lavender
    "#ffd8b1",  # apricot
    "#aaffc3",  # mint
    "#000000",  # black
)
#: Face alpha of an obstacle drawn where it is (and of its legend swatch).
OBSTACLE_ALPHA = 0.55
#: Face alpha of a moving obstacle's final position.
FINAL_ALPHA = 0.18
VEHICLE_COLOR = "tab:blue"
PATH_CMAP = "viridis"
Y_COLOR = "tab:blue"
Z_COLOR = "tab:orange"
COLLISION_COLOR = "red"
LIMIT_COLOR = "tab:red"
#: Colours of the two runs of an overlay (and the first two of a comparison).
RUN_COLORS = ("tab:blue", "tab:red")
#: Colours of the further runs of a comparison (:func:`run_color`).
MORE_RUN_COLORS = ("tab:green", "tab:purple", "tab:brown", "black", "tab:olive", "tab:cyan")
#: Obstacles whose centre moves less than this over the flight (m) are drawn as static.
MOVING_TOLERANCE = 1e-6
#: A series whose full range exceeds its robust (0.5-99.5 percentile) range this many
#: times is drawn on the robust range, with the clipped extremes noted.
ROBUST_RATIO = 3.0
#: Points of an ellipse's safety outline.
OUTLINE_POINTS = 180


@dataclass(frozen=True)
class Scene:
    """What a figure needs to know about a flight besides its log.

    Attributes:
        arena: ``(y_min, y_max, z_min, z_max)`` in m, or ``None`` for an open world.
        start: Start position ``(y, z)`` in m.
        goal: Goal position ``(y, z)`` in m.
        obstacle_radii: Bounding radius of each obstacle (m), in the log's obstacle order
            (its radius for a disc). May be left empty when ``obstacle_shapes`` is given.
        safety_radii: Bounding radius + vehicle radius + margin, per obstacle (m); the
            inflation of obstacle ``j``'s safety outline is
            ``safety_radii[j] - obstacle_radii[j]``. Empty means
            ``obstacle_radii + vehicle_radius``.
        obstacle_shapes: Each obstacle's true shape (a disc or a rotated ellipse); empty
            means discs of ``obstacle_radii``.
        vehicle_radius: Collision radius of the vehicle (m); the half-length of its bar.
        reference_path: Optional ``K×2`` array of ``(y, z)`` points of the planned path.
        reference_times: Optional times (s) of the ``reference_path`` points: the
            reference trajectory ``y_ref(t)``, ``z_ref(t)``.
        title: Figure title.
        obstacle_names: Optional names of the obstacles for legends (default ``obs j``).
        cbf_alpha: ``α`` of the position-layer obstacle HOCBF (for ``ψ``), if known.
        cbf_beta: ``β`` of the position-layer obstacle HOCBF, if known.
        barrier: The obstacle barrier (``time_varying``, ``time_invariant``, ``none``).
        max_thrust: Upper bound of the total thrust ``u1`` (N; ``None``: unlimited).
        max_tilt: Roll bound of the attitude layer's tilt barrier (rad), if any.
        position_max_tilt: Tilt bound of the position layer's ``φ_d`` (rad), if any.
        outcome: The flight's outcome (``goal_reached``, ``collision``, ...), if known.
        collided_with: What a collision hit (``obstacle[j]``, ``ground``, ...), if any.
        replans: The planner's plans in the order it made them, ``(t, K×2 vertices)``
            each (the last is the plan flown to the end); drawn faint, and the animation
            shows the one current at each frame.
    """

    arena: tuple[float, float, float, float] | None = (0.0, 10.0, 0.0, 10.0)
    start: tuple[float, float] = (0.0, 0.0)
    goal: tuple[float, float] = (0.0, 0.0)
    obstacle_radii: tuple[float, ...] = ()
    safety_radii: tuple[float, ...] = ()
    obstacle_shapes: tuple[Shape, ...] = ()
    vehicle_radius: float = 0.1
    reference_path: Array | None = field(default=None, compare=False)
    reference_times: Array | None = field(default=None, compare=False)
    title: str = ""
    obstacle_names: tuple[str, ...] = ()
    cbf_alpha: float | None = None
    cbf_beta: float | None = None
    barrier: str = ""
    max_thrust: float | None = None
    max_tilt: float | None = None
    position_max_tilt: float | None = None
    outcome: str = ""
    collided_with: str = ""
    replans: tuple[tuple[float, Array], ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if self.obstacle_shapes and not self.obstacle_radii:
            object.__setattr__(
                self, "obstacle_radii", tuple(s.bound for s in self.obstacle_shapes)
            )
        n = len(self.obstacle_radii)
        if not self.obstacle_shapes:
            object.__setattr__(self, "obstacle_shapes", tuple(Disc(r) for r in self.obstacle_radii))
        if len(self.obstacle_shapes) != n:
            raise ValueError(
                f"obstacle_shapes has {len(self.obstacle_shapes)} entries for {n} obstacles"
            )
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
        if self.reference_times is not None:
            times = np.asarray(self.reference_times, dtype=float)
            if self.reference_path is None or times.shape != (len(self.reference_path),):
                raise ValueError("reference_times needs a reference_path with one point per time")
            object.__setattr__(self, "reference_times", times)
        plans = []
        for t, pts in self.replans:
            arr = np.asarray(pts, dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise ValueError(f"a replan must be K×2, got shape {arr.shape}")
            plans.append((float(t), arr))
        object.__setattr__(self, "replans", tuple(plans))

    def plan_at(self, t: float) -> Array | None:
        """The planner's plan current at ``t`` (the last one made by then; ``None``: no
        replans, or none made yet)."""
        current = None
        for t_k, pts in self.replans:
            if t_k <= t + 1e-9:
                current = pts
        return current

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles."""
        return len(self.obstacle_radii)

    def obstacle_name(self, j: int) -> str:
        """The legend name of obstacle ``j``."""
        return self.obstacle_names[j] if self.obstacle_names else f"obs {j}"

    def obstacle_label(self, j: int) -> str:
        """``j: name`` (or ``obs j``): the number drawn on the obstacle, and its name."""
        name = self.obstacle_name(j)
        return name if name == f"obs {j}" else f"{j}: {name}"

    def inflation(self, j: int) -> float:
        """How far obstacle ``j``'s safety outline lies outside its shape (m)."""
        return float(self.safety_radii[j] - self.obstacle_radii[j])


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


def clearances(log: RunLog, scene: Scene) -> Array:
    """``T × N`` true-geometry gaps between the vehicle's disc and each obstacle's shape
    (m; negative: a collision), as the metrics measure them."""
    if scene.n_obstacles == 0:
        return np.zeros((len(log), 0))
    oy = np.nan_to_num(np.asarray(log["obs_y"], dtype=float), nan=1e9)
    oz = np.nan_to_num(np.asarray(log["obs_z"], dtype=float), nan=1e9)
    out = gaps(scene.obstacle_shapes, oy, oz, log["y"], log["z"], scene.vehicle_radius)
    out[~(np.isfinite(log["obs_y"]) & np.isfinite(log["obs_z"]))] = np.nan
    return out


def wall_clearance(log: RunLog, scene: Scene) -> Array | None:
    """The smallest gap between the vehicle's disc and the arena's sides over time (m)."""
    if scene.arena is None:
        return None
    y0, y1, z0, z1 = scene.arena
    y, z = log["y"], log["z"]
    sides = np.column_stack([y - y0, y1 - y, z - z0, z1 - z])
    return np.asarray(np.min(sides, axis=1) - scene.vehicle_radius, dtype=float)


def hocbf_condition(log: RunLog, scene: Scene) -> Array | None:
    """``ψ_j = ḧ_j + β ḣ_j + α h_j`` per step and obstacle (``T × N``), from the logged
    ``h_obstacle`` with time derivatives by finite differences (``numpy.gradient``);
    ``None`` when the scene gives no ``(α, β)`` or the log is too short."""
    if scene.cbf_alpha is None or scene.cbf_beta is None or len(log) < 3:
        return None
    t = np.asarray(log["t"], dtype=float)
    h = np.asarray(log["h_obstacle"], dtype=float)
    if h.shape[1] == 0:
        return np.zeros((len(t), 0))
    hd = np.gradient(h, t, axis=0)
    hdd = np.gradient(hd, t, axis=0)
    return np.asarray(hdd + scene.cbf_beta * hd + scene.cbf_alpha * h, dtype=float)


@dataclass(frozen=True)
class Collision:
    """Where a flight ended in a collision: the vehicle's last logged position and time."""

    y: float
    z: float
    t: float
    what: str


def collision_of(log: RunLog, scene: Scene) -> Collision | None:
    """The collision that ended the flight, or ``None``.

    With a known outcome, only ``collision`` counts; otherwise a negative true-geometry
    gap (obstacle or arena side) on the log's last row does. The point is the vehicle's
    position on the last row (the simulator stops on the step that touched)."""
    if scene.outcome and scene.outcome != "collision":
        return None
    what = scene.collided_with
    if not scene.outcome:
        last = clearances(log, scene)[-1] if scene.n_obstacles else np.zeros(0)
        walls = wall_clearance(log, scene)
        hit_obstacle = last.size > 0 and bool(np.nanmin(last) < 0)
        hit_wall = walls is not None and bool(walls[-1] < 0)
        if not (hit_obstacle or hit_wall):
            return None
        if hit_obstacle and not what:
            what = f"obstacle[{int(np.nanargmin(last))}]"
        what = what or "arena side"
    return Collision(float(log["y"][-1]), float(log["z"][-1]), float(log["t"][-1]), what)


def _collision_text(c: Collision, scene: Scene) -> str:
    what = c.what or "?"
    if what.startswith("obstacle[") and what.endswith("]"):
        with contextlib.suppress(ValueError, IndexError):
            j = int(what[9:-1])
            name = scene.obstacle_name(j)
            what = f"obstacle {j}" + ("" if name == f"obs {j}" else f" ({name})")
    return f"collision with {what} at t = {c.t:.2f} s"


def _first_finite(a: Array, b: Array) -> tuple[float, float] | None:
    ok = np.flatnonzero(np.isfinite(a) & np.isfinite(b))
    return None if ok.size == 0 else (float(a[ok[0]]), float(b[ok[0]]))


def _last_finite(a: Array, b: Array) -> tuple[float, float] | None:
    ok = np.flatnonzero(np.isfinite(a) & np.isfinite(b))
    return None if ok.size == 0 else (float(a[ok[-1]]), float(b[ok[-1]]))


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(start, stop)`` row ranges where ``mask`` holds."""
    if mask.size == 0:
        return []
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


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


def _mark_collision_time(ax: Axes, collision: Collision | None, label: bool = False) -> None:
    if collision is not None:
        ax.axvline(
            collision.t,
            color=COLLISION_COLOR,
            linewidth=1.4,
            linestyle="-",
            label="collision" if label else "_nolegend_",
            gid="collision-time",
        )


def robust_limits(values: Array, pad: float = 0.15) -> tuple[tuple[float, float], bool]:
    """Axis limits of a series: its full range, or, when a few extreme samples (such as
    the ``t = 0`` transient) stretch it more than :data:`ROBUST_RATIO` times its
    0.5-99.5 percentile range, that range; each padded by ``pad`` of its width. Returns the
    limits and whether samples fall outside them."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return (-1.0, 1.0), False
    lo, hi = float(np.min(x)), float(np.max(x))
    r_lo, r_hi = (float(v) for v in np.percentile(x, [0.5, 99.5]))
    clipped = (hi - lo) > ROBUST_RATIO * max(r_hi - r_lo, 1e-300) and r_hi > r_lo
    if clipped:
        lo, hi = r_lo, r_hi
    width = hi - lo if hi > lo else max(abs(hi), 1e-12)
    return (lo - pad * width, hi + pad * width), clipped


#: The start-up transient: the first this many seconds of a flight (s).
TRANSIENT_WINDOW = 0.3


def transient_limits(
    t: Array, values: Array, window: float = TRANSIENT_WINDOW, pad: float = 0.1
) -> tuple[tuple[float, float], bool]:
    """Axis limits of a series set by its values after the first ``window`` s, so that a
    start-up transient (such as ``u2`` at ``t = 0``) does not flatten the rest; returns the
    limits and whether samples of the transient fall outside them. Flights too short to
    have a rest fall back to :func:`robust_limits`."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(values, dtype=float)
    rest = x[(t >= t[0] + window) & np.isfinite(x)] if len(t) else x[:0]
    if rest.size < 10:
        return robust_limits(x, pad)
    lo, hi = float(np.min(rest)), float(np.max(rest))
    width = hi - lo if hi > lo else max(abs(hi), 1e-12)
    lim = (lo - pad * width, hi + pad * width)
    head = x[(t < t[0] + window) & np.isfinite(x)]
    clipped = bool(head.size and (np.min(head) < lim[0] or np.max(head) > lim[1]))
    return lim, clipped


def _limit_lines(
    ax: Axes, levels: Sequence[tuple[float, str, str]], data_lim: tuple[float, float]
) -> None:
    """Horizontal lines at bounds ``(value, label, linestyle)``; the axis keeps
    ``data_lim`` widened to the bounds that lie near it (within half its width), and the
    bounds beyond are named in a note instead."""
    lo, hi = data_lim
    width = hi - lo
    off: list[str] = []
    for value, label, style in levels:
        if not math.isfinite(value):
            continue
        ax.axhline(value, color=LIMIT_COLOR, linestyle=style, linewidth=1.0, label=label,
                   gid="limit")
        if lo - 0.5 * width <= value <= hi + 0.5 * width:
            lo, hi = min(lo, value - 0.05 * width), max(hi, value + 0.05 * width)
        elif not label.startswith("_"):
            off.append(f"{label} {'↑' if value > hi else '↓'}")
    ax.set_ylim(lo, hi)
    if off:
        ax.text(0.99, 0.03, "off scale: " + "; ".join(off), transform=ax.transAxes, ha="right",
                va="bottom", fontsize=7, color=LIMIT_COLOR,
                bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none"})


# --------------------------------------------------------------------------- titles


def wrap_title(text: str, width: int = 60) -> str:
    """``text`` broken into lines of at most ``width`` characters."""
    return "\n".join(textwrap.wrap(text, width)) or text


def _fits(text: Text, fig: Figure) -> bool:
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    box = text.get_window_extent(renderer)
    return bool(box.x0 >= 0 and box.x1 <= fig.bbox.width)


def fit_suptitle(fig: Figure, text: str, fontsize: float = 12.0) -> Text | None:
    """Set ``text`` as the figure's title, wrapped so that every line fits inside the
    figure's width (measured with the Agg renderer)."""
    if not text:
        return None
    width = max(20, int(fig.get_figwidth() * 72.0 / (0.55 * fontsize)))
    title = fig.suptitle(wrap_title(text, width), fontsize=fontsize)
    while not _fits(title, fig) and width > 12:
        width = int(width * 0.85)
        title.set_text(wrap_title(text, width))
    return title


def fit_axes_title(ax: Axes, text: str, fontsize: float = 11.0) -> None:
    """Set ``text`` as the axes' title, wrapped to the axes' width."""
    fig = ax.get_figure(root=True)
    inches = ax.get_position().width * (fig.get_figwidth() if isinstance(fig, Figure) else 6.0)
    width = max(20, int(inches * 72.0 / (0.55 * fontsize)))
    ax.set_title(wrap_title(text, width), fontsize=fontsize)


# --------------------------------------------------------------------------- shapes


def safety_outline(shape: Shape, centre: tuple[float, float], inflation: float) -> Array:
    """The boundary of the set within ``inflation`` of ``shape`` centred at ``centre``, as
    a closed ``K×2`` polyline: the offset curve ``p(θ) + inflation · n(θ)`` of the shape's
    boundary points ``p`` and outward unit normals ``n``."""
    theta = np.linspace(0.0, 2.0 * math.pi, OUTLINE_POINTS + 1)
    if isinstance(shape, EllipseShape):
        a, b = shape.semi_axes
        ca, sa = math.cos(shape.angle), math.sin(shape.angle)
        ex, ez = a * np.cos(theta), b * np.sin(theta)
        nx, nz = np.cos(theta) / a, np.sin(theta) / b
        norm = np.hypot(nx, nz)
        ox, oz = ex + inflation * nx / norm, ez + inflation * nz / norm
        pts = np.column_stack([ca * ox - sa * oz, sa * ox + ca * oz])
    else:
        r = shape.radius + inflation
        pts = np.column_stack([r * np.cos(theta), r * np.sin(theta)])
    return np.asarray(pts + np.asarray(centre, dtype=float)[None, :], dtype=float)


def shape_patch(shape: Shape, centre: tuple[float, float], **kwargs: Any) -> Circle | Ellipse:
    """A patch of the shape: a :class:`~matplotlib.patches.Circle` for a disc, an
    :class:`~matplotlib.patches.Ellipse` (width ``2a``, height ``2b``, angle in degrees)
    for an ellipse."""
    if isinstance(shape, EllipseShape):
        a, b = shape.semi_axes
        return Ellipse(centre, 2.0 * a, 2.0 * b, angle=math.degrees(shape.angle), **kwargs)
    return Circle(centre, shape.radius, **kwargs)


def safety_patch(
    shape: Shape, centre: tuple[float, float], inflation: float, **kwargs: Any
) -> Circle | Polygon:
    """The safety outline as a patch: a circle of radius ``r + inflation`` for a disc, the
    offset polygon of :func:`safety_outline` for an ellipse."""
    if isinstance(shape, EllipseShape):
        return Polygon(safety_outline(shape, centre, inflation), closed=True, **kwargs)
    return Circle(centre, shape.radius + inflation, **kwargs)


def move_patch(
    patch: Artist, shape: Shape, centre: tuple[float, float], inflation: float | None = None
) -> None:
    """Move a patch made by :func:`shape_patch` (``inflation`` None) or
    :func:`safety_patch` to ``centre``."""
    if isinstance(patch, Polygon):
        assert inflation is not None
        patch.set_xy(safety_outline(shape, centre, inflation))
    elif isinstance(patch, Circle | Ellipse):
        patch.set_center(centre)


# --------------------------------------------------------------------------- trajectory


def draw_arena(ax: Axes, scene: Scene) -> None:
    """The arena as a box outline."""
    if scene.arena is None:
        return
    y0, y1, z0, z1 = scene.arena
    ax.add_patch(
        Rectangle(
            (y0, z0), y1 - y0, z1 - z0, fill=False, edgecolor="black", linewidth=1.5, zorder=1,
            gid="arena",
        )
    )


def draw_obstacles_at(
    ax: Axes, scene: Scene, centres: list[tuple[float, float] | None], *, labels: bool = True
) -> tuple[list[Circle | Ellipse], list[Circle | Polygon], list[Text]]:
    """Obstacles as filled shapes (disc or ellipse) with their safety outline dashed and
    their number, at the given centres.

    Returns the shape patches (gids ``obstacle-j``), the safety outlines (``safety-j``)
    and the number labels (``label-j``, empty unless ``labels``); an obstacle whose centre
    is ``None`` is drawn hidden at the origin.
    """
    bodies: list[Circle | Ellipse] = []
    rings: list[Circle | Polygon] = []
    texts: list[Text] = []
    for j, c in enumerate(centres):
        color = obstacle_color(j)
        xy = c if c is not None else (0.0, 0.0)
        shape = scene.obstacle_shapes[j]
        body = shape_patch(
            shape, xy, facecolor=color, edgecolor=color, alpha=OBSTACLE_ALPHA, linewidth=1.0,
            zorder=3, gid=f"obstacle-{j}",
        )
        ring = safety_patch(
            shape, xy, scene.inflation(j), fill=False, edgecolor=color, linestyle="--",
            linewidth=1.0, zorder=3, gid=f"safety-{j}",
        )
        for patch in (body, ring):
            patch.set_visible(c is not None)
            ax.add_patch(patch)
        if labels:
            text = ax.text(
                xy[0], xy[1], str(j), ha="center", va="center", fontsize=8, fontweight="bold",
                zorder=4, color="black", gid=f"label-{j}", clip_on=True,
            )
            text.set_visible(c is not None)
            texts.append(text)
        bodies.append(body)
        rings.append(ring)
    return bodies, rings, texts


def draw_markers(ax: Axes, scene: Scene) -> None:
    """Start, goal and reference path."""
    if scene.reference_path is not None:
        ref = scene.reference_path
        ax.plot(ref[:, 0], ref[:, 1], "k--", linewidth=1.2, zorder=2, gid="reference-path")
    for k, (_, pts) in enumerate(scene.replans[:-1]):  # superseded plans (the last: above)
        ax.plot(pts[:, 0], pts[:, 1], color="tab:purple", linestyle=":", linewidth=1.0,
                alpha=0.6, zorder=2, gid=f"replan-{k}")
    ax.plot(*scene.start, marker="o", color="tab:green", markersize=9, markeredgecolor="black",
            linestyle="none", zorder=6, gid="start")
    ax.plot(*scene.goal, marker="*", color="gold", markersize=15, markeredgecolor="black",
            linestyle="none", zorder=6, gid="goal")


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


def frame_plane(ax: Axes, scene: Scene, y: Array, z: Array, title: str = "") -> None:
    """The plane's frame: :func:`set_plane_limits`, the axes ``y [m]`` and ``z [m]``, a
    light grid, and ``title`` if given."""
    set_plane_limits(ax, scene, y, z)
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.25)


def _in_view(ax: Axes, centre: tuple[float, float], radius: float) -> bool:
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    y, z = centre
    return x0 - radius < y < x1 + radius and y0 - radius < z < y1 + radius


def time_step(duration: float, ticks: int = 6) -> float:
    """A round time step giving at most about ``ticks`` ticks over ``duration`` s."""
    for step in (0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0):
        if duration / step <= ticks:
            return step
    return max(1.0, duration / ticks)


def _tick_rows(t: Array, step: float) -> NDArray[np.intp]:
    marks = np.arange(math.ceil(t[0] / step) * step, t[-1] + 1e-9, step)
    return np.unique(np.searchsorted(t, marks - 1e-9).clip(0, len(t) - 1))


#: Time-tick labels closer than this (m) to one already placed are left out.
LABEL_SPACING = 0.45


def _spread(
    y: Array, z: Array, rows: NDArray[np.intp], spacing: float = LABEL_SPACING
) -> list[int]:
    """The rows whose tick labels stay ``spacing`` apart from every label kept before."""
    kept: list[int] = []
    for k in rows:
        if all(math.hypot(y[k] - y[m], z[k] - z[m]) >= spacing for m in kept):
            kept.append(int(k))
    return kept


def draw_obstacle_motion(
    ax: Axes, log: RunLog, j: int, step: float, color: str, *, tick_labels: bool = True
) -> None:
    """A moving obstacle's path (dotted, gid ``obstacle-path-j``), two direction arrows
    (``obstacle-arrow-j``) and time ticks every ``step`` s (``obstacle-ticks-j``)."""
    t = np.asarray(log["t"], dtype=float)
    oy, oz = np.asarray(log["obs_y"])[:, j], np.asarray(log["obs_z"])[:, j]
    ax.plot(oy, oz, linestyle=":", color=color, linewidth=1.5, zorder=2,
            gid=f"obstacle-path-{j}")
    ok = np.flatnonzero(np.isfinite(oy) & np.isfinite(oz))
    if ok.size < 2:
        return
    for frac in (0.3, 0.7):
        k = int(ok[int(frac * (ok.size - 1))])
        k2 = min(k + max(1, ok.size // 50), int(ok[-1]))
        if math.hypot(oy[k2] - oy[k], oz[k2] - oz[k]) < 1e-9:
            continue
        ax.add_patch(FancyArrowPatch(
            (oy[k], oz[k]), (oy[k2], oz[k2]), arrowstyle="-|>", mutation_scale=14, color=color,
            linewidth=1.2, zorder=4, gid=f"obstacle-arrow-{j}",
        ))
    rows = _tick_rows(t, step)
    rows = rows[np.isfinite(oy[rows]) & np.isfinite(oz[rows])]
    ax.plot(oy[rows], oz[rows], linestyle="none", marker="o", markersize=3.5, color=color,
            markeredgecolor="black", markeredgewidth=0.5, zorder=4, gid=f"obstacle-ticks-{j}")
    if tick_labels:
        for k in _spread(oy, oz, rows):
            ax.annotate(f"{t[k]:g} s", (oy[k], oz[k]), xytext=(3, -8), textcoords="offset points",
                        fontsize=6, color=color, zorder=4, annotation_clip=True)


class _GradientHandler(HandlerBase):
    """A legend key for a path coloured by time: a short line in the path's colormap."""

    def __init__(self, cmap: Any, segments: int = 8) -> None:
        super().__init__()
        self.cmap = cmap
        self.segments = segments

    def create_artists(
        self, legend: Legend, orig_handle: Artist, xdescent: float, ydescent: float,
        width: float, height: float, fontsize: float, trans: Transform,
    ) -> list[Artist]:
        """The colormapped key."""
        x = np.linspace(-xdescent, width - xdescent, self.segments + 1)
        yv = np.full_like(x, 0.5 * height - ydescent)
        pts = np.column_stack([x, yv])
        lc = LineCollection(list(np.stack([pts[:-1], pts[1:]], axis=1)), cmap=self.cmap,
                            norm=Normalize(0, self.segments - 1), linewidth=2.0, transform=trans)
        lc.set_array(np.arange(self.segments, dtype=float))
        return [lc]


def draw_vehicle_path(
    ax: Axes, log: RunLog, *, color_by_time: bool, color: str = VEHICLE_COLOR,
    gid: str = "vehicle-path", label: str = "vehicle path",
) -> LineCollection | Line2D:
    """The vehicle's path: a line collection coloured by time, or a plain line."""
    y, z, t = log["y"], log["z"], log["t"]
    if color_by_time and len(y) > 1:
        pts = np.column_stack([y, z])
        segments = list(np.stack([pts[:-1], pts[1:]], axis=1))
        lc = LineCollection(segments, cmap=PATH_CMAP, norm=Normalize(float(t[0]), float(t[-1])),
                            linewidth=2.0, zorder=5, gid=gid, label=label)
        lc.set_array(0.5 * (t[:-1] + t[1:]))
        ax.add_collection(lc)
        return lc
    (line,) = ax.plot(y, z, color=color, linewidth=2.0, zorder=5, gid=gid, label=label)
    return line


def draw_collision(ax: Axes, scene: Scene, c: Collision, color: str = COLLISION_COLOR) -> None:
    """The collision: an ✕ at the vehicle's last position (gid ``collision``) and its
    disc outline (``collision-disc``)."""
    ax.add_patch(Circle((c.y, c.z), scene.vehicle_radius, fill=False, edgecolor=color,
                        linewidth=1.5, zorder=7, gid="collision-disc"))
    ax.plot([c.y], [c.z], marker="X", markersize=13, color=color, markeredgecolor="black",
            linestyle="none", zorder=8, gid="collision", label=_collision_text(c, scene))


def _closest_rows(log: RunLog, scene: Scene, moving: NDArray[np.bool_]) -> dict[int, int]:
    gap = clearances(log, scene)
    out: dict[int, int] = {}
    for j in np.flatnonzero(moving):
        if np.any(np.isfinite(gap[:, j])):
            out[int(j)] = int(np.nanargmin(gap[:, j]))
    return out


def draw_trajectory(
    ax: Axes, log: RunLog, scene: Scene, *, color_by_time: bool = True, legend: bool = True
) -> LineCollection | Line2D:
    """The flight in the plane (paper: *Trajectory*), into ``ax``.

    Draws the arena; each static obstacle (filled disc or ellipse, safety outline dashed,
    its number); each moving obstacle the same way where it came closest to the vehicle
    (true geometry), with the vehicle's position then marked (gid ``closest-j``), its path
    dotted with direction arrows and time ticks (the vehicle's path carries the same ticks,
    gid ``vehicle-ticks``) and its final position faint (``obstacle-final-j``); the
    reference path (dashed black), start and goal; the vehicle path (gid ``vehicle-path``),
    coloured by time or plain; and a collision (✕ at the last logged position). Returns
    the vehicle-path artist (a colorbar can be attached to the collection).
    """
    check_log(log, scene)
    y, z, t = log["y"], log["z"], log["t"]
    oy, oz, moving = obstacle_tracks(log)
    draw_arena(ax, scene)
    centres = [_first_finite(oy[:, j], oz[:, j]) for j in range(scene.n_obstacles)]
    closest = _closest_rows(log, scene, moving)
    for j, k in closest.items():
        centres[j] = (float(oy[k, j]), float(oz[k, j]))
        ax.plot([y[k]], [z[k]], marker="o", markersize=6, color=obstacle_color(j),
                markeredgecolor="black", linestyle="none", zorder=6, gid=f"closest-{j}")
    draw_obstacles_at(ax, scene, centres)
    duration = float(t[-1] - t[0])
    step = time_step(duration, 6 if np.count_nonzero(moving) <= 4 else 4)
    finals: list[int] = []
    for jj in np.flatnonzero(moving):
        j = int(jj)
        color = obstacle_color(j)
        draw_obstacle_motion(ax, log, j, step, color, tick_labels=len(closest) <= 4)
        end = _last_finite(oy[:, j], oz[:, j])
        if end is not None:
            patch = shape_patch(scene.obstacle_shapes[j], end, facecolor=color, edgecolor=color,
                                alpha=FINAL_ALPHA, linestyle=":", zorder=2,
                                gid=f"obstacle-final-{j}")
            ax.add_patch(patch)
            finals.append(j)
    draw_markers(ax, scene)
    artist = draw_vehicle_path(ax, log, color_by_time=color_by_time)
    if np.any(moving) and len(t) > 1:
        rows = _tick_rows(t, step)
        ax.plot(y[rows], z[rows], linestyle="none", marker="o", markersize=3.5, color="white",
                markeredgecolor="black", markeredgewidth=0.8, zorder=6, gid="vehicle-ticks")
        for k in _spread(y, z, rows):
            ax.annotate(f"{t[k]:g} s", (y[k], z[k]), xytext=(-3, 4), textcoords="offset points",
                        fontsize=6, ha="right", color="black", zorder=6)
    collision = collision_of(log, scene)
    if collision is not None:
        draw_collision(ax, scene, collision)
    frame_plane(ax, scene, y, z, "Trajectory")
    shown_finals = [
        j for j in finals
        if _in_view(ax, _last_finite(oy[:, j], oz[:, j]) or (0.0, 0.0), scene.obstacle_radii[j])
    ]
    if legend:
        trajectory_legend(ax, scene, artist, moving, shown_finals, collision)
    return artist


def trajectory_legend(
    ax: Axes, scene: Scene, path: LineCollection | Line2D, moving: NDArray[np.bool_],
    shown_finals: Sequence[int], collision: Collision | None,
) -> Legend:
    """The trajectory's legend, under the axes; every key is styled as the artist it names
    (the path's colour or colormap, each obstacle's colour and alpha)."""
    handles: list[Any] = []
    handler_map: dict[Any, HandlerBase] = {}
    if isinstance(path, LineCollection):
        key = Line2D([], [], linewidth=2, label="vehicle path (colour: time)")
        handler_map[key] = _GradientHandler(path.get_cmap())
        handles.append(key)
    else:
        handles.append(Line2D([], [], color=path.get_color(), linewidth=2, label="vehicle path"))
    handles.append(Line2D([], [], marker="o", color="tab:green", markeredgecolor="black",
                          linestyle="none", label="start"))
    handles.append(Line2D([], [], marker="*", color="gold", markersize=12,
                          markeredgecolor="black", linestyle="none", label="goal"))
    if scene.reference_path is not None:
        handles.append(Line2D([], [], color="black", linestyle="--", label="reference path"))
    movers = [int(j) for j in np.flatnonzero(moving)]
    for j in range(scene.n_obstacles):
        color = obstacle_color(j)
        handles.append(Patch(facecolor=color, edgecolor=color, alpha=OBSTACLE_ALPHA,
                             label=scene.obstacle_label(j)))
    if movers:
        c0 = obstacle_color(movers[0])
        handles.append(Line2D([], [], marker="o", markersize=6, color=c0,
                              markeredgecolor="black", linestyle="none",
                              label="moving: drawn at closest approach, ● the vehicle then"))
    if scene.n_obstacles:
        c0 = obstacle_color(movers[0] if movers else 0)
        handles.append(Line2D([], [], color=c0, linestyle="--", linewidth=1.0,
                              label="safety outline (+ vehicle radius + margin)"))
    if movers:
        c0 = obstacle_color(movers[0])
        handles.append(Line2D([], [], color=c0, linestyle=":", linewidth=1.5, marker="o",
                              markersize=3.5, markeredgecolor="black", markeredgewidth=0.5,
                              label="obstacle path, time ticks"))
        handles.append(Line2D([], [], linestyle="none", marker="o", markersize=3.5,
                              color="white", markeredgecolor="black",
                              label="vehicle at the tick times"))
    if shown_finals:
        c1 = obstacle_color(shown_finals[0])
        handles.append(Patch(facecolor=c1, edgecolor=c1, alpha=FINAL_ALPHA, linestyle=":",
                             label="obstacle (end)"))
    if collision is not None:
        handles.append(Line2D([], [], marker="X", markersize=10, color=COLLISION_COLOR,
                              markeredgecolor="black", linestyle="none",
                              label=_collision_text(collision, scene)))
    return ax.legend(handles=handles, handler_map=handler_map, loc="upper center",
                     bbox_to_anchor=(0.5, -0.1), ncol=3 if len(handles) < 16 else 4,
                     fontsize=7, frameon=False, columnspacing=1.0, handlelength=1.8)


def trajectory_figure(log: RunLog, scene: Scene, *, color_by_time: bool = True) -> Figure:
    """The flight in the ``(y, z)`` plane with the obstacles (paper Figs. 4-5, 7-9, left).

    See :func:`draw_trajectory`; with ``color_by_time`` a colorbar gives the time.
    """
    extra = max(0, scene.n_obstacles - 6) * 0.12
    fig = new_figure((7.0, 7.6 + extra), layout="constrained")
    ax = fig.add_subplot()
    artist = draw_trajectory(ax, log, scene, color_by_time=color_by_time)
    if isinstance(artist, LineCollection):
        fig.colorbar(artist, ax=ax, label="time [s]", shrink=0.8, pad=0.02)
    fit_suptitle(fig, scene.title, fontsize=11)
    return fig


# --------------------------------------------------------------------------- time series


def draw_positions(ax: Axes, log: RunLog, scene: Scene) -> None:
    """``y(t)`` and ``z(t)`` with the goal coordinates dashed and the reference trajectory
    ``y_ref(t)``, ``z_ref(t)`` dash-dotted (paper: *Position vs Time*)."""
    t = log["t"]
    ax.plot(t, log["y"], color=Y_COLOR, label="y")
    ax.plot(t, log["z"], color=Z_COLOR, label="z")
    if scene.reference_times is not None and scene.reference_path is not None:
        rt, ref = scene.reference_times, scene.reference_path
        ax.plot(rt, ref[:, 0], color=Y_COLOR, linestyle="-.", linewidth=1.0, alpha=0.8,
                label=r"$y_{ref}$", gid="reference-y")
        ax.plot(rt, ref[:, 1], color=Z_COLOR, linestyle="-.", linewidth=1.0, alpha=0.8,
                label=r"$z_{ref}$", gid="reference-z")
    # interleaved dashes: both goal lines stay visible when the goal's y and z are equal
    ax.axhline(scene.goal[0], color=Y_COLOR, linestyle=(0, (4, 4)), linewidth=1.2, label="goal y")
    ax.axhline(scene.goal[1], color=Z_COLOR, linestyle=(4, (4, 4)), linewidth=1.2, label="goal z")
    collision = collision_of(log, scene)
    _mark_collision_time(ax, collision, label=True)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position [m]")
    ax.set_title("Position vs time")
    ax.legend(fontsize=8, ncol=3, loc="best")
    _finish_time_axis(ax, t)


def states_figure(log: RunLog, scene: Scene) -> Figure:
    """Position ``y, z`` vs time with the goal and the reference, and the speed components
    below it."""
    check_log(log, scene)
    fig = new_figure((8.0, 5.8), layout="constrained")
    ax_p, ax_v = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
    draw_positions(ax_p, log, scene)
    ax_p.set_xlabel("")
    t = log["t"]
    ax_v.plot(t, log["vy"], color=Y_COLOR, label="$v_y$")
    ax_v.plot(t, log["vz"], color=Z_COLOR, label="$v_z$")
    ax_v.axhline(0.0, color="black", linewidth=0.6)
    _mark_collision_time(ax_v, collision_of(log, scene))
    ax_v.set_xlabel("time [s]")
    ax_v.set_ylabel("velocity [m/s]")
    ax_v.legend(fontsize=8, ncol=2, loc="best")
    _finish_time_axis(ax_v, t)
    fit_suptitle(fig, scene.title)
    return fig


def tilt_bound(log: RunLog, scene: Scene) -> float | None:
    """The attitude layer's roll bound ``φ_max`` (rad): read back from the logged tilt
    barrier ``h_tilt = φ_max² - φ²`` where it is logged, else the scene's."""
    h = np.asarray(log["h_tilt"], dtype=float)
    phi = np.asarray(log["phi"], dtype=float)
    ok = np.isfinite(h) & (h != 0)
    if np.any(ok):
        return float(np.sqrt(np.median(h[ok] + phi[ok] ** 2)))
    return scene.max_tilt


def draw_controls(axes: tuple[Axes, Axes, Axes], log: RunLog, scene: Scene | None = None) -> None:
    """Roll ``φ`` with ``φ_d`` (deg) and the tilt bounds, thrust ``u1`` with ``u1d`` (N)
    and its bounds, and moment ``u2`` (N·m), one per axes (paper: *Orientation & Control vs
    Time*). Rotor saturation is shaded. ``u2``'s axis is set on its robust range, so that
    the ``t = 0`` transient does not flatten the signal; clipped extremes are noted."""
    scene = scene or Scene(obstacle_radii=tuple(0.0 for _ in range(log["obs_y"].shape[1])))
    ax_phi, ax_u1, ax_u2 = axes
    t = log["t"]
    sat = np.asarray(log["saturated"], dtype=bool)
    collision = collision_of(log, scene) if scene.n_obstacles == log["obs_y"].shape[1] else None
    phi_deg, phi_d_deg = np.degrees(log["phi"]), np.degrees(log["phi_d"])
    ax_phi.plot(t, phi_deg, color="tab:purple", linewidth=1.6, label=r"$\phi$")
    ax_phi.plot(t, phi_d_deg, color="black", linestyle="--", linewidth=1.0,
                label=r"$\phi_d$ (desired)")
    ax_phi.set_ylabel("roll [deg]")
    ax_phi.set_title("Orientation & control vs time")
    lim, _ = robust_limits(np.concatenate([phi_deg, phi_d_deg]), pad=0.1)
    levels: list[tuple[float, str, str]] = []
    phi_max = tilt_bound(log, scene)
    if phi_max is not None:
        d = math.degrees(phi_max)
        levels += [(d, rf"$\pm\phi_{{max}}$ = {d:.0f}° (attitude)", ":"), (-d, "_nolegend_", ":")]
    if scene.position_max_tilt is not None:
        d = math.degrees(scene.position_max_tilt)
        levels += [(d, rf"$\pm$ tilt bound {d:.0f}° (position)", "-."), (-d, "_nolegend_", "-.")]
    _limit_lines(ax_phi, levels, lim)

    ax_u1.plot(t, log["u1"], color="tab:green", linewidth=1.6, label=r"$u_1$")
    ax_u1.plot(t, log["u1d"], color="black", linestyle="--", linewidth=1.0,
               label=r"$u_{1d}$ (desired)")
    ax_u1.set_ylabel("thrust [N]")
    lim, _ = robust_limits(np.concatenate([log["u1"], log["u1d"]]), pad=0.1)
    levels = [(0.0, r"$u_1$ bounds", ":")]
    if scene.max_thrust is not None and math.isfinite(scene.max_thrust):
        levels = [(0.0, "_nolegend_", ":"),
                  (scene.max_thrust, rf"$u_1$ bounds [0, {scene.max_thrust:.2f}] N", ":")]
    _limit_lines(ax_u1, levels, lim)

    u2 = np.asarray(log["u2"], dtype=float)
    ax_u2.plot(t, u2, color="tab:brown", linewidth=1.2, label=r"$u_2$", gid="u2")
    (lo, hi), clipped = transient_limits(t, u2)
    ax_u2.set_ylim(lo, hi)
    if clipped:
        head = t < t[0] + TRANSIENT_WINDOW
        peak = float(np.nanmax(np.abs(u2[head])))
        ax_u2.text(
            0.99, 0.03,
            f"start-up transient clipped: |u2| up to {peak:.3g} N·m "
            f"for t < {t[0] + TRANSIENT_WINDOW:g} s",
            transform=ax_u2.transAxes, ha="right", va="bottom", fontsize=7, gid="u2-clipped",
            bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none"},
        )
    ax_u2.set_ylabel("moment [N·m]")
    ax_u2.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    ax_u2.set_xlabel("time [s]")
    for k, ax in enumerate(axes):
        _shade(ax, t, sat, "tab:red", "rotor saturated" if k == 0 else "_nolegend_")
        _mark_collision_time(ax, collision, label=k == 0)
        ax.legend(fontsize=7, loc="upper right", ncol=3)
        _finish_time_axis(ax, t)


def controls_figure(log: RunLog, scene: Scene) -> Figure:
    """Orientation and controls vs time: ``φ`` and ``φ_d``, ``u1`` with ``u1d``, ``u2``."""
    check_log(log, scene)
    fig = new_figure((8.0, 7.4), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    draw_controls((axes[0], axes[1], axes[2]), log, scene)
    for ax in axes[:2]:
        ax.set_xlabel("")
    fit_suptitle(fig, scene.title)
    return fig


def _four_panel_figure(
    log: RunLog,
    scene: Scene,
    size: tuple[float, float],
    height_ratios: list[int],
    draw: Callable[[tuple[Axes, Axes, Axes, Axes], RunLog, Scene], None],
) -> Figure:
    """A figure of four panels stacked on one time axis (heights in ``height_ratios``),
    filled by ``draw`` and titled with the scene's title."""
    check_log(log, scene)
    fig = new_figure(size, layout="constrained")
    axes = fig.subplots(4, 1, sharex=True, height_ratios=height_ratios)
    draw((axes[0], axes[1], axes[2], axes[3]), log, scene)
    fit_suptitle(fig, scene.title)
    return fig


def _h_units(scene: Scene) -> str:
    kinds = {isinstance(s, EllipseShape) for s in scene.obstacle_shapes}
    if kinds == {True}:
        return r"$h_j = d(p, E_j) - R_j$ [m]"
    if kinds == {False, True}:
        return r"$h_j$ [disc: m², ellipse: m]"
    return r"$h_j = \|p-o_j\|^2 - R_j^2$ [m²]"


def _obstacle_legend(ax: Axes, n: int) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  ncol=max(1, 1 + (n - 1) // 10))


def draw_certificates(axes: tuple[Axes, Axes, Axes, Axes], log: RunLog, scene: Scene) -> None:
    """Certificates vs time, into four axes: the CLFs ``V_p`` and ``V_o`` (log scale), each
    obstacle's CBF ``h_j`` as the controller defines it (disc: ``|p - o_j|² - R_j²``;
    ellipse: the distance to it minus the inflation; symmetric-log scale, linear within 1
    of the boundary ``h = 0``), and the smallest wall barrier (m) with the tilt barrier
    ``φ_max² - φ²`` (rad², right axis). Times when a CBF slack was non-zero (a relaxed
    safety constraint) are shaded red; a collision is marked."""
    ax_vp, ax_vo, ax_h, ax_w = axes
    t = log["t"]
    collision = collision_of(log, scene)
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
        _mark_collision_time(ax, collision, label=True)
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
            ax_h.plot(t, hj, color=obstacle_color(j), linewidth=1.3,
                      label=f"{scene.obstacle_label(j)} (min {np.nanmin(hj):.3g})")
    ax_h.axhline(0.0, color="black", linewidth=1.0, linestyle="--")
    ax_h.set_yscale("symlog", linthresh=1.0)
    ax_h.set_ylabel(_h_units(scene))
    ax_h.set_title("Control barrier functions")
    _shade(ax_h, t, relaxed, "tab:red", "CBF relaxed (slack > 0)")
    _mark_collision_time(ax_h, collision)
    _finish_time_axis(ax_h, t)
    _obstacle_legend(ax_h, h.shape[1])

    walls = np.asarray(log["h_wall"], dtype=float)
    finite_rows = np.any(np.isfinite(walls), axis=1)
    if np.any(finite_rows):
        w_min = np.full(len(t), np.nan)
        w_min[finite_rows] = np.nanmin(walls[finite_rows], axis=1)
        ax_w.plot(t, w_min, color="black", linewidth=1.3,
                  label=f"nearest wall (min {np.nanmin(w_min):.3g} m)")
    ax_w.axhline(0.0, color="black", linewidth=1.0, linestyle="--")
    ax_w.set_ylabel(r"$h_{wall}$ [m]")
    ax_w.set_xlabel("time [s]")
    _shade(ax_w, t, relaxed, "tab:red", "CBF relaxed (slack > 0)")
    _mark_collision_time(ax_w, collision)
    _finish_time_axis(ax_w, t)
    handles, labels = ax_w.get_legend_handles_labels()
    tilt = np.asarray(log["h_tilt"], dtype=float)
    anchor = (1.01, 1.0)
    if np.any(np.isfinite(tilt) & (tilt != 0)):
        ax_t = ax_w.twinx()
        (line,) = ax_t.plot(t, tilt, color="tab:red", linewidth=1.0, alpha=0.8,
                            label=r"tilt $\phi_{max}^2-\phi^2$ (right)")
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
    return _four_panel_figure(log, scene, (11.0, 9.0), [2, 2, 3, 2], draw_certificates)


# --------------------------------------------------------------------------- safety


#: Rows of the QP timeline: (label, log column, code -> (colour, legend name)).
STATUS_STYLE = {1: ("tab:orange", "QP infeasible"), 2: ("black", "QP failed")}
FALLBACK_STYLE = {1: ("gold", "fallback: relaxed"), 2: ("tab:red", "fallback: emergency"),
                  3: ("tab:purple", "fallback: backup manoeuvre")}


def _held(values: NDArray[Any], updated: NDArray[np.bool_]) -> NDArray[Any]:
    """Values of the rows where the layer ran, held until its next run."""
    idx = np.where(updated, np.arange(len(values)), 0)
    np.maximum.accumulate(idx, out=idx)
    return values[idx]


def draw_qp_timeline(ax: Axes, log: RunLog) -> None:
    """The QP status and fallback of both layers, and rotor saturation, as coloured bars
    over time (one row each; gids ``timeline-<row>``); green where all was nominal."""
    t = np.asarray(log["t"], dtype=float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    updated = np.asarray(log["position_updated"], dtype=bool)
    if not np.any(updated):
        updated = np.ones(len(t), dtype=bool)
    rows = [
        ("position QP", _held(np.asarray(log["status_p"]), updated), STATUS_STYLE),
        ("position fallback", _held(np.asarray(log["fallback_p"]), updated), FALLBACK_STYLE),
        ("attitude QP", np.asarray(log["status_o"]), STATUS_STYLE),
        ("attitude fallback", np.asarray(log["fallback_o"]), FALLBACK_STYLE),
        ("rotor saturated", np.asarray(log["saturated"], dtype=np.int8),
         {1: ("tab:purple", "rotor saturated")}),
    ]
    seen: dict[str, str] = {}
    for r, (_name, codes, style) in enumerate(rows):
        ax.broken_barh([(float(t[0]), float(t[-1] - t[0]) + dt)], (r - 0.4, 0.8),
                       facecolors="#d9f0d3", edgecolor="none", gid=f"timeline-{r}-ok")
        for code, (color, label) in style.items():
            spans = [(float(t[a]), float(t[b - 1] - t[a]) + dt)
                     for a, b in _runs(np.asarray(codes) == code)]
            if spans:
                ax.broken_barh(spans, (r - 0.4, 0.8), facecolors=color, edgecolor="none",
                               gid=f"timeline-{r}-{code}")
                seen[label] = color
    ax.set_yticks(range(len(rows)), [name for name, _, _ in rows], fontsize=8)
    ax.set_ylim(len(rows) - 0.4, -0.6)
    handles = [Patch(facecolor="#d9f0d3", label="nominal")]
    handles += [Patch(facecolor=c, label=lab) for lab, c in seen.items()]
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("QP status and fallbacks")


def draw_safety(axes: tuple[Axes, Axes, Axes, Axes], log: RunLog, scene: Scene) -> None:
    """Safety vs time, into four axes: the true-geometry clearance of each obstacle and of
    the nearest arena side (m, as the metrics measure it); the HOCBF condition
    ``ψ_j = ḧ_j + β ḣ_j + α h_j`` of each obstacle from the logged ``h_j`` (finite
    differences; symmetric-log scale, negative shaded); the slacks ``δ`` of both layers;
    and the QP status and fallback timeline."""
    ax_c, ax_psi, ax_d, ax_q = axes
    t = np.asarray(log["t"], dtype=float)
    collision = collision_of(log, scene)
    gap = clearances(log, scene)
    for j in range(gap.shape[1]):
        if np.any(np.isfinite(gap[:, j])):
            ax_c.plot(t, gap[:, j], color=obstacle_color(j), linewidth=1.2,
                      label=f"{scene.obstacle_label(j)} (min {np.nanmin(gap[:, j]):.3g} m)")
    walls = wall_clearance(log, scene)
    if walls is not None:
        ax_c.plot(t, walls, color="black", linewidth=1.0, linestyle="-.",
                  label=f"nearest arena side (min {np.min(walls):.3g} m)")
    ax_c.axhline(0.0, color=COLLISION_COLOR, linewidth=1.0, label="contact")
    ax_c.set_yscale("symlog", linthresh=0.1)
    low = [float(np.nanmin(gap))] if np.any(np.isfinite(gap)) else []
    low += [float(np.min(walls))] if walls is not None else []
    if low:
        ax_c.set_ylim(bottom=min(min(low), 0.0) - 0.02)
    ax_c.set_ylabel("clearance [m]")
    ax_c.set_title("True-geometry clearance (vehicle disc to shape)")
    _mark_collision_time(ax_c, collision, label=True)
    _finish_time_axis(ax_c, t)
    _obstacle_legend(ax_c, gap.shape[1] + 2)

    psi = hocbf_condition(log, scene)
    if psi is None:
        ax_psi.text(0.5, 0.5, "ψ not drawn: the scene gives no (α, β)", ha="center",
                    va="center", transform=ax_psi.transAxes)
    else:
        for j in range(psi.shape[1]):
            if np.any(np.isfinite(psi[:, j])):
                ax_psi.plot(t, psi[:, j], color=obstacle_color(j), linewidth=1.0,
                            label=f"{scene.obstacle_label(j)} (min {np.nanmin(psi[:, j]):.3g})",
                            gid=f"psi-{j}")
        ax_psi.axhline(0.0, color="black", linewidth=1.0, linestyle="--")
        ax_psi.set_yscale("symlog", linthresh=1.0)
        neg = np.any(np.nan_to_num(psi, nan=0.0) < 0, axis=1) if psi.shape[1] else np.zeros(0)
        _shade(ax_psi, t, np.asarray(neg, dtype=bool), "tab:red", "ψ < 0 (condition violated)")
        mode = f", {scene.barrier.replace('_', '-')} barrier" if scene.barrier else ""
        ax_psi.set_title(
            rf"HOCBF condition $\psi = \ddot h + \beta\dot h + \alpha h$ "
            rf"($\alpha$ = {scene.cbf_alpha:g}, $\beta$ = {scene.cbf_beta:g}{mode}; "
            "finite differences of the logged h)", fontsize=10)
        _obstacle_legend(ax_psi, psi.shape[1])
    ax_psi.set_ylabel(r"$\psi_j$")
    _mark_collision_time(ax_psi, collision)
    _finish_time_axis(ax_psi, t)

    for key, label, color, style in (
        ("delta_p_clf", r"$\delta_{p}$ CLF (position)", "tab:blue", "-"),
        ("delta_p_cbf", r"$\delta_{p}$ CBF (position)", "tab:red", "-"),
        ("delta_o_clf", r"$\delta_{o}$ CLF (attitude)", "tab:cyan", "--"),
        ("delta_o_cbf", r"$\delta_{o}$ CBF (attitude)", "tab:orange", "--"),
    ):
        d = np.asarray(log[key], dtype=float)
        ax_d.plot(t, d, color=color, linestyle=style, linewidth=1.1,
                  label=f"{label} (max {np.nanmax(d) if d.size else 0:.3g})", gid=key)
    ax_d.set_yscale("symlog", linthresh=1e-3)
    ax_d.set_ylabel(r"slack $\delta$")
    ax_d.set_title("Slacks")
    ax_d.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _mark_collision_time(ax_d, collision)
    _finish_time_axis(ax_d, t)

    draw_qp_timeline(ax_q, log)
    _mark_collision_time(ax_q, collision)
    ax_q.set_xlabel("time [s]")
    _finish_time_axis(ax_q, t)


def safety_figure(log: RunLog, scene: Scene) -> Figure:
    """True clearance, the HOCBF condition ``ψ``, the slacks and the QP status timeline."""
    return _four_panel_figure(log, scene, (11.0, 10.0), [3, 3, 2, 2], draw_safety)


# --------------------------------------------------------------------------- composites


def paper_figure(log: RunLog, scene: Scene, *, color_by_time: bool = False) -> Figure:
    """The paper's three-panel layout (Figs. 4-5, 7-9): trajectory, position vs time,
    orientation & controls vs time."""
    check_log(log, scene)
    fig = new_figure((17.0, 6.8 + max(0, scene.n_obstacles - 6) * 0.1), layout="constrained")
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
    draw_controls((ax_phi, ax_u1, ax_u2), log, scene)
    for ax in (ax_phi, ax_u1):
        ax.tick_params(labelbottom=False)
    fit_suptitle(fig, scene.title, fontsize=14)
    return fig


def overlay_figure(
    log_a: RunLog, log_b: RunLog, scene: Scene, labels: tuple[str, str] = ("A", "B"),
    scene_b: Scene | None = None,
) -> Figure:
    """Two flights of one scene side by side (e.g. the time-varying vs the time-invariant
    CBF on ``crossing``): :func:`compare_figure` of the two runs. ``scene_b`` (default
    ``scene``) holds run B's outcome."""
    return compare_figure([(log_a, scene, labels[0]), (log_b, scene_b or scene, labels[1])])


def run_color(r: int) -> str:
    """The colour of run ``r`` of a comparison: blue and red for the first two, then the
    rest of :data:`MORE_RUN_COLORS` (cycling)."""
    palette = RUN_COLORS + MORE_RUN_COLORS
    return palette[r % len(palette)]


def compare_figure(runs: Sequence[tuple[RunLog, Scene, str]]) -> Figure:
    """Two or more flights of one scene, each ``(log, scene with its outcome, label)``:
    every path in the plane over the obstacles (drawn from the first run; each moving
    obstacle where it came closest to each run, outlined in the run's colour), and vs time
    the smallest true-geometry clearance, the distance to the goal and the roll. Collisions
    are marked in the run's colour; the legend names each run by its label."""
    if len(runs) < 2:
        raise QuadcbfError("compare: give at least two runs")
    scene = runs[0][1]
    for log, sc, _ in runs:
        check_log(log, sc)
        if sc.n_obstacles != scene.n_obstacles:
            raise QuadcbfError("compare: the runs have different obstacles; one scene needed")
    logs = [log for log, _, _ in runs]
    log_a = logs[0]
    longest = max(logs, key=len)
    fig = new_figure((15.0, 8.0), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=[1.1, 1.0])
    ax = fig.add_subplot(grid[:, 0])
    ax_c = fig.add_subplot(grid[0, 1])
    ax_g = fig.add_subplot(grid[1, 1], sharex=ax_c)
    ax_r = fig.add_subplot(grid[2, 1], sharex=ax_c)
    draw_arena(ax, scene)
    oy, oz, moving = obstacle_tracks(log_a)
    centres = [_first_finite(oy[:, j], oz[:, j]) for j in range(scene.n_obstacles)]
    draw_obstacles_at(ax, scene, [None if moving[j] else c for j, c in enumerate(centres)])
    t_end = float(max(lg["t"][-1] for lg in logs))
    step = time_step(t_end, 6)
    for jj in np.flatnonzero(moving):
        draw_obstacle_motion(ax, longest, int(jj), step, obstacle_color(int(jj)))
    draw_markers(ax, scene)
    handles: list[Any] = []
    for r, (log, sc, label) in enumerate(runs):
        color = run_color(r)
        lg_oy, lg_oz, lg_moving = obstacle_tracks(log)
        for j, k in _closest_rows(log, sc, lg_moving).items():
            c = (float(lg_oy[k, j]), float(lg_oz[k, j]))
            shape = sc.obstacle_shapes[j]
            ax.add_patch(shape_patch(shape, c, facecolor=obstacle_color(j), edgecolor=color,
                                     alpha=OBSTACLE_ALPHA, linewidth=1.5, zorder=3,
                                     gid=f"obstacle-{j}-run{r}"))
            ax.add_patch(safety_patch(shape, c, sc.inflation(j), fill=False, edgecolor=color,
                                      linestyle="--", linewidth=1.0, zorder=3))
            ax.text(c[0], c[1], str(j), ha="center", va="center", fontsize=8,
                    fontweight="bold", zorder=4)
            ax.plot([log["y"][k]], [log["z"][k]], marker="o", markersize=6, color=color,
                    markeredgecolor="black", linestyle="none", zorder=6)
        line = draw_vehicle_path(ax, log, color_by_time=False, color=color,
                                 gid=f"vehicle-path-{r}", label=label)
        handles.append(line)
        collision = collision_of(log, sc)
        if collision is not None:
            ax.plot([collision.y], [collision.z], marker="X", markersize=13, color=color,
                    markeredgecolor="black", linestyle="none", zorder=8, gid=f"collision-{r}",
                    label=f"{label}: {_collision_text(collision, sc)}")
            handles.append(ax.lines[-1])
        t = log["t"]
        gap = clearances(log, sc)
        walls = wall_clearance(log, sc)
        parts = [gap] + ([walls[:, None]] if walls is not None else [])
        g_min = np.nanmin(np.column_stack(parts), axis=1) if parts[0].size or walls is not None \
            else np.full(len(t), np.nan)
        ax_c.plot(t, g_min, color=color, linewidth=1.3,
                  label=f"{label} (min {np.nanmin(g_min):.3g} m)", gid=f"clearance-{r}")
        err = np.hypot(log["y"] - sc.goal[0], log["z"] - sc.goal[1])
        ax_g.plot(t, err, color=color, linewidth=1.3, label=label)
        ax_r.plot(t, np.degrees(log["phi"]), color=color, linewidth=1.1, label=label)
        for a in (ax_c, ax_g, ax_r):
            _mark_collision_time(a, collision)
            if collision is not None:
                a.lines[-1].set_color(color)
    y_all = np.concatenate([lg["y"] for lg in logs])
    z_all = np.concatenate([lg["z"] for lg in logs])
    frame_plane(ax, scene, y_all, z_all, "Trajectories")
    for j in range(scene.n_obstacles):
        swatch = obstacle_color(j)
        handles.append(Patch(facecolor=swatch, edgecolor=swatch, alpha=OBSTACLE_ALPHA,
                             label=scene.obstacle_label(j)
                             + (" (at each run's closest approach)" if moving[j] else "")))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2,
              fontsize=8, frameon=False)
    ax_c.axhline(0.0, color=COLLISION_COLOR, linewidth=1.0)
    ax_c.set_yscale("symlog", linthresh=0.1)
    ax_c.set_ylabel("min clearance [m]")
    ax_c.set_title("Smallest true-geometry clearance (obstacles and arena)")
    ax_g.set_ylabel("distance to goal [m]")
    ax_r.set_ylabel("roll [deg]")
    ax_r.set_xlabel("time [s]")
    for a in (ax_c, ax_g, ax_r):
        a.legend(fontsize=8, loc="upper right")
        a.grid(True, alpha=0.3)
    for a in (ax_c, ax_g):
        a.tick_params(labelbottom=False)
    ax_c.set_xlim(float(min(lg["t"][0] for lg in logs)), t_end)
    title = " vs ".join(label for _, _, label in runs)
    fit_suptitle(fig, title + (f" — {scene.title}" if scene.title else ""))
    return fig


FIGURES = {
    "trajectory.png": trajectory_figure,
    "states.png": states_figure,
    "controls.png": controls_figure,
    "certificates.png": certificates_figure,
    "safety.png": safety_figure,
    "summary.png": paper_figure,
}


# --------------------------------------------------------------------------- writing


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) that is renamed onto ``path`` when the
    block ends without an error and removed otherwise: a reader never sees a half-written
    file. Uses :func:`quadcbf.results.atomic.atomic_target` when that module is present."""
    try:
        from quadcbf.results.atomic import atomic_target
    except ImportError:
        tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
        try:
            yield tmp
            os.replace(tmp, path)
        finally:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        return
    with atomic_target(path, keep_suffix=True) as target:
        yield Path(target)


def clean_leftovers(folder: Path) -> None:
    """Remove what a killed earlier writer left in ``folder``."""
    try:
        from quadcbf.results.atomic import clean_temporaries
    except ImportError:
        for p in folder.glob(".*.tmp-*"):
            pid = p.name.rsplit(".tmp-", 1)[-1].split(".", 1)[0]
            if pid.isdigit() and int(pid) != os.getpid():
                with contextlib.suppress(OSError):
                    p.unlink()
        return
    clean_temporaries(folder)


def save_figure(fig: Figure, path: Path | str, *, dpi: int = 130) -> Path:
    """Write ``fig`` to ``path`` atomically and release it."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:  # never a half-written figure
        fig.savefig(tmp, dpi=dpi)
    fig.clear()
    return out


def save_all(log: RunLog, scene: Scene, out_dir: Path | str, *, dpi: int = 130) -> list[Path]:
    """Write ``trajectory.png``, ``states.png``, ``controls.png``, ``certificates.png``,
    ``safety.png`` and ``summary.png`` (:func:`paper_figure`) into ``out_dir`` (created if
    missing).

    Rendering uses the Agg canvas only; each figure is released after it is written.
    Returns the paths written, in that order.
    """
    check_log(log, scene)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    clean_leftovers(out)  # what a killed earlier call left
    return [save_figure(make(log, scene), out / name, dpi=dpi) for name, make in FIGURES.items()]


def save_comparison(
    runs: Sequence[tuple[RunLog, Scene, str]], path: Path | str, *, dpi: int = 130
) -> Path:
    """Write :func:`compare_figure` of two or more runs to ``path``."""
    return save_figure(compare_figure(runs), path, dpi=dpi)


def save_overlay(
    log_a: RunLog, log_b: RunLog, scene: Scene, path: Path | str,
    labels: tuple[str, str] = ("A", "B"), scene_b: Scene | None = None, *, dpi: int = 130,
) -> Path:
    """Write :func:`overlay_figure` of two runs to ``path``."""
    return save_figure(overlay_figure(log_a, log_b, scene, labels, scene_b), path, dpi=dpi)


def legend_colors(legend: Legend) -> list[tuple[float, float, float, float]]:
    """The RGBA face (patches) or line colour (lines) of each legend handle, alpha
    included (for checks that keys match what is drawn)."""
    out = []
    for h in legend.legend_handles:
        if isinstance(h, Patch):
            out.append(tuple(h.get_facecolor()))
        elif isinstance(h, Line2D):
            out.append(to_rgba(h.get_color(), h.get_alpha()))
        else:
            out.append((0.0, 0.0, 0.0, 0.0))
    return out  # type: ignore[return-value]
