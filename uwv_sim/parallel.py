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

__all__ = ['client', 'map_ordered', 'default_workers', 'call_in_child', 'ChildFailed']


class ChildFailed(Exception):
    """:func:`call_in_child` got no result: the call ran out of time (it was killed), or its
    process died (a crash in compiled code, the OOM killer). The message says which."""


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


def call_in_child(fn: Callable[..., Any], args: tuple, timeout: float) -> Any:
    """``fn(*args)`` in a forked child of this process, killed (SIGKILL) if it has not returned
    within ``timeout`` wall seconds: a case that never ends (a plugin's loop that never exits)
    or that crashes its process costs that case only, not the Dask worker that runs it. The
    result comes back pickled through a pipe; an exception in ``fn`` is raised here. The child
    has a copy of this process (the loaded kernels included: a fork costs a few ms against a
    case's 0.5-1 s) and leaves by ``os._exit``, without this process's clean-up."""
    import pickle
    import select
    import signal
    import time

    from uwv_ros.heartbeat import die_with_parent  # stdlib only; libc's prctl looked up before the fork

    read_end, write_end = os.pipe()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child: compute, send, leave
        code = 0
        try:
            # killed with its worker (a sweep stopped, a worker lost): a case that never ends
            # would otherwise spin on as an orphan (measured: at 100 % of a core after the sweep
            # was gone). The kernel ties this to the forking thread, which waits here for the child.
            die_with_parent(parent, signal.SIGKILL)
            os.close(read_end)
            try:
                payload = pickle.dumps((True, fn(*args)))
            except BaseException as exc:  # noqa: BLE001 - raised again in the parent
                try:
                    payload = pickle.dumps((False, exc))
                except Exception:  # noqa: BLE001 - an exception that does not pickle: its words
                    payload = pickle.dumps((False, RuntimeError(f'{type(exc).__name__}: {exc}')))
            view = memoryview(payload)
            while view:
                view = view[os.write(write_end, view):]
        except BaseException:  # noqa: BLE001 - the parent sees the end of its pipe without a result
            code = 1
        finally:
            os._exit(code)
    os.close(write_end)
    chunks: list[bytes] = []
    deadline = time.monotonic() + timeout
    timed_out = False
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                timed_out = True
                break
            if not select.select([read_end], [], [], left)[0]:
                continue
            chunk = os.read(read_end, 1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(read_end)
        if timed_out:
            os.kill(pid, signal.SIGKILL)
        _pid, status = os.waitpid(pid, 0)
    if timed_out:
        raise ChildFailed(f'timeout: no result after {timeout:g} s (its process was killed)')
    if not chunks:
        code = os.waitstatus_to_exitcode(status)
        why = f'killed by signal {-code}' if code < 0 else f'exit code {code}'
        raise ChildFailed(f'its process died ({why}) before it returned')
    ok, value = pickle.loads(b''.join(chunks))
    if not ok:
        raise value
    return value
