"""Reference trajectories (ENU, m): position, velocity and acceleration at time t [s].

Analytic derivatives, so that reference feedforward, when a controller config asks for it,
is exact rather than differentiated from samples.

A trajectory that sets off at a speed (the paper's Lissajous at 0.5 m/s) asks a vehicle
hovering at its first point for a step in velocity. With `entry_accel_m_s2` the reference
the controllers are given (`command_at`) leaves the first point at rest and catches the
trajectory up; the scored reference (`at`) stays the trajectory itself. The catch-up is
delta(t) = -v0 t (1 + w t) exp(-w t) added to the trajectory, v0 its velocity at t = 0: a
critically damped third-order response, so the commanded position, velocity and
acceleration start as the trajectory's (at rest) and join it smoothly. Its acceleration
peaks at 0.7995 w |v0| (at w t = (5 - 13^0.5) / 2), so w is chosen to make that peak
entry_accel_m_s2: the catch-up never asks more than that of the vehicle. Its position
error peaks at 0.84 |v0| / w.
"""
import math

ENTRY_PEAK = 0.7995092389617057  # max over u of u (3 - u) exp(-u): the catch-up's acceleration over w |v0|
AT_REST_M_S = 1e-9  # a start slower than this is at rest (a sine's cosine at pi/2 is 6e-17, not 0): no entry


class Trajectory:
    """Built from a TrajectoryConfig; `at(t)` returns ((x, y, z), (vx, vy, vz), (ax, ay, az)),
    `command_at(t)` the same with the entry's catch-up (the trajectory itself without one)."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.kind = cfg.type
        self.yaw_rad = cfg.yaw_rad
        self.start_velocity = self.at(0.0)[1]
        speed = math.sqrt(sum(v * v for v in self.start_velocity))
        # the entry's rate w [rad/s]; None: the trajectory starts at rest, or has no entry
        self.entry_rad_s = cfg.entry_accel_m_s2 / (ENTRY_PEAK * speed) \
            if cfg.entry_accel_m_s2 > 0.0 and speed > AT_REST_M_S else None

    @property
    def eases(self):
        """True when command_at differs from at (an entry from rest)."""
        return self.entry_rad_s is not None

    def command_at(self, t):
        """The reference the controllers fly: the trajectory plus the entry's catch-up."""
        pos, vel, acc = self.at(t)
        w = self.entry_rad_s
        if w is None:
            return pos, vel, acc
        wt = w * t
        decay = math.exp(-wt)
        # delta, delta' and delta'' over -v0
        d0, d1, d2 = t * (1.0 + wt) * decay, (1.0 + wt - wt * wt) * decay, -w * wt * (3.0 - wt) * decay
        v0 = self.start_velocity
        return (tuple(p - u * d0 for p, u in zip(pos, v0)), tuple(v - u * d1 for v, u in zip(vel, v0)),
                tuple(a - u * d2 for a, u in zip(acc, v0)))

    def at(self, t):
        c = self.cfg
        cx, cy, cz = c.center_m
        if self.kind == "lissajous":
            return _sines(c.center_m, c.amplitude_m, c.omega_rad_s, c.phase_rad, t)
        if self.kind == "figure8":
            # x at omega, y at twice omega: a figure eight through the center
            w = c.omega_rad_s[0]
            return _sines(c.center_m, c.amplitude_m, (w, 2.0 * w, c.omega_rad_s[2]), c.phase_rad, t)
        if self.kind == "circle":
            r, w = c.amplitude_m[0], c.omega_rad_s[0]
            ct, st = math.cos(w * t + c.phase_rad[0]), math.sin(w * t + c.phase_rad[0])
            return ((cx + r * ct, cy + r * st, cz), (-r * w * st, r * w * ct, 0.0),
                    (-r * w * w * ct, -r * w * w * st, 0.0))
        if self.kind == "step":
            on = 1.0 if t >= c.step_time_s else 0.0
            ax, ay, az = c.amplitude_m
            return ((cx + on * ax, cy + on * ay, cz + on * az), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        return ((cx, cy, cz), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # hover


def _sines(center, amplitude, omega, phase, t):
    pos, vel, acc = [], [], []
    for c0, a, w, p in zip(center, amplitude, omega, phase):
        s, co = math.sin(w * t + p), math.cos(w * t + p)
        pos.append(c0 + a * s)
        vel.append(a * w * co)
        acc.append(-a * w * w * s)
    return tuple(pos), tuple(vel), tuple(acc)
