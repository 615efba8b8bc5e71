"""The report of a study: figures (PNG), ``report.md`` and ``report.json`` in one folder.

Figures: ``metrics.png`` (histogram and ECDF of every metric), ``error_bands.png`` (5/50/95 %
and max bands of the end-effector error over time, when the study stored time series),
``sobol.png`` (first-order and total indices with their 95 % intervals, Saltelli designs),
``feasibility_map.png`` (two-parameter grids: feasible or not at every grid point, coloured
by the tracking error).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any, Dict, List, Tuple

import numpy as np

from cablerobot._outputs import (
    OutputError,
    atomic_output,
    check_output_directory,
    write_file,
)
from cablerobot.model import Robot
from cablerobot.study.analysis import StudyAnalysis, analyze, table
from cablerobot.study.store import load_rows

__all__ = ["Report", "write_report"]

_UNITS = {
    "max_tracking_error": ("mm", 1e3),
    "min_cable_distance": ("mm", 1e3),
    "min_torque_margin": ("N m", 1.0),
    "max_abs_torque": ("N m", 1.0),
    "min_tension": ("N", 1.0),
    "peak_torque_ratio": ("-", 1.0),
    "zero_torque_limit_samples": ("-", 1.0),
    "feasible": ("-", 1.0),
    "dlcc": ("kg", 1.0),
}


@dataclass(frozen=True)
class Report:
    """A written report: its analysis, Markdown text and the files written."""

    analysis: StudyAnalysis
    markdown: str
    files: Tuple[str, ...]


def _unit(metric: str) -> Tuple[str, float]:
    return _UNITS.get(metric, ("", 1.0))


def _atomic_write(path: str, text: str) -> None:
    write_file(path, text, "cablerobot study report")


def _save(figure: Any, path: str) -> None:
    import matplotlib.pyplot as plt

    with atomic_output(path, "cablerobot study report") as out:  # the package's one writer
        figure.savefig(out, format="png", dpi=110)
    plt.close(figure)


def _metrics_figure(frame: Any, metrics: List[str], path: str) -> None:
    import matplotlib.pyplot as plt

    ok = frame[frame["status"] == "ok"]
    cols = min(3, len(metrics))
    rows = math.ceil(len(metrics) / cols)
    figure, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, m in zip(axes.flat, metrics, strict=False):
        unit, scale = _unit(m)
        values = ok[m].to_numpy(dtype=float) * scale
        values = values[np.isfinite(values)]
        if values.size:
            ax.hist(
                values, bins=min(30, max(5, values.size // 5)), color="#8fb3d9", edgecolor="white"
            )
            twin = ax.twinx()
            sorted_values = np.sort(values)
            twin.step(
                sorted_values,
                np.arange(1, values.size + 1) / values.size,
                where="post",
                color="#c0392b",
            )
            twin.set_ylim(0, 1.02)
            twin.set_ylabel("ECDF", color="#c0392b")
        ax.set_xlabel(f"{m} [{unit}]")
        ax.set_ylabel("runs")
    for ax in list(axes.flat)[len(metrics) :]:
        ax.set_visible(False)
    figure.suptitle(f"{len(ok)} successful runs: histograms (bars) and ECDFs (lines)")
    figure.tight_layout()
    _save(figure, path)


def _accuracy_limit(canonical: Dict[str, Any]) -> Any:
    """The study's tracking-error bound e_w [m] if its constraints apply it, else None."""
    constraints = canonical["run"]["constraints"]
    if "accuracy" not in constraints["apply"]:
        return None
    if "max_tracking_error" in constraints:
        return float(constraints["max_tracking_error"])
    if not canonical["run"]["robot_toml"]:
        return None

    return float(Robot.from_toml(canonical["run"]["robot_toml"]).limits["max_tracking_error"])


def _error_bands(db: str, frame: Any, path: str, limit: Any = None) -> bool:
    import matplotlib.pyplot as plt

    series_dir = db + ".series"
    ok = frame[(frame["status"] == "ok") & frame["series"].notna()]
    if not len(ok):
        return False
    curves = []
    t_ref = None
    for name in ok["series"].drop_duplicates():
        with np.load(os.path.join(series_dir, str(name))) as data:
            t, e = np.array(data["t"]), np.array(data["position_error"])
        if t_ref is None or len(t) > len(t_ref):
            t_ref = t
        curves.append((t, e))
    assert t_ref is not None
    E = np.vstack([np.interp(t_ref, t, e, right=np.nan) for t, e in curves]) * 1e3
    figure, ax = plt.subplots(figsize=(7, 3.8))
    lo, mid, hi = np.nanpercentile(E, [5, 50, 95], axis=0)
    ax.fill_between(t_ref, lo, hi, color="#8fb3d9", alpha=0.7, label="5-95 %")
    ax.plot(t_ref, mid, color="#1f4e79", label="median")
    ax.plot(t_ref, np.nanmax(E, axis=0), color="#c0392b", lw=0.8, label="max")
    if limit is not None:
        ax.axhline(limit * 1e3, color="black", ls="--", lw=0.8, label=f"e_w = {limit * 1e3:g} mm")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("end-effector error [mm]")
    ax.set_title(f"tracking error over time, {E.shape[0]} runs")
    ax.legend(loc="center right")
    figure.tight_layout()
    _save(figure, path)
    return True


def _sobol_figure(analysis: StudyAnalysis, path: str) -> None:
    import matplotlib.pyplot as plt

    results = analysis.sobol[:4]
    figure, axes = plt.subplots(1, len(results), figsize=(4.6 * len(results), 3.6), squeeze=False)
    for ax, s in zip(axes.flat, results, strict=False):
        x = np.arange(len(s.names))
        ax.bar(
            x - 0.2, s.S1, 0.4, yerr=s.S1_conf, label="first order S1", color="#8fb3d9", capsize=3
        )
        ax.bar(x + 0.2, s.ST, 0.4, yerr=s.ST_conf, label="total ST", color="#1f4e79", capsize=3)
        ax.set_xticks(x)
        ax.set_xticklabels(s.names, rotation=30, ha="right", fontsize=8)
        ax.set_title(s.metric)
        ax.axhline(0, color="black", lw=0.5)
    axes.flat[0].legend()
    figure.suptitle("Sobol' indices with 95 % bootstrap intervals")
    figure.tight_layout()
    _save(figure, path)


def _feasibility_map(frame: Any, names: Tuple[str, ...], path: str) -> None:
    import matplotlib.pyplot as plt

    a, b = names
    figure, ax = plt.subplots(figsize=(6, 4.6))
    ok = frame[frame["status"] == "ok"]
    feasible = ok["feasible"] == 1.0
    colour_metric = "max_tracking_error" if "max_tracking_error" in ok else None
    if colour_metric:
        sc = ax.scatter(ok[a], ok[b], c=ok[colour_metric] * 1e3, cmap="viridis", s=90, marker="s")
        figure.colorbar(sc, ax=ax, label="max tracking error [mm]")
    ax.scatter(
        ok[a][~feasible], ok[b][~feasible], marker="x", color="red", s=60, label="infeasible"
    )
    ax.scatter(
        ok[a][feasible],
        ok[b][feasible],
        marker="o",
        facecolors="none",
        edgecolors="#00cc44",
        s=30,
        label="feasible",
    )
    failed = frame[frame["status"] == "failed"]
    if len(failed):
        ax.scatter(failed[a], failed[b], marker="*", color="black", s=80, label="run failed")
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.set_title("feasibility over the grid")
    ax.legend(fontsize=8, loc="best")
    figure.tight_layout()
    _save(figure, path)


def _fmt(value: float, scale: float = 1.0) -> str:
    if not math.isfinite(value):
        return str(value)
    return f"{value * scale:.4g}"


def _markdown(analysis: StudyAnalysis, figures: List[str]) -> str:
    a = analysis
    lines = [f"# Study '{a.name}'", ""]
    lines.append(
        f"Design: {a.design['type']}"
        + (f", N = {a.design['n']}, seed {a.design['seed']}" if "n" in a.design else "")
        + f"; {a.total} runs, {a.done} finished, {a.failed} failed. Study id `{a.study_id[:12]}`."
    )
    lines.append("")
    if a.feasibility is not None:
        p = a.feasibility
        lines.append(
            f"**Probability that every constraint holds: {p.estimate:.3f}** ({p.successes} of "
            f"{p.trials} successful runs; exact Clopper-Pearson {p.confidence:.0%} interval "
            f"[{p.low:.3f}, {p.high:.3f}])."
        )
        lines.append("")
    lines += [
        "| metric | unit | runs | 5 % | 50 % | 95 % | 99 % | max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for m in a.metrics:
        unit, scale = _unit(m.name)
        lines.append(
            f"| {m.name} | {unit} | {m.count} | "
            + " | ".join(_fmt(v, scale) for _, v in m.percentiles)
            + f" | {_fmt(m.maximum, scale)} |"
        )
    lines.append("")
    for m in a.metrics:
        if m.nonfinite:
            lines.append(
                f"{m.name}: {m.nonfinite} successful runs have an infinite value; the row "
                f"above is over the {m.count} finite values."
            )
    if a.zero_limit_runs:
        shown = ", ".join(str(i) for i in a.zero_limit_runs[:20])
        more = f" and {len(a.zero_limit_runs) - 20} more" if len(a.zero_limit_runs) > 20 else ""
        lines.append(
            f"{len(a.zero_limit_runs)} runs reached a torque limit of zero (a motor at or above "
            f"its free speed; peak_torque_ratio is over the other samples): runs {shown}{more}."
        )
    if any(m.nonfinite for m in a.metrics) or a.zero_limit_runs:
        lines.append("")
    if a.sobol:
        lines += ["## Sobol' indices (95 % bootstrap intervals)", ""]
        for s in a.sobol:
            lines += [f"**{s.metric}**", ""]
            if s.warning:
                lines += [f"SALib: {s.warning}", ""]
            lines += ["| parameter | S1 | ST |", "|---|---|---|"]
            for i, n in enumerate(s.names):
                lines.append(
                    f"| {n} | {s.S1[i]:.3f} +- {s.S1_conf[i]:.3f} | {s.ST[i]:.3f} +- {s.ST_conf[i]:.3f} |"
                )
            lines.append("")
    elif a.sobol_note:
        lines += [a.sobol_note, ""]
    if a.failures:
        lines += [
            f"## Failed runs ({len(a.failures)})",
            "",
            "| index | parameters | error |",
            "|---|---|---|",
        ]
        for f in a.failures[:50]:
            params = ", ".join(f"{k} = {v:.4g}" for k, v in f.params.items())
            lines.append(f"| {f.index} | {params} | {f.error.splitlines()[0][:200]} |")
        if len(a.failures) > 50:
            lines.append(f"| ... | {len(a.failures) - 50} more in report.json | |")
        lines.append("")
    for name in figures:
        lines += [f"![{name}]({name})", ""]
    return "\n".join(lines)


def _json_ready(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    return value


def write_report(db: str, out: str) -> Report:
    """Analyses the study in ``db`` and writes the figures, report.md and report.json to
    folder ``out`` (created). Every file is written atomically."""
    check_output_directory(out, "study report --out")
    frame = table(db)  # the database is read (and checked) before anything is written
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as error:
        raise OutputError(
            f"study report --out fails: cannot write '{out}' ({error.strerror})"
        ) from None
    analysis = analyze(db, frame)
    figures: List[str] = []
    metrics = [m.name for m in analysis.metrics]
    if metrics:
        _metrics_figure(frame, metrics, os.path.join(out, "metrics.png"))
        figures.append("metrics.png")

    canonical = json.loads(load_rows(db)[0]["study"])
    limit = _accuracy_limit(canonical)
    if _error_bands(db, frame, os.path.join(out, "error_bands.png"), limit):
        figures.append("error_bands.png")
    if analysis.sobol:
        _sobol_figure(analysis, os.path.join(out, "sobol.png"))
        figures.append("sobol.png")
    if analysis.design["type"] == "grid" and len(analysis.parameters) == 2 and "feasible" in frame:
        _feasibility_map(frame, analysis.parameters, os.path.join(out, "feasibility_map.png"))
        figures.append("feasibility_map.png")
    markdown = _markdown(analysis, figures)
    _atomic_write(os.path.join(out, "report.md"), markdown + "\n")
    data: Dict[str, Any] = _json_ready(analysis.to_dict())
    data["figures"] = figures
    _atomic_write(os.path.join(out, "report.json"), json.dumps(data, indent=1) + "\n")
    files = tuple(os.path.join(out, f) for f in figures + ["report.md", "report.json"])
    return Report(analysis, markdown, files)
