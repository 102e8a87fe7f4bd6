"""The paper's experiments in process, with sensor noise: the acceptance criteria of the core.

Tolerances are the acceptance list of the core issue; the numbers come from the default
params (seed 1).
"""

import numpy as np
import pytest

from uwv_analysis.paper_data import PAPER
from uwv_sim.batch import paper_rows

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def table():
    return {(r['scenario'], r['controller']): r for r in paper_rows()}


@pytest.mark.parametrize('scenario', ['parametric', 'load_drop'])
def test_observer_cuts_depth_rmse_by_four(table, scenario):
    assert table[scenario, 'abs']['rmse_z_m'] <= table[scenario, 'bs']['rmse_z_m'] / 4
    assert table[scenario, 'anlpd']['rmse_z_m'] <= table[scenario, 'nlpd']['rmse_z_m'] / 4


def test_parametric_depth_offsets(table):
    """+100 % floatability: the nominal laws hold an offset, the adaptive ones do not."""
    for c in ('bs', 'nlpd'):
        assert abs(table['parametric', c]['hold_offset_z_m']) > 0.01
    for c in ('abs', 'anlpd'):
        assert abs(table['parametric', c]['hold_offset_z_m']) < 0.002


@pytest.mark.parametrize('scenario', ['nominal', 'parametric', 'load_drop'])
@pytest.mark.parametrize('adaptive, nominal', [('abs', 'bs'), ('anlpd', 'nlpd')])
@pytest.mark.parametrize('key', ['int_z', 'int_psi'])
def test_int_ratio_adaptive_over_nominal(table, scenario, adaptive, nominal, key):
    q = table[scenario, adaptive][key] / table[scenario, nominal][key]
    assert 0.8 <= q <= 1.3


@pytest.mark.parametrize('controller', ['bs', 'abs', 'nlpd', 'anlpd'])
def test_nominal_int_z_matches_tables_7_8(table, controller):
    ours = table['nominal', controller]['int_z']
    assert ours == pytest.approx(PAPER['nominal'][controller][2], rel=0.25)


def test_all_finite(table):
    for r in table.values():
        assert np.isfinite([r['rmse_z_m'], r['rmse_psi_deg'], r['int_z'], r['int_psi']]).all()
