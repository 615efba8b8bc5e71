"""cablerobot.viz: the pictures put the robot where its file says, mark what the library says.

- PNG of every built-in robot: the waypoints are computed here from the robot file's TOML
  (rings, home poses, R = Rz Ry Rx), independently of the library; they are projected with
  each 3D panel's own projection and compared with the drawn artists' data, and the saved
  PNG is opened and its pixels checked at the projected anchors (black markers) and along
  every cable (its tension colour).
- Statuses (slack, over limit) against the static tensions and the stall torques; the pairs
  closer than d_min against an independent segment distance over every segment pair that
  shares no waypoint label.
- Animations: frame count and pixel size of a GIF (Pillow) and an MP4 (ffprobe).
- HTML pages: hover data against the model; the page opens in headless Chromium without
  script errors, its frames animate, and a screenshot shows the drawn cables.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import tomllib

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")

import cablerobot  # noqa: E402
from cablerobot import viz  # noqa: E402
from cablerobot.cli import main  # noqa: E402
from matplotlib.image import imread  # noqa: E402
from mpl_toolkits.mplot3d import proj3d  # noqa: E402


# ---- independent geometry from the robot file ------------------------------------------------
def _rotation(psi, theta, phi):
    cx, sx = math.cos(psi), math.sin(psi)
    cy, sy = math.cos(theta), math.sin(theta)
    cz, sz = math.cos(phi), math.sin(phi)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _file_points(text, X=None):
    """World position of every named point of a robot file at pose X (default: home)."""
    data = tomllib.loads(text)
    bodies = [b["name"] for b in data["bodies"]]
    homes = np.concatenate([np.asarray(b["home"], float) for b in data["bodies"]])
    X = homes if X is None else np.asarray(X, float)
    local = {}
    for ring in data.get("rings", []):
        step = ring.get("step_deg", 360.0 / ring["count"])
        z = ring.get("z", 0.0)
        for i in range(ring["count"]):
            a = math.radians(ring.get("start_deg", 0.0) + i * step)
            local[f"{ring['prefix']}{i + 1}"] = (
                ring["body"],
                np.array([ring["radius"] * math.cos(a), ring["radius"] * math.sin(a), z]),
            )
    for point in data.get("points", []):
        local[point["name"]] = (point["body"], np.asarray(point["position"], float))
    world = {}
    for name, (body, p) in local.items():
        if body == "ground":
            world[name] = p
        else:
            pose = X[6 * bodies.index(body) : 6 * bodies.index(body) + 6]
            world[name] = pose[:3] + _rotation(*pose[3:]) @ p
    routes = {c["name"]: list(c["route"]) for c in data["cables"]}
    return world, routes


def _gid(ax, gid):
    found = [a for a in ax.get_children() if a.get_gid() == gid]
    assert len(found) == 1, f"{gid}: {len(found)} artists"
    return found[0]


def _projected(ax, P):
    P = np.asarray(P, float).reshape(-1, 3)
    x, y, _ = proj3d.proj_transform(P[:, 0], P[:, 1], P[:, 2], ax.get_proj())
    return np.column_stack([x, y])


def _assert_drawn_at(ax, artist, P):
    """The artist's projected data are the points P projected by ax; in a panel that clips at
    its limits (the close-up), exactly the points outside the limits are left out."""
    P = np.asarray(P, float).reshape(-1, 3)
    drawn = np.ma.filled(np.ma.column_stack(artist.get_data()).astype(float), np.nan)
    lo = np.array([ax.get_xlim()[0], ax.get_ylim()[0], ax.get_zlim()[0]])
    hi = np.array([ax.get_xlim()[1], ax.get_ylim()[1], ax.get_zlim()[1]])
    inside = np.all((P >= lo) & (P <= hi), axis=1)
    clipped = ax.get_title().startswith("close-up")
    expected = _projected(ax, P)
    if clipped:
        assert (np.isfinite(drawn).all(axis=1) == inside).all()
        np.testing.assert_allclose(drawn[inside], expected[inside], atol=1e-12)
    else:
        np.testing.assert_allclose(drawn, expected, atol=1e-12)


def _window(img, xy, half=2):
    """RGB pixels of the (2 half + 1)^2 window around display point xy (origin bottom left)."""
    h = img.shape[0]
    col, row = int(round(xy[0])), int(round(h - xy[1]))
    return img[max(row - half, 0) : row + half + 1, max(col - half, 0) : col + half + 1, :3]


@pytest.mark.parametrize("name", cablerobot.builtin_robot_names())
def test_png_puts_anchors_and_cables_where_the_robot_file_does(name, tmp_path):
    robot = cablerobot.load_robot(name)
    world, routes = _file_points(cablerobot.builtin_robot_toml(name))
    fig = viz.robot_figure(robot)
    path = str(tmp_path / f"{name}.png")
    viz.save_png(fig, path)  # draws the figure: the 3D artists now hold projected data
    img = imread(path)
    assert img.shape[:2] == (900, 1100)
    scene = viz.SceneLayout(robot).static_scene(robot.home)
    cmap = viz.static.tension_colormap()
    norm = viz.static.tension_norm(scene.tensions)
    tensions = robot.static_tensions(robot.home)
    anchors = sorted({route[0] for route in routes.values()})
    views = [ax for ax in fig.axes if hasattr(ax, "get_proj")]
    assert [ax.get_title().split(" ")[0] for ax in views] == ["iso", "close-up", "top", "side"]
    checked_pixels = 0
    for ax in views:
        full = not ax.get_title().startswith("close-up")
        # Anchors: the drawn markers are the file's ground points of the cables' first waypoints.
        assert sorted(lab for lab, _ in scene.anchors) == anchors
        _assert_drawn_at(ax, _gid(ax, "anchors"), [world[lab] for lab, _ in scene.anchors])
        for lab, _ in scene.pulleys:
            assert any(lab in route[1:-1] for route in routes.values())
        _assert_drawn_at(ax, _gid(ax, "pulleys"), [world[lab] for lab, _ in scene.pulleys])
        for i, (cable, route) in enumerate(routes.items()):
            _assert_drawn_at(ax, _gid(ax, f"cable:{cable}"), [world[p] for p in route])
            if not full:
                continue
            expected = _projected(ax, [world[p] for p in route])
            # In the PNG: some pixel near one of 5 points of every segment has its colour (others
            # may be drawn over it at some of them).
            color = np.array(cmap(norm(tensions[i]))[:3])
            display = ax.transData.transform(expected)
            for a, b in zip(display[:-1], display[1:], strict=True):
                best = min(
                    float(np.abs(_window(img, a + s * (b - a)) - color).max(axis=-1).min())
                    for s in (0.2, 0.35, 0.5, 0.65, 0.8)
                )
                assert best < 0.15, f"{name} {ax.get_title()} cable {cable}: colour off by {best}"
                checked_pixels += 1
        if full:
            for xy in ax.transData.transform(_projected(ax, [world[a] for a in anchors])):
                assert _window(img, xy).max(axis=-1).min() < 0.15, f"no black anchor at {xy}"
    assert checked_pixels >= 3 * len(routes)


def test_slack_and_over_limit_cables_follow_the_static_tensions_and_stall_torques(tmp_path):
    robot = cablerobot.load_robot("dual_stage")
    layout = viz.SceneLayout(robot)
    # C far off centre: some cables would have to push.
    X = viz.parse_pose(robot, ["C=0.3,0,-0.45"])
    T = robot.static_tensions(X)
    assert (T < 0).any() and (T > 0).any()
    scene = layout.static_scene(X)
    assert [c.status == viz.STATUS_SLACK for c in scene.cables] == list(T <= 0.0)
    fig = viz.robot_figure(robot, X, views=("iso",))
    fig.canvas.draw()
    ax = fig.axes[0]
    for cable, slack in zip(robot.cable_names, T <= 0, strict=True):
        line = _gid(ax, f"cable:{cable}")
        assert (line.get_linestyle() != "-") == bool(slack)
    # A heavy payload: r T beyond the stall torque tau_s for some motors.
    payload = 12.0
    T = robot.static_tensions(robot.home, payload=payload)
    r = np.array([m["drum_radius"] for m in robot.motors])
    stall = np.array([m["stall_torque"] for m in robot.motors])
    over = r * np.abs(T) > stall
    assert over.any() and not over.all()
    scene = layout.static_scene(robot.home, payload=payload)
    assert [c.status == viz.STATUS_OVER_LIMIT for c in scene.cables] == list(over)
    fig = viz.robot_figure(robot, payload=payload, views=("top",))
    ax = fig.axes[0]
    assert [_gid(ax, f"halo:{c}").get_visible() for c in robot.cable_names] == list(over)
    assert "over torque limit: " + ", ".join(np.array(robot.cable_names)[over]) in (
        scene.describe_status()
    )


def _segment_distance(p0, p1, q0, q1, n=241):
    """Sampled minimum distance between two segments, refined around the best sample."""
    s = np.linspace(0.0, 1.0, n)
    P = p0 + s[:, None] * (p1 - p0)
    Q = q0 + s[:, None] * (q1 - q0)
    D = np.linalg.norm(P[:, None, :] - Q[None, :, :], axis=-1)
    i, j = np.unravel_index(np.argmin(D), D.shape)
    # refine on a finer local grid
    s_a = np.clip(np.linspace(s[i] - 2 / n, s[i] + 2 / n, 81), 0, 1)
    s_b = np.clip(np.linspace(s[j] - 2 / n, s[j] + 2 / n, 81), 0, 1)
    P = p0 + s_a[:, None] * (p1 - p0)
    Q = q0 + s_b[:, None] * (q1 - q0)
    return float(np.linalg.norm(P[:, None, :] - Q[None, :, :], axis=-1).min())


def test_close_pairs_are_every_pair_nearer_than_d_min(tmp_path):
    # d_min raised to 45 mm so that the home pose has close pairs.
    text = cablerobot.builtin_robot_toml("dual_stage").replace(
        "min_cable_distance = 0.002", "min_cable_distance = 0.045"
    )
    robot = cablerobot.Robot.from_toml(text, "dual_stage, d_min 45 mm")
    X = viz.parse_pose(robot, ["C=0.02,-0.01,-0.45,0,0,0.2"])
    world, routes = _file_points(text, X)
    segments = [
        (name, k, route[k], route[k + 1])
        for name, route in routes.items()
        for k in range(len(route) - 1)
    ]
    expected = {}
    for a in range(len(segments)):
        for b in range(a + 1, len(segments)):
            ca, ka, a0, a1 = segments[a]
            cb, kb, b0, b1 = segments[b]
            if {a0, a1} & {b0, b1}:
                continue  # segments meeting at a waypoint are not compared
            d = _segment_distance(world[a0], world[a1], world[b0], world[b1])
            expected[(ca, ka, cb, kb)] = d
    scene = viz.SceneLayout(robot).static_scene(X)
    found = {(c.cables[0], c.segments[0], c.cables[1], c.segments[1]): c for c in scene.contacts}
    assert 2 <= len(found) < len(expected)
    for key, d in expected.items():
        if key in found:
            assert found[key].distance == pytest.approx(d, abs=1e-6)
            assert found[key].distance < 0.045
            assert np.linalg.norm(np.subtract(*found[key].points)) == pytest.approx(
                found[key].distance, abs=1e-12
            )
        else:
            assert d >= 0.045 - 1e-6, f"{key} at {d} m is not reported"
    fig = viz.robot_figure(robot, X, views=("iso",))
    ax = fig.axes[0]
    for c in scene.contacts:
        line = _gid(ax, f"contact:{c.cables[0]}/{c.cables[1]}")
        np.testing.assert_allclose(np.column_stack(line.get_data_3d()), c.points)


def test_pose_parsing_reports_bad_input():
    robot = cablerobot.load_robot("dual_stage")
    X = viz.parse_pose(robot, ["C=0.01,0.02,-0.4", "B=0,0,-0.2,0.1,0,0"])
    assert X[6:9].tolist() == [0.01, 0.02, -0.4] and X[3] == 0.1
    for spec, message in (
        ("D=1,2,3", "BODY one of B, C"),
        ("C=1,2", "needs 3"),
        ("C=1,x,3", "not a number"),
        ("C=1,nan,3", "finite"),
    ):
        with pytest.raises(ValueError, match=message):
            viz.parse_pose(robot, [spec])


# ---- runs and animations ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    robot = cablerobot.load_robot("dual_stage")
    result = cablerobot.simulate(
        robot, cablerobot.paper_path(), payload=0.5, duration=0.1, output_dt=0.01
    )
    folder = tmp_path_factory.mktemp("run")
    npz, csv = str(folder / "run.npz"), str(folder / "run.csv")
    result.save_npz(npz)
    result.save_csv(csv)
    return robot, result, npz, csv


def test_saved_runs_load_with_their_robot(short_run, tmp_path):
    robot, result, npz, csv = short_run
    from_npz, owner = viz.load_run(npz)
    assert owner.name == "dual_stage" and owner.toml == robot.toml
    from_csv, _ = viz.load_run(csv, robot)
    for name in ("t", "X", "X_desired", "torques", "tensions", "torque_margin", "position_error"):
        np.testing.assert_array_equal(getattr(from_npz, name), getattr(result, name))
        np.testing.assert_array_equal(getattr(from_csv, name), getattr(result, name))
    with pytest.raises(ValueError, match="does not name its robot"):
        viz.load_run(csv)
    with pytest.raises(ValueError, match="not those of robot 'single_stage'"):
        viz.load_run(csv, cablerobot.load_robot("single_stage"))
    with pytest.raises(ValueError, match="is this the run's robot"):
        viz.load_run(npz, cablerobot.load_robot("single_stage"))
    with pytest.raises(ValueError, match=r"\.npz or \.csv"):
        viz.load_run(__file__)


def test_frame_indices():
    t = np.arange(0.0, 1.0001, 0.01)
    index = viz.frame_indices(t, fps=10, speed=0.5)
    assert len(index) == 21 and index[0] == 0 and index[-1] == 100
    np.testing.assert_array_equal(index, np.arange(0, 101, 5))
    assert len(viz.frame_indices(t, fps=25, speed=1.0, start=0.2, end=0.6)) == 11
    with pytest.raises(ValueError, match="inside the run"):
        viz.frame_indices(t, start=0.5, end=2.0)
    with pytest.raises(ValueError, match="at most"):
        viz.frame_indices(t, fps=1e6)


def test_gif_animation_has_the_expected_frames_and_size(short_run, tmp_path, capsys):
    from PIL import Image

    robot, result, npz, _ = short_run
    out = str(tmp_path / "run.gif")
    # 0.1 s of run at 0.1 simulated s per video s and 10 fps: one frame per 0.01 s sample.
    assert main(["animate", npz, "--out", out, "--fps", "10", "--speed", "0.1", "--dpi", "50"]) == 0
    assert "11 frames, 550 x 280 px" in capsys.readouterr().out
    with Image.open(out) as gif:
        assert gif.n_frames == 11
        assert gif.size == (550, 280)
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"))
        gif.seek(10)
        last = np.asarray(gif.convert("RGB"))
    assert (first != last).any()
    assert not [f for f in os.listdir(tmp_path) if "partial" in f]


@pytest.mark.system
def test_mp4_animation_has_the_expected_frames_and_size(short_run, tmp_path):
    if shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None:
        if os.environ.get("CI"):
            pytest.fail("ffmpeg is missing: scripts/setup.sh installs it")
        pytest.skip("no ffmpeg")
    robot, _, _, csv = short_run
    out = str(tmp_path / "run.mp4")
    args = ["animate", csv, "--robot", "dual_stage", "--out", out, "--fps", "20", "--speed", "0.2"]
    assert main(args + ["--dpi", "40", "--start", "0.02", "--end", "0.08"]) == 0
    probe = subprocess.run(
        [
            "ffprobe",
            "-v",
            "error",
            "-count_frames",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=nb_read_frames,width,height",
            "-of",
            "json",
            out,
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    stream = json.loads(probe.stdout)["streams"][0]
    # 0.06 s at 0.2 simulated s per video s and 20 fps: 6 frame steps, 7 frames.
    assert int(stream["nb_read_frames"]) == 7
    assert (stream["width"], stream["height"]) == (440, 224)


def test_animate_rejects_bad_output(short_run, tmp_path, capsys):
    _, _, npz, _ = short_run
    assert main(["animate", npz, "--out", str(tmp_path / "x.avi")]) == 2
    assert ".mp4 or .gif or .html or .png" in capsys.readouterr().err
    assert main(["show", "dual_stage", "--out", str(tmp_path / "x.jpg")]) == 2
    assert ".png or .html" in capsys.readouterr().err


def test_run_frame_figure_panels(short_run):
    robot, result, _, _ = short_run
    run = viz.run_samples(result, robot)
    fig = viz.run_frame_figure(run, robot, index=-1)
    ax3d, _, ax_err, ax_margin = fig.axes
    assert "t =   0.100 s" in [t.get_text() for t in ax3d.texts][-1]
    heights = [bar.get_height() for bar in ax_margin.patches]
    np.testing.assert_allclose(heights, result.torque_margin[-1])
    fig.canvas.draw()
    line = _gid(ax3d, "cable:q1")
    np.testing.assert_allclose(
        np.column_stack(line.get_data_3d()), robot.cable_points(result.X[-1])[0]
    )


# ---- interactive pages ----------------------------------------------------------------------------
def test_robot_page_hover_data_is_the_models():
    pytest.importorskip("plotly")
    robot = cablerobot.load_robot("dual_stage")
    X = viz.parse_pose(robot, ["C=0.02,0,-0.45"])
    fig = viz.robot_page(robot, X, payload=0.5)
    T = robot.static_tensions(X, payload=0.5)
    lengths = robot.cable_lengths(X)
    points = robot.cable_points(X)
    cables = {t.name: t for t in fig.data if t.type == "scatter3d" and t.customdata is not None}
    assert list(cables) == robot.cable_names
    for i, name in enumerate(robot.cable_names):
        trace = cables[name]
        row = trace.customdata[0]
        assert row[0] == name
        assert row[1] == pytest.approx(T[i]) and row[2] == pytest.approx(lengths[i])
        np.testing.assert_allclose(np.column_stack([trace.x, trace.y, trace.z]), points[i])
        assert "tension" in trace.hovertemplate and "length" in trace.hovertemplate


def test_run_page_has_a_frame_per_sample(short_run):
    pytest.importorskip("plotly")
    robot, result, _, _ = short_run
    fig = viz.run_page(viz.run_samples(result, robot), robot, max_frames=6)
    # 11 samples every 0.01 s, 6 frames: every other sample.
    names = [f"{0.02 * k:.3f}" for k in range(6)]
    assert [f.name for f in fig.frames] == names
    assert [s.label for s in fig.layout.sliders[0].steps] == [n[:-1] for n in names]
    last = fig.frames[-1]
    q1 = [d for d in last.data if getattr(d, "name", None) == "q1"][0]
    np.testing.assert_allclose(
        np.column_stack([q1.x, q1.y, q1.z]), robot.cable_points(result.X[-1])[0]
    )
    assert q1.customdata[0][1] == pytest.approx(result.tensions[-1, 0])


_PROBE = """<script>window.__errors = [];
window.addEventListener('error', function (e) { window.__errors.push(String(e.message)); });
</script>"""
_REPORT = """<script>
window.addEventListener('load', function () {
  var gd = document.querySelector('.js-plotly-plot');
  function report(extra) {
    var r = {errors: window.__errors, plots: document.querySelectorAll('.js-plotly-plot').length,
             gl: document.querySelectorAll('canvas').length};
    for (var k in extra) r[k] = extra[k];
    document.title = 'VIZ' + JSON.stringify(r);
  }
  var frames = gd && gd._transitionData ? gd._transitionData._frames : [];
  if (frames.length) {
    Plotly.animate(gd, [frames[frames.length - 1].name],
                   {frame: {duration: 0, redraw: true}, transition: {duration: 0}, mode: 'immediate'})
      .then(function () { report({frames: frames.length, animated: true}); },
            function (e) { window.__errors.push(String(e)); report({frames: frames.length}); });
  } else {
    report({frames: 0});
  }
});
</script>"""

_CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--window-size=1200,800",
    "--virtual-time-budget=15000",
]


def _chromium():
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("CI"):
        pytest.fail("chromium is missing: scripts/setup.sh installs it")
    pytest.skip("no chromium")


def _open_in_chromium(page, tmp_path):
    """The page's report (errors, plots, frames) from headless Chromium, and a screenshot."""
    browser = _chromium()
    with open(page, encoding="utf-8") as handle:
        html = handle.read()
    assert "<script src=" not in html.replace('<script src="data:', "")  # nothing to fetch
    probe = tmp_path / "probe.html"
    probe.write_text(
        html.replace("<head>", "<head>" + _PROBE, 1).replace("</body>", _REPORT + "</body>", 1),
        encoding="utf-8",
    )
    env = dict(os.environ, HOME=str(tmp_path))
    dom = subprocess.run(
        [browser, *_CHROMIUM_FLAGS, "--enable-logging=stderr", "--dump-dom", probe.as_uri()],
        capture_output=True,
        text=True,
        timeout=180,
        env=env,
    )
    match = re.search(r"<title>VIZ(.*?)</title>", dom.stdout, re.S)
    assert match, f"the page did not report: {dom.stderr[-2000:]}"
    report = json.loads(match.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert "Uncaught" not in dom.stderr, dom.stderr[-2000:]
    shot = tmp_path / "shot.png"
    subprocess.run(
        [browser, *_CHROMIUM_FLAGS, f"--screenshot={shot}", "file://" + os.path.abspath(page)],
        capture_output=True,
        timeout=180,
        env=env,
        check=True,
    )
    return report, imread(str(shot))


def _colourful_pixels(img, colour, tol=0.08):
    return int((np.abs(img[..., :3] - np.asarray(colour)[:3]).max(axis=-1) < tol).sum())


def test_robot_page_opens_in_a_headless_browser(tmp_path, capsys):
    pytest.importorskip("plotly")
    page = str(tmp_path / "dual_stage.html")
    assert main(["show", "dual_stage", "--payload", "0.5", "--out", page]) == 0
    report, img = _open_in_chromium(page, tmp_path)
    assert report["errors"] == [] and report["plots"] == 1 and report["gl"] >= 1
    # Not blank: the most and least tensioned cables' colours are on screen, and the image
    # is not one colour.
    robot = cablerobot.load_robot("dual_stage")
    T = robot.static_tensions(robot.home, payload=0.5)
    cmap, norm = viz.static.tension_colormap(), viz.static.tension_norm(T)
    assert img.shape[:2] == (800, 1200)
    assert img[..., :3].std() > 0.05
    for tension in (T.min(), T.max()):
        assert _colourful_pixels(img, cmap(norm(tension))) > 200


def test_run_page_opens_and_animates_in_a_headless_browser(short_run, tmp_path):
    pytest.importorskip("plotly")
    _, _, npz, _ = short_run
    page = str(tmp_path / "run.html")
    assert main(["animate", npz, "--out", page]) == 0
    report, img = _open_in_chromium(page, tmp_path)
    assert report["errors"] == [] and report["animated"] is True
    assert report["frames"] == 11
    assert img[..., :3].std() > 0.05
    # the torque-margin bars (green) are drawn
    assert _colourful_pixels(img, (0x2C / 255, 0xA0 / 255, 0x2C / 255)) > 500
