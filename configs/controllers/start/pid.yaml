controller: pid
origin: hand-set starting point near PX4 defaults; the start point of tools/fair_compare.py tune
reference_feedforward: true
position:
  x: {kp_pos: 0.95, kp_vel: 1.8, ki_vel: 0.4, kd_vel: 0.2}
  y: {kp_pos: 0.95, kp_vel: 1.8, ki_vel: 0.4, kd_vel: 0.2}
  z: {kp_pos: 1.0, kp_vel: 4.0, ki_vel: 2.0, kd_vel: 0.0}
attitude:
  roll:  {kp_att: 6.5, kp_rate: 20.0, ki_rate: 5.0, kd_rate: 0.3}
  pitch: {kp_att: 6.5, kp_rate: 20.0, ki_rate: 5.0, kd_rate: 0.3}
  yaw:   {kp_att: 2.8, kp_rate: 5.0, ki_rate: 1.0, kd_rate: 0.0}
