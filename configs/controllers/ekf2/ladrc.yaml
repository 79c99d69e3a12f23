controller: ladrc
description: >
  Gains for a companion flying on PX4's EKF2 output (LOCAL_POSITION_NED: GPS fused at its
  time, predicted to now, no delay left to compensate; scenario estimator position_delay_s 0,
  velocity_aided false), tuned with `offboard tune --robust` on px4-sih-lissajous's draws
  (PX4's SIH quadrotor; the attitude target flown by PX4's attitude loop or by the controller's
  own, drawn), as its origin says. For `fly` on a real PX4: --controller ekf2/NAME. The
  shipped configs/controllers/NAME.yaml are tuned for the paper's raw, late GPS.
origin: 'offboard tune --robust: cma (seed 1), population 16 x 30 iterations, cvar 0.25 of the tracking
  cost over 16 draws of px4-sih-lissajous (draw seed 1; arm_length_m, gps_delay_s, gust_max_m_s, inertia_scale,
  link_latency_s, mass_scale, motor_time_constant_s, start_yaw_error_rad, gps_rate_hz, attitude loop (autopilot/controller);
  3 trajectories), 10 s flights, tuning seeds [101], 0.05 per degree of attitude phase margin short of
  30, from configs/controllers/nominal/ladrc.yaml; risk 4.449 -> 2.533; of the best at iterations [0,
  8, 22, 30] (tuning draws'' risk 4.449, 3.059, 2.727, 2.533), judged on 16 validation draws (4.116, 3.018,
  2.634, 2.58), iteration 30''s: mean risk 2.557; attitude phase margin 29.8 deg over the ranges'' plants'
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 4.9635
    omega_c_rad_s: 1.675
    b0: 1.0
  y:
    omega_o_rad_s: 4.9635
    omega_c_rad_s: 1.675
    b0: 1.0
  z:
    omega_o_rad_s: 5.3494
    omega_c_rad_s: 5.2231
    b0: 1.0
attitude:
  roll:
    omega_o_rad_s: 2.0909
    omega_c_rad_s: 44.018
    b0: 1.0
  pitch:
    omega_o_rad_s: 2.0909
    omega_c_rad_s: 44.018
    b0: 1.0
  yaw:
    omega_o_rad_s: 1.2966
    omega_c_rad_s: 32.365
    b0: 1.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
