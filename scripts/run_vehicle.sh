#!/usr/bin/env bash
# Run the vehicle-side nodes against a vehicle's drivers (no simulator) until Ctrl-C.
#
#   ROS_DOMAIN_ID=N scripts/run_vehicle.sh [CONTROLLER] [--clock wall|drivers]
#       [--sensor-qos best_effort|reliable] [--scenario FILE] [--params FILE] [--bag DIR]
#       [--ready-timeout S]
#
# ROS_DOMAIN_ID must be the drivers' domain. ROS_AUTOMATIC_DISCOVERY_RANGE is LOCALHOST unless
# set (drivers on another computer: SUBNET). The estimator, trajectory, observer, controller,
# allocator and recorder each run as a process; the supervisor (python -m uwv_bringup.vehicle)
# says when the loop is connected or what is missing, stops everything when a node fails,
# and on Ctrl-C stops the loop before the recorder and checks the bag. See docs/vehicle.md.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec python -m uwv_bringup.vehicle "$@"
