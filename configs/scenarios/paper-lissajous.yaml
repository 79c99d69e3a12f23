description: >
  The paper's flight test (Section 5.2, Table 3): Lissajous [sin 0.5t, sin 0.25t, 9.5] m for
  20 s in gusts up to 3.5 m/s, GPS at 50 Hz with noise and delay.
duration_s: 20
trajectory:
  type: lissajous
  center_m: [0.0, 0.0, 9.5]
  amplitude_m: [1.0, 1.0, 0.0]
  omega_rad_s: [0.5, 0.25, 0.0]
  phase_rad: [0.0, 0.0, 0.0]
  yaw_rad: 0.0
environment:
  wind: {mean_m_s: [0, 0, 0], gust_max_m_s: 3.5, turbulence: dryden, seed: 1}
  gps: {rate_hz: 50, noise_std_m: 0.02, delay_s: 0.1}
  imu: {accel_noise_std_m_s2: 0.5}   # HIGHRES_IMU after PX4's 30 Hz low-pass on a 450 frame: an assumption, no X450 log here
vehicle: x450
plant_overrides: {}
tuning:            # `offboard tune --robust`: the tracking cost's risk over draws of what a real X450 may differ in
  seeds: [101]               # every candidate flies each draw on each seed
  robust:
    draws: 24                # draw 0 is this scenario; 23 more from the ranges (8 fitted the draws)
    validation_draws: 24     # early stopping: the best so far at 5 checkpoints judged on 24 draws more
    checkpoints: 5
    seed: 1                  # the draws' own seed: the same draws for every controller
    risk: cvar               # per trajectory the mean of its worst quarter (2 of 8), averaged
    cvar_share: 0.25
    duration_s: 10           # half the Lissajous per flight
    gps_rate_hz: [10, 20, 50]
    # the attitude target flown by the controller's own attitude law (`fly --setpoint torque`)
    # or by the autopilot's (`attitude`, the default; its MC_ROLL_P/MC_PITCH_P drawn below)
    attitude_loops: [controller, autopilot]
    ranges:
      gps_delay_s: [0.05, 0.3]
      delay_error_s: [-0.02, 0.02]        # the delay the companion is told is off by this
      autopilot_attitude_p: [4.0, 16.0]   # PX4's default MC_ROLL_P to the nominal tune's (x450: 6.5)
      start_yaw_error_rad: [-0.5, 0.5]    # the heading it starts at less the reference's: the yaw loop must turn it
      mass_scale: [0.7, 1.3]
      inertia_scale: [0.8, 1.3]
      motor_time_constant_s: [0.02, 0.06]
      gust_max_m_s: [0.0, 7.0]
      arm_length_m: [0.225, 0.63]         # a real 450 frame's arms to the paper's L (its erratum)
      link_latency_s: [0.0, 0.03]         # each way, companion to autopilot
    phase_margin_deg: 30     # the attitude loop's, in every plant of the ranges (arms, inertia, motors); 0.05 per degree short
    corners:                 # fixed draws, each flown on every trajectory: where random draws seldom go
      - {mass_scale: 1.3, inertia_scale: 1.3, arm_length_m: 0.225, motor_time_constant_s: 0.06}  # weakest, slowest
      - {mass_scale: 0.7, inertia_scale: 0.8, arm_length_m: 0.63, motor_time_constant_s: 0.06}   # strongest, slowest
    trajectories:            # flown in turn with the Lissajous, which alone asks for no manoeuvre:
      # a figure eight beyond the tilt limit (y up to 7.9 m/s^2 of 6.6) and a circle at 4.9 m/s^2
      - {type: figure8, center_m: [0.0, 0.0, 9.5], amplitude_m: [3.0, 1.5, 0.5], omega_rad_s: [1.15, 0.0, 0.6]}
      - {type: circle, center_m: [0.0, 0.0, 9.5], amplitude_m: [2.5, 0.0, 0.0], omega_rad_s: [1.4, 0.0, 0.0]}
