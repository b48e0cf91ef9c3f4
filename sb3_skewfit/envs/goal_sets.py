"""Presampled evaluation goal sets: (goal state, goal image) pairs generated once from a seed.

Rendering a goal image at every reset from an env state was a known slowness of the original
implementation, which evaluated Door and Pickup on presampled goals (500 for Pickup, "corrected"
by simulating the grasp). Here a goal set is drawn from the env's own goal distribution with a
seeded generator, every goal is corrected into a state the simulator really holds (the pickup cube
is grasped or let settle, see :meth:`~sb3_skewfit.envs.tabletop.TabletopGoalEnv.settle_goal`), its
image is rendered, and the set is cached on disk:

- cache folder: ``$SB3_SKEWFIT_CACHE/goal_sets`` if ``SB3_SKEWFIT_CACHE`` is set, otherwise
  ``~/.cache/sb3_skewfit/goal_sets`` (``$XDG_CACHE_HOME`` is honoured);
- the file name carries a digest of everything the set depends on (env class and settings, the
  compiled scene, camera, image size, size of the set, seed, mujoco version), so a changed scene
  never reuses a stale set.

The same seed gives identical arrays on any run (a test checks it).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from sb3_skewfit.version import __version__

_FORMAT = 1


def cache_dir() -> Path:
    """:return: the folder goal sets are cached in (see the module docstring)"""
    root = os.environ.get("SB3_SKEWFIT_CACHE")
    if root:
        base = Path(root).expanduser()
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache").expanduser() / "sb3_skewfit"
    return base / "goal_sets"


@dataclass
class GoalSet:
    """Presampled goals.

    :param states: goal vectors, shape ``(n, goal_dim)``, float64
    :param images: goal frames, shape ``(n, H, W, 3)``, uint8
    :param metadata: what the set was generated from (env, seed, camera, ...)
    """

    states: np.ndarray
    images: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.states = np.asarray(self.states, dtype=np.float64)
        self.images = np.asarray(self.images, dtype=np.uint8)
        if self.states.ndim != 2 or self.images.ndim != 4 or len(self.states) != len(self.images):
            raise ValueError(
                f"A goal set needs states (n, d) and images (n, H, W, 3); got {self.states.shape} and {self.images.shape}"
            )

    def __len__(self) -> int:
        return len(self.states)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the set to an ``.npz`` file (atomically: concurrent workers never read half a file).

        :param path: target file
        :return: the path
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez_compressed(
                    f, states=self.states, images=self.images, metadata=np.array(json.dumps(self.metadata, sort_keys=True))
                )
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> GoalSet:
        """Read a set written by :meth:`save`.

        :param path: the file
        :return: the goal set
        """
        with np.load(Path(path), allow_pickle=False) as f:
            return cls(f["states"], f["images"], json.loads(str(f["metadata"])))


def _image_goal_wrapper(env: gym.Env):
    """The layer of ``env`` that renders goal images: ``env`` itself or the first wrapper of its stack
    with a ``render_goal_image`` method (an :class:`~sb3_skewfit.envs.image_goal.ImageGoalWrapper`)."""
    layer: Any = env
    while True:
        if callable(getattr(type(layer), "render_goal_image", None)):
            return layer
        if not isinstance(layer, gym.Wrapper):
            raise TypeError(f"No ImageGoalWrapper in {env}")
        layer = layer.env


def _model_digest(model: mujoco.MjModel) -> str:
    # What changes the look or the goal states of a scene: geometry, colours, cameras, joint ranges.
    h = hashlib.sha1()
    for name in ("geom_size", "geom_rgba", "geom_pos", "geom_quat", "body_pos", "cam_pos", "cam_quat", "jnt_range", "qpos0"):
        h.update(np.ascontiguousarray(getattr(model, name)).tobytes())
    return h.hexdigest()


def goal_set_metadata(env: gym.Env, n_goals: int, seed: int) -> dict[str, Any]:
    """Everything a goal set depends on (its cache key).

    :param env: an env containing an :class:`~sb3_skewfit.envs.image_goal.ImageGoalWrapper`
    :param n_goals: number of goals
    :param seed: generator seed
    :return: JSON-serialisable description
    """
    wrapper = _image_goal_wrapper(env)
    inner = wrapper.env.unwrapped
    settings = {
        key: getattr(inner, key)
        for key in ("frame_skip", "action_scale", "air_goal_fraction", "grasp_radius", "reward_type", "target_in_the_air")
        if isinstance(getattr(inner, key, None), (int, float, str, bool))
    }
    scene = getattr(inner, "scene", None)
    return {
        "format": _FORMAT,
        "env": f"{type(inner).__module__}.{type(inner).__qualname__}",
        "adapter": type(wrapper.adapter).__qualname__,
        "settings": settings,
        "scene": dataclasses.asdict(scene) if dataclasses.is_dataclass(scene) and not isinstance(scene, type) else None,
        "model": _model_digest(inner.model),
        "camera": repr(wrapper.camera),
        "image_size": wrapper.image_size,
        "n_goals": int(n_goals),
        "seed": int(seed),
        "mujoco": mujoco.__version__,
    }


def generate_goal_set(env: gym.Env, n_goals: int, seed: int = 0, *, correct: bool = True) -> GoalSet:
    """Draw, correct and render ``n_goals`` goals with ``numpy.random.default_rng(seed)``.

    The simulation is left as it was (every goal image is a save / write / render / restore).

    :param env: an env containing an :class:`~sb3_skewfit.envs.image_goal.ImageGoalWrapper`
    :param n_goals: number of goals
    :param seed: generator seed
    :param correct: store the state the simulator really holds for each goal (adapter
        ``correct_goal``: e.g. the pickup cube grasped in the air or settled on the table)
    :return: the goal set
    """
    if n_goals < 1:
        raise ValueError(f"n_goals must be >= 1, got {n_goals}")
    wrapper = _image_goal_wrapper(env)
    base, adapter = wrapper.env, wrapper.adapter
    rng = np.random.default_rng(seed)
    states, images = [], []
    for _ in range(n_goals):
        goal = np.asarray(adapter.sample_goal(base, rng), dtype=np.float64)
        if correct:
            goal = np.asarray(adapter.correct_goal(base, goal), dtype=np.float64)
        states.append(goal)
        images.append(wrapper.render_goal_image(goal))
    return GoalSet(np.stack(states), np.stack(images), goal_set_metadata(env, n_goals, seed))


def goal_set_path(env: gym.Env, n_goals: int, seed: int, directory: str | os.PathLike | None = None) -> Path:
    """:return: the cache file of a goal set (see :func:`goal_set_metadata`)"""
    meta = goal_set_metadata(env, n_goals, seed)
    digest = hashlib.sha1(json.dumps(meta, sort_keys=True, default=str).encode()).hexdigest()[:12]
    name = meta["env"].rsplit(".", 1)[-1].lower()
    folder = Path(directory) if directory is not None else cache_dir()
    return folder / f"{name}-n{n_goals}-seed{seed}-{meta['image_size']}px-{digest}.npz"


def goal_set_for(
    env: gym.Env,
    n_goals: int = 100,
    seed: int = 0,
    *,
    cache: bool = True,
    directory: str | os.PathLike | None = None,
    refresh: bool = False,
) -> GoalSet:
    """The goal set of an env: loaded from the cache, or generated and cached.

    :param env: an env containing an :class:`~sb3_skewfit.envs.image_goal.ImageGoalWrapper`
    :param n_goals: number of goals
    :param seed: generator seed
    :param cache: read and write the cache
    :param directory: cache folder (default :func:`cache_dir`)
    :param refresh: regenerate even if a cached file exists
    :return: the goal set
    """
    if not cache:
        return generate_goal_set(env, n_goals, seed)
    path = goal_set_path(env, n_goals, seed, directory)
    if path.exists() and not refresh:
        try:
            return GoalSet.load(path)
        except (OSError, ValueError, KeyError):
            pass  # unreadable cache file: regenerate it
    goal_set = generate_goal_set(env, n_goals, seed)
    goal_set.metadata["sb3_skewfit"] = __version__
    goal_set.save(path)
    return goal_set
