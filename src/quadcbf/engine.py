"""The engine that flies a built flight: chosen here, and only here.

- ``python``: :class:`quadcbf.simulator.Simulator`, the step-by-step loop in Python over
  the kernels (any QP backend, any Python motion model, reference or controller);
- ``compiled``: :func:`quadcbf.kernels.flight.fly`, the whole flight in one compiled loop
  over the same kernels (needs the compiled QP solver, the built-in motions and the
  built-in references);
- ``auto``: ``compiled`` where it applies, else ``python``.

Both give the same flight (the same kernels in the same order), bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from quadcbf.controllers.hierarchical import HierarchicalController
from quadcbf.engine_names import ENGINES
from quadcbf.errors import QuadcbfError
from quadcbf.kernels.flight import fly
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import NearSet
from quadcbf.kernels.layout import ReferenceKind
from quadcbf.results.log import RunLog
from quadcbf.simulator import Outcome
from quadcbf.simulator import SimulationResult
from quadcbf.simulator import Simulator
from quadcbf.simulator import hit_name
from quadcbf.simulator import world_array


def compiled_refusal(simulator: Simulator) -> str:
    """Why the compiled engine cannot fly this simulator's flight (``""``: it can)."""
    controller = simulator.controller
    if not isinstance(controller, HierarchicalController):
        return "engine: the compiled engine flies the HierarchicalController only"
    if not controller.compiled:
        return (
            f"engine: the compiled engine needs controller.solver: goldfarb-idnani "
            f"(got '{controller.settings.solver}'); use engine 'python' for other backends"
        )
    if controller.flags[Flag.REFERENCE] == ReferenceKind.EXTERNAL:
        return "engine: the compiled engine needs a built-in reference (setpoint or line)"
    if not simulator.obstacles.all_builtin:
        return "engine: the compiled engine needs built-in obstacle motions"
    return ""


def resolve_engine(simulator: Simulator, engine: str) -> str:
    """``python`` or ``compiled`` for the requested ``engine``; raises
    :class:`QuadcbfError` for an unknown engine or a compiled one that cannot apply."""
    if engine not in ENGINES:
        raise QuadcbfError(f"engine: unknown engine '{engine}' (use one of {', '.join(ENGINES)})")
    refusal = compiled_refusal(simulator)
    if engine == "compiled" and refusal:
        raise QuadcbfError(refusal)
    if engine == "auto":
        return "python" if refusal else "compiled"
    return engine


def warm_up() -> float:
    """Load (or compile, the first time on a machine) the kernels; returns the seconds it
    took. Campaign workers call it once so that no trial pays for compilation."""
    import time

    from quadcbf.scenarios import Scenario
    from quadcbf.scenarios.builder import build

    started = time.perf_counter()
    scenario = Scenario(
        duration=0.05,
        obstacles=[{"radius": 0.5, "position": (5.0, 5.0)}],  # type: ignore[list-item]
        planner={"kind": "none"},  # type: ignore[arg-type]
    )
    setup = build(scenario)
    run_flight(setup.simulator, scenario.start_state(), "compiled")
    return time.perf_counter() - started


def run_flight(
    simulator: Simulator,
    x0: np.ndarray,
    engine: str = "auto",
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Fly ``simulator``'s flight from ``x0`` on ``engine`` (module docstring). The compiled
    loop does not call back: ``progress`` hears only the start and the end. The result's
    ``engine`` says which engine flew."""
    if resolve_engine(simulator, engine) == "python":
        result = simulator.run(x0, progress)
        result.engine = "python"
        return result
    if progress is not None:
        progress(0.0)
    result = _fly_compiled(simulator, x0)
    result.engine = "compiled"
    if progress is not None:
        progress(result.t_end)
    return result


def _fly_compiled(simulator: Simulator, x0: np.ndarray) -> SimulationResult:
    controller = simulator.controller
    assert isinstance(controller, HierarchicalController)
    field = simulator.obstacles
    rates = simulator.rates
    dt = 1.0 / rates.attitude
    n_ticks = round(simulator.duration * rates.attitude)
    n_obstacles = len(field)
    controller.ensure_capacity(n_obstacles)
    controller.reset()
    world = world_array(simulator.arena, simulator.radius, simulator.goal, simulator.stop_at_goal)
    recorder = RunLog.recorder(n_ticks + 1, n_obstacles, simulator.obstacle_columns)
    flags = controller.flags.copy()
    if flags[Flag.NEAR_SET] == NearSet.ALL_VALUES and recorder.arrays[1].shape[1] == 0:
        # the log keeps no per-obstacle values: a near-set step need not compute the far ones
        flags[Flag.NEAR_SET] = NearSet.NEAR_VALUES
    x = np.array(x0, dtype=float)
    rows, outcome, k_end, hit, hit_index = fly(
        x, simulator.plant.packed, controller.params, flags, controller.memory,
        controller.scratch_f, controller.scratch_i, field.law, field.parameters, field.wp_pts,
        field.wp_len, field.wp_cum, field.base.copy(), world, n_ticks, rates.plant_substeps,
        dt, recorder.arrays,
    )
    recorder.length = rows
    return SimulationResult(
        log=recorder.finish(),
        outcome=Outcome.of(int(outcome)),
        t_end=k_end * dt,
        collided_with=hit_name(int(hit), int(hit_index)),
    )
