#!/usr/bin/env python3
"""Does CISM track better sliding or linear? The shipped ladrc-cism gains with the boundary
layer mu scaled down, on the gusty paper-lissajous, seeds 1-3 (true e_mse, means).

    python tools/cism_layer.py

A thin layer makes the law slide (|s| >= mu, tanh(s/mu) saturated) most of the time; the
shipped (tuned) mu keeps it inside the layer, where tanh is linear and CISM acts as a
linear law with an integrator (eq. 32).
"""
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from offboard.config import load_controller, load_scenario  # noqa: E402
from offboard.metrics import axis_metrics  # noqa: E402
from offboard.sim import simulate  # noqa: E402


def main():
    scenario = load_scenario("paper-lissajous")
    base = load_controller("ladrc-cism")
    print("mu scale   x e_mse  y e_mse  roll e_mse  inside the layer (roll, pitch)")
    for scale in (1.0, 0.5, 0.25, 0.1, 0.03):
        attitude = {a: dict(g, mu=g["mu"] * scale) for a, g in base.attitude.items()}
        cfg = dataclasses.replace(base, attitude=attitude)
        rows = []
        for seed in (1, 2, 3):
            result = simulate(scenario.with_seed(seed), cfg)
            m = axis_metrics(result.columns, truth=True)
            inside = [float(np.mean(np.abs(result.internals[f"cism_{a}_surface"]) < attitude[a]["mu"]))
                      for a in ("roll", "pitch")]
            rows.append((m["x"]["e_mse"], m["y"]["e_mse"], m["roll"]["e_mse"], *inside))
        x, y, roll, in_roll, in_pitch = np.mean(rows, axis=0)
        print(f"{scale:<9g}  {x:.4f}   {y:.4f}   {roll:.4f}      {100 * in_roll:.0f}%, {100 * in_pitch:.0f}%")


if __name__ == "__main__":
    main()
