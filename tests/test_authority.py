"""The torque authority refined in flight (offboard.controllers.refined_authority): the roll
and pitch acceleration a torque makes on the plant over what it makes on the model, read
from the gyro, so that the controller's own attitude law flies a frame weaker or stronger
than its model as it flies the model."""
import math

import numpy as np
import pytest

from offboard import floatmath
from offboard.config import load_controller, load_scenario
from offboard.controllers import (AUTHORITY_BOUNDS, AUTHORITY_LINEAR_SHARE, authority_gains, authority_of,
                                  authority_start, controller_for, limited_torque, refined_authority)
from offboard.metrics import true_attitude_errors
from offboard.sim import simulate
from offboard.tuning import drawn_scenario

DT_S = 0.004
MODEL_MOTOR_S = 0.03
SENT_MAX_RAD_S2 = 200.0  # the torque limit, as angular acceleration on the model
# a real 450 frame's arms (0.225 m) on the paper's L (0.63 m), 1.3 x the inertia, slow motors
WEAK_FRAME = {"arm_length_m": 0.225, "inertia_scale": 1.3, "motor_time_constant_s": 0.06}


def fly_axis(authority_true, seconds=12.0, motor_s=MODEL_MOTOR_S, disturbance_rad_s2=0.0, amplitude_rad_s2=5.0,
             gyro_noise_rad_s=0.003, seed=1):
    """refined_authority on one axis (x; y the same) of a rigid body whose torque makes
    authority_true times the model's acceleration through motors of motor_s, under a
    constant disturbance that the demand's mean holds against, the demand moving in the
    band as tracking makes it move. Returns the authority at the end."""
    rng = np.random.default_rng(seed)
    gains = authority_gains(DT_S, MODEL_MOTOR_S)
    state = authority_start((0.0, 0.0), (1.0, 1.0))
    authority, motors, rate = (1.0, 1.0), 0.0, 0.0
    freqs, phases = rng.uniform(0.5, 3.0, 5), rng.uniform(0.0, 2.0 * math.pi, 5)
    hold = -disturbance_rad_s2 / authority_true
    sent = (0.0, 0.0, 0.0)
    for k in range(int(seconds / DT_S)):
        wanted = hold + amplitude_rad_s2 / 5.0 * float(np.sum(np.sin(2.0 * math.pi * freqs * k * DT_S + phases)))
        sent = (wanted / authority[0], wanted / authority[1], 0.0)  # as limited_torque sends it
        motors += (1.0 - math.exp(-DT_S / motor_s)) * (sent[0] - motors)
        rate += DT_S * (authority_true * motors + disturbance_rad_s2)
        measured = rate + gyro_noise_rad_s * rng.standard_normal()
        state = refined_authority(state, (measured, measured), sent, (SENT_MAX_RAD_S2, SENT_MAX_RAD_S2), gains, floatmath)
        authority = authority_of(state)
    return authority[0]


@pytest.mark.parametrize("authority_true", [0.6, 1.0, 1.4])
def test_the_authority_is_read_from_the_gyro(authority_true):
    assert fly_axis(authority_true) == pytest.approx(authority_true, rel=0.05)


def test_a_constant_disturbance_the_demand_holds_against_does_not_read_as_authority():
    """A torque the law holds against (a centre of gravity off the middle): the demand's mean
    opposes it and nothing turns; compared as they are, that would read as no authority at
    all. Band-passed, the authority is read as it is."""
    assert fly_axis(1.0, disturbance_rad_s2=8.0) == pytest.approx(1.0, rel=0.05)


@pytest.mark.parametrize("motor_s", [0.02, 0.06, 0.12])
def test_motors_faster_or_slower_than_the_models_do_not_move_the_authority_far(motor_s):
    """The model's motors (0.03 s) stand between the torque sent and the acceleration. Fitted
    through them alone, motors twice as slow read 0.87 and four times 0.6 (the gain 1.7 x
    where the loop had the least phase to spare); fitted through them, motors twice and four
    times as slow, the best fit taken, within an eighth over 0.02-0.12 s."""
    assert fly_axis(1.0, motor_s=motor_s) == pytest.approx(1.0, abs=0.125)


def test_a_calm_hover_holds_the_authority_and_the_bounds_hold():
    """A demand that does not move tells nothing: the authority stays where it was. A plant
    beyond the bounds is read at the bound: a real 450 frame's (0.28) at half the model's,
    so that its demands are sent as at most twice the model's torque."""
    assert fly_axis(0.6, amplitude_rad_s2=0.2) == 1.0
    assert AUTHORITY_BOUNDS[0] == 0.5
    assert fly_axis(0.28, seconds=20.0) == pytest.approx(AUTHORITY_BOUNDS[0], rel=1e-3)
    assert fly_axis(2.0, seconds=20.0, amplitude_rad_s2=10.0) == pytest.approx(AUTHORITY_BOUNDS[1], rel=1e-3)


def test_a_demand_near_the_torque_limit_hands_back_the_models_gain():
    """Beyond AUTHORITY_LINEAR_SHARE of the limit the motors may saturate, and the plant makes
    less than its authority: a law chattering between its limits (the nominal-tuned CISM on
    60 ms motors, 60% of its samples at the limit) read 0.64 and was given more gain for it,
    which shook it more. There the authority goes back towards the model's instead."""
    within = fly_axis(0.6, amplitude_rad_s2=0.5 * AUTHORITY_LINEAR_SHARE * SENT_MAX_RAD_S2)
    often_beyond = fly_axis(0.6, amplitude_rad_s2=2.5 * AUTHORITY_LINEAR_SHARE * SENT_MAX_RAD_S2)
    assert within == pytest.approx(0.6, rel=0.05) and often_beyond > within + 0.1


def test_limited_torque_sends_the_demand_as_the_plant_takes_it():
    """At authority 1 the torque is the model's; at 0.5 a demand within the plant's limit is
    sent as twice the model's torque, and the limit is the torque limit (the acceleration it
    makes on the plant), never more torque than the model's limit."""
    amax, inertia = (100.0, 100.0, 10.0), (0.02, 0.02, 0.04)
    limited, sent, torque = limited_torque((30.0, -80.0, 20.0), amax, inertia, (1.0, 1.0), floatmath)
    assert limited == (30.0, -80.0, 10.0) and sent == limited and torque == pytest.approx((0.6, -1.6, 0.4))
    limited, sent, torque = limited_torque((30.0, -80.0, 20.0), amax, inertia, (0.5, 0.5), floatmath)
    assert limited == (30.0, -50.0, 10.0) and sent == (60.0, -100.0, 10.0)
    assert torque == pytest.approx((1.2, -2.0, 0.4))


def lissajous_with(**values):
    """paper-lissajous with some of its tuning.robust.ranges' quantities set, as a draw is made."""
    base = load_scenario("paper-lissajous")
    return drawn_scenario(base, values, None, base.trajectory)


def test_a_weak_frame_told_a_long_gps_delay_no_longer_shakes_the_attitude_loop():
    """The weak frame with the GPS 0.1 s late and the delay told 0.14 s: without the
    refinement (measured 2026-12-24) ladrc-cism's own attitude loop rang at 1 Hz, attitude
    e_mse up to 0.37 rad; refined, 0.044. The frame's authority (0.357 of the arms over
    1.3 of the inertia: 0.27) is read at the bound, half the model's."""
    scenario = lissajous_with(**WEAK_FRAME, gps_delay_s=0.1, delay_error_s=0.04)
    result = simulate(scenario, load_controller("ladrc-cism"), seeds=[1, 2, 3])
    worst = max(float(np.max(e)) for e in true_attitude_errors(result.columns).values())
    assert worst < 0.08, worst
    for axis in ("roll", "pitch"):
        np.testing.assert_allclose(result.internals[f"authority_{axis}"][-1], AUTHORITY_BOUNDS[0], rtol=1e-4)


def test_motors_four_times_the_models_read_the_models_authority_in_flight():
    """The model's arms and inertia on motors of 0.12 s (its own 0.03): read through the model's
    motors alone, ladrc's flight read 0.57 and its attitude loop, given 1.75 x the gain, rang
    (0.139 rad attitude e_mse against 0.040 unrefined); through the bank, about 1."""
    result = simulate(lissajous_with(motor_time_constant_s=0.12), load_controller("ladrc"), seeds=1)
    for axis in ("roll", "pitch"):
        assert result.internals[f"authority_{axis}"][-1] == pytest.approx(1.0, abs=0.1)


def test_the_model_reads_its_own_authority():
    result = simulate(load_scenario("paper-lissajous"), load_controller("ladrc-cism"), seeds=[1, 2])
    for axis in ("roll", "pitch"):
        np.testing.assert_allclose(result.internals[f"authority_{axis}"][-1], 1.0, atol=0.1)


def test_the_autopilots_attitude_loop_is_not_refined():
    """Behind the autopilot's attitude loop (`fly --setpoint attitude`, PX4's own) nothing is
    refined: PX4 refines no torque authority."""
    scenario = load_scenario("paper-lissajous")
    ctrl = controller_for(load_controller("ladrc-cism"), scenario, 0.02, DT_S, attitude_loop="autopilot")
    assert not ctrl.adapt_authority
    own = controller_for(load_controller("ladrc-cism"), scenario, 0.02, DT_S)
    assert own.adapt_authority
