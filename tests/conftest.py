"""Shared fixtures: the repository root and a runner for the `offboard` CLI as a subprocess."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # direct imports of offboard work from any working directory
    sys.path.insert(0, str(ROOT))

CLI_TIMEOUT_S = 60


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
    """run_offboard(*args, cwd=None) -> CompletedProcess of `python -m offboard.cli ARGS` (text)."""

    def run(*args, cwd=None):
        return subprocess.run([sys.executable, "-m", "offboard.cli", *map(str, args)],
                              cwd=str(cwd or ROOT), env=_env(), capture_output=True, text=True,
                              timeout=CLI_TIMEOUT_S)

    return run
