description: >
  Hold a hover at 9.5 m for 20 s in a 2 m/s mean wind with gusts up to 3.5 m/s:
  pure disturbance rejection.
duration_s: 20
trajectory:
  type: hover
  center_m: [0.0, 0.0, 9.5]
  yaw_rad: 0.0
environment:
  wind: {mean_m_s: [2.0, 0.0, 0.0], gust_max_m_s: 3.5, turbulence: dryden, seed: 1, gust_rate_hz: 0.3}
  gps: {rate_hz: 50, noise_std_m: 0.02, delay_s: 0.1}
  imu: {accel_noise_std_m_s2: 0.5}   # HIGHRES_IMU after PX4's 30 Hz low-pass on a 450 frame: an assumption, no X450 log here
vehicle: x450
plant_overrides: {}
