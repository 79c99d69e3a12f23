controller: ladrc-cism
origin: 'tools/fair_compare.py tune: CMA-ES (cma 4.6.0) popsize 16, 40 iterations (640 candidates x 3
  seeds), sigma0 0.5 in log-gain, seed 1, on paper-lissajous with tuning seeds [101, 102, 103], from configs/controllers/start/ladrc-cism.yaml
  (cost 0.1566 -> 0.1269, 157 s)'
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
    omega_o_rad_s: 4.9581
    omega_c_rad_s: 1.8314
    b0: 1.0
  y:
    omega_o_rad_s: 4.9581
    omega_c_rad_s: 1.8314
    b0: 1.0
  z:
    omega_o_rad_s: 7.4728
    omega_c_rad_s: 0.91072
    b0: 1.0
attitude:
  roll:
    k0: 15.08
    k1: 42.722
    k: 92.346
    mu: 8.4727
    disturbance_bound_rad_s2: 75.0
  pitch:
    k0: 15.08
    k1: 42.722
    k: 92.346
    mu: 8.4727
    disturbance_bound_rad_s2: 75.0
  yaw:
    k0: 4.2967
    k1: 2.519
    k: 12.509
    mu: 3.0568
    disturbance_bound_rad_s2: 6.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
