name: smoke
description: A few short trials of a sparse, a dense and a dynamic field (checks the whole chain in about a minute)
trials: 3
seed: 0
set: {duration: 8.0, planner.kind: none}  # the compiled loop, quick
families:
  - name: sparse
    set: {random_obstacles: {kind: sparse, count: 4}}
  - name: dense
    set: {random_obstacles: {kind: dense, count: 6, radius: [0.3, 0.5]}}
  - name: dynamic
    set: {random_obstacles: {kind: dynamic, count: 4, radius: [0.3, 0.5], speed: [0.3, 0.8]}}
settings:
  - name: tuned
  - name: time_invariant
    set: {controller.position.obstacle_barrier: time_invariant}
