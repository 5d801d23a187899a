name: gate
description: "Issue 10: a wall of discs with one gap near the top, which a moving disc opens and closes; the reactive controller stalls at the wall, the planner times the gap"
start: [1.0, 5.0]
goal: [9.0, 5.0]
duration: 40.0
planner: {kind: grid_astar}
obstacles:
  - {radius: 0.45, position: [5.00, 0.40]}
  - {radius: 0.45, position: [5.00, 1.20]}
  - {radius: 0.45, position: [5.00, 2.00]}
  - {radius: 0.45, position: [5.00, 2.80]}
  - {radius: 0.45, position: [5.00, 3.60]}
  - {radius: 0.45, position: [5.00, 4.40]}
  - {radius: 0.45, position: [5.00, 5.20]}
  - {radius: 0.45, position: [5.00, 6.00]}
  - {radius: 0.45, position: [5.00, 6.80]}
  - {radius: 0.45, position: [5.00, 9.20]}
  - {radius: 0.45, position: [5.00, 10.00]}
  - radius: 0.4
    name: door
    motion: {kind: sinusoid, center: [5.0, 8.0], amplitude: [0.0, 1.3], omega: [0.0, 0.5]}
