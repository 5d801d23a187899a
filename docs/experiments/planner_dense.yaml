name: planner_dense
description: >-
  Issue 10: the paper's dense static fields (twelve discs in the start-goal corridor) under
  the lenient gains, reactive (planner.kind none, the paper) against the grid planner,
  on the same seeded fields.
trials: 20
seed: 0
set:
  # the time law and mover settings these numbers were measured with (since changed)
  planner.tracking: time_law
  planner.horizon: 4.0
  planner.stall_window: 3.0
  planner.conflict_rule: latest
  planner.replan_from: rest
  duration: 30.0
  start: [1.0, 1.0]
  goal: [9.0, 9.0]
  random_obstacles: {kind: dense, count: 12, radius: [0.3, 0.5]}
families:
  - name: dense
settings:
  - name: lenient_reactive
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.kind: none}
  - name: lenient_planner
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.kind: grid_astar, planner.governor: false}
  - name: tuned_planner
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0, planner.kind: grid_astar, planner.governor: false}
  # the first version of the planner (at rest at every vertex, inflation 0.1, peak 1 m/s)
  - name: lenient_planner_v1
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.kind: grid_astar, planner.time_law: stop, planner.inflation: 0.1, planner.speed: 1.0, planner.governor: false}
  - name: tuned_planner_v1
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0, planner.kind: grid_astar, planner.time_law: stop, planner.inflation: 0.1, planner.speed: 1.0, planner.governor: false}
