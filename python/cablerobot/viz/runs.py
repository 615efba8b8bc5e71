"""Saved runs for the animations: the samples an animation needs, read from what
``cablerobot simulate --out`` and :class:`cablerobot.SimulationResult` write (``.npz`` from
:meth:`~cablerobot.SimulationResult.save_npz`, ``.csv`` from
:meth:`~cablerobot.SimulationResult.save_csv` or the executable ``cablerobot-run``).

A ``.npz`` names its robot: runs made since this module exist carry the robot file's text
(``settings["robot_toml"]``), older ones its name (enough for a built-in robot). A ``.csv``
carries no robot: pass it, and its header is checked against the robot's columns
(``cablerobot._core.sample_column_names``).
"""

from __future__ import annotations

import csv
import io
import os
import zipfile
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

from cablerobot import _core
from cablerobot._inputs import read_input_file, read_input_text
from cablerobot.model import Robot, builtin_robot_names, load_robot
from cablerobot.simulation import SimulationResult

__all__ = ["RunSamples", "run_samples", "load_run"]

PathLike = Union[str, "os.PathLike[str]"]

#: The largest saved run read [bytes]; a run records at most 3.2e7 values (256 MB as
#: float64), about 0.8 GB as CSV text at 17 digits.
MAX_RUN_FILE_BYTES = 1 << 30


@dataclass(frozen=True)
class RunSamples:
    """The samples of one run that an animation shows (N samples, n coordinates, m cables).

    Attributes
    ----------
    t : ndarray (N,)
        [s].
    X, X_desired : ndarray (N, n)
        Coordinates and desired coordinates.
    torques, tensions, torque_margin : ndarray (N, m)
        [N m], [N], [N m] (``torque_margin = envelope - |torque|``, the recorder's).
    position_error : ndarray (N,)
        End-effector position error [m].
    label : str
        What the run was (robot, controller, payload), for titles.
    """

    t: np.ndarray
    X: np.ndarray
    X_desired: np.ndarray
    torques: np.ndarray
    tensions: np.ndarray
    torque_margin: np.ndarray
    position_error: np.ndarray
    label: str

    @property
    def torque_limits(self) -> np.ndarray:
        """The envelope at every sample and motor [N m], ``margin + |torque|``."""
        limits: np.ndarray = self.torque_margin + np.abs(self.torques)
        return limits


def _label(settings: Dict[str, Any]) -> str:
    parts = [str(settings.get("robot", "run"))]
    if "controller" in settings:
        parts.append(str(settings["controller"]))
    if "payload" in settings:
        text = f"payload {float(settings['payload']):g} kg"
        model = settings.get("model_payload")
        if model is not None and float(model) != float(settings["payload"]):
            text += f" (controller assumes {float(model):g} kg)"
        parts.append(text)
    return ", ".join(parts)


def run_samples(result: Any, robot: Robot) -> RunSamples:
    """The samples of a :class:`cablerobot.SimulationResult` (or any object with its arrays),
    checked against `robot`'s sizes.

    Raises
    ------
    ValueError
        If the arrays do not fit the robot (another robot's run) or the run has no sample.
    """
    n, m = robot.num_coordinates, robot.num_cables
    arrays = {}
    for name, width in (
        ("X", n),
        ("X_desired", n),
        ("torques", m),
        ("tensions", m),
        ("torque_margin", m),
    ):
        value = np.asarray(getattr(result, name), dtype=float)
        if value.ndim != 2 or value.shape[1] != width:
            raise ValueError(
                f"run_samples fails: {name} has shape {value.shape}, expected (N, {width}) for "
                f"robot {robot.name!r} ({n} coordinates, {m} cables): is this the run's robot?"
            )
        arrays[name] = value
    t = np.asarray(result.t, dtype=float)
    error = np.asarray(result.position_error, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError("run_samples fails: the run has no sample")
    for name, value in arrays.items():
        if value.shape[0] != t.size:
            raise ValueError(f"run_samples fails: {name} has {value.shape[0]} rows, t has {t.size}")
    if error.shape != t.shape:
        raise ValueError(f"run_samples fails: position_error has shape {error.shape}, t {t.shape}")
    if np.any(np.diff(t) < 0):
        raise ValueError("run_samples fails: the sample times decrease")
    settings = getattr(result, "settings", None) or {}
    return RunSamples(t=t, position_error=error, label=_label(settings), **arrays)


def _robot_of_npz(settings: Dict[str, Any], path: str) -> Robot:
    toml = settings.get("robot_toml")
    if toml:
        return Robot.from_toml(str(toml), str(settings.get("robot_source", path)))
    name = str(settings.get("robot", ""))
    if name in builtin_robot_names():
        return load_robot(name)
    raise ValueError(
        f"load_run fails: {path} names robot {name!r}, which is not built in and whose file "
        f"the run does not carry: pass the robot (--robot FILE)"
    )


def _read_csv(path: str, robot: Robot) -> RunSamples:
    columns = list(_core.sample_column_names(robot.core))
    text = read_input_text(path, "run file", MAX_RUN_FILE_BYTES)
    # The header as a CSV reader sees it: the writers quote names holding commas or quotes
    # (RFC 4180, docs/bad-input.md), so splitting on commas would cut such a name.
    lines = io.StringIO(text, newline="")
    header = [name.strip() for name in next(csv.reader(lines), [])]
    if header != columns:
        missing = [c for c in columns if c not in header]
        extra = [c for c in header if c not in columns]
        raise ValueError(
            f"load_run fails: the columns of {path} are not those of robot {robot.name!r} "
            f"({len(header)} columns, expected {len(columns)}; missing {missing[:3]}, "
            f"unexpected {extra[:3]}): is this the run's robot?"
        )
    try:
        table = np.loadtxt(lines, delimiter=",", ndmin=2)
    except ValueError as error:
        raise ValueError(f"load_run fails: {path} is not a table of numbers ({error})") from None
    if table.shape[0] == 0:
        raise ValueError(f"load_run fails: {path} has no sample")
    # Columns by the groups of the library's column names ("X[B.x]" is group "X").
    groups: Dict[str, List[int]] = {}
    for index, name in enumerate(columns):
        groups.setdefault(name.split("[", 1)[0], []).append(index)

    def group(name: str) -> np.ndarray:
        return table[:, groups[name]]

    samples = _Table(
        t=group("t")[:, 0],
        X=group("X"),
        X_desired=group("X_desired"),
        torques=group("torque"),
        tensions=group("tension"),
        torque_margin=group("torque_margin"),
        position_error=group("position_error")[:, 0],
        settings={"robot": robot.name},
    )
    return run_samples(samples, robot)


@dataclass(frozen=True)
class _Table:
    t: np.ndarray
    X: np.ndarray
    X_desired: np.ndarray
    torques: np.ndarray
    tensions: np.ndarray
    torque_margin: np.ndarray
    position_error: np.ndarray
    settings: Dict[str, Any]


def _read_npz(path: str, result_class: Any) -> Any:
    """A SimulationResult from an .npz, every way it can fail a ValueError naming the file
    (never numpy's hint to load a file "unsafely" with pickle: such a file is refused)."""
    try:
        data = read_input_file(path, "run file", MAX_RUN_FILE_BYTES)
    except ValueError as error:
        raise ValueError(f"load_run fails: {error}") from None

    def refuse(reason: str) -> ValueError:
        return ValueError(f"load_run fails: {path} is not a run saved by cablerobot ({reason})")

    if not data.startswith(b"PK"):
        raise refuse("not an .npz archive: it does not start with the zip signature")
    try:
        return result_class.load_npz(io.BytesIO(data))
    except zipfile.BadZipFile as error:
        raise refuse(f"a damaged or truncated archive: {error}") from None
    except TypeError as error:  # the constructor names the field that is missing
        raise refuse(f"a field is missing or of the wrong type: {error}") from None
    except KeyError as error:
        raise refuse(f"no entry {error} in the archive") from None
    except ValueError as error:
        if "pickle" in str(error):
            raise refuse("it holds Python objects, which are never loaded") from None
        raise refuse(str(error)) from None
    except (OSError, EOFError) as error:
        raise refuse(str(error) or type(error).__name__) from None


def load_run(path: PathLike, robot: Optional[Robot] = None) -> Tuple[RunSamples, Robot]:
    """Reads a saved run (``.npz`` or ``.csv``) and the robot it belongs to.

    Parameters
    ----------
    path : str or os.PathLike
    robot : Robot, optional
        Required for a ``.csv``; for a ``.npz`` it replaces the robot the file names.

    Returns
    -------
    (RunSamples, Robot)

    Raises
    ------
    ValueError
        An unknown extension, a file that is not a run, a run of another robot, a CSV without
        a robot (the message says what to pass).
    FileNotFoundError
        If the file does not exist.
    """
    text = os.fspath(path)
    ext = os.path.splitext(text)[1].lower()
    if not os.path.exists(text):
        raise FileNotFoundError(f"load_run fails: no such file: {text}")
    if ext == ".npz":
        result = _read_npz(text, SimulationResult)
        owner = robot if robot is not None else _robot_of_npz(result.settings, text)
        return run_samples(result, owner), owner
    if ext == ".csv":
        if robot is None:
            raise ValueError(
                f"load_run fails: {text} is a CSV run, which does not name its robot: pass the "
                "robot (--robot NAME|FILE)"
            )
        return _read_csv(text, robot), robot
    raise ValueError(
        f"load_run fails: {text} must end in .npz or .csv, got {ext or 'no extension'!r}"
    )
