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
