#!/usr/bin/env python3
"""Robust tuning of the three controllers over several tuning seeds, and their comparison.

    python tools/robust_compare.py tune    [--seeds 1-5] [--population 16] [--iterations 40] [--out runs/robust] [--workers N]
                                           [--controllers NAME ...]
    python tools/robust_compare.py compare [--seeds 1-5] [--out runs/robust] [--controllers NAME ...]

tune: `offboard tune --robust` (offboard.tuning.tune_robust, CMA-ES) for every controller
and tuning seed, the same population, iterations, draws and start for all three: the
nominal-tuned sets in configs/controllers/nominal/. Writes OUT/NAME-seedK.yaml (kept if it
is there already).
compare: each of those configs on draws that tuning never saw (paper-lissajous's
tuning.robust ranges and trajectories with draw seed 2: 15 draws besides the nominal one, 20 s each, flight seeds 1-3)
and on the nominal gusty Lissajous (seeds 1-10); per controller the mean and spread over
the tuning seeds of: the CVaR (worst quarter) and the worst of the held-out draws' tracking
cost, the worst held-out 3D true e_mse, and the nominal 3D true e_mse.
"""
import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from offboard import metrics  # noqa: E402
from offboard.config import CONTROLLER_NAMES, load_controller, load_scenario, write_controller_yaml  # noqa: E402
from offboard.parallel import open_pool  # noqa: E402
from offboard.sim import simulate  # noqa: E402
from offboard.tuning import flight_costs, risk, robust_draws, tune_robust  # noqa: E402

sys.path.insert(0, str(ROOT / "tools"))
from fair_compare import seed_range  # noqa: E402

HELD_OUT_DRAW_SEED, HELD_OUT_DRAWS, FLIGHT_SEEDS, NOMINAL_SEEDS = 2, 16, (1, 2, 3), tuple(range(1, 11))


def tune(args):
    scenario = load_scenario("paper-lissajous")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open_pool(args.workers) as pool:  # the same results on any number of workers
        for seed in seed_range(args.seeds):
            for name in args.controllers:
                path = out / f"{name}-seed{seed}.yaml"
                if path.exists():
                    continue
                start = load_controller(str(ROOT / "configs" / "controllers" / "nominal" / f"{name}.yaml"))
                t0 = time.perf_counter()
                cfg, result = tune_robust(start, scenario, "cma", args.population, args.iterations, seed, pool=pool)
                write_controller_yaml(cfg, path)
                print(f"{name} seed {seed}: risk {result.start_cost:.4f} -> {result.best_cost:.4f} "
                      f"({time.perf_counter() - t0:.0f} s) -> {path}", flush=True)


def _xyz(result):
    errors, finite = metrics.true_position_errors(result.columns)
    xyz = np.sqrt(sum(e_mse ** 2 for _, e_mse in errors.values()))
    return np.where(finite, xyz, np.inf)


def evaluate(cfg, draws, rc):
    costs, worst_xyz = [], 0.0
    with np.errstate(all="ignore"):
        for scenario in draws:
            result = simulate(scenario, cfg, seeds=list(FLIGHT_SEEDS), log_internals=False)
            costs.append(float(np.mean(flight_costs(result))))
            worst_xyz = max(worst_xyz, float(np.max(_xyz(result))))
        nominal = simulate(load_scenario("paper-lissajous"), cfg, seeds=list(NOMINAL_SEEDS), log_internals=False)
    c = np.array([costs])
    return (float(risk(c, rc)[0]), float(risk(c, dataclasses.replace(rc, risk="worst"))[0]), worst_xyz,
            float(np.mean(_xyz(nominal))))


def compare(args):
    base = load_scenario("paper-lissajous")
    # draws of another seed, without the corners (tuning flew them)
    rc = dataclasses.replace(base.tuning.robust, seed=HELD_OUT_DRAW_SEED, draws=HELD_OUT_DRAWS,
                             duration_s=base.duration_s, corners=())
    held_out = robust_draws(dataclasses.replace(base, tuning=dataclasses.replace(base.tuning, robust=rc)))[1:]
    print(f"held-out draws: {len(held_out)} (draw seed {HELD_OUT_DRAW_SEED}), {base.duration_s:g} s, flight seeds "
          f"{list(FLIGHT_SEEDS)}; nominal: paper-lissajous seeds {NOMINAL_SEEDS[0]}-{NOMINAL_SEEDS[-1]}")
    print("| controller | gains | CVaR 25% cost | worst cost | worst 3D true e_mse [m] | nominal 3D true e_mse [m] |")
    print("|---|---|---|---|---|---|")
    for name in args.controllers:
        nominal = evaluate(load_controller(str(ROOT / "configs" / "controllers" / "nominal" / f"{name}.yaml")),
                           held_out, rc)
        print(f"| {name} | nominal-tuned | {nominal[0]:.3f} | {nominal[1]:.3f} | {nominal[2]:.3f} | {nominal[3]:.4f} |")
        rows = [evaluate(load_controller(str(Path(args.out) / f"{name}-seed{s}.yaml")), held_out, rc)
                for s in seed_range(args.seeds)]
        mean, std = np.mean(rows, axis=0), np.std(rows, axis=0)
        cells = " | ".join(f"{m:.3f} ± {s:.3f}" for m, s in zip(mean[:3], std[:3]))
        print(f"| {name} | robust, seeds {args.seeds} | {cells} | {mean[3]:.4f} ± {std[3]:.4f} |", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    t = sub.add_parser("tune")
    t.add_argument("--seeds", default="1-5")
    t.add_argument("--population", type=int, default=16)
    t.add_argument("--iterations", type=int, default=40)
    t.add_argument("--out", default="runs/robust")
    t.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    c = sub.add_parser("compare")
    c.add_argument("--seeds", default="1-5")
    c.add_argument("--out", default="runs/robust")
    for p in (t, c):
        p.add_argument("--controllers", nargs="+", default=list(CONTROLLER_NAMES), choices=CONTROLLER_NAMES)
    args = ap.parse_args()
    {"tune": tune, "compare": compare}[args.command](args)


if __name__ == "__main__":
    main()
