"""The control laws, pure: measurements, references and a time step in, commands out.

No I/O, no clocks, no MAVLink. Every value may be a float (one vehicle) or a numpy array
of shape (N,) (a batch); see ``offboard.ops``. Equation numbers refer to the paper,
"Disturbance Rejection Trajectory Tracking Control for an Unmanned Quadrotor Based on
Hybrid Controllers"; errata are marked where the code differs from the print.

Frames: ENU world (z up), FLU body, ZYX Euler angles (the paper's model). Positive pitch
tilts thrust towards +x, positive roll towards -y at zero yaw.
"""
from typing import NamedTuple

from offboard import ops

GRAVITY_M_S2 = 9.80665


# --------------------------------------------------------------------------------------
# LESO + LADRC, eqs. (8)-(22)
# --------------------------------------------------------------------------------------

class LesoCoefficients(NamedTuple):
    """Discrete LESO for one channel, eq. (13) with bandwidth gains eqs. (14)-(16)
    (leso_coefficients forms them; a named tuple, which numba takes as it is).

    The continuous observer (s + w_o)^3 is discretised as a *current* estimator on the
    exact zero-order-hold model of the integrator chain (Miklosovic, Radke, Gao, "Discrete
    implementation and generalization of the extended state observer", ACC 2006): the
    observer poles sit at z = exp(-w_o T), so it is stable for every w_o T. Forward Euler
    puts them at 1 - w_o T (diverging past w_o T = 2), and a forward-Euler current
    estimator of this correct-then-predict form already diverges past w_o T = 0.54.
    """
    dt_s: float
    b0: float
    l1: float
    l2: float
    l3: float
    half_dt2: float


def leso_coefficients(omega_o_rad_s, b0, dt_s):
    """LesoCoefficients for bandwidth omega_o, input gain b0 and step dt_s (floats or arrays)."""
    l1, l2, l3 = leso_gains(omega_o_rad_s, dt_s)
    return LesoCoefficients(dt_s, b0, l1, l2, l3, 0.5 * dt_s * dt_s)


def leso_initial_state(y, y_dot, u_applied, b0):
    """Start the observer at the first measurement in equilibrium (bumpless, no jump).

    z3 = -b0 u makes z2' = z3 + b0 u = 0, so the first command equals the one applied.
    """
    return (y, y_dot, -b0 * u_applied)


def leso_correct(z, y, c):
    """Measurement update with the new sample y: z_k = z_k^- + L (y_k - z1_k^-)."""
    z1, z2, z3 = z
    err = y - z1
    return (z1 + c.l1 * err, z2 + c.l2 * err, z3 + c.l3 * err)


def leso_predict(z, u_applied, c):
    """Time update over one sample with the command actually applied (after saturation),
    held constant (ZOH): eq. (10) integrated exactly with z3 constant over the step."""
    z1, z2, z3 = z
    acc = z3 + c.b0 * u_applied
    return (z1 + c.dt_s * z2 + c.half_dt2 * acc, z2 + c.dt_s * acc, z3)


def leso_gains(omega_o_rad_s, dt_s, m=ops):
    """The gains (l1, l2, l3) of the observer above for sample interval dt_s, formed per
    interval where it changes (a position loop on the measurements' own timestamps)."""
    beta = m.exp(-omega_o_rad_s * dt_s)
    one_minus = 1.0 - beta
    return 1.0 - beta * beta * beta, 1.5 * one_minus * one_minus * (1.0 + beta) / dt_s, \
        one_minus * one_minus * one_minus / (dt_s * dt_s)


def leso_correct_with(z, y, gains):
    """leso_correct with gains from leso_gains."""
    z1, z2, z3 = z
    l1, l2, l3 = gains
    err = y - z1
    return (z1 + l1 * err, z2 + l2 * err, z3 + l3 * err)


def leso_velocity_aided_gains(omega_o_rad_s, dt_s, m=ops):
    """Gains (l1, l2, l3) of the observer above when the velocity is measured too (a GPS
    velocity, or an estimator's): the position error corrects z1 alone (l1), the velocity
    error corrects z2 and z3 (l2, l3). The error dynamics are then triangular, with all three
    poles at z = exp(-w_o T) as in leso_gains; z2 and z3 no longer come from differencing the
    position noise twice."""
    beta = m.exp(-omega_o_rad_s * dt_s)
    one_minus = 1.0 - beta
    return one_minus, 1.0 - beta * beta, one_minus * one_minus / dt_s


def leso_correct_velocity_aided(z, y, y_dot, gains):
    """Measurement update with position y and velocity y_dot (gains from
    leso_velocity_aided_gains)."""
    z1, z2, z3 = z
    l1, l2, l3 = gains
    err_v = y_dot - z2
    return (z1 + l1 * (y - z1), z2 + l2 * err_v, z3 + l3 * err_v)


def leso_advance(z, h_s, dv, dp, b0, known=0.0):
    """Time update over h_s for any applied command u(t) over the span, given by its
    increments (dv, dp) as offboard.prediction gives them (v and p of a double integrator
    driven by u alone, from rest): eq. (10) integrated exactly with z3 held,
    z1' = z2, z2' = z3 + f + b0 u. f, `known`: the model's own acceleration (drag_acceleration
    at the span's start, held), so that z3 estimates only what the model leaves out (a
    model-assisted ESO); 0, eq. (10)."""
    z1, z2, z3 = z
    total = z3 + known
    return (z1 + h_s * z2 + 0.5 * h_s * h_s * total + b0 * dp, z2 + h_s * total + b0 * dv, z3)


def ladrc_command(z, ref, ref_dot, ref_ddot, omega_c_rad_s, b0, known=0.0):
    """LADRC control law, eqs. (17), (20), (22).

    u0 = w_c^2 (r - z1) + 2 w_c (r' - z2) + r''; the paper's eq. (20) is the case
    r' = r'' = 0 (pass zeros for no reference feedforward). u = (u0 - z3 - f) / b0, f the
    model's own acceleration that the observer was told of (leso_advance's `known`; 0 in
    the paper).
    """
    z1, z2, z3 = z
    u0 = omega_c_rad_s * omega_c_rad_s * (ref - z1) + 2.0 * omega_c_rad_s * (ref_dot - z2) + ref_ddot
    return (u0 - z3 - known) / b0


def drag_acceleration(v, linear_per_mass, quadratic_per_mass):
    """The model's drag on one world axis [m/s^2] at ground velocity v [m/s], as eq. (2)
    (with SIH's linear term) has it in still air: -(c_v + k |v|) v / m. What wind adds is
    left to the observers and integrators."""
    return -(linear_per_mass + quadratic_per_mass * abs(v)) * v


# --------------------------------------------------------------------------------------
# CISM, conditional-integrator sliding mode, eqs. (30)-(33), (40)-(44)
# --------------------------------------------------------------------------------------

class CismCoefficients(NamedTuple):
    """One axis's CISM gains and the products cism_command uses (cism_coefficients forms
    them). A named tuple: numba takes it as it is (offboard.compiled)."""
    k0: float
    k1: float
    k: float
    mu: float
    decay: float
    gain: float
    k0_sq: float
    inv_mu: float
    sat_gain: float
    sigma_gain: float


def cism_coefficients(k0, k1, k, mu, dt_s):
    """CismCoefficients for gains k0, k1, k, mu and step dt_s (floats or arrays (N,))."""
    # eq. (31)/(42), sigma' = -k0 sigma + mu tanh(s/mu), integrated exactly over the step
    # with tanh(s/mu) held: stable for any k0 T
    decay = ops.exp(-k0 * dt_s)
    gain = (1.0 - decay) / k0
    # products of gains, formed once (cism_command runs at the attitude rate);
    # k0 mu tanh(s/mu) + k tanh(s/mu), eqs. (44) and (33)
    return CismCoefficients(k0, k1, k, mu, decay, gain, k0 * k0, 1.0 / mu, k0 * mu + k, gain * mu)


CISM_RHO = 1.5  # eq. (39)'s margin rho, the paper's value


def cism_switching_gain(disturbance_bound, rho=CISM_RHO):
    """Eq. (39): the least switching gain k = rho + max|Delta| for a lumped disturbance
    |Delta| <= disturbance_bound [rad/s^2] (the angular acceleration the model leaves out).
    Then V = s^2/2 has V' = s (Delta - k tanh(s/mu)) (eqs. 34-37), and where |s| is well
    outside the layer (tanh -> +-1) V' <= (|Delta| - k) |s| <= -rho |s| (eq. 38): s reaches
    the layer in a finite time; at rest inside it, s = mu atanh(Delta / k) (eq. 34)."""
    return rho + disturbance_bound


def cism_command(sigma, err, err_dot, ref_ddot, c, m=ops):
    """One CISM step for one axis: returns (angular acceleration demand, sigma_next, s).

    err = angle - angle_ref (eq. 40). s = k0 sigma + k1 e + e' (eq. 30). Erratum: eq. (41)
    prints k1 e' + e'' where eq. (30) and the derivation (43)-(44) need k1 e + e'.
    Demand, eq. (44) divided by the inertia: r'' + k0^2 sigma - k0 mu tanh(s/mu) - k1 e' + v,
    v = -k tanh(s/mu) (eq. 33). This gives s' = -k tanh(s/mu) on the model (eq. 34).
    m: the math functions (offboard.ops, or the namespace a controller picked once).
    """
    # unpacked, not read by name: CPython 3.11 looks a named tuple's fields up unspecialized
    k0, k1, _, _, decay, _, k0_sq, inv_mu, sat_gain, sigma_gain = c
    s = k0 * sigma + k1 * err + err_dot
    sat = m.tanh(s * inv_mu)
    accel = ref_ddot + k0_sq * sigma - sat_gain * sat - k1 * err_dot
    sigma_next = decay * sigma + sigma_gain * sat
    return accel, sigma_next, s


# --------------------------------------------------------------------------------------
# PID, as PX4's multicopter cascade does it
# --------------------------------------------------------------------------------------

def pid_command(integral, err, err_dot, kp, ki, kd, dt_s, saturation_excess, anti_windup_gain):
    """One PID step with tracking anti-windup (Rundqwist 1990, as PX4's PositionControl).

    saturation_excess = command - command applied, from the previous step: while the output
    saturates, the integrator is driven so as to unsaturate it. Returns (command, integral).
    """
    integral = integral + (err - anti_windup_gain * saturation_excess) * dt_s
    return kp * err + ki * integral + kd * err_dot, integral


# --------------------------------------------------------------------------------------
# Desired acceleration and yaw -> collective thrust and roll/pitch references
# --------------------------------------------------------------------------------------

def thrust_attitude_from_acceleration(ax, ay, az, yaw, mass_kg, thrust_min_n, thrust_max_n, tilt_max_rad,
                                      tan_tilt_max=None, m=ops):
    """Exact inversion of m p'' = R T e3 - m g e3 (eq. 2), not the small-angle eq. (7).

    Limits as PX4 prioritises them: the vertical thrust component is kept within
    [thrust_min, thrust_max] first, then the horizontal component is shortened to respect
    the tilt limit and the total thrust limit. Returns (roll, pitch, thrust_n, ax_applied,
    ay_applied, az_applied): the last three are what the limited thrust vector produces,
    for the observers (feed them the command actually applied). tan_tilt_max: tan of the
    limit, if the caller keeps it (it is constant in flight). m: the math functions.
    """
    fx = mass_kg * ax
    fy = mass_kg * ay
    fz = m.clip(mass_kg * (az + GRAVITY_M_S2), thrust_min_n, thrust_max_n)
    f_xy2 = fx * fx + fy * fy
    tan_tilt = m.tan(tilt_max_rad) if tan_tilt_max is None else tan_tilt_max
    # fz <= thrust_max after the clip, so the square root's argument is never negative
    f_xy_max = m.minimum(fz * tan_tilt, m.sqrt(thrust_max_n * thrust_max_n - fz * fz))
    scale = m.minimum(1.0, f_xy_max / m.maximum(m.sqrt(f_xy2), 1e-9))
    fx = fx * scale
    fy = fy * scale
    thrust_n = m.sqrt(f_xy2 * (scale * scale) + fz * fz)
    roll, pitch = roll_pitch_from_thrust_direction(fx, fy, fz, yaw, m)
    inv_m = 1.0 / mass_kg
    return roll, pitch, thrust_n, fx * inv_m, fy * inv_m, fz * inv_m - GRAVITY_M_S2


def roll_pitch_from_thrust_direction(fx, fy, fz, yaw, m=ops):
    """Roll and pitch (ZYX) that point body z along (fx, fy, fz) at the given yaw.

    Body z in the world is R e3 = Rz(yaw) (c_roll s_pitch, -s_roll, c_roll c_pitch) (eq. 3's
    third column, eq. 3 being body-to-earth despite its label). Undo the yaw, then read the
    two angles off.
    """
    cy = m.cos(yaw)
    sy = m.sin(yaw)
    bx = cy * fx + sy * fy
    by = -sy * fx + cy * fy
    roll = m.atan2(-by, m.sqrt(bx * bx + fz * fz))
    pitch = m.atan2(bx, fz)
    return roll, pitch


def thrust_direction(roll, pitch, yaw, m=ops):
    """Unit body z axis in the world, the third column of eq. (3). m: the math functions."""
    cr, sr = m.cos(roll), m.sin(roll)
    cp, sp = m.cos(pitch), m.sin(pitch)
    cy, sy = m.cos(yaw), m.sin(yaw)
    return (cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp)


def body_to_world(roll, pitch, yaw, x, y, z, m=ops):
    """A FLU body vector in the ENU world: R(roll, pitch, yaw) (x, y, z), R = Rz Ry Rx of
    eq. (3) (thrust_direction is its third column). m: the math functions."""
    cr, sr = m.cos(roll), m.sin(roll)
    cp, sp = m.cos(pitch), m.sin(pitch)
    cy, sy = m.cos(yaw), m.sin(yaw)
    # the body vector turned by roll, then by pitch (x', z'), then by yaw
    y1 = cr * y - sr * z
    z1 = sr * y + cr * z
    x2 = cp * x + sp * z1
    return (cy * x2 - sy * y1, sy * x2 + cy * y1, -sp * x + cp * z1)


def attitude_trig(roll, pitch, m=ops):
    """(sin roll, cos roll, sin pitch, cos pitch): what the Euler kinematics below need, made
    once per attitude sample by the laws that use more than one of them."""
    return m.sin(roll), m.cos(roll), m.sin(pitch), m.cos(pitch)


def euler_rates_from_body_rates(roll, pitch, p, q, r, m=ops):
    """ZYX Euler angle rates from FLU body rates (exact kinematics; pitch away from +-90 deg)."""
    return euler_rates_at(attitude_trig(roll, pitch, m), p, q, r)


def euler_rates_at(trig, p, q, r):
    """euler_rates_from_body_rates at an attitude_trig."""
    sr, cr, sp, cp = trig
    yaw_rate = (sr * q + cr * r) / cp
    return (p + yaw_rate * sp, cr * q - sr * r, yaw_rate)


def body_acceleration_tilt_first(trig, euler_accel):
    """The FLU body angular acceleration for an Euler-angle law's demand (roll'', pitch'',
    yaw''), tilt first as PX4's attitude loop is: the roll and pitch demands act on the
    body's x and y axes, and the yaw demand, an acceleration about the world's vertical, on
    the body axes that vertical is, (-sin(pitch), sin(roll) cos(pitch), cos(roll) cos(pitch)).
    At level it is the demand itself. Taken as the body's own, a yaw demand 60 deg from level
    turned the vehicle about its tilted z axis and tumbled it (the paper's attitude steps on
    a real 450 frame's 0.225 m arms). The exact inverse kinematics would also send the pitch
    demand into the body's yaw, sin(roll) of it, whose authority is a tenth of pitch's: it
    sat on the yaw limit and broke the nominal-tuned CISM on 3 of 15 held-out draws. trig:
    the attitude's attitude_trig."""
    sr, cr, sp, cp = trig
    a_roll, a_pitch, a_yaw = euler_accel
    return (a_roll - sp * a_yaw, a_pitch + sr * cp * a_yaw, cr * cp * a_yaw)


def euler_acceleration_tilt_first(trig, body_accel, m=ops):
    """body_acceleration_tilt_first's inverse: the Euler-angle law's demand that gives this
    body acceleration (an observer is told what was applied, after the limits). Where the
    body's z axis lies within 6 deg of the horizon (cos(roll) cos(pitch) < 0.1) no body
    acceleration is a yaw about the vertical, and it is read as if at that bound."""
    sr, cr, sp, cp = trig
    a_yaw = body_accel[2] / m.maximum(cr * cp, 0.1)
    return (body_accel[0] + sp * a_yaw, body_accel[1] - sr * cp * a_yaw, a_yaw)
