"""Gain search spaces and the batch cost that every tuner here minimises.

A candidate is a vector of log-gains. A whole population is flown as one batch: vehicle
j flies candidate j // S on seed j % S, every law holding one gain per vehicle.
The symmetric X450 (Ixx = Iyy, equal x/y drag) gets one gain set for x and y and one for
roll and pitch, for every controller alike.
"""
import dataclasses
import math

import numpy as np

from offboard import metrics
from offboard.config import controller_from_gains
from offboard.sim import simulate

# (loop, axes sharing the gain, field, lower bound, upper bound)
_LADRC_POS = [("position", ("x", "y"), "omega_o_rad_s", 0.5, 100.0),
              ("position", ("x", "y"), "omega_c_rad_s", 0.1, 30.0),
              ("position", ("z",), "omega_o_rad_s", 0.5, 100.0),
              ("position", ("z",), "omega_c_rad_s", 0.1, 30.0)]
SPACES = {
    "ladrc-cism": _LADRC_POS + [
        ("attitude", ("roll", "pitch"), "k0", 0.05, 50.0),
        ("attitude", ("roll", "pitch"), "k1", 0.5, 100.0),
        ("attitude", ("roll", "pitch"), "k", 1.0, 1000.0),
        ("attitude", ("roll", "pitch"), "mu", 0.01, 50.0),
        ("attitude", ("yaw",), "k0", 0.05, 50.0),
        ("attitude", ("yaw",), "k1", 0.1, 100.0),
        ("attitude", ("yaw",), "k", 0.1, 1000.0),
        ("attitude", ("yaw",), "mu", 0.01, 50.0)],
    "ladrc": _LADRC_POS + [
        ("attitude", ("roll", "pitch"), "omega_o_rad_s", 1.0, 1000.0),
        ("attitude", ("roll", "pitch"), "omega_c_rad_s", 0.5, 200.0),
        ("attitude", ("yaw",), "omega_o_rad_s", 1.0, 1000.0),
        ("attitude", ("yaw",), "omega_c_rad_s", 0.1, 200.0)],
    "pid": [(loop, axes, f, lo, hi) for loop, groups, fields in (
        ("position", (("x", "y"), ("z",)), (("kp_pos", 0.05, 20.0), ("kp_vel", 0.1, 50.0),
                                            ("ki_vel", 1e-3, 20.0), ("kd_vel", 1e-3, 5.0))),
        ("attitude", (("roll", "pitch"), ("yaw",)), (("kp_att", 0.1, 50.0), ("kp_rate", 0.1, 200.0),
                                                     ("ki_rate", 1e-3, 200.0), ("kd_rate", 1e-4, 5.0))))
        for axes in groups for f, lo, hi in fields],
}


@dataclasses.dataclass(frozen=True)
class CostWeights:
    """Tracking cost per flight: sum over x, y, z of (e_mse + peak * e_max) of the true
    position; a flight that diverges or leaves a `diverged_m` error costs `diverged`."""
    peak: float = 0.25
    diverged_m: float = 5.0
    diverged: float = 100.0


class GainSpace:
    def __init__(self, base_cfg):
        self.base = base_cfg
        self.dims = SPACES[base_cfg.name]
        self.lower = np.log([d[3] for d in self.dims])
        self.upper = np.log([d[4] for d in self.dims])

    @property
    def size(self):
        return len(self.dims)

    def names(self):
        return [f"{loop}.{'/'.join(axes)}.{field}" for loop, axes, field, _, _ in self.dims]

    def encode(self, cfg):
        """Log-gain vector of a controller config (clipped into the bounds)."""
        v = [math.log(max(getattr(cfg, loop)[axes[0]][field], lo)) for loop, axes, field, lo, _ in self.dims]
        return np.clip(np.array(v), self.lower, self.upper)

    def decode(self, vectors, repeat=1, origin=""):
        """Controller config whose gains are arrays: one per vector, each repeated `repeat`
        times (vectors: (P, D) log-gains); a single vector (D,) gives plain floats."""
        vectors = np.clip(np.asarray(vectors, dtype=float), self.lower, self.upper)
        single = vectors.ndim == 1
        position = {a: dict(g) for a, g in self.base.position.items()}
        attitude = {a: dict(g) for a, g in self.base.attitude.items()}
        loops = {"position": position, "attitude": attitude}
        for i, (loop, axes, field, _, _) in enumerate(self.dims):
            value = float(np.exp(vectors[i])) if single else np.repeat(np.exp(vectors[:, i]), repeat)
            for axis in axes:
                loops[loop][axis][field] = value
        return controller_from_gains(self.base, position, attitude, origin)


def flight_costs(result, weights=CostWeights()):
    """Cost of each flight of a batch SimResult (array (N,)), from the true position."""
    cols = result.columns
    total = 0.0
    worst = 0.0
    for axis in ("x", "y", "z"):
        err = cols[f"{axis}_ref"] - cols[f"{axis}_true"]
        e_max, e_mse = metrics.e_max_mse(np.nan_to_num(err, nan=1e6, posinf=1e6, neginf=1e6))
        total = total + e_mse + weights.peak * e_max
        worst = np.maximum(worst, e_max)
    finite = np.all(np.isfinite(cols["x_true"]) & np.isfinite(cols["y_true"]) & np.isfinite(cols["z_true"]), axis=0)
    return np.where(finite & (worst < weights.diverged_m), total, weights.diverged)


def population_cost(space, scenario, vectors, seeds, weights=CostWeights()):
    """Mean cost over `seeds` of each candidate (vectors (P, D)), flown as one batch."""
    vectors = np.atleast_2d(vectors)
    cfg = space.decode(vectors, repeat=len(seeds))
    batch_seeds = [s for _ in range(len(vectors)) for s in seeds]
    with np.errstate(all="ignore"):
        result = simulate(scenario, cfg, seeds=batch_seeds, log_internals=False)
        costs = flight_costs(result, weights)
    return costs.reshape(len(vectors), len(seeds)).mean(axis=1)
