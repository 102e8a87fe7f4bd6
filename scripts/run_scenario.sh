#!/usr/bin/env bash
# Run one scenario through the six ROS 2 nodes, record it, print its metrics.
#
#   scripts/run_scenario.sh [SCENARIO] [CONTROLLER] [--duration S] [--seed N] [--realtime]
#                           [--bag DIR] [--timeout S] [--command-timeout S] [--params FILE]
#
# SCENARIO: nominal (default) | parametric | load_drop | path/to/scenario.yaml
# CONTROLLER: anlpd (default) | nlpd | abs | bs | a plugin (module:Class, or an entry-point name)
# The bag goes to bags/<scenario>_<controller>_<UTC time>/ (or --bag DIR); node logs beside it
# in <bag>.logs/. Each node is its own process; DDS stays on this host
# (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST), on a ROS_DOMAIN_ID reserved for the run unless
# one is set, in a DDS partition of its own. The supervisor (python -m uwv_bringup.launch)
# checks every argument first, stops everything when a node fails, and fails the run when
# the bag is short. Creates .venv on first use.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
# (no cd: relative SCENARIO and --bag paths are the caller's)
exec python -m uwv_bringup.launch "$@"
