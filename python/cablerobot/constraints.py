"""The constraints of a run: which apply and their limits (:class:`ConstraintSet`), and how a
run fares against each (:class:`ConstraintCheck`, :func:`check_constraints`).

They are defined once, in C++ (``cablerobot::Constraints`` and the simulator's
``ConstraintMonitor``, docs/simulation.md): :class:`ConstraintSet` maps field by field onto
``_core.Constraints``; :func:`~cablerobot.simulation.simulate` records a report per constraint while it runs and, with
``stop_on_violation``, stops on exactly the active set; :func:`check_constraints` converts those
reports (or evaluates stored samples with the same C++ code).

>>> ConstraintSet.only("torque", "tension").active
('torque', 'tension')
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from cablerobot import _core

__all__ = ["CONSTRAINTS", "ConstraintSet", "ConstraintCheck", "check_constraints"]

#: The constraints, in the order they are reported (C++ ``kAllConstraints``).
CONSTRAINTS: Tuple[str, ...] = tuple(c.name for c in _core.Constraint.__members__.values())

_UNITS = {"torque": "N m", "accuracy": "m", "tension": "N", "interference": "m"}
_QUANTITY = {
    "torque": "torque margin",
    "accuracy": "position error",
    "tension": "tension",
    "interference": "cable distance",
}
#: The limit of each constraint that a set may override (the keys of ``Robot.limits``).
LIMIT_OF = {
    "accuracy": "max_tracking_error",
    "tension": "min_tension",
    "interference": "min_cable_distance",
}


@dataclass(frozen=True)
class ConstraintSet:
    """Which constraints apply, and their limits (``_core.Constraints``, field by field).

    Parameters
    ----------
    torque, accuracy, tension, interference : bool
        Whether the torque-speed envelope, the accuracy bound e_w, the positive-tension bound
        T_min and the cable-interference bound d_min apply.
    max_tracking_error : float, optional
        e_w [m]; None takes ``robot.limits["max_tracking_error"]``.
    min_tension : float, optional
        T_min [N]; None takes ``robot.limits["min_tension"]``. May be negative only if
        you mean to allow pushing cables (not physical); the default is the robot's.
    min_cable_distance : float, optional
        d_min [m]; None takes ``robot.limits["min_cable_distance"]``.
    """

    torque: bool = True
    accuracy: bool = True
    tension: bool = True
    interference: bool = True
    max_tracking_error: Optional[float] = None
    min_tension: Optional[float] = None
    min_cable_distance: Optional[float] = None

    def __post_init__(self) -> None:
        for name in CONSTRAINTS:
            if not isinstance(getattr(self, name), bool):
                raise ValueError(
                    f"ConstraintSet fails: {name} must be True or False, got {getattr(self, name)!r}"
                )
        if not any(getattr(self, name) for name in CONSTRAINTS):
            raise ValueError("ConstraintSet fails: at least one constraint must apply, got none")
        for key in LIMIT_OF.values():
            value = getattr(self, key)
            if value is not None and (
                isinstance(value, bool) or not isinstance(value, (int, float, np.number))
            ):
                raise ValueError(f"ConstraintSet fails: {key} must be a number, got {value!r}")
        try:
            self.to_core().validate()
        except ValueError as error:
            raise ValueError(
                str(error).replace("Constraints fails", "ConstraintSet fails")
            ) from None

    @classmethod
    def only(cls, *names: str, **limits: float) -> "ConstraintSet":
        """The set that applies only the named constraints (others off).

        Examples
        --------
        >>> ConstraintSet.only("torque", "tension").active
        ('torque', 'tension')
        """
        unknown = [n for n in names if n not in CONSTRAINTS]
        if unknown:
            raise ValueError(
                f"ConstraintSet.only fails: unknown constraint {unknown[0]!r}, "
                f"expected one of {', '.join(CONSTRAINTS)}"
            )
        flags = {n: (n in names) for n in CONSTRAINTS}
        return cls(**flags, **limits)  # type: ignore[arg-type]

    @property
    def active(self) -> Tuple[str, ...]:
        """Names of the constraints that apply, in :data:`CONSTRAINTS` order."""
        return tuple(n for n in CONSTRAINTS if getattr(self, n))

    def to_core(self, robot: Any = None) -> Any:
        """The C++ ``Constraints``; with ``robot``, its limits resolved against the robot's."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if robot is not None:
            fields.update(self.resolved_limits(robot))
        for key in LIMIT_OF.values():
            if fields[key] is not None:
                fields[key] = float(fields[key])
        return _core.Constraints(**fields)

    def resolved_limits(self, robot: Any) -> Dict[str, float]:
        """The limits in force for ``robot``: ``{"max_tracking_error", "min_tension",
        "min_cable_distance"}`` (m, N, m), each this set's value or else the robot's."""
        robot_limits = robot.limits
        out = {}
        for key in ("max_tracking_error", "min_tension", "min_cable_distance"):
            value = getattr(self, key)
            out[key] = float(robot_limits[key] if value is None else value)
        return out


@dataclass(frozen=True)
class ConstraintCheck:
    """How one run fares against one constraint (a C++ ``ConstraintReport``, converted).

    Attributes
    ----------
    constraint : str
        ``"torque"``, ``"accuracy"``, ``"tension"`` or ``"interference"``.
    satisfied : bool
        True if no sample breaks the limit.
    value : float
        The worst value of the constrained quantity over the run: the smallest torque margin
        [N m], the largest position error [m], the smallest tension [N] or the smallest cable
        distance [m].
    limit : float
        The bound on that quantity (0 N m, e_w, T_min, d_min).
    excess : float
        How far the worst value lies beyond the limit, in the quantity's unit: > 0 is a
        violation by that much, <= 0 is the slack left.
    time : float
        When the worst value occurs [s].
    index : tuple of int
        Where: ``(motor,)`` for torque, ``(cable,)`` for tension, ``(cable, cable)`` for
        interference, ``()`` for accuracy.
    names : tuple of str
        The cable (= motor) names of ``index``.
    first_violation_time : float or None
        The first sample that breaks the limit [s] (None if satisfied).
    first_violation_index : tuple of int
        Where the limit is first broken.
    """

    constraint: str
    satisfied: bool
    value: float
    limit: float
    excess: float
    time: float
    index: Tuple[int, ...] = ()
    names: Tuple[str, ...] = ()
    first_violation_time: Optional[float] = None
    first_violation_index: Tuple[int, ...] = ()

    @property
    def unit(self) -> str:
        """Unit of value, limit and excess."""
        return _UNITS[self.constraint]

    @property
    def relative_excess(self) -> float:
        """excess / abs(limit) (the absolute excess where the limit is 0, as for torque)."""
        scale = abs(self.limit)
        return self.excess / scale if scale > 0 else self.excess

    def where(self) -> str:
        """Human-readable location: ``"motor 3 (v1)"``, ``"cables 2 (q3) and 8 (v3)"``..."""
        if not self.index:
            return "end-effector"
        labels = [
            f"{i} ({n})" if n else str(i)
            for i, n in zip(self.index, self.names or ("",) * len(self.index), strict=True)
        ]
        if self.constraint == "torque":
            return "motor " + labels[0]
        if len(labels) == 1:
            return "cable " + labels[0]
        return "cables " + " and ".join(labels)

    def describe(self) -> str:
        """One line: what, where, when, by how much."""
        scale, unit = (1e3, "mm") if self.unit == "m" else (1.0, self.unit)
        state = "violated by" if self.excess > 0 else "slack"
        amount = abs(self.excess) * scale
        return (
            f"{self.constraint}: {_QUANTITY[self.constraint]} {self.value * scale:.4g} {unit} "
            f"vs limit {self.limit * scale:.4g} {unit} at t = {self.time:.3f} s, "
            f"{self.where()}, {state} {amount:.3g} {unit}"
        )

    def to_dict(self) -> Dict[str, Any]:
        """JSON-ready dict (unit included)."""
        d = dataclasses.asdict(self)
        d["index"] = list(self.index)
        d["names"] = list(self.names)
        d["first_violation_index"] = list(self.first_violation_index)
        d["unit"] = self.unit
        d["where"] = self.where()
        return d


def _names(robot: Any, idx: Sequence[int]) -> Tuple[str, ...]:
    names = list(getattr(robot, "cable_names", []) or [])
    return tuple(names[i] if 0 <= i < len(names) else "" for i in idx)


def _where(name: str, worst: Any) -> Tuple[int, ...]:
    """The index tuple of a WorstSample of constraint `name`."""
    if name == "accuracy":
        return ()
    if name == "interference":
        return (int(worst.index), int(worst.index2))
    return (int(worst.index),)


def as_check(report: Any, robot: Any) -> ConstraintCheck:
    """The :class:`ConstraintCheck` of a C++ ``ConstraintReport`` (cable names from robot)."""
    name = report.constraint.name
    index = _where(name, report.worst)
    return ConstraintCheck(
        constraint=name,
        satisfied=not report.violated,
        value=float(report.worst.value),
        limit=float(report.limit),
        excess=float(report.excess),
        time=float(report.worst.time),
        index=index,
        names=_names(robot, index),
        first_violation_time=float(report.first_violation.time) if report.violated else None,
        first_violation_index=_where(name, report.first_violation) if report.violated else (),
    )


def constraint_reports(result: Any, robot: Any, constraints: ConstraintSet) -> Tuple[Any, ...]:
    """The four C++ reports of ``result`` against ``constraints``' limits: the ones recorded
    during the run when it ran with the same limits, else the stored samples evaluated by the
    same C++ code (``_core.evaluate_constraints``)."""
    limits = constraints.resolved_limits(robot)
    recorded = tuple(getattr(result, "constraint_reports", ()) or ())
    if recorded and all(
        rep.limit == limits[LIMIT_OF[rep.constraint.name]]
        for rep in recorded
        if rep.constraint.name in LIMIT_OF
    ):
        return recorded
    return tuple(_core.evaluate_constraints(result, constraints.to_core(robot)))


def check_constraints(
    result: Any,
    robot: Any,
    constraints: ConstraintSet = ConstraintSet(),
) -> Dict[str, ConstraintCheck]:
    """Check one simulation result against the constraints.

    Parameters
    ----------
    result : SimulationResult
        A run of :func:`cablerobot.simulate` (complete or stopped early).
    robot : Robot
        The robot simulated (for its limits and cable names).
    constraints : ConstraintSet
        Which constraints to check and their limits.

    Returns
    -------
    dict
        ``{name: ConstraintCheck}`` for every active constraint, in :data:`CONSTRAINTS` order.
    """
    if len(result.t) == 0:
        raise ValueError("check_constraints fails: result has no samples")
    reports = constraint_reports(result, robot, constraints)
    active = set(constraints.active)
    return {
        rep.constraint.name: as_check(rep, robot)
        for rep in reports
        if rep.constraint.name in active
    }


def first_violation(checks: Dict[str, ConstraintCheck]) -> Optional[ConstraintCheck]:
    """The violated constraint broken first in time (ties: the larger relative excess)."""
    broken = [c for c in checks.values() if not c.satisfied]
    if not broken:
        return None
    return min(broken, key=lambda c: (c.first_violation_time or 0.0, -c.relative_excess))
