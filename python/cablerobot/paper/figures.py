"""Figures of the paper's studies (matplotlib, no pyplot: every function returns a new
:class:`matplotlib.figure.Figure`, rendered by the Agg canvas when saved, so nothing here
touches matplotlib's global state or needs a display).

Every function takes simulation results (objects with the attributes of
:class:`cablerobot.SimulationResult`: ``t``, ``X``, ``X_desired``, ``torques``,
``torque_margin``, ``position_error``) and plain numbers.
Axes carry units; a limit is drawn wherever a constraint applies.
"""

from __future__ import annotations

import os
from typing import Any, Mapping, Optional, Protocol, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cablerobot._outputs import atomic_output
from cablerobot.simulation import sample_torque_limits

__all__ = [
    "plot_tracking",
    "plot_torques",
    "plot_rotation_effect",
    "plot_torque_saturation",
    "plot_xy_errors",
    "plot_middle_path_scan",
    "save_figure",
]


class Run(Protocol):
    """What the figures read of a run (a :class:`cablerobot.SimulationResult` has it all)."""

    @property
    def t(self) -> npt.NDArray[np.float64]:
        """Sample times (N,) [s]."""

    @property
    def X(self) -> npt.NDArray[np.float64]:
        """Coordinates per sample (N, n) [m, rad]."""

    @property
    def X_desired(self) -> npt.NDArray[np.float64]:
        """Desired coordinates per sample (N, n) [m, rad]."""

    @property
    def torques(self) -> npt.NDArray[np.float64]:
        """Motor torques per sample (N, m) [N m]."""

    @property
    def torque_margin(self) -> npt.NDArray[np.float64]:
        """Torque-speed envelope minus ``|torque|`` per sample and motor (N, m) [N m]."""

    @property
    def position_error(self) -> npt.NDArray[np.float64]:
        """End-effector position error per sample (N,) [m]."""


#: An RGBA colour.
_Color = Tuple[float, float, float, float]

_LIMIT: dict[str, Any] = dict(color="crimson", linestyle="--", linewidth=1.2)
_STYLES: dict[str, dict[str, Any]] = {
    "open loop": dict(color="tab:gray"),
    "LQR": dict(color="tab:orange"),
    "SDRE": dict(color="tab:blue"),
    "desired": dict(color="black", linestyle=":"),
}
_STYLES["LQR"]["linestyle"] = "--"


def _new(
    nrows: int, ncols: int, width: float, height: float, **kw: Any
) -> Tuple[Figure, npt.NDArray[np.object_]]:
    """A figure and its (nrows, ncols) array of Axes."""
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def save_figure(fig: Figure, path: Union[str, os.PathLike[str]], dpi: int = 120) -> None:
    """Write ``fig`` as PNG (or any format matplotlib knows from the extension), atomically
    (a temporary file renamed onto `path`)."""
    extension = os.path.splitext(os.fspath(path))[1].lstrip(".").lower() or "png"
    with atomic_output(path, "save_figure") as out:
        fig.savefig(out, dpi=dpi, format=extension)


def _position(result: Run, offset: int, desired: bool = False) -> npt.NDArray[np.float64]:
    X = np.asarray(result.X_desired if desired else result.X)
    return X[:, offset : offset + 3]


def _motor_colors(n: int) -> list[_Color]:
    """n distinct colours (tab20, then tab20b) so that 12 motors do not share one."""
    import matplotlib

    cmap = matplotlib.colormaps["tab20" if n <= 20 else "tab20b"]
    return [cmap(i % cmap.N) for i in range(n)]


def _legend_below(ax: Axes, ncol: int = 6, fontsize: int = 7) -> None:
    ax.legend(
        loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=ncol, fontsize=fontsize, frameon=False
    )


def _label_panel(ax: Axes, ylabel: str, label: str) -> None:
    """A panel over time: its axis labels, title, grid and legend below it."""
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(label)
    ax.grid(True, alpha=0.3)
    _legend_below(ax)


def _titled(fig: Figure, title: str) -> Figure:
    """`fig` with the suptitle `title` (none if empty)."""
    if title:
        fig.suptitle(title)
    return fig


def _draw_envelope(ax: Axes, res: Run) -> None:
    """The torque-speed envelope of the tightest motor (and its negative if torques go there)."""
    env_min = _envelope(res).min(axis=1)
    ax.plot(res.t, env_min, label="torque-speed envelope (tightest motor)", **_LIMIT)
    if np.min(res.torques) < 0:
        ax.plot(res.t, -env_min, **_LIMIT)
    else:
        ax.set_ylim(bottom=0.0)


def _envelope(result: Run) -> npt.NDArray[np.float64]:
    """Torque-speed envelope per sample and motor [N m] (Robot.torque_limits, as recorded)."""
    return sample_torque_limits(result)


def plot_tracking(
    runs: Mapping[str, Mapping[str, Run]],
    ee_offsets: Mapping[str, int],
    max_tracking_error: float,
    title: str = "",
) -> Figure:
    """Paths and tracking errors of several controllers on several robots (paper Fig. 7).

    Parameters
    ----------
    runs : mapping
        ``{robot label: {controller label: result}}``.
    ee_offsets : mapping
        ``{robot label: index of the end-effector's x in X}``.
    max_tracking_error : float
        e_w [m], drawn on the error panels.
    """
    fig, axes = _new(len(runs), 2, 11.0, 4.2 * len(runs))
    for row, (robot_label, by_controller) in enumerate(runs.items()):
        off = ee_offsets[robot_label]
        ax_path, ax_err = axes[row]
        first = next(iter(by_controller.values()))
        pd = _position(first, off, desired=True) * 1e3
        ax_path.plot(pd[:, 0], pd[:, 1], label="desired", **_STYLES["desired"])
        for label, res in by_controller.items():
            p = _position(res, off) * 1e3
            style = _STYLES.get(label, {})
            ax_path.plot(p[:, 0], p[:, 1], label=label, linewidth=1.0, **style)
            err = np.maximum(np.asarray(res.position_error) * 1e3, 1e-5)
            ax_err.semilogy(res.t, err, label=label, linewidth=1.0, **style)
        ax_err.axhline(
            max_tracking_error * 1e3, label=f"e_w = {max_tracking_error * 1e3:g} mm", **_LIMIT
        )
        ax_err.set_ylim(bottom=1e-4)
        ax_path.set_aspect("equal", adjustable="datalim")
        ax_path.set_xlabel("x_C [mm]")
        ax_path.set_ylabel("y_C [mm]")
        ax_path.set_title(f"{robot_label}: end-effector path")
        ax_path.legend(fontsize=8, loc="center")
        ax_err.set_xlabel("time [s]")
        ax_err.set_ylabel("position error ||p_C - p_C,d|| [mm]")
        ax_err.set_title(f"{robot_label}: tracking error")
        ax_err.legend(fontsize=8, loc="lower right")
        ax_err.grid(True, which="both", alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def plot_torques(
    runs: Mapping[str, Run],
    title: str = "",
    cable_names: Optional[Mapping[str, Sequence[str]]] = None,
) -> Figure:
    """Motor torques of each run, with the torque-speed envelope of the tightest motor
    (paper Fig. 8).

    Parameters
    ----------
    runs : mapping
        ``{panel label: result}``.
    cable_names : mapping, optional
        ``{panel label: names of the motors}`` for the legend.
    """
    fig, axes = _new(1, len(runs), 6.5 * len(runs), 5.0, sharey=True)
    for ax, (label, res) in zip(axes[0], runs.items(), strict=True):
        tau = np.asarray(res.torques)
        names = (cable_names or {}).get(label) or [f"motor {i + 1}" for i in range(tau.shape[1])]
        for i, color in enumerate(_motor_colors(tau.shape[1])):
            ax.plot(res.t, tau[:, i], linewidth=0.9, color=color, label=names[i])
        _draw_envelope(ax, res)
        _label_panel(ax, "motor torque tau [N m]", label)
    return _titled(fig, title)


def plot_rotation_effect(
    fixed: Run,
    varying: Run,
    fixed_lengths: npt.NDArray[np.float64],
    varying_lengths: npt.NDArray[np.float64],
    ee_offset: int,
    ee_cables: Sequence[int],
    cable_names: Sequence[str],
    title: str = "",
) -> Figure:
    """Fixed vs varying psi_C (paper Fig. 9): (a, b) DOFs of the end-effector, (c, d)
    lengths of the cables attached to it, (e, f) motor torques; left fixed angle, right
    varying angle.

    ``fixed_lengths``, ``varying_lengths`` are the cable lengths of each run (N, m) [m].
    """
    fig, axes = _new(3, 2, 12.5, 12.5, sharex=True)
    runs = (("fixed psi_C", fixed, fixed_lengths), ("varying psi_C", varying, varying_lengths))
    angles = max(
        2.0,
        1.2
        * max(
            np.degrees(np.abs(np.asarray(r.X)[:, ee_offset + 3 : ee_offset + 6])).max()
            for _, r, _ in runs
        ),
    )
    letters = iter("abcdef")
    for col, (label, res, _lengths) in enumerate(runs):
        X = np.asarray(res.X)
        z0 = float(np.asarray(res.X_desired)[0, ee_offset + 2])
        ax = axes[0, col]
        ax.plot(res.t, X[:, ee_offset] * 1e3, label="x_C [mm]")
        ax.plot(res.t, X[:, ee_offset + 1] * 1e3, label="y_C [mm]")
        ax.plot(res.t, (X[:, ee_offset + 2] - z0) * 1e3, label=f"z_C - ({z0:g} m) [mm]")
        ax.set_ylabel("position [mm]")
        ax2 = ax.twinx()
        for k, (name, color) in enumerate(
            (("psi_C", "tab:purple"), ("theta_C", "tab:brown"), ("phi_C", "tab:gray"))
        ):
            ax2.plot(
                res.t,
                np.degrees(X[:, ee_offset + 3 + k]),
                linestyle="-.",
                color=color,
                label=f"{name} [deg]",
            )
        ax2.set_ylim(-angles, angles)
        ax2.set_ylabel("angle [deg]")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(
            h1 + h2,
            l1 + l2,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.04),
            ncol=3,
            fontsize=7,
            frameon=False,
        )
        ax.set_ylim(-60, 60)
        ax.set_title(f"({next(letters)}) {label}: end-effector DOFs")
    for col, (label, res, lengths) in enumerate(runs):
        lengths = np.asarray(lengths)
        ax = axes[1, col]
        for i in ee_cables:
            ax.plot(res.t, lengths[:, i], label=cable_names[i])
        ax.set_ylabel("cable length l [m]")
        ax.set_title(f"({next(letters)}) {label}: cables attached to the end-effector")
        ax.legend(fontsize=7, ncol=3, loc="upper right")
    for col, (label, res, _lengths) in enumerate(runs):
        ax = axes[2, col]
        tau = np.asarray(res.torques)
        for i, rgba in enumerate(_motor_colors(tau.shape[1])):
            ax.plot(res.t, tau[:, i], linewidth=0.9, color=rgba, label=cable_names[i])
        _draw_envelope(ax, res)
        ax.set_ylabel("motor torque tau [N m]")
        ax.set_xlabel("time [s]")
        ax.set_title(f"({next(letters)}) {label}: motor torques")
        _legend_below(ax, ncol=7, fontsize=6)
    for a in axes.ravel():
        a.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def plot_torque_saturation(
    runs: Mapping[str, Run],
    title: str = "",
    cable_names: Optional[Mapping[str, Sequence[str]]] = None,
    binding: Optional[Mapping[str, int]] = None,
) -> Figure:
    """Torque saturation profiles (paper Figs. 10 and 13): each motor's torque as a fraction
    of its torque-speed envelope, ``|tau_i| / (tau_s (1 - |beta_i'| / omega_0))``; 1 = saturated.

    ``binding`` (``{panel label: motor}``) marks the motor that binds the DLCC (default: the
    one closest to saturation).
    """
    fig, axes = _new(1, len(runs), 6.5 * len(runs), 5.0, sharey=True)
    for ax, (label, res) in zip(axes[0], runs.items(), strict=True):
        tau = np.abs(np.asarray(res.torques))
        use = tau / _envelope(res)
        names = (cable_names or {}).get(label) or [f"motor {i + 1}" for i in range(tau.shape[1])]
        worst = (binding or {}).get(label)
        if worst is None:
            worst = int(np.argmax(use.max(axis=0)))
        for i, color in enumerate(_motor_colors(use.shape[1])):
            ax.plot(
                res.t,
                use[:, i],
                linewidth=2.0 if i == worst else 0.8,
                color=color,
                label=names[i] + (" (binding)" if i == worst else ""),
                zorder=3 if i == worst else 2,
            )
        ax.axhline(1.0, label="saturation (torque-speed envelope)", **_LIMIT)
        ax.set_ylim(0.0, 1.1)
        _label_panel(ax, "torque use |tau| / tau_max(speed) [-]", label)
    return _titled(fig, title)


def plot_xy_errors(
    runs: Mapping[str, Run],
    ee_offsets: Mapping[str, int],
    max_tracking_error: float,
    title: str = "",
    symlog: Optional[bool] = None,
) -> Figure:
    """End-effector errors along x and y (paper Figs. 11, 12 and 14), with the +-e_w band.

    Parameters
    ----------
    runs : mapping
        ``{curve label: result}``.
    ee_offsets : mapping
        ``{curve label: index of the end-effector's x in X}``.
    symlog : bool, optional
        Symmetric-log y axis, linear up to the smallest curve's size; None (default) chooses
        it when the curves are much smaller than the band or of very different sizes, so
        that both the errors and the band stay readable.
    """
    fig, axes = _new(1, 2, 12.0, 4.6, sharey=True)
    band = max_tracking_error * 1e3
    errors = {}
    for label, res in runs.items():
        off = ee_offsets[label]
        errors[label] = (
            np.asarray(res.X)[:, off : off + 2] - np.asarray(res.X_desired)[:, off : off + 2]
        ) * 1e3
    peaks = [float(np.abs(e).max()) for e in errors.values()] or [band]
    smallest = max(min(peaks), 1e-12)
    if symlog is None:
        symlog = smallest < 0.05 * band or max(peaks) > 20 * smallest
    for k, axis in enumerate("xy"):
        ax = axes[0, k]
        for label, e in errors.items():
            ax.plot(runs[label].t, e[:, k], linewidth=1.0, label=label)
        ax.axhline(band, label=f"+-e_w = {band:g} mm", **_LIMIT)
        ax.axhline(-band, **_LIMIT)
        if symlog:
            linthresh = min(band, 10.0 ** np.floor(np.log10(smallest / 20.0)))
            ax.set_yscale("symlog", linthresh=linthresh)
            # at most about 5 labelled decades each side, so the labels stay readable
            top = max(band, max(peaks))
            lo_dec, hi_dec = int(np.log10(linthresh)), int(np.ceil(np.log10(top)))
            step = max(1, int(np.ceil((hi_dec - lo_dec) / 5)))
            decades = [10.0**d for d in range(hi_dec, lo_dec - 1, -step)]
            ax.set_yticks(sorted([-d for d in decades] + [0.0] + decades))
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"error {axis}_C - {axis}_C,d [mm]")
        ax.set_title(f"error along {axis}" + (" (symmetric log scale)" if symlog else ""))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    if title:
        fig.suptitle(title)
    return fig


def plot_middle_path_scan(
    scales: Sequence[float],
    heights: Sequence[float],
    capacity: npt.NDArray[np.float64],
    chosen: Tuple[float, float],
    title: str = "",
) -> Figure:
    """Static capacity of the moving-B study's candidate middle-platform paths.

    Parameters
    ----------
    scales, heights : sequences
        ``middle_scale`` values and B's heights z_B [m] scanned.
    capacity : ndarray (len(heights), len(scales))
        Static load capacity along the path [kg] (nan where a tension is not positive).
    chosen : (scale, height)
        The path used for the dynamic search, marked.
    """
    fig, axes = _new(1, 1, 7.0, 4.6)
    ax = axes[0, 0]
    for j, s in enumerate(scales):
        ax.plot(
            np.asarray(heights) * 1e3, capacity[:, j], marker="o", label=f"middle_scale = {s:g}"
        )
    ax.plot([chosen[1] * 1e3], [np.nan], linestyle="none")
    j = list(scales).index(chosen[0])
    i = list(heights).index(chosen[1])
    ax.plot(
        [chosen[1] * 1e3],
        [capacity[i, j]],
        marker="*",
        markersize=16,
        color="crimson",
        linestyle="none",
        label="chosen",
    )
    if not np.all(np.isfinite(capacity)):
        ax.text(
            0.99,
            0.98,
            "missing points: a static tension is not positive even without payload",
            transform=ax.transAxes,
            ha="right",
            va="top",
            fontsize=7,
            color="0.3",
        )
    ax.set_xlabel("height of the middle platform z_B [mm]")
    ax.set_ylabel("static load capacity along the path [kg]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    if title:
        ax.set_title(title)
    return fig
