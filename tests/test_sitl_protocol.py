"""The emulator through its socket: `python -m sitl_plant.cli` as a process (fixture `sitl`),
a pymavlink client on 127.0.0.1 (udpout to the port sitl-plant listens on), MAVLink 2. One
test per rule of the wire protocol.

Timing is measured by the emulator's own clock (time_boot_ms of its telemetry), since under
--speed K it runs K times faster than the wall clock; every wait is bounded.
"""
import math
import os
import random
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"  # before pymavlink is imported: MAVLink 2

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from offboard.px4 import (ATT_BODY_RATES_IGNORE, ATT_THRUST_BODY_SET, ATT_THRUST_IGNORE,  # noqa: E402
                          MAIN_AUTO, MAIN_OFFBOARD, MAIN_POSCTL, SUB_AUTO_LAND, SUB_AUTO_LOITER, SUB_AUTO_RTL,
                          custom_mode, split_custom_mode)

ROOT = Path(__file__).resolve().parents[1]
ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED = (
    mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_TEMPORARILY_REJECTED, mav.MAV_RESULT_DENIED, mav.MAV_RESULT_UNSUPPORTED)
ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM
SET_INTERVAL = mav.MAV_CMD_SET_MESSAGE_INTERVAL
HOME_ALT_M = 488.0
HOVER_THRUST = 0.393
CONNECT_TIMEOUT_S = 15.0
WAIT_ACK_S = 2.0           # generous, the machine may be loaded (that the emulator acks in the same
                           # step it handles a command is tests/test_protocol.py's, on no clock)
SETPOINT_PERIOD_S = 0.01   # wall; at --speed 5 that is 20 Hz of emulator time
# Tests whose verdict hangs on an unbroken setpoint stream (no gap of 0.5 s of emulator
# time) run at --speed 2, so that a client or emulator stalled by a loaded machine for up
# to ~200 ms of wall time does not break the stream.
STREAM_SPEED = 2


def mode_of(hb):
    """(main, sub) PX4 custom mode of a HEARTBEAT."""
    return split_custom_mode(hb.custom_mode)


class Client:
    """A pymavlink client (GCS 255/190) of the emulator's UDP port. Remembers the latest
    emulator time seen (t_ms), the latest heartbeat and every STATUSTEXT."""

    def __init__(self, url, source_system=255, source_component=190):
        self.conn = mavutil.mavlink_connection(url, source_system=source_system,
                                               source_component=source_component)
        self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.t_ms = None
        self.hb = None
        self.texts = []
        self.counts = {}  # messages received from the emulator, by type

    @property
    def mav(self):
        return self.conn.mav

    def close(self):
        self.conn.close()

    def recv(self, timeout_s):
        m = self.conn.recv_match(blocking=True, timeout=max(timeout_s, 0.0))
        if m is None or m.get_type() == "BAD_DATA":
            return None
        if m.get_srcSystem() == 1:
            t = getattr(m, "time_boot_ms", None)
            if t is not None:
                self.t_ms = t if self.t_ms is None else max(self.t_ms, t)
            kind = m.get_type()
            self.counts[kind] = self.counts.get(kind, 0) + 1
            if kind == "HEARTBEAT":
                self.hb = m
            elif kind == "STATUSTEXT":
                self.texts.append(m.text)
        return m

    def wait(self, pred, timeout_s, every=None, period_s=SETPOINT_PERIOD_S):
        """First message m with pred(m) within timeout_s (wall), else None. every(): called
        each period_s meanwhile (a setpoint stream)."""
        deadline = time.monotonic() + timeout_s
        next_call = time.monotonic()
        while True:
            now = time.monotonic()
            if every is not None and now >= next_call:
                every()
                next_call = now + period_s
            if now >= deadline:
                return None
            slice_s = deadline - now if every is None else min(deadline, next_call) - now
            m = self.recv(min(slice_s, 0.05))
            if m is not None and pred(m):
                return m

    def wait_type(self, kind, timeout_s, cond=lambda m: True, **kw):
        return self.wait(lambda m: m.get_type() == kind and m.get_srcSystem() == 1 and cond(m), timeout_s, **kw)

    def pump(self, seconds, every=None):
        self.wait(lambda m: False, seconds, every=every)

    def pump_emu(self, seconds_emu, every=None, period_s=SETPOINT_PERIOD_S, timeout_s=10.0):
        """Read (and call every()) until the emulator's clock advanced by seconds_emu."""
        assert self.t_ms is not None
        end = self.t_ms + seconds_emu * 1000.0
        got = self.wait(lambda m: self.t_ms >= end, timeout_s, every=every, period_s=period_s)
        assert got is not None, "emulator clock did not advance"

    def hello(self):
        """A GCS heartbeat: the emulator answers every client it has heard from."""
        self.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def connect(self):
        hb = self.wait_type("HEARTBEAT", CONNECT_TIMEOUT_S, every=self.hello, period_s=0.5)
        assert hb is not None, "no heartbeat from the emulator"
        assert self.wait(lambda m: self.t_ms is not None, 5.0) is not None
        return hb

    def command(self, cmd, *params, timeout_s=WAIT_ACK_S, every=None, period_s=SETPOINT_PERIOD_S, retries=0):
        """COMMAND_LONG to 1/1; the COMMAND_ACK for it (or None)."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        for _ in range(retries + 1):
            self.mav.command_long_send(1, 1, cmd, 0, *p)
            ack = self.wait_type("COMMAND_ACK", timeout_s, cond=lambda m: m.command == cmd, every=every,
                                 period_s=period_s)
            if ack is not None:
                return ack
        return None

    def result(self, cmd, *params, **kw):
        ack = self.command(cmd, *params, **kw)
        assert ack is not None, f"no COMMAND_ACK for command {cmd}"
        return ack.result

    def set_mode(self, main, sub=0, **kw):
        return self.result(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, **kw)

    def wait_mode(self, main, sub=0, timeout_s=5.0, **kw):
        return self.wait_type("HEARTBEAT", timeout_s, cond=lambda m: mode_of(m) == (main, sub), **kw)

    def attitude_setpoint(self, thrust=HOVER_THRUST, type_mask=ATT_BODY_RATES_IGNORE, q=(1.0, 0.0, 0.0, 0.0)):
        self.mav.set_attitude_target_send(self.t_ms or 0, 1, 1, type_mask, list(q), 0.0, 0.0, 0.0, thrust)

    def set_param(self, name, value, kind):
        field = struct.unpack("<f", struct.pack("<i", int(value)))[0] if kind == mav.MAV_PARAM_TYPE_INT32 else value
        self.mav.param_set_send(1, 1, name.encode(), field, kind)
        return self.wait_type("PARAM_VALUE", 2.0, cond=lambda m: m.param_id == name)

    def set_interval(self, msg_id, interval_us):
        return self.result(SET_INTERVAL, msg_id, interval_us)


@pytest.fixture
def client():
    """client(proc, **kw) -> a connected Client (closed at teardown)."""
    made = []

    def make(proc, **kw):
        c = Client(proc.url, **kw)
        made.append(c)
        c.connect()
        return c

    yield make
    for c in made:
        try:
            c.close()
        except OSError:
            pass


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _yaw_quat(att_msg):
    y = att_msg.yaw
    return (math.cos(y / 2), 0.0, 0.0, math.sin(y / 2))


# ----------------------------------------------------------------------------- heartbeat

def test_heartbeat_identifies_a_px4_quadrotor_in_posctl(sitl, client):
    c = client(sitl("--speed", "5", "--loss", "0"))
    hb = c.wait_type("HEARTBEAT", 5.0)
    assert hb is not None
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == mav.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mav.MAV_AUTOPILOT_PX4
    assert hb.get_msgbuf()[0] == 0xFD            # MAVLink 2 framing
    assert hb.mavlink_version == 3
    assert hb.custom_mode == custom_mode(MAIN_POSCTL, 0)
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


# ----------------------------------------------------------------------------- offboard entry

def test_offboard_refused_without_prior_setpoints(sitl, client):
    c = client(sitl("--speed", STREAM_SPEED, "--loss", "0"))
    c.pump_emu(1.0)  # GPS fix
    # disarmed: OFFBOARD may be selected, but arming there needs the offboard signal
    assert c.set_mode(MAIN_OFFBOARD) == ACCEPTED
    assert c.result(ARM, 1) == DENIED
    assert c.set_mode(MAIN_POSCTL) == ACCEPTED
    assert c.result(ARM, 1) == ACCEPTED
    assert c.wait_type("HEARTBEAT", 2.0, cond=lambda m: m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
    assert c.set_mode(MAIN_OFFBOARD) == TEMPORARILY_REJECTED
    # a stream that ignores thrust does not count, however long
    ignore_thrust = lambda: c.attitude_setpoint(0.4, type_mask=ATT_THRUST_IGNORE)  # noqa: E731
    c.pump_emu(2.0, every=ignore_thrust)
    assert c.set_mode(MAIN_OFFBOARD, every=ignore_thrust) == TEMPORARILY_REJECTED
    c.pump_emu(0.6)  # that stream has no effect; make a clean start anyway
    # > 2 Hz for > 1 s (here 50 Hz for 1.5 s of emulator time)
    stream = lambda: c.attitude_setpoint(0.4)  # noqa: E731
    c.pump_emu(1.5, every=stream)
    assert c.set_mode(MAIN_OFFBOARD, every=stream) == ACCEPTED
    assert c.wait_mode(MAIN_OFFBOARD, every=stream) is not None
    assert c.result(ARM, 0, 21196, every=stream) == ACCEPTED  # forced: it may have lifted off


@pytest.mark.parametrize("rate_hz,expected", [(5.0, ACCEPTED), (1.5, TEMPORARILY_REJECTED)])
def test_offboard_needs_a_stream_faster_than_2_hz(sitl, client, rate_hz, expected):
    """With the user guide's one second of streaming asked for (SIM_OF_WARMUP_T = 1), a
    stream with gaps over 0.5 s never qualifies."""
    speed = STREAM_SPEED
    c = client(sitl("--speed", speed, "--loss", "0"))
    pv = c.set_param("SIM_OF_WARMUP_T", 1.0, mav.MAV_PARAM_TYPE_REAL32)
    assert pv is not None and pv.param_value == pytest.approx(1.0)
    c.pump_emu(1.0)
    assert c.result(ARM, 1) == ACCEPTED
    stream = lambda: c.attitude_setpoint(0.4)  # noqa: E731
    period_s = 1.0 / rate_hz / speed  # wall
    c.pump_emu(2.0, every=stream, period_s=period_s)
    assert c.set_mode(MAIN_OFFBOARD, every=stream, period_s=period_s) == expected
    assert c.result(ARM, 0, 21196, every=stream, period_s=period_s) == ACCEPTED


# ----------------------------------------------------------------------------- failsafe

@pytest.mark.parametrize("loss_t_s", [None, 0.2], ids=["default", "COM_OF_LOSS_T=0.2"])
def test_failsafe_after_offboard_loss(sitl, client, loss_t_s):
    c = client(sitl("--speed", "5", "--loss", "0", "--scenario", "paper-lissajous-calm"))
    assert c.set_interval(mav.MAVLINK_MSG_ID_HEARTBEAT, 20000) == ACCEPTED  # 50 Hz: 20 ms resolution
    expected_s = 0.5 + 1.0
    if loss_t_s is not None:
        pv = c.set_param("COM_OF_LOSS_T", loss_t_s, mav.MAV_PARAM_TYPE_REAL32)
        assert pv is not None and pv.param_value == pytest.approx(loss_t_s, abs=1e-6)
        expected_s = 0.5 + loss_t_s
    c.pump_emu(1.0)
    assert c.result(ARM, 1) == ACCEPTED
    assert c.result(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, HOME_ALT_M + 3.0) == ACCEPTED
    assert c.wait_type("LOCAL_POSITION_NED", 10.0, cond=lambda m: m.z < -2.7) is not None
    assert c.wait_mode(MAIN_AUTO, SUB_AUTO_LOITER, timeout_s=5.0) is not None
    att = c.wait_type("ATTITUDE", 2.0)
    q = _yaw_quat(att)
    sent = {}

    def stream():
        c.attitude_setpoint(HOVER_THRUST, q=q)
        sent["t_ms"] = c.t_ms

    c.pump_emu(1.5, every=stream)
    # entering OFFBOARD is not what this test is about: should a loaded machine have broken
    # the stream (100 ms of wall time at --speed 5), stream on and ask again
    for _ in range(3):
        if c.set_mode(MAIN_OFFBOARD, every=stream) == ACCEPTED:
            break
        c.pump_emu(1.2, every=stream)
    assert c.wait_mode(MAIN_OFFBOARD, every=stream) is not None
    c.pump_emu(1.0, every=stream)
    last_ms = sent["t_ms"]                       # then the stream stops
    texts_before = len(c.texts)
    hb = c.wait_type("HEARTBEAT", 5.0, cond=lambda m: mode_of(m) != (MAIN_OFFBOARD, 0))
    assert hb is not None, "still in OFFBOARD"
    left_s = (c.t_ms - last_ms) / 1000.0
    # COM_OBL_RC_ACT 0 (Position mode) with no RC: NAV_RCL_ACT 2, return (home is below: it lands)
    assert mode_of(hb) == (MAIN_AUTO, SUB_AUTO_RTL)
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert expected_s - 0.2 <= left_s <= expected_s + 0.5, f"left OFFBOARD {left_s:.3f} s after the last setpoint"
    c.pump(0.1)
    assert "Failsafe activated" in c.texts[texts_before:], c.texts[texts_before:]
    disarmed = c.wait_type("HEARTBEAT", 8.0, cond=lambda m: not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
    assert disarmed is not None, "did not land and disarm"


# ----------------------------------------------------------------------------- intervals

def _rate_hz(msgs):
    t = [m.time_boot_ms for m in msgs]
    return (len(t) - 1) / ((t[-1] - t[0]) / 1000.0)


def test_message_intervals_are_honoured(sitl, client):
    c = client(sitl("--speed", "5", "--loss", "0"))
    assert c.set_interval(mav.MAVLINK_MSG_ID_ATTITUDE, 5000) == ACCEPTED              # 200 Hz
    assert c.set_interval(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50000) == ACCEPTED   # 20 Hz
    assert c.set_interval(mav.MAVLINK_MSG_ID_HIGHRES_IMU, -1) == ACCEPTED             # off
    c.pump_emu(0.5)
    start_ms = c.t_ms
    got = {"ATTITUDE": [], "LOCAL_POSITION_NED": [], "HIGHRES_IMU": []}

    def note(m):
        if m.get_type() in got and m.get_srcSystem() == 1:
            got[m.get_type()].append(m)
        return c.t_ms >= start_ms + 8000

    assert c.wait(note, 25.0) is not None  # 8 s of emulator time
    assert _rate_hz(got["ATTITUDE"]) == pytest.approx(200.0, rel=0.10)
    assert _rate_hz(got["LOCAL_POSITION_NED"]) == pytest.approx(20.0, rel=0.10)
    assert got["HIGHRES_IMU"] == []
    assert c.set_interval(12345, 10000) != ACCEPTED       # no such message
    assert c.set_interval(mav.MAVLINK_MSG_ID_ATTITUDE, 0) == ACCEPTED  # back to the default
    c.pump_emu(0.3)
    start_ms = c.t_ms
    got["ATTITUDE"].clear()
    assert c.wait(note, 25.0) is not None
    assert _rate_hz(got["ATTITUDE"]) == pytest.approx(100.0, rel=0.10)


@pytest.mark.parametrize("msg_id,kind", [(mav.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
                                         (mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, "AUTOPILOT_VERSION")])
def test_request_message_gives_ack_and_message(sitl, client, msg_id, kind):
    c = client(sitl("--speed", "5", "--loss", "0"))
    if kind == "HOME_POSITION":  # streamed too: stop the stream, so what arrives was requested
        assert c.set_interval(msg_id, -1) == ACCEPTED
        c.pump_emu(0.5)
    got = []
    c.mav.command_long_send(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, msg_id, 0, 0, 0, 0, 0, 0)
    ack = c.wait(lambda m: (m.get_type() == kind and got.append(m)) or (
        m.get_type() == "COMMAND_ACK" and m.command == mav.MAV_CMD_REQUEST_MESSAGE), 1.0)
    assert ack is not None and ack.result == ACCEPTED
    msg = got[0] if got else c.wait_type(kind, 1.0)
    assert msg is not None, f"no {kind} after the request"
    if kind == "HOME_POSITION":
        assert msg.altitude == pytest.approx(HOME_ALT_M * 1000, abs=1)
        assert c.wait_type(kind, 1.0) is None  # exactly the one requested
    else:
        assert msg.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2


# ----------------------------------------------------------------------------- command acks

@pytest.mark.parametrize("sysid,compid", [(255, 190), (42, 77)])
def test_command_ack_is_addressed_back_to_the_sender(sitl, client, sysid, compid):
    c = client(sitl("--speed", "5", "--loss", "0"))
    c.mav.srcSystem, c.mav.srcComponent = sysid, compid
    for cmd, params in ((mav.MAV_CMD_REQUEST_MESSAGE, (mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION,)),
                        (ARM, (0,)), (31999, ())):
        ack = c.command(cmd, *params)
        assert ack is not None, f"no ack for {cmd}"
        assert (ack.target_system, ack.target_component) == (sysid, compid)
        if cmd == 31999:
            assert ack.result == UNSUPPORTED


@pytest.mark.parametrize("cmd,params", [
    (mav.MAV_CMD_DO_SET_MODE, (1, math.nan, 0)),
    (mav.MAV_CMD_REQUEST_MESSAGE, (math.nan,)),
    (SET_INTERVAL, (math.inf, 10000)),
], ids=["do_set_mode", "request_message", "set_message_interval"])
def test_command_with_non_numeric_parameter_is_still_acked(sitl, client, cmd, params):
    c = client(sitl("--speed", "5", "--loss", "0"))
    ack = c.command(cmd, *params)
    assert ack is not None, "no COMMAND_ACK"
    assert ack.result != ACCEPTED


def test_arm_with_nan_in_the_unused_parameters_is_accepted(sitl, client):
    """MAVSDK sends ARM with params 2-7 NaN; PX4 reads param2 == 21196 as a float compare."""
    c = client(sitl("--speed", "5", "--loss", "0"))
    c.pump_emu(1.0)  # GPS fix
    ack = c.command(ARM, 1, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan)
    assert ack is not None and ack.result == ACCEPTED


# ----------------------------------------------------------------------------- parameters

def test_parameters(sitl, client):
    c = client(sitl("--speed", "5", "--loss", "0"))
    c.mav.param_request_list_send(1, 1)
    params = {}
    counts, indices = set(), []

    def note(m):
        if m.get_type() == "PARAM_VALUE":
            counts.add(m.param_count)
            indices.append(m.param_index)
            params[m.param_id] = m
        return bool(counts) and len(indices) >= max(counts)

    assert c.wait(note, 3.0) is not None, f"only {len(indices)} parameters"
    c.pump(0.3)
    assert len(counts) == 1
    count = counts.pop()
    assert sorted(indices) == list(range(count))  # each exactly once
    assert len(params) == count
    for name in ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_RC_IN_MODE", "COM_RCL_EXCEPT", "NAV_DLL_ACT",
                 "NAV_RCL_ACT", "MPC_THR_HOVER", "MAV_1_MODE", "MAV_1_RATE"):
        assert name in params

    def int_of(m):
        return struct.unpack("<i", struct.pack("<f", m.param_value))[0]

    sys_id = params["MAV_SYS_ID"]
    assert sys_id.param_type == mav.MAV_PARAM_TYPE_INT32 and int_of(sys_id) == 1
    assert params["COM_RC_IN_MODE"].param_type == mav.MAV_PARAM_TYPE_INT32 and int_of(params["COM_RC_IN_MODE"]) == 3
    hover = params["MPC_THR_HOVER"]
    assert hover.param_type == mav.MAV_PARAM_TYPE_REAL32
    assert hover.param_value == pytest.approx(0.393, abs=0.005)

    echo = c.set_param("COM_OBL_RC_ACT", 4, mav.MAV_PARAM_TYPE_INT32)
    assert echo is not None
    assert echo.param_type == mav.MAV_PARAM_TYPE_INT32 and int_of(echo) == 4
    c.mav.param_request_read_send(1, 1, b"COM_OBL_RC_ACT", -1)
    read = c.wait_type("PARAM_VALUE", 2.0, cond=lambda m: m.param_id == "COM_OBL_RC_ACT")
    assert read is not None and int_of(read) == 4 and read.param_count == count
    c.mav.param_request_read_send(1, 1, b"", params["MPC_THR_HOVER"].param_index)
    read = c.wait_type("PARAM_VALUE", 2.0, cond=lambda m: m.param_id == "MPC_THR_HOVER")
    assert read is not None and read.param_value == pytest.approx(hover.param_value)


# ----------------------------------------------------------------------------- signing

KEY_HEX = "8f" * 16 + "3c" * 16
WRONG_HEX = "11" * 32


def _refused_count(texts):
    counts = [int(t.split()[1]) for t in texts if t.startswith("Signing:") and "refused" in t]
    return max(counts) if counts else 0


def test_signing(sitl, client):
    c = client(sitl("--speed", "5", "--loss", "0", "--signing-key", KEY_HEX))
    hb = c.wait_type("HEARTBEAT", 5.0)
    assert hb.get_msgbuf()[2] & mav.MAVLINK_IFLAG_SIGNED  # the emulator signs what it sends
    c.pump_emu(1.0)
    # unsigned: refused without an ack, and announced
    assert c.command(ARM, 1, timeout_s=1.0) is None
    c.pump(0.3)
    assert _refused_count(c.texts) == 1, c.texts
    # signed with the wrong key (another encoder, another component, through the same socket)
    bad = mav.MAVLink(None, srcSystem=255, srcComponent=191)
    bad.signing.secret_key = bytes.fromhex(WRONG_HEX)
    bad.signing.sign_outgoing = True
    bad.signing.timestamp = int((time.time() - 1420070400) * 100000)
    c.conn.write(bad.command_long_encode(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(bad))
    assert c.wait_type("COMMAND_ACK", 1.0) is None
    c.pump(0.3)
    assert _refused_count(c.texts) == 2, c.texts
    hb = c.wait_type("HEARTBEAT", 2.0)
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    # the right key
    c.conn.setup_signing(bytes.fromhex(KEY_HEX), sign_outgoing=True)
    assert c.result(ARM, 1) == ACCEPTED
    assert c.result(ARM, 0) == ACCEPTED
    assert c.result(31999) == UNSUPPORTED


# ----------------------------------------------------------------------------- fuzzing

def _frames(rng):
    """A few thousand hostile datagrams, each a list of bytes objects."""
    enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    valid = [
        enc.command_long_encode(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0).pack(enc),
        enc.command_long_encode(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(enc),
        enc.set_attitude_target_encode(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.5).pack(enc),
        enc.param_set_encode(1, 1, b"MPC_THR_HOVER", 0.5, 9).pack(enc),
        enc.param_request_read_encode(1, 1, b"COM_OF_LOSS_T", -1).pack(enc),
    ]
    out = []
    for _ in range(500):  # random bytes, some starting with the MAVLink 2 magic
        body = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 280)))
        out.append(b"\xfd" + body if rng.random() < 0.5 else body)
    for _ in range(400):  # truncated packets
        p = rng.choice(valid)
        out.append(p[:rng.randint(1, len(p) - 1)])
    for _ in range(400):  # bad CRC
        p = bytearray(rng.choice(valid))
        p[-1] ^= rng.randint(1, 255)
        out.append(bytes(p))
    cmd = valid[0]
    for _ in range(1000):  # mutated COMMAND_LONG
        p = bytearray(cmd)
        for _ in range(rng.randint(1, 4)):
            p[rng.randrange(len(p))] = rng.getrandbits(8)
        out.append(bytes(p))
    unknown_ids = [i for i in range(300, 20000) if i not in mav.mavlink_map] + [0xFFFFFF]
    for _ in range(300):  # unknown message ids, well framed with a CRC
        msg_id = rng.choice(unknown_ids)
        payload = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 40)))
        header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, 0, 255, 190, msg_id & 0xFFFF, msg_id >> 16)
        crc = mavutil.mavlink.x25crc(header[1:] + payload)
        crc.accumulate(bytes([rng.getrandbits(8)]))
        out.append(header + payload + struct.pack("<H", crc.crc))
    nan, inf = math.nan, math.inf
    hostile = [
        enc.set_attitude_target_encode(0, 1, 1, 7, [nan, nan, nan, nan], 0, 0, 0, 0.5),
        enc.set_attitude_target_encode(0, 1, 1, 7, [nan, 0, 0, 0], 0, 0, 0, 0.5),
        enc.set_attitude_target_encode(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, nan),
        enc.set_attitude_target_encode(0, 1, 1, 128, [1, 0, 0, 0], inf, -inf, nan, 0.5),
        enc.set_attitude_target_encode(0, 1, 1, 7, [0, 0, 0, 0], 0, 0, 0, 0.5),
        enc.set_attitude_target_encode(0, 1, 1, 7, [inf, inf, 0, 0], 0, 0, 0, inf),
        enc.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0, nan, nan, nan,
                                                 nan, nan, nan, nan, nan, nan, nan, nan),
        enc.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b0000101111111000,
                                                 0, 0, -3, 0, 0, 0, 0, 0, 0, nan, 0),
        enc.set_actuator_control_target_encode(0, 0, 1, 1, [nan, inf, -inf, nan, 0, 0, 0, 0]),
        enc.param_set_encode(1, 1, b"MPC_THR_HOVER", nan, 9),
        enc.param_set_encode(1, 1, b"COM_OF_LOSS_T", inf, 9),
        enc.command_long_encode(1, 1, mav.MAV_CMD_NAV_TAKEOFF, 0, nan, nan, nan, nan, nan, nan, nan),
        enc.command_long_encode(1, 1, SET_INTERVAL, 0, mav.MAVLINK_MSG_ID_ATTITUDE, nan, 0, 0, 0, 0, 0),
        enc.command_long_encode(1, 1, SET_INTERVAL, 0, nan, 1000, 0, 0, 0, 0, 0),
        enc.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, nan, inf, 0, 0, 0, 0),
        enc.command_int_encode(1, 1, 0, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, nan, nan, nan, nan, 0, 0, nan),
        enc.timesync_encode(0, -1),
    ]
    for i in range(300):
        out.append(hostile[i % len(hostile)].pack(enc))
    rng.shuffle(out)
    return out


@pytest.mark.parametrize("with_thrust_body", [False, True], ids=["fuzz", "type_mask 32"])
def test_fuzzed_input_does_not_stop_the_emulator(sitl, client, with_thrust_body):
    proc = sitl("--speed", "5", "--loss", "0")
    c = client(proc)
    rng = random.Random(1234)
    frames = _frames(rng)
    if with_thrust_body:  # a well-formed SET_ATTITUDE_TARGET with THRUST_BODY_SET (32)
        enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        mask = ATT_THRUST_BODY_SET | ATT_BODY_RATES_IGNORE
        frames.insert(len(frames) // 2, enc.set_attitude_target_encode(0, 1, 1, mask, [1, 0, 0, 0],
                                                                       0, 0, 0, 0.4).pack(enc))
    assert len(frames) >= 2900
    timesyncs = sum(1 for f in frames if f[7:10] == struct.pack("<I", mav.MAVLINK_MSG_ID_TIMESYNC)[:3])
    replies0 = c.counts.get("TIMESYNC", 0)
    for i in range(0, len(frames), 40):
        for f in frames[i:i + 40]:
            c.conn.write(f)
        c.pump(0.004)
    c.pump(0.5)
    assert proc.proc.poll() is None, proc.stop()[2][-2000:]
    # it did read the barrage: TIMESYNC requests among it were answered (not all: see
    # test_valid_datagram_after_a_malformed_one_is_read) ...
    assert 1 <= c.counts.get("TIMESYNC", 0) - replies0 <= timesyncs
    # ... and the well-formed messages it could not use are counted as link errors
    status = c.wait_type("SYS_STATUS", 2.0)
    assert status is not None and status.errors_comm > 0
    seen = c.wait_type("HEARTBEAT", 2.0)
    assert seen is not None, "heartbeats stopped"
    t0 = c.t_ms
    assert c.wait_type("HEARTBEAT", 2.0) is not None
    assert c.t_ms > t0
    assert c.result(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, retries=2) == ACCEPTED
    att = c.wait_type("ATTITUDE", 1.0)
    pos = c.wait_type("LOCAL_POSITION_NED", 1.0)
    assert att is not None and pos is not None
    assert all(math.isfinite(v) for v in (att.roll, att.pitch, att.yaw, att.rollspeed, att.pitchspeed, att.yawspeed))
    assert all(math.isfinite(v) for v in (pos.x, pos.y, pos.z, pos.vx, pos.vy, pos.vz))
    c.mav.param_request_read_send(1, 1, b"MPC_THR_HOVER", -1)
    hover = c.wait_type("PARAM_VALUE", 1.0, cond=lambda m: m.param_id == "MPC_THR_HOVER")
    assert hover is not None and math.isfinite(hover.param_value)
    assert proc.proc.poll() is None


def test_valid_datagram_after_a_malformed_one_is_read(sitl, client):
    c = client(sitl("--speed", "5", "--loss", "0"))
    enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    request = enc.timesync_encode(0, -1).pack(enc)
    rng = random.Random(5)
    replies0 = c.counts.get("TIMESYNC", 0)
    for i in range(20):
        garbage = b"\xfd" + bytes(rng.getrandbits(8) for _ in range(40)) if i % 2 else request[:9]
        c.conn.write(garbage)          # a datagram with a broken packet ...
        c.conn.write(request)          # ... then one with a whole, valid packet
        c.pump(0.02)
    c.pump(0.5)
    answered = c.counts.get("TIMESYNC", 0) - replies0
    assert answered >= 19, f"{answered} of 20 valid TIMESYNC requests answered"


# ----------------------------------------------------------------------------- speed

def test_speed_scales_emulator_time(sitl, client):
    """Through the socket, emulator time runs ahead of the wall, and never faster than
    --speed says (a loaded machine can only make it slip behind: how much is not asserted,
    the exact scaling is test_the_clock_loop_steps_speed_times_the_wall's)."""
    c = client(sitl("--speed", "5", "--loss", "0"))
    c.pump(0.2)
    t0_ms, w0 = c.t_ms, time.monotonic()
    c.pump(2.0)
    ratio = (c.t_ms - t0_ms) / 1000.0 / (time.monotonic() - w0)
    assert 0.0 < ratio <= 5.0 * 1.05


class FakeWall:
    """A wall clock for the emulator's loop: sleep() advances it; stops the loop at `until`."""

    def __init__(self, emu, until_s):
        self.t, self.emu, self.until = 100.0, emu, 100.0 + until_s

    def clock(self):
        return self.t

    def sleep(self, s):
        self.t += max(s, 1e-4)
        if self.t >= self.until:
            self.emu.stop = True


def _emulator(speed):
    from offboard.config import load_scenario
    from sitl_plant.server import Emulator
    # a UDP server on a port of its own that no client knows: nothing arrives, nothing is sent
    return Emulator(load_scenario("paper-lissajous-calm"), url="udpin:127.0.0.1:0", speed=speed)


@pytest.mark.parametrize("speed", [1.0, 5.0])
def test_the_clock_loop_steps_speed_times_the_wall(speed):
    emu = _emulator(speed)
    wall = FakeWall(emu, 2.0)
    emu.run(clock=wall.clock, sleep=wall.sleep)
    assert emu.t_s == pytest.approx(2.0 * speed, abs=0.003) and emu.slip_s == 0.0


def test_the_clock_loop_slips_rather_than_spiral():
    """A stall of the wall clock (1 s with nothing run): at most 50 ms of wall time is caught
    up at once, the rest slips (emulator time is not made up)."""
    emu = _emulator(5.0)
    wall = FakeWall(emu, 1.5)
    calls = []

    def stall_once(s):
        if not calls:
            wall.t += 1.0  # the first wait takes a second
        calls.append(s)
        wall.sleep(s)
    emu.run(clock=wall.clock, sleep=stall_once)
    assert emu.slip_s == pytest.approx(1.0 * 5.0 - 0.25, abs=0.003)  # 250 steps caught up of 5000
    assert emu.t_s == pytest.approx(1.5 * 5.0 - emu.slip_s, abs=0.003)


# ----------------------------------------------------------------------------- reconnect

def test_client_that_goes_away_and_comes_back(sitl, client):
    proc = sitl("--speed", "5", "--loss", "0")
    first = client(proc)
    assert first.result(ARM, 0) == ACCEPTED
    first.close()
    time.sleep(0.5)  # the emulator sends into a closed port meanwhile
    second = client(proc)  # a new socket (a port of its own) to the same emulator
    t0 = second.t_ms
    assert second.wait_type("HEARTBEAT", 2.0) is not None
    assert second.t_ms > t0
    assert second.result(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == ACCEPTED
    assert second.result(ARM, 1) == ACCEPTED
    assert proc.proc.poll() is None


# ----------------------------------------------------------------------------- process

def test_sigterm_ends_it_cleanly(sitl, client):
    proc = sitl("--speed", "5", "--loss", "0")
    client(proc)
    proc.proc.send_signal(signal.SIGTERM)
    try:
        out, err = proc.proc.communicate(timeout=5.0)
    except subprocess.TimeoutExpired:
        proc.proc.kill()
        proc.proc.communicate(timeout=5.0)
        pytest.fail("still running 5 s after SIGTERM")
    assert proc.proc.returncode == 0, err
    assert "stopped" in out
    assert "Traceback" not in err


@pytest.mark.parametrize("args", [
    ["--speed", "-1"], ["--signing-key", "xyz"], ["--scenario", "no-such-scenario"], ["--loss", "101"],
    ["--speed", "inf"],
    ["--latency-ms", "inf"], ["--mavlink", "udpin:127.0.0.1:99999"],
], ids=["speed -1", "signing-key xyz", "unknown scenario", "loss 101", "speed inf", "latency inf", "port 99999"])
def test_bad_arguments_exit_2_with_one_line(args):
    try:
        r = subprocess.run([sys.executable, "-m", "sitl_plant.cli", "--mavlink", "udpout:127.0.0.1:9", *args],
                           cwd=str(ROOT), env=_env(), capture_output=True, text=True, timeout=3.0)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{args}: still running after 3 s")
    assert r.returncode == 2, (r.returncode, r.stderr[-500:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("sitl-plant")


# ----------------------------------------------------------------------------- loss

def test_loss_drops_that_share_of_telemetry(sitl, client):
    # --loss 30 drops each outgoing packet with probability 0.3, independently: over 30 s of
    # emulator time 3000 ATTITUDE are sent at 100 Hz and the number received is binomial,
    # mean 2100, std sqrt(3000 * 0.3 * 0.7) = 25 = 1.2 % of the mean. A tolerance of +-5 %
    # (4 sigma) fails by chance about once in 16000 runs, and still tells 30 % loss from
    # 25 % or 35 % (+-7 % in rate). Loopback itself loses nothing at this rate (the client's
    # receive buffer is 4 MB; with --loss 0 the rate is 100.0 Hz).
    c = client(sitl("--speed", "10", "--loss", "30"))
    c.pump(0.2)
    start_ms = c.t_ms
    got = []

    def note(m):
        if m.get_type() == "ATTITUDE":
            got.append(m)
        return c.t_ms >= start_ms + 30000

    assert c.wait(note, 25.0) is not None
    span_s = (got[-1].time_boot_ms - got[0].time_boot_ms) / 1000.0
    rate = (len(got) - 1) / span_s
    assert rate == pytest.approx(70.0, rel=0.05), f"{rate:.1f} Hz received of 100 Hz"
