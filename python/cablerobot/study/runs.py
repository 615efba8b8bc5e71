"""Run functions: one run of a study is a pure function of picklable inputs.

``closed_loop(inputs, params)`` is the default: the plant is the study's robot with the
sampled perturbations applied (perturb.py), the controller is built from the nominal robot
(``simulate(..., model_robot=nominal)``) with the study's assumed payload, and the metrics are
read from the recorded run. ``run_batch`` is what a Dask task executes: several runs, each
one's exception caught and returned as a failed record with its message (a raising run is
never dropped).
"""

from __future__ import annotations

import functools
import importlib
import math
import os
import socket
import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from cablerobot import _core
from cablerobot.controllers import (
    LQR,
    SDRE,
    ComputedTorque,
    IntegralAction,
    OpenLoop,
    PayloadEstimator,
)
from cablerobot.dlcc import ConstraintSet, DLCCSettings, RunOptions, check_constraints, find_dlcc
from cablerobot.simulation import simulate
from cablerobot.study.perturb import initial_offsets, nominal_robot, plant_robot
from cablerobot.study.spec import noise_seed, run_key
from cablerobot.trajectories import _core_robot, paper_path

__all__ = [
    "BatchResult",
    "RunOutput",
    "RunRecord",
    "closed_loop",
    "run_batch",
    "resolve_run_function",
]


@dataclass(frozen=True)
class RunOutput:
    """What a run function returns: scalar metrics, optional time series, a detail line."""

    metrics: Dict[str, float]
    series: Optional[Dict[str, np.ndarray]] = None
    detail: str = ""


@dataclass(frozen=True)
class RunRecord:
    """One finished run as the driver stores it."""

    key: str
    index: int
    params: Dict[str, float]
    status: str  # "ok" or "failed"
    metrics: Dict[str, float] = field(default_factory=dict)
    error: str = ""
    detail: str = ""
    wall_time: float = 0.0
    worker: str = ""
    series: Optional[Dict[str, np.ndarray]] = None
    cpu_time: float = 0.0  # the worker thread's CPU time in the run (not stored)


@dataclass(frozen=True)
class BatchResult:
    """What a Dask task returns: its runs, and when it ran on which worker thread
    (``host:pid:thread``, the worker's clock ``time.time()``), for the driver's account of
    the overhead (ExecutionStats)."""

    records: List[RunRecord]
    worker: str
    started: float
    finished: float


RunFunction = Callable[[Mapping[str, Any], Mapping[str, float]], RunOutput]


@functools.lru_cache(maxsize=16)
def resolve_run_function(spec: str) -> RunFunction:
    """``"module:function"`` -> the function. @raises ValueError if it cannot be imported."""
    module_name, _, attr = spec.partition(":")
    try:
        function = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as error:
        raise ValueError(f"run_function {spec!r} cannot be imported: {error}") from None
    if not callable(function):
        raise ValueError(f"run_function {spec!r} is not callable")
    # An attribute imported by name has no static type; its signature is the caller's contract.
    return function  # type: ignore[no-any-return]


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def run_batch(
    function_spec: str,
    inputs: Mapping[str, Any],
    batch: Sequence[Tuple[str, int, Dict[str, float]]],
) -> BatchResult:
    """Runs every (key, index, params) of a batch; an exception becomes a failed record."""
    started = time.time()
    function = resolve_run_function(function_spec)
    worker = _worker_name()
    records: List[RunRecord] = []
    for key, index, params in batch:
        start, cpu = time.perf_counter(), time.thread_time()
        try:
            output = function(inputs, params)
            metrics = {k: float(v) for k, v in output.metrics.items()}
            records.append(
                RunRecord(
                    key,
                    index,
                    params,
                    "ok",
                    metrics,
                    "",
                    output.detail,
                    time.perf_counter() - start,
                    worker,
                    output.series,
                    time.thread_time() - cpu,
                )
            )
        except Exception as error:  # noqa: BLE001 - every failure of a run is recorded
            message = f"{type(error).__name__}: {error}"
            if not str(error):
                message += " " + traceback.format_exc(limit=3)
            records.append(
                RunRecord(
                    key,
                    index,
                    params,
                    "failed",
                    {},
                    message,
                    "",
                    time.perf_counter() - start,
                    worker,
                    None,
                    time.thread_time() - cpu,
                )
            )
    # the thread too: a worker process with several threads runs several tasks at once
    return BatchResult(records, f"{worker}:{threading.get_ident()}", started, time.time())


def _controller(spec: Mapping[str, Any]) -> Any:
    kind = spec["type"]
    options = {k: v for k, v in spec.items() if k != "type"}
    # [controller.integral] / [controller.estimator] as the file gives them (present: enabled
    # unless enabled = false), checked by the C++ scenario reader.
    for key, make in (("integral", IntegralAction), ("estimator", PayloadEstimator)):
        if key in options:
            table = dict(options.pop(key))
            if table.pop("enabled", True):
                options[key] = make(**table)
    if kind == "sdre":
        return SDRE(**options)
    if kind == "lqr":
        return LQR(**options)
    if kind == "computed_torque":
        return ComputedTorque(**options)
    return OpenLoop()


def _sampled_path(robot: Any, t: Mapping[str, Any]) -> Any:
    """The C++ trajectory of a study's sampled trajectory (or paper path with a sampled middle
    motion), from the files its canonical form names."""
    paper = {
        k: t[k] for k in ("rotation", "middle", "middle_scale", "duration", "radius") if k in t
    }
    for key in ("middle_offset", "center"):
        if key in t:
            paper[key] = list(t[key])
    spec = _core.TrajectorySpec(
        type=t["type"],
        paper=paper if paper else {},
        file=t.get("file", ""),
        middle_file=t.get("middle_file", ""),
        boundary=t["boundary"],
    )
    return _core.scenario_trajectory(_core_robot(robot), spec)


def constraint_set(inputs: Mapping[str, Any]) -> Any:
    """The study's constraints as a :class:`cablerobot.ConstraintSet`."""
    spec = inputs["constraints"]
    limits = {k: v for k, v in spec.items() if k != "apply"}
    return ConstraintSet.only(*spec["apply"], **limits)


def closed_loop(inputs: Mapping[str, Any], params: Mapping[str, float]) -> RunOutput:
    """One closed-loop run of a study with the sampled parameter values ``params``.

    Metrics: ``max_tracking_error`` [m]; ``peak_torque_ratio``, the largest ``|tau| /
    tau_limit(beta')`` over the samples and motors whose limit is positive (1 = on the
    torque-speed envelope, from the recorded torque margin ``tau_limit - |tau|``);
    ``zero_torque_limit_samples``, the samples at which some motor's limit is zero (not in
    the ratio); ``min_torque_margin`` [N m];
    ``max_abs_torque`` [N m]; ``min_tension`` [N]; ``min_cable_distance`` [m]; ``feasible``
    (1 if every constraint of the study holds, by :func:`cablerobot.constraints.check_constraints`);
    with ``outputs.dlcc`` also ``dlcc`` [kg], the DLCC of the perturbed plant.
    """
    nominal = nominal_robot(inputs["robot_toml"], inputs["robot_name"])
    plant = plant_robot(nominal, params, inputs["hows"])
    t = inputs["trajectory"]
    path: Any
    if "type" in t:  # CSV samples: the C++ scenario's trajectory (the file as hashed)
        path = _sampled_path(nominal, t)
    else:
        path = paper_path(
            rotation=t["rotation"],
            middle=t["middle"],
            middle_offset=tuple(t["middle_offset"]),
            middle_scale=t["middle_scale"],
            duration=t["duration"],
            radius=t["radius"],
            center=tuple(t["center"]),
        )
    payload = float(params.get("payload", inputs["plant_payload"]))
    model_payload = inputs["model_payload"]
    offset, any_offset = initial_offsets(nominal, params)
    initial_state = None
    if any_offset:
        X0, Xd0, _ = path.evaluate(0.0, nominal)
        initial_state = np.concatenate([X0 + offset, Xd0])
    controller = _controller(inputs["controller"])
    # The run settings by the field list's names: the timing and whatever else the file gave.
    timing = {**inputs["timing"], **inputs.get("settings", {})}
    noise: Dict[str, Any] = {}
    if inputs.get("measurement_noise") is not None:
        spec = inputs["measurement_noise"]
        noise = {
            "measurement_noise_position": spec["position"],
            "measurement_noise_velocity": spec["velocity"],
            "noise_seed": noise_seed(run_key(dict(inputs), dict(params))),
        }
    result = simulate(
        plant,
        path,
        controller,
        payload=payload,
        model_payload=payload if model_payload is None else model_payload,
        duration=inputs["duration"],
        initial_state=initial_state,
        model_robot=nominal,
        **{**timing, **noise},
    )
    constraints = constraint_set(inputs)
    checks = check_constraints(result, plant, constraints)
    torques = np.abs(result.torques)
    envelope = torques + result.torque_margin  # tau_limit(beta') of every sample and motor
    # Where a motor's limit is zero (at or above its free speed) |tau| / tau_limit is no
    # number: those samples are counted (zero_torque_limit_samples) and the ratio is over the
    # others (nan if there are none); the torque constraint judges them (margin < 0 if
    # |tau| > 0 there).
    positive = envelope > 0
    ratio = np.divide(torques, envelope, out=np.full(torques.shape, np.nan), where=positive)
    zero_limit = int(np.count_nonzero(~np.all(positive, axis=1)))
    feasible = all(c.satisfied for c in checks.values())
    metrics = {
        "max_tracking_error": float(np.max(result.position_error)),
        "peak_torque_ratio": float(np.max(ratio[positive])) if positive.any() else math.nan,
        "zero_torque_limit_samples": float(zero_limit),
        "min_torque_margin": float(np.min(result.torque_margin)),
        "max_abs_torque": float(np.max(torques)),
        "min_tension": float(np.min(result.tensions)),
        "min_cable_distance": float(np.min(result.min_cable_distance)),
        "feasible": 1.0 if feasible else 0.0,
    }
    broken = [c.describe() for c in checks.values() if not c.satisfied]
    detail = "; ".join(broken)
    if inputs["dlcc"] is not None:
        options = RunOptions(
            duration=inputs["duration"],
            timing=timing["timing"],
            gain_rate=timing["gain_rate"],
            control_rate=timing["control_rate"],
            output_dt=timing["output_dt"],
            rtol=timing["rtol"],
            atol=timing["atol"],
            **noise,  # every run of the search sees this run's noise (its key's seed)
        )
        settings = DLCCSettings(
            constraints=constraints,
            model_payload=model_payload,
            tolerance=inputs["dlcc"]["tolerance"],
            max_payload=inputs["dlcc"]["max_payload"],
            simulation=options,
        )
        capacity = find_dlcc(
            plant,
            path,
            controller,
            settings,
            simulator=functools.partial(simulate, model_robot=nominal),
        )
        metrics["dlcc"] = float(capacity.payload_kg)
    series = None
    if inputs["time_series"]:
        series = {
            "t": np.asarray(result.t, dtype=float),
            "position_error": np.asarray(result.position_error, dtype=float),
            "torque_ratio": np.fmax.reduce(ratio, axis=1),  # nan: every limit zero
            "min_tension": np.asarray(result.min_tension, dtype=float),
        }
    return RunOutput(metrics, series, detail)
