"""An EKF2-like position estimate: propagated with the accelerometer at the IMU rate,
corrected with each GPS sample at the time it was measured (its delay compensated), output
at any rate. One vehicle (floats) or a batch (arrays (N,)), like the rest of the plant.

PX4's EKF2 fuses the GPS on a delayed horizon and predicts its output to now with the IMU
(its output predictor). Here, the same in small, a complementary filter per axis: the
fusion state lives at the horizon of the GPS's delay; `propagate` buffers each IMU step's
(noisy) acceleration and moves the output on with it; `correct` brings the fusion state to
the sample's measurement time through the buffer, compares, and feeds the innovation back as
a rate over the next GPS period (time constants tau_pos and tau_vel: no step where the delay
is 0), then re-propagates the output from there to now. With no noise it converges to the
truth whatever the GPS delay; its lag is its propagation's, not the GPS's.
"""
import math
from collections import deque

from offboard import ops
from offboard.laws import GRAVITY_M_S2, thrust_direction


def estimate_advance(pos, vel, acc, rates, dt):
    """One step of the kinematics, with the correction rates (position, velocity) applied.
    Pure, per axis written out (offboard.compiled compiles it)."""
    pos_rate, vel_rate = rates
    v0, v1, v2 = vel[0] + (acc[0] + vel_rate[0]) * dt, vel[1] + (acc[1] + vel_rate[1]) * dt, vel[2] + (acc[2] + vel_rate[2]) * dt
    return ((pos[0] + 0.5 * (vel[0] + v0) * dt + pos_rate[0] * dt, pos[1] + 0.5 * (vel[1] + v1) * dt + pos_rate[1] * dt,
             pos[2] + 0.5 * (vel[2] + v2) * dt + pos_rate[2] * dt), (v0, v1, v2))


def tilted_acceleration(acc, att, tilt_error, m=ops):
    """The acceleration an estimator sees whose attitude is off the truth att by tilt_error
    (roll, pitch): the specific force along body z turned into the world with its attitude."""
    (roll, pitch, yaw), (e_roll, e_pitch) = att, tilt_error
    ax, ay, az = acc
    f = m.sqrt(ax * ax + ay * ay + (az + GRAVITY_M_S2) * (az + GRAVITY_M_S2))
    seen = thrust_direction(roll + e_roll, pitch + e_pitch, yaw, m)
    flown = thrust_direction(roll, pitch, yaw, m)
    return (ax + f * (seen[0] - flown[0]), ay + f * (seen[1] - flown[1]), az + f * (seen[2] - flown[2]))


def measured_acceleration(true_vel, prev_vel, dt, tilted, noise_std, noise, m=ops):
    """What the estimator's accelerometer gives over dt: the true velocity's change, seen
    through its attitude's error if tilted ((roll, pitch, yaw) true, (roll, pitch) error;
    None: none, tilted_acceleration), plus noise_std times the standard normals `noise`
    (noise_std 0: none)."""
    v0 = prev_vel
    acc = ((true_vel[0] - v0[0]) / dt, (true_vel[1] - v0[1]) / dt, (true_vel[2] - v0[2]) / dt)
    if tilted is not None:
        acc = tilted_acceleration(acc, tilted[0], tilted[1], m)
    if noise_std > 0.0:
        acc = (acc[0] + noise_std * noise[0], acc[1] + noise_std * noise[1], acc[2] + noise_std * noise[2])
    return acc


def rates_at(t_s, rates, rates_until_s, no_rates):
    """The feedback rates in force at t_s: a GPS sample's, for one GPS period after it."""
    return rates if t_s <= rates_until_s + 1e-9 else no_rates


def correction_rates(gps_pos, gps_vel, pos, vel, k_pos, k_vel):
    """The feedback rates (position, velocity) [1/s x error] of a GPS sample against the
    fusion state at its time."""
    return ((k_pos * (gps_pos[0] - pos[0]), k_pos * (gps_pos[1] - pos[1]), k_pos * (gps_pos[2] - pos[2])),
            (k_vel * (gps_vel[0] - vel[0]), k_vel * (gps_vel[1] - vel[1]), k_vel * (gps_vel[2] - vel[2])))


class FusedPosition:
    """cfg: environment.position_estimate (time constants [s], accel_noise_std_m_s2);
    gps_period_s: the GPS's; pos0, vel0: the start (ENU, the truth: EKF2 starts at the GPS);
    noise: a sitl_plant.environment.NormalStream of width 3, or None."""

    def __init__(self, cfg, gps_period_s, pos0, vel0, noise=None):
        self.accel_noise = cfg.accel_noise_std_m_s2
        self.gps_period_s = gps_period_s
        # feedback rates [1/s]: the fraction of the innovation a first-order filter of this
        # time constant removes in one GPS period, spread over that period
        self.k_pos = (1.0 - math.exp(-gps_period_s / cfg.position_time_constant_s)) / gps_period_s
        self.k_vel = (1.0 - math.exp(-gps_period_s / cfg.velocity_time_constant_s)) / gps_period_s
        self.noise = noise
        zero = 0.0 * pos0[0]
        self.no_rates = ((zero, zero, zero), (zero, zero, zero))
        self.rates, self.rates_until_s = self.no_rates, 0.0
        self.fused = (0.0, tuple(pos0), tuple(vel0))   # (t, pos, vel) on the delayed horizon
        self.buffer = deque()                          # (t, acc) of the IMU steps after it
        self.t_s, self.pos, self.vel = 0.0, tuple(pos0), tuple(vel0)   # the output, now
        self.true_vel = tuple(vel0)

    def _rates_at(self, t_s):
        return rates_at(t_s, self.rates, self.rates_until_s, self.no_rates)

    def propagate(self, t_s, true_vel, tilted=None):
        """Advance the output to t_s with the true velocity there: the acceleration over the
        step is its change (what an accelerometer integrates), plus white noise. tilted:
        ((roll, pitch, yaw) true, (roll, pitch) error) when the estimator's attitude is off
        the truth: it turns the specific force (along body z) into the world with its own
        attitude, so it sees the acceleration that tilt would give, not the one flown."""
        dt = t_s - self.t_s
        if dt <= 0.0:
            return
        noisy = self.noise is not None and self.accel_noise > 0.0
        acc = measured_acceleration(true_vel, self.true_vel, dt, tilted, self.accel_noise if noisy else 0.0,
                                    self.noise.next() if noisy else None)
        self.true_vel = tuple(true_vel)
        self.buffer.append((t_s, acc))
        self.pos, self.vel = estimate_advance(self.pos, self.vel, acc, self._rates_at(t_s), dt)
        self.t_s = t_s

    def correct(self, measured_at_s, gps_pos, gps_vel):
        """A GPS sample of the position and velocity at measured_at_s (its arrival minus its delay)."""
        t, pos, vel = self.fused
        measured_at_s = max(measured_at_s, t)  # before the start: as at the start
        while self.buffer and self.buffer[0][0] <= measured_at_s + 1e-9:
            t_next, acc = self.buffer.popleft()
            pos, vel = estimate_advance(pos, vel, acc, self._rates_at(t_next), t_next - t)
            t = t_next
        # between two IMU steps: on by the velocity
        h = measured_at_s - t
        pos = (pos[0] + vel[0] * h, pos[1] + vel[1] * h, pos[2] + vel[2] * h)
        self.fused = (measured_at_s, pos, vel)
        self.rates = correction_rates(gps_pos, gps_vel, pos, vel, self.k_pos, self.k_vel)
        self.rates_until_s = measured_at_s + self.gps_period_s  # held one period: a lost GPS stops them
        t = measured_at_s
        for t_next, acc in self.buffer:   # the output: from the horizon to now again
            pos, vel = estimate_advance(pos, vel, acc, self._rates_at(t_next), t_next - t)
            t = t_next
        self.pos, self.vel = pos, vel
