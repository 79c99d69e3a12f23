"""The emulator's MAVLink protocol (sitl_plant.protocol) with no socket and no clock: an
Emulator with no transport, its bytes parsed as a client would, messages handed to it as
the transport would after parsing. What the rules say about time is said in emulator time
(here: an ack leaves in the same call that handled its command, before any plant step)."""
import math
import os

os.environ["MAVLINK20"] = "1"  # before pymavlink is imported: MAVLink 2

import pytest  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from offboard.config import load_scenario  # noqa: E402
from sitl_plant.protocol import DEFAULT_INTERVALS  # noqa: E402
from sitl_plant.server import Emulator  # noqa: E402

ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM


class Wire:
    """What the emulator sends, parsed as a client's connection would parse it."""

    def __init__(self):
        self.parser = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        self.msgs = []

    def write(self, buf):
        self.msgs.extend(m for m in (self.parser.parse_buffer(bytes(buf)) or []) if m.get_type() != "BAD_DATA")

    def take(self, kind):
        out = [m for m in self.msgs if m.get_type() == kind]
        self.msgs = [m for m in self.msgs if m.get_type() != kind]
        return out


@pytest.fixture
def emu():
    wire = Wire()
    e = Emulator(load_scenario("paper-lissajous-calm"), out=wire)
    e.wire = wire
    return e


def command(sysid, compid, cmd, *params):
    p = [float(v) for v in params] + [0.0] * (7 - len(params))
    msg = mav.MAVLink_command_long_message(1, 1, cmd, 0, *p)
    encoder = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    return encoder.decode(bytearray(msg.pack(encoder)))  # as parsed off the wire: with its sender


@pytest.mark.parametrize("sysid,compid", [(255, 190), (42, 77)])
def test_command_ack_is_addressed_back_to_the_sender_at_once(emu, sysid, compid):
    for cmd, params, result in ((mav.MAV_CMD_REQUEST_MESSAGE, (mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION,), 0),
                                (ARM, (0,), 0), (31999, (), mav.MAV_RESULT_UNSUPPORTED)):
        t = emu.t_s
        emu.handle(command(sysid, compid, cmd, *params))
        acks = emu.wire.take("COMMAND_ACK")
        assert emu.t_s == t and len(acks) == 1, (cmd, acks)  # no emulator time passed
        ack = acks[0]
        assert (ack.command, ack.result) == (cmd, result)
        assert (ack.target_system, ack.target_component) == (sysid, compid)
    assert len(emu.wire.take("AUTOPILOT_VERSION")) == 1


@pytest.mark.parametrize("cmd,params", [
    (mav.MAV_CMD_DO_SET_MODE, (1, math.nan, 0)),
    (mav.MAV_CMD_REQUEST_MESSAGE, (math.nan,)),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (math.inf, 10000)),
], ids=["do_set_mode", "request_message", "set_message_interval"])
def test_command_with_non_numeric_parameter_is_still_acked(emu, cmd, params):
    emu.handle(command(255, 190, cmd, *params))
    acks = emu.wire.take("COMMAND_ACK")
    assert len(acks) == 1 and acks[0].result != mav.MAV_RESULT_ACCEPTED


def test_streams_at_their_intervals_on_emulator_time(emu):
    """Two seconds of plant steps: each default stream about 2 s / its interval times (an
    interval of 0: off until asked for, never sent)."""
    for _ in range(2000):
        emu.step()
    counts = {}
    for m in emu.wire.msgs:
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    for name, interval in DEFAULT_INTERVALS.items():
        expected = 2.0 / interval if interval else 0.0
        assert abs(counts.get(name, 0) - expected) <= max(1.0, 0.05 * expected), (name, counts.get(name), expected)


def test_set_message_interval_takes_effect_at_once(emu):
    for _ in range(500):
        emu.step()
    emu.handle(command(255, 190, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ALTITUDE, 1e6 / 50.0))
    assert emu.wire.take("COMMAND_ACK")[0].result == mav.MAV_RESULT_ACCEPTED
    emu.wire.msgs.clear()
    for _ in range(1000):
        emu.step()
    assert len(emu.wire.take("ALTITUDE")) == pytest.approx(50, abs=1)
    emu.handle(command(255, 190, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ALTITUDE, -1))
    emu.wire.msgs.clear()
    for _ in range(1000):
        emu.step()
    assert emu.wire.take("ALTITUDE") == []  # -1: stopped


def test_timesync_is_answered_with_the_arrival_time(emu):
    for _ in range(1234):
        emu.step()
    msg = mav.MAVLink_timesync_message(0, 42_000_000)
    emu.handle(msg)
    (reply,) = emu.wire.take("TIMESYNC")
    assert reply.ts1 == 42_000_000 and reply.tc1 == int(emu.t_s * 1e9)


def test_a_parameter_set_is_echoed_and_applied(emu):
    msg = mav.MAVLink_param_set_message(1, 1, b"SIM_WIND_GUST", 5.0, mav.MAV_PARAM_TYPE_REAL32)
    emu.handle(msg)
    (echo,) = emu.wire.take("PARAM_VALUE")
    assert echo.param_id == "SIM_WIND_GUST" and echo.param_value == 5.0
    assert emu.plant.wind.gust_max == 5.0


class Bytes:
    def __init__(self):
        self.frames = []

    def write(self, buf):
        self.frames.append(bytes(buf))


@pytest.mark.parametrize("name", [*DEFAULT_INTERVALS, "AUTOPILOT_VERSION"])
def test_the_streams_framer_writes_the_bytes_pymavlink_writes(name):
    """sitl_plant.protocol.Framer against pymavlink's own <message>_send, for every message a
    stream or a request sends: byte for byte, with the same sequence numbers and totals."""
    sink = Bytes()
    e = Emulator(load_scenario("paper-lissajous"), out=sink)
    for _ in range(2000):  # a GPS fix
        e.step()
    e.ap.arm_disarm(e.t_s, True)
    e.ap.takeoff(e.t_s, 2.5)
    for _ in range(3000):  # in the air, every field away from zero
        e.step()
    assert e.ap.armed and e.plant.x[2] > 1.0
    m = e.protocol.mav
    seq, packets, total = m.seq, m.total_packets_sent, m.total_bytes_sent
    sink.frames.clear()
    e.protocol.send_message(name)
    framed, after = sink.frames[:], (m.seq, m.total_packets_sent, m.total_bytes_sent)
    assert len(framed) == 1 and after == (seq + 1, packets + 1, total + len(framed[0]))
    sink.frames.clear()
    m.seq, m.total_packets_sent, m.total_bytes_sent = seq, packets, total
    m.send_callback, m.send_callback_args, m.send_callback_kwargs = (lambda *a, **k: None), (), {}  # pymavlink's path
    e.protocol.send_message(name)
    assert sink.frames == framed and (m.seq, m.total_packets_sent, m.total_bytes_sent) == after
    assert mav.MAVLink(None).decode(bytearray(framed[0])).get_type() == name
