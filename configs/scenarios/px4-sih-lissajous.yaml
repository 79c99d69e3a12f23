description: >
  The paper's Lissajous [sin 0.5t, sin 0.25t] m (amplitude 1 m) for 20 s at 5 m, on PX4's SIH
  quadrotor (vehicle px4-sih-quadx), in the environment real PX4 SITL with SIH has: no wind
  and no disturbance (SIH models none), and the position the companion gets from PX4:
  LOCAL_POSITION_NED is EKF2's output (SIH's GPS at 8 Hz with 0.2 m / 0.5 m white noise,
  fused with SIH's IMU), already predicted to now. The gps and imu entries describe that
  output as the emulator should send it (see environment below); flown against real PX4
  they are PX4's own and these values are not used.
duration_s: 20
trajectory:
  type: lissajous
  center_m: [0.0, 0.0, 5.0]
  amplitude_m: [1.0, 1.0, 0.0]
  omega_rad_s: [0.5, 0.25, 0.0]
  phase_rad: [0.0, 0.0, 0.0]
  yaw_rad: 0.0
environment:
  wind: {mean_m_s: [0, 0, 0], gust_max_m_s: 0.0, turbulence: none, seed: 1}
  # What the companion gets from PX4 SITL with SIH, measured on its own ULog (2026-12-15,
  # EKF2's vehicle_local_position against SIH's vehicle_local_position_groundtruth over the
  # track of `fly --setpoint rates`): LOCAL_POSITION_NED requested at 50 Hz of EKF2's 125 Hz,
  # its sample-to-sample (white) error 0.6-1.7 mm in position and 3-10 mm/s in velocity, no
  # delay. Its slow error is not white and not modelled here: EKF2 was off SIH's truth by
  # 0.05-0.22 m (std) and up to 0.8 m in x and 0.5 m in height, its velocity by up to 0.8 m/s.
  # The companion tracks the estimate, so that error is in the true track, not the measured.
  gps: {rate_hz: 50, noise_std_m: 0.002, delay_s: 0.0, velocity_noise_std_m_s: 0.01}
  # SIH's IMU runs at 250 Hz; EKF2's attitude at 250 Hz with a white part of 0.1-0.3 mrad
  # (its slow error 5-18 mrad std), the filtered gyro (vehicle_angular_velocity) 0.018-0.082
  # rad/s from SIH's truth (SIH adds 0.14, 0.07, 0.03 rad/s of gyro noise when armed).
  imu: {rate_hz: 250, attitude_noise_std_rad: 0.0003, gyro_noise_std_rad_s: 0.05}
vehicle: px4-sih-quadx
plant_overrides: {}
estimator: {position_delay_s: 0.0}   # PX4's LOCAL_POSITION_NED is EKF2's output, predicted to now
