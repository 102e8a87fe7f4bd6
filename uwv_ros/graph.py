"""The node graph of docs/design.md section 3: topic names, types, who publishes and who listens."""

from __future__ import annotations

import os

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

NS = '/uwv'

# Node names (all in namespace /uwv).
SIM, ESTIMATOR, TRAJECTORY, OBSERVER, CONTROLLER, ALLOCATOR, RECORDER = (
    'uwv_sim', 'uwv_estimator', 'uwv_trajectory', 'uwv_observer', 'uwv_controller', 'uwv_allocator', 'uwv_recorder'
)
NODES = (SIM, ESTIMATOR, TRAJECTORY, OBSERVER, CONTROLLER, ALLOCATOR, RECORDER)
LOOP = (ESTIMATOR, TRAJECTORY, OBSERVER, CONTROLLER, ALLOCATOR)  # the control loop: what a vehicle runs
# The readers of /clock: the nodes whose code reads it (the estimator and the trajectory for
# the step, the recorder to record it). Every node runs on sim time, but the others' clocks
# follow what they know already (uwv_ros.node._share_clock); UWV_SHARED_CLOCK=0 gives every
# node but the simulator rclpy's own reader, and the start barrier then waits for those too.
CLOCK_READERS = ((ESTIMATOR, TRAJECTORY, RECORDER) if os.environ.get('UWV_SHARED_CLOCK', '1') != '0'
                 else (ESTIMATOR, TRAJECTORY, OBSERVER, CONTROLLER, ALLOCATOR, RECORDER))

# topic -> (ROS type name, publisher node, subscriber nodes)
TOPICS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    '/clock': ('rosgraph_msgs/msg/Clock', SIM, CLOCK_READERS),
    '/uwv/sensors/depth': ('sensor_msgs/msg/FluidPressure', SIM, (ESTIMATOR, RECORDER)),
    '/uwv/sensors/imu': ('sensor_msgs/msg/Imu', SIM, (ESTIMATOR, RECORDER)),
    # (on the wall clock the trajectory reads it too, only once the loop is connected: see
    # uwv_sim.nodes.trajectory_node; the start barrier and the early counts use these three)
    '/uwv/odom': ('nav_msgs/msg/Odometry', ESTIMATOR, (OBSERVER, CONTROLLER, RECORDER)),
    '/uwv/ground_truth/odom': ('nav_msgs/msg/Odometry', SIM, (RECORDER,)),
    '/uwv/thrusters/state': ('sensor_msgs/msg/JointState', SIM, (RECORDER,)),
    '/uwv/ground_truth/disturbance': ('geometry_msgs/msg/WrenchStamped', SIM, (RECORDER,)),
    '/uwv/reference': ('trajectory_msgs/msg/MultiDOFJointTrajectory', TRAJECTORY, (CONTROLLER, RECORDER)),
    '/uwv/disturbance_estimate': ('geometry_msgs/msg/WrenchStamped', OBSERVER, (CONTROLLER, RECORDER)),
    '/uwv/observer/gains': ('std_msgs/msg/Float64MultiArray', OBSERVER, (RECORDER,)),
    '/uwv/wrench_cmd': ('geometry_msgs/msg/WrenchStamped', CONTROLLER, (ALLOCATOR, RECORDER)),
    '/uwv/thrusters/cmd': ('sensor_msgs/msg/JointState', ALLOCATOR, (SIM, RECORDER)),
    '/uwv/wrench_allocated': ('geometry_msgs/msg/WrenchStamped', ALLOCATOR, (OBSERVER, RECORDER)),
    # Added topics (docs/design.md allows them): the controller's earth-fixed output (for INT),
    # and run control.
    '/uwv/controller/tau_eta': ('geometry_msgs/msg/WrenchStamped', CONTROLLER, (RECORDER,)),
    '/uwv/sim/status': ('std_msgs/msg/String', SIM,
                        (ESTIMATOR, TRAJECTORY, OBSERVER, CONTROLLER, ALLOCATOR, RECORDER)),
}
# On a vehicle, beside the graph (run_vehicle.sh --pwm): uwv-thruster-pwm's pulse widths [us] of
# /uwv/thrusters/cmd for the ESCs, recorded with the recorder's record_pwm:=true. Not in TOPICS:
# no simulated run has it, and no node of the loop waits for it.
PWM_TOPIC, PWM_TYPE = '/uwv/thrusters/pwm', 'std_msgs/msg/UInt16MultiArray'
# rclpy's own topic of parameter changes: the recorder keeps the changes made while a run goes
# (uwv_ros.live: the controller's gains), not the declarations every node's start publishes.
PARAMETER_EVENTS_TOPIC, PARAMETER_EVENTS_TYPE = '/parameter_events', 'rcl_interfaces/msg/ParameterEvent'
READY_TOPIC = '/uwv/ready'  # std_msgs/String, each node's name once its endpoints are matched
# Under a supervisor every message on READY_TOPIC ends with the run's mark, ' @<host>:<pid>' (the
# supervisor's computer and PID, given to its nodes in RUN_ENV); a node takes only its own run's
# messages (and unmarked ones, from a node started by hand), so two loops on one domain never
# take each other's nodes for their own, and a supervisor sees another run by its mark.
RUN_ENV = 'UWV_RUN'


def run_mark(token: str) -> str:
    """The suffix of a run's messages on READY_TOPIC ('' for none)."""
    return f' @{token}' if token else ''


def split_run(data: str) -> tuple[str, str]:
    """(a READY_TOPIC message without its run mark, the run's token or '')."""
    body, sep, token = data.rpartition(' @')
    if sep and token and ' ' not in token:
        return body, token
    return data, ''
# std_msgs/String: an operator's go for a trajectory started with start:=trigger (not a graph
# topic: no node waits for its publisher at start)
START_TOPIC = '/uwv/start'
START_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)

# Reliable and KEEP_ALL: a sample stays in the writer until every reader has it, so a
# recorder that falls behind (it runs at low CPU priority) slows the publishers instead of
# losing data, as a KEEP_LAST history would once it is more than its depth behind. (A deep
# KEEP_LAST history also makes every publish slower in Fast DDS: ~8 us at 100, ~30 us at 2000.)
DATA_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL, depth=100, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Latched: a late joiner still gets the last value.
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=20, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# What a vehicle's sensor drivers often publish with (rclpy's qos_profile_sensor_data: best
# effort). A reliable reader does not match a best-effort writer, so the estimator takes this
# profile with ``sensor_qos:=best_effort``; it matches reliable writers as well.
SENSOR_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


def bounded_qos(depth: int) -> QoSProfile:
    """A data writer that never waits for its readers (the nodes' ``writer_depth:=N``): reliable,
    KEEP_LAST ``depth``. A reader more than ``depth`` samples behind (a recorder that hangs)
    loses the oldest instead of holding the writer back; on a vehicle control must not wait
    for a recorder."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def qos_for(topic: str, writer_depth: int = 0) -> QoSProfile:
    """The QoS of a graph topic; ``writer_depth`` > 0: a data publisher's bounded history
    (:func:`bounded_qos`). History is not a request/offer policy, so every reader still matches."""
    if topic in ('/uwv/sim/status', READY_TOPIC):
        return LATCHED_QOS
    return bounded_qos(writer_depth) if writer_depth > 0 else DATA_QOS


def msg_class(type_name: str):
    """'nav_msgs/msg/Odometry' -> the Python class."""
    import importlib

    pkg, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def subscribers_of(topic: str, with_recorder: bool = True) -> tuple[str, ...]:
    subs = TOPICS[topic][2]
    return subs if with_recorder else tuple(s for s in subs if s != RECORDER)
