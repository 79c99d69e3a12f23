"""The emulator's MAVLink protocol over its Autopilot, with no socket and no clock of its own.

Incoming messages (pymavlink objects, already parsed) are decoded into autopilot calls
(commands, setpoints, parameters, TIMESYNC) by `Protocol.handle`; telemetry streams, acks,
parameter values and STATUSTEXT are encoded by the MAVLink object it is given, whose file
receives the bytes: the emulator's transport (sitl_plant.transport), or a buffer in memory.
The streams are scheduled on the emulator's time (`vehicle.t_s`), as PX4 schedules them,
within the link's budget (MAV_1_RATE, or half a serial line's capacity).

`vehicle` is what the protocol reports on and acts through (sitl_plant.server.Emulator):
its t_s, ap (the Autopilot), params, battery, the published estimates (gps_valid, est_pos,
est_vel, att, rate, specific_force_frd), the last GPS sample (gps_pos, gps_vel), unix_at_boot,
and apply_param(name) for a parameter's effect outside the autopilot (the plant, the link).
"""
import inspect
import math
import operator
import struct

from offboard import frames
from offboard.px4 import (ATT_ATTITUDE_IGNORE, ATT_BODY_RATES_IGNORE, ATT_BODY_YAW_RATE_IGNORE, ATT_THRUST_BODY_SET, ATT_THRUST_IGNORE,
                          CAP_COMMAND_INT, CAP_MAVLINK2, CAP_PARAM_ENCODE_BYTEWISE, CAP_SET_ACTUATOR_TARGET,
                          CAP_SET_ATTITUDE_TARGET, CAP_SET_POSITION_TARGET_LOCAL_NED, POS_ACCELERATION_IGNORE,
                          POS_FORCE_SET, POS_POSITION_IGNORE, POS_VELOCITY_IGNORE, POS_YAW_IGNORE)
from offboard.transport import mav
from sitl_plant import autopilot as ap_mod
from sitl_plant import px4
from sitl_plant.autopilot import Setpoint
from sitl_plant.transport import SYSTEM_ID

HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M = 47.397742, 8.545594, 488.0  # PX4 SITL's default home
EARTH_RADIUS_M = 6378137.0

# Default stream intervals [s] (MAV_1_MODE onboard-like); SET_MESSAGE_INTERVAL changes them.
DEFAULT_INTERVALS = {
    "HEARTBEAT": 1.0, "SYS_STATUS": 1.0, "ATTITUDE": 0.01, "ATTITUDE_QUATERNION": 0.02,
    "LOCAL_POSITION_NED": 0.02, "GLOBAL_POSITION_INT": 0.02, "GPS_RAW_INT": 0.02,
    "HIGHRES_IMU": 0.02, "BATTERY_STATUS": 1.0, "EXTENDED_SYS_STATE": 0.2,
    "HOME_POSITION": 2.0, "ALTITUDE": 0.1, "SYSTEM_TIME": 1.0,
    "ATTITUDE_TARGET": 0.0,  # the onboard cascade's attitude target: off until asked for (PX4 onboard: 10 Hz)
}
MIN_INTERVAL_S = 0.004  # 250 Hz at most
# Streams PX4 sends at their rate whatever the link's budget (its const_rate streams).
CONST_RATE_STREAMS = ("HEARTBEAT",)
# Streams of a sensor's estimate go out with its fresh samples (as PX4 publishes them when
# the estimator updates), the others on the emulator clock.
SAMPLE_STREAMS = {"gps": ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "GPS_RAW_INT"),
                  "imu": ("ATTITUDE", "ATTITUDE_QUATERNION", "HIGHRES_IMU"),
                  "estimate": ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT")}  # an EKF-like one, at the IMU's steps
CLOCK_STREAMS = tuple(n for n in DEFAULT_INTERVALS if n not in SAMPLE_STREAMS["gps"] + SAMPLE_STREAMS["imu"])
MSG_IDS = {name: getattr(mav, f"MAVLINK_MSG_ID_{name}") for name in DEFAULT_INTERVALS}
MSG_IDS["AUTOPILOT_VERSION"] = mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION
MSG_NAMES = {v: k for k, v in MSG_IDS.items()}

CAPABILITIES = (CAP_MAVLINK2 | CAP_COMMAND_INT | CAP_PARAM_ENCODE_BYTEWISE | CAP_SET_ATTITUDE_TARGET
                | CAP_SET_POSITION_TARGET_LOCAL_NED | CAP_SET_ACTUATOR_TARGET)
SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
           | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_SENSOR_GPS
           | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
           | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
           | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | mav.MAV_SYS_STATUS_AHRS | mav.MAV_SYS_STATUS_SENSOR_BATTERY)
UNSIGNED_ALLOWED = {mav.MAVLINK_MSG_ID_HEARTBEAT, mav.MAVLINK_MSG_ID_RADIO_STATUS}


if getattr(mav, "mcrf4xx", None) is not None:  # pymavlink's CRC in native code (fastcrc)
    def _checksum(data, crc_extra):
        return mav.mcrf4xx(crc_extra, mav.mcrf4xx(data))
else:
    def _checksum(data, crc_extra):
        crc = mav.x25crc(data)
        crc.accumulate(crc_extra)
        return crc.crc


class Framer:
    """MAVLink 2 frames of pymavlink's message definitions, written as pymavlink's
    MAVLink.send writes them (the header, the payload in wire order with its trailing zeros
    trimmed, the CRC over both and the message's CRC extra) and counted on its MAVLink
    object (seq, totals): the same bytes (tests/test_protocol.py), for a fifth of the
    CPU per message. At --speed 50 the telemetry streams are the emulator's largest cost,
    and pymavlink's encoding most of theirs. With signing on, or a send callback set, a
    frame goes through pymavlink's own send."""

    HEADER = struct.Struct("<BBBBBBBHB")

    def __init__(self, mav_obj):
        self.mav = mav_obj
        self.specs = {}

    def spec(self, cls):
        """How to lay out cls's fields (in the order, and with the defaults, of pymavlink's
        <message>_send) on the wire."""
        params = list(inspect.signature(getattr(mav.MAVLink, cls.msgname.lower() + "_encode")).parameters.values())[1:]
        defaults = tuple(p.default for p in params if p.default is not inspect.Parameter.empty)
        wire = tuple((cls.fieldnames.index(name), n) for name, n in zip(cls.ordered_fieldnames, cls.array_lengths))
        if len(wire) > 1 and not any(n for _, n in wire):  # no arrays to flatten: one C call reorders
            wire = operator.itemgetter(*(i for i, _ in wire))
        spec = (cls.unpacker.pack, bytes((cls.crc_extra,)), cls.id & 0xFFFF, cls.id >> 16, wire, len(params), defaults)
        self.specs[cls] = spec
        return spec

    def send(self, cls, *fields):
        """As the MAVLink object's <message>_send(*fields)."""
        m = self.mav
        if m.signing.sign_outgoing or m.send_callback is not None:
            getattr(m, cls.msgname.lower() + "_send")(*fields)
            return
        pack, crc_extra, id_low, id_high, wire, n_fields, defaults = self.specs.get(cls) or self.spec(cls)
        if len(fields) < n_fields:
            fields = fields + defaults[len(defaults) - (n_fields - len(fields)):]
        if type(wire) is tuple:
            values = []
            for i, array_length in wire:
                if array_length:
                    values.extend(fields[i])
                else:
                    values.append(fields[i])
        else:
            values = wire(fields)
        payload = pack(*values).rstrip(b"\0") or b"\0"  # at least one byte, as MAVLink 2 keeps
        frame = self.HEADER.pack(253, len(payload), 0, 0, m.seq, m.srcSystem, m.srcComponent, id_low, id_high) + payload
        frame += _checksum(frame[1:], crc_extra).to_bytes(2, "little")
        m.file.write(frame)
        m.seq = (m.seq + 1) % 256
        m.total_packets_sent += 1
        m.total_bytes_sent += len(frame)


def allow_unsigned(mav_obj, msg_id):
    """With signing on, the unsigned messages still accepted (as PX4: heartbeats, radio status)."""
    return msg_id in UNSIGNED_ALLOWED


class Protocol:
    """Decode what arrives into autopilot calls; encode streams, acks and parameters.

    mav: the pymavlink MAVLink object that encodes (system 1, component 1); its file gets
    the bytes, counted here per stream. baud: the serial line's, None on a network link
    (no budget unless MAV_1_RATE sets one). signing: STATUSTEXT counts the refused messages
    (the MAVLink object's signing state). transport_errors(): the link's own error count,
    added to SYS_STATUS's errors_comm."""

    def __init__(self, vehicle, mav_obj, baud=None, signing=False, transport_errors=lambda: 0):
        self.vehicle = vehicle
        self.ap = vehicle.ap
        self.params = vehicle.params
        self.mav = mav_obj
        self.framer = Framer(mav_obj)
        self.sink = mav_obj.file
        mav_obj.file = self  # every byte encoded passes here: the streams' sizes
        self.baud = baud
        self.signing = signing
        self.transport_errors = transport_errors
        self.bytes_out = 0
        self.errors = 0  # messages that could not be used
        self.refused_announced = 0
        self.intervals = dict(DEFAULT_INTERVALS)
        self.next_due = {name: 0.0 for name in self.intervals}
        self.stream_bytes = {name: 40 for name in self.intervals}  # measured as each is sent
        self.rate_mult = 1.0
        self._clock_due = -math.inf  # no clock stream is due before this (a shortcut for each plant step)
        self._att_ned = (None, None, None)  # (the attitude sample, its NED/FRD quaternion, its Euler angles)

    def write(self, buf):
        self.bytes_out += len(buf)
        self.sink.write(buf)

    @property
    def t_s(self):
        return self.vehicle.t_s

    # ------------------------------------------------------------------ telemetry

    def data_rate_b_s(self):
        """The link's MAVLink budget [bytes per second of emulator time], as PX4 derives it:
        MAV_1_RATE, or when that is 0 half the line's capacity (baud/20) on a serial line; on
        UDP 0 is no limit (PX4 SITL's onboard link asks for 4 MB/s)."""
        rate = self.params["MAV_1_RATE"]
        if rate > 0:
            return float(rate)
        return self.baud / 20.0 if self.baud else math.inf

    def update_rate_mult(self):
        """PX4's stream rate multiplier (Mavlink::update_rate_mult): when the configured
        streams need more than the budget, every stream but the constant-rate ones is slowed
        by the same factor, so that they fit."""
        budget = self.data_rate_b_s()
        if math.isinf(budget):
            self.rate_mult = 1.0
            return
        const = sum(self.stream_bytes[n] / self.intervals[n] for n in CONST_RATE_STREAMS if self.intervals[n] > 0)
        scaled = sum(self.stream_bytes[n] / i for n, i in self.intervals.items()
                     if i > 0 and n not in CONST_RATE_STREAMS)
        self.rate_mult = 1.0 if scaled <= 0 else min(1.0, max((budget - const) / scaled, 0.001))

    def send_due_streams(self, fresh, t):
        """Clock streams whose interval is due, and sample streams (`fresh`: a new sample
        has just arrived) whose interval is due, at t [s] (the vehicle's time: its caller,
        stepping it every millisecond, has it at hand). A stream keeps its long-run rate
        exactly; a sample stream slower than its sensor skips samples, one faster sends each
        once."""
        clock_due = t + 1e-9 >= self._clock_due
        if not (fresh or clock_due):
            return
        for names in ((CLOCK_STREAMS, fresh) if clock_due else (fresh,)):
            for name in names:
                interval = self.intervals[name]
                if self.rate_mult != 1.0 and name not in CONST_RATE_STREAMS:
                    interval /= self.rate_mult
                if interval > 0 and t + 1e-9 >= self.next_due[name]:
                    self.next_due[name] = max(self.next_due[name] + interval, t - interval + 1e-6)
                    before = self.bytes_out
                    self.send_message(name)
                    self.stream_bytes[name] = self.bytes_out - before
        if clock_due:
            self._clock_due = min((self.next_due[n] for n in CLOCK_STREAMS if self.intervals[n] > 0),
                                  default=math.inf)

    def attitude_ned(self):
        """The published attitude in NED/FRD: (quaternion, Euler angles), worked out once per
        IMU sample for the three streams that send it."""
        att = self.vehicle.att
        if self._att_ned[0] is not att:
            q = frames.quat_enu_flu_to_ned_frd(frames.euler_to_quat(*att))
            self._att_ned = (att, q, frames.quat_to_euler(q))
        return self._att_ned[1:]

    def send_message(self, name):
        send = self.framer.send
        a = self.ap
        v = self.vehicle
        if name == "ATTITUDE" or name == "ATTITUDE_QUATERNION":
            q, euler = self.attitude_ned()
            rates = frames.flu_to_frd(*v.rate)
            if name == "ATTITUDE":
                send(mav.MAVLink_attitude_message, v.time_boot_ms(), *euler, *rates)
            else:
                send(mav.MAVLink_attitude_quaternion_message, v.time_boot_ms(), *q, *rates)
        elif name == "LOCAL_POSITION_NED":
            send(mav.MAVLink_local_position_ned_message, v.time_boot_ms(),
                 *frames.enu_to_ned(*v.est_pos), *frames.enu_to_ned(*v.est_vel))
        elif name == "GLOBAL_POSITION_INT" or name == "GPS_RAW_INT":
            pos, vel = (v.est_pos, v.est_vel) if name == "GLOBAL_POSITION_INT" else (v.gps_pos, v.gps_vel)
            lat, lon, alt = geodetic(pos)
            vn, ve, vd = frames.enu_to_ned(*vel)
            if name == "GLOBAL_POSITION_INT":
                _, _, yaw_ned = self.attitude_ned()[1]
                hdg = int(round(math.degrees(yaw_ned) % 360.0 * 100)) % 36000
                send(mav.MAVLink_global_position_int_message, v.time_boot_ms(), lat, lon, int(alt * 1000),
                     int(v.est_pos[2] * 1000), int(vn * 100), int(ve * 100), int(vd * 100), hdg)
            else:
                fix = 3 if v.gps_valid else 0
                cog = int(round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100)) % 36000
                send(mav.MAVLink_gps_raw_int_message, v.time_usec(), fix, lat, lon, int(alt * 1000), 80, 120,
                     int(math.hypot(vn, ve) * 100), cog, 14 if v.gps_valid else 0)
        elif name == "HIGHRES_IMU":
            fx, fy, fz = v.specific_force_frd
            send(mav.MAVLink_highres_imu_message, v.time_usec(), fx, fy, fz, *frames.flu_to_frd(*v.rate),
                 0.2, 0.0, 0.4, 1013.25 - v.est_pos[2] * 0.12, 0.0, HOME_ALT_M + v.est_pos[2], 25.0, 0x1FFF)
        elif name == "HEARTBEAT":
            status = mav.MAV_STATE_CRITICAL if a.failsafe_since_s is not None else (
                mav.MAV_STATE_ACTIVE if a.armed else mav.MAV_STATE_STANDBY)
            send(mav.MAVLink_heartbeat_message, mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4,
                 px4.base_mode(a.mode, a.armed), px4.custom_mode(a.mode), status)
        elif name == "SYS_STATUS":
            health = SENSORS if v.gps_valid else SENSORS & ~mav.MAV_SYS_STATUS_SENSOR_GPS
            present = SENSORS | mav.MAV_SYS_STATUS_PREARM_CHECK
            if v.gps_valid and a.pos is not None:
                health |= mav.MAV_SYS_STATUS_PREARM_CHECK
            b = v.battery
            send(mav.MAVLink_sys_status_message, present, present, health, 200, int(b.cell_v * b.CELLS * 1000),
                 int(b.current_a * 100), int(b.remaining * 100), 0, self.errors + self.transport_errors(), 0, 0, 0, 0)
        elif name == "BATTERY_STATUS":
            b = v.battery
            cells = [int(b.cell_v * 1000)] * b.CELLS + [65535] * (10 - b.CELLS)
            send(mav.MAVLink_battery_status_message, 0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO,
                 32767, cells, int(b.current_a * 100), int(b.used_mah), -1, int(b.remaining * 100))
        elif name == "EXTENDED_SYS_STATE":
            send(mav.MAVLink_extended_sys_state_message, mav.MAV_VTOL_STATE_UNDEFINED, a.landed_state())
        elif name == "HOME_POSITION":
            send(mav.MAVLink_home_position_message, int(HOME_LAT_DEG * 1e7), int(HOME_LON_DEG * 1e7),
                 int(HOME_ALT_M * 1000), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, v.time_usec())
        elif name == "ALTITUDE":
            z = v.est_pos[2]
            send(mav.MAVLink_altitude_message, v.time_usec(), HOME_ALT_M + z, HOME_ALT_M + z, z, z, math.nan, -1.0)
        elif name == "ATTITUDE_TARGET":
            target = a.ctrl.target
            if target is not None and a.armed:  # as PX4, which publishes it once its controllers run
                q = frames.quat_enu_flu_to_ned_frd(frames.euler_to_quat(target.roll, target.pitch, target.yaw))
                send(mav.MAVLink_attitude_target_message, v.time_boot_ms(), ATT_BODY_RATES_IGNORE, q, 0.0, 0.0, 0.0,
                     min(max(target.thrust_n / a.thrust_max_n, 0.0), 1.0))
        elif name == "SYSTEM_TIME":
            send(mav.MAVLink_system_time_message, int((v.unix_at_boot + self.t_s) * 1e6), v.time_boot_ms())
        elif name == "AUTOPILOT_VERSION":
            send(mav.MAVLink_autopilot_version_message, CAPABILITIES, (1 << 24) | (15 << 16) | (0 << 8) | 0xFF,
                 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0011, 0x5E17)

    def announce(self):
        """The autopilot's events as STATUSTEXT; with signing, how many messages were refused."""
        for severity, text in self.ap.events:
            self.mav.statustext_send(severity, text[:50].encode())
        self.ap.events.clear()
        if self.signing:
            refused = self.mav.signing.reject_count
            if refused > self.refused_announced:
                self.mav.statustext_send(ap_mod.SEVERITY_WARNING,
                                         f"Signing: {refused} unsigned or bad messages refused".encode())
                self.refused_announced = refused

    # ------------------------------------------------------------------ input

    def handle(self, msg):
        kind = msg.get_type()
        handler = getattr(self, "on_" + kind.lower(), None)
        if handler is None:
            return
        target = getattr(msg, "target_system", SYSTEM_ID)
        if target not in (0, SYSTEM_ID):
            return
        try:
            handler(msg)
        except Exception:  # noqa: BLE001 - a message we cannot use must never stop the emulator
            self.errors += 1

    def ack(self, msg, command, result):
        self.mav.command_ack_send(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def on_command_long(self, msg):
        self.command(msg, msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                        msg.param5, msg.param6, msg.param7))

    def on_command_int(self, msg):
        self.command(msg, msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                        msg.x, msg.y, msg.z))

    def command(self, msg, cmd, p):
        try:
            self._command(msg, cmd, p)
        except (ValueError, OverflowError):  # e.g. int(nan) where a mode or an id is due
            self.ack(msg, cmd, ap_mod.MAV_RESULT_DENIED)

    def _command(self, msg, cmd, p):
        a, t = self.ap, self.t_s
        if cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            # param2 is NaN from MAVSDK: compare as PX4 does, as a float (NaN is never equal)
            result = a.arm_disarm(t, p[0] > 0.5, force=p[1] == float(ap_mod.FORCE_DISARM_MAGIC))
        elif cmd == mav.MAV_CMD_DO_SET_MODE:
            result = a.request_mode(t, px4.mode_from_custom(p[1], p[2])) if int(p[0]) & 1 else \
                ap_mod.MAV_RESULT_UNSUPPORTED
        elif cmd == mav.MAV_CMD_NAV_TAKEOFF:
            result = a.takeoff(t, p[6] - HOME_ALT_M if math.isfinite(p[6]) else math.nan)
        elif cmd == mav.MAV_CMD_NAV_LAND:
            result = a.land(t)
        elif cmd == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            result = a.request_mode(t, "AUTO.RTL")
        elif cmd == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self.set_interval(int(p[0]), p[1])
        elif cmd == mav.MAV_CMD_REQUEST_MESSAGE:
            name = MSG_NAMES.get(int(p[0]))
            result = ap_mod.MAV_RESULT_ACCEPTED if name else ap_mod.MAV_RESULT_UNSUPPORTED
            self.ack(msg, cmd, result)
            if name:
                self.send_message(name)
            return
        elif cmd == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self.ack(msg, cmd, ap_mod.MAV_RESULT_ACCEPTED)
            self.send_message("AUTOPILOT_VERSION")
            return
        else:
            result = ap_mod.MAV_RESULT_UNSUPPORTED
        self.ack(msg, cmd, result)

    def set_interval(self, msg_id, interval_us):
        name = MSG_NAMES.get(msg_id)
        if name is None or name == "AUTOPILOT_VERSION" or not math.isfinite(interval_us):
            return ap_mod.MAV_RESULT_UNSUPPORTED
        if interval_us < 0:
            self.intervals[name] = 0.0  # -1: stop the stream
        elif interval_us == 0:
            self.intervals[name] = DEFAULT_INTERVALS[name]
        else:
            self.intervals[name] = max(interval_us * 1e-6, MIN_INTERVAL_S)
        self.next_due[name] = self.t_s
        self._clock_due = -math.inf
        return ap_mod.MAV_RESULT_ACCEPTED

    def on_set_attitude_target(self, msg):
        mask = msg.type_mask
        if mask & ATT_THRUST_IGNORE:  # PX4 does not count it as an offboard signal
            return
        if mask & ATT_THRUST_BODY_SET:  # thrust_body: normalized, along FRD -z (a MAVLink extension field)
            body = getattr(msg, "thrust_body", None)
            if body is None:
                return
            thrust = -body[2]
        else:
            thrust = msg.thrust
        values = list(msg.q) + [msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate, thrust]
        if not all(math.isfinite(v) for v in values):
            return
        thrust = min(max(thrust, 0.0), 1.0)
        rates_flu = frames.frd_to_flu(msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate)
        if mask & ATT_ATTITUDE_IGNORE:  # body rates
            sp = Setpoint("rates", self.t_s, rates=rates_flu, thrust_norm=thrust)
        else:
            q = frames.quat_ned_frd_to_enu_flu(tuple(msg.q))
            roll, pitch, yaw = frames.quat_to_euler(q)
            sp = Setpoint("attitude", self.t_s, roll=roll, pitch=pitch, yaw=yaw, thrust_norm=thrust,
                          yaw_rate_ff=0.0 if mask & ATT_BODY_YAW_RATE_IGNORE else rates_flu[2])
        self.ap.on_setpoint(sp)

    def on_set_position_target_local_ned(self, msg):
        if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
            return
        mask = msg.type_mask
        pos = None if mask & POS_POSITION_IGNORE == POS_POSITION_IGNORE else frames.ned_to_enu(msg.x, msg.y, msg.z)
        vel = None if mask & POS_VELOCITY_IGNORE == POS_VELOCITY_IGNORE else frames.ned_to_enu(msg.vx, msg.vy, msg.vz)
        # an acceleration (a force, with FORCE_SET, PX4 does not take) only when its bits say so
        acc = None if mask & POS_ACCELERATION_IGNORE == POS_ACCELERATION_IGNORE or mask & POS_FORCE_SET \
            else frames.ned_to_enu(msg.afx, msg.afy, msg.afz)
        yaw = None if mask & POS_YAW_IGNORE else frames.yaw_ned_to_enu(msg.yaw)
        if pos is None and vel is None:
            return
        if not all(math.isfinite(v) for v in (pos or ()) + (vel or ()) + (acc or ())):
            return
        self.ap.on_setpoint(Setpoint("position", self.t_s, pos=pos, vel=vel, acc=acc, yaw=yaw))

    def on_set_actuator_control_target(self, msg):
        if msg.group_mlx != 0:
            return
        c = list(msg.controls[:4])
        if not all(math.isfinite(v) for v in c):
            return
        torque = tuple(min(max(v, -1.0), 1.0) for v in frames.frd_to_flu(c[0], c[1], c[2]))
        self.ap.on_setpoint(Setpoint("torque", self.t_s, torque_norm=torque, thrust_norm=min(max(c[3], 0.0), 1.0)))

    def on_heartbeat(self, msg):
        if msg.type == mav.MAV_TYPE_GCS:  # PX4's data link is the ground station's heartbeat only
            self.ap.on_gcs_heartbeat(self.t_s)

    def on_manual_control(self, msg):
        self.ap.on_manual_control(self.t_s)

    def on_timesync(self, msg):
        if msg.tc1 == 0:
            self.mav.timesync_send(int(self.t_s * 1e9), msg.ts1)

    def on_param_request_list(self, msg):
        for i in range(len(self.params.table)):
            self.send_param(i)

    def on_param_request_read(self, msg):
        if msg.param_index >= 0:
            if msg.param_index < len(self.params.table):
                self.send_param(msg.param_index)
            return
        name = _param_name(msg.param_id)
        if name in self.params.index:
            self.send_param(self.params.index[name])

    def on_param_set(self, msg):
        name = _param_name(msg.param_id)
        value = self.params.set(name, msg.param_value)
        if value is None:
            return
        self.apply_param(name)
        self.send_param(self.params.index[name])

    def send_param(self, index):
        p = self.params.table[index]
        self.mav.param_value_send(p.name.encode(), px4.encode_value(p.kind, self.params[p.name]),
                                  p.kind, len(self.params.table), index)

    def apply_param(self, name):
        """A parameter's effect: the onboard gains and the stream budget here, the rest
        (the plant, the link) by the vehicle."""
        if name in px4.CASCADE_PARAMS:  # the onboard loops fly the new value at once
            self.ap.cascade_params_changed(name)
        if name == "MAV_1_RATE":
            self.update_rate_mult()
        self.vehicle.apply_param(name)


_EAST_RADIUS_M = EARTH_RADIUS_M * math.cos(math.radians(HOME_LAT_DEG))  # of the circle of latitude at home


def geodetic(pos_enu):
    """Flat-earth lat/lon [1e7 deg] and altitude AMSL [m] of a local ENU position."""
    lat = HOME_LAT_DEG + math.degrees(pos_enu[1] / EARTH_RADIUS_M)
    lon = HOME_LON_DEG + math.degrees(pos_enu[0] / _EAST_RADIUS_M)
    return int(round(lat * 1e7)), int(round(lon * 1e7)), HOME_ALT_M + pos_enu[2]


def _param_name(raw):
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]
