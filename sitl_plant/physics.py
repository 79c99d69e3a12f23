"""X450 physics: X mixer eq. (5), first-order motors, exact 6-DOF rigid body, RK4.

Frames: ENU world (z up), FLU body; quaternion (w, x, y, z) rotates body vectors into the
world. Every quantity may be a float (one vehicle) or a numpy array (N,) (a batch with
per-vehicle parameters); the same code runs both (see offboard.ops).

Model (DESIGN.md, with the paper's errata):
    m p'' = T R e3 - m g e3 - k (v - w_air) |v - w_air|     (eq. 2; drag outside the
              - c_v (v - w_air)                            denominator, erratum of eq. 4)
    I w'  = tau - w x I w - c_w w                          (eq. 2 with w x I w, erratum)
k, c_v per world axis, c_w per body axis; c_v (a linear drag) and c_w (an angular damping)
are PX4's SIH model (SIH_KDV, SIH_KDW) and 0 unless the vehicle gives them.
    q'    = 1/2 q (x) (0, w)
The wrench from the motors is held over each 1 ms step (the motor time constant is 30 times
longer); the motor lag itself is integrated exactly.
"""
import array
import functools
import importlib.util
import math
import sys
from typing import NamedTuple

from offboard import jit, ops
from offboard.config import motors_thrust_n, roll_pitch_lever
from offboard.laws import GRAVITY_M_S2

# Index of each component in the state vector (a list of floats or of arrays).
PX, PY, PZ, VX, VY, VZ, QW, QX, QY, QZ, WX, WY, WZ, M1, M2, M3, M4 = range(17)
STATE_SIZE = 17


class VehicleModel:
    """Physical parameters and the coefficients derived from them (floats or arrays)."""

    def __init__(self, mass_kg, inertia_kg_m2, arm_length_m, thrust_coeff, moment_coeff,
                 drag_coeff, motor_max_rad_s, motor_min_rad_s, motor_time_constant_s,
                 linear_drag_n_per_m_s=(0.0, 0.0, 0.0), angular_damping_n_m_per_rad_s=(0.0, 0.0, 0.0)):
        self.mass_kg = mass_kg
        self.ixx, self.iyy, self.izz = inertia_kg_m2
        self.arm_length_m = arm_length_m
        self.thrust_coeff = thrust_coeff
        self.moment_coeff = moment_coeff
        self.drag_coeff = tuple(drag_coeff)
        self.motor_max_rad_s = motor_max_rad_s
        self.motor_min_rad_s = motor_min_rad_s
        self.motor_time_constant_s = motor_time_constant_s
        self.linear_drag_n_per_m_s = tuple(linear_drag_n_per_m_s)
        self.angular_damping_n_m_per_rad_s = tuple(angular_damping_n_m_per_rad_s)
        # eq. (5): roll/pitch lever of one motor's thrust on the X frame; the limits as the
        # vehicle config derives them (offboard.config), here for floats or arrays
        self.lever = roll_pitch_lever(thrust_coeff, arm_length_m)
        self.speed2_min = motor_min_rad_s * motor_min_rad_s
        self.speed2_max = motor_max_rad_s * motor_max_rad_s
        self.thrust_max_n = motors_thrust_n(thrust_coeff, motor_max_rad_s)
        self.thrust_min_n = motors_thrust_n(thrust_coeff, motor_min_rad_s)

    @property
    def hover_thrust_n(self):
        return self.mass_kg * GRAVITY_M_S2

    @property
    def hover_motor_rad_s(self):
        return ops.sqrt(self.hover_thrust_n / (4.0 * self.thrust_coeff))


VEHICLE_FIELDS = ("mass_kg", "inertia_kg_m2", "arm_length_m", "thrust_coeff", "moment_coeff", "drag_coeff",
                  "motor_max_rad_s", "motor_min_rad_s", "motor_time_constant_s",
                  "linear_drag_n_per_m_s", "angular_damping_n_m_per_rad_s")


def vehicle_model(cfg, overrides=None):
    """VehicleModel from a vehicle config (offboard.config.VehicleConfig, or anything with its
    fields); overrides {field: value} replace fields, with per-vehicle arrays for a batch."""
    values = {k: getattr(cfg, k) for k in VEHICLE_FIELDS}
    if overrides:
        values.update(overrides)
    return VehicleModel(**values)


def wrench_from_motor_speeds(m1, m2, m3, m4, v):
    """eq. (5): (thrust along body z [N], roll, pitch, yaw torque [N m]) from speeds [rad/s]."""
    s1, s2, s3, s4 = m1 * m1, m2 * m2, m3 * m3, m4 * m4
    thrust = v.thrust_coeff * (s1 + s2 + s3 + s4)
    tx = v.lever * (s1 - s2 - s3 + s4)
    ty = v.lever * (s1 + s2 - s3 - s4)
    tz = v.moment_coeff * (-s1 + s2 - s3 + s4)
    return thrust, tx, ty, tz


class Mixer(NamedTuple):
    """The fields of a VehicleModel that mix and wrench_from_motor_speeds read, as numba can
    take them (the compiled flights, the emulator's compiled rate loop)."""
    speed2_min: float
    speed2_max: float
    thrust_coeff: float
    lever: float
    moment_coeff: float


def mixer_of(v):
    return Mixer(float(v.speed2_min), float(v.speed2_max), float(v.thrust_coeff), float(v.lever), float(v.moment_coeff))


def mix(thrust_n, tx, ty, tz, v, m=ops):
    """Inverse of eq. (5) with desaturation that keeps roll/pitch authority, as PX4 does.

    Priority: roll/pitch (scaled down together only if their spread alone does not fit the
    motor range), then collective thrust (shifted to make room for roll/pitch), then yaw
    (clipped to the headroom left). Returns the four motor speed commands [rad/s]. m: the math
    functions (offboard.ops, or the namespace a caller picked once, as the laws take it).
    """
    lo, hi = v.speed2_min, v.speed2_max
    base = thrust_n / (4.0 * v.thrust_coeff)
    rx = tx / (4.0 * v.lever)
    ry = ty / (4.0 * v.lever)
    yaw = tz / (4.0 * v.moment_coeff)
    r1, r2, r3, r4 = rx + ry, -rx + ry, -rx - ry, rx - ry
    r_max = m.maximum(m.maximum(r1, r2), m.maximum(r3, r4))
    r_min = m.minimum(m.minimum(r1, r2), m.minimum(r3, r4))
    spread = r_max - r_min
    scale = m.minimum(1.0, (hi - lo) / m.maximum(spread, 1e-12))
    r1, r2, r3, r4 = r1 * scale, r2 * scale, r3 * scale, r4 * scale
    base = m.clip(base, lo - r_min * scale, hi - r_max * scale)
    u1, u2, u3, u4 = base + r1, base + r2, base + r3, base + r4
    # yaw acts +on motors 2 and 4, -on motors 1 and 3 (eq. 5, last row)
    yaw_pos = m.minimum(m.minimum(hi - u2, hi - u4), m.minimum(u1 - lo, u3 - lo))
    yaw_neg = m.minimum(m.minimum(hi - u1, hi - u3), m.minimum(u2 - lo, u4 - lo))
    yaw = m.clip(yaw, -m.maximum(yaw_neg, 0.0), m.maximum(yaw_pos, 0.0))
    return (m.sqrt(m.clip(u1 - yaw, lo, hi)), m.sqrt(m.clip(u2 + yaw, lo, hi)),
            m.sqrt(m.clip(u3 - yaw, lo, hi)), m.sqrt(m.clip(u4 + yaw, lo, hi)))


def _rigid_body_rates(vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, u, c):
    """Derivatives of (v, q, w) with the inputs u and thrust per mass tpm held; pure."""
    tpm = u[10]
    avx, avy, avz = vx - u[4], vy - u[5], vz - u[6]
    # third column of R (body z in the world), times thrust / m; drag relative to the air,
    # quadratic and linear: (k |v| + c_v) v / m (with c_v = 0 the same bits as k v |v| / m)
    ax = tpm * 2.0 * (qx * qz + qw * qy) - (c[C_DRAG_X] * abs(avx) + c[C_LINEAR_DRAG_X]) * avx + u[7]
    ay = tpm * 2.0 * (qy * qz - qw * qx) - (c[C_DRAG_Y] * abs(avy) + c[C_LINEAR_DRAG_Y]) * avy + u[8]
    az = (tpm * (1.0 - 2.0 * (qx * qx + qy * qy)) - (c[C_DRAG_Z] * abs(avz) + c[C_LINEAR_DRAG_Z]) * avz
          + u[9] - GRAVITY_M_S2)
    hx, hy, hz = 0.5 * wx, 0.5 * wy, 0.5 * wz
    dqw = -(qx * hx + qy * hy + qz * hz)
    dqx = qw * hx + qy * hz - qz * hy
    dqy = qw * hy + qz * hx - qx * hz
    dqz = qw * hz + qx * hy - qy * hx
    # I w' = tau - w x I w - c_w w, with tau / I in u[11:14]
    dwx = u[11] - c[C_GYRO_X] * wy * wz - c[C_ANGULAR_DAMPING_X] * wx
    dwy = u[12] - c[C_GYRO_Y] * wz * wx - c[C_ANGULAR_DAMPING_Y] * wy
    dwz = u[13] - c[C_GYRO_Z] * wx * wy - c[C_ANGULAR_DAMPING_Z] * wz
    return ax, ay, az, dqw, dqx, dqy, dqz, dwx, dwy, dwz


# Coefficients of one vehicle, in the order of the tuple/array `c` the step takes.
# C_DRAG_*: quadratic drag per mass k / m [1/m]; C_LINEAR_DRAG_*: linear drag per mass
# c_v / m [1/s]; C_ANGULAR_DAMPING_*: angular damping per inertia c_w / I [1/s].
(C_MOTOR_ALPHA, C_THRUST, C_LEVER, C_MOMENT, C_INV_MASS, C_INV_IXX, C_INV_IYY, C_INV_IZZ,
 C_DRAG_X, C_DRAG_Y, C_DRAG_Z, C_GYRO_X, C_GYRO_Y, C_GYRO_Z,
 C_LINEAR_DRAG_X, C_LINEAR_DRAG_Y, C_LINEAR_DRAG_Z,
 C_ANGULAR_DAMPING_X, C_ANGULAR_DAMPING_Y, C_ANGULAR_DAMPING_Z) = range(20)
COEFF_SIZE = 20


def step_coefficients(v, dt_s):
    """The tuple `c` of physics_step for VehicleModel v (floats or arrays)."""
    return (1.0 - ops.exp(-dt_s / v.motor_time_constant_s), v.thrust_coeff, v.lever, v.moment_coeff,
            1.0 / v.mass_kg, 1.0 / v.ixx, 1.0 / v.iyy, 1.0 / v.izz,
            v.drag_coeff[0] / v.mass_kg, v.drag_coeff[1] / v.mass_kg, v.drag_coeff[2] / v.mass_kg,
            (v.izz - v.iyy) / v.ixx, (v.ixx - v.izz) / v.iyy, (v.iyy - v.ixx) / v.izz,
            v.linear_drag_n_per_m_s[0] / v.mass_kg, v.linear_drag_n_per_m_s[1] / v.mass_kg,
            v.linear_drag_n_per_m_s[2] / v.mass_kg,
            v.angular_damping_n_m_per_rad_s[0] / v.ixx, v.angular_damping_n_m_per_rad_s[1] / v.iyy,
            v.angular_damping_n_m_per_rad_s[2] / v.izz)


def _make_physics_step(rates, sqrt=ops.sqrt):
    def physics_step(x, u, c, h):
        """Advance state x (17 entries) in place by h seconds; pure arithmetic, no calls out
        but `rates` and `sqrt` (ops.sqrt: floats or numpy rows; math.sqrt compiled), so that
        the same source runs on floats, numpy rows, or compiled.

        u: motor speed commands [rad/s] (4), wind [m/s] ENU (3), lumped disturbance
        [m/s^2] ENU (3), then 4 scratch entries this function fills (thrust / m, tau / I).
        """
        a = c[C_MOTOR_ALPHA]
        # first-order motor lag, exact for a command held over the step
        m1 = x[M1] + (u[0] - x[M1]) * a
        m2 = x[M2] + (u[1] - x[M2]) * a
        m3 = x[M3] + (u[2] - x[M3]) * a
        m4 = x[M4] + (u[3] - x[M4]) * a
        x[M1] = m1
        x[M2] = m2
        x[M3] = m3
        x[M4] = m4
        # eq. (5), the wrench held over the step
        s1, s2, s3, s4 = m1 * m1, m2 * m2, m3 * m3, m4 * m4
        u[10] = c[C_THRUST] * (s1 + s2 + s3 + s4) * c[C_INV_MASS]
        u[11] = c[C_LEVER] * (s1 - s2 - s3 + s4) * c[C_INV_IXX]
        u[12] = c[C_LEVER] * (s1 + s2 - s3 - s4) * c[C_INV_IYY]
        u[13] = c[C_MOMENT] * (-s1 + s2 - s3 + s4) * c[C_INV_IZZ]

        h2 = 0.5 * h
        vx, vy, vz = x[VX], x[VY], x[VZ]
        qw, qx, qy, qz = x[QW], x[QX], x[QY], x[QZ]
        wx, wy, wz = x[WX], x[WY], x[WZ]
        k1 = rates(vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, u, c)
        v2x, v2y, v2z = vx + h2 * k1[0], vy + h2 * k1[1], vz + h2 * k1[2]
        k2 = rates(v2x, v2y, v2z, qw + h2 * k1[3], qx + h2 * k1[4], qy + h2 * k1[5],
                   qz + h2 * k1[6], wx + h2 * k1[7], wy + h2 * k1[8], wz + h2 * k1[9], u, c)
        v3x, v3y, v3z = vx + h2 * k2[0], vy + h2 * k2[1], vz + h2 * k2[2]
        k3 = rates(v3x, v3y, v3z, qw + h2 * k2[3], qx + h2 * k2[4], qy + h2 * k2[5],
                   qz + h2 * k2[6], wx + h2 * k2[7], wy + h2 * k2[8], wz + h2 * k2[9], u, c)
        v4x, v4y, v4z = vx + h * k3[0], vy + h * k3[1], vz + h * k3[2]
        k4 = rates(v4x, v4y, v4z, qw + h * k3[3], qx + h * k3[4], qy + h * k3[5],
                   qz + h * k3[6], wx + h * k3[7], wy + h * k3[8], wz + h * k3[9], u, c)
        h6 = h / 6.0
        # p' = v: its RK4 stages are the stage velocities
        x[PX] = x[PX] + h6 * (vx + 2.0 * (v2x + v3x) + v4x)
        x[PY] = x[PY] + h6 * (vy + 2.0 * (v2y + v3y) + v4y)
        x[PZ] = x[PZ] + h6 * (vz + 2.0 * (v2z + v3z) + v4z)
        x[VX] = vx + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
        x[VY] = vy + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
        x[VZ] = vz + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
        qw = qw + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
        qx = qx + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
        qy = qy + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
        qz = qz + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6])
        inv_norm = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)  # not ** -0.5: libm's pow was an eighth of a compiled flight
        x[QW] = qw * inv_norm
        x[QX] = qx * inv_norm
        x[QY] = qy * inv_norm
        x[QZ] = qz * inv_norm
        x[WX] = wx + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7])
        x[WY] = wy + h6 * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8])
        x[WZ] = wz + h6 * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9])
    return physics_step


physics_step = _make_physics_step(_rigid_body_rates)
INPUT_SIZE = 14


_jit_step = None  # physics_step as numba compiles it (rates registered as jitable), set once


def jitable_step():
    """physics_step registered as jitable for numba: compiled where a compiled function
    calls it (the steps below, offboard.compiled's flights). Needs numba."""
    global _jit_step
    if _jit_step is None:
        from numba.extending import register_jitable
        register_jitable(inline="always")(_rigid_body_rates)
        _jit_step = register_jitable(inline="always")(_make_physics_step(_rigid_body_rates, math.sqrt))
    return _jit_step


@functools.lru_cache(maxsize=None)
def _compiled_steps():
    """The same physics_step source compiled by numba: (one vehicle's step, on float
    buffers; the batch's step, looped over its columns), or None without numba.

    numba is optional: without it one vehicle runs physics_step on floats, a batch on numpy
    rows, both slower. The functions the steps call are registered as jitable, not wrapped
    as dispatchers: numba keys its on-disk cache of a closure by its pickled free variables,
    and a dispatcher pickles differently in every process, so each process compiled again
    (and added an entry to the cache); plain functions pickle by name, the same everywhere,
    so a new process (a worker of `tune` or `sweep`, a sitl-plant) loads the compiled step.
    The cache is named after this file's digest (offboard.jit).
    """
    if importlib.util.find_spec("numba") is None:
        return None
    jitable_step()  # the module's _jit_step, which the steps read as a global

    def single_step(x, u, c, h):
        _jit_step(x, u, c, h)

    def batch_step(X, U, C, h):
        for i in range(X.shape[1]):
            _jit_step(X[:, i], U[:, i], C[:, i], h)
    here = (sys.modules[__name__],)
    return jit.cached_njit(single_step, here), jit.cached_njit(batch_step, here)


class RigidBodyStepper:
    """Steps one vehicle (state: a list of 17 floats) or a batch (a (17, N) array) by dt_s.

    compiled: with numba installed, the step it compiles from physics_step's source (the
    same floats to the last bit for one vehicle, tested); else, or False, the source as is."""

    def __init__(self, vehicle, dt_s, n=None, compiled=True):
        self.vehicle = vehicle
        self.dt_s = dt_s
        coeffs = step_coefficients(vehicle, dt_s)
        self.n = n
        kernels = _compiled_steps() if compiled else None
        self._single_step = self._batch_step = None
        if n is None:
            if kernels is not None:  # float buffers that numba reads without conversion
                self.c = array.array("d", coeffs)
                self.u = array.array("d", [0.0] * INPUT_SIZE)
                self._single_step = kernels[0]
            else:
                self.c = coeffs
                self.u = [0.0] * INPUT_SIZE
        else:
            import numpy as np
            self.c = np.asfortranarray([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in coeffs])
            self.u = np.zeros((INPUT_SIZE, n), order="F")
            self._batch_step = kernels[1] if kernels is not None else None

    def state_buffer(self, x):
        """One vehicle's state as this stepper steps it fastest: an array.array of the same
        floats for the compiled step (read in place; indexing gives the same Python floats as
        the list), else x itself."""
        return array.array("d", x) if self._single_step is not None else x

    def step(self, x, motor_cmd, wind, accel_disturbance):
        """Advance x in place by one step.

        motor_cmd: 4 motor speed commands [rad/s]; wind: (wx, wy, wz) [m/s] ENU;
        accel_disturbance: (ax, ay, az) [m/s^2] ENU, the paper's lumped disturbance.
        """
        u = self.u
        u[0], u[1], u[2], u[3] = motor_cmd
        u[4], u[5], u[6] = wind
        u[7], u[8], u[9] = accel_disturbance
        if self._single_step is not None:
            if type(x) is array.array:  # a buffer numba reads in place (state_buffer)
                self._single_step(x, u, self.c, self.dt_s)
            else:
                buf = array.array("d", x)
                self._single_step(buf, u, self.c, self.dt_s)
                x[:] = buf
        elif self._batch_step is not None:
            self._batch_step(x, u, self.c, self.dt_s)
        else:
            physics_step(x, u, self.c, self.dt_s)


def hover_state(x_m, y_m, z_m, yaw_rad, vehicle, n=None):
    """State in hover at rest at the given point and yaw, motors at hover speed: a list of
    floats, or for a batch of n a (17, n) array (arguments may be floats or arrays)."""
    w_hover = vehicle.hover_motor_rad_s
    half = 0.5 * yaw_rad
    values = [x_m, y_m, z_m, 0.0, 0.0, 0.0, ops.cos(half), 0.0, 0.0, ops.sin(half),
              0.0, 0.0, 0.0, w_hover, w_hover, w_hover, w_hover]
    if n is None:
        return [float(v) for v in values]
    import numpy as np
    # Fortran order: one vehicle's 17 entries are contiguous for the compiled step, while
    # x[k] is still component k of every vehicle for the numpy code
    return np.asfortranarray([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in values])


def world_to_body(x, vx, vy, vz):
    """An ENU world vector in the FLU body of the state: R(q)^T v (elementwise: floats or a
    batch's arrays)."""
    qw, qx, qy, qz = x[QW], x[QX], x[QY], x[QZ]
    return ((1.0 - 2.0 * (qy * qy + qz * qz)) * vx + 2.0 * (qx * qy + qw * qz) * vy + 2.0 * (qx * qz - qw * qy) * vz,
            2.0 * (qx * qy - qw * qz) * vx + (1.0 - 2.0 * (qx * qx + qz * qz)) * vy + 2.0 * (qy * qz + qw * qx) * vz,
            2.0 * (qx * qz + qw * qy) * vx + 2.0 * (qy * qz - qw * qx) * vy + (1.0 - 2.0 * (qx * qx + qy * qy)) * vz)


def euler_from_state(x, m=ops):
    """ZYX (roll, pitch, yaw) of the state's quaternion. m: the math functions."""
    qw, qx, qy, qz = x[QW], x[QX], x[QY], x[QZ]
    roll = m.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    pitch = m.asin_clamped(2.0 * (qw * qy - qz * qx))
    return roll, pitch, yaw_from_state(x, m)


def yaw_from_state(x, m=ops):
    """The ZYX yaw of the state's quaternion."""
    qw, qx, qy, qz = x[QW], x[QX], x[QY], x[QZ]
    return m.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def ground_contact(x):
    """Flat ground at z = 0 (ENU), one vehicle: a vehicle at or below it is put on it at rest,
    level at its yaw (a landing skid's contact, no bounce). Only the emulator uses it."""
    if x[PZ] >= 0.0:
        return False
    yaw = yaw_from_state(x)  # on the ground at every step: not the whole euler_from_state
    x[PZ] = 0.0
    x[VX] = x[VY] = x[VZ] = 0.0
    x[WX] = x[WY] = x[WZ] = 0.0
    x[QW], x[QX], x[QY], x[QZ] = ops.cos(0.5 * yaw), 0.0, 0.0, ops.sin(0.5 * yaw)
    return True
