name: planner_governor_limits
description: >-
  Issue 10: how the governor's two distances were chosen. The dense fields of
  planner_governor.yaml under the lenient and tuned gains, the governor on, with the
  tracking error where the reference starts to slow (governor_error_m) and where it waits
  (governor_stop_m) varied.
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
  planner.governor: true
families:
  - name: dense
settings:
  - name: lenient_0.2_0.6
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.governor_error_m: 0.2, planner.governor_stop_m: 0.6}
  - name: lenient_0.3_1.0
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.governor_error_m: 0.3, planner.governor_stop_m: 1.0}
  - name: lenient_0.5_1.5
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.governor_error_m: 0.5, planner.governor_stop_m: 1.5}
  - name: lenient_1.0_2.0
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.governor_error_m: 1.0, planner.governor_stop_m: 2.0}
  - name: tuned_0.2_0.6
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0, planner.governor_error_m: 0.2, planner.governor_stop_m: 0.6}
  - name: tuned_0.3_1.0
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0, planner.governor_error_m: 0.3, planner.governor_stop_m: 1.0}
  - name: tuned_0.5_1.5
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0, planner.governor_error_m: 0.5, planner.governor_stop_m: 1.5}
  - name: tuned_1.0_2.0
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0, planner.governor_error_m: 1.0, planner.governor_stop_m: 2.0}
