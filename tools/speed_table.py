#!/usr/bin/env python3
"""The README's speed table, regenerated from the benchmarks (issue 13); not a test.

    python tools/speed_table.py [--quick]

Runs, one after another so that they do not share the machine: tools/bench_sim.py,
tools/bench_tune.py (the paper-scale two-loop tune in one process), the command
`offboard tune --controller ladrc-cism --population 30 --iterations 100` as a user runs it
(its own process, all cores, start included), tools/bench_parallel.py (`offboard sweep`'s
defaults with --workers 1 and 2) and tools/bench_sitl.py. Each bench writes its figures as
JSON; this prints them as the Markdown table the README carries, with the commit, the date
and the load average around the runs (this machine is shared: quote one run's figures, and
read them with its load). --quick: one repeat and no tune or sweep, a look, not the README's.
"""
import argparse
import datetime
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TUNE_GOAL = ("tune", "--controller", "ladrc-cism", "--population", "30", "--iterations", "100")  # issue 13's command

# (figure's key, what it is, its goal, the command that measures it)
ROWS = (
    ("sim_20s_wall_s", "`sim` of the 20 s paper-lissajous, one vehicle [s]", "< 1", "bench_sim"),
    ("controller_step_us", "ladrc-cism controller step, one vehicle [us]", "< 20", "bench_sim"),
    ("batch_n30_numba_m_steps_s", "batch closed loop, N=30 [M vehicle-steps/s]", ">= 3", "bench_sim"),
    ("batch_n1024_numba_m_steps_s", "batch closed loop, N=1024 [M vehicle-steps/s]", ">= 8", "bench_sim"),
    ("tune_command_wall_s", f"`offboard {' '.join(TUNE_GOAL)}`, both loops, start included [s]", "< 12",
     "the command"),
    ("tune_in_process_wall_s", "the same tune in one process, imports done [s]", "", "bench_tune"),
    ("sweep_speedup", "`offboard sweep` defaults, --workers 2 over --workers 1 (sweep.csv identical)",
     ">= 1.7", "bench_parallel"),
    ("speed50_ground_x", "`sitl-plant --speed 50` on the ground, every default stream [emulator s per wall s]",
     ">= 45", "bench_sitl"),
    ("speed50_hovering_x", "`sitl-plant --speed 50` hovering, every default stream", ">= 45", "bench_sitl"),
)


def run(cmd):
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, *cmd], cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"speed_table: {' '.join(cmd)} failed (exit {r.returncode}): {r.stderr.strip()[-400:]}")
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one repeat, no tune or sweep (a look, not the README's figures)")
    args = ap.parse_args()
    figures = {}
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="speed_table-") as tmp:
        def bench(name, *extra):
            path = Path(tmp) / f"{name}.json"
            run([f"tools/{name}.py", *extra, "--json", str(path)])
            figures.update(json.loads(path.read_text()))

        repeats = ["--repeats", "1" if args.quick else "3"]
        bench("bench_sim", *repeats)
        if not args.quick:
            bench("bench_tune")
            figures["tune_command_wall_s"] = run(["-m", "offboard.cli", *TUNE_GOAL, "--out", str(Path(tmp) / "tuned.yaml")])
            bench("bench_parallel")
            figures["sweep_speedup"] = figures["sweep_workers1_wall_s"] / figures["sweep_workers2_wall_s"]
        bench("bench_sitl", *repeats)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip() or "unknown"
    print(f"Measured {datetime.date.today()} at {commit} on {os.cpu_count()} cores by `python tools/speed_table.py`"
          f"{' --quick (not the figures to quote)' if args.quick else ''}; load average {load_before:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after.\n")
    print("| figure | measured | goal | by |")
    print("|---|---|---|---|")
    for key, what, goal, by in ROWS:
        value = figures.get(key)
        shown = "not run" if value is None else f"{value:.3g}"
        if key == "sweep_speedup" and value is not None and not figures.get("sweep_identical", False):
            shown += " (sweep.csv DIFFERENT)"
        print(f"| {what} | {shown} | {goal} | {by} |")


if __name__ == "__main__":
    main()
