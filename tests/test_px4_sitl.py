"""`offboard fly` and `offboard check` against real PX4 SITL with SIH, PX4's own simulator
(issue 11). Marked `px4`: skipped, saying why, unless PX4_SITL_DIR names the folder that
holds run.sh and, beside it, PX4-Autopilot/ with its px4_sitl_default build (kept outside
the repository). `run.sh SPEED INSTANCE` starts PX4 with SIH's quadrotor (sihsim_quadx) and
fresh default parameters, PX4_PARAM_NAME=VALUE in its environment setting more; it logs
from arming to disarming into PX4-Autopilot/build/px4_sitl_default/rootfs/INSTANCE/log/.

Each test starts PX4 fresh (run.sh SPEED INSTANCE: default parameters, SIH's quadrotor),
waits for its heartbeat and a 3D fix (bounded), and stops it (SIGTERM to its process group,
bounded, then SIGKILL) however the test ends. PX4 instance PX4_SITL_INSTANCE (default 3)
talks on udp 127.0.0.1:14583 -> 14543, so sitl-plant on its defaults (14580 -> 14540) or
another PX4 on instance 0 can run beside it. The speed (PX4_SIM_SPEED_FACTOR) is
PX4_SITL_SPEED, default 3: PX4 kept 2.94 s of its clock a second here on 2 busy cores.

Two PX4 parameters are set, to what `offboard check` asks and a real vehicle has: PX4's
SITL startup sets COM_OF_LOSS_T to 3 s (check: NO-GO over 2 s, set 1), and with no RC
(run.sh sets COM_RC_IN_MODE 4) COM_OBL_RC_ACT 0 (Position mode) leaves nobody to fly it after
an offboard loss (check: NO-GO, set 4, Land). The companion is not told anything else.

Bounds, from the flights of 2026-12-15 (ladrc-cism on px4-sih-lissajous at speed 3, track
e_mse / e_max [m]): attitude x 0.088 / 0.218, y 0.054 / 0.142, z 0.019 / 0.046; rates x
0.077 / 0.140, y 0.053 / 0.115, z 0.018 / 0.051; with the gains of 2026-12-21 (a slower
position loop), two attitude flights: x 0.130-0.147 / 0.194-0.244, y 0.073-0.083 /
0.192-0.245, z 0.012-0.014 / 0.030-0.041. Since 2026-12-21 (later) the test flies the gains
for PX4's EKF2 output, configs/controllers/ekf2/ladrc-cism.yaml (tuned on px4-sih-lissajous's
draws): three attitude flights x 0.064-0.077 / 0.166-0.212, y 0.052-0.056 / 0.153-0.167, z
0.008-0.011 / 0.023-0.036; one rates flight 0.068 / 0.185, 0.060 / 0.173, 0.012 / 0.032.
With the drag told to the controllers and the ekf2 gains tuned again (2026-12-21, night):
three attitude flights x 0.047-0.055 / 0.174-0.227, y 0.044-0.047 / 0.107-0.132, z
0.005-0.007 / 0.014-0.025; one rates flight 0.057 / 0.243, 0.047 / 0.113, 0.005 / 0.019.
With the scenario's entry (2026-12-23), seven attitude flights x 0.038-0.045 / 0.145-0.174,
y 0.035-0.048 / 0.078-0.173, z 0.005-0.008 / 0.016-0.022; two rates flights 0.048-0.050 /
0.186-0.209, 0.041-0.056 / 0.091-0.158, 0.006-0.009 / 0.019-0.037. The bounds below are kept
from the flights before it, the larger. The test allows 1.5 x the worst plus 0.02 m (e_mse) and 0.1 m (e_max). The ULog's score of the attitude flight (PX4's
vehicle_local_position at 125 Hz against the mission, offboard.logs) is the CSV's within
5% per position axis (measured: the same to 0.5%).

`--setpoint position` (PX4's own cascade flies the mission's reference, PX4's defaults):
measured on 2026-12-15 over 3 flights, track e_mse / e_max [m]: x 0.223-0.248 / 0.456-0.491,
y 0.346-0.383 / 0.642-0.819, z 0.070-0.126 / 0.145-0.234 (docs/px4-sitl.md says why it is
worse than the companion's ladrc-cism). Its bounds: 1.5 x the worst flight plus 0.05 m.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, _env, scenario_file
from offboard import metrics
from offboard.logfile import read_csv_log
from offboard.px4 import mode_name, split_custom_mode

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

pytestmark = [pytest.mark.px4, pytest.mark.slow]

SPEED = os.environ.get("PX4_SITL_SPEED", "3")
INSTANCE = int(os.environ.get("PX4_SITL_INSTANCE", "3"))
URL = f"udpin:127.0.0.1:{14540 + INSTANCE}"
PARAMS = {"PX4_PARAM_COM_OF_LOSS_T": "1", "PX4_PARAM_COM_OBL_RC_ACT": "4"}
SCENARIO = "px4-sih-lissajous"
READY_TIMEOUT_S = 90      # PX4's boot, its heartbeat and EKF2's 3D fix, wall time
FLIGHT_TIMEOUT_S = 240    # the mission is about 50 s of PX4's clock
STOP_TIMEOUT_S = 15
CONTROLLER = "ekf2/ladrc-cism"  # the gains for a position from EKF2 (LOCAL_POSITION_NED), as a PX4 user flies
MEASURED = {"x": (0.057, 0.243), "y": (0.047, 0.132), "z": (0.007, 0.025)}  # the worst of the ekf2 flights above
BOUNDS = {a: (1.5 * mse + 0.02, 1.5 * emax + 0.1) for a, (mse, emax) in MEASURED.items()}
ULOG_MATCH = 0.05
# worst of 4 flights: PX4's own cascade on SIH varies from flight to flight (its z e_mse
# 0.070-0.229: EKF2's slow wander, docs/px4-sitl.md)
AUTOPILOT_MEASURED = {"x": (0.248, 0.491), "y": (0.383, 0.819), "z": (0.229, 0.401)}
AUTOPILOT_BOUNDS = {a: (1.5 * mse + 0.05, 1.5 * emax + 0.05) for a, (mse, emax) in AUTOPILOT_MEASURED.items()}


class Px4:
    """PX4 SITL started by run.sh in a session of its own; stop() ends the whole group."""

    def __init__(self, folder, out_path):
        self.folder = Path(folder)
        self.log_dir = self.folder / "PX4-Autopilot" / "build" / "px4_sitl_default" / "rootfs" / str(INSTANCE) / "log"
        self.started = time.time()
        self.out_path = out_path
        self.out = open(out_path, "w")
        env = dict(_env(), **PARAMS)
        self.proc = subprocess.Popen(["bash", str(self.folder / "run.sh"), SPEED, str(INSTANCE)],
                                     cwd=str(self.folder), env=env, stdin=subprocess.DEVNULL,
                                     stdout=self.out, stderr=subprocess.STDOUT, start_new_session=True)

    def output(self):
        self.out.flush()
        return Path(self.out_path).read_text(errors="replace")

    def wait_ready(self, timeout_s=READY_TIMEOUT_S):
        """Until PX4's heartbeat and a 3D fix arrive on the companion's port (then the port is
        closed again for `offboard`)."""
        deadline = time.monotonic() + timeout_s
        conn = mavutil.mavlink_connection(URL, source_system=1, source_component=191)
        try:
            seen_heartbeat = False
            while time.monotonic() < deadline:
                if self.proc.poll() is not None:
                    pytest.fail(f"PX4 exited ({self.proc.returncode}) before it was ready:\n{self.output()[-3000:]}")
                msg = conn.recv_match(type=["HEARTBEAT", "GPS_RAW_INT"], blocking=True, timeout=0.5)
                if msg is None:
                    continue
                if msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1:
                    seen_heartbeat = True
                elif msg.get_type() == "GPS_RAW_INT" and seen_heartbeat and msg.fix_type >= 3:
                    return
            pytest.fail(f"PX4: no heartbeat and 3D fix on {URL} within {timeout_s} s "
                        f"(heartbeat seen: {seen_heartbeat}):\n{self.output()[-3000:]}")
        finally:
            conn.close()

    def stop(self):
        if self.proc.poll() is None:
            for sig, wait_s in ((signal.SIGTERM, STOP_TIMEOUT_S), (signal.SIGKILL, STOP_TIMEOUT_S)):
                try:
                    os.killpg(self.proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self.proc.wait(timeout=wait_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
        self.out.close()

    def wait_ulog_settled(self, settled_s=1.0, timeout_s=10.0):
        """Until the newest ULog has not grown for settled_s (bounded): PX4's logger still
        writes its last buffers after the disarm, and stopping PX4 then cut its last message
        (2 of 3 runs on 2026-12-24, the machine busy)."""
        deadline = time.monotonic() + timeout_s
        size, since = None, time.monotonic()
        while time.monotonic() < deadline:
            now_size = self.newest_ulog().stat().st_size
            if now_size != size:
                size, since = now_size, time.monotonic()
            elif time.monotonic() - since >= settled_s:
                return
            time.sleep(0.2)

    def newest_ulog(self):
        """The ULog this run wrote (run.sh logs from arming to disarming)."""
        logs = [p for p in self.log_dir.rglob("*.ulg") if p.stat().st_mtime >= self.started - 1]
        assert logs, f"no ULog written under {self.log_dir} since PX4 started"
        return max(logs, key=lambda p: p.stat().st_mtime)


@pytest.fixture
def px4(tmp_path):
    folder = os.environ["PX4_SITL_DIR"]
    assert (Path(folder) / "run.sh").is_file(), f"PX4_SITL_DIR={folder}: no run.sh there"
    p = Px4(folder, tmp_path / "px4.out")
    try:
        p.wait_ready()
        yield p
    finally:
        p.stop()


def offboard(*args, timeout_s):
    """`offboard ARGS` (a subprocess); a run past timeout_s is killed and fails the test."""
    try:
        return subprocess.run([sys.executable, "-m", "offboard.cli", *map(str, args)], cwd=str(ROOT), env=_env(),
                              capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"offboard {' '.join(map(str, args))}: still running after {timeout_s} s\n{exc.stdout}\n{exc.stderr}")


def fly(log, setpoint):
    controller = () if setpoint == "position" else ("--controller", CONTROLLER)  # position: PX4's own
    return offboard("fly", *controller, "--scenario", SCENARIO, "--connect", URL,
                    "--setpoint", setpoint, "--log", log, timeout_s=FLIGHT_TIMEOUT_S)


def report(path, timeout_s=60):
    proc = offboard("report", path, "--json", timeout_s=timeout_s)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)["logs"][0]


def assert_tracked(log, proc, px4, bounds=BOUNDS):
    assert proc.returncode == 0, f"{proc.stdout[-2000:]}\n{proc.stderr}\nPX4:\n{px4.output()[-3000:]}"
    meta, columns, phases = read_csv_log(log)
    assert meta.get("scenario") == SCENARIO
    for phase in ("takeoff", "settle", "track", "return"):
        assert phase in phases, phase
    keep = np.array([p == "track" for p in phases])
    assert (columns["t"][keep][-1] - columns["t"][keep][0]) >= 19.9  # the whole 20 s
    m = metrics.axis_metrics({k: v[keep] for k, v in columns.items()})
    for axis, (mse_bound, max_bound) in bounds.items():
        assert m[axis]["e_mse"] <= mse_bound, (axis, m[axis])
        assert m[axis]["e_max"] <= max_bound, (axis, m[axis])
    return m


def test_check_is_go_for_attitude(px4):
    proc = offboard("check", "--connect", URL, "--setpoint", "attitude", timeout_s=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "NO-GO" not in proc.stdout


def test_mission_in_attitude_and_its_ulog(px4, tmp_path):
    log = tmp_path / "attitude.csv"
    m = assert_tracked(log, fly(log, "attitude"), px4)
    px4.wait_ulog_settled()
    px4.stop()  # closes the ULog, if the disarm has not yet
    ulog = report(px4.newest_ulog())
    csv = report(log)
    assert ulog["scenario"] == SCENARIO and ulog["controller"] == "ladrc-cism"
    assert ulog["samples"] >= 2 * csv["samples"]  # EKF2's 125 Hz against the 50 Hz stream
    for axis in ("x", "y", "z"):
        assert csv["axes"][axis]["e_mse"] == pytest.approx(m[axis]["e_mse"], rel=1e-6)
        assert ulog["axes"][axis]["e_mse"] == pytest.approx(csv["axes"][axis]["e_mse"], rel=ULOG_MATCH), axis


def test_mission_in_rates(px4, tmp_path):
    log = tmp_path / "rates.csv"
    assert_tracked(log, fly(log, "rates"), px4)


def test_check_is_go_for_position(px4):
    proc = offboard("check", "--connect", URL, "--setpoint", "position", timeout_s=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "NO-GO" not in proc.stdout and "SET_POSITION_TARGET_LOCAL_NED" in proc.stdout


def test_mission_in_position_is_px4s_own_controller(px4, tmp_path):
    """The whole mission on SET_POSITION_TARGET_LOCAL_NED: PX4's cascade flies it, the log
    names it, PX4 reports its attitude target (the log's attitude reference)."""
    log = tmp_path / "position.csv"
    assert_tracked(log, fly(log, "position"), px4, AUTOPILOT_BOUNDS)
    meta, columns, phases = read_csv_log(log)
    assert meta["controller"] == "autopilot" and meta["setpoint"] == "position"
    keep = np.array([p == "track" for p in phases])
    assert np.all(np.isfinite(columns["roll_ref"][keep]))
    assert report(log)["controller"] == "autopilot"


def take_off_to_hold(timeout_s=60.0):
    """As a pilot or a ground station would: arm (retried until PX4's heading estimate lets
    it), AUTO.TAKEOFF to MIS_TAKEOFF_ALT, and wait for the hold in the air (AUTO.LOITER,
    MAV_LANDED_STATE_IN_AIR, above 2 m); the port is closed again for `offboard`. Returns
    the altitude [m] it reached (PX4 may still be settling on its hold)."""
    conn = mavutil.mavlink_connection(URL, source_system=1, source_component=191)
    deadline = time.monotonic() + timeout_s
    armed = in_air = loiter = False
    altitude = None
    try:
        while time.monotonic() < deadline and not (armed and in_air and loiter and altitude and altitude > 2.0):
            if not armed:
                conn.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            msg = conn.recv_match(type=["HEARTBEAT", "EXTENDED_SYS_STATE", "LOCAL_POSITION_NED"], blocking=True,
                                  timeout=0.5)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                if msg.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED and not armed:
                    armed = True
                    conn.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, float("nan"),
                                               float("nan"), float("nan"), float("nan"))
                loiter = mode_name(*split_custom_mode(msg.custom_mode)) == "AUTO.LOITER"
            elif kind == "EXTENDED_SYS_STATE":
                in_air = msg.landed_state == mavutil.mavlink.MAV_LANDED_STATE_IN_AIR
            elif kind == "LOCAL_POSITION_NED":
                altitude = -msg.z
        assert armed and in_air and loiter, f"PX4 not hovering in AUTO.LOITER within {timeout_s} s " \
                                            f"(armed {armed}, in the air {in_air}, loiter {loiter}, altitude {altitude})"
        return altitude
    finally:
        conn.close()


def test_a_vehicle_hovering_in_its_hold_is_taken_over(px4, tmp_path):
    """Taken off by someone else and hovering in AUTO.LOITER: `check` says fly takes it over,
    and fly flies the mission from where it hovers, no drop (measured 2026-12-24: first
    altitude 2.75 m of a 2.79 m hold, x / y / z e_mse 0.037 / 0.039 / 0.008 m)."""
    take_off_to_hold()
    proc = offboard("check", "--connect", URL, "--setpoint", "attitude", timeout_s=60)
    assert proc.returncode == 0 and "NO-GO" not in proc.stdout, proc.stdout + proc.stderr
    assert "takes it over" in proc.stdout, proc.stdout
    log = tmp_path / "airborne.csv"
    proc = fly(log, "attitude")
    assert "taking it over where it is" in proc.stdout, proc.stdout
    assert_tracked(log, proc, px4)
    _, columns, phases = read_csv_log(log)
    takeoff = np.array([p == "takeoff" for p in phases])
    assert columns["z"][0] > 2.0  # taken over in the air ...
    assert columns["z"][takeoff].min() > columns["z"][0] - 0.3  # ... and no drop from there


def test_a_delay_told_wrongly_is_named_after_the_flight(px4, tmp_path):
    """EKF2's output is predicted to now (the scenario tells the laws 0 s); told 0.2 s, the
    loops shake, and the end of the flight reads the position's lag near 0 and names it
    (offboard.lag). Measured 2026-12-24: -0.008 s, the fit explaining 67%."""
    scenario = scenario_file(tmp_path, "told-long", "estimator: {position_delay_s: 0.0,",
                             "estimator: {position_delay_s: 0.2,", base=SCENARIO)
    log = tmp_path / "told-long.csv"
    proc = offboard("fly", "--controller", CONTROLLER, "--scenario", scenario, "--connect", URL, "--log", log,
                    timeout_s=FLIGHT_TIMEOUT_S)
    assert proc.returncode == 0, f"{proc.stdout[-2000:]}\n{proc.stderr}\nPX4:\n{px4.output()[-3000:]}"
    stats = json.loads(log.with_suffix(".stats.json").read_text())
    assert stats["position_delay_told_s"] == 0.2
    assert stats["position_lag"] is not None and abs(stats["position_lag"]["lag_s"]) < 0.08, stats["position_lag"]
    assert "estimator.position_delay_s may be off" in proc.stdout
