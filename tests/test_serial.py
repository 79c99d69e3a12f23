"""`offboard fly` and `offboard check` over a serial line at 921600 baud: sitl-plant on one
end of a pseudo-terminal pair (socat), the companion on the other.

A pty has no baud rate, so the emulator paces what it sends as a UART would, at baud/10
bytes per second of its own clock (at --speed 4, 4 x 92160 B/s of wall time: the byte
budget scales with the speed, as every other rate does); the companion's output is not
paced, but check counts it against the same capacity.

The check is made for --setpoint rates (ATTITUDE at 250 Hz in, a setpoint at 250 Hz out,
the heaviest load a current PX4 sees) and must find that it fits. The flight uses the
default attitude interface: over the pty every byte also passes through socat, a third
process to be scheduled, and on this loaded 2-core machine rates flights over it met
stalls of 30-100 ms of wall time in two runs of three (the companion's CISM loop does not
tolerate that; over UDP the same flight is clean), where the attitude interface's 50 Hz
position loop does. A smoke flight, tests/test_fly.py's full mission (the paper's
trajectory 3 m up, 5 s of it): it flies the trajectory (e_max under 1 m); how well the
mission tracks is checked in one process (tests/test_fly_inprocess.py), not under the pty's
scheduling.
"""
import shutil
import subprocess
import sys
import time

import pytest

from conftest import ROOT, _env, stop_process
from test_fly import FLOWN_M, SMOKE_TRACK_S, finish, smoke_scenario, track_metrics

pytestmark = pytest.mark.slow  # a MAVLink mission over a pty pair: three processes

SPEED = "4"  # emulator time runs four times as fast as the wall: about 6 s for the mission
BAUD = 921600
PHASES = ["takeoff", "settle", "track", "return", "land"]


@pytest.fixture
def pty_pair(tmp_path):
    """Two linked pseudo-terminals (autopilot end, companion end); socat stopped at teardown."""
    if shutil.which("socat") is None:
        subprocess.run(["bash", str(ROOT / "tools" / "ensure-socat.sh")], timeout=300, check=False)
    if shutil.which("socat") is None:
        pytest.skip("socat is not installed and could not be installed (needs root and apt-get): "
                    "no pseudo-terminal pair for the serial test")
    ap, cc = tmp_path / "autopilot-tty", tmp_path / "companion-tty"
    proc = subprocess.Popen(["socat", f"pty,raw,echo=0,link={ap}", f"pty,raw,echo=0,link={cc}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 5.0
        while not (ap.exists() and cc.exists()):
            if time.monotonic() > deadline or proc.poll() is not None:
                pytest.fail("socat made no pty pair within 5 s")
            time.sleep(0.05)
        yield str(ap), str(cc)
    finally:
        stop_process(proc)


@pytest.fixture
def emulator_on(pty_pair):
    ap, cc = pty_pair
    proc = subprocess.Popen([sys.executable, "-m", "sitl_plant.cli", "--mavlink", f"{ap},{BAUD}", "--speed", SPEED],
                            cwd=str(ROOT), env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        yield cc
    finally:
        stop_process(proc)


def offboard(*args):
    return subprocess.Popen([sys.executable, "-m", "offboard.cli", *map(str, args)], cwd=str(ROOT), env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_check_then_the_paper_mission_over_a_921600_baud_line(emulator_on, tmp_path):
    connect = f"{emulator_on},{BAUD}"
    code, out, err = finish(offboard("check", "--connect", connect, "--setpoint", "rates"), timeout_s=60)
    assert code == 0, out + err
    line = next(r for r in out.splitlines() if " serial line " in r)
    assert line.startswith("GO") and "921600 baud = 92.2 kB/s" in line, line

    log = tmp_path / "serial.csv"
    code, out, err = finish(offboard("fly", "--controller", "ladrc-cism", "--scenario",
                                     smoke_scenario(tmp_path, SMOKE_TRACK_S), "--connect", connect, "--log", log))
    assert code == 0, out + err
    m, phases = track_metrics(log)
    assert [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p] == PHASES
    for axis in "xyz":
        assert m[axis]["e_max"] < FLOWN_M, (axis, m[axis])
