"""``uwv-tune``: the stated, reproducible tuning of a law's gains on the nominal scenario.

The paper's own procedure (Sec. 5.1, Scenario 1): "the controller's gains are adjusted to
obtain the best tracking; these gains remain unchanged during the rest of the experiments".
Table 3's yaw gains (and Table 1's) do not survive a thruster with a 0.1 s lag and 20 ms of
dead time (docs/plant_realism.md, "Yaw at realistic lag"), so we retune them the same way:

- **plant**: the realistic plant (``params/realism.yaml``), nominal scenario, 60 s;
- **objective**: the median over ``--seeds`` of RMSE of the *estimated* error of the DOF (what
  the vehicle knows, as the paper measured it), over the whole run (Eq. 81);
- **search space** (``--law``):
  - ``bs``: the two backstepping gains of the DOF, gamma and upsilon, on a grid;
  - ``nlpd``: b_p and b_d of the DOF scaled by factors on a grid; d_p, d_d, mu_p, mu_d stay
    Table 3's, so the shape of the saturating gain functions (Eqs. 70-71) is the paper's;
- **the pick**: with a lagging actuator, tracking improves with gain until the loop breaks into
  a limit cycle, so the plain minimum sits on the edge of instability. A limit cycle shows in
  the control effort (INT rises 10-50 times). We take the best point that is *robust*: it
  and its grid neighbours (one step up or down in each gain) all keep INT within 1.5 times the
  grid's smallest INT;
- the non-adaptive law is tuned; its adaptive partner (ABS, ANLPD) takes the same gains, as in
  Tables 1 and 3. The observer gains stay Tables 2 and 4.

    uwv-tune --law nlpd --dof psi --seeds 1-3 [--json OUT] [--workers N]

prints every grid point (objective, true RMSE, INT) and the best, as a params snippet.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uwv_dynamics.errors import UWVError
from uwv_dynamics.paramfile import load_params_file

from .parallel import default_workers, map_ordered
from .runner import run_case
from .scenarios import PARAMS_DIR, load_case

__all__ = ['GRIDS', 'tune', 'robust_pick', 'main']

DOF = {'z': 2, 'psi': 5}
GRIDS = {
    'bs': {'gamma': (2.0, 4.0, 6.0, 8.0, 12.0, 16.34, 24.0), 'upsilon': (2.0, 4.0, 6.0, 8.0, 12.0, 18.0, 36.65)},
    'nlpd': {'b_p': (0.1, 0.2, 0.5, 1.0, 1.5, 2.0, 3.0), 'b_d': (3.0, 10.0, 25.0, 40.0, 60.0, 100.0, 150.0)},
}


def _gains(doc: dict, law: str) -> dict:
    return {k: np.asarray(v, dtype=float) for k, v in doc['controller'][law].items() if isinstance(v, list)}


def tune(law: str, dof: str, seeds: Sequence[int], params_dir: Path = PARAMS_DIR, progress=None,
         workers: int = 1) -> list[dict]:
    """Evaluate the grid of ``law`` for ``dof``; rows sorted best first. ``workers`` > 1 spreads
    the grid points over that many Dask worker processes (the same rows either way)."""
    names = tuple(GRIDS[law])
    base = _gains(load_params_file(params_dir / 'gains_paper.yaml'), law)  # the search starts from Tables 1, 3
    items = [(law, dof, dict(zip(names, values)), tuple(seeds), params_dir, base)
             for values in itertools.product(*(GRIDS[law][n] for n in names))]
    rows = map_ordered(grid_point, items, workers, progress)
    return sorted(rows, key=lambda r: r['objective'])


def grid_point(law: str, dof: str, point: dict, seeds: Sequence[int], params_dir: Path, base: dict) -> dict:
    """One grid point: the law's gains ``base`` with ``point`` put in for ``dof``, run on every seed."""
    i = DOF[dof]
    gains = {}
    for n, v in point.items():
        g = base[n].copy()
        g[i] = v if law == 'bs' else v * base[n][i]  # nlpd: a factor on Table 3's value
        gains[n] = g.tolist()
    runs = []
    for seed in seeds:
        case = load_case('nominal', law, params_dir, seed=seed, overrides={'controller': {law: gains}})
        try:
            runs.append(run_case(case).metrics())
        except UWVError:
            runs.append(None)
    ok = [m for m in runs if m is not None and np.isfinite(m['rmse_z_m'])]
    key = 'rmse_z_m' if dof == 'z' else 'rmse_psi_deg'
    return {'law': law, 'dof': dof, **point,
            'objective': float(np.median([m[key] for m in ok])) if len(ok) == len(runs) else float('inf'),
            'true': float(np.median([m[key.replace('_m', '_true_m').replace('_deg', '_true_deg')] for m in ok]))
            if ok else float('inf'),
            'int': float(np.median([m['int_z' if dof == 'z' else 'int_psi'] for m in ok])) if ok else float('inf'),
            'gains': {n: gains[n] for n in point}}


def robust_pick(rows: list[dict], law: str, margin: float = 1.5) -> dict:
    """The best row whose grid neighbours and itself all keep INT <= margin x the smallest INT."""
    names = tuple(GRIDS[law])
    grid = [GRIDS[law][n] for n in names]
    by_point = {tuple(r[n] for n in names): r for r in rows}
    floor = min(r['int'] for r in rows)

    def calm(point) -> bool:
        r = by_point.get(point)
        return r is None or r['int'] <= margin * floor  # off the grid: no evidence against

    robust = []
    for point, r in by_point.items():
        idx = [grid[j].index(v) for j, v in enumerate(point)]
        neighbours = []
        for j in range(len(names)):
            for step in (-1, 1):
                i = idx[j] + step
                if 0 <= i < len(grid[j]):
                    q = list(point)
                    q[j] = grid[j][i]
                    neighbours.append(tuple(q))
        if calm(point) and all(calm(q) for q in neighbours):
            robust.append(r)
    if not robust:
        raise UWVError(f'uwv-tune: no robust point on the {law} grid (every point or a neighbour limit-cycles)')
    return min(robust, key=lambda r: r['objective'])


def main(argv: Sequence[str] | None = None) -> int:
    from .batch import output_problem, parse_seeds

    p = argparse.ArgumentParser(prog='uwv-tune', description=__doc__.split('\n\n')[0])
    p.add_argument('--law', choices=tuple(GRIDS), required=True, help='the law whose gains are tuned (its adaptive '
                   'partner takes the same)')
    p.add_argument('--dof', choices=tuple(DOF), default='psi', help='the degree of freedom (default psi)')
    p.add_argument('--seeds', default='1-3', help='noise seeds A-B or a list 1,4,7; the objective is their median '
                   '(default 1-3)')
    p.add_argument('--params-dir', type=Path, default=PARAMS_DIR, help='folder with vehicle.yaml, gains.yaml, ... '
                   '(default: params/)')
    p.add_argument('--json', type=Path, default=None, help='write every grid point here')
    p.add_argument('--workers', type=int, default=None,
                   help='Dask worker processes (default: the cores for 24 runs or more, else 1, this process)')
    args = p.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        p.error(f'--workers: expected an integer >= 1, got {args.workers}')
    if why := output_problem(args.json, '--json'):  # before the grid, not after it
        print(f'uwv-tune: {why}', file=sys.stderr)
        return 2
    done: list[int] = []
    grid = int(np.prod([len(v) for v in GRIDS[args.law].values()]))
    try:
        seeds = parse_seeds(args.seeds)

        def progress(r: dict) -> None:
            done.append(1)
            point = '  '.join(f'{n} {r[n]:<6g}' for n in GRIDS[args.law])
            print(f'{point}  objective {r["objective"]:.5f}  true {r["true"]:.5f}  INT {r["int"]:.1f}',
                  file=sys.stderr, flush=True)

        workers = default_workers(grid * len(seeds)) if args.workers is None else args.workers
        rows = tune(args.law, args.dof, seeds, args.params_dir, progress, workers)
    except UWVError as exc:
        print(f'uwv-tune: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: the cluster (if any) is closed by now
        print(f'uwv-tune: interrupted after {len(done)} of {grid} grid points; nothing was written', file=sys.stderr)
        return 130
    code = 0
    if args.json:
        try:
            args.json.write_text(json.dumps(rows, indent=1))
        except OSError as exc:  # a disk that filled meanwhile: the picks below still print
            print(f'uwv-tune: cannot write {args.json} ({exc.strerror})', file=sys.stderr)
            code = 1
    for title, best in (('lowest objective', rows[0]), ('robust pick', robust_pick(rows, args.law))):
        print(f'{title} ({args.law}, {args.dof}): ' + ', '.join(f'{n} = {best[n]:g}' for n in GRIDS[args.law])
              + f'; objective {best["objective"]:.5f}, true {best["true"]:.5f}, INT {best["int"]:.1f}')
    for n, g in best['gains'].items():
        print(f'  {n}: {json.dumps([round(v, 6) for v in g])}')
    return code


if __name__ == '__main__':
    sys.exit(main())
