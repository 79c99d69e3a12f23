controller: ladrc-cism
description: >
  Gains for a companion flying on PX4's EKF2 output (LOCAL_POSITION_NED: GPS fused at its
  time, predicted to now, no delay left to compensate; scenario estimator position_delay_s 0,
  velocity_aided false), tuned with `offboard tune --robust` on px4-sih-lissajous's draws
  (PX4's SIH quadrotor; the attitude target flown by PX4's attitude loop or by the controller's
  own, drawn), as its origin says. For `fly` on a real PX4: --controller ekf2/NAME. The
  shipped configs/controllers/NAME.yaml are tuned for the paper's raw, late GPS.
  disturbance_bound_rad_s2: as configs/controllers/ladrc-cism.yaml states it (eq. 39).
origin: 'offboard tune --robust: cma (seed 1), population 16 x 30 iterations, cvar 0.25 of the tracking
  cost over 16 draws of px4-sih-lissajous (draw seed 1; arm_length_m, drag_scale, gps_delay_s, gust_max_m_s,
  inertia_scale, link_latency_s, mass_scale, motor_time_constant_s, start_yaw_error_rad, gps_rate_hz,
  attitude loop (autopilot/controller); 3 trajectories), 10 s flights, tuning seeds [101], 0.05 per degree
  of attitude phase margin short of 30, from configs/controllers/nominal/ladrc-cism.yaml; risk 86.58 ->
  2.847; of the best at iterations [0, 8, 15, 22, 30] (tuning draws'' risk 86.58, 3.145, 2.923, 2.868,
  2.847), judged on 16 validation draws (86.05, 3.152, 3.036, 2.981, 2.992), iteration 30''s: mean risk
  2.92; attitude phase margin 28.0 deg over the ranges'' plants'
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 9.3591
    omega_c_rad_s: 1.2642
    b0: 1.0
  y:
    omega_o_rad_s: 9.3591
    omega_c_rad_s: 1.2642
    b0: 1.0
  z:
    omega_o_rad_s: 33.024
    omega_c_rad_s: 2.1598
    b0: 1.0
attitude:
  roll:
    k0: 2.1031
    k1: 6.3529
    k: 119.42
    mu: 39.991
    disturbance_bound_rad_s2: 75.0
  pitch:
    k0: 2.1031
    k1: 6.3529
    k: 119.42
    mu: 39.991
    disturbance_bound_rad_s2: 75.0
  yaw:
    k0: 1.6297
    k1: 1.4508
    k: 7.7585
    mu: 33.678
    disturbance_bound_rad_s2: 6.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
