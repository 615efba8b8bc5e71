"""Closed-loop simulation of a cable robot (C++ with SUNDIALS CVODE, the GIL released).

>>> import cablerobot
>>> robot = cablerobot.load_robot("dual_stage")
>>> result = cablerobot.simulate(robot, cablerobot.paper_path(), "sdre", payload=0.5,
...                              duration=0.05)
>>> bool(result.summary.max_position_error.value < 1e-3)
True

The plant ``Mt X'' + Nt X' + h + D = -L^T diag(1/r) tau`` carries ``payload``; the
controller's model assumes ``model_payload``. Timing (docs/simulation.md):

- ``"continuous"`` (default): the feedback is evaluated from the current state inside the
  ODE right-hand side; the SDRE gain is re-solved every ``1/gain_rate`` s and held.
- ``"exact"``: the gain is re-solved at every right-hand-side evaluation (reference; slow).
- ``"sampled"``: torques computed every ``1/control_rate`` s and held (zero-order hold); a
  loop that is unstable at that rate raises :class:`~cablerobot.errors.SimulationError` with its spectral radius.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Protocol, Tuple, Union

import numpy as np
import numpy.typing as npt

from cablerobot import _core
from cablerobot._inputs import real_array, real_number
from cablerobot._outputs import atomic_output
from cablerobot.constraints import ConstraintSet
from cablerobot.controllers import Controller, as_controller
from cablerobot.run_settings import settings_from_fields
from cablerobot.trajectories import Trajectory, _core_robot, as_core_trajectory

__all__ = [
    "simulate",
    "SimulationResult",
    "SimulationError",
    "sdre_matrices",
    "sample_torque_limits",
    "sample_commanded_torques",
    "TIMINGS",
]

import json

from cablerobot.errors import SimulationError

#: The timing settings of :func:`simulate`.
TIMINGS: Tuple[str, ...] = tuple(_core.TimingMode.__members__)

PathLike = Union[str, "os.PathLike[str]"]

_ARRAYS = (
    "t",
    "X",
    "Xd",
    "X_desired",
    "torques",
    "tensions",
    "motor_speeds",
    "torque_margin",
    "min_tension",
    "min_tension_cable",
    "min_cable_distance",
    "cable_pair",
    "position_error",
    "torque_clipping",
)


@dataclass(eq=False)
class SimulationResult:
    """The samples and summary of one run of :func:`simulate` (N samples, n coordinates,
    m cables).

    Attributes
    ----------
    t : ndarray (N,)
        Sample times [s] (every ``output_dt``, and the end).
    X, Xd, X_desired : ndarray (N, n)
        Coordinates, velocities and desired coordinates.
    torques : ndarray (N, m)
        Motor torques applied at the sample [N m] (right-continuous at gain updates and
        control samples).
    tensions : ndarray (N, m)
        ``T = (tau - j beta'' - c beta') / r`` with ``beta''`` from the plant's ``X''`` [N].
    motor_speeds : ndarray (N, m)
        ``beta' = -(L X') / r`` [rad/s].
    torque_margin : ndarray (N, m)
        ``tau_s (1 - |beta'| / omega_0) - |tau|`` [N m]; negative = outside the torque-speed
        envelope.
    min_tension : ndarray (N,)
        Smallest tension [N]; ``min_tension_cable`` (N,) says which cable.
    min_cable_distance : ndarray (N,)
        Smallest distance between cable segments that share no waypoint [m] (inf if no
        pair); ``cable_pair`` (N, 2) the cables of that pair.
    position_error : ndarray (N,)
        ``||p_C - p_C,desired||`` of the end-effector body [m].
    torque_clipping : ndarray (N, m)
        Commanded minus applied torque [N m] with ``saturate_motors=True`` (zero otherwise):
        ``torques`` are then the applied torques, inside the envelope, and this is what the
        motors could not deliver (summarised in ``torque_clipping_summary``).
    stopped_early : bool
        ``stop_on_violation`` ended the run before its end.
    violation : _core.LimitViolation or None
        The first sample that broke an active constraint: ``constraint``, ``limit`` (the
        limit's name: ``"torque_envelope"``, ``"max_tracking_error"``, ``"min_tension"``,
        ``"min_cable_distance"``), ``time``, ``value``, ``limit_value``, ``index`` (motor or
        cable) and ``index2`` (the second cable of a pair).
    summary : _core.RunSummary
        Worst value of each monitor and when (each a :class:`_core.WorstSample` ``value``,
        ``time``, ``index``, ``index2``): ``max_position_error``, ``min_torque_margin`` (index:
        the motor), ``min_tension`` (the cable), ``min_cable_distance`` (the two cables),
        ``max_abs_torque`` (the motor). Cable names: ``robot.cable_names[index]``.
    gain_update_time_us, feedback_time_us : _core.TimingStatistics
        Compute time per gain update (state-dependent matrices + warm CARE) and per feedback
        evaluation: ``count``, ``median_us``, ``p99_us``, ``max_us``, ``mean_us``.
    controller_diagnostics : _core.ControllerDiagnostics
        ``gain_updates``, ``care_fallbacks``, ``care_iterations``, ``max_care_residual``,
        ``gravity_terms_dropped``, ``gain_solves_skipped`` (updates that kept the previous
        CARE solution, `gain_tolerance`), ``max_skip_error_estimate``.
    integrator : _core.CvodeStatistics
        CVODE's counters (steps, right-hand sides, Jacobians, reinitialisations, ...).
    torque_clipping_summary : _core.TorqueClippingSummary
        ``saturate_motors``: ``max`` (a :class:`_core.WorstSample`: the largest
        ``|commanded - applied|`` [N m], when, ``index`` the motor, -1 if none),
        ``clipped_samples`` (output samples with some motor clipped) and ``first_time`` (the
        first of them, -1 if none).
    max_spectral_radius : float
        Sampled timing: the largest spectral radius of the linearised ZOH loop seen (else 0).
    wall_time_s : float
        Wall time of the run in C++ [s].
    columns : tuple of str
        Column names of :meth:`table` and :meth:`save_csv` (the same as the executable's CSV).
    settings : dict
        What was run: robot (name, ``robot_source`` and the robot file's text
        ``robot_toml``), controller, timing, payloads, rates, tolerances, the active
        constraints and their limits.
    constraint_reports : tuple of _core.ConstraintReport
        Per constraint (torque, accuracy, tension, interference; active or not): the worst
        value with time and index, the first violation and the margin at each sample, against
        the run's limits (:func:`cablerobot.check_constraints` converts them). Not stored by
        :meth:`save_npz` (recomputed from the samples when needed).
    """

    t: np.ndarray
    X: np.ndarray
    Xd: np.ndarray
    X_desired: np.ndarray
    torques: np.ndarray
    tensions: np.ndarray
    motor_speeds: np.ndarray
    torque_margin: np.ndarray
    min_tension: np.ndarray
    min_tension_cable: np.ndarray
    min_cable_distance: np.ndarray
    cable_pair: np.ndarray
    position_error: np.ndarray
    torque_clipping: np.ndarray
    stopped_early: bool
    violation: Optional[_core.LimitViolation]
    summary: _core.RunSummary
    gain_update_time_us: _core.TimingStatistics
    feedback_time_us: _core.TimingStatistics
    controller_diagnostics: _core.ControllerDiagnostics
    integrator: _core.CvodeStatistics
    torque_clipping_summary: _core.TorqueClippingSummary
    max_spectral_radius: float
    wall_time_s: float
    columns: Tuple[str, ...]
    settings: Dict[str, Any] = field(default_factory=dict)
    constraint_reports: Tuple[_core.ConstraintReport, ...] = field(default=(), repr=False)

    def table(self) -> np.ndarray:
        """The samples as one (N, len(columns)) array, in the order of ``columns``."""
        parts = [
            self.t[:, None],
            self.X,
            self.Xd,
            self.X_desired,
            self.torques,
            self.tensions,
            self.motor_speeds,
            self.torque_margin,
            self.min_tension[:, None],
            self.min_tension_cable[:, None].astype(float),
            self.min_cable_distance[:, None],
            self.cable_pair.astype(float),
            self.position_error[:, None],
        ]
        # torque_clipping is left out: the table keeps the executable's CSV layout.
        return np.hstack(parts)

    def save_csv(self, path: PathLike) -> None:
        """Writes the samples as CSV: a header row of ``columns``, values with 17
        significant digits (the executable ``cablerobot-run`` writes the same format)."""
        # The layout and the quoting (RFC 4180) are the C++ writer's, the one definition.
        _core._write_csv(os.fspath(path), list(self.columns), self.table())

    def save_npz(self, path: PathLike) -> None:
        """Writes every array, the summary and the settings to a ``.npz`` file (read it back
        with :meth:`load_npz`)."""
        meta = {
            name: getattr(self, name)
            for name in (
                "stopped_early",
                "violation",
                "summary",
                "gain_update_time_us",
                "feedback_time_us",
                "controller_diagnostics",
                "integrator",
                "torque_clipping_summary",
                "max_spectral_radius",
                "wall_time_s",
                "settings",
            )
        }
        meta["columns"] = list(self.columns)
        # Written to exactly `path` (np.savez would append ".npz" to a path without it),
        # atomically.
        with atomic_output(path, "save_npz") as out:
            np.savez(
                out,
                **{name: getattr(self, name) for name in _ARRAYS},
                meta=np.array(json.dumps(meta, default=_json_default)),
            )

    @classmethod
    def load_npz(cls, path: PathLike) -> "SimulationResult":
        """Reads a file written by :meth:`save_npz`."""
        with np.load(path, allow_pickle=False) as data:
            # Any: the fields differ in type; the constructor checks them by name.
            arrays: Dict[str, Any] = {
                name: np.array(data[name]) for name in _ARRAYS if name in data.files
            }
            meta = json.loads(str(data["meta"]))
        if "torque_clipping" not in arrays:  # written before the plant options
            arrays["torque_clipping"] = np.zeros_like(arrays["torques"])
        no_clipping_summary = "torque_clipping_summary" not in meta
        meta.setdefault("torque_clipping_summary", None)
        meta["columns"] = tuple(meta["columns"])
        # The typed values back from their fields (enums by name, nested values as dicts).
        for name, cls_of in _TYPED_META.items():
            if meta[name] is not None:
                meta[name] = cls_of(**meta[name])
        if no_clipping_summary:
            meta["torque_clipping_summary"] = _core.TorqueClippingSummary()
        return cls(**arrays, **meta)


#: The typed values of a result, as :meth:`SimulationResult.save_npz` stores their fields.
_TYPED_META = {
    "violation": _core.LimitViolation,
    "summary": _core.RunSummary,
    "gain_update_time_us": _core.TimingStatistics,
    "feedback_time_us": _core.TimingStatistics,
    "controller_diagnostics": _core.ControllerDiagnostics,
    "integrator": _core.CvodeStatistics,
    "torque_clipping_summary": _core.TorqueClippingSummary,
}


class TorqueSamples(Protocol):
    """A recorded run's torques and torque margins (N, m), e.g. a :class:`SimulationResult`."""

    @property
    def torques(self) -> npt.ArrayLike:
        """Motor torques per sample (N, m) [N m]."""

    @property
    def torque_margin(self) -> npt.ArrayLike:
        """Envelope minus ``|torque|`` per sample and motor (N, m) [N m]."""


def sample_torque_limits(result: TorqueSamples) -> npt.NDArray[np.float64]:
    """The torque-speed envelope per sample and motor (N, m) [N m] as the run applied it: the
    model's ``Robot.torque_limits`` at the sample's motor speeds, recovered from the recorded
    ``torque_margin + |torques|`` (works for any result with those two arrays)."""
    margin = np.asarray(result.torque_margin, dtype=np.float64)
    return margin + np.abs(np.asarray(result.torques, dtype=np.float64))


def sample_commanded_torques(result: TorqueSamples) -> npt.NDArray[np.float64]:
    """The torques the controller asked for per sample and motor (N, m) [N m]: the applied
    ``torques`` plus what saturating motors clipped (``torque_clipping``, commanded minus
    applied: zero with ideal motors, and taken as zero for a result without it)."""
    applied = np.asarray(result.torques, dtype=np.float64)
    clipping = getattr(result, "torque_clipping", None)
    if clipping is None:
        return applied
    return applied + np.asarray(clipping, dtype=np.float64)


def _json_default(value: Any) -> Any:
    if hasattr(value, "_fields"):  # a bound value class: its fields
        return value._asdict()
    if hasattr(type(value), "__members__"):  # a bound enum: its name
        return value.name
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"cannot store {type(value).__name__} in the npz metadata")


def _float(name: str, value: Any) -> float:
    return real_number("simulate", name, value)


def simulate(
    robot: Any,
    trajectory: Union[Trajectory, "_core.Trajectory"],
    controller: Union[str, Controller, "_core.ControllerSettings"] = "sdre",
    payload: Optional[float] = None,
    model_payload: Optional[float] = None,
    duration: Optional[float] = None,
    *,
    settings: Optional["_core.SimulationSettings"] = None,
    initial_state: Optional[npt.ArrayLike] = None,
    constraints: Optional["ConstraintSet"] = None,
    model_robot: Any = None,
    **fields: Any,
) -> SimulationResult:
    """Runs the closed loop of `robot` tracking `trajectory` (in C++, GIL released).

    Parameters
    ----------
    robot : Robot
        The plant (and the controller's model, with `model_payload`).
    trajectory : PaperPath or SampledTrajectory
        The desired motion (:func:`cablerobot.paper_path`, :class:`cablerobot.SampledTrajectory`).
    controller : str or controller, optional
        ``"sdre"`` (default), ``"lqr"``, ``"open_loop"``, ``"computed_torque"`` or an
        :class:`~cablerobot.controllers.SDRE`, :class:`~cablerobot.controllers.LQR`,
        :class:`~cablerobot.controllers.OpenLoop`, :class:`~cablerobot.controllers.ComputedTorque`
        object, or the typed C++ settings ``ControllerSettings`` (a scenario's ``controller``,
        :func:`cablerobot.read_scenario`; its model_payload is replaced by `model_payload`).
    payload : float, optional
        The plant's payload on the end-effector [kg]; None: `settings`' (default 0).
    model_payload : float, optional
        The payload the controller's model assumes [kg]; None: the same as `payload`.
    duration : float, optional
        [s]; default the trajectory's duration.
    settings : SimulationSettings, optional
        The run's settings as one value (``cablerobot.SimulationSettings``, what
        :func:`cablerobot.read_scenario` gives as ``scenario.simulation``); the keywords below
        change fields of it. None: the C++ defaults.
    **fields
        Any field of ``SimulationSettings`` by name (the C++ field list,
        cpp/include/cablerobot/simulation/run_settings.hpp; an unknown name is a ValueError
        that lists them); None keeps the field's value. The fields:
    timing : {"continuous", "exact", "sampled"}
        See the module docstring.
    gain_rate : float
        Gain updates per second [Hz] (SDRE; in sampled timing also the rate of the stability
        check of the loop).
    control_rate : float
        Torque samples per second with ``timing="sampled"`` [Hz].
    output_dt : float
        Interval of the recorded samples [s].
    rtol : float
        CVODE's relative tolerance (every state).
    atol : float
        CVODE's absolute tolerance of the coordinates X [m, rad].
    atol_velocity : float, optional
        CVODE's absolute tolerance of the velocities X' [m/s, rad/s]; None: ``atol / 1 ms``
        (a velocity error that small, held over one 1 kHz gain period, moves a coordinate by
        ``atol``; tighter only makes CVODE resolve the tiny fast transients each gain update
        excites, at several times the cost, docs/simulation.md).
    stop_on_violation : bool
        Stop at the first sample that breaks an active constraint (of `constraints`);
        ``result.stopped_early`` says so.
    initial_state : array_like (2n,), optional
        ``x(0) = [X; X']``; default the desired state at t = 0.
    constraints : ConstraintSet, optional
        Which constraints apply (stop the run with `stop_on_violation`, count as
        ``violation``) and their limits; None: all four with the robot file's limits. The run
        reports every constraint (``result.constraint_reports``) whether active or not.
    restart_at_gain_update : bool
        Restart CVODE (CVodeReInit) at every gain update / control sample instead of
        continuing across the jump of the right-hand side (docs/simulation.md: not needed).
    gain_hold : str
        ``"first_order"`` (default): with continuous timing a state-dependent gain (SDRE) is
        extrapolated linearly in time from its last two updates and updated at the
        integrator's steps (at most `gain_rate` times a second, at least every
        `max_gain_interval` s), so CVODE is not stopped at every update; ``"zero_order"``:
        held for ``1/gain_rate`` s, the integrator stopped at every update (the scheme before
        issue 30). Controllers with internal state and noisy runs always run zero-order
        (``settings["gain_hold_used"]`` says which ran). docs/simulation.md "Gain hold".
    max_gain_interval : float
        ``gain_hold="first_order"``: the longest time between two gain updates [s].
    gain_tolerance : float
        Skip a gain update's CARE solve when the previous solution's gain is estimated within
        this relative error of the new gain (its CARE residual for the new state times the
        error per residual measured at the last solve; at most 16 skips in a row); 0
        (default): every update solves. ``controller_diagnostics.gain_solves_skipped``
        counts the skipped solves.
    max_steps : int
        CVODE steps allowed between two stops.
    model_robot : Robot, optional
        The robot the controller's model is built from; None: `robot` itself (then only the
        payload can differ). A plant that differs from the controller's nominal robot in
        masses, inertias, motors or points (an uncertainty study, :mod:`cablerobot.study`)
        passes the nominal robot here. It must have the plant's numbers of bodies and cables.
    saturate_motors : bool
        The motors deliver the commanded torque clipped to the torque-speed envelope
        (``Robot.torque_limits`` at their speeds); ``torque_clipping`` records the rest.
    measurement_noise_position, measurement_noise_velocity : float
        Standard deviations of the Gaussian noise on the coordinates [m, rad] and velocities
        [m/s, rad/s] the controller sees; drawn per control sample (``timing="sampled"``) or
        per gain update (``"continuous"``, held in between); not with ``"exact"``.
    noise_seed : int
        Seed of the run's noise generator (0 to 2**64 - 1): equal seeds, equal runs.
    measurement_delay : float
        The controller sees the state this long ago [s]; ``timing="sampled"`` only, a whole
        number of control periods (with the computation delay at most 50).
    computation_delay : bool
        ``timing="sampled"``: the torque computed at control sample k is applied from k+1.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        Bad arguments (sizes, rates, durations, weights...).
    SimulationError
        CVODE failed (the message says what and at what time), no stabilising gain exists,
        or a sampled loop is unstable at its control rate (the message gives the spectral
        radius).
    """
    core_robot = _core_robot(robot)
    core_model = None if model_robot is None else _core_robot(model_robot)
    if core_model is not None and (
        core_model.num_bodies != core_robot.num_bodies
        or core_model.num_cables != core_robot.num_cables
    ):
        raise ValueError(
            f"simulate fails: model_robot '{core_model.name}' has {core_model.num_bodies} bodies "
            f"and {core_model.num_cables} cables, the plant '{core_robot.name}' has "
            f"{core_robot.num_bodies} bodies and {core_robot.num_cables} cables"
        )
    typed = controller if isinstance(controller, _core.ControllerSettings) else None
    ctrl = None if typed is not None else as_controller(controller)  # type: ignore[arg-type]
    base = settings
    if base is not None and not isinstance(base, _core.SimulationSettings):
        raise ValueError(f"simulate fails: settings must be a SimulationSettings, got {base!r}")
    payload_value = (
        (0.0 if base is None else base.payload) if payload is None else _float("payload", payload)
    )
    # Checked here, before model_payload (which defaults to it) is: the message names payload.
    if not (np.isfinite(payload_value) and payload_value >= 0):
        raise ValueError(f"simulate fails: payload must be a finite mass >= 0 kg, got {payload!r}")
    model_value = payload_value if model_payload is None else _float("model_payload", model_payload)
    core_trajectory = (
        trajectory  # a scenario's C++ trajectory (run_scenario)
        if isinstance(trajectory, _core.Trajectory)
        else as_core_trajectory(trajectory, robot)
    )
    controller_settings: Any
    if ctrl is None:  # a Scenario's typed settings (read_scenario); the value is not changed
        assert typed is not None
        controller_settings = _core.ControllerSettings(**typed._asdict())
        controller_settings.model_payload = model_value
        kind = controller_settings.type.name
    else:
        controller_settings = ctrl.core_settings(core_robot)
        controller_settings["model_payload"] = model_value
        kind = ctrl.kind
    n = core_robot.num_coordinates
    x0: Optional[np.ndarray] = None
    if initial_state is not None:
        x0 = real_array("simulate", "initial_state", initial_state)
        if x0.shape != (2 * n,):
            raise ValueError(
                f"simulate fails: initial_state has shape {x0.shape}, expected ({2 * n},)"
            )
    if constraints is None and base is None:
        constraints = ConstraintSet()
    if constraints is not None and not isinstance(constraints, ConstraintSet):
        raise ValueError(
            f"simulate fails: constraints must be a ConstraintSet or None, got {constraints!r}"
        )
    if duration is not None:
        duration = _float("duration", duration)
        if not duration > 0:
            raise ValueError(f"simulate fails: duration must be > 0 s, got {duration!r}")
    # The one conversion to the C++ settings, by the field list's names (run_settings.py): a
    # new setting of the list is a keyword here without a line (C++ checks the ranges).
    given: Dict[str, Any] = dict(fields)
    given.update(
        payload=payload_value,
        duration=duration,
        initial_state=x0,
        constraints=None if constraints is None else constraints.to_core(),
    )
    settings = settings_from_fields("simulate", given, base, check=False)
    if constraints is None:  # the base's constraints: reported by the same rules
        constraints = ConstraintSet(**settings.constraints._asdict())
    if core_model is None:
        raw = _core._simulate(core_robot, core_trajectory, controller_settings, settings)
    else:
        raw = _core._simulate_with_model(
            core_robot, core_model, core_trajectory, controller_settings, settings
        )
    record = _settings_record(settings)
    record.update(
        {
            "robot": core_robot.name,
            # the robot file itself, so that a saved run can be drawn (cablerobot animate)
            "robot_source": core_robot.source,
            "robot_toml": core_robot.toml,
            "controller": kind,
            "model_payload": model_value,
            "model_robot": core_robot.name if core_model is None else core_model.name,
            "duration": float(raw["t"][-1]) if len(raw["t"]) else 0.0,
            "atol_velocity": settings.atol_velocity or settings.atol / 1e-3,
            "gain_hold_used": str(raw["gain_hold"]),
            "constraints": constraints.active,
            "limits": constraints.resolved_limits(core_robot),
        }
    )
    return _result_from_core(raw, record)


def _settings_record(settings: "_core.SimulationSettings") -> Dict[str, Any]:
    """The scalar settings of a run by name (enums by their name), for the result's record."""
    record: Dict[str, Any] = {}
    for name in settings._fields:
        value = getattr(settings, name)
        if name in ("initial_state", "constraints"):
            continue
        record[name] = value.name if hasattr(type(value), "__members__") else value
    return record


def _result_from_core(raw: Dict[str, Any], record: Dict[str, Any]) -> SimulationResult:
    # Any: the arrays and the typed values go to the constructor by name.
    arrays: Dict[str, Any] = {key: np.ascontiguousarray(raw[key]) for key in _ARRAYS}
    typed = {key: raw[key] for key in _TYPED_META}  # bound value classes already
    return SimulationResult(
        **arrays,
        **typed,
        stopped_early=bool(raw["stopped_early"]),
        max_spectral_radius=float(raw["max_spectral_radius"]),
        wall_time_s=float(raw["wall_time_s"]),
        columns=tuple(raw["columns"]),
        settings=record,
        constraint_reports=tuple(raw["constraints"]),
    )


def sdre_matrices(
    robot: Any,
    x: npt.ArrayLike,
    payload: float = 0.0,
    gravity_factor_min_height: float = _core.DEFAULT_GRAVITY_FACTOR_MIN_HEIGHT,
) -> Tuple[np.ndarray, np.ndarray]:
    """The SDRE's state-dependent pair ``(A(x), B(x))`` (docs/controllers.md).

    ``A = [[0, I], [-Mt^-1 G(X), -Mt^-1 (Nt + C(X, X'))]]``,
    ``B = [[0], [-Mt^-1 L^T diag(1/r)]]`` at ``x = [X; X']`` with `payload` kg.

    Parameters
    ----------
    robot : Robot
    x : array_like (2n,)
    payload : float
    gravity_factor_min_height : float
        ``G_ii = D_i / X_i`` is left out where ``|X_i|`` is below this [m].

    Returns
    -------
    A : ndarray (2n, 2n)
    B : ndarray (2n, m)
    """
    core_robot = _core_robot(robot)
    state = np.asarray(x, dtype=float)
    n = core_robot.num_coordinates
    if state.shape != (2 * n,):
        raise ValueError(f"sdre_matrices fails: x has shape {state.shape}, expected ({2 * n},)")
    A, B = _core.sdre_matrices(
        core_robot,
        state,
        _float("payload", payload),
        _float("gravity_factor_min_height", gravity_factor_min_height),
    )
    return np.ascontiguousarray(A), np.ascontiguousarray(B)
