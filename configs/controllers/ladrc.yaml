controller: ladrc
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 30 draws of paper-lissajous (draw seed 1; arm_length_m, autopilot_attitude_p, delay_error_s,
  gps_delay_s, gust_max_m_s, inertia_scale, link_latency_s, mass_scale, motor_time_constant_s, start_yaw_error_rad,
  gps_rate_hz, attitude loop (controller/autopilot); 3 trajectories; 2 corners), 10 s flights, tuning
  seeds [101], 0.05 per degree of attitude phase margin short of 30, from configs/controllers/nominal/ladrc.yaml;
  risk 69.89 -> 3.013; of the best at iterations [0, 10, 20, 30, 40] (tuning draws'' risk 69.89, 4.705,
  4.086, 3.358, 3.013), judged on 24 validation draws (36.91, 4.606, 3.78, 3.487, 2.93), iteration 40''s:
  mean risk 2.971; attitude phase margin 19.3 deg over the ranges'' plants'
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 4.2208
    omega_c_rad_s: 1.1951
    b0: 1.0
  y:
    omega_o_rad_s: 4.2208
    omega_c_rad_s: 1.1951
    b0: 1.0
  z:
    omega_o_rad_s: 3.5129
    omega_c_rad_s: 2.4112
    b0: 1.0
attitude:
  roll:
    omega_o_rad_s: 2.9351
    omega_c_rad_s: 126.04
    b0: 1.0
  pitch:
    omega_o_rad_s: 2.9351
    omega_c_rad_s: 126.04
    b0: 1.0
  yaw:
    omega_o_rad_s: 5.0648
    omega_c_rad_s: 0.51877
    b0: 1.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
