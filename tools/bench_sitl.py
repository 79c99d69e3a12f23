#!/usr/bin/env python3
"""Speed of `sitl-plant` (issue 3's targets), printed as figures; not a test.

    python tools/bench_sitl.py [--seconds 10]

1. Real time (--speed 1), 1 kHz physics, all default streams read by a pymavlink client:
   the emulator's CPU use (share of one core) and peak RSS, from /proc.
2. The highest speed it reaches: run with --speed 50 and read how far the emulator's clock
   (time_boot_ms in its heartbeats) moves per wall second.
Loopback only; every process started is stopped.
"""
import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sitl_plant import launch  # noqa: E402



def cpu_seconds(pid):
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def peak_rss_mb(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def run(speed, seconds):
    proc, port = launch.start(["--speed", str(speed)], cwd=ROOT)  # it listens on a port of its own
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # a GCS: the emulator answers whom it has heard from
    try:
        if conn.wait_heartbeat(timeout=10) is None:
            raise SystemExit("no heartbeat from sitl-plant within 10 s")
        time.sleep(1.0)  # past start-up
        while conn.recv_match(blocking=False) is not None:
            pass  # drain what queued up, so that the first timestamp read is a fresh one
        cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
        first_ms = last_ms = None
        count = 0
        while time.monotonic() - wall0 < seconds:
            msg = conn.recv_match(blocking=True, timeout=0.5)
            if msg is None:
                continue
            count += 1
            if msg.get_type() == "ATTITUDE":
                first_ms = msg.time_boot_ms if first_ms is None else first_ms
                last_ms = msg.time_boot_ms
        wall = time.monotonic() - wall0
        cpu = cpu_seconds(proc.pid) - cpu0
        rss = peak_rss_mb(proc.pid)
        emulated = (last_ms - first_ms) / 1000.0 if first_ms is not None else float("nan")
        return cpu / wall, rss, emulated / wall, count / wall
    finally:
        conn.close()
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    cpu, rss, factor, rate = run(1, args.seconds)
    print(f"--speed 1, default streams: CPU {cpu * 100:.1f}% of one core (target < 25%), peak RSS {rss:.0f} MB "
          f"(target < 150 MB), {rate:.0f} messages/s received, clock x{factor:.2f}")
    cpu, rss, factor, rate = run(50, args.seconds)
    print(f"--speed 50 asked: reached x{factor:.1f} real time (target >= 10x), CPU {cpu * 100:.0f}%, "
          f"{rate:.0f} messages/s received")


if __name__ == "__main__":
    main()
