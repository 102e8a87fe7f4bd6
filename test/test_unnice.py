"""The supervisor's ``unnice``: before it waits STOP_GRACE for a process to end, every thread
of that process niced below the supervisor (the recorder's 19) gets the supervisor's level
back, so a busy machine cannot starve its close. A real child process with threads."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from uwv_bringup.launch import unnice

CHILD = r'''
import os, threading, time
os.nice(19)
for _ in range(3):
    threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
print('ready', flush=True)
time.sleep(60)
'''


def _nice_levels(pid: int) -> list[int]:
    return [os.getpriority(os.PRIO_PROCESS, int(t)) for t in os.listdir(f'/proc/{pid}/task')]


def _may_lower_nice() -> bool:
    if os.geteuid() == 0:
        return True
    import resource

    soft, _hard = resource.getrlimit(resource.RLIMIT_NICE)  # 20 - soft is the lowest nice allowed
    return soft == resource.RLIM_INFINITY or 20 - soft <= os.getpriority(os.PRIO_PROCESS, 0)


def test_every_thread_of_a_niced_process_gets_the_supervisors_level_back():
    own = os.getpriority(os.PRIO_PROCESS, 0)
    p = subprocess.Popen([sys.executable, '-c', CHILD], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline() == 'ready\n'
        before = _nice_levels(p.pid)
        assert len(before) == 4 and set(before) == {min(own + 19, 19)}
        changed = unnice(p.pid)
        if not _may_lower_nice():
            assert changed == 0 and _nice_levels(p.pid) == before  # not permitted: nothing changes
            pytest.skip('lowering a nice level needs CAP_SYS_NICE or RLIMIT_NICE here')
        assert changed == 4 and set(_nice_levels(p.pid)) == {own}
        assert unnice(p.pid) == 0  # nothing left to change
    finally:
        p.kill()
        p.wait()
    assert unnice(p.pid) == 0  # gone: nothing, no error
