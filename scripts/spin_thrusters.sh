#!/usr/bin/env bash
# Spin each thruster in turn at a small force (5 N for 1 s by default), each with a line saying
# what the vehicle should do if the params are right: a check of thrusters.names, positions and
# directions (and with --pwm esc.positive_force) before the first loop. The vehicle held or
# tethered in the water. It publishes /uwv/thrusters/cmd itself, under the vehicle's loop lock.
#
#   ROS_DOMAIN_ID=N scripts/spin_thrusters.sh [--thrust N] [--seconds S] [--pause S] [--only H1,V2]
#                                             [--params FILE ...] [--pwm] [--ready-timeout S] [--yes]
#
# ROS_DOMAIN_ID must be the drivers' domain. ROS_AUTOMATIC_DISCOVERY_RANGE is LOCALHOST unless
# set. Exit 0: every thruster had its turn; 1: nothing took the commands (or the bridge died);
# 130: Ctrl-C (every thruster at zero first); 2: a bad argument. See docs/vehicle.md.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec python -m uwv_bringup.spin_thrusters "$@"
