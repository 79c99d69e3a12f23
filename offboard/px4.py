"""PX4's conventions on the wire, written once: flight-mode codes and names, heartbeat flags,
setpoint type_mask bits, capability bits, parameter types and their encoding.

The companion (link, fly, check, display, logs), the emulator (sitl_plant) and the tests all
read these from here. Pure constants and arithmetic: no pymavlink, no I/O. The numbers are
PX4's and MAVLink's own (px4_custom_mode.h; MAVLink common.xml), so this module can be
checked against pymavlink's dialect (tests/test_layers.py does).
"""
import struct

# ----------------------------------------------------------------------------- flight modes

# custom_mode of PX4's HEARTBEAT: main mode in bits 16-23, sub mode (AUTO's) in bits 24-31.
MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO, MAIN_OFFBOARD, MAIN_STABILIZED, MAIN_RATTITUDE = \
    1, 2, 3, 4, 5, 6, 7, 8
SUB_AUTO_READY, SUB_AUTO_TAKEOFF, SUB_AUTO_LOITER, SUB_AUTO_MISSION, SUB_AUTO_RTL, SUB_AUTO_LAND = 1, 2, 3, 4, 5, 6

MAIN_MODE_NAMES = {MAIN_MANUAL: "MANUAL", MAIN_ALTCTL: "ALTCTL", MAIN_POSCTL: "POSCTL", MAIN_AUTO: "AUTO",
                   MAIN_ACRO: "ACRO", MAIN_OFFBOARD: "OFFBOARD", MAIN_STABILIZED: "STABILIZED",
                   MAIN_RATTITUDE: "RATTITUDE"}
AUTO_SUB_MODE_NAMES = {SUB_AUTO_READY: "READY", SUB_AUTO_TAKEOFF: "TAKEOFF", SUB_AUTO_LOITER: "LOITER",
                       SUB_AUTO_MISSION: "MISSION", SUB_AUTO_RTL: "RTL", SUB_AUTO_LAND: "LAND"}


def custom_mode(main, sub=0):
    """HEARTBEAT.custom_mode of a PX4 (main, sub) mode."""
    return (int(main) << 16) | (int(sub) << 24)


def split_custom_mode(custom):
    """(main, sub) of a PX4 HEARTBEAT.custom_mode."""
    return (custom >> 16) & 0xFF, (custom >> 24) & 0xFF


def mode_name(main, sub=0):
    """PX4's name of a mode (AUTO.LAND, POSCTL, ...); "main/sub" when it has none."""
    name = MAIN_MODE_NAMES.get(main)
    if name is None or (main == MAIN_AUTO and sub not in AUTO_SUB_MODE_NAMES):
        return f"{main}/{sub}"
    return f"{name}.{AUTO_SUB_MODE_NAMES[sub]}" if main == MAIN_AUTO else name


def mode_code(name):
    """(main, sub) of a mode named as mode_name() names it (AUTO.LOITER, OFFBOARD, ...)."""
    main_name, _, sub_name = name.partition(".")
    main = next(k for k, v in MAIN_MODE_NAMES.items() if v == main_name)
    sub = next(k for k, v in AUTO_SUB_MODE_NAMES.items() if v == sub_name) if sub_name else 0
    return main, sub


# HEARTBEAT.base_mode bits (MAV_MODE_FLAG) as PX4 sets them.
FLAG_CUSTOM_MODE_ENABLED = 1
FLAG_AUTO_ENABLED = 4
FLAG_GUIDED_ENABLED = 8
FLAG_STABILIZE_ENABLED = 16
FLAG_MANUAL_INPUT_ENABLED = 64
FLAG_SAFETY_ARMED = 128

# EXTENDED_SYS_STATE.landed_state (MAV_LANDED_STATE)
LANDED_STATE_ON_GROUND, LANDED_STATE_IN_AIR = 1, 2

# The modes a pilot or a ground station holds a hovering vehicle in, from which `fly` takes it
# over in the air (as PX4 users engage OFFBOARD after a manual take-off).
TAKEOVER_MODES = ((MAIN_POSCTL, 0), (MAIN_ALTCTL, 0), (MAIN_AUTO, SUB_AUTO_LOITER))


def takeover_mode_names(last_joined_by=", "):
    """TAKEOVER_MODES by name, for the lines that tell a user which ones fly takes."""
    names = [mode_name(m, s) for m, s in TAKEOVER_MODES]
    return ", ".join(names[:-1]) + last_joined_by + names[-1]


def fly_start(armed, landed_state, main, sub):
    """How `fly` may start with the vehicle in this state: ("ground", "") disarmed or armed
    on the ground (it takes off), ("air", "") armed, in the air and held in one of
    TAKEOVER_MODES (it takes the vehicle over where it is), or (None, why not): armed and
    taking off, landing or in an unknown state, or in the air in another mode (a mission, a
    return, a landing, a pilot's manual mode: not ours to take)."""
    if not armed or landed_state == LANDED_STATE_ON_GROUND:
        return "ground", ""
    if landed_state != LANDED_STATE_IN_AIR:
        return None, (f"armed and neither on the ground nor in the air (MAV_LANDED_STATE {landed_state}: taking off, "
                      "landing or unknown)")
    if (main, sub if main == MAIN_AUTO else 0) not in TAKEOVER_MODES:
        return None, f"in the air in {mode_name(main, sub)}: fly takes a vehicle over only from {takeover_mode_names()}"
    return "air", ""

# ----------------------------------------------------------------------------- setpoints

# SET_ATTITUDE_TARGET.type_mask (ATTITUDE_TARGET_TYPEMASK)
ATT_BODY_ROLL_RATE_IGNORE = 1
ATT_BODY_PITCH_RATE_IGNORE = 2
ATT_BODY_YAW_RATE_IGNORE = 4
ATT_THRUST_BODY_SET = 32       # thrust_body (a MAVLink 2 extension field) instead of thrust
ATT_THRUST_IGNORE = 64
ATT_ATTITUDE_IGNORE = 128
ATT_BODY_RATES_IGNORE = ATT_BODY_ROLL_RATE_IGNORE | ATT_BODY_PITCH_RATE_IGNORE | ATT_BODY_YAW_RATE_IGNORE

# SET_POSITION_TARGET_LOCAL_NED.type_mask (POSITION_TARGET_TYPEMASK)
POS_X_IGNORE, POS_Y_IGNORE, POS_Z_IGNORE = 1, 2, 4
POS_VX_IGNORE, POS_VY_IGNORE, POS_VZ_IGNORE = 8, 16, 32
POS_AX_IGNORE, POS_AY_IGNORE, POS_AZ_IGNORE = 64, 128, 256
POS_FORCE_SET = 512
POS_YAW_IGNORE = 1024
POS_YAW_RATE_IGNORE = 2048
POS_POSITION_IGNORE = POS_X_IGNORE | POS_Y_IGNORE | POS_Z_IGNORE
POS_VELOCITY_IGNORE = POS_VX_IGNORE | POS_VY_IGNORE | POS_VZ_IGNORE
POS_ACCELERATION_IGNORE = POS_AX_IGNORE | POS_AY_IGNORE | POS_AZ_IGNORE


def position_target_mask(velocity=True, acceleration=True):
    """SET_POSITION_TARGET_LOCAL_NED.type_mask for a position and yaw setpoint, with the
    velocity and acceleration feedforward used or not (yaw rate always left to the autopilot)."""
    return (POS_YAW_RATE_IGNORE | (0 if velocity else POS_VELOCITY_IGNORE)
            | (0 if acceleration else POS_ACCELERATION_IGNORE))

# ----------------------------------------------------------------------------- capabilities

# AUTOPILOT_VERSION.capabilities (MAV_PROTOCOL_CAPABILITY)
CAP_MISSION_FLOAT = 1
CAP_PARAM_FLOAT = 2
CAP_MISSION_INT = 4
CAP_COMMAND_INT = 8
CAP_PARAM_ENCODE_BYTEWISE = 16
CAP_FTP = 32
CAP_SET_ATTITUDE_TARGET = 64
CAP_SET_POSITION_TARGET_LOCAL_NED = 128
CAP_SET_ACTUATOR_TARGET = 256   # SET_ACTUATOR_CONTROL_TARGET (the torque interface; PX4 up to 1.13)
CAP_MAVLINK2 = 8192

# ----------------------------------------------------------------------------- parameters

PARAM_INT32, PARAM_REAL32 = 6, 9  # MAV_PARAM_TYPE


def param_to_wire(kind, value):
    """PARAM_VALUE/PARAM_SET's float field: an INT32 travels as its bit pattern (PX4's
    bytewise encoding), a REAL32 as itself."""
    if kind == PARAM_INT32:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def param_from_wire(kind, field):
    """The value of a parameter from its float field (the inverse of param_to_wire)."""
    if kind == PARAM_INT32:
        return struct.unpack("<i", struct.pack("<f", field))[0]
    return float(field)


# What the values of the failsafe and link parameters mean (PX4 1.14/1.15 parameter reference).
COM_OBL_RC_ACT_NAMES = {0: "Position mode", 1: "Altitude mode", 2: "Manual", 3: "Return", 4: "Land", 5: "Hold",
                        6: "Terminate", 7: "Disarm"}
NAV_LOSS_ACT_NAMES = {0: "disabled", 1: "Hold", 2: "Return", 3: "Land", 5: "Terminate", 6: "Disarm"}  # NAV_RCL_ACT, NAV_DLL_ACT
COM_RC_IN_MODE_NAMES = {0: "RC only", 1: "joystick only", 2: "RC and joystick with fallback", 3: "RC or joystick",
                        4: "stick input disabled"}
MAV_MODE_NAMES = {0: "normal", 1: "custom", 2: "onboard", 3: "OSD", 4: "magic", 5: "config", 7: "minimal",
                  8: "external vision", 10: "gimbal", 11: "onboard low bandwidth", 13: "low bandwidth"}  # MAV_n_MODE
RCL_EXCEPT_MISSION, RCL_EXCEPT_HOLD, RCL_EXCEPT_OFFBOARD = 1, 2, 4   # COM_RCL_EXCEPT bits


# ----------------------------------------------------------------------------- the multicopter cascade

# PX4's parameters of its multicopter controllers, as PX4 names and means them, with PX4's
# defaults (PX4-Autopilot main of 2026-03, 02e73e3b6f: mc_att_control_params.c,
# mc_rate_control_params.c, multicopter_position_control_*_params.c, imu_gyro_parameters.c);
# the bounds are PX4's or wider (PX4 does not enforce its own; the emulator clamps to these).
# The emulator's onboard cascade flies them (sitl_plant.multicopter); a vehicle YAML overrides
# them as a PX4 airframe file does (autopilot_params). name: (default, min, max, meaning).
# The rate gains act on normalized torque, as PX4's: a unit of it is the vehicle's
# torque per normalized unit (offboard.config.torque_max_nm, PX4's control allocation).
PARAM_AXES = ("ROLL", "PITCH", "YAW")  # as PX4 spells them in MC_{axis}RATE_* and MC_{axis}_P
# the rate loop's gains the `rates` interface asks it through: MC_{axis}RATE_P and _K per axis
# (> 0 wherever they are flown: fly refuses others, a vehicle file may not set them)
RATE_GAIN_PARAMS = tuple(f"MC_{axis}RATE_{term}" for axis in PARAM_AXES for term in ("P", "K"))

CASCADE_PARAMS = {
    "MC_ROLL_P": (4.0, 0.0, 30.0, "roll attitude gain [rad/s per rad]"),
    "MC_PITCH_P": (4.0, 0.0, 30.0, "pitch attitude gain [rad/s per rad]"),
    "MC_YAW_P": (2.8, 0.0, 10.0, "yaw attitude gain [rad/s per rad]"),
    "MC_YAW_WEIGHT": (0.4, 0.0, 1.0, "yaw's weight in the attitude error (roll and pitch first)"),
    "MC_ROLLRATE_MAX": (220.0, 0.0, 1800.0, "roll rate limit [deg/s]"),
    "MC_PITCHRATE_MAX": (220.0, 0.0, 1800.0, "pitch rate limit [deg/s]"),
    "MC_YAWRATE_MAX": (200.0, 0.0, 1800.0, "yaw rate limit [deg/s]"),
    **{f"MC_{axis}RATE_{k}": (default, 0.0, hi, f"{axis.lower()} rate {meaning}")
       for axis, p, i, d in (("ROLL", 0.15, 0.2, 0.003), ("PITCH", 0.15, 0.2, 0.003), ("YAW", 0.2, 0.1, 0.0))
       for k, default, hi, meaning in (
           ("P", p, 1.0, "P gain [normalized torque per rad/s]"),
           ("I", i, 1.0, "I gain [normalized torque per rad]"),
           ("D", d, 0.1, "D gain [normalized torque per rad/s^2]"),
           ("FF", 0.0, 1.0, "feedforward [normalized torque per rad/s]"),
           ("K", 1.0, 5.0, "controller gain K, multiplies P, I and D"))},
    "MC_RR_INT_LIM": (0.3, 0.0, 1.0, "roll rate integrator limit [normalized torque]"),
    "MC_PR_INT_LIM": (0.3, 0.0, 1.0, "pitch rate integrator limit [normalized torque]"),
    "MC_YR_INT_LIM": (0.3, 0.0, 1.0, "yaw rate integrator limit [normalized torque]"),
    "MC_YAW_TQ_CUTOFF": (2.0, 0.0, 10.0, "yaw torque low-pass cutoff [Hz], 0: none"),
    "IMU_GYRO_CUTOFF": (40.0, 0.0, 1000.0, "gyro low-pass cutoff [Hz] (2nd order), 0: none"),
    "IMU_DGYRO_CUTOFF": (20.0, 0.0, 1000.0, "gyro derivative (D term) low-pass cutoff [Hz], 0: none"),
    "MPC_XY_P": (0.95, 0.0, 5.0, "horizontal position gain [m/s per m]"),
    "MPC_Z_P": (1.0, 0.0, 5.0, "vertical position gain [m/s per m]"),
    "MPC_XY_VEL_P_ACC": (1.8, 0.1, 20.0, "horizontal velocity P [m/s^2 per m/s]"),
    "MPC_XY_VEL_I_ACC": (0.4, 0.0, 60.0, "horizontal velocity I [m/s^2 per m]"),
    "MPC_XY_VEL_D_ACC": (0.2, 0.0, 2.0, "horizontal velocity D [m/s^2 per m/s^2]"),
    "MPC_Z_VEL_P_ACC": (4.0, 0.1, 20.0, "vertical velocity P [m/s^2 per m/s]"),
    "MPC_Z_VEL_I_ACC": (2.0, 0.0, 10.0, "vertical velocity I [m/s^2 per m]"),
    "MPC_Z_VEL_D_ACC": (0.0, 0.0, 2.0, "vertical velocity D [m/s^2 per m/s^2]"),
    "MPC_XY_VEL_MAX": (12.0, 0.0, 20.0, "velocity setpoint limit [m/s] (the emulator: every axis)"),
    "MPC_TILTMAX_AIR": (45.0, 20.0, 89.0, "tilt limit in flight [deg]"),
}


def cascade_param_values(autopilot_params=()):
    """{name: value} of the onboard cascade's parameters: PX4's defaults, with a vehicle's
    autopilot_params ((name, value), ...) over them, as an airframe file sets them."""
    values = {name: spec[0] for name, spec in CASCADE_PARAMS.items()}
    values.update(autopilot_params)
    return values
