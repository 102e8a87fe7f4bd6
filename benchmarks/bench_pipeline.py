"""Speed of the ROS 2 pipeline, as ratios measured in one run (issue 11).

    scripts/_env.sh is sourced by the caller; run:  python benchmarks/bench_pipeline.py [--quick]

1. The yardsticks (benchmarks/ros_ring.py, events executor): the issue's 4-process ring with the
   critical path's types, the lighter Header ring, and a 5-process ring with today's critical
   path (sim -> estimator -> observer -> controller -> allocator); and that 5-process ring
   paced at 100 Hz from a timer (the floor of the realtime delay on this machine).
2. A 60 s lockstep nominal ANLPD run (scripts/run_scenario.sh), one process per node, composed
   with the recorder in a process of its own (``UWV_RECORDER_PIPE=0``: every publish also goes
   to a reader in another process) and composed (the default: the recorder node in the loop's
   process, its bag written through a pipe by a process of its own): the stepping (steps per
   wall second while stepping) and end to end (steps per
   wall second of the whole command, start-up, shutdown and metrics included), each divided
   by the critical ring's cycles/s, measured again after each run: a run's ratio is to the
   mean of the rings just before and just after it (the machine's speed drifts within minutes).
3. Realtime runs at 100 Hz (20 s), one process per node and composed, quiet and with a
   second (lockstep) run going: the delay from the simulator publishing a step's sensor
   readings to it receiving the matching thruster command, p50 / p99 / max.
4. The in-process runner on the same case, for the ROS / in-process ratio.
5. Sections 1-3 again with the CPUs' wake-up latency held at 0 us (``--cpu-latency 0``, Linux
   PM QoS: idle CPUs poll instead of halting; uwv_bringup/cpu_latency.py), the rings included,
   so that the ratios compare like with like. Left out without write access to
   /dev/cpu_dma_latency, or with ``--no-cpu-latency``.
Each line ends with the machine's CPU time over its measurement, by kind (steal: the share
the hypervisor gave to other virtual machines; idle; work), from /proc/stat.
Not a timed test: the numbers are reported.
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

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from ros_ring import ring  # noqa: E402


class CpuShares:
    """The machine's CPU time by kind (/proc/stat) between its creation and ``str()``: the
    share that went to other virtual machines (steal), to waiting (idle) and to work. A slow
    hour here shows as steal: the hypervisor ran someone else on our virtual CPUs. Empty off
    Linux."""

    KINDS = ('user', 'nice', 'system', 'idle', 'iowait', 'irq', 'softirq', 'steal')

    def __init__(self) -> None:
        self.start = self._read()

    @staticmethod
    def _read() -> list[int] | None:
        try:
            with open('/proc/stat') as f:
                return [int(v) for v in f.readline().split()[1:9]]
        except (OSError, ValueError):
            return None

    def __str__(self) -> str:
        end = self._read()
        if self.start is None or end is None:
            return ''
        d = dict(zip(self.KINDS, (b - a for a, b in zip(self.start, end))))
        total = sum(d.values()) or 1
        work = d['user'] + d['nice'] + d['system'] + d['irq'] + d['softirq']
        return (f' [CPU: steal {100 * d["steal"] / total:.1f} %, idle {100 * (d["idle"] + d["iowait"]) / total:.0f} %, '
                f'work {100 * work / total:.0f} %]')


def start_case(bag: Path, *args: str, env_extra: dict | None = None) -> tuple[subprocess.Popen, float]:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', **(env_extra or {}))
    env.pop('ROS_DOMAIN_ID', None)  # the supervisor reserves a free one per run
    proc = subprocess.Popen(['bash', str(ROOT / 'scripts/run_scenario.sh'), *args, '--bag', str(bag)], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, time.monotonic()


def finish_case(proc: subprocess.Popen, t0: float, bag: Path) -> dict:
    _out, err = proc.communicate(timeout=900)
    whole = time.monotonic() - t0
    if proc.returncode != 0:
        raise SystemExit(f'run failed: {err}')
    line = next(ln for ln in err.splitlines() if ln.startswith('run: {'))
    summary = json.loads(line.split(': ', 1)[1])
    summary['whole_time'] = whole
    return summary


def run_case(bag: Path, *args: str, env_extra: dict | None = None) -> dict:
    return finish_case(*start_case(bag, *args, env_extra=env_extra), bag)


def measure(tmp: Path, duration: str, quick: bool, flags: tuple[str, ...] = (), tag: str = '') -> float:
    """Sections 1-3 (the rings, the lockstep runs, the realtime runs), every run given ``flags``;
    returns the stepping of one process per node [steps/s]."""
    shares = CpuShares()
    cps = ring(3000, 'events', 'critical')
    header = ring(3000, 'events', 'header')
    five = ring(3000, 'events', 'pipeline')
    paced = ring(1500, 'events', 'pipeline', paced=100.0)
    print(f'{tag}rings (events executor): critical 4-process {cps:.0f} cycles/s (the yardstick), '
          f'Header 4-process {header:.0f}, pipeline 5-process {five:.0f}; '
          f'5-process paced at 100 Hz: round trip p50 {paced["p50_ms"]:.2f} ms, p99 {paced["p99_ms"]:.2f} ms, '
          f'max {paced["max_ms"]:.2f} ms{shares}', flush=True)
    per_node = 0.0
    before = ring(3000, 'events', 'critical')  # right before the first run (the paced ring took 15 s)
    # the composed recorder in a process of its own (UWV_RECORDER_PIPE=0), against its node in
    # the loop's process and its bag written through a pipe (the default; uwv_sim.nodes.bag_pipe)
    for i, (label, extra, env_extra) in enumerate((
            ('one process per node', (), None),
            ('composed, the recorder a process of its own', ('--composed',), {'UWV_RECORDER_PIPE': '0'}),
            ('composed', ('--composed',), None))):
        shares = CpuShares()
        s = run_case(tmp / f'{tag[:4]}lockstep{i}', 'nominal', 'anlpd', '--duration', duration, *extra, *flags,
                     env_extra=env_extra)
        stepping = s['steps'] / s['wall_time']
        per_node = per_node or stepping
        end_to_end = s['steps'] / s['whole_time']
        run_shares = str(shares)
        # the yardstick again right after the run: the machine's speed drifts within minutes, so
        # each run is judged against the mean of the rings just before and just after it
        after = ring(3000, 'events', 'critical')
        around = (before + after) / 2
        print(f'{tag}lockstep {duration} s, {label}: {s["realtime_factor"]:.2f}x real time; stepping {stepping:.0f} '
              f'steps/s = {stepping / around:.2f} x ring; whole command {s["whole_time"]:.1f} s, end to end '
              f'{end_to_end:.0f} steps/s = {end_to_end / around:.2f} x ring (the ring {before:.0f} before, '
              f'{after:.0f} after); stepping / 5-process ring {stepping / five:.2f}{run_shares}', flush=True)
        before = after
    cases = [('one process per node', (), False), ('composed', ('--composed',), False)]
    if not quick:
        cases += [('one process per node, second run going', (), True),
                  ('composed, second run going', ('--composed',), True)]
    for i, (label, extra, loaded) in enumerate(cases):
        other = start_case(tmp / f'{tag[:4]}load{i}', 'nominal', 'bs', '--duration', '60', *flags) if loaded else None
        if other is not None:
            time.sleep(4.0)  # the other run is stepping by now
        shares = CpuShares()
        r = run_case(tmp / f'{tag[:4]}realtime{i}', 'nominal', 'anlpd', '--realtime', '--duration', '20', *extra,
                     *flags)
        if other is not None:
            other[0].send_signal(signal.SIGINT)  # the supervisor stops its nodes, exits 130
            other[0].communicate(timeout=60)
        print(f'{tag}realtime 100 Hz, 20 s, {label}: sensors->command delay p50 {r["delay_p50_ms"]:.2f} ms, '
              f'p99 {r["delay_p99_ms"]:.2f} ms, max {r["delay_max_ms"]:.2f} ms; '
              f'{r["commands_missing"]} of {r["steps"]} commands missing{shares}', flush=True)
    return per_node


def main() -> None:
    from uwv_bringup import cpu_latency

    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='20 s lockstep runs, no second-run realtime case')
    ap.add_argument('--no-cpu-latency', action='store_true', help='skip section 5 (the runs with --cpu-latency 0)')
    a = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))  # the rings' domain
    duration = '20' if a.quick else '60'
    with tempfile.TemporaryDirectory() as tmp:
        stepping = measure(Path(tmp), duration, a.quick)
        if not a.no_cpu_latency:
            if not os.access(cpu_latency.DEVICE, os.W_OK):
                print(f'(section 5 left out: no write access to {cpu_latency.DEVICE})')
            else:
                fd = cpu_latency.hold(0)  # for the rings; every run holds its own too (--cpu-latency 0)
                try:
                    measure(Path(tmp), duration, a.quick, ('--cpu-latency', '0'), tag='[--cpu-latency 0] ')
                finally:
                    os.close(fd)
    from uwv_sim import load_case
    from uwv_sim import run_case as run_inprocess

    run_inprocess(load_case('nominal', 'anlpd', duration=1.0))
    shares = CpuShares()
    t0 = time.perf_counter()
    run_inprocess(load_case('nominal', 'anlpd', duration=float(duration)))
    per_s = float(duration) * 100 / (time.perf_counter() - t0)
    print(f'in-process, same case: {per_s:.0f} steps/s ({per_s / 100:.0f}x real time); '
          f'ROS stepping / in-process = {stepping / per_s:.3f}{shares}')


if __name__ == '__main__':
    main()
