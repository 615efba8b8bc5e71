"""``cablerobot optimize controller`` (docs/tuning.md): the controller's weights tuned for the
DLCC with the payload unknown, sampled at the control rate, verified on the full path and on
held-out noise seeds, with a table and a figure.

Everything computed is in :mod:`cablerobot.tune`; the figure and the table are drawn here.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import multiprocessing
import os
import time
from pathlib import Path
from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

from cablerobot._outputs import check_output_directory, jsonable
from cablerobot.controllers import LQR, SDRE, IntegralAction, PayloadEstimator
from cablerobot.model import load_robot
from cablerobot.optimize.reports import _Reporter
from cablerobot.optimize.search import _worker_start, write_atomic
from cablerobot.trajectories import paper_path
from cablerobot.tune import (
    TuneInterrupted,
    TuningParameter,
    TuningProblem,
    _current_value,
    check_controller,
    tune_controller,
)

__all__ = ["run_controller", "default_parameters", "reference_controllers"]


def default_parameters(robot: Any, law: str) -> List[Tuple[str, float, float]]:
    """Q per body (position, velocity), R, and the law's own weights."""
    params: List[Tuple[str, float, float]] = []
    for body in robot.body_names:
        params.append((f"Q.{body}.position", 1.0, 1e6))
        params.append((f"Q.{body}.velocity", 1e-2, 1e4))
    params.append(("R", 1e-1, 1e3))
    if law == "integral":
        params.append(("integral", 1e1, 1e7))
    elif law == "estimator":
        params.append(("forgetting_time", 1e-3, 10.0))
        params.append(("prior_weight", 1e-1, 1e5))
    return params


def _law_controller(kind: str, law: str, **weights: Any) -> Any:
    cls = SDRE if kind == "sdre" else LQR
    extra: Dict[str, Any] = {}
    if law == "integral":
        extra["integral"] = IntegralAction()
    elif law == "estimator":
        extra["estimator"] = PayloadEstimator()
    return cls(**weights, **extra)


def reference_controllers(kind: str, law: str) -> Dict[str, Any]:
    """The hand-picked weights: the paper's (Q = 100 I, R = 0.1 I, the controller study's)
    and the softened R = 100 I (the SIL scenario's R = 10 I is unstable with one sample of
    computation delay at 1 kHz, docs/tuning.md)."""
    return {
        "hand-picked (Q = 100 I, R = 0.1 I)": _law_controller(kind, law),
        "hand-picked (Q = 100 I, R = 100 I)": _law_controller(kind, law, R=100.0),
    }


def _check_job(job: Tuple[Any, Any, str, Sequence[Dict[str, Any]], bool]) -> Any:
    _worker_start(os.getppid())
    problem, controller, label, held_out, full_path = job
    return check_controller(problem, controller, label, held_out, full_path=full_path)


def _verify(
    problem: Any,
    controllers: Dict[str, Any],
    held_out: List[Dict[str, Any]],
    workers: int,
    full_path: bool,
) -> List[Any]:

    jobs = [(problem, c, label, held_out, full_path) for label, c in controllers.items()]
    if workers <= 1 or len(jobs) == 1:
        return [check_controller(p, c, lb, h, full_path=f) for p, c, lb, h, f in jobs]
    with multiprocessing.get_context("fork").Pool(min(workers, len(jobs))) as pool:
        return list(pool.map(_check_job, jobs, chunksize=1))


def _weights_text(problem: Any, controller: Any) -> str:
    """The weights of a controller in the parameters' terms."""
    probe = TuningProblem(
        robot_toml=problem.robot_toml,
        robot_source=problem.robot_source,
        path=problem.path,
        controller=controller,
        parameters=problem.parameters,
    )
    return ", ".join(f"{n} {_current_value(probe, n):.3g}" for n in problem.names)


def _fmt(x: float, digits: int = 4) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _row(problem: Any, check: Any) -> Dict[str, Any]:
    return {
        "controller": check.label,
        "weights": _weights_text(problem, check.controller),
        "stable": check.stable,
        "spectral_radius": check.spectral_radius,
        "dlcc_known_kg": check.kg("known") if check.stable else 0.0,
        "dlcc_unknown_kg": check.kg("unknown") if check.stable else 0.0,
        "dlcc_held_out_kg": check.kg("held_out") if check.stable else 0.0,
        "binding_unknown": check.binding("unknown") if check.stable else check.error[:120],
        "worst_error_mm": check.worst_error_mm,
        "margins": check.margins,
        "gain_update_us": check.gain_update_us,
    }


def _table(rows: Sequence[Dict[str, Any]], rate: float, delay: str) -> str:
    head = (
        f"| controller | weights | spectral radius at {rate:g} Hz ({delay}) | DLCC known [kg] | "
        "DLCC unknown [kg] | DLCC unknown, held-out seeds [kg] | binding (unknown) | "
        "worst error carrying the unknown DLCC [mm] | gain update median [us] |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        radius = _fmt(r["spectral_radius"], 6) + ("" if r["stable"] else " (unstable)")
        lines.append(
            f"| {r['controller']} | {r['weights']} | {radius} | {_fmt(r['dlcc_known_kg'])} | "
            f"{_fmt(r['dlcc_unknown_kg'])} | {_fmt(r['dlcc_held_out_kg'])} | "
            f"{r['binding_unknown']} | {_fmt(r['worst_error_mm'], 3)} | "
            f"{_fmt(r['gain_update_us'], 3)} |"
        )
    return head + "\n".join(lines) + "\n"


def _figure(rows: Sequence[Dict[str, Any]], history: Sequence[Tuple[int, float]]) -> Any:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    labels = [r["controller"].replace(" (", "\n(") for r in rows]
    x = np.arange(len(rows))
    ax1.bar(x - 0.2, [r["dlcc_known_kg"] for r in rows], 0.4, label="payload known")
    ax1.bar(x + 0.2, [r["dlcc_unknown_kg"] for r in rows], 0.4, label="payload unknown")
    for i, r in enumerate(rows):
        if not r["stable"]:
            ax1.text(
                i, 0.05, f"unstable\nradius {r['spectral_radius']:.3g}", ha="center", fontsize=8
            )
    ax1.set_xticks(x, labels, fontsize=7)
    ax1.set_ylabel("DLCC [kg] (full path, sampled)")
    ax1.legend(fontsize=8)
    ev = [h[0] for h in history]
    best = [h[1] for h in history]
    ax2.plot(ev, best, marker="o")
    ax2.set_xlabel("evaluations")
    ax2.set_ylabel("best admissible DLCC, tuning path [kg]")
    ax2.set_title("CMA-ES convergence", fontsize=9)
    return fig


def _save_png(fig: Any, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    write_atomic(path, buf.getvalue())


def _candidate_dict(problem: Any, parameters: Any, e: Any) -> Dict[str, Any]:
    return {
        "parameters": {
            p.name: 10.0 ** float(v) for p, v in zip(problem.parameters, parameters, strict=True)
        },
        "dlcc_tuning_kg": e.capacity_kg,
        "admissible": e.admissible,
        "spectral_radius": e.spectral_radius,
        "binding": e.binding,
        "error": e.error,
    }


def _keep_interrupted(out: Path, stop: Any) -> None:
    """Ctrl-C during the tuning: every candidate rated so far and the best admissible one,
    written atomically to ``interrupted.json`` in the output directory (the same record as
    ``cablerobot optimize middle``'s); what was kept goes on the exception (``kept``, the
    message of the command line's "interrupted" line)."""
    problem = stop.problem
    best = stop.best if stop.best is not None and stop.best[1].admissible else None
    record = {
        "interrupted": True,
        "command": "optimize controller",
        "names": [p.name for p in problem.parameters],
        "best_admissible": None if best is None else _candidate_dict(problem, *best),
        "history": [list(h) for h in stop.history],
        "candidates": [_candidate_dict(problem, p, e) for p, e in stop.candidates],
    }
    target = out / "interrupted.json"
    try:
        write_atomic(target, json.dumps(jsonable(record), indent=1, allow_nan=False) + "\n")
    except OSError as error:
        stop.kept = f"nothing kept: {error}"
        return
    what = (
        "no admissible candidate yet"
        if best is None
        else f"the best admissible candidate so far, {best[1].capacity_kg:.3f} kg,"
    )
    stop.kept = f"kept in {target}: {what} and {len(stop.candidates)} rated candidates"


def run_controller(args: argparse.Namespace) -> int:
    """Run ``cablerobot optimize controller``; returns the exit code (1: no admissible
    candidate, a finding)."""
    out = Path(args.out)
    check_output_directory(out, "cablerobot optimize controller --out")
    robot = load_robot(args.robot)
    rep = _Reporter(args.quiet, "optimize controller")
    quick = bool(args.quick)
    law = args.law
    raw = args.param or default_parameters(robot, law)
    parameters = tuple(TuningParameter(n, lo, hi) for n, lo, hi in raw)
    duration = 0.3 if quick else (None if args.duration == 0 else float(args.duration))

    def scenario(seed: int) -> Dict[str, Any]:
        if args.noise_position == 0 and args.noise_velocity == 0:
            return {}
        return {
            "measurement_noise_position": float(args.noise_position),
            "measurement_noise_velocity": float(args.noise_velocity),
            "noise_seed": seed,
        }

    design = tuple(scenario(s) for s in range(1, args.design_seeds + 1))
    held_out = [scenario(1000 + s) for s in range(1, args.held_out + 1)]
    problem = TuningProblem.from_robot(
        robot,
        paper_path(),
        controller=_law_controller(args.controller, law),
        parameters=parameters,
        control_rate=float(args.rate),
        computation_delay=not args.no_computation_delay,
        measurement_delay=float(args.measurement_delay),
        gain_rate=float(args.gain_rate),
        duration=duration,
        tolerance=float(args.tolerance),
        design=design,
    )
    t0 = time.perf_counter()
    try:
        result = tune_controller(
            problem,
            method=args.method,
            seed=args.seed,
            max_evaluations=16 if quick else args.max_evaluations,
            popsize=args.popsize,
            workers=args.workers,
            grid=args.grid,
            progress=rep,
        )
    except TuneInterrupted as stop:
        _keep_interrupted(out, stop)
        raise
    tune_time = time.perf_counter() - t0
    best = result.best_evaluation
    admissible = [e for _, e in result.candidates if e.admissible]
    rep.note(
        f"{result.evaluations} evaluations in {tune_time:.0f} s, {len(admissible)} admissible; "
        f"best {best.capacity_kg:.4g} kg (admissible: {best.admissible})"
    )
    summary: Dict[str, Any] = {
        "robot": robot.name,
        "law": f"{args.controller} + {law}",
        "control_rate_hz": problem.control_rate,
        "computation_delay": problem.computation_delay,
        "gain_rate_hz": problem.gain_rate,
        "tuning_duration_s": duration,
        "design": list(design),
        "held_out": held_out,
        "method": result.method,
        "seed": args.seed,
        "evaluations": result.evaluations,
        "admissible_evaluations": len(admissible),
        "tuning_wall_time_s": tune_time,
        "history": [list(h) for h in result.history],
        "best": {
            "parameters": result.values(),
            "dlcc_tuning_kg": best.capacity_kg,
            "spectral_radius": best.spectral_radius,
            "admissible": best.admissible,
            "binding": best.binding,
        },
        "start": {
            "parameters": result.values(result.start),
            "dlcc_tuning_kg": result.start_evaluation.capacity_kg,
            "admissible": result.start_evaluation.admissible,
            "error": result.start_evaluation.error,
        },
    }
    if not best.admissible:
        message = (
            f"optimize controller: no admissible candidate in {result.evaluations} evaluations "
            f"(the best: {best.error}); no report written"
        )
        print(json.dumps({"admissible": False, "finding": message}) if args.json else message)
        return 1
    # The tuning is kept before the (longer) verification starts.
    write_atomic(out / "tuning.json", json.dumps(jsonable(summary), indent=2, allow_nan=False))
    weights = ", ".join(f"{k} {v:.4g}" for k, v in result.values().items())
    rep.note(
        f"tuned weights: {weights} (kept in {out / 'tuning.json'})"
        + ("" if args.no_verify else "; verifying")
    )
    rows: List[Dict[str, Any]] = []
    if not args.no_verify:
        controllers = {
            "tuned": result.best_controller,
            **reference_controllers(args.controller, law),
        }
        t1 = time.perf_counter()
        checks = _verify(problem, controllers, held_out, args.workers, full_path=not quick)
        summary["verification_wall_time_s"] = time.perf_counter() - t1
        rows = [_row(problem, c) for c in checks]
        summary["verification"] = rows
        delay = "one sample of computation delay" if problem.computation_delay else "no delay"
        table = _table(rows, problem.control_rate, delay)
        text = (
            f"Generated by `cablerobot optimize controller --robot {args.robot} --law {law}"
            f"{' --quick' if quick else ''} --seed {args.seed}` ({result.evaluations} evaluations "
            f"in {tune_time:.0f} s of tuning on the path's first "
            f"{_fmt(duration or float('nan'), 3)} s, verification {summary['verification_wall_time_s']:.0f} s, "
            f"{args.workers} workers). Sampled at {problem.control_rate:g} Hz, {delay}, gain "
            f"updates at {_fmt(problem.gain_rate or float('nan'))} Hz; the payload unknown "
            "(the controller assumes 0 kg); measurement noise "
            f"{args.noise_position:g} m / {args.noise_velocity:g} m/s, tuning seeds "
            f"1..{args.design_seeds}, held-out seeds "
            f"{', '.join(str(h.get('noise_seed', '-')) for h in held_out)}. Verification on the "
            f"{'tuning path' if quick else 'full path'}.\n\n" + table + "\n![tuning](tuning.png)\n"
        )
        write_atomic(out / "tuning.md", text)
        _save_png(_figure(rows, result.history), out / "tuning.png")
    write_atomic(out / "tuning.json", json.dumps(jsonable(summary), indent=2, allow_nan=False))
    if args.json:
        print(json.dumps(jsonable(summary), indent=2, allow_nan=False))
    elif rows:
        print(_table(rows, problem.control_rate, "delay" if problem.computation_delay else ""))
    return 0
