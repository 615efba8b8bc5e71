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
from typing import Any, List, Optional, Sequence, Tuple

import numpy as np

from cablerobot.model import Robot, builtin_robot_toml, load_robot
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
]

#: The variants' pulley radii in m, 10 mm and 25 mm. They are not from the robots' papers
#: (neither the dual-stage paper nor CASPR's CoGiRo model gives its pulleys); they bracket
#: small guide pulleys of cable robots by the usual rule of about 20 cable diameters for the
#: diameter of a pulley, 10 mm for a 1 mm cable and 25 mm for a 2.5 mm one.
VARIANT_RADII: Tuple[float, ...] = (0.010, 0.025)

#: The built-in robots with pulley variants.
VARIANT_ROBOTS: Tuple[str, ...] = ("dual_stage", "cogiro")


def pulley_variant_toml(name: str, radius: float) -> str:
    """The robot file of built-in `name` with a pulley of `radius` [m] at every cable's first
    waypoint. The cable comes into each pulley horizontally from outboard (its winch further
    out on the frame, at the anchor's height), towards the vertical axis through the world
    origin (the centre of both robots' frames); the pulley swivels about that direction."""
    robot = load_robot(name)
    text = builtin_robot_toml(name)
    points = robot.cable_points(robot.home)
    entries = []
    for cable, route in zip(robot.cable_names, points, strict=True):
        anchor = np.asarray(route[0])
        inward = -np.array([anchor[0], anchor[1], 0.0])
        inward /= np.linalg.norm(inward)
        axis = ", ".join(repr(float(v)) for v in inward)
        entries.append(f'[[pulleys]]\ncable = "{cable}"\nradius = {radius!r}\naxis = [{axis}]\n')
    return text + "\n# pulley variant (cablerobot.pulleys)\n" + "\n".join(entries)


def pulley_variant(name: str, radius: float) -> Robot:
    """The built-in robot `name` with a pulley of `radius` [m] on every cable
    (:func:`pulley_variant_toml`)."""
    return Robot.from_toml(
        pulley_variant_toml(name, radius), f"built-in robot '{name}' with {radius} m pulleys"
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
    name: str, radius: float, path: Optional[Any] = None, samples: int = 401
) -> LengthError:
    """:class:`LengthError` of built-in `name` with `radius` [m] pulleys along `path`
    (default :func:`variant_path`) at `samples` times from 0 to its duration."""
    point = load_robot(name)
    pulley = pulley_variant(name, radius)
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
