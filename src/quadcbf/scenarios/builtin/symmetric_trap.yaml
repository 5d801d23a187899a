name: symmetric_trap
description: "Issue 10: a wide wall mirror-symmetric about the (vertical) start-goal line; nothing breaks the symmetry, so the reactive controller stops dead below it"
start: [5.0, 1.5]
goal: [5.0, 8.5]
duration: 40.0
planner: {kind: grid_astar}
obstacles:
  - {radius: 0.3, position: [3.20, 5.00]}
  - {radius: 0.3, position: [3.60, 5.00]}
  - {radius: 0.3, position: [4.00, 5.00]}
  - {radius: 0.3, position: [4.40, 5.00]}
  - {radius: 0.3, position: [4.80, 5.00]}
  - {radius: 0.3, position: [5.20, 5.00]}
  - {radius: 0.3, position: [5.60, 5.00]}
  - {radius: 0.3, position: [6.00, 5.00]}
  - {radius: 0.3, position: [6.40, 5.00]}
  - {radius: 0.3, position: [6.80, 5.00]}
