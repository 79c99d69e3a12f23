"""The three controllers behind one small interface, chosen by name.

    ladrc-cism  LADRC position loop, CISM attitude loop (the paper's controller)
    ladrc       LADRC in both loops (the paper's controller 2, Table 2)
    pid         cascaded PID as PX4's multicopter controller does it

A controller holds the state of its laws (offboard.laws) and nothing else: no clock, no
I/O. Two calls per loop, each with its sample time fixed at construction:

    target = c.update_position(pos_m, vel_m_s, ref)      # at the position (GPS) rate
    torque_nm = c.update_attitude(att_rad, rate_rad_s)   # at the attitude (IMU) rate

All values ENU / FLU, and floats for one vehicle or numpy arrays (N,) for a batch: gains
may be arrays too (one gain set per vehicle, as the tuner needs). At reset the controller
picks its math functions once for that kind of value (offboard.ops.math_for) and hands them
to its laws as `m`.
"""

from collections import deque

from offboard import floatmath, laws, ops
from offboard.config import ACCEL_CUTOFF_HZ, ATTITUDE_AXES, POSITION_AXES
from offboard.prediction import AccelerationHistory

_ZERO3 = (0.0, 0.0, 0.0)


class ModelKnowledge:
    """What the controller assumes about the vehicle (the model, not the plant). drag_known:
    whether it takes the vehicle file's drag as known (else drag_per_mass is zero)."""

    def __init__(self, vehicle, drag_known=False):
        self.mass_kg = vehicle.mass_kg
        self.inertia_kg_m2 = tuple(vehicle.inertia_kg_m2)
        self.thrust_max_n = vehicle.thrust_max_n
        # keep a thrust floor so the vehicle never commands a free fall with no attitude authority
        self.thrust_min_n = max(vehicle.thrust_min_n, 0.1 * vehicle.hover_thrust_n)
        # the drag the vehicle file states, per world axis: (linear c_v / m [1/s], quadratic k / m [1/m])
        self.drag_per_mass = tuple((c / vehicle.mass_kg, k / vehicle.mass_kg) if drag_known else (0.0, 0.0)
                                   for c, k in zip(vehicle.linear_drag_n_per_m_s, vehicle.drag_coeff))


def _stated_drag(drag_per_mass):
    """drag_per_mass (ModelKnowledge's), or None where it states no drag: nothing to cancel."""
    return drag_per_mass if drag_per_mass is not None and any(map(any, drag_per_mass)) else None


def _drag_at(velocities, drag_per_mass):
    """The model's drag [m/s^2] per axis at these velocities (laws.drag_acceleration); zeros
    and no arithmetic where none is stated (None: the common case, kept off the loop)."""
    if drag_per_mass is None:
        return _ZERO3
    drag, c, v = laws.drag_acceleration, drag_per_mass, velocities  # written out: numba compiles it
    return drag(v[0], c[0][0], c[0][1]), drag(v[1], c[1][0], c[1][1]), drag(v[2], c[2][0], c[2][1])


def _drag_at_estimates(states, drag_per_mass):
    """_drag_at the velocities of three observers' states (z1, z2, z3)."""
    if drag_per_mass is None:
        return _ZERO3
    return _drag_at((states[0][1], states[1][1], states[2][1]), drag_per_mass)


class Reference:
    """Position-loop reference: position, velocity, acceleration (ENU) and yaw."""
    __slots__ = ("pos", "vel", "acc", "yaw")

    def __init__(self, pos, vel, acc, yaw):
        self.pos, self.vel, self.acc, self.yaw = pos, vel, acc, yaw


class AttitudeTarget:
    """Output of the position loop: roll/pitch/yaw references [rad] and thrust [N]."""
    __slots__ = ("roll", "pitch", "yaw", "thrust_n")

    def __init__(self, roll, pitch, yaw, thrust_n):
        self.roll, self.pitch, self.yaw, self.thrust_n = roll, pitch, yaw, thrust_n


# ----------------------------------------------------------------------------- position laws

def ladrc_position_command(z, pos, vel, r, rd, rdd, dt_meas_s, delayed, horizon_s, now, change, gains, b0, wc,
                           velocity_aided, drag_per_mass):
    """LadrcPosition's step, pure: the three observers' states z advanced over the last
    measurement interval with the history's increments `delayed` and corrected with this
    sample (pos, vel), then advanced over horizon_s with `now` (and the accelerometer's
    `change`, or None) to when the command acts, where the law acts on them towards the
    reference (r, rd, rdd per axis). gains: the observers' for dt_meas_s. Returns
    (acceleration demand, z, z_now), per axis."""
    advance, command, c = laws.leso_advance, laws.ladrc_command, drag_per_mass
    dv, dp = delayed
    # eq. (13): predict to this measurement's time and correct there (three channels written
    # out: this runs on every position sample); f: the stated drag at the velocity estimate
    f = _ZERO3 if c is None else _drag_at_estimates(z, c)
    z0, z1, z2 = (advance(z[0], dt_meas_s, dv[0], dp[0], b0[0], f[0]),
                  advance(z[1], dt_meas_s, dv[1], dp[1], b0[1], f[1]),
                  advance(z[2], dt_meas_s, dv[2], dp[2], b0[2], f[2]))
    if velocity_aided:
        correct = laws.leso_correct_velocity_aided
        z = (correct(z0, pos[0], vel[0], gains[0]), correct(z1, pos[1], vel[1], gains[1]),
             correct(z2, pos[2], vel[2], gains[2]))
    else:
        correct = laws.leso_correct_with
        z = correct(z0, pos[0], gains[0]), correct(z1, pos[1], gains[1]), correct(z2, pos[2], gains[2])
    if horizon_s:  # then on to when the command acts
        nv, np_ = now
        f = _ZERO3 if c is None else _drag_at_estimates(z, c)
        zn = (advance(z[0], horizon_s, nv[0], np_[0], b0[0], f[0]), advance(z[1], horizon_s, nv[1], np_[1], b0[1], f[1]),
              advance(z[2], horizon_s, nv[2], np_[2], b0[2], f[2]))
        if change is not None:  # the disturbance is not held where it was at the measurement
            cp, cv, cd = change
            zn = ((zn[0][0] + cp[0], zn[0][1] + cv[0], zn[0][2] + cd[0]),
                  (zn[1][0] + cp[1], zn[1][1] + cv[1], zn[1][2] + cd[1]),
                  (zn[2][0] + cp[2], zn[2][1] + cv[2], zn[2][2] + cd[2]))
    else:
        zn = z
    f = _ZERO3 if c is None else _drag_at_estimates(zn, c)
    return (command(zn[0], r[0], rd[0], rdd[0], wc[0], b0[0], f[0]),
            command(zn[1], r[1], rd[1], rdd[1], wc[1], b0[1], f[1]),
            command(zn[2], r[2], rd[2], rdd[2], wc[2], b0[2], f[2])), z, zn


class LadrcPosition:
    """Three LESO + LADRC channels (x, y, z), output: desired acceleration (m/s^2) per axis.

    drag_per_mass: the model's drag per axis (ModelKnowledge.drag_per_mass). The observers
    are told of it (laws.leso_advance's known acceleration, at their velocity estimate) and
    the law cancels it, so that z3 is only what the model leaves out: a disturbance the
    observer must track at the reference's frequency otherwise (PX4's SIH drags 1 N per m/s
    on 1 kg) lags it by about 3 w / w_o of itself.

    The observers run at the measurements' own times tau (sample time less the known
    measurement delay), with gains for each interval, and their estimate is predicted to
    now with the applied accelerations (offboard.prediction) before the law acts on it.
    The acceleration is turned into thrust and attitude by the exact conversion, whose
    limited result is what the history records as applied. velocity_aided (the scenario's
    estimator.velocity_aided): the observers correct with the measured velocity too
    (laws.leso_velocity_aided_gains), not with the position alone as eq. (10): over a long
    prediction horizon the estimate's velocity and disturbance, differenced from a noisy
    position, are what makes the command noisy; but a velocity with a slow error of its own
    (EKF2's on PX4's SIH) is then tracked, where eq. (10)'s observer ignores it.
    """
    m = ops  # the math functions; CascadeController.reset picks them for its values

    def __init__(self, gains, feedforward, velocity_aided=False, drag_per_mass=None):
        self.gains = [gains[a] for a in POSITION_AXES]
        self.drag_per_mass = _stated_drag(drag_per_mass)
        self.omega_o = [g["omega_o_rad_s"] for g in self.gains]
        self.omega_c = [g["omega_c_rad_s"] for g in self.gains]
        self.b0 = [g["b0"] for g in self.gains]
        self.feedforward = feedforward
        self.velocity_aided = velocity_aided
        self.z = self.z_now = None
        self._gains = self._gains_dt = None

    def reset(self, pos, vel, acc_applied):
        self.z = self.z_now = tuple(laws.leso_initial_state(pos[i], vel[i], acc_applied[i], self.b0[i]) for i in range(3))

    def _gains_for(self, dt_s):
        """The observers' gains for the interval dt_s, formed once per value (the interval
        rarely changes: position_interval counts it in microseconds)."""
        m = self.m
        form = laws.leso_velocity_aided_gains if self.velocity_aided else laws.leso_gains
        self._gains = [form(w, dt_s, m) for w in self.omega_o]
        self._gains_dt = dt_s
        return self._gains

    def command(self, pos, vel, ref, dt_meas_s, delayed, horizon_s, now, change=None):
        """delayed, now: the history's increments (dv, dp) over the last measurement
        interval dt_meas_s and over the horizon from this measurement's time to now; change:
        the accelerometer's disturbance change over that horizon (AccelerationHistory.change),
        or None."""
        rd, rdd = (ref.vel, ref.acc) if self.feedforward else (_ZERO3, _ZERO3)
        gains = self._gains if dt_meas_s == self._gains_dt else self._gains_for(dt_meas_s)
        accel, self.z, self.z_now = ladrc_position_command(
            self.z, pos, vel, ref.pos, rd, rdd, dt_meas_s, delayed, horizon_s, now, change,
            gains, self.b0, self.omega_c, self.velocity_aided, self.drag_per_mass)
        return accel

    def applied(self, acc_applied):
        pass  # the history keeps what was applied

    def hand_over(self, shift):
        """The thrust scale changed: the vertical demand moves by `shift` (ladrc_hand_over)."""
        self.z = ladrc_hand_over(self.z, self.b0[2], shift)

    def disturbance(self):
        """The observers' lumped disturbance estimates [m/s^2] per axis (ENU)."""
        return (self.z[0][2], self.z[1][2], self.z[2][2])

    def vertical_disturbance(self):
        return self.z[2][2]

    def internals(self):
        out = {}
        for axis, (z1, z2, z3) in zip(POSITION_AXES, self.z_now):
            out[f"leso_{axis}_z1"], out[f"leso_{axis}_z2"], out[f"leso_{axis}_disturbance"] = z1, z2, z3
        return out


def lowpass_alpha(cutoff_hz, dt_s, m):
    """The gain of a first-order low-pass at cutoff_hz sampled every dt_s (exact)."""
    return 1.0 - m.exp(-2.0 * 3.141592653589793 * cutoff_hz * dt_s)


def pid_position_command(state, pos, vel, r, rv, ra, dt_meas_s, horizon_s, now, change, gains, speed_max, d_alpha,
                         drag_per_mass, m):
    """PidPosition's step, pure. state: (integral, velocity before, acceleration estimate,
    saturation excess), per axis; gains: per axis (kp_pos, kp_vel, ki_vel, kd_vel); r, rv, ra:
    the reference (rv, ra zeros without feedforward); now: the history's increments over
    horizon_s, over which the measurement is predicted first (change: the accelerometer's, or
    None). Returns (acceleration demand, (integral, velocity, acceleration estimate))."""
    integral, vel_prev, accel_est, excess = state
    rise = _ZERO3
    if horizon_s:  # the LESO's own prediction, the integrators' estimate as its disturbance
        dv, dp = now
        advance = laws.leso_advance
        f = _drag_at(vel, drag_per_mass)
        s0 = advance((pos[0], vel[0], -gains[0][2] * integral[0]), horizon_s, dv[0], dp[0], 1.0, f[0])
        s1 = advance((pos[1], vel[1], -gains[1][2] * integral[1]), horizon_s, dv[1], dp[1], 1.0, f[1])
        s2 = advance((pos[2], vel[2], -gains[2][2] * integral[2]), horizon_s, dv[2], dp[2], 1.0, f[2])
        pos, vel = (s0[0], s1[0], s2[0]), (s0[1], s1[1], s2[1])
        if change is not None:  # as the LESO's: the disturbance moved since the measurement
            cp, cv, rise = change
            pos = (pos[0] + cp[0], pos[1] + cp[1], pos[2] + cp[2])
            vel = (vel[0] + cv[0], vel[1] + cv[1], vel[2] + cv[2])
    f = _drag_at(vel, drag_per_mass)
    a0, i0, e0 = _pid_velocity_axis(pos[0], vel[0], vel_prev[0], accel_est[0], integral[0], excess[0], r[0], rv[0],
                                    ra[0], f[0], rise[0], gains[0], speed_max, d_alpha, dt_meas_s, m)
    a1, i1, e1 = _pid_velocity_axis(pos[1], vel[1], vel_prev[1], accel_est[1], integral[1], excess[1], r[1], rv[1],
                                    ra[1], f[1], rise[1], gains[1], speed_max, d_alpha, dt_meas_s, m)
    a2, i2, e2 = _pid_velocity_axis(pos[2], vel[2], vel_prev[2], accel_est[2], integral[2], excess[2], r[2], rv[2],
                                    ra[2], f[2], rise[2], gains[2], speed_max, d_alpha, dt_meas_s, m)
    return (a0, a1, a2), ((i0, i1, i2), vel, (e0, e1, e2))


def _pid_velocity_axis(p, v, v_prev, accel_est, integral, excess, r, rv, ra, f, rise, gains, speed_max, d_alpha, dt_s,
                       m):
    """One axis of pid_position_command: (acceleration demand, integral, acceleration estimate)."""
    kp_pos, kp_vel, ki_vel, kd_vel = gains
    vel_sp = m.clip(kp_pos * (r - p) + rv, -speed_max, speed_max)
    accel_est = accel_est + d_alpha * ((v - v_prev) / dt_s - accel_est)
    out, integral = laws.pid_command(integral, vel_sp - v, -accel_est, kp_vel, ki_vel, kd_vel, dt_s, excess,
                                     2.0 / kp_vel)
    return out + ra - f - rise, integral, accel_est


class PidPosition:
    """PX4's cascade: position P -> velocity setpoint -> velocity PID -> acceleration.

    Tracking anti-windup on every axis (PX4 uses it horizontally, citing Rundqwist 1990),
    the derivative on the measured velocity, low-passed (PX4 uses the estimator's
    acceleration). Its state estimate gets the same delay compensation as the LADRC's
    observers: the measured position and velocity are predicted from their time to now with
    the applied accelerations plus the integrator's disturbance estimate, as PX4's EKF2
    predicts its delayed GPS fusion to now for PX4's own PID. It is told of the model's drag
    as the LADRC's observers are (drag_per_mass): the drag at the velocity is added to its
    command, and to the prediction (PX4's own PID knows none).
    """
    m = ops

    def __init__(self, gains, feedforward, speed_max_m_s, d_cutoff_hz=5.0, drag_per_mass=None):
        self.gains = [gains[a] for a in POSITION_AXES]
        self.drag_per_mass = _stated_drag(drag_per_mass)
        self.feedforward = feedforward
        self.speed_max = speed_max_m_s
        self.d_cutoff_hz = d_cutoff_hz
        self.gain_rows = tuple((g["kp_pos"], g["kp_vel"], g["ki_vel"], g["kd_vel"]) for g in self.gains)
        self.integral = self.vel_prev = self.accel_est = self.excess = None
        self._alpha_dt = None

    def reset(self, pos, vel, acc_applied):
        zero = 0.0 * pos[0]
        self.integral = (zero, zero, zero)
        self.vel_prev = tuple(vel)
        self.accel_est = (zero, zero, zero)
        self.excess = (zero, zero, zero)

    def command(self, pos, vel, ref, dt_meas_s, delayed, horizon_s, now, change=None):
        if dt_meas_s != self._alpha_dt:
            self.d_alpha = lowpass_alpha(self.d_cutoff_hz, dt_meas_s, self.m)
            self._alpha_dt = dt_meas_s
        rv, ra = (ref.vel, ref.acc) if self.feedforward else (_ZERO3, _ZERO3)
        self._commanded, (self.integral, self.vel_prev, self.accel_est) = pid_position_command(
            (self.integral, self.vel_prev, self.accel_est, self.excess), pos, vel, ref.pos, rv, ra, dt_meas_s,
            horizon_s, now, change, self.gain_rows, self.speed_max, self.d_alpha, self.drag_per_mass, self.m)
        return self._commanded

    def applied(self, acc_applied):
        c, a = self._commanded, acc_applied
        self.excess = (c[0] - a[0], c[1] - a[1], c[2] - a[2])

    def hand_over(self, shift):
        """The thrust scale changed: the vertical demand moves by `shift` (pid_hand_over)."""
        i, c = self.integral, self._commanded
        self.integral = (i[0], i[1], pid_hand_over(i[2], self.gain_rows[2][2], shift, self.m))
        self._commanded = (c[0], c[1], c[2] + shift)

    def disturbance(self):
        """What the integrators cancel [m/s^2] per axis (ENU): minus their contribution."""
        return tuple(-g["ki_vel"] * i for g, i in zip(self.gains, self.integral))

    def vertical_disturbance(self):
        return -self.gains[2]["ki_vel"] * self.integral[2]

    def internals(self):
        return {f"pid_{a}_integral": v for a, v in zip(POSITION_AXES, self.integral)}


# ----------------------------------------------------------------------------- attitude laws

def cism_attitude_command(sigma, att, rate, roll_ref, pitch_ref, yaw_ref, coeffs, m):
    """CISM on the three Euler angles towards the references [rad]: errors angle - ref (yaw
    wrapped) and their rates, the reference rates taken as 0 (the references change in steps
    at the position rate). Returns (body angular acceleration demand, sigma next, surface s),
    per axis: the law's Euler-angle accelerations turned into the body's tilt first
    (laws.body_acceleration_tilt_first). Pure, so that offboard.compiled flies it compiled
    from this source."""
    e0, e1, e2 = att[0] - roll_ref, att[1] - pitch_ref, m.wrap_pi(att[2] - yaw_ref)
    trig = laws.attitude_trig(att[0], att[1], m)
    d0, d1, d2 = laws.euler_rates_at(trig, rate[0], rate[1], rate[2])
    ax, s0, q0 = laws.cism_command(sigma[0], e0, d0, 0.0, coeffs[0], m)
    ay, s1, q1 = laws.cism_command(sigma[1], e1, d1, 0.0, coeffs[1], m)
    az, s2, q2 = laws.cism_command(sigma[2], e2, d2, 0.0, coeffs[2], m)
    return laws.body_acceleration_tilt_first(trig, (ax, ay, az)), (s0, s1, s2), (q0, q1, q2)


class CismAttitude:
    m = ops

    def __init__(self, gains, dt_s):
        self.coeffs = [laws.cism_coefficients(g["k0"], g["k1"], g["k"], g["mu"], dt_s)
                       for g in (gains[a] for a in ATTITUDE_AXES)]
        self.sigma = self.surface = None

    def reset(self, like):
        zero = 0.0 * like
        self.sigma = (zero, zero, zero)
        self.surface = (zero, zero, zero)

    def command(self, att, rate, target):
        accel, self.sigma, self.surface = cism_attitude_command(
            self.sigma, att, rate, target.roll, target.pitch, target.yaw, self.coeffs, self.m)
        return accel

    def applied(self, accel_applied):
        pass  # the conditional integrator needs no knowledge of saturation

    def internals(self):
        out = {}
        for axis, sig, s in zip(ATTITUDE_AXES, self.sigma, self.surface):
            out[f"cism_{axis}_sigma"], out[f"cism_{axis}_surface"] = sig, s
        out["cism_in_layer"] = self.in_layer()
        return out

    def in_layer(self):
        """1 while |s| < mu on any attitude axis (tanh(s/mu) near linear there, eq. 31 an
        integrator, eq. 32), else 0: all three axes sliding."""
        s, c = self.surface, self.coeffs
        inside = (abs(s[0]) < c[0].mu) | (abs(s[1]) < c[1].mu) | (abs(s[2]) < c[2].mu)
        return self.m.where(inside, 1.0, 0.0)


def ladrc_attitude_start(att, rate, b0, m):
    """The LESOs of LadrcAttitude at the first measurement, at rest in equilibrium."""
    e_dot = laws.euler_rates_from_body_rates(att[0], att[1], rate[0], rate[1], rate[2], m)
    return (laws.leso_initial_state(att[0], e_dot[0], 0.0 * att[0], b0[0]),
            laws.leso_initial_state(att[1], e_dot[1], 0.0 * att[1], b0[1]),
            laws.leso_initial_state(att[2], e_dot[2], 0.0 * att[2], b0[2]))


def ladrc_attitude_command(z, att, trig, roll_ref, pitch_ref, yaw_ref, leso, omega_c, b0, m):
    """LadrcAttitude's step, pure: each angle's LESO corrected with the measurement, the law
    towards the reference (yaw measured and referenced unwrapped around its estimate).
    Returns (body angular acceleration demand, z): the angles' demand turned into the body's
    tilt first (laws.body_acceleration_tilt_first), as CISM's. trig: att's laws.attitude_trig,
    which ladrc_attitude_applied takes too."""
    z0 = laws.leso_correct(z[0], att[0], leso[0])
    z1 = laws.leso_correct(z[1], att[1], leso[1])
    yaw_est = z[2][0]
    z2 = laws.leso_correct(z[2], yaw_est + m.wrap_pi(att[2] - yaw_est), leso[2])
    euler = (laws.ladrc_command(z0, roll_ref, 0.0, 0.0, omega_c[0], b0[0]),
             laws.ladrc_command(z1, pitch_ref, 0.0, 0.0, omega_c[1], b0[1]),
             laws.ladrc_command(z2, yaw_est + m.wrap_pi(yaw_ref - yaw_est), 0.0, 0.0, omega_c[2], b0[2]))
    return laws.body_acceleration_tilt_first(trig, euler), (z0, z1, z2)


def ladrc_attitude_applied(z, trig, accel_applied, leso, m):
    """LadrcAttitude's LESOs predicted over one step with the demand applied (limited, in
    the body's axes: turned back into the angles' at the demand's attitude, its trig)."""
    a = laws.euler_acceleration_tilt_first(trig, accel_applied, m)
    return (laws.leso_predict(z[0], a[0], leso[0]), laws.leso_predict(z[1], a[1], leso[1]),
            laws.leso_predict(z[2], a[2], leso[2]))


class LadrcAttitude:
    """LESO + LADRC on each Euler angle; output angular acceleration demand."""
    m = ops

    def __init__(self, gains, dt_s):
        self.gains = [gains[a] for a in ATTITUDE_AXES]
        self.leso = tuple(laws.leso_coefficients(g["omega_o_rad_s"], g["b0"], dt_s) for g in self.gains)
        self.omega_c = tuple(g["omega_c_rad_s"] for g in self.gains)
        self.b0 = tuple(g["b0"] for g in self.gains)
        self.z = self._trig = None

    def reset(self, like):
        self.z = None

    def command(self, att, rate, target):
        if self.z is None:  # start at the first measurement, at rest in equilibrium
            self.z = ladrc_attitude_start(att, rate, self.b0, self.m)
        self._trig = laws.attitude_trig(att[0], att[1], self.m)  # applied() turns the limited demand back at it
        accel, self.z = ladrc_attitude_command(self.z, att, self._trig, target.roll, target.pitch, target.yaw,
                                               self.leso, self.omega_c, self.b0, self.m)
        return accel

    def applied(self, accel_applied):
        self.z = ladrc_attitude_applied(self.z, self._trig, accel_applied, self.leso, self.m)

    def internals(self):
        out = {}
        for axis, (z1, z2, z3) in zip(ATTITUDE_AXES, self.z or [(0.0, 0.0, 0.0)] * 3):
            out[f"leso_{axis}_disturbance"] = z3
        return out


PID_ATTITUDE_D_CUTOFF_HZ = 30.0  # the low-pass on the measured rate's derivative


def pid_rate_setpoint(att, roll_ref, pitch_ref, yaw_ref, kp_att, rate_max, m):
    """PidAttitude.rate_setpoint, pure: body rate setpoints [rad/s] towards the references."""
    e0, e1, e2 = roll_ref - att[0], pitch_ref - att[1], m.wrap_pi(yaw_ref - att[2])
    d_roll, d_pitch, d_yaw = kp_att[0] * e0, kp_att[1] * e1, kp_att[2] * e2
    sr, cr = m.sin(att[0]), m.cos(att[0])
    sp, cp = m.sin(att[1]), m.cos(att[1])
    return (m.clip(d_roll - sp * d_yaw, -rate_max[0], rate_max[0]),
            m.clip(cr * d_pitch + sr * cp * d_yaw, -rate_max[1], rate_max[1]),
            m.clip(-sr * d_pitch + cr * cp * d_yaw, -rate_max[2], rate_max[2]))


def pid_rate_command(state, rate_sp, rate, gains, d_alpha, dt_s):
    """PidAttitude.rate_command, pure. state: (integral, rate before, rate derivative
    estimate, saturation excess) per axis; gains: per axis (kp, ki, kd). Returns (angular
    acceleration demand, (integral, rate, rate derivative estimate))."""
    integral, rate_prev, rate_accel, excess = state
    u0, i0, d0 = _pid_rate_axis(rate_sp[0], rate[0], rate_prev[0], rate_accel[0], integral[0], excess[0], gains[0],
                                d_alpha, dt_s)
    u1, i1, d1 = _pid_rate_axis(rate_sp[1], rate[1], rate_prev[1], rate_accel[1], integral[1], excess[1], gains[1],
                                d_alpha, dt_s)
    u2, i2, d2 = _pid_rate_axis(rate_sp[2], rate[2], rate_prev[2], rate_accel[2], integral[2], excess[2], gains[2],
                                d_alpha, dt_s)
    return (u0, u1, u2), ((i0, i1, i2), (rate[0], rate[1], rate[2]), (d0, d1, d2))


def _pid_rate_axis(rate_sp, rate, rate_prev, rate_accel, integral, excess, gains, d_alpha, dt_s):
    kp, ki, kd = gains
    rate_accel = rate_accel + d_alpha * ((rate - rate_prev) / dt_s - rate_accel)
    u, integral = laws.pid_command(integral, rate_sp - rate, -rate_accel, kp, ki, kd, dt_s, excess, 1.0 / kp)
    return u, integral, rate_accel


class PidAttitude:
    """PX4's attitude P (to a rate setpoint) and rate PID (to angular acceleration)."""
    m = ops

    def __init__(self, gains, dt_s, rate_max_rad_s, d_cutoff_hz=PID_ATTITUDE_D_CUTOFF_HZ):
        """rate_max_rad_s: one limit for every axis, or (roll, pitch, yaw)."""
        self.gains = [gains[a] for a in ATTITUDE_AXES]
        self.dt_s = dt_s
        self.rate_max = tuple(rate_max_rad_s) if isinstance(rate_max_rad_s, (tuple, list)) else (rate_max_rad_s,) * 3
        self.d_alpha = lowpass_alpha(d_cutoff_hz, dt_s, ops)
        self.kp_att = tuple(g["kp_att"] for g in self.gains)
        self.rate_gains = tuple((g["kp_rate"], g["ki_rate"], g["kd_rate"]) for g in self.gains)
        self.integral = self.rate_prev = self.rate_accel = self.excess = None

    def reset(self, like):
        zero = 0.0 * like
        self.integral = (zero, zero, zero)
        self.rate_prev = None
        self.rate_accel = (zero, zero, zero)
        self.excess = (zero, zero, zero)

    def command(self, att, rate, target):
        return self.rate_command(self.rate_setpoint(att, target), rate)

    def rate_setpoint(self, att, target):
        """Attitude P: Euler-angle errors -> Euler-rate setpoints -> body rates (exact
        inverse kinematics), each clipped to rate_max."""
        return pid_rate_setpoint(att, target.roll, target.pitch, target.yaw, self.kp_att, self.rate_max, self.m)

    def rate_command(self, rate_sp, rate):
        """Rate PID: body rate setpoints [rad/s] -> angular acceleration demand [rad/s^2]."""
        if self.rate_prev is None:
            self.rate_prev = tuple(rate)
        self._commanded, (self.integral, self.rate_prev, self.rate_accel) = pid_rate_command(
            (self.integral, self.rate_prev, self.rate_accel, self.excess), rate_sp, rate, self.rate_gains,
            self.d_alpha, self.dt_s)
        return self._commanded

    def applied(self, accel_applied):
        c, a = self._commanded, accel_applied
        self.excess = (c[0] - a[0], c[1] - a[1], c[2] - a[2])

    def internals(self):
        return {f"pid_{a}_rate_integral": v for a, v in zip(ATTITUDE_AXES, self.integral)}


# ----------------------------------------------------------------------------- the cascade

# PX4 clamps its loops' dt from timestamps likewise (constrain(dt, 0.002, 0.04) at 250 Hz):
# a duplicate or a late sample cannot make the observers or integrators jump. 5-100 Hz
# position rates and a few lost samples fit inside.
POSITION_DT_MIN_S, POSITION_DT_MAX_S = 0.002, 0.5


def position_interval(t_s, t_prev_s):
    """The position loop's interval [s] from two samples' timestamps: in whole microseconds,
    as PX4's clock counts (so that one interval is one value and the observers' gains formed
    for it are formed once, not again for every rounding of a difference of two times), and
    clamped. Float arithmetic only: a NaN stays NaN, it does not raise."""
    dt = ((t_s - t_prev_s) * 1e6 + 0.5) // 1.0 / 1e6
    return POSITION_DT_MIN_S if dt < POSITION_DT_MIN_S else POSITION_DT_MAX_S if dt > POSITION_DT_MAX_S else dt


# a command made at t acts at t + actuation_delay_s; an attitude sample of that time (to
# rounding of the two sums) already flies it
ACTS_TOLERANCE_S = 1e-9
THRUSTS_ON_THE_WAY_MAX = 256  # far more position samples than a command is on its way for (0.25 s at 100 Hz: 25)

THRUST_SCALE_TAU_S = 2.0          # the hover-thrust refinement is slow beside the observers
THRUST_SCALE_BOUNDS = (0.5, 2.0)  # a plant from half to twice the model's thrust per unit


def refined_thrust_scale(scale, vertical_disturbance, dt_s, m):
    """CascadeController's hover-thrust refinement, pure: the scale after dt_s with this
    vertical disturbance estimate d [m/s^2]. If thrust T s (a + g)/g leaves an unmodelled
    vertical acceleration d = g (s r - 1) in hover (r: true over assumed thrust per unit),
    then s / (1 + d / g) = 1 / r makes it right, vertically and, as the whole thrust vector
    scales, horizontally. Low-passed (THRUST_SCALE_TAU_S) so that the observer sees only a
    slow change, and bounded."""
    goal = scale / m.maximum(1.0 + vertical_disturbance / laws.GRAVITY_M_S2, 0.2)
    s = scale + min(dt_s / THRUST_SCALE_TAU_S, 1.0) * (goal - scale)
    s = m.clip(s, THRUST_SCALE_BOUNDS[0], THRUST_SCALE_BOUNDS[1])
    # a non-finite estimate (a diverged batch member) leaves the scale where it was
    return m.where(m.finite(s), s, scale)


def thrust_handover_shift(accel_z, scale_before, scale):
    """The change to a vertical acceleration demand accel_z [m/s^2] that keeps its thrust
    when the thrust scale goes from scale_before to scale: (a + g) s_before / s - g - a, as
    PX4's PositionControl::updateHoverThrust keeps the thrust when its hover-thrust estimate
    changes. The position law's own disturbance estimate takes the change over (its
    hand_over), so that the refinement hands the thrust over to the scale rather than moving
    it: left to act on the same error as the law's integrator or observer, the two make a
    second integrator in the loop (a plant 30% light then swung in altitude for many
    seconds: docs/robustness.md)."""
    return (accel_z + laws.GRAVITY_M_S2) * (scale_before / scale - 1.0)


# The torque authority refined in flight, as the hover thrust is: per body axis x, y (roll,
# pitch), the angular acceleration a torque makes on the plant over what it makes on the model
# (its arms, inertia and thrust curve), so that the laws' demands are sent as the torque that
# makes them. A real 450 frame's arms (0.225 m) on the paper's L (0.63 m) with 1.3 x the
# inertia leave 0.28 of it: CISM's and LADRC's attitude loops, tuned on the model, then ring
# at about 1 Hz, and a GPS delay told 0.02-0.04 s long is enough to shake them (0.3-0.5 rad).
# Yaw is left out: its authority is the rotors' drag, which the mixer gives up first when
# the motors saturate, and the estimate would read that as a weak plant.
# compared within: above a slow disturbance torque the loop holds against, below the gyro's noise
AUTHORITY_BAND_HZ = (0.3, 4.0)
AUTHORITY_MEMORY_S = 2.0           # the comparison's memory
AUTHORITY_TAU_S = 1.5              # the scale follows the comparison slowly
# At most twice the model's torque for a demand: made up in full, that frame's loop crossed
# over where its slower motors and the link's delay left it no phase (`fly --setpoint torque`
# at 10 ms each way left the geofence, `rates` at 30 ms swung 0.2 rad); at half, its loop
# gain is 0.55 of the model's, inside the plants the gains were tuned on (docs/robustness.md)
AUTHORITY_BOUNDS = (0.5, 1.5)
# the demand's rms within the band below which the estimate holds (a calm hover tells nothing)
AUTHORITY_EXCITATION_RAD_S2 = 1.0
_AUTHORITY_LEAST_POWER = AUTHORITY_EXCITATION_RAD_S2 * AUTHORITY_EXCITATION_RAD_S2
AUTHORITY_LINEAR_SHARE = 0.5       # of the torque limit: beyond it the motors may saturate
# the sent torque fitted through motors as slow as the model's, twice and four times, the best
# fit taken: through the model's alone, a plant's motors twice as slow read 0.87 and four times
# 0.6, the gain 1.7 x where the loop had the least phase to spare
AUTHORITY_MOTOR_LAGS = (1.0, 2.0, 4.0)
AUTHORITY_FIT_BLEND = 0.05         # two lags whose fits explain within this share of each other are blended


def authority_gains(dt_s, motor_time_constant_s):
    """The refinement's filter gains for attitude samples dt_s apart and the model's motors:
    (dt, the motor lags' gains (AUTHORITY_MOTOR_LAGS), band's fast and slow low-passes,
    memory, follow)."""
    slow_hz, fast_hz = AUTHORITY_BAND_HZ
    lags = tuple(1.0 - floatmath.exp(-dt_s / (k * motor_time_constant_s)) for k in AUTHORITY_MOTOR_LAGS)
    return (dt_s, lags, lowpass_alpha(fast_hz, dt_s, floatmath), lowpass_alpha(slow_hz, dt_s, floatmath),
            dt_s / AUTHORITY_MEMORY_S, dt_s / AUTHORITY_TAU_S)


def authority_start(rate, authority):
    """refined_authority's state at a first attitude sample (or the first after a pause):
    per axis x, y (rate before, the band's four low-passes, per motor lag its fit (the band's
    demand through it, the two sums), the authority), at rest, from the authority held."""
    zero = 0.0 * authority[0]
    fit = (zero, zero, zero)
    fits = (fit, fit, fit)
    return ((rate[0], zero, zero, zero, zero, fits, authority[0]),
            (rate[1], zero, zero, zero, zero, fits, authority[1]))


def authority_of(state):
    """The authority (x, y) that refined_authority's state holds."""
    return state[0][6], state[1][6]


def refined_authority(state, rate, sent, sent_max, gains, m):
    """The state after an attitude sample with body rates `rate` [rad/s], `sent` the model's
    angular acceleration of the torque sent at the sample before (limited_torque's), sent_max
    the model's limits of it on x, y (its ang_accel_max): the measured acceleration, (rate -
    rate before) / dt, and the sent one, both band-passed (AUTHORITY_BAND_HZ: a constant
    torque the law holds against would otherwise read as no authority at all), the sent one
    through motors of each of AUTHORITY_MOTOR_LAGS, are compared over AUTHORITY_MEMORY_S by
    least squares, and the authority follows the ratio of the lag that fits best, bounded,
    where the demand moved enough to tell. Samples of a torque beyond AUTHORITY_LINEAR_SHARE
    of the limit are left out of the comparison: there the motors saturate and the plant
    makes less than its authority, and a law that chatters between its limits would read
    that as a weak plant and be given more gain. Pure, per vehicle or batch (m)."""
    return (_refined_authority_axis(state[0], rate[0], sent[0], sent_max[0], gains, m),
            _refined_authority_axis(state[1], rate[1], sent[1], sent_max[1], gains, m))


def _refined_authority_axis(s, rate, sent, sent_max, gains, m):
    rate_prev, accel_fast, accel_slow, sent_fast, sent_slow, fits, authority = s
    dt, lags, fast, slow, memory, follow = gains
    accel_fast = accel_fast + fast * ((rate - rate_prev) / dt - accel_fast)
    accel_slow = accel_slow + slow * (accel_fast - accel_slow)
    sent_fast = sent_fast + fast * (sent - sent_fast)
    sent_slow = sent_slow + slow * (sent_fast - sent_slow)
    # the band-pass and the motors are linear: the band's demand is lagged, not each lag's band
    accel_band, sent_band = accel_fast - accel_slow, sent_fast - sent_slow
    # booleans as 0 and 1 (floats, arrays and numba alike): fewer calls on the attitude rate
    linear = abs(sent) < AUTHORITY_LINEAR_SHARE * sent_max
    taken = memory * linear  # 0: a torque beyond the linear share is left out of the comparison
    fits = (_lag_fit(fits[0], lags[0], sent_band, accel_band, taken),
            _lag_fit(fits[1], lags[1], sent_band, accel_band, taken),
            _lag_fit(fits[2], lags[2], sent_band, accel_band, taken))
    # the lag whose demand explains most of the measured acceleration (cross^2 / power: the
    # least-squares fit's share, whatever the lagged demand's scale), and its sums; two that
    # explain within AUTHORITY_FIT_BLEND of each other blended, so that the choice is
    # continuous (a rounding cannot pick another lag: the compiled and numpy paths agree)
    _, cross, power = fits[0]
    for _, cross_k, power_k in fits[1:]:
        share_k, share = cross_k * abs(cross_k) * power, cross * abs(cross) * power_k  # both times power * power_k
        toward = m.clip(0.5 + (share_k - share) / (AUTHORITY_FIT_BLEND * (abs(share_k) + abs(share)) + 1e-30), 0.0, 1.0)
        cross, power = cross + toward * (cross_k - cross), power + toward * (power_k - power)
    # the excitation is the demand's through the model's motors (a slower lag's is smaller);
    # the floor on the power only keeps a division by nothing finite where nothing tells
    told = linear & (fits[0][2] > _AUTHORITY_LEAST_POWER)
    ratio = m.clip(cross / m.maximum(power, 1e-6 * _AUTHORITY_LEAST_POWER), AUTHORITY_BOUNDS[0], AUTHORITY_BOUNDS[1])
    # where the excitation tells, towards the ratio; at a torque near the limit, back towards
    # the model's: a loop chattering between its limits is given no more gain
    authority = authority + follow * (told * (ratio - authority) + (1 - linear) * (1.0 - authority))
    return rate, accel_fast, accel_slow, sent_fast, sent_slow, fits, authority


def _lag_fit(fit, lag, sent_band, accel_band, taken):
    """One motor lag's fit: the band's demand through it, and the least-squares sums of the
    measured acceleration on it (taken: the sample's weight)."""
    lagged, cross, power = fit
    lagged = lagged + lag * (sent_band - lagged)
    return lagged, cross + taken * (accel_band * lagged - cross), power + taken * (lagged * lagged - power)


def ladrc_hand_over(z, b0_z, shift):
    """LadrcPosition's observers after a thrust_handover_shift: the vertical one's disturbance
    estimate takes the shift over (the law cancels z3, so its demand moves by the shift)."""
    z1, z2, z3 = z[2]
    return (z[0], z[1], (z1, z2, z3 - b0_z * shift))


def pid_hand_over(integral_z, ki, shift, m):
    """PidPosition's vertical integral after a thrust_handover_shift, taken over as PX4's
    updateHoverThrust does (ki 0: no integrator, nothing to take it)."""
    has_i = ki != 0.0
    return integral_z + m.where(has_i, shift / m.where(has_i, ki, 1.0), 0.0)


def across_thrust(f, att, m):
    """The specific force f [m/s^2] (FLU body) across the thrust axis, turned into the world,
    horizontally: (R(att) (f_x, f_y, 0))_xy, and 0 vertically (observe_specific_force)."""
    # Along body z the specific force is the thrust, known only as well as the mass, the
    # thrust gain and the motors' lag are: the thrust-scale refinement follows those. Its
    # residual here shook the altitude loop where the delay was told too long, and, tilted
    # into the horizontal, fed the tilt back on a plant lighter than its model
    # (docs/robustness.md): only what the body's x and y feel is kept, and not vertically.
    dx, dy, _ = laws.body_to_world(att[0], att[1], att[2], f[0], f[1], 0.0 * f[2], m)
    return (dx, dy, 0.0 * dx)


def finite_or_zero(d, m):
    """d per axis, 0 where it is not finite."""
    return m.where(m.finite(d[0]), d[0], 0.0), m.where(m.finite(d[1]), d[1], 0.0), m.where(m.finite(d[2]), d[2], 0.0)


def lowpassed(prev, d, alpha, m):
    """One step of a first-order low-pass per axis from prev towards d with gain alpha; a
    non-finite sample leaves its axis where it was."""
    return (m.where(m.finite(d[0]), prev[0] + alpha * (d[0] - prev[0]), prev[0]),
            m.where(m.finite(d[1]), prev[1] + alpha * (d[1] - prev[1]), prev[1]),
            m.where(m.finite(d[2]), prev[2] + alpha * (d[2] - prev[2]), prev[2]))


def thrust_along(att, thrust_n, mass_kg, m):
    """The acceleration [m/s^2] ENU that thrust_n makes along the body z axis of attitude
    att on mass_kg (gravity included): what observe_attitude records as applied."""
    bx, by, bz = laws.thrust_direction(att[0], att[1], att[2], m)
    a = thrust_n / mass_kg
    return (a * bx, a * by, a * bz - laws.GRAVITY_M_S2)


class CascadeController:
    """Position law -> exact thrust/attitude conversion -> attitude law -> torque.

    The position loop runs on each sample's own time t_s [s]: its interval comes from the
    timestamps (clamped), the measurement is taken as made measurement_delay_s earlier, and
    the laws' estimates are predicted to when the command acts (t_s + actuation_delay_s)
    with the applied accelerations
    (offboard.prediction): the position loop's commands, replaced from each attitude
    sample's time on by what the measured attitude makes of the commanded thrust
    (attitude_aided). The hover thrust is refined in flight (adapt_thrust): the thrust per
    unit of the model's, scaled so that the vertical disturbance estimate goes to zero, so
    that a plant heavier or lighter than the model, or a thrust curve off its model, ends up
    with the right thrust gain; thrust_handover: each change of the scale is taken over by
    that estimate, the thrust kept (thrust_handover_shift), as PX4 hands its hover thrust to
    its integrator. drag_known: the position laws are told of the drag that the
    vehicle file states (ModelKnowledge.drag_per_mass) and cancel it; the rest is their
    disturbance.
    """

    def __init__(self, cfg, vehicle, position_dt_s, attitude_dt_s, measurement_delay_s=0.0, attitude_aided=True,
                 velocity_aided=False, attitude_loop="controller", drag_known=False, accel_aided=False,
                 accel_cutoff_hz=ACCEL_CUTOFF_HZ, thrust_handover=True):
        """attitude_loop: who flies the position loop's attitude target: "controller", the
        controller's own attitude law (as `fly --setpoint torque` does), or "autopilot", its
        autopilot's attitude P and rate PID at the vehicle's parameters
        (VehicleConfig.autopilot_attitude_gains, as `fly --setpoint attitude` has PX4 do)."""
        self.name = cfg.name
        self.cfg = cfg
        self.model = ModelKnowledge(vehicle, drag_known)
        lim = cfg.limits
        self.tilt_max_rad = lim.tilt_max_rad
        self.tan_tilt_max = ops.tan(lim.tilt_max_rad)
        # never more than the model can give while it holds its weight: beyond that the mixer
        # trades collective thrust for roll and pitch (a law tuned for a stronger frame
        # chattering at full authority leaves a weaker one no thrust to climb with)
        self.ang_accel_max = tuple(min(limit, authority) for limit, authority in
                                   zip(lim.ang_accel_max_rad_s2, vehicle.hover_ang_accel_max_rad_s2))
        self.position_dt_s = position_dt_s  # the interval assumed before the first two samples
        self.measurement_delay_s = measurement_delay_s
        # from a sample's timestamp to when the command it makes acts (autopilot clock): the
        # link's round trip, measured in flight by `fly` (TIMESYNC); 0 in one process
        self.actuation_delay_s = 0.0
        self.attitude_aided = attitude_aided
        self.accel_aided = accel_aided
        self.accel_cutoff_hz = accel_cutoff_hz
        self.adapt_thrust = True            # fly turns it off on the ground (the ground is no disturbance)
        self.thrust_handover = thrust_handover  # the law's estimate takes each change of the scale over
        ff = cfg.reference_feedforward
        drag = self.model.drag_per_mass
        self.position = (PidPosition(cfg.position, ff, lim.speed_max_m_s, drag_per_mass=drag) if cfg.name == "pid"
                         else LadrcPosition(cfg.position, ff, velocity_aided, drag))
        if attitude_loop == "autopilot":
            gains, rate_max = vehicle.autopilot_attitude_gains()
            self.attitude = PidAttitude(gains, attitude_dt_s, rate_max)
            # PX4's rate loop saturates at one normalized unit of torque per axis
            self.ang_accel_max = vehicle.ang_accel_per_torque_unit_rad_s2
        elif attitude_loop != "controller":
            raise ValueError(f"attitude_loop {attitude_loop!r}: controller or autopilot")
        elif cfg.attitude is None:
            self.attitude = None  # no attitude gains (pid): the position loop alone, an autopilot flies its own
        elif cfg.name == "pid":
            self.attitude = PidAttitude(cfg.attitude, attitude_dt_s, lim.rate_max_rad_s)
        elif cfg.name == "ladrc-cism":
            self.attitude = CismAttitude(cfg.attitude, attitude_dt_s)
        else:
            self.attitude = LadrcAttitude(cfg.attitude, attitude_dt_s)
        # the torque authority refined (refined_authority) for the controller's own attitude law,
        # not for the autopilot's (PX4 refines none); fly turns it off on the ground, as the thrust's
        self.adapt_authority = attitude_loop == "controller" and self.attitude is not None
        self.authority_gains = authority_gains(attitude_dt_s, vehicle.motor_time_constant_s)
        self.target = None
        self.m = ops  # until reset picks for the values it is given

    def reset(self, pos, vel, att):
        """Bumpless start in hover at the current state (observers at the first measurement)."""
        loops = [loop for loop in (self.cfg.position, self.cfg.attitude) if loop is not None]
        gains = [v for loop in loops for g in loop.values() for v in g.values()]
        self.m = self.position.m = ops.math_for([*pos, *vel, *att, *gains])
        zero = 0.0 * pos[0]
        self.position.reset(pos, vel, (zero, zero, zero))
        if self.attitude is not None:
            self.attitude.m = self.m
            self.attitude.reset(pos[0])
        self.thrust_scale = 1.0 + zero
        self.target = AttitudeTarget(att[0], att[1], att[2], self.model.mass_kg * laws.GRAVITY_M_S2 + zero)
        self._position_target = AttitudeTarget(att[0], att[1], att[2], self.target.thrust_n)
        self.accel_demand = (zero, zero, zero)  # the position law's last output [m/s^2]
        self.history = None                     # started at the first position sample
        # thrusts commanded and the time each acts from (t_s + actuation_delay_s), oldest
        # first, until an attitude sample reaches that time; the thrust that acts until then
        # (bounded: without attitude samples the oldest go, which a newer one supersedes)
        self._thrusts_on_the_way = deque(maxlen=THRUSTS_ON_THE_WAY_MAX)
        self._thrust_acting_n = self.target.thrust_n
        self.disturbance_history = None         # accel_aided: started at the first accelerometer sample after it
        self.t_s = None
        self.authority = (1.0 + zero, 1.0 + zero)  # on body x, y: the plant's over the model's (refined_authority)
        self.authority_state = None                # started at the first attitude sample it refines on
        self._sent = (zero, zero, zero)            # the model's acceleration of the last torque (limited_torque)

    def update_position(self, pos, vel, ref, t_s=None):
        """One position-loop sample of time t_s [s] (the autopilot's clock; None: one nominal
        interval after the last)."""
        m = self.model
        mm = self.m
        delay = self.measurement_delay_s
        if self.t_s is None:
            t_prev = (0.0 if t_s is None else t_s) - self.position_dt_s
            self.history = AccelerationHistory(t_prev - delay, self.accel_demand)
        else:
            t_prev = self.t_s
        if t_s is None:
            t_s = t_prev + self.position_dt_s
        dt = position_interval(t_s, t_prev)
        self.t_s = t_s
        tau = t_s - delay  # when this sample was measured
        t_acts = t_s + self.actuation_delay_s  # when the command made now reaches the vehicle
        horizon = t_acts - tau
        hist = self.history
        if horizon:
            delayed, now = hist.increments_on(tau - dt, tau, t_acts)
        else:
            delayed, now = hist.increments(tau - dt, tau), None
        change = None
        if horizon and self.disturbance_history is not None:
            change = self.disturbance_history.change(tau, t_acts)
        ax, ay, az = self.accel_demand = self.position.command(pos, vel, ref, dt, delayed, horizon, now, change)
        if self.adapt_thrust:  # see refined_thrust_scale
            before = self.thrust_scale
            self.thrust_scale = refined_thrust_scale(before, self.position.vertical_disturbance(), dt, mm)
            if self.thrust_handover:
                shift = thrust_handover_shift(az, before, self.thrust_scale)
                az = az + shift
                self.accel_demand = (ax, ay, az)
                self.position.hand_over(shift)
        mass = m.mass_kg * self.thrust_scale
        roll, pitch, thrust_n, axa, aya, aza = laws.thrust_attitude_from_acceleration(
            ax, ay, az, ref.yaw, mass, m.thrust_min_n, m.thrust_max_n, self.tilt_max_rad, self.tan_tilt_max, mm)
        applied = (axa, aya, aza)
        self.position.applied(applied)
        hist.record(t_acts, applied)
        if self.attitude_aided:
            self._thrusts_on_the_way.append((t_acts, thrust_n))
        t = self._position_target  # one object, refilled: this runs on every position sample
        t.roll, t.pitch, t.yaw, t.thrust_n = roll, pitch, ref.yaw, thrust_n
        self.target = t
        return t

    def observe_specific_force(self, f, att, t_s):
        """An accelerometer sample of time t_s (accel_aided): f the specific force [m/s^2],
        FLU body axes, att the attitude measured with it. Its part across the thrust axis,
        turned into the world, horizontally, d = (R(att) (f_x, f_y, 0))_xy (m/s^2: wind,
        drag), is low-passed (accel_cutoff_hz: the sensor's noise stays out) and kept, so
        that the position loop's prediction from a late measurement to now moves its
        disturbance estimate, and the state, by how d changed meanwhile. A sample with a
        non-finite value leaves the filter where it was."""
        if not self.accel_aided or self.history is None:
            return
        mm = self.m
        d = across_thrust(f, att, mm)
        hist = self.disturbance_history
        if hist is None:
            self.disturbance_history = AccelerationHistory(t_s, finite_or_zero(d, mm))
            return
        dt = t_s - hist.times[-1]  # the low-pass's state is the history's last record
        if not dt > 0.0:  # a duplicate or an older sample
            return
        hist.record(t_s, lowpassed(hist.acc[-1], d, lowpass_alpha(self.accel_cutoff_hz, dt, floatmath), mm))

    def observe_attitude(self, att, t_s):
        """An attitude sample of time t_s: from then on the applied acceleration is what the
        thrust acting then makes along the measured body z axis (the position loop's own
        command stands until then). Over a link the thrust acting is the last one commanded
        at least actuation_delay_s before t_s: a newer one is still on its way, and crediting
        it early fed each thrust change back 2 x the link's delay too soon (with a 5 Hz GPS
        and a 20 ms link the thrust then swung between its limits at every sample)."""
        if self.history is None or not self.attitude_aided:
            return
        on_the_way = self._thrusts_on_the_way
        while on_the_way and on_the_way[0][0] <= t_s + ACTS_TOLERANCE_S:
            self._thrust_acting_n = on_the_way.popleft()[1]
        self.history.record(t_s, thrust_along(att, self._thrust_acting_n, self.model.mass_kg * self.thrust_scale,
                                              self.m))

    def update_attitude(self, att, rate, t_s=None):
        """Attitude loop towards the last target (from update_position or set_target); t_s:
        the sample's time, for the position loop's history (attitude_aided)."""
        if t_s is not None:
            self.observe_attitude(att, t_s)
        if self.adapt_authority:
            self._refine_authority(rate)
        else:  # started afresh when it resumes (its rate before would be old), from the authority held
            self.authority_state = None
        return self._torque(self.attitude.command(att, rate, self.target))

    def _refine_authority(self, rate):
        state = self.authority_state
        if state is None:
            self.authority_state = authority_start(rate, self.authority)
            return
        state = self.authority_state = refined_authority(state, rate, self._sent, self.ang_accel_max,
                                                         self.authority_gains, self.m)
        self.authority = authority_of(state)

    def set_target(self, target):
        """An attitude target from outside (an offboard attitude setpoint)."""
        self.target = target

    def update_rates(self, rate_sp, rate):
        """Rate loop only (laws with a rate stage: pid), towards body rate setpoints."""
        return self._torque(self.attitude.rate_command(rate_sp, rate))

    def _torque(self, accel):
        limited, self._sent, torque = limited_torque(accel, self.ang_accel_max, self.model.inertia_kg_m2,
                                                     self.authority, self.m)
        self.attitude.applied(limited)
        return torque

    def internals(self):
        out = self.position.internals()
        out.update(self.attitude.internals() if self.attitude is not None else {})
        out["thrust_scale"] = self.thrust_scale
        out["authority_roll"], out["authority_pitch"] = self.authority
        return out


def limited_torque(accel, ang_accel_max, inertia_kg_m2, authority, m):
    """An angular acceleration demand [rad/s^2] within what the torque limit makes on the
    plant (+-ang_accel_max per axis, times the authority refined on x and y), and the torque
    [N m] that makes it there: (limited, sent, torque), sent the acceleration that torque
    makes on the model (refined_authority compares it with the measured one)."""
    ax, ay, az = accel
    lx, ly, lz = ang_accel_max
    bx, by = authority
    limited = (m.clip(ax, -bx * lx, bx * lx), m.clip(ay, -by * ly, by * ly), m.clip(az, -lz, lz))
    sent = (limited[0] / bx, limited[1] / by, limited[2])
    ix, iy, iz = inertia_kg_m2
    return limited, sent, (ix * sent[0], iy * sent[1], iz * sent[2])


def make_controller(cfg, vehicle, position_dt_s, attitude_dt_s, measurement_delay_s=0.0, attitude_aided=True,
                    velocity_aided=False, attitude_loop="controller", drag_known=False, accel_aided=False,
                    accel_cutoff_hz=ACCEL_CUTOFF_HZ, thrust_handover=True):
    return CascadeController(cfg, vehicle, position_dt_s, attitude_dt_s, measurement_delay_s, attitude_aided,
                             velocity_aided, attitude_loop, drag_known, accel_aided, accel_cutoff_hz, thrust_handover)


def controller_for(cfg, scenario, position_dt_s, attitude_dt_s, attitude_loop="controller"):
    """make_controller for a scenario's vehicle, told what its estimator section says."""
    e = scenario.estimator
    return make_controller(cfg, scenario.vehicle, position_dt_s, attitude_dt_s, e.position_delay_s,
                           velocity_aided=e.velocity_aided, attitude_loop=attitude_loop, drag_known=e.drag_known,
                           accel_aided=e.accel_aided, accel_cutoff_hz=e.accel_cutoff_hz,
                           thrust_handover=e.thrust_handover)
