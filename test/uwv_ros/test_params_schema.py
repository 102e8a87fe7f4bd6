"""The params schema round trip (issue 8): every key of params/*.yaml is declared for the
nodes, and every declared key is read by the core (a bad value there is an error naming it)."""

from __future__ import annotations

import pytest

pytest.importorskip('rclpy')

from uwv_control.registry import CONTROLLERS  # noqa: E402
from uwv_dynamics.errors import ConfigError  # noqa: E402
from uwv_dynamics.paramfile import load_params_file, merge  # noqa: E402
from uwv_ros.params import _nest, full_schema  # noqa: E402
from uwv_sim.realism import realism_entries  # noqa: E402
from uwv_sim.scenarios import PARAMS_DIR, load_case  # noqa: E402


def _flat(d, prefix=''):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flat(v, f'{prefix}{k}.')
        else:
            yield f'{prefix}{k}'


def _set(doc: dict, key: str, value) -> dict:
    """doc with one dotted key set (a new mapping; doc is left as it is)."""
    return merge(doc, _nest({key: value}))


def test_every_key_of_the_params_files_is_declared():
    schema = full_schema(extra=realism_entries())
    for f in sorted(PARAMS_DIR.glob('*.yaml')):
        for key in _flat(load_params_file(f)):
            assert key in schema, f'{f.name}: {key} is not declared for the nodes'


def test_every_declared_key_is_read_by_the_core(tmp_path):
    """Set each declared key to a value of the wrong type: loading a case must fail naming it."""
    schema = full_schema(extra=realism_entries())
    doc = merge(load_params_file(PARAMS_DIR / 'vehicle.yaml'), load_params_file(PARAMS_DIR / 'gains.yaml'))
    for key in schema:
        group = key.split('.')[0]
        controller = 'anlpd'
        if group == 'controller' and key.count('.') == 2:
            controller = key.split('.')[1]
        elif group == 'observer':
            controller = 'bs' if key.split('.')[1] == 'abs' else 'anlpd'
        assert controller in CONTROLLERS
        base = doc
        if group == 'trajectory':  # a way-point group needs both lists: give it valid ones first
            dof = key.split('.')[1]
            base = _set(_set(doc, f'trajectory.{dof}.times', [0.0, 1.0]), f'trajectory.{dof}.values', [0.0, 0.0])
        if group == 'events':  # an event group needs all its lists: give it valid ones first
            kind = key.split('.')[1]
            valid = {'wrench': {'start': [1.0], 'end': [2.0], 'value': [0.0] * 6},
                     'thruster': {'name': ['V1'], 'start': [1.0], 'end': [2.0], 'efficiency': [0.5]}}[kind]
            for k, v in valid.items():
                base = _set(base, f'events.{kind}.{k}', v)
        if group == 'esc':  # the ESC group needs its one required list: the shipped file's first
            base = merge(base, load_params_file(PARAMS_DIR / 'esc.yaml'))
        bad = _set(base, key, {'not': 'a value'})
        with pytest.raises(ConfigError) as err:
            load_case('parametric', controller, overrides=bad)
        assert key in str(err.value).split(': ')[0], (key, str(err.value))
