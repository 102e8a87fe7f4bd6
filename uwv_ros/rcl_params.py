"""A params file read by ROS 2's own parser (rcl_yaml_param_parser), before any node starts.

The supervisors read the params files with PyYAML (``uwv_dynamics.paramfile``), and every
node gets them again as ``--params-file``, which rcl parses with its own C parser at
``rclpy.init``. The two do not accept the same files: rcl refuses a list whose entries are of
different types (``mount_rpy: [3.141592653589793, 0, 0]``, an integer among doubles), which
PyYAML reads as numbers. Left to rcl, every node of the run ended at its start with rcl's
traceback (``RCLError: failed to initialize rcl: Couldn't parse params file ...``), the
recorder first. So :func:`problem` runs rcl's parser itself on the file (through ctypes: no
rclpy context, a few ms for the ten files) and says what it refuses in one line, with the
parameter at that line.
"""

from __future__ import annotations

import ctypes
import re
import sys
from functools import cache
from pathlib import Path

__all__ = ['problem']


class _Allocator(ctypes.Structure):  # rcutils_allocator_t
    _fields_ = [('allocate', ctypes.c_void_p), ('deallocate', ctypes.c_void_p), ('reallocate', ctypes.c_void_p),
                ('zero_allocate', ctypes.c_void_p), ('state', ctypes.c_void_p)]


class _ErrorString(ctypes.Structure):  # rcutils_error_string_t
    _fields_ = [('str', ctypes.c_char * 1024)]


def _library(name: str) -> ctypes.CDLL:
    """The venv's copy (the ROS 2 wheels put their libraries in <prefix>/lib), else the loader's."""
    local = Path(sys.prefix) / 'lib' / name
    return ctypes.CDLL(str(local) if local.exists() else name)


@cache
def _parser():
    utils, yaml_parser = _library('librcutils.so'), _library('librcl_yaml_param_parser.so')
    utils.rcutils_get_default_allocator.restype = _Allocator
    utils.rcutils_get_error_string.restype = _ErrorString
    yaml_parser.rcl_yaml_node_struct_init.restype = ctypes.c_void_p
    yaml_parser.rcl_yaml_node_struct_init.argtypes = [_Allocator]
    yaml_parser.rcl_parse_yaml_file.restype = ctypes.c_bool
    yaml_parser.rcl_parse_yaml_file.argtypes = [ctypes.c_char_p, ctypes.c_void_p]
    yaml_parser.rcl_yaml_node_struct_fini.argtypes = [ctypes.c_void_p]
    return utils, yaml_parser


def rcl_error(path: str | Path) -> str | None:
    """rcl's own error for a params file, or None when rcl reads it."""
    utils, parser = _parser()
    params = parser.rcl_yaml_node_struct_init(utils.rcutils_get_default_allocator())
    if not params:
        raise MemoryError('rcl_yaml_node_struct_init')
    try:
        if parser.rcl_parse_yaml_file(str(path).encode(), params):
            return None
        return utils.rcutils_get_error_string().str.decode(errors='replace')
    finally:
        utils.rcutils_reset_error()
        parser.rcl_yaml_node_struct_fini(params)


def _key_at(text: str, line: int) -> str | None:
    """The dotted parameter name (under ros__parameters) whose value is on ``line`` (1-based)."""
    import yaml

    from uwv_dynamics.paramfile import _LOADER

    try:
        root = yaml.compose(text, Loader=_LOADER)
    except yaml.YAMLError:
        return None

    def walk(node, path):
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if v.start_mark.line <= line - 1 <= v.end_mark.line:
                    found = walk(v, [*path, str(k.value)])
                    if found is not None:
                        return found
            return None
        return path

    found = walk(root, []) if root is not None else None
    if not found or len(found) < 3 or found[1] != 'ros__parameters':
        return None
    return '.'.join(found[2:])


def problem(path: str | Path) -> str | None:
    """Why ROS 2 cannot read a params file, in one line naming the parameter, or None (also
    when rcl's parser library cannot be loaded here: the nodes' own start then says it)."""
    try:
        error = rcl_error(path)
    except (OSError, AttributeError):  # no such library, or one without these functions
        return None
    if error is None:
        return None
    error = re.sub(r', at /\S+:\d+', '', error).strip()  # rcl's source locations
    at = re.search(r'line_num (\d+)', error)
    key = None
    if at:
        try:
            key = _key_at(Path(path).read_text(), int(at.group(1)))
        except OSError:
            key = None
    hint = ''
    if 'Sequence should be of same type' in error:
        hint = ': every entry of a list must be of one type (write 0.0, not 0, among numbers with a point)'
    return f'{f"{key}: " if key else ""}ROS 2 cannot read this params file ({error}){hint}'
