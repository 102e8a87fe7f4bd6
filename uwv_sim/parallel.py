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
from contextlib import ExitStack, contextmanager
from typing import Any

__all__ = ['client', 'map_ordered', 'default_workers', 'call_in_child', 'ChildFailed', 'CaseFailed', 'warm_once']


class ChildFailed(Exception):
    """:func:`call_in_child` got no result: the call ran out of time (it was killed), or its
    process died (a crash in compiled code, the OOM killer). The message says which."""


class CaseFailed(Exception):
    """A case of :func:`map_ordered` run with a ``timeout`` gave no result (:class:`ChildFailed`);
    the message names the case, then why."""


_WARM: list[bool] = []  # this process has loaded every kernel (before its first fork)


def warm_once() -> None:
    """Load every compiled kernel in this process, once, before it forks cases
    (:func:`call_in_child`): a child then has them from its parent instead of loading them for
    itself (measured: every child loading them took a 48-case sweep from 15-17 s to 27-31 s)."""
    if not _WARM:
        from .warmup import warm_up

        warm_up()
        _WARM.append(True)


def default_workers(runs: int) -> int:
    """Worker processes for ``runs`` runs when the user did not say: the cores, or 1 (this
    process, no cluster) for a handful of runs, where starting the cluster (about 3 s here,
    its fork server loading the compiled kernels) costs more than it saves."""
    return 1 if runs < 24 else (os.cpu_count() or 1)


@contextmanager
def client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client: of an existing cluster (``scheduler``, tcp://HOST:PORT), or of a
    ``distributed.LocalCluster`` of ``workers`` single-threaded worker processes (default: the
    cores), closed with the block."""
    from distributed import Client, LocalCluster

    cluster = c = None
    forked = ExitStack()
    try:
        if scheduler:
            try:
                c = Client(scheduler)
            except (OSError, ValueError) as exc:  # no one answers there (Dask waits its connect timeout), a bad address
                from uwv_dynamics.errors import ConfigError

                hint = (' (is a Dask scheduler running there, and reachable from here? '
                        'DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT sets the wait)') if isinstance(exc, OSError) else ''
                raise ConfigError(f'--scheduler {scheduler}: {exc}{hint}') from None
        else:
            from ._dask_workers import QuietNanny  # workers that leave Ctrl-C to this process

            forked.enter_context(_forked_workers())  # for the cluster's life: a lost worker is restarted the same way
            with _interrupt_deferred():  # a Ctrl-C amid the start: once it is over (then the close below)
                cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                       processes=True, dashboard_address=':0', worker_class=QuietNanny)
                c = Client(cluster)
        yield c
    finally:
        with _interrupt_deferred():  # a Ctrl-C amid the close would leave it half done (see there)
            if c is not None:
                c.close()
            if cluster is not None:
                cluster.close()
            forked.close()


# What the fork server of a local cluster imports before it forks the workers (see _forked_workers)
FORKSERVER_PRELOAD = ('distributed', 'uwv_sim._forkserver')


@contextmanager
def _forked_workers() -> Iterator[None]:
    """The local cluster's worker processes forked from one warm process (multiprocessing's fork
    server, Dask's ``distributed.worker.multiprocessing-method: forkserver``) instead of each
    started afresh (``spawn``, Dask's default), which imported Python, ``distributed`` and the
    core and loaded every compiled kernel in each worker: 3.5-4 s with two workers on two
    cores before the first case. The fork server does that once (:mod:`uwv_sim._forkserver`),
    and stays for the command's life, so a second cluster in the same process (the tests; a
    search then its check) forks its workers at once. A worker still starts with Ctrl-C
    blocked: the fork server is started from the nanny's thread that blocks it
    (``QuietNanny``) and passes its signal mask on to every worker it forks."""
    import dask
    from distributed.utils import get_mp_context

    with dask.config.set({'distributed.worker.multiprocessing-method': 'forkserver'}):
        # distributed sets its own preload list on its first call, once per process: ours after it
        get_mp_context().set_forkserver_preload(list(FORKSERVER_PRELOAD))
        yield


@contextmanager
def _interrupt_deferred() -> Iterator[None]:
    """Ctrl-C held back until the block is over, then raised (KeyboardInterrupt); a second one
    is raised at once. Starting or closing a cluster takes a second or two; a Ctrl-C amid it
    left it half made or half closed (measured: Dask's exit hook then printed a traceback of its
    own, or waited 10 s on the workers, before the command could end). Also around each
    result's fetch: a KeyboardInterrupt inside ``distributed.utils.sync`` before its coroutine
    has begun makes its ``cancel`` callback fail (``NameError: cannot access free variable
    'future'``, distributed 2026.11.0), a traceback logged by tornado (seen in the suite)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pressed: list[int] = []

    def on_sigint(signum, _frame) -> None:
        if pressed:  # a second Ctrl-C: at once (a start that does not end must not hold the command)
            raise KeyboardInterrupt
        pressed.append(signum)

    old = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if pressed:
            raise KeyboardInterrupt


def result_of(fut: Any) -> Any:
    """``fut.result()`` of a finished Dask future, with a Ctrl-C held back until it is in:
    Dask's own call is where an interrupt is unsafe (see :func:`_interrupt_deferred`)."""
    with _interrupt_deferred():
        return fut.result()


def _completed(futures: Sequence[Any]) -> Iterator[tuple[int, Any]]:
    """(index in ``futures``, result) as each finishes, waiting where a Ctrl-C is safe (a
    thread's wait in ``as_completed``) and fetching each result with :func:`result_of`."""
    from distributed import as_completed

    index = {f.key: i for i, f in enumerate(futures)}
    for fut in as_completed(futures):
        yield index[fut.key], result_of(fut)


def gather(futures: Sequence[Any]) -> list[Any]:
    """``client.gather(futures)``, in their order, through :func:`_completed`."""
    out: list[Any] = [None] * len(futures)
    for i, result in _completed(futures):
        out[i] = result
    return out


def map_ordered(fn: Callable[..., Any], items: Sequence[tuple], workers: int = 1,
                progress: Callable[[Any], None] | None = None, scheduler: str | None = None,
                timeout: float | None = None, names: Sequence[str] | None = None) -> list[Any]:
    """``[fn(*item) for item in items]``: in this process when ``workers`` is 1 and no
    ``scheduler`` is given, else on Dask (``fn`` must be importable by the workers, a module-level
    function). ``progress(result)`` is called as each result comes (in the workers' order); an
    error in a task is raised here, after the cluster is closed, with the task's name from
    ``names`` added to it as a note. With ``timeout`` [s] each call runs in a forked child
    (:func:`call_in_child`) killed at that limit, and a call that gives no result raises
    :class:`CaseFailed` naming it."""
    labels = list(names) if names is not None else [''] * len(items)
    if workers <= 1 and not scheduler:
        out = []
        for item, label in zip(items, labels):
            out.append(_task(fn, item, timeout, label, warm=len(items) > 1))
            if progress:
                progress(out[-1])
        return out
    with client(workers, scheduler) as c:
        futures = [c.submit(_remote_task, fn, item, timeout, label, pure=False)
                   for item, label in zip(items, labels)]
        results: list[Any] = [None] * len(items)
        for i, result in _completed(futures):
            if isinstance(result, _Raised):
                raise result.exc
            results[i] = result
            if progress:
                progress(result)
    return results


class _Raised:
    """What a task raised, returned instead of raised: a raising task made its worker log the
    error and its traceback (``Compute Failed``, six lines) before this process reported it."""

    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


def _remote_task(fn: Callable[..., Any], item: tuple, timeout: float | None, label: str) -> Any:
    """:func:`_task` on a Dask worker: an error comes back as a :class:`_Raised`."""
    try:
        return _task(fn, item, timeout, label)
    except Exception as exc:  # noqa: BLE001 - raised again in the caller's process
        return _Raised(_portable(exc, 'worker'))


def _portable(exc: BaseException, where: str) -> BaseException:
    """``exc`` ready to be pickled to another process: its traceback (which does not pickle)
    goes along as a note, and an exception that does not pickle is replaced by its words."""
    import pickle
    import traceback

    if exc.__traceback__ is not None:
        exc.add_note(f'raised in the {where}:\n' + ''.join(traceback.format_tb(exc.__traceback__)).rstrip())
    try:
        pickle.dumps(exc)
        return exc
    except Exception:  # noqa: BLE001 - its words, and its notes
        words = RuntimeError(f'{type(exc).__name__}: {exc}')
        for note in getattr(exc, '__notes__', ()):
            words.add_note(note)
        return words


def _task(fn: Callable[..., Any], item: tuple, timeout: float | None, label: str, warm: bool = True) -> Any:
    """One task of :func:`map_ordered`: ``fn(*item)``, here or (``timeout``) in a forked child,
    the kernels loaded here first when this process forks more than one (``warm``: the warm-up
    takes 1.5 s, more than a single child loading what it needs)."""
    try:
        if timeout is None:
            return fn(*item)
        if warm:
            warm_once()
        return call_in_child(fn, item, timeout)
    except ChildFailed as exc:
        raise CaseFailed(f'{label}: {exc}' if label else str(exc)) from None
    except Exception as exc:
        if label:
            exc.add_note(f'(in the case {label})')
        raise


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
                payload = pickle.dumps((False, _portable(exc, "case's process")))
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
