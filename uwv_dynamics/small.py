"""Small dense linear algebra for the compiled kernels.

For 3- and 6-element operands, plain loops compiled by numba beat a BLAS call (no call
overhead, no contiguity copies). Same results as ``@`` up to rounding.
"""

# ruff: noqa: N802, N803, N806
from __future__ import annotations

import numpy as np

from ._jit import jit

__all__ = ['mv', 'mtv', 'mm', 'cross']


@jit
def mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A x."""
    n, m = A.shape
    y = np.zeros(n)
    for i in range(n):
        s = 0.0
        for j in range(m):
            s += A[i, j] * x[j]
        y[i] = s
    return y


@jit
def mtv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A^T x."""
    n, m = A.shape
    y = np.zeros(m)
    for i in range(n):
        xi = x[i]
        for j in range(m):
            y[j] += A[i, j] * xi
    return y


@jit
def mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A B."""
    n, m = A.shape
    k = B.shape[1]
    C = np.zeros((n, k))
    for i in range(n):
        for l in range(m):
            a = A[i, l]
            if a != 0.0:
                for j in range(k):
                    C[i, j] += a * B[l, j]
    return C


@jit
def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors."""
    c = np.empty(3)
    c[0] = a[1] * b[2] - a[2] * b[1]
    c[1] = a[2] * b[0] - a[0] * b[2]
    c[2] = a[0] * b[1] - a[1] * b[0]
    return c
