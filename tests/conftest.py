"""Shared fixtures: the repository root and a runner for the `offboard` CLI as a subprocess."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # direct imports of offboard work from any working directory
    sys.path.insert(0, str(ROOT))

CLI_TIMEOUT_S = 60


def scenario_file(tmp_path, name, old, new, base="paper-lissajous"):
    """A copy of a shipped scenario with one piece of its text replaced, as tmp_path/NAME.yaml."""
    text = (ROOT / "configs" / "scenarios" / f"{base}.yaml").read_text()
    assert old in text
    path = tmp_path / f"{name}.yaml"
    path.write_text(text.replace(old, new))
    return path


def load_strict_json(text):
    """json.loads that refuses NaN and Infinity (Python's own reader takes them; JSON does not)."""
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def _env():
    env = dict(os.environ)
    env.pop("OFFBOARD_CONFIGS", None)  # the shipped configs/, whatever the caller's shell says
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


@pytest.fixture(scope="session")
def repo_root():
    return ROOT


@pytest.fixture(scope="session")
def run_offboard():
    """run_offboard(*args, cwd=None, timeout_s=None) -> CompletedProcess of `python -m
    offboard.cli ARGS` (text); a run past timeout_s (default CLI_TIMEOUT_S) fails the test."""

    def run(*args, cwd=None, timeout_s=None):
        timeout_s = timeout_s or CLI_TIMEOUT_S
        try:
            return subprocess.run([sys.executable, "-m", "offboard.cli", *map(str, args)],
                                  cwd=str(cwd or ROOT), env=_env(), capture_output=True, text=True,
                                  timeout=timeout_s)
        except subprocess.TimeoutExpired:
            pytest.fail(f"offboard {' '.join(map(str, args))}: still running after {timeout_s:g} s")

    return run


# ----------------------------------------------------------------------------- sitl-plant

from sitl_plant import launch  # noqa: E402


class SitlProcess:
    """A running `sitl-plant` listening on 127.0.0.1 at a port of its own choosing (it binds
    port 0 and prints the port; sitl_plant.launch reads it), so no other process can take
    the port between choosing and binding. Clients connect to it and send first (a
    heartbeat); it answers every client it has heard from."""

    def __init__(self, args):
        self.proc, self.port = launch.start(args, cwd=str(ROOT), env=_env())
        self.url = f"udpout:127.0.0.1:{self.port}"          # for pymavlink clients and `offboard --connect`
        self.mavsdk_url = f"udpout://127.0.0.1:{self.port}"  # for MAVSDK

    def stop(self, timeout_s=5.0):
        return stop_process(self.proc, timeout_s)


def stop_process(proc, timeout_s=5.0):
    """SIGTERM, bounded wait, then SIGKILL; returns (returncode, stdout, stderr)."""
    if proc.poll() is None:
        proc.terminate()
        try:
            out, err = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate(timeout=timeout_s)
    else:
        out, err = proc.communicate(timeout=timeout_s)
    return proc.returncode, out, err


@pytest.fixture
def sitl():
    """sitl(*args) starts `sitl-plant --mavlink udpin:127.0.0.1:0 ARGS` and returns its
    SitlProcess once it listens; every process started is stopped at teardown. A test that
    uses it starts a MAVLink process: it is marked `slow` (pytest_collection_modifyitems)."""
    started = []

    def start(*args):
        p = SitlProcess(args)
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop()


@pytest.hookimpl(tryfirst=True)  # before -m selects by marker
def pytest_collection_modifyitems(config, items):
    """The tiers: every test that starts sitl-plant through the `sitl` fixture is `slow`
    (other slow tests are marked where they are written); a `px4` test is skipped, saying
    why, without PX4_SITL_DIR (a PX4 SITL build)."""
    px4_dir = os.environ.get("PX4_SITL_DIR")
    for item in items:
        if "sitl" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)
        # with pytest-xdist (tools/run-tests.sh: -n auto --dist loadgroup) the process-heavy
        # tests run one after another on one worker, as they were written to (their waits
        # are emulator time on a core of their own), the rest file by file beside them
        heavy = item.get_closest_marker("slow") is not None or item.get_closest_marker("px4") is not None
        item.add_marker(pytest.mark.xdist_group("processes" if heavy else item.path.stem))
        if item.get_closest_marker("px4") is not None and not (px4_dir and Path(px4_dir).is_dir()):
            why = f"PX4_SITL_DIR={px4_dir} is not a folder" if px4_dir else "PX4_SITL_DIR is not set"
            item.add_marker(pytest.mark.skip(reason=f"{why}: the test needs a PX4 SITL build"))
