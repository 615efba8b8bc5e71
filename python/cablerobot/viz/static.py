"""3D pictures of a robot with matplotlib (no pyplot: figures are rendered by the Agg canvas
when saved, so nothing touches matplotlib's global state or needs a display).

>>> import cablerobot
>>> from cablerobot import viz
>>> fig = viz.robot_figure(cablerobot.load_robot("dual_stage"), payload=0.5)
>>> [ax.get_title() for ax in fig.axes[:4]]
['iso', 'close-up of the moving bodies (iso)', 'top (x-y)', 'side (x-z)']

Every artist that carries a robot quantity has a ``gid`` (``"cable:<name>"``,
``"body:<name>"``, ``"anchors"``, ``"pulleys"``, ``"ends"``, ``"contact:<a>/<b>"``), so tests and
scripts can find it.
"""

from __future__ import annotations

import contextlib
import inspect
import os
from dataclasses import dataclass, field
from typing import Dict, Iterator, List, Optional, Sequence, Tuple

import matplotlib
import numpy as np
import numpy.typing as npt
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Colormap, ListedColormap, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Line3D, Poly3DCollection

from cablerobot._outputs import atomic_output
from cablerobot.model import Robot
from cablerobot.viz.scene import (
    STATUS_OVER_LIMIT,
    STATUS_SLACK,
    STATUS_UNKNOWN,
    RobotScene,
    SceneLayout,
)

__all__ = [
    "VIEWS",
    "robot_figure",
    "tension_colormap",
    "SceneArtists",
    "draw_scene",
    "update_scene",
    "set_scene_limits",
]

#: The standard views, name -> (elevation, azimuth) in degrees (matplotlib's view_init).
VIEWS: Dict[str, Tuple[float, float]] = {
    "iso": (24.0, -58.0),
    "close-up": (24.0, -58.0),
    "top": (90.0, -90.0),
    "side": (0.0, -90.0),
}
_VIEW_TITLES = {
    "iso": "iso",
    "close-up": "close-up of the moving bodies (iso)",
    "top": "top (x-y)",
    "side": "side (x-z)",
}

# Lines and polygons cut at the axes' box (matplotlib >= 3.10), for the close-up view.
_CLIP: Dict[str, bool] = (
    {"axlim_clip": True} if "axlim_clip" in inspect.signature(Axes3D.plot).parameters else {}
)

ANCHOR_COLOR = "black"
PULLEY_COLOR = "white"
SLACK_COLOR = "0.55"
OVER_LIMIT_COLOR = "red"
CONTACT_COLOR = "magenta"
BODY_COLORS = ("#e9c46a", "#8ecae6", "#b5e48c", "#f4a261", "#cdb4db")
GROUND_COLOR = "0.85"


def tension_colormap() -> Colormap:
    """Viridis without its palest yellow (hard to see on white); red stays free for the
    cables over their torque limit."""
    base = matplotlib.colormaps["viridis"]
    return ListedColormap(base(np.linspace(0.0, 0.88, 256)), name="tension")


@dataclass
class SceneArtists:
    """The artists of one drawn scene, for updates between animation frames."""

    ax: Axes3D
    cables: Dict[str, Line3D] = field(default_factory=dict)
    halos: Dict[str, Line3D] = field(default_factory=dict)
    bodies: Dict[str, Poly3DCollection] = field(default_factory=dict)
    body_labels: Dict[str, matplotlib.text.Text] = field(default_factory=dict)
    anchors: Optional[Line3D] = None
    pulleys: Optional[Line3D] = None
    ends: Optional[Line3D] = None
    contacts: List[matplotlib.artist.Artist] = field(default_factory=list)


def _xyz(points: npt.ArrayLike) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    return P[:, 0], P[:, 1], P[:, 2]


def _marker_points(entries: Sequence[Tuple[str, np.ndarray]]) -> np.ndarray:
    if not entries:
        return np.zeros((0, 3))
    return np.array([p for _, p in entries])


def _cable_style(status: str, color: object) -> Dict[str, object]:
    if status == STATUS_SLACK:
        return {"color": SLACK_COLOR, "linestyle": (0, (4, 2))}
    if status == STATUS_UNKNOWN:  # geometry only: the tension could not be computed
        return {"color": SLACK_COLOR, "linestyle": ":"}
    return {"color": color, "linestyle": "-"}


def draw_scene(
    ax: Axes3D,
    scene: RobotScene,
    norm: Normalize,
    cmap: Colormap,
    labels: bool = True,
) -> SceneArtists:
    """Draws `scene` on the 3D axes `ax`: the ground's anchor polygon and every body's
    attachment polygon (filled), the cables coloured by tension (slack ones grey and dashed,
    those over their torque limit with a red halo), anchors (black triangles), pulleys
    (white circles), cable ends (dots), and every pair closer than d_min (magenta crosses at
    the closest points). Returns the artists."""
    art = SceneArtists(ax=ax)
    # Draw in the order given (anchors on top of the cables that start there), instead of
    # mplot3d's depth sorting by artist, which puts whole polygons over markers.
    ax.computed_zorder = False
    for body in scene.bodies:
        color = GROUND_COLOR if body.index < 0 else BODY_COLORS[body.index % len(BODY_COLORS)]
        poly = Poly3DCollection(
            [body.points],
            facecolors=color,
            edgecolors="0.35" if body.index >= 0 else "0.6",
            linewidths=1.0,
            alpha=0.55 if body.index >= 0 else 0.35,
            zorder=1 if body.index < 0 else 2,
            **_CLIP,
        )
        poly.set_gid(f"body:{body.name}")
        ax.add_collection3d(poly)
        art.bodies[body.name] = poly
        if labels:
            centre = body.points.mean(axis=0)
            text = ax.text(
                centre[0],
                centre[1],
                centre[2],
                body.name if body.index >= 0 else "",
                fontsize=8,
                fontweight="bold",
                ha="center",
                va="center",
                zorder=9,
            )
            art.body_labels[body.name] = text
    for cable in scene.cables:
        x, y, z = _xyz(cable.points)
        halo = ax.plot(
            x,
            y,
            z,
            color=OVER_LIMIT_COLOR,
            linewidth=5.5,
            alpha=0.45,
            zorder=3,
            solid_capstyle="round",
            **_CLIP,
        )[0]
        halo.set_visible(cable.status == STATUS_OVER_LIMIT)
        halo.set_gid(f"halo:{cable.name}")
        line = ax.plot(
            x,
            y,
            z,
            linewidth=1.8,
            zorder=4,
            **_cable_style(cable.status, cmap(norm(cable.tension))),
            **_CLIP,
        )[0]
        line.set_gid(f"cable:{cable.name}")
        art.halos[cable.name] = halo
        art.cables[cable.name] = line
    for name, entries, style in (
        (
            "anchors",
            scene.anchors,
            dict(marker="^", markersize=8, color=ANCHOR_COLOR, markeredgecolor=ANCHOR_COLOR),
        ),
        (
            "pulleys",
            scene.pulleys,
            dict(marker="o", markersize=6, color=PULLEY_COLOR, markeredgecolor="black"),
        ),
        ("ends", scene.ends, dict(marker="o", markersize=3.5, color="black")),
    ):
        x, y, z = _xyz(_marker_points(entries))
        artist = ax.plot(x, y, z, linestyle="none", zorder=6, **style, **_CLIP)[0]
        artist.set_gid(name)
        setattr(art, name, artist)
    _draw_contacts(art, scene)
    return art


def _draw_contacts(art: SceneArtists, scene: RobotScene) -> None:
    for artist in art.contacts:
        artist.remove()
    art.contacts = []
    for contact in scene.contacts:
        x, y, z = _xyz(contact.points)
        line = art.ax.plot(
            x,
            y,
            z,
            color=CONTACT_COLOR,
            marker="X",
            markersize=8,
            linewidth=2,
            zorder=8,
            **_CLIP,
        )[0]
        line.set_gid(f"contact:{contact.cables[0]}/{contact.cables[1]}")
        art.contacts.append(line)


def update_scene(art: SceneArtists, scene: RobotScene, norm: Normalize, cmap: Colormap) -> None:
    """Moves the artists of :func:`draw_scene` to a new scene of the same robot."""
    for body in scene.bodies:
        art.bodies[body.name].set_verts([body.points])
        if body.name in art.body_labels:
            centre = body.points.mean(axis=0)
            text = art.body_labels[body.name]
            text.set_position((centre[0], centre[1]))
            # ax.text on 3-D axes makes a Text3D; mpl_toolkits has no types to say so.
            text.set_3d_properties(centre[2], None)  # type: ignore[attr-defined]
    for cable in scene.cables:
        x, y, z = _xyz(cable.points)
        line = art.cables[cable.name]
        line.set_data_3d(x, y, z)
        style = _cable_style(cable.status, cmap(norm(cable.tension)))
        line.set_color(style["color"])
        line.set_linestyle(style["linestyle"])
        halo = art.halos[cable.name]
        halo.set_data_3d(x, y, z)
        halo.set_visible(cable.status == STATUS_OVER_LIMIT)
    for name, entries in (
        ("anchors", scene.anchors),
        ("pulleys", scene.pulleys),
        ("ends", scene.ends),
    ):
        artist = getattr(art, name)
        artist.set_data_3d(*_xyz(_marker_points(entries)))
    _draw_contacts(art, scene)


def set_scene_limits(
    ax: Axes3D, points: np.ndarray, view: str = "iso", pad: float = 0.06, zoom: float = 1.0
) -> None:
    """Axis limits around `points` with one scale on every axis (the box aspect follows the
    extents), orthographic projection, and the camera of `view` (a key of :data:`VIEWS`)."""
    lo = points.min(axis=0)
    hi = points.max(axis=0)
    span = max(float(np.max(hi - lo)), 1e-3)
    extent = np.maximum(hi - lo, 0.08 * span)
    centre = 0.5 * (lo + hi)
    half = 0.5 * extent + pad * span
    ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
    ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
    ax.set_zlim(centre[2] - half[2], centre[2] + half[2])
    ax.set_box_aspect(tuple(2 * half), zoom=zoom)
    ax.set_proj_type("ortho")
    elev, azim = VIEWS[view]
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x [m]", fontsize=8, labelpad=-4)
    ax.set_ylabel("y [m]", fontsize=8, labelpad=-4)
    ax.set_zlabel("z [m]", fontsize=8, labelpad=-4)
    ax.tick_params(labelsize=6, pad=-2)
    if view == "top":
        ax.set_zticks([])
        ax.set_zlabel("")
    elif view == "side":
        ax.set_yticks([])
        ax.set_ylabel("")


def legend_handles() -> List[Line2D]:
    """Proxy artists explaining the markers and line styles."""
    return [
        Line2D([], [], linestyle="none", marker="^", color=ANCHOR_COLOR, label="winch anchor"),
        Line2D(
            [],
            [],
            linestyle="none",
            marker="o",
            color=PULLEY_COLOR,
            markeredgecolor="black",
            label="pulley",
        ),
        Line2D(
            [], [], linestyle="none", marker="o", markersize=3.5, color="black", label="cable end"
        ),
        Line2D([], [], color=SLACK_COLOR, linestyle=(0, (4, 2)), label="slack (T <= T_min)"),
        Line2D([], [], color=OVER_LIMIT_COLOR, linewidth=5, alpha=0.45, label="over torque limit"),
        Line2D(
            [],
            [],
            color=CONTACT_COLOR,
            marker="X",
            linewidth=2,
            label="cables closer than d_min",
        ),
    ]


def tension_norm(tensions: np.ndarray) -> Normalize:
    """Colour scale of the tensions: from min(0, lowest) to the highest [N]."""
    known = np.asarray(tensions, dtype=float)
    known = known[np.isfinite(known)]  # unknown tensions (NaN) take no colour
    lo = min(0.0, float(np.min(known))) if known.size else 0.0
    hi = float(np.max(known)) if known.size else 1.0
    if not hi > lo:
        hi = lo + 1.0
    return Normalize(vmin=lo, vmax=hi)


def _pose_text(robot: Robot, X: np.ndarray) -> str:
    home = np.asarray(robot.home)
    if np.allclose(X, home, rtol=0.0, atol=1e-12):
        return "home pose"
    parts = []
    for i, name in enumerate(robot.body_names):
        p = X[6 * i : 6 * i + 3]
        parts.append(f"{name} at ({p[0]:.3g}, {p[1]:.3g}, {p[2]:.3g}) m")
    return ", ".join(parts)


def robot_figure(
    robot: Robot,
    X: Optional[npt.ArrayLike] = None,
    payload: float = 0.0,
    views: Sequence[str] = ("iso", "close-up", "top", "side"),
    width: float = 11.0,
    height: float = 9.0,
) -> Figure:
    """The robot held still at pose X (default its home pose) carrying `payload` kg: one 3D
    panel per view, cables coloured by their static tensions (colour bar), slack and
    over-limit cables and close cable pairs marked, a legend and a status line.

    Parameters
    ----------
    robot : Robot
    X : array_like (n,), optional
        The pose; default ``robot.home``.
    payload : float
        Payload for the static tensions [kg].
    views : sequence of str
        Keys of :data:`VIEWS`.
    width, height : float
        Figure size [inch].

    Returns
    -------
    matplotlib.figure.Figure
        Axes ``fig.axes[:len(views)]`` are the views (3D), then the colour bar.

    Raises
    ------
    ValueError
        For a pose of the wrong size or an unknown view.
    """
    pose = np.array(robot.home if X is None else X, dtype=float)
    if pose.shape != (robot.num_coordinates,):
        raise ValueError(
            f"robot_figure fails: X has shape {pose.shape}, expected ({robot.num_coordinates},)"
        )
    for view in views:
        if view not in VIEWS:
            raise ValueError(
                f"robot_figure fails: unknown view {view!r}, expected one of {list(VIEWS)}"
            )
    with plain_text():
        layout = SceneLayout(robot)
        scene = layout.static_scene(pose, payload=payload)
        cmap = tension_colormap()
        norm = tension_norm(scene.tensions)
        fig = Figure(figsize=(width, height), dpi=100)
        rows = (len(views) + 1) // 2
        cols = min(len(views), 2)
        # Two views per row, a column for the colour bar.
        grid = fig.add_gridspec(
            rows,
            cols + 1,
            width_ratios=[1.0] * cols + [0.035],
            left=0.01,
            right=0.93,
            top=0.9,
            bottom=0.07,
            wspace=0.04,
            hspace=0.1,
        )
        points = scene.all_points()
        body_points = np.array(
            [p for body in scene.bodies if body.index >= 0 for p in body.points]
        ).reshape(-1, 3)
        z_span = float(np.ptp(points[:, 2]))
        for k, view in enumerate(views):
            ax = fig.add_subplot(grid[k // 2, k % 2], projection="3d")
            draw_scene(ax, scene, norm, cmap, labels=True)
            if view == "close-up" and len(body_points):
                set_scene_limits(ax, body_points, "close-up", pad=0.25)
            else:
                set_scene_limits(ax, points, view)
            ax.set_title(_VIEW_TITLES[view], fontsize=9, pad=0)
            if view in ("iso", "close-up"):
                close = view == "close-up"
                for label, p in scene.anchors + (scene.pulleys + scene.ends if close else ()):
                    ax.text(p[0], p[1], p[2] + 0.02 * z_span, f" {label}", fontsize=7, **_CLIP)
        cax = fig.add_subplot(grid[:, cols])
        fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax, label="static tension [N]")
        fig.suptitle(
            f"{robot.name}: {_pose_text(robot, pose)}, payload {payload:g} kg", fontsize=12, y=0.985
        )
        fig.text(0.47, 0.945, scene.describe_status(), ha="center", fontsize=8)
        fig.legend(handles=legend_handles(), loc="lower center", ncol=6, fontsize=8, frameon=False)
    return fig


#: The largest picture or video frame drawn [pixels], 100 MP (an 11 x 9 inch figure at
#: 1000 dpi is 99 MP; at 100000 dpi matplotlib failed with std::bad_alloc).
MAX_PIXELS = 100_000_000
#: The dots per inch a picture may ask for.
DPI_RANGE = (1.0, 1000.0)


def check_dpi(function: str, dpi: float, width: float, height: float) -> None:
    """ValueError unless `dpi` is within :data:`DPI_RANGE` and a `width` x `height` inch
    figure at that dpi has at most :data:`MAX_PIXELS` pixels (it names both)."""
    lo, hi = DPI_RANGE
    if not lo <= float(dpi) <= hi:
        raise ValueError(
            f"{function} fails: dpi must be from {lo:g} to {hi:g} pixels per inch, got {dpi:g}"
        )
    pixels = (width * dpi) * (height * dpi)
    if pixels > MAX_PIXELS:
        raise ValueError(
            f"{function} fails: a {width:g} x {height:g} inch figure at {dpi:g} dpi has "
            f"{pixels:.3g} pixels, more than {MAX_PIXELS:.3g}: lower the dpi"
        )


@contextlib.contextmanager
def plain_text() -> Iterator[None]:
    """Text made in this block is shown as written: a '$' in a robot, body or cable name is
    not mathtext (matplotlib parsed ``$\\frac{$`` and failed)."""
    with matplotlib.rc_context({"text.parse_math": False}):
        yield


def save_png(fig: Figure, path: str, dpi: float = 100.0) -> None:
    """Writes `fig` as PNG atomically (the package's atomic writer, OutputError if the path
    cannot be written)."""
    ext = os.path.splitext(path)[1]
    if ext.lower() != ".png":
        raise ValueError(f"save_png fails: the file must end in .png, got {path!r}")
    width, height = fig.get_size_inches()
    check_dpi("save_png", dpi, float(width), float(height))
    with atomic_output(path, "save_png") as handle:
        fig.savefig(handle, dpi=dpi, format="png")
