"""``uwv-observer``: the AGSTA-ESO (or the observer the ``observer`` parameter names) as a node.

Inputs: ``/uwv/odom`` (measured eta, nu at t_k) and ``/uwv/wrench_allocated`` (the body wrench
the thrusters were commanded at t_{k-1}, applied over [t_{k-1}, t_k)). One-step rule: the
estimate for t_k is computed when odom(t_k) and wrench_allocated(t_{k-1}) have both arrived
(at the first step only the odometry). If odometry for a later step arrives first (realtime
mode with a late or lost wrench), the older step goes ahead with the latest wrench known.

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
from uwv_observer.registry import make_observer
from uwv_ros import conversions as cv
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import declare_controller, declare_groups, declare_observer
from uwv_wire.codec import wire as cdr


class ObserverNode(UwvNode):
    NODE_NAME = graph.OBSERVER

    def __init__(self) -> None:
        super().__init__(graph.OBSERVER)
        ctrl = declare_controller(self, 'bs | abs | nlpd | anlpd | module:Class (selects the gain set)')
        spec = declare_observer(self)
        doc = declare_groups(self, ('vehicle', 'observer'), observer=spec)
        nominal = VehicleParams.from_mapping(sub_mapping(doc, 'vehicle', ''))
        self.observer = make_observer(spec, sub_mapping(doc, 'observer', ''), ctrl, nominal.packed)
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
        self.latest_wrench = w
        self.process()

    def process(self) -> None:
        while self.odom:
            ns = min(self.odom)
            if self.prev_ns is None:
                tau, dt = np.zeros(6), 0.01
            elif self.prev_ns in self.wrench:
                tau, dt = self.wrench[self.prev_ns], (ns - self.prev_ns) * 1e-9
            elif len(self.odom) > 1:  # a newer measurement is waiting: go on with what we have
                tau, dt = self.latest_wrench, (ns - self.prev_ns) * 1e-9
                self.missing_wrench += 1
                self.get_logger().warning(f'wrench for {self.prev_ns * 1e-9:.3f} s missing; used the latest '
                                          f'({self.missing_wrench} so far)', throttle_duration_sec=1.0)
            else:
                return
            eta, nu = self.odom.pop(ns)
            out = self.observer.update(eta, nu, tau, dt)
            self.pub_d.publish(cdr.write_wrench(ns, out.force, cv.WORLD))
            self.pub_gains.publish(cdr.write_gains(np.concatenate([out.k1, out.k2])))
            for old in [s for s in self.wrench if s < ns - 10 * 10_000_000]:
                del self.wrench[old]
            self.prev_ns = ns


def main(args=None) -> None:
    run(ObserverNode, args)


if __name__ == '__main__':
    main()
