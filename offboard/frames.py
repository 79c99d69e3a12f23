"""Frame conventions and conversions: the ONE place frames are converted.

Internal (controller) convention
    World ENU: x east, y north, z up.
    Body FLU:  x forward, y left, z up.
    Euler ZYX: R_enu_from_flu = Rz(yaw) @ Ry(pitch) @ Rx(roll).
    Positive pitch tilts thrust (body +z) toward world +x (nose down);
    positive roll tilts thrust toward world -y (right side down) at yaw = 0.

PX4 / MAVLink convention
    World NED: x north, y east, z down.
    Body FRD:  x forward, y right, z down.
    Euler ZYX, same formula: R_ned_from_frd = Rz(yaw) @ Ry(pitch) @ Rx(roll).

Quaternions are tuples ``(w, x, y, z)`` (MAVLink order), Hamilton product,
and rotate body-frame vectors into the world frame:
``v_world = q * v_body * conj(q)``.

All angles are in radians; vectors are 3-tuples of floats in whatever unit the
caller uses (m, m/s, m/s^2, rad/s, N m). All functions are pure.
The `*_arrays` functions at the end do the same conversions on numpy arrays of samples
(flight logs), by the same formulas.
"""

from __future__ import annotations

import math
from typing import Tuple

import numpy as np

Vec3 = Tuple[float, float, float]
Quat = Tuple[float, float, float, float]

_TWO_PI = 2.0 * math.pi
_SQRT_HALF = math.sqrt(0.5)
# Below this cos(pitch) roll/yaw are numerically undefined (gimbal lock); the
# value balances atan2 noise (~1e-16 / cos) against the lock approximation (~cos).
_GIMBAL_LOCK_COS = 1e-8

# Constant frame-change quaternions.
# Q_NED_FROM_ENU: rotation by pi about the axis (1, 1, 0)/sqrt(2); its matrix
#   [[0, 1, 0], [1, 0, 0], [0, 0, -1]] maps (x_e, y_n, z_u) -> (n, e, d).
Q_NED_FROM_ENU: Quat = (0.0, _SQRT_HALF, _SQRT_HALF, 0.0)
# Q_FLU_FROM_FRD: rotation by pi about body x; maps (x, y_r, z_d) -> (x, -y, -z).
Q_FLU_FROM_FRD: Quat = (0.0, 1.0, 0.0, 0.0)


# --------------------------------------------------------------------------
# Linear vectors (position, velocity, acceleration) and body vectors
# --------------------------------------------------------------------------

def enu_to_ned(x: float, y: float, z: float) -> Vec3:
    """World vector ENU (x_e, y_n, z_u) -> NED (n, e, d): n=y, e=x, d=-z."""
    return (float(y), float(x), -float(z))


def ned_to_enu(n: float, e: float, d: float) -> Vec3:
    """World vector NED (n, e, d) -> ENU (x_e, y_n, z_u): x=e, y=n, z=-d."""
    return (float(e), float(n), -float(d))


def flu_to_frd(x: float, y: float, z: float) -> Vec3:
    """Body vector FLU -> FRD (e.g. rates_frd_rad_s, torque_frd_nm): (x, -y, -z)."""
    return (float(x), -float(y), -float(z))


def frd_to_flu(x: float, y: float, z: float) -> Vec3:
    """Body vector FRD -> FLU (e.g. rates_flu_rad_s): (x, -y, -z)."""
    return (float(x), -float(y), -float(z))


# --------------------------------------------------------------------------
# Angles
# --------------------------------------------------------------------------

def wrap_pi(angle: float) -> float:
    """Wrap ``angle`` [rad] to [-pi, pi). Raises ValueError if not finite.

    Values already in [-pi, pi) are returned unchanged (bit-exact).
    """
    a = float(angle)
    if not math.isfinite(a):
        raise ValueError(f"wrap_pi: angle must be finite, got {angle!r}")
    if -math.pi <= a < math.pi:
        return a
    r = math.fmod(a + math.pi, _TWO_PI)
    if r < 0.0:
        r += _TWO_PI
    if r >= _TWO_PI:  # guard against rounding up to exactly 2*pi
        r -= _TWO_PI
    out = r - math.pi
    if out >= math.pi:
        out -= _TWO_PI
    if out < -math.pi:
        out = -math.pi
    return out


def yaw_enu_to_ned(yaw: float) -> float:
    """Heading yaw_enu_rad (from east, CCW) -> yaw_ned_rad (from north, CW)."""
    return wrap_pi(0.5 * math.pi - float(yaw))


def yaw_ned_to_enu(yaw: float) -> float:
    """Heading yaw_ned_rad (from north, CW) -> yaw_enu_rad (from east, CCW)."""
    return wrap_pi(0.5 * math.pi - float(yaw))


# --------------------------------------------------------------------------
# Quaternion algebra, (w, x, y, z), Hamilton convention
# --------------------------------------------------------------------------

def quat_multiply(q: Quat, r: Quat) -> Quat:
    """Hamilton product q * r (apply r first, then q when rotating vectors)."""
    qw, qx, qy, qz = q
    rw, rx, ry, rz = r
    return (
        qw * rw - qx * rx - qy * ry - qz * rz,
        qw * rx + qx * rw + qy * rz - qz * ry,
        qw * ry - qx * rz + qy * rw + qz * rx,
        qw * rz + qx * ry - qy * rx + qz * rw,
    )


def quat_conjugate(q: Quat) -> Quat:
    """Conjugate (w, -x, -y, -z); the inverse rotation for a unit quaternion."""
    w, x, y, z = q
    return (float(w), -float(x), -float(y), -float(z))


def quat_normalize(q: Quat) -> Quat:
    """Return q / |q|. Raises ValueError on zero or non-finite norm."""
    w, x, y, z = q
    w, x, y, z = float(w), float(x), float(y), float(z)  # unpacked, not a generator: the emulator's hot path
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n == 0.0:
        # a constant message: numba compiles this helper for the emulator's attitude loop
        raise ValueError("quat_normalize: invalid quaternion (zero or non-finite norm)")
    return (w / n, x / n, y / n, z / n)


def quat_rotate(q: Quat, v: Vec3) -> Vec3:
    """Rotate vector v by q: v_world = q * v_body * conj(q).

    q is normalised first (ValueError if invalid). Units of v are preserved.
    """
    w, x, y, z = quat_normalize(q)
    vx, vy, vz = v
    vx, vy, vz = float(vx), float(vy), float(vz)
    # t = 2 * (u x v);  v' = v + w t + u x t   with u = (x, y, z)
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def quat_from_two_vectors(src: Vec3, dst: Vec3) -> Quat:
    """The shortest rotation taking the direction of src to that of dst (PX4's
    Quaternion(src, dst)); None when they are opposite (no unique shortest rotation)."""
    sx, sy, sz = src
    dx, dy, dz = dst
    cx, cy, cz = sy * dz - sz * dy, sz * dx - sx * dz, sx * dy - sy * dx
    w = sx * dx + sy * dy + sz * dz + math.sqrt((sx * sx + sy * sy + sz * sz) * (dx * dx + dy * dy + dz * dz))
    if w < 1e-9:
        return None
    return quat_normalize((w, cx, cy, cz))


def _canonical(q: Quat) -> Quat:
    """Normalise and choose the sign with w >= 0."""
    q = quat_normalize(q)
    if q[0] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return q


# --------------------------------------------------------------------------
# Euler ZYX <-> quaternion (same formula for ENU/FLU and NED/FRD)
# --------------------------------------------------------------------------

def euler_to_quat(roll: float, pitch: float, yaw: float) -> Quat:
    """ZYX Euler [rad] -> unit quaternion body->world, q = qz(yaw) qy(pitch) qx(roll)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quat_to_euler(q: Quat) -> Vec3:
    """Unit quaternion body->world -> ZYX Euler (roll, pitch, yaw) [rad].

    q is normalised first. roll, yaw in [-pi, pi); pitch in [-pi/2, pi/2].
    The asin argument is clamped so the result stays finite at pitch = +-pi/2.
    At gimbal lock (cos(pitch) < 1e-8) roll is set to 0 and yaw absorbs the
    remaining rotation, so euler_to_quat(*quat_to_euler(q)) still equals q
    as a rotation (to ~1e-8).
    """
    w, x, y, z = quat_normalize(q)
    r32 = 2.0 * (w * x + y * z)            # cos(pitch) sin(roll)
    r33 = 1.0 - 2.0 * (x * x + y * y)      # cos(pitch) cos(roll)
    s = 2.0 * (w * y - z * x)              # sin(pitch)
    pitch = math.asin(max(-1.0, min(1.0, s)))
    if math.hypot(r32, r33) < _GIMBAL_LOCK_COS:
        # Gimbal lock: only yaw - roll (pitch > 0) or yaw + roll (pitch < 0) is
        # defined. Pick roll = 0; then q = qz(yaw) qy(+-pi/2) gives
        # yaw = 2 atan2(z, w) for either sign of pitch.
        return (0.0, math.copysign(0.5 * math.pi, s), wrap_pi(2.0 * math.atan2(z, w)))
    roll = math.atan2(r32, r33)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (wrap_pi(roll), pitch, wrap_pi(yaw))


# --------------------------------------------------------------------------
# Attitude ENU/FLU <-> NED/FRD
# --------------------------------------------------------------------------
# Derivation: for a body vector v_frd,
#   v_ned = R_ned_from_enu R_enu_from_flu R_flu_from_frd v_frd
# so q_ned_frd = Q_NED_FROM_ENU * q_enu_flu * Q_FLU_FROM_FRD, and conversely
#   q_enu_flu = conj(Q_NED_FROM_ENU) * q_ned_frd * conj(Q_FLU_FROM_FRD).
# Both constants are pi rotations, so each is its own inverse up to sign.

def quat_enu_flu_to_ned_frd(q: Quat) -> Quat:
    """Attitude q_enu_flu (FLU->ENU) -> q_ned_frd (FRD->NED); normalised, w >= 0."""
    q = quat_normalize(q)
    return _canonical(quat_multiply(quat_multiply(Q_NED_FROM_ENU, q), Q_FLU_FROM_FRD))


def quat_ned_frd_to_enu_flu(q: Quat) -> Quat:
    """Attitude q_ned_frd (FRD->NED) -> q_enu_flu (FLU->ENU); normalised, w >= 0."""
    q = quat_normalize(q)
    return _canonical(
        quat_multiply(
            quat_multiply(quat_conjugate(Q_NED_FROM_ENU), q),
            quat_conjugate(Q_FLU_FROM_FRD),
        )
    )


def euler_enu_flu_to_ned_frd(roll: float, pitch: float, yaw: float) -> Vec3:
    """ZYX Euler ENU/FLU [rad] -> ZYX Euler NED/FRD [rad], via quaternions.

    Closed form (confirmed by tests away from pitch = +-pi/2):
    roll_ned = roll, pitch_ned = -pitch, yaw_ned = wrap_pi(pi/2 - yaw).
    """
    return quat_to_euler(quat_enu_flu_to_ned_frd(euler_to_quat(roll, pitch, yaw)))


def euler_ned_frd_to_enu_flu(roll: float, pitch: float, yaw: float) -> Vec3:
    """ZYX Euler NED/FRD [rad] -> ZYX Euler ENU/FLU [rad], via quaternions.

    Closed form: roll_enu = roll, pitch_enu = -pitch, yaw_enu = wrap_pi(pi/2 - yaw).
    """
    return quat_to_euler(quat_ned_frd_to_enu_flu(euler_to_quat(roll, pitch, yaw)))


# --------------------------------------------------------------------------
# Arrays of samples (logs): the same conversions, elementwise on numpy arrays
# --------------------------------------------------------------------------

def ned_to_enu_arrays(n, e, d):
    """ned_to_enu on arrays: (x_e, y_n, z_u) = (e, n, -d)."""
    return np.asarray(e, dtype=float), np.asarray(n, dtype=float), -np.asarray(d, dtype=float)


def _quats_to_euler(w, x, y, z):
    """quat_to_euler on arrays (normalised first; NaN in, NaN out)."""
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    r32 = 2.0 * (w * x + y * z)
    r33 = 1.0 - 2.0 * (x * x + y * y)
    s = 2.0 * (w * y - z * x)
    pitch = np.arcsin(np.clip(s, -1.0, 1.0))
    roll = np.arctan2(r32, r33)
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    lock = np.hypot(r32, r33) < _GIMBAL_LOCK_COS  # as quat_to_euler: roll 0, yaw takes the rest
    roll = np.where(lock, 0.0, roll)
    yaw = np.where(lock, 2.0 * np.arctan2(z, w), yaw)
    return _wrap_pi_arrays(roll), pitch, _wrap_pi_arrays(yaw)


def _wrap_pi_arrays(a):
    a = np.asarray(a, dtype=float)
    out = np.where((a >= -math.pi) & (a < math.pi), a, np.mod(a + math.pi, _TWO_PI) - math.pi)
    return np.where(out >= math.pi, out - _TWO_PI, out)


def quat_ned_frd_to_euler_enu_flu_arrays(w, x, y, z):
    """Attitude quaternions q_ned_frd (arrays of w, x, y, z) -> ZYX Euler ENU/FLU arrays
    (roll, pitch, yaw) [rad]: quat_to_euler(quat_ned_frd_to_enu_flu(q)) per sample."""
    q = tuple(np.asarray(c, dtype=float) for c in (w, x, y, z))
    q = quat_multiply(quat_multiply(quat_conjugate(Q_NED_FROM_ENU), q), quat_conjugate(Q_FLU_FROM_FRD))
    return _quats_to_euler(*q)


def euler_ned_frd_to_enu_flu_arrays(roll, pitch, yaw):
    """euler_ned_frd_to_enu_flu on arrays, via quaternions as the scalar one."""
    r, p, y = (0.5 * np.asarray(a, dtype=float) for a in (roll, pitch, yaw))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return quat_ned_frd_to_euler_enu_flu_arrays(cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                                                cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


__all__ = [
    "Q_NED_FROM_ENU",
    "Q_FLU_FROM_FRD",
    "enu_to_ned",
    "ned_to_enu",
    "flu_to_frd",
    "frd_to_flu",
    "wrap_pi",
    "yaw_enu_to_ned",
    "yaw_ned_to_enu",
    "quat_multiply",
    "quat_conjugate",
    "quat_normalize",
    "quat_rotate",
    "euler_to_quat",
    "quat_to_euler",
    "quat_enu_flu_to_ned_frd",
    "quat_ned_frd_to_enu_flu",
    "euler_enu_flu_to_ned_frd",
    "euler_ned_frd_to_enu_flu",
    "ned_to_enu_arrays",
    "quat_ned_frd_to_euler_enu_flu_arrays",
    "euler_ned_frd_to_enu_flu_arrays",
]
