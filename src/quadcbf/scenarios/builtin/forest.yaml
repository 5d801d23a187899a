name: forest
description: "Issue 13: a seeded forest of 2000 static trees (radius 0.1-0.25 m) in a 90 m square"
arena: {y_min: -40.0, y_max: 50.0, z_min: -40.0, z_max: 50.0}
start: [1.0, 1.0]
goal: [9.0, 9.0]
duration: 25.0
seed: 13
random_obstacles: {kind: sparse, count: 2000, radius: [0.1, 0.25], clearance: 0.6, spacing: 0.4}
