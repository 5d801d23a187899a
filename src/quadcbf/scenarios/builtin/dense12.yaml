name: dense12
description: "Paper Fig. 7 (right): twelve densely packed static obstacles"
start: [1.0, 1.0]
goal: [9.0, 9.0]
duration: 35.0
obstacles:
  - {radius: 0.5, position: [2.2, 3.2]}
  - {radius: 0.5, position: [3.4, 1.8]}
  - {radius: 0.5, position: [3.6, 4.2]}
  - {radius: 0.5, position: [4.9, 3.0]}
  - {radius: 0.5, position: [2.6, 5.6]}
  - {radius: 0.5, position: [5.2, 5.4]}
  - {radius: 0.5, position: [6.4, 3.8]}
  - {radius: 0.5, position: [4.2, 6.9]}
  - {radius: 0.5, position: [6.6, 6.6]}
  - {radius: 0.5, position: [7.8, 5.2]}
  - {radius: 0.5, position: [5.8, 8.2]}
  - {radius: 0.5, position: [7.9, 7.8]}
