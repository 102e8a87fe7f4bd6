"""The paper-style report of a set of runs: Tables 5-8 beside the paper's values, the INT
ratios of Secs. 5.4-5.6 and the mean depth error in the holds (Markdown).

The rows come from the in-process runner (``uwv-batch --paper``) or from recorded bags
(``uwv-analyze --report``); a run is anything with ``t``, ``eta_true`` and ``eta_d``.
"""

from __future__ import annotations

from uwv_control.registry import CONTROLLERS

from .paper_data import PAPER, PAPER_INT_RATIOS

__all__ = ['KEYS', 'SCENARIOS', 'hold_offsets', 'paper_markdown', 'aggregate_seeds', 'orderings', 'fidelity']

KEYS = ('rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi')
SCENARIOS = tuple(PAPER)  # the paper's three experiments, in its order


def hold_offsets(r, eta=None) -> dict[str, float]:
    """Mean depth error [m] in the first hold (t in [17, 32) s, 5 s after the step ends) and in
    the final hold (t in [45, 60) s), of the true pose or of ``eta`` (a vehicle run's estimate)."""
    import numpy as np

    eta = r.eta_true if eta is None else eta
    out = {}
    for key, (a, b) in (('hold_offset_z_m', (17.0, 32.0)), ('final_offset_z_m', (45.0, 60.0))):
        s = (r.t >= a) & (r.t < b)
        e = eta[s, 2] - r.eta_d[s, 2]
        e = e[np.isfinite(e)]
        out[key] = float(np.mean(e)) if e.size else float('nan')
    return out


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
        ('Table 6: RMSE, NLPD and ANLPD', ('nlpd', 'anlpd'), ('rmse_z_m', 'rmse_psi_deg'),
         ('RMSE_z [m]', 'RMSE_psi [deg]')),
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
                    elif 'spread' in r:  # several seeds: median [min-max] / paper
                        lo, hi = r['spread'][k]
                        cells.append(f'{_fmt(r[k], k)} [{_fmt(lo, k)}-{_fmt(hi, k)}] / {_fmt(r["paper"][k], k)}')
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
    if len(by) == 12:
        f = fidelity(rows)
        out.append('')
        out.append(f'**Fidelity**: {f["cells_within"]} of {f["cells"]} cells of Tables 5-8 within x2 of the paper; '
                   f'{f["winners"]} of {f["rows_compared"]} RMSE rows with the paper\'s winner (adaptive law '
                   f'against its partner).')
    if any('spread' in r for r in rows):
        out.append('')
        out.append(f'**Over {rows[0]["seeds"]} seeds** (cells are median [min-max]; the holds are medians)\n')
        out.extend(f'- {line}' for line in orderings_from(rows))
    return '\n'.join(out) + '\n'


def aggregate_seeds(rows: list[dict]) -> list[dict]:
    """One row per (scenario, controller): the median over seeds of every number, with
    ``spread[key] = (min, max)`` for the four paper metrics and ``runs`` the per-seed rows."""
    import numpy as np

    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r['scenario'], r['controller']), []).append(r)
    out = []
    for (scen, ctrl), rs in groups.items():
        agg = {'scenario': scen, 'controller': ctrl, 'paper': rs[0]['paper'], 'seeds': len(rs), 'runs': rs}
        for k, v in rs[0].items():
            if isinstance(v, float):
                agg[k] = float(np.median([r[k] for r in rs]))
        agg['spread'] = {k: (min(r[k] for r in rs), max(r[k] for r in rs)) for k in KEYS}
        out.append(agg)
    return out


def orderings(rows: list[dict]) -> dict[tuple[str, str, str], tuple[int, int]]:
    """(scenario, adaptive, partner) -> (seeds in which RMSE_z(adaptive) < RMSE_z(partner), seeds)."""
    by: dict[tuple[str, str, int], float] = {(r['scenario'], r['controller'], r['seed']): r['rmse_z_m'] for r in rows}
    out = {}
    for scen in SCENARIOS:
        for ada, base in (('abs', 'bs'), ('anlpd', 'nlpd')):
            seeds = sorted({s for (sc, c, s) in by if sc == scen and c == ada} & {s for (sc, c, s) in by
                                                                                if sc == scen and c == base})
            if seeds:
                wins = sum(by[(scen, ada, s)] < by[(scen, base, s)] for s in seeds)
                out[(scen, ada, base)] = (wins, len(seeds))
    return out


def orderings_from(aggregated: list[dict]) -> list[str]:
    runs = [r for a in aggregated for r in a.get('runs', [])]
    return [f'{scen}: RMSE_z({ada.upper()}) < RMSE_z({base.upper()}) in {w} of {n} seeds'
            for (scen, ada, base), (w, n) in orderings(runs).items()]


def fidelity(rows: list[dict], factor: float = 2.0) -> dict:
    """How close a set of rows (one per case, or medians over seeds) is to Tables 5-8:
    ``cells_within`` of ``cells`` are within ``factor`` of the paper's value either way;
    ``winners`` of ``rows_compared`` RMSE rows (scenario x pair x DOF) have the paper's winner
    (adaptive law against its partner); ``misses`` lists the cells outside."""
    by = {(r['scenario'], r['controller']): r for r in rows}
    cells = within = 0
    misses = []
    for (scen, ctrl), r in sorted(by.items()):
        for k in KEYS:
            ours, paper = r[k], r['paper'][k]
            cells += 1
            if paper > 0 and ours > 0 and 1.0 / factor <= ours / paper <= factor:
                within += 1
            else:
                misses.append(f'{scen}/{ctrl} {k}: {ours:.4g} vs {paper:.4g}')
    winners = compared = 0
    for scen in SCENARIOS:
        for ada, base in (('abs', 'bs'), ('anlpd', 'nlpd')):
            a, b = by.get((scen, ada)), by.get((scen, base))
            if not (a and b):
                continue
            for k in ('rmse_z_m', 'rmse_psi_deg'):
                compared += 1
                winners += (a[k] < b[k]) == (a['paper'][k] < b['paper'][k])
    return {'cells': cells, 'cells_within': within, 'rows_compared': compared, 'winners': winners,
            'misses': misses}
