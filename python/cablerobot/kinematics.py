"""Forward kinematics: the pose of every body from measured cable lengths
(docs/forward-kinematics.md).

Levenberg-Marquardt on ``l(X) - l_measured`` with the analytic cable Jacobian, in C++, from a
guess and optionally from further random starts around it.

>>> import cablerobot
>>> from cablerobot.kinematics import forward_kinematics
>>> robot = cablerobot.load_robot("cogiro")
>>> X = robot.home.copy(); X[0] += 0.3
>>> fk = forward_kinematics(robot, robot.cable_lengths(X), guess=robot.home)
>>> bool(fk.converged), float(abs(fk.X[0] - 0.3)) < 1e-10
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from . import _core

__all__ = ["ForwardKinematics", "forward_kinematics"]


@dataclass(frozen=True)
class ForwardKinematics:
    """The coordinates found, ``max |l(X) - l_measured|`` [m], the 2-norm condition number
    of the cable Jacobian there (how much a length error moves the pose), the iterations of
    the start that gave X, which start (0 = the guess) and whether the residual met the
    tolerance."""

    X: np.ndarray
    residual: float
    condition: float
    iterations: int
    start: int
    converged: bool


def forward_kinematics(
    robot: Any,
    lengths: Any,
    guess: Optional[Any] = None,
    *,
    starts: int = 1,
    tolerance: float = 1e-12,
    max_iterations: int = 200,
    spread_position: float = 0.05,
    spread_angle: float = 0.3,
    seed: int = 1,
) -> ForwardKinematics:
    """Pose from cable lengths [m] (m), from ``guess`` (default: the robot's home)."""
    core = getattr(robot, "core", robot)
    m, n = int(core.num_cables), int(core.num_coordinates)
    l_arr = np.asarray(lengths, dtype=float)
    if l_arr.shape != (m,):
        raise ValueError(f"forward_kinematics: lengths must have shape ({m},), got {l_arr.shape}")
    g = np.asarray(core.home if guess is None else guess, dtype=float)
    if g.shape != (n,):
        raise ValueError(f"forward_kinematics: guess must have shape ({n},), got {g.shape}")
    r = _core.forward_kinematics(
        core,
        l_arr,
        g,
        int(max_iterations),
        float(tolerance),
        int(starts),
        float(spread_position),
        float(spread_angle),
        int(seed),
    )
    return ForwardKinematics(
        X=np.asarray(r["X"], dtype=float),
        residual=float(r["residual"]),
        condition=float(r["condition"]),
        iterations=int(r["iterations"]),
        start=int(r["start"]),
        converged=bool(r["converged"]),
    )
