"""Reading the recorder's bags without ROS (rosbags): time histories keyed by stamp.

:func:`read_bag` returns a :class:`BagRun`, one row per control step (the stamps of
``/uwv/ground_truth/odom``), with the same field names as the in-process
:class:`~uwv_sim.runner.SimResult` where they exist, so the same metrics apply to both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uwv_dynamics.errors import UWVError

from .metrics import T1, T2, tracking_metrics

__all__ = ['BagError', 'BagRun', 'read_bag', 'TOPIC_FIELDS']


class BagError(UWVError, RuntimeError):
    """The folder is not a readable bag, or lacks what was asked for."""


def _euler(q) -> tuple[float, float, float]:
    x, y, z, w = q.x, q.y, q.z, q.w
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def _odom(m):
    p, q, t = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
    return [p.x, p.y, p.z, *_euler(q), t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z]


def _ref(m):
    pt = m.points[0]
    tr, v, a = pt.transforms[0], pt.velocities[0], pt.accelerations[0]
    return [tr.translation.x, tr.translation.y, tr.translation.z, *_euler(tr.rotation),
            v.linear.x, v.linear.y, v.linear.z, v.angular.x, v.angular.y, v.angular.z,
            a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z]


def _wrench(m):
    f, t = m.wrench.force, m.wrench.torque
    return [f.x, f.y, f.z, t.x, t.y, t.z]


def _efforts(m):
    return list(m.effort)


def _gains(m):
    return list(m.data)


# topic -> (field name, decoder)
TOPIC_FIELDS = {
    '/uwv/ground_truth/odom': ('x_true', _odom),
    '/uwv/odom': ('y_meas', _odom),
    '/uwv/reference': ('ref', _ref),
    '/uwv/controller/tau_eta': ('tau_eta', _wrench),
    '/uwv/wrench_cmd': ('tau', _wrench),
    '/uwv/wrench_allocated': ('tau_alloc', _wrench),
    '/uwv/disturbance_estimate': ('d_hat_force', _wrench),
    '/uwv/thrusters/cmd': ('f_cmd', _efforts),
    '/uwv/thrusters/state': ('f_thrust', _efforts),
    '/uwv/observer/gains': ('gains', _gains),
}


@dataclass
class BagRun:
    """A recorded run, aligned on the ground-truth stamps. Missing topics are None."""

    path: Path
    t: np.ndarray
    series: dict[str, np.ndarray]
    stamps: dict[str, np.ndarray]
    counts: dict[str, int]
    types: dict[str, str] = field(default_factory=dict)

    def get(self, name: str) -> np.ndarray | None:
        return self.series.get(name)

    @property
    def eta_true(self) -> np.ndarray:
        return self.series['x_true'][:, :6]

    @property
    def eta_d(self) -> np.ndarray:
        return self.series['ref'][:, :6]

    @property
    def tau_eta(self) -> np.ndarray:
        return self.series['tau_eta']

    def metrics(self, t1: float = T1, t2: float = T2) -> dict[str, float]:
        for name in ('x_true', 'ref', 'tau_eta'):
            if self.series.get(name) is None:
                raise BagError(f'{self.path}: cannot compute the metrics without {name}')
        return tracking_metrics(self.t, self.eta_true, self.eta_d, self.tau_eta, t1, t2)


def read_bag(path: str | Path, topics: list[str] | None = None) -> BagRun:
    """Read a rosbag2 folder written by ``uwv-recorder`` (or any with the same topics)."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag folder')
    wanted = set(topics or TOPIC_FIELDS)
    raw: dict[str, tuple[list[int], list[list[float]]]] = {}
    types: dict[str, str] = {}
    try:
        with AnyReader([path]) as reader:
            conns = [c for c in reader.connections if c.topic in wanted and c.topic in TOPIC_FIELDS]
            for c in conns:
                types[c.topic] = c.msgtype
            for conn, timestamp, data in reader.messages(connections=conns):
                msg = reader.deserialize(data, conn.msgtype)
                stamp = getattr(getattr(msg, 'header', None), 'stamp', None)
                ns = stamp.sec * 1_000_000_000 + stamp.nanosec if stamp is not None else timestamp
                st, vals = raw.setdefault(conn.topic, ([], []))
                st.append(ns)
                vals.append(TOPIC_FIELDS[conn.topic][1](msg))
    except UWVError:
        raise
    except Exception as exc:  # rosbags raises several types for a folder that is not a bag
        raise BagError(f'{path}: not a readable rosbag2 folder ({type(exc).__name__}: {exc})') from None
    if '/uwv/ground_truth/odom' not in raw:
        raise BagError(f'{path}: no /uwv/ground_truth/odom messages; cannot build the time base')
    grid = np.asarray(raw['/uwv/ground_truth/odom'][0], dtype=np.int64)
    series: dict[str, np.ndarray] = {}
    stamps: dict[str, np.ndarray] = {}
    counts = {t: len(v[0]) for t, v in raw.items()}
    for topic, (st, vals) in raw.items():
        name = TOPIC_FIELDS[topic][0]
        st_arr = np.asarray(st, dtype=np.int64)
        arr = np.asarray(vals, dtype=float)
        stamps[name] = st_arr
        # align on the grid: row k holds the message stamped grid[k] (NaN where absent)
        out = np.full((grid.size, arr.shape[1]), np.nan)
        idx = np.searchsorted(grid, st_arr)
        ok = (idx < grid.size) & (grid[np.minimum(idx, grid.size - 1)] == st_arr)
        out[idx[ok]] = arr[ok]
        series[name] = out
    return BagRun(path=path, t=grid * 1e-9, series=series, stamps=stamps, counts=counts, types=types)


def main(argv: list[str] | None = None) -> int:
    """``python -m uwv_sim.bagio BAG``: print a bag's metrics (the run script's summary)."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print('usage: python -m uwv_sim.bagio BAG', file=sys.stderr)
        return 2
    try:
        run = read_bag(args[0])
        m = run.metrics()
    except UWVError as exc:
        print(f'uwv: {exc}', file=sys.stderr)
        return 1
    print(f'  RMSE_z   {m["rmse_z_m"]:.5f} m')
    print(f'  RMSE_psi {m["rmse_psi_deg"]:.4f} deg')
    print(f'  INT_z    {m["int_z"]:.1f} N s      (t in [3, 50] s)')
    print(f'  INT_psi  {m["int_psi"]:.1f} N m s')
    print(f'  bag      {run.path}  ({sum(run.counts.values())} messages, {run.t.size} steps)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
