#!/usr/bin/env python3
"""Speed of `offboard report` on a 20-minute flight (issue 5's target: under 2 s), printed
as figures; not a test.

    python tools/bench_report.py [--minutes 20] [--repeats 3] [--keep DIR]

Makes three logs of the same length (in a temporary directory, or DIR):
- CSV: 50 Hz rows with every column a sim log has (the 20 s paper-lissajous sim log,
  repeated with its time shifted);
- .tlog: what the companion records in the `torque` interface at the emulator's stream
  rates: ATTITUDE 250 Hz (as fly requests), LOCAL_POSITION_NED, GLOBAL_POSITION_INT,
  ATTITUDE_QUATERNION, HIGHRES_IMU 50 Hz, GPS_RAW_INT and EXTENDED_SYS_STATE 5 Hz, ALTITUDE
  10 Hz, HEARTBEAT, SYS_STATUS, BATTERY_STATUS, SYSTEM_TIME 1 Hz from the autopilot, and
  from the companion SET_ACTUATOR_CONTROL_TARGET 250 Hz, POSITION_TARGET_LOCAL_NED and
  ATTITUDE_TARGET 50 Hz, HEARTBEAT 1 Hz;
- .ulg: the five topics the report reads at 50 Hz, and sensor_combined at 200 Hz that it
  must skip (a real PX4 log holds many more topics than it reads).
Then times `offboard report LOG --json` on each: in the process (cli.main, imports done)
and as a subprocess (the whole command, interpreter start included), median of repeats.
"""
import argparse
import contextlib
import io
import os
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
os.environ.setdefault("MAVLINK20", "1")

from offboard import cli, frames, px4  # noqa: E402
from offboard.logfile import CsvLogWriter, read_csv_log  # noqa: E402
from ulog_writer import FLIGHT_TOPICS, ULogWriter  # noqa: E402

RATE_HZ = 50


def make_csv(path, minutes, tmp):
    sim_log = Path(tmp) / "sim.csv"
    subprocess.run([sys.executable, "-m", "offboard.cli", "sim", "--controller", "ladrc-cism", "--scenario",
                    "paper-lissajous", "--log", str(sim_log)], cwd=str(ROOT), check=True, capture_output=True)
    text = sim_log.read_text().splitlines()
    header = text[1].split(",")
    meta, columns, _ = read_csv_log(sim_log)
    n_rows = int(minutes * 60 * RATE_HZ)
    period = len(columns["t"]) - 1  # rows 0..999 of the 20 s log, then again 20 s later
    with CsvLogWriter(path, header, {"controller": "ladrc-cism", "scenario": "paper-lissajous", "source": "bench"}) as w:
        for i in range(n_rows):
            j = i % period
            row = [float(columns[c][j]) if c != "t" else (i // period) * period / RATE_HZ + float(columns["t"][j])
                   for c in header if c != "phase"]
            w.write([row[0], "track"] + row[1:])
    return columns, period


def make_tlog(path, minutes, columns, period):
    from pymavlink.dialects.v20 import common as mav
    out = open(path, "wb")
    packets = [0]

    class Sink:
        def write(self, buf):
            out.write(struct.pack(">Q", int(stamp * 1e6)) + bytes(buf))
            packets[0] += 1
    ap = mav.MAVLink(Sink(), srcSystem=1, srcComponent=1)
    comp = mav.MAVLink(Sink(), srcSystem=1, srcComponent=191)
    stamp = 1.7e9
    comp.statustext_send(6, b"offboard: phase track")
    steps = int(minutes * 60 * 250)  # the 250 Hz attitude clock
    for k in range(steps):
        t_ms = 1000 + k * 4
        stamp = 1.7e9 + k * 0.004
        j = (k // 5) % period
        c = {name: float(columns[name][j]) for name in ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw",
                                                         "x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref")}
        if k % 5 == 0:  # 50 Hz
            n, e, d = frames.enu_to_ned(c["x"], c["y"], c["z"])
            ap.local_position_ned_send(t_ms, n, e, d, *frames.enu_to_ned(c["vx"], c["vy"], c["vz"]))
            ap.global_position_int_send(t_ms, 473977420, 85455940, 497500, 9500, 0, 0, 0, 9000)
            ap.attitude_quaternion_send(t_ms, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            ap.highres_imu_send(t_ms * 1000, 0.0, 0.0, -9.8, 0.0, 0.0, 0.0, 0.2, 0.0, 0.4, 950.0, 0.0, 0.0, 25.0, 0x1FFF)
        ap.attitude_send(t_ms, *frames.euler_enu_flu_to_ned_frd(c["roll"], c["pitch"], c["yaw"]), 0.0, 0.0, 0.0)
        comp.set_actuator_control_target_send(t_ms * 1000, 0, 1, 1, [0.01, -0.02, 0.0, 0.39, 0, 0, 0, 0])
        if k % 5 == 0:
            comp.position_target_local_ned_send(t_ms, 1, px4.POS_YAW_RATE_IGNORE,
                                                *frames.enu_to_ned(c["x_ref"], c["y_ref"], c["z_ref"]),
                                                0.0, 0.0, 0.0, 0.0, 0.0, 0.0, frames.yaw_enu_to_ned(c["yaw_ref"]), 0.0)
            q = frames.quat_enu_flu_to_ned_frd(frames.euler_to_quat(c["roll_ref"], c["pitch_ref"], c["yaw_ref"]))
            comp.attitude_target_send(t_ms, px4.ATT_BODY_RATES_IGNORE, list(q), 0.0, 0.0, 0.0, 0.39)
        if k % 50 == 0:  # 5 Hz
            ap.gps_raw_int_send(t_ms * 1000, 3, 473977420, 85455940, 497500, 80, 120, 0, 0, 12)
            ap.extended_sys_state_send(0, 2)
        if k % 25 == 0:
            ap.altitude_send(t_ms * 1000, 497.5, 497.5, 9.5, 9.5, 0.0, -1.0)
        if k % 250 == 0:  # 1 Hz
            ap.heartbeat_send(2, 12, 157, px4.custom_mode(px4.MAIN_OFFBOARD), 4)
            ap.sys_status_send(0, 0, 0, 200, 12000, 500, 80, 0, 0, 0, 0, 0, 0)
            ap.battery_status_send(0, 0, 1, 32767, [4000] * 10, 500, -1, -1, 80)
            ap.system_time_send(int(stamp * 1e6), t_ms)
            comp.heartbeat_send(18, 8, 0, 0, 4)
    out.close()
    return packets[0]


def make_ulog(path, minutes, columns, period):
    topics = dict(FLIGHT_TOPICS)
    topics["sensor_combined"] = ["uint64_t timestamp", "float[3] gyro_rad", "uint32_t gyro_integral_dt",
                                 "int32_t accelerometer_timestamp_relative", "float[3] accelerometer_m_s2",
                                 "uint32_t accelerometer_integral_dt"]
    w = ULogWriter(path, 1_000_000, topics)
    w.write("vehicle_status", 1_000_000, 14)
    n_rows = int(minutes * 60 * RATE_HZ)
    for i in range(n_rows):
        ts = 1_000_000 + i * 20_000
        j = i % period
        c = {k: float(v[j]) for k, v in columns.items()}
        for s in range(4):  # 200 Hz
            w.write("sensor_combined", ts + s * 5000, 0.0, 0.0, 0.0, 5000, 0, 0.0, 0.0, -9.8, 5000)
        w.write("vehicle_local_position", ts, *frames.enu_to_ned(c["x"], c["y"], c["z"]),
                *frames.enu_to_ned(c["vx"], c["vy"], c["vz"]), True, True)
        w.write("vehicle_attitude", ts, *frames.quat_enu_flu_to_ned_frd(frames.euler_to_quat(c["roll"], c["pitch"],
                                                                                           c["yaw"])))
        w.write("trajectory_setpoint", ts, *frames.enu_to_ned(c["x_ref"], c["y_ref"], c["z_ref"]),
                frames.yaw_enu_to_ned(c["yaw_ref"]))
        w.write("vehicle_attitude_setpoint", ts, *frames.quat_enu_flu_to_ned_frd(
            frames.euler_to_quat(c["roll_ref"], c["pitch_ref"], c["yaw_ref"])))
    w.close()
    return n_rows * 8


def time_in_process(path, repeats):
    times = []
    for _ in range(repeats):
        out = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(out):
            code = cli.main(["report", str(path), "--json"])
        times.append(time.perf_counter() - t0)
        assert code == 0, out.getvalue()
    return statistics.median(times), out.getvalue()


def time_subprocess(path, repeats):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "offboard.cli", "report", str(path), "--json"], cwd=str(ROOT), env=env,
                       check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=20.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--keep", metavar="DIR", help="write the logs here and keep them")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(args.keep or tmp)
        where.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        columns, period = make_csv(where / "bench.csv", args.minutes, tmp)
        n_tlog = make_tlog(where / "bench.tlog", args.minutes, columns, period)
        n_ulog = make_ulog(where / "bench.ulg", args.minutes, columns, period)
        print(f"logs of {args.minutes:g} min made in {time.perf_counter() - t0:.1f} s in {where}")
        print(f"{'log':<6}{'size':>9}  {'contents':<42}{'in-process':>11}{'command':>9}  samples")
        rows = (("CSV", "bench.csv", f"{int(args.minutes * 60 * RATE_HZ)} rows x {len(columns) + 1} columns"),
                ("tlog", "bench.tlog", f"{n_tlog / 1e6:.2f} M packets"),
                ("ulg", "bench.ulg", f"{n_ulog / 1e6:.2f} M messages, 6 topics"))
        for kind, name, contents in rows:
            path = where / name
            inproc, out = time_in_process(path, args.repeats)
            sub = time_subprocess(path, args.repeats)
            samples = out.split('"samples": ')[1].split(",")[0]
            print(f"{kind:<6}{path.stat().st_size / 1e6:>7.1f}MB  {contents:<42}{inproc:>9.2f} s{sub:>7.2f} s  {samples}")
        print(f"median of {args.repeats}; target: under 2 s for a 20-minute 50 Hz log")


if __name__ == "__main__":
    main()
