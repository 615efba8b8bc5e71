"""The perturbed plant of one run: a copy of the robot file with the sampled values applied.

The nominal robot file's TOML is parsed into plain tables, the perturbed fields are edited in
that copy, and the result is written back to TOML and loaded with ``Robot.from_toml``: the
plant is validated exactly like a robot file (a mass driven negative, an inertia that breaks
the triangle inequality, ... is a RobotFileError naming the field, recorded as a failed run),
nothing shared is mutated, and every field the route does not touch (including fields added
to the robot file later) passes through unchanged. The plant robot keeps its TOML text, so it
pickles like any robot.

Points: a waypoint can be named in ``[[points]]`` or be the k-th point of a ``[[rings]]``
entry (named ``<prefix><k>``). To move one point of a ring, the rings are replaced by the
explicit points they define, with the positions the model itself computes (``cable_points``
at X = 0, where every body frame coincides with the world frame), so the ring geometry is not
re-implemented here and an unperturbed point keeps its exact position.
"""

from __future__ import annotations

import functools
import tomllib
from typing import Any, Dict, List, Mapping, Tuple

import numpy as np
import tomli_w

from cablerobot.model import Robot

__all__ = [
    "nominal_robot",
    "plant_robot",
    "plant_robot_toml",
    "initial_offsets",
    "is_robot_file_parameter",
]

_AXES = {"x": 0, "y": 1, "z": 2}
_COORDINATES = ("x", "y", "z", "psi", "theta", "phi")


@functools.lru_cache(maxsize=8)
def nominal_robot(toml_text: str, source: str = "study robot") -> Robot:
    """The nominal robot of a study (cached per worker process: runs share it)."""
    return Robot.from_toml(toml_text, source)


def _apply(nominal: float, how: str, sample: float) -> float:
    if how == "value":
        return sample
    if how == "scale":
        return nominal * sample
    return nominal + sample


def _point_bodies(doc: Mapping[str, Any]) -> Dict[str, str]:
    """Point name -> body name ("ground" or a body) of every ring and explicit point."""
    bodies: Dict[str, str] = {}
    for ring in doc.get("rings", []):
        for k in range(1, int(ring["count"]) + 1):
            bodies[f"{ring['prefix']}{k}"] = str(ring["body"])
    for point in doc.get("points", []):
        bodies[str(point["name"])] = str(point["body"])
    return bodies


def _explicit_points(nominal: Robot, doc: Dict[str, Any]) -> List[Dict[str, Any]]:
    """Every waypoint used by a cable as an explicit [[points]] entry (positions from the
    model at X = 0), then the explicit points no cable uses."""
    bodies = _point_bodies(doc)
    positions: Dict[str, np.ndarray] = {}
    points_at_zero = nominal.cable_points(np.zeros(nominal.num_coordinates))
    for route, points in zip(nominal.cable_routes, points_at_zero):
        for k, label in enumerate(route):
            positions.setdefault(label, np.asarray(points)[k, :])  # (k, 3) per cable
    out: List[Dict[str, Any]] = [
        {"name": label, "body": bodies[label], "position": [float(v) for v in position]}
        for label, position in positions.items()
    ]
    for point in doc.get("points", []):
        if point["name"] not in positions:
            out.append(dict(point))
    return out


def _payload_table(nominal: Robot, doc: Dict[str, Any]) -> Dict[str, Any]:
    """The robot file's [payload] table, made explicit (its body named) if the file has none,
    so that a position can be added to it without changing which body carries the payload."""
    payload: Dict[str, Any] = doc.setdefault("payload", {})
    payload.setdefault("body", nominal.body_names[nominal.payload_body])
    return payload


def plant_robot_toml(nominal: Robot, params: Mapping[str, float], hows: Mapping[str, str]) -> str:
    """The robot-file text of the plant: the nominal file with the robot parameters among
    ``params`` applied (``payload``, the mass, and ``initial.*`` are not robot-file fields
    and are ignored here; ``payload.position.*`` is [payload].position)."""
    doc: Dict[str, Any] = tomllib.loads(nominal.toml)
    bodies = {str(b["name"]): b for b in doc.get("bodies", [])}
    cables: List[Dict[str, Any]] = doc.get("cables", [])
    motors = [dict(m) for m in nominal.motors]
    motors_changed = False
    point_moves: Dict[str, np.ndarray] = {}
    for name, sample in params.items():
        how = hows[name]
        parts = name.split(".")
        if parts[:2] == ["payload", "position"]:
            payload = _payload_table(nominal, doc)
            position = [float(v) for v in payload.get("position", [0.0, 0.0, 0.0])]
            axis = _AXES[parts[2]]
            position[axis] = _apply(position[axis], how, sample)
            payload["position"] = position
        elif parts[0] == "bodies" and parts[2] == "com":
            body = bodies[parts[1]]
            com = [float(v) for v in body.get("com", [0.0, 0.0, 0.0])]
            axis = _AXES[parts[3]]
            com[axis] = _apply(com[axis], how, sample)
            body["com"] = com
        elif parts[0] == "bodies":
            body = bodies[parts[1]]
            if parts[2] == "mass":
                body["mass"] = _apply(float(body["mass"]), how, sample)
            else:
                if how != "scale":
                    raise ValueError(f"{name}: an inertia can only be scaled, got how = {how!r}")
                body["inertia"] = (np.asarray(body["inertia"], dtype=float) * sample).tolist()
        elif parts[0] == "motors":
            for motor in motors:
                motor[parts[1]] = _apply(float(motor[parts[1]]), how, sample)
            motors_changed = True
        elif parts[0] == "cables":
            index = list(nominal.cable_names).index(parts[1])
            motors[index][parts[3]] = _apply(float(motors[index][parts[3]]), how, sample)
            motors_changed = True
        elif parts[0] == "points":
            move = point_moves.setdefault(parts[1], np.zeros(3))
            if how == "add":
                move[_AXES[parts[2]]] += sample
            else:
                raise ValueError(f"{name}: a point can only be moved (how = 'add'), got {how!r}")
    if motors_changed:
        # Each cable gets its complete motor ([cables.motor] may give every key).
        for cable, motor in zip(cables, motors):
            cable["motor"] = {k: float(v) for k, v in motor.items()}
    if point_moves:
        points = _explicit_points(nominal, doc)
        for point in points:
            if point["name"] in point_moves:
                point["position"] = (
                    np.asarray(point["position"], dtype=float) + point_moves[point["name"]]
                ).tolist()
        doc.pop("rings", None)
        doc["points"] = points
    return tomli_w.dumps(doc)


def is_robot_file_parameter(name: str) -> bool:
    """Whether a parameter edits the robot file (not the payload's mass or the start)."""
    return name.split(".")[0] in ("bodies", "motors", "cables", "points") or name.startswith(
        "payload.position."
    )


def plant_robot(nominal: Robot, params: Mapping[str, float], hows: Mapping[str, str]) -> Robot:
    """The plant of one run (the nominal robot itself if no robot-file field is perturbed).

    Raises
    ------
    RobotFileError
        If the perturbed description is not a valid robot (the message names the field).
    """
    robot_params = {k: v for k, v in params.items() if is_robot_file_parameter(k)}
    if not robot_params:
        return nominal
    text = plant_robot_toml(nominal, robot_params, hows)
    return Robot.from_toml(text, f"{nominal.core.source} (perturbed plant)")


def initial_offsets(robot: Robot, params: Mapping[str, float]) -> Tuple[np.ndarray, bool]:
    """The offset of the initial coordinates X(0) from ``initial.<body>.<coordinate>``
    parameters (n,), and whether there is any."""
    offset = np.zeros(robot.num_coordinates)
    names = list(robot.body_names)
    any_offset = False
    for name, sample in params.items():
        parts = name.split(".")
        if parts[0] != "initial":
            continue
        offset[6 * names.index(parts[1]) + _COORDINATES.index(parts[2])] += sample
        any_offset = True
    return offset, any_offset
