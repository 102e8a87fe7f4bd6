"""``uwv-analyze``: offline analysis of recorded runs (paper Sec. 5), no ROS needed.

    uwv-analyze BAG [BAG ...] [--json | --csv FILE] [--report FILE.md] [--figures DIR]
                [--t1 S] [--t2 S] [--band-z M] [--band-psi DEG]

Per run: RMSE_z [m] and RMSE_psi [deg] (Eq. 81); INT_z [N s] and INT_psi [N m s] (Eq. 82 over
[t1, t2], default [3, 50] s); the largest error; the steady offset of each hold (mean error
over the second half of the hold); the settling time after each reference move (from the
end of the move until the error stays within the band: 2 mm and 0.5 deg by default); the
observer's settled gains (k1, k2 of z and psi at the end). Across runs, ``--report`` writes
the analog of Tables 5-8 beside the paper's values with the INT ratios of Secs. 5.4-5.6, and
``--figures`` draws the paper-style figures (PNG).

Exit code: 0 when something could be computed for every bag (problems are reported), 1 when
nothing could be computed for some bag, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uwv_dynamics.errors import UWVError
from uwv_dynamics.paramfile import show_value
from uwv_observer.registry import DEFAULT as DEFAULT_OBSERVER

from .bagio import BagRun, read_bag
from .metrics import T1, T2, rmse, wrap_error
from .paper_data import PAPER

__all__ = ['analyze_run', 'segments', 'parameter_segments', 'parameter_lines', 'main']

DOFS = (('z', 2, 1.0, 'm'), ('psi', 5, 180.0 / math.pi, 'deg'))


def segments(t: np.ndarray, vel: np.ndarray, min_hold: float = 1.0) -> list[tuple[str, float, float]]:
    """('hold' | 'move', start, end) of a reference from its velocity: holds are where it is
    exactly zero for at least ``min_hold`` seconds."""
    still = np.abs(vel) < 1e-12
    out: list[tuple[str, float, float]] = []
    if t.size == 0:
        return out
    start = 0
    for k in range(1, t.size + 1):
        if k == t.size or still[k] != still[start]:
            kind = 'hold' if still[start] else 'move'
            out.append((kind, float(t[start]), float(t[k - 1])))
            start = k
    # short "holds" inside a move are part of it
    merged: list[tuple[str, float, float]] = []
    for kind, a, b in out:
        if kind == 'hold' and b - a < min_hold and merged:
            kind = merged[-1][0]
        if merged and merged[-1][0] == kind:
            merged[-1] = (kind, merged[-1][1], b)
        else:
            merged.append((kind, a, b))
    return merged


def command_gaps(run: BagRun, min_periods: float = 1.5) -> dict:
    """The silences of ``/uwv/thrusters/cmd``: each interval between two consecutive commands
    longer than ``min_periods`` control periods (the failsafe's stops, a controller that
    stopped on a stale estimate, sensors that went silent on a vehicle), as
    ``command_gaps`` [{after_s, length_s}] and ``longest_command_gap_s`` (0 without one)."""
    if not run.has('f_cmd') or run.t.size < 2:
        return {'command_gaps': [], 'longest_command_gap_s': math.nan}
    t = run.t[~np.isnan(run.series['f_cmd'][:, 0])]
    d = np.diff(t)
    gaps = [{'after_s': float(t[i]), 'length_s': float(d[i])} for i in np.flatnonzero(d > min_periods * run.period)]
    return {'command_gaps': gaps, 'longest_command_gap_s': max((g['length_s'] for g in gaps), default=0.0)}


def parameter_segments(run: BagRun) -> dict:
    """The parameters changed while the run went (``parameter_changes``: t_s, node, name,
    value; a controller's gains set live, uwv_ros.live), and, when there are any, RMSE_z and
    RMSE_psi of the estimated state between them (``between_changes``: from_s, to_s, steps,
    rmse_z_m, rmse_psi_deg), so that a gain change in the pool is judged on what followed it."""
    changes = run.parameter_changes
    out: dict = {'parameter_changes': changes}
    if not changes or not run.has('y_meas', 'ref') or run.t.size == 0:
        return out
    eta = run.series['y_meas'][:, :6]
    ok = ~np.isnan(run.eta_d[:, 0]) & ~np.isnan(eta[:, 0])
    cuts = sorted({c['t_s'] for c in changes if run.t[0] < c['t_s'] <= run.t[-1]})
    edges = [float(run.t[0]), *cuts, float(run.t[-1]) + 1e-9]
    rows = []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = ok & (run.t >= a) & (run.t < b)
        n = int(sel.sum())
        e_z = eta[sel, 2] - run.eta_d[sel, 2]
        e_psi = wrap_error(eta[sel, 5] - run.eta_d[sel, 5])
        rows.append({'from_s': a, 'to_s': min(b, float(run.t[-1])), 'steps': n,
                     'rmse_z_m': rmse(e_z), 'rmse_psi_deg': math.degrees(rmse(e_psi))})
    out['between_changes'] = rows
    return out


def parameter_lines(r: dict) -> list[str]:
    """The parameters set during a run and the RMSE between them (``parameter_segments``'s
    entries), a line each."""
    lines = [f'parameter set at t = {c["t_s"]:.2f} s: {c["node"]} {c["name"]} = {show_value(c["value"])}'
             for c in r.get('parameter_changes') or []]
    lines += [f'between changes, t in [{seg["from_s"]:.2f}, {seg["to_s"]:.2f}] s: RMSE_z '
              f'{_fmt(seg["rmse_z_m"], 5)} m, RMSE_psi {_fmt(seg["rmse_psi_deg"])} deg ({seg["steps"]} steps)'
              for seg in r.get('between_changes') or []]
    return lines


def analyze_run(run: BagRun, t1: float = T1, t2: float = T2, band_z: float = 0.002,
                band_psi_deg: float = 0.5) -> dict:
    """Every per-run number, as a flat-ish dict (JSON-ready; NaN where not computable)."""
    from .report import hold_offsets

    out: dict = {'bag': str(run.path), 'scenario': run.scenario, 'controller': run.controller,
                 'observer': run.info.get('observer', DEFAULT_OBSERVER),
                 'steps': int(run.t.size), 'duration_s': float(run.t[-1] - run.t[0] + 0.01) if run.t.size else 0.0}
    out.update(run.metrics(t1, t2))
    out['problems'] = list(run.problems)
    # the gyro's bias about the heading over the run (uwv_estimation.imu_check.GyroBias)
    bias = run.gyro_bias
    out['gyro_bias_deg_s'] = math.degrees(bias[0]) if bias else math.nan
    out['gyro_bias_se_deg_s'] = math.degrees(bias[1]) if bias else math.nan
    if run.gyro_problem:
        out['problems'].append(f'/uwv/sensors/imu: {run.gyro_problem}')
    # the holds, settling and largest error: of the true state, or on a vehicle of the estimate
    out['state'] = run.state_source
    eta = run.eta_state if run.has_tracking else None
    ok = ~np.isnan(run.eta_d[:, 0]) & ~np.isnan(eta[:, 0]) if eta is not None else np.zeros(0, bool)
    if ok.any():
        t = run.t[ok]
        for name, i, scale, unit in DOFS:
            e = eta[ok, i] - run.eta_d[ok, i]
            if i >= 3:
                e = wrap_error(e)
            band = band_z if name == 'z' else math.radians(band_psi_deg)
            out[f'max_error_{name}_{unit}'] = float(np.max(np.abs(e)) * scale)
            holds, settle = [], []
            segs = segments(t, run.series['ref'][ok, 6 + i])
            for j, (kind, a, b) in enumerate(segs):
                if kind != 'hold':
                    continue
                sel = (t >= a + 0.5 * (b - a)) & (t <= b)
                holds.append({'start_s': a, 'end_s': b, 'offset': float(np.mean(e[sel]) * scale)})
                if j > 0 and segs[j - 1][0] == 'move':
                    inside = (t >= a) & (t <= b)
                    tt, ee = t[inside], np.abs(e[inside])
                    outside = np.flatnonzero(ee > band)
                    if outside.size == 0:
                        ts = 0.0
                    elif outside[-1] == ee.size - 1:
                        ts = math.nan  # never settled within this hold
                    else:
                        ts = float(tt[outside[-1] + 1] - a)
                    settle.append({'move_end_s': a, 'settling_s': ts})
            out[f'holds_{name}'] = holds
            out[f'settling_{name}'] = settle
            out[f'moves_{name}'] = sum(kind == 'move' for kind, _, _ in segs)
        out.update(hold_offsets(run, eta))
    out.update(command_gaps(run))
    out.update(parameter_segments(run))
    if run.has('gains'):
        g = run.series['gains']
        last = g[~np.isnan(g[:, 0])]
        if last.size:
            k1, k2 = last[-1, :6], last[-1, 6:12]
            out.update(k1_z=float(k1[2]), k1_psi=float(k1[5]), k2_z=float(k2[2]), k2_psi=float(k2[5]))
    return out


def _fmt(v, digits=4) -> str:
    if isinstance(v, float):
        return 'n/a' if math.isnan(v) else f'{v:.{digits}f}'
    return str(v)


def _print_table(rows: list[dict]) -> None:
    head = f'{"bag":34s} {"scenario":10s} {"ctrl":5s} {"RMSE_z m":>9s} {"RMSE_psi°":>9s} ' \
           f'{"INT_z":>7s} {"INT_psi":>7s} ' \
           f'{"max|e_z|":>8s} {"k1_z":>6s} {"k1_psi":>6s}'
    print(head)
    for r in rows:
        print(f'{Path(r["bag"]).name[:34]:34s} {r["scenario"]:10s} {r["controller"]:5s} '
              f'{_fmt(r.get("rmse_z_m", math.nan), 5):>9s} {_fmt(r.get("rmse_psi_deg", math.nan)):>9s} '
              f'{_fmt(r.get("int_z", math.nan), 1):>7s} {_fmt(r.get("int_psi", math.nan), 1):>7s} '
              f'{_fmt(r.get("max_error_z_m", math.nan)):>8s} {_fmt(r.get("k1_z", math.nan), 3):>6s} '
              f'{_fmt(r.get("k1_psi", math.nan), 3):>6s}')
        for name, _, _, unit in DOFS:
            holds = r.get(f'holds_{name}') or []
            if holds:
                offs = ', '.join(f'{h["offset"]:+.4f}' for h in holds)
                sets = ', '.join(_fmt(s['settling_s'], 2) for s in r.get(f'settling_{name}', [])) or (
                    'none (the run ends before a move is over)' if r.get(f'moves_{name}') else 'none (no move)')
                print(f'    {name}: hold offsets [{unit}] {offs}; settling after moves [s] {sets}')
        gaps = r.get('command_gaps') or []
        if gaps:
            longest = max(gaps, key=lambda g: g['length_s'])
            print(f'    commands: {len(gaps)} gap(s) without a thruster command, longest {longest["length_s"]:.2f} s '
                  f'(after t = {longest["after_s"]:.2f} s)')
        for line in parameter_lines(r):
            print(f'    {line}')
        for p in r.get('problems', []):
            print(f'    note: {p}')


CSV_KEYS = ('bag', 'scenario', 'controller', 'steps', 'rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi',
            'max_error_z_m', 'max_error_psi_deg', 'hold_offset_z_m', 'final_offset_z_m', 'k1_z', 'k2_z', 'k1_psi',
            'k2_psi')


def _report(rows: list[dict]) -> str:
    from .report import paper_markdown

    table = []
    for r in rows:
        if (r['scenario'], r['controller']) in {(s, c) for s in PAPER for c in PAPER[s]}:
            row = dict(r)
            row['paper'] = dict(zip(('rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi'),
                                    PAPER[r['scenario']][r['controller']]))
            row.setdefault('hold_offset_z_m', math.nan)
            row.setdefault('final_offset_z_m', math.nan)
            table.append(row)
    head = '# uwv: recorded runs against the paper (Tables 5-8)\n\n'
    head += f'{len(table)} of {len(rows)} bags matched a paper case. Bags: ' + ', '.join(
        f'`{Path(r["bag"]).name}`' for r in rows) + '\n\n'
    observers = list(dict.fromkeys(r.get('observer', DEFAULT_OBSERVER) for r in table))
    if observers in ([], [DEFAULT_OBSERVER]):
        return head + paper_markdown(table)
    # runs with other observers (run_paper.sh --observer): one set of tables per observer, so
    # that no case of one observer stands in for the other's
    parts = [head]
    for obs in observers:
        title = 'the AGSTA-ESO (the paper\'s)' if obs == DEFAULT_OBSERVER else f'the observer `{obs}`'
        mine = [r for r in table if r.get('observer', DEFAULT_OBSERVER) == obs]
        parts.append(f'## With {title}\n\n' + paper_markdown(mine))
    return '\n'.join(parts)


LOGS = '.logs'  # <bag>.logs: the node logs a run keeps beside its bag (run_scenario.sh, run_paper.sh)


def _is_bag_folder(path: Path) -> bool:
    return path.is_dir() and any(path.glob('*.mcap'))


def expand_bags(paths: Sequence[Path]) -> tuple[list[Path], list[str]]:
    """The bags the arguments name, and a line for each argument that is none.

    A folder of bags (``run_paper.sh``'s ``bags/paper_<time>/``) stands for the bags in it, in
    name order. A run's ``<bag>.logs`` folder is left out where its bag is given too (``*_*``
    matches both), and named as the logs of that bag where it is given alone."""
    out: list[Path] = []
    for path in paths:
        if path.is_dir() and not _is_bag_folder(path):
            inner = sorted(p for p in path.iterdir() if _is_bag_folder(p) or (p.is_file() and p.suffix == '.mcap'))
            out.extend(inner or [path])  # a folder with no bag in it: read_bag says what it is
        else:
            out.append(path)
    given = {p.resolve() for p in out}
    bags, errors = [], []
    for path in out:
        if path.name.endswith(LOGS) and not _is_bag_folder(path):
            bag = path.with_name(path.name[:-len(LOGS)])
            if bag.resolve() in given:
                continue
            if _is_bag_folder(bag):
                errors.append(f"{path}: a run's node logs, not a bag (the run's bag is {bag})")
                continue
        bags.append(path)
    return bags, errors


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='uwv-analyze', description=__doc__.split('\n\n')[0])
    ap.add_argument('bags', nargs='+', type=Path,
                    help='rosbag2 folders, .mcap files, or folders of bags (run_paper.sh\'s bags/paper_<time>)')
    ap.add_argument('--json', action='store_true', help='print the per-run results as JSON')
    ap.add_argument('--csv', type=Path, help='write the per-run summary to this CSV file')
    ap.add_argument('--report', type=Path, help='write Tables 5-8 and the INT ratios (Markdown) to this file')
    ap.add_argument('--figures', type=Path, help='draw the paper-style figures (PNG) into this folder')
    ap.add_argument('--t1', type=float, default=T1, help='INT window start [s] (default 3)')
    ap.add_argument('--t2', type=float, default=T2, help='INT window end [s] (default 50)')
    ap.add_argument('--band-z', type=float, default=0.002, help='settling band for depth [m]')
    ap.add_argument('--band-psi', type=float, default=0.5, help='settling band for yaw [deg]')
    args = ap.parse_args(argv)
    if not args.t1 < args.t2:
        print('uwv-analyze: --t1 must be smaller than --t2', file=sys.stderr)
        return 2
    rows, runs = [], []
    bags, failed = expand_bags(args.bags)
    for line in failed:
        print(f'uwv-analyze: {line}', file=sys.stderr)
    iterator = bags
    if len(bags) > 1:
        from tqdm import tqdm

        iterator = tqdm(bags, desc='analysing', unit='bag', file=sys.stderr)
    for bag in iterator:
        try:
            run = read_bag(bag)
        except UWVError as exc:
            failed.append(str(exc))
            print(f'uwv-analyze: {exc}', file=sys.stderr)
            continue
        r = analyze_run(run, args.t1, args.t2, args.band_z, args.band_psi)
        computed = [k for k in ('rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi') if not math.isnan(r[k])]
        if not computed:
            failed.append(f'{bag}: none of the metrics could be computed ({"; ".join(run.problems)})')
            print(f'uwv-analyze: {failed[-1]}', file=sys.stderr)
        rows.append(r)
        runs.append(run)
    if args.json:
        print(json.dumps(rows, indent=2, default=float))
    elif rows:
        _print_table(rows)
    try:
        _write_outputs(args, rows, runs)
    except OSError as exc:  # a bad path or a full disk: the metrics above stand
        print(f'uwv-analyze: cannot write {exc.filename or "the output"} ({exc.strerror})', file=sys.stderr)
        return 1
    return 1 if failed else 0


def _write_outputs(args, rows: list[dict], runs: list) -> None:
    """--csv, --report and --figures."""
    if args.csv and rows:
        with open(args.csv, 'w', newline='') as fh:
            w = csv.DictWriter(fh, fieldnames=CSV_KEYS, extrasaction='ignore')
            w.writeheader()
            for r in rows:
                w.writerow({k: r.get(k, '') for k in CSV_KEYS})
    if args.report and rows:
        args.report.write_text(_report(rows))
        print(f'uwv-analyze: report written to {args.report}', file=sys.stderr)
    if args.figures and runs:
        from .figures import draw_all

        made = draw_all(runs, args.figures)
        print(f'uwv-analyze: {len(made)} figures written to {args.figures}', file=sys.stderr)


if __name__ == '__main__':
    sys.exit(main())
