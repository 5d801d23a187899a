"""The compiled fast path: a scenario flown in one numba loop, with the default path's maths.

:func:`fly_fast` is the twin of ``build(scenario).simulator.run(x0)`` and returns the same
:class:`~quadcbf.simulator.SimulationResult` (a :class:`~quadcbf.results.log.RunLog` with
every column); :func:`run_fast` is the twin of :func:`quadcbf.runner.run`. A setting the
fast path does not implement raises :class:`~quadcbf.errors.QuadcbfError` instead of being
flown differently (see :func:`check_supported`).

Timing columns: on x86-64 ``step_time``, ``solve_time_p`` and ``solve_time_o`` are measured
with the CPU's cycle counter inside the loop (calibrated against ``time.perf_counter`` over
the flight): the controller step (both layers, their assembly, the mapping and the barrier
values) and the QP solves alone, as in the default path. Elsewhere they are NaN.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel

from quadcbf.certificates import RiccatiCLF
from quadcbf.controllers.reference import SetPoint, StraightLine
from quadcbf.errors import QuadcbfError
from quadcbf.fast import clock, layout
from quadcbf.fast.loop import fly_loop
from quadcbf.fast.motion import LINE, SETPOINT, pack_motions
from quadcbf.fast.qp import DAQP_PRIMAL_TOL
from quadcbf.results.log import OBSTACLE_COLUMNS, SCALAR_COLUMNS, WALL_COLUMNS, RunLog
from quadcbf.results.metrics import compute_metrics
from quadcbf.runner import RunResult, geometry_of
from quadcbf.scenarios import Scenario, resolve
from quadcbf.scenarios.build import make_motion, make_reference
from quadcbf.settings import CLFSettings
from quadcbf.simulator import Outcome, SimulationResult

Array = NDArray[np.float64]

#: The settings the fast path implements, per section of the scenario. A field outside
#: these sets (one added to the schema later) is accepted only at its default value.
KNOWN_FIELDS: dict[tuple[str, ...], frozenset[str]] = {
    (): frozenset({
        "name", "description", "arena", "start", "goal", "reference", "goal_tolerance",
        "goal_speed", "stop_at_goal", "duration", "seed", "obstacles", "random_obstacles",
        "vehicle", "controller", "rates",
    }),
    ("arena",): frozenset({"y_min", "y_max", "z_min", "z_max"}),
    ("reference",): frozenset({"kind", "speed"}),
    ("vehicle",): frozenset(
        {"mass", "inertia", "arm_length", "gravity", "thrust_to_weight", "radius"}
    ),
    ("controller",): frozenset({"position", "attitude", "thrust_mapping", "solver"}),
    ("controller", "position"): frozenset({
        "clf", "cbf", "clf_slack_weight", "clf_slack", "obstacle_barrier", "wall_barrier",
        "safety_margin", "cbf_slack", "cbf_slack_weight", "max_tilt", "fallback_cbf_weight",
        "selection", "selection_horizon",
    }),
    ("controller", "position", "clf"): frozenset({"gamma", "q_pos", "q_vel", "r"}),
    ("controller", "position", "cbf"): frozenset({"alpha", "beta"}),
    ("controller", "attitude"): frozenset({
        "clf", "tilt_cbf", "moment_weight", "clf_slack_weight", "cbf_slack_weight",
        "obstacle_barrier", "tilt_barrier", "max_tilt",
    }),
    ("controller", "attitude", "clf"): frozenset({"gamma", "q_pos", "q_vel", "r"}),
    ("controller", "attitude", "tilt_cbf"): frozenset({"alpha", "beta"}),
    ("rates",): frozenset({"position", "attitude", "plant_substeps"}),
}

#: The QP backend whose flights the fast path reproduces (its exact solver agrees with it).
ORACLE_SOLVER = "daqp"


def check_supported(scenario: Scenario) -> None:
    """Raise :class:`QuadcbfError` if the fast path cannot fly ``scenario`` as the default
    path would: another QP backend than DAQP, or a setting it does not know at a value other
    than its default."""
    solver = scenario.controller.solver
    if solver != ORACLE_SOLVER:
        raise QuadcbfError(
            f"controller.solver: the fast path reproduces the '{ORACLE_SOLVER}' path only "
            f"(got '{solver}'); use the default path for other backends"
        )
    for path, known in KNOWN_FIELDS.items():
        model: Any = scenario
        for key in path:
            model = getattr(model, key)
        if not isinstance(model, BaseModel):
            continue
        default = type(model)()
        for name in type(model).model_fields:
            if name in known:
                continue
            where = ".".join((*path, name))
            if getattr(model, name) != getattr(default, name):
                raise QuadcbfError(
                    f"{where}: the fast path does not implement this setting; leave it at "
                    "its default or use the default path"
                )


def _code(where: str, value: str, codes: dict[str, int]) -> int:
    """The kind code of a setting's value; a value the fast path does not know (one added
    to the schema later) is refused."""
    if value not in codes:
        raise QuadcbfError(
            f"{where}: the fast path does not implement '{value}' (it knows "
            f"{', '.join(codes)}); use the default path"
        )
    return codes[value]


@lru_cache(maxsize=256)
def _riccati(settings: CLFSettings) -> tuple[float, float, float, float]:
    """``(p11, p12, p22, γ)`` of :class:`RiccatiCLF` (the CARE solved once per settings and
    process: under a process pool, LAPACK's threads make each solve cost ~15 ms)."""
    clf = RiccatiCLF(settings)
    return clf.p11, clf.p12, clf.p22, clf.gamma


@dataclass
class Packed:
    """A scenario as the arrays the compiled loop takes."""

    P: Array
    I: NDArray[np.int64]
    x0: Array
    kind: NDArray[np.int64]
    mpar: Array
    wp_pts: Array
    wp_len: Array
    wp_cum: Array
    radius: Array
    n_ticks: int
    dt: float


def pack(
    scenario: Scenario, timing: bool = True, primal_tol: float = DAQP_PRIMAL_TOL
) -> Packed:
    """The parameter arrays of a resolved, supported scenario (see :mod:`.layout`)."""
    if scenario.random_obstacles is not None:
        raise QuadcbfError("fast path: resolve the scenario's random field first (resolve())")
    check_supported(scenario)
    L = layout
    veh = scenario.vehicle
    ctl = scenario.controller
    ps, at = ctl.position, ctl.attitude
    P = np.zeros(L.P_SIZE)
    f_max = veh.max_rotor_force
    P[L.P_MASS], P[L.P_INERTIA], P[L.P_ARM], P[L.P_G] = (
        veh.mass, veh.inertia, veh.arm_length, veh.gravity,
    )
    P[L.P_FMAX] = f_max
    P[L.P_TWO_FMAX] = 2.0 * f_max
    P[L.P_RADIUS] = veh.collision_radius
    # position layer, as PositionController.__init__ computes its constants
    P[L.P_P11], P[L.P_P12], P[L.P_P22], P[L.P_GAMMA] = _riccati(ps.clf)
    P[L.P_CLF_W] = ps.clf_slack_weight
    P[L.P_ALPHA], P[L.P_BETA] = ps.cbf.alpha, ps.cbf.beta
    P[L.P_INFLATION] = veh.collision_radius + ps.safety_margin
    P[L.P_CBF_W] = ps.cbf_slack_weight
    P[L.P_TAN_TILT] = math.tan(ps.max_tilt)
    u1_max = 2.0 * f_max
    P[L.P_AZ_MAX] = (u1_max / veh.mass) * math.cos(ps.max_tilt) - veh.gravity
    P[L.P_FALLBACK_W] = ps.fallback_cbf_weight
    P[L.P_HORIZON] = ps.selection_horizon
    # the largest |a| the tilt and thrust bounds admit (4 g when thrust is unlimited)
    if math.isfinite(P[L.P_AZ_MAX]):
        top = P[L.P_AZ_MAX] + veh.gravity
        P[L.P_ACCEL_BOUND] = max(math.hypot(P[L.P_TAN_TILT] * top, P[L.P_AZ_MAX]), veh.gravity)
    else:
        P[L.P_ACCEL_BOUND] = 4.0 * veh.gravity
    # attitude layer, as AttitudeController.__init__
    P[L.P_A_P11], P[L.P_A_P12], P[L.P_A_P22], P[L.P_A_GAMMA] = _riccati(at.clf)
    P[L.P_A_R] = at.clf.r
    P[L.P_MOMENT_W], P[L.P_A_CLF_W], P[L.P_A_CBF_W] = (
        at.moment_weight, at.clf_slack_weight, at.cbf_slack_weight,
    )
    P[L.P_TILT_ALPHA], P[L.P_TILT_BETA] = at.tilt_cbf.alpha, at.tilt_cbf.beta
    P[L.P_A_MAX_TILT] = at.max_tilt
    P[L.P_GAIN] = veh.arm_length / veh.inertia
    a = scenario.arena
    P[L.P_Y_MIN], P[L.P_Y_MAX], P[L.P_Z_MIN], P[L.P_Z_MAX] = a.y_min, a.y_max, a.z_min, a.z_max
    rates = scenario.rates
    dt = 1.0 / rates.attitude
    P[L.P_DT] = dt
    P[L.P_H] = dt / rates.plant_substeps
    P[L.P_PERIOD] = 1.0 / rates.position
    P[L.P_GOAL_Y], P[L.P_GOAL_Z] = scenario.goal
    P[L.P_GOAL_TOL] = scenario.goal_tolerance**2
    P[L.P_GOAL_SPEED] = scenario.goal_speed**2
    P[L.P_PRIMAL_TOL] = primal_tol
    ref = make_reference(scenario)
    rpar = P[L.P_REF : L.P_REF + L.P_REF_WIDTH]
    rpar[0:2] = ref.goal
    if isinstance(ref, StraightLine):
        ref_kind = LINE
        rpar[2:4] = ref.start
        rpar[4:6] = ref.delta
        rpar[6] = ref.duration
    elif isinstance(ref, SetPoint):
        ref_kind = SETPOINT
    else:  # pragma: no cover - make_reference knows only these two
        raise QuadcbfError(f"reference: the fast path does not support {type(ref).__name__}")
    n_ticks = round(scenario.duration * rates.attitude)
    I = np.zeros(L.I_SIZE, dtype=np.int64)
    I[L.I_CLF_QUADRATIC] = _code(
        "controller.position.clf_slack", ps.clf_slack, {"linear": 0, "quadratic": 1}
    )
    I[L.I_CBF_SLACK] = _code(
        "controller.position.cbf_slack", ps.cbf_slack,
        {"none": L.CBF_NONE, "shared": L.CBF_SHARED, "separate": L.CBF_SEPARATE},
    )
    I[L.I_OBSTACLE_BARRIER] = _code(
        "controller.position.obstacle_barrier", ps.obstacle_barrier,
        {"time_varying": L.OBS_TIME_VARYING, "time_invariant": L.OBS_TIME_INVARIANT,
         "none": L.OBS_NONE},
    )
    I[L.I_WALL_BARRIER] = 1 if ps.wall_barrier else 0
    I[L.I_ATT_OBSTACLE] = 1 if at.obstacle_barrier else 0
    I[L.I_ATT_TILT] = 1 if at.tilt_barrier else 0
    I[L.I_MAPPING] = _code(
        "controller.thrust_mapping", ctl.thrust_mapping, {"projection": 0, "norm": 1}
    )
    I[L.I_REF_KIND] = ref_kind
    I[L.I_SUBSTEPS] = rates.plant_substeps
    I[L.I_N_TICKS] = n_ticks
    I[L.I_STOP_AT_GOAL] = 1 if scenario.stop_at_goal else 0
    I[L.I_TIMING] = 1 if (timing and clock.AVAILABLE) else 0
    I[L.I_SELECTION] = 1 if ps.selection else 0
    motions = [make_motion(o.resolved_motion()) for o in scenario.obstacles]
    kind, mpar, wp_pts, wp_len, wp_cum = pack_motions(motions)
    radius = np.array([o.radius for o in scenario.obstacles], dtype=float)
    return Packed(
        P, I, np.asarray(scenario.start_state(), dtype=float), kind, mpar, wp_pts, wp_len,
        wp_cum, radius, n_ticks, dt,
    )


_OUTCOMES = {
    layout.OUT_GOAL: Outcome.GOAL_REACHED,
    layout.OUT_COLLISION: Outcome.COLLISION,
    layout.OUT_TIME_LIMIT: Outcome.TIME_LIMIT,
    layout.OUT_NON_FINITE: Outcome.NON_FINITE,
}
_WALLS = ("wall_left", "wall_right", "ground", "ceiling")
_TIMING = (layout.F_ST_P, layout.F_ST_O, layout.F_STEP)


def fly_packed(pk: Packed) -> SimulationResult:
    """Fly packed arrays (see :func:`pack`) and wrap the result as the simulator does."""
    cap = pk.n_ticks + 1
    n_obs = pk.radius.shape[0]
    F = np.empty((layout.F_SIZE, cap))
    Lg = np.empty((layout.L_SIZE, cap), dtype=np.int64)
    obs_y = np.empty((cap, n_obs))
    obs_z = np.empty((cap, n_obs))
    h_obs = np.empty((cap, n_obs))
    h_wall = np.empty((cap, 4))
    timed = bool(pk.I[layout.I_TIMING])
    c0 = clock.cycle_count() if timed else 0
    t0 = time.perf_counter()
    rows, outcome, k_end, hit_kind, hit_index = fly_loop(
        pk.P, pk.I, pk.x0, pk.kind, pk.mpar, pk.wp_pts, pk.wp_len, pk.wp_cum, pk.radius,
        F, Lg, obs_y, obs_z, h_obs, h_wall,
    )
    elapsed = time.perf_counter() - t0
    if timed:
        cycles = clock.cycle_count() - c0
        scale = elapsed / cycles if cycles > 0 else math.nan
        for idx in _TIMING:
            F[idx, :rows] *= scale
    log = RunLog(0, n_obs)
    cols = log.columns
    names = dict(zip(layout.FLOAT_COLUMNS, range(layout.F_SIZE), strict=True))
    ints = dict(zip(layout.INT_COLUMNS, range(layout.L_SIZE), strict=True))
    for name, dtype in SCALAR_COLUMNS.items():
        if name in names:
            cols[name] = F[names[name], :rows].astype(dtype)
        elif name in ints:
            cols[name] = Lg[ints[name], :rows].astype(dtype)
        else:  # a column added to the log that the fast path does not produce
            cols[name] = np.full(rows, np.nan) if np.dtype(dtype).kind == "f" else np.zeros(
                rows, dtype=dtype
            )
    extra = {"obs_y": obs_y, "obs_z": obs_z, "h_obstacle": h_obs, "h_wall": h_wall}
    for name in (*OBSTACLE_COLUMNS, *WALL_COLUMNS):
        cols[name] = extra[name][:rows].copy() if name in extra else np.full((rows, 0), np.nan)
    log.length = rows
    hit = ""
    if hit_kind == layout.HIT_OBSTACLE:
        hit = f"obstacle[{hit_index}]"
    elif hit_kind == layout.HIT_WALL:
        hit = _WALLS[hit_index]
    return SimulationResult(log=log, outcome=_OUTCOMES[outcome], t_end=k_end * pk.dt,
                            collided_with=hit)


def fly_fast(scenario: Scenario, timing: bool = True) -> SimulationResult:
    """Fly ``scenario`` (its random field expanded with its seed) on the fast path.

    The same flight as ``build(resolve(scenario)).simulator.run(start_state)``: positions
    agree to ~1e-11 m (the QP answers differ by rounding); see ``docs/fast-path.md``.
    """
    resolved = resolve(scenario)
    return fly_packed(pack(resolved, timing))


def run_fast(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> RunResult:
    """:func:`quadcbf.runner.run` on the fast path: resolve, fly, measure.

    ``progress`` (if given) is called with the simulated time before and after the flight
    (the compiled loop does not call back into Python).
    """
    resolved = resolve(scenario)
    pk = pack(resolved)
    if progress is not None:
        progress(0.0)
    sim = fly_packed(pk)
    if progress is not None:
        progress(sim.t_end)
    metrics = compute_metrics(sim.log, geometry_of(resolved), str(sim.outcome))
    metrics["collided_with"] = sim.collided_with or None
    return RunResult(resolved, sim, metrics)


def warm_up() -> float:
    """Load (or compile, the first time on a machine) the fast path; returns the seconds it
    took. Campaign workers call it once so that no trial pays for compilation."""
    t0 = time.perf_counter()
    scenario = Scenario(
        duration=0.05,
        obstacles=[{"radius": 0.5, "position": (5.0, 5.0)}],  # type: ignore[list-item]
    )
    fly_fast(scenario)
    return time.perf_counter() - t0
