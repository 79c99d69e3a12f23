"""The EKF2-like position estimate (sitl_plant/estimate.py), alone and as the emulator and
`offboard sim` publish it (environment.position_estimate)."""
import dataclasses
import math
import os

os.environ["MAVLINK20"] = "1"

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import yaml  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from offboard.config import CONFIG_ROOT, ConfigError, PositionEstimateConfig, load_controller, load_scenario  # noqa: E402
from offboard.sim import simulate  # noqa: E402
from sitl_plant import physics  # noqa: E402
from sitl_plant.environment import Imu  # noqa: E402
from sitl_plant.estimate import FusedPosition  # noqa: E402
from sitl_plant.server import Emulator  # noqa: E402

IMU_DT_S = 0.004


def truth(t_s):
    """A 1 m, 0.5 rad/s sine in x (the paper's Lissajous), still in y and z."""
    return (math.sin(0.5 * t_s), 0.0, 5.0), (0.5 * math.cos(0.5 * t_s), 0.0, 0.0)


def fly_estimate(gps_delay_s, gps_rate_hz=10.0, duration_s=20.0, offset_m=0.0, cfg=PositionEstimateConfig("ekf")):
    """The estimate's x and the truth's at each IMU step, the GPS exact but late."""
    gps_period_steps = int(round(1.0 / (gps_rate_hz * IMU_DT_S)))
    delay_steps = int(round(gps_delay_s / IMU_DT_S))
    pos0, vel0 = truth(0.0)
    est = FusedPosition(cfg, gps_period_steps * IMU_DT_S, (pos0[0] + offset_m, pos0[1], pos0[2]), vel0)
    xs, true_xs = [], []
    for i in range(1, int(round(duration_s / IMU_DT_S)) + 1):
        t = i * IMU_DT_S
        est.propagate(t, truth(t)[1])
        if i % gps_period_steps == 0:
            measured_at = max(t - delay_steps * IMU_DT_S, 0.0)
            est.correct(measured_at, *truth(measured_at))
        xs.append(est.pos[0])
        true_xs.append(truth(t)[0][0])
    return np.array(xs), np.array(true_xs)


def lag_s(xs, true_xs):
    """The shift of xs against the truth that matches best [s] (positive: late)."""
    shifts = range(0, 100)
    errors = [np.mean((xs[k:] - true_xs[:len(true_xs) - k]) ** 2) for k in shifts]
    return shifts[int(np.argmin(errors))] * IMU_DT_S


def test_with_no_noise_it_converges_to_the_truth():
    xs, true_xs = fly_estimate(gps_delay_s=0.2, offset_m=0.5)
    assert abs(xs[0] - true_xs[0]) > 0.4
    assert np.max(np.abs(xs[-1000:] - true_xs[-1000:])) < 1e-3  # the last 4 s


@pytest.mark.parametrize("gps_delay_s", [0.1, 0.3])
def test_its_lag_is_much_smaller_than_the_gps_delay(gps_delay_s):
    xs, true_xs = fly_estimate(gps_delay_s)
    assert lag_s(xs, true_xs) <= 0.1 * gps_delay_s
    late = np.array([truth(max(i * IMU_DT_S - gps_delay_s, 0.0))[0][0] for i in range(1, len(xs) + 1)])
    assert lag_s(late, true_xs) == pytest.approx(gps_delay_s, abs=IMU_DT_S)  # the raw GPS's, for scale


def test_a_lost_gps_stops_the_corrections():
    cfg = PositionEstimateConfig("ekf")
    est = FusedPosition(cfg, 0.1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    est.correct(0.0, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for i in range(1, 500):
        est.propagate(i * IMU_DT_S, (0.0, 0.0, 0.0))
    moved = est.pos[0]
    assert 0.0 < moved < 1.0
    for i in range(500, 1000):
        est.propagate(i * IMU_DT_S, (0.0, 0.0, 0.0))
    assert est.pos[0] == pytest.approx(moved)  # held, not drifting on the old innovation


# ----------------------------------------------------------------------------- as published

def scenario_file(tmp_path, **position_estimate):
    data = yaml.safe_load((CONFIG_ROOT / "scenarios" / "paper-lissajous-calm.yaml").read_text())
    data["environment"]["gps"].update(rate_hz=10, delay_s=0.1)
    if position_estimate:
        data["environment"]["position_estimate"] = position_estimate
    path = tmp_path / "estimate.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


class Capture:
    def __init__(self):
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True
        self.messages = []

    def write(self, buf):
        self.messages.extend(self.parser.parse_buffer(bytes(buf)) or [])


def local_positions(path, seconds=2.0):
    out = Capture()
    emu = Emulator(load_scenario(path), out=out)
    emu.protocol.set_interval(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 20000)  # 50 Hz, as `fly` asks
    for _ in range(int(round(seconds / 0.001))):
        emu.step()
    return [m for m in out.messages if m.get_type() == "LOCAL_POSITION_NED"]


@pytest.mark.parametrize("estimate,hz", [({}, 10), ({"type": "ekf"}, 50)])
def test_local_position_ned_follows_the_stream_rate_with_an_ekf_the_gps_rate_without(tmp_path, estimate, hz):
    sent = local_positions(scenario_file(tmp_path, **estimate))
    assert len(sent) == pytest.approx(2.0 * hz, abs=2)


def test_ekf_is_the_default_estimators_zero_delay(tmp_path):
    assert load_scenario(scenario_file(tmp_path)).estimator.position_delay_s == pytest.approx(0.1)
    assert load_scenario(scenario_file(tmp_path, type="ekf")).estimator.position_delay_s == 0.0


def test_the_leso_reads_a_raw_gps_velocity_but_not_an_estimators_by_default(tmp_path):
    """A raw GPS's velocity is white noise about the truth; an estimator's (EKF2's, the
    EKF-like one) may carry a slow error that a velocity-aided observer would follow."""
    assert load_scenario(scenario_file(tmp_path)).estimator.velocity_aided is True
    assert load_scenario(scenario_file(tmp_path, type="ekf")).estimator.velocity_aided is False
    assert load_scenario("px4-sih-lissajous").estimator.velocity_aided is False


def test_sim_flies_its_position_loop_at_the_estimates_rate(tmp_path):
    raw = load_scenario(scenario_file(tmp_path))
    fused = load_scenario(scenario_file(tmp_path, type="ekf", accel_noise_std_m_s2=0.5))
    cfg = load_controller("ladrc-cism")
    for scenario, hz in ((raw, 10), (fused, 50)):
        r = simulate(scenario, cfg)
        assert r.samples == pytest.approx(hz * scenario.duration_s, abs=2)
        assert np.sqrt(np.mean((r.columns["x_true"] - r.columns["x_ref"]) ** 2)) < 0.05  # it tracks


@pytest.mark.parametrize("estimate,message", [
    ({"type": "ekf", "gain": 1}, "unknown key 'environment.position_estimate.gain'"),
    ({"type": "kalman"}, "'environment.position_estimate.type' must be one of gps, ekf"),
    ({"type": "ekf", "rate_hz": 300}, "'environment.position_estimate.rate_hz' must divide"),
])
def test_a_bad_position_estimate_key_is_one_line_naming_it(tmp_path, estimate, message):
    with pytest.raises(ConfigError) as err:
        load_scenario(scenario_file(tmp_path, **estimate))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_gps_default_changes_nothing():
    s = load_scenario("paper-lissajous")
    assert s.position_estimate == PositionEstimateConfig()
    cfg = load_controller("ladrc-cism")
    a = simulate(s, cfg, duration_s=2.0)
    b = simulate(dataclasses.replace(s, position_estimate=PositionEstimateConfig("gps")), cfg, duration_s=2.0)
    assert np.array_equal(a.columns["x"], b.columns["x"])


# ----------------------------------------------------------------------------- the slow tilt error

def test_a_tilt_error_turns_the_acceleration_the_estimator_integrates():
    """EKF2 turns its accelerometer into the world with its own attitude: off the truth by a
    tilt error, it sees the specific force tilted by it, and its velocity runs off by that
    acceleration where the vehicle truly holds still. No error: the same floats as none given."""
    from offboard.laws import GRAVITY_M_S2, thrust_direction
    cfg = PositionEstimateConfig("ekf")
    level = ((0.0, 0.0, 0.3), (0.0, 0.0))
    plain, zero, tilted = (FusedPosition(cfg, 0.125, (0.0, 0.0, 5.0), (0.0, 0.0, 0.0)) for _ in range(3))
    for i in range(1, 26):
        plain.propagate(i * IMU_DT_S, (0.0, 0.0, 0.0))
        zero.propagate(i * IMU_DT_S, (0.0, 0.0, 0.0), level)
        tilted.propagate(i * IMU_DT_S, (0.0, 0.0, 0.0), ((0.0, 0.0, 0.3), (0.01, -0.005)))
    assert zero.vel == plain.vel and zero.pos == plain.pos
    seen = thrust_direction(0.01, -0.005, 0.3)
    expected = [GRAVITY_M_S2 * (s - level_z) * 25 * IMU_DT_S for s, level_z in zip(seen, (0.0, 0.0, 1.0))]
    assert tilted.vel == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert abs(tilted.vel[1]) > 0.009  # 0.1 s of 0.01 rad of roll: about 0.01 m/s


def test_the_imus_tilt_error_has_its_spread_and_time_and_is_off_by_default():
    from offboard.config import ImuConfig
    from sitl_plant.environment import Imu
    from sitl_plant.physics import hover_state, vehicle_model
    x = hover_state(0.0, 0.0, 5.0, 0.0, vehicle_model(load_scenario("paper-lissajous").plant))
    assert Imu(load_scenario("paper-lissajous").imu, 0.001, 1).tilt_noise is None  # no stream drawn
    imu = Imu(ImuConfig(250.0, 0.0, 0.0, tilt_error_std_rad=(0.014, 0.006), tilt_error_time_s=2.5), 0.001, 1)
    samples = np.array([imu.sample(x)[0][:2] for _ in range(250 * 1200)])  # 20 minutes at 250 Hz
    assert samples.std(axis=0) == pytest.approx([0.014, 0.006], rel=0.15)
    lag = int(2.5 * 250)
    for k in range(2):
        e = samples[:, k] - samples[:, k].mean()
        assert np.mean(e[lag:] * e[:-lag]) / np.var(e) == pytest.approx(math.exp(-1.0), abs=0.12)


def test_the_tilt_error_flies_the_same_in_a_batch_as_alone():
    s = load_scenario("px4-sih-lissajous")
    assert s.imu.tilt_error_std_rad[0] > 0.0
    cfg = load_controller("ekf2/ladrc-cism")
    batch = simulate(s, cfg, seeds=[1, 2], duration_s=3.0)
    for k, seed in enumerate((1, 2)):
        alone = simulate(s, cfg, seeds=seed, duration_s=3.0)
        for name in ("x", "y", "roll", "pitch", "x_true"):
            assert np.allclose(batch.columns[name][:, k], alone.columns[name], rtol=0.0, atol=1e-12), name
    assert not np.allclose(batch.columns["roll"][:, 0], batch.columns["roll"][:, 1])  # each its own error


def test_the_accelerometer_reads_the_mean_specific_force_of_its_period_in_body_axes():
    """Imu.specific_force: (v - v_prev) / T + g e3 turned into the body (as the emulator's
    HIGHRES_IMU has it): g up the body z in a level hover; a known acceleration in the world
    turned by the attitude; noise only where the scenario sets some, from its own stream."""
    scenario = load_scenario("paper-lissajous")
    exact = dataclasses.replace(scenario.imu, accel_noise_std_m_s2=0.0)
    imu = Imu(exact, 0.001, 1)
    model = physics.vehicle_model(scenario.vehicle)
    x = physics.hover_state(0.0, 0.0, 5.0, 0.4, model)
    assert imu.specific_force(x) == pytest.approx((0.0, 0.0, 9.80665), abs=1e-12)
    x[physics.VX] += 1.0 * imu.period_s   # 1 m/s^2 east over one period, yawed 0.4 rad
    f = imu.specific_force(x)
    assert f == pytest.approx((math.cos(0.4), -math.sin(0.4), 9.80665), abs=1e-9)
    noisy = Imu(dataclasses.replace(exact, accel_noise_std_m_s2=0.5), 0.001, 1)
    x = physics.hover_state(0.0, 0.0, 5.0, 0.0, model)
    samples = np.array([noisy.specific_force(x) for _ in range(2000)])
    assert samples.std(axis=0) == pytest.approx([0.5, 0.5, 0.5], rel=0.1)
    assert noisy.sample(x) == Imu(exact, 0.001, 1).sample(x)  # its own stream: the rest draw the same
