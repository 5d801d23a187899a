"""A Kalman tracker per obstacle: ``o``, ``ȯ`` (and ``ö``) from noisy position detections.

``cv``: per axis ``[o, ȯ]`` with a white-acceleration model (``ö`` reported as 0); ``ca``:
``[o, ȯ, ö]`` with a white-jerk model. Both axes share one covariance per obstacle (same
model, same measurement). Obstacles are identified by their index (association by
identity): a dropped detection skips that obstacle's update, its estimate coasts on the
model. The tracker runs at the detections' time stamps; :meth:`extrapolate` carries it to
any later time.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from quadcbf.estimation.kalman import predict
from quadcbf.estimation.kalman import update
from quadcbf.estimation.kalman import white_acceleration
from quadcbf.estimation.kalman import white_jerk
from quadcbf.kernels.layout import Obstacle

Array = NDArray[np.float64]


class ObstacleTracker:
    """Per-obstacle Kalman trackers (module docstring); the estimate refers to tick ``stamp``."""

    def __init__(self, model: str, positions: Array, sigma_detect: float, sigma_process: float,
                 dt: float, sigma_velocity0: float = 2.0, sigma_accel0: float = 2.0) -> None:
        self.model = model
        self.order = 3 if model == "ca" else 2
        self.dt = dt
        self.sigma_process = sigma_process
        n = positions.shape[0]
        self.mean = np.zeros((n, self.order, 2))
        self.mean[:, 0, :] = positions
        spreads = [max(sigma_detect, 1e-6) ** 2, sigma_velocity0**2, sigma_accel0**2]
        p0 = np.diag(spreads[: self.order])
        self.cov = np.repeat(p0[None], n, axis=0)
        self.r = np.array([[max(sigma_detect, 1e-6) ** 2]])
        self.h = np.zeros((1, self.order))
        self.h[0, 0] = 1.0
        self.stamp = 0

    def _model(self, ticks: int) -> tuple[Array, Array]:
        span = ticks * self.dt
        if self.order == 3:
            return white_jerk(span, self.sigma_process)
        return white_acceleration(span, self.sigma_process)

    def predict_to(self, stamp: int) -> None:
        """Predict every obstacle to tick ``stamp``."""
        if stamp <= self.stamp:
            return
        f, q = self._model(stamp - self.stamp)
        for j in range(self.mean.shape[0]):
            self.mean[j], self.cov[j] = predict(self.mean[j], self.cov[j], f, q)
        self.stamp = stamp

    def correct(self, seen: NDArray[np.bool_], table: Array) -> None:
        """Fuse the detections of the obstacles ``seen`` (centres in ``table``)."""
        for j in np.flatnonzero(seen):
            for axis, col in ((0, Obstacle.CENTRE_Y), (1, Obstacle.CENTRE_Z)):
                x, p, _ = update(self.mean[j, :, axis], self.cov[j], table[j, col : col + 1],
                                 self.h, self.r)
                self.mean[j, :, axis] = x
                if axis == 1:
                    self.cov[j] = p

    def extrapolate(self, stamp: int) -> Array:
        """``(o, ȯ, ö)`` of every obstacle at tick ``stamp >= self.stamp`` (N × 3 × 2)."""
        f, _ = self._model(max(stamp - self.stamp, 0))
        out = np.zeros((self.mean.shape[0], 3, 2))
        out[:, : self.order, :] = np.einsum("ab,nbc->nac", f, self.mean)
        return out
