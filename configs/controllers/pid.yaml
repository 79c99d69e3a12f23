controller: pid
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 24 draws of paper-lissajous (draw seed 1; arm_length_m, delay_error_s, gps_delay_s, gust_max_m_s,
  inertia_scale, link_latency_s, mass_scale, motor_time_constant_s, gps_rate_hz; 3 trajectories), 10 s
  flights, tuning seeds [101], from configs/controllers/nominal/pid.yaml; risk 1.643 -> 1.137'
reference_feedforward: true
position:
  x:
    kp_pos: 0.93297
    kp_vel: 4.5026
    ki_vel: 1.2399
    kd_vel: 0.0060913
  y:
    kp_pos: 0.93297
    kp_vel: 4.5026
    ki_vel: 1.2399
    kd_vel: 0.0060913
  z:
    kp_pos: 3.8745
    kp_vel: 8.013
    ki_vel: 1.9575
    kd_vel: 0.0020258
attitude:
  roll:
    kp_att: 13.809
    kp_rate: 47.409
    ki_rate: 1.3474
    kd_rate: 0.02051
  pitch:
    kp_att: 13.809
    kp_rate: 47.409
    ki_rate: 1.3474
    kd_rate: 0.02051
  yaw:
    kp_att: 6.0047
    kp_rate: 6.7542
    ki_rate: 0.022216
    kd_rate: 0.0015399
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
