"""C2 reference trajectories from way-points (quintic rest-to-rest segments).

Each DOF has way-points (t_0, v_0), ..., (t_m, v_m) with t strictly increasing. Between
consecutive way-points the reference moves rest-to-rest with the quintic
s(r) = 10 r^3 - 15 r^4 + 6 r^5, r = (t - t_i)/(t_{i+1} - t_i), whose first and second
derivatives vanish at both ends, so eta_d is C2 and eta_d_ddot exists everywhere. Before t_0
and after t_m the reference holds. Equal consecutive values make a hold.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.validation import as_vector, check_keys

__all__ = ['Waypoints', 'Trajectory', 'quintic']

DOF_NAMES = ('x', 'y', 'z', 'phi', 'theta', 'psi')


def quintic(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, ds/dr, d2s/dr2 of the rest-to-rest quintic on r in [0, 1] (clipped outside)."""
    r = np.clip(r, 0.0, 1.0)
    s = r**3 * (10.0 - 15.0 * r + 6.0 * r**2)
    ds = 30.0 * r**2 * (1.0 - r) ** 2
    dds = 60.0 * r * (1.0 - r) * (1.0 - 2.0 * r)
    return s, ds, dds


@dataclass(frozen=True)
class Waypoints:
    times: np.ndarray
    values: np.ndarray

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str) -> Waypoints:
        check_keys(d, ('times', 'values'), (), where)
        t = as_vector(d['times'], None, f'{where}.times', minimum=0.0)
        v = as_vector(d['values'], t.size, f'{where}.values')
        if t.size < 1:
            raise ConfigError(f'{where}.times: expected at least one way-point')
        if np.any(np.diff(t) <= 0.0):
            raise ConfigError(f'{where}.times: expected strictly increasing times, got {t.tolist()}')
        return cls(t, v)

    def at(self, t: float) -> tuple[float, float, float]:
        """Scalar (position, velocity, acceleration) at t (the nodes' per-step path)."""
        times, values = self.times, self.values
        if t <= times[0]:
            return float(values[0]), 0.0, 0.0
        for i in range(times.size - 1):
            t0, t1 = times[i], times[i + 1]
            if t < t1:
                T = t1 - t0
                r = (t - t0) / T
                dv = values[i + 1] - values[i]
                s = r * r * r * (10.0 - 15.0 * r + 6.0 * r * r)
                ds = 30.0 * r * r * (1.0 - r) ** 2
                dds = 60.0 * r * (1.0 - r) * (1.0 - 2.0 * r)
                return float(values[i] + dv * s), float(dv * ds / T), float(dv * dds / T**2)
        return float(values[-1]), 0.0, 0.0

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        pos = np.full(t.shape, self.values[0])
        vel = np.zeros(t.shape)
        acc = np.zeros(t.shape)
        for i in range(self.times.size - 1):
            t0, t1 = self.times[i], self.times[i + 1]
            v0, v1 = self.values[i], self.values[i + 1]
            T = t1 - t0
            s, ds, dds = quintic((t - t0) / T)
            seg = t >= t0
            pos = np.where(seg, v0 + (v1 - v0) * s, pos)
            inside = seg & (t <= t1)
            vel = np.where(inside, (v1 - v0) * ds / T, np.where(seg, 0.0, vel))
            acc = np.where(inside, (v1 - v0) * dds / T**2, np.where(seg, 0.0, acc))
        return pos, vel, acc


class Trajectory:
    """The 6-DOF reference: eta_d, eta_d_dot, eta_d_ddot at any time.

    DOF without way-points hold ``initial`` (the vehicle's initial pose).
    """

    def __init__(self, waypoints: Mapping[str, Waypoints], initial: np.ndarray) -> None:
        self.waypoints = dict(waypoints)
        self.initial = np.asarray(initial, dtype=float)

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], initial: np.ndarray, where: str = 'trajectory') -> Trajectory:
        check_keys(d, (), DOF_NAMES, where)
        return cls({k: Waypoints.from_mapping(v, f'{where}.{k}') for k, v in d.items()}, initial)

    def shifted(self, offset: np.ndarray) -> Trajectory:
        """The same moves from another start: every DOF's way-points (and the held initial
        pose) plus ``offset`` (6,), so eta_d(t) + offset, with the same derivatives."""
        offset = np.asarray(offset, dtype=float)
        moved = {k: Waypoints(wp.times, wp.values + offset[DOF_NAMES.index(k)]) for k, wp in self.waypoints.items()}
        return Trajectory(moved, self.initial + offset)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(eta_d, eta_d_dot, eta_d_ddot), each of shape t.shape + (6,)."""
        t = np.asarray(t, dtype=float)
        pos = np.broadcast_to(self.initial, t.shape + (6,)).copy()
        vel = np.zeros(t.shape + (6,))
        acc = np.zeros(t.shape + (6,))
        for k, wp in self.waypoints.items():
            i = DOF_NAMES.index(k)
            pos[..., i], vel[..., i], acc[..., i] = wp.evaluate(t)
        return pos, vel, acc

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(eta_d, eta_d_dot, eta_d_ddot) at one time t, each (6,)."""
        pos = self.initial.copy()
        vel = np.zeros(6)
        acc = np.zeros(6)
        for k, wp in self.waypoints.items():
            i = DOF_NAMES.index(k)
            pos[i], vel[i], acc[i] = wp.at(t)
        return pos, vel, acc
