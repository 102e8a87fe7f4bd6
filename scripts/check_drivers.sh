#!/usr/bin/env bash
# Check a vehicle's drivers before any loop runs: listens to /uwv/sensors/imu and
# /uwv/sensors/depth, sends nothing, and reports rates, delays, QoS, the IMU's frame and its
# rates against its orientation, and the depth, against params/sensors.yaml (and --params).
#
#   ROS_DOMAIN_ID=N scripts/check_drivers.sh [--duration S] [--params FILE ...] [--clock wall|drivers]
#
# ROS_DOMAIN_ID must be the drivers' domain. ROS_AUTOMATIC_DISCOVERY_RANGE is LOCALHOST unless
# set (drivers on another computer: SUBNET). Exit 0: every check passed; 1: one failed; 2: a bad
# argument. See docs/vehicle.md.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec python -m uwv_bringup.check_drivers "$@"
