"""The path-parameter governor: a planned reference that waits for a vehicle that lags.

A plan is a time law ``P(τ)`` (position at the plan's own time ``τ``; ``P'`` and ``P''``
are its velocity and acceleration in that time). Without a governor ``τ = t``. With one,
``τ`` advances at the rate

    τ̇ = σ(e),   e = |p − P(τ)|,

where ``p`` is the vehicle's position and ``σ`` falls smoothly from 1 to 0 as the tracking
error ``e`` grows from ``error_m`` to ``stop_m``:

    σ(e) = 1 − h((e − error_m) / (stop_m − error_m)),   h(x) = 10x³ − 15x⁴ + 6x⁵ on [0, 1]

(``h`` is the minimum-jerk law, clipped: ``σ = 1`` below ``error_m``, ``σ = 0`` beyond
``stop_m``, and ``σ'`` is continuous and zero at both ends). The reference handed to the
CLF is the time law at ``τ`` with its derivatives by the chain rule:

    p_ref = P(τ),   v_ref = P'(τ) τ̇,   a_ref = P''(τ) τ̇² + P'(τ) τ̈,
    τ̈ = σ'(e) ė,   ė = û · (ṗ − v_ref),   û = (p − p_ref) / e.

``τ̇`` is continuous because ``e`` is (``p`` and ``p_ref`` are), and ``τ̈`` is continuous
because ``σ'`` and the vehicle's velocity ``ṗ`` are: ``p_ref``, ``v_ref`` and ``a_ref`` do
not jump. No filter is needed, and the reference never runs ahead of the vehicle by more
than ``stop_m``: at ``e = stop_m`` it stops (``τ̇ = 0``), so only the vehicle can open the
gap further. The clock is integrated at each observation (a second-order Taylor step in
``τ``, the rate then set from the new error); between observations ``τ`` is extrapolated
with the same Taylor step, so ``state(t)`` is defined at any ``t``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from quadcbf.errors import QuadcbfError
from quadcbf.planning.trajectory import State
from quadcbf.planning.trajectory import minimum_jerk

Array = NDArray[np.float64]


def governor_rate(error: float, error_m: float, stop_m: float) -> tuple[float, float]:
    """``(σ(e), σ'(e))``: the governor's rate at tracking error ``error`` (1 up to
    ``error_m``, 0 from ``stop_m``, the minimum-jerk step between; see the module)."""
    width = stop_m - error_m
    h, dh, _ = minimum_jerk((error - error_m) / width)
    return 1.0 - h, -dh / width


class Governor:
    """The clock ``τ`` of a governed reference (see the module for the maths).

    ``error_m`` (≥ 0): the tracking error where the rate starts to fall; ``stop_m``
    (> ``error_m``): where it reaches 0. Both finite metres, else :class:`QuadcbfError`.
    """

    def __init__(self, error_m: float, stop_m: float) -> None:
        for name, value in (("governor_error_m", error_m), ("governor_stop_m", stop_m)):
            if not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
                raise QuadcbfError(f"planner.{name}: must be a finite number >= 0, got {value!r}")
        if stop_m <= error_m:
            raise QuadcbfError(
                f"planner.governor_stop_m: must exceed governor_error_m ({error_m}), got {stop_m}"
            )
        self.error_m, self.stop_m = float(error_m), float(stop_m)
        self.reset()

    def reset(self, t: float = 0.0) -> None:
        """A new flight at ``t``: ``τ = t``, rate 1, the vehicle on the reference."""
        self.t = float(t)
        self.tau = float(t)
        self.rate = 1.0
        self.rate_dot = 0.0
        self.error = 0.0
        self.max_error = 0.0

    def clock(self, t: float) -> tuple[float, float, float]:
        """``(τ, τ̇, τ̈)`` at ``t``: the last observation's, extrapolated by a Taylor step."""
        dt = float(t) - self.t
        if dt == 0.0:
            return self.tau, self.rate, self.rate_dot
        tau = self.tau + self.rate * dt + 0.5 * self.rate_dot * dt * dt
        rate = min(max(self.rate + self.rate_dot * dt, 0.0), 1.0)
        return max(tau, self.tau) if dt > 0 else tau, rate, self.rate_dot

    def observe(self, t: float, position: Array, velocity: Array,
                law: Callable[[float], State]) -> None:
        """Advance the clock to ``t`` and set its rate from the vehicle's ``position`` and
        ``velocity`` against the time law ``law(τ) = (P, P', P'')``."""
        self.tau = self.clock(t)[0]
        self.t = float(t)
        p_plan, v_plan, _ = law(self.tau)
        offset = np.asarray(position, float) - p_plan
        error = float(np.hypot(offset[0], offset[1]))
        sigma, dsigma = governor_rate(error, self.error_m, self.stop_m)
        growth = 0.0
        if error > 0.0 and dsigma != 0.0:
            growth = float(offset @ (np.asarray(velocity, float) - v_plan * sigma)) / error
        self.rate, self.rate_dot = sigma, dsigma * growth
        self.error = error
        self.max_error = max(self.max_error, error)

    def state(self, t: float, law: Callable[[float], State]) -> State:
        """``(p_ref, v_ref, a_ref)`` at ``t``: ``P(τ)``, ``P'(τ) τ̇``,
        ``P''(τ) τ̇² + P'(τ) τ̈``."""
        tau, rate, rate_dot = self.clock(t)
        p, v, a = law(tau)
        return p, v * rate, a * (rate * rate) + v * rate_dot

    @property
    def delay(self) -> float:
        """``t − τ`` at the last observation: how long the reference has waited so far."""
        return self.t - self.tau
