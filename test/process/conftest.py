"""Fixtures for process tests: a free ROS domain per test, the run script, bag helpers.

Every process these tests start runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a
ROS_DOMAIN_ID of its own (held with a lock file, so parallel test runs never share one);
every process started is stopped by PID at the end.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uwv_bringup.launch import lock_domain

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_scenario.sh'

pytest.importorskip('rclpy')


@pytest.fixture(scope='session', autouse=True)
def compiled_kernels():
    """Fill the numba cache once before any node starts (so nodes only load it)."""
    from uwv_sim.warmup import warm_up

    warm_up()


def alive(pid: int) -> bool:
    """Whether a process with this PID still exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@contextlib.contextmanager
def reserve_domain(offset: int = 0):
    """A ROS_DOMAIN_ID in [120, 220) that no other uwv test holds (a lock file), while inside."""
    for i in range(100):
        dom = 120 + (os.getpid() + offset + i) % 100
        if (fh := lock_domain(dom)) is None:  # the scripts' lock files (another user's too)
            continue
        try:
            yield dom
        finally:
            fh.close()
        return
    pytest.fail('no free ROS domain id')


@pytest.fixture
def ros_domain():
    """A ROS domain of its own for this test only."""
    with reserve_domain() as dom:
        yield dom


@pytest.fixture
def ros_env(ros_domain):
    env = dict(os.environ)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(ros_domain), PYTHONUNBUFFERED='1')
    return env


class Run:
    def __init__(self, proc: subprocess.Popen, bag: Path) -> None:
        self.proc = proc
        self.bag = bag
        self.logs = Path(str(bag) + '.logs')
        self.stdout = ''
        self.stderr = ''

    def wait(self, timeout: float = 240.0) -> int:
        self.stdout, self.stderr = self.proc.communicate(timeout=timeout)
        return self.proc.returncode

    def pids(self) -> dict[str, int]:
        f = self.logs / 'pids'
        if not f.exists():
            return {}
        return {n: int(p) for n, p in (line.split() for line in f.read_text().splitlines() if line.strip())}

    def exit_codes(self) -> dict[str, str]:
        f = self.logs / 'exit_codes'
        return dict(line.split() for line in f.read_text().splitlines() if line.strip())

    def wait_running(self, timeout: float = 90.0) -> None:
        """Until the simulator has started stepping."""
        logs = [self.logs / 'uwv_sim.log', self.logs / 'uwv_composed.log']  # its own, or --composed
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if any(log.exists() and 'all nodes ready' in log.read_text() for log in logs):
                return
            if self.proc.poll() is not None:
                raise AssertionError(f'run ended early: {self.proc.returncode}')
            time.sleep(0.05)
        raise AssertionError('the simulator never started')

    def kill_all(self) -> None:
        """Stop every process of the run that is still there (by PID)."""
        for pid in list(self.pids().values()) + [self.proc.pid]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


@pytest.fixture
def context(ros_domain, monkeypatch):
    """rclpy in the test's process, on a domain of its own, localhost only."""
    import rclpy

    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain))
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def start_run(ros_env, tmp_path):
    runs: list[Run] = []

    def start(*args: str, bag: str = 'bag', env_extra: dict | None = None) -> Run:
        path = tmp_path / bag
        env = dict(ros_env, **(env_extra or {}))
        proc = subprocess.Popen(['bash', str(SCRIPT), *args, '--bag', str(path)], cwd=ROOT, env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        r = Run(proc, path)
        runs.append(r)
        return r

    yield start
    for r in runs:
        if r.proc.poll() is None:
            r.proc.kill()
        r.kill_all()


def standin_driver(ros_env, out, *args: str, stderr=subprocess.PIPE) -> subprocess.Popen:
    """The stand-in drivers (standin_driver.py) writing their record to ``out``, with the nodes'
    Fast DDS profile, as a bridge on a vehicle would be started."""
    from uwv_ros.dds import DEFAULT_PROFILE

    return subprocess.Popen([sys.executable, str(Path(__file__).with_name('standin_driver.py')), str(out), *args],
                            env=dict(ros_env, FASTRTPS_DEFAULT_PROFILES_FILE=str(DEFAULT_PROFILE)),
                            stdout=subprocess.DEVNULL, stderr=stderr, text=True)


# the params of the stand-in drivers' IMU with --upside-down, and of a pressure port 0.2 m aft of
# and 0.1 m above the CG: level, the CG's depth is the port's + 0.1 m
MOUNTED_PARAMS = """/**:
  ros__parameters:
    sensors:
      imu:
        mount_rpy: [3.141592653589793, 0.0, 0.0]
      depth:
        position: [-0.2, 0.0, -0.1]
"""


def run_standin_driver(ros_env, out, *args: str, timeout: float = 150) -> None:
    """``standin_driver`` to its end (at most ``timeout`` s); its stderr in the error if it fails."""
    driver = standin_driver(ros_env, out, *args)
    try:
        _, stderr = driver.communicate(timeout=timeout)
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()
    assert driver.returncode == 0, stderr


def node_cmd(name: str, *ros_args: str) -> list[str]:
    """The console script of a node with the project's params files."""
    exe = Path(sys.executable).parent / name
    return [str(exe), '--ros-args', '--params-file', str(ROOT / 'params/vehicle.yaml'), '--params-file',
            str(ROOT / 'params/gains.yaml'), '--params-file', str(ROOT / 'params/nominal.yaml'),
            '-p', 'use_sim_time:=true', *ros_args]


@contextlib.contextmanager
def imu_bridge(ros_env, *ros_args: str):
    """uwv-imu-rep103 (from /imu/data unless ``ros_args`` say otherwise), its stderr kept; stopped
    with SIGINT at the end, its exit code and output then on the handle (``returncode``, ``err``)."""
    proc = subprocess.Popen([str(Path(sys.executable).parent / 'uwv-imu-rep103'), '--ros-args', *ros_args],
                            env=ros_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            proc.err = proc.communicate(timeout=20)[1]
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
