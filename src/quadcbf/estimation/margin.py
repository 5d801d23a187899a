"""Measurement-robust barrier margins: each obstacle inflated by ``k σ`` of the estimates'
position error (in the spirit of measurement-robust CBFs, Dean et al. 2020, Cosner et al.
2021: tighten the safe set by a bound on what the estimation error can do to ``h``).

The controller sees the vehicle at ``p̂`` and obstacle ``j`` at ``ô_j``; the true relative
position is ``(p - o_j) = (p̂ - ô_j) + e``, ``e = e_p - e_o``. The distance the barriers
measure, ``|p - o_j|``, differs from ``|p̂ - ô_j|`` by at most ``|e|`` and, to first order,
by ``nᵀe`` along the line of sight ``n``, whose standard deviation is at most

    σ_j = sqrt(λ_max(Σ_p + Σ_o,j))

(``Σ_p``, ``Σ_o,j``: the 2 × 2 position covariances of the two estimates, independent
errors). So ``|p̂ - ô_j| >= R + k σ_j`` keeps ``|p - o_j| >= R`` with probability at least
``Φ(k)`` per instant along any line of sight; inflating obstacle ``j`` by ``m_j = k σ_j``
imposes exactly that with the unchanged barrier rows. ``λ_max`` (not the line-of-sight
variance) is used so that the margin is a property of the obstacle, not of the vehicle's
bearing to it.

Both covariances are those of the positions predicted ``τ`` ahead of the estimates'
stamps, ``τ = (prediction span to the tick the command acts) + horizon``, each with its own
model's transition and process noise: for a ``[p, v(, a)]`` block per axis
``Σ(τ) = [F(τ) P F(τ)ᵀ + Q(τ)]_pp``. The horizon carries the velocity (and acceleration)
uncertainty over the barrier's time scale into the margin: ``τ² σ_v²`` and the
cross-covariance terms.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from quadcbf.estimation.kalman import white_acceleration
from quadcbf.estimation.kalman import white_jerk
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Shape
from quadcbf.kernels.layout import State

Array = NDArray[np.float64]


def largest_eigenvalue(cov: Array) -> float:
    """``λ_max`` of a symmetric 2 × 2 matrix: ``(a + c)/2 + sqrt(((a - c)/2)² + b²)``."""
    a, b, c = float(cov[0, 0]), float(0.5 * (cov[0, 1] + cov[1, 0])), float(cov[1, 1])
    return 0.5 * (a + c) + math.hypot(0.5 * (a - c), b)


def vehicle_position_covariance(p: Array, span: float, sigma_accel: float) -> Array:
    """The 2 × 2 covariance of the vehicle's ``(y, z)`` predicted ``span`` seconds ahead of
    an estimate of covariance ``p`` (6 × 6 state, or 8 × 8 with the acceleration bias
    ``d_y, d_z`` last): ``J p Jᵀ + q``, ``J`` the position rows of ``p + v τ (+ d τ²/2)``,
    ``q = σ_a² τ⁴/4 I`` (white acceleration)."""
    n = p.shape[0]
    jac = np.zeros((2, n))
    for row, (pos, vel) in enumerate(((State.Y, State.VY), (State.Z, State.VZ))):
        jac[row, pos] = 1.0
        jac[row, vel] = span
        if n > State.OMEGA + 1:
            jac[row, State.OMEGA + 1 + row] = 0.5 * span * span
    _, q = white_acceleration(span, sigma_accel)
    return jac @ p @ jac.T + q[0, 0] * np.eye(2)


def obstacle_position_variance(cov: Array, span: float, sigma_process: float) -> float:
    """Per-axis variance of a tracked obstacle's position ``span`` seconds ahead of its
    estimate (``cov``: the ``[o, ȯ]`` (cv) or ``[o, ȯ, ö]`` (ca) covariance of one axis):
    ``[F P Fᵀ + Q]_00`` of the tracker's own model."""
    return float(obstacle_position_variances(cov[None], span, sigma_process)[0])


def obstacle_position_variances(covs: Array, span: float, sigma_process: float) -> Array:
    """:func:`obstacle_position_variance` of every track ``covs[j]`` (all of one model),
    with the model's ``F`` and ``Q`` for ``span`` made once."""
    model = white_jerk if covs.shape[1] == 3 else white_acceleration
    f, q = model(span, sigma_process)
    return np.array([(f @ cov @ f.T + q)[0, 0] for cov in covs], dtype=np.float64)


def robust_margins(k: float, vehicle: Array, obstacle_variances: Array) -> Array:
    """``m_j = k sqrt(λ_max(Σ_p + s_j² I))`` per obstacle (``vehicle`` = ``Σ_p``, 2 × 2;
    ``obstacle_variances`` = ``s_j²``, the trackers' per-axis position variances)."""
    return np.array([k * math.sqrt(max(largest_eigenvalue(vehicle + s * np.eye(2)), 0.0))
                     for s in obstacle_variances], dtype=np.float64)


def inflate(table: Array, margins: Array) -> Array:
    """The obstacle table with obstacle ``j`` grown by ``margins[j]`` (a copy).

    A disc's radius grows by ``m`` (exact: the barriers see ``R + m``). An ellipse is
    scaled about its centre by ``s = 1 + m / min(A, B)``: the scaled ellipse holds every
    point within ``m`` of the original (its support function exceeds the original's by
    ``(s - 1) sqrt(A² u_1² + B² u_2²) >= m``), so the margin is kept, conservatively.
    ``BOUND`` grows with the shape."""
    out = table.copy()
    if margins.shape != (table.shape[0],):
        raise ValueError(f"margins: expected {table.shape[0]} values, got {margins.shape}")
    ellipse = out[:, Obstacle.SHAPE] == Shape.ELLIPSE.value
    disc = ~ellipse
    out[disc, Obstacle.SIZE_A] += margins[disc]
    out[disc, Obstacle.BOUND] += margins[disc]
    if np.any(ellipse):
        small = np.minimum(out[ellipse, Obstacle.SIZE_A], out[ellipse, Obstacle.SIZE_B])
        scale = 1.0 + margins[ellipse] / small
        for col in (Obstacle.SIZE_A, Obstacle.SIZE_B, Obstacle.BOUND):
            out[ellipse, col] *= scale
    return out
