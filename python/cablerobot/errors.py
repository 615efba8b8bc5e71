"""Exception classes of cablerobot (registered by the C++ core ``cablerobot._core``).

- :class:`RobotFileError` (subclass of ValueError): a robot file that cannot be used; the
  message names the file, the line, the field, what was expected and what came.
- :class:`CareError` (subclass of RuntimeError): a CARE solve found no stabilising solution
  (Hamiltonian eigenvalues on or near the imaginary axis, (A, B) not stabilisable) or LAPACK
  failed; see :func:`cablerobot.solve_care`.
"""

from __future__ import annotations

from cablerobot._core import CareError, RobotFileError

__all__ = ["CareError", "RobotFileError"]
