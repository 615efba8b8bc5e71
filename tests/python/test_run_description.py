"""One run description (issue 23 item 1): the C++ field list of the run settings drives the
scenario reader, the binding, simulate's keywords, RunOptions, study files and the CLI's
simulation group; the scenario is one typed, picklable value parsed by C++ alone."""

from __future__ import annotations

import argparse
import os
import pathlib
import pickle
import subprocess

import cablerobot
import numpy as np
import pytest
from cablerobot import _core, run_settings, study
from cablerobot.dlcc import RUN_OPTION_FIELDS, RunOptions

ROOT = pathlib.Path(__file__).resolve().parents[2]
RUN = os.environ.get("CABLEROBOT_RUN") or str(ROOT / "build" / "cpp" / "cpp" / "cablerobot-run")

# Each field of the files' tables at a value other than its default (what the tests set).
GIVEN = {
    "gain_hold": "zero_order",
    "max_gain_interval": 0.005,
    "gain_tolerance": 1e-4,
    "restart_at_gain_update": True,
    "atol_velocity": 1e-6,
    "max_steps": 123456,
}


def _toml(values):
    lines = []
    for name, value in values.items():
        _, key = run_settings.FILE_FIELDS[name]
        text = (
            f'"{value}"'
            if isinstance(value, str)
            else str(value).lower()
            if isinstance(value, bool)
            else repr(value)
        )
        lines.append(f"{key} = {text}")
    return "\n".join(lines) + "\n"


def test_the_field_list_is_the_binding_s_fields_and_every_file_field_is_read():
    names = tuple(f["name"] for f in _core.RUN_SETTING_FIELDS)
    assert names == _core.SimulationSettings._fields
    # every field with a table is read from it (the gain settings included)
    assert {"gain_hold", "max_gain_interval", "gain_tolerance"} <= set(run_settings.FILE_FIELDS)
    robot = cablerobot.load_robot("dual_stage")
    defaults = _core.SimulationSettings()
    s = cablerobot.parse_scenario("[timing]\n" + _toml(GIVEN), robot)
    for name, value in GIVEN.items():
        got = getattr(s.simulation, name)
        got = got.name if hasattr(type(got), "__members__") else got
        assert got == value, name
        assert getattr(defaults, name) != getattr(s.simulation, name), name


def test_simulate_takes_every_field_by_name_and_a_settings_value():
    robot = cablerobot.load_robot("single_stage")
    path = cablerobot.paper_path()
    fields = dict(duration=0.05, gain_hold="zero_order", gain_tolerance=1e-4, output_dt=0.01)
    by_keyword = cablerobot.simulate(robot, path, "sdre", **fields)
    value = cablerobot.SimulationSettings(**fields)
    by_value = cablerobot.simulate(robot, path, "sdre", settings=value)
    np.testing.assert_array_equal(by_keyword.X, by_value.X)
    assert by_value.settings["gain_hold_used"] == "zero_order"
    assert by_value.controller_diagnostics.gain_solves_skipped > 0  # the tolerance arrived
    # keywords change the fields of the value given; the value itself is not modified
    changed = cablerobot.simulate(robot, path, settings=value, gain_hold="first_order")
    assert changed.settings["gain_hold_used"] == "first_order"
    assert value.gain_hold.name == "zero_order"
    with pytest.raises(ValueError, match="simulate fails: unknown setting 'gain_hodl'"):
        cablerobot.simulate(robot, path, gain_hodl="zero_order")
    with pytest.raises(ValueError, match="simulate fails: settings must be a SimulationSettings"):
        cablerobot.simulate(robot, path, settings={"duration": 1.0})  # type: ignore[arg-type]


def test_a_scenario_is_one_picklable_value_and_runs_as_simulate_does(tmp_path):
    robot = cablerobot.load_robot("dual_stage")
    text = (
        "duration = 0.05\n[controller]\ntype = 'sdre'\nR = 0.2\n[payload]\nplant = 0.5\n"
        "model = 0.25\n[trajectory]\nrotation = true\n[timing]\noutput_dt = 0.005\n"
        "gain_hold = 'zero_order'\n[plant]\nsaturate_motors = true\n"
    )
    file = tmp_path / "s.toml"
    file.write_text(text, encoding="utf-8")
    scenario = cablerobot.read_scenario(file, robot)
    assert isinstance(scenario, cablerobot.Scenario)
    assert pickle.loads(pickle.dumps(scenario)) == scenario
    assert scenario == cablerobot.parse_scenario(text, robot, str(file), str(tmp_path))
    assert scenario.controller.type.name == "sdre"
    np.testing.assert_array_equal(scenario.controller.R, 0.2 * np.eye(robot.num_cables))
    assert scenario.simulation.payload == 0.5 and scenario.controller.model_payload == 0.25
    run = cablerobot.run_scenario(robot, scenario)
    direct = cablerobot.simulate(
        robot,
        cablerobot.paper_path(rotation=True),
        cablerobot.SDRE(R=0.2),
        payload=0.5,
        model_payload=0.25,
        duration=0.05,
        output_dt=0.005,
        gain_hold="zero_order",
        saturate_motors=True,
    )
    np.testing.assert_array_equal(run.X, direct.X)
    np.testing.assert_array_equal(run.torques, direct.torques)
    assert run.settings["saturate_motors"] is True
    with pytest.raises(ValueError, match=r"<string>:2: timing\.gain_hold: expected"):
        cablerobot.parse_scenario("[timing]\ngain_hold = 'hold'\n", robot)


def test_run_options_have_every_field_of_the_list_but_the_search_s_own():
    own = {"payload", "stop_on_violation", "constraints", "initial_state"}
    assert set(RUN_OPTION_FIELDS) == set(_core.SimulationSettings._fields) - own
    options = RunOptions(**{k: v for k, v in GIVEN.items() if k in RUN_OPTION_FIELDS})
    assert options.kwargs() == GIVEN
    assert pickle.loads(pickle.dumps(options)) == options
    assert options.replace(gain_tolerance=0.0).gain_tolerance == 0.0
    settings = options.settings()
    assert settings.max_steps == 123456 and settings.gain_hold.name == "zero_order"
    with pytest.raises(ValueError, match="RunOptions fails: max_gain_interval must be a finite"):
        RunOptions(max_gain_interval=0.0)


STUDY = """
name = "t"
duration = 0.05
[trajectory]
duration = 2.0
[timing]
output_dt = 0.01
gain_hold = "zero_order"
gain_tolerance = 1e-4
[plant]
saturate_motors = true
[payload]
model = 0.25
[design]
n = 2
"""


def test_a_study_file_reads_every_table_a_scenario_file_does_and_passes_it_to_the_runs(
    monkeypatch, tmp_path
):
    spec = study.parse_study(STUDY)
    assert spec.settings == {
        "gain_hold": "zero_order",
        "gain_tolerance": 1e-4,
        "saturate_motors": True,
    }
    # Without such settings the run inputs keep the keys every study had (same study ids).
    plain = study.parse_study(
        STUDY.replace('gain_hold = "zero_order"\ngain_tolerance = 1e-4\n', "").replace(
            "[plant]\nsaturate_motors = true\n", ""
        )
    )
    assert "settings" not in plain.run_inputs()
    assert plain.timing == {
        "timing": "continuous",
        "gain_rate": 1000.0,
        "control_rate": 1000.0,
        "output_dt": 0.01,
        "rtol": 1e-8,
        "atol": 1e-10,
        "stop_on_violation": False,
    }
    # A field set in the study file reaches the run (and the nested DLCC's runs).
    from cablerobot.study.runs import closed_loop

    calls = []
    real = cablerobot.simulation.simulate

    def recording(*args, **kwargs):
        calls.append(kwargs)
        return real(*args, **kwargs)

    # study.runs and the DLCC search call simulate by the name they import
    monkeypatch.setattr(cablerobot.study.runs, "simulate", recording)
    monkeypatch.setattr(cablerobot.dlcc, "simulate", recording)
    out = closed_loop(spec.run_inputs(), {})
    assert calls and all(c["gain_hold"] == "zero_order" for c in calls)
    assert calls[0]["saturate_motors"] is True and calls[0]["gain_tolerance"] == 1e-4
    assert out.metrics["max_tracking_error"] >= 0
    # A sampled trajectory, as in a scenario file: its file's hash is in the run inputs.
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path(duration=2.0)
    t = np.linspace(0.0, 2.0, 41)
    X = np.array([path.evaluate(tk, robot)[0] for tk in t])
    csv = tmp_path / "path.csv"
    np.savetxt(csv, np.column_stack([t, X]), delimiter=",")
    text = STUDY.replace(
        "[trajectory]\nduration = 2.0\n", "[trajectory]\ntype = 'samples'\nfile = 'path.csv'\n"
    )
    sampled = study.parse_study(text, "s.toml", str(tmp_path))
    assert sampled.trajectory["type"] == "samples" and "file_sha256" in sampled.trajectory
    calls.clear()
    out = closed_loop(sampled.run_inputs(), {})
    assert out.metrics["max_tracking_error"] < 1e-2
    with pytest.raises(study.StudyFileError, match=r"s\.toml:\d+: plant\.noise_seed: expected"):
        study.parse_study(STUDY.replace("saturate_motors = true", "noise_seed = -1"), "s.toml")


def test_the_cli_s_simulation_group_is_the_field_list_s_timing_table():
    from cablerobot.cli._run_options import _add_timing, _simulation_options

    parser = argparse.ArgumentParser()
    _add_timing(parser)
    flags = {a.dest: a.option_strings[0] for a in parser._actions if a.option_strings}
    # today's flag names are kept; every other [timing] field is --<field-name>
    assert flags["timing"] == "--timing" and flags["gain_rate"] == "--gain-rate"
    for name, (table, _) in run_settings.FILE_FIELDS.items():
        if table == "timing" and name != "stop_on_violation":
            assert flags[name] == "--" + name.replace("_", "-")
    args = parser.parse_args(
        ["--gain-hold", "zero_order", "--max-steps", "1000", "--max-gain-interval", "0.01"]
    )
    options = _simulation_options(args)
    assert options.kwargs() == {
        "gain_hold": "zero_order",
        "max_steps": 1000,
        "max_gain_interval": 0.01,
    }
    assert _simulation_options(parser.parse_args([])).kwargs() == {}


@pytest.mark.skipif(not os.access(RUN, os.X_OK), reason="cablerobot-run not built")
def test_the_executable_takes_the_gain_settings(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        "duration = 0.05\n[timing]\noutput_dt = 0.005\ngain_hold = 'zero_order'\n",
        encoding="utf-8",
    )
    out = tmp_path / "samples.csv"
    proc = subprocess.run(
        [RUN, "dual_stage", str(scenario), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    samples = np.loadtxt(out, delimiter=",", skiprows=1)
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path()
    held = cablerobot.simulate(robot, path, duration=0.05, output_dt=0.005, gain_hold="zero_order")
    default = cablerobot.simulate(robot, path, duration=0.05, output_dt=0.005)
    np.testing.assert_allclose(samples, held.table(), rtol=1e-12, atol=1e-15)
    assert not np.array_equal(held.X, default.X)  # the setting changes the run


# ---- the demonstration: a run option added through the field list alone ------------------
def test_max_step_reaches_simulate_scenario_and_study_files_the_cli_and_the_executable(tmp_path):
    # CVODE's largest step (max_step, 0: unlimited): one member, one line of the C++ list.
    robot = cablerobot.load_robot("single_stage")
    path = cablerobot.paper_path()
    run = dict(duration=0.1, output_dt=0.05)
    free = cablerobot.simulate(robot, path, **run)
    limited = cablerobot.simulate(robot, path, max_step=1e-3, **run)
    # at least duration / max_step steps, more than the run left to its own steps, the same
    # motion within the integrator's tolerance
    assert limited.integrator.steps >= 0.1 / 1e-3 > free.integrator.steps
    np.testing.assert_allclose(limited.X, free.X, atol=1e-7)
    assert limited.settings["max_step"] == 1e-3
    with pytest.raises(ValueError, match="simulate fails: max_step must be a finite number >= 0"):
        cablerobot.simulate(robot, path, max_step=-1.0, **run)
    # scenario files
    dual = cablerobot.load_robot("dual_stage")
    scenario = cablerobot.parse_scenario("[timing]\nmax_step = 0.002\n", dual)
    assert scenario.simulation.max_step == 0.002
    with pytest.raises(ValueError, match=r"timing\.max_step: expected a number >= 0, got -1"):
        cablerobot.parse_scenario("[timing]\nmax_step = -1\n", dual)
    # study files, to the runs
    spec = study.parse_study(STUDY.replace("[timing]\n", "[timing]\nmax_step = 0.002\n"))
    assert spec.settings["max_step"] == 0.002
    # RunOptions and the CLI's --max-step
    assert RunOptions(max_step=0.002).settings().max_step == 0.002
    from cablerobot.cli._run_options import _add_timing, _simulation_options

    parser = argparse.ArgumentParser()
    _add_timing(parser)
    assert _simulation_options(parser.parse_args(["--max-step", "0.002"])).max_step == 0.002
    # cablerobot-run: the steps it reports follow the bound
    if os.access(RUN, os.X_OK):
        file = tmp_path / "s.toml"
        file.write_text("duration = 0.1\n[timing]\noutput_dt = 0.05\nmax_step = 1e-3\n")
        proc = subprocess.run([RUN, "dual_stage", str(file)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        steps = int(proc.stdout.split("integrator: ")[1].split(" steps")[0])
        assert steps >= 100
