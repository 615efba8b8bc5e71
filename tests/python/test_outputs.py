"""Output files (issue 9, items 4 and 6): the one CSV layout with RFC 4180 quoting from both
writers, outputs written to exactly the path given, atomically, and OS errors as one line."""

from __future__ import annotations

import contextlib
import csv
import io
import os
import pathlib
import subprocess

import cablerobot
import numpy as np
import pytest
from cablerobot.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
RUN = os.environ.get("CABLEROBOT_RUN") or str(ROOT / "build" / "cpp" / "cpp" / "cablerobot-run")
SCENARIO = ROOT / "tests" / "cpp" / "data" / "scenario_short.toml"


def _quoted_robot(tmp_path):
    text = cablerobot.builtin_robot_toml("dual_stage")
    first = text.index('name = "', text.index("[[cables]]"))
    end = text.index('"', first + len('name = "'))
    text = text[:first] + 'name = "q1, left \\"a\\""' + text[end + 1 :]
    path = tmp_path / "quoted.toml"
    path.write_text(text, encoding="utf-8")
    return cablerobot.load_robot(str(path)), path


def _read_csv(path):
    with open(path, encoding="utf-8", newline="") as f:
        return list(csv.reader(f))


def test_names_that_need_quoting_keep_the_csv_rectangular(tmp_path):
    robot, _ = _quoted_robot(tmp_path)
    assert robot.cable_names[0] == 'q1, left "a"'
    result = cablerobot.simulate(robot, cablerobot.paper_path(), "open_loop", duration=0.01)
    out = tmp_path / "run.csv"
    result.save_csv(out)
    rows = _read_csv(out)
    assert rows[0] == list(result.columns)
    assert 'torque[q1, left "a"]' in rows[0]
    assert {len(r) for r in rows} == {len(result.columns)}
    table = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(table, result.table())  # 17 digits read back exactly


@pytest.mark.system
@pytest.mark.skipif(not os.access(RUN, os.X_OK), reason="cablerobot-run not built")
def test_executable_writes_the_same_quoted_header(tmp_path):
    robot, path = _quoted_robot(tmp_path)
    out = tmp_path / "exe.csv"
    proc = subprocess.run(
        [RUN, str(path), str(SCENARIO), "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    rows = _read_csv(out)
    assert rows[0] == list(cablerobot._core.sample_column_names(robot._core))
    assert {len(r) for r in rows} == {len(rows[0])}


def _cli(*args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def test_out_is_written_to_exactly_the_path_given(tmp_path):
    target = tmp_path / "run.NPZ"
    code, out, _ = _cli(
        "simulate", "--robot", "single_stage", "--duration", "0.01", "--out", str(target)
    )
    assert code == 0
    assert f"saved {target}" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.NPZ"]  # no run.NPZ.npz, no temp
    loaded = cablerobot.SimulationResult.load_npz(target)
    assert loaded.t[-1] == pytest.approx(0.01)


def test_a_full_disk_or_a_device_is_one_line_not_a_traceback(tmp_path):
    result = cablerobot.simulate(
        cablerobot.load_robot("single_stage"), cablerobot.paper_path(), "open_loop", duration=0.01
    )
    with pytest.raises(cablerobot.OutputError, match="cannot write '/dev/full'"):
        result.save_csv("/dev/full")
    with pytest.raises(OSError, match="cannot write '/dev/full'"):
        result.save_npz("/dev/full")
    existing = tmp_path / "keep.csv"
    existing.write_text("old\n")
    with pytest.raises(cablerobot.OutputError):
        result.save_csv(str(existing) + "/under.csv")
    assert existing.read_text() == "old\n"
