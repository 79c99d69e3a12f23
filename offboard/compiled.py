"""A batch's closed loop compiled: what offboard.sim.simulate flies, as numba compiles it
from the same sources (the laws, the controller's steps, the plant's physics, wind and
disturbance, the IMU's measurement, the mixer), one vehicle at a time over the whole flight
(a batch of 16 or more shared between one thread per core: MIN_VEHICLES_PER_THREAD), with
none of numpy's per-step overhead on small arrays (a tuning population of 30).

What it flies: every flight of a batch that logs no internals of the laws, for every
controller (CISM, PID or LADRC attitude law; LADRC or PID position law), on raw GPS or the
EKF-like estimate, over a link with latency or none, with the accelerometer aid or without:
the attitude loop alone towards a step (simulate's attitude_step_rad: the tuner's first
stage, Section 5.1) and the cascade (its second stage; sweeps). A batch that logs internals
flies the numpy batch (`supported`).

The random draws come from the plant's own streams beforehand (NormalStream.take: the
sequence next() reads), and everything a flight computes comes from the same functions as
on floats, so a compiled vehicle flies the float path's flight to the last bit, and the
numpy batch's to 1e-12 (its sin and atan2 are not libm's): tests/test_compiled.py. Three
things are written again here, for numba: simulate's loop with CascadeController's sequence
of calls, the prediction history's storage and search on arrays (offboard.prediction's on
lists; the span and change arithmetic is its functions'), and FusedPosition's buffer walks
on a ring (sitl_plant.estimate's on a deque; each step is its functions'), which the tests
hold to the bit.

numba's on-disk cache is named after a digest of every source the flight compiles
(offboard.jit), so an edit to a law compiles it again (35-50 s here for each kind of flight) rather than flying
the old one.
"""
import functools
import importlib.util
import sys

import numpy as np

from offboard import controllers, floatmath, jit, laws, prediction, shares
from offboard.trajectory import Trajectory
from sitl_plant import environment, estimate, physics

N_COLUMNS = 26  # offboard.sim.LOG_COLUMNS but `phase`, in that order
ATTITUDE_LAWS = (controllers.CismAttitude, controllers.PidAttitude, controllers.LadrcAttitude)
CISM, PID, LADRC = range(3)
# A batch of at least twice this many flies on as many threads as cores, in contiguous
# shares of the vehicles (offboard.shares.in_threads; the kernel holds no GIL, the vehicles
# are independent, so the bits are those of one thread): N=1024 4.7 against 2.5 M
# vehicle-steps/s on 2 cores here when it came.
# Plain threads, not numba's prange: its threading layer here (workqueue) may not be entered
# from two threads at once, as a Dask worker's would, and its parallel loops take no tuples.
MIN_VEHICLES_PER_THREAD = 8


def available():
    return importlib.util.find_spec("numba") is not None


def supported(ctrl, plant, log_internals):
    """Whether this flight has a compiled path (else simulate flies the numpy batch)."""
    return (plant.batch and not log_internals and not plant.ground and type(ctrl.attitude) in ATTITUDE_LAWS
            and available())


def fly(plant, ctrl, traj, mixer_model, steps, position_period, accel_period, attitude_target=None, step_time_s=0.0):
    """simulate's flight of this batch, compiled: (the logged columns (N_COLUMNS, rows, N),
    the integrals of |torque|^2 dt and of |acceleration demand|^2 dt (N,)). plant, ctrl: as
    simulate built and reset them; accel_period: the accelerometer aid's sampling period
    [plant steps]; attitude_target: (hover, stepped) AttitudeTargets to fly the attitude
    loop alone towards (stepped from step_time_s on), else None: the cascade. Here the
    plant's, the laws' and the schedule's values are packed into the arrays and tuples the
    kernel takes, per vehicle (N) where they may differ."""
    n, dt = plant.n, plant.dt_s
    imu, gps = plant.imu, plant.gps
    n_imu_samples = steps // imu.period_steps + 1  # and as many of the estimate's propagations
    imu_noise, tilt = imu.errors_ahead(n_imu_samples)
    gps_noise = gps.noise.take(steps // gps.period_steps + 1)
    n_wind = steps // plant.WIND_PERIOD_STEPS + 1
    w = plant.wind
    wind0 = _per_vehicle(w.value, n)
    turbulence_noise = w.noise.take(n_wind) if w.noise is not None else environment.no_draws(n_wind, 3, n)
    gust_draws = w.gust_draws.take(n_wind) if w.gust_draws is not None else environment.no_draws(n_wind, 4, n)
    gust_state = _per_vehicle(w.gust, n)
    wind_params = (w.noise is not None, w.gust_draws is not None, float(w.gust_max),
                   tuple(float(a) for a in w.mean), tuple(float(a) for a in w.alpha), tuple(float(g) for g in w.out_gain),
                   float(w.cfg.gust_rate_hz * w.dt_s), float(w.cfg.gust_duration_s[0]), float(w.cfg.gust_duration_s[1]))
    est = plant.estimate
    estimating = est is not None
    noisy = estimating and est.noise is not None and est.accel_noise > 0.0
    accel_noise = est.noise.take(n_imu_samples) if noisy else environment.no_draws(n_imu_samples, 3, n)
    estimate_params = (estimating, imu.tilt_noise is not None, *(
        (float(est.accel_noise) if noisy else 0.0, float(est.k_pos), float(est.k_vel), float(est.gps_period_s))
        if estimating else (0.0, 0.0, 0.0, 0.0)))
    n_forces = steps // accel_period + 1
    force_noise = imu.accel_noise.take(n_forces) if ctrl.accel_aided and imu.accel_noise is not None \
        else environment.no_draws(n_forces, 3, n)
    aid_params = (bool(ctrl.accel_aided), accel_period, float(ctrl.accel_cutoff_hz),
                  float(imu.cfg.accel_noise_std_m_s2) if imu.accel_noise is not None else 0.0)
    lumped = plant.lumped
    lumped_noise = lumped.noise.take(n_wind) if lumped.active else environment.no_draws(n_wind, 3, n)
    lumped_gains = (lumped.alpha, lumped.drive) if lumped.active else (0.0, 0.0)
    fifo = np.array([np.array(p, dtype=float) for p in gps.fifo])  # (len, 6, N)
    rows = steps // position_period + 1
    refs = _reference_table(traj.cfg, False, rows, position_period * dt)
    # over a link the position loop tracks the reference of when its command acts, with the
    # entry's catch-up (simulate's)
    round_trip = float(ctrl.actuation_delay_s)
    control_refs = _reference_table(traj.cfg, True, rows, position_period * dt, round_trip)
    mixer = physics.mixer_of(mixer_model)
    attitude_only = attitude_target is not None
    hover, stepped = attitude_target if attitude_only else (ctrl.target, ctrl.target)
    targets = np.array([_per_vehicle((t.roll, t.pitch, t.yaw, t.thrust_n), n) for t in (hover, stepped)])
    att_law = ctrl.attitude
    att_kind = ATTITUDE_LAWS.index(type(att_law))
    cism = np.array([_per_vehicle(c, n) for c in att_law.coeffs]) if att_kind == CISM else np.ones((3, 10, n))
    pid_att = np.array([_per_vehicle((kp, *rate), n) for kp, rate in zip(att_law.kp_att, att_law.rate_gains)]) \
        if att_kind == PID else np.ones((3, 4, n))
    att_params = (float(att_law.d_alpha), tuple(float(r) for r in att_law.rate_max)) if att_kind == PID \
        else (0.0, (0.0, 0.0, 0.0))
    ladrc_att = np.array([_per_vehicle((*c, w), n) for c, w in zip(att_law.leso, att_law.omega_c)]) \
        if att_kind == LADRC else np.ones((3, 7, n))
    model = ctrl.model
    limits = np.array([model.mass_kg, model.thrust_min_n, model.thrust_max_n, ctrl.tilt_max_rad, ctrl.tan_tilt_max,
                       ctrl.measurement_delay_s, ctrl.position_dt_s, *ctrl.ang_accel_max, *model.inertia_kg_m2],
                      dtype=float)
    pos_law = ctrl.position
    ladrc_law = isinstance(pos_law, controllers.LadrcPosition)
    ladrc = np.array([_per_vehicle(g, n) for g in (pos_law.omega_o, pos_law.omega_c, pos_law.b0)]) if ladrc_law \
        else np.ones((3, 3, n))
    pid_pos = np.ones((3, 4, n)) if ladrc_law else np.array([_per_vehicle(g, n) for g in pos_law.gain_rows])
    pos_params = (0.0, 0.0) if ladrc_law else (float(pos_law.speed_max), float(pos_law.d_cutoff_hz))
    drag = None if attitude_only or pos_law.drag_per_mass is None else tuple(
        (float(a), float(b)) for a, b in pos_law.drag_per_mass)
    flags = (attitude_only, ladrc_law, att_kind, ladrc_law and pos_law.velocity_aided, pos_law.feedforward,
             ctrl.attitude_aided, ctrl.adapt_thrust, ctrl.thrust_handover, ctrl.adapt_authority)
    cfg = imu.cfg
    out = np.empty((n, rows, N_COLUMNS)).transpose(2, 1, 0)  # a vehicle's rows in turn, as the kernel writes them
    effort = np.zeros((2, n))
    args = (np.array(plant.x, order="F"), np.array(plant.stepper.c, order="F"), mixer, cism, pid_att, att_params,
            ladrc_att, ladrc, pid_pos, pos_params, drag, limits, targets, float(traj.yaw_rad), flags, ctrl.authority_gains,
            float(step_time_s), steps, dt, gps.period_steps, gps.delay_steps, imu.period_steps, position_period,
            plant.WIND_PERIOD_STEPS, imu_noise, tilt, float(cfg.attitude_noise_std_rad),
            float(cfg.gyro_noise_std_rad_s), gps_noise, float(gps.cfg.noise_std_m),
            float(gps.cfg.velocity_noise_std_m_s), estimate_params, accel_noise, aid_params, force_noise,
            round_trip, fifo, wind0, wind_params, turbulence_noise, gust_draws, gust_state, lumped_noise,
            (float(lumped_gains[0]), float(lumped_gains[1])), refs, control_refs, out, effort)
    kernel = _kernel()
    shares.in_threads(lambda first, stop: kernel(first, stop, *args), n, MIN_VEHICLES_PER_THREAD)
    return out, effort[0], effort[1]


def _reference_table(trajectory_cfg, command, rows, period_s, lead_s=0.0):
    """(rows, 9): position, velocity and acceleration of the trajectory (command: its
    command_at) at i period_s + lead_s; a copy of the table kept for these arguments (a tune
    or a sweep flies the same few trajectories hundreds of times, and building the table
    was about a quarter of a small batch's call)."""
    return _kept_reference_table(trajectory_cfg, command, rows, period_s, lead_s).copy()


@functools.lru_cache(maxsize=32)
def _kept_reference_table(trajectory_cfg, command, rows, period_s, lead_s):
    traj = Trajectory(trajectory_cfg)
    reference_at = traj.command_at if command else traj.at
    table = []
    for i in range(rows):
        p, v, a = reference_at(i * period_s + lead_s)
        table.append((*p, *v, *a))
    return np.array(table, dtype=float)


def _per_vehicle(values, n):
    """Per-vehicle values (floats, or arrays (N,)) as an array (len(values), N)."""
    out = np.empty((len(values), n))
    for k, v in enumerate(values):
        out[k] = v
    return out


_physics_step = None


@functools.lru_cache(maxsize=None)
def _kernel():
    from numba.extending import register_jitable

    for fn in _compiled_functions():
        register_jitable(fn)
    global _physics_step
    _physics_step = physics.jitable_step()  # a global of the kernel, read as numba compiles it
    return jit.cached_njit(_fly, _sources(), nogil=True)


SOURCES = (floatmath, laws, controllers, prediction, physics, environment, estimate)


def _compiled_functions():
    """What the flight calls, registered as jitable for numba (the modules of SOURCES and
    this one)."""
    return (floatmath.clip, floatmath.minimum, floatmath.maximum, floatmath.where, floatmath.wrap_pi,
            floatmath.asin_clamped, laws.cism_command, laws.attitude_trig, laws.euler_rates_from_body_rates,
            laws.euler_rates_at, laws.body_acceleration_tilt_first, laws.euler_acceleration_tilt_first,
            laws.leso_advance, laws.leso_correct_with, laws.leso_correct_velocity_aided, laws.leso_gains,
            laws.leso_velocity_aided_gains,
            laws.leso_initial_state, laws.ladrc_command, laws.drag_acceleration, laws.thrust_attitude_from_acceleration,
            laws.roll_pitch_from_thrust_direction, laws.thrust_direction, controllers.cism_attitude_command,
            controllers.limited_torque, controllers.authority_start, controllers.authority_of,
            controllers.refined_authority, controllers._refined_authority_axis, controllers._lag_fit,
            controllers.ladrc_position_command, controllers._drag_at_estimates,
            controllers.refined_thrust_scale, controllers.thrust_handover_shift, controllers.ladrc_hand_over,
            controllers.pid_hand_over, controllers.thrust_along, controllers.position_interval,
            controllers.pid_position_command, controllers._pid_velocity_axis, controllers._drag_at,
            controllers.pid_rate_setpoint, controllers.pid_rate_command, controllers._pid_rate_axis, controllers.lowpass_alpha, laws.pid_command,
            controllers.ladrc_attitude_start, controllers.ladrc_attitude_command, controllers.ladrc_attitude_applied,
            laws.leso_correct, laws.leso_predict, estimate.estimate_advance, estimate.tilted_acceleration,
            estimate.correction_rates, environment.mean_specific_force, physics.world_to_body,
            controllers.across_thrust, controllers.finite_or_zero, controllers.lowpassed, laws.body_to_world,
            _history_segment, _history_change, physics.mix, physics.euler_from_state,
            physics.yaw_from_state, environment.imu_measurement, environment.gauss_markov_step, environment.turbulence_step,
            environment.gust_step, environment.bounded_wind, _row, _row4, _row6, _history_record, _history_integrate,
            _history_integrals_at, _history_spans, _history_release, _position_demand, prediction.span_increments,
            prediction.change_since, estimate.measured_acceleration, estimate.rates_at, environment.gps_measurement)


def _sources():
    """The modules whose functions the flight compiles, this one among them."""
    return (*SOURCES, sys.modules[__name__])


# ----------------------------------------------------------------------------- the history
# offboard.prediction.AccelerationHistory on arrays: times (cap,), acc, a1, a2 (cap, 3),
# meta [count, first]; the same arithmetic in the same order, so the same bits.

HISTORY_CAPACITY = prediction.PRUNE_RECORDS + 4096


def _history_integrate(times, acc, a1, a2, j):
    h = times[j] - times[j - 1]
    half_h2 = 0.5 * h * h
    for i in range(3):
        a1[j, i] = a1[j - 1, i] + h * acc[j - 1, i]
        a2[j, i] = a2[j - 1, i] + h * a1[j - 1, i] + half_h2 * acc[j - 1, i]


def _history_record(times, acc, a1, a2, meta, t_s, ax, ay, az):
    count, first = meta[0], meta[1]
    if t_s > times[count - 1]:
        k = count
    elif t_s < times[first]:
        return
    else:
        k = np.searchsorted(times[:count], t_s, side="right") - 1
        if times[k] == t_s:  # replaced: its own integrals end at its time
            acc[k, 0], acc[k, 1], acc[k, 2] = ax, ay, az
            for j in range(max(k + 1, 1), count):
                _history_integrate(times, acc, a1, a2, j)
            return
        k += 1
    if count == times.shape[0]:
        raise ValueError("the compiled flight's acceleration history is full")
    for j in range(count, k, -1):  # make room at k (an append moves nothing)
        times[j] = times[j - 1]
        acc[j] = acc[j - 1]
    times[k] = t_s
    acc[k, 0], acc[k, 1], acc[k, 2] = ax, ay, az
    meta[0] = count + 1
    for j in range(max(k, 1), count + 1):
        _history_integrate(times, acc, a1, a2, j)


def _history_segment(times, meta, t_s):
    count, first = meta[0], meta[1]
    if t_s >= times[count - 1]:
        return count - 1
    k = np.searchsorted(times[first:count], t_s, side="right") - 1 + first
    return k if k > first else first


def _history_change(times, acc, a1, a2, meta, t0_s, t1_s):
    """AccelerationHistory.change(t0, t1): (dp, dv, da) of the history's change since t0."""
    k0, k1 = _history_segment(times, meta, t0_s), _history_segment(times, meta, t1_s)
    a0 = (acc[k0, 0], acc[k0, 1], acc[k0, 2])
    b = (acc[k1, 0], acc[k1, 1], acc[k1, 2])
    span, _ = _history_spans(times, acc, a1, a2, meta, t0_s, t1_s, t1_s, False)
    return prediction.change_since(t1_s - t0_s, span, a0, b)


def _history_integrals_at(times, acc, a1, a2, meta, t_s):
    k = _history_segment(times, meta, t_s)
    s = t_s - times[k]
    half_s2 = 0.5 * s * s
    return k, (a1[k, 0] + s * acc[k, 0], a1[k, 1] + s * acc[k, 1], a1[k, 2] + s * acc[k, 2]), (
        a2[k, 0] + s * a1[k, 0] + half_s2 * acc[k, 0], a2[k, 1] + s * a1[k, 1] + half_s2 * acc[k, 1],
        a2[k, 2] + s * a1[k, 2] + half_s2 * acc[k, 2])


def _history_release(times, acc, a1, a2, meta, k0):
    meta[1] = k0
    if k0 > prediction.PRUNE_RECORDS:
        count = meta[0]
        times[:count - k0] = times[k0:count].copy()
        acc[:count - k0] = acc[k0:count].copy()
        a1[:count - k0] = a1[k0:count].copy()
        a2[:count - k0] = a2[k0:count].copy()
        meta[0], meta[1] = count - k0, 0


def _history_spans(times, acc, a1, a2, meta, t0_s, t1_s, t2_s, both):
    """increments(t0, t1) and, if both, increments(t1, t2) (else the first twice)."""
    k0, p1, p2 = _history_integrals_at(times, acc, a1, a2, meta, t0_s)
    _, q1, q2 = _history_integrals_at(times, acc, a1, a2, meta, t1_s)
    first = second = prediction.span_increments(t1_s - t0_s, p1, p2, q1, q2)
    if both:
        _, r1, r2 = _history_integrals_at(times, acc, a1, a2, meta, t2_s)
        second = prediction.span_increments(t2_s - t1_s, q1, q2, r1, r2)
    _history_release(times, acc, a1, a2, meta, k0)
    return first, second


# ----------------------------------------------------------------------------- the flight

def _fly(first, stop, X, C, mixer, cism, pid_att, att_params, ladrc_att, ladrc, pid_pos, pos_params, drag, limits, targets,
         yaw_ref, flags, authority_gains, step_time_s, steps, dt, gps_period, gps_delay, imu_period, position_period,
         wind_period, imu_noise, tilt, att_std, gyro_std, gps_noise, gps_std, gps_vel_std, estimate_params, accel_noise, aid_params,
         force_noise, round_trip, fifo0, wind0, wind_params, turbulence_noise, gust_draws, gust_state, lumped_noise,
         lumped_gains, refs, control_refs, out, effort):
    """The flights of X's vehicles first to stop - 1, one after another, into out and
    effort (fly's)."""
    m = floatmath
    (attitude_only, ladrc_law, att_kind, velocity_aided, feedforward, attitude_aided, adapt_thrust, handover,
     adapt_authority) = flags
    att_d_alpha, rate_max = att_params
    speed_max, pos_d_cutoff_hz = pos_params
    attitude_dt = imu_period * dt
    mass, thrust_min, thrust_max, tilt_max, tan_tilt_max, delay, position_dt = (
        limits[0], limits[1], limits[2], limits[3], limits[4], limits[5], limits[6])
    amax = (limits[7], limits[8], limits[9])
    inertia = (limits[10], limits[11], limits[12])
    cap = fifo0.shape[0] + 2
    zero3 = (0.0, 0.0, 0.0)
    alpha, drive = lumped_gains
    estimating, tilting, accel_noise_std, k_pos, k_vel, fusion_period = estimate_params
    accel_aided, accel_period, accel_cutoff_hz, force_std = aid_params
    turbulent, gusty, gust_max, mean, alpha_turb, out_gain, start_probability, duration_lo, duration_hi = wind_params
    # the work arrays, once for all of this call's vehicles: each flight reads only what it
    # wrote (the histories below their count, the rings between head and count)
    u = np.zeros(physics.INPUT_SIZE)
    ring = np.empty((cap, 6))
    times = np.empty(HISTORY_CAPACITY)
    acc, a1, a2 = np.empty((HISTORY_CAPACITY, 3)), np.empty((HISTORY_CAPACITY, 3)), np.empty((HISTORY_CAPACITY, 3))
    meta = np.zeros(2, np.int64)
    on_the_way = np.empty((out.shape[1] + 1, 5))  # (when it acts [s], roll, pitch, yaw, thrust) over the link
    buffer = np.empty((steps // imu_period + 2, 4))
    d_times = np.empty(HISTORY_CAPACITY)
    d_acc, d_a1, d_a2 = np.empty((HISTORY_CAPACITY, 3)), np.empty((HISTORY_CAPACITY, 3)), np.empty((HISTORY_CAPACITY, 3))
    d_meta = np.zeros(2, np.int64)
    for v in range(first, stop):
        x = X[:, v].copy()
        c = C[:, v].copy()
        cc = (laws.CismCoefficients(*_row(cism[0], v)), laws.CismCoefficients(*_row(cism[1], v)),
              laws.CismCoefficients(*_row(cism[2], v)))
        omega_o = (ladrc[0, 0, v], ladrc[0, 1, v], ladrc[0, 2, v])
        omega_c = (ladrc[1, 0, v], ladrc[1, 1, v], ladrc[1, 2, v])
        b0 = (ladrc[2, 0, v], ladrc[2, 1, v], ladrc[2, 2, v])
        pid_gains = (_row4(pid_pos[0], v), _row4(pid_pos[1], v), _row4(pid_pos[2], v))
        kp_att = (pid_att[0, 0, v], pid_att[1, 0, v], pid_att[2, 0, v])
        rate_gains = ((pid_att[0, 1, v], pid_att[0, 2, v], pid_att[0, 3, v]),
                      (pid_att[1, 1, v], pid_att[1, 2, v], pid_att[1, 3, v]),
                      (pid_att[2, 1, v], pid_att[2, 2, v], pid_att[2, 3, v]))
        # the PID laws' states: integral, value before, derivative estimate, saturation excess
        pos_integral, vel_prev, accel_est, pos_excess = zero3, zero3, zero3, zero3
        rate_integral, rate_prev, rate_accel, rate_excess = zero3, zero3, zero3, zero3
        attitude_started = False
        leso_att = (laws.LesoCoefficients(*_row6(ladrc_att[0], v)), laws.LesoCoefficients(*_row6(ladrc_att[1], v)),
                    laws.LesoCoefficients(*_row6(ladrc_att[2], v)))
        omega_c_att = (ladrc_att[0, 6, v], ladrc_att[1, 6, v], ladrc_att[2, 6, v])
        b0_att = (leso_att[0].b0, leso_att[1].b0, leso_att[2].b0)
        z_att = (zero3, zero3, zero3)
        trig = (0.0, 1.0, 0.0, 1.0)  # LADRC's demand's attitude_trig, level until its first
        # CascadeController's torque authority: refined_authority's state, started at the first attitude sample
        authority = (1.0, 1.0)
        authority_state = controllers.authority_start(zero3, authority)
        authority_started = False
        sent = zero3
        pos_d_alpha = 0.0
        count = fifo0.shape[0]
        for k in range(count):
            ring[k] = fifo0[k, :, v]
        head = 0
        gps_pos = gps_vel = zero3  # the last GPS sample
        att = physics.euler_from_state(x, m)
        sigma = zero3
        z = (laws.leso_initial_state(x[physics.PX], 0.0, 0.0, b0[0]),
             laws.leso_initial_state(x[physics.PY], 0.0, 0.0, b0[1]),
             laws.leso_initial_state(x[physics.PZ], 0.0, 0.0, b0[2]))
        gains = (zero3, zero3, zero3)
        gains_dt = -1.0
        scale = 1.0
        for i in range(3):  # the first record: no acceleration yet, its integrals 0
            acc[0, i] = a1[0, i] = a2[0, i] = d_a1[0, i] = d_a2[0, i] = 0.0
        t_prev = 0.0
        started = False
        wx, wy, wz = wind0[0, v], wind0[1, v], wind0[2, v]
        turb, turb2 = zero3, (0.0, 0.0)
        gust = (gust_state[0, v], gust_state[1, v], gust_state[2, v], gust_state[3, v])
        lx = ly = lz = 0.0
        motor = (0.0, 0.0, 0.0, 0.0)
        target = (targets[0, 0, v], targets[0, 1, v], targets[0, 2, v], targets[0, 3, v])  # what the autopilot flies
        logged = target  # the position loop's last
        way_head = way_count = 0
        torque_sq = accel_sq = 0.0
        row = n_gps = n_imu = n_acc = 0
        # the EKF-like estimate (sitl_plant.estimate.FusedPosition): its output, its fusion state
        # on the GPS's delayed horizon, the IMU steps after it, the feedback rates
        e_t, e_pos, e_vel = 0.0, (x[physics.PX], x[physics.PY], x[physics.PZ]), (x[physics.VX], x[physics.VY], x[physics.VZ])
        true_vel = e_vel
        f_t, f_pos, f_vel = 0.0, e_pos, e_vel
        rates, no_rates, rates_until = (zero3, zero3), (zero3, zero3), 0.0
        b_head = b_count = 0
        # the accelerometer aid: the IMU's velocity at its last sample, the low-passed
        # disturbance's history (CascadeController.observe_specific_force)
        force_vel = zero3
        n_force = 0
        aiding = False
        for i in range(steps + 1):
            if i % gps_period == 0:
                gps_pos, gps_vel = environment.gps_measurement(ring[head], gps_noise[n_gps, :, v], gps_std, gps_vel_std)
                n_gps += 1
                head = (head + 1) % cap
                count -= 1
                if estimating:  # FusedPosition.correct, at the sample's measurement time
                    measured_at = max(i * dt - gps_delay * dt, f_t)
                    while b_count and buffer[b_head, 0] <= measured_at + 1e-9:
                        t_next = buffer[b_head, 0]
                        f_pos, f_vel = estimate.estimate_advance(
                            f_pos, f_vel, (buffer[b_head, 1], buffer[b_head, 2], buffer[b_head, 3]),
                            estimate.rates_at(t_next, rates, rates_until, no_rates), t_next - f_t)
                        f_t = t_next
                        b_head = (b_head + 1) % buffer.shape[0]
                        b_count -= 1
                    h = measured_at - f_t
                    f_t = measured_at
                    f_pos = (f_pos[0] + f_vel[0] * h, f_pos[1] + f_vel[1] * h, f_pos[2] + f_vel[2] * h)
                    rates = estimate.correction_rates(gps_pos, gps_vel, f_pos, f_vel, k_pos, k_vel)
                    rates_until = measured_at + fusion_period
                    e_pos, e_vel, tb = f_pos, f_vel, f_t
                    for k in range(b_count):  # the output: from the horizon to now again
                        j = (b_head + k) % buffer.shape[0]
                        e_pos, e_vel = estimate.estimate_advance(
                            e_pos, e_vel, (buffer[j, 1], buffer[j, 2], buffer[j, 3]),
                            estimate.rates_at(buffer[j, 0], rates, rates_until, no_rates), buffer[j, 0] - tb)
                        tb = buffer[j, 0]
            if i % position_period == 0:
                pos, vel = (e_pos, e_vel) if estimating else (gps_pos, gps_vel)  # Plant.position: what is published
                t = i * dt
                ref = refs[row]
                if attitude_only:
                    if t >= step_time_s - 1e-9:
                        target = (targets[1, 0, v], targets[1, 1, v], targets[1, 2, v], targets[1, 3, v])
                    logged = target
                else:  # CascadeController.update_position
                    ctl = control_refs[row]
                    if not started:
                        t_prev = t - position_dt
                        times[0] = t_prev - delay
                        meta[0], meta[1] = 1, 0
                        started = True
                    h = controllers.position_interval(t, t_prev)
                    t_prev = t
                    tau = t - delay
                    t_acts = t + round_trip
                    horizon = t_acts - tau
                    delayed, now = _history_spans(times, acc, a1, a2, meta, tau - h, tau, t_acts, horizon != 0.0)
                    if h != gains_dt and not ladrc_law:
                        pos_d_alpha = controllers.lowpass_alpha(pos_d_cutoff_hz, h, m)
                        gains_dt = h
                    elif h != gains_dt:
                        if velocity_aided:
                            gains = (laws.leso_velocity_aided_gains(omega_o[0], h, m),
                                     laws.leso_velocity_aided_gains(omega_o[1], h, m),
                                     laws.leso_velocity_aided_gains(omega_o[2], h, m))
                        else:
                            gains = (laws.leso_gains(omega_o[0], h, m), laws.leso_gains(omega_o[1], h, m),
                                     laws.leso_gains(omega_o[2], h, m))
                        gains_dt = h
                    rd = (ctl[3], ctl[4], ctl[5]) if feedforward else zero3
                    rdd = (ctl[6], ctl[7], ctl[8]) if feedforward else zero3
                    r = (ctl[0], ctl[1], ctl[2])
                    pid_state = (pos_integral, vel_prev, accel_est, pos_excess)
                    laws_in = (gains, b0, omega_c, velocity_aided, pid_gains, speed_max, pos_d_alpha, drag)
                    if horizon != 0.0 and aiding:  # with the disturbance's change over the horizon
                        demand, z, (pos_integral, vel_prev, accel_est) = _position_demand(
                            ladrc_law, z, pid_state, pos, vel, r, rd, rdd, h, delayed, horizon, now,
                            _history_change(d_times, d_acc, d_a1, d_a2, d_meta, tau, t_acts), laws_in, m)
                    else:
                        demand, z, (pos_integral, vel_prev, accel_est) = _position_demand(
                            ladrc_law, z, pid_state, pos, vel, r, rd, rdd, h, delayed, horizon, now, None, laws_in, m)
                    vertical = z[2][2] if ladrc_law else -pid_gains[2][2] * pos_integral[2]
                    if adapt_thrust:
                        before = scale
                        scale = controllers.refined_thrust_scale(before, vertical, h, m)
                        if handover:  # CascadeController.thrust_handover: the law's estimate takes it over
                            shift = controllers.thrust_handover_shift(demand[2], before, scale)
                            demand = (demand[0], demand[1], demand[2] + shift)
                            if ladrc_law:
                                z = controllers.ladrc_hand_over(z, b0[2], shift)
                            else:
                                pos_integral = (pos_integral[0], pos_integral[1],
                                                controllers.pid_hand_over(pos_integral[2], pid_gains[2][2], shift, m))
                    accel_sq += (demand[0] * demand[0] + demand[1] * demand[1] + demand[2] * demand[2]) * (
                        position_period * dt)
                    roll, pitch, thrust, axa, aya, aza = laws.thrust_attitude_from_acceleration(
                        demand[0], demand[1], demand[2], yaw_ref, mass * scale, thrust_min, thrust_max, tilt_max,
                        tan_tilt_max, m)
                    if not ladrc_law:  # PidPosition.applied
                        pos_excess = (demand[0] - axa, demand[1] - aya, demand[2] - aza)
                    _history_record(times, acc, a1, a2, meta, t_acts, axa, aya, aza)
                    logged = (roll, pitch, yaw_ref, thrust)
                    if round_trip:  # on its way up; the autopilot flies what has arrived
                        k = (way_head + way_count) % on_the_way.shape[0]
                        on_the_way[k, 0] = t + round_trip
                        on_the_way[k, 1], on_the_way[k, 2], on_the_way[k, 3], on_the_way[k, 4] = logged
                        way_count += 1
                    else:
                        target = logged
                true_att = physics.euler_from_state(x, m)
                values = (t, pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], att[0], att[1], att[2],
                          ref[0], ref[1], ref[2], logged[0], logged[1], logged[2], logged[3],
                          x[physics.PX], x[physics.PY], x[physics.PZ], true_att[0], true_att[1], true_att[2],
                          wx, wy, wz)
                for k in range(N_COLUMNS):
                    out[k, row, v] = values[k]
                row += 1
                if i == steps:
                    break
            if i % imu_period == 0:
                while way_count and on_the_way[way_head, 0] <= i * dt + 1e-9:  # arrived at the autopilot
                    target = (on_the_way[way_head, 1], on_the_way[way_head, 2], on_the_way[way_head, 3],
                              on_the_way[way_head, 4])
                    way_head = (way_head + 1) % on_the_way.shape[0]
                    way_count -= 1
                att, rate = environment.imu_measurement(
                    x, imu_noise[n_imu, :, v], (tilt[n_imu, 0, v], tilt[n_imu, 1, v]), att_std, gyro_std, m)
                n_imu += 1
                if accel_aided and i % accel_period == 0:  # Imu.specific_force, observe_specific_force
                    f, force_vel = environment.mean_specific_force(x, force_vel, accel_period * dt, force_std,
                                                                   force_noise[n_force, :, v])
                    n_force += 1
                    if started:
                        d = controllers.across_thrust(f, att, m)
                        if not aiding:
                            d = controllers.finite_or_zero(d, m)
                            d_times[0] = i * dt
                            d_acc[0, 0], d_acc[0, 1], d_acc[0, 2] = d
                            d_meta[0], d_meta[1] = 1, 0
                            aiding = True
                        else:
                            last = d_meta[0] - 1
                            h = i * dt - d_times[last]
                            if h > 0.0:
                                d = controllers.lowpassed((d_acc[last, 0], d_acc[last, 1], d_acc[last, 2]), d,
                                                          controllers.lowpass_alpha(accel_cutoff_hz, h, m), m)
                                _history_record(d_times, d_acc, d_a1, d_a2, d_meta, i * dt, d[0], d[1], d[2])
                if started and attitude_aided:  # CascadeController.observe_attitude
                    a = controllers.thrust_along(att, target[3], mass * scale, m)
                    _history_record(times, acc, a1, a2, meta, i * dt, a[0], a[1], a[2])
                if adapt_authority:  # CascadeController._refine_authority
                    if not authority_started:
                        authority_state = controllers.authority_start(rate, authority)
                        authority_started = True
                    else:
                        authority_state = controllers.refined_authority(authority_state, rate, sent, amax,
                                                                        authority_gains, m)
                        authority = controllers.authority_of(authority_state)
                if att_kind == CISM:
                    accel, sigma, _ = controllers.cism_attitude_command(sigma, att, rate, target[0], target[1],
                                                                        target[2], cc, m)
                elif att_kind == LADRC:
                    if not attitude_started:  # LadrcAttitude.command's first sample
                        z_att = controllers.ladrc_attitude_start(att, rate, b0_att, m)
                        attitude_started = True
                    trig = laws.attitude_trig(att[0], att[1], m)  # ladrc_attitude_applied's too
                    accel, z_att = controllers.ladrc_attitude_command(z_att, att, trig, target[0], target[1], target[2],
                                                                      leso_att, omega_c_att, b0_att, m)
                else:
                    if not attitude_started:  # PidAttitude.rate_command's first sample
                        rate_prev = (rate[0], rate[1], rate[2])
                        attitude_started = True
                    rate_sp = controllers.pid_rate_setpoint(att, target[0], target[1], target[2], kp_att, rate_max, m)
                    accel, (rate_integral, rate_prev, rate_accel) = controllers.pid_rate_command(
                        (rate_integral, rate_prev, rate_accel, rate_excess), rate_sp, rate, rate_gains, att_d_alpha,
                        attitude_dt)
                limited, sent, tq = controllers.limited_torque(accel, amax, inertia, authority, m)
                if att_kind == PID:  # the laws' applied()
                    rate_excess = (accel[0] - limited[0], accel[1] - limited[1], accel[2] - limited[2])
                elif att_kind == LADRC:
                    z_att = controllers.ladrc_attitude_applied(z_att, trig, limited, leso_att, m)
                torque_sq += (tq[0] * tq[0] + tq[1] * tq[1] + tq[2] * tq[2]) * attitude_dt
                motor = physics.mix(target[3], tq[0], tq[1], tq[2], mixer, m)
            elif i == steps:
                break
            if i % wind_period == 0:  # Plant.advance: Wind.step, LumpedDisturbance.step
                k = i // wind_period
                gx = gy = gz = 0.0
                if turbulent:
                    turb, turb2, (gx, gy, gz) = environment.turbulence_step(
                        turb, turb2, (turbulence_noise[k, 0, v], turbulence_noise[k, 1, v], turbulence_noise[k, 2, v]),
                        alpha_turb, out_gain)
                if gusty:
                    gust, (sx, sy) = environment.gust_step(
                        gust, (gust_draws[k, 0, v], gust_draws[k, 1, v], gust_draws[k, 2, v], gust_draws[k, 3, v]),
                        i * dt, start_probability, gust_max, duration_lo, duration_hi, m)
                    gx, gy = gx + sx, gy + sy
                wx, wy, wz = environment.bounded_wind(mean, gx, gy, gz, gust_max, m)
                lx, ly, lz = environment.gauss_markov_step(
                    (lx, ly, lz), (lumped_noise[k, 0, v], lumped_noise[k, 1, v], lumped_noise[k, 2, v]), alpha, drive)
            u[0], u[1], u[2], u[3] = motor
            u[4], u[5], u[6] = wx, wy, wz
            u[7], u[8], u[9] = lx, ly, lz
            _physics_step(x, u, c, dt)
            if (i + 1 + gps_delay) % gps_period == 0:  # Gps.record
                tail = (head + count) % cap
                ring[tail, 0], ring[tail, 1], ring[tail, 2] = x[physics.PX], x[physics.PY], x[physics.PZ]
                ring[tail, 3], ring[tail, 4], ring[tail, 5] = x[physics.VX], x[physics.VY], x[physics.VZ]
                count += 1
            if estimating and (i + 1) % imu_period == 0:  # FusedPosition.propagate, after the step
                t_now = (i + 1) * dt
                h = t_now - e_t
                vel_now = (x[physics.VX], x[physics.VY], x[physics.VZ])
                if tilting:  # the estimator's accelerometer turned by the IMU's tilt error
                    a = estimate.measured_acceleration(
                        vel_now, true_vel, h, (physics.euler_from_state(x, m), (tilt[n_imu - 1, 0, v], tilt[n_imu - 1, 1, v])),
                        accel_noise_std, accel_noise[n_acc, :, v], m)
                else:
                    a = estimate.measured_acceleration(vel_now, true_vel, h, None, accel_noise_std,
                                                       accel_noise[n_acc, :, v], m)
                n_acc += 1
                true_vel = vel_now
                k = (b_head + b_count) % buffer.shape[0]
                buffer[k, 0], buffer[k, 1], buffer[k, 2], buffer[k, 3] = t_now, a[0], a[1], a[2]
                b_count += 1
                e_pos, e_vel = estimate.estimate_advance(e_pos, e_vel, a, estimate.rates_at(t_now, rates, rates_until,
                                                                                            no_rates), h)
                e_t = t_now
        effort[0, v], effort[1, v] = torque_sq, accel_sq


def _position_demand(ladrc_law, z, pid_state, pos, vel, r, rd, rdd, h, delayed, horizon, now, change, laws_in, m):
    """The position law's step (LadrcPosition's or PidPosition's): (demand, the LESOs' z,
    the PID's (integral, velocity, acceleration estimate)), the other law's state as it was."""
    gains, b0, omega_c, velocity_aided, pid_gains, speed_max, d_alpha, drag = laws_in
    if ladrc_law:
        demand, z, _ = controllers.ladrc_position_command(z, pos, vel, r, rd, rdd, h, delayed, horizon, now, change,
                                                          gains, b0, omega_c, velocity_aided, drag)
        return demand, z, (pid_state[0], pid_state[1], pid_state[2])
    demand, pid = controllers.pid_position_command(pid_state, pos, vel, r, rd, rdd, h, horizon, now, change, pid_gains,
                                                   speed_max, d_alpha, drag, m)
    return demand, z, pid


def _row6(coeffs_axis, v):
    return (coeffs_axis[0, v], coeffs_axis[1, v], coeffs_axis[2, v], coeffs_axis[3, v], coeffs_axis[4, v],
            coeffs_axis[5, v])


def _row4(gains_axis, v):
    return (gains_axis[0, v], gains_axis[1, v], gains_axis[2, v], gains_axis[3, v])


def _row(coeffs_axis, v):
    return (coeffs_axis[0, v], coeffs_axis[1, v], coeffs_axis[2, v], coeffs_axis[3, v], coeffs_axis[4, v],
            coeffs_axis[5, v], coeffs_axis[6, v], coeffs_axis[7, v], coeffs_axis[8, v], coeffs_axis[9, v])
