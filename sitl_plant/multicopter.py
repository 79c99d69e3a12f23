"""PX4's multicopter attitude and rate controllers, in PX4's parameters and units: the
emulator's onboard attitude stage. Pure: state in, commands out; no I/O, no clock.

Followed from PX4-Autopilot main of 2026-03 (02e73e3b6f):
- AttitudeControl::update (src/modules/mc_att_control/AttitudeControl): the quaternion
  error's P, roll and pitch first (the reduced attitude), yaw weighted by MC_YAW_WEIGHT, the
  yaw rate feedforward about the world's vertical, each rate limited by MC_*RATE_MAX;
- RateControl::update (src/lib/rate_control): torque = K (P e + I int(e) - D rate') + FF
  rate_sp in normalized torque, the integrator clamped to MC_*R_INT_LIM, reduced for large
  errors, and stopped in the direction the control allocation saturates, frozen on the ground;
  the yaw torque low-passed (MC_YAW_TQ_CUTOFF);
- VehicleAngularVelocity (src/modules/sensors): the gyro low-passed (IMU_GYRO_CUTOFF,
  2nd-order Butterworth, math::LowPassFilter2p), its derivative low-passed again
  (IMU_DGYRO_CUTOFF, first order, AlphaFilter) for the D term.
Normalized torque becomes N m through the vehicle's torque per normalized unit
(offboard.config.torque_max_nm, PX4's control allocation). The position loop is PX4's
PositionControl as the `pid` law has it (offboard.controllers.PidPosition).

Frames: ENU world, FLU body (the emulator's). PX4 computes in NED/FRD; every step here is a
rotation between attitudes or an error in the body frame, so it reads the same in either.
"""
import functools
import math
import sys

from offboard import floatmath, frames, jit
from offboard.px4 import CASCADE_PARAMS
from sitl_plant import physics

AXES = ("ROLL", "PITCH", "YAW")
INT_LIM_PARAMS = ("MC_RR_INT_LIM", "MC_PR_INT_LIM", "MC_YR_INT_LIM")
I_FACTOR_RATE_RAD_S = math.radians(400.0)  # RateControl: the I gain falls off for errors near this
_PASS = (1.0, 0.0, 0.0, 0.0, 0.0)


# ----------------------------------------------------------------------------- filters

def lowpass2p_coefficients(sample_hz, cutoff_hz):
    """(b0, b1, b2, a1, a2) of PX4's LowPassFilter2p (a Butterworth by the bilinear
    transform); a pass-through when the cutoff is 0 or not below half the sample rate."""
    if cutoff_hz <= 0.0 or cutoff_hz >= sample_hz / 2.0:
        return _PASS
    ohm = math.tan(math.pi * cutoff_hz / sample_hz)
    c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
    b0 = ohm * ohm / c
    return (b0, 2.0 * b0, b0, 2.0 * (ohm * ohm - 1.0) / c, (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c)


def lowpass2p_apply(x, state, c):
    """One sample through the filter (direct form II): (output, next state)."""
    b0, b1, b2, a1, a2 = c
    d1, d2 = state
    d0 = x - d1 * a1 - d2 * a2
    return d0 * b0 + d1 * b1 + d2 * b2, (d0, d1)


def lowpass2p_state_at(x, c):
    """The state of the filter at rest at x (LowPassFilter2p::reset)."""
    d = x / (1.0 + c[3] + c[4])
    return (d, d)


def alpha_filter_gain(dt_s, cutoff_hz):
    """PX4's AlphaFilter: y += alpha (x - y), alpha = dt / (dt + 1 / (2 pi fc)); 1 (no filter)
    for a cutoff of 0."""
    return 1.0 if cutoff_hz <= 0.0 else dt_s / (dt_s + 1.0 / (2.0 * math.pi * cutoff_hz))


# ----------------------------------------------------------------------------- the laws

def attitude_rate_setpoint(q, q_sp, gain, yaw_weight, yaw_rate_ff, rate_max):
    """AttitudeControl::update: body rate setpoint [rad/s] from the attitude q and its
    setpoint q_sp (unit quaternions, body to world), gains MC_*_P [rad/s per rad], the yaw
    rate feedforward [rad/s] about the world's vertical, rate limits [rad/s]."""
    yaw_w = min(max(yaw_weight, 0.0), 1.0)
    gain = (gain[0], gain[1], gain[2] / yaw_w if yaw_w > 1e-4 else gain[2])  # undo the weight's scaling
    e_z = frames.quat_rotate(q, (0.0, 0.0, 1.0))
    e_z_sp = frames.quat_rotate(q_sp, (0.0, 0.0, 1.0))
    tilt = frames.quat_from_two_vectors(e_z, e_z_sp)
    # the reduced setpoint: q tilted onto the thrust direction of q_sp, its yaw left as it is
    q_red = q_sp if tilt is None else frames.quat_multiply(tilt, q)
    w, _, _, z = frames.quat_multiply(frames.quat_conjugate(q_red), q_sp)  # the yaw left to turn
    if w < 0.0:
        w, z = -w, -z
    w, z = min(max(w, -1.0), 1.0), min(max(z, -1.0), 1.0)
    q_dyaw = (math.cos(yaw_w * math.acos(w)), 0.0, 0.0, math.sin(yaw_w * math.asin(z)))
    qe_w, qe_x, qe_y, qe_z = frames.quat_multiply(frames.quat_conjugate(q), frames.quat_multiply(q_red, q_dyaw))
    sign = 2.0 if qe_w >= 0.0 else -2.0  # 2 sin(angle/2) along the axis, the shorter way
    rx, ry, rz = sign * qe_x * gain[0], sign * qe_y * gain[1], sign * qe_z * gain[2]
    if yaw_rate_ff != 0.0 and math.isfinite(yaw_rate_ff):  # (adding 0 changes nothing)
        ux, uy, uz = frames.quat_rotate(frames.quat_conjugate(q), (0.0, 0.0, 1.0))
        rx, ry, rz = rx + ux * yaw_rate_ff, ry + uy * yaw_rate_ff, rz + uz * yaw_rate_ff
    lx, ly, lz = rate_max
    return min(max(rx, -lx), lx), min(max(ry, -ly), ly), min(max(rz, -lz), lz)


def rate_torque(rate_sp, rate, rate_dot, integral, p, d, ff):
    """RateControl::update's output: normalized torque per axis, from the (filtered) body rate
    and its derivative, the integrator's state, and the gains p, d, ff (K folded in)."""
    return (_axis_torque(rate_sp[0], rate[0], rate_dot[0], integral[0], p[0], d[0], ff[0]),
            _axis_torque(rate_sp[1], rate[1], rate_dot[1], integral[1], p[1], d[1], ff[1]),
            _axis_torque(rate_sp[2], rate[2], rate_dot[2], integral[2], p[2], d[2], ff[2]))


def _axis_torque(rate_sp, rate, rate_dot, integral, p, d, ff):
    return p * (rate_sp - rate) + integral - d * rate_dot + ff * rate_sp


def rate_integral(integral, rate_error, saturated, i_gain, int_lim, dt_s):
    """RateControl::updateIntegral: integrate K I e with the error cut where the allocation
    saturates (saturated[i]: +1 above, -1 below, 0 neither) and the gain reduced for large
    errors, clamped to the integrator limit."""
    return (_axis_integral(integral[0], rate_error[0], saturated[0], i_gain[0], int_lim[0], dt_s),
            _axis_integral(integral[1], rate_error[1], saturated[1], i_gain[1], int_lim[1], dt_s),
            _axis_integral(integral[2], rate_error[2], saturated[2], i_gain[2], int_lim[2], dt_s))


def _axis_integral(integral, e, saturated, i_gain, int_lim, dt_s):
    if saturated > 0:
        e = min(e, 0.0)
    elif saturated < 0:
        e = max(e, 0.0)
    r = e / I_FACTOR_RATE_RAD_S
    i_factor = max(0.0, 1.0 - r * r)  # as PX4 writes it; x ** 2 is libm's pow, not always x * x
    value = integral + i_factor * i_gain * e * dt_s
    return min(max(value, -int_lim), int_lim) if math.isfinite(value) else integral


def rate_control(rate_sp, gyro, landed, state, saturated, terms, dt_s):
    """One IMU sample of VehicleAngularVelocity's filters and RateControl::update: (normalized
    torque (roll, pitch, yaw), the next state). state: (the gyro filters' (d1, d2) per axis,
    the filtered rate, its filtered derivative, the integrator, the low-passed yaw torque);
    terms: (p, i, d, ff, int_lim, gyro filter coefficients, derivative filter gain, yaw torque
    filter gain), as AttitudeRateControl forms them from the gains."""
    p, i_gain, d, ff, int_lim, lpf, rate_dot_alpha, yaw_torque_alpha = terms
    (sx, sy, sz), (px, py, pz), (dx, dy, dz), integral, yaw_torque = state
    x, sx = lowpass2p_apply(gyro[0], sx, lpf)
    y, sy = lowpass2p_apply(gyro[1], sy, lpf)
    z, sz = lowpass2p_apply(gyro[2], sz, lpf)
    a = rate_dot_alpha
    rate_dot = (dx + a * ((x - px) / dt_s - dx), dy + a * ((y - py) / dt_s - dy), dz + a * ((z - pz) / dt_s - dz))
    rate = (x, y, z)
    tx, ty, tz = rate_torque(rate_sp, rate, rate_dot, integral, p, d, ff)
    if not landed:
        error = (rate_sp[0] - x, rate_sp[1] - y, rate_sp[2] - z)
        integral = rate_integral(integral, error, saturated, i_gain, int_lim, dt_s)
    yaw_torque += yaw_torque_alpha * (tz - yaw_torque)
    return (tx, ty, yaw_torque), ((sx, sy, sz), rate, rate_dot, integral, yaw_torque)


def allocate(torque_norm, thrust_n, torque_max, mixer):
    """PX4's control allocation as the emulator flies it: the normalized torque times the
    torque of one unit (torque_max, N m), mixed with thrust_n into motor speed commands
    (physics.mix; mixer: physics.Mixer), and what the mixer could not give, per axis, as
    the rate loop's saturation flags (+1, -1, 0; see rate_integral): (motors, saturated)."""
    tx, ty, tz = torque_norm[0] * torque_max[0], torque_norm[1] * torque_max[1], torque_norm[2] * torque_max[2]
    motors = physics.mix(thrust_n, tx, ty, tz, mixer, floatmath)
    _, ax, ay, az = physics.wrench_from_motor_speeds(motors[0], motors[1], motors[2], motors[3], mixer)
    return motors, (_saturation_sign((tx - ax) / torque_max[0]), _saturation_sign((ty - ay) / torque_max[1]),
                    _saturation_sign((tz - az) / torque_max[2]))


def rate_control_and_allocate(rate_sp, gyro, landed, state, saturated, terms, dt_s, thrust_n, torque_max, mixer):
    """One IMU sample from the rate setpoint to the motors: rate_control, then allocate.
    (motors, the next state, saturated)."""
    torque, state = rate_control(rate_sp, gyro, landed, state, saturated, terms, dt_s)
    motors, saturated = allocate(torque, thrust_n, torque_max, mixer)
    return motors, state, saturated


@functools.lru_cache(maxsize=None)
def _compiled_laws():
    """(the attitude loop's rate setpoint, rate_control, rate_control_and_allocate, allocate)
    as numba compiles them from this source (the same floats to the last bit,
    tests/test_multicopter.py), or None without numba: at --speed 50 the emulator's 250 Hz
    attitude and rate loops and the mixer were a third of its step in Python, and each call
    into numba costs a few microseconds, so the rate loop and the allocation are one call.
    Their callees are registered as jitable, as sitl_plant.physics does it; the cache is
    named after the digest of the files they come from (offboard.jit)."""
    try:
        from numba.extending import register_jitable
    except ImportError:
        return None
    for fn in (frames.quat_multiply, frames.quat_conjugate, frames.quat_normalize, frames.quat_rotate,
               frames.quat_from_two_vectors, frames.euler_to_quat, lowpass2p_apply, _axis_torque, rate_torque,
               _axis_integral, rate_integral, attitude_rate_setpoint, rate_control, allocate, _saturation_sign,
               physics.mix, physics.wrench_from_motor_speeds, floatmath.clip, floatmath.minimum, floatmath.maximum):
        register_jitable(fn)
    sources = (sys.modules[__name__], frames, physics, floatmath)
    laws = tuple(jit.cached_njit(fn, sources) for fn in (_rate_setpoint_from_euler, rate_control,
                                                         rate_control_and_allocate, allocate))
    # compiled (or loaded from numba's cache, 0.2 s) here, at the emulator's start, not in
    # its loop at the first armed sample (2 s uncached); the types are those flown (floats)
    setpoint, control, control_and_allocate, allocate_ = laws
    zero, unit_q, no_filter = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), _PASS
    state, terms = (((0.0, 0.0),) * 3, zero, zero, zero, 0.0), (zero, zero, zero, zero, zero, no_filter, 1.0, 1.0)
    mixer = physics.Mixer(1.0, 2.0, 1.0, 1.0, 1.0)
    setpoint(zero, unit_q, zero, 1.0, 0.0, zero)
    control(zero, zero, False, state, (0, 0, 0), terms, 0.004)
    control_and_allocate(zero, zero, False, state, (0, 0, 0), terms, 0.004, 1.0, (1.0, 1.0, 1.0), mixer)
    allocate_(zero, 1.0, (1.0, 1.0, 1.0), mixer)
    return laws


def _rate_setpoint_from_euler(att, q_sp, gain, yaw_weight, yaw_rate_ff, rate_max):
    return attitude_rate_setpoint(frames.euler_to_quat(att[0], att[1], att[2]), q_sp, gain, yaw_weight,
                                  yaw_rate_ff, rate_max)


# ----------------------------------------------------------------------------- gains and state

class AttitudeRateGains:
    """The attitude and rate loops' parameters from PX4's, in the laws' units (rad, K folded
    into P, I and D)."""
    __slots__ = ("att_p", "yaw_weight", "rate_max", "p", "i", "d", "ff", "int_lim",
                 "yaw_torque_cutoff_hz", "gyro_cutoff_hz", "gyro_rate_cutoff_hz")

    def __init__(self, params):
        # floats, whatever the YAML wrote: the compiled loops are typed by them
        k = [float(params[f"MC_{a}RATE_K"]) for a in AXES]
        self.att_p = tuple(float(params[f"MC_{a}_P"]) for a in AXES)
        self.yaw_weight = float(params["MC_YAW_WEIGHT"])
        self.rate_max = tuple(math.radians(params[f"MC_{a}RATE_MAX"]) for a in AXES)
        self.p, self.i, self.d = (tuple(k[n] * params[f"MC_{a}RATE_{term}"] for n, a in enumerate(AXES))
                                  for term in ("P", "I", "D"))
        self.ff = tuple(float(params[f"MC_{a}RATE_FF"]) for a in AXES)
        self.int_lim = tuple(float(params[name]) for name in INT_LIM_PARAMS)
        self.yaw_torque_cutoff_hz = params["MC_YAW_TQ_CUTOFF"]
        self.gyro_cutoff_hz = params["IMU_GYRO_CUTOFF"]
        self.gyro_rate_cutoff_hz = params["IMU_DGYRO_CUTOFF"]


ATTITUDE_RATE_PARAMS = frozenset(name for name in CASCADE_PARAMS if name.startswith(("MC_", "IMU_")))


class AttitudeRateControl:
    """PX4's attitude P and rate PID with their gyro filters, at the IMU's interval dt_s.
    compiled: with numba installed, the laws as it compiles them (the same floats); else, or
    False, the source as is."""

    def __init__(self, gains, dt_s, compiled=False):
        self.dt_s = dt_s
        laws = _compiled_laws() if compiled else None
        (self._rate_setpoint_from_euler, self._rate_control, self._rate_control_and_allocate,
         self._allocate) = laws or (_rate_setpoint_from_euler, rate_control, rate_control_and_allocate, allocate)
        self.set_gains(gains)
        self.reset()

    def set_gains(self, gains):
        self.g = gains
        sample_hz = 1.0 / self.dt_s
        self.gyro_lpf = lowpass2p_coefficients(sample_hz, gains.gyro_cutoff_hz)
        self._rate_terms = (gains.p, gains.i, gains.d, gains.ff, gains.int_lim, self.gyro_lpf,
                            alpha_filter_gain(self.dt_s, gains.gyro_rate_cutoff_hz),
                            alpha_filter_gain(self.dt_s, gains.yaw_torque_cutoff_hz))

    def reset(self):
        """Integrators at zero, filters started again at the next sample (as on arming)."""
        self.integral = (0.0, 0.0, 0.0)
        self.saturated = (0, 0, 0)
        self.gyro_state = None
        self.rate = self.rate_dot = (0.0, 0.0, 0.0)
        self.yaw_torque = 0.0
        self._target_att = self._target_q = None

    def rate_setpoint(self, att, target_att, yaw_rate_ff=0.0):
        """Body rate setpoint [rad/s] towards target_att (roll, pitch, yaw) from att (ZYX Euler)."""
        g = self.g
        if target_att != self._target_att:  # the target changes at the position or setpoint rate, not the IMU's
            self._target_att, self._target_q = target_att, frames.euler_to_quat(*target_att)
        return self._rate_setpoint_from_euler(att, self._target_q, g.att_p, g.yaw_weight, float(yaw_rate_ff),
                                              g.rate_max)

    def torque(self, rate_sp, gyro, landed):
        """Normalized torque (roll, pitch, yaw) towards rate_sp from the raw gyro [rad/s]."""
        self._start_filters(gyro)
        torque, state = self._rate_control(rate_sp, gyro, bool(landed), (self.gyro_state, self.rate, self.rate_dot,
                                                                          self.integral, self.yaw_torque),
                                           self.saturated, self._rate_terms, self.dt_s)
        self.gyro_state, self.rate, self.rate_dot, self.integral, self.yaw_torque = state
        return torque

    def motors(self, rate_sp, gyro, landed, thrust_n, torque_max, mixer):
        """torque, then allocate: the motor speed commands [rad/s] towards rate_sp with
        thrust_n [N], from the raw gyro; torque_max: the torque of one normalized unit [N m]
        per axis; mixer: physics.Mixer. What the mixer could not give holds the integrator
        at the next sample, as allocated does."""
        self._start_filters(gyro)
        motors, state, self.saturated = self._rate_control_and_allocate(
            rate_sp, gyro, bool(landed), (self.gyro_state, self.rate, self.rate_dot, self.integral, self.yaw_torque),
            self.saturated, self._rate_terms, self.dt_s, thrust_n, torque_max, mixer)
        self.gyro_state, self.rate, self.rate_dot, self.integral, self.yaw_torque = state
        return motors

    def allocate(self, torque_norm, thrust_n, torque_max, mixer):
        """The motor speed commands for a normalized torque (a torque setpoint: no rate
        loop), with the saturation kept for the rate loop as motors keeps it."""
        motors, self.saturated = self._allocate(torque_norm, thrust_n, torque_max, mixer)
        return motors

    def _start_filters(self, gyro):
        if self.gyro_state is None:  # the filters start at the first sample
            c = self.gyro_lpf
            self.gyro_state = tuple(lowpass2p_state_at(w, c) for w in gyro)
            self.rate = tuple(gyro)

    def allocated(self, unallocated):
        """What the mixer could not give (demanded less allocated, normalized): the integrator
        stops growing that way, as PX4's control_allocator_status tells its rate loop."""
        self.saturated = tuple(map(_saturation_sign, unallocated))


def _saturation_sign(unallocated):
    return 1 if unallocated > 1e-6 else -1 if unallocated < -1e-6 else 0
