"""The one hook the planner needs: the vehicle's state before each control step.

:class:`PlanningController` is the :class:`HierarchicalController` unchanged, except that
it hands the state to its :class:`~quadcbf.planning.planner.PlannedReference` (through
``observe``) before the step, and resets it with the controller. The reference is external
(``ReferenceKind.EXTERNAL``), so the python engine flies it."""

from __future__ import annotations

from quadcbf.controllers.hierarchical import Command
from quadcbf.controllers.hierarchical import HierarchicalController
from quadcbf.planning.planner import PlannedReference
from quadcbf.world.obstacles import ObstacleSnapshot


class PlanningController(HierarchicalController):
    """A hierarchical controller whose reference is a :class:`PlannedReference`."""

    reference: PlannedReference

    def reset(self) -> None:
        """Reset the controller and the planner."""
        super().reset()
        reset = getattr(self.reference, "reset", None)
        if reset is not None:
            reset()

    def step(
        self, t: float, state: object, obstacles: ObstacleSnapshot, part: str = "natural"
    ) -> Command:
        """Let the planner see the state (it may replan), then run the control step."""
        self.reference.observe(float(t), state)  # type: ignore[arg-type]
        return super().step(t, state, obstacles, part)  # type: ignore[arg-type]
