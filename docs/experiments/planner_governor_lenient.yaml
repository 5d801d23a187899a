name: planner_governor_lenient
description: >-
  Issue 10: the governor's wider distances under the lenient gains on the 100 dense fields
  of `planner_governor.yaml --trials 100` (the defaults, 0.3 / 1.0 m, are its
  lenient_governor setting).
trials: 100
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
  planner.kind: grid_astar
  planner.governor: true
  controller.position.cbf.alpha: 1.0
  controller.position.cbf.beta: 2.5
families:
  - name: dense
settings:
  - name: lenient_0.5_1.5
    set: {planner.governor_error_m: 0.5, planner.governor_stop_m: 1.5}
  - name: lenient_1.0_2.0
    set: {planner.governor_error_m: 1.0, planner.governor_stop_m: 2.0}
