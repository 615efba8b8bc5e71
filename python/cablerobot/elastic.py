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

:func:`simulate_elastic` runs a controller (designed on the rigid model) on the elastic plant,
whose bodies and motors are joined by the stretching cables, seeing the state or only its
motor encoders (docs/elastic.md).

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

from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

from cablerobot import _core
from cablerobot._inputs import integer, real_array, real_number
from cablerobot.controllers import Controller, as_controller
from cablerobot.model import Robot
from cablerobot.trajectories import Trajectory, _core_robot, as_core_trajectory

__all__ = [
    "axial_stiffness",
    "axial_damping",
    "stiffness",
    "modes",
    "simulate_elastic",
    "MEASUREMENTS",
]

#: What the controller of :func:`simulate_elastic` may measure.
MEASUREMENTS = ("state", "encoders")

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


def _per_cable(name: str, value: EA, m: int, positive: bool) -> np.ndarray:
    """None: empty (the robot file's); a number: every cable; an array of shape (m,)."""
    if value is None:
        return np.zeros(0)
    if np.ndim(value) == 0:
        number = real_number("simulate_elastic", name, value)
        array = np.full(m, number)
    else:
        array = real_array("simulate_elastic", name, value, f"{m} numbers")
        if array.shape != (m,):
            raise ValueError(
                f"simulate_elastic fails: {name} has shape {array.shape}, expected ({m},)"
            )
    ok = np.isfinite(array) & ((array > 0) if positive else (array >= 0))
    if not ok.all():
        unit = "a positive finite EA [N]" if positive else "a finite CA >= 0 [N s]"
        raise ValueError(
            f"simulate_elastic fails: {name} must be {unit} per cable, got {array.tolist()}"
        )
    return array


def simulate_elastic(
    robot: Any,
    trajectory: Trajectory,
    controller: Union[str, Controller] = "sdre",
    *,
    payload: float = 0.0,
    model_payload: Optional[float] = None,
    ea: EA = None,
    ca: EA = None,
    measurement: str = "state",
    stretch_compensation: bool = False,
    model_ea: EA = None,
    model_robot: Any = None,
    measurement_noise_angle: float = 0.0,
    measurement_noise_rate: float = 0.0,
    noise_seed: int = 0,
    duration: Optional[float] = None,
    gain_rate: float = 1000.0,
    output_dt: float = 1e-3,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    atol_velocity: float = 1e-7,
    max_steps: int = 500000,
) -> "_core.ElasticResult":
    """Runs `controller` (designed on the rigid model) on the elastic plant of `robot` along
    `trajectory` (C++ ``simulate_elastic``, GIL released, Ctrl-C stops it).

    The plant's bodies and motors are joined by cables of stiffness ``k = EA / l0`` and
    damping ``c = CA / l0`` that go slack (tension exactly 0) and re-tension, located by
    CVODE's root finding (``result.events``). The run starts on the trajectory with the cables
    carrying the inverse-dynamics tensions; the gain is re-solved every ``1 / gain_rate`` s
    (continuous timing) and held in between. docs/elastic.md.

    Parameters
    ----------
    robot : Robot
        The plant; every cable needs an EA (its ``ea`` or `ea`).
    trajectory : PaperPath or SampledTrajectory
    controller : str or controller
        ``"sdre"``, ``"lqr"``, ``"computed_torque"``, ``"open_loop"`` or a controller object
        without internal state (no integral action, no payload estimator).
    payload : float
        The plant's payload [kg].
    model_payload : float, optional
        The payload the controller's model assumes [kg]; None: `payload`.
    ea : float or array_like, optional
        The plant's EA [N]: a number for every cable, an array per cable; None: the file's.
    ca : float or array_like, optional
        The plant's Kelvin-Voigt CA [N s]; None: the file's (0 where absent).
    measurement : {"state", "encoders"}
        What the controller sees: the bodies' true state, or only the motor angles and rates
        (the pose from the forward kinematics of the wound lengths ``l0ref - r beta``).
    stretch_compensation : bool
        With ``measurement="encoders"``: add the expected stretch ``T / k`` (the model's
        inverse-dynamics tensions of the desired motion, the model's EA) to the wound lengths.
    model_ea : float or array_like, optional
        The EA the compensation assumes [N]; None: the plant's.
    model_robot : Robot, optional
        The robot the controller is built on; None: `robot`.
    measurement_noise_angle, measurement_noise_rate : float
        With ``measurement="encoders"``: standard deviations of the Gaussian noise on the motor
        angles [rad] and rates [rad/s] the controller reads, drawn per gain update and held.
    noise_seed : int
        Seed of the run's noise (0 to 2**64 - 1): equal seeds, equal runs.
    duration : float, optional
        [s]; None: the trajectory's.
    gain_rate, output_dt, rtol, atol, atol_velocity, max_steps
        As :func:`cablerobot.simulate` (`atol_velocity` of X' and beta').

    Returns
    -------
    ElasticResult
        ``t``, ``X``, ``Xd``, ``beta``, ``beta_dot``, ``tensions``, ``stretch``, ``torques``,
        ``X_desired``, ``x_measured`` (what the controller saw), ``events``, ``integrator``.

    Raises
    ------
    ValueError
        Bad arguments (a rigid cable without EA, sizes, a controller with internal state...).
    SimulationError
        CVODE failed or the loop diverged (a drum wound its cable in completely, ...).
    """
    core_robot = _core_robot(robot)
    core_model = None if model_robot is None else _core_robot(model_robot)
    ctrl = as_controller(controller)
    if measurement not in MEASUREMENTS:
        raise ValueError(
            f"simulate_elastic fails: measurement must be one of {MEASUREMENTS}, "
            f"got {measurement!r}"
        )
    if not isinstance(stretch_compensation, (bool, np.bool_)):
        raise ValueError(
            "simulate_elastic fails: stretch_compensation must be True or False, "
            f"got {stretch_compensation!r}"
        )
    payload_value = real_number("simulate_elastic", "payload", payload)
    if not (np.isfinite(payload_value) and payload_value >= 0):
        raise ValueError(
            f"simulate_elastic fails: payload must be a finite mass >= 0 kg, got {payload!r}"
        )
    model_value = (
        payload_value
        if model_payload is None
        else real_number("simulate_elastic", "model_payload", model_payload)
    )
    m = core_robot.num_cables
    controller_settings = ctrl.core_settings(core_robot if core_model is None else core_model)
    controller_settings["model_payload"] = model_value
    settings = _core.ElasticSettings(
        duration=-1.0
        if duration is None
        else real_number("simulate_elastic", "duration", duration),
        output_dt=real_number("simulate_elastic", "output_dt", output_dt),
        payload=payload_value,
        rtol=real_number("simulate_elastic", "rtol", rtol),
        atol=real_number("simulate_elastic", "atol", atol),
        atol_velocity=real_number("simulate_elastic", "atol_velocity", atol_velocity),
        axial_stiffness=_per_cable("ea", ea, m, True),
        axial_damping=_per_cable("ca", ca, m, False),
        max_steps=integer("simulate_elastic", "max_steps", max_steps, 1, 1_000_000_000),
        gain_rate=real_number("simulate_elastic", "gain_rate", gain_rate),
        measurement=measurement,
        stretch_compensation=bool(stretch_compensation),
        model_axial_stiffness=_per_cable("model_ea", model_ea, m, True),
        measurement_noise_angle=real_number(
            "simulate_elastic", "measurement_noise_angle", measurement_noise_angle
        ),
        measurement_noise_rate=real_number(
            "simulate_elastic", "measurement_noise_rate", measurement_noise_rate
        ),
        noise_seed=integer("simulate_elastic", "noise_seed", noise_seed, 0, 2**64 - 1),
    )
    if duration is not None and not settings.duration > 0:
        raise ValueError(f"simulate_elastic fails: duration must be > 0 s, got {duration!r}")
    return _core._simulate_elastic(
        core_robot, core_model, as_core_trajectory(trajectory, robot), controller_settings, settings
    )
