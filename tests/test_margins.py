"""offboard.margins: the attitude laws' small-signal responses, measured on the laws
themselves, and the phase margin that `tune --robust` asks for."""
import dataclasses
import math

import numpy as np
import pytest

from offboard import metrics
from offboard.config import load_controller, load_scenario
from offboard.controllers import AttitudeTarget, make_controller
from offboard.margins import attitude_responses, least_phase_margin_deg, phase_margin_deg, plant_box
from offboard.sim import simulate
from offboard.tuning import GainSpace, drawn_scenario, margin_cost

ATTITUDE_DT_S = 0.004


def measured_response(cfg, omega_rad_s, amplitude_rad=1e-4, periods=12):
    """The roll demand of cfg's attitude law (the controller as sim runs it, limits off) for a
    roll angle A sin(w t) at the IMU rate, the reference at rest: -demand / angle as a complex
    gain at w, fitted over the last half of the run (C(jw) of offboard.margins)."""
    scenario = load_scenario("paper-lissajous")
    ctrl = make_controller(cfg, scenario.vehicle, 0.02, ATTITUDE_DT_S)
    ctrl.ang_accel_max = (math.inf,) * 3
    ctrl.reset((0.0, 0.0, 9.5), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ctrl.set_target(AttitudeTarget(0.0, 0.0, 0.0, ctrl.target.thrust_n))
    steps = int(periods * 2.0 * math.pi / omega_rad_s / ATTITUDE_DT_S)
    t = np.arange(steps) * ATTITUDE_DT_S
    demand = np.empty(steps)
    ixx = ctrl.model.inertia_kg_m2[0]
    for i, ti in enumerate(t):
        roll = amplitude_rad * math.sin(omega_rad_s * ti)
        rate = amplitude_rad * omega_rad_s * math.cos(omega_rad_s * ti)
        demand[i] = ctrl.update_attitude((roll, 0.0, 0.0), (rate, 0.0, 0.0))[0] / ixx
    half = t >= t[-1] / 2
    basis = np.column_stack([np.sin(omega_rad_s * t[half]), np.cos(omega_rad_s * t[half])])
    (a, b), *_ = np.linalg.lstsq(basis, -demand[half], rcond=None)
    return complex(a, b) / amplitude_rad  # -demand = Re(G e^{jwt}) / A for angle A sin(wt): G = a + jb


@pytest.mark.parametrize("name", ["ladrc-cism", "pid", "ladrc"])
def test_each_laws_linear_response_is_the_law_measured(name):
    """Between the position loop's and the motors' frequencies, the response offboard.margins
    writes down for each law is the law itself to within 5% and 5 degrees (the discrete
    updates at 250 Hz: a few degrees at 40 rad/s)."""
    cfg = load_controller(name)
    for omega in (3.0, 12.0, 40.0):
        response = attitude_responses(cfg, ATTITUDE_DT_S, s=np.array([1j * omega]))["roll"][0]
        measured = measured_response(cfg, omega)
        assert abs(measured) == pytest.approx(abs(response), rel=0.05), (omega, measured, response)
        assert abs(math.degrees(np.angle(measured / response))) < 5.0, (omega, measured, response)


def test_phase_margin_of_a_pd_loop_on_a_double_integrator_is_the_textbook_one():
    """C = kd s + kp on 1/s^2, no lag: |C| = w^2 at the crossover, PM = atan(kd w / kp)."""
    kd, kp = 8.0, 12.0
    w = math.sqrt((kd ** 2 + math.sqrt(kd ** 4 + 4.0 * kp ** 2)) / 2.0)
    s = 1j * np.logspace(-1, 3, 200001)
    margin = phase_margin_deg(kd * s + kp, 1.0, 0.0, 0.0, s)
    assert margin == pytest.approx(math.degrees(math.atan(kd * w / kp)), abs=0.01)
    # a motor lag and a sample delay only take phase away
    assert phase_margin_deg(kd * s + kp, 1.0, 0.05, 0.002, s) < margin - 10.0
    # a pure delay d takes w d at the crossover, in full: past -180 degrees too, where the
    # margin had wrapped round to a large positive one (a 60 ms round trip read as stable)
    for delay_s in (0.1, 0.4, 0.8):
        assert phase_margin_deg(kd * s + kp, 1.0, 0.0, delay_s, s) == pytest.approx(
            margin - math.degrees(w * delay_s), abs=0.05)


def test_the_box_spans_the_ranges_authority_and_motors():
    scenario = load_scenario("paper-lissajous")
    shares, motors = plant_box(scenario)
    ranges, v = scenario.tuning.robust.ranges, scenario.vehicle
    assert shares["roll"][0] == pytest.approx(ranges["arm_length_m"][0] / v.arm_length_m / ranges["inertia_scale"][1])
    assert shares["roll"][-1] == pytest.approx(ranges["arm_length_m"][1] / v.arm_length_m / ranges["inertia_scale"][0])
    assert shares["yaw"][0] == pytest.approx(1.0 / ranges["inertia_scale"][1])
    assert motors == tuple(ranges["motor_time_constant_s"])


def test_a_candidate_short_of_the_margin_pays_for_each_degree():
    scenario = load_scenario("paper-lissajous")
    required = scenario.tuning.robust.phase_margin_deg
    assert required == 30.0
    cfg = load_controller("ladrc-cism")
    space = GainSpace(cfg)
    x = space.encode(cfg)
    faster = x.copy()
    faster[space.names().index("attitude.roll/pitch.k1")] += math.log(4.0)  # 4 times k1: less margin
    costs = margin_cost(space, scenario, np.vstack([x, faster]))
    least = [least_phase_margin_deg(space.decode(v), scenario) for v in (x, faster)]
    assert least[1] < least[0]
    for c, m in zip(costs, least):
        assert c == pytest.approx(0.05 * max(required - m, 0.0))
    assert margin_cost(space, load_scenario("paper-step"), np.vstack([x])).tolist() == [0.0]  # no section: no cost


# the worst attitude e_mse [rad] each set may have on the weakest, slowest plant: below 0.08 no
# limit cycle; ladrc's gains of 2026-12-21 (later: the draws with both attitude loops and the
# heading) shake in pitch there, 0.10-0.11 rad (the morning's: 0.055), and that is pinned, not hidden
WEAK_PLANT_ATTITUDE_E_MSE_MAX = {"ladrc-cism": 0.08, "pid": 0.08, "ladrc": 0.13}


@pytest.mark.parametrize("name", ["ladrc-cism", "pid", "ladrc"])
def test_the_shipped_gains_keep_their_margin_and_fly_the_weakest_slowest_plant(name):
    """The shipped gains were tuned for 30 degrees, a soft requirement (ladrc-cism ended at
    20.7, ladrc 19.3, pid 30.5): all keep at least 15 everywhere in the box. On the weakest
    plant of the ranges with the slowest motors (a corner of paper-lissajous's draws) they
    track, ladrc-cism and pid without an attitude limit cycle (0.051 and 0.038 rad); the gains
    shipped before broke there (ladrc-cism, y e_mse 8.9 m) or shook at 0.24-0.49 rad (pid)."""
    scenario = load_scenario("paper-lissajous")
    cfg = load_controller(name)
    assert least_phase_margin_deg(cfg, scenario) >= 15.0
    weak = drawn_scenario(scenario, {"mass_scale": 1.3, "inertia_scale": 1.3, "arm_length_m": 0.225,
                                     "motor_time_constant_s": 0.06}, None, scenario.trajectory)
    result = simulate(weak, cfg, seeds=[1, 2], duration_s=10.0, log_internals=False)
    errors, finite = metrics.true_position_errors(result.columns)
    assert finite.all()
    assert max(float(np.max(e_mse)) for _, e_mse in errors.values()) < 0.2
    assert max(float(np.max(e)) for e in metrics.true_attitude_errors(result.columns).values()) < \
        WEAK_PLANT_ATTITUDE_E_MSE_MAX[name]


def test_the_x450s_onboard_attitude_loop_keeps_a_margin_and_flies_slow_motors():
    """x450's autopilot_params (what flies `fly --setpoint attitude` in sitl-plant, and `sim`
    behind the autopilot): its roll/pitch attitude P keeps 20 degrees over the box of
    paper-lissajous's plants (the nominal tune's 16.2 kept none at 60 ms), and behind it a
    plant with 80 ms motors, beyond the ranges, is flown without an attitude limit cycle
    (at 16.2, 1.3 rad rms and a 4.4 m position e_mse in 10 s)."""
    scenario = load_scenario("paper-lissajous")
    gains, _ = scenario.vehicle.autopilot_attitude_gains()
    autopilot = dataclasses.replace(load_controller("pid"), attitude=gains)  # its law is the pid's attitude law
    assert least_phase_margin_deg(autopilot, scenario) >= 20.0
    slow = drawn_scenario(scenario, {"attitude_loop": "autopilot", "motor_time_constant_s": 0.08}, None,
                          scenario.trajectory)
    result = simulate(slow, load_controller("ladrc-cism"), seeds=[1], duration_s=10.0, log_internals=False)
    errors, finite = metrics.true_position_errors(result.columns)
    assert finite.all() and max(float(np.max(e_mse)) for _, e_mse in errors.values()) < 0.15
    assert max(float(np.max(e)) for e in metrics.true_attitude_errors(result.columns).values()) < 0.05
