"""The ROS domain locks (``uwv_bringup.launch.lock_domain``): one run per domain, on a host shared
by several users.

The lock files in /tmp are shared by every user of the host, as the ROS domains are. A second
user's run used to stop with a PermissionError traceback at the first lock file of another user
(``open(path, 'w')`` of a file of mode 0644 that is not one's own). The checks as another user
run in a forked child that has given up root (``nobody``), so they need root to run.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import shutil
import stat
import tempfile
from pathlib import Path

import pytest

from uwv_bringup.launch import UsageError, lock_domain

NOBODY = 65534


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_a_held_domain_counts_as_held_until_its_lock_is_closed(tmp_path):
    first = lock_domain(7, tmp_path)
    assert first is not None
    assert lock_domain(7, tmp_path) is None  # flock: another open file, even in this process
    other = lock_domain(8, tmp_path)
    assert other is not None
    first.close()
    again = lock_domain(7, tmp_path)
    assert again is not None
    again.close()
    other.close()


def test_a_lock_file_made_here_is_readable_by_every_user_whatever_the_umask(tmp_path):
    old = os.umask(0o077)
    try:
        fh = lock_domain(3, tmp_path)
    finally:
        os.umask(old)
    assert fh is not None
    fh.close()
    assert _mode(tmp_path / 'uwv-ros-domain-3.lock') == 0o644


def test_a_lock_folder_this_user_cannot_write_to_is_named(tmp_path):
    missing = tmp_path / 'no such folder'
    with pytest.raises(UsageError, match=r'cannot make the ROS domain lock file .*no such folder.*UWV_LOCK_DIR'):
        lock_domain(1, missing)


def _as_nobody(folder: Path, doms: list[int]) -> list:
    """``lock_domain(dom, folder)`` for each dom in a forked child running as nobody: for each,
    'locked', 'held' or the UsageError's text; the locks are held until the child has tried them all."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: no pytest code from here on, only os._exit
        code = 0
        try:
            os.close(r)
            os.setgroups([])
            os.setgid(NOBODY)
            os.setuid(NOBODY)
            out, held = [], []
            for dom in doms:
                try:
                    fh = lock_domain(dom, folder)
                except UsageError as exc:
                    out.append(str(exc))
                    continue
                out.append('held' if fh is None else 'locked')
                held.append(fh)
            os.write(w, pickle.dumps(out))
        except BaseException as exc:  # noqa: BLE001 - said to the parent
            os.write(w, pickle.dumps(repr(exc)))
            code = 1
        finally:
            os._exit(code)
    os.close(w)
    with os.fdopen(r, 'rb') as fh:
        data = fh.read()
    _, status = os.waitpid(pid, 0)
    result = pickle.loads(data)
    assert os.waitstatus_to_exitcode(status) == 0, result
    return result


@contextlib.contextmanager
def _shared_folder():
    """A folder as /tmp is: every user may make files in it (sticky, 1777)."""
    folder = Path(tempfile.mkdtemp(prefix='uwv-locks-', dir='/tmp'))
    try:
        os.chmod(folder, 0o1777)
        yield folder
    finally:
        shutil.rmtree(folder)


@pytest.mark.skipif(os.geteuid() != 0, reason='needs root, to act as a second user')
def test_another_users_lock_files_lock_and_an_unreadable_one_counts_as_held():
    with _shared_folder() as folder:
        readable = lock_domain(1, folder)  # made by this user (root), mode 0644
        readable.close()
        (folder / 'uwv-ros-domain-2.lock').touch(mode=0o600)
        os.chmod(folder / 'uwv-ros-domain-2.lock', 0o600)
        held = lock_domain(4, folder)  # made and held by this user
        try:
            # 1: another user's file, free; 2: unreadable to nobody; 3: new; 4: held by root
            assert _as_nobody(folder, [1, 2, 3, 4]) == ['locked', 'held', 'locked', 'held']
        finally:
            held.close()
        made = folder / 'uwv-ros-domain-3.lock'
        assert made.stat().st_uid == NOBODY and _mode(made) == 0o644
        assert lock_domain(3, folder) is not None  # root uses nobody's file in turn


@pytest.mark.skipif(os.geteuid() != 0, reason='needs root, to act as a second user')
def test_a_lock_folder_another_user_cannot_write_to_is_named_for_that_user():
    folder = Path(tempfile.mkdtemp(prefix='uwv-locks-', dir='/tmp'))
    try:
        os.chmod(folder, 0o755)  # root's, not writable by nobody
        [said] = _as_nobody(folder, [1])
        assert said.startswith(f'cannot make the ROS domain lock file {folder}/uwv-ros-domain-1.lock '
                               '(Permission denied)'), said
    finally:
        shutil.rmtree(folder)
