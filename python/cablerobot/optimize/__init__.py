"""The optimiser application (``cablerobot optimize``; docs/optimize.md).

- :mod:`cablerobot.optimize.search`: middle-platform path and design searches (CMA-ES),
  their specs, settings and results;
- :mod:`cablerobot.optimize.reports`: the reports and figures of the searches;
- :mod:`cablerobot.optimize.tuning`: the reports of the controller tuning
  (``cablerobot optimize controller``).

``cablerobot.optimize.X`` for a name X of :mod:`cablerobot.optimize.search` (the module this
package replaces) is a deprecated alias for one release (CHANGELOG.md).
"""

import importlib
import warnings
from typing import Any


def __getattr__(name: str) -> Any:
    search = importlib.import_module("cablerobot.optimize.search")
    if name.startswith("__") or not hasattr(search, name):
        raise AttributeError(f"module 'cablerobot.optimize' has no attribute {name!r}")
    warnings.warn(
        f"cablerobot.optimize.{name} is deprecated, use cablerobot.optimize.search.{name} "
        "(CHANGELOG.md)",
        DeprecationWarning,
        stacklevel=2,
    )
    return getattr(search, name)
