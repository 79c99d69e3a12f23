controller: ladrc
origin: 'offboard tune: afoa (seed 1), population 30 x 100 iterations per loop, eq. (45) on paper-step
  steps of 5 s, tuning seeds [101], from configs/controllers/ladrc.yaml; index attitude 47.12 -> 1.503,
  position 17.1 -> 11.54'
reference_feedforward: true
position:
  x:
    omega_o_rad_s: 2.5494
    omega_c_rad_s: 1.766
    b0: 1.0
  y:
    omega_o_rad_s: 2.5494
    omega_c_rad_s: 1.766
    b0: 1.0
  z:
    omega_o_rad_s: 2.5252
    omega_c_rad_s: 1.1598
    b0: 1.0
attitude:
  roll:
    omega_o_rad_s: 106.62
    omega_c_rad_s: 6.4331
    b0: 1.0
  pitch:
    omega_o_rad_s: 106.62
    omega_c_rad_s: 6.4331
    b0: 1.0
  yaw:
    omega_o_rad_s: 69.018
    omega_c_rad_s: 4.8169
    b0: 1.0
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
