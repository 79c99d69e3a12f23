controller: ladrc-cism
origin: >
  The paper's Table 1 (AFOA on its Simulink model), as printed, no reference feedforward
  (eq. 20). Reference only: on this plant with a 0.1 s GPS delay these position
  bandwidths diverge (see README).
reference_feedforward: false
position:
  x: {omega_o_rad_s: 58.06, omega_c_rad_s: 677.72, b0: 1.0}
  y: {omega_o_rad_s: 41.02, omega_c_rad_s: 520.10, b0: 1.0}
  z: {omega_o_rad_s: 16.45, omega_c_rad_s: 553.41, b0: 1.0}
attitude:
  roll:  {k0: 1.47, k1: 4.69, k: 64.0, mu: 0.93}
  pitch: {k0: 1.25, k1: 2.78, k: 77.0, mu: 0.82}
  yaw:   {k0: 1.77, k1: 7.19, k: 53.0, mu: 0.41}
