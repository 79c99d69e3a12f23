controller: pid
origin: 'tools/fair_compare.py tune: CMA-ES (cma 4.6.0) popsize 16, 40 iterations (640 candidates x 3
  seeds), sigma0 0.5 in log-gain, seed 1, on paper-lissajous with tuning seeds [101, 102, 103], from configs/controllers/start/pid.yaml
  (cost 0.1926 -> 0.0860, 104 s)'
reference_feedforward: true
position:
  x:
    kp_pos: 0.52839
    kp_vel: 7.3033
    ki_vel: 0.34082
    kd_vel: 0.22013
  y:
    kp_pos: 0.52839
    kp_vel: 7.3033
    ki_vel: 0.34082
    kd_vel: 0.22013
  z:
    kp_pos: 1.0645
    kp_vel: 6.0832
    ki_vel: 2.646
    kd_vel: 0.0023341
attitude:
  roll:
    kp_att: 16.175
    kp_rate: 34.41
    ki_rate: 7.2728
    kd_rate: 0.12076
  pitch:
    kp_att: 16.175
    kp_rate: 34.41
    ki_rate: 7.2728
    kd_rate: 0.12076
  yaw:
    kp_att: 1.717
    kp_rate: 2.9423
    ki_rate: 0.24622
    kd_rate: 0.00056562
limits:
  tilt_max_rad: 0.6
  speed_max_m_s: 5.0
  rate_max_rad_s: 3.8
  ang_accel_max_rad_s2:
  - 200.0
  - 200.0
  - 20.0
