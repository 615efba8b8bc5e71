"""docs/bad-input.md, row by row: every kind of bad input is reproduced here and gets the
error class, the message and the exit code its row of the table says (issue 9: each of
these failed, crashed, hung, or gave a traceback or a wrong class before)."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import pathlib
import re
import subprocess
import sys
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
    import cablerobot.cli.simulate as command

    def interrupted(args):
        raise KeyboardInterrupt

    saved = command.run
    command.run = interrupted
    try:
        code, _, err = _cli("simulate", "--robot", "single_stage")
    finally:
        command.run = saved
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


def case_study_file_fifo(tmp):
    from cablerobot.study.execute import execute

    fifo = tmp / "s.toml"
    os.mkfifo(fifo)
    db = str(tmp / "s.db")
    cls, message = _api(lambda: execute(str(fifo), db, workers=1))
    code, _, err = _cli("study", "run", str(fifo), "--db", db, "--quiet")
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert not os.path.exists(db), "a study file that cannot be read leaves no database"
    return cls, message + "\n" + err, code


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


# ---- cli-: the optimiser, the pictures and the other commands (issue 22, H11-H21) --------
CASPR = ROOT / "tests" / "python" / "data" / "caspr"


def _one_line(code_out_err):
    code, out, err = code_out_err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return code, err


def case_cli_optimize_ctrl_c(tmp):
    # H11/H12: SIGINT to the main process only (as `kill -INT`, CI or a parent process send
    # it): the pool's workers end with it, so capture_output sees EOF; the best admissible
    # candidate and every evaluation are kept in interrupted.json.
    import signal
    import time

    from test_ctrl_c import EXE, _cpu_seconds

    out = tmp / "opt"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    args = ["optimize", "middle-path", "--out", str(out), "--workers", "2", "--no-verify"]
    proc = subprocess.Popen([EXE, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    children_file = f"/proc/{proc.pid}/task/{proc.pid}/children"
    children = []
    try:
        for _ in range(3000):  # until both workers have rated candidates a while
            assert proc.poll() is None, proc.communicate()
            with open(children_file, encoding="ascii") as f:
                children = [int(c) for c in f.read().split()]
            if len(children) == 2 and all(_cpu_seconds(c) >= 1.0 for c in children):
                break
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        _, err_bytes = proc.communicate(timeout=20)  # EOF: no worker holds the pipes
    finally:
        if proc.poll() is None or any(_alive(c) for c in children):
            for pid in [proc.pid, *children]:  # a failed run leaves nothing behind
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            proc.communicate()
    err = err_bytes.decode()
    for _ in range(50):  # the workers are gone (or at most a zombie being reaped)
        alive = [c for c in children if _alive(c)]
        if not alive:
            break
        time.sleep(0.1)
    assert children and not alive, (children, alive)
    kept = json.loads((out / "interrupted.json").read_text())
    assert kept["best_admissible"] is not None and kept["best_admissible"]["capacity_kg"] > 0
    assert len(kept["evaluations"]) >= 2
    assert all(e["admissible"] in (True, False) for e in kept["evaluations"])
    best = max(e["capacity_kg"] for e in kept["evaluations"] if e["admissible"])
    assert kept["best_admissible"]["capacity_kg"] == best
    assert not (out / "middle_path.csv").exists()
    assert [p.name for p in out.iterdir()] == ["interrupted.json"]
    line = err.strip().splitlines()[-1]
    return "KeyboardInterrupt", line, proc.returncode


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def case_cli_optimize_min_height(tmp):
    # H13: B 100 m above C, far above the frame's anchors: refused before the search.
    args = ("optimize", "middle-path", "--min-height", "100", "--max-evaluations", "20")
    code, err = _one_line(_cli(*args, "--no-verify", "--json", "--out", str(tmp / "o")))
    assert not (tmp / "o").exists()
    return "ValueError", err, code


def case_cli_optimize_no_admissible(tmp):
    # H13: a robot whose T_min (19 N, T_max 20 N) no candidate meets: no admissible candidate
    # is a finding, and no path file is written (before: 0.0 kg reported as the optimum, exit 0).
    text = cablerobot.builtin_robot_toml("dual_stage")
    text, count = re.subn(r"^min_tension = 0\.0", "min_tension = 19.0", text, count=1, flags=re.M)
    assert count == 1
    path = _robot_file(tmp, text)
    robot = cablerobot.load_robot(path)
    assert robot.static_tensions(robot.home).min() < 19.0  # broken at t = 0 already
    out = tmp / "o"
    args = ("optimize", "middle-path", "--robot", path, "--max-evaluations", "20")
    code, stdout, err = _cli(*args, "--workers", "1", "--no-verify", "--quiet", "--out", str(out))
    assert err == ""
    assert not out.exists() or list(out.iterdir()) == []
    return "-", stdout, code


def _fifo(tmp):
    fifo = tmp / "bounds.fifo"
    os.mkfifo(fifo)
    return str(fifo)


def case_cli_optimize_bounds_fifo(tmp):
    # H14: a FIFO as the bounds file blocked the command forever. Should a reader block
    # again, a writer opens the FIFO after 10 s and closes it (EOF), so the test fails
    # instead of hanging.
    import threading

    fifo = _fifo(tmp)

    def unblock():
        with contextlib.suppress(OSError):
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))

    timer = threading.Timer(10.0, unblock)
    timer.start()
    try:
        code, err = _one_line(_cli("optimize", "design", "--bounds", fifo, "--out", str(tmp / "o")))
        from cablerobot.optimize.search import read_design_bounds

        cls, message = _api(lambda: read_design_bounds(fifo, _dual()))
    finally:
        timer.cancel()
    assert message in err
    return cls, err, code


def case_cli_optimize_bounds_dev_zero(tmp):
    # H14: /dev/zero as the bounds file was read until memory ran out.
    code, err = _one_line(_cli("optimize", "design", "--bounds", "/dev/zero", "--out", str(tmp)))
    return "ValueError", err, code


def case_cli_optimize_unknown_ring(tmp):
    # H21: an unknown ring is the robot's, not the bounds file's.
    bounds = tmp / "bounds.toml"
    bounds.write_text('[bounds]\n"rings.Q.radius" = [0.1, 0.2]\n"rings.A.radius" = [0.5, 0.9]\n')
    code, err = _one_line(_cli("optimize", "design", "--bounds", str(bounds), "--out", str(tmp)))
    return "ValueError", err, code


def case_cli_optimize_seed(tmp):
    # H21: --seed -1 said "positive"; the range is 1..2^32-1 (0 seeds CMA-ES from the clock).
    code, _, err = _cli("optimize", "middle-path", "--seed", "-1", "--out", str(tmp))
    return "usage error (argparse)", err, code


def _saved_run(tmp, robot, name="run.npz"):
    result = cablerobot.simulate(robot, _path(), "open_loop", duration=0.05, output_dt=0.01)
    path = tmp / name
    if name.endswith(".npz"):
        result.save_npz(str(path))
    else:
        result.save_csv(str(path))
    return path


def _animate(run, *extra):
    return _one_line(_cli("animate", str(run), "--out", str(run.parent / "frame.png"), *extra))


def case_cli_animate_truncated_npz(tmp):
    # H18: a truncated run (a copy cut short) gave zipfile.BadZipFile, exit 1.
    run = _saved_run(tmp, _dual())
    data = run.read_bytes()
    run.write_bytes(data[: len(data) // 2])
    code, err = _animate(run)
    return "ValueError", err, code


def case_cli_animate_npz_without_x(tmp):
    # H18: an archive without X: "TypeError ... missing 'X'", exit 1.
    run = _saved_run(tmp, _dual())
    with np.load(run) as data:
        kept = {k: data[k] for k in data.files if k != "X"}
    np.savez(run, **kept)
    code, err = _animate(run)
    return "ValueError", err, code


def case_cli_animate_text_npz(tmp):
    # H18: a text file named .npz got numpy's hint to load it "unsafely" with allow_pickle.
    run = tmp / "run.npz"
    run.write_text("not a run\n")
    code, err = _animate(run)
    assert "pickle" not in err, err
    return "ValueError", err, code


def case_cli_animate_dpi(tmp):
    # H18: --dpi 100000 failed with MemoryError: std::bad_alloc.
    code, err = _animate(_saved_run(tmp, _dual()), "--dpi", "100000")
    return "ValueError", err, code


def case_cli_workspace_out_file(tmp):
    # H19: an existing file as --out: "failed: FileExistsError", exit 1.
    target = tmp / "file"
    target.write_text("x")
    code, err = _one_line(_cli("workspace", "single_stage", "--out", str(target)))
    return "OutputError", err, code


def case_cli_workspace_out_device(tmp):
    code, err = _one_line(_cli("workspace", "single_stage", "--out", "/dev/full"))
    return "OutputError", err, code


def case_cli_workspace_repeated_range(tmp):
    # H19: the second --range x=... silently replaced the first.
    args = ("workspace", "single_stage", "--range", "x=0:1", "--range", "x=0:2")
    code, err = _one_line(_cli(*args, "--out", str(tmp / "o")))
    return "ValueError", err, code


def case_cli_workspace_capacity_max(tmp):
    # H21: --capacity-max 1e308 failed inside distribute_tensions.
    args = ("workspace", "single_stage", "--capacity-max", "1e308", "--resolution", "3")
    code, err = _one_line(_cli(*args, "--out", str(tmp / "o")))
    return "ValueError", err, code


def case_cli_workspace_threads(tmp):
    # H21: --threads 100000 listed every condition without naming the failing one.
    args = ("workspace", "single_stage", "--threads", "100000", "--resolution", "3")
    code, err = _one_line(_cli(*args, "--out", str(tmp / "o")))
    return "ValueError", err, code


def case_cli_caspr_magnitude(tmp):
    # H21: a location of 1e300 was reported at a line of the output file (never written).
    cables = tmp / "cables.xml"
    text = (CASPR / "CoGiRo_cables.xml").read_text()
    cables.write_text(text.replace("-7.1775 -5.4361 5.3911", "1e300 -5.4361 5.3911", 1))
    out = tmp / "robot.toml"
    bodies = str(CASPR / "CoGiRo_bodies.xml")
    code, err = _one_line(_cli("import", "caspr", bodies, str(cables), "--out", str(out)))
    assert str(out) not in err and not out.exists()
    return "CasprImportError", err, code


def case_cli_paper_path_radius(tmp):
    # H21: radius = -1 said "must be finite".
    return (*_api(lambda: cablerobot.paper_path(radius=-1)), None)


def case_cli_cable_lengths_none(tmp):
    # H21: [None] * 12 became NaN and was reported "not finite (nan)".
    return (*_api(lambda: _dual().cable_lengths([None] * 12)), None)


def case_cli_duration_range(tmp):
    # H21: "(at most 1e-06 s, at least: ...)" for a too short duration.
    return (*_simulate(duration=1e-12), None)


# ---- review: the controller study's fractions and the integral weights (issue 22, item 3) ----
def _study_settings(**kwargs):
    from cablerobot.paper.controller_comparison import ControllerStudySettings

    return (*_api(lambda: ControllerStudySettings(**kwargs)), None)


def case_review_study_fractions_empty(tmp):
    return _study_settings(fractions=())


def case_review_study_fractions_repeated(tmp):
    return _study_settings(fractions=(0.5, 0.5))


def case_review_study_fractions_bool(tmp):
    return _study_settings(fractions=(True,))


def case_review_integral_weight_zero(tmp):
    return (*_api(lambda: cablerobot.IntegralAction(weights=0.0)), None)


def case_review_integral_weight_zero_core(tmp):
    # The C++ controller's own check (scenario files and other callers reach it without the
    # Python description's): a zero weight among the three of C's x, y, z.
    from cablerobot import _core
    from cablerobot.trajectories import as_core_trajectory

    robot = _dual()
    settings = cablerobot.SDRE(integral=cablerobot.IntegralAction()).core_settings(robot)
    settings["integral"]["weights"] = np.array([2e4, 0.0, 2e4])
    settings["model_payload"] = 0.0
    run = _core.SimulationSettings(duration=0.01)
    return (
        *_api(
            lambda: _core._simulate(robot.core, as_core_trajectory(_path(), robot), settings, run)
        ),
        None,
    )


def case_review_scenario_integral_weight_zero(tmp):
    scenario = tmp / "s.toml"
    scenario.write_text(
        '[controller]\ntype = "sdre"\n\n[controller.integral]\nweights = [2e4, 0, 2e4]\n',
        encoding="utf-8",
    )
    return _scenario_case(_run("dual_stage", str(scenario)))


# ---- cablerobot-controller: hostile states over UDP on 127.0.0.1 (issue 22) ---------------
# With --max-refusals 1 the first refused state stops the controller: its reply is the safe
# stop (the holding torques), stderr says why, the exit status is 3 (docs/embedded.md).
CONTROLLER = os.environ.get("CABLEROBOT_CONTROLLER") or next(
    (
        str(d / "cablerobot-controller")
        for d in (pathlib.Path(sys.executable).parent, ROOT / "build" / "cpp" / "cpp")
        if os.access(d / "cablerobot-controller", os.X_OK)
    ),
    "cablerobot-controller (not built)",
)


def _controller_refusal(states) -> Outcome:
    if not os.access(CONTROLLER, os.X_OK):
        pytest.skip("cablerobot-controller not built")
    from controller_udp import TORQUE_REFUSED, TORQUE_SAFE_STOP, run_session

    robot = cablerobot.load_robot("dual_stage")
    X0, V0, _ = cablerobot.paper_path().evaluate(0.0, robot)
    x0 = np.concatenate([X0, V0])
    scripted = [(t, None if change is None else change(x0.copy())) for t, change in states]
    session, replies, code = run_session(
        CONTROLLER, DATA / "scenario_sil.toml", scripted, x0, ["--max-refusals", "1"]
    )
    assert replies[-1][2] == TORQUE_REFUSED | TORQUE_SAFE_STOP, replies[-1]
    assert np.all(np.abs(replies[-1][3]) <= robot.torque_limits(np.zeros(12)))
    assert session.err.count("\n") == 1 and "Traceback" not in session.err, session.err
    return "-", session.err, code


def _set(part: slice, value: float):
    def change(x: np.ndarray) -> np.ndarray:
        x[part] = value
        return x

    return change


def case_controller_time_jump(tmp):
    return _controller_refusal([(0.0, None), (1e300, None)])


def case_controller_first_time(tmp):
    return _controller_refusal([(1e20, None)])


def case_controller_positions(tmp):
    return _controller_refusal([(0.0, None), (0.001, _set(slice(0, 12), 1e300))])


def case_controller_velocities(tmp):
    return _controller_refusal([(0.0, None), (0.001, _set(slice(12, 24), 1e6))])


def case_controller_time_backward(tmp):
    return _controller_refusal([(0.002, None), (0.001, None)])


def case_controller_max_refusals(tmp):
    if not os.access(CONTROLLER, os.X_OK):
        pytest.skip("cablerobot-controller not built")
    proc = subprocess.run(
        [CONTROLLER, "dual_stage", str(DATA / "scenario_sil.toml"), "--max-refusals", "0.5"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    return "-", proc.stderr.splitlines()[0], proc.returncode


def _retime_cli(tmp, *args: str) -> Outcome:
    code, out, err = _cli(*args, "--out", str(tmp / "out"))
    assert "Traceback" not in err, err
    return "usage error", err if code == 2 else out, code


def case_retime_payload(tmp):
    return _retime_cli(tmp, "retime", "dual_stage", "--payload", "-1")


def case_retime_grid(tmp):
    return _retime_cli(tmp, "retime", "dual_stage", "--payload", "1", "--grid", "1")


def case_retime_torque_margin(tmp):
    return _retime_cli(tmp, "retime", "dual_stage", "--payload", "1", "--torque-margin", "1")


def case_retime_front_payloads(tmp):
    return _retime_cli(tmp, "front", "dual_stage", "--payloads", "0:1")


def case_retime_infeasible(tmp):
    _, text, code = _retime_cli(tmp, "retime", "dual_stage", "--payload", "40", "--grid", "50")
    summary = json.loads((tmp / "out" / "retime.json").read_text())
    assert summary["feasible"] is False and summary["infeasibility"]["grid_point"] == 0
    return "-", text, code


def case_retime_path(tmp):
    from cablerobot.retime import retime

    cls, message = _api(lambda: retime(_dual(), "circle"))  # type: ignore[arg-type]
    return cls, message, None


def case_retime_speed(tmp):
    from cablerobot.retime import RetimeSettings

    cls, message = _api(lambda: RetimeSettings(start_speed=-1))
    return cls, message, None


def case_retime_zero_speeds(tmp):
    from cablerobot.retime import RetimedTrajectory, check_trajectory, circle_path

    traj = RetimedTrajectory(circle_path(), np.linspace(0.0, 1.0, 3), np.zeros(3))
    robot = _dual()
    cls, message = _api(lambda: cablerobot.simulate(robot, traj, "sdre"))
    assert _api(lambda: check_trajectory(robot, traj, 0.0)) == (cls, message)
    return cls, message, None


def case_tune_unknown_parameter(tmp):
    # Issue 28: a parameter name the tuner does not know is refused before any run.
    args = ("optimize", "controller", "--param", "Q.speed=1:2", "--out", str(tmp / "o"))
    code, err = _one_line(_cli(*args))
    assert not (tmp / "o").exists()
    return "ValueError", err, code


def case_tune_param_syntax(tmp):
    code, _, err = _cli("optimize", "controller", "--param", "R=1", "--out", str(tmp / "o"))
    return "usage error (argparse)", err, code


def case_tune_integral_without_integral(tmp):
    args = ("optimize", "controller", "--law", "plain", "--param", "integral=1:10")
    code, err = _one_line(_cli(*args, "--out", str(tmp / "o")))
    return "ValueError", err, code


# ---- pulleys (docs/pulleys.md) ------------------------------------------------------------

_PULLEY = '\n[[pulleys]]\ncable = "v1"\nradius = 0.01\naxis = [0, 0, 1]\n'


def _pulley_file(tmp, entry: str) -> Outcome:
    return _robot_case(tmp, _robot_file(tmp, SINGLE + entry))


def case_pulley_radius(tmp):
    return _pulley_file(tmp, _PULLEY.replace("radius = 0.01", "radius = 0"))


def case_pulley_axis(tmp):
    return _pulley_file(tmp, _PULLEY.replace("[0, 0, 1]", "[0, 0, 0]"))


def case_pulley_cable(tmp):
    return _pulley_file(tmp, _PULLEY.replace('"v1"', '"v9"'))


def case_pulley_twice(tmp):
    return _pulley_file(tmp, _PULLEY + _PULLEY)


def case_pulley_key(tmp):
    return _pulley_file(tmp, _PULLEY + "radus = 0.01\n")


def case_pulley_pose(tmp):
    path = _robot_file(tmp, SINGLE + _PULLEY.replace("radius = 0.01", "radius = 5"))
    robot = cablerobot.load_robot(path)
    cls, message = _api(lambda: robot.static_tensions(robot.home))
    code, out, err = _cli("check", path)
    assert err == "", err  # a finding of the check, on stdout
    assert "NOT statically feasible at home: evaluate fails: cable 'v1' over its pulley" in out
    return cls, message, code


def case_elastic_negative_ea(tmp):
    text = re.sub(r"^(route = .*)$", r"\1\nea = -5", SINGLE, count=1, flags=re.M)
    return _robot_case(tmp, _robot_file(tmp, text))


def case_elastic_modes_rigid(tmp):
    from cablerobot import elastic

    cls, message = _api(lambda: elastic.modes(_dual(), _dual().home))
    code, _, err = _cli("modes", "dual_stage")
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return cls, message, code


def _elastic_case(**kwargs):
    from cablerobot import elastic

    dual = _dual()
    path = cablerobot.paper_path()
    cls, message = _api(lambda: elastic.simulate_elastic(dual, path, duration=0.01, **kwargs))
    return cls, message, None


def case_elastic_plant_rigid(tmp):
    return _elastic_case()


def case_elastic_measurement(tmp):
    return _elastic_case(ea=1e5, measurement="camera")


def case_elastic_compensation_state(tmp):
    return _elastic_case(ea=1e5, stretch_compensation=True)


def case_elastic_ea_array(tmp):
    return _elastic_case(ea=[1e5, 1e5])


def case_elastic_noise_state(tmp):
    return _elastic_case(ea=1e5, measurement_noise_angle=1e-4)


# ---- pulleys at inner waypoints (docs/pulleys.md) ---------------------------------------

_ROUTE_PULLEY = '\n[[pulleys]]\ncable = "v1w1"\nwaypoint = "C1"\nradius = 0.01\n'


def _dual_pulley_file(tmp, entry: str) -> Outcome:
    return _robot_case(tmp, _robot_file(tmp, cablerobot.builtin_robot_toml("dual_stage") + entry))


def case_pulley_waypoint(tmp):
    return _dual_pulley_file(tmp, _ROUTE_PULLEY.replace('"C1"', '"B3"'))


def case_pulley_inner_axis(tmp):
    return _dual_pulley_file(tmp, _ROUTE_PULLEY + "axis = [0, 0, 1]\n")


def case_pulley_neighbours(tmp):
    winch = '\n[[pulleys]]\ncable = "v1w1"\nradius = 0.01\naxis = [0, 0, 1]\n'
    return _dual_pulley_file(tmp, winch + _ROUTE_PULLEY)


def case_pulley_route_pose(tmp):
    text = cablerobot.builtin_robot_toml("dual_stage") + _ROUTE_PULLEY.replace("0.01", "0.3")
    path = _robot_file(tmp, text)
    robot = cablerobot.load_robot(path)
    cls, message = _api(lambda: robot.static_tensions(robot.home))
    code, out, err = _cli("check", path)
    assert err == "", err
    assert "NOT statically feasible at home: evaluate fails: cable 'v1w1' over its pulley" in out
    return cls, message, code


def _scenario_file(tmp, text):
    scenario = tmp / "s.toml"
    scenario.write_text(text, encoding="utf-8")
    # The same file from Python: the same C++ reader, the same message.
    cls, message = _api(lambda: cablerobot.read_scenario(str(scenario), _dual()))
    assert cls == "ValueError", (cls, message)
    proc = _run("dual_stage", str(scenario))
    assert message in proc.stderr, (message, proc.stderr)
    return _scenario_case(proc)


def case_run_gain_hold_name(tmp):
    return _scenario_file(tmp, '[timing]\ngain_hold = "second_order"\n')


def case_run_max_gain_interval_zero(tmp):
    return _scenario_file(tmp, "[timing]\nmax_gain_interval = 0\n")


def case_run_gain_tolerance_study(tmp):
    from cablerobot import study

    text = 'name = "t"\n[timing]\ngain_tolerance = -1\n[design]\nn = 2\n'
    cls, message = _api(lambda: study.parse_study(text, "s.toml"))
    return cls, message, None


def case_run_gain_tolerance_options(tmp):
    cls, message = _api(lambda: cablerobot.RunOptions(gain_tolerance=-1))
    return cls, message, None


def case_run_gain_hold_options(tmp):
    cls, message = _api(lambda: cablerobot.RunOptions(gain_hold="second_order"))
    return cls, message, None


def case_run_unknown_setting(tmp):
    robot = cablerobot.load_robot("single_stage")
    cls, message = _api(lambda: cablerobot.simulate(robot, cablerobot.paper_path(), max_stpes=10))
    return cls, message, None


def case_run_max_step_negative(tmp):
    robot = cablerobot.load_robot("single_stage")
    cls, message = _api(
        lambda: cablerobot.simulate(robot, cablerobot.paper_path(), duration=0.01, max_step=-1)
    )
    return cls, message, None


def _with_mu(text: str, cable: str, mu: str) -> str:
    return re.sub(rf'^(name = "{cable}"\n)', rf"\1mu = {mu}\n", text, count=1, flags=re.M)


def case_sag_negative_mu(tmp):
    return _robot_case(tmp, _robot_file(tmp, _with_mu(SINGLE, "v1", "-0.1")))


def case_sag_route(tmp):
    dual = cablerobot.builtin_robot_toml("dual_stage")
    return _robot_case(tmp, _robot_file(tmp, _with_mu(dual, "v1w1", "0.05")))


def case_sag_pulley(tmp):
    return _robot_case(tmp, _robot_file(tmp, _with_mu(SINGLE, "v1", "0.05") + _PULLEY))


def case_sag_ea_without_mu(tmp):
    from cablerobot.cli import sag as sag_cli

    code, _, err = _cli("sag", "single_stage", "--ea", "1e6")
    assert err.count("\n") == 1 and "Traceback" not in err, err
    ns = argparse.Namespace(robot="single_stage", pose=[], payload=0.0, mu=None, ea=1e6, json=False)
    cls, message = _api(lambda: sag_cli.run(ns))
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
