#!/usr/bin/env python3
"""The shipped gains on plants, sensors and trajectories at the edges of the tuning ranges
and beyond them: where does each controller still fly, and does its attitude loop shake?

    python tools/stress_compare.py [--controllers ladrc-cism pid ladrc] [--seeds 1-3] [--workers N] [--accel-aided]
                                   [--random N [--random-seed S]]

Each case is paper-lissajous (or the scenario it names) with some of the quantities of
`tuning.robust.ranges` set (offboard.tuning.drawn_scenario, as a draw of `tune --robust` is
made; the rest the scenario's own), flown 20 s in one process by each controller on each
flight seed. Per controller and case it prints the 3D true e_mse [m] (mean over seeds), the
worst true e_max [m] of any axis and seed, the worst attitude e_mse [rad] (the largest of
roll, pitch and yaw against the attitude loop's reference, of any seed: above ~0.1 rad the
attitude loop is in a limit cycle, which position errors hide), and B where a flight broke
(diverged, or a 2 m error). The cases are chosen to probe, not drawn: none of them is a
tuning draw.

--random N: instead, N cases drawn at random from RANDOM_RANGES, beyond the tuning ranges on
every axis at once (mass 0.5-1.6, motors to 0.1 s, a delay misjudged by up to 0.06 s, a
GPS of 5-100 Hz, half of them behind the autopilot's attitude loop at a P of 3-12, the
Lissajous, FIGURE8 or CIRCLE). Each case's line says its values (an autopilot_attitude_p:
behind the autopilot's attitude loop, else the controller's own); a last line counts the
broken flights per controller, and those broken where another controller held.
"""
import argparse
import dataclasses
import functools
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from offboard import metrics  # noqa: E402
from offboard.config import CONTROLLER_NAMES, load_controller, load_scenario  # noqa: E402
from offboard.parallel import open_pool  # noqa: E402
from offboard.sim import simulate  # noqa: E402
from offboard.sweep import score_cell  # noqa: E402
from offboard.tuning import drawn_scenario  # noqa: E402

sys.path.insert(0, str(ROOT / "tools"))
from fair_compare import seed_range  # noqa: E402

# (label, scenario, values as in tuning.robust.ranges or an attitude_loop, GPS rate [Hz] or None, trajectory changes or None)
FIGURE8 = {"type": "figure8", "amplitude_m": (2.0, 1.0, 0.0), "omega_rad_s": (0.8, 0.0, 0.0)}
CIRCLE = {"type": "circle", "amplitude_m": (2.5, 0.0, 0.0), "omega_rad_s": (1.4, 0.0, 0.0)}
CASES = (
    ("nominal", "paper-lissajous", {}, None, None),
    ("GPS 10 Hz, 0.25 s late", "paper-lissajous", {"gps_delay_s": 0.25}, 10.0, None),
    ("GPS 5 Hz, 0.3 s late", "paper-lissajous", {"gps_delay_s": 0.3}, 5.0, None),
    ("GPS 0.2 s late, told 0.1 s", "paper-lissajous", {"gps_delay_s": 0.2, "delay_error_s": -0.1}, None, None),
    ("GPS 0.1 s late, told 0 (not told)", "paper-lissajous", {"gps_delay_s": 0.1, "delay_error_s": -0.1}, None, None),
    ("GPS 0.25 s late, told 0.1 s", "paper-lissajous", {"gps_delay_s": 0.25, "delay_error_s": -0.15}, None, None),
    ("GPS 0.1 s late, told 0.25 s", "paper-lissajous", {"gps_delay_s": 0.1, "delay_error_s": 0.15}, None, None),
    ("GPS 0.2 s late, told 0.3 s", "paper-lissajous", {"gps_delay_s": 0.2, "delay_error_s": 0.1}, None, None),
    ("GPS 0.3 s late, told 0.4 s", "paper-lissajous", {"gps_delay_s": 0.3, "delay_error_s": 0.1}, None, None),
    ("behind PX4's attitude loop, MC_ROLL_P 4", "paper-lissajous",
     {"attitude_loop": "autopilot", "autopilot_attitude_p": 4.0}, None, None),
    ("behind MC_ROLL_P 3, GPS 0.2 s told 0.15 s", "paper-lissajous",
     {"attitude_loop": "autopilot", "autopilot_attitude_p": 3.0, "gps_delay_s": 0.2, "delay_error_s": -0.05}, None, None),
    ("behind the x450's PX4 attitude loop, motors 0.08 s", "paper-lissajous",
     {"attitude_loop": "autopilot", "motor_time_constant_s": 0.08}, None, None),
    ("behind it, mass 1.25, gusts 5 m/s, motors 0.07 s, link 20 ms", "paper-lissajous",
     {"attitude_loop": "autopilot", "mass_scale": 1.25, "gust_max_m_s": 5.0, "motor_time_constant_s": 0.07,
      "link_latency_s": 0.02}, None, None),
    ("link 50 ms each way", "paper-lissajous", {"link_latency_s": 0.05}, None, None),
    ("mass 0.6", "paper-lissajous", {"mass_scale": 0.6}, None, None),
    ("mass 1.5", "paper-lissajous", {"mass_scale": 1.5}, None, None),
    ("mass 1.25, gusts 5 m/s", "paper-lissajous", {"mass_scale": 1.25, "gust_max_m_s": 5.0}, None, None),
    ("gusts 9 m/s", "paper-lissajous", {"gust_max_m_s": 9.0}, None, None),
    ("motors 0.08 s", "paper-lissajous", {"motor_time_constant_s": 0.08}, None, None),
    ("motors 0.08 s, inertia 1.3", "paper-lissajous", {"motor_time_constant_s": 0.08, "inertia_scale": 1.3},
     None, None),
    ("arms 0.225 m, inertia 1.3, motors 0.06 s", "paper-lissajous",
     {"arm_length_m": 0.225, "inertia_scale": 1.3, "motor_time_constant_s": 0.06}, None, None),
    ("that plant, gusts 5 m/s, GPS 0.1 s late told 0.14 s", "paper-lissajous",
     {"arm_length_m": 0.225, "inertia_scale": 1.3, "motor_time_constant_s": 0.06, "gust_max_m_s": 5.0,
      "gps_delay_s": 0.1, "delay_error_s": 0.04}, None, None),
    ("that plant, gusts 5 m/s, GPS 0.3 s late told 0.32 s", "paper-lissajous",
     {"arm_length_m": 0.225, "inertia_scale": 1.3, "motor_time_constant_s": 0.06, "gust_max_m_s": 5.0,
      "gps_delay_s": 0.3, "delay_error_s": 0.02}, None, None),
    ("mass 0.8, inertia 1.3, figure eight", "paper-lissajous", {"mass_scale": 0.8, "inertia_scale": 1.3}, None,
     FIGURE8),
    ("circle, arms 0.3 m, mass 1.3, inertia 1.25, motors 0.057 s", "paper-lissajous",
     {"arm_length_m": 0.3, "mass_scale": 1.3, "inertia_scale": 1.25, "motor_time_constant_s": 0.057}, None, CIRCLE),
    ("hover in wind, mass 1.3", "hover-gust", {"mass_scale": 1.3}, None, None),
    ("figure8-fast, arms 0.225 m", "figure8-fast", {"arm_length_m": 0.225}, None, None),
)


# --random's ranges, each wider than paper-lissajous's tuning.robust.ranges
RANDOM_RANGES = {"gps_delay_s": (0.0, 0.35), "delay_error_s": (-0.06, 0.06), "mass_scale": (0.5, 1.6),
                 "inertia_scale": (0.7, 1.5), "motor_time_constant_s": (0.015, 0.1), "gust_max_m_s": (0.0, 9.0),
                 "arm_length_m": (0.225, 0.63), "link_latency_s": (0.0, 0.04), "start_yaw_error_rad": (-0.8, 0.8)}
RANDOM_AUTOPILOT_P = (3.0, 12.0)
RANDOM_GPS_RATES_HZ = (5.0, 10.0, 20.0, 50.0, 100.0)


def random_cases(count, seed):
    """`count` cases drawn from RANDOM_RANGES (reproducible by seed), labelled by their values."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(count):
        values = {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in RANDOM_RANGES.items()}
        if rng.random() < 0.5:
            values["attitude_loop"] = "autopilot"
            values["autopilot_attitude_p"] = float(rng.uniform(*RANDOM_AUTOPILOT_P))
        rate = float(rng.choice(RANDOM_GPS_RATES_HZ))
        trajectory = (None, FIGURE8, CIRCLE)[int(rng.integers(0, 3))]
        label = ", ".join(f"{name} {v:.3g}" for name, v in values.items() if name != "attitude_loop")
        label += f", GPS {rate:g} Hz, {trajectory['type'] if trajectory else 'lissajous'}"
        cases.append((label, "paper-lissajous", values, rate, trajectory))
    return cases


@functools.lru_cache(maxsize=None)
def base_scenario(name):
    """A case's scenario, read once per process (a worker flies many cases of one file)."""
    return load_scenario(name)


def case_scenario(case, accel_aided=False):
    _, name, values, rate, trajectory = case
    base = base_scenario(name)
    if accel_aided:
        base = dataclasses.replace(base, estimator=dataclasses.replace(base.estimator, accel_aided=True))
    trajectory = dataclasses.replace(base.trajectory, **trajectory) if trajectory else base.trajectory
    return drawn_scenario(base, values, rate, trajectory)


def fly_case(case, controller, seeds, accel_aided=False):
    """(3D true e_mse mean, worst e_max, broken, worst attitude e_mse) of one controller on
    one case over the seeds, flown as one batch (a pool's task)."""
    with np.errstate(all="ignore"):
        result = simulate(case_scenario(case, accel_aided), load_controller(controller), seeds=list(seeds),
                          log_internals=False)
    mean, _, worst, broken = score_cell(result, 2.0)
    attitude = max(float(np.max(e)) for e in metrics.true_attitude_errors(result.columns).values())
    return mean, worst, broken, attitude


def add_case_arguments(ap, seeds="1-3"):
    """The arguments that choose the controllers, flight seeds, pool and cases (this tool's
    and tools/lag_accuracy.py's); chosen_cases reads them."""
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLER_NAMES), help="names or YAML paths")
    ap.add_argument("--seeds", default=seeds)
    ap.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    ap.add_argument("--random", type=int, metavar="N", help="N cases drawn from RANDOM_RANGES instead of CASES")
    ap.add_argument("--random-seed", type=int, default=1, metavar="S", help="--random's draw seed (default 1)")


def chosen_cases(args):
    """(flight seeds, cases) as add_case_arguments' arguments choose them."""
    return seed_range(args.seeds), random_cases(args.random, args.random_seed) if args.random else CASES


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_case_arguments(ap)
    ap.add_argument("--accel-aided", action="store_true",
                    help="every case with the scenario's estimator.accel_aided on (the accelerometer in the prediction)")
    args = ap.parse_args()
    seeds, cases = chosen_cases(args)
    jobs = [(case, c, seeds, args.accel_aided) for case in cases for c in args.controllers]
    print(f"flight seeds {args.seeds}; per controller: 3D true e_mse [m] / worst e_max [m] / worst attitude e_mse "
          f"[rad], B: broken")
    print("| case | " + " | ".join(args.controllers) + " |")
    print("|---|" + "---|" * len(args.controllers))
    with open_pool(args.workers) as pool:
        scores = pool.map(fly_case, jobs)
    n = len(args.controllers)
    for i, case in enumerate(cases):
        cells = []
        for mean, worst, broken, attitude in scores[i * n:(i + 1) * n]:
            cells.append(f"{'**B** ' if broken else ''}{mean:.3f} / {worst:.2f} / {attitude:.3f}")
        print(f"| {case[0]} | " + " | ".join(cells) + " |", flush=True)
    broken = [[bool(score[2]) for score in scores[i * n:(i + 1) * n]] for i in range(len(cases))]
    print("broken (of which another controller held): " + ", ".join(
        f"{c} {sum(row[k] for row in broken)} ({sum(row[k] and not all(row) for row in broken)})"
        for k, c in enumerate(args.controllers)))


if __name__ == "__main__":
    main()
