#!/usr/bin/env bash
# Run the paper's 12 cases (3 scenarios x 4 controllers) through the ROS 2 pipeline into
# bags/, one progress line per case.
#
#   scripts/run_paper.sh [--out DIR] [--seed N] [--duration S] [--composed] [--jobs N]
#
# Each case is a full run of the run supervisor (what scripts/run_scenario.sh runs), lockstep,
# on a ROS domain and DDS partition of its own; the cases are forked from one warmed-up process
# (uwv_bringup/paper.py). --composed runs each case's six loop nodes in one process; --jobs N
# runs N cases at once (default 1). Lockstep runs give the same numbers either way. Ctrl-C
# stops every running case (exit 130). Creates .venv on first use.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$UWV_ROOT"
exec python -m uwv_bringup.paper "$@"
