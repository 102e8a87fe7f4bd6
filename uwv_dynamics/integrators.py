"""Fixed-step integrators."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ._jit import jit_inline

__all__ = ['make_rk4']


def make_rk4(f: Callable) -> Callable:
    """A compiled classical Runge-Kutta step ``step(t, x, u, h, p)`` for x_dot = f(t, x, u, p).

    ``f`` must itself be compiled with :func:`uwv_dynamics._jit.jit`; it is bound at compile
    time, so a call costs no more than the four evaluations of f. The input u is held over
    [t, t + h].
    """

    @jit_inline
    def step(t: float, x: np.ndarray, u: np.ndarray, h: float, p) -> np.ndarray:
        n = x.size
        xt = np.empty(n)
        k1 = f(t, x, u, p)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k1[i]
        k2 = f(t + 0.5 * h, xt, u, p)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k2[i]
        k3 = f(t + 0.5 * h, xt, u, p)
        for i in range(n):
            xt[i] = x[i] + h * k3[i]
        k4 = f(t + h, xt, u, p)
        for i in range(n):
            xt[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        return xt

    return step

