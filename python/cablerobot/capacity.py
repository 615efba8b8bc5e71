"""The load capacity of a desired path in closed form (C++ ``path_capacity``; docs/capacity.md).

Along a desired trajectory the inverse dynamics is affine in the payload ``m``:
``tau(m) = tau0 + m tau1``, ``T(m) = T0 + m T1``, and the torque-speed envelope depends on the
motor speed, which the payload does not change along a desired motion. The largest payload
that keeps ``|tau_i| <= env_i`` and ``T_i >= T_min`` at every sample is therefore a minimum of
closed-form bounds. It is the capacity of a controller that tracks the path exactly (the SDRE
that knows the payload comes within a fraction of a percent of it); interference and the
accuracy bound do not depend on the payload in this picture and are reported as path
feasibility.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

import numpy as np

from cablerobot import _core
from cablerobot.trajectories import as_core_trajectory

__all__ = ["CapacityBinding", "CapacityMargins", "PathCapacity", "path_capacity"]


@dataclass(frozen=True)
class CapacityBinding:
    """The constraint that sets a path capacity.

    ``constraint`` is ``"torque"`` or ``"tension"`` (``""`` when nothing binds); ``index`` the
    motor/cable (file order from 0) and ``name`` its cable name; ``time`` the sample [s];
    ``side`` +1 when the torque reaches ``+env`` (the motor pulls its hardest), -1 when it
    reaches ``-env`` or a tension falls to T_min; ``value_at_zero`` and ``slope`` the affine
    coefficients (``tau0`` [N m], ``tau1`` [N m/kg], or ``T0`` [N], ``T1`` [N/kg]) and ``limit``
    the limit reached (the signed envelope [N m] or T_min [N]).
    """

    constraint: str
    index: int
    name: str
    time: float
    side: int
    value_at_zero: float
    slope: float
    limit: float

    def describe(self) -> str:
        """One line: which constraint binds, where (motor or cable) and when [s]."""
        if not self.constraint:
            return "nothing binds"
        if self.constraint == "torque":
            which = "+envelope" if self.side > 0 else "-envelope"
            return (
                f"torque: motor {self.index} ({self.name}) reaches {which} {self.limit:.4g} N m "
                f"at t = {self.time:.3f} s (tau = {self.value_at_zero:.4g} + "
                f"{self.slope:.4g} m N m)"
            )
        return (
            f"tension: cable {self.index} ({self.name}) falls to T_min = {self.limit:.4g} N at "
            f"t = {self.time:.3f} s (T = {self.value_at_zero:.4g} + {self.slope:.4g} m N)"
        )


@dataclass(frozen=True, eq=False)
class CapacityMargins:
    """Per-sample quantities at the capacity (``path_capacity(..., margins=True)``).

    ``t`` (N,) [s]; ``torque_margin = env - |tau|`` [N m] and ``tension_margin = T - T_min`` [N]
    at the capacity payload (N, m); the affine coefficients ``torque0``, ``torque_slope``,
    ``tension0``, ``tension_slope`` and the envelope ``envelope`` (N, m); ``cable_distance``
    the closest cable pair at each sample [m] (N,).
    """

    t: np.ndarray
    torque_margin: np.ndarray
    tension_margin: np.ndarray
    torque0: np.ndarray
    torque_slope: np.ndarray
    tension0: np.ndarray
    tension_slope: np.ndarray
    envelope: np.ndarray
    cable_distance: np.ndarray

    def torque_margin_at(self, payload: float) -> np.ndarray:
        """``env - |tau0 + payload tau1|`` [N m] (N, m)."""
        return np.asarray(
            self.envelope - np.abs(self.torque0 + payload * self.torque_slope), dtype=float
        )


@dataclass(frozen=True, eq=False)
class PathCapacity:
    """Result of :func:`path_capacity`.

    ``status``: ``"bounded"`` (``binding`` says which constraint), ``"unbounded"`` (no
    constraint tightens with the payload; ``payload_kg = inf``) or ``"infeasible_at_zero"``
    (``payload_kg = 0``, ``binding`` the first constraint broken without payload).
    ``path_feasible`` is True when the path is admissible whatever the payload: nothing broken
    without payload and no two cables closer than ``min_cable_distance_limit``. The accuracy
    bound does not apply: a perfectly tracking controller has no error.
    """

    status: str
    payload_kg: float
    binding: CapacityBinding
    samples: int
    samples_evaluated: int
    min_cable_distance: float
    min_cable_distance_time: float
    cable_pair: Tuple[str, str]
    min_cable_distance_limit: float
    min_tension_limit: float
    interference_ok: bool
    max_speed_ratio: float
    min_lengths: np.ndarray
    max_lengths: np.ndarray
    margins: Optional[CapacityMargins]
    binding_bound_kg: float = math.nan

    @property
    def path_feasible(self) -> bool:
        """Whether the path is feasible at all (no cable interference, and feasible without payload)."""
        return self.interference_ok and self.status != "infeasible_at_zero"

    def describe(self) -> str:
        """One line: the capacity [kg] (or why there is none) and what binds."""
        head = {
            "bounded": f"capacity {self.payload_kg:.4f} kg",
            "unbounded": "capacity unbounded",
            "infeasible_at_zero": "infeasible without payload",
        }[self.status]
        clearance = (
            f"closest cables {self.cable_pair[0]}/{self.cable_pair[1]} "
            f"{1e3 * self.min_cable_distance:.2f} mm at t = {self.min_cable_distance_time:.3f} s "
            f"(d_min {1e3 * self.min_cable_distance_limit:.2f} mm"
            + ("" if self.interference_ok else ", VIOLATED")
            + ")"
        )
        return f"{head}; {self.binding.describe()}; {clearance}"

    def to_dict(self) -> Dict[str, Any]:
        """The result as JSON-ready types (an unbounded capacity as None)."""
        return {
            "status": self.status,
            "payload_kg": self.payload_kg if math.isfinite(self.payload_kg) else None,
            "binding": {
                "constraint": self.binding.constraint,
                "index": self.binding.index,
                "name": self.binding.name,
                "time": self.binding.time,
                "side": self.binding.side,
                "value_at_zero": self.binding.value_at_zero,
                "slope": self.binding.slope,
                "limit": self.binding.limit,
            },
            "path_feasible": self.path_feasible,
            "min_cable_distance": self.min_cable_distance,
            "min_cable_distance_time": self.min_cable_distance_time,
            "cable_pair": list(self.cable_pair),
            "max_speed_ratio": self.max_speed_ratio,
            "samples": self.samples,
            "samples_evaluated": self.samples_evaluated,
        }


def _number(name: str, value: Any, minimum: Optional[float] = None, strict: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"path_capacity fails: {name} must be a number, got {value!r}") from None
    bad = not math.isfinite(x) or (
        minimum is not None and (x <= minimum if strict else x < minimum)
    )
    if bad:
        relation = ">" if strict else ">="
        expected = "finite" if minimum is None else f"finite and {relation} {minimum:g}"
        raise ValueError(f"path_capacity fails: {name} must be {expected}, got {value!r}")
    return x


def path_capacity(
    robot: Any,
    trajectory: Any,
    *,
    sample_dt: float = 1e-3,
    duration: Optional[float] = None,
    stride: int = 20,
    refine_fraction: float = 0.05,
    binding_tolerance: float = 0.01,
    torque: bool = True,
    tension: bool = True,
    min_tension: Optional[float] = None,
    min_cable_distance: Optional[float] = None,
    margins: bool = False,
) -> PathCapacity:
    """The largest payload a perfectly tracking controller carries along `trajectory`.

    Parameters
    ----------
    robot : Robot
    trajectory : trajectory description
        E.g. ``cablerobot.paper_path(...)`` or a :class:`~cablerobot.SampledTrajectory`.
    sample_dt : float
        Constraint samples every `sample_dt` [s] and the end (a closed-loop run's
        ``output_dt``, default 1 ms).
    duration : float, optional
        [s]; default: the trajectory's.
    stride : int
        Screen every `stride`-th sample, then evaluate every sample around the local minima
        of the bound within `refine_fraction` of the best (1: every sample).
    binding_tolerance : float
        [kg] ``binding`` is the constraint broken first in time at capacity + this (the DLCC
        search's rule, whose binding constraint comes from a run at most one tolerance above
        the capacity); 0: the sample with the smallest bound.
    torque, tension : bool
        Which payload-dependent constraints apply.
    min_tension, min_cable_distance : float, optional
        T_min [N] and d_min [m]; default: the robot's limits.
    margins : bool
        Record :class:`CapacityMargins` (evaluates every sample).

    Raises
    ------
    ValueError
        Bad arguments (named).
    RuntimeError
        The model cannot be evaluated along the path (the message gives the time).
    """
    core_robot = robot.core if hasattr(robot, "core") else robot
    if not isinstance(core_robot, _core.Robot):
        raise ValueError(f"path_capacity fails: expected a cablerobot.Robot, got {robot!r}")
    dt = _number("sample_dt", sample_dt, 0.0, strict=True)
    T = -1.0 if duration is None else _number("duration", duration, 0.0, strict=True)
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"path_capacity fails: stride must be an integer >= 1, got {stride!r}")
    frac = _number("refine_fraction", refine_fraction, 0.0)
    btol = _number("binding_tolerance", binding_tolerance, 0.0)
    t_min = math.nan if min_tension is None else _number("min_tension", min_tension)
    d_min = (
        math.nan
        if min_cable_distance is None
        else _number("min_cable_distance", min_cable_distance, 0.0)
    )
    for name, flag in (("torque", torque), ("tension", tension), ("margins", margins)):
        if not isinstance(flag, (bool, np.bool_)):
            raise ValueError(f"path_capacity fails: {name} must be True or False, got {flag!r}")
    core_trajectory = as_core_trajectory(trajectory, robot)
    r = _core._path_capacity(
        core_robot,
        core_trajectory,
        dt,
        T,
        int(stride),
        frac,
        btol,
        bool(torque),
        bool(tension),
        t_min,
        d_min,
        bool(margins),
    )
    names = list(robot.cable_names) if hasattr(robot, "cable_names") else []

    def cable_name(i: int) -> str:
        return names[i] if 0 <= i < len(names) else ""

    b = r.binding
    binding = CapacityBinding(
        constraint=b.constraint,
        index=int(b.index),
        name=cable_name(b.index),
        time=float(b.time),
        side=int(b.side),
        value_at_zero=float(b.value_at_zero),
        slope=float(b.slope),
        limit=float(b.limit),
    )
    recorded = None
    if margins:

        def frozen(a: Any) -> np.ndarray:
            out = np.array(a, dtype=float)
            out.setflags(write=False)
            return out

        # The C++ result's arrays of the same names (the dataclass's fields are the list).
        recorded = CapacityMargins(
            **{f.name: frozen(getattr(r, f.name)) for f in dataclasses.fields(CapacityMargins)}
        )
    return PathCapacity(
        status=str(r.status),
        payload_kg=float(r.payload),
        binding=binding,
        samples=int(r.samples),
        samples_evaluated=int(r.samples_evaluated),
        min_cable_distance=float(r.min_cable_distance),
        min_cable_distance_time=float(r.min_cable_distance_time),
        cable_pair=(cable_name(r.cable_a), cable_name(r.cable_b)),
        min_cable_distance_limit=float(r.min_cable_distance_limit),
        min_tension_limit=float(r.min_tension_limit),
        interference_ok=bool(r.interference_ok),
        max_speed_ratio=float(r.max_speed_ratio),
        min_lengths=np.array(r.min_lengths, dtype=float),
        max_lengths=np.array(r.max_lengths, dtype=float),
        margins=recorded,
        binding_bound_kg=float(r.binding_bound),
    )


def dlcc_first_guess(robot: Any, trajectory: Any, settings: Any) -> Optional[float]:
    """The DLCC search's first guess from the closed-form capacity, or None where it does not
    apply: the controller's model does not know the payload (``settings.model_payload`` set:
    then the accuracy bound, which a perfectly tracking controller never meets, decides), no
    payload-dependent constraint is active, or the capacity is unbounded or zero. The search
    stays correct either way: a wrong guess only costs runs.

    With saturating motors (``settings.simulation.saturate_motors``) the torque bound is kept
    although the torque constraint is off: it is the payload at which the first motor starts to
    clip. Below it the saturating plant applies what an ideal one would (the same runs), and
    above it the clipped torques cost accuracy, so the DLCC lies at or above this guess."""
    if settings.model_payload is not None:
        return None
    constraints = settings.constraints
    torque = bool(constraints.torque) or bool(getattr(settings.simulation, "saturating", False))
    if not (torque or constraints.tension):
        return None
    limits = constraints.resolved_limits(robot)
    options = settings.simulation
    try:
        cap = path_capacity(
            robot,
            trajectory,
            sample_dt=options.output_dt if options.output_dt is not None else 1e-3,
            duration=options.duration,
            torque=torque,
            tension=bool(constraints.tension),
            min_tension=limits["min_tension"],
            binding_tolerance=settings.tolerance,
        )
    except (ValueError, RuntimeError):
        return None  # the closed-loop runs report what is wrong with the path
    if cap.status != "bounded" or not cap.payload_kg > 0.0:
        return None
    return cap.payload_kg
