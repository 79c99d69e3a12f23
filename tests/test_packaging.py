"""The distribution as a user gets it: the wheel, built from a copy of the source tree and
installed into a fresh venv, run from a folder outside the repository.

The venv has the wheel alone (--no-deps); its dependencies (numpy, pymavlink, ...) come
from this interpreter's site-packages through a .pth of plain paths, which Python appends to
sys.path without running the .pth files found there, so this interpreter's editable install
of the project (an import hook run from a .pth) is not active in it: `offboard` and
`sitl_plant` can only come from the wheel (checked). The wheel is built with
--no-build-isolation (setuptools and wheel are in the test extras), so no index is needed.
"""
import json
import os
import shutil
import signal
import site
import socket
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from conftest import ROOT, stop_process

pytestmark = pytest.mark.slow

BUILD_TIMEOUT_S = 180
RUN_TIMEOUT_S = 60
# what is not part of the source a clone has (build outputs, venvs, logs)
NOT_SOURCE = shutil.ignore_patterns(".git", ".venv", "venv", "build", "dist", "*.egg-info", "__pycache__",
                                    ".pytest_cache", "runs", "*.csv", "*.tlog", "*.ulg", "*.whl")


def _run(cmd, timeout_s=RUN_TIMEOUT_S, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout_s, **kw)


def _dependency_paths():
    """This interpreter's site-packages, where the project's dependencies are installed."""
    paths = list(site.getsitepackages()) + [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    if site.ENABLE_USER_SITE:
        paths.append(site.getusersitepackages())
    return list(dict.fromkeys(p for p in paths if Path(p).is_dir()))


class Installed:
    """A venv with the wheel installed, and how to run its commands from `cwd` (outside the
    repository), with no PYTHONPATH and no OFFBOARD_CONFIGS unless given."""

    def __init__(self, venv, cwd):
        self.venv, self.cwd = venv, cwd
        self.bin = venv / "bin"
        self.python = self.bin / "python"

    def env(self, **extra):
        env = {k: v for k, v in os.environ.items()
               if k not in ("PYTHONPATH", "PYTHONHOME", "OFFBOARD_CONFIGS", "VIRTUAL_ENV")}
        env["PATH"] = str(self.bin) + os.pathsep + env.get("PATH", "")
        env.update(extra)
        return env

    def run(self, *args, timeout_s=RUN_TIMEOUT_S, **env):
        return _run([self.bin / args[0], *args[1:]], timeout_s=timeout_s, cwd=self.cwd, env=self.env(**env))

    def popen(self, *args):
        return subprocess.Popen([str(self.bin / args[0]), *map(str, args[1:])], cwd=self.cwd, env=self.env(),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("packaging")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=NOT_SOURCE)  # build outputs land in the copy, not in the repository
    r = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
              "--disable-pip-version-check", "-w", tmp / "dist", src], timeout_s=BUILD_TIMEOUT_S)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    wheels = list((tmp / "dist").glob("*.whl"))
    assert len(wheels) == 1, wheels

    venv = tmp / "venv"
    r = _run([sys.executable, "-m", "venv", venv])
    assert r.returncode == 0, r.stderr
    python = venv / "bin" / "python"
    r = _run([python, "-m", "pip", "install", "--no-deps", "--no-index", "--disable-pip-version-check",
              wheels[0]], timeout_s=BUILD_TIMEOUT_S)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    purelib = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip()
    (Path(purelib) / "_test_dependencies.pth").write_text("\n".join(_dependency_paths()) + "\n")

    cwd = tmp / "elsewhere"
    cwd.mkdir()
    return Installed(venv, cwd)


def test_the_wheel_alone_is_what_runs(installed):
    r = _run([installed.python, "-c", "import offboard, sitl_plant, offboard.config as c; "
              "print(offboard.__file__); print(sitl_plant.__file__); print(c.CONFIG_ROOT)"],
             cwd=installed.cwd, env=installed.env())
    assert r.returncode == 0, r.stderr
    for line in r.stdout.split():
        path = Path(line).resolve()
        assert installed.venv.resolve() in path.parents, f"{path} is not the wheel's (venv {installed.venv})"
        assert ROOT not in path.parents, path
    config_root = Path(r.stdout.split()[2])
    assert config_root.name == "configs" and config_root.parent.name == "offboard"
    shipped = sorted(p.relative_to(ROOT / "configs") for p in (ROOT / "configs").rglob("*.yaml"))
    packaged = sorted(p.relative_to(config_root) for p in config_root.rglob("*.yaml"))
    assert packaged == shipped  # every shipped config travels, and nothing else


def test_offboard_sim_finds_the_shipped_configs(installed):
    r = installed.run("offboard", "sim", "--controller", "ladrc-cism", "--scenario", "paper-lissajous", "--json")
    assert r.returncode == 0, r.stderr
    entry = json.loads(r.stdout)["logs"][0]
    assert entry["controller"] == "ladrc-cism" and entry["scenario"] == "paper-lissajous"
    assert entry["samples"] == 1001 and entry["axes"]["x"]["e_mse"] < 0.1


def test_sitl_plant_help_and_a_short_run(installed):
    r = installed.run("sitl-plant", "--help")
    assert r.returncode == 0 and "--mavlink" in r.stdout, r.stderr
    # the test's socket is bound first (port 0: the kernel's choice), then handed to sitl-plant
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(20.0)
        port = sock.getsockname()[1]
        proc = installed.popen("sitl-plant", "--scenario", "paper-lissajous", "--speed", "2",
                               "--mavlink", f"udpout:127.0.0.1:{port}")
        try:
            try:
                data = sock.recv(2048)
            except socket.timeout:
                pytest.fail(f"nothing from sitl-plant within 20 s: {stop_process(proc)}")
            assert data[0] == 0xFD, data  # MAVLink 2
            proc.send_signal(signal.SIGTERM)
            code, out, err = stop_process(proc, timeout_s=10.0)
        finally:
            if proc.poll() is None:
                stop_process(proc)
    assert code == 0, err
    assert "stopped" in out and "Traceback" not in err, out + err


def test_offboard_configs_overrides_the_folder(installed, tmp_path):
    mine = tmp_path / "my-configs"
    packaged = Path(_run([installed.python, "-c", "import offboard.config as c; print(c.CONFIG_ROOT)"],
                         cwd=installed.cwd, env=installed.env()).stdout.strip())
    shutil.copytree(packaged, mine)
    text = (mine / "scenarios" / "paper-lissajous.yaml").read_text()
    assert "duration_s: 20" in text
    (mine / "scenarios" / "my-short-flight.yaml").write_text(text.replace("duration_s: 20", "duration_s: 2"))

    r = installed.run("offboard", "sim", "--controller", "pid", "--scenario", "my-short-flight", "--json",
                      OFFBOARD_CONFIGS=str(mine))
    assert r.returncode == 0, r.stderr
    entry = json.loads(r.stdout)["logs"][0]
    assert entry["scenario"] == "my-short-flight" and entry["duration_s"] == pytest.approx(2.0)
    # without the variable, the shipped folder: no such scenario there
    r = installed.run("offboard", "sim", "--controller", "pid", "--scenario", "my-short-flight")
    assert r.returncode == 2 and "unknown scenario 'my-short-flight'" in r.stderr, r.stderr
    # and an override without the shipped names is the folder used, not a fallback
    r = installed.run("offboard", "sim", "--controller", "pid", "--scenario", "paper-lissajous",
                      OFFBOARD_CONFIGS=str(tmp_path / "empty"))
    assert r.returncode == 2 and "empty" in r.stderr, r.stderr
