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


def _advance(pos, vel, acc, rates, dt):
    """One step of the kinematics, with the correction rates (position, velocity) applied."""
    pos_rate, vel_rate = rates
    new_vel = tuple(v + (a + r) * dt for v, a, r in zip(vel, acc, vel_rate))
    new_pos = tuple(p + 0.5 * (v0 + v) * dt + r * dt for p, v0, v, r in zip(pos, vel, new_vel, pos_rate))
    return new_pos, new_vel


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
        return self.rates if t_s <= self.rates_until_s + 1e-9 else self.no_rates

    def propagate(self, t_s, true_vel, tilted=None):
        """Advance the output to t_s with the true velocity there: the acceleration over the
        step is its change (what an accelerometer integrates), plus white noise. tilted:
        ((roll, pitch, yaw) true, (roll, pitch) error) when the estimator's attitude is off
        the truth: it turns the specific force (along body z) into the world with its own
        attitude, so it sees the acceleration that tilt would give, not the one flown."""
        dt = t_s - self.t_s
        if dt <= 0.0:
            return
        acc = tuple((v - v0) / dt for v, v0 in zip(true_vel, self.true_vel))
        if tilted is not None:
            (roll, pitch, yaw), (e_roll, e_pitch) = tilted
            ax, ay, az = acc
            f = ops.sqrt(ax * ax + ay * ay + (az + GRAVITY_M_S2) * (az + GRAVITY_M_S2))
            seen = thrust_direction(roll + e_roll, pitch + e_pitch, yaw)
            flown = thrust_direction(roll, pitch, yaw)
            acc = tuple(a + f * (s - d) for a, s, d in zip(acc, seen, flown))
        if self.noise is not None and self.accel_noise > 0.0:
            n = self.noise.next()
            acc = tuple(a + self.accel_noise * n[i] for i, a in enumerate(acc))
        self.true_vel = tuple(true_vel)
        self.buffer.append((t_s, acc))
        self.pos, self.vel = _advance(self.pos, self.vel, acc, self._rates_at(t_s), dt)
        self.t_s = t_s

    def correct(self, measured_at_s, gps_pos, gps_vel):
        """A GPS sample of the position and velocity at measured_at_s (its arrival minus its delay)."""
        t, pos, vel = self.fused
        measured_at_s = max(measured_at_s, t)  # before the start: as at the start
        while self.buffer and self.buffer[0][0] <= measured_at_s + 1e-9:
            t_next, acc = self.buffer.popleft()
            pos, vel = _advance(pos, vel, acc, self._rates_at(t_next), t_next - t)
            t = t_next
        # between two IMU steps: on by the velocity
        pos = tuple(p + v * (measured_at_s - t) for p, v in zip(pos, vel))
        self.fused = (measured_at_s, pos, vel)
        self.rates = (tuple(self.k_pos * (z - p) for z, p in zip(gps_pos, pos)),
                      tuple(self.k_vel * (z - v) for z, v in zip(gps_vel, vel)))
        self.rates_until_s = measured_at_s + self.gps_period_s  # held one period: a lost GPS stops them
        t = measured_at_s
        for t_next, acc in self.buffer:   # the output: from the horizon to now again
            pos, vel = _advance(pos, vel, acc, self._rates_at(t_next), t_next - t)
            t = t_next
        self.pos, self.vel = pos, vel
