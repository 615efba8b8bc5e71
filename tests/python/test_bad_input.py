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
