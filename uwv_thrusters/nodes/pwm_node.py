"""``uwv-thruster-pwm``: the allocator's forces as the ESCs' pulse widths, with a failsafe.

    uwv-thruster-pwm --ros-args --params-file params/vehicle.yaml --params-file params/esc.yaml
                     [--params-file MINE.yaml]

On a vehicle the allocator's ``/uwv/thrusters/cmd`` (``sensor_msgs/JointState``, a force [N] per
thruster in ``effort``) must become what the ESCs take. This node, started beside the
thrusters' driver, publishes ``/uwv/thrusters/pwm`` (``std_msgs/UInt16MultiArray``: a pulse
width [µs] per thruster, in ``thrusters.names`` order, layout dimension ``thrusters``) through
the thrust curve of ``uwv_thrusters.pwm`` (T200 on a Basic ESC at 16 V by default,
``params/esc.yaml``). The driver writes those widths to the ESCs' PWM outputs.

* From its start until the first command, every thruster at ``esc.neutral`` (1500 µs), sent
  every ``PERIOD``: an ESC arms on a stop signal at power-up.
* It takes the commands only once something other than the recorder takes its widths (the
  thrusters' driver): until then the allocator's writer is not matched, so the loop does not
  connect and no command goes out with nowhere to go.
* Each command: its widths at once (the commands' names matched to ``thrusters.names``).
* No command for ``esc.command_timeout`` (0.25 s; the loop stopped, hung or lost its link):
  neutral, and again every ``PERIOD``, until commands come again; a warning when it engages
  and when they are back. It watches the wall clock (monotonic), whatever clock the loop runs on.
* A command it cannot read (not a JointState, an effort that is not finite) is refused and
  counted, and neutral sent in its place. Names that are not ``thrusters.names``: neutral, one
  line, exit 2 (the allocator runs with other params files than this node).
* SIGINT or SIGTERM: neutral once more, kept until every reader has it (up to 1 s), exit 0 with
  the counts. Bad parameters: one line, exit 2.

``scripts/run_vehicle.sh --pwm`` runs it as a process of the run (its log, heartbeat and exit
code with the nodes'), stopped after the loop, before the recorder, which records its output.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from uwv_dynamics.errors import ConfigError

if TYPE_CHECKING:
    import numpy as np
# (numpy and the wire format are imported where they are used: run_vehicle.sh's supervisor takes
# this module's names without them)

NODE_NAME = 'uwv_thruster_pwm'
INPUT = '/uwv/thrusters/cmd'
OUTPUT = '/uwv/thrusters/pwm'  # = uwv_ros.graph.PWM_TOPIC (that module imports rclpy)
PERIOD = 0.05  # [s] neutral is sent this often while no command comes (and the failsafe looked at)
DEPTH = 10  # the history of the output's reliable writer and of the input's reader


class PwmBridge:
    """What the node does, apart from ROS: commands in, widths out, the failsafe's state."""

    def __init__(self, pwm, timeout: float, now: float) -> None:
        self.pwm = pwm
        self.timeout = timeout
        self.order: dict[tuple[str, ...], list[int]] = {}  # a command's names -> their places
        self.last = None  # monotonic time of the last command read, None before the first
        self.started = now
        self.failsafe_since: float | None = None
        self.episodes = 0
        self.failsafe_total = 0.0
        self.converted = 0
        self.refused = 0

    def permutation(self, names: tuple[str, ...]) -> list[int]:
        """Where each of ``thrusters.names`` is among a command's names; ConfigError if they differ."""
        if names not in self.order:
            if sorted(names) != sorted(self.pwm.names):
                raise ConfigError(f'{INPUT}: the commands name the thrusters {list(names)}, and thrusters.names is '
                                  f'{list(self.pwm.names)}: the allocator runs with other params files than '
                                  'this node')
            self.order[names] = [names.index(n) for n in self.pwm.names]
        return self.order[names]

    def command(self, efforts: np.ndarray, names: tuple[str, ...], now: float) -> tuple[np.ndarray, float | None]:
        """(the widths of a command, the seconds without one if the failsafe ends here or None)."""
        widths = self.pwm.pulses(efforts[self.permutation(names)])
        self.converted += 1
        self.last = now
        back = None
        if self.failsafe_since is not None:
            back = now - self.failsafe_since
            self.failsafe_total += back
            self.failsafe_since = None
        return widths, back

    def check(self, now: float) -> tuple[bool, bool]:
        """(neutral is to be sent now, the failsafe engaged just now)."""
        if self.last is None:
            return True, False  # arming: neutral until the first command
        if self.failsafe_since is not None:
            return True, False
        if now - self.last > self.timeout:
            self.failsafe_since = now
            self.episodes += 1
            return True, True
        return False, False

    def end(self, now: float) -> None:
        if self.failsafe_since is not None:
            self.failsafe_total += now - self.failsafe_since
            self.failsafe_since = None


UNKNOWN = '_NODE_NAME_UNKNOWN_'  # rclpy's name of an endpoint whose node is not discovered yet


def thrusters_driver(readers, recorder: str) -> str | None:
    """The name of a reader of the widths that is not the ``recorder`` node (the thrusters'
    driver), from rclpy's endpoint infos, or None. A reader whose node is not known yet does
    not count (measured: the recorder's reader came first as ``_NODE_NAME_UNKNOWN_``)."""
    for info in readers:
        if info.node_name not in (recorder, UNKNOWN):
            return f'{info.node_namespace.rstrip("/")}/{info.node_name}'
    return None


def main(args=None) -> None:
    from uwv_ros import standalone

    standalone.run(NODE_NAME, _body, args)


def _body(frame) -> int:
    from rclpy.duration import Duration
    from rclpy.task import Future
    from sensor_msgs.msg import JointState
    from std_msgs.msg import MultiArrayDimension, UInt16MultiArray

    from uwv_ros import graph
    from uwv_ros.params import declare_groups
    from uwv_thrusters.allocation import ThrusterConfig
    from uwv_thrusters.pwm import EscSpec, PwmMap
    from uwv_wire import cdr
    from uwv_wire.cdr import MessageError

    node = frame.node(NODE_NAME)
    doc = declare_groups(node, ('thrusters', 'esc'))
    thrusters = ThrusterConfig.from_mapping(doc.get('thrusters', {}))
    esc = EscSpec.from_mapping(doc.get('esc', {}))
    pwm = PwmMap(esc, thrusters)
    log = node.get_logger()
    if any(f == 'reverse' and thrusters.force_max[i] > -thrusters.force_min[i]
           for i, f in enumerate(esc.positive_force)):
        log.warning('esc.positive_force: a thruster whose positive force is its propeller\'s reverse thrust has '
                    'thrusters.force_max above -force_min; a propeller is stronger forward (T200: 51.5 N forward, '
                    '39.9 N reverse), so the limits are likely the other way round')
    pub = node.create_publisher(UInt16MultiArray, OUTPUT, graph.bounded_qos(DEPTH))
    layout = [MultiArrayDimension(label='thrusters', size=thrusters.count, stride=thrusters.count)]
    bridge = PwmBridge(pwm, esc.command_timeout, time.monotonic())
    failed: list[str] = []
    end = Future()  # done at commands of other thrusters

    def send(widths: np.ndarray) -> None:
        msg = UInt16MultiArray()
        msg.layout.dim = layout
        msg.data = [int(w) for w in widths]
        pub.publish(msg)

    def on_cmd(raw: bytes) -> None:
        frame.pulse()
        if failed:
            return
        now = time.monotonic()
        try:
            _ns, efforts = cdr.joint_efforts_any(raw, INPUT)
            names = cdr.joint_names(raw, INPUT)
            if len(names) != efforts.size:
                raise MessageError(f'{INPUT}: {len(names)} names and {efforts.size} efforts')
            widths, back = bridge.command(efforts, names, now)
        except MessageError as exc:  # refused: neutral in its place
            bridge.refused += 1
            send(pwm.neutral)
            if bridge.refused == 1 or bridge.refused % 100 == 0:
                log.warning(f'refused: {exc} ({bridge.refused} so far); every ESC at neutral for it')
            return
        except ConfigError as exc:
            send(pwm.neutral)
            failed.append(str(exc))
            end.set_result(None)
            return
        send(widths)
        if bridge.converted == 1:
            log.info(f'first command after {now - bridge.started:.2f} s: converting {INPUT} (N) to {OUTPUT} (us)')
        if back is not None:
            log.warning(f'failsafe: thruster commands are back after {back:.2f} s; the ESCs follow them again')

    log.info(f'every ESC at neutral ({esc.neutral:g} us) until the first {INPUT}; failsafe after '
             f'{esc.command_timeout:g} s without one; waiting for the thrusters\' driver to take {OUTPUT}')
    next_neutral = next_look = 0.0
    taking = False
    while frame.running and not failed:
        now = time.monotonic()
        if not taking and now >= next_look:
            next_look = now + PERIOD
            if driver := thrusters_driver(node.get_subscriptions_info_by_topic(OUTPUT), graph.RECORDER):
                # the commands once the widths have somewhere to go: the allocator (and so the loop)
                # is matched only then
                node.create_subscription(JointState, INPUT, on_cmd, graph.bounded_qos(DEPTH), raw=True)
                taking = True
                log.info(f'{driver} takes {OUTPUT}: taking {INPUT}')
        neutral, engaged = bridge.check(now)
        if engaged:
            log.warning(f'failsafe: no {INPUT} for {now - bridge.last:.2f} s (esc.command_timeout '
                        f'{esc.command_timeout:g} s): every ESC at neutral until commands come again')
        if neutral and now >= next_neutral:
            send(pwm.neutral)
            next_neutral = now + PERIOD
        frame.spin(end, PERIOD / 5)  # (returns for a signal's handler)
    bridge.end(time.monotonic())
    send(pwm.neutral)  # the last word: stop
    pub.wait_for_all_acked(Duration(seconds=1.0))
    if failed:
        raise ConfigError(f'{failed[0]}; every ESC left at neutral')
    log.info(f'stopped by signal {frame.stop[0]}: {bridge.converted} commands converted, {bridge.refused} refused; '
             f'failsafe {bridge.episodes} time(s), {bridge.failsafe_total:.2f} s in all; every ESC left at neutral')
    return 0


if __name__ == '__main__':
    main()
