"""Observer plugins (uwv_observer.registry): the worked example, examples/linear_eso.py."""

from __future__ import annotations

import numpy as np
import pytest

from uwv_dynamics.errors import ConfigError
from uwv_observer.agsta_eso import AgstaEso
from uwv_observer.base import Observer
from uwv_observer.registry import observer_class
from uwv_sim import load_case, run_case

from ..conftest import ROOT

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = pytest.mark.background

LESO = 'linear_eso:LinearEso'


@pytest.fixture
def examples(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / 'examples'))


class NoName(Observer):
    pass


class TakesATableName(Observer):
    NAME = 'abs'


def test_names_resolve_and_bad_ones_are_errors_naming_the_parameter(examples):
    assert observer_class('agsta_eso') is AgstaEso
    assert observer_class(LESO).NAME == 'leso'
    for spec, text in (('kalman', 'observer: unknown observer'),
                       ('no_such_module:X', "cannot import 'no_such_module'"),
                       ('numpy:ndarray', 'is not a subclass of uwv_observer.base.Observer'),
                       (f'{__name__}:NoName', 'needs a NAME'),
                       (f'{__name__}:TakesATableName', 'not one of abs, anlpd')):
        with pytest.raises(ConfigError, match=text):
            observer_class(spec)


def test_a_plugins_gains_are_validated_naming_the_key(examples):
    with pytest.raises(ConfigError, match=r'observer\.leso\.omega: expected 6 numbers'):
        load_case('nominal', 'abs', observer=LESO, overrides={'observer': {'leso': {'omega': [1.0, 2.0]}}})
    with pytest.raises(ConfigError, match=r'observer\.leso\.omgea: unknown parameter'):
        load_case('nominal', 'abs', observer=LESO, overrides={'observer': {'leso': {'omgea': [1.0] * 6}}})
    with pytest.raises(ConfigError, match=r'observer\.kalman: unknown parameter'):  # a group nobody reads
        load_case('nominal', 'abs', overrides={'observer': {'kalman': {'q': [1.0]}}})
    case = load_case('nominal', 'abs', observer=LESO, overrides={'observer': {'leso': {'omega': [3.0] * 6}}})
    np.testing.assert_array_equal(case.make_observer().gains.omega, [3.0] * 6)


@pytest.mark.parametrize('spec', ['agsta_eso', LESO])
def test_every_observer_recovers_a_constant_force(examples, spec):
    """The vehicle at rest under the nominal model's trim wrench, with 11 N more buoyancy in
    the true plant: the estimate of the force converges to -11 N (up in NED)."""
    from uwv_observer.registry import make_observer
    from uwv_sim.plant import ThrusterArrays, plant_advance

    case = load_case('nominal', 'abs', observer=spec)
    vehicle = case.nominal
    obs = make_observer(spec, case.gains['observer'], 'abs', vehicle.packed)
    true = vehicle.replaced(buoyancy=vehicle.buoyancy + 11.0)
    x, f = np.zeros(12), np.zeros(6)
    tau_hold = np.array([0.0, 0.0, vehicle.net_buoyancy, 0.0, 0.0, 0.0])
    thr = ThrusterArrays(np.eye(6), -np.full(6, 1e3), np.full(6, 1e3), 0.0, 0.0,
                         np.concatenate([np.ones(6), np.zeros(7)]))
    for _ in range(300):
        out = obs.update(x[:6].copy(), x[6:].copy(), tau_hold, 0.01)
        plant_advance(x, f, tau_hold, 10, 0.001, true.packed, thr, np.zeros(3), np.zeros(5), np.zeros(6), np.ones(6))
    assert out.force[2] == pytest.approx(-11.0, abs=0.05 * 11.0)


def test_the_linear_eso_feeds_the_adaptive_law_in_the_parametric_case(examples):
    """Parametric, ABS with the linear ESO instead of the AGSTA-ESO: the estimate follows the
    true disturbance (RMSE of M_eta (d_hat - d) under 3 N in depth; 1.9 N measured, the
    AGSTA-ESO 2.0 N) and the 0.30 m hold has no offset (BS: -27.6 mm)."""
    r = run_case(load_case('parametric', 'abs', observer=LESO))
    m = r.metrics()
    assert m['est_rmse_z_n'] < 3.0
    hold = (r.t >= 17.0) & (r.t < 32.0)
    assert abs(np.mean(r.eta_true[hold, 2] - r.eta_d[hold, 2])) < 2e-3
    np.testing.assert_array_equal(r.k1[-1], 2.0 * np.array([4.0, 4.0, 8.0, 4.0, 4.0, 8.0]))  # its fixed gains
