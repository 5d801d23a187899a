name: dense6
description: "Paper Fig. 7 (left): six densely packed static obstacles"
start: [1.0, 1.5]
goal: [9.0, 8.5]
duration: 30.0
obstacles:
  - {radius: 0.6, position: [2.6, 3.4]}
  - {radius: 0.6, position: [4.0, 2.4]}
  - {radius: 0.6, position: [4.4, 4.9]}
  - {radius: 0.6, position: [6.0, 4.0]}
  - {radius: 0.6, position: [6.1, 6.6]}
  - {radius: 0.6, position: [7.6, 5.6]}
