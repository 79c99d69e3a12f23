"""The emulator's PX4: the modes it flies, its heartbeat flags, its parameters (the codes and
the encoding are offboard.px4's, shared with the companion).

Names and meanings follow PX4 wherever PX4 has them, so that tools written for PX4 read and
set them unchanged; emulator-only parameters start with SIM_.
"""
import math

from offboard.px4 import (CASCADE_PARAMS, FLAG_AUTO_ENABLED, FLAG_CUSTOM_MODE_ENABLED, FLAG_GUIDED_ENABLED,
                          FLAG_MANUAL_INPUT_ENABLED, FLAG_SAFETY_ARMED, FLAG_STABILIZE_ENABLED, MAIN_AUTO,
                          PARAM_INT32, PARAM_REAL32, SUB_AUTO_LOITER, cascade_param_values, mode_code,
                          param_from_wire, param_to_wire)
from offboard.px4 import custom_mode as _custom_mode

# The modes the emulator flies, by PX4's names (codes: offboard.px4, PX4's px4_custom_mode.h).
MODES = {name: mode_code(name) for name in
         ("MANUAL", "POSCTL", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.RTL", "AUTO.LAND", "OFFBOARD")}
MODE_BY_CODE = {v: k for k, v in MODES.items()}


def custom_mode(name):
    """HEARTBEAT.custom_mode of a mode the emulator flies."""
    return _custom_mode(*MODES[name])


def mode_from_custom(main, sub):
    """Mode name for DO_SET_MODE's (custom main, custom sub), or None if we do not fly it."""
    main, sub = int(main), int(sub)
    if main == MAIN_AUTO and sub == 0:
        sub = SUB_AUTO_LOITER
    if main != MAIN_AUTO:
        sub = 0
    return MODE_BY_CODE.get((main, sub))


def base_mode(name, armed):
    """HEARTBEAT.base_mode (MAV_MODE_FLAG bits) as PX4 sets them in this mode."""
    flags = FLAG_CUSTOM_MODE_ENABLED | FLAG_STABILIZE_ENABLED | FLAG_MANUAL_INPUT_ENABLED
    if name.startswith("AUTO") or name == "OFFBOARD":
        flags |= FLAG_AUTO_ENABLED | FLAG_GUIDED_ENABLED
    elif name == "POSCTL":
        flags |= FLAG_GUIDED_ENABLED
    if armed:
        flags |= FLAG_SAFETY_ARMED
    return flags


# ----------------------------------------------------------------------------- parameters

INT32, REAL32 = PARAM_INT32, PARAM_REAL32  # MAV_PARAM_TYPE
encode_value, decode_value = param_to_wire, param_from_wire  # int32 as its bit pattern (PX4's bytewise encoding)


class Param:
    __slots__ = ("name", "kind", "default", "lo", "hi", "doc")

    def __init__(self, name, kind, default, lo, hi, doc):
        self.name, self.kind, self.default, self.lo, self.hi, self.doc = name, kind, default, lo, hi, doc


def param_table(hover_thrust, scenario):
    """The emulator's parameters with PX4's names, defaults as in PX4 unless said."""
    w, g = scenario.wind, scenario.gps
    return [
        Param("COM_OF_LOSS_T", REAL32, 1.0, 0.0, 60.0, "offboard loss timeout [s] after the 0.5 s stream timeout"),
        Param("COM_OBL_RC_ACT", INT32, 0, 0, 7, "offboard loss action: 0 position, 1 altitude, 2 manual (pilot modes: "
              "without manual control, NAV_RCL_ACT's action), 3 return, 4 land, 5 hold, 6 terminate, 7 disarm"),
        Param("COM_RC_IN_MODE", INT32, 3, 0, 4, "manual control input: 0 RC only, 1 joystick (MAVLink) only, "
              "2 RC and joystick with fallback, 3 RC or joystick, first to come, 4 stick input disabled"),
        Param("COM_RCL_EXCEPT", INT32, 0, 0, 31, "RC loss exceptions bitmask: 1 mission, 2 auto modes, 4 offboard "
              "(8 external mode, 16 altitude cruise)"),
        Param("NAV_DLL_ACT", INT32, 0, 0, 6, "GCS data link loss action: 0 disabled, 1 hold, 2 return, 3 land, "
              "5 terminate, 6 disarm"),
        Param("NAV_RCL_ACT", INT32, 2, 0, 6, "RC loss action: 0 disabled, 1 hold, 2 return, 3 land, 5 terminate, "
              "6 disarm"),
        Param("COM_DL_LOSS_T", INT32, 10, 5, 300, "GCS data link loss timeout [s]: no MAV_TYPE_GCS heartbeat this long"),
        Param("COM_RC_LOSS_T", REAL32, 0.5, 0.0, 35.0, "manual control loss timeout [s] (the emulator's manual "
              "control: MANUAL_CONTROL messages)"),
        Param("COM_DLL_EXCEPT", INT32, 0, 0, 31, "GCS data link loss exceptions bitmask: 1 mission, 2 auto modes, "
              "4 offboard (8 external mode, 16 altitude cruise)"),
        Param("COM_FAIL_ACT_T", REAL32, 5.0, 0.0, 25.0, "hold this long before a link-loss return or land [s]"),
        Param("COM_DISARM_LAND", REAL32, 2.0, -1.0, 20.0, "disarm this long after landing [s], -1 never"),
        Param("MPC_THR_HOVER", REAL32, round(hover_thrust, 3), 0.1, 0.8,
              "hover thrust the autopilot assumes (normalized); emulator default: this airframe's true hover thrust"),
        Param("MPC_TKO_SPEED", REAL32, 1.5, 0.6, 5.0, "takeoff climb rate [m/s]"),
        Param("MPC_LAND_SPEED", REAL32, 0.7, 0.6, 5.0, "landing descent rate [m/s]"),
        Param("MIS_TAKEOFF_ALT", REAL32, 2.5, 0.0, 100.0, "default takeoff altitude above home [m]"),
        Param("MAV_1_CONFIG", INT32, 102, 0, 300, "serial port of MAVLink instance 1: 0 disabled, 101 TELEM1, "
              "102 TELEM2 (emulator: its one link plays TELEM2; PX4's default depends on the board)"),
        Param("MAV_1_MODE", INT32, 2, 0, 13, "MAVLink instance 1 mode (its default stream set): 0 normal, "
              "1 custom, 2 onboard, 7 minimal, 11 onboard low bandwidth"),
        Param("MAV_1_RATE", INT32, 0, 0, 1000000, "MAVLink instance 1 data rate [B/s]: the streams are slowed to "
              "fit; 0 = half the line's capacity (baud/20) on serial, no limit on UDP"),
        Param("SER_TEL2_BAUD", INT32, 921600, 0, 3000000, "TELEM2 baud rate (emulator: the line's own baud on a "
              "serial link)"),
        Param("MAV_SYS_ID", INT32, 1, 1, 250, "system id"),
        Param("SIM_OF_WARMUP_T", REAL32, 0.0, 0.0, 10.0,
              "emulator: setpoints must stream this long before OFFBOARD (0: a recent one, as PX4's firmware)"),
        Param("SIM_WIND_GUST", REAL32, w.gust_max_m_s, 0.0, 30.0, "emulator: gust bound [m/s]"),
        Param("SIM_WIND_N", REAL32, w.mean_m_s[1], -30.0, 30.0, "emulator: mean wind toward north [m/s]"),
        Param("SIM_WIND_E", REAL32, w.mean_m_s[0], -30.0, 30.0, "emulator: mean wind toward east [m/s]"),
        Param("SIM_GPS_NOISE", REAL32, g.noise_std_m, 0.0, 10.0, "emulator: GPS position noise std [m]"),
        Param("SIM_GPS_DELAY", REAL32, g.delay_s, 0.0, 1.0, "emulator: GPS delay [s] (read at start)"),
        Param("SIM_GPS_BLOCK", INT32, 0, 0, 1, "emulator: 1 blocks GPS (a dropout)"),
        Param("SIM_LOSS_PCT", REAL32, 0.0, 0.0, 100.0, "emulator: packet loss each way [%]"),
        Param("SIM_LATENCY_MS", REAL32, 0.0, 0.0, 5000.0, "emulator: added one-way latency [ms]"),
    ]


def cascade_param_table(autopilot_params):
    """The onboard cascade's parameters (offboard.px4.CASCADE_PARAMS), PX4's names, units and
    defaults, with the vehicle's autopilot_params ((name, value), ...) as its defaults instead,
    as a PX4 airframe file's `param set-default` does."""
    values = cascade_param_values(autopilot_params)
    return [Param(name, REAL32, float(values[name]), lo, hi, doc) for name, (_, lo, hi, doc) in CASCADE_PARAMS.items()]


class Params:
    def __init__(self, table):
        self.table = list(table)
        self.index = {p.name: i for i, p in enumerate(table)}
        self.values = {p.name: p.default for p in table}

    def __getitem__(self, name):
        return self.values[name]

    def set(self, name, field):
        """Set from a PARAM_SET's float field, decoded by the parameter's own type (as PX4
        does); returns the value stored, or None if the name is unknown. Out-of-range
        values are clamped to the parameter's bounds; non-finite ones are ignored."""
        p = self.table[self.index[name]] if name in self.index else None
        if p is None:
            return None
        value = decode_value(p.kind, field)
        if isinstance(value, float) and not math.isfinite(value):
            return self.values[name]
        value = min(max(value, p.lo), p.hi)
        self.values[name] = int(value) if p.kind == INT32 else float(value)
        return self.values[name]
