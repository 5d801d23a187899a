name: planner_dynamic
description: >-
  Issue 10: the 15-mover dynamic field (built-in dynamic15), reactive against the grid
  planner with its default settings, on the same seeded fields.
trials: 8
seed: 0
set:
  # the time law and mover settings these numbers were measured with (since changed)
  planner.tracking: time_law
  planner.horizon: 4.0
  planner.stall_window: 3.0
  planner.conflict_rule: latest
  planner.replan_from: rest
families:
  - name: dynamic15
    scenario: dynamic15
settings:
  - name: reactive
    set: {planner.kind: none}
  - name: planner
    set: {planner.kind: grid_astar, planner.governor: false}
  - name: planner_governor
    set: {planner.kind: grid_astar, planner.governor: true}
