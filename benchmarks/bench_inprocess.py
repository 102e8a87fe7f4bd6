"""Speed of the in-process closed loop: simulated seconds per wall-clock second.

    python benchmarks/bench_inprocess.py [--repeat N]

Runs the 60 s nominal scenario (100 Hz control, 1 kHz plant RK4) for each controller after
one warm-up run (numba compiles on first use, cached on disk afterwards), and reports the
real-time factor and the cost per control step. Not a timed test: the ratio is reported.
"""

from __future__ import annotations

import argparse
import statistics
import time

from uwv_sim import load_case, run_case


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--scenario', default='nominal')
    args = ap.parse_args()
    t0 = time.perf_counter()
    run_case(load_case(args.scenario, 'anlpd', duration=1.0))
    print(f'warm-up (compile or load the numba cache): {time.perf_counter() - t0:.2f} s')
    print(f'{"controller":10s} {"real-time factor":>18s} {"us per 10 ms step":>18s}')
    for ctrl in ('bs', 'abs', 'nlpd', 'anlpd'):
        case = load_case(args.scenario, ctrl)
        factors = []
        for _ in range(args.repeat):
            r = run_case(case)
            factors.append(r.realtime_factor)
        f = statistics.median(factors)
        print(f'{ctrl:10s} {f:17.0f}x {1e6 * 0.01 / f:18.1f}')
    print('(60 s scenario, 6000 control steps, 60000 plant sub-steps; median of', args.repeat, 'runs)')


if __name__ == '__main__':
    main()
