#!/usr/bin/env bash
# The main job: run one scenario end to end and print its metrics.
#   scripts/run_scenario.sh [SCENARIO] [CONTROLLER] [--duration S] [--seed N]
# Defaults: nominal anlpd. Creates .venv on first use.
#
# Until the ROS 2 node set lands (issue 3), this runs the closed loop in process
# (uwv-batch); the node set will replace it with the six processes over DDS and a bag.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$UWV_ROOT"
scenario="${1:-nominal}"; shift || true
controller="${1:-anlpd}"; shift || true
exec uwv-batch "$scenario" "$controller" "$@"
