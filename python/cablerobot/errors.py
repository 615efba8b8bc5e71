"""Exception classes of cablerobot (registered by the C++ core ``cablerobot._core``).

- :class:`RobotFileError` (subclass of ValueError): a robot file that cannot be used; the
  message names the file, the line, the field, what was expected and what came.
"""

from __future__ import annotations

from cablerobot._core import RobotFileError

__all__ = ["RobotFileError"]
