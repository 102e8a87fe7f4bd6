"""``uwv-observer``: the AGSTA-ESO (or the observer the ``observer`` parameter names) as a node.

Inputs: ``/uwv/odom`` (measured eta, nu at t_k) and ``/uwv/wrench_allocated`` (the body wrench
the thrusters were commanded at t_{k-1}, applied over [t_{k-1}, t_k)). One-step rule: the
estimate for t_k is computed when odom(t_k) and wrench_allocated(t_{k-1}) have both arrived
(at the first step only the odometry). If odometry for a later step arrives first (realtime
mode with a late or lost wrench), the older step goes ahead with the newest wrench known (by
stamp), while that is younger than ``command_timeout`` (s, default 0.25: the thrusters'
failsafe, the simulator's ``--command-timeout``, an ESC's signal-loss timeout on a vehicle).
Older than that, the drivers have stopped every thruster, so the step takes a zero wrench.
With the latest wrench instead, the observer explained the stopped thrusters as a disturbance:
under ABS, 0.9 s without commands (the trajectory stopped) took d_hat_z to -10 N against a true
+1.5 N, and the first commands after it pushed 85 N with d_hat swinging from -28 to +19 N.
In lockstep every step has its wrench, so this never applies there.

Outputs for t_k: ``/uwv/disturbance_estimate`` (M_eta d_hat, earth-fixed, [N, N m]) and
``/uwv/observer/gains`` (data = k1[6] + k2[6]). The AGSTA-ESO's gain set follows
``controller``: Table 2 for bs/abs, Table 4 for nlpd/anlpd; a plugin's gains are
``observer.<NAME>`` (uwv_observer.registry).
"""

from __future__ import annotations

import numpy as np

from uwv_control.registry import info
from uwv_dynamics.model import VehicleParams
from uwv_dynamics.validation import sub_mapping
from uwv_observer.registry import gains_group, make_observer, read_gains
from uwv_ros import conversions as cv
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import declare_controller, declare_groups, declare_observer, declare_timeout_ns
from uwv_wire.codec import wire as cdr


class ObserverNode(UwvNode):
    NODE_NAME = graph.OBSERVER

    def __init__(self) -> None:
        super().__init__(graph.OBSERVER)
        ctrl = declare_controller(self, 'bs | abs | nlpd | anlpd | module:Class (selects the gain set)')
        spec = declare_observer(self)
        doc = declare_groups(self, ('vehicle', 'observer'), observer=spec)
        self.cmd_timeout_ns = declare_timeout_ns(self, 'command_timeout',
                                                 "the thrusters' failsafe: seconds without a command after which "
                                                 'the drivers stop every thruster, and the observer takes a zero '
                                                 'wrench', 0.25)
        nominal = VehicleParams.from_mapping(sub_mapping(doc, 'vehicle', ''))
        self.observer = make_observer(spec, sub_mapping(doc, 'observer', ''), ctrl, nominal.packed)
        self.gains_group = f'observer.{gains_group(spec, ctrl)}'  # the run's gains (live: live_groups)
        z = np.zeros(6)  # load the compiled kernels now, not in the first cycle
        self.observer.update(z, z, z, 0.01)
        self.observer.update(z, z, z, 0.01)
        self.observer.reset()
        # BS and NLPD do not read the estimate: do not wait for the controller to subscribe
        skip = () if info(ctrl).uses_disturbance else (graph.CONTROLLER,)
        self.pub_d = self.graph_publisher('/uwv/disturbance_estimate', skip)
        self.pub_gains = self.graph_publisher('/uwv/observer/gains')
        self.graph_subscription('/uwv/odom', self.on_odom, raw=True)
        self.graph_subscription('/uwv/wrench_allocated', self.on_wrench, raw=True)
        self.odom: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.wrench: dict[int, np.ndarray] = {}
        self.prev_ns: int | None = None
        self.missing_wrench = 0  # steps that went on with the latest wrench (logged at most once a second)
        self.latest_wrench = np.zeros(6)
        self.latest_wrench_ns: int | None = None  # the stamp of the newest wrench
        self.stopped = False  # the steps take a zero wrench: the thrusters' failsafe

    def live_groups(self):
        """The run's observer gains (``observer.abs`` or ``observer.anlpd`` for the AGSTA-ESO, a
        plugin's ``observer.<NAME>``) are taken while it runs: checked as at the start, used
        from the next update, the estimate and the adapted gains (k1, k2) kept."""
        from uwv_ros.live import gains

        cls, where = type(self.observer), self.gains_group
        return (gains(self, where, lambda values: read_gains(cls, values, where), self.observer.set_gains,
                      cls.START_ONLY),)

    def on_odom(self, msg) -> None:
        parsed = self.parse(cdr.odometry, msg)
        if parsed is None:
            return
        ns, eta, nu = parsed
        if self.prev_ns is not None and ns <= self.prev_ns:
            return
        self.odom[ns] = (eta, nu)
        self.process()

    def on_wrench(self, msg) -> None:
        parsed = self.parse(cdr.wrench_stamped, msg, '/uwv/wrench_allocated')
        if parsed is None:
            return
        ns, w = parsed
        self.wrench[ns] = w
        if self.latest_wrench_ns is None or ns >= self.latest_wrench_ns:
            self.latest_wrench, self.latest_wrench_ns = w, ns
        self.process()

    def process(self) -> None:
        while self.odom:
            ns = min(self.odom)
            if self.prev_ns is None:
                tau, dt = np.zeros(6), 0.01
            elif self.prev_ns in self.wrench:
                tau, dt = self.wrench[self.prev_ns], (ns - self.prev_ns) * 1e-9
            elif len(self.odom) > 1:  # a newer measurement is waiting: go on with what we have
                tau, dt = self._missing_wrench(), (ns - self.prev_ns) * 1e-9
            else:
                return
            if self.stopped and self.prev_ns in self.wrench:
                self.stopped = False
                self.get_logger().info(f'/uwv/wrench_allocated again for t = {self.prev_ns * 1e-9:.2f} s')
            eta, nu = self.odom.pop(ns)
            out = self.observer.update(eta, nu, tau, dt)
            self.pub_d.publish(cdr.write_wrench(ns, out.force, cv.WORLD))
            self.pub_gains.publish(cdr.write_gains(np.concatenate([out.k1, out.k2])))
            for old in [s for s in self.wrench if s < ns - 10 * 10_000_000]:
                del self.wrench[old]
            self.prev_ns = ns

    def _missing_wrench(self) -> np.ndarray:
        """The wrench of step ``prev_ns``, which has none of its own: the newest one while it is
        younger than command_timeout, zero after (the drivers' failsafe has stopped the thrusters)."""
        age = None if self.latest_wrench_ns is None else self.prev_ns - self.latest_wrench_ns
        if age is None or age < self.cmd_timeout_ns:  # (none yet: the latest is the zero of the start)
            self.missing_wrench += 1
            self.get_logger().warning(f'wrench for {self.prev_ns * 1e-9:.3f} s missing; used the latest '
                                      f'({self.missing_wrench} so far)', throttle_duration_sec=1.0)
            return self.latest_wrench
        if not self.stopped:
            self.stopped = True
            self.get_logger().warning(f'no /uwv/wrench_allocated for {age * 1e-9:.3f} s: the thrusters taken as '
                                      f'stopped by their failsafe, a zero wrench (command_timeout '
                                      f'{self.cmd_timeout_ns * 1e-9:g} s)')
        return np.zeros(6)


def main(args=None) -> None:
    run(ObserverNode, args)


if __name__ == '__main__':
    main()
