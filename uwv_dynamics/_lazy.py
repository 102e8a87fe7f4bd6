"""Names of a package imported on first use (PEP 562), so that importing a light submodule
(errors, validation, a params reader, the controller registry) does not load the numpy
kernels and numba it does not need."""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(package: str, exports: dict[str, str]) -> tuple[Callable[[str], object], list[str]]:
    """(``__getattr__``, ``__all__``) for a package whose ``exports`` map name -> submodule."""
    namespace = importlib.import_module(package).__dict__

    def __getattr__(name: str):  # noqa: N807 - the module hook's own name
        module = exports.get(name)
        if module is None:
            raise AttributeError(f'module {package!r} has no attribute {name!r}')
        value = getattr(importlib.import_module(f'.{module}', package), name)
        namespace[name] = value
        return value

    return __getattr__, list(exports)
