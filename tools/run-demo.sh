#!/usr/bin/env bash
# The main job: set up, fly the paper's Lissajous flight with ladrc-cism, report.
set -e
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
mkdir -p runs
offboard sim --controller ladrc-cism --scenario paper-lissajous --log runs/paper-lissajous-ladrc-cism.csv
