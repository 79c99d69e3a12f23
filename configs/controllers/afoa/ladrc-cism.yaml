controller: ladrc-cism
origin: 'offboard tune: afoa (seed 1), population 30 x 100 iterations per loop, eq. (45) on paper-step
  steps of 5 s, tuning seeds [101], from configs/controllers/ladrc-cism.yaml; index attitude 4.144 ->
  0.9131, position 15.62 -> 10.07'
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 99.088
    omega_c_rad_s: 1.8977
    b0: 1.0
  y:
    omega_o_rad_s: 99.088
    omega_c_rad_s: 1.8977
    b0: 1.0
  z:
    omega_o_rad_s: 6.5211
    omega_c_rad_s: 1.1478
    b0: 1.0
attitude:
  roll:
    k0: 0.065552
    k1: 11.832
    k: 106.1
    mu: 1.5418
    disturbance_bound_rad_s2: 75.0
  pitch:
    k0: 0.065552
    k1: 11.832
    k: 106.1
    mu: 1.5418
    disturbance_bound_rad_s2: 75.0
  yaw:
    k0: 0.6267
    k1: 16.379
    k: 34.993
    mu: 0.30191
    disturbance_bound_rad_s2: 6.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
