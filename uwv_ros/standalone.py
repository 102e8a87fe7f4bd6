"""The frame of a node that runs by itself beside a vehicle's drivers: the bridges
``uwv-imu-rep103`` and ``uwv-thruster-pwm``. Not a node of the loop's graph (no start barrier,
no end-of-run drain: ``uwv_ros.node`` is that), but started, stopped and watched as one::

    def main(args=None) -> None:
        standalone.run(NODE_NAME, body, args)

    def body(frame: standalone.Frame) -> int:
        node = frame.node(NODE_NAME)
        ...  # its parameters, publishers and subscriptions
        while frame.running:
            frame.spin(until, PERIOD)
        return 0

* rclpy's own signal handlers are off: SIGINT and SIGTERM end the loop (``frame.running``),
  and the body then says its last word (a bridge of thrusters: every ESC at neutral).
* the Fast DDS profile of the nodes (``uwv_ros.dds``), and the heartbeat of the run's
  supervisor when there is one (``run_vehicle.sh``: the process seen running, its stack on
  request): ``frame.spin`` beats, and a callback calls ``frame.pulse()`` after its work.
* a ConfigError, raised anywhere in the body (bad parameters, or what the body finds it cannot
  do), is one line ``NAME: ...`` on stderr and exit 2; the node and the executor are closed
  whatever happens.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable
from typing import Any

from uwv_dynamics.errors import ConfigError

__all__ = ['Frame', 'run']


class Frame:
    """What the body of a standalone node is given: its node, the spin, the stop signal."""

    def __init__(self, beat: Any) -> None:
        self.beat = beat  # uwv_ros.heartbeat.Heartbeat, or None
        self.stop: list[int] = []  # the signals that came
        self._node = None
        self._executor = None

    def node(self, name: str):
        """The node (one per process)."""
        from rclpy.node import Node

        self._node = Node(name)
        return self._node

    @property
    def running(self) -> bool:
        """No SIGINT or SIGTERM yet."""
        return not self.stop

    def pulse(self) -> None:
        """After a callback's work: a beat if one is due (a backlog is work, not a stall)."""
        if self.beat is not None:
            self.beat.pulse()

    def spin(self, until: Any, timeout: float) -> None:
        """The callbacks for up to ``timeout`` s, or until the future ``until`` is done (or a
        signal's handler ran), on the events executor; then a beat."""
        if self._executor is None:
            from rclpy.experimental import EventsExecutor

            from .live import guard

            guard(self._node)  # its parameters are declared by now: a change of one is refused
            self._executor = EventsExecutor()
            self._executor.add_node(self._node)
        self._executor.spin_until_future_complete(until, timeout_sec=timeout)
        if self.beat is not None:
            self.beat.beat()

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=1.0)
        if self._node is not None:
            self._node.destroy_node()


def run(name: str, body: Callable[[Frame], int], args: list[str] | None = None) -> None:
    """Run ``body`` in the frame and exit with its code (2 and one line for a ConfigError)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from uwv_ros import dds
    from uwv_ros.heartbeat import Heartbeat

    frame = Frame(Heartbeat.from_env())
    dds.use_default_profile()
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: frame.stop.append(s))
    code = 0
    try:
        code = body(frame)
    except ConfigError as exc:
        print(f'{name}: {exc}', file=sys.stderr, flush=True)
        code = 2
    finally:
        frame.close()
        rclpy.try_shutdown()
    sys.exit(code)
