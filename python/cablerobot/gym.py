"""Gymnasium environments of the closed loop: learn a torque, alone or on top of the SDRE
(docs/gym.md). Needs the optional extra ``gym`` (``pip install cablerobot[gym]``).

Importing this module registers :data:`ENV_IDS`:

>>> import gymnasium
>>> import cablerobot.gym
>>> env = gymnasium.make("cablerobot/SingleStage-v0", action_mode="residual")
>>> observation, info = env.reset(seed=0)
>>> observation.dtype, observation.shape
(dtype('float32'), (13,))
>>> observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
>>> bool(terminated), bool(truncated)
(False, False)

One step is one control period of the C++ closed loop (``_core._ClosedLoopStepper``,
cpp/include/cablerobot/simulation/stepper.hpp, run with the GIL released): the torque
``tau_k`` is held over ``[t_k, t_k + h]`` and the plant integrated by CVODE. In
``action_mode="residual"`` ``tau_k`` is the SDRE's torque at ``x_k`` (gain re-solved at every
step) plus ``action * residual_scale * tau_s``; in ``"torque"`` it is ``action * tau_s``
(``tau_s`` the motors' stall torques). An action of zeros in residual mode is the SDRE alone
(:func:`baselines`).
"""

from __future__ import annotations

import argparse
import io
import math
import sys
from typing import Any, Dict, List, Optional, Sequence, SupportsFloat, Tuple, Union

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from cablerobot import _core
from cablerobot.constraints import ConstraintSet
from cablerobot.controllers import SDRE
from cablerobot.errors import SimulationError
from cablerobot.model import Robot, load_robot
from cablerobot.trajectories import as_core_trajectory, paper_path
from cablerobot.viz import robot_figure

__all__ = [
    "CableRobotEnv",
    "ENV_IDS",
    "ACTION_MODES",
    "register_envs",
    "baselines",
    "baseline_table",
]

#: The registered ids and the built-in robot of each.
ENV_IDS: Dict[str, str] = {
    "cablerobot/SingleStage-v0": "single_stage",
    "cablerobot/DualStage-v0": "dual_stage",
}
#: What an action means (see :class:`CableRobotEnv`).
ACTION_MODES = ("residual", "torque")

Observation = npt.NDArray[np.float32]
Action = npt.NDArray[np.float32]


def _pair(name: str, value: Any, lowest: float) -> Tuple[float, float]:
    """A range (low, high) of finite numbers with lowest <= low <= high, or a ValueError."""
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(
            f"CableRobotEnv fails: {name} must be a pair (low, high) of numbers, got {value!r}"
        ) from None
    if not (math.isfinite(low) and math.isfinite(high) and lowest <= low <= high):
        raise ValueError(
            f"CableRobotEnv fails: {name} must be finite with {lowest:g} <= low <= high, "
            f"got {value!r}"
        )
    return low, high


def _positive(name: str, value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if isinstance(value, bool) or not (math.isfinite(number) and number > 0):
        raise ValueError(f"CableRobotEnv fails: {name} must be a finite number > 0, got {value!r}")
    return number


def _nonnegative(name: str, value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if isinstance(value, bool) or not (math.isfinite(number) and number >= 0):
        raise ValueError(f"CableRobotEnv fails: {name} must be a finite number >= 0, got {value!r}")
    return number


class CableRobotEnv(gymnasium.Env[Observation, Action]):
    """The closed loop of a built-in robot on the paper's path, one control period per step.

    Parameters
    ----------
    robot : str or Robot
        A built-in name or a :class:`~cablerobot.Robot` (the registered ids: ``single_stage``,
        ``dual_stage``).
    action_mode : {"residual", "torque"}
        ``"residual"``: ``tau = tau_SDRE(x) + action * residual_scale * tau_s``;
        ``"torque"``: ``tau = action * tau_s`` (``tau_s``: each motor's stall torque).
    payload_range : (float, float)
        The plant's payload is drawn uniformly from it at every reset [kg] (default 0 to 0.5).
    model_payload_error : (float, float)
        The SDRE's model assumes ``payload * (1 + u)``, ``u`` drawn uniformly from it
        (default (0, 0): the true payload; low >= -1). Used in residual mode only.
    start_offset : (float, float)
        Every coordinate of the start pose is the desired one plus a uniform offset within
        ``+-start_offset[0]`` m (positions) or ``+-start_offset[1]`` rad (angles); velocities
        are the desired ones (rest). Default (0.5 mm, 5 mrad).
    path_duration : float
        Duration of the paper path (one circle of radius 5 cm, rest to rest) [s]; the episode
        ends (truncated) at its end. Default 4 s.
    control_rate : float
        Steps per second [Hz] (default 1000).
    input_weight : float
        The SDRE's input weight ``R = input_weight * I`` (default 10; ``Q`` its default
        ``100 I``). The sampled loop needs it: with the default ``R = 0.1 I`` of
        :class:`~cablerobot.SDRE` the zero-order-hold loop at 1 kHz is unstable (spectral
        radius 5 for the single stage, 14 for the dual; stable from about 5 and 10 kHz),
        with ``R = 10 I`` it is stable at 1 kHz for both (radius 0.999).
    residual_scale : float
        The residual's full scale as a fraction of ``tau_s`` (default 0.1).
    torque_cost : float
        Weight of the action's mean square in the reward (default 1e-3).
    error_bounds : (float, float, float, float)
        Termination thresholds of the observation: tracking error of positions [m], angles
        [rad], velocities [m/s], angular velocities [rad/s]; default (0.05, 0.5, 1, 10).
        The observation space's bounds are twice these.
    constraints : ConstraintSet, optional
        The constraints that terminate an episode; default torque envelope, tension and
        cable interference (the tracking error is the reward's, not a constraint here).
    render_mode : {"rgb_array"}, optional
        Frames drawn by :func:`cablerobot.viz.static.robot_figure` (iso view).

    Observation (float32, ``2 n + 1``): the tracking error ``X - X_d`` (n), its rate
    ``X' - X_d'`` (n) and the phase ``t / T`` in [0, 1]. Its space is the box of twice the
    ``error_bounds``; an observation beyond the thresholds terminates the episode
    (``info["termination"] == "observation_bounds"``). One beyond the box itself (a jump of
    more than a threshold in one step) raises :class:`~cablerobot.errors.SimulationError`:
    a physical value is never clipped.

    Reward per step: ``-(e / e_w)**2 - torque_cost * mean(action**2)``, with ``e`` the
    end-effector's position error after the step [m] and ``e_w`` the robot file's
    ``max_tracking_error`` (1 mm for the built-in robots).

    Termination: the step's sample (its start state with the torque applied there) breaks
    an active constraint (``info["termination"]`` the constraint's name: ``"torque"``,
    ``"tension"``, ``"interference"``, ``"accuracy"``), or the observation bounds. Truncation:
    the end of the path. Every random choice (payload, model payload, start pose) comes from
    the environment's ``np_random`` (seeded by ``reset(seed=...)``). ``reset(options=...)``
    may fix ``"payload"`` and ``"model_payload"`` [kg].
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        robot: Union[str, Robot] = "dual_stage",
        action_mode: str = "residual",
        payload_range: Sequence[float] = (0.0, 0.5),
        model_payload_error: Sequence[float] = (0.0, 0.0),
        start_offset: Sequence[float] = (5e-4, 5e-3),
        path_duration: float = 4.0,
        control_rate: float = 1000.0,
        input_weight: float = 10.0,
        residual_scale: float = 0.1,
        torque_cost: float = 1e-3,
        error_bounds: Sequence[float] = (0.05, 0.5, 1.0, 10.0),
        constraints: Optional[ConstraintSet] = None,
        render_mode: Optional[str] = None,
    ) -> None:
        if action_mode not in ACTION_MODES:
            raise ValueError(
                f"CableRobotEnv fails: action_mode must be one of {ACTION_MODES}, "
                f"got {action_mode!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"CableRobotEnv fails: render_mode must be None or 'rgb_array', got {render_mode!r}"
            )
        self.robot = robot if isinstance(robot, Robot) else load_robot(robot)
        self.action_mode = action_mode
        self.render_mode = render_mode
        self.payload_range = _pair("payload_range", payload_range, 0.0)
        self.model_payload_error = _pair("model_payload_error", model_payload_error, -1.0)
        offsets = tuple(start_offset)
        if len(offsets) != 2:
            raise ValueError(
                f"CableRobotEnv fails: start_offset must be (metres, radians), got {start_offset!r}"
            )
        self.start_offset = (
            _nonnegative("start_offset", offsets[0]),
            _nonnegative("start_offset", offsets[1]),
        )
        self.residual_scale = _positive("residual_scale", residual_scale)
        self.torque_cost = _nonnegative("torque_cost", torque_cost)
        bounds = tuple(error_bounds)
        if len(bounds) != 4:
            raise ValueError(
                f"CableRobotEnv fails: error_bounds must be 4 numbers (m, rad, m/s, rad/s), "
                f"got {error_bounds!r}"
            )
        self.error_bounds = tuple(_positive("error_bounds", b) for b in bounds)
        if (
            self.start_offset[0] >= self.error_bounds[0]
            or self.start_offset[1] >= self.error_bounds[1]
        ):
            raise ValueError(
                f"CableRobotEnv fails: start_offset {start_offset!r} must lie inside the "
                f"error_bounds of positions and angles {self.error_bounds[:2]!r}"
            )
        if constraints is None:
            constraints = ConstraintSet(accuracy=False)
        if not isinstance(constraints, ConstraintSet):
            raise ValueError(
                f"CableRobotEnv fails: constraints must be a ConstraintSet or None, "
                f"got {constraints!r}"
            )
        self.constraints = constraints
        self.path = paper_path(duration=_positive("path_duration", path_duration))
        core = self.robot.core
        trajectory = as_core_trajectory(self.path, self.robot)
        X, Xd, _ = trajectory.evaluate(np.zeros(1))
        self._start = np.concatenate([X[0], Xd[0]])  # the desired state at t = 0
        self._stepper = _core._ClosedLoopStepper(
            core,
            trajectory,
            SDRE(R=_positive("input_weight", input_weight)).core_settings(core)
            | {"model_payload": 0.0},
            constraints.to_core(),
            _positive("control_rate", control_rate),
            -1.0,
        )
        n, m = self.robot.num_coordinates, self.robot.num_cables
        self._n = n
        angular = np.tile(np.repeat([False, True], 3), n // 6)
        threshold = np.concatenate(
            [
                np.where(angular, self.error_bounds[1], self.error_bounds[0]),
                np.where(angular, self.error_bounds[3], self.error_bounds[2]),
                [1.0],
            ]
        )
        self._threshold = threshold[:-1]  # of the errors (the phase lies in [0, 1])
        high = 2.0 * threshold
        high[-1] = 1.0
        self.observation_space = spaces.Box(
            low=np.concatenate([-high[:-1], [0.0]]).astype(np.float32),
            high=high.astype(np.float32),
            dtype=np.float32,
        )
        self._low, self._high = self.observation_space.low, self.observation_space.high
        self.action_space = spaces.Box(-1.0, 1.0, shape=(m,), dtype=np.float32)
        stall = np.array([motor.stall_torque for motor in self.robot.motors])
        self._scale = stall * (self.residual_scale if action_mode == "residual" else 1.0)
        self._ee = 6 * self.robot.end_effector
        self._e_w = float(self.robot.limits.max_tracking_error)
        self._duration = self._stepper.num_steps * self._stepper.period
        self._num_steps = self._stepper.num_steps
        self._action_shape = (m,)
        self._residual = action_mode == "residual"
        self.payload = 0.0
        self.model_payload = 0.0
        self._state = np.zeros(2 * n)
        self._desired = np.zeros(2 * n)

    # -- the episode ------------------------------------------------------------------------

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[Observation, Dict[str, Any]]:
        """Starts an episode: draws the payload, the model's payload and the start pose from
        ``np_random`` (seeded by `seed`); `options` may fix ``"payload"`` and
        ``"model_payload"`` [kg]. Returns the observation and ``info``."""
        super().reset(seed=seed)
        rng = self.np_random
        options = dict(options or {})
        unknown = set(options) - {"payload", "model_payload"}
        if unknown:
            raise ValueError(
                f"CableRobotEnv.reset fails: unknown option {sorted(unknown)[0]!r}, "
                f"expected 'payload' or 'model_payload'"
            )
        # The draws in a fixed order, whatever the options fix.
        payload = float(rng.uniform(*self.payload_range))
        error = float(rng.uniform(*self.model_payload_error))
        offset = rng.uniform(-1.0, 1.0, self._n)
        if "payload" in options:
            payload = _nonnegative("payload", options["payload"])
        model_payload = payload * (1.0 + error)
        if "model_payload" in options:
            model_payload = _nonnegative("model_payload", options["model_payload"])
        self.payload, self.model_payload = payload, model_payload
        angular = np.tile(np.repeat([False, True], 3), self._n // 6)
        x0 = self._start.copy()
        x0[: self._n] += offset * np.where(angular, self.start_offset[1], self.start_offset[0])
        self._stepper.reset(x0, payload, model_payload)
        self._state = np.asarray(self._stepper.state)
        self._desired = np.asarray(self._stepper.desired_state)
        observation = self._observation()
        self._check_box(observation)
        return observation, self._info(None, None)

    def step(self, action: Action) -> Tuple[Observation, SupportsFloat, bool, bool, Dict[str, Any]]:
        """One control period with `action` (m, each in [-1, 1]; ValueError otherwise).
        Returns the observation, reward, terminated, truncated and ``info`` (see the class)."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self._action_shape:
            raise ValueError(
                f"CableRobotEnv.step fails: action has shape {a.shape}, "
                f"expected {self._action_shape}"
            )
        if not (a.min() >= -1.0 and a.max() <= 1.0):  # NaN fails both
            raise ValueError(
                f"CableRobotEnv.step fails: action must lie in [-1, 1] per motor, got {action!r}"
            )
        (
            broken,
            limit,
            state,
            desired,
            applied,
            controller,
            _error,
            margin,
            tension,
            clearance,
        ) = self._stepper.step(a * self._scale, self._residual)
        self._state, self._desired = state, desired
        observation = self._observation()
        termination = broken
        # Beyond a threshold ends the episode; beyond twice it (the box) is an error.
        excess = np.abs(observation[:-1]) - self._threshold
        if excess.max() > 0.0:
            self._check_box(observation)
            if termination is None:
                termination = "observation_bounds"
        ee = self._ee
        d = state[ee : ee + 3] - desired[ee : ee + 3]
        e = math.sqrt(float(d @ d))
        reward = -((e / self._e_w) ** 2) - self.torque_cost * float(a @ a) / a.size
        terminated = termination is not None
        truncated = not terminated and self._stepper.steps_taken >= self._num_steps
        info = {
            "t": self._stepper.time,
            "payload": self.payload,
            "model_payload": self.model_payload,
            "termination": termination,
            "position_error": e,
            "torques": applied,
            "controller_torques": controller,
            "torque_margin": margin,
            "min_tension": tension,
            "min_cable_distance": clearance,
        }
        if broken is not None:
            info["limit"] = limit
        return observation, reward, terminated, truncated, info

    def _observation(self) -> Observation:
        n = self._n
        out = np.empty(2 * n + 1, dtype=np.float32)
        np.subtract(self._state, self._desired, out=out[: 2 * n], casting="same_kind")
        out[-1] = self._stepper.time / self._duration
        return out

    def _check_box(self, observation: Observation) -> None:
        outside = np.flatnonzero((observation < self._low) | (observation > self._high))
        if outside.size:
            i = int(outside[0])
            raise SimulationError(
                f"CableRobotEnv fails: observation {i} = {float(observation[i]):.6g} left its "
                f"bounds [{float(self._low[i]):.6g}, {float(self._high[i]):.6g}] within one "
                f"step at t = {self._stepper.time:.6g} s (the thresholds that end an episode "
                f"are half of them)"
            )

    def _info(self, termination: Optional[str], limit: Optional[float]) -> Dict[str, Any]:
        info: Dict[str, Any] = {
            "t": self._stepper.time,
            "payload": self.payload,
            "model_payload": self.model_payload,
            "termination": termination,
        }
        if limit is not None:
            info["limit"] = limit
        return info

    # -- rendering --------------------------------------------------------------------------

    def render(self) -> Optional[npt.NDArray[np.uint8]]:
        """The robot at the current pose (rgb_array: (H, W, 3) uint8), or None without a
        render mode."""
        if self.render_mode is None:
            return None

        fig = robot_figure(
            self.robot, self._state[: self._n], self.payload, views=("iso",), width=5, height=4
        )
        buffer = io.BytesIO()
        fig.savefig(buffer, format="rgba", dpi=100)  # 500 x 400 pixels, no file
        width, height = (int(round(v * 100)) for v in fig.get_size_inches())
        frame: npt.NDArray[np.uint8] = (
            np.frombuffer(buffer.getvalue(), dtype=np.uint8)
            .reshape(height, width, 4)[..., :3]
            .copy()
        )
        return frame


def register_envs() -> None:
    """Registers :data:`ENV_IDS` with gymnasium (done on import of this module)."""
    for env_id, robot in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="cablerobot.gym:CableRobotEnv",
                kwargs={"robot": robot},
                disable_env_checker=False,
            )


register_envs()


# -- baselines ------------------------------------------------------------------------------

#: The seeds of the baseline episodes (docs/gym.md).
BASELINE_SEEDS = (0, 1, 2)


def baselines(
    env_ids: Sequence[str] = tuple(ENV_IDS), seeds: Sequence[int] = BASELINE_SEEDS
) -> List[Dict[str, Any]]:
    """The SDRE alone (a zero residual at every step): one episode per id and seed, with the
    registered defaults.

    Returns one dict per episode: ``id``, ``seed``, ``payload`` and ``model_payload`` [kg]
    (drawn by the seed), ``return``, ``length`` [steps], ``termination`` (None: truncated at
    the end of the path) and ``max_position_error`` [m] (after the steps).
    """
    rows = []
    for env_id in env_ids:
        env = gymnasium.make(env_id, action_mode="residual")
        shape = env.action_space.shape
        assert shape is not None  # a Box
        zero = np.zeros(shape, dtype=np.float32)
        for seed in seeds:
            _, info = env.reset(seed=int(seed))
            row: Dict[str, Any] = {
                "id": env_id,
                "seed": int(seed),
                "payload": info["payload"],
                "model_payload": info["model_payload"],
            }
            total, steps, worst, done = 0.0, 0, 0.0, False
            while not done:
                _, reward, terminated, truncated, info = env.step(zero)
                total += float(reward)
                steps += 1
                worst = max(worst, info["position_error"])
                done = terminated or truncated
            row.update(
                {
                    "return": total,
                    "length": steps,
                    "termination": info["termination"],
                    "max_position_error": worst,
                }
            )
            rows.append(row)
        env.close()
    return rows


def baseline_table(rows: Sequence[Dict[str, Any]]) -> str:
    """The rows of :func:`baselines` as the Markdown table of docs/gym.md."""
    lines = [
        "| id | seed | payload [kg] | return | length [steps] | ended by "
        "| max position error [mm] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ended = "end of path (truncated)" if r["termination"] is None else r["termination"]
        lines.append(
            f"| `{r['id']}` | {r['seed']} | {r['payload']:.4f} | {r['return']:.5g} "
            f"| {r['length']} | {ended} | {1e3 * r['max_position_error']:.4g} |"
        )
    return "\n".join(lines)


def _main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m cablerobot.gym", description="The environments' SDRE baselines."
    )
    parser.add_argument(
        "--baselines", action="store_true", help="print the SDRE-alone table of docs/gym.md"
    )
    args = parser.parse_args(argv)
    if not args.baselines:
        parser.print_help()
        return 2
    print(baseline_table(baselines()))
    return 0


if __name__ == "__main__":
    sys.exit(_main())
