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
# The onboard PX4's parameters for this airframe (PX4's names and units; the rest PX4's
# defaults): the emulator's nominal-tuned `pid` gains (configs/controllers/nominal/pid.yaml),
# converted to PX4's units, but for the roll and pitch attitude P. The nominal tune's 16.2
# left that loop 21 deg of phase margin on the model and none with 60 ms motors
# (offboard.margins): behind it, every controller's `fly --setpoint attitude` went into a
# roll/pitch limit cycle at 60 ms and diverged at 80 ms. 6.5 is about the largest P that keeps
# 20 deg over the plants of paper-lissajous's tuning ranges (arms 0.225-0.63 m, inertia
# 0.8-1.3, motors 20-60 ms): 39 deg on the model, 14 at 80 ms. PX4's default, 4, keeps more
# (44 / 27 / 21) but lags the setpoint by 0.25 s, which cost x e_mse 0.071 -> 0.079 m over a
# 30 ms link. A rate gain in rad/s^2 per rad/s is PX4's times the torque of one normalized
# unit over the inertia, so MC_ROLLRATE_P = kp_rate I_xx / (2 k_t L w_max^2) = kp_rate x
# 0.0211 / 11.914 and MC_YAWRATE_P = kp_rate I_zz / (4 k_m w_max^2) = kp_rate x 0.0366 /
# 0.6262 (offboard.config.torque_max_nm); I and D alike. The attitude and position gains are
# in PX4's units already.
autopilot_params:
  MC_ROLL_P: 6.5            # kp_att 16.175 in the nominal tune (above)
  MC_PITCH_P: 6.5
  MC_YAW_P: 1.717           # kp_att (yaw: 51 deg on the model, 43 at 80 ms)
  MC_ROLLRATE_P: 0.06094    # kp_rate 34.41
  MC_ROLLRATE_I: 0.01288    # ki_rate 7.2728
  MC_ROLLRATE_D: 0.000214   # kd_rate 0.12076
  MC_PITCHRATE_P: 0.06094
  MC_PITCHRATE_I: 0.01288
  MC_PITCHRATE_D: 0.000214
  MC_YAWRATE_P: 0.17198     # kp_rate 2.9423
  MC_YAWRATE_I: 0.01439     # ki_rate 0.24622
  MC_YAWRATE_D: 0.0000331   # kd_rate 0.00056562
  MC_ROLLRATE_MAX: 217.7    # rate_max_rad_s 3.8
  MC_PITCHRATE_MAX: 217.7
  MC_YAWRATE_MAX: 217.7
  MPC_XY_P: 0.52839         # kp_pos
  MPC_XY_VEL_P_ACC: 7.3033  # kp_vel
  MPC_XY_VEL_I_ACC: 0.34082 # ki_vel
  MPC_XY_VEL_D_ACC: 0.22013 # kd_vel
  MPC_Z_P: 1.0645
  MPC_Z_VEL_P_ACC: 6.0832
  MPC_Z_VEL_I_ACC: 2.646
  MPC_Z_VEL_D_ACC: 0.0023341
  MPC_XY_VEL_MAX: 5.0       # speed_max_m_s
  MPC_TILTMAX_AIR: 34.38    # tilt_max_rad 0.6
assumptions:
  arm_length_m: >
    Erratum, kept as printed: a 450 mm frame has arms of about 0.225 m (motor to centre), not
    the paper's L = 0.63 m, so this model has about 2.8 times the roll/pitch torque
    authority of a real X450. Controllers meant for a real frame should be checked with
    plant_overrides {arm_length_m: 0.225}. In `rates` and `torque` the controller refines
    the torque authority in flight (at most twice the model's torque for a demand), and a
    real frame flown on this file reads its bound: give a real frame its own arms.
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
