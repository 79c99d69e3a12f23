#!/usr/bin/env python3
"""Speed of `sitl-plant` (issue 3's and issue 13's targets), printed as figures; not a test.

    python tools/bench_sitl.py [--seconds 10] [--repeats 3] [--profile]

1. Real time (--speed 1), 1 kHz physics, all default streams read by a pymavlink client:
   the emulator's CPU use (share of one core) and peak RSS, from /proc.
2. --speed 50, every default stream read and parsed by a client: emulator seconds per wall
   second (how far time_boot_ms of the ATTITUDE it receives moves per wall second), on the
   ground (disarmed, as it boots) and hovering (the client arms it and sends it to take
   off; it holds). Medians over --repeats runs, each its own process.
3. --profile: one more run of each under cProfile, and the share of the emulator's time in
   each part of its loop (cProfile's own cost falls on the Python calls, so the parts made
   of many small calls look bigger than they are: compare shares, not microseconds).
Loopback only; every process started is stopped.
"""
import argparse
import json
import os
import pstats
import select
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from offboard.px4 import FLAG_SAFETY_ARMED  # noqa: E402
from offboard.transport import read_available  # noqa: E402
from sitl_plant import autopilot, environment, launch, physics, protocol, server, transport  # noqa: E402


def cpu_seconds(pid):
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def peak_rss_mb(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def read(conn, seconds):
    """Parse every datagram for `seconds` of wall time, as the companion reads them:
    (messages, the first and the last ATTITUDE's time_boot_ms)."""
    count, first_ms, last_ms = 0, None, None
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if not select.select([conn.port], [], [], 0.2)[0]:
            continue
        for msg in read_available(conn):
            count += 1
            if msg.get_type() == "ATTITUDE":
                first_ms = msg.time_boot_ms if first_ms is None else first_ms
                last_ms = msg.time_boot_ms
    return count, first_ms, last_ms


def command(conn, cmd, *params):
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(1, 1, cmd, 0, *p)


def run(speed, seconds, hover=False, profile_to=None):
    """One sitl-plant at `speed`: (CPU share, peak RSS MB, emulator s per wall s, messages/s)."""
    cmd = [sys.executable] + (["-m", "cProfile", "-o", str(profile_to)] if profile_to else []) + ["-m", "sitl_plant.cli"]
    proc, port = launch.start(["--speed", str(speed)], cwd=ROOT, command=cmd)  # a port of its own
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)  # a GCS: the emulator answers whom it has heard from
    try:
        if conn.wait_heartbeat(timeout=10) is None:
            raise SystemExit("no heartbeat from sitl-plant within 10 s")
        read(conn, 1.0)  # past start-up, and a GPS fix
        if hover:
            command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            command(conn, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"), float("nan"))
            read(conn, 20.0 / speed + 0.5)  # the climb, then it holds
            hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=2)
            if hb is None or not hb.base_mode & FLAG_SAFETY_ARMED:
                raise SystemExit("sitl-plant did not arm for the hover run")
        read(conn, 0.3)  # drain what queued up, so that the first timestamp read is a fresh one
        cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
        count, first_ms, last_ms = read(conn, seconds)
        wall = time.monotonic() - wall0
        cpu = cpu_seconds(proc.pid) - cpu0
        rss = peak_rss_mb(proc.pid)
        emulated = (last_ms - first_ms) / 1000.0 if first_ms is not None else float("nan")
        return cpu / wall, rss, emulated / wall, count / wall
    finally:
        conn.close()
        proc.terminate()  # SIGTERM: it stops cleanly (and cProfile writes its file)
        try:
            proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def key(fn):
    code = fn.__code__
    return code.co_filename, code.co_firstlineno, code.co_name


PHYSICS = (physics.RigidBodyStepper.step, physics.ground_contact)
PLANT = (environment.Plant.advance, environment.Plant.gps_sample, environment.Imu.sample,
         environment.Imu.specific_force)
AUTOPILOT = (autopilot.Autopilot.on_imu, autopilot.Autopilot.on_gps, autopilot.Autopilot.tick, server.Battery.step)
STREAMS = (protocol.Protocol.send_due_streams, protocol.Protocol.update_rate_mult, protocol.Protocol.announce)
SOCKET_OUT = (transport.FaultyLink.write, transport.FaultyLink.flush)
SOCKET_IN = (transport.FaultyLink.receive, server.Emulator.handle)


def shares(path):
    """The emulator loop's time by part, as fractions of Emulator.run's."""
    stats = pstats.Stats(str(path)).stats
    cum = {k: v[3] for k, v in stats.items()}

    def total(fns):
        return sum(cum.get(key(f), 0.0) for f in fns)

    run_s = total((server.Emulator.run,))
    phys = total(PHYSICS)  # inside Plant.advance
    out = total(SOCKET_OUT)
    queued = total(SOCKET_OUT[:1])  # the frames handed to the link inside the streams; flush sends them
    sleep = sum(v for k, v in cum.items() if k[2] == "<built-in method time.sleep>")
    parts = {
        "physics (RK4 step, ground)": phys,
        "wind, GPS, IMU, estimate": total(PLANT) - phys,
        "autopilot (PX4 cascade, rules, battery)": total(AUTOPILOT),
        "streams (fields, encoding)": total(STREAMS) - queued,
        "socket writes (loss, latency, sendto)": out,
        "socket reads and handling": total(SOCKET_IN),
        "sleep": sleep,
    }
    parts["the clock loop and step() themselves"] = run_s - sum(parts.values())
    return {k: v / run_s for k, v in parts.items()}


def median_run(speed, seconds, repeats, hover):
    results = [run(speed, seconds, hover) for _ in range(repeats)]
    return [statistics.median(r[i] for r in results) for i in range(4)], [r[2] for r in results]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="wall seconds measured per run")
    ap.add_argument("--repeats", type=int, default=3, help="runs per figure (medians)")
    ap.add_argument("--profile", action="store_true", help="and the share of each part of the loop, by cProfile")
    ap.add_argument("--json", metavar="PATH", help="also write the figures to PATH as JSON (tools/speed_table.py reads them)")
    args = ap.parse_args()
    figures = {}
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    cpu, rss, factor, rate = run(1, args.seconds)
    print(f"--speed 1, default streams: CPU {cpu * 100:.1f}% of one core (target < 25%), peak RSS {rss:.0f} MB "
          f"(target < 150 MB), {rate:.0f} messages/s received, clock x{factor:.2f}")
    figures.update(speed1_cpu_share=cpu, speed1_peak_rss_mb=rss)
    for hover in (False, True):
        (cpu, _, factor, rate), each = median_run(50, args.seconds, args.repeats, hover)
        # per second of its CPU: what it reaches on a core of its own (this machine is shared)
        print(f"--speed 50, every default stream read, {'hovering' if hover else 'on the ground'}: "
              f"x{factor:.1f} emulator s per wall s (target >= 45), median of {args.repeats} "
              f"({', '.join(f'{f:.1f}' for f in each)}), CPU {cpu * 100:.0f}% (x{factor / cpu:.1f} per CPU s), "
              f"{rate:.0f} messages/s received")
        figures[f"speed50_{'hovering' if hover else 'ground'}_x"] = factor
    if args.profile:
        with tempfile.TemporaryDirectory() as tmp:
            for hover in (False, True):
                path = Path(tmp) / "emulator.prof"
                _, _, factor, _ = run(50, args.seconds, hover, profile_to=path)
                print(f"profile, --speed 50 {'hovering' if hover else 'on the ground'} (x{factor:.1f} under cProfile):")
                for part, share in shares(path).items():
                    print(f"  {share * 100:5.1f}%  {part}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()
