#!/usr/bin/env python3
"""Speed of the in-process system (issue 2's targets), printed as figures; not a test.

    python tools/bench_sim.py [--repeats 5]

Prints medians over repeats of: the 20 s paper-lissajous `sim` (one vehicle, floats), one
hybrid controller step (position + attitude update) for one vehicle and per vehicle at
N=1024, and batch closed-loop vehicle-steps per second at N=30 and N=1024 (compiled,
offboard.compiled, when numba is installed, and the numpy batch for comparison).
"""
import argparse
import json
import importlib.util
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from offboard.config import load_controller, load_scenario  # noqa: E402
from offboard.controllers import Reference, controller_for  # noqa: E402
from offboard.sim import simulate  # noqa: E402


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def controller_step_us(scenario, cfg, n, steps=2000):
    like = np.zeros(n) if n else 0.0
    ctrl = controller_for(cfg, scenario, 0.02, 0.004)
    pos = (like + 0.0, like + 0.0, like + 9.5)
    ctrl.reset(pos, (like, like, like), (like, like, like))
    ref = Reference((0.1, 0.0, 9.5), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    att = (like + 0.01, like - 0.01, like + 0.0)
    rate = (like + 0.0, like + 0.0, like + 0.0)
    t0 = time.perf_counter()
    for k in range(steps):  # on timestamps, the GPS delay compensated, the attitude aiding on: as sim flies it
        ctrl.update_position(pos, (like, like, like), ref, 0.02 * k)
        ctrl.update_attitude(att, rate, 0.02 * k)
    return (time.perf_counter() - t0) / steps * 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", metavar="PATH", help="also write the figures to PATH as JSON (tools/speed_table.py reads them)")
    args = ap.parse_args()
    figures = {}
    sc = load_scenario("paper-lissajous")
    cfg = load_controller("ladrc-cism")
    have_numba = importlib.util.find_spec("numba") is not None

    wall = median_time(lambda: simulate(sc, cfg), args.repeats)
    print(f"sim paper-lissajous 20 s (20,000 plant steps), one vehicle: median {wall:.3f} s wall (target < 1 s)")
    figures["sim_20s_wall_s"] = wall

    one = statistics.median(controller_step_us(sc, cfg, None) for _ in range(args.repeats))
    print(f"ladrc-cism controller step (position + attitude update), one vehicle: median {one:.1f} us (target < 20 us)")
    figures["controller_step_us"] = one
    batch = statistics.median(controller_step_us(sc, cfg, 1024, steps=200) for _ in range(args.repeats))
    print(f"ladrc-cism controller step at N=1024: median {batch:.0f} us, {batch / 1024 * 1000:.0f} ns per vehicle")
    figures["controller_step_n1024_ns_per_vehicle"] = batch / 1024 * 1000

    for n in (30, 1024):
        for compiled in ((True, False) if have_numba else (False,)):
            seeds = list(range(n))
            simulate(sc, cfg, seeds=seeds, duration_s=0.1, log_internals=False, compiled=compiled)  # warm-up / JIT
            dur = 10.0
            t = median_time(lambda: simulate(sc, cfg, seeds=seeds, duration_s=dur, log_internals=False,
                                             compiled=compiled), max(1, args.repeats // 2))
            rate = n * dur * 1000 / t
            kind = "compiled (offboard.compiled)" if compiled else "numpy"
            print(f"batch closed loop N={n:<5} {kind}: median {rate / 1e6:.2f} M vehicle-steps/s "
                  f"({t:.2f} s for {dur:g} s of flight)")
            figures[f"batch_n{n}_{'numba' if compiled else 'numpy'}_m_steps_s"] = rate / 1e6
    if not have_numba:
        print("numba not installed: batch figures are for the pure-numpy path (pip install .[tune])")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()
