#!/usr/bin/env bash
# Set up and run the whole test suite (what CI runs).
set -e
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh" test
bash tools/ensure-socat.sh || echo "run-tests: socat unavailable: the serial test will skip" >&2
# both cores (pytest-xdist): the process-heavy tests in turn on one worker, the rest beside
# them (tests/conftest.py); add -n 0 to run in one process
python -m pytest -q -n auto --dist loadgroup "$@"
