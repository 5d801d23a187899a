"""The one declaration of every array layout and code the kernels share.

Each layout is an :class:`~enum.IntEnum` whose members number themselves in the order they
are written (from 0), so a field is added in one place and every kernel, the Python packer,
the log and the diagnostics read the same index. numba reads ``IntEnum`` members as
compile-time constants, so ``params[Param.MASS]`` costs what ``params[0]`` costs.

Arrays of a controller (see :mod:`quadcbf.kernels.step`):

- ``params`` (float, :class:`Param`) and ``flags`` (int, :class:`Flag`): the settings,
  built once from validated settings by :mod:`quadcbf.controllers.params`;
- ``memory`` (float, :class:`Memory`): what the controller keeps from step to step and what
  one step reports (the held position command, the diagnostics of both layers);
- ``scratch_f`` / ``scratch_i``: the barrier rows, the QP buffers and the solver's
  workspace, cut into regions by :func:`quadcbf.kernels.regions.region_offsets`;
- an obstacle table (float, :class:`Obstacle` columns), one row per obstacle.
"""

from __future__ import annotations

from enum import IntEnum
from enum import auto
from typing import Any


class Ordered(IntEnum):
    """An IntEnum whose ``auto()`` members count from 0 in the order written."""

    @staticmethod
    def _generate_next_value_(name: str, start: int, count: int, last_values: list[Any]) -> int:
        return count


# ---------------------------------------------------------------------------- codes


class BarrierMode(Ordered):
    """``controller.position.obstacle_barrier``: how obstacle barriers see the motion."""

    TIME_VARYING = auto()  # ȯ, ö of the obstacle enter ḣ and ḧ (paper eqs. 16-19)
    TIME_INVARIANT = auto()  # the same rows with ȯ = ö = 0 (the paper's baseline)
    NONE = auto()  # no obstacle barriers (the nominal CLF controller)
    COLLISION_CONE = auto()  # discs: the first-order collision-cone CBF (kernels/barriers.py)


class SlackMode(Ordered):
    """``controller.position.cbf_slack``: where the barrier rows may be relaxed."""

    NONE = auto()  # hard barriers
    SHARED = auto()  # the CLF's δ relaxes every barrier row (paper eqs. 6, 19 literally)
    SEPARATE = auto()  # one δ_cbf of its own weight for every barrier row


class QPStatus(Ordered):
    """Outcome of a QP solve, the same for every backend (exported as ``quadcbf.qp.QPStatus``)."""

    OPTIMAL = auto()
    INFEASIBLE = auto()
    FAILED = auto()


class Fallback(Ordered):
    """How a layer produced its command.

    ``NONE``: the configured QP was solved. ``RELAXED``: it was infeasible or failed, and the
    same QP with every barrier row softened by a slack of weight ``fallback_cbf_weight`` was
    solved instead (the barrier slack is logged). ``EMERGENCY``: that failed too and the layer
    returned its documented safe command (position: brake, ``a = -k v`` within the tilt
    limits; attitude: a roll PD law at ``u1d``, saturated to the rotor limits). ``BACKUP``
    (position, ``backup: escape``): the best escape manoeuvre of :mod:`.escape` was used
    instead of the brake or of a relaxed answer that gave a near row.
    """

    NONE = auto()
    RELAXED = auto()
    EMERGENCY = auto()
    BACKUP = auto()  # the escape manoeuvre of kernels/escape.py replaced the command


class Relaxation(Ordered):
    """``controller.position.relaxation``: how a layer relaxes its barrier rows when it must.

    ``UNIFORM`` (v0.1/v0.2): position: one slack of weight ``fallback_cbf_weight`` shared by
    every barrier row in its own units; attitude: the configured QP's one ``δ_CBF``.
    ``PRIORITISED`` (issue 8): position: rows in acceleration units taken hard in order of
    their gap (nearest first) while the set stays feasible, the rest relaxed with urgency
    weights; attitude: a configured answer that relaxes a barrier row is solved again with the
    rows in acceleration units and urgency weights (:mod:`quadcbf.kernels.relax`).
    """

    UNIFORM = auto()
    PRIORITISED = auto()


class LagCompensation(Ordered):
    """``controller.position.lag_compensation``: whether the position layer's barrier rows
    see the attitude loop's lag (:mod:`quadcbf.kernels.lag`)."""

    NONE = auto()  # the rows at the current state (v0.1-v0.2)
    PREDICTIVE = auto()  # the rows at the state predicted τ ahead


class Mapping(Ordered):
    """``controller.thrust_mapping``: how ``u1d`` is read from ``f = a + g e_z``."""

    PROJECTION = auto()  # u1d = m max(fᵀ b(φ), 0)
    NORM = auto()  # u1d = m |f|


class Objective(Ordered):
    """What the position QP minimises (``Flag.OBJECTIVE``)."""

    CLF = auto()  # |a|² + p δ with the CLF row: the paper's controller tracking its reference
    NOMINAL = auto()  # |a - a_nom|², no CLF row: a safety filter of a nominal acceleration


class ReferenceKind(Ordered):
    """What the position CLF tracks (the reference law of :mod:`quadcbf.kernels.motion`)."""

    SETPOINT = auto()
    LINE = auto()  # straight line start → goal with a minimum-jerk time law
    EXTERNAL = auto()  # the caller writes p_ref, v_ref, a_ref into memory each step


class MotionKind(Ordered):
    """Obstacle motion laws of :func:`quadcbf.kernels.motion.obstacle_states`."""

    STATIC = auto()
    CONSTANT_VELOCITY = auto()
    SINUSOID = auto()
    WAYPOINTS = auto()


class NearSet(Ordered):
    """Whether a step among many obstacles runs on the near set (:mod:`quadcbf.kernels.near`),
    and which barrier values it reports."""

    OFF = auto()  # every step builds every obstacle's row
    ALL_VALUES = auto()  # the near set; the barrier value of every obstacle still reported
    NEAR_VALUES = auto()  # the near set; barrier values of the near obstacles and walls only


class Shape(Ordered):
    """Obstacle shapes; each has its barrier in :mod:`quadcbf.kernels.barriers`."""

    DISC = auto()
    ELLIPSE = auto()


class RowKind(Ordered):
    """What a QP row is (the row-layout descriptor that assembly writes and the fallbacks,
    the diagnostics and the active-set report read)."""

    CLF = auto()
    OBSTACLE = auto()
    WALL = auto()
    TILT = auto()  # position: the two tilt-cone rows; attitude: the tilt barrier
    ROTOR = auto()  # attitude: 0 <= F_l, F_r <= F_max
    THRUST = auto()  # position: the bounds of a_z (the thrust polytope), a bound, not a row


class Phase(Ordered):
    """Where a control step stands between two QP solves (:mod:`quadcbf.kernels.step`)."""

    POSITION_QP = auto()  # the position QP in the buffers waits for a solve
    ATTITUDE_QP = auto()  # the attitude QP in the buffers waits for a solve
    DONE = auto()


class StepPart(Ordered):
    """What one call of the control step does (``memory[STEP_PART]``)."""

    NATURAL = auto()  # the position layer when its period has come, then the attitude layer
    FULL = auto()  # both layers, the position layer forced to run (a full step)
    POSITION = auto()  # the position layer (rows, position QP, mapping) only
    ATTITUDE = auto()  # the attitude layer (rows, mapping, attitude QP) only


class StepError(Ordered):
    """Why a control step refused its input (raised as an error by the Python caller)."""

    NONE = auto()
    STATE_NOT_FINITE = auto()
    OBSTACLES_NOT_FINITE = auto()
    TIME_NOT_FINITE = auto()
    TIME_BACKWARDS = auto()
    STATE_SHAPE = auto()  # the state is not STATE_SIZE numbers
    OBSTACLES_SHAPE = auto()  # the table's rows are not OBSTACLE_COLUMNS numbers
    OVER_CAPACITY = auto()  # more obstacles than the scratch buffers were sized for


class Outcome(Ordered):
    """Why a flight stopped (= :class:`quadcbf.simulator.Outcome`)."""

    GOAL_REACHED = auto()
    COLLISION = auto()
    TIME_LIMIT = auto()
    NON_FINITE = auto()


class Hit(Ordered):
    """What a collision hit: nothing, an obstacle, or a side of the arena."""

    NONE = auto()
    OBSTACLE = auto()
    WALL = auto()


# ---------------------------------------------------------------------------- arrays


class State(Ordered):
    """The planar quadrotor's state ``x = [y, ẏ, z, ż, φ, φ̇]`` (paper §II-A)."""

    Y = auto()
    VY = auto()
    Z = auto()
    VZ = auto()
    PHI = auto()
    OMEGA = auto()


STATE_SIZE = len(State)


class Obstacle(Ordered):
    """Columns of the obstacle table: centre, its rates, the shape and its size.

    A disc has ``SIZE_A`` = its radius; an ellipse has semi-axes ``SIZE_A``, ``SIZE_B`` along
    its own axes, turned by ``ANGLE`` (rad) from the world's ``y`` axis. ``BOUND`` is the
    radius of a disc around the centre that holds the shape (constraint selection's bound).
    """

    CENTRE_Y = auto()
    CENTRE_Z = auto()
    VELOCITY_Y = auto()
    VELOCITY_Z = auto()
    ACCEL_Y = auto()
    ACCEL_Z = auto()
    SHAPE = auto()
    SIZE_A = auto()
    SIZE_B = auto()
    ANGLE = auto()
    BOUND = auto()


OBSTACLE_COLUMNS = len(Obstacle)


class PlantParam(Ordered):
    """Parameters of the simulated plant (the truth, which the controller's model copies)."""

    MASS = auto()
    INERTIA = auto()
    ARM = auto()
    GRAVITY = auto()
    ROTOR_FORCE_MAX = auto()


PLANT_PARAM_SIZE = len(PlantParam)


class Param(Ordered):
    """Constant float parameters of a controller (and of the plant it models)."""

    MASS = auto()
    INERTIA = auto()
    ARM = auto()
    GRAVITY = auto()
    ROTOR_FORCE_MAX = auto()  # F_max of one rotor (inf: unlimited)
    VEHICLE_RADIUS = auto()
    # position layer
    # Riccati P = [[p_pos, p_cross], [p_cross, p_vel]] per axis, then γ: in this order
    # (kernels.clf.clf_row reads the four from CLF_P_POS, or from ROLL_P_POS, on)
    CLF_P_POS = auto()
    CLF_P_CROSS = auto()
    CLF_P_VEL = auto()
    CLF_GAMMA = auto()
    CLF_SLACK_WEIGHT = auto()
    CBF_ALPHA = auto()
    CBF_BETA = auto()
    INFLATION = auto()  # vehicle radius + safety margin
    CBF_SLACK_WEIGHT = auto()
    TAN_MAX_TILT = auto()
    ACCEL_Z_MAX = auto()  # (2 F_max / m) cos φ_max - g: the thrust polytope's top
    FALLBACK_SLACK_WEIGHT = auto()
    SELECTION_HORIZON = auto()
    ACCEL_BOUND = auto()  # the largest |a| the tilt and thrust bounds admit
    POSITION_PERIOD = auto()
    # attitude layer
    ROLL_P_POS = auto()
    ROLL_P_CROSS = auto()
    ROLL_P_VEL = auto()
    ROLL_GAMMA = auto()
    ROLL_R = auto()
    MOMENT_WEIGHT = auto()
    ROLL_CLF_SLACK_WEIGHT = auto()
    ROLL_CBF_SLACK_WEIGHT = auto()
    TILT_ALPHA = auto()
    TILT_BETA = auto()
    ROLL_MAX_TILT = auto()
    # arena
    Y_MIN = auto()
    Y_MAX = auto()
    Z_MIN = auto()
    Z_MAX = auto()
    # the QP solver's absolute primal tolerance (DAQP's rule, to fly DAQP's flights)
    PRIMAL_TOL = auto()
    SECONDS_PER_CYCLE = auto()  # the cycle counter's period (timing of the compiled solves)
    # reference law: goal, start, goal - start, duration of the line
    REF_GOAL_Y = auto()
    REF_GOAL_Z = auto()
    REF_START_Y = auto()
    REF_START_Z = auto()
    REF_DELTA_Y = auto()
    REF_DELTA_Z = auto()
    REF_DURATION = auto()
    # issue 8: the attitude loop's equivalent delay τ (s) of the lag compensation, and the
    # gap (m) below which a given-away row calls the backup manoeuvre
    LAG_TIME = auto()
    BACKUP_GAP = auto()


PARAM_SIZE = len(Param)


class Flag(Ordered):
    """Constant integer settings of a controller."""

    CLF_SLACK_QUADRATIC = auto()  # 0: p δ, 1: p δ²
    SLACK_MODE = auto()  # SlackMode
    BARRIER_MODE = auto()  # BarrierMode
    WALLS = auto()  # wall, ground and ceiling barriers on/off
    ATTITUDE_OBSTACLES = auto()  # the attitude layer re-imposes the barrier rows
    ATTITUDE_TILT = auto()  # the attitude layer's tilt barrier
    MAPPING = auto()  # Mapping
    REFERENCE = auto()  # ReferenceKind
    SELECTION = auto()  # constraint selection of the position layer
    TIMING = auto()  # measure solve times with the cycle counter
    SOLVER_COMPILED = auto()  # 1: the compiled solver runs inside the step
    OBJECTIVE = auto()  # Objective of the position QP
    RELAXATION = auto()  # Relaxation of both layers
    NEAR_SET = auto()  # NearSet: a step among many obstacles on the near ones (kernels/near.py)
    LAG_COMPENSATION = auto()  # LagCompensation of the position layer's barrier rows
    BACKUP = auto()  # 0: brake, 1: the escape manoeuvre (kernels/escape.py)


FLAG_SIZE = len(Flag)


class Memory(Ordered):
    """What a controller keeps between steps and what one step reports."""

    # kept
    NEXT_UPDATE = auto()  # index of the next position period
    LAST_TIME = auto()  # time of the last step (time must not go backwards)
    ACCEL_GUESS = auto()  # selection's bound on |a|: last answer + margin
    REF_PY = auto()  # p_ref, v_ref, a_ref (written by the reference law or the caller)
    REF_PZ = auto()
    REF_VY = auto()
    REF_VZ = auto()
    REF_AY = auto()
    REF_AZ = auto()
    ACCEL_Y = auto()  # the held virtual acceleration
    ACCEL_Z = auto()
    # the position layer (held between its updates)
    POS_STATUS = auto()
    POS_FALLBACK = auto()
    POS_CLF_SLACK = auto()
    POS_CBF_SLACK = auto()
    POS_V = auto()
    POS_N_ACTIVE = auto()
    POS_ROWS_IN_QP = auto()
    POS_ROWS_TOTAL = auto()
    POS_RESOLVES = auto()
    POS_SOLVE_TIME = auto()
    # this step
    POSITION_UPDATED = auto()
    U1D = auto()
    PHI_D = auto()
    U1 = auto()
    U2 = auto()
    ATT_STATUS = auto()
    ATT_FALLBACK = auto()
    ATT_CLF_SLACK = auto()
    ATT_CBF_SLACK = auto()
    ATT_V = auto()
    ATT_TILT_H = auto()
    ATT_ROWS_IN_QP = auto()
    ATT_RESOLVES = auto()
    ATT_SOLVE_TIME = auto()
    # the state machine of one step (kernels.step)
    ROW_COUNT = auto()  # barrier rows at this step's state
    STEP_PART = auto()  # StepPart of this call
    PHASE = auto()
    QP_N = auto()  # variables and rows of the QP in the buffers
    QP_M = auto()
    QP_SLACK_MODE = auto()  # the position QP's slack mode of this solve (relaxed: SEPARATE)
    QP_SLACK_WEIGHT = auto()
    QP_FIRST = auto()  # 1 until the layer's first solve is done
    ERROR = auto()  # StepError
    NOMINAL_AY = auto()  # the nominal acceleration a safety filter is given (Objective.NOMINAL)
    NOMINAL_AZ = auto()
    # issue 8: the prioritised relaxation (kernels.relax) and the re-solve cap
    RELAX_STAGE = auto()  # position: 0 configured QP, 1 building the hard set, 2 final relaxed QP
    RELAX_CANDIDATE = auto()  # position: the row whose hardness is being tried
    POS_RELAX_MAX = auto()  # the largest shortfall of a barrier row in the answer (m/s²)
    POS_RELAX_ROW = auto()  # its row (obstacles 0..n-1, then the walls n..n+3; -1: none)
    POS_RELAX_ROWS = auto()  # how many barrier rows fall short (> RELAX_TOL m/s²)
    POS_FULL_QP = auto()  # 1: the re-solve cap sent the layer to the full QP this update
    ATT_STAGE = auto()  # attitude: 0 configured QP, 1 re-weighted rows in m/s²
    ATT_RELAX_MAX = auto()  # as POS_RELAX_*, at the attitude layer's answer (m/s²)
    ATT_RELAX_ROW = auto()
    ATT_FULL_QP = auto()
    # issue 8: the backup manoeuvre keeps deciding every position update until this time
    BACKUP_UNTIL = auto()
    # the p_ref of the last position update (logged: an external reference is written
    # every step, a built-in law only at updates, and only updates read it)
    UPDATE_REF_Y = auto()
    UPDATE_REF_Z = auto()
    # issue 13: the near set of this step (kernels/near.py): its size (-1: the whole table
    # was used), its radius and the largest bounding radius it was found with
    NEAR_COUNT = auto()
    NEAR_RADIUS = auto()
    NEAR_BOUND = auto()


MEMORY_SIZE = len(Memory)


class LogColumn(Ordered):
    """The scalar columns of a flight's step log (one row per attitude step), named as in
    the log file: the state, the applied and commanded inputs, both layers' outputs and
    diagnostics, and the timings (s)."""

    t = auto()
    y = auto()
    vy = auto()
    z = auto()
    vz = auto()
    phi = auto()
    omega = auto()
    u1 = auto()  # applied (after rotor saturation)
    u2 = auto()
    u1_cmd = auto()  # what the controller asked for
    u2_cmd = auto()
    saturated = auto()
    u1d = auto()
    phi_d = auto()
    a_y = auto()
    a_z = auto()
    ref_y = auto()  # p_ref of the last position update (set-point, line or planner's)
    ref_z = auto()
    V_p = auto()
    V_o = auto()
    delta_p_clf = auto()
    delta_p_cbf = auto()
    delta_o_clf = auto()
    delta_o_cbf = auto()
    status_p = auto()
    status_o = auto()
    fallback_p = auto()
    fallback_o = auto()
    position_updated = auto()
    n_active_p = auto()
    solve_time_p = auto()
    solve_time_o = auto()
    step_time = auto()
    h_tilt = auto()
    relax_p = auto()  # the largest shortfall of a position barrier row (m/s²)
    relax_row_p = auto()  # its row (obstacles 0..n-1, walls n..n+3; -1: none)
    relax_rows_p = auto()  # how many position barrier rows fall short
    relax_o = auto()  # the same at the attitude layer's answer
    relax_row_o = auto()
    full_qp_p = auto()  # 1: the position re-solve cap sent the layer to the full QP
    full_qp_o = auto()
    clearance = auto()  # the smallest true-geometry gap to any obstacle (inf: none)
    clearance_obstacle = auto()  # its obstacle (-1: none)
    near_rows = auto()  # obstacles in the step's near set (kernels/near.py; -1: whole table)


LOG_WIDTH = len(LogColumn)
# the log row holds the state in the columns y .. omega, in State order (flight.record)
if [int(LogColumn[c]) - int(LogColumn.y) for c in ("y", "vy", "z", "vz", "phi", "omega")] != [
    int(s) for s in State
]:
    raise AssertionError("LogColumn: the state's columns must follow State's order")

#: The log columns that are one memory slot as it stands after a step, ``(column, slot)``
#: (:func:`quadcbf.kernels.flight.record` copies them; the state, the applied input, the
#: flags and the timings it writes itself).
LOGGED_MEMORY = tuple(
    (int(LogColumn[column]), int(Memory[slot]))
    for column, slot in (
        ("u1_cmd", "U1"), ("u2_cmd", "U2"), ("u1d", "U1D"), ("phi_d", "PHI_D"),
        ("a_y", "ACCEL_Y"), ("a_z", "ACCEL_Z"), ("ref_y", "UPDATE_REF_Y"),
        ("ref_z", "UPDATE_REF_Z"), ("V_p", "POS_V"), ("V_o", "ATT_V"),
        ("delta_p_clf", "POS_CLF_SLACK"), ("delta_p_cbf", "POS_CBF_SLACK"),
        ("delta_o_clf", "ATT_CLF_SLACK"), ("delta_o_cbf", "ATT_CBF_SLACK"),
        ("status_p", "POS_STATUS"), ("status_o", "ATT_STATUS"), ("fallback_p", "POS_FALLBACK"),
        ("fallback_o", "ATT_FALLBACK"), ("n_active_p", "POS_N_ACTIVE"),
        ("solve_time_o", "ATT_SOLVE_TIME"), ("h_tilt", "ATT_TILT_H"),
        ("relax_p", "POS_RELAX_MAX"), ("relax_row_p", "POS_RELAX_ROW"),
        ("relax_rows_p", "POS_RELAX_ROWS"), ("relax_o", "ATT_RELAX_MAX"),
        ("relax_row_o", "ATT_RELAX_ROW"), ("full_qp_p", "POS_FULL_QP"),
        ("full_qp_o", "ATT_FULL_QP"), ("near_rows", "NEAR_COUNT"),
    )
)

#: Emergency brake of the position layer, ``a = -k v`` (within the tilt and thrust bounds).
BRAKE_GAIN = 2.0
#: Re-solves after constraint selection (each layer) before the answer is taken as is.
MAX_RESOLVES = 8
#: m/s² added to the last answer's |a| by the next constraint selection.
ACCEL_MARGIN = 2.0
#: A left-out row is violated when short by more than this (relative to 1 + |c|).
VIOLATION_TOL = 1e-9
#: A barrier row "gives" when short by more than this (m/s²) in the logs and metrics.
RELAX_TOL = 1e-6
#: Urgency weights of relaxed rows: w = (1 + URGENCY_HORIZON closing⁺) / (gap⁺ + URGENCY_EPS)².
URGENCY_EPS = 0.05
URGENCY_HORIZON = 0.5
#: m/s: the collision-cone barrier's smooth speed, |w|_ε = sqrt(|w|² + CONE_SPEED_EPS²).
CONE_SPEED_EPS = 0.01
#: Position periods fall due at ``t >= k T - PERIOD_TOL``.
PERIOD_TOL = 1e-9


# ------------------------------------------------------------------- true plant (issue 9)
class TrueState(Ordered):
    """The true plant's state (:mod:`quadcbf.kernels.true_plant`): :class:`State`, then the
    two rotor forces (plant state when the rotors lag)."""

    Y = auto()
    VY = auto()
    Z = auto()
    VZ = auto()
    PHI = auto()
    OMEGA = auto()
    F_LEFT = auto()
    F_RIGHT = auto()


TRUE_STATE_SIZE = len(TrueState)


class Mismatch(Ordered):
    """The true plant's parameters beyond :class:`PlantParam` (which holds its true mass and
    inertia): rotor time constant (s, 0: no lag), linear drag (N·s/m), air velocity (m/s)."""

    MOTOR_TIME_CONSTANT = auto()
    DRAG = auto()
    WIND_Y = auto()
    WIND_Z = auto()


MISMATCH_SIZE = len(Mismatch)
