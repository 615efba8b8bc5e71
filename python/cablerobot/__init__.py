"""cablerobot: model, control and rate multi-stage cable-driven parallel robots.

The heavy lifting (kinematics, dynamics, the CARE solver, closed-loop simulation) is done
in C++ (the private module ``cablerobot._core``); this package re-exports it with numpy
interfaces and adds the analyses (DLCC, the paper's studies) and the command line.

The names of ``__all__`` are loaded on first use (PEP 562): ``import cablerobot`` imports
neither the C++ core nor numpy, and ``cablerobot.simulate`` imports what a run needs
(docs/performance.md, "Import time").
"""

# No `from __future__ import annotations` here: it would bind the name `annotations` in the
# package's namespace (issue 22, H24), and this module annotates nothing it needs at run time.
import importlib

TYPE_CHECKING = False  # typing's, without importing typing (mypy takes it as True)
if TYPE_CHECKING:
    from typing import Any

    # what the names are, for mypy and the docs (at run time: __getattr__)
    from cablerobot._core import __version__
    from cablerobot.care import CareFallback, CareInfo, CareOptions, CareSolver, solve_care
    from cablerobot.constraints import ConstraintCheck, check_constraints
    from cablerobot.controllers import (
        LQR,
        SDRE,
        ComputedTorque,
        IntegralAction,
        OpenLoop,
        PayloadEstimator,
    )
    from cablerobot.dlcc import ConstraintSet, DLCCResult, DLCCSettings, RunOptions, find_dlcc
    from cablerobot.errors import (
        CareError,
        ControlError,
        OutputError,
        PulleyPoseError,
        RobotFileError,
        SimulationError,
    )
    from cablerobot.model import Robot, builtin_robot_names, builtin_robot_toml, load_robot
    from cablerobot.run_settings import SimulationSettings
    from cablerobot.scenario import Scenario, parse_scenario, read_scenario, run_scenario
    from cablerobot.simulation import SimulationResult, sdre_matrices, simulate
    from cablerobot.trajectories import PaperPath, SampledTrajectory, paper_path

__all__ = [
    "__version__",
    "Robot",
    "RobotFileError",
    "PulleyPoseError",
    "OutputError",
    "builtin_robot_names",
    "builtin_robot_toml",
    "load_robot",
    "CareError",
    "CareFallback",
    "CareInfo",
    "CareOptions",
    "CareSolver",
    "solve_care",
    "SimulationError",
    "ControlError",
    "SDRE",
    "IntegralAction",
    "PayloadEstimator",
    "LQR",
    "OpenLoop",
    "ComputedTorque",
    "PaperPath",
    "SampledTrajectory",
    "paper_path",
    "SimulationResult",
    "sdre_matrices",
    "simulate",
    "ConstraintSet",
    "DLCCResult",
    "DLCCSettings",
    "RunOptions",
    "find_dlcc",
    "ConstraintCheck",
    "check_constraints",
    "Scenario",
    "SimulationSettings",
    "parse_scenario",
    "read_scenario",
    "run_scenario",
]

# Each name of the face and the module that defines it.
_EXPORTS = {
    "Scenario": "cablerobot.scenario",
    "SimulationSettings": "cablerobot.run_settings",
    "parse_scenario": "cablerobot.scenario",
    "read_scenario": "cablerobot.scenario",
    "run_scenario": "cablerobot.scenario",
    "__version__": "cablerobot._core",
    "Robot": "cablerobot.model",
    "RobotFileError": "cablerobot.errors",
    "PulleyPoseError": "cablerobot.errors",
    "OutputError": "cablerobot.errors",
    "builtin_robot_names": "cablerobot.model",
    "builtin_robot_toml": "cablerobot.model",
    "load_robot": "cablerobot.model",
    "CareError": "cablerobot.errors",
    "CareFallback": "cablerobot.care",
    "CareInfo": "cablerobot.care",
    "CareOptions": "cablerobot.care",
    "CareSolver": "cablerobot.care",
    "solve_care": "cablerobot.care",
    "SimulationError": "cablerobot.errors",
    "ControlError": "cablerobot.errors",
    "SDRE": "cablerobot.controllers",
    "IntegralAction": "cablerobot.controllers",
    "PayloadEstimator": "cablerobot.controllers",
    "LQR": "cablerobot.controllers",
    "OpenLoop": "cablerobot.controllers",
    "ComputedTorque": "cablerobot.controllers",
    "PaperPath": "cablerobot.trajectories",
    "SampledTrajectory": "cablerobot.trajectories",
    "paper_path": "cablerobot.trajectories",
    "SimulationResult": "cablerobot.simulation",
    "sdre_matrices": "cablerobot.simulation",
    "simulate": "cablerobot.simulation",
    "ConstraintSet": "cablerobot.dlcc",
    "DLCCResult": "cablerobot.dlcc",
    "DLCCSettings": "cablerobot.dlcc",
    "RunOptions": "cablerobot.dlcc",
    "find_dlcc": "cablerobot.dlcc",
    "ConstraintCheck": "cablerobot.constraints",
    "check_constraints": "cablerobot.constraints",
}


def __getattr__(name: str) -> "Any":
    """A name of ``__all__`` from its module (then kept in the namespace), or a submodule."""
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module), name)
        globals()[name] = value
        return value
    if not name.startswith("__"):
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as error:
            if error.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The package's face: exactly the API of ``__all__`` (PEP 562). Submodules stay
    importable (``cablerobot.dlcc``, ``cablerobot.paper.studies``), and the private ones and
    the names the imports above bind are not listed."""
    return sorted(__all__)
