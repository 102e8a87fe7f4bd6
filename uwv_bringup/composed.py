"""Composed mode: several uwv nodes in one process, as ROS 2 composes components.

    python -m uwv_bringup.composed MODULE[,MODULE...] NODE_ARGS_JSON [--ros-args ...]

Each MODULE is a node module (``uwv_sim.nodes.sim_node``, ...); its node class is the
:class:`uwv_ros.node.UwvNode` subclass it defines. NODE_ARGS_JSON maps a node name to its own
arguments (``{"uwv_sim": ["--ros-args", "-p", "mode:=lockstep"]}``); the ``--ros-args`` after
it (params files, ``use_sim_time``, ``controller``) are every node's. The nodes share one rclpy
context and one executor; the code of each node is the same as in its own process, so a
lockstep run gives the same numbers in either mode. ``scripts/run_scenario.sh --composed``
starts the six nodes of the loop and the recorder this way (the recorder's bag is written by
a process of its own, uwv_sim.nodes.bag_pipe).
"""

from __future__ import annotations

import importlib
import json
import sys


def node_class(module_name: str):
    from uwv_ros.node import UwvNode

    module = importlib.import_module(module_name)
    found = [v for v in vars(module).values()
             if isinstance(v, type) and issubclass(v, UwvNode) and v.__module__ == module.__name__]
    if len(found) != 1:
        raise SystemExit(f'uwv_composed: {module_name}: expected one node class, found {len(found)}')
    return found[0]


def main(argv: list[str] | None = None) -> None:
    from uwv_ros.node import serve

    argv = sys.argv if argv is None else argv
    if len(argv) < 3:
        raise SystemExit(__doc__.split('\n\n')[1])
    classes = [node_class(m) for m in argv[1].split(',')]
    node_args = json.loads(argv[2])
    serve(classes, [argv[0], *argv[3:]], node_args)


if __name__ == '__main__':
    main()
