description: >
  Section 5.1's attitude steps (Fig. 5): roll, pitch and yaw references step to
  [60, -60, 30] deg at t = 1 s from hover, the attitude loop flown alone with the collective
  thrust held at the model's hover thrust (the vehicle sinks: `sim` has no ground), for 5 s.
  `offboard sim` flies it and `offboard report --plot` draws the responses; `fly` refuses
  it (a mission needs a position reference).
duration_s: 5
trajectory:
  type: hover
  center_m: [0.0, 0.0, 5.0]
  step_time_s: 1.0
  attitude_step_rad: [1.0472, -1.0472, 0.5236]
  yaw_rad: 0.0
environment:
  wind: {mean_m_s: [0, 0, 0], gust_max_m_s: 0.0, turbulence: none, seed: 1}
  gps: {rate_hz: 50, noise_std_m: 0.02, delay_s: 0.1}
  imu: {accel_noise_std_m_s2: 0.5}   # HIGHRES_IMU after PX4's 30 Hz low-pass on a 450 frame: an assumption, no X450 log here
vehicle: x450
plant_overrides: {}
