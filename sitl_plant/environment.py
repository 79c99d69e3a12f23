"""Seeded disturbances and sensors for one vehicle (floats) or a batch (arrays (N,)).

Every random process draws from its own stream, derived from the vehicle's seed and the
stream's name, so a batch of N vehicles with seeds s_i draws exactly what N single runs with
those seeds draw, and one process's draws never shift another's.
"""
import functools
import math
from collections import deque

import numpy as np

from offboard import ops, shares
from offboard.laws import GRAVITY_M_S2
from sitl_plant import physics
from sitl_plant.estimate import FusedPosition

SQRT3 = math.sqrt(3.0)
STREAM_IDS = {"turbulence": 1, "gusts": 2, "gps": 3, "imu": 4, "lumped": 5, "accel": 6, "tilt": 7,
              "specific_force": 8}


MIN_DRAWS_PER_THREAD = 200_000  # below this a batch's block is drawn on one thread (a thread costs ~0.1 ms)


class NormalStream:
    """Standard normal (or uniform [0, 1)) draws, `width` per call, drawn in blocks.

    seeds: an int (one vehicle: `next()` returns a list of floats) or a sequence of ints
    (a batch: `next()` returns a (width, N) array whose column i comes from seed i). A seed
    that recurs in a batch (a tuning population flies every candidate on the same seeds) is
    drawn once, by one generator, and its draws copied to each of its vehicles.
    """

    def __init__(self, seeds, stream, width, uniform=False, block=500):
        self.batch = not isinstance(seeds, (int, np.integer))
        seed_list = [int(s) for s in seeds] if self.batch else [int(seeds)]
        distinct = {s: i for i, s in enumerate(dict.fromkeys(seed_list))}  # seed -> its generator
        self.rngs = [np.random.Generator(np.random.PCG64(np.random.SeedSequence([s, STREAM_IDS[stream]])))
                     for s in distinct]
        # the generator of each vehicle, where a seed recurs (else each its own)
        self._of = None if len(distinct) == len(seed_list) else np.array([distinct[s] for s in seed_list])
        self.n = len(seed_list)
        self.width, self.uniform, self.block = width, uniform, block
        self._rows, self._size, self._next = [], 0, 0

    def _refill(self, rows, into=None):
        """The next `rows` draws of every generator, from which next() and take() read (a
        generator's draws are one sequence however they are split into calls). into: the
        (N, rows, width) array a batch's draws go to, else a new one."""
        if self.batch:
            # (N, rows, width), a generator's draws contiguous; a row is read as a (width, N) view
            block = np.empty((self.n, rows, self.width)) if into is None else into
            drawn = block if self._of is None else np.empty((len(self.rngs), rows, self.width))
            shares.in_threads(functools.partial(self._fill, drawn), len(self.rngs),
                              -(-MIN_DRAWS_PER_THREAD // max(1, rows * self.width)))
            if self._of is not None:
                block[...] = drawn[self._of]
            self._rows = block.transpose(1, 2, 0)
        else:
            rng, shape = self.rngs[0], (rows, self.width)
            self._rows = (rng.random(shape) if self.uniform else rng.standard_normal(shape)).tolist()
        self._size, self._next = rows, 0

    def _fill(self, block, first, stop):
        """Generators first to stop - 1 fill their rows of block (numpy's generators hold no
        GIL while they fill: a big batch draws on every core)."""
        for i in range(first, stop):
            rng = self.rngs[i]
            if self.uniform:
                rng.random(out=block[i])
            else:
                rng.standard_normal(out=block[i])

    def next(self):
        if self._next >= self._size:
            self._refill(self.block)
        row = self._rows[self._next]
        self._next += 1
        return row

    def take(self, count):
        """The next `count` draws at once, what `count` calls of next() return: an array
        (count, width), or (count, width, N) for a batch, laid out a vehicle's draws after
        another's (offboard.compiled reads them vehicle by vehicle). What is not drawn yet
        is drawn in one call per generator."""
        k = min(count, self._size - self._next)
        if self.batch:
            out = np.empty((self.n, count, self.width))
            if k:
                out[:, :k] = self._rows[self._next:self._next + k].transpose(2, 0, 1)
                self._next += k
            if count > k:
                self._refill(count - k, into=out[:, k:])
                self._rows, self._size, self._next = [], 0, 0  # all drawn is taken: the next call draws anew
            return out.transpose(1, 2, 0)
        drawn = np.asarray(self._rows[self._next:self._next + k], dtype=float)
        self._next += k
        if count == k:
            return drawn
        self._refill(count - k)
        self._next = self._size
        rest = np.asarray(self._rows, dtype=float)
        return np.concatenate((drawn, rest)) if k else rest


def vehicle_major(a):
    """A batch's values a (count, width, N), laid out as NormalStream.take lays out its
    draws: a vehicle's after another's."""
    return np.ascontiguousarray(np.moveaxis(a, 2, 0)).transpose(1, 2, 0)


def no_draws(count, width, n=None):
    """Zeros where a stream is off, as take() would give its draws: (count, width), or
    (count, width, N) a vehicle's after another's."""
    return np.zeros((count, width)) if n is None else np.zeros((n, count, width)).transpose(1, 2, 0)


def _zeros_like(like):
    return np.zeros_like(like) if isinstance(like, np.ndarray) else 0.0


class Wind:
    """Wind = mean + Dryden turbulence + discrete 1-cosine gusts, deviation bounded by gust_max.

    Dryden (MIL-F-8785C, low altitude): length scales L_w = h, L_u = L_v = h / (0.177 +
    0.000823 h)^1.2 with h in feet; sigma_w = sigma_u (0.177 + 0.000823 h)^0.4. The frozen
    turbulence field is carried past the vehicle at turbulence_speed_m_s (a hovering vehicle
    has no airspeed of its own to sample it with). u is the first-order Dryden filter;
    v and w its second-order (1 + sqrt3 tau s)/(1 + tau s)^2 form, realised as two
    cascaded exact first-order lags, output scaled to the exact discrete variance.
    Discrete gusts arrive as a Poisson process (gust_rate_hz), horizontal, random direction,
    amplitude uniform in [gust_max/2, gust_max], duration uniform in gust_duration_s.
    """

    def __init__(self, cfg, altitude_m, dt_s, seeds, like):
        self.cfg, self.dt_s = cfg, dt_s
        self.mean = cfg.mean_m_s
        self.gust_max = cfg.gust_max_m_s
        self.turbulent = cfg.turbulence == "dryden" and cfg.turbulence_intensity_m_s > 0.0
        h_ft = max(altitude_m, 1.0) / 0.3048
        k = 0.177 + 0.000823 * h_ft
        length_u_m = h_ft / k ** 1.2 * 0.3048
        length_w_m = h_ft * 0.3048
        sigma_u = cfg.turbulence_intensity_m_s
        sigma_w = sigma_u * k ** 0.4
        speed = cfg.turbulence_speed_m_s
        self.alpha = [math.exp(-dt_s * speed / L) for L in (length_u_m, length_u_m, length_w_m)]
        self.sigma = (sigma_u, sigma_u, sigma_w)
        self.out_gain = [sigma_u * math.sqrt(1.0 - self.alpha[0] ** 2)]
        for axis in (1, 2):
            self.out_gain.append(self.sigma[axis] / math.sqrt(_second_order_variance(self.alpha[axis])))
        zero = _zeros_like(like)
        self.turb = (zero, zero, zero)       # first-order states (unit-variance drive)
        self.turb2 = (zero, zero)            # second lag of v and w
        # start [s], duration [s], x and y amplitude [m/s]: none blowing, as if one had ended at
        # t = 0 (a start far back made the phase, and the cosine's argument, 1e9: libm reduces
        # that the slow way, and compiled, the cosine is taken whether the gust blows or not)
        self.gust = (zero - 1.0, zero + 1.0, zero, zero)
        self.noise = NormalStream(seeds, "turbulence", 3) if self.turbulent else None
        self.gust_draws = NormalStream(seeds, "gusts", 4, uniform=True) if self.gust_max > 0.0 and cfg.gust_rate_hz > 0.0 else None
        self.value = (self.mean[0] + zero, self.mean[1] + zero, self.mean[2] + zero)

    def step(self, t_s):
        """Advance to time t_s (one call per dt_s); returns (wx, wy, wz) [m/s] ENU."""
        gx = gy = gz = 0.0
        if self.noise is not None:
            self.turb, self.turb2, (gx, gy, gz) = turbulence_step(self.turb, self.turb2, self.noise.next(), self.alpha,
                                                                  self.out_gain)
        if self.gust_draws is not None:
            c = self.cfg
            self.gust, (sx, sy) = gust_step(self.gust, self.gust_draws.next(), t_s, c.gust_rate_hz * self.dt_s,
                                            self.gust_max, c.gust_duration_s[0], c.gust_duration_s[1])
            gx, gy = gx + sx, gy + sy
        self.value = bounded_wind(self.mean, gx, gy, gz, self.gust_max)
        return self.value


def turbulence_step(turb, turb2, n, alpha, out_gain):
    """One step of Wind's Dryden filters: (first-order states, second lags of v and w, the
    turbulence (gx, gy, gz) [m/s]) from unit-variance drive n (3). Pure (floats or arrays)."""
    a = alpha
    # unit-variance first-order lags; v and w pass through a second lag
    t0, t1, t2 = a[0] * turb[0] + n[0], a[1] * turb[1] + n[1], a[2] * turb[2] + n[2]
    s1 = a[1] * turb2[0] + (1.0 - a[1]) * t1
    s2 = a[2] * turb2[1] + (1.0 - a[2]) * t2
    sq3 = SQRT3
    return (t0, t1, t2), (s1, s2), (out_gain[0] * t0, out_gain[1] * (sq3 * t1 + (1.0 - sq3) * s1),
                                    out_gain[2] * (sq3 * t2 + (1.0 - sq3) * s2))


def gust_step(gust, u, t_s, start_probability, gust_max, duration_lo_s, duration_hi_s, m=ops):
    """One step of Wind's discrete 1-cosine gusts: gust (start time, duration, x and y
    amplitude) and u (4 uniforms) -> (gust, its (x, y) wind now [m/s]). A gust starts with
    start_probability when none blows. Pure (floats or arrays)."""
    t0, duration, ax, ay = gust
    idle = (t_s - t0) >= duration
    start = (u[0] < start_probability) & idle
    amp = gust_max * (0.5 + 0.5 * u[1])
    heading = 2.0 * math.pi * u[2]
    t0 = m.where(start, t_s, t0)
    duration = m.where(start, duration_lo_s + (duration_hi_s - duration_lo_s) * u[3], duration)
    ax = m.where(start, amp * m.cos(heading), ax)
    ay = m.where(start, amp * m.sin(heading), ay)
    phase = (t_s - t0) / duration
    shape = m.where(phase < 1.0, 0.5 - 0.5 * m.cos(2.0 * math.pi * phase), 0.0)
    return (t0, duration, ax, ay), (shape * ax, shape * ay)


def bounded_wind(mean, gx, gy, gz, gust_max, m=ops):
    """The wind [m/s]: the mean plus the deviation (gx, gy, gz), bounded by gust_max (none
    where it is 0)."""
    if gust_max > 0.0:
        norm = m.sqrt(gx * gx + gy * gy + gz * gz)
        scale = m.minimum(1.0, gust_max / m.maximum(norm, 1e-9))
        gx, gy, gz = gx * scale, gy * scale, gz * scale
    else:
        gx = gy = gz = 0.0
    return (mean[0] + gx, mean[1] + gy, mean[2] + gz)


def _second_order_variance(alpha):
    """Stationary variance of sqrt3 s1 + (1 - sqrt3) s2 for s1' = a s1 + n, s2' = a s2 + (1-a) s1."""
    A = np.array([[alpha, 0.0], [(1.0 - alpha) * alpha, alpha]])
    B = np.array([[1.0], [1.0 - alpha]])
    # discrete Lyapunov equation P = A P A' + B B', solved as vec(P) = (I - A kron A)^-1 vec(BB')
    P = np.linalg.solve(np.eye(4) - np.kron(A, A), (B @ B.T).reshape(4)).reshape(2, 2)
    c = np.array([math.sqrt(3.0), 1.0 - math.sqrt(3.0)])
    return float(c @ P @ c)


class LumpedDisturbance:
    """The paper's random lumped disturbance on the position channels: a first-order
    Gauss-Markov acceleration [m/s^2] per axis (std, correlation time), seeded."""

    def __init__(self, cfg, dt_s, seeds, like):
        zero = _zeros_like(like)
        self.active = cfg.accel_std_m_s2 > 0.0
        self.alpha = math.exp(-dt_s / cfg.corr_time_s)
        self.drive = cfg.accel_std_m_s2 * math.sqrt(1.0 - self.alpha ** 2)
        self.value = (zero, zero, zero)
        self.noise = NormalStream(seeds, "lumped", 3) if self.active else None

    def step(self):
        if self.active:
            self.value = gauss_markov_step(self.value, self.noise.next(), self.alpha, self.drive)
        return self.value


def gauss_markov_step(value, noise, alpha, drive):
    """One step of the first-order Gauss-Markov process per axis, alpha v + drive n."""
    return (alpha * value[0] + drive * noise[0], alpha * value[1] + drive * noise[1],
            alpha * value[2] + drive * noise[2])


class Gps:
    """GPS position and velocity at rate_hz, delayed by delay_s, with white noise.

    The sample delivered at t is the truth at t - delay_s (before t = delay_s, the initial
    hover state), plus noise. Call `record(i, x)` before each plant step i and `sample(i)`
    at steps that are multiples of period_steps.
    """

    def __init__(self, cfg, plant_dt_s, seeds, initial_state):
        self.cfg = cfg
        self.period_steps = int(round(1.0 / (cfg.rate_hz * plant_dt_s)))
        self.delay_steps = int(round(cfg.delay_s / plant_dt_s))
        snapshot = _truth(initial_state)
        self.fifo = deque(snapshot for _ in range(-(-self.delay_steps // self.period_steps)))
        self.noise = NormalStream(seeds, "gps", 6)

    def record(self, step, x):
        if (step + self.delay_steps) % self.period_steps == 0:
            self.fifo.append(_truth(x))

    def sample(self):
        """((x, y, z), (vx, vy, vz)) measured, ENU."""
        return gps_measurement(self.fifo.popleft(), self.noise.next(), self.cfg.noise_std_m,
                               self.cfg.velocity_noise_std_m_s)


def gps_measurement(truth, n, position_std_m, velocity_std_m_s):
    """((x, y, z), (vx, vy, vz)) measured of the truth (x, y, z, vx, vy, vz) with the standard
    normals n (6)."""
    p, sp, sv = truth, position_std_m, velocity_std_m_s
    return ((p[0] + sp * n[0], p[1] + sp * n[1], p[2] + sp * n[2]),
            (p[3] + sv * n[3], p[4] + sv * n[4], p[5] + sv * n[5]))


def imu_measurement(x, noise, tilt_error, attitude_std_rad, gyro_std_rad_s, m=ops):
    """What the IMU reports of state x with these errors (Imu.next_errors): the attitude
    off by the tilt error and white noise (yaw wrapped), the body rates by white noise."""
    roll, pitch, yaw = physics.euler_from_state(x, m)
    roll, pitch = roll + tilt_error[0], pitch + tilt_error[1]
    n, sa, sg = noise, attitude_std_rad, gyro_std_rad_s
    return ((roll + sa * n[0], pitch + sa * n[1], m.wrap_pi(yaw + sa * n[2])),
            (x[physics.WX] + sg * n[3], x[physics.WY] + sg * n[4], x[physics.WZ] + sg * n[5]))


def mean_specific_force(x, prev_vel, dt_s, noise_std, noise):
    """The mean specific force [m/s^2] in FLU body axes over the dt_s since the velocity was
    prev_vel, (v - v_prev) / dt + g e3 turned into the body, plus noise_std times the
    standard normals `noise` (noise_std 0: none); and the velocity now."""
    vel = (x[physics.VX] + 0.0, x[physics.VY] + 0.0, x[physics.VZ] + 0.0)  # copies of a batch's rows
    v0 = prev_vel
    f = physics.world_to_body(x, (vel[0] - v0[0]) / dt_s, (vel[1] - v0[1]) / dt_s, (vel[2] - v0[2]) / dt_s + GRAVITY_M_S2)
    if noise_std > 0.0:
        f = (f[0] + noise_std * noise[0], f[1] + noise_std * noise[1], f[2] + noise_std * noise[2])
    return f, vel


def _truth(x):
    # a batch state is stepped in place: keep copies, not views of its rows
    if isinstance(x, np.ndarray):
        return tuple(x[i].copy() for i in (physics.PX, physics.PY, physics.PZ, physics.VX, physics.VY, physics.VZ))
    return (x[physics.PX], x[physics.PY], x[physics.PZ], x[physics.VX], x[physics.VY], x[physics.VZ])


class Imu:
    """Attitude (ZYX Euler, as the autopilot's estimator reports it) and FLU body rates,
    with white noise, at the IMU rate, undelayed; and the accelerometer's specific force."""

    def __init__(self, cfg, plant_dt_s, seeds, like=0.0):
        self.cfg = cfg
        self.period_steps = int(round(1.0 / (cfg.rate_hz * plant_dt_s)))
        self.period_s = self.period_steps * plant_dt_s
        self.noise = NormalStream(seeds, "imu", 6)
        zero = _zeros_like(like)
        self.prev_vel = (zero, zero, zero)  # the velocity at the last specific_force, at rest before
        self.accel_noise = NormalStream(seeds, "specific_force", 3) if cfg.accel_noise_std_m_s2 > 0.0 else None
        # the slow tilt error (ImuConfig.tilt_error_std_rad), started in its stationary spread
        self.tilt_error = (0.0, 0.0)
        self.tilt_noise = None
        std_roll, std_pitch = cfg.tilt_error_std_rad
        if std_roll > 0.0 or std_pitch > 0.0:
            self.tilt_noise = NormalStream(seeds, "tilt", 2)
            self.tilt_decay = math.exp(-self.period_steps * plant_dt_s / cfg.tilt_error_time_s)
            drive = math.sqrt(1.0 - self.tilt_decay * self.tilt_decay)
            self.tilt_drive = (std_roll * drive, std_pitch * drive)
            n = self.tilt_noise.next()
            self.tilt_error = (std_roll * n[0], std_pitch * n[1])

    def sample(self, x):
        """(attitude (roll, pitch, yaw) [rad], FLU body rates [rad/s]) measured now."""
        noise, tilt_error = self.next_errors()
        return imu_measurement(x, noise, tilt_error, self.cfg.attitude_noise_std_rad, self.cfg.gyro_noise_std_rad_s)

    def errors_ahead(self, count):
        """The next `count` samples' errors at once, as `count` calls of next_errors give them:
        (noise (count, 6[, N]), tilt error (count, 2[, N]))."""
        if self.tilt_noise is None:
            noise = self.noise.take(count)
            return noise, no_draws(count, 2, *noise.shape[2:])
        pairs = [self.next_errors() for _ in range(count)]
        noise = np.stack([np.asarray(n, dtype=float) for n, _ in pairs])
        tilt = np.empty((count, 2) + noise.shape[2:])
        for k, (_, e) in enumerate(pairs):
            tilt[k, 0], tilt[k, 1] = e
        return (noise, tilt) if noise.ndim == 2 else (vehicle_major(noise), vehicle_major(tilt))

    def next_errors(self):
        """The next sample's white noise (6 standard normals) and slow tilt error (roll,
        pitch) [rad]: they depend on nothing measured, so a compiled flight draws them
        beforehand (offboard.compiled)."""
        n = self.noise.next()
        if self.tilt_noise is not None:
            w = self.tilt_noise.next()
            a, (d_roll, d_pitch), (e_roll, e_pitch) = self.tilt_decay, self.tilt_drive, self.tilt_error
            self.tilt_error = (a * e_roll + d_roll * w[0], a * e_pitch + d_pitch * w[1])
        return n, self.tilt_error

    def specific_force(self, x, dt_s=None):
        """The accelerometer: the mean specific force [m/s^2] in FLU body axes over the dt_s
        since the last call (None: one IMU period), (v - v_prev) / dt + g e3 turned into the
        body (a delta-velocity IMU), plus white noise of accel_noise_std_m_s2. At rest and
        level, (0, 0, g)."""
        noisy = self.accel_noise is not None
        f, self.prev_vel = mean_specific_force(x, self.prev_vel, self.period_s if dt_s is None else dt_s,
                                               self.cfg.accel_noise_std_m_s2 if noisy else 0.0,
                                               self.accel_noise.next() if noisy else None)
        return f


class Plant:
    """The vehicle in its world: physics, wind, lumped disturbance, GPS and IMU, and the
    position the autopilot publishes (the raw GPS, or an EKF2-like estimate: `position()`),
    stepped at the plant rate. One implementation for `offboard sim` (one vehicle or a batch) and the
    emulator. Step index i is the plant's clock: t = i * dt_s.

    seeds: an int (one vehicle) or a sequence (a batch). The model's mixer is not here: the
    autopilot that mixes knows the model, the plant is the truth.
    """

    WIND_PERIOD_STEPS = 10  # wind and lumped disturbance updated at 100 Hz, held in between

    def __init__(self, scenario, vehicle, seeds, dt_s, initial_state, compiled=True, ground=False):
        self.batch = not isinstance(seeds, (int, np.integer))
        self.n = len(seeds) if self.batch else None
        like = np.zeros(self.n) if self.batch else 0.0
        self.dt_s = dt_s
        self.vehicle = vehicle
        self.stepper = physics.RigidBodyStepper(vehicle, dt_s, n=self.n, compiled=compiled)
        self.x = initial_state if self.batch else self.stepper.state_buffer(initial_state)
        self.step_index = 0
        self.t_s = 0.0  # step_index * dt_s, kept with it (read many times a step)
        self.ground = ground
        altitude_m = float(np.max(initial_state[physics.PZ])) if self.batch else initial_state[physics.PZ]
        wind_dt = dt_s * self.WIND_PERIOD_STEPS
        self.wind = Wind(scenario.wind, max(altitude_m, scenario.trajectory.center_m[2]), wind_dt, seeds, like)
        self.lumped = LumpedDisturbance(scenario.lumped, wind_dt, seeds, like)
        self.gps = Gps(scenario.gps, dt_s, seeds, initial_state)
        self.imu = Imu(scenario.imu, dt_s, seeds, like)
        self.gps.record(0, self.x)
        est = scenario.position_estimate
        truth = _truth(initial_state)
        self.last_gps = (truth[:3], truth[3:])
        self.estimate = None
        self.position_period_steps = self.gps.period_steps
        if est.type == "ekf":
            self.estimate = FusedPosition(est, self.gps.period_steps * dt_s, truth[:3], truth[3:],
                                          NormalStream(seeds, "accel", 3) if est.accel_noise_std_m_s2 > 0 else None)
            self.position_period_steps = int(round(1.0 / (est.rate_hz * dt_s)))

    def gps_due(self):
        return self.step_index % self.gps.period_steps == 0

    def gps_sample(self, fuse=True):
        """The GPS sample due now ((x, y, z), (vx, vy, vz)), fused into the estimate if there is
        one and `fuse` (a blocked GPS is not), at the time it was measured."""
        self.last_gps = self.gps.sample()
        if self.estimate is not None and fuse:
            self.estimate.correct(self.t_s - self.gps.delay_steps * self.dt_s, *self.last_gps)
        return self.last_gps

    def position_due(self):
        """`offboard sim`'s position loop: at each GPS sample, or at the estimate's rate."""
        return self.step_index % self.position_period_steps == 0

    def position(self):
        """The published position and velocity: the estimate now, or the last GPS sample."""
        if self.estimate is None:
            return self.last_gps
        return self.estimate.pos, self.estimate.vel

    def imu_due(self):
        return self.step_index % self.imu.period_steps == 0

    def advance(self, motor_cmd):
        """One plant step with the motor speed commands held [rad/s]."""
        i = self.step_index
        if i % self.WIND_PERIOD_STEPS == 0:
            self.wind.step(i * self.dt_s)
            self.lumped.step()
        self.stepper.step(self.x, motor_cmd, self.wind.value, self.lumped.value)
        if self.ground and self.x[physics.PZ] < 0.0:
            physics.ground_contact(self.x)
        self.step_index = i + 1
        self.t_s = self.step_index * self.dt_s
        self.gps.record(self.step_index, self.x)
        if self.estimate is not None and self.imu_due():
            tilted = None
            if self.imu.tilt_noise is not None:  # the estimator's accelerometer turned by its tilt error
                tilted = physics.euler_from_state(self.x), self.imu.tilt_error
            self.estimate.propagate(self.t_s, _truth(self.x)[3:], tilted)
