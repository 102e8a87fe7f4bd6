"""Thruster configuration matrix and bounded allocation.

Column i of the thruster configuration matrix is b_i = [e_i; r_i x e_i] (Fossen 2021,
Eq. 11.13), with r_i the thruster position in base_link_frd [m] and e_i the unit direction
of a positive force. The body wrench is tau = B f.

Allocation solves, as one bounded problem,

    minimise  1/2 ||B f - tau||^2 + 1/2 lambda ||f||^2   subject to  f_min <= f <= f_max

with a primal active-set method for box-constrained convex quadratic programs (Nocedal &
Wright 2006, Sec. 16.5). lambda (``regularization``) is used only where B^T B is singular
(a rank-deficient layout such as Option A); it then picks the minimum-norm solution. With B of
full column rank lambda = 0, so when no limit is active the result is the exact B^+ tau
(B^-1 tau for the square Option B).
"""

# ruff: noqa: N802, N803, N806
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uwv_dynamics._jit import jit
from uwv_dynamics.errors import ConfigError, DimensionError
from uwv_dynamics.small import mtv, mv
from uwv_dynamics.validation import as_float, as_vector, check_keys

__all__ = [
    'ThrusterConfig',
    'configuration_matrix',
    'Allocator',
    'allocate_box_qp',
    'box_qp',
]

_KEYS = (
    'names',
    'positions',
    'directions',
    'force_max',
    'force_min',
    'time_constant',
    'dead_band',
    'regularization',
)


def configuration_matrix(positions: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """B = [b_1 ... b_n], b_i = [e_i; r_i x e_i] (Fossen Eq. 11.13); rows X Y Z K M N."""
    r = np.asarray(positions, dtype=float).reshape(-1, 3)
    e = np.asarray(directions, dtype=float).reshape(-1, 3)
    if r.shape != e.shape:
        raise DimensionError(f'positions {r.shape} and directions {e.shape} differ in shape')
    e = e / np.linalg.norm(e, axis=1, keepdims=True)
    return np.vstack([e.T, np.cross(r, e).T])


@dataclass(frozen=True)
class ThrusterConfig:
    """Validated thruster layout and limits (``thrusters.*`` in ``params/vehicle.yaml``)."""

    names: tuple[str, ...]
    positions: np.ndarray  # (n, 3) [m]
    directions: np.ndarray  # (n, 3) unit vectors
    force_max: np.ndarray  # (n,) [N], > 0
    force_min: np.ndarray  # (n,) [N], < 0
    time_constant: float  # first-order lag [s]; 0 means none
    dead_band: float  # |command| below this gives no thrust [N]
    regularization: float
    matrix: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = len(self.names)
        w = 'thrusters'
        if self.positions.shape != (n, 3):
            raise ConfigError(f'{w}.positions: expected {3 * n} numbers (x, y, z per thruster)')
        if self.directions.shape != (n, 3):
            raise ConfigError(f'{w}.directions: expected {3 * n} numbers (x, y, z per thruster)')
        norms = np.linalg.norm(self.directions, axis=1)
        if np.any(norms < 1e-9):
            i = int(np.argmin(norms))
            raise ConfigError(f'{w}.directions: thruster {self.names[i]} has a zero direction')
        if np.any(self.force_max <= 0.0) or np.any(self.force_min >= 0.0):
            raise ConfigError(f'{w}.force_max/force_min: expected force_min < 0 < force_max')
        object.__setattr__(
            self, 'matrix', configuration_matrix(self.positions, self.directions)
        )

    @property
    def count(self) -> int:
        return len(self.names)

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str = 'thrusters') -> ThrusterConfig:
        """Build from a ``thrusters`` parameter group; unknown keys are errors."""
        check_keys(d, _KEYS[:5], _KEYS[5:], where)
        names = d['names']
        if isinstance(names, str) or not isinstance(names, Sequence) or not names or not all(
            isinstance(s, str) for s in names
        ):
            raise ConfigError(f'{where}.names: expected a non-empty list of thruster names')
        n = len(names)
        return cls(
            names=tuple(names),
            positions=as_vector(d['positions'], 3 * n, f'{where}.positions').reshape(n, 3),
            directions=as_vector(d['directions'], 3 * n, f'{where}.directions').reshape(n, 3),
            force_max=as_vector(d['force_max'], n, f'{where}.force_max', minimum=0.0, strict_min=True),
            force_min=_negative(as_vector(d['force_min'], n, f'{where}.force_min'), f'{where}.force_min'),
            time_constant=as_float(d.get('time_constant', 0.0), f'{where}.time_constant', minimum=0.0),
            dead_band=as_float(d.get('dead_band', 0.0), f'{where}.dead_band', minimum=0.0),
            regularization=as_float(
                d.get('regularization', 1e-9), f'{where}.regularization', minimum=0.0
            ),
        )


def _negative(v: np.ndarray, name: str) -> np.ndarray:
    if np.any(v >= 0.0):
        raise ConfigError(f'{name}: expected every entry < 0 (reverse thrust limit), got {v.tolist()}')
    return v


@jit
def allocate_box_qp(
    B: np.ndarray,
    tau: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    reg: float,
    max_iter: int,
):
    """Minimise 1/2||B f - tau||^2 + reg/2 ||f||^2 on lb <= f <= ub (primal active set).

    Returns ``(f, iterations)``. Each iteration solves the equality-constrained subproblem on
    the free set, then either steps to the first bound it meets (adding it to the working set)
    or, at a subproblem minimum, frees the bound with the most negative multiplier.
    """
    H = B.T @ B + reg * np.eye(B.shape[1])
    return box_qp(H, np.linalg.inv(H), B.T @ tau, lb, ub, max_iter)


@jit
def box_qp(H: np.ndarray, H_inv: np.ndarray, c: np.ndarray, lb: np.ndarray, ub: np.ndarray, max_iter: int):
    """Minimise 1/2 f^T H f - c^T f on lb <= f <= ub, H positive definite (see above)."""
    n = H.shape[0]
    # Unconstrained solution; done when it is within the limits (the common case).
    f = mv(H_inv, c)
    inside = True
    for i in range(n):
        if f[i] < lb[i] or f[i] > ub[i]:
            inside = False
    if inside:
        return f, 0
    # Feasible start: the clipped solution, with every clipped entry in the working set.
    state = np.zeros(n, dtype=np.int64)  # 0 free, -1 at lower, +1 at upper bound
    for i in range(n):
        if f[i] <= lb[i]:
            f[i] = lb[i]
            state[i] = -1
        elif f[i] >= ub[i]:
            f[i] = ub[i]
            state[i] = 1
    it = 0
    while it < max_iter:
        it += 1
        free = np.flatnonzero(state == 0)
        # Minimiser of the quadratic over the free variables, the others held fixed.
        target = f.copy()
        if free.size > 0:
            Hff = np.empty((free.size, free.size))
            rhs = np.empty(free.size)
            for a in range(free.size):
                ia = free[a]
                s = c[ia]
                for j in range(n):
                    if state[j] != 0:
                        s -= H[ia, j] * f[j]
                rhs[a] = s
                for b in range(free.size):
                    Hff[a, b] = H[ia, free[b]]
            sol = np.linalg.solve(Hff, rhs)
            for a in range(free.size):
                target[free[a]] = sol[a]
        # Step towards it as far as the bounds allow.
        alpha = 1.0
        blocking = -1
        for a in range(free.size):
            i = free[a]
            d = target[i] - f[i]
            if d < 0.0 and target[i] < lb[i]:
                step = (lb[i] - f[i]) / d
                if step < alpha:
                    alpha = step
                    blocking = i
            elif d > 0.0 and target[i] > ub[i]:
                step = (ub[i] - f[i]) / d
                if step < alpha:
                    alpha = step
                    blocking = i
        if blocking >= 0:
            for a in range(free.size):
                i = free[a]
                f[i] += alpha * (target[i] - f[i])
            if target[blocking] < lb[blocking]:
                f[blocking] = lb[blocking]
                state[blocking] = -1
            else:
                f[blocking] = ub[blocking]
                state[blocking] = 1
            continue
        f = target
        # At the subproblem minimum: check the multipliers of the bounds in the working set.
        grad = mv(H, f) - c
        worst = -1
        worst_val = 1e-12 * (1.0 + np.max(np.abs(c)))
        for i in range(n):
            if state[i] == -1 and -grad[i] > worst_val:  # would decrease by moving up
                worst_val = -grad[i]
                worst = i
            elif state[i] == 1 and grad[i] > worst_val:  # would decrease by moving down
                worst_val = grad[i]
                worst = i
        if worst < 0:
            return f, it
        state[worst] = 0
    return f, it


@jit
def _allocate_into(
    H: np.ndarray,
    H_inv: np.ndarray,
    B: np.ndarray,
    tau: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    max_iter: int,
    f_out: np.ndarray,
    w_out: np.ndarray,
) -> int:
    f, it = box_qp(H, H_inv, mtv(B, tau), lb, ub, max_iter)
    f_out[:] = f
    w_out[:] = mv(B, f)
    return it


class Allocator:
    """Maps a desired body wrench to thruster forces within each thruster's limits."""

    def __init__(self, config: ThrusterConfig) -> None:
        self.config = config
        self._B = np.ascontiguousarray(config.matrix)
        self._lb = np.ascontiguousarray(config.force_min, dtype=float)
        self._ub = np.ascontiguousarray(config.force_max, dtype=float)
        H = self._B.T @ self._B
        full_rank = np.linalg.matrix_rank(self._B) == config.count
        self._H = H if full_rank else H + float(config.regularization) * np.eye(config.count)
        self._H_inv = np.linalg.inv(self._H)
        self._max_iter = 10 * config.count

    @property
    def matrix(self) -> np.ndarray:
        return self._B

    def allocate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces f (n,) [N] and the wrench they produce, B f (6,) [N, N m]."""
        if tau.dtype != np.float64 or tau.shape != (6,):
            tau = np.ascontiguousarray(tau, dtype=float)
        if tau.shape != (6,):
            raise DimensionError(f'tau: expected shape (6,), got {tau.shape}')
        f = np.empty(self.config.count)
        w = np.empty(6)
        _allocate_into(self._H, self._H_inv, self._B, tau, self._lb, self._ub, self._max_iter, f, w)
        return f, w
