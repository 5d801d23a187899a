name: planner_default
description: >-
  Issue 10: the planner as it is flown by default (planner.kind auto = grid_astar, pursuit
  of the plan's farthest point in sight) against the paper's reactive controller
  (planner.kind none), on the dense static fields of the paper campaign (twelve discs in
  the start-goal corridor, 30 s) under the paper's three gain settings, and on the
  15-mover dynamic fields (built-in dynamic15, 40 s), the same seeded fields for each.
trials: 400
seed: 0
families:
  - name: dense
    set:
      duration: 30.0
      start: [1.0, 1.0]
      goal: [9.0, 9.0]
      random_obstacles: {kind: dense, count: 12, radius: [0.3, 0.5]}
  - name: dynamic15
    scenario: dynamic15
settings:
  - name: lenient_planner
    families: [dense]
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5}
  - name: lenient_reactive
    families: [dense]
    set: {controller.position.cbf.alpha: 1.0, controller.position.cbf.beta: 2.5, planner.kind: none}
  - name: tuned_planner
    families: [dense]
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0}
  - name: tuned_reactive
    families: [dense]
    set: {controller.position.cbf.alpha: 3.0, controller.position.cbf.beta: 4.0, planner.kind: none}
  - name: strict_planner
    families: [dense]
    set: {controller.position.cbf.alpha: 8.0, controller.position.cbf.beta: 7.0}
  - name: strict_reactive
    families: [dense]
    set: {controller.position.cbf.alpha: 8.0, controller.position.cbf.beta: 7.0, planner.kind: none}
  - name: default_planner
    families: [dynamic15]
  - name: default_reactive
    families: [dynamic15]
    set: {planner.kind: none}
