"""``--cpu-latency US`` (uwv_bringup.cpu_latency): a PM QoS request on /dev/cpu_dma_latency,
held while its file is open; a bad value or a device that cannot be written is refused."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from uwv_bringup import cpu_latency
from uwv_bringup.cpu_latency import MAX_US, CpuLatencyError, current, hold, parse


@pytest.mark.parametrize('text', ['-1', '1.5', 'abc', '', str(MAX_US + 1)])
def test_a_bad_value_names_the_option(text):
    with pytest.raises(CpuLatencyError, match=r'^--cpu-latency: expected an integer number of microseconds in '
                                              rf'\[0, {MAX_US}\], got '):
        parse(text)


def test_good_values():
    assert parse('0') == 0 and parse('100') == 100 and parse(str(MAX_US)) == MAX_US


def test_a_device_that_cannot_be_written_is_named_with_why(tmp_path):
    with pytest.raises(CpuLatencyError, match=rf'^--cpu-latency: cannot hold the CPU wake-up latency: '
                                              rf'{tmp_path}/none: No such file or directory \(a kernel without'):
        hold(0, tmp_path / 'none')
    with pytest.raises(CpuLatencyError, match=r': Is a directory$'):
        hold(0, tmp_path)
    assert current(tmp_path / 'none') is None


@pytest.mark.skipif(not os.access(cpu_latency.DEVICE, os.W_OK), reason='needs write access to /dev/cpu_dma_latency')
def test_the_request_holds_while_its_file_is_open():
    """The kernel keeps the smallest request of all: while ours (0 us) is open the device reads
    0; a larger request beside it does not lift it; closing ours lets go (the value of the
    other request remains)."""
    fd = hold(0)
    try:
        assert current() == 0 and holds(os.getpid())
        other = hold(1234)
        try:
            assert current() == 0  # the smallest request wins
        finally:
            os.close(other)
    finally:
        os.close(fd)
    assert not holds(os.getpid())  # ours is gone (the value: another test's request may remain)


def holds(pid: int) -> bool:
    """Whether process ``pid`` has /dev/cpu_dma_latency open (its PM QoS request)."""
    fds = Path(f'/proc/{pid}/fd')
    out = False
    for fd in fds.iterdir():
        try:
            out |= os.readlink(fd) == str(cpu_latency.DEVICE)
        except OSError:
            continue
    return out
