name: two_movers
description: "Paper Fig. 9: two moving obstacles approach from different angles"
start: [1.0, 5.0]
goal: [9.0, 5.0]
duration: 30.0
reference: {kind: line, speed: 1.2}
obstacles:
  # one comes down across the path, one flies head-on at the vehicle from the goal side
  - radius: 0.5
    motion: {kind: constant_velocity, position: [4.2, 5.2], velocity: [0.0, -1.2], t0: 4.5}
  - radius: 0.5
    motion: {kind: constant_velocity, position: [6.2, 5.3], velocity: [-0.8, -0.4], t0: 7.5}
