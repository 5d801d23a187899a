name: static_relaxation
description: >-
  Issue 8, static fields: the paper campaign's sparse and dense families under its tuned,
  strict and lenient gains, to compare the relaxations (run twice: as is, and with
  --set controller.position.relaxation=uniform, the paper's).
trials: 100
seed: 0
set:
  planner.kind: none  # the reactive safety filter alone
  duration: 30.0
  start: [1.0, 1.0]
  goal: [9.0, 9.0]
families:
  - name: sparse
    set: {random_obstacles: {kind: sparse, count: 6, radius: [0.3, 0.6]}}
  - name: dense
    set: {random_obstacles: {kind: dense, count: 12, radius: [0.3, 0.5]}}
settings:
  - name: tuned
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0}
  - name: strict
    set: {controller.position.cbf.alpha: 8.0, controller.position.cbf.beta: 7.0}
  - name: lenient
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5}
