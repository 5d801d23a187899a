"""Validated settings of the vehicle and the controllers (data only, no behaviour).

Every model forbids unknown keys and non-finite numbers, so a typo in a scenario file is an
error that names the field instead of a silently ignored setting.
"""

from __future__ import annotations

import math
from typing import Annotated
from typing import Literal

from pydantic import BaseModel
from pydantic import ConfigDict
from pydantic import Field
from pydantic import model_validator

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]

# the ranges a real vehicle and flight can have (anything else is refused); strict: a bool
# is not a number
Mass = Annotated[float, Field(ge=0.01, le=100.0, allow_inf_nan=False, strict=True)]
Inertia = Annotated[float, Field(ge=1e-7, le=10.0, allow_inf_nan=False, strict=True)]
Length = Annotated[float, Field(ge=0.01, le=2.0, allow_inf_nan=False, strict=True)]
Gravity = Annotated[float, Field(ge=0.1, le=30.0, allow_inf_nan=False, strict=True)]
ThrustToWeight = Annotated[float, Field(gt=1.0, le=20.0, allow_inf_nan=False, strict=True)]
PositionRate = Annotated[float, Field(ge=1.0, le=1e4, allow_inf_nan=False, strict=True)]
AttitudeRate = Annotated[float, Field(ge=1.0, le=1e5, allow_inf_nan=False, strict=True)]

NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class Strict(BaseModel):
    """Base of all settings: unknown keys are errors, numbers must be finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class VehicleParams(Strict):
    """Planar quadrotor (paper §II-A).

    ``thrust_to_weight`` bounds each rotor, ``0 <= F <= F_max`` with
    ``2 F_max = thrust_to_weight * m g``; ``None`` is the paper's unlimited actuator.
    ``radius`` is the vehicle's collision radius (default: the half-arm length ``l``).

    Ranges (what a real vehicle can have; anything else is refused): mass 0.01-100 kg,
    inertia 1e-7-10 kg·m², arm length 0.01-2 m, gravity 0.1-30 m/s², thrust-to-weight
    above 1 and at most 20, radius 0.01-2 m.
    """

    mass: Mass = 0.3
    inertia: Inertia = 1e-5
    arm_length: Length = 0.1
    gravity: Gravity = 9.81
    thrust_to_weight: ThrustToWeight | None = 2.5
    radius: Length | None = None

    @model_validator(mode="after")
    def _check(self) -> VehicleParams:
        if self.thrust_to_weight is not None and self.thrust_to_weight <= 1.0:
            raise ValueError("thrust_to_weight must exceed 1 (the vehicle must be able to hover)")
        return self

    @property
    def collision_radius(self) -> float:
        """Radius of the disc that stands for the vehicle in collision checks."""
        return self.arm_length if self.radius is None else self.radius

    @property
    def max_rotor_force(self) -> float:
        """``F_max`` of one rotor in N (``inf`` when unlimited)."""
        if self.thrust_to_weight is None:
            return math.inf
        return 0.5 * self.thrust_to_weight * self.mass * self.gravity


class CLFSettings(Strict):
    """A Riccati CLF ``V = ηᵀPη`` on a double integrator error ``η = [e, ė]``.

    ``P`` solves ``AᵀP + PA - PBR⁻¹BᵀP + Q = 0`` with ``Q = diag(q_pos, q_vel)``,
    ``R = r``; the QP enforces ``V̇ + γ V <= δ``.
    """

    gamma: PositiveFloat = 1.0
    q_pos: PositiveFloat = 1.0
    q_vel: PositiveFloat = 1.0
    r: PositiveFloat = 1.0


class HOCBFSettings(Strict):
    """Second-order barrier condition ``ḧ + β ḣ + α h >= 0`` (paper eqs. 6, 12, 19).

    ``s² + β s + α`` must have real negative roots (``β² >= 4α``) for the
    high-order CBF guarantee; validation refuses other values.
    """

    alpha: PositiveFloat = 3.0
    beta: PositiveFloat = 4.0

    @model_validator(mode="after")
    def _hurwitz(self) -> HOCBFSettings:
        if self.beta**2 < 4.0 * self.alpha:
            raise ValueError(
                f"(alpha, beta) = ({self.alpha:g}, {self.beta:g}) gives complex roots of "
                "s^2 + beta s + alpha: the HOCBF guarantee needs beta^2 >= 4 alpha"
            )
        return self


class PositionSettings(Strict):
    """Position-level CLF-CBF-QP (paper eqs. 4-6, 18-19; docs/maths.md).

    Decision ``(a_y, a_z, δ[, δ_cbf])``; objective ``||a||² + p δ`` (``clf_slack: linear``)
    or ``||a||² + p δ²`` (``clf_slack: quadratic``).

    ``obstacle_barrier`` is the time-varying barrier (the default), the time-invariant
    baseline, ``collision_cone`` (discs get the first-order collision-cone barrier
    ``ḣ + β h >= 0`` of ``h = ⟨p_rel, v_rel⟩ + |p_rel||v_rel| cos φ``, with the obstacles'
    velocity and acceleration; ellipses and walls keep their time-varying rows;
    :mod:`quadcbf.kernels.barriers`), or ``none`` (the nominal CLF controller).
    ``cbf_slack`` places a slack on the barrier rows: ``none`` (hard barriers, the
    default), ``shared`` (the paper's eqs. 6 and 19 read literally: the CLF's own ``δ``
    relaxes every barrier row too) or ``separate`` (one ``δ_cbf >= 0`` for all rows, cost
    ``cbf_slack_weight · δ_cbf``). Any non-zero barrier slack is logged.

    ``selection`` lets into the QP only the barriers whose gap could close within
    ``selection_horizon`` seconds (paper §IV's constraint pruning); every left-out row is
    checked against the answer and, if violated, added and the QP solved again, so the
    answer is that of the full QP. ``near_set`` (with selection; issue 13,
    ``kernels/near.py``): among 256 obstacles or more a step builds rows only for the
    obstacles within the distance beyond which selection provably leaves a row out and the
    answer meets it, and runs again on the whole table whenever that proof does not cover
    the step; the answer is the same bit for bit (``false`` measures the old way).

    ``relaxation`` is what both layers do when a barrier row must give (issue 8,
    ``kernels/relax.py``): ``prioritised`` (the default) takes the rows in m/s², the
    nearest hard first, the rest weighted by urgency, so the nearest row gives last and a
    wall never gives for a farther obstacle; ``uniform`` is v0.2's one slack over every row
    in its own units (the paper's relaxation; it reproduces the v0.1.0 flights).

    ``lag_compensation: predictive`` imposes the obstacle and wall rows of the position QP
    on the state predicted ``τ`` ahead (``τ``: the attitude loop's equivalent delay,
    measured on the kernels' own closed loop when the controller is built), so the barrier
    condition holds for the acceleration the vehicle will actually realise; ``none`` (the
    default) is today's position layer. ``backup: escape`` (the default) replaces the brake
    of a failed relaxed QP, and challenges a relaxed answer that gives a row whose gap is
    below ``backup_gap`` (m): the answer stands while, held briefly and then followed by
    some escape manoeuvre, it is predicted to keep twice the safety margin; otherwise the
    best two-piece escape manoeuvre (``kernels/escape.py``) replaces it; ``brake`` is
    v0.1's fallback (with ``relaxation: uniform`` it flies the v0.1.0 flights).
    """

    clf: CLFSettings = CLFSettings(gamma=1.0, q_pos=0.1, q_vel=0.2, r=0.1)
    cbf: HOCBFSettings = HOCBFSettings()
    clf_slack_weight: PositiveFloat = 10.0
    clf_slack: Literal["linear", "quadratic"] = "linear"
    obstacle_barrier: Literal["time_varying", "time_invariant", "collision_cone", "none"] = (
        "time_varying"
    )
    wall_barrier: bool = True
    safety_margin: NonNegFloat = 0.05
    cbf_slack: Literal["none", "shared", "separate"] = "none"
    cbf_slack_weight: PositiveFloat = 1e4
    max_tilt: Annotated[float, Field(gt=0, lt=math.pi / 2, allow_inf_nan=False)] = math.radians(35)
    fallback_cbf_weight: PositiveFloat = 1e6
    selection: bool = True
    selection_horizon: PositiveFloat = 0.5
    near_set: bool = True
    relaxation: Literal["prioritised", "uniform"] = "prioritised"
    # issue 8: the attitude loop's lag and the backup manoeuvre (docs/maths.md)
    lag_compensation: Literal["none", "predictive"] = "none"
    backup: Literal["brake", "escape"] = "escape"
    backup_gap: NonNegFloat = 1.0


class AttitudeSettings(Strict):
    """Orientation-level CLF-CBF-QP (paper eqs. 10-12).

    Decision ``(u1, u2, δ_CLF, δ_CBF)``; objective
    ``(u1 - u1d)² + w (u2/l)² + λ_CBF δ_CBF + λ_CLF δ_CLF``.
    ``obstacle_barrier`` imposes the position layer's obstacle and wall barriers again, with
    the same ``(α, β)``, on the real thrust at the current roll; ``tilt_barrier`` is
    ``h = φ_max² - φ²`` with its own gains ``tilt_cbf``.  The moment is weighed through
    the rotor force difference ``u2 / l`` so that both inputs are in newtons; the paper's
    ``u2²`` is ``w = l²`` (0.01 for l = 0.1 m).
    """

    clf: CLFSettings = CLFSettings(gamma=20.0, q_pos=1.0e6, q_vel=2.0e3, r=1.0)
    tilt_cbf: HOCBFSettings = HOCBFSettings(alpha=400.0, beta=50.0)
    moment_weight: PositiveFloat = 0.01
    clf_slack_weight: PositiveFloat = 1e4
    cbf_slack_weight: PositiveFloat = 1e4
    obstacle_barrier: bool = True
    tilt_barrier: bool = True
    max_tilt: Annotated[float, Field(gt=0, lt=math.pi / 2, allow_inf_nan=False)] = math.radians(45)


class Rates(Strict):
    """Loop rates in Hz; inputs are held (zero-order hold) between updates.

    The attitude rate must be a whole multiple of the position rate, and the plant is
    integrated with ``plant_substeps`` RK4 steps per attitude period. Ranges: position
    1-10 000 Hz, attitude 1-100 000 Hz.
    """

    position: PositionRate = 100.0
    attitude: AttitudeRate = 1000.0
    plant_substeps: Annotated[int, Field(ge=1, le=1000)] = 1

    @model_validator(mode="after")
    def _multiple(self) -> Rates:
        ratio = self.attitude / self.position
        if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"attitude rate {self.attitude:g} Hz must be a whole multiple of the "
                f"position rate {self.position:g} Hz"
            )
        return self

    @property
    def attitude_ticks_per_position(self) -> int:
        """How many attitude steps make one position period."""
        return round(self.attitude / self.position)


class ControllerSettings(Strict):
    """Settings of the hierarchical controller: both layers, the mapping and the QP backend.

    ``solver`` names a backend of :mod:`quadcbf.qp` (``goldfarb-idnani``, the compiled exact
    solver, by default; ``daqp``, ``quadprog``, ``qpsolvers:NAME``); it is checked when the
    controller is built, since which solvers exist depends on the machine, not the data."""

    position: PositionSettings = PositionSettings()
    attitude: AttitudeSettings = AttitudeSettings()
    thrust_mapping: Literal["projection", "norm"] = "projection"
    solver: str = "goldfarb-idnani"
