#!/usr/bin/env python3
"""The same flight in one process (`offboard sim`) and over MAVLink against `sitl-plant`
(`offboard fly`, each setpoint interface), side by side: e_max / e_mse of the tracking
phase, as the controller received the position.

    python tools/compare_paths.py [--controller ladrc-cism] [--speed 4] [--out runs/paths]

Loopback only, the emulator on a port of its own per flight, every process stopped.
"""
import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from offboard import metrics  # noqa: E402
from offboard.logfile import read_csv_log  # noqa: E402
from sitl_plant import launch  # noqa: E402



def track_metrics(path):
    _, cols, phases = read_csv_log(path)
    keep = np.array([p == "track" for p in phases])
    return metrics.axis_metrics({k: v[keep] for k, v in cols.items()})


def fly(controller, scenario, setpoint, speed, log):
    sitl, port = launch.start(["--scenario", scenario, "--speed", str(speed)], cwd=ROOT,
                              stderr=subprocess.DEVNULL)  # it listens on a port of its own and says which
    try:
        code = subprocess.call([sys.executable, "-m", "offboard.cli", "fly", "--controller", controller,
                                "--scenario", scenario, "--setpoint", setpoint, "--connect", f"udpout:127.0.0.1:{port}",
                                "--log", str(log)], cwd=ROOT, stdout=subprocess.DEVNULL, timeout=300)
    finally:
        sitl.terminate()
        sitl.wait(timeout=10)
    if code != 0:
        raise SystemExit(f"offboard fly --setpoint {setpoint} exited {code}")
    return track_metrics(log)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="ladrc-cism")
    ap.add_argument("--scenario", default="paper-lissajous")
    ap.add_argument("--speed", type=float, default=4.0)
    ap.add_argument("--out", default="runs/paths")
    args = ap.parse_args()
    out = ROOT / args.out
    out.mkdir(parents=True, exist_ok=True)
    sim_log = out / "sim.csv"
    subprocess.check_call([sys.executable, "-m", "offboard.cli", "sim", "--controller", args.controller,
                           "--scenario", args.scenario, "--log", str(sim_log)], cwd=ROOT, stdout=subprocess.DEVNULL)
    rows = [("sim (one process)", track_metrics(sim_log))]
    for setpoint in ("attitude", "rates", "torque"):
        rows.append((f"fly --setpoint {setpoint}", fly(args.controller, args.scenario, setpoint, args.speed,
                                                        out / f"fly-{setpoint}.csv")))
    print(f"{args.controller} on {args.scenario} (seed of the scenario), tracking phase, measured position; "
          f"command: python tools/compare_paths.py --speed {args.speed:g}")
    print()
    print("| path | x e_max | x e_mse | y e_max | y e_mse | z e_max | z e_mse |")
    print("|---|---|---|---|---|---|---|")
    for name, m in rows:
        print(f"| {name} | " + " | ".join(f"{m[a]['e_max']:.4f} | {m[a]['e_mse']:.4f}" for a in "xyz") + " |")


if __name__ == "__main__":
    main()
