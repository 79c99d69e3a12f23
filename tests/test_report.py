"""`offboard report` on every log kind: eq. (46) against values computed by hand, the same
flight scored from its CSV, its .tlog and a .ulg, PX4's own sample log, the Table 3
comparison, and bad logs refused with one line.

Tolerances: the CSV holds six decimals (5e-7 of rounding); the .tlog and the .ulg hold
float32, whose step at a 10 m coordinate is 9.5e-7 m (5e-7 of rounding) and at an angle
below pi 2.4e-7 rad. A per-sample error therefore differs by at most about 1e-6 between the
formats, and so do e_max and e_mse (both are 1-Lipschitz in the errors); the tests allow
1e-5, ten times that.
"""
import dataclasses
import json
import math
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, load_strict_json
from inprocess import fly_in_process
from offboard import metrics
from offboard.logfile import read_csv_log, strict_json
from offboard.logs import read_log
from ulog_writer import FLIGHT_TOPICS, write_flight_ulog

FORMAT_TOL = 1e-5
# PX4's own SITL sample log (a .ulg flown by PX4, not by us), where the environment says it is
PX4_SAMPLE = Path(os.environ["PX4_SAMPLE_ULOG"]).resolve() if os.environ.get("PX4_SAMPLE_ULOG") else None
HEADER = ",".join(("t", "phase", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "x_ref", "y_ref",
                   "z_ref", "roll_ref", "pitch_ref", "yaw_ref", "thrust_n"))


def _json(proc):
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def _bad(proc, *words):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _assert_same_axes(a, b, tol=FORMAT_TOL):
    for axis in metrics.AXES:
        for index in ("e_max", "e_mse"):
            assert a[axis][index] == pytest.approx(b[axis][index], abs=tol), (axis, index)


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory, run_offboard):
    path = tmp_path_factory.mktemp("report") / "sim.csv"
    proc = run_offboard("sim", "--controller", "ladrc-cism", "--scenario", "paper-lissajous", "--log", path)
    assert proc.returncode == 0, proc.stderr
    return path


# ----------------------------------------------------------------------------- eq. (46)

def test_eq46_by_hand():
    # l = ref - measured = [-0.5, 0, 1, -0.5]: e_max = 1, e_mse = sqrt((0.25 + 0 + 1 + 0.25) / 4)
    err = metrics.tracking_errors([1.0, 2.0, 3.0, 4.0], [1.5, 2.0, 2.0, 4.5])
    assert list(err) == [-0.5, 0.0, 1.0, -0.5]
    e_max, e_mse = metrics.e_max_mse(err)
    assert e_max == 1.0 and e_mse == pytest.approx(math.sqrt(0.375), abs=1e-15)
    # angles wrap: 3.1 - (-3.1) = 6.2 rad is -0.0831853... rad the short way round
    e_max, e_mse = metrics.e_max_mse(metrics.tracking_errors([3.1, 0.0], [-3.1, 0.0], angle=True))
    assert e_max == pytest.approx(2 * math.pi - 6.2, abs=1e-12)
    assert e_mse == pytest.approx((2 * math.pi - 6.2) / math.sqrt(2), abs=1e-12)


def test_report_of_a_hand_made_log(run_offboard, tmp_path):
    """Four rows whose errors are chosen by hand: x errors -0.5, 0, 1, -0.5 (as above),
    y errors 0.2 everywhere, z 0 but one 0.3, yaw across the +-pi seam."""
    rows = [
        # t  x    y    z    yaw   x_ref y_ref z_ref yaw_ref
        (0.0, 1.5, 0.0, 9.5, 3.1, 1.0, 0.2, 9.5, -3.1),
        (0.1, 2.0, 0.0, 9.5, 3.1, 2.0, 0.2, 9.8, -3.1),
        (0.2, 2.0, 0.0, 9.5, 3.1, 3.0, 0.2, 9.5, -3.1),
        (0.3, 4.5, 0.0, 9.5, 3.1, 4.0, 0.2, 9.5, -3.1),
    ]
    lines = ["# offboard-log controller=hand scenario=none", HEADER]
    for t, x, y, z, yaw, xr, yr, zr, yawr in rows:
        lines.append(f"{t},track,{x},{y},{z},0,0,0,0.01,0,{yaw},{xr},{yr},{zr},0.01,0.02,{yawr},14.9")
    path = tmp_path / "hand.csv"
    path.write_text("\n".join(lines) + "\n")
    axes = _json(run_offboard("report", path, "--json"))["logs"][0]["axes"]
    assert axes["x"] == pytest.approx({"e_max": 1.0, "e_mse": math.sqrt(0.375)}, abs=1e-12)
    assert axes["y"] == pytest.approx({"e_max": 0.2, "e_mse": 0.2}, abs=1e-12)
    assert axes["z"] == pytest.approx({"e_max": 0.3, "e_mse": 0.15}, abs=1e-12)  # sqrt(0.09 / 4)
    assert axes["roll"] == pytest.approx({"e_max": 0.0, "e_mse": 0.0}, abs=1e-12)
    assert axes["pitch"] == pytest.approx({"e_max": 0.02, "e_mse": 0.02}, abs=1e-12)
    wrapped = 2 * math.pi - 6.2
    assert axes["yaw"] == pytest.approx({"e_max": wrapped, "e_mse": wrapped}, abs=1e-12)


# ----------------------------------------------------------------------------- Table 3

PAPER_TABLE3 = {  # (controller 1, controller 2, the paper's "% less")
    ("x", "e_max"): (0.1734, 0.2562, 67.68), ("y", "e_max"): (0.1970, 0.2250, 87.56),
    ("z", "e_max"): (0.0217, 0.0979, 22.17), ("x", "e_mse"): (0.0736, 0.1322, 55.67),
    ("y", "e_mse"): (0.1105, 0.1262, 87.56), ("z", "e_mse"): (0.0079, 0.0470, 16.81),
}


@pytest.mark.parametrize("key", PAPER_TABLE3, ids=lambda k: "-".join(k))
def test_percent_less_and_the_papers_erratum(key):
    first, other, papers = PAPER_TABLE3[key]
    less = metrics.percent_less(first, other)
    assert less == pytest.approx(100 * (other - first) / other, abs=1e-12)
    assert 100.0 - less == pytest.approx(papers, abs=0.005)  # the paper printed first / other


def test_comparison_table(run_offboard, sim_log, tmp_path):
    other = tmp_path / "pid.csv"
    assert run_offboard("sim", "--controller", "pid", "--scenario", "paper-lissajous", "--log", other).returncode == 0
    report = _json(run_offboard("report", sim_log, other, "--json"))
    assert set(report) == {"logs"}  # DESIGN.md's shape, with or without a comparison
    first, second = (e["axes"] for e in report["logs"])
    proc = run_offboard("report", sim_log, other)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert "% less" in lines[0] and "ladrc-cism" in lines[0] and "pid" in lines[0]
    x_max = lines[1].split()
    assert x_max[:2] == ["x", "e_max"]
    want = metrics.percent_less(first["x"]["e_max"], second["x"]["e_max"])
    assert float(x_max[2]) == pytest.approx(first["x"]["e_max"], abs=5e-5)
    assert float(x_max[3]) == pytest.approx(second["x"]["e_max"], abs=5e-5)
    assert float(x_max[4]) == pytest.approx(want, abs=0.005)


# ----------------------------------------------------------------------------- one flight, three formats

def test_ulog_of_a_sim_log_scores_as_the_csv(run_offboard, sim_log, tmp_path):
    meta, columns, phases = read_csv_log(sim_log)
    ulg = write_flight_ulog(tmp_path / "sim.ulg", columns)
    for window in ((), ("--from", 5, "--to", 10)):
        csv_entry, ulg_entry = _json(run_offboard("report", sim_log, ulg, "--json", *window))["logs"]
        assert ulg_entry["samples"] == csv_entry["samples"] == (1001 if not window else 251)
        assert ulg_entry["duration_s"] == pytest.approx(csv_entry["duration_s"], abs=1e-6)
        _assert_same_axes(ulg_entry["axes"], csv_entry["axes"])


def test_ulog_outside_offboard_needs_phase_all(run_offboard, sim_log, tmp_path):
    meta, columns, phases = read_csv_log(sim_log)
    ulg = write_flight_ulog(tmp_path / "posctl.ulg", columns, nav_state=2)
    _bad(run_offboard("report", ulg), "posctl.ulg", "posctl", "--phase all")
    assert _json(run_offboard("report", ulg, "--json", "--phase", "all"))["logs"][0]["samples"] == 1001


def test_ulog_of_an_attitude_flight_takes_the_companions_phases_and_mission(run_offboard, sim_log, tmp_path):
    """A ULog as PX4 writes one of `fly --setpoint attitude`: no trajectory_setpoint, the
    companion's STATUSTEXTs logged, nav_state OFFBOARD before the track and after it (as PX4
    stays in OFFBOARD from the climb through the landing, and returns to it after the
    disarm). The report takes the companion's phases and the announced scenario's
    trajectory from the "phase track" text: the CSV's numbers over the track rows."""
    meta, columns, phases = read_csv_log(sim_log)
    n = len(columns["t"])
    topics = {k: v for k, v in FLIGHT_TOPICS.items() if k != "trajectory_setpoint"}
    texts = [(0, "offboard: controller ladrc-cism"), (0, "offboard: scenario paper-lissajous"),
             (0, "offboard: phase track"), (n - 100, "offboard: phase return")]
    ulg = write_flight_ulog(tmp_path / "attitude.ulg", columns, topics=topics, texts=texts)
    entry = _json(run_offboard("report", ulg, "--json"))["logs"][0]
    assert (entry["controller"], entry["scenario"]) == ("ladrc-cism", "paper-lissajous")
    assert entry["samples"] == n - 100
    csv_entry = _json(run_offboard("report", sim_log, "--json", "--to", float(columns["t"][n - 101])))["logs"][0]
    _assert_same_axes(entry["axes"], csv_entry["axes"])
    # without the texts, the nav state's OFFBOARD rows have no position reference to score
    plain = write_flight_ulog(tmp_path / "plain.ulg", columns, topics=topics)
    _bad(run_offboard("report", plain), "plain.ulg", "x_ref", "never given")


def test_ulog_of_a_position_flight_with_an_entry_scores_the_trajectory(run_offboard, sim_log, tmp_path):
    """In a `position` flight of a trajectory with an entry PX4 logs the catch-up it flew as
    its trajectory_setpoint; the report scores the announced scenario's trajectory instead,
    as the CSV does. Announcing a scenario without the entry, PX4's setpoint is scored."""
    meta, columns, phases = read_csv_log(sim_log)
    n = len(columns["t"])
    scenario = tmp_path / "entry.yaml"
    text = (ROOT / "configs" / "scenarios" / "paper-lissajous.yaml").read_text()
    scenario.write_text(text.replace("  yaw_rad: 0.0\n", "  yaw_rad: 0.0\n  entry_accel_m_s2: 3.0\n", 1))
    from offboard.config import load_scenario
    from offboard.trajectory import Trajectory
    traj = Trajectory(load_scenario(scenario).trajectory)
    flown = dict(columns)  # PX4's setpoint: the catch-up, from the first row (the "phase track" text's)
    for axis, name in enumerate(("x_ref", "y_ref", "z_ref")):
        flown[name] = np.array([traj.command_at(t - columns["t"][0])[0][axis] for t in columns["t"]])
    assert np.abs(flown["x_ref"] - columns["x_ref"]).max() > 0.05
    entries = []
    for announced in (scenario, "paper-lissajous"):
        texts = [(0, "offboard: controller autopilot"), (0, f"offboard: scenario {announced}"),
                 (0, "offboard: phase track"), (n - 100, "offboard: phase return")]
        ulg = write_flight_ulog(tmp_path / "position.ulg", flown, texts=texts)
        entries.append(_json(run_offboard("report", ulg, "--json"))["logs"][0])
    to = float(columns["t"][n - 101])
    csv_entry = _json(run_offboard("report", sim_log, "--json", "--to", to))["logs"][0]
    _assert_same_axes(entries[0]["axes"], csv_entry["axes"])
    assert entries[1]["axes"]["x"]["e_mse"] != pytest.approx(csv_entry["axes"]["x"]["e_mse"], abs=1e-3)


@pytest.mark.skipif(PX4_SAMPLE is None, reason="PX4_SAMPLE_ULOG is not set (the path of a PX4 SITL .ulg, "
                    "px4-sitl-sample.ulg; CI sets it)")
def test_px4_sample_ulog(run_offboard):
    assert PX4_SAMPLE.is_file(), f"PX4_SAMPLE_ULOG: no such file {PX4_SAMPLE}"
    _bad(run_offboard("report", PX4_SAMPLE), "no 'track' samples", "--phase all")  # it never was in OFFBOARD
    entry = _json(run_offboard("report", PX4_SAMPLE, "--json", "--phase", "all"))["logs"][0]
    # 313 vehicle_local_position samples (10 Hz over 31 s); rows without a valid position or a
    # trajectory_setpoint of less than a second's age are not scored
    assert 150 <= entry["samples"] <= 313
    assert 15.0 <= entry["duration_s"] <= 31.2
    for axis, m in entry["axes"].items():
        assert all(math.isfinite(v) and v >= 0 for v in m.values()), axis
        assert m["e_max"] >= m["e_mse"], axis
    assert entry["axes"]["roll"]["e_max"] < 0.2 and entry["axes"]["x"]["e_max"] < 1.0  # a calm SITL flight


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """One emulated mission (the attitude interface, `fly` against the emulator in this
    process on its clock: tests/inprocess.py): its CSV and tlog, as `offboard fly --log`
    writes them."""
    log = tmp_path_factory.mktemp("flight") / "flight.csv"
    code, _ = fly_in_process("paper-lissajous", "ladrc-cism", "attitude", log=log)
    assert code == 0 and log.exists() and log.with_suffix(".tlog").exists()
    assert "track" in read_csv_log(log)[2]  # it flew the trajectory
    return log, log.with_suffix(".tlog")


@pytest.mark.parametrize("args", [(), ("--phase", "all"), ("--from", 20, "--to", 30)], ids=["track", "all", "window"])
def test_csv_and_tlog_of_one_flight_score_alike(run_offboard, flight, args):
    csv_log, tlog = flight
    t0 = read_csv_log(csv_log)[1]["t"][0]
    if args and args[0] == "--from":
        args = ("--from", t0 + args[1], "--to", t0 + args[3])  # t is the autopilot's boot time in both
    csv_entry, tlog_entry = _json(run_offboard("report", csv_log, tlog, "--json", *args))["logs"]
    assert tlog_entry["samples"] == csv_entry["samples"] > 0
    assert tlog_entry["duration_s"] == pytest.approx(csv_entry["duration_s"], abs=1e-9)
    assert (tlog_entry["controller"], tlog_entry["scenario"]) == ("ladrc-cism", "paper-lissajous")
    _assert_same_axes(tlog_entry["axes"], csv_entry["axes"])


def test_tlog_phases_and_rows_are_the_csvs(flight):
    csv_log, tlog = flight
    _, c, csv_phases = read_csv_log(csv_log)
    meta, t, tlog_phases = read_log(tlog)
    assert meta["source"] == "tlog"
    at = {round(v * 1000): i for i, v in enumerate(t["t"])}
    idx = [at[round(v * 1000)] for v in c["t"]]  # every CSV row is a tlog row (the tlog also has those before take-off)
    assert [tlog_phases[i] for i in idx] == csv_phases
    flown = np.array([p != "land" for p in csv_phases])
    for name in ("x", "y", "z", "vx", "roll", "yaw", "x_ref", "z_ref", "pitch_ref"):
        assert np.all(np.isfinite(c[name][flown])) and np.all(np.isfinite(t[name][idx][flown])), name
        assert np.max(np.abs(c[name][flown] - t[name][idx][flown])) < 2e-6, name
    # while PX4 lands the vehicle the companion sends no references: the CSV logs none for the
    # attitude (and the start point as x_ref), the tlog has none at all
    assert np.all(np.isnan(c["roll_ref"][~flown])) and np.all(np.isnan(t["x_ref"][idx][~flown]))


@pytest.fixture(scope="module")
def autopilot_flight(tmp_path_factory):
    """The same mission in `--setpoint position`: the emulator's PX4-like cascade flies it."""
    log = tmp_path_factory.mktemp("autopilot") / "autopilot.csv"
    code, _ = fly_in_process("paper-lissajous", None, "position", log=log)
    assert code == 0
    return log, log.with_suffix(".tlog")


def test_the_autopilots_flight_beside_ladrc_cism_in_table_3s_layout(run_offboard, flight, autopilot_flight):
    """The controller comes from the log (`autopilot` for a position flight), from its CSV and
    its tlog alike; the comparison is the first log's % less than the autopilot's."""
    csv_log, autopilot_csv = flight[0], autopilot_flight[0]
    entries = _json(run_offboard("report", csv_log, autopilot_csv, autopilot_flight[1], "--json"))["logs"]
    assert [e["controller"] for e in entries] == ["ladrc-cism", "autopilot", "autopilot"]
    _assert_same_axes(entries[1]["axes"], entries[2]["axes"])  # the tlog scores as the CSV
    proc = run_offboard("report", csv_log, autopilot_csv)
    assert proc.returncode == 0, proc.stderr
    head, x_max = proc.stdout.splitlines()[0], proc.stdout.splitlines()[1].split()
    assert "ladrc-cism (fly)" in head and "autopilot (fly)" in head and "% less" in head
    first, other = (e["axes"]["x"]["e_max"] for e in entries[:2])
    assert float(x_max[4]) == pytest.approx(metrics.percent_less(first, other), abs=0.005)


def _ground_station_tlog(tlog, out, autopilot_targets):
    """Our tlog as a ground station would record it: without the companion's STATUSTEXT;
    its targets dropped, or (autopilot_targets) sent as the autopilot's own stream, as PX4
    streams POSITION_TARGET_LOCAL_NED and ATTITUDE_TARGET."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import common
    src = mavutil.mavlink_connection(str(tlog), dialect="common")
    autopilot = common.MAVLink(None, srcSystem=1, srcComponent=1)
    autopilot.robust_parsing = True
    with open(out, "wb") as f:
        while True:
            msg = src.recv_msg()
            if msg is None:
                break
            kind = msg.get_type()
            if kind == "BAD_DATA" or (msg.get_srcComponent() != 1 and kind == "STATUSTEXT"):
                continue
            stamp = struct.pack(">Q", int(msg._timestamp * 1e6))
            if msg.get_srcComponent() != 1 and kind in ("POSITION_TARGET_LOCAL_NED", "ATTITUDE_TARGET"):
                if autopilot_targets:
                    f.write(stamp + msg.pack(autopilot))
                continue
            f.write(stamp + msg.get_msgbuf())
    return out


def test_ground_station_tlog(run_offboard, flight, tmp_path):
    csv_log, tlog = flight
    _, c, csv_phases = read_csv_log(csv_log)
    # phases from the heartbeat: OFFBOARD from before take-off to the land command
    bare = _ground_station_tlog(tlog, tmp_path / "gcs.tlog", autopilot_targets=False)
    _, t, phases = read_log(bare)
    track = t["t"][np.array(phases) == "track"]
    mission = c["t"][np.array([p != "land" for p in csv_phases])]
    assert track[0] <= mission[0] and track[-1] >= mission[-1]
    _bad(run_offboard("report", bare), "gcs.tlog", "x_ref")  # no reference at all: said so
    # the autopilot's targets, held to the samples: over the CSV's track rows the same numbers
    held = _ground_station_tlog(tlog, tmp_path / "gcs-targets.tlog", autopilot_targets=True)
    track_t = c["t"][np.array([p == "track" for p in csv_phases])]
    window = ("--phase", "all", "--from", track_t[0], "--to", track_t[-1])
    csv_entry, gcs_entry = _json(run_offboard("report", csv_log, held, "--json", *window))["logs"]
    assert gcs_entry["samples"] == csv_entry["samples"]
    _assert_same_axes(gcs_entry["axes"], csv_entry["axes"])


# ----------------------------------------------------------------------------- bad logs

def _cut_tlog(tlog, out):
    data = tlog.read_bytes()
    out.write_bytes(data[: len(data) // 2 + 5])  # most likely mid-packet; checked below
    return out


def test_bad_truncated_tlog(run_offboard, flight, tmp_path):
    _, tlog = flight
    cut = _cut_tlog(tlog, tmp_path / "cut.tlog")
    _bad(run_offboard("report", cut), "cut.tlog", "truncated", "byte")


def test_bad_garbled_tlog(run_offboard, flight, tmp_path):
    _, tlog = flight
    data = bytearray(tlog.read_bytes()[:4000])
    data[8 + 12 + data[9] + 8] = 0x00  # the second record's start byte
    path = tmp_path / "garbled.tlog"
    path.write_bytes(bytes(data))
    _bad(run_offboard("report", path), "garbled.tlog", "byte")


def test_bad_tlog_crc_is_skipped_and_said(run_offboard, flight, tmp_path):
    csv_log, tlog = flight
    data = bytearray(tlog.read_bytes())
    meta, t, _ = read_log(tlog)
    # flip one payload byte of the first LOCAL_POSITION_NED: its CRC fails, it is dropped
    i = 0
    while True:
        p = i + 8
        end = p + 12 + data[p + 1] + (13 if data[p + 2] & 1 else 0)
        if data[p] == 0xFD and data[p + 7:p + 10] == b"\x20\x00\x00" and data[p + 5] == data[p + 6] == 1:
            data[p + 10 + 4] ^= 0xFF  # the first byte of x
            break
        i = end
    path = tmp_path / "crc.tlog"
    path.write_bytes(bytes(data))
    proc = run_offboard("report", path, "--phase", "all", "--json")
    assert proc.returncode == 0, proc.stderr
    assert "1 packets with a bad CRC" in proc.stderr
    assert len(read_log(path)[1]["t"]) == len(t["t"]) - 1


def test_bad_truncated_ulog(run_offboard, sim_log, tmp_path):
    ulg = write_flight_ulog(tmp_path / "whole.ulg", read_csv_log(sim_log)[1])
    path = tmp_path / "cut.ulg"
    path.write_bytes(ulg.read_bytes()[:-7])  # the last message loses its end
    _bad(run_offboard("report", path), "cut.ulg", "truncated", "byte")


def test_bad_ulog_without_local_position(run_offboard, sim_log, tmp_path):
    topics = {k: v for k, v in FLIGHT_TOPICS.items() if k != "vehicle_local_position"}
    path = write_flight_ulog(tmp_path / "nopos.ulg", read_csv_log(sim_log)[1], topics=topics)
    _bad(run_offboard("report", path), "nopos.ulg", "vehicle_local_position")


def test_bad_ulog_header_only(run_offboard, tmp_path):
    path = tmp_path / "header.ulg"
    path.write_bytes(b"ULog\x01\x12\x35\x01" + bytes(4))
    _bad(run_offboard("report", path), "header.ulg", "ULog")


@pytest.mark.parametrize("name,content", [
    ("empty.csv", b""),
    ("empty.tlog", b""),
    ("picture.png", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256))),
    ("scenario.yaml", (ROOT / "configs" / "scenarios" / "paper-lissajous.yaml").read_bytes()),
    ("eight-bytes.tlog", bytes(8) + b"\xfd\x1c\x00"),
])
def test_bad_logs_of_the_wrong_kind(run_offboard, tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    _bad(run_offboard("report", path), name)


def test_bad_log_among_good_ones_names_the_bad_one(run_offboard, sim_log, tmp_path):
    path = tmp_path / "empty.ulg"
    path.write_bytes(b"")
    _bad(run_offboard("report", sim_log, path), "empty.ulg")


# ----------------------------------------------------------------------------- rows left out, said

MEASUREMENTS = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "x_true", "y_true", "z_true")


def _with_rows(sim_log, path, rows, columns, value):
    """A copy of sim_log with `columns` set to `value` in the sample rows `rows`."""
    lines = sim_log.read_text().splitlines()
    header = lines[1].split(",")
    for r in rows:
        fields = lines[2 + r].split(",")
        for c in columns:
            fields[header.index(c)] = value
        lines[2 + r] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    return path


def test_report_says_rows_with_a_non_finite_measurement(run_offboard, sim_log, tmp_path):
    """A flight that diverged (600 of its 1001 rows NaN) was scored on the other 401 without a
    word, exit 0: now one line per log says so, and --json counts them (rows_non_finite)."""
    path = _with_rows(sim_log, tmp_path / "diverged.csv", range(401, 1001), MEASUREMENTS, "nan")
    proc = run_offboard("report", path, "--json")
    entry = _json(proc)["logs"][0]
    assert entry["samples"] == 401 and entry["rows_non_finite"] == 600
    assert proc.stderr.strip() == (f"offboard report: {path}: 600 of 1001 rows have a non-finite measurement and are "
                                   "left out of the scores")
    text = run_offboard("report", path, sim_log)
    assert text.returncode == 0 and text.stderr.count("600 of 1001 rows have a non-finite measurement") == 1


def test_report_says_nothing_of_rows_without_a_reference(run_offboard, sim_log, tmp_path):
    """Rows without a reference (fly's landing) are left out by design, and not counted."""
    refs = ("x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref")
    path = _with_rows(sim_log, tmp_path / "landing.csv", range(901, 1001), refs + ("x",), "nan")
    proc = run_offboard("report", path, "--json")
    entry = _json(proc)["logs"][0]
    assert entry["samples"] == 901 and entry["rows_non_finite"] == 0
    assert proc.stderr == ""


def test_report_json_of_non_finite_numbers_is_null(run_offboard, sim_log, tmp_path):
    """A clock that reads inf in the last row made duration_s Infinity, which no JSON reader
    takes: null now, the other numbers as they were."""
    path = _with_rows(sim_log, tmp_path / "clock.csv", [1000], ["t"], "inf")
    proc = run_offboard("report", path, "--json")
    assert proc.returncode == 0, proc.stderr

    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    entry = json.loads(proc.stdout, parse_constant=refuse)["logs"][0]
    assert entry["duration_s"] is None and entry["samples"] == 1001
    assert entry["axes"] == _json(run_offboard("report", sim_log, "--json"))["logs"][0]["axes"]


def test_bad_csv_with_a_column_named_twice(run_offboard, sim_log, tmp_path):
    """A header that names x twice was read with the later column, silently."""
    lines = sim_log.read_text().splitlines()
    header = lines[1].split(",")
    header[header.index("wind_x")] = "x"
    lines[1] = ",".join(header)
    path = tmp_path / "twice.csv"
    path.write_text("\n".join(lines) + "\n")
    _bad(run_offboard("report", path), "twice.csv", "'x'", "2 times")
    from offboard.logfile import LogError
    with pytest.raises(LogError, match="'x'"):
        read_csv_log(path)


def test_strict_json_writes_no_nan():
    """report --json's line and fly's stats: a non-finite number (a diverged flight's) is
    null, numpy scalars and dataclasses plain, so that any JSON reader takes the text."""
    @dataclasses.dataclass
    class Figures:
        e_max: float

    text = strict_json({"track": {"x": Figures(math.nan)}, "lag": [np.float64(0.25), math.inf], "n": np.int64(3)},
                       indent=2)
    assert load_strict_json(text) == {"track": {"x": {"e_max": None}}, "lag": [0.25, None], "n": 3}
