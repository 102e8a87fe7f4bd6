"""Offline analysis of recorded runs: bag reading, metrics, the paper table, figures, ``uwv-analyze``.

ROS-free: it reads rosbag2/MCAP folders with its own MCAP reader and :mod:`uwv_wire.cdr`.
"""
