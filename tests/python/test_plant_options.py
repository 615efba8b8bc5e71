"""The plant options of cablerobot.simulate (issue 13, item 3; docs/simulation.md): saturating
motors against the envelope recomputed from the recorded speeds (Robot.torque_limits), the
noise reproducible per seed, the computation delay against the open loop's torques one sample
earlier, the keyword arguments' errors, the CLI and the npz round trip. The C++ tests
(tests/cpp/simulation/test_plant_options.cpp) hold the Lyapunov and delay checks."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict

import cablerobot
import numpy as np
import pytest
from cablerobot.cli import main

DURATION = 0.3


@pytest.fixture(scope="module")
def weak_robot() -> cablerobot.Robot:
    """The dual stage with motors of 0.12 N m stall torque: the paper's path saturates them."""
    text = cablerobot.builtin_robot_toml("dual_stage")
    assert "stall_torque = 0.3" in text
    return cablerobot.Robot.from_toml(text.replace("stall_torque = 0.3", "stall_torque = 0.12"))


def test_saturated_torques_stay_in_the_envelope_and_the_clipping_is_the_excess(
    weak_robot: cablerobot.Robot,
) -> None:
    path = cablerobot.paper_path()
    kwargs: Dict[str, Any] = dict(controller="lqr", payload=1.0, duration=DURATION, output_dt=2e-3)
    ideal = cablerobot.simulate(weak_robot, path, **kwargs)
    assert ideal.torque_margin.min() < -1e-3  # the command leaves the envelope
    assert not ideal.torque_clipping.any()
    run = cablerobot.simulate(weak_robot, path, saturate_motors=True, **kwargs)
    limits = np.array([weak_robot.torque_limits(speeds) for speeds in run.motor_speeds])
    bound = np.maximum(limits, 0.0)
    assert np.all(np.abs(run.torques) <= bound + 1e-12)
    commanded = run.torques + run.torque_clipping
    # The clipping is the command's excess over the envelope at the recorded speeds.
    np.testing.assert_allclose(
        run.torque_clipping, commanded - np.clip(commanded, -bound, bound), atol=1e-12
    )
    clipped = np.abs(run.torque_clipping).max(axis=1) > 0
    summary = run.torque_clipping_summary
    assert summary.clipped_samples == int(clipped.sum()) > 0
    assert summary.max.value == pytest.approx(np.abs(run.torque_clipping).max())
    k, j = np.unravel_index(np.argmax(np.abs(run.torque_clipping)), run.torque_clipping.shape)
    assert summary.max.index == j and summary.max.time == pytest.approx(run.t[k])
    assert summary.first_time == pytest.approx(run.t[np.argmax(clipped)])
    assert run.settings["saturate_motors"] is True
    # The motors that cannot hold 1 kg let the end-effector sag: the error is the report.
    assert run.summary.max_position_error.value > ideal.summary.max_position_error.value
    assert run.torque_margin.min() >= 0.0


def test_noise_is_reproducible_per_seed_and_differs_between_seeds() -> None:
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path()
    kwargs: Dict[str, Any] = dict(
        controller="sdre",
        duration=0.02,
        timing="continuous",
        measurement_noise_position=1e-5,
        measurement_noise_velocity=1e-4,
    )
    a = cablerobot.simulate(robot, path, noise_seed=3, **kwargs)
    again = cablerobot.simulate(robot, path, noise_seed=3, **kwargs)
    b = cablerobot.simulate(robot, path, noise_seed=4, **kwargs)
    quiet = cablerobot.simulate(robot, path, duration=0.02)
    np.testing.assert_array_equal(a.X, again.X)
    np.testing.assert_array_equal(a.torques, again.torques)
    assert np.abs(a.torques - b.torques).max() > 1e-6
    assert np.abs(a.torques - quiet.torques).max() > 1e-6
    assert a.settings["noise_seed"] == 3


def test_the_computation_delay_applies_each_torque_one_sample_late() -> None:
    # The open loop's torques depend on time only: with the delay, sample k carries the
    # torque of sample k - 1 of the run without it (and sample 0 its own).
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path()
    kwargs: Dict[str, Any] = dict(
        controller="open_loop", duration=0.05, timing="sampled", control_rate=1000.0, output_dt=1e-3
    )
    plain = cablerobot.simulate(robot, path, **kwargs)
    late = cablerobot.simulate(robot, path, computation_delay=True, **kwargs)
    np.testing.assert_array_equal(late.torques[1:-1], plain.torques[:-2])
    np.testing.assert_array_equal(late.torques[0], plain.torques[0])
    assert np.abs(plain.torques[1] - plain.torques[0]).max() > 0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(measurement_noise_position=-1.0), "measurement_noise_position must be a finite"),
        (dict(measurement_noise_velocity=float("nan")), "measurement_noise_velocity must be"),
        (dict(measurement_delay=1e-3), "measurement_delay needs timing 'sampled'"),
        (
            dict(measurement_delay=2.5e-4, timing="sampled"),
            "measurement_delay must be a whole number of control periods",
        ),
        (dict(measurement_delay=1.0, timing="sampled"), "must be at most 50 control periods"),
        (dict(computation_delay=True), "computation_delay needs timing 'sampled'"),
        (dict(computation_delay=1), "computation_delay must be True or False, got 1"),
        (dict(saturate_motors="yes"), "saturate_motors must be True or False"),
        (dict(noise_seed=-1), "noise_seed must be an integer from 0"),
        (dict(measurement_noise_position=1e-3, timing="exact"), "needs timing 'continuous'"),
    ],
)
def test_bad_plant_options_name_the_argument(kwargs: Dict[str, Any], message: str) -> None:
    robot = cablerobot.load_robot("dual_stage")
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        cablerobot.simulate(robot, cablerobot.paper_path(), "open_loop", duration=0.01, **kwargs)


def test_npz_round_trip_keeps_the_clipping(weak_robot: cablerobot.Robot, tmp_path: Path) -> None:
    run = cablerobot.simulate(
        weak_robot,
        cablerobot.paper_path(),
        "lqr",
        payload=1.0,
        duration=DURATION,
        output_dt=5e-3,
        saturate_motors=True,
    )
    run.save_npz(tmp_path / "run.npz")
    back = cablerobot.SimulationResult.load_npz(tmp_path / "run.npz")
    np.testing.assert_array_equal(back.torque_clipping, run.torque_clipping)
    assert back.torque_clipping_summary == run.torque_clipping_summary


def test_cli_simulate_takes_the_plant_options(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    args = ["simulate", "--duration", "0.01", "--saturate-motors", "--noise-position", "1e-6"]
    assert main(args + ["--noise-seed", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["torque_clipping"]["clipped_samples"] == 0
    assert main(args + ["--computation-delay"]) == 2  # needs --timing sampled
    assert "computation_delay needs timing 'sampled'" in capsys.readouterr().err
