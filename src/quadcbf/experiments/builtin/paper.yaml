name: paper
description: >-
  The paper's SIII-IV claims, measured: safe-separation rate, tracking error in static vs
  dynamic fields, strict vs lenient CBF, time-varying vs time-invariant CBF, and scaling
  with the number of moving obstacles up to 15.
trials: 200
seed: 0
paper_comparison: true
set:
  duration: 30.0
  planner.kind: none  # the paper's reactive controller
  start: [1.0, 1.0]
  goal: [9.0, 9.0]
families:
  - name: sparse
    description: six static discs anywhere in the arena
    set: {random_obstacles: {kind: sparse, count: 6, radius: [0.3, 0.6]}}
  - name: dense
    description: twelve static discs packed in the start-goal corridor (paper Fig. 7)
    set: {random_obstacles: {kind: dense, count: 12, radius: [0.3, 0.5]}}
  - name: dynamic
    description: ten moving discs (paper SIII-C, "below 20 ms per step with 10 dynamic obstacles")
    set: {random_obstacles: {kind: dynamic, count: 10, radius: [0.3, 0.5], speed: [0.3, 0.8], clearance: 0.6}}
  - name: dynamic_3
    set: {random_obstacles: {kind: dynamic, count: 3, radius: [0.3, 0.5], speed: [0.3, 0.8], clearance: 0.6}}
  - name: dynamic_6
    set: {random_obstacles: {kind: dynamic, count: 6, radius: [0.3, 0.5], speed: [0.3, 0.8], clearance: 0.6}}
  - name: dynamic_9
    set: {random_obstacles: {kind: dynamic, count: 9, radius: [0.3, 0.5], speed: [0.3, 0.8], clearance: 0.6}}
  - name: dynamic_12
    set: {random_obstacles: {kind: dynamic, count: 12, radius: [0.3, 0.5], speed: [0.3, 0.8], clearance: 0.6}}
  - name: dynamic_15
    description: fifteen moving discs (paper SIII, "up to 15 dynamic obstacles")
    set: {random_obstacles: {kind: dynamic, count: 15, radius: [0.3, 0.5], speed: [0.3, 0.8], clearance: 0.6}}
settings:
  - name: tuned
    description: the intermediate gains of paper SIII-A.2, time-varying CBF
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0}
  - name: strict
    description: paper Fig. 5
    families: [sparse, dense, dynamic]
    set: {controller.position.cbf.alpha: 8.0, controller.position.cbf.beta: 7.0}
  - name: lenient
    description: paper Fig. 4
    families: [sparse, dense, dynamic]
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5}
  - name: time_invariant
    description: the tuned gains with the time-invariant baseline barrier (obstacle velocity ignored)
    families: [dynamic]
    set:
      controller.position.cbf.alpha: 3.0
      controller.position.cbf.beta: 4.0
      controller.position.obstacle_barrier: time_invariant
