"""uwv-tune: the grid search of docs/plant_realism.md section 4, in process and on Dask."""

import math

import pytest

from uwv_sim import tune as tune_mod

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = pytest.mark.background


def test_the_grid_gives_the_same_rows_in_process_and_on_two_workers(monkeypatch):
    # a 2 x 2 corner of the BS depth grid (4 runs of 60 s, one seed)
    monkeypatch.setitem(tune_mod.GRIDS, 'bs', {'gamma': (2.0, 6.0), 'upsilon': (2.0, 6.0)})
    here = tune_mod.tune('bs', 'z', [1], workers=1)
    there = tune_mod.tune('bs', 'z', [1], workers=2)
    assert here == there
    assert [r['objective'] for r in here] == sorted(r['objective'] for r in here)
    assert all(math.isfinite(r['objective']) and r['objective'] > 0 for r in here)
    # the gains put in are the grid point's, in the depth entry only (Table 1's elsewhere)
    best = here[0]
    assert best['gains']['gamma'][2] == best['gamma'] and best['gains']['upsilon'][2] == best['upsilon']
    assert best['gains']['gamma'][5] == 16.34 and best['gains']['upsilon'][5] == 36.65
    # stiffer depth gains track better on the nominal plant (no limit cycle at these values)
    assert (best['gamma'], best['upsilon']) == (6.0, 6.0)
