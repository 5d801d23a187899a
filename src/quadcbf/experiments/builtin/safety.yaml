name: safety
description: >-
  Issue 8: seeded dynamic fields of 15 moving obstacles (the dynamic15 family), flights long
  enough to reach the goal, with the default gains and with slow-root gains (alpha = 0.5,
  beta = 4). Collisions, which kind of thing was hit, and the relaxation counters.
trials: 40
seed: 1000
set: {planner.kind: none}  # the reactive safety filter alone
families:
  - name: dynamic_15
    scenario: dynamic15
settings:
  - name: default
  - name: slow_roots
    set: {controller.position.cbf.alpha: 0.5, controller.position.cbf.beta: 4}
