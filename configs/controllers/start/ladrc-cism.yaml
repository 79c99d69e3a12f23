controller: ladrc-cism
origin: hand-set starting point; the start point of tools/fair_compare.py tune
reference_feedforward: true
position:
  x: {omega_o_rad_s: 5.0, omega_c_rad_s: 1.5, b0: 1.0}
  y: {omega_o_rad_s: 5.0, omega_c_rad_s: 1.5, b0: 1.0}
  z: {omega_o_rad_s: 6.0, omega_c_rad_s: 2.0, b0: 1.0}
attitude:
  roll:  {k0: 1.5, k1: 15.0, k: 60.0, mu: 1.0}
  pitch: {k0: 1.5, k1: 15.0, k: 60.0, mu: 1.0}
  yaw:   {k0: 1.0, k1: 3.0, k: 10.0, mu: 1.0}
