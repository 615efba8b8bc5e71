"""Exception classes of cablerobot (registered by the C++ core ``cablerobot._core``).

- :class:`RobotFileError` (subclass of ValueError): a robot file that cannot be used; the
  message names the file, the line, the field, what was expected and what came.
- :class:`PulleyPoseError` (subclass of RuntimeError): a pose where a cable's pulley has no
  solution (the next waypoint on the pulley's swivel axis or inside its circle); the message
  names the function, the cable, its pulley and the pose (docs/pulleys.md).
- :class:`CatenaryError` (subclass of RuntimeError): a cable with weight whose catenary has no
  solution at a pose (vertical, or too slack for its tension) or whose statics' fixed point
  does not converge (docs/sag.md).
- :class:`CareError` (subclass of RuntimeError): a CARE solve found no stabilising solution
  (Hamiltonian eigenvalues on or near the imaginary axis, (A, B) not stabilisable) or LAPACK
  failed; see :func:`cablerobot.solve_care`.
- :class:`SimulationError` (subclass of RuntimeError): a closed-loop run that cannot go on
  (CVODE failure, with what failed and at what time; no stabilising gain; a sampled loop
  unstable at its control rate, with the spectral radius), or a model evaluation that fails
  during the run (a pose too near gimbal lock, a state that overflowed).
- :class:`OutputError` (subclass of OSError): an output file that cannot be written (see
  docs/bad-input.md).
- :class:`ControlError` (subclass of SimulationError): a controller found no stabilising gain
  at the state it was asked about (the C++ control layer's own error).
- :class:`CalibrationError` (subclass of RuntimeError): a calibration whose parameters the
  data cannot identify (the message names the combinations), or whose solver does not
  converge (docs/calibration.md). Python only: calibration is done in Python.
"""

from __future__ import annotations

from cablerobot._core import (
    CareError,
    CatenaryError,
    ControlError,
    OutputError,
    PulleyPoseError,
    RobotFileError,
    SimulationError,
)

__all__ = [
    "CalibrationError",
    "CareError",
    "CatenaryError",
    "ControlError",
    "OutputError",
    "PulleyPoseError",
    "RobotFileError",
    "SimulationError",
]


class CalibrationError(RuntimeError):
    """A calibration that cannot be done: unidentifiable parameters (named) or no
    convergence (docs/calibration.md)."""
