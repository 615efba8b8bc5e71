"""Cables with weight: whether sag matters at a pose (docs/sag.md).

A cable with ``mu`` [kg/m] in the robot file hangs as Irvine's elastic catenary over its free
span (from its last ground point to its point on a body). The statics (``Robot.static_tensions``,
the tension distribution, the workspace and its capacity) use the catenary's end force along
its tangent; this module reports, per cable, how far the catenary is from the straight cable:
its sag over its chord, the angle of its tangents to the chord and the change of the static
tensions against the same robot with every ``mu = 0`` (all computed in C++,
``cablerobot._core.sag_report``).

Examples
--------
>>> import cablerobot
>>> from cablerobot import sag
>>> robot = sag.with_cable_weight(cablerobot.load_robot("cogiro"), mu=0.061, ea=1e6)
>>> report = sag.report(robot, robot.home)
>>> bool(report.sag_ratio.max() < 0.01)
True
"""

from __future__ import annotations

import math
import re
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

from cablerobot import _core
from cablerobot._inputs import real_number
from cablerobot.model import Robot

__all__ = ["has_cable_weight", "report", "rows", "static_capacity_at", "with_cable_weight"]


def has_cable_weight(robot: Robot) -> bool:
    """True if some cable has ``mu > 0`` and gravity is not zero (the sagging statics apply)."""
    return bool(_core.has_cable_weight(robot.core))


def with_cable_weight(robot: Robot, mu: float, ea: Optional[float] = None) -> Robot:
    """The robot with ``mu`` [kg/m] (and, if given, ``ea`` [N]) added to every cable of its
    robot file (a file whose cables have no ``mu``, or no ``ea`` when ``ea`` is given; a key
    given twice is the robot file's error naming the line)."""
    mu_value = real_number("with_cable_weight", "mu", mu)
    if not (math.isfinite(mu_value) and mu_value >= 0.0):
        raise ValueError(f"with_cable_weight fails: mu must be a finite mass >= 0 kg/m, got {mu}")
    lines = [f"mu = {mu_value!r}"]
    if ea is not None:
        ea_value = real_number("with_cable_weight", "ea", ea)
        if not (math.isfinite(ea_value) and ea_value > 0.0):
            raise ValueError(
                f"with_cable_weight fails: ea must be a positive finite EA [N], got {ea}"
            )
        lines.append(f"ea = {ea_value!r}")
    text = re.sub(
        r"^(\s*\[\[cables\]\][^\n]*)$",
        lambda match: match.group(1) + "\n" + "\n".join(lines),
        robot.toml,
        flags=re.M,
    )
    return Robot.from_toml(text, source=f"{robot.core.source} (mu = {mu_value:g} kg/m)")


def report(robot: Robot, X: npt.ArrayLike, payload: float = 0.0) -> "_core.SagReport":
    """The sag report at pose X under the static tensions with ``payload`` kg.

    Returns
    -------
    cablerobot._core.SagReport
        Per cable (arrays of m): ``tensions`` (winch ends), ``end_tensions`` (body ends),
        ``straight_tensions`` (every ``mu = 0``), ``horizontal_forces``, ``sag`` [m],
        ``sag_ratio`` (sag / chord), ``end_angle`` and ``start_angle`` (tangent to chord
        [rad]), ``unstrained_length``, ``chord``; ``status`` of the distribution and the
        ``iterations`` of the catenaries' fixed point.
    """
    Xv = np.asarray(X, dtype=float)
    if Xv.shape != (robot.num_coordinates,) or not np.all(np.isfinite(Xv)):
        raise ValueError(
            f"sag report fails: X must be {robot.num_coordinates} finite numbers, got shape "
            f"{Xv.shape}"
        )
    mass = real_number("sag report", "payload", payload)
    if not (math.isfinite(mass) and mass >= 0.0):
        raise ValueError(f"sag report fails: payload must be a finite mass >= 0 kg, got {payload}")
    return _core.sag_report(robot.core, Xv, mass)


def rows(robot: Robot, sag_report: Any) -> List[Dict[str, Any]]:
    """The report as one dict per cable (the table of ``cablerobot sag``)."""
    out: List[Dict[str, Any]] = []
    for k, name in enumerate(robot.cable_names):
        straight = float(sag_report.straight_tensions[k])
        tension = float(sag_report.tensions[k])
        out.append(
            {
                "cable": name,
                "chord_m": float(sag_report.chord[k]),
                "tension_n": tension,
                "end_tension_n": float(sag_report.end_tensions[k]),
                "straight_tension_n": straight,
                "tension_change": (tension - straight) / straight if straight > 0 else math.nan,
                "sag_m": float(sag_report.sag[k]),
                "sag_ratio": float(sag_report.sag_ratio[k]),
                "end_angle_deg": math.degrees(float(sag_report.end_angle[k])),
                "start_angle_deg": math.degrees(float(sag_report.start_angle[k])),
            }
        )
    return out


def static_capacity_at(
    robot: Robot,
    X: npt.ArrayLike,
    Xd: npt.ArrayLike,
    t_min: float,
    tolerance: float = 1e-3,
    maximum: float = 1e5,
) -> Tuple[float, str]:
    """The quasi-static load capacity at one state [kg] of a robot with sagging cables, and
    which limit sets it: as ``paper.studies.static_capacity_at``, whose closed form needs tensions
    affine in the payload, which a catenary's are not; here the largest payload whose static
    tensions (winch ends) keep ``r T`` within the torque-speed envelope and ``T > t_min``, by
    bisection to ``tolerance`` kg (feasible payloads from 0 up form an interval). nan if a
    tension is not above ``t_min`` without payload; ``maximum`` if no limit is reached there.
    """
    radius = np.array([mo["drum_radius"] for mo in robot.motors])
    envelope = np.asarray(robot.torque_limits(robot.motor_speeds(X, Xd)), dtype=float)
    names = list(robot.cable_names)

    def violated(payload: float) -> Optional[str]:
        try:
            T = np.asarray(robot.static_tensions(X, payload=payload), dtype=float)
        except _core.CatenaryError:
            return "no catenary (a cable too slack to span its gap)"
        over = radius * T - envelope
        under = t_min - T
        i, j = int(np.argmax(over)), int(np.argmin(T))
        if over[i] > 0 and (under[j] <= 0 or over[i] >= under[j]):
            return f"torque envelope of motor {i} ({names[i]})"
        if under[j] >= 0:
            return f"tension of cable {j} ({names[j]}) at T_min"
        return None

    if violated(0.0) is not None:
        return math.nan, "tension below T_min without payload"
    if violated(maximum) is None:
        return maximum, "none"
    lo, hi = 0.0, maximum
    what = "none"
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        label = violated(mid)
        if label is None:
            lo = mid
        else:
            hi, what = mid, label
    return lo, what
