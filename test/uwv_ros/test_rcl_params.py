"""A params file read by rcl's own parser before any node starts (uwv_ros.rcl_params)."""

from __future__ import annotations

import pytest

from test.conftest import ROOT
from uwv_ros.rcl_params import problem, rcl_error


def test_every_params_file_and_example_is_one_rcl_reads():
    files = sorted((ROOT / 'params').glob('*.yaml')) + sorted((ROOT / 'examples').rglob('*.yaml'))
    assert len(files) >= 10
    for f in files:
        assert rcl_error(f) is None, (f, rcl_error(f))


@pytest.mark.parametrize('text, expected', [
    # an integer among doubles, at any depth: the parameter at rcl's line named
    ('/**:\n  ros__parameters:\n    sensors:\n      imu:\n        mount_rpy: [3.141592653589793, 0, 0]\n',
     "sensors.imu.mount_rpy: ROS 2 cannot read this params file (Sequence should be of same type. Value type "
     "'integer' do not belong at line_num 5): every entry of a list must be of one type (write 0.0, not 0, among "
     'numbers with a point)'),
    ('/**:\n  ros__parameters:\n    thrusters:\n      names: [T1, T2]\n      force_max:\n        - 51.5\n'
     '        - 40\n',
     "thrusters.force_max: ROS 2 cannot read this params file (Sequence should be of same type. Value type "
     "'integer' do not belong at line_num 7)"),
    ('uwv_sim:\n  ros__parameters:\n    estimator:\n      accel_std: 2.0\n    vehicle:\n      r_g: [0, 0.0, 0.0]\n',
     "vehicle.r_g: ROS 2 cannot read this params file (Sequence should be of same type. Value type 'double' do not "
     'belong at line_num 6)'),
])
def test_what_rcl_refuses_is_one_line_naming_the_parameter(tmp_path, text, expected):
    f = tmp_path / 'mine.yaml'
    f.write_text(text)
    why = problem(f)
    assert why is not None and why.startswith(expected), why
    assert '\n' not in why and '/project/src' not in why


def test_what_rcl_reads_passes(tmp_path):
    """Lists of one type, exponents without a point (YAML 1.2, rcl's strtod), an empty list."""
    f = tmp_path / 'fine.yaml'
    f.write_text('/**:\n  ros__parameters:\n    thrusters:\n      regularization: 1e-9\n      names: []\n'
                 '    sensors:\n      imu:\n        mount_rpy: [3.141592653589793, 0.0, 0.0]\n')
    assert problem(f) is None


def test_without_rcls_parser_library_the_check_stands_aside(tmp_path, monkeypatch):
    """A ROS 2 whose libraries are laid out otherwise: no check here (the nodes' start says what
    rcl refuses), never a traceback of the supervisor."""
    from uwv_ros import rcl_params

    def missing(name):
        raise OSError(f'{name}: cannot open shared object file')

    monkeypatch.setattr(rcl_params, '_library', missing)
    rcl_params._parser.cache_clear()
    try:
        f = tmp_path / 'mixed.yaml'
        f.write_text('/**:\n  ros__parameters:\n    sensors:\n      imu:\n        mount_rpy: [3.14, 0, 0]\n')
        assert problem(f) is None
    finally:
        rcl_params._parser.cache_clear()
