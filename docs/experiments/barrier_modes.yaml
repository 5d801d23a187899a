name: barrier_modes
description: >-
  Issue 8: the three obstacle barriers side by side on the seeded dynamic15 fields (15
  movers, 40 s flights): the time-varying HOCBF (default), the time-invariant baseline and
  the first-order collision-cone CBF. Same fields (seeds) for every setting.
trials: 40
seed: 1000
set: {planner.kind: none}  # the reactive safety filter alone
families:
  - name: dynamic_15
    scenario: dynamic15
settings:
  - name: time_varying
    set: {controller.position.obstacle_barrier: time_varying}
  - name: time_invariant
    set: {controller.position.obstacle_barrier: time_invariant}
  - name: collision_cone
    set: {controller.position.obstacle_barrier: collision_cone}
