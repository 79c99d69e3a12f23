controller: pid
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 16 draws of paper-lissajous (draw seed 1; arm_length_m, delay_error_s, gps_delay_s, gust_max_m_s,
  inertia_scale, mass_scale, motor_time_constant_s, gps_rate_hz), 10 s flights, tuning seeds [101], from
  configs/controllers/nominal/pid.yaml; risk 0.6362 -> 0.2006'
reference_feedforward: true
position:
  x:
    kp_pos: 1.9667
    kp_vel: 5.2957
    ki_vel: 0.55629
    kd_vel: 0.039684
  y:
    kp_pos: 1.9667
    kp_vel: 5.2957
    ki_vel: 0.55629
    kd_vel: 0.039684
  z:
    kp_pos: 1.6152
    kp_vel: 8.1718
    ki_vel: 8.8138
    kd_vel: 0.0011498
attitude:
  roll:
    kp_att: 11.504
    kp_rate: 57.435
    ki_rate: 15.92
    kd_rate: 0.014783
  pitch:
    kp_att: 11.504
    kp_rate: 57.435
    ki_rate: 15.92
    kd_rate: 0.014783
  yaw:
    kp_att: 5.1086
    kp_rate: 16.759
    ki_rate: 8.1834
    kd_rate: 0.00023337
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
