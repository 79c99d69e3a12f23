controller: ladrc-cism
origin: 'tools/fair_compare.py tune: CMA-ES (cma 4.6.0) popsize 16, 40 iterations (640 candidates x 3
  seeds), sigma0 0.5 in log-gain, seed 1, on paper-lissajous with tuning seeds [101, 102, 103], from configs/controllers/start/ladrc-cism.yaml
  (cost 0.1566 -> 0.1269, 157 s)'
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
  pitch:
    k0: 15.08
    k1: 42.722
    k: 92.346
    mu: 8.4727
  yaw:
    k0: 4.2967
    k1: 2.519
    k: 12.509
    mu: 3.0568
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
