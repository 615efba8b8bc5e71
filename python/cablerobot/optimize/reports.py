"""``cablerobot optimize middle-path`` and ``cablerobot optimize design`` (docs/optimize.md).

The command line (:mod:`cablerobot.cli.optimize`) calls the reports; everything they compute
is in :mod:`cablerobot.optimize.search`, the figures are drawn here.
"""

from __future__ import annotations

import io
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Optional, Sequence, Tuple, Union, cast

import numpy as np

from cablerobot._outputs import check_output_directory, jsonable
from cablerobot.capacity import PathCapacity, path_capacity
from cablerobot.model import Robot, load_robot
from cablerobot.optimize.search import (
    DesignSpec,
    Evaluation,
    MiddlePathSpec,
    OptimizationInterrupted,
    OptimizationResult,
    OptimizerSettings,
    Progress,
    Verification,
    optimize_design,
    optimize_middle_path,
    read_design_bounds,
    verify,
    write_atomic,
)
from cablerobot.trajectories import PaperPath, paper_path

__all__ = ["middle_path_report", "design_report", "Finding"]


class _Reporter:
    def __init__(self, quiet: bool, prefix: str) -> None:
        self.quiet = quiet
        self.prefix = prefix
        self.last = 0.0

    def __call__(self, p: Progress) -> None:
        now = time.perf_counter()
        if self.quiet or (now - self.last < 1.0 and p.evaluations < p.max_evaluations):
            return
        self.last = now
        best = "none admissible" if math.isnan(p.best_kg) else f"{p.best_kg:.3f} kg"
        print(
            f"{self.prefix}: {p.evaluations}/{p.max_evaluations} evaluations, best {best}, "
            f"{p.elapsed:.0f} s, ETA <= {p.eta:.0f} s",
            file=sys.stderr,
            flush=True,
        )

    def note(self, text: str) -> None:
        if not self.quiet:
            print(f"{self.prefix}: {text}", file=sys.stderr, flush=True)


class Finding(Exception):
    """No admissible candidate: a finding (exit 1), reported without any path file."""


def _check_min_height(robot: Robot, path: PaperPath, height: float, option: str) -> None:
    """B at least `height` above C must leave B below the frame's highest anchor all along
    C's path (a usage error otherwise, before any search: `--min-height 100` reported a
    0 kg "optimum")."""
    if robot.num_bodies != 2:
        return
    top = max(float(np.asarray(route)[0, 2]) for route in robot.cable_points(robot.home))
    X = np.asarray(path.evaluate(np.linspace(0.0, path.duration, 201), robot)[0])
    c_top = float(X[:, 6 * robot.end_effector + 2].max())
    if not height < top - c_top:
        raise ValueError(
            f"{option} must keep B below the highest anchor of {robot.name}'s frame "
            f"(z = {top:.3g} m) while C reaches z = {c_top:.3g} m: expected a height below "
            f"{top - c_top:.3g} m, got {height:g} m"
        )


def _evaluation_dict(parameters: np.ndarray, e: Evaluation) -> Dict[str, Any]:
    return {
        "parameters": parameters.tolist(),
        "capacity_kg": e.capacity_kg,
        "admissible": e.admissible,
        "objective": e.objective,
        "violations": [[name, amount] for name, amount in e.violations],
        "binding": e.binding,
        "error": e.error,
    }


def _keep_interrupted(
    out: Path, command: str, names: Sequence[str], stop: OptimizationInterrupted
) -> None:
    """Ctrl-C: the best admissible candidate so far and every evaluation, written atomically
    to ``interrupted.json`` in the output directory; what was kept goes on the exception
    (``kept``, the message of the command line's "interrupted" line)."""
    best = stop.best if stop.best.admissible else None
    record = {
        "interrupted": True,
        "command": command,
        "names": list(names),
        "best_admissible": None
        if best is None
        else {
            "parameters": dict(zip(names, stop.parameters.tolist(), strict=True)),
            "capacity_kg": best.capacity_kg,
            "binding": best.binding,
        },
        "history": [list(h) for h in stop.history],
        "evaluations": [_evaluation_dict(p, e) for p, e in stop.evaluations],
    }
    target = out / "interrupted.json"
    try:
        write_atomic(target, json.dumps(_jsonable(record), indent=1, allow_nan=False) + "\n")
    except OSError as error:
        stop.kept = f"nothing kept: {error}"  # type: ignore[attr-defined]
        return
    what = (
        "no admissible candidate yet"
        if best is None
        else (f"the best admissible candidate so far, {best.capacity_kg:.3f} kg,")
    )
    stop.kept = (  # type: ignore[attr-defined]
        f"kept in {target}: {what} and {len(stop.evaluations)} evaluations"
    )


def _search(out: Path, command: str, names: Sequence[str], search: Any) -> OptimizationResult:
    try:
        result: OptimizationResult = search()
    except OptimizationInterrupted as stop:
        _keep_interrupted(out, command, names, stop)
        raise
    return result


def _require_admissible(command: str, res: OptimizationResult, cap: PathCapacity) -> None:
    """Only an admissible candidate is reported (docs/optimize.md): none found, or the
    optimum broken on the 1 ms grid without payload, is a finding and writes no file."""
    e = res.evaluation
    if not e.admissible:
        broken = ", ".join(f"{name} ({amount:.3g})" for name, amount in e.violations)
        raise Finding(
            f"{command}: no admissible candidate in {res.evaluations} evaluations (the best "
            f"breaks {broken or e.error}); no file written"
        )
    if cap.status == "infeasible_at_zero":
        raise Finding(
            f"{command}: the best candidate breaks {cap.binding.describe()} without payload on "
            "the 1 ms grid; no file written"
        )


# --------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------
def _save(fig: Any, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    write_atomic(path, buf.getvalue())


def _figure(width: float, height: float, nrows: int = 1, ncols: int = 1, **kw: Any) -> Any:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False, **kw)


def plot_middle_path_3d(robot: Robot, paths: Dict[str, PaperPath]) -> Any:
    """B's and C's paths in 3-D, with A's anchors."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    ee = robot.end_effector
    mid = 1 - ee
    styles = {"B fixed": "tab:gray", "B follows C": "tab:orange", "B optimised": "tab:blue"}
    t = np.linspace(0, next(iter(paths.values())).duration, 801)
    for label, path in paths.items():
        X = np.asarray(path.evaluate(t, robot)[0])
        B = X[:, 6 * mid : 6 * mid + 3]
        still = float(np.ptp(B, axis=0).max()) < 1e-9  # B fixed: a point, not a line
        ax.plot(*B.T, color=styles.get(label, "k"), label=label, marker="o" if still else None)
        if label == "B optimised":
            ax.plot(*X[:, 6 * ee : 6 * ee + 3].T, color="black", linestyle=":", label="C")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("middle platform B along C's path")
    ax.legend(fontsize=8)
    return fig


def plot_middle_path_time(robot: Robot, path: PaperPath, spec: MiddlePathSpec) -> Any:
    """B's coordinates relative to C (positions) and B's angles over time."""
    fig, axes = _figure(8, 5.5, 2, 1, sharex=True)
    t = np.linspace(0, path.duration, 2001)
    X = np.asarray(path.evaluate(t, robot)[0])
    ee, mid = robot.end_effector, 1 - robot.end_effector
    rel = X[:, 6 * mid : 6 * mid + 3] - X[:, 6 * ee : 6 * ee + 3]
    for j, name in enumerate(("x", "y", "z")):
        axes[0, 0].plot(t, 1e3 * rel[:, j], label=f"{name}_B - {name}_C")
    axes[0, 0].axhline(
        1e3 * spec.min_height_above,
        color="crimson",
        linestyle="--",
        lw=1.2,
        label="min height above C",
    )
    axes[0, 0].set_ylabel("[mm]")
    axes[0, 0].legend(fontsize=8, ncol=4)
    for j, name in enumerate(("psi", "theta", "phi")):
        axes[1, 0].plot(t, np.degrees(X[:, 6 * mid + 3 + j]), label=f"{name}_B")
    axes[1, 0].set_ylabel("[deg]")
    axes[1, 0].set_xlabel("t [s]")
    axes[1, 0].legend(fontsize=8, ncol=3)
    axes[0, 0].set_title("optimised middle path: B relative to C, and B's orientation")
    return fig


def plot_torque_margins(robot: Robot, capacities: Dict[str, PathCapacity]) -> Any:
    """Per-motor torque margin ``env - |tau|`` along each path at its own capacity."""
    import matplotlib

    n = len(capacities)
    fig, axes = _figure(9, 2.6 * n, n, 1, sharex=True)
    cmap = matplotlib.colormaps["tab20"]
    for ax, (label, cap) in zip(axes[:, 0], capacities.items(), strict=True):
        mg = cap.margins
        assert mg is not None
        for i, name in enumerate(robot.cable_names):
            ax.plot(mg.t, mg.torque_margin[:, i], color=cmap(i % 20), lw=1, label=name)
        ax.axhline(0.0, color="crimson", linestyle="--", lw=1.2)
        b = cap.binding
        ax.set_title(
            f"{label}: {cap.payload_kg:.2f} kg, binding motor {b.index} ({b.name}) at "
            f"t = {b.time:.2f} s",
            fontsize=9,
        )
        ax.set_ylabel("env - |tau| [N m]")
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 0].legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, -0.35))
    return fig


def plot_convergence(results: Dict[str, OptimizationResult]) -> Any:
    """Figure of the best capacity [kg] against evaluations, one line per optimisation."""
    fig, axes = _figure(6, 3.5)
    for label, r in results.items():
        h = np.array(r.history, dtype=float)
        axes[0, 0].plot(h[:, 0], h[:, 1], label=label)
    axes[0, 0].set_xlabel("evaluations")
    axes[0, 0].set_ylabel("best capacity [kg]")
    axes[0, 0].legend(fontsize=8)
    axes[0, 0].set_title("CMA-ES: best admissible capacity so far")
    return fig


# --------------------------------------------------------------------------------------
# Reports
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Row:
    """One row of an optimisation report: capacity [kg] and binding, closed-loop DLCC [kg] and
    binding (None if not verified)."""

    label: str
    capacity_kg: float
    binding: str
    dlcc_kg: Optional[float]
    dlcc_binding: str


def _row(label: str, cap: PathCapacity, ver: Optional[Verification]) -> Row:
    if ver is None:
        return Row(label, cap.payload_kg, cap.binding.describe(), None, "")
    b = ver.dlcc.binding
    return Row(
        label,
        cap.payload_kg,
        cap.binding.describe(),
        float(ver.dlcc.payload_kg),
        b.describe() if b is not None else ver.dlcc.status,
    )


def _table(rows: Sequence[Row]) -> str:
    lines = [
        "| path | fast capacity [kg] | binding (fast) | closed-loop DLCC, SDRE [kg] | binding (closed loop) |",
        "|---|---:|---|---:|---|",
    ]
    for r in rows:
        dl = "-" if r.dlcc_kg is None else f"{r.dlcc_kg:.3f}"
        lines.append(f"| {r.label} | {r.capacity_kg:.3f} | {r.binding} | {dl} | {r.dlcc_binding} |")
    return "\n".join(lines) + "\n"


def _middle_csv(t: np.ndarray, B: np.ndarray) -> str:
    rows = [
        "# B's path (middle platform): t [s], x, y, z [m], psi, theta, phi [rad]",
        "t,x,y,z,psi,theta,phi",
    ]
    for ti, b in zip(t, B, strict=True):
        rows.append(",".join(f"{v:.17g}" for v in (ti, *b)))
    return "\n".join(rows) + "\n"


def _scenario(spec: MiddlePathSpec, payload: float) -> str:
    return (
        "# cablerobot-run scenario: the optimised middle path (B from middle_path.csv), carrying\n"
        "# the largest payload verified feasible in closed loop (or the fast capacity)\n"
        f"[payload]\nplant = {payload!r}\n\n"
        '[controller]\ntype = "sdre"\n\n'
        '[trajectory]\ntype = "paper_path"\n'
        f"rotation = {'true' if spec.rotation else 'false'}\n"
        'middle = "samples"\nmiddle_file = "middle_path.csv"\nboundary = "clamped"\n'
        f"duration = {spec.duration!r}\n"
    )


def _cap_at_1ms(robot: Robot, path: Any) -> PathCapacity:
    return path_capacity(robot, path, margins=True)


def middle_path_report(
    out_dir: Union[str, os.PathLike[str]],
    robot_spec: str = "dual_stage",
    *,
    rotation: bool = False,
    harmonics: int = 1,
    min_height: float = 0.05,
    seed: int = 1,
    max_evaluations: int = 1500,
    workers: int = 2,
    no_verify: bool = False,
    quiet: bool = False,
    print_table: bool = True,
) -> Dict[str, Any]:
    """``cablerobot optimize middle-path``: optimise B's path on `robot_spec` (a built-in name
    or a robot file), verify the optimum with the closed-loop DLCC (unless `no_verify`),
    write the report into `out_dir`; returns the report's JSON content. The keywords are the
    command's options (docs/optimize.md); `quiet` silences the progress on stderr and
    `print_table` prints the Markdown table."""
    out = Path(out_dir)
    check_output_directory(out, "cablerobot optimize --out")
    robot = load_robot(robot_spec)
    rep = _Reporter(quiet, "optimize middle-path")
    spec = MiddlePathSpec(rotation=bool(rotation), harmonics=int(harmonics))
    _check_min_height(robot, spec.base_path(), float(min_height), "--min-height")
    spec = spec.with_min_height(float(min_height))
    settings = OptimizerSettings(seed=seed, max_evaluations=max_evaluations, workers=workers)
    t0 = time.perf_counter()
    res = _search(
        out,
        "optimize middle-path",
        spec.names(),
        lambda: optimize_middle_path(robot, spec, settings, progress=rep),
    )
    t_opt = time.perf_counter() - t0
    best_path = spec.trajectory(res.parameters, robot)
    follow_z = spec.center[2] + max(spec.min_height_above, spec.constant_bounds[2][0])
    references = {
        "B fixed 0.20 m below A": paper_path(rotation=spec.rotation),
        f"B follows C {100 * (follow_z - spec.center[2]):.0f} cm above": paper_path(
            rotation=spec.rotation, middle="follow", middle_offset=(0.0, 0.0, follow_z)
        ),
    }
    paths = {**references, "B optimised": best_path}
    caps = {k: _cap_at_1ms(robot, p) for k, p in paths.items()}
    _require_admissible("optimize middle-path", res, caps["B optimised"])
    vers: Dict[str, Optional[Verification]] = {k: None for k in paths}
    t_verify = 0.0
    if not no_verify:
        for k, p in paths.items():
            rep.note(f"closed-loop DLCC of '{k}' (SDRE, every constraint)")
            t1 = time.perf_counter()
            vers[k] = verify(robot, p)
            if k == "B optimised":
                t_verify = time.perf_counter() - t1
    rows = [_row(k, caps[k], vers[k]) for k in paths]

    t, B = spec.middle_samples(res.parameters, robot)
    write_atomic(out / "middle_path.csv", _middle_csv(t, B))
    verified = vers["B optimised"]
    payload = caps["B optimised"].payload_kg if verified is None else verified.dlcc.payload_kg
    write_atomic(out / "scenario.toml", _scenario(spec, float(payload)))
    figs = {
        "middle_path_3d.png": plot_middle_path_3d(
            robot,
            {
                "B fixed": paths["B fixed 0.20 m below A"],
                "B follows C": list(references.values())[1],
                "B optimised": best_path,
            },
        ),
        "middle_path_time.png": plot_middle_path_time(robot, best_path, spec),
        "torque_margins.png": plot_torque_margins(robot, caps),
        "convergence.png": plot_convergence({"middle path": res}),
    }
    for name, fig in figs.items():
        _save(fig, out / name)
    best = vers["B optimised"]
    summary: Dict[str, Any] = {
        "robot": robot.name,
        "seed": res.seed,
        "evaluations": res.evaluations,
        "generations": res.generations,
        "stop": res.stop,
        "optimisation_wall_time_s": t_opt,
        "verification_wall_time_s": t_verify,
        "parameters": dict(zip(res.names, res.parameters.tolist(), strict=True)),
        "optimum": {
            "capacity_kg": caps["B optimised"].payload_kg,
            "binding": caps["B optimised"].binding.describe(),
            "min_height_above_m": res.evaluation.min_height_above,
            "min_cable_distance_m": caps["B optimised"].min_cable_distance,
            "dlcc_kg": None if best is None else best.dlcc.payload_kg,
            "dlcc_binding": None
            if best is None or best.dlcc.binding is None
            else best.dlcc.binding.describe(),
            "dlcc_runs": None if best is None else best.dlcc.num_runs,
            "dlcc_margins": None
            if best is None
            else {k: v.describe() for k, v in best.dlcc.margins.items()},
        },
        "table": [r.__dict__ for r in rows],
        "files": ["middle_path.csv", "scenario.toml", "results.md", "results.json", *figs],
    }
    md = (
        f"# Middle-path optimisation ({robot.name}, seed {res.seed}, {res.evaluations} "
        f"evaluations, {t_opt:.1f} s)\n\n" + _table(rows)
    )
    write_atomic(out / "results.md", md)
    write_atomic(out / "results.json", json.dumps(_jsonable(summary), indent=2))
    if print_table:
        print(md)
    return summary


def design_report(
    out_dir: Union[str, os.PathLike[str]],
    bounds: str,
    robot_spec: str = "dual_stage",
    *,
    rotation: bool = False,
    middle: str = "fixed",
    middle_offset: Sequence[float] = (0.0, 0.0, -0.40),
    min_height: float = 0.05,
    seed: int = 1,
    max_evaluations: int = 1500,
    workers: int = 2,
    no_verify: bool = False,
    quiet: bool = False,
    print_table: bool = True,
) -> Dict[str, Any]:
    """``cablerobot optimize design``: optimise the geometry of `robot_spec` within the bounds
    of the TOML file `bounds`, verify it (unless `no_verify`), write the report into
    `out_dir`; returns the report's JSON content (keywords as :func:`middle_path_report`'s,
    plus B's motion on the path: `middle` fixed or follow, with `middle_offset`)."""
    out = Path(out_dir)
    check_output_directory(out, "cablerobot optimize --out")
    robot = load_robot(robot_spec)
    rep = _Reporter(quiet, "optimize design")
    params = read_design_bounds(bounds, robot)
    if middle == "follow":
        base = paper_path(
            rotation=bool(rotation),
            middle="follow",
            middle_offset=cast(Tuple[float, float, float], tuple(middle_offset)),
        )
    else:
        base = paper_path(rotation=bool(rotation))
    _check_min_height(robot, base, float(min_height), "--min-height")
    spec = DesignSpec(parameters=params, path=base, min_height_above=float(min_height))
    settings = OptimizerSettings(seed=seed, max_evaluations=max_evaluations, workers=workers)
    t0 = time.perf_counter()
    res = _search(
        out,
        "optimize design",
        spec.names(),
        lambda: optimize_design(robot, spec, settings, progress=rep),
    )
    t_opt = time.perf_counter() - t0
    designed = spec.robot(robot, res.parameters)
    start_path = spec.path_for(spec.robot(robot, res.start))
    best_path = spec.path_for(designed)
    caps = {
        f"{robot.name} (start)": _cap_at_1ms(spec.robot(robot, res.start), start_path),
        "optimised design": _cap_at_1ms(designed, best_path),
    }
    _require_admissible("optimize design", res, caps["optimised design"])
    vers: Dict[str, Optional[Verification]] = {k: None for k in caps}
    if not no_verify:
        rep.note("closed-loop DLCC of the optimised design (SDRE, every constraint)")
        vers["optimised design"] = verify(designed, best_path)
    rows = [_row(k, caps[k], vers[k]) for k in caps]
    header = (
        f"# Written by cablerobot optimize design from {robot.source} (seed {res.seed}, "
        f"{res.evaluations} evaluations):\n"
        + "".join(f"#   {n} = {v:.6g}\n" for n, v in zip(res.names, res.parameters, strict=True))
        + f"# closed-form capacity on the path {caps['optimised design'].payload_kg:.4f} kg\n"
    )
    write_atomic(out / "robot.toml", header + designed.toml)
    _save(
        plot_torque_margins(designed, {"optimised design": caps["optimised design"]}),
        out / "torque_margins.png",
    )
    _save(plot_convergence({"design": res}), out / "convergence.png")
    ver = vers["optimised design"]
    summary: Dict[str, Any] = {
        "robot": robot.name,
        "seed": res.seed,
        "evaluations": res.evaluations,
        "optimisation_wall_time_s": t_opt,
        "start": dict(zip(res.names, res.start.tolist(), strict=True)),
        "parameters": dict(zip(res.names, res.parameters.tolist(), strict=True)),
        "capacity_kg": caps["optimised design"].payload_kg,
        "binding": caps["optimised design"].binding.describe(),
        "dlcc_kg": None if ver is None else ver.dlcc.payload_kg,
        "dlcc_binding": None
        if ver is None or ver.dlcc.binding is None
        else ver.dlcc.binding.describe(),
        "table": [r.__dict__ for r in rows],
        "files": [
            "robot.toml",
            "results.md",
            "results.json",
            "torque_margins.png",
            "convergence.png",
        ],
    }
    lines = ["| parameter | start | optimum |", "|---|---:|---:|"]
    for n, a, b in zip(res.names, res.start, res.parameters, strict=True):
        lines.append(f"| {n} | {a:.4g} | {b:.4g} |")
    md = (
        f"# Design optimisation ({robot.name}, seed {res.seed}, {res.evaluations} evaluations, "
        f"{t_opt:.1f} s)\n\n" + _table(rows) + "\n" + "\n".join(lines) + "\n"
    )
    write_atomic(out / "results.md", md)
    write_atomic(out / "results.json", json.dumps(_jsonable(summary), indent=2))
    if print_table:
        print(md)
    return summary


def _jsonable(value: Any) -> Any:
    return jsonable(value)
