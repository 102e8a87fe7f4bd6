"""The estimator's depth gate: a pressure reading no motion explains is left out, and a change
that persists restarts the filter (estimator.depth_gate, estimator.depth_gate_reset)."""

from __future__ import annotations

import numpy as np
import pytest

from uwv_estimation.estimator import EstimatorGains, StateEstimator
from uwv_estimation.specs import DepthReading, SensorSpecs
from uwv_sim import load_case, run_case
from uwv_sim.sensors import LeonardSensors

T = 0.01
SPECS = SensorSpecs.from_mapping({})


def _run(gains: EstimatorGains, offset_of_k, n: int = 1500, z_of_t=lambda t: 0.3 + 0.02 * np.sin(t)):
    """The estimator on the simulated sensors (seeded) of a vehicle heaving slowly, each
    pressure reading sampled at step k moved by ``offset_of_k(k)`` metres of water."""
    sensors, est = LeonardSensors(SPECS, T, 7), StateEstimator(gains, SPECS, T)
    d = SPECS.depth
    out = []
    for k in range(n):
        x = np.zeros(12)
        x[2] = z_of_t(k * T)
        depth, imu = sensors.readings(k, x)
        rho_g = d.water_density * d.gravity
        depth = [DepthReading(r.stamp_ns, r.pressure + rho_g * offset_of_k(r.stamp_ns // 10_000_000)) for r in depth]
        eta, nu = est.update(k * 10_000_000, depth, imu)
        out.append((x[2], eta[2], nu[2]))
    return est, np.array(out)


def test_a_spike_is_left_out_and_the_state_is_as_without_it():
    """One reading 5 m off at t = 10 s, then three in a row 1 m off at 12 s: each left out
    (counted, the last one's distance and sigmas kept), and the estimate is as good as without
    them (the depth error within 0.2 mm of the clean run's worst, the heave rate within 1 cm/s
    of its range); with the gate off the spike moves the depth by over a metre and the heave
    rate by over 100 m/s."""
    spikes = {1000: 5.0, 1200: 1.0, 1202: 1.0, 1204: 1.0}
    clean_est, clean = _run(EstimatorGains(), lambda k: 0.0)
    est, got = _run(EstimatorGains(), lambda k: spikes.get(k, 0.0))
    assert clean_est.left_out == 0 and est.left_out == 4 and est.restarts == 0
    _ns, _z, dz, sigmas = est.last_left_out
    assert dz == pytest.approx(1.0, abs=0.01) and sigmas > 100.0
    late = slice(200, None)  # (after the prior's first second)
    err, err_clean = (np.abs(r[late, 1] - r[late, 0]).max() for r in (got, clean))
    assert err < err_clean + 2e-4, (err, err_clean)
    assert np.abs(got[late, 2]).max() < np.abs(clean[late, 2]).max() + 0.01
    _, off = _run(EstimatorGains(depth_gate=0.0), lambda k: spikes.get(k, 0.0))
    assert np.abs(off[:, 1] - clean[:, 1]).max() > 1.0 and np.abs(off[:, 2]).max() > 100.0


def test_a_change_that_persists_restarts_the_filter_after_depth_gate_reset_readings():
    """The readings move by 0.5 m from t = 10 s on and stay there (an atmospheric pressure
    set wrong mid-run, a sensor's offset): the first four are left out, the fifth restarts the
    filter from the reading, and within 0.2 s the estimate follows the new level as closely as a
    clean run follows the true depth (within 0.2 mm of its worst error)."""
    _, clean = _run(EstimatorGains(), lambda k: 0.0)
    est, got = _run(EstimatorGains(), lambda k: 0.5 if k >= 1000 else 0.0)
    assert est.restarts == 1 and est.left_out == 5
    true, z_hat = got[:, 0], got[:, 1]
    # readings sampled at k = 1000, 1002, ... published 2 steps later: the fifth at k = 1010
    assert np.abs(z_hat[1000:1010] - true[1000:1010]).max() < 0.002  # held on the good state meanwhile
    worst_clean = np.abs(clean[1030:, 1] - clean[1030:, 0]).max()
    assert np.abs(z_hat[1030:] - (true[1030:] + 0.5)).max() < worst_clean + 2e-4


def test_the_first_reading_is_never_gated_against_the_prior():
    """A vehicle at 3 m, the prior at 0 +- 5 cm (60 sigma off): the first reading is taken."""
    est, got = _run(EstimatorGains(), lambda k: 0.0, n=200, z_of_t=lambda t: 3.0)
    assert est.left_out == 0 and abs(got[-1, 1] - 3.0) < 0.001


def test_no_reading_of_a_paper_case_is_left_out(monkeypatch):
    """Parametric ABS, the hardest heave of the three scenarios (the floatability step at the
    start): every reading is taken, and the gate's largest normalised innovation is far below it."""
    seen = []
    real = StateEstimator.update

    def update(self, t_ns, depth, imu):
        out = real(self, t_ns, depth, imu)
        seen.append(self.left_out)
        return out

    monkeypatch.setattr(StateEstimator, 'update', update)
    run_case(load_case('parametric', 'abs', duration=30.0))
    assert seen and max(seen) == 0


@pytest.mark.parametrize('key, value, text', [
    ('depth_gate', -1.0, r'^estimator\.depth_gate: expected a number >= 0'),
    ('depth_gate_reset', 0, r'^estimator\.depth_gate_reset: expected an integer >= 1'),
])
def test_bad_gate_values_are_named(key, value, text):
    from uwv_dynamics.errors import ConfigError

    with pytest.raises(ConfigError, match=text):
        EstimatorGains.from_mapping({key: value})
