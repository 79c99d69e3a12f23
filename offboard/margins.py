"""Small-signal stability margins of the attitude laws against plants unlike their model.

Near its operating point each attitude law of offboard.controllers is a linear controller
C(s) from the measured angle to the angular acceleration it demands (demand = -C y for a
reference at rest): CISM inside its boundary layer (tanh(s/mu) ~ s/mu, where it flies; eq.
(31)'s integrator then integrates k1 e + e'), PID and LADRC as they are. Each axis' plant is

    P(s) = b e^{-s d} / (s^2 (tau s + 1))

b: the share of a demand that the plant makes (the arm length and inertia against the
model's: the mixer and the law know only the model); tau: the motor time constant; d: half
the attitude sample interval (a demand is held over it). The phase margin of the loop C P
is the least 180 deg + arg(C P) at the frequencies where |C P| = 1. Negative, the loop is
unstable there: CISM's saturation then bounds the oscillation to a limit cycle, which the
position hides (an attitude limit cycle of 0.06 rad rms moved the position 0.003 m).
`offboard tune --robust` asks each candidate for a phase margin over the box of plants its
scenario's ranges span (tuning.robust.phase_margin_deg).
The saturations and the Euler-rate kinematics are left out, and CISM's and PID's discrete
updates (LADRC's observer is written in z, exactly); at 250 Hz and below 60 rad/s of
crossover that moves the margin by a few degrees (tests/test_margins.py measures the laws'
own frequency response against these).
"""
import numpy as np

from offboard import laws
from offboard.controllers import PID_ATTITUDE_D_CUTOFF_HZ

FREQUENCIES_RAD_S = np.logspace(-1.0, 3.3, 1500)  # 0.1 to 2000 rad/s
# `torque` closes the companion's attitude loop over the link, whose round trip is a delay
# inside it; below this margin (link_margin) `fly` does not fly it and `check` says no-go.
# Against sitl-plant (the round trip measured as `fly` does, at --speed 4): ladrc-cism at
# 16 ms (17 deg) flew as at 4 ms; at 25 ms (5 deg) roll and pitch shook at 0.06-0.09 rad;
# at 45 ms (-23) it left the geofence in the take-off
TORQUE_LINK_MARGIN_MIN_DEG = 8.0


def cism_response(k0, k1, k, mu, s):
    """CISM in its layer: sigma' = k1 e + e', demand = k0^2 sigma - (k0 + k/mu) s_surface - k1 e'
    with s_surface = k0 sigma + k1 e + e', i.e. -(kd s + kp + ki / s) e with the gains below."""
    g = k0 + k / mu
    kd, kp, ki = g + k1, k0 * (k / mu) + g * k1, k0 * (k / mu) * k1
    return kd * s + kp + ki / s


def pid_response(kp_att, kp_rate, ki_rate, kd_rate, s, d_cutoff_hz):
    """PX4's attitude P to a rate setpoint, then the rate PID, its D on the measured rate
    low-passed (PidAttitude)."""
    rate_pi = kp_rate + ki_rate / s
    return rate_pi * (kp_att + s) + kd_rate * s * s / (1.0 + s / (2.0 * np.pi * d_cutoff_hz))


def ladrc_response(omega_o, omega_c, b0, s, dt_s):
    """LADRC as LadrcAttitude runs it, exactly: the discrete current estimator (correct with
    y_k, command from the corrected estimate, predict with the command over dt_s; gains
    laws.leso_gains) and the law b0 u = w_c^2 (r - z1) - 2 w_c z2 - z3, at z = e^{s dt_s}.
    Its observer acts at the sample, so at an observer bandwidth near the sample rate the
    continuous form is 10 degrees off at 40 rad/s; this one is not."""
    omega_o, omega_c, b0, s = np.broadcast_arrays(omega_o, omega_c, b0, s)
    l1, l2, l3 = laws.leso_gains(omega_o, dt_s, np)
    h = dt_s
    shape = s.shape
    eye = np.broadcast_to(np.eye(3), shape + (3, 3))
    gain = np.stack([l1, l2, l3], -1)[..., None]                           # L_d (3, 1)
    k = np.stack([omega_c ** 2, 2.0 * omega_c, np.ones(shape)], -1)[..., None, :]  # K (1, 3)
    phi = np.array([[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    gamma = np.array([[0.5 * h * h], [h], [0.0]])
    closed = phi - gamma @ k                                               # predict with b0 u = -K z
    correct = eye - gain @ np.array([[1.0, 0.0, 0.0]])                     # I - L_d c'
    f, g = closed @ correct, closed @ gain
    z = np.exp(s * dt_s)[..., None, None]
    predicted = np.linalg.solve(z * eye - f, g.astype(complex))            # z^- per unit y
    return (k @ (correct @ predicted + gain))[..., 0, 0] / b0


def phase_margin_deg(response, share, motor_time_constant_s, delay_s, s=1j * FREQUENCIES_RAD_S):
    """Least phase margin [deg] of response * P over the frequencies (axis -1); response's
    leading axes (candidates) are kept. 180 where |C P| never crosses 1."""
    loop = response * share * np.exp(-s * delay_s) / (s * s * (motor_time_constant_s * s + 1.0))
    above = np.abs(loop) >= 1.0
    crossing = above[..., :-1] != above[..., 1:]
    # the phase followed along the frequencies, from (-360, 0] at the lowest (a double
    # integrator under a controller of less than 180 degrees of lead or lag), so that a long
    # delay's lag counts in full instead of wrapping round to a large margin
    phase = np.unwrap(np.angle(loop[..., :-1]), axis=-1)
    phase = np.degrees(phase - 2.0 * np.pi * np.ceil(phase[..., :1] / (2.0 * np.pi)))
    return np.where(crossing, 180.0 + phase, 180.0).min(axis=-1)


def attitude_responses(cfg, attitude_dt_s, s=1j * FREQUENCIES_RAD_S):
    """{axis: C(s)} of a controller config's attitude law (gains floats or arrays (P,): the
    responses then have shape (P, frequencies))."""
    out = {}
    for axis, g in cfg.attitude.items():
        g = {k: np.asarray(v, dtype=float)[..., None] for k, v in g.items() if k != "disturbance_bound_rad_s2"}
        if cfg.name == "ladrc-cism":
            out[axis] = cism_response(g["k0"], g["k1"], g["k"], g["mu"], s)
        elif cfg.name == "ladrc":
            out[axis] = ladrc_response(g["omega_o_rad_s"], g["omega_c_rad_s"], g["b0"], s, attitude_dt_s)
        else:
            out[axis] = pid_response(g["kp_att"], g["kp_rate"], g["ki_rate"], g["kd_rate"], s,
                                     PID_ATTITUDE_D_CUTOFF_HZ)
    return out


def plant_box(scenario):
    """The vertices the margin is asked over, from the scenario's tuning.robust ranges (the
    model's own value where a quantity has no range): {axis: [share, ...]} of the authority
    (roll and pitch: arm over the model's arm over the inertia scale; yaw: over the inertia
    scale alone), five shares geometrically spaced between the extremes; and the motor time
    constants (the range's ends)."""
    rc, v = scenario.tuning.robust, scenario.vehicle
    arm = rc.ranges.get("arm_length_m", (v.arm_length_m, v.arm_length_m))
    inertia = rc.ranges.get("inertia_scale", (1.0, 1.0))
    motors = rc.ranges.get("motor_time_constant_s", (v.motor_time_constant_s,) * 2)
    tilt = (arm[0] / v.arm_length_m / inertia[1], arm[1] / v.arm_length_m / inertia[0])
    yaw = (1.0 / inertia[1], 1.0 / inertia[0])
    shares = {axis: np.geomspace(*(yaw if axis == "yaw" else tilt), 5) for axis in ("roll", "pitch", "yaw")}
    return shares, tuple(sorted(set(motors)))


def least_phase_margin_deg(cfg, scenario):
    """The least phase margin [deg] of cfg's attitude loop on any axis over plant_box's
    vertices (array (P,) for gains of shape (P,), else a float)."""
    attitude_dt_s = 1.0 / scenario.imu.rate_hz
    shares, motors = plant_box(scenario)
    worst = None
    for axis, response in attitude_responses(cfg, attitude_dt_s).items():
        for share in shares[axis]:
            for tau in motors:
                m = phase_margin_deg(response, share, tau, 0.5 * attitude_dt_s)
                worst = m if worst is None else np.minimum(worst, m)
    return worst if np.ndim(worst) else float(worst)


def link_margin(cfg, vehicle, attitude_dt_s):
    """margin_at(round_trip_s): the least phase margin [deg] of cfg's roll and pitch loops on
    the vehicle's model (its arm, inertia and motors) when each demand acts round_trip_s
    after its measurement, on top of the sample's hold: the attitude loop run over a link
    (`fly --setpoint torque`). The law's responses are formed here, once (LADRC's take 5
    ms). Yaw is left out: its plant here has no rotor-inertia reaction, and against
    sitl-plant ladrc-cism's yaw held 0.002-0.006 rad where this model gave it 4 to -14 deg."""
    responses = attitude_responses(cfg, attitude_dt_s)

    def margin_at(round_trip_s):
        return min(float(phase_margin_deg(responses[axis], 1.0, vehicle.motor_time_constant_s,
                                          0.5 * attitude_dt_s + round_trip_s)) for axis in ("roll", "pitch"))
    return margin_at
