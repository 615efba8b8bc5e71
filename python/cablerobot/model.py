"""Kinematics and dynamics of multi-stage cable robots (numpy interface).

A :class:`Robot` wraps the C++ model (``cablerobot._core.Robot``); the robot-file parser is
the C++ one, so a file means the same in Python, C++ and the executables. Conventions
(docs/model.md): SI units; generalised coordinates per moving body
``[x, y, z, psi, theta, phi]`` with ``R = Rz(phi) Ry(theta) Rx(psi)``, bodies in the order of
the robot file; ``n = 6 * num_bodies`` coordinates, ``m = num_cables`` cables.

Equations::

    M X'' + h + D = -L^T T                                  (rigid bodies, tensions T)
    Mt X'' + Nt X' + h + D = -L^T diag(1/r) tau             (with the motors, torques tau)
    Mt = M + L^T diag(j/r^2) L,  Nt = L^T diag(j/r^2) L' + L^T diag(c/r^2) L
    tau = r T + j beta'' + c beta',  beta' = -(L X')/r      (l = l0 - r beta)

Examples
--------
>>> import cablerobot
>>> robot = cablerobot.load_robot("dual_stage")
>>> tensions = robot.static_tensions(robot.home)
>>> bool(tensions.min() > 0)
True
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from cablerobot import _core
from cablerobot._inputs import real_array, real_number

__all__ = ["Robot", "load_robot", "builtin_robot_names", "builtin_robot_toml"]

ArrayLike = npt.ArrayLike
PathLike = Union[str, "os.PathLike[str]"]


def _vector(function: str, name: str, value: ArrayLike, size: int) -> np.ndarray:
    """Converts `value` to a float vector of shape (size,) or raises ValueError."""
    array = real_array(function, name, value, f"an array of {size} numbers")
    if array.shape != (size,):
        raise ValueError(f"{function} fails: {name} has shape {array.shape}, expected ({size},)")
    return array


def _payload(function: str, payload: float) -> float:
    return real_number(function, "payload", payload)


def _robot_from_toml(text: str, source: str) -> "Robot":
    return Robot(_core.Robot.from_toml(text, source))


class Robot:
    """A cable robot: moving bodies, cables routed through waypoints, motors, limits.

    Robots are immutable and cheap to share. Make one with :func:`load_robot` (a built-in
    name or a robot file) or :meth:`Robot.from_toml`. They pickle as their robot-file text
    and source name.

    Parameters
    ----------
    core : cablerobot._core.Robot
        The C++ robot (use :func:`load_robot` instead of calling this directly).

    Attributes
    ----------
    core : cablerobot._core.Robot
        The wrapped C++ object, for the bindings of the other layers.
    """

    __slots__ = ("_core",)

    def __init__(self, core: "_core.Robot") -> None:
        if not isinstance(core, _core.Robot):
            raise TypeError(
                f"Robot expects a cablerobot._core.Robot (use cablerobot.load_robot), got "
                f"{type(core).__name__}"
            )
        self._core = core

    # ---- construction, identity -----------------------------------------------------
    @classmethod
    def from_toml(cls, text: str, source: str = "<string>") -> "Robot":
        """Builds a robot from robot-file text (format: docs/robot-file.md).

        Parameters
        ----------
        text : str
            TOML text of a robot file.
        source : str, optional
            Name used in error messages (for example a path).

        Returns
        -------
        Robot

        Raises
        ------
        RobotFileError
            If the text is not a valid robot file (the message names the source, line, field,
            what was expected and what came).
        """
        if not isinstance(text, str):  # str(None) would be parsed as the text "None"
            raise ValueError(
                f"Robot.from_toml fails: text must be TOML text (str), got {type(text).__name__}"
            )
        return cls(_core.Robot.from_toml(text, str(source)))

    @property
    def core(self) -> "_core.Robot":
        """The wrapped C++ robot (``cablerobot._core.Robot``)."""
        return self._core

    def __reduce__(self) -> Tuple[Any, Tuple[str, str]]:
        return (_robot_from_toml, (self._core.toml, self._core.source))

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, bodies={self.body_names}, cables={self.num_cables}, "
            f"source={self.source!r})"
        )

    @property
    def name(self) -> str:
        """Name of the robot (the file's ``name``)."""
        return self._core.name

    @property
    def source(self) -> str:
        """Where the robot came from (a path, or ``built-in robot '<name>'``)."""
        return self._core.source

    @property
    def description(self) -> str:
        """Free-text description from the robot file."""
        return self._core.description_text

    @property
    def toml(self) -> str:
        """The robot file's TOML text."""
        return self._core.toml

    # ---- sizes and parameters -------------------------------------------------------
    @property
    def num_bodies(self) -> int:
        """Number of moving bodies."""
        return self._core.num_bodies

    @property
    def num_coordinates(self) -> int:
        """Number of generalised coordinates, ``n = 6 * num_bodies``."""
        return self._core.num_coordinates

    @property
    def num_cables(self) -> int:
        """Number of cables (and motors), ``m``."""
        return self._core.num_cables

    @property
    def home(self) -> np.ndarray:
        """Home pose X (n,), per body ``[x, y, z, psi, theta, phi]`` (m, rad)."""
        return self._core.home

    @property
    def gravity(self) -> np.ndarray:
        """Gravity vector (3,) in the world frame (m/s^2)."""
        return self._core.gravity

    @property
    def body_names(self) -> List[str]:
        """Names of the moving bodies, in coordinate order."""
        return self._core.body_names

    @property
    def body_masses(self) -> List[float]:
        """Masses of the moving bodies (kg), payload excluded."""
        return self._core.body_masses

    @property
    def body_inertias(self) -> List[np.ndarray]:
        """Inertia tensors (3, 3) of the moving bodies about their origins (kg m^2)."""
        return self._core.body_inertias

    @property
    def cable_names(self) -> List[str]:
        """Names of the cables, in cable order."""
        return self._core.cable_names

    @property
    def cable_routes(self) -> List[List[str]]:
        """Waypoint names of every cable, winch first."""
        return self._core.cable_routes

    @property
    def cable_route_bodies(self) -> List[List[int]]:
        """Body of every cable's waypoints, winch first, as the index of a moving body or -1
        for a point on the ground (in the order of :attr:`cable_routes`)."""
        return self._core.cable_route_bodies

    @property
    def cable_pulleys(self) -> List[Optional[Dict[str, Any]]]:
        """The pulley at every cable's first waypoint (robot file ``[[pulleys]]``,
        docs/pulleys.md): ``None`` for the point model, else ``{"radius": r_p (m), "axis":
        the unit direction (3,) the cable runs in into the pulley along its swivel axis}``."""
        return self._core.cable_pulleys

    @property
    def cable_route_pulleys(self) -> List[List[Dict[str, Any]]]:
        """The pulleys at every cable's inner waypoints (robot file ``[[pulleys]]`` with a
        ``waypoint``, docs/pulleys.md): per cable a list of ``{"waypoint": index in the route,
        "radius": r_p (m)}``, in route order (empty: point pulleys)."""
        return self._core.cable_route_pulleys

    @property
    def motors(self) -> List["_core.Motor"]:
        """Motor of every cable (``Motor``: named fields, also readable by name):
        ``drum_radius`` (m), ``rotor_inertia`` (kg m^2), ``damping`` (N m s/rad),
        ``stall_torque`` (N m), ``free_speed`` (rad/s); ``torque_limit(speed)`` is its
        envelope (prefer :meth:`torque_limits` for all motors)."""
        return self._core.motors

    @property
    def limits(self) -> "_core.Limits":
        """The robot file's limits (``Limits``: named fields, also readable by name):
        ``min_tension`` (N), ``min_cable_distance`` (m), ``max_tracking_error`` (m); the
        defaults of every :class:`~cablerobot.constraints.ConstraintSet`."""
        return self._core.limits

    @property
    def end_effector(self) -> int:
        """Index of the end-effector body (the payload body, whose position is tracked)."""
        return self._core.end_effector

    @property
    def payload_body(self) -> int:
        """Index of the body that carries the payload."""
        return self._core.payload_body

    # ---- kinematics -----------------------------------------------------------------
    def cable_lengths(self, X: ArrayLike) -> np.ndarray:
        """Cable lengths l(X), the sums of the segment lengths.

        Parameters
        ----------
        X : array_like, shape (n,)
            Generalised coordinates.

        Returns
        -------
        numpy.ndarray, shape (m,)
            Lengths (m).
        """
        return self._core.cable_lengths(_vector("cable_lengths", "X", X, self.num_coordinates))

    def cable_jacobian(self, X: ArrayLike) -> np.ndarray:
        """Cable Jacobian L = dl/dX (analytic); the cable wrench is ``-L.T @ T``.

        Parameters
        ----------
        X : array_like, shape (n,)

        Returns
        -------
        numpy.ndarray, shape (m, n)
        """
        return self._core.cable_jacobian(_vector("cable_jacobian", "X", X, self.num_coordinates))

    def cable_jacobian_rate(self, X: ArrayLike, Xd: ArrayLike) -> np.ndarray:
        """Time derivative L' of the cable Jacobian along the velocity X'.

        Parameters
        ----------
        X, Xd : array_like, shape (n,)
            Coordinates and their rates.

        Returns
        -------
        numpy.ndarray, shape (m, n)
        """
        n = self.num_coordinates
        return self._core.cable_jacobian_rate(
            _vector("cable_jacobian_rate", "X", X, n), _vector("cable_jacobian_rate", "Xd", Xd, n)
        )

    def cable_points(self, X: ArrayLike) -> List[np.ndarray]:
        """World positions of every cable's waypoints, winch first.

        Parameters
        ----------
        X : array_like, shape (n,)

        Returns
        -------
        list of numpy.ndarray, each of shape (k, 3)
            One array per cable, k its number of waypoints (m).
        """
        points = self._core.cable_points(_vector("cable_points", "X", X, self.num_coordinates))
        return [np.ascontiguousarray(p.T) for p in points]

    def free_segments(self, X: ArrayLike) -> List[np.ndarray]:
        """The straight free parts of every cable (docs/pulleys.md): per cable an array of
        shape (s, 2, 3), the start and end (m) of each of its s segments; over a pulley with a
        radius they start or end at its leave or tangent points, else at the waypoints."""
        segments = self._core.free_segments(_vector("free_segments", "X", X, self.num_coordinates))
        return [np.ascontiguousarray(s.T).reshape(-1, 2, 3) for s in segments]

    def pulley_states(self, X: ArrayLike, Xd: ArrayLike) -> List[Dict[str, Any]]:
        """Every pulley with a radius at (X, X') (docs/pulleys.md): dicts of ``cable``,
        ``waypoint``, ``radius``, ``swivel`` and ``swivel_rate`` (rad, rad/s; NaN at an inner
        waypoint), ``wrap`` and ``wrap_rate``, ``in_point``, ``out_point``, ``centre`` (m)."""
        n = self.num_coordinates
        return self._core.pulley_states(
            _vector("pulley_states", "X", X, n), _vector("pulley_states", "Xd", Xd, n)
        )

    def motor_speeds(self, X: ArrayLike, Xd: ArrayLike) -> np.ndarray:
        """Motor speeds beta' = -(L X')/r (rad/s); positive winds the cable in.

        Parameters
        ----------
        X, Xd : array_like, shape (n,)

        Returns
        -------
        numpy.ndarray, shape (m,)
        """
        n = self.num_coordinates
        return self._core.motor_speeds(
            _vector("motor_speeds", "X", X, n), _vector("motor_speeds", "Xd", Xd, n)
        )

    def torque_limits(self, speeds: ArrayLike) -> np.ndarray:
        """Torque-speed envelope of every motor, ``tau_s (1 - |beta'| / omega_0)`` [N m].

        The project's one definition of the envelope (C++ ``Motor::torque_limit``); negative
        beyond a motor's free speed.

        Parameters
        ----------
        speeds : array_like, shape (m,)
            Motor speeds beta' [rad/s].

        Returns
        -------
        numpy.ndarray, shape (m,)
        """
        return self._core.torque_limits(_vector("torque_limits", "speeds", speeds, self.num_cables))

    # ---- dynamics -------------------------------------------------------------------
    def mass_matrix(self, X: ArrayLike, payload: float = 0.0) -> np.ndarray:
        """Rigid-body mass matrix M(X) = blockdiag(m I3, P^T I P) per body.

        Parameters
        ----------
        X : array_like, shape (n,)
        payload : float, optional
            Payload mass (kg) added to the payload body.

        Returns
        -------
        numpy.ndarray, shape (n, n)
        """
        return self._core.mass_matrix(
            _vector("mass_matrix", "X", X, self.num_coordinates), _payload("mass_matrix", payload)
        )

    def forward_dynamics(
        self, X: ArrayLike, Xd: ArrayLike, tau: ArrayLike, payload: float = 0.0
    ) -> np.ndarray:
        """Accelerations X'' from motor torques: ``Mt X'' + Nt X' + h + D = -L^T tau / r``.

        Parameters
        ----------
        X, Xd : array_like, shape (n,)
        tau : array_like, shape (m,)
            Motor torques (N m).
        payload : float, optional
            Payload mass (kg).

        Returns
        -------
        numpy.ndarray, shape (n,)

        Raises
        ------
        RuntimeError
            At gimbal lock (cos(theta) = 0 for a body), where the model is singular.
        """
        n, m = self.num_coordinates, self.num_cables
        return self._core.forward_dynamics(
            _vector("forward_dynamics", "X", X, n),
            _vector("forward_dynamics", "Xd", Xd, n),
            _vector("forward_dynamics", "tau", tau, m),
            _payload("forward_dynamics", payload),
        )

    def forward_dynamics_tensions(
        self, X: ArrayLike, Xd: ArrayLike, T: ArrayLike, payload: float = 0.0
    ) -> np.ndarray:
        """Accelerations X'' from given cable tensions (no motors): ``M X'' + h + D = -L^T T``.

        Parameters
        ----------
        X, Xd : array_like, shape (n,)
        T : array_like, shape (m,)
            Cable tensions (N).
        payload : float, optional
            Payload mass (kg).

        Returns
        -------
        numpy.ndarray, shape (n,)
        """
        n, m = self.num_coordinates, self.num_cables
        return self._core.forward_dynamics_tensions(
            _vector("forward_dynamics_tensions", "X", X, n),
            _vector("forward_dynamics_tensions", "Xd", Xd, n),
            _vector("forward_dynamics_tensions", "T", T, m),
            _payload("forward_dynamics_tensions", payload),
        )

    def inverse_dynamics(
        self, X: ArrayLike, Xd: ArrayLike, Xdd: ArrayLike, payload: float = 0.0
    ) -> "_core.InverseDynamicsResult":
        """Motor torques and cable tensions that produce X'' at (X, X').

        T solves ``L^T T = -(M X'' + h + D)``: uniquely when there are as many cables as
        coordinates; with more cables, the solution closest (2-norm) to ``T_min + 1 N``.
        Then ``tau = r T + j beta'' + c beta'``. Tensions below T_min are returned as they
        are (a constraint violation to report), never clamped.

        Parameters
        ----------
        X, Xd, Xdd : array_like, shape (n,)
        payload : float, optional
            Payload mass (kg).

        Returns
        -------
        InverseDynamicsResult
            Named fields, in the C++ struct's order (and iterable in it:
            ``torques, tensions = robot.inverse_dynamics(...)``):
            ``torques`` (m,) motor torques (N m), ``tensions`` (m,) cable tensions (N).

        Raises
        ------
        RuntimeError
            If the cable Jacobian is singular at X (its estimated condition number is in the
            message) or the robot has fewer cables than coordinates.
        """
        n = self.num_coordinates
        return self._core.inverse_dynamics(
            _vector("inverse_dynamics", "X", X, n),
            _vector("inverse_dynamics", "Xd", Xd, n),
            _vector("inverse_dynamics", "Xdd", Xdd, n),
            _payload("inverse_dynamics", payload),
        )

    def static_tensions(self, X: ArrayLike, payload: float = 0.0) -> np.ndarray:
        """Cable tensions that hold the robot still at X (``L^T T = -D``).

        Parameters
        ----------
        X : array_like, shape (n,)
        payload : float, optional
            Payload mass (kg).

        Returns
        -------
        numpy.ndarray, shape (m,)
            Tensions (N); negative ones are returned as they are.
        """
        return self._core.static_tensions(
            _vector("static_tensions", "X", X, self.num_coordinates),
            _payload("static_tensions", payload),
        )

    def tensions_from_torques(
        self, X: ArrayLike, Xd: ArrayLike, Xdd: ArrayLike, tau: ArrayLike
    ) -> np.ndarray:
        """Cable tensions from the motor equation, ``T = (tau - j beta'' - c beta') / r``.

        Parameters
        ----------
        X, Xd, Xdd : array_like, shape (n,)
        tau : array_like, shape (m,)
            Motor torques (N m).

        Returns
        -------
        numpy.ndarray, shape (m,)
        """
        n, m = self.num_coordinates, self.num_cables
        return self._core.tensions_from_torques(
            _vector("tensions_from_torques", "X", X, n),
            _vector("tensions_from_torques", "Xd", Xd, n),
            _vector("tensions_from_torques", "Xdd", Xdd, n),
            _vector("tensions_from_torques", "tau", tau, m),
        )

    def wrench_condition_number(self, X: ArrayLike) -> float:
        """2-norm condition number of the cable wrench matrix ``-L^T`` at X (by SVD).

        Parameters
        ----------
        X : array_like, shape (n,)

        Returns
        -------
        float
            ``inf`` with fewer cables than coordinates or a rank-deficient L.
        """
        return self._core.wrench_condition_number(
            _vector("wrench_condition_number", "X", X, self.num_coordinates)
        )

    def evaluate(
        self, X: ArrayLike, Xd: ArrayLike, payload: float = 0.0
    ) -> "_core.ModelEvaluation":
        """Every model quantity at (X, X'), for analyses and tests.

        Parameters
        ----------
        X, Xd : array_like, shape (n,)
        payload : float, optional
            Payload mass (kg).

        Returns
        -------
        ModelEvaluation
            Named fields (also readable by name, ``ev["M"]``): ``lengths`` (m,), ``L`` and
            ``Ldot`` (m, n), ``M``, ``Mt``, ``Nt`` and ``coriolis`` (n, n) with
            ``h = coriolis @ Xd``, ``h`` and ``D`` (n,).
        """
        n = self.num_coordinates
        return self._core.evaluate(
            _vector("evaluate", "X", X, n),
            _vector("evaluate", "Xd", Xd, n),
            _payload("evaluate", payload),
        )


def load_robot(name_or_path: PathLike) -> Robot:
    """Loads a built-in robot by name or a robot file by path.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A name from :func:`builtin_robot_names` (``"dual_stage"``, ``"single_stage"``) or
        the path of a TOML robot file (docs/robot-file.md).

    Returns
    -------
    Robot

    Raises
    ------
    RobotFileError
        If the name is unknown and no such file exists, or the file is not a valid robot
        file (the message names the file, line, field, what was expected and what came).
    """
    return Robot(_core.load_robot(os.fspath(name_or_path)))


def builtin_robot_names() -> List[str]:
    """Names of the robots built into the library.

    Returns
    -------
    list of str
    """
    return list(_core.builtin_robot_names())


def builtin_robot_toml(name: str) -> str:
    """Robot-file text of a built-in robot (a starting point for your own file).

    Parameters
    ----------
    name : str
        A name from :func:`builtin_robot_names`.

    Returns
    -------
    str
    """
    return _core.builtin_robot_toml(name)
