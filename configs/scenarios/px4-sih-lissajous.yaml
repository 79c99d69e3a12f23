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
  # The Lissajous sets off at 0.5 m/s in x from the hover at its first point. The controllers
  # (and PX4's own, in `fly --setpoint position`) are given a reference that leaves that point
  # at rest and catches the Lissajous up at most this hard: PX4's MPC_ACC_HOR default, its
  # acceleration for autonomous flight. The error is still scored against the Lissajous
  # itself from the start of track (offboard.trajectory; 0 or absent: the paper's step start).
  entry_accel_m_s2: 3.0
environment:
  wind: {mean_m_s: [0, 0, 0], gust_max_m_s: 0.0, turbulence: none, seed: 1}
  # SIH's own sensors fused as EKF2 does (docs/px4-sitl.md). SIH's GPS as PX4 simulates it
  # (src/modules/simulation/sensor_gps_sim/SensorGpsSim.cpp): 8 Hz (ScheduleOnInterval 125 ms),
  # white noise 0.2 m horizontal (0.5 m vertical: the schema has one value; EKF2 takes its
  # height from SIH's baro, quieter, which this does not model), velocity 0.06 / 0.077 / 0.158
  # m/s (N / E / D; 0.1 here), no delay (the sihsim_quadx airframe sets EKF2_GPS_DELAY 0);
  # accel_noise_std_m_s2: SIH's accelerometer noise when armed, 0.5 / 1.7 / 1.4 m/s^2 (x / y / z
  # body, sih.cpp), rms 1.3; the time constants are this emulator's choice, not EKF2's: fitted
  # to real PX4 SIH's flights (2026-12-15, docs/px4-sitl.md: 2 s predicts ladrc-cism's x / y /
  # z e_mse in `attitude` within 10% + 0.01 m, where 0.5 s and 1 s left y 150% and 40% over).
  # With PX4's own loops onboard (PX4's defaults) the emulator flies it.
  # The white setting it replaces (the white part of EKF2's output as measured on PX4's ULog,
  # 2026-12-15: LOCAL_POSITION_NED at 50 Hz, 0.6-1.7 mm in position and 3-10 mm/s in velocity,
  # no delay; EKF2's slow error, 0.05-0.22 m std and up to 0.8 m, is in neither):
  #   gps: {rate_hz: 50, noise_std_m: 0.002, delay_s: 0.0, velocity_noise_std_m_s: 0.01}
  #   position_estimate: {type: gps}
  gps: {rate_hz: 8, noise_std_m: 0.2, delay_s: 0.0, velocity_noise_std_m_s: 0.1}
  position_estimate: {type: ekf, rate_hz: 50, position_time_constant_s: 2.0,
                      velocity_time_constant_s: 2.0, accel_noise_std_m_s2: 1.3}
  # SIH's IMU runs at 250 Hz; EKF2's attitude at 250 Hz with a white part of 0.1-0.3 mrad
  # (its slow error below), the filtered gyro (vehicle_angular_velocity) 0.018-0.082
  # rad/s from SIH's truth (SIH adds 0.14, 0.07, 0.03 rad/s of gyro noise when armed).
  # EKF2's roll and pitch on SIH are off the truth slowly as well (SIH's body-y accelerometer is
  # the noisiest, so roll most): over 52 real flights (vehicle_attitude against
  # vehicle_attitude_groundtruth in their ULogs, above 2 m, 2026-12-15/21) 10.5-20.3 / 4.4-12.2
  # mrad std about each flight's mean, medians 15.1 / 6.8, correlation times (to 1/e) 1.7-3.9 /
  # 1.4-7.6 s, medians 2.5 / 2.7 (each flight's mean, up to 22 / 25 mrad, is not modelled).
  # PX4's attitude loop flies that attitude, and EKF2 integrates its accelerometer with it,
  # which is why its velocity wanders (north 0.14-0.36 m/s rms, east 0.07-0.22).
  imu: {rate_hz: 250, attitude_noise_std_rad: 0.0003, gyro_noise_std_rad_s: 0.05,
        tilt_error_std_rad: [0.015, 0.007], tilt_error_time_s: 2.5}
vehicle: px4-sih-quadx
plant_overrides: {}
# PX4's LOCAL_POSITION_NED is EKF2's output, predicted to now (no delay to compensate), and
# EKF2's velocity on SIH is off the truth by 0.14-0.25 m/s rms, slowly: a LESO correcting with
# it tracked it (real PX4 SIH, ladrc-cism in attitude, 2026-12-15: x / y e_mse 0.22-0.23 /
# 0.21-0.37 m velocity-aided, 0.080 / 0.051 m on the position alone)
# SIH's drag is its SIH_KDV, known exactly: the controllers cancel it (a disturbance that moves
# with the velocity, which their observers otherwise lag: x e_mse 0.083 -> 0.057 m in `sim`)
estimator: {position_delay_s: 0.0, velocity_aided: false, drag_known: true}
# `sim` flies the position loop's attitude target with PX4's attitude and rate loops at this
# vehicle's parameters (PX4's defaults), as `fly --setpoint attitude` has real PX4 do
attitude_loop: autopilot
# `offboard tune --robust` for a companion flying on PX4's EKF2 output (configs/controllers/ekf2/):
# what a PX4 quadrotor may differ in from this model, with the position as PX4 publishes it
tuning:
  seeds: [101]
  robust:
    draws: 16                # draw 0 is this scenario
    validation_draws: 16
    checkpoints: 5
    seed: 1
    risk: cvar
    cvar_share: 0.25
    duration_s: 10
    gps_rate_hz: [5, 8, 10]  # the GPS EKF2 fuses (its output stays at 50 Hz)
    # PX4's attitude loop flies `fly --setpoint attitude` (the default); the controller's own
    # flies `torque` and, through PX4's rate loop, `rates`
    attitude_loops: [autopilot, controller]
    ranges:
      gps_delay_s: [0.0, 0.2]             # fused at its time by the estimate: nothing for the companion to predict
      mass_scale: [0.7, 1.3]
      inertia_scale: [0.8, 1.3]
      motor_time_constant_s: [0.03, 0.08]
      gust_max_m_s: [0.0, 5.0]            # SIH has none; a real aircraft flies in wind
      arm_length_m: [0.2, 0.35]           # SIH's 0.28 m (its 0.2 m lever), a 450 frame's 0.225 m
      drag_scale: [0.5, 1.5]              # SIH's drag is known exactly; a real airframe's is not
      link_latency_s: [0.0, 0.03]         # each way, companion to autopilot
      start_yaw_error_rad: [-0.5, 0.5]    # the heading it starts at less the reference's: the yaw loop must turn it
    phase_margin_deg: 30
    trajectories:            # as paper-lissajous's: a figure eight past the tilt limit and a circle
      - {type: figure8, center_m: [0.0, 0.0, 9.5], amplitude_m: [3.0, 1.5, 0.5], omega_rad_s: [1.15, 0.0, 0.6]}
      - {type: circle, center_m: [0.0, 0.0, 9.5], amplitude_m: [2.5, 0.0, 0.0], omega_rad_s: [1.4, 0.0, 0.0]}
