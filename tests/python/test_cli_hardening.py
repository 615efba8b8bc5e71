"""Issue 22, H15-H17 and H20 (the failures of bad input are rows of docs/bad-input.md, ids
``cli-``): a run's CSV whose names hold commas or quotes animates; a '$' in a name is drawn as
written; a robot whose static tensions cannot be computed is drawn with its tensions marked
unknown; every atomic writer creates its files with the umask's mode."""

from __future__ import annotations

import contextlib
import io
import os
import pathlib
import re
import stat

import cablerobot
import numpy as np
import pytest
from cablerobot.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
SINGLE = cablerobot.builtin_robot_toml("single_stage")


def _cli(*args: str):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def _renamed(text: str, names: dict) -> str:
    """The robot file with cables (and the robot) renamed: `name = "v1"` -> the new name."""
    for old, new in names.items():
        quoted = new.replace("\\", "\\\\").replace('"', '\\"')
        line = f'name = "{quoted}"'
        pattern = re.compile(rf'^name = "{re.escape(old)}"', re.M)
        text, count = pattern.subn(lambda _, line=line: line, text, count=1)
        assert count == 1, old
    return text


def test_animate_reads_the_csv_of_its_own_run_with_commas_and_quotes_in_names(tmp_path):
    # H15: the writer quotes such names (RFC 4180); the reader split the header on commas.
    names = {"v1": 'q1, "left"', "v2": "v2,b"}
    robot_path = tmp_path / "robot.toml"
    robot_path.write_text(_renamed(SINGLE, names))
    robot = cablerobot.load_robot(str(robot_path))
    result = cablerobot.simulate(
        robot, cablerobot.paper_path(), "open_loop", duration=0.05, output_dt=0.01
    )
    csv_path = tmp_path / "run.csv"
    result.save_csv(str(csv_path))
    assert '"tension[q1, ""left""]"' in csv_path.read_text().splitlines()[0]
    from cablerobot import viz

    run, _ = viz.load_run(str(csv_path), robot)
    np.testing.assert_array_equal(run.tensions, np.asarray(result.tensions))
    np.testing.assert_array_equal(run.X, np.asarray(result.X))
    code, out, err = _cli(
        "animate", str(csv_path), "--robot", str(robot_path), "--out", str(tmp_path / "f.png")
    )
    assert code == 0, err
    assert (tmp_path / "f.png").stat().st_size > 0


def test_show_draws_dollar_signs_in_names_as_written(tmp_path):
    # H16: matplotlib parsed "$\frac{$" as mathtext and failed.
    text = _renamed(SINGLE, {"single_stage": "robot $\\frac{$", "v1": "$x$"})
    robot_path = tmp_path / "robot.toml"
    robot_path.write_text(text)
    robot = cablerobot.load_robot(str(robot_path))
    assert robot.name == "robot $\\frac{$"
    code, _, err = _cli("show", str(robot_path), "--out", str(tmp_path / "r.png"))
    assert code == 0, err
    from cablerobot import viz

    fig = viz.robot_figure(robot)
    texts = [t for t in fig.findobj(lambda a: hasattr(a, "get_text")) if "$" in t.get_text()]
    assert texts and all(not t._parse_math for t in texts)  # shown as written
    assert any(t.get_text().startswith("robot $\\frac{$") for t in texts)


def _singular_robot() -> str:
    """single_stage with C's home in the plane of the anchors: every cable is horizontal,
    nothing holds C up, the cable Jacobian has a zero row (singular)."""
    old = "home = [0.0, 0.0, -0.45, 0.0, 0.0, 0.0]"
    assert old in SINGLE
    return SINGLE.replace(old, "home = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]")


def test_show_draws_a_robot_whose_static_tensions_cannot_be_computed(tmp_path):
    # H17: "static_tensions fails: the cable Jacobian L is singular" ended `show`.
    path = tmp_path / "robot.toml"
    path.write_text(_singular_robot())
    robot = cablerobot.load_robot(str(path))
    with pytest.raises(RuntimeError, match="singular"):
        robot.static_tensions(robot.home)
    for out in ("r.png", "r.html"):
        code, stdout, err = _cli("show", str(path), "--out", str(tmp_path / out))
        assert code == 0, err
        assert "tensions unknown" in stdout
        assert (tmp_path / out).stat().st_size > 0
    from cablerobot import viz
    from cablerobot.viz.scene import STATUS_UNKNOWN

    scene = viz.SceneLayout(robot).static_scene(robot.home)
    assert scene.tensions_unknown and "singular" in scene.tensions_unknown
    assert all(c.status == STATUS_UNKNOWN for c in scene.cables)
    assert np.all(np.isnan(scene.tensions))
    np.testing.assert_allclose([c.length for c in scene.cables], robot.cable_lengths(robot.home))
    assert scene.describe_status().startswith("tensions unknown (")
    fig = viz.robot_figure(robot)
    assert any("tensions unknown" in t.get_text() for t in fig.texts)


@pytest.fixture
def umask_027():
    old = os.umask(0o027)
    try:
        yield 0o640
    finally:
        os.umask(old)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_atomic_writes_honour_the_umask(tmp_path, umask_027):
    # H20: import caspr, study report and optimize made 0600 whatever the umask (mkstemp);
    # simulate (C++) and the viz writers made 0644 whatever the umask.
    from cablerobot import caspr
    from cablerobot.optimize.search import write_atomic

    expected = umask_027
    data = ROOT / "tests" / "python" / "data" / "caspr"
    out = tmp_path / "cogiro.toml"
    caspr.import_caspr(
        str(data / "CoGiRo_bodies.xml"), str(data / "CoGiRo_cables.xml"), out=str(out)
    )
    write_atomic(tmp_path / "opt" / "results.md", "x")
    result = cablerobot.simulate(
        cablerobot.load_robot("single_stage"),
        cablerobot.paper_path(),
        "open_loop",
        duration=0.02,
        output_dt=0.01,
    )
    result.save_csv(str(tmp_path / "run.csv"))
    result.save_npz(str(tmp_path / "run.npz"))
    from cablerobot import viz

    robot = cablerobot.load_robot("single_stage")
    viz.save_png(viz.robot_figure(robot), str(tmp_path / "r.png"))
    viz.write_html(viz.robot_page(robot), str(tmp_path / "r.html"))
    code, _, err = _cli(
        "workspace", "single_stage", "--resolution", "3", "--out", str(tmp_path / "ws")
    )
    assert code == 0, err
    from cablerobot.study.report import _atomic_write as report_writer

    report_writer(str(tmp_path / "report.md"), "# report\n")
    # the study's own two writers: a report figure and a run's time series
    from types import SimpleNamespace

    from cablerobot.study.report import _save as save_report_figure
    from cablerobot.study.store import Store
    from matplotlib.figure import Figure

    save_report_figure(Figure(figsize=(1, 1)), str(tmp_path / "figure.png"))
    series_dir = tmp_path / "study.db.series"
    Store._write_series(SimpleNamespace(series_dir=str(series_dir)), "k", {"x": np.zeros(2)})  # type: ignore[arg-type]
    files = [
        out,
        tmp_path / "opt" / "results.md",
        tmp_path / "run.csv",
        tmp_path / "run.npz",
        tmp_path / "r.png",
        tmp_path / "r.html",
        tmp_path / "ws" / "map.npz",
        tmp_path / "ws" / "map.png",
        tmp_path / "ws" / "summary.json",
        tmp_path / "report.md",
        tmp_path / "figure.png",
        series_dir / "k.npz",
    ]
    assert {str(f): oct(_mode(f)) for f in files} == {str(f): oct(expected) for f in files}
    left = [p.name for p in tmp_path.rglob("*") if "tmp" in p.name or "partial" in p.name]
    assert left == []


def test_the_shared_temporary_file_takes_the_umask(tmp_path, umask_027):
    from cablerobot._outputs import atomic_output, create_temporary, write_file

    fd, name = create_temporary(tmp_path, ".x.tmp-")
    os.close(fd)
    write_file(tmp_path / "w.txt", "x", "test")
    with atomic_output(tmp_path / "a.bin", "test") as f:
        f.write(b"x")
    for path in (name, tmp_path / "w.txt", tmp_path / "a.bin"):
        assert _mode(path) == umask_027, path
    os.umask(0o002)
    write_file(tmp_path / "g.txt", "x", "test")
    assert _mode(tmp_path / "g.txt") == 0o664
