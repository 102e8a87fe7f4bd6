"""The paper's experiments in process, with sensor noise: the acceptance criteria of the core.

Tolerances are the acceptance list of the core issue; the numbers come from the default
params (seed 1).
"""

import numpy as np
import pytest

from test.conftest import once_per_run
from uwv_analysis.paper_data import PAPER
from uwv_sim.batch import paper_rows

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = [pytest.mark.slow, pytest.mark.background]


@pytest.fixture(scope='module')
def table(tmp_path_factory):
    return once_per_run(tmp_path_factory, 'paper_table',
                        lambda: {(r['scenario'], r['controller']): r for r in paper_rows()})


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


def test_fidelity_to_tables_5_8_on_the_realistic_plant(table):
    """Issue 9: the realistic plant and the retuned yaw gains reproduce the paper's table
    (docs/plant_realism.md section 6: 37 of 48 cells within x2 over seeds 1-10, and here on seed
    1): at least 36 of the 48 cells within x2, the paper's winner in at least 10 of the 12 RMSE
    rows, and the adaptive law better in depth than its partner in every scenario."""
    from uwv_analysis.report import fidelity

    f = fidelity(list(table.values()))
    assert f['cells_within'] >= 36, f['misses']
    assert f['winners'] >= 10
    for scen in ('nominal', 'parametric', 'load_drop'):
        assert table[scen, 'abs']['rmse_z_m'] < table[scen, 'bs']['rmse_z_m']
        assert table[scen, 'anlpd']['rmse_z_m'] < table[scen, 'nlpd']['rmse_z_m']


@pytest.mark.slow
def test_nominal_nlpd_holds_yaw_without_a_limit_cycle():
    """With 50 ms of thruster lag the Table 3 yaw gains limit-cycle (docs/plant_realism.md);
    the retuned ones hold 60 deg with a true-yaw RMSE within 0.1 deg over the hold (20-32 s)."""
    from uwv_sim.runner import run

    r = run('nominal', 'nlpd')
    s = (r.t >= 20.0) & (r.t < 32.0)
    e = np.degrees(r.eta_true[s, 5] - r.eta_d[s, 5])
    assert np.sqrt(np.mean(e ** 2)) <= 0.1
    paper = run('nominal', 'nlpd', overrides={'controller': {'nlpd': {'b_p': [20.0, 20.0, 20.0, 4.5, 4.5, 4.5],
                                                                      'b_d': [13.0, 13.0, 13.0, 0.2, 0.2, 0.2]}}})
    e = np.degrees(paper.eta_true[s, 5] - paper.eta_d[s, 5])
    assert np.sqrt(np.mean(e ** 2)) > 0.5  # the paper's gains oscillate on this plant


def test_the_table_fit_plant_reaches_its_cells_with_a_worse_misfit(table):
    """docs/plant_realism.md section 6: the plant the cell-count search finds (seed 1) has 40
    of 48 cells within x2 with the orderings kept, and a *larger* least-squares misfit than
    the defaults (the 12 default cases of this module, seed 1, the same bits as
    ``variant_rows(None, 1)``); every one of its values is a level of the search (inside its
    range)."""
    from uwv_dynamics.paramfile import load_params_file
    from uwv_sim.scenarios import PARAMS_DIR
    from uwv_sim.sensitivity import SEARCH, judge, variant_rows

    doc = load_params_file(PARAMS_DIR / 'realism_tablefit.yaml')
    fit, default = judge(variant_rows(doc, 1)), judge(list(table.values()))
    assert fit['cells'] >= 40 and default['cells'] == 37
    assert fit['winners'] >= 10 and fit['depth_pairs'] == 6
    assert fit['misfit'] > default['misfit']
    assert doc['realism']['net_buoyancy_offset'] in SEARCH['realism.net_buoyancy_offset']
    assert doc['sensors']['depth']['delay'] in SEARCH['sensors.depth.delay']
    assert doc['thrusters']['time_constant'] in SEARCH['thrusters.time_constant']
