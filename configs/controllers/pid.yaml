controller: pid
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 8 draws of paper-lissajous (draw seed 1; arm_length_m, delay_error_s, gps_delay_s, gust_max_m_s,
  inertia_scale, mass_scale, motor_time_constant_s, gps_rate_hz), 10 s flights, tuning seeds [101], from
  configs/controllers/nominal/pid.yaml; risk 0.8667 -> 0.1801'
reference_feedforward: true
position:
  x:
    kp_pos: 2.6307
    kp_vel: 4.7339
    ki_vel: 0.23316
    kd_vel: 0.14079
  y:
    kp_pos: 2.6307
    kp_vel: 4.7339
    ki_vel: 0.23316
    kd_vel: 0.14079
  z:
    kp_pos: 2.081
    kp_vel: 10.992
    ki_vel: 10.352
    kd_vel: 0.056284
attitude:
  roll:
    kp_att: 8.4209
    kp_rate: 68.836
    ki_rate: 8.8503
    kd_rate: 0.073432
  pitch:
    kp_att: 8.4209
    kp_rate: 68.836
    ki_rate: 8.8503
    kd_rate: 0.073432
  yaw:
    kp_att: 6.7611
    kp_rate: 1.1806
    ki_rate: 0.1178
    kd_rate: 0.0001255
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
