#!/usr/bin/env bash
# Create .venv (or reuse it) and install this project with the given extras into it.
# Usage: source tools/setup.sh [extras]   e.g. "test"
set -e
cd "$(dirname "${BASH_SOURCE[0]}")/.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv 2>/dev/null || { rm -rf .venv; python3 -m pip install --user -q virtualenv && python3 -m virtualenv -q .venv; }
fi
extras="${1:-}"
spec="."
[ -n "$extras" ] && spec=".[$extras]"
.venv/bin/python -m pip install -q --disable-pip-version-check -e "$spec"
export PATH="$PWD/.venv/bin:$PATH"
