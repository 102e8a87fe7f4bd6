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
once (``haltpoll.guest_halt_poll_ns=0``, so every wake-up is an exit to the host), 20 s realtime
nominal ANLPD runs at 100 Hz, three alternating pairs (``benchmarks/bench_pipeline.py`` reports
both): sensors -> command p50 2.61-3.03 -> 1.82-1.98 ms and p99 4.92-5.34 -> 2.67-4.18 ms one
process per node, p99 2.12-3.47 -> 1.71-2.25 ms composed; a 30 s lockstep run 5.19-6.73x ->
6.81-7.67x real time. Opening the device takes root or write access to it (``crw------- root``
as the kernel makes it); without it the option is refused before anything starts.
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
