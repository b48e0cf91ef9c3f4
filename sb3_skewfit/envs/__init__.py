"""Goal environments of the paper (App. D), registered with gymnasium on import.

Four Rooms (state-based, the oracle entropy experiment of App. C.2) is pure numpy.
"""

from gymnasium.envs.registration import register, registry


def _register(env_id: str, entry_point: str, **kwargs) -> None:
    if env_id not in registry:
        register(id=env_id, entry_point=entry_point, **kwargs)


# App. D "Four Rooms": 20 x 20 point mass; the episode length is not given in the paper (our choice).
_register("SkewFit/FourRooms-v0", "sb3_skewfit.envs.four_rooms:FourRoomsEnv", max_episode_steps=20)
