"""Interactive, self-contained HTML pages of a robot and of a run, with plotly.

Why plotly: it is a well-kept library (plotly.py and plotly.js, MIT, released every few
weeks) whose 3D scenes rotate and zoom with the mouse, show a hover label per trace, and
animate with a time slider from pre-computed frames; and ``write_html(include_plotlyjs=True)``
puts the whole of plotly.js inside the file, so a page opens without a network. The figures
are ordinary ``plotly.graph_objects.Figure`` objects, which notebooks display as they are.

>>> import cablerobot
>>> from cablerobot import viz
>>> fig = viz.robot_page(cablerobot.load_robot("single_stage"))
>>> sorted({trace.type for trace in fig.data})
['mesh3d', 'scatter3d']
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Optional

import numpy as np
import numpy.typing as npt
from matplotlib.colors import Colormap, Normalize, to_hex

from cablerobot._outputs import atomic_text
from cablerobot.model import Robot
from cablerobot.viz.runs import RunSamples
from cablerobot.viz.scene import (
    STATUS_OVER_LIMIT,
    STATUS_SLACK,
    STATUS_UNKNOWN,
    RobotScene,
    SceneLayout,
)
from cablerobot.viz.static import (
    BODY_COLORS,
    CONTACT_COLOR,
    GROUND_COLOR,
    SLACK_COLOR,
    tension_colormap,
    tension_norm,
)

__all__ = ["robot_page", "run_page", "write_html"]

_HOVER = (
    "<b>%{customdata[0]}</b><br>tension %{customdata[1]:.3f} N<br>length %{customdata[2]:.4f} m"
    "<br>torque %{customdata[3]:.4f} N m (limit %{customdata[4]:.4f})<br>%{customdata[5]}"
    "<extra></extra>"
)


def _go() -> Any:
    try:
        import plotly.graph_objects as go
    except ImportError:  # pragma: no cover - plotly is a dependency
        raise RuntimeError(
            "the interactive pages need plotly (pip install plotly; scripts/setup.sh installs it)"
        ) from None
    return go


def _colorscale(cmap: Colormap) -> List[List[Any]]:
    return [[float(x), to_hex(cmap(float(x)))] for x in np.linspace(0.0, 1.0, 11)]


def _hex(color: Any) -> str:
    return str(to_hex(color))


def _scene_traces(scene: RobotScene, norm: Normalize, cmap: Colormap) -> List[Dict[str, Any]]:
    """Trace dicts of one scene, always the same number and order for one robot (frames of a
    run replace them one by one)."""
    traces: List[Dict[str, Any]] = []
    for body in scene.bodies:
        P = body.points
        k = len(P)
        color = GROUND_COLOR if body.index < 0 else BODY_COLORS[body.index % len(BODY_COLORS)]
        name = body.name if body.index >= 0 else "ground (anchors)"
        # A fan of triangles over the polygon (convex: ordered around its centroid).
        traces.append(
            dict(
                type="mesh3d",
                x=P[:, 0],
                y=P[:, 1],
                z=P[:, 2],
                i=[0] * max(k - 2, 0),
                j=list(range(1, k - 1)),
                k=list(range(2, k)),
                color=_hex(color),
                opacity=0.5 if body.index >= 0 else 0.3,
                name=name,
                hovertemplate=f"<b>{name}</b><extra></extra>",
                showlegend=False,
            )
        )
    for cable in scene.cables:
        P = cable.points
        over = cable.status == STATUS_OVER_LIMIT
        traces.append(
            dict(
                type="scatter3d",
                mode="lines",
                x=P[:, 0] if over else [None],
                y=P[:, 1] if over else [None],
                z=P[:, 2] if over else [None],
                line=dict(color="rgba(255,0,0,0.4)", width=14),
                hoverinfo="skip",
                showlegend=False,
                name=f"{cable.name} over limit",
            )
        )
    for cable in scene.cables:
        P = cable.points
        slack = cable.status in (STATUS_SLACK, STATUS_UNKNOWN)
        data = [
            cable.name,
            cable.tension,
            cable.length,
            cable.torque,
            cable.torque_limit,
            cable.status,
        ]
        traces.append(
            dict(
                type="scatter3d",
                mode="lines",
                x=P[:, 0],
                y=P[:, 1],
                z=P[:, 2],
                line=dict(
                    color=_hex(SLACK_COLOR) if slack else _hex(cmap(norm(cable.tension))),
                    width=6,
                    dash="dot" if cable.status == STATUS_UNKNOWN else "dash" if slack else "solid",
                ),
                customdata=[data] * len(P),
                hovertemplate=_HOVER,
                name=cable.name,
                showlegend=False,
            )
        )
    for name, entries, marker in (
        ("anchors", scene.anchors, dict(symbol="diamond", size=6, color="black")),
        ("pulleys", scene.pulleys, dict(symbol="circle-open", size=6, color="black")),
        ("cable ends", scene.ends, dict(symbol="circle", size=3, color="black")),
    ):
        P = np.array([p for _, p in entries]) if entries else np.zeros((0, 3))
        traces.append(
            dict(
                type="scatter3d",
                mode="markers",
                x=P[:, 0],
                y=P[:, 1],
                z=P[:, 2],
                marker=marker,
                text=[label for label, _ in entries],
                hovertemplate="%{text}<extra>" + name + "</extra>",
                name=name,
            )
        )
    xs: List[Optional[float]] = []
    ys: List[Optional[float]] = []
    zs: List[Optional[float]] = []
    labels: List[str] = []
    for contact in scene.contacts:
        text = f"{contact.cables[0]} / {contact.cables[1]}: {contact.distance * 1e3:.3g} mm"
        for p in contact.points:
            xs.append(float(p[0]))
            ys.append(float(p[1]))
            zs.append(float(p[2]))
            labels.append(text)
        xs.append(None)
        ys.append(None)
        zs.append(None)
        labels.append("")
    traces.append(
        dict(
            type="scatter3d",
            mode="lines+markers",
            x=xs or [None],
            y=ys or [None],
            z=zs or [None],
            text=labels or [""],
            line=dict(color=CONTACT_COLOR, width=5),
            marker=dict(symbol="x", size=5, color=CONTACT_COLOR),
            hovertemplate="%{text}<extra>closer than d_min</extra>",
            name=f"closer than d_min ({scene.min_distance * 1e3:g} mm)",
        )
    )
    return traces


def _colorbar_trace(
    scene: RobotScene, norm: Normalize, cmap: Colormap, title: str
) -> Dict[str, Any]:
    p = scene.anchors[0][1] if scene.anchors else np.zeros(3)
    return dict(
        type="scatter3d",
        mode="markers",
        x=[p[0], p[0]],
        y=[p[1], p[1]],
        z=[p[2], p[2]],
        marker=dict(
            size=0.1,
            opacity=0,
            color=[norm.vmin, norm.vmax],
            cmin=norm.vmin,
            cmax=norm.vmax,
            colorscale=_colorscale(cmap),
            showscale=True,
            colorbar=dict(title=dict(text=title, side="right"), x=0.0, len=0.75, thickness=14),
        ),
        hoverinfo="skip",
        showlegend=False,
    )


def _scene_layout(points: np.ndarray) -> Dict[str, Any]:
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 0.05 * float(np.max(hi - lo))
    axes = {
        f"{a}axis": dict(title=f"{a} [m]", range=[float(lo[i] - pad), float(hi[i] + pad)])
        for i, a in enumerate("xyz")
    }
    return dict(aspectmode="data", camera=dict(eye=dict(x=1.3, y=-1.5, z=0.9)), **axes)


def robot_page(robot: Robot, X: Optional[npt.ArrayLike] = None, payload: float = 0.0) -> Any:
    """An interactive 3D view of the robot held still at X (default home) with `payload`
    kg: cables coloured by static tension (hover: name, tension, length, torque and its
    limit, status), bodies, anchors, pulleys, close pairs.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    go = _go()
    layout = SceneLayout(robot)
    pose = np.array(robot.home if X is None else X, dtype=float)
    if pose.shape != (robot.num_coordinates,):
        raise ValueError(
            f"robot_page fails: X has shape {pose.shape}, expected ({robot.num_coordinates},)"
        )
    scene = layout.static_scene(pose, payload=payload)
    cmap = tension_colormap()
    norm = tension_norm(scene.tensions)
    traces = _scene_traces(scene, norm, cmap) + [
        _colorbar_trace(scene, norm, cmap, "static tension [N]")
    ]
    fig = go.Figure(data=traces)
    fig.update_layout(
        title=dict(
            text=f"{robot.name}, payload {payload:g} kg<br><sup>{scene.describe_status()}</sup>",
            x=0.5,
        ),
        scene=_scene_layout(scene.all_points()),
        legend=dict(x=0.85, y=0.95),
        margin=dict(l=0, r=0, t=70, b=0),
        height=700,
    )
    return fig


def run_page(run: RunSamples, robot: Robot, max_frames: int = 150) -> Any:
    """An interactive animation of a run: the 3D view with a time slider and play button
    (at most `max_frames` evenly spaced samples), the tracking error and the torque margins
    beside it with the current time marked.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    go = _go()
    from plotly.subplots import make_subplots

    if not (isinstance(max_frames, int) and 2 <= max_frames <= 2000):
        raise ValueError(
            f"run_page fails: max_frames must be an integer in [2, 2000], got {max_frames!r}"
        )
    layout = SceneLayout(robot)
    cmap = tension_colormap()
    norm = tension_norm(run.tensions.ravel())
    N = len(run.t)
    picks = np.unique(np.linspace(0, N - 1, min(N, max_frames)).round().astype(int))

    def scene_at(k: int) -> RobotScene:
        return layout.scene(
            run.X[k], run.tensions[k], run.torques[k], run.torque_limits[k], time=float(run.t[k])
        )

    scenes = {int(k): scene_at(int(k)) for k in picks}
    first = scenes[int(picks[0])]
    fig = make_subplots(
        rows=2,
        cols=2,
        column_widths=[0.62, 0.38],
        specs=[[{"type": "scene", "rowspan": 2}, {"type": "xy"}], [None, {"type": "xy"}]],
        subplot_titles=(
            "",
            "end-effector position error [mm]",
            "torque margin now [N m] (< 0: over the envelope)",
        ),
        horizontal_spacing=0.06,
        vertical_spacing=0.16,
    )
    scene_traces = _scene_traces(first, norm, cmap)
    for trace in scene_traces:
        fig.add_trace(trace, row=1, col=1)
    fig.add_trace(_colorbar_trace(first, norm, cmap, "tension [N]"), row=1, col=1)
    err_mm = run.position_error * 1e3
    fig.add_trace(
        go.Scatter(
            x=run.t,
            y=err_mm,
            mode="lines",
            name="position error",
            showlegend=False,
            line=dict(color="#1f77b4"),
        ),
        row=1,
        col=2,
    )
    k0 = int(picks[0])
    fig.add_trace(
        go.Scatter(
            x=[run.t[k0]],
            y=[err_mm[k0]],
            mode="markers",
            marker=dict(size=9, color="black"),
            name="now",
            showlegend=False,
        ),
        row=1,
        col=2,
    )
    names = list(robot.cable_names)

    def bars(k: int) -> Dict[str, Any]:
        margin = run.torque_margin[k]
        return dict(
            type="bar",
            x=names,
            y=margin,
            marker=dict(color=["#2ca02c" if v >= 0 else "#d62728" for v in margin]),
            hovertemplate="%{x}: %{y:.4f} N m<extra></extra>",
            showlegend=False,
        )

    fig.add_trace(bars(k0), row=2, col=2)
    lo = min(0.0, float(run.torque_margin.min()))
    hi = float(run.torque_margin.max())
    fig.update_yaxes(range=[lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)], row=2, col=2)
    fig.update_xaxes(title_text="t [s]", row=1, col=2)
    # Frames replace the scene traces, the "now" marker and the bars.
    n_scene = len(scene_traces)
    marker_index = n_scene + 2
    bar_index = n_scene + 3
    frames = []
    for k in picks:
        k = int(k)
        scene = scenes[k]
        data = _scene_traces(scene, norm, cmap) + [
            dict(type="scatter", x=[run.t[k]], y=[err_mm[k]]),
            bars(k),
        ]
        frames.append(
            go.Frame(
                name=f"{run.t[k]:.3f}",
                data=data,
                traces=list(range(n_scene)) + [marker_index, bar_index],
                layout=dict(title=dict(text=_run_title(run, scene))),
            )
        )
    fig.frames = frames
    steps = [
        dict(
            method="animate",
            label=f"{run.t[int(k)]:.2f}",
            args=[
                [f"{run.t[int(k)]:.3f}"],
                dict(
                    mode="immediate",
                    frame=dict(duration=0, redraw=True),
                    transition=dict(duration=0),
                ),
            ],
        )
        for k in picks
    ]
    fig.update_layout(
        title=dict(text=_run_title(run, first), x=0.5),
        scene=_scene_layout(
            np.vstack(
                [
                    np.vstack(robot.cable_points(run.X[int(k)]))
                    for k in picks[:: max(1, len(picks) // 20)]
                ]
            )
        ),
        sliders=[
            dict(
                active=0,
                steps=steps,
                currentvalue=dict(prefix="t = ", suffix=" s"),
                pad=dict(t=30),
                x=0.14,
                len=0.84,
            )
        ],
        updatemenus=[
            dict(
                type="buttons",
                direction="left",
                showactive=False,
                x=0.0,
                y=0.0,
                xanchor="left",
                yanchor="top",
                pad=dict(t=45),
                buttons=[
                    dict(
                        label="play",
                        method="animate",
                        args=[
                            None,
                            dict(
                                frame=dict(duration=80, redraw=True),
                                fromcurrent=True,
                                transition=dict(duration=0),
                            ),
                        ],
                    ),
                    dict(
                        label="pause",
                        method="animate",
                        args=[[None], dict(frame=dict(duration=0, redraw=False), mode="immediate")],
                    ),
                ],
            )
        ],
        legend=dict(x=0.45, y=1.0),
        margin=dict(l=0, r=10, t=80, b=10),
        # room on the left of the 3D scene for the colour bar
        scene_domain_x=[0.07, 0.6],
        height=720,
    )
    return fig


def _run_title(run: RunSamples, scene: RobotScene) -> str:
    return f"{run.label}, t = {scene.time:.3f} s<br><sup>{scene.describe_status()}</sup>"


def write_html(fig: Any, path: str) -> None:
    """Writes `fig` as one self-contained HTML file (plotly.js inside, no network needed),
    atomically (the package's atomic writer, OutputError if the path cannot be written)."""
    ext = os.path.splitext(path)[1]
    if ext.lower() not in (".html", ".htm"):
        raise ValueError(f"write_html fails: the file must end in .html, got {path!r}")
    with atomic_text(path, "write_html") as handle:
        fig.write_html(handle, include_plotlyjs=True, full_html=True, auto_play=False)
