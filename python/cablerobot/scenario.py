"""Scenario files from Python: one run described as one typed, picklable value.

The C++ scenario reader (cpp/src/simulation/scenario.cpp, docs/scenario-file.md) parses the
file; :class:`Scenario` is the bound C++ value (controller settings, trajectory spec, payloads,
plant options and every other field of ``SimulationSettings``), so Python neither re-parses nor
restates a default. ``cablerobot-run`` reads the same files.

>>> import cablerobot
>>> robot = cablerobot.load_robot("dual_stage")
>>> s = cablerobot.parse_scenario('duration = 0.05\\n[timing]\\ngain_hold = "zero_order"\\n', robot)
>>> s.simulation.gain_hold.name
'zero_order'
>>> bool(cablerobot.run_scenario(robot, s).summary.max_position_error.value < 1e-3)
True
"""

from __future__ import annotations

import os
from typing import Any, Sequence, Union

from cablerobot import _core
from cablerobot.simulation import simulate
from cablerobot.trajectories import _core_robot

__all__ = ["Scenario", "parse_scenario", "read_scenario", "run_scenario", "scenario_trajectory"]

Scenario = _core.Scenario

PathLike = Union[str, "os.PathLike[str]"]


def parse_scenario(
    text: str,
    robot: Any,
    source: str = "<string>",
    base_directory: str = ".",
    other_keys: Sequence[str] = (),
) -> "_core.Scenario":
    """The :class:`Scenario` of scenario TOML `text` for `robot` (C++ ``parse_scenario_toml``).

    `source` names the text in messages, `base_directory` resolves relative file names,
    `other_keys` are top-level keys the caller reads itself (a study file's). ValueError
    ``"<source>:<line>: <field>: expected ..., got ..."`` for a bad file.
    """
    return _core.parse_scenario(text, source, base_directory, _core_robot(robot), list(other_keys))


def read_scenario(path: PathLike, robot: Any) -> "_core.Scenario":
    """The :class:`Scenario` of a scenario file (relative names against its directory)."""
    return _core.read_scenario(os.fspath(path), _core_robot(robot))


def scenario_trajectory(robot: Any, scenario: "_core.Scenario") -> "_core.Trajectory":
    """The scenario's desired trajectory for `robot` (reads the CSV files it names)."""
    return _core.scenario_trajectory(_core_robot(robot), scenario.trajectory)


def run_scenario(robot: Any, scenario: "_core.Scenario", **fields: Any) -> Any:
    """Runs the scenario on `robot` (:func:`cablerobot.simulate` with its controller, trajectory
    and settings); `fields` change settings by name. Returns a
    :class:`~cablerobot.simulation.SimulationResult`."""
    return simulate(
        robot,
        scenario_trajectory(robot, scenario),
        scenario.controller,
        model_payload=scenario.controller.model_payload,
        settings=scenario.simulation,
        **fields,
    )
