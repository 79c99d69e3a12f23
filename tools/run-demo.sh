#!/usr/bin/env bash
# The main job: set up; start sitl-plant (the emulated X450 and its PX4) in the background;
# fly the paper's Lissajous with ladrc-cism over MAVLink; stop the emulator; report, side by
# side with the same flight in one process (offboard sim, its attitude target flown by the
# autopilot's attitude loop, as in fly --setpoint attitude).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh" plot
mkdir -p runs
SPEED="${SPEED:-4}"   # the emulator's clock runs this many times faster than real time
sitl-plant --scenario paper-lissajous --speed "$SPEED" > runs/sitl-plant.out 2>&1 &
SITL_PID=$!
trap 'kill "$SITL_PID" 2>/dev/null || true; wait "$SITL_PID" 2>/dev/null || true' EXIT
status=0
offboard fly --controller ladrc-cism --scenario paper-lissajous --setpoint attitude \
    --log runs/fly-paper-lissajous-ladrc-cism.csv || status=$?
kill "$SITL_PID" 2>/dev/null || true
wait "$SITL_PID" 2>/dev/null || true
trap - EXIT
offboard sim --controller ladrc-cism --scenario paper-lissajous --attitude-loop autopilot --log runs/sim-paper-lissajous-ladrc-cism.csv > /dev/null
echo
echo "Report (eq. 46, tracking phase), MAVLink flight | the same flight in one process:"
offboard report runs/fly-paper-lissajous-ladrc-cism.csv runs/sim-paper-lissajous-ladrc-cism.csv --plot runs/figures
exit "$status"
