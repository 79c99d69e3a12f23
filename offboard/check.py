"""`offboard check`: will offboard flight by this companion work on this autopilot, and fail safe?

Two halves, as in the flight code: `collect` talks to the autopilot (bounded waits, the same
stream requests as `fly`) and returns what it read and measured; `judge` is pure and turns
that into go / warn / no-go lines, each failing one with what to set and why. Tests pin
`judge` without a socket and `collect` against sitl-plant.

A no-go is a setting or a measurement that leaves a failure unhandled or handled too late
(an offboard-loss timeout over 2 s, a loss action that does nothing or drops the vehicle, a
stream slower than the loop needs, no 3D fix). What only matters with an RC bound is a
warning: real PX4 SITL with RC required but absent still armed and flew offboard.

Rates are measured over a window of the autopilot's own clock (time_boot_ms), so they are
the rates the loop sees at any emulator speed; byte rates are per second of that clock too.
"""
import math
import statistics
import time
from dataclasses import dataclass, field

from offboard import margins, px4
from offboard.config import ConfigError, load_controller, load_scenario
from offboard.link import LinkError, mav
from offboard.mission import ATTITUDE_RATE_HZ, POSITION_RATE_SETPOINTS, setpoint_rate_hz, stream_rates

GO, WARN, NO_GO = "GO", "WARN", "NO-GO"
OF_LOSS_T_MAX_S = 2.0
POSITION_MIN_HZ = 45.0                  # the position loop runs at 50 Hz
ATTITUDE_MIN_HZ = {"attitude": 20.0, "position": 20.0,  # logging and the position-loss clock only
                   "rates": 225.0, "torque": 225.0}  # the attitude loop runs on it (250 Hz)
ATTITUDE_TARGET_MIN_HZ = 20.0           # position: the log's attitude reference (a warning: flying needs it not)
ACCEL_MIN_HZ = 45.0                     # HIGHRES_IMU, asked at 50 Hz where the scenario is accel_aided
# the setpoint message of each interface, and the AUTOPILOT_VERSION capability that says it is taken
SETPOINT_MESSAGES = {"attitude": ("SET_ATTITUDE_TARGET", px4.CAP_SET_ATTITUDE_TARGET),
                     "rates": ("SET_ATTITUDE_TARGET", px4.CAP_SET_ATTITUDE_TARGET),
                     "torque": ("SET_ACTUATOR_CONTROL_TARGET", px4.CAP_SET_ACTUATOR_TARGET),
                     "position": ("SET_POSITION_TARGET_LOCAL_NED", px4.CAP_SET_POSITION_TARGET_LOCAL_NED)}
STATE_MIN_HZ = 2.0                      # EXTENDED_SYS_STATE, GPS_RAW_INT (asked at 5 Hz)
LINE_USE_MAX = 0.9                      # of a serial line's capacity, each way
RATE_CAP_BINDING = 0.85                 # measured bytes / MAV_1_RATE budget: the cap is thinning streams
RTT_WARN_MS = 40.0                      # the tuned position loop has little delay margin (README)
WINDOW_S = 2.0                          # of autopilot time
SKIP_S = 0.2                            # after the stream requests, before counting
WALL_LIMIT_S = 20.0                     # bound on the measuring window in wall time

REQUIRED_PARAMS = ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_RC_IN_MODE", "COM_RCL_EXCEPT", "NAV_DLL_ACT",
                   "NAV_RCL_ACT", "MAV_1_MODE", "MAV_1_RATE", "MPC_THR_HOVER")
OPTIONAL_PARAMS = ("MAV_1_CONFIG", "SER_TEL2_BAUD")


def params_needed(setpoint):
    """The parameters `check` must read for this interface (a missing one is a no-go)."""
    return REQUIRED_PARAMS + (px4.RATE_GAIN_PARAMS if setpoint == "rates" else ())


@dataclass
class Line:
    status: str
    item: str
    value: str
    note: str
    fix: str = ""


@dataclass
class Facts:
    """What `collect` read and measured; `judge` needs nothing else."""
    setpoint: str
    accel_aided: bool = False                      # the scenario's estimator: HIGHRES_IMU is needed
    autopilot: int = None
    sysid: int = None
    params: dict = field(default_factory=dict)     # name -> value, None if unreadable
    refused_streams: list = field(default_factory=list)
    rates_hz: dict = field(default_factory=dict)   # message type -> measured Hz (autopilot clock)
    position_gap_ms: float = None                  # the longest gap between position samples
    window_s: float = 0.0
    bytes_in_b_s: float = None                     # everything from the autopilot
    setpoint_bytes: int = 0                        # one setpoint message as sent
    serial_baud: int = None                        # our side, when the link is serial
    rtt_ms: list = field(default_factory=list)
    link_margin_deg: float = None                  # `torque` with a controller: its attitude loop over the round trip
    gps_fix: int = None
    satellites: int = None
    position_valid: bool = False
    home: bool = False
    prearm_ok: bool = None                         # None: the autopilot does not report it
    armed: bool = False                            # the autopilot's heartbeat
    landed_state: int = None                       # EXTENDED_SYS_STATE's MAV_LANDED_STATE, None: none came
    mode: tuple = (None, None)                     # the heartbeat's PX4 (main, sub) mode
    rc_present: bool = False
    capabilities: int = None
    version: str = None


# ----------------------------------------------------------------------------- judging (pure)

def judge(f):
    """The go / warn / no-go lines for these facts, in the order printed."""
    lines = []
    p = f.params
    lines.append(Line(GO if f.autopilot == mav.MAV_AUTOPILOT_PX4 else WARN, "autopilot",
                      f"{'PX4' if f.autopilot == mav.MAV_AUTOPILOT_PX4 else f'autopilot type {f.autopilot}'}"
                      f"{' ' + f.version if f.version else ''}, system {f.sysid}",
                      "" if f.autopilot == mav.MAV_AUTOPILOT_PX4 else "not PX4: the parameters checked are PX4's"))
    missing = [n for n in params_needed(f.setpoint) if p.get(n) is None]
    for name in missing:
        lines.append(Line(NO_GO, name, "unreadable", "could not be read: the checks that need it cannot be made",
                          "check the link and the firmware; PX4 >= 1.14 has every parameter checked here"))
    lines += _offboard_loss_lines(p)
    lines += _rc_and_link_lines(p, f.rc_present)
    lines += _interface_lines(f)
    lines += _stream_lines(f)
    lines += _budget_lines(f)
    lines += _position_lines(f)
    return lines


def _offboard_loss_lines(p):
    out = []
    t = p.get("COM_OF_LOSS_T")
    if t is not None:
        if t > OF_LOSS_T_MAX_S:
            out.append(Line(NO_GO, "COM_OF_LOSS_T", f"{t:g} s", f"the failsafe comes {0.5 + t:g} s after the last "
                            "setpoint: until then the autopilot flies the companion's last setpoint",
                            "set COM_OF_LOSS_T 1.0 (at most 2): a dead companion is handed over in 1.5 s"))
        else:
            out.append(Line(GO, "COM_OF_LOSS_T", f"{t:g} s", f"offboard loss handled {0.5 + t:g} s after the last setpoint"))
    act = p.get("COM_OBL_RC_ACT")
    if act is None:
        return out
    name = px4.COM_OBL_RC_ACT_NAMES.get(act, f"unknown ({act})")
    rc_mode, rcl_act = p.get("COM_RC_IN_MODE"), p.get("NAV_RCL_ACT")
    if act in (3, 4):
        out.append(Line(GO, "COM_OBL_RC_ACT", f"{act} ({name})", "acts with nobody at the sticks"))
    elif act == 5:
        out.append(Line(WARN, "COM_OBL_RC_ACT", f"{act} ({name})", "holds until someone acts (RC or GCS)",
                        "4 (Land) ends a lost-companion flight by itself"))
    elif act in (6, 7):
        out.append(Line(NO_GO, "COM_OBL_RC_ACT", f"{act} ({name})", "stops the motors in the air: a companion "
                        "hiccup drops the vehicle", "set COM_OBL_RC_ACT 4 (Land) or 3 (Return)"))
    elif act in (0, 1, 2):
        # PX4's failsafe (Failsafe::checkModeFallback): a pilot mode with the manual control
        # lost, or never there (COM_RC_IN_MODE 4), takes NAV_RCL_ACT's action instead
        if rcl_act == 0:
            out.append(Line(NO_GO, "COM_OBL_RC_ACT", f"{act} ({name})", "a pilot mode with NAV_RCL_ACT 0 (RC loss "
                            "disabled): with no pilot an offboard loss has no action of its own",
                            "set COM_OBL_RC_ACT 4 (Land)"))
        else:
            rcl = px4.NAV_LOSS_ACT_NAMES.get(rcl_act, f"unknown ({rcl_act})")
            pilot = "there is no RC (COM_RC_IN_MODE 4): " if rc_mode == 4 else "with an RC the pilot flies it; with none "
            out.append(Line(WARN, "COM_OBL_RC_ACT", f"{act} ({name})", f"a pilot mode: {pilot}PX4 falls through to the "
                            f"RC-loss action, NAV_RCL_ACT {rcl_act} ({rcl})", "4 (Land) says what happens without a pilot"))
    else:
        out.append(Line(NO_GO, "COM_OBL_RC_ACT", str(act), "not a known offboard-loss action",
                        "set COM_OBL_RC_ACT 4 (Land)"))
    return out


def _rc_and_link_lines(p, rc_present):
    """RC and GCS-link settings: they matter only with an RC bound or a GCS connected, so
    warnings at most (real PX4 SITL with RC required but absent still armed and flew offboard)."""
    out = []
    mode = p.get("COM_RC_IN_MODE")
    if mode is not None:
        name = px4.COM_RC_IN_MODE_NAMES.get(mode, "unknown")
        if mode == 4:
            out.append(Line(WARN, "COM_RC_IN_MODE", f"{mode} ({name})", "no RC at all: no RC kill switch",
                            "for a real flight bind an RC with a kill switch and set 0 (RC only) or 3"))
        elif not rc_present:
            out.append(Line(WARN, "COM_RC_IN_MODE", f"{mode} ({name})", "no RC seen (SYS_STATUS): PX4 flies offboard "
                            "without one, but nothing can kill the motors by hand", "bind an RC with a kill switch "
                            "before a real flight"))
        else:
            out.append(Line(GO, "COM_RC_IN_MODE", f"{mode} ({name})", "RC present"))
    exc = p.get("COM_RCL_EXCEPT")
    if exc is not None:
        bits = "+".join(n for b, n in ((1, "mission"), (2, "hold"), (4, "offboard"), (8, "external"),
                                       (16, "alt. cruise")) if exc & b) or "none"
        if exc & px4.RCL_EXCEPT_OFFBOARD or mode == 4:
            out.append(Line(GO, "COM_RCL_EXCEPT", f"{exc} ({bits})",
                            "RC loss does not end offboard" if exc & px4.RCL_EXCEPT_OFFBOARD else "no RC input: no RC loss"))
        else:
            hint = " (2 is Hold; offboard is bit 2, value 4)" if exc & px4.RCL_EXCEPT_HOLD else ""
            out.append(Line(WARN, "COM_RCL_EXCEPT", f"{exc} ({bits})", "losing a bound RC ends offboard with "
                            f"NAV_RCL_ACT{hint}", f"set COM_RCL_EXCEPT {exc | px4.RCL_EXCEPT_OFFBOARD} (the offboard bit, 4, added) "
                            "if the companion should fly on when the RC drops"))
    rcl = p.get("NAV_RCL_ACT")
    if rcl is not None:
        name = px4.NAV_LOSS_ACT_NAMES.get(rcl, "unknown")
        if rcl == 0:
            out.append(Line(WARN, "NAV_RCL_ACT", f"{rcl} ({name})", "losing a bound RC does nothing",
                            "set NAV_RCL_ACT 2 (Return) or 3 (Land)"))
        elif rcl in (5, 6):
            out.append(Line(WARN, "NAV_RCL_ACT", f"{rcl} ({name})", "losing a bound RC stops the motors in the air",
                            "set NAV_RCL_ACT 2 (Return) or 3 (Land) unless flight termination is required"))
        else:
            out.append(Line(GO, "NAV_RCL_ACT", f"{rcl} ({name})", "RC loss (with an RC bound) is handled"))
    dll = p.get("NAV_DLL_ACT")
    if dll is not None:
        name = px4.NAV_LOSS_ACT_NAMES.get(dll, "unknown")
        if dll == 0:
            out.append(Line(GO, "NAV_DLL_ACT", f"{dll} ({name})", "GCS link loss ignored; the companion's own loss "
                            "is COM_OBL_RC_ACT's"))
        else:
            out.append(Line(WARN, "NAV_DLL_ACT", f"{dll} ({name})", "with no GCS connected, PX4 >= 1.14 refuses to "
                            "arm or fails safe for a lost GCS link; with one, its loss ends offboard",
                            "set NAV_DLL_ACT 0 for a companion-only flight"))
    return out


def _interface_lines(f):
    out = []
    p = f.params
    config = p.get("MAV_1_CONFIG")
    if config is not None:
        if config == 0:
            out.append(Line(WARN, "MAV_1_CONFIG", "0 (disabled)", "the companion is on another MAVLink instance: "
                            "MAV_1_MODE/RATE below are not its port's", "wire the companion to TELEM2 and set "
                            "MAV_1_CONFIG 102"))
        else:
            out.append(Line(GO, "MAV_1_CONFIG", str(config), "TELEM2" if config == 102 else "a MAVLink port"))
    mode = p.get("MAV_1_MODE")
    if mode is not None:
        name = px4.MAV_MODE_NAMES.get(mode, "unknown")
        out.append(Line(GO if mode == 2 else WARN, "MAV_1_MODE", f"{mode} ({name})",
                        "the companion's stream set" if mode == 2 else "not onboard: its default streams differ "
                        "(the rates needed are measured below)", "" if mode == 2 else "set MAV_1_MODE 2 (onboard)"))
    hover = p.get("MPC_THR_HOVER")
    if hover is not None:
        if not 0.05 < hover < 0.95:
            out.append(Line(NO_GO, "MPC_THR_HOVER", f"{hover:.3f}", "not a usable hover thrust: fly refuses it",
                            "set this airframe's hover thrust (docs/real-x450.md: from a hover log)"))
        elif f.setpoint == "position":
            out.append(Line(GO, "MPC_THR_HOVER", f"{hover:.3f}", "the autopilot's own position controller flies on "
                            "it (PX4's hover-thrust estimator refines it); fly only logs thrust through it"))
        elif abs(hover - 0.5) < 1e-6:
            out.append(Line(WARN, "MPC_THR_HOVER", f"{hover:.3f}", "PX4's default, not a measured value: fly takes "
                            "off from it and refines the scale in flight", "fit it from a hover log "
                            "(docs/real-x450.md)"))
        else:
            out.append(Line(GO, "MPC_THR_HOVER", f"{hover:.3f}", "fly's thrust scale starts from it"))
    if f.setpoint == "rates" and not any(p.get(n) is None for n in px4.RATE_GAIN_PARAMS):
        gains = [p[f"MC_{axis}RATE_P"] * p[f"MC_{axis}RATE_K"] for axis in px4.PARAM_AXES]
        value = " / ".join(f"{g:g}" for g in gains)
        if all(g > 0.0 for g in gains):
            out.append(Line(GO, "MC_*RATE_P x K", value, "fly turns CISM's angular acceleration into rate setpoints "
                            "through these rate gains (roll / pitch / yaw)"))
        else:
            out.append(Line(NO_GO, "MC_*RATE_P x K", value, "a rate loop with no P gain cannot be asked for an "
                            "angular acceleration: fly refuses it", "set MC_*RATE_P and MC_*RATE_K positive (PX4's "
                            "defaults: P 0.15 / 0.15 / 0.2, K 1)"))
    msg, need = SETPOINT_MESSAGES[f.setpoint]
    if f.capabilities is None:
        out.append(Line(WARN, f"--setpoint {f.setpoint}", "unknown", "no AUTOPILOT_VERSION: support for "
                        f"{msg} not confirmed"))
    elif f.capabilities & need:
        out.append(Line(GO, f"--setpoint {f.setpoint}", msg, "supported (AUTOPILOT_VERSION capabilities)"))
    else:
        fix = "use --setpoint rates or attitude (PX4 >= 1.14 dropped it)" if f.setpoint == "torque" else \
            "update the firmware"
        out.append(Line(NO_GO, f"--setpoint {f.setpoint}", msg, "not supported by this autopilot", fix))
    return out


def _stream_lines(f):
    out = []
    for name in f.refused_streams:
        out.append(Line(NO_GO, name, "refused", "the autopilot refused SET_MESSAGE_INTERVAL for it",
                        "check the firmware (PX4 accepts it on every MAVLink port)"))
    needs = {"LOCAL_POSITION_NED": (POSITION_MIN_HZ, "the position loop runs on it (50 Hz)"),
             "ATTITUDE": (ATTITUDE_MIN_HZ[f.setpoint],
                          "the attitude loop runs on it (250 Hz)" if f.setpoint not in POSITION_RATE_SETPOINTS else
                          "for the log and the position-loss clock"),
             "EXTENDED_SYS_STATE": (STATE_MIN_HZ, "landed state"),
             "GPS_RAW_INT": (STATE_MIN_HZ, "GPS fix")}
    if f.setpoint == "position":
        needs["ATTITUDE_TARGET"] = (ATTITUDE_TARGET_MIN_HZ, "the log's attitude reference (the autopilot's own)")
    if f.accel_aided:
        needs["HIGHRES_IMU"] = (ACCEL_MIN_HZ, "the accelerometer aids the prediction (estimator.accel_aided)")
    cap_binding = _rate_cap_binding(f)
    for name, (minimum, why) in needs.items():
        hz = f.rates_hz.get(name, 0.0)
        value = f"{hz:.1f} Hz" + (f", gap {f.position_gap_ms:.0f} ms" if name == "LOCAL_POSITION_NED"
                                  and f.position_gap_ms is not None else "")
        if hz >= minimum:
            out.append(Line(GO, name, value, f">= {minimum:g} Hz needed: {why}"))
        else:
            fix = "raise MAV_1_RATE (see its line)" if cap_binding else \
                "a lossy or slow link: check the wiring, baud rate (SER_TEL2_BAUD) and radio"
            # without its attitude target a position flight flies as well; its log lacks roll_ref ...
            status = WARN if name == "ATTITUDE_TARGET" else NO_GO
            out.append(Line(status, name, value, f"below the {minimum:g} Hz needed: {why}", fix))
    return out


def _rate_cap_b_s(f):
    """The autopilot's MAVLink budget for this port [B/s], as PX4 derives it, or None (none)."""
    rate = f.params.get("MAV_1_RATE")
    if rate:
        return float(rate)
    baud = f.params.get("SER_TEL2_BAUD") or f.serial_baud
    return baud / 20.0 if f.serial_baud and baud else None


def _rate_cap_binding(f):
    cap = _rate_cap_b_s(f)
    return bool(cap and f.bytes_in_b_s is not None and f.bytes_in_b_s >= RATE_CAP_BINDING * cap)


def _loop_rates_hz(f):
    """The streams the loops fly on, with the least rate [Hz] each needs."""
    needs = [("LOCAL_POSITION_NED", POSITION_MIN_HZ), ("ATTITUDE", ATTITUDE_MIN_HZ[f.setpoint])]
    if f.accel_aided:
        needs.append(("HIGHRES_IMU", ACCEL_MIN_HZ))
    return needs


def _streams_short(f):
    return any(f.rates_hz.get(n, 0.0) < m for n, m in _loop_rates_hz(f))


def _budget_lines(f):
    out = []
    out_b_s = f.setpoint_bytes * setpoint_rate_hz(f.setpoint)
    rate_in = "n/a" if f.bytes_in_b_s is None else f"{f.bytes_in_b_s / 1000:.1f} kB/s"
    rate = f.params.get("MAV_1_RATE")
    cap = _rate_cap_b_s(f)
    if rate is not None:
        if cap is None:
            out.append(Line(GO, "MAV_1_RATE", f"{rate} (no limit on this link)", f"streams in {rate_in}"))
        else:
            use = f.bytes_in_b_s / cap if f.bytes_in_b_s is not None else 0.0
            value = f"{rate} B/s" if rate else f"0 (= baud/20 = {cap:.0f} B/s)"
            if _rate_cap_binding(f) and _streams_short(f):
                want = f.bytes_in_b_s * max(m / max(f.rates_hz.get(n, 0.0), 1.0) for n, m in _loop_rates_hz(f))
                out.append(Line(NO_GO, "MAV_1_RATE", value, f"streams in {rate_in}, {use:.0%} of it: PX4 slows every "
                                "stream to fit, below what the loop needs",
                                f"set MAV_1_RATE 0 (half the baud) or at least {math.ceil(want * 1.2 / 1000)}000"))
            elif _rate_cap_binding(f):
                out.append(Line(WARN, "MAV_1_RATE", value, f"streams in {rate_in}, {use:.0%} of it: near the limit",
                                "raise MAV_1_RATE, or ask for fewer streams"))
            else:
                out.append(Line(GO, "MAV_1_RATE", value, f"streams in {rate_in}, {use:.0%} of it"))
    sp = f"setpoints out {out_b_s / 1000:.1f} kB/s ({setpoint_rate_hz(f.setpoint):g} Hz x {f.setpoint_bytes} B)"
    if f.serial_baud:
        line_b_s = f.serial_baud / 10.0
        use_in = (f.bytes_in_b_s or 0.0) / line_b_s
        use_out = out_b_s / line_b_s
        status = NO_GO if max(use_in, use_out) > LINE_USE_MAX else GO
        out.append(Line(status, "serial line", f"{f.serial_baud} baud = {line_b_s / 1000:.1f} kB/s each way",
                        f"in {rate_in} ({use_in:.0%}), {sp} ({use_out:.0%})",
                        "" if status == GO else "raise SER_TEL2_BAUD and the companion's baud (921600), or ask "
                        "for fewer streams"))
    else:
        out.append(Line(GO, "link budget", "no line limit (UDP/TCP)", f"in {rate_in}, {sp}"))
    if f.rtt_ms:
        rtt = statistics.median(f.rtt_ms)
        out.append(Line(GO if rtt <= RTT_WARN_MS else WARN, "round trip", f"{rtt:.1f} ms (TIMESYNC, median of "
                        f"{len(f.rtt_ms)})", "the position loop's delay margin is small (README)" if rtt > RTT_WARN_MS
                        else "", "shorten the link (a wire, not a radio)" if rtt > RTT_WARN_MS else ""))
    else:
        out.append(Line(WARN, "round trip", "unknown", "no TIMESYNC reply"))
    if f.setpoint == "torque":
        out.append(_torque_link_line(f.link_margin_deg))
    return out


def _torque_link_line(margin_deg):
    """`torque` closes the companion's attitude loop over the link: its phase margin there."""
    item = "attitude loop over the link"
    if margin_deg is None:
        return Line(WARN, item, "not judged", "--setpoint torque closes the companion's attitude loop over this "
                    "link", "give --controller and --scenario (the vehicle) to judge it, as fly does in flight")
    if margin_deg < margins.TORQUE_LINK_MARGIN_MIN_DEG:
        return Line(NO_GO, item, f"{margin_deg:.0f} deg of phase margin with the round trip",
                    f"at least {margins.TORQUE_LINK_MARGIN_MIN_DEG:g}: fly would land at once",
                    "fly --setpoint attitude or rates, or a faster link")
    return Line(GO, item, f"{margin_deg:.0f} deg of phase margin with the round trip", "")


def _position_lines(f):
    out = []
    fix = f.gps_fix
    if fix is not None and fix >= 3:
        out.append(Line(GO, "GPS", f"fix type {fix}, {f.satellites} satellites", "3D fix"))
    else:
        out.append(Line(NO_GO, "GPS", "no GPS_RAW_INT" if fix is None else f"fix type {fix}, {f.satellites} satellites",
                        "no 3D fix: no position to fly offboard on", "wait for the fix outdoors, check the GPS"))
    out.append(Line(GO if f.position_valid else NO_GO, "local position", "valid" if f.position_valid else "none",
                    "LOCAL_POSITION_NED finite" if f.position_valid else "no finite LOCAL_POSITION_NED: the estimator "
                    "has no position", "" if f.position_valid else "wait for the estimator (GPS fix, EKF2 aligned)"))
    out.append(Line(GO if f.home else NO_GO, "home", "set" if f.home else "none", "HOME_POSITION" if f.home else
                    "no HOME_POSITION: no return point", "" if f.home else "wait for the fix; PX4 sets home on it"))
    if f.prearm_ok is not None:
        out.append(Line(GO if f.prearm_ok else NO_GO, "pre-arm checks", "pass" if f.prearm_ok else "fail",
                        "SYS_STATUS", "" if f.prearm_ok else "read the autopilot's STATUSTEXT / QGC's arming checks"))
    start, why_not = px4.fly_start(f.armed, f.landed_state, *f.mode)
    if start is None:
        out.append(Line(NO_GO, "vehicle", f"armed, MAV_LANDED_STATE {f.landed_state}, {px4.mode_name(*f.mode)}",
                        f"{why_not}: fly refuses it", f"land it, or hold it in the air in {px4.takeover_mode_names(' or ')}"))
    elif start == "air":
        out.append(Line(GO, "vehicle", f"in the air, {px4.mode_name(*f.mode)}", "fly takes it over where it is"))
    else:
        out.append(Line(GO, "vehicle", "armed on the ground" if f.armed else "disarmed", "fly takes off from here"))
    return out


def format_table(lines):
    w_item = max(len(x.item) for x in lines)
    w_value = max(len(x.value) for x in lines)
    rows = []
    for x in lines:
        rows.append(f"{x.status:<6} {x.item:<{w_item}}  {x.value:<{w_value}}  {x.note}".rstrip())
        if x.fix and x.status != GO:
            rows.append(f"{'':<6} {'':<{w_item}}  -> {x.fix}")
    return "\n".join(rows)


def verdict(lines):
    no_go = [x for x in lines if x.status == NO_GO]
    warn = [x for x in lines if x.status == WARN]
    if no_go:
        return False, f"NO-GO: {len(no_go)} line(s) ({', '.join(x.item for x in no_go)}), {len(warn)} warning(s)"
    return True, f"GO ({len(warn)} warning(s))"


# ----------------------------------------------------------------------------- collecting (I/O)

class _Observer:
    """Every message from the autopilot while checking: the facts that are not rates."""

    def __init__(self, facts):
        self.f = facts

    def __call__(self, msg):
        kind = msg.get_type()
        f = self.f
        if kind == "GPS_RAW_INT":
            f.gps_fix, f.satellites = msg.fix_type, msg.satellites_visible
        elif kind == "LOCAL_POSITION_NED":
            if all(map(math.isfinite, (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz))):
                f.position_valid = True
        elif kind == "HOME_POSITION":
            f.home = True
        elif kind == "SYS_STATUS":
            rc = mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
            f.rc_present = bool(msg.onboard_control_sensors_present & rc and msg.onboard_control_sensors_health & rc)
            pre = mav.MAV_SYS_STATUS_PREARM_CHECK
            if msg.onboard_control_sensors_present & pre:
                f.prearm_ok = bool(msg.onboard_control_sensors_health & pre)
        elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1 and msg.autopilot != mav.MAV_AUTOPILOT_INVALID:
            f.armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
            f.mode = px4.split_custom_mode(msg.custom_mode)
        elif kind == "EXTENDED_SYS_STATE":
            f.landed_state = msg.landed_state
        elif kind == "AUTOPILOT_VERSION":
            f.capabilities = msg.capabilities
            v = msg.flight_sw_version
            f.version = f"{v >> 24 & 0xFF}.{v >> 16 & 0xFF}.{v >> 8 & 0xFF}"


def _setpoint_size(link, setpoint):
    """Bytes of one setpoint message as this link sends it (header, CRC, signature if any)."""
    m = link.mav
    if setpoint == "torque":
        msg = m.set_actuator_control_target_encode(0, 0, 1, 1, [0.1] * 4 + [0.0] * 4)
    elif setpoint == "position":
        msg = m.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, px4.position_target_mask(),
                                                     *[0.1] * 11)
    else:
        msg = m.set_attitude_target_encode(0, 1, 1, 0, [1.0, 0.1, 0.1, 0.1], 0.1, 0.1, 0.1, 0.5)
    return len(msg.pack(m)) + (13 if m.signing.sign_outgoing else 0)


def collect(link, setpoint, serial_baud=None, accel_aided=False):
    f = Facts(setpoint=setpoint, serial_baud=serial_baud, accel_aided=accel_aided)
    observe = _Observer(f)
    hb = link.wait_autopilot(10.0, on_message=observe)
    f.autopilot, f.sysid = hb.autopilot, hb.get_srcSystem()
    for name, rate in stream_rates(setpoint, accel_aided).items():
        try:
            link.set_message_rate(name, rate, on_message=observe)
        except LinkError:
            f.refused_streams.append(name)
    for msg_id in (mav.MAVLINK_MSG_ID_HOME_POSITION, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION):
        try:
            link.command(mav.MAV_CMD_REQUEST_MESSAGE, (msg_id,), on_message=observe)
        except LinkError:
            pass  # judged from what arrives (no HOME_POSITION: no-go; no AUTOPILOT_VERSION: a warning)
    for name in params_needed(setpoint) + OPTIONAL_PARAMS:
        optional = name in OPTIONAL_PARAMS
        try:
            # an optional one (not every PX4 has it) gets two tries, a required one the link's default
            f.params[name] = (link.read_param(name, retries=2, on_message=observe) if optional
                              else link.read_param(name, on_message=observe))
        except LinkError:
            f.params[name] = None
    f.setpoint_bytes = _setpoint_size(link, setpoint)
    _measure(link, f, observe)
    return f


def _measure(link, f, observe):
    """Count each stream, and the bytes, over WINDOW_S of the autopilot's clock."""
    counts, nbytes, pos_stamps = {}, 0, []
    clock = t_start = t_end = None
    timesync_sent = {}
    next_timesync = 0.0
    wall_deadline = time.monotonic() + WALL_LIMIT_S
    while time.monotonic() < wall_deadline:
        now = time.monotonic()
        link.heartbeat(now)
        if now >= next_timesync and t_start is not None:
            ts1 = time.monotonic_ns()
            timesync_sent[ts1] = now
            link.mav.timesync_send(0, ts1)
            next_timesync = now + 0.2
        msg = link.recv(0.05)
        if msg is None:
            continue
        observe(msg)
        kind = msg.get_type()
        if kind == "TIMESYNC" and msg.tc1 != 0 and msg.ts1 in timesync_sent:
            f.rtt_ms.append((time.monotonic() - timesync_sent.pop(msg.ts1)) * 1000.0)
            continue
        stamp = getattr(msg, "time_boot_ms", None)
        if stamp is not None and msg.get_srcComponent() == link.target_component:
            clock = stamp if clock is None else max(clock, stamp)
            if t_start is None:
                t_start = clock + SKIP_S * 1000.0
                t_end = t_start + WINDOW_S * 1000.0
        if clock is None or clock < t_start or msg.get_srcSystem() != link.target_system:
            continue
        if clock >= t_end:
            break
        counts[kind] = counts.get(kind, 0) + 1
        nbytes += len(msg.get_msgbuf())
        if kind == "LOCAL_POSITION_NED":
            pos_stamps.append(msg.time_boot_ms)
    else:
        if t_start is None:
            raise LinkError(f"no timestamped telemetry within {WALL_LIMIT_S:g} s")
    span_s = ((min(clock, t_end) if clock is not None else t_start) - t_start) / 1000.0
    if span_s <= 0:
        raise LinkError(f"the autopilot's clock did not advance within {WALL_LIMIT_S:g} s")
    f.window_s = span_s
    f.rates_hz = {k: n / span_s for k, n in counts.items()}
    f.bytes_in_b_s = nbytes / span_s
    if len(pos_stamps) > 1:
        f.position_gap_ms = float(max(b - a for a, b in zip(pos_stamps, pos_stamps[1:])))


def run_check(args):
    """`offboard check`: prints the table; returns 0 (go), 1 (no-go); raises LinkError when
    the link cannot be opened (bad input)."""
    from offboard.link import DEFAULT_URL, Link
    from offboard.transport import serial_baud
    url = args.connect or DEFAULT_URL
    # what the flight will ask of the link beyond the interface's streams (ConfigError: bad input)
    scenario = load_scenario(args.scenario) if args.scenario is not None else None
    accel_aided = scenario is not None and scenario.estimator.accel_aided
    torque_law = None
    if args.controller is not None:
        if scenario is None:
            raise ConfigError("--controller needs --scenario: the vehicle whose model its attitude loop is judged on")
        torque_law = load_controller(args.controller)
    link = Link(url, signing_key=args.signing_key)
    try:
        try:
            facts = collect(link, args.setpoint, serial_baud=serial_baud(url), accel_aided=accel_aided)
        except LinkError as exc:
            print(f"offboard check: {url}: NO-GO: {exc}")
            return 1
    finally:
        link.close()
    if args.setpoint == "torque" and torque_law is not None and torque_law.attitude is not None and facts.rtt_ms:
        margin_at = margins.link_margin(torque_law, scenario.vehicle, 1.0 / ATTITUDE_RATE_HZ)
        facts.link_margin_deg = margin_at(statistics.median(facts.rtt_ms) / 1000.0)
    lines = judge(facts)
    ok, summary = verdict(lines)
    print(f"offboard check: {url}, --setpoint {args.setpoint}, {facts.window_s:.1f} s of autopilot time measured")
    print(format_table(lines))
    print(summary)
    return 0 if ok else 1
