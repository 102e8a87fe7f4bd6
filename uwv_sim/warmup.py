"""Compile every numba kernel of the core once, filling the on-disk cache.

    python -m uwv_sim.warmup

numba compiles a kernel on first use and caches it (``NUMBA_CACHE_DIR``). The set-up of a
fresh machine runs this once, so that the six nodes of the first run only load the cache
instead of all compiling at the same time.
"""

from __future__ import annotations

import time

import numpy as np


def warm_up() -> float:
    from uwv_control.registry import CONTROLLERS
    from uwv_dynamics.model import disturbance_from_force
    from uwv_thrusters.allocation import allocate_box_qp

    from .runner import run_case
    from .scenarios import load_case

    t0 = time.perf_counter()
    for scenario in ('nominal', 'load_drop'):
        for controller in CONTROLLERS:
            run_case(load_case(scenario, controller, duration=0.05))
    case = load_case('nominal', 'abs')
    z = np.zeros(6)
    disturbance_from_force(z, z, z, case.nominal.packed)
    B = np.eye(6)
    allocate_box_qp(B, np.full(6, 100.0), -np.ones(6), np.ones(6), 0.0, 60)
    return time.perf_counter() - t0


if __name__ == '__main__':
    print(f'uwv: compiled the numba kernels in {warm_up():.1f} s')
