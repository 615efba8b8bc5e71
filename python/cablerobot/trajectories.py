"""Desired motions ``X_d(t)`` with analytic ``X_d'`` and ``X_d''`` (evaluated in C++).

- :func:`paper_path` (:class:`PaperPath`): the paper's path (Eqs. 29-30): the end-effector
  C on a circle of radius 0.05 m at z = -0.45 m, one turn in 20 s from rest to rest
  (constant angular acceleration pi/50 rad/s^2, then the same deceleration), optionally with
  ``psi_C = 0.03 sin(pi t / 2)``; the middle platform of a dual-stage robot fixed, following
  C's horizontal motion, or given as samples.
- :class:`SampledTrajectory`: samples of ``X(t)`` joined by an interpolating cubic spline per
  coordinate (C^2: the feedforward torques have no jumps).

Both are picklable descriptions; :func:`cablerobot.simulate` builds the C++ trajectory at
call time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Tuple, Union

import numpy as np
import numpy.typing as npt

from cablerobot import _core
from cablerobot._inputs import real_array

__all__ = [
    "PaperPath",
    "paper_path",
    "SampledTrajectory",
    "Trajectory",
    "as_core_trajectory",
    "PAPER_PATH_DEFAULTS",
]

#: The defaults of the paper's path, from the C++ PaperPathSettings (the one place they are
#: set): rotation, middle, middle_offset, middle_scale, duration, radius, center.
PAPER_PATH_DEFAULTS: Dict[str, Any] = dict(_core.paper_path_defaults())
_D = PAPER_PATH_DEFAULTS


def _core_robot(robot: Any) -> Any:
    """The C++ robot behind a cablerobot.Robot (or a _core.Robot itself)."""
    core = getattr(robot, "core", None)
    if core is None:
        core = getattr(robot, "_core", robot)
    if not isinstance(core, _core.Robot):
        raise ValueError(f"expected a cablerobot.Robot, got {type(robot).__name__}")
    return core


def _triple(owner: str, name: str, value: Any) -> Tuple[float, float, float]:
    array = real_array(owner, name, value, "3 numbers")
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{owner} fails: {name} must be 3 finite numbers, got {value!r}")
    return (float(array[0]), float(array[1]), float(array[2]))


def _times(t: npt.ArrayLike) -> Tuple[np.ndarray, bool]:
    array = np.asarray(t, dtype=float)
    return np.atleast_1d(array), array.ndim == 0


class Trajectory:
    """Base of the trajectory descriptions."""

    def to_core(self, robot: Any) -> Any:  # pragma: no cover - overridden
        """The C++ trajectory for `robot`."""
        raise NotImplementedError

    def evaluate(
        self, t: npt.ArrayLike, robot: Any = None
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``X_d, X_d', X_d''`` at time(s) `t`.

        Parameters
        ----------
        t : float or array_like (k,)
            Times [s].
        robot : Robot, optional
            The robot (needed by :class:`PaperPath`, which depends on its bodies).

        Returns
        -------
        X, Xd, Xdd : ndarray
            Shape (n,) for a scalar `t`, else (k, n).
        """
        times, scalar = _times(t)
        X, Xd, Xdd = self.to_core(robot).evaluate(times)
        if scalar:
            return X[0], Xd[0], Xdd[0]
        return X, Xd, Xdd


@dataclass(frozen=True, eq=False)
class SampledTrajectory(Trajectory):
    """A trajectory given by samples ``X(t_k)``, interpolated by a cubic spline per coordinate.

    Parameters
    ----------
    t : array_like (N,)
        Strictly increasing times [s], ``t[0] == 0`` (the start of the run), N >= 2.
    X : array_like (N, n)
        Samples of the coordinates (a whole robot's n, or 6 for the middle platform of
        :func:`paper_path`).
    boundary : {"natural", "clamped"}
        ``"natural"``: X'' = 0 at both ends; ``"clamped"``: X' = 0 at both ends (the motion
        starts and ends at rest).
    """

    t: np.ndarray
    X: np.ndarray
    boundary: str = "natural"

    def __post_init__(self) -> None:
        try:
            t = np.array(self.t, dtype=float)
            X = np.array(self.X, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("SampledTrajectory fails: t and X must be numeric arrays") from None
        if t.ndim != 1:
            raise ValueError(f"SampledTrajectory fails: t must be 1-D, got shape {t.shape}")
        if X.ndim == 1:
            X = X[:, None]
        if X.ndim != 2 or X.shape[0] != t.shape[0]:
            raise ValueError(
                f"SampledTrajectory fails: X has shape {X.shape}, expected ({t.shape[0]}, n)"
            )
        if self.boundary not in ("natural", "clamped"):
            raise ValueError(
                f"SampledTrajectory fails: boundary must be 'natural' or 'clamped', got {self.boundary!r}"
            )
        t.setflags(write=False)
        X.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "X", X)
        self.to_core()  # validates (increasing, t[0] = 0, finite) now rather than at run time

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, SampledTrajectory)
            and self.boundary == other.boundary
            and np.array_equal(self.t, other.t)
            and np.array_equal(self.X, other.X)
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def duration(self) -> float:
        """The last sample time [s]."""
        return float(self.t[-1])

    @property
    def num_coordinates(self) -> int:
        """Number of coordinates per sample."""
        return int(self.X.shape[1])

    def to_core(self, robot: Any = None) -> Any:
        """The C++ trajectory (checked against ``robot``'s coordinate count if given)."""
        if robot is not None and _core_robot(robot).num_coordinates != self.num_coordinates:
            raise ValueError(
                f"SampledTrajectory fails: it has {self.num_coordinates} coordinates, "
                f"the robot has {_core_robot(robot).num_coordinates}"
            )
        return _core._sampled_trajectory(self.t, self.X, self.boundary)


@dataclass(frozen=True)
class PaperPath(Trajectory):
    """The paper's path (Eqs. 29-30); see :func:`paper_path`."""

    rotation: bool = _D["rotation"]
    middle: Union[str, SampledTrajectory] = _D["middle"]
    middle_offset: Tuple[float, float, float] = _D["middle_offset"]
    middle_scale: float = _D["middle_scale"]
    duration: float = _D["duration"]
    radius: float = _D["radius"]
    center: Tuple[float, float, float] = _D["center"]

    def __post_init__(self) -> None:
        if not isinstance(self.rotation, (bool, np.bool_)):
            raise ValueError(
                f"paper_path fails: rotation must be True or False, got {self.rotation!r}"
            )
        object.__setattr__(self, "rotation", bool(self.rotation))
        if isinstance(self.middle, SampledTrajectory):
            if self.middle.num_coordinates != 6:
                raise ValueError(
                    "paper_path fails: a middle trajectory must give the 6 coordinates "
                    f"of the middle platform, got {self.middle.num_coordinates}"
                )
        elif self.middle not in ("fixed", "follow"):
            raise ValueError(
                "paper_path fails: middle must be 'fixed', 'follow' or a SampledTrajectory "
                f"of the middle platform's 6 coordinates, got {self.middle!r}"
            )
        object.__setattr__(
            self, "middle_offset", _triple("paper_path", "middle_offset", self.middle_offset)
        )
        object.__setattr__(self, "center", _triple("paper_path", "center", self.center))
        for name, positive in (("middle_scale", False), ("duration", True), ("radius", False)):
            try:
                value = float(getattr(self, name))
            except (TypeError, ValueError):
                raise ValueError(
                    f"paper_path fails: {name} must be a number, got {getattr(self, name)!r}"
                ) from None
            if (
                not np.isfinite(value)
                or (positive and value <= 0)
                or (name == "radius" and value < 0)
            ):
                expected = (
                    "a finite number > 0"
                    if positive
                    else "a finite number >= 0"
                    if name == "radius"
                    else "a finite number"
                )
                raise ValueError(f"paper_path fails: {name} must be {expected}, got {value}")
            object.__setattr__(self, name, value)

    def to_core(self, robot: Any) -> Any:
        """The C++ trajectory for ``robot`` (which body is the end-effector, which B)."""
        if robot is None:
            raise ValueError(
                "paper_path fails: evaluating the paper's path needs the robot "
                "(which body is the end-effector, which the middle platform)"
            )
        middle_trajectory = None
        middle = self.middle
        if isinstance(middle, SampledTrajectory):
            middle_trajectory = middle.to_core()
            middle = "user"
        return _core._paper_path(
            _core_robot(robot),
            self.rotation,
            middle,
            np.array(self.middle_offset),
            self.middle_scale,
            self.duration,
            self.radius,
            np.array(self.center),
            middle_trajectory,
        )


def paper_path(
    rotation: bool = _D["rotation"],
    middle: Union[str, SampledTrajectory] = _D["middle"],
    middle_offset: Tuple[float, float, float] = _D["middle_offset"],
    middle_scale: float = _D["middle_scale"],
    duration: float = _D["duration"],
    radius: float = _D["radius"],
    center: Tuple[float, float, float] = _D["center"],
) -> PaperPath:
    """The paper's path (Eqs. 29-30) for a single- or dual-stage robot.

    The end-effector body C follows, with ``T = duration`` and
    ``theta = 4 pi t^2 / T^2`` (``t <= T/2``) or ``4 pi (t - T)^2 / T^2`` (after)::

        x_C = cx + radius cos(theta),   y_C = cy +- radius sin(theta)   (+ then -),
        z_C = cz,   psi_C = 0.03 sin(10 pi t / T) if rotation else 0,   theta_C = phi_C = 0

    which for ``T = 20 s`` is exactly Eqs. 29-30 (``psi_C = 0.03 sin(pi t / 2)``): one turn
    from rest to rest, ``X''`` jumping at ``T/2`` from acceleration to deceleration. On a
    robot with one moving body only C exists.

    Parameters
    ----------
    rotation : bool
        Add the roll ``psi_C`` of Eqs. 29-30.
    middle : {"fixed", "follow"} or SampledTrajectory
        The middle platform B of a dual-stage robot: ``"fixed"`` at `middle_offset` with zero
        angles (the paper's section 7), ``"follow"``: ``x_B, y_B = middle_scale * (x_C, y_C) +
        middle_offset[:2]``, ``z_B = middle_offset[2]``, zero angles (Figs. 13-14), or samples
        of B's 6 coordinates given by the user.
    middle_offset : 3 floats
        [m], default (0, 0, -0.20): 0.20 m below the fixed platform.
    middle_scale : float
        Scale of C's horizontal motion for ``"follow"``.
    duration : float
        T [s], default 20 (a shorter T is the same path, faster).
    radius : float
        [m], default 0.05.
    center : 3 floats
        Centre of the circle [m], default (0, 0, -0.45).

    Returns
    -------
    PaperPath
    """
    return PaperPath(
        rotation=rotation,
        middle=middle,
        middle_offset=middle_offset,
        middle_scale=middle_scale,
        duration=duration,
        radius=radius,
        center=center,
    )


def as_core_trajectory(trajectory: Any, robot: Any) -> Any:
    """The C++ trajectory of a description for `robot`.

    Raises
    ------
    ValueError
        If `trajectory` is not a trajectory description.
    """
    if isinstance(trajectory, Trajectory):
        return trajectory.to_core(robot)
    raise ValueError(
        "simulate fails: trajectory must be cablerobot.paper_path(...) or a "
        f"cablerobot.SampledTrajectory, got {type(trajectory).__name__}"
    )
