controller: pid
origin: 'offboard tune: afoa (seed 1), population 30 x 100 iterations per loop, eq. (45) on paper-step
  steps of 5 s, tuning seeds [101], from configs/controllers/pid.yaml; index attitude 4.259 -> 1.059,
  position 12.6 -> 8.084'
reference_feedforward: true
position:
  x:
    kp_pos: 0.62474
    kp_vel: 2.0528
    ki_vel: 1.4588
    kd_vel: 0.0043789
  y:
    kp_pos: 0.62474
    kp_vel: 2.0528
    ki_vel: 1.4588
    kd_vel: 0.0043789
  z:
    kp_pos: 0.97263
    kp_vel: 2.2708
    ki_vel: 1.5921
    kd_vel: 0.0038669
attitude:
  roll:
    kp_att: 4.4672
    kp_rate: 21.836
    ki_rate: 0.0043449
    kd_rate: 0.78127
  pitch:
    kp_att: 4.4672
    kp_rate: 21.836
    ki_rate: 0.0043449
    kd_rate: 0.78127
  yaw:
    kp_att: 3.7002
    kp_rate: 30.244
    ki_rate: 0.017894
    kd_rate: 0.0063684
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
