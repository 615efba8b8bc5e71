"""The settings, jobs and results of the paper's studies.

A study's settings (:class:`~cablerobot.paper.jobs.PaperSettings`), the path of a run
(:class:`~cablerobot.paper.jobs.PathSpec`), its jobs (:class:`~cablerobot.paper.jobs.SimJob`,
:class:`~cablerobot.paper.jobs.DLCCJob`, picklable) and what it returns
(:class:`~cablerobot.paper.jobs.StudyResult` with its :class:`~cablerobot.paper.jobs.TableRow`
lines). Every study module of :mod:`cablerobot.paper` builds on these."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional, Protocol, Tuple, cast

from cablerobot.dlcc import DLCCResult, DLCCSettings, RunOptions, SearchStep, find_dlcc
from cablerobot.model import load_robot
from cablerobot.simulation import simulate
from cablerobot.trajectories import PAPER_PATH_DEFAULTS, paper_path

if TYPE_CHECKING:
    from cablerobot.paper.controller_comparison import ControllerStudySettings
    from cablerobot.simulation import SimulationResult
    from cablerobot.trajectories import PaperPath

__all__ = [
    "PaperSettings",
    "PathSpec",
    "SimJob",
    "DLCCJob",
    "TableRow",
    "StudyResult",
    "OnDone",
]


class _Job(Protocol):
    """A unit of work of the studies (:class:`SimJob`, :class:`DLCCJob`)."""

    def run(self) -> Any: ...  # a SimulationResult or a DLCCResult, by job type


#: Called with the key of each job as it finishes.
OnDone = Callable[[str], None]


@dataclass(frozen=True)
class PathSpec:
    """Parameters of :func:`cablerobot.paper_path` (picklable, hashable)."""

    rotation: bool = PAPER_PATH_DEFAULTS["rotation"]
    middle: str = PAPER_PATH_DEFAULTS["middle"]
    middle_offset: Tuple[float, float, float] = PAPER_PATH_DEFAULTS["middle_offset"]
    middle_scale: float = PAPER_PATH_DEFAULTS["middle_scale"]
    duration: float = PAPER_PATH_DEFAULTS["duration"]

    def build(self) -> PaperPath:
        """The trajectory object."""
        return paper_path(
            rotation=self.rotation,
            middle=self.middle,
            middle_offset=cast(Tuple[float, float, float], tuple(self.middle_offset)),
            middle_scale=self.middle_scale,
            duration=self.duration,
        )

    def describe(self) -> str:
        """One line describing the path (rotation, where B is)."""
        what = "with psi_C = 0.03 sin(pi t/2)" if self.rotation else "fixed angles"
        if self.middle == "fixed":
            mid = f"B fixed at z = {self.middle_offset[2]:.2f} m"
        else:
            mid = (
                f"B follows C (x,y scale {self.middle_scale:g}, z = {self.middle_offset[2]:.2f} m)"
            )
        return f"paper circle ({self.duration:g} s, {what}), {mid}"


@dataclass(frozen=True)
class SimJob:
    """One closed-loop run: ``simulate(load_robot(robot), path.build(), ...)``."""

    robot: str
    path: PathSpec
    controller: str = "sdre"
    payload: float = 0.0
    model_payload: Optional[float] = None
    simulation: RunOptions = field(default_factory=RunOptions)

    def run(self) -> SimulationResult:
        """Runs this closed-loop run (in the calling process)."""
        return simulate(
            load_robot(self.robot),
            self.path.build(),
            controller=self.controller,
            payload=self.payload,
            model_payload=self.model_payload,
            **self.simulation.kwargs(),
        )


@dataclass(frozen=True)
class DLCCJob:
    """One DLCC search: ``find_dlcc(load_robot(robot), path.build(), controller, settings)``."""

    robot: str
    path: PathSpec
    controller: str = "sdre"
    settings: DLCCSettings = field(default_factory=DLCCSettings)

    def run(self, progress: Optional[Callable[[SearchStep], None]] = None) -> DLCCResult:
        """Runs this DLCC search (in the calling process); ``progress`` sees each search step."""
        return find_dlcc(
            load_robot(self.robot),
            self.path.build(),
            self.controller,
            self.settings,
            progress=progress,
        )


@dataclass(frozen=True)
class PaperSettings:
    """The choices behind the paper's studies (see docs/studies.md for why).

    Parameters
    ----------
    tolerance : float
        Tolerance of every DLCC search [kg].
    max_payload : float
        Largest payload searched [kg].
    simulation : RunOptions
        Timing and tolerances of every run (default: simulate()'s defaults).
    validation_load : float
        Fig. 7: the load carried [kg] (paper: 0.5 kg on the 1.09 kg end-effector).
    load_uncertainty : float
        Fig. 7: the controller's model assumes ``(1 - load_uncertainty) * validation_load``.
    torque_payload : float
        Fig. 8: payload [kg] (paper: 3.4 kg).
    rotation_payload : float
        Fig. 9: payload [kg] (the paper does not say; the validation load by default).
    middle_height : float
        Figs. 10-12: B's fixed height z_B [m] (paper: 0.20 m below A).
    moving_scales, moving_heights : tuples
        Figs. 13-14: candidate middle paths (``middle_scale``, z_B) of a static capacity scan;
        the best one is searched dynamically. ``moving_middle`` forces one instead.
    moving_middle : (float, float) or None
        Figs. 13-14: (middle_scale, z_B) to use without a scan.
    controllers : ControllerStudySettings or None
        The controller comparison (:mod:`cablerobot.paper.controller_comparison`); None: its defaults.
    """

    tolerance: float = 0.01
    max_payload: float = 60.0
    simulation: RunOptions = field(default_factory=RunOptions)
    validation_load: float = 0.5
    load_uncertainty: float = 0.5
    torque_payload: float = 3.4
    rotation_payload: float = 0.5
    middle_height: float = -0.20
    moving_scales: Tuple[float, ...] = (0.0, 0.5, 1.0)
    moving_heights: Tuple[float, ...] = (-0.20, -0.25, -0.30, -0.35, -0.40)
    moving_middle: Optional[Tuple[float, float]] = None
    controllers: Optional[ControllerStudySettings] = None

    def __post_init__(self) -> None:
        if not (0.0 <= self.load_uncertainty <= 1.0):
            raise ValueError(
                f"PaperSettings fails: load_uncertainty must be in [0, 1], got {self.load_uncertainty!r}"
            )
        for name in ("tolerance", "max_payload"):
            if not getattr(self, name) > 0:
                raise ValueError(
                    f"PaperSettings fails: {name} must be > 0, got {getattr(self, name)!r}"
                )

    def fixed_path(self, rotation: bool = False) -> PathSpec:
        """The paper's path with B fixed ``middle_height`` [m] below A."""
        return PathSpec(
            rotation=rotation, middle="fixed", middle_offset=(0.0, 0.0, self.middle_height)
        )

    def dlcc_settings(self, **kw: Any) -> DLCCSettings:
        """DLCC settings with the study's tolerance, payload bound and run options."""
        return DLCCSettings(
            tolerance=self.tolerance, max_payload=self.max_payload, simulation=self.simulation, **kw
        )


@dataclass(frozen=True)
class TableRow:
    """One line of the results table."""

    study: str
    quantity: str
    paper: str
    computed: str
    unit: str
    note: str
    value: Optional[float] = None  # the computed number, for JSON

    def to_dict(self) -> Dict[str, Any]:
        """The row as JSON-ready types (a non-finite value as None)."""
        d = dataclasses.asdict(self)
        if d["value"] is not None and not math.isfinite(d["value"]):
            d["value"] = None
        return d


@dataclass
class StudyResult:
    """A study's outcome: numbers, table rows, figures (``{file stem: Figure}``) and other
    output files (``{file name: text}``, e.g. a study's own Markdown/CSV table)."""

    key: str
    title: str
    data: Dict[str, Any]
    rows: List[TableRow]
    figures: Dict[str, Any]
    files: Dict[str, str] = field(default_factory=dict)
