"""``uwv-controller``: BS, ABS, NLPD or ANLPD (``controller:=...``) as a node.

For step t_k it waits for ``/uwv/odom`` and ``/uwv/reference`` stamped t_k and, for the
adaptive laws, ``/uwv/disturbance_estimate`` stamped t_k; then it publishes the body wrench
on ``/uwv/wrench_cmd`` and the earth-fixed output tau_eta on ``/uwv/controller/tau_eta``
(for the INT metric), both stamped t_k. The estimate arrives as the force M_eta d_hat and is
turned back into d_hat with the nominal M_eta at the same measured state. If a later step's
odometry is already waiting, a step missing an input goes ahead with the latest one known
(realtime mode only ever needs this). Before the first reference (realtime, the trajectory not
yet there) only the odometry of the last 0.1 s is kept, and at the first reference the steps
before its stamp are dropped (the trajectory starts there): no backlog of stale steps, no burst
of commands for them when the reference comes.

``disturbance_timeout`` (s of stamp time, default 0.1; adaptive laws): a step that has to go
without its own estimate goes with the latest one only while that is at most this old. An
observer that stalls (hung, starved of CPU, its link lost) therefore stops the commands, and
the drivers' failsafe the thrusters, instead of the loop going on with a frozen d_hat: after a
load drop that is a push the vehicle no longer needs. It logs the stop once and the resumption
once. In lockstep every step waits for its own estimate, so this never applies there.

``reference_timeout`` (s of stamp time, default 0.1; every law): the same rule for the
reference. A step without its own reference goes with the newest one only while that is at
most this old. A trajectory that stalls, or a link from it that Fast DDS stops serving (seen
after the controller itself was stopped for 3 s: the estimator's and observer's writers
delivered again, the trajectory's never did), stops the commands instead of the loop tracking
a frozen set point with its velocity and acceleration. The newest reference is the one with
the latest stamp, not the last to arrive (a trajectory catching up after a stall sends old
steps last). Stops and resumptions are logged once each, whichever input caused them.

The adaptation (K_hat, Eqs. 50 and 67) integrates over the time since the previous command,
but never over more than one control period (``scenario.control_period``): after a gap (the
sensors silent, the observer stalled) it learns from the step it saw, not from the time the
vehicle was not commanded (a 1.5 s gap would have added 150 periods' worth at once, and
K_hat never comes down).
"""

from __future__ import annotations

import numpy as np

from uwv_control.controllers import make_controller
from uwv_dynamics.model import VehicleParams, disturbance_from_force
from uwv_dynamics.validation import sub_mapping
from uwv_ros import conversions as cv
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import REFERENCE_TIMEOUT_S, control_period, declare_controller, declare_groups, declare_timeout_ns
from uwv_wire.codec import wire as cdr

NO_REF_WINDOW_NS = 100_000_000  # [ns] before the first reference: the odometry kept waiting for one
# [ns] a step stamped this far after the node's clock was not sampled by a clock in step with
# it: said with a stale reference (the trajectory's references follow the node's clock)
CLOCK_LEAD_NS = 50_000_000


def adaptation_dt(prev_ns: int | None, ns: int, period_ns: int) -> float:
    """The time step of the adaptation at step ``ns`` [s]: the time since the previous
    command, at most one control period (the first step: one period)."""
    if prev_ns is None:
        return period_ns * 1e-9
    return min(ns - prev_ns, period_ns) * 1e-9


class ControllerNode(UwvNode):
    NODE_NAME = graph.CONTROLLER

    def __init__(self) -> None:
        super().__init__(graph.CONTROLLER)
        name = declare_controller(self, 'bs | abs | nlpd | anlpd | a plugin, module:Class')
        doc = declare_groups(self, ('vehicle', 'controller', 'scenario'), controller=name)
        self.period_ns = int(round(control_period(doc) * 1e9))
        self.dist_timeout_ns = declare_timeout_ns(self, 'disturbance_timeout',
                                                  'adaptive laws: seconds the latest disturbance estimate may '
                                                  'stand in for a missing one before the commands stop', 0.1)
        self.ref_timeout_ns = declare_timeout_ns(self, 'reference_timeout',
                                                 'seconds the latest reference may stand in for a missing one '
                                                 'before the commands stop', REFERENCE_TIMEOUT_S)
        self.nominal = VehicleParams.from_mapping(sub_mapping(doc, 'vehicle', ''))
        self.law = make_controller(name, sub_mapping(doc, 'controller', ''), self.nominal.packed)
        # load the compiled kernels now, not in the first control cycle
        z = np.zeros(6)
        self.law.step(z, z, z, z, z, z, 0.01)
        disturbance_from_force(z, z, z, self.nominal.packed)
        self.law.reset()
        self.pub_cmd = self.graph_publisher('/uwv/wrench_cmd')
        self.pub_tau_eta = self.graph_publisher('/uwv/controller/tau_eta')
        self.graph_subscription('/uwv/odom', self.on_odom, raw=True)
        self.graph_subscription('/uwv/reference', self.on_ref, raw=True)
        if self.law.uses_disturbance:
            self.graph_subscription('/uwv/disturbance_estimate', self.on_dist, raw=True)
        self.odom: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.ref: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.dist: dict[int, np.ndarray] = {}
        self.latest_ref = None
        self.latest_ref_ns: int | None = None  # the stamp of the newest reference
        self.latest_dist = np.zeros(6)
        self.latest_dist_ns: int | None = None  # the stamp of the newest estimate
        self.first_ns: int | None = None  # the first step taken or skipped (the estimate's grace)
        self.stopped = False  # the commands are stopped for a stale estimate or reference
        self.stale_steps = 0  # the steps without a command in the current such episode
        self.prev_ns: int | None = None
        self.skipped = 0  # steps dropped while there was no reference yet

    def live_groups(self):
        """The running law's gains (``controller.<law>.*``) are taken while it runs: checked
        as at the start, applied between two steps, the law's state (K_hat) kept."""
        from uwv_dynamics.schema import build
        from uwv_ros.live import gains

        cls = type(self.law)
        where = f'controller.{cls.NAME}'
        return (gains(self, where, lambda values: build(cls.Gains, values, where), self.law.set_gains,
                      cls.START_ONLY),)

    def on_odom(self, msg) -> None:
        parsed = self.parse(cdr.odometry, msg)
        if parsed is None:
            return
        ns, eta, nu = parsed
        if self.prev_ns is None or ns > self.prev_ns:
            self.odom[ns] = (eta, nu)
            self.process()

    def on_ref(self, msg) -> None:
        parsed = self.parse(cdr.reference, msg)
        if parsed is None:
            return
        ns, p, v, a = parsed
        if self.latest_ref is None:  # the trajectory starts here: no reference will come for an older step
            older = [s for s in self.odom if s < ns]
            for old in older:
                del self.odom[old]
                self.dist.pop(old, None)
            self.skipped += len(older)
            if older:  # realtime: the estimator began a step or two before the trajectory
                self.get_logger().info(f'the first reference is for t = {ns * 1e-9:.2f} s: '
                                       f'{len(older)} earlier odometry step(s) without one skipped')
            elif self.odom and (behind := max(self.odom) - ns) > self.ref_timeout_ns:
                # it came late (in CI once 0.3 s after its step, with every step before it already
                # dropped as "no reference yet"): the waiting steps then go without a command until
                # their own references come (the reference_timeout guard), never a backlog at once
                self.get_logger().warning(f'the first reference is for t = {ns * 1e-9:.2f} s, '
                                          f'{behind * 1e-9:.3f} s before the newest odometry step: it came late')
        self.ref[ns] = (p, v, a)
        if self.latest_ref_ns is None or ns >= self.latest_ref_ns:
            self.latest_ref, self.latest_ref_ns = (p, v, a), ns
        self.process()

    def on_dist(self, msg) -> None:
        parsed = self.parse(cdr.wrench_stamped, msg, '/uwv/disturbance_estimate')
        if parsed is None:
            return
        ns, f = parsed
        self.dist[ns] = f
        if self.latest_dist_ns is None or ns >= self.latest_dist_ns:
            self.latest_dist, self.latest_dist_ns = f, ns
        self.process()

    def _stale_inputs(self, ns: int, own_ref: bool, own_dist: bool) -> str | None:
        """Why step ``ns`` must not go with the latest reference or estimate in place of its
        own (None: it may, or it has both)."""
        if not own_ref and ns - self.latest_ref_ns > self.ref_timeout_ns:
            why = (f'the newest /uwv/reference is {(ns - self.latest_ref_ns) * 1e-9:.3f} s old '
                   f'(reference_timeout {self.ref_timeout_ns * 1e-9:g} s)')
            lead = ns - self.get_clock().now().nanoseconds
            if lead > CLOCK_LEAD_NS:  # the drivers' clock ahead of this computer's: no reference will come
                why += (f'; the step is stamped {lead * 1e-9:.3f} s ahead of this node\'s clock, which the '
                        'trajectory follows: are the drivers\' clock and this computer\'s synchronised (chrony, PTP)?')
            return why
        if not own_dist:
            why = self._stale_estimate(ns)
            if why is not None:
                return f'{why} (disturbance_timeout {self.dist_timeout_ns * 1e-9:g} s)'
        return None

    def _stale_estimate(self, ns: int) -> str | None:
        """Why step ``ns``, which has no estimate of its own, must not go with the latest one
        (None: it may). From the first step the observer has the timeout's grace."""
        if self.latest_dist_ns is None:
            if ns - self.first_ns <= self.dist_timeout_ns:
                return None
            return f'no /uwv/disturbance_estimate in the {(ns - self.first_ns) * 1e-9:.3f} s since the first step'
        if ns - self.latest_dist_ns > self.dist_timeout_ns:
            return f'the newest /uwv/disturbance_estimate is {(ns - self.latest_dist_ns) * 1e-9:.3f} s old'
        return None

    def process(self) -> None:
        if self.latest_ref is None and len(self.odom) > 1:
            # nothing to track yet (realtime, the trajectory not there): keep only the steps of
            # the last NO_REF_WINDOW (their references may still come), so the first command,
            # when a reference comes, is for a current step, not the first of a backlog sent at once
            newest = max(self.odom)
            stale = [s for s in self.odom if s < newest - NO_REF_WINDOW_NS]
            for old in stale:
                del self.odom[old]
                self.dist.pop(old, None)
            if stale:
                self.skipped += len(stale)
                self.get_logger().warning(f'no reference yet: {self.skipped} steps skipped so far',
                                          throttle_duration_sec=1.0)
        while self.odom:
            ns = min(self.odom)
            need_d = self.law.uses_disturbance
            complete = ns in self.ref and (not need_d or ns in self.dist)
            if not complete and not (len(self.odom) > 1 and self.latest_ref is not None):
                return
            eta, nu = self.odom.pop(ns)
            own_ref = self.ref.pop(ns, None)
            if self.first_ns is None:
                self.first_ns = ns
            force = self.dist.pop(ns, None) if need_d else None
            # a later step waits: go with the latest reference and estimate, if fresh
            why = self._stale_inputs(ns, own_ref is not None, not need_d or force is not None)
            if why is not None:
                if not self.stopped:
                    self.get_logger().error(f'commands stopped: {why}')
                self.stopped = True
                self.stale_steps += 1
                continue
            if self.stopped:
                self.stopped = False
                self.get_logger().info(f'commands resumed at t = {ns * 1e-9:.2f} s '
                                       f'({self.stale_steps} step(s) without a command)')
                self.stale_steps = 0
            p, v, a = own_ref if own_ref is not None else self.latest_ref
            d_hat = np.zeros(6)
            if need_d:
                d_hat = disturbance_from_force(eta, nu, self.latest_dist if force is None else force,
                                               self.nominal.packed)
            out = self.law.step(eta, nu, p, v, a, d_hat, adaptation_dt(self.prev_ns, ns, self.period_ns))
            self.pub_cmd.publish(cdr.write_wrench(ns, out.tau, cv.BODY))
            self.pub_tau_eta.publish(cdr.write_wrench(ns, out.tau_eta, cv.WORLD))
            self.prev_ns = ns
            for d in (self.ref, self.dist):
                for old in [s for s in d if s < ns]:
                    del d[old]


def main(args=None) -> None:
    run(ControllerNode, args)


if __name__ == '__main__':
    main()
