"""Pictures of robots and runs: 3D views (PNG), animations (MP4, GIF) and interactive,
self-contained HTML pages (docs/visualisation.md).

Every function returns a figure (matplotlib ``Figure``, or a plotly ``Figure`` for the
pages) so that notebooks can show it; the ``cablerobot show`` and ``cablerobot animate``
commands write them to files.

>>> import cablerobot
>>> from cablerobot import viz
>>> robot = cablerobot.load_robot("dual_stage")
>>> fig = viz.robot_figure(robot, payload=0.5)            # iso, top and side views
>>> scene = viz.SceneLayout(robot).static_scene(robot.home, payload=0.5)
>>> [c.status for c in scene.cables][:3]
['ok', 'ok', 'ok']
"""

from __future__ import annotations

from cablerobot.viz.animation import AnimationInfo, animate, frame_indices, run_frame_figure
from cablerobot.viz.interactive import robot_page, run_page, write_html
from cablerobot.viz.runs import RunSamples, load_run, run_samples
from cablerobot.viz.scene import (
    STATUS_OK,
    STATUS_OVER_LIMIT,
    STATUS_SLACK,
    CableState,
    Contact,
    RobotScene,
    SceneLayout,
    parse_pose,
)
from cablerobot.viz.static import VIEWS, robot_figure, save_png

__all__ = [
    "VIEWS",
    "robot_figure",
    "save_png",
    "SceneLayout",
    "RobotScene",
    "CableState",
    "Contact",
    "STATUS_OK",
    "STATUS_SLACK",
    "STATUS_OVER_LIMIT",
    "parse_pose",
    "RunSamples",
    "run_samples",
    "load_run",
    "frame_indices",
    "run_frame_figure",
    "animate",
    "AnimationInfo",
    "robot_page",
    "run_page",
    "write_html",
]
