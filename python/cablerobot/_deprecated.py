"""The deprecated aliases of moved modules (CHANGELOG.md): a module at an old path that warns
when imported and looks every name up in the module that replaced it."""

from __future__ import annotations

import importlib
import warnings
from typing import Any, Callable, List, Tuple


def alias(old: str, new: str) -> Tuple[Callable[[str], Any], Callable[[], List[str]]]:
    """Warns that module `old` is deprecated (DeprecationWarning, pointing at the import of
    it) and returns the ``__getattr__`` and ``__dir__`` of a module that forwards to `new`."""
    target = importlib.import_module(new)
    warnings.warn(f"{old} is deprecated, use {new} (CHANGELOG.md)", DeprecationWarning, 3)

    def __getattr__(name: str) -> Any:
        return getattr(target, name)

    def __dir__() -> List[str]:
        return dir(target)

    return __getattr__, __dir__
