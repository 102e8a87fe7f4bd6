"""``uwv-sensitivity``: one-at-a-time sensitivity of the paper comparison to the realism values.

Every realism parameter (``realism.*``, the thruster lag, ``sensors.*``) is set to each end
of its documented physical range (:data:`RANGES`, docs/plant_realism.md), all others at their
defaults; the 12 paper cases run for one seed, and each variant reports how close the result
is to Tables 5-8 (cells within x2 of 48, RMSE winners of 12, adaptive-better-in-depth pairs
of 6). Prints a Markdown table (the one in docs/plant_realism.md).

    uwv-sensitivity [--seed N] [--out FILE.md]

``--search cells|misfit`` instead moves several values at once: a coordinate search over
:data:`SEARCH` (the values the paper does not pin, each on levels inside its physical range),
from the defaults, one value at a time, each pass trying every level of every value and keeping
the best, until a pass changes nothing. The objective is lexicographic: first the orderings the
issue asks for (>= 10 of 12 RMSE winners and the adaptive law better in depth in 6 of 6 pairs),
then ``cells`` (cells within x2; ties go to the smaller distance of the cells outside from the
band, :func:`excess`) or ``misfit`` (the sum over the 48 cells of
ln(ours / paper)^2, a least-squares calibration). The cases run on a local Dask cluster
(``--workers``). It prints each step and the best plant as a params file (``--out FILE.yaml``).
docs/plant_realism.md section 6 gives what both searches find.

    uwv-sensitivity --search cells|misfit [--seed N] [--workers N] [--out FILE.yaml]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from uwv_analysis.paper_data import PAPER
from uwv_analysis.report import KEYS, fidelity
from uwv_control.registry import CONTROLLERS
from uwv_dynamics.paramfile import nest

from .parallel import client, default_workers, gather, map_ordered
from .runner import run_case
from .scenarios import PARAMS_DIR, SCENARIOS, load_case

__all__ = ['RANGES', 'SEARCH', 'variant_rows', 'search_overrides', 'coordinate_search', 'main']

SIX = 6
# key -> (low end, high end, unit / note): the physical ranges of docs/plant_realism.md
RANGES: dict[str, tuple] = {
    'realism.net_buoyancy_offset': (-2.0, 2.0, 'N'),
    'realism.thrust_gain': ([0.8] * SIX, [1.1] * SIX, 'all thrusters'),
    'realism.dead_band': ([0.06] * SIX, [0.09] * SIX, 'all thrusters'),
    'realism.dead_time': (0.0, 0.03, 's'),
    'realism.added_mass_scale': ([0.7] * SIX, [1.5] * SIX, 'all DOF'),
    'realism.damping_linear_scale': ([0.0] * SIX, [3.0] * SIX, 'all DOF'),
    'realism.damping_quadratic_scale': ([0.5] * SIX, [2.0] * SIX, 'all DOF'),
    'realism.r_g_offset': ([-0.001, -0.001, -0.005], [0.001, 0.001, 0.005], 'm'),
    'realism.r_b_offset': ([0.0, 0.0, -0.005], [0.0, 0.0, 0.005], 'm'),
    'realism.tether_drag': (0.0, 30.0, 'N s^2/m^2'),
    'realism.tether_force': ([0.0, 0.0, 0.0], [-1.0, 0.0, 0.3], 'N'),
    'realism.tether_yaw_torque': (-0.1, 0.1, 'N m'),
    'thrusters.time_constant': (0.04, 0.15, 's'),
    'sensors.depth.noise_std': (0.002, 0.02, 'm'),
    'sensors.depth.rate': (50.0, 100.0, 'Hz'),
    'sensors.depth.delay': (0.01, 0.04, 's'),
    'sensors.imu.yaw_noise_std': (5.0e-6, 0.0087, 'rad'),
    'sensors.imu.yaw_drift': (0.0, 1.45e-3, 'rad/s'),
    'sensors.imu.delay': (0.0, 0.02, 's'),
}


# The values a joint search may move (the ones no measurement of Leonard pins), each on levels
# inside its RANGES; "key[i]" is item i of a vector. The thrust gain scales all six together.
SEARCH: dict[str, tuple[float, ...]] = {
    'realism.net_buoyancy_offset': (-1.0, -0.4, 0.0, 0.4, 0.8, 1.2, 1.6, 2.0),
    'realism.thrust_gain': (0.82, 0.87, 0.92, 0.97, 1.0, 1.05, 1.1),
    'thrusters.time_constant': (0.04, 0.05, 0.06, 0.08, 0.1, 0.12),
    'realism.dead_time': (0.0, 0.01, 0.02, 0.03),
    'realism.added_mass_scale[2]': (0.7, 1.0, 1.2, 1.5),
    'realism.added_mass_scale[5]': (0.7, 1.0, 1.2, 1.5),
    'realism.damping_linear_scale[2]': (0.0, 0.75, 1.5, 2.25, 3.0),
    'realism.damping_linear_scale[5]': (0.0, 0.75, 1.5, 2.25, 3.0),
    'realism.damping_quadratic_scale[2]': (0.5, 0.9, 1.2, 1.6, 2.0),
    'realism.damping_quadratic_scale[5]': (0.5, 0.9, 1.2, 1.6, 2.0),
    'sensors.depth.noise_std': (0.00016, 0.0005, 0.001, 0.002),
    'sensors.depth.delay': (0.01, 0.02, 0.03, 0.04),
    'sensors.imu.yaw_noise_std': (5.0e-6, 5.0e-5, 1.0e-4, 1.7e-4),
    'realism.tether_yaw_torque': (-0.1, -0.05, 0.0, 0.05, 0.1),
}


def _base() -> dict:
    """The merged params files (parsed once per process, as for the sweeps)."""
    from .sweep import _base_doc_cached

    return _base_doc_cached('nominal')


def _lookup(doc: Mapping, dotted: str) -> Any:
    for part in dotted.split('.'):
        doc = doc[part]
    return doc


def search_defaults(base: Mapping | None = None) -> dict[str, float]:
    """The default of every :data:`SEARCH` value (the thrust gain as the mean of the six)."""
    base = _base() if base is None else base
    out = {}
    for key in SEARCH:
        name, _, index = key.partition('[')
        value = _lookup(base, name)
        if key == 'realism.thrust_gain':
            value = round(sum(value) / len(value), 6)
        elif index:
            value = value[int(index[:-1])]
        out[key] = float(value)
    return out


def search_overrides(values: Mapping[str, float], base: Mapping | None = None) -> dict:
    """The nested overrides for a point of the search: ``key[i]`` sets one item of the default
    vector; ``realism.thrust_gain`` scales the six defaults to that mean (each kept in 0.8-1.1)."""
    base = _base() if base is None else base
    flat: dict[str, Any] = {}
    for key, value in values.items():
        name, _, index = key.partition('[')
        if key == 'realism.thrust_gain':
            gains = _lookup(base, name)
            mean = sum(gains) / len(gains)
            flat[name] = [round(min(1.1, max(0.8, g * value / mean)), 6) for g in gains]
        elif index:
            vec = list(flat.get(name, _lookup(base, name)))
            vec[int(index[:-1])] = value
            flat[name] = vec
        else:
            flat[name] = value
    return nest(flat)


def coordinate_search(levels: Mapping[str, Sequence[float]], start: Mapping[str, float],
                      evaluate: Callable[[list[dict]], list[tuple]], passes: int = 4,
                      progress: Callable[[str, dict, tuple], None] | None = None) -> tuple[dict, tuple]:
    """Maximise a key over a grid one coordinate at a time: in each pass, for every name, try
    all its other levels (``evaluate`` takes the list of points, returns their keys) and move
    to the best if it beats the current point; stop after a pass without a move."""
    x = dict(start)
    best = evaluate([x])[0]
    for _ in range(passes):
        moved = False
        for name, values in levels.items():
            points = [dict(x, **{name: v}) for v in values if v != x[name]]
            keys = evaluate(points)
            i = max(range(len(keys)), key=keys.__getitem__)
            if keys[i] > best:
                x, best, moved = points[i], keys[i], True
            if progress:
                progress(name, x, best)
        if not moved:
            break
    return x, best


def misfit(rows: list[dict]) -> float:
    """Sum over the cells of ln(ours / paper)^2."""
    return sum(math.log(r[k] / r['paper'][k]) ** 2 for r in rows for k in KEYS)


def excess(rows: list[dict]) -> float:
    """Sum over the cells of how far each lies outside the x2 band, (|ln(ours / paper)| - ln 2)^2
    (0 inside): the distance to the next cell, the cell count's tie-break."""
    return sum(max(0.0, abs(math.log(r[k] / r['paper'][k])) - math.log(2.0)) ** 2 for r in rows for k in KEYS)


def judge(rows: list[dict]) -> dict:
    f = fidelity(rows)
    return {'cells': f['cells_within'], 'of': f['cells'], 'winners': f['winners'],
            'rows_compared': f['rows_compared'], 'depth_pairs': _depth_pairs(rows),
            'misfit': misfit(rows), 'excess': excess(rows), 'misses': f['misses']}


def _search_point(values: dict, seed: int, scenarios: Sequence[str] = SCENARIOS) -> dict:
    return judge(variant_rows(search_overrides(values), seed, scenarios=scenarios))


def _search_key(j: dict, objective: str) -> tuple:
    """The lexicographic key. The orderings come first: the adaptive law better in depth in
    every pair of the scenarios judged, and the paper's winner in all RMSE rows but one in six
    (10 of 12 over the three scenarios, 3 of 4 in one)."""
    rows = j['rows_compared']
    ok = j['winners'] >= rows - math.ceil(rows / 6) and j['depth_pairs'] == rows // 2
    return (ok, j['cells'], -j['excess']) if objective == 'cells' else (ok, -j['misfit'], j['cells'])


def run_search(objective: str, seed: int, workers: int | None = None, progress=None,
               scenarios: Sequence[str] = SCENARIOS, on_start: Callable[[dict], None] | None = None,
               judge_all: bool = False) -> tuple[dict, dict, dict | None]:
    """The coordinate search on a local Dask cluster, judged on the cases of ``scenarios`` only
    (all three by default; ``('nominal',)`` calibrates on Scenario 1 and leaves the other two as
    a check). The start is the defaults (the same plant as no overrides: the same bits), and
    ``on_start`` gets its judgement as soon as it is in. Returns the best point, its judgement
    there and, with ``judge_all``, its judgement on all twelve cases (run on the same cluster)."""
    judged: dict[tuple, dict] = {}
    with client(workers) as c:

        def evaluate(points: list[dict]) -> list[tuple]:
            todo = [p for p in points if tuple(sorted(p.items())) not in judged]
            n = len(todo)
            futures = c.map(_search_point, todo, [seed] * n, [tuple(scenarios)] * n, pure=False)
            for p, j in zip(todo, gather(futures)):
                judged[tuple(sorted(p.items()))] = j
            return [_search_key(judged[tuple(sorted(p.items()))], objective) for p in points]

        start = search_defaults()
        evaluate([start])
        if on_start:
            on_start(judged[tuple(sorted(start.items()))])
        x, _ = coordinate_search(SEARCH, start, evaluate, progress=progress)
        everything = None
        if judge_all:
            rows = gather(c.map(_case_row, [(search_overrides(x), seed, scen, ctrl) for scen in SCENARIOS
                                              for ctrl in CONTROLLERS], pure=False))
            everything = judge(rows)
    return x, judged[tuple(sorted(x.items()))], everything


def _search_yaml(values: Mapping[str, float], j: dict, objective: str, seed: int,
                 fit_on: Sequence[str] = SCENARIOS, fit: dict | None = None) -> str:
    """The plant found as a params file; the header gives its judgement over all 12 cases and,
    for a calibration on some scenarios, the judgement there."""
    import yaml

    where = '' if tuple(fit_on) == tuple(SCENARIOS) else f' --fit-on {",".join(fit_on)}'
    lines = [f'# uwv-sensitivity --search {objective}{where} --seed {seed}: {j["cells"]}/48 cells within x2, '
             f'{j["winners"]}/12 RMSE winners, adaptive better in depth {j["depth_pairs"]}/6, '
             f'misfit {j["misfit"]:.2f}']
    if fit is not None and where:
        lines.append(f'# on the cases it was fitted to ({", ".join(fit_on)}): {fit["cells"]}/{fit["of"]} cells, '
                     f'misfit {fit["misfit"]:.2f}; on the others: {j["cells"] - fit["cells"]}/{48 - fit["of"]} '
                     f'cells, misfit {j["misfit"] - fit["misfit"]:.2f}')
    lines.append('# (docs/plant_realism.md section 6)')
    body = {'/**': {'ros__parameters': search_overrides(values)}}
    return '\n'.join(lines) + '\n' + yaml.safe_dump(body, sort_keys=True, default_flow_style=None)


def _case_row(item: tuple, params_dir: Path = PARAMS_DIR) -> dict:
    """One case's metrics beside the paper's: ``item`` is (overrides, seed, scenario, controller)."""
    overrides, seed, scen, ctrl = item
    m = run_case(load_case(scen, ctrl, params_dir, seed=seed, overrides=overrides)).metrics()
    return {'scenario': scen, 'controller': ctrl, **m, 'paper': dict(zip(KEYS, PAPER[scen][ctrl]))}


def variant_rows(overrides: dict | None, seed: int, params_dir: Path = PARAMS_DIR,
                 scenarios: Sequence[str] = SCENARIOS) -> list[dict]:
    return [_case_row((overrides, seed, scen, ctrl), params_dir) for scen in scenarios for ctrl in CONTROLLERS]


def _depth_pairs(rows: list[dict]) -> int:
    by = {(r['scenario'], r['controller']): r['rmse_z_m'] for r in rows}
    return sum(by[(s, a)] < by[(s, b)] for s in SCENARIOS for a, b in (('abs', 'bs'), ('anlpd', 'nlpd'))
               if (s, a) in by and (s, b) in by)


def _line(name: str, rows: list[dict]) -> str:
    f = fidelity(rows)
    by = {(r['scenario'], r['controller']): r for r in rows}
    nz = ' / '.join(f'{by[("nominal", c)]["rmse_z_m"] * 1e3:.2f}' for c in CONTROLLERS)
    npsi = ' / '.join(f'{by[("nominal", c)]["rmse_psi_deg"]:.3f}' for c in CONTROLLERS)
    return (f'| {name} | {f["cells_within"]}/48 | {f["winners"]}/12 | {_depth_pairs(rows)}/6 | {nz} | {npsi} |')


def _write(out: Path | None, text: str) -> int:
    """Write --out (0), or say why not (1: the text still goes to stdout)."""
    if out is None:
        return 0
    try:
        out.write_text(text)
    except OSError as exc:  # a disk that filled meanwhile
        print(f'uwv-sensitivity: cannot write {out} ({exc.strerror})', file=sys.stderr)
        return 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C: the cluster (if any) is closed by now
        print('uwv-sensitivity: interrupted; nothing was written', file=sys.stderr)
        return 130


def _main(argv: Sequence[str] | None) -> int:
    p = argparse.ArgumentParser(prog='uwv-sensitivity', description=__doc__.split('\n\n')[0])
    p.add_argument('--seed', type=int, default=1, help='the noise seed of every run (default 1)')
    p.add_argument('--out', type=Path, default=None,
                   help='also write the table (FILE.md) or, with --search, the best plant as a params file '
                        '(FILE.yaml)')
    p.add_argument('--search', choices=('cells', 'misfit'), default=None,
                   help='a joint coordinate search instead of the one-at-a-time table')
    p.add_argument('--workers', type=int, default=None, help='Dask worker processes (default: the cores)')
    p.add_argument('--fit-on', default=','.join(SCENARIOS),
                   help='--search: judge the points on these scenarios only (comma-separated; e.g. nominal '
                        'calibrates on Scenario 1 and keeps the others as a check)')
    args = p.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        p.error(f'--workers: expected an integer >= 1, got {args.workers}')
    fit_on = tuple(s.strip() for s in args.fit_on.split(',') if s.strip())
    unknown = [s for s in fit_on if s not in SCENARIOS]
    if unknown or not fit_on:
        p.error(f'--fit-on: expected scenarios among {", ".join(SCENARIOS)}, got {args.fit_on!r}')
    fit_on = tuple(s for s in SCENARIOS if s in fit_on)
    from .batch import output_problem

    if why := output_problem(args.out, '--out'):  # before the runs, not after them
        print(f'uwv-sensitivity: {why}', file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    if args.search:
        def on_start(start: dict) -> None:
            print(f'defaults on {",".join(fit_on)}: {start["cells"]}/{start["of"]} cells, '
                  f'{start["winners"]}/{start["rows_compared"]} winners, {start["depth_pairs"]}/'
                  f'{start["rows_compared"] // 2} pairs, misfit {start["misfit"]:.2f}', file=sys.stderr, flush=True)

        def progress(name: str, x: dict, key: tuple) -> None:
            print(f'{time.perf_counter() - t0:6.0f} s  {name} = {x[name]:g}  -> {key}', file=sys.stderr, flush=True)

        whole = fit_on == tuple(SCENARIOS)
        x, fit, everything = run_search(args.search, args.seed, args.workers, progress, scenarios=fit_on,
                                        on_start=on_start, judge_all=not whole)
        j = fit if whole else everything
        text = _search_yaml(x, j, args.search, args.seed, fit_on, fit)
        code = _write(args.out, text)
        print(text)
        print('cells outside x2: ' + '; '.join(j['misses']), file=sys.stderr)
        return code
    lines = ['| variant | cells within x2 | RMSE winners | adaptive better in depth | nominal RMSE_z [mm] '
             'BS / ABS / NLPD / ANLPD | nominal RMSE_psi [deg] BS / ABS / NLPD / ANLPD |',
             '|---|---|---|---|---|---|']
    names, items = ['**defaults**'], [(None, args.seed)]
    for key, (lo, hi, unit) in RANGES.items():
        for value in (lo, hi):
            shown = value if not isinstance(value, list) else (value[0] if len(set(value)) == 1 else value)
            names.append(f'`{key}` = {shown} ({unit})')
            items.append((nest({key: value}), args.seed))
    done = []

    def tick(_rows: list[dict]) -> None:
        done.append(1)
        print(f'{time.perf_counter() - t0:6.0f} s  {len(done)}/{len(items)} variants', file=sys.stderr, flush=True)

    workers = default_workers(12 * len(items)) if args.workers is None else args.workers
    for name, rows in zip(names, map_ordered(variant_rows, items, workers, tick)):
        lines.append(_line(name, rows))
    text = '\n'.join(lines) + '\n'
    code = _write(args.out, text)
    print(text)
    print(f'{len(lines) - 2} variants x 12 cases in {time.perf_counter() - t0:.0f} s', file=sys.stderr)
    return code


if __name__ == '__main__':
    sys.exit(main())
