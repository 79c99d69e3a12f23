controller: pid
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 30 draws of paper-lissajous (draw seed 1; arm_length_m, delay_error_s, gps_delay_s, gust_max_m_s,
  inertia_scale, link_latency_s, mass_scale, motor_time_constant_s, gps_rate_hz; 3 trajectories; 2 corners),
  10 s flights, tuning seeds [101], 0.05 per degree of attitude phase margin short of 30, from configs/controllers/nominal/pid.yaml;
  risk 26.23 -> 1.468; of the best at iterations [0, 10, 20, 40] (tuning draws'' risk 26.23, 2.175, 1.638,
  1.468), judged on 24 validation draws (4.679, 2.472, 1.792, 1.611), iteration 40''s: mean risk 1.54;
  attitude phase margin 35.9 deg over the ranges'' plants'
reference_feedforward: true
position:
  x:
    kp_pos: 0.57069
    kp_vel: 2.6752
    ki_vel: 2.2178
    kd_vel: 0.069049
  y:
    kp_pos: 0.57069
    kp_vel: 2.6752
    ki_vel: 2.2178
    kd_vel: 0.069049
  z:
    kp_pos: 0.058876
    kp_vel: 9.8381
    ki_vel: 14.625
    kd_vel: 0.0028434
attitude:
  roll:
    kp_att: 13.32
    kp_rate: 66.053
    ki_rate: 0.0020009
    kd_rate: 3.2157
  pitch:
    kp_att: 13.32
    kp_rate: 66.053
    ki_rate: 0.0020009
    kd_rate: 3.2157
  yaw:
    kp_att: 0.22941
    kp_rate: 7.9668
    ki_rate: 0.017861
    kd_rate: 0.00010329
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
