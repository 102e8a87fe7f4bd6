"""``scripts/check_drivers.sh``: the drivers' sensor topics checked before any loop runs.

    ROS_DOMAIN_ID=N scripts/check_drivers.sh [--duration S] [--params FILE ...] [--clock wall|drivers] [--pwm]

The estimator stops a run at readings it would misread (docs/vehicle.md), but by then the loop
has run and the thrusters have had commands. This command runs no node of the loop and sends
nothing: it listens to ``/uwv/sensors/imu`` and ``/uwv/sensors/depth`` for ``--duration``
seconds (10; Ctrl-C ends it sooner) with the same checks the estimator makes, judged against
the same params files (``params/sensors.yaml`` and ``--params``), and reports for each sensor:

- the publishers and their QoS (best effort needs ``run_vehicle.sh --sensor-qos best_effort``);
- the rate (``uwv_estimation.timing.RateCheck``) and the delay from sample to arrival
  (``DelayCheck``), against ``sensors.*.rate`` and ``sensors.*.delay``;
- IMU: the frame of every reading against ``sensors.imu.frame_id``, the attitude now, and the
  rates against the orientation over every turn of 20 deg (``uwv_estimation.imu_check``):
  turn the vehicle by hand, clockwise seen from above, and the heading must grow; and the
  gyro's bias about the heading, turning or still (``GyroBias``: more than 0.1 deg/s fails);
  a roll or pitch beyond ``estimator.tilt_limit`` (an IMU mounted rotated, unsaid). With
  ``sensors.imu.mount_rpy`` the readings are turned into the body's axes first, as the
  estimator turns them;
- depth: readings more than 1 m above the surface (hPa, gauge) rejected, the depth now and
  its noise (lower the vehicle: the depth must grow; over three times the stated
  ``sensors.depth.noise_std`` fails, measured from second differences), with ``sensors.depth.position`` the
  body origin's depth beside the port's, and the pressure now: at the surface, the
  ``sensors.depth.atmospheric_pressure`` to give.

And the other end of the loop: what takes ``/uwv/thrusters/cmd`` (or with ``--pwm``
``/uwv/thrusters/pwm``, the pulse widths of ``run_vehicle.sh --pwm``), the thrusters' driver:
nothing, or a reader of another message type, is a problem (the loop would not connect), and
a driver of the other one is named with the option it needs.

A problem is said as it is found and again in the report. Exit 0 when every check passed,
1 when one failed (or a sensor was not heard), 2 for a bad argument or params file.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import statistics
import sys
import time
from pathlib import Path

from .launch import BASE_FILES, PARAMS, UsageError, check_params_files
from .vehicle import drivers_domain, kind_of, ready_for_rclpy

PROG = 'check_drivers'
TOPICS = {'imu': '/uwv/sensors/imu', 'depth': '/uwv/sensors/depth'}
NS = 1_000_000_000


def _say(msg: str) -> None:
    print(f'{PROG}: {msg}', file=sys.stderr, flush=True)


def parse_args(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog='check_drivers.sh', description=__doc__.split('\n\n')[1])
    ap.add_argument('--duration', type=float, default=10.0, help='seconds to listen (default 10)')
    ap.add_argument('--params', action='append', default=[], type=Path,
                    help='a ROS 2 params file over params/sensors.yaml (the one run_vehicle.sh gets)')
    ap.add_argument('--clock', choices=('wall', 'drivers'), default='wall',
                    help="the time of the readings' stamps: this computer's (wall) or the drivers' /clock")
    ap.add_argument('--pwm', action='store_true',
                    help="the thrusters' driver takes pulse widths (/uwv/thrusters/pwm, run_vehicle.sh --pwm), "
                         'not forces (/uwv/thrusters/cmd)')
    opts = ap.parse_args(argv)
    if not (math.isfinite(opts.duration) and opts.duration > 0):
        raise UsageError(f'--duration: expected seconds > 0, got {opts.duration:g}')
    return opts


class SensorReport:
    """What was heard of one sensor, and its problems (each said once, as it is found)."""

    def __init__(self, name: str, checks) -> None:
        self.name, self.topic = name, TOPICS[name]
        self.rate, self.delay = checks  # uwv_estimation.timing.sensor_checks
        self.count = 0
        self.problems: dict[str, list] = {}  # kind -> [the first text, how many times]
        self.last = None  # the newest reading, parsed

    def problem(self, text: str, live: bool = True) -> None:
        """Said the first time while listening (``live``: the report's PROBLEM lines say the
        rest); the same problem again (other numbers) is counted."""
        seen = self.problems.setdefault(kind_of(text), [text, 0])
        seen[1] += 1
        if seen[1] == 1 and live:
            _say(f'{self.topic}: {text}')

    def timing(self, stamp_ns: int, now_ns: int) -> None:
        self.count += 1
        if now_ns and (note := self.delay.add(stamp_ns, now_ns)) is not None:  # (0: no /clock yet)
            _say(f'{self.topic}: {note}')
        if (judged := self.rate.add(stamp_ns)) is not None:
            level, text = judged
            if level == 'error':
                self.problem(text)
            else:
                _say(f'{self.topic}: {text}')


def _qos_line(node, topic: str) -> tuple[str, int, bool]:
    """('2 publishers: a (best effort), b (reliable)', how many, whether any is best effort)."""
    from rclpy.qos import ReliabilityPolicy

    infos = node.get_publishers_info_by_topic(topic)
    parts, best_effort = [], False
    for info in infos:
        be = info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        best_effort |= be
        parts.append(f'{info.node_namespace.rstrip("/")}/{info.node_name} ({"best effort" if be else "reliable"})')
    n = len(infos)
    return f'{n} publisher{"s" if n != 1 else ""}' + (': ' + ', '.join(parts) if parts else ''), n, best_effort


def _same_type_elsewhere(names_and_types, types: dict[str, str]) -> dict[str, list[str]]:
    """For each sensor, the other topics of its message type (``types``) on the domain (a
    driver that publishes under its own name, or in REP 103's axes)."""
    return {name: sorted(t for t, kinds in names_and_types if types[name] in kinds and t != TOPICS[name])
            for name in TOPICS}


def _elsewhere_hint(name: str, kind: str, topics: list[str]) -> str:
    """What to do with a sensor's readings (of message type ``kind``) published on another topic."""
    if not topics:
        return ''
    on = f'; {kind} is published on {", ".join(topics)}'
    if name == 'imu':
        return (f'{on}: a REP 103 driver\'s readings (FLU body, ENU world) go through uwv-imu-rep103 --ros-args -p '
                f'input:={topics[0]}; FRD/NED ones must come on {TOPICS[name]} (docs/vehicle.md)')
    return f'{on}: the estimator reads {TOPICS[name]} (remap the driver\'s topic to it; docs/vehicle.md)'


# what the loop's output goes to: topic -> (its type, who publishes it, run_vehicle's option for it)
OUTPUTS = {'/uwv/thrusters/cmd': ('sensor_msgs/msg/JointState', 'the allocator', 'without --pwm'),
           '/uwv/thrusters/pwm': ('std_msgs/msg/UInt16MultiArray', 'uwv-thruster-pwm', 'with --pwm')}


def thrusters_driver(readers: dict[str, list[tuple[str, str]]], pwm: bool, domain: str) -> tuple[str, list[str]]:
    """The line of what takes the loop's output, and its problems. ``readers``: for each topic
    of OUTPUTS, its readers as (node, type)."""
    topic = '/uwv/thrusters/pwm' if pwm else '/uwv/thrusters/cmd'
    kind, source, _ = OUTPUTS[topic]
    ours = readers.get(topic, [])
    n = len(ours)
    line = (f'{topic}: {n} reader{"s" if n != 1 else ""}' + (': ' + ', '.join(f'{who} ({t})' for who, t in ours)
                                                              if ours else '') + " (the thrusters' driver)")
    problems = [f'{who} takes {topic} as {t}; {source} publishes {kind}, which it will not hear'
                for who, t in ours if t != kind]
    if not any(t == kind for _who, t in ours):
        other = '/uwv/thrusters/cmd' if pwm else '/uwv/thrusters/pwm'
        theirs = [who for who, t in readers.get(other, []) if t == OUTPUTS[other][0]]
        hint = (f'; {", ".join(theirs)} takes {other}: run_vehicle.sh {OUTPUTS[other][2]} (and this check '
                f'{OUTPUTS[other][2]})' if theirs else '')
        problems.append(f'nothing takes {topic} ({kind}): the thrusters\' driver (running, on ROS_DOMAIN_ID='
                        f'{domain}?); the loop does not connect without it{hint}')
    return line, problems


def check(opts: argparse.Namespace) -> int:
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from uwv_dynamics.errors import ConfigError
    from uwv_dynamics.paramfile import load_params_file, merge
    from uwv_estimation.estimator import EstimatorGains, quaternion_to_euler
    from uwv_estimation.imu_check import GyroBias, ImuRateCheck, tilt_problem
    from uwv_estimation.mounting import DepthPort, ImuMount
    from uwv_estimation.specs import SensorSpecs
    from uwv_estimation.timing import sensor_checks
    from uwv_ros import graph
    from uwv_wire.cdr import MessageError, header_frame_id
    from uwv_wire.codec import wire as cdr

    try:
        doc: dict = {}
        for path in [*(PARAMS / n for n in BASE_FILES), *opts.params]:
            doc = merge(doc, load_params_file(path))
        sensors = SensorSpecs.from_mapping(doc.get('sensors', {}))
        gains = EstimatorGains.from_mapping(doc.get('estimator', {}))
        tilt_limit, gate = gains.tilt_limit, gains.depth_gate
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    period = float(doc.get('scenario', {}).get('control_period', 0.01))
    reports = {name: SensorReport(name, checks) for name, checks in sensor_checks(sensors, period).items()}
    imu_check = ImuRateCheck()
    gyro_bias = GyroBias()
    mount = ImuMount(sensors.imu.mount_rpy)  # the checks are of the body's axes, as the estimator's
    port = DepthPort(sensors.depth.position)
    disagree = [0]  # the windows the ratio check found out of its band
    ratios: list[float] = []
    frames: dict[str, int] = {}
    depths: list[tuple[int, float]] = []
    rejected = [0]

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('uwv_check_drivers', parameter_overrides=[
        Parameter('use_sim_time', Parameter.Type.BOOL, opts.clock == 'drivers')])

    def now_ns() -> int:
        return node.get_clock().now().nanoseconds if opts.clock == 'drivers' else time.time_ns()

    def on_imu(raw: bytes) -> None:
        r = reports['imu']
        try:
            frame = header_frame_id(raw, TOPICS['imu'])
            ns, q, w = cdr.imu(raw, TOPICS['imu'])
        except MessageError as exc:
            r.problem(f'a reading that cannot be used: {exc}')
            return
        r.timing(ns, now_ns())
        frames[frame] = frames.get(frame, 0) + 1
        if frame != sensors.imu.frame_id:
            r.problem(f'readings in frame {frame!r}, expected {sensors.imu.frame_id!r} (sensors.imu.frame_id): '
                      'the estimator stops at the first (a REP 103 driver: through uwv-imu-rep103; docs/vehicle.md)')
        if not mount.identity:
            q, w = mount.to_body(q, w)
        att = quaternion_to_euler(q)
        r.last = (att, (float(w[0]), float(w[1]), float(w[2])))
        if (why := tilt_problem(att[0], att[1], tilt_limit)) is not None:
            r.problem(why)
        judged = imu_check.judged
        why = imu_check.add(ns, *att, *r.last[1])
        gyro_bias.add(ns, *att, *r.last[1])
        if imu_check.judged > judged:
            ratios.append(imu_check.ratio)
        if why is not None:
            disagree[0] += 1
            r.problem(why)

    def on_depth(raw: bytes) -> None:
        r = reports['depth']
        try:
            ns, p = cdr.fluid_pressure(raw, TOPICS['depth'])
        except MessageError as exc:
            r.problem(f'a reading that cannot be used: {exc}')
            return
        r.timing(ns, now_ns())
        if (why := sensors.depth.implausible(p)) is not None:
            rejected[0] += 1
            r.problem(f'readings the estimator rejects: {why}')
            return
        depths.append((ns, sensors.depth.depth(p)))
        r.last = p

    # best effort: matched by reliable and best-effort writers alike
    types = {name: graph.TOPICS[topic][0] for name, topic in TOPICS.items()}  # sensor_msgs/msg/Imu, FluidPressure
    node.create_subscription(graph.msg_class(types['imu']), TOPICS['imu'], on_imu, graph.SENSOR_QOS, raw=True)
    node.create_subscription(graph.msg_class(types['depth']), TOPICS['depth'], on_depth,
                             graph.SENSOR_QOS, raw=True)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: stop.append(s))
    _say(f'listening to {TOPICS["imu"]} and {TOPICS["depth"]} for {opts.duration:g} s (ROS_DOMAIN_ID='
         f'{os.environ["ROS_DOMAIN_ID"]}, {os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "")}, clock {opts.clock}); '
         'nothing is sent. Turn the vehicle by hand (20 deg or more within 5 s) to check the gyro against the '
         'orientation')
    end = time.monotonic() + opts.duration
    qos = {}
    try:
        while time.monotonic() < end and not stop:
            rclpy.spin_once(node, timeout_sec=0.05)
            for name, topic in TOPICS.items():
                if name not in qos and node.count_publishers(topic):
                    time.sleep(0.2)  # (the rest of a driver's publishers, discovered together)
                    qos[name] = _qos_line(node, topic)
        for name, topic in TOPICS.items():  # the publishers at the end (a later one too), or as first seen
            if node.count_publishers(topic) or name not in qos:
                qos[name] = _qos_line(node, topic)
        elsewhere = _same_type_elsewhere(node.get_topic_names_and_types(), types)
        readers = {topic: [(f'{i.node_namespace.rstrip("/")}/{i.node_name}', i.topic_type)
                           for i in node.get_subscriptions_info_by_topic(topic)] for topic in OUTPUTS}
    finally:
        node.destroy_node()
        rclpy.try_shutdown()

    # the report
    failed = False
    for name, r in reports.items():
        pubs, publishers, best_effort = qos[name]
        head = f'{r.topic}: {pubs}'
        if best_effort:
            head += '; for a best-effort publisher, run_vehicle.sh --sensor-qos best_effort'
        if not r.count:
            r.problem('no reading heard' + ('' if publishers else
                      f' and no publisher (the drivers running, on ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}?)'
                      + _elsewhere_hint(name, types[name], elsewhere[name])), live=False)
        _say(head)
        if r.count:
            rate = (f'{r.rate.measured:.4g} Hz' if r.rate.measured is not None else 'too few readings for the rate')
            age = (f'{r.delay.measured * 1e3:.3g} ms after their sample time' if r.delay.measured is not None
                   else 'too few readings for the delay')
            _say(f'  {r.count} readings, {rate} (sensors.{name}.rate {getattr(sensors, name).rate:g} Hz), {age} '
                 f'(sensors.{name}.delay {getattr(sensors, name).delay:g} s)')
        if name == 'imu' and r.last is not None:
            (phi, theta, psi), _rates = r.last
            body = '' if mount.identity else (
                ' of the body, the IMU mounted at roll {:+.1f}, pitch {:+.1f}, yaw {:+.1f} deg (sensors.imu.mount_rpy)'
                .format(*(math.degrees(a) for a in mount.rpy)))
            _say(f'  frames: {", ".join(f"{f!r} x{n}" for f, n in frames.items())}; now roll {math.degrees(phi):+.1f}, '
                 f'pitch {math.degrees(theta):+.1f}, heading {math.degrees(psi):+.1f} deg{body} (NED: the heading '
                 'grows turning to starboard)')
            if ratios:
                _say(f'  rates against the orientation: {len(ratios)} turn(s) of 20 deg judged, ratios '
                     f'{min(ratios):.3f} to {max(ratios):.3f} (1 expected, 0.5-2 taken)')
            else:
                _say('  rates against the orientation: not judged (no turn of 20 deg within 5 s)')
            _gyro_bias_report(r, gyro_bias, disagree[0])
        if name == 'depth' and depths:
            last = [d for ns, d in depths if ns >= depths[-1][0] - NS]
            spread = statistics.pstdev(last) if len(last) > 1 else 0.0
            more = f'; {rejected[0]} rejected' if rejected[0] else ''
            _say(f'  depth now {statistics.fmean(last):+.4f} m, noise {spread * 1e3:.2f} mm over the last second '
                 f'(sensors.depth.noise_std {sensors.depth.noise_std * 1e3:g} mm){more}')
            if not port.at_origin:  # what the estimator makes of it: the origin's depth, with the attitude
                phi, theta = reports['imu'].last[0][:2] if reports['imu'].last is not None else (0.0, 0.0)
                level = '' if reports['imu'].last is not None else ', taken level (no IMU reading)'
                _say(f'  that is the pressure port\'s, at {", ".join(f"{v:+g}" for v in port.r)} m from the body '
                     f'origin (sensors.depth.position): the origin at '
                     f'{statistics.fmean(last) - port.below_origin(phi, theta):+.4f} m{level}')
            _noise_check(r, [d for _ns, d in depths], sensors.depth, gate)
            # the weather moves the surface pressure by up to 4 kPa (0.4 m): the reading to put in
            # the params when the sensor is at the surface now (docs/vehicle.md)
            surface = sensors.depth.pressure(statistics.fmean(last))
            _say(f'  pressure now {surface:.0f} Pa: with the sensor at the surface, that is the '
                 f'sensors.depth.atmospheric_pressure to give (--params; now {sensors.depth.atmospheric_pressure:.0f} '
                 'Pa)')
        if publishers > 1:
            r.problem(f'{publishers} publishers: the estimator would take the readings of each as one sensor\'s',
                      live=False)
        for text, times in r.problems.values():
            _say(f'  PROBLEM: {text}' + (f' ({times} times)' if times > 1 else ''))
        failed |= bool(r.problems)
    line, problems = thrusters_driver(readers, opts.pwm, os.environ['ROS_DOMAIN_ID'])
    _say(line)
    for text in problems:
        _say(f'  PROBLEM: {text}')
    failed |= bool(problems)
    _say('FAILED: see the problems above' if failed else 'every check passed')
    return 1 if failed else 0


NOISE_RATIO = 3.0  # the readings' noise over the stated one (with the quantisation) that fails
NOISE_FLOOR = 5e-5  # [m] below this a noise is not judged (0.05 mm: half of a 1 Pa step)


def reading_noise(depths: list[float]) -> float | None:
    """The white noise of depth readings [m], from their second differences d = z[i+1] - 2 z[i]
    + z[i-1] (of variance 6 sigma^2 for white noise): the root mean square of those within five
    robust standard deviations (median |d| / 0.6745) of zero, over sqrt 6. A motion at a steady
    speed (the vehicle lowered by hand) cancels out of them, and a glitch is left out; None for
    fewer than 20 readings. Its spread over 190 readings of white noise is 7 % (one standard
    deviation; the median |d| alone gave 10 %)."""
    if len(depths) < 20:
        return None
    second = [c - 2.0 * b + a for a, b, c in zip(depths, depths[1:], depths[2:])]
    scale = statistics.median(abs(d) for d in second) / 0.6745
    kept = [d for d in second if abs(d) <= 5.0 * scale] if scale > 0.0 else second
    return math.sqrt(sum(d * d for d in kept) / len(kept) / 6.0)


def _noise_check(r: SensorReport, depths: list[float], spec, gate: float) -> None:
    """A PROBLEM when the readings' noise is over NOISE_RATIO times what ``sensors.depth`` states
    (noise_std and the quantisation of its resolution): the estimator would trust each reading
    too much, and its gate leave good ones out."""
    measured = reading_noise(depths)
    stated = math.sqrt(spec.reading_variance)
    if measured is None or measured <= max(NOISE_RATIO * stated, NOISE_FLOOR):
        return
    r.problem(f'sensors.depth.noise_std: {spec.noise_std * 1e3:g} mm stated, the readings\' noise is '
              f'{measured * 1e3:.2f} mm (from their second differences, {len(depths)} readings): state the '
              f'sensor\'s own (a Bar30: 0.002 m), or the estimator trusts each reading {(measured / stated) ** 2:.0f} '
              f'times too much and its depth gate ({gate:g} sigma) may leave good readings out', live=False)


def _gyro_bias_report(r: SensorReport, gyro_bias, disagree: int) -> None:
    """The line of the gyro's bias about the heading, and a problem beyond ``GyroBias.LIMIT`` by
    more than twice its standard error (not when the rates and the orientation disagree: the
    ratio's problem says more then)."""
    est = gyro_bias.estimate()
    limit = math.degrees(gyro_bias.LIMIT)
    if est is None:
        _say(f'  gyro bias about the heading: not measured (fewer than {gyro_bias.MIN_SPAN_S:g} s of readings)')
        return
    b, se, span = (math.degrees(est[0]), math.degrees(est[1]), est[2])
    _say(f'  gyro bias about the heading: {b:+.3f} deg/s (standard error {se:.3f}) over {span:.1f} s of readings: '
         f'the rates\' integral against the orientation ({limit:g} deg/s taken)')
    if not disagree and (why := gyro_bias.problem()) is not None:
        r.problem(why, live=False)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        opts = parse_args(argv)
        check_params_files([*(PARAMS / n for n in BASE_FILES), *opts.params])
        drivers_domain(os.environ)
        ready_for_rclpy()
        return check(opts)
    except UsageError as exc:
        _say(str(exc))
        return 2


if __name__ == '__main__':
    sys.exit(main())
