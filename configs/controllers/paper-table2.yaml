controller: ladrc
origin: >
  The paper's Table 2 (controller 2, LADRC in both loops), as printed, no reference
  feedforward. Reference only (see README for what it does on this plant).
reference_feedforward: false
position:
  x: {omega_o_rad_s: 500.00, omega_c_rad_s: 54.55, b0: 1.0}
  y: {omega_o_rad_s: 499.10, omega_c_rad_s: 50.70, b0: 1.0}
  z: {omega_o_rad_s: 386.45, omega_c_rad_s: 23.23, b0: 1.0}
attitude:
  roll:  {omega_o_rad_s: 222.78, omega_c_rad_s: 91.67, b0: 1.0}
  pitch: {omega_o_rad_s: 310.02, omega_c_rad_s: 95.00, b0: 1.0}
  yaw:   {omega_o_rad_s: 457.24, omega_c_rad_s: 78.11, b0: 1.0}
