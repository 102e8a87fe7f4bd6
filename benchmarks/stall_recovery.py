"""Does a node stopped for seconds in realtime get its inputs back? (docs/reliability.md, "Not covered")

    python benchmarks/stall_recovery.py [--runs N] [--stop S] [--node uwv_controller] [--controller bs]

Each run is a 12 s realtime nominal run of `scripts/run_scenario.sh` (the supervisor reserves
its own ROS domain) whose ``--node`` is stopped (SIGSTOP) for ``--stop`` seconds, 3 s after the
stepping began, then continued. Fast DDS can leave a reader stopped for more than about a
second without some of its writers for good; the controller then stops commanding
(``reference_timeout``) and the simulator's failsafe holds the thrusters for the rest of the
run. A line per run: the failsafe's time (the stop less its 0.25 s timeout when the inputs came
back; the rest of the run when one was lost), the controller's stops and resumptions of its
commands, and the verdict; the last line counts the runs that lost an input.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DURATION_S = 12.0
STOP_AT_S = 3.0


def one_run(bag: Path, controller: str, node: str, stop_s: float) -> dict:
    proc = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'run_scenario.sh'), 'nominal', controller, '--realtime',
                             '--duration', str(DURATION_S), '--bag', str(bag)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    logs = Path(f'{bag}.logs')
    try:
        end = time.monotonic() + 90
        while not ((logs / 'uwv_sim.log').exists() and 'all nodes ready' in (logs / 'uwv_sim.log').read_text()):
            if proc.poll() is not None or time.monotonic() > end:
                raise RuntimeError(f'the run never started stepping (exit {proc.poll()}): see {logs}')
            time.sleep(0.05)
        time.sleep(STOP_AT_S)
        pids = dict(line.split() for line in (logs / 'pids').read_text().splitlines() if line.strip())
        pid = int(pids[node])
        os.kill(pid, signal.SIGSTOP)
        try:
            time.sleep(stop_s)
        finally:
            os.kill(pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    log = (logs / 'uwv_controller.log').read_text()
    stopped = re.search(r'thrusters were stopped for ([\d.]+) s', err)
    failsafe_s = float(stopped.group(1)) if stopped else 0.0
    stops, resumed = log.count('commands stopped: '), log.count('commands resumed at t = ')
    # an input lost for good: a stop of the commands never followed by their resumption, or the
    # thrusters held for much longer than the stop (the rest of the run)
    lost = stops > resumed or failsafe_s > stop_s + 1.0
    return {'exit': proc.returncode, 'failsafe_s': failsafe_s, 'stops': stops, 'resumed': resumed, 'lost': lost}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--runs', type=int, default=8)
    ap.add_argument('--stop', type=float, default=3.0, help='how long the node is stopped [s]')
    ap.add_argument('--node', default='uwv_controller')
    ap.add_argument('--controller', default='bs')
    ap.add_argument('--out', type=Path, help='keep the bags here (default: a temporary folder)')
    args = ap.parse_args(argv)
    if args.runs < 1 or not 0 < args.stop < DURATION_S - STOP_AT_S - 1:
        ap.error(f'--runs >= 1 and 0 < --stop < {DURATION_S - STOP_AT_S - 1:g} s')
    with tempfile.TemporaryDirectory(prefix='uwv-stall-') as tmp:
        base = args.out or Path(tmp)
        base.mkdir(parents=True, exist_ok=True)
        lost = 0
        for i in range(args.runs):
            r = one_run(base / f'stall_{i}', args.controller, args.node, args.stop)
            lost += r['lost']
            print(f'run {i + 1}/{args.runs}: exit {r["exit"]}, failsafe {r["failsafe_s"]:.2f} s, commands stopped '
                  f'{r["stops"]} / resumed {r["resumed"]}: {"an input LOST" if r["lost"] else "inputs back"}',
                  flush=True)
    print(f'{args.node} stopped {args.stop:g} s in realtime: {lost} of {args.runs} runs lost an input for good')
    return 0


if __name__ == '__main__':
    sys.exit(main())
