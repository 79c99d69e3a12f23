"""`offboard tune --robust`: the draws, the risk measure, and the tuner on a short budget;
`offboard sweep --gps-rate-hz`."""
import csv
import dataclasses
import math

import numpy as np
import pytest
import yaml

from offboard.config import CONFIG_ROOT, ConfigError, load_controller, load_scenario
from offboard.sim import simulate
from offboard.tuning import (VALIDATION_DRAWS, GainSpace, draw_groups, drawn_scenario, risk, robust_cost, robust_draws,
                             tune_robust)


def _short(scenario, **robust):
    """The scenario with a small robust section (few draws, short flights, no corners unless
    given) for fast tests."""
    rc = dataclasses.replace(scenario.tuning.robust, **{"corners": (), **robust})
    return dataclasses.replace(scenario, tuning=dataclasses.replace(scenario.tuning, robust=rc))


def test_draws_are_seeded_in_their_ranges_and_draw_zero_is_the_scenario():
    scenario = load_scenario("paper-lissajous")
    rc = scenario.tuning.robust
    draws = robust_draws(scenario)
    assert len(draws) == rc.draws + 3 * len(rc.corners) and draws[0] is scenario
    draws = draws[:rc.draws]  # the random ones (the corners: below)
    again = robust_draws(scenario)
    for a, b in zip(draws, again):  # the same draws every time: every candidate flies the same
        assert a.plant == b.plant and a.gps == b.gps and a.wind == b.wind and a.estimator == b.estimator
    model = scenario.vehicle
    lo, hi = rc.ranges["mass_scale"]
    for d in draws[1:]:
        assert lo * model.mass_kg <= d.plant.mass_kg <= hi * model.mass_kg
        assert rc.ranges["gps_delay_s"][0] <= d.gps.delay_s <= rc.ranges["gps_delay_s"][1]
        assert d.gps.rate_hz in rc.gps_rate_hz
        assert rc.ranges["arm_length_m"][0] <= d.plant.arm_length_m <= rc.ranges["arm_length_m"][1]
        told_lo, told_hi = rc.ranges["delay_error_s"]
        assert told_lo - 1e-12 <= d.estimator.position_delay_s - d.gps.delay_s <= told_hi + 1e-12
        # the controller still knows only the model; the autopilot's attitude P is drawn
        assert dataclasses.replace(d.vehicle, autopilot_params=model.autopilot_params) == model
        p_lo, p_hi = rc.ranges["autopilot_attitude_p"]
        params = dict(d.vehicle.autopilot_params)
        assert p_lo <= params["MC_ROLL_P"] == params["MC_PITCH_P"] <= p_hi
        assert dict(d.plant.autopilot_params)["MC_ROLL_P"] == params["MC_ROLL_P"]
    other = robust_draws(_short(scenario, seed=2))
    assert other[1].plant.mass_kg != draws[1].plant.mass_kg


def test_a_link_latency_range_is_drawn_into_the_draws():
    scenario = load_scenario("paper-lissajous")
    ranges = dict(scenario.tuning.robust.ranges, link_latency_s=(0.01, 0.05))
    draws = robust_draws(_short(scenario, draws=6, ranges=ranges))
    assert draws[0].link_latency_s == 0.0
    latencies = [d.link_latency_s for d in draws[1:]]
    assert all(0.01 <= v <= 0.05 for v in latencies) and len(set(latencies)) == 5


def test_the_draws_fly_the_listed_trajectories_in_turn():
    scenario = load_scenario("paper-lissajous")
    listed = scenario.tuning.robust.trajectories
    assert [t.type for t in listed] == ["figure8", "circle"]
    draws = robust_draws(scenario)
    turn = (scenario.trajectory,) + listed
    count = scenario.tuning.robust.draws
    assert [d.trajectory for d in draws[:count]] == [turn[j % 3] for j in range(count)]
    assert all(d.duration_s == scenario.duration_s for d in draws)


def test_each_corner_flies_every_trajectory_with_its_values_and_the_scenario_for_the_rest():
    scenario = load_scenario("paper-lissajous")
    corners = ({"mass_scale": 1.3, "arm_length_m": 0.225, "motor_time_constant_s": 0.06},
               {"gps_delay_s": 0.3, "gps_rate_hz": 10.0, "delay_error_s": 0.02})
    short = _short(scenario, draws=4, corners=corners)
    draws = robust_draws(short)
    assert len(draws) == 4 + 2 * 3
    weak, late = draws[4:7], draws[7:]
    turn = (scenario.trajectory,) + scenario.tuning.robust.trajectories
    assert [d.trajectory for d in weak] == list(turn) and [d.trajectory for d in late] == list(turn)
    assert draw_groups(short, draws) == [0, 1, 2, 0, 0, 1, 2, 0, 1, 2]
    model = scenario.vehicle
    for d in weak:
        assert d.plant.mass_kg == pytest.approx(1.3 * model.mass_kg)
        assert (d.plant.arm_length_m, d.plant.motor_time_constant_s) == (0.225, 0.06)
        assert d.plant.inertia_kg_m2 == model.inertia_kg_m2 and d.gps == scenario.gps and d.wind == scenario.wind
    for d in late:
        assert (d.gps.delay_s, d.gps.rate_hz) == (0.3, 10.0) and d.plant.mass_kg == model.mass_kg
        assert d.estimator.position_delay_s == pytest.approx(0.32)
    assert not robust_draws(_short(scenario, validation_draws=3, corners=corners), VALIDATION_DRAWS)[3:]


def test_the_shipped_corners_are_vertices_of_the_ranges():
    rc = load_scenario("paper-lissajous").tuning.robust
    assert rc.corners
    for corner in rc.corners:
        assert set(corner) <= set(rc.ranges)
        assert all(value in rc.ranges[key] for key, value in corner.items())


def test_risk_groups_each_draw_with_its_trajectory():
    rc = load_scenario("paper-lissajous").tuning.robust  # three trajectories
    costs = np.array([[1.0, 2.0, 3.0, 9.0, 1.0]])
    # the last two (a corner on the first two trajectories) join those trajectories' draws
    assert risk(costs, dataclasses.replace(rc, risk="worst"), [0, 1, 2, 0, 1]).tolist() == [(9.0 + 2.0 + 3.0) / 3]
    assert risk(costs, dataclasses.replace(rc, risk="worst")).tolist() == [(9.0 + 2.0 + 3.0) / 3]  # j mod 3 alike
    assert risk(costs, dataclasses.replace(rc, risk="worst"), [0, 0, 0, 0, 2]).tolist() == [(9.0 + 1.0) / 2]


def test_risk_is_cvar_of_the_worst_share_or_the_worst():
    costs = np.array([[1.0, 5.0, 2.0, 4.0], [3.0, 3.0, 3.0, 3.0]])
    rc = dataclasses.replace(load_scenario("paper-lissajous").tuning.robust, trajectories=())
    assert risk(costs, dataclasses.replace(rc, risk="worst")).tolist() == [5.0, 3.0]
    assert risk(costs, dataclasses.replace(rc, risk="cvar", cvar_share=0.5)).tolist() == [4.5, 3.0]
    assert risk(costs, dataclasses.replace(rc, risk="cvar", cvar_share=0.1)).tolist() == [5.0, 3.0]  # at least one
    # two trajectories in turn (draws 0, 2 and 1, 3): each one's risk, averaged
    two = dataclasses.replace(rc, trajectories=load_scenario("paper-lissajous").tuning.robust.trajectories[:1])
    assert risk(costs, dataclasses.replace(two, risk="worst")).tolist() == [(2.0 + 5.0) / 2, 3.0]
    assert risk(costs, dataclasses.replace(two, risk="cvar", cvar_share=0.5)).tolist() == [(2.0 + 5.0) / 2, 3.0]
    assert risk(costs, dataclasses.replace(two, risk="cvar", cvar_share=1.0)).tolist() == [(1.5 + 4.5) / 2, 3.0]


def test_robust_cost_flies_every_draw_and_a_bad_candidate_costs_more():
    scenario = _short(load_scenario("paper-lissajous"), draws=3, duration_s=3.0)
    cfg = load_controller("ladrc-cism")
    space = GainSpace(cfg)
    good = space.encode(cfg)
    bad = good.copy()
    bad[space.names().index("position.x/y.omega_c_rad_s")] = math.log(0.1)  # a limp horizontal loop
    total, per_draw = robust_cost(space, robust_draws(scenario), np.vstack([good, bad]), [101],
                                  scenario.tuning.robust)
    assert per_draw.shape == (2, 3)
    assert np.all(np.isfinite(per_draw))
    assert total[1] > total[0]


def test_tune_robust_never_worse_than_its_start_and_says_how(tmp_path):
    scenario = _short(load_scenario("paper-lissajous"), draws=2, duration_s=2.0)
    start = load_controller("pid")
    cfg, result = tune_robust(start, scenario, optimizer="cma", population=4, iterations=2, seed=3)
    assert result.best_cost <= result.start_cost
    assert all(b <= a for a, b in zip(result.curve, result.curve[1:]))
    assert "--robust" in cfg.origin and "cvar" in cfg.origin and "2 draws" in cfg.origin


def test_robust_section_errors_name_the_key(tmp_path):
    base = yaml.safe_load(open(load_scenario("paper-lissajous").path))
    base["tuning"]["robust"]["ranges"]["mass_scale"] = [1.3, 0.7]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError, match="tuning.robust.ranges.mass_scale"):
        load_scenario(str(path))
    base["tuning"]["robust"]["ranges"]["mass_scale"] = [0.7, 1.3]
    base["tuning"]["robust"]["gps_rate_hz"] = [30]
    path.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError, match="gps_rate_hz"):
        load_scenario(str(path))
    base["tuning"]["robust"]["gps_rate_hz"] = [50]
    base["tuning"]["robust"]["ranges"]["wingspan_m"] = [1, 2]
    path.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError, match="tuning.robust.ranges.wingspan_m"):
        load_scenario(str(path))
    del base["tuning"]["robust"]["ranges"]["wingspan_m"]
    base["tuning"]["robust"]["trajectories"][1]["type"] = "spiral"
    path.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError, match=r"tuning.robust.trajectories.1.type"):
        load_scenario(str(path))
    base["tuning"]["robust"]["trajectories"] = {"type": "circle"}
    path.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError, match="tuning.robust.trajectories' must be a list"):
        load_scenario(str(path))
    base["tuning"]["robust"]["trajectories"] = []
    base["tuning"]["robust"]["corners"] = [{"mass_scale": 1.3, "wingspan_m": 2.0}]
    path.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError, match="tuning.robust.corners.0.wingspan_m"):
        load_scenario(str(path))
    base["tuning"]["robust"]["corners"] = [{"mass_scale": 1.3}, {"gps_rate_hz": 30}]
    path.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError, match="tuning.robust.corners.1.gps_rate_hz' 30 must divide"):
        load_scenario(str(path))
    base["tuning"]["robust"]["corners"] = {"mass_scale": 1.3}
    path.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError, match="tuning.robust.corners' must be a list"):
        load_scenario(str(path))


def test_tune_robust_cli_refuses_a_scenario_without_draws(run_offboard):
    r = run_offboard("tune", "--controller", "pid", "--robust", "--scenario", "paper-step")
    assert r.returncode == 2
    assert "tuning.robust" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_sweep_has_a_gps_rate_axis(run_offboard, tmp_path):
    r = run_offboard("sweep", "--controllers", "pid", "--gust-m-s", "0", "--mass-scale", "1.0", "--gps-delay-s", "0.1",
                     "--gps-rate-hz", "10", "50", "--seeds", "1", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    assert [float(row["gps_rate_hz"]) for row in rows] == [10.0, 50.0]
    assert all(row["broken"] == "False" for row in rows)
    bad = run_offboard("sweep", "--gps-rate-hz", "30", "--out", tmp_path)
    assert bad.returncode == 2 and "--gps-rate-hz 30" in bad.stderr


def test_validation_draws_are_a_stream_of_their_own():
    scenario = _short(load_scenario("paper-lissajous"), validation_draws=6)
    tuning, validation = robust_draws(scenario), robust_draws(scenario, VALIDATION_DRAWS)
    assert len(validation) == 6 and all(v is not scenario for v in validation)
    masses = {d.plant.mass_kg for d in tuning}
    assert not masses & {v.plant.mass_kg for v in validation}
    turn = (scenario.trajectory,) + scenario.tuning.robust.trajectories
    assert [v.trajectory for v in validation] == [turn[j % 3] for j in range(6)]  # as risk() groups them


def test_early_stopping_gives_back_a_checkpoint_that_the_validation_draws_prefer():
    """A run whose late best only seems best (its tuning risk given here as 0, far below the
    start's): on the validation draws the limp candidate costs more than the start, so the
    start is chosen, with its own tuning risk, and the origin says how."""
    from offboard.tuning import StageResult, _validated
    scenario = _short(load_scenario("paper-lissajous"), draws=3, duration_s=3.0, validation_draws=3, checkpoints=2)
    cfg = load_controller("ladrc-cism")
    space = GainSpace(cfg)
    good = space.encode(cfg)
    limp = good.copy()
    limp[space.names().index("position.x/y.omega_c_rad_s")] = math.log(0.1)
    result = StageResult("robust", space.names(), 1.0, 0.0, [1.0, 0.5, 0.0], 8)
    x, chosen, said = _validated(space, scenario, [good, limp, limp], result, [101], None)
    assert np.array_equal(x, good) and chosen.best_cost == 1.0
    assert "iterations [0, 2]" in said and "3 validation draws" in said and "iteration 0's" in said
    # the other way round: a candidate as good on both is kept at the end
    x, chosen, _ = _validated(space, scenario, [limp, good, good], StageResult("robust", space.names(), 9.0, 1.0,
                                                                           [9.0, 1.0, 1.0], 8), [101], None)
    assert np.array_equal(x, good) and chosen.best_cost == 1.0


def test_tune_robust_with_validation_draws_says_which_checkpoint_it_chose():
    scenario = _short(load_scenario("paper-lissajous"), draws=2, duration_s=2.0, validation_draws=2, checkpoints=3)
    cfg, result = tune_robust(load_controller("pid"), scenario, optimizer="cma", population=4, iterations=2, seed=3)
    # the checkpoints are iterations 0, 1 and 2, a repeated best listed once
    assert "judged on 2 validation draws" in cfg.origin and "of the best at iterations [0" in cfg.origin
    assert result.best_cost in result.curve


def test_the_tracking_cost_counts_an_attitude_limit_cycle_that_the_position_hides():
    """Two flights with the same position errors, one with a 0.2 rad roll oscillation about its
    reference: position alone scores them alike; the cost tells them apart by the attitude's
    e_mse, weighed attitude_m_per_rad."""
    from types import SimpleNamespace
    from offboard.tuning import CostWeights, flight_costs
    t = np.linspace(0.0, 10.0, 501)
    steady = np.zeros_like(t)
    shaking = 0.2 * np.sin(2.0 * np.pi * 4.3 * t)
    columns = {"x_ref": np.column_stack([0.05 * np.sin(t)] * 2), "x_true": np.zeros((t.size, 2))}
    for axis in ("y", "z"):
        columns[f"{axis}_ref"] = columns[f"{axis}_true"] = np.zeros((t.size, 2))
    for axis in ("pitch", "yaw"):
        columns[f"{axis}_ref"] = columns[f"{axis}_true"] = np.zeros((t.size, 2))
    columns["roll_ref"] = np.full((t.size, 2), 0.1)
    columns["roll_true"] = 0.1 + np.column_stack([steady, shaking])
    flights = SimpleNamespace(columns=columns)
    position_only = flight_costs(flights, CostWeights(attitude_m_per_rad=0.0))
    assert position_only[0] == position_only[1]
    cost = flight_costs(flights)
    roll_e_mse = np.sqrt(np.mean(shaking ** 2))
    assert cost[0] == pytest.approx(position_only[0])
    assert cost[1] - cost[0] == pytest.approx(CostWeights().attitude_m_per_rad * roll_e_mse)
    columns["yaw_true"] = np.column_stack([steady, np.full_like(t, np.nan)])
    assert flight_costs(flights)[1] == CostWeights().diverged  # a NaN attitude is a diverged flight


def test_each_draw_flies_behind_one_of_the_listed_attitude_loops():
    """px4-sih-lissajous's draws fly the attitude target with PX4's attitude loop (`fly
    --setpoint attitude`) or the controller's own (`torque`), drawn; the EKF-fused position
    leaves the companion no delay to predict, whatever the GPS's delay."""
    scenario = load_scenario("px4-sih-lissajous")
    assert scenario.attitude_loop == "autopilot"
    rc = scenario.tuning.robust
    assert set(rc.attitude_loops) == {"autopilot", "controller"}
    draws = robust_draws(scenario)
    loops = [d.attitude_loop for d in draws[1:]]
    assert set(loops) == {"autopilot", "controller"}
    assert all(d.estimator.position_delay_s == 0.0 for d in draws)
    assert any(d.gps.delay_s > 0.05 for d in draws)
    unlisted = robust_draws(_short(load_scenario("paper-lissajous"), attitude_loops=()))
    assert {d.attitude_loop for d in unlisted} == {"controller"}  # none listed: the scenario's own


def test_a_corner_may_name_its_attitude_loop_and_a_bad_one_is_refused(tmp_path):
    text = (CONFIG_ROOT / "scenarios" / "px4-sih-lissajous.yaml").read_text()
    corner = text.replace("    phase_margin_deg: 30\n",
                          "    phase_margin_deg: 30\n    corners: [{mass_scale: 1.3, attitude_loop: autopilot}]\n")
    path = tmp_path / "corner.yaml"
    path.write_text(corner)
    scenario = load_scenario(path)
    assert scenario.tuning.robust.corners == ({"mass_scale": 1.3, "attitude_loop": "autopilot"},)
    assert all(d.attitude_loop == "autopilot" for d in robust_draws(scenario)[-3:])
    path.write_text(text.replace("attitude_loops: [autopilot, controller]", "attitude_loops: [autopilot, px4]"))
    with pytest.raises(ConfigError, match="tuning.robust.attitude_loops"):
        load_scenario(path)
    path.write_text(text.replace("attitude_loop: autopilot\n", "attitude_loop: rates\n"))
    with pytest.raises(ConfigError, match="attitude_loop"):
        load_scenario(path)


def test_a_draw_may_start_turned_from_the_references_heading():
    """start_yaw_error_rad: the vehicle is armed facing anywhere, so the yaw loop must turn
    it; the sim starts there and the reference keeps the trajectory's heading."""
    scenario = load_scenario("paper-lissajous")
    lo, hi = scenario.tuning.robust.ranges["start_yaw_error_rad"]
    assert lo < 0.0 < hi
    drawn = drawn_scenario(scenario, {"start_yaw_error_rad": 0.4}, None, scenario.trajectory)
    assert drawn.start_yaw_error_rad == 0.4 and drawn.trajectory.yaw_rad == scenario.trajectory.yaw_rad
    result = simulate(drawn, load_controller("ladrc-cism"), duration_s=6.0)
    yaw = result.columns["yaw_true"]
    assert yaw[0] == pytest.approx(scenario.trajectory.yaw_rad + 0.4)
    assert np.all(result.columns["yaw_ref"][1:] == scenario.trajectory.yaw_rad)
    assert abs(yaw[-1] - scenario.trajectory.yaw_rad) < 0.2  # turned towards it


def test_a_draw_scales_the_plants_drag_and_not_the_models():
    """drag_scale: the aircraft drags more or less than its vehicle file says, which the
    controllers are told of and cancel (ModelKnowledge.drag_per_mass)."""
    scenario = load_scenario("px4-sih-lissajous")
    assert scenario.tuning.robust.ranges["drag_scale"] == (0.5, 1.5)
    drawn = drawn_scenario(scenario, {"drag_scale": 1.5}, None, scenario.trajectory)
    assert drawn.plant.linear_drag_n_per_m_s == pytest.approx((1.5, 1.5, 1.5))
    assert drawn.vehicle.linear_drag_n_per_m_s == (1.0, 1.0, 1.0)
    x450 = load_scenario("paper-lissajous")
    drawn = drawn_scenario(x450, {"drag_scale": 0.5}, None, x450.trajectory)
    assert drawn.plant.drag_coeff == pytest.approx(tuple(0.5 * k for k in x450.vehicle.drag_coeff))
    assert drawn.vehicle.drag_coeff == x450.vehicle.drag_coeff
