"""The barrier rows of every barrier kind, their values, and the true-geometry clearance.

Every barrier is imposed as the second-order condition (paper eqs. 6, 12, 19, with the
typo ``ḣ + βḣ`` read as ``ḧ + βḣ``)

    ḧ + β ḣ + α h >= 0,

which is linear in the virtual acceleration ``a = (ÿ, z̈)``: a row ``G a >= c``. With the
obstacle's centre ``o(t)`` and the relative state ``d = p - o``, ``w = v - ȯ``:

- **disc** of radius ``r`` (``R = r + inflation``): ``h = |d|² - R²``, ``ḣ = 2 dᵀw``,
  ``ḧ = 2|w|² + 2 dᵀ(a - ö)``; so ``G = 2d``, ``c = 2dᵀö - 2|w|² - βḣ - αh``.
- **ellipse** (semi-axes ``A, B``, turned by ``θ``): ``h = dist(p, E(t)) - R``, the exact
  distance from the vehicle's centre to the ellipse minus the inflation, so ``h >= 0`` is
  exactly "the vehicle's inflated disc does not touch the ellipse". Outside the ellipse the
  distance is smooth with ``∇dist = n`` (unit normal at the foot point) and
  ``∇²dist = κ/(1 + κ dist) t tᵀ`` (:mod:`quadcbf.kernels.ellipse`), so
  ``ḣ = nᵀw``, ``ḧ = κ/(1 + κ dist) (tᵀw)² + nᵀ(a - ö)``; ``G = n``,
  ``c = nᵀö - κ/(1 + κ dist)(tᵀw)² - β ḣ - α h``. The ellipse translates with its motion law
  (its angle is fixed).
- **wall** with inward normal ``n`` and offset ``e`` (inside is ``nᵀp >= e``):
  ``h = nᵀp - e - inflation``, ``G = n``, ``c = -β nᵀv - α h``.

The time-invariant baseline is the same rows with ``ȯ = ö = 0``.

**Collision cone** (``obstacle_barrier: collision_cone``; Tayal & Kolathaya 2023, "Control
barrier functions in dynamic UAVs for kinematic obstacle avoidance: a collision cone
approach"). For a disc, with ``p_rel = o - p = -d``, ``v_rel = ȯ - v = -w`` and
``q = sqrt(|d|² - R²)`` (``|p_rel| cos φ`` of the cone's half-angle ``φ``),

    h = ⟨p_rel, v_rel⟩ + |p_rel| |v_rel| cos φ = dᵀw + q |w|_ε,

``h >= 0`` exactly when the relative velocity points outside the cone of directions from
the vehicle that hit the inflated disc (the straight relative path misses it). ``h`` is of
relative degree one in ``a`` (``ẇ = a - ö``), so the row is the first-order condition
``ḣ + β h >= 0`` with the position layer's ``β``: it takes the place of ``ḧ + β ḣ + α h``
of the disc, ``h`` of the cone being a velocity-level quantity like the disc's ``ḣ`` (``α``
does not enter). With ``q̇ = dᵀw / q``,

    ḣ = |w|² + |w|_ε dᵀw / q + (d + (q / |w|_ε) w)ᵀ(a - ö),

so ``G = d + (q/|w|_ε) w``, ``c = Gᵀö - |w|² - |w|_ε dᵀw / q - β h`` (m²/s², ``|G| >=
|d| - q > 0``: the relaxation's division by ``|G|`` puts the row in m/s² like every other).
Regularisation: ``|w|_ε = sqrt(|w|² + ε²)``, ``ε = CONE_SPEED_EPS`` (smooth at ``w = 0``,
where ``h = q ε >= 0``: no relative motion, no collision; ``h`` exceeds the exact value by at
most ``q ε``). Inside the inflated disc ``q = 0``: ``h = dᵀw`` asks the relative motion to
turn outward (no ``1/q`` term). Ellipses and walls keep their second-order rows above under
this mode. The row's ``gap`` and ``closing`` (selection, relaxation priority) are the
disc's, with the obstacle's motion.
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.kernels import ellipse
from quadcbf.kernels import selection
from quadcbf.kernels.layout import CONE_SPEED_EPS
from quadcbf.kernels.layout import BarrierMode
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Hit
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import Shape
from quadcbf.kernels.layout import State
from quadcbf.kernels.options import COUNTED
from quadcbf.kernels.options import UNCOUNTED


@njit(cache=True, error_model="numpy", inline="always")
def wall_geometry(side, params):  # type: ignore[no-untyped-def]
    """Inward normal ``(n_y, n_z)`` and offset ``e`` of arena side ``side`` (0 left, 1 right,
    2 ground, 3 ceiling): inside is ``nᵀp >= e`` (arithmetic, no branches: it inlines)."""
    vertical = 1.0 if side >= 2 else 0.0
    sign = 1.0 - 2.0 * (side % 2)
    lower_side = params[Param.Y_MIN] * (1.0 - vertical) + params[Param.Z_MIN] * vertical
    upper_side = params[Param.Y_MAX] * (1.0 - vertical) + params[Param.Z_MAX] * vertical
    offset = lower_side if sign > 0.0 else -upper_side
    return sign * (1.0 - vertical), sign * vertical, offset


@njit(**UNCOUNTED)
def _ellipse_row(x, obstacles, j, wy, wz, ay, az, alpha, beta, inflation):  # type: ignore[no-untyped-def]
    """``(h, n_y, n_z, c, ḣ)`` of ellipse ``j`` (module docstring), apart so that the disc
    path of :func:`obstacle_row` stays small enough to inline in the row loop."""
    dist, ny, nz, kappa = ellipse.distance(
        x[State.Y], x[State.Z], obstacles[j, Obstacle.CENTRE_Y], obstacles[j, Obstacle.CENTRE_Z],
        obstacles[j, Obstacle.SIZE_A], obstacles[j, Obstacle.SIZE_B], obstacles[j, Obstacle.ANGLE],
    )
    h = dist - inflation
    hdot = ny * wy + nz * wz
    tangential = -nz * wy + ny * wz
    spread = 1.0 + kappa * dist
    bend = kappa / spread if spread > 0.0 else 0.0
    c = (ny * ay + nz * az) - bend * tangential * tangential - beta * hdot - alpha * h
    return h, ny, nz, c, hdot


@njit(cache=True, error_model="numpy", inline="always")
def _relative(x, obstacles, j, time_varying):  # type: ignore[no-untyped-def]
    """``(d, w, ö)`` of obstacle ``j``: ``d = p - o``, ``w = v - ȯ`` (``ȯ = ö = 0`` for the
    time-invariant baseline: a factor, not a branch, so that the row loop compiles tight)."""
    moving = 1.0 if time_varying else 0.0
    dy = x[State.Y] - obstacles[j, Obstacle.CENTRE_Y]
    dz = x[State.Z] - obstacles[j, Obstacle.CENTRE_Z]
    wy = x[State.VY] - moving * obstacles[j, Obstacle.VELOCITY_Y]
    wz = x[State.VZ] - moving * obstacles[j, Obstacle.VELOCITY_Z]
    ay = moving * obstacles[j, Obstacle.ACCEL_Y]
    az = moving * obstacles[j, Obstacle.ACCEL_Z]
    return dy, dz, wy, wz, ay, az


@njit(cache=True, error_model="numpy", inline="always")
def _disc_barrier(x, obstacles, j, params, time_varying):  # type: ignore[no-untyped-def]
    """``(h, c, d_y, d_z, |ö|, R, |d|²)`` of disc ``j``: the HOCBF ``h = |d|² − R²`` and its
    row's right-hand side ``c = 2 dᵀö − 2|w|² − β ḣ − α h`` (``ḣ = 2 dᵀw``), with the relative
    position and the obstacle's acceleration they are made of."""
    dy, dz, wy, wz, ay, az = _relative(x, obstacles, j, time_varying)
    alpha = params[Param.CBF_ALPHA]
    beta = params[Param.CBF_BETA]
    R = obstacles[j, Obstacle.SIZE_A] + params[Param.INFLATION]
    dd = dy * dy + dz * dz
    h = dd - R * R
    hdot = 2.0 * (dy * wy + dz * wz)
    c = (2.0 * (dy * ay + dz * az) - 2.0 * (wy * wy + wz * wz)) - beta * hdot - alpha * h
    return h, c, dy, dz, wy, wz, math.sqrt(ay * ay + az * az), R, dd


@njit(cache=True, error_model="numpy", inline="always")
def _closing_speed(dy, dz, wy, wz, dist):  # type: ignore[no-untyped-def]
    """How fast the distance ``dist = |d|`` shrinks, ``−dᵀw/|d|`` (``inf`` at ``d = 0``)."""
    return -(dy * wy + dz * wz) / dist if dist > 0.0 else math.inf


@njit(cache=True, error_model="numpy", inline="always")
def _disc_row(x, obstacles, j, params, time_varying):  # type: ignore[no-untyped-def]
    """:func:`obstacle_row` of a disc."""
    h, c, dy, dz, wy, wz, accel, R, dd = _disc_barrier(x, obstacles, j, params, time_varying)
    dist = math.sqrt(dd)
    closing = _closing_speed(dy, dz, wy, wz, dist)
    return h, 2.0 * dy, 2.0 * dz, c, dist - R, closing, accel, 2.0 * dist


@njit(cache=True, error_model="numpy", inline="always")
def cone_barrier(dy, dz, wy, wz, ay, az, radius, beta, eps):  # type: ignore[no-untyped-def]
    """``(h, G_y, G_z, c)`` of the collision-cone barrier (module docstring) of a disc of
    ``radius`` at relative position ``d``, relative velocity ``w``, obstacle acceleration
    ``ö``, gain ``β`` and speed regularisation ``eps`` (``|w|_ε = sqrt(|w|² + eps²)``)."""
    dw = dy * wy + dz * wz
    ww = wy * wy + wz * wz
    speed = math.sqrt(ww + eps * eps)
    q = math.sqrt(max(dy * dy + dz * dz - radius * radius, 0.0))
    h = dw + q * speed
    along = q / speed if speed > 0.0 else 0.0
    gy = dy + along * wy
    gz = dz + along * wz
    spread = speed * dw / q if q > 0.0 else 0.0
    c = (gy * ay + gz * az) - ww - spread - beta * h
    return h, gy, gz, c


@njit(**UNCOUNTED)
def _cone_row(x, obstacles, j, params):  # type: ignore[no-untyped-def]
    """:func:`obstacle_row` of a disc under the collision cone (module docstring)."""
    dy, dz, wy, wz, ay, az = _relative(x, obstacles, j, True)
    R = obstacles[j, Obstacle.SIZE_A] + params[Param.INFLATION]
    h, gy, gz, c = cone_barrier(dy, dz, wy, wz, ay, az, R, params[Param.CBF_BETA], CONE_SPEED_EPS)
    dist = math.sqrt(dy * dy + dz * dz)
    closing = _closing_speed(dy, dz, wy, wz, dist)
    return h, gy, gz, c, dist - R, closing, math.sqrt(ay * ay + az * az), math.hypot(gy, gz)


@njit(**UNCOUNTED)
def _ellipse_obstacle_row(x, obstacles, j, params, time_varying):  # type: ignore[no-untyped-def]
    """:func:`obstacle_row` of an ellipse (``|G| = 1``: the row is in m/s²)."""
    _dy, _dz, wy, wz, ay, az = _relative(x, obstacles, j, time_varying)
    h, ny, nz, c, hdot = _ellipse_row(
        x, obstacles, j, wy, wz, ay, az, params[Param.CBF_ALPHA], params[Param.CBF_BETA],
        params[Param.INFLATION],
    )
    return h, ny, nz, c, h, -hdot, math.sqrt(ay * ay + az * az), 1.0


@njit(cache=True, error_model="numpy", inline="always")
def obstacle_row(x, obstacles, j, params, mode):  # type: ignore[no-untyped-def]
    """``(h, G_y, G_z, c, gap, closing, |ö|, |G|)`` of obstacle ``j``'s row at state ``x``
    under barrier mode ``mode`` (a ``BarrierMode`` value; ``NONE`` reads as time-varying).

    ``gap`` is the distance left to the safety boundary and ``closing`` the speed at which
    it shrinks (for constraint selection)."""
    time_varying = mode != BarrierMode.TIME_INVARIANT.value
    if obstacles[j, Obstacle.SHAPE] == Shape.ELLIPSE.value:
        return _ellipse_obstacle_row(x, obstacles, j, params, time_varying)
    if mode == BarrierMode.COLLISION_CONE.value:
        return _cone_row(x, obstacles, j, params)
    return _disc_row(x, obstacles, j, params, time_varying)


@njit(cache=True, error_model="numpy", inline="always")
def _put_row(G, c, h, k, gy, gz, cj, hj):  # type: ignore[no-untyped-def]
    """Row ``k`` of the barrier arrays: ``G[k] = (G_y, G_z)``, ``c[k]``, ``h[k]``."""
    G[k, 0] = gy
    G[k, 1] = gz
    c[k] = cj
    h[k] = hj


@njit(**UNCOUNTED)
def barrier_rows(x, obstacles, params, flags, accel_guess, G, c, h, keep):  # type: ignore[no-untyped-def]
    """Rows ``G a >= c`` (and ``h``) of every obstacle barrier, then the four walls, at
    state ``x``; ``keep[k] = 1`` for the rows constraint selection lets into the QP (all of
    them without selection). Returns the number of rows.

    Selection keeps a row when its gap to the safety boundary could close within the horizon
    ``T`` under the worst relative motion, ``gap <= max(closing, 0) T + ½ (a_bound + |ö|) T²``,
    or when it could bind for an acceleration as large as ``accel_guess`` (the last
    answer's size plus a margin), ``c > -|G| accel_guess``. Rows left out are checked
    against the answer afterwards, so selection never changes it.
    """
    selecting = flags[Flag.SELECTION] != 0
    k = 0
    mode = flags[Flag.BARRIER_MODE]
    if mode != BarrierMode.NONE.value:
        for j in range(obstacles.shape[0]):
            hj, gy, gz, cj, gap, closing, obstacle_accel, g_norm = obstacle_row(
                x, obstacles, j, params, mode
            )
            _put_row(G, c, h, k, gy, gz, cj, hj)
            if selecting:
                keep[k] = selection.selected(gap, closing, obstacle_accel, cj, g_norm, params,
                                    accel_guess)
            else:
                keep[k] = 1
            k += 1
    if flags[Flag.WALLS] != 0:
        inflation = params[Param.INFLATION]
        alpha = params[Param.CBF_ALPHA]
        beta = params[Param.CBF_BETA]
        for side in range(4):
            ny, nz, offset = wall_geometry(side, params)
            hi = (ny * x[State.Y] + nz * x[State.Z]) - offset - inflation
            hd = ny * x[State.VY] + nz * x[State.VZ]
            cj = -beta * hd - alpha * hi
            _put_row(G, c, h, k, ny, nz, cj, hi)
            if selecting:
                # a wall's row has |G| = 1 and no obstacle acceleration
                keep[k] = selection.selected(hi, -hd, 0.0, cj, 1.0, params, accel_guess)
            else:
                keep[k] = 1
            k += 1
    return k


@njit(**UNCOUNTED)
def barrier_values(x, obstacles, params, flags, n_rows, rows_h, values):  # type: ignore[no-untyped-def]
    """``h`` of every obstacle (as its row defines it) and then of the four walls at ``x``,
    whether or not the barriers are imposed (copied from the rows when they hold them all)."""
    n = obstacles.shape[0]
    if n_rows == n + 4:
        for k in range(n_rows):
            values[k] = rows_h[k]
        return
    mode = flags[Flag.BARRIER_MODE]
    for j in range(n):
        values[j] = obstacle_row(x, obstacles, j, params, mode)[0]
    inflation = params[Param.INFLATION]
    for side in range(4):
        ny, nz, offset = wall_geometry(side, params)
        values[n + side] = (ny * x[State.Y] + nz * x[State.Z]) - offset - inflation


@njit(**UNCOUNTED)
def shape_gap(py, pz, obstacles, j, radius):  # type: ignore[no-untyped-def]
    """The gap between a disc of ``radius`` at ``(py, pz)`` and obstacle ``j``'s true shape
    (negative: they overlap)."""
    if obstacles[j, Obstacle.SHAPE] == Shape.ELLIPSE.value:
        dist = ellipse.distance(
            py,
            pz,
            obstacles[j, Obstacle.CENTRE_Y],
            obstacles[j, Obstacle.CENTRE_Z],
            obstacles[j, Obstacle.SIZE_A],
            obstacles[j, Obstacle.SIZE_B],
            obstacles[j, Obstacle.ANGLE],
        )[0]
        return dist - radius
    return disc_gap(py, pz, obstacles[j, Obstacle.CENTRE_Y], obstacles[j, Obstacle.CENTRE_Z],
                    obstacles[j, Obstacle.SIZE_A], radius)


@njit(cache=True, error_model="numpy", inline="always")
def disc_gap(py, pz, centre_y, centre_z, disc_radius, radius):  # type: ignore[no-untyped-def]
    """The gap ``|p - o| - r_o - r`` between a disc of ``radius`` at ``p = (py, pz)`` and a
    disc of ``disc_radius`` at ``o`` (negative: they overlap)."""
    oy = centre_y - py
    oz = centre_z - pz
    return math.sqrt(oy * oy + oz * oz) - disc_radius - radius


@njit(cache=True, error_model="numpy", inline="always")
def _disc_beyond(py, pz, obstacles, j, radius, gap_min):  # type: ignore[no-untyped-def]
    """Whether disc ``j``'s gap to the vehicle's disc is certainly larger than ``gap_min``,
    decided without a square root: ``|d| > gap_min + r_j + r_v`` is tested as
    ``|d|² > reach²`` with a margin far above the gap's rounding, so a disc it passes
    over could never have been the smallest gap."""
    size = obstacles[j, Obstacle.SIZE_A] + radius
    reach = gap_min + size
    margin = 1e-9 * (1.0 + abs(reach) + size)
    if reach + margin < 0.0:
        return True  # |d| >= 0 > reach
    oy = obstacles[j, Obstacle.CENTRE_Y] - py
    oz = obstacles[j, Obstacle.CENTRE_Z] - pz
    limit = reach + margin
    return oy * oy + oz * oz > limit * limit


@njit(**UNCOUNTED)
def collision_clearance(x, obstacles, radius, arena):  # type: ignore[no-untyped-def]
    """:func:`collision`'s ``(Hit, index)``, then the smallest gap to any obstacle's true
    shape and its obstacle (``inf, -1`` without obstacles), from the same one pass."""
    py = x[State.Y]
    pz = x[State.Z]
    n = obstacles.shape[0]
    j_min = -1
    gap_min = math.inf
    for j in range(n):
        if j > 0 and obstacles[j, Obstacle.SHAPE] != Shape.ELLIPSE.value and _disc_beyond(
            py, pz, obstacles, j, radius, gap_min
        ):
            continue
        gap = shape_gap(py, pz, obstacles, j, radius)
        if j == 0 or gap < gap_min:
            gap_min = gap
            j_min = j
    if n and gap_min < 0.0:
        return Hit.OBSTACLE.value, j_min, gap_min, j_min
    hit, side = wall_hit(py, pz, radius, arena)
    return hit, side, gap_min, j_min


@njit(cache=True, error_model="numpy", inline="always")
def wall_hit(py, pz, radius, arena):  # type: ignore[no-untyped-def]
    """``(Hit.WALL, side)`` of the arena side (``arena = (y_min, y_max, z_min, z_max)``)
    the vehicle's disc at ``(py, pz)`` crosses furthest, else ``(Hit.NONE, -1)``."""
    sides = (
        (py - arena[0]) - radius,
        (arena[1] - py) - radius,
        (pz - arena[2]) - radius,
        (arena[3] - pz) - radius,
    )
    worst = 0
    for side in range(1, 4):
        if sides[side] < sides[worst]:
            worst = side
    if sides[worst] < 0.0:
        return Hit.WALL.value, worst
    return Hit.NONE.value, -1


@njit(**UNCOUNTED)
def collision(x, obstacles, radius, arena):  # type: ignore[no-untyped-def]
    """``(Hit, index)`` of what the vehicle's disc of ``radius`` overlaps at state ``x``:
    the obstacle with the smallest gap if any gap is negative, else the arena side
    (``arena = (y_min, y_max, z_min, z_max)``) furthest crossed, else ``(Hit.NONE.value, -1)``
    (the first half of :func:`collision_clearance`)."""
    hit, index, _, _ = collision_clearance(x, obstacles, radius, arena)
    return hit, index


@njit(**COUNTED)
def shape_gaps(py, pz, centre_y, centre_z, shapes, radius, out):  # type: ignore[no-untyped-def]
    """``out[k, j]``: the gap between the vehicle's disc at ``(py[k], pz[k])`` and obstacle
    ``j`` (shape row ``shapes[j]``) centred at ``(centre_y[k, j], centre_z[k, j])``."""
    table = shapes.copy()
    for j in range(shapes.shape[0]):
        if shapes[j, Obstacle.SHAPE] != Shape.ELLIPSE.value:
            size = shapes[j, Obstacle.SIZE_A]
            for k in range(py.shape[0]):  # shape_gap's disc branch, without the table
                out[k, j] = disc_gap(py[k], pz[k], centre_y[k, j], centre_z[k, j], size, radius)
            continue
        for k in range(py.shape[0]):
            table[j, Obstacle.CENTRE_Y] = centre_y[k, j]
            table[j, Obstacle.CENTRE_Z] = centre_z[k, j]
            out[k, j] = shape_gap(py[k], pz[k], table, j, radius)
