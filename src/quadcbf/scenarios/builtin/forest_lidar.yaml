name: forest_lidar
description: "Issue 13: 37 m across the forest's 2000 static trees seen only through a 270° lidar (360 beams, 8 m, 20 Hz, 1 cm noise); each hit is a 5.5 cm disc to the controller"
arena: {y_min: -40.0, y_max: 50.0, z_min: -40.0, z_max: 50.0}
start: [1.0, 1.0]
goal: [-20.0, 30.0]
duration: 90.0
seed: 13
random_obstacles: {kind: sparse, count: 2000, radius: [0.1, 0.25], clearance: 0.6, spacing: 0.4}
sensor:
  kind: lidar
  fov_rad: 4.71238898038469
  beams: 360
  max_range_m: 8.0
  rate_hz: 20.0
  range_noise_m: 0.01
  point_radius_m: 0.055
  heading: velocity
