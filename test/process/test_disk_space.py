"""A full disk: the run does not start without room for its bag, and a disk that fills during
the run stops it with a valid bag and a line that names the disk (uwv_bringup/diskspace.py).

The small disks are tmpfs mounts, which need root (as on CI); elsewhere those tests skip.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from test.process.conftest import ROOT, SCRIPT, alive, standin_driver
from uwv_analysis.bagio import read_bag
from uwv_bringup import diskspace

pytestmark = [pytest.mark.process, pytest.mark.ros]

VEHICLE_SCRIPT = ROOT / 'scripts' / 'run_vehicle.sh'


@pytest.fixture
def small_disk(tmp_path):
    """small_disk(mb) -> the folder of a tmpfs of that size, unmounted at the end."""
    mounted: list[Path] = []

    def mount(mb: int) -> Path:
        d = tmp_path / f'disk{len(mounted)}'
        d.mkdir()
        out = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={mb}M', 'tmpfs', str(d)],
                             capture_output=True, text=True)
        if out.returncode != 0:
            pytest.skip(f'cannot mount a tmpfs here (root is needed): {out.stderr.strip()}')
        mounted.append(d)
        return d

    yield mount
    for d in mounted:
        subprocess.run(['umount', '-l', str(d)], capture_output=True)


def test_room_is_bag_bytes_per_step_and_the_reserve(tmp_path):
    free = diskspace.free_bytes(tmp_path / 'not' / 'yet')  # the nearest existing parent's disk
    assert free > 0
    steps = int(free / diskspace.BYTES_PER_STEP) + 1  # one step more than the disk holds
    line = diskspace.room_problem(tmp_path / 'bag', steps, 'this run')
    assert line is not None and line.startswith(f'--bag: {tmp_path} has ') and 'room for this run: about' in line
    assert diskspace.full_disk(tmp_path, reserve=0) is None
    assert diskspace.full_disk(tmp_path, reserve=free + 10**12).startswith('the disk of the bag is full (')
    watch = diskspace.DiskWatch(tmp_path, reserve=free + 10**12, period=1.0)  # a reserve no disk has
    assert 'the disk of the bag is nearly full' in watch.check(0.0)
    assert watch.check(0.5) is None  # looked at most once a period
    assert watch.check(1.0) is not None


def test_a_run_longer_than_the_disk_holds_does_not_start(ros_env, tmp_path):
    bag = tmp_path / 'bag'
    out = subprocess.run(['bash', str(SCRIPT), 'nominal', 'abs', '--duration', '1e9', '--bag', str(bag)],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith(f'run_scenario: --bag: {tmp_path} has ') and 'room for a 1e+09 s run: about' in last
    assert 'Traceback' not in out.stderr
    assert not bag.exists() and not Path(str(bag) + '.logs').exists()  # nothing started, nothing written


def test_the_disk_check_uses_the_scenario_files_duration(ros_env, small_disk):
    disk = small_disk(8)  # 8 MiB: a 60 s run needs 21.6 MB of bag and 10 MB kept free
    out = subprocess.run(['bash', str(SCRIPT), 'nominal', 'abs', '--bag', str(disk / 'bag')],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert f'--bag: {disk} has 8.4 MB free; room for a 60 s run: about 31.6 MB' in out.stderr
    assert list(disk.iterdir()) == []


def test_run_vehicle_needs_room_for_a_minute(ros_env, small_disk):
    disk = small_disk(8)
    out = subprocess.run(['bash', str(VEHICLE_SCRIPT), 'abs', '--bag', str(disk / 'bag')],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    assert f'--bag: {disk} has 8.4 MB free; room for a minute of the run: about 31.6 MB' in out.stderr
    assert list(disk.iterdir()) == []


def test_a_disk_that_fills_during_the_run_stops_it_with_a_valid_bag(start_run, small_disk):
    disk = small_disk(40)  # room for the 60 s run (31.6 MB) until something else takes 20 MiB
    run = start_run('nominal', 'abs', bag=f'{disk.name}/bag')
    deadline = time.monotonic() + 60
    while not list(run.bag.glob('*.mcap')) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert list(run.bag.glob('*.mcap')), 'the run never began its bag'
    with open(disk / 'filler', 'wb') as fh:  # another writer on the same disk
        fh.write(b'\0' * (20 << 20))
    rc = run.wait(timeout=120)
    assert rc == 1, run.stderr
    assert 'Traceback' not in run.stderr
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith('run_scenario: FAILED: the disk of the bag is nearly full (')
    assert f'left on {run.bag}' in last and last.endswith(f'bag up to that point in {run.bag}')
    # the recorder closed the bag: metadata.yaml, and an MCAP that reads back to its end
    assert (run.bag / 'metadata.yaml').is_file()
    data = read_bag(run.bag)
    assert 100 < len(data.t) < 6000
    assert diskspace.free_bytes(disk) > 0  # stopped before the disk was full


def test_run_vehicle_stops_before_the_disk_is_full_with_a_valid_bag(ros_env, small_disk, tmp_path):
    """On a vehicle: the loop on the stand-in drivers, the disk then filled by another writer
    to just above the reserve; the script stops the loop, then the recorder, and fails naming
    the disk, with a closed bag."""
    disk = small_disk(40)
    bag, err = disk / 'bag', tmp_path / 'run_vehicle.err'
    with open(err, 'w') as fh:
        proc = subprocess.Popen(['bash', str(VEHICLE_SCRIPT), 'abs', '--bag', str(bag)], env=ros_env,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=fh)
    loop = 'uwv_estimator,uwv_trajectory,uwv_observer,uwv_controller,uwv_allocator'
    driver = standin_driver(ros_env, tmp_path / 'driver.json', '--wall', '--steps', '6000', '--wait-for', loop,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while 'the loop runs' not in err.read_text() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert 'the loop runs' in err.read_text(), err.read_text()
        time.sleep(1.0)  # some of the run in the bag
        fill = diskspace.free_bytes(disk) - diskspace.RESERVE - (256 << 10)  # 256 KiB above the reserve
        with open(disk / 'filler', 'wb') as fh:
            fh.write(b'\0' * fill)
        rc = proc.wait(timeout=60)
        text = err.read_text()
        assert rc == 1, text
        assert 'Traceback' not in text
        assert 'the sources of the loop first, the recorder last' in text
        last = text.strip().splitlines()[-1]
        assert last.startswith('run_vehicle: FAILED: the disk of the bag is nearly full (') and str(bag) in last
        assert (bag / 'metadata.yaml').is_file()
        assert len(read_bag(bag).t) > 50  # what the loop did before the stop, read back
    finally:
        for p in (proc, driver):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)  # rclpy's own shutdown: no shared memory left behind
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout=10)
        pids = Path(f'{bag}.logs') / 'pids'
        if pids.exists():
            for line in pids.read_text().splitlines():
                pid = int(line.split()[1])
                if alive(pid):
                    os.kill(pid, signal.SIGKILL)


def test_run_paper_needs_room_for_the_twelve_bags(ros_env, tmp_path):
    """One line before any case starts (not 12 failed cases), and no output folder."""
    out = tmp_path / 'paper'
    res = subprocess.run(['bash', str(ROOT / 'scripts' / 'run_paper.sh'), '--duration', '1e8', '--out', str(out)],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith(f'run_paper: --out: {out} has ')
    assert 'room for the 12 cases: about 43200' in res.stderr  # 12 x 1e10 steps x 3600 B, in MB
    assert not out.exists() and res.stdout == ''


def test_a_read_only_disk_is_named_as_such(ros_env, small_disk):
    disk = small_disk(64)
    subprocess.run(['mount', '-o', 'remount,ro', str(disk)], check=True)
    out = subprocess.run(['bash', str(SCRIPT), 'nominal', 'abs', '--duration', '1', '--bag', str(disk / 'bag')],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and 'Traceback' not in out.stderr, out.stderr
    assert out.stderr.strip().splitlines()[-1] == (f'run_scenario: --bag: {disk} is on a read-only file system: '
                                                  'choose another --bag')
