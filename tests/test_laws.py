"""Tests for offboard.laws: discrete LESO, LADRC, CISM, PID and the thrust/attitude inversion.

Frames: ENU world, FLU body, ZYX Euler. Every law takes floats (one vehicle) or numpy
arrays (a batch); both are exercised.
"""
import math

import numpy as np
import pytest

from offboard import laws
from offboard.config import load_vehicle
from sitl_plant import physics

G = laws.GRAVITY_M_S2


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------

def _error_matrix(c):
    """Phi (I - L H): error dynamics of the current estimator (prediction error to prediction error)."""
    T = c.dt_s
    phi = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    L = np.array([[c.l1], [c.l2], [c.l3]])
    H = np.array([[1.0, 0.0, 0.0]])
    return phi @ (np.eye(3) - L @ H)


def _plant_step(y, v, accel, T):
    """Exact ZOH step of the double integrator y'' = accel (accel held over the step)."""
    return y + T * v + 0.5 * T * T * accel, v + T * accel


def _run_leso(omega_o, T, steps, d=2.0, b0=2.0, u=0.5, y0=0.3, v0=-0.2):
    """Observer fed the exact samples of y'' = d + b0 u (u held); returns (z history, truth history)."""
    c = laws.leso_coefficients(omega_o, b0, T)
    z = (0.0, 0.0, 0.0)
    y, v = y0, v0
    zs, xs = [], []
    for _ in range(steps):
        z = laws.leso_correct(z, y, c)
        zs.append(z)
        xs.append((y, v, d))
        z = laws.leso_predict(z, u, c)
        y, v = _plant_step(y, v, d + b0 * u, T)
    return np.array(zs), np.array(xs)


def _forward_euler_leso(omega_o, T, steps, d=2.0, b0=2.0, u=0.5, y0=0.3, v0=-0.2):
    """The textbook forward-Euler ESO z_{k+1} = z_k + T (A z_k + B u + L (y_k - z1_k)),
    L = (3 w_o, 3 w_o^2, w_o^3), written here only as a contrast. Returns max |z3 - d| per step."""
    l1, l2, l3 = 3.0 * omega_o, 3.0 * omega_o ** 2, omega_o ** 3
    z1 = z2 = z3 = 0.0
    y, v = y0, v0
    errs = []
    for _ in range(steps):
        e = y - z1
        z1, z2, z3 = z1 + T * (z2 + l1 * e), z2 + T * (z3 + b0 * u + l2 * e), z3 + T * l3 * e
        errs.append(abs(z3 - d))
        y, v = _plant_step(y, v, d + b0 * u, T)
        if not math.isfinite(z3) or abs(z3) > 1e12:
            break
    return np.array(errs)


def _euler_gain_current_leso(omega_o, T, steps, d=2.0, b0=2.0, u=0.5, y0=0.3, v0=-0.2):
    """The project's correct/predict structure with forward-Euler gains L = T (3 w_o, 3 w_o^2, w_o^3)
    (the naive discretisation of the continuous gains). Returns |z3 - d| per step."""
    l1, l2, l3 = 3.0 * omega_o * T, 3.0 * omega_o ** 2 * T, omega_o ** 3 * T
    z1 = z2 = z3 = 0.0
    y, v = y0, v0
    errs = []
    for _ in range(steps):
        e = y - z1
        z1, z2, z3 = z1 + l1 * e, z2 + l2 * e, z3 + l3 * e
        errs.append(abs(z3 - d))
        acc = z3 + b0 * u
        z1, z2 = z1 + T * z2 + 0.5 * T * T * acc, z2 + T * acc
        y, v = _plant_step(y, v, d + b0 * u, T)
        if not math.isfinite(z3) or abs(z3) > 1e12:
            break
    return np.array(errs)


# --------------------------------------------------------------------------------------
# LESO
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("T", [0.02, 0.004])
@pytest.mark.parametrize("wT", [0.1, 1.0, 1.5, 3.0])
def test_leso_error_dynamics_triple_pole_at_exp_minus_wo_T(wT, T):
    c = laws.leso_coefficients(wT / T, 1.3, T)
    beta = math.exp(-wT)
    M = _error_matrix(c)
    # The characteristic polynomial is well conditioned: it must be (z - beta)^3 to rounding.
    # Coefficients are O(1) (|3 beta| <= 3); 1e-12 leaves ~1000 ulps for the products of
    # l3 ~ 1/T^2 with T^2.
    np.testing.assert_allclose(np.poly(M), np.poly([beta, beta, beta]), rtol=0.0, atol=1e-12)
    # The eigenvalues themselves: a triple root moves by ~ (coefficient error)^(1/3), i.e.
    # ~ (1e-16)^(1/3) ~ 5e-6 absolute even for the exactly rounded matrix. Hence 1e-4 relative,
    # floored at 2e-5 absolute (about 4 eps^(1/3)) for wT = 3 where beta = 0.05 is small.
    ev = np.linalg.eigvals(M)
    tol = max(1e-4 * beta, 2e-5)
    assert np.all(np.abs(ev - beta) < tol), (ev, beta)


def test_leso_gains_pinned():
    # Miklosovic-Radke-Gao current-estimator gains, pinned at w_o T = 1 (T = 0.02 s).
    T = 0.02
    c = laws.leso_coefficients(50.0, 1.0, T)
    b = math.exp(-1.0)
    assert c.l1 == pytest.approx(1.0 - b ** 3, rel=1e-14)
    assert c.l2 == pytest.approx(1.5 * (1 - b) ** 2 * (1 + b) / T, rel=1e-14)
    assert c.l3 == pytest.approx((1 - b) ** 3 / T ** 2, rel=1e-14)
    assert c.l1 == pytest.approx(0.950212931632136, rel=1e-12)
    assert c.l2 == pytest.approx(40.99292579698566, rel=1e-12)
    assert c.l3 == pytest.approx(631.4511445691179, rel=1e-12)


@pytest.mark.parametrize("T", [0.1, 0.02])
@pytest.mark.parametrize("wT", [0.1, 1.0, 3.0])
def test_velocity_aided_leso_error_dynamics_triple_pole_at_exp_minus_wo_T(wT, T):
    """Position and velocity measured: Phi (I - L H) with H picking z1 and z2 has its three
    poles where the position-only observer has them."""
    l1, l2, l3 = laws.leso_velocity_aided_gains(wT / T, T)
    phi = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    L = np.array([[l1, 0.0], [0.0, l2], [0.0, l3]])
    H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    beta = math.exp(-wT)
    np.testing.assert_allclose(np.poly(phi @ (np.eye(3) - L @ H)), np.poly([beta] * 3), rtol=0.0, atol=1e-12)


def test_velocity_aided_leso_finds_a_constant_disturbance_and_ignores_more_position_noise():
    """Fed y'' = d + b0 u with noisy samples of position and velocity: it converges to d, and
    at 10 Hz its velocity and disturbance estimates are quieter than the position-only
    observer's (which difference the position noise)."""
    T, w_o, b0, u, d = 0.1, 6.0, 1.0, 0.5, 2.0
    rng = np.random.default_rng(3)
    gains_pv, gains_p = laws.leso_velocity_aided_gains(w_o, T), laws.leso_gains(w_o, T)
    z_pv = z_p = (0.0, 0.0, 0.0)
    y, v = 0.3, -0.2
    z3_pv, z3_p, v_err_pv, v_err_p = [], [], [], []
    for k in range(400):
        y_meas, v_meas = y + 0.02 * rng.standard_normal(), v + 0.05 * rng.standard_normal()
        z_pv = laws.leso_correct_velocity_aided(z_pv, y_meas, v_meas, gains_pv)
        z_p = laws.leso_correct_with(z_p, y_meas, gains_p)
        z3_pv.append(z_pv[2])
        z3_p.append(z_p[2])
        v_err_pv.append(z_pv[1] - v)
        v_err_p.append(z_p[1] - v)
        dv, dp = u * T, 0.5 * u * T * T  # u held over the step
        z_pv, z_p = laws.leso_advance(z_pv, T, dv, dp, b0), laws.leso_advance(z_p, T, dv, dp, b0)
        y, v = _plant_step(y, v, d + b0 * u, T)
    settled_pv, settled_p = np.array(z3_pv[100:]), np.array(z3_p[100:])
    assert abs(settled_pv.mean() - d) < 0.05
    # measured: z3 std 0.11 against 0.23 m/s^2, velocity error rms 0.037 against 0.107 m/s
    assert settled_pv.std() < 0.6 * settled_p.std(), (settled_pv.std(), settled_p.std())
    rms_pv, rms_p = (float(np.sqrt(np.mean(np.square(e[100:])))) for e in (v_err_pv, v_err_p))
    assert rms_pv < 0.6 * rms_p, (rms_pv, rms_p)


@pytest.mark.parametrize("omega_o,T", [(20.0, 0.02), (75.0, 0.02)])  # w_o T = 0.4 and 1.5 at 50 Hz
def test_leso_converges_to_constant_disturbance(omega_o, T):
    d, b0, u = 2.0, 2.0, 0.5
    steps = 250  # 5 s; error contracts by exp(-w_o T) per step, times a polynomial (Jordan) factor
    zs, xs = _run_leso(omega_o, T, steps, d=d, b0=b0, u=u)
    assert np.all(np.isfinite(zs))
    err = zs - xs
    # Converged: the plant is the observer's exact model, so the error goes to rounding level.
    # y grows to ~40 m over 5 s, so z1 carries ~1e-14 absolute rounding; z3 = l3 * (y - z1)
    # amplifies it by l3 ~ 1/T^2; 1e-6 is the brief's bound and leaves margin.
    assert abs(err[-1, 2]) < 1e-6
    assert abs(err[-1, 0]) < 1e-9
    assert abs(err[-1, 1]) < 1e-7
    # Bounded: the largest error is the first correction's kick, L times the initial innovation
    # y0 - 0 = 0.3 (e.g. l3 * 0.3 = 350 at w_o T = 1.5: initial-condition peaking, not growth);
    # afterwards it stays within 1.5x of that (the triple pole's Jordan hump: measured 1.12x for
    # z2 at w_o T = 0.4, 1.0x for z3), no growth of the transient.
    c = laws.leso_coefficients(omega_o, b0, T)
    assert abs(err[0, 2]) == pytest.approx(abs(c.l3 * 0.3 - d), rel=1e-12)
    for j in (1, 2):
        assert np.max(np.abs(err[1:, j])) <= 1.5 * np.abs(err[0, j])
    # And converged early, staying there: measured |z3 - d| < 1e-6 from step 60 (w_o T = 0.4)
    # and step 18 (w_o T = 1.5); from step 150 on with margin
    assert np.all(np.abs(err[150:, 2]) < 1e-6)


def test_leso_zoh_stable_where_forward_euler_diverges():
    """The exact-ZOH current estimator stays stable for any w_o T; naive forward-Euler versions
    do not. Note the stability limits of the two Euler forms (computed, not assumed):
      * correct/predict structure with Euler gains T*(3w, 3w^2, w^3): unstable above
        w_o T = 4 - 2 sqrt(3) ~ 0.536 (computed), so at the 50 Hz / w_o T = 1.5 point it diverges;
      * the textbook explicit Euler ESO z += T (A z + B u + L (y - z1)) has error matrix
        I + T (A - L H) with a triple eigenvalue 1 - w_o T: stable up to w_o T = 2 (at 1.5 its
        spectral radius is 0.5), divergent beyond (w_o T = 3: radius 2).
    """
    T = 0.02
    steps = 250
    # ZOH current estimator at w_o T = 1.5 and 3.0: converges
    for wT in (1.5, 3.0):
        zs, xs = _run_leso(wT / T, T, steps)
        assert abs(zs[-1, 2] - 2.0) < 1e-6
    # Euler gains in the same structure at w_o T = 1.5: blows up (spectral radius ~ 9.3)
    errs = _euler_gain_current_leso(1.5 / T, T, steps)
    assert errs[-1] > 1e6
    # textbook explicit Euler at w_o T = 3.0: blows up (radius 2 -> x2 per step)
    errs = _forward_euler_leso(3.0 / T, T, steps)
    assert errs[-1] > 1e6
    # ... and at w_o T = 1.5 the textbook form still converges (limit is 2, not ~1)
    errs = _forward_euler_leso(1.5 / T, T, steps)
    assert errs[-1] < 1e-3


def test_leso_batch_equals_single():
    T = 0.02
    omegas = np.array([10.0, 40.0, 75.0])
    b0s = np.array([1.0, 2.0, 0.5])
    c = laws.leso_coefficients(omegas, b0s, T)
    z = (np.zeros(3), np.zeros(3), np.zeros(3))
    singles = [laws.leso_coefficients(float(w), float(b), T) for w, b in zip(omegas, b0s)]
    zf = [(0.0, 0.0, 0.0) for _ in range(3)]
    for k in range(40):
        y = math.sin(0.3 * k)
        u = math.cos(0.2 * k)
        z = laws.leso_predict(laws.leso_correct(z, y + 0.0 * omegas, c), u + 0.0 * omegas, c)
        zf = [laws.leso_predict(laws.leso_correct(zi, y, ci), u, ci) for zi, ci in zip(zf, singles)]
    for j in range(3):
        # same arithmetic; math.exp vs np.exp may differ by an ulp, amplified by l3 ~ 1/T^2
        np.testing.assert_allclose([z[0][j], z[1][j], z[2][j]], zf[j], rtol=1e-11, atol=1e-11)


def test_leso_predict_is_exact_zoh():
    # z3 constant, acc = z3 + b0 u held: z1 += T z2 + T^2/2 acc; z2 += T acc. Pinned numbers.
    c = laws.leso_coefficients(10.0, 2.0, 0.1)
    z = laws.leso_predict((1.0, 0.5, -0.25), 0.75, c)
    acc = -0.25 + 2.0 * 0.75
    assert z[0] == pytest.approx(1.0 + 0.1 * 0.5 + 0.005 * acc, abs=1e-15)
    assert z[1] == pytest.approx(0.5 + 0.1 * acc, abs=1e-15)
    assert z[2] == -0.25


# --------------------------------------------------------------------------------------
# LADRC
# --------------------------------------------------------------------------------------

def test_ladrc_command_formula():
    # u = (w_c^2 (r - z1) + 2 w_c (r' - z2) + r'' - z3) / b0, pinned numbers
    u = laws.ladrc_command((1.0, 0.5, 0.3), 2.0, 0.25, 0.1, 3.0, 2.0)
    assert u == pytest.approx((9.0 * 1.0 + 6.0 * (-0.25) + 0.1 - 0.3) / 2.0, abs=1e-15)
    assert u == pytest.approx(3.65, abs=1e-15)


def test_drag_acceleration_formula():
    # -(c_v + k |v|) v / m per axis, given per mass: odd in v, pinned numbers, arrays alike
    assert laws.drag_acceleration(2.0, 1.0, 0.05) == pytest.approx(-2.2, abs=1e-15)
    assert laws.drag_acceleration(-2.0, 1.0, 0.05) == pytest.approx(2.2, abs=1e-15)
    batch = laws.drag_acceleration(np.array([2.0, -2.0, 0.0]), 1.0, 0.05)
    np.testing.assert_allclose(batch, [-2.2, 2.2, 0.0], atol=1e-15)


def _drag_loop(told, c=1.0, d=0.3, omega_o=6.0, omega_c=1.6, T=0.02, tend=40.0):
    """LADRC tracking r = sin(0.5 t) on y'' = -c y' + d + u (PX4 SIH's linear drag per mass,
    c = 1 /s), its observer told of the drag (leso_advance's and ladrc_command's `known`) or
    not. Returns the tracking errors and disturbance estimates of the last 20 s."""
    gains = laws.leso_gains(omega_o, T)
    z = laws.leso_initial_state(0.0, 0.0, 0.0, 1.0)
    y = v = u = 0.0
    errors, z3 = [], []
    for k in range(int(round(tend / T))):
        t = k * T
        z = laws.leso_correct_with(laws.leso_advance(z, T, T * u, 0.5 * T * T * u, 1.0, -c * z[1] if told else 0.0),
                                   y, gains)
        u = laws.ladrc_command(z, math.sin(0.5 * t), 0.5 * math.cos(0.5 * t), -0.25 * math.sin(0.5 * t), omega_c, 1.0,
                               -c * z[1] if told else 0.0)
        for _ in range(10):  # the plant at T / 10, the drag on its own velocity
            a = -c * v + d + u
            y, v = y + 0.1 * T * v + 0.5 * (0.1 * T) ** 2 * a, v + 0.1 * T * a
        if t >= tend - 20.0:
            errors.append(math.sin(0.5 * (t + T)) - y)
            z3.append(z[2])
    return np.array(errors), np.array(z3)


def test_an_observer_told_of_the_drag_estimates_only_the_rest_and_tracks_closer():
    """A model-assisted ESO: with the drag in its model, z3 is the constant d alone, and the
    error at the reference's frequency shrinks (the observer no longer lags a disturbance that
    moves with the velocity). Measured: error rms 0.00053 m told, 0.048 m not; z3 within
    0.0022 of d told, 1.04 peak to peak not."""
    e_told, z3_told = _drag_loop(True)
    e_not, z3_not = _drag_loop(False)
    assert np.max(np.abs(z3_told - 0.3)) < 0.01
    assert np.ptp(z3_not) > 0.5
    rms_told, rms_not = np.sqrt(np.mean(e_told ** 2)), np.sqrt(np.mean(e_not ** 2))
    assert rms_told < 0.05 * rms_not, (rms_told, rms_not)


def _ladrc_loop(feed_saturated, umax, omega_o=25.0, omega_c=3.0, T=0.02, b0=1.0, d=2.0, r=1.0, tend=20.0):
    c = laws.leso_coefficients(omega_o, b0, T)
    z = laws.leso_initial_state(0.0, 0.0, 0.0, b0)
    y = v = 0.0
    ys, us, zs = [], [], []
    for _ in range(int(round(tend / T))):
        z = laws.leso_correct(z, y, c)
        u = laws.ladrc_command(z, r, 0.0, 0.0, omega_c, b0)   # eq. (20): r' = r'' = 0
        ua = min(umax, max(-umax, u))
        z = laws.leso_predict(z, ua if feed_saturated else u, c)
        y, v = _plant_step(y, v, d + b0 * ua, T)
        ys.append(y)
        us.append(ua)
        zs.append(z)
    return np.array(ys), np.array(us), np.array(zs)


def test_ladrc_zero_steady_error_with_disturbance():
    d = 2.0
    ys, us, zs = _ladrc_loop(True, umax=1e9, d=d)
    # exact model, no noise: the loop settles to rounding level
    assert abs(ys[-1] - 1.0) < 1e-9
    assert abs(zs[-1, 2] - d) < 1e-8       # the observer found the disturbance
    assert abs(us[-1] + d) < 1e-8          # u = -d / b0 cancels it


def test_ladrc_no_windup_with_saturated_command_fed_back():
    umax = 3.0      # command saturates for ~1 s on a 1 m step (steady u = -2 still fits)
    ys, us, zs = _ladrc_loop(True, umax=umax)
    sat = np.abs(us) >= umax
    assert sat.sum() > 20, "the test must actually saturate"
    # Recovers: zero steady error despite saturation, negligible overshoot (measured 1e-5 m),
    # settles within 2% in < 2 s (measured 1.56 s)
    assert abs(ys[-1] - 1.0) < 1e-9
    assert ys.max() < 1.0 + 1e-3
    t_settle = (np.nonzero(np.abs(ys - 1.0) > 0.02)[0][-1] + 1) * 0.02
    assert t_settle < 2.0
    assert abs(zs[-1, 2] - 2.0) < 1e-8
    # Contrast: feeding the unsaturated command winds the estimate up: big overshoot, slow.
    ys_w, us_w, _ = _ladrc_loop(False, umax=umax)
    assert ys_w.max() > 1.2
    t_settle_w = (np.nonzero(np.abs(ys_w - 1.0) > 0.02)[0][-1] + 1) * 0.02
    assert t_settle_w > 2.0 * t_settle


@pytest.mark.parametrize("b0", [1.0, 2.5])
def test_leso_initial_state_is_bumpless(b0):
    y, y_dot, u_applied = 3.2, -0.4, 0.7
    z = laws.leso_initial_state(y, y_dot, u_applied, b0)
    c = laws.leso_coefficients(30.0, b0, 0.02)
    z = laws.leso_correct(z, y, c)          # first sample equals the initial estimate: no innovation
    u = laws.ladrc_command(z, y, y_dot, 0.0, 2.0, b0)   # reference at the current state
    assert u == pytest.approx(u_applied, abs=1e-14)
    # and z2' = z3 + b0 u = 0 after the prediction: the estimate does not move
    z2 = laws.leso_predict(z, u, c)
    assert z2[1] == pytest.approx(y_dot, abs=1e-14)
    assert z2[2] == z[2]


# --------------------------------------------------------------------------------------
# CISM
# --------------------------------------------------------------------------------------

def _cism_loop(c, d, dt, t_end, angle0=0.5, ref=0.2):
    angle, rate, sigma = angle0, 0.0, 0.0
    es, accs, ss = [], [], []
    for _ in range(int(round(t_end / dt))):
        e = angle - ref
        acc, sigma, s = laws.cism_command(sigma, e, rate, 0.0, c)
        es.append(e)
        accs.append(acc)
        ss.append(s)
        angle, rate = _plant_step(angle, rate, acc + d, dt)
    return np.array(es), np.array(accs), np.array(ss)


def test_cism_rejects_constant_disturbance_without_chattering():
    dt = 1.0 / 250.0
    d = 5.0
    k0, k1, k, mu = 1.5, 15.0, 60.0, 1.0     # the shipped roll gains
    c = laws.cism_coefficients(k0, k1, k, mu, dt)
    es, accs, ss = _cism_loop(c, d, dt, 30.0)  # 30 s: sigma's slow mode exp(-k0 t) ~ 3e-20
    t = np.arange(len(es)) * dt
    assert abs(es[0]) == pytest.approx(0.3)
    late = t >= 2.0                        # measured: |e| < 1e-3 from 0.37 s on
    assert np.all(np.abs(es[late]) < 1e-3)
    # inside the boundary layer once reached (measured: |s| < mu from 0.07 s on)
    assert np.all(np.abs(ss[t >= 0.5]) < mu)
    # no chattering: the command varies by far less than 1e-3 |d| from sample to sample
    assert np.std(np.diff(accs[late])) < 1e-3 * d
    assert np.max(np.abs(np.diff(accs[late]))) < 1e-3 * d
    # the demand cancels the disturbance
    assert np.mean(accs[late]) == pytest.approx(-d, abs=1e-3)
    # Steady state, pinned exactly (discrete equilibrium equals the continuous one):
    # k tanh(s/mu) = d, k0 sigma = mu tanh(s/mu) => k1 e = mu (atanh(d/k) - d/k).
    # tanh instead of sat leaves this small offset (1.29e-5 rad here).
    e_ss = mu * (math.atanh(d / k) - d / k) / k1
    assert es[-1] == pytest.approx(e_ss, rel=1e-6)


def test_eq39_switching_gain_pinned():
    """k = rho + max|Delta| with the paper's rho = 1.5 (eq. 39)."""
    assert laws.CISM_RHO == 1.5
    assert laws.cism_switching_gain(0.0) == 1.5
    assert laws.cism_switching_gain(75.0) == 76.5
    assert laws.cism_switching_gain(10.0, rho=0.5) == 10.5


@pytest.mark.parametrize("share, slides", [(0.3, False), (0.9, True)])
def test_cism_sliding_engages_on_a_disturbance_step(share, slides):
    """At rest at the reference, a lumped disturbance steps to a share of its eq. (39) bound
    (k = rho + bound, the shipped roll gains' k0, k1, mu). A small step keeps |s| inside the
    layer (tanh linear); a large one drives s past mu, where tanh saturates and the law
    slides, and V = s^2/2 falls once s is past its rest value mu atanh(Delta/k), which s
    settles to (eq. 34 at rest): the error stays bounded by (eq. 32)'s algebra."""
    dt = 1.0 / 250.0
    k0, k1, mu, bound = 15.08, 42.722, 8.4727, 75.0
    k = laws.cism_switching_gain(bound)
    c = laws.cism_coefficients(k0, k1, k, mu, dt)
    d = share * bound
    angle = rate = sigma = 0.0
    ss, es = [], []
    for i in range(int(6.0 / dt)):
        acc, sigma, s = laws.cism_command(sigma, angle, rate, 0.0, c)
        ss.append(s)
        es.append(angle)
        angle, rate = _plant_step(angle, rate, acc + (d if i * dt >= 1.0 else 0.0), dt)
    ss, es = np.array(ss), np.array(es)
    t = np.arange(len(ss)) * dt
    assert np.all(ss[t < 1.0] == 0.0)                 # at rest before the step
    assert (np.max(np.abs(ss)) > mu) == slides        # past the layer only for the large step
    s_rest = mu * math.atanh(d / k)
    assert ss[-1] == pytest.approx(s_rest, rel=1e-3)  # eq. (34) at rest: k tanh(s/mu) = Delta
    assert np.max(np.abs(ss)) < 1.5 * s_rest          # bounded on the way: V' < 0 past the rest value
    e_rest = mu * (math.atanh(d / k) - d / k) / k1    # k0 sigma = mu tanh(s/mu) at rest
    assert es[-1] == pytest.approx(e_rest, rel=1e-2)


def test_cism_surface_dynamics_on_nominal_model():
    """d = 0: s' = -k tanh(s/mu) (eq. 34), checked over one tiny step with r'' != 0."""
    k0, k1, k, mu = 1.5, 15.0, 60.0, 0.8
    dt = 1e-7
    c = laws.cism_coefficients(k0, k1, k, mu, dt)
    for sigma, e, e_dot, ref_ddot in [(0.1, 0.05, -0.3, 2.0), (-0.2, 0.3, 0.0, -1.0), (0.0, -0.01, 0.02, 0.0)]:
        acc, sigma1, s0 = laws.cism_command(sigma, e, e_dot, ref_ddot, c)
        assert s0 == pytest.approx(k0 * sigma + k1 * e + e_dot, abs=1e-15)
        # exact step of the angle (angle'' = acc) and the reference (ref'' = ref_ddot):
        # the error obeys e'' = acc - ref_ddot
        e_acc = acc - ref_ddot
        e1, e_dot1 = _plant_step(e, e_dot, e_acc, dt)
        s1 = k0 * sigma1 + k1 * e1 + e_dot1
        s_dot = (s1 - s0) / dt
        expected = -k * math.tanh(s0 / mu)
        # truncation ~ dt |s''|/2 with |s''| <= k^2/mu + ... ~ 5e3 -> 3e-4; rounding
        # ~ 1e-16 * 5 / 1e-7 = 5e-9. 1e-3 absolute on values of O(10-60).
        assert s_dot == pytest.approx(expected, abs=1e-3)


def test_cism_batch_equals_single():
    dt = 1.0 / 250.0
    k0 = np.array([1.0, 1.5, 3.0])
    c = laws.cism_coefficients(k0, 15.0, 60.0, 1.0, dt)
    sigma = np.zeros(3)
    e, e_dot = np.array([0.3, -0.2, 0.1]), np.array([0.0, 0.5, -1.0])
    acc, sig1, s = laws.cism_command(sigma + 0.05, e, e_dot, 0.5, c)
    for j in range(3):
        cj = laws.cism_coefficients(float(k0[j]), 15.0, 60.0, 1.0, dt)
        a_j, sig_j, s_j = laws.cism_command(0.05, float(e[j]), float(e_dot[j]), 0.5, cj)
        # math vs numpy exp/tanh may differ by an ulp
        assert acc[j] == pytest.approx(a_j, rel=1e-13, abs=1e-13)
        assert sig1[j] == pytest.approx(sig_j, rel=1e-13, abs=1e-13)
        assert s[j] == pytest.approx(s_j, rel=1e-13, abs=1e-13)


# --------------------------------------------------------------------------------------
# thrust / attitude from acceleration
# --------------------------------------------------------------------------------------

MASS = 1.515
T_MAX = 4.0 * 1.681e-5 * 750.0 ** 2         # X450 full thrust, 37.8 N
T_MIN = 0.1 * MASS * G                      # the controller's thrust floor
TILT_MAX = 0.6


def _requests_within_limits(n, seed):
    rng = np.random.default_rng(seed)
    thrust = rng.uniform(2.0 * T_MIN, 0.95 * T_MAX, n)
    tilt = rng.uniform(0.0, 0.95 * TILT_MAX, n)
    heading = rng.uniform(-math.pi, math.pi, n)
    yaw = rng.uniform(-math.pi, math.pi, n)
    fx = thrust * np.sin(tilt) * np.cos(heading)
    fy = thrust * np.sin(tilt) * np.sin(heading)
    fz = thrust * np.cos(tilt)
    return fx / MASS, fy / MASS, fz / MASS - G, yaw


def _convert(ax, ay, az, yaw):
    return laws.thrust_attitude_from_acceleration(ax, ay, az, yaw, MASS, T_MIN, T_MAX, TILT_MAX)


def test_thrust_attitude_round_trip_unsaturated():
    ax, ay, az, yaw = _requests_within_limits(300, 1)
    for i in range(len(ax)):
        a = (float(ax[i]), float(ay[i]), float(az[i]))
        roll, pitch, thrust, axa, aya, aza = _convert(*a, float(yaw[i]))
        bz = laws.thrust_direction(roll, pitch, float(yaw[i]))
        produced = (bz[0] * thrust / MASS, bz[1] * thrust / MASS, bz[2] * thrust / MASS - G)
        # values are O(10) m/s^2; a few trig/sqrt roundings -> 1e-12 absolute is ~100 ulps
        np.testing.assert_allclose(produced, a, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose((axa, aya, aza), a, rtol=0.0, atol=1e-12)
        assert T_MIN <= thrust <= T_MAX


def test_thrust_attitude_tilt_limit_keeps_vertical_component():
    rng = np.random.default_rng(2)
    for _ in range(200):
        heading = rng.uniform(-math.pi, math.pi)
        yaw = rng.uniform(-math.pi, math.pi)
        az = rng.uniform(-3.0, 3.0)
        fz = MASS * (az + G)
        # horizontal request between 1.2x and 5x what the tilt allows
        h = rng.uniform(1.2, 5.0) * math.tan(TILT_MAX) * (az + G)
        ax, ay = h * math.cos(heading), h * math.sin(heading)
        assert fz * math.tan(TILT_MAX) < math.sqrt(T_MAX ** 2 - fz ** 2)  # tilt, not thrust, binds
        roll, pitch, thrust, axa, aya, aza = _convert(ax, ay, az, yaw)
        bz = laws.thrust_direction(roll, pitch, yaw)
        tilt = math.atan2(math.hypot(bz[0], bz[1]), bz[2])
        assert tilt == pytest.approx(TILT_MAX, abs=1e-12)
        assert aza == pytest.approx(az, abs=1e-12)                 # vertical kept
        assert bz[2] * thrust == pytest.approx(fz, abs=1e-11)
        # horizontal direction kept, shortened
        assert math.atan2(aya, axa) == pytest.approx(heading, abs=1e-12) or \
            abs(abs(math.atan2(aya, axa) - heading) - 2 * math.pi) < 1e-12
        assert math.hypot(axa, aya) < math.hypot(ax, ay)
        assert T_MIN <= thrust <= T_MAX + 1e-12


@pytest.mark.parametrize("ax,ay,az", [(0.0, 0.0, 100.0), (3.0, -2.0, 40.0), (0.0, 0.0, -50.0),
                                      (50.0, 50.0, -9.0), (1.0, 0.0, 14.0), (30.0, 0.0, 14.5)])
def test_thrust_stays_within_limits(ax, ay, az):
    roll, pitch, thrust, axa, aya, aza = _convert(ax, ay, az, 0.3)
    assert T_MIN - 1e-12 <= thrust <= T_MAX + 1e-12
    bz = laws.thrust_direction(roll, pitch, 0.3)
    assert math.atan2(math.hypot(bz[0], bz[1]), bz[2]) <= TILT_MAX + 1e-12
    # the applied acceleration is what the limited thrust vector produces
    np.testing.assert_allclose((axa, aya, aza),
                               (bz[0] * thrust / MASS, bz[1] * thrust / MASS, bz[2] * thrust / MASS - G),
                               rtol=0.0, atol=1e-12)


def test_thrust_limit_pinned():
    # straight up beyond full thrust: clipped to T_MAX, no tilt
    roll, pitch, thrust, _, _, aza = _convert(0.0, 0.0, 100.0, 0.0)
    assert thrust == pytest.approx(T_MAX, rel=1e-14)
    assert roll == 0.0 and pitch == 0.0
    assert aza == pytest.approx(T_MAX / MASS - G, rel=1e-14)
    # free-fall request: thrust floor
    _, _, thrust, _, _, aza = _convert(0.0, 0.0, -50.0, 0.0)
    assert thrust == pytest.approx(T_MIN, rel=1e-14)
    assert aza == pytest.approx(-0.9 * G, rel=1e-12)
    # near full vertical thrust the total-thrust limit binds before the tilt limit
    fz_req = 0.95 * T_MAX
    _, _, thrust, _, _, _ = _convert(20.0, 0.0, fz_req / MASS - G, 0.0)
    assert thrust == pytest.approx(T_MAX, rel=1e-12)


def test_thrust_attitude_batch_equals_float():
    ax, ay, az, yaw = _requests_within_limits(50, 3)
    # mix in saturating requests
    ax = np.concatenate([ax, [40.0, -30.0, 0.0, 5.0]])
    ay = np.concatenate([ay, [10.0, 25.0, 0.0, 5.0]])
    az = np.concatenate([az, [0.0, 20.0, -40.0, 100.0]])
    yaw = np.concatenate([yaw, [0.1, -2.0, 3.0, 0.0]])
    out = _convert(ax, ay, az, yaw)
    assert all(isinstance(o, np.ndarray) and o.shape == ax.shape for o in out)
    for i in range(len(ax)):
        single = _convert(float(ax[i]), float(ay[i]), float(az[i]), float(yaw[i]))
        # numpy and math trig may differ by an ulp
        np.testing.assert_allclose([o[i] for o in out], single, rtol=1e-13, atol=1e-13)


def test_sign_conventions_of_thrust_direction():
    bx, by, bz = laws.thrust_direction(0.0, 0.2, 0.0)      # positive pitch -> +x
    assert bx == pytest.approx(math.sin(0.2)) and by == pytest.approx(0.0, abs=1e-15)
    bx, by, bz = laws.thrust_direction(0.2, 0.0, 0.0)      # positive roll -> -y
    assert by == pytest.approx(-math.sin(0.2)) and bx == pytest.approx(0.0, abs=1e-15)
    bx, by, bz = laws.thrust_direction(0.0, 0.2, math.pi / 2)   # pitch at yaw 90 deg -> +y
    assert by == pytest.approx(math.sin(0.2)) and bx == pytest.approx(0.0, abs=1e-15)
    for v in (laws.thrust_direction(0.3, -0.4, 1.1), laws.thrust_direction(-1.0, 0.5, -2.0)):
        assert math.fsum(c * c for c in v) == pytest.approx(1.0, abs=1e-15)
    # and the inversion reads the same angles back
    roll, pitch = laws.roll_pitch_from_thrust_direction(*laws.thrust_direction(0.3, -0.4, 1.1), 1.1)
    assert roll == pytest.approx(0.3, abs=1e-14) and pitch == pytest.approx(-0.4, abs=1e-14)
    # positive x acceleration -> positive pitch; positive y acceleration -> negative roll
    roll, pitch, *_ = _convert(1.0, 0.0, 0.0, 0.0)
    assert pitch > 0.0 and roll == pytest.approx(0.0, abs=1e-15)
    roll, pitch, *_ = _convert(0.0, 1.0, 0.0, 0.0)
    assert roll < 0.0 and pitch == pytest.approx(0.0, abs=1e-15)


# --------------------------------------------------------------------------------------
# Euler kinematics, PID
# --------------------------------------------------------------------------------------

def test_euler_rates_identity_at_zero_attitude():
    assert laws.euler_rates_from_body_rates(0.0, 0.0, 0.3, -0.7, 1.1) == pytest.approx((0.3, -0.7, 1.1), abs=1e-15)
    p = np.array([0.1, -2.0])
    out = laws.euler_rates_from_body_rates(np.zeros(2), np.zeros(2), p, 2 * p, 3 * p)
    np.testing.assert_allclose(np.array(out), [p, 2 * p, 3 * p], rtol=0, atol=1e-15)


def _quat_from_euler(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def _euler_from_quat(q):
    w, x, y, z = q
    return (math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)), math.asin(2 * (w * y - z * x)),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def _quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def test_euler_rates_match_numerical_differentiation():
    """At a general attitude, rotate by body rates for a tiny time and difference the Euler angles."""
    h = 1e-6
    for roll, pitch, yaw, w in [(0.3, -0.4, 1.0, (0.5, -1.2, 0.8)), (-1.0, 0.7, -2.5, (2.0, 0.3, -0.6))]:
        q = _quat_from_euler(roll, pitch, yaw)
        wn = math.sqrt(sum(c * c for c in w))
        half = 0.5 * wn * h
        dq = np.array([math.cos(half)] + [math.sin(half) * c / wn for c in w])
        q1 = _quat_mul(q, dq)   # body-frame rotation: q (x) exp(w h / 2)
        a0, a1 = _euler_from_quat(q), _euler_from_quat(q1)
        numeric = [(b - a) / h for a, b in zip(a0, a1)]
        exact = laws.euler_rates_from_body_rates(roll, pitch, *w)
        # central error O(h) ~ 1e-6 * |rate|^2, rounding ~ 1e-16 / 1e-6 = 1e-10
        np.testing.assert_allclose(exact, numeric, rtol=0.0, atol=1e-5)


def test_body_acceleration_tilt_first_is_the_demand_at_level():
    assert laws.body_acceleration_tilt_first(laws.attitude_trig(0.0, 0.0), (3.0, -2.0, 0.5)) == (3.0, -2.0, 0.5)
    a = np.array([0.1, -2.0])
    out = laws.body_acceleration_tilt_first(laws.attitude_trig(np.zeros(2), np.zeros(2)), (a, 2 * a, 3 * a))
    np.testing.assert_array_equal(np.array(out), [a, 2 * a, 3 * a])


def test_body_acceleration_tilt_first_turns_the_yaw_demand_about_the_world_vertical():
    """Roll and pitch demands stay on the body's x and y axes; the yaw demand is about the
    world's z axis, which in the body is R^T e_z (R of the ZYX angles, eq. 3)."""
    for roll, pitch, yaw in [(math.radians(60.0), 0.0, 0.3), (0.3, -0.4, 1.0), (1.0, -1.0, -2.5)]:
        cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
        rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        vertical_in_body = (rz @ ry @ rx).T @ np.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose(laws.body_acceleration_tilt_first(laws.attitude_trig(roll, pitch), (0.0, 0.0, 2.0)),
                                   2.0 * vertical_in_body, rtol=0.0, atol=1e-15)
        assert laws.body_acceleration_tilt_first(laws.attitude_trig(roll, pitch), (3.0, -5.0, 0.0)) == (3.0, -5.0, 0.0)


def test_pid_command_pd_and_integral():
    u, integral = laws.pid_command(0.0, 0.5, -2.0, kp=3.0, ki=0.0, kd=0.25, dt_s=0.01,
                                   saturation_excess=0.0, anti_windup_gain=1.0)
    assert u == pytest.approx(3.0 * 0.5 + 0.25 * -2.0, abs=1e-15)
    assert u == pytest.approx(1.0, abs=1e-15)
    assert integral == pytest.approx(0.005, abs=1e-15)
    # with an integral gain and a saturation excess: the integral is driven back (tracking anti-windup)
    u, integral = laws.pid_command(0.2, 0.5, 0.0, kp=1.0, ki=2.0, kd=0.0, dt_s=0.1,
                                   saturation_excess=3.0, anti_windup_gain=0.5)
    assert integral == pytest.approx(0.2 + (0.5 - 1.5) * 0.1, abs=1e-15)
    assert u == pytest.approx(0.5 + 2.0 * 0.1, abs=1e-15)


# ----------------------------------------------------------------------------- math picked once

def test_math_namespaces_give_the_same_values():
    # numpy's and the C library's transcendentals may differ in the last bit, no more
    from offboard import ops
    x = np.array([-2.5, -0.3, 0.0, 0.7, 3.9])
    same = lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-15)  # noqa: E731
    for name in ("sin", "cos", "tan", "tanh", "exp", "wrap_pi"):
        same(getattr(ops.ARRAY, name)(x), [getattr(ops.FLOAT, name)(float(v)) for v in x])
    same(ops.ARRAY.sqrt(np.abs(x)), [ops.FLOAT.sqrt(abs(float(v))) for v in x])
    same(ops.ARRAY.atan2(x, x[::-1]), [ops.FLOAT.atan2(float(a), float(b)) for a, b in zip(x, x[::-1])])
    assert np.array_equal(ops.ARRAY.clip(x, -1.0, 1.0), [ops.FLOAT.clip(float(v), -1.0, 1.0) for v in x])
    assert np.array_equal(ops.ARRAY.minimum(x, 0.5), [ops.FLOAT.minimum(float(v), 0.5) for v in x])
    assert np.array_equal(ops.ARRAY.maximum(x, 0.5), [ops.FLOAT.maximum(float(v), 0.5) for v in x])


def test_a_controller_picks_its_math_for_its_values():
    from offboard import ops
    from offboard.config import load_controller, load_scenario
    from offboard.controllers import make_controller
    scenario, cfg = load_scenario("paper-lissajous"), load_controller("ladrc-cism")
    c = make_controller(cfg, scenario.vehicle, 0.02, 0.004)
    c.reset((0.0, 0.0, 9.5), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert c.m is ops.FLOAT and c.attitude.m is ops.FLOAT and c.position.m is ops.FLOAT
    z = np.zeros(3)
    c.reset((z, z, z + 9.5), (z, z, z), (z, z, z))
    assert c.m is ops.ARRAY and c.attitude.m is ops.ARRAY
    assert ops.math_for([1.0, 2, np.float64(3.0)]) is ops.FLOAT and ops.math_for([1.0, z]) is ops.ARRAY


def test_body_to_world_is_eq3s_rotation():
    """Its third column is thrust_direction's, it keeps lengths, and its transpose undoes it
    (the plant's world_to_body with the same attitude as a quaternion)."""
    roll, pitch, yaw = 0.3, -0.2, 1.1
    assert laws.body_to_world(roll, pitch, yaw, 0.0, 0.0, 1.0) == pytest.approx(laws.thrust_direction(roll, pitch, yaw))
    v = (0.3, -1.2, 2.0)
    w = laws.body_to_world(roll, pitch, yaw, *v)
    assert math.fsum(c * c for c in w) == pytest.approx(math.fsum(c * c for c in v))
    x = physics.hover_state(0.0, 0.0, 0.0, 0.0, physics.vehicle_model(load_vehicle("x450")))
    cr, sr, cp, sp, cy, sy = (f(a / 2) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    x[physics.QW:physics.QZ + 1] = (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                                    cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)
    assert physics.world_to_body(x, *w) == pytest.approx(v, abs=1e-12)


def test_euler_acceleration_tilt_first_inverts_it():
    for roll, pitch in [(0.0, 0.0), (0.3, -0.4), (1.0, -1.0), (-1.2, 0.5)]:
        demand = (3.0, -5.0, 1.5)
        trig = laws.attitude_trig(roll, pitch)
        body = laws.body_acceleration_tilt_first(trig, demand)
        np.testing.assert_allclose(laws.euler_acceleration_tilt_first(trig, body), demand, rtol=1e-12,
                                   atol=1e-12)
    # the body's z axis horizontal: no yaw about the vertical; read at the bound, finite
    out = laws.euler_acceleration_tilt_first(laws.attitude_trig(math.pi / 2, 0.0), (0.0, 0.0, 1.0))
    assert all(math.isfinite(v) for v in out) and out[2] == pytest.approx(10.0)
