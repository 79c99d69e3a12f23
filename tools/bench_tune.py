#!/usr/bin/env python3
"""Speed of `offboard tune` at the paper's scale (issue 5's target), printed; not a test.

    python tools/bench_tune.py [--population 30] [--iterations 100] [--optimizer afoa]

A paper-scale run: population 30, 100 iterations, 5 s flights at the plant's 1 ms, i.e.
30 x 100 x 5,000 = 15 million vehicle-steps per loop; `offboard tune` tunes two loops
(attitude, then position), so the whole run is twice that. Prints the wall time of the
whole run and of each loop, the vehicle-steps per second, and the median wall time of one
iteration (one batch of the population) per loop.
"""
import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from offboard.config import load_controller, load_scenario  # noqa: E402
from offboard.sim import PLANT_DT_S  # noqa: E402
from offboard.tuning import tune  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="ladrc-cism")
    ap.add_argument("--scenario", default="paper-step")
    ap.add_argument("--optimizer", default="afoa")
    ap.add_argument("--population", type=int, default=30)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--json", metavar="PATH", help="also write the figures to PATH as JSON (tools/speed_table.py reads them)")
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    start = load_controller(args.controller)
    tune(start, scenario, args.optimizer, 4, 1, 1)  # warm-up: numba compiles the batch physics once

    stamps = {"attitude": [], "position": []}

    def progress(stage, done, total, best):
        stamps[stage].append(time.perf_counter())

    t0 = time.perf_counter()
    _, stages = tune(start, scenario, args.optimizer, args.population, args.iterations, 1, progress)
    wall = time.perf_counter() - t0
    steps_per_flight = round(scenario.tuning.duration_s / PLANT_DT_S)
    per_loop = args.population * len(scenario.tuning.seeds) * args.iterations * steps_per_flight
    print(f"offboard tune {start.name} ({args.optimizer}), population {args.population} x {args.iterations} "
          f"iterations per loop, {scenario.tuning.duration_s:g} s flights at 1 ms, {len(scenario.tuning.seeds)} seed(s)")
    previous = t0
    for r in stages:
        s = stamps[r.stage]
        iteration_s = statistics.median(b - a for a, b in zip([previous] + s[:-1], s))
        print(f"  {r.stage} loop: {s[-1] - previous:6.1f} s for {per_loop / 1e6:.0f} M vehicle-steps "
              f"({per_loop / (s[-1] - previous) / 1e6:.2f} M/s), one iteration median {iteration_s:.3f} s; "
              f"index {r.start_cost:.4g} -> {r.best_cost:.4g}")
        previous = s[-1]
    print(f"whole run (both loops, {2 * per_loop / 1e6:.0f} M vehicle-steps): {wall:.1f} s wall "
          f"(target: a 15 M vehicle-step run in < 120 s)")
    if args.json:
        Path(args.json).write_text(json.dumps({"tune_in_process_wall_s": wall, "population": args.population,
                                               "iterations": args.iterations}, indent=1))


if __name__ == "__main__":
    main()
