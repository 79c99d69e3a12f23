#!/usr/bin/env python3
"""How well offboard.lag reads a flight's GPS delay: the cases of tools/stress_compare.py (or
--random N of its draws beyond the tuning ranges) flown in `sim` by each controller, and for
each flight the GPS's delay, the delay the companion was told, and what offboard.lag reads
off the log (or '-' where the flight says too little); printed, not a test.

    python tools/lag_accuracy.py [--controllers ...] [--seeds 1-2] [--random N --random-seed S]

A last line per controller counts the flights read and gives the reads' error against the
GPS's delay (mean, rms, worst), and how many of them would have been named as told wrongly
(offboard.lag.MISMATCH_S) against how many were told wrongly by that much. Flights that
diverged (non-finite) are left out.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from offboard import lag  # noqa: E402
from offboard.config import load_controller  # noqa: E402
from offboard.parallel import open_pool  # noqa: E402
from offboard.sim import simulate  # noqa: E402

sys.path.insert(0, str(ROOT / "tools"))
from stress_compare import add_case_arguments, case_scenario, chosen_cases  # noqa: E402


def read_case(case, controller, seeds):
    """(GPS delay, delay told, [lag read or None per seed; NaN where the flight diverged])."""
    scenario = case_scenario(case)
    with np.errstate(all="ignore"):
        cols = simulate(scenario, load_controller(controller), seeds=list(seeds), log_internals=False).columns
    reads = []
    for i in range(len(seeds)):
        flight = [cols[c][:, i] for c in lag.COLUMNS]
        if not all(np.all(np.isfinite(c)) for c in flight):
            reads.append(float("nan"))
            continue
        found = lag.position_lag(*flight)
        reads.append(found.lag_s if found else None)
    return scenario.gps.delay_s, scenario.estimator.position_delay_s, reads


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_case_arguments(ap, seeds="1-2")
    args = ap.parse_args()
    seeds, cases = chosen_cases(args)
    jobs = [(case, c, seeds) for case in cases for c in args.controllers]
    with open_pool(args.workers) as pool:
        results = pool.map(read_case, jobs)
    print(f"flight seeds {args.seeds}; per controller: the lag read per seed [s] ('-': too little to tell)")
    print("| case | GPS delay s | told s | " + " | ".join(args.controllers) + " |")
    print("|---|---|---|" + "---|" * len(args.controllers))
    n = len(args.controllers)
    for i, case in enumerate(cases):
        delay, told, _ = results[i * n]
        cells = [" ".join("broke" if r is not None and np.isnan(r) else "-" if r is None else f"{r:.3f}" for r in reads)
                 for _, _, reads in results[i * n:(i + 1) * n]]
        print(f"| {case[0]} | {delay:.3f} | {told:.3f} | " + " | ".join(cells) + " |")
    for k, controller in enumerate(args.controllers):
        errors, flights, named, told_off = [], 0, 0, 0
        for delay, told, reads in results[k::n]:
            for r in reads:
                if r is not None and np.isnan(r):
                    continue
                flights += 1
                told_off += abs(told - delay) > lag.MISMATCH_S + 1e-9
                if r is not None:
                    errors.append(r - delay)
                    named += abs(r - told) > lag.MISMATCH_S + 1e-9
        e = np.array(errors) if errors else np.array([np.nan])
        print(f"{controller}: {len(errors)} of {flights} flights read, error mean {np.mean(e):+.3f} rms "
              f"{np.sqrt(np.mean(e * e)):.3f} worst {np.max(np.abs(e)):.3f} s; named as told wrongly {named}, "
              f"told wrongly by more than {lag.MISMATCH_S:g} s {told_off}")


if __name__ == "__main__":
    main()
