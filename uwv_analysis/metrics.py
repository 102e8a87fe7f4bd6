"""Tracking metrics of paper Sec. 5.3.

RMSE (Eq. 81): sqrt(1/T_f integral_0^T_f e(t)^2 dt), here over uniformly spaced samples, so
the mean of e_k^2; yaw in degrees. INT (Eq. 82): integral_{t1}^{t2} |tau(t)| dt with
t1 = 3 s, t2 = 50 s, for the controller's earth-fixed output tau_eta (z and psi). The control
input is piecewise constant (held over each period), so the integral is exact for the samples:
sum |tau_k| (t_{k+1} - t_k), each interval clipped to [t1, t2].
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ['T1', 'T2', 'rmse', 'integral_abs', 'wrap_error', 'tracking_metrics', 'estimation_metrics',
           'summary_lines']

T1 = 3.0  # [s] Eq. (82)
T2 = 50.0  # [s]


def wrap_error(e: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    w = np.mod(np.asarray(e) + np.pi, 2.0 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def rmse(e: np.ndarray) -> float:
    """Eq. (81) on uniformly spaced samples."""
    e = np.asarray(e, dtype=float)
    if e.size == 0:
        return math.nan
    return float(np.sqrt(np.mean(e**2)))


def integral_abs(t: np.ndarray, u: np.ndarray, t1: float = T1, t2: float = T2, period: float | None = None) -> float:
    """Eq. (82) for a zero-order-held signal u_k on [t_k, t_{k+1}).

    The last sample is held for ``period`` (default: the median sample spacing). NaN when the
    samples end before t1: a run that never reaches the window has no INT (not 0).
    """
    t = np.asarray(t, dtype=float)
    u = np.abs(np.asarray(u, dtype=float))
    if t.size == 0:
        return math.nan
    if period is None:
        period = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    t_end = np.append(t[1:], t[-1] + period)
    if t_end[-1] <= t1:
        return math.nan
    lo = np.clip(t, t1, t2)
    hi = np.clip(t_end, t1, t2)
    return float(np.sum(u * np.maximum(hi - lo, 0.0)))


def tracking_metrics(
    t: np.ndarray,
    eta: np.ndarray,
    eta_d: np.ndarray,
    tau_eta: np.ndarray,
    t1: float = T1,
    t2: float = T2,
) -> dict[str, float]:
    """RMSE_z [m], RMSE_psi [deg], INT_z [N s], INT_psi [N m s] of one run."""
    e_z = eta[:, 2] - eta_d[:, 2]
    e_psi = wrap_error(eta[:, 5] - eta_d[:, 5])
    return {
        'rmse_z_m': rmse(e_z),
        'rmse_psi_deg': math.degrees(rmse(e_psi)),
        'int_z': integral_abs(t, tau_eta[:, 2], t1, t2),
        'int_psi': integral_abs(t, tau_eta[:, 5], t1, t2),
    }


def estimation_metrics(t: np.ndarray, d_hat_force: np.ndarray, d_true_force: np.ndarray,
                       t_from: float = T1) -> dict[str, float]:
    """The observer's estimation error, which no pool experiment can measure: RMSE of
    M_eta d_hat - M_eta d (both earth-fixed forces, /uwv/disturbance_estimate against
    /uwv/ground_truth/disturbance) for z [N] and psi [N m], from ``t_from`` on (the observer's
    start-up transient excluded, as the INT window of Eq. 82 excludes it). NaN rows are skipped."""
    out = {}
    s = np.asarray(t) >= t_from
    for key, i in (('est_rmse_z_n', 2), ('est_rmse_psi_nm', 5)):
        e = np.asarray(d_hat_force)[s, i] - np.asarray(d_true_force)[s, i]
        out[key] = rmse(e[np.isfinite(e)])
    return out


def summary_lines(m: dict[str, float], t_end: float, t1: float = T1, t2: float = T2) -> list[str]:
    """The four metrics as uwv-batch and run_scenario.sh print them, with the INT window the
    run covers: [t1, t2] (Eq. 82), [t1, t_end] for a run that ends inside it, none before t1."""
    if t_end <= t1:
        window = f'none: the run ends at {t_end:g} s, the window is t in [{t1:g}, {t2:g}] s'
    elif t_end < t2:
        window = f't in [{t1:g}, {t_end:g}] s: the run ends before {t2:g} s'
    else:
        window = f't in [{t1:g}, {t2:g}] s'

    def num(v: float, fmt: str, unit: str) -> str:
        return 'n/a' if math.isnan(v) else f'{v:{fmt}} {unit}'

    return [f'  RMSE_z   {num(m["rmse_z_m"], ".5f", "m")}',
            f'  RMSE_psi {num(m["rmse_psi_deg"], ".4f", "deg")}',
            f'  INT_z    {num(m["int_z"], ".1f", "N s"):<14s} ({window})',
            f'  INT_psi  {num(m["int_psi"], ".1f", "N m s")}']
