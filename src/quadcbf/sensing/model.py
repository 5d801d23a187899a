"""The sensors: what reaches the controller of the true state and obstacles, and when.

Time is counted in attitude ticks ``k`` (``t = k dt``). At every tick the vehicle's state is
measured, ``z_k = x_k + n_k``, ``n_k ~ N(0, diag(σ_p², σ_v², σ_p², σ_v², σ_φ², σ_φ̇²))``.
Every ``obstacle_every`` ticks each obstacle's centre is detected, ``d_k = o_k + m_k``,
``m_k ~ N(0, σ_o² I)``, unless it drops out (probability ``dropout``). A measurement taken
at tick ``k`` reaches the controller at tick ``k + L`` (``L = round(latency_s / dt)``).

All randomness comes from one ``numpy.random.Generator`` and is drawn in a fixed order
(six normals per tick; per detection tick ``2N`` normals then ``N`` uniforms), so the same
seed gives the same measurements bit for bit, whatever the noise levels are.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import Obstacle
from quadcbf.scenarios.schema import SensingSpec

Array = NDArray[np.float64]


def ticks(seconds: float, dt: float) -> int:
    """``seconds`` as a whole number of ticks of ``dt`` (rounded)."""
    return round(seconds / dt)


class Sensors:
    """The measurement model of :mod:`quadcbf.sensing.model` (module docstring)."""

    def __init__(self, spec: SensingSpec, dt: float, n_obstacles: int,
                 rng: np.random.Generator) -> None:
        self.spec = spec
        self.dt = dt
        self.n = n_obstacles
        self.rng = rng
        self.latency = ticks(spec.latency_s, dt)
        self.actuation_latency = ticks(spec.actuation_latency_s, dt)
        rate = spec.obstacle_rate_hz
        self.obstacle_every = 1 if rate is None else max(1, ticks(1.0 / rate, dt))
        p, v = spec.position_noise_m, spec.velocity_noise_mps
        self.sigma = np.array([p, v, p, v, spec.roll_noise_rad, spec.roll_rate_noise_radps])
        self._states: deque[tuple[int, Array]] = deque()
        self._detections: deque[tuple[int, NDArray[np.bool_], Array]] = deque()

    @property
    def state_covariance(self) -> Array:
        """``R``, the covariance of the state measurement noise."""
        return np.diag(self.sigma**2)

    def sense(self, k: int, x: Array, table: Array) -> None:
        """Take tick ``k``'s measurements of the true state ``x`` and obstacle ``table``."""
        noise = self.rng.standard_normal(STATE_SIZE)
        self._states.append((k, x[:STATE_SIZE] + self.sigma * noise))
        if k % self.obstacle_every == 0:
            noise_o = self.rng.standard_normal((self.n, 2))
            seen = self.rng.random(self.n) >= self.spec.dropout
            detected = table.copy()
            detected[:, Obstacle.CENTRE_Y] += self.spec.obstacle_position_noise_m * noise_o[:, 0]
            detected[:, Obstacle.CENTRE_Z] += self.spec.obstacle_position_noise_m * noise_o[:, 1]
            self._detections.append((k, seen, detected))

    def state_arrivals(self, k: int) -> list[tuple[int, Array]]:
        """The state measurements that reach the controller at tick ``k``: ``(stamp, z)``."""
        out = []
        while self._states and self._states[0][0] + self.latency <= k:
            out.append(self._states.popleft())
        return out

    def detection_arrivals(self, k: int) -> list[tuple[int, NDArray[np.bool_], Array]]:
        """The detections that reach the controller at tick ``k``: ``(stamp, seen, table)``
        (the table's velocity and acceleration columns are the truth's, used only by
        ``tracker: none``)."""
        out = []
        while self._detections and self._detections[0][0] + self.latency <= k:
            out.append(self._detections.popleft())
        return out
