#!/usr/bin/env bash
# Run the paper's 12 cases (3 scenarios x 4 controllers) through the ROS 2 pipeline into
# bags/, one progress line per case.
#
#   scripts/run_paper.sh [--out DIR] [--seed N] [--duration S] [--no-composed] [--jobs N]
#                        [--observer O] [--fail-fast]
#
# Each case is a full run of the run supervisor (what scripts/run_scenario.sh runs), lockstep,
# on a ROS domain and DDS partition of its own; the cases are forked from one warmed-up process
# (uwv_bringup/paper.py). By default each case runs composed (run_scenario.sh --composed) and
# as many run at once as there are cores; --no-composed gives every node its own process, as on
# a vehicle; --jobs N runs N cases at once. Lockstep bags are bit-identical in every mode.
# Ctrl-C stops every running case (exit 130); --fail-fast ends at the first failed case (exit 1).
# Creates .venv on first use.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$UWV_ROOT"
exec python -m uwv_bringup.paper "$@"
