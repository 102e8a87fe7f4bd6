"""Where numba keeps the compiled kernels of the core: a folder named after their sources.

numba caches a compiled kernel on disk under a key made of the file that defines it (path,
size, modification time). A kernel that calls a helper of another file holds a compiled copy
of that helper, so after an edit of the helper numba goes on loading the stale copy: measured,
an edit of ``uwv_dynamics.small.mv`` that scales its result by 1.01 left a 5 s run's RMSE_z at
1.160 mm (0.00115995 m to the last digit), where the edited code gives 1.390 mm. The kernels
are therefore cached in ``<root>/<hash>``, where the hash covers every *kernel file*: a file of
the project's packages that imports ``uwv_dynamics._jit``. A kernel sees only names from kernel
files (``test/test_kernel_cache.py`` checks every kernel's globals), so an edit that can change
a compiled kernel changes the folder, and an edit anywhere else (a runner, a node, a command)
leaves the compiled kernels in place.

The root is ``UWV_NUMBA_CACHE_ROOT`` if set, else ``NUMBA_CACHE_DIR`` as the user set it, else
``<venv>/numba-cache`` when Python runs in a virtual environment, else
``~/.cache/uwv/numba-cache`` (and a folder of the user's under the system's temporary folder
when that default cannot be written). :func:`configure` exports both variables, so child processes
(nodes, Dask workers) use the same folder; a folder of another hash that has not been used for
a day is removed when a new one is made.

Standard library only: ``scripts/_env.sh`` runs this file as a script to learn the folder.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
import time
from collections.abc import MutableMapping
from pathlib import Path

__all__ = ['PRUNE_AFTER_S', 'cache_root', 'configure', 'kernel_files', 'source_hash']

#: the folder that holds the project's packages (the repository, or site-packages)
BASE = Path(__file__).resolve().parents[1]
#: a cache folder of another hash is removed once it has not been used for this long
PRUNE_AFTER_S = 24 * 3600.0
_HASH_LEN = 12
_HASH_DIR = re.compile(rf'[0-9a-f]{{{_HASH_LEN}}}')
_IMPORTS_JIT = re.compile(r'^\s*(from\s+(uwv_dynamics\.|\.)_jit\s+import|import\s+uwv_dynamics\._jit)',
                          re.MULTILINE)


def kernel_files(base: Path = BASE) -> list[Path]:
    """The files of the ``uwv_*`` packages under ``base`` that compile kernels, sorted.

    A kernel file imports ``uwv_dynamics._jit`` (the one place that configures numba);
    ``_jit.py`` itself counts, since its options are part of every kernel.
    """
    files = []
    for pkg in sorted(base.glob('uwv_*')):
        if not (pkg / '__init__.py').is_file():
            continue
        for path in sorted(pkg.rglob('*.py')):
            if '__pycache__' in path.parts:
                continue
            if path == pkg / '_jit.py' or _IMPORTS_JIT.search(path.read_text(encoding='utf-8')):
                files.append(path)
    return files


def source_hash(base: Path = BASE) -> str:
    """A hash of every kernel file's path (relative to ``base``) and bytes."""
    h = hashlib.sha1()
    for path in kernel_files(base):
        h.update(path.relative_to(base).as_posix().encode())
        h.update(b'\0')
        h.update(path.read_bytes())
        h.update(b'\0')
    return h.hexdigest()[:_HASH_LEN]


def cache_root(environ: MutableMapping[str, str] | None = None) -> Path:
    """The folder that holds one cache folder per hash (see the module's text)."""
    env = os.environ if environ is None else environ
    for name in ('UWV_NUMBA_CACHE_ROOT', 'NUMBA_CACHE_DIR'):
        if env.get(name):
            return Path(env[name])
    if sys.prefix != sys.base_prefix:
        return Path(sys.prefix) / 'numba-cache'
    return Path(env.get('XDG_CACHE_HOME') or Path.home() / '.cache') / 'uwv' / 'numba-cache'


def _prune(root: Path, keep: Path, now: float) -> None:
    import shutil

    for other in root.iterdir():
        if other == keep or not _HASH_DIR.fullmatch(other.name) or not other.is_dir():
            continue
        try:
            if now - other.stat().st_mtime > PRUNE_AFTER_S:
                shutil.rmtree(other, ignore_errors=True)
        except OSError:  # removed by another process meanwhile
            pass


def _use(root: Path, digest: str, announce: bool) -> Path:
    folder = root / digest
    now = time.time()
    new = not folder.is_dir()
    folder.mkdir(parents=True, exist_ok=True)
    os.utime(folder, (now, now))
    if new:
        _prune(root, folder, now)
        if announce:  # the compile itself comes on first use, and takes a while: say why
            print(f'uwv: the kernels\' sources are new here: numba compiles them on first use into {folder} '
                  '(about 40 s, once)', file=sys.stderr, flush=True)
    return folder


def configure(environ: MutableMapping[str, str] | None = None, base: Path = BASE, announce: bool = True) -> Path:
    """Choose the cache folder, create it, and export it (``NUMBA_CACHE_DIR``) and its root.

    Called by ``uwv_dynamics._jit`` before numba is imported, so every kernel of the process
    is cached there. Marks the folder as used (its modification time) and, when it is new,
    removes the folders of other hashes unused for :data:`PRUNE_AFTER_S` and (``announce``)
    says on stderr that a compile is coming.
    """
    env = os.environ if environ is None else environ
    chosen = bool(env.get('UWV_NUMBA_CACHE_ROOT') or env.get('NUMBA_CACHE_DIR'))
    root = cache_root(env)
    digest = source_hash(base)
    try:
        folder = _use(root, digest, announce)
    except OSError as exc:
        if chosen:
            raise OSError(f'uwv: cannot create the numba cache folder {root / digest} ({exc.strerror}); '
                          'set UWV_NUMBA_CACHE_ROOT to a writable folder') from exc
        # the default place is read-only (a system-wide install): a folder of this user's
        import tempfile

        root = Path(tempfile.gettempdir()) / f'uwv-numba-cache-{os.getuid()}'
        folder = _use(root, digest, announce)
    env['UWV_NUMBA_CACHE_ROOT'] = str(root)
    env['NUMBA_CACHE_DIR'] = str(folder)
    return folder


if __name__ == '__main__':
    # `python uwv_dynamics/_kernel_cache.py`: the shell lines that export the folder
    import shlex

    env = dict(os.environ)
    try:
        configure(env, announce=False)  # the script says it (and compiles at once)
    except OSError as exc:
        print(exc, file=sys.stderr)
        sys.exit(2)
    for name in ('UWV_NUMBA_CACHE_ROOT', 'NUMBA_CACHE_DIR'):
        print(f'export {name}={shlex.quote(env[name])}')
