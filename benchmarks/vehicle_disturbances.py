"""Does the vehicle-side loop keep its commands on time when the host does what hosts do?

    python benchmarks/vehicle_disturbances.py --case monitor [--runs N]
    python benchmarks/vehicle_disturbances.py --case recorder-stop [--stop S] [--runs N]

Each run is `scripts/run_vehicle.sh abs` (bounded writer history, `--writer-depth 100`) on the
stand-in drivers of the process tests (`test/process/standin_driver.py`, the IMU and depth on
the wall clock at 100 Hz, 2500 ticks), on a ROS domain of its own. Two seconds after the
drivers start ticking:

- ``monitor``: a monitoring process (plain rclpy, reading `/uwv/odom` and `/uwv/wrench_cmd`,
  as a plot or `ros2 topic echo` would) joins the graph, listens for 1.5 s and leaves; eight
  times, 0.5 s apart. Each one is a new DDS participant that every node discovers and matches.
- ``recorder-stop``: the recorder is stopped (SIGSTOP) for ``--stop`` seconds and continued
  for 0.3 s, again and again for 15 s: a reader that takes nothing and holds what it has.

A line per run: the commands the drivers got (of 2500), their delay after the reading of their
step (p50, p99, max, how many over 100 ms), and how many pauses of the loop's processes (not
the recorder's) the supervisor named at the end. Measured results: docs/vehicle.md.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uwv_bringup.launch import DomainLock  # noqa: E402
from uwv_ros.dds import DEFAULT_PROFILE  # noqa: E402

TICKS = 2500
LOOP = 'uwv_estimator,uwv_trajectory,uwv_observer,uwv_controller,uwv_allocator,uwv_recorder'
LOOP_PROCESSES = ('uwv_trajectory', 'uwv_estimator', 'uwv_observer', 'uwv_controller', 'uwv_allocator')
MONITOR = '''
import time
import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
rclpy.init()
node = rclpy.create_node("monitor")
got = [0]
node.create_subscription(Odometry, "/uwv/odom", lambda m: got.__setitem__(0, got[0] + 1), 10)
node.create_subscription(WrenchStamped, "/uwv/wrench_cmd", lambda m: None, 10)
end = time.monotonic() + 1.5
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
print(got[0])
'''


def _wait_for(path: Path, text: str, proc: subprocess.Popen, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and text in path.read_text():
            return
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    raise RuntimeError(f'no {text!r} from {proc.args[1]}: {path.read_text() if path.exists() else ""}')


def _pids(bag: Path) -> dict[str, int]:
    f = Path(f'{bag}.logs') / 'pids'
    return {n: int(p) for n, p in (ln.split() for ln in f.read_text().splitlines() if ln.strip())}


def one_run(tmp: Path, case: str, stop_s: float) -> dict:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    lock = DomainLock()
    env['ROS_DOMAIN_ID'] = str(lock.acquire())
    bag, err, out = tmp / 'bag', tmp / 'run_vehicle.err', tmp / 'driver.json'
    with open(err, 'w') as fh:
        proc = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'run_vehicle.sh'), 'abs', '--bag', str(bag),
                                 '--writer-depth', '100'], env=env, stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=fh, text=True)
    driver = subprocess.Popen([sys.executable, str(ROOT / 'test' / 'process' / 'standin_driver.py'), str(out), '--wall',
                               '--steps', str(TICKS), '--wait-for', LOOP],
                              env=dict(env, FASTRTPS_DEFAULT_PROFILES_FILE=str(DEFAULT_PROFILE)),
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(err, 'connected after', proc, 90)
        ticking = Path(f'{out}.ticking')
        while not ticking.exists() and driver.poll() is None:
            time.sleep(0.05)
        time.sleep(2.0)
        events = 0
        if case == 'monitor':
            for _ in range(8):
                subprocess.run([sys.executable, '-c', MONITOR], env=env, capture_output=True, timeout=60, check=True)
                events += 1
                time.sleep(0.5)
        else:
            recorder = _pids(bag)['uwv_recorder']
            end = time.monotonic() + 15.0
            while time.monotonic() < end:
                os.kill(recorder, signal.SIGSTOP)
                try:
                    time.sleep(stop_s)
                finally:
                    os.kill(recorder, signal.SIGCONT)
                events += 1
                time.sleep(0.3)
        if driver.wait(timeout=120) != 0:
            raise RuntimeError(f'the stand-in drivers failed: {driver.stderr.read()}')
        cmds = json.loads(out.read_text())['commands']
        delays = np.array([c['delay_ms'] for c in cmds if c['delay_ms'] is not None])
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        text = err.read_text()
        pauses = [ln for ln in text.splitlines()
                  if any(ln.startswith(f"run_vehicle: {n}'s loop did not run for ") for n in LOOP_PROCESSES)]
        return {'events': events, 'commands': len(cmds), 'p50': float(np.median(delays)),
                'p99': float(np.percentile(delays, 99)), 'max': float(delays.max()),
                'over_100': int((delays > 100.0).sum()), 'loop_pauses': len(pauses)}
    finally:
        for p in (proc, driver):
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)
        logs = Path(f'{bag}.logs')
        if (logs / 'pids').exists():
            for pid in _pids(bag).values():
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--case', choices=('monitor', 'recorder-stop'), required=True)
    ap.add_argument('--stop', type=float, default=2.0, help='recorder-stop: each stop [s] (default 2)')
    ap.add_argument('--runs', type=int, default=2)
    a = ap.parse_args(argv)
    if a.runs < 1 or a.stop <= 0:
        ap.error('--runs must be >= 1 and --stop > 0')
    late = 0
    for i in range(a.runs):
        with tempfile.TemporaryDirectory(prefix='uwv-disturb-') as d:
            r = one_run(Path(d), a.case, a.stop)
        what = 'monitors joined' if a.case == 'monitor' else f'stops of {a.stop:g} s'
        print(f'run {i + 1}: {r["events"]} {what}: {r["commands"]} of {TICKS} commands, delay p50 {r["p50"]:.1f} / '
              f'p99 {r["p99"]:.1f} / max {r["max"]:.0f} ms, {r["over_100"]} over 100 ms; '
              f'pauses of the loop named: {r["loop_pauses"]}', flush=True)
        late += r['over_100'] > 0 or r['loop_pauses'] > 0
    print(f'{late} of {a.runs} runs with a command over 100 ms late or a pause of the loop')
    return 0


if __name__ == '__main__':
    sys.exit(main())
