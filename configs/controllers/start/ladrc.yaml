controller: ladrc
origin: hand-set starting point; the start point of tools/fair_compare.py tune
reference_feedforward: true
position:
  x: {omega_o_rad_s: 5.0, omega_c_rad_s: 1.5, b0: 1.0}
  y: {omega_o_rad_s: 5.0, omega_c_rad_s: 1.5, b0: 1.0}
  z: {omega_o_rad_s: 6.0, omega_c_rad_s: 2.0, b0: 1.0}
attitude:
  roll:  {omega_o_rad_s: 60.0, omega_c_rad_s: 15.0, b0: 1.0}
  pitch: {omega_o_rad_s: 60.0, omega_c_rad_s: 15.0, b0: 1.0}
  yaw:   {omega_o_rad_s: 20.0, omega_c_rad_s: 3.0, b0: 1.0}
