"""The one place that configures numba for the core.

The core is written as plain numpy on small arrays; ``jit`` compiles it with numba in
nopython mode so that the closed loop runs far faster than real time. ``NUMBA_DISABLE_JIT=1``
runs the very same functions as ordinary Python (slow, but handy in a debugger).
No ``fastmath``: results are bit-for-bit repeatable, which the lockstep equivalence needs.
The compiled kernels are cached on disk in a folder named after the kernels' sources
(``uwv_dynamics._kernel_cache``), chosen here before numba is imported.
"""

import sys

from ._kernel_cache import configure

configure()
if 'numba' in sys.modules:  # imported before us: make it read the folder chosen above
    from numba.core.config import reload_config

    reload_config()

from numba import njit  # noqa: E402 (after the cache folder is chosen)

__all__ = ['jit', 'jit_inline']


def jit(func):
    """Compile ``func`` with numba (nopython, cached on disk)."""
    return njit(cache=True, nogil=True)(func)


def jit_inline(func):
    """Like :func:`jit`, and inlined into compiled callers (for small hot helpers)."""
    return njit(cache=True, nogil=True, inline='always')(func)
