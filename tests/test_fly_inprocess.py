"""`offboard fly` against the emulator in one process (tests/inprocess.py): the whole mission
on the emulator's clock, no socket, faster than real time and the same every run. Here are
the tracking-accuracy checks of the flights; tests/test_fly.py keeps a few flights between
processes over loopback (one per interface, the fail-safes, signing) as smoke tests.

Bounds come from the in-process results (README, `tools/fair_compare.py compare`,
ladrc-cism on paper-lissajous over seeds 1-10, measured e_mse / e_max: x 0.039 / 0.18,
y 0.030 / 0.11, z 0.023 / 0.078 m): the MAVLink path may be a little worse (it climbs to
the start and settles instead of starting in perfect hover, and it flies on telemetry), so
e_mse <= 1.6 x sim + 0.01 m and e_max <= 2 x sim + 0.05 m. Measured here (seed 1):
attitude x 0.051 / 0.19, y 0.033 / 0.10, z 0.023 / 0.072 m.
"""

import numpy as np
import pytest

from conftest import load_strict_json, scenario_file
from inprocess import InProcessEmulator, fly_in_process
from offboard import lag, metrics, px4
from offboard.config import load_controller, load_scenario
from offboard.controllers import CascadeController
from offboard.fly import LOG_COLUMNS
from offboard.link import Link
from offboard.logfile import read_csv_log
from offboard.sim import simulate
from offboard.trajectory import Trajectory

from pymavlink import mavutil  # noqa: E402  (MAVLINK20 set by inprocess)

SIM = {"x": (0.039, 0.18), "y": (0.030, 0.11), "z": (0.023, 0.078)}  # e_mse, e_max
BOUNDS = {a: (1.6 * mse + 0.01, 2.0 * emax + 0.05) for a, (mse, emax) in SIM.items()}
PHASES = ["takeoff", "settle", "track", "return", "land"]


def track_metrics(log):
    meta, columns, phases = read_csv_log(log)
    keep = np.array([p == "track" for p in phases])
    return metrics.axis_metrics({k: v[keep] for k, v in columns.items()}), phases


def assert_within(m, scale=1.0):
    for axis, (mse_bound, max_bound) in BOUNDS.items():
        assert m[axis]["e_mse"] <= scale * mse_bound and m[axis]["e_max"] <= scale * max_bound, (axis, m[axis])


def phase_runs(phases):
    return [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]


def stats_of(log):
    return load_strict_json(log.with_suffix(".stats.json").read_text())


@pytest.mark.parametrize("setpoint", ["attitude", "rates", "torque"])
def test_full_mission_in_gusts(tmp_path, setpoint):
    log = tmp_path / "flight.csv"
    code, wire = fly_in_process(setpoint=setpoint, log=log)
    assert code == 0
    assert not wire.emu.ap.armed and wire.emu.ap.landed  # landed and disarmed by the autopilot
    m, phases = track_metrics(log)
    assert_within(m)
    assert phase_runs(phases) == PHASES
    assert phases.count("track") == 1000  # 20 s at 50 Hz
    stats = stats_of(log)
    assert stats["loop_rate_hz"] == pytest.approx(50.0, rel=0.01)  # by the autopilot's clock
    assert stats["setpoint_interface"] == setpoint
    assert stats["setpoints_per_sample"] == pytest.approx(1.0, abs=0.01)
    for axis in "xyz":  # the stats' figures are the log's
        assert stats["track"][axis]["e_mse"] == pytest.approx(m[axis]["e_mse"], rel=1e-3, abs=1e-5)
    # the GPS as late as the companion was told: no word on it (tests/test_lag.py: when it is not)
    assert stats["position_delay_told_s"] == 0.1
    assert stats["position_lag"] is None or abs(stats["position_lag"]["lag_s"] - 0.1) <= lag.MISMATCH_S
    # the model's own vehicle reads the model's torque authority (where the companion's attitude law flies)
    if setpoint == "attitude":
        assert "torque_authority" not in stats
    else:
        assert stats["torque_authority"] == pytest.approx({"roll": 1.0, "pitch": 1.0}, abs=0.1)
    # the stream, both ways, readable by pymavlink as mavlogdump reads it
    tlog = mavutil.mavlink_connection(str(log.with_suffix(".tlog")))
    kinds = set()
    while (msg := tlog.recv_match()) is not None:
        kinds.add(msg.get_type())
    sent = {"attitude": "SET_ATTITUDE_TARGET", "rates": "SET_ATTITUDE_TARGET", "torque": "SET_ACTUATOR_CONTROL_TARGET"}
    assert {"HEARTBEAT", "LOCAL_POSITION_NED", "COMMAND_ACK", "TIMESYNC", sent[setpoint]} <= kinds


# `--setpoint position` on paper-lissajous (gusts), PX4's cascade as the emulator has it (the
# project's pid with the nominal gains, PX4's structure: position P + velocity feedforward ->
# velocity PID + acceleration feedforward). Measured (2026-12-15, deterministic) e_mse / e_max:
# x 0.065 / 0.181, y 0.027 / 0.102, z 0.021 / 0.067 m; without the acceleration feedforward x
# was 0.085 / 0.196. The bounds leave 25% + 5 mm (e_mse) for changes elsewhere in the emulator
# and still fail a flight that lost the feedforward in x.
AUTOPILOT_MEASURED = {"x": (0.065, 0.181), "y": (0.027, 0.102), "z": (0.021, 0.067)}
AUTOPILOT_BOUNDS = {a: (1.25 * mse + 0.005, 1.5 * emax + 0.05) for a, (mse, emax) in AUTOPILOT_MEASURED.items()}


def tlog_messages(log, kind):
    tlog = mavutil.mavlink_connection(str(log.with_suffix(".tlog")))
    out = []
    while (msg := tlog.recv_match(type=kind)) is not None:
        out.append(msg)
    return out


def test_full_mission_in_position_setpoints_is_the_autopilots(tmp_path):
    """`--setpoint position`: the companion streams the mission's reference, the emulator's
    PX4-like cascade tracks it; the log says so and its setpoints carry the acceleration."""
    log = tmp_path / "autopilot.csv"
    code, wire = fly_in_process(controller=None, setpoint="position", log=log)
    assert code == 0
    assert not wire.emu.ap.armed and wire.emu.ap.landed
    meta, cols, phases = read_csv_log(log)
    assert meta["controller"] == "autopilot" and meta["setpoint"] == "position"
    assert list(cols) == [c for c in LOG_COLUMNS if c != "phase"]  # no internals
    assert phase_runs(phases) == PHASES and phases.count("track") == 1000
    m, _ = track_metrics(log)
    for axis, (mse_bound, max_bound) in AUTOPILOT_BOUNDS.items():
        assert m[axis]["e_mse"] <= mse_bound and m[axis]["e_max"] <= max_bound, (axis, m[axis])
    track = np.array([p == "track" for p in phases])
    # the attitude reference is the autopilot's own target, reported and logged at each sample
    for name in ("roll_ref", "pitch_ref", "yaw_ref", "thrust_n", "thrust_norm"):
        assert np.all(np.isfinite(cols[name][track])), name
    stats = stats_of(log)
    assert stats["setpoint_interface"] == "position" and stats["setpoints_per_sample"] == pytest.approx(1.0)
    texts = [msg.text for msg in tlog_messages(log, "STATUSTEXT")]
    assert "offboard: controller autopilot" in texts
    setpoints = tlog_messages(log, "SET_POSITION_TARGET_LOCAL_NED")
    assert not tlog_messages(log, "SET_ATTITUDE_TARGET")  # nothing of ours but the reference
    used = [sp for sp in setpoints if sp.type_mask == px4.position_target_mask()]
    idle = [sp for sp in setpoints if sp.type_mask == px4.position_target_mask(velocity=False, acceleration=False)]
    assert len(used) + len(idle) == len(setpoints) and len(used) >= len(phases) - phases.count("land")
    assert len(idle) >= 50  # the stream before OFFBOARD and arming: the current position held
    # during the track the acceleration fields are the Lissajous's (NED): up to 0.25 m/s^2 east (x)
    t_track_ms = 1000.0 * cols["t"][track]
    tracked = [sp for sp in used if t_track_ms[0] <= sp.time_boot_ms <= t_track_ms[-1]]
    assert len(tracked) == 1000
    assert max(abs(sp.afy) for sp in tracked) == pytest.approx(0.25, rel=0.02)
    assert max(abs(sp.afx) for sp in tracked) == pytest.approx(0.0625, rel=0.02)


def test_the_acceleration_feedforward_makes_the_autopilot_track_better(tmp_path, monkeypatch):
    """The same flight with the acceleration's type_mask bits set to ignore: x e_mse 0.085
    against 0.065 m with it (measured 2026-12-15)."""
    logs = {}
    for feedforward in (True, False):
        if not feedforward:
            send = Link.send_position
            monkeypatch.setattr(Link, "send_position", lambda self, t, pos, yaw, vel=None, acc=None:
                                send(self, t, pos, yaw, vel, None))
        logs[feedforward] = tmp_path / f"ff-{feedforward}.csv"
        assert fly_in_process(controller=None, setpoint="position", log=logs[feedforward])[0] == 0
    with_ff, without = (track_metrics(logs[f])[0]["x"]["e_mse"] for f in (True, False))
    assert with_ff < 0.85 * without, (with_ff, without)


def test_the_same_flight_every_run(tmp_path):
    """The in-process flight is deterministic: the same log, row for row, and the same stats
    (a short mission: the paper's trajectory 3 m up, 4 s of it)."""
    scenario = scenario_file(tmp_path, "short", "duration_s: 20", "duration_s: 4")
    scenario.write_text(scenario.read_text().replace("center_m: [0.0, 0.0, 9.5]", "center_m: [0.0, 0.0, 3.0]"))
    logs = [tmp_path / f"run{i}.csv" for i in range(2)]
    for log in logs:
        code, _ = fly_in_process(scenario=scenario, log=log)
        assert code == 0
    rows = [log.read_text().splitlines() for log in logs]
    assert len(rows[0]) > 200 and rows[0] == rows[1]
    assert stats_of(logs[0]) == stats_of(logs[1])


def assert_tracked_with_the_thrust_scale(log, thrust_scale):
    """The track within 1.5x of the nominal bounds, and the hover thrust refined to this
    ratio of true to assumed thrust by the track's end."""
    m, phases = track_metrics(log)
    assert_within(m, 1.5)
    _, cols, _ = read_csv_log(log)
    track = np.array([p == "track" for p in phases])
    assert cols["thrust_scale"][track][-1] == pytest.approx(thrust_scale, rel=0.03)


@pytest.mark.parametrize("mass_ratio", [0.7, 1.3])
def test_a_plant_30_percent_off_the_model_still_flies(tmp_path, mass_ratio):
    """The plant is 30% lighter or heavier than the model the companion flies with (and the
    emulator's MPC_THR_HOVER is the model's): the observer absorbs the mismatch and the hover
    thrust is refined from it to the true ratio."""
    mass = round(1.515 * mass_ratio, 4)
    scenario = scenario_file(tmp_path, f"mass-{mass_ratio}", "plant_overrides: {}",
                             f"plant_overrides: {{mass_kg: {mass}}}")
    log = tmp_path / "mismatch.csv"
    code, _ = fly_in_process(scenario=scenario, log=log)
    assert code == 0
    assert_tracked_with_the_thrust_scale(log, mass_ratio)


def test_an_airframe_with_another_hover_thrust_setting_still_flies(tmp_path):
    """The autopilot says MPC_THR_HOVER = 0.5 (PX4's default) while this airframe hovers at
    0.393: the companion believes it, and the refinement finds the truth (scale 0.786)."""
    wire = InProcessEmulator(load_scenario("paper-lissajous"))
    wire.set_param("MPC_THR_HOVER", 0.5)
    log = tmp_path / "other-airframe.csv"
    code, _ = fly_in_process(log=log, wire=wire)
    assert code == 0
    assert_tracked_with_the_thrust_scale(log, 0.393 / 0.5)


def test_ten_percent_loss_keeps_the_tracking(tmp_path):
    """Lost position samples (and lost setpoints, commands and acks): the observers coast
    over them and the requests are retried. Loss seed 2: with seed 1 three heartbeats in a
    row are lost during the landing (1 in 1000 per heartbeat at 10%, a few percent of
    flights), which fly rightly calls the autopilot lost (exit 1); over loopback that was a
    flake of the same odds."""
    log = tmp_path / "lossy.csv"
    code, wire = fly_in_process(log=log, loss_pct=10, seed=2)
    assert code == 0
    assert wire.faults.dropped_out > 0 and wire.faults.dropped_in > 0
    m, phases = track_metrics(log)
    assert 850 < phases.count("track") < 950  # lost samples are missing rows, not a shorter flight
    assert_within(m, 1.5)


def test_ten_percent_loss_and_30_ms_latency_still_complete(tmp_path):
    """10% loss and 30 ms each way on top of the 0.1 s GPS delay: the mission completes
    (before the delays were predicted over, the position loop oscillated: x e_mse 0.6 m)."""
    log = tmp_path / "lossy-late.csv"
    code, _ = fly_in_process(log=log, loss_pct=10, latency_ms=30)
    assert code == 0
    m, phases = track_metrics(log)
    assert phases.count("track") > 800
    for axis in "xyz":
        assert m[axis]["e_max"] < 2.0, (axis, m[axis])


def test_30_ms_latency_each_way_is_measured_and_predicted_over(tmp_path):
    """30 ms each way: the companion measures the delay from a sample's timestamp to its
    setpoint's arrival with TIMESYNC (60 ms, and the plant step it was read in) and predicts
    over it as well as over the GPS delay, so the paper mission tracks to x and y e_mse
    0.08 m (the position the companion received, 0.1 s late, scored)."""
    log = tmp_path / "late.csv"
    code, _ = fly_in_process(log=log, latency_ms=30)
    assert code == 0
    stats = stats_of(log)
    assert 55.0 <= stats["link_delay_ms_median"] <= 100.0, stats["link_delay_ms_median"]
    m, _ = track_metrics(log)
    for axis in "xy":
        assert m[axis]["e_mse"] <= 0.08, (axis, m[axis])



def test_a_slow_late_gps_over_a_latent_link_holds_the_altitude(tmp_path):
    """A 5 Hz GPS 0.3 s late and 20 ms each way: the attitude samples that arrive while a
    command is on its way are credited with the thrust still acting, not the new one. When
    they were credited with the new one, each thrust change was fed back early and the
    thrust swung between its limits at every sample: z e_mse / e_max 0.571 / 1.08 m here (0.42
    m between processes over MAVLink; `sim` of the same flight 0.04). Now 0.040 / 0.111."""
    scenario = scenario_file(tmp_path, "gps5", "gps: {rate_hz: 50, noise_std_m: 0.02, delay_s: 0.1}",
                             "gps: {rate_hz: 5, noise_std_m: 0.02, delay_s: 0.3}")
    log = tmp_path / "gps5.csv"
    code, _ = fly_in_process(scenario=str(scenario), log=log, latency_ms=20, seed=3)
    assert code == 0
    m, _ = track_metrics(log)
    assert m["z"]["e_mse"] <= 0.1 and m["z"]["e_max"] <= 0.3, m["z"]


def test_torque_over_a_link_too_slow_for_its_attitude_loop_lands_and_says_why(tmp_path, capsys):
    """In `torque` the companion's attitude loop closes over the link: at 20 ms each way
    ladrc-cism's is unstable on the model (and flying on, it left the geofence in the
    take-off); `fly` lands on the third measurement of the round trip, still on the ground
    (and disarms there), exit 3, one line naming it. At 5 ms each way the mission completes."""
    log = tmp_path / "slow-link.csv"
    code, wire = fly_in_process(setpoint="torque", log=log, latency_ms=20)
    assert code == 3
    aborted = [line for line in capsys.readouterr().out.splitlines() if "aborted" in line]
    assert len(aborted) == 1 and "round trip" in aborted[0] and "phase margin" in aborted[0], aborted
    _, _, phases = read_csv_log(log)
    assert "track" not in phases and phases[-1] == "land" and not wire.emu.ap.armed  # landed where it stood
    code, _ = fly_in_process(setpoint="torque", log=tmp_path / "fast-link.csv", latency_ms=5)
    assert code == 0


# a real 450 frame's arms on the X450's model, 1.3 times its mass and inertia, 60 ms motors
WEAK_FRAME = ("plant_overrides: {}", "plant_overrides: {mass_kg: 1.9695, inertia_kg_m2: [0.02743, 0.02743, 0.04758], "
              "arm_length_m: 0.225, motor_time_constant_s: 0.06}")


def test_an_attitude_loop_that_shakes_over_the_link_hands_the_vehicle_to_the_hold(tmp_path, capsys):
    """In `rates` the companion's attitude loop closes over the link. On a weak frame with
    20 ms each way it swung (roll 0.6-0.7 rad rms between processes) and flew on to the
    geofence or to 1-2.6 m of error; `fly` hands it to the autopilot's hold once roll and
    pitch swing more than ATTITUDE_SWING_RMS_MAX_RAD about their targets, exit 3, one line.
    With the torque authority refined (controllers.refined_authority) the frame flies up to
    40-50 ms each way (x / y e_mse 0.068 / 0.041 m at 20 ms); at 80 ms it still shakes."""
    scenario = scenario_file(tmp_path, "weak-frame", *WEAK_FRAME)
    code, wire = fly_in_process(scenario=str(scenario), setpoint="rates", log=tmp_path / "slow.csv", latency_ms=80)
    assert code == 3
    aborted = [line for line in capsys.readouterr().out.splitlines() if "aborted" in line]
    assert len(aborted) == 1 and "swung" in aborted[0] and "rates" in aborted[0], aborted
    assert wire.emu.ap.armed and wire.emu.ap.mode == "AUTO.LOITER"
    _, _, phases = read_csv_log(tmp_path / "slow.csv")
    assert "track" not in phases
    capsys.readouterr()
    code, _ = fly_in_process(scenario=str(scenario), setpoint="rates", log=tmp_path / "20ms.csv", latency_ms=20)
    assert code == 0
    said = [line for line in capsys.readouterr().out.splitlines() if "torque authority read" in line]
    assert len(said) == 1 and "roll and pitch at the bound" in said[0] and "arm_length_m" in said[0], said
    assert "the link is slow for the rates interface" in said[0], said  # the other cause in `rates`
    assert stats_of(tmp_path / "20ms.csv")["torque_authority"] == pytest.approx({"roll": 0.5, "pitch": 0.5}, rel=1e-3)
    _, cols, phases = read_csv_log(tmp_path / "20ms.csv")
    track = np.array([p == "track" for p in phases])
    m = metrics.axis_metrics({k: v[track] for k, v in cols.items()})
    assert m["x"]["e_mse"] < 0.1 and m["y"]["e_mse"] < 0.1, m
    for axis in ("roll", "pitch"):  # read at its bound
        assert cols[f"authority_{axis}"][track][-1] == pytest.approx(0.5, rel=1e-4)


# px4-sih-lissajous in `attitude` on the emulator flying PX4's own loops at PX4's defaults, as
# real PX4 flies SIH (it aborted before: the X450's gains limit-cycled on SIH's 50 ms motor
# lag). Measured (2026-12-15, deterministic, SIH's GPS fused by the EKF-like estimate with 2 s
# time constants, the LESO on the position alone as the scenario says, SIH's linear drag and
# angular damping) e_mse / e_max: x 0.078 / 0.201, y 0.057 / 0.147, z 0.019 / 0.049 m (with the
# former quadratic stand-in drag: 0.077 / 0.181, 0.054 / 0.151, 0.021 / 0.058); real PX4 SIH
# with the same gains: x / y / z e_mse 0.075-0.086 / 0.049-0.096 / 0.011-0.017 (docs/px4-sitl.md).
# With the gains of 2026-12-21 (tuned with a phase margin; a slower position loop, omega_c 1.57
# against 1.82 rad/s): x 0.127 / 0.259, y 0.069 / 0.176, z 0.018 / 0.046. Since then the test
# flies the gains for EKF2's output (configs/controllers/ekf2/, as PX4 users fly; real PX4 SIH:
# x / y / z e_mse 0.064-0.077 / 0.052-0.056 / 0.008-0.011): x 0.082 / 0.246, y 0.059 / 0.157,
# z 0.016 / 0.046. With the drag told to the controllers and the ekf2 gains tuned again (real
# PX4 SIH 0.047-0.055 / 0.044-0.047 / 0.005-0.007): x 0.056 / 0.194, y 0.059 / 0.234, z
# 0.014 / 0.040. With EKF2's slow tilt error modelled (imu.tilt_error_std_rad): x 0.055 /
# 0.193, y 0.059 / 0.234, z 0.014 / 0.040.
SIH_CONTROLLER = "ekf2/ladrc-cism"
SIH_MEASURED = {"x": (0.055, 0.193), "y": (0.059, 0.234), "z": (0.014, 0.040)}
SIH_BOUNDS = {a: (1.25 * mse + 0.005, 1.5 * emax + 0.05) for a, (mse, emax) in SIH_MEASURED.items()}


def test_px4_sih_lissajous_completes_on_px4s_own_loops(tmp_path):
    log = tmp_path / "sih.csv"
    code, wire = fly_in_process(scenario="px4-sih-lissajous", controller=SIH_CONTROLLER, log=log)
    assert code == 0
    assert not wire.emu.ap.armed and wire.emu.ap.landed
    assert wire.emu.params["MC_ROLLRATE_P"] == 0.15  # PX4's default: SIH's airframe sets none
    m, phases = track_metrics(log)
    assert phase_runs(phases) == PHASES and phases.count("track") == 1000
    for axis, (mse_bound, max_bound) in SIH_BOUNDS.items():
        assert m[axis]["e_mse"] <= mse_bound and m[axis]["e_max"] <= max_bound, (axis, m[axis])


def test_rates_reads_the_autopilots_rate_gains_and_refuses_a_zero_one(tmp_path, capsys):
    """`rates` turns the laws' angular accelerations into rate setpoints through the
    autopilot's own rate gains, read before arming: a zero MC_YAWRATE_P (no yaw rate loop to
    ask) stops the flight there, on one line naming it, with the vehicle still on the ground."""
    wire = InProcessEmulator(load_scenario("paper-lissajous"))
    wire.set_param("MC_YAWRATE_P", 0.0)
    code, _ = fly_in_process(setpoint="rates", log=tmp_path / "no-yaw-rate-gain.csv", wire=wire)
    assert code != 0
    assert "MC_YAWRATE_P = 0: the rates interface needs a positive rate gain" in capsys.readouterr().out
    assert not wire.emu.ap.armed and wire.emu.ap.landed


def test_sims_autopilot_attitude_loop_predicts_the_emulators_px4_cascade(tmp_path):
    """`sim` with attitude_loop: autopilot flies the attitude target with the `pid` attitude
    law at the vehicle's PX4 gains (VehicleConfig.autopilot_attitude_gains), so that `sim`,
    `tune` and `sweep` fly what `fly --setpoint attitude` flies. The emulator flies PX4's
    exact cascade (quaternion attitude P, gyro filters, integrator limits); on px4-sih-lissajous
    the two agree per axis within 20% + 0.005 m (measured 2026-12-21, shipped ladrc-cism:
    sim x / y / z 0.119 / 0.054 / 0.026 m, the emulator 0.104 / 0.060 / 0.027; the gains
    before them: 0.140 / 0.062 / 0.018 against 0.127 / 0.069 / 0.018; with the drag told and
    EKF2's tilt error, both flying it: 0.058 / 0.051 / 0.029 against 0.059 / 0.063 / 0.028)."""
    scenario = load_scenario("px4-sih-lissajous")
    sim = metrics.axis_metrics(simulate(scenario, load_controller("ladrc-cism")).columns)
    log = tmp_path / "sih.csv"
    code, _ = fly_in_process(scenario="px4-sih-lissajous", log=log)
    assert code == 0
    emulated, _ = track_metrics(log)
    for axis in "xyz":
        assert abs(sim[axis]["e_mse"] - emulated[axis]["e_mse"]) <= 0.2 * emulated[axis]["e_mse"] + 0.005, axis


# PX4's own controller (`--setpoint position`) on real PX4 SIH, 3 flights of 2026-12-15 (docs/
# px4-sitl.md): x / y / z e_mse 0.223-0.248 / 0.346-0.383 / 0.070-0.126 m; the middles of
# those ranges. Its velocity PID reads EKF2's velocity, which wanders on SIH with EKF2's tilt
# error (the scenario's imu.tilt_error_std_rad); without that error the emulator flew y 0.09-0.17.
PX4_OWN_ON_SIH = {"x": 0.2355, "y": 0.3645, "z": 0.098}


def test_the_emulator_predicts_px4s_own_controller_on_sih_within_30_percent(tmp_path):
    """Issue 11's parity for `--setpoint position`: the emulator's mean over three seeds per
    axis within 30% + 0.01 m of real PX4 SIH's (measured 2026-12-21: x / y / z 0.229 / 0.298 /
    0.074 m over seeds 1-3)."""
    scenario = load_scenario("px4-sih-lissajous")
    flown = []
    for seed in (1, 2, 3):
        log = tmp_path / f"pos-{seed}.csv"
        code, _ = fly_in_process("px4-sih-lissajous", None, "position", log=log,
                                 wire=InProcessEmulator(scenario.with_seed(seed)))
        assert code == 0
        flown.append(track_metrics(log)[0])
    for axis, real in PX4_OWN_ON_SIH.items():
        mean = float(np.mean([m[axis]["e_mse"] for m in flown]))
        assert abs(mean - real) <= 0.3 * real + 0.01, (axis, mean, real)


def test_fly_feeds_the_accelerometer_to_the_prediction(tmp_path, monkeypatch):
    """Where the scenario says estimator.accel_aided, `fly` asks for HIGHRES_IMU (50 Hz) and
    each sample reaches the controller: about one per 20 ms, and in the settled hover it
    reads g up the body z; the disturbance history it keeps starts."""
    seen = []
    observe = CascadeController.observe_specific_force

    def spy(self, f, att, t_s):
        seen.append((t_s, f))
        observe(self, f, att, t_s)
        if self.disturbance_history is not None:
            seen[-1] += (self,)

    monkeypatch.setattr(CascadeController, "observe_specific_force", spy)
    scenario = scenario_file(tmp_path, "short", "duration_s: 20", "duration_s: 4")
    scenario.write_text(scenario.read_text() + "estimator: {accel_aided: true}\n")
    assert fly_in_process(scenario=scenario, log=tmp_path / "f.csv")[0] == 0
    times = np.array([t for t, *_ in seen])
    assert len(times) > 200 and np.median(np.diff(times)) == pytest.approx(0.02, abs=0.002)
    kept = [entry for entry in seen if len(entry) == 3]
    assert kept, "the controller never kept an accelerometer sample"
    assert np.median([f[2] for _, f, _ in kept]) == pytest.approx(9.81, abs=0.3)


@pytest.mark.parametrize("setpoint", ["attitude", "position"])
def test_fly_commands_the_entry_and_logs_the_trajectory(tmp_path, monkeypatch, setpoint):
    """With the trajectory's entry, what flies the track (our controller in `attitude`, the
    autopilot's cascade on SET_POSITION_TARGET_LOCAL_NED in `position`) sets off at rest from
    the first point, while the CSV and the tlog's references keep the trajectory, the one
    scored (x east: 0.5 m/s at the start of track)."""
    scenario = scenario_file(tmp_path, "entry", "duration_s: 20", "duration_s: 4")
    scenario.write_text(scenario.read_text().replace("  yaw_rad: 0.0\n", "  yaw_rad: 0.0\n  entry_accel_m_s2: 3.0\n", 1))
    flown = {}  # time_boot_ms -> east velocity commanded
    if setpoint == "attitude":
        update = CascadeController.update_position

        def spy(self, pos, vel, ref, t_s):
            flown[round(t_s * 1000.0)] = ref.vel[0]
            return update(self, pos, vel, ref, t_s)
        monkeypatch.setattr(CascadeController, "update_position", spy)
    log = tmp_path / "entry.csv"
    assert fly_in_process(scenario, None if setpoint == "position" else "ladrc-cism", setpoint, log=log)[0] == 0
    meta, cols, phases = read_csv_log(log)
    t_ms = np.round(1000.0 * cols["t"]).astype(int)
    # track starts on the last settle sample (logged as settle: a sample's row is its phase's)
    start_ms = int(t_ms[[p == "settle" for p in phases]][-1])
    tracked = t_ms[[p == "track" for p in phases]]
    traj = Trajectory(load_scenario(scenario).trajectory)
    scored = {m.time_boot_ms: m.vy for m in tlog_messages(log, "POSITION_TARGET_LOCAL_NED")}
    if setpoint == "position":
        flown = {m.time_boot_ms: m.vy for m in tlog_messages(log, "SET_POSITION_TARGET_LOCAL_NED")}
    # `attitude` flies the reference of when its command acts, a few ms on (the link's round trip)
    ahead = 1e-6 if setpoint == "position" else 0.02
    assert flown[start_ms] == pytest.approx(0.0, abs=ahead)  # at rest at the start of track
    for when in (int(tracked[0]), int(tracked[5]), int(tracked[-1])):
        elapsed_s = (when - start_ms) / 1000.0
        assert scored[when] == pytest.approx(traj.at(elapsed_s)[1][0], abs=1e-6)
        assert flown[when] == pytest.approx(traj.command_at(elapsed_s)[1][0], abs=ahead)
    assert flown[int(tracked[5])] < 0.8 * scored[int(tracked[5])]  # still catching up 0.12 s on
    assert cols["x_ref"][t_ms == tracked[5]][0] == pytest.approx(traj.at((tracked[5] - start_ms) / 1000.0)[0][0], abs=1e-6)


class _PipeClosedAfter:
    """A non-terminal stdout that a reader closes after `lines` writes (`fly ... | head -2`)."""

    def __init__(self, lines):
        self.lines = lines

    def isatty(self):
        return False

    def write(self, text):
        if self.lines <= 0:
            raise BrokenPipeError(32, "Broken pipe")
        self.lines -= 1
        return len(text)

    def flush(self):
        pass


def test_a_closed_stdout_does_not_stop_the_flight(tmp_path, monkeypatch):
    """`offboard fly ... | head -2`: the status display's third line met the closed pipe, and
    the exception ended the flight in its take-off with the vehicle left in OFFBOARD, armed,
    and no setpoints (found 2026-12-24). The display goes off, says so on stderr, and the
    mission completes and lands."""
    import io
    import sys
    err = io.StringIO()
    monkeypatch.setattr(sys, "stdout", _PipeClosedAfter(2))
    monkeypatch.setattr(sys, "stderr", err)
    log = tmp_path / "piped.csv"
    code, wire = fly_in_process(log=log)
    assert code == 0 and not wire.emu.ap.armed and wire.emu.ap.landed
    _, _, phases = read_csv_log(log)
    assert phase_runs(phases) == PHASES
    assert "status display is off" in err.getvalue()


def test_a_fault_of_ours_in_flight_lands_and_keeps_the_log(tmp_path, monkeypatch, capsys):
    """An exception the flight does not expect (a bug, a full disk) in the middle of the
    track: the vehicle is handed to the autopilot and landed before anything else, exit 1,
    one line naming it, the log kept to the end."""
    calls = []
    original = CascadeController.update_position

    def faulty(self, *args, **kwargs):
        calls.append(None)
        if len(calls) == 1200:  # in the track (take-off and settle ~860 samples here, the track 1000)
            raise RuntimeError("a fault of ours")
        return original(self, *args, **kwargs)
    monkeypatch.setattr(CascadeController, "update_position", faulty)
    log = tmp_path / "fault.csv"
    code, wire = fly_in_process(log=log)
    assert code == 1
    assert not wire.emu.ap.armed and wire.emu.ap.landed
    out = capsys.readouterr()
    assert [line for line in out.out.splitlines() if "aborted" in line] == [
        "offboard fly: aborted: RuntimeError: a fault of ours"]
    assert "Traceback" in out.err
    _, _, phases = read_csv_log(log)
    assert "track" in phases and phases[-1] == "land"
    assert log.with_suffix(".stats.json").exists()


@pytest.mark.parametrize("setpoint", ["rates", "torque"])
def test_attitude_telemetry_lost_hands_over_in_the_interfaces_that_close_the_attitude_loop(tmp_path, monkeypatch,
                                                                                              capsys, setpoint):
    """In `rates` and `torque` the companion's attitude loop runs on ATTITUDE: when it stops
    (and the position goes on), the last command would be flown on until PX4's own offboard
    timeout. The companion hands over to hold within ATTITUDE_LOST_S of the autopilot's
    clock, exit 3, one line naming it; the vehicle is still armed and held by the autopilot."""
    from offboard.fly import ATTITUDE_LOST_S, Telemetry
    positions = []
    original = Telemetry.update

    def deaf_to_attitude(self, msg):
        if msg.get_type() == "ATTITUDE" and len(positions) > 1200:  # in the track
            return None
        kind = original(self, msg)
        if kind == "position":
            positions.append(self.pos_time_ms)
        return kind
    monkeypatch.setattr(Telemetry, "update", deaf_to_attitude)
    code, wire = fly_in_process(setpoint=setpoint, log=tmp_path / "deaf.csv")
    assert code == 3
    aborted = [line for line in capsys.readouterr().out.splitlines() if "aborted" in line]
    assert len(aborted) == 1 and "attitude telemetry lost" in aborted[0], aborted
    assert wire.emu.ap.armed and not wire.emu.ap.landed
    assert wire.emu.ap.mode == "AUTO.LOITER"
    # handed over within the bound (+ one position sample) of the last attitude sample
    assert (positions[-1] - positions[1200]) <= 1000.0 * ATTITUDE_LOST_S + 20.0 + 1e-9


def _hovering_emulator(mode=None):
    """The emulator armed and in the air (AUTO.TAKEOFF to its hold at 2.5 m), as a pilot or
    a ground station left it; mode: (main, sub) asked for then, else its hold."""
    from inprocess import InProcessEmulator
    from pymavlink.dialects.v20 import common as mav
    wire = InProcessEmulator(load_scenario("paper-lissajous"))
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    for _ in range(1000):
        wire.step()
    commands = [(mav.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0, 0, 0, 0, 0, 0)),
                (mav.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, float("nan"), float("nan"), float("nan"), 2.5))]
    for cmd, params in commands:
        wire.deliver(gcs.command_long_encode(1, 1, cmd, 0, *params).pack(gcs))
        for _ in range(500):
            wire.step()
    for _ in range(8000):
        wire.step()
    if mode is not None:
        wire.deliver(gcs.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                             *mode, 0, 0, 0, 0).pack(gcs))
        for _ in range(500):
            wire.step()
    wire.down.clear()
    return wire


def test_fly_takes_over_a_vehicle_hovering_in_its_hold(tmp_path, capsys):
    """Found armed and hovering (AUTO.LOITER at 2.5 m, as after a pilot's take-off), fly takes
    the vehicle over where it is: no arming, the setpoint streamed before OFFBOARD level at the
    hover thrust, the take-off phase the ramp from there to the first point, then the mission
    as from the ground. Until 2026-12-24 that setpoint was zero thrust, and the emulated
    vehicle fell from 2.5 m to the ground in about half a second; fly then refused it."""
    wire = _hovering_emulator()
    assert wire.emu.ap.armed and not wire.emu.ap.landed and wire.emu.ap.mode == "AUTO.LOITER"
    height_before = wire.emu.plant.x[2]
    assert height_before > 2.0
    log = tmp_path / "airborne.csv"
    code, _ = fly_in_process(log=log, wire=wire)
    assert code == 0
    assert "taking it over where it is" in capsys.readouterr().out
    assert not wire.emu.ap.armed and wire.emu.ap.landed  # the mission landed it
    _, columns, phases = read_csv_log(log)
    assert phase_runs(phases) == PHASES
    takeoff = np.array([p == "takeoff" for p in phases])
    assert abs(columns["z"][0] - height_before) < 0.2  # it started where it hovered ...
    assert columns["z"][takeoff].min() > height_before - 0.3  # ... and climbed from there, no drop
    assert sum(1 for c in tlog_messages(log, "COMMAND_LONG")
               if c.command == mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM and c.param1 == 1) == 0  # armed already
    m, _ = track_metrics(log)
    assert_within(m)


@pytest.mark.parametrize("mode, extra, why", [
    ((px4.MAIN_AUTO, px4.SUB_AUTO_RTL), (), "in the air in AUTO.RTL"),
    (None, ("--no-arm",), "--no-arm rehearses on the ground"),
])
def test_fly_refuses_a_vehicle_in_the_air_that_is_not_its_to_take(tmp_path, capsys, mode, extra, why):
    """In the air in a mode not held for it (a return, here), or with --no-arm (a rehearsal
    that would switch a flying vehicle's mode for nothing), fly refuses before any setpoint,
    exit 1, on one line naming it; the autopilot keeps flying as it was."""
    wire = _hovering_emulator(mode)
    mode_before = wire.emu.ap.mode
    hold = (px4.MAIN_AUTO, px4.SUB_AUTO_LOITER)
    assert wire.emu.ap.armed and not wire.emu.ap.landed and mode_before == px4.mode_name(*(mode or hold))
    code, _ = fly_in_process(log=tmp_path / "refused.csv", wire=wire, extra=extra)
    assert code == 1
    out = capsys.readouterr().out
    assert why in out, out
    assert wire.emu.ap.mode == mode_before and wire.emu.ap.armed and not wire.emu.ap.landed
    assert wire.emu.ap.setpoint is None  # not one setpoint sent
