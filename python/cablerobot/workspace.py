"""Workspace and capacity maps (docs/workspace.md).

For a grid of poses of one body (the others at their home poses) the C++ core classifies
each pose as wrench-feasible (every wrench of a set — gravity with a payload range, plus
optional boxes of accelerations and external wrenches — can be produced with tensions within
``[T_min, T_max]``), wrench-closure (the cables alone can produce every wrench) and
interference-free (no two cable segments closer than ``d_min``), and computes the static
payload capacity, in parallel over the poses. :func:`slice_map` makes a 2-D slice,
:func:`plot_slice` draws it with contours of the capacity, and ``cablerobot workspace`` does
both from the command line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from cablerobot._outputs import atomic_output, atomic_text

from . import _core

__all__ = ["WorkspaceMap", "analyse_poses", "slice_map", "plot_slice", "COORDINATES"]

COORDINATES = ("x", "y", "z", "psi", "theta", "phi")
MAX_POSES = 4_000_000


@dataclass(frozen=True)
class PoseAnalysis:
    """Per-pose arrays (N): 0/1 flags, capacity [kg], clearance [m], binding cable (-1)."""

    wrench_feasible: np.ndarray
    wrench_closure: np.ndarray
    interference_free: np.ndarray
    valid: np.ndarray
    capacity: np.ndarray
    min_cable_distance: np.ndarray
    binding_cable: np.ndarray
    vertices: int


@dataclass(frozen=True)
class WorkspaceMap:
    """A 2-D slice: ``axes`` are the two varied coordinates of ``body``; arrays are
    (len(values[1]), len(values[0])) so that ``plt.contour(values[0], values[1], a)`` works."""

    robot: str
    body: str
    axes: Tuple[str, str]
    values: Tuple[np.ndarray, np.ndarray]
    fixed: Dict[str, float]
    payload_range: Tuple[float, float]
    analysis: PoseAnalysis = field(repr=False)

    def grid(self, name: str) -> np.ndarray:
        """One of the PoseAnalysis arrays on the grid."""
        a = np.asarray(getattr(self.analysis, name))
        return a.reshape(len(self.values[1]), len(self.values[0]))

    def save_npz(self, path: str) -> None:
        """Write the grids and axes (atomically: temporary file, then rename)."""
        arrays: Dict[str, Any] = {
            name: self.grid(name)
            for name in (
                "wrench_feasible",
                "wrench_closure",
                "interference_free",
                "valid",
                "capacity",
                "min_cable_distance",
                "binding_cable",
            )
        }
        arrays[self.axes[0]] = self.values[0]
        arrays[self.axes[1]] = self.values[1]
        _atomic_write(path, lambda f: np.savez(f, **arrays))


def _atomic_write(path: str, write: Any, mode: str = "wb") -> None:
    """`write(file)` through the package's atomic writer (the umask's mode, OutputError)."""
    if mode == "w":
        with atomic_text(path, "workspace") as text:
            write(text)
    else:
        with atomic_output(path, "workspace") as raw:
            write(raw)


def _core_robot(robot: Any) -> Any:
    return getattr(robot, "core", robot)


def analyse_poses(
    robot: Any,
    poses: Any,
    *,
    payload_range: Tuple[float, float] = (0.0, 0.0),
    body: Optional[int] = None,
    acceleration_box: Optional[Sequence[float]] = None,
    wrench_box: Optional[Sequence[float]] = None,
    method: Optional[str] = None,
    capacity: bool = True,
    capacity_max: float = 1000.0,
    capacity_tolerance: float = 1e-3,
    threads: int = 0,
) -> PoseAnalysis:
    """Analyse every row of ``poses`` (N x n). See the module docstring."""
    core = _core_robot(robot)
    P = np.asarray(poses, dtype=float)
    if P.ndim != 2 or P.shape[1] != core.num_coordinates:
        raise ValueError(
            f"analyse_poses: poses must have shape (N, {core.num_coordinates}), got {P.shape}"
        )
    if P.shape[0] > MAX_POSES:
        raise ValueError(f"analyse_poses: at most {MAX_POSES} poses, got {P.shape[0]}")
    r = _core.analyse_workspace(
        core,
        P,
        float(payload_range[0]),
        float(payload_range[1]),
        -1 if body is None else int(body),
        np.zeros(6) if acceleration_box is None else np.asarray(acceleration_box, dtype=float),
        np.zeros(6) if wrench_box is None else np.asarray(wrench_box, dtype=float),
        method or "",
        bool(capacity),
        float(capacity_max),
        float(capacity_tolerance),
        int(threads),
    )
    return PoseAnalysis(
        wrench_feasible=np.asarray(r["wrench_feasible"]),
        wrench_closure=np.asarray(r["wrench_closure"]),
        interference_free=np.asarray(r["interference_free"]),
        valid=np.asarray(r["valid"]),
        capacity=np.asarray(r["capacity"], dtype=float),
        min_cable_distance=np.asarray(r["min_cable_distance"], dtype=float),
        binding_cable=np.asarray(r["binding_cable"]),
        vertices=int(r["vertices"]),
    )


def slice_map(
    robot: Any,
    fixed: Mapping[str, float],
    ranges: Mapping[str, Tuple[float, float]],
    *,
    body: Optional[str] = None,
    resolution: int = 41,
    **analysis: Any,
) -> WorkspaceMap:
    """A 2-D slice: the two coordinates in ``ranges`` vary over ``resolution`` points each,
    the ones in ``fixed`` are set, the others (and the other bodies) stay at home."""
    core = _core_robot(robot)
    names = list(core.body_names)
    b = int(core.payload_body) if body is None else _body_index(names, body)
    if len(ranges) != 2:
        raise ValueError(f"slice_map: expected two varied coordinates, got {list(ranges)}")
    if not (2 <= int(resolution) <= 2000):
        raise ValueError(f"slice_map: resolution must be in [2, 2000], got {resolution}")
    home = np.asarray(core.home, dtype=float)
    X0 = home.copy()
    for name, value in fixed.items():
        X0[6 * b + _coordinate(name)] = float(value)
    (a0, (lo0, hi0)), (a1, (lo1, hi1)) = list(ranges.items())
    for name, lo, hi in ((a0, lo0, hi0), (a1, lo1, hi1)):
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ValueError(
                f"slice_map: range of {name} must be finite with lo < hi, got {lo}, {hi}"
            )
    if a0 in fixed or a1 in fixed or a0 == a1:
        raise ValueError("slice_map: a coordinate cannot be both fixed and varied, or varied twice")
    v0 = np.linspace(lo0, hi0, int(resolution))
    v1 = np.linspace(lo1, hi1, int(resolution))
    G0, G1 = np.meshgrid(v0, v1)
    poses = np.tile(X0, (G0.size, 1))
    poses[:, 6 * b + _coordinate(a0)] = G0.ravel()
    poses[:, 6 * b + _coordinate(a1)] = G1.ravel()
    result = analyse_poses(robot, poses, **analysis)
    full_fixed = {c: float(X0[6 * b + i]) for i, c in enumerate(COORDINATES) if c not in (a0, a1)}
    pr = analysis.get("payload_range", (0.0, 0.0))
    return WorkspaceMap(
        robot=str(core.name),
        body=names[b],
        axes=(a0, a1),
        values=(v0, v1),
        fixed=full_fixed,
        payload_range=(float(pr[0]), float(pr[1])),
        analysis=result,
    )


def _coordinate(name: str) -> int:
    if name not in COORDINATES:
        raise ValueError(f"unknown coordinate {name!r}; expected one of {', '.join(COORDINATES)}")
    return COORDINATES.index(name)


def _body_index(names: Sequence[str], body: str) -> int:
    if body not in names:
        raise ValueError(f"unknown body {body!r}; the robot's bodies are {', '.join(names)}")
    return list(names).index(body)


def plot_slice(wmap: WorkspaceMap, path: str, *, title: Optional[str] = None) -> None:
    """PNG of the slice: wrench-feasible poses shaded, capacity contours [kg], cable
    interference hatched, anchors' projection not drawn (they may be far outside)."""
    from matplotlib.figure import Figure

    x, y = wmap.values
    feasible = wmap.grid("wrench_feasible").astype(float)
    valid = wmap.grid("valid").astype(bool)
    capacity = np.where(valid, wmap.grid("capacity"), np.nan)
    interfere = (wmap.grid("interference_free") == 0) & valid
    fig = Figure(figsize=(6.4, 5.2), layout="constrained")
    ax = fig.subplots()
    ax.contourf(x, y, feasible, levels=[0.5, 1.5], colors=["#cfe8cf"])
    if np.any(np.isfinite(capacity)) and np.nanmax(capacity) > 0:
        cs = ax.contour(x, y, capacity, levels=8, cmap="viridis")
        ax.clabel(cs, fmt="%.3g kg", fontsize=7)
    if interfere.any():
        ax.contourf(
            x, y, interfere.astype(float), levels=[0.5, 1.5], hatches=["////"], colors="none"
        )
    ax.contour(x, y, feasible, levels=[0.5], colors="k", linewidths=1.2)
    ax.set_xlabel(f"{wmap.axes[0]} of {wmap.body} [{'m' if wmap.axes[0] in 'xyz' else 'rad'}]")
    ax.set_ylabel(f"{wmap.axes[1]} of {wmap.body} [{'m' if wmap.axes[1] in 'xyz' else 'rad'}]")
    ax.set_aspect("equal" if all(a in ("x", "y", "z") for a in wmap.axes) else "auto")
    fixed = ", ".join(f"{k} = {v:.3g}" for k, v in wmap.fixed.items())
    payload = wmap.payload_range
    ax.set_title(
        title
        or f"{wmap.robot}: wrench-feasible (shaded, payload {payload[0]:g}-{payload[1]:g} kg), "
        f"static capacity [kg]\n{fixed}",
        fontsize=8,
    )
    _atomic_write(path, lambda f: fig.savefig(f, dpi=120, format="png"))


def default_ranges(robot: Any, body: int, axes: Sequence[str]) -> Dict[str, Tuple[float, float]]:
    """Ranges of the varied translations: the ground anchors' bounding box (orientation
    coordinates: +-0.5 rad around home)."""
    core = _core_robot(robot)
    ground = [
        np.asarray(p, dtype=float)
        for route in core.cable_points(core.home)
        for p in np.asarray(route).T[:1]
    ]
    pts = np.array(ground)
    home = np.asarray(core.home, dtype=float)
    out: Dict[str, Tuple[float, float]] = {}
    for a in axes:
        i = _coordinate(a)
        if i < 3 and pts.size:
            lo, hi = float(pts[:, i].min()), float(pts[:, i].max())
            if hi - lo < 1e-9:
                lo, hi = home[6 * body + i] - 1.0, home[6 * body + i] + 1.0
            out[a] = (lo, hi)
        else:
            out[a] = (home[6 * body + i] - 0.5, home[6 * body + i] + 0.5)
    return out
