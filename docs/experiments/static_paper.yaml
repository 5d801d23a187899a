name: static_paper
description: >-
  Issue 8, static fields against v0.1.0: the static cells of the paper campaign (`campaign
  paper`: sparse and dense families, tuned, strict and lenient gains, 200 seeds each, 30 s
  flights from (1, 1) to (9, 9)), run with this version's defaults and with v0.1.0.
trials: 200
seed: 0
set:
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
