"""Controllers of a cable robot's motor torques (the C++ controllers behind one interface).

Each controller here is a small, picklable, immutable description; :func:`cablerobot.simulate`
turns it into the C++ controller at call time. State ``x = [X; X']`` (``2n``), torques
``tau`` (``m``). Every controller uses its own model of the robot: the same robot, with the
payload it assumes (``model_payload`` of :func:`cablerobot.simulate`).

==========================  ============================================================
``SDRE(Q, R)``              ``tau = tau_ff(t) - K(x) (x - x_d)``, ``K = R^-1 B(x)^T P(x)``
                            with ``P(x)`` from the CARE at the current state, re-solved at
                            every gain update (warm-started)
``LQR(Q, R)``               the same law, ``K`` computed once at the home pose
``OpenLoop()``              ``tau = tau_ff(t)``
``ComputedTorque(kp, kd)``  inverse dynamics of ``X''_d + Kd (X'_d - X') + Kp (X_d - X)``
                            at the current state
==========================  ============================================================

``SDRE`` and ``LQR`` take ``integral=IntegralAction(...)`` (the state augmented with the
integral of the position error of chosen coordinates, default C's x, y, z, with anti-windup)
and ``estimator=PayloadEstimator(...)`` (an online payload estimate fed to the model); both are
off by default.

``tau_ff`` is the inverse dynamics of the desired motion with the controller's model. The
strings ``"sdre"``, ``"lqr"``, ``"open_loop"`` and ``"computed_torque"`` mean the defaults.
docs/controllers.md gives the state-dependent factorisation ``A(x), B(x)`` and the findings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Dict, Optional, Protocol, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from cablerobot import _core

__all__ = [
    "IntegralAction",
    "PayloadEstimator",
    "SDRE",
    "LQR",
    "OpenLoop",
    "ComputedTorque",
    "Controller",
    "as_controller",
    "CONTROLLER_NAMES",
    "DEFAULT_STATE_WEIGHT",
    "DEFAULT_INPUT_WEIGHT",
    "DEFAULT_COMPUTED_TORQUE_FREQUENCY",
]

# The defaults are the C++ control layer's (controller.hpp), read from there.
#: Default state weight, Q = 100 I (the paper's Table 1).
DEFAULT_STATE_WEIGHT: float = _core.DEFAULT_STATE_WEIGHT
#: Default input weight, R = 0.1 I (the paper's Table 1).
DEFAULT_INPUT_WEIGHT: float = _core.DEFAULT_INPUT_WEIGHT
#: Computed torque's default natural frequency w in rad/s (Kp = w^2 and Kd = 2 w, critically damped).
DEFAULT_COMPUTED_TORQUE_FREQUENCY: float = _core.DEFAULT_COMPUTED_TORQUE_FREQUENCY

#: What a weight or gain field accepts (None, the default; a number, a vector or a matrix).
WeightLike = Optional[Union[float, npt.ArrayLike]]
#: What `_frozen_array` makes of it and the frozen dataclasses store.
Weight = Optional[Union[float, npt.NDArray[np.float64]]]


class _RobotSizes(Protocol):
    """What a controller needs of a robot (`cablerobot.Robot` or the bound core robot)."""

    @property
    def num_coordinates(self) -> int: ...

    @property
    def num_cables(self) -> int: ...


def _stored(value: WeightLike) -> Weight:
    """A field as `__post_init__` stored it; narrows the declared (accepted) type to that."""
    if value is None or isinstance(value, (float, np.ndarray)):
        return value
    raise TypeError(f"a controller field holds {type(value).__name__}, not a frozen weight")


def _frozen_array(owner: str, name: str, value: object) -> Weight:
    """None, a finite float, or a read-only finite float array (1-D or 2-D)."""
    if value is None:
        return None
    if np.isscalar(value) and not isinstance(value, (str, bytes)):
        try:
            number = float(value)  # type: ignore[arg-type]  # np.isscalar does not narrow
        except (TypeError, ValueError):
            raise ValueError(
                f"{owner} fails: {name} must be a number or an array, got {value!r}"
            ) from None
        if not np.isfinite(number):
            raise ValueError(f"{owner} fails: {name} must be finite, got {number}")
        return number
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{owner} fails: {name} must be a number or an array, got {value!r}"
        ) from None
    if array.ndim == 0:
        return _frozen_array(owner, name, float(array))
    if array.ndim > 2:
        raise ValueError(
            f"{owner} fails: {name} must be a number, a vector or a matrix, got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{owner} fails: {name} must be finite")
    array.setflags(write=False)
    return array


def _same(a: Weight, b: Weight) -> bool:
    if a is None or b is None:
        return a is b
    return bool(np.shape(a) == np.shape(b) and np.array_equal(a, b))


def _weight_matrix(
    owner: str, name: str, value: Weight, size: int, default: float
) -> npt.NDArray[np.float64]:
    """Q or R for a robot: None -> default I, else the control layer's expansion of a number
    (times I), a diagonal or a matrix (C++ expand_weight, which also reads scenario files)."""
    given = default if value is None else value
    return _core.expand_weight(np.asarray(given, dtype=float), size, f"{owner} fails: {name}")


def _gain_vector(
    owner: str, name: str, value: Weight, size: int, default: float
) -> npt.NDArray[np.float64]:
    """kp or kd for a robot: None -> default for every coordinate, else C++ expand_gains."""
    given = default if value is None else value
    return _core.expand_gains(np.asarray(given, dtype=float), size, f"{owner} fails: {name}")


class Controller:
    """Base of the controller descriptions (see the module docstring)."""

    #: The C++ controller's name.
    kind: ClassVar[str] = ""

    def core_settings(self, robot: _RobotSizes) -> Dict[str, Any]:  # pragma: no cover - overridden
        """The settings the C++ core needs, sized for `robot`."""
        raise NotImplementedError


_ANTI_WINDUP = ("conditional", "none")


@dataclass(frozen=True)
class IntegralAction:
    """Integral action of an SDRE/LQR (docs/controllers.md, "Integral action").

    The state is augmented with ``z' = X_i - X_d,i`` for the chosen coordinates and the gain
    computed for the augmented pair (``2n + k`` states): ``tau = tau_ff - K_x e - K_i z``.

    Parameters
    ----------
    coordinates : sequence of str, optional
        ``"<body>.<x|y|z|psi|theta|phi>"`` with the robot's body names; empty (default): the
        end-effector's x, y, z.
    weights : float or sequence of float, optional
        Weight of each integral state in the augmented Q (one number for all, or one per
        coordinate), > 0 (a zero weight leaves the integral out of the cost, and the augmented
        CARE has no stabilising solution). Default ``DEFAULT_INTEGRAL_WEIGHT`` (2e4).
    anti_windup : str
        ``"conditional"`` (default: the integral is held while any motor's command is beyond
        its torque-speed envelope at the measured speeds) or ``"none"``.
    """

    coordinates: Sequence[str] = ()
    weights: Union[None, float, Sequence[float]] = None
    anti_windup: str = "conditional"

    def __post_init__(self) -> None:
        if isinstance(self.coordinates, str) or not all(
            isinstance(c, str) for c in self.coordinates
        ):
            raise ValueError(
                "IntegralAction fails: coordinates must be a sequence of names such as 'C.x', "
                f"got {self.coordinates!r}"
            )
        object.__setattr__(self, "coordinates", tuple(self.coordinates))
        weights = self.weights
        if weights is not None:
            try:
                values = np.atleast_1d(np.asarray(weights, dtype=float))
            except (TypeError, ValueError):
                raise ValueError(
                    f"IntegralAction fails: weights must be numbers, got {weights!r}"
                ) from None
            if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
                raise ValueError(
                    f"IntegralAction fails: weights must be finite numbers > 0, got {weights!r}"
                )
            if not np.all(values > 0):
                # A zero weight leaves the integral out of the cost: its mode at 0 is then not
                # detectable and the augmented CARE has no stabilising solution (the run would
                # fail at its first gain with a CARE message that names no weight).
                raise ValueError(
                    "IntegralAction fails: weights must be finite numbers > 0 (a zero weight "
                    "leaves the integral out of the cost: no stabilising gain), got "
                    f"{weights!r}"
                )
            stored: Union[float, Tuple[float, ...]] = (
                float(values[0]) if np.ndim(weights) == 0 else tuple(float(v) for v in values)
            )
            object.__setattr__(self, "weights", stored)
        if self.anti_windup not in _ANTI_WINDUP:
            raise ValueError(
                f"IntegralAction fails: anti_windup must be one of {_ANTI_WINDUP}, "
                f"got {self.anti_windup!r}"
            )

    def core_settings(self, robot: Any) -> Dict[str, Any]:
        """The settings the C++ core needs, sized for `robot` (a Robot or ``_core.Robot``)."""
        core = getattr(robot, "core", robot)
        k = len(_core.integral_coordinates(core, list(self.coordinates)))
        weights: Optional[npt.NDArray[np.float64]] = None
        if self.weights is not None:  # a number for every coordinate or one each (C++ rule)
            weights = _core.expand_gains(
                np.asarray(self.weights, dtype=float), k, "IntegralAction fails: weights"
            )
        return {
            "coordinates": list(self.coordinates),
            "weights": weights,
            "anti_windup": self.anti_windup,
        }


@dataclass(frozen=True)
class PayloadEstimator:
    """Online payload-mass estimate of an SDRE/LQR (docs/controllers.md, "Payload estimation").

    Recursive least squares with exponential forgetting on the residual of the equations of
    motion; the estimate replaces the model's payload (feedforward, SDRE matrices).

    Parameters
    ----------
    forgetting_time : float
        Time constant of the exponential forgetting [s], > 0. Default 0.1 s.
    prior_weight : float
        Information of the initial estimate (``model_payload``), >= 0 (one update at rest
        adds about ``|g|^2 = 96``). Default 1.
    """

    forgetting_time: float = _core.DEFAULT_ESTIMATOR_FORGETTING_TIME
    prior_weight: float = _core.DEFAULT_ESTIMATOR_PRIOR_WEIGHT

    def __post_init__(self) -> None:
        for name, positive in (("forgetting_time", True), ("prior_weight", False)):
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"PayloadEstimator fails: {name} must be a number") from None
            if not np.isfinite(number) or number < 0 or (positive and number == 0):
                bound = "> 0" if positive else ">= 0"
                raise ValueError(
                    f"PayloadEstimator fails: {name} must be finite and {bound}, got {value!r}"
                )
            object.__setattr__(self, name, number)

    def core_settings(self) -> Dict[str, Any]:
        """The settings the C++ core needs."""
        return {"forgetting_time": self.forgetting_time, "prior_weight": self.prior_weight}


@dataclass(frozen=True, eq=False)
class _RiccatiController(Controller):
    Q: WeightLike = None
    R: WeightLike = None
    gravity_factor_min_height: float = _core.DEFAULT_GRAVITY_FACTOR_MIN_HEIGHT
    integral: Optional[IntegralAction] = None
    estimator: Optional[PayloadEstimator] = None

    def __post_init__(self) -> None:
        owner = type(self).__name__
        if self.integral is not None and not isinstance(self.integral, IntegralAction):
            raise ValueError(
                f"{owner} fails: integral must be an IntegralAction or None, "
                f"got {type(self.integral).__name__}"
            )
        if self.estimator is not None and not isinstance(self.estimator, PayloadEstimator):
            raise ValueError(
                f"{owner} fails: estimator must be a PayloadEstimator or None, "
                f"got {type(self.estimator).__name__}"
            )
        object.__setattr__(self, "Q", _frozen_array(owner, "Q", self.Q))
        object.__setattr__(self, "R", _frozen_array(owner, "R", self.R))
        try:
            height = float(self.gravity_factor_min_height)
        except (TypeError, ValueError):
            raise ValueError(f"{owner} fails: gravity_factor_min_height must be a number") from None
        if not (np.isfinite(height) and height >= 0.0):
            raise ValueError(
                f"{owner} fails: gravity_factor_min_height must be finite and >= 0, got {height}"
            )
        object.__setattr__(self, "gravity_factor_min_height", height)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, _RiccatiController)
            and type(other) is type(self)
            and _same(_stored(self.Q), _stored(other.Q))
            and _same(_stored(self.R), _stored(other.R))
            and self.gravity_factor_min_height == other.gravity_factor_min_height
            and self.integral == other.integral
            and self.estimator == other.estimator
        )

    # Unhashable: the weights are arrays (eq=False keeps dataclass from setting this itself).
    __hash__ = None  # type: ignore[assignment]

    def state_weight(self, robot: _RobotSizes) -> npt.NDArray[np.float64]:
        """Q (2n x 2n) for `robot`."""
        return _weight_matrix(
            type(self).__name__,
            "Q",
            _stored(self.Q),
            2 * robot.num_coordinates,
            DEFAULT_STATE_WEIGHT,
        )

    def input_weight(self, robot: _RobotSizes) -> npt.NDArray[np.float64]:
        """R (m x m) for `robot`."""
        return _weight_matrix(
            type(self).__name__,
            "R",
            _stored(self.R),
            robot.num_cables,
            DEFAULT_INPUT_WEIGHT,
        )

    def core_settings(self, robot: _RobotSizes) -> Dict[str, Any]:
        settings: Dict[str, Any] = {
            "type": self.kind,
            "Q": self.state_weight(robot),
            "R": self.input_weight(robot),
            "gravity_factor_min_height": self.gravity_factor_min_height,
        }
        # Only when given: without them the settings are exactly today's.
        if self.integral is not None:
            settings["integral"] = self.integral.core_settings(robot)
        if self.estimator is not None:
            settings["estimator"] = self.estimator.core_settings()
        return settings


@dataclass(frozen=True, eq=False)
class SDRE(_RiccatiController):
    """State-dependent Riccati equation control (the paper's section 4).

    ``tau = tau_ff - K(x) (x - x_d)`` with ``K = R^-1 B(x)^T P(x)``, ``P(x)`` the stabilising
    CARE solution for the state-dependent pair ``(A(x), B(x))`` of the controller's model at
    the current state, re-solved at every gain update (``gain_rate``; warm-started).

    Parameters
    ----------
    Q : float or array_like, optional
        State weight: a number (times I), a diagonal (2n,) or a matrix (2n, 2n), symmetric
        positive semi-definite. Default ``100 I`` (the paper's).
    R : float or array_like, optional
        Input weight: a number, a diagonal (m,) or a matrix (m, m), symmetric positive
        definite. Default ``0.1 I``.
    gravity_factor_min_height : float, optional
        The gravity factor ``G_ii = D_i / X_i`` of ``A(x)`` is left out where
        ``|X_i|`` is below this [m] (it grows without bound at ``X_i = 0``). Default 0.01 m.
    integral : IntegralAction, optional
        Integral action (the augmented CARE, ``2n + k`` states). Default none.
    estimator : PayloadEstimator, optional
        Online payload estimate fed to the controller's model. Default none.
    """

    kind: ClassVar[str] = "sdre"


@dataclass(frozen=True, eq=False)
class LQR(_RiccatiController):
    """The SDRE's law with the gain computed once, at the robot's home pose ``[X_home; 0]``.

    Parameters are those of :class:`SDRE`.
    """

    kind: ClassVar[str] = "lqr"


@dataclass(frozen=True)
class OpenLoop(Controller):
    """Feedforward only: ``tau = tau_ff(t)``, the inverse dynamics of the desired motion."""

    kind: ClassVar[str] = "open_loop"

    def core_settings(self, robot: _RobotSizes) -> Dict[str, Any]:
        """The settings dict the C++ controller factory takes (no gains: feedforward only)."""
        return {"type": self.kind}


@dataclass(frozen=True, eq=False)
class ComputedTorque(Controller):
    """Computed torque: PD on the error through the inverse dynamics.

    ``X''_cmd = X''_d + Kd (X'_d - X') + Kp (X_d - X)``; ``tau`` is the inverse dynamics of
    ``X''_cmd`` at the current state with the controller's model. With an exact model each
    coordinate's error obeys ``e'' + Kd e' + Kp e = 0``.

    Parameters
    ----------
    kp, kd : float or array_like (n,), optional
        Diagonal gains [1/s^2] and [1/s], >= 0. Defaults ``w^2`` and ``2 w`` with
        ``w = 50 rad/s`` (critically damped, time constant 20 ms).
    """

    kind: ClassVar[str] = "computed_torque"
    kp: WeightLike = None
    kd: WeightLike = None

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            value = _frozen_array("ComputedTorque", name, getattr(self, name))
            if isinstance(value, np.ndarray) and value.ndim != 1:
                raise ValueError(
                    f"ComputedTorque fails: {name} must be a number or a vector, got shape {value.shape}"
                )
            if value is not None and np.any(np.asarray(value) < 0):
                raise ValueError(f"ComputedTorque fails: {name} must be >= 0")
            object.__setattr__(self, name, value)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, ComputedTorque)
            and type(other) is type(self)
            and _same(_stored(self.kp), _stored(other.kp))
            and _same(_stored(self.kd), _stored(other.kd))
        )

    # Unhashable: the gains are arrays (eq=False keeps dataclass from setting this itself).
    __hash__ = None  # type: ignore[assignment]

    def core_settings(self, robot: _RobotSizes) -> Dict[str, Any]:
        """The settings dict the C++ controller factory takes: ``kp`` [1/s^2] and ``kd``
        [1/s] per coordinate."""
        w = DEFAULT_COMPUTED_TORQUE_FREQUENCY
        n = robot.num_coordinates
        return {
            "type": self.kind,
            "kp": _gain_vector("ComputedTorque", "kp", _stored(self.kp), n, w * w),
            "kd": _gain_vector("ComputedTorque", "kd", _stored(self.kd), n, 2.0 * w),
        }


_BY_NAME: Dict[str, type[Controller]] = {
    "sdre": SDRE,
    "lqr": LQR,
    "open_loop": OpenLoop,
    "computed_torque": ComputedTorque,
}

#: The controller names :func:`as_controller` takes (the command line's ``--controller``, the
#: study files' ``type``): the one list of them.
CONTROLLER_NAMES: Tuple[str, ...] = tuple(_BY_NAME)


def as_controller(controller: Union[str, Controller]) -> Controller:
    """A controller description from a name (its defaults) or a description.

    Raises
    ------
    ValueError
        For an unknown name or another type.
    """
    if isinstance(controller, Controller):
        return controller
    if isinstance(controller, str):
        try:
            return _BY_NAME[controller]()
        except KeyError:
            raise ValueError(
                f"simulate fails: controller must be one of {sorted(_BY_NAME)} or a "
                f"controller object, got {controller!r}"
            ) from None
    raise ValueError(
        f"simulate fails: controller must be a name or a controller object "
        f"(cablerobot.SDRE(), ...), got {type(controller).__name__}"
    )
