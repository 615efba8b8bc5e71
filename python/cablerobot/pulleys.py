"""Pulley variants of the built-in robots and the point model's length error (docs/pulleys.md).

:func:`pulley_variant` gives a built-in robot with a swivelling pulley of a radius at every
cable's winch point; :func:`length_errors` compares its cable lengths with the point model's
along a path: the raw difference and what is left after the best constant offset per cable
(what a calibration of the cable lengths at home absorbs). ``cablerobot pulley-errors`` prints
the table for :data:`VARIANT_ROBOTS` x :data:`VARIANT_RADII` and writes it into docs/pulleys.md.

Examples
--------
>>> from cablerobot.pulleys import pulley_variant
>>> robot = pulley_variant("dual_stage", 0.01)
>>> robot.cable_pulleys[0]["radius"]
0.01
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from cablerobot.controllers import SDRE, IntegralAction
from cablerobot.dlcc import find_dlcc
from cablerobot.model import Robot, builtin_robot_toml, load_robot
from cablerobot.simulation import simulate
from cablerobot.trajectories import paper_path

__all__ = [
    "VARIANT_RADII",
    "VARIANT_ROBOTS",
    "LengthError",
    "length_errors",
    "length_error_table",
    "pulley_variant",
    "pulley_variant_toml",
    "variant_path",
    "StudyRow",
    "pulley_study",
    "pulley_study_table",
]

#: The variants' pulley radii in m, 10 mm and 25 mm. They are not from the robots' papers
#: (neither the dual-stage paper nor CASPR's CoGiRo model gives its pulleys); they bracket
#: small guide pulleys of cable robots by the usual rule of about 20 cable diameters for the
#: diameter of a pulley, 10 mm for a 1 mm cable and 25 mm for a 2.5 mm one.
VARIANT_RADII: Tuple[float, ...] = (0.010, 0.025)

#: The built-in robots with pulley variants.
VARIANT_ROBOTS: Tuple[str, ...] = ("dual_stage", "cogiro")


def pulley_variant_toml(name: str, radius: float, on_bodies: bool = False) -> str:
    """The robot file of built-in `name` with a pulley of `radius` [m] at every cable's first
    waypoint. The cable comes into each pulley horizontally from outboard (its winch further
    out on the frame, at the anchor's height), towards the vertical axis through the world
    origin (the centre of both robots' frames); the pulley swivels about that direction.

    With `on_bodies`, a cable that turns at an inner waypoint on a moving body (the dual
    stage's cables 7-12 at C) gets its pulley there instead (wrapping in the plane of its
    neighbours; a pulley's neighbours must be points, so not at the winch as well)."""
    robot = load_robot(name)
    text = builtin_robot_toml(name)
    points = robot.cable_points(robot.home)
    entries = []
    for cable, route, labels, bodies in zip(
        robot.cable_names, points, robot.cable_routes, robot.cable_route_bodies, strict=True
    ):
        inner = [i for i in range(1, len(labels) - 1) if bodies[i] >= 0]
        if on_bodies and inner:
            entries.append(
                f'[[pulleys]]\ncable = "{cable}"\nwaypoint = "{labels[inner[0]]}"\n'
                f"radius = {radius!r}\n"
            )
            continue
        anchor = np.asarray(route[0])
        inward = -np.array([anchor[0], anchor[1], 0.0])
        inward /= np.linalg.norm(inward)
        axis = ", ".join(repr(float(v)) for v in inward)
        entries.append(f'[[pulleys]]\ncable = "{cable}"\nradius = {radius!r}\naxis = [{axis}]\n')
    return text + "\n# pulley variant (cablerobot.pulleys)\n" + "\n".join(entries)


def pulley_variant(name: str, radius: float, on_bodies: bool = False) -> Robot:
    """The built-in robot `name` with a pulley of `radius` [m] on every cable
    (:func:`pulley_variant_toml`)."""
    where = " (on the bodies where cables turn)" if on_bodies else ""
    return Robot.from_toml(
        pulley_variant_toml(name, radius, on_bodies),
        f"built-in robot '{name}' with {radius} m pulleys{where}",
    )


def variant_path(name: str) -> Any:
    """The path of the comparison: the paper's path (Eqs. 29-30) for dual_stage; for cogiro the
    same path about its home (0, 0, 2) m with the radius scaled by the frames' sizes (15 m
    against 1.36 m: 0.55 m instead of 0.05 m)."""
    if name == "cogiro":
        return paper_path(center=(0.0, 0.0, 2.0), radius=0.55)
    return paper_path()


@dataclass(frozen=True)
class LengthError:
    """The point model's length error against the pulley model along a path [m]: the largest
    over the cables and samples of ``|l_point - l_pulley|`` (``raw``), and of what is left after
    each cable's best constant offset (half the range of the difference: ``offset``)."""

    robot: str
    radius: float
    raw: float
    offset: float
    samples: int


def length_errors(
    name: str,
    radius: float,
    path: Optional[Any] = None,
    samples: int = 401,
    on_bodies: bool = False,
) -> LengthError:
    """:class:`LengthError` of built-in `name` with `radius` [m] pulleys along `path`
    (default :func:`variant_path`) at `samples` times from 0 to its duration."""
    point = load_robot(name)
    pulley = pulley_variant(name, radius, on_bodies)
    path = variant_path(name) if path is None else path
    times = np.linspace(0.0, float(path.duration), int(samples))
    X, _, _ = path.evaluate(times, point)
    diff = np.array([point.cable_lengths(x) - pulley.cable_lengths(x) for x in X])
    raw = float(np.abs(diff).max())
    offset = float((0.5 * (diff.max(axis=0) - diff.min(axis=0))).max())
    return LengthError(name, float(radius), raw, offset, int(samples))


def length_error_table(
    robots: Sequence[str] = VARIANT_ROBOTS, radii: Sequence[float] = VARIANT_RADII
) -> str:
    """The Markdown table of :func:`length_errors` for every robot and radius."""
    rows: List[str] = [
        "| robot | pulley radius | largest length error, raw | after a constant offset per cable |",
        "|---|---|---|---|",
    ]
    for name in robots:
        for r in radii:
            e = length_errors(name, r)
            rows.append(
                f"| {name} | {1e3 * r:g} mm | {1e3 * e.raw:.3f} mm | {1e3 * e.offset:.3f} mm |"
            )
    return "\n".join(rows) + "\n"


#: The robots of the study as pairs of a built-in name and whether the pulleys sit on the
#: bodies: the dual stage with pulleys at its winches and with pulleys on C where cables 7-12
#: turn, and CoGiRo with pulleys at its winches.
STUDY_VARIANTS: Tuple[Tuple[str, bool], ...] = (
    ("dual_stage", False),
    ("dual_stage", True),
    ("cogiro", False),
)


@dataclass(frozen=True)
class StudyRow:
    """One row of :func:`pulley_study` (lengths and errors in m, capacities in kg)."""

    robot: str
    on_bodies: bool
    radius: float
    length_raw: float  #: the point model's largest length error along the path
    length_offset: float  #: the same after a constant offset per cable
    dlcc_point: float  #: the DLCC of the point robot (find_dlcc, SDRE)
    dlcc_pulley: float  #: the DLCC of the pulley robot (its own model)
    error_matched: float  #: largest position error, pulley controller on the pulley plant
    error_point: float  #: the point model's controller on the pulley plant
    error_point_integral: float  #: the same with integral action (C's x, y, z)
    #: find_dlcc's status of the point and the pulley robot, "converged" or "feasible_at_max"
    #: (the search's max_payload met every constraint, so the DLCC is at least that)
    dlcc_point_status: str = "converged"
    dlcc_pulley_status: str = "converged"


def _max_position_error(plant: Robot, model: Robot, path: Any, controller: Any) -> float:

    result = simulate(plant, path, controller, model_robot=model)
    if result.stopped_early:
        return float("nan")
    return float(np.max(result.position_error))


def pulley_study(
    variants: Sequence[Tuple[str, bool]] = STUDY_VARIANTS,
    radii: Sequence[float] = VARIANT_RADII,
    progress: Optional[Any] = None,
) -> List[StudyRow]:
    """The study of docs/pulleys.md ("Point model, pulley plant"): for every variant and radius,
    the point model's length error along :func:`variant_path`, the DLCC of the point and of the
    pulley robot (:func:`cablerobot.dlcc.find_dlcc` with the SDRE and default settings, payload
    on the end-effector) and the largest position error of the SDRE along the path with no
    payload on the pulley plant: with the pulley model (matched), with the point model as the
    controller's model (``simulate(..., model_robot=point)``), and the same with integral
    action on the end-effector's x, y, z (``IntegralAction()``)."""

    rows: List[StudyRow] = []
    point_dlcc: Dict[str, Tuple[float, str]] = {}
    for name, on_bodies in variants:
        point = load_robot(name)
        path = variant_path(name)
        if name not in point_dlcc:
            found = find_dlcc(point, path, "sdre")
            point_dlcc[name] = (float(found.payload_kg), str(found.status))
        for r in radii:
            plant = pulley_variant(name, r, on_bodies)
            lengths = length_errors(name, r, path, on_bodies=on_bodies)
            pulley_dlcc = find_dlcc(plant, path, "sdre")
            row = StudyRow(
                robot=name,
                on_bodies=on_bodies,
                radius=float(r),
                length_raw=lengths.raw,
                length_offset=lengths.offset,
                dlcc_point=point_dlcc[name][0],
                dlcc_pulley=float(pulley_dlcc.payload_kg),
                error_matched=_max_position_error(plant, plant, path, SDRE()),
                error_point=_max_position_error(plant, point, path, SDRE()),
                error_point_integral=_max_position_error(
                    plant, point, path, SDRE(integral=IntegralAction())
                ),
                dlcc_point_status=point_dlcc[name][1],
                dlcc_pulley_status=str(pulley_dlcc.status),
            )
            rows.append(row)
            if progress is not None:
                progress(row)
    return rows


def pulley_study_table(rows: Sequence[StudyRow]) -> str:
    """The Markdown table of :func:`pulley_study`'s rows (a DLCC the search found feasible at
    its maximum payload is written ``>= value``)."""
    lines = [
        "| robot | pulleys | radius | length error raw / after offset | DLCC point -> pulley "
        "| position error: matched / point model / point model + integral |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        where = "on C (cables 7-12), winches (1-6)" if row.on_bodies else "at the winches"
        change = row.dlcc_pulley - row.dlcc_point
        point_at = ">= " if row.dlcc_point_status == "feasible_at_max" else ""
        pulley_at = ">= " if row.dlcc_pulley_status == "feasible_at_max" else ""
        lines.append(
            f"| {row.robot} | {where} | {1e3 * row.radius:g} mm "
            f"| {1e3 * row.length_raw:.3f} / {1e3 * row.length_offset:.3f} mm "
            f"| {point_at}{row.dlcc_point:.3f} -> {pulley_at}{row.dlcc_pulley:.3f} kg "
            f"({change:+.3f}) "
            f"| {1e6 * row.error_matched:.1f} / {1e6 * row.error_point:.1f} / "
            f"{1e6 * row.error_point_integral:.1f} um |"
        )
    return "\n".join(lines) + "\n"


STUDY_BEGIN = "<!-- pulley-study: begin (written by `cablerobot pulley-study --update`) -->"
STUDY_END = "<!-- pulley-study: end -->"
