"""The controller's model of its rotors: what they deliver, tick by tick, for what was sent.

Real rotors do not change their force at once. With a first-order lag of time constant
``τ`` each rotor force obeys ``Ḟ_i = (c_i − F_i)/τ`` for the command ``c_i``. The inputs
``u1 = F_l + F_r`` and ``u2 = l (F_r − F_l)`` are a linear map of the two forces, so the pair
``(u1, u2)`` follows the same law. Over one tick of length ``dt`` with the command ``c``
held and ``F₀`` delivered at its start, the exact solution gives

    F(dt)   = c + (F₀ − c) e^{−dt/τ}                    (delivered at the tick's end)
    F̄       = c + (F₀ − c) (τ/dt) (1 − e^{−dt/τ})       (the tick's mean)

The estimator's nominal model holds its input constant over a tick, so it is given the
tick's mean ``F̄``: the impulse the lagged rotors deliver over the tick, exactly. Without
this model the vehicle filter and the latency prediction assume that the torque of a new
command acts at once, and with a 30 ms motor lag the roll rate they predict runs ahead of
the true one: the roll loop then rings and, in dense moving fields, goes past its tilt
limit (measured in docs/sensing.md, "Issue 9's must-show at scale").

``τ = 0`` is the instant-rotor model: the delivered inputs are the sent ones (the very same
array, so a flight without the model is unchanged bit for bit).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class RotorLagModel:
    """Tick means of what first-order rotors deliver for the commands sent.

    ``sent[k] = (u1, u2)`` is the command the rotors are sent at tick ``k`` (the caller
    fills it in tick order); ``delivered`` holds the tick means ``F̄_k`` up to the last tick
    :meth:`extend_to` was asked for. ``initial``: the inputs delivered at tick 0's start.
    """

    def __init__(self, time_constant: float, dt: float, sent: Array, initial: Array) -> None:
        if not (math.isfinite(time_constant) and time_constant >= 0.0):
            raise ValueError(f"time_constant: must be finite and >= 0, got {time_constant}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be finite and > 0, got {dt}")
        self.time_constant = time_constant
        self.sent = sent
        self.delivered = sent.copy() if time_constant > 0.0 else sent
        self._force = np.array(initial, dtype=float)  # delivered at the next tick's start
        self._ticks = 0  # delivered[:_ticks] is final
        self._decay = math.exp(-dt / time_constant) if time_constant > 0.0 else 0.0
        self._mean_weight = (time_constant / dt) * (1.0 - self._decay) if time_constant > 0.0 \
            else 0.0

    @property
    def force(self) -> Array:
        """What is delivered at the start of tick :attr:`ticks` (``(u1, u2)``)."""
        return self._force.copy()

    @property
    def ticks(self) -> int:
        """How many ticks of ``delivered`` are final."""
        return self._ticks

    def extend_to(self, tick: int) -> Array:
        """Make ``delivered[:tick]`` final (``sent[:tick]`` must be known) and return it all."""
        if self.time_constant > 0.0:
            while self._ticks < tick:
                command = self.sent[self._ticks]
                gap = self._force - command
                self.delivered[self._ticks] = command + gap * self._mean_weight
                self._force = command + gap * self._decay
                self._ticks += 1
        else:
            self._ticks = max(self._ticks, tick)
        return self.delivered
