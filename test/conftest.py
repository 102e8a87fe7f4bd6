"""Shared fixtures: the project's params, a seeded RNG."""

from __future__ import annotations

import contextlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / 'params'


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope='session')
def vehicle():
    from uwv_dynamics import VehicleParams, load_params_file

    return VehicleParams.from_mapping(load_params_file(PARAMS / 'vehicle.yaml')['vehicle'])


@pytest.fixture(scope='session')
def thrusters():
    from uwv_dynamics import load_params_file
    from uwv_thrusters import ThrusterConfig

    return ThrusterConfig.from_mapping(load_params_file(PARAMS / 'vehicle.yaml')['thrusters'])


def random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """eta with |theta| < 80 deg, nu of ROV-like magnitude."""
    eta = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-1.4, 1.4, 3)])
    eta[4] = rng.uniform(-1.4, 1.4)
    nu = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-1.5, 1.5, 3)])
    return eta, nu


@contextlib.contextmanager
def busy_cores(n: int):
    """``n`` busy processes (``while True: pass``, nice 0) for the block: other work holding the
    cores. Each is killed and reaped at the end, also on a failure inside the block."""
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]
    try:
        yield hogs
    finally:
        for h in hogs:
            h.kill()
            h.wait()
