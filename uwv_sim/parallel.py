"""Independent in-process runs spread over cores (or a cluster) with Dask: one way for every
command that runs many cases (``uwv-batch --paper``, ``uwv-tune``, ``uwv-sensitivity``,
``uwv-sweep``).

Each task runs in a worker process of its own (one thread each: the runner is single-threaded
numpy/numba), so the results are the same bits as a run in this process; they come back in the
order of the inputs, whatever order the workers finish in.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

__all__ = ['client', 'map_ordered', 'default_workers']


def default_workers(runs: int) -> int:
    """Worker processes for ``runs`` runs when the user did not say: the cores, or 1 (this
    process, no cluster) for a handful of runs, where starting the cluster (about 2-4 s here,
    each worker loading the compiled kernels) costs more than it saves."""
    return 1 if runs < 24 else (os.cpu_count() or 1)


@contextmanager
def client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client: of an existing cluster (``scheduler``, tcp://HOST:PORT), or of a
    ``distributed.LocalCluster`` of ``workers`` single-threaded worker processes (default: the
    cores), closed with the block."""
    from distributed import Client, LocalCluster

    cluster = None
    if scheduler:
        c = Client(scheduler)
    else:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=':0')
        c = Client(cluster)
    try:
        yield c
    finally:
        c.close()
        if cluster is not None:
            cluster.close()


def map_ordered(fn: Callable[..., Any], items: Sequence[tuple], workers: int = 1,
                progress: Callable[[Any], None] | None = None, scheduler: str | None = None) -> list[Any]:
    """``[fn(*item) for item in items]``: in this process when ``workers`` is 1 and no
    ``scheduler`` is given, else on Dask (``fn`` must be importable by the workers, a module-level
    function). ``progress(result)`` is called as each result comes (in the workers' order); an
    error in a task is raised here, after the cluster is closed."""
    if workers <= 1 and not scheduler:
        out = []
        for item in items:
            out.append(fn(*item))
            if progress:
                progress(out[-1])
        return out
    from distributed import as_completed

    with client(workers, scheduler) as c:
        futures = [c.submit(fn, *item, pure=False) for item in items]
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(items)
        for fut in as_completed(futures):
            results[index[fut.key]] = fut.result()
            if progress:
                progress(results[index[fut.key]])
    return results
