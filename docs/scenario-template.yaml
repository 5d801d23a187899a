# A scenario file: every field is optional except what an obstacle needs.
# Check it with `quadcbf run this.yaml`; the JSON Schema for editors: `quadcbf schema`.
name: my_scenario
description: "Two static discs, an ellipse and a crossing mover"
arena: {y_min: 0.0, y_max: 10.0, z_min: 0.0, z_max: 10.0}
start: [1.0, 1.0]
goal: [9.0, 9.0]
reference: {kind: line, speed: 1.0}   # or {kind: setpoint}
goal_tolerance: 0.05                  # m
goal_speed: 0.1                       # m/s
duration: 30.0                        # s
seed: 0                               # seeds random_obstacles, if any
obstacles:
  - {radius: 0.6, position: [3.0, 3.5]}                      # a static disc
  - {shape: {kind: ellipse, semi_axes: [0.9, 0.4], angle: 0.5}, position: [6.0, 5.5]}
  - radius: 0.5                                              # a mover
    motion: {kind: constant_velocity, position: [7.5, 8.5], velocity: [-0.3, 0.0], t0: 0.0}
  - radius: 0.4
    motion: {kind: sinusoid, center: [4.5, 7.0], amplitude: [1.0, 0.0], omega: [0.8, 0.0],
             phase: [0.0, 0.0]}
# random_obstacles: {kind: dense, count: 8, radius: [0.3, 0.6]}   # drawn with `seed`
controller:
  position:
    cbf: {alpha: 3.0, beta: 4.0}        # h'' + beta h' + alpha h >= 0 (beta^2 >= 4 alpha)
    obstacle_barrier: time_varying      # time_invariant | none
    safety_margin: 0.05                 # m
  solver: goldfarb-idnani               # daqp | quadprog | qpsolvers:NAME
rates: {position: 100.0, attitude: 1000.0, plant_substeps: 1}
