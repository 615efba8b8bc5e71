"""Tension distribution within bounds (docs/tension-distribution.md).

With more cables than coordinates the tensions that produce a motion are not unique; the
C++ model picks one within the bounds ``T_min <= T <= T_max`` by the robot's method (robot
file ``[tensions] method``: ``"qp"`` by default, ``"closed_form"`` (Pott's improved closed
form) or ``"nearest"`` (the unbounded distribution closest to ``T_min + 1 N``)). These
functions expose it with a typed status: whether the tensions are within the bounds and, if
not, which cable breaks which bound.

>>> import cablerobot
>>> from cablerobot import tensions
>>> robot = cablerobot.load_robot("cogiro")
>>> d = tensions.static_distribution(robot, robot.home, payload=100.0)
>>> d.feasible
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Tuple

import numpy as np

from . import _core

__all__ = [
    "TensionDistribution",
    "InverseDynamics",
    "tension_bounds",
    "distribute_tensions",
    "static_distribution",
    "inverse_dynamics",
    "solve_distribution",
    "METHODS",
]

METHODS = ("qp", "closed_form", "nearest")


@dataclass(frozen=True)
class TensionDistribution:
    """Tensions [N] and whether they respect the bounds.

    ``cable``/``upper``/``bound``/``value`` name the violated bound when ``feasible`` is
    False (``value`` is the tension returned for that cable: the ``nearest`` distribution's,
    out of bounds); ``proven`` says that no distribution within the bounds exists (always for
    the QP and for m = n), not only that this method found none (the closed form).
    """

    tensions: np.ndarray
    feasible: bool
    method: str
    cable: Optional[int]
    upper: bool
    bound: float
    value: float
    proven: bool
    message: str


@dataclass(frozen=True)
class InverseDynamics:
    """Motor torques [N m] and the tension distribution that produces a motion."""

    torques: np.ndarray
    distribution: TensionDistribution


def _core_robot(robot: Any) -> Any:
    return getattr(robot, "core", robot)


def _method(method: Optional[str]) -> str:
    if method is None:
        return ""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    return method


def _distribution(T: Any, status: Any) -> TensionDistribution:
    return TensionDistribution(
        tensions=np.asarray(T, dtype=float),
        feasible=bool(status["feasible"]),
        method=str(status["method"]),
        cable=None if status["feasible"] else int(status["cable"]),
        upper=bool(status["upper"]),
        bound=float(status["bound"]),
        value=float(status["value"]),
        proven=bool(status["proven"]),
        message=str(status["message"]),
    )


def _vector(name: str, value: Any, size: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite")
    return array


def tension_bounds(robot: Any) -> Tuple[np.ndarray, np.ndarray]:
    """The bounds in force per cable, ``(T_min, T_max)`` [N] (cable, robot, motor default)."""
    lower, upper = _core.tension_bounds(_core_robot(robot))
    return np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)


def distribute_tensions(
    robot: Any, X: Any, wrench: Any, method: Optional[str] = None
) -> TensionDistribution:
    """Tensions with ``L(X)^T T = wrench`` (the generalised wrench the cables must give, n)."""
    core = _core_robot(robot)
    n = int(core.num_coordinates)
    T, status = _core.distribute_tensions(
        core, _vector("X", X, n), _vector("wrench", wrench, n), _method(method)
    )
    return _distribution(T, status)


def static_distribution(
    robot: Any, X: Any, payload: float = 0.0, method: Optional[str] = None
) -> TensionDistribution:
    """Tensions that hold the robot still at X with ``payload`` kg."""
    core = _core_robot(robot)
    n = int(core.num_coordinates)
    zero = np.zeros(n)
    torques, T, status = _core.inverse_dynamics_status(
        core, _vector("X", X, n), zero, zero, float(payload), _method(method)
    )
    return _distribution(T, status)


def inverse_dynamics(
    robot: Any,
    X: Any,
    Xd: Any,
    Xdd: Any,
    payload: float = 0.0,
    method: Optional[str] = None,
) -> InverseDynamics:
    """Torques and tensions that produce X'' at (X, X'), with the distribution's status."""
    core = _core_robot(robot)
    n = int(core.num_coordinates)
    torques, T, status = _core.inverse_dynamics_status(
        core,
        _vector("X", X, n),
        _vector("Xd", Xd, n),
        _vector("Xdd", Xdd, n),
        float(payload),
        _method(method),
    )
    return InverseDynamics(np.asarray(torques, dtype=float), _distribution(T, status))


def solve_distribution(
    L: Any,
    w: Any,
    lower: Any,
    upper: Any,
    reference: Optional[Any] = None,
    weights: Optional[Any] = None,
    method: str = "qp",
) -> TensionDistribution:
    """The C++ distribution on a bare problem: ``L^T T = w``, ``lower <= T <= upper``.

    ``reference`` defaults to ``lower + 1``, ``weights`` to ones (minimum of
    ``sum_i weights_i (T_i - reference_i)^2`` for the QP).
    """
    Lm = np.asarray(L, dtype=float)
    if Lm.ndim != 2:
        raise ValueError(f"L must be a matrix, got shape {Lm.shape}")
    m, n = Lm.shape
    lo = _vector("lower", lower, m)
    up = np.asarray(upper, dtype=float)
    if up.shape != (m,):
        raise ValueError(f"upper must have shape ({m},), got {up.shape}")
    ref = lo + 1.0 if reference is None else _vector("reference", reference, m)
    wts = np.ones(m) if weights is None else _vector("weights", weights, m)
    T, feasible, cable, is_upper, proven, message = _core.solve_distribution(
        _method(method) or "qp", Lm, _vector("w", w, n), lo, up, ref, wts
    )
    c = None if feasible else int(cable)
    bound = float("nan") if c is None else float(up[c] if is_upper else lo[c])
    value = float("nan") if c is None else float(T[c])
    return TensionDistribution(
        np.asarray(T, dtype=float),
        bool(feasible),
        method,
        c,
        bool(is_upper),
        bound,
        value,
        bool(proven),
        str(message),
    )
