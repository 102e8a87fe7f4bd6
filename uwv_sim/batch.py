"""``uwv-batch``: closed-loop runs in process, their metrics, and the paper's Tables 5-8.

    uwv-batch [SCENARIO] [CONTROLLER] [--seed N] [--duration S] [--json]
    uwv-batch --paper [--json] [--seed N]

SCENARIO is nominal, parametric, load_drop or a params file; CONTROLLER is bs, abs, nlpd or
anlpd. ``--paper`` runs the 3 x 4 cases and prints the analog of Tables 5-8 beside the
paper's values (Markdown), or with ``--json`` a list of objects with the keys scenario,
controller, rmse_z_m, rmse_psi_deg, int_z, int_psi.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from uwv_control.controllers import CONTROLLERS
from uwv_dynamics.errors import UWVError

from .paper_data import PAPER, PAPER_INT_RATIOS
from .runner import SimResult, run_case
from .scenarios import PARAMS_DIR, SCENARIOS, load_case

__all__ = ['main', 'paper_rows', 'paper_markdown', 'hold_offsets']

KEYS = ('rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi')


def hold_offsets(r: SimResult) -> dict[str, float]:
    """Mean depth error [m] in the first hold (t in [17, 32) s, 5 s after the step ends) and in
    the final hold (t in [45, 60) s)."""
    import numpy as np

    out = {}
    for key, (a, b) in (('hold_offset_z_m', (17.0, 32.0)), ('final_offset_z_m', (45.0, 60.0))):
        s = (r.t >= a) & (r.t < b)
        e = r.eta_true[s, 2] - r.eta_d[s, 2]
        out[key] = float(np.mean(e)) if e.size else float('nan')
    return out


def paper_rows(seed: int | None = None, params_dir: Path = PARAMS_DIR, progress=None) -> list[dict]:
    """Run the 12 cases; one dict per case with the metrics and the paper's values."""
    rows = []
    for scen in SCENARIOS:
        for ctrl in CONTROLLERS:
            r = run_case(load_case(scen, ctrl, params_dir, seed=seed))
            m = r.metrics()
            row = {'scenario': scen, 'controller': ctrl, **m, **hold_offsets(r)}
            row['paper'] = dict(zip(KEYS, PAPER[scen][ctrl]))
            row['realtime_factor'] = r.realtime_factor
            rows.append(row)
            if progress:
                progress(row)
    return rows


def _fmt(x: float, key: str) -> str:
    if key == 'rmse_z_m':
        return f'{x:.4f}'
    if key == 'rmse_psi_deg':
        return f'{x:.4f}'
    return f'{x:.0f}'


def paper_markdown(rows: list[dict]) -> str:
    """Tables 5-8 (ours / paper) and the INT ratios of Secs. 5.4-5.6, as Markdown."""
    by = {(r['scenario'], r['controller']): r for r in rows}
    out = []
    tables = [
        ('Table 5: RMSE, BS and ABS', ('bs', 'abs'), ('rmse_z_m', 'rmse_psi_deg'), ('RMSE_z [m]', 'RMSE_psi [deg]')),
        ('Table 6: RMSE, NLPD and ANLPD', ('nlpd', 'anlpd'), ('rmse_z_m', 'rmse_psi_deg'), ('RMSE_z [m]', 'RMSE_psi [deg]')),
        ('Table 7: INT, BS and ABS', ('bs', 'abs'), ('int_z', 'int_psi'), ('INT_z [N s]', 'INT_psi [N m s]')),
        ('Table 8: INT, NLPD and ANLPD', ('nlpd', 'anlpd'), ('int_z', 'int_psi'), ('INT_z [N s]', 'INT_psi [N m s]')),
    ]
    for title, ctrls, keys, labels in tables:
        out.append(f'**{title}** (ours / paper)\n')
        head = '| case | ' + ' | '.join(f'{c.upper()} {lab}' for c in ctrls for lab in labels) + ' |'
        out.append(head)
        out.append('|' + '---|' * (1 + 2 * len(keys)))
        for scen in SCENARIOS:
            cells = []
            for c in ctrls:
                r = by.get((scen, c))
                for k in keys:
                    if r is None:
                        cells.append('n/a')
                    else:
                        cells.append(f'{_fmt(r[k], k)} / {_fmt(r["paper"][k], k)}')
            out.append(f'| {scen} | ' + ' | '.join(cells) + ' |')
        out.append('')
    out.append('**INT ratios quoted in the paper, Secs. 5.4-5.6** (ours / paper)\n')
    out.append('| case | ratio | ours | paper |')
    out.append('|---|---|---|---|')
    for scen, ratios in PAPER_INT_RATIOS.items():
        for name, (num, den, val) in ratios.items():
            key = 'int_z' if name.endswith('_z') else 'int_psi'
            a, b = by.get((scen, num)), by.get((scen, den))
            ours = f'{a[key] / b[key]:.2f}' if a and b else 'n/a'
            out.append(f'| {scen} | {key.upper()}({num.upper()}) / {key.upper()}({den.upper()}) | {ours} | {val:.2f} |')
    out.append('')
    out.append('**Mean depth error in the holds** (first hold at 0.30 m, 0.40 m in load_drop, '
               't in [17, 32) s / final hold at 0.20 m, t in [45, 60) s; positive = too deep)\n')
    out.append('| case | ' + ' | '.join(c.upper() for c in CONTROLLERS) + ' |')
    out.append('|---|' + '---|' * len(CONTROLLERS))
    for scen in SCENARIOS:
        cells = [
            f'{by[(scen, c)]["hold_offset_z_m"] * 1000:+.1f} / {by[(scen, c)]["final_offset_z_m"] * 1000:+.1f} mm'
            if (scen, c) in by else 'n/a'
            for c in CONTROLLERS
        ]
        out.append(f'| {scen} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(out) + '\n'


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='uwv-batch', description=__doc__.split('\n\n')[0])
    p.add_argument('scenario', nargs='?', default='nominal', help='nominal | parametric | load_drop | FILE.yaml')
    p.add_argument('controller', nargs='?', default='anlpd', help='bs | abs | nlpd | anlpd')
    p.add_argument('--paper', action='store_true', help='run the 12 cases and print Tables 5-8')
    p.add_argument('--json', action='store_true', help='machine-readable output')
    p.add_argument('--seed', type=int, default=None, help='noise seed (default: the scenario file)')
    p.add_argument('--duration', type=float, default=None, help='run length [s] (default: the scenario file)')
    p.add_argument('--params-dir', type=Path, default=PARAMS_DIR, help='folder with vehicle.yaml and gains.yaml')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.paper:
            t0 = time.perf_counter()

            def progress(row: dict) -> None:
                print(f'  {row["scenario"]:10s} {row["controller"]:5s}  RMSE_z {row["rmse_z_m"]:.4f} m  '
                      f'RMSE_psi {row["rmse_psi_deg"]:.4f} deg  ({row["realtime_factor"]:.0f}x real time)',
                      file=sys.stderr, flush=True)

            rows = paper_rows(args.seed, args.params_dir, progress)
            if args.json:
                print(json.dumps([{k: r[k] for k in ('scenario', 'controller') + KEYS} for r in rows], indent=2))
            else:
                print(paper_markdown(rows))
                print(f'12 runs in {time.perf_counter() - t0:.1f} s', file=sys.stderr)
            return 0
        case = load_case(args.scenario, args.controller, args.params_dir, duration=args.duration, seed=args.seed)
        r = run_case(case)
        m = r.metrics()
        if args.json:
            print(json.dumps({'scenario': case.scenario.name, 'controller': args.controller, **m}, indent=2))
        else:
            sc = case.scenario
            print(f'{sc.name} / {args.controller}: {sc.duration:g} s simulated in {r.wall_time:.2f} s '
                  f'({r.realtime_factor:.0f}x real time), seed {sc.seed}')
            print(f'  RMSE_z   {m["rmse_z_m"]:.5f} m')
            print(f'  RMSE_psi {m["rmse_psi_deg"]:.4f} deg')
            print(f'  INT_z    {m["int_z"]:.1f} N s      (t in [3, 50] s)')
            print(f'  INT_psi  {m["int_psi"]:.1f} N m s')
        return 0
    except UWVError as exc:
        print(f'uwv-batch: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
