"""The scenario schema: everything a run needs, as validated data (docs/architecture.md).

A scenario names the arena, the start and goal (or a reference path), the obstacles with
their motion, the vehicle, the controller settings, the loop rates, the duration and the
seed. Unknown keys, wrong types, non-finite numbers, negative radii or rates, a non-Hurwitz
``(α, β)``, and a start or goal inside an obstacle or outside the arena are all refused.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING
from typing import Annotated
from typing import Any
from typing import Literal

import numpy as np
from pydantic import BaseModel
from pydantic import Field
from pydantic import SerializerFunctionWrapHandler
from pydantic import field_validator
from pydantic import model_serializer
from pydantic import model_validator

from quadcbf.settings import ControllerSettings
from quadcbf.settings import FiniteFloat
from quadcbf.settings import NonNegFloat
from quadcbf.settings import PositiveFloat
from quadcbf.settings import Rates
from quadcbf.settings import Strict
from quadcbf.settings import VehicleParams

if TYPE_CHECKING:
    from quadcbf.world.obstacles import Disc
    from quadcbf.world.obstacles import Ellipse

Vec2 = tuple[FiniteFloat, FiniteFloat]
Range = tuple[NonNegFloat, NonNegFloat]


class ArenaSpec(Strict):
    """The box the vehicle flies in (paper: 10 m × 10 m); its sides are barriers."""

    y_min: FiniteFloat = 0.0
    y_max: FiniteFloat = 10.0
    z_min: FiniteFloat = 0.0
    z_max: FiniteFloat = 10.0

    @model_validator(mode="after")
    def _order(self) -> ArenaSpec:
        if self.y_max <= self.y_min:
            raise ValueError("y_max must be greater than y_min")
        if self.z_max <= self.z_min:
            raise ValueError("z_max must be greater than z_min")
        return self


class StaticMotion(Strict):
    """A fixed centre."""

    kind: Literal["static"] = "static"
    position: Vec2


class ConstantVelocityMotion(Strict):
    """``o(t) = o0 + v (t - t0)`` (paper eq. 16)."""

    kind: Literal["constant_velocity"]
    position: Vec2
    velocity: Vec2
    t0: FiniteFloat = 0.0


class SinusoidMotion(Strict):
    """``o(t) = c + A ⊙ sin(ω t + ψ)`` per axis."""

    kind: Literal["sinusoid"]
    center: Vec2
    amplitude: Vec2
    omega: Vec2
    phase: Vec2 = (0.0, 0.0)


class WaypointsMotion(Strict):
    """Constant speed along a polyline, looping back to the first point if ``loop``."""

    kind: Literal["waypoints"]
    points: Annotated[list[Vec2], Field(min_length=2)]
    speed: NonNegFloat
    loop: bool = True


def motion_bounds(motion: BaseModel | None, duration: float) -> np.ndarray:
    """Bounds of ``|o|``, ``|ȯ|``, ``|ö|`` and of the sinusoid's phase ``|ω t + ψ|`` over
    ``0 <= t <= duration`` (per axis; ``inf`` or NaN where the motion overflows)."""
    with np.errstate(over="ignore", invalid="ignore"):
        if isinstance(motion, ConstantVelocityMotion):
            p, v = np.abs(motion.position), np.abs(motion.velocity)
            return np.concatenate([p + v * (duration + abs(motion.t0)), v])
        if isinstance(motion, SinusoidMotion):
            a, w = np.abs(motion.amplitude), np.abs(motion.omega)
            phase = w * duration + np.abs(motion.phase)
            return np.concatenate([np.abs(motion.center) + a, a * w, a * w * w, phase])
    return np.zeros(1)  # static and waypoint motions stay within their finite points


MotionSpec = Annotated[
    StaticMotion | ConstantVelocityMotion | SinusoidMotion | WaypointsMotion,
    Field(discriminator="kind"),
]


class DiscShape(Strict):
    """A disc of ``radius`` (m); the same as the obstacle's own ``radius`` key."""

    kind: Literal["disc"] = "disc"
    radius: PositiveFloat


class EllipseShape(Strict):
    """An ellipse of semi-axes ``semi_axes = [a, b]`` (m) along its own axes, turned by
    ``angle`` (rad, counter-clockwise from the ``y`` axis). It translates with the
    obstacle's motion; its angle is fixed."""

    kind: Literal["ellipse"]
    semi_axes: tuple[PositiveFloat, PositiveFloat]
    angle: FiniteFloat = 0.0


ShapeSpec = Annotated[DiscShape | EllipseShape, Field(discriminator="kind")]


class ObstacleSpec(Strict):
    """An obstacle: a disc of ``radius`` or a ``shape``; ``position`` for a static one, or a
    ``motion``."""

    radius: PositiveFloat | None = None
    shape: ShapeSpec | None = None
    position: Vec2 | None = None
    motion: MotionSpec | None = None
    name: str = ""

    @model_validator(mode="after")
    def _one_of(self) -> ObstacleSpec:
        if (self.position is None) == (self.motion is None):
            raise ValueError("give exactly one of 'position' (static) or 'motion'")
        if (self.radius is None) == (self.shape is None):
            raise ValueError("give exactly one of 'radius' (a disc) or 'shape'")
        return self

    def geometry(self) -> Disc | Ellipse:
        """The obstacle's shape."""
        # the world's shapes imported here, not with the schema: they import numba, which
        # validating a scenario without obstacles (a campaign's random field) does not need
        from quadcbf.world.obstacles import Disc
        from quadcbf.world.obstacles import Ellipse

        if isinstance(self.shape, EllipseShape):
            return Ellipse((self.shape.semi_axes[0], self.shape.semi_axes[1]), self.shape.angle)
        if isinstance(self.shape, DiscShape):
            return Disc(self.shape.radius)
        assert self.radius is not None
        return Disc(self.radius)

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest disc around the centre that holds the shape (m)."""
        return self.geometry().bound

    def resolved_motion(self) -> MotionSpec:
        """The motion, with a bare ``position`` read as a static one."""
        if self.motion is not None:
            return self.motion
        assert self.position is not None
        return StaticMotion(position=self.position)

    def initial_position(self) -> tuple[float, float]:
        """The centre at ``t = 0``."""
        m = self.resolved_motion()
        if isinstance(m, StaticMotion):
            return m.position
        if isinstance(m, ConstantVelocityMotion):
            return (m.position[0] - m.velocity[0] * m.t0, m.position[1] - m.velocity[1] * m.t0)
        if isinstance(m, SinusoidMotion):
            return (
                m.center[0] + m.amplitude[0] * math.sin(m.phase[0]),
                m.center[1] + m.amplitude[1] * math.sin(m.phase[1]),
            )
        return m.points[0]


#: the most obstacles a random field may ask for (issue 13: large fields with the spatial
#: index; the loader also bounds a flight's log, see ``loader.MAX_LOG_VALUES``)
MAX_RANDOM_OBSTACLES = 100_000


class RandomField(Strict):
    """A seeded random obstacle field (expanded with the scenario's seed when built).

    ``sparse``: static discs anywhere in the arena; ``dense``: static discs packed in the
    corridor between start and goal; ``dynamic``: moving discs with peak speeds in
    ``speed``, half sinusoidal sweeps (smooth back-and-forth patrols inside the arena), half
    constant-velocity crossings along random lines through the arena (they may start and
    end outside it). No obstacle is placed within ``clearance`` (plus the vehicle's radius)
    of the start or the goal; a moving one along its whole path (a crossing: its whole
    line). The field depends on the seed, this spec, the arena, the start, the goal and the
    vehicle's radius only: not on the duration or any controller setting.
    """

    kind: Literal["sparse", "dense", "dynamic"]
    count: Annotated[int, Field(ge=0, le=MAX_RANDOM_OBSTACLES)]
    radius: Range = (0.3, 0.6)
    speed: Range = (0.3, 1.0)
    clearance: NonNegFloat = 0.5
    spacing: NonNegFloat = 0.3
    corridor_width: PositiveFloat = 4.0

    @model_validator(mode="after")
    def _ranges(self) -> RandomField:
        for name in ("radius", "speed"):
            lo, hi = getattr(self, name)
            if hi < lo:
                raise ValueError(f"{name}: the upper end {hi:g} is below the lower end {lo:g}")
        if self.radius[0] <= 0:
            raise ValueError("radius: must be positive")
        return self


class ReferenceSpec(Strict):
    """What the position CLF tracks: the goal as a set-point, or a straight line from start
    to goal flown with a minimum-jerk profile at peak ``speed``."""

    kind: Literal["setpoint", "line"] = "setpoint"
    speed: PositiveFloat = 1.0


class SensingSpec(Strict):
    """How the controller sees the world (docs/sensing.md). Every key defaults to today's
    perfect sensing: an empty ``sensing:`` block flies the same flight bit for bit.

    Noise keys are standard deviations of zero-mean Gaussian noise (seeded from the
    scenario's seed). ``obstacle_rate_hz``: obstacle detections arrive at this rate
    (``None``: every attitude tick). ``latency_s``: the state measurement and the
    detections reach the controller this late; ``actuation_latency_s``: a command reaches
    the rotors this late (both rounded to whole attitude ticks). ``dropout``: the
    probability that a detection is missed.

    ``estimator``: the vehicle's state estimate, ``kalman`` (an extended Kalman filter on
    the nominal plant with the applied commands), ``none`` (the raw, delayed measurement),
    or ``auto`` (``kalman`` if any vehicle noise is set, else ``none``). ``tracker``: the
    obstacles' estimate, ``cv`` / ``ca`` (a constant-velocity / constant-acceleration
    Kalman filter per obstacle on the position detections: velocity and acceleration are
    estimated, not measured), ``none`` (the delayed detections with their true velocity and
    acceleration) or ``auto`` (``cv`` if obstacle noise, a detection rate or dropouts are
    set, else ``none``). ``compensate_latency``: predict the estimates forward by the known
    sensing + actuation latency before the controller sees them. ``process_noise_accel`` /
    ``process_noise_roll``: the filters' white-noise intensities (m/s², rad/s²);
    ``obstacle_process_noise``: the tracker's (m/s² for ``cv``, m/s³ for ``ca``).

    ``robust_margin_sigma`` ``k`` (0: off, today's flight bit for bit): every obstacle is
    inflated by ``k σ_j``, ``σ_j² = λ_max`` of the covariance of the vehicle's minus
    obstacle ``j``'s estimated position, predicted ``robust_margin_horizon_s`` beyond the
    time the command acts (a measurement-robust barrier margin, docs/sensing.md).
    ``estimate_disturbance``: the vehicle filter also estimates a constant acceleration
    bias ``d`` (random walk of intensity ``disturbance_process_noise``, m/s² per √s) and the
    controller compensates its vertical part (integral action against a mass error).
    ``model_motor_time_constant_s`` (0: rotors act at once, today's flight bit for bit): the
    time constant of the first-order rotor lag the estimator's prediction assumes; the
    vehicle filter and the latency prediction are then given what such rotors deliver for
    the commands sent, not the commands (docs/sensing.md, "The rotor model").
    """

    position_noise_m: NonNegFloat = 0.0
    velocity_noise_mps: NonNegFloat = 0.0
    roll_noise_rad: NonNegFloat = 0.0
    roll_rate_noise_radps: NonNegFloat = 0.0
    obstacle_position_noise_m: NonNegFloat = 0.0
    obstacle_rate_hz: PositiveFloat | None = None
    latency_s: Annotated[float, Field(ge=0, le=1.0, allow_inf_nan=False)] = 0.0
    actuation_latency_s: Annotated[float, Field(ge=0, le=1.0, allow_inf_nan=False)] = 0.0
    dropout: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = 0.0
    estimator: Literal["auto", "kalman", "none"] = "auto"
    tracker: Literal["auto", "cv", "ca", "none"] = "auto"
    compensate_latency: bool = True
    process_noise_accel: PositiveFloat = 2.0
    process_noise_roll: PositiveFloat = 200.0
    obstacle_process_noise: PositiveFloat = 2.0
    robust_margin_sigma: Annotated[float, Field(ge=0, le=10.0, allow_inf_nan=False)] = 0.0
    robust_margin_horizon_s: Annotated[float, Field(ge=0, le=5.0, allow_inf_nan=False)] = 0.0
    estimate_disturbance: bool = False
    disturbance_process_noise: PositiveFloat = 2.0
    model_motor_time_constant_s: Annotated[float, Field(ge=0, le=1.0, allow_inf_nan=False)] = 0.0

    @model_validator(mode="after")
    def _disturbance_needs_the_filter(self) -> SensingSpec:
        if self.estimate_disturbance and self.estimator == "none":
            raise ValueError("estimate_disturbance: needs the vehicle filter "
                             "(estimator: kalman or auto), got estimator: none")
        return self

    @property
    def vehicle_noisy(self) -> bool:
        """Whether any vehicle measurement is noisy."""
        return (self.position_noise_m, self.velocity_noise_mps, self.roll_noise_rad,
                self.roll_rate_noise_radps) != (0.0, 0.0, 0.0, 0.0)

    def resolved_estimator(self) -> str:
        """``kalman`` or ``none``."""
        if self.estimator == "auto":
            return "kalman" if self.vehicle_noisy or self.estimate_disturbance else "none"
        return self.estimator

    def resolved_tracker(self) -> str:
        """``cv``, ``ca`` or ``none``."""
        if self.tracker == "auto":
            degraded = (self.obstacle_position_noise_m > 0 or self.obstacle_rate_hz is not None
                        or self.dropout > 0)
            return "cv" if degraded else "none"
        return self.tracker


#: the most beams a lidar may cast (a scan is at most this many discs for the controller)
MAX_BEAMS = 4096


class SensorSpec(Strict):
    """A range sensor the controller sees the obstacles through (docs/sensing.md, "Lidar").

    ``kind: lidar``: a 2-D lidar of ``beams`` beams spread evenly over ``fov_rad`` (a full
    circle ``2π``: no beam twice), centred on ``heading``, hitting the true obstacles and the
    arena's sides up to ``max_range_m``, with seeded Gaussian range noise of std
    ``range_noise_m``, scanned at ``rate_hz`` from the true vehicle position. Every hit is a
    static disc of ``point_radius_m`` in the controller's obstacle table, held until the
    next scan; the true obstacles are never shown to the controller. ``heading``:
    ``velocity`` (along the vehicle's velocity; below 1 cm/s the last heading, at first
    the direction from the start to the goal) or a fixed angle (rad, from ``+y`` towards
    ``+z``). A beam spacing ``Δθ = fov/beams`` leaves a gap ``r Δθ`` between neighbouring
    hits at range ``r``; discs of ``point_radius_m >= r Δθ / 2`` close it up to ``r`` (the
    defaults, a full circle of 360 beams and 7 cm discs, close it up to 8.02 m, beyond the
    default 8 m range).
    """

    kind: Literal["lidar"]
    fov_rad: Annotated[float, Field(gt=0, le=2.0 * math.pi, allow_inf_nan=False)] = 2.0 * math.pi
    beams: Annotated[int, Field(ge=1, le=MAX_BEAMS, strict=True)] = 360
    max_range_m: Annotated[float, Field(gt=0, le=1000.0, allow_inf_nan=False)] = 8.0
    rate_hz: Annotated[float, Field(gt=0, le=10_000.0, allow_inf_nan=False)] = 20.0
    range_noise_m: Annotated[float, Field(ge=0, le=1.0, allow_inf_nan=False)] = 0.0
    point_radius_m: Annotated[float, Field(gt=0, le=1.0, allow_inf_nan=False)] = 0.07
    heading: Literal["velocity"] | FiniteFloat = "velocity"

    @field_validator("heading", mode="before")
    @classmethod
    def _heading_word(cls, value: object) -> object:
        if isinstance(value, str) and value != "velocity":
            raise ValueError(f"'velocity' or a fixed angle in rad, got '{value}'")
        return value

    @property
    def beam_spacing(self) -> float:
        """``Δθ`` (rad): the angle between neighbouring beams."""
        full = self.fov_rad >= 2.0 * math.pi - 1e-12
        return self.fov_rad / (self.beams if full or self.beams == 1 else self.beams - 1)

    @property
    def closed_range(self) -> float:
        """The range ``2 r_p / Δθ`` (m) up to which neighbouring hits' discs overlap."""
        return 2.0 * self.point_radius_m / self.beam_spacing


class PlantSpec(Strict):
    """How the true plant differs from the controller's ``vehicle`` model (docs/sensing.md).
    Every key defaults to no mismatch.

    ``motor_time_constant_s``: first-order rotor lag ``Ḟ = (F_cmd - F)/τ`` (0: none).
    ``mass_error`` / ``inertia_error``: fractions, the true ``m = (1 + e) m_model``.
    ``drag_coefficient``: linear drag ``-c (v - w)`` (N·s/m) against the air velocity ``w``;
    ``wind_mps``: constant wind ``(w_y, w_z)``; ``gust_mps``: the standard deviation of a
    seeded Ornstein-Uhlenbeck gust added to the wind, with correlation time
    ``gust_time_s``. ``kind``: ``builtin`` (the kernel plant) or ``mujoco`` (MuJoCo, the
    optional extra; no mismatch keys but the mass and inertia errors).
    """

    kind: Literal["builtin", "mujoco"] = "builtin"
    motor_time_constant_s: Annotated[float, Field(ge=0, le=1.0, allow_inf_nan=False)] = 0.0
    mass_error: Annotated[float, Field(gt=-0.9, le=10.0, allow_inf_nan=False)] = 0.0
    inertia_error: Annotated[float, Field(gt=-0.9, le=10.0, allow_inf_nan=False)] = 0.0
    drag_coefficient: NonNegFloat = 0.0
    wind_mps: Vec2 = (0.0, 0.0)
    gust_mps: NonNegFloat = 0.0
    gust_time_s: PositiveFloat = 1.0

    @model_validator(mode="after")
    def _air(self) -> PlantSpec:
        moving_air = self.wind_mps != (0.0, 0.0) or self.gust_mps > 0
        if moving_air and self.drag_coefficient == 0:
            raise ValueError("wind_mps / gust_mps act through drag: set drag_coefficient > 0")
        if self.kind == "mujoco" and (self.motor_time_constant_s or self.drag_coefficient):
            raise ValueError("plant.kind mujoco takes mass_error and inertia_error only")
        return self


#: ``planner.kind: auto`` plans for at most this many obstacles (the grid planner's build
#: costs grid cells × obstacles; a map, a forest or a point cloud asks for it by name)
AUTO_PLANNER_MAX_OBSTACLES = 100


class PlannerSpec(Strict):
    """The planning layer above the position CLF (``docs/planner.md``): ``auto`` (the
    default) is ``grid_astar`` wherever the controller sees the world as it is, and ``none``
    for a flight with a ``sensor:``, ``sensing:`` or ``plant:`` block (the planner reads the
    obstacles' true motion laws, which such a flight's controller never sees), a
    ``reference.kind: line`` (the user asked for that reference), a ``map:`` or more than
    :data:`AUTO_PLANNER_MAX_OBSTACLES` obstacles (the grid's build costs cells × obstacles);
    :attr:`Scenario.planner_kind` is the kind flown. ``none`` flies the
    paper's reactive controller; ``grid_astar`` plans on an inflated occupancy grid of the
    static obstacles (cell size ``resolution``, extra clearance ``inflation`` beyond the
    vehicle radius and the safety margin), checks the plan against the moving obstacles'
    predicted paths and its progress every ``1 / replan_hz`` s, replans or escapes a
    deadlock, and flies the path through its corners (``time_law: smooth``: corner blends
    of up to ``corner`` m, speed limited by ``speed``, the curvature and ``accel``) or at
    rest at every vertex (``stop``: minimum-jerk legs, the first version's law).
    ``governor: true`` slows the reference's own time while the vehicle lags: its rate is
    1 up to a tracking error of ``governor_error_m``, falls smoothly to 0 at
    ``governor_stop_m`` (the reference waits there; on by default), and ``false`` flies the
    planner's first clock, the flight's own. ``conflict_rule``: what a conflict check does:
    ``keep`` (the default) replaces the plan only by a candidate that clears the movers (a
    different way, a way round their predicted discs, or a wait), else keeps it and leaves
    the mover to the barriers; ``latest`` (the first version) also re-times the current way
    and, when nothing clears, takes the candidate whose first conflict comes latest.
    ``replan_from``: a new plan of a moving vehicle starts at its speed along the plan's
    first leg (``motion``, the default) or at rest (``rest``, the first version). The first
    version's settings are ``horizon: 4``, ``stall_window: 3``, ``conflict_rule: latest``,
    ``replan_from: rest``, ``governor: false``."""

    kind: Literal["auto", "none", "grid_astar"] = "auto"
    resolution: Annotated[float, Field(gt=0.01, le=1.0, allow_inf_nan=False)] = 0.1
    inflation: NonNegFloat = 0.2
    replan_hz: Annotated[float, Field(ge=2.0, le=100.0, allow_inf_nan=False)] = 2.0
    speed: PositiveFloat = 0.8
    accel: PositiveFloat = 1.0
    horizon: PositiveFloat = 1.0
    mover_inflation: NonNegFloat = 0.2
    stall_window: PositiveFloat = 6.0
    stall_progress: PositiveFloat = 0.2
    escape_radius: PositiveFloat = 0.6
    escape_time: PositiveFloat = 6.0
    blend: NonNegFloat = 0.5
    timeout: PositiveFloat = 0.5
    time_law: Literal["smooth", "stop"] = "smooth"
    corner: PositiveFloat = 1.0
    smooth: NonNegFloat = 0.4
    tracking: Literal["pursuit", "time_law"] = "pursuit"
    pursuit_hz: Annotated[float, Field(ge=1.0, le=1000.0, allow_inf_nan=False)] = 20.0
    pursuit_lookahead: PositiveFloat = 2.0
    pursuit_open: NonNegFloat = 1.0
    goal_lead: Annotated[float, Field(ge=0.0, le=10.0, allow_inf_nan=False)] = 1.5
    goal_gain: Annotated[float, Field(ge=0.0, le=10.0, allow_inf_nan=False)] = 1.0
    goal_approach: NonNegFloat = 2.0
    governor: bool = True
    governor_error_m: NonNegFloat = 0.3
    governor_stop_m: PositiveFloat = 1.0
    conflict_rule: Literal["keep", "latest"] = "keep"
    replan_from: Literal["motion", "rest"] = "motion"

    @model_validator(mode="after")
    def _governor(self) -> PlannerSpec:
        if self.governor_stop_m <= self.governor_error_m:
            raise ValueError("governor_stop_m must exceed governor_error_m")
        return self


class MapSpec(Strict):
    """A static map from an occupancy image (issue 13): the PNG at ``image`` (relative paths
    from the working directory, else from the built-in scenarios' folder), ``resolution``
    m/pixel, its bottom-left corner at ``origin``; pixels darker than ``threshold`` are
    occupied. Resolved into static discs, one per boundary pixel
    (:mod:`quadcbf.world.occupancy`), appended to ``obstacles``."""

    image: str
    resolution: Annotated[float, Field(gt=0, le=10.0, allow_inf_nan=False)]
    origin: Vec2 = (0.0, 0.0)
    threshold: Annotated[int, Field(ge=1, le=255)] = 128


class Scenario(Strict):
    """One flight: world, task, vehicle, controller, rates, duration and seed."""

    name: str = "custom"
    description: str = ""
    arena: ArenaSpec = ArenaSpec()
    start: Vec2 = (1.0, 1.0)
    goal: Vec2 = (9.0, 9.0)
    reference: ReferenceSpec = ReferenceSpec()
    planner: PlannerSpec = PlannerSpec()
    goal_tolerance: PositiveFloat = 0.05
    goal_speed: PositiveFloat = 0.1
    stop_at_goal: bool = True
    duration: Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False, strict=True)] = 30.0
    seed: Annotated[int, Field(ge=0)] = 0
    obstacles: list[ObstacleSpec] = Field(default_factory=list)
    random_obstacles: RandomField | None = None
    map: MapSpec | None = None
    vehicle: VehicleParams = VehicleParams()
    controller: ControllerSettings = ControllerSettings()
    rates: Rates = Rates()
    sensing: SensingSpec | None = None
    plant: PlantSpec | None = None
    sensor: SensorSpec | None = None

    @property
    def planner_kind(self) -> Literal["none", "grid_astar"]:
        """The planner this scenario flies: ``planner.kind``, with ``auto`` resolved
        (``none`` with a ``sensor:``, ``sensing:`` or ``plant:`` block or a line reference,
        else ``grid_astar``; :class:`PlannerSpec`)."""
        if self.planner.kind != "auto":
            return self.planner.kind
        if self.sensor is not None or self.sensed or self.reference.kind != "setpoint":
            return "none"
        count = len(self.obstacles) + (self.random_obstacles.count
                                       if self.random_obstacles is not None else 0)
        if self.map is not None or count > AUTO_PLANNER_MAX_OBSTACLES:
            return "none"  # the grid's build costs cells × obstacles: ask for it by name
        return "grid_astar"

    @property
    def sensed(self) -> bool:
        """Whether the scenario has a ``sensing:`` or ``plant:`` block (flown by
        :func:`quadcbf.sensed.run_sensed`)."""
        return self.sensing is not None or self.plant is not None

    @model_serializer(mode="wrap")
    def _without_absent_sensor(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # no sensor: block, no key: today's scenario dumps (run folders, trial identities)
        data: dict[str, Any] = handler(self)
        if self.sensor is None:
            data.pop("sensor", None)
        return data

    @model_validator(mode="after")
    def _sensor_alone(self) -> Scenario:
        if self.sensor is None:
            return self
        if self.sensed:
            raise ValueError("sensor: a lidar flight takes no sensing: or plant: block (the "
                             "lidar replaces the obstacle detections; the vehicle state is "
                             "the truth)")
        if self.planner.kind == "grid_astar":
            raise ValueError("sensor: needs planner.kind: none (the planner would plan on "
                             "the true obstacles, which a lidar flight never shows)")
        return self

    @model_validator(mode="after")
    def _one_reference(self) -> Scenario:
        # the planner replaces the reference: a line asked for as well would be ignored
        if self.planner.kind == "grid_astar" and self.reference.kind != "setpoint":
            raise ValueError(f"reference.kind: '{self.reference.kind}' needs planner.kind: "
                             "none (a planner makes the reference itself)")
        return self

    @model_validator(mode="after")
    def _geometry(self) -> Scenario:
        # start and goal must leave the barriers' safety margin to every obstacle and side:
        # a start inside it violates a barrier (h < 0) before the flight begins
        margin = self.controller.position.safety_margin
        r = self.vehicle.collision_radius + margin
        a = self.arena
        centres = [ob.initial_position() for ob in self.obstacles]
        shapes = [ob.geometry() for ob in self.obstacles]
        for label, (y, z) in (("start", self.start), ("goal", self.goal)):
            if not (a.y_min + r <= y <= a.y_max - r and a.z_min + r <= z <= a.z_max - r):
                raise ValueError(
                    f"{label}: ({y:g}, {z:g}) is outside the arena "
                    f"[{a.y_min:g}, {a.y_max:g}] x [{a.z_min:g}, {a.z_max:g}] "
                    f"(with the vehicle radius and the safety margin, {r:g} m)"
                )
            if not shapes:
                continue
            from quadcbf.world.geometry import point_gaps  # numba: see geometry()

            # every obstacle's gap in one pass; the first one too close is reported
            gaps = point_gaps(shapes, centres, (y, z)) - self.vehicle.collision_radius
            close = np.flatnonzero(gaps < margin)
            if close.size:
                i = int(close[0])
                (oy, oz), gap = centres[i], float(gaps[i])
                where = "inside" if gap < 0 else f"within the {margin:g} m safety margin of"
                raise ValueError(
                    f"{label}: ({y:g}, {z:g}) is {where} obstacle {i} "
                    f"(centre ({oy:g}, {oz:g}), size {self.obstacles[i].bounding_radius:g} m)"
                )
        return self

    @model_validator(mode="after")
    def _motions_stay_finite(self) -> Scenario:
        # a motion law with finite parameters can still overflow within the flight
        # (ω = 1e300: ω t and A ω² are inf, the obstacle becomes NaN); refuse it here
        for i, ob in enumerate(self.obstacles):
            if not np.all(np.isfinite(motion_bounds(ob.motion, self.duration))):
                raise ValueError(
                    f"obstacles.{i}.motion: its position, velocity or acceleration overflows "
                    f"within the {self.duration:g} s flight"
                )
        return self

    def start_state(self) -> np.ndarray:
        """``x0 = [y0, 0, z0, 0, 0, 0]``: at rest, level, at the start."""
        return np.array([self.start[0], 0.0, self.start[1], 0.0, 0.0, 0.0])
