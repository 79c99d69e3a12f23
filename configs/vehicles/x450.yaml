description: >
  X450 quadrotor of the paper (Section 5.1 parameters). Values the paper does not give are
  assumptions, each with its reason below.
mass_kg: 1.515
inertia_kg_m2: [0.0211, 0.0211, 0.0366]
arm_length_m: 0.63          # the paper's L, used as printed in eq. (5); see assumptions.arm_length_m
thrust_coeff: 1.681e-5      # k_t [N/(rad/s)^2]
moment_coeff: 2.783e-7      # k_m [N m/(rad/s)^2]
drag_coeff: [0.05, 0.05, 0.08]
motor_max_rad_s: 750.0
motor_min_rad_s: 100.0
motor_time_constant_s: 0.03
assumptions:
  arm_length_m: >
    Erratum, kept as printed: a 450 mm frame has arms of about 0.225 m (motor to centre), not
    the paper's L = 0.63 m, so this model has about 2.8 times the roll/pitch torque
    authority of a real X450. Controllers meant for a real frame should be checked with
    plant_overrides {arm_length_m: 0.225}.
  drag_coeff: >
    Not given. 0.5 rho Cd A with Cd ~ 1 and a frontal area of ~0.08 m^2 for a 450 frame
    with battery gives ~0.05 N/(m/s)^2 horizontally; more vertically (props and arms face
    the flow). A 3.5 m/s gust then pushes with ~0.6 N, ~0.4 m/s^2.
  motor_max_rad_s: >
    Not given. A2212-980KV on 3S with 9450 props reaches ~7,000-7,500 rpm under load;
    750 rad/s (7,160 rpm) gives 37.8 N total with k_t, a thrust-to-weight of 2.5 and a
    hover at 63% speed (39% of full thrust), typical of an X450.
  motor_min_rad_s: >
    Not given. ESCs idle the motors while armed (PX4 PWM_MIN); ~100 rad/s, 2% of full
    thrust.
  motor_time_constant_s: >
    Not given. 20-50 ms is typical for a 10" prop on a 20 A ESC; 30 ms.
  hover: >
    Hover from eq. (5): w = sqrt(m g / (4 k_t)) = 470 rad/s. Eq. (6) with the paper's rho, A,
    R gives a different value and is not used (DESIGN.md erratum).
