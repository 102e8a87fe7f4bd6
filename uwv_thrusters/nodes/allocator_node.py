"""``uwv-allocator``: body wrench -> thruster forces within limits.

For each ``/uwv/wrench_cmd`` it publishes the per-thruster forces on ``/uwv/thrusters/cmd``
(``effort`` [N], names from ``thrusters.names``) and the wrench they produce on
``/uwv/wrench_allocated``, both with the command's stamp.
"""

from __future__ import annotations

import numpy as np

from uwv_dynamics.validation import sub_mapping
from uwv_ros import conversions as cv
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import declare_groups
from uwv_thrusters.allocation import Allocator, ThrusterConfig
from uwv_wire.codec import wire as cdr


class AllocatorNode(UwvNode):
    NODE_NAME = graph.ALLOCATOR

    def __init__(self) -> None:
        super().__init__(graph.ALLOCATOR)
        doc = declare_groups(self, ('thrusters',))
        self.config = ThrusterConfig.from_mapping(sub_mapping(doc, 'thrusters', ''))
        self.allocator = Allocator(self.config)
        self.allocator.allocate(np.zeros(6))  # load the compiled kernels now
        self.pub_cmd = self.graph_publisher('/uwv/thrusters/cmd')
        self.pub_alloc = self.graph_publisher('/uwv/wrench_allocated')
        self.graph_subscription('/uwv/wrench_cmd', self.on_wrench, raw=True)

    def on_wrench(self, msg) -> None:
        parsed = self.parse(cdr.wrench_stamped, msg, '/uwv/wrench_cmd')
        if parsed is None:
            return
        ns, tau = parsed
        f, w = self.allocator.allocate(tau)
        # the command first: the simulator waits for it; the observer needs the wrench only
        # at the next step (it waits for the matching stamp)
        self.pub_cmd.publish(cdr.write_joint_efforts(ns, self.config.names, f))
        self.pub_alloc.publish(cdr.write_wrench(ns, w, cv.BODY))


def main(args=None) -> None:
    run(AllocatorNode, args)


if __name__ == '__main__':
    main()
