"""cablerobot: model, control and rate multi-stage cable-driven parallel robots.

The heavy lifting (kinematics, dynamics, the CARE solver, closed-loop simulation) is done
in C++ (the private module ``cablerobot._core``); this package re-exports it with numpy
interfaces and adds the analyses (DLCC, the paper's studies) and the command line.
"""

# No `from __future__ import annotations` here: it would bind the name `annotations` in the
# package's namespace (issue 22, H24), and this module annotates nothing.
from cablerobot._core import __version__
from cablerobot.care import CareFallback, CareInfo, CareOptions, CareSolver, solve_care
from cablerobot.controllers import (
    LQR,
    SDRE,
    ComputedTorque,
    IntegralAction,
    OpenLoop,
    PayloadEstimator,
)
from cablerobot.errors import (
    CareError,
    ControlError,
    OutputError,
    PulleyPoseError,
    RobotFileError,
    SimulationError,
)
from cablerobot.model import Robot, builtin_robot_names, builtin_robot_toml, load_robot
from cablerobot.simulation import SimulationResult, sdre_matrices, simulate
from cablerobot.trajectories import PaperPath, SampledTrajectory, paper_path

__all__ = [
    "__version__",
    # model
    "Robot",
    "RobotFileError",
    "PulleyPoseError",
    "OutputError",
    "builtin_robot_names",
    "builtin_robot_toml",
    "load_robot",
    # CARE solvers
    "CareError",
    "CareFallback",
    "CareInfo",
    "CareOptions",
    "CareSolver",
    "solve_care",
    # simulation and control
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
]

# analyses: the DLCC search (cablerobot.studies and cablerobot.figures import matplotlib and
# are imported on demand)
from cablerobot.dlcc import (  # noqa: E402
    ConstraintSet,
    DLCCResult,
    DLCCSettings,
    RunOptions,
    find_dlcc,
)

__all__ += ["ConstraintSet", "DLCCResult", "DLCCSettings", "RunOptions", "find_dlcc"]

# one run described as one value: the C++ settings and scenario (cablerobot.scenario)
from cablerobot.run_settings import SimulationSettings  # noqa: E402
from cablerobot.scenario import (  # noqa: E402
    Scenario,
    parse_scenario,
    read_scenario,
    run_scenario,
)

__all__ += ["Scenario", "SimulationSettings", "parse_scenario", "read_scenario", "run_scenario"]

# the constraints of a run (defined in C++; ConstraintSet maps onto _core.Constraints)
from cablerobot.constraints import ConstraintCheck, check_constraints  # noqa: E402

__all__ += ["ConstraintCheck", "check_constraints"]


def __dir__() -> list[str]:
    """The package's face: exactly the API of ``__all__`` (PEP 562). Submodules stay
    importable (``cablerobot.dlcc``, ``cablerobot.studies``), and the private ones and the
    names the imports above bind are not listed."""
    return sorted(__all__)
