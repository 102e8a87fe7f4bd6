"""``uwv-sweep``: Monte-Carlo sweeps of paired cases on Dask, on one machine or a cluster.

    uwv-sweep SPEC.yaml --out DIR [--workers N] [--scheduler tcp://HOST:PORT]

Without ``--scheduler`` a ``distributed.LocalCluster`` of N single-threaded worker processes
(default: the cores) runs the cases; with it, an existing Dask cluster does, by the same code
path. Each case is the in-process runner (``uwv-batch``'s code), so a row equals ``uwv-batch``
for the same case.

The spec (YAML)::

    scenarios: [nominal, parametric, load_drop]   # names or params files
    controllers: [bs, abs, nlpd, anlpd]           # names or module:Class
    observers: [agsta_eso, my_leso:LinearEso]     # optional (default [agsta_eso]): names or module:Class
    seeds: [1, 2, 3]                              # or {from: 1, to: 100}
    duration: 60.0                                # optional override [s]
    draws: 50                                     # parameter draws per seed (default 1)
    case_timeout: 120                             # optional [s]: each case in a child process, killed at
                                                  # this limit (a row "timeout: ..."); default none
    vary:                                         # any params key, dotted; list items as key[i]
      plant.net_buoyancy_scale: {uniform: [0.5, 2.5]}
      plant.damping_linear_scale[5]: {normal: [1.0, 0.2]}
      thrusters.time_constant: {values: [0.05, 0.1, 0.15]}

Cases = scenarios x controllers x observers x seeds x draws (the case id names a plugin observer as
``controller@observer``). The values of draw d of seed s come
from ``numpy.random.default_rng([s, d])``, one value per varied key in the spec's order, so every
scenario, controller and observer of the same (seed, draw) sees the same values (a paired
comparison).

Results, written as cases finish: ``DIR/results.jsonl`` (one line per finished case, flushed:
nothing finished is lost on Ctrl-C or a killed worker) and ``DIR/results.parquet`` (the same
rows, rewritten as cases finish and at the end); ``DIR/spec.yaml`` (the spec as run; another
spec into the same DIR is an error); ``DIR/summary.md`` (per scenario x controller: median, IQR
and p5-p95 of each metric; the paired win rate and median ratio of each adaptive law over its
partner); ``DIR/figures/`` (box plots per controller; each metric against each varied key).
Rerunning the same command skips the finished cases.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import re
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uwv_dynamics.errors import ConfigError, UWVError
from uwv_dynamics.paramfile import safe_load
from uwv_dynamics.validation import as_seconds
from uwv_observer.registry import DEFAULT as DEFAULT_OBSERVER

from .parallel import client as dask_client
from .parallel import result_of

__all__ = ['SweepSpec', 'load_spec', 'cases', 'run_one', 'run_sweep', 'summary_markdown', 'figures', 'main']

METRICS = ('rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi', 'rmse_z_true_m', 'rmse_psi_true_deg',
           'est_rmse_z_n', 'est_rmse_psi_nm')
PAIRS = (('abs', 'bs'), ('anlpd', 'nlpd'))
_KEY = re.compile(r'^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)+)(?:\[(\d+)\])?$')


@dataclass(frozen=True)
class Vary:
    key: str  # as written, e.g. plant.damping_linear_scale[5]
    path: tuple[str, ...]
    index: int | None
    kind: str  # uniform | normal | values
    args: tuple

    def draw(self, rng: np.random.Generator):
        if self.kind == 'uniform':
            return float(rng.uniform(*self.args))
        if self.kind == 'normal':
            return float(rng.normal(*self.args))
        return self.args[int(rng.integers(len(self.args)))]


@dataclass(frozen=True)
class SweepSpec:
    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    duration: float | None
    draws: int
    vary: tuple[Vary, ...]
    raw: Mapping[str, Any]
    observers: tuple[str, ...] = (DEFAULT_OBSERVER,)
    case_timeout: float | None = None  # [s] wall clock per case (each in a child process), or none


def _names(d: Mapping, key: str) -> tuple[str, ...]:
    v = d.get(key)
    if isinstance(v, str) or not isinstance(v, list) or not v or not all(isinstance(s, str) and s for s in v):
        raise ConfigError(f'{key}: expected a non-empty list of names, got {v!r}')
    return tuple(v)


def load_spec(doc: Mapping[str, Any], check_cases: bool = True) -> SweepSpec:
    """Validate a spec mapping; every error names its key, before anything runs.
    ``check_cases`` also loads a case per scenario with the varied keys set (the workers, given a
    spec the client has checked, skip it)."""
    from uwv_control.registry import info
    from uwv_sim.scenarios import check_ros_reads, scenario_path

    if not isinstance(doc, Mapping):
        raise ConfigError(f'spec: expected a mapping, got {type(doc).__name__}')
    known = {'scenarios', 'controllers', 'observers', 'seeds', 'duration', 'draws', 'vary', 'case_timeout'}
    for k in doc:
        if k not in known:
            raise ConfigError(f'{k}: unknown key; expected {", ".join(sorted(known))}')
    scenarios = _names(doc, 'scenarios')
    for s in scenarios:
        check_ros_reads(scenario_path(s))  # a user's file: refused as the nodes would
    controllers = _names(doc, 'controllers')
    for c in controllers:
        info(c)
    from uwv_observer.registry import observer_class

    observers = _names(doc, 'observers') if 'observers' in doc else (DEFAULT_OBSERVER,)
    for o in observers:
        observer_class(o)
    if len(set(observers)) != len(observers):
        raise ConfigError(f'observers: expected each observer once, got {list(observers)!r}')
    seeds_doc = doc.get('seeds')
    if isinstance(seeds_doc, Mapping) and set(seeds_doc) == {'from', 'to'}:
        a, b = seeds_doc['from'], seeds_doc['to']
        if not (isinstance(a, int) and isinstance(b, int) and 0 <= a <= b):
            raise ConfigError(f'seeds: expected from <= to, integers >= 0, got {dict(seeds_doc)!r}')
        seeds = tuple(range(a, b + 1))
    elif isinstance(seeds_doc, list) and seeds_doc and all(isinstance(s, int) and s >= 0 for s in seeds_doc):
        seeds = tuple(seeds_doc)
    else:
        raise ConfigError(f'seeds: expected a non-empty list of integers >= 0 or {{from: A, to: B}}, got {seeds_doc!r}')
    duration = doc.get('duration')
    if duration is not None:
        if isinstance(duration, str):  # a YAML string is not a number, even if it reads as one
            raise ConfigError(f'duration: expected a number of seconds > 0, got {duration!r}')
        as_seconds(duration, 'duration')
    case_timeout = doc.get('case_timeout')
    if case_timeout is not None:
        if isinstance(case_timeout, (str, bool)):
            raise ConfigError(f'case_timeout: expected a number of seconds > 0, got {case_timeout!r}')
        case_timeout = as_seconds(case_timeout, 'case_timeout')
    draws = doc.get('draws', 1)
    if not (isinstance(draws, int) and draws >= 1):
        raise ConfigError(f'draws: expected an integer >= 1, got {draws!r}')
    vary = []
    for key, dist in (doc.get('vary') or {}).items():
        m = _KEY.match(str(key))
        if not m:
            raise ConfigError(f'vary.{key}: expected a dotted params key, optionally with [index]')
        if not isinstance(dist, Mapping) or len(dist) != 1:
            raise ConfigError(f'vary.{key}: expected one of {{uniform: [a, b]}}, {{normal: [mean, std]}}, '
                              f'{{values: [...]}}, got {dist!r}')
        kind, args = next(iter(dist.items()))
        if kind in ('uniform', 'normal'):
            if not (isinstance(args, list) and len(args) == 2 and all(isinstance(x, (int, float)) for x in args)):
                raise ConfigError(f'vary.{key}.{kind}: expected two numbers, got {args!r}')
            if kind == 'uniform' and not args[0] < args[1]:
                raise ConfigError(f'vary.{key}.uniform: expected a < b, got {args!r}')
            if kind == 'normal' and not args[1] > 0:
                raise ConfigError(f'vary.{key}.normal: expected a standard deviation > 0, got {args[1]!r}')
            args = tuple(float(x) for x in args)
        elif kind == 'values':
            if not isinstance(args, list) or not args:
                raise ConfigError(f'vary.{key}.values: expected a non-empty list, got {args!r}')
            args = tuple(args)
        else:
            raise ConfigError(f'vary.{key}: unknown distribution {kind!r}; expected uniform, normal or values')
        vary.append(Vary(str(key), tuple(m.group(1).split('.')), None if m.group(2) is None else int(m.group(2)),
                         kind, args))
    spec = SweepSpec(scenarios, controllers, seeds, None if duration is None else float(duration), draws,
                     tuple(vary), dict(doc), observers, None if case_timeout is None else float(case_timeout))
    # every varied key must exist for every scenario (a typo is an error now, not 1000 failed
    # cases): the structure first, then a case loaded with each key at the middle of its range
    from uwv_sim.scenarios import load_case

    middle = {v.key: (sum(v.args) / 2.0 if v.kind == 'uniform' else v.args[0]) for v in spec.vary}
    for scen in scenarios:
        base = _base_doc(scen)
        for v in spec.vary:
            _get(base, v, scen)
        if spec.vary and check_cases:
            try:
                load_case(scen, controllers[0], overrides=overrides_for(spec, scen, middle))
            except ConfigError as exc:
                raise ConfigError(f'vary: {exc}') from None
    return spec


def _base_doc(scenario: str) -> dict:
    """The merged params of a scenario (a fresh copy of the cached parse)."""
    import copy

    return copy.deepcopy(_base_doc_cached(scenario))


@functools.lru_cache(maxsize=32)
def _base_doc_cached(scenario: str) -> dict:
    from uwv_dynamics.paramfile import load_params_file, merge
    from uwv_sim.scenarios import BASE_FILES, PARAMS_DIR, scenario_path

    doc: dict = {}
    for name in BASE_FILES:
        doc = merge(doc, load_params_file(PARAMS_DIR / name))
    return merge(doc, load_params_file(scenario_path(scenario)))


# vectors a params file may leave at their defaults (uwv_sim.scenarios.PlantPerturbation)
DEFAULT_VECTORS = {('plant', 'damping_linear_scale'): [1.0] * 6, ('plant', 'damping_quadratic_scale'): [1.0] * 6}


def _get(doc: Mapping, v: Vary, scenario: str):
    d: Any = doc
    for i, p in enumerate(v.path):
        if not isinstance(d, Mapping) or p not in d:
            if v.path in DEFAULT_VECTORS:
                d = list(DEFAULT_VECTORS[v.path])
                break
            if i == len(v.path) - 1 and isinstance(d, Mapping) and v.index is None:
                return None  # a scalar the file leaves at its default: settable
            raise ConfigError(f'vary.{v.key}: no such parameter in the params of {scenario}')
        d = d[p]
    if v.index is not None:
        if not isinstance(d, list) or v.index >= len(d):
            raise ConfigError(f'vary.{v.key}: {".".join(v.path)} of {scenario} has no item {v.index}')
    return d


def draw_values(spec: SweepSpec, seed: int, draw: int) -> dict[str, Any]:
    """The values of draw ``draw`` of ``seed``: the same for every scenario and controller."""
    rng = np.random.default_rng([seed, draw])
    return {v.key: v.draw(rng) for v in spec.vary}


def overrides_for(spec: SweepSpec, scenario: str, values: Mapping[str, Any]) -> dict:
    base = _base_doc(scenario)
    out: dict = {}
    for v in spec.vary:
        value = values[v.key]
        if v.index is not None:
            vec = list(_get(base, v, scenario))
            cur = _get(out, v, scenario) if _has(out, v.path) else None
            vec = list(cur) if cur is not None else vec
            vec[v.index] = value
            value = vec
        d = out
        for p in v.path[:-1]:
            d = d.setdefault(p, {})
        d[v.path[-1]] = value
    return out


def _has(d: Mapping, path: tuple[str, ...]) -> bool:
    for p in path:
        if not isinstance(d, Mapping) or p not in d:
            return False
        d = d[p]
    return True


def case_id(scenario: str, controller: str, observer: str, seed: int, draw: int) -> str:
    """``scenario|controller|seed|draw``, the controller as ``controller@observer`` for another
    observer than the paper's (so the results of a sweep from before observers resume)."""
    who = controller if observer == DEFAULT_OBSERVER else f'{controller}@{observer}'
    return f'{scenario}|{who}|{seed}|{draw}'


def cases(spec: SweepSpec) -> list[dict]:
    """Every case of the spec: case_id, scenario, controller, observer, seed, draw and the drawn values."""
    out = []
    for seed in spec.seeds:
        for draw in range(spec.draws):
            values = draw_values(spec, seed, draw)
            for scen in spec.scenarios:
                for ctrl in spec.controllers:
                    for obs in spec.observers:
                        out.append({'case_id': case_id(scen, ctrl, obs, seed, draw), 'scenario': scen,
                                    'controller': ctrl, 'observer': obs, 'seed': seed, 'draw': draw,
                                    'values': values})
    return out


def _metrics_of(loaded) -> dict:
    from uwv_sim.runner import run_case

    m = run_case(loaded).metrics()
    return {k: float(m.get(k, math.nan)) for k in METRICS}


def _in_child(loaded, timeout: float) -> dict:
    """_metrics_of in a forked child (parallel.call_in_child), the kernels loaded in this
    process first, once (parallel.warm_once)."""
    from .parallel import call_in_child, warm_once

    warm_once()
    return call_in_child(_metrics_of, (loaded,), timeout)


def run_one(case: Mapping[str, Any], spec_doc: Mapping[str, Any]) -> dict:
    """One case in this process (a Dask task): its row. A failure is a row with its message.
    With the spec's ``case_timeout`` the case runs in a forked child killed at that limit (a
    row ``timeout: ...``), so that a case that never ends cannot hold a worker for ever."""
    from uwv_sim.scenarios import load_case

    from .parallel import ChildFailed

    spec = load_spec(spec_doc, check_cases=False)
    t0 = time.perf_counter()
    row = {'case_id': case['case_id'], 'scenario': case['scenario'], 'controller': case['controller'],
           'observer': case['observer'], 'seed': case['seed'], 'draw': case['draw'],
           **{k: v for k, v in case['values'].items()}}
    try:
        ov = overrides_for(spec, case['scenario'], case['values'])
        loaded = load_case(case['scenario'], case['controller'], duration=spec.duration, seed=case['seed'],
                           overrides=ov or None, observer=case['observer'])
        if spec.case_timeout is None:
            row.update(_metrics_of(loaded))
        else:
            row.update(_in_child(loaded, spec.case_timeout))
        bad = [k for k in ('rmse_z_m', 'rmse_psi_deg') if not math.isfinite(row[k])]
        row['status'] = 'ok' if not bad else f'non-finite {bad[0]}'
    except Exception as exc:  # noqa: BLE001 - a failed case is a row, never the end of the sweep
        row.update({k: math.nan for k in METRICS})
        row['status'] = str(exc) if isinstance(exc, (UWVError, ChildFailed)) else f'{type(exc).__name__}: {exc}'
    row['wall_s'] = time.perf_counter() - t0
    return row


def _canonical(doc: Mapping) -> str:
    return json.dumps(doc, sort_keys=True, default=str)


def _write_parquet(rows: list[dict], path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not rows:
        return
    cols = list(dict.fromkeys(k for r in rows for k in r))
    table = pa.table({c: [r.get(c) for r in rows] for c in cols})
    tmp = path.with_suffix('.parquet.tmp')
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def run_sweep(spec_doc: Mapping[str, Any], out: Path, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True) -> list[dict]:
    """Run (or resume) a sweep into ``out``; returns every row (old and new)."""
    from distributed import as_completed
    from tqdm import tqdm

    spec = load_spec(spec_doc)
    out.mkdir(parents=True, exist_ok=True)
    spec_file = out / 'spec.yaml'
    if spec_file.exists():
        if _canonical(safe_load(spec_file.read_text())) != _canonical(spec_doc):
            raise ConfigError(f'{out}: holds a sweep of another spec ({spec_file}); use another --out')
    else:
        spec_file.write_text(yaml.safe_dump(dict(spec_doc), sort_keys=False))
    journal = out / 'results.jsonl'
    rows: list[dict] = []
    if journal.exists():
        for line in journal.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except ValueError:
                pass  # a line cut by a kill: that case runs again
    done = {r['case_id'] for r in rows}
    rows = list({r['case_id']: r for r in rows}.values())
    todo = [c for c in cases(spec) if c['case_id'] not in done]
    timing = {'cases': len(todo), 'workers': None, 'cluster_start_s': 0.0, 'cases_wall_s': 0.0}
    if todo:
        t_start = time.perf_counter()
        with dask_client(workers, scheduler) as client:
            timing['workers'] = len(client.scheduler_info()['workers'])
            timing['cluster_start_s'] = time.perf_counter() - t_start
            t_cases = time.perf_counter()
            futures = [client.submit(run_one, c, dict(spec_doc), key=f'uwv-{c["case_id"]}', pure=False) for c in todo]
            failed = 0
            bar = tqdm(total=len(todo), desc='uwv-sweep', unit='case', disable=not progress)
            with open(journal, 'a') as fh:
                if fh.tell() and _last_byte(journal) != b'\n':
                    fh.write('\n')  # a line cut by a kill or a full disk: end it, so the next is whole
                case_of = {f.key: c for f, c in zip(futures, todo)}
                for i, fut in enumerate(as_completed(futures)):
                    try:
                        row = result_of(fut)  # a Ctrl-C waits for it: inside Dask's call it is unsafe
                        fh.write(json.dumps(row) + '\n')
                        fh.flush()
                    except Exception as exc:  # noqa: BLE001 - the worker died with the case (KilledWorker)
                        # reported now, not journaled: a rerun of the command runs the case again
                        c = case_of[fut.key]
                        row = {'case_id': c['case_id'], 'scenario': c['scenario'], 'controller': c['controller'],
                               'observer': c['observer'], 'seed': c['seed'], 'draw': c['draw'], **c['values'],
                               **{k: math.nan for k in METRICS},
                               'status': f'{type(exc).__name__}: {exc}', 'wall_s': math.nan}
                    rows.append(row)
                    failed += row['status'] != 'ok'
                    bar.set_postfix(failed=failed)
                    bar.update()
                    if i % 50 == 49:
                        _write_parquet(rows, out / 'results.parquet')
            bar.close()
            timing['cases_wall_s'] = time.perf_counter() - t_cases
    _write_parquet(rows, out / 'results.parquet')
    (out / 'summary.md').write_text(summary_markdown(rows, spec))
    figures(rows, spec, out / 'figures')
    # from the first submission to the last result, and the cluster's start: for benchmarks
    (out / 'timing.json').write_text(json.dumps(timing, indent=1))
    return rows


def _journal_lines(path: Path) -> int:
    """How many whole rows the journal holds (0 if there is none)."""
    try:
        return sum(1 for line in path.read_text().splitlines() if line.strip().endswith('}'))
    except OSError:
        return 0


def _last_byte(path: Path) -> bytes:
    with open(path, 'rb') as fh:
        fh.seek(-1, os.SEEK_END)
        return fh.read(1)


def _observer(r: Mapping) -> str:
    return r.get('observer', DEFAULT_OBSERVER)  # (rows of a sweep from before observers)


def _whos(spec: SweepSpec) -> list[tuple[str, str, str]]:
    """(controller, observer, label) of every law and observer of the spec, in its order."""
    one = spec.observers == (DEFAULT_OBSERVER,)
    return [(c, o, c.upper() if one else f'{c.upper()} + {o}') for c in spec.controllers for o in spec.observers]


def figures(rows: list[dict], spec: SweepSpec, folder: Path) -> list[Path]:
    """Box plots of each metric per controller (one figure per scenario) and each metric against
    each varied key (one figure per key), as PNG in ``folder``."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get('status') == 'ok']
    if not ok:
        return []
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for scen in spec.scenarios:
        fig, axes = plt.subplots(1, 4, figsize=(14, 3.2))
        for ax, k in zip(axes, METRICS[:4]):
            data = [[r[k] for r in ok if r['scenario'] == scen and r['controller'] == c and _observer(r) == o]
                    for c, o, _ in _whos(spec)]
            ax.boxplot(data, tick_labels=[label for _, _, label in _whos(spec)])
            ax.tick_params(axis='x', labelsize=7)
            ax.set_title(k)
        fig.suptitle(scen)
        fig.tight_layout()
        path = folder / f'box_{scen}.png'
        fig.savefig(path, dpi=80)
        plt.close(fig)
        written.append(path)
    for v in spec.vary:
        fig, axes = plt.subplots(len(spec.scenarios), 4, figsize=(16, 2.6 * len(spec.scenarios)), squeeze=False)
        for i, scen in enumerate(spec.scenarios):
            for j, k in enumerate(METRICS[:4]):
                ax = axes[i][j]
                for c, o, label in _whos(spec):
                    rs = [r for r in ok if r['scenario'] == scen and r['controller'] == c and _observer(r) == o]
                    try:
                        ax.plot([float(r[v.key]) for r in rs], [r[k] for r in rs], '.', label=label)
                    except (TypeError, ValueError):
                        pass  # a non-numeric 'values' key
                ax.set_title(f'{scen}: {k}', fontsize=9)
                ax.set_xlabel(v.key, fontsize=8)
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        path = folder / ('vs_' + re.sub(r'[^A-Za-z0-9_.]+', '_', v.key) + '.png')
        fig.savefig(path, dpi=80)
        plt.close(fig)
        written.append(path)
    return written


def summary_markdown(rows: list[dict], spec: SweepSpec) -> str:
    ok = [r for r in rows if r.get('status') == 'ok']
    lines = [f'# uwv-sweep: {len(rows)} cases, {len(rows) - len(ok)} failed', '',
             'Per scenario and controller: median [IQR] (p5-p95) of each metric over the finished cases.', '',
             '| scenario | controller | n | ' + ' | '.join(METRICS[:4]) + ' |',
             '|---|---|---|' + '---|' * 4]
    for scen in spec.scenarios:
        for ctrl, obs, label in _whos(spec):
            rs = [r for r in ok if r['scenario'] == scen and r['controller'] == ctrl and _observer(r) == obs]
            if not rs:
                continue
            cells = []
            for k in METRICS[:4]:
                v = np.array([r[k] for r in rs])
                if np.isnan(v).all():  # INT of runs that end before Eq. 82's window opens (t = 3 s)
                    cells.append('n/a')
                    continue
                p5, q1, med, q3, p95 = np.percentile(v, [5, 25, 50, 75, 95])
                cells.append(f'{med:.4g} [{q1:.4g}-{q3:.4g}] ({p5:.4g}-{p95:.4g})')
            lines.append(f'| {scen} | {ctrl if label == ctrl.upper() else label} | {len(rs)} | '
                         + ' | '.join(cells) + ' |')
    lines += ['', 'Paired comparison (same scenario, seed and draw): how often the adaptive law has the smaller '
              'value, and the median ratio adaptive / partner.', '',
              '| scenario | pair | metric | win rate | median ratio | pairs |', '|---|---|---|---|---|---|']
    by = {(r['scenario'], r['controller'], _observer(r), r['seed'], r['draw']): r for r in ok}

    def pair_rows(scen: str, a_key: tuple[str, str], b_key: tuple[str, str], title: str) -> None:
        keys = [(s, d) for (sc, c, o, s, d) in by if sc == scen and (c, o) == a_key and (scen, *b_key, s, d) in by]
        for k in ('rmse_z_m', 'rmse_psi_deg'):
            if not keys:
                continue
            a = np.array([by[(scen, *a_key, s, d)][k] for s, d in keys])
            b = np.array([by[(scen, *b_key, s, d)][k] for s, d in keys])
            lines.append(f'| {scen} | {title} | {k} | {np.mean(a < b):.2f} | {np.median(a / b):.3f} | {len(keys)} |')

    if not any(a in spec.controllers and b in spec.controllers for a, b in PAIRS):
        lines.append('| (none: the spec has no adaptive law with its partner, ABS with BS or ANLPD with NLPD) '
                     '| | | | | |')
    for scen in spec.scenarios:
        for obs in spec.observers:
            for ada, base in PAIRS:
                if ada in spec.controllers and base in spec.controllers:
                    title = f'{ada.upper()} / {base.upper()}' + ('' if obs == DEFAULT_OBSERVER else f' ({obs})')
                    pair_rows(scen, (ada, obs), (base, obs), title)
    others = [o for o in spec.observers if o != DEFAULT_OBSERVER]
    if others and DEFAULT_OBSERVER in spec.observers:
        lines += ['', 'Observers, paired (same scenario, law, seed and draw): how often the other observer gives the '
                  'smaller value than the AGSTA-ESO, and the median ratio other / AGSTA-ESO.', '',
                  '| scenario | pair | metric | win rate | median ratio | pairs |', '|---|---|---|---|---|---|']
        for scen in spec.scenarios:
            for ctrl in spec.controllers:
                for obs in others:
                    pair_rows(scen, (ctrl, obs), (ctrl, DEFAULT_OBSERVER),
                              f'{ctrl.upper()}: {obs} / {DEFAULT_OBSERVER}')
    return '\n'.join(lines) + '\n'


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog='uwv-sweep', description=__doc__.split('\n\n')[0])
    p.add_argument('spec', type=Path, help='the sweep spec (YAML: scenarios, controllers, observers, seeds, draws, '
                   'vary); see params/sweeps/')
    p.add_argument('--out', type=Path, required=True,
                   help='results folder: results.jsonl, results.parquet, summary.md, figures/ (rerun: resumes)')
    p.add_argument('--workers', type=int, default=None, help='local worker processes (default: the cores)')
    p.add_argument('--scheduler', default=None, help='an existing Dask scheduler, tcp://HOST:PORT')
    p.add_argument('--no-progress', action='store_true', help='no progress bar (tqdm) on stderr')
    args = p.parse_args(argv)
    try:
        try:
            doc = safe_load(args.spec.read_text())
        except OSError as exc:
            raise ConfigError(f'{args.spec}: cannot read the spec ({exc.strerror})') from None
        except yaml.YAMLError as exc:
            raise ConfigError(f'{args.spec}: not valid YAML ({type(exc).__name__})') from None
        if args.workers is not None and args.workers < 1:
            raise ConfigError(f'--workers: expected an integer >= 1, got {args.workers}')
        t0 = time.perf_counter()
        rows = run_sweep(doc, args.out, args.workers, args.scheduler, progress=not args.no_progress)
    except UWVError as exc:
        print(f'uwv-sweep: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: the cluster is closed by now; what is kept, and how to go on
        kept = _journal_lines(args.out / 'results.jsonl')
        cases_are = '1 finished case is' if kept == 1 else f'{kept} finished cases are'
        print(f'uwv-sweep: interrupted; {cases_are} kept in {args.out / "results.jsonl"}, '
              'and the same command goes on from them', file=sys.stderr)
        return 130
    except OSError as exc:  # a full disk, most often: what is kept, and how to go on
        where = exc.filename or args.out
        print(f'uwv-sweep: cannot write {where} ({exc.strerror or exc}); the cases finished so far are in '
              f'{args.out / "results.jsonl"}, and the same command goes on from them', file=sys.stderr)
        return 1
    failed = sum(r['status'] != 'ok' for r in rows)
    print(f'uwv-sweep: {len(rows)} cases ({failed} failed) in {time.perf_counter() - t0:.1f} s; '
          f'results in {args.out / "results.parquet"}, summary in {args.out / "summary.md"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
