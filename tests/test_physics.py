"""Tests for sitl_plant.physics (mixer, 6-DOF rigid body), sitl_plant.environment (wind, GPS)
and the batch-equals-singles property of offboard.sim.

ENU world, FLU body, quaternion (w, x, y, z) body -> world.
"""
import math

import numpy as np
import pytest

from offboard import config, laws, sim
from sitl_plant import environment, physics

G = laws.GRAVITY_M_S2
DT = 0.001


@pytest.fixture(scope="module")
def x450_cfg():
    return config.load_vehicle("x450")


@pytest.fixture(scope="module")
def x450(x450_cfg):
    return physics.vehicle_model(x450_cfg)


def _free_model(cfg, **extra):
    """X450 with motor_min 0 and no drag (for free flight checks)."""
    overrides = {"motor_min_rad_s": 0.0, "drag_coeff": (0.0, 0.0, 0.0)}
    overrides.update(extra)
    return physics.vehicle_model(cfg, overrides=overrides)


def _rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _quat_from_euler(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


# --------------------------------------------------------------------------------------
# Mixer
# --------------------------------------------------------------------------------------

def test_mix_round_trip_inside_limits(x450):
    v = x450
    rng = np.random.default_rng(0)
    n = 500
    thrust = rng.uniform(0.3, 0.6, n) * v.thrust_max_n
    # torques well inside the range: <= 10% of the full-range lever arm torque
    tx = rng.uniform(-1, 1, n) * 0.1 * v.lever * v.speed2_max
    ty = rng.uniform(-1, 1, n) * 0.1 * v.lever * v.speed2_max
    tz = rng.uniform(-1, 1, n) * 0.05 * v.moment_coeff * v.speed2_max
    m = physics.mix(thrust, tx, ty, tz, v)
    for mi in m:
        assert np.all(mi > v.motor_min_rad_s) and np.all(mi < v.motor_max_rad_s)   # really unsaturated
    w = physics.wrench_from_motor_speeds(*m, v)
    # sqrt then square: a few ulps; torques are differences of O(1e5) squared speeds, so
    # relative to the thrust-scale the error is ~1e-15; 1e-9 relative per component with a
    # floor at 1e-9 of the component's full scale
    for got, want, scale in zip(w, (thrust, tx, ty, tz),
                                (v.thrust_max_n, v.lever * v.speed2_max, v.lever * v.speed2_max,
                                 v.moment_coeff * v.speed2_max)):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * scale)
    # floats give the same as the batch
    for i in (0, 7, 123):
        mf = physics.mix(float(thrust[i]), float(tx[i]), float(ty[i]), float(tz[i]), v)
        np.testing.assert_allclose(mf, [mi[i] for mi in m], rtol=1e-14)


def test_mix_motor_order_and_signs(x450):
    """eq. (5) in FLU: +roll torque from motors 1, 4; +pitch from 1, 2; +yaw from 2, 4."""
    v = x450
    hover = v.hover_thrust_n
    m = physics.mix(hover, 0.2, 0.0, 0.0, v)
    assert m[0] > m[1] and m[3] > m[2] and m[0] == pytest.approx(m[3]) and m[1] == pytest.approx(m[2])
    m = physics.mix(hover, 0.0, 0.2, 0.0, v)
    assert m[0] > m[3] and m[1] > m[2] and m[0] == pytest.approx(m[1])
    m = physics.mix(hover, 0.0, 0.0, 0.02, v)
    assert m[1] > m[0] and m[3] > m[2] and m[1] == pytest.approx(m[3])


def test_mix_saturation_keeps_roll_pitch_ratio(x450):
    v = x450
    rng = np.random.default_rng(1)
    for _ in range(200):
        thrust = rng.uniform(0.2, 0.9) * v.thrust_max_n
        angle = rng.uniform(-math.pi, math.pi)
        # the roll/pitch spread over the motors is (|tx| + |ty|) / (2 lever) in squared speed;
        # ask for 1.2x to 5x the motor range hi - lo
        ca, sa = math.cos(angle), math.sin(angle)
        mag = rng.uniform(1.2, 5.0) * 2.0 * v.lever * (v.speed2_max - v.speed2_min) / (abs(ca) + abs(sa))
        tx, ty = mag * ca, mag * sa
        tz = rng.uniform(-1, 1) * v.moment_coeff * v.speed2_max
        m = physics.mix(thrust, tx, ty, tz, v)
        for mi in m:
            assert v.motor_min_rad_s - 1e-9 <= mi <= v.motor_max_rad_s + 1e-9
        _, gx, gy, _ = physics.wrench_from_motor_speeds(*m, v)
        # direction of the roll/pitch torque kept: same ratio (cross product ~ 0)
        assert abs(gx * ty - gy * tx) <= 1e-9 * mag * mag
        assert gx * tx + gy * ty > 0.0
        assert math.hypot(gx, gy) < mag
        # scaled to use the whole range: one motor at each limit
        assert max(m) == pytest.approx(v.motor_max_rad_s, rel=1e-12)
        assert min(m) == pytest.approx(v.motor_min_rad_s, rel=1e-12)


def test_mix_thrust_gives_way_before_roll_pitch(x450):
    """Roll/pitch spread fits but not at this collective: thrust shifts, torques exact."""
    v = x450
    tx = 0.2 * v.lever * v.speed2_max         # spread 0.4 of the squared range
    thrust = 0.98 * v.thrust_max_n
    m = physics.mix(thrust, tx, 0.0, 0.0, v)
    f, gx, gy, gz = physics.wrench_from_motor_speeds(*m, v)
    assert gx == pytest.approx(tx, rel=1e-9)
    assert gy == pytest.approx(0.0, abs=1e-9 * tx)
    assert f < thrust
    assert max(m) == pytest.approx(v.motor_max_rad_s, rel=1e-12)


def test_mix_yaw_gives_way_first(x450):
    v = x450
    thrust = v.hover_thrust_n
    tx, ty = 0.3, -0.2                          # N m, modest
    tz = 5.0 * v.moment_coeff * v.speed2_max    # impossible yaw demand
    m = physics.mix(thrust, tx, ty, tz, v)
    f, gx, gy, gz = physics.wrench_from_motor_speeds(*m, v)
    assert f == pytest.approx(thrust, rel=1e-9)
    assert gx == pytest.approx(tx, rel=1e-9)
    assert gy == pytest.approx(ty, rel=1e-9)
    assert 0.0 < gz < tz                        # reduced, same sign
    # it used all the headroom: some motor sits at a limit
    lims = (v.motor_min_rad_s, v.motor_max_rad_s)
    assert min(abs(mi - l) for mi in m for l in lims) < 1e-9 * v.motor_max_rad_s
    for mi in m:
        assert v.motor_min_rad_s - 1e-9 <= mi <= v.motor_max_rad_s + 1e-9
    # negative yaw too
    m = physics.mix(thrust, tx, ty, -tz, v)
    f, gx, gy, gz = physics.wrench_from_motor_speeds(*m, v)
    assert gx == pytest.approx(tx, rel=1e-9) and gy == pytest.approx(ty, rel=1e-9)
    assert -tz < gz < 0.0


# --------------------------------------------------------------------------------------
# Rigid body
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("yaw", [0.0, 1.2])
def test_hover_equilibrium(x450, yaw):
    v = x450
    x = physics.hover_state(1.0, -2.0, 9.5, yaw, v)
    x0 = list(x)
    stepper = physics.RigidBodyStepper(v, DT)
    cmd = [v.hover_motor_rad_s] * 4
    for _ in range(2000):
        stepper.step(x, cmd, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    # 4 k_t w^2 = m g to ~1 ulp: a residual accel ~1e-15 moves the vehicle ~1e-15 m in 2 s
    for i in (physics.PX, physics.PY, physics.PZ):
        assert abs(x[i] - x0[i]) < 1e-9
    for i in range(physics.QW, physics.M4 + 1):
        assert abs(x[i] - x0[i]) < 1e-9
    assert physics.euler_from_state(x)[2] == pytest.approx(yaw, abs=1e-12)


def test_free_fall(x450_cfg):
    v = _free_model(x450_cfg)
    x = physics.hover_state(0.0, 0.0, 100.0, 0.4, v)
    for i in (physics.M1, physics.M2, physics.M3, physics.M4):
        x[i] = 0.0
    stepper = physics.RigidBodyStepper(v, DT)
    for _ in range(1000):
        stepper.step(x, [0.0] * 4, (3.0, -1.0, 0.5), (0.0, 0.0, 0.0))   # wind has no effect without drag
    # RK4 is exact for constant acceleration; 1000 steps of rounding at |z| ~ 100 -> ~1e-11
    assert x[physics.PZ] == pytest.approx(100.0 - 0.5 * G, abs=1e-9)
    assert x[physics.VZ] == pytest.approx(-G, abs=1e-9)
    assert abs(x[physics.PX]) < 1e-12 and abs(x[physics.PY]) < 1e-12


def _spin(v, w0, t_end=2.0):
    x = physics.hover_state(0.0, 0.0, 50.0, 0.0, v)
    q0 = _quat_from_euler(0.3, -0.2, 0.5)
    x[physics.QW], x[physics.QX], x[physics.QY], x[physics.QZ] = q0
    for i in (physics.M1, physics.M2, physics.M3, physics.M4):
        x[i] = 0.0
    x[physics.WX], x[physics.WY], x[physics.WZ] = w0
    stepper = physics.RigidBodyStepper(v, DT)
    inertia = np.diag([v.ixx, v.iyy, v.izz])

    def invariants(x):
        q = (x[physics.QW], x[physics.QX], x[physics.QY], x[physics.QZ])
        w = np.array([x[physics.WX], x[physics.WY], x[physics.WZ]])
        return _rot(q) @ inertia @ w, 0.5 * w @ inertia @ w, w

    L0, E0, _ = invariants(x)
    ws = []
    for k in range(int(round(t_end / DT))):
        stepper.step(x, [0.0] * 4, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        ws.append((x[physics.WX], x[physics.WY], x[physics.WZ]))
    L1, E1, w1 = invariants(x)
    return L0, E0, L1, E1, np.array(ws)


@pytest.mark.parametrize("inertia", [None, (0.0211, 0.03, 0.0366)])   # X450 (symmetric) and asymmetric
def test_torque_free_spin_conserves_momentum_and_energy(x450_cfg, inertia):
    extra = {} if inertia is None else {"inertia_kg_m2": inertia}
    v = _free_model(x450_cfg, **extra)
    L0, E0, L1, E1, ws = _spin(v, (3.0, 1.0, 2.0))
    # RK4 at h|w| ~ 4e-3: local error ~ (h w)^5, 2000 steps -> ~1e-9 relative; 1e-6 leaves room
    assert np.linalg.norm(L1 - L0) <= 1e-6 * np.linalg.norm(L0)
    assert abs(E1 - E0) <= 1e-6 * E0
    # the body rates really change (gyroscopic coupling is exercised), or the test is vacuous
    assert np.max(np.abs(ws - ws[0])) > 0.5


def test_symmetric_top_precession(x450_cfg):
    """Ixx = Iyy: wz constant, (wx, wy) rotates at Omega = (Izz - Ixx)/Ixx * wz (analytic)."""
    v = _free_model(x450_cfg)
    w0 = (3.0, 1.0, 2.0)
    _, _, _, _, ws = _spin(v, w0)
    t = (np.arange(len(ws)) + 1) * DT
    omega = (v.izz - v.ixx) / v.ixx * w0[2]
    wx = w0[0] * np.cos(omega * t) - w0[1] * np.sin(omega * t)
    wy = w0[0] * np.sin(omega * t) + w0[1] * np.cos(omega * t)
    # RK4 phase error ~ (h Omega)^4 Omega t / 120 -> ~1e-13; 1e-9 absolute on O(3) rad/s
    np.testing.assert_allclose(ws[:, 0], wx, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ws[:, 1], wy, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ws[:, 2], w0[2], rtol=0, atol=1e-12)


def test_plant_thrust_axis_matches_laws_convention(x450_cfg):
    """A tilted vehicle at full hover thrust accelerates along laws.thrust_direction."""
    v = _free_model(x450_cfg)
    for roll, pitch, yaw in [(0.0, 0.3, 0.0), (0.3, 0.0, 0.0), (0.2, -0.35, 1.3)]:
        x = physics.hover_state(0.0, 0.0, 10.0, 0.0, v)
        x[physics.QW], x[physics.QX], x[physics.QY], x[physics.QZ] = _quat_from_euler(roll, pitch, yaw)
        assert physics.euler_from_state(x) == pytest.approx((roll, pitch, yaw), abs=1e-14)
        stepper = physics.RigidBodyStepper(v, DT)
        stepper.step(x, [v.hover_motor_rad_s] * 4, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        acc = np.array([x[physics.VX], x[physics.VY], x[physics.VZ] + G * DT]) / DT
        expected = np.array(laws.thrust_direction(roll, pitch, yaw)) * G
        np.testing.assert_allclose(acc, expected, rtol=0, atol=1e-9)


def _drive(stepper, x, v, steps):
    """Deterministic, per-vehicle, varying motor commands and wind."""
    for i in range(steps):
        s = math.sin(0.01 * i)
        cmd = physics.mix(v.hover_thrust_n * (1.0 + 0.1 * s), 0.05 * s, -0.03 * math.cos(0.02 * i),
                          0.002 * s, v)
        stepper.step(x, cmd, (1.5 * s, -0.5, 0.2), (0.1, 0.0, -0.05 * s))


def test_compiled_step_of_one_vehicle_equals_the_float_step_to_the_last_bit(x450):
    """The emulator steps one vehicle with numba's compilation of physics_step where numba is
    installed, and on floats where it is not: the same flight either way."""
    pytest.importorskip("numba")
    v = x450
    states = []
    for compiled in (False, True):
        x = physics.hover_state(0.3, -1.0, 9.5, 0.7, v)
        stepper = physics.RigidBodyStepper(v, DT, compiled=compiled)
        assert (stepper._single_step is not None) == compiled
        _drive(stepper, x, v, 3000)
        assert all(type(c) is float for c in x)
        states.append(x)
    assert states[0] == states[1]
    assert abs(states[0][physics.PX] - 0.3) > 1e-3  # it did move


def _rates_before_linear_drag(vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, u, c):
    """_rigid_body_rates as it was before the linear drag and the angular damping (a copy):
    the reference that the zero defaults must reproduce bit for bit."""
    tpm = u[10]
    avx, avy, avz = vx - u[4], vy - u[5], vz - u[6]
    ax = tpm * 2.0 * (qx * qz + qw * qy) - c[physics.C_DRAG_X] * avx * abs(avx) + u[7]
    ay = tpm * 2.0 * (qy * qz - qw * qx) - c[physics.C_DRAG_Y] * avy * abs(avy) + u[8]
    az = tpm * (1.0 - 2.0 * (qx * qx + qy * qy)) - c[physics.C_DRAG_Z] * avz * abs(avz) + u[9] - G
    hx, hy, hz = 0.5 * wx, 0.5 * wy, 0.5 * wz
    dqw = -(qx * hx + qy * hy + qz * hz)
    dqx = qw * hx + qy * hz - qz * hy
    dqy = qw * hy + qz * hx - qx * hz
    dqz = qw * hz + qx * hy - qy * hx
    dwx = u[11] - c[physics.C_GYRO_X] * wy * wz
    dwy = u[12] - c[physics.C_GYRO_Y] * wz * wx
    dwz = u[13] - c[physics.C_GYRO_Z] * wx * wy
    return ax, ay, az, dqw, dqx, dqy, dqz, dwx, dwy, dwz


class _ReferenceStepper(physics.RigidBodyStepper):
    """The uncompiled stepper with another step function."""

    def __init__(self, vehicle, dt_s, step, n=None):
        super().__init__(vehicle, dt_s, n=n, compiled=False)
        self._step = step

    def step(self, x, motor_cmd, wind, accel_disturbance):
        u = self.u
        u[0], u[1], u[2], u[3] = motor_cmd
        u[4], u[5], u[6] = wind
        u[7], u[8], u[9] = accel_disturbance
        self._step(x, u, self.c, self.dt_s)


def _bits(values):
    return np.asarray(values, dtype=float).tobytes()  # the sign of a zero included


def test_no_linear_drag_or_damping_is_the_step_before_them_to_the_last_bit(x450_cfg):
    """The two optional terms at their default 0 change no bit of any vehicle's flight (the
    X450's quadratic drag, wind and disturbances on): floats, compiled and a batch."""
    v = physics.vehicle_model(x450_cfg)
    assert v.linear_drag_n_per_m_s == v.angular_damping_n_m_per_rad_s == (0.0, 0.0, 0.0)
    before = physics._make_physics_step(_rates_before_linear_drag)
    x_ref = physics.hover_state(0.3, -1.0, 9.5, 0.7, v)
    _drive(_ReferenceStepper(v, DT, before), x_ref, v, 3000)
    assert abs(x_ref[physics.PX] - 0.3) > 1e-3  # it did move
    for compiled in (False, True) if _has_numba() else (False,):
        x = physics.hover_state(0.3, -1.0, 9.5, 0.7, v)
        _drive(physics.RigidBodyStepper(v, DT, compiled=compiled), x, v, 3000)
        assert _bits(x) == _bits(x_ref), compiled
    masses = np.array([1.2, 1.515, 1.9])
    vb = physics.vehicle_model(x450_cfg, overrides={"mass_kg": masses})
    xs = [physics.hover_state(np.zeros(3), np.arange(3.0), 9.5 + np.zeros(3), np.zeros(3), vb, n=3)
          for _ in range(2)]
    _drive(_ReferenceStepper(vb, DT, before, n=3), xs[0], vb, 500)
    _drive(physics.RigidBodyStepper(vb, DT, n=3, compiled=False), xs[1], vb, 500)
    assert _bits(xs[0]) == _bits(xs[1])


def _has_numba():
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def _coast(v, x, seconds, wind=(0.0, 0.0, 0.0), compiled=True):
    """Motors off, x stepped for `seconds`; the states after every step."""
    for i in (physics.M1, physics.M2, physics.M3, physics.M4):
        x[i] = 0.0
    stepper = physics.RigidBodyStepper(v, DT, compiled=compiled)
    states = []
    for _ in range(int(round(seconds / DT))):
        stepper.step(x, [0.0] * 4, wind, (0.0, 0.0, 0.0))
        states.append(list(x))
    return np.array(states)


def test_linear_drag_slows_a_coasting_body_at_c_over_m(x450_cfg):
    """m v' = -c (v - w_air) - m g e3 per world axis, whatever the attitude: v = w + (v0 - w)
    e^(-c t / m) in x and y, v -> -m g / c in z (and the positions, their integrals)."""
    c = (1.0, 2.0, 0.5)
    v = _free_model(x450_cfg, linear_drag_n_per_m_s=c)
    m = v.mass_kg
    x = physics.hover_state(0.0, 0.0, 100.0, 0.0, v)
    x[physics.QW], x[physics.QX], x[physics.QY], x[physics.QZ] = _quat_from_euler(0.4, -0.3, 1.1)  # tilted, yawed
    v0 = np.array([3.0, -2.0, 1.5])
    x[physics.VX], x[physics.VY], x[physics.VZ] = v0
    wind = np.array([0.5, 0.0, 0.0])
    states = _coast(v, x, 1.0, wind=tuple(wind))
    t = (np.arange(len(states)) + 1) * DT
    k = np.array(c) / m
    v_end = wind - np.array([0.0, 0.0, G]) / k  # the terminal velocity, relative to the air
    vel = v_end + (v0 - v_end) * np.exp(-np.outer(t, k))
    pos = np.array([0.0, 0.0, 100.0]) + np.outer(t, v_end) + (v0 - v_end) * (1.0 - np.exp(-np.outer(t, k))) / k
    # RK4 at h k <= 1.4e-3: local error (h k)^5 / 120 ~ 1e-17 of |v|; rounding dominates
    np.testing.assert_allclose(states[:, physics.VX:physics.VZ + 1], vel, rtol=0, atol=1e-12)
    np.testing.assert_allclose(states[:, physics.PX:physics.PZ + 1], pos, rtol=0, atol=1e-11)
    # the attitude is untouched (no torque, no rate): the drag acts in the world frame
    assert np.all(states[:, physics.WX:physics.WZ + 1] == 0.0)
    assert abs(states[-1, physics.VX] - v0[0]) > 0.5  # it did slow down


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_angular_damping_decays_a_body_rate_at_c_over_i(x450_cfg, axis):
    """I w' = -c w about a principal axis (no gyroscopic term): w = w0 e^(-c t / I)."""
    c = [0.0, 0.0, 0.0]
    c[axis] = (0.025, 0.05, 0.03)[axis]
    v = _free_model(x450_cfg, inertia_kg_m2=(0.0211, 0.03, 0.0366), angular_damping_n_m_per_rad_s=c)
    inertia = (v.ixx, v.iyy, v.izz)[axis]
    x = physics.hover_state(0.0, 0.0, 100.0, 0.3, v)
    x[physics.WX + axis] = 4.0
    states = _coast(v, x, 1.0)
    t = (np.arange(len(states)) + 1) * DT
    w = 4.0 * np.exp(-c[axis] / inertia * t)
    np.testing.assert_allclose(states[:, physics.WX + axis], w, rtol=1e-12, atol=0)
    others = [physics.WX + a for a in range(3) if a != axis]
    assert np.all(states[:, others] == 0.0)
    assert states[-1, physics.WX + axis] < 0.5 * 4.0  # it did decay (c / I >= 1.2 s^-1)


def test_angular_damping_is_in_the_body_frame(x450_cfg):
    """c_w = lambda I on every body axis: the angular momentum in the world decays as
    e^(-lambda t) and the energy as e^(-2 lambda t), through the gyroscopic coupling of an
    asymmetric body (a world-frame damping would not give either)."""
    inertia = (0.0211, 0.03, 0.0366)
    lam = 0.8
    v = _free_model(x450_cfg, inertia_kg_m2=inertia, angular_damping_n_m_per_rad_s=[lam * i for i in inertia])
    L0, E0, L1, E1, ws = _spin(v, (3.0, 1.0, 2.0), t_end=2.0)
    decay = math.exp(-lam * 2.0)
    np.testing.assert_allclose(L1, L0 * decay, rtol=0, atol=1e-9 * np.linalg.norm(L0))
    assert E1 == pytest.approx(E0 * decay * decay, rel=1e-9)
    assert np.max(np.abs(ws - ws[0])) > 0.5  # the rates really coupled


def test_compiled_step_equals_the_float_step_with_linear_drag_and_damping(x450_cfg):
    """The new terms non-zero (with the X450's quadratic drag): numba's compilation of the
    one source gives the float step's flight to the last bit, and a batch gives the singles'."""
    pytest.importorskip("numba")
    v = physics.vehicle_model(x450_cfg, overrides={"linear_drag_n_per_m_s": (0.3, 0.6, 0.9),
                                                   "angular_damping_n_m_per_rad_s": (0.02, 0.03, 0.05)})
    states = []
    for compiled in (False, True):
        x = physics.hover_state(0.3, -1.0, 9.5, 0.7, v)
        _drive(physics.RigidBodyStepper(v, DT, compiled=compiled), x, v, 3000)
        states.append(x)
    assert _bits(states[0]) == _bits(states[1])
    plain = physics.vehicle_model(x450_cfg)
    x = physics.hover_state(0.3, -1.0, 9.5, 0.7, plain)
    _drive(physics.RigidBodyStepper(plain, DT), x, plain, 3000)
    assert abs(x[physics.PX] - states[0][physics.PX]) > 1e-4  # the terms did act
    lin = np.array([0.0, 0.5, 1.0])
    damp = np.array([0.0, 0.025, 0.05])
    vb = physics.vehicle_model(x450_cfg, overrides={"linear_drag_n_per_m_s": (lin, lin, lin),
                                                    "angular_damping_n_m_per_rad_s": (damp, damp, damp)})
    xb = physics.hover_state(np.zeros(3), np.zeros(3), 9.5 + np.zeros(3), np.zeros(3), vb, n=3)
    _drive(physics.RigidBodyStepper(vb, DT, n=3), xb, vb, 500)
    for j in range(3):
        vs = physics.vehicle_model(x450_cfg, overrides={"linear_drag_n_per_m_s": (lin[j],) * 3,
                                                        "angular_damping_n_m_per_rad_s": (damp[j],) * 3})
        xs = physics.hover_state(0.0, 0.0, 9.5, 0.0, vs)
        _drive(physics.RigidBodyStepper(vs, DT), xs, vs, 500)
        np.testing.assert_allclose([c[j] for c in xb], xs, rtol=1e-12, atol=1e-12)


def test_batch_of_vehicles_equals_single_runs(x450_cfg):
    masses = np.array([1.2, 1.515, 1.9])
    arms = np.array([0.5, 0.63, 0.7])
    vb = physics.vehicle_model(x450_cfg, overrides={"mass_kg": masses, "arm_length_m": arms})
    xb = physics.hover_state(np.zeros(3), np.array([0.0, 1.0, 2.0]), 9.5 + np.zeros(3),
                             np.array([0.0, 0.5, -1.0]), vb, n=3)
    _drive(physics.RigidBodyStepper(vb, DT, n=3), xb, vb, 500)
    for j in range(3):
        vs = physics.vehicle_model(x450_cfg, overrides={"mass_kg": float(masses[j]), "arm_length_m": float(arms[j])})
        xs = physics.hover_state(0.0, float(j), 9.5, [0.0, 0.5, -1.0][j], vs)
        _drive(physics.RigidBodyStepper(vs, DT), xs, vs, 500)
        # same arithmetic in numpy and in floats; math vs numpy sqrt/trig differ by <= 1 ulp
        np.testing.assert_allclose([c[j] for c in xb], xs, rtol=1e-12, atol=1e-12)
        # and the vehicles did move apart (else the check is vacuous)
        assert abs(xs[physics.PX]) > 1e-3


@pytest.fixture(scope="module")
def lissajous():
    return config.load_scenario("paper-lissajous"), config.load_controller("ladrc-cism")


@pytest.mark.parametrize("compiled", [False, True], ids=["numpy-physics", "numba-physics"])
def test_sim_batch_equals_single_runs(lissajous, compiled):
    if compiled:
        pytest.importorskip("numba")
    scenario, controller = lissajous
    batch = sim.simulate(scenario, controller, seeds=[1, 2, 3], duration_s=3, compiled=compiled)
    singles = [sim.simulate(scenario, controller, seeds=s, duration_s=3) for s in (1, 2, 3)]
    assert batch.samples == singles[0].samples == 151        # 3 s at 50 Hz, both ends
    for j, single in enumerate(singles):
        assert set(single.columns) == set(batch.columns)
        for name, col in single.columns.items():
            b = np.asarray(batch.columns[name])
            assert b.shape == (151, 3)
            np.testing.assert_allclose(b[:, j], col, rtol=1e-9, atol=1e-9, err_msg=name)
        for name, col in single.internals.items():
            np.testing.assert_allclose(np.asarray(batch.internals[name])[:, j], col, rtol=1e-9, atol=1e-9,
                                       err_msg=name)
    # the seeds matter (so the comparison is not vacuous)
    assert np.max(np.abs(singles[0].columns["x"] - singles[1].columns["x"])) > 1e-4


# --------------------------------------------------------------------------------------
# Wind
# --------------------------------------------------------------------------------------

def _wind_cfg(**kw):
    base = dict(mean_m_s=(1.0, -0.5, 0.0), gust_max_m_s=3.5, turbulence="dryden", seed=1,
                turbulence_intensity_m_s=3.5 / 4, turbulence_speed_m_s=5.0, gust_rate_hz=0.2,
                gust_duration_s=(1.0, 3.0))
    base.update(kw)
    return config.WindConfig(**base)


def _wind_series(cfg, seeds, steps, dt=0.01, like=0.0):
    w = environment.Wind(cfg, 9.5, dt, seeds, like)
    return np.array([w.step(i * dt) for i in range(steps)])


def test_wind_same_seed_same_wind_different_seed_differs():
    cfg = _wind_cfg()
    a = _wind_series(cfg, 7, 2000)
    b = _wind_series(cfg, 7, 2000)
    c = _wind_series(cfg, 8, 2000)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.1


def test_wind_batch_equals_singles():
    cfg = _wind_cfg()
    batch = _wind_series(cfg, [3, 4], 1500, like=np.zeros(2))      # (steps, 3, 2)
    for j, s in enumerate((3, 4)):
        np.testing.assert_allclose(batch[:, :, j], _wind_series(cfg, s, 1500), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("intensity", [3.5 / 4, 3.5])   # default turbulence, and strong enough to hit the cap
def test_gust_never_exceeds_gust_max(intensity):
    cfg = _wind_cfg(turbulence_intensity_m_s=intensity, gust_rate_hz=1.0)
    series = _wind_series(cfg, 11, 30000)       # 300 s at 100 Hz
    gust = series - np.array(cfg.mean_m_s)
    norm = np.linalg.norm(gust, axis=1)
    # the cap is a rescale to gust_max: equality up to a few ulps
    assert np.max(norm) <= cfg.gust_max_m_s * (1.0 + 1e-12)
    assert np.max(norm) > 0.5 * cfg.gust_max_m_s        # gusts really happen
    if intensity == 3.5:
        assert np.max(norm) == pytest.approx(cfg.gust_max_m_s, rel=1e-12)   # the cap binds


@pytest.mark.parametrize("like,seeds", [(0.0, 5), (np.zeros(3), [5, 6, 7])])
def test_wind_without_gusts_or_turbulence_is_the_mean(like, seeds):
    cfg = _wind_cfg(gust_max_m_s=0.0, turbulence="none", turbulence_intensity_m_s=0.0)
    w = environment.Wind(cfg, 9.5, 0.01, seeds, like)
    for i in range(500):
        value = w.step(i * 0.01)
        for c in range(3):
            np.testing.assert_array_equal(np.broadcast_to(value[c], np.shape(like)),
                                          np.broadcast_to(cfg.mean_m_s[c], np.shape(like)))


# --------------------------------------------------------------------------------------
# GPS
# --------------------------------------------------------------------------------------

def _fake_state(i, like=0.0):
    x = [0.0 * like] * physics.STATE_SIZE
    x[physics.PX], x[physics.PY], x[physics.PZ] = 1000.0 + i + like, -2.0 * i + like, 0.5 * i + like
    x[physics.VX], x[physics.VY], x[physics.VZ] = 0.1 * i + like, 7.0 + i + like, -i + like
    return x


@pytest.mark.parametrize("delay_s", [0.0, 0.03, 0.045, 0.1])
def test_gps_delivers_truth_delay_steps_earlier(delay_s):
    cfg = config.GpsConfig(rate_hz=50.0, noise_std_m=0.0, delay_s=delay_s, velocity_noise_std_m_s=0.0)
    initial = _fake_state(-1)            # distinguishable from every recorded truth
    gps = environment.Gps(cfg, DT, 1, initial)
    assert gps.period_steps == 20
    assert gps.delay_steps == int(round(delay_s / DT))
    samples = 0
    for i in range(600):
        x = _fake_state(i)
        gps.record(i, x)
        if i % gps.period_steps == 0:
            pos, vel = gps.sample()
            src = i - gps.delay_steps
            want = _fake_state(src) if src >= 0 else initial
            assert pos == (want[physics.PX], want[physics.PY], want[physics.PZ]), (i, src)
            assert vel == (want[physics.VX], want[physics.VY], want[physics.VZ]), (i, src)
            samples += 1
    assert samples == 30


def test_gps_batch_delay():
    cfg = config.GpsConfig(rate_hz=50.0, noise_std_m=0.0, delay_s=0.1, velocity_noise_std_m_s=0.0)
    like = np.array([0.0, 10.0])
    initial = _fake_state(-1, like)
    gps = environment.Gps(cfg, DT, [1, 2], initial)
    for i in range(400):
        gps.record(i, _fake_state(i, like))
        if i % gps.period_steps == 0:
            pos, _ = gps.sample()
            want = _fake_state(i - 100, like) if i >= 100 else initial
            np.testing.assert_array_equal(pos[0], want[physics.PX])
            np.testing.assert_array_equal(pos[2], want[physics.PZ])
