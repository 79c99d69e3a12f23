"""`offboard sweep`: the grid, its table and heatmaps, and a cell that must break."""
import csv

import pytest

from offboard.config import load_scenario
from offboard.sweep import cell_scenario


def test_cell_scenario_changes_only_what_the_cell_names():
    base = load_scenario("paper-lissajous")
    cell = cell_scenario(base, 7.0, 1.3, 0.2)
    assert cell.wind.gust_max_m_s == 7.0
    assert cell.wind.turbulence_intensity_m_s == pytest.approx(base.wind.turbulence_intensity_m_s * 2.0)
    assert cell.plant.mass_kg == pytest.approx(1.3 * base.vehicle.mass_kg)
    assert cell.vehicle == base.vehicle  # the controller's model is unchanged
    assert cell.gps.delay_s == 0.2 and cell.gps.noise_std_m == base.gps.noise_std_m
    assert cell.trajectory == base.trajectory and cell.wind.seed == base.wind.seed


def test_sweep_finds_where_a_controller_breaks(run_offboard, tmp_path):
    # the same calm flight with a 0.1 s and a 1.5 s GPS delay: the second cannot be flown
    r = run_offboard("sweep", "--controllers", "pid", "--scenario", "paper-lissajous-calm", "--gust-m-s", "0",
                     "--mass-scale", "1", "--gps-delay-s", "0.1", "1.5", "--seeds", "2", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(row["gps_delay_s"], row["broken"]) for row in rows] == [("0.1", "False"), ("1.5", "True")]
    assert float(rows[0]["e_mse_xyz_m"]) < 0.2 and rows[0]["seeds"] == "2"
    assert "broke" in r.stdout and (tmp_path / "sweep-pid.png").stat().st_size > 10_000


def test_sweep_refuses_bad_input(run_offboard, tmp_path):
    r = run_offboard("sweep", "--mass-scale", "-1", "--out", tmp_path)
    assert r.returncode == 2 and "--mass-scale" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_cell_tells_the_companion_its_gps_delay_only_where_it_flies_on_the_raw_gps():
    """An estimate (EKF2's output) fuses the late GPS at its time and is predicted to now:
    the companion has nothing to predict, whatever the GPS's delay."""
    raw = cell_scenario(load_scenario("paper-lissajous"), 3.5, 1.0, 0.25)
    assert raw.estimator.position_delay_s == 0.25
    fused = cell_scenario(load_scenario("px4-sih-lissajous"), 3.5, 1.0, 0.25)
    assert fused.gps.delay_s == 0.25 and fused.estimator.position_delay_s == 0.0


def test_sweep_flies_its_cells_behind_the_autopilots_attitude_loop_when_asked(run_offboard, tmp_path):
    """--attitude-loop autopilot: every cell's attitude target is flown by the vehicle's PX4
    attitude loop (as `fly --setpoint attitude`), another flight than the controller's own."""
    cells = ("--controllers", "ladrc-cism", "--scenario", "paper-lissajous-calm", "--gust-m-s", "0",
             "--mass-scale", "1", "--gps-delay-s", "0.1", "--seeds", "1", "--workers", "1")
    rows = {}
    for loop in ("controller", "autopilot"):
        r = run_offboard("sweep", *cells, "--attitude-loop", loop, "--out", tmp_path / loop)
        assert r.returncode == 0, r.stderr
        with open(tmp_path / loop / "sweep.csv") as f:
            rows[loop] = list(csv.DictReader(f))[0]
    assert rows["autopilot"]["broken"] == "False" and float(rows["autopilot"]["e_mse_xyz_m"]) < 0.2
    assert rows["autopilot"]["e_mse_xyz_m"] != rows["controller"]["e_mse_xyz_m"]
