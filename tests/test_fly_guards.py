"""`offboard fly`'s guards that need no flight: the attitude-swing watch, the geofence
judged on the trajectory before anything is armed, a tlog that cannot be written, and a
non-finite attitude target (in process)."""
import math
import os
import types

import numpy as np
import pytest

from conftest import scenario_file
from inprocess import fly_in_process
from offboard.config import ConfigError, load_scenario
from offboard.controllers import CascadeController
from offboard.fly import ATTITUDE_SWING_RMS_MAX_RAD, AttitudeSwing, Telemetry, geofence_for, track_outside_fence
from offboard.link import TlogWriter
from offboard.logfile import read_csv_log
from offboard.trajectory import Trajectory

FENCE_ARGS = types.SimpleNamespace(geofence_radius_m=10.0, geofence_alt_max_m=30.0)


def _aborted_once(capsys, *phrases):
    """fly's one "aborted" line, holding every phrase; no traceback."""
    out = capsys.readouterr()
    aborted = [line for line in out.out.splitlines() if "aborted" in line]
    assert len(aborted) == 1 and all(p in aborted[0] for p in phrases), aborted
    assert "Traceback" not in out.err
    return aborted[0]


def test_the_swing_is_the_rms_of_roll_and_pitch_about_their_targets_over_the_window():
    swing = AttitudeSwing(2.0)
    rms = [swing.add(0.004 * k, 0.3, -0.4) for k in range(600)]
    assert rms[0] == 0.0 and rms[400] == 0.0  # not judged before the samples span the window
    assert rms[-1] == pytest.approx(0.5)
    # a sine of amplitude A about the target: A / sqrt(2) once a window of whole periods has passed
    swing = AttitudeSwing(2.0)
    for k in range(1000):
        t = 0.004 * k
        last = swing.add(t, 0.8 * math.sin(2.0 * math.pi * 1.0 * t), 0.0)
    assert last == pytest.approx(0.8 / math.sqrt(2.0), rel=0.02)
    assert last > ATTITUDE_SWING_RMS_MAX_RAD


def test_the_swing_leaves_out_non_finite_and_stale_samples_and_wraps_the_angle():
    swing = AttitudeSwing(1.0)
    for k in range(300):
        swing.add(0.004 * k, 0.1, 0.0)
    before = swing.add(1.2, 0.1, 0.0)
    assert swing.add(1.3, math.nan, 0.0) == before
    assert swing.add(0.5, 3.0, 3.0) == before  # older than the last sample
    assert swing.add(math.inf, 3.0, 3.0) == before
    # a roll of pi - 0.05 against a target of -pi + 0.05 is 0.1 rad off, not 2 pi - 0.1
    swing = AttitudeSwing(1.0)
    for k in range(300):
        last = swing.add(0.004 * k, (math.pi - 0.05) - (-math.pi + 0.05), 0.0)
    assert last == pytest.approx(0.1)


def test_a_track_outside_the_geofence_is_found_before_the_link_opens(tmp_path):
    paper = Trajectory(load_scenario("paper-lissajous").trajectory)
    assert track_outside_fence(paper, 20.0, geofence_for(paper.at(0.0)[0], FENCE_ARGS)) is None
    step = Trajectory(load_scenario("paper-step").trajectory)  # 10 m in x and in y at once
    why = track_outside_fence(step, 10.0, geofence_for(step.at(0.0)[0], FENCE_ARGS))
    assert why is not None and "14.1 m from the start" in why and "--geofence-radius-m" in why
    high = scenario_file(tmp_path, "high", "center_m: [0.0, 0.0, 9.5]", "center_m: [0.0, 0.0, 40.0]")
    with pytest.raises(ConfigError, match="above 30 m"):
        fly_in_process(scenario=str(high))


def test_a_tlog_that_cannot_be_written_stops_with_one_line_and_never_raises(capsys):
    if not os.path.exists("/dev/full"):
        pytest.skip("needs /dev/full (Linux), a file every write to which fails")
    tlog = TlogWriter("/dev/full")
    tlog.write(b"\xfd" * 200_000)  # past the file's buffer: the write itself fails
    tlog.write(b"\xfd" * 10)        # and then nothing more is tried
    tlog.close()
    lines = [line for line in capsys.readouterr().err.splitlines() if line]
    assert len(lines) == 1 and "/dev/full" in lines[0] and "goes on without it" in lines[0], lines


def test_a_non_finite_attitude_target_is_not_sent_and_the_vehicle_is_handed_over(tmp_path, monkeypatch, capsys):
    """The controller's target turning NaN in the track: exit 3 with one line, no traceback
    (the quaternion's normalisation used to refuse it first with a ValueError)."""
    original = CascadeController.update_position
    calls = []

    def breaking(self, pos, vel, ref, t_s=None):
        target = original(self, pos, vel, ref, t_s)
        calls.append(t_s)
        if len(calls) > 1200:
            target.roll = math.nan
        return target
    monkeypatch.setattr(CascadeController, "update_position", breaking)
    code, wire = fly_in_process(log=tmp_path / "nan.csv")
    assert code == 3
    _aborted_once(capsys, "non-finite attitude setpoint")


@pytest.mark.parametrize("setpoint", ["rates", "torque"])
def test_a_non_finite_torque_is_not_sent_as_the_limit(tmp_path, monkeypatch, capsys, setpoint):
    """The controller's torque turning NaN: exit 3 with one line. The limits were applied
    first, and min(1.0, nan) is 1.0: a NaN went out as full torque on its axis (`torque`) or
    as a 4 rad/s rate setpoint (`rates`), and the flight flew on."""
    original = CascadeController.update_attitude
    calls = []

    def breaking(self, att, rate, t_s=None):
        torque = original(self, att, rate, t_s)
        calls.append(t_s)
        return (math.nan, torque[1], torque[2]) if len(calls) > 6000 else torque
    monkeypatch.setattr(CascadeController, "update_attitude", breaking)
    code, wire = fly_in_process(setpoint=setpoint, log=tmp_path / "nan.csv")
    assert code == 3
    _aborted_once(capsys, f"non-finite {'torque' if setpoint == 'torque' else 'rate'} setpoint (not sent)")


def test_a_log_that_cannot_be_written_lands_the_vehicle_with_one_line(tmp_path, monkeypatch, capsys):
    """The CSV log failing mid-flight (a full disk): exit 3, one line, landed and disarmed,
    the stats written; it was a fault of ours before, with a traceback and the landing's own
    rows failing again."""
    from offboard.logfile import CsvLogWriter
    original = CsvLogWriter.write
    rows = []

    def filling(self, values):
        rows.append(1)
        if len(rows) > 600:
            raise OSError(28, "No space left on device")
        return original(self, values)
    monkeypatch.setattr(CsvLogWriter, "write", filling)
    code, wire = fly_in_process(log=tmp_path / "full.csv")
    assert code == 3
    _aborted_once(capsys, "the log cannot be written")
    assert not wire.emu.ap.armed and (tmp_path / "full.stats.json").exists()


# ----------------------------------------------------------------------------- telemetry that no vehicle sends

def _message(build, system=1, component=1):
    """A message as it arrives: built by build(encoder), packed as system/component, parsed."""
    from pymavlink.dialects.v20 import common as mav
    encoder = mav.MAVLink(None, srcSystem=system, srcComponent=component)
    return mav.MAVLink(None).parse_buffer(build(encoder).pack(encoder))[0]


def _position(t_ms, v_north=0.0, system=1):
    return _message(lambda e: e.local_position_ned_encode(t_ms, 1.0, 2.0, -9.5, v_north, 0.0, 0.0), system)


def _attitude(t_ms, roll=0.0, rate=0.0):
    return _message(lambda e: e.attitude_encode(t_ms, roll, 0.0, 0.1, rate, 0.0, 0.0))


def test_telemetry_hears_only_the_autopilot_once_it_is_known():
    """Another system's LOCAL_POSITION_NED, 8 m off, was flown (the tilt limit, interleaved
    with the vehicle's own); ATTITUDE and HEARTBEAT likewise."""
    tel = Telemetry()
    tel.source = (1, 1)
    assert tel.update(_position(1000, system=2)) is None and tel.pos is None
    assert tel.update(_position(1000)) == "position" and tel.pos == pytest.approx((2.0, 1.0, 9.5))


def test_telemetry_leaves_out_what_no_multicopter_reports():
    tel = Telemetry()
    assert tel.update(_attitude(1000)) == "attitude"
    assert tel.update(_position(1000)) == "position"
    assert tel.update(_position(1020, v_north=20.0)) is None  # 20 m/s in 20 ms: 100 g
    assert tel.update(_position(1020, v_north=2.5)) == "position"  # within 2 m/s + 4 g x 20 ms
    assert tel.update(_position(1020 + 3_600_000)) is None  # an hour past the attitude's clock
    assert tel.update(_attitude(1024, roll=10.0)) is None and tel.att_time_ms == 1000  # beyond +-pi
    assert tel.update(_attitude(1024, rate=50.0)) is None  # beyond a gyro's 2000 deg/s
    assert tel.update(_attitude(1024, roll=3.1)) == "attitude"
    imu = _message(lambda e: e.highres_imu_encode(1_028_000, 500.0, 0.0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert tel.update(imu) is None
    imu = _message(lambda e: e.highres_imu_encode(1_028_000, 3.0, 0.0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert tel.update(imu) == "accel"


def test_a_position_is_judged_by_the_attitudes_clock_only_while_that_streams():
    """Positions go on when ATTITUDE stops: a clock read off a stream that is gone judges
    nothing (in rates and torque that loss hands the vehicle over by itself)."""
    wall = [0.0]
    tel = Telemetry(clock=lambda: wall[0])
    assert tel.update(_attitude(1000)) == "attitude"
    assert tel.update(_position(1000 + 600)) is None  # 0.6 s past the attitude that streams
    wall[0] = 0.6  # no ATTITUDE for 0.6 s
    assert tel.update(_position(1000 + 600)) == "position"


def _patched_telemetry(monkeypatch, change):
    """Telemetry.update with change(msg, positions seen so far) applied to each message first:
    the messages it returns are heard in turn, the first's kind returned (fly reacts to it)."""
    original, positions = Telemetry.update, []

    def update(self, msg):
        if msg.get_type() == "LOCAL_POSITION_NED":
            positions.append(msg.time_boot_ms)
        kinds = [original(self, m) for m in change(msg, len(positions))]
        return kinds[0]
    monkeypatch.setattr(Telemetry, "update", update)


def test_another_systems_wild_position_and_a_glitch_fly_as_nothing(tmp_path, monkeypatch):
    """A second system 8 m off after every sample of the track, one velocity sample 20 m/s
    off, one heartbeat in POSCTL: the mission completes, tracking as it does without them."""
    def change(msg, n):
        kind = msg.get_type()
        if kind == "LOCAL_POSITION_NED" and n > 1200:
            other = _message(lambda e: e.local_position_ned_encode(msg.time_boot_ms + 5, msg.x + 8.0, msg.y, msg.z,
                                                                   0.0, 0.0, 0.0), system=2)
            if n == 1300:
                msg.vx += 20.0
            return [msg, other]
        if kind == "HEARTBEAT" and 1250 < n < 1260 and msg.get_srcSystem() == 1 and msg.autopilot != 8:
            msg.custom_mode = 2 << 16  # POSCTL, for one beat
        return [msg]
    _patched_telemetry(monkeypatch, change)
    log = tmp_path / "glitches.csv"
    code, _ = fly_in_process(log=log)
    assert code == 0
    _, cols, phases = read_csv_log(log)
    track = np.asarray(phases) == "track"
    tilt = np.hypot(cols["roll_ref"][track], cols["pitch_ref"][track])
    assert tilt.max() < 0.2, tilt.max()  # the nominal track asks 0.07 rad at most


def test_a_clock_that_goes_back_hands_over_at_once(tmp_path, monkeypatch, capsys):
    """The autopilot's clock 30 s back from the track on (a reboot): every later sample was
    older than the last flown and left out, the vehicle flying the last setpoint on until the
    autopilot's own timeout (or the line blamed a lost position); now a hand-over on the first
    such sample, one line naming it."""
    def change(msg, n):
        if n > 1200 and hasattr(msg, "time_boot_ms"):
            msg.time_boot_ms -= 30_000
        return [msg]
    _patched_telemetry(monkeypatch, change)
    code, _ = fly_in_process(log=tmp_path / "reboot.csv")
    assert code == 3
    _aborted_once(capsys, "clock went back 30.0 s")


def test_a_link_too_slow_to_fly_on_hands_over(tmp_path, monkeypatch, capsys):
    """TIMESYNC replies saying 0.9 s (accepted as under 1 s): the prediction was held at 0.25 s
    and the loop shook to the tilt limit, exit 0; now a hand-over, one line."""
    def change(msg, n):
        if msg.get_type() == "TIMESYNC" and n > 1200:
            msg.tc1 += 900_000_000
        return [msg]
    _patched_telemetry(monkeypatch, change)
    code, _ = fly_in_process(log=tmp_path / "slow.csv")
    assert code == 3
    _aborted_once(capsys, "too slow to fly offboard on")
