"""offboard.lag: how late a log's position is behind the acceleration its attitude and
thrust make; read off synthetic flights of a known delay, and said at the end of `fly`
where it differs from the delay the companion was told."""
import json

import numpy as np
import pytest

from conftest import scenario_file
from inprocess import fly_in_process
from offboard import laws, lag
from offboard.cli import main
from offboard.lag import position_lag

MASS_KG = 1.5


def flight(delay_s, duration_s=20.0, rate_hz=50.0, accel_m_s2=1.0, noise_m=0.02, thrust_scale=1.0, seed=1):
    """Rows (t, x, y, roll, pitch, yaw, thrust) of a vehicle whose horizontal acceleration is a
    sum of sinusoids (0.3-2 Hz, exact double integrals), its position delay_s late with GPS
    noise, its attitude and thrust those that make that acceleration at yaw 0.4."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    freqs = 2.0 * np.pi * rng.uniform(0.3, 2.0, (2, 4))
    phases = rng.uniform(0.0, 2.0 * np.pi, (2, 4))
    amps = accel_m_s2 * rng.uniform(0.3, 1.0, (2, 4))

    def accel(at):
        return [np.sum(amps[i] * np.sin(freqs[i] * at[:, None] + phases[i]), axis=1) for i in range(2)]

    def position(at):
        return [np.sum(-amps[i] / freqs[i] ** 2 * np.sin(freqs[i] * at[:, None] + phases[i]), axis=1) for i in range(2)]

    ax, ay = accel(t)
    yaw = np.full_like(t, 0.4)
    fx, fy, fz = MASS_KG * ax, MASS_KG * ay, np.full_like(t, MASS_KG * laws.GRAVITY_M_S2)
    roll, pitch = laws.roll_pitch_from_thrust_direction(fx, fy, fz, yaw)
    thrust = thrust_scale * np.sqrt(fx * fx + fy * fy + fz * fz)
    x, y = (p + rng.normal(0.0, noise_m, t.shape) for p in position(t - delay_s))
    return t, x, y, roll, pitch, yaw, thrust


@pytest.mark.parametrize("delay_s", [0.02, 0.1, 0.25, 0.4])
def test_a_known_delay_is_read_off(delay_s):
    found = position_lag(*flight(delay_s))
    assert found is not None
    assert found.lag_s == pytest.approx(delay_s, abs=0.01)
    assert found.r2 >= lag.R2_MIN and found.spread_s < 0.02


def test_the_mass_and_the_thrust_scale_do_not_matter():
    assert position_lag(*flight(0.2, thrust_scale=1.4)).lag_s == pytest.approx(position_lag(*flight(0.2)).lag_s,
                                                                               abs=1e-9)


def test_a_slow_gps_is_read_too():
    found = position_lag(*flight(0.3, rate_hz=5.0))
    assert found is not None and found.lag_s == pytest.approx(0.3, abs=0.03)


def test_a_flight_that_hardly_accelerates_says_nothing():
    assert position_lag(*flight(0.1, accel_m_s2=0.005)) is None  # a hover: the GPS noise is all there is


def test_a_short_log_or_bad_rows_say_nothing_or_are_left_out():
    assert position_lag(*flight(0.1, duration_s=3.0)) is None
    t, x, y, roll, pitch, yaw, thrust = flight(0.15)
    assert position_lag(t[::-1], x, y, roll, pitch, yaw, thrust) is None  # not in time order
    jumped = t.copy()
    jumped[500:] += 1e7  # a clock that jumped: not read (nor a grid of billions of points made)
    assert position_lag(jumped, x, y, roll, pitch, yaw, thrust) is None
    thrust = thrust.copy()
    thrust[100:110] = np.nan  # a gap in the log
    found = position_lag(t, x, y, roll, pitch, yaw, thrust)
    assert found is not None and found.lag_s == pytest.approx(0.15, abs=0.01)


def test_describe_names_the_fix_only_where_the_delay_told_is_off():
    found = lag.PositionLag(lag_s=0.25, r2=0.9, spread_s=0.01)
    assert "position_delay_s may be off (about 0.25 by this flight)" in lag.describe(found, told_s=0.1)
    assert "position_delay_s" not in lag.describe(found, told_s=0.15)
    assert "position_delay_s" not in lag.describe(found)


def test_fly_says_when_the_gps_is_later_than_it_was_told(tmp_path, capsys):
    """The emulator's GPS 0.25 s late, the companion told 0.1 s: the loops oscillate, and the
    end of the flight says how late the position was and what to set."""
    scenario = scenario_file(tmp_path, "late", "gps: {rate_hz: 50, noise_std_m: 0.02, delay_s: 0.1}",
                             "gps: {rate_hz: 50, noise_std_m: 0.02, delay_s: 0.25}")
    scenario.write_text(scenario.read_text() + "estimator: {position_delay_s: 0.1}\n")
    log = tmp_path / "late.csv"
    code, _ = fly_in_process(scenario=str(scenario), log=log)
    assert code == 0
    stats = json.loads(log.with_suffix(".stats.json").read_text())
    assert stats["position_delay_told_s"] == 0.1
    assert stats["position_lag"]["lag_s"] == pytest.approx(0.25, abs=0.03)
    assert "estimator.position_delay_s may be off (about 0.25 by this flight)" in capsys.readouterr().out
    # the log says what the companion was told, so its report says it again
    assert "position_delay_s=0.1" in log.read_text().splitlines()[0]
    assert main(["report", str(log)]) == 0
    assert "estimator.position_delay_s may be off (about 0.25 by this flight)" in capsys.readouterr().out
