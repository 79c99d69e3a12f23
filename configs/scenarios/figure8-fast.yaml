description: >
  A fast figure eight (3 m by 1.5 m, 1.2 rad/s, up to 3.6 m/s and 4.3 m/s^2) in gusts up
  to 2 m/s: tilt and thrust limits come into play.
duration_s: 20
trajectory:
  type: figure8
  center_m: [0.0, 0.0, 9.5]
  amplitude_m: [3.0, 1.5, 0.0]
  omega_rad_s: [1.2, 0.0, 0.0]
  yaw_rad: 0.0
environment:
  wind: {mean_m_s: [0, 0, 0], gust_max_m_s: 2.0, turbulence: dryden, seed: 1}
  gps: {rate_hz: 50, noise_std_m: 0.02, delay_s: 0.1}
  imu: {accel_noise_std_m_s2: 0.5}   # HIGHRES_IMU after PX4's 30 Hz low-pass on a 450 frame: an assumption, no X450 log here
vehicle: x450
plant_overrides: {}
