controller: ladrc
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 24 draws of paper-lissajous (draw seed 1; arm_length_m, delay_error_s, gps_delay_s, gust_max_m_s,
  inertia_scale, link_latency_s, mass_scale, motor_time_constant_s, gps_rate_hz; 3 trajectories), 10 s
  flights, tuning seeds [101], from configs/controllers/nominal/ladrc.yaml; risk 53.18 -> 1.797'
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 1.5937
    omega_c_rad_s: 1.204
    b0: 1.0
  y:
    omega_o_rad_s: 1.5937
    omega_c_rad_s: 1.204
    b0: 1.0
  z:
    omega_o_rad_s: 8.4166
    omega_c_rad_s: 1.308
    b0: 1.0
attitude:
  roll:
    omega_o_rad_s: 4.6089
    omega_c_rad_s: 182.13
    b0: 1.0
  pitch:
    omega_o_rad_s: 4.6089
    omega_c_rad_s: 182.13
    b0: 1.0
  yaw:
    omega_o_rad_s: 10.038
    omega_c_rad_s: 3.4552
    b0: 1.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
