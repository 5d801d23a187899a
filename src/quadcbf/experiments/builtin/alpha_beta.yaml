name: alpha_beta
description: >-
  Grid over the position CBF gains (alpha, beta) in a crowded static and a dynamic field
  (paper SIII-A): safety, smoothness and success per point. Points with beta^2 < 4 alpha
  are refused by validation and skipped (listed in the report).
trials: 20
seed: 0
set: {duration: 30.0, planner.kind: none}  # the reactive safety filter alone
families:
  - name: dense
    set: {random_obstacles: {kind: dense, count: 12, radius: [0.3, 0.5]}}
  - name: dynamic
    set: {random_obstacles: {kind: dynamic, count: 10, radius: [0.3, 0.5], speed: [0.3, 0.8], clearance: 0.6}}
grid:
  controller.position.cbf.alpha: [0.5, 1.0, 2.0, 3.0, 5.0, 8.0]
  controller.position.cbf.beta: [1.5, 2.5, 4.0, 5.5, 7.0, 9.0]
