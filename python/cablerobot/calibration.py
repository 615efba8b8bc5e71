"""Kinematic calibration: the geometry of the robot that was built, from encoder readings
(docs/calibration.md).

Measurement model (the model's convention ``l = l0 - r beta``, docs/model.md)::

    beta_i = (l0_i(p) - l_i(X; p)) / r_i(p) + noise,     l0_i = l_i(X_home; nominal) + delta_i

with X the pose at each measurement (unknown: self-calibration from the encoders alone, which
needs more cables than coordinates; or partly measured by a tracker) and p the parameters
chosen by name in a calibration file: ground anchor and body point coordinates
(``points.<P>.<x|y|z>``), the length offsets at homing (``cables.<c>.length_offset``,
``delta_i``) and the drum radii (``cables.<c>.drum_radius``). Pulley and cable-stiffness
parameters come once those models exist.

The solver is weighted nonlinear least squares (scipy's ``least_squares``, trust-region
reflective) over the parameters and every pose together, with the analytic Jacobian: the
cable Jacobian ``L = dl/dX`` of the C++ model, and ``dl/dpoint`` from the unit vectors along
the cable segments (the waypoint positions of the C++ model). The gauge is fixed explicitly:
the parameters that would otherwise be undetermined (for example the world frame when no
tracker measures it) are held at their nominal values (``hold`` in the calibration file); a
parameter set that leaves a combination undetermined is refused, and the combination named.

Every function here is pure; inputs are picklable and results are frozen dataclasses.
"""

from __future__ import annotations

import csv
import io
import math
import os
import tomllib
from dataclasses import dataclass, field, replace
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import tomli_w

from cablerobot.errors import CalibrationError
from cablerobot.kinematics import forward_kinematics
from cablerobot.model import Robot
from cablerobot.study.perturb import plant_robot_toml
from cablerobot.trajectories import paper_path
from cablerobot.workspace import analyse_poses

__all__ = [
    "Noise",
    "Scales",
    "PlanSettings",
    "CalibrationSpec",
    "Measurements",
    "Combination",
    "Identifiability",
    "Plan",
    "Calibration",
    "PathAccuracy",
    "SimulatedData",
    "read_spec",
    "parse_spec",
    "read_measurements",
    "measurements_csv",
    "read_poses",
    "poses_csv",
    "parameter_names",
    "parameter_values",
    "robot_with",
    "predict_angles",
    "identification_jacobian",
    "identifiability",
    "candidate_poses",
    "plan_poses",
    "simulate_measurements",
    "calibrate",
    "path_accuracy",
    "drive_errors",
    "default_path_poses",
    "calibrated_robot_file",
]

COORDINATES = ("x", "y", "z", "psi", "theta", "phi")
_AXES = {"x": 0, "y": 1, "z": 2}
MAX_POSES = 100_000
MAX_CSV_BYTES = 64 << 20
_KINDS = ("ground_anchors", "body_points", "length_offsets", "drum_radii")


# ---------------------------------------------------------------------------------------
# Inputs
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Noise:
    """Standard deviations of the measurements: a motor angle [rad], a tracker position [m]
    and a tracker angle [rad]."""

    encoder: float = 1e-4
    tracker_position: float = 1e-4
    tracker_angle: float = 1e-4


@dataclass(frozen=True)
class Scales:
    """The expected size of each kind of deviation, the column scaling of the identification
    Jacobian: points [m], length offsets [m], drum radii (relative to the nominal radius)."""

    point: float = 1e-3
    length_offset: float = 1e-3
    drum_radius: float = 1e-3


@dataclass(frozen=True)
class PlanSettings:
    """The candidate poses of the planner: a grid of ``grid`` points per axis over the box
    ``home +- box`` [m] of every body's position (the bodies moved together), each also
    tilted by ``+-angle`` [rad] about each axis; kept where the static tensions for
    ``payload`` kg are within the tension limits and no cables interfere."""

    box: Optional[Tuple[float, float, float]] = None  # default: from the robot's size
    grid: int = 5
    angle: float = 0.1
    payload: float = 0.0
    exchange_passes: int = 4


@dataclass(frozen=True)
class CalibrationSpec:
    """A calibration file: which parameters, the noise, the scales, what the tracker
    measures (``"<body>.<coordinate>"``), the planner's settings and the relative threshold
    below which a singular value counts as zero."""

    parameters: Tuple[str, ...]
    noise: Noise = Noise()
    scales: Scales = Scales()
    tracker: Tuple[str, ...] = ()
    plan: PlanSettings = PlanSettings()
    rtol: float = 1e-7
    source: str = "<spec>"


@dataclass(frozen=True, eq=False)
class Measurements:
    """Encoder readings ``angles`` (N, m) [rad] at N poses and, optionally, tracker
    measurements ``tracker`` (N, t) of the coordinates ``tracker_names``."""

    angles: np.ndarray
    tracker_names: Tuple[str, ...] = ()
    tracker: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    source: str = "<measurements>"

    @property
    def num_poses(self) -> int:
        return int(self.angles.shape[0])


# ---------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Combination:
    """A parameter combination the data cannot determine: its name, its singular value
    (scaled units) and its largest components (parameter name, coefficient)."""

    name: str
    singular_value: float
    components: Tuple[Tuple[str, float], ...]


@dataclass(frozen=True, eq=False)
class Identifiability:
    """Singular values (descending) of the weighted, column-scaled identification Jacobian
    with the poses eliminated; the combinations that cannot be identified, named; the
    counting bound on the number of poses; parameters whose holding would fix the gauge."""

    parameters: Tuple[str, ...]
    singular_values: np.ndarray
    condition: float
    identifiable: bool
    combinations: Tuple[Combination, ...]
    rows_per_pose: int
    unknowns_per_pose: int
    min_poses: Optional[int]  # None: a pose gives no more equations than unknowns
    hold_suggestion: Tuple[str, ...]

    def describe(self) -> str:
        lines = [
            f"{len(self.parameters)} parameters, smallest singular value "
            f"{self.singular_values[-1] if self.singular_values.size else 0.0:.4g}, "
            f"condition number {self.condition:.4g}"
        ]
        if self.min_poses is None:
            lines.append(
                f"a pose gives {self.rows_per_pose} equations for {self.unknowns_per_pose} "
                "unknown coordinates: no number of poses identifies anything without a tracker"
            )
        else:
            lines.append(f"at least {self.min_poses} poses are needed (counting bound)")
        for c in self.combinations:
            lines.append(f"not identifiable: {c.name}")
        if self.hold_suggestion:
            lines.append("hold for example: " + ", ".join(self.hold_suggestion))
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class Plan:
    """Planned poses (N, n), the smallest singular value after each added pose of the
    greedy phase, the final smallest singular value and the identifiability."""

    poses: np.ndarray
    candidates: int
    greedy_sigma_min: np.ndarray
    sigma_min: float
    first_full_rank: Optional[int]
    identifiability: Identifiability


@dataclass(frozen=True, eq=False)
class Calibration:
    """The estimate: parameter names, nominal and estimated values, standard deviations and
    covariance (from the stated noise), the poses, the residuals per pose and cable [rad]
    (and tracker coordinate), chi^2 and its degrees of freedom, the calibrated robot file
    text and the encoder-zero cable lengths l0 [m]."""

    parameters: Tuple[str, ...]
    nominal: np.ndarray
    estimate: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    poses: np.ndarray
    angle_residuals: np.ndarray
    tracker_residuals: np.ndarray
    chi2: float
    dof: int
    home_lengths: np.ndarray
    robot_toml: str
    iterations: int
    identifiability: Identifiability

    @property
    def variance_factor(self) -> float:
        """The reduced chi-square, chi^2 / dof (about 1 when the stated noise is right)."""
        return self.chi2 / self.dof if self.dof > 0 else float("nan")

    def robot(self) -> Robot:
        return Robot.from_toml(self.robot_toml, "calibrated robot")


@dataclass(frozen=True, eq=False)
class PathAccuracy:
    """Along a path (K samples): the end-effector position error [m] of the robot driven by
    the nominal model (``before``), and the 1-sigma position error the calibration's
    covariance predicts (``after``), per sample."""

    t: np.ndarray
    before: np.ndarray
    after: np.ndarray


@dataclass(frozen=True, eq=False)
class SimulatedData:
    """Simulated measurements and the truth behind them: true poses (N, n), the true
    parameter values and the encoder-zero lengths."""

    measurements: Measurements
    true_poses: np.ndarray
    true_parameters: np.ndarray
    home_lengths: np.ndarray


# ---------------------------------------------------------------------------------------
# Robot geometry as parameters
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Geometry:
    """The used waypoints of a robot: names, body (-1 ground) and body-frame positions."""

    names: Tuple[str, ...]
    bodies: Tuple[int, ...]
    positions: np.ndarray  # (P, 3)


def _geometry(robot: Robot) -> _Geometry:
    names: List[str] = []
    bodies: List[int] = []
    positions: List[np.ndarray] = []
    at_zero = robot.cable_points(np.zeros(robot.num_coordinates))  # body frames = world
    for route, route_bodies, points in zip(
        robot.cable_routes, robot.cable_route_bodies, at_zero, strict=True
    ):
        for k, label in enumerate(route):
            if label not in names:
                names.append(label)
                bodies.append(int(route_bodies[k]))
                positions.append(np.asarray(points)[k, :])
    return _Geometry(tuple(names), tuple(bodies), np.array(positions).reshape(-1, 3))


def parameter_names(robot: Robot) -> Tuple[str, ...]:
    """Every parameter a calibration file may choose, in the order of the parameter vector:
    point coordinates (cable order of first use), then per cable its length offset and drum
    radius."""
    g = _geometry(robot)
    names = [f"points.{p}.{a}" for p in g.names for a in "xyz"]
    for c in robot.cable_names:
        names += [f"cables.{c}.length_offset", f"cables.{c}.drum_radius"]
    return tuple(names)


def parameter_values(robot: Robot) -> np.ndarray:
    """The robot's own values of :func:`parameter_names` (length offsets zero)."""
    g = _geometry(robot)
    values = list(g.positions.ravel())
    for motor in robot.motors:
        values += [0.0, float(motor.drum_radius)]
    return np.array(values, dtype=float)


def _scale_of(name: str, nominal: float, scales: Scales) -> float:
    if name.startswith("points."):
        return scales.point
    if name.endswith(".length_offset"):
        return scales.length_offset
    return scales.drum_radius * abs(nominal)


def robot_with(nominal: Robot, values: Mapping[str, float], name: Optional[str] = None) -> Robot:
    """The nominal robot with point coordinates and drum radii set (values by parameter
    name; length offsets are not robot-file fields and are ignored). Validated by the
    robot-file parser."""
    return Robot.from_toml(_robot_toml_with(nominal, values, name), f"{nominal.source} (modified)")


def _robot_toml_with(
    nominal: Robot, values: Mapping[str, float], name: Optional[str] = None
) -> str:

    names = parameter_names(nominal)
    base = dict(zip(names, parameter_values(nominal), strict=True))
    params: Dict[str, float] = {}
    hows: Dict[str, str] = {}
    for key, value in values.items():
        if key.startswith("points."):
            delta = float(value) - base[key]
            if delta != 0.0:
                params[key], hows[key] = delta, "add"
        elif key.endswith(".drum_radius"):
            if float(value) != base[key]:
                cable = key.split(".")[1]
                k = f"cables.{cable}.motor.drum_radius"
                params[k], hows[k] = float(value), "value"
    text = plant_robot_toml(nominal, params, hows) if params else nominal.toml
    if name is not None:
        doc = tomllib.loads(text)
        doc["name"] = name
        text = tomli_w.dumps(doc)
    return text


def _rotation(angles: np.ndarray) -> np.ndarray:
    """R = Rz(phi) Ry(theta) Rx(psi) (docs/model.md)."""
    psi, theta, phi = (float(a) for a in angles)
    cx, sx, cy, sy, cz, sz = (
        math.cos(psi),
        math.sin(psi),
        math.cos(theta),
        math.sin(theta),
        math.cos(phi),
        math.sin(phi),
    )
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(rz @ ry @ rx, dtype=float)


class _Model:
    """The measurement model at one parameter vector: a robot built from it, and the
    predictions and their derivatives at poses."""

    def __init__(self, nominal: Robot, full: np.ndarray) -> None:
        self.nominal = nominal
        self.names = parameter_names(nominal)
        self.full = full
        self.geometry = _geometry(nominal)
        self.robot = robot_with(nominal, dict(zip(self.names, full, strict=True)))
        m = nominal.num_cables
        self.points = len(self.geometry.names)
        tail = full[3 * self.points :].reshape(m, 2)
        self.offsets = tail[:, 0]
        self.radii = tail[:, 1]
        self.home_lengths = np.asarray(nominal.cable_lengths(nominal.home)) + self.offsets
        self.index = {label: i for i, label in enumerate(self.geometry.names)}

    def angles(self, X: np.ndarray) -> np.ndarray:
        lengths = np.asarray(self.robot.cable_lengths(X), dtype=float)
        return np.asarray((self.home_lengths - lengths) / self.radii, dtype=float)

    def derivatives(self, X: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """beta (m), d beta / dX (m, n), d beta / d full parameters (m, p_all)."""
        m = self.nominal.num_cables
        lengths = np.asarray(self.robot.cable_lengths(X))
        beta = (self.home_lengths - lengths) / self.radii
        L = np.asarray(self.robot.cable_jacobian(X))
        d_x = -L / self.radii[:, None]
        d_p = np.zeros((m, len(self.full)))
        rotations = [_rotation(X[6 * b + 3 : 6 * b + 6]) for b in range(self.nominal.num_bodies)]
        points = self.robot.cable_points(X)
        for i, (route, bodies) in enumerate(
            zip(self.nominal.cable_routes, self.nominal.cable_route_bodies, strict=True)
        ):
            w = np.asarray(points[i])
            seg = np.diff(w, axis=0)
            u = seg / np.linalg.norm(seg, axis=1)[:, None]
            for k, label in enumerate(route):
                dl_dw = np.zeros(3)
                if k > 0:
                    dl_dw += u[k - 1]
                if k < len(route) - 1:
                    dl_dw -= u[k]
                b = int(bodies[k])
                if b >= 0:
                    dl_dw = dl_dw @ rotations[b]  # dw/dr = R_b
                j = 3 * self.index[label]
                d_p[i, j : j + 3] -= dl_dw / self.radii[i]
            base = 3 * self.points + 2 * i
            d_p[i, base] = 1.0 / self.radii[i]
            d_p[i, base + 1] = -beta[i] / self.radii[i]
        return beta, d_x, d_p


def predict_angles(nominal: Robot, values: Mapping[str, float], poses: Any) -> np.ndarray:
    """Motor angles (N, m) [rad] the model with the parameters ``values`` (by name; the others
    nominal) predicts at ``poses`` (N, n)."""
    full = _full_vector(nominal, values)
    model = _Model(nominal, full)
    P = np.atleast_2d(np.asarray(poses, dtype=float))
    return np.array([model.angles(X) for X in P])


def _full_vector(nominal: Robot, values: Mapping[str, float]) -> np.ndarray:
    names = parameter_names(nominal)
    full = parameter_values(nominal)
    index = {n: i for i, n in enumerate(names)}
    for key, value in values.items():
        if key not in index:
            raise ValueError(f"unknown calibration parameter '{key}'")
        full[index[key]] = float(value)
    return full


# ---------------------------------------------------------------------------------------
# The calibration file
# ---------------------------------------------------------------------------------------
def _fail(source: str, what: str) -> ValueError:
    return ValueError(f"calibration file {source}: {what}")


def _names_or_all(source: str, key: str, value: Any, known: Sequence[str]) -> List[str]:
    if value == "all":
        return list(known)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise _fail(source, f'parameters.{key}: expected "all" or a list of names, got {value!r}')
    for v in value:
        if v not in known:
            raise _fail(
                source,
                f"parameters.{key}: unknown name '{v}' (known: {', '.join(known) or 'none'})",
            )
    return list(value)


def _positive(source: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(source, f"{key}: expected a positive number, got {value!r}")
    if not (math.isfinite(float(value)) and float(value) > 0):
        raise _fail(source, f"{key}: expected a positive number, got {value!r}")
    return float(value)


def _check_keys(source: str, where: str, table: Mapping[str, Any], allowed: Sequence[str]) -> None:
    for key in table:
        if key not in allowed:
            raise _fail(source, f"{where}{key}: unknown key (allowed here: {', '.join(allowed)})")


def parse_spec(text: str, robot: Robot, source: str = "<spec>") -> CalibrationSpec:
    """A calibration file's text (docs/calibration.md) checked against ``robot``.

    Raises
    ------
    ValueError
        Naming the file and the key, what was expected and what came.
    """
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _fail(source, f"TOML syntax error: {e}") from None
    _check_keys(source, "", doc, ("parameters", "noise", "scale", "tracker", "plan", "rtol"))
    params = doc.get("parameters")
    if not isinstance(params, dict):
        raise _fail(source, "expected a [parameters] table")
    _check_keys(source, "parameters.", params, (*_KINDS, "hold"))
    g = _geometry(robot)
    ground = [p for p, b in zip(g.names, g.bodies, strict=True) if b < 0]
    on_bodies = [p for p, b in zip(g.names, g.bodies, strict=True) if b >= 0]
    cables = list(robot.cable_names)
    chosen: List[str] = []
    for p in _names_or_all(source, "ground_anchors", params.get("ground_anchors", []), ground):
        chosen += [f"points.{p}.{a}" for a in "xyz"]
    for p in _names_or_all(source, "body_points", params.get("body_points", []), on_bodies):
        chosen += [f"points.{p}.{a}" for a in "xyz"]
    for c in _names_or_all(source, "length_offsets", params.get("length_offsets", []), cables):
        chosen.append(f"cables.{c}.length_offset")
    for c in _names_or_all(source, "drum_radii", params.get("drum_radii", []), cables):
        chosen.append(f"cables.{c}.drum_radius")
    hold = params.get("hold", [])
    if not isinstance(hold, list) or not all(isinstance(h, str) for h in hold):
        raise _fail(source, f"parameters.hold: expected a list of parameter names, got {hold!r}")
    for h in hold:
        if h not in chosen:
            raise _fail(
                source,
                f"parameters.hold: '{h}' is not among the chosen parameters "
                "(expected a name such as points.A1.x of a chosen point)",
            )
    order = {n: i for i, n in enumerate(parameter_names(robot))}
    free = sorted(set(chosen) - set(hold), key=order.__getitem__)
    if not free:
        raise _fail(source, "no parameter chosen ([parameters] selects none, or holds all)")

    noise_table = doc.get("noise", {})
    if not isinstance(noise_table, dict):
        raise _fail(source, "noise: expected a table")
    _check_keys(source, "noise.", noise_table, ("encoder", "tracker_position", "tracker_angle"))
    noise = Noise(**{k: _positive(source, f"noise.{k}", v) for k, v in noise_table.items()})
    scale_table = doc.get("scale", {})
    if not isinstance(scale_table, dict):
        raise _fail(source, "scale: expected a table")
    _check_keys(source, "scale.", scale_table, ("point", "length_offset", "drum_radius"))
    scales = Scales(**{k: _positive(source, f"scale.{k}", v) for k, v in scale_table.items()})
    tracker: List[str] = []
    tracker_table = doc.get("tracker", {})
    if not isinstance(tracker_table, dict):
        raise _fail(source, "tracker: expected a table")
    _check_keys(source, "tracker.", tracker_table, ("bodies", "coordinates"))
    if tracker_table:
        bodies = tracker_table.get("bodies", [])
        coords = tracker_table.get("coordinates", list(COORDINATES))
        if not isinstance(bodies, list) or not all(b in robot.body_names for b in bodies):
            raise _fail(
                source,
                f"tracker.bodies: expected a list of body names "
                f"({', '.join(robot.body_names)}), got {bodies!r}",
            )
        if not isinstance(coords, list) or not coords or not all(c in COORDINATES for c in coords):
            raise _fail(
                source,
                f"tracker.coordinates: expected a list of {', '.join(COORDINATES)}, got {coords!r}",
            )
        tracker = [f"{b}.{c}" for b in bodies for c in coords]
    plan_table = doc.get("plan", {})
    if not isinstance(plan_table, dict):
        raise _fail(source, "plan: expected a table")
    _check_keys(source, "plan.", plan_table, ("box", "grid", "angle", "payload", "exchange_passes"))
    plan = PlanSettings()
    if "box" in plan_table:
        box = plan_table["box"]
        if not isinstance(box, list) or len(box) != 3:
            raise _fail(source, f"plan.box: expected 3 half-widths [m], got {box!r}")
        hx, hy, hz = (_positive(source, f"plan.box[{i}]", v) for i, v in enumerate(box))
        plan = replace(plan, box=(hx, hy, hz))
    for key in ("grid", "exchange_passes"):
        if key in plan_table:
            v = plan_table[key]
            if isinstance(v, bool) or not isinstance(v, int) or not (1 <= v <= 50):
                raise _fail(source, f"plan.{key}: expected an integer from 1 to 50, got {v!r}")
            plan = replace(plan, grid=v) if key == "grid" else replace(plan, exchange_passes=v)
    if "angle" in plan_table:
        v = plan_table["angle"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < 1.0:
            raise _fail(source, f"plan.angle: expected a number in [0, 1) rad, got {v!r}")
        plan = replace(plan, angle=float(v))
    if "payload" in plan_table:
        v = plan_table["payload"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0:
            raise _fail(source, f"plan.payload: expected a mass >= 0 kg, got {v!r}")
        plan = replace(plan, payload=float(v))
    rtol = doc.get("rtol", 1e-7)
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 0 < rtol < 1:
        raise _fail(source, f"rtol: expected a number in (0, 1), got {rtol!r}")
    return CalibrationSpec(
        parameters=tuple(free),
        noise=noise,
        scales=scales,
        tracker=tuple(tracker),
        plan=plan,
        rtol=float(rtol),
        source=source,
    )


def _read_text(path: os.PathLike[str] | str, what: str, limit: int) -> str:
    source = os.fspath(path)
    try:
        if not os.path.isfile(source):
            why = "it is a directory" if os.path.isdir(source) else "no such regular file"
            raise ValueError(f"cannot read the {what} {source} ({why})")
        size = os.path.getsize(source)
        if size > limit:
            raise ValueError(
                f"cannot read the {what} {source} (it has {size} bytes, more than {limit})"
            )
        with open(source, "rb") as f:
            data = f.read()
    except OSError as e:
        raise ValueError(f"cannot read the {what} {source} ({e.strerror})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"cannot read the {what} {source} (not UTF-8 text)") from None


def read_spec(path: os.PathLike[str] | str, robot: Robot) -> CalibrationSpec:
    """Reads a calibration file (see :func:`parse_spec`)."""
    return parse_spec(_read_text(path, "calibration file", 1 << 20), robot, os.fspath(path))


# ---------------------------------------------------------------------------------------
# CSV files
# ---------------------------------------------------------------------------------------
def _angle_column(cable: str) -> str:
    return f"angle[{cable}]"


def _tracker_column(name: str) -> str:
    return f"tracker[{name}]"


def _pose_column(name: str) -> str:
    return f"X[{name}]"


def _coordinate_names(robot: Robot) -> List[str]:
    return [f"{b}.{c}" for b in robot.body_names for c in COORDINATES]


def _table(text: str, source: str) -> Tuple[List[str], np.ndarray]:
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if r and not (len(r) == 1 and not r[0].strip())]
    if not rows:
        raise ValueError(f"{source}: empty CSV file (expected a header line)")
    header = [h.strip() for h in rows[0]]
    if len(rows) - 1 > MAX_POSES:
        raise ValueError(f"{source}: more than {MAX_POSES} rows")
    values = np.zeros((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise ValueError(
                f"{source}:{i + 2}: {len(row)} fields, expected {len(header)} (the header's)"
            )
        for j, cell in enumerate(row):
            try:
                v = float(cell)
            except ValueError:
                raise ValueError(
                    f"{source}:{i + 2}: column '{header[j]}': not a number: {cell.strip()!r}"
                ) from None
            if not math.isfinite(v):
                raise ValueError(f"{source}:{i + 2}: column '{header[j]}': not finite: {cell!r}")
            values[i, j] = v
    if values.shape[0] == 0:
        raise ValueError(f"{source}: no data rows")
    return header, values


def read_measurements(path: os.PathLike[str] | str, robot: Robot) -> Measurements:
    """Reads a measurement CSV (docs/calibration.md): a column ``pose``, one column
    ``angle[<cable>]`` per cable [rad], optionally ``tracker[<body>.<coordinate>]`` columns.

    Raises
    ------
    ValueError
        Naming the file, the line and the column.
    """
    source = os.fspath(path)
    header, values = _table(_read_text(path, "measurement file", MAX_CSV_BYTES), source)
    angle_cols = [_angle_column(c) for c in robot.cable_names]
    known = {"pose", *angle_cols, *(_tracker_column(n) for n in _coordinate_names(robot))}
    for h in header:
        if h not in known:
            raise ValueError(
                f"{source}: unknown column '{h}' (expected pose, angle[<cable>] for the cables "
                f"{', '.join(robot.cable_names)}, tracker[<body>.<coordinate>])"
            )
    if len(set(header)) != len(header):
        raise ValueError(f"{source}: a column appears twice in the header")
    missing = [c for c in angle_cols if c not in header]
    if missing:
        raise ValueError(f"{source}: missing column(s) {', '.join(missing)}")
    angles = values[:, [header.index(c) for c in angle_cols]]
    tracker_names = tuple(n for n in _coordinate_names(robot) if _tracker_column(n) in header)
    tracker = values[:, [header.index(_tracker_column(n)) for n in tracker_names]]
    return Measurements(angles, tracker_names, tracker.reshape(len(angles), -1), source)


def measurements_csv(robot: Robot, data: Measurements) -> str:
    """The CSV text of measurements (the format :func:`read_measurements` reads)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(
        ["pose"]
        + [_angle_column(c) for c in robot.cable_names]
        + [_tracker_column(n) for n in data.tracker_names]
    )
    for k in range(data.num_poses):
        row = [str(k)] + [repr(float(v)) for v in data.angles[k]]
        row += [repr(float(v)) for v in data.tracker[k]] if data.tracker_names else []
        w.writerow(row)
    return out.getvalue()


def poses_csv(robot: Robot, poses: np.ndarray) -> str:
    """CSV text of poses: ``pose`` and ``X[<body>.<coordinate>]`` columns."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["pose"] + [_pose_column(n) for n in _coordinate_names(robot)])
    for k, X in enumerate(np.atleast_2d(poses)):
        w.writerow([str(k)] + [repr(float(v)) for v in X])
    return out.getvalue()


def read_poses(path: os.PathLike[str] | str, robot: Robot) -> np.ndarray:
    """Reads a poses CSV written by :func:`poses_csv` (N, n)."""
    source = os.fspath(path)
    header, values = _table(_read_text(path, "poses file", MAX_CSV_BYTES), source)
    cols = ["pose"] + [_pose_column(n) for n in _coordinate_names(robot)]
    if header != cols:
        raise ValueError(
            f"{source}: expected the columns {', '.join(cols)}, got {', '.join(header)}"
        )
    return values[:, 1:]


# ---------------------------------------------------------------------------------------
# The identification problem
# ---------------------------------------------------------------------------------------
def _pose_coordinates(robot: Robot) -> np.ndarray:
    """The coordinates the cables determine (non-zero columns of L at home): the unknowns of
    a pose. Others (a point mass's orientation) stay at their home values."""
    L = np.asarray(robot.cable_jacobian(robot.home))
    norms = np.linalg.norm(L, axis=0)
    return np.flatnonzero(norms > 1e-9 * max(1.0, float(norms.max(initial=0.0))))


@dataclass(frozen=True, eq=False)
class _Problem:
    nominal: Robot
    spec: CalibrationSpec
    free: np.ndarray  # indices of the free parameters in the full vector
    scale: np.ndarray  # (p,)
    coords: np.ndarray  # unknown pose coordinates
    tracker_index: np.ndarray  # indices in X of the tracked coordinates
    tracker_sigma: np.ndarray


def _problem(nominal: Robot, spec: CalibrationSpec, tracker_names: Sequence[str]) -> _Problem:
    names = parameter_names(nominal)
    index = {n: i for i, n in enumerate(names)}
    for p in spec.parameters:
        if p not in index:
            raise ValueError(f"unknown calibration parameter '{p}' for robot {nominal.name}")
    free = np.array([index[p] for p in spec.parameters], dtype=int)
    nominal_values = parameter_values(nominal)
    scale = np.array([_scale_of(p, nominal_values[index[p]], spec.scales) for p in spec.parameters])
    coord_names = _coordinate_names(nominal)
    tracker_index = np.array([coord_names.index(t) for t in tracker_names], dtype=int)
    tracker_sigma = np.array(
        [
            spec.noise.tracker_position
            if t.split(".")[-1] in ("x", "y", "z")
            else spec.noise.tracker_angle
            for t in tracker_names
        ]
    )
    return _Problem(
        nominal, spec, free, scale, _pose_coordinates(nominal), tracker_index, tracker_sigma
    )


def _pose_blocks(
    problem: _Problem, model: _Model, poses: np.ndarray
) -> List[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per pose: predicted measurements, and the weighted derivatives with respect to the
    scaled free parameters and to the unknown pose coordinates (rows: cables then tracked
    coordinates)."""
    sigma = problem.spec.noise.encoder
    out = []
    for X in poses:
        beta, d_x, d_p = model.derivatives(X)
        jp = d_p[:, problem.free] * problem.scale[None, :] / sigma
        jx = d_x[:, problem.coords] / sigma
        pred = beta
        if problem.tracker_index.size:
            t = problem.tracker_index.size
            jp = np.vstack([jp, np.zeros((t, jp.shape[1]))])
            sel = np.zeros((t, problem.coords.size))
            for r, c in enumerate(problem.tracker_index):
                where = np.flatnonzero(problem.coords == c)
                if where.size:
                    sel[r, where[0]] = 1.0 / problem.tracker_sigma[r]
            jx = np.vstack([jx, sel])
            pred = np.concatenate([beta, X[problem.tracker_index]])
        out.append((pred, jp, jx))
    return out


def _reduced_blocks(
    blocks: Sequence[Tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> List[np.ndarray]:
    """Per pose: the rows of the parameter Jacobian orthogonal to what the pose can absorb
    (the projection onto the complement of the range of its pose columns)."""
    out = []
    for _, jp, jx in blocks:
        U, s, _ = np.linalg.svd(jx, full_matrices=True)
        rank = int(np.sum(s > 1e-10 * max(1.0, float(s.max(initial=0.0)))))
        out.append(U[:, rank:].T @ jp)
    return out


def identification_jacobian(
    nominal: Robot,
    spec: CalibrationSpec,
    poses: Any,
    values: Optional[Mapping[str, float]] = None,
) -> np.ndarray:
    """The weighted (by the noise), column-scaled (by the scales) identification Jacobian of
    the free parameters at ``poses`` (N, n), with the unknown pose coordinates eliminated
    (rows projected onto what the poses cannot absorb). Its singular values are the square
    roots of the eigenvalues of the parameters' information matrix."""
    problem = _problem(nominal, spec, spec.tracker)
    model = _Model(nominal, _full_vector(nominal, values or {}))
    blocks = _pose_blocks(problem, model, np.atleast_2d(np.asarray(poses, dtype=float)))
    return np.vstack(_reduced_blocks(blocks))


def _candidates_of_gauge(
    problem: _Problem, model: _Model, poses: np.ndarray
) -> List[Tuple[str, np.ndarray]]:
    """Named motions of the parameters that leave every prediction unchanged when no
    measurement fixes them (in full, unscaled parameter coordinates)."""
    nominal = problem.nominal
    g = model.geometry
    names = model.names
    p_all = len(names)
    out: List[Tuple[str, np.ndarray]] = []
    positions = model.full[: 3 * len(g.names)].reshape(-1, 3)
    axes = np.eye(3)
    for a, axis in enumerate("xyz"):
        v = np.zeros(p_all)
        for i, b in enumerate(g.bodies):
            if b < 0:
                v[3 * i + a] = 1.0
        out.append(
            (
                f"the world frame shifted along {axis} (every ground anchor and every pose together)",
                v,
            )
        )
    for a, axis in enumerate("xyz"):
        v = np.zeros(p_all)
        for i, b in enumerate(g.bodies):
            if b < 0:
                v[3 * i : 3 * i + 3] = np.cross(axes[a], positions[i])
        out.append(
            (
                f"the world frame rotated about {axis} (every ground anchor and every pose together)",
                v,
            )
        )
    for body_index, body in enumerate(nominal.body_names):
        for a, axis in enumerate("xyz"):
            v = np.zeros(p_all)
            for i, b in enumerate(g.bodies):
                if b == body_index:
                    v[3 * i + a] = 1.0
            out.append(
                (
                    f"body {body}'s frame shifted along its {axis} (every point on {body}, "
                    f"and {body}'s pose the opposite way)",
                    v,
                )
            )
        for a, axis in enumerate("xyz"):
            v = np.zeros(p_all)
            for i, b in enumerate(g.bodies):
                if b == body_index:
                    v[3 * i : 3 * i + 3] = np.cross(axes[a], positions[i])
            out.append(
                (
                    f"body {body}'s frame rotated about its {axis} (every point on {body}, "
                    f"and {body}'s pose the opposite way)",
                    v,
                )
            )
    v = np.zeros(p_all)
    v[: 3 * len(g.names)] = positions.ravel()
    m = nominal.num_cables
    for i in range(m):
        v[3 * len(g.names) + 2 * i] = model.home_lengths[i]
        v[3 * len(g.names) + 2 * i + 1] = model.radii[i]
    out.append(
        (
            "a common scale of the robot (every point, every pose, every length offset and "
            "drum radius in proportion)",
            v,
        )
    )
    return out


def _analyse(
    problem: _Problem,
    model: _Model,
    poses: np.ndarray,
    reduced: Sequence[np.ndarray],
    rows_per_pose: int,
) -> Identifiability:
    spec = problem.spec
    p = problem.free.size
    J = np.vstack(reduced) if reduced else np.zeros((0, p))
    if J.shape[0] < p:
        J = np.vstack([J, np.zeros((p - J.shape[0], p))])
    _, s, Vt = np.linalg.svd(J, full_matrices=True)
    s = np.concatenate([s, np.zeros(p - s.size)]) if s.size < p else s[:p]
    smax = float(s[0]) if s.size else 0.0
    tol = spec.rtol * max(smax, 1e-300)
    null = Vt[s <= tol] if smax > 0 else Vt
    combos: List[Combination] = []
    names = np.array(spec.parameters)
    if rows_per_pose <= problem.coords.size:
        combos.append(
            Combination(
                f"every parameter: a pose gives {rows_per_pose} equations for "
                f"{problem.coords.size} unknown coordinates (measure poses with a tracker)",
                0.0,
                _components(names, np.ones(p) / math.sqrt(p)),
            )
        )
    elif null.shape[0]:
        named: List[np.ndarray] = []
        for label, v_full in _candidates_of_gauge(problem, model, poses):
            v = v_full[problem.free] / problem.scale
            nv = float(np.linalg.norm(v))
            if nv == 0.0:
                continue
            v = v / nv
            if float(np.linalg.norm(J @ v)) > tol * 10:
                continue
            if float(np.linalg.norm(v - null.T @ (null @ v))) > 1e-6:
                continue
            trial = np.array(named + [v])
            if np.linalg.matrix_rank(trial, tol=1e-8) <= len(named):
                continue
            named.append(v)
            combos.append(Combination(label, float(np.linalg.norm(J @ v)), _components(names, v)))
        for j in range(p):
            if np.linalg.norm(J[:, j]) <= tol:
                v = np.zeros(p)
                v[j] = 1.0
                trial = np.array(named + [v])
                if np.linalg.matrix_rank(trial, tol=1e-8) > len(named):
                    named.append(v)
                    combos.append(
                        Combination(
                            f"{names[j]} has no influence on the data", 0.0, ((names[j], 1.0),)
                        )
                    )
        # What the named motions do not explain: described by its largest components.
        if named:
            Q, _ = np.linalg.qr(np.array(named).T)
            rest = null - (null @ Q) @ Q.T
        else:
            rest = null
        _, sr, Vr = np.linalg.svd(rest, full_matrices=False)
        for k in range(int(np.sum(sr > 1e-6))):
            v = Vr[k]
            combos.append(
                Combination(
                    "the combination "
                    + " ".join(f"{c:+.3g} {n}" for n, c in _components(names, v)),
                    float(np.linalg.norm(J @ v)),
                    _components(names, v),
                )
            )
    hold: Tuple[str, ...] = ()
    if null.shape[0] and rows_per_pose > problem.coords.size:
        import scipy.linalg

        _, _, piv = scipy.linalg.qr(null, pivoting=True)
        hold = tuple(str(names[j]) for j in piv[: null.shape[0]])
    unknowns = problem.coords.size
    extra = rows_per_pose - unknowns
    min_poses = None if extra <= 0 else int(math.ceil(p / extra))
    condition = float(smax / s[-1]) if s.size and s[-1] > 0 else float("inf")
    return Identifiability(
        parameters=spec.parameters,
        singular_values=s,
        condition=condition,
        identifiable=null.shape[0] == 0,
        combinations=tuple(combos),
        rows_per_pose=rows_per_pose,
        unknowns_per_pose=unknowns,
        min_poses=min_poses,
        hold_suggestion=hold,
    )


def _components(names: np.ndarray, v: np.ndarray, count: int = 8) -> Tuple[Tuple[str, float], ...]:
    order = np.argsort(-np.abs(v))
    big = [j for j in order[:count] if abs(v[j]) > 1e-3 * np.abs(v).max()]
    return tuple((str(names[j]), float(v[j])) for j in big)


def identifiability(
    nominal: Robot,
    spec: CalibrationSpec,
    poses: Any,
    values: Optional[Mapping[str, float]] = None,
) -> Identifiability:
    """Which parameters the measurements at ``poses`` (N, n) determine (see
    :class:`Identifiability`), at the parameter values ``values`` (default nominal)."""
    P = np.atleast_2d(np.asarray(poses, dtype=float))
    problem = _problem(nominal, spec, spec.tracker)
    model = _Model(nominal, _full_vector(nominal, values or {}))
    blocks = _pose_blocks(problem, model, P)
    rows = nominal.num_cables + len(spec.tracker)
    return _analyse(problem, model, P, _reduced_blocks(blocks), rows)


# ---------------------------------------------------------------------------------------
# Where to measure
# ---------------------------------------------------------------------------------------
def _default_box(robot: Robot) -> Tuple[float, float, float]:
    g = _geometry(robot)
    ground = g.positions[[b < 0 for b in g.bodies]]
    e = robot.end_effector
    home = robot.home[6 * e : 6 * e + 3]
    span = ground.max(axis=0) - ground.min(axis=0) if ground.size else np.ones(3)
    hx, hy = 0.2 * max(span[0], 1e-3), 0.2 * max(span[1], 1e-3)
    dz = float(np.abs(ground[:, 2] - home[2]).mean()) if ground.size else 1.0
    return (float(hx), float(hy), float(0.2 * max(dz, 1e-3)))


def candidate_poses(nominal: Robot, settings: PlanSettings = PlanSettings()) -> np.ndarray:
    """The planner's candidate set (K, n): a grid of positions around home (every body
    moved by the same offset) times the untilted and six tilted orientations, kept where the
    static tensions are within the limits and no two cables interfere (the workspace
    analysis of docs/workspace.md)."""
    box = settings.box or _default_box(nominal)
    axes = [np.linspace(-h, h, settings.grid) if settings.grid > 1 else np.zeros(1) for h in box]
    offsets = np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T
    tilts = [np.zeros(3)]
    if settings.angle > 0:
        for a in range(3):
            for sign in (-1.0, 1.0):
                t = np.zeros(3)
                t[a] = sign * settings.angle
                tilts.append(t)
    home = np.asarray(nominal.home, dtype=float)
    poses = []
    for d in offsets:
        for t in tilts:
            X = home.copy()
            for b in range(nominal.num_bodies):
                X[6 * b : 6 * b + 3] += d
                X[6 * b + 3 : 6 * b + 6] += t
            poses.append(X)
    P = np.array(poses)
    result = analyse_poses(
        nominal, P, payload_range=(settings.payload, settings.payload), capacity=False
    )
    keep = (
        np.asarray(result.valid, dtype=bool)
        & np.asarray(result.wrench_feasible, dtype=bool)
        & np.asarray(result.interference_free, dtype=bool)
    )
    return np.asarray(P[keep], dtype=float)


def _lambda_min(F: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(F)[0])


def plan_poses(
    nominal: Robot,
    spec: CalibrationSpec,
    count: int,
    candidates: Optional[np.ndarray] = None,
) -> Plan:
    """Chooses ``count`` poses from the candidates (default :func:`candidate_poses`) that
    maximise the smallest singular value of the identification Jacobian.

    Algorithm: a greedy phase adds, one at a time, the candidate that maximises
    ``log det(F + eps I)`` (F the parameters' information matrix, the sum of the candidates'
    own; D-optimal, which makes progress while F is still singular), then exchange passes
    (Fedorov) replace a chosen pose by a candidate while that raises the smallest eigenvalue
    of F (E-optimal), at most ``spec.plan.exchange_passes`` passes.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"plan_poses fails: count must be an integer >= 1, got {count!r}")
    C = candidate_poses(nominal, spec.plan) if candidates is None else np.asarray(candidates)
    if C.shape[0] < count:
        raise CalibrationError(
            f"plan_poses fails: only {C.shape[0]} statically feasible candidate poses for "
            f"{count} poses (widen [plan] box or grid)"
        )
    problem = _problem(nominal, spec, spec.tracker)
    model = _Model(nominal, parameter_values(nominal))
    reduced = _reduced_blocks(_pose_blocks(problem, model, C))
    info = np.array([R.T @ R for R in reduced])  # (K, p, p)
    p = problem.free.size
    eps = 1e-9 * float(np.trace(info.sum(axis=0))) / p + 1e-300
    chosen: List[int] = []
    F = np.zeros((p, p))
    greedy = []
    first_full = None
    for step in range(count):
        best, best_value = -1, -np.inf
        for k in range(C.shape[0]):
            if k in chosen:
                continue
            value = float(np.linalg.slogdet(F + info[k] + eps * np.eye(p))[1])
            if value > best_value:
                best, best_value = k, value
        chosen.append(best)
        F = F + info[best]
        lam = max(_lambda_min(F), 0.0)
        greedy.append(math.sqrt(lam))
        if first_full is None and lam > spec.rtol**2 * float(np.linalg.eigvalsh(F)[-1]):
            first_full = step + 1
    current = _lambda_min(F)
    for _ in range(spec.plan.exchange_passes):
        improved = False
        for slot in range(len(chosen)):
            base = F - info[chosen[slot]]
            best_k, best_value = -1, current
            for k in range(C.shape[0]):
                if k in chosen:
                    continue
                value = _lambda_min(base + info[k])
                if value > best_value * (1 + 1e-9):
                    best_k, best_value = k, value
            if best_k >= 0:
                F = base + info[best_k]
                chosen[slot] = best_k
                current = best_value
                improved = True
        if not improved:
            break
    poses = C[chosen]
    rows = nominal.num_cables + len(spec.tracker)
    ident = _analyse(problem, model, poses, [reduced[k] for k in chosen], rows)
    return Plan(
        poses=poses,
        candidates=int(C.shape[0]),
        greedy_sigma_min=np.array(greedy),
        sigma_min=float(ident.singular_values[-1]),
        first_full_rank=first_full,
        identifiability=ident,
    )


# ---------------------------------------------------------------------------------------
# Simulated data
# ---------------------------------------------------------------------------------------
def simulate_measurements(
    true_robot: Robot,
    poses: Any,
    noise: Noise,
    *,
    seed: int,
    tracker: Sequence[str] = (),
    homing_offsets: Optional[Any] = None,
    nominal: Optional[Robot] = None,
) -> SimulatedData:
    """Encoder readings (and tracker measurements of the coordinates ``tracker``) at
    ``poses`` (N, n) of ``true_robot``, with seeded Gaussian noise: ``beta = (l0 -
    l(X))/r + noise``, ``l0 = l(X_home) + homing_offsets`` of the true robot (the encoders
    zeroed at home). ``true_parameters`` are the true values of :func:`parameter_names` of
    ``nominal`` (default the true robot), the length offsets relative to the nominal
    robot's home lengths."""
    P = np.atleast_2d(np.asarray(poses, dtype=float))
    m = true_robot.num_cables
    offsets = np.zeros(m) if homing_offsets is None else np.asarray(homing_offsets, dtype=float)
    if offsets.shape != (m,):
        raise ValueError(f"simulate_measurements fails: homing_offsets must have shape ({m},)")
    l0 = np.asarray(true_robot.cable_lengths(true_robot.home)) + offsets
    radii = np.array([float(mt.drum_radius) for mt in true_robot.motors])
    rng = np.random.default_rng(seed)
    angles = np.array([(l0 - np.asarray(true_robot.cable_lengths(X))) / radii for X in P])
    angles = angles + rng.normal(0.0, noise.encoder, angles.shape)
    names = _coordinate_names(true_robot)
    for t in tracker:
        if t not in names:
            raise ValueError(f"simulate_measurements fails: unknown tracker coordinate '{t}'")
    idx = [names.index(t) for t in tracker]
    sig = np.array(
        [
            noise.tracker_position if t.split(".")[-1] in ("x", "y", "z") else noise.tracker_angle
            for t in tracker
        ]
    )
    tr = P[:, idx] + rng.normal(0.0, 1.0, (P.shape[0], len(idx))) * sig[None, :]
    ref = nominal or true_robot
    true_params = parameter_values(true_robot)
    ref_home = np.asarray(ref.cable_lengths(ref.home))
    pts = 3 * len(_geometry(true_robot).names)
    true_params[pts::2] = l0 - ref_home
    return SimulatedData(
        measurements=Measurements(angles, tuple(tracker), tr.reshape(P.shape[0], -1), "simulated"),
        true_poses=P,
        true_parameters=true_params,
        home_lengths=l0,
    )


# ---------------------------------------------------------------------------------------
# Calibration
# ---------------------------------------------------------------------------------------
def _initial_poses(nominal: Robot, data: Measurements, problem: _Problem) -> np.ndarray:
    home_lengths = np.asarray(nominal.cable_lengths(nominal.home))
    radii = np.array([float(mt.drum_radius) for mt in nominal.motors])
    poses = []
    guess = np.asarray(nominal.home, dtype=float)
    for k in range(data.num_poses):
        lengths = home_lengths - radii * data.angles[k]
        if np.any(lengths <= 0):
            raise CalibrationError(
                f"calibrate fails: {data.source}: pose {k}: the motor angles give a cable "
                f"length <= 0 with the nominal drum radii (cable "
                f"{nominal.cable_names[int(np.argmin(lengths))]})"
            )
        fk = forward_kinematics(nominal, lengths, guess, starts=4)
        X = np.asarray(fk.X, dtype=float).copy()
        if data.tracker_names:
            X[problem.tracker_index] = data.tracker[k]
        poses.append(X)
    return np.array(poses)


def calibrate(
    nominal: Robot,
    data: Measurements,
    spec: CalibrationSpec,
    *,
    max_iterations: int = 50,
) -> Calibration:
    """Estimates the free parameters of ``spec`` and every pose from ``data`` (weighted
    nonlinear least squares, analytic Jacobian; docs/calibration.md).

    Raises
    ------
    CalibrationError
        If the parameters cannot be identified from the data (the message names the
        combinations and suggests what to hold), or the solver does not converge.
    ValueError
        If the data does not fit the robot.
    """
    from scipy.optimize import least_squares

    m = nominal.num_cables
    if data.angles.ndim != 2 or data.angles.shape[1] != m:
        raise ValueError(
            f"calibrate fails: {data.source}: expected {m} motor angles per pose, got shape "
            f"{data.angles.shape}"
        )
    problem = _problem(nominal, spec, data.tracker_names)
    N = data.num_poses
    nc = problem.coords.size
    p = problem.free.size
    rows = m + len(data.tracker_names)
    X0 = _initial_poses(nominal, data, problem)
    full0 = parameter_values(nominal)
    model0 = _Model(nominal, full0)
    ident = _analyse(problem, model0, X0, _reduced_blocks(_pose_blocks(problem, model0, X0)), rows)
    if not ident.identifiable:
        raise CalibrationError(
            "calibrate fails: the parameters cannot be identified from "
            f"{data.source} ({N} poses): "
            + "; ".join(c.name for c in ident.combinations)
            + (
                f". Hold for example {', '.join(ident.hold_suggestion)} ([parameters] hold), "
                "or add tracker measurements"
                if ident.hold_suggestion
                else ""
            )
        )
    measured = np.hstack([data.angles, data.tracker]) if data.tracker_names else data.angles
    sig = np.concatenate([np.full(m, spec.noise.encoder), problem.tracker_sigma])
    cache: Dict[bytes, Tuple[_Model, List[Tuple[np.ndarray, np.ndarray, np.ndarray]]]] = {}

    def unpack(z: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        full = full0.copy()
        full[problem.free] += z[:p] * problem.scale
        poses = X0.copy()
        poses[:, problem.coords] = z[p:].reshape(N, nc)
        return full, poses

    def evaluate(z: np.ndarray) -> List[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
        key = z.tobytes()
        if key not in cache:
            cache.clear()
            full, poses = unpack(z)
            try:
                model = _Model(nominal, full)
            except ValueError as e:  # the robot-file parser refuses the geometry
                raise CalibrationError(f"calibrate fails: an iterate is not a robot: {e}") from None
            cache[key] = (model, _pose_blocks(problem, model, poses))
        return cache[key][1]

    def residuals(z: np.ndarray) -> np.ndarray:
        blocks = evaluate(z)
        return np.concatenate([(blocks[k][0] - measured[k]) / sig for k in range(N)])

    def jacobian(z: np.ndarray) -> np.ndarray:
        blocks = evaluate(z)
        J = np.zeros((N * rows, p + N * nc))
        for k, (_, jp, jx) in enumerate(blocks):
            J[k * rows : (k + 1) * rows, :p] = jp
            J[k * rows : (k + 1) * rows, p + k * nc : p + (k + 1) * nc] = jx
        return J

    z0 = np.concatenate([np.zeros(p), X0[:, problem.coords].ravel()])
    try:
        sol = least_squares(
            residuals,
            z0,
            jac=jacobian,
            method="trf",
            x_scale="jac",
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
            max_nfev=max_iterations,
        )
    except RuntimeError as e:
        if isinstance(e, CalibrationError):
            raise
        raise CalibrationError(f"calibrate fails: {e}") from None
    if sol.status <= 0:
        raise CalibrationError(
            f"calibrate fails: the least-squares solver stopped after {sol.nfev} evaluations "
            f"without converging ({sol.message})"
        )
    full, poses = unpack(sol.x)
    r = residuals(sol.x)
    # The covariance of the parameters: the inverse of their information matrix with the
    # poses eliminated (the Schur complement of the normal equations), from the reduced
    # identification Jacobian at the solution.
    reduced = _reduced_blocks(evaluate(sol.x))
    J_red = np.vstack(reduced)
    _, s, Vt = np.linalg.svd(J_red, full_matrices=False)
    if s.size < p or s[-1] <= spec.rtol * s[0]:
        raise CalibrationError(
            "calibrate fails: the identification Jacobian at the solution is rank deficient "
            f"(smallest singular value {s[-1] if s.size else 0.0:.3g}): the data does not "
            "determine the estimate"
        )
    cov_scaled = (Vt.T / s**2) @ Vt
    S = np.diag(problem.scale)
    cov = S @ cov_scaled @ S
    model = _Model(nominal, full)
    res = r.reshape(N, rows) * sig[None, :]
    estimate = full[problem.free]
    values = dict(zip(parameter_names(nominal), full, strict=True))
    toml_text = _robot_toml_with(nominal, values)
    dof = N * rows - (p + N * nc)
    ident_final = _analyse(problem, model, poses, reduced, rows)
    return Calibration(
        parameters=spec.parameters,
        nominal=full0[problem.free],
        estimate=estimate,
        std=np.sqrt(np.diag(cov)),
        covariance=cov,
        poses=poses,
        angle_residuals=res[:, :m],
        tracker_residuals=res[:, m:],
        chi2=float(r @ r),
        dof=int(dof),
        home_lengths=model.home_lengths,
        robot_toml=toml_text,
        iterations=int(sol.nfev),
        identifiability=ident_final,
    )


def calibrated_robot_file(result: Calibration, nominal: Robot, data_source: str) -> str:
    """The calibrated robot file: the nominal file with the estimated points and drum radii,
    a header comment with the encoder-zero lengths (not robot-file fields)."""
    doc = tomllib.loads(result.robot_toml)
    doc["description"] = (
        f"{doc.get('description', '')} - calibrated by cablerobot calibrate from {data_source}"
    ).strip(" -")
    lines = [
        f"# Calibrated from {data_source}: {len(result.parameters)} parameters, chi^2 / dof = "
        f"{result.variance_factor:.4g}.",
        "# Encoder-zero cable lengths l0 [m] (l = l0 - r beta; not robot-file fields):",
    ]
    for name, l0 in zip(nominal.cable_names, result.home_lengths, strict=True):
        lines.append(f"#   {name} = {l0:.9f}")
    return "\n".join(lines) + "\n" + tomli_w.dumps(doc)


# ---------------------------------------------------------------------------------------
# Accuracy along a path
# ---------------------------------------------------------------------------------------
def default_path_poses(robot: Robot, samples: int = 81) -> Tuple[np.ndarray, np.ndarray]:
    """The paper's path (docs/simulation.md) centred on the end-effector's home (and, for a
    dual-stage robot, the middle body held at its home): times and poses (K, n)."""
    e = robot.end_effector
    home = robot.home
    center = tuple(float(v) for v in home[6 * e : 6 * e + 3])
    kwargs: Dict[str, Any] = {"center": center}
    if robot.num_bodies == 2:
        mid = 1 - e
        kwargs["middle_offset"] = tuple(float(v) for v in home[6 * mid : 6 * mid + 3])
    path = paper_path(**kwargs)
    t = np.linspace(0.0, path.duration, samples)
    X, _, _ = path.evaluate(t, robot)
    return t, np.asarray(X)


def drive_errors(
    nominal: Robot,
    model_values: Mapping[str, float],
    plant_values: Mapping[str, float],
    poses: Any,
) -> np.ndarray:
    """End-effector position errors [m] (K,) of a plant (the parameters ``plant_values``, by
    name; the others nominal) driven to ``poses`` (K, n) by the motor angles a model (the
    parameters ``model_values``) computes for them: the plant's pose from its cable lengths
    ``l0 - r beta`` by forward kinematics."""
    model = _Model(nominal, _full_vector(nominal, model_values))
    plant = _Model(nominal, _full_vector(nominal, plant_values))
    e = nominal.end_effector
    out = []
    for X in np.atleast_2d(np.asarray(poses, dtype=float)):
        lengths = plant.home_lengths - plant.radii * model.angles(X)
        fk = forward_kinematics(plant.robot, lengths, X, tolerance=1e-13)
        out.append(float(np.linalg.norm(fk.X[6 * e : 6 * e + 3] - X[6 * e : 6 * e + 3])))
    return np.array(out)


def path_accuracy(
    nominal: Robot,
    result: Calibration,
    spec: CalibrationSpec,
    samples: int = 81,
) -> PathAccuracy:
    """Along the paper's path (:func:`default_path_poses`): ``before``, the end-effector
    position error [m] of the calibrated robot driven by the nominal model's motor angles
    (the nominal model's error, if the calibration is right; :func:`drive_errors`);
    ``after``, the 1-sigma position error of the end-effector the covariance predicts,
    ``sqrt(trace(C_pos))`` with ``C_pos`` the covariance propagated through the forward
    kinematics, ``dX = -(d beta/dX)^+ (d beta/dp) dp`` at fixed motor angles."""
    t, path = default_path_poses(nominal, samples)
    estimate = dict(zip(result.parameters, result.estimate, strict=True))
    before = drive_errors(nominal, {}, estimate, path)
    cal = _Model(nominal, _full_vector(nominal, estimate))
    problem = _problem(nominal, spec, ())
    e = nominal.end_effector
    after = []
    for X in path:
        _, d_x, d_p = cal.derivatives(X)
        dX = -np.linalg.pinv(d_x) @ d_p[:, problem.free]  # (n, p): pose change per parameter
        Cx = dX @ result.covariance @ dX.T
        after.append(math.sqrt(max(float(np.trace(Cx[6 * e : 6 * e + 3, 6 * e : 6 * e + 3])), 0.0)))
    return PathAccuracy(t=t, before=before, after=np.array(after))
