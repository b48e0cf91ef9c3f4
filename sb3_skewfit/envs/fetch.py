"""gymnasium-robotics' Fetch tasks as image goal environments.

:func:`make_fetch_env` builds FetchReach / FetchPush / FetchSlide / FetchPickAndPlace for the
``SkewFit/VisualFetch*-v0`` ids, working around a joint-type check of gymnasium-robotics that
recent mujoco releases break; :class:`FetchGoalAdapter` and :class:`FetchReachGoalAdapter` tell
:class:`sb3_skewfit.envs.image_goal.ImageGoalWrapper` how to draw a Fetch goal.
"""

from __future__ import annotations

import os
import types
from typing import Any, Protocol, cast

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np

from sb3_skewfit.envs.rendering import CameraSpec


class _FetchEnv(Protocol):
    """What the adapters use of a gymnasium-robotics ``MujocoFetchEnv`` (``env.unwrapped``)."""

    model: mujoco.MjModel
    goal: np.ndarray
    np_random: np.random.Generator

    def _sample_goal(self) -> np.ndarray: ...

    def _is_success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> Any: ...


def _fetch_env(env: gym.Env) -> _FetchEnv:
    return cast(_FetchEnv, env.unwrapped)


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
        self.default_camera: CameraSpec = camera or {
            "lookat": (1.3, 0.75, 0.42),
            "distance": 0.72,
            "azimuth": 150.0,
            "elevation": -45.0,
        }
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
        return np.array(_fetch_env(env).goal, dtype=np.float64)

    def set_env_goal(self, env: gym.Env, goal_state: np.ndarray) -> None:
        goal = np.asarray(goal_state, dtype=np.float64)
        if goal.shape != (3,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"Fetch goal must be 3 finite floats (object x, y, z), got {goal.tolist()}")
        _fetch_env(env).goal = goal.copy()

    def sample_goal(self, env: gym.Env, rng: np.random.Generator) -> np.ndarray:
        inner = _fetch_env(env)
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
        return {self.distance_metric: distance, "is_success": float(_fetch_env(env)._is_success(achieved, desired))}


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
        self,
        mocap_body: str = "robot0:mocap",
        grip_site: str = "robot0:grip",
        settle_steps: int = 200,
        camera: CameraSpec = None,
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
    model = _fetch_env(env).model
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
