"""Animations of saved runs: the robot moving in 3D with its cables coloured by tension, the
tracking error and the torque margins beside it, a time stamp. MP4 through ffmpeg (Debian's
``ffmpeg``), GIF through Pillow (matplotlib's dependency, no ffmpeg needed).

>>> import cablerobot
>>> from cablerobot import viz
>>> robot = cablerobot.load_robot("dual_stage")
>>> result = cablerobot.simulate(robot, cablerobot.paper_path(), duration=0.02, output_dt=0.01)
>>> fig = viz.run_frame_figure(viz.run_samples(result, robot), robot, index=-1)
>>> len(fig.axes)
4
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np
from matplotlib.colors import Colormap, Normalize
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D

from cablerobot.model import Robot
from cablerobot.viz.runs import RunSamples
from cablerobot.viz.scene import SceneLayout, robot_limit
from cablerobot.viz.static import (
    SceneArtists,
    check_dpi,
    draw_scene,
    legend_handles,
    plain_text,
    set_scene_limits,
    tension_colormap,
    tension_norm,
    update_scene,
)

__all__ = ["frame_indices", "run_frame_figure", "animate", "MAX_FRAMES", "AnimationInfo"]

#: The most frames one animation may have (a bound on what arguments can ask for).
MAX_FRAMES = 20000


def frame_indices(
    t: np.ndarray,
    fps: float = 20.0,
    speed: float = 1.0,
    start: Optional[float] = None,
    end: Optional[float] = None,
) -> np.ndarray:
    """Sample indices of the frames: frame k shows the last sample at or before
    ``start + k * speed / fps`` (``speed`` = simulated seconds per second of video), for
    ``k`` from 0 to ``floor((end - start) * fps / speed)``.

    Raises
    ------
    ValueError
        For non-positive fps or speed, a window outside the run, or more than
        :data:`MAX_FRAMES` frames.
    """
    t = np.asarray(t, dtype=float)
    for name, value in (("fps", fps), ("speed", speed)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"animate fails: {name} must be a finite number > 0, got {value!r}")
    t0 = float(t[0]) if start is None else float(start)
    t1 = float(t[-1]) if end is None else float(end)
    if not (t[0] - 1e-12 <= t0 <= t1 <= t[-1] + 1e-12):
        raise ValueError(
            f"animate fails: the window [{t0:g}, {t1:g}] s must lie inside the run "
            f"[{t[0]:g}, {t[-1]:g}] s with start <= end"
        )
    count = int(math.floor((t1 - t0) * fps / speed + 1e-9)) + 1
    if count > MAX_FRAMES:
        raise ValueError(
            f"animate fails: {count} frames (run of {t1 - t0:g} s at {fps:g} fps and speed "
            f"{speed:g}); at most {MAX_FRAMES}: raise --speed or lower --fps"
        )
    times = t0 + np.arange(count) * (speed / fps)
    # The last sample at or before each frame time (a tiny tolerance for rounding).
    index = np.searchsorted(t, times + 1e-9 * max(1.0, abs(t1)), side="right") - 1
    return np.clip(index, 0, len(t) - 1)


@dataclass
class _RunPanels:
    fig: Figure
    art: SceneArtists
    layout: SceneLayout
    norm: Normalize
    cmap: Colormap
    run: RunSamples
    update: Callable[[int], None]


def _panels(run: RunSamples, robot: Robot, width: float, height: float, dpi: float) -> _RunPanels:
    """The figure and its update, made with '$' in names shown as written, for at most
    MAX_PIXELS pixels a frame (ValueError otherwise)."""
    check_dpi("animate", dpi, width, height)
    with plain_text():
        return _make_panels(run, robot, width, height, dpi)


def _make_panels(
    run: RunSamples, robot: Robot, width: float, height: float, dpi: float
) -> _RunPanels:
    layout = SceneLayout(robot)
    cmap = tension_colormap()
    norm = tension_norm(run.tensions.ravel())
    fig = Figure(figsize=(width, height), dpi=dpi)
    # Fixed positions (figure fractions): the 3D view on the left with its colour bar, the
    # tracking error and the torque margins on the right.
    ax3d: Axes3D = fig.add_axes((-0.02, 0.08, 0.6, 0.88), projection="3d")
    cax = fig.add_axes((0.6, 0.22, 0.012, 0.6))
    ax_err = fig.add_axes((0.72, 0.6, 0.265, 0.3))
    ax_margin = fig.add_axes((0.72, 0.19, 0.265, 0.3))

    def scene_at(k: int) -> Any:
        return layout.scene(
            run.X[k],
            run.tensions[k],
            run.torques[k],
            run.torque_limits[k],
            time=float(run.t[k]),
        )

    first = scene_at(0)
    art = draw_scene(ax3d, first, norm, cmap, labels=True)
    # Limits over the whole run (every waypoint at up to 50 samples), fixed for all frames.
    picks = np.unique(np.linspace(0, len(run.t) - 1, min(len(run.t), 50)).astype(int))
    points = np.vstack([np.vstack(robot.cable_points(run.X[k])) for k in picks])
    set_scene_limits(ax3d, points, "iso", zoom=1.1)
    ee = robot.end_effector
    desired = run.X_desired[:, 6 * ee : 6 * ee + 3]
    actual = run.X[:, 6 * ee : 6 * ee + 3]
    ax3d.plot(*desired.T, color="black", linestyle=":", linewidth=1.0, zorder=7)
    trail: Any
    (trail,) = ax3d.plot(*actual[:1].T, color="tab:red", linewidth=1.2, zorder=7)
    stamp = ax3d.text2D(0.02, 0.96, "", transform=ax3d.transAxes, fontsize=11, family="monospace")
    fig.colorbar(_mappable(norm, cmap), cax=cax, label="cable tension [N]")

    # Tracking error.
    e_w = robot_limit(robot, "max_tracking_error")
    err_mm = run.position_error * 1e3
    ax_err.plot(run.t, err_mm, color="tab:blue", linewidth=1.2)
    top = float(np.max(err_mm)) if err_mm.size else 1.0
    if top >= 0.2 * e_w * 1e3:
        ax_err.axhline(e_w * 1e3, color="crimson", linestyle="--", linewidth=1.0)
        ax_err.text(
            run.t[0],
            e_w * 1e3,
            f" e_w = {e_w * 1e3:g} mm",
            color="crimson",
            fontsize=7,
            va="bottom",
        )
        top = max(top, e_w * 1e3)
    else:
        ax_err.set_title(
            f"(accuracy bound e_w = {e_w * 1e3:g} mm, off the scale)", fontsize=7, loc="right"
        )
    ax_err.set_ylim(0.0, 1.1 * top if top > 0 else 1e-6)
    ax_err.set_xlim(run.t[0], run.t[-1] if run.t[-1] > run.t[0] else run.t[0] + 1e-3)
    ax_err.set_xlabel("t [s]", fontsize=8)
    ax_err.set_ylabel("position error [mm]", fontsize=8)
    ax_err.tick_params(labelsize=7)
    ax_err.grid(alpha=0.3)
    cursor = ax_err.axvline(run.t[0], color="black", linewidth=0.8)
    (dot,) = ax_err.plot([run.t[0]], [err_mm[0]], "o", color="tab:blue", markersize=5)

    # Torque margins at the current sample, and the worst of the whole run.
    m = robot.num_cables
    margins = run.torque_margin
    bars = ax_margin.bar(np.arange(m), margins[0], color="tab:green", width=0.7)
    ax_margin.plot(
        np.arange(m),
        margins.min(axis=0),
        linestyle="none",
        marker="_",
        markersize=12,
        color="black",
    )
    lo = min(0.0, float(margins.min()))
    hi = max(float(margins.max()), 1e-9)
    ax_margin.set_ylim(lo - 0.08 * (hi - lo), hi + 0.08 * (hi - lo))
    ax_margin.axhline(0.0, color="crimson", linestyle="--", linewidth=1.0)
    ax_margin.set_xticks(np.arange(m))
    ax_margin.set_xticklabels(robot.cable_names, rotation=60, fontsize=6)
    ax_margin.set_ylabel("torque margin [N m]", fontsize=8)
    ax_margin.tick_params(axis="y", labelsize=7)
    ax_margin.set_title(
        "bars: now; black ticks: worst of the run; < 0: over the envelope", fontsize=7
    )
    fig.suptitle(run.label, fontsize=10, y=0.985)
    fig.legend(handles=legend_handles(), loc="lower center", ncol=6, fontsize=7, frameon=False)
    status = fig.text(0.01, 0.085, "", fontsize=7)
    t_end = float(run.t[-1])

    def update(k: int) -> None:
        scene = scene_at(k)
        update_scene(art, scene, norm, cmap)
        trail.set_data_3d(*actual[: k + 1].T)
        stamp.set_text(f"t = {run.t[k]:7.3f} s / {t_end:.3f} s")
        cursor.set_xdata([run.t[k], run.t[k]])
        dot.set_data([run.t[k]], [err_mm[k]])
        for bar, value in zip(bars, margins[k], strict=True):
            bar.set_height(value)
            bar.set_color("tab:green" if value >= 0 else "crimson")
        status.set_text(scene.describe_status())

    update(0)
    return _RunPanels(fig, art, layout, norm, cmap, run, update)


def _mappable(norm: Normalize, cmap: Colormap) -> Any:
    from matplotlib.cm import ScalarMappable

    return ScalarMappable(norm=norm, cmap=cmap)


def run_frame_figure(
    run: RunSamples,
    robot: Robot,
    index: int = 0,
    width: float = 11.0,
    height: float = 5.6,
    dpi: float = 100.0,
) -> Figure:
    """One frame of :func:`animate` as a figure: the robot at sample `index` of the run.

    Parameters
    ----------
    run : RunSamples
        From :func:`cablerobot.viz.runs.run_samples` or :func:`cablerobot.viz.runs.load_run`.
    robot : Robot
        The run's robot.
    index : int
        Sample index (negative counts from the end).

    Returns
    -------
    matplotlib.figure.Figure
        Axes: the 3D view, the colour bar, the tracking error, the torque margins.
    """
    size = len(run.t)
    if not -size <= index < size:
        raise ValueError(f"run_frame_figure fails: index {index} outside the run's {size} samples")
    panels = _panels(run, robot, width, height, dpi)
    panels.update(index % size)
    return panels.fig


@dataclass(frozen=True)
class AnimationInfo:
    """What :func:`animate` wrote: the file, its number of frames, size in pixels, fps."""

    path: str
    frames: int
    width: int
    height: int
    fps: float


def _temporary(path: str) -> str:
    root, ext = os.path.splitext(path)
    return f"{root}.partial-{os.getpid()}{ext}"


def animate(
    run: RunSamples,
    robot: Robot,
    out: str,
    fps: float = 20.0,
    speed: float = 1.0,
    start: Optional[float] = None,
    end: Optional[float] = None,
    width: float = 11.0,
    height: float = 5.6,
    dpi: float = 100.0,
    progress: bool = False,
) -> AnimationInfo:
    """Writes an animation of `run` to `out` (``.mp4`` with ffmpeg, ``.gif`` without).

    Frames: :func:`frame_indices` (`fps` frames per second of video, `speed` simulated
    seconds per second of video, the window [`start`, `end`] s). The file appears only when
    complete (written under a temporary name, then renamed). Ctrl-C stops between frames.

    Parameters
    ----------
    progress : bool
        Show a tqdm progress bar on stderr.

    Returns
    -------
    AnimationInfo

    Raises
    ------
    ValueError
        An unknown extension, bad fps/speed/window, or a pixel size that is not even (MP4).
    RuntimeError
        No ffmpeg for an MP4, or ffmpeg failed.
    """
    from matplotlib.animation import FFMpegWriter, PillowWriter
    from tqdm import tqdm

    ext = os.path.splitext(out)[1].lower()
    if ext not in (".mp4", ".gif"):
        raise ValueError(f"animate fails: --out must end in .mp4 or .gif, got {out!r}")
    check_dpi("animate", dpi, width, height)
    pixels = (int(round(width * dpi)), int(round(height * dpi)))
    if ext == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise RuntimeError(
                "animate fails: an MP4 needs ffmpeg (Debian package 'ffmpeg', installed by "
                "scripts/setup.sh); write a .gif instead, which does not"
            )
        if pixels[0] % 2 or pixels[1] % 2:
            raise ValueError(f"animate fails: an MP4 needs even pixel sizes, got {pixels}")
    indices = frame_indices(run.t, fps, speed, start, end)
    panels = _panels(run, robot, width, height, dpi)
    writer: Any
    if ext == ".mp4":
        # fps may be fractional (ffmpeg and Pillow take any rate; the stubs say int)
        writer = FFMpegWriter(
            fps=fps,  # type: ignore[arg-type]
            codec="libx264",
            extra_args=["-pix_fmt", "yuv420p"],
        )
    else:
        writer = PillowWriter(fps=fps)  # type: ignore[arg-type]
    temporary = _temporary(out)
    bar = tqdm(
        total=len(indices),
        unit="frame",
        desc=os.path.basename(out),
        disable=not progress,
        file=sys.stderr,
        leave=False,
    )
    try:
        with writer.saving(panels.fig, temporary, dpi):
            for k in indices:
                panels.update(int(k))
                writer.grab_frame()
                bar.update(1)
        os.replace(temporary, out)
    except (OSError, subprocess.CalledProcessError) as error:
        raise RuntimeError(f"animate fails: writing {out} failed ({error})") from error
    finally:
        bar.close()
        if os.path.exists(temporary):
            os.remove(temporary)
    return AnimationInfo(out, len(indices), pixels[0], pixels[1], float(fps))
