controller: pid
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
  30, from configs/controllers/nominal/pid.yaml; risk 69.58 -> 2.237; of the best at iterations [0, 8,
  15, 22, 30] (tuning draws'' risk 69.58, 2.348, 2.335, 2.269, 2.237), judged on 16 validation draws (53.32,
  2.437, 2.225, 2.204, 2.208), iteration 30''s: mean risk 2.222; attitude phase margin 34.2 deg over the
  ranges'' plants'
reference_feedforward: true
position:
  x:
    kp_pos: 0.87186
    kp_vel: 4.0528
    ki_vel: 0.55068
    kd_vel: 0.052605
  y:
    kp_pos: 0.87186
    kp_vel: 4.0528
    ki_vel: 0.55068
    kd_vel: 0.052605
  z:
    kp_pos: 0.75642
    kp_vel: 5.2684
    ki_vel: 13.628
    kd_vel: 0.0053729
attitude:
  roll:
    kp_att: 6.9307
    kp_rate: 52.804
    ki_rate: 3.0122
    kd_rate: 1.2636
  pitch:
    kp_att: 6.9307
    kp_rate: 52.804
    ki_rate: 3.0122
    kd_rate: 1.2636
  yaw:
    kp_att: 1.5786
    kp_rate: 3.6532
    ki_rate: 0.37775
    kd_rate: 0.0028022
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
