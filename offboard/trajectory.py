"""Reference trajectories (ENU, m): position, velocity and acceleration at time t [s].

Analytic derivatives, so that reference feedforward, when a controller config asks for it,
is exact rather than differentiated from samples.
"""
import math


class Trajectory:
    """Built from a TrajectoryConfig; `at(t)` returns ((x, y, z), (vx, vy, vz), (ax, ay, az))."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.kind = cfg.type
        self.yaw_rad = cfg.yaw_rad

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
