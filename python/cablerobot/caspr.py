"""Import a CASPR model (bodies and cables XML files) as a robot file (docs/caspr-import.md).

CASPR (Lau et al., MATLAB) describes a robot by a bodies file (``<bodies_system>``: links,
their joints, mass, centre of mass and inertia) and a cables file (``<cables>``: cable sets of
cables with their attachments and force bounds). This module converts the part that this
project's robot file can express:

- links with ``<parent><num>0</num>`` (each body free, coupled to the others only by cables)
  and joint types ``SPATIAL_EULER_XYZ`` (six coordinates), ``T_XYZ`` (a point mass: dofs
  x, y, z) and ``PLANAR_XY`` (x, y and the rotation about z); the parent location is added to
  the initial position; CASPR's orientation ``R = Rx(a) Ry(b) Rz(g)`` is converted to this
  project's ``R = Rz(phi) Ry(theta) Rx(psi)`` (same matrix, other angles);
- ``<com_location>`` becomes the body's ``com``; inertia given about the joint
  (``ref="joint"``) is moved to the centre of mass (parallel axes);
- ``cable_ideal`` cables of the chosen cable set; attachments given relative to the centre of
  mass (``attachment_reference="com"``) are moved to the body frame; ``force_min`` /
  ``force_max`` become the cable's ``min_tension`` / ``max_tension``.

Everything else (joints between bodies, other joint or cable types, negative force_min) is
refused with a :class:`CasprImportError` naming the XML element. CASPR has no motor model: the
robot file gets a placeholder ``[motor]`` (documented in the file) that simulations need.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from cablerobot._inputs import read_input_file
from cablerobot._outputs import check_output_path, write_file
from cablerobot.model import Robot

__all__ = ["CasprImportError", "CasprRobot", "read_caspr", "caspr_to_toml", "import_caspr"]

MAX_FILE_BYTES = 10_000_000
MAX_MAGNITUDE = 1e6  # every number of a robot file (robot_file.hpp kMaxMagnitude)
MAX_LINKS = 100
MAX_CABLES = 1000
MAX_ATTACHMENTS = 100


class CasprImportError(ValueError):
    """A CASPR model that cannot be read or expressed; the message names file and element."""


@dataclass(frozen=True)
class CasprBody:
    """One body of a CASPR model: mass [kg], centre of mass [m] in the body frame, inertia
    [kg m^2] about it (3 x 3) and the home pose (x, y, z [m], psi, theta, phi [rad])."""

    name: str
    mass: float
    com: Tuple[float, float, float]
    inertia: np.ndarray  # 3 x 3 about the centre of mass
    home: Tuple[float, float, float, float, float, float]
    dofs: Optional[Tuple[str, ...]]


@dataclass(frozen=True)
class CasprCable:
    """One CASPR cable: its attachment points as (link index, body-frame position [m]; link 0
    is the ground) and the force bounds [N] if the model gives them."""

    name: str
    points: Tuple[Tuple[int, Tuple[float, float, float]], ...]  # (link, body-frame position)
    force_min: Optional[float]
    force_max: Optional[float]
    #: CASPR's ``<base_rotating_pulley>`` at the first attachment: (radius [m], the unit
    #: direction the cable runs in into the pulley), the robot file's ``[[pulleys]]``.
    pulley: Optional[Tuple[float, Tuple[float, float, float]]] = None


@dataclass(frozen=True)
class CasprRobot:
    """A CASPR model read from its bodies and cables XML files (``source`` names them)."""

    name: str
    bodies: Tuple[CasprBody, ...]
    cables: Tuple[CasprCable, ...]
    source: str


def _parse(path: str, root_tag: str) -> ET.Element:
    try:  # the robot file's reader: a regular file (a FIFO would block), at most the limit
        data = read_input_file(path, "CASPR file", MAX_FILE_BYTES)
    except ValueError as exc:
        raise CasprImportError(str(exc)) from None
    try:
        # The DOCTYPE of CASPR's files points to a DTD that is not needed (and never fetched:
        # ElementTree does not resolve external entities).
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise CasprImportError(f"{path}: XML syntax error: {exc}") from None
    if root.tag != root_tag:
        raise CasprImportError(f"{path}: expected a <{root_tag}> root element, got <{root.tag}>")
    return root


def _numbers(text: Optional[str], where: str, count: int) -> List[float]:
    parts = (text or "").split()
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise CasprImportError(f"{where}: expected {count} numbers, got {text!r}") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise CasprImportError(f"{where}: expected {count} finite numbers, got {text!r}")
    # The robot file's bound (robot_file.hpp kMaxMagnitude), checked here so that the message
    # names the XML element, not a line of the robot file being converted.
    if any(abs(v) > MAX_MAGNITUDE for v in values):
        raise CasprImportError(
            f"{where}: expected numbers of magnitude at most {MAX_MAGNITUDE:g} (SI units), "
            f"got {text!r}"
        )
    return values


def _child(element: ET.Element, tag: str, where: str) -> ET.Element:
    found = element.find(tag)
    if found is None:
        raise CasprImportError(f"{where}: missing <{tag}>")
    return found


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def caspr_euler_xyz_to_rpy(a: float, b: float, g: float) -> Tuple[float, float, float]:
    """CASPR's ``Rx(a) Ry(b) Rz(g)`` as this project's ``Rz(phi) Ry(theta) Rx(psi)``:
    returns (psi, theta, phi) of the same rotation matrix."""
    R = _rx(a) @ _ry(b) @ _rz(g)
    theta = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    psi = math.atan2(R[2, 1], R[2, 2])
    phi = math.atan2(R[1, 0], R[0, 0])
    return psi, theta, phi


def read_caspr(bodies_path: str, cables_path: str, cable_set: Optional[str] = None) -> CasprRobot:
    """Read and convert a CASPR bodies and cables file (see the module docstring)."""
    broot = _parse(bodies_path, "bodies_system")
    links = broot.find("links")
    if links is None:
        raise CasprImportError(f"{bodies_path}: <bodies_system>: missing <links>")
    bodies: List[CasprBody] = []
    numbers: Dict[int, int] = {}
    for element in list(links):
        where = f'{bodies_path}: <{element.tag} num="{element.get("num")}">'
        if element.tag != "link_rigid":
            raise CasprImportError(f"{where}: only <link_rigid> links can be expressed")
        if len(bodies) >= MAX_LINKS:
            raise CasprImportError(f"{bodies_path}: more than {MAX_LINKS} links")
        try:
            num = int(element.get("num", ""))
        except ValueError:
            raise CasprImportError(f"{where}: expected an integer attribute num") from None
        parent = _child(element, "parent", where)
        parent_num = int(
            _numbers(_child(parent, "num", where).text, where + " <parent><num>", 1)[0]
        )
        if parent_num != 0:
            raise CasprImportError(
                f"{where}: <parent><num>{parent_num}</num>: a joint between two links cannot be "
                "expressed (this project's bodies are free, coupled only by cables)"
            )
        parent_location = _numbers(
            _child(parent, "location", where).text, where + " <parent><location>", 3
        )
        joint = _child(element, "joint", where)
        jtype = joint.get("type", "")
        nq = {"SPATIAL_EULER_XYZ": 6, "T_XYZ": 3, "PLANAR_XY": 3}.get(jtype)
        if nq is None:
            raise CasprImportError(
                f'{where} <joint type="{jtype}">: joint type not expressible (supported: '
                "SPATIAL_EULER_XYZ, T_XYZ, PLANAR_XY)"
            )
        q = (
            _numbers(joint.get("q_initial"), where + " <joint q_initial>", nq)
            if joint.get("q_initial") is not None
            else [0.0] * nq
        )
        if jtype == "SPATIAL_EULER_XYZ":
            psi, theta, phi = caspr_euler_xyz_to_rpy(q[3], q[4], q[5])
            position = q[:3]
            dofs: Optional[Tuple[str, ...]] = None
        elif jtype == "T_XYZ":
            psi = theta = phi = 0.0
            position = q[:3]
            dofs = ("x", "y", "z")
        else:  # PLANAR_XY: x, y, rotation about z
            psi = theta = 0.0
            phi = q[2]
            position = [q[0], q[1], 0.0]
            dofs = ("x", "y", "phi")
        home = tuple(float(p + o) for p, o in zip(position, parent_location, strict=True)) + (
            psi,
            theta,
            phi,
        )
        physical = _child(element, "physical", where)
        mass = _numbers(_child(physical, "mass", where).text, where + " <mass>", 1)[0]
        if not mass > 0:
            raise CasprImportError(f"{where} <mass>: expected a positive mass, got {mass}")
        com = np.array(
            _numbers(_child(physical, "com_location", where).text, where + " <com_location>", 3)
        )
        inertia_el = _child(physical, "inertia", where)
        entries = {}
        for key in ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"):
            entries[key] = _numbers(
                _child(inertia_el, key, where + " <inertia>").text, f"{where} <inertia><{key}>", 1
            )[0]
        # CASPR's inertia matrix [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]].
        inertia = np.array(
            [
                [entries["Ixx"], entries["Ixy"], entries["Ixz"]],
                [entries["Ixy"], entries["Iyy"], entries["Iyz"]],
                [entries["Ixz"], entries["Iyz"], entries["Izz"]],
            ]
        )
        ref = inertia_el.get("ref", "com")
        if ref == "joint":
            inertia = inertia + mass * _skew(com) @ _skew(com)  # I_c = I_O + m [c]x^2
        elif ref != "com":
            raise CasprImportError(f'{where} <inertia ref="{ref}">: expected ref="com" or "joint"')
        name = element.get("name") or f"link{num}"
        bodies.append(
            CasprBody(
                name=_identifier(name, f"body{num}"),
                mass=mass,
                com=(float(com[0]), float(com[1]), float(com[2])),
                inertia=inertia,
                home=home,  # type: ignore[arg-type]
                dofs=dofs,
            )
        )
        numbers[num] = len(bodies) - 1
    if not bodies:
        raise CasprImportError(f"{bodies_path}: <links>: no <link_rigid>")

    croot = _parse(cables_path, "cables")
    chosen = cable_set or croot.get("default_cable_set")
    sets = croot.findall("cable_set")
    selected = [s for s in sets if chosen is None or s.get("id") == chosen]
    if not selected:
        raise CasprImportError(
            f'{cables_path}: no <cable_set id="{chosen}"> (sets: '
            f"{', '.join(str(s.get('id')) for s in sets)})"
        )
    cables: List[CasprCable] = []
    for element in list(selected[0]):
        where = f'{cables_path}: <{element.tag} name="{element.get("name")}">'
        if element.tag != "cable_ideal":
            raise CasprImportError(f"{where}: only <cable_ideal> cables can be expressed")
        if len(cables) >= MAX_CABLES:
            raise CasprImportError(f"{cables_path}: more than {MAX_CABLES} cables")
        reference = element.get("attachment_reference", "joint")
        if reference not in ("joint", "com"):
            raise CasprImportError(
                f'{where} attachment_reference="{reference}": expected "joint" or "com"'
            )
        props = element.find("properties")
        fmin = fmax = None
        if props is not None:
            if props.find("force_min") is not None:
                fmin = _numbers(props.find("force_min").text, where + " <force_min>", 1)[0]  # type: ignore[union-attr]
                if fmin < 0:
                    raise CasprImportError(f"{where} <force_min>: a cable cannot push ({fmin} N)")
            if props.find("force_max") is not None:
                fmax = _numbers(props.find("force_max").text, where + " <force_max>", 1)[0]  # type: ignore[union-attr]
        points: List[Tuple[int, Tuple[float, float, float]]] = []
        pulley: Optional[Tuple[float, Tuple[float, float, float]]] = None
        attachments = _child(element, "attachments", where)
        for k, att in enumerate(list(attachments)):
            aw = f"{where} <{att.tag}> {k}"
            if k >= MAX_ATTACHMENTS:
                raise CasprImportError(f"{where}: more than {MAX_ATTACHMENTS} attachments")
            if att.tag == "base_rotating_pulley":
                pulley = _rotating_pulley(att, aw, k)
                loc = np.array(
                    _numbers(_child(att, "fixed_location", aw).text, aw + " <fixed_location>", 3)
                )
                points.append((-1, (float(loc[0]), float(loc[1]), float(loc[2]))))
                continue
            if att.tag != "attachment":
                raise CasprImportError(
                    f"{aw}: only <attachment> and a first <base_rotating_pulley> can be expressed"
                )
            link = int(_numbers(_child(att, "link", aw).text, aw + " <link>", 1)[0])
            loc = np.array(_numbers(_child(att, "location", aw).text, aw + " <location>", 3))
            if link == 0:
                body = -1
            elif link in numbers:
                body = numbers[link]
                if reference == "com":
                    loc = loc + np.array(bodies[body].com)
            else:
                raise CasprImportError(f"{aw} <link>{link}</link>: no such link in {bodies_path}")
            points.append((body, (float(loc[0]), float(loc[1]), float(loc[2]))))
        if len(points) < 2 or points[0][0] != -1:
            raise CasprImportError(
                f"{where}: expected at least two attachments, the first on link 0 (the winch)"
            )
        cables.append(
            CasprCable(
                name=_identifier(
                    element.get("name") or f"cable{len(cables) + 1}", f"c{len(cables) + 1}"
                ),
                points=tuple(points),
                force_min=fmin,
                force_max=fmax,
                pulley=pulley,
            )
        )
    if not cables:
        raise CasprImportError(f'{cables_path}: <cable_set id="{chosen}">: no cables')
    name = os.path.basename(bodies_path)
    for suffix in ("_bodies.xml", ".xml"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    return CasprRobot(
        name=_identifier(name, "caspr_robot"),
        bodies=tuple(bodies),
        cables=tuple(cables),
        source=f"{bodies_path} + {cables_path}",
    )


def _rotating_pulley(
    att: ET.Element, where: str, index: int
) -> Tuple[float, Tuple[float, float, float]]:
    """CASPR's swivelling pulley at the winch (``<base_rotating_pulley>``: ``<fixed_location>``
    the point on the swivel axis where the cable enters, ``<pulley_radius>``,
    ``<cable_entry_vector>`` the direction the cable runs in into it) as (radius, unit axis):
    the robot file's ``[[pulleys]]`` with the route's first waypoint at the fixed location."""
    if index != 0:
        raise CasprImportError(f"{where}: a <base_rotating_pulley> must be the first attachment")
    radius = _numbers(_child(att, "pulley_radius", where).text, where + " <pulley_radius>", 1)[0]
    if not radius > 0.0:
        raise CasprImportError(f"{where} <pulley_radius>: expected a radius > 0 m, got {radius}")
    entry = np.array(
        _numbers(_child(att, "cable_entry_vector", where).text, where + " <cable_entry_vector>", 3)
    )
    norm = float(np.linalg.norm(entry))
    if not norm > 0.0:
        raise CasprImportError(f"{where} <cable_entry_vector>: expected a non-zero direction")
    axis = entry / norm
    return float(radius), (float(axis[0]), float(axis[1]), float(axis[2]))


def _identifier(text: str, fallback: str) -> str:
    cleaned = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in text.strip())
    return cleaned or fallback


def _array(values: Sequence[float]) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def caspr_to_toml(robot: CasprRobot) -> str:
    """The robot-file text (docs/robot-file.md) of an imported CASPR model."""
    lines = [
        f"# Imported from the CASPR model {robot.source} by `cablerobot import caspr`",
        "# (docs/caspr-import.md). CASPR has no winch model: [motor] is a placeholder.",
        f'name = "{robot.name}"',
        f'description = "Imported from CASPR: {robot.name}"',
        "gravity = [0.0, 0.0, -9.81]",
        "",
    ]
    for body in robot.bodies:
        lines += [
            "[[bodies]]",
            f'name = "{body.name}"',
            f"mass = {body.mass!r}",
            f"com = {_array(body.com)}",
            "inertia = [" + ", ".join(_array(row) for row in body.inertia) + "]",
            f"home = {_array(body.home)}",
        ]
        if body.dofs is not None:
            lines.append("dofs = [" + ", ".join(f'"{d}"' for d in body.dofs) + "]")
        lines.append("")
    for cable in robot.cables:
        for i, (b, pos) in enumerate(cable.points):
            lines += [
                "[[points]]",
                f'name = "{cable.name}_{i}"',
                f'body = "{"ground" if b < 0 else robot.bodies[b].name}"',
                f"position = {_array(pos)}",
                "",
            ]
    fmax = max((c.force_max or 0.0) for c in robot.cables) or 1000.0
    radius = 0.05
    lines += [
        "[motor]                       # placeholder: stall torque holds 1.2 x the largest force_max",
        f"drum_radius = {radius}",
        "rotor_inertia = 0.001",
        "damping = 0.0",
        f"stall_torque = {1.2 * fmax * radius!r}",
        "free_speed = 100.0",
        "",
    ]
    for cable in robot.cables:
        lines += [
            "[[cables]]",
            f'name = "{cable.name}"',
            "route = [" + ", ".join(f'"{cable.name}_{i}"' for i in range(len(cable.points))) + "]",
        ]
        if cable.force_min is not None:
            lines.append(f"min_tension = {cable.force_min!r}")
        if cable.force_max is not None:
            lines.append(f"max_tension = {cable.force_max!r}")
        lines.append("")
    for cable in robot.cables:
        if cable.pulley is not None:
            lines += [
                "[[pulleys]]                   # CASPR's <base_rotating_pulley>",
                f'cable = "{cable.name}"',
                f"radius = {cable.pulley[0]!r}",
                f"axis = {_array(cable.pulley[1])}",
                "",
            ]
    lines += ["[limits]", "min_tension = 0.0", "min_cable_distance = 0.0", ""]
    return "\n".join(lines)


def import_caspr(
    bodies_path: str, cables_path: str, out: Optional[str] = None, cable_set: Optional[str] = None
) -> str:
    """Convert a CASPR model; write the robot file to ``out`` (atomically) if given; return
    the TOML text. The text is validated by loading it."""
    if out is not None:
        check_output_path(out, "cablerobot import --out")
    text = caspr_to_toml(read_caspr(bodies_path, cables_path, cable_set))
    # validates; a message names the converted text (not the output file, not yet written)
    Robot.from_toml(text, source=f"<robot file converted from {bodies_path}, {cables_path}>")
    if out is not None:
        write_file(out, text, "cablerobot import --out")
    return text
