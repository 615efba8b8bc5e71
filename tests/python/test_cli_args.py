"""Bad command-line input: a one-line message on stderr and exit code 2."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from cablerobot.cli import build_parser, main

BAD = [
    ([], "required"),
    (["frobnicate"], "invalid choice"),
    (["simulate", "--payload", "-1"], "--payload"),
    (["simulate", "--payload", "nan"], "--payload"),
    (["simulate", "--controller", "pid"], "unknown controller 'pid'"),
    (["simulate", "--middle", "up"], "--middle"),
    (["simulate", "--middle-offset", "0", "0"], "--middle-offset"),
    (["simulate", "--out", "run.txt"], "--out must end in .npz or .csv"),
    (["simulate", "--duration", "0"], "--duration"),
    (["simulate", "--payload", "-1"], "expected a finite number >= 0, got '-1'"),
    (["simulate", "--duration", "0"], "expected a finite number > 0, got '0'"),
    (["simulate", "--middle-scale", "inf"], "expected a finite number, got 'inf'"),
    (["simulate", "--rtol", "abc"], "expected a number, got 'abc'"),
    (["dlcc", "--tolerance", "abc"], "--tolerance"),
    (["dlcc", "--constraints", "torque,speed"], "--constraints"),
    (["dlcc", "--unknown-payload", "--model-payload", "1"], "not allowed with"),
    (["dlcc", "--probe-payload", "5", "--max-payload", "2"], "--probe-payload"),
    (["check"], "ROBOT"),
    (["paper"], "--out"),
    (["paper", "--out", "x", "--jobs", "0"], "--jobs"),
    (["paper", "--out", "x", "--only", "fig99"], "unknown study 'fig99'"),
]


@pytest.mark.parametrize("argv, needle", BAD)
def test_bad_arguments_exit_2_with_one_line(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written by a rejected command
    with pytest.raises(SystemExit) as exc:
        code = main(argv)
        raise SystemExit(code)
    assert exc.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("cablerobot")
    assert needle in lines[0]
    assert "Traceback" not in captured.err
    assert os.listdir(tmp_path) == []


def test_bad_robot_file_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 3\n[[bodies]]\nmass = 'heavy'\n")
    for argv in (
        ["check", str(bad)],
        ["check", str(tmp_path / "missing.toml")],
        ["check", "no_such_builtin"],
        ["simulate", "--robot", str(bad)],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"cablerobot {argv[0]}: error:"), err


@pytest.mark.system
def test_entry_point_and_module_exit_2():
    exe = os.path.join(os.path.dirname(sys.executable), "cablerobot")
    for cmd in (
        [exe, "simulate", "--payload", "-2"],
        [sys.executable, "-m", "cablerobot", "simulate", "--payload", "-2"],
    ):
        if not os.path.exists(cmd[0]):
            pytest.fail(f"the console script {cmd[0]} is not installed")
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2
        assert proc.stdout == ""
        assert len(proc.stderr.strip().splitlines()) == 1
        assert "--payload" in proc.stderr


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("check", "simulate", "dlcc", "paper"):
        assert cmd in out
    sub = build_parser()
    assert sub.prog == "cablerobot"
