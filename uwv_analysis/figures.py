"""Paper-style figures from recorded runs (matplotlib, non-interactive Agg backend).

* ``tracking_<scenario>.png`` (Figs. 4, 5, 7): depth and yaw with the reference, their errors,
  and the control inputs tau_eta, one line per controller; 3 x 2 axes.
* ``gains_<abs|anlpd>.png`` (Figs. 6, 8): the observer gains k1, k2 for depth and yaw, one
  line per scenario; 2 x 2 axes.
* ``disturbance_<abs|anlpd>.png`` (Figs. 9, 10): the estimates M_eta d_hat for depth and yaw,
  one row per scenario; n x 2 axes.

Each PNG records its axes count in its metadata (``Description: axes=N``), and the tracking
figure the times it marks (``marks=M``): a dotted vertical line in the run's colour on every
axis at each time a parameter was set during the run (``scripts/param.sh``, the gains tuned
in the pool), so each change is seen beside what followed it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .bagio import BagRun  # noqa: E402
from .metrics import wrap_error  # noqa: E402

__all__ = ['draw_all', 'tracking_figure', 'gains_figure', 'disturbance_figure']

STRIDE = 2  # plot every 2nd sample (50 Hz): indistinguishable at figure size, half the drawing

COLORS = {'bs': '#1f77b4', 'abs': '#d62728', 'nlpd': '#2ca02c', 'anlpd': '#9467bd'}
SCEN_COLORS = {'nominal': '#1f77b4', 'parametric': '#d62728', 'load_drop': '#2ca02c'}
ORDER = tuple(COLORS)
SCENARIOS = tuple(SCEN_COLORS)


def _save(fig, path: Path, marks: int | None = None) -> Path:
    n = len(fig.axes)
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={'Description': f'axes={n}' + ('' if marks is None else f' marks={marks}')})
    plt.close(fig)
    return path


def tracking_figure(runs: list[BagRun], scenario: str, path: Path) -> Path:
    fig, ax = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    ref_drawn = False
    marks = 0
    for run in sorted(runs, key=lambda r: ORDER.index(r.controller) if r.controller in ORDER else 9):
        if not run.has_tracking:
            continue
        t = run.t[::STRIDE]
        sl = slice(None, None, STRIDE)
        c = COLORS.get(run.controller, 'k')
        # the true state, or a vehicle run's estimate (all it knows)
        lab = run.controller.upper() + ('' if run.has_truth else ' (estimated state)')
        eta, ref = run.eta_state[sl], run.eta_d[sl]
        if not ref_drawn:
            ax[0, 0].plot(t, ref[:, 2], 'k--', lw=1.2, label='reference')
            ax[0, 1].plot(t, np.degrees(ref[:, 5]), 'k--', lw=1.2, label='reference')
            ref_drawn = True
        ax[0, 0].plot(t, eta[:, 2], color=c, lw=1, label=lab)
        ax[0, 1].plot(t, np.degrees(eta[:, 5]), color=c, lw=1, label=lab)
        ax[1, 0].plot(t, 100 * (eta[:, 2] - ref[:, 2]), color=c, lw=1, label=lab)
        ax[1, 1].plot(t, np.degrees(wrap_error(eta[:, 5] - ref[:, 5])), color=c, lw=1, label=lab)
        if run.has('tau_eta'):
            ax[2, 0].plot(t, run.tau_eta[sl, 2], color=c, lw=0.8, label=lab)
            ax[2, 1].plot(t, run.tau_eta[sl, 5], color=c, lw=0.8, label=lab)
        marks += _mark_changes(ax, run, c, lab)
    labels = (('depth z [m]', 'yaw ψ [deg]'), ('depth error [cm]', 'yaw error [deg]'),
              ('τ_z [N]', 'τ_ψ [N m]'))
    for i in range(3):
        for j in range(2):
            ax[i, j].set_ylabel(labels[i][j])
            ax[i, j].grid(alpha=0.3)
            ax[i, j].legend(fontsize=7, loc='best')
    ax[0, 0].invert_yaxis()  # depth positive down, drawn downwards
    for j in range(2):
        ax[2, j].set_xlabel('time [s]')
    fig.suptitle(f'{scenario}: tracking, errors and control inputs')
    return _save(fig, path, marks)


def _mark_changes(ax, run: BagRun, color: str, label: str) -> int:
    """A dotted line on every axis at each time the run's parameters were set; the count."""
    times = sorted({c['t_s'] for c in run.parameter_changes if run.t.size and run.t[0] <= c['t_s'] <= run.t[-1]})
    for k, t in enumerate(times):
        for a in ax.flat:
            a.axvline(t, color=color, ls=':', lw=0.9, label=f'{label}: gains set' if k == 0 and a is ax[1, 0] else None)
    return len(times)


def gains_figure(runs: list[BagRun], controller: str, path: Path) -> Path:
    fig, ax = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for run in runs:
        if not run.has('gains'):
            continue
        g = run.series['gains'][::STRIDE]
        t = run.t[::STRIDE]
        c = SCEN_COLORS.get(run.scenario, 'k')
        for j, (i, name) in enumerate(((2, 'z'), (5, 'ψ'))):
            ax[0, j].plot(t, g[:, i], color=c, lw=1, label=run.scenario)
            ax[1, j].plot(t, g[:, 6 + i], color=c, lw=1, label=run.scenario)
            ax[0, j].set_ylabel(f'k1 ({name}) [-]')
            ax[1, j].set_ylabel(f'k2 ({name}) [-]')
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    for j in range(2):
        ax[1, j].set_xlabel('time [s]')
    fig.suptitle(f'AGSTA-ESO adaptive gains, {controller.upper()} scheme')
    return _save(fig, path)


def disturbance_figure(runs: list[BagRun], controller: str, path: Path) -> Path:
    runs = sorted(runs, key=lambda r: SCENARIOS.index(r.scenario) if r.scenario in SCENARIOS else 9)
    n = max(1, len(runs))
    fig, ax = plt.subplots(n, 2, figsize=(10, 2.6 * n + 0.6), sharex=True, squeeze=False)
    for k, run in enumerate(runs):
        if run.has('d_hat_force'):
            d = run.series['d_hat_force'][::STRIDE]
            ax[k, 0].plot(run.t[::STRIDE], d[:, 2], color='#d62728', lw=1)
            ax[k, 1].plot(run.t[::STRIDE], d[:, 5], color='#1f77b4', lw=1)
        ax[k, 0].set_ylabel(f'{run.scenario}\nd̂_z [N]')
        ax[k, 1].set_ylabel('d̂_ψ [N m]')
        for a in ax[k]:
            a.grid(alpha=0.3)
    for j in range(2):
        ax[-1, j].set_xlabel('time [s]')
    fig.suptitle(f'Disturbance estimates M_η d̂, {controller.upper()} scheme')
    return _save(fig, path)


def draw_all(runs: list[BagRun], out_dir: Path) -> list[Path]:
    """Every figure the given runs allow; returns the files written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    made = []
    by_scen: dict[str, list[BagRun]] = {}
    for r in runs:
        by_scen.setdefault(r.scenario, []).append(r)
    for scen, rs in by_scen.items():
        made.append(tracking_figure(rs, scen, out_dir / f'tracking_{scen}.png'))
    for ctrl in ('abs', 'anlpd'):
        rs = [r for r in runs if r.controller == ctrl]
        if rs:
            made.append(gains_figure(rs, ctrl, out_dir / f'gains_{ctrl}.png'))
            made.append(disturbance_figure(rs, ctrl, out_dir / f'disturbance_{ctrl}.png'))
    return made


def figure_counts(png: Path) -> dict[str, int]:
    """What a figure recorded in its PNG metadata: ``axes``, and ``marks`` for a tracking one."""
    from PIL import Image

    with Image.open(png) as im:
        desc = im.info.get('Description', '')
    return {k: int(v) for k, _, v in (w.partition('=') for w in desc.split()) if v.isdigit()}


def axes_count(png: Path) -> int:
    """The axes count a figure recorded in its PNG metadata."""
    return figure_counts(png).get('axes', -1)


