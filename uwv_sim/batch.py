"""``uwv-batch``: closed-loop runs in process, their metrics, and the paper's Tables 5-8.

    uwv-batch [SCENARIO] [CONTROLLER] [--seed N] [--duration S] [--json] [--case-timeout S]
    uwv-batch --paper [--json] [--seed N | --seeds A-B] [--workers N] [--case-timeout S]

SCENARIO is nominal, parametric, load_drop or a params file; CONTROLLER is bs, abs, nlpd or
anlpd. ``--paper`` runs the 3 x 4 cases and prints the analog of Tables 5-8 beside the
paper's values (Markdown), or with ``--json`` a list of objects with the keys scenario,
controller, seed, rmse_z_m, rmse_psi_deg (from the estimated state, as the paper measured),
int_z, int_psi, rmse_z_true_m, rmse_psi_true_deg (against the true state), the observer's
estimation error est_rmse_z_n, est_rmse_psi_nm and the hold offsets. ``--seeds A-B`` (or
``1,4,7``) runs the 12 cases for every seed:
``--json`` gives one object per scenario x controller x seed, the Markdown the median over
seeds with the spread (min-max) and how often each adaptive law beats its partner.
``--workers N`` runs the cases on N Dask worker processes (default: the cores for 24 runs or
more); the numbers are the same bits as in this process. ``--case-timeout S`` runs each case in
a forked child killed after S wall seconds: a plugin whose step never returns then ends the
command (exit 1, naming the case) instead of holding it for ever. Ctrl-C ends it with exit 130
and one line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from uwv_analysis.metrics import summary_lines
from uwv_analysis.paper_data import PAPER
from uwv_analysis.report import KEYS, aggregate_seeds, hold_offsets, paper_markdown
from uwv_control.registry import CONTROLLERS
from uwv_dynamics.errors import ConfigError, UWVError
from uwv_dynamics.paramfile import load_params_file, merge
from uwv_observer.registry import DEFAULT as DEFAULT_OBSERVER

from .parallel import CaseFailed, default_workers, map_ordered
from .runner import run_case
from .scenarios import PARAMS_DIR, SCENARIOS, check_ros_reads, load_case

__all__ = ['main', 'output_problem', 'paper_rows', 'paper_markdown', 'hold_offsets']


def output_problem(path: Path | None, option: str) -> str | None:
    """Why the output file ``path`` cannot be written, for a command to say before it computes
    for minutes (None: it can, or no file was asked for)."""
    if path is None:
        return None
    path = path.absolute()
    if path.is_dir():
        return f'{option}: {path} is a folder, not a file'
    if not path.parent.is_dir():
        return f'{option}: {path.parent}: no such folder'
    existed = path.exists()
    try:  # a real open: permissions, a read-only or pseudo file system (root passes os.access)
        with open(path, 'a'):
            pass
    except OSError as exc:
        return f'{option}: cannot write {path} ({exc.strerror})'
    if not existed:
        path.unlink()
    return None


def parse_seeds(text: str) -> list[int]:
    """'1-10' -> [1, ..., 10]; '1,4,7' -> [1, 4, 7]; a bad one is a ConfigError naming --seeds."""
    import re

    m = re.fullmatch(r'(\d+)-(\d+)', text.strip())
    if m and int(m.group(1)) <= int(m.group(2)):
        return list(range(int(m.group(1)), int(m.group(2)) + 1))
    if re.fullmatch(r'\d+(,\d+)*', text.strip()):
        return [int(s) for s in text.split(',')]
    raise ConfigError(f'--seeds: expected A-B (A <= B) or a comma-separated list of integers >= 0, got {text!r}')


def paper_rows(seed: int | None = None, params_dir: Path = PARAMS_DIR, progress=None,
               seeds: list[int] | None = None, overrides: dict | None = None,
               duration: float | None = None, workers: int = 1, observer: str = DEFAULT_OBSERVER,
               case_timeout: float | None = None) -> list[dict]:
    """Run the 12 cases (for each of ``seeds``, or once with ``seed``); one dict per run with
    the metrics and the paper's values, in the order seed, scenario, controller. ``overrides``
    (a nested mapping, as from ``--params`` files) is merged over the params files of every
    case. ``workers`` > 1 spreads the runs over that many Dask worker processes
    (:mod:`uwv_sim.parallel`); the rows are the same bits either way. ``observer``: the
    disturbance observer of every case (the paper's AGSTA-ESO, or a plugin). ``case_timeout``
    [s]: each case in a forked child killed at that limit (:class:`~uwv_sim.parallel.CaseFailed`
    naming the case)."""
    items = [(scen, ctrl, s, params_dir, overrides, duration, observer)
             for s in (seeds if seeds else [seed]) for scen in SCENARIOS for ctrl in CONTROLLERS]
    return map_ordered(paper_row, items, workers, progress, timeout=case_timeout,
                       names=[case_name(*item[:3], observer) for item in items])


def case_name(scen: str, ctrl: str, seed: int | None, observer: str = DEFAULT_OBSERVER) -> str:
    """How a case is named in an error: 'parametric abs seed 3' (with its observer if not the
    paper's)."""
    return ' '.join([scen, ctrl] + ([observer] if observer != DEFAULT_OBSERVER else [])
                    + ([f'seed {seed}'] if seed is not None else []))


def paper_row(scen: str, ctrl: str, seed: int | None, params_dir: Path, overrides: dict | None,
              duration: float | None, observer: str = DEFAULT_OBSERVER) -> dict:
    """One case of the paper's tables: its metrics, hold offsets and the paper's values."""
    case = load_case(scen, ctrl, params_dir, duration=duration, seed=seed, overrides=overrides, observer=observer)
    r = run_case(case)
    row = {'scenario': scen, 'controller': ctrl, 'seed': case.scenario.seed, **r.metrics(), **hold_offsets(r)}
    row['paper'] = dict(zip(KEYS, PAPER[scen][ctrl]))
    row['realtime_factor'] = r.realtime_factor
    return row


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='uwv-batch', description=__doc__.split('\n\n')[0])
    p.add_argument('scenario', nargs='?', default='nominal', help='nominal | parametric | load_drop | FILE.yaml')
    p.add_argument('controller', nargs='?', default='anlpd',
                   help='bs | abs | nlpd | anlpd | a plugin (module:Class or an entry-point name)')
    p.add_argument('--paper', action='store_true', help='run the 12 cases and print Tables 5-8')
    p.add_argument('--json', action='store_true', help='machine-readable output')
    p.add_argument('--seed', type=int, default=None, help='noise seed (default: the scenario file)')
    p.add_argument('--seeds', default=None, help='with --paper: seeds A-B or a list 1,4,7 (median and spread)')
    p.add_argument('--duration', type=float, default=None, help='run length [s] (default: the scenario file)')
    p.add_argument('--params-dir', type=Path, default=PARAMS_DIR, help='folder with vehicle.yaml and gains.yaml')
    p.add_argument('--params', type=Path, action='append', default=[],
                   help='one more ROS 2 params file merged over the others (repeatable)')
    p.add_argument('--observer', default=DEFAULT_OBSERVER,
                   help='the disturbance observer: agsta_eso (the paper\'s) or a plugin (module:Class or an '
                        'entry-point name of uwv.observers)')
    p.add_argument('--workers', type=int, default=None,
                   help='with --paper: Dask worker processes (default: the cores for 24 runs or more, else 1, '
                        'this process); the numbers are the same bits')
    p.add_argument('--case-timeout', type=float, default=None, metavar='S',
                   help='run each case in a child process killed after S wall seconds (a plugin that never '
                        'returns ends the command, exit 1, naming the case; default: no limit)')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    done: list[int] = []
    runs = 1
    try:
        if args.case_timeout is not None and not (math.isfinite(args.case_timeout) and args.case_timeout > 0):
            raise ConfigError(f'--case-timeout: expected a number of seconds > 0, got {args.case_timeout:g}')
        overrides: dict = {}
        for extra in args.params:
            check_ros_reads(extra)  # (what the nodes would refuse, refused here too)
            overrides = merge(overrides, load_params_file(extra))
        if args.paper:
            t0 = time.perf_counter()

            def progress(row: dict) -> None:
                done.append(1)
                print(f'  {row["scenario"]:10s} {row["controller"]:5s}  RMSE_z {row["rmse_z_m"]:.4f} m  '
                      f'RMSE_psi {row["rmse_psi_deg"]:.4f} deg  ({row["realtime_factor"]:.0f}x real time)',
                      file=sys.stderr, flush=True)

            seeds = parse_seeds(args.seeds) if args.seeds is not None else None
            runs = 12 * (len(seeds) if seeds else 1)
            workers = default_workers(runs) if args.workers is None else args.workers
            if workers < 1:
                raise ConfigError(f'--workers: expected an integer >= 1, got {workers}')
            rows = paper_rows(args.seed, args.params_dir, progress, seeds, overrides or None, args.duration, workers,
                              args.observer, args.case_timeout)
            keys = ('scenario', 'controller', 'seed') + KEYS + ('rmse_z_true_m', 'rmse_psi_true_deg',
                                                                 'est_rmse_z_n', 'est_rmse_psi_nm',
                                                                 'hold_offset_z_m', 'final_offset_z_m')
            if args.json:
                print(json.dumps([{k: r[k] for k in keys} for r in rows], indent=2))
            else:
                print(paper_markdown(aggregate_seeds(rows) if seeds and len(seeds) > 1 else rows))
                print(f'{len(rows)} runs in {time.perf_counter() - t0:.1f} s', file=sys.stderr)
            return 0
        case = load_case(args.scenario, args.controller, args.params_dir, duration=args.duration, seed=args.seed,
                         overrides=overrides or None, observer=args.observer)
        if args.case_timeout is None:
            r = run_case(case)
        else:  # in a child killed at the limit (a CaseFailed naming the case), as with --paper
            name = case_name(case.scenario.name, args.controller, case.scenario.seed, args.observer)
            [r] = map_ordered(run_case, [(case,)], timeout=args.case_timeout, names=[name])
        m = r.metrics()
        if args.json:
            print(json.dumps({'scenario': case.scenario.name, 'controller': args.controller,
                              'observer': args.observer, **m}, indent=2))
        else:
            sc = case.scenario
            who = args.controller + ('' if args.observer == DEFAULT_OBSERVER else f' / {args.observer}')
            print(f'{sc.name} / {who}: {sc.duration:g} s simulated in {r.wall_time:.2f} s '
                  f'({r.realtime_factor:.0f}x real time), seed {sc.seed}')
            print('\n'.join(summary_lines(m, sc.duration)))
        return 0
    except UWVError as exc:
        print(f'uwv-batch: {exc}', file=sys.stderr)
        return 2
    except CaseFailed as exc:
        print(f'uwv-batch: the case {exc}; nothing was written', file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C: the cluster (if any) is closed by now
        print(f'uwv-batch: interrupted after {len(done)} of {runs} runs; nothing was written'
              if args.paper else 'uwv-batch: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
