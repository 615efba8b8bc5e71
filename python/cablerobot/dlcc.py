"""Dynamic load-carrying capacity (DLCC) of a cable robot on a trajectory.

docs/dlcc.md, paper section 5 and Fig. 5. The DLCC of a trajectory is the largest payload
``m`` such that the closed-loop run carrying ``m`` meets, at every output sample:

* the torque-speed envelope of every motor, ``|tau_i| <= tau_s (1 - |beta_i'| / omega_0)``,
  i.e. ``result.torque_margin >= 0``;
* the accuracy bound ``||p_C - p_C,desired|| <= e_w``;
* positive tensions, ``T_i >= T_min``;
* no cable interference, segment-to-segment distance ``>= d_min``.

The search (:func:`find_dlcc`) runs the trajectory without payload and with a probe payload,
turns the paper's load factor C_a (Eq. 27) and accuracy factor C_p (Eq. 28) into a first
guess, brackets the capacity around that guess and bisects the bracket down to the
tolerance. Each run is one call of :func:`cablerobot.simulate` (in C++, GIL released); the
loop is plain Python and a pure function of its inputs, so that studies can fan searches out
over threads, processes or a Dask cluster.

Assumption (documented in docs/dlcc.md): the feasible payloads form an interval
``[0, DLCC]``; the bisection finds the first crossing above the largest payload known to be
feasible.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from cablerobot import run_settings
from cablerobot.capacity import dlcc_first_guess
from cablerobot.constraints import (
    CONSTRAINTS,
    LIMIT_OF,
    ConstraintCheck,
    ConstraintSet,
    check_constraints,
    first_violation,
)
from cablerobot.model import load_robot
from cablerobot.simulation import sample_commanded_torques, sample_torque_limits, simulate

if TYPE_CHECKING:  # the C++ core is imported late at run time (see _default_simulator)
    from cablerobot.simulation import SimulationResult

# The checks of one run, ``{constraint name: ConstraintCheck}``.
Checks = Dict[str, ConstraintCheck]
# What a search step's run gives, (feasible, checks, result).
RunOutcome = Tuple[bool, Checks, "SimulationResult"]

__all__ = [
    "CONSTRAINTS",
    "ConstraintSet",
    "ConstraintCheck",
    "RunOptions",
    "DLCCSettings",
    "SearchStep",
    "DLCCResult",
    "check_constraints",
    "load_factor",
    "accuracy_factor",
    "find_dlcc",
    "relaxed_result",
]


# --------------------------------------------------------------------------------------
# Settings
# --------------------------------------------------------------------------------------
def _check_positive(
    function: str, name: str, value: Optional[float], allow_zero: bool = False
) -> None:
    if value is None:
        return
    if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool):
        raise ValueError(f"{function} fails: {name} must be a number, got {value!r}")
    ok = value >= 0 if allow_zero else value > 0
    if not (math.isfinite(float(value)) and ok):
        expected = "finite and >= 0" if allow_zero else "finite and > 0"
        raise ValueError(f"{function} fails: {name} must be {expected}, got {value!r}")


def _check_tolerance_resolvable(settings: Any) -> None:
    """A payload step smaller than what the runs resolve cannot be bracketed: every monitored
    value carries a relative error of order CVODE's rtol, so payloads closer than
    rtol * max_payload get the same verdict up to that error (find_dlcc(tolerance=1e-300)
    ran 60 runs before failing)."""
    rtol = settings.simulation.rtol if settings.simulation.rtol is not None else 1e-8
    floor = float(rtol) * float(settings.max_payload)
    if float(settings.tolerance) < floor:
        raise ValueError(
            f"DLCCSettings fails: tolerance {settings.tolerance!r} kg is below what the runs "
            f"resolve (rtol * max_payload = {floor:.3g} kg with rtol {rtol:g})"
        )


#: The fields of the run settings a search takes from :class:`RunOptions`: every field of the
#: C++ list (run_settings.hpp) but those the search sets itself for each run.
RUN_OPTION_FIELDS: Tuple[str, ...] = tuple(
    name
    for name in run_settings.FIELD_NAMES
    if name not in ("payload", "stop_on_violation", "constraints", "initial_state")
)


class _RunOptionsMethods:
    """What :class:`RunOptions` adds to its fields (generated from the C++ field list)."""

    def __post_init__(self) -> None:
        # The values' types and ranges are checked where they are defined: C++ (by the list).
        run_settings.settings_from_fields("RunOptions", self.kwargs())

    @property
    def saturating(self) -> bool:
        """Whether the runs clip the motor torques at the torque-speed envelope."""
        return bool(vars(self).get("saturate_motors"))

    def kwargs(self) -> Dict[str, Any]:
        """The options given (not None) as keyword arguments of simulate()."""
        values = vars(self)
        return {name: values[name] for name in RUN_OPTION_FIELDS if values.get(name) is not None}

    def replace(self, **changes: Any) -> "RunOptions":
        """A copy with `changes` (field names of RunOptions)."""
        return RunOptions(**{**self.kwargs(), **changes})

    def settings(self, base: Any = None) -> Any:
        """The ``SimulationSettings`` of these options over `base` (default: the C++ defaults)."""
        return run_settings.settings_from_fields("RunOptions", self.kwargs(), base)


if TYPE_CHECKING:

    class RunOptions(_RunOptionsMethods):
        """Options passed on to :func:`cablerobot.simulate` for every run of a search."""

        def __init__(self, **fields: Any) -> None: ...
        def __getattr__(self, name: str) -> Any: ...

else:
    # A frozen dataclass with one optional field per run setting of the C++ list (None: not
    # passed, simulate()'s default applies): a new setting of the list is a field here too.
    RunOptions = dataclasses.make_dataclass(
        "RunOptions",
        [(name, Optional[Any], field(default=None)) for name in RUN_OPTION_FIELDS],
        bases=(_RunOptionsMethods,),
        frozen=True,
    )
    RunOptions.__module__ = __name__  # pickled by name as cablerobot.dlcc.RunOptions
    RunOptions.__doc__ = """Options passed on to :func:`cablerobot.simulate` for every run of a search.

    Every field of the run settings (``cablerobot.SimulationSettings``, the C++ field list)
    except those the search sets for each run (payload, stop_on_violation, constraints,
    initial_state), by name; each field left at None is not passed, so simulate()'s own default
    applies. The values are checked by C++ (``_core.check_run_settings``) when made. See
    :func:`cablerobot.simulate` for their meaning.
    """


@dataclass(frozen=True)
class DLCCSettings:
    """Settings of a DLCC search.

    Parameters
    ----------
    constraints : ConstraintSet
        Which constraints apply and their limits (default: all four, the robot's limits).
    model_payload : float, optional
        The payload the controller's model assumes [kg]. None (default): the controller
        knows the payload of each run. A number (e.g. 0.0): the controller always assumes
        that value, whatever the plant carries (the paper's "whole DLCC unknown", Fig. 12).
    tolerance : float
        The search stops when the smallest infeasible and largest feasible payloads are at
        most this far apart [kg] (default 0.01 kg).
    max_payload : float
        The largest payload searched [kg]; if it is feasible the search reports it with
        status ``"feasible_at_max"``.
    probe_payload : float
        The payload of the probe run whose C_a and C_p give the first guess [kg].
    bracket_step : float
        First step of the classic bracketing, as a fraction of the estimate (doubled each
        time the bracket does not close yet).
    prediction_window : float
        The runs around a prediction sit this many tolerances below and above it (0.4: a
        correct prediction closes the bracket in two runs, 0.8 tolerance wide).
    max_predictions : int
        How many predictions (the C_a/C_p guess, then secant refinements) are tried before
        falling back to classic bracketing and bisection.
    max_runs : int
        Safety stop: at most this many closed-loop runs (RuntimeError beyond).
    stop_on_violation : bool
        Let each run stop at its first limit violation (saves time on infeasible runs; a run
        judged feasible is always complete).
    simulation : RunOptions
        Timing, tolerances, output rate and plant options of every run. With
        ``saturate_motors=True`` the plant clips each motor's torque at its torque-speed
        envelope, so the applied torque cannot break the torque constraint: it must then be off
        (``ConstraintSet(torque=False)``, :meth:`saturating` sets it up), and what binds is
        the accuracy bound or the tensions the clipped torques leave (docs/dlcc.md).
    """

    constraints: ConstraintSet = field(default_factory=ConstraintSet)
    model_payload: Optional[float] = None
    tolerance: float = 0.01
    max_payload: float = 100.0
    probe_payload: float = 1.0
    bracket_step: float = 0.05
    prediction_window: float = 0.4
    max_predictions: int = 3
    max_runs: int = 60
    stop_on_violation: bool = True
    simulation: RunOptions = field(default_factory=RunOptions)

    def __post_init__(self) -> None:
        if not isinstance(self.constraints, ConstraintSet):
            raise ValueError(
                f"DLCCSettings fails: constraints must be a ConstraintSet, got {self.constraints!r}"
            )
        if not isinstance(self.simulation, RunOptions):
            raise ValueError(
                f"DLCCSettings fails: simulation must be a RunOptions, got {self.simulation!r}"
            )
        if self.simulation.saturating and self.constraints.torque:
            raise ValueError(
                "DLCCSettings fails: with saturate_motors the plant clips the torques at the "
                "torque-speed envelope, so the torque constraint cannot bind; turn it off "
                "(constraints=ConstraintSet(torque=False), or DLCCSettings.saturating(...)); "
                "the clipping is recorded in each run's torque_clipping"
            )
        _check_positive("DLCCSettings", "model_payload", self.model_payload, allow_zero=True)
        for name in ("tolerance", "max_payload"):  # required: None is not a default here
            if getattr(self, name) is None:
                raise ValueError(f"DLCCSettings fails: {name} must be a number (kg), got None")
        _check_positive("DLCCSettings", "tolerance", self.tolerance)
        _check_positive("DLCCSettings", "max_payload", self.max_payload)
        _check_tolerance_resolvable(self)
        _check_positive("DLCCSettings", "probe_payload", self.probe_payload)
        _check_positive("DLCCSettings", "bracket_step", self.bracket_step)
        _check_positive("DLCCSettings", "prediction_window", self.prediction_window)
        if self.prediction_window >= 0.5:
            raise ValueError(
                "DLCCSettings fails: prediction_window must be below 0.5 "
                f"(tolerances), got {self.prediction_window!r}"
            )
        if (
            not isinstance(self.max_predictions, int)
            or isinstance(self.max_predictions, bool)
            or self.max_predictions < 0
        ):
            raise ValueError(
                "DLCCSettings fails: max_predictions must be an integer >= 0, "
                f"got {self.max_predictions!r}"
            )
        if self.probe_payload > self.max_payload:
            raise ValueError(
                f"DLCCSettings fails: probe_payload ({self.probe_payload} kg) must not exceed "
                f"max_payload ({self.max_payload} kg)"
            )
        if self.tolerance >= self.max_payload:
            raise ValueError(
                f"DLCCSettings fails: tolerance ({self.tolerance} kg) must be below "
                f"max_payload ({self.max_payload} kg)"
            )
        if (
            not isinstance(self.max_runs, int)
            or isinstance(self.max_runs, bool)
            or self.max_runs < 3
        ):
            raise ValueError(
                f"DLCCSettings fails: max_runs must be an integer >= 3, got {self.max_runs!r}"
            )
        if not isinstance(self.stop_on_violation, bool):
            raise ValueError(
                f"DLCCSettings fails: stop_on_violation must be True or False, got {self.stop_on_violation!r}"
            )

    @classmethod
    def saturating(cls, constraints: Optional[ConstraintSet] = None, **kw: Any) -> "DLCCSettings":
        """Settings for motors that saturate: ``simulation`` with ``saturate_motors=True`` and
        the constraints (default all four) without the torque constraint, which the clipping
        meets by construction. Other keyword arguments are fields of :class:`DLCCSettings`."""
        base = constraints if constraints is not None else ConstraintSet()
        simulation = kw.pop("simulation", RunOptions())
        if not isinstance(simulation, RunOptions):
            raise ValueError(
                f"DLCCSettings.saturating fails: simulation must be a RunOptions, got {simulation!r}"
            )
        return cls(
            constraints=dataclasses.replace(base, torque=False),
            simulation=simulation.replace(saturate_motors=True),
            **kw,
        )


# --------------------------------------------------------------------------------------
# The paper's factors
# --------------------------------------------------------------------------------------
def load_factor(no_load: Any, loaded: Any) -> float:
    """The paper's load factor C_a (Eq. 27) of a loaded run against the no-load run.

    ``C_a = min_i tau_a,i / (max_t |tau_i| - max_t |tau_n,i|)``, where ``tau_n`` are the
    no-load torques (platforms' own weight only) and ``tau_a,i = min_t env_i(t) -
    max_t |tau_n,i|`` is the torque motor i may still add anywhere on the path, with the
    torque-speed envelope ``env_i`` of the model (``Robot.torque_limits``, as the run recorded
    it: :func:`cablerobot.simulation.sample_torque_limits`). Motors whose peak torque does not
    grow with the load are skipped. C_a = 1 means a motor reaches its envelope; C_a * payload
    estimates the payload at which the first motor saturates (torques grow about linearly with
    the load).

    The torques are the **commanded** ones
    (:func:`cablerobot.simulation.sample_commanded_torques`): with saturating motors
    the applied torques are clipped at the envelope and could never show a motor asking for
    more than it has (C_a < 1); with ideal motors the two are the same (docs/dlcc.md).

    Returns
    -------
    float
        C_a (``inf`` if no motor's peak torque grows with the load).
    """
    tau_n = np.abs(sample_commanded_torques(no_load))
    envelope = sample_torque_limits(no_load)
    available = envelope.min(axis=0) - tau_n.max(axis=0)
    growth = np.abs(sample_commanded_torques(loaded)).max(axis=0) - tau_n.max(axis=0)
    ratios = [a / g for a, g in zip(available, growth, strict=True) if g > 0]
    return float(min(ratios)) if ratios else math.inf


def accuracy_factor(result: Any, max_tracking_error: float) -> float:
    """The paper's accuracy factor C_p = e_w / max_t ||p_C - p_C,desired|| (Eq. 28).

    C_p = 1 means the end-effector reaches the accuracy bound; ``inf`` for a perfect run.
    """
    worst = float(np.max(result.position_error))
    return max_tracking_error / worst if worst > 0 else math.inf


# --------------------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SearchStep:
    """One closed-loop run of a search.

    Attributes
    ----------
    run : int
        1-based run number.
    phase : str
        ``"no-load"``, ``"probe"``, ``"guess"`` (around the C_a/C_p estimate), ``"secant"``
        (around a refined estimate), ``"bracket"`` (stepping up) or ``"bisect"``.
    payload : float
        Payload of the run [kg].
    feasible : bool
        Whether every active constraint held.
    end_time : float
        Last simulated sample [s] (earlier than the trajectory's end if the run stopped).
    stopped_early : bool
        The run stopped at its first violation of an active constraint (the simulator stops on
        exactly the search's constraints, so a run is never repeated).
    first_violation : str or None
        The constraint broken first (None if feasible).
    excess : dict
        Per active constraint, the worst excess over the limit (> 0 violated), in its unit.
    wall_time : float
        Seconds of wall time for this run (metadata; not part of the search's logic).
    """

    run: int
    phase: str
    payload: float
    feasible: bool
    end_time: float
    stopped_early: bool
    first_violation: Optional[str]
    excess: Mapping[str, float]
    wall_time: float

    def to_dict(self) -> Dict[str, Any]:
        """The step as JSON-ready types."""
        d = dataclasses.asdict(self)
        d["excess"] = dict(self.excess)
        return d


@dataclass(frozen=True)
class DLCCResult:
    """Outcome of :func:`find_dlcc`.

    Attributes
    ----------
    payload_kg : float
        The DLCC: the largest payload verified feasible [kg] (0 if even no payload fails).
    upper_kg : float or None
        The smallest payload found infeasible [kg]; the DLCC lies in
        ``[payload_kg, upper_kg)`` and ``upper_kg - payload_kg <= tolerance`` when converged.
        None if max_payload is feasible.
    status : str
        ``"converged"``, ``"feasible_at_max"`` (max_payload met every constraint) or
        ``"infeasible_at_zero"`` (the robot fails a constraint without any payload).
    binding : ConstraintCheck or None
        The constraint that limits the capacity, from the infeasible run at ``upper_kg``: the
        one broken first in time (which motor/cable, when, by how much).
    violations : tuple of ConstraintCheck
        Every active constraint broken in that run (up to its stop, if it stopped early).
    margins : dict
        ``{name: ConstraintCheck}`` of the final feasible run (complete): how much slack each
        constraint keeps at the DLCC.
    load_factor, accuracy_factor : float
        C_a (Eq. 27) and C_p (Eq. 28) of the final feasible run.
    history : tuple of SearchStep
        Every run, in order.
    tolerance : float
        The tolerance of the search [kg].
    limits : dict
        The limits in force (e_w [m], T_min [N], d_min [m]).
    constraints : tuple of str
        The constraints applied.
    model_payload : float or None
        What the controller assumed (None: the payload of each run).
    feasible_run, infeasible_run : SimulationResult or None
        The runs at ``payload_kg`` (complete) and at ``upper_kg`` (possibly stopped early).
    """

    payload_kg: float
    upper_kg: Optional[float]
    status: str
    binding: Optional[ConstraintCheck]
    violations: Tuple[ConstraintCheck, ...]
    margins: Mapping[str, ConstraintCheck]
    load_factor: float
    accuracy_factor: float
    history: Tuple[SearchStep, ...]
    tolerance: float
    limits: Mapping[str, float]
    constraints: Tuple[str, ...]
    model_payload: Optional[float]
    feasible_run: Any = field(default=None, repr=False, compare=False)
    infeasible_run: Any = field(default=None, repr=False, compare=False)

    @property
    def num_runs(self) -> int:
        """Number of closed-loop runs the search made."""
        return len(self.history)

    @property
    def wall_time(self) -> float:
        """Total wall time of the runs [s]."""
        return float(sum(s.wall_time for s in self.history))

    def to_dict(self) -> Dict[str, Any]:
        """JSON-ready summary (the simulation results themselves are left out)."""

        def num(x: Optional[float]) -> Optional[float]:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "payload_kg": float(self.payload_kg),
            "upper_kg": num(self.upper_kg),
            "status": self.status,
            "tolerance_kg": float(self.tolerance),
            "binding": self.binding.to_dict() if self.binding else None,
            "violations": [v.to_dict() for v in self.violations],
            "margins": {k: v.to_dict() for k, v in self.margins.items()},
            "load_factor": num(self.load_factor),
            "accuracy_factor": num(self.accuracy_factor),
            "constraints": list(self.constraints),
            "limits": dict(self.limits),
            "model_payload": self.model_payload,
            "num_runs": self.num_runs,
            "wall_time_s": self.wall_time,
            "history": [s.to_dict() for s in self.history],
        }

    def describe(self) -> str:
        """A few lines for people."""
        lines = []
        if self.status == "infeasible_at_zero":
            lines.append("DLCC: none - the robot breaks a constraint without any payload")
        elif self.status == "feasible_at_max":
            lines.append(
                f"DLCC >= {self.payload_kg:.4g} kg (the largest payload searched is feasible)"
            )
        else:
            lines.append(
                f"DLCC = {self.payload_kg:.4g} kg (infeasible at {self.upper_kg:.4g} kg, "
                f"tolerance {self.tolerance:g} kg)"
            )
        if self.binding is not None:
            lines.append("binding: " + self.binding.describe())
        ca = "inf" if not math.isfinite(self.load_factor) else f"{self.load_factor:.4g}"
        cp = "inf" if not math.isfinite(self.accuracy_factor) else f"{self.accuracy_factor:.4g}"
        lines.append(f"final run: C_a = {ca}, C_p = {cp}")
        lines.append(f"{self.num_runs} runs, {self.wall_time:.1f} s")
        return "\n".join(lines)


def _default_simulator() -> Callable[..., SimulationResult]:
    return simulate


class _Search:
    """The runs of one search (local to one call of find_dlcc): each payload is one
    closed-loop run, recorded in ``history``."""

    def __init__(
        self,
        robot: Any,
        trajectory: Any,
        controller: Any,
        settings: DLCCSettings,
        progress: Optional[Callable[[SearchStep], None]],
        simulator: Optional[Callable[..., SimulationResult]],
    ) -> None:
        self.robot = robot
        self.trajectory = trajectory
        self.controller = controller
        self.settings = settings
        self.progress = progress
        self.simulate = simulator if simulator is not None else _default_simulator()
        self.history: List[SearchStep] = []

    def run(self, payload: float, phase: str, complete: bool = False) -> RunOutcome:
        """One run at ``payload``; returns (feasible, checks, result). The simulator stops on
        exactly this search's constraints, so a run that stopped early is infeasible."""
        s = self.settings
        if len(self.history) >= s.max_runs:
            raise RuntimeError(
                f"find_dlcc fails: no convergence within max_runs = {s.max_runs} runs "
                f"(last bracket at {payload:.6g} kg)"
            )
        start = time.perf_counter()
        result = self.simulate(
            self.robot,
            self.trajectory,
            controller=self.controller,
            payload=payload,
            model_payload=s.model_payload,
            constraints=s.constraints,
            stop_on_violation=s.stop_on_violation and not complete,
            **s.simulation.kwargs(),
        )
        checks = check_constraints(result, self.robot, s.constraints)
        feasible = all(c.satisfied for c in checks.values())
        stopped = bool(getattr(result, "stopped_early", False))
        if feasible and stopped:
            raise RuntimeError(
                f"find_dlcc fails: the run at {payload:.6g} kg stopped early at "
                f"t = {float(result.t[-1]):.6g} s without breaking an active constraint "
                f"({', '.join(s.constraints.active)}): the simulator must stop on exactly "
                "the constraints it is given"
            )
        first = first_violation(checks)
        step = SearchStep(
            run=len(self.history) + 1,
            phase=phase,
            payload=float(payload),
            feasible=feasible,
            end_time=float(result.t[-1]),
            stopped_early=stopped,
            first_violation=first.constraint if first else None,
            excess={k: c.excess for k, c in checks.items()},
            wall_time=time.perf_counter() - start,
        )
        self.history.append(step)
        if self.progress is not None:
            self.progress(step)
        return feasible, checks, result


class _Bracket:
    """The bracket of a search: the largest payload verified feasible (``lo``, with its checks
    and run), the smallest found infeasible (``hi``, None until one fails), and the runs that
    later estimates can use (the feasible ones and the top of the bracket)."""

    def __init__(self, checks0: Checks, run0: SimulationResult) -> None:
        self.lo, self.lo_checks, self.lo_res = 0.0, checks0, run0
        self.hi: Optional[float] = None
        self.hi_checks: Optional[Checks] = None
        self.hi_res: Optional[SimulationResult] = None
        # (payload, feasible, result)
        self.runs: List[Tuple[float, bool, SimulationResult]] = [(0.0, True, run0)]

    def add(self, m: float, ok: bool, checks: Checks, res: SimulationResult) -> None:
        """Takes a run at payload m into the bracket."""
        self.runs.append((m, ok, res))
        if ok and m > self.lo:
            self.lo, self.lo_checks, self.lo_res = m, checks, res
        elif not ok and (self.hi is None or m < self.hi):
            self.hi, self.hi_checks, self.hi_res = m, checks, res
        self.runs = [r for r in self.runs if r[1] or r[0] == self.hi]

    def inside(self, m: float) -> bool:
        """Whether a run at m would narrow the bracket."""
        return self.lo < m and (self.hi is None or m < self.hi)

    def open(self, tol: float) -> bool:
        """Whether the bracket is still wider than tol (or has no top yet)."""
        return self.hi is None or self.hi - self.lo > tol


def _first_guess(
    no_load: SimulationResult,
    probe: SimulationResult,
    probe_payload: float,
    checks0: Checks,
    checks1: Checks,
    limits: Mapping[str, float],
) -> float:
    """Payload estimate from the no-load and probe runs.

    Torque: ``C_a * probe_payload`` (Eq. 27). Accuracy: the error extrapolated linearly in the
    payload to e_w, ``m1 (e_w - e_0) / (e_1 - e_0)`` (Eq. 28's C_p measured, like C_a, against
    the no-load run, because a closed loop keeps some error without load). Tension and
    interference: their worst values extrapolated linearly to the limit. The smallest wins;
    ``inf`` if no constraint tightens with the payload.
    """
    guesses: List[float] = []
    for name, c1 in checks1.items():
        c0 = checks0[name]
        if name == "torque":
            guesses.append(load_factor(no_load, probe) * probe_payload)
            continue
        slack0, slack1 = -c0.excess, -c1.excess
        if slack1 < slack0:
            guesses.append(probe_payload * slack0 / (slack0 - slack1))
    finite = [g for g in guesses if math.isfinite(g) and g > 0]
    return min(finite) if finite else math.inf


def _slacks(
    result: SimulationResult, constraints: ConstraintSet, limits: Mapping[str, float]
) -> List[npt.NDArray[np.float64]]:
    """Per-sample slack of every active constraint, as (N, k) arrays (>= 0: satisfied)."""
    out: List[npt.NDArray[np.float64]] = []
    if constraints.torque:
        out.append(np.asarray(result.torque_margin, dtype=float))
    if constraints.accuracy:
        out.append(limits["max_tracking_error"] - np.asarray(result.position_error, float)[:, None])
    if constraints.tension:
        out.append(np.asarray(result.tensions, dtype=float) - limits["min_tension"])
    if constraints.interference:
        d = np.asarray(result.min_cable_distance, dtype=float)[:, None]
        out.append(d - limits["min_cable_distance"])
    return out


def _crossing(
    run_a: Any,
    m_a: float,
    run_b: Any,
    m_b: float,
    constraints: ConstraintSet,
    limits: Mapping[str, float],
) -> float:
    """The smallest payload at which some sample's slack, interpolated (or extrapolated)
    linearly in the payload between two runs of the same path, reaches zero.

    Sample by sample rather than on the worst values: the worst slack is a minimum of about
    linear functions of the payload (concave), whose secant over-predicts; each sample's own
    line does not. Runs that stopped early contribute the samples they have. ``inf`` if no
    sample's slack falls with the payload.
    """
    best = math.inf
    for s_a, s_b in zip(
        _slacks(run_a, constraints, limits), _slacks(run_b, constraints, limits), strict=True
    ):
        n = min(len(s_a), len(s_b))
        s_a, s_b = s_a[:n], s_b[:n]
        falling = s_b < s_a
        if falling.any():
            sa, sb = s_a[falling], s_b[falling]
            best = min(best, float(np.min(m_a + sa * (m_b - m_a) / (sa - sb))))
    return best


def _prediction(
    runs: Sequence[Tuple[float, bool, Any]],
    lo: float,
    hi: Optional[float],
    constraints: ConstraintSet,
    limits: Mapping[str, float],
    tol: float,
) -> float:
    """Estimate of the capacity from the runs so far: interpolated between the runs at the
    ends of the bracket if both exist and are complete, else extrapolated from the highest
    feasible run and a feasible run at least max(10 %, 4 tol) lower. (A run that stopped at
    its first violation lacks the later samples, where the binding one may lie.)"""
    by_payload = {m: res for m, ok, res in runs}
    if hi is not None and not bool(getattr(by_payload[hi], "stopped_early", False)):
        return _crossing(by_payload[lo], lo, by_payload[hi], hi, constraints, limits)
    lower = [m for m, ok, _ in runs if ok and m <= lo - max(0.1 * lo, 4 * tol)]
    if not lower:
        return math.inf
    base = max(lower)
    return _crossing(by_payload[base], base, by_payload[lo], lo, constraints, limits)


def find_dlcc(
    robot: Any,
    trajectory: Any,
    controller: Any = "sdre",
    settings: Optional[DLCCSettings] = None,
    *,
    progress: Optional[Callable[[SearchStep], None]] = None,
    simulator: Optional[Callable[..., Any]] = None,
) -> DLCCResult:
    """The dynamic load-carrying capacity of ``robot`` on ``trajectory`` under ``controller``.

    The search (paper Fig. 5; details in docs/dlcc.md):

    1. run without payload (must be feasible, else status ``"infeasible_at_zero"``) and with
       ``settings.probe_payload``;
    2. first guess from the load factor C_a (Eq. 27) and the accuracy factor C_p (Eq. 28);
    3. bracket: two runs just below and just above the current estimate
       (``prediction_window`` tolerances each side), the estimate refined from the runs so far
       (sample-by-sample linear interpolation in the payload), at most ``max_predictions``
       times; without a usable estimate, steps up from the largest feasible payload
       (``bracket_step``, doubling) until a payload fails;
    4. bisect the bracket until it is at most ``settings.tolerance`` wide.

    Every run judged feasible is complete; infeasible runs may stop at their first violation.
    The binding constraint is read from the infeasible run at the top of the final bracket.

    Parameters
    ----------
    robot : Robot or str
        The robot (or a built-in name / robot file path, loaded with load_robot).
    trajectory : trajectory object
        E.g. ``cablerobot.paper_path()``.
    controller : controller or str
        ``"sdre"`` (default), ``"lqr"``, ``"open_loop"``, ``"computed_torque"`` or an object.
    settings : DLCCSettings, optional
        Constraints, limits, model payload, tolerance, simulation options.
    progress : callable, optional
        Called with each :class:`SearchStep` as soon as its run ends.
    simulator : callable, optional
        Replaces :func:`cablerobot.simulate` (same signature); meant for tests of the search
        logic only.

    Returns
    -------
    DLCCResult

    Raises
    ------
    ValueError
        Bad arguments.
    RuntimeError
        No convergence within ``settings.max_runs`` runs; SimulationError from a run.
    """
    if settings is None:
        settings = DLCCSettings()
    if not isinstance(settings, DLCCSettings):
        raise ValueError(f"find_dlcc fails: settings must be a DLCCSettings, got {settings!r}")
    if isinstance(robot, (str, os.PathLike)):
        robot = load_robot(robot)
    search = _Search(robot, trajectory, controller, settings, progress, simulator)
    constraints = settings.constraints
    limits = constraints.resolved_limits(robot)
    tol = settings.tolerance
    m_max = settings.max_payload

    def finish(
        status: str,
        lo: float,
        lo_checks: Optional[Checks],
        lo_res: Optional[SimulationResult],
        no_load: Optional[SimulationResult] = None,
        hi: Optional[float] = None,
        hi_checks: Optional[Checks] = None,
        hi_res: Optional[SimulationResult] = None,
    ) -> DLCCResult:
        violations = tuple(c for c in (hi_checks or {}).values() if not c.satisfied)
        binding = first_violation(hi_checks) if hi_checks else None
        return DLCCResult(
            payload_kg=float(lo),
            upper_kg=None if hi is None else float(hi),
            status=status,
            binding=binding,
            violations=violations,
            margins=dict(lo_checks or {}),
            load_factor=load_factor(no_load, lo_res) if lo_res is not None else math.nan,
            accuracy_factor=(
                accuracy_factor(lo_res, limits["max_tracking_error"])
                if lo_res is not None
                else math.nan
            ),
            history=tuple(search.history),
            tolerance=tol,
            limits=limits,
            constraints=constraints.active,
            model_payload=settings.model_payload,
            feasible_run=lo_res,
            infeasible_run=hi_res,
        )

    # 1. no load (complete: C_a needs the whole no-load torque profile)
    ok0, checks0, run0 = search.run(0.0, "no-load", complete=True)
    if not ok0:
        return finish("infeasible_at_zero", 0.0, {}, None, None, 0.0, checks0, run0)
    bracket = _Bracket(checks0, run0)

    def done(status: str) -> DLCCResult:
        b = bracket
        return finish(status, b.lo, b.lo_checks, b.lo_res, run0, b.hi, b.hi_checks, b.hi_res)

    def run(m: float, phase: str) -> bool:
        ok, checks, res = search.run(m, phase)
        bracket.add(m, ok, checks, res)
        return ok

    def estimate() -> float:
        b = bracket
        return _prediction(b.runs, b.lo, b.hi, constraints, limits, tol)

    # 2. probe and first guess: C_a, C_p (Eqs. 27-28). If the probe already fails (and stopped
    #    at its violation), interpolate between it and the no-load run instead.
    m1 = settings.probe_payload
    # The closed-form capacity of a perfectly tracking controller (cablerobot.capacity)
    # replaces the probe where it applies (docs/capacity.md); the runs below verify it.
    fast = None if simulator is not None else dlcc_first_guess(robot, trajectory, settings)
    ok1 = True if fast is not None else run(m1, "probe")
    if fast is not None:
        guess = fast
    elif ok1:
        guess = _first_guess(run0, bracket.lo_res, m1, checks0, bracket.lo_checks, limits)
    else:
        guess = estimate()
    phase = "guess" if ok1 else "secant"

    # 3.-4. bracket around the estimates, then bisect
    half = settings.prediction_window * tol
    predictions = 0
    step = None
    while bracket.open(tol):
        if bracket.lo >= m_max:
            return finish("feasible_at_max", bracket.lo, bracket.lo_checks, bracket.lo_res, run0)
        if (
            predictions < settings.max_predictions
            and math.isfinite(guess)
            and bracket.inside(min(guess, m_max))
        ):
            predictions += 1
            below, above = guess - half, min(guess + half, m_max)
            if guess >= m_max:
                below = m_max
            if bracket.inside(below) and not run(below, phase):
                pass  # the estimate was too high: hi moved down
            elif bracket.inside(above):
                run(above, phase)
        elif bracket.hi is None:
            if step is None:
                step = max(
                    settings.bracket_step * max(bracket.lo, guess if math.isfinite(guess) else 0.0),
                    2 * tol,
                )
            run(min(bracket.lo + step, m_max), "bracket")
            step *= 2
        else:
            run(0.5 * (bracket.lo + bracket.hi), "bisect")
        if bracket.open(tol):
            guess = estimate()
            phase = "secant"

    return done("converged")


def relaxed_result(
    result: DLCCResult, robot: Any, constraints: ConstraintSet
) -> Optional[DLCCResult]:
    """The DLCC under a looser constraint set, from a finished search, without new runs.

    Dropping constraints can only raise the capacity; the final feasible run stays feasible.
    If the infeasible run at the top of the bracket also breaks a constraint of the looser
    set, that run bounds the looser capacity too, so the bracket ``[payload_kg, upper_kg]``
    is the same and so is the answer (e.g. the torque-saturated payload of the paper's
    Fig. 13 from the DLCC search of Fig. 14 when the torque binds there).

    Parameters
    ----------
    result : DLCCResult
        A search with its runs (``feasible_run``, ``infeasible_run``).
    robot : Robot
        The robot of that search.
    constraints : ConstraintSet
        The looser set: a subset of ``result.constraints`` with the same limits.

    Returns
    -------
    DLCCResult or None
        None when it cannot be told without new runs (the top run breaks only dropped
        constraints, or the search did not converge).

    Raises
    ------
    ValueError
        If ``constraints`` is not looser than the search's.
    """
    new_limits = constraints.resolved_limits(robot)
    extra = [c for c in constraints.active if c not in result.constraints]
    if extra:
        raise ValueError(
            f"relaxed_result fails: constraint {extra[0]!r} was not applied by "
            f"the search ({', '.join(result.constraints)})"
        )
    for name in constraints.active:
        key = LIMIT_OF.get(name)
        if key and new_limits[key] != result.limits[key]:
            raise ValueError(
                f"relaxed_result fails: the limit {key} differs from the search's "
                f"({new_limits[key]} vs {result.limits[key]})"
            )
    if result.status != "converged" or result.infeasible_run is None or result.feasible_run is None:
        return None
    top = check_constraints(result.infeasible_run, robot, constraints)
    if all(c.satisfied for c in top.values()):
        return None
    margins = check_constraints(result.feasible_run, robot, constraints)
    return dataclasses.replace(
        result,
        binding=first_violation(top),
        violations=tuple(c for c in top.values() if not c.satisfied),
        margins=margins,
        constraints=constraints.active,
        limits=new_limits,
    )
