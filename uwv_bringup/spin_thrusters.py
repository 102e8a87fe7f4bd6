"""``scripts/spin_thrusters.sh``: each thruster in turn at a small force, to see that the params
say what the vehicle is.

    ROS_DOMAIN_ID=N scripts/spin_thrusters.sh [--thrust N] [--seconds S] [--pause S] [--only H1,V2]
                                              [--params FILE ...] [--pwm] [--ready-timeout S] [--yes]

The allocator's commands are only as right as ``thrusters.names``, ``positions`` and
``directions`` (and with ``--pwm`` ``esc.positive_force``): a vertical thruster whose force is
the other way round drives the vehicle up when the depth loop asks for down. So before the
first loop, with the vehicle held or tethered in the water, this command publishes
``/uwv/thrusters/cmd`` itself, no node of the loop: every thruster in ``thrusters.names``
order (or those of ``--only``) at ``--thrust`` (5 N) for ``--seconds`` (1), then all at zero
for ``--pause`` (1), at the control rate. Before each, one line says what the vehicle should do
if the params are right, from that thruster's column of the configuration matrix
(b_i = [e_i; r_i x e_i], the allocator's): ``V1 +5.0 N for 1.0 s: pushes the vehicle down
(+Z 5.0 N), pitches it nose down (-M 1.40 N m)``. A thruster that does something else has a
wrong entry. At the end, and at Ctrl-C, every thruster at zero.

It also judges each spin on the sensors, where they can see it (the vehicle free to move, on a
slack tether): the gyro's roll, pitch and yaw rates over the spin against the 0.3 s before it,
and the depth at its end against where the heave before it was going. A response against the
sense the params give is a PROBLEM (``V1: pitch rate +9.0 deg/s (nose up), where nose down was
expected``), exit 1. Only the rotation the spin accelerates most is judged (and those within
half of it), and the depth only for a spin that accelerates the heave: a smaller one drowns in
what the last spin left swinging. A vehicle held still shows nothing, and is said to be not
judged. Surge and sway have no sensor.

* It takes the vehicle's loop lock (``run_vehicle.sh``'s): never beside a loop on the domain.
  It stops at the start if something else publishes ``/uwv/thrusters/cmd``, and if nothing
  takes it within ``--ready-timeout`` (10 s; the thrusters' driver).
* ``--pwm``: the thrusters take pulse widths. It runs ``uwv-thruster-pwm`` (params/esc.yaml, the
  same ``--params``) as a child, which takes the commands once the thrusters' driver takes its
  widths, and stops it at the end (its last word: every ESC at neutral).
* It asks for Enter on a terminal before the first thruster spins; without a terminal,
  ``--yes`` is needed.

Exit 0 when every thruster has had its turn, 1 when a response was against the params, nothing
took the commands or the bridge died, 130 at Ctrl-C (after the zeros), 2 for a bad argument.
"""

from __future__ import annotations

import argparse
import math
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uwv_thrusters.nodes.pwm_node import NODE_NAME as BRIDGE
from uwv_thrusters.nodes.pwm_node import UNKNOWN

from .launch import BASE_FILES, PARAMS, UsageError, check_params_files

PROG = 'spin_thrusters'
TOPIC = '/uwv/thrusters/cmd'
ZERO_AT_END = 0.3  # [s] of zero commands at the end (a driver of forces stops on them)
NODE_NAME = 'uwv_spin_thrusters'
LIMIT_FRACTION = 0.5  # --thrust at most this fraction of every thruster's weaker limit

# the words of each DOF's positive and negative sense (body FRD: x forward, y starboard, z down;
# K roll starboard side down, M pitch nose up, N yaw nose to starboard)
_WORDS = (('pushes the vehicle forward', 'pushes the vehicle aft'),
          ('pushes the vehicle to starboard', 'pushes the vehicle to port'),
          ('pushes the vehicle down', 'pushes the vehicle up'),
          ('rolls it starboard side down', 'rolls it port side down'),
          ('pitches it nose up', 'pitches it nose down'),
          ('turns it to starboard', 'turns it to port'))
_DOF = ('X', 'Y', 'Z', 'K', 'M', 'N')
_UNIT = ('N', 'N', 'N', 'N m', 'N m', 'N m')


def _say(msg: str) -> None:
    print(f'{PROG}: {msg}', file=sys.stderr, flush=True)


def motion(column: np.ndarray, force: float, floor: float = 0.05) -> str:
    """What a force ``force`` [N] of a thruster with configuration column ``column`` (6) does
    to the vehicle, in words, each DOF of at least ``floor`` N (N m) with its figure."""
    tau = np.asarray(column, dtype=float) * force
    parts = [f'{_WORDS[i][0 if tau[i] > 0 else 1]} ({"+" if tau[i] > 0 else "-"}{_DOF[i]} {abs(tau[i]):.2f} '
             f'{_UNIT[i]})' for i in range(6) if abs(tau[i]) >= floor]
    return ', '.join(parts) if parts else 'nothing (its column of the configuration matrix is zero)'


# What the sensors can judge of a thruster's push: the heave by the depth, roll, pitch and yaw by
# the gyro (surge and sway: no sensor). (DOF index, its words, the least |tau| judged, the least
# response that counts as a motion, the response's unit and its scale from SI.)
_DEG = 180.0 / math.pi
# (DOF index, its words, the least response that counts as a motion, the unit shown and its
# scale from SI, the words of its two senses)
JUDGED = ((2, 'depth', 0.005, 'cm', 100.0, ('deeper', 'shallower')),
          (3, 'roll rate', math.radians(1.0), 'deg/s', _DEG, ('starboard side down', 'port side down')),
          (4, 'pitch rate', math.radians(1.0), 'deg/s', _DEG, ('nose up', 'nose down')),
          (5, 'yaw rate', math.radians(1.0), 'deg/s', _DEG, ('to starboard', 'to port')))
BASELINE = 0.3  # [s] before a spin: the rates and the depth it is judged against
HEAVE_JUDGED = 0.02  # [m/s^2] a spin that accelerates the heave less is not judged by the depth
# a rotation is judged only where the spin's angular acceleration is at least this share of its
# largest: the others are small beside what the last spin left swinging (measured on the
# stand-in drivers' vehicle: a secondary pitch of V2 read against its sign after V1's pitch)
DOMINANT = 0.5


def response(imu: list[tuple[float, np.ndarray]], depth: list[tuple[float, float]], t_on: float,
             t_off: float) -> dict[int, float]:
    """What the sensors saw of one spin, per judged DOF: the body rates p q r [rad/s] averaged
    over the spin less their average over BASELINE before it, and the body origin's depth at
    the end of the spin (its last 0.1 s) less where the heave of BASELINE before it (a straight
    line fitted there) would have taken it [m]. ``imu``: (monotonic time, [p, q, r]); ``depth``:
    (monotonic time, depth). A DOF with too few readings is left out."""
    out: dict[int, float] = {}

    def window(samples, t0, t1):
        return [(t, x) for t, x in samples if t0 <= t < t1]

    before, during = window(imu, t_on - BASELINE, t_on), window(imu, t_on, t_off)
    if len(before) >= 3 and len(during) >= 3:
        change = np.mean([x for _, x in during], axis=0) - np.mean([x for _, x in before], axis=0)
        for i, dof in enumerate((3, 4, 5)):
            out[dof] = float(change[i])
    base, end = window(depth, t_on - BASELINE, t_on), window(depth, t_off - 0.1, t_off)
    if len(base) >= 3 and len(end) >= 2:
        t = np.array([ti for ti, _ in base]) - t_on
        slope, at_on = np.polyfit(t, np.array([z for _, z in base]), 1)
        t_end = float(np.mean([ti for ti, _ in end])) - t_on
        out[2] = float(np.mean([z for _, z in end]) - (at_on + slope * t_end))
    return out


def judge(accel: np.ndarray, seen: dict[int, float]) -> tuple[list[str], list[str]]:
    """(what the sensors saw as the spin makes it, what they saw against it). ``accel``: the
    accelerations the spin gives the six DOFs (its wrench over the vehicle's inertia with added
    mass). The depth is judged when the heave's is over HEAVE_JUDGED, a rotation when its is at
    least DOMINANT times the largest; a response under its least is neither (the vehicle held)."""
    rot = float(np.max(np.abs(accel[3:6])))
    agree, against = [], []
    for dof, words, least, unit, scale, senses in JUDGED:
        pushed = abs(accel[dof]) >= HEAVE_JUDGED if dof == 2 else (rot > 0.0 and abs(accel[dof]) >= DOMINANT * rot)
        if not pushed or dof not in seen or abs(seen[dof]) < least:
            continue
        text = f'{words} {seen[dof] * scale:+.1f} {unit} ({senses[0 if seen[dof] > 0 else 1]})'
        if (seen[dof] > 0) == (accel[dof] > 0):
            agree.append(text)
        else:
            against.append(f'{text}, where {senses[0 if accel[dof] > 0 else 1]} was expected')
    return agree, against


def parse_args(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog='spin_thrusters.sh', description=__doc__.split('\n\n')[1])
    ap.add_argument('--thrust', type=float, default=5.0, help='the force of each thruster in turn [N] (default 5)')
    ap.add_argument('--seconds', type=float, default=1.0, help='how long each spins (default 1)')
    ap.add_argument('--pause', type=float, default=1.0, help='all at zero between two (default 1)')
    ap.add_argument('--only', default='', help='these thrusters only, comma-separated names (default: all)')
    ap.add_argument('--params', action='append', default=[], type=Path,
                    help="a ROS 2 params file over params/vehicle.yaml (the vehicle's own, as run_vehicle.sh gets)")
    ap.add_argument('--pwm', action='store_true', help='the thrusters take pulse widths: through uwv-thruster-pwm')
    ap.add_argument('--ready-timeout', type=float, default=10.0,
                    help='how long to wait for a reader of the commands (default 10)')
    ap.add_argument('--yes', action='store_true', help='no Enter to wait for (needed without a terminal)')
    opts = ap.parse_args(argv)
    for name in ('thrust', 'seconds', 'pause', 'ready_timeout'):
        value = getattr(opts, name)
        if not (math.isfinite(value) and value > 0):
            raise UsageError(f'--{name.replace("_", "-")}: expected a number > 0, got {value:g}')
    return opts


def _config(opts: argparse.Namespace):
    """(thrusters, the names to spin, the control period) from the params files."""
    from uwv_dynamics.errors import ConfigError
    from uwv_dynamics.paramfile import load_params_file, merge
    from uwv_thrusters.allocation import ThrusterConfig

    doc: dict = {}
    for path in [*(PARAMS / n for n in BASE_FILES), PARAMS / 'nominal.yaml', *opts.params]:
        doc = merge(doc, load_params_file(path))
    try:
        thrusters = ThrusterConfig.from_mapping(doc['thrusters'])
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    names = [n for n in opts.only.split(',') if n] or list(thrusters.names)
    unknown = [n for n in names if n not in thrusters.names]
    if unknown:
        raise UsageError(f'--only: {unknown[0]!r} is not a thruster of thrusters.names {list(thrusters.names)}')
    weakest = float(min(thrusters.force_max.min(), -thrusters.force_min.max()))
    if opts.thrust > LIMIT_FRACTION * weakest:
        raise UsageError(f'--thrust: at most {LIMIT_FRACTION * weakest:g} N (half the weakest limit of '
                         f'thrusters.force_max / force_min), got {opts.thrust:g}: this is a check, not a run')
    if opts.thrust < thrusters.dead_band:
        raise UsageError(f'--thrust: below thrusters.dead_band ({thrusters.dead_band:g} N): no thruster would turn')
    period = float(doc.get('scenario', {}).get('control_period', 0.01))
    from uwv_dynamics.model import VehicleParams
    from uwv_estimation.specs import SensorSpecs

    try:
        sensors = SensorSpecs.from_mapping(doc.get('sensors', {}))
        vehicle = VehicleParams.from_mapping(doc['vehicle'])
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    # the inertia of each DOF with its added mass (the diagonal of M = M_RB + M_A), for what a spin
    # should accelerate
    inertia = np.diag(vehicle.mass_matrix()).copy()
    return thrusters, names, period, sensors, inertia


def spin(opts: argparse.Namespace, thrusters, names: list[str], period: float, sensors, inertia: np.ndarray,
         env: dict) -> int:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import FluidPressure, Imu, JointState

    from uwv_estimation.attitude import quaternion_to_euler
    from uwv_estimation.mounting import DepthPort, ImuMount
    from uwv_ros import graph
    from uwv_wire import cdr
    from uwv_wire.cdr import MessageError

    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: stop.append(s))
    bridge = None
    bridge_log = tempfile.TemporaryFile('w+')  # its log: a pipe nobody reads would fill and hold it

    def bridge_ended() -> bool:
        if bridge is None or bridge.poll() is None:
            return False
        bridge_log.seek(0)
        said = [ln for ln in bridge_log.read().splitlines() if ln.strip()]
        _say(f'FAILED: uwv-thruster-pwm ended (exit code {bridge.returncode}){": " + said[-1] if said else ""}')
        return True

    if opts.pwm:
        cmd = [str(Path(sys.executable).parent / 'uwv-thruster-pwm'), '--ros-args']
        for f in (*(PARAMS / n for n in BASE_FILES), PARAMS / 'esc.yaml', *opts.params):
            cmd += ['--params-file', str(f)]
        # its own process group: a Ctrl-C in the terminal is ours to act on; it gets SIGINT last
        bridge = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=bridge_log,
                                  stderr=subprocess.STDOUT, text=True, process_group=0)
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(NODE_NAME)
    code = 0
    # the judge: what the IMU and the pressure sensor see of each spin (in the body's axes, the
    # body origin's depth, as the estimator takes them)
    mount, port = ImuMount(sensors.imu.mount_rpy), DepthPort(sensors.depth.position)
    imu: list[tuple[float, np.ndarray]] = []
    attitude = [0.0, 0.0]  # the newest roll and pitch, for the port's depth
    depth: list[tuple[float, float]] = []

    def on_imu(raw: bytes) -> None:
        try:
            _ns, q, w = cdr.imu(raw, '/uwv/sensors/imu')
        except MessageError:
            return
        if not mount.identity:
            q, w = mount.to_body(q, w)
        attitude[:] = quaternion_to_euler(q)[:2]
        imu.append((time.monotonic(), np.asarray(w, dtype=float)))

    def on_depth(raw: bytes) -> None:
        try:
            _ns, pressure = cdr.fluid_pressure(raw, '/uwv/sensors/depth')
        except MessageError:
            return
        depth.append((time.monotonic(), sensors.depth.depth(pressure) - port.below_origin(*attitude)))

    node.create_subscription(Imu, '/uwv/sensors/imu', on_imu, graph.SENSOR_QOS, raw=True)
    node.create_subscription(FluidPressure, '/uwv/sensors/depth', on_depth, graph.SENSOR_QOS, raw=True)
    against_all: list[str] = []
    try:
        pub = node.create_publisher(JointState, TOPIC, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

        def taken() -> bool:
            """A reader of the commands: with --pwm the bridge itself (which takes them once the
            thrusters' driver takes its widths), whatever else reads them."""
            if bridge is None:
                return pub.get_subscription_count() >= 1
            return any(i.node_name == BRIDGE for i in node.get_subscriptions_info_by_topic(TOPIC))

        end = time.monotonic() + opts.ready_timeout
        while time.monotonic() < end and not stop and not taken():
            rclpy.spin_once(node, timeout_sec=0.05)
            if bridge_ended():
                return 1
        others = [f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in node.get_publishers_info_by_topic(TOPIC)
                  if i.node_name != NODE_NAME]
        if others:
            _say(f'FAILED: {", ".join(others)} publishes {TOPIC} too: something else commands the thrusters; '
                 'nothing sent')
            return 1
        if stop:
            _say('interrupted before any thruster spun; nothing sent')
            return 130
        if not taken():
            what = ('uwv-thruster-pwm takes the commands once the thrusters\' driver takes /uwv/thrusters/pwm'
                    if opts.pwm else 'the thrusters\' driver')
            _say(f'FAILED: nothing takes {TOPIC} after {opts.ready_timeout:g} s ({what}: running, on '
                 f'ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]}?); nothing sent')
            return 1
        named = time.monotonic() + 1.0  # (a reader's node is discovered after its endpoint)
        while True:
            readers = [f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                       for i in node.get_subscriptions_info_by_topic(TOPIC) if i.node_name != UNKNOWN]
            if readers or time.monotonic() > named or stop:
                break
            rclpy.spin_once(node, timeout_sec=0.05)
        _say(f'{TOPIC} taken by {", ".join(readers) or "a reader whose node is not discovered yet"}')
        if not opts.yes:
            _say('the vehicle held or tethered in the water, clear of people: press Enter to spin the thrusters, '
                 'Ctrl-C not to')
            line = None
            while not stop and line is None:  # (a Ctrl-C does not end a read: PEP 475)
                if select.select([sys.stdin], [], [], 0.1)[0]:
                    line = sys.stdin.readline()
            if stop or not line:
                _say('not started; nothing sent')
                return 130
        index = {n: i for i, n in enumerate(thrusters.names)}
        zero = np.zeros(thrusters.count)

        def hold(efforts: np.ndarray, seconds: float) -> None:
            """``efforts`` published every period for ``seconds`` (on the wall clock, as a loop's)."""
            t0 = time.monotonic()
            k = 0
            while not stop and k * period < seconds - 1e-9:
                msg = JointState()
                msg.header.stamp = node.get_clock().now().to_msg()
                msg.name = list(thrusters.names)
                msg.effort = [float(v) for v in efforts]
                pub.publish(msg)
                k += 1
                # the readings' callbacks until the next period (spin_once returns after each)
                while not stop and (left := t0 + k * period - time.monotonic()) > 0.0:
                    rclpy.spin_once(node, timeout_sec=left)

        hold(zero, BASELINE)  # the first spin's baseline
        for j, name in enumerate(names):
            i = index[name]
            tau = thrusters.matrix[:, i] * opts.thrust
            _say(f'{name} {opts.thrust:+.1f} N for {opts.seconds:g} s: {motion(thrusters.matrix[:, i], opts.thrust)}')
            efforts = zero.copy()
            efforts[i] = opts.thrust
            t_on = time.monotonic()
            hold(efforts, opts.seconds)
            t_off = time.monotonic()
            if stop:
                break
            hold(zero, opts.pause if j < len(names) - 1 else ZERO_AT_END)
            if not imu and not depth:
                _say('  not judged: no reading on /uwv/sensors/imu or /uwv/sensors/depth')
            else:
                agree, against = judge(tau / inertia, response(imu, depth, t_on, t_off))
                if agree:
                    _say(f'  seen: {", ".join(agree)}: as its line says')
                for text in against:
                    against_all.append(f'{name}: {text}')
                    _say(f'  PROBLEM: {name}: {text}: its thrusters.directions (or its name in thrusters.names'
                         + (', or esc.positive_force' if opts.pwm else '') + ') is the other way')
                if not agree and not against:
                    _say('  not judged: the vehicle did not turn or change depth enough (held?)')
            if bridge_ended():
                return 1
        if stop:
            stop.clear()
            hold(zero, ZERO_AT_END)  # (the signal's handler is still ours)
            _say('interrupted: every thruster at zero')
            code = 130
        elif against_all:
            _say(f'FAILED: {len(against_all)} response(s) against the params: {"; ".join(against_all)}')
            code = 1
        else:
            _say(f'done: {len(names)} thruster(s), every one at zero again; one that did not do what its line said '
                 'has a wrong entry in thrusters.names, positions or directions' + (' (or esc.positive_force)'
                                                                                    if opts.pwm else ''))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        if bridge is not None and bridge.poll() is None:
            bridge.send_signal(signal.SIGINT)  # its last word: every ESC at neutral
            try:
                bridge.wait(timeout=5)
            except subprocess.TimeoutExpired:
                bridge.kill()
                bridge.wait()
        bridge_log.close()
    return code


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        opts = parse_args(argv)
        check_params_files([*(PARAMS / n for n in BASE_FILES), *([PARAMS / 'esc.yaml'] if opts.pwm else []),
                            *opts.params])
        thrusters, names, period, sensors, inertia = _config(opts)
        if not opts.yes and not sys.stdin.isatty():
            raise UsageError('no terminal to press Enter on: give --yes to spin the thrusters without it')
        from .vehicle import drivers_domain, hold_the_loop, ready_for_rclpy

        domain = drivers_domain(os.environ)
        _lock = hold_the_loop(domain)  # held to the end of the process: no loop beside
        ready_for_rclpy()
    except UsageError as exc:
        _say(str(exc))
        return 2
    env = dict(os.environ)
    return spin(opts, thrusters, names, period, sensors, inertia, env)


if __name__ == '__main__':
    sys.exit(main())
