"""Estimation that knows time: the position loop on each sample's own timestamp, the known
measurement delay compensated by prediction (offboard.prediction), and the hover thrust
refined inside the controller, so that sim, tune, sweep and fly fly the same thing."""
import dataclasses
import math

import numpy as np
import pytest

from offboard import laws
from offboard.config import apply_overrides, load_controller, load_scenario
from offboard.controllers import CascadeController, Reference, make_controller
from offboard.metrics import axis_metrics
from offboard.prediction import PRUNE_RECORDS, AccelerationHistory
from offboard.sim import simulate
from offboard.sweep import cell_scenario, score_cell


def _double_integrator(p, v, segments):
    """Exact p, v after piecewise-constant accelerations [(a, duration), ...]."""
    for a, h in segments:
        p, v = p + v * h + 0.5 * a * h * h, v + a * h
    return p, v


def test_history_increments_are_the_exact_double_integral():
    hist = AccelerationHistory(0.0, (1.0, -2.0, 0.5))
    hist.record(0.3, (-1.0, 0.0, 2.0))
    hist.record(0.35, (4.0, 1.0, -3.0))
    hist.record(0.35, (2.0, 1.0, -3.0))   # the same time: replaces
    hist.record(0.2, (3.0, -1.0, 0.0))    # between records (an attitude sample older than a
    #                                       command still on its way): inserted there
    # [0.1, 0.5]: 0.1 s of the first, 0.1 of the inserted, 0.05 of the second, 0.15 of the last
    dv, dp = hist.increments(0.1, 0.5)
    for axis, accs in enumerate(((1.0, 3.0, -1.0, 2.0), (-2.0, -1.0, 0.0, 1.0), (0.5, 0.0, 2.0, -3.0))):
        p, v = _double_integrator(0.0, 0.0, list(zip(accs, (0.1, 0.1, 0.05, 0.15))))
        assert dv[axis] == pytest.approx(v, abs=1e-12)
        assert dp[axis] == pytest.approx(p, abs=1e-12)
    hist.record(0.45, (0.0, 0.0, 0.0))
    hist.record(-1.0, (99.0, 99.0, 99.0))  # older than any query may need: ignored
    assert hist.increments(0.1, 0.45) == hist.increments(0.1, 0.45)
    dv2, _ = hist.increments(0.1, 0.45)
    assert dv2[0] == pytest.approx(0.1 * 1.0 + 0.1 * 3.0 - 0.05 + 0.1 * 2.0, abs=1e-12)


def test_history_two_spans_at_once_are_the_two_spans():
    """increments_on(t0, t1, t2), the position loop's query, gives exactly what two
    increments calls give, across records, a replaced one and past the last."""
    def filled():
        hist = AccelerationHistory(0.0, (1.0, -2.0, 0.5))
        for t, a in ((0.1, (0.3, 0.2, -0.1)), (0.25, (-1.0, 0.4, 2.0)), (0.25, (-0.5, 0.4, 2.0)), (0.3, (2.0, 0.0, 1.0))):
            hist.record(t, a)
        return hist
    one, two = filled(), filled()
    both = one.increments_on(0.05, 0.27, 0.42)
    assert both == (two.increments(0.05, 0.27), two.increments(0.27, 0.42))
    assert both[1] != both[0]  # the spans differ, so the check could fail


def test_history_prunes_what_no_query_reaches_and_stays_exact():
    hist = AccelerationHistory(0.0, (0.0, 0.0, 0.0))
    for k in range(1, 3 * PRUNE_RECORDS):
        hist.record(0.01 * k, (math.sin(k), 0.0, 0.0))
        if k % 7 == 0 and k >= 10:
            dv, dp = hist.increments(0.01 * k - 0.1, 0.01 * k)
            segments = [(math.sin(j), 0.01) for j in range(k - 10, k)]
            p, v = _double_integrator(0.0, 0.0, segments)
            assert dv[0] == pytest.approx(v, abs=1e-9) and dp[0] == pytest.approx(p, abs=1e-9)
    assert len(hist.times) <= PRUNE_RECORDS + 20


def test_leso_with_known_delay_predicts_the_present_exactly():
    """A double integrator with a constant disturbance, measured 0.2 s late at 20 Hz: once the
    observer has converged, its state predicted to now is the present state (the model is
    exact, so is the prediction), though every measurement is 0.2 s old."""
    cfg = load_controller("ladrc-cism")
    scenario = load_scenario("paper-lissajous-calm")
    ctrl = make_controller(cfg, scenario.vehicle, 0.05, 0.004, measurement_delay_s=0.2, attitude_aided=False)
    ctrl.adapt_thrust = False
    ctrl.reset((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    d = (0.3, -0.2, 0.1)                     # constant disturbance [m/s^2]
    dt = 0.05
    p, v = [0.0, 0.0, 5.0], [0.0, 0.0, 0.0]
    past = [(tuple(p), tuple(v))] * 5        # the states of the last 0.2 s, and now
    ref = Reference((1.0, -1.0, 6.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    for k in range(400):
        t = k * dt
        pos_meas, vel_meas = past[-5]          # the state of t - 0.2 s
        ctrl.update_position(pos_meas, vel_meas, ref, t)
        a = ctrl.accel_demand                 # unsaturated here: applied as commanded
        for i in range(3):
            p[i], v[i] = _double_integrator(p[i], v[i], [(a[i] + d[i], dt)])
        past.append((tuple(p), tuple(v)))
        if k > 300:  # the state the law acted on is the true state of its own time
            true_p, true_v = past[-2]
            for i in range(3):
                assert ctrl.position.z_now[i][0] == pytest.approx(true_p[i], abs=1e-6)
                assert ctrl.position.z_now[i][1] == pytest.approx(true_v[i], abs=1e-6)
                assert ctrl.position.z_now[i][2] == pytest.approx(d[i], abs=1e-6)
    assert p == pytest.approx([1.0, -1.0, 6.0], abs=1e-4)


def _delayed(scenario, delay_s, rate_hz=None, compensated=True):
    gps = dataclasses.replace(scenario.gps, delay_s=delay_s, rate_hz=rate_hz or scenario.gps.rate_hz)
    est = dataclasses.replace(scenario.estimator, position_delay_s=delay_s if compensated else 0.0)
    return dataclasses.replace(scenario, gps=gps, estimator=est)


@pytest.mark.parametrize("controller", ["ladrc-cism", "pid"])
def test_a_late_gps_breaks_the_loop_unless_its_delay_is_compensated(controller):
    """0.3 s of GPS delay: uncompensated, the shipped gains lose the Lissajous (measured
    ladrc-cism and pid both over 1 m); compensated, they track it (PID gets the same
    prediction, as EKF2 gives PX4's own PID)."""
    scenario, cfg = load_scenario("paper-lissajous"), load_controller(controller)
    with np.errstate(all="ignore"):
        late = axis_metrics(simulate(_delayed(scenario, 0.3, compensated=False), cfg).columns, truth=True)
    kept = axis_metrics(simulate(_delayed(scenario, 0.3), cfg).columns, truth=True)
    worst_late = max(late[a]["e_max"] if math.isfinite(late[a]["e_max"]) else math.inf for a in "xyz")
    assert worst_late > 0.5
    assert all(kept[a]["e_mse"] < 0.1 and kept[a]["e_max"] < 0.35 for a in "xyz"), kept


def test_the_velocity_aided_observer_keeps_a_slow_late_gps_from_shaking_the_thrust():
    """10 Hz GPS, 0.3 s late: predicting 0.4 s ahead multiplies the noise in the observers'
    velocity and disturbance, which eq. (10)'s observer differences from the position. With
    the measured velocity corrected in (a raw GPS's, the default), the thrust is quieter and
    the tracking better (measured with the gains of 2026-12-15: 3D true e_mse 0.044 against
    0.216 m, thrust std 2.7 against 9.6 N; with those of 2026-12-21, whose observer is slower,
    0.055 against 0.071 m and 0.98 against 3.0 N)."""
    aided = _delayed(load_scenario("paper-lissajous-calm"), 0.3, rate_hz=10)
    assert aided.estimator.velocity_aided  # a raw GPS's velocity, by default
    position_only = dataclasses.replace(aided, estimator=dataclasses.replace(aided.estimator, velocity_aided=False))
    cfg = load_controller("ladrc-cism")
    out = {}
    for name, scenario in (("aided", aided), ("position only", position_only)):
        c = simulate(scenario, cfg).columns
        m = axis_metrics(c, truth=True)
        out[name] = (math.sqrt(sum(m[a]["e_mse"] ** 2 for a in "xyz")), float(np.std(c["thrust_n"])))
    assert out["aided"][0] < 0.85 * out["position only"][0], out
    assert out["aided"][1] < 0.5 * out["position only"][1], out


def test_sim_flies_a_link_latency_as_fly_does_and_predicts_over_its_round_trip(monkeypatch):
    """environment.link.latency_s: each command acts twice the latency after its sample; the
    controller predicts over that round trip, as `fly` does with the delay it measures, to
    the reference of when its command acts. Measured true x e_mse, seeds 1-3 (gusty paper
    Lissajous, the gains of 2026-12-21): 0.038 m without a link, 0.053 at 60 ms each way,
    0.060 when the round trip is not predicted over (the gains tuned with manoeuvres of
    2026-12-15: 0.029, 0.042, 0.052; before them: 0.022, 0.034, 0.050). The slower loops of
    today lose less to an unpredicted round trip."""
    scenario, cfg = load_scenario("paper-lissajous"), load_controller("ladrc-cism")
    assert scenario.link_latency_s == 0.0
    late = dataclasses.replace(scenario, link_latency_s=0.06)

    def true_x(s):
        return float(np.mean([axis_metrics(simulate(s, cfg, seeds=k).columns, truth=True)["x"]["e_mse"]
                              for k in (1, 2, 3)]))

    class Unpredicted(CascadeController):  # the same flight, the round trip not predicted over
        def __setattr__(self, name, value):
            super().__setattr__(name, 0.0 if name == "actuation_delay_s" else value)

    none, predicted = true_x(scenario), true_x(late)
    monkeypatch.setattr("offboard.controllers.make_controller", Unpredicted)  # what controller_for builds
    blind = true_x(late)
    assert none < predicted < 1.8 * none, (none, predicted)
    assert blind > 1.1 * predicted, (blind, predicted)


@pytest.mark.parametrize("rate_hz", [5, 10, 20, 100])
def test_the_position_loop_runs_at_any_gps_rate(rate_hz):
    """dt comes from the samples' times: the same gains track at 5 to 100 Hz."""
    scenario, cfg = load_scenario("paper-lissajous-calm"), load_controller("ladrc-cism")
    m = axis_metrics(simulate(_delayed(scenario, 0.1, rate_hz=rate_hz), cfg).columns, truth=True)
    bound = 0.06 if rate_hz >= 20 else 0.15
    assert all(m[a]["e_mse"] < bound for a in "xyz"), (rate_hz, m)


def test_a_duplicate_or_late_timestamp_cannot_make_the_state_jump():
    cfg = load_controller("ladrc-cism")
    vehicle = load_scenario("paper-lissajous").vehicle
    ctrl = make_controller(cfg, vehicle, 0.02, 0.004, measurement_delay_s=0.1)
    ctrl.reset((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ref = Reference((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    for t in (0.0, 0.02, 0.02, 0.04, 30.0, 30.02):   # a repeat, then a 30 s gap
        target = ctrl.update_position((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), ref, t)
        assert all(map(math.isfinite, (target.roll, target.pitch, target.thrust_n)))
        assert abs(target.roll) < 1e-6 and abs(target.pitch) < 1e-6
        assert target.thrust_n == pytest.approx(vehicle.mass_kg * laws.GRAVITY_M_S2, rel=1e-6)


@pytest.mark.parametrize("mass_scale", [0.7, 1.3])
def test_sim_refines_the_hover_thrust_as_fly_does(mass_scale):
    """The refinement lives in the controller: in `sim` the thrust scale converges to the
    plant's mass over the model's, and tracking holds."""
    scenario, cfg = load_scenario("paper-lissajous-calm"), load_controller("ladrc-cism")
    plant = apply_overrides(scenario.plant, {"mass_kg": scenario.vehicle.mass_kg * mass_scale}, scenario.path)
    result = simulate(dataclasses.replace(scenario, plant=plant), cfg)
    assert result.internals["thrust_scale"][-1] == pytest.approx(mass_scale, rel=0.02)
    m = axis_metrics({k: v[len(v) // 2:] for k, v in result.columns.items()}, truth=True)
    assert all(m[a]["e_mse"] < 0.05 for a in "xyz"), m


@pytest.mark.parametrize("name", ["pid", "ladrc-cism"])
def test_the_hover_thrust_handed_over_stops_the_altitude_swinging(name):
    """estimator.thrust_handover: each change of the refinement's scale is taken over by the
    law's own disturbance estimate (PID's integrator, as PX4's updateHoverThrust; the LESO's
    z3), so that the two no longer integrate the same error in a row. On a plant 30% light,
    z true e_mse after the first 5 s, flight seeds 1-3 (measured 2026-12-24): PID 0.036 ->
    0.010 m, ladrc-cism 0.018 -> 0.010; the thrust scale ends at the plant's mass either way."""
    scenario, cfg = load_scenario("paper-lissajous-calm"), load_controller(name)
    plant = apply_overrides(scenario.plant, {"mass_kg": scenario.vehicle.mass_kg * 0.7}, scenario.path)
    z_mse, scales = {}, {}
    for handover in (False, True):
        s = dataclasses.replace(scenario, plant=plant,
                                estimator=dataclasses.replace(scenario.estimator, thrust_handover=handover))
        result = simulate(s, cfg, seeds=[1, 2, 3])
        after = result.columns["t"] >= 5.0
        z_mse[handover] = axis_metrics({k: v[after] for k, v in result.columns.items()}, truth=True)["z"]["e_mse"]
        scales[handover] = result.internals["thrust_scale"][-1]
    assert z_mse[True] < 0.6 * z_mse[False], z_mse
    for handover in (False, True):
        np.testing.assert_allclose(scales[handover], 0.7, rtol=0.03)


def test_the_handover_keeps_the_thrust_and_moves_it_into_the_laws_estimate():
    """thrust_handover_shift keeps m s (a + g); the LESO's z3 and PID's integral take the shift
    over (the vertical demand the law makes from them moves by it)."""
    from offboard import floatmath
    from offboard.controllers import ladrc_hand_over, pid_hand_over, thrust_handover_shift
    a, before, after = 0.7, 1.0, 0.93
    shift = thrust_handover_shift(a, before, after)
    assert after * (a + shift + laws.GRAVITY_M_S2) == pytest.approx(before * (a + laws.GRAVITY_M_S2), rel=1e-12)
    z = ((1.0, 2.0, 3.0), (4.0, 5.0, 6.0), (7.0, 8.0, 0.5))
    handed = ladrc_hand_over(z, 2.0, shift)
    assert handed[:2] == z[:2] and handed[2][:2] == z[2][:2] and handed[2][2] == pytest.approx(0.5 - 2.0 * shift)
    assert pid_hand_over(0.2, 0.8, shift, floatmath) == pytest.approx(0.2 + shift / 0.8)
    assert pid_hand_over(0.2, 0.0, shift, floatmath) == 0.2  # no integrator: nothing to take it


def test_history_change_is_what_a_signal_adds_beyond_its_value_at_the_start():
    """change(t0, t1): the double and single integrals of a(t) - a(t0), and a(t1) - a(t0),
    for a piecewise-constant signal (the accelerometer's disturbance, offboard.controllers)."""
    hist = AccelerationHistory(0.0, (1.0, 0.0, -1.0))
    hist.record(0.2, (3.0, 0.5, -1.0))
    hist.record(0.3, (2.0, -0.5, 0.0))
    cp, cv, cd = hist.change(0.1, 0.4)
    for axis, accs in enumerate(((1.0, 3.0, 2.0), (0.0, 0.5, -0.5), (-1.0, -1.0, 0.0))):
        rise = [a - accs[0] for a in accs]
        p, v = _double_integrator(0.0, 0.0, list(zip(rise, (0.1, 0.1, 0.1))))
        assert cp[axis] == pytest.approx(p, abs=1e-12)
        assert cv[axis] == pytest.approx(v, abs=1e-12)
        assert cd[axis] == pytest.approx(accs[-1] - accs[0], abs=1e-12)
    assert hist.value_at(-5.0) == (1.0, 0.0, -1.0)  # before the first record: the first's
    assert hist.value_at(9.0) == (2.0, -0.5, 0.0)


def _accel_aided(scenario, noise_m_s2=0.5, aided=True):
    return dataclasses.replace(scenario, estimator=dataclasses.replace(scenario.estimator, accel_aided=aided),
                               imu=dataclasses.replace(scenario.imu, accel_noise_std_m_s2=noise_m_s2))


def test_the_accelerometer_moves_the_disturbance_over_a_late_gps():
    """estimator.accel_aided: with the GPS 0.3 s late in 7 m/s gusts (the goal sweep's worst
    cell: a plant 0.7 of the model's mass, GPS 10 Hz), the prediction to now no longer holds
    the disturbance where it was 0.3 s ago (horizontally: the gusts'). Measured, seeds 1-3,
    accelerometer noise 0.5 m/s^2 (the shipped scenarios'): ladrc-cism's 3D true e_mse
    0.249 -> 0.218 m."""
    worst = cell_scenario(load_scenario("paper-lissajous"), 7.0, 0.7, 0.3, 10.0)
    cfg = load_controller("ladrc-cism")
    assert not worst.estimator.accel_aided  # off unless the scenario says so
    plain = simulate(_accel_aided(worst, aided=False), cfg, seeds=[1, 2, 3], log_internals=False)
    aided = simulate(_accel_aided(worst, 0.5), cfg, seeds=[1, 2, 3], log_internals=False)
    (e_plain, *_), (e_aided, *_) = score_cell(plain, 2.0), score_cell(aided, 2.0)
    assert e_aided < 0.95 * e_plain, (e_aided, e_plain)


def test_the_accelerometer_does_not_feed_the_tilt_back_on_a_lighter_plant():
    """The goal sweep's worst cell (a plant 0.7 of its model's mass, 7 m/s gusts, GPS 10 Hz
    0.3 s late) with ladrc: the aid's thrust-axis residual, tilted into the horizontal, made
    more tilt of a tilt until the thrust scale caught up, and two flights of three diverged
    (27 m); with the specific force across the thrust axis alone, none breaks."""
    worst = cell_scenario(load_scenario("paper-lissajous"), 7.0, 0.7, 0.3, 10.0)
    with np.errstate(all="ignore"):
        aided = simulate(_accel_aided(worst), load_controller("ladrc"), seeds=[1, 2, 3], log_internals=False)
    _, _, worst_e_max, broken = score_cell(aided, 2.0)
    assert not broken and worst_e_max < 2.0, worst_e_max


def test_the_accelerometer_does_not_shake_the_loops_when_the_delay_is_told_too_long():
    """A GPS 0.2 s late told 0.3 s: aided in all three axes, ladrc-cism flew 0.49 m with its
    attitude in a limit cycle (the unaided 0.08 m); the vertical channel did that, and is
    left out. Seeds 1-3, 3D true e_mse."""
    base = load_scenario("paper-lissajous")
    late = dataclasses.replace(base, gps=dataclasses.replace(base.gps, delay_s=0.2),
                               estimator=dataclasses.replace(base.estimator, position_delay_s=0.3))
    cfg = load_controller("ladrc-cism")
    plain = simulate(_accel_aided(late, aided=False), cfg, seeds=[1, 2, 3], log_internals=False)
    aided = simulate(_accel_aided(late), cfg, seeds=[1, 2, 3], log_internals=False)
    (e_plain, *_), (e_aided, *_) = score_cell(plain, 2.0), score_cell(aided, 2.0)
    assert e_aided < 1.3 * e_plain, (e_aided, e_plain)


def test_pid_is_given_the_accelerometer_too():
    """The same information for every controller: PID's prediction and command move with it."""
    scenario = _accel_aided(dataclasses.replace(load_scenario("paper-lissajous"),
                                                gps=dataclasses.replace(load_scenario("paper-lissajous").gps, delay_s=0.2)))
    cfg = load_controller("pid")
    aided = simulate(scenario, cfg, duration_s=5.0)
    plain = simulate(_accel_aided(scenario, aided=False), cfg, duration_s=5.0)
    assert not np.array_equal(aided.columns["roll_ref"], plain.columns["roll_ref"])
    assert np.max(np.abs(aided.columns["x_true"] - plain.columns["x_true"])) < 0.1


def test_an_accelerometer_batch_flies_each_vehicle_as_alone():
    scenario = _accel_aided(load_scenario("paper-lissajous"))
    cfg = load_controller("ladrc-cism")
    batch = simulate(scenario, cfg, seeds=[1, 2], duration_s=3.0)
    for k, seed in enumerate((1, 2)):
        alone = simulate(scenario, cfg, seeds=seed, duration_s=3.0)
        for name in ("x_true", "y_true", "z_true", "roll_ref", "thrust_n"):
            np.testing.assert_allclose(batch.columns[name][:, k], alone.columns[name], rtol=0, atol=1e-12)


def test_a_non_finite_accelerometer_sample_is_ignored():
    x450 = load_scenario("paper-lissajous").vehicle
    ctrl = make_controller(load_controller("ladrc-cism"), x450, 0.02, 0.004, accel_aided=True)
    ctrl.reset((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ref = Reference((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    ctrl.update_position((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), ref, 0.0)
    g = laws.GRAVITY_M_S2
    ctrl.observe_specific_force((0.0, 0.0, g), (0.0, 0.0, 0.0), 0.004)
    ctrl.observe_specific_force((float("nan"), 0.0, float("inf")), (0.0, 0.0, 0.0), 0.008)
    ctrl.observe_specific_force((0.0, 0.0, g), (0.0, 0.0, 0.0), 0.008)  # a duplicate time: ignored
    target = ctrl.update_position((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), ref, 0.02)
    assert all(math.isfinite(v) for v in (target.roll, target.pitch, target.thrust_n))
    assert ctrl.disturbance_history.value_at(0.02) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
