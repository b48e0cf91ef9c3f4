"""Tabletop goal scenes of the paper (App. D): Visual Pusher, Visual Door, Visual Pickup.

The original tasks ran a Sawyer arm in mujoco-py; they are rebuilt here for the official ``mujoco``
bindings from one parametrised MJCF builder (:mod:`~sb3_skewfit.envs.tabletop.model_builder`)
driven by a :class:`SceneSpec`, with a shared base environment
(:mod:`~sb3_skewfit.envs.tabletop.base`) and one module per task (its default scene and its env):
:mod:`~sb3_skewfit.envs.tabletop.pusher`, :mod:`~sb3_skewfit.envs.tabletop.door`,
:mod:`~sb3_skewfit.envs.tabletop.pickup`.

The default XML of each scene is written to ``sb3_skewfit/envs/tabletop/assets/<name>.xml`` by
:func:`write_scene_assets` for inspection; at run time the model is built from the spec.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from sb3_skewfit.envs.tabletop.base import SceneGoalAdapter, TabletopGoalEnv
from sb3_skewfit.envs.tabletop.door import DOOR_SCENE, DoorEnv
from sb3_skewfit.envs.tabletop.model_builder import (
    ASSET_DIR,
    SceneCompileError,
    SceneSpec,
    arm_elbow,
    build_scene_xml,
    load_scene_model,
    segment_pose,
)
from sb3_skewfit.envs.tabletop.pickup import PICKUP_SCENE, PickupEnv
from sb3_skewfit.envs.tabletop.pusher import PUSHER_SCENE, PusherEnv

__all__ = [
    "ASSET_DIR",
    "DOOR_SCENE",
    "PICKUP_SCENE",
    "PUSHER_SCENE",
    "SCENES",
    "DoorEnv",
    "PickupEnv",
    "PusherEnv",
    "SceneCompileError",
    "SceneGoalAdapter",
    "SceneSpec",
    "TabletopGoalEnv",
    "arm_elbow",
    "build_scene_xml",
    "load_scene_model",
    "segment_pose",
    "write_scene_assets",
]

#: The default scenes by name.
SCENES: dict[str, SceneSpec] = {s.name: s for s in (PUSHER_SCENE, DOOR_SCENE, PICKUP_SCENE)}


def write_scene_assets(directory: str | os.PathLike | None = None, scenes: Sequence[SceneSpec] | None = None) -> list[Path]:
    """Write the default XML of each scene (``<directory>/<name>.xml``) so users can inspect them.

    :param directory: target folder (default: ``sb3_skewfit/envs/tabletop/assets``)
    :param scenes: the scenes to write (default: all of :data:`SCENES`)
    :return: the written paths
    """
    out = Path(directory) if directory is not None else ASSET_DIR
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for spec in scenes or SCENES.values():
        path = out / f"{spec.name}.xml"
        path.write_text(build_scene_xml(spec))
        paths.append(path)
    return paths
