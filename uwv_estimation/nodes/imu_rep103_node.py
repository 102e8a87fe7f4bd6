"""``uwv-imu-rep103``: a REP 103 IMU driver's readings as the estimator's ``/uwv/sensors/imu``.

    uwv-imu-rep103 --ros-args [--params-file params/sensors.yaml --params-file MINE.yaml] [-p input:=/imu/data]

Most ROS IMU drivers, and MAVROS (``/mavros/imu/data``), publish ``sensor_msgs/Imu`` in REP 103's
axes: body forward-left-up, world east-north-up. The estimator takes forward-starboard-down and
north-east-down, and stops at a reading of another frame (docs/vehicle.md). This node, started
beside the drivers, takes each reading of ``input`` (default ``/imu/data``; best effort, so it
hears reliable and best-effort drivers alike), converts its orientation, rates, specific force
and covariances (``uwv_estimation.rep103``: two rotations by pi, exact), and publishes it on
``/uwv/sensors/imu`` in frame ``sensors.imu.frame_id`` with the driver's own stamp (its sample
time: the estimator's delay and rate checks see the driver's timing, plus this hop). The output
is reliable with a bounded history (a slow reader never holds it back), which the estimator's
reader matches with either ``--sensor-qos``.

It converts only what is REP 103: a reading whose frame names FRD or NED axes already
(``sensors.imu.frame_id`` itself, or a name ending in ``_frd`` or ``_ned``) would be turned
wrong, so the node stops at the first (exit 2) and says to give that driver to the estimator
directly. The IMU's axes must be the vehicle's (a mount rotated against the body needs the
driver's or tf's own rotation first). Bad parameters are one line, exit 2; SIGINT or SIGTERM
end it with exit 0 and the count of readings converted. ``scripts/run_vehicle.sh --imu-rep103
TOPIC`` runs it as a process of the run (its log, heartbeat and exit code with the nodes').
"""

from __future__ import annotations

from uwv_dynamics.errors import ConfigError
from uwv_estimation.rep103 import already_frd, reading_to_frd
from uwv_wire import cdr  # itself, not uwv_wire.codec: its bytes are checked against rclpy's (test_conversions)
from uwv_wire.cdr import MessageError

NODE_NAME = 'uwv_imu_rep103'
OUTPUT = '/uwv/sensors/imu'
DEFAULT_INPUT = '/imu/data'
OUTPUT_DEPTH = 100  # the bounded history of the output's reliable writer (graph.bounded_qos)


def convert(raw: bytes, frame_id: str, topic: str) -> tuple[str, bytes]:
    """A serialised REP 103 ``sensor_msgs/Imu`` -> (its frame, the FRD/NED reading serialised in
    ``frame_id`` with the same stamp). MessageError for bytes that are no Imu."""
    ns, frame, values = cdr.imu_all(raw, topic)
    return frame, cdr.write_imu_all(ns, reading_to_frd(values), frame_id)


def main(args=None) -> None:
    from uwv_ros import standalone

    standalone.run(NODE_NAME, _body, args)


def _body(frame) -> int:
    from rclpy.parameter import Parameter
    from rclpy.task import Future
    from rclpy.validate_topic_name import validate_topic_name
    from sensor_msgs.msg import Imu

    from uwv_estimation.specs import SensorSpecs
    from uwv_ros import graph
    from uwv_ros.params import declare, declare_groups

    node = frame.node(NODE_NAME)
    doc = declare_groups(node, ('sensors',))
    frame_id = SensorSpecs.from_mapping(doc.get('sensors', {})).imu.frame_id
    source = declare(node, 'input', Parameter.Type.STRING, 'the REP 103 IMU topic to convert', default=DEFAULT_INPUT)
    try:
        validate_topic_name(source)
    except Exception as exc:  # noqa: BLE001 - rclpy's InvalidTopicNameException, one line
        why = str(exc).strip().splitlines()[0].rstrip(':')  # rclpy's message, without its caret drawing
        raise ConfigError(f'input: {source!r} is not a topic name ({why})') from None
    if node.resolve_topic_name(source) == OUTPUT:
        raise ConfigError(f'input: {source!r} is the output topic itself')
    pub = node.create_publisher(Imu, OUTPUT, graph.bounded_qos(OUTPUT_DEPTH))
    count = [0]
    bad = [0]
    failed: list[str] = []
    end = Future()  # done at the first reading it must refuse

    def on_imu(raw: bytes) -> None:
        frame.pulse()
        if failed:
            return
        try:
            frame_name, out = convert(raw, frame_id, source)
        except MessageError as exc:  # not passed on: the estimator would reject it too
            bad[0] += 1
            if bad[0] == 1 or bad[0] % 100 == 0:
                node.get_logger().warning(f'dropped: {exc} ({bad[0]} so far)')
            return
        if already_frd(frame_name, frame_id):
            failed.append(f'{source}: a reading in frame {frame_name!r}, which names FRD/NED axes '
                          f'already (sensors.imu.frame_id {frame_id!r}, or a _frd/_ned name): converting it would '
                          'turn it wrong; give that driver to the estimator directly, without this bridge')
            end.set_result(None)
            return
        pub.publish(out)
        count[0] += 1
        if count[0] == 1:
            node.get_logger().info(f'converting {source} (frame {frame_name!r}, REP 103: FLU body, '
                                   f'ENU world) to {OUTPUT} (frame {frame_id!r}: FRD body, NED world)')

    # raw, on the events executor: the bytes converted as they are, no message objects. At
    # 100 Hz here 4.7 % of a core, against 12.5 % with rclpy's messages and spin_once
    node.create_subscription(Imu, source, on_imu, graph.SENSOR_QOS, raw=True)
    node.get_logger().info(f'waiting for REP 103 readings on {source}')
    while frame.running and not failed:
        frame.spin(end, 0.1)  # (returns for a signal's handler)
    if failed:
        raise ConfigError(failed[0])
    node.get_logger().info(f'stopped by signal {frame.stop[0]}: {count[0]} readings converted')
    return 0


if __name__ == '__main__':
    main()
