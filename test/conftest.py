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


def pytest_configure(config) -> None:
    """A terminal's SIGINT for the commands the tests start. A shell without job control starts
    a background command (``cmd &`` in a script, or in a subshell) with SIGINT ignored, and
    that is inherited through every fork and exec: each command the tests started then ignored
    the Ctrl-C they send it and ran to their 60 s limit (the four Ctrl-C tests of uwv-batch,
    uwv-sweep and uwv_sim.parallel, seen on 2026-12-17 in two runs of the suite started so).
    The Python default handler here, and so SIG_DFL in every child, as from a terminal."""
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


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


def once_per_run(tmp_path_factory, name: str, produce):
    """``produce()`` once for the whole test run, in whichever pytest-xdist worker asks first:
    the others wait for it and read its pickled result (pytest-xdist's recipe for a fixture
    that runs once). A module fixture otherwise runs once in every worker that gets one of
    the module's tests, and ``--dist worksteal`` splits a module over both: the paper table
    (13-15 s) and the 40 s realism run were computed twice in every suite. Without xdist it
    is ``produce()``. A worker whose producer failed finds no result and produces its own."""
    import fcntl
    import os
    import pickle

    if not os.environ.get('PYTEST_XDIST_WORKER'):
        return produce()
    root = tmp_path_factory.getbasetemp().parent  # shared by the workers of this run
    path = root / f'{name}.pickle'
    with open(root / f'{name}.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if path.exists():
            return pickle.loads(path.read_bytes())
        value = produce()
        tmp = path.with_suffix('.part')
        tmp.write_bytes(pickle.dumps(value))
        tmp.replace(path)
        return value
