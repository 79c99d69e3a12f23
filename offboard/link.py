"""The companion's MAVLink link (pymavlink), MAVLink 2 throughout.

All I/O with the autopilot is here: connection, heartbeat, commands with acks and retries,
stream requests, parameters, setpoint messages, and the .tlog of everything sent and
received. Every wait is bounded and says what it waited for when it runs out.
Frames: what goes in and out of this module is NED/FRD, as on the wire; the flight code
converts with offboard.frames.

Every timeout is measured on `clock` (time.monotonic by default). The connection itself is
touched in three places only: _read (what has arrived), _wait (block until something may
have) and _writer (send bytes); another transport (a test's in-process link) replaces these
and keeps the protocol.
"""
import collections
import math
import struct
import sys
import time

from offboard import px4
from offboard.display import say
from offboard.transport import SERIAL_DEFAULT_BAUD, mav, open_connection, read_available

COMPANION_SYSTEM_ID = 1
COMPANION_COMPONENT_ID = mav.MAV_COMP_ID_ONBOARD_COMPUTER  # 191
DEFAULT_URL = "udpin:0.0.0.0:14540"


class LinkError(RuntimeError):
    """The link failed (timeout, refusal); the message is one line."""


class TlogWriter:
    """A .tlog as QGC and mavlogdump read it: each message as a big-endian uint64 of
    microseconds since the Unix epoch, then the packet. Flushed at least every second. It
    never raises once open: a full disk or a file limit ends the tlog with one line and the
    link sends on (the commands that hand the vehicle over or land it pass through here)."""

    def __init__(self, path):
        self.path = path
        self.file = open(path, "wb")
        self.last_flush = time.monotonic()

    def write(self, packet):
        if self.file is None:
            return
        try:
            self.file.write(struct.pack(">Q", int(time.time() * 1e6) & ~3) + bytes(packet))
            now = time.monotonic()
            if now - self.last_flush >= 1.0:
                self.file.flush()
                self.last_flush = now
        except OSError as exc:
            self._stop(exc)

    def close(self):
        if self.file is None:
            return
        try:
            self.file.flush()
        except OSError as exc:
            self._stop(exc)
            return
        self.file.close()
        self.file = None

    def _stop(self, exc):
        file, self.file = self.file, None
        try:
            file.close()
        except OSError:
            pass  # what did not reach the disk is lost either way
        say(f"offboard: the tlog {self.path} stopped: {exc}; the link goes on without it", sys.stderr)


class Link:
    def __init__(self, url=None, signing_key=None, tlog_path=None, baud=SERIAL_DEFAULT_BAUD, clock=time.monotonic):
        try:
            self.conn = open_connection(url or DEFAULT_URL, COMPANION_SYSTEM_ID, COMPANION_COMPONENT_ID, baud)
        except (OSError, ValueError, OverflowError) as exc:  # OverflowError: a port past 65535
            raise LinkError(f"cannot open {url or DEFAULT_URL}: {exc}") from None
        self._attach(self.conn.mav, self.conn.write, tlog_path, clock)
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=lambda m, i: False)

    def _attach(self, mav_obj, writer, tlog_path, clock):
        """The protocol's state over a MAVLink object (its parser and encoder) and a writer."""
        self.clock = clock
        self.mav = mav_obj
        self.mav.robust_parsing = True
        self._writer = writer
        self.mav.file = self  # every packet sent passes through write(), for the tlog
        self.tlog = TlogWriter(tlog_path) if tlog_path else None
        self._pending = collections.deque()
        self.target_system = 1
        self.target_component = 1
        self.last_heartbeat_sent = -math.inf

    # ------------------------------------------------------------------ raw

    def write(self, buf):
        if self.tlog:
            self.tlog.write(buf)
        self._writer(buf)

    def _read(self):
        """What has arrived, parsed, without blocking."""
        return read_available(self.conn)

    def _wait(self, timeout_s):
        """Block until input may have arrived, at most timeout_s."""
        self.conn.select(timeout_s)

    def recv(self, timeout_s=0.0):
        """The next message, or None after timeout_s. Malformed input is skipped."""
        deadline = self.clock() + timeout_s
        while True:
            if not self._pending:
                rx_wall = self.clock()
                for msg in self._read():
                    msg.rx_wall = rx_wall  # when it came off the socket, for latency figures
                    self._pending.append(msg)
            if self._pending:
                msg = self._pending.popleft()
                if self.tlog:
                    self.tlog.write(msg.get_msgbuf())
                return msg
            remaining = deadline - self.clock()
            if remaining <= 0:
                return None
            self._wait(min(remaining, 0.01))

    def close(self):
        if self.tlog:
            self.tlog.close()
            self.tlog = None
        try:
            self.conn.close()
        except OSError:
            pass

    # ------------------------------------------------------------------ protocol

    def heartbeat(self, now_s):
        """HEARTBEAT as an onboard controller, at 1 Hz (call as often as you like)."""
        if now_s - self.last_heartbeat_sent >= 1.0:
            self.mav.heartbeat_send(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                    mav.MAV_STATE_ACTIVE)
            self.last_heartbeat_sent = now_s

    def wait_autopilot(self, timeout_s, on_message=None):
        deadline = self.clock() + timeout_s
        while self.clock() < deadline:
            self.heartbeat(self.clock())
            msg = self.recv(0.1)
            if msg is None:
                continue
            if on_message:
                on_message(msg)
            if msg.get_type() == "HEARTBEAT" and msg.autopilot != mav.MAV_AUTOPILOT_INVALID:
                self.target_system, self.target_component = msg.get_srcSystem(), msg.get_srcComponent()
                return msg
        raise LinkError(f"no autopilot heartbeat within {timeout_s:g} s")

    # a lossy link loses requests and replies alike: short tries, several of them (3 s in all)
    REQUEST_TIMEOUT_S, REQUEST_TRIES = 0.5, 6

    def _request(self, send, match, timeout_s, retries, on_message):
        """send(attempt) until a message for which match(msg) holds arrives (returned), each
        try waiting timeout_s; None after `retries` tries. Others go to on_message."""
        for attempt in range(retries):
            send(attempt)
            deadline = self.clock() + timeout_s
            while self.clock() < deadline:
                msg = self.recv(0.05)
                if msg is None:
                    continue
                if match(msg):
                    return msg
                if on_message:
                    on_message(msg)
        return None

    def command(self, command, params=(), timeout_s=REQUEST_TIMEOUT_S, retries=REQUEST_TRIES, on_message=None):
        """COMMAND_LONG, resent until its COMMAND_ACK; returns MAV_RESULT. Other messages
        that arrive meanwhile go to on_message."""
        p = list(params) + [0.0] * (7 - len(params))
        ack = self._request(
            lambda attempt: self.mav.command_long_send(self.target_system, self.target_component, command, attempt, *p),
            lambda msg: msg.get_type() == "COMMAND_ACK" and msg.command == command, timeout_s, retries, on_message)
        if ack is None:
            raise LinkError(f"no COMMAND_ACK for command {command} after {retries} tries of {timeout_s:g} s")
        return ack.result

    def set_message_rate(self, name, rate_hz, on_message=None):
        msg_id = getattr(mav, f"MAVLINK_MSG_ID_{name}")
        result = self.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, 1e6 / rate_hz), on_message=on_message)
        if result != mav.MAV_RESULT_ACCEPTED:
            raise LinkError(f"the autopilot refused {name} at {rate_hz:g} Hz (MAV_RESULT {result})")

    def read_param(self, name, timeout_s=REQUEST_TIMEOUT_S, retries=REQUEST_TRIES, on_message=None):
        """A parameter's value (int32 parameters decoded from their bit pattern, as PX4 sends
        them), or raises LinkError."""
        msg = self._request(
            lambda attempt: self.mav.param_request_read_send(self.target_system, self.target_component,
                                                             name.encode(), -1),
            lambda msg: msg.get_type() == "PARAM_VALUE" and msg.param_id == name, timeout_s, retries, on_message)
        if msg is None:
            raise LinkError(f"parameter {name} not read within {retries} tries")
        return px4.param_from_wire(msg.param_type, msg.param_value)

    # ------------------------------------------------------------------ setpoints

    def send_attitude(self, time_boot_ms, q_ned_frd, thrust_norm, yaw_rate_frd=None):
        mask = px4.ATT_BODY_ROLL_RATE_IGNORE | px4.ATT_BODY_PITCH_RATE_IGNORE | (
            0 if yaw_rate_frd is not None else px4.ATT_BODY_YAW_RATE_IGNORE)
        self.mav.set_attitude_target_send(time_boot_ms, self.target_system, self.target_component, mask,
                                          list(q_ned_frd), 0.0, 0.0, yaw_rate_frd or 0.0, thrust_norm)

    def send_rates(self, time_boot_ms, rates_frd, thrust_norm):
        mask = px4.ATT_ATTITUDE_IGNORE  # body rates and thrust
        self.mav.set_attitude_target_send(time_boot_ms, self.target_system, self.target_component, mask,
                                          [1.0, 0.0, 0.0, 0.0], rates_frd[0], rates_frd[1], rates_frd[2], thrust_norm)

    def send_position(self, time_boot_ms, pos_ned, yaw_ned, vel_ned=None, acc_ned=None):
        """SET_POSITION_TARGET_LOCAL_NED: position and yaw, with the velocity and acceleration
        feedforward when given (None: their type_mask bits say ignore, the fields are zero)."""
        mask = px4.position_target_mask(velocity=vel_ned is not None, acceleration=acc_ned is not None)
        self.mav.set_position_target_local_ned_send(time_boot_ms, self.target_system, self.target_component,
                                                    mav.MAV_FRAME_LOCAL_NED, mask, *pos_ned,
                                                    *(vel_ned or (0.0, 0.0, 0.0)), *(acc_ned or (0.0, 0.0, 0.0)),
                                                    yaw_ned, 0.0)

    def send_torque(self, time_usec, torque_frd_norm, thrust_norm):
        controls = [torque_frd_norm[0], torque_frd_norm[1], torque_frd_norm[2], thrust_norm, 0.0, 0.0, 0.0, 0.0]
        self.mav.set_actuator_control_target_send(time_usec, 0, self.target_system, self.target_component, controls)

    # ------------------------------------------------------------------ telemetry of the companion

    def send_references(self, time_boot_ms, pos_ned, vel_ned, acc_ned, yaw_ned, q_ned_frd, thrust_norm):
        """The references of one position sample, for the tlog and whoever listens: a
        POSITION_TARGET_LOCAL_NED and an ATTITUDE_TARGET tagged with the sample's time
        (q_ned_frd None: no attitude reference, sent as 'attitude ignored').
        PX4 acts only on the SET_ forms of these; it ignores these two (mavlink_receiver
        has no handler for them), and so does the emulator."""
        self.mav.position_target_local_ned_send(time_boot_ms, mav.MAV_FRAME_LOCAL_NED, px4.position_target_mask(),
                                                *pos_ned, *vel_ned, *acc_ned, yaw_ned, 0.0)
        mask = px4.ATT_BODY_RATES_IGNORE | (px4.ATT_ATTITUDE_IGNORE if q_ned_frd is None else 0)
        thrust = thrust_norm if math.isfinite(thrust_norm) else 0.0
        self.mav.attitude_target_send(time_boot_ms, mask, list(q_ned_frd or (1.0, 0.0, 0.0, 0.0)), 0.0, 0.0, 0.0,
                                      thrust)  # rates unset

    def send_statustext(self, text, severity=mav.MAV_SEVERITY_INFO):
        self.mav.statustext_send(severity, text.encode()[:50])
