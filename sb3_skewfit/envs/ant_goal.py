"""Ant goal reaching (App. D "Ant", Table 4): reach a target 2D position with gymnasium's ant.

The ant model and simulation are gymnasium's ``Ant-v5`` (``ant.xml``, frame skip 5, dt 0.05 s). The
observation is the 29-dimensional state of App. D: torso position (3) and orientation quaternion
(4), the 8 joint angles, and the velocities (6 torso + 8 joints), i.e. ``qpos`` and ``qvel`` with
the x, y coordinates kept. The goal is a target torso (x, y) position and the reward is minus the
Euclidean distance between the torso's and the target's 2D positions. Episodes end only by the
time limit (300 steps, Table 4); the ant is never "unhealthy" here.

:class:`AntGoalAdapter` lets :class:`~sb3_skewfit.envs.image_goal.ImageGoalWrapper` image the
task (e.g. ``sb3_skewfit record-video``): a camera above the arena, and a goal drawn as the ant
with its torso moved to the target position.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.ant_v5 import AntEnv

from sb3_skewfit.envs.rendering import CameraSpec


class AntGoalEnv(AntEnv):
    """Goal-conditioned ant (``SkewFit/AntGoal-v0``).

    - Observation ``Dict``: ``observation`` (29,), ``achieved_goal`` = torso (x, y),
      ``desired_goal`` = target (x, y).
    - Action: the 8 joint torques of ``Ant-v5``, in [-1, 1].
    - Reward: ``-reward_scale * ||achieved_goal - desired_goal||`` (App. D; Table 4's SAC reward
      scaling of 10 is ``reward_scale=10`` in the zoo configs), vectorised in :meth:`compute_reward`,
      so relabelled rewards are scaled too.
    - ``info``: ``xy_distance`` (the metric), ``x_position``, ``y_position``, ``is_success``.
    - Goals: uniform in ``[-goal_range, goal_range]^2`` (the paper gives no goal box; our choice).

    :param goal_range: half side of the square of target positions (m)
    :param success_threshold: ``is_success`` when ``xy_distance`` is below this (m)
    :param reward_scale: factor of the reward (1: the plain negative distance)
    :param reset_noise_scale: noise of the initial state (as ``Ant-v5``)
    :param kwargs: more ``Ant-v5`` arguments (``xml_file``, ``frame_skip``, ``render_mode``, ...)
    """

    def __init__(
        self,
        goal_range: float = 3.0,
        success_threshold: float = 0.5,
        reset_noise_scale: float = 0.1,
        reward_scale: float = 1.0,
        **kwargs: Any,
    ) -> None:
        if goal_range <= 0:
            raise ValueError(f"goal_range must be > 0, got {goal_range}")
        if not (np.isfinite(reward_scale) and reward_scale > 0):
            raise ValueError(f"reward_scale must be a finite number > 0 (Table 4: 10), got {reward_scale!r}")
        self.reward_scale = float(reward_scale)
        kwargs.setdefault("terminate_when_unhealthy", False)
        super().__init__(
            reset_noise_scale=reset_noise_scale,
            exclude_current_positions_from_observation=False,
            include_cfrc_ext_in_observation=False,
            **kwargs,
        )
        self.goal_range = float(goal_range)
        self.success_threshold = float(success_threshold)
        state_dim = self.model.nq + self.model.nv  # 15 + 14 = 29 (App. D)
        goal_box = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-np.inf, np.inf, shape=(state_dim,), dtype=np.float32),
                "achieved_goal": goal_box,
                "desired_goal": goal_box,
            }
        )
        self.goal_low = np.full(2, -self.goal_range)
        self.goal_high = np.full(2, self.goal_range)
        self.goal = np.zeros(2)

    def sample_goal(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """:return: a target position drawn uniformly from the goal square"""
        rng = self.np_random if rng is None else rng
        return rng.uniform(self.goal_low, self.goal_high)

    def set_goal(self, goal: Any) -> None:
        """Pursue ``goal`` (a 2D position inside the goal square).

        :raises ValueError: naming the goal and the square if it is outside
        """
        goal = np.asarray(goal, dtype=np.float64)
        if goal.shape != (2,) or not np.all(np.isfinite(goal)) or np.any(np.abs(goal) > self.goal_range + 1e-9):
            raise ValueError(
                f"Goal {goal.tolist()} is outside the goal space of AntGoalEnv: "
                f"low {self.goal_low.tolist()}, high {self.goal_high.tolist()}"
            )
        self.goal = goal.copy()

    def _goal_obs(self) -> dict[str, np.ndarray]:
        state = np.concatenate([self.data.qpos, self.data.qvel]).astype(np.float32)
        return {"observation": state, "achieved_goal": state[:2].copy(), "desired_goal": self.goal.astype(np.float32)}

    def _goal_info(self, obs: dict[str, np.ndarray]) -> dict[str, float]:
        distance = float(self.xy_distance(self.data.qpos[:2], self.goal))
        return {
            "xy_distance": distance,
            "x_position": float(self.data.qpos[0]),
            "y_position": float(self.data.qpos[1]),
            "is_success": float(distance < self.success_threshold),
        }

    @staticmethod
    def xy_distance(achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """:return: the 2D distances between torso positions and targets, over any batch dimensions"""
        diff = np.asarray(achieved_goal, dtype=np.float64) - np.asarray(desired_goal, dtype=np.float64)
        return np.linalg.norm(diff, axis=-1)

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Minus ``reward_scale`` times the 2D distance, over any batch dimensions (App. D).

        :param achieved_goal: torso positions ``(..., 2)``
        :param desired_goal: targets ``(..., 2)``
        :param info: unused
        :return: rewards ``(...)``
        """
        return -self.reward_scale * self.xy_distance(achieved_goal, desired_goal)

    def compute_success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """``info["is_success"]`` for any goal pair: 2D distance below ``success_threshold``."""
        return (self.xy_distance(achieved_goal, desired_goal) < self.success_threshold).astype(np.float64)

    def compute_terminated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Always ``False``: episodes end by the time limit only."""
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def compute_truncated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Always ``False`` here: the registration's ``TimeLimit`` truncates."""
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the ant (``Ant-v5`` noise) and draw a target (or take ``options["goal"]``)."""
        super().reset(seed=seed)
        options = options or {}
        self.set_goal(options["goal"] if "goal" in options else self.sample_goal())
        obs = self._goal_obs()
        return obs, self._goal_info(obs)

    def goal_adapter(self) -> AntGoalAdapter:
        """:return: the :class:`AntGoalAdapter` that images this env"""
        return AntGoalAdapter()

    def step(self, action: np.ndarray):
        """Apply joint torques for ``frame_skip`` physics steps.

        :return: observation, reward, ``False``, ``False``, info
        """
        self.do_simulation(action, self.frame_skip)
        obs = self._goal_obs()
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], None))
        if self.render_mode == "human":
            self.render()
        return obs, reward, False, False, self._goal_info(obs)


class AntGoalAdapter:
    """Goal adapter of :class:`~sb3_skewfit.envs.image_goal.ImageGoalWrapper` for
    :class:`AntGoalEnv`. The goal is a torso (x, y) position; its image is the scene with the
    ant's torso moved there (height, orientation and joints as they are now). The default camera
    looks straight down on a 10 m square centred on the start, the +-3 m goal box and the ground
    the agents mostly cover (docs/results/ant.md).

    :param camera: default camera (see :func:`sb3_skewfit.envs.rendering.make_camera`)
    """

    def __init__(self, camera: CameraSpec = None) -> None:
        self.default_camera: CameraSpec = camera or {
            "lookat": (0.0, 0.0, 0.0),
            "distance": 12.0,
            "azimuth": 90.0,
            "elevation": -90.0,
        }

    def write_goal(self, model: mujoco.MjModel, data: mujoco.MjData, goal_state: np.ndarray) -> None:
        data.qpos[:2] = np.asarray(goal_state, dtype=np.float64)[:2]

    def goal_from_env(self, env: gym.Env) -> np.ndarray:
        return _ant_env(env).goal.copy()

    def set_env_goal(self, env: gym.Env, goal_state: np.ndarray) -> None:
        _ant_env(env).set_goal(goal_state)

    def sample_goal(self, env: gym.Env, rng: np.random.Generator) -> np.ndarray:
        return _ant_env(env).sample_goal(rng)

    def correct_goal(self, env: gym.Env, goal_state: np.ndarray) -> np.ndarray:
        return np.asarray(goal_state, dtype=np.float64)

    def metrics(self, env: gym.Env, achieved: np.ndarray, desired: np.ndarray) -> dict[str, float]:
        ant = _ant_env(env)
        return {
            "xy_distance": float(ant.xy_distance(achieved, desired)),
            "is_success": float(ant.compute_success(achieved, desired, None)),
        }


def _ant_env(env: gym.Env) -> AntGoalEnv:
    """The ant env under ``env``'s wrappers (the adapter is only given such envs)."""
    inner = env.unwrapped
    if not isinstance(inner, AntGoalEnv):
        raise TypeError(f"AntGoalAdapter images AntGoalEnv, got {type(inner).__name__}")
    return inner
