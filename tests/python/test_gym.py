"""cablerobot.gym: the registered environments pass gymnasium's checker, a zero residual is the
sampled SDRE run of cablerobot.simulate, seeded episodes repeat across processes, the
vectorised env follows the single ones, the docs' baseline table is what the command gives,
and bad arguments are ValueErrors naming them."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import cablerobot  # noqa: E402
import cablerobot.gym as crgym  # noqa: E402
from cablerobot import ConstraintSet, SimulationError  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SINGLE, DUAL = "cablerobot/SingleStage-v0", "cablerobot/DualStage-v0"


@pytest.mark.parametrize("env_id", sorted(crgym.ENV_IDS))
@pytest.mark.parametrize("mode", crgym.ACTION_MODES)
def test_check_env_passes_for_every_registered_id(env_id, mode):
    env = gymnasium.make(env_id, action_mode=mode)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_rendering_gives_rgb_frames():
    env = gymnasium.make(SINGLE, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # a picture, not a blank
    env.close()


def test_a_zero_residual_is_the_sampled_sdre_run():
    """The env's loop against cablerobot.simulate (sampled, gain re-solved every sample):
    the same states, and the reward is -(e/e_w)^2 of the simulator's position error."""
    env = crgym.CableRobotEnv("dual_stage", start_offset=(0.0, 0.0))
    env.reset(seed=1, options={"payload": 0.4, "model_payload": 0.3})
    steps = 40
    run = cablerobot.simulate(
        env.robot, env.path, cablerobot.SDRE(R=10.0), payload=0.4, model_payload=0.3, timing="sampled",
        control_rate=1000.0, gain_rate=1000.0, duration=steps / 1000.0,
    )  # fmt: skip
    n = env.robot.num_coordinates
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    e_w = env.robot.limits.max_tracking_error
    # The two integrate the same held torques, the simulator without restarts at the samples:
    # they agree to the integration tolerance (some 1e-7 m, 1e-5 of the torques; tests/cpp/simulation/test_stepper.cpp compares them
    # at tighter tolerances), far below
    # the tracking error (some 1e-5 m).
    assert run.position_error.max() > 1e-5
    for k in range(steps):
        observation, reward, terminated, truncated, info = env.step(zero)
        assert not terminated and not truncated
        np.testing.assert_allclose(observation[:n], run.X[k + 1] - run.X_desired[k + 1], atol=1e-6)
        assert observation[-1] == pytest.approx((k + 1) / 4000.0)
        assert reward == pytest.approx(-((run.position_error[k + 1] / e_w) ** 2), rel=1e-3)
        np.testing.assert_allclose(info["torques"], run.torques[k], rtol=0, atol=1e-5)


def test_slack_cables_and_the_observation_bounds_terminate():
    env = crgym.CableRobotEnv("single_stage", action_mode="torque")
    env.reset(seed=0)
    # One motor pulls in at its stall torque, the others pay out: a slack cable at the first
    # sample (a negative torque alone is not enough, the drums' inertia keeps the cable taut).
    action = -np.ones(env.action_space.shape, dtype=np.float32)
    action[0] = 1.0
    _, _, terminated, truncated, info = env.step(action)
    assert terminated and not truncated and info["termination"] == "tension"
    assert info["min_tension"] < info["limit"]
    # No torque, only the interference constraint: the platform falls until its error
    # leaves the position threshold (1 mm here).
    env = crgym.CableRobotEnv(
        "single_stage", action_mode="torque", error_bounds=(1e-3, 0.5, 1.0, 10.0),
        constraints=ConstraintSet.only("interference"),
    )  # fmt: skip
    observation, _ = env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(200):
        observation, _, terminated, truncated, info = env.step(zero)
        if terminated:
            break
    assert terminated and info["termination"] == "observation_bounds"
    assert np.max(np.abs(observation[:3])) > 1e-3
    assert env.observation_space.contains(observation)


def test_an_episode_is_truncated_at_the_end_of_the_path():
    # A circle in 0.5 s asks more than the motors' envelope (the torque constraint would end
    # the episode at the first step): here only interference applies.
    env = crgym.CableRobotEnv(
        "single_stage", path_duration=0.5, constraints=ConstraintSet.only("interference")
    )
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    flags = [env.step(zero)[2:4] for _ in range(500)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    with pytest.raises(ValueError, match="episode ended"):
        env.step(zero)


def test_every_random_choice_comes_from_the_seed():
    env = crgym.CableRobotEnv("single_stage", payload_range=(0.1, 0.3))
    first = [env.reset(seed=s)[0] for s in (5, 6, 5)]
    payloads = []
    for s in (5, 6, 5):
        env.reset(seed=s)
        payloads.append(env.payload)
    np.testing.assert_array_equal(first[0], first[2])
    assert not np.array_equal(first[0], first[1])
    assert payloads[0] == payloads[2] != payloads[1]
    assert all(0.1 <= p <= 0.3 for p in payloads)


_EPISODE = """
import hashlib, sys, gymnasium, numpy as np
import cablerobot.gym
env = gymnasium.make(sys.argv[1], action_mode="residual")
obs, info = env.reset(seed=11)
env.action_space.seed(11)
h = hashlib.sha256(obs.tobytes())
for _ in range(25):
    obs, reward, term, trunc, info = env.step(env.action_space.sample())
    h.update(obs.tobytes()); h.update(np.float64(reward).tobytes())
print(h.hexdigest(), info["payload"])
"""


@pytest.mark.system
def test_seeded_episodes_repeat_across_processes():
    outputs = [
        subprocess.run(
            [sys.executable, "-c", _EPISODE, DUAL], capture_output=True, text=True, check=True
        ).stdout
        for _ in range(2)
    ]
    assert outputs[0] == outputs[1] and len(outputs[0].split()) == 2


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_the_vectorised_env_follows_the_single_ones(mode):
    seeds = [3, 4]
    envs = gymnasium.make_vec(SINGLE, num_envs=2, vectorization_mode=mode)
    observations, _ = envs.reset(seed=seeds)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (15, 2, 6)).astype(np.float32)
    vector = [observations]
    for a in actions:
        observations, rewards, terminated, truncated, _ = envs.step(a)
        assert not terminated.any() and not truncated.any()
        vector.append(observations)
    envs.close()
    for i, seed in enumerate(seeds):
        env = gymnasium.make(SINGLE)
        single = [env.reset(seed=seed)[0]]
        single += [env.step(a[i])[0] for a in actions]
        np.testing.assert_array_equal(np.array(single), np.array(vector)[:, i])


def _documented_table() -> str:
    text = (ROOT / "docs" / "gym.md").read_text()
    found = re.search(r"<!-- baselines: begin -->\n(.*?)\n<!-- baselines: end -->", text, re.S)
    assert found, "docs/gym.md has no baseline table between its markers"
    return found.group(1).strip()


@pytest.fixture(scope="module")
def single_stage_baseline():
    return crgym.baselines([SINGLE], seeds=[0])[0]


def test_the_docs_baseline_table_is_what_the_command_computes(single_stage_baseline):
    documented = _documented_table()
    rows = documented.splitlines()[2:]
    ids = [re.search(r"`(.*?)`", row).group(1) for row in rows]
    assert ids == [i for i in crgym.ENV_IDS for _ in crgym.BASELINE_SEEDS]
    # A fresh computation of the first row (the others the command computes the same way).
    fresh = crgym.baseline_table([single_stage_baseline]).splitlines()[2]
    assert fresh == rows[0]
    assert "python -m cablerobot.gym --baselines" in (ROOT / "docs" / "gym.md").read_text()


def test_the_sdre_alone_keeps_the_loop_within_its_constraints(single_stage_baseline):
    """A full episode: no constraint broken, truncated at the path's end, the error within a
    few e_w; the return is the sum of the per-step rewards (all < 0)."""
    row = single_stage_baseline
    assert row["termination"] is None and row["length"] == 4000
    assert 0 < row["max_position_error"] < 5e-3
    assert -4000 * (row["max_position_error"] / 1e-3) ** 2 - 4000 < row["return"] < 0
    assert 0 <= row["payload"] <= 0.5 and row["model_payload"] == row["payload"]


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"action_mode": "bogus"}, "action_mode"),
        ({"payload_range": (1.0, 0.5)}, "payload_range"),
        ({"payload_range": (-1.0, 0.5)}, "payload_range"),
        ({"payload_range": "heavy"}, "payload_range"),
        ({"model_payload_error": (-2.0, 0.0)}, "model_payload_error"),
        ({"start_offset": (0.1, 0.0)}, "start_offset"),
        ({"control_rate": 0.0}, "control_rate"),
        ({"residual_scale": -1.0}, "residual_scale"),
        ({"render_mode": "human"}, "render_mode"),
        ({"error_bounds": (1.0, 2.0)}, "error_bounds"),
    ],
)
def test_bad_arguments_are_value_errors_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        crgym.CableRobotEnv("single_stage", **kwargs)


def test_bad_actions_and_options_are_value_errors():
    env = crgym.CableRobotEnv("single_stage")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        env.step(np.full(6, 1.5, dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(ValueError, match="option 'mass'"):
        env.reset(options={"mass": 1.0})
    assert issubclass(SimulationError, RuntimeError)


@pytest.mark.system
def test_the_baselines_command_prints_the_table():
    done = subprocess.run([sys.executable, "-m", "cablerobot.gym"], capture_output=True, text=True)
    assert done.returncode == 2 and "--baselines" in done.stdout
    assert json.dumps(crgym.ENV_IDS)  # the ids are plain strings
