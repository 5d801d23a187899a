"""An animation of one flight (GIF, or MP4 through ffmpeg), drawn from its log.

Each frame shows the arena, the reference path, start and goal, every obstacle at its
logged position (its shape, dashed safety outline and number; moving obstacles' paths
faint), the vehicle to scale (a bar of half-length ``scene.vehicle_radius`` tilted by the
roll ``φ``, with two rotors and its thrust axis), its trail, a collision when the flight
ended in one, and below the plane a strip of the true-geometry clearance with a cursor and
a progress bar of flight time. The header states the time and the playback speed.

Frames are rendered by blitting: the still background is drawn once and each frame redraws
only the moving artists, straight into the writer (GIF frames are quantised to one shared
palette as they come, MP4 frames are piped to ffmpeg), so memory stays small.
"""

from __future__ import annotations

import contextlib
import math
import shutil
import subprocess
from collections.abc import Callable
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from matplotlib.patches import Polygon
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike
from numpy.typing import NDArray
from PIL import Image

from quadcbf.errors import QuadcbfError
from quadcbf.figures.plots import COLLISION_COLOR
from quadcbf.figures.plots import VEHICLE_COLOR
from quadcbf.figures.plots import Scene
from quadcbf.figures.plots import atomic_path
from quadcbf.figures.plots import check_log
from quadcbf.figures.plots import clean_leftovers
from quadcbf.figures.plots import clearances
from quadcbf.figures.plots import collision_of
from quadcbf.figures.plots import draw_arena
from quadcbf.figures.plots import draw_markers
from quadcbf.figures.plots import draw_obstacles_at
from quadcbf.figures.plots import frame_plane
from quadcbf.figures.plots import move_patch
from quadcbf.figures.plots import obstacle_color
from quadcbf.figures.plots import obstacle_tracks
from quadcbf.figures.plots import wall_clearance
from quadcbf.figures.plots import wrap_title
from quadcbf.results.log import RunLog

FORMATS = ("gif", "mp4")
ROTOR_COLOR = "tab:red"


def frame_indices(
    t: ArrayLike, fps: float, max_frames: int, speed: float = 1.0
) -> NDArray[np.intp]:
    """Rows of the log to draw: evenly spaced in time (``t`` increasing), at most
    ``max_frames`` and at most one per ``speed / fps`` s of flight (``speed`` s of flight
    per second of video), always including the first and last rows."""
    t = np.asarray(t, dtype=float)
    n = len(t)
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    duration = float(t[-1] - t[0])
    wanted = min(max_frames, math.ceil(duration * fps / speed - 1e-9) + 1, n)
    wanted = max(wanted, min(2, n))
    times = np.linspace(float(t[0]), float(t[-1]), wanted)
    idx = np.searchsorted(t, times, side="left").clip(0, n - 1)
    return np.unique(np.asarray(idx, dtype=np.intp))


@dataclass(frozen=True)
class Playback:
    """How a flight maps onto the video: frames, frame rate, and the speed that results."""

    frames: NDArray[np.intp]
    fps: float
    flight: float  # s of flight
    video: float  # s of video

    @property
    def speed(self) -> float:
        """Seconds of flight per second of video (1 = real time)."""
        return self.flight / self.video if self.video > 0 else 1.0

    def describe(self) -> str:
        """E.g. ``10.0 s of video for a 14.5 s flight: 1.45× real time``."""
        return (
            f"{self.video:.1f} s of video for a {self.flight:.1f} s flight: "
            f"{self.speed:.2f}× real time"
        )


def playback(t: ArrayLike, fps: float, speed: float, max_frames: int) -> Playback:
    """The frames of a flight at ``speed`` (real time: 1), at most ``max_frames`` of them
    (a long flight then plays faster, as :meth:`Playback.describe` states)."""
    t = np.asarray(t, dtype=float)
    frames = frame_indices(t, fps, max_frames, speed)
    flight = float(t[-1] - t[0]) if len(t) else 0.0
    return Playback(frames, float(fps), flight, max(len(frames) - 1, 1) / fps)


def vehicle_outline(
    y: float, z: float, phi: float, r: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The vehicle to scale at ``(y, z)`` rolled by ``phi``: its body bar (a rectangle of
    half-length ``r``) and its two rotors (flat discs raised above the bar's ends), as
    polygons ``K×2`` in the plane."""
    c, s = math.cos(phi), math.sin(phi)
    along, up = np.array([c, s]), np.array([-s, c])
    centre = np.array([y, z])

    def box(mid: NDArray[np.float64], half_len: float, half_h: float) -> NDArray[np.float64]:
        corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
        return np.array([mid + a * half_len * along + b * half_h * up for a, b in corners])

    body = box(centre, r, 0.09 * r)
    left = box(centre - 0.85 * r * along + 0.22 * r * up, 0.35 * r, 0.06 * r)
    right = box(centre + 0.85 * r * along + 0.22 * r * up, 0.35 * r, 0.06 * r)
    return body, left, right


def ffmpeg_executable() -> str | None:
    """The ffmpeg to write MP4 with: on ``PATH``, or imageio-ffmpeg's; ``None`` if none."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:
        return None


class _GifSink:
    """GIF frames mapped to one palette as they come (a frame in ``P`` mode is a quarter
    of its RGBA size), saved with Pillow at the end. Each pixel takes its exactly nearest
    palette colour (through a lookup table filled as new colours appear)."""

    def __init__(self, path: Path, fps: float) -> None:
        self.path = path
        self.duration_ms = max(20, round(1000.0 / fps / 10.0) * 10)  # GIF ticks are 10 ms
        self.colours = np.zeros((0, 3), dtype=np.int64)
        self.palette: list[int] = []
        self.lut = np.full(1 << 24, -1, dtype=np.int16)
        self.frames: list[Image.Image] = []

    def set_palette(self, samples: list[NDArray[np.uint8]]) -> None:
        """A 256-colour palette from sample frames (RGBA arrays): pure white and black,
        and 254 colours from a median cut over the distinct colours of the samples (each
        weighing the same, so that small marks such as the goal's gold or a rotor keep
        their colour instead of being outvoted by the large areas)."""
        stack = np.concatenate([s[:, :, :3].reshape(-1, 3) for s in samples], axis=0)
        unique = np.unique(stack, axis=0)
        cut = Image.fromarray(unique[None, :, :]).quantize(
            colors=254, method=Image.Quantize.MEDIANCUT
        )
        found = np.array(cut.getpalette() or [], dtype=np.int64).reshape(-1, 3)[:254]
        self.colours = np.vstack([[[255, 255, 255], [0, 0, 0]], found])
        self.palette = [int(v) for v in self.colours.ravel()]
        self.lut[:] = -1

    def _indices(self, rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
        keys = (rgb[:, :, 0].astype(np.int32) << 16) | (rgb[:, :, 1].astype(np.int32) << 8) \
            | rgb[:, :, 2].astype(np.int32)
        missing = np.unique(keys[self.lut[keys] < 0])
        if missing.size:
            new = np.column_stack([(missing >> 16) & 255, (missing >> 8) & 255, missing & 255])
            d = ((new[:, None, :] - self.colours[None, :, :]) ** 2).sum(axis=2)
            self.lut[missing] = np.argmin(d, axis=1).astype(np.int16)
        return np.asarray(self.lut[keys], dtype=np.uint8)

    def add(self, rgba: NDArray[np.uint8]) -> None:
        """Map one frame to the palette and keep it."""
        if not self.palette:
            self.set_palette([rgba])
        img = Image.fromarray(self._indices(rgba[:, :, :3]), mode="P")
        img.putpalette(self.palette)
        self.frames.append(img)

    def close(self) -> None:
        """Write the GIF (looping)."""
        first, rest = self.frames[0], self.frames[1:]
        first.save(self.path, format="GIF", save_all=True, append_images=rest,
                   duration=self.duration_ms, loop=0, optimize=False, disposal=1)


class _Mp4Sink:
    """Raw RGBA frames piped to ffmpeg (H.264, yuv420p)."""

    def __init__(self, path: Path, fps: float, size: tuple[int, int], exe: str) -> None:
        w, h = size
        self.proc = subprocess.Popen(
            [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba",
             "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-vf",
             "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p", "-vcodec", "libx264",
             "-f", "mp4", str(path)],
            stdin=subprocess.PIPE, stderr=subprocess.PIPE,
        )

    def add(self, rgba: NDArray[np.uint8]) -> None:
        """Send one frame."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(np.ascontiguousarray(rgba).tobytes())

    def close(self) -> None:
        """Finish the video; raise if ffmpeg failed."""
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        err = self.proc.stderr.read().decode(errors="replace") if self.proc.stderr else ""
        if self.proc.wait() != 0:
            raise QuadcbfError(f"animate: ffmpeg failed: {err.strip()[:500]}")

    def abort(self) -> None:
        """Stop ffmpeg after an error."""
        with contextlib.suppress(OSError):
            if self.proc.stdin is not None:
                self.proc.stdin.close()
        self.proc.kill()
        self.proc.wait()


def _format_of(path: Path, fmt: str | None) -> str:
    kind = (fmt or path.suffix.lstrip(".") or "gif").lower()
    if kind not in FORMATS:
        raise QuadcbfError(f"animate: format must be one of {', '.join(FORMATS)}, got '{kind}'")
    return kind


def animate(
    log: RunLog,
    scene: Scene,
    path: Path | str,
    fps: float = 20,
    max_frames: int = 900,
    *,
    speed: float = 1.0,
    dpi: int = 100,
    size: tuple[float, float] = (8.0, 10.0),
    trail: float | None = None,
    fmt: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write an animation of the flight to ``path`` (GIF, or MP4 when the suffix or
    ``fmt`` says so) and return it.

    Args:
        fps: Frames per second of the video.
        max_frames: Most frames; a flight longer than ``max_frames * speed / fps`` s plays
            faster than asked (the header states the speed that results).
        speed: Seconds of flight per second of video (1: real time).
        dpi: Pixels per inch; the video is ``size × dpi`` pixels (default 800 × 1000).
        size: Figure size in inches ``(width, height)``.
        trail: Seconds of trail behind the vehicle; ``None`` draws the whole path so far.
        fmt: ``gif`` or ``mp4`` (default: from the suffix of ``path``).
        progress: Called with ``(frames done, frames in all)`` as frames are written.

    Raises:
        QuadcbfError: MP4 asked for without ffmpeg (on ``PATH`` or from imageio-ffmpeg),
            or bad arguments.
    """
    if fps <= 0 or max_frames < 2 or speed <= 0 or dpi <= 0:
        raise QuadcbfError("animate: fps, speed and dpi must be positive, max_frames >= 2")
    check_log(log, scene)
    out = Path(path)
    kind = _format_of(out, fmt)
    exe = ffmpeg_executable() if kind == "mp4" else None
    if kind == "mp4" and exe is None:
        raise QuadcbfError(
            "animate: MP4 needs ffmpeg, which was not found (install ffmpeg on PATH, or "
            "`pip install imageio-ffmpeg`); or write a GIF (--format gif)"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    clean_leftovers(out.parent)
    t = np.asarray(log["t"], dtype=float)
    play = playback(t, fps, speed, max_frames)
    with _FlightFrames(log, scene, play, size, dpi, trail) as frames, atomic_path(out) as tmp:
        sink: _GifSink | _Mp4Sink
        if kind == "mp4":
            assert exe is not None
            sink = _Mp4Sink(tmp, fps, frames.pixels, exe)
        else:
            gif = _GifSink(tmp, fps)
            gif.set_palette([frames.render(0), frames.render(len(play.frames) - 1)])
            sink = gif
        try:
            for k in range(len(play.frames)):
                sink.add(frames.render(k))
                if progress is not None:
                    progress(k + 1, len(play.frames))
            sink.close()
        except BaseException:
            if isinstance(sink, _Mp4Sink):
                sink.abort()
            raise
    return out


class _Layout:
    """Where the panels of an animation go (figure fractions), laid out in inches."""

    def __init__(self, w: float, h: float, header: float = 0.8) -> None:
        def box(x0: float, y0: float, x1: float, y1: float) -> tuple[float, float, float, float]:
            return (x0 / w, y0 / h, (x1 - x0) / w, (y1 - y0) / h)

        left, right = 0.8, w - 0.3
        split = left + 0.70 * (right - left)
        self.main = box(left, 3.25, right, h - header)
        self.strip = box(left, 1.15, split - 0.15, 2.6)
        self.bar = box(left, 0.5, split - 0.15, 0.72)
        side = right - (split + 0.15)
        self.zoom = box(split + 0.15, 0.3, right, 0.3 + side)  # square: equal scales


class _FlightFrames:
    """The figure of an animation and its moving artists; ``render(k)`` is frame ``k`` as
    an RGBA array."""

    def __init__(
        self, log: RunLog, scene: Scene, play: Playback, size: tuple[float, float], dpi: int,
        trail: float | None,
    ) -> None:
        self.scene, self.play, self.trail = scene, play, trail
        self.t = np.asarray(log["t"], dtype=float)
        self.y = np.asarray(log["y"], dtype=float)
        self.z = np.asarray(log["z"], dtype=float)
        self.phi = np.asarray(log["phi"], dtype=float)
        self.oy, self.oz, moving = obstacle_tracks(log)
        self.collision = collision_of(log, scene)
        fig = Figure(figsize=size, dpi=dpi)
        self.canvas = FigureCanvasAgg(fig)
        self.fig = fig
        w, h = size
        title = wrap_title(scene.title, int(w * 72.0 / (0.6 * 9.0))) if scene.title else ""
        lines = title.count("\n") + 1 if title else 0
        header = 0.5 + 0.2 * lines
        lay = _Layout(w, h, header + 0.1)
        ax = fig.add_axes(lay.main)
        self.ax = ax
        draw_arena(ax, scene)
        draw_markers(ax, scene)
        for j in np.flatnonzero(moving):
            ax.plot(self.oy[:, j], self.oz[:, j], linestyle=":", linewidth=1.0, alpha=0.5,
                    color=obstacle_color(int(j)), zorder=2)
        self.bodies, self.rings, self.labels = draw_obstacles_at(
            ax, scene, [None] * scene.n_obstacles
        )
        (self.trail_line,) = ax.plot([], [], color=VEHICLE_COLOR, linewidth=1.5, alpha=0.8,
                                     zorder=5)
        # the planner's plan current at each frame (issue 10; empty without replans)
        (self.plan_line,) = ax.plot([], [], color="tab:purple", linewidth=1.6, alpha=0.8,
                                    zorder=3, gid="current-plan")
        r = scene.vehicle_radius
        self.disc = Circle((0, 0), r, fill=False, edgecolor="0.3", linestyle="--",
                           linewidth=0.8, zorder=6)
        ax.add_patch(self.disc)
        self.body = Polygon(np.zeros((4, 2)), closed=True, facecolor="black", edgecolor="black",
                            linewidth=1.2, zorder=7, gid="vehicle-body")
        self.rotors = [
            Polygon(np.zeros((4, 2)), closed=True, facecolor=ROTOR_COLOR, edgecolor="darkred",
                    linewidth=1.0, zorder=8, gid=f"vehicle-rotor-{i}")
            for i in range(2)
        ]
        for p in (self.body, *self.rotors):
            ax.add_patch(p)
        (self.thrust,) = ax.plot([], [], color=ROTOR_COLOR, linewidth=1.5, zorder=7)
        self.crash = Line2D([], [], marker="X", markersize=16, color=COLLISION_COLOR,
                            markeredgecolor="black", linestyle="none", zorder=9)
        ax.add_line(self.crash)
        frame_plane(ax, scene, self.y, self.z)
        if title:
            fig.text(0.5, 1.0 - 0.1 / h, title, ha="center", va="top", fontsize=9)
        self.clock = fig.text(0.10, 1.0 - (header - 0.2) / h, "", ha="left", va="center",
                              fontsize=11, family="monospace", gid="time-label")
        fig.text(0.96, 1.0 - (header - 0.2) / h, f"playback: {play.describe()}", ha="right",
                 va="center", fontsize=8, gid="speed-label")

        # clearance strip with a cursor, and the progress bar under it
        ax_c = fig.add_axes(lay.strip)
        gap = clearances(log, scene)
        walls = wall_clearance(log, scene)
        for col in range(gap.shape[1]):
            ax_c.plot(self.t, gap[:, col], color=obstacle_color(col), linewidth=0.9)
        if walls is not None:
            ax_c.plot(self.t, walls, color="black", linewidth=0.9, linestyle="-.")
        ax_c.axhline(0.0, color=COLLISION_COLOR, linewidth=0.8)
        ax_c.set_yscale("symlog", linthresh=0.1)
        ax_c.set_xlim(self.t[0], self.t[-1] if self.t[-1] > self.t[0] else self.t[0] + 1)
        ax_c.set_ylabel("clearance [m]", fontsize=8)
        ax_c.tick_params(labelsize=7, labelbottom=False)
        ax_c.grid(True, alpha=0.3)
        self.cursor = ax_c.axvline(self.t[0], color="black", linewidth=1.2)
        ax_p = fig.add_axes(lay.bar)
        ax_p.set_xlim(self.t[0], ax_c.get_xlim()[1])
        ax_p.set_ylim(0, 1)
        ax_p.set_yticks([])
        ax_p.tick_params(labelsize=7)
        ax_p.set_xlabel("flight time [s]", fontsize=8, labelpad=1)
        self.bar = Rectangle((self.t[0], 0), 0.0, 1.0, facecolor=VEHICLE_COLOR, alpha=0.7,
                             gid="progress-bar")
        ax_p.add_patch(self.bar)
        self.ax_p = ax_p

        # a magnified view around the vehicle (the same artists, to scale, zoomed in)
        ax_z = fig.add_axes(lay.zoom)
        self.zoom_half = max(3.0 * r, 0.3)
        draw_arena(ax_z, scene)
        self.z_bodies, self.z_rings, _ = draw_obstacles_at(
            ax_z, scene, [None] * scene.n_obstacles, labels=False
        )
        (self.z_trail,) = ax_z.plot([], [], color=VEHICLE_COLOR, linewidth=1.5, alpha=0.8,
                                    zorder=5)
        self.z_disc = Circle((0, 0), r, fill=False, edgecolor="0.3", linestyle="--",
                             linewidth=0.8, zorder=6)
        ax_z.add_patch(self.z_disc)
        self.z_body = Polygon(np.zeros((4, 2)), closed=True, facecolor="black",
                              edgecolor="black", zorder=7)
        self.z_rotors = [Polygon(np.zeros((4, 2)), closed=True, facecolor=ROTOR_COLOR,
                                 edgecolor="darkred", zorder=8) for _ in range(2)]
        for p in (self.z_body, *self.z_rotors):
            ax_z.add_patch(p)
        (self.z_thrust,) = ax_z.plot([], [], color=ROTOR_COLOR, linewidth=1.5, zorder=7)
        self.z_arena = list(ax_z.patches[:1]) if scene.arena is not None else []
        ax_z.set_xlim(-self.zoom_half, self.zoom_half)
        ax_z.set_ylim(-self.zoom_half, self.zoom_half)
        ax_z.set_xticks([])
        ax_z.set_yticks([])
        ax.apply_aspect()
        per_m_main = ax.get_position().width / (ax.get_xlim()[1] - ax.get_xlim()[0])
        zoom = (lay.zoom[2] / (2.0 * self.zoom_half)) / per_m_main
        ax_z.set_title(f"around the vehicle (×{zoom:.0f}, to scale)", fontsize=8, pad=3)
        self.ax_z = ax_z
        self.dynamic: list[Artist] = [
            *self.bodies, *self.rings, *self.labels, self.trail_line, self.disc, self.body,
            *self.rotors, self.thrust, self.crash, self.cursor, self.bar, self.clock,
            *self.z_bodies, *self.z_rings, self.z_trail, self.z_disc, self.z_body,
            *self.z_rotors, self.z_thrust, *self.z_arena,
        ]
        for a in self.dynamic:
            a.set_animated(True)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(fig.bbox)
        width, height = self.canvas.get_width_height()
        self.pixels = (int(width), int(height))

    def __enter__(self) -> _FlightFrames:
        return self

    def __exit__(self, *exc: object) -> None:
        self.fig.clear()

    def update(self, k: int) -> None:
        """Move every moving artist to frame ``k``."""
        i = int(self.play.frames[k])
        scene = self.scene
        for j in range(scene.n_obstacles):
            ok = bool(np.isfinite(self.oy[i, j]) and np.isfinite(self.oz[i, j]))
            c = (float(self.oy[i, j]), float(self.oz[i, j])) if ok else (0.0, 0.0)
            shape = scene.obstacle_shapes[j]
            for patch, infl in ((self.bodies[j], None), (self.rings[j], scene.inflation(j)),
                                (self.z_bodies[j], None), (self.z_rings[j], scene.inflation(j))):
                patch.set_visible(ok)
                if ok:
                    move_patch(patch, shape, c, infl)
            self.labels[j].set_visible(ok)
            self.labels[j].set_position(c)
        t, y, z = self.t, self.y, self.z
        first = 0 if self.trail is None else int(np.searchsorted(t, t[i] - self.trail))
        self.trail_line.set_data(y[first : i + 1], z[first : i + 1])
        plan = scene.plan_at(float(t[i]))
        if plan is None:
            self.plan_line.set_data([], [])
        else:
            self.plan_line.set_data(plan[:, 0], plan[:, 1])
        r = scene.vehicle_radius
        body, left, right = vehicle_outline(float(y[i]), float(z[i]), float(self.phi[i]), r)
        self.body.set_xy(body)
        self.rotors[0].set_xy(left)
        self.rotors[1].set_xy(right)
        self.disc.set_center((float(y[i]), float(z[i])))
        cos, sin = math.cos(self.phi[i]), math.sin(self.phi[i])
        self.thrust.set_data([y[i], y[i] - 1.6 * r * sin], [z[i], z[i] + 1.6 * r * cos])
        self.z_trail.set_data(y[first : i + 1], z[first : i + 1])
        self.z_body.set_xy(body)
        self.z_rotors[0].set_xy(left)
        self.z_rotors[1].set_xy(right)
        self.z_disc.set_center((float(y[i]), float(z[i])))
        self.z_thrust.set_data(self.thrust.get_xdata(), self.thrust.get_ydata())
        hz = self.zoom_half
        self.ax_z.set_xlim(float(y[i]) - hz, float(y[i]) + hz)
        self.ax_z.set_ylim(float(z[i]) - hz, float(z[i]) + hz)
        last = k == len(self.play.frames) - 1
        if self.collision is not None and last:
            self.crash.set_data([self.collision.y], [self.collision.z])
        else:
            self.crash.set_data([], [])
        self.cursor.set_xdata([t[i], t[i]])
        self.bar.set_width(float(t[i] - t[0]))
        text = f"t = {t[i]:6.2f} s / {t[-1]:.2f} s"
        if self.collision is not None and last:
            text += "  collision"
        self.clock.set_text(text)
        self.clock.set_color(COLLISION_COLOR if self.collision is not None and last else "black")

    def render(self, k: int) -> NDArray[np.uint8]:
        """Frame ``k`` as an ``H×W×4`` RGBA array (a copy)."""
        self.update(k)
        self.canvas.restore_region(self.background)
        for a in self.dynamic:
            if a.get_visible():
                self.fig.draw_artist(a)
        return np.array(self.canvas.buffer_rgba(), dtype=np.uint8, copy=True)

    def frames(self) -> Iterator[NDArray[np.uint8]]:
        """Every frame in order."""
        for k in range(len(self.play.frames)):
            yield self.render(k)
