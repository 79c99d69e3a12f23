#!/usr/bin/env python3
"""Speed of `offboard fly` (issue 4's targets), printed as figures; not a test.

    python tools/bench_fly.py [--setpoint torque] [--speed 1]

Flies the paper's mission against `sitl-plant` on loopback (real time by default) and
prints, from the flight's stats.json and /proc: telemetry-in to setpoint-out latency
p50/p99 (from the socket read of the message to the setpoint written), the loop's rate
against the telemetry it runs on, and the companion's peak RSS.
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sitl_plant import launch  # noqa: E402



def peak_rss_mb(pid):
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setpoint", choices=("attitude", "rates", "torque"), default="torque")
    ap.add_argument("--speed", type=float, default=1.0)
    args = ap.parse_args()
    out = Path(tempfile.mkdtemp()) / "bench.csv"
    sitl, port = launch.start(["--speed", str(args.speed)], cwd=ROOT, stderr=subprocess.DEVNULL)  # its own port
    try:
        fly = subprocess.Popen([sys.executable, "-m", "offboard.cli", "fly", "--controller", "ladrc-cism",
                                "--scenario", "paper-lissajous", "--setpoint", args.setpoint,
                                "--connect", f"udpout:127.0.0.1:{port}", "--log", str(out)],
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        rss = None
        deadline = time.monotonic() + 120.0 / args.speed + 60.0
        while fly.poll() is None and time.monotonic() < deadline:
            rss = peak_rss_mb(fly.pid) or rss
            time.sleep(0.5)
        if fly.poll() is None:
            fly.kill()
            raise SystemExit("offboard fly did not finish in time")
        if fly.returncode != 0:
            raise SystemExit(f"offboard fly exited {fly.returncode}:\n{fly.stdout.read()}")
    finally:
        sitl.terminate()
        sitl.wait(timeout=10)
    s = json.loads(out.with_suffix(".stats.json").read_text())
    print(f"offboard fly --setpoint {args.setpoint}, sitl-plant --speed {args.speed:g}, loopback:")
    print(f"  telemetry-in to setpoint-out latency: p50 {s['latency_ms_p50']:.3f} ms, p99 {s['latency_ms_p99']:.3f} ms "
          f"(target p99 < 2 ms), over {s['setpoints_sent']} setpoints")
    print(f"  loop rate: {s['setpoints_per_sample'] * 100:.2f}% of the telemetry it runs on (target within 1%); "
          f"position loop {s['loop_rate_hz']:.2f} Hz by the autopilot's clock; wall jitter p99 {s['jitter_ms_p99']:.2f} ms")
    print(f"  companion peak RSS: {rss:.0f} MB (target < 120 MB)" if rss else "  companion RSS: not measured")


if __name__ == "__main__":
    main()
