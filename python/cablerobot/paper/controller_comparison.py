"""The controller comparison study (``cablerobot paper --only controllers``;
docs/controller-comparison.md).

For the dual stage on the paper's path (B fixed 0.20 m below A, the path of Figs. 10-12), every
controller variant (open loop, LQR, SDRE, SDRE with integral action, SDRE with payload
estimation) with ideal and with saturating motors is rated by

- its DLCC with the payload known to the controller, and with it unknown (the controller's
  model assumes 0 kg whatever the plant carries: the paper's Fig. 12 question);
- the worst end-effector error ``max_t ||p_C - p_C,d||`` when it carries 50 % and 100 % of its
  known-payload DLCC without knowing it.

With saturating motors the plant clips the torques at the torque-speed envelope, so the torque
constraint is met by construction and the DLCC is set by the accuracy bound or the tensions
(:meth:`cablerobot.dlcc.DLCCSettings.saturating`).

The study is an entry of :mod:`cablerobot.paper.studies`' registry: :func:`prepare` resolves the
settings and the path, :func:`jobs` gives the DLCC searches, :func:`follow_up` the
error runs once the known-payload searches are done, :func:`assemble` the table rows, the
figure and the Markdown/CSV table. The jobs are picklable descriptions with a pure ``run()``,
run on the paper runner's thread pool (each run releases the GIL in C++).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from cablerobot.controllers import LQR, SDRE, IntegralAction, PayloadEstimator
from cablerobot.dlcc import DLCCResult, DLCCSettings, RunOptions, find_dlcc
from cablerobot.model import load_robot
from cablerobot.paper.jobs import StudyResult, TableRow
from cablerobot.simulation import simulate

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from cablerobot.controllers import Controller
    from cablerobot.paper.jobs import PaperSettings, PathSpec
    from cablerobot.simulation import SimulationResult

__all__ = [
    "VARIANTS",
    "MOTOR_MODELS",
    "Variant",
    "ControllerStudySettings",
    "ComparisonContext",
    "ComparisonRow",
    "VariantDLCCJob",
    "VariantSimJob",
    "prepare",
    "jobs",
    "follow_up",
    "follow_up_keys",
    "assemble",
    "plot_comparison",
    "markdown_table",
    "csv_table",
]

#: The motor models. Ideal (any torque is applied, a torque beyond the envelope breaks the torque
#: constraint) and saturating (the plant clips the torque at the envelope).
MOTOR_MODELS: Tuple[str, ...] = ("ideal", "saturating")

#: The robot of the study.
ROBOT = "dual_stage"


@dataclass(frozen=True)
class Variant:
    """A controller of the study: a base law with optional integral action / estimation."""

    key: str
    label: str
    base: str  # "open_loop", "lqr" or "sdre"
    integral: bool = False
    estimator: bool = False

    def build(self) -> Union[str, Controller]:
        """The controller (its defaults, plus the integral action / estimator asked for)."""
        if not (self.integral or self.estimator):
            return self.base

        kwargs: Dict[str, Any] = {}
        if self.integral:
            kwargs["integral"] = IntegralAction()
        if self.estimator:
            kwargs["estimator"] = PayloadEstimator()
        law = SDRE if self.base == "sdre" else LQR
        controller: Controller = law(**kwargs)
        return controller


#: The controllers of the study, in table order.
VARIANTS: Tuple[Variant, ...] = (
    Variant("open_loop", "open loop", "open_loop"),
    Variant("lqr", "LQR", "lqr"),
    Variant("sdre", "SDRE", "sdre"),
    Variant("sdre_integral", "SDRE + integral action", "sdre", integral=True),
    Variant("sdre_estimator", "SDRE + payload estimation", "sdre", estimator=True),
)
_BY_KEY = {v.key: v for v in VARIANTS}


@dataclass(frozen=True)
class ControllerStudySettings:
    """What the study compares (the tolerance, largest payload and run options are the
    :class:`~cablerobot.paper.jobs.PaperSettings`' own).

    Parameters
    ----------
    variants : tuple of str
        Keys of :data:`VARIANTS` (default: all five).
    motors : tuple of str
        Of :data:`MOTOR_MODELS` (default: both).
    fractions : tuple of float
        The worst error is measured carrying these fractions of the known-payload DLCC
        unknown to the controller (default 50 % and 100 %): at least one, distinct, each
        finite and > 0 (``ValueError`` otherwise).
    probe_payload : float
        Probe of the unknown-payload searches of the closed loops [kg] (their first guess comes
        from its C_a and C_p; the closed-form capacity does not apply when the model is wrong).
    open_loop_scale : float
        The open loop's unknown-payload search runs with ``tolerance * open_loop_scale`` and
        probe ``probe_payload * open_loop_scale``: without feedback an unknown weight makes C
        sink, so that capacity is grams (Fig. 12).
    settle_time : float
        The error runs also report the worst error from this time on [s] (default 1 s): a
        controller that learns the payload (integral action, estimation) starts with the whole
        weight unknown and needs a transient to take it up.
    """

    variants: Tuple[str, ...] = tuple(v.key for v in VARIANTS)
    motors: Tuple[str, ...] = MOTOR_MODELS
    fractions: Tuple[float, ...] = (0.5, 1.0)
    probe_payload: float = 0.2
    open_loop_scale: float = 0.01
    settle_time: float = 1.0

    def __post_init__(self) -> None:
        for key in self.variants:
            if key not in _BY_KEY:
                raise ValueError(
                    f"ControllerStudySettings fails: unknown variant {key!r}, expected some of "
                    f"{', '.join(_BY_KEY)}"
                )
        for motors in self.motors:
            if motors not in MOTOR_MODELS:
                raise ValueError(
                    f"ControllerStudySettings fails: unknown motor model {motors!r}, expected "
                    f"some of {', '.join(MOTOR_MODELS)}"
                )
        if not self.variants or not self.motors:
            raise ValueError("ControllerStudySettings fails: variants and motors must not be empty")
        # The error runs, the table's columns and the paper rows (the largest and the smallest
        # fraction) need at least one fraction; each one names a column, so no repeats.
        fractions = self.fractions
        if isinstance(fractions, (str, bytes)) or not isinstance(fractions, (tuple, list)):
            raise ValueError(
                "ControllerStudySettings fails: fractions must be a tuple of numbers > 0 "
                f"(fractions of the known-payload DLCC, e.g. (0.5, 1.0)), got {fractions!r}"
            )
        if len(fractions) == 0:
            raise ValueError(
                "ControllerStudySettings fails: fractions must name at least one fraction of "
                "the known-payload DLCC to carry unknown (e.g. (0.5, 1.0)), got ()"
            )
        for f in fractions:
            if not (
                isinstance(f, (int, float))
                and not isinstance(f, bool)
                and 0.0 < f
                and math.isfinite(f)
            ):
                raise ValueError(
                    "ControllerStudySettings fails: fractions must be finite numbers > 0, got "
                    f"{f!r} in {fractions!r}"
                )
        if len(set(fractions)) != len(fractions):
            raise ValueError(
                "ControllerStudySettings fails: fractions must be distinct (each is a column "
                f"of the table), got {fractions!r}"
            )
        object.__setattr__(self, "fractions", tuple(float(f) for f in fractions))
        for name in ("probe_payload", "open_loop_scale", "settle_time"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 < value and math.isfinite(value)):
                raise ValueError(
                    f"ControllerStudySettings fails: {name} must be finite and > 0, got {value!r}"
                )


@dataclass(frozen=True)
class ComparisonContext:
    """What :func:`prepare` resolves once, before any job: the settings and the path."""

    settings: ControllerStudySettings
    path: PathSpec

    def cells(self) -> List[Tuple[Variant, str]]:
        """Every (variant, motors) cell of the table, in table order; each one is run."""
        return [(_BY_KEY[v], m) for v in self.settings.variants for m in self.settings.motors]


def prepare(s: PaperSettings) -> ComparisonContext:
    """The study's context: settings (``s.controllers`` or the defaults) and the path."""
    settings = getattr(s, "controllers", None) or ControllerStudySettings()
    return ComparisonContext(settings, s.fixed_path())


# --------------------------------------------------------------------------------------
# Jobs
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class VariantDLCCJob:
    """One DLCC search of a controller variant (picklable; ``run()`` is pure)."""

    robot: str
    path: PathSpec
    variant: Variant
    settings: DLCCSettings

    def run(self) -> DLCCResult:
        """Runs the DLCC search of this controller variant (in the calling process)."""
        return find_dlcc(
            load_robot(self.robot), self.path.build(), self.variant.build(), self.settings
        )


@dataclass(frozen=True)
class VariantSimJob:
    """One closed-loop run of a controller variant (picklable; ``run()`` is pure)."""

    robot: str
    path: PathSpec
    variant: Variant
    payload: float
    model_payload: Optional[float]
    simulation: RunOptions = field(default_factory=RunOptions)

    def run(self) -> SimulationResult:
        """Runs this closed-loop run of a controller variant (in the calling process)."""
        return simulate(
            load_robot(self.robot),
            self.path.build(),
            controller=self.variant.build(),
            payload=self.payload,
            model_payload=self.model_payload,
            **self.simulation.kwargs(),
        )


def _key(variant: Variant, motors: str, what: str) -> str:
    # "dlcc/..." first: run_paper starts the searches (the long jobs) first.
    prefix = "dlcc/" if what in ("known", "unknown") else ""
    return f"{prefix}controllers/{variant.key}/{motors}/{what}"


def _error_key(variant: Variant, motors: str, fraction: float) -> str:
    return _key(variant, motors, f"error{100 * fraction:g}")


def _dlcc_settings(s: PaperSettings, motors: str, **kw: Any) -> DLCCSettings:
    base: Dict[str, Any] = dict(tolerance=s.tolerance, max_payload=s.max_payload)
    base.update(kw)
    if motors == "saturating":
        return DLCCSettings.saturating(simulation=s.simulation, **base)
    return DLCCSettings(simulation=s.simulation, **base)


def _run_options(s: PaperSettings, motors: str) -> RunOptions:
    if motors == "saturating":
        return s.simulation.replace(saturate_motors=True)
    return s.simulation


def jobs(s: PaperSettings, c: ComparisonContext) -> Dict[str, VariantDLCCJob]:
    """The DLCC searches of every cell: payload known and unknown (model 0 kg)."""
    cs = c.settings
    out: Dict[str, VariantDLCCJob] = {}
    for variant, motors in c.cells():
        out[_key(variant, motors, "known")] = VariantDLCCJob(
            ROBOT, c.path, variant, _dlcc_settings(s, motors)
        )
        scale = cs.open_loop_scale if variant.base == "open_loop" else 1.0
        out[_key(variant, motors, "unknown")] = VariantDLCCJob(
            ROBOT,
            c.path,
            variant,
            _dlcc_settings(
                s,
                motors,
                model_payload=0.0,
                tolerance=s.tolerance * scale,
                probe_payload=cs.probe_payload * scale,
            ),
        )
    return out


def follow_up_keys(s: PaperSettings, c: ComparisonContext) -> Tuple[str, ...]:
    """The jobs :func:`follow_up` needs: every known-payload search."""
    return tuple(_key(v, m, "known") for v, m in c.cells())


def follow_up(
    s: PaperSettings, c: ComparisonContext, out: Mapping[str, Any]
) -> Dict[str, VariantSimJob]:
    """The error runs: each cell carries fractions of its known-payload DLCC while its
    controller assumes 0 kg (complete runs: the worst error over the whole path)."""
    new: Dict[str, VariantSimJob] = {}
    for variant, motors in c.cells():
        known: DLCCResult = out[_key(variant, motors, "known")]
        if not known.payload_kg > 0:
            continue  # no capacity to take a fraction of; the row says so
        for fraction in c.settings.fractions:
            new[_error_key(variant, motors, fraction)] = VariantSimJob(
                ROBOT,
                c.path,
                variant,
                fraction * known.payload_kg,
                0.0,
                _run_options(s, motors),
            )
    return new


# --------------------------------------------------------------------------------------
# Assembly
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ComparisonRow:
    """One (controller, motors) cell of the table.

    ``reason`` notes a search that did not converge (empty otherwise). Capacities in kg,
    ``binding_*`` the binding constraint of each search (or its status), ``errors`` the worst
    end-effector error [m] per fraction of ``dlcc_known_kg`` carried unknown (None where no run
    was possible), ``settled_errors`` the same from ``settle_time`` on, ``max_clipping`` the largest commanded-minus-applied torque [N m] of the
    feasible run at the known-payload DLCC (saturating motors; 0 for ideal ones), ``runs`` and
    ``run_time_s`` the closed-loop runs of the cell and their summed wall time.
    """

    variant: str
    controller: str
    motors: str
    reason: str = ""
    dlcc_known_kg: Optional[float] = None
    binding_known: str = ""
    dlcc_unknown_kg: Optional[float] = None
    binding_unknown: str = ""
    errors: Tuple[Tuple[float, Optional[float]], ...] = ()
    settled_errors: Tuple[Tuple[float, Optional[float]], ...] = ()
    settle_time: float = 1.0
    max_clipping: Optional[float] = None
    runs: int = 0
    run_time_s: float = 0.0

    def error_at(self, fraction: float, settled: bool = False) -> Optional[float]:
        """The worst error carrying ``fraction`` of the DLCC unknown (from ``settle_time`` on
        with ``settled``)."""
        for f, e in self.settled_errors if settled else self.errors:
            if f == fraction:
                return e
        return None

    def to_dict(self) -> Dict[str, Any]:
        """The row as JSON-ready types (errors [m] as fraction/value pairs)."""
        d = dataclasses.asdict(self)
        d["errors"] = [{"fraction": f, "max_error_m": e} for f, e in self.errors]
        d["settled_errors"] = [{"fraction": f, "max_error_m": e} for f, e in self.settled_errors]
        return d


def _binding(res: DLCCResult) -> str:
    if res.binding is None:
        return res.status
    b = res.binding
    return f"{b.constraint} ({b.where()}, t = {b.time:.3f} s)"


def _capacity(res: DLCCResult) -> Optional[float]:
    if res.status == "infeasible_at_zero":
        return 0.0
    return float(res.payload_kg)


def _clipping(run: Any) -> Optional[float]:
    if run is None:
        return None
    clip = getattr(run, "torque_clipping", None)
    if clip is None:
        return 0.0
    a = np.asarray(clip, dtype=float)
    return float(np.max(np.abs(a))) if a.size else 0.0


def _rows(c: ComparisonContext, out: Mapping[str, Any]) -> List[ComparisonRow]:
    rows: List[ComparisonRow] = []
    for variant, motors in c.cells():
        known: DLCCResult = out[_key(variant, motors, "known")]
        unknown: DLCCResult = out[_key(variant, motors, "unknown")]
        errors: List[Tuple[float, Optional[float]]] = []
        settled: List[Tuple[float, Optional[float]]] = []
        t_settle = c.settings.settle_time
        runs = known.num_runs + unknown.num_runs
        wall = known.wall_time + unknown.wall_time
        for fraction in c.settings.fractions:
            sim = out.get(_error_key(variant, motors, fraction))
            if sim is None:
                errors.append((fraction, None))
                settled.append((fraction, None))
                continue
            err = np.asarray(sim.position_error, dtype=float)
            late = err[np.asarray(sim.t, dtype=float) >= t_settle]
            errors.append((fraction, float(np.max(err))))
            settled.append((fraction, float(np.max(late)) if late.size else None))
            runs += 1
            wall += float(sim.wall_time_s)
        notes = []
        if known.status != "converged":
            notes.append(f"known-payload search: {known.status}")
        if unknown.status != "converged":
            notes.append(f"unknown-payload search: {unknown.status}")
        rows.append(
            ComparisonRow(
                variant.key,
                variant.label,
                motors,
                reason="; ".join(notes),
                dlcc_known_kg=_capacity(known),
                binding_known=_binding(known),
                dlcc_unknown_kg=_capacity(unknown),
                binding_unknown=_binding(unknown),
                errors=tuple(errors),
                settled_errors=tuple(settled),
                settle_time=t_settle,
                max_clipping=_clipping(known.feasible_run),
                runs=runs,
                run_time_s=wall,
            )
        )
    return rows


def _num(x: Optional[float], digits: int = 4, scale: float = 1.0) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x * scale:.{digits}g}"


def _columns(fractions: Sequence[float], settle_time: float) -> List[str]:
    return (
        [
            "controller",
            "motors",
            "DLCC known [kg]",
            "binding (known)",
            "DLCC unknown [kg]",
            "binding (unknown)",
        ]
        + [
            f"max error at {100 * f:g} % unknown: whole run / t >= {settle_time:g} s [mm]"
            for f in fractions
        ]
        + ["max clipping at DLCC [N m]", "runs", "run time [s]", "note"]
    )


def _cells(row: ComparisonRow, fractions: Sequence[float]) -> List[str]:
    return (
        [
            row.controller,
            row.motors,
            _num(row.dlcc_known_kg),
            row.binding_known,
            _num(row.dlcc_unknown_kg),
            row.binding_unknown,
        ]
        + [
            f"{_num(row.error_at(f), 3, 1e3)} / {_num(row.error_at(f, settled=True), 3, 1e3)}"
            for f in fractions
        ]
        + [
            _num(row.max_clipping, 3),
            str(row.runs),
            f"{row.run_time_s:.1f}",
            row.reason,
        ]
    )


def markdown_table(
    rows: Sequence[ComparisonRow], fractions: Sequence[float], settle_time: float = 1.0
) -> str:
    """The comparison as a Markdown table."""

    def esc(text: str) -> str:
        return text.replace("|", "\\|")

    cols = _columns(fractions, settle_time)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in rows:
        lines.append("| " + " | ".join(esc(c) for c in _cells(row, fractions)) + " |")
    return "\n".join(lines) + "\n"


def csv_table(rows: Sequence[ComparisonRow], fractions: Sequence[float]) -> str:
    """The comparison as CSV (RFC 4180 quoting, numbers unrounded, errors in m)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "controller",
            "motors",
            "dlcc_known_kg",
            "binding_known",
            "dlcc_unknown_kg",
            "binding_unknown",
        ]
        + [f"max_error_{100 * f:g}pct_m" for f in fractions]
        + [f"max_error_{100 * f:g}pct_settled_m" for f in fractions]
        + ["max_clipping_Nm", "runs", "run_time_s", "note"]
    )

    def num(x: Optional[float]) -> str:
        return "" if x is None or not math.isfinite(x) else repr(float(x))

    for r in rows:
        w.writerow(
            [
                r.controller,
                r.motors,
                num(r.dlcc_known_kg),
                r.binding_known,
                num(r.dlcc_unknown_kg),
                r.binding_unknown,
            ]
            + [num(r.error_at(f)) for f in fractions]
            + [num(r.error_at(f, settled=True)) for f in fractions]
            + [num(r.max_clipping), r.runs, f"{r.run_time_s:.3f}", r.reason]
        )
    return buf.getvalue()


def plot_comparison(
    rows: Sequence[ComparisonRow], fractions: Sequence[float], e_w: float
) -> Figure:
    """Left: DLCC with the payload known and unknown per controller and motor model (bars).
    Right: the worst error carrying fractions of the known-payload
    DLCC unknown (log scale, e_w drawn)."""
    from matplotlib.figure import Figure

    controllers = list(dict.fromkeys(r.controller for r in rows))
    motors = list(dict.fromkeys(r.motors for r in rows))
    by = {(r.controller, r.motors): r for r in rows}
    fig = Figure(figsize=(13, 5.2), layout="constrained")
    ax_cap, ax_err = fig.subplots(1, 2)
    x = np.arange(len(controllers))
    series = [(m, w) for m in motors for w in ("known", "unknown")]
    width = 0.8 / max(1, len(series))
    colors = {
        ("ideal", "known"): "tab:blue",
        ("ideal", "unknown"): "lightsteelblue",
        ("saturating", "known"): "tab:red",
        ("saturating", "unknown"): "lightsalmon",
    }
    for k, (m, what) in enumerate(series):
        pos = x - 0.4 + width * (k + 0.5)
        for i, ctl in enumerate(controllers):
            row = by.get((ctl, m))
            if row is None:
                continue
            value = row.dlcc_known_kg if what == "known" else row.dlcc_unknown_kg
            ax_cap.bar(
                pos[i],
                value or 0.0,
                width,
                color=colors[(m, what)],
                label=f"{m} motors, payload {what}",
            )
    handles, labels = ax_cap.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    ax_cap.legend(unique.values(), unique.keys(), fontsize=8)
    ax_cap.set_xticks(x, controllers, rotation=15, fontsize=8)
    ax_cap.set_ylabel("DLCC [kg]")
    ax_cap.set_title("DLCC, payload known / unknown to the controller")

    markers = {"ideal": "o", "saturating": "s"}
    styles = ["-", "--", ":", "-."]
    any_error = False
    for j, f in enumerate(fractions):
        for m in motors:
            ys = []
            for ctl in controllers:
                row = by.get((ctl, m))
                e = row.error_at(f) if row is not None else None
                ys.append(np.nan if e is None or not e > 0 else 1e3 * e)
            if np.all(np.isnan(ys)):
                continue
            any_error = True
            ax_err.plot(
                x,
                ys,
                marker=markers.get(m, "o"),
                linestyle=styles[j % len(styles)],
                label=f"{100 * f:g} % of its DLCC unknown, {m} motors",
            )
    ax_err.axhline(
        1e3 * e_w, color="crimson", linestyle="--", linewidth=1.2, label=f"e_w = {1e3 * e_w:g} mm"
    )
    if any_error:
        ax_err.set_yscale("log")
    ax_err.set_xticks(x, controllers, rotation=15, fontsize=8)
    ax_err.set_ylabel("max end-effector error [mm]")
    ax_err.set_title("worst error carrying its known-payload DLCC unknown")
    ax_err.legend(fontsize=7)
    fig.suptitle("Controller comparison, dual stage, paper path (B fixed 0.20 m below A)")
    return fig


def _paper_rows(rows: Sequence[ComparisonRow], fractions: Sequence[float]) -> List[Any]:
    """Rows of the paper's results table: the paper's claims beside the study's numbers."""
    by = {(r.variant, r.motors): r for r in rows}
    out: List[Any] = []

    def ran(variant: str, motors: str) -> Optional[ComparisonRow]:
        """The cell's row (None: the settings leave the cell out)."""
        return by.get((variant, motors))

    full = max(fractions)
    for variant in ("sdre", "sdre_integral", "sdre_estimator"):
        r = ran(variant, "ideal")
        if r is None:
            continue
        e, late = r.error_at(full), r.error_at(full, settled=True)
        out.append(
            TableRow(
                "controllers",
                f"{r.controller}: max error carrying {100 * full:g} % of its DLCC "
                f"({_num(r.dlcc_known_kg)} kg) unknown, whole run (t >= {r.settle_time:g} s)",
                "within +-1 mm (Fig. 12)",
                f"{_num(e, 3, 1e3)} ({_num(late, 3, 1e3)})",
                "mm",
                "controller assumes 0 kg; ideal motors; docs/controller-comparison.md",
                e,
            )
        )
    lqr, sdre = ran("lqr", "ideal"), ran("sdre", "ideal")
    half = min(fractions)
    if lqr is not None and sdre is not None:
        out.append(
            TableRow(
                "controllers",
                f"max error LQR / SDRE carrying {100 * half:g} % of the DLCC unknown",
                "SDRE clearly better than LQR (Fig. 7)",
                f"{_num(lqr.error_at(half), 3, 1e3)} / {_num(sdre.error_at(half), 3, 1e3)}",
                "mm",
                "the same static sag: both apply the gain of nearly the same CARE on a slow path",
                sdre.error_at(half),
            )
        )
    ideal, sat = ran("sdre", "ideal"), ran("sdre", "saturating")
    if ideal is not None and sat is not None:
        out.append(
            TableRow(
                "controllers",
                "SDRE DLCC (payload known), ideal -> saturating motors",
                "12.4 -> 11.8 (Figs. 13-14, B moving)",
                f"{_num(ideal.dlcc_known_kg)} -> {_num(sat.dlcc_known_kg)}",
                "kg",
                f"binding: {ideal.binding_known} -> {sat.binding_known}; B fixed here",
                sat.dlcc_known_kg,
            )
        )
    return out


def assemble(s: PaperSettings, out: Mapping[str, Any], c: ComparisonContext) -> StudyResult:
    """The study's rows, figure and tables from the finished jobs."""
    fractions = c.settings.fractions
    rows = _rows(c, out)
    e_w = float(load_robot(ROBOT).limits["max_tracking_error"])
    runs = sum(r.runs for r in rows)
    run_time = sum(r.run_time_s for r in rows)
    searches = {k: v.to_dict() for k, v in out.items() if k.startswith("dlcc/controllers/")}
    data: Dict[str, Any] = {
        "rows": [r.to_dict() for r in rows],
        "searches": searches,
        "path": c.path.describe(),
        "runs": runs,
        "run_time_s": run_time,
    }
    md = (
        "# Controller comparison (dual stage, "
        + c.path.describe()
        + ")\n\n"
        + f"DLCC tolerance {s.tolerance:g} kg (open loop with the payload unknown: "
        + f"{s.tolerance * c.settings.open_loop_scale:g} kg). 'unknown': the controller's "
        + "model assumes 0 kg. Errors: max_t ||p_C - p_C,d|| carrying the fraction of the "
        + "row's known-payload DLCC unknown. "
        + f"{runs} closed-loop runs, {run_time:.0f} s of run time summed over the runs.\n\n"
        + markdown_table(rows, fractions, c.settings.settle_time)
    )
    files = {
        "controllers.md": md,
        "controllers.csv": csv_table(rows, fractions),
    }
    figs = {"controllers_comparison": plot_comparison(rows, fractions, e_w)}
    result = StudyResult(
        "controllers", "Controller comparison", data, _paper_rows(rows, fractions), figs
    )
    result.files.update(files)
    return result
