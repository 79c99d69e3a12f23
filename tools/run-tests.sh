#!/usr/bin/env bash
# Set up and run the whole test suite (what CI runs).
set -e
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh" test
python -m pytest -q "$@"
