"""The base class of the tabletop goal environments and their goal adapter.

The environments are state-based goal environments (``observation``/``achieved_goal``/
``desired_goal`` vectors, a vectorised ``compute_reward`` and the paper's metrics in ``info``).
Episodes end only by the time limit of the registration (``terminated`` is always ``False``), as
relabelled goals reuse the stored ``done`` flags. The image variants are
:class:`sb3_skewfit.envs.image_goal.ImageGoalWrapper` around these, with :class:`SceneGoalAdapter`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any, ClassVar, cast

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from sb3_skewfit.envs.mujoco_utils import get_sim_state, set_sim_state
from sb3_skewfit.envs.rendering import CameraSpec, OffscreenRenderer
from sb3_skewfit.envs.tabletop.model_builder import SceneSpec, arm_elbow, load_scene_model, segment_pose


class TabletopGoalEnv(gym.Env):
    """Base class of the tabletop goal environments: hand control, goals, rewards, metrics.

    Goal vectors are ``achieved_goal`` = the task state (hand and object coordinates, App. D). The
    ``desired_goal`` space is the box of reachable states; the environment's own goals are drawn
    from the App. D goal boxes (:meth:`sample_goal`), and :meth:`set_goal` accepts any state in the
    ``desired_goal`` space.

    :param scene: the scene geometry (default: the class's scene)
    :param model_path: load this MJCF file instead of building the scene (same names required)
    :param frame_skip: physics steps per env step
    :param action_scale: hand displacement (m) commanded by an action of 1 on one axis
    :param reward_type: ``"dense"``: minus the Euclidean distance between the goal vectors (the
        state analogue of the latent-distance reward of RIG); ``"metric"``: minus the task metric
        (``puck_distance``, ``angle_difference``, ``object_distance``); ``"sparse"``: -1 unless
        the task metric is below ``success_threshold``, else 0
    :param success_threshold: task-metric threshold of ``info["is_success"]``
    :param render_mode: ``None`` or ``"rgb_array"`` (``render()`` draws the main camera with the
        goal markers)
    :param render_size: (width, height) of ``render()`` frames
    :param settle_goals: correct the env's own goals at reset into states the simulator holds
        (:meth:`settle_goal`), as the presampled goal sets are
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    default_scene: ClassVar[SceneSpec]
    #: Task-specific default of ``success_threshold`` and name of the paper's metric.
    default_success_threshold: ClassVar[float]
    metric_name: ClassVar[str]
    #: Which world axes (0 x, 1 y, 2 z) the action moves the hand along.
    controlled_axes: ClassVar[tuple[int, ...]]
    default_action_scale: ClassVar[float] = 0.02

    action_space: spaces.Box
    #: Set by :meth:`_setup_task`: the box of the goal vectors, of the observation vectors and the
    #: App. D goal boxes the env's own goals are drawn from.
    state_low: np.ndarray
    state_high: np.ndarray
    obs_low: np.ndarray
    obs_high: np.ndarray
    goal_low: np.ndarray
    goal_high: np.ndarray

    def __init__(
        self,
        *,
        scene: SceneSpec | None = None,
        model_path: str | os.PathLike | None = None,
        frame_skip: int = 10,
        action_scale: float | None = None,
        reward_type: str = "dense",
        success_threshold: float | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (256, 256),
        settle_goals: bool = True,
    ) -> None:
        if reward_type not in ("dense", "metric", "sparse"):
            raise ValueError(f"reward_type must be 'dense', 'metric' or 'sparse', got {reward_type!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if frame_skip < 1:
            raise ValueError(f"frame_skip must be >= 1, got {frame_skip}")
        self.scene = scene if scene is not None else self.default_scene
        self.model_path = model_path
        self.model = load_scene_model(self.scene, model_path)
        self.data = mujoco.MjData(self.model)
        self.frame_skip = int(frame_skip)
        self.action_scale = float(self.default_action_scale if action_scale is None else action_scale)
        self.reward_type = reward_type
        self.success_threshold = float(self.default_success_threshold if success_threshold is None else success_threshold)
        self.render_mode = render_mode
        self.render_size = cast("tuple[int, int]", tuple(render_size))
        self.settle_goals = bool(settle_goals)
        self._viewer: OffscreenRenderer | None = None

        m = self.model
        self._hand_body = self._id(mujoco.mjtObj.mjOBJ_BODY, "hand")
        self._hand_qpos = int(m.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, "hand_free")])
        self._hand_qvel = int(m.jnt_dofadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, "hand_free")])
        self._target_mocap = self._mocap_id("hand_target")
        self._link_mocaps = [self._mocap_id("upper_arm"), self._mocap_id("forearm")]
        self._marker_mocaps = (self._mocap_id("hand_goal_marker"), self._mocap_id("object_goal_marker"))
        self.hand_low = np.array(self.scene.hand_low, dtype=np.float64)
        self.hand_high = np.array(self.scene.hand_high, dtype=np.float64)
        self._axes = list(self.controlled_axes)
        self._setup_task()

        self.action_space = self._make_action_space()
        goal_box = spaces.Box(self.state_low.astype(np.float32), self.state_high.astype(np.float32), dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(self.obs_low.astype(np.float32), self.obs_high.astype(np.float32), dtype=np.float32),
                "achieved_goal": goal_box,
                "desired_goal": goal_box,
            }
        )
        self.goal = self.initial_state().copy()
        self._reset_simulation()

    # --- per-task hooks -------------------------------------------------------------------
    def _setup_task(self) -> None:
        """Look up object ids; set ``state_low/high``, ``obs_low/high``, ``goal_low/high``."""
        raise NotImplementedError

    def _make_action_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(len(self.controlled_axes),), dtype=np.float32)

    def initial_state(self) -> np.ndarray:
        """:return: the goal-space state the episode starts from"""
        raise NotImplementedError

    def achieved_state(self) -> np.ndarray:
        """:return: the current task state as a float64 goal vector"""
        raise NotImplementedError

    def _observation_vector(self, achieved: np.ndarray) -> np.ndarray:
        return achieved

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        """Write a goal-space state into ``data`` (hand, object, arm; zero velocities), no stepping.

        :param data: the simulation data (of this env's model)
        :param state: a goal vector
        """
        raise NotImplementedError

    def sample_goal(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """Draw a goal from the App. D goal boxes.

        :param rng: random generator (default: the env's ``np_random``)
        :return: a float64 goal vector
        """
        raise NotImplementedError

    def goal_metrics(self, achieved: np.ndarray, desired: np.ndarray) -> dict[str, np.ndarray]:
        """Task metrics over any batch dimensions (the last axis is the goal vector).

        :param achieved: achieved goal vectors
        :param desired: desired goal vectors
        :return: metric name -> array over the batch dimensions
        """
        raise NotImplementedError

    def _object_marker(self, goal: np.ndarray) -> Sequence[float] | None:
        return None

    def _hand_of(self, state: np.ndarray) -> np.ndarray:
        """Full 3D hand position of a goal vector."""
        raise NotImplementedError

    def _settle_action(self, goal: np.ndarray) -> np.ndarray:
        return np.zeros(self.action_space.shape, dtype=np.float32)

    def _before_physics(self, action: np.ndarray) -> None:
        """Task-specific use of the action (e.g. the pickup grasp)."""

    # --- shared machinery ----------------------------------------------------------------
    def _id(self, obj_type: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(self.model, obj_type, name)
        if i < 0:
            where = f"scene file {os.fspath(self.model_path)!r}" if self.model_path else f"scene {self.scene.name!r}"
            kind = str(obj_type).split("mjOBJ_")[-1].lower()
            raise ValueError(f"{where} has no {kind} named {name!r}, which {type(self).__name__} needs")
        return i

    def _mocap_id(self, body: str) -> int:
        return int(self.model.body_mocapid[self._id(mujoco.mjtObj.mjOBJ_BODY, body)])

    @property
    def hand_position(self) -> np.ndarray:
        """Current 3D hand position (a copy)."""
        return self.data.qpos[self._hand_qpos : self._hand_qpos + 3].copy()

    def _write_hand(self, data: mujoco.MjData, pos: np.ndarray | Sequence[float]) -> None:
        q, v = self._hand_qpos, self._hand_qvel
        data.qpos[q : q + 3] = pos
        data.qpos[q + 3 : q + 7] = (1.0, 0.0, 0.0, 0.0)
        data.qvel[v : v + 6] = 0.0
        data.mocap_pos[self._target_mocap] = pos
        data.mocap_quat[self._target_mocap] = (1.0, 0.0, 0.0, 0.0)
        self._update_arm(data, pos)

    def _update_arm(self, data: mujoco.MjData, hand: np.ndarray | Sequence[float]) -> None:
        spec = self.scene
        wrist = (float(hand[0]), float(hand[1]), float(hand[2]) + spec.wrist_length)
        elbow = arm_elbow(spec.arm_base, wrist, spec.arm_lengths, spec.arm_bend)
        for mocap, (a, b) in zip(self._link_mocaps, ((spec.arm_base, elbow), (elbow, wrist)), strict=False):
            pos, quat = segment_pose(a, b)
            data.mocap_pos[mocap] = pos
            data.mocap_quat[mocap] = quat

    def _clip_hand(self, pos: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(pos, self.hand_low), self.hand_high)

    def _simulate(self, action: np.ndarray) -> None:
        """One env step of physics: move the hand target, step, refresh the visible arm."""
        hand = self.data.qpos[self._hand_qpos : self._hand_qpos + 3]
        # The target is relative to where the hand is, not to the previous target, so a blocked hand
        # does not wind up force against an obstacle; uncontrolled axes are held at the box.
        target = self._clip_hand(hand + 0.0)
        target[self._axes] = hand[self._axes] + self.action_scale * action[: len(self._axes)]
        self.data.mocap_pos[self._target_mocap] = self._clip_hand(target)
        self._before_physics(action)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        self._update_arm(self.data, self.data.qpos[self._hand_qpos : self._hand_qpos + 3])

    def _reset_simulation(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.write_state(self.data, self.initial_state())
        mujoco.mj_forward(self.model, self.data)

    def _check_goal(self, goal: Any) -> np.ndarray:
        goal = np.asarray(goal, dtype=np.float64)
        low, high = self.state_low, self.state_high
        if goal.shape != low.shape:
            raise ValueError(f"Goal must have shape {low.shape}, got {goal.shape} ({goal.tolist()})")
        if not np.all(np.isfinite(goal)) or np.any(goal < low - 1e-6) or np.any(goal > high + 1e-6):
            raise ValueError(
                f"Goal {np.round(goal, 6).tolist()} is outside the goal space of {type(self).__name__}: "
                f"low {np.round(low, 6).tolist()}, high {np.round(high, 6).tolist()}"
            )
        return np.clip(goal, low, high)

    def set_goal(self, goal: Any) -> None:
        """Pursue ``goal`` for the rest of the episode.

        :param goal: a state in the ``desired_goal`` space
        :raises ValueError: naming the goal and the box if it lies outside the goal space
        """
        self.goal = self._check_goal(goal)
        self.data.mocap_pos[self._marker_mocaps[0]] = self._hand_of(self.goal)
        marker = self._object_marker(self.goal)
        self.data.mocap_pos[self._marker_mocaps[1]] = marker if marker is not None else (0.0, 0.0, -1.0)

    def settle_goal(self, goal: Any, n_steps: int = 10) -> np.ndarray:
        """Make a goal a state the simulator really holds: write it, hold the hand still for
        ``n_steps`` env steps (grasping for lifted pickup goals), read the resulting state.

        The simulation is restored afterwards and the result does not depend on the current state.

        :param goal: a goal vector
        :param n_steps: env steps to simulate
        :return: the settled goal vector
        """
        goal = self._check_goal(goal)
        saved = get_sim_state(self.model, self.data)
        try:
            mujoco.mj_resetData(self.model, self.data)
            self.write_state(self.data, goal)
            mujoco.mj_forward(self.model, self.data)
            action = self._settle_action(goal)
            for _ in range(n_steps):
                self._simulate(action)
            return np.clip(self.achieved_state(), self.state_low, self.state_high)
        finally:
            set_sim_state(self.model, self.data, saved)

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Reward for goal vectors with any batch dimensions (see ``reward_type``).

        :param achieved_goal: achieved goals, shape ``(..., goal_dim)``
        :param desired_goal: desired goals, same shape
        :param info: unused (kept for the goal-env signature)
        :return: rewards, shape ``(...)``
        """
        achieved_goal = np.asarray(achieved_goal, dtype=np.float64)
        desired_goal = np.asarray(desired_goal, dtype=np.float64)
        if self.reward_type == "dense":
            return -np.linalg.norm(achieved_goal - desired_goal, axis=-1)
        metric = self.goal_metrics(achieved_goal, desired_goal)[self.metric_name]
        if self.reward_type == "metric":
            return -metric
        return -(metric > self.success_threshold).astype(np.float64)

    def compute_success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """``info["is_success"]`` for goal vectors with any batch dimensions: the task metric below
        ``success_threshold``; shape ``(...)``, float as in ``info``."""
        metric = self.goal_metrics(np.asarray(achieved_goal, dtype=np.float64), np.asarray(desired_goal, dtype=np.float64))
        return (np.asarray(metric[self.metric_name]) < self.success_threshold).astype(np.float64)

    def compute_terminated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Always ``False``: episodes end by the time limit only."""
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def compute_truncated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Always ``False`` here: the registration's ``TimeLimit`` truncates."""
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def _info(self, achieved: np.ndarray) -> dict[str, Any]:
        info = {key: float(value) for key, value in self.goal_metrics(achieved, self.goal).items()}
        info["is_success"] = float(info[self.metric_name] < self.success_threshold)
        return info

    def _get_obs(self, achieved: np.ndarray) -> dict[str, np.ndarray]:
        return {
            "observation": np.clip(self._observation_vector(achieved), self.obs_low, self.obs_high).astype(np.float32),
            "achieved_goal": achieved.astype(np.float32),
            "desired_goal": self.goal.astype(np.float32),
        }

    def _keep_state_on_reset(self, seed: int | None, options: dict[str, Any]) -> bool:
        return False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: reset the simulation (unless the task is reset-free) and draw a goal.

        :param seed: seed of the env's random generator
        :param options: ``{"goal": vector}`` to start with a given goal instead of a sampled one;
            door: ``{"reinitialise": True}`` to restart from the initial state
        :return: observation and info
        """
        super().reset(seed=seed)
        options = options or {}
        if not self._keep_state_on_reset(seed, options):
            self._reset_simulation()
        if "goal" in options:
            self.set_goal(options["goal"])
        else:
            goal = self.sample_goal()
            self.set_goal(self.settle_goal(goal) if self.settle_goals else goal)
        achieved = np.clip(self.achieved_state(), self.state_low, self.state_high)
        return self._get_obs(achieved), self._info(achieved)

    def step(self, action: np.ndarray):
        """Move the hand by ``action * action_scale`` (clipped to the hand box) and simulate.

        :param action: values in [-1, 1] (clipped)
        :return: observation, reward, terminated (always ``False``), truncated (``False``; the time
            limit wrapper truncates), info with the task metrics and ``is_success``
        """
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self._simulate(action)
        achieved = np.clip(self.achieved_state(), self.state_low, self.state_high)
        obs = self._get_obs(achieved)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], None))
        return obs, reward, False, False, self._info(achieved)

    def render(self) -> np.ndarray | None:
        """:return: an RGB frame of the main camera with the goal markers (``render_mode="rgb_array"``)"""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode='rgb_array'")
            return None
        if self._viewer is None:
            self._viewer = OffscreenRenderer(
                self.model, *self.render_size, camera="main", hide_sites=False, low_tessellation=False
            )
            self._viewer.option.sitegroup[:] = 0
            self._viewer.option.sitegroup[1] = 1
        return self._viewer.render(self.data)

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def goal_adapter(self) -> SceneGoalAdapter:
        """:return: the :class:`SceneGoalAdapter` of this env"""
        return SceneGoalAdapter(self)


class SceneGoalAdapter:
    """Goal adapter of :class:`sb3_skewfit.envs.image_goal.ImageGoalWrapper` for the tabletop
    scenes (they know how to write their own states: hand, object, arm, grasp).

    :param env: the scene environment (``env.unwrapped`` is used)
    """

    default_camera: CameraSpec = "main"

    def __init__(self, env: gym.Env) -> None:
        self.scene_env = _scene_env(env)

    def write_goal(self, model: mujoco.MjModel, data: mujoco.MjData, goal_state: np.ndarray) -> None:
        self.scene_env.write_state(data, np.asarray(goal_state, dtype=np.float64))

    def goal_from_env(self, env: gym.Env) -> np.ndarray:
        return _scene_env(env).goal.copy()

    def set_env_goal(self, env: gym.Env, goal_state: np.ndarray) -> None:
        _scene_env(env).set_goal(goal_state)

    def sample_goal(self, env: gym.Env, rng: np.random.Generator) -> np.ndarray:
        return _scene_env(env).sample_goal(rng)

    def correct_goal(self, env: gym.Env, goal_state: np.ndarray) -> np.ndarray:
        # E.g. pickup: simulate the grasp / let the cube settle, store what the simulator holds.
        return _scene_env(env).settle_goal(goal_state)

    def metrics(self, env: gym.Env, achieved: np.ndarray, desired: np.ndarray) -> dict[str, float]:
        scene = _scene_env(env)
        info = {key: float(value) for key, value in scene.goal_metrics(achieved, desired).items()}
        info["is_success"] = float(info[scene.metric_name] < scene.success_threshold)
        return info


def _scene_env(env: gym.Env) -> TabletopGoalEnv:
    """The tabletop env under ``env``'s wrappers (the adapter is only given such envs)."""
    return cast(TabletopGoalEnv, env.unwrapped)
