"""Study files: parsing, validation and the canonical form (docs/study-file.md).

A study is a frozen value: what to run (robot, trajectory, controller, timing, the
controller's payload), which parameters are uncertain and how they are distributed, the
design that samples them, the outputs and constraints, and how to execute. Its canonical
form (JSON of plain values, the robot file's text included) defines the study id stored in
a results database and, together with a sample's parameter values, the key of each run.
"""

from __future__ import annotations

import difflib
import fnmatch
import hashlib
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

from cablerobot import _core, run_settings
from cablerobot._inputs import read_input_file as _read_input_file
from cablerobot._inputs import read_input_text
from cablerobot.model import Robot, builtin_robot_names, load_robot
from cablerobot.scenario import parse_scenario
from cablerobot.study.distributions import DISTRIBUTIONS, Distribution

__all__ = [
    "StudyFileError",
    "Parameter",
    "Study",
    "load_study",
    "parse_study",
    "canonical_json",
    "KeyMaker",
    "METRICS",
    "noise_seed",
    "run_key",
]

#: Per-run outputs of the closed-loop run function, with their units.
METRICS: Dict[str, str] = {
    "max_tracking_error": "m",
    "peak_torque_ratio": "-",
    "zero_torque_limit_samples": "-",
    "min_torque_margin": "N m",
    "max_abs_torque": "N m",
    "min_tension": "N",
    "min_cable_distance": "m",
    "feasible": "-",
    "dlcc": "kg",
}

CONSTRAINT_NAMES = ("torque", "accuracy", "tension", "interference")
MOTOR_FIELDS = ("drum_radius", "rotor_inertia", "damping", "stall_torque", "free_speed")
COORDINATES = ("x", "y", "z", "psi", "theta", "phi")
HOWS = ("value", "scale", "add")
# Bounds on the sizes a study file can ask for.
MAX_RUNS = 10_000_000
MAX_PARAMETERS = 1000


class StudyFileError(ValueError):
    """A study file that cannot be used: "<file>: <field>: expected <what>, got <what came>"."""


def canonical_json(value: Any) -> str:
    """Sorted-key, compact JSON (floats by repr: exact): the form that is hashed."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=True)


def sha256(text: str) -> str:
    """Hex SHA-256 of the UTF-8 text."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class KeyMaker:
    """The key of a run: SHA-256 of the canonical JSON ``{"params": {...}, "run": "<SHA-256
    of the canonical JSON of the shared run inputs>"}`` (one definition). The shared inputs
    (with the robot file's text, kilobytes) are hashed once, so a key costs one small hash."""

    def __init__(self, run_inputs: Dict[str, Any]):
        self._run = sha256(canonical_json(run_inputs))

    def __call__(self, values: Dict[str, float]) -> str:
        params = canonical_json({k: float(v) for k, v in values.items()})
        return sha256('{"params":' + params + ',"run":"' + self._run + '"}')


def run_key(run_inputs: Dict[str, Any], values: Dict[str, float]) -> str:
    """The key of one run (see :class:`KeyMaker`)."""
    return KeyMaker(run_inputs)(values)


def noise_seed(key: str) -> int:
    """The seed of a run's measurement noise: the first 64 bits of its key. A run stays a pure
    function of its inputs (the same run, in a study or alone, sees the same noise), runs
    differ in their noise, and ``measurement_noise.seed``, part of every key, draws other
    realisations."""
    return int(key[:16], 16)


@dataclass(frozen=True)
class Parameter:
    """An uncertain parameter: a target path, how its value applies, its distribution.

    Targets (docs/study-file.md): ``payload`` (the plant's payload, kg),
    ``payload.position.x|y|z`` (where it attaches on its body), ``bodies.<body>.mass|inertia``,
    ``bodies.<body>.com.x|y|z`` (a body's centre of mass), ``motors.<field>`` (every cable's motor),
    ``cables.<cable>.motor.<field>``, ``points.<point>.x|y|z`` (a waypoint in its body's
    frame), ``initial.<body>.<coordinate>`` (offset of the initial pose). ``how`` is
    ``value`` (the sample is the value), ``scale`` (nominal times sample) or ``add``
    (nominal plus sample).
    """

    name: str
    how: str
    distribution: Distribution
    levels: int = 0  # grid design: the number of levels (0: the design's default)

    def to_dict(self) -> Dict[str, Any]:
        """The parameter as the study file gives it (name, how, distribution, levels)."""
        out = {"name": self.name, "how": self.how, **self.distribution.to_dict()}
        if self.levels:
            out["levels"] = self.levels
        return out


@dataclass(frozen=True)
class Study:
    """A parsed, validated study file (see :func:`load_study`)."""

    name: str
    description: str
    source: str
    robot_name: str
    robot_toml: str
    controller: Dict[str, Any]
    trajectory: Dict[str, Any]
    timing: Dict[str, Any]
    duration: Optional[float]
    plant_payload: float
    model_payload: Optional[float]
    constraints: Dict[str, Any]
    parameters: Tuple[Parameter, ...]
    design: Dict[str, Any]
    time_series: bool
    dlcc: Optional[Dict[str, Any]]
    run_function: str
    batch_size: int
    window: int
    # [measurement_noise]: {"position", "velocity", "seed"} (standard deviations; the study's
    # seed of the realisations), None without noise
    measurement_noise: Optional[Dict[str, Any]] = None
    # The run settings the file gives beyond `timing` (the gain settings, [plant], ...), by the
    # names of the C++ field list; in the run inputs only when there are any.
    settings: Dict[str, Any] = field(default_factory=dict)

    @property
    def parameter_names(self) -> Tuple[str, ...]:
        """Names of the uncertain parameters in design order."""
        return tuple(p.name for p in self.parameters)

    def run_inputs(self) -> Dict[str, Any]:
        """What every run of the study shares (canonical; hashed into each run's key).
        ``measurement_noise`` only when there is noise, so that the keys of the studies
        without it are those they had before it existed."""
        noise = (
            {} if self.measurement_noise is None else {"measurement_noise": self.measurement_noise}
        )
        settings = {} if not self.settings else {"settings": self.settings}
        return {
            **noise,
            **settings,
            "robot_toml": self.robot_toml,
            "robot_name": self.robot_name,
            "controller": self.controller,
            "trajectory": self.trajectory,
            "timing": self.timing,
            "duration": self.duration,
            "plant_payload": self.plant_payload,
            "model_payload": self.model_payload,
            "constraints": self.constraints,
            "time_series": self.time_series,
            "dlcc": self.dlcc,
            "run_function": self.run_function,
            "hows": {p.name: p.how for p in self.parameters},
        }

    def canonical(self) -> Dict[str, Any]:
        """The whole study as plain values (its id is the hash of this)."""
        return {
            "name": self.name,
            "description": self.description,
            "run": self.run_inputs(),
            "parameters": [p.to_dict() for p in self.parameters],
            "design": self.design,
        }

    @property
    def study_id(self) -> str:
        """Hash of the canonical study (equal for studies that run the same runs)."""
        return sha256(canonical_json(self.canonical()))


class _Reader:
    """Typed access to a TOML table with errors that name the file and the field."""

    def __init__(self, source: str, path: str, table: Mapping[str, Any], allowed: Sequence[str]):
        self.source, self.path, self.table = source, path, table
        unknown = [k for k in table if k not in allowed]
        if unknown:
            hint = difflib.get_close_matches(unknown[0], allowed, n=1)
            did_you_mean = f"; did you mean '{hint[0]}'?" if hint else ""
            raise self.error(
                unknown[0], f"unknown key{did_you_mean} (allowed here: {', '.join(allowed)})"
            )

    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, message: str) -> StudyFileError:
        return StudyFileError(f"{self.source}: {self.field(key)}: {message}")

    def expected(self, key: str, what: str, got: Any) -> StudyFileError:
        return self.error(key, f"expected {what}, got {got!r}")

    def number(
        self,
        key: str,
        default: Optional[float] = None,
        positive: bool = False,
        nonnegative: bool = False,
    ) -> float:
        if key not in self.table:
            if default is None:
                raise self.error(key, "missing (a number is required)")
            return default
        value = self.table[key]
        what = "a positive number" if positive else "a number >= 0" if nonnegative else "a number"
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.expected(key, what, value)
        number = float(value)
        if not math.isfinite(number):
            raise self.expected(key, f"a finite number ({what})", value)
        if (positive and not number > 0) or (nonnegative and number < 0):
            raise self.expected(key, what, value)
        return number

    def optional_number(self, key: str, positive: bool = False) -> Optional[float]:
        return self.number(key, positive=positive) if key in self.table else None

    def integer(self, key: str, default: Optional[int], low: int, high: int) -> int:
        if key not in self.table:
            if default is None:
                raise self.error(key, f"missing (an integer in [{low}, {high}] is required)")
            return default
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.expected(key, f"an integer in [{low}, {high}]", value)
        return int(value)

    def string(self, key: str, default: Optional[str] = None, choices: Sequence[str] = ()) -> str:
        if key not in self.table:
            if default is None:
                raise self.error(key, "missing (a string is required)")
            return default
        value = self.table[key]
        if not isinstance(value, str):
            raise self.expected(key, "a string", value)
        if choices and value not in choices:
            raise self.expected(key, "one of " + ", ".join(repr(c) for c in choices), value)
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self.table.get(key, default)
        if not isinstance(value, bool):
            raise self.expected(key, "true or false", value)
        return value

    def numbers(self, key: str, size: Optional[int] = None) -> List[float]:
        value = self.table[key]
        if (
            not isinstance(value, list)
            or not value
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
            or any(not math.isfinite(float(v)) for v in value)
        ):
            raise self.expected(key, "a list of finite numbers", value)
        if size is not None and len(value) != size:
            raise self.expected(key, f"{size} numbers", value)
        return [float(v) for v in value]

    def sub(self, key: str, allowed: Sequence[str]) -> "_Reader":
        value = self.table.get(key, {})
        if not isinstance(value, dict):
            raise self.expected(key, "a table", value)
        return _Reader(self.source, self.field(key), value, allowed)


def _distribution(reader: _Reader) -> Distribution:
    kind = reader.string("distribution", choices=tuple(DISTRIBUTIONS))
    required, optional = DISTRIBUTIONS[kind]
    args: Dict[str, Any] = {}
    for key in required:
        if key not in reader.table:
            raise reader.error(key, f"missing (a {kind} distribution needs {', '.join(required)})")
    for key in required + optional:
        if key not in reader.table:
            continue
        if key in ("values", "weights"):
            args[key] = tuple(reader.numbers(key))
        else:
            args[key] = reader.number(key)
    others = {k for ks in DISTRIBUTIONS.values() for k in ks[0] + ks[1]} - set(required + optional)
    for key in others:
        if key in reader.table:
            raise reader.error(
                key,
                f"not a key of a {kind} distribution (it takes {', '.join(required + optional)})",
            )
    try:
        return Distribution(kind, **args)
    except ValueError as error:
        raise reader.error("distribution", str(error)) from None


def _robot_points(robot: Any) -> List[str]:
    labels: List[str] = []
    for route in robot.cable_routes:
        for label in route:
            if label not in labels:
                labels.append(label)
    return labels


def _expand_parameter_name(
    reader: _Reader, name: str, robot: Any, default_run: bool
) -> List[Tuple[str, str]]:
    """The parameter names a (possibly wildcarded) name stands for, each with its default
    ``how``. Checks each against the robot."""
    if not default_run:
        return [(name, "value")]
    parts = name.split(".")
    if name == "payload":
        return [(name, "value")]
    if parts[0] == "payload" and parts[1:2] != ["position"]:
        raise reader.expected(
            "name",
            "payload (the plant's payload, kg) or payload.position.x|y|z|xyz (where it "
            "attaches on its body, robot file [payload].position)",
            name,
        )
    if parts[:2] == ["payload", "position"]:
        axes = _axes(reader, name, parts, 2)
        return [(f"payload.position.{a}", "add") for a in axes]
    bodies = list(robot.body_names)
    cables = list(robot.cable_names)
    if parts[0] == "bodies" and len(parts) in (3, 4):
        matched = fnmatch.filter(bodies, parts[1])
        if not matched:
            raise reader.expected("name", f"a body among {', '.join(bodies)}", parts[1])
        if len(parts) == 4 and parts[2] == "com":
            axes = _axes(reader, name, parts, 3)
            return [(f"bodies.{b}.com.{a}", "add") for b in matched for a in axes]
        if len(parts) == 4 or parts[2] not in ("mass", "inertia"):
            raise reader.expected("name", "bodies.<body>.mass, .inertia or .com.x|y|z|xyz", name)
        return [(f"bodies.{b}.{parts[2]}", "scale") for b in matched]
    if parts[0] == "motors" and len(parts) == 2:
        if parts[1] not in MOTOR_FIELDS:
            raise reader.expected("name", "motors.<" + "|".join(MOTOR_FIELDS) + ">", name)
        return [(name, "scale")]
    if parts[0] == "cables" and len(parts) == 4 and parts[2] == "motor":
        matched = fnmatch.filter(cables, parts[1])
        if not matched:
            raise reader.expected("name", f"a cable among {', '.join(cables)}", parts[1])
        if parts[3] not in MOTOR_FIELDS:
            raise reader.expected(
                "name", "a motor field among " + ", ".join(MOTOR_FIELDS), parts[3]
            )
        return [(f"cables.{c}.motor.{parts[3]}", "scale") for c in matched]
    if parts[0] == "points" and len(parts) == 3:
        points = _robot_points(robot)
        matched = fnmatch.filter(points, parts[1])
        if not matched:
            raise reader.expected("name", f"a point on a cable among {', '.join(points)}", parts[1])
        axes = _axes(reader, name, parts, 2)
        return [(f"points.{p}.{a}", "add") for p in matched for a in axes]
    if parts[0] == "initial" and len(parts) == 3:
        if parts[1] not in bodies:
            raise reader.expected("name", f"a body among {', '.join(bodies)}", parts[1])
        if parts[2] not in COORDINATES:
            raise reader.expected("name", "a coordinate among " + ", ".join(COORDINATES), parts[2])
        return [(name, "add")]
    raise reader.expected(
        "name",
        "payload, payload.position.<axis>, bodies.<body>.mass|inertia|com.<axis>, "
        "motors.<field>, cables.<cable>.motor.<field>, points.<point>.<axis> or "
        "initial.<body>.<coordinate>",
        name,
    )


def _axes(reader: _Reader, name: str, parts: List[str], index: int) -> List[str]:
    """The axes the last part of a vector parameter's name stands for: ``x``, ``y``, ``z``,
    or several at once (``xyz``, ``xy``, ``xz``, ``yz``)."""
    prefix = ".".join(parts[:index])
    if len(parts) != index + 1:
        raise reader.expected("name", f"{prefix}.x|y|z|xyz", name)
    last = parts[index]
    axes = list(last) if last in ("xyz", "xy", "xz", "yz") else [last]
    if any(a not in ("x", "y", "z") for a in axes):
        raise reader.expected("name", f"{prefix}.x|y|z|xyz", name)
    return axes


def _hows(name: str) -> Tuple[str, ...]:
    """The ``how`` values a parameter target accepts (perturb.py applies them)."""
    parts = name.split(".")
    if name == "payload":
        return ("value",)
    if parts[0] == "points":
        return ("add",)  # a waypoint is moved, never replaced or scaled
    if parts[0] == "bodies" and parts[2] == "inertia":
        return ("scale",)  # scaling keeps the tensor physical; adding would not
    if parts[0] == "initial":
        return ("add",)  # an offset of the start from the path's
    if parts[0] == "payload" or parts[2:3] == ["com"]:
        return ("add", "value")  # positions, often zero: scaling them would do nothing
    return HOWS


_TOP = (
    "name",
    "description",
    "robot",
    "duration",
    "controller",
    "payload",
    "trajectory",
    "timing",
    "plant",
    "constraints",
    "parameters",
    "design",
    "outputs",
    "execution",
    "measurement_noise",
)


# The keys of the canonical `timing` of a study (with "timing", the mode).
_TIMING_KEYS = ("gain_rate", "control_rate", "output_dt", "rtol", "atol", "stop_on_violation")
# The top-level keys a study file reads itself (the scenario reader reads the others).
_STUDY_KEYS = (
    "name",
    "description",
    "robot",
    "constraints",
    "parameters",
    "design",
    "outputs",
    "execution",
    "measurement_noise",
)


def read_input_bytes(path: str) -> bytes:
    """The bytes of a trajectory CSV a study names (hashed into its runs' keys)."""
    return _read_input_file(path, "trajectory file", int(_core.MAX_CSV_FILE_BYTES))


def _scenario(text: str, source: str, base_dir: str, robot: Any) -> Any:
    """The study's run tables read by the C++ scenario reader (for `robot`; a study without a
    robot, which runs its own function, against the built-in dual_stage)."""
    try:
        return parse_scenario(
            text,
            robot if robot is not None else load_robot("dual_stage"),
            source,
            base_dir,
            _STUDY_KEYS,
        )
    except ValueError as error:
        raise StudyFileError(str(error)) from None


def _controller_dict(table: Mapping[str, Any], scenario: Any) -> Dict[str, Any]:
    """The [controller] table as given (the C++ reader has checked it; its type by name), the
    study's canonical form of the controller and what its runs build it from."""
    out: Dict[str, Any] = {"type": scenario.controller.type.name}
    for key, value in table.items():
        if key != "type":  # a number as a float (what the canonical form has always held)
            number = isinstance(value, int) and not isinstance(value, bool)
            out[key] = float(value) if number else value
    return out


def _trajectory_dict(scenario: Any) -> Dict[str, Any]:
    """The trajectory as plain values: the paper path's settings (the keys studies have had)
    and, for CSV samples, the file, its SHA-256 and the spline's boundary."""
    spec = scenario.trajectory
    out: Dict[str, Any] = {}
    if spec.type.name == "paper_path":
        paper = spec.paper
        out = {
            "rotation": bool(paper.rotation),
            "middle": paper.middle.name,
            "middle_scale": float(paper.middle_scale),
            "duration": float(paper.duration),
            "radius": float(paper.radius),
            "middle_offset": [float(v) for v in paper.middle_offset],
            "center": [float(v) for v in paper.center],
        }
    files = {"file": spec.file} if spec.type.name == "samples" else {}
    if spec.type.name == "paper_path" and spec.paper.middle.name == "samples":
        files = {"middle_file": spec.middle_file}
    if files:
        out["type"] = spec.type.name
        out["boundary"] = spec.boundary.name
        for key, path in files.items():
            out[key] = path
            out[key + "_sha256"] = hashlib.sha256(read_input_bytes(path)).hexdigest()
    return out


def parse_study(text: str, source: str = "<string>", base_dir: str = ".") -> Study:
    """Parses study-file text. @raises StudyFileError naming the field."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise StudyFileError(f"{source}: TOML syntax error: {error}") from None
    top = _Reader(source, "", doc, _TOP)
    execution = top.sub("execution", ("batch_size", "window", "run_function"))
    run_function = execution.string("run_function", "")
    default_run = run_function == ""
    if default_run:
        run_function = "cablerobot.study.runs:closed_loop"
    elif ":" not in run_function:
        raise execution.expected("run_function", "'module:function'", run_function)

    robot_name = top.string("robot", "dual_stage" if default_run else "")
    robot_toml = ""
    robot: Any = None
    if robot_name:
        path = robot_name
        if robot_name not in builtin_robot_names():
            path = os.path.join(base_dir, robot_name)
        try:
            robot = load_robot(path)
        except ValueError as error:
            raise top.error("robot", str(error)) from None
        robot_toml = robot.toml
        robot = Robot.from_toml(robot_toml, robot.core.source)

    # The run half: [controller], [payload], [trajectory], [timing], [plant] and the duration
    # are read by the C++ scenario reader, as in a scenario file (docs/scenario-file.md).
    scenario = _scenario(text, source, base_dir, robot)
    sim = scenario.simulation
    controller_dict = _controller_dict(doc.get("controller", {}), scenario)
    plant_payload = float(sim.payload)
    model_payload = (
        float(scenario.controller.model_payload) if scenario.model_payload_given else None
    )
    trajectory_dict = _trajectory_dict(scenario)
    # The timing every study has had (its canonical form, hence the study ids, unchanged) and
    # the other run settings the file gives, by the field list's names.
    timing_dict: Dict[str, Any] = {
        "timing": sim.timing.name,
        **{name: getattr(sim, name) for name in _TIMING_KEYS},
    }
    settings_dict: Dict[str, Any] = {}
    for name, (table, key) in run_settings.FILE_FIELDS.items():
        if name in timing_dict or key not in doc.get(table, {}):
            continue
        value = getattr(sim, name)
        settings_dict[name] = value.name if hasattr(type(value), "__members__") else value
    duration = float(sim.duration) if sim.duration > 0 else None
    if (
        duration is not None
        and "duration" in trajectory_dict
        and duration > trajectory_dict["duration"] * (1 + 1e-12)
    ):
        raise top.error(
            "duration",
            f"expected at most the trajectory's duration ({trajectory_dict['duration']} s), "
            f"got {duration}",
        )

    constraints = top.sub(
        "constraints", ("apply", "max_tracking_error", "min_tension", "min_cable_distance")
    )
    applied = constraints.table.get("apply", list(CONSTRAINT_NAMES))
    if (
        not isinstance(applied, list)
        or not applied
        or any(a not in CONSTRAINT_NAMES for a in applied)
    ):
        raise constraints.expected(
            "apply", "a non-empty list of " + ", ".join(CONSTRAINT_NAMES), applied
        )
    constraints_dict: Dict[str, Any] = {"apply": [c for c in CONSTRAINT_NAMES if c in applied]}
    for key, positive in (
        ("max_tracking_error", True),
        ("min_tension", False),
        ("min_cable_distance", False),
    ):
        if key in constraints.table:
            constraints_dict[key] = constraints.number(key, positive=positive)

    raw_parameters = doc.get("parameters", [])
    if not isinstance(raw_parameters, list) or not all(isinstance(p, dict) for p in raw_parameters):
        raise top.expected("parameters", "an array of tables [[parameters]]", raw_parameters)
    parameters: List[Parameter] = []
    dist_keys = ("distribution",) + tuple(
        sorted({k for ks in DISTRIBUTIONS.values() for k in ks[0] + ks[1]})
    )
    for i, table in enumerate(raw_parameters):
        label = f"parameters[{i}]" if "name" not in table else f"parameters '{table['name']}'"
        reader = _Reader(source, label, table, ("name", "how", "levels") + dist_keys)
        name = reader.string("name")
        distribution = _distribution(reader)
        levels = reader.integer("levels", 0, 0, 10000)
        for expanded, default_how in _expand_parameter_name(reader, name, robot, default_run):
            allowed = _hows(expanded) if default_run else HOWS
            how = reader.string("how", default_how, HOWS)
            if how not in allowed:
                raise reader.expected(
                    "how", f"{' or '.join(repr(h) for h in allowed)} for {expanded}", how
                )
            if any(p.name == expanded for p in parameters):
                raise reader.error("name", f"parameter {expanded!r} is given twice")
            parameters.append(Parameter(expanded, how, distribution, levels))
    if len(parameters) > MAX_PARAMETERS:
        raise top.expected("parameters", f"at most {MAX_PARAMETERS} parameters", len(parameters))

    design = top.sub("design", ("type", "n", "seed", "levels", "second_order", "bootstrap"))
    design_type = design.string("type", "monte_carlo", ("monte_carlo", "sobol", "grid"))
    design_dict: Dict[str, Any] = {"type": design_type}
    if design_type in ("monte_carlo", "sobol"):
        design_dict["n"] = design.integer("n", None, 1, MAX_RUNS)
        design_dict["seed"] = design.integer("seed", 0, 0, 2**63 - 1)
    if design_type == "sobol":
        if not parameters:
            raise design.error("type", "a Sobol' design needs at least one parameter")
        n = design_dict["n"]
        if n & (n - 1):
            raise design.expected("n", "a power of 2 (Sobol' sequences need it)", n)
        design_dict["second_order"] = design.boolean("second_order", False)
        design_dict["bootstrap"] = design.integer("bootstrap", 1000, 10, 100000)
    if design_type == "grid":
        design_dict["levels"] = design.integer("levels", 5, 1, 10000)
        total = 1
        for p in parameters:
            total *= len(p.distribution.grid(p.levels or design_dict["levels"]))
        if total > MAX_RUNS:
            raise design.expected("levels", f"a grid of at most {MAX_RUNS} runs", total)
    elif design_type == "monte_carlo":
        pass
    runs = design_dict.get("n", 0) * (
        (2 * len(parameters) + 2 if design_dict.get("second_order") else len(parameters) + 2)
        if design_type == "sobol"
        else 1
    )
    if runs > MAX_RUNS:
        raise design.expected("n", f"a design of at most {MAX_RUNS} runs", runs)

    measurement_noise = _measurement_noise(top, timing_dict["timing"], default_run)

    outputs = top.sub("outputs", ("time_series", "dlcc"))
    dlcc: Optional[Dict[str, Any]] = None
    if "dlcc" in outputs.table:
        value = outputs.table["dlcc"]
        if value is True:
            value = {}
        if value is False:
            dlcc = None
        elif isinstance(value, dict):
            d = _Reader(source, "outputs.dlcc", value, ("tolerance", "max_payload"))
            dlcc = {
                "tolerance": d.number("tolerance", 0.05, positive=True),
                "max_payload": d.number("max_payload", 20.0, positive=True),
            }
        else:
            raise outputs.expected("dlcc", "true, false or a table (tolerance, max_payload)", value)

    return Study(
        measurement_noise=measurement_noise,
        name=top.string("name"),
        description=top.string("description", ""),
        source=source,
        robot_name=robot_name,
        robot_toml=robot_toml,
        controller=controller_dict,
        trajectory=trajectory_dict,
        timing=timing_dict,
        settings=settings_dict,
        duration=duration,
        plant_payload=plant_payload,
        model_payload=model_payload,
        constraints=constraints_dict,
        parameters=tuple(parameters),
        design=design_dict,
        time_series=outputs.boolean("time_series", False),
        dlcc=dlcc,
        run_function=run_function,
        batch_size=execution.integer("batch_size", 0, 0, 1_000_000),
        window=execution.integer("window", 0, 0, 100_000),
    )


def _measurement_noise(top: _Reader, timing: str, default_run: bool) -> Optional[Dict[str, Any]]:
    """[measurement_noise]: Gaussian noise on the state the controller sees (None: none)."""
    if "measurement_noise" not in top.table:
        return None
    noise = top.sub("measurement_noise", ("position", "velocity", "seed"))
    position = noise.number("position", 0.0, nonnegative=True)
    velocity = noise.number("velocity", 0.0, nonnegative=True)
    seed = noise.integer("seed", 0, 0, 2**63 - 1)
    if position == 0.0 and velocity == 0.0:
        return None  # no noise: the same study as without the table
    if not default_run:
        raise top.error(
            "measurement_noise", "only for the closed-loop runs (not with execution.run_function)"
        )
    if timing == "exact":
        raise top.error(
            "measurement_noise",
            "not with timing.mode = 'exact' (the noise is drawn per control sample or gain "
            "update: use 'sampled' or 'continuous')",
        )
    return {"position": position, "velocity": velocity, "seed": seed}


def load_study(path: str) -> Study:
    """Reads and validates a study file. @raises StudyFileError naming the field."""
    try:  # the robot file's reader: a regular file of bounded size (a FIFO would block)
        text = read_input_text(path, "study file")
    except ValueError as error:
        raise StudyFileError(str(error)) from None
    return parse_study(text, path, os.path.dirname(os.path.abspath(path)))
