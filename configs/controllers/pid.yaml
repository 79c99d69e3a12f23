controller: pid
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 30 draws of paper-lissajous (draw seed 1; arm_length_m, autopilot_attitude_p, delay_error_s,
  gps_delay_s, gust_max_m_s, inertia_scale, link_latency_s, mass_scale, motor_time_constant_s, start_yaw_error_rad,
  gps_rate_hz, attitude loop (controller/autopilot); 3 trajectories; 2 corners), 10 s flights, tuning
  seeds [101], 0.05 per degree of attitude phase margin short of 30, from configs/controllers/nominal/pid.yaml;
  risk 26.07 -> 1.622; of the best at iterations [0, 10, 20, 30, 40] (tuning draws'' risk 26.07, 2.079,
  1.769, 1.69, 1.622), judged on 24 validation draws (4.808, 2.487, 2.193, 2.095, 2.03), iteration 40''s:
  mean risk 1.826; attitude phase margin 30.5 deg over the ranges'' plants'
reference_feedforward: true
position:
  x:
    kp_pos: 0.61207
    kp_vel: 2.961
    ki_vel: 0.27828
    kd_vel: 0.11566
  y:
    kp_pos: 0.61207
    kp_vel: 2.961
    ki_vel: 0.27828
    kd_vel: 0.11566
  z:
    kp_pos: 2.4879
    kp_vel: 7.3707
    ki_vel: 3.6843
    kd_vel: 0.020712
attitude:
  roll:
    kp_att: 10.281
    kp_rate: 94.951
    ki_rate: 2.9856
    kd_rate: 2.0178
  pitch:
    kp_att: 10.281
    kp_rate: 94.951
    ki_rate: 2.9856
    kd_rate: 2.0178
  yaw:
    kp_att: 0.81357
    kp_rate: 8.5527
    ki_rate: 0.050048
    kd_rate: 0.0024617
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
