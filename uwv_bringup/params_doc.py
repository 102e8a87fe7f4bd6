"""``python -m uwv_bringup.params_doc > docs/parameters.md``: the reference of every parameter
the params files may hold.

Generated from the schema the nodes declare their parameters from (``uwv_ros.params``, with
the simulator's ``realism`` group and every built-in law's and the AGSTA-ESO's gains), with the
value each shipped file gives. ``test/test_docs.py`` checks that docs/parameters.md is the
output of this module, so the reference cannot fall behind the code.
"""

from __future__ import annotations

import sys

TYPES = {'DOUBLE': 'double', 'DOUBLE_ARRAY': 'double[]', 'STRING': 'string', 'STRING_ARRAY': 'string[]',
         'INTEGER': 'integer', 'BOOL': 'bool'}
FILES = ('vehicle.yaml', 'sensors.yaml', 'realism.yaml', 'gains.yaml', 'nominal.yaml', 'parametric.yaml',
         'load_drop.yaml', 'esc.yaml')
WIDTH = 60  # longer values are cut (the file has them whole)


def _value(v) -> str:
    text = str(v).replace('|', '/')
    return text if len(text) <= WIDTH else text[:WIDTH - 1] + '…'


def markdown() -> str:
    from uwv_dynamics.paramfile import flatten, load_params_file
    from uwv_ros.params import full_schema
    from uwv_sim.realism import realism_entries
    from uwv_sim.scenarios import PARAMS_DIR

    schema = full_schema(extra=realism_entries())
    shipped = {name: flatten(load_params_file(PARAMS_DIR / name)) for name in FILES}
    lines = ['# Parameters of the params files', '',
             'Every key a `params/*.yaml` file (or a `--params FILE`) may set, with its type, its description',
             '(what `ros2 param describe` shows on a node) and the value each shipped file gives. Generated',
             'by `python -m uwv_bringup.params_doc` from the schema the nodes declare their parameters from;',
             '`test/test_docs.py` checks that this page is current. A plugin controller\'s or observer\'s gains',
             '(`controller.<NAME>.*`, `observer.<NAME>.*`) come from its own `Gains` dataclass. The nodes\'',
             'own parameters (`mode`, `start`, `prior`, `sensor_qos`, `writer_depth`, `controller`,',
             '`observer`, ...) are in the README and docs/vehicle.md.', '']
    groups: dict[str, list[str]] = {}
    for key in schema:
        groups.setdefault(key.split('.')[0], []).append(key)
    for group, keys in groups.items():
        lines += [f'## `{group}`', '', '| key | type | description | shipped value |', '|---|---|---|---|']
        for key in keys:
            ptype, description = schema[key]
            found = [(f, shipped[f][key]) for f in FILES if key in shipped[f]]
            if not found:
                value = '(not set in the shipped files)'
            elif len({str(v) for _, v in found}) == 1:
                value = f'`{_value(found[0][1])}` ({", ".join(f for f, _ in found)})'
            else:
                value = '; '.join(f'`{_value(v)}` ({f})' for f, v in found)
            lines.append(f'| `{key}` | {TYPES.get(ptype.name, ptype.name)} | {description.replace("|", "/")} '
                         f'| {value} |')
        lines.append('')
    return '\n'.join(lines)


def main() -> int:
    sys.stdout.write(markdown())
    return 0


if __name__ == '__main__':
    sys.exit(main())
