"""Closed loop in one process (offboard.sim.simulate): the shipped controllers track the paper's
Lissajous [sin 0.5t, sin 0.25t, 9.5] m, in calm air and in gusts, and the paper's printed gains
do not fly this plant.

Scores are eq. (46) of the TRUE position (axis_metrics(..., truth=True)), seed 1 (the scenarios').
"""
import dataclasses
import functools
import math
from pathlib import Path

import numpy as np
import pytest

from offboard.config import CONTROLLER_NAMES, load_controller, load_scenario
from offboard.metrics import axis_metrics, tracking_errors, true_position_errors
from offboard.sim import simulate

ROOT = Path(__file__).resolve().parents[1]
CALM, GUSTY = "paper-lissajous-calm", "paper-lissajous"
CONTROLLERS = ("ladrc-cism", "ladrc", "pid")

# A vehicle that tracks a 1 m Lissajous has true x/y e_mse well below 0.2 m (20 % of the
# amplitude; the paper's real flights: 0.07-0.13 m) and e_max below 0.5 m.
TRACKING_E_MSE_XY_M = 0.2
TRACKING_E_MAX_XY_M = 0.5

# Bounds on the true e_mse / e_max, 2x the larger of what calm and gusty measured, rounded
# up (seed 1; measured values e_max / e_mse in the comments, with the GPS delay compensated
# and the hover thrust refined in flight; the gains of 2026-12-21, later: the draws with the
# autopilot's attitude loop and the heading), and all below the tracking limits.
BOUNDS = {
    "ladrc-cism": {
        # calm   x .163/.0359  y .083/.0201  z .023/.0098  roll .072/.0138  pitch .149/.0197  yaw .001/.0002
        # gusty  x .163/.0440  y .083/.0248  z .028/.0108  roll .072/.0159  pitch .149/.0224  yaw .001/.0002
        "e_mse": {"x": 0.088, "y": 0.05, "z": 0.022, "roll": 0.032, "pitch": 0.045, "yaw": 0.00041},
        "e_max": {"x": 0.33, "y": 0.17, "z": 0.057, "roll": 0.15, "pitch": 0.3, "yaw": 0.0017},
    },
    "ladrc": {
        # calm   x .151/.0474  y .103/.0289  z .024/.0103  roll .058/.0093  pitch .124/.0114  yaw .010/.0047
        # gusty  x .153/.0539  y .101/.0301  z .033/.0130  roll .058/.0095  pitch .124/.0119  yaw .010/.0047
        "e_mse": {"x": 0.11, "y": 0.061, "z": 0.026, "roll": 0.02, "pitch": 0.024, "yaw": 0.0095},
        "e_max": {"x": 0.31, "y": 0.21, "z": 0.066, "roll": 0.12, "pitch": 0.25, "yaw": 0.021},
    },
    "pid": {
        # calm   x .146/.0385  y .077/.0212  z .018/.0072  roll .117/.0330  pitch .174/.0350  yaw .004/.0009
        # gusty  x .146/.0586  y .102/.0405  z .022/.0080  roll .117/.0330  pitch .174/.0351  yaw .004/.0009
        "e_mse": {"x": 0.12, "y": 0.082, "z": 0.017, "roll": 0.067, "pitch": 0.071, "yaw": 0.0019},
        "e_max": {"x": 0.3, "y": 0.21, "z": 0.045, "roll": 0.24, "pitch": 0.35, "yaw": 0.0071},
    },
}


@functools.lru_cache(maxsize=None)
def _run(controller, scenario):
    with np.errstate(all="ignore"):  # the paper's gains diverge; do not let warnings hide that
        return simulate(load_scenario(scenario), load_controller(controller))


def _truth(controller, scenario):
    return axis_metrics(_run(controller, scenario).columns, truth=True)


def _paper(table):
    return str(ROOT / "configs" / "controllers" / f"paper-{table}.yaml")


def _cases(*scenarios):
    return [pytest.param(c, s, id=f"{c}-{s}") for c in CONTROLLERS for s in scenarios]


# ----------------------------------------------------------------------------- tracking

@pytest.mark.parametrize("controller,scenario", _cases(CALM, GUSTY))
def test_tracks_the_lissajous(controller, scenario):
    m = _truth(controller, scenario)
    for axis in ("x", "y"):
        assert m[axis]["e_mse"] < TRACKING_E_MSE_XY_M, (axis, m[axis])
        assert m[axis]["e_max"] < TRACKING_E_MAX_XY_M, (axis, m[axis])
    for kind in ("e_mse", "e_max"):
        for axis, bound in BOUNDS[controller][kind].items():
            assert m[axis][kind] <= bound, f"{controller} on {scenario}: {axis} {kind} {m[axis][kind]:.4f} > {bound}"


@pytest.mark.parametrize("controller,scenario", _cases(CALM, GUSTY))
def test_error_does_not_grow(controller, scenario):
    """Horizontal true error: RMS over the last 10 s within 2x that of the first 10 s, which
    holds the start transient (measured ratios calm / gusty: ladrc-cism 0.98 / 1.19,
    ladrc 1.06 / 1.28, pid 1.51 / 1.02; a growing oscillation measured 2.5)."""
    c = _run(controller, scenario).columns
    e = np.hypot(c["x_true"] - c["x_ref"], c["y_true"] - c["y_ref"])
    half = len(e) // 2
    first, last = np.sqrt(np.mean(e[:half] ** 2)), np.sqrt(np.mean(e[half:] ** 2))
    assert last <= 2.0 * first, (first, last)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_gusts_make_holding_a_hover_worse(controller):
    """hover-gust (2 m/s mean wind, gusts up to 3.5 m/s) against the same hover in calm air,
    seeds 1-3: x + y true e_mse larger in wind. On the Lissajous the gusts' share of the
    error is too small to show per seed: the 0.1 s GPS delay dominates (|v_ref| * 0.1 s)."""
    gusty = load_scenario("hover-gust")
    calm_wind = dataclasses.replace(gusty.wind, mean_m_s=(0.0, 0.0, 0.0), gust_max_m_s=0.0, turbulence="none")
    calm = dataclasses.replace(gusty, wind=calm_wind)
    cfg = load_controller(controller)
    xy = []
    for scenario in (calm, gusty):
        cols = simulate(scenario, cfg, seeds=[1, 2, 3], log_internals=False).columns
        xy.append(sum(np.sqrt(np.mean((cols[f"{a}_true"] - cols[f"{a}_ref"]) ** 2, axis=0)) for a in "xy"))
    assert np.all(xy[1] > 1.1 * xy[0]), xy  # measured ratios 1.19-2.6 (ladrc 1.19 on seed 1, gains of 2026-12-21)


def test_the_two_scenarios_differ_only_in_wind():
    calm, gusty = load_scenario(CALM), load_scenario(GUSTY)
    assert calm.trajectory == gusty.trajectory and calm.gps == gusty.gps and calm.plant == gusty.plant
    assert calm.wind.seed == gusty.wind.seed
    assert calm.wind.gust_max_m_s == 0.0 and gusty.wind.gust_max_m_s == pytest.approx(3.5)
    assert np.allclose(_run("pid", CALM).columns["wind_x"], 0.0)
    assert np.max(np.abs(_run("pid", GUSTY).columns["wind_x"])) > 0.5


# ----------------------------------------------------------------------------- sanity of the log

@pytest.mark.parametrize("controller,scenario", [(c, s) for c in CONTROLLERS for s in (CALM, GUSTY)])
def test_logged_values_finite_and_thrust_within_limits(controller, scenario):
    result = _run(controller, scenario)
    assert result.samples == 1001
    for name, values in list(result.columns.items()) + list(result.internals.items()):
        assert np.all(np.isfinite(values)), name
    v = load_scenario(scenario).vehicle
    thrust_min = 4 * v.thrust_coeff * v.motor_min_rad_s ** 2
    thrust_max = 4 * v.thrust_coeff * v.motor_max_rad_s ** 2
    thrust = result.columns["thrust_n"]
    assert thrust.min() >= thrust_min - 1e-9 and thrust.max() <= thrust_max * (1 + 1e-12)
    # slow trajectory: the mean thrust is the weight (measured 1.00 m g; ladrc 1.09-1.11 m g)
    assert np.mean(thrust) == pytest.approx(v.mass_kg * 9.80665, rel=0.15)
    assert np.allclose(np.diff(result.columns["t"]), 0.02)


@pytest.mark.parametrize("controller", ["ladrc-cism", "ladrc"])
def test_internals_logged(controller):
    internals = _run(controller, GUSTY).internals
    assert {f"leso_{a}_disturbance" for a in ("x", "y", "z")} <= set(internals)
    if controller == "ladrc-cism":
        assert {f"cism_{a}_surface" for a in ("roll", "pitch", "yaw")} <= set(internals)


# ----------------------------------------------------------------------------- the paper's gains

def _paper_run(table):
    return _run(_paper(table), GUSTY)


def test_paper_table1_gains_do_not_fly_this_plant():
    """Table 1 as printed (position w_c 520-678 rad/s at 50 Hz with a 0.1 s GPS delay).
    Measured: finite, but thrust bangs between the floor (1.8 N, 60 % of samples) and the
    maximum (37.8 N, 40 %), the vehicle bounces +-3 m in height and wanders off: true e_max
    x 12.4, y 13.9, z 7.1 m (e_mse 5.5 / 6.2 / 4.0 m); 17.8 m off at worst in calm air."""
    c = _paper_run("table1").columns
    # a non-finite error counts as infinite: a run that blows up diverges too, and fails nothing
    errors, _ = true_position_errors(c)
    assert max(float(errors[a][0]) for a in ("x", "y", "z")) > 5.0, errors   # e_max [m]
    assert max(float(errors[a][1]) for a in ("x", "y", "z")) > 2.0, errors   # e_mse [m]


def test_paper_table2_gains_tumble_and_fall():
    """Table 2 as printed (LADRC in both loops, position w_o ~500 rad/s). Measured: the
    attitude is lost within 2 s (roll 1.5 rad at t = 2 s, then tumbling, |roll| up to pi),
    thrust sits at its maximum (98 % of samples), and the vehicle falls: z_true -260 m at
    20 s (no ground in the plant), 271 m from the reference; the state stays finite."""
    c = _paper_run("table2").columns
    assert all(np.all(np.isfinite(v)) for v in c.values())
    att_max = max(np.max(np.abs(c["roll_true"])), np.max(np.abs(c["pitch_true"])))
    assert att_max > math.pi / 2  # upside down at some point
    assert c["z_true"][-1] < c["z_ref"][-1] - 100.0  # fallen far below the reference
    assert np.mean(c["thrust_n"] >= 0.99 * c["thrust_n"].max()) > 0.9  # saturated at full thrust
    m = axis_metrics(c, truth=True)
    assert m["z"]["e_max"] > 100.0


def test_paper_tables_are_marked_as_reference_only():
    for table in ("table1", "table2"):
        cfg = load_controller(_paper(table))
        assert cfg.reference_feedforward is False  # as printed: eq. (20), no feedforward
        assert "reference" in cfg.origin.lower()


def _sih_without_noise(model_drag):
    """px4-sih-lissajous with every sensor exact (what is left is the loops' own error), the
    model's linear drag as given (the plant keeps SIH's 1 N per m/s)."""
    s = load_scenario("px4-sih-lissajous")
    return dataclasses.replace(
        s, vehicle=dataclasses.replace(s.vehicle, linear_drag_n_per_m_s=model_drag),
        gps=dataclasses.replace(s.gps, noise_std_m=0.0, velocity_noise_std_m_s=0.0),
        position_estimate=dataclasses.replace(s.position_estimate, accel_noise_std_m_s2=0.0),
        imu=dataclasses.replace(s.imu, attitude_noise_std_rad=0.0, gyro_noise_std_rad_s=0.0, tilt_error_std_rad=(0.0, 0.0)))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_cancels_the_drag_its_model_states(name):
    """PX4's SIH drags 1 N per m/s on its 1 kg: left to the observers (and integrators), a
    disturbance that moves with the velocity, they lag it at the reference's frequency. Told
    of it by the vehicle file (ModelKnowledge.drag_per_mass), each controller cancels it and
    its disturbance estimate holds only what is left. Measured, ekf2/ gains, sensors exact,
    behind PX4's attitude loop, told / not told: x true e_mse ladrc-cism 0.055 / 0.083, ladrc
    0.047 / 0.070, pid 0.024 / 0.044 m; rms of x's disturbance estimate after 4 s (the LESO's
    z3, PID's integrator) 0.013 / 0.390, 0.014 / 0.388, 0.011 / 0.062."""
    cfg = load_controller(f"ekf2/{name}")
    sih = load_scenario("px4-sih-lissajous")
    assert sih.vehicle.linear_drag_n_per_m_s == sih.plant.linear_drag_n_per_m_s == (1.0, 1.0, 1.0)
    assert sih.estimator.drag_known  # the scenario says the drag is known
    told, not_told = (simulate(_sih_without_noise(drag), cfg) for drag in ((1.0, 1.0, 1.0), (0.0, 0.0, 0.0)))
    e_told, e_not = (axis_metrics(r.columns, truth=True)["x"]["e_mse"] for r in (told, not_told))
    assert e_told < 0.8 * e_not, (e_told, e_not)
    key = "pid_x_integral" if name == "pid" else "leso_x_disturbance"
    rms_told, rms_not = (float(np.sqrt(np.mean(r.internals[key][200:] ** 2))) for r in (told, not_told))
    assert rms_told < 0.3 * rms_not, (rms_told, rms_not)


def test_the_drag_is_left_to_the_observers_unless_the_scenario_says_it_is_known():
    """estimator.drag_known, false by default: the X450's drag is an estimate (its vehicle
    file), and cancelling it in the law flew its manoeuvres past the tilt limit worse
    (figure8-fast true x / y e_mse 0.689 / 0.823 against 0.646 / 0.753 m, seed 1)."""
    from offboard.controllers import make_controller
    scenario = load_scenario("paper-lissajous")
    assert not scenario.estimator.drag_known
    x450 = scenario.vehicle
    assert make_controller(load_controller("ladrc-cism"), x450, 0.02, 0.004).model.drag_per_mass == ((0.0, 0.0),) * 3
    told = make_controller(load_controller("ladrc-cism"), x450, 0.02, 0.004, drag_known=True).model.drag_per_mass
    assert [quadratic for _, quadratic in told] == pytest.approx([k / x450.mass_kg for k in x450.drag_coeff])
    assert [linear for linear, _ in told] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("name", CONTROLLERS)
def test_the_entry_is_flown_and_the_trajectory_scored(name):
    """With trajectory.entry_accel_m_s2 each controller flies the entry's catch-up from the
    hover at the first point, the log's reference stays the trajectory, and the start's error
    to it falls (calm, first 3 s, x rms: ladrc-cism 0.121 -> 0.071 m, ladrc 0.149 -> 0.094,
    pid 0.122 -> 0.070 at 3 m/s^2; measured 2026-12-23)."""
    from offboard.trajectory import Trajectory
    calm = load_scenario(CALM)
    start_errors = []
    for accel in (0.0, 3.0):
        s = dataclasses.replace(calm, trajectory=dataclasses.replace(calm.trajectory, entry_accel_m_s2=accel))
        cols = simulate(s, load_controller(name), duration_s=6.0, log_internals=False).columns
        traj = Trajectory(s.trajectory)
        assert np.array_equal(cols["x_ref"], [traj.at(t)[0][0] for t in cols["t"]])
        start = cols["t"] < 3.0
        start_errors.append(np.sqrt(np.mean((cols["x"][start] - cols["x_ref"][start]) ** 2)))
    assert start_errors[1] < 0.75 * start_errors[0], start_errors


def test_cism_reaches_the_papers_attitude_steps_with_a_real_x450s_arms():
    """Fig. 5's [60, -60, 30] deg steps on a plant with a real 450 frame's 0.225 m arms (the
    model keeps the paper's 0.63 m). CISM demands each Euler angle's acceleration, which
    laws.body_acceleration_tilt_first turns into the body's; flown as the body's own, roll
    was still 0.61 rad, pitch 2.2 and yaw 3.1 off in the last second (the vehicle tumbled).
    Measured tilt first: 0.016 / 0.007 / 0.37 rad (yaw still on its way)."""
    from offboard.config import apply_overrides
    steps = load_scenario("paper-attitude-step")
    steps = dataclasses.replace(steps, plant=apply_overrides(steps.plant, {"arm_length_m": 0.225}, steps.path))
    worst = worst_attitude_error_in_the_last_second(steps, load_controller("ladrc-cism"))
    for axis, bound_rad in (("roll", 0.05), ("pitch", 0.05), ("yaw", 0.6)):
        assert worst[axis] < bound_rad, axis


def worst_attitude_error_in_the_last_second(steps, cfg):
    """Per attitude axis, the largest |reference - true| [rad] (the short way round) in the
    step scenario's last second."""
    cols = simulate(steps, cfg, log_internals=False).columns
    last_second = cols["t"] >= steps.duration_s - 1.0
    errors = {axis: tracking_errors(cols[f"{axis}_ref"], cols[f"{axis}_true"], angle=True)
              for axis in ("roll", "pitch", "yaw")}
    return {axis: float(np.max(np.abs(error[last_second]))) for axis, error in errors.items()}


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_the_gains_tuned_on_the_papers_attitude_steps_reach_them(name):
    """Fig. 5's [60, -60, 30] deg steps flown by each controller's gains tuned the paper's way
    (`offboard tune --optimizer afoa`: eq. (45) on these steps first; configs/controllers/afoa/).
    Tuned so before the tilt-first mapping, ladrc's set tumbled (roll, pitch and yaw 2.7 / 2.5
    / 3.1 rad off in the last second); tuned again with it, every axis of every set ends
    within 0.011 rad (measured 2026-12-24)."""
    steps = load_scenario("paper-attitude-step")
    worst = worst_attitude_error_in_the_last_second(steps, load_controller(f"afoa/{name}"))
    for axis in ("roll", "pitch", "yaw"):
        assert worst[axis] < 0.03, axis
