"""The image goal wrapper of RIG / Skew-Fit and its goal adapters.

:class:`ImageGoalWrapper` turns a state-based MuJoCo goal environment into the image goal
environment of RIG / Skew-Fit (App. C.5, D): the observation, the achieved goal and the desired goal
are 48 x 48 RGB frames of the scene. The desired-goal frame is rendered by setting the simulator to
the goal state, drawing it and restoring the simulation bit-exactly. How a goal state is written
into a given simulator is the job of a small :class:`GoalAdapter`; adapters exist for the tabletop
scenes (:class:`~sb3_skewfit.envs.tabletop.SceneGoalAdapter`), the Ant
(:class:`~sb3_skewfit.envs.ant_goal.AntGoalAdapter`, for videos of the state task) and the
gymnasium-robotics Fetch tasks (:mod:`sb3_skewfit.envs.fetch`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any, Protocol, cast, runtime_checkable

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from sb3_skewfit.envs.fetch import FETCH_CAMERAS, FetchGoalAdapter, FetchReachGoalAdapter
from sb3_skewfit.envs.goal_sets import GoalSet, goal_set_for
from sb3_skewfit.envs.mujoco_utils import get_sim_state, set_sim_state
from sb3_skewfit.envs.rendering import CameraSpec, OffscreenRenderer, make_camera


# ---------------------------------------------------------------------------------------------
# Goal adapters: how to write a goal state into a simulator
# ---------------------------------------------------------------------------------------------
@runtime_checkable
class GoalAdapter(Protocol):
    """What :class:`ImageGoalWrapper` needs to know about a goal environment.

    ``env`` arguments are the wrapped environment (use ``env.unwrapped``). A goal state is the
    vector the environment puts in ``desired_goal``.
    """

    #: camera used when the wrapper is given none (see :func:`sb3_skewfit.envs.rendering.make_camera`)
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


def default_goal_adapter(env: gym.Env) -> GoalAdapter:
    """Pick the adapter of a known environment.

    :param env: the environment to wrap
    :return: ``env.unwrapped.goal_adapter()`` if the env provides one; for gymnasium-robotics Fetch
        envs a :class:`FetchGoalAdapter` (Push, Slide, PickAndPlace) or a
        :class:`FetchReachGoalAdapter` (Reach)
    :raises TypeError: for any other environment (pass ``adapter=`` explicitly)
    """
    inner = env.unwrapped
    goal_adapter = getattr(inner, "goal_adapter", None)
    if callable(goal_adapter):
        return cast(GoalAdapter, goal_adapter())
    if type(inner).__module__.startswith("gymnasium_robotics.envs.fetch") or "Fetch" in type(inner).__name__:
        if not getattr(inner, "has_object", False):
            return FetchReachGoalAdapter()
        return FetchGoalAdapter(camera=FETCH_CAMERAS["slide"] if "Slide" in type(inner).__name__ else None)
    raise TypeError(
        f"No goal adapter known for {type(inner).__name__}: pass adapter=... (an object implementing "
        "sb3_skewfit.envs.image_goal.GoalAdapter: write_goal, goal_from_env, set_env_goal, sample_goal, correct_goal, metrics)"
    )


# ---------------------------------------------------------------------------------------------
# The image goal wrapper
# ---------------------------------------------------------------------------------------------
class _MujocoEnv(Protocol):
    """A MuJoCo env as :class:`ImageGoalWrapper` sees it (``env.unwrapped``)."""

    model: mujoco.MjModel
    data: mujoco.MjData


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
        model = getattr(inner, "model", None)
        if not isinstance(model, mujoco.MjModel) or not isinstance(getattr(inner, "data", None), mujoco.MjData):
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
        make_camera(model, self.camera)  # fail now, not in a worker, for unknown cameras
        self.renderer = OffscreenRenderer(model, self.image_size, self.image_size, self.camera, hide_sites=hide_sites)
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

    # gymnasium's own Wrapper already turns the writable Env.render_mode into a read-only property.
    @property
    def render_mode(self) -> str:  # type: ignore[override]
        """Always ``"rgb_array"``: :meth:`render` returns the current frame."""
        return "rgb_array"

    # --- simulator access ------------------------------------------------------------------
    @property
    def sim_model(self) -> mujoco.MjModel:
        """The wrapped env's ``MjModel``."""
        return cast(_MujocoEnv, self.env.unwrapped).model

    @property
    def sim_data(self) -> mujoco.MjData:
        """The wrapped env's ``MjData``."""
        return cast(_MujocoEnv, self.env.unwrapped).data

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
        if goal_set is None:
            self.goal_set = None
            return
        if not isinstance(goal_set, GoalSet):
            goal_set = GoalSet.load(goal_set)
        expected = (self.image_size, self.image_size, 3)
        if goal_set.images.shape[1:] != expected:
            raise ValueError(f"Goal set images have shape {goal_set.images.shape[1:]}, this wrapper renders {expected}")
        goal_space = cast(spaces.Dict, self.env.observation_space)["desired_goal"]  # checked in __init__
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
            self.use_goal_set(goal_set_for(self, self.n_eval_goals, self.goal_set_seed))
        if self.goal_set is not None:
            self.goal_index = self._next_goal_index()
            goal_state = self.goal_set.states[self.goal_index]
            self.adapter.set_env_goal(self.env, goal_state)
            space = cast(spaces.Dict, self.env.observation_space)["desired_goal"]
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
        return cast(gym.Env, load_env_creator(base)(**kwargs))
    spec = gym.spec(base)
    assert spec.entry_point is not None, f"{base} has no entry point"
    creator = spec.entry_point if callable(spec.entry_point) else load_env_creator(spec.entry_point)
    return cast(gym.Env, creator(**{**spec.kwargs, **kwargs}))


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
