"""Elastic cables: the stiffness matrix at a pose and the natural modes (docs/elastic.md).

A cable with axial stiffness ``EA`` [N] (``ea`` in the robot file; a cable without it is
rigid) carries ``T = EA (l - l0) / l0``. At a pose X with tensions T its stiffness is
``k = EA / l0 = (EA + T) / l`` [N/m], and the robot's stiffness matrix is::

    K = L^T diag(k) L  +  sum_k T_k d2 l_k / dX2  +  dD/dX
        (elastic)         (geometric)               (gravity)

the Hessian of the potential energy, computed in C++ (``cablerobot._core.stiffness_matrices``).
The modes solve ``K v = omega^2 M v`` with the bodies' mass matrix over the free coordinates,
the motors locked (position-controlled winches) or free (constant torque; the motor angles
are coordinates with the rotor inertias).

Examples
--------
>>> import cablerobot
>>> from cablerobot import elastic
>>> robot = cablerobot.load_robot("dual_stage")
>>> modes = elastic.modes(robot, robot.home, ea=30e3)
>>> bool(modes.frequencies[0] > 0)
True
"""

from __future__ import annotations

from typing import Optional, Union

import numpy as np
import numpy.typing as npt

from cablerobot import _core
from cablerobot._inputs import real_array, real_number
from cablerobot.model import Robot

__all__ = ["axial_stiffness", "axial_damping", "stiffness", "modes"]

EA = Union[None, float, npt.ArrayLike]


def axial_stiffness(robot: Robot, ea: EA = None) -> np.ndarray:
    """Per-cable EA [N]: the robot file's ``ea``, ``inf`` for a rigid cable.

    Parameters
    ----------
    robot : Robot
    ea : float or array_like of shape (m,), optional
        A number gives every cable without its own ``ea`` that EA; an array replaces all.

    Raises
    ------
    ValueError
        For an array of the wrong shape or a value that is not a positive finite number.
    """
    values = np.array(_core.cable_axial_stiffness(robot.core), dtype=float)
    if ea is None:
        return values
    if np.ndim(ea) == 0:
        number = real_number("axial_stiffness", "ea", ea)
        if not (np.isfinite(number) and number > 0):
            raise ValueError(
                f"axial_stiffness fails: ea must be a positive finite EA [N], got {number}"
            )
        values[~np.isfinite(values)] = number
        return values
    array = real_array("axial_stiffness", "ea", ea, f"{robot.num_cables} numbers")
    if array.shape != (robot.num_cables,):
        raise ValueError(
            f"axial_stiffness fails: ea has shape {array.shape}, expected ({robot.num_cables},)"
        )
    return array


def axial_damping(robot: Robot) -> np.ndarray:
    """Per-cable Kelvin-Voigt damping CA [N s] (``ca``; 0 when absent or rigid)."""
    return np.array(_core.cable_axial_damping(robot.core), dtype=float)


def _tensions(
    robot: Robot, X: np.ndarray, tensions: Optional[npt.ArrayLike], payload: float
) -> np.ndarray:
    if tensions is None:
        return robot.static_tensions(X, payload)
    return np.asarray(real_array("stiffness", "tensions", tensions, f"{robot.num_cables} numbers"))


def stiffness(
    robot: Robot,
    X: npt.ArrayLike,
    tensions: Optional[npt.ArrayLike] = None,
    *,
    payload: float = 0.0,
    ea: EA = None,
) -> "_core.StiffnessMatrices":
    """The stiffness matrix at X and its parts (``elastic``, ``geometric``, ``gravity``,
    ``total``; n x n) with the cables' ``k``, ``l0`` and ``l``.

    Parameters
    ----------
    robot : Robot
    X : array_like, shape (n,)
    tensions : array_like, shape (m,), optional
        The tensions [N]; default the static tensions at X (``Robot.static_tensions``).
    payload : float
        kg on the payload body (its weight enters the static tensions and the gravity term).
    ea : float or array_like, optional
        See :func:`axial_stiffness`; a rigid cable without one is an error.

    Raises
    ------
    ValueError
        For bad sizes, negative tensions, a rigid cable (the message names it).
    """
    Xv = np.asarray(X, dtype=float)
    T = _tensions(robot, Xv, tensions, payload)
    return _core.stiffness_matrices(robot.core, Xv, T, axial_stiffness(robot, ea), payload)


def modes(
    robot: Robot,
    X: npt.ArrayLike,
    tensions: Optional[npt.ArrayLike] = None,
    *,
    payload: float = 0.0,
    ea: EA = None,
    motors: str = "locked",
) -> "_core.NaturalModes":
    """Natural modes at X, lowest first: ``eigenvalues`` omega^2, ``frequencies`` [Hz]
    (negative for an unstable direction), ``shapes`` (columns, ``v^T M v = 1``).

    Parameters
    ----------
    robot, X, tensions, payload, ea
        As :func:`stiffness`.
    motors : {"locked", "free"}
        ``locked``: the motor angles are fixed (a stiff position loop); ``free``: constant
        torque, the motor angles are m more coordinates with the rotor inertias j.

    Raises
    ------
    ValueError
        As :func:`stiffness`, or for an unknown `motors`.
    """
    if motors not in ("locked", "free"):
        raise ValueError(f"modes fails: motors must be 'locked' or 'free', got {motors!r}")
    Xv = np.asarray(X, dtype=float)
    T = _tensions(robot, Xv, tensions, payload)
    return _core.natural_modes(
        robot.core,
        Xv,
        T,
        axial_stiffness(robot, ea),
        payload,
        _core.MotorCoupling.__members__[motors],
    )
