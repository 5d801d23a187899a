name: u_trap
description: "Issue 10: a U-shaped cup of discs open towards the start, on the start-goal line; the reactive controller flies into it and stalls, the planner goes round"
start: [1.0, 5.0]
goal: [9.0, 5.0]
duration: 40.0
planner: {kind: grid_astar}
obstacles:
  - {radius: 0.3, position: [6.00, 3.40]}
  - {radius: 0.3, position: [6.00, 3.80]}
  - {radius: 0.3, position: [6.00, 4.20]}
  - {radius: 0.3, position: [6.00, 4.60]}
  - {radius: 0.3, position: [6.00, 5.00]}
  - {radius: 0.3, position: [6.00, 5.40]}
  - {radius: 0.3, position: [6.00, 5.80]}
  - {radius: 0.3, position: [6.00, 6.20]}
  - {radius: 0.3, position: [6.00, 6.60]}
  - {radius: 0.3, position: [5.60, 3.40]}
  - {radius: 0.3, position: [5.20, 3.40]}
  - {radius: 0.3, position: [4.80, 3.40]}
  - {radius: 0.3, position: [4.40, 3.40]}
  - {radius: 0.3, position: [5.60, 6.60]}
  - {radius: 0.3, position: [5.20, 6.60]}
  - {radius: 0.3, position: [4.80, 6.60]}
  - {radius: 0.3, position: [4.40, 6.60]}
