#!/usr/bin/env bash
# A running node's parameters, read and set (ros2 param, without the ROS CLI):
#
#   scripts/param.sh [--run BAG] list|get|set|load NODE ...
#
# --run BAG reaches the run_scenario.sh run that records BAG (its domain and DDS partition);
# without it, the nodes on ROS_DOMAIN_ID (run_vehicle.sh's). ROS_AUTOMATIC_DISCOVERY_RANGE is
# LOCALHOST unless set. Exit 0: done; 1: the node refused the change (its reason said); 2: a
# bad argument or no such node. See docs/vehicle.md ("Gains while the loop runs").
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec python -m uwv_bringup.param "$@"
