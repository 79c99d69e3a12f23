controller: pid
description: >
  Gains for a companion flying on PX4's EKF2 output (LOCAL_POSITION_NED: GPS fused at its
  time, predicted to now, no delay left to compensate; scenario estimator position_delay_s 0,
  velocity_aided false), tuned with `offboard tune --robust` on px4-sih-lissajous's draws
  (PX4's SIH quadrotor; the attitude target flown by PX4's attitude loop or by the controller's
  own, drawn), as its origin says. For `fly` on a real PX4: --controller ekf2/NAME. The
  shipped configs/controllers/NAME.yaml are tuned for the paper's raw, late GPS.
origin: 'offboard tune --robust: cma (seed 1), population 16 x 30 iterations, cvar 0.25 of the tracking
  cost over 16 draws of px4-sih-lissajous (draw seed 1; arm_length_m, drag_scale, gps_delay_s, gust_max_m_s,
  inertia_scale, link_latency_s, mass_scale, motor_time_constant_s, start_yaw_error_rad, gps_rate_hz,
  attitude loop (autopilot/controller); 3 trajectories), 10 s flights, tuning seeds [101], 0.05 per degree
  of attitude phase margin short of 30, from configs/controllers/nominal/pid.yaml; risk 69.44 -> 2.226;
  of the best at iterations [0, 8, 15, 22, 30] (tuning draws'' risk 69.44, 2.726, 2.35, 2.326, 2.226),
  judged on 16 validation draws (38.39, 3.044, 2.489, 2.674, 2.396), iteration 30''s: mean risk 2.311;
  attitude phase margin 54.7 deg over the ranges'' plants'
reference_feedforward: true
position:
  x:
    kp_pos: 0.47759
    kp_vel: 6.5226
    ki_vel: 4.679
    kd_vel: 0.056982
  y:
    kp_pos: 0.47759
    kp_vel: 6.5226
    ki_vel: 4.679
    kd_vel: 0.056982
  z:
    kp_pos: 5.8191
    kp_vel: 5.8354
    ki_vel: 2.2183
    kd_vel: 0.18683
attitude:
  roll:
    kp_att: 8.626
    kp_rate: 34.863
    ki_rate: 0.68142
    kd_rate: 2.2575
  pitch:
    kp_att: 8.626
    kp_rate: 34.863
    ki_rate: 0.68142
    kd_rate: 2.2575
  yaw:
    kp_att: 0.72117
    kp_rate: 2.2876
    ki_rate: 0.0035088
    kd_rate: 0.00036457
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
