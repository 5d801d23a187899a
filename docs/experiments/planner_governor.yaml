name: planner_governor
description: >-
  Issue 10: the path-parameter governor (planner.governor) on the dense static fields of
  planner_dense.yaml (twelve discs in the start-goal corridor, 30 s), off against on, under
  the paper's three gain settings (lenient, tuned, strict), on the same seeded fields.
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
  planner.kind: grid_astar
families:
  - name: dense
settings:
  - name: lenient_planner
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.governor: false}
  - name: lenient_governor
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.governor: true}
  - name: tuned_planner
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0, planner.governor: false}
  - name: tuned_governor
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0, planner.governor: true}
  - name: strict_planner
    set: {controller.position.cbf.alpha: 8.0, controller.position.cbf.beta: 7.0, planner.governor: false}
  - name: strict_governor
    set: {controller.position.cbf.alpha: 8.0, controller.position.cbf.beta: 7.0, planner.governor: true}
