"""Room on the bag's disk: checked before a run starts, and watched while it runs.

On a full disk the recorder dies in the middle of a write: the MCAP file has no summary, the
bag no ``metadata.yaml``, and the node logs beside it are cut off as well (measured on a 2 MiB
tmpfs: the recorder died with exit 1, every log was empty, and the supervisor itself failed
writing its exit codes). A vehicle's small SD card fills that way in a long pool session. So:

- before anything starts, the supervisor checks that the disk has room for the run's bag
  (a lockstep or realtime run of known length) or for a minute of it (a vehicle run, which
  lasts until Ctrl-C), plus :data:`RESERVE`, and exits 2 naming what is free and what is
  needed;
- while the run goes, it looks at the free space every :data:`CHECK_PERIOD` s, and when less
  than :data:`RESERVE` is left it stops the run the way Ctrl-C does, so the recorder closes a
  valid bag with what it has, and the run fails naming the disk.

Standard library only (the supervisor checks before it imports the nodes).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ['BYTES_PER_STEP', 'CHECK_PERIOD', 'RESERVE', 'DiskWatch', 'free_bytes', 'full_disk', 'room_problem']

#: bag bytes per control step: a 60 s nominal run (6000 steps, 80,999 messages) wrote 21,305,287
#: bytes of MCAP (3551 per step), rounded up
BYTES_PER_STEP = 3600
#: what is kept free: the recorder's close (the MCAP summary and indexes, metadata.yaml) and the
#: end of the node logs need well under 1 MiB; the rest is the margin of one look to the next
#: (a lockstep run writes about 2.5 MB per wall second here)
RESERVE = 10_000_000
#: [s] wall time between two looks at the free space while a run goes
CHECK_PERIOD = 0.25


def _existing(path: Path) -> Path:
    path = Path(path).absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def free_bytes(path: Path) -> int:
    """Bytes an unprivileged writer may still use on the file system of ``path`` (or of its
    nearest existing parent, for a bag not created yet)."""
    st = os.statvfs(_existing(path))
    return st.f_bavail * st.f_frsize


def _free_if_below(bag: Path, reserve: int) -> int | None:
    """The free bytes of the bag's disk when fewer than ``reserve``; None when there are
    enough, or the disk cannot be read (gone: the recorder's failure will say so)."""
    try:
        free = free_bytes(bag)
    except OSError:
        return None
    return free if free < reserve else None


def _mb(n: float) -> str:
    return f'{n / 1e6:.1f} MB'


def room_problem(bag: Path, steps: int | None, what: str, option: str = '--bag') -> str | None:
    """None if the bag's disk has room for ``steps`` control steps of bag (``what`` says whose)
    plus :data:`RESERVE`; else the line that says what is free and what is needed (``option``:
    the command's option that chooses the place)."""
    place = _existing(bag)
    st = os.statvfs(place)
    if st.f_flag & os.ST_RDONLY:
        return f'{option}: {place} is on a read-only file system: choose another {option}'
    need = (steps or 0) * BYTES_PER_STEP + RESERVE
    free = st.f_bavail * st.f_frsize
    if free >= need:
        return None
    return (f'{option}: {place} has {_mb(free)} free; room for {what}: about {_mb(need)} '
            f'({_mb(need - RESERVE)} of bag at {BYTES_PER_STEP} B per control step, and {_mb(RESERVE)} kept free '
            f'to close it): free some space or choose another {option}')


def full_disk(bag: Path, reserve: int = RESERVE) -> str | None:
    """The line that says the bag's disk is (nearly) full, or None (for a node's failure: its
    log, on that disk, may be empty)."""
    free = _free_if_below(bag, reserve)
    if free is None:
        return None
    return f'the disk of the bag is full ({_mb(free)} left on {_existing(bag)})'


class DiskWatch:
    """Looks at the free space of the bag's disk at most every :data:`CHECK_PERIOD` s."""

    def __init__(self, bag: Path, reserve: int = RESERVE, period: float = CHECK_PERIOD) -> None:
        self.bag = Path(bag)
        self.reserve = reserve
        self.period = period
        self.next = float('-inf')

    def check(self, now: float) -> str | None:
        """None while there is room; else the line that names the disk (once it is nearly full)."""
        if now < self.next:
            return None
        self.next = now + self.period
        free = _free_if_below(self.bag, self.reserve)
        if free is None:
            return None
        return (f'the disk of the bag is nearly full ({_mb(free)} left on {_existing(self.bag)}; a run stops '
                f'below {_mb(self.reserve)}, to close the bag): the run was stopped')
