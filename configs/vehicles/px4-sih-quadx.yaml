description: >
  PX4's SIH quadrotor (airframe 10040_sihsim_quadx, SIH_VEHICLE_TYPE 0), as PX4 SITL with SIH
  flies it by default: the SIH_* parameter defaults of src/modules/simulation/simulator_sih/
  sih_params.c and the model of sih.cpp (Sih::generate_force_and_torques,
  Sih::equations_of_motion), in PX4-Autopilot main of 2026-03. SIH has no rotor speeds: each
  motor's thrust is SIH_T_MAX u and its yaw moment SIH_Q_MAX u for the motor signal u in
  [0, 1], so the speeds below are a scale chosen to give those forces through this schema's
  k w^2. SIH's linear drag and angular damping are the schema's linear_drag_n_per_m_s and
  angular_damping_n_m_per_rad_s, as SIH has them (see assumptions).
mass_kg: 1.0                      # SIH_MASS
inertia_kg_m2: [0.025, 0.025, 0.030]  # SIH_IXX, SIH_IYY, SIH_IZZ (SIH_IXY = IXZ = IYZ = 0)
arm_length_m: 0.282843          # SIH_L_ROLL = SIH_L_PITCH = 0.2 m is each motor's lever, L sqrt(1/2) here
thrust_coeff: 5.0e-6              # k_t [N/(rad/s)^2]: k_t w_max^2 = SIH_T_MAX = 5 N a motor
moment_coeff: 1.0e-7              # k_m [N m/(rad/s)^2]: k_m w_max^2 = SIH_Q_MAX = 0.1 N m a motor
drag_coeff: [0.0, 0.0, 0.0]       # SIH's quadrotor has no quadratic drag
linear_drag_n_per_m_s: [1.0, 1.0, 1.0]            # SIH_KDV: Fa = -SIH_KDV v, world frame
angular_damping_n_m_per_rad_s: [0.025, 0.025, 0.025]  # SIH_KDW: Ma = -SIH_KDW w_B, body frame
motor_max_rad_s: 1000.0           # a scale, not a measured speed (SIH has none): see assumptions
motor_min_rad_s: 0.0              # SIH's motor signal goes down to 0 while armed
motor_time_constant_s: 0.05       # SIH_T_TAU
# The onboard PX4's parameters as the sihsim_quadx airframe sets them: none of the cascade's.
# ROMFS/px4fmu_common/init.d-posix/airframes/10040_sihsim_quadx sets CA_ROTOR_COUNT 4 and the
# rotors at CA_ROTORn_PX/PY = +-1 with CA_ROTORn_KM +-0.05 (a square X: the torque of one
# normalized unit follows from the arm and coefficients above, offboard.config.torque_max_nm),
# EKF2_GPS_DELAY 0 (the scenario's estimator.position_delay_s 0), the simulated sensors and
# the PWM functions; rc.mc_defaults and the SITL rcS set no MC_* or MPC_* gain either. So real
# PX4 flies SIH on PX4's defaults (offboard.px4.CASCADE_PARAMS), and so does the emulator.
# (MPC_THR_HOVER stays the emulator's true hover, 0.49, where PX4 keeps its 0.5.)
autopilot_params: {}
assumptions:
  mass_kg: >
    SIH_MASS default, 1.0 kg (sih_params.c). Gravity in SIH is the WGS-84 normal gravity at
    SIH_LOC_LAT0 = 47.3977 deg, 9.807 m/s^2, within 0.01% of this project's 9.80665.
  inertia_kg_m2: >
    SIH_IXX = 0.025, SIH_IYY = 0.025, SIH_IZZ = 0.030 kg m^2, cross terms SIH_IXY, SIH_IXZ,
    SIH_IYZ = 0 (sih_params.c); sih.cpp integrates I w' = M - w x I w with them.
  arm_length_m: >
    sih.cpp's roll moment is SIH_L_ROLL SIH_T_MAX (-u0 + u1 + u2 - u3) and its pitch moment
    SIH_L_PITCH SIH_T_MAX (u0 - u1 + u2 - u3), with SIH_L_ROLL = SIH_L_PITCH = 0.2 m, "half
    the distance between the left and right motors": 0.2 m is each motor's lever about the
    roll (and pitch) axis. This schema's X mixer (eq. 5) gives each motor the lever
    L sqrt(1/2), L from the motor to the centre, so L = 0.2 / sqrt(1/2) = 0.282843 m makes
    the roll and pitch moments SIH's: at most 2 x 0.2 m x 5 N = 2 N m (two motors full, two
    off).
  thrust_coeff: >
    SIH_T_MAX = 5 N is one motor's thrust at u = 1 (sih.cpp: T = SIH_T_MAX (u0 + u1 + u2 +
    u3)), so 4 k_t w_max^2 = 20 N: k_t = 5 N / (1000 rad/s)^2 = 5.0e-6 N/(rad/s)^2. SIH's
    thrust is linear in u and PX4's SIH airframe keeps THR_MDL_FAC at its default 0 (thrust
    taken as linear in the command), as this project's `attitude` interface and the
    emulator take normalized thrust (t x 20 N here). Hover at u = 0.49, w = 700 rad/s
    (PX4's MPC_THR_HOVER default is 0.5; `fly` refines its thrust scale in flight).
  moment_coeff: >
    SIH_Q_MAX = 0.1 N m is one motor's yaw moment at u = 1 (sih.cpp: Mz = SIH_Q_MAX (u0 + u1
    - u2 - u3)), so k_m w_max^2 = 0.1 N m: k_m = 1.0e-7 N m/(rad/s)^2, k_m / k_t = 0.02 m.
    The yaw moment is then at most 0.2 N m either way (two motors full, two off), as in SIH.
  motor_max_rad_s: >
    SIH models no rotor speed, only the signal u in [0, 1]. 1000 rad/s is a round scale:
    only k_t w^2 and k_m w^2 reach the dynamics, and with the two coefficients above they
    are SIH's 5 N and 0.1 N m at full signal whatever the scale.
  motor_min_rad_s: >
    0: pwm_out_sim maps PX4's minimum output to u = 0 and SIH applies u as it is, so an
    armed motor can give no thrust (this schema's X450 keeps an ESC idle of 2%).
  motor_time_constant_s: >
    SIH_T_TAU = 0.05 s (sih_params.c). SIH lags the signal u, i.e. the thrust (sih.cpp
    read_motors: u += dt / tau (u_sp - u), forward Euler at the simulation step); this schema
    lags the speed w, with thrust k_t w^2. Linearised about any operating point the two are
    the same first-order lag (dT = 2 k_t w dw); they differ only in large steps.
  drag_coeff: >
    0: SIH's quadrotor has no quadratic drag (sih.cpp generate_force_and_torques; only its
    rover has a second-order one). Until 2026-12-15 this schema had no linear drag and this
    key held quadratic stand-ins fitted to the Lissajous, [2.356, 4.712, 1.0] (the quadratic
    k dissipating SIH_KDV's energy over each axis's motion, k = 3 pi SIH_KDV / (8 A)).
  linear_drag_n_per_m_s: >
    SIH_KDV = 1.0 N/(m/s) on every axis (sih_params.c: "D=-KDV*V"): sih.cpp's quadrotor has
    _Fa_E = -_KDV * _v_E, the velocity in the (Earth-fixed) world frame, isotropic, so the
    same on each axis of ENU. SIH has no wind; this schema's drag is relative to the air,
    the same here. 1 s^-1 of velocity decay at SIH_MASS = 1 kg.
  angular_damping_n_m_per_rad_s: >
    SIH_KDW = 0.025 N m/(rad/s) on every body axis (sih_params.c: "Ma=-KDW*W_B"): sih.cpp's
    _Ma_B = -_KDW * _w_B, added to the motors' moment in I w' = M + Ma - w x I w. With
    SIH's inertia: 1 s^-1 of rate decay about roll and pitch, 0.83 s^-1 about yaw.
  parity: >
    With the two keys above instead of the quadratic stand-ins (flown 2026-12-15, commands
    and table in docs/px4-sitl.md, "With SIH's linear drag and angular damping"): sitl-plant,
    px4-sih-lissajous, track e_mse x / y / z, attitude (ladrc-cism) 0.078-0.081 / 0.049-0.053
    / 0.018-0.019 m over four socket flights (before 0.089-0.092 / 0.058 / 0.020-0.021),
    position (PX4's cascade) 0.189-0.190 / 0.167 / 0.068 (before 0.185 / 0.198 / 0.060);
    real PX4 SIH in the same session 0.075-0.086 / 0.054-0.096 / 0.010-0.017 (one outlier
    flight, 0.129 / 0.122 / 0.030, left out) and 0.257-0.304
    / 0.223-0.409 / 0.072-0.198. In one process the rates flight's yaw e_mse fell from 0.73
    to 0.17 rad (real PX4 0.008-0.053).
  not_modelled: >
    SIH also clamps body rates to 6 pi rad/s, adds Coriolis and transport-rate terms (below
    1e-4 m/s^2 here) and stops the vehicle on a flat ground at the home altitude, as the
    emulator's ground does.
