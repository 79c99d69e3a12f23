description: >
  Calm-air twin of paper-lissajous.
  The paper's flight test (Section 5.2, Table 3): Lissajous [sin 0.5t, sin 0.25t, 9.5] m for
  20 s in calm air (no wind), GPS at 50 Hz with noise and delay.
duration_s: 20
trajectory:
  type: lissajous
  center_m: [0.0, 0.0, 9.5]
  amplitude_m: [1.0, 1.0, 0.0]
  omega_rad_s: [0.5, 0.25, 0.0]
  phase_rad: [0.0, 0.0, 0.0]
  yaw_rad: 0.0
environment:
  wind: {mean_m_s: [0, 0, 0], gust_max_m_s: 0.0, turbulence: none, seed: 1}
  gps: {rate_hz: 50, noise_std_m: 0.02, delay_s: 0.1}
  imu: {accel_noise_std_m_s2: 0.5}   # HIGHRES_IMU after PX4's 30 Hz low-pass on a 450 frame: an assumption, no X450 log here
vehicle: x450
plant_overrides: {}
