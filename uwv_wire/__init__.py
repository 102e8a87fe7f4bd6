"""The wire format of the uwv topics: CDR readers and writers for the hot message types.

ROS-free (plain struct and numpy), so that both the nodes (through ``uwv_ros``) and the
offline analysis of bags use the same code without either importing the other.
"""
