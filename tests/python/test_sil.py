"""Software in the loop: cablerobot-plant and cablerobot-controller as separate processes.

Both run on loopback (127.0.0.1 only) and exchange the datagrams of docs/embedded.md at
1 kHz. The tests check the tracking of the paper's path against the robot file's bound,
compare the samples with the in-process sampled-data simulation (the same loop without the
network), report the deadline misses, and check that a plant that stops sending makes the
controller stop safely instead of hanging.

The executables come from the environment's bin/ (the wheel installs them) or from
build/cpp/cpp (scripts/setup.sh); without them the tests are skipped.
"""

from __future__ import annotations

import pathlib
import re
import signal
import subprocess
import sys
import time
from typing import List, Optional

import cablerobot
import numpy as np
import pytest

# builds, executables, processes or signals: not in the fast loop (pytest -m 'not system')
pytestmark = pytest.mark.system

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "tests" / "cpp" / "data" / "scenario_sil.toml"


def _find(name: str) -> Optional[str]:
    for directory in (pathlib.Path(sys.executable).parent, ROOT / "build" / "cpp" / "cpp"):
        candidate = directory / name
        if candidate.is_file():
            return str(candidate)
    return None


CONTROLLER = _find("cablerobot-controller")
PLANT = _find("cablerobot-plant")
requires_executables = pytest.mark.skipif(
    CONTROLLER is None or PLANT is None, reason="cablerobot-controller/-plant not built"
)


def _start_controller(extra: List[str]) -> "tuple[subprocess.Popen[str], int]":
    assert CONTROLLER is not None
    process = subprocess.Popen(
        [CONTROLLER, "dual_stage", str(SCENARIO), "--listen", "127.0.0.1:0", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None
    first = process.stdout.readline()
    match = re.search(r"listening on 127\.0\.0\.1:(\d+)", first)
    if match is None:
        process.kill()
        raise AssertionError(f"controller did not start: {first!r} {process.stderr.read()!r}")
    return process, int(match.group(1))


def _run_loop(tmp_path: pathlib.Path, duration: float, extra: List[str]):
    # A loaded machine can stall the plant process for more than the default 0.1 s: the
    # controller would then (rightly) stop the run. The lost-plant test below checks that.
    controller, port = _start_controller(["--plant-timeout", "5", *extra])
    out = tmp_path / "plant.csv"
    assert PLANT is not None
    try:
        plant = subprocess.run(
            [PLANT, "dual_stage", str(SCENARIO), "--controller", f"127.0.0.1:{port}"]
            + ["--duration", str(duration), "--out", str(out)]
            # Late replies are counted but still applied: the loop stays the sampled loop
            # whatever the machine's load (the counters report the timing).
            + ["--reply-wait", "1.0"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        controller_out, controller_err = controller.communicate(timeout=30)
    finally:
        if controller.poll() is None:
            controller.kill()
    assert plant.returncode == 0, plant.stderr
    assert controller.returncode == 0, controller_err
    return plant.stdout, controller_out, _read_csv(out)


def _read_csv(path: pathlib.Path) -> "dict[str, np.ndarray]":
    header = path.read_text().split("\n", 1)[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


def _counter(text: str, pattern: str) -> int:
    match = re.search(pattern, text)
    assert match is not None, f"{pattern!r} not in {text!r}"
    return int(match.group(1))


@requires_executables
def test_sil_tracks_the_paper_path_within_the_bound(tmp_path, record_property):
    plant_out, controller_out, samples = _run_loop(tmp_path, 3.0, [])
    robot = cablerobot.load_robot("dual_stage")
    limits = robot.limits  # a dict today; a typed value after the constraints redesign
    bound = limits["max_tracking_error"] if isinstance(limits, dict) else limits.max_tracking_error
    # Independent of the plant's own summary: the error from the recorded coordinates.
    X = np.column_stack([samples[f"X[C.{c}]"] for c in ("x", "y", "z")])
    Xd = np.column_stack([samples[f"X_desired[C.{c}]"] for c in ("x", "y", "z")])
    error = np.linalg.norm(X - Xd, axis=1)
    np.testing.assert_allclose(error, samples["position_error"], rtol=1e-12, atol=1e-15)
    assert samples["t"][-1] == pytest.approx(3.0)
    assert error.max() <= bound, f"max position error {error.max():.3e} m > {bound} m"
    misses = _counter(controller_out, r"deadline [0-9.]+ us: (\d+) missed")
    late = _counter(controller_out, r"late \(previous gain kept\) (\d+)")
    missed_replies = _counter(plant_out, r"missed (\d+)")
    late_replies = _counter(plant_out, r"late (\d+)")
    record_property("deadline_misses", misses)
    record_property("late_gain_cycles", late)
    print(
        f"\nSIL 3 s at 1 kHz: max error {error.max():.3e} m; deadline misses {misses}, "
        f"late gains {late}, replies late at the plant {late_replies}, missed "
        f"{missed_replies}\n{controller_out}"
    )
    assert _counter(controller_out, r"cycles (\d+)") == len(samples["t"])


@requires_executables
def test_sil_matches_the_in_process_sampled_loop(tmp_path):
    # Deadline policy off: the gain of each state is solved before its torques, exactly the
    # loop of simulate(timing="sampled"); with every reply on time both integrate the same
    # piecewise-constant torques.
    plant_out, _, samples = _run_loop(tmp_path, 0.5, ["--no-deadline-policy"])
    assert _counter(plant_out, r"missed (\d+)") == 0, plant_out
    robot = cablerobot.load_robot("dual_stage")
    scenario = _scenario_settings()
    result = cablerobot.simulate(
        robot,
        cablerobot.paper_path(**scenario["path"]),
        scenario["controller"],
        payload=scenario["payload"],
        duration=0.5,
        timing="sampled",
        gain_rate=1000.0,
        control_rate=1000.0,
        output_dt=1e-3,
    )
    names = [n for n in samples if n.startswith("X[")]
    X = np.column_stack([samples[n] for n in names])
    assert X.shape == result.X.shape
    scale = np.abs(result.X).max()
    assert np.abs(X - result.X).max() <= 1e-6 * scale + 1e-9, np.abs(X - result.X).max()


def _scenario_settings():
    import tomllib  # Python 3.11; the tests run on the project's venv

    data = tomllib.loads(SCENARIO.read_text())
    c = data["controller"]
    controller = cablerobot.SDRE(Q=c["Q"], R=c["R"])
    t = data["trajectory"]
    path = {k: v for k, v in t.items() if k != "type"}
    return {"controller": controller, "payload": data["payload"]["plant"], "path": path}


@requires_executables
def test_controller_stops_safely_when_the_plant_stops_sending(tmp_path):
    controller, port = _start_controller(["--plant-timeout", "0.2"])
    assert PLANT is not None
    plant = subprocess.Popen(
        [
            PLANT,
            "dual_stage",
            str(SCENARIO),
            "--controller",
            f"127.0.0.1:{port}",
            "--duration",
            "30",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(0.5)
        plant.send_signal(signal.SIGKILL)  # a plant that dies mid-run sends nothing more
        plant.wait(timeout=10)
        out, err = controller.communicate(timeout=20)  # must not hang
    finally:
        for p in (plant, controller):
            if p.poll() is None:
                p.kill()
    assert controller.returncode == 3, (out, err)
    assert "the plant stopped sending (no state for 0.2 s after state #" in err
    assert "sent the safe torques (hold the last pose) and stopped" in err
    assert "stopped: the plant stopped sending" in out
    assert _counter(out, r"cycles (\d+)") > 0


@requires_executables
def test_controller_refuses_hostile_states_with_the_safe_torques():
    # Issue 22 over UDP: H1 (time 1e300 after t = 0 killed the process with exit 2 and no
    # safe stop), H2 (positions 1e300, velocities 1e6, time 1e20 got absurd torques) and a
    # backward step (item 3). Each is answered with the holding torques of the last accepted
    # pose, flagged "refused"; the good states around them are served; the counters say it.
    from controller_udp import TORQUE_REFUSED, TORQUE_SAFE_STOP, run_session

    assert CONTROLLER is not None
    robot = cablerobot.load_robot("dual_stage")
    X0, V0, _ = cablerobot.paper_path().evaluate(0.0, robot)
    x0 = np.concatenate([X0, V0])
    far, fast = x0.copy(), x0.copy()
    far[:12] = 1e300
    fast[12:] = 1e6
    states = [(0.0, None), (1e300, None), (0.001, far), (0.001, fast), (1e20, None)]
    states += [(0.002, None), (0.001, None), (0.003, None)]
    session, replies, code = run_session(CONTROLLER, SCENARIO, states, x0)
    assert code == 0, session.err
    assert [r[0] for r in replies] == list(range(1, 9))
    refused = [bool(r[2] & TORQUE_REFUSED) for r in replies]
    assert refused == [False, True, True, True, True, False, True, False]
    assert not any(r[2] & TORQUE_SAFE_STOP for r in replies)
    stall = robot.torque_limits(np.zeros(robot.num_cables))
    for _, _, _, tau in replies:
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= stall)
    # The safe torques hold the last accepted pose (x0) with the model's payload (0.5 kg):
    # zero acceleration at rest, by the forward dynamics here.
    for (_, _, _, tau), was_refused in zip(replies, refused, strict=True):
        if was_refused:
            acceleration = robot.forward_dynamics(X0, np.zeros(12), tau, payload=0.5)
            assert np.abs(acceleration).max() <= 1e-8
    assert _counter(session.out, r"cycles (\d+)") == 3
    assert _counter(session.out, r"states refused (\d+)") == 5
    assert _counter(session.out, r"time jump (\d+)") == 2
    assert _counter(session.out, r"time backward (\d+)") == 1
    assert _counter(session.out, r"pose (\d+)") == 1
    assert _counter(session.out, r"speed (\d+)") == 1
    assert "last refusal: state #7 at t = 0.001 s: its time 0.001 s is earlier" in session.out
