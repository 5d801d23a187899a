name: crowding
description: >-
  Grid over the number and the speed of moving obstacles (paper SIV: "QP infeasibility
  under high obstacle velocity", "performance degrades beyond 12 dynamic obstacles"),
  time-varying vs time-invariant CBF.
trials: 20
seed: 0
set:
  duration: 30.0
  planner.kind: none  # the reactive safety filter alone
  random_obstacles: {kind: dynamic, count: 10, radius: [0.3, 0.5], speed: [0.3, 0.8], clearance: 0.6}
families:
  - name: dynamic
settings:
  - name: tv
    set: {controller.position.obstacle_barrier: time_varying}
  - name: ti
    set: {controller.position.obstacle_barrier: time_invariant}
grid:
  random_obstacles.count: [3, 6, 9, 12, 15]
  random_obstacles.speed: [[0.2, 0.5], [0.5, 1.0], [1.0, 1.5]]
