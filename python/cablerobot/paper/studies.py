"""The paper's studies (docs/studies.md, paper sections 6-7, Figs. 7-14).

Each study is a function returning a :class:`~cablerobot.paper.jobs.StudyResult` (its numbers, the rows it adds to
the results table, its figures). The closed-loop runs and DLCC searches a study needs are
:class:`~cablerobot.paper.jobs.SimJob` / :class:`~cablerobot.paper.jobs.DLCCJob` objects: small, picklable descriptions (robot by name,
path by its parameters) whose ``run()`` is a pure function, so that :func:`run_paper` can fan
them out (threads here, since each run releases the GIL in C++; a Dask client's ``submit``
would do the same across machines).

Studies (keys of :data:`STUDIES`)::

    fig07    tracking of open loop, LQR and SDRE under 50 % load uncertainty (single, dual)
    fig08    motor torques at 3.4 kg, dual vs single stage
    fig09    fixed vs varying psi_C: DOFs, cable lengths, torques (dual stage)
    fig10_11 DLCC single vs dual stage, B fixed 0.20 m below A: saturation and x/y errors
    fig12    closed vs open loop when the whole DLCC is unknown to the controller
    fig13_14 DLCC with B moving on a circle with C: torque-saturated payload, then the DLCC
    controllers  the controller comparison of issue 13 (cablerobot.paper.controller_comparison; not
                 in the default set DEFAULT_STUDIES)

The choices the paper leaves open are fields of :class:`~cablerobot.paper.jobs.PaperSettings` and are documented in
docs/studies.md.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import (
    TYPE_CHECKING,
    Any,
    Callable,
    Dict,
    List,
    Mapping,
    Optional,
    Sequence,
    Tuple,
    Union,
)

import numpy as np
import numpy.typing as npt

from cablerobot import sag
from cablerobot._outputs import atomic_output, atomic_text, jsonable
from cablerobot.dlcc import (
    ConstraintSet,
    DLCCResult,
    relaxed_result,
)
from cablerobot.model import load_robot
from cablerobot.paper import controller_comparison as controller_study
from cablerobot.paper import figures
from cablerobot.paper.jobs import (
    DLCCJob,
    OnDone,
    PaperSettings,
    PathSpec,
    SimJob,
    StudyResult,
    TableRow,
    _Job,
)

if TYPE_CHECKING:  # the C++ core is imported when a study runs
    from cablerobot.model import Robot
    from cablerobot.simulation import SimulationResult
    from cablerobot.trajectories import Trajectory


__all__ = [
    "STUDIES",
    "DEFAULT_STUDIES",
    "PaperReport",
    "study_fig07",
    "study_fig08",
    "study_fig09",
    "study_fig10_11",
    "study_fig12",
    "study_fig13_14",
    "study_controllers",
    "middle_path_scan",
    "run_paper",
]

#: The keys of the studies of :func:`run_paper`, in the order they run.
STUDIES: Tuple[str, ...] = (
    "fig07",
    "fig08",
    "fig09",
    "fig10_11",
    "fig12",
    "fig13_14",
    "controllers",
)
#: The studies :func:`run_paper` runs unless told otherwise: the paper's figures. The controller
#: comparison (``"controllers"``, docs/controller-comparison.md; about 100 runs) is asked for
#: by name.
#: The studies `cablerobot paper` runs by default (the paper's figures).
DEFAULT_STUDIES: Tuple[str, ...] = STUDIES[:-1]

_CONTROLLER_LABELS = {
    "open_loop": "open loop",
    "lqr": "LQR",
    "sdre": "SDRE",
    "computed_torque": "computed torque",
}
_ROBOT_LABELS = {"single_stage": "single stage", "dual_stage": "dual stage"}


# --------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------
def _robot(name: str) -> Robot:
    return load_robot(name)


def _ee_offset(robot: Robot) -> int:
    return 6 * int(robot.end_effector)


def _fmt(x: Optional[float], digits: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:.{digits}g}"


def _run_jobs(
    jobs: Mapping[str, _Job], executor: Optional[Executor] = None, on_done: Optional[OnDone] = None
) -> Dict[str, Any]:
    """Run ``{key: job}``; with an executor (``submit``) concurrently, else in order."""
    out: Dict[str, Any] = {}
    if executor is None:
        for key, job in jobs.items():
            out[key] = job.run()
            if on_done:
                on_done(key)
        return out
    futures = {key: executor.submit(job.run) for key, job in jobs.items()}
    for key, fut in futures.items():
        out[key] = fut.result()
        if on_done:
            on_done(key)
    return out


def _run_dependent(
    first: Mapping[str, _Job],
    more: Callable[[Dict[str, Any]], Dict[str, _Job]],
    jobs: int,
    on_done: Optional[OnDone] = None,
) -> Dict[str, Any]:
    """Run ``first``, and whatever ``more(out)`` adds once its inputs are in ``out``, on
    ``jobs`` threads; a follow-up starts as soon as the job it needs has finished."""
    out: Dict[str, Any] = {}
    if jobs <= 1:
        queue = dict(first)
        while queue:
            key, job = next(iter(queue.items()))
            del queue[key]
            out[key] = job.run()
            if on_done:
                on_done(key)
            queue.update(more(out))
        return out
    pool = ThreadPoolExecutor(max_workers=jobs)
    futures: Dict[Future[Any], str] = {}
    try:
        futures = {pool.submit(job.run): key for key, job in first.items()}
        while futures:
            finished, _ = wait(list(futures), return_when=FIRST_COMPLETED)
            for fut in finished:
                key = futures.pop(fut)
                out[key] = fut.result()
                if on_done:
                    on_done(key)
            for key, job in more(out).items():
                futures[pool.submit(job.run)] = key
    except KeyboardInterrupt:
        # Ctrl-C: queued jobs are cancelled, the finished ones kept; the running ones cannot
        # be stopped from here (a C++ run checks signals only in the main thread), so the
        # pool is not waited for.
        pool.shutdown(wait=False, cancel_futures=True)
        raise PaperInterrupted(dict(out), sorted(futures.values())) from None
    pool.shutdown(wait=True)
    return out


class PaperInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`run_paper`: ``finished`` holds the results of the jobs that had
    finished (by job key), ``unfinished`` the keys of those running or queued; ``saved`` the
    file they were written to (``interrupted.json`` in the output directory), if any."""

    def __init__(self, finished: Dict[str, Any], unfinished: List[str]) -> None:
        super().__init__(f"{len(finished)} jobs finished, {len(unfinished)} not")
        self.finished = finished
        self.unfinished = unfinished
        self.saved: Optional[str] = None


def _controller_label(name: str) -> str:
    return _CONTROLLER_LABELS.get(name, name)


# --------------------------------------------------------------------------------------
# Fig. 7: tracking under 50 % load uncertainty
# --------------------------------------------------------------------------------------
def _fig07_jobs(s: PaperSettings) -> Dict[str, SimJob]:
    m_hat = (1.0 - s.load_uncertainty) * s.validation_load
    return {
        f"fig07/{r}/{c}": SimJob(r, s.fixed_path(), c, s.validation_load, m_hat, s.simulation)
        for r in ("single_stage", "dual_stage")
        for c in ("open_loop", "lqr", "sdre")
    }


def _fig07_assemble(s: PaperSettings, out: Mapping[str, Any]) -> StudyResult:
    m_hat = (1.0 - s.load_uncertainty) * s.validation_load
    runs: Dict[str, Dict[str, SimulationResult]] = {}
    offsets: Dict[str, int] = {}
    data: Dict[str, float] = {}
    rows: List[TableRow] = []
    e_w = math.nan  # set by the loop (over both robots)
    for r in ("single_stage", "dual_stage"):
        robot = _robot(r)
        e_w = robot.limits["max_tracking_error"]
        label = _ROBOT_LABELS[r]
        offsets[label] = _ee_offset(robot)
        runs[label] = {}
        for c in ("open_loop", "lqr", "sdre"):
            res = out[f"fig07/{r}/{c}"]
            runs[label][_controller_label(c)] = res
            worst = float(np.max(res.position_error))
            data[f"{r}/{c}/max_error_m"] = worst
        rows.append(
            TableRow(
                "Fig. 7",
                f"{label}: max position error, open loop / LQR / SDRE",
                "qualitative: SDRE clearly better than LQR; open loop drifts",
                " / ".join(
                    _fmt(data[f"{r}/{c}/max_error_m"] * 1e3) for c in ("open_loop", "lqr", "sdre")
                ),
                "mm",
                f"load {s.validation_load:g} kg, controller assumes {m_hat:g} kg "
                f"({s.load_uncertainty:.0%} uncertainty); the paper gives no numbers. On a 5 cm "
                "circle the state stays near the home pose, so the SDRE gain stays close to the "
                "LQR's home-pose gain and both leave the same steady sag from the unknown weight",
                data[f"{r}/sdre/max_error_m"],
            )
        )
    fig = figures.plot_tracking(
        runs,
        offsets,
        e_w,
        title=f"Fig. 7: tracking with {s.load_uncertainty:.0%} load "
        f"uncertainty (load {s.validation_load:g} kg, model "
        f"{m_hat:g} kg)",
    )
    return StudyResult(
        "fig07", "Tracking under load uncertainty", data, rows, {"fig07_tracking": fig}
    )


def study_fig07(
    settings: PaperSettings = PaperSettings(), executor: Optional[Executor] = None
) -> StudyResult:
    """Fig. 7: open loop vs LQR vs SDRE under load uncertainty, single and dual stage."""
    return _run_study("fig07", settings, executor)


# --------------------------------------------------------------------------------------
# Fig. 8: torques at 3.4 kg
# --------------------------------------------------------------------------------------
def _fig08_jobs(s: PaperSettings) -> Dict[str, SimJob]:
    return {
        f"fig08/{r}": SimJob(r, s.fixed_path(), "sdre", s.torque_payload, None, s.simulation)
        for r in ("single_stage", "dual_stage")
    }


def _fig08_assemble(s: PaperSettings, out: Mapping[str, Any]) -> StudyResult:
    runs, names, data = {}, {}, {}
    for r in ("dual_stage", "single_stage"):
        robot = _robot(r)
        res = out[f"fig08/{r}"]
        label = f"{_ROBOT_LABELS[r]}, {s.torque_payload:g} kg, SDRE"
        runs[label] = res
        names[label] = list(robot.cable_names)
        data[f"{r}/max_abs_torque_Nm"] = float(np.abs(res.torques).max())
        data[f"{r}/min_torque_margin_Nm"] = float(np.min(res.torque_margin))
    rows = [
        TableRow(
            "Fig. 8",
            f"peak |torque| at {s.torque_payload:g} kg, single / dual stage",
            "qualitative: similar trends",
            f"{_fmt(data['single_stage/max_abs_torque_Nm'])} / {_fmt(data['dual_stage/max_abs_torque_Nm'])}",
            "N m",
            "both with SDRE (the paper used LQR for the single stage). 3.4 kg is above this "
            "geometry's dual-stage DLCC with B fixed (Figs. 10-11): its q cables exceed the stall "
            "torque, the single stage's v cables do not",
            data["dual_stage/max_abs_torque_Nm"],
        )
    ]
    fig = figures.plot_torques(
        runs, title=f"Fig. 8: motor torques at {s.torque_payload:g} kg", cable_names=names
    )
    return StudyResult(
        "fig08", "Motor torques, dual vs single stage", data, rows, {"fig08_torques": fig}
    )


def study_fig08(
    settings: PaperSettings = PaperSettings(), executor: Optional[Executor] = None
) -> StudyResult:
    """Fig. 8: motor torques of the dual and single stage robots at 3.4 kg."""
    return _run_study("fig08", settings, executor)


# --------------------------------------------------------------------------------------
# Fig. 9: fixed vs varying psi_C
# --------------------------------------------------------------------------------------
def _fig09_jobs(s: PaperSettings) -> Dict[str, SimJob]:
    return {
        f"fig09/{k}": SimJob(
            "dual_stage", s.fixed_path(rotation=rot), "sdre", s.rotation_payload, None, s.simulation
        )
        for k, rot in (("fixed", False), ("varying", True))
    }


def _cable_lengths(
    robot: Robot, X: npt.NDArray[np.float64], stride: int = 1
) -> npt.NDArray[np.float64]:
    return np.array([robot.cable_lengths(x) for x in X[::stride]])


def _ee_cables(robot: Robot) -> List[int]:
    """Cables that act on the end-effector (non-zero Jacobian columns of its coordinates)."""
    L = np.asarray(robot.cable_jacobian(robot.home))
    off = _ee_offset(robot)
    return [i for i in range(L.shape[0]) if np.any(np.abs(L[i, off : off + 6]) > 1e-12)]


def _fig09_assemble(s: PaperSettings, out: Mapping[str, Any]) -> StudyResult:
    robot = _robot("dual_stage")
    fixed, varying = out["fig09/fixed"], out["fig09/varying"]
    lf = _cable_lengths(robot, np.asarray(fixed.X))
    lv = _cable_lengths(robot, np.asarray(varying.X))
    ee = _ee_cables(robot)
    data = {
        "fixed/max_abs_torque_Nm": float(np.abs(fixed.torques).max()),
        "varying/max_abs_torque_Nm": float(np.abs(varying.torques).max()),
        "fixed/length_range_m": float((lf[:, ee].max(0) - lf[:, ee].min(0)).max()),
        "varying/length_range_m": float((lv[:, ee].max(0) - lv[:, ee].min(0)).max()),
        "varying/max_abs_psi_rad": float(
            np.abs(np.asarray(varying.X)[:, _ee_offset(robot) + 3]).max()
        ),
    }
    change_tau = data["varying/max_abs_torque_Nm"] / data["fixed/max_abs_torque_Nm"] - 1
    change_len = data["varying/length_range_m"] / data["fixed/length_range_m"] - 1
    rows = [
        TableRow(
            "Fig. 9",
            "peak |torque|, fixed / varying psi_C",
            "qualitative: a little larger amplitude with varying psi_C",
            f"{_fmt(data['fixed/max_abs_torque_Nm'])} / {_fmt(data['varying/max_abs_torque_Nm'])} "
            f"({change_tau:+.1%})",
            "N m",
            f"dual stage, SDRE, payload {s.rotation_payload:g} kg",
            data["varying/max_abs_torque_Nm"],
        ),
        TableRow(
            "Fig. 9",
            "largest length change of an end-effector cable, fixed / varying psi_C",
            "qualitative: a little larger amplitude",
            f"{_fmt(data['fixed/length_range_m'] * 1e3)} / {_fmt(data['varying/length_range_m'] * 1e3)} "
            f"({change_len:+.1%})",
            "mm",
            "cables routed over the end-effector",
            data["varying/length_range_m"],
        ),
    ]
    fig = figures.plot_rotation_effect(
        fixed,
        varying,
        lf,
        lv,
        _ee_offset(robot),
        ee,
        list(robot.cable_names),
        title=f"Fig. 9: fixed vs varying psi_C (dual stage, SDRE, {s.rotation_payload:g} kg)",
    )
    return StudyResult(
        "fig09", "Fixed vs varying end-effector angle", data, rows, {"fig09_rotation": fig}
    )


def study_fig09(
    settings: PaperSettings = PaperSettings(), executor: Optional[Executor] = None
) -> StudyResult:
    """Fig. 9: DOFs, cable lengths and torques with fixed and with varying psi_C."""
    return _run_study("fig09", settings, executor)


# --------------------------------------------------------------------------------------
# Figs. 10-11: DLCC single vs dual stage, B fixed
# --------------------------------------------------------------------------------------
def _fig10_jobs(s: PaperSettings) -> Dict[str, DLCCJob]:
    return {
        f"dlcc/{r}/fixed": DLCCJob(r, s.fixed_path(), "sdre", s.dlcc_settings())
        for r in ("single_stage", "dual_stage")
    }


def _binding_text(res: DLCCResult) -> str:
    if res.binding is None:
        return res.status
    b = res.binding
    return f"{b.constraint} ({b.where()}, t = {b.time:.2f} s)"


def _fig10_assemble(s: PaperSettings, out: Mapping[str, Any]) -> StudyResult:
    single, dual = out["dlcc/single_stage/fixed"], out["dlcc/dual_stage/fixed"]
    robots = {r: _robot(r) for r in ("single_stage", "dual_stage")}
    data = {
        "single_stage/dlcc_kg": single.payload_kg,
        "dual_stage/dlcc_kg": dual.payload_kg,
        "single_stage/search": single.to_dict(),
        "dual_stage/search": dual.to_dict(),
    }
    ratio = dual.payload_kg / single.payload_kg if single.payload_kg > 0 else math.nan
    data["ratio"] = ratio
    geometry_note = (
        "the paper's anchor angles and routing are not given; the geometry of docs/model.md is used"
    )
    rows = [
        TableRow(
            "Figs. 10-11",
            "DLCC single stage (SDRE, knows the payload)",
            "4.5",
            _fmt(single.payload_kg, 4),
            "kg",
            f"binding: {_binding_text(single)}; {geometry_note}",
            single.payload_kg,
        ),
        TableRow(
            "Figs. 10-11",
            f"DLCC dual stage, B fixed at z = {s.middle_height:.2f} m",
            "10.5",
            _fmt(dual.payload_kg, 4),
            "kg",
            f"binding: {_binding_text(dual)}; cables 7-12 run over a pulley on C and end "
            "on B (docs/model.md), so B's six q cables carry B, C and the payload, and "
            f"with B {abs(s.middle_height):.2f} m below A they are about 17 deg from "
            "horizontal (tension 3.4 x their share of the load); a static estimate along "
            "the path gives the same. The paper's text puts the pulleys on B and gives no "
            "anchor angles",
            dual.payload_kg,
        ),
        TableRow(
            "Figs. 10-11",
            "DLCC ratio dual / single",
            "2.33 (10.5/4.5, 'more than double') vs 1.167 ('16.7 % higher', conclusion)",
            _fmt(ratio),
            "-",
            "the paper contradicts itself; 10.5/4.5 = 2.33, 16.7 % would mean 9.0 kg",
            ratio,
        ),
        TableRow(
            "Figs. 10-11",
            "C_a / C_p of the final runs, single / dual",
            "C_a saturated (1), C_p within +-1 mm",
            f"{_fmt(single.load_factor)} / {_fmt(single.accuracy_factor)}, "
            f"{_fmt(dual.load_factor)} / {_fmt(dual.accuracy_factor)}",
            "-",
            "C_a of Eq. 27 with the torque-speed envelope; C_p = e_w / max error (Eq. 28)",
            dual.load_factor,
        ),
    ]
    runs_sat, runs_err, offsets, names, binding = {}, {}, {}, {}, {}
    for r, res in (("single_stage", single), ("dual_stage", dual)):
        if res.feasible_run is None:
            continue
        label = f"{_ROBOT_LABELS[r]}, DLCC {res.payload_kg:.2f} kg"
        if res.binding is not None and res.binding.constraint == "torque":
            binding[label] = res.binding.index[0]
        runs_sat[label] = res.feasible_run
        runs_err[label] = res.feasible_run
        offsets[label] = _ee_offset(robots[r])
        names[label] = list(robots[r].cable_names)
    e_w = robots["dual_stage"].limits["max_tracking_error"]
    figs = {
        "fig10_torque_saturation": figures.plot_torque_saturation(
            runs_sat,
            title="Fig. 10: torque saturation at the DLCC (B fixed 0.20 m below A)",
            cable_names=names,
            binding=binding,
        ),
        "fig11_errors": figures.plot_xy_errors(
            runs_err, offsets, e_w, title="Fig. 11: end-effector errors at the DLCC"
        ),
    }
    return StudyResult("fig10_11", "DLCC single vs dual stage, B fixed", data, rows, figs)


def study_fig10_11(
    settings: PaperSettings = PaperSettings(), executor: Optional[Executor] = None
) -> StudyResult:
    """Figs. 10-11: DLCC of the single and dual stage robots with B fixed."""
    return _run_study("fig10_11", settings, executor)


# --------------------------------------------------------------------------------------
# Fig. 12: the whole DLCC unknown to the controller
# --------------------------------------------------------------------------------------
def _fig12_jobs_first(s: PaperSettings) -> Dict[str, Any]:
    jobs = dict(_fig10_jobs(s))
    jobs.pop("dlcc/single_stage/fixed")
    # The open loop has no restoring force: a payload it does not know makes the end-effector
    # sink at a terminal speed set by the motors' damping, so its capacity is grams; search it
    # with a tolerance to match.
    jobs["dlcc/dual_stage/open_loop_unknown"] = DLCCJob(
        "dual_stage",
        s.fixed_path(),
        "open_loop",
        dataclasses.replace(
            s.dlcc_settings(
                constraints=ConstraintSet.only("accuracy"), model_payload=0.0, probe_payload=0.01
            ),
            tolerance=s.tolerance / 100,
        ),
    )
    jobs["dlcc/dual_stage/sdre_unknown"] = DLCCJob(
        "dual_stage", s.fixed_path(), "sdre", s.dlcc_settings(model_payload=0.0, probe_payload=0.2)
    )
    return jobs


def _fig12_jobs_second(s: PaperSettings, out: Mapping[str, Any]) -> Dict[str, SimJob]:
    m = out["dlcc/dual_stage/fixed"].payload_kg
    return {
        f"fig12/{c}": SimJob("dual_stage", s.fixed_path(), c, m, 0.0, s.simulation)
        for c in ("sdre", "open_loop")
    }


def _fig12_assemble(s: PaperSettings, out: Mapping[str, Any]) -> StudyResult:
    robot = _robot("dual_stage")
    off = _ee_offset(robot)
    e_w = robot.limits["max_tracking_error"]
    m = out["dlcc/dual_stage/fixed"].payload_kg
    sdre, ol = out["fig12/sdre"], out["fig12/open_loop"]
    ol_cap = out["dlcc/dual_stage/open_loop_unknown"]
    sdre_cap = out["dlcc/dual_stage/sdre_unknown"]
    data = {
        "unknown_payload_kg": m,
        "sdre/max_error_m": float(np.max(sdre.position_error)),
        "open_loop/max_error_m": float(np.max(ol.position_error)),
        "open_loop/accuracy_capacity_kg": ol_cap.payload_kg,
        "sdre/unknown_payload_dlcc_kg": sdre_cap.payload_kg,
        "open_loop/search": ol_cap.to_dict(),
        "sdre/search": sdre_cap.to_dict(),
    }
    rows = [
        TableRow(
            "Fig. 12",
            "unknown payload at which the open loop leaves the +-1 mm band",
            "0.3",
            _fmt(ol_cap.payload_kg, 3),
            "kg",
            "accuracy-only DLCC of the open loop, controller assuming 0 kg: without "
            "feedback a weight it does not know makes C sink at the terminal speed the "
            "motor damping allows, 1 mm within 20 s already at a few grams",
            ol_cap.payload_kg,
        ),
        TableRow(
            "Fig. 12",
            "DLCC of the SDRE with the payload unknown (controller assumes 0 kg)",
            "the whole DLCC (10.5) stays within +-1 mm",
            _fmt(sdre_cap.payload_kg, 3),
            "kg",
            f"binding: {_binding_text(sdre_cap)}; the SDRE (Q = 100 I, R = 0.1 I) has no "
            "integral action, so its finite stiffness lets C sag in proportion to the "
            "weight it does not know (close to the 0.3 kg the paper gives for the open "
            "loop)",
            sdre_cap.payload_kg,
        ),
        TableRow(
            "Fig. 12",
            f"SDRE max error with the whole DLCC ({m:.2f} kg) unknown",
            "within +-1 mm",
            _fmt(data["sdre/max_error_m"] * 1e3),
            "mm",
            "controller assumes 0 kg",
            data["sdre/max_error_m"],
        ),
        TableRow(
            "Fig. 12",
            f"open-loop max error with the whole DLCC ({m:.2f} kg) unknown",
            "outside +-1 mm",
            _fmt(data["open_loop/max_error_m"] * 1e3),
            "mm",
            "controller assumes 0 kg",
            data["open_loop/max_error_m"],
        ),
    ]
    runs = {f"SDRE, {m:.2f} kg unknown (the DLCC)": sdre, f"open loop, {m:.2f} kg unknown": ol}
    if sdre_cap.feasible_run is not None and sdre_cap.payload_kg > 0:
        runs[f"SDRE, {sdre_cap.payload_kg:.3f} kg unknown (its capacity)"] = sdre_cap.feasible_run
    if ol_cap.feasible_run is not None and ol_cap.payload_kg > 0:
        runs[f"open loop, {ol_cap.payload_kg * 1e3:.1f} g unknown (its capacity)"] = (
            ol_cap.feasible_run
        )
    figs = {
        "fig12_unknown_payload": figures.plot_xy_errors(
            runs,
            {k: off for k in runs},
            e_w,
            symlog=True,
            title="Fig. 12: payload unknown to the controller (dual stage, B fixed 0.20 m below A)",
        )
    }
    return StudyResult("fig12", "Closed vs open loop, payload unknown", data, rows, figs)


def study_fig12(
    settings: PaperSettings = PaperSettings(),
    executor: Optional[Executor] = None,
    dual_dlcc: Optional[DLCCResult] = None,
) -> StudyResult:
    """Fig. 12: closed vs open loop when the whole DLCC (dual stage, B fixed) is unknown.

    ``dual_dlcc`` reuses a finished search of Figs. 10-11.
    """
    jobs = _fig12_jobs_first(settings)
    pre = {}
    if dual_dlcc is not None:
        jobs.pop("dlcc/dual_stage/fixed")
        pre["dlcc/dual_stage/fixed"] = dual_dlcc
    out = dict(pre, **_run_jobs(jobs, executor))
    out.update(_run_jobs(_fig12_jobs_second(settings, out), executor))
    return _fig12_assemble(settings, out)


# --------------------------------------------------------------------------------------
# Figs. 13-14: B moving with C
# --------------------------------------------------------------------------------------
def _sample_path(
    trajectory: Trajectory, robot: Robot, times: npt.ArrayLike
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """X_d, X_d' at the given times (arrays (N, n))."""
    X, Xd, _ = trajectory.evaluate(np.asarray(times, dtype=float), robot)
    return np.atleast_2d(X), np.atleast_2d(Xd)


def static_capacity_at(
    robot: Robot, X: npt.ArrayLike, Xd: npt.ArrayLike, t_min: float
) -> Tuple[float, str]:
    """Quasi-static load capacity at one state [kg], and which limit sets it.

    The static tensions are affine in the payload, ``T(m) = T0 + m T1``
    (``robot.static_tensions``); the motor torque to hold them is ``r T`` and must stay within
    the torque-speed envelope at the state's motor speeds (``robot.torque_limits``, the model's
    one definition; at rest the stall torque), and tensions must stay above ``t_min``. Returns
    ``(capacity, limit)``: the largest payload meeting both (0 if none, ``inf`` if no limit
    tightens with the payload; nan if a tension is not above ``t_min`` without payload) and a
    label of the limit reached first.
    """
    if sag.has_cable_weight(robot):  # catenaries are not affine in the payload (docs/sag.md)
        return sag.static_capacity_at(robot, X, Xd, t_min)
    T0 = np.asarray(robot.static_tensions(X, payload=0.0), dtype=float)
    T1 = np.asarray(robot.static_tensions(X, payload=1.0), dtype=float) - T0
    if np.any(T0 <= t_min):
        return math.nan, "tension below T_min without payload"
    radius = np.array([mo["drum_radius"] for mo in robot.motors])
    envelope = np.asarray(robot.torque_limits(robot.motor_speeds(X, Xd)), dtype=float)
    best, what = math.inf, "none"
    for i, name in enumerate(robot.cable_names):
        if T1[i] > 0:
            m = (envelope[i] / radius[i] - T0[i]) / T1[i]
            label = f"torque envelope of motor {i} ({name})"
        elif T1[i] < 0:
            m = (T0[i] - t_min) / -T1[i]
            label = f"tension of cable {i} ({name}) at T_min"
        else:
            continue
        if m < best:
            best, what = m, label
    return max(best, 0.0), what


def static_capacity(robot: Robot, trajectory: Trajectory, num_samples: int = 201) -> float:
    """Quasi-static load capacity along a path [kg]: the smallest :func:`static_capacity_at`
    over ``num_samples`` samples of the path (0 if none; nan if a tension is not above T_min
    without payload). Dynamics and control are ignored: a cheap guide.
    """
    times = np.linspace(0.0, float(getattr(trajectory, "duration", 20.0)), num_samples)
    X, Xd = _sample_path(trajectory, robot, times)
    t_min = robot.limits["min_tension"]
    cap = math.inf
    for x, xd in zip(X, Xd, strict=True):
        at, _ = static_capacity_at(robot, x, xd, t_min)
        if math.isnan(at):
            return math.nan
        cap = min(cap, at)
    return max(cap, 0.0)


def middle_path_scan(
    settings: PaperSettings = PaperSettings(), num_samples: int = 101
) -> Tuple[npt.NDArray[np.float64], Tuple[float, float]]:
    """Static capacity (:func:`static_capacity`) of the candidate middle paths of Figs. 13-14.

    Returns
    -------
    (capacity, best)
        capacity (len(heights), len(scales)) [kg], best = (middle_scale, z_B) of the largest.
    """
    robot = _robot("dual_stage")
    heights, scales = settings.moving_heights, settings.moving_scales
    cap = np.full((len(heights), len(scales)), np.nan)
    for i, z in enumerate(heights):
        for j, sc in enumerate(scales):
            path = PathSpec(middle="follow", middle_offset=(0.0, 0.0, z), middle_scale=sc).build()
            cap[i, j] = static_capacity(robot, path, num_samples)
    masked = np.where(np.isfinite(cap), cap, -np.inf)
    best_i, best_j = (int(k) for k in np.unravel_index(int(np.argmax(masked)), cap.shape))
    return cap, (scales[best_j], heights[best_i])


def _moving_path(s: PaperSettings, middle: Tuple[float, float]) -> PathSpec:
    return PathSpec(middle="follow", middle_offset=(0.0, 0.0, middle[1]), middle_scale=middle[0])


def _fig13_jobs(s: PaperSettings, middle: Tuple[float, float]) -> Dict[str, DLCCJob]:
    return {
        "dlcc/dual_stage/moving": DLCCJob(
            "dual_stage", _moving_path(s, middle), "sdre", s.dlcc_settings()
        )
    }


_TORQUE_SATURATION = ConstraintSet(accuracy=False)


def _fig13_jobs_second(
    s: PaperSettings, middle: Tuple[float, float], out: Dict[str, Any]
) -> Dict[str, DLCCJob]:
    """The torque-saturated payload (every constraint but accuracy): taken from the DLCC
    search when its top run already breaks one of those constraints (relaxed_result), else a
    search of its own."""
    derived = relaxed_result(
        out["dlcc/dual_stage/moving"], _robot("dual_stage"), _TORQUE_SATURATION
    )
    if derived is not None:
        out["dlcc/dual_stage/moving_torque"] = derived
        return {}
    return {
        "dlcc/dual_stage/moving_torque": DLCCJob(
            "dual_stage",
            _moving_path(s, middle),
            "sdre",
            s.dlcc_settings(constraints=_TORQUE_SATURATION),
        )
    }


def _fig13_assemble(
    s: PaperSettings,
    out: Mapping[str, Any],
    scan: Tuple[npt.NDArray[np.float64], Tuple[float, float]],
) -> StudyResult:
    robot = _robot("dual_stage")
    off = _ee_offset(robot)
    e_w = robot.limits["max_tracking_error"]
    cap, middle = scan
    sat, full = out["dlcc/dual_stage/moving_torque"], out["dlcc/dual_stage/moving"]
    data = {
        "middle_scale": middle[0],
        "middle_height_m": middle[1],
        "static_scan_kg": cap.tolist(),
        "torque_saturated_kg": sat.payload_kg,
        "dlcc_kg": full.payload_kg,
        "torque_search": sat.to_dict(),
        "search": full.to_dict(),
    }
    path_note = (
        f"B: x,y = {middle[0]:g} x C's, z_B = {middle[1]:.2f} m, the best of a static "
        "scan of middle paths (fig13_middle_path_scan.png; the paper does not give B's "
        "path). A lower B makes the q cables steeper; the paper's geometry is unknown"
    )
    rows = [
        TableRow(
            "Fig. 13",
            "payload at torque saturation, B moving with C (no accuracy bound)",
            "12.4",
            _fmt(sat.payload_kg, 4),
            "kg",
            f"binding: {_binding_text(sat)}; {path_note}",
            sat.payload_kg,
        ),
        TableRow(
            "Fig. 14",
            "DLCC, B moving with C (accuracy bound applied)",
            "11.8",
            _fmt(full.payload_kg, 4),
            "kg",
            f"binding: {_binding_text(full)}; "
            + (
                "the SDRE knows the payload and the simulated motors deliver the torque "
                "they are asked for (a violation is reported, not clipped), so the tracking "
                "error stays far inside e_w and the accuracy bound does not lower the "
                "capacity; the paper's 12.4 -> 11.8 kg drop suggests torques clipped at "
                "saturation or an inexact model"
                if abs(full.payload_kg - sat.payload_kg) <= s.tolerance
                else "the accuracy bound lowers the capacity"
            ),
            full.payload_kg,
        ),
    ]
    figs = {}
    figs["fig13_middle_path_scan"] = figures.plot_middle_path_scan(
        s.moving_scales,
        s.moving_heights,
        cap,
        middle,
        title="Figs. 13-14: static capacity of candidate middle paths (B follows C)",
    )
    if sat.feasible_run is not None:
        label = f"dual stage, B moving with C, {sat.payload_kg:.2f} kg"
        figs["fig13_torque_saturation"] = figures.plot_torque_saturation(
            {label: sat.feasible_run},
            title="Fig. 13: torque saturation with B moving on a circle with C",
            cable_names={label: list(robot.cable_names)},
            binding={label: sat.binding.index[0]}
            if sat.binding is not None and sat.binding.constraint == "torque"
            else None,
        )
    if full.feasible_run is not None:
        label = f"dual stage, B moving, DLCC {full.payload_kg:.2f} kg"
        figs["fig14_errors"] = figures.plot_xy_errors(
            {label: full.feasible_run},
            {label: off},
            e_w,
            title="Fig. 14: end-effector errors at the DLCC with B moving",
        )
    return StudyResult("fig13_14", "DLCC with B moving with C", data, rows, figs)


def study_fig13_14(
    settings: PaperSettings = PaperSettings(), executor: Optional[Executor] = None
) -> StudyResult:
    """Figs. 13-14: B moving on a circle synchronous with C."""
    return _run_study("fig13_14", settings, executor)


def study_controllers(
    settings: PaperSettings = PaperSettings(), executor: Optional[Executor] = None
) -> StudyResult:
    """The controller comparison (docs/controller-comparison.md): DLCC with the payload known
    and unknown, and the worst error carrying it unknown, per controller and motor model."""
    return _run_study("controllers", settings, executor)


# --------------------------------------------------------------------------------------
# The whole set
# --------------------------------------------------------------------------------------
@dataclass
class PaperReport:
    """What :func:`run_paper` wrote."""

    out_dir: str
    files: List[str]
    rows: List[TableRow]
    studies: Dict[str, StudyResult]
    wall_time: float


def _markdown_table(rows: Sequence[TableRow]) -> str:
    head = "| study | quantity | paper | computed | unit | note |\n|---|---|---|---|---|---|\n"

    def esc(text: object) -> str:
        return str(text).replace("|", "\\|")

    return head + "".join(
        f"| {esc(r.study)} | {esc(r.quantity)} | {esc(r.paper)} | {esc(r.computed)} | "
        f"{esc(r.unit)} | {esc(r.note)} |\n"
        for r in rows
    )


def _settings_dict(s: PaperSettings) -> Dict[str, Any]:
    d = dataclasses.asdict(s)
    plain: Dict[str, Any] = json.loads(json.dumps(d, default=str))
    return plain


def _to_json(value: Any) -> Any:
    return jsonable(value)


@dataclass(frozen=True)
class _Study:
    """One study of :func:`run_paper`: its context (computed once before any job), its first
    jobs, optional follow-up jobs that start once the named jobs are done, and how its figures
    and rows are assembled from the finished jobs. Every function takes the settings and the
    context explicitly."""

    jobs: Callable[[PaperSettings, Any], Dict[str, Any]]
    assemble: Callable[[PaperSettings, Mapping[str, Any], Any], StudyResult]
    # The keys the follow-ups need: a tuple, or a function of (settings, context) when they
    # depend on the settings.
    follow_up: Optional[
        Tuple[
            Union[Tuple[str, ...], Callable[[PaperSettings, Any], Tuple[str, ...]]],
            Callable[[PaperSettings, Any, Dict[str, Any]], Dict[str, Any]],
        ]
    ] = None
    prepare: Callable[[PaperSettings], Any] = lambda s: None

    def needs(self, settings: PaperSettings, context: Any) -> Tuple[str, ...]:
        """The keys the follow-up jobs wait for."""
        if self.follow_up is None:
            return ()
        keys = self.follow_up[0]
        return keys(settings, context) if callable(keys) else keys


def _controller_study() -> Any:
    return controller_study


def _fig13_context(s: PaperSettings) -> Tuple[npt.NDArray[np.float64], Tuple[float, float]]:
    """The middle-path scan and the middle path used (the scan's best unless set)."""
    capacity, best = middle_path_scan(s)
    return capacity, s.moving_middle or best


#: The studies of :func:`run_paper`, by key (the keys are :data:`STUDIES`).
_REGISTRY: Dict[str, _Study] = {
    "fig07": _Study(lambda s, c: _fig07_jobs(s), lambda s, out, c: _fig07_assemble(s, out)),
    "fig08": _Study(lambda s, c: _fig08_jobs(s), lambda s, out, c: _fig08_assemble(s, out)),
    "fig09": _Study(lambda s, c: _fig09_jobs(s), lambda s, out, c: _fig09_assemble(s, out)),
    "fig10_11": _Study(lambda s, c: _fig10_jobs(s), lambda s, out, c: _fig10_assemble(s, out)),
    "fig12": _Study(
        lambda s, c: _fig12_jobs_first(s),
        lambda s, out, c: _fig12_assemble(s, out),
        follow_up=(("dlcc/dual_stage/fixed",), lambda s, c, out: _fig12_jobs_second(s, out)),
    ),
    "fig13_14": _Study(
        lambda s, c: _fig13_jobs(s, c[1]),
        lambda s, out, c: _fig13_assemble(s, out, c),
        follow_up=(("dlcc/dual_stage/moving",), lambda s, c, out: _fig13_jobs_second(s, c[1], out)),
        prepare=_fig13_context,
    ),
    # The controller comparison (issue 13) lives in its own module, imported when it runs.
    "controllers": _Study(
        lambda s, c: _controller_study().jobs(s, c),
        lambda s, out, c: _controller_study().assemble(s, out, c),
        follow_up=(
            lambda s, c: _controller_study().follow_up_keys(s, c),
            lambda s, c, out: _controller_study().follow_up(s, c, out),
        ),
        prepare=lambda s: _controller_study().prepare(s),
    ),
}
assert tuple(_REGISTRY) == STUDIES


def _run_study(
    key: str, settings: PaperSettings, executor: Optional[Executor] = None
) -> StudyResult:
    """One study of the registry on its own: context, jobs, follow-ups, assembly."""
    study = _REGISTRY[key]
    context = study.prepare(settings)
    out = _run_jobs(study.jobs(settings, context), executor)
    if study.follow_up is not None:
        out.update(_run_jobs(study.follow_up[1](settings, context, out), executor))
    return study.assemble(settings, out, context)


def _save_finished(
    out_dir: Union[str, os.PathLike[str]], interrupted: "PaperInterrupted"
) -> Optional[str]:
    """Writes what finished before Ctrl-C (figures need every job of a study, so the raw
    results are kept instead) to ``interrupted.json``; returns its path, or None."""

    def as_record(value: Any) -> Any:
        # DLCC results as their own dict; simulation runs by their summary (not the samples).
        if hasattr(value, "to_dict"):
            return value.to_dict()
        if hasattr(value, "summary") and hasattr(value, "settings"):
            return {
                "settings": value.settings,
                "summary": value.summary,
                "violation": value.violation,
                "stopped_early": value.stopped_early,
            }
        return value

    def plain(value: Any) -> Any:
        return jsonable(value, convert=as_record, other=repr)

    path = os.path.join(out_dir, "interrupted.json")
    record = {"finished": plain(interrupted.finished), "unfinished": interrupted.unfinished}
    try:
        with atomic_output(path, "run_paper") as f:
            f.write(json.dumps(record, indent=1, allow_nan=False).encode("utf-8"))
    except (OSError, ValueError, TypeError):
        return None
    return path


def run_paper(
    out_dir: Union[str, os.PathLike[str]],
    settings: PaperSettings = PaperSettings(),
    only: Optional[Sequence[str]] = None,
    jobs: int = 1,
    progress: bool = False,
) -> PaperReport:
    """Run the paper's studies and write their figures (PNG) and the results table.

    Parameters
    ----------
    out_dir : path
        Created if needed. Receives ``<figure>.png`` for every figure, ``results.md`` and
        ``results.json`` (each computed number beside the paper's, with a note).
    settings : PaperSettings
        The studies' choices.
    only : sequence of str, optional
        A subset of :data:`STUDIES` (default :data:`DEFAULT_STUDIES`: the paper's figures).
    jobs : int
        Concurrent runs (threads).
    progress : bool
        Show a tqdm progress bar on stderr.
    """
    start = time.perf_counter()
    keys = tuple(DEFAULT_STUDIES if only is None else only)
    for k in keys:
        if k not in STUDIES:
            raise ValueError(
                f"run_paper fails: unknown study {k!r}, expected some of {', '.join(STUDIES)}"
            )
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"run_paper fails: jobs must be an integer >= 1, got {jobs!r}")
    os.makedirs(out_dir, exist_ok=True)

    studies = {k: _REGISTRY[k] for k in keys}
    # Each study's context (Figs. 13-14: the middle-path scan) and its first jobs.
    contexts = {k: study.prepare(settings) for k, study in studies.items()}
    first: Dict[str, Any] = {}
    for k, study in studies.items():
        first.update(study.jobs(settings, contexts[k]))
    # Longest jobs first, so that the threads finish together.
    order = sorted(first, key=lambda k: (not k.startswith("dlcc/"), k))
    first = {k: first[k] for k in order}

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(first), desc="paper", unit="job", file=sys.stderr)
    lock = threading.Lock()

    def done(key: str) -> None:
        if bar is not None:
            with lock:
                bar.set_postfix_str(key)
                bar.update(1)

    try:
        # Jobs that depend on a finished search start as soon as it is done.
        follow_ups: List[Tuple[Tuple[str, ...], Callable[[Dict[str, Any]], Dict[str, Any]]]] = [
            (
                study.needs(settings, contexts[k]),
                functools.partial(study.follow_up[1], settings, contexts[k]),
            )
            for k, study in studies.items()
            if study.follow_up is not None
        ]

        def more(out: Dict[str, Any]) -> Dict[str, Any]:
            ready = [f for f in follow_ups if all(k in out for k in f[0])]
            new: Dict[str, Any] = {}
            for f in ready:
                follow_ups.remove(f)
                new.update(f[1](out))
            if bar is not None and new:
                with lock:
                    bar.total = (bar.total or 0) + len(new)
                    bar.refresh()
            return new

        out = _run_dependent(first, more, jobs, done)
    except PaperInterrupted as interrupted:
        interrupted.saved = _save_finished(out_dir, interrupted)
        raise
    finally:
        if bar is not None:
            bar.close()

    results: Dict[str, StudyResult] = {
        k: study.assemble(settings, out, contexts[k]) for k, study in studies.items()
    }

    files = []
    for result in results.values():
        for stem, fig in result.figures.items():
            path = os.path.join(out_dir, f"{stem}.png")
            figures.save_figure(fig, path)
            files.append(path)
        for name, text in result.files.items():
            path = os.path.join(out_dir, name)
            with atomic_text(path, "run_paper") as f:
                f.write(text)
            files.append(path)
    rows = [r for st in results.values() for r in st.rows]
    wall = time.perf_counter() - start
    md = os.path.join(out_dir, "results.md")

    with atomic_text(md, "run_paper") as f:
        f.write("# cablerobot: the paper's studies, computed\n\n")
        f.write(
            f"Wall time {wall:.0f} s, {jobs} concurrent job(s); DLCC tolerance "
            f"{settings.tolerance:g} kg. Every number is computed by this run; the paper's "
            "column quotes Nourizadeh, Korayem and Tourajizadeh (IJIEPR 2025, 36(1):159-170). See docs/studies.md for the choices "
            "behind each study.\n\n"
        )
        f.write(_markdown_table(rows))
    js = os.path.join(out_dir, "results.json")
    with atomic_text(js, "run_paper") as f:
        json.dump(
            {
                "settings": _settings_dict(settings),
                "wall_time_s": wall,
                "jobs": jobs,
                "rows": [r.to_dict() for r in rows],
                "studies": {k: _to_json(v.data) for k, v in results.items()},
            },
            f,
            indent=2,
            allow_nan=False,
        )
    files += [md, js]
    return PaperReport(str(out_dir), files, rows, results, wall)
