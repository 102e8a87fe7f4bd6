"""``--cpu-latency US``: hold the CPUs' wake-up latency for the life of a run (Linux PM QoS).

A process that waits for a message sleeps, and when the message comes its CPU, idle
meanwhile, must wake up. How deep a CPU may sleep when idle is the kernel's choice (its
``cpuidle`` governor), and the deeper, the slower the wake-up. A control loop of five
processes in a row (simulator or drivers -> estimator -> observer -> controller -> allocator)
pays it at every hop of every step. Real-time control computers therefore keep their CPUs out
of the deep states while the loop runs (a kernel option such as ``idle=poll``, or, for the time
of a run only, a PM QoS request: what ``cyclictest`` does by default).

This is that request: the supervisor opens ``/dev/cpu_dma_latency``, writes the largest wake-up
latency it allows in microseconds (0: an idle CPU polls instead of sleeping), and keeps the
file open to the end of the run. The kernel drops the request when the file is closed, which
includes the supervisor being killed, so nothing outlives the run. The price is power: an idle
CPU that polls is busy for the host or the battery.

Measured on this project's 2-core virtual machine, whose kernel halts an idle virtual CPU at
once (``haltpoll.guest_halt_poll_ns=0``: every wake-up is an exit to the host), 2026-12-16,
alternating runs with and without (docs/performance.md, session 17; ``benchmarks/bench_pipeline.py``
reports both):

- realtime at 100 Hz, sensors -> thruster command: p99 lower in 7 of 8 pairs one process per
  node (4.2-7.7 -> 2.7-5.3 ms) and in 5 of 5 composed (2.1-3.7 -> 1.5-2.3 ms); with a second
  run going 9.6-14.1 -> 6.5-7.2 ms and 7.5-15.2 -> 3.2-3.5 ms;
- lockstep one process per node: faster in 5 of 5 (5.2-6.7x -> 6.4-7.7x real time; the hops
  are the step);
- lockstep composed: slower in 3 of 5 (11.4-15.7x -> 8.9-15.1x). One process does the work
  there, and a virtual CPU that polls while idle is still a CPU the host must run: it can take
  host time from the busy one beside it. So the option is for latency, and for one process per
  node, not for composed throughput on a virtual machine.

Opening the device takes root or write access to it (``crw------- root`` as the kernel makes
it); without it the option is refused before anything starts.
"""

from __future__ import annotations

import os
import re
import struct
from pathlib import Path

DEVICE = Path('/dev/cpu_dma_latency')
MAX_US = 2_000_000_000  # the kernel's "no limit" (PM_QOS_DEFAULT_VALUE): what the device reads without requests

__all__ = ['DEVICE', 'MAX_US', 'CpuLatencyError', 'parse', 'hold', 'current']


class CpuLatencyError(Exception):
    """Why ``--cpu-latency`` cannot be held (the message names the option)."""


def parse(text: str, option: str = '--cpu-latency') -> int:
    """An integer number of microseconds in [0, MAX_US]."""
    if not re.fullmatch(r'\d+', text.strip()) or int(text) > MAX_US:
        raise CpuLatencyError(f'{option}: expected an integer number of microseconds in [0, {MAX_US}], '
                              f'got {text!r}')
    return int(text)


def hold(us: int, device: Path = DEVICE, option: str = '--cpu-latency') -> int:
    """Ask the kernel to keep every CPU's wake-up latency at or below ``us`` microseconds while
    the returned file descriptor stays open (close it, or end the process, to let go)."""
    try:
        fd = os.open(device, os.O_WRONLY)
    except OSError as exc:
        hint = {13: ' (it takes root, or write access to the device)',
                2: ' (a kernel without PM QoS, or a container that does not show the device)'}.get(exc.errno, '')
        raise CpuLatencyError(f'{option}: cannot hold the CPU wake-up latency: {device}: '
                              f'{exc.strerror}{hint}') from None
    try:
        os.write(fd, struct.pack('i', us))
    except OSError as exc:
        os.close(fd)
        raise CpuLatencyError(f'{option}: cannot hold the CPU wake-up latency: {device}: {exc.strerror}') from None
    return fd


def current(device: Path = DEVICE) -> int | None:
    """The wake-up latency the kernel keeps now [us] (the smallest request; MAX_US: none), or
    None if the device cannot be read."""
    try:
        fd = os.open(device, os.O_RDONLY)
    except OSError:
        return None
    try:
        data = os.read(fd, 4)
    except OSError:
        return None
    finally:
        os.close(fd)
    return struct.unpack('i', data)[0] if len(data) == 4 else None
