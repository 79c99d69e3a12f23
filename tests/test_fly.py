"""`offboard fly` against `sitl-plant` on loopback, two processes: smoke flights of the whole
mission in each setpoint interface (the attitude one over 30 ms of added latency each way),
and the fail-safes and faults it must survive (the companion or the emulator killed, the
mode taken away, SIGINT, the geofence, the position lost, signing). The fail-safe tests run
at --speed 8 (the emulator's clock; the companion runs on the autopilot's timestamps, and
its waits and the tests' are bounded in wall time with room for that); the full missions at
--speed 4 (torque at 2): the companion's turnaround is wall time, K times as long in
emulator time, and it is in the link delay the attitude flight measures and in the inner
loop that rates and torque fly on the companion (at 8, torque flights diverged in two runs
of five here; at 4, one CI-like run of four on 2026-12-24 landed on the torque-link
check). Every
process started is stopped. The emulator flies paper-lissajous (its gusts, its GPS); the
companion flies the same trajectory 3 m up instead of 9.5 m (a shorter climb and landing),
and the full missions track for 5 s instead of 20 (the fail-safe tests act while it tracks,
so theirs keep the 20 s): all that the plumbing between two processes needs.

How well the flights track (the bounds on e_mse and e_max, the mass mismatch, another
hover thrust, loss and latency) is checked in one process, deterministically, by
tests/test_fly_inprocess.py; here a flight need only fly the trajectory (e_max under 1 m).
"""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from conftest import ROOT, _env, stop_process
from offboard import metrics
from offboard.px4 import MAIN_AUTO, SUB_AUTO_RTL, split_custom_mode
from offboard.logfile import read_csv_log

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

pytestmark = pytest.mark.slow  # MAVLink flights: two processes each

SPEED = "8"
MISSION_SPEED = "4"  # the full missions: the companion's wall-clock turnaround counts x speed (module doc)
# torque's attitude loop runs on the companion through the link: at 4 a stall of the loaded
# 2-core machine (jitter p99 22 ms wall) made a 27 ms round trip, and fly's torque-link
# check rightly landed it (a CI-like run, 2026-12-24); at 2 the same stall costs half as much
MISSION_SPEEDS = {"torque": "2"}
FLOWN_M = 1.0  # a smoke flight flew the trajectory: e_max under this on every axis (the Lissajous is 1 m wide)
FLIGHT_TIMEOUT_S = 120
SMOKE_TRACK_S = 5  # the full missions' tracking [s]: 250 samples at 50 Hz


def smoke_scenario(directory, duration_s=20):
    """paper-lissajous 3 m up instead of 9.5 m (a shorter climb and landing), tracking for
    duration_s; written into `directory`, its path returned."""
    data = yaml.safe_load((ROOT / "configs" / "scenarios" / "paper-lissajous.yaml").read_text())
    assert data["duration_s"] == 20 and data["trajectory"]["center_m"] == [0.0, 0.0, 9.5]
    data["duration_s"] = duration_s
    data["trajectory"]["center_m"] = [0.0, 0.0, 3.0]
    path = directory / f"smoke-{duration_s}s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


_COMPANIONS = []  # every `offboard fly` a test started, stopped after it whatever happened


@pytest.fixture(autouse=True)
def _stop_leftover_companions():
    yield
    while _COMPANIONS:
        proc = _COMPANIONS.pop()
        if proc.poll() is None:
            stop_process(proc, timeout_s=10.0)


def start_fly(port, log, *extra, scenario=None):
    """`offboard fly` connected to the emulator listening on 127.0.0.1:port; the companion's
    scenario is the smoke one (written beside the log) unless one is given."""
    scenario = scenario or smoke_scenario(log.parent)
    proc = subprocess.Popen(
        [sys.executable, "-m", "offboard.cli", "fly", "--controller", "ladrc-cism", "--scenario", str(scenario),
         "--connect", f"udpout:127.0.0.1:{port}", "--log", str(log), *map(str, extra)],
        cwd=str(ROOT), env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _COMPANIONS.append(proc)
    return proc


def finish(proc, timeout_s=FLIGHT_TIMEOUT_S):
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate(timeout=10)
        pytest.fail(f"offboard fly did not finish within {timeout_s} s:\n{out}\n{err}")
    return proc.returncode, out, err


def wait_for_phase(log, phase, timeout_s=60):
    """Until the CSV log has a row of `phase` (the log is flushed every half second)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if log.exists() and f",{phase}," in log.read_text():
            return
        time.sleep(0.2)
    pytest.fail(f"no '{phase}' row in {log} within {timeout_s} s")


def track_metrics(log):
    meta, columns, phases = read_csv_log(log)
    keep = np.array([p == "track" for p in phases])
    return metrics.axis_metrics({k: v[keep] for k, v in columns.items()}), phases


LATENCY_MS = {"attitude": 30}  # the transport's added latency, measured by TIMESYNC over the socket


@pytest.mark.parametrize("setpoint", ["attitude", "rates", "torque"])
def test_full_mission_in_gusts(sitl, tmp_path, setpoint):
    latency = LATENCY_MS.get(setpoint, 0)
    emulator = sitl("--scenario", "paper-lissajous", "--speed", MISSION_SPEEDS.get(setpoint, MISSION_SPEED),
                    "--latency-ms", latency)
    log = tmp_path / "flight.csv"
    code, out, err = finish(start_fly(emulator.port, log, "--setpoint", setpoint,
                                      scenario=smoke_scenario(tmp_path, SMOKE_TRACK_S)))
    assert code == 0, out + err
    m, phases = track_metrics(log)
    for axis in "xyz":
        assert m[axis]["e_max"] < FLOWN_M, (axis, m[axis])
    assert [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p] == \
        ["takeoff", "settle", "track", "return", "land"]
    assert phases.count("track") == SMOKE_TRACK_S * 50  # at 50 Hz
    stats = json.loads(log.with_suffix(".stats.json").read_text())
    assert stats["loop_rate_hz"] == pytest.approx(50.0, rel=0.01)  # by the autopilot's clock
    if latency:  # sample timestamp -> setpoint arrival: both ways, about 60 ms
        assert 1.8 * latency <= stats["link_delay_ms_median"] <= 3.3 * latency, stats["link_delay_ms_median"]
    # the raw stream, both ways, readable by pymavlink as mavlogdump reads it
    tlog = mavutil.mavlink_connection(str(log.with_suffix(".tlog")))
    kinds = set()
    while (msg := tlog.recv_match()) is not None:
        kinds.add(msg.get_type())
    sent = {"attitude": "SET_ATTITUDE_TARGET", "rates": "SET_ATTITUDE_TARGET", "torque": "SET_ACTUATOR_CONTROL_TARGET"}
    assert {"HEARTBEAT", "LOCAL_POSITION_NED", "COMMAND_ACK", sent[setpoint]} <= kinds


def test_companion_killed_the_emulator_fails_safe_and_lands(sitl, tmp_path):
    # at MISSION_SPEED: it must still be flying when killed, and at 8 a loaded machine's 33 ms
    # stalls made a 260 ms round trip of emulator time, which fly rightly hands over on
    emulator = sitl("--scenario", "paper-lissajous", "--speed", MISSION_SPEED)
    log = tmp_path / "killed.csv"
    fly = start_fly(emulator.port, log, "--setpoint", "attitude")
    try:
        wait_for_phase(log, "track")
    finally:
        fly.kill()
        fly.communicate(timeout=10)
    # a ground station that joins after the kill watches what the emulator does alone
    watcher = _gcs(emulator.port)
    try:
        # 60 s of the emulator's clock (return from the track, 9.5 m down at 0.7 m/s, disarm),
        # bounded in wall time: a loaded machine slows the emulator, not the failsafe's course
        modes, armed, first_s, now_s = [], True, None, None
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and armed and (first_s is None or now_s - first_s < 60.0):
            msg = watcher.recv_match(type=["HEARTBEAT", "ATTITUDE"], blocking=True, timeout=1)
            if msg is None:
                continue
            if msg.get_type() == "ATTITUDE":
                now_s = msg.time_boot_ms / 1000.0
                first_s = now_s if first_s is None else first_s
                continue
            mode = split_custom_mode(msg.custom_mode)
            if not modes or modes[-1] != mode:
                modes.append(mode)
            armed = bool(msg.base_mode & 128)
        assert not armed, f"still armed after {0 if first_s is None else now_s - first_s:.0f} s of emulator time; modes seen {modes}"
        # PX4's defaults, no RC: COM_OBL_RC_ACT 0 (Position mode) falls through to NAV_RCL_ACT 2,
        # Return, which lands at home and disarms
        assert (MAIN_AUTO, SUB_AUTO_RTL) in modes, modes
    finally:
        watcher.close()
    _, _, phases = read_csv_log(log)  # what was logged before the kill is intact and readable
    assert "track" in phases


def test_emulator_killed_the_companion_notices_and_keeps_its_log(sitl, tmp_path):
    emulator = sitl("--scenario", "paper-lissajous", "--speed", SPEED)
    log = tmp_path / "orphan.csv"
    fly = start_fly(emulator.port, log, "--setpoint", "attitude")
    try:
        wait_for_phase(log, "settle")
        emulator.proc.kill()
        code, out, err = finish(fly, timeout_s=15)  # it notices within its 1 s heartbeat timeout
    finally:
        emulator.stop()
        if fly.poll() is None:
            fly.kill()
    assert code == 1, out + err
    assert "lost" in out, out
    meta, columns, phases = read_csv_log(log)
    assert meta["source"] == "fly" and "settle" in phases


def test_mode_taken_away_the_companion_stops_and_does_not_fight(sitl, tmp_path):
    emulator = sitl("--speed", SPEED)  # a UDP server: a pilot's GCS can talk to it too
    port = emulator.port
    log = tmp_path / "taken.csv"
    fly = start_fly(port, log)
    gcs = None
    try:
        wait_for_phase(log, "track")
        gcs = _gcs(port)
        gcs.mav.command_long_send(1, 1, 176, 0, 1, 4, 3, 0, 0, 0, 0)  # DO_SET_MODE AUTO.LOITER
        code, out, err = finish(fly, timeout_s=20)
        assert code == 3, out + err
        assert "left OFFBOARD" in out, out
        # and it does not try to take it back: the vehicle stays in hold
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline:
            hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if hb is not None and hb.get_srcComponent() == 1:
                assert split_custom_mode(hb.custom_mode)[0] == MAIN_AUTO, hb
    finally:
        if gcs is not None:
            gcs.close()
        _stop(fly, emulator.proc)


KEY = "a1" * 32
WRONG_KEY = "b2" * 32


def test_signing_both_sides_and_a_wrong_key_is_refused(sitl, tmp_path):
    emulator = sitl("--speed", SPEED, "--signing-key", KEY)
    code, out, err = finish(start_fly(emulator.port, tmp_path / "signed.csv", "--no-arm", "--signing-key", KEY),
                            timeout_s=60)
    assert code == 0, out + err
    assert "rehearsal done" in out
    emulator.stop()
    emulator = sitl("--speed", SPEED, "--signing-key", KEY)
    code, out, err = finish(start_fly(emulator.port, tmp_path / "wrong.csv", "--no-arm", "--signing-key", WRONG_KEY),
                            timeout_s=60)
    assert code == 1, out + err
    assert "heartbeat" in out or "COMMAND_ACK" in out, out


def _gcs(port):
    """A ground station on the emulator's UDP server (system 255, component 190), announced."""
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    gcs.mav.heartbeat_send(6, 8, 0, 0, 0)  # GCS
    return gcs


def _stop(*procs):
    for p in procs:
        if p is not None and p.poll() is None:
            stop_process(p, timeout_s=10.0)


def test_sigint_lands_and_disarms_before_exit(sitl, tmp_path):
    emulator = sitl("--scenario", "paper-lissajous", "--speed", SPEED)
    log = tmp_path / "interrupted.csv"
    fly = start_fly(emulator.port, log)
    wait_for_phase(log, "track")
    fly.send_signal(signal.SIGINT)
    code, out, err = finish(fly, timeout_s=60)
    assert code == 3, out + err
    assert "stopped by a signal" in out and "landing not confirmed" not in out, out
    _, cols, phases = read_csv_log(log)
    assert phases[-1] == "land" and cols["z"][-1] < 0.3  # it came down before it exited


def test_geofence_breach_aborts_to_land(sitl, tmp_path):
    """The Lissajous keeps within 1.25 m of its start point, so a 2 m fence lets fly take off
    (a track that leaves the fence is refused on the ground); a 20 m/s wind set in the track
    blows the vehicle through it."""
    emulator = sitl("--scenario", "paper-lissajous", "--speed", SPEED)
    log = tmp_path / "fenced.csv"
    fly = start_fly(emulator.port, log, "--geofence-radius-m", "2")
    gcs = None
    try:
        wait_for_phase(log, "track")
        gcs = _gcs(emulator.port)
        gcs.mav.param_set_send(1, 1, b"SIM_WIND_E", 20.0, 9)  # REAL32
        code, out, err = finish(fly, timeout_s=90)
    finally:
        if gcs is not None:
            gcs.close()
        _stop(fly)
    assert code == 3, out + err
    assert "geofence" in out, out
    _, cols, phases = read_csv_log(log)
    assert "track" in phases and phases[-1] == "land" and cols["z"][-1] < 0.3


def test_position_lost_stops_the_stream_and_hands_over(sitl, tmp_path):
    emulator = sitl("--speed", SPEED, "--scenario", "paper-lissajous")
    port = emulator.port
    log = tmp_path / "blind.csv"
    fly = start_fly(port, log)
    gcs = None
    try:
        wait_for_phase(log, "track")
        gcs = _gcs(port)
        gcs.mav.param_set_send(1, 1, b"SIM_GPS_BLOCK", 1.401298464324817e-45, 6)  # int32 1 as its bit pattern
        code, out, err = finish(fly, timeout_s=20)
        assert code == 3, out + err
        assert "position telemetry lost" in out, out
    finally:
        if gcs is not None:
            gcs.close()
        _stop(fly, emulator.proc)
