controller: ladrc-cism
origin: 'offboard tune --robust: cma (seed 1), population 16 x 40 iterations, cvar 0.25 of the tracking
  cost over 16 draws of paper-lissajous (draw seed 1; arm_length_m, delay_error_s, gps_delay_s, gust_max_m_s,
  inertia_scale, mass_scale, motor_time_constant_s, gps_rate_hz), 10 s flights, tuning seeds [101], from
  configs/controllers/nominal/ladrc-cism.yaml; risk 0.4554 -> 0.1934'
description: >
  disturbance_bound_rad_s2 is the stated bound on CISM's lumped disturbance Delta (eq. 34,
  the angular acceleration the model leaves undone), checked against eq. (39), k >= 1.5 +
  bound, when the file loads. Roll/pitch: the demand on the gusty paper Lissajous has a 99th
  percentile of ~115 rad/s^2 (noise included); a real 450 frame has 0.225 m arms where the
  model has the paper's 0.63 m, so up to 64% of a demand may go undone: ~75 rad/s^2. Yaw:
  demands up to ~12 rad/s^2 (figure8-fast), half of it: 6 rad/s^2.
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 3.3
    omega_c_rad_s: 2.607
    b0: 1.0
  y:
    omega_o_rad_s: 3.3
    omega_c_rad_s: 2.607
    b0: 1.0
  z:
    omega_o_rad_s: 11.562
    omega_c_rad_s: 2.386
    b0: 1.0
attitude:
  roll:
    k0: 5.6671
    k1: 59.6
    k: 143.51
    mu: 13.074
    disturbance_bound_rad_s2: 75.0
  pitch:
    k0: 5.6671
    k1: 59.6
    k: 143.51
    mu: 13.074
    disturbance_bound_rad_s2: 75.0
  yaw:
    k0: 2.3132
    k1: 2.3931
    k: 10.323
    mu: 2.2195
    disturbance_bound_rad_s2: 6.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
