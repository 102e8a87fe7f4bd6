"""Imported by the fork server of a local Dask cluster (:func:`uwv_sim.parallel._forked_workers`)
before it forks the workers: the worker classes and every compiled kernel, loaded once for all
of them. A worker forked from it finds :func:`uwv_sim.parallel.warm_once` done.

Nothing here may stop the fork server: multiprocessing's fork server passes over an
ImportError of a preload module, but any other error would end it, and with it every worker
start, with an error that says nothing of the cause. A warm-up that fails is left to the
workers, whose first task then raises it where the command reports it."""

from __future__ import annotations

from . import _dask_workers  # noqa: F401 - the worker classes the nanny names
from .parallel import warm_once

try:
    warm_once()
except Exception:  # noqa: BLE001, S110 - the workers warm up themselves and raise it there
    pass
