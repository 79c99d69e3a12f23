"""X450 physics: X mixer eq. (5), first-order motors, exact 6-DOF rigid body, RK4.

Frames: ENU world (z up), FLU body; quaternion (w, x, y, z) rotates body vectors into the
world. Every quantity may be a float (one vehicle) or a numpy array (N,) (a batch with
per-vehicle parameters); the same code runs both (see offboard.ops).

Model (DESIGN.md, with the paper's errata):
    m p'' = T R e3 - m g e3 - k (v - w_air) |v - w_air|     (eq. 2; drag outside the
                                                            denominator, erratum of eq. 4)
    I w'  = tau - w x I w                                  (eq. 2 with w x I w, erratum)
    q'    = 1/2 q (x) (0, w)
The wrench from the motors is held over each 1 ms step (the motor time constant is 30 times
longer); the motor lag itself is integrated exactly.
"""
import math

from offboard import ops
from offboard.laws import GRAVITY_M_S2

SQRT_HALF = math.sqrt(0.5)

# Index of each component in the state vector (a list of floats or of arrays).
PX, PY, PZ, VX, VY, VZ, QW, QX, QY, QZ, WX, WY, WZ, M1, M2, M3, M4 = range(17)
STATE_SIZE = 17


class VehicleModel:
    """Physical parameters and the coefficients derived from them (floats or arrays)."""

    def __init__(self, mass_kg, inertia_kg_m2, arm_length_m, thrust_coeff, moment_coeff,
                 drag_coeff, motor_max_rad_s, motor_min_rad_s, motor_time_constant_s):
        self.mass_kg = mass_kg
        self.ixx, self.iyy, self.izz = inertia_kg_m2
        self.arm_length_m = arm_length_m
        self.thrust_coeff = thrust_coeff
        self.moment_coeff = moment_coeff
        self.drag_coeff = tuple(drag_coeff)
        self.motor_max_rad_s = motor_max_rad_s
        self.motor_min_rad_s = motor_min_rad_s
        self.motor_time_constant_s = motor_time_constant_s
        # eq. (5): roll/pitch lever of one motor's thrust on the X frame
        self.lever = SQRT_HALF * thrust_coeff * arm_length_m
        self.speed2_min = motor_min_rad_s * motor_min_rad_s
        self.speed2_max = motor_max_rad_s * motor_max_rad_s
        self.thrust_max_n = 4.0 * thrust_coeff * self.speed2_max
        self.thrust_min_n = 4.0 * thrust_coeff * self.speed2_min

    @property
    def hover_thrust_n(self):
        return self.mass_kg * GRAVITY_M_S2

    @property
    def hover_motor_rad_s(self):
        return ops.sqrt(self.hover_thrust_n / (4.0 * self.thrust_coeff))


def wrench_from_motor_speeds(m1, m2, m3, m4, v):
    """eq. (5): (thrust along body z [N], roll, pitch, yaw torque [N m]) from speeds [rad/s]."""
    s1, s2, s3, s4 = m1 * m1, m2 * m2, m3 * m3, m4 * m4
    thrust = v.thrust_coeff * (s1 + s2 + s3 + s4)
    tx = v.lever * (s1 - s2 - s3 + s4)
    ty = v.lever * (s1 + s2 - s3 - s4)
    tz = v.moment_coeff * (-s1 + s2 - s3 + s4)
    return thrust, tx, ty, tz


def mix(thrust_n, tx, ty, tz, v):
    """Inverse of eq. (5) with desaturation that keeps roll/pitch authority, as PX4 does.

    Priority: roll/pitch (scaled down together only if their spread alone does not fit the
    motor range), then collective thrust (shifted to make room for roll/pitch), then yaw
    (clipped to the headroom left). Returns the four motor speed commands [rad/s].
    """
    lo, hi = v.speed2_min, v.speed2_max
    base = thrust_n / (4.0 * v.thrust_coeff)
    rx = tx / (4.0 * v.lever)
    ry = ty / (4.0 * v.lever)
    yaw = tz / (4.0 * v.moment_coeff)
    r1, r2, r3, r4 = rx + ry, -rx + ry, -rx - ry, rx - ry
    r_max = ops.maximum(ops.maximum(r1, r2), ops.maximum(r3, r4))
    r_min = ops.minimum(ops.minimum(r1, r2), ops.minimum(r3, r4))
    spread = r_max - r_min
    scale = ops.minimum(1.0, (hi - lo) / ops.maximum(spread, 1e-12))
    r1, r2, r3, r4 = r1 * scale, r2 * scale, r3 * scale, r4 * scale
    base = ops.clip(base, lo - r_min * scale, hi - r_max * scale)
    u1, u2, u3, u4 = base + r1, base + r2, base + r3, base + r4
    # yaw acts +on motors 2 and 4, -on motors 1 and 3 (eq. 5, last row)
    yaw_pos = ops.minimum(ops.minimum(hi - u2, hi - u4), ops.minimum(u1 - lo, u3 - lo))
    yaw_neg = ops.minimum(ops.minimum(hi - u1, hi - u3), ops.minimum(u2 - lo, u4 - lo))
    yaw = ops.clip(yaw, -ops.maximum(yaw_neg, 0.0), ops.maximum(yaw_pos, 0.0))
    return (ops.sqrt(ops.clip(u1 - yaw, lo, hi)), ops.sqrt(ops.clip(u2 + yaw, lo, hi)),
            ops.sqrt(ops.clip(u3 - yaw, lo, hi)), ops.sqrt(ops.clip(u4 + yaw, lo, hi)))


def _rigid_body_rates(vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, f):
    """Derivatives of (v, q, w) for the held inputs f = _Inputs. Pure function of its args."""
    avx, avy, avz = vx - f.wind_x, vy - f.wind_y, vz - f.wind_z
    # third column of R (body z in the world), times thrust / m
    ax = f.thrust_per_mass * 2.0 * (qx * qz + qw * qy) - f.drag_x * avx * abs(avx) + f.dist_x
    ay = f.thrust_per_mass * 2.0 * (qy * qz - qw * qx) - f.drag_y * avy * abs(avy) + f.dist_y
    az = (f.thrust_per_mass * (1.0 - 2.0 * (qx * qx + qy * qy)) - f.drag_z * avz * abs(avz)
          + f.dist_z - GRAVITY_M_S2)
    hx, hy, hz = 0.5 * wx, 0.5 * wy, 0.5 * wz
    dqw = -(qx * hx + qy * hy + qz * hz)
    dqx = qw * hx + qy * hz - qz * hy
    dqy = qw * hy + qz * hx - qx * hz
    dqz = qw * hz + qx * hy - qy * hx
    dwx = f.accel_x - f.gyro_x * wy * wz
    dwy = f.accel_y - f.gyro_y * wz * wx
    dwz = f.accel_z - f.gyro_z * wx * wy
    return ax, ay, az, dqw, dqx, dqy, dqz, dwx, dwy, dwz


class _Inputs:
    """Everything held constant over one step, pre-divided by mass and inertia."""
    __slots__ = ("thrust_per_mass", "wind_x", "wind_y", "wind_z", "drag_x", "drag_y", "drag_z",
                 "dist_x", "dist_y", "dist_z", "accel_x", "accel_y", "accel_z",
                 "gyro_x", "gyro_y", "gyro_z")


class RigidBodyStepper:
    """Steps the state list of one vehicle or a batch by dt_s with RK4.

    Coefficients that depend only on the vehicle are computed once here.
    """

    def __init__(self, vehicle, dt_s):
        v = vehicle
        self.vehicle = v
        self.dt_s = dt_s
        self.motor_alpha = 1.0 - ops.exp(-dt_s / v.motor_time_constant_s)
        self._in = _Inputs()
        f = self._in
        f.drag_x = v.drag_coeff[0] / v.mass_kg
        f.drag_y = v.drag_coeff[1] / v.mass_kg
        f.drag_z = v.drag_coeff[2] / v.mass_kg
        f.gyro_x = (v.izz - v.iyy) / v.ixx
        f.gyro_y = (v.ixx - v.izz) / v.iyy
        f.gyro_z = (v.iyy - v.ixx) / v.izz
        self.inv_mass = 1.0 / v.mass_kg
        self.inv_ixx, self.inv_iyy, self.inv_izz = 1.0 / v.ixx, 1.0 / v.iyy, 1.0 / v.izz

    def step(self, x, motor_cmd, wind, accel_disturbance):
        """Advance state list x in place by one step.

        motor_cmd: 4 motor speed commands [rad/s]; wind: (wx, wy, wz) [m/s] ENU;
        accel_disturbance: (ax, ay, az) [m/s^2] ENU, the paper's lumped disturbance.
        """
        v = self.vehicle
        a = self.motor_alpha
        # first-order motor lag, exact for a command held over the step
        m1 = x[M1] + (motor_cmd[0] - x[M1]) * a
        m2 = x[M2] + (motor_cmd[1] - x[M2]) * a
        m3 = x[M3] + (motor_cmd[2] - x[M3]) * a
        m4 = x[M4] + (motor_cmd[3] - x[M4]) * a
        x[M1], x[M2], x[M3], x[M4] = m1, m2, m3, m4
        thrust, tx, ty, tz = wrench_from_motor_speeds(m1, m2, m3, m4, v)
        f = self._in
        f.thrust_per_mass = thrust * self.inv_mass
        f.accel_x, f.accel_y, f.accel_z = tx * self.inv_ixx, ty * self.inv_iyy, tz * self.inv_izz
        f.wind_x, f.wind_y, f.wind_z = wind
        f.dist_x, f.dist_y, f.dist_z = accel_disturbance

        h = self.dt_s
        h2 = 0.5 * h
        vx, vy, vz = x[VX], x[VY], x[VZ]
        qw, qx, qy, qz = x[QW], x[QX], x[QY], x[QZ]
        wx, wy, wz = x[WX], x[WY], x[WZ]
        d = _rigid_body_rates
        k1 = d(vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, f)
        v2 = (vx + h2 * k1[0], vy + h2 * k1[1], vz + h2 * k1[2])
        k2 = d(v2[0], v2[1], v2[2], qw + h2 * k1[3], qx + h2 * k1[4], qy + h2 * k1[5],
               qz + h2 * k1[6], wx + h2 * k1[7], wy + h2 * k1[8], wz + h2 * k1[9], f)
        v3 = (vx + h2 * k2[0], vy + h2 * k2[1], vz + h2 * k2[2])
        k3 = d(v3[0], v3[1], v3[2], qw + h2 * k2[3], qx + h2 * k2[4], qy + h2 * k2[5],
               qz + h2 * k2[6], wx + h2 * k2[7], wy + h2 * k2[8], wz + h2 * k2[9], f)
        v4 = (vx + h * k3[0], vy + h * k3[1], vz + h * k3[2])
        k4 = d(v4[0], v4[1], v4[2], qw + h * k3[3], qx + h * k3[4], qy + h * k3[5],
               qz + h * k3[6], wx + h * k3[7], wy + h * k3[8], wz + h * k3[9], f)
        h6 = h / 6.0
        # p' = v: its RK4 stages are the stage velocities
        x[PX] = x[PX] + h6 * (vx + 2.0 * (v2[0] + v3[0]) + v4[0])
        x[PY] = x[PY] + h6 * (vy + 2.0 * (v2[1] + v3[1]) + v4[1])
        x[PZ] = x[PZ] + h6 * (vz + 2.0 * (v2[2] + v3[2]) + v4[2])
        x[VX] = vx + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
        x[VY] = vy + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
        x[VZ] = vz + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
        qw = qw + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
        qx = qx + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
        qy = qy + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
        qz = qz + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6])
        inv_norm = 1.0 / ops.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        x[QW], x[QX], x[QY], x[QZ] = qw * inv_norm, qx * inv_norm, qy * inv_norm, qz * inv_norm
        x[WX] = wx + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7])
        x[WY] = wy + h6 * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8])
        x[WZ] = wz + h6 * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9])


def hover_state(x_m, y_m, z_m, yaw_rad, vehicle):
    """State list in hover at rest at the given point and yaw, motors at hover speed."""
    w_hover = vehicle.hover_motor_rad_s
    half = 0.5 * yaw_rad
    return [x_m, y_m, z_m, 0.0 * x_m, 0.0 * x_m, 0.0 * x_m,
            ops.cos(half) + 0.0 * x_m, 0.0 * x_m, 0.0 * x_m, ops.sin(half) + 0.0 * x_m,
            0.0 * x_m, 0.0 * x_m, 0.0 * x_m, w_hover + 0.0 * x_m, w_hover + 0.0 * x_m,
            w_hover + 0.0 * x_m, w_hover + 0.0 * x_m]


def euler_from_state(x):
    """ZYX (roll, pitch, yaw) of the state's quaternion."""
    qw, qx, qy, qz = x[QW], x[QX], x[QY], x[QZ]
    roll = ops.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    pitch = ops.asin_clamped(2.0 * (qw * qy - qz * qx))
    yaw = ops.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw
