name: sensing
description: >-
  Issue 9: sensing and plant mismatch one axis at a time on seeded dynamic15 fields and on
  crossing: position/velocity noise, obstacle-detection noise at 30 Hz, sensing latency,
  motor lag, mass error, and the combined setting (2 cm, 5 cm/s, 5 cm at 30 Hz, 20 + 10 ms,
  30 ms motors, +20 % mass) with and without the bias estimate and the robust margin, and
  with all three robust settings (bias estimate, robust margin, rotor model: combined_robust).
  Python engine (sensed flights), about 5 s a flight.
trials: 20
seed: 9000
set: {planner.kind: none}  # perfect sensing too: the reactive controller under test
families:
  - name: dynamic15
    scenario: dynamic15
  - name: crossing
    scenario: crossing
settings:
  - name: perfect
  - name: noise_1cm
    set: {sensing.position_noise_m: 0.01, sensing.velocity_noise_mps: 0.02}
  - name: noise_2cm
    set: {sensing.position_noise_m: 0.02, sensing.velocity_noise_mps: 0.05}
  - name: obstacle_noise_5cm_30hz
    set: {sensing.obstacle_position_noise_m: 0.05, sensing.obstacle_rate_hz: 30.0}
  - name: latency_20ms
    set: {sensing.position_noise_m: 0.01, sensing.velocity_noise_mps: 0.02, sensing.latency_s: 0.02}
  - name: latency_50ms
    set: {sensing.position_noise_m: 0.01, sensing.velocity_noise_mps: 0.02, sensing.latency_s: 0.04, sensing.actuation_latency_s: 0.01}
  - name: motor_lag_30ms
    set: {plant.motor_time_constant_s: 0.03}
  - name: mass_plus_20
    set: {plant.mass_error: 0.2}
  - name: mass_plus_20_bias
    set: {plant.mass_error: 0.2, sensing.estimate_disturbance: true}
  - name: combined
    set: {sensing.position_noise_m: 0.02, sensing.velocity_noise_mps: 0.05, sensing.obstacle_position_noise_m: 0.05, sensing.obstacle_rate_hz: 30.0, sensing.latency_s: 0.02, sensing.actuation_latency_s: 0.01, plant.motor_time_constant_s: 0.03, plant.mass_error: 0.2}
  - name: combined_bias
    set: {sensing.position_noise_m: 0.02, sensing.velocity_noise_mps: 0.05, sensing.obstacle_position_noise_m: 0.05, sensing.obstacle_rate_hz: 30.0, sensing.latency_s: 0.02, sensing.actuation_latency_s: 0.01, plant.motor_time_constant_s: 0.03, plant.mass_error: 0.2, sensing.estimate_disturbance: true}
  - name: combined_bias_margin
    set: {sensing.position_noise_m: 0.02, sensing.velocity_noise_mps: 0.05, sensing.obstacle_position_noise_m: 0.05, sensing.obstacle_rate_hz: 30.0, sensing.latency_s: 0.02, sensing.actuation_latency_s: 0.01, plant.motor_time_constant_s: 0.03, plant.mass_error: 0.2, sensing.estimate_disturbance: true, sensing.robust_margin_sigma: 2.0, sensing.robust_margin_horizon_s: 0.1}
  - name: latency_30ms_motor_lag_30ms
    set: {sensing.position_noise_m: 0.01, sensing.velocity_noise_mps: 0.02, plant.motor_time_constant_s: 0.03, sensing.latency_s: 0.02, sensing.actuation_latency_s: 0.01}
  - name: latency_30ms_motor_lag_30ms_rotor_model
    set: {sensing.position_noise_m: 0.01, sensing.velocity_noise_mps: 0.02, plant.motor_time_constant_s: 0.03, sensing.latency_s: 0.02, sensing.actuation_latency_s: 0.01, sensing.model_motor_time_constant_s: 0.03}
  - name: combined_robust
    set: {sensing.position_noise_m: 0.02, sensing.velocity_noise_mps: 0.05, sensing.obstacle_position_noise_m: 0.05, sensing.obstacle_rate_hz: 30.0, sensing.latency_s: 0.02, sensing.actuation_latency_s: 0.01, plant.motor_time_constant_s: 0.03, plant.mass_error: 0.2, sensing.estimate_disturbance: true, sensing.robust_margin_sigma: 2.0, sensing.robust_margin_horizon_s: 0.1, sensing.model_motor_time_constant_s: 0.03}
