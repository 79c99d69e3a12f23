"""`offboard sweep`: where each controller holds up and where it breaks.

A grid of gust strength x mass mismatch x GPS delay x GPS rate around a scenario; each cell flown by
each controller over the same seeds (one batch per cell), scored on the true position.
A cell breaks when a flight's state leaves the finite or its position error exceeds
`broken_m`. The cells are independent tasks, flown by a pool of workers (offboard.parallel).
"""
import dataclasses

import numpy as np

from offboard import metrics, parallel
from offboard.config import apply_overrides
from offboard.sim import simulate

COLUMNS = ("controller", "gust_max_m_s", "mass_scale", "gps_delay_s", "gps_rate_hz", "seeds", "e_mse_xyz_m", "e_mse_xyz_std_m",
           "e_max_m", "broken")


def cell_scenario(scenario, gust_max_m_s, mass_scale, gps_delay_s, gps_rate_hz=None):
    """The scenario with its gusts, plant mass (a share of the model's), GPS delay and rate
    (None: the scenario's) replaced; the turbulence intensity keeps its share of the gust
    bound. The companion is told the cell's delay, as a user sets the delay of the GPS they
    fly (the estimator's position_delay_s), where it flies on the raw GPS; an estimate
    (position_estimate ekf) fuses the late GPS at its time and is already predicted to now,
    so the delay the companion is told stays the scenario's."""
    wind = scenario.wind
    intensity = wind.turbulence_intensity_m_s * gust_max_m_s / wind.gust_max_m_s if wind.gust_max_m_s \
        else gust_max_m_s / 4.0
    wind = dataclasses.replace(wind, gust_max_m_s=gust_max_m_s, turbulence_intensity_m_s=intensity)
    plant = apply_overrides(scenario.plant, {"mass_kg": scenario.vehicle.mass_kg * mass_scale}, scenario.path)
    gps = dataclasses.replace(scenario.gps, delay_s=gps_delay_s, rate_hz=gps_rate_hz or scenario.gps.rate_hz)
    known_s = gps_delay_s if scenario.position_estimate.type == "gps" else scenario.estimator.position_delay_s
    return dataclasses.replace(scenario, wind=wind, plant=plant, gps=gps,
                               estimator=dataclasses.replace(scenario.estimator, position_delay_s=known_s))


def score_cell(result, broken_m):
    """(mean and std over seeds of the 3D true e_mse, worst e_max over axes and seeds, broken)."""
    errors, finite = metrics.true_position_errors(result.columns)
    xyz = np.sqrt(sum(e_mse ** 2 for _, e_mse in errors.values()))
    e_max = np.maximum.reduce([worst for worst, _ in errors.values()])
    broken = bool(np.any(~finite) or np.any(e_max > broken_m))
    return float(np.mean(xyz)), float(np.std(xyz)), float(np.max(e_max)), broken


def fly_cell(scenario, cfg, cell, seeds, broken_m):
    """One cell (gust, mass scale, GPS delay, GPS rate) flown by one controller over the
    seeds as one batch: score_cell's (mean, std, worst, broken). A pool's task."""
    gust, mass_scale, delay, rate = cell
    with np.errstate(all="ignore"):
        result = simulate(cell_scenario(scenario, gust, mass_scale, delay, rate), cfg, seeds=list(seeds),
                          log_internals=False)
    return score_cell(result, broken_m)


def sweep(controllers, scenario, gusts, mass_scales, delays, seeds, broken_m=2.0, progress=None, rates=None,
          pool=None):
    """Rows (dicts by COLUMNS) for every controller ((label, config) pairs) and cell;
    rates: GPS rates [Hz] (None: the scenario's). Each (controller, cell) is one task of
    `pool` (offboard.parallel; None: in this process), the rows in the same order and with
    the same numbers whatever the pool; progress(label, cells done, cells, e_mse) as each
    cell of any controller finishes."""
    rates = rates or [scenario.gps.rate_hz]
    seeds = list(seeds)
    cells = [(g, m, d, r) for g in gusts for m in mass_scales for d in delays for r in rates]
    jobs = [(label, cfg, cell) for label, cfg in controllers for cell in cells]
    finished = []

    def done(i, score):
        finished.append(i)
        if progress:
            progress(jobs[i][0], len(finished), len(jobs), score[0])

    scores = (pool or parallel.InProcess()).map(fly_cell, [(scenario, cfg, cell, seeds, broken_m)
                                                            for _, cfg, cell in jobs], done)
    return [dict(zip(COLUMNS, (label, *cell, len(seeds), *score))) for (label, _, cell), score in zip(jobs, scores)]
