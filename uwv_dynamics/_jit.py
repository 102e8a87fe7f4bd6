"""The one place that configures numba for the core.

The core is written as plain numpy on small arrays; ``jit`` compiles it with numba in
nopython mode so that the closed loop runs far faster than real time. ``NUMBA_DISABLE_JIT=1``
runs the very same functions as ordinary Python (slow, but handy in a debugger).
No ``fastmath``: results are bit-for-bit repeatable, which the lockstep equivalence needs.
The compiled kernels are cached on disk in a folder named after the kernels' sources
(``uwv_dynamics._kernel_cache``), chosen here before numba is imported.

**Loading a cached kernel without numba's whole registry.** Before it loads a kernel from its
disk cache, numba refreshes its CPU target: it imports every implementation registry it has
(NumPy's random generators, polynomials, typed containers, jitclass, cffi, ...) and installs
them, which a compiler needs and a kernel that is already compiled does not. That refresh
was 0.64-0.68 s in every process that loads a kernel (measured 2026-12-17). Our kernels
therefore load with what a loaded kernel needs: the NRT runtime initialised, and the modules
their compiled code refers to, which the cache's unpickling imports by itself
(:data:`CACHED_CODE_MODULES` lists them for the supervisor's shared warm-up, which also
initialises the NRT once for the nodes it forks). A kernel that is not in the cache is
compiled as always, and numba's compiler refreshes the target then. Measured, alternating
with ``UWV_NUMBA_REFRESH=1`` (numba's own way): the supervisor's warm-up 1.12-1.25 -> 0.95-1.01
s; a composed 0.3 s run 3.12 -> 2.92 s (medians of 10 pairs, faster in 9);
``uwv-batch nominal anlpd`` 2.88 -> 2.52 s (6 pairs). The same bits
(``test/test_kernel_cache.py``).
"""

import functools
import importlib
import os
import sys

from ._kernel_cache import configure

configure()
if 'numba' in sys.modules:  # imported before us: make it read the folder chosen above
    from numba.core.config import reload_config

    reload_config()

from numba import njit  # noqa: E402 (after the cache folder is chosen)

__all__ = ['CACHED_CODE_MODULES', 'import_cached_code_modules', 'jit', 'jit_inline']

#: ``UWV_NUMBA_REFRESH=1``: load the cached kernels numba's own way, its whole registry first
REFRESH = os.environ.get('UWV_NUMBA_REFRESH', '0') == '1'
#: numba's modules that loading our cached kernels imports (the environments and types of the
#: implementations compiled into them: array methods, linear algebra, ufuncs, math, hashing,
#: sorting); test/test_kernel_cache.py checks that loading every kernel imports no other
CACHED_CODE_MODULES = (
    'numba.core.unsafe.bytes', 'numba.cpython.charseq', 'numba.cpython.hashing', 'numba.cpython.mathimpl',
    'numba.cpython.randomimpl', 'numba.cpython.slicing', 'numba.cpython.unicode', 'numba.cpython.unicode_support',
    'numba.cpython.unsafe.numbers', 'numba.misc.mergesort', 'numba.misc.quicksort', 'numba.np.arraymath',
    'numba.np.arrayobj', 'numba.np.linalg', 'numba.np.math', 'numba.np.math.cmathimpl', 'numba.np.math.mathimpl',
    'numba.np.math.numbers', 'numba.np.npdatetime', 'numba.np.npyfuncs', 'numba.np.npyimpl',
)


def import_cached_code_modules() -> None:
    """Import what loading our cached kernels needs (the supervisor's shared warm-up, before it
    forks the nodes); with ``UWV_NUMBA_REFRESH=1``, numba's whole registry instead."""
    from numba.core.registry import cpu_target

    if REFRESH:
        cpu_target.target_context.refresh()
        cpu_target.typing_context.refresh()
        return
    from numba.core.runtime import rtsys

    for name in CACHED_CODE_MODULES:
        importlib.import_module(name)
    rtsys.initialize(cpu_target.target_context)  # NRT, compiled once here for every child


def _load_without_refresh(cache, sig, target_context):
    """numba's ``Cache.load_overload`` less its ``target_context.refresh()``: a kernel
    rebuilt from the cache needs the NRT runtime, not the compiler's registries."""
    from numba.core.runtime import rtsys

    rtsys.initialize(target_context)
    with cache._guard_against_spurious_io_errors():
        return cache._load_overload(sig, target_context)


def _lazy(dispatcher):
    cache = getattr(dispatcher, '_cache', None)
    if not REFRESH and hasattr(cache, '_load_overload') and hasattr(cache, '_guard_against_spurious_io_errors'):
        cache.load_overload = functools.partial(_load_without_refresh, cache)
    return dispatcher


def jit(func):
    """Compile ``func`` with numba (nopython, cached on disk)."""
    return _lazy(njit(cache=True, nogil=True)(func))


def jit_inline(func):
    """Like :func:`jit`, and inlined into compiled callers (for small hot helpers)."""
    return _lazy(njit(cache=True, nogil=True, inline='always')(func))
