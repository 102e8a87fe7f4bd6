"""The numba cache folder follows every source a compiled kernel depends on, and nothing else.

numba keys a cached kernel on its own file only; ``uwv_dynamics._kernel_cache`` names the cache
folder after a hash of the kernel files. That is sound only if a kernel sees nothing but names
from kernel files, which the first tests check for every kernel of the project.
"""

from __future__ import annotations

import ast
import importlib
import os
import shutil
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest
from numba.core.dispatcher import Dispatcher

from uwv_dynamics import _kernel_cache as kc

ROOT = Path(__file__).resolve().parents[1]
KERNEL_FILES = {p.resolve() for p in kc.kernel_files(ROOT)}
# compiled code may reach these modules (numba supports them; their code is not ours)
OUTSIDE_OK = ('numpy', 'math', 'cmath', 'numba')


def _module_name(path: Path, root: Path = ROOT) -> str:
    return '.'.join(path.relative_to(root).with_suffix('').parts)


def _all_core_modules() -> list[str]:
    """Every module of the uwv_* packages that imports without ROS (nodes need rclpy)."""
    names = []
    for pkg in sorted(ROOT.glob('uwv_*')):
        if not (pkg / '__init__.py').is_file():
            continue
        for path in sorted(pkg.rglob('*.py')):
            if '__pycache__' in path.parts or 'nodes' in path.parts or path.name == '__main__.py':
                continue
            names.append(_module_name(path).removesuffix('.__init__'))
    return names


def _imported_from(path: Path, root: Path) -> dict[str, str]:
    """name -> the absolute module it is imported from, for a module's top-level imports."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    package = _module_name(path, root).rsplit('.', 1)[0]
    out: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            mod = node.module or ''
            if node.level:
                base = package.split('.')[: len(package.split('.')) - node.level + 1]
                mod = '.'.join([*base, mod] if mod else base)
            for alias in node.names:
                out[alias.asname or alias.name] = mod
        elif isinstance(node, ast.Import):
            for alias in node.names:
                out[alias.asname or alias.name.split('.')[0]] = alias.name
    return out


def _names(code: types.CodeType) -> set[str]:
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _names(const)
    return names


def _is_kernel_module(modname: str, kernel_files: set[Path]) -> bool:
    spec = importlib.util.find_spec(modname)
    return spec is not None and spec.origin is not None and Path(spec.origin).resolve() in kernel_files


def _kernels() -> list[Dispatcher]:
    found = {}
    for path in sorted(KERNEL_FILES):
        mod = importlib.import_module(_module_name(path))
        for obj in vars(mod).values():
            if isinstance(obj, Dispatcher):
                found[id(obj)] = obj
    return list(found.values())


def _problems(kernel: Dispatcher, root: Path = ROOT, kernel_files: set[Path] = KERNEL_FILES) -> list[str]:
    """What a kernel sees from outside the kernel files (empty when nothing)."""
    func = kernel.py_func
    src = Path(func.__code__.co_filename).resolve()
    where = f'{src.relative_to(root)}:{func.__name__}'
    imported = _imported_from(src, root)
    out = []
    if src not in kernel_files:
        out.append(f'{where}: compiled in a file that does not import uwv_dynamics._jit')
    for name in sorted(_names(func.__code__)):
        if name not in func.__globals__:
            continue  # an attribute or a builtin
        obj = func.__globals__[name]
        if isinstance(obj, types.ModuleType):
            if not (obj.__name__.split('.')[0] in OUTSIDE_OK or _is_kernel_module(obj.__name__, kernel_files)):
                out.append(f'{where}: uses module {obj.__name__}, not a kernel file')
        elif isinstance(obj, Dispatcher):
            if Path(obj.py_func.__code__.co_filename).resolve() not in kernel_files:
                out.append(f'{where}: calls {name}, compiled outside the kernel files')
        elif isinstance(obj, type) and issubclass(obj, BaseException):
            continue  # raised by reference: numba pickles the class by its name, not its code
        elif name in imported:
            mod = imported[name]
            if not (mod.split('.')[0] in OUTSIDE_OK or _is_kernel_module(mod, kernel_files)):
                out.append(f'{where}: uses {name} from {mod}, not a kernel file')
    for cell in func.__closure__ or ():
        obj = cell.cell_contents
        if isinstance(obj, Dispatcher) and Path(obj.py_func.__code__.co_filename).resolve() not in kernel_files:
            out.append(f'{where}: closes over {obj.py_func.__name__}, compiled outside the kernel files')
        elif isinstance(obj, types.FunctionType):
            out.append(f'{where}: closes over the plain function {obj.__name__}')
    return out


def test_the_kernel_files_are_the_core_files_that_compile():
    names = {p.relative_to(ROOT).as_posix() for p in KERNEL_FILES}
    # the files known to hold kernels today (a new one is found by its import of _jit)
    assert {'uwv_dynamics/_jit.py', 'uwv_dynamics/small.py', 'uwv_dynamics/model.py',
            'uwv_control/laws.py', 'uwv_observer/agsta_eso.py', 'uwv_sim/plant.py',
            'uwv_thrusters/allocation.py'} <= names
    assert 'uwv_sim/scenarios.py' not in names and 'uwv_sim/runner.py' not in names
    # every compiled function of every core module was compiled in a kernel file
    outside = []
    for modname in _all_core_modules():
        mod = importlib.import_module(modname)
        for attr, obj in vars(mod).items():
            if isinstance(obj, Dispatcher) and Path(obj.py_func.__code__.co_filename).resolve() not in KERNEL_FILES:
                outside.append(f'{modname}.{attr}')
    assert not outside, outside


def test_every_kernel_sees_only_names_from_kernel_files():
    kernels = _kernels()
    assert len(kernels) >= 40  # the core's kernels, helpers included
    problems = [p for k in kernels for p in _problems(k)]
    assert not problems, '\n'.join(problems)


def test_the_check_finds_a_kernel_that_reads_a_constant_of_another_file(tmp_path):
    # the check above can fail: a kernel file that takes a constant from a non-kernel file
    pkg = tmp_path / 'uwv_probe'
    pkg.mkdir()
    (pkg / '__init__.py').write_text('')
    (pkg / 'consts.py').write_text('GAIN = 2.0\n')
    (pkg / 'kern.py').write_text(
        'from uwv_dynamics._jit import jit\nfrom .consts import GAIN\n\n\n'
        '@jit\ndef scaled(x):\n    return GAIN * x\n')
    sys.path.insert(0, str(tmp_path))
    try:
        files = {p.resolve() for p in kc.kernel_files(tmp_path)}
        assert files == {(pkg / 'kern.py').resolve()}
        kern = importlib.import_module('uwv_probe.kern')
        assert _problems(kern.scaled, tmp_path, files) == [
            'uwv_probe/kern.py:scaled: uses GAIN from uwv_probe.consts, not a kernel file']
    finally:
        sys.path.remove(str(tmp_path))
        for name in [m for m in sys.modules if m.split('.')[0] == 'uwv_probe']:
            del sys.modules[name]


def _copy_packages(dst: Path) -> None:
    for pkg in ROOT.glob('uwv_*'):
        if (pkg / '__init__.py').is_file():
            shutil.copytree(pkg, dst / pkg.name, ignore=shutil.ignore_patterns('__pycache__'))


def test_the_hash_changes_with_a_kernel_file_only(tmp_path):
    _copy_packages(tmp_path)
    h0 = kc.source_hash(tmp_path)
    assert h0 == kc.source_hash(ROOT) and len(h0) == 12
    for edited in ('uwv_sim/scenarios.py', 'uwv_sim/runner.py', 'uwv_control/controllers.py',
                   'uwv_bringup/launch.py'):
        with open(tmp_path / edited, 'a') as fh:
            fh.write('\n# an edit outside the kernels\n')
        assert kc.source_hash(tmp_path) == h0, edited
    with open(tmp_path / 'uwv_dynamics/small.py', 'a') as fh:
        fh.write('\n# an edit of a helper that kernels of other files call\n')
    h1 = kc.source_hash(tmp_path)
    assert h1 != h0
    # a new file that compiles kernels counts from the moment it exists
    (tmp_path / 'uwv_control/extra.py').write_text('from uwv_dynamics._jit import jit\n')
    assert kc.source_hash(tmp_path) not in (h0, h1)


def _cache_dir_in_child(env: dict[str, str]) -> str:
    code = 'import uwv_dynamics._jit, numba, os; print(numba.config.CACHE_DIR); print(os.environ["NUMBA_CACHE_DIR"])'
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    first, second = out.stdout.splitlines()  # (paths may have spaces)
    assert first == second  # numba uses the folder that the environment names
    return first


def test_python_alone_uses_the_hashed_folder_and_children_keep_it(tmp_path):
    # no script involved: what `source .venv/bin/activate; uwv-batch ...` or `import uwv_sim` gets
    env = {k: v for k, v in os.environ.items() if k not in ('NUMBA_CACHE_DIR', 'UWV_NUMBA_CACHE_ROOT')}
    env['NUMBA_CACHE_DIR'] = str(tmp_path / 'mine')  # a user's own setting is the root
    folder = _cache_dir_in_child(env)
    assert folder == str(tmp_path / 'mine' / kc.source_hash(ROOT))
    # a child process of that one (it inherits both variables) uses the same folder, not a
    # hash below the hash
    env['UWV_NUMBA_CACHE_ROOT'] = str(tmp_path / 'mine')
    env['NUMBA_CACHE_DIR'] = folder
    assert _cache_dir_in_child(env) == folder
    # with nothing set, inside the venv: <venv>/numba-cache/<hash>
    del env['UWV_NUMBA_CACHE_ROOT'], env['NUMBA_CACHE_DIR']
    if sys.prefix != sys.base_prefix:
        assert _cache_dir_in_child(env) == str(Path(sys.prefix) / 'numba-cache' / kc.source_hash(ROOT))


def test_old_folders_are_removed_when_a_new_one_is_made(tmp_path, capsys):
    root = tmp_path / 'root'
    old, recent, other = root / ('a' * 12), root / ('b' * 12), root / 'not-a-hash'
    for d in (old, recent, other):
        d.mkdir(parents=True)
    day_ago = time.time() - kc.PRUNE_AFTER_S - 60
    os.utime(old, (day_ago, day_ago))
    os.utime(other, (day_ago, day_ago))
    env = {'UWV_NUMBA_CACHE_ROOT': str(root)}
    folder = kc.configure(env, base=ROOT)
    assert folder.is_dir() and env['NUMBA_CACHE_DIR'] == str(folder)
    # a new folder means a compile on first use: said once, not again
    assert f'numba compiles them on first use into {folder}' in capsys.readouterr().err
    assert kc.configure(env, base=ROOT) == folder and capsys.readouterr().err == ''
    assert not old.exists()  # unused for over a day
    assert recent.exists()  # perhaps another checkout's, in use
    assert other.exists()  # not ours to remove


def test_an_unwritable_root_is_named_and_an_unwritable_default_falls_back(tmp_path, monkeypatch):
    blocker = tmp_path / 'file'
    blocker.write_text('')
    with pytest.raises(OSError, match='UWV_NUMBA_CACHE_ROOT'):
        kc.configure({'UWV_NUMBA_CACHE_ROOT': str(blocker / 'below')}, base=ROOT)
    # nothing chosen and the default place read-only (here: below a file): the user's own
    # folder under the temporary folder
    import tempfile

    monkeypatch.setattr(sys, 'prefix', str(blocker / 'venv'))
    monkeypatch.setattr(sys, 'base_prefix', '/elsewhere')
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path / 'tmp'))
    env = {}
    folder = kc.configure(env, base=ROOT, announce=False)
    assert folder == tmp_path / 'tmp' / f'uwv-numba-cache-{os.getuid()}' / kc.source_hash(ROOT)
    assert folder.is_dir() and env['NUMBA_CACHE_DIR'] == str(folder)


# Loading a cached kernel without numba's whole registry (uwv_dynamics._jit): a child process
# imports what the supervisor's warm-up imports, loads every kernel of the warm-up from the
# cache, runs a short case, and reports what it imported and the bits of the result.
_LOAD_CHILD = r'''
import hashlib, json, sys
import numpy as np
import uwv_dynamics._jit as J
J.import_cached_code_modules()
import uwv_control.registry, uwv_dynamics.model, uwv_sim.runner, uwv_sim.scenarios, uwv_thrusters.allocation
from uwv_sim.warmup import warm_up
before = {m for m in sys.modules if m.startswith('numba')}
warm_up()
loaded = {m for m in sys.modules if m.startswith('numba')} - before
registry_after_load = 'numba.np.random.generator_methods' in sys.modules
from numba.core.dispatcher import Dispatcher
kernels = {id(v): v for name, mod in list(sys.modules.items()) if name.startswith('uwv_')
           for v in vars(mod).values() if isinstance(v, Dispatcher)}
misses = sum(sum(k._cache_misses.values()) for k in kernels.values())
hits = sum(sum(k._cache_hits.values()) for k in kernels.values())
from uwv_sim import run
r = run('parametric', 'abs', seed=2, duration=3.0)
bits = hashlib.sha256(np.ascontiguousarray(r.x_true).tobytes() + np.ascontiguousarray(r.f_cmd).tobytes()).hexdigest()
# a kernel that is not in the cache still compiles, and the loaded ones still run beside it
sys.path.insert(0, sys.argv[1])
import fresh_kernel
x = fresh_kernel.solve(np.array([[4.0, 1.0], [1.0, 3.0]]), np.array([1.0, 2.0]))
print(json.dumps({'new_numba_modules': sorted(loaded), 'bits': bits, 'solve': x.tolist(),
                  'registry_after_load': registry_after_load, 'misses': misses, 'hits': hits,
                  'registry_after_compile': 'numba.np.random.generator_methods' in sys.modules}))
'''
_FRESH_KERNEL = '''
import numpy as np
from uwv_dynamics._jit import jit


@jit
def solve(A, b):
    return np.linalg.solve(A, b)
'''


def _load_in_child(tmp_path: Path, refresh: bool) -> dict:
    import json

    folder = tmp_path / ('refresh' if refresh else 'lazy')
    folder.mkdir()
    (folder / 'fresh_kernel.py').write_text(_FRESH_KERNEL)
    env = dict(os.environ, UWV_NUMBA_REFRESH='1' if refresh else '0')
    out = subprocess.run([sys.executable, '-c', _LOAD_CHILD, str(folder)], env=env, capture_output=True,
                         text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.background  # two child processes that only compute (no ROS, no clock)
def test_cached_kernels_load_without_numbas_registry_and_give_the_same_bits(tmp_path):
    """Our kernels load from the cache with only the modules their compiled code needs
    (uwv_dynamics._jit.CACHED_CODE_MODULES, imported by the supervisor's warm-up): loading every
    kernel of the warm-up then imports no other numba module, and numba's registry (its random
    generators' implementations, 73 ms of import alone) is never loaded. The results are the same
    bits as when numba refreshes its target first (UWV_NUMBA_REFRESH=1, which does load the
    registry), and a kernel missing from the cache still compiles (its compile loads the
    registry then) and gives the right answer."""
    lazy = _load_in_child(tmp_path, refresh=False)
    full = _load_in_child(tmp_path, refresh=True)
    assert lazy['new_numba_modules'] == [], lazy['new_numba_modules']  # the list is complete
    # the warm-up's kernels came from the cache (a miss would compile, and refresh)
    assert lazy['misses'] == 0 and full['misses'] == 0 and lazy['hits'] == full['hits'] > 0, lazy
    assert not lazy['registry_after_load']  # loaded without the registry ...
    assert full['registry_after_load']  # ... which numba's own way loads first ...
    assert lazy['bits'] == full['bits']  # ... with the same numbers
    assert lazy['registry_after_compile']  # a compile still loads it
    assert lazy['solve'] == pytest.approx([1.0 / 11.0, 7.0 / 11.0], abs=1e-12)
    assert full['solve'] == lazy['solve']
