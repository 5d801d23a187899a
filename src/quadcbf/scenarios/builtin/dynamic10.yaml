name: dynamic10
description: "Paper SIII-C: ten moving obstacles (seeded dynamic field)"
start: [1.0, 1.0]
goal: [9.0, 9.0]
duration: 40.0
seed: 10
random_obstacles: {kind: dynamic, count: 10, radius: [0.3, 0.5], speed: [0.3, 0.8], clearance: 0.6}
