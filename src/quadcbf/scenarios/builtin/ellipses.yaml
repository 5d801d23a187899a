name: ellipses
description: "Rotated ellipses, static and moving: a long wall-like ellipse, two tilted ones, one crossing and one sweeping"
start: [1.0, 1.0]
goal: [9.0, 9.0]
duration: 30.0
obstacles:
  # a long thin ellipse across the diagonal: its bounding disc (radius 1.6) would block far more
  - shape: {kind: ellipse, semi_axes: [1.6, 0.35], angle: -0.785}
    position: [4.0, 4.6]
    name: bar
  - shape: {kind: ellipse, semi_axes: [0.9, 0.4], angle: 0.5}
    position: [7.0, 6.2]
    name: tilted
  - shape: {kind: ellipse, semi_axes: [0.7, 0.3], angle: 1.2}
    position: [2.6, 7.5]
    name: upright
  # crosses the diagonal from the right while the vehicle is on its way
  - shape: {kind: ellipse, semi_axes: [0.6, 0.3], angle: 0.3}
    motion: {kind: constant_velocity, position: [6.0, 6.0], velocity: [-0.7, 0.0], t0: 8.0}
    name: crosser
  # sweeps up and down near the goal
  - shape: {kind: ellipse, semi_axes: [0.5, 0.25], angle: 0.0}
    motion: {kind: sinusoid, center: [8.2, 6.0], amplitude: [0.0, 1.2], omega: [0.0, 0.6]}
    name: sweeper
