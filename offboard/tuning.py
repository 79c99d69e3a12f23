"""Gain search spaces, the batch costs that the tuners here minimise, and `offboard tune`.

A candidate is a vector of log-gains. A population is flown in batches: vehicle j of a
batch flies candidate j // S on seed j % S, every law holding one gain per vehicle; one
batch in this process, or the population split into chunks, a batch each, across a pool of
workers (offboard.parallel), which gives every candidate the same cost to the last bit.
The optimiser stays in this process.
The symmetric X450 (Ixx = Iyy, equal x/y drag) gets one gain set for x and y and one for
roll and pitch, for every controller alike.
"""
import dataclasses
import math

import numpy as np

from offboard import laws, margins, metrics, parallel, shares
from offboard.config import apply_overrides, config_label, controller_from_gains
from offboard.sim import simulate
from offboard.sweep import cell_scenario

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
    position, plus attitude_m_per_rad times the sum over roll, pitch, yaw of the true
    attitude's e_mse against the attitude loop's reference; a flight that diverges or leaves a
    `diverged_m` error costs `diverged`. The attitude term is there because position alone
    hides an attitude loop at the edge of stability: an attitude limit cycle of 0.27 rad rms
    (PID's robust gains with 0.08 s motors) costs the position 0.02 m, so a tuner on position
    alone settles where slower motors or less authority than its draws set the vehicle shaking."""
    peak: float = 0.25
    attitude_m_per_rad: float = 1.0
    diverged_m: float = 5.0
    diverged: float = 100.0


class GainSpace:
    """The log-gains of one controller (loop: only that loop's gains, the rest from base)."""

    def __init__(self, base_cfg, loop=None):
        self.base = base_cfg
        self.dims = [self._with_eq39(d) for d in SPACES[base_cfg.name] if loop is None or d[0] == loop]
        self.lower = np.log([d[3] for d in self.dims])
        self.upper = np.log([d[4] for d in self.dims])

    def _with_eq39(self, dim):
        """A CISM switching gain k stays at or above eq. (39)'s rho + bound where the start
        config states a lumped-disturbance bound for its axes."""
        loop, axes, field, lo, hi = dim
        if field == "k" and loop == "attitude":
            bound = max(self.base.attitude[a].get("disturbance_bound_rad_s2", 0.0) for a in axes)
            lo = min(max(lo, laws.cism_switching_gain(bound)) if bound else lo, hi)
        return loop, axes, field, lo, hi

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
    errors, finite = metrics.true_position_errors(result.columns)
    total = sum(e_mse + weights.peak * e_max for e_max, e_mse in errors.values())
    if weights.attitude_m_per_rad:
        total = total + weights.attitude_m_per_rad * sum(metrics.true_attitude_errors(result.columns).values())
    worst = np.maximum.reduce([e_max for e_max, _ in errors.values()])
    return np.where(finite & (worst < weights.diverged_m) & np.isfinite(total), total, weights.diverged)


def population_cost(space, scenario, vectors, seeds, weights=CostWeights()):
    """Mean cost over `seeds` of each candidate (vectors (P, D)), flown as one batch."""
    vectors = np.atleast_2d(vectors)
    cfg = space.decode(vectors, repeat=len(seeds))
    batch_seeds = [s for _ in range(len(vectors)) for s in seeds]
    with np.errstate(all="ignore"):
        result = simulate(scenario, cfg, seeds=batch_seeds, log_internals=False)
        costs = flight_costs(result, weights)
    return costs.reshape(len(vectors), len(seeds)).mean(axis=1)


# ----------------------------------------------------------------------------- eq. (45)

STAGES = {"attitude": ("roll", "pitch", "yaw"), "position": ("x", "y", "z")}
EFFORT_KEY = {"attitude": "torque_nm2_s", "position": "accel_m2_s3"}


def index_terms(result, stage, steps, step_time_s, settle_band):
    """The terms of eq. (45) per flight (arrays (N,); (1,) for one vehicle), summed over the
    stage's axes, from the true state after the step at step_time_s: ITAE integral t|e| dt,
    settling time t_s [s] (when |e| last left the band; the whole window if it never
    settled), overshoot o_s (past the reference in the step's direction), with e and o_s
    as shares of each axis's step so that axes compare; effort, the stage's integral of
    u^2 dt (torque [N m] for attitude, the acceleration demand [m/s^2] for position)."""
    cols = result.columns
    t = cols["t"] if cols["t"].ndim == 1 else cols["t"][:, 0]
    after = t >= step_time_s - 1e-9
    tau = t[after] - step_time_s
    dt_s = float(t[1] - t[0])
    window_s = float(tau[-1]) + dt_s
    itae = settling = overshoot = 0.0
    for axis, step in zip(STAGES[stage], steps):
        err = metrics.tracking_errors(cols[f"{axis}_ref"][after], cols[f"{axis}_true"][after],
                                      angle=axis in metrics.ANGLE_AXES).reshape(len(tau), -1)
        size = abs(step) if step else 1.0
        share = np.nan_to_num(err / size, nan=1e3, posinf=1e3, neginf=-1e3)
        itae = itae + metrics.sum_over_samples(tau[:, None] * np.abs(share)) * dt_s
        outside = np.abs(share) > settle_band
        samples_to_settle = np.where(outside.any(axis=0), len(tau) - np.argmax(outside[::-1], axis=0), 0)
        settling = settling + np.where(samples_to_settle >= len(tau), window_s, samples_to_settle * dt_s)
        if step:
            overshoot = overshoot + np.max(np.maximum(-share * math.copysign(1.0, step), 0.0), axis=0)
    effort = np.atleast_1d(np.asarray(result.effort[EFFORT_KEY[stage]], dtype=float))
    return {"itae": itae, "effort": effort, "settling_time": settling, "overshoot": overshoot}


def step_index(result, stage, steps, step_time_s, tuning, diverged=1e3):
    """eq. (45) of each flight, a1 ITAE + a2 effort + a3 t_s + a4 o_s with the scenario's
    weights, capped at `diverged`, which is also the cost of a flight that left the finite."""
    terms = index_terms(result, stage, steps, step_time_s, tuning.settle_band)
    w = tuning.attitude_weights if stage == "attitude" else tuning.position_weights
    total = (w.itae * terms["itae"] + w.effort * terms["effort"] + w.settling_time * terms["settling_time"]
             + w.overshoot * terms["overshoot"])
    finite = np.all(np.isfinite(result.columns["x_true"].reshape(len(result.columns["t"]), -1)), axis=0)
    return np.where(finite & np.isfinite(total), np.minimum(total, diverged), diverged)


def stage_steps(scenario, stage):
    """The step of each axis in a stage: the scenario's attitude step, or its position step."""
    if stage == "attitude":
        return scenario.tuning.attitude_step_rad
    if scenario.trajectory.type != "step":
        raise ValueError(f"{scenario.name}: tuning needs a step trajectory (type: step), got {scenario.trajectory.type}")
    return scenario.trajectory.amplitude_m


# The least batch worth a pool's task: on the numpy path a batch's cost is mostly the
# per-step Python of its loop, which a smaller batch pays as well, so a population of the
# paper's 30 split in two ran slower than in one process. A compiled batch (offboard.compiled)
# costs per flight and would gain from chunks of 8 (1.25x on two workers), but the numpy
# path would lose (docs/cluster.md)
MIN_CHUNK_VEHICLES = 64


def stage_cost(space, scenario, vectors, stage, pool=None, done=None):
    """Mean eq. (45) over the scenario's tuning seeds of each candidate (vectors (P, D)),
    flown as 5 s step responses: one batch in this process (pool None, or too few flights
    for chunks of MIN_CHUNK_VEHICLES), or split into chunks of at least that many flights,
    one per slot of the pool at most (offboard.parallel), each chunk a batch; the same costs
    either way. done((start, stop), costs of those candidates) as each chunk finishes."""
    vectors = np.atleast_2d(vectors)
    flights = len(vectors) * len(scenario.tuning.seeds)
    n_chunks = min(pool.slots, flights // MIN_CHUNK_VEHICLES) if pool else 1
    if n_chunks <= 1:
        pool, n_chunks = parallel.InProcess(), 1
    chunks = shares.split(len(vectors), n_chunks)
    costs = pool.map(stage_batch, [(space, scenario, vectors[a:b], stage) for a, b in chunks],
                     done and (lambda i, part: done(chunks[i], part)))
    return np.concatenate(costs)


def stage_batch(space, scenario, vectors, stage):
    """stage_cost of candidates (P, D) flown as one batch (a pool's task)."""
    seeds = scenario.tuning.seeds
    cfg = space.decode(vectors, repeat=len(seeds))
    steps = stage_steps(scenario, stage)
    with np.errstate(all="ignore"):
        result = simulate(scenario, cfg, seeds=[s for _ in range(len(vectors)) for s in seeds],
                          duration_s=scenario.tuning.duration_s, log_internals=False, log_effort=True,
                          attitude_step_rad=steps if stage == "attitude" else None)
        costs = step_index(result, stage, steps, scenario.trajectory.step_time_s, scenario.tuning)
    return costs.reshape(len(vectors), len(seeds)).mean(axis=1)


# ----------------------------------------------------------------------------- offboard tune

OPTIMIZERS = ("afoa", "cma")
INITIAL_SPREAD = 0.25  # AFOA's first search half-width, a share of each bound's width


class _CmaOnArrays:
    """CMA-ES (the `cma` package) behind AFOA's ask/tell on arrays: ask() -> (P, D), tell(x, costs)."""

    def __init__(self, z0, sigma0, population, seed):
        import cma  # the `tune` extra
        self.es = cma.CMAEvolutionStrategy(z0, sigma0, {
            "popsize": population, "bounds": [0.0, 1.0], "seed": seed + 1,  # cma takes seed 0 as "random"
            "verbose": -9, "tolfun": 0.0, "tolx": 0.0, "tolfunhist": 0.0, "tolstagnation": 10 ** 9})

    def ask(self):
        return np.clip(np.array(self.es.ask(), dtype=float), 0.0, 1.0)

    def tell(self, candidates, costs):
        self.es.tell(list(candidates), list(costs))


def make_optimizer(name, z0, population, seed):
    """An ask/tell optimiser on the unit box [0, 1]^D (ask() -> (P, D) array, tell(x, costs));
    both start from the same point with the same spread (AFOA's uniform half-width 0.25 has
    the standard deviation 0.144 that CMA-ES gets as sigma0)."""
    if name == "afoa":
        from offboard.afoa import Afoa
        return Afoa(z0, np.zeros_like(z0), np.ones_like(z0), population=population, seed=seed,
                    range0=INITIAL_SPREAD)
    return _CmaOnArrays(z0, INITIAL_SPREAD / math.sqrt(3.0), population, seed)


@dataclasses.dataclass
class StageResult:
    stage: str
    names: list
    start_cost: float
    best_cost: float
    curve: list          # best index so far after each iteration (iteration 0: the start)
    evaluations: int


class _Counted:
    """progress(stage, candidates flown, candidates of the run, best cost so far) called as
    each chunk of an iteration finishes, on whichever worker; the best shown includes the
    chunks already back (display only: the optimiser gets the whole iteration in order)."""

    def __init__(self, progress, stage, iteration, iterations, population, best):
        self.progress, self.stage, self.total = progress, stage, iterations * population
        self.flown, self.best = iteration * population, best

    def __call__(self, bounds, costs):
        self.flown += bounds[1] - bounds[0]
        self.best = min(self.best, float(np.min(costs)))
        self.progress(self.stage, self.flown, self.total, self.best)


def _minimise(space, x0, stage, optimizer, population, iterations, seed, progress, cost_of, trace=None):
    """The optimiser's loop, on the unit box of `space` from x0: cost_of(x (P, D) log-gains,
    done) -> costs (P,), done counting the candidates flown for the progress bar. The best
    candidate, never worse than the start (iteration 0). trace: a list that gets the best
    log-gains so far after each iteration (iteration 0: x0). Returns (best log-gains,
    StageResult)."""
    width = space.upper - space.lower
    start_cost = float(cost_of(x0[None, :], None)[0])
    best_x, best_cost, curve = x0, start_cost, [start_cost]
    if trace is not None:
        trace.append(x0)
    opt = make_optimizer(optimizer, (x0 - space.lower) / width, population, seed)
    for k in range(iterations):
        z = opt.ask()
        x = space.lower + z * width
        costs = cost_of(x, progress and _Counted(progress, stage, k, iterations, population, best_cost))
        opt.tell(z, costs)
        i = int(np.argmin(costs))
        if costs[i] < best_cost:
            best_x, best_cost = x[i], float(costs[i])
        curve.append(best_cost)
        if trace is not None:
            trace.append(best_x)
    return best_x, StageResult(stage, space.names(), start_cost, best_cost, curve, population * iterations)


def tune(start_cfg, scenario, optimizer="afoa", population=30, iterations=100, seed=1, progress=None, pool=None):
    """Section 5.1: the attitude loop first (attitude steps, position loop off), then the
    position loop with the tuned attitude gains (position steps), each on eq. (45) of 5 s
    flights at the plant's 1 ms, each iteration's population flown as one batch, or as
    chunks across `pool` (offboard.parallel; the same result). The best of each stage, never
    worse than the start (the start is iteration 0). progress(stage, candidates flown,
    candidates of the loop, best index so far). Returns the tuned config (its origin says
    how it was obtained) and a StageResult per stage."""
    cfg, stages = start_cfg, []
    for stage in STAGES:
        space = GainSpace(cfg, loop=stage)
        best_x, result = _minimise(space, space.encode(cfg), stage, optimizer, population, iterations, seed,
                                   progress, lambda x, done: stage_cost(space, scenario, x, stage, pool, done))
        stages.append(result)
        cfg = space.decode(best_x)
    origin = (f"offboard tune: {optimizer} (seed {seed}), population {population} x {iterations} iterations per "
              f"loop, eq. (45) on {scenario.name} steps of {scenario.tuning.duration_s:g} s, tuning seeds "
              f"{list(scenario.tuning.seeds)}, from {config_label(start_cfg.path) or start_cfg.name}; index "
              + ", ".join(f"{r.stage} {r.start_cost:.4g} -> {r.best_cost:.4g}" for r in stages))
    return dataclasses.replace(cfg, origin=origin), stages


# ----------------------------------------------------------------------------- offboard tune --robust

TUNING_DRAWS, VALIDATION_DRAWS = 45, 46  # a draw seed's two random streams (45 as the draws always had)


def robust_draws(scenario, stream=TUNING_DRAWS):
    """The scenarios of `tuning.robust`: draw 0 is the scenario itself, each other draw takes
    every range uniformly and a GPS rate from the list, from the section's own seed (the
    same draws for every controller and candidate), and flies the scenario's trajectory and
    the section's `trajectories` in turn; then each of the section's `corners` flies every
    trajectory. The companion is told each draw's GPS delay plus its `delay_error_s` (a delay
    known only roughly). stream VALIDATION_DRAWS: the section's `validation_draws` others of
    the same seed, none of them the scenario itself, and no corners."""
    rc = scenario.tuning.robust
    rng = np.random.default_rng(np.random.SeedSequence([rc.seed, stream]))
    trajectories = draw_trajectories(scenario)
    draws, count = ([scenario], rc.draws) if stream == TUNING_DRAWS else ([], rc.validation_draws)
    for j in range(len(draws), count):
        value = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in rc.ranges.items()}
        rate = float(rc.gps_rate_hz[rng.integers(len(rc.gps_rate_hz))]) if rc.gps_rate_hz else None
        if rc.attitude_loops:
            value["attitude_loop"] = rc.attitude_loops[rng.integers(len(rc.attitude_loops))]
        draws.append(drawn_scenario(scenario, value, rate, trajectories[j % len(trajectories)]))
    if stream == TUNING_DRAWS:
        for corner in rc.corners:  # drawn_scenario reads the range names; the rate goes on its own
            draws += [drawn_scenario(scenario, corner, corner.get("gps_rate_hz"), t) for t in trajectories]
    return draws


def draw_trajectories(scenario):
    """The trajectories the draws fly in turn: the scenario's, then the section's."""
    return (scenario.trajectory,) + scenario.tuning.robust.trajectories


def draw_groups(scenario, draws):
    """Which of draw_trajectories each draw flies (its index), for risk()."""
    trajectories = draw_trajectories(scenario)
    return [trajectories.index(d.trajectory) for d in draws]


def drawn_scenario(scenario, value, gps_rate_hz, trajectory):
    """The scenario with one draw's values (names of ROBUST_RANGES, and an attitude_loop; a
    name left out keeps the scenario's own value), GPS rate (None: the scenario's) and
    trajectory."""
    s = cell_scenario(scenario, value.get("gust_max_m_s", scenario.wind.gust_max_m_s), value.get("mass_scale", 1.0),
                      value.get("gps_delay_s", scenario.gps.delay_s), gps_rate_hz)
    overrides = {}
    if "inertia_scale" in value:
        overrides["inertia_kg_m2"] = [i * value["inertia_scale"] for i in s.plant.inertia_kg_m2]
    for key in ("motor_time_constant_s", "arm_length_m"):
        if key in value:
            overrides[key] = value[key]
    if "drag_scale" in value:  # the model (the controllers' knowledge) keeps the vehicle's drag
        for key in ("drag_coeff", "linear_drag_n_per_m_s"):
            overrides[key] = [c * value["drag_scale"] for c in getattr(s.plant, key)]
    plant = apply_overrides(s.plant, overrides, scenario.path)
    vehicle = s.vehicle
    if "autopilot_attitude_p" in value:  # the autopilot's own tuning: the same on the aircraft and in its model
        p = value["autopilot_attitude_p"]
        params = tuple(dict(vehicle.autopilot_params, MC_ROLL_P=p, MC_PITCH_P=p).items())
        vehicle = dataclasses.replace(vehicle, autopilot_params=params)
        plant = dataclasses.replace(plant, autopilot_params=params)
    known = max(s.estimator.position_delay_s + value.get("delay_error_s", 0.0), 0.0)
    return dataclasses.replace(s, vehicle=vehicle, plant=plant, trajectory=trajectory,
                               estimator=dataclasses.replace(s.estimator, position_delay_s=known),
                               link_latency_s=value.get("link_latency_s", s.link_latency_s),
                               attitude_loop=value.get("attitude_loop", s.attitude_loop),
                               start_yaw_error_rad=value.get("start_yaw_error_rad", s.start_yaw_error_rad))


def risk(costs, robust_cfg, groups=None):
    """The risk measure over draws of each candidate (costs (P, D)): the worst, or the CVaR,
    the mean of the worst ceil(cvar_share D) draws; with several trajectories, that of each
    trajectory's draws, averaged, so that a manoeuvre's larger errors do not hide the others'.
    groups: the trajectory of each draw (draw_groups; None: draw j flies j mod their number)."""
    turns = 1 + len(robust_cfg.trajectories)
    groups = np.arange(costs.shape[1]) % turns if groups is None else np.asarray(groups)
    per_trajectory = []
    for k in range(turns):
        group = costs[:, groups == k]
        if group.shape[1] == 0:
            continue
        if robust_cfg.risk == "worst":
            per_trajectory.append(group.max(axis=1))
        else:
            worst_k = max(1, int(math.ceil(robust_cfg.cvar_share * group.shape[1])))
            per_trajectory.append(np.sort(group, axis=1)[:, -worst_k:].mean(axis=1))
    return np.mean(per_trajectory, axis=0)


MARGIN_COST_PER_DEG = 0.05  # tuning.robust.phase_margin_deg: 10 degrees short cost half the risk of a good set


def margin_cost(space, scenario, vectors):
    """What each candidate (vectors (P, D)) pays for the degrees its attitude loop's least
    phase margin over the ranges' plants (offboard.margins) falls short of
    tuning.robust.phase_margin_deg; zeros without one."""
    vectors = np.atleast_2d(vectors)
    required = scenario.tuning.robust.phase_margin_deg if scenario.tuning.robust else None
    if required is None or space.base.attitude is None:
        return np.zeros(len(vectors))
    least = margins.least_phase_margin_deg(space.decode(vectors), scenario)
    return MARGIN_COST_PER_DEG * np.maximum(required - np.asarray(least), 0.0)


def robust_cost(space, draws, vectors, seeds, robust_cfg, groups=None, weights=CostWeights(), pool=None, done=None):
    """Risk over the draws of each candidate's tracking cost (mean over seeds), each flight
    `duration_s` long; each draw flown as one batch of the whole population in this process
    (pool None), or across `pool` (offboard.parallel) as one task per draw and chunk of the
    population, as few chunks as give every slot a task; the same costs either way.
    done((start, stop), risk of those candidates) as a chunk's last draw finishes. groups:
    risk()'s. Returns (risk (P,), costs (P, draws))."""
    vectors = np.atleast_2d(vectors)
    pool = pool or parallel.InProcess()
    chunks = shares.split(len(vectors), math.ceil(pool.slots / len(draws)))
    tasks = [(chunk, j) for chunk in chunks for j in range(len(draws))]
    costs = np.empty((len(vectors), len(draws)))
    left = {chunk: len(draws) for chunk in chunks}

    def finished(i, part):
        (a, b), j = tasks[i]
        costs[a:b, j] = part
        left[(a, b)] -= 1
        if done and not left[(a, b)]:
            done((a, b), risk(costs[a:b], robust_cfg, groups))

    pool.map(robust_batch, [(space, draws[j], vectors[a:b], seeds, robust_cfg.duration_s, weights)
                            for (a, b), j in tasks], finished)
    return risk(costs, robust_cfg, groups), costs


def robust_batch(space, scenario, vectors, seeds, duration_s, weights=CostWeights()):
    """Each candidate's tracking cost (mean over seeds) on one draw, candidates (P, D)
    flown as one batch (a pool's task)."""
    cfg = space.decode(vectors, repeat=len(seeds))
    with np.errstate(all="ignore"):
        result = simulate(scenario, cfg, seeds=[s for _ in range(len(vectors)) for s in seeds], duration_s=duration_s,
                          log_internals=False)
        return flight_costs(result, weights).reshape(len(vectors), len(seeds)).mean(axis=1)


def tune_robust(start_cfg, scenario, optimizer="cma", population=16, iterations=30, seed=1, progress=None,
                pool=None):
    """All gains of both loops at once on the risk of the tracking cost over the scenario's
    draws (`tuning.robust`) plus margin_cost, each candidate flying every draw on the tuning
    seeds, across `pool` (offboard.parallel; None: in this process; the same result). The best candidate,
    never worse than the start (iteration 0). progress("robust", candidates flown,
    candidates of the run, best risk so far). Returns (config, StageResult)."""
    rc = scenario.tuning.robust
    draws = robust_draws(scenario)
    seeds = scenario.tuning.seeds
    space = GainSpace(start_cfg)
    trace = []
    groups = draw_groups(scenario, draws)

    def cost_of(x, done):
        return robust_cost(space, draws, x, seeds, rc, groups, pool=pool, done=done)[0] + margin_cost(space, scenario, x)

    best_x, result = _minimise(space, space.encode(start_cfg), "robust", optimizer, population, iterations, seed,
                               progress, cost_of, trace)
    chosen = ""
    if rc.validation_draws:
        best_x, result, chosen = _validated(space, scenario, trace, result, seeds, pool)
    start_cost, best_cost = result.start_cost, result.best_cost
    origin = (f"offboard tune --robust: {optimizer} (seed {seed}), population {population} x {iterations} iterations, "
              f"{rc.risk}{f' {rc.cvar_share:g}' if rc.risk == 'cvar' else ''} of the tracking cost over {len(draws)} "
              f"draws of {scenario.name} (draw seed {rc.seed}; {', '.join(sorted(rc.ranges))}"
              f"{', gps_rate_hz' if rc.gps_rate_hz else ''}"
              f"{', attitude loop (' + '/'.join(rc.attitude_loops) + ')' if rc.attitude_loops else ''}"
              f"{f'; {1 + len(rc.trajectories)} trajectories' if rc.trajectories else ''}"
              f"{f'; {len(rc.corners)} corners' if rc.corners else ''}), {rc.duration_s:g} s flights, tuning seeds {list(seeds)}, "
              f"{f'{MARGIN_COST_PER_DEG:g} per degree of attitude phase margin short of {rc.phase_margin_deg:g}, ' if rc.phase_margin_deg is not None else ''}"
              f"from {config_label(start_cfg.path) or start_cfg.name}; risk {start_cost:.4g} -> {best_cost:.4g}{chosen}")
    cfg = space.decode(best_x)
    if rc.phase_margin_deg is not None and cfg.attitude is not None:
        origin += f"; attitude phase margin {margins.least_phase_margin_deg(cfg, scenario):.1f} deg over the ranges' plants"
    return dataclasses.replace(cfg, origin=origin), result


def _validated(space, scenario, trace, result, seeds, pool):
    """Early stopping on held-out draws: the best candidate so far at `checkpoints` evenly
    spaced iterations (the start among them) flies the section's validation draws, and the one
    with the least mean of its two risks (tuning draws, validation draws: the same measure on
    as many draws again) is chosen. Returns (its log-gains, its StageResult, what the origin
    says of the choice)."""
    rc = scenario.tuning.robust
    iterations = len(trace) - 1
    at = sorted({int(round(k)) for k in np.linspace(0, iterations, rc.checkpoints)})
    at = [k for i, k in enumerate(at) if i == 0 or not np.array_equal(trace[k], trace[at[i - 1]])]
    held_out = robust_draws(scenario, VALIDATION_DRAWS)
    candidates = np.vstack([trace[k] for k in at])
    validation = robust_cost(space, held_out, candidates, seeds, rc, draw_groups(scenario, held_out),
                             pool=pool)[0] + margin_cost(space, scenario, candidates)
    tuning = np.array([result.curve[k] for k in at])
    score = 0.5 * (tuning + validation)
    i = int(np.argmin(score))
    k = at[i]
    said = (f"; of the best at iterations {at} (tuning draws' risk {', '.join(f'{v:.4g}' for v in tuning)}), "
            f"judged on {rc.validation_draws} validation draws ({', '.join(f'{v:.4g}' for v in validation)}), "
            f"iteration {k}'s: mean risk {score[i]:.4g}")
    return trace[k], dataclasses.replace(result, best_cost=float(tuning[i])), said
