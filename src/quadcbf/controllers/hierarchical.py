"""The hierarchical controller of paper Fig. 3: position QP → mapping → attitude QP.

``step(t, state, obstacles)`` is called at the attitude rate; it runs one compiled control
step (:func:`quadcbf.kernels.step.control_step`) on the controller's arrays. The position
layer runs when its period has come (zero-order hold of the virtual acceleration in
between); the attitude layer runs every call. It needs no simulator: any plant that supplies
the state and the obstacles can call it. With a QP backend other than the compiled solver,
the same kernels run and the backend solves each QP from Python.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable

import numpy as np
from numba import types
from numpy.typing import NDArray

from quadcbf.controllers.diagnostics import LayerDiagnostics
from quadcbf.controllers.diagnostics import active_names
from quadcbf.controllers.diagnostics import attitude_diagnostics
from quadcbf.controllers.diagnostics import position_diagnostics
from quadcbf.controllers.params import controller_params
from quadcbf.controllers.reference import BuiltinReference
from quadcbf.controllers.reference import Reference
from quadcbf.errors import QuadcbfError
from quadcbf.kernels import step as kernel
from quadcbf.kernels.cache import ensure_fresh
from quadcbf.kernels.layout import MEMORY_SIZE
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import Phase
from quadcbf.kernels.layout import StepError
from quadcbf.kernels.layout import StepPart
from quadcbf.kernels.output import active_span
from quadcbf.kernels.output import output_size
from quadcbf.kernels.regions import scratch_sizes
from quadcbf.kernels.regions import views
from quadcbf.qp import COMPILED
from quadcbf.qp import buffer_solver
from quadcbf.settings import ControllerSettings
from quadcbf.settings import Rates
from quadcbf.settings import VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]

_REFUSALS = {
    StepError.STATE_NOT_FINITE: "state: must be 6 finite numbers [y, vy, z, vz, phi, omega]",
    StepError.OBSTACLES_NOT_FINITE: "obstacles: every position, velocity, acceleration and "
    "size must be finite",
    StepError.TIME_NOT_FINITE: "t: must be finite",
    StepError.TIME_BACKWARDS: "t: time went backwards (call reset() to start a new flight)",
    StepError.STATE_SHAPE: f"state: expected shape ({STATE_SIZE},)",
    StepError.OBSTACLES_SHAPE: f"obstacles: expected {OBSTACLE_COLUMNS} columns a row",
    StepError.OVER_CAPACITY: "obstacles: more than the controller's buffers hold "
    "(call ensure_capacity)",
}


_SIDES = ("left", "right", "ground", "ceiling")

_PARTS = {part.name.lower(): float(part.value) for part in StepPart}

# a plain int: indexing numpy with an IntEnum member costs a Python call per access
_STEP_PART = int(Memory.STEP_PART)
_FLOAT = np.dtype(np.float64)
_ARRAY = np.ndarray
_STATE_SHAPE = (STATE_SIZE,)
_clock = time.perf_counter


@functools.cache
def compiled_step() -> Callable[..., int]:
    """The compiled :func:`~quadcbf.kernels.step.control_step_out` for a float ``t``, the
    controller's own arrays and a state and an obstacle table that are float64, C-ordered,
    aligned and writeable: the machine code numba's dispatcher would pick for them, called
    without resolving the types of ten arguments on every step. Only arguments of exactly
    these types may be passed (numba's entry point does not check them):
    :meth:`HierarchicalController.step` checks, and copies anything else into such arrays."""
    f, i = types.float64, types.int64
    vector, table, counts = f[::1], f[:, ::1], i[::1]
    signature = (f, vector, table, vector, counts, vector, vector, counts, vector)
    return kernel.control_step_out.compile(signature)


def _kernel_arrays(state: Array, table: Array) -> tuple[Array, Array]:
    """C-ordered, aligned, writeable float64 copies of a float64 state of 6 and an obstacle
    table that are not all that already (another layout, a strided view, a read-only or
    subclassed array, another dtype): the types the compiled step was compiled for. Handed
    to numba's dispatcher as they were, each such type would compile the whole step again
    on first use (72 s for a strided state, docs/architecture.md)."""
    table = np.array(table, dtype=_FLOAT, order="C")
    if table.ndim != 2:
        raise QuadcbfError(f"obstacles: expected a 2-D table, got shape {table.shape}")
    return np.array(state, dtype=_FLOAT, order="C"), table


class Command:
    """One control step's output: the input ``u = (u1, u2)`` and what produced it.

    The fields are read from the step's own output array (:mod:`quadcbf.kernels.output`:
    a copy of the controller's memory after the step, the position layer's active set and
    the barrier values), decoded only when asked for.
    """

    __slots__ = ("_n_obstacles", "_out", "_walls", "step_time")

    def __init__(self, out: Array, n_obstacles: int, step_time: float, walls: bool = True) -> None:
        self._out = out
        self._n_obstacles = n_obstacles
        self._walls = walls
        self.step_time = step_time

    def with_values(self, values: Array, n_obstacles: int) -> Command:
        """The same command reporting other barrier values: ``values`` holds ``h`` of
        ``n_obstacles`` obstacles and then of the four walls (a controller that saw another
        obstacle table than the one the flight is measured on)."""
        start, count = active_span(self._out)
        head = self._out[: start + 2 * count]  # the memory and the active set
        out = np.concatenate([head, np.asarray(values, dtype=float)[: n_obstacles + 4]])
        return Command(out, n_obstacles, self.step_time, self._walls)

    @property
    def memory(self) -> Array:
        """The controller's memory after the step (:class:`~quadcbf.kernels.layout.Memory`);
        a view of this command's own array."""
        return self._out[:MEMORY_SIZE]

    @property
    def values(self) -> Array:
        """``h`` of every obstacle, then of the four arena sides, at this step's state; a
        view of this command's own array."""
        start, count = active_span(self._out)
        at = start + 2 * count
        return self._out[at : at + self._n_obstacles + 4]

    @property
    def active(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Row kinds (:class:`~quadcbf.kernels.layout.RowKind`) and row indices of the
        constraints active at the position layer's last answer."""
        start, count = active_span(self._out)
        kinds = self._out[start : start + count].astype(np.int64)
        return kinds, self._out[start + count : start + 2 * count].astype(np.int64)

    @property
    def u(self) -> Array:
        """``(u1 [N], u2 [N·m])``, before rotor saturation."""
        return self.memory[Memory.U1 : Memory.U2 + 1].copy()

    @property
    def u1d(self) -> float:
        """Desired thrust of the mapping (N)."""
        return float(self.memory[Memory.U1D])

    @property
    def phi_d(self) -> float:
        """Desired roll of the mapping (rad)."""
        return float(self.memory[Memory.PHI_D])

    @property
    def a(self) -> Array:
        """The held virtual acceleration ``(a_y, a_z)``."""
        return self.memory[Memory.ACCEL_Y : Memory.ACCEL_Z + 1].copy()

    @property
    def position_updated(self) -> bool:
        """Whether the position layer ran at this step."""
        return bool(self.memory[Memory.POSITION_UPDATED])

    @property
    def position(self) -> LayerDiagnostics:
        """The position layer's diagnostics (of its last update)."""
        return position_diagnostics(self.memory, active_names(*self.active))

    @property
    def attitude(self) -> LayerDiagnostics:
        """The attitude layer's diagnostics of this step."""
        return attitude_diagnostics(self.memory)

    @property
    def h_obstacle(self) -> Array:
        """``h`` of every obstacle at this step's state."""
        return self.values[: self._n_obstacles].copy()

    @property
    def h_wall(self) -> Array:
        """``h`` of the four arena sides (left, right, ground, ceiling)."""
        return self.values[self._n_obstacles : self._n_obstacles + 4].copy()

    @property
    def violated(self) -> list[str]:
        """The barriers whose ``h < 0`` at this step's state: ``"obstacle J"`` or a side of
        the arena (``"left"``, ``"right"``, ``"ground"``, ``"ceiling"``). Non-empty means the
        vehicle started the step inside a safety margin or outside the arena: the command
        is still the layers' answer (rows that push it back out, or the brake when they
        cannot be met; see :attr:`position`), flagged here rather than refused."""
        names = [f"obstacle {j}" for j in np.flatnonzero(self.h_obstacle < 0.0)]
        if not self._walls:  # no wall barriers: the arena is not a constraint
            return names
        return names + [_SIDES[k] for k in np.flatnonzero(self.h_wall < 0.0)]


class HierarchicalController:
    """CLF-CBF-QP at the position level, virtual-to-physical mapping, CLF-CBF-QP at the
    attitude level, with the position layer at ``rates.position`` Hz.

    ``reference``: a :class:`~quadcbf.controllers.reference.SetPoint` or
    :class:`~quadcbf.controllers.reference.StraightLine` (evaluated in the kernels) or any
    object with ``state(t)``; ``arena``: the walls, ground and ceiling as barriers (``None``:
    none). The QP backend is ``settings.solver`` (checked here: an unknown or uninstalled
    one raises :class:`~quadcbf.errors.QuadcbfError`). ``objective="nominal"`` makes the
    position layer a safety filter: it returns the acceleration nearest to the one given to
    :meth:`set_nominal` that every barrier admits.
    """

    def __init__(
        self,
        settings: ControllerSettings,
        vehicle: VehicleParams,
        reference: Reference,
        arena: Arena | None = None,
        rates: Rates | None = None,
        timing: bool = True,
        objective: str = "clf",
    ) -> None:
        ensure_fresh()
        self.settings = settings
        self.vehicle = vehicle
        self.reference = reference
        self.arena = arena
        self.rates = rates if rates is not None else Rates()
        self.compiled = settings.solver == COMPILED
        self._solve = None if self.compiled else buffer_solver(settings.solver)
        # the compiled step for arguments of exactly its types (see compiled_step)
        self._entry = compiled_step() if self.compiled else kernel.control_step_out
        law = reference.law if isinstance(reference, BuiltinReference) else None
        self._external_reference = law is None
        self._walls = arena is not None and settings.position.wall_barrier
        self.params, self.flags = controller_params(
            settings, vehicle, arena, self.rates, law, self.compiled, timing, objective
        )
        self.memory = np.zeros(MEMORY_SIZE)
        self._allocate(16)
        self.reset()

    def _allocate(self, capacity: int) -> None:
        """Scratch buffers for ``capacity`` barrier rows; the position layer's active set
        (which steps that skip the layer report) is carried over from the old ones."""
        floats, ints = scratch_sizes(capacity)
        old = getattr(self, "regions", None)
        self.scratch_f = np.zeros(floats)
        self.scratch_i = np.zeros(ints, dtype=np.int64)
        self.scratch_i[0] = capacity
        self.regions = views(self.scratch_f, self.scratch_i)
        if old is not None:
            kept = old.active_kind.size
            self.regions.active_kind[:kept] = old.active_kind
            self.regions.active_index[:kept] = old.active_index
        self.capacity = capacity
        self._arrays = (self.params, self.flags, self.memory, self.scratch_f, self.scratch_i)
        self._out_size = output_size(capacity)

    def set_nominal(self, accel: Array) -> None:
        """The nominal virtual acceleration ``a_nom`` the position layer filters (with
        ``objective="nominal"``: it then minimises ``|a - a_nom|²`` under the barriers)."""
        a = np.asarray(accel, dtype=float)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise QuadcbfError(f"a_nominal: expected 2 finite numbers, got {accel!r}")
        self.memory[Memory.NOMINAL_AY], self.memory[Memory.NOMINAL_AZ] = a

    def ensure_capacity(self, n_obstacles: int) -> None:
        """Make room in the scratch buffers for ``n_obstacles`` obstacles."""
        if n_obstacles + 4 > self.capacity:
            self._allocate(max(n_obstacles + 4, 2 * self.capacity))

    def reset(self) -> None:
        """Start a new flight: forget the held command; the next step runs the position
        layer, and time may start again from any value."""
        self.memory[:] = 0.0
        self.regions.qp_start[:] = 0.0  # no working set to start the solves from
        self.memory[Memory.LAST_TIME] = -np.inf
        self.memory[Memory.ACCEL_GUESS] = self.params[Param.ACCEL_BOUND]
        self.memory[Memory.U1D] = self.vehicle.mass * self.vehicle.gravity

    def step(
        self, t: float, state: Array, obstacles: ObstacleSnapshot, part: str = "natural"
    ) -> Command:
        """Compute ``u = (u1, u2)`` at time ``t`` for ``state = [y, ẏ, z, ż, φ, φ̇]``.

        ``part``: ``natural`` (the position layer when its period has come, then the
        attitude layer), ``full`` (both, the position layer forced), ``position`` (the
        position layer and the mapping only: ``u`` is left as it was) or ``attitude``
        (the attitude layer only, on the held virtual acceleration).
        Refused with :class:`~quadcbf.errors.QuadcbfError`: a state that is not 6 finite
        numbers, a non-finite time or one before the last step's, an unknown ``part``.
        Obstacle tables are checked by :class:`~quadcbf.world.obstacles.ObstacleSnapshot`
        and again in the kernel (a non-finite entry, or rows that are not the 11 obstacle
        columns, are refused). A state inside a barrier's unsafe set (an obstacle's safety
        margin, outside the arena) is answered and flagged: :attr:`Command.violated` names
        those barriers. The cost of a step does not depend on ``t`` (an epoch-seconds time
        base is fine).
        """
        started = _clock()
        code = _PARTS.get(part)
        if code is None:
            raise QuadcbfError(f"part: unknown step part '{part}' (use one of {', '.join(_PARTS)})")
        self.memory[_STEP_PART] = code
        if not (isinstance(state, _ARRAY) and state.dtype is _FLOAT):
            state = np.asarray(state, dtype=float)
        if state.shape != _STATE_SHAPE:
            raise QuadcbfError(f"state: expected shape ({STATE_SIZE},), got {state.shape}")
        table = obstacles.table
        if not (
            type(state) is _ARRAY and state.flags.carray and type(table) is _ARRAY
            and table.dtype is _FLOAT and table.ndim == 2 and table.flags.carray
        ):
            state, table = _kernel_arrays(state, table)
        n = table.shape[0]
        if n + 4 > self.capacity:
            self.ensure_capacity(n)
        t = float(t)
        if self._external_reference:
            self._write_reference(t)
        out = np.empty(self._out_size)
        if self.compiled:
            error = self._entry(t, state, table, *self._arrays, out)
        else:
            error = self._drive(t, state, table)
            if not error:
                kernel.step_output(self.memory, self.scratch_f, self.scratch_i, n + 4, out)
        if error:
            raise QuadcbfError(_REFUSALS[StepError(error)])
        return Command(out, n, _clock() - started, self._walls)

    def _write_reference(self, t: float) -> None:
        p, v, a = self.reference.state(t)
        self.memory[Memory.REF_PY : Memory.REF_PZ + 1] = p
        self.memory[Memory.REF_VY : Memory.REF_VZ + 1] = v
        self.memory[Memory.REF_AY : Memory.REF_AZ + 1] = a

    def _drive(self, t: float, state: Array, table: Array) -> int:
        """The control step's state machine (:mod:`quadcbf.kernels.step`) with a Python
        QP backend solving each QP it leaves in the buffers."""
        r = self.regions
        assert self._solve is not None
        arrays = (table, self.params, self.flags, self.memory, self.scratch_f, self.scratch_i)
        phase = kernel.begin(t, state, *arrays)
        while phase != Phase.DONE:
            n, m = int(self.memory[Memory.QP_N]), int(self.memory[Memory.QP_M])
            solve_started = time.perf_counter()
            answer, status, lam = self._solve(
                r.qp_hess, r.qp_cost, r.qp_A, r.qp_lower, r.qp_upper, r.qp_lb, r.qp_ub, n, m
            )
            timer = Memory.ATT_SOLVE_TIME if phase == Phase.ATTITUDE_QP else Memory.POS_SOLVE_TIME
            self.memory[timer] += time.perf_counter() - solve_started
            r.qp_x[:n] = answer
            r.qp_duals[: n + m] = (
                lam if lam is not None
                else tight_rows(r.qp_A, r.qp_lower, r.qp_upper, r.qp_lb, r.qp_ub, answer, n, m)
            )
            phase = kernel.advance(int(status), state, *arrays)
        return int(self.memory[Memory.ERROR])


def tight_rows(
    A: Array,
    lower: Array,
    upper: Array,
    lb: Array,
    ub: Array,
    x: Array,
    n: int,
    m: int,
    tol: float = 1e-6,
) -> Array:
    """Stand-in multipliers (1 where a bound or row holds with equality, relative ``tol``)
    for backends that return none."""
    marks = np.zeros(n + m)
    if not np.all(np.isfinite(x)):
        return marks
    values = np.concatenate([x[:n], A[:m, :n] @ x[:n]])
    lo = np.concatenate([lb[:n], lower[:m]])
    hi = np.concatenate([ub[:n], upper[:m]])
    with np.errstate(invalid="ignore"):
        at_lo = np.abs(values - lo) <= tol * (1.0 + np.abs(lo))
        at_hi = np.abs(values - hi) <= tol * (1.0 + np.abs(hi))
    marks[at_lo | at_hi] = 1.0
    return marks
