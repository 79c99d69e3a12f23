"""Tests for offboard.config: the shipped YAML loads; bad YAML is a ConfigError naming the file
and the key (DESIGN.md: "an unknown or missing key is an error that names the key and the file")."""
import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from offboard import config
from offboard.config import ConfigError, load_controller, load_scenario, load_vehicle

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "configs" / "scenarios").glob("*.yaml"))
CONTROLLERS = sorted((ROOT / "configs" / "controllers").glob("*.yaml"))
VEHICLES = sorted((ROOT / "configs" / "vehicles").glob("*.yaml"))


def _shipped(kind, stem):
    return yaml.safe_load((ROOT / "configs" / kind / f"{stem}.yaml").read_text())


def _write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def _error(loader, path):
    with pytest.raises(ConfigError) as info:
        loader(str(path))
    message = str(info.value)
    assert "\n" not in message, f"not one line: {message!r}"
    assert path.name in message, f"the file is not named: {message!r}"
    return message


# ----------------------------------------------------------------------------- shipped configs

def test_shipped_configs_exist():
    stems = {p.stem for p in SCENARIOS}
    assert {"paper-lissajous", "paper-lissajous-calm"} <= stems
    assert {"ladrc-cism", "ladrc", "pid", "paper-table1", "paper-table2"} <= {p.stem for p in CONTROLLERS}


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_shipped_scenario_loads(path):
    by_name = load_scenario(path.stem)
    by_path = load_scenario(str(path))
    assert by_name.name == by_path.name == path.stem
    assert by_name.duration_s > 0
    assert by_name.trajectory.type in config.TRAJECTORY_TYPES
    assert by_name.vehicle.mass_kg > 0 and by_name.plant.mass_kg > 0
    # loading is deterministic and gives equal frozen objects (apart from how it was named)
    assert dataclasses.replace(by_name, path="") == dataclasses.replace(by_path, path="")


@pytest.mark.parametrize("path", CONTROLLERS, ids=lambda p: p.stem)
def test_every_shipped_controller_loads(path):
    cfg = load_controller(str(path))
    assert cfg.name in config.CONTROLLER_NAMES
    assert set(cfg.position) == {"x", "y", "z"}
    assert set(cfg.attitude) == {"roll", "pitch", "yaw"}
    for gains in list(cfg.position.values()) + list(cfg.attitude.values()):
        assert gains and all(v >= 0 for v in gains.values())


@pytest.mark.parametrize("name", config.CONTROLLER_NAMES)
def test_bare_controller_name_is_the_shipped_file(name):
    cfg = load_controller(name)
    assert cfg.name == name
    assert Path(cfg.path).resolve() == (ROOT / "configs" / "controllers" / f"{name}.yaml").resolve()


@pytest.mark.parametrize("path", VEHICLES, ids=lambda p: p.stem)
def test_every_shipped_vehicle_loads(path):
    v = load_vehicle(path.stem)
    assert v.mass_kg > 0 and len(v.inertia_kg_m2) == 3 and len(v.drag_coeff) == 3


def test_x450_has_the_papers_parameters():
    v = load_vehicle("x450")
    assert v.mass_kg == pytest.approx(1.515)
    assert v.inertia_kg_m2 == pytest.approx((0.0211, 0.0211, 0.0366))
    assert v.arm_length_m == pytest.approx(0.63)
    assert v.thrust_coeff == pytest.approx(1.681e-5)
    assert v.moment_coeff == pytest.approx(2.783e-7)


def test_linear_drag_and_angular_damping_default_to_none():
    """Optional keys: a vehicle that does not give them (the X450) has neither."""
    v = load_vehicle("x450")
    assert v.linear_drag_n_per_m_s == (0.0, 0.0, 0.0)
    assert v.angular_damping_n_m_per_rad_s == (0.0, 0.0, 0.0)


def test_px4_sih_quadx_has_sihs_drag_and_damping():
    """SIH_KDV = 1.0 N/(m/s) (linear, isotropic) and SIH_KDW = 0.025 N m/(rad/s), no quadratic
    drag (sih_params.c, sih.cpp's generate_force_and_torques)."""
    v = load_vehicle("px4-sih-quadx")
    assert v.linear_drag_n_per_m_s == (1.0, 1.0, 1.0)
    assert v.angular_damping_n_m_per_rad_s == (0.025, 0.025, 0.025)
    assert v.drag_coeff == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("key", ["linear_drag_n_per_m_s", "angular_damping_n_m_per_rad_s"])
@pytest.mark.parametrize("value", [[1.0, -0.5, 0.0], [1.0, 1.0], "fast", [1.0, float("nan"), 0.0]])
def test_bad_linear_drag_or_angular_damping_names_the_key(tmp_path, key, value):
    data = _shipped("vehicles", "x450")
    data[key] = value
    message = _error(load_vehicle, _write(tmp_path, "bad-drag.yaml", data))
    assert key in message


@pytest.mark.parametrize("key", ["linear_drag_n_per_m_s", "angular_damping_n_m_per_rad_s"])
def test_plant_overrides_linear_drag_and_angular_damping(tmp_path, key):
    """The plant may differ from the model in them (plant_overrides), checked as in a vehicle;
    an override of another key keeps the vehicle's (robust draws, sweep cells)."""
    data = _shipped("scenarios", "paper-lissajous")
    data["plant_overrides"] = {key: [0.5, 0.25, 0.125]}
    s = load_scenario(str(_write(tmp_path, "damped.yaml", data)))
    assert getattr(s.plant, key) == (0.5, 0.25, 0.125)
    assert getattr(s.vehicle, key) == (0.0, 0.0, 0.0)
    heavier = config.apply_overrides(s.plant, {"mass_kg": 2.0}, s.path)
    assert getattr(heavier, key) == (0.5, 0.25, 0.125) and heavier.mass_kg == 2.0
    data["plant_overrides"] = {key: [0.5, -1.0, 0.0]}
    message = _error(load_scenario, _write(tmp_path, "ov-damped.yaml", data))
    assert f"plant_overrides.{key}" in message


# ----------------------------------------------------------------------------- malformed / missing / unknown

def test_malformed_yaml_names_the_file(tmp_path):
    path = _write(tmp_path, "broken.yaml", "duration_s: 20\ntrajectory: [1, 2\n")
    message = _error(load_scenario, path)
    assert "malformed" in message.lower() or "yaml" in message.lower()


def test_malformed_controller_yaml_names_the_file(tmp_path):
    path = _write(tmp_path, "broken-ctl.yaml", "controller: ladrc\nposition: {x: {omega_o_rad_s: 5\n")
    _error(load_controller, path)


def test_yaml_that_is_not_a_mapping(tmp_path):
    path = _write(tmp_path, "list.yaml", "- 1\n- 2\n")
    _error(load_scenario, path)


def test_control_character_in_yaml_is_a_one_line_error(tmp_path):
    path = _write(tmp_path, "bell.yaml", "duration_s: 20\x07\n")
    _error(load_scenario, path)


def test_binary_yaml_is_a_config_error(tmp_path):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"\x93\xff\xfe\x00duration_s: 20\n")
    _error(load_scenario, path)


def test_scenario_missing_duration(tmp_path):
    data = _shipped("scenarios", "paper-lissajous")
    del data["duration_s"]
    message = _error(load_scenario, _write(tmp_path, "no-duration.yaml", data))
    assert "duration_s" in message and "missing" in message.lower()


def test_scenario_missing_nested_key(tmp_path):
    data = _shipped("scenarios", "paper-lissajous")
    del data["environment"]["gps"]["rate_hz"]
    message = _error(load_scenario, _write(tmp_path, "no-gps-rate.yaml", data))
    assert "environment.gps.rate_hz" in message


def test_controller_missing_attitude_roll_k1(tmp_path):
    data = _shipped("controllers", "ladrc-cism")
    del data["attitude"]["roll"]["k1"]
    message = _error(load_controller, _write(tmp_path, "no-k1.yaml", data))
    assert "attitude.roll.k1" in message and "missing" in message.lower()


def test_scenario_unknown_top_level_key(tmp_path):
    data = _shipped("scenarios", "paper-lissajous")
    data["durration_s"] = 20
    message = _error(load_scenario, _write(tmp_path, "typo.yaml", data))
    assert "durration_s" in message and "unknown" in message.lower()


def test_scenario_unknown_nested_key(tmp_path):
    data = _shipped("scenarios", "paper-lissajous")
    data["environment"]["wind"]["gusty"] = True
    message = _error(load_scenario, _write(tmp_path, "gusty.yaml", data))
    assert "environment.wind.gusty" in message and "unknown" in message.lower()


def test_controller_unknown_key(tmp_path):
    data = _shipped("controllers", "ladrc-cism")
    data["attitude"]["yaw"]["omega_o_rad_s"] = 10.0  # an LADRC gain in a CISM axis
    message = _error(load_controller, _write(tmp_path, "mixed.yaml", data))
    assert "attitude.yaw.omega_o_rad_s" in message


def test_cism_switching_gain_below_eq39_is_refused(tmp_path):
    """A CISM axis stating its lumped-disturbance bound must satisfy k >= 1.5 + bound."""
    data = _shipped("controllers", "ladrc-cism")
    data["attitude"]["roll"]["disturbance_bound_rad_s2"] = 50.0
    data["attitude"]["roll"]["k"] = 51.4
    message = _error(load_controller, _write(tmp_path, "weak.yaml", data))
    assert "attitude.roll.k" in message and "eq. (39)" in message
    data["attitude"]["roll"]["k"] = 51.5
    cfg = load_controller(str(_write(tmp_path, "ok.yaml", data)))
    assert cfg.attitude["roll"]["disturbance_bound_rad_s2"] == 50.0


@pytest.mark.parametrize("value", [-5, 0])
def test_controller_bandwidth_must_be_positive(tmp_path, value):
    data = _shipped("controllers", "ladrc-cism")
    data["position"]["x"]["omega_o_rad_s"] = value
    message = _error(load_controller, _write(tmp_path, "neg.yaml", data))
    assert "position.x.omega_o_rad_s" in message
    assert "> 0" in message


def test_controller_gain_must_be_a_number(tmp_path):
    data = _shipped("controllers", "pid")
    data["position"]["z"]["kp_vel"] = "fast"
    message = _error(load_controller, _write(tmp_path, "text-gain.yaml", data))
    assert "position.z.kp_vel" in message


def test_controller_unknown_law_name(tmp_path):
    data = _shipped("controllers", "ladrc")
    data["controller"] = "mpc"
    message = _error(load_controller, _write(tmp_path, "mpc.yaml", data))
    assert "controller" in message and "mpc" in message


def test_unknown_controller_name():
    with pytest.raises(ConfigError) as info:
        load_controller("no-such-controller")
    message = str(info.value)
    assert "no-such-controller" in message and "\n" not in message
    assert "ladrc-cism" in message  # it says which names are known


def test_unknown_scenario_name():
    with pytest.raises(ConfigError) as info:
        load_scenario("no-such-scenario")
    message = str(info.value)
    assert "no-such-scenario" in message and "\n" not in message
    assert "paper-lissajous" in message


def test_nonexistent_scenario_path(tmp_path):
    path = tmp_path / "missing.yaml"
    message = _error(load_scenario, path)
    assert str(path) in message


def test_scenario_unknown_vehicle(tmp_path):
    data = _shipped("scenarios", "paper-lissajous")
    data["vehicle"] = "x999"
    with pytest.raises(ConfigError) as info:
        load_scenario(str(_write(tmp_path, "x999.yaml", data)))
    assert "x999" in str(info.value)


def test_scenario_bad_trajectory_type(tmp_path):
    data = _shipped("scenarios", "paper-lissajous")
    data["trajectory"]["type"] = "spiral"
    message = _error(load_scenario, _write(tmp_path, "spiral.yaml", data))
    assert "trajectory.type" in message and "spiral" in message


# ----------------------------------------------------------------------------- plant overrides, seeds

def test_plant_overrides_unknown_key(tmp_path):
    data = _shipped("scenarios", "paper-lissajous")
    data["plant_overrides"] = {"mass": 1.9}
    message = _error(load_scenario, _write(tmp_path, "ov-unknown.yaml", data))
    assert "plant_overrides.mass" in message


def test_plant_overrides_bad_value(tmp_path):
    data = _shipped("scenarios", "paper-lissajous")
    data["plant_overrides"] = {"mass_kg": -1.0}
    message = _error(load_scenario, _write(tmp_path, "ov-negative.yaml", data))
    assert "plant_overrides.mass_kg" in message


def test_plant_overrides_mass_changes_plant_not_model(tmp_path):
    data = _shipped("scenarios", "paper-lissajous")
    data["plant_overrides"] = {"mass_kg": 1.9}
    s = load_scenario(str(_write(tmp_path, "heavy.yaml", data)))
    assert s.plant.mass_kg == pytest.approx(1.9)
    assert s.vehicle.mass_kg == pytest.approx(1.515)
    for field in config.VEHICLE_KEYS:  # nothing else differs
        if field != "mass_kg":
            assert getattr(s.plant, field) == getattr(s.vehicle, field), field


def test_no_plant_overrides_plant_is_the_model():
    s = load_scenario("paper-lissajous")
    for field in config.VEHICLE_KEYS:
        assert getattr(s.plant, field) == getattr(s.vehicle, field), field


def test_with_seed_changes_the_seed_only():
    s = load_scenario("paper-lissajous")
    t = s.with_seed(s.wind.seed + 41)
    assert t.wind.seed == s.wind.seed + 41
    assert s.wind.seed == load_scenario("paper-lissajous").wind.seed  # frozen: original unchanged
    assert dataclasses.replace(t, wind=s.wind) == s


def test_scenario_is_frozen():
    s = load_scenario("paper-lissajous")
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.duration_s = 1.0


@pytest.mark.parametrize("seed", [-1, 1.5, "one", True])
def test_bad_wind_seed(tmp_path, seed):
    data = _shipped("scenarios", "paper-lissajous")
    data["environment"]["wind"]["seed"] = seed
    message = _error(load_scenario, _write(tmp_path, "seed.yaml", data))
    assert "environment.wind.seed" in message


def test_vehicle_derived_quantities_are_the_ones_everybody_uses():
    """The thrust limits, the weight, the hover thrust and the torque of one normalized unit
    are derived on VehicleConfig once; the plant's model, the autopilot and the controller's
    model knowledge see the same numbers (bit for bit)."""
    import math

    from offboard.controllers import ModelKnowledge
    from offboard.px4 import PARAM_REAL32
    from sitl_plant import physics
    from sitl_plant.server import Emulator

    v = load_vehicle("x450")
    w = v.motor_max_rad_s
    assert v.thrust_max_n == 4.0 * v.thrust_coeff * w ** 2  # as each of them wrote it before
    assert v.thrust_min_n == 4.0 * v.thrust_coeff * v.motor_min_rad_s ** 2
    assert v.hover_thrust_n == v.mass_kg * 9.80665
    assert round(v.hover_thrust, 3) == 0.393  # the X450's MPC_THR_HOVER
    # PX4's control allocation on a square X: a unit of roll moves each motor by sqrt(1/2) of
    # its range, a unit of yaw by all of it; each motor's lever about roll is L sqrt(1/2)
    roll = 4 * math.sqrt(0.5) * v.thrust_coeff * w ** 2 * v.arm_length_m * math.sqrt(0.5)
    assert v.torque_max_nm == pytest.approx((roll, roll, 4 * v.moment_coeff * w ** 2), rel=1e-12)
    m = physics.vehicle_model(v)
    assert (m.thrust_max_n, m.thrust_min_n, m.hover_thrust_n) == (v.thrust_max_n, v.thrust_min_n, v.hover_thrust_n)
    half = physics.mix(v.thrust_max_n / 2, 0.1 * roll, 0.0, 0.0, m)  # a tenth of a unit at half thrust
    assert [s * s / m.speed2_max for s in half] == pytest.approx([0.5 + d * 0.1 * math.sqrt(0.5) for d in (1, -1, -1, 1)])
    knowledge = ModelKnowledge(v)  # what the controller assumes (offboard/controllers.py)
    assert knowledge.thrust_max_n == v.thrust_max_n
    assert knowledge.thrust_min_n == max(v.thrust_min_n, 0.1 * v.hover_thrust_n)  # its floor: 10% of the weight
    emu = Emulator(load_scenario("paper-lissajous"), out=_Sink())
    assert emu.ap.thrust_max_n == v.thrust_max_n and emu.ap.torque_max == v.torque_max_nm
    assert emu.params["MPC_THR_HOVER"] == pytest.approx(round(v.hover_thrust, 3))
    assert PARAM_REAL32 == emu.params.table[emu.params.index["MPC_THR_HOVER"]].kind


class _Sink:
    def write(self, buf):
        pass


# ----------------------------------------------------------------------------- autopilot parameters

def test_px4_sih_quadx_flies_px4s_defaults_as_its_airframe_file_sets_no_gain():
    """10040_sihsim_quadx sets CA_ROTOR_*, EKF2_GPS_DELAY and the sensors, no MC_* or MPC_*:
    the emulator's parameter table then holds PX4's defaults."""
    from offboard.px4 import CASCADE_PARAMS
    from sitl_plant.server import Emulator
    assert load_vehicle("px4-sih-quadx").autopilot_params == ()
    emu = Emulator(load_scenario("px4-sih-lissajous"), out=_Sink())
    assert {name: emu.params[name] for name in CASCADE_PARAMS} == {n: spec[0] for n, spec in CASCADE_PARAMS.items()}
    assert (emu.params["MC_ROLLRATE_P"], emu.params["MPC_XY_P"], emu.params["MC_YAW_WEIGHT"]) == (0.15, 0.95, 0.4)


def test_a_vehicles_autopilot_params_are_its_autopilots_defaults():
    """x450 names its gains as an airframe file does (the nominal pid set in PX4's units)."""
    from sitl_plant.server import Emulator
    params = dict(load_vehicle("x450").autopilot_params)
    assert params["MC_ROLLRATE_P"] == 0.06094 and params["MPC_XY_VEL_P_ACC"] == 7.3033
    emu = Emulator(load_scenario("paper-lissajous"), out=_Sink())
    assert all(emu.params[name] == value for name, value in params.items())
    assert emu.params["MC_YAW_TQ_CUTOFF"] == 2.0  # not named: PX4's default


@pytest.mark.parametrize("params, named", [({"MC_ROLRATE_P": 0.1}, "autopilot_params.MC_ROLRATE_P"),
                                           ({"MC_ROLLRATE_P": "fast"}, "autopilot_params.MC_ROLLRATE_P"),
                                           ({"MPC_TILTMAX_AIR": 95.0}, "autopilot_params.MPC_TILTMAX_AIR")])
def test_a_bad_autopilot_param_is_one_line_naming_it(tmp_path, params, named):
    data = _shipped("vehicles", "px4-sih-quadx")
    data["autopilot_params"] = params
    message = _error(load_vehicle, _write(tmp_path, "bad-autopilot.yaml", data))
    assert named in message and "\n" not in message


@pytest.mark.parametrize("name", ["x450", "px4-sih-quadx"])
def test_hover_authority_is_what_the_mixer_gives_while_holding_the_weight(name):
    """hover_ang_accel_max_rad_s2: a demand of exactly it about one axis at hover thrust is
    mixed without losing thrust, and puts a motor at its limit (so no more fits)."""
    from sitl_plant import physics

    v = load_vehicle(name)
    m = physics.vehicle_model(v)
    authority = v.hover_ang_accel_max_rad_s2
    for axis in range(3):
        torque = [0.0, 0.0, 0.0]
        torque[axis] = authority[axis] * v.inertia_kg_m2[axis]
        speeds = physics.mix(v.hover_thrust_n, *torque, m)
        thrust, *wrench = physics.wrench_from_motor_speeds(*speeds, m)
        assert thrust == pytest.approx(v.hover_thrust_n, rel=1e-9)
        assert wrench == pytest.approx(torque, rel=1e-9, abs=1e-12)
        squared = [s * s for s in speeds]
        assert max(squared) == pytest.approx(m.speed2_max, rel=1e-9) or min(squared) == pytest.approx(m.speed2_min, abs=1e-6)


def test_a_controller_never_asks_more_than_the_model_can_give_at_hover():
    """The x450's gains flown on PX4's SIH frame (a quarter of the roll authority): clipped
    at SIH's hover authority, CISM leaves the mixer thrust to hold altitude; at the config's
    200 rad/s^2 it chattered the collective away (3D true e_mse 1.8 m, z falling)."""
    from offboard import metrics
    from offboard.controllers import make_controller
    from offboard.sim import simulate

    sih = load_vehicle("px4-sih-quadx")
    cfg = load_controller("ladrc-cism")
    assert cfg.limits.ang_accel_max_rad_s2[0] > 2.0 * sih.hover_ang_accel_max_rad_s2[0]
    ctrl = make_controller(cfg, sih, 0.02, 0.004)
    assert ctrl.ang_accel_max == pytest.approx(sih.hover_ang_accel_max_rad_s2)
    assert make_controller(cfg, load_vehicle("x450"), 0.02, 0.004).ang_accel_max[:2] == cfg.limits.ang_accel_max_rad_s2[:2]
    sih_lissajous = load_scenario("px4-sih-lissajous")
    # the truth, without EKF2's slow tilt error (its estimate wanders off the truth by 0.3-0.5 m)
    exact_tilt = dataclasses.replace(sih_lissajous, imu=dataclasses.replace(sih_lissajous.imu, tilt_error_std_rad=(0.0, 0.0)))
    result = simulate(exact_tilt, cfg)
    errors, finite = metrics.true_position_errors(result.columns)
    assert finite
    assert max(e_mse for _, e_mse in errors.values()) < 0.3


def test_the_autopilots_attitude_gains_are_px4s_in_angular_acceleration():
    """MC_*RATE_P/I/D act on normalized torque: x K x torque unit / I gives the `pid` law's
    angular acceleration gains. x450's autopilot_params are nominal/pid.yaml's gains converted
    the other way (their comments), but for the roll and pitch attitude P; SIH's quadrotor
    flies PX4's defaults, whose P rate loop's time constant is 1 / kp_rate
    (VehicleConfig.rate_loop_time_constants_s)."""
    x450 = load_vehicle("x450")
    gains, rate_max = x450.autopilot_attitude_gains()
    assert gains["roll"]["kp_att"] == 6.5 and gains["roll"]["kp_rate"] == pytest.approx(34.41, rel=1e-3)
    assert gains["yaw"]["ki_rate"] == pytest.approx(0.24622, rel=1e-3)
    assert rate_max == pytest.approx((3.8, 3.8, 3.8), rel=1e-3)
    sih = load_vehicle("px4-sih-quadx")
    gains, rate_max = sih.autopilot_attitude_gains()
    taus = sih.rate_loop_time_constants_s((0.15, 0.15, 0.2), (1.0, 1.0, 1.0))
    assert [1.0 / gains[a]["kp_rate"] for a in ("roll", "pitch", "yaw")] == pytest.approx(taus)
    assert gains["roll"]["kp_att"] == 4.0 and rate_max[2] == pytest.approx(math.radians(200.0))


@pytest.mark.parametrize("key,value", [("tilt_error_std_rad", [0.01, -0.01]), ("tilt_error_std_rad", [0.01]),
                                       ("tilt_error_std_rad", "small"), ("tilt_error_time_s", 0.0),
                                       ("tilt_error_time_s", float("nan"))])
def test_a_bad_tilt_error_is_one_line_naming_it(tmp_path, key, value):
    data = _shipped("scenarios", "px4-sih-lissajous")
    data["environment"]["imu"][key] = value
    message = _error(load_scenario, _write(tmp_path, "tilt.yaml", data))
    assert f"environment.imu.{key}" in message


def test_an_exponent_yaml_reads_as_text_is_named_with_how_to_write_it(tmp_path):
    """PyYAML reads 1e9 (no point, no sign) as a string: the line says so and gives the
    spelling it reads as a number."""
    text = (ROOT / "configs" / "scenarios" / "paper-lissajous.yaml").read_text().replace("duration_s: 20", "duration_s: 2e1", 1)
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"'duration_s' must be a finite number, got '2e1' \(YAML reads 2e1 as text: "
                                          r"write it 2\.0e\+1\)"):
        load_scenario(str(path))
    assert yaml.safe_load("x: 2.0e+1") == {"x": 20.0}


# ----------------------------------------------------------------------------- bounds of what is read

def _cli_bad_input(capsys, argv, *names):
    """The offboard parser (and command) on argv: exit 2, one stderr line naming `names`, no traceback."""
    from offboard.cli import main
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's refusal (OneLineParser.error)
        code = exc.code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and "Traceback" not in err and len(lines) == 1, (code, err)
    assert all(str(n) in lines[0] for n in names), lines[0]
    return lines[0]


@pytest.mark.parametrize("section, key", [((), "duration_s"), (("tuning",), "duration_s"),
                                          (("tuning", "robust"), "duration_s")])
@pytest.mark.parametrize("value", [1.0e9, 1801.0])
def test_a_flight_longer_than_half_an_hour_is_refused(tmp_path, section, key, value):
    """1e9 s made `sim` ask for 373 GiB (a traceback); 1e4 s flew for minutes."""
    data = _shipped("scenarios", "paper-lissajous")
    where = data
    for name in section:
        where = where[name]
    where[key] = value
    message = _error(load_scenario, _write(tmp_path, "long.yaml", data))
    assert f"'{'.'.join(section + (key,))}' must be <= 1800" in message
    assert config.DURATION_MAX_S == 1800.0 and load_scenario("paper-lissajous").duration_s <= config.DURATION_MAX_S


def test_sim_of_a_too_long_flight_is_one_line(tmp_path, capsys):
    data = _shipped("scenarios", "paper-lissajous")
    data["duration_s"] = 1.0e9
    path = _write(tmp_path, "long.yaml", data)
    _cli_bad_input(capsys, ["sim", "--controller", "pid", "--scenario", str(path)], path.name, "'duration_s'", "1800")


@pytest.mark.parametrize("name", ["MC_ROLLRATE_P", "MC_PITCHRATE_P", "MC_YAWRATE_P", "MC_ROLLRATE_K", "MC_YAWRATE_K"])
def test_a_zero_rate_gain_is_refused_in_a_vehicle(tmp_path, name):
    """`sim --attitude-loop autopilot` divided by K x P (ZeroDivisionError) where it was 0."""
    data = _shipped("vehicles", "x450")
    data["autopilot_params"][name] = 0
    message = _error(load_vehicle, _write(tmp_path, "zero-gain.yaml", data))
    assert f"'autopilot_params.{name}' must be > 0, got 0" in message


def test_sim_behind_an_autopilot_with_no_rate_gain_is_one_line(tmp_path, capsys):
    vehicle = _shipped("vehicles", "x450")
    vehicle["autopilot_params"]["MC_ROLLRATE_P"] = 0
    vehicle_path = _write(tmp_path, "zero-gain.yaml", vehicle)
    scenario = dict(_shipped("scenarios", "paper-lissajous"), vehicle=str(vehicle_path))
    path = _write(tmp_path, "behind.yaml", scenario)
    _cli_bad_input(capsys, ["sim", "--controller", "ladrc-cism", "--scenario", str(path), "--attitude-loop", "autopilot"],
                   "zero-gain.yaml", "autopilot_params.MC_ROLLRATE_P", "> 0")


@pytest.mark.parametrize("ranges, corner, wind, named", [
    ({"gps_delay_s": [0.05, 5.0]}, None, None, "'tuning.robust.ranges.gps_delay_s.1' must be <= 2"),
    (None, {"gps_delay_s": 9}, None, "'tuning.robust.corners.0.gps_delay_s' must be <= 2"),
    ({"link_latency_s": [1, 1]}, None, None, "'tuning.robust.ranges.link_latency_s.0' must be <= 0.5"),
    (None, {"link_latency_s": 0.6}, None, "'tuning.robust.corners.0.link_latency_s' must be <= 0.5"),
    ({"mass_scale": [0.0, 1.3]}, None, None, "'tuning.robust.ranges.mass_scale.0' must be > 0"),
    ({"autopilot_attitude_p": [4.0, 40.0]}, None, None, "'tuning.robust.ranges.autopilot_attitude_p.1' must be <= 30"),
    ({"start_yaw_error_rad": [-4.0, 0.5]}, None, None, "'tuning.robust.ranges.start_yaw_error_rad.0' must be >= -3.14"),
    ({"delay_error_s": [-0.02, 3.0]}, None, None, "'tuning.robust.ranges.delay_error_s.1' must be <= 2"),
    ({"gust_max_m_s": [3.0, 1.0]}, None, None, "'tuning.robust.ranges.gust_max_m_s' must be [lo, hi] with lo <= hi"),
    (None, None, [3, 1], "'environment.wind.gust_duration_s' must be [lo, hi] with lo <= hi, got [3, 1]"),
])
def test_a_robust_range_or_corner_beyond_what_the_scenario_allows_is_refused(tmp_path, ranges, corner, wind, named):
    """A draw may not fly what the scenario itself may not say (GPS delay <= 2 s, link latency
    <= 0.5 s, ...), and a range [lo, hi] must have lo <= hi."""
    data = _shipped("scenarios", "paper-lissajous")
    robust = data["tuning"]["robust"]
    if ranges:
        robust["ranges"].update(ranges)
    if corner:
        robust["corners"] = [corner]
    if wind:
        data["environment"]["wind"]["gust_duration_s"] = wind
    message = _error(load_scenario, _write(tmp_path, "ranges.yaml", data))
    assert named in message


def test_every_robust_range_has_the_bounds_of_what_it_draws():
    assert set(config.ROBUST_RANGES) == set(config.ROBUST_BOUNDS)
    assert config.ROBUST_BOUNDS["gps_delay_s"][1] == 2.0 and config.ROBUST_BOUNDS["link_latency_s"][1] == 0.5


@pytest.mark.parametrize("argv, named", [
    (["tune", "--controller", "pid", "--population", "10000000"], "--population: must be an integer within 2-1000"),
    (["sweep", "--seeds", "100000000"], "--seeds: must be an integer within 1-1000"),
    (["fly", "--scenario", "paper-lissajous", "--transit-speed-m-s", "1e6"],
     "--transit-speed-m-s: must be a number > 0 and <= 3"),
    (["sweep", "--workers", "1000000"], "--workers: must be an integer within 1-256"),
])
def test_a_batch_or_speed_beyond_its_bound_is_one_line(capsys, argv, named):
    """sweep --seeds 100000000 took 18 GB, tune --population 10000000 a MemoryError; fly
    --transit-speed-m-s 1e6 a 0.1 s take-off ramp (full thrust, 0.57 rad of pitch on the ground).
    The parser alone: nothing is flown or connected to."""
    from offboard.cli import build_parser
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(argv)
    err = capsys.readouterr().err
    assert info.value.code == 2 and len(err.strip().splitlines()) == 1 and named in err, err


@pytest.mark.parametrize("kind, good, bad", [("seeds_per_cell", ["1", "1000"], ["0", "1001", "100000000"]),
                                             ("population", ["2", "1000"], ["1", "1001", "10000000"]),
                                             ("transit_speed", ["0.1", "3"], ["0", "3.01", "1e6", "nan", "inf"])])
def test_argument_types_bound_batches_and_speeds(kind, good, bad):
    import argparse

    from offboard import arguments
    parse = getattr(arguments, kind)
    assert [parse(text) for text in good] == [float(text) if kind == "transit_speed" else int(text) for text in good]
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError, match="must be"):
            parse(text)


@pytest.mark.parametrize("key, value, named", [("center_m", [1.0e300, 0.0, 10.0], "'trajectory.center_m.0' must be <= 10000"),
                                               ("amplitude_m", [0.0, -2.0e3, 0.0], "'trajectory.amplitude_m.1' must be >= -1000")])
def test_a_trajectory_beyond_a_local_flight_is_refused(tmp_path, key, value, named):
    """A center of 1e300 m lost the position's precision: sim read an e_max of 0."""
    data = _shipped("scenarios", "paper-lissajous")
    data["trajectory"][key] = value
    assert named in _error(load_scenario, _write(tmp_path, "far.yaml", data))
