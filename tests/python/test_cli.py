"""The command line with the real model and simulator: check, simulate, dlcc, progress."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import cablerobot
import numpy as np
import pytest
from cablerobot.cli import main

EXE = os.path.join(os.path.dirname(sys.executable), "cablerobot")


def _run(*args, timeout=600):
    proc = subprocess.run(
        [EXE, *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=dict(os.environ, OPENBLAS_NUM_THREADS="1"),
    )
    return proc


def test_check_builtin_json_matches_the_model():
    proc = _run("check", "dual_stage", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    robot = cablerobot.load_robot("dual_stage")
    tensions = robot.static_tensions(robot.home)
    assert out["valid"] and out["statically_feasible"]
    assert list(out["static_tensions"]) == list(robot.cable_names)
    assert np.allclose(list(out["static_tensions"].values()), tensions)
    assert all(out["tensions_positive"].values())
    assert out["condition_number"] == pytest.approx(robot.wrench_condition_number(robot.home))
    # static capacity at home: the payload where the first motor stalls, checked here from
    # the tensions at that payload
    m = out["static_capacity_kg"]
    t_at = robot.static_tensions(robot.home, payload=m)
    stall = robot.motors[0]["stall_torque"] / robot.motors[0]["drum_radius"]
    assert t_at.max() == pytest.approx(stall, rel=1e-9)


def test_check_robot_file_text_and_infeasible_payload(tmp_path, capsys):
    path = tmp_path / "robot.toml"
    path.write_text(cablerobot.builtin_robot_toml("single_stage"))
    assert main(["check", str(path)]) == 0
    text = capsys.readouterr().out
    assert "valid" in text and "statically feasible at home" in text
    assert "condition number" in text
    # 20 kg is beyond the stall torque at home: valid file, exit 1
    assert main(["check", str(path), "--payload", "20", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["valid"] and not out["statically_feasible"]
    assert not all(out["torques_within_stall"].values())


def test_simulate_json_summary_and_outputs(tmp_path, capsys):
    npz, csv = tmp_path / "run.npz", tmp_path / "run.csv"
    argv = [
        "simulate",
        "--robot",
        "single_stage",
        "--payload",
        "0.5",
        "--duration",
        "1.0",
        "--output-dt",
        "0.01",
        "--json",
    ]
    assert main(argv + ["--out", str(npz)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["end_time_s"] == pytest.approx(1.0)
    for key in ("max_position_error", "min_torque_margin", "min_tension", "min_cable_distance"):
        assert "value" in out["summary"][key] and "time" in out["summary"][key]
    assert out["feasible"] is True
    assert set(out["constraints"]) == {"torque", "accuracy", "tension", "interference"}
    saved = cablerobot.SimulationResult.load_npz(npz)
    assert saved.t[-1] == pytest.approx(1.0)
    assert out["summary"]["min_tension"]["value"] == pytest.approx(saved.min_tension.min())
    assert main(argv + ["--out", str(csv)]) == 0
    capsys.readouterr()
    header = csv.read_text().splitlines()[0].split(",")
    assert header[0] == "t" and len(csv.read_text().splitlines()) == len(saved.t) + 1


def test_simulate_example_of_the_issue():
    proc = _run(
        "simulate", "--robot", "dual_stage", "--controller", "sdre", "--payload", "0.5", "--json"
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["end_time_s"] == pytest.approx(20.0)
    assert out["path"]["middle_offset"] == [0.0, 0.0, -0.2]
    assert out["summary"]["max_position_error"]["value"] < 1e-3
    assert out["summary"]["min_torque_margin"]["value"] > 0
    assert proc.stderr == ""


def test_dlcc_example_of_the_issue():
    proc = _run("dlcc", "--robot", "single_stage", "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["status"] == "converged"
    assert 3.0 < out["payload_kg"] < 7.0
    assert out["upper_kg"] - out["payload_kg"] <= 0.01
    assert out["binding"]["constraint"] == "torque"
    assert out["binding"]["names"][0] in cablerobot.load_robot("single_stage").cable_names
    assert out["num_runs"] == len(out["history"])
    assert proc.stderr == ""


def test_dlcc_options_and_progress_only_on_a_terminal(capsys, monkeypatch):
    argv = [
        "dlcc",
        "--robot",
        "single_stage",
        "--controller",
        "open_loop",
        "--unknown-payload",
        "--constraints",
        "accuracy",
        "--max-error",
        "0.002",
        "--duration",
        "1.0",
        "--output-dt",
        "0.01",
        "--tolerance",
        "0.002",
        "--probe-payload",
        "0.05",
    ]
    assert main(argv + ["--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["constraints"] == ["accuracy"]
    assert out["limits"]["max_tracking_error"] == 0.002
    assert out["model_payload"] == 0.0
    assert out["binding"]["constraint"] == "accuracy"
    assert captured.err == ""  # stdout is not a terminal here: no progress bar
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True)
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "DLCC =" in captured.out and "binding: accuracy" in captured.out
    assert "run" in captured.err  # the tqdm bar, on stderr
    assert main(argv + ["--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_paper_command_writes_its_figures_and_table(tmp_path):
    # One study through the entry point (the whole set runs in test_paper_studies.py with 2 s runs,
    # and in full with `cablerobot paper --out DIR`).
    out = tmp_path / "paper"
    proc = _run("paper", "--out", str(out), "--only", "fig08")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # not a terminal: no progress bar
    assert sorted(os.listdir(out)) == ["fig08_torques.png", "results.json", "results.md"]
    table = json.loads((out / "results.json").read_text())
    assert [r["study"] for r in table["rows"]] == ["Fig. 8"]
    assert "wrote 3 files" in proc.stdout
