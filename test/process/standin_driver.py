"""A stand-in for a vehicle's drivers, for the test of the vehicle-side nodes without uwv-sim.

    python standin_driver.py OUT.json --steps N [--qos best_effort|reliable] [--gap A-B] [--wait-for N1,N2]
                             [--t0 S | --wall]

What a vehicle's driver bridge publishes, on a wall-clock timer of the control period (10 ms),
written with plain rclpy and the standard message types, not with uwv code: ``/clock`` t_k, the
IMU reading ``/uwv/sensors/imu`` sampled at t_k - 10 ms (every step) and the pressure
``/uwv/sensors/depth`` sampled at t_k - 20 ms (every second step), for a vehicle at rest, level,
heading 0 (``--yaw DEG``: that heading; ``--turn DEG_S``: turning from it at that rate, the gyro's
z rate that rate times ``--rate-scale``, 1 by default), at 0.10 m. The sensors go out with the sensor-data QoS
(best effort) as many drivers do, or reliable. It takes ``/uwv/thrusters/cmd`` and writes to
OUT.json the ticks it published and, for each command, its stamp, efforts and the wall delay
from the tick that has that stamp.
``--t0 S``: the time of tick 0 [s] (a vehicle's clock does not start at 0).
``--wall``: no /clock; every reading is stamped with the ROS (system) time it was taken at,
by the device's own clock: a regular 100 Hz grid half a period off the nodes' grid (the nodes
then run with ``use_sim_time:=false``). Each timer call sends every reading that is due, so a
late call (a loaded machine) sends two, each with its own sample time, as a driver that reads
a device's buffer does; stamping with the time of the call instead would put two readings in
one control period and lose a step. A command's tick is then the step the estimator gives the
IMU reading: its stamp rounded down to the period, plus one.
``--rep103 TOPIC``: the IMU readings as a REP 103 driver gives them, on TOPIC instead: body axes
forward-left-up, the orientation to east-north-up (heading psi: ENU yaw 90 deg - psi), the rates
of FLU's signs, the specific force at rest (+g up), all written out here, not with uwv code.
``--depth-topic TOPIC``: the pressure readings on TOPIC instead (a driver's own name).
``--depth-spike K:M``: the pressure reading of tick K reads M metres deeper (a glitch of the link).
``--depth-noise MM``: white noise of MM millimetres on every pressure reading (seeded).
``--upside-down``: the IMU mounted rolled 180 deg (FRD readings): the orientation Rz(psi) Rx(pi),
a rotation by pi about (cos psi/2, sin psi/2, 0), and the z rate of the other sign.
``--pwm``: it also takes ``/uwv/thrusters/pwm`` (uwv-thruster-pwm's pulse widths, as an ESC driver does),
waits for its publisher before it ticks, listens 1 s after the last tick instead of 0.5, and writes
each message's widths with the monotonic time it came; each command has that time too.
``--respond FILE``: the vehicle moves with the commands (for spin_thrusters.sh's judge): FILE (JSON) has
``columns`` (each thruster's wrench per newton, X Y Z K M N, in the commands' name order: the
vehicle's true layout, which a test may make differ from the params), ``mass`` (heave, roll,
pitch, yaw: m + added mass, I + added inertia), ``damping`` (linear, the same four) and
``restoring`` (roll, pitch [N m/rad]); heave, roll, pitch and yaw integrated each tick from the
latest command (small angles), the IMU's rates and orientation and the depth from them.
``--no-commands``: no reader of ``/uwv/thrusters/cmd`` (sensor drivers alone, the thrusters' driver not running).
``--imu-every N``, ``--depth-every N``: a reading every N ticks (1 and 2: 100 and 50 Hz).
``--gap A-B``: the sensors fall silent for ticks A to B - 1 (a driver that hangs), /clock goes on.
It starts ticking once the nodes named by ``--wait-for`` have said on ``/uwv/ready`` that their
endpoints are matched (the barrier uwv-sim waits for) and its command reader is matched (at most
60 s; ``--start-now``: it ticks at once, as drivers that run before the nodes start, and counts the
N ticks from that moment on), and ends after N ticks plus 0.5 s for the last commands
(``--after-commands M``: after M ticks from the first command, if that comes sooner; for a test
whose commands begin at a moment a loaded machine makes late).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import time
from pathlib import Path

import rclpy
from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, JointState
from std_msgs.msg import String, UInt16MultiArray

PERIOD_NS = 10_000_000
P_ATM, RHO, G = 101325.0, 997.0, 9.81  # params/sensors.yaml
DEPTH = 0.10  # [m]


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('out')
    ap.add_argument('--steps', type=int, required=True)
    ap.add_argument('--qos', choices=('best_effort', 'reliable'), default='best_effort')
    ap.add_argument('--gap', default='0-0')
    ap.add_argument('--t0', type=int, default=0)
    ap.add_argument('--wall', action='store_true')
    ap.add_argument('--wait-for', default='', help='node names, comma-separated')
    ap.add_argument('--yaw', type=float, default=0.0, help='the heading [deg]')
    ap.add_argument('--turn', type=float, default=0.0, help='the heading turns at this rate [deg/s]')
    ap.add_argument('--gyro-bias', type=float, default=0.0, help='added to the z rate [deg/s]')
    ap.add_argument('--rate-scale', type=float, default=1.0,
                    help="the gyro's z rate is the turn's times this (57.3: in deg/s; -1: FLU's sign)")
    ap.add_argument('--imu-every', type=int, default=1, help='an IMU reading every N ticks (2: 50 Hz)')
    ap.add_argument('--depth-every', type=int, default=2, help='a pressure reading every N ticks (2: 50 Hz)')
    ap.add_argument('--start-now', action='store_true', help='tick at once, before any node is there')
    ap.add_argument('--frame', default='base_link_frd', help="the IMU readings' header.frame_id")
    ap.add_argument('--rep103', default='', metavar='TOPIC', help='REP 103 IMU readings (FLU, ENU) on TOPIC instead')
    ap.add_argument('--depth-topic', default='/uwv/sensors/depth', help="the pressure readings' topic")
    ap.add_argument('--depth-spike', default='', metavar='K:M', help='the pressure of tick K reads M m deeper')
    ap.add_argument('--depth-noise', type=float, default=0.0, metavar='MM', help='white noise on the depth [mm]')
    ap.add_argument('--upside-down', action='store_true', help='the IMU mounted rolled 180 deg (not with --rep103)')
    ap.add_argument('--clock-offset', type=float, default=0.0,
                    help="--wall: the drivers' clock this many seconds ahead of the host's (unsynchronised)")
    ap.add_argument('--pressure-scale', type=float, default=1.0,
                    help='the pressure readings times this (0.01: in hPa instead of Pa)')
    ap.add_argument('--pwm', action='store_true', help='take /uwv/thrusters/pwm too')
    ap.add_argument('--no-commands', action='store_true', help='no reader of /uwv/thrusters/cmd')
    ap.add_argument('--respond', default='', metavar='FILE', help='the vehicle moves with the commands (JSON)')
    ap.add_argument('--after-commands', type=int, default=0,
                    help='end this many ticks after the first command (at most --steps ticks in all)')
    a = ap.parse_args()
    gap = range(*(int(v) for v in a.gap.split('-')))
    spike = {int(a.depth_spike.split(':')[0]): float(a.depth_spike.split(':')[1])} if a.depth_spike else {}
    noise_rng = random.Random(5)
    rclpy.init()
    node = rclpy.create_node('standin_driver')
    sensor_qos = qos_profile_sensor_data if a.qos == 'best_effort' else QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pub_clock = node.create_publisher(Clock, '/clock', 10)
    pub_imu = node.create_publisher(Imu, a.rep103 or '/uwv/sensors/imu', sensor_qos)
    pub_depth = node.create_publisher(FluidPressure, a.depth_topic, sensor_qos)
    sent: dict[int, float] = {}  # tick stamp -> wall time it went out
    got: list[dict] = []
    k = 0  # the ticks sent
    steps = a.steps  # the ticks to send (--after-commands: fewer, once the first command has come)
    body = json.loads(Path(a.respond).read_text()) if a.respond else None
    latest: list[float] = []  # --respond: the newest command's efforts
    # --respond: heave z [m] and w, the angles phi theta psi [rad] and the rates p q r
    state = {'z': 0.0, 'w': 0.0, 'angles': [0.0, 0.0, math.radians(a.yaw)], 'rates': [0.0, 0.0, 0.0]}

    def on_cmd(m: JointState) -> None:
        nonlocal steps
        if not got and a.after_commands:
            steps = min(steps, k + a.after_commands)
        ns = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        latest[:] = list(m.effort)
        got.append({'stamp_ns': ns, 'effort': list(m.effort), 'names': list(m.name),
                    'delay_ms': (time.monotonic() - sent[ns]) * 1e3 if ns in sent else None, 't': time.monotonic()})

    cmd_sub = None if a.no_commands else node.create_subscription(
        JointState, '/uwv/thrusters/cmd', on_cmd, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    widths: list[dict] = []
    pwm_sub = node.create_subscription(
        UInt16MultiArray, '/uwv/thrusters/pwm', lambda m: widths.append({'t': time.monotonic(), 'data': list(m.data)}),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)) if a.pwm else None
    # the graph connected: the nodes the test names have announced on /uwv/ready (latched) that
    # every endpoint of theirs is matched, the barrier uwv-sim waits for, and our command reader
    # is matched
    ready: set[str] = set()
    latched = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(String, '/uwv/ready', lambda m: ready.add(m.data.split(' ')[0]), latched)
    wait_for = {n for n in a.wait_for.split(',') if n}
    deadline = time.monotonic() + (0.0 if a.start_now else 60.0)
    subs = [sub for sub in (cmd_sub, pwm_sub) if sub is not None]
    while time.monotonic() < deadline and (not wait_for <= ready or any(sub.get_publisher_count() < 1 for sub in subs)):
        rclpy.spin_once(node, timeout_sec=0.05)
    end_of_graph_wait = time.monotonic()
    Path(a.out + '.ticking').write_text('')  # for a test that acts once the drivers run
    before = 0  # --start-now: the ticks before the nodes were ready (not counted in --steps)

    offset_ns = int(round(a.clock_offset * 1e9))
    # --wall: the device's sample instants, on its own clock
    grid0 = ((time.time_ns() + offset_ns) // PERIOD_NS) * PERIOD_NS + PERIOD_NS // 2
    due = 0  # --wall: the device's samples sent so far
    first_sample: list[int] = []  # --turn: the heading is --yaw at the first reading

    def tick() -> None:
        nonlocal due
        if not a.wall:
            reading(None)
            return
        now = time.time_ns() + offset_ns
        while k < steps and grid0 + due * PERIOD_NS <= now:
            reading(grid0 + due * PERIOD_NS)
            due += 1

    def reading(device_ns: int | None) -> None:
        nonlocal k, before
        if k >= steps:
            return
        if a.start_now and not (wait_for <= ready and all(sub.get_publisher_count() >= 1 for sub in subs)):
            before += 1
        else:
            k += 1
        if device_ns is not None:  # sampled then; the step is the estimator's (its stamp rounded down, plus one)
            sample = device_ns
            t = (sample // PERIOD_NS + 1) * PERIOD_NS
        else:
            t = a.t0 * 1_000_000_000 + (k + before) * PERIOD_NS
            sample = t - PERIOD_NS
        sent.setdefault(t, time.monotonic())
        if body is not None:  # a tick of the vehicle's motion, from the newest command
            f = latest if len(latest) == len(body['columns']) else [0.0] * len(body['columns'])
            tau = [sum(col[i] * fi for col, fi in zip(body['columns'], f)) for i in range(6)]
            h = PERIOD_NS * 1e-9
            mz, mp, mq, mr = body['mass']
            dz, dp, dq, dr = body['damping']
            kp, kq = body['restoring']
            phi, theta, _ = state['angles']
            p_, q_, r_ = state['rates']
            acc = [(tau[3] - dp * p_ - kp * phi) / mp, (tau[4] - dq * q_ - kq * theta) / mq, (tau[5] - dr * r_) / mr]
            state['w'] += h * (tau[2] - dz * state['w']) / mz
            state['z'] += h * state['w']
            state['rates'] = [r + h * da for r, da in zip(state['rates'], acc)]
            state['angles'] = [ang + h * r for ang, r in zip(state['angles'], state['rates'])]
        if k in gap:
            if not a.wall:
                pub_clock.publish(Clock(clock=stamp(t)))
            return
        if (k + before) % a.imu_every == 0:
            imu = Imu()
            imu.header.stamp, imu.header.frame_id = stamp(sample), a.frame
            if not first_sample:
                first_sample.append(sample)
            yaw = math.radians(a.yaw + a.turn * (sample - first_sample[0]) * 1e-9)
            rate = math.radians(a.turn) * a.rate_scale + math.radians(a.gyro_bias)
            if a.rep103:  # level: FLU's z is up, ENU's yaw counter-clockwise from east
                imu.orientation.w = math.cos((math.pi / 2 - yaw) / 2)
                imu.orientation.z = math.sin((math.pi / 2 - yaw) / 2)
                imu.angular_velocity.z = -rate
                imu.linear_acceleration.z = G
            elif a.upside_down:  # Rz(yaw) Rx(pi): pi about (cos yaw/2, sin yaw/2, 0); the IMU's z is up
                imu.orientation.x = math.cos(yaw / 2)
                imu.orientation.y = math.sin(yaw / 2)
                imu.orientation.w = 0.0
                imu.angular_velocity.z = -rate
                imu.linear_acceleration_covariance[0] = -1.0
            elif body is not None:  # the zyx Euler angles' quaternion (written out), the rates
                cr, sr = math.cos(state['angles'][0] / 2), math.sin(state['angles'][0] / 2)
                cp, sp = math.cos(state['angles'][1] / 2), math.sin(state['angles'][1] / 2)
                cy, sy = math.cos(state['angles'][2] / 2), math.sin(state['angles'][2] / 2)
                imu.orientation.w = cr * cp * cy + sr * sp * sy
                imu.orientation.x = sr * cp * cy - cr * sp * sy
                imu.orientation.y = cr * sp * cy + sr * cp * sy
                imu.orientation.z = cr * cp * sy - sr * sp * cy
                imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = state['rates']
                imu.linear_acceleration_covariance[0] = -1.0
            else:
                imu.orientation.w = math.cos(yaw / 2)  # a rotation about z (down): the heading
                imu.orientation.z = math.sin(yaw / 2)
                imu.angular_velocity.z = rate
                imu.linear_acceleration_covariance[0] = -1.0
            pub_imu.publish(imu)
        if (k + before) % a.depth_every == 0:
            p = FluidPressure()
            p.header.stamp, p.header.frame_id = stamp(sample - PERIOD_NS), 'depth_sensor'
            noise = noise_rng.gauss(0.0, a.depth_noise * 1e-3) if a.depth_noise else 0.0
            z = DEPTH + (state['z'] if body is not None else 0.0)
            p.fluid_pressure = (P_ATM + RHO * G * (z + spike.get(k, 0.0) + noise)) * a.pressure_scale
            pub_depth.publish(p)
        if not a.wall:
            pub_clock.publish(Clock(clock=stamp(t)))

    node.create_timer(PERIOD_NS * 1e-9, tick)
    while k < steps:
        rclpy.spin_once(node, timeout_sec=0.05)
    stop = time.monotonic() + (1.0 if a.pwm else 0.5)
    while time.monotonic() < stop:
        rclpy.spin_once(node, timeout_sec=0.05)
    with open(a.out, 'w') as fh:
        json.dump({'ticks': sorted(sent), 'commands': got, 'waited_s': end_of_graph_wait - (deadline - 60.0),
                   'ticks_before_ready': before, 'pwm': widths}, fh)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
