controller: ladrc
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 30 draws of paper-lissajous (draw seed 1; arm_length_m, delay_error_s, gps_delay_s, gust_max_m_s,
  inertia_scale, link_latency_s, mass_scale, motor_time_constant_s, gps_rate_hz; 3 trajectories; 2 corners),
  10 s flights, tuning seeds [101], 0.05 per degree of attitude phase margin short of 30, from configs/controllers/nominal/ladrc.yaml;
  risk 70.72 -> 2.992; of the best at iterations [0, 10, 20, 30, 40] (tuning draws'' risk 70.72, 14.3,
  3.502, 3.198, 2.992), judged on 24 validation draws (70.52, 3.698, 3.301, 3.142, 2.944), iteration 40''s:
  mean risk 2.968; attitude phase margin 18.4 deg over the ranges'' plants'
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 4.3023
    omega_c_rad_s: 1.1676
    b0: 1.0
  y:
    omega_o_rad_s: 4.3023
    omega_c_rad_s: 1.1676
    b0: 1.0
  z:
    omega_o_rad_s: 3.8308
    omega_c_rad_s: 2.3747
    b0: 1.0
attitude:
  roll:
    omega_o_rad_s: 3.1126
    omega_c_rad_s: 157.16
    b0: 1.0
  pitch:
    omega_o_rad_s: 3.1126
    omega_c_rad_s: 157.16
    b0: 1.0
  yaw:
    omega_o_rad_s: 6.4661
    omega_c_rad_s: 0.22232
    b0: 1.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
