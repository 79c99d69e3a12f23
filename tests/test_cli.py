"""The `offboard` CLI as a subprocess: sim --json / --log, report, seeds, and bad input
(DESIGN.md: one clear line naming what is wrong, exit 2, never a traceback)."""
import csv
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import load_strict_json

AXES = ("x", "y", "z", "roll", "pitch", "yaw")
ANGLES = ("roll", "pitch", "yaw")
DESIGN_COLUMNS = ("t", "phase", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw",
                  "x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref", "thrust_n",
                  "x_true", "y_true", "z_true")
CSV_TOL = 1e-5  # the log prints 6 decimals


# ----------------------------------------------------------------------------- helpers

def _read_log(path):
    """(comment line, header, rows as lists of strings) of a CSV log, read independently."""
    lines = path.read_text().splitlines()
    assert lines[0].startswith("#"), "the first line is the comment naming controller and scenario"
    rows = list(csv.reader(lines[1:]))
    return lines[0], rows[0], [r for r in rows[1:] if r]


def _columns(path):
    _, header, rows = _read_log(path)
    cols = {}
    for i, name in enumerate(header):
        values = [r[i] for r in rows]
        cols[name] = values if name == "phase" else np.array([float(v) for v in values])
    return cols


def _eq46(columns, truth=False):
    """e_max / e_mse (an RMS) of eq. (46) per axis, computed here from the raw columns."""
    out = {}
    for axis in AXES:
        measured = columns[f"{axis}_true"] if truth else columns[axis]
        err = columns[f"{axis}_ref"] - measured
        if axis in ANGLES:
            err = (err + math.pi) % (2 * math.pi) - math.pi
        out[axis] = {"e_max": float(np.max(np.abs(err))), "e_mse": float(np.sqrt(np.mean(err ** 2)))}
    return out


def _assert_axes_close(a, b, tol=CSV_TOL):
    for axis in AXES:
        for key in ("e_max", "e_mse"):
            assert a[axis][key] == pytest.approx(b[axis][key], abs=tol), (axis, key)


def _one_json(proc):
    assert proc.returncode == 0, proc.stderr
    lines = [l for l in proc.stdout.splitlines() if l.strip()]
    assert len(lines) == 1, f"expected one JSON line, got {proc.stdout!r}"
    return json.loads(lines[0])


def _assert_bad_input(proc, *names):
    """exit 2, exactly one non-empty stderr line naming the problem, no traceback."""
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, proc.stderr
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].strip(), f"expected one line on stderr, got {proc.stderr!r}"
    for name in names:
        assert str(name) in lines[0], f"{name!r} not named in {lines[0]!r}"
    return lines[0]


# ----------------------------------------------------------------------------- a shared sim run

@pytest.fixture(scope="module")
def sim_run(tmp_path_factory, run_offboard):
    """`offboard sim --controller ladrc-cism --scenario paper-lissajous --json --log LOG`."""
    workdir = tmp_path_factory.mktemp("sim")
    log = workdir / "flight.csv"
    proc = run_offboard("sim", "--controller", "ladrc-cism", "--scenario", "paper-lissajous",
                        "--json", "--log", log, cwd=workdir)
    return proc, log


@pytest.fixture(scope="module")
def sim_json(sim_run):
    return _one_json(sim_run[0])


@pytest.fixture(scope="module")
def sim_log(sim_run):
    assert sim_run[0].returncode == 0, sim_run[0].stderr
    return sim_run[1]


# ----------------------------------------------------------------------------- --help

@pytest.mark.parametrize("args", [("--help",), ("sim", "--help"), ("report", "--help")])
def test_help(run_offboard, args):
    proc = run_offboard(*args)
    assert proc.returncode == 0 and "usage" in proc.stdout.lower()


# ----------------------------------------------------------------------------- sim --json

def test_sim_json_shape(sim_json, sim_log):
    assert set(sim_json) == {"logs"} and len(sim_json["logs"]) == 1
    entry = sim_json["logs"][0]
    assert {"path", "controller", "scenario", "samples", "duration_s", "axes", "position_lag"} <= set(entry)
    # offboard.lag: where the flight says how late its position was, its lag is the GPS's 0.1 s
    assert entry["position_lag"] is None or entry["position_lag"]["lag_s"] == pytest.approx(0.1, abs=0.05)
    assert entry["path"] == str(sim_log) or entry["path"].endswith(sim_log.name)
    assert entry["controller"] == "ladrc-cism"
    assert entry["scenario"] == "paper-lissajous"
    assert entry["samples"] == 1001  # 20 s at 50 Hz, both ends
    assert entry["duration_s"] == pytest.approx(20.0)
    assert set(entry["axes"]) == set(AXES)
    for axis in AXES:
        m = entry["axes"][axis]
        assert set(m) == {"e_max", "e_mse"}
        assert all(isinstance(v, float) and math.isfinite(v) for v in m.values()), (axis, m)
        assert 0.0 <= m["e_mse"] <= m["e_max"] + 1e-12, (axis, m)


def test_sim_without_log_still_prints_json(run_offboard, tmp_path):
    proc = run_offboard("sim", "--controller", "pid", "--scenario", "paper-lissajous-calm", "--json", cwd=tmp_path)
    entry = _one_json(proc)["logs"][0]
    assert entry["controller"] == "pid" and entry["samples"] == 1001
    assert list(tmp_path.iterdir()) == []  # no log written when none was asked for


def test_sim_text_output(run_offboard, tmp_path):
    proc = run_offboard("sim", "--controller", "ladrc-cism", "--scenario", "paper-lissajous-calm", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    for axis in AXES:
        assert axis in proc.stdout
    assert "e_max" in proc.stdout and "e_mse" in proc.stdout


# ----------------------------------------------------------------------------- the CSV log

def test_log_header_has_design_columns(sim_log):
    comment, header, _ = _read_log(sim_log)
    assert "controller=ladrc-cism" in comment and "scenario=paper-lissajous" in comment
    for name in DESIGN_COLUMNS:
        assert name in header, name
    assert len(header) == len(set(header)), "duplicate column names"
    # the laws' internals: LESO disturbance estimates and CISM sliding surfaces
    assert [c for c in header if "disturbance" in c], header
    assert [c for c in header if "surface" in c], header


def test_log_rows(sim_log):
    _, header, rows = _read_log(sim_log)
    assert len(rows) == 1001  # one row per 50 Hz sample over 20 s
    assert all(len(r) == len(header) for r in rows)
    cols = _columns(sim_log)
    assert set(cols["phase"]) == {"track"}
    t = cols["t"]
    assert t[0] == pytest.approx(0.0) and t[-1] == pytest.approx(20.0)
    assert np.allclose(np.diff(t), 0.02, atol=2e-6)
    for name, values in cols.items():
        if name != "phase":
            assert np.all(np.isfinite(values)), name


def test_log_reference_is_the_lissajous(sim_log):
    c = _columns(sim_log)
    t = c["t"]
    assert np.allclose(c["x_ref"], np.sin(0.5 * t), atol=CSV_TOL)
    assert np.allclose(c["y_ref"], np.sin(0.25 * t), atol=CSV_TOL)
    assert np.allclose(c["z_ref"], 9.5, atol=CSV_TOL)
    assert np.allclose(c["yaw_ref"], 0.0, atol=CSV_TOL)


def test_log_measured_is_not_truth(sim_log):
    """x, y, z are what the controller received (GPS: noisy, 0.1 s late), not the truth."""
    c = _columns(sim_log)
    for axis in ("x", "y", "z"):
        d = c[axis] - c[f"{axis}_true"]
        assert np.std(d) > 0.005, axis       # the 0.02 m noise (plus the delay) shows
        assert np.max(np.abs(d)) < 0.5, axis  # but it is the same vehicle


def test_sim_json_matches_the_log(sim_json, sim_log):
    _assert_axes_close(sim_json["logs"][0]["axes"], _eq46(_columns(sim_log)))


# ----------------------------------------------------------------------------- report

def test_report_json_equals_sim_json(run_offboard, sim_json, sim_log):
    report = _one_json(run_offboard("report", sim_log, "--json"))
    assert len(report["logs"]) == 1
    entry, sim_entry = report["logs"][0], sim_json["logs"][0]
    assert entry["samples"] == sim_entry["samples"] == 1001
    assert entry["duration_s"] == pytest.approx(sim_entry["duration_s"])
    assert entry["controller"] == "ladrc-cism" and entry["scenario"] == "paper-lissajous"
    assert entry["path"].endswith(sim_log.name)
    _assert_axes_close(entry["axes"], sim_entry["axes"])


def test_report_phase_all_equals_track_for_a_sim_log(run_offboard, sim_log):
    track = _one_json(run_offboard("report", sim_log, "--json"))["logs"][0]
    every = _one_json(run_offboard("report", sim_log, "--json", "--phase", "all"))["logs"][0]
    assert every["samples"] == track["samples"]
    _assert_axes_close(every["axes"], track["axes"], tol=1e-12)


def test_report_truth(run_offboard, sim_json, sim_log):
    truth = _one_json(run_offboard("report", sim_log, "--json", "--truth"))["logs"][0]
    measured = sim_json["logs"][0]["axes"]
    assert truth["samples"] == 1001
    _assert_axes_close(truth["axes"], _eq46(_columns(sim_log), truth=True))
    for axis in ("x", "y", "z"):
        assert abs(truth["axes"][axis]["e_mse"] - measured[axis]["e_mse"]) > 1e-4, axis
        assert abs(truth["axes"][axis]["e_max"] - measured[axis]["e_max"]) > 1e-4, axis


def test_report_window(run_offboard, sim_log):
    entry = _one_json(run_offboard("report", sim_log, "--json", "--from", 5, "--to", 10))["logs"][0]
    assert entry["samples"] == 251  # 5.00, 5.02, ..., 10.00
    assert entry["duration_s"] == pytest.approx(5.0)
    c = _columns(sim_log)
    keep = (c["t"] >= 5 - 1e-9) & (c["t"] <= 10 + 1e-9)
    window = {k: (v[keep] if k != "phase" else v) for k, v in c.items()}
    _assert_axes_close(entry["axes"], _eq46(window))


def test_report_several_logs(run_offboard, sim_log, tmp_path):
    other = tmp_path / "pid.csv"
    assert run_offboard("sim", "--controller", "pid", "--scenario", "paper-lissajous", "--log", other).returncode == 0
    report = _one_json(run_offboard("report", sim_log, other, "--json"))
    assert [e["controller"] for e in report["logs"]] == ["ladrc-cism", "pid"]
    _assert_axes_close(report["logs"][1]["axes"], _eq46(_columns(other)))


def test_report_text(run_offboard, sim_log):
    proc = run_offboard("report", sim_log)
    assert proc.returncode == 0, proc.stderr
    assert "ladrc-cism" in proc.stdout and "e_mse" in proc.stdout


# ----------------------------------------------------------------------------- seeds

def test_seed_reproducible_and_different(run_offboard, tmp_path):
    logs = {}
    for name, seed in (("a", 7), ("b", 7), ("c", 8)):
        logs[name] = tmp_path / f"{name}.csv"
        proc = run_offboard("sim", "--controller", "ladrc-cism", "--scenario", "paper-lissajous",
                            "--seed", seed, "--log", logs[name])
        assert proc.returncode == 0, proc.stderr
    a, b, c = (logs[k].read_bytes() for k in "abc")
    assert a == b, "the same seed must give the same log, byte for byte"
    # the comment line names the seed; the samples themselves must differ too
    rows_a, rows_c = a.splitlines()[2:], c.splitlines()[2:]
    assert len(rows_a) == len(rows_c) == 1001
    assert rows_a != rows_c
    ca, cc = _columns(logs["a"]), _columns(logs["c"])
    assert np.allclose(ca["x_ref"], cc["x_ref"])          # same flight plan
    assert not np.allclose(ca["x"], cc["x"], atol=1e-4)    # other GPS noise and gusts
    assert not np.allclose(ca["wind_x"], cc["wind_x"], atol=1e-4)


# ----------------------------------------------------------------------------- bad input

def _scenario_data(repo_root):
    return yaml.safe_load((repo_root / "configs" / "scenarios" / "paper-lissajous.yaml").read_text())


def _controller_data(repo_root):
    return yaml.safe_load((repo_root / "configs" / "controllers" / "ladrc-cism.yaml").read_text())


def _dump(path, data):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_bad_unknown_controller(run_offboard):
    _assert_bad_input(run_offboard("sim", "--controller", "nope", "--scenario", "paper-lissajous"), "nope")


def test_bad_unknown_scenario_name(run_offboard):
    _assert_bad_input(run_offboard("sim", "--controller", "pid", "--scenario", "nowhere"), "nowhere")


def test_bad_fly_log_path_is_refused_before_connecting(run_offboard, tmp_path):
    """A --log whose folder cannot be made (a file stands in its way): one line, exit 2, before
    any link opens (the link had opened the .tlog beside it first and died with a
    traceback). No autopilot answers on this port, so getting past the check would hang."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    proc = run_offboard("fly", "--controller", "pid", "--scenario", "paper-lissajous", "--log", blocker / "f.csv",
                        "--connect", "udpout:127.0.0.1:9", timeout_s=30)
    _assert_bad_input(proc, "--log", "a-file")


@pytest.mark.parametrize("command", [["fly", "--controller", "pid", "--scenario", "paper-lissajous"], ["check"]],
                         ids=["fly", "check"])
def test_bad_connect_port_is_one_line(run_offboard, command):
    """A port past 65535 (pymavlink's bind raised OverflowError, a traceback)."""
    _assert_bad_input(run_offboard(*command, "--connect", "udpin:127.0.0.1:99999", timeout_s=30), "99999")


@pytest.mark.parametrize("optimizer", ["afoa", "cma"])
def test_bad_population_of_one_is_one_line(run_offboard, optimizer):
    """AFOA raised ValueError from inside the tuner (a traceback, exit 1) for one candidate."""
    _assert_bad_input(run_offboard("tune", "--controller", "pid", "--optimizer", optimizer, "--population", "1",
                                   "--iterations", "1"), "--population")


def test_bad_sweep_of_attitude_steps_is_refused(run_offboard):
    """The attitude steps hold the collective at hover and the vehicle sinks: a sweep of its
    position errors would score nothing (it had run, exit 0)."""
    _assert_bad_input(run_offboard("sweep", "--controllers", "pid", "--scenario", "paper-attitude-step", "--seeds", "1"),
                      "attitude steps")


def test_bad_malformed_scenario(run_offboard, tmp_path):
    path = tmp_path / "malformed.yaml"
    path.write_text("duration_s: 20\ntrajectory: {type: lissajous, center_m: [0, 0\n")
    _assert_bad_input(run_offboard("sim", "--controller", "pid", "--scenario", path), path.name)


def test_bad_missing_key(run_offboard, repo_root, tmp_path):
    data = _scenario_data(repo_root)
    del data["duration_s"]
    path = _dump(tmp_path / "nodur.yaml", data)
    _assert_bad_input(run_offboard("sim", "--controller", "pid", "--scenario", path), path.name, "duration_s")


def test_bad_missing_controller_key(run_offboard, repo_root, tmp_path):
    data = _controller_data(repo_root)
    del data["attitude"]["roll"]["k1"]
    path = _dump(tmp_path / "nok1.yaml", data)
    _assert_bad_input(run_offboard("sim", "--controller", path, "--scenario", "paper-lissajous"),
                      path.name, "attitude.roll.k1")


def test_bad_unknown_key(run_offboard, repo_root, tmp_path):
    data = _scenario_data(repo_root)
    data["environment"]["wind"]["gusty"] = True
    path = _dump(tmp_path / "gusty.yaml", data)
    _assert_bad_input(run_offboard("sim", "--controller", "pid", "--scenario", path),
                      path.name, "environment.wind.gusty")


def test_bad_negative_bandwidth(run_offboard, repo_root, tmp_path):
    data = _controller_data(repo_root)
    data["position"]["y"]["omega_o_rad_s"] = -5
    path = _dump(tmp_path / "negative.yaml", data)
    line = _assert_bad_input(run_offboard("sim", "--controller", path, "--scenario", "paper-lissajous"),
                             path.name, "position.y.omega_o_rad_s")
    assert "> 0" in line


def test_bad_nonexistent_scenario_path(run_offboard, tmp_path):
    path = tmp_path / "absent" / "scenario.yaml"
    _assert_bad_input(run_offboard("sim", "--controller", "pid", "--scenario", path), "scenario.yaml")


def test_bad_seed(run_offboard):
    _assert_bad_input(run_offboard("sim", "--controller", "pid", "--scenario", "paper-lissajous", "--seed", "-3"),
                      "--seed")


def test_bad_empty_log(run_offboard, tmp_path):
    path = tmp_path / "empty.csv"
    path.write_text("")
    _assert_bad_input(run_offboard("report", path), path.name)


def test_bad_header_only_log(run_offboard, sim_log, tmp_path):
    path = tmp_path / "header-only.csv"
    path.write_text("\n".join(sim_log.read_text().splitlines()[:2]) + "\n")
    _assert_bad_input(run_offboard("report", path), path.name)


def test_a_log_cut_short_is_scored_to_its_last_whole_row_and_says_so(run_offboard, sim_log, tmp_path):
    """A log whose writer stopped mid-row (a full disk, a power cut): the rows before stand."""
    text = sim_log.read_text()
    cut = text.index("\n", len(text) // 2) + 40  # 40 characters into a row, in its first fields
    path = tmp_path / "truncated.csv"
    path.write_text(text[:cut])
    proc = run_offboard("report", path, "--json")
    assert proc.returncode == 0, proc.stderr
    whole_rows = text[:cut].count("\n") - 2  # less the comment line and the header
    assert _one_json(proc)["logs"][0]["samples"] == whole_rows
    assert f"skipped line {whole_rows + 3}, the last, cut short" in proc.stderr


def test_bad_log_with_a_short_row_inside(run_offboard, sim_log, tmp_path):
    lines = sim_log.read_text().splitlines(keepends=True)
    lines[len(lines) // 2] = lines[len(lines) // 2][:40] + "\n"
    path = tmp_path / "short-row.csv"
    path.write_text("".join(lines))
    line = _assert_bad_input(run_offboard("report", path), path.name)
    assert "line" in line  # which line is short


def test_bad_log_truncated_in_last_field(run_offboard, sim_log, tmp_path):
    data = sim_log.read_bytes()
    cut = data.rstrip(b"\r\n")[:-3]  # the last value loses its last 3 digits
    assert cut.count(b"\n") == data.count(b"\n") - 1
    path = tmp_path / "truncated-last-field.csv"
    path.write_bytes(cut)
    proc = run_offboard("report", path, "--json")
    assert proc.returncode == 0, proc.stderr  # the incomplete row is dropped, not scored
    assert _one_json(proc)["logs"][0]["samples"] == 1000 and "cut short" in proc.stderr


def test_bad_log_of_wrong_kind_yaml(run_offboard, repo_root):
    path = repo_root / "configs" / "scenarios" / "paper-lissajous.yaml"
    _assert_bad_input(run_offboard("report", path), path.name)


def test_bad_log_of_wrong_kind_binary(run_offboard, tmp_path):
    path = tmp_path / "flight.tlog"
    path.write_bytes(bytes([0xFD, 0x93, 0x00, 0xFF, 0xFE]) + bytes(range(256)))
    _assert_bad_input(run_offboard("report", path), path.name)


def test_bad_log_nonexistent(run_offboard, tmp_path):
    path = tmp_path / "never-written.csv"
    _assert_bad_input(run_offboard("report", path), path.name)


def test_bad_log_non_numeric(run_offboard, sim_log, tmp_path):
    lines = sim_log.read_text().splitlines()
    fields = lines[10].split(",")
    fields[3] = "abc"
    lines[10] = ",".join(fields)
    path = tmp_path / "text-in-log.csv"
    path.write_text("\n".join(lines) + "\n")
    _assert_bad_input(run_offboard("report", path), path.name)


def test_bad_report_window_empty(run_offboard, sim_log):
    _assert_bad_input(run_offboard("report", sim_log, "--from", 30), sim_log.name)


def test_bad_report_truth_without_truth_columns(run_offboard, sim_log, tmp_path):
    lines = sim_log.read_text().splitlines()
    header = lines[1].split(",")
    keep = [i for i, name in enumerate(header) if not name.endswith("_true")]
    path = tmp_path / "measured-only.csv"
    path.write_text("\n".join([lines[0]] + [",".join(l.split(",")[i] for i in keep) for l in lines[1:]]) + "\n")
    assert run_offboard("report", path, "--json").returncode == 0  # a flight log scores
    _assert_bad_input(run_offboard("report", path, "--truth"), path.name)


@pytest.mark.parametrize("content", [
    pytest.param(b"duration_s: 20\x07\n", id="control-character"),
    pytest.param(b"\x93\xff\xfe\x00duration_s: 20\n", id="not-utf8"),
])
def test_bad_scenario_bytes(run_offboard, tmp_path, content):
    path = tmp_path / "odd.yaml"
    path.write_bytes(content)
    _assert_bad_input(run_offboard("sim", "--controller", "pid", "--scenario", path), path.name)


def test_bad_unknown_subcommand(run_offboard):
    proc = run_offboard("hover")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.splitlines()) == 1


def test_report_plot_writes_the_papers_figures(run_offboard, sim_log, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "figures"
    proc = run_offboard("report", sim_log, sim_log, "--plot", out)
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in out.glob("*.png")}
    assert names == {"trajectory_3d.png", "x.png", "y.png", "z.png", "roll.png", "pitch.png", "yaw.png",
                     "tracking_error.png"}
    assert all((out / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out / n).stat().st_size > 10_000 for n in names)


@pytest.mark.parametrize("argv, words", [
    (["fly", "--controller", "pid", "--scenario", "paper-lissajous", "--setpoint", "position"],
     ["--controller pid", "not used with --setpoint position"]),
    (["fly", "--scenario", "paper-lissajous", "--setpoint", "rates"], ["--setpoint rates needs --controller"]),
    (["fly", "--scenario", "paper-lissajous"], ["--setpoint attitude needs --controller"]),
])
def test_fly_controller_is_refused_with_position_and_needed_otherwise(capsys, argv, words):
    """Refused before any link is opened: one line, exit 2."""
    from offboard.cli import main
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(w in err[0] for w in words), err


def test_sim_flies_behind_the_autopilots_attitude_loop_when_asked(run_offboard):
    """--attitude-loop autopilot: the vehicle's PX4 attitude and rate loops fly the position
    loop's attitude target (as `fly --setpoint attitude`), not CISM; a flight of its own."""
    own = run_offboard("sim", "--controller", "ladrc-cism", "--scenario", "paper-lissajous", "--json")
    behind = run_offboard("sim", "--controller", "ladrc-cism", "--scenario", "paper-lissajous", "--json",
                          "--attitude-loop", "autopilot")
    assert own.returncode == 0 and behind.returncode == 0, behind.stderr
    own_axes, behind_axes = (json.loads(p.stdout)["logs"][0]["axes"] for p in (own, behind))
    assert behind_axes["x"]["e_mse"] < 0.1 and behind_axes["roll"]["e_mse"] != own_axes["roll"]["e_mse"]
    bad = run_offboard("sim", "--controller", "ladrc-cism", "--scenario", "paper-lissajous", "--attitude-loop", "px4")
    assert bad.returncode == 2 and "--attitude-loop" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_a_reader_that_stops_early_gets_no_traceback(tmp_path):
    """`offboard sim ... | head -3`: the pipe closes under the report; exit 1, no traceback
    (Python's own advice for SIGPIPE in a CLI)."""
    import subprocess
    import sys
    from conftest import ROOT, _env
    proc = subprocess.Popen([sys.executable, "-m", "offboard.cli", "sim", "--controller", "pid", "--scenario",
                             "paper-lissajous-calm"], cwd=str(ROOT), env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        proc.stdout.close()  # as `head` exits, here before the first line (the report fits in the pipe's buffer)
        err = proc.communicate(timeout=120)[1]
    finally:
        proc.kill()
    assert proc.returncode == 1
    assert "Traceback" not in err and "BrokenPipe" not in err, err


# ----------------------------------------------------------------------------- output paths checked before the work

# a batch's first flight in a fresh install compiles its kernel (offboard.compiled: 35-70 s
# here, more on a loaded machine; numba's cache is warm after it)
FIRST_COMPILED_FLIGHT_S = 300


def _short_scenario(tmp_path):
    from conftest import scenario_file
    return scenario_file(tmp_path, "short", "duration_s: 20", "duration_s: 2")


@pytest.mark.parametrize("case", ["tlog-is-a-folder", "stats-is-a-folder", "unwritable-folder"])
def test_bad_fly_log_beside_files_are_refused_before_connecting(run_offboard, tmp_path, case):
    """fly writes PATH, PATH.tlog and PATH.stats.json: a folder in the way of either of the
    last two, or a folder nothing can be made in, is one line before the link opens (the
    .tlog's was a traceback when the link opened, the stats' one after the whole flight). The
    check truncates nothing: a log already there is left as it was."""
    log = tmp_path / "flight.csv"
    log.write_text("an earlier flight\n")
    if case == "tlog-is-a-folder":
        (tmp_path / "flight.tlog").mkdir()
        named = "flight.tlog"
    elif case == "stats-is-a-folder":
        (tmp_path / "flight.stats.json").mkdir()
        named = "flight.stats.json"
    else:
        if not Path("/proc/self").is_dir():
            pytest.skip("needs Linux's /proc, where no file can be made")
        log, named = Path("/proc/offboard-test.csv"), "/proc/offboard-test.csv"
    proc = run_offboard("fly", "--controller", "pid", "--scenario", _short_scenario(tmp_path), "--log", log,
                        "--connect", "udpout:127.0.0.1:9", timeout_s=40)
    _assert_bad_input(proc, "--log", named)
    if case != "unwritable-folder":
        assert log.read_text() == "an earlier flight\n"
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["flight.csv", named, "short.yaml"])


def test_bad_fly_log_named_as_its_own_tlog_is_refused(run_offboard, tmp_path):
    """--log x.tlog: the CSV log and the tlog beside it would be one file."""
    proc = run_offboard("fly", "--controller", "pid", "--scenario", _short_scenario(tmp_path), "--log",
                        tmp_path / "flight.tlog", "--connect", "udpout:127.0.0.1:9", timeout_s=40)
    _assert_bad_input(proc, "--log", "flight.tlog", "another suffix")
    assert not (tmp_path / "flight.tlog").exists()


def _unwritable(tmp_path, case, name):
    """(a path that cannot be written, the word the refusal names): a folder, or a file under
    a file."""
    (tmp_path / "a-file").write_text("")
    if case == "a-folder":
        (tmp_path / "a-folder").mkdir()
        return tmp_path / "a-folder", "a-folder"
    return tmp_path / "a-file" / name, "a-file"


@pytest.mark.parametrize("case", ["a-folder", "under-a-file"])
def test_bad_sim_log_path_is_refused_before_flying(run_offboard, tmp_path, case):
    log, named = _unwritable(tmp_path, case, "flight.csv")
    proc = run_offboard("sim", "--controller", "pid", "--scenario", _short_scenario(tmp_path), "--log", log)
    _assert_bad_input(proc, "--log", named)
    assert proc.stdout == ""  # refused before the flight, not after it


@pytest.mark.parametrize("as_json", [False, True], ids=["text", "json"])
def test_sim_result_is_printed_when_the_log_cannot_be_written(run_offboard, tmp_path, as_json):
    """A disk that is full (/dev/full) passes the check and fails the write: the flight's
    scores are printed all the same, then one line naming the failure, exit 1."""
    if not Path("/dev/full").exists():
        pytest.skip("needs /dev/full")
    proc = run_offboard("sim", "--controller", "pid", "--scenario", _short_scenario(tmp_path), "--log", "/dev/full",
                        *(["--json"] if as_json else []))
    assert "Traceback" not in proc.stderr and proc.returncode == 1, (proc.returncode, proc.stderr)
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "/dev/full" in err[0] and "No space left" in err[0], err
    if as_json:
        entry = load_strict_json(proc.stdout)["logs"][0]
        assert entry["path"] is None and entry["samples"] == 101 and set(entry["axes"]) == set(AXES)
    else:
        assert "e_mse" in proc.stdout and all(axis in proc.stdout for axis in AXES)
        assert "log: /dev/full" not in proc.stdout


def test_bad_sweep_out_is_refused_before_flying(run_offboard, tmp_path):
    """--out a file: one line before any cell is flown (it failed after every cell had flown);
    the sweep's banner on stderr would be a second line."""
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    proc = run_offboard("sweep", "--controllers", "pid", "--scenario", _short_scenario(tmp_path), "--gust-m-s", "0",
                        "--mass-scale", "1", "--gps-delay-s", "0.1", "--seeds", "1", "--workers", "1", "--out", blocker)
    _assert_bad_input(proc, "--out", "not-a-folder")


@pytest.mark.parametrize("case", ["a-folder", "under-a-file"])
def test_bad_tune_out_is_refused_before_tuning(run_offboard, tmp_path, case):
    out, named = _unwritable(tmp_path, case, "tuned.yaml")
    proc = run_offboard("tune", "--controller", "pid", "--population", "2", "--iterations", "1", "--workers", "1",
                        "--out", out)
    _assert_bad_input(proc, "--out", named)  # the tuner's banner: a second line


def test_tuned_gains_are_printed_when_they_cannot_be_written(run_offboard, tmp_path):
    """The final write fails after all (a full disk): the tuned controller is printed as YAML
    on stdout, which load_controller reads, one line says so, exit 1."""
    if not Path("/dev/full").exists():
        pytest.skip("needs /dev/full")
    proc = run_offboard("tune", "--controller", "pid", "--population", "2", "--iterations", "1", "--workers", "1",
                        "--out", "/dev/full", timeout_s=FIRST_COMPILED_FLIGHT_S)
    assert "Traceback" not in proc.stderr and proc.returncode == 1, (proc.returncode, proc.stderr)
    assert "/dev/full" in proc.stderr.strip().splitlines()[-1]
    text = proc.stdout[proc.stdout.index("controller: pid"):]
    path = tmp_path / "printed.yaml"
    path.write_text(text)
    from offboard.config import load_controller
    cfg = load_controller(str(path))
    assert cfg.name == "pid" and set(cfg.attitude) == {"roll", "pitch", "yaw"}


def test_bad_report_plot_to_a_file_is_one_line(run_offboard, sim_log, tmp_path):
    """--plot PATH where PATH is a file (FileExistsError from mkdir, a traceback): the scores
    are printed, then one line, exit 2."""
    pytest.importorskip("matplotlib")
    blocker = tmp_path / "figures"
    blocker.write_text("")
    proc = run_offboard("report", sim_log, "--plot", blocker)
    _assert_bad_input(proc, "--plot", "figures")
    assert "e_mse" in proc.stdout


def test_sweep_labels_tell_alike_stems_apart(run_offboard, repo_root, tmp_path):
    """Two controller YAMLs named alike in different folders: their rows and heatmaps carry the
    folder too (a/ladrc-cism, b/ladrc-cism), not one label for both and one heatmap over the
    other; a name alone keeps its label; the same file twice is refused."""
    for folder, source in (("a", "ladrc-cism.yaml"), ("b", "nominal/ladrc-cism.yaml")):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "ladrc-cism.yaml").write_text((repo_root / "configs" / "controllers" / source).read_text())
    out = tmp_path / "sweep"
    proc = run_offboard("sweep", "--controllers", "a/ladrc-cism.yaml", "b/ladrc-cism.yaml", "pid",
                        "--scenario", _short_scenario(tmp_path), "--gust-m-s", "0", "--mass-scale", "1",
                        "--gps-delay-s", "0.1", "--seeds", "1", "--workers", "1", "--out", out, cwd=tmp_path,
                        timeout_s=FIRST_COMPILED_FLIGHT_S)
    assert proc.returncode == 0, proc.stderr
    with open(out / "sweep.csv", newline="") as f:
        labels = [row["controller"] for row in csv.DictReader(f)]
    assert labels == ["a/ladrc-cism", "b/ladrc-cism", "pid"]
    assert "a/ladrc-cism " in proc.stdout and "b/ladrc-cism " in proc.stdout
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        pass
    else:
        assert {p.name for p in out.glob("sweep-*.png")} == {"sweep-a_ladrc-cism.png", "sweep-b_ladrc-cism.png",
                                                             "sweep-pid.png"}
    _assert_bad_input(run_offboard("sweep", "--controllers", "pid", "pid", "--out", tmp_path / "twice"),
                      "--controllers", "pid", "twice")


def test_sim_json_of_a_diverged_flight_is_json(monkeypatch, capsys, tmp_path):
    """A flight whose state went non-finite: --json printed bare NaN, which no JSON reader
    takes; now null, the finite numbers as they were, and exit 1 (diverged)."""
    import offboard.sim
    from offboard.cli import main
    flown = offboard.sim.simulate

    def diverging(*args, **kwargs):
        result = flown(*args, **kwargs)
        for name in ("x", "x_true"):
            result.columns[name] = result.columns[name].copy()
            result.columns[name][50:] = math.nan
        return result

    monkeypatch.setattr(offboard.sim, "simulate", diverging)
    assert main(["sim", "--controller", "pid", "--scenario", str(_short_scenario(tmp_path)), "--json"]) == 1
    out = capsys.readouterr()
    entry = load_strict_json(out.out)["logs"][0]
    assert entry["axes"]["x"] == {"e_max": None, "e_mse": None}
    assert isinstance(entry["axes"]["y"]["e_mse"], float) and math.isfinite(entry["axes"]["y"]["e_mse"])
    assert "diverged" in out.err


@pytest.mark.parametrize("argv", [["sim", "--log", ""], ["fly", "--log", " "]])
def test_bad_empty_log_path(run_offboard, argv):
    """--log '' had meant no log, silently."""
    _assert_bad_input(run_offboard(*argv), "--log")


@pytest.mark.parametrize("command", [["report"], ["sim", "--scenario", "paper-lissajous", "--controller"]])
def test_bad_device_or_pipe_is_refused_unread(run_offboard, tmp_path, command):
    """--controller /dev/zero read on until the memory ran out; a FIFO given to report waited
    for a writer for ever."""
    if not hasattr(os, "mkfifo"):
        pytest.skip("needs os.mkfifo")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    _assert_bad_input(run_offboard(*command, fifo, timeout_s=30), "pipe", "not a regular file")
    if Path("/dev/zero").exists():
        _assert_bad_input(run_offboard(*command, "/dev/zero", timeout_s=30), "/dev/zero", "not a regular file")


def test_a_log_with_a_byte_order_mark_reads(run_offboard, sim_log, tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + sim_log.read_bytes())
    proc = run_offboard("report", path, "--json")
    assert proc.returncode == 0, proc.stderr
    assert _one_json(proc)["logs"][0]["samples"] == 1001


def test_bad_check_of_position_with_a_controller(run_offboard):
    """fly refuses the pair; check took it and ignored the controller."""
    _assert_bad_input(run_offboard("check", "--setpoint", "position", "--controller", "pid",
                                   "--connect", "udpout:127.0.0.1:9"), "--controller", "position")
