"""Redundancy put to work: the middle platform's motion and the robot's design that maximise
the load capacity (docs/optimize.md).

- :class:`MiddlePathSpec`: B's pose along C's path as decision variables, ``B = C + o(phi)``
  per position coordinate and ``o(phi)`` for B's angles, each ``o`` a short Fourier series in
  the path phase ``phi`` (C's angle on the circle, 0 -> 2 pi from rest to rest, so B starts
  and ends at rest and returns to its start), with the admissibility constraints (B at least
  ``min_height_above`` above C, no two cables closer than d_min, every tension >= T_min and
  every motor below its free speed along the path, cable lengths within optional bounds).
- :func:`optimize_middle_path`: CMA-ES (the ``cma`` package) on the closed-form capacity of
  :mod:`cablerobot.capacity`, candidates evaluated in a local process pool, reproducible with
  a seed; :func:`verify` checks the optimum with the closed-loop DLCC (SDRE, every
  constraint, the run's monitors).
- :class:`DesignSpec` / :func:`optimize_design`: the same over the robot's geometry (ring
  radii and anchor angles, B's home height) within bounds read from a file; the result is a
  new robot file.

Every evaluation is a pure function of picklable inputs (the robot travels as its file text).
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing
import os
import signal
import time
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from cablerobot._inputs import MAX_CSV_FILE_BYTES, read_input_text
from cablerobot._outputs import write_file
from cablerobot.capacity import PathCapacity, path_capacity
from cablerobot.dlcc import DLCCSettings, find_dlcc
from cablerobot.model import Robot
from cablerobot.trajectories import PaperPath, SampledTrajectory

__all__ = [
    "MiddlePathSpec",
    "DesignSpec",
    "Evaluation",
    "OptimizerSettings",
    "OptimizationResult",
    "Verification",
    "evaluate_middle_path",
    "evaluate_design",
    "optimize_middle_path",
    "optimize_design",
    "read_design_bounds",
    "verify",
    "read_middle_csv",
    "write_atomic",
    "OptimizationInterrupted",
]

COORDINATES = ("x", "y", "z", "psi", "theta", "phi")
_PENALTY = 100.0  # objective of an inadmissible candidate: above every -capacity
# [m] B exactly at the allowed height (a boundary optimum) is admissible despite rounding.
_HEIGHT_TOLERANCE = 1e-6  # also covers the spline between B's knots
_SOFT_PENALTY = 1e3  # [kg/m] per metre of a geometric violation (1 mm costs 1 kg)


def write_atomic(path: os.PathLike[str] | str, data: str | bytes) -> None:
    """Write `data` to `path` through a temporary file in the same directory and a rename,
    so that a reader never sees a half-written file (the package's one atomic writer,
    ``cablerobot._outputs.write_file``; the directory is created if missing)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    write_file(target, data, "optimize")


def path_phase(t: np.ndarray, duration: float) -> np.ndarray:
    """C's angle on the paper's circle [rad], 0 -> 2 pi: ``4 pi t^2 / T^2`` up to T/2, then
    ``2 pi - 4 pi (t - T)^2 / T^2`` (Eqs. 29-30 unfolded into one turn)."""
    t = np.asarray(t, dtype=float)
    T = float(duration)
    first = 4.0 * math.pi * t**2 / T**2
    second = 2.0 * math.pi - 4.0 * math.pi * (t - T) ** 2 / T**2
    return np.where(t <= 0.5 * T, first, second)


MAX_CSV_ROWS = 1_000_000


def read_middle_csv(path: os.PathLike[str] | str, boundary: str = "clamped") -> SampledTrajectory:
    """B's path from a CSV file: rows ``t, x, y, z, psi, theta, phi`` (the layout of the
    scenario file's ``middle_file``); blank lines and lines starting with '#' are skipped, a
    first row that is not numeric is a header. Raises ValueError naming the file and line."""
    source = str(path)

    try:
        lines = read_input_text(path, "middle path file", MAX_CSV_FILE_BYTES).splitlines()
    except ValueError as e:
        raise ValueError(f"read_middle_csv fails: {e}") from None
    rows: List[List[float]] = []
    header_allowed = True
    for number, line in enumerate(lines, 1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        fields = [x.strip() for x in text.split(",")]
        try:
            values = [float(x) for x in fields]
        except ValueError:
            if header_allowed:
                header_allowed = False
                continue
            raise ValueError(
                f"read_middle_csv fails: {source}:{number}: not a number in {text!r}"
            ) from None
        header_allowed = False
        if len(values) != 7:
            raise ValueError(
                f"read_middle_csv fails: {source}:{number}: {len(values)} columns, expected 7 "
                "(t, x, y, z, psi, theta, phi)"
            )
        rows.append(values)
        if len(rows) > MAX_CSV_ROWS:
            raise ValueError(f"read_middle_csv fails: {source}: more than {MAX_CSV_ROWS} rows")
    if len(rows) < 2:
        raise ValueError(f"read_middle_csv fails: {source}: needs at least 2 rows, got {len(rows)}")
    data = np.array(rows)
    try:
        return SampledTrajectory(data[:, 0], data[:, 1:], boundary)
    except ValueError as e:
        raise ValueError(f"read_middle_csv fails: {source}: {e}") from None


# --------------------------------------------------------------------------------------
# The middle platform's path
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MiddlePathSpec:
    """B's path on the paper's path of a dual-stage robot, as parameters.

    Per coordinate ``j`` of B (x, y, z, psi, theta, phi) the offset is
    ``o_j(phi) = c_j + sum_k a_jk cos(k phi) + b_jk sin(k phi)``, ``k = 1..harmonics``,
    with ``phi`` the path phase (:func:`path_phase`). B's position is C's plus the offset,
    B's angles are the offsets themselves; for z the harmonic part is shifted to a zero
    minimum over the turn, so ``c_z`` is B's lowest height above C. The parameter vector lists,
    per coordinate, ``c``, then ``a_1, b_1, ..., a_K, b_K``. B's samples at ``knots`` times are joined by a clamped
    spline (B at rest at both ends), the trajectory that simulate/dlcc/cablerobot-run use.

    ``constant_bounds`` / ``harmonic_bounds``: (low, high) per coordinate for ``c_j`` and for
    every ``a_jk, b_jk`` [m or rad]. ``min_height_above``: B's lowest allowed height above C
    [m]. ``min_length`` / ``max_length``: optional cable length range [m].
    """

    rotation: bool = False
    duration: float = 20.0
    radius: float = 0.05
    center: Tuple[float, float, float] = (0.0, 0.0, -0.45)
    harmonics: int = 1
    constant_bounds: Tuple[Tuple[float, float], ...] = (
        (-0.10, 0.10),
        (-0.10, 0.10),
        (0.05, 0.40),
        (-0.3, 0.3),
        (-0.3, 0.3),
        (-0.3, 0.3),
    )
    harmonic_bounds: Tuple[Tuple[float, float], ...] = (
        (-0.06, 0.06),
        (-0.06, 0.06),
        (-0.06, 0.06),
        (-0.15, 0.15),
        (-0.15, 0.15),
        (-0.15, 0.15),
    )
    min_height_above: float = 0.05
    min_length: Optional[float] = None
    max_length: Optional[float] = None
    knots: int = 201

    def __post_init__(self) -> None:
        if (
            isinstance(self.harmonics, bool)
            or not isinstance(self.harmonics, int)
            or not 0 <= self.harmonics <= 8
        ):
            raise ValueError(
                f"MiddlePathSpec fails: harmonics must be an integer 0..8, got {self.harmonics!r}"
            )
        if not isinstance(self.knots, int) or not 11 <= self.knots <= 100001:
            raise ValueError(
                f"MiddlePathSpec fails: knots must be an integer 11..100001, got {self.knots!r}"
            )
        for name in ("constant_bounds", "harmonic_bounds"):
            b = np.asarray(getattr(self, name), dtype=float)
            if b.shape != (6, 2) or not np.all(np.isfinite(b)) or np.any(b[:, 0] > b[:, 1]):
                raise ValueError(
                    f"MiddlePathSpec fails: {name} must be 6 finite (low, high) pairs with "
                    f"low <= high, got {getattr(self, name)!r}"
                )
        if not (math.isfinite(self.min_height_above) and self.duration > 0):
            raise ValueError("MiddlePathSpec fails: min_height_above and duration must be finite")

    def with_min_height(self, height: float) -> "MiddlePathSpec":
        """The same spec with B at least `height` above C (and c_z's lower bound there)."""
        bounds = list(self.constant_bounds)
        bounds[2] = (float(height), max(float(height), bounds[2][1]))
        return replace(self, min_height_above=float(height), constant_bounds=tuple(bounds))

    @property
    def per_coordinate(self) -> int:
        """Parameters per coordinate of B (the constant and two per harmonic)."""
        return 1 + 2 * self.harmonics

    @property
    def num_parameters(self) -> int:
        """Length of the parameter vector (six coordinates of B)."""
        return 6 * self.per_coordinate

    def names(self) -> List[str]:
        """Parameter names in vector order (``x.c``, ``x.a1``, ``x.b1``, ...)."""
        out = []
        for c in COORDINATES:
            out.append(f"{c}.c")
            for k in range(1, self.harmonics + 1):
                out += [f"{c}.a{k}", f"{c}.b{k}"]
        return out

    def bounds(self) -> Tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the parameter vector [m or rad]."""
        lo, hi = [], []
        for j in range(6):
            lo.append(self.constant_bounds[j][0])
            hi.append(self.constant_bounds[j][1])
            for _ in range(2 * self.harmonics):
                lo.append(self.harmonic_bounds[j][0])
                hi.append(self.harmonic_bounds[j][1])
        return np.array(lo), np.array(hi)

    def follow(self, height_above: float) -> np.ndarray:
        """Parameters of B following C at `height_above` [m] (x, y = C's, zero angles)."""
        p = np.zeros(self.num_parameters)
        p[2 * self.per_coordinate] = height_above
        return p

    def fixed(self, z: float) -> np.ndarray:
        """Parameters of B held at (cx, cy, z) with zero angles (needs harmonics >= 1)."""
        if self.harmonics < 1:
            raise ValueError("MiddlePathSpec fails: a fixed B needs harmonics >= 1")
        p = np.zeros(self.num_parameters)
        k = self.per_coordinate
        p[0 * k + 1] = -self.radius  # x_C - cx = r cos(phi)
        p[1 * k + 2] = -self.radius  # y_C - cy = r sin(phi)
        p[2 * k] = z - self.center[2]
        return p

    def _check(self, p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        if p.shape != (self.num_parameters,) or not np.all(np.isfinite(p)):
            raise ValueError(
                f"MiddlePathSpec fails: parameters must be {self.num_parameters} finite "
                f"numbers, got shape {p.shape}"
            )
        return p

    def offsets(self, p: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """``o(phi)``: (len(phi), 6). For z, ``c`` is B's *lowest* height above C: the
        harmonic part is shifted so that its minimum over a turn (on a 4096-point grid of
        phi) is zero, which keeps the height constraint ``c_z >= min_height_above`` a bound
        of one parameter instead of a thin feasible set the search would keep leaving."""
        p = self._check(p).reshape(6, self.per_coordinate)
        phi = np.asarray(phi, dtype=float)

        def harmonic(angles: np.ndarray) -> np.ndarray:
            out = np.zeros((angles.size, 6))
            for k in range(1, self.harmonics + 1):
                out += np.cos(k * angles)[:, None] * p[:, 2 * k - 1][None, :]
                out += np.sin(k * angles)[:, None] * p[:, 2 * k][None, :]
            return out

        out = harmonic(phi) + p[:, 0][None, :]
        if self.harmonics:
            grid = np.linspace(0.0, 2.0 * math.pi, 4096, endpoint=False)
            out[:, 2] -= float(np.min(harmonic(grid)[:, 2]))
        result: np.ndarray = out
        return result

    def base_path(self) -> PaperPath:
        """The paper's path of C that B's offsets are added to."""
        return PaperPath(
            rotation=self.rotation, duration=self.duration, radius=self.radius, center=self.center
        )

    def end_effector_samples(self, t: np.ndarray, robot: Robot) -> np.ndarray:
        """C's 6 coordinates on the paper's path at times t: (len(t), 6)."""
        X, _, _ = self.base_path().evaluate(np.asarray(t, dtype=float), robot)
        ee = robot.end_effector
        return np.asarray(X)[:, 6 * ee : 6 * ee + 6]

    def middle_samples(self, p: np.ndarray, robot: Robot) -> Tuple[np.ndarray, np.ndarray]:
        """Knot times and B's 6 coordinates there."""
        if robot.num_bodies != 2:
            raise ValueError(
                f"MiddlePathSpec fails: needs a robot with two moving bodies, "
                f"{robot.name} has {robot.num_bodies}"
            )
        t = np.linspace(0.0, self.duration, self.knots)
        B = self.offsets(p, path_phase(t, self.duration))
        B[:, :3] += self.end_effector_samples(t, robot)[:, :3]
        return t, B

    def trajectory(self, p: np.ndarray, robot: Robot) -> PaperPath:
        """The whole robot's path: C on the paper's path, B from the parameters."""
        t, B = self.middle_samples(p, robot)
        return replace(self.base_path(), middle=SampledTrajectory(t, B, "clamped"))


@dataclass(frozen=True)
class Evaluation:
    """One candidate: its capacity and whether it is admissible.

    ``objective`` is what the optimiser minimises: ``-capacity``, plus 1 kg per mm of a
    geometric violation (height above C, interference, cable lengths); a path broken without
    payload or a model that cannot be evaluated costs ``_PENALTY``. ``violations`` names what
    is broken (and by how much, in the constraint's unit); ``error`` holds the message when
    the model could not be evaluated (e.g. a zero-length cable segment)."""

    capacity_kg: float
    admissible: bool
    objective: float
    violations: Tuple[Tuple[str, float], ...]
    binding: str
    min_height_above: float = math.nan
    min_cable_distance: float = math.nan
    error: str = ""


@dataclass(frozen=True)
class EvaluationSettings:
    """How candidates are rated during the search: a coarser sample grid than the final
    check (the optimum is re-rated on the 1 ms grid and verified in closed loop)."""

    sample_dt: float = 0.02
    stride: int = 5
    height_dt: float = 0.02


def _admissibility(
    cap: PathCapacity, height: float, spec_min_height: float, lengths: Tuple[float, float]
) -> List[Tuple[str, float]]:
    out: List[Tuple[str, float]] = []
    if cap.status == "infeasible_at_zero":
        out.append((f"{cap.binding.constraint} without payload", abs(cap.binding.limit) + 1.0))
    if not cap.interference_ok:
        out.append(("interference", cap.min_cable_distance_limit - cap.min_cable_distance))
    if height < spec_min_height - _HEIGHT_TOLERANCE:
        out.append(("height above C", spec_min_height - height))
    lo, hi = lengths
    if math.isfinite(lo) and float(np.min(cap.min_lengths)) < lo:
        out.append(("cable length (min)", lo - float(np.min(cap.min_lengths))))
    if math.isfinite(hi) and float(np.max(cap.max_lengths)) > hi:
        out.append(("cable length (max)", float(np.max(cap.max_lengths)) - hi))
    return out


def _rate(
    robot: Robot,
    path: Any,
    min_height: float,
    lengths: Tuple[float, float],
    settings: EvaluationSettings,
) -> Tuple[Evaluation, Optional[PathCapacity]]:
    try:
        cap = path_capacity(robot, path, sample_dt=settings.sample_dt, stride=settings.stride)
    except (RuntimeError, ValueError) as e:
        return (
            Evaluation(0.0, False, 10 * _PENALTY, (("model", 1.0),), "", error=str(e)),
            None,
        )
    height = math.inf
    if robot.num_bodies == 2:
        T = float(getattr(path, "duration", 20.0))
        times = np.arange(0.0, T + 1e-12, settings.height_dt)
        X, _, _ = path.evaluate(times, robot)
        X = np.asarray(X)
        ee = robot.end_effector
        mid = 1 - ee
        height = float(np.min(X[:, 6 * mid + 2] - X[:, 6 * ee + 2]))
    violations = _admissibility(
        cap, height, min_height if robot.num_bodies == 2 else -math.inf, lengths
    )
    capacity = cap.payload_kg if math.isfinite(cap.payload_kg) else 1e6
    if cap.status == "infeasible_at_zero":
        objective = _PENALTY + sum(_SOFT_PENALTY * v for _, v in violations[1:])
    else:
        # Geometric violations (height, interference, lengths [m]) are penalised in
        # proportion, so that the search can approach a boundary optimum from both sides;
        # only admissible candidates are ever reported as the optimum.
        objective = -capacity + sum(_SOFT_PENALTY * v for _, v in violations)
    return (
        Evaluation(
            capacity_kg=capacity,
            admissible=not violations,
            objective=objective,
            violations=tuple(violations),
            binding=cap.binding.describe(),
            min_height_above=height,
            min_cable_distance=cap.min_cable_distance,
        ),
        cap,
    )


def _length_bounds(lo: Optional[float], hi: Optional[float]) -> Tuple[float, float]:
    return (-math.inf if lo is None else lo, math.inf if hi is None else hi)


def evaluate_middle_path(
    robot: Robot,
    spec: MiddlePathSpec,
    p: np.ndarray,
    settings: EvaluationSettings = EvaluationSettings(),
) -> Evaluation:
    """Capacity and admissibility of B's path with parameters `p`."""
    path = spec.trajectory(p, robot)
    return _rate(
        robot,
        path,
        spec.min_height_above,
        _length_bounds(spec.min_length, spec.max_length),
        settings,
    )[0]


# --------------------------------------------------------------------------------------
# The robot's design
# --------------------------------------------------------------------------------------
_DESIGN_FIELDS = ("radius", "start_deg", "step_deg")
MAX_DESIGN_PARAMETERS = 32


@dataclass(frozen=True)
class DesignSpec:
    """Geometry parameters within bounds, for a given path.

    ``parameters``: (name, low, high) with names ``rings.<prefix>.radius``,
    ``rings.<prefix>.start_deg``, ``rings.<prefix>.step_deg`` (a ring of the robot file, by
    its prefix) and ``bodies.<name>.home_z`` (a body's home height; for a path with B fixed,
    B is held at its home). ``path``: the path description given to every candidate (its
    fixed middle offset follows B's home height when that is a parameter).
    """

    parameters: Tuple[Tuple[str, float, float], ...]
    path: PaperPath = field(default_factory=PaperPath)
    min_height_above: float = 0.05
    min_length: Optional[float] = None
    max_length: Optional[float] = None

    @property
    def num_parameters(self) -> int:
        """Number of design parameters."""
        return len(self.parameters)

    def names(self) -> List[str]:
        """Design parameter names (robot-file fields) in vector order."""
        return [p[0] for p in self.parameters]

    def bounds(self) -> Tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the design parameters (in their fields' units)."""
        return (
            np.array([p[1] for p in self.parameters], dtype=float),
            np.array([p[2] for p in self.parameters], dtype=float),
        )

    def current(self, robot: Robot) -> np.ndarray:
        """The robot's own values of the parameters."""
        doc = tomllib.loads(robot.toml)
        return np.array([_get_design_value(doc, name, robot.source) for name in self.names()])

    def robot(self, base: Robot, p: np.ndarray) -> Robot:
        """`base` with the parameters set (a new robot, validated by the robot-file parser)."""
        import tomli_w

        doc = tomllib.loads(base.toml)
        for name, value in zip(self.names(), np.asarray(p, dtype=float), strict=True):
            _set_design_value(doc, name, float(value), base.source)
        doc["name"] = f"{doc.get('name', 'robot')}_design"
        doc["description"] = (
            f"{doc.get('description', '')} - geometry optimised by cablerobot optimize design"
        )
        return Robot.from_toml(tomli_w.dumps(doc), f"{base.name} (design candidate)")

    def path_for(self, robot: Robot) -> PaperPath:
        """The path rated for a candidate robot (B fixed at its home when B's height is a
        design parameter)."""
        if self.path.middle == "fixed" and robot.num_bodies == 2:
            mid = 1 - robot.end_effector
            home = robot.home[6 * mid : 6 * mid + 3]
            if any(n.startswith("bodies.") and n.endswith(".home_z") for n in self.names()):
                return replace(
                    self.path, middle_offset=(float(home[0]), float(home[1]), float(home[2]))
                )
        return self.path


def _design_target(doc: Dict[str, Any], name: str, source: str) -> Tuple[Dict[str, Any], str]:
    parts = name.split(".")
    if len(parts) == 3 and parts[0] == "rings" and parts[2] in _DESIGN_FIELDS:
        for ring in doc.get("rings", []):
            if ring.get("prefix") == parts[1]:
                return ring, parts[2]
        prefixes = ", ".join(str(r.get("prefix")) for r in doc.get("rings", [])) or "none"
        raise ValueError(
            f"design fails: {source} has no ring with prefix '{parts[1]}' ({name}; "
            f"its rings: {prefixes})"
        )
    if len(parts) == 3 and parts[0] == "bodies" and parts[2] == "home_z":
        for body in doc.get("bodies", []):
            if body.get("name") == parts[1]:
                return body, "home_z"
        names = ", ".join(str(b.get("name")) for b in doc.get("bodies", [])) or "none"
        raise ValueError(
            f"design fails: {source} has no body named '{parts[1]}' ({name}; its bodies: {names})"
        )
    raise ValueError(
        f"design fails: unknown parameter '{name}': expected rings.<prefix>.radius, "
        "rings.<prefix>.start_deg, rings.<prefix>.step_deg or bodies.<name>.home_z"
    )


def _get_design_value(doc: Dict[str, Any], name: str, source: str) -> float:
    target, key = _design_target(doc, name, source)
    if key == "home_z":
        return float(target["home"][2])
    return float(target[key])


def _set_design_value(doc: Dict[str, Any], name: str, value: float, source: str) -> None:
    target, key = _design_target(doc, name, source)
    if key == "home_z":
        home = list(target["home"])
        home[2] = value
        target["home"] = home
    else:
        target[key] = value


def read_design_bounds(
    path: os.PathLike[str] | str, robot: Robot
) -> Tuple[Tuple[str, float, float], ...]:
    """Parameters and bounds from a TOML file::

        [bounds]
        "rings.A.radius" = [0.5, 0.9]
        "bodies.B.home_z" = [-0.40, -0.15]

    Raises ValueError naming the file and the entry for anything else."""
    source = str(path)

    try:
        text = read_input_text(path, "bounds file")
    except ValueError as e:
        raise ValueError(f"design fails: {e}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"design fails: {source}: {e}") from None
    extra = set(doc) - {"bounds"}
    if extra:
        raise ValueError(
            f"design fails: {source}: unknown tables/keys {sorted(extra)}, expected [bounds]"
        )
    bounds = doc.get("bounds")
    if not isinstance(bounds, dict) or not bounds:
        raise ValueError(f"design fails: {source}: expected a non-empty [bounds] table")
    if len(bounds) > MAX_DESIGN_PARAMETERS:
        raise ValueError(
            f"design fails: {source}: {len(bounds)} parameters, at most {MAX_DESIGN_PARAMETERS}"
        )
    base = tomllib.loads(robot.toml)
    out = []
    for name, value in bounds.items():
        ok = (
            isinstance(value, list)
            and len(value) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        )
        if not ok or not all(math.isfinite(float(v)) for v in value) or value[0] > value[1]:
            raise ValueError(
                f'design fails: {source}: bounds."{name}" must be [low, high] with finite '
                f"low <= high, got {value!r}"
            )
        try:  # the parameter must exist on the robot
            _design_target(base, name, robot.source)
        except ValueError as e:
            reason = str(e).removeprefix("design fails: ")
            raise ValueError(f'design fails: {source}: bounds."{name}": {reason}') from None
        if name.endswith(".radius") and value[0] <= 0:
            raise ValueError(
                f'design fails: {source}: bounds."{name}": a ring radius must be > 0, got {value!r}'
            )
        out.append((str(name), float(value[0]), float(value[1])))
    return tuple(out)


def evaluate_design(
    robot: Robot,
    spec: DesignSpec,
    p: np.ndarray,
    settings: EvaluationSettings = EvaluationSettings(),
) -> Evaluation:
    """Capacity and admissibility of the design with parameters `p` on the spec's path."""
    try:
        candidate = spec.robot(robot, p)
    except ValueError as e:  # the robot-file parser refuses the geometry
        return Evaluation(0.0, False, 10 * _PENALTY, (("robot file", 1.0),), "", error=str(e))
    return _rate(
        candidate,
        spec.path_for(candidate),
        spec.min_height_above,
        _length_bounds(spec.min_length, spec.max_length),
        settings,
    )[0]


# --------------------------------------------------------------------------------------
# The optimiser
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OptimizerSettings:
    """CMA-ES settings. ``max_evaluations`` bounds the work; ``workers`` processes rate the
    candidates (1: in this process); ``seed`` makes the run reproducible; ``sigma0`` is the
    initial step as a fraction of each parameter's range."""

    seed: int = 1
    max_evaluations: int = 1500
    popsize: Optional[int] = None
    workers: int = 2
    sigma0: float = 0.15
    tolfun: float = 1e-4
    evaluation: EvaluationSettings = field(default_factory=EvaluationSettings)

    def __post_init__(self) -> None:
        if not isinstance(self.max_evaluations, int) or not 1 <= self.max_evaluations <= 10**6:
            raise ValueError(
                f"OptimizerSettings fails: max_evaluations must be 1..1e6, got {self.max_evaluations!r}"
            )
        if not isinstance(self.workers, int) or not 1 <= self.workers <= 256:
            raise ValueError(
                f"OptimizerSettings fails: workers must be 1..256, got {self.workers!r}"
            )
        if not (0 < self.sigma0 <= 1):
            raise ValueError(
                f"OptimizerSettings fails: sigma0 must be in (0, 1], got {self.sigma0!r}"
            )


@dataclass(frozen=True)
class Progress:
    """Reported after every generation."""

    evaluations: int
    max_evaluations: int
    best_kg: float
    elapsed: float

    @property
    def eta(self) -> float:
        """Estimated time to the evaluation budget [s] (NaN before the first evaluation)."""
        if self.evaluations <= 0:
            return math.nan
        return self.elapsed * (self.max_evaluations - self.evaluations) / self.evaluations


@dataclass(frozen=True, eq=False)
class OptimizationResult:
    """The best admissible parameters found, their rating, the start's rating, and the best
    objective per generation (``history``: (evaluations, best capacity so far [kg]))."""

    parameters: np.ndarray
    names: Tuple[str, ...]
    evaluation: Evaluation
    start: np.ndarray
    start_evaluation: Evaluation
    evaluations: int
    generations: int
    history: Tuple[Tuple[int, float], ...]
    wall_time: float
    seed: int
    stop: str


@dataclass(frozen=True)
class _Objective:
    """Picklable: rates one candidate given in the unit cube."""

    kind: str  # "middle" | "design"
    robot_toml: str
    robot_source: str
    spec: Any
    lower: Tuple[float, ...]
    upper: Tuple[float, ...]
    settings: EvaluationSettings

    def parameters(self, u: Sequence[float] | np.ndarray) -> np.ndarray:
        lo, hi = np.array(self.lower), np.array(self.upper)
        p: np.ndarray = lo + np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * (hi - lo)
        return p

    def __call__(self, u: Sequence[float] | np.ndarray) -> Evaluation:
        robot = _robot_cached(self.robot_toml, self.robot_source)
        p = self.parameters(u)
        if self.kind == "middle":
            return evaluate_middle_path(robot, self.spec, p, self.settings)
        return evaluate_design(robot, self.spec, p, self.settings)


_ROBOTS: Dict[Tuple[str, str], Robot] = {}


def _robot_cached(text: str, source: str) -> Robot:
    # Per process: parsing the robot file again for every candidate would cost more than
    # rating it. A cache of an immutable value keyed by its full text, not state.
    key = (text, source)
    robot = _ROBOTS.get(key)
    if robot is None:
        robot = Robot.from_toml(text, source)
        _ROBOTS.clear()
        _ROBOTS[key] = robot
    return robot


def _better(a: Evaluation, b: Evaluation) -> bool:
    """Admissible beats inadmissible; then the larger capacity (the smaller objective)."""
    if a.admissible != b.admissible:
        return a.admissible
    return a.objective < b.objective


def _rate_many(objective: _Objective, batch: List[np.ndarray]) -> List[Evaluation]:
    return [objective(u) for u in batch]


def _worker_start(parent: int) -> None:
    """A pool worker's start: Ctrl-C is the parent's to handle (it ends the workers), and
    the worker ends with its parent (Linux: the parent-death signal), so that no worker
    outlives the command holding its stdout."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: the parent's terminate() still ends it
        pass
    if os.getppid() != parent:  # the parent died before prctl
        os._exit(1)


class OptimizationInterrupted(KeyboardInterrupt):
    """Ctrl-C during the search, with what it had found: ``best`` is the best candidate so
    far (``best.admissible`` says whether it may be used; ``parameters`` its values) and
    ``evaluations`` every rated candidate as (parameters, Evaluation)."""

    def __init__(
        self,
        parameters: np.ndarray,
        best: Evaluation,
        evaluations: List[Tuple[np.ndarray, Evaluation]],
        history: List[Tuple[int, float]],
    ) -> None:
        super().__init__("optimize interrupted")
        self.parameters = parameters
        self.best = best
        self.evaluations = evaluations
        self.history = history


def _run_cma(
    objective: _Objective,
    x0: np.ndarray,
    settings: OptimizerSettings,
    progress: Optional[Callable[[Progress], None]],
    rated_out: Optional[List[Tuple[np.ndarray, Any]]] = None,
    bounded: bool = True,
) -> Tuple[np.ndarray, Evaluation, int, int, List[Tuple[int, float]], str]:
    """CMA-ES over `objective` from `x0`; `rated_out`, if given, receives every rated
    (parameters, evaluation), the start first (cablerobot.tune reports them all). With
    `bounded` False CMA-ES searches without its bound handling and the objective clips each
    candidate into the unit cube, so that a face or corner of the box is a region of the search
    space, not a point that CMA-ES's bound transform approaches slowly."""
    import cma

    lo, hi = np.array(objective.lower), np.array(objective.upper)
    span = np.where(hi > lo, hi - lo, 1.0)
    u0 = np.clip((x0 - lo) / span, 0.0, 1.0)
    opts: Dict[str, Any] = {
        "bounds": [0.0, 1.0] if bounded else [None, None],
        "seed": int(settings.seed),
        "maxfevals": settings.max_evaluations,
        "verbose": -9,
        "tolfun": settings.tolfun,
        "tolflatfitness": 10,
    }
    if settings.popsize:
        opts["popsize"] = settings.popsize
    # Parameters whose bounds coincide are constants: CMA-ES searches the others only.
    free = np.flatnonzero(hi > lo)
    if free.size < 2:
        raise ValueError(
            f"optimize fails: CMA-ES needs at least 2 parameters with low < high, got {free.size}"
        )

    def full(v: Sequence[float]) -> np.ndarray:
        u: np.ndarray = u0.copy()
        u[free] = np.asarray(v, dtype=float)
        return u

    es = cma.CMAEvolutionStrategy(u0[free].tolist(), settings.sigma0, opts)
    best_u, best = u0, objective(u0)
    evaluations, generations = 1, 0
    rated_all: List[Tuple[np.ndarray, Evaluation]] = [(objective.parameters(u0), best)]
    history: List[Tuple[int, float]] = [(1, best.capacity_kg if best.admissible else math.nan)]
    t0 = time.perf_counter()
    # multiprocessing.Pool, not concurrent.futures: its terminate() ends the workers at once
    # (a ProcessPoolExecutor left its workers alive after Ctrl-C, holding stdout).
    pool: Any = None
    try:
        if settings.workers > 1:
            pool = multiprocessing.get_context("fork").Pool(
                settings.workers, initializer=_worker_start, initargs=(os.getpid(),)
            )
        while not es.stop():
            asked = es.ask()
            candidates = [full(c) for c in asked]
            if pool is None:
                rated = _rate_many(objective, candidates)
            else:
                chunks = np.array_split(np.arange(len(candidates)), settings.workers)
                parts = [
                    pool.apply_async(_rate_many, (objective, [candidates[i] for i in c]))
                    for c in chunks
                    if len(c)
                ]
                rated = [e for part in parts for e in part.get()]
            es.tell(asked, [e.objective for e in rated])
            evaluations += len(candidates)
            generations += 1
            for c, e in zip(candidates, rated, strict=True):
                rated_all.append((objective.parameters(c), e))
                if _better(e, best):
                    best_u, best = c, e
            history.append((evaluations, best.capacity_kg if best.admissible else math.nan))
            if progress is not None:
                progress(
                    Progress(
                        evaluations,
                        settings.max_evaluations,
                        best.capacity_kg if best.admissible else math.nan,
                        time.perf_counter() - t0,
                    )
                )
    except KeyboardInterrupt:
        if pool is not None:
            pool.terminate()
            pool.join()
            pool = None
        raise OptimizationInterrupted(
            objective.parameters(best_u), best, rated_all, history
        ) from None
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
    stop = ", ".join(f"{k}" for k in es.stop())
    if rated_out is not None:
        rated_out.extend(rated_all)
    return objective.parameters(best_u), best, evaluations, generations, history, stop


def _optimize(
    kind: str,
    robot: Robot,
    spec: Any,
    x0: np.ndarray,
    settings: OptimizerSettings,
    progress: Optional[Callable[[Progress], None]],
) -> OptimizationResult:
    lo, hi = spec.bounds()
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != lo.shape:
        raise ValueError(f"optimize fails: start has {x0.size} parameters, expected {lo.size}")
    if np.any(x0 < lo - 1e-12) or np.any(x0 > hi + 1e-12):
        bad = [
            n
            for n, v, a, b in zip(spec.names(), x0, lo, hi, strict=True)
            if not a - 1e-12 <= v <= b + 1e-12
        ]
        raise ValueError(f"optimize fails: the start lies outside the bounds in {bad}")
    objective = _Objective(
        kind, robot.toml, robot.source, spec, tuple(lo), tuple(hi), settings.evaluation
    )
    t0 = time.perf_counter()
    p, best, evaluations, generations, history, stop = _run_cma(objective, x0, settings, progress)
    start_eval = objective((x0 - lo) / np.where(hi > lo, hi - lo, 1.0))
    return OptimizationResult(
        parameters=p,
        names=tuple(spec.names()),
        evaluation=best,
        start=x0,
        start_evaluation=start_eval,
        evaluations=evaluations,
        generations=generations,
        history=tuple(history),
        wall_time=time.perf_counter() - t0,
        seed=settings.seed,
        stop=stop,
    )


def optimize_middle_path(
    robot: Robot,
    spec: MiddlePathSpec = MiddlePathSpec(),
    settings: OptimizerSettings = OptimizerSettings(),
    start: Optional[np.ndarray] = None,
    progress: Optional[Callable[[Progress], None]] = None,
) -> OptimizationResult:
    """Maximise the closed-form capacity over B's path parameters (CMA-ES, seeded).

    `start` defaults to B following C ``max(min_height_above, constant z low bound)`` above
    (the best of the static scan)."""
    if start is None:
        lo, _ = spec.bounds()
        start = spec.follow(max(spec.min_height_above, spec.constant_bounds[2][0]))
    return _optimize("middle", robot, spec, start, settings, progress)


def optimize_design(
    robot: Robot,
    spec: DesignSpec,
    settings: OptimizerSettings = OptimizerSettings(),
    progress: Optional[Callable[[Progress], None]] = None,
) -> OptimizationResult:
    """Maximise the closed-form capacity over the geometry parameters (CMA-ES, seeded),
    starting from the robot's own values (clipped into the bounds)."""
    lo, hi = spec.bounds()
    start = np.clip(spec.current(robot), lo, hi)
    return _optimize("design", robot, spec, start, settings, progress)


# --------------------------------------------------------------------------------------
# Verification in closed loop
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Verification:
    """The fast capacity on the 1 ms grid and the closed-loop DLCC of the SDRE that knows the
    payload (every constraint, the run's monitors) of one path."""

    capacity: PathCapacity
    dlcc: Any  # cablerobot.DLCCResult

    @property
    def ratio(self) -> float:
        """Closed-loop DLCC over the closed-form capacity."""
        return float(self.dlcc.payload_kg / self.capacity.payload_kg)


def verify(robot: Robot, path: Any, dlcc_settings: Any = None) -> Verification:
    """Closed-form capacity (1 ms grid, margins) and closed-loop DLCC of `path`."""
    cap = path_capacity(robot, path, margins=True)
    res = find_dlcc(robot, path, "sdre", dlcc_settings or DLCCSettings())
    return Verification(cap, res)
