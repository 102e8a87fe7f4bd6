"""The one place that configures numba for the core.

The core is written as plain numpy on small arrays; ``jit`` compiles it with numba in
nopython mode so that the closed loop runs far faster than real time. ``NUMBA_DISABLE_JIT=1``
runs the very same functions as ordinary Python (slow, but handy in a debugger).
No ``fastmath``: results are bit-for-bit repeatable, which the lockstep equivalence needs.
"""

from numba import njit

__all__ = ['jit', 'jit_inline']


def jit(func):
    """Compile ``func`` with numba (nopython, cached on disk)."""
    return njit(cache=True, nogil=True)(func)


def jit_inline(func):
    """Like :func:`jit`, and inlined into compiled callers (for small hot helpers)."""
    return njit(cache=True, nogil=True, inline='always')(func)
