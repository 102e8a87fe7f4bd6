"""The Dask worker classes of the local clusters of :mod:`uwv_sim.parallel` (a module of its
own: the worker processes import it by name, and it imports ``distributed``, which the rest of
the package loads only when a cluster starts)."""

from __future__ import annotations

import logging
import signal
import threading

from distributed import Nanny, Worker

__all__ = ['QuietNanny', 'QuietWorker']


class QuietWorker(Worker):
    """A worker that leaves Ctrl-C to the command. A terminal sends SIGINT to its whole
    foreground process group, the worker processes included, and each printed its own
    KeyboardInterrupt traceback (measured: 69 lines for two workers) and died before the command
    could say what it kept. Ignoring it here (the worker's main thread, where its event loop
    runs) leaves the command alone to end; closing the cluster then stops the workers. The
    workers' notes of that close are left out too: the tasks it cancelled (warnings, two lines a
    worker) and its races with their heartbeats (:class:`_ClosingRaces`), which say nothing to
    a user."""

    def __init__(self, *args, **kwargs):
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        logging.getLogger('distributed.worker.state_machine').setLevel(logging.ERROR)
        logging.getLogger('distributed.worker').addFilter(_ClosingRaces())
        super().__init__(*args, **kwargs)


class _ClosingRaces(logging.Filter):
    """The two heartbeat notes of a worker still busy with a case while the command closes
    the cluster, its scheduler first (Dask's own comment calls the second 'a common race
    condition'); seen once in the suite, a traceback of 25 lines, after a Ctrl-C."""

    RACES = ('Failed to communicate with scheduler during heartbeat', 'Scheduler was unaware of this worker')

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith(self.RACES)


class QuietNanny(Nanny):
    """The nanny (in the command's process) of a :class:`QuietWorker`."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault('worker_class', QuietWorker)
        super().__init__(*args, **kwargs)
