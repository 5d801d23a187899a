name: tuned
description: "Paper Fig. 6: the tuned intermediate CBF (alpha, beta) = (3, 4) on the four-obstacle field; its CLF and CBF curves"
start: [1.0, 1.0]
goal: [9.0, 9.0]
duration: 30.0
obstacles:
  - {radius: 0.7, position: [2.8, 3.3]}
  - {radius: 0.6, position: [4.9, 4.4]}
  - {radius: 0.7, position: [5.6, 7.0]}
  - {radius: 0.6, position: [7.6, 7.2]}
controller:
  position:
    cbf: {alpha: 3.0, beta: 4.0}
