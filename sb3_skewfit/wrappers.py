"""Environment wrappers.

:class:`ImageGoalWrapper` turns a state-based MuJoCo goal environment into the image goal
environment of RIG / Skew-Fit (App. C.5, D): the observation, the achieved goal and the desired goal
are 48 x 48 RGB frames of the scene. The desired-goal frame is rendered by setting the simulator to
the goal state, drawing it and restoring the simulation bit-exactly. How a goal state is written
into a given simulator is the job of a small :class:`GoalAdapter`; adapters exist for the scenes
of :mod:`sb3_skewfit.envs.scenes` and for the gymnasium-robotics Fetch tasks.
"""

from __future__ import annotations

import os
import types
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from gymnasium import spaces  # noqa: E402

from sb3_skewfit.envs.scenes import get_sim_state, set_sim_state  # noqa: E402
from sb3_skewfit.rendering import CameraSpec, OffscreenRenderer, make_camera  # noqa: E402

if TYPE_CHECKING:
    from sb3_skewfit.envs.goal_sets import GoalSet


# ---------------------------------------------------------------------------------------------
# Goal adapters: how to write a goal state into a simulator
# ---------------------------------------------------------------------------------------------
@runtime_checkable
class GoalAdapter(Protocol):
    """What :class:`ImageGoalWrapper` needs to know about a goal environment.

    ``env`` arguments are the wrapped environment (use ``env.unwrapped``). A goal state is the
    vector the environment puts in ``desired_goal``.
    """

    #: camera used when the wrapper is given none (see :func:`sb3_skewfit.rendering.make_camera`)
    default_camera: CameraSpec

    def write_goal(self, model: mujoco.MjModel, data: mujoco.MjData, goal_state: np.ndarray) -> None:
        """Write the configuration of ``goal_state`` into ``data`` (no stepping: the wrapper calls
        ``mj_forward``, renders and restores the previous state)."""

    def goal_from_env(self, env: gym.Env) -> np.ndarray:
        """:return: the goal state the environment currently pursues"""

    def set_env_goal(self, env: gym.Env, goal_state: np.ndarray) -> None:
        """Make the environment pursue ``goal_state`` (raise ``ValueError`` if it is invalid)."""

    def sample_goal(self, env: gym.Env, rng: np.random.Generator) -> np.ndarray:
        """:return: a goal state from the environment's goal distribution, drawn with ``rng``"""

    def correct_goal(self, env: gym.Env, goal_state: np.ndarray) -> np.ndarray:
        """:return: the state the simulator really holds for ``goal_state`` (e.g. after letting
        an object settle); the identity where no correction is needed"""

    def metrics(self, env: gym.Env, achieved: np.ndarray, desired: np.ndarray) -> dict[str, float]:
        """:return: the environment's metrics (including ``is_success``) for a pair of goal states"""


class SceneGoalAdapter:
    """Adapter for the tabletop scenes of :mod:`sb3_skewfit.envs.scenes` (they know how to write
    their own states: hand, object, arm, grasp).

    :param env: the scene environment (``env.unwrapped`` is used)
    """

    default_camera: CameraSpec = "main"

    def __init__(self, env: gym.Env) -> None:
        self.scene_env = env.unwrapped

    def write_goal(self, model: mujoco.MjModel, data: mujoco.MjData, goal_state: np.ndarray) -> None:
        self.scene_env.write_state(data, np.asarray(goal_state, dtype=np.float64))

    def goal_from_env(self, env: gym.Env) -> np.ndarray:
        return env.unwrapped.goal.copy()

    def set_env_goal(self, env: gym.Env, goal_state: np.ndarray) -> None:
        env.unwrapped.set_goal(goal_state)

    def sample_goal(self, env: gym.Env, rng: np.random.Generator) -> np.ndarray:
        return env.unwrapped.sample_goal(rng)

    def correct_goal(self, env: gym.Env, goal_state: np.ndarray) -> np.ndarray:
        # E.g. pickup: simulate the grasp / let the cube settle, store what the simulator holds.
        return env.unwrapped.settle_goal(goal_state)

    def metrics(self, env: gym.Env, achieved: np.ndarray, desired: np.ndarray) -> dict[str, float]:
        scene = env.unwrapped
        info = {key: float(value) for key, value in scene.goal_metrics(achieved, desired).items()}
        info["is_success"] = float(info[scene.metric_name] < scene.success_threshold)
        return info


class FetchGoalAdapter:
    """Adapter for gymnasium-robotics FetchPush / FetchSlide / FetchPickAndPlace: the goal is the object
    position; the goal image shows the object there and the arm where it is now (the Fetch goal
    says nothing about the gripper; pick-and-place goals in the air show a floating object).

    :param object_joint: name of the object's free joint
    :param camera: default camera (a free camera looking over the table)
    """

    #: name of the goal distance in :meth:`metrics`
    distance_metric = "object_distance"

    def __init__(self, object_joint: str = "object0:joint", camera: CameraSpec = None) -> None:
        self.object_joint = object_joint
        self.default_camera = camera or {"lookat": (1.3, 0.75, 0.42), "distance": 0.72, "azimuth": 150.0, "elevation": -45.0}
        self._addr: tuple[int, int] | None = None

    def _object_addr(self, model: mujoco.MjModel) -> tuple[int, int]:
        if self._addr is None:
            joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, self.object_joint)
            if joint < 0:
                raise ValueError(f"The model has no joint named {self.object_joint!r} (FetchGoalAdapter)")
            self._addr = int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])
        return self._addr

    def write_goal(self, model: mujoco.MjModel, data: mujoco.MjData, goal_state: np.ndarray) -> None:
        qpos, qvel = self._object_addr(model)
        data.qpos[qpos : qpos + 3] = goal_state[:3]
        data.qvel[qvel : qvel + 6] = 0.0

    def goal_from_env(self, env: gym.Env) -> np.ndarray:
        return np.array(env.unwrapped.goal, dtype=np.float64)

    def set_env_goal(self, env: gym.Env, goal_state: np.ndarray) -> None:
        goal = np.asarray(goal_state, dtype=np.float64)
        if goal.shape != (3,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"Fetch goal must be 3 finite floats (object x, y, z), got {goal.tolist()}")
        env.unwrapped.goal = goal.copy()

    def sample_goal(self, env: gym.Env, rng: np.random.Generator) -> np.ndarray:
        inner = env.unwrapped
        saved = inner.np_random
        inner.np_random = rng  # Fetch's own goal sampler draws from the env generator
        try:
            return np.array(inner._sample_goal(), dtype=np.float64)
        finally:
            inner.np_random = saved

    def correct_goal(self, env: gym.Env, goal_state: np.ndarray) -> np.ndarray:
        return np.asarray(goal_state, dtype=np.float64)

    def metrics(self, env: gym.Env, achieved: np.ndarray, desired: np.ndarray) -> dict[str, float]:
        distance = float(np.linalg.norm(np.asarray(achieved) - np.asarray(desired)))
        return {self.distance_metric: distance, "is_success": float(env.unwrapped._is_success(achieved, desired))}


class FetchReachGoalAdapter(FetchGoalAdapter):
    """Adapter for gymnasium-robotics FetchReach: the goal is the gripper position. The goal image
    shows the arm with its gripper there: the mocap target is put at the goal and the simulation is
    stepped until the arm has followed it (as Fetch's own reset moves the arm to its start), then
    the wrapper restores the saved state.

    :param mocap_body: name of the mocap body welded to the gripper
    :param grip_site: the site whose position is the achieved goal
    :param settle_steps: simulation steps for the arm to follow the mocap target (done twice)
    :param camera: default camera (a free camera looking at the gripper's workspace)
    """

    distance_metric = "hand_distance"

    def __init__(
        self, mocap_body: str = "robot0:mocap", grip_site: str = "robot0:grip", settle_steps: int = 200, camera: CameraSpec = None
    ) -> None:
        super().__init__(camera=camera or {"lookat": (1.3, 0.75, 0.5), "distance": 1.2, "azimuth": 150.0, "elevation": -30.0})
        self.mocap_body = mocap_body
        self.grip_site = grip_site
        self.settle_steps = int(settle_steps)

    def write_goal(self, model: mujoco.MjModel, data: mujoco.MjData, goal_state: np.ndarray) -> None:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, self.mocap_body)
        if body < 0 or model.body_mocapid[body] < 0:
            raise ValueError(f"The model has no mocap body named {self.mocap_body!r} (FetchReachGoalAdapter)")
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, self.grip_site)
        if site < 0:
            raise ValueError(f"The model has no site named {self.grip_site!r} (FetchReachGoalAdapter)")
        mocap = model.body_mocapid[body]
        goal = np.asarray(goal_state[:3], dtype=np.float64)
        data.mocap_pos[mocap] = goal
        # The weld holds the gripper body at the target, the grip site a few cm from it: correct once.
        for _ in range(2):
            data.qvel[:] = 0.0
            mujoco.mj_step(model, data, nstep=self.settle_steps)
            data.mocap_pos[mocap] += goal - data.site_xpos[site]


#: Free cameras of the Fetch tasks (FetchSlide's goals lie up to 0.7 m beyond the start of the puck).
FETCH_CAMERAS = {
    "slide": {"lookat": (1.55, 0.75, 0.42), "distance": 1.5, "azimuth": 180.0, "elevation": -50.0},
}


def default_goal_adapter(env: gym.Env) -> GoalAdapter:
    """Pick the adapter of a known environment.

    :param env: the environment to wrap
    :return: ``env.unwrapped.goal_adapter()`` if the env provides one; for gymnasium-robotics Fetch
        envs a :class:`FetchGoalAdapter` (Push, Slide, PickAndPlace) or a
        :class:`FetchReachGoalAdapter` (Reach)
    :raises TypeError: for any other environment (pass ``adapter=`` explicitly)
    """
    inner = env.unwrapped
    if callable(getattr(inner, "goal_adapter", None)):
        return inner.goal_adapter()
    if type(inner).__module__.startswith("gymnasium_robotics.envs.fetch") or "Fetch" in type(inner).__name__:
        if not getattr(inner, "has_object", False):
            return FetchReachGoalAdapter()
        return FetchGoalAdapter(camera=FETCH_CAMERAS["slide"] if "Slide" in type(inner).__name__ else None)
    raise TypeError(
        f"No goal adapter known for {type(inner).__name__}: pass adapter=... (an object implementing "
        "sb3_skewfit.wrappers.GoalAdapter: write_goal, goal_from_env, set_env_goal, sample_goal, correct_goal, metrics)"
    )


# ---------------------------------------------------------------------------------------------
# The image goal wrapper
# ---------------------------------------------------------------------------------------------
class ImageGoalWrapper(gym.Wrapper):
    """Image observations and image goals for any MuJoCo goal env exposing ``model`` and ``data``.

    - ``observation_space``: ``Dict(observation, achieved_goal, desired_goal)``, each a
      ``Box(0, 255, (image_size, image_size, 3), uint8)``; ``achieved_goal`` is the current frame
      (the same image as ``observation``), ``desired_goal`` the frame of the goal state.
    - ``info``: the wrapped env's info (its true-state metrics) plus ``state_observation``,
      ``state_achieved_goal``, ``state_desired_goal`` (the wrapped env's vectors) and
      ``state_reward``.
    - Reward: :meth:`compute_reward` is minus the Euclidean distance between the images scaled to
      [0, 1]. RIG's latent-distance reward is computed from the VAE elsewhere; this one only keeps
      the goal-env contract (vectorised, consistent with ``step``).
    - Goals: at every reset the wrapped env draws its goal and the goal frame is rendered from it;
      with a goal set (``goal_set=...`` or ``eval_goals=True``) the goal and its frame are taken
      from presampled (state, image) pairs instead (:mod:`sb3_skewfit.envs.goal_sets`).

    The renderer (one OpenGL context) is created on the first frame, i.e. inside a
    ``SubprocVecEnv`` worker rather than in the parent process.

    :param env: the goal env (its ``unwrapped`` must have MuJoCo ``model`` and ``data``)
    :param adapter: how goal states are written and drawn (default: :func:`default_goal_adapter`)
    :param camera: camera name, id, free-camera dict, or ``None`` for the adapter's default
    :param image_size: image side in pixels. The ConvVAE of the paper (App. C.5) takes 48 x 48
        only; other sizes work here but need another encoder
    :param goal_set: presampled goals to use at every reset: a :class:`GoalSet` or the path of a
        saved one
    :param eval_goals: use the cached goal set of this env (generated on first use from
        ``goal_set_seed``; see :func:`sb3_skewfit.envs.goal_sets.goal_set_for`)
    :param n_eval_goals: size of that goal set
    :param goal_set_seed: seed of that goal set
    :param goal_set_order: ``"random"`` (a goal drawn at each reset, seeded by the reset seed) or
        ``"cycle"`` (goals in order, for a fixed evaluation sweep)
    :param hide_sites: hide all sites (goal markers) in the frames
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        env: gym.Env,
        adapter: GoalAdapter | None = None,
        camera: CameraSpec = None,
        image_size: int = 48,
        *,
        goal_set: GoalSet | str | os.PathLike | None = None,
        eval_goals: bool = False,
        n_eval_goals: int = 100,
        goal_set_seed: int = 0,
        goal_set_order: str = "random",
        hide_sites: bool = True,
    ) -> None:
        super().__init__(env)
        inner = env.unwrapped
        if not isinstance(getattr(inner, "model", None), mujoco.MjModel) or not isinstance(
            getattr(inner, "data", None), mujoco.MjData
        ):
            raise TypeError(f"ImageGoalWrapper needs a MuJoCo env exposing .model and .data; {type(inner).__name__} does not")
        if isinstance(image_size, bool) or not isinstance(image_size, (int, np.integer)) or not 8 <= image_size <= 1024:
            raise ValueError(f"image_size must be an integer in [8, 1024] (the paper's ConvVAE needs 48), got {image_size!r}")
        if goal_set_order not in ("random", "cycle"):
            raise ValueError(f"goal_set_order must be 'random' or 'cycle', got {goal_set_order!r}")
        if not isinstance(env.observation_space, spaces.Dict) or "desired_goal" not in env.observation_space.spaces:
            raise TypeError("ImageGoalWrapper wraps goal envs: a Dict observation space with 'desired_goal'")
        self.adapter = adapter if adapter is not None else default_goal_adapter(env)
        self.camera = camera if camera is not None else self.adapter.default_camera
        self.image_size = int(image_size)
        make_camera(inner.model, self.camera)  # fail now, not in a worker, for unknown cameras
        self.renderer = OffscreenRenderer(inner.model, self.image_size, self.image_size, self.camera, hide_sites=hide_sites)
        image_space = spaces.Box(0, 255, shape=(self.image_size, self.image_size, 3), dtype=np.uint8)
        self.observation_space = spaces.Dict(
            {"observation": image_space, "achieved_goal": image_space, "desired_goal": image_space}
        )
        self.n_eval_goals = int(n_eval_goals)
        self.goal_set_seed = int(goal_set_seed)
        self.goal_set_order = goal_set_order
        self._want_eval_goals = bool(eval_goals) and goal_set is None
        self.goal_set: GoalSet | None = None
        if goal_set is not None:
            self.use_goal_set(goal_set)
        self._goal_rng = np.random.default_rng(self.goal_set_seed)
        self._goal_cursor = 0
        self.goal_image: np.ndarray | None = None
        self.goal_index: int | None = None
        self._last_image: np.ndarray | None = None

    @property
    def render_mode(self) -> str:
        """Always ``"rgb_array"``: :meth:`render` returns the current frame."""
        return "rgb_array"

    # --- simulator access ------------------------------------------------------------------
    @property
    def sim_model(self) -> mujoco.MjModel:
        """The wrapped env's ``MjModel``."""
        return self.env.unwrapped.model

    @property
    def sim_data(self) -> mujoco.MjData:
        """The wrapped env's ``MjData``."""
        return self.env.unwrapped.data

    def render_frame(self) -> np.ndarray:
        """:return: the current scene as an ``(image_size, image_size, 3)`` uint8 frame"""
        return self.renderer.render(self.sim_data)

    def render_goal_image(self, goal_state: np.ndarray) -> np.ndarray:
        """Render a goal state: save the simulation, write the goal (adapter), ``mj_forward``,
        render, restore the saved state bit-exactly (``mj_setState`` + ``mj_forward``).

        :param goal_state: a goal vector of the wrapped env
        :return: the goal frame
        """
        model, data = self.sim_model, self.sim_data
        saved = get_sim_state(model, data)
        try:
            self.adapter.write_goal(model, data, np.asarray(goal_state, dtype=np.float64))
            mujoco.mj_forward(model, data)
            return self.renderer.render(data, refresh=False)
        finally:
            set_sim_state(model, data, saved)

    # --- goal sets ------------------------------------------------------------------------
    def use_goal_set(self, goal_set: GoalSet | str | os.PathLike | None) -> None:
        """Take the goals of later resets from ``goal_set`` (``None``: back to the env's own goals).

        :param goal_set: a :class:`GoalSet`, the path of a saved one, or ``None``
        """
        from sb3_skewfit.envs.goal_sets import GoalSet

        if goal_set is None:
            self.goal_set = None
            return
        if not isinstance(goal_set, GoalSet):
            goal_set = GoalSet.load(goal_set)
        expected = (self.image_size, self.image_size, 3)
        if goal_set.images.shape[1:] != expected:
            raise ValueError(f"Goal set images have shape {goal_set.images.shape[1:]}, this wrapper renders {expected}")
        goal_space = self.env.observation_space["desired_goal"]
        if goal_set.states.shape[1:] != goal_space.shape:
            raise ValueError(f"Goal set states have shape {goal_set.states.shape[1:]}, the env's goals {goal_space.shape}")
        self.goal_set = goal_set
        self._goal_cursor = 0

    def _next_goal_index(self) -> int:
        assert self.goal_set is not None
        if self.goal_set_order == "cycle":
            index = self._goal_cursor % len(self.goal_set)
            self._goal_cursor += 1
            return index
        return int(self._goal_rng.integers(len(self.goal_set)))

    # --- gym API --------------------------------------------------------------------------
    def _image_obs(self, image: np.ndarray) -> dict[str, np.ndarray]:
        assert self.goal_image is not None
        # Fresh arrays every call: callers may keep or modify what they are given.
        return {"observation": image, "achieved_goal": image.copy(), "desired_goal": self.goal_image.copy()}

    def _add_state(self, info: dict[str, Any], obs: Mapping[str, np.ndarray]) -> dict[str, Any]:
        info = dict(info)
        info["state_observation"] = obs["observation"]
        info["state_achieved_goal"] = obs["achieved_goal"]
        info["state_desired_goal"] = obs["desired_goal"]
        return info

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the wrapped env, choose the goal (env's own or from the goal set), render both.

        :param seed: passed to the wrapped env; also reseeds the goal-set draw
        :param options: passed to the wrapped env
        :return: image observation and info
        """
        obs, info = self.env.reset(seed=seed, options=options)
        obs = dict(obs)
        if seed is not None:
            self._goal_rng = np.random.default_rng(seed)
            self._goal_cursor = 0
        if self._want_eval_goals and self.goal_set is None:
            from sb3_skewfit.envs.goal_sets import goal_set_for

            self.use_goal_set(goal_set_for(self, self.n_eval_goals, self.goal_set_seed))
        if self.goal_set is not None:
            self.goal_index = self._next_goal_index()
            goal_state = self.goal_set.states[self.goal_index]
            self.adapter.set_env_goal(self.env, goal_state)
            space = self.env.observation_space["desired_goal"]
            obs["desired_goal"] = np.asarray(goal_state, dtype=space.dtype).copy()
            info = {**info, **self.adapter.metrics(self.env, obs["achieved_goal"], obs["desired_goal"])}
            self.goal_image = self.goal_set.images[self.goal_index].copy()
        else:
            self.goal_index = None
            self.goal_image = self.render_goal_image(obs["desired_goal"])
        image = self.render_frame()
        self._last_image = image
        info = self._add_state(info, obs)
        info["goal_index"] = -1 if self.goal_index is None else self.goal_index
        return self._image_obs(image), info

    def step(self, action: Any):
        """Step the wrapped env and render the new frame.

        :param action: the wrapped env's action
        :return: image observation, image reward (see :meth:`compute_reward`), terminated,
            truncated, info (wrapped env's info + ``state_*`` keys + ``state_reward``)
        """
        obs, state_reward, terminated, truncated, info = self.env.step(action)
        image = self.render_frame()
        self._last_image = image
        image_obs = self._image_obs(image)
        info = self._add_state(info, obs)
        info["state_reward"] = float(state_reward)
        reward = float(self.compute_reward(image_obs["achieved_goal"], image_obs["desired_goal"], info))
        return image_obs, reward, terminated, truncated, info

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Minus the Euclidean distance between images scaled to [0, 1], over any batch dimensions.

        :param achieved_goal: images, shape ``(..., H, W, 3)``
        :param desired_goal: images, same shape
        :param info: unused
        :return: rewards, shape ``(...)``
        """
        a = np.asarray(achieved_goal, dtype=np.float32)
        d = np.asarray(desired_goal, dtype=np.float32)
        diff = (a - d).reshape(*a.shape[:-3], -1) * np.float32(1.0 / 255.0)
        return -np.sqrt(np.einsum("...i,...i->...", diff, diff)).astype(np.float64)

    def render(self) -> np.ndarray:
        """:return: the current frame (observation size)"""
        return self.render_frame()

    def close(self) -> None:
        self.renderer.close()
        super().close()


def get_image_goal_wrapper(env: gym.Env) -> ImageGoalWrapper:
    """Find the :class:`ImageGoalWrapper` inside a stack of gymnasium wrappers (e.g. the
    ``TimeLimit`` / ``OrderEnforcing`` layers ``gym.make`` adds).

    :param env: an env returned by ``gym.make`` or any wrapper stack
    :return: the image goal wrapper
    :raises TypeError: if there is none
    """
    layer: Any = env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, ImageGoalWrapper):
            return layer
        layer = layer.env
    raise TypeError(f"No ImageGoalWrapper in {env}")


# ---------------------------------------------------------------------------------------------
# Construction helpers used by the registrations
# ---------------------------------------------------------------------------------------------
def _make_base_env(base: str, kwargs: dict[str, Any]) -> gym.Env:
    """Build an env without gymnasium's wrappers from a registered id or a ``module:attr`` entry."""
    from gymnasium.envs.registration import load_env_creator

    if ":" in base:
        return load_env_creator(base)(**kwargs)
    spec = gym.spec(base)
    creator = spec.entry_point if callable(spec.entry_point) else load_env_creator(spec.entry_point)
    return creator(**{**spec.kwargs, **kwargs})


def make_image_goal_env(
    base: str,
    *,
    base_kwargs: dict[str, Any] | None = None,
    adapter: GoalAdapter | None = None,
    camera: CameraSpec = None,
    image_size: int = 48,
    goal_set: GoalSet | str | os.PathLike | None = None,
    eval_goals: bool = False,
    n_eval_goals: int = 100,
    goal_set_seed: int = 0,
    goal_set_order: str = "random",
    **env_kwargs: Any,
) -> ImageGoalWrapper:
    """Entry point of the registered visual envs: build the state env, wrap it.

    :param base: registered id of the state env (``"SkewFit/Pusher-v0"``) or ``"module:callable"``
    :param base_kwargs: keyword arguments of the state env from the registration
    :param adapter: see :class:`ImageGoalWrapper`
    :param camera: see :class:`ImageGoalWrapper`
    :param image_size: see :class:`ImageGoalWrapper`
    :param goal_set: see :class:`ImageGoalWrapper`
    :param eval_goals: see :class:`ImageGoalWrapper`
    :param n_eval_goals: see :class:`ImageGoalWrapper`
    :param goal_set_seed: see :class:`ImageGoalWrapper`
    :param goal_set_order: see :class:`ImageGoalWrapper`
    :param env_kwargs: more keyword arguments for the state env (e.g. ``reward_type``)
    :return: the wrapped env (gymnasium adds the time limit of the registration)
    """
    env = _make_base_env(base, {**(base_kwargs or {}), **env_kwargs})
    return ImageGoalWrapper(
        env,
        adapter=adapter,
        camera=camera,
        image_size=image_size,
        goal_set=goal_set,
        eval_goals=eval_goals,
        n_eval_goals=n_eval_goals,
        goal_set_seed=goal_set_seed,
        goal_set_order=goal_set_order,
    )


# gymnasium-robotics 1.4.2 checks joint types with `jnt_type in (mjJNT_HINGE, mjJNT_SLIDE)`, which is
# False for the numpy integers recent mujoco releases return: Fetch fails at construction. These
# replacements of its joint helpers compare integers; everything else is gymnasium-robotics' own.
_JOINT_WIDTHS = {
    int(mujoco.mjtJoint.mjJNT_FREE): (7, 6),
    int(mujoco.mjtJoint.mjJNT_BALL): (4, 3),
    int(mujoco.mjtJoint.mjJNT_SLIDE): (1, 1),
    int(mujoco.mjtJoint.mjJNT_HINGE): (1, 1),
}


def _joint_slices(model: mujoco.MjModel, name: str) -> tuple[slice, slice]:
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if joint < 0:
        raise ValueError(f"Joint {name!r} is not part of the model")
    nq, nv = _JOINT_WIDTHS[int(model.jnt_type[joint])]
    qpos, qvel = int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])
    return slice(qpos, qpos + nq), slice(qvel, qvel + nv)


def _fetch_utils() -> types.SimpleNamespace:
    from gymnasium_robotics.utils import mujoco_utils

    utils = types.SimpleNamespace(**{k: v for k, v in vars(mujoco_utils).items() if not k.startswith("__")})

    def set_joint_qpos(model, data, name, value):
        data.qpos[_joint_slices(model, name)[0]] = value

    def set_joint_qvel(model, data, name, value):
        data.qvel[_joint_slices(model, name)[1]] = value

    def get_joint_qpos(model, data, name):
        return data.qpos[_joint_slices(model, name)[0]].copy()

    def get_joint_qvel(model, data, name):
        return data.qvel[_joint_slices(model, name)[1]].copy()

    def robot_get_obs(model, data, joint_names):
        names = [n for n in joint_names if n.startswith("robot")]
        if data.qpos is None or not names:
            return np.zeros(0), np.zeros(0)
        return (
            np.squeeze(np.array([get_joint_qpos(model, data, n) for n in names])),
            np.squeeze(np.array([get_joint_qvel(model, data, n) for n in names])),
        )

    utils.set_joint_qpos, utils.set_joint_qvel = set_joint_qpos, set_joint_qvel
    utils.get_joint_qpos, utils.get_joint_qvel = get_joint_qpos, get_joint_qvel
    utils.robot_get_obs = robot_get_obs
    return utils


def _fetch_needs_joint_fix() -> bool:
    joint_type = np.array([int(mujoco.mjtJoint.mjJNT_HINGE)], dtype=np.int32)[0]
    return joint_type not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)


_FETCH_CLASSES: dict[str, type] = {}


def _hide_mocap_geoms(env: gym.Env) -> gym.Env:
    # Fetch draws its mocap target as 1 m long green cross-hair boxes: a debugging aid that would
    # cut across every frame. Make them transparent (they never collide).
    model = env.unwrapped.model
    for geom in range(model.ngeom):
        if model.body_mocapid[model.geom_bodyid[geom]] >= 0:
            model.geom_rgba[geom, 3] = 0.0
    return env


#: Fetch tasks :func:`make_fetch_env` builds: name -> (module, class) in gymnasium_robotics.envs.fetch.
FETCH_TASKS = {
    "reach": ("reach", "MujocoFetchReachEnv"),
    "push": ("push", "MujocoFetchPushEnv"),
    "slide": ("slide", "MujocoFetchSlideEnv"),
    "pick_and_place": ("pick_and_place", "MujocoFetchPickAndPlaceEnv"),
}


def make_fetch_env(task: str = "push", *, hide_mocap: bool = True, **kwargs: Any) -> gym.Env:
    """Build gymnasium-robotics' ``FetchReach`` / ``FetchPush`` / ``FetchSlide`` / ``FetchPickAndPlace``
    (v4, no time limit), with its joint helpers replaced, for this env only, where the installed
    mujoco breaks them; gymnasium-robotics itself is left unchanged.

    :param task: ``"reach"``, ``"push"``, ``"slide"`` or ``"pick_and_place"``
    :param hide_mocap: make the green cross-hair of the mocap target invisible
    :param kwargs: passed to the Fetch env (e.g. ``reward_type="dense"``)
    :return: the env
    """
    if task not in FETCH_TASKS:
        raise ValueError(f"task must be one of {sorted(FETCH_TASKS)}, got {task!r}")
    import importlib

    module, name = FETCH_TASKS[task]
    base = getattr(importlib.import_module(f"gymnasium_robotics.envs.fetch.{module}"), name)
    if not _fetch_needs_joint_fix():
        env = base(**kwargs)
        return _hide_mocap_geoms(env) if hide_mocap else env
    if task not in _FETCH_CLASSES:
        utils = _fetch_utils()

        def _get_utils(self):
            return utils

        def _set_utils(self, value):  # the base class assigns its own module; keep ours
            pass

        _FETCH_CLASSES[task] = type(base.__name__, (base,), {"_utils": property(_get_utils, _set_utils)})
    env = _FETCH_CLASSES[task](**kwargs)
    return _hide_mocap_geoms(env) if hide_mocap else env
