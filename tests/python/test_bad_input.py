"""docs/bad-input.md, row by row: every kind of bad input is reproduced here and gets the
error class, the message and the exit code its row of the table says (issue 9: each of
these failed, crashed, hung, or gave a traceback or a wrong class before)."""

from __future__ import annotations

import contextlib
import io
import json
import os
import pathlib
import re
import subprocess
from typing import Callable, Dict, Optional, Tuple

import cablerobot
import numpy as np
import pytest
from cablerobot.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "bad-input.md"
DATA = ROOT / "tests" / "cpp" / "data"
RUN = os.environ.get("CABLEROBOT_RUN") or str(ROOT / "build" / "cpp" / "cpp" / "cablerobot-run")
SINGLE = cablerobot.builtin_robot_toml("single_stage")

Outcome = Tuple[str, str, Optional[int]]  # error class, message, exit code (None: no command)


def _rows() -> Dict[str, Tuple[str, str, str]]:
    rows = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 5 or cells[0] in ("id", "") or set(cells[0]) <= {"-"}:
            continue
        rows[cells[0]] = (cells[2], cells[3].strip("`"), cells[4])
    return rows


def _shape(text: str) -> "re.Pattern[str]":
    """The message shape as a pattern: <...> placeholders match anything."""
    parts = re.split(r"<[^>]*>", text)
    return re.compile(".*?".join(re.escape(p) for p in parts), re.S)


def _api(call: Callable[[], object]) -> Tuple[str, str]:
    try:
        call()
    except Exception as exc:  # noqa: BLE001 - the class is what is checked
        return type(exc).__name__, str(exc)
    return "none", ""


def _cli(*args: str) -> Tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exit_:  # argparse
            code = int(exit_.code or 0)
    return code, out.getvalue(), err.getvalue()


def _run(*args: str) -> subprocess.CompletedProcess:
    if not os.access(RUN, os.X_OK):
        pytest.skip("cablerobot-run not built")
    return subprocess.run([RUN, *args], capture_output=True, text=True, timeout=60)


def _robot_file(tmp: pathlib.Path, text: str) -> str:
    path = tmp / "robot.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


def _robot_case(tmp: pathlib.Path, path: str) -> Outcome:
    cls, message = _api(lambda: cablerobot.load_robot(path))
    code, _, err = _cli("check", path)
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return cls, message, code


def _ring(tmp, count: str) -> Outcome:
    return _robot_case(tmp, _robot_file(tmp, SINGLE.replace("count = 3", f"count = {count}", 1)))


def _dual():
    return cablerobot.load_robot("dual_stage")


def _path():
    return cablerobot.paper_path()


def _simulate(**kwargs) -> Tuple[str, str]:
    return _api(lambda: cablerobot.simulate(_dual(), _path(), "open_loop", **kwargs))


def case_ring_count(tmp):
    return _ring(tmp, "100000000")


def case_ring_count_huge(tmp):
    return _ring(tmp, "9223372036854775807")


def case_magnitude(tmp):
    text = SINGLE.replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -1e308]")
    return _robot_case(tmp, _robot_file(tmp, text))


def case_robot_dev_zero(tmp):
    return _robot_case(tmp, "/dev/zero")


def case_robot_fifo(tmp):
    fifo = tmp / "robot.fifo"
    os.mkfifo(fifo)
    return _robot_case(tmp, str(fifo))


def case_robot_directory(tmp):
    return _robot_case(tmp, str(tmp))


def case_robot_too_large(tmp):
    return _robot_case(tmp, _robot_file(tmp, SINGLE + "#" * (1 << 20) + "\n"))


def case_from_toml_none(tmp):
    return (*_api(lambda: cablerobot.Robot.from_toml(None)), None)


def _scenario_case(proc: subprocess.CompletedProcess) -> Outcome:
    assert proc.stderr.count("\n") == 1, proc.stderr
    # cablerobot-run prints "cablerobot-run: <what()>"; the C++ class of a scenario error.
    return "ScenarioError", proc.stderr, proc.returncode


def case_scenario_directory(tmp):
    return _scenario_case(_run("dual_stage", str(tmp)))


def case_scenario_max_steps(tmp):
    scenario = tmp / "s.toml"
    scenario.write_text("[timing]\nmax_steps = 1e300\n", encoding="utf-8")
    return _scenario_case(_run("dual_stage", str(scenario)))


def case_out_existing_file(tmp):
    target = tmp / "results"
    target.write_text("not a directory")
    code, _, err = _cli("paper", "--out", str(target), "--quiet")
    assert err.count("\n") == 1, err
    from cablerobot._outputs import check_output_directory

    cls, message = _api(lambda: check_output_directory(target, "cablerobot paper --out"))
    assert isinstance(cablerobot.OutputError(), OSError)
    return cls, message + err, code


def case_out_under_file(tmp):
    plain = tmp / "plain"
    plain.write_text("x")
    code, _, err = _cli("simulate", "--robot", "single_stage", "--out", f"{plain}/run.csv")
    assert err.count("\n") == 1, err
    from cablerobot._outputs import check_output_path

    cls, message = _api(lambda: check_output_path(f"{plain}/run.csv", "cablerobot simulate --out"))
    return cls, message, code


def case_out_device(tmp):
    proc = _run("dual_stage", str(DATA / "scenario_short.toml"), "--out", "/dev/full")
    assert proc.stderr.count("\n") == 1, proc.stderr
    return "OutputError", proc.stderr, proc.returncode


def case_payload_negative(tmp):
    code, _, _ = _cli("simulate", "--robot", "single_stage", "--payload", "-1")
    return (*_simulate(payload=-1, duration=0.01), code)


def case_payload_bool(tmp):
    return (*_simulate(payload=True, duration=0.01), None)


def case_complex_array(tmp):
    x0 = np.zeros(24, dtype=complex)
    return (*_simulate(initial_state=x0, duration=0.01), None)


def case_max_steps_huge(tmp):
    return (*_simulate(max_steps=2**63, duration=0.01), None)


def case_max_steps_fraction(tmp):
    return (*_simulate(max_steps=1.5, duration=0.01), None)


def case_gain_rate_unresolvable(tmp):
    code, _, err = _cli("simulate", "--robot", "dual_stage", "--gain-rate", "1e9")
    assert err.count("\n") == 1, err
    return (*_simulate(gain_rate=1e9, duration=0.01), code)


def case_duration_unresolvable(tmp):
    return (*_simulate(duration=1e-12), None)


def case_too_many_samples(tmp):
    return (*_simulate(output_dt=1e-6), None)


def case_dlcc_tolerance_unresolvable(tmp):
    code, _, err = _cli("dlcc", "--robot", "single_stage", "--tolerance", "1e-300", "--quiet")
    assert err.count("\n") == 1, err
    cls, message = _api(lambda: cablerobot.DLCCSettings(tolerance=1e-300))
    return cls, message, code


def case_dlcc_tolerance_none(tmp):
    return (*_api(lambda: cablerobot.DLCCSettings(tolerance=None)), None)


def case_min_tension_negative(tmp):
    code, _, err = _cli("dlcc", "--robot", "single_stage", "--min-tension", "-5")
    return "usage error (argparse)", err, code


def case_json_failure(tmp):
    code, out, err = _cli("simulate", "--robot", "dual_stage", "--json", "--duration", "25")
    assert json.loads(out)["error"]["exit_code"] == code
    return json.loads(out)["error"]["type"], json.dumps(json.loads(out)), code


def case_forward_overflow(tmp):
    robot = _dual()
    return (
        *_api(lambda: robot.forward_dynamics(robot.home, np.zeros(12), np.full(12, 1e308))),
        None,
    )


def case_near_gimbal_lock(tmp):
    robot = cablerobot.load_robot("single_stage")
    X = np.array(robot.home, dtype=float)
    X[4] = np.pi / 2 - 1e-9
    return (*_api(lambda: robot.forward_dynamics(X, np.zeros(6), np.zeros(6))), None)


def _start_state(robot):
    X, Xd, _ = cablerobot.paper_path().evaluate([0.0], robot)
    return np.concatenate([X[0], Xd[0]])


def case_run_singular_pose(tmp):
    robot = _dual()
    x0 = _start_state(robot)
    x0[10] = np.pi / 2
    return (
        *_api(
            lambda: cablerobot.simulate(
                robot, _path(), "open_loop", duration=0.01, initial_state=x0
            )
        ),
        None,
    )


def case_run_overflow(tmp):
    robot = _dual()
    x0 = _start_state(robot)
    x0[12:] = 1e300
    return (
        *_api(
            lambda: cablerobot.simulate(
                robot, _path(), "open_loop", duration=0.01, initial_state=x0
            )
        ),
        None,
    )


def case_check_no_cables(tmp):
    text = SINGLE[: SINGLE.index("[[cables]]")] + SINGLE[SINGLE.index("[limits]") :]
    path = _robot_file(tmp, text)
    code, out, err = _cli("check", path)
    _, json_out, _ = _cli("check", path, "--json")
    assert json.loads(json_out)["statically_feasible"] is False
    assert err == ""
    return "-", out, code


def case_ctrl_c(tmp):
    # The subprocess test with a real SIGINT is test_ctrl_c.py; here the in-process path of
    # a KeyboardInterrupt through the command line.
    import cablerobot.cli as cli

    def interrupted(args):
        raise KeyboardInterrupt

    saved = cli._COMMANDS["simulate"]
    cli._COMMANDS["simulate"] = interrupted
    try:
        code, _, err = _cli("simulate", "--robot", "single_stage")
    finally:
        cli._COMMANDS["simulate"] = saved
    return "KeyboardInterrupt", err.replace("simulate", "<command>"), code


def _calib_file(tmp, text: str) -> str:
    path = tmp / "calibration.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


def _calib_spec_case(tmp, robot_name: str, text: str) -> Outcome:
    from cablerobot import calibration

    robot = cablerobot.load_robot(robot_name)
    path = _calib_file(tmp, text)
    cls, message = _api(lambda: calibration.read_spec(path, robot))
    code, _, err = _cli(
        "calibrate",
        "plan",
        robot_name,
        "--params",
        path,
        "--poses",
        "3",
        "--out",
        str(tmp / "p.csv"),
    )
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return cls, message, code


# ---- studies (issue 22: H4-H8) ---------------------------------------------------------
_STUDY = """
name = "bad"
[execution]
run_function = "cablerobot.study.standins:sleepy_sum"
[design]
type = "monte_carlo"
n = 4
[[parameters]]
name = "x"
"""


def _study_file(tmp, distribution="distribution = 'uniform'\nlow = 0.0\nhigh = 0.5\n"):
    path = tmp / "s.toml"
    path.write_text(_STUDY + distribution, encoding="utf-8")
    return str(path)


def _study_run_case(tmp, db, distribution=None):
    from cablerobot.study.execute import execute

    path = _study_file(tmp, *([distribution] if distribution else []))
    cls, message = _api(lambda: execute(path, db, workers=1))
    code, _, err = _cli("study", "run", path, "--db", db, "--quiet")
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return cls, message + "\n" + err, code


def case_study_sigma_overflow(tmp):
    return _study_run_case(
        tmp, str(tmp / "s.db"), "distribution = 'log_normal'\nmedian = 1.0\nsigma = 1000.0\n"
    )


def case_study_std_overflow(tmp):
    return _study_run_case(
        tmp, str(tmp / "s.db"), "distribution = 'normal'\nmean = 0.0\nstd = 1e308\n"
    )


def case_study_db_directory(tmp):
    return _study_run_case(tmp, str(tmp))


def case_study_db_missing_folder(tmp):
    return _study_run_case(tmp, str(tmp / "no" / "such" / "s.db"))


def case_study_db_device(tmp):
    return _study_run_case(tmp, "/dev/full")


def _study_db(tmp):
    """A finished database of the study of _study_file (written by Store, no cluster)."""
    from cablerobot import study
    from cablerobot.study.execute import count_runs, samples
    from cablerobot.study.runs import RunRecord
    from cablerobot.study.store import Store

    spec = study.load_study(_study_file(tmp))
    names, matrix, keys = samples(spec.canonical())
    db = str(tmp / "s.db")
    store = Store(db, spec, count_runs(spec.canonical()))
    store.add(
        RunRecord(k, i, dict(zip(names, row, strict=True)), "ok", {"y": row[0]}, wall_time=0.1)
        for i, (k, row) in enumerate(zip(keys, matrix.tolist(), strict=True))
    )
    store.close()
    return db


def case_study_report_out_under_file(tmp):
    from cablerobot import study

    db = _study_db(tmp)
    (tmp / "file").write_text("x")
    out = str(tmp / "file" / "report")
    cls, message = _api(lambda: study.write_report(db, out))
    code, _, err = _cli("study", "report", db, "--out", out)
    assert err.count("\n") == 1, err
    return cls, message, code


def _damaged_case(tmp, sql=None, garbage=False, command="status"):
    import sqlite3

    from cablerobot import study

    db = _study_db(tmp)
    if garbage:
        with open(db, "wb") as f:
            f.write(np.random.default_rng(0).bytes(4096))
    else:
        connection = sqlite3.connect(db)
        connection.execute(sql)
        connection.commit()
        connection.close()
    call = study.read_status if command == "status" else study.table
    cls, message = _api(lambda: call(db) if command == "status" else call(db, command))
    args = ["status", db] if command == "status" else ["report", db, "--out", str(tmp / "r")]
    code, _, err = _cli("study", *args)
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return cls, message, code


def case_calib_unknown_key(tmp):
    return _calib_spec_case(tmp, "cogiro", '[parameters]\nground_anchor = "all"\n')


def case_calib_unknown_point(tmp):
    return _calib_spec_case(tmp, "dual_stage", '[parameters]\nbody_points = ["C7"]\n')


def case_calib_hold_not_chosen(tmp):
    text = '[parameters]\nlength_offsets = "all"\nhold = ["points.A1.x"]\n'
    return _calib_spec_case(tmp, "cogiro", text)


def case_calib_noise_negative(tmp):
    text = '[parameters]\nlength_offsets = "all"\n[noise]\nencoder = -1\n'
    return _calib_spec_case(tmp, "cogiro", text)


_CALIB_OK = '[parameters]\nlength_offsets = "all"\n'


def _calib_csv_case(tmp, header, row) -> Outcome:
    from cablerobot import calibration

    robot = cablerobot.load_robot("dual_stage")
    data = tmp / "data.csv"
    good = ",".join(["0"] + ["1.0"] * (len(header) - 1))
    data.write_text(",".join(header) + "\n" + good + "\n" + row + "\n", encoding="utf-8")
    cls, message = _api(lambda: calibration.read_measurements(data, robot))
    params = _calib_file(tmp, _CALIB_OK)
    code, _, err = _cli(
        "calibrate", "dual_stage", str(data), "--params", params, "--out", str(tmp / "c.toml")
    )
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return cls, message, code


def _calib_header(cables=None):
    names = cables or cablerobot.load_robot("dual_stage").cable_names
    return ["pose"] + [f"angle[{c}]" for c in names]


def case_calib_csv_missing_column(tmp):
    header = [h for h in _calib_header() if h != "angle[q3]"]
    return _calib_csv_case(tmp, header, ",".join(["1"] + ["1.0"] * (len(header) - 1)))


def case_calib_csv_not_a_number(tmp):
    header = _calib_header()
    return _calib_csv_case(tmp, header, ",".join(["1", "1.0", "abc"] + ["1.0"] * (len(header) - 3)))


def case_calib_csv_unknown_column(tmp):
    header = _calib_header() + ["angle[q13]"]
    return _calib_csv_case(tmp, header, ",".join(["1"] + ["1.0"] * (len(header) - 1)))


def case_calib_not_identifiable(tmp):
    from cablerobot import calibration

    robot = cablerobot.load_robot("cogiro")
    params = _calib_file(tmp, '[parameters]\nground_anchors = "all"\n')
    spec = calibration.read_spec(params, robot)
    poses = calibration.candidate_poses(robot, calibration.PlanSettings(grid=3))[::7]
    sim = calibration.simulate_measurements(robot, poses, spec.noise, seed=1)
    data = tmp / "data.csv"
    data.write_text(calibration.measurements_csv(robot, sim.measurements), encoding="utf-8")
    cls, message = _api(lambda: calibration.calibrate(robot, sim.measurements, spec))
    code, _, err = _cli(
        "calibrate", "cogiro", str(data), "--params", params, "--out", str(tmp / "c.toml")
    )
    assert err.count("\n") == 1 and "world frame shifted along x" in err, err
    assert not (tmp / "c.toml").exists()
    return cls, message, code


def case_calib_poses_count(tmp):
    params = _calib_file(tmp, _CALIB_OK)
    code, _, err = _cli(
        "calibrate",
        "plan",
        "cogiro",
        "--params",
        params,
        "--poses",
        "0",
        "--out",
        str(tmp / "p.csv"),
    )
    return "usage error", err, code


def case_study_db_garbage(tmp):
    return _damaged_case(tmp, garbage=True)


def case_study_db_dropped_table(tmp):
    return _damaged_case(tmp, "DROP TABLE runs")


def case_study_db_schema(tmp):
    return _damaged_case(tmp, "UPDATE meta SET value = '999' WHERE key = 'schema_version'")


def case_study_db_bad_time(tmp):
    return _damaged_case(tmp, "UPDATE runs SET finished = 1e308 WHERE idx = 2")


def case_study_db_bad_json(tmp):
    return _damaged_case(tmp, "UPDATE runs SET metrics = '{' WHERE idx = 1", command="report")


def case_study_db_in_use(tmp):
    from cablerobot.study.store import DriverLock

    db = str(tmp / "s.db")
    with DriverLock(db):
        return _study_run_case(tmp, db)


def case_study_scheduler_silent(tmp):
    import socket
    import threading

    from cablerobot.study.execute import execute

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    server.settimeout(0.1)  # the thread ends soon after the socket is closed
    accepted = []

    def accept():
        while server.fileno() >= 0:
            with contextlib.suppress(OSError):
                accepted.append(server.accept()[0])

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    path, db = _study_file(tmp), str(tmp / "s.db")
    try:
        cls, message = _api(lambda: execute(path, db, scheduler=address, connect_timeout=1.0))
        code, _, err = _cli(
            "study", "run", path, "--db", db, "--scheduler", address, "--connect-timeout", "1"
        )
    finally:
        server.close()
        thread.join(5)
        for connection in accepted:
            connection.close()
    assert not os.path.exists(db) and err.count("\n") == 1, err
    return cls, message, code


CASES = {
    name[5:].replace("_", "-"): fn for name, fn in globals().items() if name.startswith("case_")
}


def test_every_row_has_a_case_and_every_case_a_row():
    assert sorted(_rows()) == sorted(CASES)


@pytest.mark.parametrize("row", sorted(_rows()))
def test_row(row, tmp_path):
    error_class, shape, exit_text = _rows()[row]
    cls, message, code = CASES[row](tmp_path)
    expected_class = error_class.split(" (")[0]
    if expected_class not in ("-", "usage error"):
        assert cls == expected_class, (row, cls, message)
        if expected_class == "OutputError":
            assert issubclass(cablerobot.OutputError, OSError)
    assert _shape(shape).search(message), (row, shape, message)
    expected_code = None if exit_text == "-" else int(exit_text.split()[0])
    assert code == expected_code, (row, code)
