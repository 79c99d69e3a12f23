"""The emulator's onboard attitude and rate loops (sitl_plant/multicopter.py) in PX4's units,
against hand computations from PX4's formulas (AttitudeControl::update, RateControl::update,
LowPassFilter2p, AlphaFilter; PX4-Autopilot main 02e73e3b6f), and the autopilot turning their
normalized torque into N m through PX4's control allocation unit."""
import cmath
import math
import os

os.environ.setdefault("MAVLINK20", "1")

import pytest  # noqa: E402

from offboard.config import load_scenario, load_vehicle  # noqa: E402
from offboard.px4 import CASCADE_PARAMS, PARAM_AXES  # noqa: E402
from sitl_plant import multicopter, physics  # noqa: E402
from sitl_plant.autopilot import Setpoint  # noqa: E402
from sitl_plant.server import Emulator  # noqa: E402

PX4_DEFAULTS = {name: spec[0] for name, spec in CASCADE_PARAMS.items()}
IMU_DT_S = 0.004  # SIH's 250 Hz


class _Sink:
    def write(self, buf):
        pass


def control(**params):
    gains = multicopter.AttitudeRateGains({**PX4_DEFAULTS, **params})
    return multicopter.AttitudeRateControl(gains, IMU_DT_S)


def test_the_attitude_p_is_px4s_quaternion_error_with_yaw_weighted():
    c = control()
    # roll 0.1 rad to go: 2 sin(0.05) of error times MC_ROLL_P 4
    assert c.rate_setpoint((0.0, 0.0, 0.0), (0.1, 0.0, 0.0)) == pytest.approx((4.0 * 2 * math.sin(0.05), 0.0, 0.0))
    # yaw 0.2 rad to go, level: the yaw part scaled by MC_YAW_WEIGHT 0.4, the gain by 1 / 0.4
    yaw_rate = (2.8 / 0.4) * 2 * math.sin(0.4 * 0.2 / 2)
    assert c.rate_setpoint((0.0, 0.0, 0.0), (0.0, 0.0, 0.2)) == pytest.approx((0.0, 0.0, yaw_rate))
    # a big error: each axis limited to MC_*RATE_MAX (220, 220, 200 deg/s)
    for target, limited in (((1.2, 0.0, 0.0), (math.radians(220), 0.0, 0.0)),
                            ((0.0, -1.2, 0.0), (0.0, -math.radians(220), 0.0)),
                            ((0.0, 0.0, 2.0), (0.0, 0.0, math.radians(200)))):
        assert c.rate_setpoint((0.0, 0.0, 0.0), target) == pytest.approx(limited)
    # the yaw rate feedforward is about the world's vertical: rolled by 0.3 rad, it shows on y and z
    ff = c.rate_setpoint((0.3, 0.0, 0.0), (0.3, 0.0, 0.0), yaw_rate_ff=1.0)
    assert ff == pytest.approx((0.0, math.sin(0.3), math.cos(0.3)))


def test_the_rate_loop_is_px4s_pid_in_normalized_torque():
    c = control(MC_ROLLRATE_K=2.0)
    rate_sp = (1.0, -0.5, 0.5)
    # first sample at rest: the filters start at the gyro, so only P acts (K P e)
    tx, ty, tz = c.torque(rate_sp, (0.0, 0.0, 0.0), landed=False)
    yaw_alpha = IMU_DT_S / (IMU_DT_S + 1.0 / (2 * math.pi * 2.0))  # MC_YAW_TQ_CUTOFF 2 Hz
    assert (tx, ty, tz) == pytest.approx((2.0 * 0.15 * 1.0, 0.15 * -0.5, yaw_alpha * 0.2 * 0.5))
    # the integrator: K I e dt, reduced by 1 - (e / 400 deg/s)^2
    i_factor = 1.0 - (1.0 / math.radians(400.0)) ** 2
    assert c.integral[0] == pytest.approx(2.0 * 0.2 * i_factor * 1.0 * IMU_DT_S)
    # saturated upwards on roll: its positive error no longer integrates; landed: nothing does
    before = c.integral
    c.allocated((0.5, 0.0, 0.0))
    c.torque(rate_sp, (0.0, 0.0, 0.0), landed=False)
    assert c.integral[0] == before[0] and c.integral[1] < before[1]
    frozen = c.integral
    c.torque(rate_sp, (0.0, 0.0, 0.0), landed=True)
    assert c.integral == frozen


def test_the_integrator_stops_at_its_limit():
    c = control(MC_RR_INT_LIM=0.01)
    for _ in range(500):
        c.torque((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), landed=False)
    assert c.integral[0] == pytest.approx(0.01)


def test_the_d_term_acts_on_the_filtered_gyros_derivative():
    c = control(MC_YAW_TQ_CUTOFF=0.0)
    c.torque((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), landed=True)
    tx, _, _ = c.torque((0.0, 0.0, 0.0), (0.1, 0.0, 0.0), landed=True)  # a gyro step of 0.1 rad/s
    b0, b1, b2, a1, a2 = multicopter.lowpass2p_coefficients(250.0, 40.0)
    filtered = b0 * 0.1  # the step's first output from rest at 0
    rate_dot = (IMU_DT_S / (IMU_DT_S + 1.0 / (2 * math.pi * 20.0))) * filtered / IMU_DT_S  # IMU_DGYRO_CUTOFF 20 Hz
    assert tx == pytest.approx(-0.15 * filtered - 0.003 * rate_dot)


def test_the_gyro_filter_is_a_butterworth_at_its_cutoff():
    b0, b1, b2, a1, a2 = multicopter.lowpass2p_coefficients(250.0, 40.0)

    def gain(f_hz):
        z = cmath.exp(-2j * math.pi * f_hz / 250.0)
        return abs((b0 + b1 * z + b2 * z * z) / (1 + a1 * z + a2 * z * z))
    assert gain(0.0) == pytest.approx(1.0) and gain(40.0) == pytest.approx(math.sqrt(0.5))
    assert multicopter.lowpass2p_coefficients(250.0, 0.0) == (1.0, 0.0, 0.0, 0.0, 0.0)  # 0: off, as PX4
    assert multicopter.lowpass2p_coefficients(250.0, 130.0) == (1.0, 0.0, 0.0, 0.0, 0.0)  # above Nyquist: off


def test_the_autopilots_torque_is_the_normalized_torque_times_pxs_allocation_unit():
    """A rate setpoint in OFFBOARD on SIH's airframe: the motors make K P e normalized units of
    roll torque, each 2 k_t L w_max^2 = 2 x 5 N x 0.2 m x sqrt(2) = 2.83 N m (PX4's allocation
    on SIH's square X)."""
    emu = Emulator(load_scenario("px4-sih-lissajous"), out=_Sink())
    ap = emu.ap
    ap.armed, ap.landed, ap.mode, ap.pos, ap.vel = True, False, "OFFBOARD", (0.0, 0.0, 5.0), (0.0, 0.0, 0.0)
    ap.setpoint = Setpoint("rates", 0.0, rates=(0.4, 0.0, 0.0), thrust_norm=0.5)
    cmd = ap.on_imu(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    thrust, tx, ty, tz = physics.wrench_from_motor_speeds(*cmd, ap.model)
    unit = load_vehicle("px4-sih-quadx").torque_max_nm[0]
    assert unit == pytest.approx(2 * 5.0 * 0.2 * math.sqrt(2), rel=1e-5)  # the file's arm, 0.282843 m
    assert tx == pytest.approx(0.15 * 0.4 * unit) and thrust == pytest.approx(0.5 * 20.0)
    assert ty == pytest.approx(0.0, abs=1e-12) and tz == pytest.approx(0.0, abs=1e-12)


def test_a_parameter_set_is_flown_at_once():
    emu = Emulator(load_scenario("px4-sih-lissajous"), out=_Sink())
    emu.params.set("MC_ROLLRATE_P", 0.3)
    emu.protocol.apply_param("MC_ROLLRATE_P")
    assert emu.ap.attitude_rate.g.p[0] == pytest.approx(0.3)
    emu.params.set("MPC_XY_P", 1.5)
    emu.protocol.apply_param("MPC_XY_P")
    assert emu.ap.ctrl.cfg.position["x"]["kp_pos"] == emu.ap.ctrl.cfg.position["y"]["kp_pos"] == pytest.approx(1.5)


@pytest.mark.parametrize("vehicle_name", ["x450", "px4-sih-quadx"])
def test_the_rates_interfaces_time_constants_ask_px4s_rate_loop_for_the_demanded_acceleration(vehicle_name):
    """`fly --setpoint rates` sends w_sp = w + tau alpha with tau from the autopilot's MC_*RATE_P
    and _K (VehicleConfig.rate_loop_time_constants_s): PX4's rate P then makes the angular
    acceleration alpha on the vehicle, on each axis (the yaw torque before its low-pass)."""
    vehicle = load_vehicle(vehicle_name)
    params = {**PX4_DEFAULTS, **dict(vehicle.autopilot_params)}
    gains = multicopter.AttitudeRateGains(params)
    tau = vehicle.rate_loop_time_constants_s([params[f"MC_{a}RATE_P"] for a in PARAM_AXES],
                                             [params[f"MC_{a}RATE_K"] for a in PARAM_AXES])
    rate = (0.3, -0.2, 0.1)
    demand = (12.0, -7.0, 2.5)  # rad/s^2
    rate_sp = tuple(w + t * a for w, t, a in zip(rate, tau, demand))
    # the rate loop's P alone acts (no integral yet, no rate derivative, no feedforward by default)
    no_d = (0.0, 0.0, 0.0)
    torque_norm = multicopter.rate_torque(rate_sp, rate, no_d, (0.0, 0.0, 0.0), gains.p, gains.d, gains.ff)
    delivered = tuple(n * unit / i for n, unit, i in zip(torque_norm, vehicle.torque_max_nm, vehicle.inertia_kg_m2))
    assert delivered == pytest.approx(demand, rel=1e-12)
    # the yaw loop is an order slower than roll and pitch (PX4's MC_YAWRATE_P on a small yaw moment)
    assert tau[2] > 5.0 * tau[0] and tau[0] == tau[1]


def test_the_compiled_loops_fly_the_same_floats_as_the_source():
    """With numba, the emulator from --speed 10 on flies the attitude and rate loops and the
    allocation as numba compiles them from this source: the same rate setpoints, torques,
    motor commands and saturation flags to the last bit, over attitudes, targets, gyros,
    thrusts and saturations that exercise every branch (the integrator's cut and clamp,
    landed, the yaw feedforward, a target opposite the attitude, the mixer's limits)."""
    pytest.importorskip("numba")
    import random
    rng = random.Random(7)
    gains = multicopter.AttitudeRateGains({**PX4_DEFAULTS, "MC_RR_INT_LIM": 0.05})
    source = multicopter.AttitudeRateControl(gains, IMU_DT_S, compiled=False)
    compiled = multicopter.AttitudeRateControl(gains, IMU_DT_S, compiled=True)
    assert compiled._rate_control is not multicopter.rate_control  # numba's, not the source
    assert compiled._rate_control_and_allocate is not multicopter.rate_control_and_allocate
    vehicle = load_vehicle("x450")
    mixer, unit = physics.mixer_of(physics.vehicle_model(vehicle)), vehicle.torque_max_nm
    clamped, saturated = False, set()
    for k in range(3000):
        att = tuple(rng.uniform(-1.0, 1.0) for _ in range(3))
        target = (math.pi, 0.0, 0.0) if k % 500 == 0 else tuple(rng.uniform(-1.2, 1.2) for _ in range(3))
        yaw_ff = rng.choice((0.0, rng.uniform(-2.0, 2.0)))
        gyro = tuple(rng.gauss(0.0, 2.0) for _ in range(3))
        landed = k % 97 < 5
        saturation = tuple(rng.choice((-0.2, 0.0, 0.0, 0.3)) for _ in range(3))
        thrust_n = rng.uniform(0.0, 1.2) * vehicle.thrust_max_n
        torque_norm = tuple(rng.uniform(-1.5, 1.5) for _ in range(3))
        outs = []
        for c in (source, compiled):
            rate_sp = c.rate_setpoint(att, target, yaw_ff)
            if k % 2:  # the torque, then the allocation as the autopilot did it before they were one call
                outs.append((rate_sp, c.torque(rate_sp, gyro, landed), c.integral, c.rate, c.rate_dot))
                c.allocated(saturation)
            else:
                outs.append((rate_sp, c.motors(rate_sp, gyro, landed, thrust_n, unit, mixer), c.integral, c.rate,
                             c.rate_dot, c.saturated, c.allocate(torque_norm, thrust_n, unit, mixer), c.saturated))
        assert outs[0] == outs[1], k
        clamped = clamped or abs(source.integral[0]) == 0.05
        saturated.update(source.saturated)
    assert clamped  # the roll integrator reached its limit on the way
    assert saturated == {-1, 0, 1}  # and the mixer its limits, both ways
