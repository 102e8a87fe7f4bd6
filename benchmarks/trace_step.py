"""Where one step's time goes: the median timeline of a traced run, or its hops.

    UWV_TRACE=DIR scripts/run_scenario.sh ... ;  python benchmarks/trace_step.py DIR [--hops]

``--hops`` (lockstep or realtime): for every step, the time from the simulator publishing the
IMU reading to the estimator publishing /uwv/odom, to the observer publishing its estimate,
the controller its wrench, the allocator the thruster command, and the simulator receiving
it; p50 / p99 / max of each hop and of the whole path [ms].

Every node writes DIR/<node>.trace (monotonic ns, event, topic) when UWV_TRACE is set: P/p at
the start/end of a publish, R/r at the start/end of a subscription callback. The clock is the
host's CLOCK_MONOTONIC, shared by the processes. Each event is placed in the step whose sim
publish started last before it; the table gives, per (node, event, topic, n-th in the step),
the median offset from the step's start [us], and at the end the median step length and the
number of publishes and deliveries per step.
"""

from __future__ import annotations

import bisect
import statistics
import sys
from collections import defaultdict
from pathlib import Path


def load(folder: Path) -> dict[str, list[tuple[int, str, str]]]:
    out = {}
    for f in sorted(folder.glob('*.trace')):
        rows = []
        for line in f.read_text().splitlines():
            t, e, topic = line.split(' ', 2)
            rows.append((int(t), e, topic))
        out[f.stem] = rows
    return out


HOPS = [('uwv_estimator', 'P', '/uwv/odom'), ('uwv_observer', 'P', '/uwv/disturbance_estimate'),
        ('uwv_controller', 'P', '/uwv/wrench_cmd'), ('uwv_allocator', 'P', '/uwv/thrusters/cmd'),
        ('uwv_sim', 'R', '/uwv/thrusters/cmd')]


def hops(traces: dict[str, list[tuple[int, str, str]]]) -> None:
    starts = [t for t, e, topic in traces['uwv_sim'] if e == 'P' and topic == '/uwv/sensors/imu']
    events = {k: sorted(t for t, e, topic in traces[k[0]] if e == k[1] and topic == k[2]) for k in HOPS}
    rows = []
    for s in starts[len(starts) // 10:-2]:
        prev, seg = s, []
        for k in HOPS:
            i = bisect.bisect_left(events[k], prev)
            if i >= len(events[k]):
                break
            seg.append((events[k][i] - prev) / 1e6)
            prev = events[k][i]
        if len(seg) == len(HOPS):
            rows.append(seg)

    def stats(v: list[float]) -> str:
        v = sorted(v)
        return f'p50 {statistics.median(v):6.2f}  p99 {v[int(0.99 * (len(v) - 1))]:6.2f}  max {v[-1]:6.2f}'

    print(f'{len(rows)} steps; hop -> ms')
    for j, (node, _e, topic) in enumerate(HOPS):
        print(f'  to {node:15s} {topic:28s} {stats([r[j] for r in rows])}')
    print(f'  {"whole path":47s} {stats([sum(r) for r in rows])}')


def main(argv: list[str]) -> None:
    traces = load(Path(argv[0]))
    if '--hops' in argv[1:]:
        hops(traces)
        return
    sim = traces['uwv_sim']
    # a step starts at the sim's first publish after it received a command (or the first one)
    starts = []
    armed = True
    for t, e, topic in sim:
        if e == 'R' and topic == '/uwv/thrusters/cmd':
            armed = True
        elif e == 'P' and armed:
            starts.append(t)
            armed = False
    starts = starts[len(starts) // 10:-2]  # skip the start-up transient and the end
    offsets = defaultdict(list)
    per_step_pub = defaultdict(int)
    per_step_recv = defaultdict(int)
    for node, rows in traces.items():
        seen = defaultdict(int)
        last_step = None
        for t, e, topic in rows:
            i = bisect.bisect_right(starts, t) - 1
            if i < 0 or i >= len(starts) - 1:
                continue
            if i != last_step:
                seen.clear()
                last_step = i
            key = (node, e, topic, seen[(e, topic)])
            seen[(e, topic)] += 1
            offsets[key].append(t - starts[i])
            if e == 'P':
                per_step_pub[node] += 1
            elif e == 'R':
                per_step_recv[node] += 1
    n = len(starts) - 1
    print(f'{"median us":>10s}  {"node":15s} ev {"topic":34s}')
    for key, vals in sorted(offsets.items(), key=lambda kv: statistics.median(kv[1])):
        if len(vals) < n // 2:
            continue
        node, e, topic, j = key
        print(f'{statistics.median(vals) / 1e3:10.0f}  {node:15s} {e}  {topic}{"" if j == 0 else f" #{j + 1}"}')
    lengths = [b - a for a, b in zip(starts, starts[1:])]
    print(f'\nstep: median {statistics.median(lengths) / 1e3:.0f} us over {n} steps')
    print('publishes per step:', {k: round(v / n, 2) for k, v in per_step_pub.items()})
    print('callbacks per step:', {k: round(v / n, 2) for k, v in per_step_recv.items()},
          f'total {sum(per_step_recv.values()) / n:.1f} (the recorder not traced)')


if __name__ == '__main__':
    main(sys.argv[1:])
