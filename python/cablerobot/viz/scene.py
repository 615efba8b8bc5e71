"""What a picture of a robot shows, independent of how it is drawn (matplotlib or plotly).

Every number comes from the library: waypoint positions from :meth:`~cablerobot.model.Robot.cable_points`,
lengths from :meth:`~cablerobot.model.Robot.cable_lengths`, static tensions from :meth:`~cablerobot.model.Robot.static_tensions`,
the motor envelope from :meth:`~cablerobot.model.Robot.torque_limits`, and the cable pairs closer than d_min
from the interference monitor's own segment pairs (``cablerobot._core.cable_contacts``).
This module only groups those numbers for drawing (which waypoint is an anchor, a pulley or
an end, the polygon of each body's attachment points, each cable's status).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from cablerobot import _core
from cablerobot.model import Robot

__all__ = [
    "CableState",
    "Contact",
    "RobotScene",
    "SceneLayout",
    "STATUS_OK",
    "STATUS_SLACK",
    "STATUS_OVER_LIMIT",
    "STATUS_UNKNOWN",
]

#: Cable status, tension above T_min and torque inside the motor's envelope.
STATUS_OK = "ok"
#: Cable status, the tension is unknown (the static tensions could not be computed, e.g.
#: at a singular pose or with a zero-length cable): drawn as geometry only.
STATUS_UNKNOWN = "unknown"
#: Cable status, tension at or below T_min (the cable would go slack).
STATUS_SLACK = "slack"
#: Cable status, ``|torque|`` beyond the torque-speed envelope of its motor.
STATUS_OVER_LIMIT = "over limit"

GROUND = -1


def robot_limit(robot: Robot, name: str) -> float:
    """A limit of the robot file by name (``Robot.limits`` is a mapping or a typed value)."""
    limits = robot.limits
    value = limits[name] if isinstance(limits, dict) else getattr(limits, name)
    return float(value)


@dataclass(frozen=True)
class CableState:
    """One cable at one instant.

    Attributes
    ----------
    name : str
    points : ndarray (k, 3)
        World positions of its waypoints, winch first [m]; over a pulley with a radius the
        points where the cable touches it (``Robot.free_segments``, docs/pulleys.md).
    tension : float
        [N] (static tensions for :meth:`SceneLayout.static_scene`, the recorded ones for a run).
    torque : float
        Motor torque [N m].
    torque_limit : float
        The motor's torque-speed envelope at its current speed [N m] (``Robot.torque_limits``).
    length : float
        [m], the sum of the segment lengths (``Robot.cable_lengths``).
    status : str
        :data:`STATUS_OK`, :data:`STATUS_SLACK` or :data:`STATUS_OVER_LIMIT` (over limit wins
        when both hold).
    """

    name: str
    points: np.ndarray
    tension: float
    torque: float
    torque_limit: float
    length: float
    status: str


@dataclass(frozen=True)
class Contact:
    """Two cable segments closer than d_min (the interference monitor's pairs).

    Attributes
    ----------
    cables : tuple of str
        Names of the two cables.
    segments : tuple of int
        Segment index of each within its route.
    distance : float
        [m].
    points : ndarray (2, 3)
        The closest point on each segment [m].
    """

    cables: Tuple[str, str]
    segments: Tuple[int, int]
    distance: float
    points: np.ndarray


@dataclass(frozen=True)
class BodyOutline:
    """A body drawn as the polygon of its attachment points (or the ground's anchors)."""

    name: str
    index: int  # body index, GROUND for the fixed platform
    labels: Tuple[str, ...]  # its waypoints in polygon order
    points: np.ndarray  # (k, 3) world positions in that order [m]


@dataclass(frozen=True)
class RobotScene:
    """Everything a picture of the robot at one instant shows.

    Attributes
    ----------
    robot : str
        Robot name.
    X : ndarray (n,)
        The pose.
    time : float or None
        Time of a run's sample [s]; None for a static view.
    payload : float or None
        Payload of the static tensions [kg]; None for a run's sample.
    cables : tuple of CableState
    bodies : tuple of BodyOutline
        The ground's anchor polygon first, then the moving bodies in file order.
    anchors, pulleys, ends : tuple of (label, ndarray (3,))
        Winch anchors on the ground; inner waypoints (pulleys: ground or body); the last
        waypoints of the cables (their ends on a body).
    contacts : tuple of Contact
        Segment pairs closer than `min_distance`, nearest first.
    min_tension, min_distance : float
        T_min [N] and d_min [m] of the robot file.
    """

    robot: str
    X: np.ndarray
    time: Optional[float]
    payload: Optional[float]
    cables: Tuple[CableState, ...]
    bodies: Tuple[BodyOutline, ...]
    anchors: Tuple[Tuple[str, np.ndarray], ...]
    pulleys: Tuple[Tuple[str, np.ndarray], ...]
    ends: Tuple[Tuple[str, np.ndarray], ...]
    contacts: Tuple[Contact, ...]
    min_tension: float
    min_distance: float
    #: Why the tensions are unknown ("" when they are known).
    tensions_unknown: str = ""

    @property
    def tensions(self) -> np.ndarray:
        """Tensions of every cable [N]."""
        return np.array([c.tension for c in self.cables])

    def all_points(self) -> np.ndarray:
        """Every waypoint of every cable (for axis limits) [m]."""
        return np.vstack([c.points for c in self.cables])

    def describe_status(self) -> str:
        """One line: the slack and over-limit cables and the close pairs, or that there are none."""
        slack = [c.name for c in self.cables if c.status == STATUS_SLACK]
        over = [c.name for c in self.cables if c.status == STATUS_OVER_LIMIT]
        unknown = [f"tensions unknown ({self.tensions_unknown})"] if self.tensions_unknown else []
        parts = unknown + [
            f"slack (T <= {self.min_tension:g} N): {', '.join(slack) or 'none'}",
            f"over torque limit: {', '.join(over) or 'none'}",
            f"closer than d_min = {self.min_distance * 1e3:g} mm: "
            + (
                ", ".join(
                    f"{c.cables[0]}/{c.cables[1]} {c.distance * 1e3:.2g} mm"
                    for c in self.contacts[:4]
                )
                + (f" (+{len(self.contacts) - 4} more)" if len(self.contacts) > 4 else "")
                or "none"
            ),
        ]
        return "; ".join(parts)


def _free_polyline(segments: np.ndarray) -> np.ndarray:
    """A cable's drawn line from its free segments (s, 2, 3): their ends in order, a point
    shared by two segments once (without pulleys: the waypoints; over a pulley with a radius
    its touch points, the wrap drawn as the chord between them)."""
    points = [segments[0][0]]
    for start, end in segments:
        if not np.array_equal(start, points[-1]):
            points.append(start)
        points.append(end)
    return np.array(points)


class SceneLayout:
    """What stays the same from one pose to the next: which waypoint is what, and the
    polygon order of each body's attachment points. Build it once per robot, then
    :meth:`scene` for every pose."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        routes = robot.cable_routes
        bodies = robot.cable_route_bodies
        self.cable_names: List[str] = list(robot.cable_names)
        self.drum_radii = np.array([m["drum_radius"] for m in robot.motors], dtype=float)
        self.min_tension = robot_limit(robot, "min_tension")
        self.min_distance = robot_limit(robot, "min_cable_distance")
        # Unique waypoints by label (labels are unique across a robot file's points); the
        # first occurrence in cable order locates it in cable_points.
        self._where: Dict[str, Tuple[int, int]] = {}
        self._body_of: Dict[str, int] = {}
        anchors: List[str] = []
        pulleys: List[str] = []
        ends: List[str] = []
        for c, (route, route_bodies) in enumerate(zip(routes, bodies, strict=True)):
            for k, (label, body) in enumerate(zip(route, route_bodies, strict=True)):
                if label not in self._where:
                    self._where[label] = (c, k)
                    self._body_of[label] = int(body)
                role = anchors if k == 0 else (ends if k == len(route) - 1 else pulleys)
                if label not in role:
                    role.append(label)
        self.anchor_labels = tuple(anchors)
        self.pulley_labels = tuple(p for p in pulleys if p not in anchors)
        self.end_labels = tuple(e for e in ends if e not in pulleys and e not in anchors)
        # Polygon order of every body's points, fixed at the home pose (angle about the
        # centroid in the best-fit plane of the points).
        home_points = self._label_points(robot.home)
        self.outlines: List[Tuple[str, int, Tuple[str, ...]]] = []
        names = ["ground"] + list(robot.body_names)
        for index in [GROUND] + list(range(robot.num_bodies)):
            labels = [lab for lab, b in self._body_of.items() if b == index]
            if not labels:
                continue
            self.outlines.append((names[index + 1], index, _polygon_order(labels, home_points)))

    def _label_points(self, X: npt.ArrayLike) -> Dict[str, np.ndarray]:
        points = self.robot.cable_points(X)
        return {lab: points[c][k] for lab, (c, k) in self._where.items()}

    def scene(
        self,
        X: npt.ArrayLike,
        tensions: npt.ArrayLike,
        torques: npt.ArrayLike,
        torque_limits: npt.ArrayLike,
        time: Optional[float] = None,
        payload: Optional[float] = None,
        tensions_unknown: str = "",
    ) -> RobotScene:
        """The scene at pose X with the given tensions [N], torques [N m] and torque limits
        [N m] (one per cable)."""
        robot = self.robot
        X = np.asarray(X, dtype=float)
        m = robot.num_cables
        T = _per_cable("tensions", tensions, m)
        tau = _per_cable("torques", torques, m)
        limit = _per_cable("torque_limits", torque_limits, m)
        points = robot.cable_points(X)
        drawn = [_free_polyline(segments) for segments in robot.free_segments(X)]
        lengths = robot.cable_lengths(X)
        by_label = {lab: points[c][k] for lab, (c, k) in self._where.items()}
        cables = []
        for i, name in enumerate(self.cable_names):
            if not (np.isfinite(T[i]) and np.isfinite(tau[i])):
                status = STATUS_UNKNOWN
            elif abs(tau[i]) > limit[i]:
                status = STATUS_OVER_LIMIT
            elif T[i] <= self.min_tension:
                status = STATUS_SLACK
            else:
                status = STATUS_OK
            cables.append(
                CableState(
                    name=name,
                    points=drawn[i],
                    tension=float(T[i]),
                    torque=float(tau[i]),
                    torque_limit=float(limit[i]),
                    length=float(lengths[i]),
                    status=status,
                )
            )
        contacts = tuple(
            Contact(
                cables=(self.cable_names[c.cable_a], self.cable_names[c.cable_b]),
                segments=(int(c.segment_a), int(c.segment_b)),
                distance=float(c.distance),
                points=np.vstack([c.point_a, c.point_b]),
            )
            for c in _core.cable_contacts(robot.core, X, self.min_distance)
        )
        outlines = tuple(
            BodyOutline(name, index, labels, np.array([by_label[lab] for lab in labels]))
            for name, index, labels in self.outlines
        )
        return RobotScene(
            robot=robot.name,
            X=X,
            time=time,
            payload=payload,
            cables=tuple(cables),
            bodies=outlines,
            anchors=tuple((lab, by_label[lab]) for lab in self.anchor_labels),
            pulleys=tuple((lab, by_label[lab]) for lab in self.pulley_labels),
            ends=tuple((lab, by_label[lab]) for lab in self.end_labels),
            contacts=contacts,
            min_tension=self.min_tension,
            min_distance=self.min_distance,
            tensions_unknown=tensions_unknown,
        )

    def static_scene(self, X: npt.ArrayLike, payload: float = 0.0) -> RobotScene:
        """The robot held still at X with `payload` kg: static tensions, torques r T, and the
        envelope at zero speed (the stall torques). Where the static tensions cannot be
        computed (a singular pose, a zero-length cable) the scene is the geometry with every
        tension unknown (NaN, status :data:`STATUS_UNKNOWN`, the reason in
        ``tensions_unknown``)."""
        limits = self.robot.torque_limits(np.zeros(self.robot.num_cables))
        try:
            T = np.asarray(self.robot.static_tensions(X, payload=payload), dtype=float)
        except RuntimeError as error:
            T = np.full(self.robot.num_cables, np.nan)
            reason = " ".join(str(error).split())
            return self.scene(X, T, T, limits, payload=float(payload), tensions_unknown=reason)
        return self.scene(X, T, self.drum_radii * T, limits, payload=float(payload))


def _per_cable(name: str, value: npt.ArrayLike, m: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (m,):
        raise ValueError(f"scene fails: {name} has shape {array.shape}, expected ({m},)")
    return array


def _polygon_order(labels: Sequence[str], points: Dict[str, np.ndarray]) -> Tuple[str, ...]:
    """The labels ordered around their centroid (in the plane of their two main directions)."""
    if len(labels) < 3:
        return tuple(labels)
    P = np.array([points[lab] for lab in labels])
    centred = P - P.mean(axis=0)
    _, _, vt = np.linalg.svd(centred)
    angles = np.arctan2(centred @ vt[1], centred @ vt[0])
    return tuple(labels[i] for i in np.argsort(angles, kind="stable"))


def parse_pose(robot: Robot, specs: Sequence[str]) -> np.ndarray:
    """The pose X from ``BODY=x,y,z[,psi,theta,phi]`` strings (m, rad); bodies not named keep
    their home pose.

    Raises
    ------
    ValueError
        For an unknown body, a malformed number or the wrong count (the message says which).
    """
    X = np.array(robot.home, dtype=float)
    names = list(robot.body_names)
    for spec in specs:
        body, sep, values = spec.partition("=")
        body = body.strip()
        if not sep or body not in names:
            raise ValueError(
                f"--pose fails: expected BODY=x,y,z[,psi,theta,phi] with BODY one of "
                f"{', '.join(names)}, got {spec!r}"
            )
        try:
            numbers = [float(v) for v in values.split(",")]
        except ValueError:
            raise ValueError(f"--pose fails: {spec!r} has a value that is not a number") from None
        if len(numbers) not in (3, 6) or not np.all(np.isfinite(numbers)):
            raise ValueError(
                f"--pose fails: {body} needs 3 (x, y, z in m) or 6 (and psi, theta, phi in rad) "
                f"finite numbers, got {len(numbers)} in {spec!r}"
            )
        i = names.index(body)
        X[6 * i : 6 * i + len(numbers)] = numbers
    return X
