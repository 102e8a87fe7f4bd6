"""``scripts/param.sh``: a running node's parameters, read and set (``ros2 param`` without the ROS CLI).

    scripts/param.sh [--run BAG | ROS_DOMAIN_ID=N] list NODE [PREFIX]
    scripts/param.sh ... get NODE NAME
    scripts/param.sh ... set NODE NAME VALUE [NAME VALUE ...]
    scripts/param.sh ... load NODE FILE
    scripts/param.sh ... dump NODE PREFIX > FILE

NODE is a node's name: ``controller`` stands for ``/uwv/uwv_controller`` (and so for
``observer``, ``estimator``, ...; ``imu_rep103`` for the bridge ``/uwv_imu_rep103``), the one
node of that name on the graph; a name with a ``/`` is taken as it is. ``--run BAG``
reaches the run that records BAG (``run_scenario.sh``'s runs are on a domain and in a DDS
partition of their own; ``<BAG>.logs/run.json`` says which); without it, the nodes on
``ROS_DOMAIN_ID`` (``run_vehicle.sh``'s: the drivers' domain).

The uwv nodes take few parameters while they run: the controller the running law's gains
(``controller.<law>.*``, less ``K_hat0``), the observer the run's gain table
(``observer.abs.*`` or ``observer.anlpd.*``, less ``k1_init``). A node refuses a change of
any other one, and a value its start would refuse, with the reason; rclpy alone would answer
"successful" and change nothing. ``set`` with several pairs is one atomic call: all of them,
or none. VALUE is YAML, as in a params file (``[1.0, 2, 3]``); an integer where the node has a
double is taken as that double. ``load`` sends the entries of a params file (its ``/**`` and NODE sections)
whose values differ from the node's, in one atomic call. ``dump`` writes the values under
PREFIX as a params file (the gains tuned in the pool, for the next run's ``--params``).
Every accepted change is on ``/parameter_events``, and in the run's bag (``uwv-analyze``
lists them).

Exit 0: done; 1: the node refused (its reason on stderr); 2: a bad argument, or no such node
answering within ``--timeout`` seconds (5).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from .launch import UsageError

PROG = 'param'


def _say(msg: str) -> None:
    print(f'{PROG}: {msg}', file=sys.stderr, flush=True)


def parse_args(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog='param.sh', description=__doc__.split('\n\n')[1])
    ap.add_argument('--run', type=Path, metavar='BAG', help='the run that records BAG (its <BAG>.logs/run.json)')
    ap.add_argument('--timeout', type=float, default=5.0, help='seconds to wait for the node (5)')
    sub = ap.add_subparsers(dest='command', required=True)
    p = sub.add_parser('list', help="the node's parameters and values")
    p.add_argument('node')
    p.add_argument('prefix', nargs='?', default='')
    p = sub.add_parser('get', help='one value')
    p.add_argument('node')
    p.add_argument('name')
    p = sub.add_parser('set', help='NAME VALUE pairs, in one atomic call')
    p.add_argument('node')
    p.add_argument('pairs', nargs='+', metavar='NAME VALUE')
    p = sub.add_parser('load', help="a params file's entries for the node that differ from its values")
    p.add_argument('node')
    p.add_argument('file', type=Path)
    p = sub.add_parser('dump', help='the values under PREFIX as a params file (the tuned gains, for --params)')
    p.add_argument('node')
    p.add_argument('prefix')
    opts = ap.parse_args(argv)
    if not opts.timeout > 0:
        raise UsageError(f'--timeout: expected seconds > 0, got {opts.timeout:g}')
    if opts.command == 'set' and len(opts.pairs) % 2:
        raise UsageError(f'set: expected NAME VALUE pairs, got an odd number of words ({len(opts.pairs)})')
    if opts.command == 'load' and not opts.file.is_file():
        raise UsageError(f'load: {opts.file}: no such file')
    return opts


def find_node(node, given: str, timeout: float) -> str:
    """The full name of the node ``given`` names: a name with a ``/`` as it is; else the one
    node on the graph called ``given`` or ``uwv_<given>``, in any namespace (``controller`` is
    ``/uwv/uwv_controller``, ``imu_rep103`` the bridge ``/uwv_imu_rep103``), waited for up to
    ``timeout`` s."""
    import time

    if '/' in given:
        return given if given.startswith('/') else f'/{given}'
    wanted = {given, f'uwv_{given}'}
    end = time.monotonic() + timeout
    while True:
        found = sorted({f'{ns.rstrip("/")}/{n}' for n, ns in node.get_node_names_and_namespaces() if n in wanted})
        if len(found) == 1:
            return found[0]
        if len(found) > 1:
            raise UsageError(f'{given}: {len(found)} nodes have that name ({", ".join(found)}): give one in full')
        if time.monotonic() > end:
            raise UsageError(f'{given}: no such node on ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]} within '
                             f'{timeout:g} s (looked for {" or ".join(sorted(wanted))})')
        time.sleep(0.05)


def run_environment(bag: Path | None, env) -> None:
    """The domain and the DDS profile of the run that records ``bag`` (``run.json`` and the
    profile beside the bag), or ``ROS_DOMAIN_ID`` as it is set."""
    if bag is None:
        from .vehicle import drivers_domain

        drivers_domain(env)
        return
    logs = Path(f'{bag}.logs')
    try:
        info = json.loads((logs / 'run.json').read_text())
        domain = int(info['ros_domain_id'])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UsageError(f'--run: {logs / "run.json"}: cannot read the run\'s domain ({exc})') from None
    env['ROS_DOMAIN_ID'] = str(domain)
    profile = logs / 'fastdds_profile.xml'  # run_scenario.sh's partition of the run
    if not profile.is_file() and info.get('dds_profile'):  # run_vehicle.sh: the profile it used
        profile = Path(info['dds_profile'])
    if profile.is_file():
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = env['FASTDDS_DEFAULT_PROFILES_FILE'] = str(profile)


def _wait(future, node, timeout: float, what: str):
    import rclpy

    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise UsageError(f'{what}: no answer within {timeout:g} s')
    return future.result()


def _value(ptype: int, text: str, name: str):
    """A parameter of the node's type ``ptype`` from YAML ``text`` (an integer for a double)."""
    import yaml

    from uwv_dynamics.paramfile import safe_load

    try:
        value = safe_load(text)  # YAML as rcl reads a params file (1e-3 a number)
    except yaml.YAMLError as exc:
        raise UsageError(f'{name}: {text!r} is not a YAML value ({exc})') from None
    return _typed(ptype, value, name)


def _typed(ptype: int, value: Any, name: str):
    """A parameter of the node's declared type ``ptype`` (NOT_SET: any) holding ``value``."""
    from rcl_interfaces.msg import ParameterType as T
    from rclpy.parameter import Parameter

    def number(v):
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    if ptype == T.PARAMETER_DOUBLE and number(value):
        value = float(value)
    elif ptype == T.PARAMETER_DOUBLE_ARRAY and isinstance(value, list) and all(number(v) for v in value):
        value = [float(v) for v in value]
    want = Parameter.Type(ptype).name.lower().replace('_', ' ')
    try:
        param = Parameter(name, value=value)
    except TypeError:
        param = None
    if param is None or (ptype != T.PARAMETER_NOT_SET and param.type_.value != ptype):  # NOT_SET: dynamic typing
        raise UsageError(f'{name}: the node has a {want}, got {value!r}')
    return param


def _file_entries(path: Path, node: str) -> dict[str, Any]:
    """The ``/**`` and ``node`` sections of a params file, flat (``a.b.c``: value)."""
    import yaml

    from uwv_dynamics.paramfile import flatten, safe_load

    try:
        doc = safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise UsageError(f'load: {path}: {exc}') from None
    out: dict[str, Any] = {}
    bare = node.rsplit('/', 1)[1]
    for key in ('/**', bare, node, node.lstrip('/')):
        section = doc.get(key) if isinstance(doc, dict) else None
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            out.update(flatten(section['ros__parameters']))
    if not out:
        raise UsageError(f'load: {path}: no ros__parameters for /** or {node}')
    return out


def params_file(node: str, values: dict[str, Any]) -> str:
    """A ROS 2 params file (section ``/**``, as ``params/*.yaml``) of flat ``a.b.c: value``
    entries, with the types rcl reads back as they are (a double keeps its point: 1.0)."""
    import time

    import yaml

    from uwv_dynamics.paramfile import nest

    plain = {k: list(v) if hasattr(v, 'tolist') or isinstance(v, tuple) else v for k, v in values.items()}
    stamp = time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())
    head = f'# {node}, {stamp} (scripts/param.sh dump): give it to run_vehicle.sh --params\n'
    return head + yaml.safe_dump({'/**': {'ros__parameters': nest(plain)}}, default_flow_style=None, sort_keys=True)


def _same(a, b) -> bool:
    """Whether two parameter values are equal (arrays by their entries)."""
    seq = (list, tuple)
    if isinstance(a, seq) or hasattr(a, 'tolist') or isinstance(b, seq) or hasattr(b, 'tolist'):
        try:
            return list(a) == list(b)
        except TypeError:
            return False
    return a == b


def talk(opts) -> int:
    import rclpy
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    from uwv_dynamics.paramfile import show_value

    rclpy.init(args=['--ros-args', '--disable-rosout-logs'])
    node = rclpy.create_node(f'uwv_param_{os.getpid()}')
    try:
        try:
            opts.node = find_node(node, opts.node, opts.timeout)
        except UsageError as exc:
            raise UsageError(f'{exc}' + ('' if opts.run else '; a run_scenario.sh run: give --run BAG')) from None
        client = AsyncParameterClient(node, opts.node)
        if not client.wait_for_services(timeout_sec=opts.timeout):
            raise UsageError(f'{opts.node}: its parameter services did not answer within {opts.timeout:g} s')
        names = _wait(client.list_parameters(), node, opts.timeout, 'list').result.names

        def values(chosen: list[str]) -> list:
            got = _wait(client.get_parameters(chosen), node, opts.timeout, 'get').values if chosen else []
            return [parameter_value_to_python(v) for v in got]

        if opts.command in ('list', 'dump'):
            chosen = sorted(n for n in names if n.startswith(opts.prefix))
            if opts.command == 'list':
                for n, v in zip(chosen, values(chosen)):
                    print(f'{n}: {show_value(v)}')
                return 0
            if not chosen:
                raise UsageError(f'dump: {opts.node} has no parameter under {opts.prefix!r}')
            print(params_file(opts.node, dict(zip(chosen, values(chosen)))), end='')
            return 0
        if opts.command == 'get':
            if opts.name not in names:
                raise UsageError(f'{opts.name}: {opts.node} has no such parameter')
            print(show_value(values([opts.name])[0]))
            return 0
        if opts.command == 'set':
            wanted = dict(zip(opts.pairs[::2], opts.pairs[1::2]))
        else:
            wanted = _file_entries(opts.file, opts.node)
        unknown = sorted(n for n in wanted if n not in names)
        if unknown:
            raise UsageError(f'{unknown[0]}: {opts.node} has no such parameter')
        order = sorted(wanted)
        # the declared types (a parameter declared with a type and no value has that type, not its value's)
        types = [d.type for d in _wait(client.describe_parameters(order), node, opts.timeout, 'describe').descriptors]
        params = []
        for n, ptype in zip(order, types):
            params.append(_value(ptype, wanted[n], n) if opts.command == 'set' else _typed(ptype, wanted[n], n))
        if opts.command == 'load':  # only what differs from the node's values
            params = [p for p, v in zip(params, values(order)) if not _same(v, p.value)]
            if not params:
                print(f'{opts.node}: every value of {opts.file} is the node\'s already: nothing sent')
                return 0
        result = _wait(client.set_parameters_atomically(params), node, opts.timeout, 'set').result
        if not result.successful:
            _say(f'{opts.node} refused: {result.reason}')
            return 1
        for p in params:
            print(f'{opts.node}: {p.name} = {show_value(p.value)}')
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        opts = parse_args(argv)
        run_environment(opts.run, os.environ)
        from .vehicle import ready_for_rclpy

        ready_for_rclpy()
        return talk(opts)
    except UsageError as exc:
        _say(str(exc))
        return 2


if __name__ == '__main__':
    sys.exit(main())
