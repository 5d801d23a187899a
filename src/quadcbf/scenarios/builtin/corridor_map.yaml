name: corridor_map
description: "Issue 13: a corridor from an occupancy PNG (corridor.png, 0.1 m/pixel)"
start: [1.0, 1.0]
goal: [9.0, 9.0]
duration: 20.0
map: {image: corridor.png, resolution: 0.1}
