"""Goal environments of the paper (App. D), registered with gymnasium on import.

Four Rooms (state-based, the oracle entropy experiment of App. C.2) is pure numpy.
"""

from gymnasium.envs.registration import register, registry


def _register(env_id: str, entry_point: str, **kwargs) -> None:
    if env_id not in registry:
        register(id=env_id, entry_point=entry_point, **kwargs)


# App. D "Four Rooms": 20 x 20 point mass; the episode length is not given in the paper (our choice).
_register("SkewFit/FourRooms-v0", "sb3_skewfit.envs.four_rooms:FourRoomsEnv", max_episode_steps=20)

# App. D tabletop tasks, path lengths of Table 3; state-based envs and their 48 x 48 image variants.
_register("SkewFit/Pusher-v0", "sb3_skewfit.envs.tabletop.pusher:PusherEnv", max_episode_steps=50)
_register("SkewFit/Door-v0", "sb3_skewfit.envs.tabletop.door:DoorEnv", max_episode_steps=100)
_register("SkewFit/Pickup-v0", "sb3_skewfit.envs.tabletop.pickup:PickupEnv", max_episode_steps=50)
_image_goal_env = "sb3_skewfit.envs.image_goal:make_image_goal_env"
_register("SkewFit/VisualPusher-v0", _image_goal_env, max_episode_steps=50, kwargs={"base": "SkewFit/Pusher-v0"})
_register("SkewFit/VisualDoor-v0", _image_goal_env, max_episode_steps=100, kwargs={"base": "SkewFit/Door-v0"})
_register("SkewFit/VisualPickup-v0", _image_goal_env, max_episode_steps=50, kwargs={"base": "SkewFit/Pickup-v0"})
# App. D "Ant", path length 300 (Table 4).
_register("SkewFit/AntGoal-v0", "sb3_skewfit.envs.ant_goal:AntGoalEnv", max_episode_steps=300)
# gymnasium-robotics Fetch tasks through the same image goal wrapper (not in the paper); 50 steps as Fetch.
_register(
    "SkewFit/VisualFetchPush-v0",
    _image_goal_env,
    max_episode_steps=50,
    kwargs={"base": "sb3_skewfit.envs.fetch:make_fetch_env", "base_kwargs": {"task": "push"}},
)
_register(
    "SkewFit/VisualFetchReach-v0",
    _image_goal_env,
    max_episode_steps=50,
    kwargs={"base": "sb3_skewfit.envs.fetch:make_fetch_env", "base_kwargs": {"task": "reach"}},
)
_register(
    "SkewFit/VisualFetchSlide-v0",
    _image_goal_env,
    max_episode_steps=50,
    kwargs={"base": "sb3_skewfit.envs.fetch:make_fetch_env", "base_kwargs": {"task": "slide"}},
)
_register(
    "SkewFit/VisualFetchPickAndPlace-v0",
    _image_goal_env,
    max_episode_steps=50,
    kwargs={"base": "sb3_skewfit.envs.fetch:make_fetch_env", "base_kwargs": {"task": "pick_and_place"}},
)
