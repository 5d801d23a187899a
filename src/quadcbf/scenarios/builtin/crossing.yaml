name: crossing
description: "Paper Fig. 8: a moving obstacle crosses the planned path (time-varying CBF)"
start: [1.0, 5.0]
goal: [9.0, 5.0]
duration: 30.0
reference: {kind: line, speed: 1.2}
obstacles:
  # o(t) = (5, 5) + (0, -1.5)(t - 6): it crosses the line y = 5..z = 5 when the vehicle gets there
  - radius: 0.6
    motion: {kind: constant_velocity, position: [5.0, 5.0], velocity: [0.0, -1.5], t0: 6.0}
