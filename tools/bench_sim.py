#!/usr/bin/env python3
"""Speed of the in-process system (issue 2's targets), printed as figures; not a test.

    python tools/bench_sim.py [--repeats 5]

Prints medians over repeats of: the 20 s paper-lissajous `sim` (one vehicle, floats), one
hybrid controller step (position + attitude update) for one vehicle (also held on one CPU)
and per vehicle at N=1024, and batch closed-loop vehicle-steps per second at N=30 and N=1024 (compiled,
offboard.compiled, when numba is installed, and the numpy batch for comparison).
"""
import argparse
import contextlib
import json
import importlib.util
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from offboard.config import load_controller, load_scenario  # noqa: E402
from offboard.controllers import Reference, controller_for  # noqa: E402
from offboard.sim import simulate  # noqa: E402


@contextlib.contextmanager
def held_on_one_cpu():
    """This process held on the CPU it runs on, where the OS allows it (Linux): left free on
    this 2-core machine, the one-vehicle step measured 21-22 us in some processes and 27-34
    us in others, and 19.4-23 us in every process held on one CPU (either), which is the
    cost of the step without the scheduler moving the process between cores. Yields the
    CPU, or None where the OS does not hold processes."""
    if not hasattr(os, "sched_setaffinity"):
        yield None
        return
    allowed = os.sched_getaffinity(0)
    cpu = min(allowed)
    os.sched_setaffinity(0, {cpu})
    try:
        yield cpu
    finally:
        os.sched_setaffinity(0, allowed)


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
    with held_on_one_cpu() as cpu:
        if cpu is not None:
            held = statistics.median(controller_step_us(sc, cfg, None) for _ in range(args.repeats))
            print(f"  the same held on CPU {cpu} (no migration between cores): median {held:.1f} us")
            figures["controller_step_one_cpu_us"] = held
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
