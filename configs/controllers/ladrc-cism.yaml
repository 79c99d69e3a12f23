controller: ladrc-cism
description: >
  disturbance_bound_rad_s2 is the stated bound on CISM's lumped disturbance Delta (eq. 34,
  the angular acceleration the model leaves undone), checked against eq. (39), k >= 1.5 +
  bound, when the file loads. Roll/pitch: the demand on the gusty paper Lissajous has a 99th
  percentile of ~115 rad/s^2 (noise included); a real 450 frame has 0.225 m arms where the
  model has the paper's 0.63 m, so up to 64% of a demand may go undone: ~75 rad/s^2. Yaw:
  demands up to ~12 rad/s^2 (figure8-fast), half of it: 6 rad/s^2.
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 30 draws of paper-lissajous (draw seed 1; arm_length_m, autopilot_attitude_p, delay_error_s,
  gps_delay_s, gust_max_m_s, inertia_scale, link_latency_s, mass_scale, motor_time_constant_s, start_yaw_error_rad,
  gps_rate_hz, attitude loop (controller/autopilot); 3 trajectories; 2 corners), 10 s flights, tuning
  seeds [101], 0.05 per degree of attitude phase margin short of 30, from configs/controllers/nominal/ladrc-cism.yaml;
  risk 26.36 -> 2.324; of the best at iterations [0, 10, 20, 30, 40] (tuning draws'' risk 26.36, 2.513,
  2.462, 2.385, 2.324), judged on 24 validation draws (4.985, 2.833, 2.68, 2.582, 2.629), iteration 40''s:
  mean risk 2.476; attitude phase margin 20.7 deg over the ranges'' plants'
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 4.6401
    omega_c_rad_s: 1.4156
    b0: 1.0
  y:
    omega_o_rad_s: 4.6401
    omega_c_rad_s: 1.4156
    b0: 1.0
  z:
    omega_o_rad_s: 6.2165
    omega_c_rad_s: 2.3509
    b0: 1.0
attitude:
  roll:
    k0: 1.6428
    k1: 22.485
    k: 219.12
    mu: 44.905
    disturbance_bound_rad_s2: 75.0
  pitch:
    k0: 1.6428
    k1: 22.485
    k: 219.12
    mu: 44.905
    disturbance_bound_rad_s2: 75.0
  yaw:
    k0: 47.921
    k1: 2.0799
    k: 12.607
    mu: 25.981
    disturbance_bound_rad_s2: 6.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
