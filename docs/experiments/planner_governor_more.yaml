name: planner_governor_more
description: >-
  Issue 10: 100 more dense fields (seeds 100-199) for the lenient setting, governor off and
  on at its defaults, after the 100 of `planner_governor.yaml --trials 100` (seeds 0-99).
trials: 100
seed: 100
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
  controller.position.cbf.alpha: 1.0
  controller.position.cbf.beta: 2.5
families:
  - name: dense
settings:
  - name: lenient_planner
    set: {planner.governor: false}
  - name: lenient_governor
    set: {planner.governor: true}
