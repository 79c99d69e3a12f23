controller: ladrc
origin: 'tools/fair_compare.py tune: CMA-ES (cma 4.6.0) popsize 16, 40 iterations (640 candidates x 3
  seeds), sigma0 0.5 in log-gain, seed 1, on paper-lissajous with tuning seeds [101, 102, 103], from configs/controllers/start/ladrc.yaml
  (cost 0.7296 -> 0.1177, 162 s)'
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 5.4657
    omega_c_rad_s: 1.8515
    b0: 1.0
  y:
    omega_o_rad_s: 5.4657
    omega_c_rad_s: 1.8515
    b0: 1.0
  z:
    omega_o_rad_s: 8.5004
    omega_c_rad_s: 0.8117
    b0: 1.0
attitude:
  roll:
    omega_o_rad_s: 6.2363
    omega_c_rad_s: 51.939
    b0: 1.0
  pitch:
    omega_o_rad_s: 6.2363
    omega_c_rad_s: 51.939
    b0: 1.0
  yaw:
    omega_o_rad_s: 3.9988
    omega_c_rad_s: 3.0239
    b0: 1.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
