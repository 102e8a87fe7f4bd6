"""uwv-sensitivity's joint search: the coordinate search, its overrides, and the plant it finds."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from uwv_dynamics.paramfile import load_params_file
from uwv_sim.runner import run_case
from uwv_sim.scenarios import load_case
from uwv_sim.sensitivity import (
    RANGES,
    SEARCH,
    coordinate_search,
    judge,
    search_defaults,
    search_overrides,
    variant_rows,
)

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = pytest.mark.background


def test_coordinate_search_finds_the_optimum_of_a_separable_key():
    """On a separable key each coordinate's best level is found in the first pass, and the
    second pass, moving nothing, ends the search; every point is evaluated at most once."""
    rng = np.random.default_rng(3)
    levels = {f'v{i}': tuple(float(x) for x in rng.choice(20, 6, replace=False)) for i in range(5)}
    target = {k: v[int(rng.integers(6))] for k, v in levels.items()}
    seen: list[tuple] = []

    def evaluate(points):
        seen.extend(tuple(sorted(p.items())) for p in points)
        return [(-sum((p[k] - target[k]) ** 2 for k in p),) for p in points]

    start = {k: v[0] for k, v in levels.items()}
    x, key = coordinate_search(levels, start, evaluate)
    assert x == target and key == (0.0,)
    assert len(seen) == 1 + 2 * 5 * 5  # the start, then two passes of 5 other levels per value


def test_coordinate_search_moves_only_on_a_strictly_better_key():
    """A tie keeps the current point (the defaults win ties), so a flat key never moves."""
    levels = {'a': (0.0, 1.0, 2.0), 'b': (5.0, 6.0)}
    x, _ = coordinate_search(levels, {'a': 1.0, 'b': 6.0}, lambda pts: [(0,)] * len(pts))
    assert x == {'a': 1.0, 'b': 6.0}


def test_every_search_level_lies_inside_its_documented_range():
    for key, values in SEARCH.items():
        name = key.partition('[')[0]
        lo, hi, _unit = RANGES[name]
        i = int(key.partition('[')[2][:-1]) if '[' in key else 0
        lo = lo[i] if isinstance(lo, list) else lo
        hi = hi[i] if isinstance(hi, list) else hi
        lo, hi = min(lo, hi), max(lo, hi)
        if name == 'sensors.depth.noise_std':
            lo = 0.00016  # the Bar02's datasheet value, the low end of section 1's range
        if name == 'sensors.imu.yaw_noise_std':
            hi = 1.7e-4  # the paper's own bound on the heading noise (section 2)
        assert all(lo - 1e-12 <= v <= hi + 1e-12 for v in values), key


def test_search_defaults_and_overrides_reproduce_the_params_files():
    """At the defaults the overrides leave every case as the params files make it; an item
    ``key[i]`` sets that item only; the thrust gain keeps the six thrusters' spread."""
    x = search_defaults()
    assert x['realism.net_buoyancy_offset'] == 0.4 and x['realism.thrust_gain'] == pytest.approx(0.97)
    assert all(v in SEARCH[k] for k, v in x.items())
    a = run_case(load_case('nominal', 'bs', duration=5.0)).metrics()
    b = run_case(load_case('nominal', 'bs', duration=5.0, overrides=search_overrides(x))).metrics()
    for k in ('rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi'):
        assert b[k] == pytest.approx(a[k], rel=1e-9), k
    o = search_overrides({'realism.added_mass_scale[5]': 1.5, 'realism.thrust_gain': 0.82})
    assert o['realism']['added_mass_scale'] == [1.2, 1.2, 1.2, 1.2, 1.2, 1.5]
    gains = o['realism']['thrust_gain']
    assert np.mean(gains) == pytest.approx(0.82, abs=1e-3) and all(0.8 <= g <= 1.1 for g in gains)
    assert np.argsort(gains).tolist() == np.argsort([0.99, 0.95, 0.97, 0.98, 0.95, 0.98], kind='stable').tolist()


def test_search_fitted_on_the_nominal_scenario_judges_the_others_as_a_check(tmp_path, monkeypatch, capsys):
    """``uwv-sensitivity --search cells --fit-on nominal`` end to end on a local Dask cluster of
    two worker processes, with the search cut to the trim error (two levels). It runs only the
    four nominal cases per point (a calibration on Scenario 1, as the paper tuned its gains
    there) and then judges the plant it found on all twelve: the +0.8 N trim wins nominal BS's
    RMSE_z (12 -> 13 of 16 nominal cells; 38 of 48 in all, section 6) and leaves the 32 cells
    of the other two scenarios at 25, which the file's header reports apart. (The search over
    all three scenarios is the same search with a longer tuple; its header is tested below.)"""
    import uwv_sim.sensitivity as sens

    monkeypatch.setattr(sens, 'SEARCH', {'realism.net_buoyancy_offset': (0.4, 0.8)})
    out = tmp_path / 'best.yaml'
    assert sens.main(['--search', 'cells', '--fit-on', 'nominal', '--workers', '2', '--out', str(out)]) == 0
    text = out.read_text()
    assert '--fit-on nominal' in text and '38/48 cells within x2' in text
    assert 'fitted to (nominal): 13/16 cells' in text and 'on the others: 25/32 cells' in text
    assert load_params_file(out)['realism']['net_buoyancy_offset'] == 0.8
    assert 'defaults on nominal: 12/16 cells, 3/4 winners, 2/2 pairs' in capsys.readouterr().err


def test_the_header_of_a_search_over_every_scenario_has_no_fit_on_and_no_split():
    import uwv_sim.sensitivity as sens

    j = {'cells': 38, 'of': 48, 'winners': 10, 'depth_pairs': 6, 'misfit': 26.5}
    text = sens._search_yaml({'realism.net_buoyancy_offset': 0.8}, j, 'cells', 1, fit=dict(j))
    head = text.splitlines()
    assert head[0] == ('# uwv-sensitivity --search cells --seed 1: 38/48 cells within x2, 10/12 RMSE winners, '
                       'adaptive better in depth 6/6, misfit 26.50')
    assert head[1] == '# (docs/plant_realism.md section 6)'
    doc = yaml.safe_load(text)
    assert doc['/**']['ros__parameters']['realism']['net_buoyancy_offset'] == 0.8


def test_a_subset_is_judged_on_its_own_orderings():
    """On one scenario the constraint is both depth pairs and 3 of its 4 RMSE rows (one miss
    in six, as 10 of 12 over all three); an unknown scenario for --fit-on stops with exit 2."""
    import uwv_sim.sensitivity as sens

    j = judge(variant_rows(None, 1, scenarios=('nominal',)))
    assert (j['of'], j['rows_compared'], j['depth_pairs']) == (16, 4, 2)
    assert sens._search_key(j, 'cells')[0] is (j['winners'] >= 3)
    assert sens._search_key(dict(j, depth_pairs=1), 'misfit')[0] is False
    with pytest.raises(SystemExit) as e:
        sens.main(['--search', 'cells', '--fit-on', 'nominal,pool'])
    assert e.value.code == 2
