"""Vehicle parameters: every bad value raises ConfigError naming the key."""

import math

import pytest

from test.conftest import PARAMS
from uwv_dynamics import ConfigError, VehicleParams, load_params_file


def base():
    return dict(load_params_file(PARAMS / 'vehicle.yaml')['vehicle'])


@pytest.mark.parametrize(
    'key, value, match',
    [
        ('added_mass', [13.0, 23.0, 37.0, 0.45, 0.80], r'vehicle\.added_mass: expected 6 numbers, got 5'),
        ('mass', -28.0, r'vehicle\.mass: expected a number > 0'),
        ('mass', 'heavy', r'vehicle\.mass: expected a finite number'),
        ('inertia', [0.7, 0.0, 0.0, 0.0, -1.3, 0.0, 0.0, 0.0, 1.2], r'vehicle\.inertia: expected a positive definite'),
        ('inertia', [0.7, 0.1, 0.0, 0.0, 1.3, 0.0, 0.0, 0.0, 1.2], r'vehicle\.inertia: expected a symmetric'),
        ('damping_linear', [12.0, 17.0, math.nan, 0.26, 0.61, 0.72], r'vehicle\.damping_linear: expected finite'),
        ('damping_quadratic', [124.0, 169.0, -206.0, 2.6, 6.1, 7.2],
         r'vehicle\.damping_quadratic: expected every entry >= 0'),
        ('r_b', [0.0, -0.03], r'vehicle\.r_b: expected 3 numbers'),
        ('buoyancy', True, r'vehicle\.buoyancy: expected a finite number'),
        ('bouyancy', 285.7, r'vehicle\.bouyancy: unknown parameter'),
    ],
)
def test_bad_vehicle_parameter_names_the_key(key, value, match):
    d = base()
    d[key] = value
    with pytest.raises(ConfigError, match=match):
        VehicleParams.from_mapping(d)


def test_missing_key_is_named():
    d = base()
    del d['added_mass']
    with pytest.raises(ConfigError, match=r'vehicle\.added_mass: missing required parameter'):
        VehicleParams.from_mapping(d)


def test_negative_added_mass_that_would_break_spd_is_rejected():
    """M = M_RB + M_A is positive definite for valid parts; a negative added mass (the sign
    error docs/reference/vehicle_params.md warns of) is rejected before it can break that."""
    d = base()
    d['added_mass'] = [13.0, 23.0, -70.0, 0.45, 0.80, 0.60]
    with pytest.raises(ConfigError, match=r'vehicle\.added_mass: expected every entry >= 0'):
        VehicleParams.from_mapping(d)


def test_non_spd_mass_matrix_is_rejected():
    """The whole-M check, reached by building the dataclass with an indefinite tensor."""
    import numpy as np

    v = VehicleParams.from_mapping(base())
    with pytest.raises(ConfigError, match=r'vehicle\.inertia: expected a positive definite'):
        v.replaced(inertia=np.diag([0.7, 1.3, -1.2]))


def test_params_file_must_be_ros_params(tmp_path):
    p = tmp_path / 'x.yaml'
    p.write_text('vehicle:\n  mass: 1.0\n')
    with pytest.raises(ConfigError, match='ros__parameters'):
        load_params_file(p)
    p.write_text(':\n - [')
    with pytest.raises(ConfigError, match='not valid YAML'):
        load_params_file(p)
    with pytest.raises(ConfigError, match='not found'):
        load_params_file(tmp_path / 'missing.yaml')


@pytest.mark.parametrize('value, expected', [(1, 1.0), (0.05, 0.05), ('2.5', 2.5), (' 3 ', 3.0), (1e9, 1e9)])
def test_a_duration_is_a_finite_number_of_seconds_above_zero(value, expected):
    import numpy as np

    from uwv_dynamics.validation import as_seconds

    assert as_seconds(value, 'timeout') == expected
    assert as_seconds(np.float64(expected), 'timeout') == expected


@pytest.mark.parametrize('value', [0, 0.0, -1, math.nan, math.inf, 'inf', 'nan', '0', 'abc', '', True, None, [1]])
def test_a_bad_duration_is_named_with_what_was_given(value):
    from uwv_dynamics.validation import as_seconds

    with pytest.raises(ConfigError) as err:
        as_seconds(value, 'scenario.timeout')
    assert str(err.value) == f'scenario.timeout: expected a number of seconds > 0, got {value!r}'


def test_the_fast_yaml_parser_reads_every_params_file_as_pyyaml_does():
    """safe_load uses libyaml's parser (about 9x faster): it must give the same documents as
    yaml.safe_load for every params file and the examples, floats and their exact values
    included, and the wheels must have it (else the speed-up is silently gone)."""
    import yaml

    from test.conftest import ROOT
    from uwv_dynamics.paramfile import _LOADER, safe_load

    assert issubclass(_LOADER, yaml.CSafeLoader)
    files = sorted(PARAMS.glob('*.yaml')) + sorted((ROOT / 'examples').rglob('*.yaml'))
    assert len(files) >= 10
    for f in files:
        text = f.read_text()
        assert safe_load(text) == yaml.safe_load(text), f
    odd = 'a: [.5, -0.0, 0x1f, 1_000, ~, yes, "x: y", 2026-12-16, 2.0e-4]\n'
    assert repr(safe_load(odd)) == repr(yaml.safe_load(odd))


def test_numbers_in_exponent_form_are_floats_as_rcl_reads_them():
    """YAML 1.2's 1e-9 and 1.0e5 (PyYAML's YAML 1.1 rule wants a point and a signed exponent,
    and gave strings): floats, as rcl's parser gives the nodes; quoted, still strings."""
    from uwv_dynamics.paramfile import safe_load

    got = safe_load('a: [1e-9, 1.0e5, 1E3, -3e+2, .5e1, "1e3", x1e3]\n')['a']
    assert got[:5] == [1e-9, 1.0e5, 1000.0, -300.0, 5.0] and all(type(v) is float for v in got[:5])
    assert got[5:] == ['1e3', 'x1e3']
