"""`offboard check`: the rules (judge, pure, no socket) and the command against sitl-plant.

Against the emulator: its defaults pass; each bad parameter, set through the parameter
protocol (PARAM_SET, int32 bit patterns as PX4 takes them), is caught and named with exit 1;
a link that delivers less than the loop needs (packet loss, MAV_1_RATE) is caught. The
emulator runs at --speed 8: the check measures on the autopilot's clock, so its figures are
those of real time.
"""
import os
import struct
import time

import pytest

from offboard import check, px4
from offboard.check import GO, NO_GO, WARN, Facts, judge
from offboard.config import CONFIG_ROOT

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

SPEED = "8"
INT32, REAL32 = mav.MAV_PARAM_TYPE_INT32, mav.MAV_PARAM_TYPE_REAL32
DEFAULTS = {"COM_OF_LOSS_T": 1.0, "COM_OBL_RC_ACT": 0, "COM_RC_IN_MODE": 3, "COM_RCL_EXCEPT": 0, "NAV_DLL_ACT": 0,
            "NAV_RCL_ACT": 2, "MAV_1_MODE": 2, "MAV_1_RATE": 0, "MPC_THR_HOVER": 0.393, "MAV_1_CONFIG": 102,
            "SER_TEL2_BAUD": 921600,
            **{f"MC_{a}RATE_{t}": v for a, p in (("ROLL", 0.15), ("PITCH", 0.15), ("YAW", 0.2))
               for t, v in (("P", p), ("K", 1.0))}}  # PX4's rate gains (read for `rates`)


# ----------------------------------------------------------------------------- the rules

def good_facts(setpoint="attitude", **changes):
    f = Facts(setpoint=setpoint, autopilot=mav.MAV_AUTOPILOT_PX4, sysid=1, params=dict(DEFAULTS),
              rates_hz={"LOCAL_POSITION_NED": 50.0, "ATTITUDE": 250.0 if setpoint != "attitude" else 50.0,
                        "EXTENDED_SYS_STATE": 5.0, "GPS_RAW_INT": 5.0},
              position_gap_ms=20.0, window_s=2.0, bytes_in_b_s=20000.0, setpoint_bytes=51, rtt_ms=[1.0],
              gps_fix=3, satellites=14, position_valid=True, home=True, prearm_ok=True,
              capabilities=px4.CAP_SET_ATTITUDE_TARGET | px4.CAP_SET_ACTUATOR_TARGET, version="1.15.0")
    for k, v in changes.items():
        setattr(f, k, v)
    return f


def with_params(**params):
    return good_facts(params=dict(DEFAULTS, **params))


def statuses(lines):
    return {x.item: x.status for x in lines}


def no_go(lines):
    return [x for x in lines if x.status == NO_GO]


def test_defaults_are_go_with_the_rc_warnings():
    lines = judge(good_facts())
    assert not no_go(lines), check.format_table(lines)
    s = statuses(lines)
    # PX4's defaults with no RC bound: warnings only (they matter with an RC bound)
    assert s["COM_OBL_RC_ACT"] == WARN and s["COM_RC_IN_MODE"] == WARN and s["COM_RCL_EXCEPT"] == WARN
    assert check.verdict(lines)[0]


@pytest.mark.parametrize("params, item, text", [
    ({"COM_OF_LOSS_T": 2.5}, "COM_OF_LOSS_T", "3 s after the last setpoint"),
    ({"COM_OBL_RC_ACT": 6}, "COM_OBL_RC_ACT", "drops the vehicle"),
    ({"COM_OBL_RC_ACT": 7}, "COM_OBL_RC_ACT", "drops the vehicle"),
    ({"NAV_RCL_ACT": 0}, "COM_OBL_RC_ACT", "NAV_RCL_ACT 0"),
    ({"MPC_THR_HOVER": 0.97}, "MPC_THR_HOVER", "not a usable hover thrust"),
])
def test_each_bad_setting_is_a_no_go_that_names_it(params, item, text):
    lines = judge(with_params(**params))
    bad = no_go(lines)
    assert [x.item for x in bad] == [item], check.format_table(lines)
    assert text in bad[0].note and bad[0].fix


@pytest.mark.parametrize("params, item", [
    ({"COM_OBL_RC_ACT": 4}, "COM_OBL_RC_ACT"), ({"COM_OBL_RC_ACT": 3}, "COM_OBL_RC_ACT"),
    ({"COM_RCL_EXCEPT": 4}, "COM_RCL_EXCEPT"), ({"COM_OF_LOSS_T": 2.0}, "COM_OF_LOSS_T"),
])
def test_good_settings_are_go(params, item):
    assert statuses(judge(with_params(**params)))[item] == GO


def test_rc_exception_hold_is_not_offboard():
    line = next(x for x in judge(with_params(COM_RCL_EXCEPT=2)) if x.item == "COM_RCL_EXCEPT")
    assert line.status == WARN and "offboard is bit 2, value 4" in line.note and "COM_RCL_EXCEPT 6" in line.fix


@pytest.mark.parametrize("params", [{"NAV_DLL_ACT": 2}, {"NAV_RCL_ACT": 6}, {"COM_OBL_RC_ACT": 5},
                                    {"COM_OBL_RC_ACT": 0, "COM_RC_IN_MODE": 4},
                                    {"MAV_1_MODE": 0}, {"MPC_THR_HOVER": 0.5}, {"MAV_1_CONFIG": 0}])
def test_what_matters_only_with_rc_or_gcs_or_is_measured_anyway_is_a_warning(params):
    lines = judge(with_params(**params))
    assert not no_go(lines) and statuses(lines)[next(iter(params))] == WARN


def test_a_pilot_mode_without_rc_is_judged_by_what_px4_falls_through_to():
    """COM_OBL_RC_ACT 0 with no RC: PX4 takes NAV_RCL_ACT's action (commander's failsafe,
    checkModeFallback), Return at its default; the line says so."""
    line = next(x for x in judge(with_params(COM_OBL_RC_ACT=0, COM_RC_IN_MODE=4)) if x.item == "COM_OBL_RC_ACT")
    assert line.status == WARN and "NAV_RCL_ACT 2 (Return)" in line.note and "no RC" in line.note


def test_stream_thresholds_depend_on_the_interface():
    slow_attitude = {"LOCAL_POSITION_NED": 50.0, "ATTITUDE": 100.0, "EXTENDED_SYS_STATE": 5.0, "GPS_RAW_INT": 5.0}
    assert not no_go(judge(good_facts("attitude", rates_hz=slow_attitude)))
    for setpoint in ("rates", "torque"):
        assert [x.item for x in no_go(judge(good_facts(setpoint, rates_hz=slow_attitude)))] == ["ATTITUDE"]
    slow_position = dict(slow_attitude, LOCAL_POSITION_NED=44.0)
    assert [x.item for x in no_go(judge(good_facts("attitude", rates_hz=slow_position)))] == ["LOCAL_POSITION_NED"]


def test_an_accelerometer_aided_flight_needs_highres_imu():
    """Where the scenario's estimator is accel_aided (`check --scenario`), HIGHRES_IMU at 45 Hz
    or more is needed; otherwise it is not judged."""
    assert "HIGHRES_IMU" not in statuses(judge(good_facts()))
    assert [x.item for x in no_go(judge(good_facts(accel_aided=True)))] == ["HIGHRES_IMU"]
    with_imu = dict(good_facts().rates_hz, HIGHRES_IMU=50.0)
    assert statuses(judge(good_facts(accel_aided=True, rates_hz=with_imu)))["HIGHRES_IMU"] == GO


def test_a_rate_cap_that_thins_the_streams_is_named():
    f = good_facts(params=dict(DEFAULTS, MAV_1_RATE=3000), bytes_in_b_s=2950.0,
                   rates_hz={"LOCAL_POSITION_NED": 12.0, "ATTITUDE": 12.0, "EXTENDED_SYS_STATE": 1.0,
                             "GPS_RAW_INT": 1.0})
    bad = {x.item: x for x in no_go(judge(f))}
    assert {"MAV_1_RATE", "LOCAL_POSITION_NED", "ATTITUDE"} <= set(bad)
    assert "MAV_1_RATE" in bad["LOCAL_POSITION_NED"].fix
    assert "at least" in bad["MAV_1_RATE"].fix


def test_a_rate_cap_that_thins_only_the_accelerometer_is_named_with_what_it_needs():
    """accel_aided: HIGHRES_IMU is a stream the loop flies on, so the cap's line asks for the
    budget that brings it to 45 Hz (here 3000 B/s x 45 / 15, with the 20% margin)."""
    rates = {"LOCAL_POSITION_NED": 50.0, "ATTITUDE": 50.0, "EXTENDED_SYS_STATE": 5.0, "GPS_RAW_INT": 5.0,
             "HIGHRES_IMU": 15.0}
    f = good_facts(params=dict(DEFAULTS, MAV_1_RATE=3000), bytes_in_b_s=2950.0, rates_hz=rates, accel_aided=True)
    bad = {x.item: x for x in no_go(judge(f))}
    assert set(bad) == {"MAV_1_RATE", "HIGHRES_IMU"}
    assert "at least 11000" in bad["MAV_1_RATE"].fix
    assert "MAV_1_RATE" in bad["HIGHRES_IMU"].fix
    unaided = {x.item: x.status for x in judge(good_facts(params=dict(DEFAULTS, MAV_1_RATE=3000), bytes_in_b_s=2950.0,
                                                          rates_hz=rates))}
    assert unaided["MAV_1_RATE"] == WARN  # near the limit, but thinning nothing the loop needs


def test_serial_line_budget():
    f = good_facts("torque", serial_baud=921600, bytes_in_b_s=21000.0, setpoint_bytes=55)
    line = next(x for x in judge(f) if x.item == "serial line")
    assert line.status == GO and "92.2 kB/s" in line.value and "(23%)" in line.note and "(15%)" in line.note
    f = good_facts("torque", serial_baud=115200, bytes_in_b_s=21000.0, setpoint_bytes=55)
    line = next(x for x in judge(f) if x.item == "serial line")
    assert line.status == NO_GO  # 21 kB/s into an 11.5 kB/s line


def test_no_fix_no_position_no_home_are_no_go():
    bad = [x.item for x in no_go(judge(good_facts(gps_fix=2, position_valid=False, home=False, prearm_ok=False)))]
    assert bad == ["GPS", "local position", "home", "pre-arm checks"]


def test_the_vehicle_line_says_what_fly_does_with_the_vehicle_as_it_is():
    """fly takes off from the ground, takes over a vehicle hovering in a hold mode (POSCTL,
    ALTCTL, AUTO.LOITER), and refuses one armed and taking off, landing or in an unknown
    state, or in the air in another mode (a return, a mission, a pilot's manual mode); check
    says so first."""
    for armed in (False, True):
        assert statuses(judge(good_facts(armed=armed, landed_state=mav.MAV_LANDED_STATE_ON_GROUND)))["vehicle"] == GO
    for mode in ((px4.MAIN_POSCTL, 0), (px4.MAIN_ALTCTL, 0), (px4.MAIN_AUTO, px4.SUB_AUTO_LOITER)):
        line = next(x for x in judge(good_facts(armed=True, landed_state=mav.MAV_LANDED_STATE_IN_AIR, mode=mode))
                    if x.item == "vehicle")
        assert line.status == GO and "takes it over" in line.note, line
    refused = [(mav.MAV_LANDED_STATE_TAKEOFF, (px4.MAIN_AUTO, px4.SUB_AUTO_TAKEOFF)),
               (mav.MAV_LANDED_STATE_LANDING, (px4.MAIN_AUTO, px4.SUB_AUTO_LAND)),
               (None, (px4.MAIN_POSCTL, 0)),
               (mav.MAV_LANDED_STATE_IN_AIR, (px4.MAIN_AUTO, px4.SUB_AUTO_RTL)),
               (mav.MAV_LANDED_STATE_IN_AIR, (px4.MAIN_AUTO, px4.SUB_AUTO_MISSION)),
               (mav.MAV_LANDED_STATE_IN_AIR, (px4.MAIN_STABILIZED, 0)),
               (mav.MAV_LANDED_STATE_IN_AIR, (px4.MAIN_OFFBOARD, 0))]
    for landed_state, mode in refused:
        bad = no_go(judge(good_facts(armed=True, landed_state=landed_state, mode=mode)))
        assert [x.item for x in bad] == ["vehicle"] and "fly refuses it" in bad[0].note, (landed_state, mode)


def test_torque_without_the_capability_is_a_no_go():
    f = good_facts("torque", capabilities=px4.CAP_SET_ATTITUDE_TARGET)
    assert [x.item for x in no_go(judge(f))] == ["--setpoint torque"]
    assert not no_go(judge(good_facts("rates", capabilities=px4.CAP_SET_ATTITUDE_TARGET)))


def test_torque_judges_the_companions_attitude_loop_over_the_round_trip():
    """`torque` closes the companion's attitude loop over the link: its phase margin with the
    round trip is a no-go below fly's limit, a warning where no controller was given, and
    nothing in the interfaces whose inner loops the autopilot closes."""
    item = "attitude loop over the link"
    assert statuses(judge(good_facts("torque", link_margin_deg=-20.0)))[item] == NO_GO
    assert statuses(judge(good_facts("torque", link_margin_deg=30.0)))[item] == GO
    assert statuses(judge(good_facts("torque")))[item] == WARN
    assert item not in statuses(judge(good_facts("rates"))) and item not in statuses(judge(good_facts("attitude")))


def test_check_with_a_controller_needs_the_scenario_of_its_vehicle(run_offboard):
    r = run_offboard("check", "--setpoint", "torque", "--controller", "ladrc-cism")
    assert r.returncode == 2 and "--scenario" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def position_facts(**changes):
    rates = {"LOCAL_POSITION_NED": 50.0, "ATTITUDE": 50.0, "ATTITUDE_TARGET": 50.0, "EXTENDED_SYS_STATE": 5.0,
             "GPS_RAW_INT": 5.0}
    return good_facts("position", **dict(dict(rates_hz=rates, capabilities=px4.CAP_SET_POSITION_TARGET_LOCAL_NED),
                                         **changes))


def test_position_needs_the_position_setpoint_capability_and_the_position_stream():
    lines = judge(position_facts())
    assert not no_go(lines), check.format_table(lines)
    s = statuses(lines)
    assert s["--setpoint position"] == GO and s["ATTITUDE_TARGET"] == GO
    line = next(x for x in lines if x.item == "--setpoint position")
    assert line.value == "SET_POSITION_TARGET_LOCAL_NED"
    # an autopilot that takes attitude setpoints only
    assert [x.item for x in no_go(judge(position_facts(capabilities=px4.CAP_SET_ATTITUDE_TARGET)))] == \
        ["--setpoint position"]
    slow = dict(position_facts().rates_hz, LOCAL_POSITION_NED=30.0)
    assert [x.item for x in no_go(judge(position_facts(rates_hz=slow)))] == ["LOCAL_POSITION_NED"]


def test_position_without_the_autopilots_attitude_target_is_only_a_warning():
    """It flies as well; only the log's attitude reference (roll_ref ...) is missing."""
    rates = dict(position_facts().rates_hz, ATTITUDE_TARGET=0.0)
    lines = judge(position_facts(rates_hz=rates))
    assert not no_go(lines) and statuses(lines)["ATTITUDE_TARGET"] == WARN


def test_position_takes_px4s_default_hover_thrust():
    """In position the autopilot's own controller flies on MPC_THR_HOVER (and its estimator)."""
    assert statuses(judge(position_facts(params=dict(DEFAULTS, MPC_THR_HOVER=0.5))))["MPC_THR_HOVER"] == GO


def test_rates_needs_positive_rate_gains_and_names_them():
    """`rates` asks the rate loop for an angular acceleration through K P (fly reads them too)."""
    good = [x for x in judge(good_facts("rates")) if x.item == "MC_*RATE_P x K"]
    assert [(x.status, x.value) for x in good] == [(GO, "0.15 / 0.15 / 0.2")]
    lines = judge(good_facts("rates", params=dict(DEFAULTS, MC_YAWRATE_P=0.0)))
    assert [x.value for x in no_go(lines)] == ["0.15 / 0.15 / 0"]
    unread = judge(good_facts("rates", params=dict(DEFAULTS, MC_PITCHRATE_K=None)))
    assert [x.item for x in no_go(unread)] == ["MC_PITCHRATE_K"]
    # the other interfaces do not need them
    assert "MC_*RATE_P x K" not in statuses(judge(good_facts("attitude")))


def test_an_unreadable_parameter_is_a_no_go():
    params = dict(DEFAULTS, COM_OF_LOSS_T=None)
    assert "COM_OF_LOSS_T" in [x.item for x in no_go(judge(good_facts(params=params)))]


# ----------------------------------------------------------------------------- against sitl-plant

def set_params(port, values, timeout_s=10.0):
    """PARAM_SET each (name: (value, type)) as a GCS would, waiting for each echo."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    try:
        deadline = time.monotonic() + timeout_s
        conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)  # the emulator answers it
        assert conn.wait_heartbeat(timeout=timeout_s) is not None, "no heartbeat from sitl-plant"
        for name, (value, kind) in values.items():
            field = struct.unpack("<f", struct.pack("<i", value))[0] if kind == INT32 else float(value)
            echo = None
            while echo is None and time.monotonic() < deadline:
                conn.mav.param_set_send(1, 1, name.encode(), field, kind)
                echo = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5,
                                       condition=f"PARAM_VALUE.param_id == '{name}'")
            assert echo is not None, f"no echo of {name}"
    finally:
        conn.close()


def run_check(run_offboard, port, *extra, connect=None, timeout_s=None):
    r = run_offboard("check", "--connect", connect or f"udpout:127.0.0.1:{port}", *extra, timeout_s=timeout_s)
    return r.returncode, r.stdout + r.stderr


def status_of(out, item):
    for row in out.splitlines():
        parts = row.split()
        if len(parts) > 1 and parts[0] in (GO, WARN, NO_GO) and row[7:].startswith(item + " "):
            return parts[0]
    raise AssertionError(f"no line for {item} in:\n{out}")


def test_sitl_defaults_pass(sitl, run_offboard):
    emu = sitl("--speed", SPEED)
    for setpoint in ("attitude", "rates"):
        code, out = run_check(run_offboard, emu.port, "--setpoint", setpoint)
        assert code == 0, out
        assert status_of(out, "LOCAL_POSITION_NED") == GO and status_of(out, "ATTITUDE") == GO
        assert "GO (" in out.splitlines()[-1]


def test_sitl_check_asks_for_the_accelerometer_where_the_scenario_is_aided(sitl, run_offboard, tmp_path):
    emu = sitl("--speed", SPEED)
    scenario = tmp_path / "aided.yaml"
    scenario.write_text((CONFIG_ROOT / "scenarios" / "paper-lissajous.yaml").read_text()
                        + "estimator: {accel_aided: true}\n")
    code, out = run_check(run_offboard, emu.port, "--scenario", str(scenario))
    assert code == 0, out
    assert status_of(out, "HIGHRES_IMU") == GO
    code, out = run_check(run_offboard, emu.port, "--scenario", str(tmp_path / "missing.yaml"))
    assert code == 2 and len(out.strip().splitlines()) == 1, out


@pytest.mark.parametrize("name, value, kind, named", [
    ("COM_OF_LOSS_T", 5.0, REAL32, "COM_OF_LOSS_T"),
    ("COM_OBL_RC_ACT", 7, INT32, "COM_OBL_RC_ACT"),
    ("NAV_RCL_ACT", 0, INT32, "COM_OBL_RC_ACT"),
    ("MAV_1_RATE", 3000, INT32, "MAV_1_RATE"),
])
def test_sitl_each_bad_parameter_is_caught_and_named(sitl, run_offboard, name, value, kind, named):
    emu = sitl("--speed", SPEED)
    set_params(emu.port, {name: (value, kind)})
    code, out = run_check(run_offboard, emu.port)
    assert code == 1, out
    assert status_of(out, named) == NO_GO, out
    assert name in out.splitlines()[-1] or name in "\n".join(r for r in out.splitlines() if r.startswith(NO_GO))


def test_sitl_a_lossy_link_is_caught(sitl, run_offboard):
    emu = sitl("--speed", SPEED, "--loss", "30")
    code, out = run_check(run_offboard, emu.port)
    assert code == 1, out
    assert status_of(out, "LOCAL_POSITION_NED") == NO_GO  # about 35 Hz of 50
    # not blamed on the rate cap: MAV_1_RATE is GO, unless the loss ate every try to read it
    # (six tries, each lost with p = 1 - 0.7^2: 1.8% of runs)
    rate_row = next(r for r in out.splitlines() if r[7:].startswith("MAV_1_RATE "))
    assert rate_row.startswith(GO) or (rate_row.startswith(NO_GO) and "unreadable" in rate_row), out


def test_sitl_a_rate_cap_that_suits_attitude_but_not_rates(sitl, run_offboard):
    # about 13 kB/s of streams for attitude, 21 kB/s with ATTITUDE at 250 Hz (rates, torque)
    emu = sitl("--speed", SPEED)
    set_params(emu.port, {"MAV_1_RATE": (17000, INT32)})
    code, out = run_check(run_offboard, emu.port, "--setpoint", "rates")
    assert code == 1, out
    assert status_of(out, "ATTITUDE") == NO_GO and status_of(out, "MAV_1_RATE") == NO_GO
    code, out = run_check(run_offboard, emu.port, "--setpoint", "attitude")
    assert code == 0, out


@pytest.mark.slow  # it waits out its 10 s for a heartbeat
def test_no_autopilot_is_a_no_go_within_bounds(run_offboard):
    # listening on a port of its own that nobody knows: no autopilot ever comes; the run
    # is bounded (20 s: its 10 s wait for a heartbeat and start-up slack), not timed
    code, out = run_check(run_offboard, None, connect="udpin:127.0.0.1:0", timeout_s=20)
    assert code == 1 and "no autopilot heartbeat" in out


def test_bad_connection_string_is_one_line_exit_2(run_offboard):
    r = run_offboard("check", "--connect", "/dev/nonexistent-tty,921600")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
