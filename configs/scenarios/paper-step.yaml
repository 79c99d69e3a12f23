description: >
  Section 5.1's position step: [x, y, z] up by [10, 10, 10] m at t = 1 s from hover at
  5 m, as the paper's tuning runs (with its random lumped disturbance on the position
  channels), GPS at 50 Hz with noise and delay.
duration_s: 10
trajectory:
  type: step
  center_m: [0.0, 0.0, 5.0]
  amplitude_m: [10.0, 10.0, 10.0]
  step_time_s: 1.0
  yaw_rad: 0.0
environment:
  wind: {mean_m_s: [0, 0, 0], gust_max_m_s: 0.0, turbulence: none, seed: 1}
  gps: {rate_hz: 50, noise_std_m: 0.02, delay_s: 0.1}
  imu: {accel_noise_std_m_s2: 0.5}   # HIGHRES_IMU after PX4's 30 Hz low-pass on a 450 frame: an assumption, no X450 log here
  lumped_disturbance: {accel_std_m_s2: 0.3, corr_time_s: 0.5}
vehicle: x450
plant_overrides: {}
tuning:            # `offboard tune`: eq. (45) on 5 s step responses at the plant's 1 ms, as Section 5.1
  duration_s: 5.0
  settle_band: 0.05          # settled: within 5% of the step
  seeds: [101]               # every candidate flies each seed (its noise, disturbance)
  attitude:                  # first stage: the attitude loop alone, collective at hover
    step_rad: [1.0472, -1.0472, 0.5236]    # [60, -60, 30] deg, the paper's
    weights: {itae: 1.0, effort: 0.01, settling_time: 0.5, overshoot: 2.0}
  position:                  # second stage: the trajectory's step, with the tuned attitude loop
    weights: {itae: 1.0, effort: 0.001, settling_time: 0.5, overshoot: 2.0}
