"""Controller tuning: the SDRE/LQR weights that maximise the DLCC, stable at the sampled rate
(docs/tuning.md, issue 28).

- :class:`TuningParameter`: one weight searched on a log scale within bounds: ``"Q"`` (every
  state), ``"Q.position"`` / ``"Q.velocity"`` (the n coordinates / their rates),
  ``"Q.<body>.position"`` / ``"Q.<body>.velocity"`` (one body's six), ``"R"`` (every motor),
  ``"integral"`` (the integral states' weights), ``"forgetting_time"`` and ``"prior_weight"``
  (the payload estimator).
- :class:`TuningProblem`: the robot, the path, the controller to tune (its other settings are
  kept), the sampled timing (control rate, computation and measurement delay), the payload
  the controller assumes (default 0 kg: the payload unknown), the DLCC tolerance, the
  real-time budget of a gain update and a fixed design of run options (e.g. measurement-noise
  seeds: the same for every candidate, common random numbers).
- :func:`evaluate_candidate`: one candidate's DLCC (the smallest over the design), whether it
  is admissible (every run of every search stable sampled, spectral radius below
  ``max_spectral_radius``, gain-update median within the budget), its binding constraint.
- :func:`tune_controller`: CMA-ES (:mod:`cablerobot.optimize.search`'s loop, seeded, on a process
  pool) or a full grid (``method="grid"``, small cases) over the parameters, started from the
  controller's own weights.
- :func:`verify_tuned`: the tuned and the reference controllers re-run in closed loop on the
  full path, payload known and unknown, and on a held-out design (seeds not used in tuning).

Every candidate is a pure function of picklable inputs (the robot travels as its file text).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import multiprocessing
import os
import re
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from cablerobot import _core
from cablerobot.controllers import (
    LQR,
    SDRE,
)
from cablerobot.dlcc import DLCCSettings, RunOptions, find_dlcc
from cablerobot.optimize.search import (
    OptimizationInterrupted,
    OptimizerSettings,
    _robot_cached,
    _run_cma,
    _worker_start,
)
from cablerobot.simulation import simulate

__all__ = [
    "TuningParameter",
    "TuningProblem",
    "CandidateEvaluation",
    "TuningResult",
    "TuneInterrupted",
    "ControllerCheck",
    "evaluate_candidate",
    "build_controller",
    "tune_controller",
    "verify_tuned",
    "check_controller",
    "PARAMETER_KINDS",
]

#: The weights a :class:`TuningParameter` may name (``<body>``: one of the robot's bodies).
PARAMETER_KINDS = (
    "Q",
    "Q.position",
    "Q.velocity",
    "Q.<body>.position",
    "Q.<body>.velocity",
    "R",
    "integral",
    "forgetting_time",
    "prior_weight",
)
_PENALTY = 100.0  # objective of an inadmissible candidate: above every -DLCC
_RADIUS = re.compile(r"spectral radius ([0-9.eE+-]+)")


@dataclass(frozen=True)
class TuningParameter:
    """One weight, searched on a log scale in ``[low, high]`` (both > 0)."""

    name: str
    low: float
    high: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ValueError(f"TuningParameter fails: name must be a string, got {self.name!r}")
        for bound in ("low", "high"):
            value = getattr(self, bound)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ValueError(
                    f"TuningParameter fails: {self.name}: {bound} must be a number, got {value!r}"
                )
            if not (math.isfinite(float(value)) and float(value) > 0):
                raise ValueError(
                    f"TuningParameter fails: {self.name}: {bound} must be finite and > 0 "
                    f"(the weights are searched on a log scale), got {value!r}"
                )
            object.__setattr__(self, bound, float(value))
        if self.low > self.high:
            raise ValueError(
                f"TuningParameter fails: {self.name}: low ({self.low:g}) must not exceed "
                f"high ({self.high:g})"
            )


@dataclass(frozen=True)
class TuningProblem:
    """What is tuned and how a candidate is rated.

    Parameters
    ----------
    robot_toml, robot_source : str
        The robot file's text and its name (:meth:`from_robot` fills them in).
    path : trajectory
        The path the DLCC is computed along (e.g. ``paper_path()``).
    controller : SDRE or LQR
        The controller to tune: its integral action and estimator are kept, the weights named
        by ``parameters`` replaced (the others are the controller's own).
    parameters : sequence of TuningParameter
        The weights searched (at least one; CMA-ES needs two with ``low < high``).
    control_rate : float
        Samples per second of the zero-order-hold loop [Hz].
    computation_delay : bool
        The torque of sample k is applied from sample k + 1 (one sample of computation).
    measurement_delay : float
        The controller sees the measurement this long before [s] (whole samples).
    gain_rate : float, optional
        Gain updates per second (default: simulate()'s).
    duration : float, optional
        Rate candidates on the first ``duration`` seconds of the path (default: all of it).
    model_payload : float or None
        The payload the controller assumes [kg]; 0 (default): the payload unknown; None: known.
    tolerance : float
        DLCC tolerance [kg].
    max_payload : float
        The largest payload searched [kg].
    gain_budget_us : float, optional
        Real-time budget of one gain update [us]: a candidate whose median gain-update time
        exceeds it is inadmissible. Default: the control period.
    max_spectral_radius : float
        A candidate is admissible only if every run's sampled loop has a spectral radius below
        this (1: stable).
    design : sequence of dict
        The fixed design: one dict of :class:`cablerobot.RunOptions` fields per scenario (e.g.
        ``{"measurement_noise_position": 1e-5, "noise_seed": 1}``); the candidate's DLCC is the
        smallest over the scenarios. Every candidate sees the same scenarios (common random
        numbers). Default: one scenario, no noise.
    """

    robot_toml: str
    robot_source: str
    path: Any
    controller: Any = field(default_factory=SDRE)
    parameters: Tuple[TuningParameter, ...] = ()
    control_rate: float = 1000.0
    computation_delay: bool = True
    measurement_delay: float = 0.0
    gain_rate: Optional[float] = None
    duration: Optional[float] = None
    model_payload: Optional[float] = 0.0
    tolerance: float = 0.01
    max_payload: float = 20.0
    gain_budget_us: Optional[float] = None
    max_spectral_radius: float = 1.0
    design: Tuple[Mapping[str, Any], ...] = ({},)

    def __post_init__(self) -> None:
        if not isinstance(self.controller, (SDRE, LQR)):
            raise ValueError(
                "TuningProblem fails: controller must be an SDRE or LQR description, got "
                f"{type(self.controller).__name__}"
            )
        params = tuple(self.parameters)
        if not params or not all(isinstance(p, TuningParameter) for p in params):
            raise ValueError(
                "TuningProblem fails: parameters must be a non-empty sequence of TuningParameter"
            )
        names = [p.name for p in params]
        if len(set(names)) != len(names):
            raise ValueError(f"TuningProblem fails: a parameter is named twice in {names}")
        object.__setattr__(self, "parameters", params)
        for p in params:
            if p.name in ("integral",) and self.controller.integral is None:
                raise ValueError(
                    "TuningProblem fails: parameter 'integral' needs a controller with "
                    "integral action (SDRE(integral=IntegralAction()))"
                )
            if p.name in ("forgetting_time", "prior_weight") and self.controller.estimator is None:
                raise ValueError(
                    f"TuningProblem fails: parameter {p.name!r} needs a controller with a "
                    "payload estimator (SDRE(estimator=PayloadEstimator()))"
                )
        for name in ("control_rate", "tolerance", "max_payload", "max_spectral_radius"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"TuningProblem fails: {name} must be finite and > 0, got {value!r}"
                )
        design = tuple(dict(d) for d in self.design)
        if not design:
            raise ValueError("TuningProblem fails: design must hold at least one scenario")
        object.__setattr__(self, "design", design)
        for d in design:  # every run's options checked here, not in a worker
            try:
                self.run_options(d)
                self.run_options(d, full_path=True)
            except TypeError as e:
                raise ValueError(f"TuningProblem fails: design scenario {d!r}: {e}") from None
        # Unknown parameter names fail here, not in a worker.
        build_controller(self, [math.log10(p.low) for p in params])

    @classmethod
    def from_robot(cls, robot: Any, path: Any, **kw: Any) -> "TuningProblem":
        """A problem for a :class:`cablerobot.Robot` (its file text travels to the workers)."""
        return cls(robot_toml=robot.toml, robot_source=robot.source, path=path, **kw)

    @property
    def robot(self) -> Any:
        """The robot (parsed once per process)."""
        return _robot_cached(self.robot_toml, self.robot_source)

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def budget_us(self) -> float:
        """The gain update's real-time budget [us]."""
        if self.gain_budget_us is not None:
            return float(self.gain_budget_us)
        return 1e6 / float(self.control_rate)

    def run_options(self, scenario: Mapping[str, Any], full_path: bool = False) -> Any:
        """The RunOptions of one scenario (sampled timing at the problem's rate and delays)."""
        kw: Dict[str, Any] = dict(
            timing="sampled",
            control_rate=float(self.control_rate),
            computation_delay=bool(self.computation_delay),
            measurement_delay=float(self.measurement_delay),
            gain_rate=self.gain_rate,
            duration=None if full_path else self.duration,
        )
        kw.update(scenario)
        return RunOptions(**kw)

    def start(self) -> np.ndarray:
        """The controller's own weights (log10), clipped into the bounds."""
        values = np.array([_current_value(self, p.name) for p in self.parameters])
        lo = np.log10([p.low for p in self.parameters])
        hi = np.log10([p.high for p in self.parameters])
        clipped: np.ndarray = np.clip(np.log10(values), lo, hi)
        return clipped


def _body_indices(robot: Any, body: str, owner: str) -> List[int]:
    if body not in robot.body_names:
        raise ValueError(
            f"{owner} fails: no body {body!r} in the robot (bodies: {', '.join(robot.body_names)})"
        )
    names = [f"{body}.{c}" for c in ("x", "y", "z", "psi", "theta", "phi")]
    return [int(i) for i in _core.integral_coordinates(robot.core, names)]


def _state_diagonal(problem: TuningProblem, controller: Any) -> np.ndarray:
    robot = problem.robot
    Q = controller.state_weight(robot)
    if np.count_nonzero(Q - np.diag(np.diag(Q))):
        raise ValueError(
            "TuningProblem fails: the controller's Q must be diagonal to tune it per group"
        )
    return np.array(np.diag(Q), dtype=float)


def _current_value(problem: TuningProblem, name: str) -> float:
    """The controller's own value of a parameter (a group's mean where it varies)."""
    c = problem.controller
    robot = problem.robot
    n = robot.num_coordinates
    if name.startswith("Q"):
        q = _state_diagonal(problem, c)
        return float(np.mean(q[_state_group(robot, name, n)]))
    if name == "R":
        return float(np.mean(np.diag(c.input_weight(robot))))
    if name == "integral":
        w = c.integral.weights

        return float(np.mean(w)) if w is not None else float(_core.DEFAULT_INTEGRAL_WEIGHT)
    if name in ("forgetting_time", "prior_weight"):
        return float(getattr(c.estimator, name))
    raise ValueError(
        f"TuningProblem fails: unknown parameter {name!r} (one of {', '.join(PARAMETER_KINDS)})"
    )


def _state_group(robot: Any, name: str, n: int) -> List[int]:
    parts = name.split(".")
    if name == "Q":
        return list(range(2 * n))
    if name == "Q.position":
        return list(range(n))
    if name == "Q.velocity":
        return list(range(n, 2 * n))
    if len(parts) == 3 and parts[2] in ("position", "velocity"):
        idx = _body_indices(robot, parts[1], "TuningProblem")
        return idx if parts[2] == "position" else [n + i for i in idx]
    raise ValueError(
        f"TuningProblem fails: unknown parameter {name!r} (one of {', '.join(PARAMETER_KINDS)})"
    )


def build_controller(problem: TuningProblem, log_values: Sequence[float] | np.ndarray) -> Any:
    """The controller of a candidate: ``problem.controller`` with the parameters set to
    ``10 ** log_values`` (general groups first, then one body's, so the specific wins)."""
    c = problem.controller
    robot = problem.robot
    n = robot.num_coordinates
    values = {p.name: 10.0 ** float(v) for p, v in zip(problem.parameters, log_values, strict=True)}
    q = _state_diagonal(problem, c)
    R: Any = c.R
    integral = c.integral
    estimator = c.estimator
    order = sorted(values, key=lambda k: (k.count("."), k))
    for name in order:
        value = values[name]
        if name.startswith("Q"):
            q[_state_group(robot, name, n)] = value
        elif name == "R":
            R = value
        elif name == "integral":
            integral = dataclasses.replace(integral, weights=value)
        elif name in ("forgetting_time", "prior_weight"):
            estimator = dataclasses.replace(estimator, **{name: value})
        else:
            _current_value(problem, name)  # raises the unknown-name error
    return type(c)(
        Q=q,
        R=R,
        gravity_factor_min_height=c.gravity_factor_min_height,
        integral=integral,
        estimator=estimator,
    )


@dataclass(frozen=True)
class CandidateEvaluation:
    """One candidate's rating.

    ``capacity_kg``: the DLCC (the smallest over the design; 0 if a run failed);
    ``admissible``: every run of every search stable sampled (``spectral_radius`` below the
    problem's bound) and the gain-update median within the budget; ``objective``: what CMA-ES
    minimises (``-capacity_kg``, or ``_PENALTY`` plus the log of the radius when
    inadmissible); ``spectral_radius``: the largest radius of any run (from the error message
    when a run stopped unstable); ``gain_update_us``: the largest median gain-update time of
    the runs; ``binding``: the binding constraint of the smallest scenario's search;
    ``error``: the message of a failed run; ``runs``: closed-loop runs made."""

    capacity_kg: float
    admissible: bool
    objective: float
    spectral_radius: float
    gain_update_us: float
    binding: str
    per_scenario_kg: Tuple[float, ...]
    runs: int
    wall_time: float
    error: str = ""


class _RecordingSimulator:
    """simulate(), keeping the largest spectral radius and gain-update median of the runs."""

    def __init__(self) -> None:
        self._simulate = simulate
        self.radius = 0.0
        self.gain_us = 0.0
        self.runs = 0

    def __call__(self, *args: Any, **kw: Any) -> Any:
        self.runs += 1
        result = self._simulate(*args, **kw)
        self.radius = max(self.radius, float(result.max_spectral_radius))
        if result.gain_update_time_us.count:
            self.gain_us = max(self.gain_us, float(result.gain_update_time_us.median_us))
        return result


def _search(
    problem: TuningProblem,
    controller: Any,
    scenario: Mapping[str, Any],
    model_payload: Optional[float],
    full_path: bool = False,
) -> Tuple[Optional[Any], _RecordingSimulator, str]:
    """One DLCC search in sampled timing: (result or None, the runs' record, error)."""
    settings = DLCCSettings(
        model_payload=model_payload,
        tolerance=problem.tolerance,
        max_payload=problem.max_payload,
        probe_payload=min(1.0, problem.max_payload),
        simulation=problem.run_options(scenario, full_path),
    )
    sim = _RecordingSimulator()
    try:
        return find_dlcc(problem.robot, problem.path, controller, settings, simulator=sim), sim, ""
    except RuntimeError as e:  # SimulationError (unstable sampled), CareError, no convergence
        match = _RADIUS.search(str(e))
        if match:
            sim.radius = max(sim.radius, float(match.group(1)))
        else:
            sim.radius = max(sim.radius, math.inf) if "unstable" in str(e) else sim.radius
        return None, sim, str(e)


def _binding(result: Any) -> str:
    b = result.binding
    if b is None:
        return str(result.status)
    return str(b.describe()) if hasattr(b, "describe") else str(b)


def evaluate_candidate(
    problem: TuningProblem, log_values: Sequence[float] | np.ndarray
) -> CandidateEvaluation:
    """Rate one candidate (``log10`` of the parameters): the DLCC with the problem's model
    payload over every scenario of the design, in sampled timing (docs/tuning.md)."""
    start = time.perf_counter()
    controller = build_controller(problem, log_values)
    capacities: List[float] = []
    radius, gain_us, runs = 0.0, 0.0, 0
    binding, error = "", ""
    for scenario in problem.design:
        result, sim, err = _search(problem, controller, scenario, problem.model_payload)
        radius, gain_us, runs = max(radius, sim.radius), max(gain_us, sim.gain_us), runs + sim.runs
        if result is None:
            error = err
            capacities.append(0.0)
            break
        if not capacities or result.payload_kg < min(capacities):
            binding = _binding(result)
        capacities.append(float(result.payload_kg))
    capacity = min(capacities)
    stable = not error and radius < problem.max_spectral_radius
    in_budget = gain_us <= problem.budget_us()
    admissible = stable and in_budget
    if admissible:
        objective = -capacity
    else:
        shaping = math.log10(radius) if math.isfinite(radius) and radius > 0 else 10.0
        objective = _PENALTY + max(shaping, 0.0) + max(gain_us / problem.budget_us() - 1.0, 0.0)
        if not error and not in_budget:
            error = (
                f"gain update median {gain_us:.1f} us exceeds the budget "
                f"{problem.budget_us():.1f} us"
            )
        elif not error:
            error = f"spectral radius {radius:.6g} is not below {problem.max_spectral_radius:g}"
    return CandidateEvaluation(
        capacity_kg=capacity,
        admissible=admissible,
        objective=objective,
        spectral_radius=radius,
        gain_update_us=gain_us,
        binding=binding,
        per_scenario_kg=tuple(capacities),
        runs=runs,
        wall_time=time.perf_counter() - start,
        error=error,
    )


@dataclass(frozen=True)
class _TuneObjective:
    """Picklable: rates one candidate given in the unit cube (optimize._run_cma's protocol)."""

    problem: TuningProblem
    lower: Tuple[float, ...]
    upper: Tuple[float, ...]

    def parameters(self, u: Sequence[float] | np.ndarray) -> np.ndarray:
        lo, hi = np.array(self.lower), np.array(self.upper)
        p: np.ndarray = lo + np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * (hi - lo)
        return p

    def __call__(self, u: Sequence[float] | np.ndarray) -> CandidateEvaluation:
        return evaluate_candidate(self.problem, self.parameters(u))


@dataclass(frozen=True, eq=False)
class TuningResult:
    """The best admissible candidate, the start's rating and every rated candidate.

    ``best`` / ``best_evaluation``: log10 of the parameters and their rating (``best_controller``
    the controller); ``start`` / ``start_evaluation``: the controller's own weights (clipped
    into the bounds); ``candidates``: every rated (log10 parameters, CandidateEvaluation);
    ``history``: (evaluations, best admissible DLCC so far [kg]) per generation."""

    problem: TuningProblem
    best: np.ndarray
    best_evaluation: CandidateEvaluation
    start: np.ndarray
    start_evaluation: CandidateEvaluation
    candidates: Tuple[Tuple[np.ndarray, CandidateEvaluation], ...]
    evaluations: int
    generations: int
    history: Tuple[Tuple[int, float], ...]
    wall_time: float
    method: str
    stop: str

    @property
    def best_controller(self) -> Any:
        return build_controller(self.problem, self.best)

    def values(self, log_values: Optional[Sequence[float] | np.ndarray] = None) -> Dict[str, float]:
        """``{parameter name: value}`` of a candidate (default the best)."""
        v = self.best if log_values is None else log_values
        return {n: 10.0 ** float(x) for n, x in zip(self.problem.names, v, strict=True)}

    @property
    def admissible(self) -> List[Tuple[np.ndarray, CandidateEvaluation]]:
        """The rated candidates that are admissible."""
        return [(p, e) for p, e in self.candidates if e.admissible]


class TuneInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`tune_controller`, with what it had rated: ``candidates`` every
    candidate rated before the interrupt as (parameters, CandidateEvaluation), the start
    first when it was rated; ``best`` the best of them (``best[1].admissible`` says whether it
    may be used; None if nothing was rated); ``history`` as in :class:`TuningResult`. The
    candidates of a CMA-ES generation or a grid worker in progress are lost (they are rated
    together)."""

    def __init__(
        self,
        problem: TuningProblem,
        candidates: Sequence[Tuple[np.ndarray, CandidateEvaluation]],
        history: Sequence[Tuple[int, float]],
    ) -> None:
        super().__init__("optimize controller interrupted")
        self.problem = problem
        self.candidates = [(np.asarray(p, dtype=float), e) for p, e in candidates]
        self.history = list(history)
        best: Optional[Tuple[np.ndarray, CandidateEvaluation]] = None
        for p, e in self.candidates:
            if best is None or _better(e, best[1]):
                best = (p, e)
        self.best = best


def _better(a: CandidateEvaluation, b: CandidateEvaluation) -> bool:
    if a.admissible != b.admissible:
        return a.admissible
    return a.objective < b.objective


def _rate_grid(
    objective: _TuneObjective,
    batch: List[np.ndarray],
    rated: Optional[List[CandidateEvaluation]] = None,
) -> List[CandidateEvaluation]:
    """Rates `batch` in order; `rated`, if given, receives each rating as it is made (what a
    Ctrl-C keeps)."""
    out: List[CandidateEvaluation] = [] if rated is None else rated
    for u in batch:
        out.append(objective(u))
    return out


def grid_points(problem: TuningProblem, points: int) -> List[np.ndarray]:
    """The log10 grid of ``points`` values per parameter (``low`` to ``high``), row-major."""
    axes = [np.linspace(math.log10(p.low), math.log10(p.high), points) for p in problem.parameters]
    return [np.array(c) for c in itertools.product(*axes)]


def tune_controller(
    problem: TuningProblem,
    *,
    method: str = "cma",
    seed: int = 1,
    max_evaluations: int = 40,
    popsize: Optional[int] = None,
    sigma0: float = 0.3,
    workers: int = 2,
    grid: int = 5,
    progress: Optional[Callable[[Any], None]] = None,
) -> TuningResult:
    """Maximise the DLCC of ``problem`` over its parameters.

    ``method="cma"``: CMA-ES (the ``cma`` package, through :mod:`cablerobot.optimize.search`'s loop:
    seeded, ``workers`` processes, the start rated first), at most ``max_evaluations``
    candidates plus the start. ``method="grid"``: every point of the ``grid``-per-axis log
    grid (small cases). The best is the admissible candidate with the largest DLCC; an
    inadmissible one is never reported as best unless none is admissible
    (``best_evaluation.admissible`` says so)."""
    if method not in ("cma", "grid"):
        raise ValueError(f"tune_controller fails: method must be 'cma' or 'grid', got {method!r}")
    for name, value in (("max_evaluations", max_evaluations), ("workers", workers), ("grid", grid)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(
                f"tune_controller fails: {name} must be an integer >= 1, got {value!r}"
            )
    lo = tuple(math.log10(p.low) for p in problem.parameters)
    hi = tuple(math.log10(p.high) for p in problem.parameters)
    objective = _TuneObjective(problem, lo, hi)
    x0 = problem.start()
    span = np.where(np.array(hi) > np.array(lo), np.array(hi) - np.array(lo), 1.0)
    t0 = time.perf_counter()
    rated: List[Tuple[np.ndarray, Any]] = []
    if method == "cma":
        settings = OptimizerSettings(
            seed=seed,
            max_evaluations=max_evaluations,
            popsize=popsize,
            workers=workers,
            sigma0=sigma0,
            tolfun=0.5 * problem.tolerance,
        )
        try:
            _, _, evaluations, generations, history, stop = _run_cma(
                objective,  # type: ignore[arg-type]  # the same protocol as optimize._Objective
                x0,
                settings,
                progress,
                rated_out=rated,
                bounded=False,
            )
        except OptimizationInterrupted as interrupted:
            # optimize's loop types its ratings as its own Evaluation; they are this objective's.
            candidates: List[Tuple[np.ndarray, Any]] = list(interrupted.evaluations)
            raise TuneInterrupted(problem, candidates, interrupted.history) from None
    else:
        points = [x0, *grid_points(problem, grid)]
        units = [(p - np.array(lo)) / span for p in points]
        if workers > 1:
            with multiprocessing.get_context("fork").Pool(workers) as pool:
                chunks = [units[i::workers] for i in range(workers)]
                try:
                    parts = pool.map(_rate_grid_chunk, [(objective, c) for c in chunks])
                except KeyboardInterrupt:
                    # The workers return their chunks whole: nothing finished is known here.
                    raise TuneInterrupted(problem, [], []) from None
            by_index: Dict[int, CandidateEvaluation] = {}
            for w, part in enumerate(parts):
                for j, e in enumerate(part):
                    by_index[w + j * workers] = e
            ratings = [by_index[i] for i in range(len(units))]
        else:
            ratings = []
            try:
                _rate_grid(objective, units, ratings)
            except KeyboardInterrupt:
                done = [(objective.parameters(u), e) for u, e in zip(units, ratings, strict=False)]
                best_kg = max((e.capacity_kg for _, e in done if e.admissible), default=math.nan)
                raise TuneInterrupted(problem, done, [(len(done), best_kg)]) from None
        rated = [(objective.parameters(u), e) for u, e in zip(units, ratings, strict=True)]
        evaluations, generations, stop = len(rated), 1, "grid"
        best_kg = max((e.capacity_kg for _, e in rated if e.admissible), default=math.nan)
        history = [(len(rated), best_kg)]
    start_p, start_e = rated[0]
    best_p, best_e = start_p, start_e
    for p, e in rated[1:]:
        if _better(e, best_e):
            best_p, best_e = p, e
    return TuningResult(
        problem=problem,
        best=np.asarray(best_p, dtype=float),
        best_evaluation=best_e,
        start=np.asarray(start_p, dtype=float),
        start_evaluation=start_e,
        candidates=tuple((np.asarray(p, dtype=float), e) for p, e in rated),
        evaluations=evaluations,
        generations=generations,
        history=tuple(history),
        wall_time=time.perf_counter() - t0,
        method=method,
        stop=stop,
    )


def _rate_grid_chunk(job: Tuple[_TuneObjective, List[np.ndarray]]) -> List[CandidateEvaluation]:
    _worker_start(os.getppid())
    objective, batch = job
    return _rate_grid(objective, batch)


# --------------------------------------------------------------------------------------
# Verification in closed loop
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ControllerCheck:
    """A controller re-run in closed loop on the full path in sampled timing.

    ``known`` / ``unknown``: the DLCC searches with the payload known and unknown (the
    problem's ``model_payload``) on the tuning design's first scenario; ``held_out``: the
    unknown-payload DLCC per held-out scenario; ``spectral_radius``: the largest radius of
    every run; ``worst_error_mm``: the largest end-effector error of the unknown-payload
    feasible run (carrying its DLCC); ``margins``: that run's margins ``{constraint: slack}``;
    ``error``: the message if a run failed (unstable sampled)."""

    label: str
    controller: Any
    known: Optional[Any]
    unknown: Optional[Any]
    held_out: Tuple[Optional[Any], ...]
    spectral_radius: float
    gain_update_us: float
    worst_error_mm: float
    margins: Dict[str, float]
    error: str

    @property
    def stable(self) -> bool:
        return not self.error and self.spectral_radius < 1.0

    def kg(self, which: str) -> float:
        """The DLCC of ``"known"``, ``"unknown"`` or ``"held_out"`` (the smallest) [kg]."""
        if which == "held_out":
            values = [r.payload_kg if r is not None else 0.0 for r in self.held_out]
            return float(min(values)) if values else math.nan
        r = getattr(self, which)
        return float(r.payload_kg) if r is not None else 0.0

    def binding(self, which: str = "unknown") -> str:
        r = getattr(self, which)
        return _binding(r) if r is not None else (self.error[:80] or "none")


def check_controller(
    problem: TuningProblem,
    controller: Any,
    label: str,
    held_out: Sequence[Mapping[str, Any]] = (),
    full_path: bool = True,
) -> ControllerCheck:
    """Re-run ``controller`` in closed loop on the full path (``full_path``; else the tuning
    path), sampled at the problem's rate and delays: DLCC known and unknown, and unknown on
    each held-out scenario."""
    radius, gain_us = 0.0, 0.0
    error = ""
    scenario = problem.design[0]
    out: Dict[str, Any] = {}
    for which, model in (("unknown", problem.model_payload), ("known", None)):
        result, sim, err = _search(problem, controller, scenario, model, full_path=full_path)
        radius, gain_us = max(radius, sim.radius), max(gain_us, sim.gain_us)
        error = error or err
        out[which] = result
    held: List[Optional[Any]] = []
    for s in held_out:
        result, sim, err = _search(
            problem, controller, s, problem.model_payload, full_path=full_path
        )
        radius, gain_us = max(radius, sim.radius), max(gain_us, sim.gain_us)
        error = error or err
        held.append(result)
    worst, margins = math.nan, {}
    unknown = out["unknown"]
    if unknown is not None and unknown.feasible_run is not None:
        worst = 1e3 * float(np.max(unknown.feasible_run.position_error))
        margins = {k: float(-c.excess) for k, c in unknown.margins.items()}
    return ControllerCheck(
        label=label,
        controller=controller,
        known=out["known"],
        unknown=unknown,
        held_out=tuple(held),
        spectral_radius=radius,
        gain_update_us=gain_us,
        worst_error_mm=worst,
        margins=margins,
        error=error,
    )


def verify_tuned(
    result: TuningResult,
    references: Mapping[str, Any],
    held_out: Sequence[Mapping[str, Any]] = (),
) -> List[ControllerCheck]:
    """The tuned controller and each reference (label -> controller) re-run on the full path
    and the held-out scenarios (:func:`check_controller`); the tuned one first."""
    checks = [check_controller(result.problem, result.best_controller, "tuned", held_out)]
    for label, controller in references.items():
        checks.append(check_controller(result.problem, controller, label, held_out))
    return checks
