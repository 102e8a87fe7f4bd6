"""Bring-up of a simulated run: the supervisor behind ``scripts/run_scenario.sh``.

It starts the six node processes, keeps the run isolated (a ROS domain reserved with a lock
file, a DDS partition of its own), watches every process, checks that the bag is complete,
and prints the metrics. It imports no rclpy: it only starts and watches processes.
"""
