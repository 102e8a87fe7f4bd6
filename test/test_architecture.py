"""The layers of docs/design.md section 2, checked on the source tree.

* No import cycle between the packages (a package's ``nodes`` sub-package is a unit of its
  own: the node layer sits on the ROS layer, which sits on the core).
* The vehicle side (the observer, controller and allocator nodes and the shared ROS layer)
  imports nothing from the simulator or the analysis: it must install and run on a vehicle
  without them. Checked twice: statically on the sources, and by importing the node modules
  in an interpreter where ``uwv_sim`` and ``uwv_analysis`` cannot be imported.
* No package holds more than 30 % of the lines.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.name for p in ROOT.iterdir()
                  if p.is_dir() and p.name.startswith('uwv_') and (p / '__init__.py').exists())
VEHICLE_SIDE = ['uwv_estimation.nodes.estimator_node', 'uwv_observer.nodes.observer_node',
                'uwv_control.nodes.controller_node',
                'uwv_thrusters.nodes.allocator_node', 'uwv_thrusters.nodes.pwm_node',
                'uwv_ros.node', 'uwv_ros.params', 'uwv_ros.graph',
                'uwv_ros.conversions']
SIM_SIDE = ('uwv_sim', 'uwv_analysis', 'uwv_bringup')


def _module_of(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix('')
    parts = rel.parts[:-1] if rel.name == '__init__' else rel.parts
    return '.'.join(parts)


def _imports(path: Path) -> set[str]:
    """Absolute names of the uwv modules a file imports (relative imports resolved)."""
    tree = ast.parse(path.read_text())
    mod = _module_of(path)
    pkg = mod if path.name == '__init__.py' else mod.rpartition('.')[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split('.')
                base = base[: len(base) - (node.level - 1)]
                name = '.'.join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ''
            out.add(name)
            out.update(f'{name}.{a.name}' for a in node.names)
    return {n for n in out if n.split('.')[0] in PACKAGES}


def _sources():
    for pkg in PACKAGES:
        yield from (ROOT / pkg).rglob('*.py')


def _unit(module: str) -> str:
    parts = module.split('.')
    return '.'.join(parts[:2]) if len(parts) > 1 and parts[1] == 'nodes' else parts[0]


def test_no_import_cycle_between_packages():
    graph: dict[str, set[str]] = {}
    for f in _sources():
        src = _unit(_module_of(f))
        graph.setdefault(src, set()).update({_unit(n) for n in _imports(f)} - {src})
    for deps in list(graph.values()):
        for d in deps:
            graph.setdefault(d, set())
    seen: dict[str, int] = {}

    def visit(n: str, stack: list[str]) -> None:
        seen[n] = 1
        for m in sorted(graph[n]):
            if seen.get(m) == 1:
                pytest.fail('import cycle: ' + ' -> '.join(stack[stack.index(m):] + [m]))
            if m not in seen:
                visit(m, stack + [m])
        seen[n] = 2

    for p in sorted(graph):
        if p not in seen:
            visit(p, [p])


def test_vehicle_side_never_imports_the_simulator_or_the_analysis_statically():
    bad = []
    for f in _sources():
        mod = _module_of(f)
        if mod.startswith('uwv_ros') or mod in VEHICLE_SIDE:
            bad += [(mod, n) for n in _imports(f) if n.split('.')[0] in SIM_SIDE]
    assert not bad, bad


def test_vehicle_side_node_modules_import_without_the_simulator():
    pytest.importorskip('rclpy')
    code = ('import sys\n'
            f'for m in {SIM_SIDE!r}: sys.modules[m] = None\n'
            'import importlib\n'
            f'for m in {VEHICLE_SIDE!r}: importlib.import_module(m)\n'
            'print("ok")\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stderr


def test_no_package_holds_more_than_30_percent_of_the_lines():
    lines = {p: sum(len(f.read_text().splitlines()) for f in (ROOT / p).rglob('*.py')) for p in PACKAGES}
    total = sum(lines.values())
    biggest = max(lines, key=lines.get)
    assert lines[biggest] / total <= 0.30, {p: f'{n / total:.0%}' for p, n in lines.items()}
